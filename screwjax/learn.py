"""Training, losses, checkpoints and evaluation for the PointNet screw-action models.

Data model
----------
One training example is an :class:`Example`: ``cloud (N, 3)`` float32 metres in the world
frame, ``labels (N,)`` int32 contact labels (0 none, 1 left grasp, 2 right grasp) and the
screw axis ``s_hat (3,)`` (unit) / ``q (3,)`` (metres) in the same frame. A training set
is a list of examples (one demonstration, optionally plus corrected actions). The list is
turned into a fixed-size :class:`Pool` on the device; every step draws examples from the
pool, subsamples ``points`` points, augments them (:mod:`screwjax.augment`) and
normalises them (centroid + unit sphere, :func:`nets.pointnet.normalize_cloud`), all
inside one jitted ``lax.scan`` over many steps.

Exact resume
------------
The randomness of step ``i`` is ``fold_in(base_key, i)``; the train state
(:class:`TrainState`: step, base key, params, batch statistics, optimizer state) is a pure
pytree saved with orbax together with the loss history. Restoring and continuing gives
the same parameters and loss curve as an uninterrupted run with the same seed and
``steps_per_call``.
"""
from __future__ import annotations

import dataclasses
import math
import os
from functools import partial
from typing import Any, Callable, NamedTuple, Optional, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import nnx
from jax import Array

from nets.pointnet import (NUM_CONTACT_CLASSES, PointNetConfig, build_model, classification_config,
                           denormalize_axis, normalize_cloud,
                           to_normalized_axis)
from screwjax import augment as aug

from screwjax.metrics import axis_angle_error_deg, line_distance, offset_at_point

CHECKPOINT_FORMAT = "screwjax-pointnet-v1"


# ============================================================================ data

class Example(NamedTuple):
    """One training example (world frame). ``g_l, g_r`` (3,) m are optional grasp points."""

    cloud: np.ndarray  # (N, 3) float32, metres
    labels: np.ndarray  # (N,) int32 in {0, 1, 2}
    s_hat: np.ndarray  # (3,) unit
    q: np.ndarray  # (3,) metres
    g_l: Optional[np.ndarray] = None
    g_r: Optional[np.ndarray] = None


def validate_example(ex: Example, need_contacts: bool = False, name: str = "example") -> Example:
    """Check shapes and values; return the example as float32/int32 numpy arrays.

    Raises ``ValueError`` for wrong shapes, NaN/inf, a zero axis direction, labels outside
    {0, 1, 2}, or (with ``need_contacts``) a cloud without any contact label.
    """
    c = np.asarray(ex.cloud, np.float32)
    if c.ndim != 2 or c.shape[1] != 3 or c.shape[0] == 0:
        raise ValueError(f"{name}: cloud must have shape (N, 3) with N > 0, got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{name}: cloud contains NaN/inf points; remove invalid depth pixels first")
    lab = np.asarray(ex.labels)
    if lab.shape != (c.shape[0],):
        raise ValueError(f"{name}: labels must have shape ({c.shape[0]},), got {lab.shape}")
    if lab.size and (lab.min() < 0 or lab.max() >= NUM_CONTACT_CLASSES):
        raise ValueError(f"{name}: labels must be 0 (none), 1 (left) or 2 (right)")
    s = np.asarray(ex.s_hat, np.float64)
    q = np.asarray(ex.q, np.float64)
    if s.shape != (3,) or q.shape != (3,):
        raise ValueError(f"{name}: s_hat and q must have shape (3,), got {s.shape}, {q.shape}")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(q))):
        raise ValueError(f"{name}: screw axis contains NaN/inf")
    if np.linalg.norm(s) < 1e-9:
        raise ValueError(f"{name}: s_hat has zero length")
    if need_contacts and not np.any(lab > 0):
        raise ValueError(f"{name}: no contact labels (all 0): the segmentation net has nothing to "
                         "learn; label points near the grasp points (labels_from_grasps)")
    return Example(c, lab.astype(np.int32), (s / np.linalg.norm(s)).astype(np.float32),
                   q.astype(np.float32), ex.g_l, ex.g_r)


def labels_from_grasps(cloud: np.ndarray, g_l: Optional[np.ndarray], g_r: Optional[np.ndarray],
                       radius: float = 0.03) -> np.ndarray:
    """Contact labels by proximity: points within ``radius`` m of ``g_l`` -> 1, of ``g_r`` -> 2.

    ``cloud (N, 3)``, ``g_l, g_r (3,)`` metres in the cloud's frame. Returns ``(N,)`` int32;
    the nearer grasp wins where both are within reach.
    """
    cloud = np.asarray(cloud, np.float32)
    lab = np.zeros(len(cloud), np.int32)
    d = np.full((len(cloud), 3), np.inf)
    for k, g in ((1, g_l), (2, g_r)):
        if g is not None:
            d[:, k] = np.linalg.norm(cloud - np.asarray(g, np.float32), axis=1)
    near = d.min(1) < radius
    lab[near] = d[near].argmin(1)
    return lab


class Pool(NamedTuple):
    """Examples resampled to a common size and stacked (device arrays)."""

    cloud: Array  # (E, P, 3) m
    labels: Array  # (E, P) int32
    s_hat: Array  # (E, 3)
    q: Array  # (E, 3) m


def make_pool(examples: Sequence[Example], points: int, seed: int = 0, max_pool: Optional[int] = None,
              need_contacts: bool = False) -> Pool:
    """Stack examples into a :class:`Pool` of ``P = min(N_i, max_pool)`` points each.

    ``max_pool`` defaults to ``4 * points``. Every example needs at least ``points`` points
    (``ValueError`` otherwise), so each training cloud is a random subset of distinct points.
    """
    if len(examples) == 0:
        raise ValueError("no training examples")
    exs = [validate_example(e, need_contacts, f"example {i}") for i, e in enumerate(examples)]
    n_min = min(len(e.cloud) for e in exs)
    if n_min < points:
        raise ValueError(f"an example has {n_min} points, fewer than --points {points}; "
                         "lower --points or give denser clouds")
    clouds, labels = _resample_stack([e.cloud for e in exs], [e.labels for e in exs], points, seed, max_pool)
    return Pool(clouds, labels, jnp.asarray(np.stack([e.s_hat for e in exs])),
                jnp.asarray(np.stack([e.q for e in exs])))


def _resample_stack(clouds, labels, points: int, seed: int, max_pool: Optional[int] = None):
    """Every cloud (and its per-point labels) resampled to ``min(N_min, max_pool or 4 *
    points)`` points, so that each training step can draw a fresh subset; stacked."""
    P = min(min(len(c) for c in clouds), max_pool or 4 * points)
    key = jax.random.PRNGKey(seed)
    out = [aug.resample_cloud(jax.random.fold_in(key, i), c, l, P) for i, (c, l) in enumerate(zip(clouds, labels))]
    return jnp.stack([c for c, _ in out]), jnp.stack([l for _, l in out])


def class_pool(clouds: Sequence[np.ndarray], classes: Sequence[int], points: int, seed: int = 0) -> Pool:
    """A :class:`Pool` of labelled shapes for pretraining a classifier: ``clouds`` ``(N_i, 3)``
    m, ``classes`` their int class ids (stored per point in ``labels``; the axis fields are
    unused). Each cloud needs at least ``points`` finite points (``ValueError`` otherwise);
    up to ``4 * points`` of them are kept, for fresh subsets every step."""
    if len(clouds) == 0 or len(clouds) != len(classes):
        raise ValueError(f"class_pool: need one class per cloud and at least one cloud, got "
                         f"{len(clouds)} clouds and {len(classes)} classes")
    clouds = [np.asarray(c, np.float32) for c in clouds]
    for i, c in enumerate(clouds):
        if c.ndim != 2 or c.shape[1] != 3 or len(c) < points or not np.all(np.isfinite(c)):
            raise ValueError(f"class_pool: cloud {i} must be (N >= {points}, 3) and finite, got {c.shape}")
    cloud, lab = _resample_stack(clouds, [np.full(len(c), k, np.int32) for c, k in zip(clouds, classes)],
                                 points, seed)
    zeros = jnp.zeros((len(clouds), 3), jnp.float32)
    return Pool(cloud, lab, zeros.at[:, 2].set(1.0), zeros)


def class_batch(key: Array, pool: Pool, batch: int, points: int, aug_cfg: aug.AugmentConfig) -> dict:
    """A freshly augmented batch of a :func:`class_pool`: ``x (B, n, 3)`` normalised clouds and
    ``y (B,)`` their class ids."""
    b = make_batch(key, pool, batch, points, aug_cfg)
    return dict(x=b["x"], y=b["labels"][:, 0])


def make_batch(key: Array, pool: Pool, batch: int, points: int, aug_cfg: aug.AugmentConfig) -> dict:
    """A freshly augmented, normalised batch (jit-able).

    Returns ``x (B, n, 3)`` normalised clouds, ``labels (B, n)``, ``s (B, 3)``, ``q (B, 3)``
    (canonical axis point, normalised frame), plus ``centroid (B, 3)`` m, ``scale (B,)`` m.
    """
    k_ex, k_sub, k_aug = jax.random.split(key, 3)
    ex = jax.random.randint(k_ex, (batch,), 0, pool.cloud.shape[0])
    sub_keys = jax.random.split(k_sub, batch)
    clouds, labels = jax.vmap(lambda kk, e: aug.subsample(kk, pool.cloud[e], pool.labels[e], points))(sub_keys, ex)
    clouds, labels, s, q = aug.augment_batch(k_aug, clouds, labels, pool.s_hat[ex], pool.q[ex], aug_cfg)
    x, c, scale = normalize_cloud(clouds)
    s_n, q_n = to_normalized_axis(s, q, c, scale)
    return dict(x=x, labels=labels, s=s_n, q=q_n, centroid=c, scale=scale)


# ============================================================================ synthetic data

@dataclasses.dataclass(frozen=True)
class BottleSpec:
    """A bottle: body cylinder + cap cylinder on top (metres). Object frame: z up, origin
    at the bottom centre; the screw axis (cap opening) is the object z axis."""

    name: str
    radius: float
    height: float
    cap_radius_frac: float = 0.45
    cap_height_frac: float = 0.12


TRAIN_BOTTLE = BottleSpec("train", 0.035, 0.20)
TEST_BOTTLES = (TRAIN_BOTTLE, BottleSpec("short_wide", 0.045, 0.16), BottleSpec("tall_thin", 0.028, 0.25),
                BottleSpec("big", 0.05, 0.28, cap_radius_frac=0.4))
CAMERA_POS = np.array([0.55, -0.25, 0.45], np.float32)  # synthetic camera, world frame (m)


def _sample_bottle_surface(rng: np.random.Generator, b: BottleSpec, n: int):
    """Area-uniform points and outward normals on the bottle surface (object frame)."""
    r, h = b.radius, b.height
    rc, hc = r * b.cap_radius_frac, h * b.cap_height_frac
    areas = np.array([2 * np.pi * r * h, np.pi * (r * r - rc * rc), 2 * np.pi * rc * hc, np.pi * rc * rc])
    part = rng.choice(4, size=n, p=areas / areas.sum())
    th = rng.uniform(0, 2 * np.pi, n)
    ct, st = np.cos(th), np.sin(th)
    p = np.zeros((n, 3))
    nrm = np.zeros((n, 3))
    m = part == 0  # body side
    p[m] = np.c_[r * ct[m], r * st[m], rng.uniform(0, h, m.sum())]
    nrm[m] = np.c_[ct[m], st[m], np.zeros(m.sum())]
    m = part == 1  # shoulder annulus
    rho = np.sqrt(rng.uniform(rc * rc, r * r, m.sum()))
    p[m] = np.c_[rho * ct[m], rho * st[m], np.full(m.sum(), h)]
    nrm[m] = [0, 0, 1]
    m = part == 2  # cap side
    p[m] = np.c_[rc * ct[m], rc * st[m], h + rng.uniform(0, hc, m.sum())]
    nrm[m] = np.c_[ct[m], st[m], np.zeros(m.sum())]
    m = part == 3  # cap top
    rho = rc * np.sqrt(rng.uniform(0, 1, m.sum()))
    p[m] = np.c_[rho * ct[m], rho * st[m], np.full(m.sum(), h + hc)]
    nrm[m] = [0, 0, 1]
    return p, nrm, part


def _pose_matrix(yaw: float, tilt: float, tilt_dir: float) -> np.ndarray:
    cy, sy = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    a = np.array([np.cos(tilt_dir), np.sin(tilt_dir), 0.0])
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    Rt = np.eye(3) + np.sin(tilt) * K + (1 - np.cos(tilt)) * K @ K
    return Rt @ Rz


def synthetic_bottle(spec: BottleSpec = TRAIN_BOTTLE, position=(0.0, 0.0, 0.0), yaw: float = 0.0,
                     tilt: float = 0.0, tilt_dir: float = 0.0, n_points: int = 3000, seed: int = 0,
                     camera: np.ndarray = CAMERA_POS, noise: float = 0.001,
                     grasp_radius: float = 0.03) -> Example:
    """Partial (camera-facing) cloud of a bottle with its cap axis and contact labels.

    The bottle stands at ``position`` (m, world, bottom centre) rotated by ``yaw`` about
    world z, then tilted by ``tilt`` rad about the horizontal direction ``tilt_dir``. Points
    whose outward normal faces ``camera`` are kept (back-face culling, a stand-in for a
    depth camera), ``noise`` m Gaussian noise is added. Grasps, as a person facing the
    camera would make them: left hand on the body at 45 % height, right hand on the cap,
    both on the camera side; labels by :func:`labels_from_grasps`. Axis: ``s_hat = R e_z``,
    ``q = position``. Returns an :class:`Example` in the world frame.
    """
    rng = np.random.default_rng(seed)
    R = _pose_matrix(yaw, tilt, tilt_dir)
    pos = np.asarray(position, np.float64)
    pts, nrm, part = _sample_bottle_surface(rng, spec, 6 * n_points)
    pw, nw = pts @ R.T + pos, nrm @ R.T
    vis = np.sum(nw * (camera - pw), 1) > 0
    pw, part, pts = pw[vis], part[vis], pts[vis]
    if len(pw) < n_points:
        raise ValueError(f"only {len(pw)} visible points; lower n_points")
    idx = rng.choice(len(pw), n_points, replace=False)
    pw, part, pts = pw[idx], part[idx], pts[idx]
    cam_dir = camera - pw
    # grasp points: visible points nearest the camera within a height band of their part
    h, hc = spec.height, spec.height * spec.cap_height_frac

    def nearest(mask):
        if not np.any(mask):
            return None
        i = np.flatnonzero(mask)[np.argmin(np.linalg.norm(cam_dir[mask], axis=1))]
        return pw[i]
    g_l = nearest((part == 0) & (np.abs(pts[:, 2] - 0.45 * h) < 0.01))
    g_r = nearest((part == 2) & (np.abs(pts[:, 2] - (h + 0.5 * hc)) < 0.01))
    cloud = pw + rng.normal(0, noise, pw.shape)
    labels = labels_from_grasps(cloud, g_l, g_r, grasp_radius)
    return Example(cloud.astype(np.float32), labels, (R @ np.array([0, 0, 1.0])).astype(np.float32),
                   pos.astype(np.float32), g_l, g_r)


def random_bottle_pose(rng: np.random.Generator, xy_range: float = 0.15, max_tilt: float = 0.15) -> dict:
    """A novel pose: yaw uniform on the circle, xy within ``+-xy_range`` m, tilt <= ``max_tilt`` rad."""
    return dict(position=(float(rng.uniform(-xy_range, xy_range)), float(rng.uniform(-xy_range, xy_range)), 0.0),
                yaw=float(rng.uniform(0, 2 * np.pi)), tilt=float(rng.uniform(0, max_tilt)),
                tilt_dir=float(rng.uniform(0, 2 * np.pi)))


# --- procedural primitives (pretraining stand-in for ModelNet-40), pure JAX ------------

PRIMITIVES = ("cylinder", "box", "ellipsoid", "cone", "torus")


def _prim_cylinder(key, n):
    k = jax.random.split(key, 6)
    r, h = jax.random.uniform(k[0], minval=0.2, maxval=1.0), jax.random.uniform(k[1], minval=0.3, maxval=2.0)
    side = jax.random.uniform(k[2], (n,)) < (2 * r * h) / (2 * r * h + 2 * r * r)
    th = jax.random.uniform(k[3], (n,)) * 2 * jnp.pi
    rho = jnp.where(side, r, r * jnp.sqrt(jax.random.uniform(k[4], (n,))))
    zc = jnp.where(jax.random.uniform(k[5], (n,)) < 0.5, -h / 2, h / 2)
    z = jnp.where(side, (jax.random.uniform(k[5], (n,)) - 0.5) * h, zc)
    return jnp.stack([rho * jnp.cos(th), rho * jnp.sin(th), z], -1)


def _prim_box(key, n):
    k = jax.random.split(key, 4)
    d = jax.random.uniform(k[0], (3,), minval=0.2, maxval=1.0)
    areas = jnp.array([d[1] * d[2], d[0] * d[2], d[0] * d[1]])
    ax = jax.random.categorical(k[1], jnp.log(areas), shape=(n,))
    u = (jax.random.uniform(k[2], (n, 3)) - 0.5) * d
    sign = jnp.where(jax.random.uniform(k[3], (n,)) < 0.5, -0.5, 0.5)
    return jnp.where(jax.nn.one_hot(ax, 3) > 0, (sign[:, None] * d), u)


def _prim_ellipsoid(key, n):
    k = jax.random.split(key, 2)
    rad = jax.random.uniform(k[0], (3,), minval=0.3, maxval=1.0)
    v = jax.random.normal(k[1], (n, 3))
    return v / jnp.linalg.norm(v, axis=-1, keepdims=True) * rad


def _prim_cone(key, n):
    k = jax.random.split(key, 5)
    r, h = jax.random.uniform(k[0], minval=0.3, maxval=1.0), jax.random.uniform(k[1], minval=0.5, maxval=2.0)
    slant = jnp.sqrt(r * r + h * h)
    side = jax.random.uniform(k[2], (n,)) < slant / (slant + r)
    t = jnp.sqrt(jax.random.uniform(k[3], (n,)))  # area-uniform along the slant
    th = jax.random.uniform(k[4], (n,)) * 2 * jnp.pi
    rho = jnp.where(side, t * r, t * r)
    z = jnp.where(side, h / 2 - t * h, -h / 2)
    return jnp.stack([rho * jnp.cos(th), rho * jnp.sin(th), z], -1)


def _prim_torus(key, n):
    k = jax.random.split(key, 4)
    R = jax.random.uniform(k[0], minval=0.6, maxval=1.0)
    r = R * jax.random.uniform(k[1], minval=0.1, maxval=0.45)
    u = jax.random.uniform(k[2], (n,)) * 2 * jnp.pi
    v = jax.random.uniform(k[3], (n,)) * 2 * jnp.pi
    return jnp.stack([(R + r * jnp.cos(v)) * jnp.cos(u), (R + r * jnp.cos(v)) * jnp.sin(u), r * jnp.sin(v)], -1)


def _random_rotation(key):
    qv = jax.random.normal(key, (4,))
    w, x, y, z = qv / jnp.linalg.norm(qv)
    return jnp.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def primitive_batch(key: Array, batch: int, points: int, noise: float = 0.01) -> dict:
    """Random primitives (classes :data:`PRIMITIVES`, random proportions and rotation).

    Returns ``x (B, points, 3)`` normalised clouds and ``y (B,)`` int32 class ids.
    """
    k_cls, k_shape, k_rot, k_noise = jax.random.split(key, 4)
    y = jax.random.randint(k_cls, (batch,), 0, len(PRIMITIVES))
    fns = [partial(f, n=points) for f in (_prim_cylinder, _prim_box, _prim_ellipsoid, _prim_cone, _prim_torus)]
    shapes = jax.vmap(lambda kk, c: jax.lax.switch(c, fns, kk))(jax.random.split(k_shape, batch), y)
    R = jax.vmap(_random_rotation)(jax.random.split(k_rot, batch))
    shapes = jnp.einsum("bnj,bij->bni", shapes, R) + noise * jax.random.normal(k_noise, shapes.shape)
    x, _, _ = normalize_cloud(shapes)
    return dict(x=x, y=y)


# ============================================================================ losses

def feature_transform_regularizer(a: Optional[Array]) -> Array:
    """``mean_b ||A_b A_b^T - I||_F^2`` of the ``(B, k, k)`` feature transform (0 if None)."""
    if a is None:
        return jnp.zeros(())
    eye = jnp.eye(a.shape[-1], dtype=a.dtype)
    return jnp.mean(jnp.sum(jnp.square(a @ jnp.swapaxes(a, -1, -2) - eye), axis=(-2, -1)))


def mse_axis_loss(out: Array, s: Array, q: Array) -> Array:
    """The paper's loss: MSE over the 6 numbers ``(s_hat, q)`` (normalised frame)."""
    return jnp.mean(jnp.square(out - jnp.concatenate([s, q], -1)))


def geometric_axis_loss(out: Array, s: Array, q: Array, w_dir: float = 1.0, w_line: float = 1.0,
                        w_norm: float = 0.1, eps: float = 1e-3) -> Array:
    """Sign-invariant direction loss + distance of the predicted point to the true line.

    ``1 - |s_pred . s|`` (0 for parallel or anti-parallel) plus the smoothed distance
    ``sqrt(d^2 + eps^2) - eps`` of the predicted ``q`` to the true line, in normalised
    units (cloud radius), plus ``w_norm (|s_raw| - 1)^2`` so the raw direction keeps a
    well-conditioned length. ``out (B, 6)``, ``s, q (B, 3)``.
    """
    raw = out[..., :3]
    nrm = jnp.linalg.norm(raw, axis=-1)
    cos = jnp.abs(jnp.sum(raw * s, -1)) / jnp.maximum(nrm, 1e-6)
    # From the squared distance: the gradient of a norm is NaN where the point is on the line.
    line = jnp.sqrt(aug.point_line_sq_distance(out[..., 3:], s, q) + eps * eps) - eps
    return jnp.mean(w_dir * (1 - cos) + w_line * line + w_norm * jnp.square(nrm - 1))


def nll_loss(log_probs: Array, labels: Array) -> Array:
    """Mean negative log-likelihood of per-point labels. ``(B, N, C)``, ``(B, N)``."""
    return -jnp.mean(jnp.take_along_axis(log_probs, labels[..., None], axis=-1))


# ============================================================================ training

@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Optimisation and data settings (JSON-able; stored with checkpoints).

    ``loss``: ``"mse"`` (paper) or ``"geometric"`` for the regression net (the segmentation
    net always uses NLL, the classifier cross-entropy). ``lr_halve_every``: steps between
    learning-rate halvings (floor ``min_lr``). Weight decay is PyTorch-Adam-style L2 added
    to the gradient (``optax.add_decayed_weights`` before ``adam``), as in the authors' code.
    ``encoder_lr_scale``: the encoder's steps are this fraction of the rest's (1: one learning
    rate, the paper's; 0: a frozen encoder, whose BatchNorm statistics still follow the data),
    for fine-tuning a pretrained encoder on one demonstration without overwriting it.
    """

    loss: str = "mse"
    batch: int = 16
    points: int = 2048
    lr: float = 1e-3
    weight_decay: float = 1e-4
    lr_halve_every: int = 500
    min_lr: float = 1e-5
    ft_reg_weight: float = 1e-3
    seed: int = 0
    augment: aug.AugmentConfig = aug.AugmentConfig()
    encoder_lr_scale: float = 1.0

    def __post_init__(self):
        if self.loss not in ("mse", "geometric"):
            raise ValueError(f"loss must be 'mse' or 'geometric', got {self.loss!r}")
        if not (math.isfinite(self.encoder_lr_scale) and self.encoder_lr_scale >= 0):
            raise ValueError(f"encoder_lr_scale must be a finite number >= 0, got {self.encoder_lr_scale}")

    def to_dict(self) -> dict:
        """JSON-ready settings (stored in a checkpoint's metadata)."""
        d = dataclasses.asdict(self)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        """The inverse of :meth:`to_dict`."""
        d = dict(d)
        d["augment"] = aug.AugmentConfig(**d.get("augment", {}))
        return cls(**d)


class TrainState(NamedTuple):
    """Everything that changes during training; a pure pytree (checkpointed as a whole)."""

    step: Array  # () int32
    key: Array  # (2,) uint32 base PRNG key; step i uses fold_in(key, i)
    params: Any  # nnx.State of nnx.Param
    rest: Any  # nnx.State of the other variables (BatchNorm statistics)
    opt_state: Any


def _encoder_mask(params):
    """True for every parameter under the module's ``encoder`` (an :func:`optax.masked` mask)."""
    return jax.tree_util.tree_map_with_path(lambda p, _: getattr(p[0], "key", None) == "encoder", params)


def make_optimizer(cfg: TrainConfig) -> optax.GradientTransformation:
    """Adam, L2 weight decay, learning rate halved every ``lr_halve_every`` steps; the
    encoder's steps scaled by ``encoder_lr_scale`` when it is not 1."""
    sched = optax.exponential_decay(cfg.lr, transition_steps=max(1, cfg.lr_halve_every), decay_rate=0.5,
                                    staircase=True, end_value=cfg.min_lr)
    parts = [optax.add_decayed_weights(cfg.weight_decay), optax.adam(sched)]
    if cfg.encoder_lr_scale != 1.0:  # the default chain stays as it was (same optimizer state)
        parts.append(optax.masked(optax.scale(cfg.encoder_lr_scale), _encoder_mask))
    return optax.chain(*parts)


def _task_loss(kind: str, loss: str, out, batch) -> Array:
    if kind == "regression":
        return (mse_axis_loss if loss == "mse" else geometric_axis_loss)(out, batch["s"], batch["q"])
    if kind == "segmentation":
        return nll_loss(out, batch["labels"])
    return jnp.mean(optax.softmax_cross_entropy_with_integer_labels(out, batch["y"]))


_CHUNK_CACHE: dict = {}


class Trainer:
    """Trains one PointNet (regression / segmentation / classification) with ``lax.scan``.

    ``data`` is a :class:`Pool` (regression, segmentation; classification of a
    :func:`class_pool`) or ``None`` (classification on :func:`primitive_batch`). ``history``
    holds the per-step training loss.
    """

    def __init__(self, model_cfg: PointNetConfig, train_cfg: TrainConfig, data: Optional[Pool] = None):
        self.model_cfg, self.cfg, self.data = model_cfg, train_cfg, data
        self.tx = make_optimizer(train_cfg)
        model = build_model(model_cfg, seed=train_cfg.seed)
        self.graphdef, params, rest = nnx.split(model, nnx.Param, ...)
        self._init_params, self._init_rest = params, rest
        self.history: list[float] = []

    # -- state ---------------------------------------------------------------------
    def init_state(self) -> TrainState:
        """Step 0: the network's initial parameters (seeded), a fresh optimiser state and PRNG key."""
        p = self._init_params
        return TrainState(jnp.zeros((), jnp.int32), jax.random.PRNGKey(self.cfg.seed + 1), p, self._init_rest,
                          self.tx.init(p))

    def model(self, state: TrainState) -> nnx.Module:
        """The module with ``state``'s weights (call it with ``train=False`` to predict)."""
        return nnx.merge(self.graphdef, state.params, state.rest)

    def set_model(self, state: TrainState, model: nnx.Module) -> TrainState:
        """``state`` with the weights of ``model`` (e.g. after loading a pretrained encoder);
        the optimizer state is re-initialised for the new parameters."""
        _, params, rest = nnx.split(model, nnx.Param, ...)
        return state._replace(params=params, rest=rest, opt_state=self.tx.init(params))

    # -- compiled steps ----------------------------------------------------------------
    def _batch(self, key, data):
        c = self.cfg
        if self.model_cfg.kind == "classification":
            if data is None:
                return primitive_batch(key, c.batch, c.points)
            return class_batch(key, data, c.batch, c.points, c.augment)
        return make_batch(key, data, c.batch, c.points, c.augment)

    def _loss_fn(self) -> Callable:
        graphdef, kind, cfg = self.graphdef, self.model_cfg.kind, self.cfg

        def loss_fn(params, rest, batch, key):
            # copy=True: fresh Variables owned by this (grad) trace, so BatchNorm may update them
            model = nnx.merge(graphdef, params, rest, copy=True)
            out, a_feat = model(batch["x"], train=True, dropout_key=key)
            main = _task_loss(kind, cfg.loss, out, batch)
            loss = main + cfg.ft_reg_weight * feature_transform_regularizer(a_feat)
            _, _, new_rest = nnx.split(model, nnx.Param, ...)
            return loss, new_rest
        return loss_fn

    def loss_on(self, state: TrainState, batch: dict, key: Array) -> float:
        """Training-mode loss of ``state`` on a fixed ``batch`` (see :func:`make_batch`)."""
        return float(jax.jit(self._loss_fn())(state.params, state.rest, batch, key)[0])

    def train_on_batch(self, state: TrainState, batch: dict, key: Array) -> tuple[TrainState, float]:
        """One optimizer step on a fixed ``batch``; returns the new state and the loss before it."""
        loss_fn, tx = self._loss_fn(), self.tx

        @jax.jit
        def step(st, batch, key):
            (loss, rest), grads = jax.value_and_grad(loss_fn, has_aux=True)(st.params, st.rest, batch, key)
            updates, opt_state = tx.update(grads, st.opt_state, st.params)
            return TrainState(st.step + 1, st.key, optax.apply_updates(st.params, updates), rest, opt_state), loss
        state, loss = step(state, batch, key)
        return state, float(loss)

    def _chunk_fn(self, n_steps: int) -> Callable:
        # Cached per (architecture, settings, length) across Trainer instances: a resumed
        # or restarted run in the same process reuses the compiled scan.
        cache_key = (self.model_cfg, self.cfg, n_steps)
        if cache_key in _CHUNK_CACHE:
            return _CHUNK_CACHE[cache_key]
        tx, loss_fn = self.tx, self._loss_fn()

        @jax.jit
        def chunk(state: TrainState, data):
            def body(st: TrainState, _):
                k_batch, k_drop = jax.random.split(jax.random.fold_in(st.key, st.step))
                batch = self._batch(k_batch, data)
                (loss, rest), grads = jax.value_and_grad(loss_fn, has_aux=True)(st.params, st.rest, batch, k_drop)
                updates, opt_state = tx.update(grads, st.opt_state, st.params)
                params = optax.apply_updates(st.params, updates)
                return TrainState(st.step + 1, st.key, params, rest, opt_state), loss

            return jax.lax.scan(body, state, None, length=n_steps)

        _CHUNK_CACHE[cache_key] = chunk
        return chunk

    def train(self, state: TrainState, n_steps: int, steps_per_call: int = 100,
              checkpoint_dir: Optional[str] = None, save_every: Optional[int] = None,
              progress: Optional[Callable[[int, float], None]] = None, extra_meta: Optional[dict] = None,
              stop_after: Optional[int] = None) -> TrainState:
        """Train until ``state.step == n_steps`` (total, so a resumed run continues).

        Chunks of ``steps_per_call`` steps run in one jitted ``lax.scan``. With
        ``checkpoint_dir``, a checkpoint is written every ``save_every`` steps (rounded to
        chunk ends; default: every chunk) and at the end. ``progress(step, loss)`` is called
        after every chunk. ``stop_after`` (steps) simulates an interruption. Raises
        ``FloatingPointError`` if a loss, or a weight before it is saved or returned, becomes NaN/inf.
        """
        if steps_per_call < 1:
            raise ValueError("steps_per_call must be >= 1")
        if self.model_cfg.kind != "classification" and self.data is None:
            raise ValueError("regression/segmentation training needs a Pool of examples (make_pool)")
        mngr = _manager(checkpoint_dir) if checkpoint_dir else None
        save_every = save_every or steps_per_call
        last_saved = int(state.step)
        done = 0
        try:
            while int(state.step) < n_steps:
                k = min(steps_per_call, n_steps - int(state.step))
                state, losses = self._chunk_fn(k)(state, self.data)
                losses = np.asarray(losses)
                if not np.all(np.isfinite(losses)):
                    bad = int(state.step) - k + int(np.argmax(~np.isfinite(losses)))
                    raise FloatingPointError(f"training loss became NaN/inf at step {bad}; lower the "
                                             "learning rate or check the input clouds")
                self.history.extend(float(v) for v in losses)
                done += k
                step = int(state.step)
                if progress:
                    progress(step, float(losses[-1]))
                saving = mngr is not None and (step - last_saved >= save_every or step == n_steps)
                if saving or step == n_steps:
                    # A loss is that of the weights before its step's update: the last update of
                    # a run is checked only here, before it is saved or returned.
                    _check_finite_weights((state.params, state.rest),
                                          f"training weights became NaN/inf by step {step}; lower the learning "
                                          "rate or check the input clouds", FloatingPointError)
                if saving:
                    self._save(mngr, state, extra_meta)
                    last_saved = step
                if stop_after is not None and done >= stop_after:
                    break
        finally:
            if mngr:
                mngr.wait_until_finished()
                mngr.close()
        return state

    # -- checkpoints -------------------------------------------------------------------
    def meta(self, state: TrainState, extra: Optional[dict] = None) -> dict:
        """A checkpoint's metadata: format, step, both configs, the loss history, ``extra``."""
        return dict(format=CHECKPOINT_FORMAT, step=int(state.step), model_config=self.model_cfg.to_dict(),
                    train_config=self.cfg.to_dict(), losses=list(self.history[: int(state.step)]),
                    **(extra or {}))

    def _save(self, mngr, state: TrainState, extra: Optional[dict] = None) -> None:
        ocp = _orbax()
        mngr.save(int(state.step), args=ocp.args.Composite(state=ocp.args.StandardSave(state._asdict()),
                                                           meta=ocp.args.JsonSave(self.meta(state, extra))))

    def save(self, directory: str, state: TrainState, extra_meta: Optional[dict] = None) -> None:
        """Write a checkpoint of ``state`` (and the loss history) under ``directory``."""
        mngr = _manager(directory)
        self._save(mngr, state, extra_meta)
        mngr.wait_until_finished()
        mngr.close()

    def restore(self, directory: str, step: Optional[int] = None) -> TrainState:
        """Load the latest (or ``step``) checkpoint; sets :attr:`history` to its losses.

        Raises ``ValueError`` if there is none, it was written for another architecture, or
        it was trained with another :class:`TrainConfig` (learning rate, schedule, batch, seed,
        ... : each differing field is named).
        """
        meta = read_meta(directory, step)
        try:
            same = PointNetConfig.from_dict(meta.get("model_config", {})) == self.model_cfg
        except (TypeError, ValueError):
            same = False
        if not same:
            raise ValueError(f"checkpoint in {directory} is for a different architecture:\n  saved "
                             f"{meta.get('model_config')}\n  requested {self.model_cfg.to_dict()}")
        # Other optimisation or data settings would continue a different run under the old
        # run's name (and another encoder scale to or from 1 changes the optimizer chain, whose
        # state orbax would then refuse with a tree-structure error).
        diff = _train_config_diff(meta.get("train_config", {}), self.cfg)
        if diff:
            raise ValueError(f"checkpoint in {directory} was trained with " + "; ".join(
                f"{k} {a}, this run asks for {b}" for k, a, b in diff) + ": resume with the run's own settings")
        state = _restore_state(directory, meta["step"], self.init_state())
        self.history = list(meta["losses"])
        return state


def _train_config_diff(saved: dict, cfg: TrainConfig) -> list[tuple[str, str, str]]:
    """``(field, saved value, cfg's value)`` for every :class:`TrainConfig` field in which the
    checkpoint's ``saved`` config (fields it lacks take their defaults: it predates them)
    differs from ``cfg``; numbers shown with ``:g``."""
    fmt = lambda v: f"{v:g}" if isinstance(v, float) else str(v)  # noqa: E731
    try:
        old = TrainConfig.from_dict(saved).to_dict()
    except (TypeError, ValueError):  # a field this version does not know
        return [("train_config", str(saved), str(cfg.to_dict()))]
    new = cfg.to_dict()
    return [(k, fmt(old[k]), fmt(new[k])) for k in new if old[k] != new[k]]


def _orbax():
    try:
        import orbax.checkpoint as ocp
    except ImportError as e:  # e.g. a protobuf too old for orbax
        raise ImportError(f"orbax-checkpoint cannot be imported ({e}); it needs protobuf>=6.33.5 "
                          "(an older protobuf pinned by another package breaks it)") from e
    return ocp


def _manager(directory: str):
    ocp = _orbax()
    return ocp.CheckpointManager(os.path.abspath(directory),
                                 options=ocp.CheckpointManagerOptions(max_to_keep=3, create=True))


def read_meta(directory: str, step: Optional[int] = None) -> dict:
    """The JSON metadata (configs, step, losses) of a checkpoint; ``ValueError`` if none."""
    ocp = _orbax()
    if not os.path.isdir(directory):
        raise ValueError(f"no checkpoint directory {directory}")
    mngr = _manager(directory)
    try:
        step = mngr.latest_step() if step is None else step
        if step is None:
            raise ValueError(f"no checkpoint in {directory}")
        try:
            meta = mngr.restore(step, args=ocp.args.Composite(meta=ocp.args.JsonRestore()))["meta"]
        except Exception as e:  # orbax: KeyError for an empty step folder, JSON errors for a broken file
            raise ValueError(f"{os.path.join(directory, str(step))}: no readable checkpoint metadata "
                             f"({type(e).__name__}: {e}); delete that step folder or give another checkpoint") from e
    finally:
        mngr.close()
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{directory} is not a {CHECKPOINT_FORMAT} checkpoint")
    return meta


def _check_finite_weights(weights, message: str, error: type = ValueError) -> None:
    """Raise ``error(message)`` unless every floating leaf of ``weights`` (a state's params and
    BatchNorm statistics) is finite; checked on the host, so nothing compiles."""
    leaves = jax.tree.leaves(weights)
    if not all(np.all(np.isfinite(np.asarray(x))) for x in leaves if np.issubdtype(x.dtype, np.inexact)):
        raise error(message)


def _restore_state(directory: str, step: int, like: TrainState) -> TrainState:
    ocp = _orbax()
    # An abstract target with this host's sharding: restores GPU-written checkpoints on a CPU.
    abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, like._asdict())
    mngr = _manager(directory)
    try:
        got = mngr.restore(step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract)))["state"]
    except Exception as e:  # orbax raises various types for tree/shape mismatches
        raise ValueError(f"checkpoint in {directory} (step {step}) does not match this network: {e}") from e
    finally:
        mngr.close()
    # Orbax returns arrays committed to a device, a fresh state's are uncommitted, and jit
    # compiles the two placements apart: a resumed run, or a net fine-tuned from a pretrained
    # encoder, would compile its training chunk again (10-20 s on a CPU) and never reuse a
    # fresh run's persistent cache entry. Host copies are uncommitted, as a fresh state is.
    host = jax.tree.map(np.asarray, got)
    _check_finite_weights((host["params"], host["rest"]), f"checkpoint in {directory} (step {step}) holds NaN/inf "
                          "weights: the run that wrote it diverged; train it again with a lower learning rate")
    return TrainState(**jax.tree.map(jnp.asarray, host))


def load_trained(directory: str) -> tuple["Trainer", TrainState]:
    """Rebuild the trainer (without data) and the latest state from a checkpoint."""
    meta = read_meta(directory)
    tr = Trainer(PointNetConfig.from_dict(meta["model_config"]), TrainConfig.from_dict(meta["train_config"]))
    return tr, tr.restore(directory)


# ============================================================================ pretraining

def pretrain_encoder(like: PointNetConfig, out_dir: str, steps: int, batch: int = 16, points: int = 1024,
                     seed: int = 0, steps_per_call: int = 50, progress=None) -> Trainer:
    """Train a classifier of :data:`PRIMITIVES` whose encoder equals ``like``'s; save it.

    A stand-in for the paper's ModelNet-40 pretraining: shapes are generated on the device
    every step (random proportions, rotations, noise).
    """
    cfg = classification_config(len(PRIMITIVES), like)
    tr = Trainer(cfg, TrainConfig(batch=batch, points=points, seed=seed,
                                  lr_halve_every=max(1, steps // 4)))
    st = tr.train(tr.init_state(), steps, steps_per_call, checkpoint_dir=out_dir, save_every=steps,
                  progress=progress)
    tr.final_state = st
    return tr


def classification_accuracy(tr: Trainer, state: TrainState, n: int = 256, seed: int = 123,
                            pool: Optional[Pool] = None) -> float:
    """Accuracy of a classifier on ``n`` fresh primitive shapes, or (``pool``, a
    :func:`class_pool` of held-out views) on ``n`` augmented draws from it."""
    if pool is not None:
        b = class_batch(jax.random.PRNGKey(seed), pool, n, tr.cfg.points, tr.cfg.augment)
    else:
        b = primitive_batch(jax.random.PRNGKey(seed), n, tr.cfg.points)
    logits, _ = tr.model(state)(b["x"], train=False)
    return float(jnp.mean(jnp.argmax(logits, -1) == b["y"]))


def check_pretrained_encoder(directory: str, model_cfg: PointNetConfig) -> None:
    """``ValueError`` unless ``directory`` holds a checkpoint whose encoder has ``model_cfg``'s
    architecture (widths, points' features): what :func:`load_pretrained_encoder` copies."""
    saved = PointNetConfig.from_dict(read_meta(directory)["model_config"])
    if saved.encoder_dict() != model_cfg.encoder_dict():
        raise ValueError(f"pretrained encoder in {directory} has a different architecture:\n  saved "
                         f"{saved.encoder_dict()}\n  needed {model_cfg.encoder_dict()}")


def load_pretrained_encoder(model: nnx.Module, directory: str, model_cfg: PointNetConfig) -> nnx.Module:
    """Copy the encoder weights of a pretrained classifier checkpoint into ``model``.

    Raises ``ValueError`` if the checkpoint's encoder differs from ``model_cfg``'s.
    """
    check_pretrained_encoder(directory, model_cfg)
    tr, st = load_trained(directory)
    nnx.update(model.encoder, nnx.state(tr.model(st).encoder))
    return model


# ============================================================================ evaluation

class Predictor:
    """Jitted inference from world-frame clouds (``(B, N, 3)`` metres)."""

    def __init__(self, trainer: Trainer, state: TrainState):
        self.kind = trainer.model_cfg.kind
        self.trained_yaw_range = float(trainer.cfg.augment.yaw_range)  # rad
        graphdef = trainer.graphdef

        @jax.jit
        def fwd(params, rest, clouds):
            x, c, scale = normalize_cloud(clouds)
            out, _ = nnx.merge(graphdef, params, rest, copy=True)(x, train=False)
            return out, c, scale

        self._fwd = partial(fwd, state.params, state.rest)

    @property
    def full_circle(self) -> bool:
        """Whether the net was trained with yaw augmentation over the full circle (TTA allowed)."""
        return self.trained_yaw_range >= 2 * math.pi - 1e-6

    def axes(self, clouds: Array, tta: int = 1) -> tuple[Array, Array]:
        """Regression: ``(s_hat (B, 3) unit, q (B, 3) m)`` in the clouds' frame.

        ``tta > 1``: test-time augmentation over the training augmentation's yaw group. Each
        cloud is also seen turned about the world z axis through its centroid by ``2 pi k /
        tta`` (k = 1 .. tta - 1); every prediction is turned back and the ``tta`` axes are
        averaged (directions sign-aligned to the unturned one, then normalised; points
        averaged and moved to the foot of the perpendicular from the centroid). A net trained
        with full-circle yaw augmentation should be equivariant to these turns; averaging
        removes the part of its error that is not. Refused (``ValueError``) for a net trained
        with a narrower yaw range.
        """
        return self.axes_and_unturned(clouds, tta)[0]

    def axes_and_unturned(self, clouds: Array,
                          tta: int = 1) -> tuple[tuple[Array, Array], tuple[Array, Array]]:
        """``((s_hat, q), (s_hat_0, q_0))``: :meth:`axes` with ``tta`` turns and the unturned
        prediction (k = 0) from the same forward pass, each ``(B, 3)`` in the clouds' frame
        (unit, m); with ``tta = 1`` both are the one plain prediction. Evaluation reports both
        without running the network twice."""
        tta = self.check_tta(tta)
        clouds = jnp.asarray(clouds, jnp.float32)
        if tta == 1:
            out, c, scale = self._fwd(clouds)
            plain = denormalize_axis(out, c, scale)
            return plain, plain
        s_k, q_k, c = yaw_turned_axes(self._fwd, clouds, tta)
        return _average_turned_axes(s_k, q_k, c), (s_k[0], q_k[0])

    def check_tta(self, tta) -> int:
        """``tta`` as an int, or ``ValueError``: it must be an integer >= 1, and above 1 only
        for a net trained with full-circle yaw augmentation (:attr:`full_circle`)."""
        if not isinstance(tta, (int, np.integer)) or tta < 1:
            raise ValueError(f"tta must be an integer >= 1 (1: no test-time augmentation), got {tta!r}")
        if tta > 1 and not self.full_circle:
            # Turns the net never saw in training would add error instead of averaging it out.
            raise ValueError(f"tta={tta} turns the cloud over the full circle, but this net was trained with yaw "
                             f"augmentation over {math.degrees(self.trained_yaw_range):.0f} deg only; use tta=1")
        return int(tta)

    def contacts(self, clouds: Array) -> tuple[Array, Array, Array, Array, Array]:
        """Segmentation: ``(labels (B, N), g_l (B, 3) m, valid_l (B,), g_r (B, 3) m, valid_r (B,))``;
        a grasp point is the mean of the points of its class, and ``valid`` False means no point
        of that class was predicted (the grasp point is then the cloud centroid)."""
        clouds = jnp.asarray(clouds, jnp.float32)
        logp, c, _ = self._fwd(clouds)
        lab = jnp.argmax(logp, -1)
        out = [lab]
        for k in (1, 2):
            m = (lab == k)[..., None]
            cnt = jnp.sum(m, axis=-2)
            g = jnp.where(cnt > 0, jnp.sum(clouds * m, -2) / jnp.maximum(cnt, 1), c)
            out += [g, cnt[..., 0] > 0]
        return tuple(out)


def yaw_turned_axes(fwd, clouds: Array, tta: int) -> tuple[Array, Array, Array]:
    """Each of ``tta`` yaw turns' prediction, turned back: ``(s (K, B, 3), q (K, B, 3), c (B, 3))``.

    Turn ``k`` rotates ``clouds (B, N, 3)`` (m) by ``2 pi k / tta`` about the world z axis
    through each cloud's centroid ``c``; ``fwd`` is :class:`Predictor`'s forward pass. The
    predicted axes are rotated back into the clouds' frame, directions sign-aligned to the
    unturned one (k = 0). :meth:`Predictor.axes` averages them."""
    b = clouds.shape[0]
    c = jnp.mean(clouds, axis=-2)  # (B, 3)
    R = jax.vmap(aug.rot_z)(jnp.arange(tta, dtype=jnp.float32) * (2.0 * math.pi / tta))  # (K, 3, 3)
    turned = jnp.einsum("kij,bnj->kbni", R, clouds - c[:, None]) + c[:, None]  # (K, B, N, 3)
    out, cc, scale = fwd(turned.reshape(tta * b, *clouds.shape[1:]))
    s_k, q_k = (x.reshape(tta, b, 3) for x in denormalize_axis(out, cc, scale))
    s_back = jnp.einsum("kji,kbj->kbi", R, s_k)  # R^T s
    q_back = jnp.einsum("kji,kbj->kbi", R, q_k - c) + c
    sign = jnp.where(jnp.sum(s_back * s_back[:1], -1, keepdims=True) < 0, -1.0, 1.0)
    return sign * s_back, q_back, c


def _yaw_averaged_axes(fwd, clouds: Array, tta: int):
    """:meth:`Predictor.axes` with ``tta`` yaw turns (see there). ``clouds (B, N, 3)`` m."""
    return _average_turned_axes(*yaw_turned_axes(fwd, clouds, tta))


def _average_turned_axes(s_k: Array, q_k: Array, c: Array):
    """The average of :func:`yaw_turned_axes`' ``(K, B, 3)`` turned-back axes about the
    centroids ``c (B, 3)``: unit directions summed and normalised, points averaged and moved to
    the foot of the perpendicular from ``c`` (m)."""
    s = jnp.sum(s_k, 0)
    s = s / jnp.linalg.norm(s, axis=-1, keepdims=True)
    d = jnp.mean(q_k, 0) - c
    return s, c + d - jnp.sum(d * s, -1, keepdims=True) * s


def axis_errors(s_pred, q_pred, s_true, q_true, centroid=None) -> dict:
    """Per-sample axis errors: ``angle_deg`` (sign-invariant), ``dist_cm`` (line-to-line)
    and, with ``centroid (B, 3)``, ``offset_cm`` (distance from the true axis point nearest
    the cloud centroid to the predicted line). Inputs ``(B, 3)``, metres."""
    out = dict(angle_deg=np.asarray(axis_angle_error_deg(s_pred, s_true)),
               dist_cm=100 * np.asarray(line_distance(s_pred, q_pred, s_true, q_true)))
    if centroid is not None:
        out["offset_cm"] = 100 * np.asarray(offset_at_point(s_pred, q_pred, s_true, q_true, centroid))
    return out


def contact_metrics(pred: np.ndarray, true: np.ndarray) -> dict:
    """Point accuracy and IoU of the left (1) / right (2) contact classes."""
    pred, true = np.asarray(pred), np.asarray(true)
    out = dict(accuracy=float(np.mean(pred == true)))
    for k, name in ((1, "iou_left"), (2, "iou_right")):
        inter, union = np.sum((pred == k) & (true == k)), np.sum((pred == k) | (true == k))
        out[name] = float(inter / union) if union else None  # class absent in both
    return out
