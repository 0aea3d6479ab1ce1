"""Errors between screw axes: sign-invariant angle and line-to-line distance.

All functions are jit-able and batched over any leading axes. Axes are lines
``(s_hat, q)``: a direction ``s_hat (..., 3)`` (need not be unit; it is normalised) and
a point ``q (..., 3)`` on the line, in metres, both in the same frame.

Prismatic axes: a pure translation only fixes the *direction* of the line; where the
line lies is arbitrary (any parallel line generates the same motion). For prismatic
axes report :func:`axis_angle_error_deg` only; :func:`line_distance` between two
prismatic axes measures nothing physical (the sweep stores ``null`` for it).
"""
from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["axis_angle_error_deg", "line_distance", "offset_at_point", "PARALLEL_EPS"]

# |s1 x s2| below this (i.e. angle below ~1e-6 rad) counts as parallel: the skew-line
# formula divides by |s1 x s2|, which float32 (about 1e-7 relative) no longer resolves there.
PARALLEL_EPS = 1e-6


def _unit(v: Array) -> Array:
    """``v / |v|``; a zero-length ``v`` (no direction) becomes NaN, so that an error
    against it reads as undefined instead of as a perfect 0 (host-side checks such as
    ``screw.validate_axis`` refuse such input before it gets here)."""
    n = jnp.linalg.norm(v, axis=-1, keepdims=True)
    return jnp.where(n > 0, v / jnp.where(n > 0, n, 1.0), jnp.nan)


def axis_angle_error_deg(s1: ArrayLike, s2: ArrayLike) -> Array:
    """Angle between two axis directions ignoring sign, ``arccos(|s1 . s2|)``, in degrees.

    ``s1, s2 (..., 3)`` (any length, normalised here) -> ``(...)`` in ``[0, 90]`` degrees;
    NaN where either direction has zero length (it has no angle).
    Computed as ``atan2(|s1 x s2|, |s1 . s2|)``: ``arccos`` near 1 reads small angles low in
    float32 (0.01 deg as 0, 0.1 deg 3 % low).
    """
    a = _unit(jnp.asarray(s1))
    b = _unit(jnp.asarray(s2, a.dtype))
    sin = jnp.linalg.norm(jnp.cross(a, b), axis=-1)
    return jnp.degrees(jnp.arctan2(sin, jnp.abs(jnp.sum(a * b, -1))))


def _parallel_distance(s1: Array, q1: Array, q2: Array) -> Array:
    """Distance between parallel lines: the part of ``q2 - q1`` perpendicular to ``s1``."""
    return jnp.linalg.norm(jnp.cross(s1, q2 - q1), axis=-1)


def _skew_distance(s1: Array, q1: Array, s2: Array, q2: Array, cross_norm: Array) -> Array:
    """Distance of non-parallel lines: the reciprocal product ``|s1 . m2 + s2 . m1|`` (with
    ``m_i = q_i x s_i``) over ``|s1 x s2|``, evaluated as ``|(q2 - q1) . (s1 x s2)| / |s1 x s2|``
    (the same quantity; subtracting the points first avoids cancelling two terms of size
    ``|q|``, which costs float32 centimetres between nearly parallel lines)."""
    return jnp.abs(jnp.sum((q2 - q1) * jnp.cross(s1, s2), -1)) / cross_norm


def line_distance(s1: ArrayLike, q1: ArrayLike, s2: ArrayLike, q2: ArrayLike) -> Array:
    """Shortest distance between two lines in metres, from Plücker coordinates.

    Lines ``(s_i, q_i)``: ``s_i (..., 3)`` directions, ``q_i (..., 3)`` points (m), same
    frame. With ``m_i = q_i x s_i`` (unit ``s_i``) the distance of skew lines is the
    reciprocal product ``|s1.m2 + s2.m1|`` over ``|s1 x s2|``; (anti)parallel lines,
    where that ratio is 0/0, use ``|s1 x (q2 - q1)|``. Returns ``(...)`` metres; NaN where
    either direction has zero length.
    """
    s1 = _unit(jnp.asarray(s1))
    dt = s1.dtype
    s2 = _unit(jnp.asarray(s2, dt))
    q1 = jnp.asarray(q1, dt)
    q2 = jnp.asarray(q2, dt)
    cross_norm = jnp.linalg.norm(jnp.cross(s1, s2), axis=-1)
    parallel = cross_norm < PARALLEL_EPS
    # Double where: the skew branch must not see a zero denominator even when unused.
    safe = jnp.where(parallel, jnp.ones_like(cross_norm), cross_norm)
    return jnp.where(parallel, _parallel_distance(s1, q1, q2),
                     _skew_distance(s1, q1, s2, q2, safe))


def offset_at_point(s_est: ArrayLike, q_est: ArrayLike, s_true: ArrayLike, q_true: ArrayLike,
                    p: ArrayLike) -> Array:
    """Distance (m) from the true axis' point nearest ``p`` to the estimated line.

    A stricter companion of :func:`line_distance`: skew lines can pass close to each
    other far from where the hand is, while this measures the error *at* the grasp
    ``p (..., 3)`` (m), e.g. the right hand's initial position. Shapes ``(..., 3)`` -> ``(...)``;
    NaN where either direction has zero length.
    """
    se = _unit(jnp.asarray(s_est))
    dt = se.dtype
    st = _unit(jnp.asarray(s_true, dt))
    qt = jnp.asarray(q_true, dt)
    p = jnp.asarray(p, dt)
    foot = qt + jnp.sum((p - qt) * st, -1, keepdims=True) * st
    return jnp.linalg.norm(jnp.cross(se, foot - jnp.asarray(q_est, dt)), axis=-1)
