"""MuJoCo C engine, close_laptop: 6,12 at every step in one mujoco.rollout call (with_solver)
against the grasp split (6,12 for the 90 steps before the manipulation, then 4,8: two calls),
on the same 128 perturbed true actions, alternating; and the split with 6,12 in both calls
(the split's own overhead). Run from the repository root:
``PYTHONPATH=. python c_split_bench.py REPEATS``. (Tidied after the run: an unused import, a no-op
line and a discarded engine construction removed.)"""
import json, sys, time, numpy as np
from tasks import get_task, gripper
from screwjax.execute import make_plans
from screwjax.engines import CEngine
from screwjax.screw import ScrewAction
import jax.numpy as jnp
t = get_task("close_laptop")
rng = np.random.default_rng(0)
poses = [t.sample_pose(rng) for _ in range(128)]
acts = [t.true_action(p) for p in poses]
A = ScrewAction(g_l=jnp.stack([a.g_l for a in acts]), g_r=jnp.stack([a.g_r for a in acts]),
                s_hat=jnp.stack([a.s_hat for a in acts]) + 0.03 * rng.normal(size=(128, 3)),
                q=jnp.stack([a.q for a in acts]), kind=acts[0].kind)
plans = make_plans(t, A, poses)
import mujoco
uni = t.with_solver((6, 12))
engines = {"uniform_6_12": CEngine(uni.model(0), t.timing, gripper.FINGER_OPEN),
           "split_6_12_then_4_8": CEngine(t.model(0), t.timing, gripper.FINGER_OPEN, m_grasp=t.grasp_model(0)),
           # the split's own overhead: two calls with the same caps (a second MjModel, so the split is taken)
           "split_6_12_then_6_12": CEngine(uni.model(0), t.timing, gripper.FINGER_OPEN,
                                           m_grasp=mujoco.MjModel.from_xml_string(uni.xml(0)))}
for eng in engines.values(): eng.rollout(plans)  # warm up (controls jit)
times = {k: [] for k in engines}
for rep in range(int(sys.argv[1]) if len(sys.argv) > 1 else 4):
    for k, eng in engines.items():
        t0 = time.perf_counter(); eng.rollout(plans); times[k].append(time.perf_counter() - t0)
print(json.dumps({k: dict(median_s=float(np.median(v)), each_s=[round(x, 3) for x in v]) for k, v in times.items()}, indent=1))
