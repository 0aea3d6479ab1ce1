"""SE(3)/SO(3) math of screwjax.lie against closed forms and SciPy (expm/logm)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import expm, logm

from screwjax import lie as _lie


class _Jitted:
    """screwjax.lie with every function jitted: eager dispatch of their many small ops
    costs seconds per call on a 2-core CPU, one compile per shape is far cheaper."""

    def __getattr__(self, name):
        return jax.jit(getattr(_lie, name))


lie = _Jitted()


@pytest.fixture(params=["float32", "float64"])
def dtype(request):
    """Run a test in float32 and, with x64 enabled, in float64."""
    if request.param == "float64":
        with jax.enable_x64(True):
            yield np.float64
    else:
        yield np.float32


def _hat(w):
    """Plain numpy skew matrix (the reference the SciPy comparisons use)."""
    x, y, z = w
    return np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]], np.float64)


def _hat6(xi):
    out = np.zeros((4, 4))
    out[:3, :3] = _hat(xi[:3])
    out[:3, 3] = xi[3:]
    return out


def _tol(dtype):
    return 1e-10 if dtype == np.float64 else 2e-5


def _rotvecs(rng, n=40):
    """Random rotation vectors, plus angles near 0 and near pi."""
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, n - 16), [0.0, 1e-9, 1e-6, 1e-4, 9e-4, 1.1e-3, 0.01, 0.1],
                             np.pi - np.array([0.0, 1e-7, 1e-5, 1e-3, 0.01, 0.1, 0.5, 1.0])])
    return axes * angles[:, None]


def test_hat_vee_roundtrip(dtype):
    rng = np.random.default_rng(0)
    w = rng.normal(size=(10, 3)).astype(dtype)
    W = lie.hat_so3(w)
    assert W.dtype == dtype
    np.testing.assert_allclose(lie.vee_so3(W), w, atol=_tol(dtype))
    u = rng.normal(size=(10, 3))
    np.testing.assert_allclose(np.einsum("kij,kj->ki", W, u), np.cross(w, u), atol=1e-5)
    xi = rng.normal(size=(10, 6)).astype(dtype)
    np.testing.assert_allclose(lie.vee_se3(lie.hat_se3(xi)), xi, atol=_tol(dtype))


def test_exp_so3_matches_scipy_and_rodrigues(dtype):
    rng = np.random.default_rng(1)
    w = _rotvecs(rng).astype(dtype)
    R = np.asarray(lie.exp_so3(w), np.float64)
    for wi, Ri in zip(w.astype(np.float64), R):
        np.testing.assert_allclose(Ri, expm(_hat(wi)), atol=5 * _tol(dtype))
    np.testing.assert_allclose(np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=5 * _tol(dtype))
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=5 * _tol(dtype))


def test_log_so3_inverts_exp_near_0_and_pi(dtype):
    rng = np.random.default_rng(2)
    w = _rotvecs(rng)
    R = lie.exp_so3(w.astype(dtype))
    w2 = np.asarray(lie.log_so3(R), np.float64)
    assert np.isfinite(w2).all()
    np.testing.assert_allclose(np.linalg.norm(w2, axis=1), np.linalg.norm(w, axis=1), atol=1e-3 if dtype == np.float32 else 1e-7)
    # At exactly pi the sign of the axis is ambiguous: compare the rotations instead.
    np.testing.assert_allclose(np.asarray(lie.exp_so3(w2.astype(dtype))), np.asarray(R), atol=1e-4 if dtype == np.float32 else 1e-9)
    ok = np.linalg.norm(w, axis=1) < np.pi - 1e-3
    np.testing.assert_allclose(w2[ok], w[ok], atol=1e-4 if dtype == np.float32 else 1e-8)


def test_log_so3_matches_scipy_logm(dtype):
    rng = np.random.default_rng(3)
    w = _rotvecs(rng)
    w = w[np.linalg.norm(w, axis=1) < np.pi - 1e-2][::2]  # logm's branch is unique below pi
    R = np.stack([expm(_hat(wi)) for wi in w])
    W = np.asarray(lie.log_so3(R.astype(dtype)), np.float64)
    for Ri, wi in zip(R, W):
        np.testing.assert_allclose(_hat(wi), np.real(logm(Ri)), atol=1e-4 if dtype == np.float32 else 1e-8)


def test_exp_log_se3_vs_scipy(dtype):
    rng = np.random.default_rng(4)
    w = _rotvecs(rng, 24)
    v = rng.normal(size=w.shape) * 0.3
    xi = np.concatenate([w, v], 1)
    T = np.asarray(lie.exp_se3(xi.astype(dtype)), np.float64)
    for xii, Ti in zip(xi, T):
        np.testing.assert_allclose(Ti, expm(_hat6(xii)), atol=1e-4 if dtype == np.float32 else 1e-9)
    xi2 = np.asarray(lie.log_se3(T.astype(dtype)), np.float64)
    assert np.isfinite(xi2).all()
    np.testing.assert_allclose(np.asarray(lie.exp_se3(xi2.astype(dtype))), T, atol=2e-4 if dtype == np.float32 else 1e-8)
    ok = np.linalg.norm(w, axis=1) < np.pi - 1e-2
    for Ti, x2 in zip(T[ok][::2], xi2[ok][::2]):
        np.testing.assert_allclose(_hat6(x2), np.real(logm(Ti)), atol=1e-3 if dtype == np.float32 else 1e-7)


def test_exp_se3_keeps_full_precision_just_above_the_series_switch(dtype):
    # (1 - cos t) / t^2 and (t - sin t) / t^3 cancel in float32 just above 1e-3 rad: computed
    # directly they put ~6e-5 m into the translation of a unit twist. Tilts of 0.06-17 deg.
    rng = np.random.default_rng(5)
    angles = np.array([9e-4, 1.0001e-3, 1.05e-3, 2e-3, 1e-2, 0.1, 0.2999, 0.3001, 1.0, 3.0])
    axes = rng.normal(size=(angles.size, 3))
    w = axes / np.linalg.norm(axes, axis=1, keepdims=True) * angles[:, None]
    xi = np.concatenate([w, rng.normal(size=w.shape)], 1)
    T = np.asarray(lie.exp_se3(xi.astype(dtype)), np.float64)
    for xii, Ti in zip(xi, T):
        np.testing.assert_allclose(Ti, expm(_hat6(xii)), atol=1e-6 if dtype == np.float32 else 1e-13)


def test_adjoint_identity(dtype):
    """Ad_T xi = vee(T hat(xi) T^-1) for random T and xi."""
    rng = np.random.default_rng(5)
    T = lie.exp_se3(rng.normal(size=(8, 6)).astype(dtype))
    xi = rng.normal(size=(8, 6)).astype(dtype)
    lhs = np.einsum("kij,kj->ki", lie.adjoint(T), xi)
    rhs = lie.vee_se3(T @ lie.hat_se3(xi) @ lie.inv_se3(T))
    np.testing.assert_allclose(lhs, rhs, atol=1e-4 if dtype == np.float32 else 1e-10)


def test_inv_and_make_se3(dtype):
    rng = np.random.default_rng(6)
    T = lie.exp_se3(rng.normal(size=(5, 6)).astype(dtype))
    np.testing.assert_allclose(np.asarray(T @ lie.inv_se3(T)), np.broadcast_to(np.eye(4), (5, 4, 4)), atol=1e-5)
    np.testing.assert_allclose(lie.make_se3(T[:, :3, :3], T[:, :3, 3]), T, atol=0)
    R = lie.rot_axis_angle(jnp.array([0.0, 0.0, 2.0], dtype), jnp.asarray(np.pi / 2, dtype))
    np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-6)


def test_log_so3_of_half_turns_about_the_coordinate_axes():
    """Near pi the axis comes from R's largest diagonal entry: rotations about x, y or z (a
    hand turned upside down) are where a wrong pick shows, and random axes rarely are."""
    w = np.array([ax * th for ax in np.eye(3) for th in (2.5, np.pi - 1e-2, np.pi)])  # (9, 3), batched
    R = _lie.exp_so3(jnp.asarray(w, jnp.float32))
    np.testing.assert_allclose(_lie.exp_so3(_lie.log_so3(R)), R, atol=1e-5)
    np.testing.assert_allclose(np.abs(np.asarray(_lie.log_so3(R))), w, atol=1e-3)
