#!/usr/bin/env python
"""Is the demo fit's bootstrap uncertainty right? Real error vs bootstrap spread per task.

For each task: N simulated human demos at one noise level (poses from
``default_rng(1000 + i)``), each fitted with ``fit_screw``; the fit of the task's kind is
compared with the truth (the real error) and with ``extract.axis_uncertainty`` (the
bootstrap rms). Prints one row per task and writes JSON. Runs on a CPU in a few minutes.

  python benchmarks/uncertainty_calibration.py --tasks all --level 3 --demos 12
"""
from __future__ import annotations

import argparse
import pathlib

import numpy as np


def main(argv=None):
    from screwjax.cli import path_arg, task_names
    from tasks import TASKS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="all", help=f"comma list or 'all' ({', '.join(TASKS)})")
    p.add_argument("--level", type=int, default=3, choices=[1, 2, 3, 4, 5], help="demo noise level")
    p.add_argument("--demos", type=int, default=12, help="demos per task (>= 2)")
    p.add_argument("--out", type=path_arg, default=pathlib.Path("runs/uncertainty_calibration.json"),
                   help="output JSON file: per task, real rms vs bootstrap axis error, deg and cm "
                        "(default runs/uncertainty_calibration.json)")
    a = p.parse_args(argv)
    names = task_names(p, a.tasks)
    from screwjax.cli import require, require_writable, write_json
    require(p, a, demos="2..10000")
    require_writable(p, a, out="file")
    import jax.numpy as jnp
    from screwjax.extract import axis_uncertainty, fit_screw
    from screwjax.finetune import axis_errors
    from screwjax.screw import transform_axis
    from tasks import get_task
    from tasks.demo import simulated_demo

    rows = []
    print(f"{'task':14s} {'real rms deg':>13s} {'bootstrap deg':>14s} {'ratio':>6s} {'real rms cm':>12s} {'bootstrap cm':>13s}")
    for n in names:
        task = get_task(n)
        real, boot = [], []
        for i in range(a.demos):
            rng = np.random.default_rng(1000 + i)
            pose = task.sample_pose(rng)
            L, R = simulated_demo(task, pose, a.level, rng)
            fit = fit_screw(L, R)
            f = fit.fits[task.kind]
            s, q = transform_axis(L[0], jnp.asarray(f.s_hat), jnp.asarray(f.q))
            real.append(axis_errors(task, np.asarray(s), np.asarray(q), pose))
            u = axis_uncertainty(fit, kind=task.kind)
            boot.append((np.degrees(u.direction_rad), 100 * u.position_m))
        real, boot = np.array(real), np.array(boot)
        row = {"task": n, "level": a.level, "demos": a.demos,
               "real_rms_deg": float(np.sqrt(np.mean(real[:, 0] ** 2))), "bootstrap_deg": float(boot[:, 0].mean()),
               "real_rms_cm": float(np.sqrt(np.mean(real[:, 1] ** 2))), "bootstrap_cm": float(boot[:, 1].mean())}
        row["ratio"] = row["real_rms_deg"] / row["bootstrap_deg"]
        rows.append(row)
        print(f"{n:14s} {row['real_rms_deg']:13.1f} {row['bootstrap_deg']:14.1f} {row['ratio']:6.2f} "
              f"{row['real_rms_cm']:12.2f} {row['bootstrap_cm']:13.2f}", flush=True)
    write_json(a.out, {"rows": rows})
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
