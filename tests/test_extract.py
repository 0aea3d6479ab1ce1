"""Screw extraction (screwjax.extract), metrics and noise models."""
from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from screwjax import extract, lie, metrics, noise, screw

N = 21  # one frame count everywhere: fit_screw compiles once per shape and dtype


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


AXES = {  # kind -> (s_hat, q, theta span) in the left-hand frame
    "revolute": (_unit([0.1, 0.0, 1.0]), np.array([0.04, -0.03, 0.15]), 4.0),
    "prismatic": (_unit([1.0, 0.2, -0.1]), np.array([0.10, 0.05, 0.0]), 0.30),
    "revolute3d": (_unit([0.1, -0.2, 1.0]), np.array([0.25, 0.10, 0.05]), 2 * math.pi),
}


def _demo(kind, seed=0):
    """World poses (left, right) whose relative motion is an exact screw of ``kind``;
    the left hand itself moves, so only the relative motion carries the axis."""
    s, q, span = AXES[kind]
    R0 = np.asarray(lie.rot_axis_angle(np.array([1.0, 0.2, 0.0]), 2.5), np.float64)
    p0 = q + 0.05 * _unit(np.cross(s, [1.0, 0.0, 0.0])) + 0.02 * s
    T0 = np.asarray(lie.make_se3(R0, p0), np.float64)
    theta = np.linspace(0, span, N)
    T_rel = np.asarray(screw.screw_waypoints(screw.kind_code(kind), s, q, T0, theta), np.float64)
    rng = np.random.default_rng(seed)
    base = rng.normal(size=6)
    drift = rng.normal(size=6) * 0.02
    left = np.asarray(lie.exp_se3(base[None] + np.arange(N)[:, None] * drift[None]), np.float64)
    return left, left @ T_rel, T_rel, theta


@pytest.fixture(autouse=True)
def x64():
    with jax.enable_x64(True):
        yield


@pytest.mark.parametrize("kind", screw.KINDS)
def test_exact_trajectories_recovered(kind):
    left, right, T_rel, theta = _demo(kind)
    fit = extract.fit_screw(left, right)
    s, q, _ = AXES[kind]
    assert fit.kind == kind, fit.scores
    assert float(metrics.axis_angle_error_deg(fit.s_hat, s)) < 1e-4
    np.testing.assert_allclose(fit.T_rel, T_rel, atol=1e-9)
    np.testing.assert_allclose(fit.theta, theta, atol=1e-5)
    if kind != "prismatic":
        assert float(metrics.line_distance(fit.s_hat, fit.q, s, q)) < 1e-6
    assert fit.fits[kind].pos_err.max() < 1e-6 and fit.fits[kind].rot_err.max() < 1e-6
    assert set(fit.scores) == set(screw.KINDS) and abs(sum(fit.posterior.values()) - 1) < 1e-9
    assert fit.posterior[kind] > 0.99
    for k in screw.KINDS:  # every kind's parameters are there
        f = fit.fits[k]
        assert f.s_hat.shape == (3,) and f.q.shape == (3,) and f.theta.shape == (N,)
        assert f.model.shape == (N, 4, 4) and np.isfinite(f.score)


def test_paper_method_exact_and_literal_vs_aligned():
    _, _, T_rel, _ = _demo("revolute")
    s, q, _ = AXES["revolute"]
    for align in (False, True):
        sp, qp = extract.fit_revolute_paper(jnp.asarray(T_rel), align_signs=align)
        assert float(metrics.axis_angle_error_deg(sp, s)) < 1e-6
        assert float(metrics.line_distance(sp, qp, s, q)) < 1e-8


def _noisy(kind, seed, level):
    left, right, T_rel, _ = _demo(kind)
    lv = noise.PAPER_LEVELS[level - 1]
    T_n = np.asarray(noise.perturb_poses(jax.random.PRNGKey(seed), T_rel, lv.sigma_pos, lv.sigma_rot))
    return left, left @ T_n, T_n


@pytest.mark.parametrize("kind", screw.KINDS)
def test_noisy_trajectories(kind):
    s, q, _ = AXES[kind]
    for seed in range(2):
        left, right, _ = _noisy(kind, seed, level=5)
        assert extract.fit_screw(left, right).kind == kind, seed
        # error bounds at level 3 (2 cm, 7.5 deg): a 3 cm noise on a 5 cm circle (level 5)
        # leaves the revolute3d plane poorly determined
        left, right, _ = _noisy(kind, seed, level=3)
        fit = extract.fit_screw(left, right)
        assert fit.kind == kind, (seed, fit.scores)
        assert float(metrics.axis_angle_error_deg(fit.s_hat, s)) < 15.0
        if kind != "prismatic":
            assert float(metrics.line_distance(fit.s_hat, fit.q, s, q)) < 0.02


def test_ml_beats_paper_method_on_same_data():
    s, q, _ = AXES["revolute"]
    ours, paper = [], []
    for seed in range(6):
        left, right, T_n = _noisy("revolute", 100 + seed, level=4)
        fit = extract.fit_screw(left, right)
        ours.append(float(metrics.axis_angle_error_deg(fit.s_hat, s)))
        sp, _ = extract.fit_revolute_paper(jnp.asarray(T_n), align_signs=True)
        paper.append(float(metrics.axis_angle_error_deg(sp, s)))
    assert np.mean(ours) < 0.6 * np.mean(paper), (ours, paper)


def test_straight_push_is_not_a_far_revolute():
    """Low noise, straight push: prismatic must win although a far axis fits nearly as well."""
    left, right, T_rel, _ = _demo("prismatic")
    for seed in range(3):
        T_n = np.asarray(noise.perturb_poses(jax.random.PRNGKey(seed), T_rel, 0.003, math.radians(1.0)))
        fit = extract.fit_screw(left, left @ T_n)
        assert fit.kind == "prismatic", fit.scores


def test_to_action_world_frame():
    left, right, _, _ = _demo("revolute")
    fit = extract.fit_screw(left, right)
    a = fit.to_action(g_l=left[0, :3, 3], g_r=right[0, :3, 3])
    assert isinstance(a, screw.ScrewAction) and a.kind == "revolute"
    s, q, _ = AXES["revolute"]
    s_w, q_w = screw.transform_axis(left[0], s, q)
    assert float(metrics.axis_angle_error_deg(a.s_hat, s_w)) < 1e-3
    assert float(metrics.line_distance(a.s_hat, a.q, s_w, q_w)) < 1e-5
    a_l = fit.to_action(np.zeros(3), np.zeros(3), frame="left")
    np.testing.assert_allclose(np.asarray(a_l.s_hat), fit.s_hat, atol=1e-6)
    with pytest.raises(ValueError, match="frame"):
        fit.to_action(np.zeros(3), np.zeros(3), frame="camera")


# ------------------------------------------------------------------ bad input


def _good():
    left, right, _, _ = _demo("revolute")
    return left.copy(), right.copy()


@pytest.mark.parametrize("mutate, match", [
    (lambda l, r: (l, r.__setitem__((3, 0, 3), np.nan) or r), "NaN or inf"),
    (lambda l, r: (l.__setitem__((2, 1, 1), np.inf) or l, r), "NaN or inf"),
    (lambda l, r: (l, r.__setitem__((4, 0, 0), r[4, 0, 0] * 1.1) or r), "not orthonormal"),
    (lambda l, r: (l, r.__setitem__((5, slice(0, 3), 0), -r[5, :3, 0]) or r), "reflection"),
    (lambda l, r: (l, r.__setitem__((6, 3, 0), 0.5) or r), "last row"),
    (lambda l, r: (l[:-1], r), "same number of frames"),
    (lambda l, r: (l[:2], r[:2]), "at least 3 frames"),
    (lambda l, r: (l[:, :3], r[:, :3]), r"shape \(N, 4, 4\)"),
    (lambda l, r: (l, l @ np.asarray(lie.make_se3(np.eye(3), [0.1, 0, 0]))), "no motion"),
    (lambda l, r: ("left", r), "numeric"),
])
def test_bad_input_raises(mutate, match):
    left, right = _good()
    left, right = mutate(left, right)
    with pytest.raises(ValueError, match=match):
        extract.fit_screw(left, right)


def test_bad_options_raise():
    left, right = _good()
    with pytest.raises(ValueError, match="unknown kind"):
        extract.fit_screw(left, right, prior={"helical": 1.0})
    with pytest.raises(ValueError, match="sigma_pos"):
        extract.fit_screw(left, right, sigma_pos=-1.0)


def test_error_names_the_frame():
    left, right = _good()
    right[7, 0, 0] += 0.2
    with pytest.raises(ValueError, match="right: frame 7"):
        extract.fit_screw(left, right)


# --------------------------------------------------------------------- metrics


def test_angle_error_sign_invariant_and_batched():
    s = np.array([[0, 0, 1.0], [1, 0, 0]])
    np.testing.assert_allclose(metrics.axis_angle_error_deg(s, -s), [0, 0], atol=1e-5)
    np.testing.assert_allclose(metrics.axis_angle_error_deg([0, 0, 2.0], [0, 1.0, 1.0]), 45.0, atol=1e-9)
    np.testing.assert_allclose(metrics.axis_angle_error_deg([0, 0, 1.0], [1.0, 0, 0]), 90.0, atol=1e-9)
    np.testing.assert_allclose(metrics.axis_angle_error_deg([0, 0, 1.0], [0, -1.0, 1.0]), 45.0, atol=1e-9)
    assert metrics.axis_angle_error_deg(np.ones((4, 5, 3)), np.ones((4, 5, 3))).shape == (4, 5)


def test_line_distance_parallel_skew_intersecting():
    z = np.array([0, 0, 1.0])
    # parallel (and anti-parallel) lines 0.3 m apart, points anywhere along them
    assert abs(float(metrics.line_distance(z, [0, 0, 0], z, [0.3, 0, 5.0])) - 0.3) < 1e-12
    assert abs(float(metrics.line_distance(z, [0, 0, 0], -z, [0, -0.3, -2.0])) - 0.3) < 1e-12
    # skew: z axis and the x-direction line through (0, 0.2, 1) -> 0.2 m
    assert abs(float(metrics.line_distance(z, [0, 0, 0], [1.0, 0, 0], [5.0, 0.2, 1.0])) - 0.2) < 1e-12
    # intersecting lines -> 0; the same line -> 0
    assert float(metrics.line_distance(z, [0, 0, 0.5], [1.0, 1.0, 0], [0, 0, 0.5])) < 1e-12
    assert float(metrics.line_distance(z, [0, 0, 0], z, [0, 0, 3.0])) < 1e-12
    # symmetric, sign invariant, batched and never NaN for nearly parallel lines
    rng = np.random.default_rng(0)
    s1, s2 = rng.normal(size=(2, 50, 3))
    q1, q2 = rng.normal(size=(2, 50, 3))
    d = np.asarray(metrics.line_distance(s1, q1, s2, q2))
    np.testing.assert_allclose(d, metrics.line_distance(-s2, q2, s1, q1), atol=1e-10)
    # brute force: min over points of both lines
    t = np.linspace(-50, 50, 20001)
    i = 3
    u1, u2 = _unit(s1[i]), _unit(s2[i])
    w0 = q1[i] - q2[i]
    a, b, c = 1.0, u1 @ u2, 1.0
    dd, e = u1 @ w0, u2 @ w0
    sc, tc = (b * e - c * dd) / (a * c - b * b), (a * e - b * dd) / (a * c - b * b)
    assert abs(np.linalg.norm(w0 + sc * u1 - tc * u2) - d[i]) < 1e-9
    tiny = np.array([1e-9, 0, 1.0])
    assert np.isfinite(float(metrics.line_distance(z, [0, 0, 0], tiny, [0.1, 0, 0])))
    assert abs(float(metrics.line_distance(z, [0, 0, 0], tiny, [0.1, 0, 0])) - 0.1) < 1e-6


def test_metrics_of_a_zero_length_direction_are_nan():
    # A zero vector has no direction: its error must read as undefined, not as a perfect 0.
    z, o = np.array([0, 0, 1.0]), np.zeros(3)
    assert np.isnan(float(metrics.axis_angle_error_deg(o, z)))
    assert np.isnan(float(metrics.line_distance(z, o, o, o)))
    assert np.isnan(float(metrics.offset_at_point(o, o, z, o, [0.1, 0, 0])))
    # batched: only the zero row is NaN, and the jitted form agrees
    s = np.array([[0, 0, 1.0], [0, 0, 0], [1.0, 0, 0]])
    ang = np.asarray(jax.jit(metrics.axis_angle_error_deg)(s, np.tile(z, (3, 1))))
    np.testing.assert_allclose(ang[[0, 2]], [0, 90], atol=1e-5)
    assert np.isnan(ang[1])


def test_offset_at_point():
    z = np.array([0, 0, 1.0])
    tilted = _unit([0.1, 0, 1.0])
    # lines cross at the origin; 1 m up the true axis they are ~0.1 m apart
    off = float(metrics.offset_at_point(tilted, [0, 0, 0], z, [0, 0, 0], [0.05, 0, 1.0]))
    assert 0.09 < off < 0.1
    assert float(metrics.line_distance(tilted, [0, 0, 0], z, [0, 0, 0])) < 1e-12


# ----------------------------------------------------------------------- noise


def test_noise_statistics_and_rigidity():
    T = np.asarray(lie.exp_se3(np.zeros((400, 6))))
    T_n = np.asarray(noise.perturb_poses(jax.random.PRNGKey(0), T, 0.02, math.radians(10)))
    dp = T_n[:, :3, 3]
    assert abs(dp.std() - 0.02) < 0.002
    w = np.asarray(lie.log_so3(T_n[:, :3, :3]))
    assert abs(w.std() - math.radians(10)) < 0.015
    R = T_n[:, :3, :3]
    np.testing.assert_allclose(np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    T_c = np.asarray(noise.perturb_poses(jax.random.PRNGKey(0), T, 0.02, 0.0, rho=0.9))
    d = T_c[:, :3, 3]
    corr = np.corrcoef(d[1:, 0], d[:-1, 0])[0, 1]
    assert 0.8 < corr < 0.97 and abs(d.std() - 0.02) < 0.006
    # The paper's appendix levels 1-5, every value (a wrong one would mislabel the noise study).
    assert [round(lv.sigma_pos * 100, 6) for lv in noise.PAPER_LEVELS] == [1.0, 1.5, 2.0, 2.5, 3.0]
    assert [round(math.degrees(lv.sigma_rot), 6) for lv in noise.PAPER_LEVELS] == [2.5, 5.0, 7.5, 10.0, 12.5]
    # Both wrists get their own noise: the same draw on both would cancel in the relative motion.
    Ts = np.broadcast_to(np.eye(4), (400, 4, 4))
    left, right = noise.perturb_demo(jax.random.PRNGKey(0), Ts, Ts, 0.01, 0.05)
    rel = np.asarray(lie.inv_se3(left) @ right)
    assert abs(rel[:, :3, 3].std() - 0.01 * math.sqrt(2)) < 0.002
    with pytest.raises(ValueError, match="side"):
        noise.perturb_poses(jax.random.PRNGKey(0), T, 0.01, 0.01, side="up")


def test_estimate_noise_unbiased():
    _, _, T_rel, _ = _demo("revolute")
    keys = jax.random.split(jax.random.PRNGKey(3), 64)
    T_n = jax.vmap(noise.perturb_poses, in_axes=(0, None, None, None))(keys, T_rel, 0.02, math.radians(7.5))
    sp, sr = jax.vmap(extract.estimate_noise)(T_n)
    assert abs(float(sp.mean()) - 0.02) < 0.002
    assert abs(float(sr.mean()) - math.radians(7.5)) < math.radians(0.8)


def _push(length, seed, R0=np.eye(3)):
    """A straight push of ``length`` m under level-3 noise (the simulated cut demo's scale):
    ``(left, right, s_hat)``, the left hand still at the origin."""
    s = _unit([0.2, -0.1, -1.0])
    T0 = np.asarray(lie.make_se3(np.asarray(R0), np.array([0.05, 0.0, 0.1])), np.float64)
    theta = np.linspace(0.0, length, N)
    T_rel = np.asarray(screw.screw_waypoints(screw.kind_code("prismatic"), s, np.zeros(3), T0, theta))
    lv = noise.PAPER_LEVELS[2]
    T_n = np.asarray(noise.perturb_poses(jax.random.PRNGKey(seed), T_rel, lv.sigma_pos, lv.sigma_rot))
    return np.broadcast_to(np.eye(4), (N, 4, 4)), T_n, s


def test_short_noisy_push_is_prismatic_with_time_model_or_one_way_circle():
    """A 7 cm push under 2 cm / 7.5 deg noise (the simulated cut demo at level 3): with one
    free angle per frame and no constraint a small circle fits the scatter better by
    running round it back and forth, and revolute3d wins. Either prior keeps it a line:
    the joint coordinate as a smooth polynomial in time, or a circle that may only go one
    way (``monotone_tol``, the default); both together do best."""
    R0 = lie.rot_axis_angle(np.array([0.0, 1.0, 0.0]), 1.0)
    variants = {"both": {}, "smooth": dict(monotone_tol=None), "one_way": dict(theta_degree=None),
                "neither": dict(theta_degree=None, monotone_tol=None)}
    right = dict.fromkeys(variants, 0)
    for seed in range(8):
        left, T_n, _ = _push(0.072, 100 + seed, R0)
        for name, kw in variants.items():
            fit = extract.fit_screw(left, T_n, **kw)
            right[name] += fit.kind == "prismatic"
            if name == "both":
                phi = fit.fits["revolute3d"].theta  # the losing circle still goes one way
                assert np.all(np.diff(phi) > -3 * 0.05), phi
    # Measured (float64): both 7/8, smooth 6/8, one-way 7/8, neither 2/8 (docs/extraction.md).
    assert right["both"] >= 7 and right["smooth"] >= 6 and right["one_way"] >= 6, right
    assert right["neither"] <= 3, right  # the failure both priors exist for
    assert extract.n_params("revolute3d", N, 5) == 15 and extract.n_params("revolute3d", N, None) == N + 9
    with pytest.raises(ValueError, match="theta_degree"):
        extract.fit_screw(left, T_n, theta_degree=0)
    with pytest.raises(ValueError, match="monotone_tol"):
        extract.fit_screw(left, T_n, monotone_tol=-1.0)


def test_axis_uncertainty_tracks_the_real_spread():
    """The bootstrap spread of a fitted push is wide for a short push and narrow for a long
    one, and within a factor 2 of how far fits of repeated demos actually scatter."""
    errs, boots = {}, {}
    for length in (0.07, 0.30):
        e, b = [], []
        for seed in range(10):
            left, T_n, s = _push(length, 200 + seed)
            fit = extract.fit_screw(left, T_n)
            u = extract.axis_uncertainty(fit, kind="prismatic", n_samples=32)
            assert u.position_m == 0.0 and u.n_samples == 32
            e.append(math.acos(min(1.0, abs(float(np.dot(fit.fits["prismatic"].s_hat, s))))))
            b.append(u.direction_rad)
        errs[length], boots[length] = math.sqrt(np.mean(np.square(e))), float(np.mean(b))
    assert boots[0.07] > 2.5 * boots[0.30]
    for length in errs:
        assert 0.5 < boots[length] / errs[length] < 2.0, (length, boots[length], errs[length])


def test_axis_uncertainty_revolute_position_and_errors():
    left, right, _, _ = _demo("revolute")
    T_rel = extract.relative_motion(left, right)
    T_n = np.asarray(noise.perturb_poses(jax.random.PRNGKey(3), T_rel, 0.01, math.radians(2.5)))
    fit = extract.fit_screw(left, left @ T_n)
    u = extract.axis_uncertainty(fit, kind="revolute", n_samples=16, seed=1)
    assert 0.0 < u.direction_rad < math.radians(10) and 0.0 < u.position_m < 0.02
    assert extract.axis_uncertainty(fit, kind="revolute", n_samples=16, seed=1) == u  # seeded
    with pytest.raises(ValueError, match="kind"):
        extract.axis_uncertainty(fit, kind="helical")
    with pytest.raises(ValueError, match="n_samples"):
        extract.axis_uncertainty(fit, n_samples=1)
