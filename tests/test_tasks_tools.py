"""Tool tasks ``stir`` and ``cut``: one C-engine batch per task (true action at 3 novel
poses and perturbed axes), checking that the physics separates right from wrong.

Perturbations are given in the object frame and mapped to the world at each pose:
a tilt of ``s_hat`` about a horizontal axis, a shift of ``q`` (stir) or of the right grasp
point (cut: a translation does not depend on its line's position, so ``q`` is tested only
to be a no-op). Measured tables: module docstrings and /tmp/tasks_b_check.py.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from screwjax import execute as ex
from screwjax.episode import FAILURES
from screwjax.screw import ScrewAction
from tasks import get_task

K = 20


def _batch(task, cases, seed):
    rng = np.random.default_rng(seed)
    poses = [task.sample_pose(rng) for _ in cases]
    rows = []
    for (name, kw), pose in zip(cases, poses):
        a = task.true_action(pose)
        Rz = pose.matrix()[:3, :3]
        s, q, gr = (np.asarray(x, float) for x in (a.s_hat, a.q, a.g_r))
        if "tilt" in kw:
            deg, axis = kw["tilt"]
            s = Rotation.from_rotvec(np.deg2rad(deg) * (Rz @ np.asarray(axis, float))).apply(s)
        if "q" in kw:
            q = q + Rz @ np.asarray(kw["q"], float)
        if "grasp" in kw:
            gr = gr + Rz @ np.asarray(kw["grasp"], float)
        rows.append((np.asarray(a.g_l), gr, s, q))
    f = lambda i: jnp.asarray(np.stack([r[i] for r in rows]), jnp.float32)
    A = ScrewAction(g_l=f(0), g_r=f(1), s_hat=f(2), q=f(3), kind=task.kind)
    sig = ex.execute(task, A, poses, backend="c", validate=False)
    recs = ex.signals_to_records(sig)
    return {name: [r for (n, _), r in zip(cases, recs) if n == name] for name, _ in cases}


@pytest.fixture(scope="module")
def stir():
    task = get_task("stir")
    cases = [("true", {})] * 3 + [
        ("tilt25", dict(tilt=(25, (0, 1, 0)))), ("tilt5", dict(tilt=(5, (0, 1, 0)))),
        ("shift4", dict(q=(0, 0.04, 0))), ("shift1", dict(q=(0, 0.01, 0))),
        ("shift4x", dict(q=(0.04, 0, 0))), ("shift1x", dict(q=(0.01, 0, 0))),
    ]
    return _batch(task, cases, seed=11)


@pytest.fixture(scope="module")
def cut():
    task = get_task("cut")
    cases = [("true", {})] * 3 + [
        ("tilt25", dict(tilt=(25, (1, 0, 0)))), ("tilt5", dict(tilt=(5, (1, 0, 0)))),
        ("grasp4", dict(grasp=(0.04, 0, 0))), ("qshift1", dict(q=(0, 0.01, 0))),
    ]
    return _batch(task, cases, seed=12)


def _check_true(recs):
    for r in recs:
        assert r["success"], r
        assert r["failure"] == "none" and r["waypoints_completed"] == K, r


def test_stir_true_action_succeeds_at_novel_poses(stir):
    _check_true(stir["true"])


def test_stir_wrong_axes_fail_and_slightly_wrong_in_between(stir):
    for bad, slight in (("tilt25", "tilt5"), ("shift4", "shift1"), ("shift4x", "shift1x")):
        b, s = stir[bad][0], stir[slight][0]
        assert not b["success"] and b["failure"] in ("high_force", "grasp_lost", "low_force"), b
        assert b["waypoints_completed"] < s["waypoints_completed"] < K, (bad, b, s)
        assert s["failure"] != "none", s


def test_cut_true_action_succeeds_at_novel_poses(cut):
    _check_true(cut["true"])


def test_cut_wrong_axis_and_grasp_fail_slight_tilt_in_between(cut):
    b, s = cut["tilt25"][0], cut["tilt5"][0]
    assert b["failure"] == "high_force" and not b["success"], b
    assert b["waypoints_completed"] < s["waypoints_completed"] < K, (b, s)
    g = cut["grasp4"][0]
    assert g["failure"] == "grasp_lost" and not g["success"], g
    # A translation does not depend on where its line is: shifting q changes nothing.
    q = cut["qshift1"][0]
    assert q["success"] and q["failure"] == "none" and q["waypoints_completed"] == K, q


def test_failure_names_known(stir, cut):
    for d in (stir, cut):
        for recs in d.values():
            assert all(r["failure"] in FAILURES for r in recs)
