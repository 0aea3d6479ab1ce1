"""``benchmarks/bench_cem.py`` on the CPU: the C engine's rows and the argument errors (no timing
is asserted: speed is measured on the GPU, docs/benchmarks.md)."""
from __future__ import annotations

import json

import pytest

from scripts_util import load_script, refused

bench = load_script("bench_cem", "benchmarks")


def test_c_engine_rows(tmp_path):
    out = tmp_path / "b.json"
    bench.main(["--quick", "--skip-mjx", "--out", str(out)])
    res = json.loads(out.read_text())
    (row,) = res["rows"]
    assert row["task"] == "open_bottle" and row["population"] == 4
    assert row["c_threads"] >= 1 and row["c_rollouts_per_s"] > 0
    assert not any(k.startswith("mjx_") for k in row)  # --skip-mjx: no MJX numbers, no ratio
    assert (row["solver_iterations"], row["ls_iterations"]) == (4, 8)  # open_bottle: the scenes' caps
    assert len(row["c_batch_s_each"]) == 1  # --quick times one C batch


def test_c_rate_is_the_median_of_its_repeats(tmp_path):
    out = tmp_path / "b.json"
    bench.main(["--quick", "--skip-mjx", "--c-repeats", "3", "--out", str(out)])
    (row,) = json.loads(out.read_text())["rows"]
    each = sorted(row["c_batch_s_each"])
    assert len(each) == 3 and row["c_batch_s"] == each[1] and row["c_rollouts_per_s"] == 4 / each[1]


def test_solver_what_if_is_recorded_in_the_row(tmp_path):
    out = tmp_path / "b.json"
    bench.main(["--quick", "--skip-mjx", "--solver", "4,4", "--out", str(out)])
    (row,) = json.loads(out.read_text())["rows"]
    assert (row["solver_iterations"], row["ls_iterations"]) == (4, 4) and row["c_rollouts_per_s"] > 0


@pytest.mark.parametrize("args, msg", [
    (["--populations", "64,abc"], "--populations: expected a comma-separated list of integers >= 1"),
    (["--populations", "0"], "--populations: expected a comma-separated list of integers >= 1"),
    (["--c-populations", "0"], "--c-populations: expected a comma-separated list of integers >= 1"),
    (["--epochs", "0"], "--epochs must be >= 1"),
    (["--c-repeats", "0"], "--c-repeats must be >= 1"),
    (["--solver", "4,x"], "--solver: must be two integers in 1..1000"),
    (["--matmul-precision", "tf32"], "--matmul-precision: invalid choice: 'tf32'"),
])
def test_bad_arguments_name_the_flag(args, msg, capsys):
    assert msg in refused(bench.main, args, capsys)


@pytest.mark.parametrize("c_plans", ["candidates", "initial"])
def test_c_rolls_out_cem_first_epoch_candidates_or_copies_of_the_initial_axis(c_plans, tmp_path, monkeypatch):
    import numpy as np
    from screwjax import engines
    seen = []

    class Recording(engines.CEngine):
        def rollout(self, plans):
            seen.append(np.asarray(plans.right_wp))
            return super().rollout(plans)

    monkeypatch.setattr(engines, "CEngine", Recording)  # bench_cem imports it inside main
    out = tmp_path / "b.json"
    bench.main(["--quick", "--skip-mjx", "--c-plans", c_plans, "--out", str(out)])
    (row,) = json.loads(out.read_text())["rows"]
    assert row["c_plans"] == c_plans
    wp = seen[-1]  # (P, K + 1, 4, 4): the timed batch
    spread = float(np.abs(wp - wp[:1]).max())
    # The candidates are CEM's first epoch (candidate 0 is the initial axis itself, the others
    # drawn around it); the copies are one plan P times.
    assert (spread > 1e-3) if c_plans == "candidates" else (spread == 0.0)
