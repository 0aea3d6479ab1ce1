# Session 19: why the laptop's mean wrench differs between the engines (the F/T tare).
# Run from the repository root:
#   python benchmarks/results/cpu_2026-12-17/engine_agreement/laptop_tare.py close_laptop open_bottle
import sys, numpy as np, jax
sys.path.insert(0, "tests")
from screwjax.cli import setup_jax; setup_jax()
from test_engines import batch
from screwjax.execute import rollout_plans
from screwjax.reward import wrench_norm
from tasks import get_task
for name in sys.argv[1:]:
    task = get_task(name).with_solver((4, 8))  # the caps of session 19 (close_laptop has 6,12 since session 20)
    plans = batch(task); lay = task.layout(0); tm = task.timing
    tare = tm.manip_start // tm.record_every - 1
    tr = {be: np.asarray(rollout_plans(task, plans, backend=be).sensordata) for be in ("c", "mjx")}
    for ti, lab in ((tare, "tare at grasp end (the reward's)"), (tare + 6, "tare 30 steps later")):
        w = {be: np.asarray(wrench_norm(tr[be], lay, ti)) for be in tr}
        man = slice(tare + 1, None)
        print(name, lab, "mean wrench over manipulation, true axis: C %.2f MJX %.2f" % (w["c"][0, man].mean(), w["mjx"][0, man].mean()))
    F0 = {be: np.asarray(wrench_norm(tr[be], lay, 0)) for be in tr}
    print(name, "wrench (tared at record 0) at records tare-2..tare+8, C:", F0["c"][0, tare-2:tare+9].round(2))
    print(name, "                                                    MJX:", F0["mjx"][0, tare-2:tare+9].round(2))
