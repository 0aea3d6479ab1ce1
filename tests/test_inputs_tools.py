"""Bad input to the tools (sweep, ablate, extract_demo, the benchmarks and their table
readers): each is refused with argparse's exit status 2 and a message naming the flag or
file, what is wrong and what is accepted, before any compile."""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from PIL import Image

from scripts_util import ROOT, load_script, refused

sys.path.insert(0, str(ROOT / "benchmarks"))


def _refused(main, argv, capsys) -> str:
    return refused(main, argv, capsys, code=2)  # argparse's usage status, nothing else


# ------------------------------------------------------------------ sweep.py: malformed cell files

@pytest.mark.parametrize("body, why", [
    ("{not json", "not valid JSON"),
    ("[1, 2]", "a JSON list"),
    ('{"settings": {}, "task": "open_bottle"}', "lacks noise_level"),
])
@pytest.mark.parametrize("summarize", [True, False])
def test_sweep_refuses_a_bad_cell_file(body, why, summarize, tmp_path, capsys):
    sweep = load_script("sweep")
    (tmp_path / "cells").mkdir()
    (tmp_path / "cells" / "open_bottle__L1__s0__P5.json").write_text(body)
    argv = ["--noise-levels", "1", "--out", str(tmp_path), "--no-progress"] + (["--summarize-only"] if summarize else [])
    err = _refused(sweep.main, argv, capsys)
    assert "cells/open_bottle__L1__s0__P5.json is not a valid cell file (" in err and why in err
    assert ("rerun without --summarize-only" if summarize else "rerun with --force") in err


def test_sweep_summarize_only_names_the_settings_of_cells_from_elsewhere(tmp_path, capsys):
    """Cells copied back from a GPU machine (backend mjx) summarized on a CPU, where --backend
    auto is c: the message gives the flag to pass, not --force, which --summarize-only refuses."""
    sweep = load_script("sweep")
    _, a = sweep.parse(["--noise-levels", "1", "--out", str(tmp_path)])
    cell = dict(settings=dict(sweep.settings_of(a, "mjx", 5)), task="open_bottle", noise_level=1, seed=0,
                population=5, success=True, episodes=3, epochs=0, init_axis_error_deg=2.0, axis_error_deg=1.0,
                axis_error_cm=0.1)
    (tmp_path / "cells").mkdir()
    (tmp_path / "cells" / "open_bottle__L1__s0__P5.json").write_text(json.dumps(cell))
    argv = ["--noise-levels", "1", "--out", str(tmp_path), "--no-progress", "--backend", "c"]
    err = _refused(sweep.main, argv + ["--summarize-only"], capsys)
    assert "backend: 'mjx' there, 'c' now" in err and "pass the flags they were written with (--backend mjx)" in err
    assert "--force" not in err.splitlines()[-1]  # (the usage line above it lists every flag)
    assert "use another --out or --force" in _refused(sweep.main, argv, capsys)


def test_sweep_refuses_a_file_where_its_cells_folder_goes(tmp_path, capsys):
    """Found only when the first cell was written: a FileExistsError after the cell's run."""
    (tmp_path / "cells").write_text("x")
    err = _refused(load_script("sweep").parse, ["--noise-levels", "1", "--out", str(tmp_path)], capsys)
    assert f"--out: {tmp_path / 'cells'} is a file; the sweep writes its cells into that folder" in err


# ------------------------------------------------------------------ ablate.py

@pytest.mark.parametrize("argv, msg", [
    (["--tables", ","], "--tables: give at least one table, got ','; accepted: III, IV"),
    (["--tables", ""], "--tables: give at least one table, got ''; accepted: III, IV"),
    (["--population", "2"], "--population 2 is smaller than the paper budget's 3 elites; also give --elites "
                            "between 1 and 2"),
    (["--budget", "paper", "--population", "64"], "--budget paper is 5 epochs x 5 episodes, 3 elites; it cannot "
                                                  "be combined with --population"),
    (["--population", "2", "--elites", "3"], "--elites must be between 1 and --population (2), got 3"),
    # cut is in neither table: it was recorded in ablate.json's config and silently never run.
    (["--tables", "IV", "--tasks", "open_bottle,cut"], "--tasks: cut is used by no table of --tables IV (III: "),
    (["--tables", "III", "--tasks", "stir"], "--tasks: stir is used by no table of --tables III"),
])
def test_ablate_bad_arguments(argv, msg, tmp_path, capsys):
    ablate = load_script("ablate")
    assert msg in _refused(ablate.parse, argv + ["--out", str(tmp_path)], capsys)


def test_ablate_records_an_overridden_budget(tmp_path):
    ablate = load_script("ablate")
    _, a = ablate.parse(["--population", "64", "--out", str(tmp_path)])
    c = ablate._config(a, ablate.cem_config(a), 0.0, "c")
    assert (c["budget"], c["population"], c["epochs"], c["elites"]) == ("custom", 64, 5, 3)
    assert c["cem"]["population"] == 64 and c["cem"]["elites"] == 3
    _, a = ablate.parse(["--out", str(tmp_path)])
    assert ablate._config(a, ablate.cem_config(a), 0.0, "c")["budget"] == "paper"
    _, a = ablate.parse(["--budget", "batched", "--out", str(tmp_path)])
    assert ablate.cem_config(a).population == 256 and ablate.cem_config(a).elites == 26


# ------------------------------------------------------------------ extract_demo.py: recordings

CAM = {"camera_to_base": np.eye(4).tolist(), "intrinsics": {"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0}}


def _rec(root, cam=CAM):
    (root / "color").mkdir(parents=True)
    (root / "depth").mkdir()
    for i in range(3):
        Image.fromarray(np.zeros((48, 64, 3), np.uint8)).save(root / "color" / f"{i:04d}.jpg")
        Image.fromarray(np.full((48, 64), 800, np.uint16)).save(root / "depth" / f"{i:04d}.png")
    (root / "camera.json").write_text(cam if isinstance(cam, str) else json.dumps(cam))
    return root


def _cam(**intr):
    return {"camera_to_base": np.eye(4).tolist(), "intrinsics": {**CAM["intrinsics"], **intr}}


@pytest.mark.parametrize("cam, msg", [
    ({"camera_to_base": {"a": 1}, "intrinsics": CAM["intrinsics"]}, "camera_to_base must be a 4x4 matrix"),
    ({"camera_to_base": [[1, 0, 0, 0], [0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "intrinsics": CAM["intrinsics"]},
     "camera_to_base must be a 4x4 matrix"),
    ({"camera_to_base": [["a"] * 4] * 4, "intrinsics": CAM["intrinsics"]}, "camera_to_base must be a 4x4 matrix"),
    ({"camera_to_base": np.eye(4).tolist(), "intrinsics": 5}, "intrinsics must be an object"),
    ('{"camera_to_base": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]], "intrinsics": '
     '{"fx": 1' + "0" * 400 + ', "fy": 50, "cx": 32, "cy": 24}}', "intrinsics.fx must be a finite number > 0"),
    (_cam(cx=float("nan")), "intrinsics.cx must be a finite number, got nan"),
    (_cam(fx=float("inf")), "intrinsics.fx must be a finite number > 0, got inf"),
    (_cam(depth_unit_m=float("nan")), "intrinsics.depth_unit_m must be a finite number > 0"),
    (_cam(width=64.5, height=48), "intrinsics.width must be an integer >= 1 (pixels), got 64.5"),
])
def test_extract_demo_refuses_a_bad_camera_json(cam, msg, tmp_path, capsys):
    ex = load_script("extract_demo")
    rec = _rec(tmp_path / "rec", cam)
    err = _refused(ex.main, [str(rec), "--out", str(tmp_path / "out")], capsys)
    assert "camera.json" in err and msg in err


def test_extract_demo_refuses_bad_frames(tmp_path, capsys):
    ex = load_script("extract_demo")
    rec = _rec(tmp_path / "size")
    Image.fromarray(np.zeros((40, 64, 3), np.uint8)).save(rec / "color" / "0002.jpg")
    assert "0002.jpg: colour frame is 64x40 but 0000.jpg is 64x48" in _refused(
        ex.main, [str(rec), "--out", str(tmp_path / "o")], capsys)
    rec = _rec(tmp_path / "corrupt")
    (rec / "color" / "0001.jpg").write_bytes(b"not an image")
    assert "color/0001.jpg: not a readable image" in _refused(ex.main, [str(rec), "--out", str(tmp_path / "o")], capsys)
    rec = _rec(tmp_path / "corruptdepth")
    (rec / "depth" / "0001.png").write_bytes(b"\x89PNG junk")
    assert "depth/0001.png: not a readable image" in _refused(ex.main, [str(rec), "--out", str(tmp_path / "o")], capsys)
    rec = _rec(tmp_path / "eightbit")
    Image.fromarray(np.zeros((48, 64), np.uint8)).save(rec / "depth" / "0001.png")  # mode L
    assert "depth/0001.png: depth must be a 16-bit single-channel PNG, got mode L (8 bits hold" in _refused(
        ex.main, [str(rec), "--out", str(tmp_path / "o")], capsys)
    rec = _rec(tmp_path / "dir")
    (rec / "color" / "0003.jpg").mkdir()
    assert "color/0003.jpg is a folder, not an image" in _refused(
        ex.main, [str(rec), "--out", str(tmp_path / "o")], capsys)


def test_extract_demo_checks_its_outputs(tmp_path, capsys):
    ex = load_script("extract_demo")
    rec = _rec(tmp_path / "rec")
    assert "--out: empty path" in _refused(ex.main, [str(rec), "--out", ""], capsys)
    (tmp_path / "f").write_text("")
    assert "--out: " in _refused(ex.main, [str(rec), "--out", str(tmp_path / "f")], capsys)
    assert "--png: empty file name" in _refused(ex.main, [str(rec), "--out", str(tmp_path / "o"), "--png", ""], capsys)
    (tmp_path / "o" / "pic.png").mkdir(parents=True)
    assert "--png: " in _refused(ex.main, [str(rec), "--out", str(tmp_path / "o"), "--png", "pic.png"], capsys)
    assert "unknown picture format 'xyz'" in _refused(
        ex.main, [str(rec), "--out", str(tmp_path / "o"), "--png", "a.xyz"], capsys)


# ------------------------------------------------------------------ bench_pointnet.py

@pytest.mark.parametrize("argv, msg", [
    (["--steps", "0"], "--steps must be an integer >= 1, got 0"),
    (["--steps", "-5"], "--steps must be an integer >= 1, got -5"),
    (["--steps-per-call", "0"], "--steps-per-call must be an integer >= 1, got 0"),
    (["--points", "0"], "--points must be an integer in [1, 1000000], got 0"),
    (["--batch", "0"], "--batch must be an integer in [1, 65536], got 0"),
    (["--width-scale", "nan"], "--width-scale must be a finite number in (0, 16], got nan"),
    (["--width-scale", "-1"], "--width-scale must be a finite number in (0, 16], got -1.0"),
    (["--quick", "--batch", "0"], "--batch must be an integer in [1, 65536], got 0"),
    (["--batch", str(2 ** 70)], "--batch must be an integer in [1, 65536]"),  # was MLIR's TypeError
    (["--width-scale", "1e30"], "--width-scale must be a finite number in (0, 16]"),
])
def test_bench_pointnet_bad_numbers(argv, msg, tmp_path, capsys):
    bp = load_script("bench_pointnet", "benchmarks")
    assert msg in _refused(bp.main, argv + ["--out", str(tmp_path / "b.json")], capsys)


# ------------------------------------------------------------------ bench_cem.py

@pytest.mark.parametrize("argv, msg", [
    (["--quick", "--populations", "0"], "--populations: expected a comma-separated list of integers >= 1, got '0'"),
    (["--quick", "--epochs", "0"], "--epochs must be >= 1, got 0"),
    (["--skip-mjx", "--c-populations", "none"], "nothing to time"),
    (["--skip-mjx", "--compile-only"], "--skip-mjx and --compile-only contradict each other"),
])
def test_bench_cem_bad_combinations(argv, msg, tmp_path, capsys):
    bc = load_script("bench_cem", "benchmarks")
    assert msg in _refused(bc.main, argv + ["--out", str(tmp_path / "b.json")], capsys)


# ------------------------------------------------------------------ table2_pairs.py, tta_table.py

def _bad_files(tmp_path):
    (tmp_path / "folder").mkdir()
    (tmp_path / "bad.json").write_text("{not json")
    return tmp_path


@pytest.mark.parametrize("name, body, msg", [
    ("missing.json", None, "no such file; expected a self_improve.json written by scripts/self_improve.py"),
    ("folder", None, "is a folder, not a file; expected a self_improve.json"),
    ("bad.json", None, "not valid JSON ("),
    ("nokeys.json", {"config": {"task": "stir"}, "stages": [], "table": {}, "demo": {}},
     "not a self_improve.json written by scripts/self_improve.py (config lacks seed, epochs, population)"),
    ("nan.json", {"config": {"task": "stir", "seed": 0, "epochs": 5, "population": 5}, "stages": [],
                  "table": {}, "demo": {"demo_axis_error_deg": float("nan")}},
     "demo lacks the finite number demo_axis_error_deg"),  # was printed as '(nan deg)', exit 0
])
def test_table2_pairs_bad_files(name, body, msg, tmp_path, capsys):
    t2 = load_script("table2_pairs", "benchmarks")
    _bad_files(tmp_path)
    if body is not None:
        (tmp_path / name).write_text(json.dumps(body))
    err = _refused(t2.main, [str(tmp_path / name)], capsys)
    assert str(tmp_path / name) in err and msg in err


@pytest.mark.parametrize("setup, msg", [
    ("missing", "no such folder; give a folder holding RUN/eval.json files"),
    ("dir", "eval.json: is a folder, not a file; expected an eval.json written by scripts/evaluate.py"),
    ("badjson", "eval.json: not valid JSON ("),
    ("nokeys", "eval.json: lacks per_instance"),
    ("noplain", "per_instance['training object'].no_tta lacks the finite numbers axis_error_deg and axis_error_cm"),
    # A null or NaN error was a TypeError in the table's format, or printed as 'nan deg' (exit 0).
    ("null", "per_instance['training object'] lacks the finite numbers axis_error_deg and axis_error_cm"),
    ("nan", "per_instance['training object'] lacks the finite numbers axis_error_deg and axis_error_cm"),
    ("nanstep", "eval.json: checkpoint_step or label_vs_truth of the wrong type"),  # was printed as 'nan'
])
def test_tta_table_bad_files(setup, msg, tmp_path, capsys):
    tt = load_script("tta_table", "benchmarks")
    root = tmp_path / "runs"
    if setup != "missing":
        (root / "m1_0").mkdir(parents=True)
    f = root / "m1_0" / "eval.json"
    if setup == "dir":
        f.mkdir()
    elif setup == "badjson":
        f.write_text("{bad")
    elif setup == "nokeys":
        f.write_text(json.dumps({"tta": 8}))
    elif setup == "noplain":
        f.write_text(json.dumps({"tta": 8, "per_instance": {"training object": {"axis_error_deg": 1.0,
                                                                              "axis_error_cm": 0.1}}}))
    elif setup == "nanstep":
        f.write_text(json.dumps({"tta": 8, "checkpoint_step": float("nan"), "per_instance": {"training object": {
            "axis_error_deg": 1.0, "axis_error_cm": 0.1, "no_tta": {"axis_error_deg": 1.0, "axis_error_cm": 0.1}}}}))
    elif setup in ("null", "nan"):
        bad = None if setup == "null" else float("nan")
        f.write_text(json.dumps({"tta": 8, "per_instance": {"training object": {
            "axis_error_deg": bad, "axis_error_cm": 0.1, "no_tta": {"axis_error_deg": 1.0, "axis_error_cm": 0.1}}}}))
    assert msg in _refused(tt.main, [str(root)], capsys)


def test_tta_table_shows_no_unseen_instance_as_a_dash(tmp_path, capsys):
    """evaluate.py of one object (--synthetic, --demo-dir) has no unseen instance: was 'nan deg'."""
    row = {"axis_error_deg": 1.5, "axis_error_cm": 0.2, "no_tta": {"axis_error_deg": 2.0, "axis_error_cm": 0.3}}
    (tmp_path / "m1").mkdir()
    (tmp_path / "m1" / "eval.json").write_text(json.dumps({"tta": 8, "checkpoint_step": 4,
                                                           "per_instance": {"training object": row}}))
    assert load_script("tta_table", "benchmarks").main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| m1 | 4 | - | 2.00 deg, 0.30 cm | 1.50 deg, 0.20 cm | - | - |" in out and "nan" not in out
