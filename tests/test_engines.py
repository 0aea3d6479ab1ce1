"""The same episodes in MJX and in MuJoCo C give the same outcome (issue: two engines).

The MJX model compiles in a few minutes on a 2-core CPU, so CI runs two tasks with a
batch of three (true, slightly wrong, badly wrong); all six tasks are marked ``slow``.
Tolerances: same success and failure mode; waypoints within 3 of 20; mean wrench within
30% + 1 N (MJX runs in float32, MuJoCo C in float64; contacts are solved iteratively).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from screwjax.execute import make_plans, rollout_plans, score
from screwjax.screw import ScrewAction
from tasks import TASKS, available_tasks, get_task

CI_TASKS = ("open_bottle", "close_laptop")


def batch(task):
    pose = task.sample_pose(np.random.default_rng(7))
    t = task.true_action(pose)
    x = jnp.asarray(pose.matrix()[:3, 0], jnp.float32)
    n = jnp.cross(t.s_hat, x)
    n = jnp.where(jnp.linalg.norm(n) < 1e-3, jnp.asarray(pose.matrix()[:3, 1], jnp.float32), n)
    n = n / jnp.linalg.norm(n)
    tilt = lambda deg: t.s_hat * np.cos(np.radians(deg)) + jnp.cross(n, t.s_hat) * np.sin(np.radians(deg))
    s = jnp.stack([t.s_hat, tilt(5.0), tilt(25.0)])
    q = jnp.stack([t.q, t.q + 0.01 * n, t.q + 0.04 * n])
    A = ScrewAction(g_l=jnp.broadcast_to(t.g_l, (3, 3)), g_r=jnp.broadcast_to(t.g_r, (3, 3)), s_hat=s, q=q,
                    kind=t.kind)
    return make_plans(task, A, [pose] * 3)


def check_engines_agree(name):
    if name not in available_tasks():
        pytest.skip(f"task {name} not in this checkout")
    task = get_task(name)
    plans = batch(task)
    out = {}
    for be in ("c", "mjx"):
        out[be] = jax.tree.map(np.asarray, score(task, rollout_plans(task, plans, backend=be)))
    c, m = out["c"], out["mjx"]
    np.testing.assert_array_equal(c.success, m.success)
    np.testing.assert_array_equal(c.failure, m.failure)
    assert np.all(np.abs(c.waypoints - m.waypoints) <= 3), (c.waypoints, m.waypoints)
    np.testing.assert_allclose(m.mean_wrench, c.mean_wrench, rtol=0.3, atol=1.0)


# Known discrepancy, found by this test and not yet fixed: at a yawed object pose MJX
# reports grasp_lost at the first waypoint for every action (fingers close on nothing),
# while MuJoCo C succeeds with the true axis; at yaw = 0 both engines agree. Not strict:
# an XPASS shows in the summary once the engines agree; then remove this mark.

@pytest.mark.parametrize("name", CI_TASKS)
def test_mjx_matches_c(name):
    check_engines_agree(name)


@pytest.mark.slow
@pytest.mark.parametrize("name", [t for t in TASKS if t not in CI_TASKS])
def test_mjx_matches_c_all(name):
    check_engines_agree(name)
