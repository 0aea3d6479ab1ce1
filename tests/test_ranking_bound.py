"""``run_trial``'s ``relabel`` hook (what CEM ranks by, diagnostics only) and
``benchmarks/ranking_bound.py``, which must replay ``scripts/finetune.py``'s trials exactly
(MuJoCo C engine, paper budget, one trial)."""
from __future__ import annotations

import json

import jax
import numpy as np
import pytest

from screwjax import cem
from screwjax.finetune import run_trial
from screwjax.screw import ScrewAction, perturb_axis
from scripts_util import load_script, refused
from tasks import get_task


def _bottle_trial(**kw):
    task = get_task("open_bottle")
    pose = task.sample_pose(np.random.default_rng(4))
    t = task.true_action(pose)
    s, q = perturb_axis(t.s_hat, t.q, 12.0, 2.0, np.random.default_rng(5))
    init = ScrewAction(g_l=t.g_l, g_r=t.g_r, s_hat=np.float32(s), q=np.float32(q), kind=t.kind)
    cfg = cem.CEMConfig(population=4, elites=2, epochs=2)
    return run_trial(task, init, pose, cfg, jax.random.PRNGKey(3), backend="c", **kw)


def test_relabel_changes_only_the_ranking():
    calls = []

    def reverse(eps, sig):  # rank the shortest episodes best: the opposite of the method
        calls.append(np.asarray(eps).shape)
        return sig._replace(waypoints=-np.asarray(sig.waypoints))

    plain, flipped = _bottle_trial(), _bottle_trial(relabel=reverse)
    assert calls and all(c == (4, 6) for c in calls)  # once per epoch run, the whole population
    # Epoch 1 draws the same candidates either way, and its history shows the sensed signals.
    assert plain["history"][0]["best_waypoints"] == flipped["history"][0]["best_waypoints"]
    # 12 deg off is outside the bottle's success region: both run both epochs, and the refit
    # after epoch 1 followed the other ranking.
    assert len(plain["history"]) == len(flipped["history"]) == 2
    assert plain["history"][0]["sigma"] != flipped["history"][0]["sigma"]


def test_relabel_needs_the_c_engine():
    task = get_task("open_bottle")
    with pytest.raises(ValueError, match="relabel needs the C engine"):
        run_trial(task, task.true_action(), task.sample_pose(np.random.default_rng(0)), cem.CEMConfig(),
                  jax.random.PRNGKey(0), backend="mjx", relabel=lambda e, s: s)


def test_bound_replays_finetune_trials(tmp_path):
    bound = load_script("ranking_bound", "benchmarks")
    out = bound.main(["--tasks", "insert_roll", "--trials", "1", "--seeds", "3", "--rankings", "sensed,truth",
                      "--out", str(tmp_path / "rb")])
    js = json.loads((tmp_path / "rb" / "ranking_bound.json").read_text())
    assert [r["ranking"] for r in js["runs"]] == ["sensed", "truth"] and "| truth |" in js["table"]
    ft = load_script("finetune")
    ft.main(["--task", "insert_roll", "--trials", "1", "--seed", "3", "--budget", "paper", "--init", "demo",
             "--demo-noise-level", "3", "--backend", "c", "--no-plot", "--out", str(tmp_path / "ft")])
    (ref,) = json.loads((tmp_path / "ft" / "finetune.json").read_text())["trials"]
    (mine,) = out["runs"][0]["trials"]
    for k in ("success", "episodes", "axis_error_deg", "axis_error_cm"):
        assert mine[k] == ref[k], k


def test_bound_refuses_unknown_ranking(capsys):
    bound = load_script("ranking_bound", "benchmarks")
    assert "--rankings" in refused(bound.main, ["--rankings", "sensed,luck"], capsys)


def test_bound_refuses_non_positive_high_force_scale(capsys):
    bound = load_script("ranking_bound", "benchmarks")
    assert "--high-force-scale must be a finite number in (0, 1000], got 0" in refused(bound.main, ["--high-force-scale", "0"], capsys)
    # inf as a float32 threshold (the run went on with no high-force stop at all)
    assert "--high-force-scale must be a finite number in (0, 1000]" in refused(
        bound.main, ["--high-force-scale", "1e300"], capsys)


def test_bound_refuses_a_seed_past_the_range_at_parse_time(capsys):
    """Once caught only when finetune.parse met it, after the earlier seeds' trials had run,
    under finetune's usage and its flag's name."""
    bound = load_script("ranking_bound", "benchmarks")
    msg = refused(bound.main, ["--seeds", "7,4294967296"], capsys)
    assert "--seeds: expected a comma-separated list of integers in 0..4294967295" in msg


def test_bound_refuses_malformed_solver_caps(capsys):
    bound = load_script("ranking_bound", "benchmarks")
    assert "--solver: must be two integers in 1..1000" in refused(bound.main, ["--solver", "4,8,2"], capsys)


def test_the_truth_oracle_ranks_by_the_axis_error_alone():
    import jax.numpy as jnp
    from screwjax.reward import Signals, rank_key
    bound = load_script("ranking_bound", "benchmarks")
    task = get_task("open_bottle")
    pose = task.sample_pose(np.random.default_rng(4))
    cfg = cem.CEMConfig(population=3, elites=1)
    init = cem.Init.of(task.true_action(pose))
    eps = jnp.zeros((3, cfg.dim)).at[1, 0].set(0.05).at[2, 0].set(0.05)  # 0: the truth; 1 and 2 tilted alike
    sig = Signals(failure=jnp.array([0, 2, 4]), waypoints=jnp.array([20, 3, 3]),
                  mean_wrench=jnp.array([30.0, 1.0, jnp.nan]), success=jnp.array([True, False, False]),
                  progress=jnp.array([1.0, 0.2, 0.2]), stop_record=jnp.array([77, 20, 20]))
    out = bound.relabel_fn("truth", task, pose, cfg, init)(eps, sig)
    cost = np.asarray(rank_key(out.waypoints, out.mean_wrench, out.failure))
    # The true axis ranks first however hard it pushed (30 N), at exactly its axis error (0),
    # and a diverged rollout (failure 4, NaN wrench) still ranks last.
    assert cost[0] == 0.0 and 0 < cost[1] < np.inf and cost[2] == np.inf
    assert float(out.mean_wrench[0]) == 0.0 and np.isnan(float(out.mean_wrench[2]))
