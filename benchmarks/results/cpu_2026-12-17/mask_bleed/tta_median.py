"""Session 15 (2-core CPU): would a median over the TTA turns resist the wild turns that a bled cloud
gives an exact-trained net (tta_turns.txt)? For session 12's twelve nets (/tmp/shape/{m1,prim}_0..5),
on exact and on 2-pixel-bled clouds of the seven bottles (10 novel poses each, evaluate.py --seed 1's
poses), the axis error of the turns' mean (Predictor.axes, what evaluate.py reports) and of the
turns' coordinate-wise median (directions sign-aligned to the unturned one, then normalised; axis
points as feet from the centroid), 8 turns. Prints per arm and clouds the mean over seeds of the
training bottle and of the six unseen bottles (deg, cm).
Usage (from the repository root): python benchmarks/results/cpu_2026-12-17/mask_bleed/tta_median.py"""
import jax
import jax.numpy as jnp
import numpy as np

from screwjax import augment as aug
from screwjax import learn
from screwjax.camera import CameraConfig, get_camera
from screwjax.predict import load
from tasks import get_task

TTA = 8
task = get_task("open_bottle")
rng = np.random.default_rng(1)
poses = [[task.sample_pose(rng) for _ in range(10)] for _ in task.instances]


def median_axes(fwd, clouds):
    s_back, q_back, c = learn.yaw_turned_axes(fwd, clouds, TTA)
    s = jnp.median(s_back, 0)
    s = s / jnp.linalg.norm(s, axis=-1, keepdims=True)
    d = q_back - c
    feet = d - jnp.sum(d * s, -1, keepdims=True) * s  # each turn's foot on the median direction
    f = jnp.median(feet, 0)
    return s, c + f - jnp.sum(f * s, -1, keepdims=True) * s


res = {}
for bleed in (0, 2):
    cfg = CameraConfig(mask_bleed=bleed)
    obs = [get_camera(task, i, cfg).capture(poses[i], seed=1000 + i, grasps=False) for i in range(len(task.instances))]
    for arm in ("m1", "prim"):
        for seed in range(6):
            pred, _, points, _ = load(f"/tmp/shape/{arm}_{seed}")
            key = jax.random.PRNGKey(1)
            for i, o in enumerate(obs):
                cl = jnp.stack([aug.resample_cloud(jax.random.fold_in(key, j), c, n=points) for j, c in enumerate(o.points)])
                st = np.stack([np.asarray(task.true_action(p, i).s_hat) for p in poses[i]])
                qt = np.stack([np.asarray(task.true_action(p, i).q) for p in poses[i]])
                for how, (s, q) in (("mean", pred.axes(cl, tta=TTA)), ("median", median_axes(pred._fwd, cl))):
                    e = learn.axis_errors(np.asarray(s), np.asarray(q), st, qt)
                    res.setdefault((bleed, arm, how, seed), []).append((e["angle_deg"].mean(), e["dist_cm"].mean()))
print("| clouds | arm | TTA reduction | training bottle (deg, cm) | unseen mean (deg, cm) |")
print("| --- | --- | --- | --- | --- |")
for bleed in (0, 2):
    for arm in ("m1", "prim"):
        for how in ("mean", "median"):
            a = np.array([res[(bleed, arm, how, s)] for s in range(6)])  # (seeds, instances, 2)
            tr, un = a[:, 0].mean(0), a[:, 1:].mean((0, 1))
            print(f"| {'bleed 2 px' if bleed else 'exact'} | {'scratch' if arm == 'm1' else 'primitives-pre'} | {how} | "
                  f"{tr[0]:.2f}, {tr[1]:.2f} | {un[0]:.2f}, {un[1]:.2f} |")
