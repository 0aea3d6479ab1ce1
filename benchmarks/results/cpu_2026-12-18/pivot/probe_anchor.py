"""Session 28 scratch: the 180 paper-budget trials with CEM's initial q moved along its line to the
point nearest the right grasp (the tilt then pivots at the hand)."""
import sys, time, argparse
ROOT = __import__("pathlib").Path(__file__).resolve().parents[4]
sys.path.insert(0, str(ROOT)); sys.path.insert(0, str(ROOT / "benchmarks"))
import numpy as np, jax.numpy as jnp
from screwjax import cem
orig = cem.Init.of
def anchored(action):
    i = orig(action)
    s = i.s_hat / jnp.linalg.norm(i.s_hat)
    q = i.q + jnp.dot(i.g_r - i.q, s) * s
    return i.replace(q=q)
cem.Init.of = staticmethod(anchored)
import ranking_bound as rb
names = ["open_bottle", "close_laptop", "insert_roll", "close_zipper", "stir", "cut"]
seeds = [int(x) for x in sys.argv[1].split(",")] if len(sys.argv) > 1 else [7, 11, 23]
trials = int(sys.argv[2]) if len(sys.argv) > 2 else 10
a = argparse.Namespace(tasks=names, trials=trials, seeds=seeds, noise_level=3, rankings=["sensed"], high_force_scale=1.0, solver=None)
t0 = time.time(); out = rb.run(a)
per = {n: sum(r["successes"][n] for r in out["runs"]) for n in names}
print("anchored", per, sum(per.values()), f"{time.time()-t0:.0f} s")
