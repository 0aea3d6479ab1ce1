"""SO(3) and SE(3): hat/vee, exponential, logarithm, adjoint (paper eqs. 1-2).

Conventions (Lynch & Park, *Modern Robotics*):
- a twist ``xi`` is ordered ``(omega, v)``: angular part first (rad), then linear (m);
- ``T`` is a homogeneous transform ``(..., 4, 4)``; rotations are ``(..., 3, 3)``.

Every function is jit-able, batched over any leading axes and keeps the input dtype
(float32 or float64). Small-angle and near-pi cases use series expansions or the
symmetric part of ``R`` instead of dividing by ``sin(theta)``, so results stay finite
and accurate at ``theta = 0`` and ``theta = pi``.
"""
from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = [
    "hat_so3", "vee_so3", "hat_se3", "vee_se3", "exp_so3", "log_so3", "exp_se3",
    "log_se3", "adjoint", "inv_se3", "make_se3", "rot_axis_angle",
]

# Below this angle (rad) the closed forms are replaced by Taylor series.
_SMALL = 1e-3
# (t - sin t) / t^3 cancels badly well above _SMALL (float32 keeps ~3 digits at 1e-2), so it has
# its own, longer series below this angle (truncation ~t^10 / 6e9, below float64 resolution).
_SMALL_C = 0.3


def _as_float(x: ArrayLike) -> Array:
    x = jnp.asarray(x)
    if not jnp.issubdtype(x.dtype, jnp.floating):
        x = x.astype(jnp.float32)
    return x


def hat_so3(w: ArrayLike) -> Array:
    """Skew-symmetric matrix ``[w]`` with ``[w] u = w x u``. ``(..., 3) -> (..., 3, 3)``."""
    w = _as_float(w)
    z = jnp.zeros_like(w[..., 0])
    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    return jnp.stack([
        jnp.stack([z, -wz, wy], -1),
        jnp.stack([wz, z, -wx], -1),
        jnp.stack([-wy, wx, z], -1),
    ], -2)


def vee_so3(W: ArrayLike) -> Array:
    """Inverse of :func:`hat_so3` (uses the antisymmetric part). ``(..., 3, 3) -> (..., 3)``."""
    W = _as_float(W)
    return 0.5 * jnp.stack([
        W[..., 2, 1] - W[..., 1, 2],
        W[..., 0, 2] - W[..., 2, 0],
        W[..., 1, 0] - W[..., 0, 1],
    ], -1)


def hat_se3(xi: ArrayLike) -> Array:
    """Twist ``(omega, v)`` -> ``[xi] = [[ [omega], v ], [0, 0]]``. ``(..., 6) -> (..., 4, 4)``."""
    xi = _as_float(xi)
    top = jnp.concatenate([hat_so3(xi[..., :3]), xi[..., 3:, None]], -1)
    bottom = jnp.zeros(xi.shape[:-1] + (1, 4), xi.dtype)
    return jnp.concatenate([top, bottom], -2)


def vee_se3(X: ArrayLike) -> Array:
    """Inverse of :func:`hat_se3`. ``(..., 4, 4) -> (..., 6)`` ordered ``(omega, v)``."""
    X = _as_float(X)
    return jnp.concatenate([vee_so3(X[..., :3, :3]), X[..., :3, 3]], -1)


def _angle_coeffs(theta: Array):
    """``sin(t)/t``, ``(1-cos t)/t^2``, ``(t - sin t)/t^3`` with small-angle series."""
    small = theta < _SMALL
    t = jnp.where(small, jnp.ones_like(theta), theta)
    t2 = theta * theta
    a = jnp.where(small, 1.0 - t2 / 6.0, jnp.sin(t) / t)
    # 1 - cos t = 2 sin^2(t/2): no cancellation near 0.
    half = jnp.sin(0.5 * t) / (0.5 * t)
    b = jnp.where(small, 0.5 - t2 / 24.0, 0.5 * half * half)
    small_c = theta < _SMALL_C
    tc = jnp.where(small_c, jnp.ones_like(theta), theta)
    series_c = 1.0 / 6.0 + t2 * (-1.0 / 120.0 + t2 * (1.0 / 5040.0 + t2 * (-1.0 / 362880.0 + t2 / 39916800.0)))
    c = jnp.where(small_c, series_c, (tc - jnp.sin(tc)) / (tc * tc * tc))
    return a, b, c


def exp_so3(w: ArrayLike) -> Array:
    """Rodrigues' formula: rotation vector ``w`` (rad) -> ``R``. ``(..., 3) -> (..., 3, 3)``."""
    w = _as_float(w)
    theta = jnp.linalg.norm(w, axis=-1)
    a, b, _ = _angle_coeffs(theta)
    W = hat_so3(w)
    eye = jnp.eye(3, dtype=w.dtype)
    return eye + a[..., None, None] * W + b[..., None, None] * (W @ W)


def log_so3(R: ArrayLike) -> Array:
    """Rotation matrix -> rotation vector ``w`` with ``|w|`` in ``[0, pi]`` (rad).

    ``(..., 3, 3) -> (..., 3)``. Near ``pi`` the axis comes from the symmetric part
    ``(R + R^T)/2 - cos(t) I = (1 - cos t) a a^T``; its sign from the antisymmetric part.
    """
    R = _as_float(R)
    dt = R.dtype
    skew = vee_so3(R)  # = sin(t) a
    sin_t = jnp.linalg.norm(skew, axis=-1)
    cos_t = jnp.clip(0.5 * (jnp.trace(R, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    theta = jnp.arctan2(sin_t, cos_t)

    # Generic and small-angle branch: w = theta / sin(theta) * skew.
    small = theta < _SMALL
    s_safe = jnp.where(small, jnp.ones_like(sin_t), sin_t)
    factor = jnp.where(small, 1.0 + theta * theta / 6.0, theta / s_safe)
    w_generic = factor[..., None] * skew

    # Near-pi branch.
    sym = 0.5 * (R + jnp.swapaxes(R, -1, -2)) - cos_t[..., None, None] * jnp.eye(3, dtype=dt)
    one_m_cos = jnp.maximum(1.0 - cos_t, 1e-12)
    aat = sym / one_m_cos[..., None, None]
    diag = jnp.diagonal(aat, axis1=-2, axis2=-1)
    i = jnp.argmax(diag, axis=-1)
    col = jnp.take_along_axis(aat, i[..., None, None].repeat(3, -1), axis=-1)[..., 0]
    # col = a_i * a; normalise.
    a = col / jnp.maximum(jnp.linalg.norm(col, axis=-1, keepdims=True), 1e-12)
    sign = jnp.where(jnp.sum(a * skew, -1) < 0, -1.0, 1.0).astype(dt)
    w_pi = (sign * theta)[..., None] * a

    near_pi = theta > 2.0
    return jnp.where(near_pi[..., None], w_pi, w_generic)


def exp_se3(xi: ArrayLike) -> Array:
    """Twist ``xi = (omega, v)`` (rad, m) -> ``T = exp([xi])``. ``(..., 6) -> (..., 4, 4)``."""
    xi = _as_float(xi)
    w, v = xi[..., :3], xi[..., 3:]
    theta = jnp.linalg.norm(w, axis=-1)
    a, b, c = _angle_coeffs(theta)
    W = hat_so3(w)
    W2 = W @ W
    eye = jnp.eye(3, dtype=xi.dtype)
    R = eye + a[..., None, None] * W + b[..., None, None] * W2
    V = eye + b[..., None, None] * W + c[..., None, None] * W2
    p = jnp.einsum("...ij,...j->...i", V, v)
    return make_se3(R, p)


def log_se3(T: ArrayLike) -> Array:
    """``T`` -> twist ``xi = (omega, v)`` with ``exp_se3(xi) = T`` and ``|omega| <= pi``.

    ``(..., 4, 4) -> (..., 6)``.
    """
    T = _as_float(T)
    w = log_so3(T[..., :3, :3])
    p = T[..., :3, 3]
    theta = jnp.linalg.norm(w, axis=-1)
    small = theta < _SMALL
    t = jnp.where(small, jnp.ones_like(theta), theta)
    # V^-1 = I - W/2 + k W^2, k = 1/t^2 - cot(t/2)/(2t); series 1/12 + t^2/720.
    half = jnp.where(small, jnp.ones_like(t), 0.5 * t)
    k = jnp.where(small, 1.0 / 12.0 + theta * theta / 720.0,
                  1.0 / (t * t) - jnp.cos(half) / jnp.sin(half) / (2.0 * t))
    W = hat_so3(w)
    eye = jnp.eye(3, dtype=T.dtype)
    Vinv = eye - 0.5 * W + k[..., None, None] * (W @ W)
    v = jnp.einsum("...ij,...j->...i", Vinv, p)
    return jnp.concatenate([w, v], -1)


def make_se3(R: ArrayLike, p: ArrayLike) -> Array:
    """Assemble ``T`` from ``R (..., 3, 3)`` and ``p (..., 3)`` (m)."""
    R = _as_float(R)
    p = jnp.asarray(p, R.dtype)
    R, p = jnp.broadcast_arrays(R, p[..., None, :].repeat(3, -2))
    p = p[..., 0, :]
    top = jnp.concatenate([R, p[..., :, None]], -1)
    bottom = jnp.broadcast_to(jnp.array([0, 0, 0, 1], R.dtype), R.shape[:-2] + (1, 4))
    return jnp.concatenate([top, bottom], -2)


def inv_se3(T: ArrayLike) -> Array:
    """Inverse of a rigid transform without a general matrix inverse. ``(..., 4, 4)``."""
    T = _as_float(T)
    Rt = jnp.swapaxes(T[..., :3, :3], -1, -2)
    return make_se3(Rt, -jnp.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def adjoint(T: ArrayLike) -> Array:
    """Adjoint ``[Ad_T] = [[R, 0], [[p] R, R]]`` mapping twists ``(omega, v)``. ``(..., 6, 6)``."""
    T = _as_float(T)
    R, p = T[..., :3, :3], T[..., :3, 3]
    z = jnp.zeros_like(R)
    top = jnp.concatenate([R, z], -1)
    bottom = jnp.concatenate([hat_so3(p) @ R, R], -1)
    return jnp.concatenate([top, bottom], -2)


def rot_axis_angle(axis: ArrayLike, angle: ArrayLike) -> Array:
    """Rotation about a (not necessarily unit) ``axis (..., 3)`` by ``angle (...)`` rad."""
    axis = _as_float(axis)
    axis = axis / jnp.linalg.norm(axis, axis=-1, keepdims=True)
    return exp_so3(axis * jnp.asarray(angle, axis.dtype)[..., None])
