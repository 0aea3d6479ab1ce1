"""Screw-axis extraction from a bimanual demonstration (paper section IV-A).

Input: world poses of both wrists, ``left, right (N, 4, 4)``. The right hand moves
relative to the left one; the relative motion ``T_rel_k = inv(left_k) @ right_k`` is
expressed in the LEFT hand's frame. Every axis this module returns is expressed in
that frame (the left hand at the first frame; the axis is constant in it), ``s_hat`` unit
and ``q`` in metres.

Three joint models (screw kinds) are fitted to ``T_rel`` and compared by MAP:

- ``prismatic``: ``T_k = (R0, c + d_k s)``. Orthogonal line fit (SVD) of the positions,
  chordal mean of the orientations. This is the exact ML fit for isotropic noise.
- ``revolute``: ``T_k = exp([S] theta_k) T0`` with ``S = (s, -s x q)`` (paper eqs. 1-3).
  Maximum likelihood over *all* frames jointly: Levenberg-Marquardt on
  ``(s, q, T0, theta_1..theta_{N-1})`` minimising position and orientation residuals of
  every frame, the initial pose ``T0`` included (frame 0 is as noisy as any other).
  The noise scales are re-estimated from the residuals (ML with a floor) and the fit is
  repeated, which makes it the joint ML estimate of axis and noise.
- ``revolute3d``: position moves on a circle about the axis, orientation fixed:
  plane fit (SVD normal = ``s_hat``), algebraic circle fit in that plane (centre = ``q``),
  then a geometric (ML) refinement of the circle by Levenberg-Marquardt, the circle
  going one way (``FitConfig.monotone_tol``); orientation = chordal mean.

In all three the joint coordinate (``d_k``, ``theta_k``, ``phi_k``) is a degree-5
polynomial in normalised time by default (``FitConfig.theta_degree``; ``None`` restores one
free value per frame, for which the prismatic SVD fit above is exact ML).

The type is chosen by maximum a posteriori: ``log p(m) + log L_m - k_m/2 log n``
(a Bayesian-information-criterion approximation of the marginal likelihood, so that a
model with more free parameters must earn them). See ``docs/extraction.md``.

``fit_kinds`` / ``fit_revolute_paper`` are pure, jit-able and vmap-able over trajectories;
``fit_screw`` is the host-side wrapper that validates its input first.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Mapping, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array
from jax.typing import ArrayLike

from screwjax import lie, screw

__all__ = [
    "FitConfig", "KindFit", "ScrewFit", "fit_screw", "fit_kinds", "fit_prismatic",
    "fit_revolute", "fit_revolute3d", "fit_revolute_paper", "relative_motion",
    "validate_poses", "n_params", "theta_basis", "estimate_noise", "noise_scales",
    "AxisUncertainty", "axis_uncertainty",
]

KINDS = screw.KINDS
_LOG2PI = math.log(2.0 * math.pi)


class FitConfig(NamedTuple):
    """Static settings of the fit (hashable, so it can be a jit static argument).

    sigma_pos / sigma_rot: stated noise scales (m, rad, per component). ``None`` = estimate
      them from the data, model-free, by :func:`estimate_noise` (second differences),
      floored at ``floor_pos`` / ``floor_rot`` so a perfect fit does not get an infinite
      likelihood. The same scales weight the revolute fit and score all three kinds.
    n_iter: Levenberg-Marquardt iterations per start; n_refine: extra iterations for the
      better of the two revolute starts.
    log_prior: log prior probability of (prismatic, revolute, revolute3d).
    radius_scale: scale (m) of the prior on the distance between a rotational axis and the
      right hand, ``-r^2 / (2 radius_scale^2)``; None switches it off.
    theta_degree: the joint coordinate of every kind (``d_k`` m, ``theta_k`` / ``phi_k``
      rad) is a polynomial of this degree in normalised time ``t_k = k / (N - 1)`` with
      ``theta(0) = 0`` (:func:`theta_basis`). 5 holds the minimum-jerk profile of a
      human point-to-point motion, ``theta_T (10 t^3 - 15 t^4 + 6 t^5)``, and any
      smooth one-way motion well enough. ``None``: one free value per frame, which lets
      a model use the frame order not at all -- a small circle then "explains" the 2-D
      scatter of a noisy straight push by jumping round it (see docs/extraction.md).
    monotone_tol: rad. A person works a 1-DoF joint one way, so the revolute3d circle's
      ``phi`` may step back between frames only by about this much (each back-step is an
      LM residual of ``step / monotone_tol``, a prior that adds no parameter). Revolute
      needs none (its ``theta`` must follow the observed rotations), nor prismatic (a
      wiggling ``d_k`` cannot change the line). ``None`` switches it off.
    """

    sigma_pos: Optional[float] = None
    sigma_rot: Optional[float] = None
    floor_pos: float = 2e-3
    floor_rot: float = math.radians(1.0)
    n_iter: int = 25
    n_refine: int = 15
    log_prior: tuple = (math.log(1 / 3),) * 3
    radius_scale: Optional[float] = 0.15
    theta_degree: Optional[int] = 5
    monotone_tol: Optional[float] = 0.05


def theta_basis(n_frames: int, degree: Optional[int], dtype=None) -> Array:
    """Basis ``B (N, m)`` of the joint coordinate, ``theta = B @ c`` with ``theta_0 = 0``.

    ``degree`` d: columns ``t^1 .. t^d`` of normalised time ``t_k = k / (N - 1)``, so
    ``m = d``; ``None`` (or ``d >= N - 1``, where the polynomial is no constraint): the
    last ``N - 1`` columns of the identity, one free value per frame.
    """
    dtype = dtype or jnp.zeros(()).dtype
    if degree is None or degree >= n_frames - 1:
        return jnp.eye(n_frames, dtype=dtype)[:, 1:]
    t = jnp.linspace(0.0, 1.0, n_frames, dtype=dtype)
    return t[:, None] ** jnp.arange(1, degree + 1, dtype=dtype)[None, :]


def n_params(kind: str, n_frames: int, degree: Optional[int] = None) -> int:
    """Free parameters of a model on ``n_frames`` frames (BIC complexity).

    ``m`` = columns of :func:`theta_basis` (``N - 1`` per-frame values when ``degree`` is
    None, else ``degree``), then
    prismatic: initial position (3) + direction (2) + orientation (3) + m;
    revolute: axis line (4) + initial pose T0 (6) + m;
    revolute3d: axis line (4) + plane height (1) + radius and phase (2) + orientation (3) + m.
    """
    m = n_frames - 1 if degree is None or degree >= n_frames - 1 else degree
    return {"prismatic": 8, "revolute": 10, "revolute3d": 10}[kind] + m


@struct.dataclass
class KindFit:
    """Fitted model of one kind; every array is in the left-hand frame.

    s_hat (3,) unit axis; q (3,) point on the axis (m): revolute -> foot of the model's
    initial right-hand position on the axis, revolute3d -> circle centre, prismatic -> the
    model's initial right-hand position (the line's place is arbitrary for prismatic).
    theta (N,) joint displacement per frame from frame 0 (m for prismatic, rad otherwise;
    ``theta[0] = 0``, sign so that the motion goes towards positive theta).
    T0 (4, 4) model pose of the right hand at frame 0; model (N, 4, 4) the whole model
    trajectory; pos_err (N,) m and rot_err (N,) rad distances from the observations;
    sigma_pos (m) / sigma_rot (rad) noise scales used in the likelihood (shared by all
    kinds); loglik the Gaussian log-likelihood; axis_prior the log prior on the axis'
    distance from the hand; score = log prior(kind) + axis_prior + loglik - k/2 log(6N) (log
    posterior up to a constant shared by all kinds).
    """

    s_hat: Array
    q: Array
    theta: Array
    T0: Array
    model: Array
    pos_err: Array
    rot_err: Array
    sigma_pos: Array
    sigma_rot: Array
    loglik: Array
    axis_prior: Array
    score: Array


# ----------------------------------------------------------------------------- small math


def relative_motion(left: ArrayLike, right: ArrayLike) -> Array:
    """Right-hand poses in the left hand's frame, ``inv(left_k) @ right_k``. ``(N, 4, 4)``."""
    left = jnp.asarray(left)
    return lie.inv_se3(left) @ jnp.asarray(right, left.dtype)


def _unit(v: Array) -> Array:
    return v / jnp.maximum(jnp.linalg.norm(v, axis=-1, keepdims=True), 1e-30)


def _rot_about(s: Array, theta: Array) -> Array:
    """Rodrigues for a unit axis ``s (3,)`` and angles ``theta (N,)`` -> ``(N, 3, 3)``.

    Written out (instead of ``lie.exp_so3(s * theta)``) because it is smooth in ``theta``
    at 0: ``lie.exp_so3`` goes through ``|w|`` whose derivative is NaN at ``w = 0``.
    """
    K = lie.hat_so3(s)
    eye = jnp.eye(3, dtype=s.dtype)
    st, ct = jnp.sin(theta)[:, None, None], jnp.cos(theta)[:, None, None]
    return eye + st * K + (1.0 - ct) * (K @ K)


def _exp_so3_smooth(w: Array) -> Array:
    """``exp([w])`` with finite derivatives at ``w = 0`` (double-where on ``|w|^2``)."""
    t2 = jnp.sum(w * w)
    small = t2 < 1e-8
    t2s = jnp.where(small, 1.0, t2)
    t = jnp.sqrt(t2s)
    a = jnp.where(small, 1.0 - t2 / 6.0, jnp.sin(t) / t)
    b = jnp.where(small, 0.5 - t2 / 24.0, (1.0 - jnp.cos(t)) / t2s)
    W = lie.hat_so3(w)
    return jnp.eye(3, dtype=w.dtype) + a * W + b * (W @ W)


def _project_so3(M: Array) -> Array:
    """Nearest rotation (Frobenius) to ``M (3, 3)``: the chordal mean when ``M = sum R_k``."""
    U, _, Vt = jnp.linalg.svd(M)
    d = jnp.sign(jnp.linalg.det(U @ Vt))
    d = jnp.where(d == 0, 1.0, d)
    D = jnp.diag(jnp.stack([jnp.ones_like(d), jnp.ones_like(d), d]))
    return U @ D @ Vt


def _geodesic_angle(Ra: Array, Rb: Array) -> Array:
    """Rotation angle (rad) of ``Ra^T Rb``; ``(..., 3, 3) -> (...)``."""
    return jnp.linalg.norm(lie.log_so3(jnp.swapaxes(Ra, -1, -2) @ Rb), axis=-1)


def _perp_basis(s: Array) -> tuple[Array, Array]:
    """Two unit vectors completing ``s`` to a right-handed orthonormal basis."""
    helper = jnp.eye(3, dtype=s.dtype)[jnp.argmin(jnp.abs(s))]
    e1 = _unit(jnp.cross(s, helper))
    return e1, jnp.cross(s, e1)


def _signed_angle_about(s: Array, R_rel: Array) -> Array:
    """Angle of the rotations ``R_rel (N, 3, 3)`` about ``s``: ``atan2(s . sin(a) u, cos a)``."""
    sin_part = lie.vee_so3(R_rel) @ s
    cos_part = 0.5 * (jnp.trace(R_rel, axis1=-2, axis2=-1) - 1.0)
    return jnp.arctan2(sin_part, cos_part)


def estimate_noise(T_rel: Array) -> tuple[Array, Array]:
    """Model-free noise scales ``(sigma_pos m, sigma_rot rad)`` per component of ``T_rel (N, 4, 4)``.

    Every screw model is a smooth 1-DoF motion, so its second differences are ~0 while
    i.i.d. noise of variance ``s^2`` gives second differences of variance ``6 s^2``:
    ``sigma^2 = mean |D2 x|^2 / (6 * 3)``. Positions: ``D2 p_k``; orientations: differences
    of consecutive body-frame increments ``log(R_k^T R_{k+1})`` (constant along a screw at
    constant speed). Unlike each model's own ML residual variance this is not biased by
    the per-frame parameters (``theta_k``) the models absorb noise with, and it is the
    same for all kinds, so likelihood ratios between kinds keep their chi-square scale.
    Real motion with acceleration only inflates it (more conservative type choice).
    """
    d2p, d2w = _second_differences(T_rel)
    m = 18.0 * d2p.shape[0]
    return jnp.sqrt(jnp.sum(d2p ** 2) / m), jnp.sqrt(jnp.sum(d2w ** 2) / m)


def noise_scales(T_rel: Array, cfg: FitConfig) -> tuple[Array, Array]:
    """The stated noise scales of ``cfg`` or, where ``None``, :func:`estimate_noise` floored."""
    est_p, est_r = estimate_noise(T_rel)
    dt = T_rel.dtype
    sp = jnp.asarray(cfg.sigma_pos, dt) if cfg.sigma_pos is not None else jnp.maximum(est_p, cfg.floor_pos)
    sr = jnp.asarray(cfg.sigma_rot, dt) if cfg.sigma_rot is not None else jnp.maximum(est_r, cfg.floor_rot)
    return sp, sr


def _gauss_loglik(sse: Array, n: int, sigma: Array) -> Array:
    """Log-likelihood of ``n`` i.i.d. ``N(0, sigma^2)`` components with sum of squares ``sse``."""
    return -0.5 * sse / (sigma * sigma) - n * jnp.log(sigma) - 0.5 * n * _LOG2PI


# ------------------------------------------------------------------- Levenberg-Marquardt


def _lm(res_fn, x0: Array, n_iter: int) -> tuple[Array, Array]:
    """Levenberg-Marquardt with Marquardt scaling; returns ``(x, cost)``.

    A step is taken only if it lowers the cost and is finite, so a NaN step (from a
    singular system) is rejected and the damping raised instead of poisoning ``x``.
    """

    def cost(x):
        r = res_fn(x)
        return jnp.sum(r * r)

    def step(carry, _):
        x, lam, c = carry
        r = res_fn(x)
        J = jax.jacfwd(res_fn)(x)
        H = J.T @ J
        g = J.T @ r
        d = jnp.diag(H)
        damp = lam * (d + 1e-6 * jnp.mean(d) + 1e-12)
        dx = -jnp.linalg.solve(H + jnp.diag(damp), g)
        xn = x + dx
        cn = cost(xn)
        ok = jnp.isfinite(cn) & (cn < c) & jnp.all(jnp.isfinite(xn))
        x = jnp.where(ok, xn, x)
        c = jnp.where(ok, cn, c)
        lam = jnp.clip(jnp.where(ok, lam * 0.3, lam * 10.0), 1e-9, 1e9)
        return (x, lam, c), None

    lam0 = jnp.asarray(1e-3, x0.dtype)
    (x, _, c), _ = jax.lax.scan(step, (x0, lam0, cost(x0)), None, length=n_iter)
    return x, c


# ------------------------------------------------------------------------ common scoring


def _finish(kind: str, T_rel: Array, s: Array, q: Array, theta: Array, model: Array,
            cfg: FitConfig, sp: Array, sr: Array) -> KindFit:
    """Residuals, log-likelihood at noise scales ``sp, sr`` and BIC-penalised log posterior."""
    n = T_rel.shape[0]
    pos_err = jnp.linalg.norm(model[:, :3, 3] - T_rel[:, :3, 3], axis=-1)
    rot_err = _geodesic_angle(T_rel[:, :3, :3], model[:, :3, :3])
    ll = (_gauss_loglik(jnp.sum(pos_err ** 2), 3 * n, sp)
          + _gauss_loglik(jnp.sum(rot_err ** 2), 3 * n, sr))
    k = n_params(kind, n, cfg.theta_degree)
    log_prior = cfg.log_prior[screw.KIND_CODES[kind]]
    axis_prior = _axis_distance_logprior(kind, model[0, :3, 3], s, q, cfg.radius_scale)
    score = log_prior + axis_prior + ll - 0.5 * k * math.log(6 * n)
    return KindFit(s_hat=s, q=q, theta=theta, T0=model[0], model=model, pos_err=pos_err,
                   rot_err=rot_err, sigma_pos=sp, sigma_rot=sr, loglik=ll, axis_prior=axis_prior,
                   score=score)


def _second_differences(T: Array) -> tuple[Array, Array]:
    """Second differences of positions ``(N-2, 3)`` m and of body-frame rotation
    increments ``log(R_k^T R_{k+1})`` ``(N-2, 3)`` rad of a trajectory ``T (N, 4, 4)``."""
    p = T[:, :3, 3]
    R = T[:, :3, :3]
    w = lie.log_so3(jnp.swapaxes(R[:-1], -1, -2) @ R[1:])
    return p[2:] - 2 * p[1:-1] + p[:-2], w[1:] - w[:-1]


def _axis_distance_logprior(kind: str, p0: Array, s: Array, q: Array, scale: Optional[float]) -> Array:
    """Prior on how far a rotational axis is from the acting hand: ``-r^2 / (2 scale^2)``.

    Bimanual revolute / revolute3d axes pass near the hands (a cap 3-5 cm, a stirring
    circle a few cm to ~15 cm); a straight push is otherwise explained almost as well by
    a rotation about a far-away axis. Unnormalised (0 at r = 0); 0 for prismatic or when
    ``scale`` is None.
    """
    if kind == "prismatic" or scale is None:
        return jnp.zeros((), p0.dtype)
    d = p0 - q
    r = jnp.linalg.norm(d - jnp.dot(d, s) * s)
    return -0.5 * (r / scale) ** 2


# ----------------------------------------------------------------------------- prismatic


def _pris_positions(x: Array, B: Array):
    """Line model ``p_k = p0 + d_k s``, ``d = B c``; ``x = (s_raw 3, p0 3, c)``."""
    s = _unit(x[0:3])
    d = B @ x[6:]
    return s, d, x[3:6] + d[:, None] * s


def fit_prismatic(T_rel: Array, cfg: FitConfig = FitConfig(), sp=None, sr=None) -> KindFit:
    """Prismatic fit of ``T_rel (N, 4, 4)`` (left-hand frame): SVD line + chordal mean,
    then (``cfg.theta_degree`` set) LM on the line and the displacement polynomial.

    ``sp, sr``: noise scales (m, rad) for the score; default :func:`noise_scales`.
    """
    if sp is None or sr is None:
        sp, sr = noise_scales(T_rel, cfg)
    p = T_rel[:, :3, 3]
    c = jnp.mean(p, 0)
    _, _, Vt = jnp.linalg.svd(p - c, full_matrices=False)
    s = Vt[0]
    d = (p - c) @ s
    sign = jnp.where(d[-1] - d[0] >= 0, 1.0, -1.0).astype(p.dtype)
    s, d = s * sign, d * sign
    pm = c + d[:, None] * s
    if not (cfg.theta_degree is None or cfg.theta_degree >= p.shape[0] - 1):
        # Free d_k make the SVD line the exact ML fit; a smooth d(t) needs a joint fit.
        B = theta_basis(p.shape[0], cfg.theta_degree, p.dtype)
        x0 = jnp.concatenate([s, pm[0], jnp.linalg.lstsq(B, d - d[0])[0]])
        res = lambda x: jnp.concatenate([((_pris_positions(x, B)[2] - p) / sp).ravel(),
                                         (jnp.sum(x[0:3] ** 2) - 1.0)[None]])
        x, _ = _lm(res, x0, cfg.n_iter)
        s, d, pm = _pris_positions(x, B)
        sign = jnp.where(d[-1] >= 0, 1.0, -1.0).astype(p.dtype)
        s, d = s * sign, d * sign
    R_bar = _project_so3(jnp.sum(T_rel[:, :3, :3], 0))
    model = lie.make_se3(jnp.broadcast_to(R_bar, T_rel[:, :3, :3].shape), pm)
    return _finish("prismatic", T_rel, s, pm[0], d - d[0], model, cfg, sp, sr)


# ------------------------------------------------------------------------------ revolute


def _rev_model(x: Array, R0i: Array, p0i: Array, B: Array):
    """Revolute model from parameters ``x = (s_raw 3, q 3, dR0 3, dp0 3, c)``, ``theta = B c``."""
    s = _unit(x[0:3])
    q = x[3:6]
    R0 = R0i @ _exp_so3_smooth(x[6:9])
    p0 = p0i + x[9:12]
    theta = B @ x[12:]
    Rk = _rot_about(s, theta)
    Rm = Rk @ R0
    pm = q + jnp.einsum("kij,j->ki", Rk, p0 - q)
    return s, q, theta, Rm, pm


def _rev_residuals(x, R0i, p0i, B, R_obs, p_obs, c_ref, sp, sr):
    """Whitened residuals of all frames plus two gauge terms.

    Orientation uses the chordal residual ``(R_obs^T R_model - I)/sqrt(2)`` whose squared
    norm is ``2 (1 - cos a) ~ a^2``: smooth everywhere and without the false minimum a
    ``sin(a)`` residual would have at ``a = pi``. Gauge terms fix what the data cannot see:
    the length of ``s_raw`` and where ``q`` sits along the axis.
    """
    s, q, _, Rm, pm = _rev_model(x, R0i, p0i, B)
    e_p = (pm - p_obs) / sp
    eye = jnp.eye(3, dtype=x.dtype)
    e_r = (jnp.swapaxes(R_obs, -1, -2) @ Rm - eye) / (math.sqrt(2.0) * sr)
    gauge = jnp.stack([jnp.sum(x[0:3] ** 2) - 1.0, jnp.dot(s, q - c_ref) / sp])
    return jnp.concatenate([e_p.ravel(), e_r.ravel(), gauge])


def _rev_init(s: Array, theta: Array, R_obs: Array, p_obs: Array, c_ref: Array, B: Array):
    """Initial ``(x0, R0, p0)`` given an axis direction and per-frame angles.

    With ``s`` and ``theta`` fixed the model is linear in ``(p0, q)``:
    ``p_k = Rot_k p0 + (I - Rot_k) q`` -> least squares; ``R0`` = chordal mean of
    ``Rot_k^T R_k``. ``theta`` is first projected onto the basis ``B``.
    """
    n = theta.shape[0]
    dt = R_obs.dtype
    coef = jnp.linalg.lstsq(B, theta - theta[0])[0]
    theta = B @ coef
    Rk = _rot_about(s, theta)
    R0 = _project_so3(jnp.einsum("kji,kjl->il", Rk, R_obs))
    eye = jnp.eye(3, dtype=dt)
    A = jnp.concatenate([Rk, eye - Rk], -1).reshape(3 * n, 6)
    gauge = jnp.concatenate([jnp.zeros(3, dt), s])[None]
    A = jnp.concatenate([A, gauge], 0)
    b = jnp.concatenate([p_obs.ravel(), jnp.dot(s, c_ref)[None]])
    sol = jnp.linalg.lstsq(A, b)[0]
    p0, q = sol[:3], sol[3:]
    x0 = jnp.concatenate([s, q, jnp.zeros(6, dt), coef])
    return x0, R0, p0


def _rotation_axis_init(R_obs: Array) -> tuple[Array, Array]:
    """Axis from orientations only: for ``R_k = Rot(s, t_k) R0`` the vector ``R_k^T s`` is
    constant, so ``s`` minimises ``sum_k |(R_k - R_bar)^T s|^2`` (smallest eigenvector).
    Returns ``(s, theta)`` with ``theta`` the unwrapped angle about ``s`` from frame 0.
    """
    D = R_obs - jnp.mean(R_obs, 0)
    M = jnp.einsum("kij,klj->il", D, D)
    _, V = jnp.linalg.eigh(M)
    s = V[:, 0]
    theta = jnp.unwrap(_signed_angle_about(s, R_obs @ R_obs[0].T))
    return s, theta


def _circle_fit(p: Array):
    """Plane (SVD normal) + algebraic (Kasa) circle fit of positions ``p (N, 3)``.

    Returns ``(s, centre, radius, phi, e1)`` with ``phi (N,)`` the unwrapped angle about
    ``s`` from frame 0 and ``e1`` the in-plane unit vector towards frame 0.
    """
    c0 = jnp.mean(p, 0)
    _, _, Vt = jnp.linalg.svd(p - c0, full_matrices=False)
    s = Vt[2]
    u, v = _perp_basis(s)
    x, y = (p - c0) @ u, (p - c0) @ v
    A = jnp.stack([2 * x, 2 * y, jnp.ones_like(x)], -1)
    cx, cy, k = jnp.linalg.lstsq(A, x * x + y * y)[0]
    r = jnp.sqrt(jnp.maximum(k + cx * cx + cy * cy, 1e-12))
    centre = c0 + cx * u + cy * v
    phi = jnp.unwrap(jnp.arctan2(y - cy, x - cx))
    d0 = p[0] - centre
    e1 = _unit(d0 - jnp.dot(d0, s) * s)
    return s, centre, r, phi - phi[0], e1


def fit_revolute(T_rel: Array, cfg: FitConfig = FitConfig(), sp=None, sr=None) -> KindFit:
    """ML revolute fit of ``T_rel (N, 4, 4)`` (left-hand frame), all frames jointly.

    Two starts (axis from orientations, axis from the circle of positions) are refined
    by LM with residuals whitened by the noise scales ``sp`` (m), ``sr`` (rad) (default
    :func:`noise_scales`); the better one gets ``cfg.n_refine`` more iterations.
    """
    if sp is None or sr is None:
        sp, sr = noise_scales(T_rel, cfg)
    R_obs, p_obs = T_rel[:, :3, :3], T_rel[:, :3, 3]
    dt = T_rel.dtype
    c_ref = jnp.mean(p_obs, 0)
    B = theta_basis(T_rel.shape[0], cfg.theta_degree, dt)

    s_a, th_a = _rotation_axis_init(R_obs)
    s_b, _, _, th_b, _ = _circle_fit(p_obs)
    inits = [_rev_init(s_a, th_a, R_obs, p_obs, c_ref, B), _rev_init(s_b, th_b, R_obs, p_obs, c_ref, B)]
    X0, R0s, p0s = (jnp.stack(z) for z in zip(*inits))

    def solve(x0, R0i, p0i, n_iter):
        res = lambda x: _rev_residuals(x, R0i, p0i, B, R_obs, p_obs, c_ref, sp, sr)
        return _lm(res, x0, n_iter)

    xs, costs = jax.vmap(lambda a, b, c: solve(a, b, c, cfg.n_iter))(X0, R0s, p0s)
    best = jnp.argmin(jnp.where(jnp.isfinite(costs), costs, jnp.inf))
    x, R0i, p0i = xs[best], R0s[best], p0s[best]
    if cfg.n_refine > 0:
        x, _ = solve(x, R0i, p0i, cfg.n_refine)

    s, q, theta, Rm, pm = _rev_model(x, R0i, p0i, B)
    sign = jnp.where(jnp.sum(theta) >= 0, 1.0, -1.0).astype(dt)
    s, theta = s * sign, theta * sign
    q = screw.closest_point_to(s, q, pm[0])
    return _finish("revolute", T_rel, s, q, theta, lie.make_se3(Rm, pm), cfg, sp, sr)


# ---------------------------------------------------------------------------- revolute3d


def _rev3d_positions(x: Array, B: Array):
    """Circle model ``p_k = c + Rot(s, phi_k) a_perp``; ``x = (s_raw 3, c 3, a 3, coef)``, ``phi = B coef``."""
    s = _unit(x[0:3])
    c = x[3:6]
    a = x[6:9]
    a_perp = a - jnp.dot(a, s) * s
    phi = B @ x[9:]
    pm = c + jnp.einsum("kij,j->ki", _rot_about(s, phi), a_perp)
    return s, c, phi, pm


def _rev3d_residuals(x, p_obs, sp, B, monotone_tol=None):
    """Position residuals (orientation is a separate, closed-form fit) plus gauge terms,
    plus (``monotone_tol`` rad) a penalty on each frame-to-frame step of ``phi`` against
    the motion's overall direction, in units of ``monotone_tol``."""
    s, _, phi, pm = _rev3d_positions(x, B)
    gauge = jnp.stack([jnp.sum(x[0:3] ** 2) - 1.0, jnp.dot(x[6:9], s) / sp])
    parts = [((pm - p_obs) / sp).ravel(), gauge]
    if monotone_tol is not None:
        way = jax.lax.stop_gradient(jnp.where(phi[-1] >= phi[0], 1.0, -1.0))
        parts.append(jax.nn.relu(-way * jnp.diff(phi)) / monotone_tol)
    return jnp.concatenate(parts)


def fit_revolute3d(T_rel: Array, cfg: FitConfig = FitConfig(), sp=None, sr=None) -> KindFit:
    """Revolute-3D fit of ``T_rel (N, 4, 4)``: plane + circle, refined geometrically by LM;
    orientation held at the chordal mean of the observed ones. ``sp, sr`` as in
    :func:`fit_prismatic` (positions have uniform weights, so ``sp`` only scales LM)."""
    if sp is None or sr is None:
        sp, sr = noise_scales(T_rel, cfg)
    R_obs, p_obs = T_rel[:, :3, :3], T_rel[:, :3, 3]
    dt = T_rel.dtype
    B = theta_basis(T_rel.shape[0], cfg.theta_degree, dt)
    s0, c0, r0, phi0, e1 = _circle_fit(p_obs)
    res = lambda x: _rev3d_residuals(x, p_obs, sp, B, cfg.monotone_tol)
    if B.shape[1] == T_rel.shape[0] - 1:  # free angles: the unwrapped ones are the start
        x0 = jnp.concatenate([s0, c0, r0 * e1, phi0[1:]])
        x, _ = _lm(res, x0, cfg.n_iter + cfg.n_refine)
    else:
        # Noise comparable to the radius breaks the unwrapping, and a smooth phi(t) cannot
        # jump by 2 pi to fix it: also start from uniform motions of -2..2 turns.
        t = jnp.linspace(0.0, 1.0, T_rel.shape[0], dtype=dt)
        totals = jnp.linspace(-4 * math.pi, 4 * math.pi, 17, dtype=dt)
        phis = jnp.concatenate([phi0[None], totals[:, None] * t[None]], 0)
        coefs = jax.vmap(lambda ph: jnp.linalg.lstsq(B, ph)[0])(phis)
        X0 = jnp.concatenate([jnp.broadcast_to(jnp.concatenate([s0, c0, r0 * e1]), (coefs.shape[0], 9)),
                              coefs], 1)
        xs, costs = jax.vmap(lambda x0: _lm(res, x0, cfg.n_iter))(X0)
        x = xs[jnp.argmin(jnp.where(jnp.isfinite(costs), costs, jnp.inf))]
        x, _ = _lm(res, x, cfg.n_refine)
    s, c, phi, pm = _rev3d_positions(x, B)
    sign = jnp.where(jnp.sum(phi) >= 0, 1.0, -1.0).astype(dt)
    s, phi = s * sign, phi * sign
    R_bar = _project_so3(jnp.sum(R_obs, 0))
    model = lie.make_se3(jnp.broadcast_to(R_bar, R_obs.shape), pm)
    return _finish("revolute3d", T_rel, s, c, phi, model, cfg, sp, sr)


# ------------------------------------------------------------------------------ all kinds


def fit_kinds(T_rel: Array, cfg: FitConfig = FitConfig()) -> tuple[dict[str, KindFit], Array]:
    """Fit all three kinds to ``T_rel (N, 4, 4)`` (left-hand frame). Pure, jit/vmap-able.

    Returns ``(fits, scores)``: ``fits[kind]`` a :class:`KindFit`, ``scores (3,)`` log
    posteriors (up to a shared constant) in the order of ``screw.KINDS``. No validation
    here: use :func:`fit_screw` (or :func:`validate_poses`) on untrusted input.
    """
    sp, sr = noise_scales(T_rel, cfg)
    fits = {"prismatic": fit_prismatic(T_rel, cfg, sp, sr),
            "revolute": fit_revolute(T_rel, cfg, sp, sr),
            "revolute3d": fit_revolute3d(T_rel, cfg, sp, sr)}
    scores = jnp.stack([fits[k].score for k in KINDS])
    # A NaN score must never win the argmax.
    scores = jnp.where(jnp.isfinite(scores), scores, -jnp.inf)
    return fits, scores


fit_kinds_jit = jax.jit(fit_kinds, static_argnames=("cfg",))


def fit_revolute_paper(T_rel: Array, align_signs: bool = False) -> tuple[Array, Array]:
    """The paper's revolute method (section IV-A) on ``T_rel (N, 4, 4)``: for each frame
    ``k >= 1`` take ``log(T_k inv(T_0))`` (eq. 3), get ``s_k = w/|w|`` and
    ``q_k = s_k x v / |w|``, and average them. Returns ``(s_hat (3,), q (3,) m)`` in the
    left-hand frame.

    The matrix log returns angles in ``[0, pi]``, so for frames turned beyond ``pi`` the
    per-frame axis comes out with the opposite sign. ``align_signs=False`` is the literal
    method ("averaging the resulting s and q"); ``True`` first flips every ``s_k`` to its
    principal direction (a charitable variant; ``q_k`` does not depend on the sign).
    """
    xi = lie.log_se3(T_rel[1:] @ lie.inv_se3(T_rel[0]))
    s_k, q_k, _, _ = screw.twist_to_screw(xi)
    if align_signs:
        _, V = jnp.linalg.eigh(jnp.einsum("ki,kj->ij", s_k, s_k))
        sign = jnp.where(s_k @ V[:, 2] >= 0, 1.0, -1.0).astype(s_k.dtype)
        s_k = sign[:, None] * s_k
    return _unit(jnp.sum(s_k, 0)), jnp.mean(q_k, 0)


# --------------------------------------------------------------------------- host side


def validate_poses(T: ArrayLike, name: str, rigid_tol: float = 1e-3) -> np.ndarray:
    """Check ``T (N, 4, 4)`` holds finite rigid transforms; returns float64 with rotations
    re-orthonormalised (tracker output is only orthonormal to float precision).

    Raises ``ValueError`` naming the problem and the first offending frame.
    """
    try:
        A = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: cannot be read as a numeric array ({e})") from None
    if A.ndim != 3 or A.shape[1:] != (4, 4):
        raise ValueError(f"{name}: expected poses of shape (N, 4, 4), got {A.shape}")
    if A.shape[0] < 3:
        raise ValueError(f"{name}: need at least 3 frames to fit a screw axis, got {A.shape[0]}")
    bad = ~np.isfinite(A).all(axis=(1, 2))
    if bad.any():
        raise ValueError(f"{name}: NaN or inf in frame(s) {np.flatnonzero(bad)[:10].tolist()}")
    last = np.abs(A[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1)
    if (last > 1e-6).any():
        k = int(np.argmax(last > 1e-6))
        raise ValueError(f"{name}: frame {k} is not a homogeneous transform: last row is "
                         f"{A[k, 3].tolist()}, expected [0, 0, 0, 1]")
    R = A[:, :3, :3]
    det = np.linalg.det(R)
    if (det < 0).any():
        k = int(np.argmax(det < 0))
        raise ValueError(f"{name}: frame {k} rotation has det = {det[k]:.4f} < 0 (a reflection, "
                         "not a rotation)")
    orth = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
    if (orth > rigid_tol).any() or (np.abs(det - 1.0) > rigid_tol).any():
        k = int(np.argmax((orth > rigid_tol) | (np.abs(det - 1.0) > rigid_tol)))
        raise ValueError(f"{name}: frame {k} rotation is not orthonormal with det 1 "
                         f"(max |R^T R - I| = {orth[k]:.2e}, det = {det[k]:.6f}, tolerance "
                         f"{rigid_tol:g})")
    U, _, Vt = np.linalg.svd(R)
    A = A.copy()
    A[:, :3, :3] = U @ Vt
    return A


@dataclasses.dataclass(frozen=True)
class ScrewFit:
    """Result of :func:`fit_screw`.

    kind: the MAP kind. s_hat (3,) unit and q (3,) m: its axis in the LEFT hand's frame at
    the first frame. scores: kind -> log posterior (up to a shared constant);
    posterior: kind -> normalised posterior probability. fits: kind -> :class:`KindFit`
    (numpy arrays) with every kind's parameters and residuals. T_rel (N, 4, 4): the
    relative motion that was fitted; T_left0 (4, 4): world pose of the left hand at frame 0;
    config: the :class:`FitConfig` it was fitted with.
    """

    kind: str
    s_hat: np.ndarray
    q: np.ndarray
    scores: dict
    posterior: dict
    fits: dict
    T_rel: np.ndarray
    T_left0: np.ndarray
    config: FitConfig = FitConfig()

    @property
    def theta(self) -> np.ndarray:
        """``(N,)`` joint displacement per frame of the chosen kind (m or rad)."""
        return self.fits[self.kind].theta

    def axis_world(self) -> tuple[np.ndarray, np.ndarray]:
        """The chosen axis ``(s_hat (3,), q (3,) m)`` in the world frame (left hand at frame 0)."""
        s, q = screw.transform_axis(self.T_left0, self.s_hat, self.q)
        return np.asarray(s), np.asarray(q)

    def to_action(self, g_l: ArrayLike, g_r: ArrayLike, frame: str = "world",
                  left_traj: Optional[ArrayLike] = None) -> screw.ScrewAction:
        """Make a :class:`screwjax.screw.ScrewAction` from this fit.

        ``g_l, g_r (3,)`` grasp points in metres, given in ``frame``: ``"world"`` (the axis
        is mapped through the left hand's first world pose) or ``"left"`` (left-hand frame,
        axis kept as fitted). ``left_traj``: optional ``(K, 4, 4)`` left-hand poses.
        """
        if frame == "world":
            s, q = self.axis_world()
        elif frame == "left":
            s, q = self.s_hat, self.q
        else:
            raise ValueError(f"frame must be 'world' or 'left', got {frame!r}")
        g_l = np.asarray(g_l, np.float64)
        g_r = np.asarray(g_r, np.float64)
        screw.validate_axis(s, q, name="fitted axis")
        for nm, g in (("g_l", g_l), ("g_r", g_r)):
            if g.shape != (3,) or not np.isfinite(g).all():
                raise ValueError(f"{nm} must be a finite (3,) point in metres, got {g!r}")
        lt = None if left_traj is None else jnp.asarray(left_traj, jnp.float32)
        return screw.ScrewAction(g_l=jnp.asarray(g_l, jnp.float32), g_r=jnp.asarray(g_r, jnp.float32),
                                 s_hat=jnp.asarray(s, jnp.float32), q=jnp.asarray(q, jnp.float32),
                                 h=jnp.zeros((), jnp.float32), kind=self.kind, left_traj=lt)


def _log_prior(prior: Optional[Mapping[str, float]]) -> tuple:
    if prior is None:
        return FitConfig().log_prior
    unknown = set(prior) - set(KINDS)
    if unknown:
        raise ValueError(f"prior: unknown kind(s) {sorted(unknown)}; accepted: {', '.join(KINDS)}")
    vals = np.array([float(prior.get(k, 0.0)) for k in KINDS])
    if not np.isfinite(vals).all() or (vals < 0).any() or vals.sum() <= 0:
        raise ValueError(f"prior: probabilities must be finite, >= 0 and not all 0, got {dict(prior)}")
    vals = vals / vals.sum()
    # A zero prior rules a kind out; a large finite penalty keeps the scores finite.
    return tuple(float(np.log(v)) if v > 0 else -1e30 for v in vals)


def fit_screw(left: ArrayLike, right: ArrayLike, *, prior: Optional[Mapping[str, float]] = None,
              sigma_pos: Optional[float] = None, sigma_rot: Optional[float] = None,
              n_iter: int = 25, min_motion_m: float = 1e-3,
              min_motion_rad: float = 1e-2,
              theta_degree: Optional[int] = FitConfig._field_defaults["theta_degree"],
              monotone_tol: Optional[float] = FitConfig._field_defaults["monotone_tol"]) -> ScrewFit:
    """Extract the screw axis of a demonstration by MAP over the three kinds.

    Args:
      left, right: ``(N, 4, 4)`` world poses of the left (reference) and right (acting)
        wrist, numpy or jax, ``N >= 3``.
      prior: kind -> prior probability (normalised here); default uniform.
      sigma_pos, sigma_rot: stated noise scales (m, rad per component) for the likelihood;
        ``None`` estimates them from the data (:func:`estimate_noise`, floored at 2 mm and
        1 degree).
      n_iter: LM iterations per stage.
      min_motion_m, min_motion_rad: a demonstration whose relative motion stays within
        these from frame 0 is rejected as "no motion".
      theta_degree: degree of the joint coordinate's polynomial in time (``FitConfig``);
        None fits one free value per frame.
      monotone_tol: rad, how far the revolute3d joint coordinate may step back between
        frames (``FitConfig``); None lets it run back and forth.

    Returns:
      :class:`ScrewFit`; its axis is in the left hand's frame at the first frame.

    Raises:
      ValueError: NaN/inf, non-rigid matrices, wrong shapes, mismatched lengths, fewer
        than 3 frames, or no relative motion.
    """
    L = validate_poses(left, "left")
    R = validate_poses(right, "right")
    if L.shape[0] != R.shape[0]:
        raise ValueError(f"left and right must have the same number of frames, got "
                         f"{L.shape[0]} and {R.shape[0]}")
    T_rel = _relative_np(L, R)
    dp = np.linalg.norm(T_rel[:, :3, 3] - T_rel[0, :3, 3], axis=1).max()
    R_rel = np.swapaxes(T_rel[0, :3, :3], 0, 1) @ T_rel[:, :3, :3]
    da = np.arccos(np.clip((np.trace(R_rel, axis1=1, axis2=2) - 1) / 2, -1, 1)).max()
    if dp < min_motion_m and da < min_motion_rad:
        raise ValueError(f"no motion: the right hand moves at most {dp * 1000:.3g} mm and "
                         f"{np.degrees(da):.3g} deg relative to the left hand (thresholds "
                         f"{min_motion_m * 1000:g} mm, {np.degrees(min_motion_rad):g} deg)")
    for nm, v in (("sigma_pos", sigma_pos), ("sigma_rot", sigma_rot)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise ValueError(f"{nm} must be a positive finite number or None, got {v!r}")
    if int(n_iter) < 1:
        raise ValueError(f"n_iter must be >= 1, got {n_iter}")
    if theta_degree is not None and (int(theta_degree) != theta_degree or theta_degree < 1):
        raise ValueError(f"theta_degree must be a positive integer or None, got {theta_degree!r}")
    if monotone_tol is not None and not (np.isfinite(monotone_tol) and monotone_tol > 0):
        raise ValueError(f"monotone_tol must be a positive finite number (rad) or None, got {monotone_tol!r}")
    cfg = FitConfig(sigma_pos=None if sigma_pos is None else float(sigma_pos),
                    sigma_rot=None if sigma_rot is None else float(sigma_rot),
                    n_iter=int(n_iter), log_prior=_log_prior(prior),
                    theta_degree=None if theta_degree is None else int(theta_degree),
                    monotone_tol=None if monotone_tol is None else float(monotone_tol))
    dtype = jnp.zeros(()).dtype  # float64 when jax_enable_x64 is on
    # Full float32 matmuls: a GPU's default (TF32) costs a least-squares fit ~3 digits.
    with jax.default_matmul_precision("highest"):
        fits, scores = fit_kinds_jit(jnp.asarray(T_rel, dtype), cfg)
    fits = {k: jax.tree.map(np.asarray, f) for k, f in fits.items()}
    scores = np.asarray(scores, np.float64)
    if not np.isfinite(scores).any():
        raise ValueError("fit failed: no model produced a finite score (degenerate input?)")
    post = np.exp(scores - scores.max())
    post /= post.sum()
    kind = KINDS[int(np.argmax(scores))]
    return ScrewFit(kind=kind, s_hat=fits[kind].s_hat, q=fits[kind].q,
                    scores={k: float(v) for k, v in zip(KINDS, scores)},
                    posterior={k: float(v) for k, v in zip(KINDS, post)},
                    fits=fits, T_rel=T_rel, T_left0=L[0], config=cfg)


class AxisUncertainty(NamedTuple):
    """Spread of a fitted axis under repeated demonstrations (:func:`axis_uncertainty`).

    direction_rad: rms angle (rad) between the refitted and the fitted direction (sign
    ignored); position_m: rms distance (m) from the fitted axis point ``q`` to the refitted
    lines, 0 for prismatic (a push has no line position). Both are frame-invariant, so they
    hold in the world frame too. n_samples: refits they were measured on.
    """

    direction_rad: float
    position_m: float
    n_samples: int


_FITTERS = {"prismatic": fit_prismatic, "revolute": fit_revolute, "revolute3d": fit_revolute3d}


@functools.partial(jax.jit, static_argnames=("kind", "cfg"))
def _refit_spread(key: Array, model: Array, sp: Array, sr: Array, kind: str, cfg: FitConfig):
    """Refit ``kind`` to noisy copies of ``model (N, 4, 4)`` for every key in ``key (K, 2)``."""
    from screwjax.noise import perturb_poses
    fit = _FITTERS[kind]
    fits = jax.vmap(lambda k: fit(perturb_poses(k, model, sp, sr), cfg, sp, sr))(key)
    return fits.s_hat, fits.q


def axis_uncertainty(fit: ScrewFit, kind: Optional[str] = None, n_samples: int = 32,
                     seed: int = 0) -> AxisUncertainty:
    """How well the demonstration determines its axis: a parametric bootstrap.

    The fitted model trajectory of ``kind`` (default: the MAP kind) gets fresh noise at the
    fit's own noise scales (``KindFit.sigma_pos`` m / ``sigma_rot`` rad per component, the
    scales its likelihood used) ``n_samples`` times, the same kind is refitted to every
    copy (one vmapped, jitted call), and the spread of the refitted axes about the fitted
    one is returned. A short push under centimetre noise (``cut``) gets a wide spread, a
    cap turned by a quarter turn a narrow one; CEM can start its search that wide
    (:func:`screwjax.finetune.sigma_from_uncertainty`).
    """
    kind = kind or fit.kind
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if int(n_samples) < 2:
        raise ValueError(f"n_samples must be >= 2, got {n_samples}")
    kf = fit.fits[kind]
    dt = jnp.zeros(()).dtype
    keys = jax.random.split(jax.random.PRNGKey(seed), int(n_samples))
    with jax.default_matmul_precision("highest"):  # as in fit_screw
        S, Q = _refit_spread(keys, jnp.asarray(kf.model, dt), jnp.asarray(kf.sigma_pos, dt),
                             jnp.asarray(kf.sigma_rot, dt), kind, fit.config)
    S, Q = np.asarray(S, np.float64), np.asarray(Q, np.float64)
    s0, q0 = np.asarray(kf.s_hat, np.float64), np.asarray(kf.q, np.float64)
    ok = np.isfinite(S).all(1) & np.isfinite(Q).all(1)
    if ok.sum() < 2:
        raise ValueError("axis_uncertainty: fewer than 2 refits were finite (degenerate fit?)")
    S, Q = S[ok], Q[ok]
    S /= np.linalg.norm(S, axis=1, keepdims=True)
    ang = np.arccos(np.clip(np.abs(S @ s0), 0.0, 1.0))
    pos = 0.0
    if kind != "prismatic":
        off = np.cross(q0 - Q, S)  # distance of the fitted point q from each refitted line
        pos = float(np.sqrt(np.mean(np.sum(off ** 2, 1))))
    return AxisUncertainty(direction_rad=float(np.sqrt(np.mean(ang ** 2))), position_m=pos,
                           n_samples=int(ok.sum()))


def _relative_np(L: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``inv(L_k) @ R_k`` in float64 numpy (host side, after validation)."""
    Rt = np.swapaxes(L[:, :3, :3], 1, 2)
    out = np.zeros_like(L)
    out[:, :3, :3] = Rt @ R[:, :3, :3]
    out[:, :3, 3] = np.einsum("kij,kj->ki", Rt, R[:, :3, 3] - L[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out
