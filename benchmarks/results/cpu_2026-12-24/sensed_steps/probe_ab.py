import time, sys, numpy as np, jax, jax.numpy as jnp
from mujoco import mjx
from screwjax import cli
cli.setup_jax()
import tasks
from screwjax.execute import make_plans
from screwjax.engines import MJXEngine, state_is_sane, _initial_qpos
from screwjax.episode import controls_at
from tasks import gripper

class OldEngine(MJXEngine):
    def _one(self, plan):
        tm, mx = self.timing, self.mx
        d = mjx.make_data(mx)
        d = d.replace(qpos=_initial_qpos(self.m, plan, self.finger_open).astype(d.qpos.dtype))
        c0 = controls_at(plan, 0, tm, self.finger_open)
        d = d.replace(mocap_pos=c0.mocap_pos, mocap_quat=c0.mocap_quat, ctrl=c0.ctrl)
        d = mjx.forward(mx, d)
        def step(d, t):
            c = controls_at(plan, t, tm, self.finger_open)
            d = d.replace(ctrl=c.ctrl, mocap_pos=c.mocap_pos, mocap_quat=c.mocap_quat)
            return mjx.step(mx, d), None
        def record(d, r):
            ts = r * tm.record_every + jnp.arange(tm.record_every)
            d, _ = jax.lax.scan(step, d, ts)
            ok = state_is_sane(d.qpos, d.qvel, d.qacc)
            return d, (d.sensordata, ok)
        _, (sd, ok) = jax.lax.scan(record, d, jnp.arange(tm.nrecord))
        return sd, ok

name = sys.argv[1]; B = int(sys.argv[2]); reps = int(sys.argv[3])
task = tasks.get_task(name); m = task.model(0)
rng = np.random.default_rng(0)
poses = [task.sample_pose(rng) for _ in range(B)]
acts = [task.true_action(p) for p in poses]
a = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *acts)
plans = make_plans(task, a, poses)
E = {"old": OldEngine(m, task.timing, gripper.FINGER_OPEN, chunk=None), "new": MJXEngine(m, task.timing, gripper.FINGER_OPEN, chunk=None)}
out, T = {}, {"old": [], "new": []}
for k, e in E.items():
    t0 = time.time(); out[k] = np.asarray(e._run(plans)[0]); print(k, "first call %.1f s" % (time.time() - t0), flush=True)
for _ in range(reps):
    for k, e in E.items():
        t0 = time.time(); e._run(plans)[0].block_until_ready(); T[k].append(time.time() - t0)
for k in T:
    print(k, "B=%d min %.3f median %.3f s" % (B, min(T[k]), float(np.median(T[k]))), ["%.2f" % x for x in T[k]])
print("max abs diff of the traces", np.abs(out["old"] - out["new"]).max())
