#!/usr/bin/env python
"""How much of the Newton solver's caps does each task's physics use? MuJoCo C, step by step.

Batched MJX pays the scene's caps (4 Newton iterations, 8 line-search iterations) at every
step of every rollout: a vmapped while-loop runs until the last rollout of the batch has
converged, and the line search is a fixed-length scan. MuJoCo C stops each step's solver as
soon as it converges. This script steps each task's true action at one novel pose (and the
same axis tilted by ``--tilt-deg``, which ends in ``high_force`` on most tasks) one step at a
time in MuJoCo C and records, per step, the Newton iterations used (``mjData.solver_niter``)
and the cost evaluations of each iteration's line search (``mjData.solver[i].neval``).

MuJoCo C splits a scene into independent islands of bodies (on by default) and solves each on
its own, so each step has one count per island (``mjData.nisland``; island ``k``'s iterations
are ``solver_niter[k]``, its line-search records ``solver[k * mjNSOLVER + i]``). Reported per
step: the largest island's count (``newton_mean`` / ``newton_max``; at the cap when any island
is) and the sum over islands (``newton_sum_mean``, C's total iterations); batched MJX solves the
whole scene as one system and pays the caps every step. The steps before the manipulation
run with the task's grasp caps where it has its own (close_laptop: 6, 12), as in the engines;
``grasp_caps`` in the JSON.

Together with ``success_region.py --solver ITERS,LS`` (which caps lower still keep every
task's true action succeeding) it says what an MJX epoch could save. Prints one line per
task and action, writes JSON.

  python benchmarks/solver_iterations.py --out runs/solver_iterations.json
"""
from __future__ import annotations

import argparse
import pathlib

import numpy as np


def main(argv=None):
    from screwjax.cli import SEED_RANGE, add_solver_arg, path_arg, require, task_names
    from tasks import TASKS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="all", help=f"comma list or 'all' ({', '.join(TASKS)})")
    p.add_argument("--seed", type=int, default=0, help="seeds the poses and the tilt's direction (default 0)")
    p.add_argument("--tilt-deg", type=float, default=6.0,
                   help="also run the true axis tilted by this angle (deg; 0: only the true axis; default 6)")
    add_solver_arg(p)
    p.add_argument("--out", type=path_arg, default=pathlib.Path("runs/solver_iterations.json"),
                   help="output JSON (default runs/solver_iterations.json)")
    a = p.parse_args(argv)
    names = task_names(p, a.tasks)
    require(p, a, tilt_deg="0..180", seed=SEED_RANGE)  # past 180 deg a tilt wraps round to a smaller one
    from screwjax.cli import device_info, require_writable, setup_jax, write_json
    require_writable(p, a, out="file")
    setup_jax()
    import jax.numpy as jnp
    import mujoco
    from screwjax.engines import CEngine
    from screwjax.execute import make_plans
    from screwjax.screw import ScrewAction, perturb_axis
    from tasks import get_task, gripper

    rng = np.random.default_rng(a.seed)
    res = {"config": {**vars(a), "out": str(a.out)}, "device": device_info(), "tasks": {}}
    for name in names:
        task = get_task(name).with_solver(a.solver)
        m, m_grasp = task.model(0), task.grasp_model(0)
        pose = task.sample_pose(rng)
        true = task.true_action(pose)
        labels, axes = ["true"], [(np.asarray(true.s_hat, np.float64), np.asarray(true.q, np.float64))]
        if a.tilt_deg > 0:
            labels.append(f"tilt {a.tilt_deg:g} deg")
            axes.append(perturb_axis(true.s_hat, true.q, a.tilt_deg, 0.0, rng))
        act = ScrewAction(kind=task.kind, s_hat=jnp.asarray(np.stack([x[0] for x in axes]), jnp.float32),
                          q=jnp.asarray(np.stack([x[1] for x in axes]), jnp.float32), g_l=true.g_l, g_r=true.g_r)
        eng = CEngine(m, task.timing, gripper.FINGER_OPEN, nthread=1, m_grasp=m_grasp)
        qpos, ctrl = eng.controls(make_plans(task, act, [pose] * len(labels)))
        res["tasks"][name] = {"caps": [int(m.opt.iterations), int(m.opt.ls_iterations)], "actions": {}}
        if eng.grasp_steps:  # the caps of the steps before the manipulation, where they differ
            res["tasks"][name]["grasp_caps"] = [int(m_grasp.opt.iterations), int(m_grasp.opt.ls_iterations)]
        d = mujoco.MjData(m)
        for b, label in enumerate(labels):
            mujoco.mj_resetData(m, d)
            d.qpos[:] = qpos[b]
            niter, nsum, nisl, neval, cap = [], [], [], [], []
            for t, u in enumerate(ctrl[b]):
                mt = eng.model_at(t)  # as the engines step it
                mujoco.mj_setState(mt, d, u, eng.spec)
                mujoco.mj_step(mt, d)
                n_isl = max(int(d.nisland), 1)
                ks = [int(k) for k in d.solver_niter[:n_isl]]
                niter.append(max(ks))
                nsum.append(sum(ks))
                nisl.append(int(d.nisland))
                cap.append(mt.opt.iterations)
                for isl, k in enumerate(ks):
                    neval.extend(int(d.solver[isl * mujoco.mjNSOLVER + i].neval) for i in range(min(k, mt.opt.iterations)))
            niter, nsum, neval = np.array(niter), np.array(nsum), np.array(neval)
            row = {"steps": len(niter), "newton_mean": float(niter.mean()), "newton_max": int(niter.max()),
                   "newton_frac_at_cap": float((niter >= np.array(cap)).mean()),
                   "newton_sum_mean": float(nsum.mean()), "islands_mean": float(np.mean(nisl)),
                   "ls_evals_mean": float(neval.mean()) if neval.size else 0.0,
                   "ls_evals_max": int(neval.max()) if neval.size else 0}
            res["tasks"][name]["actions"][label] = row
            print(f"{name:13s} {label:13s} Newton iterations a step: largest island mean {row['newton_mean']:.2f}, "
                  f"max {row['newton_max']} (cap {m.opt.iterations}; at the cap {100 * row['newton_frac_at_cap']:.1f} % "
                  f"of steps), summed over {row['islands_mean']:.2f} islands {row['newton_sum_mean']:.2f}; "
                  f"line-search evaluations an iteration: mean {row['ls_evals_mean']:.2f}, "
                  f"max {row['ls_evals_max']} (cap {m.opt.ls_iterations})", flush=True)
    write_json(a.out, res)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
