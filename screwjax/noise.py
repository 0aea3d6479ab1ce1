"""Noise models for demonstrations (the paper's appendix "Robustness to Noisy Demonstrations").

Convention used everywhere in this project (state it when you report numbers):

- position noise: ``p' = p + n_p`` with ``n_p ~ N(0, sigma_pos^2 I_3)`` per component, in
  the frame the poses are expressed in (metres);
- orientation noise: ``R' = R exp([n_r])`` with ``n_r ~ N(0, sigma_rot^2 I_3)`` per
  component of a rotation vector (radians), applied in the *body* frame of each pose
  (the hand's own frame). The noise is isotropic, so body- and reference-frame
  perturbations have the same distribution; ``side="left"`` gives ``R' = exp([n_r]) R``.
  The total rotation angle is then chi-distributed with 3 dof: mean ``~1.6 sigma_rot``.

Optional temporal correlation (real hand trackers jitter smoothly): an AR(1) process
``n_k = rho n_{k-1} + sqrt(1 - rho^2) e_k`` keeps the per-frame marginal ``N(0, sigma^2)``.

All functions are pure, jit-able and vmap-able over keys and trajectories.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from screwjax import lie

__all__ = ["NoiseLevel", "PAPER_LEVELS", "gaussian_sequence", "perturb_poses", "perturb_demo"]


class NoiseLevel(NamedTuple):
    """One noise level: ``sigma_pos`` in metres, ``sigma_rot`` in radians (per component)."""

    sigma_pos: float
    sigma_rot: float


# Paper, appendix Table: levels 1-5, pos N(0, 1.0..3.0 cm), orn N(0, 2.5..12.5 deg).
PAPER_LEVELS: tuple[NoiseLevel, ...] = tuple(
    NoiseLevel(cm / 100.0, math.radians(deg))
    for cm, deg in [(1.0, 2.5), (1.5, 5.0), (2.0, 7.5), (2.5, 10.0), (3.0, 12.5)]
)


def gaussian_sequence(key: Array, shape: tuple[int, ...], sigma: ArrayLike, rho: ArrayLike = 0.0,
                      dtype=None) -> Array:
    """Noise ``(N, ...)`` with marginal ``N(0, sigma^2)`` and AR(1) correlation ``rho`` along axis 0.

    ``rho = 0`` gives i.i.d. samples. ``shape[0]`` is the time axis (frames).
    """
    dtype = dtype or jnp.zeros(()).dtype
    e = jax.random.normal(key, shape, dtype)
    rho = jnp.asarray(rho, dtype)
    keep = jnp.sqrt(jnp.maximum(1.0 - rho * rho, 0.0))

    def step(prev, ek):
        nk = rho * prev + keep * ek
        return nk, nk

    # The first sample is already stationary, so every frame has the same marginal.
    _, rest = jax.lax.scan(step, e[0], e[1:])
    return jnp.asarray(sigma, dtype) * jnp.concatenate([e[:1], rest], 0)


def perturb_poses(key: Array, T: ArrayLike, sigma_pos: ArrayLike, sigma_rot: ArrayLike,
                  rho: ArrayLike = 0.0, side: str = "right") -> Array:
    """Add position and orientation noise to a pose trajectory.

    Args:
      key: PRNG key.
      T: ``(N, 4, 4)`` poses (any frame; the noise is added in that frame / the body frame).
      sigma_pos: per-component position sigma, metres.
      sigma_rot: per-component rotation-vector sigma, radians.
      rho: AR(1) correlation between consecutive frames (0 = independent frames).
      side: ``"right"`` -> ``R exp([n])`` (body frame), ``"left"`` -> ``exp([n]) R``.

    Returns:
      ``(N, 4, 4)`` noisy rigid transforms (rotations stay exactly orthonormal).
    """
    T = jnp.asarray(T)
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    kp, kr = jax.random.split(key)
    n = T.shape[0]
    n_p = gaussian_sequence(kp, (n, 3), sigma_pos, rho, T.dtype)
    n_r = gaussian_sequence(kr, (n, 3), sigma_rot, rho, T.dtype)
    dR = lie.exp_so3(n_r)
    R = T[:, :3, :3]
    R_noisy = R @ dR if side == "right" else dR @ R
    return lie.make_se3(R_noisy, T[:, :3, 3] + n_p)


def perturb_demo(key: Array, left: ArrayLike, right: ArrayLike, sigma_pos: ArrayLike,
                 sigma_rot: ArrayLike, rho: ArrayLike = 0.0) -> tuple[Array, Array]:
    """Independent tracker noise on both wrists' world poses ``(N, 4, 4)`` each.

    Note the relative motion ``inv(left) @ right`` then carries about ``sqrt(2)`` times the
    orientation noise, and the left hand's orientation noise also moves the right hand's
    relative *position* by the lever arm ``|p_r - p_l| * angle``. Returns ``(left', right')``.
    """
    kl, kr = jax.random.split(key)
    return (perturb_poses(kl, left, sigma_pos, sigma_rot, rho),
            perturb_poses(kr, right, sigma_pos, sigma_rot, rho))
