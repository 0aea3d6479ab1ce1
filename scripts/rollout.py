#!/usr/bin/env python
"""Run one or many screw actions on a task and report what the robot sensed.

Each rollout places the object at its own random novel pose (drawn from --seed within the
task's pose range, or fixed with --pose), takes the screw axis (--axis: the true one, or a
custom one in the object frame), optionally perturbs it (--perturb-deg / --perturb-cm:
a random rotation of the direction and a random shift of the line, fresh for each
rollout), runs the episode and scores it from the sensor trace: success, the failure the
robot sensed (none, low_force, high_force, grasp_lost, nan), waypoints completed and the
mean wrench.

Frames: --axis and --grasp are given in the *object frame* (the object's base at the
origin, yaw 0; metres), and are carried to each rollout's pose like the true axis. The JSON
reports every rollout's axis in the world frame, with its error against the true axis.

Examples:
  python scripts/rollout.py --task open_bottle                        # true axis, one pose
  python scripts/rollout.py --task open_bottle --batch 8 --perturb-deg 5 --perturb-cm 1 --out r.json
  python scripts/rollout.py --task cut --axis 0,0,-1,0,0,0 --plot wrench.png --video cut.mp4
  python scripts/rollout.py --task stir --pose 0.45,0.02,0.3 --video stir.gif

Rendering (--video) needs an OpenGL backend: `apt-get install -y libosmesa6` and
MUJOCO_GL=osmesa (set automatically when there is no display). .mp4 needs imageio-ffmpeg;
without it the video is written as .gif.
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import screwjax.render  # noqa: E402,F401  (chooses MUJOCO_GL before mujoco is imported)
from screwjax.cli import (SEED_RANGE, add_backend_arg, exits_on_out_of_memory, note_backend, path_arg, require,  # noqa: E402
                          require_gl, require_writable, setup_jax, task_names, write_json)


def _floats(n: int, what: str):
    def parse(text: str):
        try:
            v = [float(x) for x in text.replace(" ", "").split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what}: expected {n} comma-separated numbers, got {text!r}")
        if len(v) != n:
            raise argparse.ArgumentTypeError(f"{what}: expected {n} comma-separated numbers, got {len(v)} in {text!r}")
        return v
    return parse


def _axis(text: str):
    if text.strip().lower() in ("gt", "true"):
        return "gt"
    return _floats(6, "--axis (sx,sy,sz,qx,qy,qz or 'gt')")(text)


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def parser() -> argparse.ArgumentParser:
    from tasks import TASKS
    p = argparse.ArgumentParser(prog="rollout.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="open_bottle", help=f"task name ({', '.join(TASKS)}); default open_bottle")
    p.add_argument("--axis", type=_axis, default="gt", metavar="gt|sx,sy,sz,qx,qy,qz",
                   help="'gt' (the task's true axis, default) or a custom axis in the object frame: "
                        "direction s (any length > 0) and a point q on the line (m, within 5 m of the object)")
    p.add_argument("--grasp", type=_floats(6, "--grasp"), metavar="lx,ly,lz,rx,ry,rz",
                   help="custom grasp points of the left and right hand, object frame, m "
                        "(default: the task's grasp points)")
    p.add_argument("--perturb-deg", type=float, default=0.0, metavar="X",
                   help="rotate the axis direction by X degrees about a random normal, 0-180 (default 0)")
    p.add_argument("--perturb-cm", type=float, default=0.0, metavar="Y",
                   help="shift the axis line by Y cm in a random direction normal to it, 0-100 (default 0)")
    p.add_argument("--batch", type=_positive_int, default=1, metavar="B",
                   help="number of rollouts, each at its own random pose (and perturbation; default 1)")
    p.add_argument("--pose", type=_floats(3, "--pose"), metavar="x,y,yaw",
                   help="fix the object pose (m, m, rad) for every rollout instead of sampling "
                        "(x, y within 5 m of the origin, yaw within one turn; the grasp points carried there must "
                        "lie in the hands' workspace, tasks.base.WORKSPACE_LO/HI, or the rollout is refused)")
    p.add_argument("--seed", type=int, default=0, help="seed for poses and perturbations (default 0)")
    p.add_argument("--instance", type=int, default=0, help="object instance (0 = training object)")
    add_backend_arg(p, "auto", "auto: MJX on a GPU/TPU, MuJoCo C on a CPU")
    p.add_argument("--no-grasp-check", action="store_true", help="ablate grasp-lost detection")
    p.add_argument("--out", type=path_arg, metavar="FILE.json", help="write the results as JSON")
    p.add_argument("--plot", type=path_arg, metavar="FILE.png",
                   help="plot each rollout's wrench norm vs time with the task's thresholds")
    p.add_argument("--video", type=path_arg, metavar="FILE.mp4",
                   help="render the first rollout (.mp4, or .gif; needs a GL backend, see below)")
    p.add_argument("--quiet", action="store_true", help="no per-rollout table on stdout")
    return p


# How far (m) an axis point from the object, or an object from the origin, may be: every scene
# is a table top; past this only a typo (and float32 plans lose the centimetres, then give NaN).
MAX_DISTANCE_M = 5.0


def _finite(v, what, p):
    """Refuse NaN or inf, also values that only become inf in float32 (the rollouts' precision,
    |x| > 3.4e38)."""
    import numpy as np
    if v is None:
        return
    x = np.asarray(v, float)
    if not np.all(np.isfinite(x)):
        p.error(f"{what} must be finite (got NaN or inf): {v}")
    if np.any(np.abs(x) > np.finfo(np.float32).max):
        p.error(f"{what} must be finite in float32 (|value| <= 3.4e38; the rollouts run in float32): {v}")


def _near(xyz, what, origin, p):
    """Refuse a position more than :data:`MAX_DISTANCE_M` from ``origin``."""
    import numpy as np
    d = float(np.linalg.norm(np.asarray(xyz, float)))
    if d > MAX_DISTANCE_M:
        p.error(f"{what} is {d:g} m from {origin}; accepted: within {MAX_DISTANCE_M:g} m")


def _check_args(a, p):
    [a.task] = task_names(p, a.task, "--task", allow_all=False, one=True)
    if a.axis != "gt":
        _finite(a.axis, "--axis", p)
        import numpy as np
        if np.linalg.norm(a.axis[:3]) < 1e-9:
            p.error(f"--axis: the direction (sx,sy,sz) has zero length: {a.axis[:3]}; give e.g. 0,0,1,...")
        _near(a.axis[3:], f"--axis: the point q (qx,qy,qz) = {a.axis[3:]}", "the object (object frame, "
              "origin at its base; give a point of the line near it)", p)
    _finite(a.grasp, "--grasp", p)
    _finite(a.pose, "--pose", p)
    if a.pose is not None:
        _near(a.pose[:2], f"--pose: the position (x,y) = {a.pose[:2]}", "the origin (world frame)", p)
        if abs(a.pose[2]) > 2 * math.pi:  # float32 poses: a yaw of 1e30 rad is no angle at all
            p.error(f"--pose: the yaw {a.pose[2]:g} rad is more than a turn; accepted: -6.2832..6.2832")
    for suffix, flag, ok in ((a.out, "--out", (".json",)), (a.plot, "--plot", (".png", ".pdf", ".svg")),
                             (a.video, "--video", (".mp4", ".gif"))):
        if suffix is not None and suffix.suffix.lower() not in ok:
            p.error(f"{flag}: expected a file ending in {' or '.join(ok)}, got {str(suffix)!r}")
    # A tilt past 180 deg would wrap round to a smaller one; a shift past 1 m leaves any scene.
    require(p, a, perturb_deg="0..180", perturb_cm="0..100", seed=SEED_RANGE)
    require_writable(p, a, out="file", plot="file", video="file")


def build_actions(a, task):
    """Per-rollout poses and world-frame actions (object-frame inputs carried to each pose)."""
    import jax.numpy as jnp
    import numpy as np
    from screwjax.screw import perturb_axis
    from tasks.base import Pose, transform_action
    rng = np.random.default_rng(a.seed)
    local = task.true_action_local(task.params(a.instance))  # --instance was checked in run()
    if a.axis != "gt":
        s = np.asarray(a.axis[:3], float)
        local = local.replace(s_hat=jnp.asarray(s / np.linalg.norm(s), jnp.float32),
                              q=jnp.asarray(a.axis[3:], jnp.float32))
    if a.grasp is not None:
        local = local.replace(g_l=jnp.asarray(a.grasp[:3], jnp.float32), g_r=jnp.asarray(a.grasp[3:], jnp.float32))
    poses, actions = [], []
    for _ in range(a.batch):
        pose = Pose(*a.pose) if a.pose is not None else task.sample_pose(rng)
        act = local
        if a.perturb_deg or a.perturb_cm:
            s2, q2 = perturb_axis(np.asarray(local.s_hat), np.asarray(local.q), a.perturb_deg, a.perturb_cm, rng)
            act = local.replace(s_hat=jnp.asarray(s2, jnp.float32), q=jnp.asarray(q2, jnp.float32))
        poses.append(pose)
        actions.append(transform_action(act, pose.matrix()))
    return poses, actions


def run(a, p):
    import jax
    import jax.numpy as jnp
    import numpy as np
    from screwjax.execute import (check_batch_memory, make_plans, rollout_plans, score, signals_to_records,
                                  validate_action)
    from screwjax.finetune import axis_errors
    from screwjax.screw import ScrewAction
    from tasks import get_task

    task = get_task(a.task)
    try:
        task.params(a.instance)
    except ValueError as e:
        p.error(f"--instance: {e}")
    # A batch beyond the memory stops here, before its actions are built one by one on the host.
    backend = note_backend(a.backend)
    check_batch_memory(task, a.batch, a.instance, backend)
    poses, actions = build_actions(a, task)
    for i, act in enumerate(actions):
        try:
            validate_action(jax.tree.map(np.asarray, act), name=f"rollout {i}")
        except ValueError as e:
            given = [f"--{k} {','.join(f'{x:g}' for x in v)}" for k, v in (("pose", a.pose), ("grasp", a.grasp))
                     if v is not None]
            p.error(f"{e}" + (f" (check {' and '.join(given)})" if given else ""))
    batch = ScrewAction(**{k: jnp.stack([jnp.asarray(getattr(x, k), jnp.float32) for x in actions])
                           for k in ("g_l", "g_r", "s_hat", "q")},
                        h=jnp.stack([jnp.asarray(x.h, jnp.float32) for x in actions]), kind=actions[0].kind)
    t0 = time.perf_counter()
    plans = make_plans(task, batch, poses, a.instance)
    trace = rollout_plans(task, plans, a.instance, backend)
    sig = score(task, trace, a.instance, use_grasp=not a.no_grasp_check)
    recs = signals_to_records(sig)
    elapsed = time.perf_counter() - t0
    stop = np.asarray(sig.stop_record)
    rollouts = []
    for i, (r, pose, act) in enumerate(zip(recs, poses, actions)):
        ang, cm = axis_errors(task, np.asarray(act.s_hat), np.asarray(act.q), pose, a.instance)
        r = dict(r)
        r.update({"index": i, "pose": {"x": pose.x, "y": pose.y, "yaw": pose.yaw},
                  "axis": {k: v for k, v in act.to_dict().items()},
                  "axis_error_deg": float(ang), "axis_error_cm": float(cm),
                  "stop_time_s": float((int(stop[i]) + 1) * task.timing.record_every * task.model(a.instance).opt.timestep)})
        rollouts.append(r)
    result = {"task": task.name, "kind": task.kind, "backend": backend, "instance": a.instance,
              "seed": a.seed, "axis": "gt" if a.axis == "gt" else list(a.axis),
              "perturb_deg": a.perturb_deg, "perturb_cm": a.perturb_cm, "grasp_check": not a.no_grasp_check,
              "pose": None if a.pose is None else list(a.pose),
              "grasp": None if a.grasp is None else list(a.grasp),
              "thresholds": task.describe()["thresholds"], "waypoints_total": task.timing.waypoints,
              "success_rate": float(np.mean([r["success"] for r in rollouts])),
              "rollout_seconds": elapsed, "rollouts": rollouts}
    return result, task, trace, sig, actions, poses


def print_table(res):
    K = res["waypoints_total"]
    print(f"{res['task']} ({res['kind']}), backend {res['backend']}, {len(res['rollouts'])} rollout(s), "
          f"{res['rollout_seconds']:.1f} s")
    print(f"{'#':>3} {'pose x,y,yaw':>20} {'err deg':>8} {'err cm':>7} {'success':>8} {'failure':>11} "
          f"{'wp':>6} {'wrench N':>9}")
    for r in res["rollouts"]:
        p = r["pose"]
        w = r["mean_wrench"]
        print(f"{r['index']:>3} {p['x']:6.3f},{p['y']:6.3f},{p['yaw']:6.3f} {r['axis_error_deg']:8.2f} "
              f"{r['axis_error_cm']:7.2f} {str(r['success']):>8} {r['failure']:>11} "
              f"{r['waypoints_completed']:>3}/{K:<2} {('%.2f' % w) if w is not None else 'nan':>9}")
    print(f"success rate {res['success_rate']:.2f}")


def plot_wrench(path, task, trace, sig, res, instance=0):
    """Wrench norm (``reward.wrench_norm`` on the rollouts' traces) vs time, thresholds,
    waypoint boundaries and where each episode stopped."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from screwjax.reward import wrench_norm
    tm, th = task.timing, task.thresholds
    dt = float(task.model(instance).opt.timestep)
    tare = tm.manip_start // tm.record_every - 1
    finite = np.asarray(trace.finite)
    sd = np.where(finite[..., None], np.asarray(trace.sensordata), 0.0)
    w = np.asarray(wrench_norm(sd.astype(np.float32), task.layout(instance), tare))
    w = np.where(finite, w, np.nan)
    t = (np.arange(tm.nrecord) + 1) * tm.record_every * dt
    fig, ax = plt.subplots(figsize=(10.5, 4.5))
    ax.axvspan(0, tm.approach * dt, color="0.93", lw=0)
    ax.axvspan(tm.approach * dt, tm.manip_start * dt, color="0.86", lw=0)
    ymax = max(th.high_force * 1.25, float(np.nanmax(w[:, tare + 1:])) * 1.05 if w.shape[1] > tare + 1 and np.isfinite(w).any() else 1.0)
    ax.text(tm.approach * dt * 0.5, ymax * 0.97, "approach", ha="center", va="top", fontsize=7, color="0.4")
    ax.text((tm.approach + tm.manip_start) * dt * 0.5, ymax * 0.97, "close", ha="center", va="top", fontsize=7, color="0.4")
    for k in range(tm.waypoints + 1):
        ax.axvline((tm.manip_start + k * tm.settle) * dt, color="0.8", lw=0.6, zorder=0)
    ax.axhline(th.high_force, color="tab:red", ls="--", lw=1, label=f"high_force {th.high_force:g} N")
    ax.axhline(th.low_force, color="tab:blue", ls="--", lw=1, label=f"low_force {th.low_force:g} N (waypoint mean)")
    stop = np.asarray(sig.stop_record)
    for i, r in enumerate(res["rollouts"]):
        lab = f"#{i} {r['failure'] if not r['success'] else 'success'} ({r['waypoints_completed']} wp)"
        line, = ax.plot(t[tare:], w[i, tare:], lw=1.2, label=lab if i < 12 else None)
        s = int(stop[i])
        if r["failure"] != "none" and np.isfinite(w[i, s]):
            ax.plot(t[s], w[i, s], "X", color=line.get_color(), mec="k", mew=0.8, ms=9, zorder=5)
    ax.set(xlim=(0, t[-1]), ylim=(0, ymax), xlabel="time (s)  (grey: approach, close; vertical lines: waypoints)",
           ylabel="wrench norm (N, tared at grasp)",
           title=f"{task.name}: wrench at the right wrist (X: sensed failure, the episode stops)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


@exits_on_out_of_memory("lower --batch, or roll out on the CPU cores with --backend c", host_hint="lower --batch")
def main(argv=None) -> dict:
    p = parser()
    a = p.parse_args(argv)
    _check_args(a, p)
    if a.video is not None:  # before the rollouts, not after them and the JSON
        require_gl(p)
    setup_jax()
    res, task, trace, sig, actions, poses = run(a, p)
    if not a.quiet:
        print_table(res)
    if a.out is not None:
        print(f"wrote {write_json(a.out, res)}")
    if a.plot is not None:
        print(f"wrote {plot_wrench(a.plot, task, trace, sig, res, a.instance)}")
    if a.video is not None:
        from screwjax.render import RenderUnavailable, render_action_video
        try:
            path = render_action_video(task, actions[0], poses[0], a.video, instance=a.instance)
        except RenderUnavailable as e:
            print(f"rollout.py: error: --video: {e}", file=sys.stderr)
            raise SystemExit(1)
        res["video"] = str(path)
        print(f"wrote {path}")
    return res


if __name__ == "__main__":
    main()
