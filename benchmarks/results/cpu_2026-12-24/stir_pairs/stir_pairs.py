"""Which of a task's contact pairs ever touch, in MuJoCo C, over perturbed true actions at sampled
poses (a question for MJX's cost: every pair's contacts are solver rows at every step, touching or
not). Steps each rollout with mj_step (the grasp model for the steps before the manipulation, as the
C engine) and counts, per pair, its contacts at distance <= 0 summed over the steps (a box-capsule pair
can have two a step). Run from the
repository root: ``PYTHONPATH=. python benchmarks/results/cpu_2026-12-24/stir_pairs/stir_pairs.py TASK B``."""
import json, os, sys
import numpy as np
import mujoco
from tasks import get_task, gripper
from screwjax.engines import CEngine

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from perturbed_batch import perturbed_true_plans  # noqa: E402

name, B = sys.argv[1], int(sys.argv[2])
t = get_task(name)
plans = perturbed_true_plans(t, B)
m, mg = t.model(0), t.grasp_model(0)
eng = CEngine(m, t.timing, gripper.FINGER_OPEN, m_grasp=mg)
qpos, ctrl = eng.controls(plans)
pair_of = {(int(m.pair_geom1[i]), int(m.pair_geom2[i])): i for i in range(m.npair)}
gname = lambda g: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
touches = np.zeros((B, m.npair), int)
d = mujoco.MjData(m)
for b in range(B):
    mujoco.mj_resetData(m, d)
    d.qpos[:] = qpos[b]
    for k in range(t.timing.nstep):
        mujoco.mj_setState(m, d, ctrl[b, k], eng.spec)
        mujoco.mj_step(eng.model_at(k), d)
        for c in d.contact[:d.ncon]:
            i = pair_of.get((int(c.geom1), int(c.geom2)), pair_of.get((int(c.geom2), int(c.geom1))))
            if i is not None and c.dist <= 0:
                touches[b, i] += 1
rows = [{"pair": i, "geoms": [gname(int(m.pair_geom1[i])), gname(int(m.pair_geom2[i]))],
         "rollouts_touching": int((touches[:, i] > 0).sum()),
         "mean_contact_steps": float(touches[:, i].mean())} for i in range(m.npair)]
print(json.dumps({"task": name, "rollouts": B, "nstep": t.timing.nstep, "pairs": rows}, indent=1))
