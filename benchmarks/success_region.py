#!/usr/bin/env python
"""How wrong may a screw axis be and still succeed? Success rate against axis error per task.

For each task, at one novel pose: the true axis is rotated by exactly ``a`` degrees about a
random direction normal to it (about its stored point ``q``, or with ``--pivot grasp`` about
its point nearest the right grasp, where the tilt alone does not move the line at the hand) and (rotational kinds) shifted by exactly ``d`` cm normal to
it, ``--directions`` random directions per grid cell; every such action is rolled out
(grasps at the true grasp points) and scored as CEM would score it. Prints per cell the
success count and the failure modes, writes JSON and a PNG heat map (success fraction over
angle x offset per task). This is the width of the target the paper's 25-episode CEM budget
has to hit; ``--high-force-scale`` shows how much of it the force threshold decides, and
``--solver ITERS,LS`` whether lower Newton solver caps (what batched MJX pays for) change it.

  python benchmarks/success_region.py --tasks all --out runs/success_region
"""
from __future__ import annotations

import argparse
import dataclasses
import pathlib
import time

import numpy as np

from screwjax.cli import GRID_OUT_OF_MEMORY_HINT, exits_on_out_of_memory


@exits_on_out_of_memory(GRID_OUT_OF_MEMORY_HINT)
def main(argv=None):
    from screwjax.cli import add_grid_args, add_solver_arg, grid_args, path_arg, task_names
    from tasks import TASKS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="all", help=f"comma list or 'all' ({', '.join(TASKS)})")
    add_grid_args(p, "0,2,4,6,9,12", "0,1,2", 12)
    p.add_argument("--high-force-scale", type=float, default=1.0,
                   help="multiply each task's high_force threshold (a what-if; 1 = the task's own)")
    p.add_argument("--pivot", default="axis", choices=["axis", "grasp"],
                   help="the tilt turns the true line about its stored point q (axis, default) or about "
                        "its point nearest the right grasp (grasp): see screwjax.screw.perturb_axis")
    add_solver_arg(p)
    p.add_argument("--backend", default="c", choices=["c", "mjx", "auto"],
                   help="rollout engine: c (MuJoCo C, default), mjx, auto (MJX on a GPU/TPU, C on a CPU)")
    p.add_argument("--out", type=path_arg, default=pathlib.Path("runs/success_region"),
                   help="output folder: success_region.json, success_region.png (default runs/success_region)")
    a = p.parse_args(argv)
    names = task_names(p, a.tasks)
    angles, offsets = grid_args(p, a)
    from screwjax.cli import device_info, require, require_writable, setup_jax, write_json
    require(p, a, high_force_scale="0<..1000")  # a float32 threshold: past ~1e38 it is inf
    require_writable(p, a, out="dir")
    setup_jax()
    import jax
    from screwjax.episode import FAILURES
    from screwjax.execute import execute
    from screwjax.screw import perturbation_grid
    from tasks import get_task

    rng = np.random.default_rng(a.seed)
    res = {"config": {**vars(a), "out": str(a.out)}, "device": device_info(), "tasks": {}}
    t_start = time.perf_counter()
    for name in names:
        task = get_task(name).with_high_force_scale(a.high_force_scale).with_solver(a.solver)
        pose = task.sample_pose(rng)
        true = task.true_action(pose)
        act, rows = perturbation_grid(true, angles, offsets, a.directions, rng, a.pivot)
        sig_all = jax.tree.map(np.asarray, execute(task, act, [pose] * len(rows), backend=a.backend))
        cells = []
        for i in range(0, len(rows), a.directions):
            (ang, off), sig = rows[i], jax.tree.map(lambda x: x[i:i + a.directions], sig_all)
            fails = {FAILURES[k]: int((sig.failure == k).sum()) for k in np.unique(sig.failure)}
            cell = {"angle_deg": ang, "offset_cm": off, "successes": int(sig.success.sum()),
                    "n": a.directions, "mean_waypoints": float(sig.waypoints.mean()), "failures": fails}
            cells.append(cell)
            print(f"{name:13s} {ang:5.1f} deg {off:4.1f} cm  success {cell['successes']:2d}/{a.directions}"
                  f"  waypoints {cell['mean_waypoints']:4.1f}  {fails}", flush=True)
        res["tasks"][name] = {"kind": task.kind, "pose": dataclasses.asdict(pose),
                              "high_force": task.thresholds.high_force, "cells": cells}
    res["wall_s"] = round(time.perf_counter() - t_start, 1)
    a.out.mkdir(parents=True, exist_ok=True)
    write_json(a.out / "success_region.json", res)
    plot(res, angles, offsets, a.out / "success_region.png")
    print(f"wrote {a.out / 'success_region.json'} and success_region.png ({res['wall_s']} s)")


def plot(res, angles, offsets, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(res["tasks"])
    fig, axes = plt.subplots(1, len(names), figsize=(2.6 * len(names), 3.0), squeeze=False)
    for ax, name in zip(axes[0], names):
        t = res["tasks"][name]
        offs = sorted({c["offset_cm"] for c in t["cells"]})
        M = np.full((len(offs), len(angles)), np.nan)
        for c in t["cells"]:
            M[offs.index(c["offset_cm"]), angles.index(c["angle_deg"])] = c["successes"] / c["n"]
        ax.imshow(M, vmin=0, vmax=1, cmap="viridis", origin="lower", aspect="auto")
        ax.set_xticks(range(len(angles)), [f"{x:g}" for x in angles])
        ax.set_yticks(range(len(offs)), [f"{x:g}" for x in offs])
        for (i, j), v in np.ndenumerate(M):
            ax.text(j, i, f"{v:.0%}", ha="center", va="center", fontsize=7, color="w" if v < 0.6 else "k")
        ax.set_title(f"{name} ({t['kind']})", fontsize=9)
        ax.set_xlabel("axis tilt (deg)")
    axes[0][0].set_ylabel("axis shift (cm)")
    solver = res["config"].get("solver")
    what = f"high_force x {res['config']['high_force_scale']:g}" + (f", solver caps {solver[0]},{solver[1]}" if solver else "")
    if res["config"].get("pivot", "axis") == "grasp":
        what += ", tilted about the grasp"
    fig.suptitle(f"success fraction vs axis error ({what})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
