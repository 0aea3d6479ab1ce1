#!/usr/bin/env python
"""CEM epoch wall time and rollout throughput: MJX (vmap of scan) vs MuJoCo C (mujoco.rollout).

For each task and population P: compile the fused MJX epoch (ask -> rollout -> score ->
tell, one jit call), time 5 epochs after compilation, and time rollouts of the same episode in
MuJoCo C with one thread per CPU core: by default CEM's first-epoch candidates at that
population (uniform within the spreads around the initial axis), which at a population MJX
also runs are the same draws as its first timed epoch; ``--c-plans initial`` rolls out
P copies of the initial axis instead, as every row before session 38 did (on the 2-core CPU,
C ran those about 5 % faster than the candidates). Writes JSON.

  python benchmarks/bench_cem.py --quick                 # CPU smoke run
  python benchmarks/bench_cem.py --tasks open_bottle --populations 64,256,512,1024,4096
"""
from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import time

from screwjax.cli import (add_mjx_backend_arg, add_precision_arg, add_solver_arg, device_info, exits_on_out_of_memory,
                          note_backend, number_list, require_writable, set_precision, setup_jax, task_names,
                          write_json)


def gpu_name() -> str:
    try:
        return subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
                              capture_output=True, text=True, timeout=20).stdout.strip() or "none"
    except Exception:
        return "none"


@exits_on_out_of_memory("lower --populations or --epochs (CEM keeps every epoch's candidates)")
def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="open_bottle", help="comma-separated task names or 'all' (default open_bottle)")
    p.add_argument("--populations", default=None,
                   help="comma-separated CEM populations (episodes per epoch) to time; elites max(1, P // 10) "
                        "(default 64,256,512,1024,4096; --quick: 4)")
    p.add_argument("--epochs", type=int, default=None,
                   help="MJX epochs timed after compiling, per population (default 5; --quick: 2)")
    p.add_argument("--c-populations", default=None,
                   help="populations for the C engine (default: same; 'none': no C rows)")
    p.add_argument("--c-repeats", type=int, default=None,
                   help="timed C batches per row after a warm-up; the row reports their median and keeps "
                        "each (c_batch_s_each): one batch's rate varied 1.6x on one warm GPU machine "
                        "(docs/benchmarks.md, session 18) (default 3; --quick: 1)")
    p.add_argument("--c-plans", choices=["candidates", "initial"], default="candidates",
                   help="what C rolls out: CEM's first-epoch candidates (default; MJX's first timed epoch "
                        "at the same population) or P copies of the initial axis (the rows before session 38)")
    add_mjx_backend_arg(p, "the engine of the MJX rows")
    add_solver_arg(p)
    add_precision_arg(p)
    p.add_argument("--skip-mjx", action="store_true", help="no MJX compile or timing: MuJoCo C rows only")
    p.add_argument("--quick", action="store_true",
                   help="tiny CPU smoke run: --populations 4, --epochs 2, --c-repeats 1 unless given")
    p.add_argument("--compile-only", action="store_true",
                   help="compile and run each MJX epoch once, time nothing: fills the persistent "
                        "compilation cache (several of these can run side by side)")
    p.add_argument("--out", default="runs/bench_cem.json",
                   help="output JSON file: device and one row per (task, population), rewritten after "
                        "every row (default runs/bench_cem.json)")
    a = p.parse_args(argv)
    require_writable(p, a, out="file")
    a.out = pathlib.Path(a.out)
    # --quick changes the defaults only: a value given with it is kept (and checked below).
    if a.populations is None:
        a.populations = "4" if a.quick else "64,256,512,1024,4096"
    if a.epochs is None:
        a.epochs = 2 if a.quick else 5
    if a.c_repeats is None:
        a.c_repeats = 1 if a.quick else 3

    a.tasks = task_names(p, a.tasks)
    pops = number_list(p, "--populations", a.populations, int, minimum=1)
    cpops = ([] if a.c_populations == "none"
             else number_list(p, "--c-populations", a.c_populations or a.populations, int, minimum=1))
    if a.epochs < 1:
        p.error(f"--epochs must be >= 1, got {a.epochs}")
    if a.c_repeats < 1:
        p.error(f"--c-repeats must be >= 1, got {a.c_repeats}")
    if a.skip_mjx and a.compile_only:
        p.error("--skip-mjx and --compile-only contradict each other: --compile-only compiles the MJX epochs "
                "that --skip-mjx leaves out; give one of them")
    if a.skip_mjx and not cpops:
        p.error("--skip-mjx with --c-populations none: nothing to time (no MJX rows, no C rows); "
                "drop one of them")
    setup_jax()
    set_precision(a)
    if not a.skip_mjx:
        note_backend(a.mjx_backend, "--mjx-backend")  # mjx-warp without Warp stops here, before any compile
    import jax
    import jax.numpy as jnp
    import numpy as np
    from screwjax import cem
    from screwjax.engines import CEngine
    from tasks.base import world_to_sim
    from screwjax.finetune import _epoch_fns
    from tasks import get_task, gripper

    res = {"device": device_info(), "gpu": gpu_name(), "epochs": a.epochs, "rows": []}
    print(json.dumps({k: res[k] for k in ("device", "gpu")}), flush=True)
    for name in a.tasks:
        task = get_task(name).with_solver(a.solver)
        pose = task.sample_pose(np.random.default_rng(0))
        true = task.true_action(pose)
        R_l, R_r = task.grasp_rotations(pose)
        consts = tuple(jnp.asarray(x, jnp.float32) for x in (R_l, R_r, world_to_sim(pose)))
        ini = cem.Init(s_hat=true.s_hat, q=true.q, h=jnp.zeros(()), g_l=true.g_l, g_r=true.g_r)
        nstep = task.timing.nstep
        for P in sorted(set(pops) | set(cpops)):
            cfg = cem.CEMConfig(population=P, elites=max(1, P // 10), epochs=a.epochs)
            row = {"task": name, "population": P, "nstep": nstep}
            row["solver_iterations"], row["ls_iterations"] = task.solver_caps
            if task.grasp_solver_caps != task.solver_caps:  # close_laptop: other caps until the manipulation
                row["grasp_solver_iterations"], row["grasp_ls_iterations"] = task.grasp_solver_caps
            st0 = cem.init_state(cfg, jax.random.PRNGKey(0))  # where MJX's timed epochs start; C's candidates too
            if a.matmul_precision != "default":
                row["matmul_precision"] = a.matmul_precision
            if P in pops and not a.skip_mjx:
                row["mjx_backend"] = a.mjx_backend
                step = _epoch_fns(task, 0, cfg, task.kind, a.mjx_backend, True)
                st = st0
                t0 = time.perf_counter()
                st1, eps, sig = step(st, ini, consts)
                jax.block_until_ready(sig)
                row["mjx_compile_s"] = time.perf_counter() - t0
                if a.compile_only:
                    res["rows"].append(row)
                    print(json.dumps(row), flush=True)
                    write_json(a.out, res)
                    continue
                t0 = time.perf_counter()
                for _ in range(a.epochs):
                    st, eps, sig = step(st, ini, consts)
                jax.block_until_ready(sig)
                dt = time.perf_counter() - t0
                row.update(mjx_epochs_s=dt, mjx_epoch_s=dt / a.epochs, mjx_rollouts_per_s=P * a.epochs / dt,
                           mjx_steps_per_s=P * a.epochs * nstep / dt,
                           mjx_success_frac=float(np.mean(np.asarray(sig.success))))
            if P in cpops:
                from screwjax.finetune import candidate_plans
                if a.c_plans == "candidates":  # MJX's first timed epoch at this population
                    _, eps_c = cem.ask(cfg, st0)
                else:
                    eps_c = jnp.zeros((P, cfg.dim))
                plans = candidate_plans(cfg, task.kind, float(task.theta_total), task.timing, ini, eps_c, consts)
                eng = CEngine(task.model(0), task.timing, gripper.FINGER_OPEN, m_grasp=task.grasp_model(0))
                eng.rollout(plans)  # warm-up: jit of the control sequence for this batch shape
                each = []
                for _ in range(a.c_repeats):
                    t0 = time.perf_counter()
                    eng.rollout(plans)
                    each.append(time.perf_counter() - t0)
                dt = float(np.median(each))
                row.update(c_plans=a.c_plans, c_threads=eng.nthread, c_batch_s=dt, c_batch_s_each=each,
                           c_rollouts_per_s=P / dt, c_steps_per_s=P * nstep / dt)
            if "mjx_rollouts_per_s" in row and "c_rollouts_per_s" in row:
                row["mjx_over_c"] = row["mjx_rollouts_per_s"] / row["c_rollouts_per_s"]
            res["rows"].append(row)
            print(json.dumps(row), flush=True)
            # Written after every row so that a run stopped at a time limit keeps what it measured.
            write_json(a.out, res)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
