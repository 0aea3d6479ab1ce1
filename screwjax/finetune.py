"""Self-supervised screw-action fine-tuning: one CEM trial on one task at one pose.

``run_trial`` ties :mod:`screwjax.cem` (ask/tell) to an engine through
:mod:`screwjax.execute`. With the MJX backend one CEM epoch (sample, roll out the whole
population, score, refit) is a single jit-compiled call; with the C backend the rollout
runs in MuJoCo's threads between the jitted ``ask`` and ``tell``. Success is read from the
simulator (the paper's human judge) and stops the trial.
"""
from __future__ import annotations

import functools
from typing import Callable, Optional

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh

from screwjax import cem, shard
from screwjax.engines import MJX_BACKENDS, resolve_backend
from screwjax.episode import FAILURES, Plan, Timing
from screwjax.execute import _plans, _scorer, _task_engine, check_batch_memory, validate_action
from screwjax.metrics import axis_angle_error_deg, line_distance
from screwjax.reward import rank_key
from screwjax.screw import ScrewAction
from tasks.base import Pose, Task, world_to_sim


def axis_errors(task: Task, s, q, pose: Pose, instance: int = 0) -> tuple[float, float]:
    """Angle (deg) and position error (cm) of an axis against the task's truth at ``pose``.

    For revolute kinds the position error is the line-to-line distance; for prismatic
    axes (where the line's position is irrelevant) it is reported as 0.
    """
    t = task.true_action(pose, instance)
    ang = float(axis_angle_error_deg(jnp.asarray(s), t.s_hat))
    if task.kind == "prismatic":
        return ang, 0.0
    return ang, 100.0 * float(line_distance(jnp.asarray(s), jnp.asarray(q), t.s_hat, t.q))


def sigma_from_uncertainty(cfg: cem.CEMConfig, unc, scale: float = 1.0) -> np.ndarray:
    """Initial CEM spreads ``(D,)`` widened to what the demonstration leaves open.

    ``unc``: an :class:`screwjax.extract.AxisUncertainty` (rms angle in rad, rms line offset
    in m). Both are spreads in the two directions normal to the axis, so each of the
    three perturbed components gets ``rms / sqrt(2)``; the config's own sigmas stay the
    floor (a well-determined axis keeps the paper's settings). Pitch and grasp sigmas are
    the config's.
    """
    wide = np.array(cfg.sigma0(), np.float64)
    wide[0:3] = max(cfg.sigma_s, scale * unc.direction_rad / np.sqrt(2.0))
    wide[3:6] = max(cfg.sigma_q, scale * unc.position_m / np.sqrt(2.0))
    return wide.astype(np.float32)


def candidate_plans(cfg: cem.CEMConfig, kind: str, theta_total: float, timing: Timing, init: cem.Init,
                    eps: jax.Array, consts: tuple) -> Plan:
    """Plans ``(P, ...)`` of the CEM candidates ``init + eps`` (``eps`` ``(P, D)``, world frame).

    Every explored parameter reaches the plan: direction, point (or Plücker moment), pitch
    (m/rad) and grasp points (m), as :func:`screwjax.cem.candidates` perturbs them.
    ``consts``: ``(R_l (3, 3), R_r (3, 3), world_to_sim (4, 4))`` of the trial's pose, shared by
    every candidate. Pure, so it can be jitted or traced into an epoch.
    """
    s, q, h, gl, gr = cem.candidates(cfg, init, eps)
    P = eps.shape[0]  # cfg.population, or a device's share of the padded population
    rep = lambda x: jnp.broadcast_to(x, (P,) + x.shape)
    R_l, R_r, X = consts
    return _plans(kind, s, q, h, gl, gr, rep(R_l), rep(R_r), rep(X), theta_total, timing)


@functools.lru_cache(maxsize=None)
def _epoch_fns(task: Task, instance: int, cfg: cem.CEMConfig, kind: str, backend: str, use_grasp: bool,
               mesh: Optional[Mesh] = None):
    """Jitted pieces of one epoch, shared by every trial with the same settings.

    ``mesh`` (MJX only, more than one device): the population is padded and sharded over
    it by :func:`screwjax.shard.make_epoch`; ``None`` keeps the unsharded fused step.
    """
    score = _scorer(task, instance, use_grasp)
    eng = _task_engine(task, instance, backend)

    def plans_of(init, eps, consts):
        return candidate_plans(cfg, kind, float(task.theta_total), task.timing, init, eps, consts)

    ask = jax.jit(lambda st: cem.ask(cfg, st))
    plans = jax.jit(plans_of)
    tell = jax.jit(lambda st, eps, sig: cem.tell(cfg, st, eps, sig.waypoints, sig.mean_wrench, sig.failure))

    if backend == "mjx" and mesh is not None:
        evaluate = lambda eps, init, consts: score(*eng._run(plans_of(init, eps, consts)))
        return shard.make_epoch(cfg, evaluate, mesh, n_args=2)

    if backend in MJX_BACKENDS:
        def fused(st, init, consts):
            st, eps = cem.ask(cfg, st)
            tr = eng._run(plans_of(init, eps, consts))
            sig = score(*tr)
            return cem.tell(cfg, st, eps, sig.waypoints, sig.mean_wrench, sig.failure), eps, sig
        return jax.jit(fused)

    def split(st, init, consts, relabel=None):
        st, eps = ask(st)
        # (run_trial has checked this batch against the host's memory, from shapes, before the
        # archive and the first draws: computing plans first could wake the out-of-memory killer.)
        sig = score(*eng.rollout(plans(init, eps, consts)))
        ranked = sig if relabel is None else relabel(eps, sig)
        return tell(st, eps, ranked), eps, sig
    return split


def run_trial(task: Task, init: ScrewAction, pose: Pose, cfg: cem.CEMConfig, key: jax.Array,
              backend: str = "auto", instance: int = 0, use_grasp: bool = True,
              on_epoch: Optional[Callable[[dict], None]] = None,
              mesh: Optional[Mesh | int] = None, sigma0: Optional[np.ndarray] = None,
              relabel: Optional[Callable] = None) -> dict:
    """Fine-tune ``init`` (world frame) with CEM until the first success or ``cfg.epochs``.

    Returns a JSON-friendly dict: success, epochs (refits before the success, the paper's
    convention: 0 = the first epoch succeeded), episodes (index of the first successful
    episode, 1-based; all episodes run if none succeeded), final axis and its errors,
    and a per-epoch history.

    ``mesh``: a :class:`jax.sharding.Mesh` (or a device count for
    :func:`screwjax.shard.make_mesh`) to shard the population over (backend ``mjx`` only;
    ignored by the C engine). ``None`` or a single device keeps the unsharded path.
    ``sigma0``: initial spreads ``(D,)`` (default ``cfg.sigma0()``), e.g.
    :func:`sigma_from_uncertainty`; not compiled in, so trials share one compile.
    ``relabel``: diagnostics only, C engine only: ``(eps (P, D), signals) -> signals`` that
    CEM ranks by instead of the sensed ones. Success and the history still use the sensed
    signals; a failed trial's final axis is the best of CEM's archive, so of the relabelled
    ranking. ``benchmarks/ranking_bound.py`` uses it for oracle rankings; the method itself
    never passes it.

    Raises ``ValueError`` before anything compiles for an invalid ``cfg`` or an ``init`` with a
    non-finite or zero-length axis, a non-finite pitch or a grasp outside the workspace.
    """
    cfg.validate()
    validate_action(init, "init")
    backend = resolve_backend(backend)
    if isinstance(mesh, int):
        mesh = shard.make_mesh(mesh)
    if backend == "mjx-warp" and mesh is not None and mesh.devices.size > 1:
        raise ValueError(f"a population sharded over {mesh.devices.size} devices needs backend 'mjx' (MJX's JAX "
                         f"implementation); 'mjx-warp' runs on one device")
    if backend != "mjx" or (mesh is not None and mesh.devices.size == 1):
        mesh = None
    if relabel is not None and backend != "c":
        raise ValueError(f"relabel needs the C engine (MJX fuses ranking into its jitted epoch), got backend {backend!r}")
    step = (_epoch_fns(task, instance, cfg, init.kind, backend, use_grasp) if mesh is None else
            _epoch_fns(task, instance, cfg, init.kind, backend, use_grasp, mesh))
    if relabel is not None:
        step = functools.partial(step, relabel=relabel)
    R_l, R_r = task.grasp_rotations(pose, instance)
    consts = tuple(jnp.asarray(x, jnp.float32) for x in (R_l, R_r, world_to_sim(pose)))
    ini = cem.Init.of(init)
    if mesh is None:
        # From shapes alone, before the archive and the first epoch's draws are allocated (the
        # sharded path checks each device's share while tracing).
        check_batch_memory(task, cfg.population, instance, backend)
    st = cem.init_state(cfg, key, sigma0)
    if mesh is not None:
        st, ini, consts = shard.replicate((st, ini, consts), mesh)
    history, success, first_ep, final = [], False, None, None
    P = cfg.population
    for epoch in range(cfg.epochs):
        st, eps, sig = step(st, ini, consts)
        sig = jax.tree.map(np.asarray, sig)
        s, q, h, gl, gr = jax.tree.map(np.asarray, cem.candidates(cfg, ini, jnp.asarray(eps)))
        # The epoch's best as CEM ranks it (a diverged rollout ranks last, however far it got).
        i_best = int(np.argmin(np.asarray(rank_key(sig.waypoints, sig.mean_wrench, sig.failure,
                                                   cfg.use_wrench))))
        ang, cm = axis_errors(task, s[i_best], q[i_best], pose, instance)
        mean_s, mean_q = (np.asarray(x)[0] for x in cem.candidates(cfg, ini, st.mu[None])[:2])
        ang_mu, cm_mu = axis_errors(task, mean_s, mean_q, pose, instance)
        rec = {"epoch": epoch + 1, "best_waypoints": int(sig.waypoints[i_best]),
               "best_mean_wrench": float(sig.mean_wrench[i_best]),
               "successes": int(sig.success.sum()),
               "failures": {f: int((sig.failure == i).sum()) for i, f in enumerate(FAILURES)},
               "best_axis_error_deg": ang, "best_axis_error_cm": cm,
               "mean_axis_error_deg": ang_mu, "mean_axis_error_cm": cm_mu,
               "sigma": np.asarray(st.sigma).tolist()}
        history.append(rec)
        if on_epoch:
            on_epoch(rec)
        if sig.success.any():
            j = int(np.argmax(sig.success))
            success, first_ep = True, epoch * P + j + 1
            final = (s[j], q[j], h[j], gl[j], gr[j])
            break
    if final is None:
        e, _ = cem.best(cfg, st)
        final = tuple(np.asarray(x)[0] for x in cem.candidates(cfg, ini, e[None]))
    ang, cm = axis_errors(task, final[0], final[1], pose, instance)
    n_ep = first_ep if success else len(history) * P
    return {"task": task.name, "success": success, "epochs": (n_ep - 1) // P if success else len(history),
            "episodes": n_ep, "axis_error_deg": ang, "axis_error_cm": cm,
            "final_axis": {"kind": init.kind, "s_hat": final[0].tolist(), "q": final[1].tolist(),
                           "h": float(final[2]), "g_l": final[3].tolist(), "g_r": final[4].tolist()},
            "pose": {"x": pose.x, "y": pose.y, "yaw": pose.yaw}, "history": history}
