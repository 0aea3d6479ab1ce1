"""Episode scoring, ranking and the CEM's statistics (no physics: synthetic traces)."""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from screwjax import cem
from screwjax.episode import FAIL_GRASP, FAIL_HIGH, FAIL_LOW, FAIL_NAN, FAIL_NONE, Timing
from screwjax.reward import SensorLayout, Thresholds, episode_signals, rank_key

from synthetic import LAY, TH, TM, trace  # noqa: E402  (shared synthetic layout)


def score(sd, finite=None, use_grasp=True):
    finite = np.ones(sd.shape[0], bool) if finite is None else finite
    f = lambda o: o[:, 0] >= 0.99
    return jax.tree.map(np.asarray, episode_signals(jnp.asarray(sd), jnp.asarray(finite), LAY, TH, TM, f,
                                                    lambda o: o[:, 0], use_grasp))


def test_timing_layout():
    wp = TM.record_waypoint()
    assert TM.nstep == 60 and TM.nrecord == 12
    assert list(wp[:4]) == [-1, -1, -1, -1] and list(wp[4:]) == [0, 0, 1, 1, 2, 2, 3, 3]
    with pytest.raises(ValueError, match="multiple of record_every"):
        Timing(approach=7, record_every=5)
    with pytest.raises(ValueError, match="Timing.approach must be an integer number of physics steps, got 45.0"):
        Timing(approach=45.0)


def test_success_and_failures():
    ok = score(trace(np.full(12, 5.0) * (np.arange(12) >= 4)))
    assert ok.failure == FAIL_NONE and ok.waypoints == 4 and ok.success
    assert ok.mean_wrench == pytest.approx(5.0, rel=1e-5)
    hi = trace(np.where(np.arange(12) >= 8, 50.0, 5.0) * (np.arange(12) >= 4))
    s = score(hi)
    assert s.failure == FAIL_HIGH and s.waypoints == 2 and not s.success
    lo = trace(np.where(np.arange(12) >= 8, 0.1, 5.0) * (np.arange(12) >= 4))
    s = score(lo)
    assert s.failure == FAIL_LOW and s.waypoints == 2
    lost = trace(np.full(12, 5.0) * (np.arange(12) >= 4))
    lost[10:, 12:14] = 0.0
    s = score(lost)
    assert s.failure == FAIL_GRASP and s.waypoints == 3
    assert score(lost, use_grasp=False).failure == FAIL_NONE  # ablation
    bad = trace(np.full(12, 5.0) * (np.arange(12) >= 4))
    bad[7, 2] = np.nan
    fin = np.ones(12, bool)
    fin[7:] = False
    s = score(bad, fin)
    assert s.failure == FAIL_NAN and s.waypoints == 1 and np.isinf(s.mean_wrench)


def test_a_nan_record_does_not_hide_an_earlier_low_force_stop():
    lo = trace(np.where(np.arange(12) >= 8, 0.1, 5.0) * (np.arange(12) >= 4))
    lo[11, 2] = np.nan  # a non-finite reading in a record the engine flagged finite
    s = score(lo)
    assert s.failure == FAIL_LOW and s.waypoints == 2


def test_a_wrench_too_large_for_float32_counts_as_diverged():
    # Waypoint 1 (records 6-7) is in free air: a low-force stop at record 7.
    base = np.where((np.arange(12) >= 6) & (np.arange(12) < 8), 0.1, 5.0) * (np.arange(12) >= 4)
    assert score(trace(base)).failure == FAIL_LOW
    late = base.copy()
    late[11] = 1e20  # finite, but its square overflows float32
    s = score(trace(late))
    assert s.failure == FAIL_LOW and s.waypoints == 1 and not s.success and np.isfinite(s.mean_wrench)
    early = np.full(12, 5.0) * (np.arange(12) >= 4)
    early[9] = 1e20
    s = score(trace(early))
    assert s.failure == FAIL_NAN and s.waypoints == 2 and not s.success and np.isinf(s.mean_wrench)


def test_rank_key_ties_and_nan():
    wp = jnp.array([10, 10, 12, 3, 20])
    w = jnp.array([5.0, 4.0, 30.0, 1.0, jnp.nan])
    fail = jnp.array([FAIL_HIGH, FAIL_HIGH, FAIL_GRASP, FAIL_LOW, FAIL_NAN])
    order = list(np.argsort(np.asarray(rank_key(wp, w, fail)), kind="stable"))
    assert order == [2, 1, 0, 3, 4]  # longest first, ties by lower wrench, NaN last
    order = list(np.argsort(np.asarray(rank_key(wp, w, fail, use_wrench=False)), kind="stable"))
    assert order == [2, 0, 1, 3, 4]  # without the tie-break the earlier episode wins
    # A 0.1 N difference still breaks a tie in float32, and never outweighs one waypoint.
    c = np.asarray(rank_key(jnp.array([5, 5, 4]), jnp.array([1.0, 1.1, 0.0]), jnp.zeros(3, int)))
    assert c[0] < c[1] < c[2]
    # A non-finite wrench ranks last even without a NaN failure code.
    c = np.asarray(rank_key(jnp.array([10, 9]), jnp.array([jnp.inf, 1.0]), jnp.array([FAIL_HIGH, FAIL_HIGH])))
    assert c[1] < c[0] == np.inf


def test_cem_sampling_statistics():
    cfg = cem.CEMConfig(population=4000, elites=10, epochs=2, first_uniform=False, include_mean=False)
    st = cem.init_state(cfg, jax.random.PRNGKey(0))
    st, eps = cem.ask(cfg, st)
    # Within 5 standard errors of the mean (sigma / sqrt(4000)) per component, not an absolute 1 cm.
    np.testing.assert_array_less(np.abs(eps.mean(0)), 5 * cfg.sigma0() / np.sqrt(cfg.population))
    np.testing.assert_allclose(eps.std(0), cfg.sigma0(), rtol=0.05)
    cfg_u = cem.CEMConfig(population=4000, elites=10, epochs=2)
    _, eps_u = cem.ask(cfg_u, cem.init_state(cfg_u, jax.random.PRNGKey(1)))
    assert np.all(np.abs(eps_u) <= cfg_u.sigma0() + 1e-7)  # authors' first epoch: uniform in +-sigma
    assert np.all(eps_u[0] == 0)  # candidate 0 is the mean (the initial action itself)


def test_cem_antithetic_pairs():
    mu = jnp.arange(6, dtype=jnp.float32) / 10
    for include_mean, P in ((True, 5), (False, 4), (True, 4)):
        cfg = cem.CEMConfig(population=P, elites=2, epochs=2, antithetic=True, include_mean=include_mean,
                            first_uniform=False)
        st = cem.init_state(cfg, jax.random.PRNGKey(3)).replace(mu=mu)
        _, eps = cem.ask(cfg, st)
        d = np.asarray(eps - mu)
        first = 1 if include_mean else 0
        if include_mean:
            assert np.all(d[0] == 0)
        for i in range(first, P - 1, 2):  # mirrored pairs about the mean, each pair its own draw
            np.testing.assert_allclose(d[i], -d[i + 1], atol=1e-6)
            assert np.linalg.norm(d[i]) > 0
        if (P - first) % 2:  # an odd one out is a plain draw
            assert np.linalg.norm(d[-1]) > 0 and not np.allclose(d[-1], -d[-2])
        if P - first >= 4:
            assert not np.allclose(np.abs(d[first]), np.abs(d[first + 2]))


def test_cem_elite_refit_and_nan():
    cfg = cem.CEMConfig(population=6, elites=2, epochs=2, smoothing=1.0, floor_s=0.0, floor_q=0.0)
    st = cem.init_state(cfg, jax.random.PRNGKey(0))
    eps = jnp.arange(36, dtype=jnp.float32).reshape(6, 6) / 100
    wp = jnp.array([1, 9, 3, 9, 2, 20])
    w = jnp.array([1.0, 2.0, 1.0, 1.0, 1.0, jnp.nan])
    fail = jnp.array([1, 1, 1, 1, 1, FAIL_NAN])
    st2 = cem.tell(cfg, st, eps, wp, w, fail)
    elite = eps[jnp.array([3, 1])]  # 9 waypoints; the NaN rollout (20 "waypoints") ranks last
    np.testing.assert_allclose(st2.mu, elite.mean(0), rtol=1e-6)
    np.testing.assert_allclose(st2.sigma, elite.std(0), rtol=1e-5, atol=1e-7)
    # An all-NaN epoch keeps the distribution finite.
    st3 = cem.tell(cfg, st, jnp.full((6, 6), jnp.nan), wp, w, jnp.full(6, FAIL_NAN))
    assert np.all(np.isfinite(st3.mu)) and np.all(np.isfinite(st3.sigma))
    # Diverged rollouts have finite perturbations: with none finite the distribution stays put,
    # with fewer finite than elites only the finite ones refit it.
    for pool in ("epoch", "all"):
        cfg = cem.CEMConfig(population=5, elites=3, epochs=2, elite_pool=pool)
        st = cem.init_state(cfg, jax.random.PRNGKey(1))
        st, eps = cem.ask(cfg, st)
        wp5, w5 = jnp.array([4, 4, 9, 9, 9]), jnp.array([1.0, 2.0, jnp.inf, jnp.inf, jnp.inf])
        none = cem.tell(cfg, st, eps, wp5, w5, jnp.full(5, FAIL_NAN))
        np.testing.assert_array_equal(none.mu, st.mu)
        np.testing.assert_array_equal(none.sigma, st.sigma)
        two = cem.tell(cfg, st, eps, wp5, w5, jnp.array([FAIL_HIGH, FAIL_HIGH, FAIL_NAN, FAIL_NAN, FAIL_NAN]))
        np.testing.assert_allclose(two.mu, eps[:2].mean(0), rtol=1e-6)
        want = np.maximum(cfg.floors(), cfg.smoothing * eps[:2].std(0) + (1 - cfg.smoothing) * st.sigma)
        np.testing.assert_allclose(two.sigma, want, rtol=1e-5)


def test_population_one_explores_after_trying_the_initial_action():
    """With one episode an epoch, candidate 0 being the mean every epoch would replay the
    initial action forever (the elite is the mean itself); it is the mean only in epoch 0."""
    cfg = cem.CEMConfig(population=1, elites=1, epochs=4)
    st = cem.init_state(cfg, jax.random.PRNGKey(0))
    drawn = []
    for e in range(cfg.epochs):
        st, eps = cem.ask(cfg, st)
        drawn.append(np.asarray(eps[0]))
        st = cem.tell(cfg, st, eps, jnp.array([3 + e]), jnp.ones(1), jnp.array([FAIL_HIGH]))
    assert np.all(drawn[0] == 0)  # the initial action itself
    assert all(np.linalg.norm(d) > 0 for d in drawn[1:])
    assert np.linalg.norm(st.mu) > 0  # the later, longer episodes moved the mean


def test_a_zero_first_spread_stays_zero():
    """``sigma_s = 0`` freezes the direction: the floors never widen a spread past its start."""
    cfg = cem.CEMConfig(population=6, elites=3, epochs=3, sigma_s=0.0)
    st = cem.init_state(cfg, jax.random.PRNGKey(0))
    for e in range(cfg.epochs):
        st, eps = cem.ask(cfg, st)
        assert np.all(np.asarray(eps[:, :3]) == 0), e
        assert np.abs(np.asarray(eps[:, 3:])).max() > 0
        st = cem.tell(cfg, st, eps, jnp.arange(6), jnp.ones(6), jnp.full(6, FAIL_HIGH))
    np.testing.assert_allclose(cfg.floors(), [0, 0, 0, cfg.floor_q, cfg.floor_q, cfg.floor_q])


def test_cem_archive_pool():
    cfg = cem.CEMConfig(population=2, elites=1, epochs=2, elite_pool="all")
    st = cem.init_state(cfg, jax.random.PRNGKey(0))
    good = jnp.ones((2, 6)) * 0.01
    st = cem.tell(cfg, st, good, jnp.array([10, 1]), jnp.ones(2), jnp.zeros(2, int))
    st = cem.tell(cfg, st, jnp.ones((2, 6)) * 0.5, jnp.array([2, 2]), jnp.ones(2), jnp.zeros(2, int))
    np.testing.assert_allclose(st.mu, good[0])  # the best episode so far is from epoch 1
    cfg_e = cem.CEMConfig(population=2, elites=1, epochs=2, elite_pool="epoch")
    st = cem.init_state(cfg_e, jax.random.PRNGKey(0))
    st = cem.tell(cfg_e, st, good, jnp.array([10, 1]), jnp.ones(2), jnp.zeros(2, int))
    st = cem.tell(cfg_e, st, jnp.ones((2, 6)) * 0.5, jnp.array([2, 2]), jnp.ones(2), jnp.zeros(2, int))
    np.testing.assert_allclose(st.mu, 0.5)


@pytest.mark.parametrize("kw,msg", [(dict(population=0), "population"), (dict(population=3, elites=4), "elites"),
                                    (dict(sigma_q=-1.0), "sigma_q"), (dict(epochs=0), "epochs"),
                                    (dict(elite_pool="best"), "elite_pool"), (dict(sigma_s=1e39), r"sigma_s .*\[0, 2\]"),
                                    (dict(sigma_q=float("inf")), "sigma_q"), (dict(floor_q=float("nan")), "floor_q")])
def test_cem_invalid_config(kw, msg):
    with pytest.raises(ValueError, match=msg):
        cem.CEMConfig(**kw).validate()


def test_initial_sigma_override_and_demo_widening():
    from screwjax.extract import AxisUncertainty
    from screwjax.finetune import sigma_from_uncertainty
    cfg = cem.CEMConfig(population=2000, elites=3, epochs=1)
    wide = sigma_from_uncertainty(cfg, AxisUncertainty(direction_rad=0.3, position_m=0.05, n_samples=32))
    np.testing.assert_allclose(wide, [0.3 / 2 ** 0.5] * 3 + [0.05 / 2 ** 0.5] * 3, rtol=1e-6)
    # A well-determined axis keeps the config's spreads (the floor).
    tight = sigma_from_uncertainty(cfg, AxisUncertainty(direction_rad=0.01, position_m=0.001, n_samples=32))
    np.testing.assert_allclose(tight, cfg.sigma0())
    _, eps = cem.ask(cfg, cem.init_state(cfg, jax.random.PRNGKey(0), wide))
    assert np.abs(eps[:, :3]).max() > cfg.sigma_s  # samples reach past the fixed spread
    assert np.all(np.abs(eps) <= wide + 1e-6)  # first epoch: uniform within +-sigma
    with pytest.raises(ValueError, match="shape"):
        cem.init_state(cfg, jax.random.PRNGKey(0), np.ones(5))
    with pytest.raises(ValueError, match="finite"):
        cem.init_state(cfg, jax.random.PRNGKey(0), np.full(6, np.nan))


def test_candidates_plucker_matches_q():
    init = cem.Init(s_hat=jnp.array([0.0, 0.0, 1.0]), q=jnp.array([0.4, 0.1, 0.0]), h=jnp.zeros(()),
                    g_l=jnp.zeros(3), g_r=jnp.zeros(3))
    z = jnp.zeros((1, 6))
    for param in ("q", "plucker"):
        s, q, *_ = cem.candidates(cem.CEMConfig(param=param), init, z)
        np.testing.assert_allclose(s[0], init.s_hat, atol=1e-6)
        # Same line: q differs only along s.
        d = np.asarray(q[0] - init.q)
        np.testing.assert_allclose(d - d.dot(s[0]) * np.asarray(s[0]), 0.0, atol=1e-6)


def test_every_explored_parameter_reaches_the_plan():
    from screwjax.execute import make_plans
    from screwjax.finetune import candidate_plans
    from tasks import get_task
    from tasks.base import Pose, world_to_sim

    task, pose = get_task("open_bottle"), Pose()
    true = task.true_action(pose)
    init = cem.Init.of(true)
    R_l, R_r = task.grasp_rotations(pose)
    consts = tuple(jnp.asarray(x, jnp.float32) for x in (R_l, R_r, world_to_sim(pose)))
    cfg = cem.CEMConfig(population=3, elites=1, explore_pitch=True, explore_grasp=True)
    eps = np.zeros((3, cfg.dim), np.float32)
    eps[1, 6] = 0.01  # pitch, m/rad
    eps[2, 7] = 0.005  # left grasp x, m
    plans = candidate_plans(cfg, task.kind, float(task.theta_total), task.timing, init, jnp.asarray(eps), consts)
    moved = lambda i, f: float(jnp.max(jnp.abs(getattr(plans, f)[i] - getattr(plans, f)[0])))
    # A pitch of 0.01 m/rad over the cap's turn moves the right hand along the axis, not the left.
    assert moved(1, "right_wp") == pytest.approx(0.01 * task.theta_total, rel=1e-3)
    assert moved(1, "left_wp") == 0.0 and moved(1, "right_wp") > 0
    assert moved(2, "left_wp") == pytest.approx(0.005, rel=1e-3)
    # The same pitch given with the action (scripts/rollout.py's path) makes the same plan.
    pitched = true.replace(h=jnp.asarray(0.01, jnp.float32))
    one = make_plans(task, jax.tree.map(lambda x: jnp.asarray(x)[None], pitched), [pose])
    np.testing.assert_allclose(np.asarray(one.right_wp[0]), np.asarray(plans.right_wp[1]), atol=1e-6)


# ------------------------------------------------------------------ signals a mutation test found unchecked

def test_low_force_is_judged_on_each_waypoints_mean():
    """0.6 N over waypoint 2 (two of its three records) against a 1 N floor is a low-force stop:
    a sum over the waypoint's records (1.2 N, or 3x the floor at three records) would hide it."""
    base = np.where((np.arange(12) >= 6) & (np.arange(12) < 8), 0.6, 5.0) * (np.arange(12) >= 4)
    s = score(trace(base))
    assert s.failure == FAIL_LOW and s.waypoints == 1


def test_high_force_and_a_lost_grasp_at_one_record_report_high_force():
    sd = trace(np.where(np.arange(12) >= 8, 50.0, 5.0) * (np.arange(12) >= 4))
    sd[8:, 12:14] = 0.0  # the right fingers close at the record the force limit is passed
    s = score(sd)
    assert s.failure == FAIL_HIGH and s.waypoints == 2


def test_a_turning_hands_own_weight_reads_no_wrench():
    """The F/T sensor reads the hand's weight (2.94 N at 6.67 cm) in its own frame as the hand
    turns 90 deg about world x: payload compensation and the rotation to the world frame
    must leave nothing (the shared layout's zero payload and fixed sensor never test them)."""
    from screwjax import lie
    from screwjax.reward import wrench_norm
    f0, c = np.array([0.0, 0.0, 2.94]), np.array([0.0, 0.0, 0.0667])
    lay = dataclasses.replace(LAY, payload_force=tuple(f0), payload_com=tuple(c))
    sd = trace(np.zeros(12)).astype(np.float64)
    for k, a in enumerate(np.linspace(0, np.pi / 2, 12)):
        R = np.asarray(lie.rot_axis_angle(np.array([1.0, 0.0, 0.0]), a), np.float64)
        fs = R.T @ f0
        sd[k, 0:3], sd[k, 3:6], sd[k, 6:10] = fs, np.cross(c, fs), [np.cos(a / 2), np.sin(a / 2), 0.0, 0.0]
    w = np.asarray(wrench_norm(jnp.asarray(sd, jnp.float32), lay, 3))
    assert w.max() < 1e-3, w
    sd[6:, 2] += 1.5  # a real 1.5 N push along the sensor's z still reads 1.5 N
    w = np.asarray(wrench_norm(jnp.asarray(sd, jnp.float32), lay, 3))
    np.testing.assert_allclose(w[6:], 1.5, atol=1e-3)


def test_one_finite_elite_moves_the_mean_and_keeps_the_spread():
    cfg = cem.CEMConfig(population=5, elites=3, epochs=2, elite_pool="epoch")
    st, eps = cem.ask(cfg, cem.init_state(cfg, jax.random.PRNGKey(1)))
    one = cem.tell(cfg, st, eps, jnp.array([4, 9, 9, 9, 9]), jnp.ones(5),
                   jnp.array([FAIL_HIGH, FAIL_NAN, FAIL_NAN, FAIL_NAN, FAIL_NAN]))
    np.testing.assert_allclose(one.mu, eps[0], rtol=1e-6)
    np.testing.assert_array_equal(one.sigma, st.sigma)  # one sample has no spread


def test_only_the_first_epoch_is_uniform():
    cfg = cem.CEMConfig(population=4000, elites=10, epochs=3, include_mean=False)
    st = cem.init_state(cfg, jax.random.PRNGKey(0)).replace(epoch=jnp.ones((), jnp.int32))
    _, eps = cem.ask(cfg, st)
    beyond = np.mean(np.abs(np.asarray(eps)) > np.asarray(st.sigma))
    assert 0.28 < beyond < 0.36  # a Gaussian's 32 % beyond one sigma; uniform in +-sigma has none


def test_best_searches_every_epoch_of_the_archive():
    """A failed trial's final axis is ``cem.best``: the best episode of any epoch, here the second."""
    cfg = cem.CEMConfig(population=2, elites=1, epochs=2)
    st = cem.init_state(cfg, jax.random.PRNGKey(0))
    st = cem.tell(cfg, st, jnp.zeros((2, 6)), jnp.array([1, 1]), jnp.ones(2), jnp.zeros(2, int))
    st = cem.tell(cfg, st, jnp.full((2, 6), 0.3).at[1].set(0.5), jnp.array([5, 1]), jnp.ones(2), jnp.zeros(2, int))
    e, c = cem.best(cfg, st)
    np.testing.assert_allclose(e, 0.3)
    assert float(c) < float(rank_key(jnp.array([1]), jnp.ones(1), jnp.zeros(1, int))[0])


def test_candidates_plucker_perturbs_the_moment():
    """A moment perturbation ``dm`` normal to ``s`` moves the line by ``s x dm`` (m)."""
    init = cem.Init(s_hat=jnp.array([0.0, 0.0, 1.0]), q=jnp.array([0.4, 0.1, 0.0]), h=jnp.zeros(()),
                    g_l=jnp.zeros(3), g_r=jnp.zeros(3))
    dm = jnp.array([[0.0, 0.0, 0.0, 0.02, -0.01, 0.0]])
    s, q, *_ = cem.candidates(cem.CEMConfig(param="plucker"), init, dm)
    np.testing.assert_allclose(s[0], init.s_hat, atol=1e-6)
    want = np.asarray(init.q) + np.cross([0.0, 0.0, 1.0], [0.02, -0.01, 0.0])
    np.testing.assert_allclose(np.asarray(q[0])[:2], want[:2], atol=1e-6)
