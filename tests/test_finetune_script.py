"""scripts/finetune.py end to end on the MuJoCo C engine (tiny budget): the JSON layout the
issue asks for, the demo-driven initial spreads, and clear errors before any compilation."""
from __future__ import annotations

import json

import numpy as np
import pytest

from scripts_util import load_script, refused


@pytest.fixture(scope="module")
def script():
    return load_script("finetune")


@pytest.fixture(scope="module")
def runs(script, tmp_path_factory):
    out = {}
    for mode in ("fit", "fixed"):
        d = tmp_path_factory.mktemp(f"ft_{mode}")
        script.main(["--task", "cut", "--trials", "1", "--population", "3", "--epochs", "1", "--elites", "2",
                     "--init", "demo", "--demo-noise-level", "3", "--demo-sigma", mode, "--backend", "c",
                     "--seed", "2", "--out", str(d), "--no-plot"])
        out[mode] = json.loads((d / "finetune.json").read_text())
    return out


def test_json_layout(runs):
    js = runs["fit"]
    assert js["config"]["task"] == "cut" and js["config"]["demo_sigma"] == "fit"
    (t,) = js["trials"]
    for k in ("task", "trial", "success", "epochs", "episodes", "axis_error_deg", "axis_error_cm",
              "final_axis", "history", "init_sigma", "demo_uncertainty"):
        assert k in t, k
    assert t["task"] == "cut" and t["trial"] == 1 and 1 <= t["episodes"] <= 3
    assert len(t["history"]) == 1  # one epoch of budget
    assert set(t["final_axis"]) >= {"kind", "s_hat", "q"}


def test_demo_spreads_widen_only_with_fit(runs):
    """Same seed, same pose and demo: 'fixed' keeps the paper's spreads, 'fit' widens the
    direction spread to 2 bootstrap standard deviations of the (short, noisy) cut push."""
    fit, fixed = runs["fit"]["trials"][0], runs["fixed"]["trials"][0]
    assert fit["init_axis_error_deg"] == fixed["init_axis_error_deg"]  # same pose and demo
    np.testing.assert_allclose(fixed["init_sigma"], [0.08] * 3 + [0.015] * 3, rtol=1e-6)
    u = fit["demo_uncertainty"]["direction_rad"]
    assert u > 0.08 * 2 ** 0.5  # a 7 cm push under 2 cm noise is poorly determined
    np.testing.assert_allclose(fit["init_sigma"][:3], [2 * u / 2 ** 0.5] * 3, rtol=1e-5)


@pytest.mark.parametrize("argv, msg", [
    (["--population", "3", "--elites", "4"], "--elites"),
    (["--population", "0"], "--population"),
    (["--sigma-s", "-1"], "--sigma-s"),
    (["--task", "juggle"], "unknown task"),
    (["--task", "stir,juggle"], "--task: unknown task 'juggle'"),
    (["--demo-sigma-scale", "0"], "--demo-sigma-scale"),
    (["--init", "model"], "--checkpoint"),
    (["--tta", "0"], "argument --tta: must be an integer in 1..1024"),
])
def test_bad_arguments_fail_before_compiling(script, argv, msg, capsys):
    assert msg in refused(script.parse, argv, capsys)


def test_task_takes_one_a_list_or_all(script):
    from tasks import TASKS
    assert script.parse(["--task", "cut, stir,cut"])[1].tasks == ["cut", "stir"]
    assert script.parse(["--task", "all"])[1].tasks == list(TASKS)
    assert script.parse([])[1].tasks == ["open_bottle"]


def test_mjx_warp_is_refused_without_warp_and_on_several_devices(script, capsys, monkeypatch):
    """``--backend mjx-warp`` says what to install when Warp is missing, and (Warp present, here
    stood in for) refuses ``--devices`` above 1: it runs on one device. Both before any compile."""
    from screwjax import engines
    base = ["--task", "cut", "--trials", "1", "--population", "3", "--epochs", "1", "--elites", "2", "--no-plot"]
    monkeypatch.setattr(engines, "check_warp", lambda: (_ for _ in ()).throw(ValueError("needs warp-lang==1.18.0")))
    assert "--backend mjx-warp: needs warp-lang==1.18.0" in refused(script.main, base + ["--backend", "mjx-warp"], capsys)
    monkeypatch.setattr(engines, "check_warp", lambda: None)
    msg = refused(script.main, base + ["--backend", "mjx-warp", "--devices", "2"], capsys)
    assert "--devices 2: sharding needs --backend mjx" in msg
