"""Screw axes, screw actions and waypoints (paper eqs. 1 and 3, section IV-C).

A screw axis is ``(s_hat, q, h)``: unit direction ``s_hat``, any point ``q`` on the line
(metres) and pitch ``h`` (m/rad). Three joint kinds are used (paper section III):

- ``prismatic``: pure translation along ``s_hat`` (``h = inf``; ``q`` only places the line);
- ``revolute``: pure rotation about the line (``h = 0``);
- ``revolute3d``: the right hand's *position* rotates about the line while its
  *orientation* stays fixed (stirring).

Kinds are also coded as integers (:data:`KIND_CODES`) so jit-compiled code can branch
with ``jnp.where`` / ``lax.switch`` instead of Python strings.
"""
from __future__ import annotations

from typing import Optional

import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array
from jax.typing import ArrayLike

from screwjax import lie

KINDS = ("prismatic", "revolute", "revolute3d")
KIND_CODES = {k: i for i, k in enumerate(KINDS)}


def kind_code(kind: str) -> int:
    """Integer code of a joint kind; raises ``ValueError`` listing the accepted kinds."""
    if kind not in KIND_CODES:
        raise ValueError(f"unknown screw kind {kind!r}; accepted: {', '.join(KINDS)}")
    return KIND_CODES[kind]


def normalize(v: ArrayLike, eps: float = 1e-12) -> Array:
    """Unit vector along the last axis; zero vectors stay (near) zero instead of NaN."""
    v = jnp.asarray(v)
    n = jnp.linalg.norm(v, axis=-1, keepdims=True)
    return v / jnp.maximum(n, eps)


def screw_to_twist(s_hat: ArrayLike, q: ArrayLike, h: ArrayLike = 0.0) -> Array:
    """Unit twist of a finite-pitch screw: ``S = (s, -s x q + h s)`` (paper eq. 1).

    ``s_hat (..., 3)`` unit, ``q (..., 3)`` m, ``h (...)`` m/rad -> ``(..., 6)``.
    """
    s = jnp.asarray(s_hat)
    q = jnp.asarray(q, s.dtype)
    h = jnp.asarray(h, s.dtype)[..., None]
    return jnp.concatenate([s, -jnp.cross(s, q) + h * s], -1)


def prismatic_twist(s_hat: ArrayLike) -> Array:
    """Unit twist of a pure translation along ``s_hat``: ``S = (0, s)``. ``(..., 6)``."""
    s = jnp.asarray(s_hat)
    return jnp.concatenate([jnp.zeros_like(s), s], -1)


def twist_to_screw(xi: ArrayLike) -> tuple[Array, Array, Array, Array]:
    """Exponential coordinates ``xi = S theta`` -> ``(s_hat, q, h, theta)`` (Lynch & Park 3.3.3).

    For ``|omega| > 0``: ``s = omega/|omega|``, ``theta = |omega|``, ``h = s.v/theta``,
    ``q = s x v / theta`` (paper eq. 3; the point of the line closest to the origin).
    For pure translation: ``s = v/|v|``, ``theta = |v|``, ``h = inf``, ``q = 0``.
    """
    xi = jnp.asarray(xi)
    w, v = xi[..., :3], xi[..., 3:]
    tw = jnp.linalg.norm(w, axis=-1)
    tv = jnp.linalg.norm(v, axis=-1)
    rot = tw > 1e-9
    t = jnp.where(rot, tw, jnp.maximum(tv, 1e-30))
    s = jnp.where(rot[..., None], w, v) / t[..., None]
    q = jnp.where(rot[..., None], jnp.cross(s, v) / t[..., None], 0.0)
    h = jnp.where(rot, jnp.sum(s * v, -1) / t, jnp.inf)
    return s, q, h, t


def plucker(s_hat: ArrayLike, q: ArrayLike) -> tuple[Array, Array]:
    """Plücker coordinates ``(s_hat, m = q x s_hat)`` of the line through ``q`` along ``s_hat``."""
    s = jnp.asarray(s_hat)
    return s, jnp.cross(jnp.asarray(q, s.dtype), s)


def plucker_to_point(s_hat: ArrayLike, m: ArrayLike) -> Array:
    """Point of the line closest to the origin: ``s_hat x m`` (``s_hat`` unit). ``(..., 3)`` m."""
    return jnp.cross(jnp.asarray(s_hat), jnp.asarray(m))


def closest_point_to(s_hat: ArrayLike, q: ArrayLike, p: ArrayLike) -> Array:
    """Point of the line ``(s_hat, q)`` closest to ``p`` (a canonical ``q`` near ``p``)."""
    s = normalize(s_hat)
    q = jnp.asarray(q, s.dtype)
    d = jnp.asarray(p, s.dtype) - q
    return q + jnp.sum(d * s, -1, keepdims=True) * s


def transform_axis(T: ArrayLike, s_hat: ArrayLike, q: ArrayLike) -> tuple[Array, Array]:
    """Express the line ``(s_hat, q)`` given in frame B in frame A, with ``T = T_AB``."""
    T = jnp.asarray(T)
    R, p = T[..., :3, :3], T[..., :3, 3]
    s = jnp.einsum("...ij,...j->...i", R, jnp.asarray(s_hat, T.dtype))
    qa = jnp.einsum("...ij,...j->...i", R, jnp.asarray(q, T.dtype)) + p
    return s, qa


def screw_waypoints(kind: int | ArrayLike, s_hat: ArrayLike, q: ArrayLike, T0: ArrayLike,
                    theta: ArrayLike, h: ArrayLike = 0.0) -> Array:
    """Relative poses ``T_k = exp([S] theta_k) T0`` along a screw (paper section IV-C).

    Args:
      kind: integer code (:data:`KIND_CODES`); may be a traced scalar.
      s_hat: ``(3,)`` axis direction in the reference (left-hand) frame.
      q: ``(3,)`` point on the axis in the reference frame, metres.
      T0: ``(4, 4)`` initial pose of the moving (right) hand in the reference frame.
      theta: ``(K,)`` joint displacements: metres for prismatic, radians otherwise.
      h: pitch (m/rad) for ``revolute`` (0 = pure rotation).

    Returns:
      ``(K, 4, 4)`` poses of the moving hand in the reference frame. ``revolute3d`` keeps
      the orientation of ``T0`` and moves only its position about the axis.
    """
    s = normalize(s_hat)
    T0 = jnp.asarray(T0, s.dtype)
    theta = jnp.asarray(theta, s.dtype)
    S_rev = screw_to_twist(s, q, h)
    S_pri = prismatic_twist(s)
    kind = jnp.asarray(kind)
    S = jnp.where(kind == KIND_CODES["prismatic"], S_pri, S_rev)
    G = lie.exp_se3(S[None, :] * theta[:, None])  # (K, 4, 4)
    Tk = G @ T0
    keep_R = kind == KIND_CODES["revolute3d"]
    R = jnp.where(keep_R, jnp.broadcast_to(T0[:3, :3], Tk[:, :3, :3].shape), Tk[:, :3, :3])
    return lie.make_se3(R, Tk[:, :3, 3])


@struct.dataclass
class ScrewAxis:
    """A screw axis ``(s_hat, q, h)`` of a given kind. Arrays may carry batch axes."""

    s_hat: Array  # (..., 3) unit direction
    q: Array  # (..., 3) point on the axis, metres
    h: Array = struct.field(default_factory=lambda: jnp.zeros(()))  # pitch, m/rad
    kind: str = struct.field(pytree_node=False, default="revolute")

    def twist(self) -> Array:
        """Unit twist ``(..., 6)``: :func:`prismatic_twist` or :func:`screw_to_twist`."""
        if self.kind == "prismatic":
            return prismatic_twist(self.s_hat)
        return screw_to_twist(self.s_hat, self.q, self.h)

    def plucker(self) -> tuple[Array, Array]:
        """``(s_hat, m = q x s_hat)``: the axis line's Plücker coordinates (unit, m)."""
        return plucker(self.s_hat, self.q)


@struct.dataclass
class ScrewAction:
    """The paper's screw action ``sigma = (g_l, g_r, S, tau_l)``.

    Attributes:
      g_l, g_r: ``(..., 3)`` grasp points of the left and right hand, metres, in the
        frame the action is expressed in (the world / robot base frame in simulation).
      s_hat, q: the screw axis in the same frame (``q`` in metres).
      h: pitch (m/rad; 0 for revolute and revolute3d, ignored for prismatic).
      kind: ``"prismatic"``, ``"revolute"`` or ``"revolute3d"`` (static).
      left_traj: optional ``(..., K, 4, 4)`` poses of the left hand during the motion;
        ``None`` means the left hand holds still.
    """

    g_l: Array
    g_r: Array
    s_hat: Array
    q: Array
    h: Array = struct.field(default_factory=lambda: jnp.zeros(()))
    kind: str = struct.field(pytree_node=False, default="revolute")
    left_traj: Optional[Array] = None

    @property
    def axis(self) -> ScrewAxis:
        """The action's screw axis without its grasp points."""
        return ScrewAxis(self.s_hat, self.q, self.h, self.kind)

    def to_dict(self) -> dict:
        """JSON-friendly dict (lists of floats) of an unbatched action."""
        out = {"kind": self.kind}
        for k in ("g_l", "g_r", "s_hat", "q", "h"):
            out[k] = np.asarray(getattr(self, k)).tolist()
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "ScrewAction":
        """The inverse of :meth:`to_dict` (``s_hat`` renormalised, ``h`` 0 if absent); raises
        ``ValueError`` for an unknown ``kind``."""
        kind_code(d["kind"])
        return cls(g_l=jnp.asarray(d["g_l"], jnp.float32), g_r=jnp.asarray(d["g_r"], jnp.float32),
                   s_hat=normalize(jnp.asarray(d["s_hat"], jnp.float32)),
                   q=jnp.asarray(d["q"], jnp.float32), h=jnp.asarray(d.get("h", 0.0), jnp.float32),
                   kind=d["kind"])


def validate_axis(s_hat, q, name: str = "axis") -> None:
    """Raise ``ValueError`` for NaN/inf, zero-length or non-unit directions (host-side check).

    ``s_hat`` must be a unit vector (within 1e-3): a longer one would scale every rotation
    angle and, in CEM's Plücker parameterisation, move the line (``q = s x m``)."""
    s = np.asarray(s_hat, dtype=np.float64)
    qq = np.asarray(q, dtype=np.float64)
    if s.shape[-1:] != (3,) or qq.shape[-1:] != (3,):
        raise ValueError(f"{name}: s_hat and q must have a last axis of size 3, got {s.shape} and {qq.shape}")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(qq))):
        raise ValueError(f"{name}: s_hat and q must be finite (got NaN or inf)")
    norm = np.linalg.norm(s, axis=-1)
    if np.any(norm < 1e-9):
        raise ValueError(f"{name}: s_hat has zero length; give a direction such as [0, 0, 1]")
    if np.any(np.abs(norm - 1.0) > 1e-3):
        bad = float(np.ravel(norm)[np.argmax(np.abs(np.ravel(norm) - 1.0))])
        raise ValueError(f"{name}: s_hat must be a unit vector, got length {bad:.4g}; normalise it "
                         f"(s_hat / |s_hat|, as ScrewAction.from_dict does)")



def perturb_axis(s_hat, q, deg: float, cm: float, rng: np.random.Generator,
                 pivot=None) -> tuple[np.ndarray, np.ndarray]:
    """Rotate ``s_hat`` by ``deg`` degrees about a random axis normal to it and shift ``q``
    by ``cm`` centimetres in a random direction normal to ``s_hat`` (host side, numpy).

    The line turns about its point ``q``: the axis point as given (default), or with
    ``pivot`` ``(3,)`` (m, the frame of ``q``, e.g. the right grasp) the line's point nearest
    it. Where the tilted line passes the hand depends on that choice: a tilt ``a`` about a
    point ``L`` metres along the axis from the hand's foot moves the line there by about
    ``L sin a``. The shift is normal to the original direction, so the tilted line passes
    ``d cos a`` to ``d`` from the pivot. The random draws do not depend on ``pivot``.

    Returns ``(s_hat', q')`` as float64 arrays ``(3,)``.
    """
    s = np.asarray(s_hat, np.float64)
    s = s / np.linalg.norm(s)
    qq = np.asarray(q, np.float64)
    if pivot is not None:
        qq = qq + np.dot(np.asarray(pivot, np.float64) - qq, s) * s
    def normal_dir():
        v = rng.normal(size=3)
        v -= v.dot(s) * s
        return v / np.linalg.norm(v)
    a = normal_dir()
    th = np.radians(deg)
    s2 = np.cos(th) * s + np.sin(th) * np.cross(a, s)  # a is normal to s: a rotation about a
    return s2 / np.linalg.norm(s2), qq + (cm / 100.0) * normal_dir()


def perturbation_grid(true: "ScrewAction", angles_deg, offsets_cm, directions: int,
                      rng: np.random.Generator, pivot: str = "axis") -> tuple["ScrewAction", list[tuple[float, float]]]:
    """Screw actions around a true one: for each tilt ``a`` in ``angles_deg`` (deg) and shift
    ``d`` in ``offsets_cm`` (cm; a prismatic action only takes 0), ``directions`` copies of
    the true axis tilted by exactly ``a`` and its point shifted by exactly ``d`` in random
    directions normal to it (:func:`perturb_axis`); grasps stay the true ones (world frame).
    ``pivot``: the tilt turns the line about the true ``q`` (``"axis"``) or about its point
    nearest the right grasp ``g_r`` (``"grasp"``, where the hand meets the axis).

    Returns the batched action (``B = cells x directions``, cell-major) and the ``(a, d)`` of
    each of its rows.
    """
    if pivot not in ("axis", "grasp"):
        raise ValueError(f"pivot must be 'axis' or 'grasp', got {pivot!r}")
    at = None if pivot == "axis" else np.asarray(true.g_r)
    offs = [0.0] if true.kind == "prismatic" else list(offsets_cm)
    rows, cells = [], []
    for ang in angles_deg:
        for off in offs:
            rows += [perturb_axis(true.s_hat, true.q, ang, off, rng, at) for _ in range(directions)]
            cells += [(float(ang), float(off))] * directions
    s = jnp.asarray(np.stack([x[0] for x in rows]), jnp.float32)
    q = jnp.asarray(np.stack([x[1] for x in rows]), jnp.float32)
    return true.replace(s_hat=s, q=q), cells
