"""Action-representation baselines and reward ablations (paper Q3/Q4, Tables III and IV).

Every method here runs through the *same* machinery as ScrewMimic's fine-tuning: the CEM
of :mod:`screwjax.cem` (``ask`` / ``tell``, archive elites, the same ranking), a
:class:`screwjax.episode.Plan` per candidate, :func:`screwjax.execute.rollout_plans` and
the sensed-failure scoring of :func:`screwjax.execute.score`. Methods differ only in how
a CEM perturbation ``eps`` becomes the right hand's waypoints (a *sampler*):

- ``ScrewSampler`` (``Screw + Screw``, the method): ``eps`` (6,) perturbs the screw axis
  (``cem.candidates``) and the whole trajectory is regenerated on that screw
  (``execute._plans``), exactly as :func:`screwjax.finetune.run_trial` does;
- ``WaypointSampler`` (``N x 6-DoF``): ``eps`` (N * 6,) adds an independent SE(3)
  perturbation to each of the ``N = K`` waypoints of a fixed initial trajectory, in the
  left hand's frame: ``R_k <- exp([w_k]) R_k`` (a rotation about the gripper's pinch
  point) and ``p_k <- p_k + v_k``. Its initial trajectory is either

  * ``FM + N x 6-DoF`` (DEFT* stand-in): the raw, noisy right-wrist poses of the demo
    relative to the left wrist, resampled to ``K`` waypoints and re-targeted to the
    robot's grasp by the first frame's wrist-to-gripper offset (:func:`demo_trajectory`);
  * ``Screw + N x 6-DoF``: the waypoints of the screw axis extracted from the demo.

Noise scales: the ``N x 6-DoF`` sigmas are *calibrated* per trial
(:func:`matched_waypoint_sigmas`) so that the first epoch of the waypoint CEM moves the
right hand as far, on average, as the first epoch of the screw CEM does, measured at the
middle and the last waypoint (position in m and orientation in rad separately).
Where the screw CEM never changes the hand's orientation (``prismatic``, ``revolute3d``)
the rotation noise is set to the position noise over ``WRENCH_LENGTH`` (0.1 m, the same
lever that converts torque to force in the reward), so the baseline stays 6-DoF.

Reward ablations (Table IV) are flags of the same loop: ``use_grasp=False`` (no
grasp-lost detection, :func:`screwjax.reward.episode_signals`) and
``CEMConfig(use_wrench=False)`` (no mean-wrench tie-break, :func:`screwjax.reward.rank_key`);
the force limit (``high_force``) is always on.

``run_method_trial`` returns the paper's columns: success, episodes used (1-based index
of the first success, or all run) and the dense metric (the best episode's ``progress``,
i.e. the largest fraction of the task any episode of the trial achieved).
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable, Optional

import jax
import jax.numpy as jnp
import numpy as np

from screwjax import cem, lie
from screwjax.episode import FAILURES, Plan, interp_pose
from screwjax.execute import _plans, rollout_plans, score
from screwjax.finetune import candidate_plans
from screwjax.metrics import axis_angle_error_deg, line_distance
from screwjax.reward import WRENCH_LENGTH, rank_key
from screwjax.screw import ScrewAction, transform_axis
from tasks.base import Pose, Task, world_to_sim

# Method names as in the paper's tables.
FM_NX6 = "FM + Nx6-DoF"
SCREW_NX6 = "Screw + Nx6-DoF"
SCREW_SCREW = "Screw + Screw"
NO_GRASP = "w/o Grasp Lost Detection"
NO_WRENCH = "w/o Mean Episode FT"
SCREWMIMIC = "ScrewMimic"

# method -> (action representation, use_grasp, use_wrench)
METHODS = {
    FM_NX6: ("fm_nx6", True, True),
    SCREW_NX6: ("screw_nx6", True, True),
    SCREW_SCREW: ("screw", True, True),
    NO_GRASP: ("screw", False, True),
    NO_WRENCH: ("screw", True, False),
    SCREWMIMIC: ("screw", True, True),
}
TABLE_III = (FM_NX6, SCREW_NX6, SCREW_SCREW)
TABLE_IV = (NO_GRASP, NO_WRENCH, SCREWMIMIC)
TABLE_TASKS = {"III": ("open_bottle", "insert_roll", "close_laptop"),
               "IV": ("open_bottle", "insert_roll", "stir")}
TABLE_METHODS = {"III": TABLE_III, "IV": TABLE_IV}

# E|u| for u uniform in [-1, 1]^3 and for u ~ N(0, I_3): the mean norm of a 3-vector whose
# components have unit scale; the waypoint sigmas are the target distances over these.
_MEAN_NORM_UNIFORM3 = 0.96059195
_MEAN_NORM_GAUSS3 = 2.0 * math.sqrt(2.0 / math.pi)


# --------------------------------------------------------------------------- configs


@dataclasses.dataclass(frozen=True)
class WaypointCEMConfig(cem.CEMConfig):
    """CEM over ``waypoints * 6`` parameters: per waypoint ``(w (3) rad, v (3) m)``.

    Everything else (population, elites, smoothing, archive, first-epoch uniform, the
    mean as candidate 0, ``use_wrench``) is the screw CEM's, so ``cem.ask``/``cem.tell``
    run unchanged. Floors are ``floor_frac`` of the initial sigmas.
    """

    waypoints: int = 20
    sigma_rot: float = 0.05  # rad, per component
    sigma_pos: float = 0.01  # m, per component
    floor_frac: float = 0.25

    @property
    def dim(self) -> int:
        """``D = 6 K`` for ``K`` waypoints."""
        return 6 * self.waypoints

    def sigma0(self) -> jax.Array:
        """The first epoch's spreads ``(6 K,)``: ``sigma_rot`` rad, then ``sigma_pos`` m, per waypoint."""
        return jnp.tile(jnp.asarray([self.sigma_rot] * 3 + [self.sigma_pos] * 3, jnp.float32),
                        self.waypoints)

    def floors(self) -> jax.Array:
        """The spreads' lower bounds ``(6 K,)``: ``floor_frac`` of :meth:`sigma0`."""
        return self.floor_frac * self.sigma0()

    def validate(self) -> "WaypointCEMConfig":
        """The screw CEM's checks, then the waypoint settings' (``ValueError`` naming the setting)."""
        super().validate()
        if self.waypoints < 1:
            raise ValueError(f"waypoints must be >= 1, got {self.waypoints}")
        for k in ("sigma_rot", "sigma_pos"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{k} must be a non-negative number, got {v}")
        if not 0.0 <= self.floor_frac <= 1.0:
            raise ValueError(f"floor_frac must be in [0, 1], got {self.floor_frac}")
        return self


def budget_config(budget: str, **kw) -> cem.CEMConfig:
    """The paper's budget (5 epochs x 5 episodes, 3 elites) or the batched one (5 x 256, 26)."""
    P, E, T = cem.BUDGETS[budget]
    args = {"population": P, "epochs": E, "elites": T, **kw}
    args["elites"] = min(args["elites"], args["population"])
    return cem.CEMConfig(**args).validate()


# --------------------------------------------------------------------------- samplers


def _rep(x, P):
    return jnp.broadcast_to(x, (P,) + x.shape)


@dataclasses.dataclass(frozen=True, eq=False)
class ScrewSampler:
    """``eps (P, 6)`` -> plans on the perturbed screw (the screw CEM of ``run_trial``)."""

    task: Task
    init: ScrewAction
    pose: Pose
    cfg: cem.CEMConfig
    instance: int = 0

    def __post_init__(self):
        R_l, R_r = self.task.grasp_rotations(self.pose, self.instance)
        object.__setattr__(self, "_consts", tuple(jnp.asarray(x, jnp.float32)
                                                  for x in (R_l, R_r, world_to_sim(self.pose))))
        object.__setattr__(self, "_ini", cem.Init(
            s_hat=jnp.asarray(self.init.s_hat, jnp.float32), q=jnp.asarray(self.init.q, jnp.float32),
            h=jnp.asarray(self.init.h, jnp.float32), g_l=jnp.asarray(self.init.g_l, jnp.float32),
            g_r=jnp.asarray(self.init.g_r, jnp.float32)))

    def axes(self, eps) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array, jax.Array]:
        """``(s_hat, q, h, g_l, g_r)`` of the candidates (world frame)."""
        return cem.candidates(self.cfg, self._ini, jnp.asarray(eps, jnp.float32))

    def plans(self, eps) -> Plan:
        """Plans ``(P, ...)`` (simulation frame) for perturbations ``eps (P, D)``."""
        return _screw_plans(self.cfg, self.init.kind, float(self.task.theta_total), self.task.timing,
                            self._ini, jnp.asarray(eps, jnp.float32), self._consts)


_screw_plans = jax.jit(candidate_plans, static_argnums=(0, 1, 2, 3))


@dataclasses.dataclass(frozen=True, eq=False)
class WaypointSampler:
    """``eps (P, 6 K)`` -> ``base`` with each right-hand waypoint perturbed in SE(3).

    ``base`` is one unbatched :class:`Plan`; waypoint 0 (the grasp) is never perturbed.
    """

    base: Plan
    cfg: WaypointCEMConfig

    def plans(self, eps) -> Plan:
        """Plans ``(P, ...)`` (simulation frame) for perturbations ``eps (P, 6 K)``."""
        return _perturb_waypoints(self.base, jnp.asarray(eps, jnp.float32))


@jax.jit
def _perturb_waypoints(base: Plan, eps) -> Plan:
    P = eps.shape[0]
    K = base.right_wp.shape[0] - 1
    e = eps.reshape(P, K, 6)
    L = base.left_wp[1:]  # (K, 4, 4) left hand at each waypoint
    rel = lie.inv_se3(L) @ base.right_wp[1:]  # right hand in the left hand's frame
    R = lie.exp_so3(e[..., :3]) @ rel[None, :, :3, :3]  # rotation about the pinch point
    p = rel[None, :, :3, 3] + e[..., 3:]
    right = L[None] @ lie.make_se3(R, p)
    rwp = jnp.concatenate([_rep(base.right_wp[0], P)[:, None], right], 1)
    out = jax.tree.map(lambda x: _rep(x, P), base)
    return out.replace(right_wp=rwp)


# --------------------------------------------------------------------------- initial trajectories


def screw_plan(task: Task, action: ScrewAction, pose: Pose, instance: int = 0) -> Plan:
    """Unbatched plan of a world-frame screw action at ``pose`` (the screw's waypoints)."""
    R_l, R_r = task.grasp_rotations(pose, instance)
    f = lambda x: jnp.asarray(x, jnp.float32)[None]
    # The jitted batch path that execute.make_plans uses (compiled once), as a batch of one.
    out = _plans(action.kind, f(action.s_hat), f(action.q), f(action.h), f(action.g_l), f(action.g_r), f(R_l),
                 f(R_r), f(world_to_sim(pose)), float(task.theta_total), task.timing)
    return jax.tree.map(lambda x: x[0], out)


_interp = jax.jit(interp_pose)


def resample_poses(T: np.ndarray, n: int) -> np.ndarray:
    """``(F, 4, 4)`` poses -> ``(n, 4, 4)`` at uniform fractions of the sequence (lerp + slerp
    between neighbouring frames); the first and last poses are kept exactly."""
    T = np.asarray(T, np.float64)
    F = T.shape[0]
    u = np.linspace(0.0, F - 1, n)
    i = np.clip(np.floor(u).astype(int), 0, F - 2)
    a = u - i
    out = np.asarray(_interp(jnp.asarray(T[i], jnp.float32), jnp.asarray(T[i + 1], jnp.float32),
                             jnp.asarray(a, jnp.float32)), np.float64)
    out[0], out[-1] = T[0], T[-1]
    return out


def demo_trajectory(task: Task, pose: Pose, left: np.ndarray, right: np.ndarray, g_l, g_r,
                    instance: int = 0) -> Plan:
    """``FM + N x 6-DoF`` initial plan: the demo's raw wrist motion on the robot's grasp.

    The right wrist's motion relative to the left wrist, ``inv(L_k) R_k`` (noise included,
    nothing fitted), is anchored at the left wrist's first pose, resampled to ``K + 1``
    poses, and carried onto the robot's right gripper by the constant offset between the
    human's right wrist and the robot's right grasp at the first frame:
    ``W_k = L_0 inv(L_k) R_k inv(R_0) G_r`` (so ``W_0 = G_r``, the robot's grasp).
    The robot's left hand holds its grasp (as in the screw plans).
    """
    L = np.asarray(left, np.float64)
    Rh = np.asarray(right, np.float64)
    K = task.timing.waypoints
    R_l, R_r = task.grasp_rotations(pose, instance)
    G_r = np.eye(4)
    G_r[:3, :3], G_r[:3, 3] = R_r, np.asarray(g_r, np.float64)
    wrist = L[0] @ np.linalg.inv(L) @ Rh  # right wrist, left wrist held at its first pose
    wrist = resample_poses(wrist, K + 1)
    W = wrist @ np.linalg.inv(wrist[0]) @ G_r  # (K + 1, 4, 4) world
    X = world_to_sim(pose)
    # Any axis gives the same grasp, pre-grasp and left-hand poses; only right_wp[1:] is replaced.
    base = screw_plan(task, ScrewAction(g_l=jnp.asarray(g_l, jnp.float32), g_r=jnp.asarray(g_r, jnp.float32),
                                        s_hat=jnp.asarray([0.0, 0.0, 1.0], jnp.float32),
                                        q=jnp.asarray(g_r, jnp.float32), kind="revolute"), pose, instance)
    right = jnp.asarray(X @ W, jnp.float32)
    return base.replace(right_wp=right.at[0].set(base.right_wp[0]))


# --------------------------------------------------------------------------- noise matching


def displacement(plans: Plan, base: Plan, waypoints) -> tuple[np.ndarray, np.ndarray]:
    """Right-hand position (m) and orientation (rad) offsets ``(P, len(waypoints))`` of each
    plan from ``base`` at the given waypoint indices (1..K; 0 is the grasp)."""
    dp, ang = _displacement(plans.right_wp, base.right_wp, jnp.asarray(waypoints))
    return np.asarray(dp), np.asarray(ang)


@jax.jit
def _displacement(right, base_right, idx):
    A = right[:, idx]
    B = base_right[idx][None]
    dp = jnp.linalg.norm(A[..., :3, 3] - B[..., :3, 3], axis=-1)
    dR = jnp.swapaxes(B[..., :3, :3], -1, -2) @ A[..., :3, :3]
    ang = jnp.arccos(jnp.clip((jnp.trace(dR, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0))
    return dp, ang


def first_epoch_eps(cfg: cem.CEMConfig, n: int, key) -> jax.Array:
    """``n`` perturbations from the CEM's first-epoch distribution (without the mean sample)."""
    big = dataclasses.replace(cfg, population=n, include_mean=False)
    return _first_eps(big, key)


@functools.partial(jax.jit, static_argnums=0)
def _first_eps(cfg, key):
    return cem.ask(cfg, cem.init_state(cfg, key))[1]


def calibration_waypoints(K: int) -> tuple[int, int]:
    """The middle and the last waypoint (1-based indices into ``right_wp``)."""
    return (max(1, K // 2), K)


def matched_waypoint_sigmas(sampler: ScrewSampler, n: int = 1024, seed: int = 0,
                            rot_floor: float = math.radians(0.5)) -> dict:
    """Sigmas of the ``N x 6-DoF`` CEM matched to the screw CEM's first epoch.

    Draws ``n`` first-epoch screw perturbations, measures how far they move the right hand
    at the middle and last waypoints (mean position offset ``d_pos`` m, mean orientation
    offset ``d_rot`` rad), and returns per-component sigmas with the same mean offsets for
    a per-waypoint perturbation of the same distribution family (``|v| = d_pos`` on average;
    ``exp([w]) R`` turns by ``|w|``). If the screw CEM turns the hand by less than
    ``rot_floor`` (prismatic, revolute3d), ``sigma_rot = sigma_pos / WRENCH_LENGTH``.
    """
    cfg = sampler.cfg
    K = sampler.task.timing.waypoints
    eps = first_epoch_eps(cfg, n, jax.random.PRNGKey(seed))
    base = jax.tree.map(lambda x: x[0], sampler.plans(jnp.zeros((1, cfg.dim), jnp.float32)))
    wps = calibration_waypoints(K)
    dp, dr = displacement(sampler.plans(eps), base, wps)
    c = _MEAN_NORM_UNIFORM3 if cfg.first_uniform else _MEAN_NORM_GAUSS3
    d_pos, d_rot = float(dp.mean()), float(dr.mean())
    s_pos = d_pos / c
    rot_from = "screw"
    if d_rot < rot_floor:
        s_rot, rot_from = s_pos / WRENCH_LENGTH, "lever"
    else:
        s_rot = d_rot / c
    all_dp, all_dr = displacement(sampler.plans(eps), base, np.arange(1, K + 1))
    return {"sigma_pos": s_pos, "sigma_rot": s_rot, "rot_from": rot_from,
            "screw_d_pos_m": d_pos, "screw_d_rot_rad": d_rot, "waypoints": list(wps),
            "screw_d_pos_profile_m": all_dp.mean(0).tolist(),
            "screw_d_rot_profile_rad": all_dr.mean(0).tolist()}


def waypoint_config(cfg: cem.CEMConfig, K: int, sigma_pos: float, sigma_rot: float, **kw) -> WaypointCEMConfig:
    """The screw CEM's settings with a waypoint search space."""
    base = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cem.CEMConfig)}
    base.update(kw)
    return WaypointCEMConfig(**base, waypoints=K, sigma_pos=float(sigma_pos),
                             sigma_rot=float(sigma_rot)).validate()


# --------------------------------------------------------------------------- the trial loop


@functools.lru_cache(maxsize=None)
def _ask_tell(cfg: cem.CEMConfig):
    ask = jax.jit(lambda st: cem.ask(cfg, st))
    tell = jax.jit(lambda st, eps, w, mw, f: cem.tell(cfg, st, eps, w, mw, f))
    return ask, tell


def run_cem(task: Task, sampler, cfg: cem.CEMConfig, key, backend: str = "c", instance: int = 0,
            use_grasp: bool = True, on_epoch: Optional[Callable[[dict], None]] = None) -> dict:
    """CEM with any sampler until the first success or ``cfg.epochs`` (ask -> plans ->
    rollout -> score -> tell; the steps of :func:`screwjax.finetune.run_trial`).

    Returns success, episodes (1-based index of the first successful episode, or all run),
    epochs (refits before the success), dense_metric (best progress over the episodes run),
    ranked_progress (progress of the best-ranked episode), best_eps and a history.
    """
    cfg.validate()
    ask, tell = _ask_tell(cfg)
    st = cem.init_state(cfg, key)
    P = cfg.population
    history, success, first_ep = [], False, None
    best_prog, best_cost, ranked_prog, best_eps = 0.0, np.inf, 0.0, None
    for epoch in range(cfg.epochs):
        st, eps = ask(st)
        sig = score(task, rollout_plans(task, sampler.plans(eps), instance, backend), instance, use_grasp)
        st = tell(st, eps, sig.waypoints, sig.mean_wrench, sig.failure)
        sig = jax.tree.map(np.asarray, sig)
        cost = np.asarray(rank_key(jnp.asarray(sig.waypoints), jnp.asarray(sig.mean_wrench),
                                   jnp.asarray(sig.failure), cfg.use_wrench))
        n_run = P
        if sig.success.any():
            j = int(np.argmax(sig.success))
            success, first_ep, n_run = True, epoch * P + j + 1, j + 1
        prog = sig.progress[:n_run]
        best_prog = max(best_prog, float(prog.max()))
        i = int(np.argmin(cost[:n_run]))
        if cost[i] < best_cost:
            best_cost, ranked_prog, best_eps = float(cost[i]), float(prog[i]), np.asarray(eps[i])
        rec = {"epoch": epoch + 1, "best_waypoints": int(sig.waypoints[i]),
               "best_progress": float(prog.max()), "successes": int(sig.success[:n_run].sum()),
               "failures": {f: int((sig.failure[:n_run] == k).sum()) for k, f in enumerate(FAILURES)},
               "sigma_mean": float(np.asarray(st.sigma).mean())}
        history.append(rec)
        if on_epoch:
            on_epoch(rec)
        if success:
            break
    n_ep = first_ep if success else len(history) * P
    return {"success": success, "episodes": int(n_ep), "epochs": (n_ep - 1) // P if success else len(history),
            "dense_metric": best_prog, "ranked_progress": ranked_prog, "best_eps": best_eps,
            "history": history}


# --------------------------------------------------------------------------- one trial of a method


def axis_error(task: Task, s, q, pose: Pose, instance: int = 0) -> tuple[float, float]:
    """Angle (deg) and line distance (cm; 0 for prismatic) of an axis from the truth."""
    t = task.true_action(pose, instance)
    ang = float(axis_angle_error_deg(jnp.asarray(s), t.s_hat))
    cm = 0.0 if task.kind == "prismatic" else 100.0 * float(line_distance(jnp.asarray(s), jnp.asarray(q),
                                                                           t.s_hat, t.q))
    return ang, cm


@dataclasses.dataclass
class TrialSetup:
    """What every method of one (task, seed) shares: pose, demo, extracted screw, CEM key."""

    task: Task
    pose: Pose
    left: np.ndarray
    right: np.ndarray
    screw: ScrewAction  # extracted from the demo, world frame
    key: jax.Array
    instance: int = 0

    @staticmethod
    def make(task: Task, seed: int, noise_level: int = 5, instance: int = 0, axis_noise_deg: float = 0.0,
             axis_noise_cm: float = 0.0) -> "TrialSetup":
        """Novel pose and simulated noisy demo for ``seed``; the screw fitted to the demo.

        ``axis_noise_deg`` / ``axis_noise_cm`` optionally turn the fitted axis by exactly that
        angle and shift it by that distance (``screw.perturb_axis``), to start from the axis
        error the paper measured on real videos (Q1: 11.2 deg, 1.42 cm for the bottle), which
        the simulated tracker noise alone does not produce with this extractor.
        """
        from screwjax.extract import fit_screw
        from screwjax.screw import perturb_axis
        from tasks.demo import simulated_demo
        rng = np.random.default_rng([seed, _task_id(task.name)])
        pose = task.sample_pose(rng)
        L, R = simulated_demo(task, pose, noise_level, rng, instance=instance)
        fit = fit_screw(L, R)
        s, q = (np.asarray(x, np.float64) for x in transform_axis(jnp.asarray(L[0]), fit.s_hat, fit.q))
        if axis_noise_deg > 0 or axis_noise_cm > 0:
            s, q = perturb_axis(s, q, axis_noise_deg, axis_noise_cm, rng)
        true = task.true_action(pose, instance)
        screw = ScrewAction(g_l=true.g_l, g_r=true.g_r, s_hat=jnp.asarray(s / np.linalg.norm(s), jnp.float32),
                            q=jnp.asarray(q, jnp.float32), kind=fit.kind)
        return TrialSetup(task, pose, L, R, screw, jax.random.PRNGKey(seed), instance)


def _task_id(name: str) -> int:
    return sum((i + 1) * ord(c) for i, c in enumerate(name))


def make_sampler(setup: TrialSetup, rep: str, cfg: cem.CEMConfig,
                 sigma_n: int = 1024) -> tuple[ScrewSampler | WaypointSampler, cem.CEMConfig, dict]:
    """The sampler and its CEM config for an action representation ``rep``."""
    t, inst = setup.task, setup.instance
    screw = ScrewSampler(t, setup.screw, setup.pose, cfg, inst)
    if rep == "screw":
        return screw, cfg, {}
    cal = matched_waypoint_sigmas(screw, n=sigma_n)
    wcfg = waypoint_config(cfg, t.timing.waypoints, cal["sigma_pos"], cal["sigma_rot"])
    if rep == "screw_nx6":
        base = screw_plan(t, setup.screw, setup.pose, inst)
    elif rep == "fm_nx6":
        base = demo_trajectory(t, setup.pose, setup.left, setup.right, setup.screw.g_l, setup.screw.g_r, inst)
    else:
        raise ValueError(f"unknown representation {rep!r}; accepted: screw, screw_nx6, fm_nx6")
    return WaypointSampler(base, wcfg), wcfg, cal


def run_method_trial(setup: TrialSetup, method: str, cfg: cem.CEMConfig, backend: str = "c",
                     on_epoch: Optional[Callable[[dict], None]] = None) -> dict:
    """One fine-tuning trial of ``method`` (a key of :data:`METHODS`) on ``setup``."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; accepted: {', '.join(METHODS)}")
    rep, use_grasp, use_wrench = METHODS[method]
    cfg = dataclasses.replace(cfg, use_wrench=use_wrench).validate()
    sampler, mcfg, cal = make_sampler(setup, rep, cfg)
    r = run_cem(setup.task, sampler, mcfg, setup.key, backend, setup.instance, use_grasp, on_epoch)
    ang0, cm0 = axis_error(setup.task, setup.screw.s_hat, setup.screw.q, setup.pose, setup.instance)
    r.update(method=method, representation=rep, use_grasp=use_grasp, use_wrench=use_wrench,
             init_kind=setup.screw.kind, true_kind=setup.task.kind,
             init_axis_error_deg=ang0, init_axis_error_cm=cm0,
             pose={"x": setup.pose.x, "y": setup.pose.y, "yaw": setup.pose.yaw})
    if cal:
        r["sigmas"] = {k: cal[k] for k in ("sigma_pos", "sigma_rot", "rot_from", "screw_d_pos_m",
                                           "screw_d_rot_rad")}
    if rep == "screw" and r["best_eps"] is not None:
        s, q = (np.asarray(x)[0] for x in sampler.axes(r["best_eps"][None])[:2])
        r["final_axis_error_deg"], r["final_axis_error_cm"] = axis_error(setup.task, s, q, setup.pose,
                                                                        setup.instance)
    r.pop("best_eps")
    return r
