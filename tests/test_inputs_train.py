"""Bad input to scripts/train.py and scripts/self_improve.py: a clear argument error (exit 2,
the flag or file named, what is accepted) before any import of the nets or any compile, and a
diverging loss as a one-line exit, never a traceback from deep inside numpy/JAX/orbax."""
from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from scripts_util import load_script, refused

train = load_script("train")
si = load_script("self_improve")

# Tiny settings, so that a run that is wrongly accepted stays short.
TINY = ["--steps", "1", "--steps-per-call", "1", "--save-every", "1", "--width-scale", "0.1", "--points", "64",
        "--batch", "2", "--no-progress"]
GOOD_ACTION = dict(kind="revolute", s_hat=[0.0, 0.0, 2.0], q=[0.5, 0.0, 0.8], g_l=[0.5, 0.0, 0.9], g_r=[0.5, 0.0, 0.8])


def _cloud(n=200, seed=0):
    rng = np.random.default_rng(seed)
    return (np.array([0.5, 0.0, 0.85]) + rng.uniform(-0.04, 0.04, (n, 3))).astype(np.float32)


def _demo(tmp_path, cloud=None, action=None, name="demo"):
    d = tmp_path / name
    d.mkdir()
    if cloud is not False:
        np.save(d / "cloud.npy", _cloud() if cloud is None else cloud)
    if action is not False:
        (d / "screw_action.json").write_text(action if isinstance(action, str)
                                             else json.dumps(GOOD_ACTION if action is None else action))
    return d


def _refused(main, argv, capsys) -> str:
    return refused(main, argv, capsys, code=2)  # argparse's usage status, nothing else


def _train_refuses(argv, tmp_path, capsys) -> str:
    return _refused(train.main, TINY + argv + ["--out", str(tmp_path / "out")], capsys)  # argv's flags win


def test_demo_dir_missing_folder_or_files(tmp_path, capsys):
    for extra in ([], ["--nets", "regression"]):
        err = _train_refuses(["--demo-dir", str(tmp_path / "nonexistent")] + extra, tmp_path, capsys)
        assert f"--demo-dir {tmp_path / 'nonexistent'}: no such folder" in err
        assert "cloud.npy and screw_action.json" in err and "extract_demo.py" in err
    err = _train_refuses(["--demo-dir", str(_demo(tmp_path, action=False))], tmp_path, capsys)
    assert "no screw_action.json in it" in err
    err = _train_refuses(["--demo-dir", str(_demo(tmp_path, cloud=False, action=False, name="empty"))], tmp_path, capsys)
    assert "no cloud.npy or screw_action.json in it" in err


def _write_bad_cloud(d, how):
    path = d / "cloud.npy"
    if isinstance(how, np.ndarray):
        np.save(path, how)
    elif how == "pickle":
        path.write_bytes(pickle.dumps(_cloud()))
    elif how == "object":
        np.save(path, np.array([_cloud(3), _cloud(5)], dtype=object), allow_pickle=True)
    elif how == "empty file":
        path.write_bytes(b"")
    elif how == "text":
        path.write_text("1 2 3\n4 5 6\n")
    elif how == "npz":
        with open(path, "wb") as f:
            np.savez(f, cloud=_cloud())


@pytest.mark.parametrize("how, msg", [
    (_cloud()[:, :2], "has shape (200, 2)"),
    (_cloud()[:, 0], "has shape (200,)"),
    (np.ones((200, 4), np.float32), "has shape (200, 4)"),
    (np.zeros((0, 3), np.float32), "has shape (0, 3)"),
    (np.array([["a", "b", "c"]] * 100), "holds <U1 values"),
    (np.ones((100, 3), bool), "holds bool values"),
    (np.where(np.arange(600).reshape(200, 3) == 7, np.nan, _cloud()), "1 of 200 points hold NaN/inf"),
    # Finite in float64, inf in the float32 the nets read (was a traceback from make_pool).
    (np.where(np.arange(600).reshape(200, 3) == 7, 1e39, _cloud().astype(np.float64)), "1 of 200 points hold NaN/inf (or values past"),
    ("pickle", "cannot read it as a .npy array"),
    ("object", "cannot read it as a .npy array"),
    ("empty file", "cannot read it as a .npy array"),
    ("text", "cannot read it as a .npy array"),
    ("npz", "is an .npz archive"),
])
def test_demo_dir_bad_cloud(how, msg, tmp_path, capsys):
    d = _demo(tmp_path, cloud=False)
    _write_bad_cloud(d, how)
    err = _train_refuses(["--demo-dir", str(d)], tmp_path, capsys)
    assert f"--demo-dir {d}: {d / 'cloud.npy'}: " in err and msg in err
    assert "expected one (N, 3) array of finite float points" in err


def _with(**kw):
    a = dict(GOOD_ACTION, **kw)
    return {k: v for k, v in a.items() if v != "DROP"}


@pytest.mark.parametrize("action, msg", [
    ("{not json", "not valid JSON"),
    ("", "not valid JSON"),
    ("[1, 2, 3]", "holds a JSON list"),
    ('"revolute"', "holds a JSON str"),
    (_with(kind="DROP", q="DROP"), "lacks the keys kind, q"),
    (_with(kind="spiral"), "kind 'spiral' is not one of prismatic, revolute, revolute3d"),
    (_with(kind=1), "kind 1 is not one of"),
    (_with(g_l=[0.5, 0.0]), "g_l must be a list of 3 finite numbers (metres, robot base frame) or null, got [0.5, 0.0]"),
    (_with(g_r="left"), "g_r must be a list of 3 finite numbers"),
    (_with(s_hat=[0, 0, 1, 0]), "s_hat must be a list of 3 finite numbers"),
    (_with(s_hat=["0", "0", "1"]), "s_hat must be a list of 3 finite numbers"),
    (_with(s_hat=[True, False, False]), "s_hat must be a list of 3 finite numbers"),
    (_with(q=[0.5, 0.0, float("nan")]), "q must be a list of 3 finite numbers"),  # json writes NaN
    (_with(q=[0.5, float("inf"), 0.0]), "q must be a list of 3 finite numbers"),
    (_with(q=[1e300, 0.0, 0.0]), "q must be a list of 3 finite numbers"),  # inf in float32
    (_with(q=None), "q must be a list of 3 finite numbers (metres, robot base frame), got None"),
    (_with(s_hat=[0.0, 0.0, 0.0]), "s_hat [0.0, 0.0, 0.0] has zero length"),
])
def test_demo_dir_bad_screw_action(action, msg, tmp_path, capsys):
    d = _demo(tmp_path, action=action)
    err = _train_refuses(["--demo-dir", str(d)], tmp_path, capsys)
    assert f"--demo-dir {d}: {d / 'screw_action.json'}: " in err and msg in err


def test_demo_dir_too_few_points_or_no_contacts(tmp_path, capsys):
    d = _demo(tmp_path)
    err = _train_refuses(["--demo-dir", str(d), "--points", "500"], tmp_path, capsys)
    assert "--points 500: the cloud of --demo-dir" in err and "holds only 200 points" in err
    far = _demo(tmp_path, action=_with(g_l=[9.0, 9.0, 9.0], g_r=None), name="far")
    err = _train_refuses(["--demo-dir", str(far)], tmp_path, capsys)
    assert "--nets segmentation: no point of" in err and "--nets regression" in err


def test_load_demo_dir_reads_a_good_demo(tmp_path):
    ex, kind = train.load_demo_dir(str(_demo(tmp_path)), 0.03)
    assert kind == "revolute" and ex.cloud.shape == (200, 3) and ex.cloud.dtype == np.float32
    np.testing.assert_allclose(ex.s_hat, [0, 0, 1])  # the direction, normalised
    assert set(np.unique(ex.labels)) <= {0, 1, 2} and np.any(ex.labels > 0)
    ex, _ = train.load_demo_dir(str(_demo(tmp_path, action=_with(g_l=None, g_r="DROP"), name="nograsp")))
    assert ex.g_l is None and ex.g_r is None and not np.any(ex.labels)
    with pytest.raises(ValueError, match="kind 'spiral' is not one of"):
        train.load_demo_dir(str(_demo(tmp_path, action=_with(kind="spiral"), name="spiral")))


@pytest.mark.parametrize("size", ["0x0", "-5x5", "100000x100000", "abc", "160", "160x160x3", "4097x10", "1.5x2"])
def test_camera_size_refused_at_parse_time(size, tmp_path, capsys):
    want = f"--camera-size: expected WxH with width and height integers 1..4096 (e.g. 160x160), got {size!r}"
    for src in (["--task", "open_bottle"], ["--synthetic", "bottle"]):
        assert want in _train_refuses(src + [f"--camera-size={size}"], tmp_path, capsys)
    assert want in _refused(si.parse, [f"--camera-size={size}", "--out", str(tmp_path / "si")], capsys)
    # evaluate.py builds its camera through train.camera_config: a one-line exit there, too
    import argparse
    with pytest.raises(SystemExit, match="--camera-size: expected WxH"):
        train.camera_config(argparse.Namespace(camera_size=size, points=64, grasp_radius=0.03, depth_noise=0.0,
                                               mask_bleed=0))


def test_camera_size_accepts_bounds():
    from screwjax.camera import CameraConfig, parse_size
    assert parse_size("1x4096") == (1, 4096) and parse_size(" 48X40 ") == (48, 40)
    with pytest.raises(ValueError, match="1..4096 pixels a side"):
        CameraConfig(width=5000, height=10)


@pytest.mark.parametrize("nets, msg", [
    (",", "--nets: give at least one net, comma-separated; accepted: regression, segmentation, got ','"),
    ("", "--nets: give at least one net"),
    ("regression,foo", "--nets: unknown net 'foo'; accepted: regression, segmentation"),
])
def test_nets_list_refused(nets, msg, tmp_path, capsys):
    assert msg in _train_refuses(["--synthetic", "bottle", "--nets", nets], tmp_path, capsys)


@pytest.mark.parametrize("argv, msg", [
    (["--synthetic", "bottle", "--task", "nope"], "give one data source, not --task and --synthetic"),
    (["--task", "open_bottle", "--demo-dir", "d"], "give one data source, not --task and --demo-dir"),
    (["--pretrain", "--task", "nope"], "--pretrain trains the encoder on its own shapes (--pretrain-data) "
                                       "and takes no data source; drop --task"),
    (["--pretrain", "--synthetic", "bottle"], "takes no data source; drop --synthetic"),
    ([], "give a data source: --task NAME, --synthetic bottle or --demo-dir DIR (or --pretrain)"),
    (["--task", "nope"], "--task: unknown task 'nope'; accepted: open_bottle"),
])
def test_data_sources_refused(argv, msg, tmp_path, capsys):
    assert msg in _train_refuses(argv, tmp_path, capsys)


class _DivergingTrainer:
    """Stands in for learn.Trainer: no compile; train() fails as a NaN loss does."""

    def __init__(self, *a, **k):
        self.history = []

    def init_state(self):
        import types
        return types.SimpleNamespace(step=0)

    def train(self, *a, **k):
        raise FloatingPointError("training loss became NaN/inf at step 1; lower the learning rate or check "
                                 "the input clouds")


def test_diverging_loss_exits_with_the_message(tmp_path, monkeypatch, capsys):
    from screwjax import learn
    monkeypatch.setattr(learn, "Trainer", _DivergingTrainer)
    monkeypatch.setattr(learn, "make_pool", lambda *a, **k: None)
    with pytest.raises(SystemExit) as e:
        train.main(["--synthetic", "bottle", "--nets", "regression", "--lr", "5"] + TINY
                   + ["--out", str(tmp_path / "t")])
    assert e.value.code == ("regression: training loss became NaN/inf at step 1; lower the learning rate or "
                            "check the input clouds (--lr 5)")
    a = si.parse(["--lr", "5", "--out", str(tmp_path / "si")])
    with pytest.raises(SystemExit, match=r"training M1: training loss became NaN/inf .* \(--lr 5\)"):
        si.train_model([None], a, str(tmp_path / "si" / "M1"), train.camera_config(a), 0)


def test_grasp_radius_reaches_the_synthetic_bottle():
    """--grasp-radius sets how far from g_l / g_r a point counts as a contact, for every data
    source: with --synthetic bottle train.py and evaluate.py once kept the 3 cm default."""
    from types import SimpleNamespace
    ev = load_script("evaluate")
    counts = {}
    for r in (0.01, 0.05):
        a = SimpleNamespace(synthetic="bottle", task=None, demo_dir=None, points=512, seed=0, grasp_radius=r,
                            poses=1)
        (ex,), _ = train.load_training_example(a)
        inst, _ = ev.test_instances(a)
        counts[r] = (int((ex.labels > 0).sum()), int((next(iter(inst.values()))[0].labels > 0).sum()))
    assert counts[0.01][0] < counts[0.05][0] and counts[0.01][1] < counts[0.05][1]


def test_evaluate_summary_line_with_an_undefined_iou():
    """A hand whose class is in neither the prediction nor the truth has no IoU (None in
    eval.json): the summary prints n/a for it (it once raised formatting None)."""
    ev = load_script("evaluate")
    v = dict(axis_error_deg=1.234, axis_error_cm=0.5, offset_cm=0.25,
             contacts=dict(iou_left=None, iou_right=0.75), no_tta=dict(axis_error_deg=2.0, axis_error_cm=1.0))
    line = ev.instance_line("unseen 1", v)
    assert "IoU L/R n/a / 0.75" in line and "1.23 deg" in line and "(no tta: 2.00 deg 1.00 cm)" in line
    plain = {k: v[k] for k in ("axis_error_deg", "axis_error_cm", "offset_cm")}
    assert "IoU" not in ev.instance_line("unseen 1", plain)
