import numpy as np  # run from the repository root
from tasks import get_task
from tasks.demo import simulated_demo
from screwjax.extract import fit_screw
from screwjax.screw import transform_axis
for name in ["open_bottle", "close_laptop", "stir"]:
    t = get_task(name); rng = np.random.default_rng(7); out = []
    for i in range(6):
        pose = t.sample_pose(rng); true = t.true_action(pose)
        L, R = simulated_demo(t, pose, 3, rng)
        f = fit_screw(L, R)
        s, q = (np.asarray(x, float) for x in transform_axis(L[0], f.s_hat, f.q))
        s /= np.linalg.norm(s); g = np.asarray(true.g_r, float)
        st = np.asarray(true.s_hat, float); st /= np.linalg.norm(st); qt = np.asarray(true.q, float)
        out.append((abs(np.dot(g - q, s)) * 100, abs(np.dot(g - qt, st)) * 100))
    o = np.array(out); print(name, "demo q to grasp foot, along axis (cm):", np.round(o[:, 0], 1), " true q:", np.round(o[:, 1], 1))
