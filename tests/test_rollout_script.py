"""scripts/rollout.py end to end (MuJoCo C engine): the JSON it writes, clear errors for bad
input (exit code 2, no traceback), and rendering (skipped when no GL backend works)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from scripts_util import load_script


@pytest.fixture(scope="module")
def script():
    return load_script("rollout")


@pytest.fixture(scope="module")
def bottle_run(script, tmp_path_factory):
    d = tmp_path_factory.mktemp("rollout")
    out, plot = d / "r.json", d / "w.png"
    res = script.main(["--task", "open_bottle", "--batch", "2", "--backend", "c", "--seed", "1",
                       "--out", str(out), "--plot", str(plot), "--quiet"])
    return res, json.loads(out.read_text()), plot


def test_json_shape_and_values(bottle_run):
    res, js, plot = bottle_run
    assert js["task"] == "open_bottle" and js["backend"] == "c"
    assert js["grasp_check"] is True and js["pose"] is None and js["grasp"] is None  # the run's own settings
    assert len(js["rollouts"]) == 2
    poses = []
    for r in js["rollouts"]:
        assert set(r) >= {"success", "failure", "waypoints_completed", "mean_wrench", "pose", "axis"}
        assert r["failure"] in ("none", "low_force", "high_force", "grasp_lost", "nan")
        assert 0 <= r["waypoints_completed"] <= js["waypoints_total"]
        assert set(r["pose"]) == {"x", "y", "yaw"}
        assert {"kind", "s_hat", "q", "g_l", "g_r"} <= set(r["axis"])
        assert abs(np.linalg.norm(r["axis"]["s_hat"]) - 1) < 1e-5
        # The true axis on the training bottle: success at both novel poses, no failure.
        assert r["success"] and r["failure"] == "none" and r["waypoints_completed"] == js["waypoints_total"]
        assert r["axis_error_deg"] < 1e-3 and r["axis_error_cm"] < 1e-3
        assert js["thresholds"]["low_force"] < r["mean_wrench"] < js["thresholds"]["high_force"]
        poses.append((r["pose"]["x"], r["pose"]["y"], r["pose"]["yaw"]))
    assert poses[0] != poses[1]  # each rollout at its own pose
    assert js["rollouts"][0] == json.loads(json.dumps(res["rollouts"][0]))
    assert plot.stat().st_size > 10_000


def test_perturbed_axis_is_perturbed_by_the_requested_amount(script):
    res = script.main(["--task", "open_bottle", "--batch", "2", "--backend", "c", "--seed", "2",
                       "--perturb-deg", "25", "--quiet", "--no-grasp-check"])
    assert res["grasp_check"] is False  # an ablation's result file says it was one
    for r in res["rollouts"]:
        assert abs(r["axis_error_deg"] - 25) < 0.01
        assert not r["success"] and r["failure"] == "high_force"  # grasp_lost is not sensed here


@pytest.mark.parametrize("args, msg", [
    (["--task", "no_such_task"], "unknown task"),
    (["--task", "stir,cut"], "--task: give one task"),
    (["--perturb-deg", "nan"], "--perturb-deg must be a finite number in [0, 180]"),
    (["--perturb-cm", "-1"], "--perturb-cm must be a finite number in [0, 100]"),
    (["--axis", "nan,0,1,0,0,0.1"], "finite"),
    (["--axis", "0,0,0,0,0,0.1"], "zero length"),
    (["--axis", "0,0,1"], "6 comma-separated"),
    (["--grasp", "3,0,0.1,0,0,0.2"], "outside the workspace"),
    (["--pose", "5,0,0"], "outside the workspace"),
    (["--pose", "4,0,0"], "(check --pose 4,0,0)"),  # the error names the flag that put it there
    (["--batch", "0"], "positive integer"),
    (["--backend", "gpu"], "invalid choice"),
])
def test_bad_input_exits_2_with_message(script, capsys, args, msg):
    with pytest.raises(SystemExit) as e:
        script.main(args + ["--backend", "c"] if "--backend" not in args else args)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err


def test_video_without_gl_is_refused_before_any_rollout(script, capsys, tmp_path, monkeypatch):
    import screwjax.render as render
    monkeypatch.setattr(render, "gl_available", lambda: (False, "no display and no MUJOCO_GL backend"))
    out = tmp_path / "r.json"
    with pytest.raises(SystemExit) as e:
        script.main(["--backend", "c", "--quiet", "--out", str(out), "--video", str(tmp_path / "r.mp4")])
    assert e.value.code == 2 and "--video: no display" in capsys.readouterr().err
    assert not out.exists()  # not after the rollouts and the JSON


def test_a_batch_beyond_the_host_stops_before_its_actions_are_built(script, monkeypatch):
    def build(*a, **k):
        raise AssertionError("actions built before the memory check")
    monkeypatch.setattr(script, "build_actions", build)
    with pytest.raises(SystemExit) as e:  # its message is what Python prints, with exit status 1
        script.main(["--backend", "c", "--quiet", "--batch", "50000000"])
    msg = str(e.value.code)
    assert msg.startswith("out of memory on the cpu: 50,000,000 rollouts at once") and msg.endswith("lower --batch")


def test_help_lists_flags(script, capsys):
    with pytest.raises(SystemExit) as e:
        script.main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for flag in ("--task", "--axis", "--perturb-deg", "--perturb-cm", "--batch", "--backend", "--out",
                 "--video", "--plot", "--seed"):
        assert flag in out


def test_starts_in_a_fresh_process_without_display():
    """``rollout.py`` imports ``screwjax.render`` before mujoco (to pick the GL backend): on a
    headless machine without libOSMesa that choice once made ``import mujoco`` itself fail,
    so the script could not even print its help. In-process tests cannot see this (mujoco
    is already imported), hence the subprocess."""
    import os
    import pathlib
    import subprocess
    import sys
    root = pathlib.Path(__file__).resolve().parents[1]
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL",
                                                            "PYOPENGL_PLATFORM")}
    r = subprocess.run([sys.executable, str(root / "scripts" / "rollout.py"), "--help"], env=env, cwd=root,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "--perturb-deg" in r.stdout


def test_render_replays_the_c_engine_and_draws(tmp_path):
    from screwjax import render
    from screwjax.execute import make_plans, rollout_plans
    from tasks import get_task
    from tasks.base import Pose
    task, pose = get_task("open_bottle"), Pose(0.47, 0.03, 0.2)
    a = task.true_action(pose)
    # The replay steps the C engine's own controls: the same sensor trace.
    ref = np.asarray(rollout_plans(task, make_plans(task, a, [pose]), backend="c").sensordata[0])
    np.testing.assert_allclose(render.replay_trace(task, a, pose).astype(np.float32), ref, atol=1e-4)
    ok, why = render.gl_available()
    if not ok:
        pytest.skip(f"no GL backend: {why}")
    img = render.render_still(task, pose, tmp_path / "s.png", width=160, height=120, frame="world")
    assert img.shape == (120, 160, 3) and img.std() > 5 and (tmp_path / "s.png").stat().st_size > 1000
    frames = render.render_frames(task, a.to_dict(), {"x": 0.47, "y": 0.03, "yaw": 0.2}, width=64, height=48,
                                  steps=[0, task.timing.nstep], shadows=False)
    assert [f.step for f in frames] == [0, task.timing.nstep]
    assert np.abs(frames[0].image.astype(int) - frames[1].image.astype(int)).mean() > 0.5  # hands moved
    p = render.write_video([f.image for f in frames], tmp_path / "v.mp4", fps=5)
    assert p.exists() and p.suffix in (".mp4", ".gif")
