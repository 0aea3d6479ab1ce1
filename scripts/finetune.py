#!/usr/bin/env python
"""Fine-tune screw actions with CEM in simulation: the paper's Table I.

Each trial places the object at a novel pose, takes an initial screw action from the
chosen source (--init), and runs CEM (sample -> roll out -> rank by sensed episode length,
then mean wrench -> refit) until the first success or --epochs.

Examples:
  python scripts/finetune.py                                   # open_bottle from a level-3 demo, paper budget, CPU
  python scripts/finetune.py --task all --trials 3 --budget paper --init demo --demo-noise-level 3
  python scripts/finetune.py --task open_bottle --population 256 --epochs 5 --backend mjx
  python scripts/finetune.py --backend mjx --population 256 --devices 4   # shard over 4 GPUs

Multi-host: set JAX_COORDINATOR_ADDRESS, JAX_NUM_PROCESSES and JAX_PROCESS_ID (or
SCREWJAX_DISTRIBUTED=auto under Slurm / Open MPI) on every process; see docs/scaling.md.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

from screwjax.cli import (SEED_RANGE, add_backend_arg, add_budget_args, add_cem_search_args, add_tta_arg,
                          budget_args, device_info, devices_mesh, exits_on_out_of_memory, note_backend, path_arg,
                          require, require_cem_config, require_gl, require_writable, start_distributed, task_names,
                          write_json)


def parse(argv=None):
    from tasks import TASKS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="open_bottle",
                   help=f"a task, a comma-separated list, or 'all' ({', '.join(TASKS)})")
    add_budget_args(p)
    add_cem_search_args(p)
    p.add_argument("--antithetic", action="store_true",
                   help="sample candidates in mirrored pairs mu +- d around the current mean (not the paper's)")
    p.add_argument("--trials", type=int, default=1, help="trials per task, each at a novel pose (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seeds poses, demos and CEM sampling (default 0)")
    p.add_argument("--init", choices=["gt", "demo", "model"], default="demo",
                   help="demo (default, the paper's Table I): fit_screw on a simulated noisy human "
                        "demo; gt: true axis perturbed by --init-noise-*; model: a trained predictor "
                        "(--checkpoint)")
    p.add_argument("--init-noise-deg", type=float, default=None,
                   help="--init gt only: tilt of the initial axis from the truth, deg, 0-180 (default 10)")
    p.add_argument("--init-noise-cm", type=float, default=None,
                   help="--init gt only: shift of the initial axis normal to itself, cm, 0-100 (default 2)")
    p.add_argument("--demo-noise-level", type=int, default=None, choices=[0, 1, 2, 3, 4, 5],
                   help="--init demo: noise of the simulated demo's hand poses, the paper's appendix "
                        "levels (1: 1.0 cm / 2.5 deg .. 5: 3.0 cm / 12.5 deg per frame; 0: none; default 3)")
    p.add_argument("--demo-sigma", choices=["fit", "fixed"], default=None,
                   help="--init demo: fit (default) widens the first CEM spreads to the demo's own "
                        "axis uncertainty (a bootstrap of its fit, screwjax.extract.axis_uncertainty), "
                        "never below --sigma-s/--sigma-q; fixed: always --sigma-s/--sigma-q")
    p.add_argument("--demo-sigma-scale", type=float, default=None,
                   help="--demo-sigma fit only: spreads = this many bootstrap standard deviations, in (0, 100] "
                        "(default 2: about the 95 %% region)")
    p.add_argument("--checkpoint", type=path_arg,
                   help="--init model only (needed there): the predictor, a scripts/train.py --out folder "
                        "or its regression/ checkpoint folder")
    add_tta_arg(p, "--init model only: ")
    add_backend_arg(p, "auto", "auto: MJX on a GPU/TPU, MuJoCo C on a CPU")
    p.add_argument("--devices", type=int, default=None,
                   help="devices to shard each CEM population over (MJX backend only; default: all "
                        "local devices; 1 = unsharded). Multi-host: devices per process")
    p.add_argument("--instance", type=int, default=0, help="object instance (0 = training object)")
    p.add_argument("--out", type=path_arg, default=pathlib.Path("runs/finetune"),
                   help="output folder: finetune.json, finetune.png (default runs/finetune)")
    p.add_argument("--no-plot", action="store_true", help="skip the progress PNG")
    p.add_argument("--video", action="store_true", help="render the first successful episode (needs a GL backend)")
    a = p.parse_args(argv)
    budget_args(p, a)
    a.tasks = task_names(p, a.task, "--task")
    _check_init_flags(p, a)
    require(p, a, trials=">= 1", devices=">= 1", sigma_s=">= 0",
            sigma_q=">= 0", init_noise_deg="0..180", init_noise_cm="0..100",
            demo_sigma_scale="0<..100",  # a scale past 100 only means a typo
            instance=">= 0", seed=SEED_RANGE)
    require_writable(p, a, out="dir")
    if a.init == "model":
        if a.checkpoint is None:
            p.error("--init model needs --checkpoint DIR (from scripts/train.py)")
        from screwjax.predict import checkpoint_problem
        problem = checkpoint_problem(a.checkpoint)
        if problem:
            p.error(f"--checkpoint {a.checkpoint}: {problem}")
    require_cem_config(p, lambda: cem_config(a))  # the CEM settings' own bounds, before anything compiles
    if a.video:  # before the trials, not after them
        require_gl(p)
    return p, a


# Flags of one --init source only: (attribute, flag, the --init it belongs to, its default).
_INIT_FLAGS = (("init_noise_deg", "--init-noise-deg", "gt", 10.0), ("init_noise_cm", "--init-noise-cm", "gt", 2.0),
               ("demo_noise_level", "--demo-noise-level", "demo", 3), ("demo_sigma", "--demo-sigma", "demo", "fit"),
               ("demo_sigma_scale", "--demo-sigma-scale", "demo", 2.0), ("checkpoint", "--checkpoint", "model", None),
               ("tta", "--tta", "model", None))


def _check_init_flags(p, a) -> None:
    """Refuse a flag of another --init source than the chosen one (it would be silently
    ignored); then give the chosen source's unset flags their documented defaults. The other
    sources' stay None, so finetune.json's config records only what the run used."""
    for attr, flag, init, default in _INIT_FLAGS:
        if getattr(a, attr) is not None and a.init != init:
            p.error(f"{flag} applies to --init {init} only, not to --init {a.init}; drop it or use --init {init}")
    if a.demo_sigma_scale is not None and a.demo_sigma == "fixed":
        p.error("--demo-sigma-scale applies to --demo-sigma fit only; --demo-sigma fixed always uses "
                "--sigma-s/--sigma-q")
    for attr, _, init, default in _INIT_FLAGS:
        if getattr(a, attr) is None and a.init == init:
            setattr(a, attr, default)


def initial_action(task, pose, a, rng):
    """The trial's starting screw action (world frame) from the chosen source, and for
    ``--init demo`` the fit's :class:`~screwjax.extract.AxisUncertainty` (else None)."""
    import jax.numpy as jnp
    import numpy as np
    from screwjax.screw import ScrewAction, perturb_axis, transform_axis
    true = task.true_action(pose, a.instance)
    unc = None
    if a.init == "gt":
        s, q = perturb_axis(true.s_hat, true.q, a.init_noise_deg, a.init_noise_cm, rng)
        kind = task.kind
    elif a.init == "demo":
        from screwjax.extract import axis_uncertainty, fit_screw
        from tasks.demo import simulated_demo
        L, R = simulated_demo(task, pose, a.demo_noise_level, rng, instance=a.instance)
        fit = fit_screw(L, R)
        s, q = (np.asarray(x, np.float64) for x in transform_axis(L[0], fit.s_hat, fit.q))
        kind = fit.kind
        unc = axis_uncertainty(fit)
    else:
        from screwjax.predict import predict_action
        return predict_action(a.checkpoint, task, pose, a.instance, tta=a.tta), None
    return ScrewAction(g_l=true.g_l, g_r=true.g_r, s_hat=jnp.asarray(s, jnp.float32),
                       q=jnp.asarray(q, jnp.float32), kind=kind), unc


def cem_config(a):
    """The :class:`screwjax.cem.CEMConfig` of parsed arguments ``a``."""
    from screwjax import cem
    return cem.CEMConfig(population=a.population, elites=a.elites, epochs=a.epochs, sigma_s=a.sigma_s,
                         sigma_q=a.sigma_q, elite_pool=a.elite_pool, param=a.param,
                         antithetic=a.antithetic).validate()


def initial_sigma(cfg, unc, a):
    """The trial's first CEM spreads: the config's, or widened to the demo fit's uncertainty."""
    from screwjax.finetune import sigma_from_uncertainty
    if unc is None or a.demo_sigma == "fixed":
        return None
    return sigma_from_uncertainty(cfg, unc, a.demo_sigma_scale)


@exits_on_out_of_memory("lower --population, shard it over more GPUs with --devices, or roll out on the CPU "
                        "cores with --backend c", host_hint="lower --population")
def main(argv=None):
    parser, a = parse(argv)
    start_distributed(parser)
    from screwjax import shard
    import jax
    import numpy as np
    from tqdm import tqdm
    from screwjax.finetune import axis_errors, run_trial
    from tasks import get_task

    main_proc = shard.is_main_process()
    backend = note_backend(a.backend)
    mesh = devices_mesh(parser, backend, a.devices, main_proc)
    if mesh is not None:
        lay = shard.describe(mesh, a.population)
        if main_proc and lay["devices"] > 1:
            print(f"population {a.population} sharded over {lay['devices']} devices "
                  f"({lay['processes']} process(es)), padded to {lay['padded_population']}", flush=True)

    cfg = cem_config(a)
    tasks = []
    for n in a.tasks:
        try:
            tasks.append(get_task(n))
        except ModuleNotFoundError as e:
            parser.error(f"--task {n}: its module is missing in this checkout ({e})")
        try:
            tasks[-1].params(a.instance)
        except ValueError as e:
            parser.error(f"--instance: {e}")
    rng = np.random.default_rng(a.seed)
    key = jax.random.PRNGKey(a.seed)
    t0 = time.time()
    trials = []
    for task in tasks:
        for trial in range(a.trials):
            pose = task.sample_pose(rng)
            init, unc = initial_action(task, pose, a, rng)
            sigma0 = initial_sigma(cfg, unc, a)
            ang0, cm0 = axis_errors(task, init.s_hat, init.q, pose, a.instance)
            key, k = jax.random.split(key)
            # A with-block: an error inside the trial clears the bar first, so its message gets a line.
            with tqdm(total=a.epochs, desc=f"{task.name} trial {trial + 1}/{a.trials}", unit="epoch",
                      leave=False, file=sys.stderr, disable=not main_proc) as bar:
                def on_epoch(rec):
                    bar.update(1)
                    bar.set_postfix(wp=rec["best_waypoints"], err=f"{rec['best_axis_error_deg']:.1f}deg",
                                    succ=rec["successes"])
                r = run_trial(task, init, pose, cfg, k, backend=a.backend, instance=a.instance,
                              on_epoch=on_epoch, mesh=mesh, sigma0=sigma0)
            r.update(trial=trial + 1, init_axis_error_deg=ang0, init_axis_error_cm=cm0, init_kind=init.kind,
                     init_sigma=(cfg.sigma0() if sigma0 is None else sigma0).tolist(),
                     demo_uncertainty=None if unc is None else unc._asdict())
            trials.append(r)
            if main_proc:
                print(f"{task.name:13s} trial {trial + 1}: {'success' if r['success'] else 'FAIL   '} "
                      f"epochs={r['epochs']} episodes={r['episodes']:3d}  axis error {ang0:5.1f} deg/{cm0:4.1f} cm "
                      f"-> {r['axis_error_deg']:5.1f} deg/{r['axis_error_cm']:4.1f} cm", flush=True)
    wall = time.time() - t0
    if not main_proc:  # multi-host: every process computed the same trials; process 0 writes
        return
    from screwjax.engines import physics_warnings
    n_warn, first_warn = physics_warnings()
    if n_warn:
        print(f"note: MuJoCo C warned {n_warn} time(s) ({first_warn!r}): those rollouts diverged and "
              f"end failed there ('nan', unless a sensed failure came first)", flush=True)
    config = {k: (str(v) if isinstance(v, pathlib.Path) else v) for k, v in vars(a).items()}
    if a.init == "model":
        from screwjax.predict import resolve_tta
        config["tta"] = resolve_tta(a.tta)
    config.update(backend_resolved=backend, wall_s=wall, device=device_info(),
                  sharding=shard.describe(mesh, a.population))
    out = write_json(a.out / "finetune.json", {"config": config, "trials": trials})
    print_table(trials, a)
    print(f"\nwrote {out}  ({wall:.1f} s)")
    if not a.no_plot:
        print(f"wrote {plot(trials, a.out / 'finetune.png')}")
    if a.video:
        render_success(tasks, trials, a)


def print_table(trials, a):
    """The paper's Table I format, plus the final axis error against the ground truth."""
    import numpy as np
    print(f"\nTable I (simulation): budget {a.epochs} epochs x {a.population} episodes, init={a.init}"
          + (f" level {a.demo_noise_level}" if a.init == "demo" else ""))
    print(f"{'task':14s} {'# successes':>12s} {'avg (epochs, episodes)':>24s} {'final axis error':>20s}")
    for name in dict.fromkeys(t["task"] for t in trials):
        rs = [t for t in trials if t["task"] == name]
        ok = [t for t in rs if t["success"]]
        ep = f"({np.mean([t['epochs'] for t in ok]):.1f}, {np.mean([t['episodes'] for t in ok]):.1f})" if ok else "-"
        err = f"{np.mean([t['axis_error_deg'] for t in rs]):.1f} deg, {np.mean([t['axis_error_cm'] for t in rs]):.1f} cm"
        print(f"{name:14s} {len(ok):>6d}/{len(rs):<5d} {ep:>24s} {err:>20s}")
    n_ok = sum(t["success"] for t in trials)
    print(f"{'all':14s} {n_ok:>6d}/{len(trials):<5d}")


def plot(trials, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for t in trials:
        e = [h["epoch"] for h in t["history"]]
        lbl = f"{t['task']} #{t['trial']}"
        ax[0].plot([0] + e, [t["init_axis_error_deg"]] + [h["mean_axis_error_deg"] for h in t["history"]], "o-", label=lbl)
        ax[1].plot(e, [h["best_waypoints"] for h in t["history"]], "o-", label=lbl)
    ax[0].set(xlabel="epoch", ylabel="axis error of the CEM mean (deg)", title="axis error")
    ax[1].set(xlabel="epoch", ylabel="waypoints completed (best episode)", title="episode length")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def render_success(tasks, trials, a):
    from screwjax.render import render_action_video
    for t in trials:
        if t["success"]:
            task = next(x for x in tasks if x.name == t["task"])
            path = a.out / f"{task.name}_trial{t['trial']}.mp4"
            try:
                render_action_video(task, t["final_axis"], t["pose"], path, instance=a.instance)
                print(f"wrote {path}")
            except Exception as e:  # rendering needs an OpenGL backend (osmesa/egl)
                print(f"video skipped: {e}")
            return


if __name__ == "__main__":
    main()
