"""close_laptop in MuJoCo C: the solver's work per episode with 6,12 at every step (the engine
before session 45) against 6,12 for the steps before the manipulation and 4,8 after (the split
engine), on the same perturbed true actions at sampled poses. Counts, per episode, the solver's
iterations (``solver_niter``), the constraint rows (``nefc``) and the contacts summed over the steps
-- deterministic counts of work, where timings on this 2-core CPU are noisy. Run from the repository
root: ``PYTHONPATH=. python benchmarks/results/cpu_2026-12-24/c_split_work/c_split_work.py B``."""
import json, os, sys
import numpy as np
import mujoco
from tasks import get_task, gripper
from screwjax.engines import CEngine

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from perturbed_batch import perturbed_true_plans  # noqa: E402

B = int(sys.argv[1])
t = get_task("close_laptop")
plans = perturbed_true_plans(t, B)
m, mg = t.model(0), t.grasp_model(0)
eng = CEngine(m, t.timing, gripper.FINGER_OPEN, m_grasp=mg)
qpos, ctrl = eng.controls(plans)
arms = {"6,12 at every step": lambda k: mg, "6,12 then 4,8 (split)": eng.model_at}
out = {"task": "close_laptop", "rollouts": B, "nstep": t.timing.nstep, "grasp_steps": eng.grasp_steps,
       "caps": {"grasp_model": [int(mg.opt.iterations), int(mg.opt.ls_iterations)],
                "model": [int(m.opt.iterations), int(m.opt.ls_iterations)]}, "arms": {}}
d = mujoco.MjData(m)
for arm, model_at in arms.items():
    it = np.zeros((B, 2)); nefc = np.zeros((B, 2)); ncon = np.zeros((B, 2))  # before / after the split
    for b in range(B):
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpos[b]
        for k in range(t.timing.nstep):
            mujoco.mj_setState(m, d, ctrl[b, k], eng.spec)
            mujoco.mj_step(model_at(k), d)
            seg = int(k >= eng.grasp_steps)
            it[b, seg] += d.solver_niter[0]
            nefc[b, seg] += d.nefc
            ncon[b, seg] += d.ncon
    out["arms"][arm] = {f"{what}_{seg}": float(x[:, i].mean()) for what, x in
                        (("solver_iterations", it), ("efc_rows", nefc), ("contacts", ncon))
                        for i, seg in enumerate(("before_split", "after_split"))}
print(json.dumps(out, indent=1))
