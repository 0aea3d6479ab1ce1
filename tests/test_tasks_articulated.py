"""close_laptop, insert_roll, close_zipper: the true screw action succeeds at novel poses,
a badly wrong axis fails with a sensed failure, a slightly wrong one gets strictly further
than the bad one but not to the end (so CEM has a gradient). One C-engine batch per task."""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from screwjax import execute as ex
from screwjax.episode import FAILURES
from screwjax.screw import ScrewAction
from tasks import get_task


def _perp(s, which):
    """Unit axis perpendicular to s: 0 = horizontal (s x z), 1 = s x that."""
    s = s / np.linalg.norm(s)
    u1 = np.cross(s, [0.0, 0.0, 1.0])
    u1 /= np.linalg.norm(u1)
    return u1 if which == 0 else np.cross(s, u1)


def _run(name, perturbations):
    """perturbations: label -> (kind, magnitude (deg or m), perpendicular axis, sign)."""
    task = get_task(name)
    rng = np.random.default_rng(1)
    poses = [task.sample_pose(rng) for _ in range(3)]
    labels, ps, rows = [], [], []
    for i, p in enumerate(poses):
        labels.append(f"true{i}"); ps.append(p); rows.append((p, None))
    for lab, pert in perturbations.items():
        labels.append(lab); ps.append(poses[0]); rows.append((poses[0], pert))
    acts = []
    for p, pert in rows:
        a = task.true_action(p)
        s, q = np.asarray(a.s_hat, float), np.asarray(a.q, float)
        if pert is not None:
            kind, mag, which, sign = pert
            u = sign * _perp(s, which)
            if kind == "rot":
                s = Rotation.from_rotvec(np.deg2rad(mag) * u).apply(s)
            else:
                q = q + mag * u
        acts.append((a.g_l, a.g_r, s, q))
    f = lambda j: jnp.asarray(np.stack([np.asarray(x[j]) for x in acts]), jnp.float32)
    A = ScrewAction(g_l=f(0), g_r=f(1), s_hat=f(2), q=f(3), kind=task.kind)
    recs = ex.signals_to_records(ex.execute(task, A, ps, backend="c"))
    return dict(zip(labels, recs))


def _check(r, bad, slight, same_as_true=()):
    K = 20
    for i in range(3):
        t = r[f"true{i}"]
        assert t["failure"] == "none" and t["waypoints_completed"] == K and t["success"], t
    for b, s in zip(bad, slight):
        rb, rs = r[b], r[s]
        assert rb["failure"] in ("high_force", "grasp_lost") and not rb["success"], (b, rb)
        assert rs["failure"] in ("high_force", "grasp_lost"), (s, rs)
        assert rb["waypoints_completed"] < rs["waypoints_completed"] < K, (b, rb, s, rs)
    for lab in same_as_true:  # prismatic: a shifted line is the same translation
        assert r[lab]["failure"] == "none" and r[lab]["waypoints_completed"] == K, (lab, r[lab])


@pytest.fixture(scope="module")
def laptop():
    return _run("close_laptop", {"rot25": ("rot", 25, 0, -1), "rot5": ("rot", 5, 0, -1),
                                 "sh4": ("shift", 0.04, 0, -1), "sh1": ("shift", 0.01, 0, -1)})


@pytest.fixture(scope="module")
def roll():
    return _run("insert_roll", {"rot25": ("rot", 25, 0, 1), "rot5": ("rot", 5, 0, 1),
                                "rot25h": ("rot", 25, 1, 1), "rot5h": ("rot", 5, 1, 1),
                                "sh4": ("shift", 0.04, 0, 1)})


@pytest.fixture(scope="module")
def zipper():
    return _run("close_zipper", {"rot25": ("rot", 25, 1, 1), "rot5": ("rot", 5, 1, 1),
                                 "rot25v": ("rot", 25, 0, -1), "rot5v": ("rot", 5, 0, -1),
                                 "sh4": ("shift", 0.04, 0, 1)})


def test_close_laptop(laptop):
    _check(laptop, bad=("rot25", "sh4"), slight=("rot5", "sh1"))


def test_insert_roll(roll):
    _check(roll, bad=("rot25", "rot25h"), slight=("rot5", "rot5h"), same_as_true=("sh4",))


def test_close_zipper(zipper):
    _check(zipper, bad=("rot25", "rot25v"), slight=("rot5", "rot5v"), same_as_true=("sh4",))


@pytest.mark.parametrize("name", ["close_laptop", "insert_roll", "close_zipper"])
def test_task_interface(name):
    task = get_task(name)
    assert len(task.instances) >= 3 and task.kind in ("revolute", "prismatic")
    for i in range(len(task.instances)):
        m = task.model(i)
        assert m.body("obj_base").mocapid[0] >= 0
        R_l, R_r = task.grasp_rotations_local(task.params(i))
        for R in (R_l, R_r):
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
            assert np.linalg.det(R) == pytest.approx(1.0)
        obj = jnp.zeros((2, len(task.obj_sensors)))
        assert not bool(np.any(np.asarray(task.success(obj, task.params(i)))))
    th = task.thresholds
    assert 0 < th.low_force < th.high_force
    assert FAILURES[0] == "none"
