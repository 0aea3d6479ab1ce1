"""Sensed failures, episode length and the paper's ranking (section IV-C).

Everything here reads only what a robot could sense: the right wrist's force-torque
sensor, finger proprioception and pad contact. The task's object state is read only for
``success`` and the dense ``progress`` metric (the paper's human judge), never for the
reward.

The three failures of the paper, plus a fourth for simulation:

- ``low_force``: the mean wrench norm over a waypoint is below ``low_force`` N after the
  manipulation has started (the hand moves in free space instead of manipulating);
- ``high_force``: a wrench norm above ``high_force`` N (fighting the object);
- ``grasp_lost``: a hand's finger gap fell below its ``min_gap`` (fingers closed past the
  part they held) or its pads sense no contact;
- ``nan``: the physics diverged (non-finite state); the rollout counts as failed at once.

The wrench norm combines force and torque as ``sqrt(|F|^2 + (|tau| / WRENCH_LENGTH)^2)``
(N), after removing the hand's own weight (known payload compensation, as on a robot)
and taring the remaining reading in the world frame when the fingers have closed.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array

from screwjax.episode import FAIL_GRASP, FAIL_HIGH, FAIL_LOW, FAIL_NAN, FAIL_NONE, Timing, mat_from_quat

WRENCH_LENGTH = 0.1  # m: 1 N m of torque counts like 10 N of force


@struct.dataclass
class Thresholds:
    """Per-task failure thresholds (documented in docs/tasks.md)."""

    low_force: float = 0.5  # N, mean wrench norm over a waypoint
    high_force: float = 40.0  # N
    min_gap_l: float = 0.01  # m, left finger gap below which the grasp is lost
    min_gap_r: float = 0.01  # m
    min_touch: float = 0.5  # N, total pad normal force below which the grasp is lost
    grace_waypoints: int = struct.field(pytree_node=False, default=1)  # no low-force check before


@struct.dataclass
class SensorLayout:
    """Column indices of the signals in ``sensordata`` (static, from the MjModel)."""

    force: tuple = struct.field(pytree_node=False)
    torque: tuple = struct.field(pytree_node=False)
    ft_quat: tuple = struct.field(pytree_node=False)
    gap_l: tuple = struct.field(pytree_node=False)
    gap_r: tuple = struct.field(pytree_node=False)
    touch_l: tuple = struct.field(pytree_node=False)
    touch_r: tuple = struct.field(pytree_node=False)
    obj: tuple = struct.field(pytree_node=False)  # the task's object sensors, in order
    payload_force: tuple = struct.field(pytree_node=False)  # world-frame sensor reading at rest
    payload_com: tuple = struct.field(pytree_node=False)  # hand's centre of mass in the sensor frame

    @staticmethod
    def from_model(m, obj_sensors: tuple[str, ...]) -> "SensorLayout":
        """The columns of a scene's sensors in ``MjModel`` ``m``; ``obj_sensors`` are the task's object
        sensors, in the order its ``success`` and ``progress`` read them."""
        import mujoco

        def cols(*names):
            out = []
            for n in names:
                s = m.sensor(n)
                out += list(range(int(s.adr[0]), int(s.adr[0] + s.dim[0])))
            return tuple(out)

        hand = m.body("r_hand").id
        mass = float(m.body_subtreemass[hand])
        # Centre of mass of the hand subtree, in the sensor site's frame (fingers at rest).
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        site = m.site("r_ft").id
        Rs, ps = d.site_xmat[site].reshape(3, 3), d.site_xpos[site]
        com = Rs.T @ (d.subtree_com[hand] - ps)
        g = np.asarray(m.opt.gravity)
        return SensorLayout(
            force=cols("r_force"), torque=cols("r_torque"), ft_quat=cols("r_ft_quat"),
            gap_l=cols("l_fa_pos", "l_fb_pos"), gap_r=cols("r_fa_pos", "r_fb_pos"),
            touch_l=cols("l_touch_a", "l_touch_b"), touch_r=cols("r_touch_a", "r_touch_b"),
            obj=cols(*obj_sensors) if obj_sensors else (),
            payload_force=tuple(float(x) for x in (-mass * g)), payload_com=tuple(float(x) for x in com))


class Signals(NamedTuple):
    """What one episode sensed; fields are ``(B,)`` for a batch."""

    failure: Array  # int code, see screwjax.episode.FAILURES
    waypoints: Array  # waypoints completed before the first failure (0..K)
    mean_wrench: Array  # N, mean wrench norm over the manipulation until the stop
    success: Array  # bool, read from the object state up to the stop
    progress: Array  # dense task metric in [0, 1] up to the stop
    stop_record: Array  # index of the record where the episode stopped


def wrench_norm(trace: Array, lay: SensorLayout, tare_index: int) -> Array:
    """Payload-compensated, tared wrench norm ``(..., R)`` in N from a trace ``(..., R, ns)``."""
    F = trace[..., jnp.array(lay.force)]
    tau = trace[..., jnp.array(lay.torque)]
    R = mat_from_quat(trace[..., jnp.array(lay.ft_quat)])  # sensor frame -> world
    f0 = jnp.asarray(lay.payload_force, trace.dtype)
    c = jnp.asarray(lay.payload_com, trace.dtype)
    f0_s = jnp.einsum("...ji,j->...i", R, f0)  # payload reading in the sensor frame
    Fw = jnp.einsum("...ij,...j->...i", R, F - f0_s)
    tw = jnp.einsum("...ij,...j->...i", R, tau - jnp.cross(c, f0_s))
    Fw = Fw - Fw[..., tare_index:tare_index + 1, :]
    tw = tw - tw[..., tare_index:tare_index + 1, :]
    return jnp.sqrt(jnp.sum(Fw ** 2, -1) + jnp.sum(tw ** 2, -1) / WRENCH_LENGTH ** 2)


def episode_signals(trace: Array, finite: Array, lay: SensorLayout, th: Thresholds, timing: Timing,
                    success_fn: Callable[[Array], Array], progress_fn: Callable[[Array], Array],
                    use_grasp: bool = True) -> Signals:
    """Score one episode from its trace.

    Args:
      trace: ``(R, nsensordata)`` sensordata every ``timing.record_every`` steps.
      finite: ``(R,)`` bool, whether the whole physics state was finite at each record.
      success_fn, progress_fn: task functions of the object sensors ``(R, n_obj)`` -> ``(R,)``.
      use_grasp: ``False`` ablates grasp-lost detection (paper Table IV).
    """
    K = timing.waypoints
    wp = jnp.asarray(timing.record_waypoint())
    tare = timing.manip_start // timing.record_every - 1
    # A record with any non-finite value is zeroed: a NaN left in would spread through the
    # per-waypoint means below and hide an earlier low-force stop.
    nan_r = ~finite | ~jnp.all(jnp.isfinite(trace), -1)
    safe = jnp.where(nan_r[:, None], 0.0, trace)
    w = wrench_norm(safe, lay, tare)
    # A finite reading too large to square in float32 (diverging MJX physics: MuJoCo C resets
    # such a state, MJX does not) is as diverged as a NaN, and its inf must not reach the means.
    w_bad = ~jnp.isfinite(w)
    nan_r = nan_r | w_bad
    w = jnp.where(w_bad, 0.0, w)
    manip = wp >= 0

    high_r = manip & (w > th.high_force)
    gap_l = jnp.sum(safe[:, jnp.array(lay.gap_l)], -1)
    gap_r = jnp.sum(safe[:, jnp.array(lay.gap_r)], -1)
    touch_l = jnp.sum(safe[:, jnp.array(lay.touch_l)], -1)
    touch_r = jnp.sum(safe[:, jnp.array(lay.touch_r)], -1)
    lost_r = manip & ((gap_l < th.min_gap_l) | (gap_r < th.min_gap_r)
                      | (touch_l < th.min_touch) | (touch_r < th.min_touch))
    lost_r = lost_r & use_grasp
    # Low force is judged on each waypoint's mean, and counts at that waypoint's last record.
    onehot = (wp[:, None] == jnp.arange(K)[None, :]).astype(w.dtype)  # (R, K)
    w_wp = (onehot.T @ w) / jnp.maximum(onehot.sum(0), 1)
    low_wp = (w_wp < th.low_force) & (jnp.arange(K) >= th.grace_waypoints)
    last_rec_of_wp = jnp.max(jnp.where(onehot > 0, jnp.arange(wp.shape[0])[:, None], -1), 0)
    low_r = jnp.zeros_like(manip).at[last_rec_of_wp].max(low_wp)

    R = trace.shape[0]
    idx = jnp.arange(R)
    def first(mask):
        return jnp.min(jnp.where(mask, idx, R))
    firsts = jnp.stack([first(nan_r), first(low_r), first(high_r), first(lost_r)])
    codes = jnp.array([FAIL_NAN, FAIL_LOW, FAIL_HIGH, FAIL_GRASP])
    j = jnp.argmin(firsts)  # ties: nan first, then the paper's order
    stop = firsts[j]
    failed = stop < R
    failure = jnp.where(failed, codes[j], FAIL_NONE)
    stop_rec = jnp.where(failed, stop, R - 1)
    waypoints = jnp.where(failed, jnp.clip(wp[jnp.minimum(stop, R - 1)], 0, K), K)
    upto = idx <= stop_rec
    use = manip & upto & ~nan_r
    mean_w = jnp.sum(jnp.where(use, w, 0.0)) / jnp.maximum(jnp.sum(use), 1)
    obj = safe[:, jnp.array(lay.obj)] if lay.obj else safe[:, :0]
    succ = jnp.any(success_fn(obj) & upto & ~nan_r)
    prog = jnp.max(jnp.where(upto & ~nan_r, jnp.clip(progress_fn(obj), 0.0, 1.0), 0.0))
    mean_w = jnp.where(failure == FAIL_NAN, jnp.inf, mean_w)
    return Signals(failure, waypoints.astype(jnp.int32), mean_w, succ, prog, stop_rec)


def rank_key(waypoints: Array, mean_wrench: Array, failure: Array, use_wrench: bool = True) -> Array:
    """Scalar cost ``(P,)``, lower is better: more waypoints first, then lower mean wrench (N).

    NaN rollouts (and any NaN/inf wrench) cost +inf and rank last, as mujoco_mpc maps NaN
    costs to +inf. ``use_wrench=False`` drops the mean-wrench tie-break (paper Table IV ablation).
    """
    w = jnp.clip(jnp.where(jnp.isfinite(mean_wrench), mean_wrench, 1e6), 0.0, 1e6)
    # w / (w + 50) is monotone, in [0, 1), and keeps ~1e-3 resolution between 1 N and 1.1 N
    # in float32, so a tie-break never outweighs one waypoint.
    tie = w / (w + 50.0) if use_wrench else 0.0
    cost = -waypoints.astype(jnp.float32) + tie
    return jnp.where((failure == FAIL_NAN) | ~jnp.isfinite(mean_wrench), jnp.inf, cost)
