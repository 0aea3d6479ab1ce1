"""Baselines and reward ablations (screwjax/baselines.py, scripts/ablate.py).

No physics: samplers are checked on their plans, rewards on synthetic sensor traces, and
the trial loop on a stand-in for the rollout. CPU, a few seconds plus jit compiles.
"""
from __future__ import annotations

import dataclasses
import functools
import sys
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from screwjax import baselines as B
from screwjax import cem, lie
from screwjax.episode import FAIL_GRASP, FAIL_HIGH, FAIL_NONE, Timing
from screwjax.reward import Signals, SensorLayout, Thresholds, episode_signals, rank_key
from tasks import get_task
from tasks.base import Pose, world_to_sim
from tasks.demo import simulated_demo

P = 6
POSE = Pose(0.47, 0.03, 0.2)


def _rigid(T, atol=1e-4):
    T = np.asarray(T)
    R = T[..., :3, :3]
    eye = np.broadcast_to(np.eye(3), R.shape)
    assert np.allclose(np.swapaxes(R, -1, -2) @ R, eye, atol=atol)
    assert np.allclose(np.linalg.det(R), 1.0, atol=atol)
    assert np.allclose(T[..., 3, :], [0, 0, 0, 1])


def _setup(name, level=3, seed=0):
    task = get_task(name)
    rng = np.random.default_rng(seed)
    L, R = simulated_demo(task, POSE, level, rng)
    true = task.true_action(POSE)
    return task, L, R, true


@pytest.fixture(scope="module")
def bottle():
    task, L, R, true = _setup("open_bottle")
    cfg = B.budget_config("paper")
    return task, L, R, true, B.ScrewSampler(task, true, POSE, cfg)


def test_waypoint_sampler_shapes_and_noise(bottle):
    task, L, R, true, screw = bottle
    K = task.timing.waypoints
    base = B.demo_trajectory(task, POSE, L, R, true.g_l, true.g_r)
    cfg = B.waypoint_config(B.budget_config("paper", population=P), K, sigma_pos=0.01, sigma_rot=0.05)
    assert cfg.dim == 6 * K
    samp = B.WaypointSampler(base, cfg)
    eps = B.first_epoch_eps(cfg, P, jax.random.PRNGKey(1))
    plans = samp.plans(eps)
    assert plans.right_wp.shape == (P, K + 1, 4, 4) and plans.left_wp.shape == (P, K + 1, 4, 4)
    _rigid(plans.right_wp)
    # The grasp (waypoint 0) is never perturbed; each waypoint moves by exactly its own eps.
    assert np.allclose(plans.right_wp[:, 0], base.right_wp[0], atol=1e-6)
    dp, dr = B.displacement(plans, base, np.arange(1, K + 1))
    e = np.asarray(eps).reshape(P, K, 6)
    assert np.allclose(dp, np.linalg.norm(e[..., 3:], axis=-1), atol=2e-5)
    assert np.allclose(dr, np.linalg.norm(e[..., :3], axis=-1), atol=2e-3)
    zero = samp.plans(jnp.zeros((1, cfg.dim)))
    assert np.allclose(zero.right_wp[0], base.right_wp, atol=1e-5)
    # Screw + Nx6-DoF: the same perturbation around the screw's waypoints.
    sbase = B.screw_plan(task, true, POSE)
    splans = B.WaypointSampler(sbase, cfg).plans(eps)
    assert splans.right_wp.shape == (P, K + 1, 4, 4)
    _rigid(splans.right_wp)


def test_fm_trajectory_is_the_demo_on_the_robot_grasp():
    """Noise-free demo -> the FM waypoints are the true screw's (the wrist offset cancels);
    a noisy demo keeps its noise; both start at the robot's grasp."""
    task, L, R, true = _setup("insert_roll", level=0)
    fm = B.demo_trajectory(task, POSE, L, R, true.g_l, true.g_r)
    ref = B.screw_plan(task, true, POSE)
    assert fm.right_wp.shape == (task.timing.waypoints + 1, 4, 4)
    _rigid(fm.right_wp)
    assert np.allclose(fm.right_wp[0], ref.right_wp[0], atol=1e-6)
    assert np.abs(np.asarray(fm.right_wp - ref.right_wp)).max() < 2e-3
    task, L, R, true = _setup("insert_roll", level=5)
    noisy = B.demo_trajectory(task, POSE, L, R, true.g_l, true.g_r)
    assert np.allclose(noisy.right_wp[0], ref.right_wp[0], atol=1e-6)
    err = np.linalg.norm(np.asarray(noisy.right_wp[1:, :3, 3] - ref.right_wp[1:, :3, 3]), axis=-1)
    assert err.mean() > 0.01  # level 5: 3 cm per component of tracker noise


@pytest.mark.parametrize("name", ["open_bottle", "insert_roll"])
def test_screw_sampler_lies_on_a_screw(name):
    task = get_task(name)
    true = task.true_action(POSE)
    cfg = B.budget_config("paper", population=P)
    samp = B.ScrewSampler(task, true, POSE, cfg)
    eps = B.first_epoch_eps(cfg, P, jax.random.PRNGKey(2))
    plans = samp.plans(eps)
    K = task.timing.waypoints
    assert plans.right_wp.shape == (P, K + 1, 4, 4)
    _rigid(plans.right_wp)
    W = np.asarray(plans.right_wp, np.float64)
    # Uniform steps along one screw: every increment W_{k+1} W_k^-1 is the same transform
    # exp([S] dtheta), whose axis is the candidate's (in the simulation frame).
    inc = W[:, 1:] @ np.linalg.inv(W[:, :-1])
    assert np.abs(inc - inc[:, :1]).max() < 2e-3
    s_world = np.asarray(samp.axes(eps)[0])
    s_sim = s_world @ world_to_sim(POSE)[:3, :3].T
    xi = np.asarray(lie.log_se3(jnp.asarray(inc[:, 0], jnp.float32)))
    if task.kind == "prismatic":
        assert np.abs(xi[:, :3]).max() < 1e-4
        d = xi[:, 3:] / np.linalg.norm(xi[:, 3:], axis=-1, keepdims=True)
    else:
        d = xi[:, :3] / np.linalg.norm(xi[:, :3], axis=-1, keepdims=True)
    assert np.allclose(np.abs(np.sum(d * s_sim, -1)), 1.0, atol=1e-3)
    # eps = 0 (the CEM's first mean) is the initial screw.
    assert np.allclose(np.asarray(samp.axes(jnp.zeros((1, 6)))[0])[0], np.asarray(true.s_hat), atol=1e-6)


def test_screw_sampler_matches_execute_plans(bottle):
    """The sampler builds the same plans as the path run_trial/execute use."""
    from screwjax.execute import make_plans
    from screwjax.screw import ScrewAction
    task, _, _, true, _ = bottle
    cfg = B.budget_config("paper", population=3)
    samp = B.ScrewSampler(task, true, POSE, cfg)
    eps = B.first_epoch_eps(cfg, 3, jax.random.PRNGKey(3))
    s, q, h, gl, gr = samp.axes(eps)
    ref = make_plans(task, ScrewAction(g_l=gl, g_r=gr, s_hat=s, q=q, kind=task.kind), [POSE] * 3)
    got = samp.plans(eps)
    assert np.allclose(got.right_wp, ref.right_wp, atol=1e-5)
    assert np.allclose(got.left_pre, ref.left_pre, atol=1e-5)


@pytest.mark.parametrize("name,rot_from", [("open_bottle", "screw"), ("insert_roll", "lever")])
def test_noise_matching(name, rot_from):
    """The Nx6-DoF first epoch moves the hand as far (mid and last waypoint) as the screw CEM's."""
    task = get_task(name)
    true = task.true_action(POSE)
    cfg = B.budget_config("paper")
    screw = B.ScrewSampler(task, true, POSE, cfg)
    cal = B.matched_waypoint_sigmas(screw, n=512)
    assert cal["rot_from"] == rot_from and cal["sigma_pos"] > 0 and cal["sigma_rot"] > 0
    K = task.timing.waypoints
    wcfg = B.waypoint_config(cfg, K, cal["sigma_pos"], cal["sigma_rot"])
    base = B.screw_plan(task, true, POSE)
    eps = B.first_epoch_eps(wcfg, 2048, jax.random.PRNGKey(4))
    dp, dr = B.displacement(B.WaypointSampler(base, wcfg).plans(eps), base, B.calibration_waypoints(K))
    assert dp.mean() == pytest.approx(cal["screw_d_pos_m"], rel=0.05)
    if rot_from == "screw":
        assert dr.mean() == pytest.approx(cal["screw_d_rot_rad"], rel=0.05)
    else:
        assert cal["sigma_rot"] == pytest.approx(cal["sigma_pos"] / 0.1)


# ----------------------------------------------------------------------------- rewards

from synthetic import LAY, TH, TM, trace  # noqa: E402  (shared synthetic layout)


def _trace(force_z):
    return trace(force_z, start=4)


@functools.lru_cache(maxsize=None)
def _scorer(use_grasp):
    f = lambda sd: episode_signals(sd, jnp.ones(sd.shape[0], bool), LAY, TH, TM,
                                   lambda o: o[:, 0] >= 0.99, lambda o: o[:, 0], use_grasp)
    return jax.jit(jax.vmap(f))


def _signals(traces, method):
    _, use_grasp, _ = B.METHODS[method]
    return jax.tree.map(np.asarray, _scorer(use_grasp)(jnp.asarray(np.stack(traces))))


_rank = jax.jit(rank_key, static_argnums=3)


def _cost(sig, method):
    return np.asarray(_rank(jnp.asarray(sig.waypoints), jnp.asarray(sig.mean_wrench),
                            jnp.asarray(sig.failure), B.METHODS[method][2]))


def test_methods_table():
    assert B.METHODS[B.NO_GRASP][1:] == (False, True)
    assert B.METHODS[B.NO_WRENCH][1:] == (True, False)
    assert B.METHODS[B.SCREWMIMIC] == B.METHODS[B.SCREW_SCREW] == ("screw", True, True)
    assert [B.METHODS[m][0] for m in B.TABLE_III] == ["fm_nx6", "screw_nx6", "screw"]


def test_no_grasp_ablation_ranks_lost_grasps_as_full_episodes():
    lost = _trace(np.full(12, 5.0))
    lost[7:, 14:16] = 0.0  # left pads lose contact in waypoint 1
    short_ok = _trace(np.where(np.arange(12) >= 8, 50.0, 5.0))  # force limit in waypoint 2
    full = _signals([lost, short_ok], B.SCREWMIMIC)
    abl = _signals([lost, short_ok], B.NO_GRASP)
    assert full.failure[0] == FAIL_GRASP and full.waypoints[0] == 1
    assert abl.failure[0] == FAIL_NONE and abl.waypoints[0] == 4
    # The force limit stays on in the ablation.
    assert full.failure[1] == abl.failure[1] == FAIL_HIGH and abl.waypoints[1] == 2
    # With detection the lost grasp ranks below the force-limited episode; without, above it.
    c_full, c_abl = _cost(full, B.SCREWMIMIC), _cost(abl, B.NO_GRASP)
    assert c_full[1] < c_full[0] and c_abl[0] < c_abl[1]


def test_no_wrench_ablation_drops_the_tie_break():
    lo, hi = _trace(np.full(12, 3.0)), _trace(np.full(12, 15.0))
    short = _trace(np.where(np.arange(12) >= 10, 50.0, 3.0))
    full, abl = _signals([hi, lo, short], B.SCREWMIMIC), _signals([hi, lo, short], B.NO_WRENCH)
    assert list(full.waypoints) == list(abl.waypoints) == [4, 4, 3]
    c_full, c_abl = _cost(full, B.SCREWMIMIC), _cost(abl, B.NO_WRENCH)
    assert c_full[1] < c_full[0] < c_full[2]  # lower mean wrench first, then length
    assert c_abl[0] == c_abl[1] < c_abl[2]  # a tie: length alone
    # In the CEM the tie keeps episode order (stable sort): the elite is episode 0, not 1.
    for m, want in ((B.SCREWMIMIC, 1), (B.NO_WRENCH, 0)):
        cfg = B.budget_config("paper", population=3, elites=1, use_wrench=B.METHODS[m][2])
        st = cem.init_state(cfg, jax.random.PRNGKey(0))
        eps = jnp.arange(18, dtype=jnp.float32).reshape(3, 6) * 1e-3
        sig = full if m == B.SCREWMIMIC else abl
        st = jax.jit(cem.tell, static_argnums=0)(cfg, st, eps, jnp.asarray(sig.waypoints), jnp.asarray(sig.mean_wrench),
                      jnp.asarray(sig.failure))
        assert np.allclose(st.mu, eps[want])


# ----------------------------------------------------------------------------- trial loop


def test_run_cem_bookkeeping(monkeypatch, bottle):
    """Stops at the first success; episodes = its 1-based index; dense metric = best progress
    of the episodes run (rollout replaced by a stand-in reading the plans)."""
    task, L, R, true, _ = bottle
    K = task.timing.waypoints
    base = B.screw_plan(task, true, POSE)
    cfg = B.waypoint_config(B.budget_config("paper", population=4, epochs=3), K, 0.01, 0.05)
    calls = []

    def fake_rollout(task_, plans, instance=0, backend="c"):
        calls.append(plans.right_wp.shape[0])
        return plans

    def fake_score(task_, plans, instance=0, use_grasp=True):
        n = plans.right_wp.shape[0]
        ep = len(calls)  # epoch number, 1-based
        prog = jnp.linspace(0.1, 0.4, n) * ep
        succ = jnp.zeros(n, bool).at[2].set(ep == 2).at[3].set(ep == 2)  # episode 4 is never run
        return Signals(failure=jnp.zeros(n, jnp.int32), waypoints=jnp.full(n, K // 2, jnp.int32),
                       mean_wrench=jnp.ones(n), success=succ, progress=jnp.where(succ, 1.0, prog),
                       stop_record=jnp.zeros(n, jnp.int32))

    monkeypatch.setattr(B, "rollout_plans", fake_rollout)
    monkeypatch.setattr(B, "score", fake_score)
    r = B.run_cem(task, B.WaypointSampler(base, cfg), cfg, jax.random.PRNGKey(0))
    assert calls == [4, 4] and r["success"] and r["episodes"] == 4 + 3 and r["epochs"] == 1
    assert r["dense_metric"] == pytest.approx(1.0)
    # The success epoch's record counts the three episodes run, successes and failures alike.
    last = r["history"][-1]
    assert last["successes"] == 1 and sum(last["failures"].values()) == 3
    cfg1 = dataclasses.replace(cfg, epochs=1)
    calls.clear()
    r = B.run_cem(task, B.WaypointSampler(base, cfg1), cfg1, jax.random.PRNGKey(0))
    assert not r["success"] and r["episodes"] == 4 and r["dense_metric"] == pytest.approx(0.4)


def test_script_help_and_tables(capsys):
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "scripts"))
    import ablate
    with pytest.raises(SystemExit):
        ablate.parse(["--help"])
    assert "Table III" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        ablate.parse(["--tasks", "stir", "--tables", "III"])
    _, a = ablate.parse(["--tasks", "open_bottle,stir", "--seeds", "2"])
    rows, runs = ablate.jobs(a)
    # III: bottle x 3 methods; IV: bottle and stir x 3 methods; ScrewMimic shared with Screw + Screw.
    assert len(rows) == (3 + 6) * 2 and len(runs) == (3 + 2 + 3) * 2
    fake = [{"table": tb, "method": m, "task": t, "seed": s, "success": s == 0, "episodes": 7 if s == 0 else 25,
             "dense_metric": 1.0 if s == 0 else 0.5} for tb, m, t, s, _ in rows]
    txt = ablate.format_tables(fake, ["III", "IV"], 25)
    assert "Table III" in txt and "Table IV" in txt and "1/2" in txt and "16.0+-9.0/25" in txt
