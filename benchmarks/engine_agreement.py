#!/usr/bin/env python
"""Do MJX's float32 rollouts (and the GPU's TF32 matmuls) give MuJoCo C's outcomes? Candidate by candidate.

For each task, at one novel pose, a grid of screw actions around the true one (each tilt in
``--angles-deg`` x each shift in ``--offsets-cm`` x ``--directions`` random directions, as in
``success_region.py``) is rolled out once in MuJoCo C (float64, the reference) and once in
MJX for each matmul precision in ``--precisions`` (JAX's names: ``default`` is what every
script uses; on an NVIDIA GPU since Ampere it lets float32 matmuls run in TF32, a 10-bit
mantissa; ``high`` is bf16 x 3; ``highest`` full float32). Each rollout is scored as the CEM
scores it. Per precision the script reports how many candidates have the same success, the
same failure mode and the same waypoint count as in C, and how far the mean wrench is from
C's, and the same against the first precision listed; and the MJX batch's wall time (second
call, after the compile). Writes JSON.

On a CPU ``default`` and ``highest`` are the same arithmetic (no TF32), so the comparison
says what float32 and the iterative solver alone do; the GPU is where TF32 can matter.
``--solver ITERS,LS`` runs both engines with other Newton-solver caps (a what-if of the tasks'
own): whether a difference is the caps'. ``--mjx-backend mjx-warp`` compares MJX's MuJoCo Warp
implementation instead of its JAX one (the JSON's ``mjx`` rows are then Warp's).

  python benchmarks/engine_agreement.py --tasks open_bottle,close_laptop --precisions default,highest
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import pathlib
import time

import numpy as np

from screwjax.cli import GRID_OUT_OF_MEMORY_HINT, exits_on_out_of_memory


def agreement(ref, other, wrench_tol: tuple[float, float] = (0.3, 1.0)) -> dict:
    """Compare two batches of :class:`screwjax.reward.Signals` (numpy fields, ``(B,)``),
    candidate by candidate. ``wrench_tol = (rtol, atol N)`` is the tolerance of the mean
    wrench (``tests/test_engines.py``'s). Returns counts and the indices that differ."""
    n = len(ref.success)
    same_success = ref.success == other.success
    same_failure = ref.failure == other.failure
    dwp = np.abs(ref.waypoints.astype(int) - other.waypoints.astype(int))
    both = np.isfinite(ref.mean_wrench) & np.isfinite(other.mean_wrench)
    dw = np.abs(ref.mean_wrench - other.mean_wrench)
    rtol, atol = wrench_tol
    wrench_ok = both & (dw <= atol + rtol * np.abs(ref.mean_wrench))
    dwb = dw[both]
    return {
        "n": int(n), "successes_ref": int(ref.success.sum()), "successes": int(other.success.sum()),
        "same_success": int(same_success.sum()), "same_failure": int(same_failure.sum()),
        "same_waypoints": int((dwp == 0).sum()), "waypoints_within_3": int((dwp <= 3).sum()),
        "wrench_within_tol": int(wrench_ok.sum()), "wrench_compared": int(both.sum()),
        "wrench_abs_diff_median_n": float(np.median(dwb)) if dwb.size else None,
        "wrench_abs_diff_max_n": float(dwb.max()) if dwb.size else None,
        "differ_success": np.flatnonzero(~same_success).tolist(),
        "differ_failure": np.flatnonzero(~same_failure).tolist(),
    }


def precision_context(name: str):
    """``default`` traces with no context at all, so its compiles are the ones every other
    script makes (and shares through the persistent cache)."""
    import jax
    return contextlib.nullcontext() if name == "default" else jax.default_matmul_precision(name)


@exits_on_out_of_memory(GRID_OUT_OF_MEMORY_HINT)
def main(argv=None):
    from screwjax.cli import (MATMUL_PRECISIONS as PRECISIONS, add_grid_args, add_mjx_backend_arg, add_solver_arg,
                              grid_args, path_arg, task_names)
    from tasks import TASKS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="open_bottle", help=f"comma list or 'all' ({', '.join(TASKS)}; default open_bottle)")
    add_grid_args(p, "0,2,4,6,9", "0,1", 12)
    p.add_argument("--precisions", default="default,highest",
                   help=f"comma list of MJX matmul precisions to compare with C ({', '.join(PRECISIONS)}; "
                        "default default,highest)")
    add_mjx_backend_arg(p, "the MJX engine compared with C")
    add_solver_arg(p)
    p.add_argument("--out", type=path_arg, default=pathlib.Path("runs/engine_agreement.json"),
                   help="output JSON, rewritten after every task (default runs/engine_agreement.json)")
    a = p.parse_args(argv)
    names = task_names(p, a.tasks)
    angles, offsets = grid_args(p, a)
    precs = [x.strip() for x in a.precisions.split(",")]
    bad = [x for x in precs if x not in PRECISIONS]
    if bad or len(set(precs)) != len(precs):
        p.error(f"--precisions: expected distinct names from {', '.join(PRECISIONS)}, got {a.precisions!r}")
    from screwjax.cli import device_info, note_backend, require_writable, setup_jax, write_json
    require_writable(p, a, out="file")
    setup_jax()
    mjx = note_backend(a.mjx_backend, "--mjx-backend")  # mjx-warp without Warp stops here
    import jax
    from screwjax.engines import physics_warnings
    from screwjax.execute import execute
    from screwjax.screw import perturbation_grid
    from tasks import get_task

    rng = np.random.default_rng(a.seed)
    res = {"config": {**vars(a), "out": str(a.out)}, "device": device_info(), "tasks": {}}
    for name in names:
        task = get_task(name).with_solver(a.solver)
        pose = task.sample_pose(rng)
        true = task.true_action(pose)
        act, rows = perturbation_grid(true, angles, offsets, a.directions, rng)
        poses = [pose] * len(rows)
        t0 = time.perf_counter()
        ref = jax.tree.map(np.asarray, execute(task, act, poses, backend="c"))
        row = {"kind": task.kind, "pose": dataclasses.asdict(pose), "candidates": len(rows),
               "cells": rows, "c_s": round(time.perf_counter() - t0, 3),
               "c": {"success": ref.success.tolist(), "failure": ref.failure.tolist(),
                     "waypoints": ref.waypoints.tolist()}, "mjx": {}}
        print(f"{name}: {len(rows)} candidates, C: {int(ref.success.sum())} succeed", flush=True)
        for prec in precs:
            with precision_context(prec):
                t0 = time.perf_counter()
                jax.block_until_ready(execute(task, act, poses, backend=mjx))
                first = time.perf_counter() - t0
                t0 = time.perf_counter()
                sig = jax.tree.map(np.asarray, jax.block_until_ready(execute(task, act, poses, backend=mjx)))
                again = time.perf_counter() - t0
            ag = agreement(ref, sig)
            ag.update(first_call_s=round(first, 2), mjx_s=round(again, 3),
                      differ=[{"cell": rows[i], "c": [bool(ref.success[i]), int(ref.failure[i]), int(ref.waypoints[i])],
                               "mjx": [bool(sig.success[i]), int(sig.failure[i]), int(sig.waypoints[i])]}
                              for i in sorted(set(ag["differ_success"]) | set(ag["differ_failure"]))])
            if prec != precs[0]:  # the precisions against each other, without C's float64 in between
                ag["vs_" + precs[0]] = {k: v for k, v in agreement(first_sig, sig).items()
                                        if not k.startswith("differ")}
            else:
                first_sig = sig
            row["mjx"][prec] = ag
            print(f"  {mjx} {prec:8s}: succeed {ag['successes']:3d} (C {ag['successes_ref']}); same success "
                  f"{ag['same_success']}/{ag['n']}, failure mode {ag['same_failure']}/{ag['n']}, waypoints "
                  f"{ag['same_waypoints']}/{ag['n']} (within 3: {ag['waypoints_within_3']}); mean wrench within "
                  f"30 % + 1 N {ag['wrench_within_tol']}/{ag['wrench_compared']} (median |diff| "
                  f"{ag['wrench_abs_diff_median_n'] or 0:.3f} N); batch {ag['mjx_s']:.2f} s after a "
                  f"{ag['first_call_s']:.0f} s first call", flush=True)
            if prec != precs[0]:
                v = ag["vs_" + precs[0]]
                print(f"    against MJX {precs[0]}: same success {v['same_success']}/{v['n']}, failure mode "
                      f"{v['same_failure']}/{v['n']}, waypoints {v['same_waypoints']}/{v['n']}", flush=True)
        res["tasks"][name] = row
        res["physics_warnings_c"] = physics_warnings()[0]
        write_json(a.out, res)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
