"""Pictures and videos of one episode, replayed in MuJoCo C.

The replay runs exactly the controls of the C engine (:mod:`screwjax.engines`): the same
initial state (``engines._initial_qpos``), the same open-loop control sequence
(``episode.control_sequence``) applied before each ``mj_step`` of the task's compiled
model. Rollouts simulate the object at its MJCF pose and move the hands by the inverse of
the object's planar pose (``tasks.base.world_to_sim``); for the pictures, a second copy of
the model moves the cameras, lights and table by that same transform, so the image is what
the MJCF camera sees of the object *at its sampled pose* (``frame="world"``, the default).
``frame="sim"`` draws the simulation frame as it is.

Rendering needs an OpenGL backend. On a machine without a display that is OSMesa
(``apt-get install -y libosmesa6``, then ``MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa``) or
EGL on a GPU (``MUJOCO_GL=egl``). Importing this module sets ``MUJOCO_GL=osmesa`` (and
``PYOPENGL_PLATFORM=osmesa``) when ``MUJOCO_GL`` is unset, there is no ``DISPLAY`` and
libOSMesa is installed; importing it never fails for want of a backend. Without a working
backend, the rendering functions raise :class:`RenderUnavailable` saying so.

Videos are written with imageio: ``.mp4`` needs its ffmpeg plugin (``pip install
imageio-ffmpeg``); without it the video is written as a ``.gif`` next to the requested path.
"""
from __future__ import annotations

import ctypes.util
import importlib
import os
import pathlib
import sys
from typing import TYPE_CHECKING, Iterator, NamedTuple

import numpy as np

_NO_DISPLAY = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
# Only where libOSMesa exists: with MUJOCO_GL=osmesa and no library, `import mujoco` itself
# fails (inside PyOpenGL), which would stop scripts that never render (rollout.py's tables).
if ("MUJOCO_GL" not in os.environ and _NO_DISPLAY and sys.platform.startswith("linux")
        and ctypes.util.find_library("OSMesa") is not None):
    os.environ["MUJOCO_GL"] = "osmesa"
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import mujoco  # noqa: E402  (after MUJOCO_GL is chosen: mujoco picks its GL context on import)

if TYPE_CHECKING:  # imported lazily below: screwjax.episode pulls in jax
    from screwjax.episode import Plan

CAMERAS = ("front", "head")
HINT = ("install OSMesa and select it: `apt-get install -y libosmesa6`, then set "
        "MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa (or MUJOCO_GL=egl on a GPU machine)")


class RenderUnavailable(RuntimeError):
    """No OpenGL backend could make an offscreen context."""


class Frame(NamedTuple):
    """One rendered picture of an episode."""

    step: int  # physics steps done before this picture
    time: float  # s
    image: np.ndarray  # (H, W, 3) uint8


def _sync_gl_context() -> None:
    """If ``mujoco`` was imported before ``MUJOCO_GL`` was set, re-pick its GL context."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # older layouts
        return
    want = os.environ.get("MUJOCO_GL", "").lower().strip()
    if getattr(gl_context, "_MUJOCO_GL", want) != want:
        try:
            importlib.reload(gl_context)
        except Exception as e:  # noqa: BLE001 (an invalid MUJOCO_GL value, a missing library)
            raise RenderUnavailable(f"cannot select MUJOCO_GL={want!r}: {e}; {HINT}") from None


def make_renderer(model, width: int = 480, height: int = 360) -> mujoco.Renderer:
    """A ``mujoco.Renderer`` or :class:`RenderUnavailable` with what to install. Close it."""
    _sync_gl_context()
    gl = os.environ.get("MUJOCO_GL", "(unset)")
    if gl == "(unset)" and _NO_DISPLAY and sys.platform.startswith("linux"):
        # MuJoCo would try GLFW, which needs a display: say so instead of GLFW's warnings.
        raise RenderUnavailable(f"no display and no MUJOCO_GL backend (libOSMesa not found); {HINT}")
    if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
        model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
        model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    if not hasattr(mujoco, "Renderer"):
        raise RenderUnavailable(f"this mujoco build has no Renderer; {HINT}")
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as e:  # noqa: BLE001 (GLFW/OSMesa/EGL raise different types)
        raise RenderUnavailable(f"no OpenGL backend for offscreen rendering (MUJOCO_GL={gl}): "
                                f"{type(e).__name__}: {e}; {HINT}") from None


def gl_available() -> tuple[bool, str]:
    """``(True, "")`` if a tiny offscreen render works, else ``(False, why)``."""
    m = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><light pos="0 0 1"/><geom type="sphere" size="0.1"/></worldbody></mujoco>')
    try:
        r = make_renderer(m, 32, 24)
    except RenderUnavailable as e:
        return False, str(e)
    try:
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        r.update_scene(d)
        r.render()
    except Exception as e:  # noqa: BLE001
        return False, f"offscreen render failed: {e}; {HINT}"
    finally:
        r.close()
    return True, ""


# ----- episode replay -----------------------------------------------------------------------

def _as_pose(pose):
    from tasks.base import Pose
    if pose is None:
        return Pose()
    if isinstance(pose, Pose):
        return pose
    if isinstance(pose, dict):
        return Pose(float(pose["x"]), float(pose["y"]), float(pose["yaw"]))
    return Pose(*(float(v) for v in pose))


def _as_action(action):
    from screwjax.screw import ScrewAction
    if isinstance(action, ScrewAction):
        return action
    if isinstance(action, dict):
        return ScrewAction.from_dict(action)
    raise TypeError(f"expected a ScrewAction, a Plan or an action dict, got {type(action).__name__}")


def episode_plan(task, plan_or_action, pose, instance: int = 0) -> Plan:
    """A batch of one :class:`~screwjax.episode.Plan` (fields ``(1, ...)``): for an action
    (world frame) at ``pose``, or the given plan (simulation frame; batched or not)."""
    import jax
    import jax.numpy as jnp
    from screwjax.episode import Plan
    from screwjax.execute import make_plans, validate_action
    if isinstance(plan_or_action, Plan):
        p = jax.tree.map(jnp.asarray, plan_or_action)
        return p if p.left_pre.ndim == 3 else jax.tree.map(lambda x: x[None], p)
    a = _as_action(plan_or_action)
    validate_action(jax.tree.map(np.asarray, a))
    return make_plans(task, a, [_as_pose(pose)], instance)


def replay(task, plan_or_action, pose=None, instance: int = 0) -> Iterator[tuple[int, "mujoco.MjData"]]:
    """Step one episode in MuJoCo C exactly as the C engine does; yields ``(t, data)`` with
    ``t`` physics steps done (0 = initial state, after ``mj_forward``).

    The initial ``qpos`` and the per-step controls (finger targets, mocap poses) come from the
    C engine's own compiled function (``episode.control_sequence`` and
    ``engines._initial_qpos``), so the replay's physics is the engine's."""
    from screwjax.execute import _task_engine
    plan = episode_plan(task, plan_or_action, pose, instance)
    eng = _task_engine(task, instance, "c")
    m = eng.m
    qpos, ctrl = (np.asarray(x, np.float64)[0] for x in eng._controls(plan))
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    d.time = 0.0
    mujoco.mj_setState(m, d, ctrl[0], eng.spec)
    mujoco.mj_forward(eng.model_at(0), d)
    yield 0, d
    for t in range(task.timing.nstep):
        mujoco.mj_setState(m, d, ctrl[t], eng.spec)
        mujoco.mj_step(eng.model_at(t), d)
        yield t + 1, d


def replay_trace(task, plan_or_action, pose=None, instance: int = 0) -> np.ndarray:
    """``(R, nsensordata)`` sensordata every ``timing.record_every`` steps (as the engines record)."""
    re = task.timing.record_every
    return np.stack([d.sensordata.copy() for t, d in replay(task, plan_or_action, pose, instance)
                     if t > 0 and t % re == 0])


SIM_OBJECT_POS = (0.45, 0.0, 0.0)  # screwjax.episode.SIM_OBJECT_POS (not imported: keeps jax out of import)


def _render_model(task, pose, instance: int, frame: str):
    """A copy of the task's model whose cameras, lights and table follow the object's pose."""
    from tasks.base import world_to_sim
    m = mujoco.MjModel.from_xml_string(task.xml(instance))
    if frame == "sim":
        return m
    if frame != "world":
        raise ValueError(f"frame must be 'world' or 'sim', got {frame!r}")
    X = world_to_sim(_as_pose(pose))
    R, p = X[:3, :3], X[:3, 3]
    q = np.zeros(4)

    def rot(quat):
        M = np.zeros(9)
        mujoco.mju_quat2Mat(M, quat)
        mujoco.mju_mat2Quat(q, (R @ M.reshape(3, 3)).ravel())
        return q.copy()

    for i in range(m.ncam):
        if m.cam_bodyid[i] == 0:
            m.cam_pos[i] = R @ m.cam_pos[i] + p
            m.cam_quat[i] = rot(m.cam_quat[i])
    for i in range(m.nlight):
        if m.light_bodyid[i] == 0:
            m.light_pos[i] = R @ m.light_pos[i] + p
            m.light_dir[i] = R @ m.light_dir[i]
    for i in range(m.ngeom):
        if m.geom_bodyid[i] == 0:
            m.geom_pos[i] = R @ m.geom_pos[i] + p
            m.geom_quat[i] = rot(m.geom_quat[i])
    return m


def render_frames(task, plan_or_action, pose=None, instance: int = 0, camera: str = "front",
                  width: int = 480, height: int = 360, every: int = 5, steps=None,
                  frame: str = "world", shadows: bool = True, center=None) -> list[Frame]:
    """Replay one episode and render a picture every ``every`` physics steps.

    Args:
      task: a :class:`tasks.base.Task`.
      plan_or_action: a world-frame :class:`~screwjax.screw.ScrewAction` (or its dict, as
        ``ScrewAction.to_dict`` / the fine-tuning JSON's ``final_axis``), or an unbatched
        :class:`~screwjax.episode.Plan` (simulation frame).
      pose: the object's :class:`~tasks.base.Pose` (or ``{"x", "y", "yaw"}``); it places the
        action through ``world_to_sim`` and, with ``frame="world"``, the cameras.
      camera: an MJCF camera name (``"front"``, ``"head"``).
      every: render after every ``every`` steps (and the initial state).
      steps: optional explicit step indices to render instead of ``every``.
      frame: ``"world"`` (camera, lights and table follow the object's pose) or ``"sim"``.
      shadows: shadow mapping costs ~0.15 s a frame in software (OSMesa); off for videos.
      center: optional ``(2,)`` array that receives the object's pixel position.
    """
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    pose = _as_pose(pose)
    rm = _render_model(task, pose, instance, frame)
    if mujoco.mj_name2id(rm, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        names = [rm.camera(i).name for i in range(rm.ncam)]
        raise ValueError(f"unknown camera {camera!r}; the scene has: {', '.join(names)}")
    want = None if steps is None else {int(s) for s in steps}
    r = make_renderer(rm, width, height)
    rd = mujoco.MjData(rm)  # kinematics of the render model (its cameras, lights, table)
    out: list[Frame] = []
    try:
        for t, d in replay(task, plan_or_action, pose, instance):
            if (want is None and t % every == 0) or (want is not None and t in want):
                rd.qpos[:], rd.mocap_pos[:], rd.mocap_quat[:] = d.qpos, d.mocap_pos, d.mocap_quat
                rd.time = d.time
                mujoco.mj_kinematics(rm, rd)
                mujoco.mj_comPos(rm, rd)
                mujoco.mj_camlight(rm, rd)
                r.update_scene(rd, camera=camera)
                r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(shadows)
                out.append(Frame(t, float(d.time), r.render().copy()))
        if center is not None:
            cam = mujoco.mj_name2id(rm, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            center[:] = _project(rm, rd, cam, np.asarray(SIM_OBJECT_POS) + [0, 0, 0.1], width, height)
    finally:
        r.close()
    return out


def _project(m, d, cam: int, point, width: int, height: int) -> np.ndarray:
    """Pixel ``(col, row)`` of a point (simulation frame) in camera ``cam``'s image."""
    R = d.cam_xmat[cam].reshape(3, 3)
    pc = R.T @ (np.asarray(point, float) - d.cam_xpos[cam])
    f = 0.5 * height / np.tan(np.radians(m.cam_fovy[cam]) / 2)
    return np.array([width / 2 + f * pc[0] / -pc[2], height / 2 - f * pc[1] / -pc[2]])


def write_video(images, path, fps: int = 30) -> pathlib.Path:
    """Write ``(H, W, 3)`` uint8 images as ``.mp4`` (imageio-ffmpeg) or ``.gif``.

    Returns the path written: the requested one, or the same name with ``.gif`` when the
    requested ``.mp4`` cannot be written for lack of an ffmpeg plugin.
    """
    import imageio.v2 as imageio
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images = [np.asarray(im) for im in images]
    if path.suffix.lower() == ".gif":
        return _write_gif(images, path, fps)
    try:
        with imageio.get_writer(path, fps=fps, macro_block_size=1) as w:
            for im in images:
                w.append_data(im)
        return path
    except Exception as e:  # noqa: BLE001 (no ffmpeg backend: ImportError/ValueError/RuntimeError)
        if path.exists():
            path.unlink()
        gif = path.with_suffix(".gif")
        print(f"note: cannot write {path.suffix} ({type(e).__name__}; `pip install imageio-ffmpeg` "
              f"for mp4), writing {gif} instead", file=sys.stderr)
        return _write_gif(images, gif, fps)


def _write_gif(images, path: pathlib.Path, fps: int) -> pathlib.Path:
    import imageio.v2 as imageio
    imageio.mimsave(path, images, duration=1.0 / fps, loop=0)
    return path


def render_action_video(task, action_dict, pose_dict, path, instance: int = 0, camera: str = "front",
                        width: int = 320, height: int = 240, every: int = 5, fps: int = 25,
                        shadows: bool = False) -> pathlib.Path:
    """Render one episode of a screw action (dict or ScrewAction, world frame) at an object
    pose (dict ``{"x", "y", "yaw"}`` or Pose) to ``path`` (.mp4, or .gif; see
    :func:`write_video`). Returns the path written. About 4 s on a CPU with OSMesa at the
    defaults (no shadows, 320x240, a frame every 5 steps)."""
    frames = render_frames(task, action_dict, pose_dict, instance=instance, camera=camera,
                           width=width, height=height, every=every, shadows=shadows)
    return write_video([f.image for f in frames], path, fps=fps)


def render_still(task, pose=None, path=None, instance: int = 0, action=None, camera: str = "front",
                 width: int = 480, height: int = 360, fraction: float = 0.5, frame: str = "world",
                 zoom: float = 1.0) -> np.ndarray:
    """One picture of an episode: ``fraction`` of the way through its manipulation phase
    (0 = grasp closed, 1 = last waypoint), with ``action`` (default: the true action at
    ``pose``). ``zoom > 1`` renders ``zoom`` times larger and crops ``width x height``
    around the object (the same camera's view, magnified). Writes a PNG to ``path`` if
    given; returns the ``(H, W, 3)`` image."""
    pose = _as_pose(pose)
    if action is None:
        action = task.true_action(pose, instance)
    if zoom < 1:
        raise ValueError(f"zoom must be >= 1, got {zoom}")
    tm = task.timing
    step = int(round(tm.manip_start + np.clip(fraction, 0.0, 1.0) * tm.settle * tm.waypoints))
    W, H = int(round(width * zoom)), int(round(height * zoom))
    c = np.zeros(2)
    fr = render_frames(task, action, pose, instance=instance, camera=camera, width=W, height=H,
                       steps=[step], frame=frame, center=c)
    img = fr[0].image
    if (W, H) != (width, height):
        x0 = int(np.clip(round(c[0] - width / 2), 0, W - width))
        y0 = int(np.clip(round(c[1] - height / 2), 0, H - height))
        img = np.ascontiguousarray(img[y0:y0 + height, x0:x0 + width])
    if path is not None:
        import imageio.v2 as imageio
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        imageio.imwrite(path, img)
    return img
