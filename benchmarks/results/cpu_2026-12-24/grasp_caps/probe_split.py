"""Probe: close_laptop with the Newton caps 6,12 until the manipulation starts, then LO caps (MJX),
against MuJoCo C at 6,12 throughout, on engine_agreement's grid."""
import sys, time, json, dataclasses
import numpy as np
import jax, jax.numpy as jnp
from screwjax.cli import setup_jax
setup_jax()
from mujoco import mjx
import screwjax.execute as ex
from screwjax.engines import MJXEngine, _initial_qpos, state_is_sane
from screwjax.episode import controls_at
from screwjax.screw import perturbation_grid
from benchmarks.engine_agreement import agreement
from tasks import get_task, gripper

lo = tuple(int(x) for x in sys.argv[1].split(",")) if len(sys.argv) > 1 else (4, 8)
split_rec = int(sys.argv[2]) if len(sys.argv) > 2 else None

class SplitEngine(MJXEngine):
    def __init__(self, m_hi, m_lo, timing, finger_open, split):
        super().__init__(m_hi, timing, finger_open, chunk=None)
        self.mx_lo = mjx.put_model(m_lo)
        self.split = split
        self._run = jax.jit(self._batched)
    def _one(self, plan):
        tm, mx = self.timing, self.mx
        d = mjx.make_data(mx)
        d = d.replace(qpos=_initial_qpos(self.m, plan, self.finger_open).astype(d.qpos.dtype))
        c0 = controls_at(plan, 0, tm, self.finger_open)
        d = d.replace(mocap_pos=c0.mocap_pos, mocap_quat=c0.mocap_quat, ctrl=c0.ctrl)
        d = mjx.forward(mx, d)
        def rec_with(model):
            def step(d, t):
                c = controls_at(plan, t, tm, self.finger_open)
                d = d.replace(ctrl=c.ctrl, mocap_pos=c.mocap_pos, mocap_quat=c.mocap_quat)
                return mjx.step(model, d), None
            def record(d, r):
                ts = r * tm.record_every + jnp.arange(tm.record_every)
                d, _ = jax.lax.scan(step, d, ts)
                return d, (d.sensordata, state_is_sane(d.qpos, d.qvel, d.qacc))
            return record
        d, (sd1, ok1) = jax.lax.scan(rec_with(mx), d, jnp.arange(self.split))
        _, (sd2, ok2) = jax.lax.scan(rec_with(self.mx_lo), d, jnp.arange(self.split, tm.nrecord))
        return jnp.concatenate([sd1, sd2]), jnp.concatenate([ok1, ok2])

task = get_task("close_laptop")
tm = task.timing
split = split_rec if split_rec is not None else tm.manip_start // tm.record_every
lo_task = task.with_solver(lo)
eng = SplitEngine(task.model(0), lo_task.model(0), tm, gripper.FINGER_OPEN, split)
orig = ex._task_engine
ex._task_engine = lambda t, i, b: eng if (t is task and b == "mjx") else orig(t, i, b)

rng = np.random.default_rng(0)
pose = task.sample_pose(rng)
true = task.true_action(pose)
act, rows = perturbation_grid(true, [0, 2, 4, 6, 9], [0, 1], 12, rng)
poses = [pose] * len(rows)
t0 = time.perf_counter(); ref = jax.tree.map(np.asarray, ex.execute(task, act, poses, backend="c")); print("C", time.perf_counter() - t0, int(ref.success.sum()), flush=True)
t0 = time.perf_counter(); sig = jax.tree.map(np.asarray, jax.block_until_ready(ex.execute(task, act, poses, backend="mjx"))); print("MJX split first", time.perf_counter() - t0, flush=True)
t0 = time.perf_counter(); sig = jax.tree.map(np.asarray, jax.block_until_ready(ex.execute(task, act, poses, backend="mjx"))); t_split = time.perf_counter() - t0
ag = agreement(ref, sig)
print(f"split hi={task.solver_caps} for records <{split}, lo={lo}: batch {t_split:.2f} s", {k: v for k, v in ag.items()}, flush=True)
json.dump({"lo": lo, "split_record": split, "batch_s": t_split, "agreement": ag}, open(f"/tmp/s44/split_{lo[0]}_{lo[1]}_{split}.json", "w"), indent=1)
