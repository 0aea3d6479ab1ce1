"""Simulated human demonstrations: both wrists' pose trajectories doing a task.

The human does the task along the task's true screw axis, but a human wrist is not a
robot pinch point: each wrist sits ``WRIST_BACK`` behind the grasp along the approach
axis and is turned by a few degrees (the embodiment gap, fixed per demo), and the hand
tracker adds the paper's noise (levels 1-5: positions N(0, 1.0..3.0 cm), orientations
N(0, 2.5..12.5 deg), see :mod:`screwjax.noise`) to the right hand's motion relative to
the left, which is what the paper's controlled study perturbs.

This is what :func:`screwjax.extract.fit_screw` parses when a run starts "from a demo".
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from screwjax.noise import PAPER_LEVELS
from screwjax.screw import KIND_CODES, screw_waypoints
from tasks.base import Pose, Task

WRIST_BACK = 0.07  # m from the grasp point back to the human wrist
GAP_DEG = 8.0  # deg, embodiment-gap rotation of the wrist frame (random axis per demo)


def _rotvec_matrix(v) -> np.ndarray:
    """Rodrigues in float64 numpy (host side; demos are generated once per trial)."""
    v = np.asarray(v, np.float64)
    th = np.linalg.norm(v)
    if th < 1e-12:
        return np.eye(3)
    k = v / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def simulated_demo(task: Task, pose: Pose, noise_level: int, rng: np.random.Generator,
                   frames: int = 20, instance: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Left and right wrist world poses ``(frames, 4, 4)`` of a noisy human demonstration.

    ``noise_level`` 0 is noise-free; 1-5 are the paper's levels.
    """
    if not 0 <= noise_level <= len(PAPER_LEVELS):
        raise ValueError(f"noise_level must be in 0..{len(PAPER_LEVELS)}, got {noise_level}")
    if frames < 3:
        raise ValueError(f"frames must be >= 3, got {frames}")
    a = task.true_action(pose, instance)
    R_l, R_r = task.grasp_rotations(pose, instance)

    def wrist(R, g):
        gap = _rotvec_matrix(rng.normal(size=3) * np.radians(GAP_DEG) / np.sqrt(3))
        Rw = R @ gap
        return lie_np(Rw, np.asarray(g, float) - WRIST_BACK * Rw[:, 2])

    TL, TR = wrist(R_l, a.g_l), wrist(R_r, a.g_r)
    TLi = np.linalg.inv(TL)
    s_l = TLi[:3, :3] @ np.asarray(a.s_hat, float)
    q_l = TLi[:3, :3] @ np.asarray(a.q, float) + TLi[:3, 3]
    theta = np.linspace(0.0, task.theta_total, frames)
    # Full-precision matmuls: on NVIDIA GPUs jax's default float32 matmul is TF32, which
    # leaves rotations ~1e-3 from orthonormal (seen on an H100), past fit_screw's rigidity check.
    with jax.default_matmul_precision("highest"):
        rel = np.asarray(screw_waypoints(KIND_CODES[task.kind], jnp.asarray(s_l), jnp.asarray(q_l),
                                         jnp.asarray(TLi @ TR), jnp.asarray(theta)), np.float64)
    if noise_level > 0:
        sp, sr = PAPER_LEVELS[noise_level - 1]
        for k in range(frames):
            rel[k, :3, :3] = rel[k, :3, :3] @ _rotvec_matrix(rng.normal(size=3) * sr)
            rel[k, :3, 3] += rng.normal(size=3) * sp
    left = np.broadcast_to(TL, (frames, 4, 4)).copy()
    return left, left @ rel


def lie_np(R, p) -> np.ndarray:
    """The ``(4, 4)`` homogeneous transform of rotation ``R (3, 3)`` and translation ``p (3,)`` m."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T
