"""Session 47: backend mjx-warp (MJX's MuJoCo Warp implementation) against MuJoCo C on one task's
perturbed batch (perturbed_batch.py), on the CPU. Usage, with warp-lang 1.18.0 importable:
  python benchmarks/results/cpu_2026-12-24/warp_agreement/warp_vs_c.py TASK B
Prints the Warp engine's buffer sizes (contacts, constraint rows a world), its first call's time
(Warp's kernel compiles included), and both engines' signals."""
import sys, time, numpy as np, jax
sys.path.insert(0, "benchmarks/results/cpu_2026-12-24")  # perturbed_batch.py
from perturbed_batch import perturbed_true_plans
from screwjax.execute import _task_engine, score
from tasks import get_task
name = sys.argv[1]; B = int(sys.argv[2])
t = get_task(name); plans = perturbed_true_plans(t, B)
w = _task_engine(t, 0, "mjx-warp"); print(w.name, "contacts/world", w.warp_ncon, "rows/world", w.warp_njmax)
t0=time.time(); tw = w.rollout(plans); jax.block_until_ready(tw.sensordata); print("first call s", time.time()-t0)
tr = _task_engine(t, 0, "c").rollout(plans)
sw, sr = score(t, tw), score(t, tr)
print("finite", np.mean(tw.finite), np.mean(tr.finite))
print("wp", sw.waypoints, sr.waypoints); print("succ", sw.success, sr.success); print("wrench", sw.mean_wrench, sr.mean_wrench)
