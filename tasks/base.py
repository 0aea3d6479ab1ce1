"""The task interface: a scene, its ground truth, success rule and simulated human demos.

A :class:`Task` owns its MJCF (built from ``tasks/gripper.py`` plus the task's object),
knows its screw kind, the ground-truth screw action *in the object frame* (for evaluation
and success checks only, never for the reward), the hands' pre-defined grasp
orientations, failure thresholds, and object-instance parameters (instance 0 is the
training object; others are "a new object of the same category").

Object poses are ``(x, y, yaw)`` of the object's base on the table (m, m, rad). The base
is clamped to the table (a heavy or held base). Rollouts simulate it at its MJCF pose
``Pose()`` and move the hands by the inverse transform, which is exact because the table
and gravity are invariant under planar motions; so one compiled model serves every pose.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING, Any, Callable

import jax.numpy as jnp
import numpy as np

from screwjax.episode import Timing
from screwjax.reward import SensorLayout, Thresholds
from screwjax.screw import ScrewAction
from tasks import gripper

if TYPE_CHECKING:  # imported where a model is built
    import mujoco

# Workspace: grasp points must lie in this box (world frame, m) or the action is refused.
WORKSPACE_LO = np.array([-0.2, -0.6, 0.0])
WORKSPACE_HI = np.array([1.1, 0.6, 0.9])


@dataclasses.dataclass(frozen=True)
class Pose:
    """Object base pose on the table: position ``(x, y)`` in m, ``yaw`` in rad."""

    x: float = 0.45
    y: float = 0.0
    yaw: float = 0.0

    def matrix(self) -> np.ndarray:
        """``T_world_object`` ``(4, 4)``: rotation by ``yaw`` about z, translation ``(x, y, 0)`` m."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        T = np.eye(4)
        T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        T[:3, 3] = [self.x, self.y, 0.0]
        return T

    def quat(self) -> np.ndarray:
        """The yaw as a unit quaternion ``(4,)`` (w, x, y, z; MuJoCo's order)."""
        return np.array([np.cos(self.yaw / 2), 0.0, 0.0, np.sin(self.yaw / 2)])


def world_to_sim(pose: Pose) -> np.ndarray:
    """``(4, 4)`` transform from the world frame to the simulation frame, where the object
    base sits at the MJCF's default pose ``Pose()`` (see ``screwjax.episode.make_plan``)."""
    return Pose().matrix() @ np.linalg.inv(pose.matrix())


@dataclasses.dataclass(frozen=True)
class ObjectParts:
    """The task-specific MJCF pieces that :func:`tasks.gripper.scene_xml` assembles."""

    body: str  # must define the mocap body "obj_base"
    pairs: str  # <pair> elements (pads vs parts, parts vs parts)
    sensors: str = ""  # object sensors, named in Task.obj_sensors
    equality: str = ""


class Task:
    """Base class; subclasses set the class attributes and implement the abstract methods."""

    name: str = ""
    kind: str = ""  # "prismatic" | "revolute" | "revolute3d"
    theta_total: float = 4.0  # rad, or m for prismatic
    thresholds: Thresholds = Thresholds()
    timing: Timing = Timing()
    obj_sensors: tuple[str, ...] = ()
    instances: tuple[dict, ...] = ({},)  # object-instance parameters; 0 = training object
    pose_range = {"x": (0.40, 0.50), "y": (-0.08, 0.08), "yaw": (-0.5, 0.5)}  # m, m, rad

    # ----- to implement -------------------------------------------------------------
    def object_parts(self, p: dict) -> ObjectParts:
        """The object's MJCF for instance parameters ``p`` (one entry of ``instances``), in the
        object frame (the mocap body ``obj_base``; metres)."""
        raise NotImplementedError

    def true_action_local(self, p: dict) -> ScrewAction:
        """Ground-truth screw action in the object frame (evaluation only)."""
        raise NotImplementedError

    def grasp_rotations_local(self, p: dict) -> tuple[np.ndarray, np.ndarray]:
        """Pre-defined hand orientations ``(R_l, R_r)`` (3, 3) in the object frame."""
        raise NotImplementedError

    def success(self, obj: jnp.ndarray, p: dict) -> jnp.ndarray:
        """``(R, n_obj)`` object sensor records -> ``(R,)`` bool: task achieved."""
        raise NotImplementedError

    def progress(self, obj: jnp.ndarray, p: dict) -> jnp.ndarray:
        """``(R, n_obj)`` -> ``(R,)`` dense metric in [0, 1] (fraction of the task done)."""
        raise NotImplementedError

    # ----- provided -------------------------------------------------------------------
    def params(self, instance: int = 0) -> dict:
        """A copy of instance ``instance``'s parameters; raises ``ValueError`` naming the valid range."""
        if not 0 <= instance < len(self.instances):
            raise ValueError(f"task {self.name!r} has instances 0..{len(self.instances) - 1}, "
                             f"got {instance}")
        return dict(self.instances[instance])

    def xml(self, instance: int = 0, solver: tuple[int, int] | None = None) -> str:
        """The whole scene's MJCF (table, both hands, the object base at
        ``screwjax.episode.SIM_OBJECT_POS``, solver caps: ``solver``, default :attr:`solver_caps`)."""
        parts = self.object_parts(self.params(instance))
        return gripper.scene_xml(self.name, parts.body, parts.pairs, parts.equality, parts.sensors,
                                 solver=solver or self.solver_caps)

    # (Newton iterations, line-search iterations) written into the scene's MJCF in place of
    # gripper.SOLVER_ITERATIONS (4, 8); None: those. Set by :meth:`with_solver`, a what-if of
    # the benchmarks.
    solver_iterations: tuple[int, int] | None = None
    # The caps of the steps before the manipulation starts (the approach and the fingers
    # closing, ``Timing.manip_start`` steps), where a scene's grasp may need more than the rest
    # of its episode (close_laptop); None: ``solver_caps`` there too.
    grasp_solver_iterations: tuple[int, int] | None = None

    @property
    def solver_caps(self) -> tuple[int, int]:
        """(Newton iterations, line-search iterations) this task's scene runs with from the
        manipulation's first step on, its own or the scenes' default."""
        return self.solver_iterations or gripper.SOLVER_ITERATIONS

    @property
    def grasp_solver_caps(self) -> tuple[int, int]:
        """(Newton iterations, line-search iterations) of the steps before the manipulation."""
        return self.grasp_solver_iterations or self.solver_caps

    @functools.lru_cache(maxsize=None)
    def _scene(self, instance: int, caps: tuple[int, int]) -> "mujoco.MjModel":
        import mujoco
        return mujoco.MjModel.from_xml_string(self.xml(instance, caps))

    def model(self, instance: int = 0) -> "mujoco.MjModel":
        """The compiled scene of ``instance`` with :attr:`solver_caps` (cached: the engines'
        compilations key on it)."""
        return self._scene(instance, self.solver_caps)

    def grasp_model(self, instance: int = 0) -> "mujoco.MjModel":
        """The scene the engines step before the manipulation starts: :meth:`model` itself
        unless :attr:`grasp_solver_caps` differ, else the same scene compiled with those caps
        (the two differ in ``opt.iterations`` and ``opt.ls_iterations`` only)."""
        return self._scene(instance, self.grasp_solver_caps)

    @functools.lru_cache(maxsize=None)
    def layout(self, instance: int = 0) -> SensorLayout:
        """Where the F/T, grasp and object sensors sit in ``sensordata``."""
        return SensorLayout.from_model(self.model(instance), self.obj_sensors)

    def success_fn(self, instance: int = 0) -> Callable:
        """:meth:`success` with instance ``instance``'s parameters bound: ``(R, n_obj) -> (R,)``."""
        p = self.params(instance)
        return lambda obj: self.success(obj, p)

    def progress_fn(self, instance: int = 0) -> Callable:
        """:meth:`progress` with instance ``instance``'s parameters bound: ``(R, n_obj) -> (R,)``."""
        p = self.params(instance)
        return lambda obj: self.progress(obj, p)

    def sample_pose(self, rng: np.random.Generator) -> Pose:
        """A uniform object pose in ``pose_range`` (x, y in metres, yaw in radians)."""
        r = self.pose_range
        return Pose(*(float(rng.uniform(*r[k])) for k in ("x", "y", "yaw")))

    def true_action(self, pose: Pose = Pose(), instance: int = 0) -> ScrewAction:
        """Ground-truth screw action in the world frame for an object at ``pose``."""
        a = self.true_action_local(self.params(instance))
        return transform_action(a, pose.matrix())

    def grasp_rotations(self, pose: Pose = Pose(), instance: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The hands' orientations ``(R_l, R_r)`` ``(3, 3)`` in the world frame for an object at ``pose``."""
        R_l, R_r = self.grasp_rotations_local(self.params(instance))
        Rz = pose.matrix()[:3, :3]
        return Rz @ R_l, Rz @ R_r

    def _what_if(self, thresholds: Thresholds, solver_iterations: tuple[int, int] | None,
                 grasp_solver_iterations: tuple[int, int] | None) -> "Task":
        """A fresh instance (own model, engine and scorer caches) with these settings."""
        t = type(self)()
        t.thresholds, t.solver_iterations = thresholds, solver_iterations
        t.grasp_solver_iterations = grasp_solver_iterations
        return t

    def with_high_force_scale(self, scale: float) -> "Task":
        """A fresh instance of this task whose ``high_force`` threshold (N) is ``scale`` times
        this one's (a what-if for the benchmarks; the cached scorer of ``self`` is not reused).
        ``scale == 1`` returns ``self``."""
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"high-force scale must be a finite number > 0, got {scale}")
        if scale == 1.0:
            return self
        return self._what_if(dataclasses.replace(self.thresholds, high_force=self.thresholds.high_force * scale),
                             self.solver_iterations, self.grasp_solver_iterations)

    def with_solver(self, caps: tuple[int, int] | None) -> "Task":
        """A fresh instance of this task whose model caps the Newton solver at ``caps[0]``
        iterations and its line search at ``caps[1]`` at every step, grasp included, in both
        engines (the scenes' own: 4 and 8; close_laptop's 6 and 12 until the manipulation starts).

        A what-if for the benchmarks: batched MJX pays the cap at every step (a vmapped
        while-loop runs until every rollout has converged, and the line search's steps are a
        scan), MuJoCo C only what each step needs. ``None`` (a ``--solver`` flag left unset),
        or the caps this task already has at every step, return ``self``."""
        if caps is None:
            return self
        if len(caps) != 2:
            raise ValueError(f"solver caps must be (iterations, ls_iterations), got {caps!r}")
        for flag, v in zip(("iterations", "ls_iterations"), caps):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"solver {flag} must be an integer >= 1, got {v!r}")
        caps = (int(caps[0]), int(caps[1]))
        if caps == self.solver_caps == self.grasp_solver_caps:
            return self
        return self._what_if(self.thresholds, None if caps == gripper.SOLVER_ITERATIONS else caps, None)

    def describe(self) -> dict[str, Any]:
        """The task's settings for a result's JSON (name, kind, travel, thresholds, instances, caps)."""
        d = {"name": self.name, "kind": self.kind, "theta_total": self.theta_total,
             "thresholds": dataclasses.asdict(self.thresholds),
             "instances": list(self.instances)}
        if self.solver_iterations is not None:
            d["solver_iterations"] = list(self.solver_iterations)
        if self.grasp_solver_iterations is not None:
            d["grasp_solver_iterations"] = list(self.grasp_solver_iterations)
        return d


def transform_action(a: ScrewAction, T: np.ndarray) -> ScrewAction:
    """Express a screw action given in frame B in frame A, with ``T = T_AB`` ``(4, 4)``."""
    T = np.asarray(T, np.float64)
    R, p = T[:3, :3], T[:3, 3]
    f = lambda x: jnp.asarray(R @ np.asarray(x, np.float64) + p, jnp.float32)
    lt = None if a.left_traj is None else jnp.asarray(T @ np.asarray(a.left_traj, np.float64), jnp.float32)
    return ScrewAction(g_l=f(a.g_l), g_r=f(a.g_r), s_hat=jnp.asarray(R @ np.asarray(a.s_hat), jnp.float32),
                       q=f(a.q), h=a.h, kind=a.kind, left_traj=lt)
