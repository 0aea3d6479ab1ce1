"""Session 15: the eight TTA turns of one exact-trained net (session 12's scratch seed 5, /tmp/shape/m1_5)
on one bled training-bottle cloud (pose: sample_pose(default_rng(5))): each turned-back direction (sign-aligned to the unturned one) and
axis foot (from the cloud centroid), the unit-sphere scale, and the averaged result.
Usage (from the repository root): python benchmarks/results/cpu_2026-12-17/mask_bleed/tta_turns.py CHECKPOINT BLEED_PX"""
import sys, numpy as np, jax, dataclasses
from screwjax import learn, augment as aug
from screwjax.camera import get_camera
from screwjax.predict import load
from tasks import get_task
ck = sys.argv[1]; bleed = int(sys.argv[2])
pred, cfg, points, meta = load(ck)
cfg = dataclasses.replace(cfg, mask_bleed=bleed)
task = get_task("open_bottle")
pose = task.sample_pose(np.random.default_rng(5))
obs = get_camera(task, 0, cfg).capture([pose], grasps=False)
cl = aug.resample_cloud(jax.random.PRNGKey(0), obs.points[0], n=points)[None]
true = task.true_action(pose)
c = np.asarray(cl.mean(1))[0]
print("true s", np.asarray(true.s_hat), "q", np.asarray(true.q), "centroid", c)
tta = 8
print("unit-sphere scale", float(learn.normalize_cloud(cl)[2][0]), "m (the same for every turn)")
s_back, q_back, _ = (np.asarray(x) for x in learn.yaw_turned_axes(pred._fwd, cl, tta))
for k in range(tta):
    s = s_back[k, 0]; d = q_back[k, 0] - c; foot = d - np.dot(d, s) * s
    print(k, np.round(s, 3), "foot-from-centroid", np.round(foot, 3))
s, q = pred.axes(cl, tta=tta); print("tta", np.asarray(s), np.asarray(q))
print(learn.axis_errors(np.asarray(s), np.asarray(q), np.asarray(true.s_hat)[None], np.asarray(true.q)[None]))
