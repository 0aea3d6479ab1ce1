"""One episode definition for both rollout engines (paper section IV-C, "execution").

A screw action becomes an *open-loop control sequence* before the rollout, and the
episode's outcome is computed from the *recorded sensor trace* after it. Both the MJX
engine and the MuJoCo C engine (:mod:`screwjax.engines`) run exactly these controls and
hand back exactly this trace, so the same code below scores either.

Timeline (all hands' targets are mocap poses, see ``tasks/gripper.py``):

1. ``approach``: both hands move from a pre-grasp pose, backed off along their approach
   axis, to the grasp points ``g_l``, ``g_r`` at the task's pre-defined orientations,
   then hold still for the last 40% of the phase;
2. ``close``: the fingers close and squeeze (grip held by contact and friction only);
3. ``manipulate``: the right hand tracks ``K`` waypoints ``T_k = exp([S] theta_k) T_0``
   relative to the left hand (paper eq. 1), ``settle`` physics steps per waypoint.

The trace holds ``sensordata`` every ``record_every`` steps plus a finite-state flag.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array

from screwjax import lie
from screwjax.screw import KIND_CODES, normalize, screw_waypoints

# Failure codes, in the order the paper lists them (index = code).
FAILURES = ("none", "low_force", "high_force", "grasp_lost", "nan")
FAIL_NONE, FAIL_LOW, FAIL_HIGH, FAIL_GRASP, FAIL_NAN = range(5)


@struct.dataclass
class Timing:
    """Episode timing in physics steps (static: changing it recompiles)."""

    approach: int = struct.field(pytree_node=False, default=40)
    close: int = struct.field(pytree_node=False, default=50)
    settle: int = struct.field(pytree_node=False, default=15)
    waypoints: int = struct.field(pytree_node=False, default=20)
    record_every: int = struct.field(pytree_node=False, default=5)

    def __post_init__(self):
        for k in ("approach", "close", "settle", "waypoints", "record_every"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ValueError(f"Timing.{k} must be an integer number of physics steps, got {v!r}")
            if int(getattr(self, k)) < 1:
                raise ValueError(f"Timing.{k} must be >= 1, got {getattr(self, k)}")
        for k in ("approach", "close", "settle"):
            if int(getattr(self, k)) % self.record_every:
                raise ValueError(f"Timing.{k}={getattr(self, k)} must be a multiple of "
                                 f"record_every={self.record_every}")

    @property
    def manip_start(self) -> int:
        """The physics step at which the manipulation (waypoint 0) starts."""
        return self.approach + self.close

    @property
    def nstep(self) -> int:
        """Physics steps in an episode."""
        return self.manip_start + self.settle * self.waypoints

    @property
    def nrecord(self) -> int:
        """``R``, the sensor records in an episode's trace."""
        return self.nstep // self.record_every

    def record_waypoint(self) -> np.ndarray:
        """``(R,)`` waypoint index (0-based) of each record; -1 before manipulation."""
        t = (np.arange(self.nrecord) + 1) * self.record_every - 1  # step of each record
        k = (t - self.manip_start) // self.settle
        return np.where(t >= self.manip_start, k, -1)


@struct.dataclass
class Plan:
    """Everything the controller needs for one episode, in the simulation frame.

    Shapes are unbatched here; engines vmap over a leading batch axis.
    """

    obj_pos: Array  # (3,) object base position in the simulation frame, m
    obj_quat: Array  # (4,) object base orientation (w, x, y, z)
    left_pre: Array  # (4, 4) left hand pre-grasp pose
    left_wp: Array  # (K + 1, 4, 4) left hand grasp pose then per-waypoint poses
    right_pre: Array  # (4, 4)
    right_wp: Array  # (K + 1, 4, 4) right hand grasp pose then the K screw waypoints


def quat_from_mat(R: Array) -> Array:
    """Rotation matrix ``(..., 3, 3)`` -> unit quaternion ``(w, x, y, z)`` with ``w >= 0``."""
    w = lie.log_so3(R)
    th = jnp.linalg.norm(w, axis=-1, keepdims=True)
    small = th < 1e-6
    axis = w / jnp.where(small, 1.0, th)
    q = jnp.concatenate([jnp.cos(th / 2), axis * jnp.sin(th / 2)], -1)
    return jnp.where(small, jnp.concatenate([jnp.ones_like(th), 0.5 * w], -1), q)


def mat_from_quat(q: Array) -> Array:
    """Unit quaternion ``(..., 4)`` ``(w, x, y, z)`` -> rotation matrix ``(..., 3, 3)``."""
    q = normalize(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack([
        jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        jnp.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        jnp.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def interp_pose(Ta: Array, Tb: Array, a: Array) -> Array:
    """Pose a fraction ``a`` in ``[0, 1]`` of the way from ``Ta`` to ``Tb`` (lerp + slerp)."""
    Ra, Rb = Ta[..., :3, :3], Tb[..., :3, :3]
    dR = lie.exp_so3(a[..., None] * lie.log_so3(jnp.swapaxes(Ra, -1, -2) @ Rb))
    p = (1 - a[..., None]) * Ta[..., :3, 3] + a[..., None] * Tb[..., :3, 3]
    return lie.make_se3(Ra @ dR, p)


# Every task's MJCF puts its object base here; rollouts always simulate the object at this
# pose and move the hands instead (see ``make_plan``).
SIM_OBJECT_POS = (0.45, 0.0, 0.0)
SIM_OBJECT_QUAT = (1.0, 0.0, 0.0, 0.0)


def make_plan(kind: str, s_hat, q, g_l, g_r, R_l, R_r, world_to_sim, theta_total: float,
              timing: Timing, pregrasp: float = 0.06, h=0.0, left_traj=None) -> Plan:
    """Turn a screw action (world frame) into a :class:`Plan`.

    Args:
      kind: screw kind (static string).
      s_hat, q: ``(3,)`` axis direction and point, world frame, m.
      g_l, g_r: ``(3,)`` grasp points (the hands' pinch points), world frame, m.
      R_l, R_r: ``(3, 3)`` grasp orientations of the hands, world frame.
      world_to_sim: ``(4, 4)`` rigid transform from the world frame to the simulation frame,
        in which the object base sits at ``SIM_OBJECT_POS`` (see
        :func:`tasks.base.world_to_sim`). The table and gravity are invariant under this
        planar motion, so simulating the object at one fixed pose and moving everything
        else is exact, keeps one compiled model for every pose, and avoids moving a mocap
        body with jointed children (which MJX 3.17 does not propagate to the children).
      theta_total: total joint displacement, rad (revolute kinds) or m (prismatic).
      pregrasp: approach distance, m, along each hand's ``-z``.
      h: pitch of the screw, m/rad (0: a pure rotation or, for prismatic, ignored).
      left_traj: optional ``(K, 4, 4)`` world poses of the left hand during the motion.
    """
    K = timing.waypoints
    X = jnp.asarray(world_to_sim)
    Rx = X[:3, :3]
    s_hat, q = Rx @ jnp.asarray(s_hat), Rx @ jnp.asarray(q) + X[:3, 3]
    g_l, g_r = Rx @ jnp.asarray(g_l) + X[:3, 3], Rx @ jnp.asarray(g_r) + X[:3, 3]
    R_l, R_r = Rx @ jnp.asarray(R_l), Rx @ jnp.asarray(R_r)
    TL = lie.make_se3(R_l, g_l)
    TR = lie.make_se3(R_r, g_r)
    back = lambda T: lie.make_se3(T[:3, :3], T[:3, 3] - pregrasp * T[:3, 2])
    theta = theta_total * jnp.arange(1, K + 1, dtype=TL.dtype) / K
    # Waypoints relative to the left hand (paper), mapped back through the left hand's poses.
    s_l, q_l = _to_frame(lie.inv_se3(TL), s_hat, q)
    T0 = lie.inv_se3(TL) @ TR
    rel = screw_waypoints(KIND_CODES[kind], s_l, q_l, T0, theta, h)
    left = jnp.broadcast_to(TL, (K, 4, 4)) if left_traj is None else X @ jnp.asarray(left_traj, TL.dtype)
    right = left @ rel
    return Plan(obj_pos=jnp.asarray(SIM_OBJECT_POS, TL.dtype), obj_quat=jnp.asarray(SIM_OBJECT_QUAT, TL.dtype),
                left_pre=back(TL), left_wp=jnp.concatenate([TL[None], left], 0),
                right_pre=back(TR), right_wp=jnp.concatenate([TR[None], right], 0))


def _to_frame(T: Array, s, q):
    R, p = T[:3, :3], T[:3, 3]
    return R @ normalize(jnp.asarray(s)), R @ jnp.asarray(q) + p


class Controls(NamedTuple):
    """What the engines apply at one physics step (simulation frame)."""

    ctrl: Array  # (nu,) finger targets: [l_fa, l_fb, r_fa, r_fb], m
    mocap_pos: Array  # (nmocap, 3) [obj_base, l_target, r_target]
    mocap_quat: Array  # (nmocap, 4)


def controls_at(plan: Plan, t: Array, timing: Timing, finger_open: float) -> Controls:
    """Actuator targets and mocap poses applied *before* physics step ``t`` (0-based)."""
    t = jnp.asarray(t)
    dt = plan.left_pre.dtype
    # Move during the first 60% of the approach, then hold so the impedance lag settles
    # before the fingers close (a grasp closed while lagging keeps that pre-load).
    a_app = jnp.clip((t + 1) / (0.6 * timing.approach), 0.0, 1.0).astype(dt)
    m = t - timing.manip_start
    k = jnp.clip(m // timing.settle, 0, timing.waypoints - 1)
    a_wp = jnp.where(m >= 0, ((m - k * timing.settle) + 1) / timing.settle, 0.0).astype(dt)

    def hand(pre, wp):
        approach = interp_pose(pre, wp[0], a_app)
        manip = interp_pose(wp[k], wp[k + 1], a_wp)
        return jnp.where(m >= 0, manip, approach)

    TL = hand(plan.left_pre, plan.left_wp)
    TR = hand(plan.right_pre, plan.right_wp)
    closed = t >= timing.approach
    fingers = jnp.where(closed, 0.0, finger_open).astype(dt) * jnp.ones(4, dt)
    pos = jnp.stack([plan.obj_pos, TL[:3, 3], TR[:3, 3]])
    quat = jnp.stack([plan.obj_quat, quat_from_mat(TL[:3, :3]), quat_from_mat(TR[:3, :3])])
    return Controls(fingers, pos, quat)


def control_sequence(plan: Plan, timing: Timing, finger_open: float) -> Controls:
    """All controls of an episode, ``(nstep, ...)`` per field (used by the C engine)."""
    t = jnp.arange(timing.nstep)
    return jax.vmap(lambda tt: controls_at(plan, tt, timing, finger_open))(t)


def initial_hand_qpos(plan: Plan) -> tuple[Array, Array]:
    """Free-joint qpos ``(7,)`` of the left and right wrists at their pre-grasp poses."""
    f = lambda T: jnp.concatenate([T[:3, 3], quat_from_mat(T[:3, :3])])
    return f(plan.left_pre), f(plan.right_pre)
