"""Screw axes <-> twists and waypoint generation (screwjax.screw)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from screwjax import lie, screw


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


@pytest.fixture(autouse=True)
def x64():
    with jax.enable_x64(True):
        yield


def test_screw_twist_roundtrip_random():
    rng = np.random.default_rng(0)
    for _ in range(20):
        s = _unit(rng.normal(size=3))
        q = rng.normal(size=3)
        h = rng.uniform(-0.5, 0.5)
        theta = rng.uniform(0.1, 3.0)
        S = screw.screw_to_twist(s, q, h)
        s2, q2, h2, t2 = screw.twist_to_screw(S * theta)
        np.testing.assert_allclose(s2, s, atol=1e-12)
        np.testing.assert_allclose(t2, theta, atol=1e-12)
        np.testing.assert_allclose(h2, h, atol=1e-12)
        # q2 is the point of the line nearest the origin: on the same line as q.
        np.testing.assert_allclose(np.cross(np.asarray(q2) - q, s), 0, atol=1e-12)
        np.testing.assert_allclose(np.dot(q2, s), 0, atol=1e-12)


def test_prismatic_twist_roundtrip():
    s = _unit([1.0, 2.0, -0.5])
    s2, q2, h2, t2 = screw.twist_to_screw(screw.prismatic_twist(s) * 0.2)
    np.testing.assert_allclose(s2, s, atol=1e-12)
    np.testing.assert_allclose(t2, 0.2, atol=1e-12)
    assert np.isinf(h2)


def test_exp_of_revolute_twist_rotates_about_line():
    """exp([S] theta) is the rotation by theta about the line (s, q): p' = q + R (p - q)."""
    s, q = _unit([0.3, -0.2, 1.0]), np.array([0.1, 0.2, -0.3])
    theta = 1.3
    T = np.asarray(lie.exp_se3(screw.screw_to_twist(s, q) * theta))
    R = np.asarray(lie.rot_axis_angle(s, theta))
    p = np.array([0.5, -0.1, 0.2])
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(T[:3, :3] @ p + T[:3, 3], q + R @ (p - q), atol=1e-12)


@pytest.mark.parametrize("kind", screw.KINDS)
def test_waypoints_closed_form(kind):
    s, q = _unit([0.1, 0.2, 1.0]), np.array([0.05, -0.02, 0.1])
    R0 = np.asarray(lie.rot_axis_angle(np.array([1.0, 0, 0]), 2.0))
    p0 = np.array([0.12, 0.03, 0.2])
    T0 = np.asarray(lie.make_se3(R0, p0))
    theta = np.linspace(0, 3.5, 8)
    W = np.asarray(screw.screw_waypoints(screw.kind_code(kind), s, q, T0, theta))
    for t, Tk in zip(theta, W):
        Rt = np.asarray(lie.rot_axis_angle(s, t))
        if kind == "prismatic":
            np.testing.assert_allclose(Tk[:3, :3], R0, atol=1e-12)
            np.testing.assert_allclose(Tk[:3, 3], p0 + t * s, atol=1e-12)
        else:
            np.testing.assert_allclose(Tk[:3, 3], q + Rt @ (p0 - q), atol=1e-12)
            np.testing.assert_allclose(Tk[:3, :3], R0 if kind == "revolute3d" else Rt @ R0, atol=1e-12)
    np.testing.assert_allclose(W[0], T0, atol=1e-12)


def test_transform_axis_and_kind_code():
    T = np.asarray(lie.exp_se3(np.array([0.1, -0.4, 0.3, 0.5, 0.2, -0.1])))
    s, q = _unit([0, 1.0, 1.0]), np.array([0.1, 0.0, 0.2])
    sa, qa = screw.transform_axis(T, s, q)
    np.testing.assert_allclose(sa, T[:3, :3] @ s, atol=1e-12)
    np.testing.assert_allclose(qa, T[:3, :3] @ q + T[:3, 3], atol=1e-12)
    assert screw.kind_code("revolute3d") == 2
    with pytest.raises(ValueError, match="accepted"):
        screw.kind_code("helical")


@pytest.mark.parametrize("kind, ncells", [("revolute", 6), ("prismatic", 3)])
def test_perturbation_grid_tilts_and_shifts_exactly(kind, ncells):
    from screwjax.screw import ScrewAction, perturbation_grid
    s = np.array([0.0, 0.6, 0.8])
    true = ScrewAction(g_l=jnp.zeros(3), g_r=jnp.ones(3), s_hat=jnp.asarray(s, jnp.float32),
                       q=jnp.asarray([0.1, 0.2, 0.3], jnp.float32), kind=kind)
    act, cells = perturbation_grid(true, [0.0, 3.0, 10.0], [0.0, 2.0], 4, np.random.default_rng(0))
    assert act.s_hat.shape == (4 * ncells, 3) and len(cells) == 4 * ncells and act.kind == kind
    offs = [0.0, 2.0] if kind == "revolute" else [0.0]
    assert cells[::4] == [(a, d) for a in (0.0, 3.0, 10.0) for d in offs]  # cell-major
    for (ang, off), s2, q2 in zip(cells, np.asarray(act.s_hat), np.asarray(act.q)):
        assert np.degrees(np.arccos(np.clip(s2 @ s, -1, 1))) == pytest.approx(ang, abs=0.05)
        dq = q2 - np.array([0.1, 0.2, 0.3])
        assert 100 * np.linalg.norm(dq) == pytest.approx(off, abs=1e-4) and abs(dq @ s) < 1e-6
    np.testing.assert_array_equal(np.asarray(act.g_r), np.ones(3))


def test_perturbation_grid_pivots_about_the_grasp():
    # q sits 0.5 m along the axis from the grasp's foot: a tilt about q moves the line at the
    # hand by ~0.5 m x sin(tilt); a tilt about the grasp's foot does not move it there.
    from screwjax.metrics import offset_at_point
    from screwjax.screw import ScrewAction, perturbation_grid
    true = ScrewAction(g_l=jnp.zeros(3), g_r=jnp.asarray([0.1, 0.0, 0.0]), s_hat=jnp.asarray([0.0, 0.0, 1.0]),
                       q=jnp.asarray([0.0, 0.0, 0.5]), h=jnp.asarray(0.01), kind="revolute")
    at = {}
    for pivot in ("axis", "grasp"):
        act, _ = perturbation_grid(true, [6.0], [0.0], 8, np.random.default_rng(0), pivot)
        at[pivot] = np.asarray(offset_at_point(act.s_hat, act.q, true.s_hat, true.q, true.g_r))
        assert float(act.h) == 0.01  # the rest of the action is kept
    np.testing.assert_allclose(at["axis"], 0.5 * np.sin(np.radians(6.0)), rtol=1e-3)
    np.testing.assert_allclose(at["grasp"], 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="pivot"):
        perturbation_grid(true, [6.0], [0.0], 1, np.random.default_rng(0), "hand")


def test_axis_errors_keep_float32_precision_near_zero():
    from screwjax import metrics
    for deg in (0.01, 0.1, 2.0):
        t = np.radians(deg)
        s2 = jnp.asarray([np.sin(t), 0.0, -np.cos(t)], jnp.float32)  # sign ignored
        assert float(metrics.axis_angle_error_deg(jnp.asarray([0.0, 0.0, 1.0]), s2)) == pytest.approx(deg, rel=1e-3)
    # Nearly parallel lines 1 cm apart, 0.5 m from the origin: float32 against float64.
    rng = np.random.default_rng(0)
    for _ in range(50):
        s1 = rng.normal(size=3)
        s1 /= np.linalg.norm(s1)
        n = np.cross(s1, rng.normal(size=3))
        n /= np.linalg.norm(n)
        s2 = np.cos(1e-5) * s1 + 1e-5 * np.cross(n, s1)
        q1 = 0.5 * rng.normal(size=3)
        q2 = q1 + 0.01 * n
        f = [np.float32(x) for x in (s1, q1, s2, q2)]
        c = np.cross(f[0].astype(float) / np.linalg.norm(f[0]), f[2].astype(float) / np.linalg.norm(f[2]))
        exact = abs((f[3].astype(float) - f[1].astype(float)) @ c) / np.linalg.norm(c)
        assert abs(float(metrics.line_distance(*f)) - exact) < 1e-3
