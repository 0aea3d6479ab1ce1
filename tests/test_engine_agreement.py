"""``benchmarks/engine_agreement.py``: the candidate-by-candidate comparison and its argument
errors. Its tiny CPU run (MJX against C) is in ``test_engines.py``, where it reuses close_laptop's
compiled episode."""
from __future__ import annotations

import numpy as np
import pytest

from screwjax.reward import Signals
from scripts_util import load_script, refused

ea = load_script("engine_agreement", "benchmarks")


def signals(success, failure, waypoints, wrench):
    n = len(success)
    return Signals(failure=np.array(failure), waypoints=np.array(waypoints), mean_wrench=np.array(wrench, float),
                   success=np.array(success), progress=np.zeros(n), stop_record=np.zeros(n, int))


def test_agreement_counts_each_kind_of_difference():
    ref = signals([True, False, False, True], [0, 2, 2, 0], [20, 7, 3, 20], [3.0, 10.0, 8.0, 4.0])
    # candidate 1: other failure mode and 5 waypoints off; 2: succeeds; 3: wrench 2 N off (> 30 % + 1 N)
    oth = signals([True, False, True, True], [0, 1, 0, 0], [20, 2, 20, 20], [3.1, 10.0, np.nan, 6.5])
    ag = ea.agreement(ref, oth)
    assert (ag["n"], ag["successes_ref"], ag["successes"]) == (4, 2, 3)
    assert ag["same_success"] == 3 and ag["differ_success"] == [2]
    assert ag["same_failure"] == 2 and ag["differ_failure"] == [1, 2]
    assert ag["same_waypoints"] == 2 and ag["waypoints_within_3"] == 2
    assert ag["wrench_compared"] == 3 and ag["wrench_within_tol"] == 2  # the NaN is not compared
    assert ag["wrench_abs_diff_max_n"] == pytest.approx(2.5)
    assert ag["wrench_abs_diff_median_n"] == pytest.approx(0.1)


@pytest.mark.parametrize("args, msg", [
    (["--precisions", "default,tf32"], "--precisions: expected distinct names from default, high, highest"),
    (["--precisions", "highest,highest"], "--precisions: expected distinct names"),
    (["--directions", "0"], "--directions must be an integer >= 1"),
    (["--angles-deg", "1,nan"], "--angles-deg: expected a comma-separated list of numbers in 0..180, got '1,nan'"),
    (["--tasks", "open_jar"], "unknown task 'open_jar'"),
])
def test_bad_arguments_name_the_flag(args, msg, capsys):
    assert msg in refused(ea.main, args, capsys)
