# Session 20: does a longer close phase (as insert_roll and close_zipper have) let MJX's
# grasp transient on the laptop settle before the F/T tare? Run from the repository root:
#   python benchmarks/results/cpu_2026-12-17/engine_agreement/laptop_close.py 100   (or 50, the task's)
import sys, time, numpy as np, jax
sys.path.insert(0, "tests")
from screwjax.cli import setup_jax; setup_jax()
from test_engines import batch
from screwjax.execute import rollout_plans, score, signals_to_records
from screwjax.reward import wrench_norm
from screwjax.episode import Timing
from tasks.close_laptop import CloseLaptop
close = int(sys.argv[1])
class L(CloseLaptop):
    timing = Timing(close=close)
    solver_iterations = None  # the scene's caps 4,8, as measured (close_laptop has 6,12 since session 20)
task = L()
plans = batch(task); lay = task.layout(0); tm = task.timing
tare = tm.manip_start // tm.record_every - 1
tr = {}; res = {}
for be in ("c", "mjx"):
    t0 = time.time(); out = rollout_plans(task, plans, backend=be); tr[be] = np.asarray(out.sensordata)
    print(be, "%.0f s" % (time.time() - t0), flush=True)
    res[be] = signals_to_records(score(task, out))
w = {be: np.asarray(wrench_norm(tr[be], lay, tare)) for be in tr}
man = slice(tare + 1, None)
for i in range(3):
    print("cand", i, "mean wrench C %.2f MJX %.2f, peak C %.2f MJX %.2f" % (w["c"][i, man].mean(), w["mjx"][i, man].mean(), w["c"][i, man].max(), w["mjx"][i, man].max()))
F0 = {be: np.asarray(wrench_norm(tr[be], lay, 0)) for be in tr}
print("close", close, "wrench (tared at record 0) records tare-12..tare+4, C:", F0["c"][0, tare-12:tare+5].round(2))
print("                                               MJX:", F0["mjx"][0, tare-12:tare+5].round(2))
for be in res:
    print(be, [(r["success"], r["failure"], r["waypoints_completed"], round(r.get("mean_wrench", float("nan")), 2)) for r in res[be]])
