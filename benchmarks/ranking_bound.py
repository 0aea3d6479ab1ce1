#!/usr/bin/env python
"""Is the paper budget limited by CEM's ranking? The same trials ranked three ways.

Every trial is exactly a ``scripts/finetune.py --task all --budget paper --init demo`` trial
(same poses, demos, initial spreads and PRNG keys for a given ``--seed``); only what CEM
*ranks by* changes (success is always read from the simulator, and stops the trial):

- ``sensed``: the method (episode length before a sensed failure, then mean wrench);
- ``progress``: the judge's dense task progress (how far the joint moved before the stop);
- ``truth``: the candidate's error against the true axis, ``angle_deg + 2 * dist_cm``
  (an oracle no robot has: if even this ranking cannot reach a success rate, no better
  sensed reward can, and the limit is the sampling budget against the success region).

The oracles go in through ``run_trial(..., relabel=...)`` (C engine only); the method never
reads the truth. ``--high-force-scale`` multiplies every task's ``high_force`` threshold (a
what-if on how much the force limit decides; 1 = the tasks' own); ``--solver ITERS,LS`` caps
the Newton solver of both engines (a what-if of a cheaper MJX step). Prints a table per ranking,
writes JSON.

  python benchmarks/ranking_bound.py --trials 10 --seeds 7 --out runs/ranking_bound
"""
from __future__ import annotations

import argparse
import importlib.util
import pathlib
import sys
import time

import numpy as np

_ROOT = pathlib.Path(__file__).resolve().parents[1]
RANKINGS = ("sensed", "progress", "truth")


def _finetune_script():
    """``scripts/finetune.py`` as a module: its ``parse``, ``initial_action``, ``initial_sigma``."""
    spec = importlib.util.spec_from_file_location("finetune_script", _ROOT / "scripts" / "finetune.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def relabel_fn(ranking: str, task, pose, cfg, init):
    """``(eps, signals) -> signals`` for ``run_trial``'s ``relabel`` (None for ``sensed``)."""
    import jax.numpy as jnp
    from screwjax import cem
    from screwjax.finetune import axis_errors
    if ranking == "sensed":
        return None
    if ranking == "progress":
        # rank_key ranks by -waypoints first; 1000 x progress keeps its resolution above the tie-break.
        return lambda eps, sig: sig._replace(waypoints=jnp.asarray(1000.0 * np.asarray(sig.progress), jnp.float32))

    def truth(eps, sig):
        s, q = (np.asarray(x) for x in cem.candidates(cfg, init, jnp.asarray(eps))[:2])
        cost = [sum(w * e for w, e in zip((1.0, 2.0), axis_errors(task, s[i], q[i], pose))) for i in range(len(s))]
        # The axis error alone: without the zeroed wrench, rank_key's tie-break (< 1) would add to it.
        return sig._replace(waypoints=-jnp.asarray(cost, jnp.float32),
                            mean_wrench=jnp.where(jnp.isfinite(sig.mean_wrench), 0.0, sig.mean_wrench))
    return truth


def run(a, cem_overrides: dict | None = None, finetune_args: tuple[str, ...] = ()) -> dict:
    """The trials of ``a`` (parsed flags), each ranking per seed. ``cem_overrides``:
    :class:`screwjax.cem.CEMConfig` fields to replace, and ``finetune_args``: more
    ``finetune.py`` flags (what-ifs of the scratch probes under ``benchmarks/results/``)."""
    import dataclasses
    import jax
    from screwjax import cem
    from screwjax.finetune import run_trial
    from tasks import get_task

    ft = _finetune_script()
    out = {"config": vars(a).copy(), "runs": []}
    # Once per run: a scaled copy is a new task object, with its own model, engine and scorer
    # to compile.
    tasks = {name: get_task(name).with_high_force_scale(a.high_force_scale).with_solver(a.solver)
             for name in a.tasks}
    for seed in a.seeds:
        _, fa = ft.parse(["--budget", "paper", "--init", "demo", "--demo-noise-level", str(a.noise_level),
                       "--backend", "c", "--seed", str(seed), "--trials", str(a.trials), *finetune_args])
        cfg = dataclasses.replace(ft.cem_config(fa), **(cem_overrides or {})).validate()
        for ranking in a.rankings:
            rng, key = np.random.default_rng(seed), jax.random.PRNGKey(seed)  # finetune.py's stream
            t0, trials = time.time(), []
            for name in a.tasks:
                task = tasks[name]
                for trial in range(a.trials):
                    pose = task.sample_pose(rng)
                    init, unc = ft.initial_action(task, pose, fa, rng)
                    sigma0 = ft.initial_sigma(cfg, unc, fa)
                    key, k = jax.random.split(key)
                    r = run_trial(task, init, pose, cfg, k, backend="c", sigma0=sigma0,
                                  relabel=relabel_fn(ranking, task, pose, cfg, cem.Init.of(init)))
                    trials.append({k2: r[k2] for k2 in ("task", "success", "epochs", "episodes",
                                                        "axis_error_deg", "axis_error_cm")} | {"trial": trial + 1})
            res = {"seed": seed, "ranking": ranking, "wall_s": time.time() - t0, "trials": trials,
                   "successes": {n: sum(t["success"] for t in trials if t["task"] == n) for n in a.tasks}}
            out["runs"].append(res)
            print(f"seed {seed} {ranking:8s} " + "  ".join(f"{n} {c}/{a.trials}" for n, c in res["successes"].items())
                  + f"  all {sum(res['successes'].values())}/{a.trials * len(a.tasks)}  ({res['wall_s']:.0f} s)",
                  flush=True)
    return out


def table(out: dict, tasks: list[str], trials: int) -> str:
    """Markdown: one row per ranking, successes per task summed over seeds."""
    n_seeds = len({r["seed"] for r in out["runs"]})
    rows = ["| ranking | " + " | ".join(tasks) + " | all |", "| --- |" + " --- |" * (len(tasks) + 1)]
    for ranking in dict.fromkeys(r["ranking"] for r in out["runs"]):
        runs = [r for r in out["runs"] if r["ranking"] == ranking]
        per = [sum(r["successes"][n] for r in runs) for n in tasks]
        rows.append(f"| {ranking} | " + " | ".join(f"{c}/{trials * n_seeds}" for c in per)
                    + f" | {sum(per)}/{trials * n_seeds * len(tasks)} |")
    return "\n".join(rows)


def main(argv=None):
    sys.path.insert(0, str(_ROOT))
    from screwjax.cli import (SEED_MAX, add_solver_arg, number_list, path_arg, require, require_writable, setup_jax,
                              task_names, write_json)
    from tasks import TASKS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="all", help=f"comma list or 'all' ({', '.join(TASKS)}); 'all' "
                   "reproduces finetune.py --task all trial for trial")
    p.add_argument("--trials", type=int, default=10, help="trials per task (default 10)")
    p.add_argument("--seeds", default="7", help="comma list of finetune.py --seed values (default 7)")
    p.add_argument("--noise-level", type=int, default=3, choices=range(6), help="demo noise level (default 3)")
    p.add_argument("--rankings", default=",".join(RANKINGS), help=f"comma list of {', '.join(RANKINGS)}")
    p.add_argument("--high-force-scale", type=float, default=1.0,
                   help="multiply each task's high_force threshold (a what-if; default 1 = the task's own)")
    add_solver_arg(p)
    p.add_argument("--out", type=path_arg, default=pathlib.Path("runs/ranking_bound"),
                   help="output folder: ranking_bound.json (default runs/ranking_bound)")
    a = p.parse_args(argv)
    require(p, a, trials=">= 1", high_force_scale="0<..1000")  # a float32 threshold: past ~1e38 it is inf
    a.tasks = task_names(p, a.tasks)
    a.seeds = number_list(p, "--seeds", a.seeds, int, maximum=SEED_MAX)
    a.rankings = [r.strip() for r in a.rankings.split(",") if r.strip()]
    require_writable(p, a, out="dir")
    bad = [r for r in a.rankings if r not in RANKINGS]
    if bad or not a.rankings:
        p.error(f"--rankings: expected a comma list of {', '.join(RANKINGS)}, got {bad or a.rankings}")
    setup_jax()
    out = run(a)
    out["config"]["out"] = str(a.out)
    md = table(out, a.tasks, a.trials)
    print(md)
    out["table"] = md
    path = write_json(a.out / "ranking_bound.json", out)
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
