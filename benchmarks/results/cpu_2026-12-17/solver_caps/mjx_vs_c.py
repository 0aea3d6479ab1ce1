# Session 17 (2-core CPU): the bottle's true axis and tilts of 2, 4, 6, 9 deg (seed-0 pose), both engines,
# with the scene's caps 4,8 and the what-if 4,4. Run from the repository root: python THIS open_bottle
import sys, numpy as np, jax
sys.path.insert(0, "tests")
from test_execute import stack
from tasks import get_task
from screwjax.execute import execute
from screwjax.screw import perturb_axis
import jax.numpy as jnp
from screwjax.screw import ScrewAction
task0 = get_task(sys.argv[1])
rng = np.random.default_rng(0)
pose = task0.sample_pose(rng); t = task0.true_action(pose)
axes = [(t.s_hat, t.q)] + [perturb_axis(t.s_hat, t.q, d, 0.0, rng) for d in (2, 4, 6, 9)]
act = ScrewAction(kind=t.kind, s_hat=jnp.asarray(np.stack([np.asarray(a[0]) for a in axes]), jnp.float32),
                  q=jnp.asarray(np.stack([np.asarray(a[1]) for a in axes]), jnp.float32), g_l=t.g_l, g_r=t.g_r)
for caps in ((4, 8), (4, 4)):
    task = task0.with_solver(caps)
    for be in ("c", "mjx"):
        sig = jax.tree.map(np.asarray, execute(task, act, [pose] * len(axes), backend=be))
        print(caps, be, "success", sig.success.astype(int), "failure", sig.failure, "waypoints", sig.waypoints, "wrench", np.round(sig.mean_wrench, 2) if hasattr(sig, "mean_wrench") else "", flush=True)
