"""Session 10 scratch check (diagnostics, not part of the method). Usage: TASK TILT_DEG SHIFT_M.
Feasibility: does a screw fitted to the hands' achieved (proprioceptive) motion during a
failed episode land nearer the true axis than the commanded one?"""
import sys, numpy as np, jax, jax.numpy as jnp
from tasks import get_task
from tasks.base import world_to_sim
from screwjax import execute as ex, extract
from screwjax.engines import valid_until_diverged
from screwjax.finetune import axis_errors
from screwjax.lie import rot_axis_angle
import mujoco

def quat_mat(q):
    m = np.zeros(9); mujoco.mju_quat2Mat(m, q); return m.reshape(3, 3)

name = sys.argv[1]; tilt = float(sys.argv[2]); shift = float(sys.argv[3])
task = get_task(name)
rng = np.random.default_rng(0)
eng = ex._task_engine(task, 0, "c"); m = eng.m
adr = lambda n: int(m.joint(n).qposadr[0])
for trial in range(6):
    pose = task.sample_pose(rng)
    t = task.true_action(pose)
    s = np.asarray(t.s_hat); n = np.cross(s, rng.normal(size=3)); n /= np.linalg.norm(n)
    s2 = np.asarray(rot_axis_angle(n, np.radians(tilt))) @ s
    n2 = np.cross(s2, rng.normal(size=3)); n2 /= np.linalg.norm(n2)
    a = t.replace(s_hat=jnp.asarray(s2, jnp.float32), q=jnp.asarray(np.asarray(t.q) + shift * n2, jnp.float32))
    plans = ex.make_plans(task, a, [pose])
    qpos, ctrl = jax.tree.map(np.asarray, eng._controls(plans))
    d = mujoco.MjData(m); d.qpos[:] = qpos[0]; d.qvel[:] = 0
    ns = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    st0 = np.zeros((1, ns)); mujoco.mj_getState(m, d, st0[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state, sd = eng._pool.rollout(m, eng._datas, st0, ctrl.astype(np.float64), control_spec=eng.spec)
    tm = task.timing
    rec = np.arange(tm.nrecord) * tm.record_every + tm.record_every - 1
    tr = ex.Trace(jnp.asarray(sd[:, rec], jnp.float32), jnp.asarray(valid_until_diverged(state[:, :, 0], state)[:, rec]))
    sig = ex.score(task, tr)
    stop = int(sig.stop_record[0]); r0 = tm.manip_start // tm.record_every
    qp = state[0][rec][:, 1:1 + m.nq]
    X = np.linalg.inv(world_to_sim(pose))  # sim -> world
    def T(nm, k):
        a0 = adr(nm); M = np.eye(4); M[:3, :3] = quat_mat(qp[k, a0 + 3:a0 + 7]); M[:3, 3] = qp[k, a0:a0 + 3]; return X @ M
    ks = list(range(r0, stop + 1))
    L = np.stack([T("l_free", k) for k in ks]); Rr = np.stack([T("r_free", k) for k in ks])
    e0 = axis_errors(task, s2, np.asarray(a.q), pose)
    try:
        fit = extract.fit_screw(L, Rr, prior={task.kind: 1.0}, sigma_pos=1e-3, sigma_rot=np.radians(0.2))
        sf, qf = fit.axis_world(); e1 = axis_errors(task, sf, qf, pose)
        th = fit.theta; msg = f"fit {e1[0]:.2f} deg {e1[1]:.2f} cm  motion {th[-1]-th[0]:.3f}"
    except ValueError as err:
        msg = f"fit refused: {err}"
    print(f"{name} trial {trial}: cmd {e0[0]:.2f} deg {e0[1]:.2f} cm, failure {int(sig.failure[0])} wp {int(sig.waypoints[0])} "
          f"success {bool(sig.success[0])} records {len(ks)}; {msg}")
