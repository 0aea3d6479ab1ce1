"""close_laptop in MuJoCo C: does each ``mujoco.rollout`` call cost something of its own? The split
engine (6,12 then 4,8, two calls a chunk) against 6,12 in one call a chunk, in chunks of 256 and
of 8 (32x the calls), alternating, on the same perturbed true actions. Run from the repository
root: ``PYTHONPATH=. python benchmarks/results/cpu_2026-12-24/c_split_work/c_split_calls.py B REPEATS``."""
import json, os, sys, time
import numpy as np
from tasks import get_task, gripper
from screwjax.engines import CEngine

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from perturbed_batch import perturbed_true_plans  # noqa: E402

B, reps = int(sys.argv[1]), int(sys.argv[2])
t = get_task("close_laptop")
plans = perturbed_true_plans(t, B)
m, mg = t.model(0), t.grasp_model(0)
engines = {f"{arm}, chunk {c}": CEngine(m if arm == "split" else mg, t.timing, gripper.FINGER_OPEN, chunk=c,
                                        m_grasp=mg if arm == "split" else None)
           for c in (256, 8) for arm in ("one call", "split")}
for eng in engines.values():
    eng.rollout(plans)  # warm-up: the controls' jit
times = {k: [] for k in engines}
for _ in range(reps):
    for k, eng in engines.items():
        t0 = time.perf_counter(); eng.rollout(plans); times[k].append(time.perf_counter() - t0)
print(json.dumps({"task": "close_laptop", "batch": B, "threads": next(iter(engines.values())).nthread,
                  "cpu_count": os.cpu_count(),
                  **{k: dict(median_s=float(np.median(v)), each_s=[round(x, 3) for x in v]) for k, v in times.items()}},
                 indent=1))
