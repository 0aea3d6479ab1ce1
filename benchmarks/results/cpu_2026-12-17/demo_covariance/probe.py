"""Scratch check (session 13): would the demo bootstrap's *full* covariance start CEM better than
per-component spreads? Level-3 demos, 12 poses a task (rng seed 7), 32 bootstrap refits each
(the refits of `screwjax.extract.axis_uncertainty`). Per task:

- ratio: sqrt of the eigenvalue ratio of the 2x2 covariance of the refits' direction tilt
  (1 = isotropic), median over the poses;
- |cos|: alignment of the fit's real tilt error (truth - fit) with the covariance's major axis,
  mean (random directions give 2/pi = 0.64);
- chi2 full / chi2 diag: squared Mahalanobis distance of the real error under the full
  covariance and under its diagonal (tilt 2-D for every kind; tilt + line offset 4-D for the
  revolute kinds), median. A full covariance that knew where the error lies would make the
  first clearly smaller than the second;
- corr: largest |correlation| between a tilt and an offset component (revolute kinds), mean.

Run from the repository root: PYTHONPATH=. python benchmarks/results/cpu_2026-12-17/demo_covariance/probe.py
"""
import numpy as np, jax, jax.numpy as jnp
from tasks import get_task, TASKS
from tasks.demo import simulated_demo
from screwjax.extract import fit_screw, _refit_spread


def tangent_basis(s):
    a = np.array([1.0, 0, 0]) if abs(s[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(s, a); u /= np.linalg.norm(u)
    return u, np.cross(s, u)


def coords(s0, q0, S, Q):
    """tilt (2, rad) and line offset (2, m) of lines (S, Q) about (s0, q0), in a basis normal to s0"""
    u, v = tangent_basis(s0)
    S = S * np.sign(S @ s0)[:, None]
    foot = Q - ((Q - q0) @ s0)[:, None] * S  # near where the line crosses the plane through q0
    return np.concatenate([np.stack([S @ u, S @ v], 1), np.stack([(foot - q0) @ u, (foot - q0) @ v], 1)], 1)


def chi2(e, C):
    return float(e @ np.linalg.solve(C, e))


rng = np.random.default_rng(7)
keys = jax.random.split(jax.random.PRNGKey(0), 32)
print("task          kind        tilt err  ratio  |cos|  chi2 tilt full/diag  chi2 4-D full/diag  corr")
for name in TASKS:
    task = get_task(name)
    rows = []
    for i in range(12):
        pose = task.sample_pose(rng)
        L, R = simulated_demo(task, pose, 3, rng)
        fit = fit_screw(L, R)
        kf = fit.fits[fit.kind]
        with jax.default_matmul_precision("highest"):
            S, Q = _refit_spread(keys, jnp.asarray(kf.model, jnp.float32), jnp.asarray(kf.sigma_pos, jnp.float32),
                                 jnp.asarray(kf.sigma_rot, jnp.float32), fit.kind, fit.config)
        Rw, pw = fit.T_left0[:3, :3], fit.T_left0[:3, 3]
        S = np.asarray(S, np.float64) @ Rw.T
        S /= np.linalg.norm(S, axis=1, keepdims=True)
        Q = np.asarray(Q, np.float64) @ Rw.T + pw
        s0, q0 = fit.axis_world()
        s0 = s0 / np.linalg.norm(s0)
        tr = task.true_action(pose)
        C = coords(s0, q0, S, Q)
        e = coords(s0, q0, np.asarray(tr.s_hat, np.float64)[None], np.asarray(tr.q, np.float64)[None])[0]
        Sig = C.T @ C / len(C)  # about the fit: the bootstrap is centred on it
        w, V = np.linalg.eigh(Sig[:2, :2])
        r = dict(err=np.degrees(np.linalg.norm(e[:2])), ratio=np.sqrt(w[1] / w[0]),
                 cos=abs(e[:2] @ V[:, 1]) / np.linalg.norm(e[:2]),
                 t_full=chi2(e[:2], Sig[:2, :2]), t_diag=chi2(e[:2], np.diag(np.diag(Sig[:2, :2]))))
        if fit.kind != "prismatic":
            corr = Sig / np.sqrt(np.outer(np.diag(Sig), np.diag(Sig)))
            r.update(f_full=chi2(e, Sig), f_diag=chi2(e, np.diag(np.diag(Sig))), corr=np.abs(corr[:2, 2:]).max())
        rows.append((fit.kind, r))
    kinds = sorted({k for k, _ in rows})
    g = lambda k, f=np.median: f([r[k] for _, r in rows if k in r]) if any(k in r for _, r in rows) else float("nan")
    print(f"{name:13s} {'/'.join(kinds):11s} {g('err', np.mean):6.1f} deg {g('ratio'):5.2f}  {g('cos', np.mean):.2f}"
          f"  {g('t_full'):8.2f} / {g('t_diag'):5.2f}      {g('f_full'):8.2f} / {g('f_diag'):5.2f}    {g('corr', np.mean):.2f}",
          flush=True)
