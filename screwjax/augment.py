"""Geometric augmentation of (point cloud, contact labels, screw axis) examples.

Every function here is pure JAX and works on one example; batches are made with
``jax.vmap`` over per-sample PRNG keys (:func:`augment_batch`), so each batch is freshly
augmented on the device inside the jitted training step.

One example is ``cloud (N, 3)`` float32 metres in the world frame (z up), ``labels (N,)``
int32 contact labels (0 none, 1 left grasp, 2 right grasp) and the screw axis
``s_hat (3,)`` (unit) and ``q (3,)`` (metres) in the same frame. A rigid motion + scaling
``p -> c + t + k R (p - c)`` about the cloud centroid ``c`` moves the points and, with the
same numbers, the axis: ``s_hat -> R s_hat`` and ``q -> c + t + k R (q - c)``. Labels follow
their points (a subsample takes the same indices).
"""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array


@dataclasses.dataclass(frozen=True)
class AugmentConfig:
    """Ranges of the random transform (all about the cloud centroid; world z is up).

    Attributes:
      yaw_range: yaw about world z drawn from ``[-yaw_range/2, yaw_range/2]`` rad
        (``2*pi`` = full circle, the default).
      max_tilt: tilt angle, uniform in ``[0, max_tilt]`` rad about a random horizontal axis
        (objects stand roughly upright, so tilts stay small).
      translate_xy, translate_z: uniform translation ranges ``+-`` metres.
      scale_prob, scale_min, scale_max: with probability ``scale_prob`` scale by a factor
        log-uniform in ``[scale_min, scale_max]`` (the authors' 25 %, 0.8-1.25).
      jitter_sigma, jitter_clip: per-point Gaussian noise (metres), clipped; the axis is
        not jittered (noise is a sensor effect, not an object change).
    """

    yaw_range: float = 2 * math.pi
    max_tilt: float = 0.2
    translate_xy: float = 0.10
    translate_z: float = 0.02
    scale_prob: float = 0.25
    scale_min: float = 0.8
    scale_max: float = 1.25
    jitter_sigma: float = 0.002
    jitter_clip: float = 0.005

    def to_dict(self) -> dict:
        """JSON-ready settings (stored with a training config)."""
        return dataclasses.asdict(self)


NO_AUGMENT = AugmentConfig(yaw_range=0.0, max_tilt=0.0, translate_xy=0.0, translate_z=0.0,
                           scale_prob=0.0, jitter_sigma=0.0)


def rot_z(yaw: Array) -> Array:
    """Rotation about world z by ``yaw`` rad. ``() -> (3, 3)``."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    z, o = jnp.zeros_like(yaw), jnp.ones_like(yaw)
    return jnp.stack([jnp.stack([c, -s, z]), jnp.stack([s, c, z]), jnp.stack([z, z, o])])


def rot_axis(axis: Array, angle: Array) -> Array:
    """Rodrigues rotation about unit ``axis (3,)`` by ``angle`` rad. ``(3, 3)``."""
    k = axis / jnp.maximum(jnp.linalg.norm(axis), 1e-12)
    K = jnp.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]], dtype=k.dtype)
    return jnp.eye(3, dtype=k.dtype) + jnp.sin(angle) * K + (1 - jnp.cos(angle)) * (K @ K)


def random_transform(key: Array, cfg: AugmentConfig) -> tuple[Array, Array, Array]:
    """Draw ``(R (3, 3), t (3,) m, k ())``: tilt @ yaw rotation, translation, scale."""
    k_yaw, k_dir, k_tilt, k_t, k_sp, k_s = jax.random.split(key, 6)
    yaw = (jax.random.uniform(k_yaw) - 0.5) * cfg.yaw_range
    phi = jax.random.uniform(k_dir) * 2 * jnp.pi
    tilt_axis = jnp.array([jnp.cos(phi), jnp.sin(phi), 0.0])
    tilt = jax.random.uniform(k_tilt) * cfg.max_tilt
    R = rot_axis(tilt_axis, tilt) @ rot_z(yaw)
    lim = jnp.array([cfg.translate_xy, cfg.translate_xy, cfg.translate_z])
    t = jax.random.uniform(k_t, (3,), minval=-1.0, maxval=1.0) * lim
    log_k = jax.random.uniform(k_s, minval=math.log(cfg.scale_min), maxval=math.log(cfg.scale_max))
    k = jnp.where(jax.random.uniform(k_sp) < cfg.scale_prob, jnp.exp(log_k), 1.0)
    return R, t, k


def apply_transform(R: Array, t: Array, k: Array, center: Array, cloud: Array, s_hat: Array,
                    q: Array) -> tuple[Array, Array, Array]:
    """Apply ``p -> center + t + k R (p - center)`` to ``cloud (N, 3)`` and the axis.

    Returns ``(cloud' (N, 3), s_hat' (3,), q' (3,))``; directions only rotate.
    """
    move = lambda p: center + t + k * (p - center) @ R.T  # noqa: E731
    return move(cloud), s_hat @ R.T, move(q)


def augment_example(key: Array, cloud: Array, labels: Array, s_hat: Array, q: Array,
                    cfg: AugmentConfig = AugmentConfig()) -> tuple[Array, Array, Array, Array]:
    """Randomly transform one example consistently (see module docstring).

    Args: ``cloud (N, 3)`` m, ``labels (N,)`` int, ``s_hat (3,)``, ``q (3,)`` m, world frame.
    Returns ``(cloud', labels, s_hat', q')``; labels are unchanged (points keep their order).
    """
    k_tf, k_j = jax.random.split(key)
    R, t, k = random_transform(k_tf, cfg)
    c = jnp.mean(cloud, axis=0)
    cloud2, s2, q2 = apply_transform(R, t, k, c, cloud, s_hat, q)
    if cfg.jitter_sigma > 0:
        noise = jnp.clip(cfg.jitter_sigma * jax.random.normal(k_j, cloud.shape, cloud.dtype),
                         -cfg.jitter_clip, cfg.jitter_clip)
        cloud2 = cloud2 + noise
    return cloud2, labels, s2, q2


def augment_batch(key: Array, cloud: Array, labels: Array, s_hat: Array, q: Array,
                  cfg: AugmentConfig = AugmentConfig()) -> tuple[Array, Array, Array, Array]:
    """``jax.vmap`` of :func:`augment_example` over a batch with one key per sample.

    Shapes: ``cloud (B, N, 3)``, ``labels (B, N)``, ``s_hat (B, 3)``, ``q (B, 3)``.
    """
    keys = jax.random.split(key, cloud.shape[0])
    return jax.vmap(lambda kk, c, l, s, qq: augment_example(kk, c, l, s, qq, cfg))(keys, cloud, labels, s_hat, q)


def subsample(key: Array, cloud: Array, labels: Array, n: int) -> tuple[Array, Array]:
    """Random subset of ``n`` distinct points (jit-friendly; ``n <= N`` is static)."""
    idx = jax.random.permutation(key, cloud.shape[0])[:n]
    return cloud[idx], labels[idx]


def resample_cloud(key: Array, cloud, labels=None, n: int = 2048,
                   allow_repeat: bool = False) -> Array | tuple[Array, Array]:
    """Resample a cloud to exactly ``n`` points (host-side checks, then JAX sampling).

    Args:
      key: PRNG key.
      cloud: ``(N, 3)`` points, metres.
      labels: optional ``(N,)`` per-point labels; they follow their points.
      n: number of points wanted.
      allow_repeat: if ``N < n``, repeat random points instead of raising.

    Returns ``cloud (n, 3)`` float32 (and ``labels (n,)`` int32 when given).

    Raises ``ValueError`` for a wrong shape, NaN/inf points, an empty cloud, or ``N < n``
    without ``allow_repeat``.
    """
    c = np.asarray(cloud)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"cloud must have shape (N, 3), got {c.shape}")
    if c.shape[0] == 0:
        raise ValueError("cloud is empty")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"cloud has {int(np.sum(~np.isfinite(c).all(1)))} points with NaN/inf; "
                         "drop invalid depth pixels before building the cloud")
    if labels is not None:
        lab = np.asarray(labels)
        if lab.shape != (c.shape[0],):
            raise ValueError(f"labels must have shape ({c.shape[0]},), got {lab.shape}")
    N = c.shape[0]
    if N < n and not allow_repeat:
        raise ValueError(f"cloud has {N} points, fewer than the {n} asked for; "
                         "pass allow_repeat=True to repeat points or ask for fewer")
    if N >= n:
        idx = jax.random.permutation(key, N)[:n]
    else:
        # Keep every point once, fill the rest with random repeats.
        idx = jnp.concatenate([jnp.arange(N), jax.random.randint(key, (n - N,), 0, N)])
    out = jnp.asarray(c, jnp.float32)[idx]
    if labels is None:
        return out
    return out, jnp.asarray(lab, jnp.int32)[idx]


def point_line_sq_distance(p: Array, s_hat: Array, q: Array) -> Array:
    """Squared distance of points ``p (..., 3)`` to the line ``(s_hat, q)`` (units of ``p``,
    squared); smooth where a point lies on the line, unlike the distance itself."""
    s = s_hat / jnp.linalg.norm(s_hat, axis=-1, keepdims=True)
    d = p - q
    return jnp.sum(jnp.square(d - jnp.sum(d * s, -1, keepdims=True) * s), -1)


def point_line_distance(p: Array, s_hat: Array, q: Array) -> Array:
    """Distance of points ``p (..., 3)`` to the line ``(s_hat, q)`` (same units as ``p``)."""
    return jnp.sqrt(point_line_sq_distance(p, s_hat, q))
