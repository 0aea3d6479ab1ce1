"""The batch that session 46's C probes roll out (``stir_pairs/``, ``c_split_work/``): ``B`` poses of a
task sampled with seed 0, each with its true action perturbed by about 3 deg a direction component
(normal, 0.05) and 1 cm of axis position a component (normal, 0.01 m), as plans."""
import numpy as np
import jax.numpy as jnp
from screwjax.execute import make_plans
from screwjax.screw import ScrewAction


def perturbed_true_plans(t, B: int):
    rng = np.random.default_rng(0)
    poses = [t.sample_pose(rng) for _ in range(B)]
    acts = [t.true_action(p) for p in poses]
    s = jnp.stack([a.s_hat for a in acts]) + 0.05 * rng.normal(size=(B, 3))
    A = ScrewAction(g_l=jnp.stack([a.g_l for a in acts]), g_r=jnp.stack([a.g_r for a in acts]),
                    s_hat=s / jnp.linalg.norm(s, axis=1, keepdims=True),
                    q=jnp.stack([a.q for a in acts]) + 0.01 * rng.normal(size=(B, 3)), kind=acts[0].kind)
    return make_plans(t, A, poses)
