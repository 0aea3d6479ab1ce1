#!/usr/bin/env python
"""The self-improving loop of the paper's Q2 / Table II, in simulation.

    python scripts/self_improve.py --task open_bottle|insert_roll [--steps 300] [--out DIR]

1. M1: a PointNet trained on ONE example: the depth camera's cloud of the training object
   at the demo pose, labelled with the axis fitted to a noisy simulated human demo
   (``--demo-noise-level``, default 3).
2. Same object, a novel pose: M1 predicts, CEM fine-tunes (``screwjax.finetune.run_trial``,
   MuJoCo C backend, the paper's budget of 5 epochs x 5 episodes) until success.
   The successful action's axis (world frame of that pose) with that pose's cloud is added
   to the data; M2 is trained on both examples.
3. M2 on the same object at another novel pose (fine-tuned, reported only), then M2 on a new
   instance (``--new-instance``, default 1) at a novel pose, fine-tuned; its success is
   added and M3 is trained; M3 on the new instance at another pose.

Prints the paper's Table II ((epochs, episodes) until success; epochs counted as refits
before the success, the paper's convention, so (0, 1) is a first-episode success) and
writes ``DIR/self_improve.json``. Each model is trained for ``--steps`` steps, from scratch or,
with ``--pretrained DIR``, from that classifier's encoder (``train.py --pretrain``).

CPU defaults are small and stated: 300 steps, ``--width-scale 0.25`` (per-point widths
16-32-256, FC 128-64), 512 points per training cloud, batch 16. The paper used full-size
nets and 2000 steps.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # scripts/train.py, also when imported

import numpy as np  # noqa: E402

from screwjax.cli import (SEED_RANGE, add_backend_arg, add_camera_args, add_pretrained_args, add_tta_arg,  # noqa: E402
                          check_pretrained, exits_on_out_of_memory, holds_checkpoints, note_backend, require,
                          require_elites, require_net_sizes, require_writable)


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="open_bottle", choices=["open_bottle", "insert_roll"],
                   help="the Table II task to run (default open_bottle)")
    p.add_argument("--seed", type=int, default=0,
                   help="seeds the demo, the test poses, training and CEM sampling (default 0)")
    p.add_argument("--out", default="runs/self_improve",
                   help="output folder: self_improve.json, M1/ M2/ M3/ regression checkpoints "
                        "(default runs/self_improve)")
    p.add_argument("--steps", type=int, default=300,
                   help="training steps per model (each model is trained anew on all the data so far; default 300)")
    p.add_argument("--width-scale", type=float, default=0.25,
                   help="multiply all PointNet layer widths, each at least 4 channels (default 0.25: per-point "
                        "16-32-256, FC 128-64)")
    p.add_argument("--points", type=int, default=512,
                   help="points per training cloud (default 512); camera clouds hold max(this, 2048)")
    p.add_argument("--batch", type=int, default=16, help="clouds per training batch (default 16)")
    p.add_argument("--lr", type=float, default=1e-3, help="initial Adam learning rate (default 1e-3)")
    p.add_argument("--lr-halve-every", type=int, default=100,
                   help="halve the learning rate every this many steps (floor 1e-5; default 100)")
    p.add_argument("--steps-per-call", type=int, default=50,
                   help="training steps per jit call (lax.scan; default 50)")
    add_pretrained_args(p)  # every model (M1, M2, M3) starts from the same pretrained encoder
    p.add_argument("--loss", choices=["mse", "geometric"], default="mse",
                   help="mse: the paper's MSE on (s_hat, q) (default); geometric: direction + point-to-line")
    p.add_argument("--demo-noise-level", type=int, default=3, choices=[0, 1, 2, 3, 4, 5],
                   help="noise of the simulated demo that labels M1's example (paper levels 1-5; 0: none; "
                        "default 3)")
    add_tta_arg(p)
    p.add_argument("--new-instance", type=int, default=1, help="the 'new object' (task.instances index >= 1)")
    p.add_argument("--population", type=int, default=5, help="CEM episodes per epoch (default 5)")
    p.add_argument("--epochs", type=int, default=5, help="CEM epochs per fine-tuning stage (default 5)")
    p.add_argument("--elites", type=int, default=3, help="CEM elite set size (default 3)")
    add_backend_arg(p, "c", "rollout engine: c (MuJoCo C), mjx, auto (MJX on a GPU/TPU, C on a CPU)")
    add_camera_args(p, "training and prediction")
    p.add_argument("--grasp-radius", type=float, default=0.03,
                   help="m, contact labels from g_l/g_r (default 0.03; the regression nets ignore them)")
    a = p.parse_args(argv)
    require(p, a, steps=">= 1", lr_halve_every=">= 1",
            steps_per_call=">= 1", population=">= 1", epochs=">= 1", elites=">= 1", grasp_radius="> 0",
            depth_noise=">= 0", mask_bleed=">= 0", seed=SEED_RANGE)
    require_net_sizes(p, a)
    require_elites(p, a.elites, a.population)
    require_writable(p, a, out="dir")
    for m in ("M1", "M2", "M3"):  # orbax would skip saving over them, and the run would use the old nets
        if holds_checkpoints(os.path.join(a.out, m, "regression")):
            p.error(f"--out {a.out} already holds {m}'s checkpoints from an earlier run; every model is trained "
                    "anew: give a new --out or delete that folder")
    from train import check_camera_size
    check_camera_size(p, a)
    check_pretrained(p, a, a.width_scale)
    if a.new_instance < 1:
        p.error("--new-instance must be >= 1 (0 is the training object)")
    return a


def train_model(examples, a, out_dir, cam_cfg, seed):
    """Train a regression PointNet on ``examples``, from scratch or from ``--pretrained``'s
    encoder; checkpoint in out_dir/regression."""
    from nets import pointnet as pn
    from screwjax import learn
    cfg = pn.regression_config(a.width_scale)
    tcfg = learn.TrainConfig(loss=a.loss, batch=a.batch, points=a.points, seed=seed, lr=a.lr,
                             lr_halve_every=a.lr_halve_every, encoder_lr_scale=a.encoder_lr_scale)
    tr = learn.Trainer(cfg, tcfg, learn.make_pool(examples, a.points, seed=seed))
    t0 = time.time()
    ckpt = os.path.abspath(os.path.join(out_dir, "regression"))
    st = tr.init_state()
    if a.pretrained:
        st = tr.set_model(st, learn.load_pretrained_encoder(tr.model(st), a.pretrained, cfg))
    try:
        st = tr.train(st, a.steps, a.steps_per_call, checkpoint_dir=ckpt, save_every=a.steps,
                      extra_meta=dict(source=dict(source="self_improve", camera=dataclasses.asdict(cam_cfg)),
                                      pretrained=a.pretrained))
    except FloatingPointError as e:  # the loss diverged (learn.Trainer.train checks every chunk)
        raise SystemExit(f"training {os.path.basename(os.path.normpath(out_dir))}: {e} (--lr {a.lr:g})") from None
    return dict(steps=int(st.step), examples=len(examples), wall_s=round(time.time() - t0, 1),
                final_loss_mean_last_50=float(np.mean(tr.history[-50:])), checkpoint=os.path.dirname(ckpt),
                pretrained=a.pretrained)


@exits_on_out_of_memory("lower --population, --batch or --points, or roll out on the CPU cores with --backend c",
                        host_hint="lower --population")
def main(argv=None) -> int:
    a = parse(argv)
    from screwjax.cli import device_info, setup_jax, write_json
    setup_jax()
    note_backend(a.backend)
    import jax
    from screwjax import camera, cem
    from screwjax.finetune import axis_errors, run_trial
    from screwjax.predict import predict_action, resolve_tta
    from tasks import get_task
    from train import camera_config, task_demo_example

    a.tta = resolve_tta(a.tta)  # the nets trained here turn over the full circle

    task = get_task(a.task)
    if a.new_instance >= len(task.instances):
        raise SystemExit(f"--new-instance {a.new_instance}: {a.task} has instances 0..{len(task.instances) - 1}")
    cam_cfg = camera_config(a)
    ccfg = cem.CEMConfig(population=a.population, elites=a.elites, epochs=a.epochs).validate()
    rng = np.random.default_rng(a.seed + 1000)  # test poses (the demo pose uses default_rng(seed))
    key = jax.random.PRNGKey(a.seed)
    t_start = time.time()
    os.makedirs(a.out, exist_ok=True)

    ex0, demo_info = task_demo_example(a.task, a.seed, a.demo_noise_level, cam_cfg)
    data = [ex0]
    models, stages = {}, []

    def stage(label, model, instance):
        nonlocal key
        pose = task.sample_pose(rng)
        init = predict_action(models[model]["checkpoint"], task, pose, instance, tta=a.tta)
        ang0, cm0 = axis_errors(task, init.s_hat, init.q, pose, instance)
        key, k = jax.random.split(key)
        t0 = time.time()
        r = run_trial(task, init, pose, ccfg, k, backend=a.backend, instance=instance)
        r.update(stage=label, model=model, instance=instance, init_axis_error_deg=ang0, init_axis_error_cm=cm0,
                 wall_s=round(time.time() - t0, 1))
        stages.append(r)
        print(f"[{label}] {model} on instance {instance} at {pose}: predicted axis error {ang0:.1f} deg / "
              f"{cm0:.1f} cm -> {'success' if r['success'] else 'FAIL'} (epochs, episodes) = "
              f"({r['epochs']}, {r['episodes']}); final {r['axis_error_deg']:.1f} deg / {r['axis_error_cm']:.1f} cm",
              flush=True)
        return r, pose

    def add_success(r, pose, instance):
        if not r["success"]:
            print(f"  no successful action at {pose}: nothing added to the data")
            return False
        fa = r["final_axis"]
        data.append(camera.example(task, pose, fa["s_hat"], fa["q"], instance=instance, cfg=cam_cfg,
                                   seed=len(data)))
        return True

    def train(name):
        print(f"training {name} on {len(data)} example(s), {a.steps} steps ...", flush=True)
        models[name] = train_model(data, a, os.path.join(a.out, name), cam_cfg, a.seed)
        print(f"  {name}: {models[name]['wall_s']} s, loss {models[name]['final_loss_mean_last_50']:.4g}", flush=True)

    train("M1")
    r1, p1 = stage("same object", "M1", 0)
    added_m2 = add_success(r1, p1, 0)
    train("M2")
    r2, _ = stage("same object", "M2", 0)
    r3, p3 = stage("new object", "M2", a.new_instance)
    added_m3 = add_success(r3, p3, a.new_instance)
    train("M3")
    r4, _ = stage("new object", "M3", a.new_instance)

    def cell(r):
        return f"({r['epochs']}, {r['episodes']})" + ("" if r["success"] else " fail")
    table = {"same object M1": cell(r1), "same object M2": cell(r2), "new object M2": cell(r3),
             "new object M3": cell(r4)}
    wall = time.time() - t_start
    write_json(os.path.join(a.out, "self_improve.json"), dict(
        config=vars(a), demo=demo_info, models=models, stages=stages, table=table,
        data_added=dict(M2=added_m2, M3=added_m3), wall_s=wall, device=device_info()))
    print(f"\nTable II (simulation, {a.task}): (epochs, episodes) until success; budget {a.epochs} x "
          f"{a.population}; nets width {a.width_scale}, {a.steps} steps, {a.points} points")
    print(f"{'':14s} | {'Same object':^21s} | {'New object':^21s}")
    print(f"{'':14s} | {'M1':^10s} {'M2':^10s} | {'M2':^10s} {'M3':^10s}")
    print(f"{a.task:14s} | {cell(r1):^10s} {cell(r2):^10s} | {cell(r3):^10s} {cell(r4):^10s}")
    print("initial axis error (deg/cm): " + ", ".join(
        f"{s['model']}@{s['stage']}: {s['init_axis_error_deg']:.1f}/{s['init_axis_error_cm']:.1f}" for s in stages))
    print(f"wrote {os.path.join(a.out, 'self_improve.json')} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
