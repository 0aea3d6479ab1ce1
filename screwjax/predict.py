"""Screw actions from the trained PointNet: camera cloud at a pose -> ScrewAction (world frame).

``predict_action(checkpoint_dir, task, pose, instance)`` is what ``scripts/finetune.py
--init model`` calls: the simulated head camera (:mod:`screwjax.camera`) observes the object
at ``pose``, the regression net (``checkpoint_dir/regression`` from ``scripts/train.py``,
or a regression checkpoint folder itself) predicts the axis ``(s_hat, q)`` in the world
frame, and the action gets ``kind = task.kind``.

Grasp points: by default (``grasps="true"``) the task's pre-defined grasp points, as
``--init demo`` does, so that CEM compares axis sources only. ``grasps="model"`` uses the
segmentation net (``checkpoint_dir/segmentation``): the mean of the points predicted left /
right. Those are surface points of the visible contact regions, not pinch points inside
the object (a bottle's side grasp pinches its axis), so they are reported rather than
executed by default; a class with no predicted point falls back to the true grasp point.
"""
from __future__ import annotations

import functools
import os
from typing import Optional

import jax
import jax.numpy as jnp
import numpy as np

from screwjax import augment as aug
from screwjax import learn
from screwjax.camera import CameraConfig, get_camera
from screwjax.screw import ScrewAction
from tasks.base import Pose, Task


# Yaw turns each prediction is averaged over (learn.Predictor.axes). Measured in
# docs/pointnet.md ("Test-time augmentation"): 8 turns cut the CPU-size M1's error on the
# training bottle from 7.5 to 3.5 deg (four seeds); 16 turns were within 0.8 deg of 8.
DEFAULT_TTA = 8


def resolve_tta(tta: Optional[int], predictor: Optional[learn.Predictor] = None) -> int:
    """``tta``, or when it is ``None`` (a script flag left unset) :data:`DEFAULT_TTA`, or 1 for
    a ``predictor`` trained without full-circle yaw augmentation (which refuses turns)."""
    if tta is not None:
        return int(tta)
    return DEFAULT_TTA if predictor is None or predictor.full_circle else 1


def has_checkpoint(d: str) -> bool:
    """Whether folder ``d`` holds numbered checkpoint step folders (an orbax checkpoint root)."""
    return os.path.isdir(d) and any(x.isdigit() for x in os.listdir(d))


# What a checkpoint flag takes, for the messages of :func:`checkpoint_problem`.
CHECKPOINT_HINT = ("give a scripts/train.py --out folder (holding regression/, optionally segmentation/) "
                   "or a regression checkpoint folder itself")


def net_dir(checkpoint: str, net: str = "regression") -> str:
    """The folder of ``net``'s checkpoint under ``checkpoint``: ``checkpoint/net`` (a train.py
    ``--out`` folder), or for the regression net ``checkpoint`` itself when it has no
    ``regression/`` (a regression checkpoint folder given directly)."""
    sub = os.path.join(str(checkpoint), net)
    return sub if os.path.isdir(sub) or net != "regression" else str(checkpoint)


def checkpoint_problem(checkpoint, net: str = "regression") -> Optional[str]:
    """What is wrong with ``checkpoint`` as the source of a ``net`` (``"regression"`` or
    ``"segmentation"``) PointNet, or ``None`` when it looks loadable.

    Cheap, for scripts to call while checking their arguments: no network is built and nothing
    compiles; only the latest step's JSON metadata is read (orbax). It catches a missing path, a
    plain file, a folder without numbered step folders, a step folder that is not a screwjax
    checkpoint (no metadata, another format, no saved weights), and a checkpoint of another
    kind of net (e.g. a train.py output's ``segmentation/`` given where the regression net is
    needed).
    """
    path = str(checkpoint)
    if not os.path.exists(path):
        return f"no checkpoint at {path} (no such file or folder); {CHECKPOINT_HINT}"
    if not os.path.isdir(path):
        return f"no checkpoint at {path}: it is a file, not a checkpoint folder; {CHECKPOINT_HINT}"
    d = net_dir(path, net)
    steps = sorted(int(x) for x in os.listdir(d) if x.isdigit()) if os.path.isdir(d) else []
    if not steps:
        return f"no {net} checkpoint in {d} (no numbered step folder); {CHECKPOINT_HINT}"
    try:
        meta = learn.read_meta(d)
    except Exception as e:  # orbax raises KeyError, FileNotFoundError, ... for a folder that is not its own
        detail = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        return (f"no readable checkpoint in {d}: its latest step folder ({steps[-1]}) is not a screwjax "
                f"checkpoint ({detail}); {CHECKPOINT_HINT}")
    step = meta.get("step", steps[-1])
    kind = (meta.get("model_config") or {}).get("kind")
    if kind != net:
        hint = ""
        if os.path.basename(os.path.normpath(d)) in ("segmentation", "classification", "regression"):
            parent = os.path.dirname(os.path.abspath(d))
            if has_checkpoint(os.path.join(parent, net)):
                hint = f"; give the train.py --out folder {parent} (its {net}/ is used)"
        return f"{d} holds a {kind} net, not the {net} net this needs{hint or '; ' + CHECKPOINT_HINT}"
    if not os.path.isdir(os.path.join(d, str(step), "state")):
        return f"no usable checkpoint in {d}: step {step} has metadata but no saved weights (state/); {CHECKPOINT_HINT}"
    return None


@functools.lru_cache(maxsize=16)
def load(checkpoint_dir: str, net: str = "regression") -> tuple[learn.Predictor, CameraConfig, int, dict]:
    """``(Predictor, CameraConfig of its training camera, points, meta)`` of ``checkpoint_dir/net`` (cached per path).

    Raises ``ValueError`` (the message of :func:`checkpoint_problem`) if there is no such checkpoint.
    """
    problem = checkpoint_problem(checkpoint_dir, net)
    if problem:
        raise ValueError(problem)
    d = net_dir(checkpoint_dir, net)
    meta = learn.read_meta(d)
    tr, st = learn.load_trained(d)
    cam = (meta.get("source") or {}).get("camera")
    cfg = CameraConfig(**cam) if cam else CameraConfig()
    return learn.Predictor(tr, st), cfg, tr.cfg.points, meta


def predict_axis(checkpoint_dir, task: Task, poses, instance: int = 0, seed: int = 0,
                 tta: Optional[int] = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Predicted axes for a list of poses: ``(s_hat (B, 3), q (B, 3), clouds (B, n, 3))``, world.

    ``tta``: yaw turns of each cloud the prediction is averaged over
    (:meth:`screwjax.learn.Predictor.axes`; ``None``: :data:`DEFAULT_TTA`, 1: none)."""
    pred, cfg, points, _ = load(os.path.abspath(str(checkpoint_dir)))
    obs = get_camera(task, instance, cfg).capture(list(poses), seed=seed, grasps=False)
    key = jax.random.PRNGKey(seed)
    clouds = jnp.stack([aug.resample_cloud(jax.random.fold_in(key, i), c, n=points)
                        for i, c in enumerate(obs.points)])
    s, q = pred.axes(clouds, tta=resolve_tta(tta, pred))
    return np.asarray(s), np.asarray(q), np.asarray(clouds)


def predict_action(checkpoint_dir, task: Task, pose: Pose, instance: int = 0, grasps: str = "true",
                   seed: int = 0, tta: Optional[int] = None) -> ScrewAction:
    """The model's screw action for the object ``instance`` at ``pose`` (world frame).

    ``grasps``: ``"true"`` (the task's grasp points) or ``"model"`` (segmentation net).
    ``tta``: yaw turns the axis is averaged over (``None``: :data:`DEFAULT_TTA`; 1: none).
    """
    if grasps not in ("true", "model"):
        raise ValueError(f"grasps must be 'true' or 'model', got {grasps!r}")
    s, q, clouds = predict_axis(checkpoint_dir, task, [pose], instance, seed, tta)
    true = task.true_action(pose, instance)
    g_l, g_r = np.asarray(true.g_l), np.asarray(true.g_r)
    if grasps == "model":
        seg, _, _, _ = load(os.path.abspath(str(checkpoint_dir)), "segmentation")
        _, gl, vl, gr, vr = (np.asarray(x)[0] for x in seg.contacts(clouds))
        g_l = gl if vl else g_l
        g_r = gr if vr else g_r
    return ScrewAction(g_l=jnp.asarray(g_l, jnp.float32), g_r=jnp.asarray(g_r, jnp.float32),
                       s_hat=jnp.asarray(s[0], jnp.float32), q=jnp.asarray(q[0], jnp.float32),
                       kind=task.kind)
