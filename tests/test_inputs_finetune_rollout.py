"""Bad input to scripts/finetune.py, scripts/rollout.py and scripts/evaluate.py is an argument
error (exit 2, a message naming the flag and what is accepted) before anything compiles:
checkpoint folders that hold no usable regression net, a named --budget contradicted by
--population/--epochs/--elites, flags of another --init source, tilts past 180 deg and shifts
past 1 m, axis points and poses far from any scene or past float32.

The checkpoints here are fakes: orbax metadata only (``screwjax.predict.checkpoint_problem``
reads no weights), written in a fraction of a second; nothing trains or compiles."""
from __future__ import annotations

import os

import pytest

from scripts_util import load_script, refused

finetune = load_script("finetune")
rollout = load_script("rollout")
evaluate = load_script("evaluate")


def _fake_net(folder, kind: str, step: int = 2) -> None:
    """A checkpoint folder with ``kind``'s metadata at ``step`` and an (empty) ``state/``."""
    import orbax.checkpoint as ocp
    from nets import pointnet as pn
    from screwjax import learn
    cfg = (pn.regression_config if kind == "regression" else pn.segmentation_config)(0.1)
    mngr = ocp.CheckpointManager(os.path.abspath(folder), options=ocp.CheckpointManagerOptions(create=True))
    mngr.save(step, args=ocp.args.Composite(meta=ocp.args.JsonSave(dict(
        format=learn.CHECKPOINT_FORMAT, step=step, model_config=cfg.to_dict(), train_config={}, losses=[]))))
    mngr.wait_until_finished()
    mngr.close()
    (folder / str(step) / "state").mkdir()


@pytest.fixture(scope="module")
def ckpts(tmp_path_factory):
    """``{name: path}``: a fake train.py --out folder (``out``), its ``segmentation/``, an empty
    folder, a plain file, a missing path, a folder whose ``regression/5/`` is junk, and a
    train.py output whose ``segmentation/`` step is junk."""
    root = tmp_path_factory.mktemp("ckpts")
    out = root / "out"
    _fake_net(out / "regression", "regression")
    _fake_net(out / "segmentation", "segmentation")
    (root / "empty").mkdir()
    (root / "plain").write_text("not a checkpoint")
    (root / "junk" / "regression" / "5").mkdir(parents=True)
    (root / "junk" / "regression" / "5" / "x").write_text("junk")
    _fake_net(root / "junk_seg" / "regression", "regression")
    (root / "junk_seg" / "segmentation" / "3").mkdir(parents=True)
    return {"out": out, "seg": out / "segmentation", "empty": root / "empty", "plain": root / "plain",
            "missing": root / "nonexistent", "junk": root / "junk", "junk_seg": root / "junk_seg"}


@pytest.mark.parametrize("argv, msgs", [
    (["--init", "model", "--checkpoint", "{missing}"], ["--checkpoint", "no checkpoint at", "train.py --out folder"]),
    (["--init", "model", "--checkpoint", "{empty}"], ["no regression checkpoint in", "no numbered step folder"]),
    (["--init", "model", "--checkpoint", "{plain}"], ["it is a file, not a checkpoint folder"]),
    (["--init", "model", "--checkpoint", "{seg}"], ["holds a segmentation net, not the regression net",
                                                    "give the train.py --out folder"]),
    (["--init", "model", "--checkpoint", "{junk}"], ["latest step folder (5) is not a screwjax checkpoint"]),
    (["--budget", "paper", "--population", "7"],
     ["--budget paper is 5 epochs x 5 episodes, 3 elites; it cannot be combined with --population", "--budget custom"]),
    (["--budget", "paper", "--epochs", "2", "--elites", "1"], ["cannot be combined with --epochs, --elites"]),
    (["--budget", "batched", "--population", "64"], ["--budget batched is 5 epochs x 256 episodes"]),
    (["--init", "demo", "--init-noise-deg", "45"], ["--init-noise-deg applies to --init gt only, not to --init demo"]),
    (["--init", "gt", "--demo-sigma", "fixed"], ["--demo-sigma applies to --init demo only"]),
    (["--checkpoint", "{out}"], ["--checkpoint applies to --init model only, not to --init demo"]),
    (["--tta", "2"], ["--tta applies to --init model only"]),
    (["--demo-sigma", "fixed", "--demo-sigma-scale", "3"], ["--demo-sigma-scale applies to --demo-sigma fit only"]),
    (["--init", "gt", "--init-noise-deg", "1e9"], ["--init-noise-deg must be a finite number in [0, 180]"]),
    (["--init", "gt", "--init-noise-cm", "1000"], ["--init-noise-cm must be a finite number in [0, 100]"]),
    (["--demo-sigma-scale", "1e39"], ["--demo-sigma-scale must be a finite number in (0, 100]"]),
    (["--sigma-s", "1e39"], ["--sigma-s must be"]),  # CEMConfig.validate()'s bound, as a parser error
    (["--sigma-s", "1e30"], ["--sigma-s must be"]),
])
def test_finetune_refuses(argv, msgs, ckpts, capsys):
    argv = [x.format(**ckpts) for x in argv] + ["--out", str(ckpts["empty"].parent / "ft")]
    err = refused(finetune.parse, argv, capsys)
    assert "Traceback" not in err
    for m in msgs:
        assert m in err, (m, err)


def test_finetune_budget_and_init_defaults(ckpts):
    """Numbers without a named budget are a custom budget (the JSON says so); the documented
    defaults of the --init flags still hold; a checkpoint that looks right is taken."""
    a = finetune.parse(["--population", "7"])[1]
    assert (a.budget, a.population, a.epochs, a.elites) == ("custom", 7, 5, 3)
    a = finetune.parse([])[1]
    assert (a.budget, a.population, a.epochs, a.elites) == ("paper", 5, 5, 3)
    flags = lambda a: (a.init_noise_deg, a.init_noise_cm, a.demo_noise_level, a.demo_sigma, a.demo_sigma_scale,
                       a.checkpoint, a.tta)
    # Only the chosen source's flags get defaults: finetune.json's config records what the run used.
    assert flags(a) == (None, None, 3, "fit", 2.0, None, None)
    assert flags(finetune.parse(["--init", "gt"])[1]) == (10.0, 2.0, None, None, None, None, None)
    a = finetune.parse(["--budget", "batched"])[1]
    assert (a.population, a.epochs, a.elites) == (256, 5, 26)
    assert finetune.parse(["--budget", "custom", "--population", "9", "--elites", "2"])[1].population == 9
    assert finetune.parse(["--init", "model", "--checkpoint", str(ckpts["out"]), "--tta", "1"])[1].tta == 1


def _rollout_parse(argv):
    p = rollout.parser()
    rollout._check_args(p.parse_args(argv), p)


@pytest.mark.parametrize("argv, msgs", [
    (["--axis", "0,0,1,1e6,0,0"], ["--axis: the point q", "1e+06 m from the object", "within 5 m"]),
    (["--axis", "0,0,1,1e39,0,0"], ["--axis must be finite in float32"]),
    (["--pose", "1e39,0,0"], ["--pose must be finite in float32"]),
    (["--pose", "0.45,0,1e39"], ["--pose must be finite in float32"]),
    (["--pose", "7,0,0"], ["--pose: the position (x,y)", "7 m from the origin", "within 5 m"]),
    (["--grasp", "1e39,0,0.1,0,0,0.2"], ["--grasp must be finite in float32"]),
    (["--perturb-deg", "1e9"], ["--perturb-deg must be a finite number in [0, 180]"]),
    (["--perturb-cm", "101"], ["--perturb-cm must be a finite number in [0, 100]"]),
])
def test_rollout_refuses(argv, msgs, capsys):
    err = refused(_rollout_parse, argv, capsys)
    assert "Traceback" not in err
    for m in msgs:
        assert m in err, (m, err)


@pytest.mark.parametrize("argv, msgs", [
    (["--checkpoint", "{missing}", "--task", "open_bottle"], ["--checkpoint", "no checkpoint at"]),
    (["--checkpoint", "{plain}", "--task", "open_bottle"], ["it is a file, not a checkpoint folder"]),
    (["--checkpoint", "{empty}", "--task", "open_bottle"], ["no regression checkpoint in"]),
    (["--checkpoint", "{seg}", "--task", "open_bottle"], ["holds a segmentation net, not the regression net"]),
    (["--checkpoint", "{junk}", "--task", "open_bottle"], ["latest step folder (5) is not a screwjax checkpoint"]),
    (["--checkpoint", "{junk_seg}", "--task", "open_bottle"],
     ["segmentation: its latest step folder (3) is not a screwjax checkpoint"]),
    (["--checkpoint", "{out}"], ["give a data source: --task NAME, --synthetic bottle or --demo-dir DIR"]),
    (["--checkpoint", "{out}", "--task", "open_bottle", "--synthetic", "bottle"],
     ["give one data source", "--task and --synthetic"]),
    (["--checkpoint", "{out}", "--task", "juggle"], ["--task: unknown task 'juggle'; accepted:"]),
    (["--checkpoint", "{out}", "--demo-dir", "{missing}"], ["--demo-dir", "no such folder"]),
    (["--checkpoint", "{out}", "--demo-dir", "{empty}"], ["--demo-dir", "no cloud.npy"]),
    (["--checkpoint", "{out}", "--task", "open_bottle", "--camera-size", "0x0"], ["--camera-size: expected WxH"]),
])
def test_evaluate_refuses(argv, msgs, ckpts, capsys):
    argv = [x.format(**ckpts) for x in argv] + ["--out", str(ckpts["empty"].parent / "e.json")]
    err = refused(evaluate.main, argv, capsys)
    assert "Traceback" not in err
    for m in msgs:
        assert m in err, (m, err)


def test_finetune_video_without_gl_is_refused_before_any_trial(monkeypatch, capsys, tmp_path):
    """As rollout.py: without an OpenGL backend --video is an argument error at parse time, not
    a "video skipped" note after every trial has run."""
    import screwjax.render as render
    monkeypatch.setattr(render, "gl_available", lambda: (False, "no display and no MUJOCO_GL backend"))
    err = refused(finetune.parse, ["--video", "--out", str(tmp_path / "ft")], capsys, code=2)
    assert "--video: no display and no MUJOCO_GL backend" in err
