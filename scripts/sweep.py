#!/usr/bin/env python
"""Grid sweep of CEM fine-tuning from noisy simulated demos: tasks x demo noise levels x
seeds x population sizes, one trial per cell, resumable.

Each cell (task, noise level L, seed S, population P) places the object at a pose drawn
from seed S (the same pose for every L and P), fits a screw action to a simulated human
demo at noise level L (scripts/finetune.py --init demo), and runs CEM for --epochs
epochs of P episodes until the first success (screwjax.finetune.run_trial).

Every finished cell is written to OUT/cells/<task>__L<L>__s<S>__P<P>.json at once; a
rerun skips cells already there (so an interrupted sweep resumes), and refuses cells
written with different settings (--epochs, --elites, ...) unless --force. A cell that raises
(e.g. a simulated demo the fitter rejects) is written as <cell>.error.json with its traceback
and left out of the table; the sweep goes on, exits with status 1, and a rerun retries the
cell. At the end
the whole grid is summarised per (task, level, population) into

  OUT/sweep.csv   one row per (task, noise level, population): successes, success rate,
                  mean episodes / epochs to success (successful trials only), axis errors
  OUT/sweep.json  the same table, the configuration and every cell's flat record
  OUT/sweep.png   success rate and episodes-to-success vs noise level, one panel per task

With the MJX backend each population is sharded over --devices devices (default: all);
multi-host runs (JAX_COORDINATOR_ADDRESS / JAX_NUM_PROCESSES / JAX_PROCESS_ID, see
docs/scaling.md) run every cell on all processes and write on process 0 only.

Examples:
  python scripts/sweep.py                                        # tiny CPU default (3 cells)
  python scripts/sweep.py --tasks open_bottle,stir --noise-levels 1 2 3 4 5 --seeds 0 1 2
  python scripts/sweep.py --tasks all --populations 5 64 256 --backend mjx --devices 4
"""
from __future__ import annotations

import argparse
import csv
import functools
import importlib.util
import json
import math
import pathlib
import sys
import time
import traceback
from types import SimpleNamespace
from typing import Any, Optional

from screwjax.cli import (SEED_MAX, add_backend_arg, add_cem_search_args, device_info, devices_mesh,
                          exits_on_out_of_memory, note_backend, number_list, read_json_object, require,
                          require_cem_config, require_elites, require_writable, start_distributed, task_names,
                          write_json)

_HERE = pathlib.Path(__file__).resolve().parent
SUMMARY_FIELDS = ("task", "noise_level", "population", "trials", "successes", "success_rate",
                  "episodes_to_success_mean", "episodes_to_success_std", "epochs_to_success_mean",
                  "init_axis_error_deg_mean", "final_axis_error_deg_mean", "final_axis_error_cm_mean")
# Settings a stored cell must share with this run to be reused.
SETTINGS = ("epochs", "elites", "backend", "instance", "sigma_s", "sigma_q", "elite_pool", "param",
            "demo_sigma", "demo_sigma_scale")


def parse(argv: Optional[list[str]] = None) -> tuple[argparse.ArgumentParser, argparse.Namespace]:
    from tasks import TASKS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=["open_bottle"],
                   help=f"task names, space or comma separated, or 'all' ({', '.join(TASKS)}); default open_bottle")
    p.add_argument("--noise-levels", nargs="+", default=["1", "3", "5"],
                   help="demo noise levels 0..5 (scripts/finetune.py --demo-noise-level); default 1 3 5")
    p.add_argument("--seeds", nargs="+", default=["0"], help="seeds (one pose and one trial each); default 0")
    p.add_argument("--populations", nargs="+", default=["5"], help="episodes per CEM epoch; default 5")
    p.add_argument("--epochs", type=int, default=3, help="CEM epochs per trial (default 3; the paper: 5)")
    p.add_argument("--elites", type=int, default=None,
                   help="elite set size (default: min(P, max(3, round(P / 10))), i.e. 3 of 5, 26 of 256)")
    add_cem_search_args(p)
    p.add_argument("--demo-sigma", choices=["fit", "fixed"], default="fit",
                   help="first CEM spreads: widened to the demo fit's axis uncertainty (fit, default) "
                        "or --sigma-s/--sigma-q (fixed); see scripts/finetune.py")
    p.add_argument("--demo-sigma-scale", type=float, default=None,
                   help="--demo-sigma fit only: spreads = this many bootstrap standard deviations, in (0, 100] "
                        "(default 2)")
    add_backend_arg(p, "auto", "auto: MJX on a GPU/TPU, MuJoCo C on a CPU")
    p.add_argument("--devices", type=int, default=None,
                   help="devices to shard each population over (MJX only; default: all local devices)")
    p.add_argument("--instance", type=int, default=0, help="object instance (0 = training object)")
    p.add_argument("--out", default="runs/sweep",
                   help="output folder: cells/*.json (one per cell), sweep.csv, sweep.json, sweep.png "
                        "(default runs/sweep)")
    p.add_argument("--force", action="store_true", help="recompute cells that are already written")
    p.add_argument("--summarize-only", action="store_true",
                   help="run nothing: summarise the grid's cells already in OUT/cells (missing cells are "
                        "listed and left out), e.g. cells copied back from a GPU machine")
    p.add_argument("--no-plot", action="store_true", help="skip sweep.png (success rate and episodes vs noise level)")
    p.add_argument("--no-progress", action="store_true", help="no tqdm bar")
    a = p.parse_args(argv)
    a.tasks = task_names(p, a.tasks)
    a.noise_levels = number_list(p, "--noise-levels", a.noise_levels, int, maximum=5)
    a.seeds = number_list(p, "--seeds", a.seeds, int, maximum=SEED_MAX)
    a.populations = number_list(p, "--populations", a.populations, int, minimum=1)
    require(p, a, epochs=">= 1", devices=">= 1", sigma_s=">= 0", sigma_q=">= 0", instance=">= 0",
            demo_sigma_scale="0<..100")  # a scale past 100 only means a typo
    if a.demo_sigma_scale is not None and a.demo_sigma == "fixed":
        p.error("--demo-sigma-scale applies to --demo-sigma fit only; --demo-sigma fixed always uses "
                "--sigma-s/--sigma-q")
    a.demo_sigma_scale = 2.0 if a.demo_sigma_scale is None else a.demo_sigma_scale
    require_elites(p, a.elites, min(a.populations), "the smallest population")
    for population in a.populations:  # the CEM settings' own bounds, before any cell starts
        require_cem_config(p, lambda: cell_config(a, population))
    require_writable(p, a, out="dir")
    a.out = pathlib.Path(a.out)
    if (a.out / "cells").exists() and not (a.out / "cells").is_dir():  # found only when the first cell is written
        p.error(f"--out: {a.out / 'cells'} is a file; the sweep writes its cells into that folder")
    return p, a


def cell_config(a: argparse.Namespace, population: int):
    """The validated :class:`screwjax.cem.CEMConfig` of a cell with ``population`` episodes an epoch."""
    from screwjax import cem
    return cem.CEMConfig(population=population, elites=elites_for(population, a.elites), epochs=a.epochs,
                         sigma_s=a.sigma_s, sigma_q=a.sigma_q, elite_pool=a.elite_pool, param=a.param).validate()


def elites_for(population: int, elites: Optional[int]) -> int:
    """The elite set size for a population (``--elites`` or the default rule)."""
    return elites if elites is not None else min(population, max(3, round(population / 10)))


def cell_name(task: str, level: int, seed: int, population: int) -> str:
    return f"{task}__L{level}__s{seed}__P{population}"


@functools.lru_cache(maxsize=1)
def _finetune_script():
    """scripts/finetune.py as a module (its ``initial_action`` is the demo-init logic)."""
    spec = importlib.util.spec_from_file_location("_finetune_script", _HERE / "finetune.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_cell(task_name: str, level: int, seed: int, population: int, a: argparse.Namespace,
             mesh: Any = None) -> dict:
    """Run one cell's trial and return its flat record (plus the full trial under ``trial``).

    Pose: ``default_rng([seed, task index])`` (shared by every level and population);
    demo noise: ``default_rng([seed, task index, level])``; CEM key: ``PRNGKey(seed)``
    folded with the task index and level.
    """
    import jax
    import numpy as np
    from screwjax.finetune import axis_errors, run_trial
    from tasks import TASKS, get_task

    task = get_task(task_name)
    ti = TASKS.index(task_name)
    pose = task.sample_pose(np.random.default_rng([seed, ti]))
    init_args = SimpleNamespace(init="demo", demo_noise_level=level, instance=a.instance,
                                demo_sigma=a.demo_sigma, demo_sigma_scale=a.demo_sigma_scale)
    ft = _finetune_script()
    init, unc = ft.initial_action(task, pose, init_args, np.random.default_rng([seed, ti, level]))
    ang0, cm0 = axis_errors(task, init.s_hat, init.q, pose, a.instance)
    cfg = cell_config(a, population)
    key = jax.random.fold_in(jax.random.PRNGKey(seed), 16 * ti + level)
    sigma0 = ft.initial_sigma(cfg, unc, init_args)
    t0 = time.perf_counter()
    r = run_trial(task, init, pose, cfg, key, backend=a.backend, instance=a.instance, mesh=mesh,
                  sigma0=sigma0)
    wall = time.perf_counter() - t0
    return {"task": task_name, "noise_level": level, "seed": seed, "population": population,
            "elites": cfg.elites, "epochs_budget": cfg.epochs, "success": bool(r["success"]),
            "episodes": int(r["episodes"]), "epochs": int(r["epochs"]), "true_kind": task.kind,
            "init_kind": init.kind, "init_axis_error_deg": ang0, "init_axis_error_cm": cm0,
            "axis_error_deg": r["axis_error_deg"], "axis_error_cm": r["axis_error_cm"], "wall_s": wall,
            "trial": r}


# What a cell file must hold for the resume check and the summary (run_cell's record).
CELL_KEYS = {"task": str, "noise_level": int, "seed": int, "population": int, "success": bool,
             "episodes": int, "epochs": int, "init_axis_error_deg": float, "axis_error_deg": float,
             "axis_error_cm": float}


def read_cell(parser, f: pathlib.Path, cell: tuple, summarize_only: bool) -> dict:
    """The record in cell file ``f`` of grid cell ``(task, level, seed, population)``, or
    ``parser.error`` naming the file, what is wrong with it and what to do: a file cut short by
    a killed copy, hand-edited or of another grid must not stop the sweep with a traceback."""
    def bad(why: str):
        todo = ("delete it, then rerun without --summarize-only to recompute the cell" if summarize_only
                else "delete it or rerun with --force (recomputes every cell)")
        parser.error(f"{f.parent.name}/{f.name} is not a valid cell file ({why}); {todo}")
    try:
        c = read_json_object(f, "a cell record written by scripts/sweep.py")
    except ValueError as e:
        bad(str(e).split(": ", 1)[1])  # the file is named once, in bad()'s message
    missing = [k for k in ("settings", *CELL_KEYS) if k not in c]
    if missing:
        bad(f"lacks {', '.join(missing)}")
    if not isinstance(c["settings"], dict):
        bad(f"settings is a {type(c['settings']).__name__}, expected an object")
    for k, typ in CELL_KEYS.items():
        v = c[k]
        ok = (isinstance(v, bool) if typ is bool else
              v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) if typ is float else
              isinstance(v, typ) and not isinstance(v, bool))
        if not ok:
            bad(f"{k} is {v!r}, expected {'true/false' if typ is bool else 'a number' if typ is float else 'an integer' if typ is int else 'a string'}")
    got = (c["task"], c["noise_level"], c["seed"], c["population"])
    if got != tuple(cell):
        bad(f"it holds cell {cell_name(*got)}, not {cell_name(*cell)}")
    return c


def settings_of(a: argparse.Namespace, backend: str, population: int) -> dict:
    d = {k: getattr(a, k) for k in SETTINGS if k not in ("backend", "elites")}
    d.update(backend=backend, elites=elites_for(population, a.elites))
    return d


def _mean(xs: list[float]) -> Optional[float]:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(sum(xs) / len(xs)) if xs else None


def _std(xs: list[float]) -> Optional[float]:
    m = _mean(xs)
    if m is None:
        return None
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(math.sqrt(sum((x - m) ** 2 for x in xs) / len(xs)))


def summarise(cells: list[dict]) -> list[dict]:
    """One row per (task, noise level, population) over seeds, in grid order.

    ``episodes_to_success_*`` and ``epochs_to_success_mean`` average the successful
    trials only (``None`` when none succeeded); ``success_rate`` is successes / trials.
    """
    groups: dict[tuple, list[dict]] = {}
    for c in cells:
        groups.setdefault((c["task"], c["noise_level"], c["population"]), []).append(c)
    rows = []
    for (task, level, pop), cs in groups.items():
        ok = [c for c in cs if c["success"]]
        rows.append({"task": task, "noise_level": level, "population": pop, "trials": len(cs),
                     "successes": len(ok), "success_rate": len(ok) / len(cs),
                     "episodes_to_success_mean": _mean([c["episodes"] for c in ok]),
                     "episodes_to_success_std": _std([c["episodes"] for c in ok]),
                     "epochs_to_success_mean": _mean([c["epochs"] for c in ok]),
                     "init_axis_error_deg_mean": _mean([c["init_axis_error_deg"] for c in cs]),
                     "final_axis_error_deg_mean": _mean([c["axis_error_deg"] for c in cs]),
                     "final_axis_error_cm_mean": _mean([c["axis_error_cm"] for c in cs])})
    return rows


def write_csv(rows: list[dict], path: pathlib.Path) -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SUMMARY_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else (f"{r[k]:.4g}" if isinstance(r[k], float) else r[k]))
                        for k in SUMMARY_FIELDS})
    return path


def plot(rows: list[dict], path: pathlib.Path) -> pathlib.Path:
    """Success rate (top) and mean episodes to success (bottom) vs noise level, per task."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tasks = list(dict.fromkeys(r["task"] for r in rows))
    pops = sorted({r["population"] for r in rows})
    fig, ax = plt.subplots(2, len(tasks), figsize=(3.6 * len(tasks) + 0.8, 6.0), squeeze=False, sharex=True)
    for j, t in enumerate(tasks):
        for P in pops:
            rs = sorted((r for r in rows if r["task"] == t and r["population"] == P), key=lambda r: r["noise_level"])
            if not rs:
                continue
            L = [r["noise_level"] for r in rs]
            ax[0, j].plot(L, [r["success_rate"] for r in rs], "o-", label=f"P={P}")
            ep = [r["episodes_to_success_mean"] for r in rs]
            ax[1, j].plot(L, [float("nan") if e is None else e for e in ep], "o-", label=f"P={P}")
        ax[0, j].set(title=t, ylim=(-0.05, 1.05), ylabel="success rate" if j == 0 else None)
        ax[1, j].set(xlabel="demo noise level", ylabel="episodes to success\n(successful trials)" if j == 0 else None)
        ax[1, j].set_xticks(sorted({r["noise_level"] for r in rows}))
    ax[0, -1].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


@exits_on_out_of_memory("lower --populations, shard them over more GPUs with --devices, or roll out on the CPU "
                        "cores with --backend c", host_hint="lower --populations")
def main(argv: Optional[list[str]] = None) -> Optional[dict]:
    parser, a = parse(argv)
    start_distributed(parser)
    from screwjax import shard
    import numpy as np
    from tqdm import tqdm
    from tasks import get_task

    for t in a.tasks:
        try:
            get_task(t).params(a.instance)
        except ModuleNotFoundError as e:
            parser.error(f"--tasks {t}: its module is missing in this checkout ({e})")
        except ValueError as e:
            parser.error(f"--instance: {e}")
    main_proc = shard.is_main_process()
    backend = note_backend(a.backend)
    mesh = devices_mesh(parser, backend, a.devices, main_proc)

    grid = [(t, L, s, P) for t in a.tasks for L in a.noise_levels for P in a.populations for s in a.seeds]
    cell_dir = a.out / "cells"
    # Which cells are done is decided on process 0 (the only one that writes) and broadcast.
    done = np.zeros(len(grid), np.int32)
    if main_proc and not a.force:
        for i, (t, L, s, P) in enumerate(grid):
            f = cell_dir / f"{cell_name(t, L, s, P)}.json"
            if f.exists() or f.is_symlink():
                old = read_cell(parser, f, (t, L, s, P), a.summarize_only)["settings"]
                new = json.loads(json.dumps(settings_of(a, backend, P)))
                diff = {k: (old.get(k), v) for k, v in new.items() if old.get(k) != v}
                if diff:
                    # Summarizing cells copied back from a GPU: give their settings, not --force
                    # (which --summarize-only refuses).
                    todo = ("pass the flags they were written with (" +
                            ", ".join(f"--{k.replace('_', '-')} {o}" if o is not None else f"no --{k.replace('_', '-')}"
                                      for k, (o, _) in diff.items()) + ")"
                            if a.summarize_only else "use another --out or --force")
                    parser.error(f"{f} was written with other settings "
                                 f"({', '.join(f'{k}: {o!r} there, {n!r} now' for k, (o, n) in diff.items())}); "
                                 f"{todo}")
                done[i] = 1
    done = shard.broadcast_from_main(done)
    todo = [c for c, d in zip(grid, done) if not d]
    if a.summarize_only:
        if a.force:
            parser.error("--summarize-only and --force exclude each other")
        if main_proc and todo:
            print(f"--summarize-only: {len(todo)} of {len(grid)} cells are not in {cell_dir} and are left out: "
                  + ", ".join(cell_name(*c) for c in todo[:8]) + (" ..." if len(todo) > 8 else ""), flush=True)
        grid = [c for c, d in zip(grid, done) if d]
        if not grid:
            parser.error(f"--summarize-only: none of the grid's cells are in {cell_dir}")
        todo = []
    if main_proc:
        print(f"sweep: {len(grid)} cells ({len(a.tasks)} tasks x {len(a.noise_levels)} levels x "
              f"{len(a.populations)} populations x {len(a.seeds)} seeds), {len(grid) - len(todo)} already in "
              f"{cell_dir}, backend {backend}"
              + (f", {shard.describe(mesh, max(a.populations))['devices']} device(s)" if mesh is not None else ""),
              flush=True)
    t0 = time.time()
    bar = tqdm(total=len(grid), initial=len(grid) - len(todo), unit="cell", file=sys.stderr,
               disable=a.no_progress or not main_proc)
    errors = []
    for t, L, s, P in todo:
        name = cell_name(t, L, s, P)
        bar.set_description(f"{t} L{L} s{s} P{P}")
        try:
            rec = run_cell(t, L, s, P, a, mesh)
        except Exception as e:  # one bad cell (e.g. a demo the fitter rejects) must not end the sweep
            # Every process runs the same cell with the same inputs, so all of them land here.
            err = {"cell": name, "error": f"{type(e).__name__}: {e}",
                   "traceback": traceback.format_exc().splitlines()[-12:]}
            errors.append(err)
            if main_proc:
                print(f"\nsweep: cell {name} raised {err['error']}; recorded in "
                      f"{cell_dir / (name + '.error.json')}, the sweep goes on (a rerun retries it)",
                      file=sys.stderr, flush=True)
                write_json(cell_dir / f"{name}.error.json", {"settings": settings_of(a, backend, P),
                                                             "device": device_info(), **err})
            bar.update(1)
            continue
        if main_proc:
            write_json(cell_dir / f"{name}.json",
                       {"settings": settings_of(a, backend, P),
                        "sharding": shard.describe(mesh, P), "device": device_info(), **rec})
            (cell_dir / f"{name}.error.json").unlink(missing_ok=True)
        bar.update(1)
        bar.set_postfix(ok=rec["success"], episodes=rec["episodes"])
    bar.close()
    if not main_proc:
        return None
    cells = []
    failed = {e["cell"] for e in errors}
    for t, L, s, P in grid:
        if cell_name(t, L, s, P) in failed:
            continue
        c = read_cell(parser, cell_dir / f"{cell_name(t, L, s, P)}.json", (t, L, s, P), a.summarize_only)
        c.pop("trial", None)
        cells.append(c)
    rows = summarise(cells)
    config = {k: (str(v) if isinstance(v, pathlib.Path) else v) for k, v in vars(a).items()}
    config.update(backend_resolved=backend, wall_s=time.time() - t0, cells_run=len(todo), device=device_info())
    out = {"config": config, "summary": rows, "cells": cells, "errors": errors}
    write_json(a.out / "sweep.json", out)
    write_csv(rows, a.out / "sweep.csv")
    print_table(rows)
    if errors:
        print(f"\n{len(errors)} cell(s) raised an error and are left out of the table: "
              + ", ".join(e["cell"] for e in errors) + f" (details in {cell_dir}/*.error.json)")
    print(f"\nwrote {a.out / 'sweep.csv'}, {a.out / 'sweep.json'}")
    if not a.no_plot and rows:  # no cell finished (all failed): nothing to draw
        print(f"wrote {plot(rows, a.out / 'sweep.png')}")
    return out


def print_table(rows: list[dict]) -> None:
    print(f"\n{'task':13s} {'level':>5s} {'P':>5s} {'success':>9s} {'episodes':>9s} {'init err':>9s} {'final err':>9s}")
    f = lambda x, fmt: "-" if x is None else format(x, fmt)
    for r in rows:
        print(f"{r['task']:13s} {r['noise_level']:>5d} {r['population']:>5d} "
              f"{r['successes']:>4d}/{r['trials']:<4d} {f(r['episodes_to_success_mean'], '9.1f')} "
              f"{f(r['init_axis_error_deg_mean'], '8.1f')}° {f(r['final_axis_error_deg_mean'], '8.1f')}°")


if __name__ == "__main__":
    res = main()
    sys.exit(1 if res and res["errors"] else 0)
