import time, sys, numpy as np, jax, mujoco
import tasks
from screwjax.execute import make_plans
from screwjax.engines import CEngine
from tasks import gripper
name = sys.argv[1]; B = int(sys.argv[2])
task = tasks.get_task(name)
rng = np.random.default_rng(0)
poses = [task.sample_pose(rng) for _ in range(B)]
acts = [task.true_action(p) for p in poses]
a = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *acts)
plans = make_plans(task, a, poses)
m = task.model(0)
e = CEngine(m, task.timing, gripper.FINGER_OPEN, nthread=2)
e.rollout(plans)
for rep in range(6):
  for flag in (0, int(mujoco.mjtDisableBit.mjDSBL_SENSOR)):
    m.opt.disableflags = flag
    ts = []
    for _ in range(3):
        t0 = time.time(); e.rollout(plans); ts.append(time.time() - t0)
    print("sensors", "off" if flag else "on ", "min %.3f s" % min(ts), ["%.3f" % x for x in ts], flush=True)
