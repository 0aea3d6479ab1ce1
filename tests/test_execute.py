"""Screw-action execution on open_bottle with the MuJoCo C engine, the CEM on top of it,
and clear errors for bad input."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from screwjax import cem
from screwjax.execute import execute, make_plans, rollout_plans, validate_action
from screwjax.finetune import run_trial
from screwjax.screw import ScrewAction, perturb_axis
from tasks import get_task

K = 20


def stack(actions):
    return ScrewAction(**{k: jnp.stack([jnp.asarray(getattr(a, k), jnp.float32) for a in actions])
                          for k in ("g_l", "g_r", "s_hat", "q")}, kind=actions[0].kind)


def perturbed(true, deg, cm, seed):
    s, q = perturb_axis(true.s_hat, true.q, deg, cm, np.random.default_rng(seed))
    return ScrewAction(g_l=true.g_l, g_r=true.g_r, s_hat=jnp.asarray(s, jnp.float32), q=jnp.asarray(q, jnp.float32),
                       kind=true.kind)


@pytest.fixture(scope="module")
def bottle_batch():
    task = get_task("open_bottle")
    rng = np.random.default_rng(3)
    poses = [task.sample_pose(rng) for _ in range(3)]
    p = poses[0]
    t = task.true_action(p)
    # 1 cm along the object's x, normal to the pads' closing direction (a shift along the
    # closing direction is absorbed by the independently servoed fingers).
    x_obj = p.matrix()[:3, 0]
    one_cm = ScrewAction(g_l=t.g_l, g_r=t.g_r, s_hat=t.s_hat, q=t.q + jnp.asarray(0.01 * x_obj, jnp.float32),
                         kind=t.kind)
    acts = [task.true_action(x) for x in poses] + [perturbed(t, 25, 0, 1), perturbed(t, 0, 4, 2), one_cm]
    sig = execute(task, stack(acts), poses + [p] * 3, backend="c")
    return jax.tree.map(np.asarray, sig)


def test_true_axis_succeeds_at_novel_poses(bottle_batch):
    s = bottle_batch
    assert s.success[:3].all() and (s.waypoints[:3] == K).all() and (s.failure[:3] == 0).all()


def test_every_bottle_opens_with_its_true_axis():
    # Instances 4-6 are bottles of other shapes (square, shouldered, flask): each must be a
    # working task instance (true action opens it), not only a shape for the camera.
    task = get_task("open_bottle")
    pose = task.sample_pose(np.random.default_rng(5))
    shapes = [task.instances[i].get("shape", "cylinder") for i in range(len(task.instances))]
    assert {"square", "shouldered", "flask"} <= set(shapes)
    for i in range(len(task.instances)):
        sig = jax.tree.map(np.asarray, execute(task, stack([task.true_action(pose, i)]), [pose], instance=i,
                                               backend="c"))
        assert sig.success[0] and sig.waypoints[0] == K, (i, shapes[i], sig.failure[0])


def test_unknown_bottle_shape_is_refused():
    from tasks.open_bottle import _bottle_body
    with pytest.raises(ValueError, match="accepted: cylinder, square, shouldered, flask"):
        _bottle_body("cone", 0.03, 0.2)


def test_wrong_axes_fail_physically(bottle_batch):
    s = bottle_batch
    # 25 deg tilt and 4 cm shift: the hinge refuses the motion -> force limit or slipped grasp.
    for i in (3, 4):
        assert not s.success[i] and s.failure[i] in (2, 3)
    # 1 cm: between the badly wrong and the true axis, so CEM has a gradient to climb.
    assert s.waypoints[4] < s.waypoints[5] < K
    assert s.mean_wrench[:3].max() < s.mean_wrench[3:5].min()


def test_bad_input_is_refused():
    task = get_task("open_bottle")
    t = task.true_action()
    with pytest.raises(ValueError, match="finite"):
        validate_action(ScrewAction(t.g_l, t.g_r, jnp.array([jnp.nan, 0, 1.0]), t.q, kind="revolute"))
    with pytest.raises(ValueError, match="zero length"):
        validate_action(ScrewAction(t.g_l, t.g_r, jnp.zeros(3), t.q, kind="revolute"))
    with pytest.raises(ValueError, match="unit vector, got length 2"):  # would scale every angle
        validate_action(ScrewAction(t.g_l, t.g_r, 2 * t.s_hat, t.q, kind="revolute"))
    with pytest.raises(ValueError, match="workspace"):
        validate_action(ScrewAction(t.g_l, jnp.array([5.0, 0, 0.2]), t.s_hat, t.q, kind="revolute"))
    with pytest.raises(ValueError, match="unknown screw kind"):
        validate_action(ScrewAction(t.g_l, t.g_r, t.s_hat, t.q, kind="helical"))
    with pytest.raises(ValueError, match="pitch h must be finite"):
        validate_action(t.replace(h=jnp.asarray(jnp.nan)))
    with pytest.raises(ValueError, match="left_traj must be finite"):
        validate_action(t.replace(left_traj=jnp.full((K, 4, 4), jnp.nan)))
    with pytest.raises(ValueError, match=r"left_traj must be finite \(K, 4, 4\) world poses, got shape \(20, 3\)"):
        validate_action(t.replace(left_traj=jnp.zeros((K, 3))))
    with pytest.raises(ValueError, match="accepted: open_bottle"):
        get_task("open_door")


def test_a_left_hand_trajectory_reaches_the_plan_in_any_frame():
    from screwjax.execute import make_plans
    from tasks.base import transform_action, world_to_sim
    task = get_task("open_bottle")
    pose = task.sample_pose(np.random.default_rng(4))
    t = task.true_action(pose)
    still = make_plans(task, t, [pose])
    TL = np.asarray(still.left_wp[0, 0], np.float64)  # sim frame; world_to_sim maps the world here
    X = np.asarray(world_to_sim(pose), np.float64)
    lift = np.tile(np.linalg.inv(X) @ TL, (K, 1, 1))
    lift[:, 2, 3] += np.linspace(0.0, 0.05, K)  # the left hand rises 5 cm while the right turns
    moved = make_plans(task, t.replace(left_traj=jnp.asarray(lift, jnp.float32)), [pose])
    np.testing.assert_allclose(np.asarray(moved.left_wp[0, 1:, 2, 3] - still.left_wp[0, 1:, 2, 3]),
                               np.linspace(0.0, 0.05, K), atol=1e-5)
    # The right hand follows the left: the same screw motion, relative to the moving left hand.
    rel = lambda P: np.linalg.inv(np.asarray(P.left_wp[0, 1:])) @ np.asarray(P.right_wp[0, 1:])
    np.testing.assert_allclose(rel(moved), rel(still), atol=1e-5)
    with pytest.raises(ValueError, match=r"\(\.\.\., 20, 4, 4\)"):
        make_plans(task, t.replace(left_traj=jnp.asarray(lift[:5])), [pose])
    # Expressing the action in another frame carries the trajectory with it.
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.2, 0.0]
    a2 = transform_action(t.replace(left_traj=jnp.asarray(lift, jnp.float32)), T)
    np.testing.assert_allclose(np.asarray(a2.left_traj)[:, :3, 3], lift[:, :3, 3] + T[:3, 3], atol=1e-6)


@pytest.fixture(scope="module")
def trial_runs():
    task = get_task("open_bottle")
    pose = task.sample_pose(np.random.default_rng(0))
    t = task.true_action(pose)
    init = perturbed(t, 8, 1.5, 0)
    cfg = cem.CEMConfig(population=8, elites=3, epochs=4)
    runs = [run_trial(task, init, pose, cfg, jax.random.PRNGKey(s), backend="c") for s in (0, 0, 1)]
    return runs


def test_cem_improves_a_wrong_axis(trial_runs):
    r = trial_runs[0]
    # Either it succeeded, or the best episode got longer than the initial action's.
    init_wp = r["history"][0]["best_waypoints"]
    assert r["success"] or max(h["best_waypoints"] for h in r["history"]) > init_wp
    assert any(t["success"] for t in trial_runs)


def test_cem_is_deterministic(trial_runs):
    a, b, _ = trial_runs
    assert a["episodes"] == b["episodes"] and a["final_axis"] == b["final_axis"]


def test_high_force_scale_copy_scores_with_its_own_threshold():
    task = get_task("open_bottle")
    assert task.with_high_force_scale(1.0) is task
    low = task.with_high_force_scale(0.01)
    assert low is not task and type(low) is type(task)
    assert low.thresholds.high_force == pytest.approx(0.01 * task.thresholds.high_force)
    assert task.thresholds.high_force == type(task).thresholds.high_force  # the original is untouched
    pose = task.sample_pose(np.random.default_rng(3))
    t = task.true_action(pose)
    # 0.08 N is below what holding the cap takes: the true axis now stops on the force limit,
    # so the copy's scorer is not the original's (cached per task object).
    sig = jax.tree.map(np.asarray, execute(low, stack([t]), [pose], backend="c"))
    assert not sig.success[0] and sig.failure[0] == 2 and sig.waypoints[0] < K
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="finite number > 0"):
            task.with_high_force_scale(bad)


def caps(m) -> tuple[int, int]:
    return int(m.opt.iterations), int(m.opt.ls_iterations)


def test_close_laptop_has_its_own_grasp_caps_in_both_engines():
    # Its scene needs 6 Newton iterations and 12 line-search steps to converge while the fingers
    # close on the lid (docs/benchmarks.md), and the scenes' 4 and 8 after that; every other
    # scene keeps 4 and 8 throughout.
    from mujoco import mjx
    from screwjax.execute import _task_engine
    laptop = get_task("close_laptop")
    assert laptop.solver_caps == (4, 8) and laptop.grasp_solver_caps == (6, 12)
    assert laptop.describe()["grasp_solver_iterations"] == [6, 12] and "solver_iterations" not in laptop.describe()
    assert caps(laptop.model(0)) == (4, 8) and caps(laptop.grasp_model(0)) == (6, 12)
    assert 'iterations="6" ls_iterations="12"' in laptop.xml(0, laptop.grasp_solver_caps)  # the MJCF says so too
    assert caps(mjx.put_model(laptop.grasp_model(0))) == (6, 12)
    grasp_steps = laptop.timing.manip_start
    for be in ("c", "mjx"):
        eng = _task_engine(laptop, 0, be)  # not compiled until it rolls out
        assert eng.m is laptop.model(0)
        if be == "c":
            assert eng.m_grasp is laptop.grasp_model(0) and eng.grasp_steps == grasp_steps
        else:
            assert caps(eng.mx_grasp) == (6, 12) and caps(eng.mx) == (4, 8)
            assert eng.grasp_records * laptop.timing.record_every == grasp_steps
    assert laptop.with_solver(None) is laptop
    for c in ((6, 12), (4, 8)):  # --solver: the same caps at every step, the grasp's included
        u = laptop.with_solver(c)
        assert u.grasp_solver_iterations is None and u.solver_caps == u.grasp_solver_caps == c
        assert u.grasp_model(0) is u.model(0) and caps(u.model(0)) == c
    assert laptop.with_high_force_scale(2.0).grasp_solver_caps == (6, 12)
    for name in ("open_bottle", "insert_roll", "close_zipper", "stir", "cut"):
        t = get_task(name)
        assert t.solver_iterations is None and t.grasp_solver_iterations is None
        assert t.grasp_model(0) is t.model(0) and caps(t.model(0)) == (4, 8)
        assert _task_engine(t, 0, "c").grasp_steps == 0


def test_c_engine_steps_the_grasp_caps_until_the_manipulation():
    """The C engine's two ``mujoco.rollout`` calls (grasp caps, then the others) give the trace
    of stepping one episode with the grasp's model until ``Timing.manip_start`` and the other
    model after it. A what-if whose manipulation cap is one Newton iteration and one line-search
    step makes the switch show: the records before it are those of the grasp's caps at every
    step, the ones after it are not."""
    import mujoco
    from screwjax import render
    laptop = get_task("close_laptop")
    pose = laptop.sample_pose(np.random.default_rng(7))
    a = laptop.true_action(pose)
    tr = np.asarray(rollout_plans(laptop, make_plans(laptop, a, [pose]), backend="c").sensordata[0])
    np.testing.assert_array_equal(tr, render.replay_trace(laptop, a, pose).astype(np.float32))
    lean = laptop._what_if(laptop.thresholds, (1, 1), (6, 12))
    assert caps(lean.model(0)) == (1, 1) and caps(lean.grasp_model(0)) == (6, 12)
    uniform = laptop.with_solver((6, 12))
    rec = lambda t: np.asarray(rollout_plans(t, make_plans(t, a, [pose]), backend="c").sensordata[0])
    lt, ut = rec(lean), rec(uniform)
    n0 = laptop.timing.manip_start // laptop.timing.record_every
    np.testing.assert_array_equal(lt[:n0], ut[:n0])
    assert np.abs(lt[n0:] - ut[n0:]).max() > 1e-3
    d = mujoco.MjData(lean.model(0))
    assert d.qpos.shape == (lean.grasp_model(0).nq,)  # one scene: the same sizes in both models


def test_solver_copy_caps_both_engines_model_and_the_caps_matter():
    task = get_task("open_bottle")
    assert task.with_solver((4, 8)) is task and task.with_solver(None) is task  # the scene's own caps
    lean = task.with_solver((4, 4))
    assert (lean.model(0).opt.iterations, lean.model(0).opt.ls_iterations) == (4, 4)
    assert (task.model(0).opt.iterations, task.model(0).opt.ls_iterations) == (4, 8)
    assert lean.with_high_force_scale(2.0).solver_iterations == (4, 4)  # the what-ifs compose
    assert lean.with_solver((4, 4)) is lean and lean.with_solver((4, 8)).solver_iterations is None
    assert lean.describe()["solver_iterations"] == [4, 4] and "solver_iterations" not in task.describe()
    pose = task.sample_pose(np.random.default_rng(0))  # success_region.py's pose
    t = task.true_action(pose)
    # Measured (success_region.py --solver): two Newton iterations a step are too few for the
    # pads to hold the cap, so the true action loses its grasp before the first waypoint; a
    # line search capped at 4 still opens the bottle.
    run = lambda caps: jax.tree.map(np.asarray, execute(task.with_solver(caps), stack([t]), [pose], backend="c"))
    few, ls4 = run((2, 8)), run((4, 4))
    assert not few.success[0] and few.failure[0] == 3 and few.waypoints[0] == 0
    assert ls4.success[0] and ls4.waypoints[0] == K
    for bad in ((0, 8), (4, 0), (2.5, 8), (True, 8)):
        with pytest.raises(ValueError, match="must be an integer >= 1"):
            task.with_solver(bad)
