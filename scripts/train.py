#!/usr/bin/env python
"""Train the PointNet screw-action models on one demonstration of a task.

    python scripts/train.py --task NAME --steps N --seed S --out DIR [--resume]
    python scripts/train.py --synthetic bottle --steps 2000 --out runs/bottle
    python scripts/train.py --demo-dir demos/open_bottle --out runs/real
    python scripts/train.py --pretrain --steps 1000 --out runs/pretrained   # encoder only
    python scripts/train.py --synthetic bottle --pretrained runs/pretrained --out runs/ft

Leaves in DIR: ``regression/`` (and ``segmentation/``) orbax checkpoints, ``summary.json``
and ``loss.png``. ``--resume`` continues an interrupted run to ``--steps`` total steps and
reproduces the uninterrupted loss curve exactly (same seed / --steps-per-call).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

from screwjax.cli import (SEED_RANGE, add_camera_args, add_precision_arg, add_pretrained_args, check_pretrained,  # noqa: E402
                          exits_on_out_of_memory, holds_checkpoints, refuse_unused_camera_flags, require,
                          require_net_sizes, require_writable, set_precision, task_names, write_json)


DEMO_HINT = "the output folder of scripts/extract_demo.py, holding cloud.npy and screw_action.json"
DEMO_ACTION_KEYS = "kind (prismatic, revolute or revolute3d), s_hat and q (3 numbers each), g_l and g_r (3 numbers or null)"
NETS = ("regression", "segmentation")


def _demo_cloud(path: str) -> np.ndarray:
    """``cloud.npy`` of a demo folder: an ``(N, 3)`` array of finite real points (metres), or
    ``ValueError`` saying what is wrong. Never unpickles (``allow_pickle=False``)."""
    want = "expected one (N, 3) array of finite float points in metres, N >= 1 (numpy.save of a float array)"
    try:
        c = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as e:  # pickled / object array, not a .npy file, empty, truncated
        raise ValueError(f"{path}: cannot read it as a .npy array ({e}); {want}") from None
    if not isinstance(c, np.ndarray):  # an .npz archive saved under the name cloud.npy
        c.close()
        raise ValueError(f"{path}: is an .npz archive, not one array; {want}")
    if c.dtype.kind not in "fiu":
        raise ValueError(f"{path}: holds {c.dtype} values; {want}")
    if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] != 3:
        raise ValueError(f"{path}: has shape {c.shape}; {want}")
    with np.errstate(over="ignore"):  # values past float32's range become inf, refused below
        c = c.astype(np.float32)
    bad = int(np.sum(~np.all(np.isfinite(c), axis=1)))
    if bad:
        raise ValueError(f"{path}: {bad} of {len(c)} points hold NaN/inf (or values past float32's 3.4e38); "
                         f"{want} (drop invalid depth pixels)")
    return c


def _demo_action(path: str) -> tuple[str, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """``screw_action.json`` of a demo folder: ``(kind, s_hat (unit), q, g_l, g_r)`` (grasp
    points ``None`` where absent or null), or ``ValueError`` saying what is wrong."""
    from screwjax.cli import finite_number, read_json_object
    from screwjax.screw import KINDS
    what = f"a JSON object with keys {DEMO_ACTION_KEYS}"
    want = f"expected {what}"
    act = read_json_object(path, what)
    missing = [k for k in ("kind", "s_hat", "q") if k not in act]
    if missing:
        raise ValueError(f"{path}: lacks the keys {', '.join(missing)}; {want}")
    if not isinstance(act["kind"], str) or act["kind"] not in KINDS:
        raise ValueError(f"{path}: kind {act['kind']!r} is not one of {', '.join(KINDS)}")

    def vec3(key, optional=False):
        v = act.get(key)
        if v is None and optional:
            return None
        ok = (isinstance(v, list) and len(v) == 3
              # finite in float32 too, as the nets read it
              and all(finite_number(x) and abs(x) <= float(np.finfo(np.float32).max) for x in v))
        if not ok:
            raise ValueError(f"{path}: {key} must be a list of 3 finite numbers (metres, robot base frame)"
                             f"{' or null' if optional else ''}, got {v!r}")
        return np.asarray(v, np.float64)

    s, q = vec3("s_hat"), vec3("q")
    if np.linalg.norm(s) < 1e-9:
        raise ValueError(f"{path}: s_hat {act['s_hat']!r} has zero length; give the axis direction, e.g. [0, 0, 1]")
    g_l, g_r = vec3("g_l", True), vec3("g_r", True)
    f32 = (lambda x: None if x is None else x.astype(np.float32))
    return act["kind"], (s / np.linalg.norm(s)).astype(np.float32), q.astype(np.float32), f32(g_l), f32(g_r)


def load_demo_dir(folder: str, grasp_radius: float = 0.03):
    """The training example of a real demonstration folder (scripts/extract_demo.py's ``--out``):
    ``(Example, kind)``, world (robot base) frame. ``cloud.npy`` is the ``(N, 3)`` m object
    cloud, ``screw_action.json`` holds kind, s_hat, q, g_l, g_r; the contact labels are the
    points within ``grasp_radius`` m of g_l / g_r.

    Raises ``ValueError`` naming the file and what it should hold when the folder or either
    file is missing or malformed (shape, dtype, NaN/inf, pickled data, bad JSON, missing keys,
    an axis that is not 3 finite numbers or has zero length, an unknown kind).
    """
    from screwjax import learn
    if not os.path.isdir(folder):
        raise ValueError(f"no such folder; give {DEMO_HINT}")
    missing = [f for f in ("cloud.npy", "screw_action.json") if not os.path.isfile(os.path.join(folder, f))]
    if missing:
        raise ValueError(f"no {' or '.join(missing)} in it; give {DEMO_HINT}")
    cloud = _demo_cloud(os.path.join(folder, "cloud.npy"))
    kind, s, q, g_l, g_r = _demo_action(os.path.join(folder, "screw_action.json"))
    labels = learn.labels_from_grasps(cloud, g_l, g_r, grasp_radius)
    return learn.Example(cloud, labels, s, q, g_l, g_r), kind


def load_training_example(args) -> tuple[list, dict]:
    """The training set (list of :class:`screwjax.learn.Example`, world frame) and its source.

    Sources: ``--demo-dir DIR`` (:func:`load_demo_dir`: ``cloud.npy`` (N, 3) m and
    ``screw_action.json`` with keys kind, s_hat, q, g_l, g_r, as written by
    scripts/extract_demo.py; contact labels are the points within ``--grasp-radius`` of
    g_l / g_r), ``--synthetic bottle``, or ``--task NAME`` (simulated camera; see the hook below).
    """
    from screwjax import learn
    if args.demo_dir:
        try:
            ex, kind = load_demo_dir(args.demo_dir, args.grasp_radius)
        except ValueError as e:
            raise SystemExit(f"--demo-dir {args.demo_dir}: {e}") from None
        return [ex], dict(source="demo_dir", path=os.path.abspath(args.demo_dir), kind=kind)
    if args.synthetic:
        if args.synthetic != "bottle":
            raise ValueError(f"unknown --synthetic {args.synthetic!r}; available: bottle")
        n = max(3000, args.points)
        ex = learn.synthetic_bottle(learn.TRAIN_BOTTLE, n_points=n, seed=args.seed, grasp_radius=args.grasp_radius)
        return [ex], dict(source="synthetic", name="bottle", kind="revolute",
                          bottle=learn.TRAIN_BOTTLE.__dict__)
    if args.task:
        # One simulated demonstration of task NAME: the depth camera's cloud of the training
        # object at one pose (screwjax.camera), the screw axis fitted to a noisy simulated
        # human demo at that pose (screwjax.extract.fit_screw, mapped from the left hand's
        # frame to the world), contact labels from the task's grasp points.
        ex, info = task_demo_example(args.task, args.seed, args.demo_noise_level, camera_config(args))
        return [ex], info
    raise SystemExit("give a data source: --task NAME, --synthetic bottle or --demo-dir DIR")


def check_camera_size(parser, args) -> tuple[int, int]:
    """``--camera-size WxH`` as ``(W, H)``, or ``parser.error`` (exit 2) saying what is accepted;
    for the scripts to call right after parsing, before any camera compile."""
    from screwjax.camera import parse_size
    try:
        return parse_size(args.camera_size)
    except ValueError as e:
        parser.error(f"--camera-size: {e}")


def camera_config(args):
    """The virtual depth camera of ``--camera-size WxH``, ``--depth-noise`` and ``--mask-bleed``
    (Tiago intrinsics, see screwjax.camera). A bad ``--camera-size`` exits with a message
    (:func:`check_camera_size` refuses it at parse time)."""
    from screwjax.camera import CameraConfig, parse_size
    try:
        w, h = parse_size(args.camera_size)
    except ValueError as e:
        raise SystemExit(f"--camera-size: {e}") from None
    return CameraConfig(width=w, height=h, points=max(args.points, 2048), grasp_radius=args.grasp_radius,
                        depth_noise=args.depth_noise, mask_bleed=args.mask_bleed)


def check_data_source(p, args, pretrain: bool = False):
    """Refuse (``parser.error``, exit 2) a data source that :func:`load_training_example` would
    trip on, for train.py and evaluate.py right after parsing: none or several of ``--task``,
    ``--synthetic``, ``--demo-dir`` (with ``pretrain``, ``--pretrain`` stands for one and takes
    none), an unknown task, a bad ``--camera-size``, a ``--demo-dir`` that is not a readable demo.
    Returns the demo's :class:`~screwjax.learn.Example` for ``--demo-dir``, else ``None``."""
    given = [f for f, v in (("--task", args.task), ("--demo-dir", args.demo_dir), ("--synthetic", args.synthetic))
             if v is not None]
    if pretrain and given:
        p.error(f"--pretrain trains the encoder on its own shapes (--pretrain-data) and takes no data source; "
                f"drop {' and '.join(given)}")
    if len(given) > 1:
        p.error(f"give one data source, not {' and '.join(given)}: --task NAME, --synthetic bottle or --demo-dir DIR")
    if not pretrain and not given:
        p.error("give a data source: --task NAME, --synthetic bottle or --demo-dir DIR"
                + (" (or --pretrain)" if hasattr(args, "pretrain") else ""))
    if args.task is not None:
        [args.task] = task_names(p, args.task, "--task", allow_all=False, one=True)
    check_camera_size(p, args)
    if args.demo_dir is None:
        return None
    try:
        return load_demo_dir(args.demo_dir, args.grasp_radius)[0]
    except ValueError as e:
        p.error(f"--demo-dir {args.demo_dir}: {e}")


# Flags only one way of training reads: (attribute, flag, who reads it, default).
MODE_FLAGS = (("nets", "--nets", "training on a data source", "regression,segmentation"),
              ("loss", "--loss", "training on a data source", "mse"),
              ("demo_noise_level", "--demo-noise-level", "--task", 3),
              ("pretrain_data", "--pretrain-data", "--pretrain", "primitives"),
              ("pretrain_views", "--pretrain-views", "--pretrain --pretrain-data tasks", 32),
              ("pretrain_holdout", "--pretrain-holdout", "--pretrain --pretrain-data tasks", "open_bottle"))


def check_mode_flags(p, args) -> None:
    """Refuse a flag that this way of training would silently ignore (``--loss`` with
    ``--pretrain``, ``--pretrain-views`` without ``--pretrain-data tasks``, ...); then give the
    unset ones their defaults, and check ``--pretrain-holdout`` against the tasks."""
    pretrain, data = args.pretrain, args.pretrain_data or "primitives"
    reads = {"training on a data source": not pretrain, "--task": args.task is not None, "--pretrain": pretrain,
             "--pretrain --pretrain-data tasks": pretrain and data == "tasks"}
    for attr, flag, who, default in MODE_FLAGS:
        if getattr(args, attr) is not None and not reads[who]:
            p.error(f"{flag} applies to {who} only; drop it")
        if getattr(args, attr) is None:
            setattr(args, attr, default)
    if args.pretrained and (pretrain or "regression" not in [n.strip() for n in args.nets.split(",")]):
        p.error("--pretrained starts a regression net's encoder: it applies to training a regression net "
                "(--nets regression) only; drop it")
    refuse_unused_camera_flags(p, args, (args.task is not None and not pretrain) or (pretrain and data == "tasks"),
                               "--task or --pretrain --pretrain-data tasks")
    from tasks import TASKS
    if args.pretrain_holdout != "none" and args.pretrain_holdout not in TASKS:
        p.error(f"--pretrain-holdout {args.pretrain_holdout!r}: not a task ({', '.join(TASKS)}) or 'none'")


def check_args(p, args) -> list[str]:
    """Refuse (``parser.error``, exit 2) what main would otherwise trip on or silently ignore,
    before any import of the nets or any compile: a bad data source (:func:`check_data_source`),
    an empty or unknown ``--nets`` list, a ``--demo-dir`` cloud smaller than ``--points`` or
    without contact labels for a segmentation net. Returns the nets."""
    ex = check_data_source(p, args, args.pretrain)
    check_mode_flags(p, args)
    nets = list(dict.fromkeys(n.strip() for n in args.nets.split(",") if n.strip()))
    if not nets:
        p.error(f"--nets: give at least one net, comma-separated; accepted: {', '.join(NETS)}, got {args.nets!r}")
    for n in nets:
        if n not in NETS:
            p.error(f"--nets: unknown net {n!r}; accepted: {', '.join(NETS)}")
    if ex is not None:
        if len(ex.cloud) < args.points:
            p.error(f"--points {args.points}: the cloud of --demo-dir {args.demo_dir} holds only {len(ex.cloud)} "
                    "points; lower --points")
        if "segmentation" in nets and not np.any(ex.labels > 0):
            p.error(f"--nets segmentation: no point of {args.demo_dir}/cloud.npy lies within --grasp-radius "
                    f"{args.grasp_radius} m of g_l / g_r of screw_action.json, so there are no contact labels "
                    "to learn; raise --grasp-radius, check the grasp points or use --nets regression")
    return nets


def task_demo_example(name: str, seed: int, noise_level: int, cam_cfg, instance: int = 0):
    """(Example, source info) of one simulated demonstration of task ``name``.

    The demo pose is ``task.sample_pose(default_rng(seed))``; the demo is
    ``tasks.demo.simulated_demo`` at level ``noise_level``; its fitted axis (world frame)
    labels the camera's cloud of the object at that pose.
    """
    from screwjax import camera
    from screwjax.extract import fit_screw
    from screwjax.screw import transform_axis
    from tasks import get_task
    from tasks.demo import simulated_demo
    from screwjax.finetune import axis_errors
    try:
        task = get_task(name)
    except (ValueError, ModuleNotFoundError) as e:
        raise SystemExit(f"--task {name}: {e}") from e
    rng = np.random.default_rng(seed)
    pose = task.sample_pose(rng)
    L, R = simulated_demo(task, pose, noise_level, rng, instance=instance)
    fit = fit_screw(L, R)
    # The predictor's actions have the task's kind (screwjax.predict), so the label is that
    # kind's fit; the MAP kind is recorded (at level 3 a prismatic push can come out as a
    # large-radius revolute3d, whose axis is perpendicular to the push).
    kf = fit.fits[task.kind]
    s, q = (np.asarray(x, np.float32) for x in transform_axis(L[0], kf.s_hat, kf.q))
    ex = camera.example(task, pose, s, q, instance=instance, cfg=cam_cfg, seed=seed)
    ang, cm = axis_errors(task, s, q, pose, instance)
    # The label in the object's frame (the base at that pose): evaluate.py carries it to novel
    # poses to tell how far the net is from what it was taught, next to the truth.
    T = np.linalg.inv(pose.matrix())
    label_obj = dict(s_hat=(T[:3, :3] @ s).tolist(), q=(T[:3, :3] @ q + T[:3, 3]).tolist())
    info = dict(source="task", task=name, kind=task.kind, instance=instance,
                pose=dict(x=pose.x, y=pose.y, yaw=pose.yaw), label_object_frame=label_obj,
                demo_noise_level=noise_level,
                demo_map_kind=fit.kind, label_kind=task.kind, demo_axis_error_deg=ang, demo_axis_error_cm=cm,
                camera=camera_dict(cam_cfg), n_object_points=int(len(np.unique(ex.cloud, axis=0))))
    print(f"[task {name}] demo at {pose}: MAP kind {fit.kind}, {task.kind} axis error {ang:.2f} deg / {cm:.2f} cm "
          f"against the truth; cloud {info['n_object_points']} object points")
    return ex, info


def task_suite_views(views: int, cam_cfg, seed: int, holdout: str | None) -> tuple[list, list, list]:
    """Depth-camera clouds of the task suite's objects for pretraining a classifier (the
    stand-in for ModelNet-40): every instance of every task at ``views`` random poses,
    except the unseen instances (1, 2, ...) of ``holdout``, kept out so that evaluating that
    task's unseen instances stays a test on shapes never seen. Returns ``(clouds, classes,
    objects)``: world-frame ``(N, 3)`` m clouds, the task index of each (``tasks.TASKS``) and
    the ``"task/instance"`` names used."""
    from screwjax import camera
    from tasks import TASKS, get_task
    clouds, classes, objects = [], [], []
    rng = np.random.default_rng(seed)
    for c, name in enumerate(TASKS):
        task = get_task(name)
        for inst in range(len(task.instances)):
            if name == holdout and inst > 0:
                continue
            poses = [task.sample_pose(rng) for _ in range(views)]
            obs = camera.get_camera(task, inst, cam_cfg).capture(poses, seed=seed * 1000 + c * 10 + inst, grasps=False)
            clouds += [np.asarray(x) for x in obs.points]
            classes += [c] * views
            objects.append(f"{name}/{inst}")
    return clouds, classes, objects


def camera_dict(cfg) -> dict:
    import dataclasses
    return dataclasses.asdict(cfg)


def _plot(path: str, curves: dict) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(curves), figsize=(5 * len(curves), 3.5), squeeze=False)
    for ax, (name, ys) in zip(axes[0], curves.items()):
        ys = np.asarray(ys)
        ax.plot(ys, lw=0.5, alpha=0.4, label="per step")
        if len(ys) >= 20:
            w = max(1, len(ys) // 50)
            ax.plot(np.arange(w - 1, len(ys)), np.convolve(ys, np.ones(w) / w, "valid"), label=f"mean of {w}")
        ax.set_yscale("log")
        ax.set_xlabel("step")
        ax.set_title(f"{name} training loss")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@exits_on_out_of_memory("lower --batch or --points (pretraining: also --pretrain-views or --camera-size)")
def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_argument_group("data source (one of)")
    src.add_argument("--task", help="task name: simulated depth camera + one simulated demo (screwjax.camera)")
    src.add_argument("--demo-dir", help="folder with cloud.npy and screw_action.json")
    src.add_argument("--synthetic", choices=["bottle"], help="synthetic training object")
    p.add_argument("--pretrain", action="store_true",
                   help="pretrain the encoder on a shape classification instead (no data source; see "
                        "--pretrain-data)")
    p.add_argument("--pretrain-data", choices=["primitives", "tasks"], default=None,
                   help="--pretrain: five procedural primitives generated every step (default), or depth-camera "
                        "views of the task suite's objects, classified by task")
    p.add_argument("--pretrain-views", type=int, default=None,
                   help="--pretrain-data tasks: random poses per object (default 32; as many again held out)")
    p.add_argument("--pretrain-holdout", default=None,
                   help="--pretrain-data tasks: this task's unseen instances stay out of pretraining "
                        "(default open_bottle, the one evaluated on unseen instances; 'none': use all)")
    p.add_argument("--out", required=True,
                   help="output folder: regression/ and segmentation/ (or classification/) checkpoints, "
                        "summary.json, loss.png")
    p.add_argument("--steps", type=int, default=2000,
                   help="total training steps (one batch each; default 2000, the paper's)")
    p.add_argument("--seed", type=int, default=0,
                   help="seeds the weights, the batches and, with --task, the demo's pose and noise (default 0)")
    p.add_argument("--resume", action="store_true", help="continue the checkpoints in --out")
    p.add_argument("--loss", choices=["mse", "geometric"], default=None,
                   help="mse: the paper's MSE on (s_hat, q); geometric: sign-invariant direction + "
                        "point-to-line distance (default mse)")
    add_pretrained_args(p)
    p.add_argument("--nets", default=None,
                   help="comma list: regression,segmentation (default both; not with --pretrain)")
    p.add_argument("--batch", type=int, default=16, help="clouds per step, each freshly augmented (default 16)")
    p.add_argument("--points", type=int, default=2048, help="points per cloud (default 2048, the paper's)")
    p.add_argument("--steps-per-call", type=int, default=100,
                   help="training steps per jit call (lax.scan; default 100)")
    p.add_argument("--save-every", type=int, default=500, help="checkpoint interval in steps (default 500)")
    p.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (default 1e-3)")
    p.add_argument("--lr-halve-every", type=int, default=500, help="halve the learning rate every N steps (default 500)")
    p.add_argument("--width-scale", type=float, default=1.0,
                   help="scale all layer widths, e.g. 0.25 for CPU runs; each layer keeps at least 4 channels "
                        "(default 1: the paper's)")
    p.add_argument("--demo-noise-level", type=int, default=None, choices=[0, 1, 2, 3, 4, 5],
                   help="--task only: noise level of the simulated human demo (paper levels 1-5; 0: none; "
                        "default 3)")
    add_camera_args(p)
    p.add_argument("--grasp-radius", type=float, default=0.03, help="m, contact labels from g_l/g_r")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (logs, batch jobs)")
    add_precision_arg(p)
    args = p.parse_args(argv)
    require(p, args, steps=">= 1", steps_per_call=">= 1", save_every=">= 1", lr_halve_every=">= 1",
            grasp_radius="> 0", pretrain_views="1..10000",  # each a rendered view of every object
            depth_noise=">= 0", mask_bleed=">= 0", seed=SEED_RANGE)
    require_net_sizes(p, args)
    require_writable(p, args, out="dir")
    nets = check_args(p, args)
    check_pretrained(p, args, args.width_scale)
    set_precision(args)

    from tqdm import tqdm

    from nets import pointnet as pn
    from screwjax import learn

    os.makedirs(args.out, exist_ok=True)

    held_out_pool = None
    if args.pretrain:
        like = pn.regression_config(args.width_scale)
        tcfg = learn.TrainConfig(batch=args.batch, points=args.points, seed=args.seed, lr=args.lr,
                                 lr_halve_every=args.lr_halve_every)
        if args.pretrain_data == "primitives":
            cfg = pn.classification_config(len(learn.PRIMITIVES), like)
            jobs = [("classification", cfg, tcfg, None)]
            source = dict(source="procedural primitives", classes=list(learn.PRIMITIVES))
        else:
            from tasks import TASKS
            holdout = None if args.pretrain_holdout == "none" else args.pretrain_holdout
            cam = camera_config(args)
            clouds, classes, objects = task_suite_views(args.pretrain_views, cam, args.seed, holdout)
            # The same objects at other poses measure the accuracy.
            cl_test, y_test, _ = task_suite_views(args.pretrain_views, cam, args.seed + 7919, holdout)
            held_out_pool = learn.class_pool(cl_test, y_test, args.points, seed=args.seed + 1)
            cfg = pn.classification_config(len(TASKS), like)
            jobs = [("classification", cfg, tcfg, learn.class_pool(clouds, classes, args.points, seed=args.seed))]
            source = dict(source="task suite views", classes=list(TASKS), objects=objects,
                          views_per_object=args.pretrain_views, holdout=holdout, camera=camera_dict(cam))
            print(f"[pretrain] {len(clouds)} views of {len(objects)} objects ({', '.join(objects)})")
    else:
        examples, source = load_training_example(args)
        jobs = []
        for n in nets:
            cfg = pn.regression_config(args.width_scale) if n == "regression" else pn.segmentation_config(args.width_scale)
            tcfg = learn.TrainConfig(loss=args.loss, batch=args.batch, points=args.points, seed=args.seed,
                                     lr=args.lr, lr_halve_every=args.lr_halve_every,
                                     encoder_lr_scale=args.encoder_lr_scale if n == "regression" else 1.0)
            jobs.append((n, cfg, tcfg, learn.make_pool(examples, args.points, seed=args.seed,
                                                       need_contacts=(n == "segmentation"))))

    summary = dict(source=source, args=vars(args), nets={})
    curves = {}
    for name, cfg, tcfg, pool in jobs:
        ckpt = os.path.abspath(os.path.join(args.out, name))
        tr = learn.Trainer(cfg, tcfg, pool)
        has_ckpt = holds_checkpoints(ckpt)
        if has_ckpt and not args.resume:
            raise SystemExit(f"{ckpt} already holds checkpoints: pass --resume or a new --out")
        if has_ckpt:
            try:
                state = tr.restore(ckpt)
            except ValueError as e:  # another architecture or training settings than the run in --out
                raise SystemExit(f"--resume: {e}")
            print(f"[{name}] resumed at step {int(state.step)}")
        else:
            state = tr.init_state()
            if args.pretrained and name == "regression":
                model = learn.load_pretrained_encoder(tr.model(state), args.pretrained, cfg)
                state = tr.set_model(state, model)
                print(f"[{name}] encoder loaded from {args.pretrained}")
        start = int(state.step)
        bar = tqdm(total=args.steps, initial=start, desc=name, disable=args.no_progress, unit="step")

        t0 = time.time()
        # Without a bar (batch jobs, the GPU sessions) a line after the first chunk (its time
        # is mostly the compile) and at every quarter tells where a run that hit a time limit was.
        quarter = max(1, args.steps // 4)
        logged = [start]

        def progress(step, loss, bar=bar, name=name):
            bar.update(step - bar.n)
            bar.set_postfix(loss=f"{loss:.4g}")
            if args.no_progress and (logged[0] == start or step // quarter > logged[0] // quarter
                                     or step == args.steps):
                print(f"[{name}] step {step}/{args.steps} loss {loss:.4g} ({time.time() - t0:.1f} s)", flush=True)
                logged[0] = step
        try:
            state = tr.train(state, args.steps, args.steps_per_call, checkpoint_dir=ckpt, save_every=args.save_every,
                             progress=progress,
                             extra_meta=dict(source=source,
                                             pretrained=args.pretrained if name == "regression" else None))
        except FloatingPointError as e:  # the loss diverged (learn.Trainer.train checks every chunk)
            bar.close()
            raise SystemExit(f"{name}: {e} (--lr {args.lr:g})") from None
        bar.close()
        info = dict(steps=int(state.step), resumed_from=start, wall_s=round(time.time() - t0, 2),
                    final_loss_mean_last_50=float(np.mean(tr.history[-50:])) if tr.history else None,
                    checkpoint=ckpt, model_config=cfg.to_dict(), train_config=tcfg.to_dict(),
                    pretrained=args.pretrained if name == "regression" else None)
        if name == "classification":
            if held_out_pool is None:
                info["accuracy_fresh_shapes"] = learn.classification_accuracy(tr, state)
            else:
                info["accuracy_held_out_views"] = learn.classification_accuracy(tr, state, pool=held_out_pool)
        elif name == "regression":
            pr = learn.Predictor(tr, state)
            ex = examples[0]
            import jax
            c = learn.aug.resample_cloud(jax.random.PRNGKey(0), ex.cloud, n=args.points)[None]
            s, q = pr.axes(c)
            err = learn.axis_errors(s, q, ex.s_hat[None], ex.q[None])
            info["training_view_error"] = dict(angle_deg=float(err["angle_deg"][0]), dist_cm=float(err["dist_cm"][0]))
        curves[name] = tr.history
        summary["nets"][name] = info
    write_json(os.path.join(args.out, "summary.json"), summary)
    _plot(os.path.join(args.out, "loss.png"), curves)
    print(json.dumps({k: {kk: v[kk] for kk in ("steps", "wall_s", "final_loss_mean_last_50")}
                      for k, v in summary["nets"].items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
