#!/usr/bin/env python
"""Baselines and ablations in simulation: the paper's Tables III and IV.

Table III (action representation, paper Q3): FM + Nx6-DoF (DEFT* stand-in: the demo's raw
wrist waypoints, explored by per-waypoint SE(3) noise), Screw + Nx6-DoF (the extracted
screw's waypoints, explored the same way) and Screw + Screw (ScrewMimic) on open_bottle,
insert_roll, close_laptop. Table IV (reward, paper Q4): ScrewMimic without grasp-lost
detection, without the mean-wrench tie-break, and in full, on open_bottle, insert_roll,
stir. The force limit always stays on. Every method runs through the same CEM, rollout
and reward code (screwjax/baselines.py); the Nx6-DoF noise is matched to the screw CEM's
first-epoch displacement of the right hand (docs/results.md).

Each seed gives every method of a task the same novel object pose, the same simulated
noisy human demo (--demo-noise-level), the same extracted screw (optionally turned and
shifted by --axis-noise-deg / --axis-noise-cm) and the same CEM key.

Columns, as in the paper: success within the budget, episodes used (index of the first
successful episode, or all of them), dense metric (the best episode's task progress).

Examples:
  python scripts/ablate.py --tasks open_bottle,insert_roll --seeds 3 --budget paper --out runs/ablate
  python scripts/ablate.py --tables III --tasks insert_roll --seeds 1 --budget batched
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

from screwjax.cli import (SEED_MAX, SEED_RANGE, add_backend_arg, add_budget_args, budget_args, device_info,
                          exits_on_out_of_memory, note_backend, require, require_writable, setup_jax,
                          task_names, write_json)

# The paper's numbers (Tables III and IV): (success, episodes, dense metric in %; None = not reported).
PAPER = {
    ("III", "FM + Nx6-DoF"): {"open_bottle": (False, 25, 0), "insert_roll": (False, 25, 0), "close_laptop": (False, 25, 10)},
    ("III", "Screw + Nx6-DoF"): {"open_bottle": (False, 25, 10), "insert_roll": (False, 25, 50), "close_laptop": (False, 25, 50)},
    ("III", "Screw + Screw"): {"open_bottle": (True, 16, 100), "insert_roll": (True, 7, 100), "close_laptop": (True, 11, 100)},
    ("IV", "w/o Grasp Lost Detection"): {"open_bottle": (False, 25, 20), "insert_roll": (True, 7, 100), "stir": (False, 25, None)},
    ("IV", "w/o Mean Episode FT"): {"open_bottle": (False, 25, 30), "insert_roll": (False, 25, 10), "stir": (False, 25, None)},
    ("IV", "ScrewMimic"): {"open_bottle": (True, 16, 100), "insert_roll": (True, 7, 100), "stir": (True, 18, None)},
}
DEFAULT_TASKS = "open_bottle,insert_roll,close_laptop,stir"


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default=DEFAULT_TASKS,
                   help="comma-separated tasks; each table uses those of its tasks listed here "
                        "(III: open_bottle, insert_roll, close_laptop; IV: open_bottle, insert_roll, stir)")
    p.add_argument("--tables", default="III,IV", help="comma-separated: III, IV (default both)")
    p.add_argument("--seeds", type=int, default=3,
                   help="trials per (method, task); seed i = pose, demo, CEM key (default 3)")
    p.add_argument("--seed0", type=int, default=0, help="first seed (default 0)")
    add_budget_args(p)
    p.add_argument("--demo-noise-level", type=int, default=5, choices=[0, 1, 2, 3, 4, 5],
                   help="tracker noise of the simulated human demo (the paper's levels; 5 = 3 cm, 12.5 deg; "
                        "default 5)")
    p.add_argument("--axis-noise-deg", type=float, default=10.0,
                   help="deg: turn the extracted axis by this angle (default 10; the paper's real-video error, "
                        "Q1: 11.2 deg)")
    p.add_argument("--axis-noise-cm", type=float, default=1.5,
                   help="cm: shift the extracted axis by this distance (default 1.5; paper Q1: 1.42 cm)")
    add_backend_arg(p, "c", "rollout engine; c (MuJoCo C, threads over the batch) is the fast one on a CPU")
    p.add_argument("--out", default="runs/ablate",
                   help="output folder: ablate.json (rewritten after every trial), ablate.png (default runs/ablate)")
    p.add_argument("--no-plot", action="store_true", help="skip ablate.png (bar charts of the tables)")
    a = p.parse_args(argv)
    from screwjax.baselines import TABLE_TASKS
    a.tables_text = a.tables
    a.tasks = task_names(p, a.tasks, allow_all=False)
    a.tables = list(dict.fromkeys(t.strip().upper() for t in a.tables.split(",") if t.strip()))
    if not a.tables:
        p.error(f"--tables: give at least one table, got {a.tables_text!r}; accepted: III, IV "
                "(comma-separated, default both)")
    for t in a.tables:
        if t not in TABLE_TASKS:
            p.error(f"--tables: unknown table {t!r}; accepted: III, IV")
    # A task no chosen table reads would be recorded in ablate.json's config but never run.
    unused = [t for t in a.tasks if not any(t in TABLE_TASKS[tb] for tb in a.tables)]
    if unused:
        p.error(f"--tasks: {','.join(unused)} {'is' if len(unused) == 1 else 'are'} used by no table of --tables "
                f"{','.join(a.tables)} "
                f"(III: {', '.join(TABLE_TASKS['III'])}; IV: {', '.join(TABLE_TASKS['IV'])})")
    require(p, a, seeds=">= 1", seed0=SEED_RANGE, axis_noise_deg="0..180", axis_noise_cm="0..100")
    if a.seed0 + a.seeds - 1 > SEED_MAX:  # seed 2**32 would reuse seed 0's CEM key
        p.error(f"--seed0 {a.seed0} --seeds {a.seeds}: the last seed, {a.seed0 + a.seeds - 1}, is past {SEED_MAX}; "
                f"lower --seed0 or --seeds")
    budget_args(p, a)
    require_writable(p, a, out="dir")
    a.out = pathlib.Path(a.out)
    del a.tables_text
    return p, a


def cem_config(a):
    """The CEM settings of the resolved budget (:func:`screwjax.cli.budget_args`)."""
    from screwjax import cem
    return cem.CEMConfig(population=a.population, epochs=a.epochs, elites=a.elites).validate()


def jobs(a):
    """Rows (table, method, task, seed) and the unique runs they need (ScrewMimic is shared)."""
    from screwjax.baselines import METHODS, TABLE_METHODS, TABLE_TASKS
    rows, runs = [], {}
    for tb in a.tables:
        for task in TABLE_TASKS[tb]:
            if task not in a.tasks:
                continue
            for m in TABLE_METHODS[tb]:
                for seed in range(a.seed0, a.seed0 + a.seeds):
                    k = (METHODS[m], task, seed)
                    rows.append((tb, m, task, seed, k))
                    runs.setdefault(k, m)
    return rows, runs


@exits_on_out_of_memory("lower --population, or roll out on the CPU cores with --backend c",
                        host_hint="lower --population")
def main(argv=None):
    parser, a = parse(argv)
    setup_jax()
    backend = note_backend(a.backend)
    from tqdm import tqdm
    from screwjax import baselines as B
    from tasks import get_task

    rows, runs = jobs(a)
    cfg = cem_config(a)
    if a.budget == "custom":
        tqdm.write(f"note: a custom budget, {cfg.epochs} epochs x {cfg.population} episodes, {cfg.elites} elites",
                   file=sys.stderr)
    budget = cfg.population * cfg.epochs
    results, setups, t0 = {}, {}, time.time()
    out_rows = []
    bar = tqdm(total=len(runs), desc="trials", unit="trial", file=sys.stderr)
    # Run task by task, seed by seed, so each (task, seed) builds its pose/demo/fit once.
    order = sorted(runs, key=lambda k: (a.tasks.index(k[1]), k[2]))
    for k in order:
        rep, task_name, seed = k
        try:
            task = get_task(task_name)
        except ModuleNotFoundError as e:
            parser.error(f"--tasks {task_name}: its module is missing in this checkout ({e})")
        sk = (task_name, seed)
        if sk not in setups:
            setups = {sk: B.TrialSetup.make(task, seed, a.demo_noise_level, axis_noise_deg=a.axis_noise_deg,
                                            axis_noise_cm=a.axis_noise_cm)}
        m = runs[k]
        bar.set_postfix_str(f"{task_name} seed {seed}: {m}")
        ts = time.time()
        r = B.run_method_trial(setups[sk], m, cfg, a.backend)
        r["wall_s"] = time.time() - ts
        results[k] = r
        bar.update(1)
        tqdm.write(f"{task_name:12s} seed {seed}  {m:26s} {'success' if r['success'] else 'FAIL   '} "
                   f"episodes {r['episodes']:4d}/{budget}  dense {100 * r['dense_metric']:5.1f}%  "
                   f"({r['wall_s']:.1f} s)", file=sys.stderr)
        out_rows = [_row(tb, mm, t, s, results[kk]) for tb, mm, t, s, kk in rows if kk in results]
        write_json(a.out / "ablate.json", {"config": _config(a, cfg, time.time() - t0, backend), "rows": out_rows})
    bar.close()
    wall = time.time() - t0
    out = write_json(a.out / "ablate.json", {"config": _config(a, cfg, wall, backend), "rows": out_rows,
                                             "summary": summarize(out_rows)})
    print(format_tables(out_rows, a.tables, budget))
    print(f"\nwrote {out}  ({wall:.1f} s)")
    if not a.no_plot:
        print(f"wrote {plot(out_rows, a.tables, a.out / 'ablate.png', budget)}")


def _config(a, cfg, wall, backend):
    import dataclasses
    c = {k: (str(v) if isinstance(v, pathlib.Path) else v) for k, v in vars(a).items()}
    c.update(cem=dataclasses.asdict(cfg), backend_resolved=backend, wall_s=wall,
             device=device_info())
    return c


def _row(table, method, task, seed, r):
    keep = ("success", "episodes", "dense_metric", "ranked_progress", "epochs", "init_kind", "true_kind",
            "init_axis_error_deg", "init_axis_error_cm", "final_axis_error_deg", "final_axis_error_cm",
            "sigmas", "pose", "wall_s", "representation", "use_grasp", "use_wrench", "history")
    return {"table": table, "method": method, "task": task, "seed": seed, **{k: r[k] for k in keep if k in r}}


def summarize(rows):
    """(table, method, task) -> successes, n, episodes mean/std, dense metric mean/std."""
    import numpy as np
    out = []
    for key in dict.fromkeys((r["table"], r["method"], r["task"]) for r in rows):
        rs = [r for r in rows if (r["table"], r["method"], r["task"]) == key]
        ep = np.array([r["episodes"] for r in rs], float)
        dm = np.array([r["dense_metric"] for r in rs], float)
        out.append({"table": key[0], "method": key[1], "task": key[2], "n": len(rs),
                    "successes": int(sum(r["success"] for r in rs)),
                    "episodes_mean": float(ep.mean()), "episodes_std": float(ep.std()),
                    "dense_mean": float(dm.mean()), "dense_std": float(dm.std())})
    return out


def format_tables(rows, tables, budget):
    """Both tables in the paper's format (success?, #episodes / budget, dense metric),
    mean +- std over seeds, with the paper's numbers beside them."""
    titles = {"III": "Table III: Action Representation Comparison",
              "IV": "Table IV: Ablation of Reward Components"}
    lines = []
    summ = summarize(rows)
    for tb in tables:
        ss = [s for s in summ if s["table"] == tb]
        if not ss:
            continue
        lines.append(f"\n{titles[tb]} (simulation, mean +- std over seeds)")
        lines.append(f"{'method':26s} {'task':13s} {'success?':>9s} {'#episodes':>17s} {'dense metric':>16s}"
                     f"   | paper: success  #ep  dense")
        last = None
        for s in ss:
            succ = f"{s['successes']}/{s['n']}"
            ep = f"{s['episodes_mean']:.1f}+-{s['episodes_std']:.1f}/{budget}"
            dm = f"{100 * s['dense_mean']:.0f}+-{100 * s['dense_std']:.0f}%"
            pp = PAPER.get((tb, s["method"]), {}).get(s["task"])
            ps = (f"{'Yes' if pp[0] else 'No':>7s} {pp[1]:>4d}/25 {('None' if pp[2] is None else str(pp[2]) + '%'):>5s}"
                  if pp else "")
            name = s["method"] if s["method"] != last else ""
            last = s["method"]
            lines.append(f"{name:26s} {s['task']:13s} {succ:>9s} {ep:>17s} {dm:>16s}   | {ps}")
    return "\n".join(lines)


def plot(rows, tables, path, budget):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    summ = summarize(rows)
    tables = [tb for tb in tables if any(s["table"] == tb for s in summ)]
    fig, axes = plt.subplots(len(tables), 3, figsize=(13, 3.6 * len(tables)), squeeze=False)
    for i, tb in enumerate(tables):
        ss = [s for s in summ if s["table"] == tb]
        methods = list(dict.fromkeys(s["method"] for s in ss))
        tasks = list(dict.fromkeys(s["task"] for s in ss))
        w = 0.8 / len(methods)
        x = np.arange(len(tasks))
        cols = [("success rate", lambda s: (s["successes"] / s["n"], 0.0)),
                (f"episodes used (of {budget})", lambda s: (s["episodes_mean"], s["episodes_std"])),
                ("dense metric (best progress)", lambda s: (s["dense_mean"], s["dense_std"]))]
        for j, (lbl, f) in enumerate(cols):
            ax = axes[i, j]
            for mi, m in enumerate(methods):
                v = [f(next(s for s in ss if s["method"] == m and s["task"] == t)) if
                     any(s["method"] == m and s["task"] == t for s in ss) else (np.nan, 0) for t in tasks]
                ax.bar(x + (mi - (len(methods) - 1) / 2) * w, [a for a, _ in v], w, yerr=[b for _, b in v],
                       capsize=3, label=m)
            ax.set_xticks(x, tasks, fontsize=8)
            ax.set_title(f"Table {tb}: {lbl}", fontsize=9)
            if j != 1:
                ax.set_ylim(0, 1.05)
        axes[i, 0].legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
