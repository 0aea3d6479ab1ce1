"""Execute batches of screw actions on a task and report what was sensed.

This is the one entry point the CEM, the scripts and the tests use:
``execute(task, actions, poses)`` turns world-frame screw actions into plans
(:mod:`screwjax.episode`), rolls them out with the chosen engine
(:mod:`screwjax.engines`) and scores the traces (:mod:`screwjax.reward`).
"""
from __future__ import annotations

import functools
from typing import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from screwjax.engines import Trace, make_engine, resolve_backend
from screwjax.episode import FAILURES, Plan, make_plan
from screwjax.reward import Signals, episode_signals
from screwjax.screw import ScrewAction, kind_code, validate_axis
from tasks import gripper
from tasks.base import WORKSPACE_HI, WORKSPACE_LO, Pose, Task, world_to_sim


def validate_action(a: ScrewAction, name: str = "action") -> None:
    """Host-side checks with clear messages (NaN axis, pitch or left-hand trajectory, zero direction,
    grasp outside workspace)."""
    kind_code(a.kind)
    validate_axis(a.s_hat, a.q, name)
    h = np.asarray(a.h, np.float64)
    if not np.all(np.isfinite(h)):
        raise ValueError(f"{name}: pitch h must be finite (m/rad), got {h.tolist()}")
    if a.left_traj is not None:
        lt = np.asarray(a.left_traj, np.float64)
        if lt.ndim < 3 or lt.shape[-2:] != (4, 4):
            raise ValueError(f"{name}: left_traj must be finite (K, 4, 4) world poses, got shape {lt.shape}")
        if not np.all(np.isfinite(lt)):
            raise ValueError(f"{name}: left_traj must be finite (K, 4, 4) world poses, got NaN or inf")
    for k in ("g_l", "g_r"):
        g = np.asarray(getattr(a, k), np.float64)
        if not np.all(np.isfinite(g)):
            raise ValueError(f"{name}: grasp point {k} must be finite, got {g.tolist()}")
        bad = (g < WORKSPACE_LO) | (g > WORKSPACE_HI)
        if np.any(bad):
            raise ValueError(f"{name}: grasp point {k}={np.round(g, 3).tolist()} m is outside the workspace "
                             f"[{WORKSPACE_LO.tolist()}, {WORKSPACE_HI.tolist()}] (world frame, m)")


@functools.partial(jax.jit, static_argnames=("kind", "timing", "theta_total"))
def _plans(kind, s_hat, q, h, g_l, g_r, R_l, R_r, world_to_sim, theta_total, timing, left_traj=None):
    f = lambda s, q, h, gl, gr, Rl, Rr, X, lt: make_plan(kind, s, q, gl, gr, Rl, Rr, X, theta_total=theta_total,
                                                         timing=timing, h=h, left_traj=lt)
    return jax.vmap(f)(s_hat, q, h, g_l, g_r, R_l, R_r, world_to_sim, left_traj)


def make_plans(task: Task, actions: ScrewAction, poses: Sequence[Pose], instance: int = 0) -> Plan:
    """Batched plans for ``B`` actions (fields ``(B, 3)``, pitch ``h`` ``(B,)`` or a scalar, m/rad,
    ``left_traj`` ``(B, K, 4, 4)``, ``(K, 4, 4)`` or None, world frame) at ``B`` object poses."""
    B = len(poses)
    lt = actions.left_traj
    if lt is not None:
        lt = jnp.asarray(lt, jnp.float32)
        K = task.timing.waypoints
        if lt.shape[-3:] != (K, 4, 4):
            raise ValueError(f"left_traj must hold one (4, 4) left-hand pose per waypoint, (..., {K}, 4, 4) "
                             f"for {task.name!r}, got shape {tuple(lt.shape)}")
        lt = jnp.broadcast_to(lt, (B, K, 4, 4))
    s = jnp.broadcast_to(jnp.asarray(actions.s_hat, jnp.float32), (B, 3))
    q = jnp.broadcast_to(jnp.asarray(actions.q, jnp.float32), (B, 3))
    h = jnp.broadcast_to(jnp.asarray(actions.h, jnp.float32), (B,))
    gl = jnp.broadcast_to(jnp.asarray(actions.g_l, jnp.float32), (B, 3))
    gr = jnp.broadcast_to(jnp.asarray(actions.g_r, jnp.float32), (B, 3))
    rots = [task.grasp_rotations(p, instance) for p in poses]
    R_l = jnp.asarray(np.stack([r[0] for r in rots]), jnp.float32)
    R_r = jnp.asarray(np.stack([r[1] for r in rots]), jnp.float32)
    X = jnp.asarray(np.stack([world_to_sim(p) for p in poses]), jnp.float32)
    return _plans(actions.kind, s, q, h, gl, gr, R_l, R_r, X, float(task.theta_total), task.timing, lt)


def check_batch_memory(task: Task, n: int, instance: int = 0, backend: str = "auto") -> None:
    """Raise :class:`screwjax.memory.TooLargeForDevice` if ``n`` rollouts of ``task`` at once would
    not fit the engine's memory, from shapes alone: before any of their plans is built."""
    pose = Pose()
    action = task.true_action(pose, instance)
    # Shapes only: tracing the one plan compiles nothing.
    one = jax.eval_shape(lambda: make_plans(task, action, [pose], instance))
    shapes = jax.tree.map(lambda x: jax.ShapeDtypeStruct((int(n),) + x.shape[1:], x.dtype), one)
    _task_engine(task, instance, backend).check_fits(shapes)


@functools.lru_cache(maxsize=None)
def _scorer(task: Task, instance: int, use_grasp: bool):
    lay, th, tm = task.layout(instance), task.thresholds, task.timing
    sf, pf = task.success_fn(instance), task.progress_fn(instance)
    f = lambda tr, ok: episode_signals(tr, ok, lay, th, tm, sf, pf, use_grasp)
    return jax.jit(jax.vmap(f))


@functools.lru_cache(maxsize=None)
def _task_engine(task: Task, instance: int, backend: str):
    # One engine per task, instance and backend: ``task.model()`` builds a fresh MjModel,
    # and an engine per call would recompile its jitted controls (MJX: the whole rollout)
    # and keep one more thread pool alive every time.
    return make_engine(backend, task.model(instance), task.timing, gripper.FINGER_OPEN, task.grasp_model(instance))


def rollout_plans(task: Task, plans: Plan, instance: int = 0, backend: str = "auto") -> Trace:
    """Roll a batch of plans (fields ``(B, ...)``, simulation frame) out in one engine call."""
    return _task_engine(task, instance, resolve_backend(backend)).rollout(plans)


def score(task: Task, trace: Trace, instance: int = 0, use_grasp: bool = True) -> Signals:
    """What a batch of episodes sensed (fields ``(B,)``), read from their recorded traces;
    ``use_grasp=False`` leaves the grasp-lost check out (an ablation)."""
    return _scorer(task, instance, use_grasp)(trace.sensordata, trace.finite)


def execute(task: Task, actions: ScrewAction, poses: Sequence[Pose], instance: int = 0,
            backend: str = "auto", use_grasp: bool = True, validate: bool = True) -> Signals:
    """Roll out ``B = len(poses)`` screw actions (world frame) and return their :class:`Signals`."""
    if validate:
        validate_action(jax.tree.map(np.asarray, actions))  # batched fields are checked row-wise
    plans = make_plans(task, actions, poses, instance)
    return score(task, rollout_plans(task, plans, instance, backend), instance, use_grasp)


def signals_to_records(sig: Signals) -> list[dict]:
    """JSON-friendly per-rollout dicts."""
    sig = jax.tree.map(np.asarray, sig)
    return [{"success": bool(sig.success[i]), "failure": FAILURES[int(sig.failure[i])],
             "waypoints_completed": int(sig.waypoints[i]),
             "mean_wrench": float(sig.mean_wrench[i]) if np.isfinite(sig.mean_wrench[i]) else None,
             "progress": float(sig.progress[i])} for i in range(len(sig.failure))]
