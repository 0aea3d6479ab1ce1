"""``benchmarks/solver_iterations.py``: the Newton solver's use per step in MuJoCo C, one task."""
from __future__ import annotations

import json

import pytest

from scripts_util import load_script, refused

si = load_script("solver_iterations", "benchmarks")


def test_counts_stay_within_the_caps_and_follow_them(tmp_path):
    out = tmp_path / "s.json"
    si.main(["--tasks", "open_bottle", "--tilt-deg", "0", "--out", str(out)])
    res = json.loads(out.read_text())["tasks"]["open_bottle"]
    assert res["caps"] == [4, 8] and list(res["actions"]) == ["true"]
    row = res["actions"]["true"]
    assert row["steps"] == 390 and 0 < row["newton_mean"] <= row["newton_max"] <= 4
    assert 0 <= row["newton_frac_at_cap"] < 1 and 1 <= row["ls_evals_mean"] <= row["ls_evals_max"]
    # MuJoCo C solves each island of bodies on its own: the scene has two or more at most steps
    # (the hands and what each holds), and every island's iterations count.
    assert row["islands_mean"] > 1.5 and row["newton_sum_mean"] > 1.5 * row["newton_mean"]
    # Measured: the cap's grasp needs the fourth iteration at a few steps; capped at 2, no step
    # may use more, and some steps that needed more now stop at the cap.
    si.main(["--tasks", "open_bottle", "--tilt-deg", "0", "--solver", "2,8", "--out", str(out)])
    low = json.loads(out.read_text())["tasks"]["open_bottle"]
    assert low["caps"] == [2, 8]
    assert low["actions"]["true"]["newton_max"] <= 2 and low["actions"]["true"]["newton_frac_at_cap"] > 0
    assert "grasp_caps" not in res and "grasp_caps" not in low


def test_close_laptop_steps_its_grasp_caps_first(tmp_path):
    out = tmp_path / "s.json"
    si.main(["--tasks", "close_laptop", "--tilt-deg", "0", "--out", str(out)])
    res = json.loads(out.read_text())["tasks"]["close_laptop"]
    assert res["caps"] == [4, 8] and res["grasp_caps"] == [6, 12]
    # The fingers closing on the lid take a fifth Newton iteration at some step, which the
    # manipulation's cap of four would not allow.
    row = res["actions"]["true"]
    assert 4 < row["newton_max"] <= 6 and row["ls_evals_max"] <= 12


@pytest.mark.parametrize("args, msg", [
    (["--tasks", "open_jar"], "unknown task 'open_jar'"),
    (["--tilt-deg", "-1"], "--tilt-deg must be"),
    (["--solver", "4,0"], "--solver: must be two integers in 1..1000"),
])
def test_bad_arguments_name_the_flag(args, msg, capsys):
    assert msg in refused(si.main, args, capsys)
