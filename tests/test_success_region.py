"""``benchmarks/success_region.py``: a tiny grid on the CPU (C engine) and its argument errors."""
from __future__ import annotations

import json

import pytest

from scripts_util import load_script, refused

sr = load_script("success_region", "benchmarks")


def test_true_axis_succeeds_and_a_12_degree_tilt_fails(tmp_path):
    sr.main(["--tasks", "open_bottle", "--angles-deg", "0,12", "--offsets-cm", "0", "--directions", "2",
             "--out", str(tmp_path)])
    res = json.loads((tmp_path / "success_region.json").read_text())
    cells = res["tasks"]["open_bottle"]["cells"]
    assert [c["angle_deg"] for c in cells] == [0.0, 12.0]
    assert cells[0]["successes"] == 2 and cells[0]["failures"] == {"none": 2}
    # Measured: a 12 deg tilt of the cap's axis ends in high_force (docs/finetune.md).
    assert cells[1]["successes"] < 2 and cells[1]["mean_waypoints"] < 20
    assert (tmp_path / "success_region.png").stat().st_size > 1000


@pytest.mark.parametrize("args, msg", [
    (["--tasks", "open_jar"], "unknown task 'open_jar'"),
    (["--angles-deg", "2,x"], "--angles-deg: expected a comma-separated list of numbers in 0..180"),
    (["--angles-deg", "0,200"], "--angles-deg: expected a comma-separated list of numbers in 0..180"),
    (["--offsets-cm", "-1"], "--offsets-cm: expected a comma-separated list of numbers in 0..100"),
    (["--directions", "0"], "--directions must be an integer >= 1"),
    (["--high-force-scale", "0"], "--high-force-scale must be a finite number in (0, 1000], got 0"),
    (["--high-force-scale", "1e300"], "--high-force-scale must be a finite number in (0, 1000]"),  # inf in float32
    (["--solver", "4," + str(2 ** 70)], "--solver: must be two integers in 1..1000"),  # MuJoCo's XML refused it
    (["--solver", "0,4"], "--solver: must be two integers in 1..1000, ITERATIONS,LS_ITERATIONS"),
    (["--solver", "4"], "--solver: must be two integers in 1..1000, ITERATIONS,LS_ITERATIONS"),
])
def test_bad_arguments_name_the_flag(args, msg, capsys):
    assert msg in refused(sr.main, args, capsys)
