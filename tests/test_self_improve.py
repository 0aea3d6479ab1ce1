"""``scripts/self_improve.py`` (Table II loop) end to end on the CPU with a tiny net, 2 training
steps and a 1 x 2 CEM budget: the stages, the table, the bookkeeping of added data and a
pretrained encoder reaching every model. The untrained predictor fails every stage, so this
checks the loop's plumbing, not its success."""
from __future__ import annotations

import json

import pytest

from scripts_util import load_script, refused

si = load_script("self_improve")


@pytest.fixture(scope="module")
def pretrained(tmp_path_factory):
    """A 2-step primitives classifier at width 0.1: an encoder for the tiny loop's nets."""
    out = tmp_path_factory.mktemp("pre")
    assert load_script("train").main(["--pretrain", "--steps", "2", "--width-scale", "0.1", "--points", "64",
                                      "--batch", "2", "--steps-per-call", "2", "--save-every", "2",
                                      "--no-progress", "--out", str(out)]) == 0
    return str(out / "classification")


def _encoder_params(directory):
    from flax import nnx

    from screwjax import learn
    tr, st = learn.load_trained(directory)
    return nnx.state(tr.model(st).encoder, nnx.Param)  # BatchNorm statistics move even when frozen


def test_tiny_loop_writes_the_table(tmp_path, capsys, pretrained):
    out = tmp_path / "si"
    # With a frozen pretrained encoder every model's encoder must be the classifier's, exactly.
    assert si.main(["--task", "insert_roll", "--steps", "2", "--width-scale", "0.1", "--points", "64",
                    "--batch", "2", "--steps-per-call", "2", "--population", "2", "--epochs", "1",
                    "--elites", "1", "--camera-size", "48x48", "--pretrained", pretrained,
                    "--encoder-lr-scale", "0", "--out", str(out)]) == 0
    res = json.loads((out / "self_improve.json").read_text())
    from screwjax.predict import DEFAULT_TTA
    assert res["config"]["tta"] == DEFAULT_TTA > 1  # --tta left unset: the library's default
    stages = [(s["stage"], s["model"], s["instance"]) for s in res["stages"]]
    assert stages == [("same object", "M1", 0), ("same object", "M2", 0), ("new object", "M2", 1),
                      ("new object", "M3", 1)]
    for s in res["stages"]:
        assert s["episodes"] <= 2 and s["epochs"] <= 1 and len(s["history"]) >= 1
        assert s["final_axis"]["kind"] == "prismatic"
    assert set(res["table"]) == {"same object M1", "same object M2", "new object M2", "new object M3"}
    # A model is trained on the demo plus every successful action before it.
    m = res["models"]
    assert m["M1"]["examples"] == 1
    assert m["M2"]["examples"] == 1 + int(res["data_added"]["M2"]) == 1 + int(res["stages"][0]["success"])
    assert m["M3"]["examples"] == m["M2"]["examples"] + int(res["data_added"]["M3"])
    assert res["demo"]["label_kind"] == "prismatic"
    assert "Table II (simulation, insert_roll)" in capsys.readouterr().out
    import jax
    import numpy as np
    want = jax.tree.leaves(_encoder_params(pretrained))
    for name in ("M1", "M2", "M3"):
        assert m[name]["pretrained"] == pretrained
        got = jax.tree.leaves(_encoder_params(f"{m[name]['checkpoint']}/regression"))
        assert len(got) == len(want) > 0 and all(np.array_equal(g, w) for g, w in zip(got, want))
    # benchmarks/table2_pairs.py reads the arm from the config and charges a failed stage its budget
    t2 = load_script("table2_pairs", "benchmarks")
    text = t2.table(t2.load([str(out / "self_improve.json")]))
    ok = [s["success"] for s in res["stages"]]
    spent = sum(s["episodes"] if s["success"] else 2 for s in res["stages"])  # budget 1 x 2
    assert f"pretrained: {sum(ok)} of 4 stages succeed, {spent} episodes" in text
    assert "| insert_roll | 0 (" in text and "scratch:" not in text


def test_pretrained_encoder_is_checked_before_any_run(tmp_path, capsys, pretrained):
    for args, msg in ((["--pretrained", str(tmp_path / "none")], f"--pretrained {tmp_path / 'none'}: no checkpoint"),
                      (["--pretrained", pretrained], "has a different architecture"),  # width 0.1, not 0.25
                      (["--encoder-lr-scale", "0.1"], "--encoder-lr-scale needs --pretrained")):
        assert msg in refused(si.main, args + ["--out", str(tmp_path / "x")], capsys)
    assert not (tmp_path / "x").exists()  # refused in parse, before the demo or any compile


@pytest.mark.parametrize("args, msg", [
    (["--new-instance", "0"], "--new-instance must be >= 1"),
    (["--tta", "0"], "argument --tta: must be an integer in 1..1024"),
    (["--task", "stir"], "invalid choice: 'stir'"),
])
def test_bad_arguments(args, msg, tmp_path, capsys):
    assert msg in refused(si.main, args + ["--out", str(tmp_path / "x")], capsys)
