"""Session 15: the close_laptop nets of run_laptop.sh, per novel pose of the training laptop: the
pose's yaw minus the demo's (the demo pose is sample_pose(default_rng(seed)), the test poses
evaluate.py --seed 1's) against the TTA axis error, for the nets trained and tested on exact and on
bled masks. Usage (from the repository root): python benchmarks/results/cpu_2026-12-17/mask_bleed/laptop_yaw.py"""
import json
from pathlib import Path

import numpy as np

from tasks import get_task

here = Path(__file__).resolve().parent / "laptop"
task = get_task("close_laptop")
rng = np.random.default_rng(1)
poses = [task.sample_pose(rng) for _ in range(10)]
for seed in (0, 1):
    demo = task.sample_pose(np.random.default_rng(seed))
    dyaw = [np.degrees(p.yaw - demo.yaw) for p in poses]
    err = {b: [e["angle_deg"] for e in json.load(open(here / f"m1_{seed}_b{b}" / "eval.json"))
               ["per_instance"]["training object"]["per_pose"]] for b in (0, 2)}
    print(f"seed {seed}: yaw - demo yaw (deg) | error, exact masks (deg) | error, bled masks (deg)")
    for d, e0, e2 in sorted(zip(dyaw, err[0], err[2])):
        print(f"  {d:6.1f} | {e0:5.1f} | {e2:5.1f}")
    print(f"  correlation of |yaw difference| with the error: exact {np.corrcoef(np.abs(dyaw), err[0])[0, 1]:.2f}, "
          f"bled {np.corrcoef(np.abs(dyaw), err[2])[0, 1]:.2f}")
