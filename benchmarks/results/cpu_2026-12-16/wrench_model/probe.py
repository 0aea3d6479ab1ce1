"""Scratch: does the sensed wrench vector at early waypoints tell where the axis is?
Per trial: init = truth tilted TILT deg and shifted SHIFT m; N candidates around init;
fit wrench ~ A eps + c over them; eps* = argmin |A eps + c|^2 + lam |eps/sig|^2."""
import sys, numpy as np, jax, jax.numpy as jnp
from tasks import get_task
from screwjax import execute as ex
from screwjax.episode import mat_from_quat
from screwjax.finetune import axis_errors
from screwjax.lie import rot_axis_angle
from screwjax.reward import WRENCH_LENGTH
from screwjax.screw import normalize

name = sys.argv[1]; tilt = float(sys.argv[2]); shift = float(sys.argv[3]); N = int(sys.argv[4]); WP = int(sys.argv[5])
task = get_task(name); lay = task.layout(0); tm = task.timing
rng = np.random.default_rng(int(sys.argv[6]) if len(sys.argv) > 6 else 0)
wpr = np.asarray(tm.record_waypoint())
tare = tm.manip_start // tm.record_every - 1

def wvec(tr):
    tr = np.asarray(tr, np.float64)
    F = tr[..., list(lay.force)]; tau = tr[..., list(lay.torque)]
    R = np.asarray(mat_from_quat(jnp.asarray(tr[..., list(lay.ft_quat)])), np.float64)
    f0 = np.asarray(lay.payload_force); c = np.asarray(lay.payload_com)
    f0s = np.einsum("...ji,j->...i", R, f0)
    Fw = np.einsum("...ij,...j->...i", R, F - f0s); tw = np.einsum("...ij,...j->...i", R, tau - np.cross(c, f0s))
    Fw -= Fw[:, tare:tare + 1]; tw -= tw[:, tare:tare + 1]
    return np.concatenate([Fw, tw / WRENCH_LENGTH], -1)  # (B, R, 6) N

def run(s, q, t, pose):
    B = len(s)
    a = t.replace(s_hat=jnp.asarray(s, jnp.float32), q=jnp.asarray(q, jnp.float32),
                  g_l=jnp.broadcast_to(t.g_l, (B, 3)), g_r=jnp.broadcast_to(t.g_r, (B, 3)))
    plans = ex.make_plans(task, a, [pose] * B)
    tr = ex.rollout_plans(task, plans, 0, "c")
    sig = jax.tree.map(np.asarray, ex.score(task, tr))
    return sig, wvec(tr.sensordata)

sig_s, sig_q = 0.05, 0.01
import os; PERP = int(os.environ.get('PERP', '1')); TR = float(os.environ.get('TR', '2'))
for trial in range(4):
    pose = task.sample_pose(rng); t = task.true_action(pose)
    s = np.asarray(t.s_hat, np.float64); n = np.cross(s, rng.normal(size=3)); n /= np.linalg.norm(n)
    s0 = np.asarray(rot_axis_angle(jnp.asarray(n), np.radians(tilt))) @ s
    n2 = np.cross(s0, rng.normal(size=3)); n2 /= np.linalg.norm(n2)
    q0 = np.asarray(t.q) + shift * n2
    sc = np.array([sig_s] * 3 + [sig_q] * 3)
    eps = rng.normal(size=(N, 6)) * sc; eps[0] = 0
    S = np.asarray(normalize(jnp.asarray(s0 + eps[:, :3]))); Q = q0 + eps[:, 3:]
    sig, W = run(S, Q, t, pose)
    # feature: wrench vector at the last record of waypoint WP (episodes that got there)
    rec = int(np.max(np.where(wpr == WP)[0]))
    ok = sig.stop_record >= rec
    Y = W[:, rec].copy()
    if PERP:
        gr = np.asarray(t.g_r, np.float64)
        for i in range(N):
            v = np.array(S[i] if task.kind == "prismatic" else np.cross(S[i], gr - Q[i]))
            v /= np.linalg.norm(v)
            Y[i, :3] -= (Y[i, :3] @ v) * v
            Y[i, 3:] -= (Y[i, 3:] @ S[i]) * S[i]
    X = np.concatenate([eps / sc, np.ones((N, 1))], 1)[ok]; Y = Y[ok]
    lam = 0.3
    # ridge fit of Y = X beta
    beta = np.linalg.solve(X.T @ X + lam * np.diag([1] * 6 + [0]), X.T @ Y)  # (7, 6)
    A, c = beta[:6].T, beta[6]
    # eps* minimising |A z + c|^2 + lam2 |z|^2 (z in sigma units)
    lam2 = 0.05 * np.trace(A.T @ A) / 6
    z = -np.linalg.solve(A.T @ A + lam2 * np.eye(6), A.T @ c)
    z = z * min(1.0, TR / max(np.linalg.norm(z), 1e-9))  # trust region 3 sigma
    e_star = z * sc
    s1 = np.asarray(normalize(jnp.asarray(s0 + e_star[:3]))); q1 = q0 + e_star[3:]
    sig1, _ = run(s1[None], q1[None], t, pose)
    zt = np.concatenate([s - s0, np.asarray(t.q) - q0]) / sc
    sigt, Wt = run(s[None], np.asarray(t.q)[None], t, pose)
    wt = Wt[0, rec].copy()
    if PERP:
        v = np.array(s if task.kind == "prismatic" else np.cross(s, np.asarray(t.g_r) - np.asarray(t.q))); v /= np.linalg.norm(v)
        wt[:3] -= (wt[:3] @ v) * v; wt[3:] -= (wt[3:] @ s) * s
    print(f"   truth |Wperp| {np.linalg.norm(wt):.2f} model at truth {np.linalg.norm(A @ zt + c):.2f} |zt| {np.linalg.norm(zt):.2f} |z*| {np.linalg.norm(z):.2f} wt {np.round(wt,1)}")
    order = np.lexsort((sig.mean_wrench, -sig.waypoints)); b = order[0]
    r2 = 1 - np.sum((Y - X @ beta) ** 2) / np.sum((Y - Y.mean(0)) ** 2)
    e0 = axis_errors(task, s0, q0, pose); eb = axis_errors(task, S[b], Q[b], pose); e1 = axis_errors(task, s1, q1, pose)
    print(f"{name} t{trial}: used {ok.sum()}/{N} R2 {r2:.2f} |c| {np.linalg.norm(c):.2f} | init {e0[0]:.1f}d {e0[1]:.2f}cm wp {sig.waypoints[0]} "
          f"| best {eb[0]:.1f}d {eb[1]:.2f}cm wp {sig.waypoints[b]} succ {sig.success.sum()} "
          f"| fit {e1[0]:.1f}d {e1[1]:.2f}cm wp {sig1.waypoints[0]} succ {bool(sig1.success[0])}", flush=True)
