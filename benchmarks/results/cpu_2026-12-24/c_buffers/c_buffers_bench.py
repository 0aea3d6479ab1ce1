"""MuJoCo C engine: its rollout before session 46 (fresh mujoco.rollout outputs every chunk, the
split's segments joined by np.concatenate; OLD: a git revision, or the path of that engines.py) against the current
one (outputs reused across chunks, each segment reduced where it lies), on the same perturbed true
actions, alternating; the two Traces must be equal bit for bit. Run from the repository root:
``PYTHONPATH=. python benchmarks/results/cpu_2026-12-24/c_buffers/c_buffers_bench.py TASK B REPEATS OLD`` (run at
164be92 with OLD = 3e912cc; the "current" engine it imports was 164be92's trial engine, reverted after
these runs: README.md)."""
import importlib.util, json, os, subprocess, sys, time
import numpy as np
import jax.numpy as jnp
from tasks import get_task, gripper
from screwjax.execute import make_plans
from screwjax.engines import CEngine
from screwjax.screw import ScrewAction

name, B, reps, old_rev = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
src = (open(old_rev).read() if os.path.isfile(old_rev)
       else subprocess.check_output(["git", "show", f"{old_rev}:screwjax/engines.py"]))
old = importlib.util.module_from_spec(importlib.util.spec_from_loader("engines_old", loader=None))
exec(src, old.__dict__)
t = get_task(name)
rng = np.random.default_rng(0)
poses = [t.sample_pose(rng) for _ in range(B)]
acts = [t.true_action(p) for p in poses]
A = ScrewAction(g_l=jnp.stack([a.g_l for a in acts]), g_r=jnp.stack([a.g_r for a in acts]),
                s_hat=jnp.stack([a.s_hat for a in acts]) + 0.03 * rng.normal(size=(B, 3)),
                q=jnp.stack([a.q for a in acts]), kind=acts[0].kind)
plans = make_plans(t, A, poses)
engines = {"before": old.CEngine(t.model(0), t.timing, gripper.FINGER_OPEN, m_grasp=t.grasp_model(0)),
           "reused_outputs": CEngine(t.model(0), t.timing, gripper.FINGER_OPEN, m_grasp=t.grasp_model(0))}
out = {k: eng.rollout(plans) for k, eng in engines.items()}  # warm-up (controls jit), and the check
equal = all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in zip(out["before"], out["reused_outputs"]))
times = {k: [] for k in engines}
for _ in range(reps):
    for k, eng in engines.items():
        t0 = time.perf_counter(); eng.rollout(plans); times[k].append(time.perf_counter() - t0)
print(json.dumps({"task": name, "batch": B, "chunk": engines["before"].chunk, "threads": engines["before"].nthread,
                  "cpu_count": os.cpu_count(), "old_rev": old_rev, "traces_bit_equal": equal,
                  **{k: dict(median_s=float(np.median(v)), each_s=[round(x, 3) for x in v]) for k, v in times.items()}},
                 indent=1))
