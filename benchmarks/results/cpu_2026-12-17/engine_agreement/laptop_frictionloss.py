# Session 19: the laptop with and without its hinge friction, in both engines (a what-if).
# Run from the repository root:
#   python benchmarks/results/cpu_2026-12-17/engine_agreement/laptop_frictionloss.py
import sys, numpy as np, jax
sys.path.insert(0, "tests")
from screwjax.cli import setup_jax; setup_jax()
from test_engines import batch
from screwjax.engines import MJXEngine, CEngine
from screwjax.execute import score
from tasks import get_task, gripper
task = get_task("close_laptop").with_solver((4, 8))  # the caps of session 19 (6,12 since session 20)
plans = batch(task)
m = task.model(0)
print("dof_frictionloss", m.dof_frictionloss, "damping", m.dof_damping[-1], "opt", m.opt.noslip_iterations, m.opt.cone)
import copy
for label, fl in (("as is", None), ("no frictionloss", 0.0)):
    mm = copy.deepcopy(m)
    if fl is not None: mm.dof_frictionloss[:] = fl
    for eng in (CEngine(mm, task.timing, gripper.FINGER_OPEN), MJXEngine(mm, task.timing, gripper.FINGER_OPEN)):
        s = jax.tree.map(np.asarray, score(task, eng.rollout(plans)))
        print(label, eng.name, "success", s.success, "wp", s.waypoints, "wrench", np.round(s.mean_wrench, 3), flush=True)
