import time, sys, numpy as np, jax, jax.numpy as jnp
from mujoco import mjx
import tasks
from screwjax.execute import make_plans
from screwjax.engines import MJXEngine, state_is_sane, _initial_qpos
from screwjax.episode import controls_at
from tasks import gripper

class Outer(MJXEngine):
    """scan of vmapped steps instead of vmap of a scan"""
    def _batched(self, plans):
        tm, mx = self.timing, self.mx
        def init(plan):
            d = mjx.make_data(mx)
            d = d.replace(qpos=_initial_qpos(self.m, plan, self.finger_open).astype(d.qpos.dtype))
            c0 = controls_at(plan, 0, tm, self.finger_open)
            d = d.replace(mocap_pos=c0.mocap_pos, mocap_quat=c0.mocap_quat, ctrl=c0.ctrl)
            return mjx.forward(mx, d)
        def one_step(plan, d, t):
            c = controls_at(plan, t, tm, self.finger_open)
            d = d.replace(ctrl=c.ctrl, mocap_pos=c.mocap_pos, mocap_quat=c.mocap_quat)
            return mjx.step(mx, d)
        vstep = jax.vmap(one_step, (0, 0, None))
        d = jax.vmap(init)(plans)
        def step(d, t):
            return vstep(plans, d, t), None
        def record(d, r):
            ts = r * tm.record_every + jnp.arange(tm.record_every)
            d, _ = jax.lax.scan(step, d, ts)
            ok = jax.vmap(state_is_sane)(d.qpos, d.qvel, d.qacc)
            return d, (d.sensordata, ok)
        _, (sd, ok) = jax.lax.scan(record, d, jnp.arange(tm.nrecord))
        return jnp.swapaxes(sd, 0, 1), jnp.swapaxes(ok, 0, 1)

task = tasks.get_task(sys.argv[1]); m = task.model(0)
rng = np.random.default_rng(0)
poses = [task.sample_pose(rng) for _ in range(3)]
acts = [task.true_action(p) for p in poses]
a = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *acts)
plans = make_plans(task, a, poses)
for cls in sys.argv[2].split(","):
    e = {"old": MJXEngine, "outer": Outer}[cls](m, task.timing, gripper.FINGER_OPEN, chunk=None)
    t0 = time.time(); low = e._run.lower(plans); t1 = time.time()
    comp = low.compile(); t2 = time.time()
    sd, ok = comp(plans); sd.block_until_ready()
    print(cls, "trace %.1f s compile %.1f s" % (t1 - t0, t2 - t1), "sd", sd.shape, float(np.abs(np.asarray(sd)).sum()), flush=True)
    np.save(f"/tmp/s43/sd_{cls}.npy", np.asarray(sd))
