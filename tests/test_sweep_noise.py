"""Smoke test of scripts/sweep_noise.py on a tiny size: files, JSON shape, sane numbers."""
from __future__ import annotations

import json

import pytest

from scripts_util import load_script


@pytest.fixture(scope="module")
def sweep():
    return load_script("sweep_noise")


def test_sweep_tiny(sweep, tmp_path, capsys):
    sweep.main(["--out", str(tmp_path), "--trajectories", "2", "--seed", "1", "--no-progress"])
    printed = capsys.readouterr().out
    assert "paper pub" in printed and "type accuracy" in printed
    out = json.loads((tmp_path / "sweep_noise.json").read_text())
    assert (tmp_path / "sweep_noise.png").stat().st_size > 1000
    assert out["config"]["trajectories"] == 2 and len(out["levels"]) == 5
    assert out["kinds"] == ["prismatic", "revolute", "revolute3d"]
    assert set(out["results"]) == {"prismatic", "revolute", "revolute3d"}
    rev = out["results"]["revolute"]
    for name in ("ours", "paper_method", "paper_method_aligned"):
        for metric in ("angle_deg", "distance_cm"):
            assert len(rev[name][metric]["mean"]) == 5 and len(rev[name][metric]["std"]) == 5
    assert out["results"]["prismatic"]["ours"]["distance_cm"] is None
    for res in out["results"].values():
        assert len(res["type_accuracy"]) == 5 and all(0 <= a <= 1 for a in res["type_accuracy"])
        assert all(sum(c) == 2 for c in res["type_counts"])
    # noise-driven numbers: the level-1 revolute angle error is small but not exactly 0
    assert 0 < rev["ours"]["angle_deg"]["mean"][0] < 5
    assert set(out["acceptance"]["checks"]) >= {"angle <= 0.5 x published", "distance <= published"}
    assert out["runtime_s"] > 0


def test_sweep_rejects_bad_args(sweep, tmp_path):
    with pytest.raises(SystemExit):
        sweep.main(["--out", str(tmp_path), "--trajectories", "0"])
