"""close_laptop in MuJoCo C: the solver's work per episode with 6,12 at every step (the engine
before session 45) against 6,12 for the steps before the manipulation and 4,8 after (the split
engine), on the same perturbed true actions at sampled poses. Counts, per episode, the solver's
iterations (``solver_niter``), the constraint rows (``nefc``) and the contacts summed over the steps
-- deterministic counts of work, where timings on this 2-core CPU are noisy. Run from the repository
root: ``PYTHONPATH=. python benchmarks/results/cpu_2026-12-24/c_split_work/c_split_work.py B``."""
import json, sys
import numpy as np
import jax.numpy as jnp
import mujoco
from tasks import get_task, gripper
from screwjax.execute import make_plans
from screwjax.engines import CEngine
from screwjax.screw import ScrewAction

B = int(sys.argv[1])
t = get_task("close_laptop")
rng = np.random.default_rng(0)
poses = [t.sample_pose(rng) for _ in range(B)]
acts = [t.true_action(p) for p in poses]
s = jnp.stack([a.s_hat for a in acts]) + 0.05 * rng.normal(size=(B, 3))
A = ScrewAction(g_l=jnp.stack([a.g_l for a in acts]), g_r=jnp.stack([a.g_r for a in acts]),
                s_hat=s / jnp.linalg.norm(s, axis=1, keepdims=True),
                q=jnp.stack([a.q for a in acts]) + 0.01 * rng.normal(size=(B, 3)), kind=acts[0].kind)
plans = make_plans(t, A, poses)
m, mg = t.model(0), t.grasp_model(0)
eng = CEngine(m, t.timing, gripper.FINGER_OPEN, m_grasp=mg)
qpos, ctrl = eng.controls(plans)
arms = {"6,12 at every step": lambda k: mg, "6,12 then 4,8 (split)": lambda k: mg if k < eng.grasp_steps else m}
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
