"""Session 22 scratch check: Table I's 180 paper-budget trials (10 a task, finetune.py seeds 7,
11, 23, level-3 demos; ranking_bound.py's sensed replay) under CEMConfig overrides, to see
whether any CEM setting leaves the 69-77 % plateau. Appends one line to output.txt.

usage: python probe.py NAME [field=value ...]   (CEMConfig fields, values as Python literals;
also demo_sigma_scale=X, seeds=(S, ...), trials=N)
"""
import argparse, ast, pathlib, sys, time
ROOT = pathlib.Path(__file__).resolve().parents[4]
sys.path.insert(0, str(ROOT)); sys.path.insert(0, str(ROOT / "benchmarks"))
import ranking_bound as rb
name = sys.argv[1]
over = {k: ast.literal_eval(v) for k, v in (a.split("=", 1) for a in sys.argv[2:])}
sig_scale = over.pop("demo_sigma_scale", None)
seeds = over.pop("seeds", (7, 11, 23)); trials_n = over.pop("trials", 10)
names = ["open_bottle", "close_laptop", "insert_roll", "close_zipper", "stir", "cut"]
a = argparse.Namespace(tasks=names, trials=trials_n, seeds=list(seeds), noise_level=3, rankings=["sensed"],
                       high_force_scale=1.0, solver=None)
t0 = time.time()
out = rb.run(a, cem_overrides=over,
             finetune_args=() if sig_scale is None else ("--demo-sigma-scale", str(sig_scale)))
per = {n: sum(r["successes"][n] for r in out["runs"]) for n in names}
tot = sum(per.values())
line = f"{name:24s} {over} scale={sig_scale} seeds={seeds}: " + " ".join(f"{n[:6]} {c}" for n, c in per.items()) + f"  all {tot}/{len(seeds)*trials_n*6}  ({time.time()-t0:.0f} s)"
print(line, flush=True)
open(pathlib.Path(__file__).with_name("output.txt"), "a").write(line + "\n")
