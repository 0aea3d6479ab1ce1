#!/usr/bin/env python
"""Evaluate trained PointNet screw-action models on novel poses and unseen instances.

    python scripts/evaluate.py --checkpoint DIR --task NAME --poses N --seed S --out FILE.json
    python scripts/evaluate.py --checkpoint runs/bottle --synthetic bottle --poses 10 --out eval.json

``DIR`` is a scripts/train.py output folder (with ``regression/`` and optionally
``segmentation/``) or a regression checkpoint folder itself. Writes ``axis_error_deg`` and
``axis_error_cm`` (mean over N novel poses of the training object), the same for every
instance (``per_instance``; for ``--synthetic bottle``: the training bottle and three
unseen bottles of other radius / height), and contact IoU when a segmentation net exists.
``unseen_axis_error_*`` is the mean over every unseen instance: for ``open_bottle`` the six
bottles 1-6 since session 12 (1-3 other sizes, 4-6 other shapes), the three of 1-3 before.

With ``--task`` and a net trained by ``train.py --task`` on the same task, the training
object's row also says how far the predictions are from the net's own training label
carried to each novel pose (``vs_label_deg`` / ``vs_label_cm``), next to how far that label
is from the truth (``label_vs_truth``): a noisy demo's label error is not the net's.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # scripts/train.py, also when imported

import numpy as np  # noqa: E402

from screwjax.cli import (SEED_RANGE, add_camera_args, add_precision_arg, add_tta_arg,  # noqa: E402
                          exits_on_out_of_memory, refuse_unused_camera_flags, require, require_net_sizes,
                          require_writable, set_precision, write_json)


def label_at_poses(label_object_frame: dict, poses) -> tuple[np.ndarray, np.ndarray]:
    """A label given in the object's frame (``{"s_hat": (3,), "q": (3,) m}``, as train.py
    stores it) carried to object ``poses`` (``tasks.base.Pose``): ``s (N, 3)``, ``q (N, 3)`` m,
    world frame."""
    s0 = np.asarray(label_object_frame["s_hat"], np.float64)
    q0 = np.asarray(label_object_frame["q"], np.float64)
    Ts = [pose.matrix() for pose in poses]
    s = np.stack([T[:3, :3] @ s0 for T in Ts])
    q = np.stack([T[:3, :3] @ q0 + T[:3, 3] for T in Ts])
    return s.astype(np.float32), q.astype(np.float32)


def test_instances(args) -> tuple[dict, dict]:
    """``{instance_name: [Example, ...]}`` of novel poses (world frame), and with ``--task``
    ``{instance_name: [Pose, ...]}`` (else empty)."""
    from screwjax import learn
    rng = np.random.default_rng(args.seed)
    if args.synthetic == "bottle":
        out = {}
        for spec in learn.TEST_BOTTLES:
            out[spec.name] = [learn.synthetic_bottle(spec, n_points=args.points, seed=args.seed * 1000 + i + 17,
                                                     grasp_radius=args.grasp_radius, **learn.random_bottle_pose(rng))
                              for i in range(args.poses)]
        return out, {}
    if args.task:
        # Novel poses of the training object (instance 0) and of every unseen instance
        # (task.instances[1:]) through the simulated depth camera; the labels are the
        # task's ground truth at each pose (true axis, contacts from the true grasp points).
        from screwjax import camera
        from tasks import get_task
        from train import camera_config
        try:
            task = get_task(args.task)
        except (ValueError, ModuleNotFoundError) as e:
            raise SystemExit(f"--task {args.task}: {e}") from e
        cfg = camera_config(args)
        out, pose_lists = {}, {}
        for inst in range(len(task.instances)):
            poses = [task.sample_pose(rng) for _ in range(args.poses)]
            obs = camera.get_camera(task, inst, cfg).capture(poses, seed=args.seed * 1000 + inst)
            exs = []
            for i, pose in enumerate(poses):
                a = task.true_action(pose, inst)
                exs.append(learn.Example(obs.points[i], obs.labels[i], np.asarray(a.s_hat, np.float32),
                                         np.asarray(a.q, np.float32), np.asarray(a.g_l), np.asarray(a.g_r)))
            shape = task.instances[inst].get("shape")
            name = "training object" if inst == 0 else f"instance {inst}" + (f" ({shape})" if shape else "")
            out[name], pose_lists[name] = exs, poses
        return out, pose_lists
    raise SystemExit("give a data source: --task NAME, --synthetic bottle or --demo-dir DIR")


def demo_instances(args) -> dict:
    """Novel rigid poses of a real demonstration cloud (``--demo-dir``)."""
    import jax
    import jax.numpy as jnp
    from screwjax import augment as aug
    from screwjax import learn
    from train import load_training_example
    ex = load_training_example(args)[0][0]
    cfg = aug.AugmentConfig(translate_xy=0.15, max_tilt=0.15, scale_prob=0.0, jitter_sigma=0.0)
    out = []
    for i in range(args.poses):
        c, l, s, q = aug.augment_example(jax.random.PRNGKey(args.seed * 1000 + i), jnp.asarray(ex.cloud),
                                         jnp.asarray(ex.labels), jnp.asarray(ex.s_hat), jnp.asarray(ex.q), cfg)
        out.append(learn.Example(np.asarray(c), np.asarray(l), np.asarray(s), np.asarray(q)))
    return {"demo_object": out}, {}


def print_appendix_table(result: dict, label: str) -> None:
    """The paper's appendix table: per object, mean line distance (m) and angle (deg);
    plus contact accuracy when a segmentation net was evaluated."""
    rows = result["per_instance"]
    print(f"\n{'object':22s} | {label}")
    print("-" * 24 + "+" + "-" * 40)
    for k, v in rows.items():
        cell = f"{v['axis_error_cm'] / 100:.2f} m, {v['axis_error_deg']:.1f} deg"
        if "contacts" in v:
            cell += f"  (contact acc {v['contacts']['accuracy']:.2f})"
        print(f"{k:22s} | {cell}")
    print()


@exits_on_out_of_memory("lower --poses, --points or --camera-size")
def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True,
                   help="a train.py --out folder (regression/, optional segmentation/) or a regression checkpoint")
    p.add_argument("--task", help="novel poses of this task's training object and unseen instances "
                                  "(simulated depth camera; labels are the true axes)")
    p.add_argument("--synthetic", choices=["bottle"], help="the synthetic training bottle and three unseen bottles")
    p.add_argument("--demo-dir", help="novel rigid poses of a real demo's cloud (extract_demo.py output)")
    p.add_argument("--poses", type=int, default=10, help="novel poses per object (default 10)")
    p.add_argument("--seed", type=int, default=1, help="seeds the poses and the camera's point sampling (default 1)")
    p.add_argument("--points", type=int, default=None, help="default: the training --points")
    p.add_argument("--grasp-radius", type=float, default=0.03,
                   help="m, true contact labels: points within this of a grasp point (default 0.03)")
    add_camera_args(p)
    add_tta_arg(p)  # with K > 1 the unturned prediction's errors are kept as 'no_tta'
    p.add_argument("--label", default=None, help="column name in the printed table (default: the checkpoint)")
    p.add_argument("--out", required=True, help="JSON file for the results")
    add_precision_arg(p)
    args = p.parse_args(argv)
    require(p, args, poses="1..100000", grasp_radius="> 0", depth_noise=">= 0", mask_bleed=">= 0",
            seed=SEED_RANGE)
    require_net_sizes(p, args)
    require_writable(p, args, out="file")
    # The data source before the checkpoint: a forgotten --task costs no checkpoint load.
    from train import check_data_source
    check_data_source(p, args)
    refuse_unused_camera_flags(p, args, args.task is not None, "--task")
    set_precision(args)

    import jax
    from screwjax import learn
    from screwjax.predict import has_checkpoint, checkpoint_problem, net_dir, resolve_tta

    # Cheap checks (metadata only, nothing compiles) of the regression net and, when the folder
    # has one, of its segmentation net: a wrong folder is an argument error, not a traceback.
    reg_dir, seg_dir = net_dir(args.checkpoint), net_dir(args.checkpoint, "segmentation")
    has_seg = has_checkpoint(seg_dir)
    for net in ("regression",) + (("segmentation",) if has_seg else ()):
        problem = checkpoint_problem(args.checkpoint, net)
        if problem:
            p.error(f"--checkpoint {args.checkpoint}: {problem}")
    try:
        tr, st = learn.load_trained(reg_dir)
        source = learn.read_meta(reg_dir).get("source") or {}
        seg = learn.Predictor(*learn.load_trained(seg_dir)) if has_seg else None
    except (ValueError, FileNotFoundError) as e:
        p.error(f"--checkpoint {args.checkpoint}: {e}")
    points = args.points or tr.cfg.points
    args.points = max(points, 3000)
    pred = learn.Predictor(tr, st)
    try:  # before the camera captures: a refused --tta costs nothing
        args.tta = pred.check_tta(resolve_tta(args.tta, pred))
    except ValueError as e:
        p.error(f"--tta: {e}")
    insts, pose_lists = demo_instances(args) if args.demo_dir else test_instances(args)
    # The net's own label at the novel poses of its training object (train.py --task only).
    label = source.get("label_object_frame") if (source.get("source") == "task" and source.get("task") == args.task
                                                  and source.get("instance", 0) == 0) else None

    key = jax.random.PRNGKey(args.seed)
    # The step says whether a run cut short by a time limit is being judged (latest checkpoint).
    result = dict(checkpoint=os.path.abspath(args.checkpoint), checkpoint_step=int(st.step), poses=args.poses,
                  seed=args.seed, points=points, tta=args.tta, matmul_precision=args.matmul_precision,
                  depth_noise=args.depth_noise, mask_bleed=args.mask_bleed,
                  source="synthetic bottle" if args.synthetic else ("demo_dir" if args.demo_dir else args.task),
                  per_instance={})
    for name, exs in insts.items():
        cl, lab = zip(*[learn.aug.resample_cloud(jax.random.fold_in(key, i), e.cloud, e.labels, points)
                        for i, e in enumerate(exs)])
        cl, lab = np.stack(cl), np.stack(lab)
        s_true, q_true = np.stack([e.s_hat for e in exs]), np.stack([e.q for e in exs])
        (s, q), (s0, q0) = pred.axes_and_unturned(cl, tta=args.tta)
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(q))):
            raise SystemExit(f"--checkpoint {args.checkpoint}: the net predicts NaN/inf axes for the {name}'s clouds "
                             "(its weights are finite but overflow: a diverged run?); train it again with a lower --lr")
        err = learn.axis_errors(s, q, s_true, q_true, centroid=cl.mean(1))
        r = dict(axis_error_deg=float(err["angle_deg"].mean()), axis_error_cm=float(err["dist_cm"].mean()),
                 offset_cm=float(err["offset_cm"].mean()),
                 per_pose=[dict(angle_deg=float(a), dist_cm=float(d)) for a, d in zip(err["angle_deg"], err["dist_cm"])])
        if args.tta > 1:
            e1 = learn.axis_errors(s0, q0, s_true, q_true)
            r["no_tta"] = dict(axis_error_deg=float(e1["angle_deg"].mean()), axis_error_cm=float(e1["dist_cm"].mean()))
        if label is not None and name == "training object":
            s_lab, q_lab = label_at_poses(label, pose_lists[name])
            e2 = learn.axis_errors(s, q, s_lab, q_lab)
            r.update(vs_label_deg=float(e2["angle_deg"].mean()), vs_label_cm=float(e2["dist_cm"].mean()))
            result["label_vs_truth"] = dict(deg=source.get("demo_axis_error_deg"), cm=source.get("demo_axis_error_cm"))
        if seg is not None:
            r["contacts"] = learn.contact_metrics(np.asarray(seg.contacts(cl)[0]), lab)
        result["per_instance"][name] = r
    first = next(iter(result["per_instance"].values()))
    result["axis_error_deg"], result["axis_error_cm"] = first["axis_error_deg"], first["axis_error_cm"]
    others = [v for k, v in list(result["per_instance"].items())[1:]]
    if others:
        result["unseen_axis_error_deg"] = float(np.mean([v["axis_error_deg"] for v in others]))
        result["unseen_axis_error_cm"] = float(np.mean([v["axis_error_cm"] for v in others]))
    write_json(args.out, result)
    print(json.dumps({k: v for k, v in result.items() if k != "per_instance"}))
    print_appendix_table(result, args.label or os.path.basename(os.path.normpath(args.checkpoint)))
    for k, v in result["per_instance"].items():
        print(instance_line(k, v))
    if "label_vs_truth" in result:
        v, lt = result["per_instance"]["training object"], result["label_vs_truth"]
        print(f"  training object: {v['vs_label_deg']:.2f} deg / {v['vs_label_cm']:.2f} cm from the net's own training "
              f"label at each pose; that label is {lt['deg']:.2f} deg / {lt['cm']:.2f} cm off the truth")
    return 0


def instance_line(name: str, v: dict) -> str:
    """One object's row of the summary: axis error, offset, contact IoU (when a segmentation
    net was evaluated; n/a where a hand's class is in neither the prediction nor the truth)
    and the error without test-time augmentation (when ``--tta`` > 1)."""
    iou = lambda x: "n/a" if x is None else f"{x:.2f}"
    return (f"  {name:12s} {v['axis_error_deg']:6.2f} deg {v['axis_error_cm']:6.2f} cm  offset {v['offset_cm']:6.2f} cm"
            + (f"  IoU L/R {iou(v['contacts']['iou_left'])} / {iou(v['contacts']['iou_right'])}"
               if "contacts" in v else "")
            + (f"  (no tta: {v['no_tta']['axis_error_deg']:.2f} deg {v['no_tta']['axis_error_cm']:.2f} cm)"
               if "no_tta" in v else ""))


if __name__ == "__main__":
    sys.exit(main())
