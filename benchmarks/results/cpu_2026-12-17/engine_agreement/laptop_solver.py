# Session 20: is the laptop's MJX grasp transient (and so its F/T tare offset) the Newton solver's
# caps? Both engines, the three candidates of tests/test_engines.py (true axis, 5 deg / 1 cm, 25 deg /
# 4 cm), at the caps ITERS,LS given. From the repository root:
#   python benchmarks/results/cpu_2026-12-17/engine_agreement/laptop_solver.py 4,8
import sys, numpy as np
sys.path.insert(0, "tests")
from screwjax.cli import setup_jax; setup_jax()
from test_engines import batch
from screwjax.execute import rollout_plans, score, signals_to_records
from screwjax.reward import wrench_norm
from tasks import get_task
caps = tuple(int(x) for x in sys.argv[1].split(",")) if len(sys.argv) > 1 else None
task = get_task("close_laptop").with_solver(caps)
plans = batch(task); lay = task.layout(0); tm = task.timing
tare = tm.manip_start // tm.record_every - 1
tr = {}; rec = {}
for be in ("c", "mjx"):
    out = rollout_plans(task, plans, backend=be); tr[be] = np.asarray(out.sensordata)
    rec[be] = signals_to_records(score(task, out))
F0 = {be: np.asarray(wrench_norm(tr[be], lay, 0)) for be in tr}
print("caps", caps or "the task's own", "-> model", (task.model(0).opt.iterations, task.model(0).opt.ls_iterations))
print("  wrench (tared at record 0), records tare-6..tare, C:  ", F0["c"][0, tare-6:tare+1].round(2))
print("                                                   MJX:", F0["mjx"][0, tare-6:tare+1].round(2))
print("  (success, failure, waypoints, mean wrench N) per candidate:")
for be in rec:
    print(" ", be, [(r["success"], r["failure"], r["waypoints_completed"], None if r["mean_wrench"] is None else round(r["mean_wrench"], 2)) for r in rec[be]])
