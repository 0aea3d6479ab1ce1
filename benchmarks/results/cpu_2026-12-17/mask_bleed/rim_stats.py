"""What a 2-pixel mask bleed adds to open_bottle's clouds (session 15, 2-core CPU): per instance, over
10 novel poses (evaluate.py's poses: seed 1), the share of table points in the 2048-point cloud,
how far they lie from the bottle's axis, and the cloud's unit-sphere scale (largest distance from
the centroid, what the nets normalise by) with and without the bleed.
Usage (from the repository root): python benchmarks/results/cpu_2026-12-17/mask_bleed/rim_stats.py"""
import numpy as np

from screwjax.camera import CameraConfig, get_camera  # noqa: E402
from tasks import get_task  # noqa: E402

task = get_task("open_bottle")
exact, bled = CameraConfig(), CameraConfig(mask_bleed=2)
print("| instance | table share | table points' distance from the axis (median, 90 %) | scale exact | scale bled |")
print("| --- | --- | --- | --- | --- |")
rng = np.random.default_rng(1)  # evaluate.py --seed 1 draws its poses the same way
for inst in range(len(task.instances)):
    poses = [task.sample_pose(rng) for _ in range(10)]
    obs0 = get_camera(task, inst, exact).capture(poses, grasps=False)
    obs = get_camera(task, inst, bled).capture(poses, grasps=False)
    obj = set(get_camera(task, inst, exact).object_geom_ids.tolist())
    share, dist, sc0, sc1 = [], [], [], []
    for i, pose in enumerate(poses):
        a = task.true_action(pose, inst)
        s, q = np.asarray(a.s_hat), np.asarray(a.q)
        tab = ~np.isin(obs.geom[i], list(obj))
        d = obs.points[i][tab] - q
        dist.append(np.linalg.norm(d - np.outer(d @ s, s), axis=1))
        share.append(tab.mean())
        for o, out in ((obs0, sc0), (obs, sc1)):
            p = o.points[i]
            out.append(np.linalg.norm(p - p.mean(0), axis=1).max())
    dist = np.concatenate(dist)
    print(f"| {inst} | {np.mean(share):.2f} | {np.median(dist)*100:.1f} cm, {np.percentile(dist, 90)*100:.1f} cm | "
          f"{np.mean(sc0)*100:.1f} cm | {np.mean(sc1)*100:.1f} cm |")
