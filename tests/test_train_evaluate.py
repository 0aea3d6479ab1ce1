"""``scripts/train.py`` and ``scripts/evaluate.py`` end to end on the CPU: a tiny PointNet
trained on one simulated ``open_bottle`` demo (depth camera 48 x 48, 64 points, 2 steps),
resumed, and evaluated on novel poses; the label carried to novel poses; argument errors.
The nets are far too small and short to be accurate: nothing here checks accuracy."""
from __future__ import annotations

import argparse
import json
import shutil

import numpy as np
import pytest

from scripts_util import load_script, refused

train = load_script("train")
evaluate = load_script("evaluate")

TINY = ["--task", "open_bottle", "--width-scale", "0.1", "--points", "64", "--batch", "2",
        "--steps-per-call", "2", "--save-every", "2", "--camera-size", "48x48", "--no-progress"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("m1")
    assert train.main(TINY + ["--steps", "2", "--out", str(out)]) == 0
    return out


def test_train_summary_and_checkpoints(trained):
    summary = json.loads((trained / "summary.json").read_text())
    assert set(summary["nets"]) == {"regression", "segmentation"}
    assert all(v["steps"] == 2 and v["resumed_from"] == 0 for v in summary["nets"].values())
    src = summary["source"]
    assert src["task"] == "open_bottle" and src["label_kind"] == "revolute"
    assert len(src["label_object_frame"]["s_hat"]) == 3 and len(src["label_object_frame"]["q"]) == 3
    assert (trained / "loss.png").stat().st_size > 1000
    with pytest.raises(SystemExit, match="already holds checkpoints"):
        train.main(TINY + ["--steps", "2", "--out", str(trained)])


def test_label_in_the_object_frame_is_pose_invariant(trained):
    from screwjax.finetune import axis_errors
    from tasks import get_task
    from tasks.base import Pose
    src = json.loads((trained / "summary.json").read_text())["source"]
    task = get_task("open_bottle")
    demo_pose = Pose(**src["pose"])
    others = [Pose(0.41, 0.05, 0.4), Pose(0.48, -0.06, -0.3)]
    s, q = evaluate.label_at_poses(src["label_object_frame"], [demo_pose] + others)
    # Carried back to the demo pose it is the label train.py measured against the truth ...
    ang, cm = axis_errors(task, s[0], q[0], demo_pose)
    assert ang == pytest.approx(src["demo_axis_error_deg"], abs=1e-3)
    assert cm == pytest.approx(src["demo_axis_error_cm"], abs=1e-3)
    assert ang > 0.1  # a level-3 demo is off the truth, so the check above can fail
    # ... and it moves with the object: the same error against the truth at other poses.
    for i, pose in enumerate(others, 1):
        a_i, c_i = axis_errors(task, s[i], q[i], pose)
        assert a_i == pytest.approx(ang, abs=1e-3) and c_i == pytest.approx(cm, abs=1e-3)


def test_evaluate_reports_truth_and_label(trained, tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert evaluate.main(["--checkpoint", str(trained), "--task", "open_bottle", "--poses", "2",
                          "--camera-size", "48x48", "--tta", "1", "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    rows = res["per_instance"]
    assert list(rows) == ["training object", "instance 1", "instance 2", "instance 3", "instance 4 (square)",
                          "instance 5 (shouldered)", "instance 6 (flask)"]
    for v in rows.values():
        assert len(v["per_pose"]) == 2 and np.isfinite(v["axis_error_deg"]) and "contacts" in v
    train_row = rows["training object"]
    assert np.isfinite(train_row["vs_label_deg"]) and np.isfinite(train_row["vs_label_cm"])
    assert not any("vs_label_deg" in v for k, v in rows.items() if k != "training object")
    src = json.loads((trained / "summary.json").read_text())["source"]
    assert res["label_vs_truth"]["deg"] == pytest.approx(src["demo_axis_error_deg"])
    assert res["axis_error_deg"] == train_row["axis_error_deg"]
    assert res["checkpoint_step"] == 2 and res["depth_noise"] == 0.0 and res["mask_bleed"] == 0
    assert res["matmul_precision"] == "default"
    assert "from the net's own training label" in capsys.readouterr().out
    # Test-time augmentation keeps the unturned prediction's errors beside its own.
    out3 = tmp_path / "runs" / "m1" / "eval.json"
    assert evaluate.main(["--checkpoint", str(trained), "--task", "open_bottle", "--poses", "2",
                          "--camera-size", "48x48", "--tta", "3", "--out", str(out3)]) == 0
    res3 = json.loads(out3.read_text())
    assert res3["tta"] == 3 and res["tta"] == 1 and "no_tta" not in rows["training object"]
    for k, v in res3["per_instance"].items():
        assert v["no_tta"]["axis_error_deg"] == pytest.approx(rows[k]["axis_error_deg"], abs=1e-4)
        assert np.isfinite(v["axis_error_deg"])
    # benchmarks/tta_table.py turns such files into the docs' table; a plain file is refused.
    assert load_script("tta_table", "benchmarks").main([str(tmp_path / "runs")]) == 0
    table = capsys.readouterr().out
    row = next(line for line in table.splitlines() if line.startswith("| m1 |"))
    assert f"{rows['training object']['axis_error_deg']:.2f} deg" in row
    # several folders are one arm: their runs are listed together
    (tmp_path / "runs2" / "m1_b").mkdir(parents=True)
    (tmp_path / "runs2" / "m1_b" / "eval.json").write_text(out3.read_text())
    assert load_script("tta_table", "benchmarks").main([str(tmp_path / "runs"), str(tmp_path / "runs2")]) == 0
    table = capsys.readouterr().out
    assert "| m1 |" in table and "| m1_b |" in table and "| mean of 2 |" in table
    (tmp_path / "plain" / "m1").mkdir(parents=True)
    (tmp_path / "plain" / "m1" / "eval.json").write_text(out.read_text())
    with pytest.raises(SystemExit, match="without --tta"):
        load_script("tta_table", "benchmarks").main([str(tmp_path / "plain")])


def test_evaluate_refuses_a_net_that_predicts_nan(trained, tmp_path, monkeypatch):
    """A net can predict NaN from finite weights (they overflow). A net with NaN weights made
    evaluate.py print 'nan deg' and write 24 NaNs with exit 0; such a checkpoint is now refused on
    restore (test_pointnet.py), and this is the check behind that."""
    from screwjax import learn

    def nan_axes(self, clouds, tta=1):
        s = np.full((len(clouds), 3), np.nan, np.float32)
        return (s, s), (s, s)

    monkeypatch.setattr(learn.Predictor, "axes_and_unturned", nan_axes)
    out = tmp_path / "eval.json"
    with pytest.raises(SystemExit, match="the net predicts NaN/inf axes for the training object's clouds"):
        evaluate.main(["--checkpoint", str(trained), "--task", "open_bottle", "--poses", "2",
                       "--camera-size", "48x48", "--tta", "1", "--out", str(out)])
    assert not out.exists()


def test_resume_continues_to_the_new_step_count(trained, tmp_path):
    out = tmp_path / "resumed"
    shutil.copytree(trained, out)
    assert train.main(TINY + ["--steps", "4", "--nets", "regression", "--resume", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    info = summary["nets"]["regression"]
    assert info["resumed_from"] == 2 and info["steps"] == 4
    assert summary["args"]["matmul_precision"] == "default"


@pytest.mark.parametrize("args, msg", [
    (["--checkpoint", "/nonexistent/ckpt", "--task", "open_bottle"], "--checkpoint /nonexistent/ckpt: no checkpoint"),
    (["--checkpoint", "x", "--task", "open_bottle", "--poses", "0"], "--poses must be an integer in [1, 100000]"),
    (["--checkpoint", "x", "--task", "open_bottle", "--tta", "0"], "argument --tta: must be an integer in 1..1024"),
    (["--checkpoint", "x", "--task", "open_bottle", "--matmul-precision", "tf32"],
     "--matmul-precision: invalid choice: 'tf32'"),
])
def test_evaluate_bad_arguments(args, msg, tmp_path, capsys):
    assert msg in refused(evaluate.main, args + ["--out", str(tmp_path / "e.json")], capsys)


def test_pretrain_on_task_suite_views(tmp_path):
    from tasks import TASKS
    out = tmp_path / "pre"
    assert train.main(["--pretrain", "--pretrain-data", "tasks", "--pretrain-views", "2", "--steps", "2",
                       "--width-scale", "0.1", "--points", "64", "--batch", "2", "--steps-per-call", "2",
                       "--save-every", "2", "--camera-size", "48x48", "--no-progress", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    src = s["source"]
    assert src["classes"] == list(TASKS) and src["holdout"] == "open_bottle"
    # The evaluated task's unseen instances stay out; every other object is in.
    assert "open_bottle/0" in src["objects"] and not any(o.startswith("open_bottle/") and o != "open_bottle/0"
                                                        for o in src["objects"])
    assert "close_laptop/3" in src["objects"] and "cut/1" in src["objects"]
    assert 0.0 <= s["nets"]["classification"]["accuracy_held_out_views"] <= 1.0
    # Its encoder goes into a regression net of the same widths.
    ft = tmp_path / "ft"
    assert train.main(TINY + ["--steps", "2", "--nets", "regression", "--pretrained", str(out / "classification"),
                              "--out", str(ft)]) == 0
    assert json.loads((ft / "summary.json").read_text())["nets"]["regression"]["pretrained"] == str(out / "classification")
    # ... also with a slower encoder, which the summary records; --matmul-precision rides along
    # (the GPU's TF32 question; this run compiles its own chunk anyway): it must reach JAX's config.
    import jax
    ft2 = tmp_path / "ft_slow"
    was = jax.config.jax_default_matmul_precision
    try:
        assert train.main(TINY + ["--steps", "2", "--nets", "regression", "--pretrained", str(out / "classification"),
                                  "--encoder-lr-scale", "0.1", "--matmul-precision", "highest", "--out", str(ft2)]) == 0
        assert jax.config.jax_default_matmul_precision == "highest"
    finally:
        jax.config.update("jax_default_matmul_precision", was)
    s2 = json.loads((ft2 / "summary.json").read_text())
    assert s2["nets"]["regression"]["train_config"]["encoder_lr_scale"] == 0.1
    assert s2["args"]["matmul_precision"] == "highest"
    with pytest.raises(SystemExit, match="--resume: .* trained with encoder_lr_scale 0.1, this run asks for 1"):
        train.main(TINY + ["--steps", "4", "--nets", "regression", "--pretrained", str(out / "classification"),
                           "--resume", "--out", str(ft2)])


def test_pretrained_flags_are_checked_before_training(tmp_path, capsys):
    for args, msg in ((["--encoder-lr-scale", "0.1"], "--encoder-lr-scale needs --pretrained"),
                      (["--encoder-lr-scale", "-1", "--pretrained", "x"], "--encoder-lr-scale must be a finite number >= 0"),
                      (["--pretrained", str(tmp_path / "none")], f"--pretrained {tmp_path / 'none'}: no checkpoint")):
        assert msg in refused(train.main, ["--task", "open_bottle", "--out", str(tmp_path / "t")] + args, capsys)


@pytest.mark.parametrize("args, msg", [
    (["--pretrain-holdout", "open_jar"], "--pretrain-holdout 'open_jar': not a task"),
    (["--pretrain-views", "0"], "--pretrain-views must be an integer in [1, 10000]"),
])
def test_pretrain_bad_arguments(args, msg, tmp_path, capsys):
    assert msg in refused(train.main, ["--pretrain", "--pretrain-data", "tasks", "--out", str(tmp_path / "p")] + args, capsys)


def test_tta_table_pairs_runs_by_seed():
    tt = load_script("tta_table", "benchmarks")
    err = lambda x: (x,) * 8  # noqa: E731
    first = [("m1_0", 1000, 1.7, *err(3.0)), ("m1_1", 1000, 1.7, *err(2.0)), ("m1_9", 1000, 1.7, *err(9.0))]
    second = [("prim_1", 1000, 1.7, *err(1.0)), ("prim_0", 1000, 1.7, *err(3.5))]  # seed 9 unpaired
    table = tt.paired(first, second)
    assert "seeds 0, 1 (n = 2)" in table
    row = next(line for line in table.splitlines() if line.startswith("| unseen TTA deg |"))
    # means 2.50 vs 2.25; differences +0.5 and -1.0: mean -0.25, s.e. 0.75; one win of two
    assert row == "| unseen TTA deg | 2.50 | 2.25 | -0.25 (+- 0.75) | 1/2 | 0.75 |"
    with pytest.raises(SystemExit, match="at least 2 seeds"):
        tt.paired(first[:1], second)
    # one arm's runs from two folders (sessions) may not both hold a seed
    with pytest.raises(SystemExit, match=r"seed\(s\) \['0'\] appear in more than one run"):
        tt.paired(first + [("m1_0", 2000, 1.7, *err(1.0))], second)


def test_tta_table_arm_tables(tmp_path):
    """arm_tables: per condition and arm the per-instance TTA means over the runs, the unseen
    instances' mean, and the paired comparison; a condition with one run an arm gets no pairing."""
    tt = load_script("tta_table", "benchmarks")

    def run(root, name, deg):
        inst = lambda d: dict(axis_error_deg=d, axis_error_cm=d / 10, no_tta=dict(axis_error_deg=2 * d, axis_error_cm=d / 5))  # noqa: E731
        (root / name).mkdir(parents=True)
        (root / name / "eval.json").write_text(json.dumps(dict(
            tta=8, checkpoint_step=10, per_instance={"training object": inst(deg), "instance 1": inst(deg + 1),
                                                     "instance 2": inst(deg + 3)})))
    for name, deg in (("m1_0", 1.0), ("m1_1", 3.0), ("prim_0", 2.0), ("prim_1", 2.0)):
        run(tmp_path / "a", name, deg)
    run(tmp_path / "b", "m1_0", 5.0)
    out = tt.arm_tables([("A", str(tmp_path / "a")), ("B", str(tmp_path / "b"))], first_col="what").splitlines()
    assert out[1] == "| what | arm | training object | instance 1 | instance 2 | unseen mean |"
    # scratch: training (1 + 3) / 2 = 2; instances 1 and 2: 3 and 5; unseen mean 4
    assert out[3] == "| A | scratch (2) | 2.00, 0.20 | 3.00, 0.30 | 5.00, 0.50 | 4.00, 0.40 |"
    assert out[5] == "| B | scratch (1) | 5.00, 0.50 | 6.00, 0.60 | 8.00, 0.80 | 7.00, 0.70 |"
    assert "A: first = scratch, second = primitives-pre" in out and not any(l.startswith("B:") for l in out)
    assert "| unseen TTA deg | 4.00 | 4.00 | +0.00 (+- 1.00) | 1/2 | 0.75 |" in out


def test_camera_flags_reach_the_camera(capsys):
    """--depth-noise and --mask-bleed go into the CameraConfig that train.py, evaluate.py and
    self_improve.py build (whose effect on the clouds tests/test_camera.py checks); each script
    refuses a negative value before any work."""
    args = argparse.Namespace(camera_size="48x40", points=64, grasp_radius=0.03, depth_noise=0.002, mask_bleed=3)
    cfg = train.camera_config(args)
    assert (cfg.width, cfg.height, cfg.depth_noise, cfg.mask_bleed) == (48, 40, 0.002, 3)
    si = load_script("self_improve")
    cfg = train.camera_config(si.parse(["--depth-noise", "0.003", "--mask-bleed", "2", "--camera-size", "48x40"]))
    assert (cfg.depth_noise, cfg.mask_bleed) == (0.003, 2)
    for run in (lambda a: train.main(["--task", "open_bottle", "--out", "x"] + a),
                lambda a: evaluate.main(["--checkpoint", "x", "--task", "open_bottle", "--out", "x.json"] + a),
                si.parse):
        assert "--depth-noise must be a finite number >= 0" in refused(run, ["--depth-noise", "-0.001"], capsys)
        assert "--mask-bleed must be an integer >= 0" in refused(run, ["--mask-bleed", "-1"], capsys)
