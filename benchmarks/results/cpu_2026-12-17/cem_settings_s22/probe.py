"""Session 22 scratch check: Table I's 180 paper-budget trials (10 a task, finetune.py seeds 7,
11, 23, level-3 demos; exactly ranking_bound.py's sensed replay) under CEMConfig overrides, to see
whether any CEM setting leaves the 69-77 % plateau. Appends one line to output.txt.

usage: python probe.py NAME [field=value ...]   (CEMConfig fields, values as Python literals;
also demo_sigma_scale=X, seeds=(S, ...), trials=N)
"""
import ast, dataclasses, sys, time, pathlib
ROOT = pathlib.Path(__file__).resolve().parents[4]
sys.path.insert(0, str(ROOT)); sys.path.insert(0, str(ROOT / "benchmarks"))
import numpy as np, jax
import ranking_bound as rb
from screwjax import cem
from screwjax.finetune import run_trial
from tasks import get_task
name = sys.argv[1]
over = {k: ast.literal_eval(v) for k, v in (a.split("=", 1) for a in sys.argv[2:])}
sig_scale = over.pop("demo_sigma_scale", None)
seeds = over.pop("seeds", (7, 11, 23)); trials_n = over.pop("trials", 10)
ft = rb._finetune_script()
names = ["open_bottle", "close_laptop", "insert_roll", "close_zipper", "stir", "cut"]
tasks = {n: get_task(n) for n in names}
tot, per = 0, {n: 0 for n in names}
t0 = time.time()
for seed in seeds:
    args = ["--budget", "paper", "--init", "demo", "--demo-noise-level", "3", "--backend", "c",
            "--seed", str(seed), "--trials", str(trials_n)]
    if sig_scale is not None: args += ["--demo-sigma-scale", str(sig_scale)]
    _, fa = ft.parse(args)
    cfg = dataclasses.replace(ft.cem_config(fa), **over).validate()
    rng, key = np.random.default_rng(seed), jax.random.PRNGKey(seed)
    for n in names:
        task = tasks[n]
        for t in range(trials_n):
            pose = task.sample_pose(rng)
            init, unc = ft.initial_action(task, pose, fa, rng)
            sigma0 = ft.initial_sigma(cfg, unc, fa)
            key, k = jax.random.split(key)
            r = run_trial(task, init, pose, cfg, k, backend="c", sigma0=sigma0)
            per[n] += r["success"]; tot += r["success"]
line = f"{name:24s} {over} scale={sig_scale} seeds={seeds}: " + " ".join(f"{n[:6]} {c}" for n, c in per.items()) + f"  all {tot}/{len(seeds)*trials_n*6}  ({time.time()-t0:.0f} s)"
print(line, flush=True)
open(pathlib.Path(__file__).with_name("output.txt"), "a").write(line + "\n")
