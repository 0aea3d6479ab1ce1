"""A batched virtual depth camera: the object's partial point cloud, segmented by geom id.

The robot's head camera (the MJCF camera ``head``: its position; a pan-tilt head aims it at
the object) casts one ray per pixel with :func:`mujoco.mjx.ray`, ``vmap``-ed over pixels and
over scenes (object poses), in one jit-compiled call. Intrinsics are the paper's Tiago head
camera (fx 524.0, fy 524.5 pixels at 640x480); by default only a ``160 x 160`` pixel window
around the aim point is cast (a crop of the full image at full pixel density: ~2,000-3,000
object points for a bottle at 1.2 m, instead of ~100 for a whole image at 96x72), which keeps
the CPU fast. See :class:`CameraConfig`.

Frames. Rollouts keep the object at its MJCF pose ``Pose()`` and move the hands
(:func:`tasks.base.world_to_sim`); the camera does the same: for an object at ``pose`` the
camera is moved into the simulation frame by ``world_to_sim(pose)``, rays are cast at the
object at its default pose, and the hit points are mapped back with
``inv(world_to_sim(pose))``. This is exact (table and gravity are invariant under planar
motions), so every pose of one instance shares one compiled camera. Returned points are in
the world frame of the sampled pose, metres.

Segmentation. Only geoms of bodies under ``obj_base`` are seen: every other body (the world
body with the table, both grippers; the hands are not in view before the grasp) is passed to
``mjx.ray``'s ``bodyexclude``, and the returned geom ids are checked against the object's
geoms. Invisible geoms (rgba alpha 0, e.g. a box-shaped contact proxy) are skipped by
``mjx.ray``. MJX 3.17's ``ray`` has no cylinder intersection (plane, sphere, capsule,
ellipsoid, box, mesh only), so cylinders are intersected here (:func:`ray_cylinder`, local
frame, side and caps) and merged with ``mjx.ray``'s hit by nearest distance. A detector's
mask is not exact: ``CameraConfig.mask_bleed`` grows the silhouette by a few pixels, whose rays
then see the table behind or below the object (a second ray pass against the world body only).

Contact labels (training data). The task's true grasp points are pinch points (for a bottle
held from the side, on its axis, inside the object), so distances are measured from their
projection onto the visible surface: the cloud point nearest to ``g_l`` / ``g_r``. Points
within ``grasp_radius`` (3 cm) of that anchor are labelled 1 (left) / 2 (right), the nearer
anchor winning.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING, NamedTuple, Optional, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from tasks.base import Pose, Task, world_to_sim

if TYPE_CHECKING:  # screwjax.learn imports this module
    from screwjax.learn import Example

TIAGO_FX, TIAGO_FY = 524.0, 524.5  # pixels at 640x480 (the authors' head camera)
MAX_SIZE = 4096  # pixels a side: one ray per pixel per scene, so a larger window only exhausts memory


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` (the scripts' ``--camera-size``, e.g. ``"160x160"``) -> ``(W, H)`` pixels.

    Raises ``ValueError`` saying what is accepted (width and height integers ``1..MAX_SIZE``)
    for anything else: ``"0x0"``, ``"-5x5"``, ``"100000x100000"``, ``"abc"``.
    """
    want = f"expected WxH with width and height integers 1..{MAX_SIZE} (e.g. 160x160), got {text!r}"
    parts = str(text).strip().lower().split("x")
    try:
        w, h = (int(v) for v in parts)
    except ValueError:  # not two parts, or not integers
        raise ValueError(want) from None
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise ValueError(want)
    return w, h


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    """Virtual depth camera.

    Attributes:
      width, height: pixels cast (a window centred on the aim point).
      fx, fy: focal lengths in pixels (default: Tiago at 640x480; scale them with the image
        to emulate a lower-resolution sensor, e.g. ``fx = 524 * 96 / 640`` for 96x72).
      camera: MJCF camera whose position is the head (the aim replaces its orientation).
      aim: ``"object"`` (the centre of the object's bounding box, a pan-tilt head) or
        ``"fixed"`` (the MJCF camera's own orientation).
      points: cloud size after resampling (the paper's 2048).
      grasp_radius: m, contact-label radius around the grasp points' surface anchors.
      depth_noise: m, Gaussian noise along each ray (0: exact geometry).
      mask_bleed: pixels; the segmentation mask grown by this many pixels (a square
        neighbourhood) beyond the object's silhouette, as a detector's mask (the paper's MDETR)
        spills over an object's edge: the rim's pixels see what is behind the object (the
        table) and those points join the cloud. 0: the exact silhouette.
      max_depth: m, rays that hit nothing within this range are invalid.
    """

    width: int = 160
    height: int = 160
    fx: float = TIAGO_FX
    fy: float = TIAGO_FY
    camera: str = "head"
    aim: str = "object"
    points: int = 2048
    grasp_radius: float = 0.03
    depth_noise: float = 0.0
    mask_bleed: int = 0
    max_depth: float = 4.0

    def __post_init__(self):
        if not (1 <= self.width <= MAX_SIZE and 1 <= self.height <= MAX_SIZE):
            raise ValueError(f"camera size must be 1..{MAX_SIZE} pixels a side, got {self.width}x{self.height}")
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if self.aim not in ("object", "fixed"):
            raise ValueError(f"aim must be 'object' or 'fixed', got {self.aim!r}")
        if self.points < 1:
            raise ValueError(f"points must be >= 1, got {self.points}")
        if not self.depth_noise >= 0:  # also refuses NaN
            raise ValueError(f"depth_noise must be >= 0 m, got {self.depth_noise}")
        if not isinstance(self.mask_bleed, (int, np.integer)) or self.mask_bleed < 0:
            raise ValueError(f"mask_bleed must be an integer >= 0 (pixels), got {self.mask_bleed!r}")


class Observation(NamedTuple):
    """One batch of camera observations (``B`` scenes), world frame of each scene's pose.

    points (B, n, 3) m; labels (B, n) int32 (0 none, 1 left, 2 right; zeros without
    grasps); geom (B, n) int32 geom id of each point; n_hits (B,) object pixels (with
    ``mask_bleed``, plus the rim's) before resampling (``< n`` means points were repeated); depth (B, H, W) m: the
    range along each pixel's ray, before ``depth_noise`` (-1: no object; with ``mask_bleed``, the rim's pixels read
    the table's).
    """

    points: np.ndarray
    labels: np.ndarray
    geom: np.ndarray
    n_hits: np.ndarray
    depth: np.ndarray


def ray_cylinder(size: jax.Array, pnt: jax.Array, vec: jax.Array) -> jax.Array:
    """Distance along ``vec`` (unit) from ``pnt`` to a cylinder (local frame, axis z,
    ``size = (radius, half_height)``), or ``inf``. Side and both caps; rays starting
    inside return ``inf`` (a camera is outside the objects)."""
    r, h = size[0], size[1]
    inf = jnp.inf
    # side: (p + t v)_xy^2 = r^2
    a = vec[0] ** 2 + vec[1] ** 2
    b = pnt[0] * vec[0] + pnt[1] * vec[1]
    c = pnt[0] ** 2 + pnt[1] ** 2 - r * r
    disc = b * b - a * c
    safe_a = jnp.where(a > 1e-12, a, 1.0)
    t_side = (-b - jnp.sqrt(jnp.maximum(disc, 0.0))) / safe_a
    z_side = pnt[2] + t_side * vec[2]
    ok_side = (a > 1e-12) & (disc >= 0) & (t_side > 0) & (jnp.abs(z_side) <= h)
    t_side = jnp.where(ok_side, t_side, inf)
    # caps: z = +-h
    safe_vz = jnp.where(jnp.abs(vec[2]) > 1e-12, vec[2], 1.0)
    ts = []
    for zc in (h, -h):
        t = (zc - pnt[2]) / safe_vz
        x, y = pnt[0] + t * vec[0], pnt[1] + t * vec[1]
        ok = (jnp.abs(vec[2]) > 1e-12) & (t > 0) & (x * x + y * y <= r * r)
        ts.append(jnp.where(ok, t, inf))
    return jnp.minimum(t_side, jnp.minimum(*ts))


def object_geoms(m) -> np.ndarray:
    """Ids of the geoms of ``obj_base`` and its descendants (bodies under it)."""
    import mujoco
    ob = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "obj_base")
    if ob < 0:
        raise ValueError("the model has no body 'obj_base' (the task object's base)")
    under = np.zeros(m.nbody, bool)
    for b in range(m.nbody):
        x = b
        while x > 0 and x != ob:
            x = m.body_parentid[x]
        under[b] = x == ob
    return np.flatnonzero(under[m.geom_bodyid])


@functools.lru_cache(maxsize=None)
def _scene_fn(cfg: "CameraConfig", exclude: tuple, behind_exclude: tuple, has_cyl: bool):
    """``jit(vmap(scene))`` for cameras of config ``cfg`` whose rays skip the bodies ``exclude``
    (the rim rays of ``mask_bleed``: ``behind_exclude``) and which have cylinder geoms or not;
    ``scene(arrays, key, w2s, g_l, g_r)`` takes the scene's arrays (``DepthCamera._arrays``)."""
    from mujoco import mjx
    W, H, n = cfg.width, cfg.height, cfg.points
    u = (np.arange(W) + 0.5 - W / 2) / cfg.fx
    v = (np.arange(H) + 0.5 - H / 2) / cfg.fy
    uu, vv = np.meshgrid(u, v)
    pix = jnp.asarray(np.stack([uu, vv, np.ones_like(uu)], -1).reshape(-1, 3), jnp.float32)  # (HW, 3)

    def one_ray(a, pnt, vec):
        dist, gid = mjx.ray(a["mx"], a["dx"], pnt, vec, bodyexclude=list(exclude))
        dist = jnp.where(gid >= 0, dist, jnp.inf)
        if has_cyl:
            lp = jnp.einsum("gji,gj->gi", a["cyl_mat"], pnt - a["cyl_pos"])
            lv = jnp.einsum("gji,j->gi", a["cyl_mat"], vec)
            dc = jax.vmap(ray_cylinder)(a["cyl_size"], lp, lv)
            k = jnp.argmin(dc)
            better = dc[k] < dist
            dist = jnp.where(better, dc[k], dist)
            gid = jnp.where(better, a["cyl_ids"][k], gid)
        hit = jnp.isfinite(dist) & (dist <= cfg.max_depth) & (gid >= 0)
        hit = hit & a["obj_mask"][jnp.maximum(gid, 0)]
        return jnp.where(hit, dist, -1.0), jnp.where(hit, gid, -1)

    # The mask's rim sees what is behind the object: only the world body's geoms (the table,
    # ``behind_exclude`` = every other body), since a rim pixel missed every object geom and the
    # hands are out of view.
    def behind_ray(a, pnt, vec):
        dist, gid = mjx.ray(a["mx"], a["dx"], pnt, vec, bodyexclude=list(behind_exclude))
        hit = (gid >= 0) & jnp.isfinite(dist) & (dist <= cfg.max_depth)
        return jnp.where(hit, dist, -1.0), jnp.where(hit, gid, -1)

    def bleed(a, origin, dirs, dist, gid):
        k = int(cfg.mask_bleed)
        on = (dist > 0).reshape(H, W).astype(jnp.float32)
        grown = jax.lax.reduce_window(on, 0.0, jax.lax.max, (2 * k + 1, 2 * k + 1), (1, 1), "SAME")
        rim = (grown > 0).reshape(-1) & (dist <= 0)
        bdist, bgid = jax.vmap(behind_ray, in_axes=(None, None, 0))(a, origin, dirs)
        return jnp.where(rim, bdist, dist), jnp.where(rim, bgid, gid)

    def scene(a, key, w2s, g_l, g_r):
        s2w = jnp.linalg.inv(w2s)
        origin = w2s[:3, :3] @ a["cam_pos"] + w2s[:3, 3]  # camera in the sim frame
        R = _look_rotation(origin, a["target"]) if cfg.aim == "object" else w2s[:3, :3] @ a["fixed_R"]
        dirs = pix @ R.T
        dirs = dirs / jnp.linalg.norm(dirs, axis=-1, keepdims=True)
        dist, gid = jax.vmap(one_ray, in_axes=(None, None, 0))(a, origin, dirs)
        if cfg.mask_bleed:
            dist, gid = bleed(a, origin, dirs, dist, gid)
        k_noise, k_perm = jax.random.split(key)
        valid = dist > 0
        noisy = dist + cfg.depth_noise * jax.random.normal(k_noise, dist.shape)
        pts_sim = origin + noisy[:, None] * dirs
        pts = pts_sim @ s2w[:3, :3].T + s2w[:3, 3]  # world frame of the pose
        n_hits = jnp.sum(valid)
        # valid pixels first, in random order; cycle through them if there are fewer than n
        order = jnp.argsort(jnp.where(valid, 0.0, 2.0) + jax.random.uniform(k_perm, dist.shape))
        idx = order[jnp.arange(n) % jnp.maximum(n_hits, 1)]
        p, g = pts[idx], gid[idx]
        lab = contact_labels(p, g_l, g_r, cfg.grasp_radius)
        return p, lab, g, n_hits, dist.reshape(H, W)

    return jax.jit(jax.vmap(scene, in_axes=(None, 0, 0, 0, 0)))


def _look_rotation(origin, target):
    """Camera rotation (columns: image right, image down, forward) looking at ``target``
    with world z up; ``origin``, ``target`` (3,)."""
    f = target - origin
    f = f / jnp.linalg.norm(f)
    right = jnp.cross(f, jnp.array([0.0, 0.0, 1.0]))
    right = right / jnp.maximum(jnp.linalg.norm(right), 1e-9)
    down = jnp.cross(f, right)
    return jnp.stack([right, down, f], axis=1)


class DepthCamera:
    """Compiled camera for one task instance. ``capture(poses, grasps)`` -> :class:`Observation`.

    Raises ``ValueError`` at construction if the instance has no visible object geom, and
    in :meth:`capture` if a scene's segmentation is empty (object out of view).
    """

    def __init__(self, task: Task, instance: int = 0, cfg: CameraConfig = CameraConfig()):
        import mujoco
        from mujoco import mjx
        self.task, self.instance, self.cfg = task, instance, cfg
        m = task.model(instance)
        self.mj_model = m
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        obj = object_geoms(m)
        visible = obj[m.geom_rgba[obj, 3] > 0]
        if visible.size == 0:
            raise ValueError(f"task {task.name!r} instance {instance}: no visible geom under obj_base "
                             "(all have rgba alpha 0); the camera would see nothing")
        self.object_geom_ids = obj
        obj_bodies = set(int(b) for b in m.geom_bodyid[obj])
        exclude = [b for b in range(m.nbody) if b not in obj_bodies]
        cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, cfg.camera)
        if cam < 0:
            raise ValueError(f"the model has no camera {cfg.camera!r}")
        cam_pos = np.asarray(d.cam_xpos[cam], np.float64)  # world == sim frame at Pose()
        cam_R = np.asarray(d.cam_xmat[cam], np.float64).reshape(3, 3)  # MuJoCo: x right, y up, -z view
        cam_R_cv = cam_R @ np.diag([1.0, -1.0, -1.0])  # -> x right, y down, z forward
        # aim point: centre of the visible object geoms' bounding boxes (sim frame)
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for g in visible:
            R = d.geom_xmat[g].reshape(3, 3)
            c = d.geom_xpos[g] + R @ m.geom_aabb[g, :3]
            half = np.abs(R) @ m.geom_aabb[g, 3:]
            lo, hi = np.minimum(lo, c - half), np.maximum(hi, c + half)
        self.target_sim = (lo + hi) / 2
        mx = mjx.put_model(m)
        if m.nmat == 0:  # mjx.ray indexes mat_rgba even for geoms without a material
            mx = mx.replace(mat_rgba=jnp.ones((1, 4), jnp.float32))
        impl = getattr(mx, "_impl", None)
        if impl is not None and hasattr(impl, "geom_rbound_hfield"):
            # A static (numpy) field that differs between an object's instances would make every
            # instance its own compile; mjx.ray never reads it (height fields only).
            mx = mx.replace(_impl=impl.replace(geom_rbound_hfield=np.zeros_like(impl.geom_rbound_hfield)))
        dx = mjx.put_data(m, d)
        cyl = np.array([g for g in visible if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER], int)
        cyl_pos = jnp.asarray(d.geom_xpos[cyl], jnp.float32) if cyl.size else None
        cyl_mat = jnp.asarray(d.geom_xmat[cyl].reshape(-1, 3, 3), jnp.float32) if cyl.size else None
        cyl_size = jnp.asarray(m.geom_size[cyl, :2], jnp.float32) if cyl.size else None
        obj_mask = np.zeros(m.ngeom, bool)
        obj_mask[visible] = True
        obj_mask = jnp.asarray(obj_mask)
        # Per-scene arrays are arguments of one compiled function shared by every camera of the
        # same structure (an object's instances differ in sizes, not in geoms), so a new instance
        # costs no compile; what decides the program's shape stays static.
        self._arrays = dict(mx=mx, dx=dx, cyl_pos=cyl_pos, cyl_mat=cyl_mat, cyl_size=cyl_size,
                            cyl_ids=jnp.asarray(cyl, jnp.int32), obj_mask=obj_mask,
                            target=jnp.asarray(self.target_sim, jnp.float32),
                            fixed_R=jnp.asarray(cam_R_cv, jnp.float32),
                            cam_pos=jnp.asarray(cam_pos, jnp.float32))
        self._scene = _scene_fn(cfg, tuple(exclude), tuple(range(1, m.nbody)), bool(cyl.size))

    def capture(self, poses: Sequence[Pose], seed: int = 0, grasps: Optional[tuple] = None,
                allow_empty: bool = False) -> Observation:
        """Observe the object at each of ``poses`` (one batched call).

        ``grasps``: ``None`` (the task's true grasp points at each pose), ``False`` (no
        labels) or ``(g_l (B, 3), g_r (B, 3))`` world-frame points. Raises ``ValueError``
        if any scene shows no object pixel (unless ``allow_empty``).
        """
        poses = list(poses)
        if not poses:
            raise ValueError("capture needs at least one pose")
        B = len(poses)
        w2s = jnp.asarray(np.stack([world_to_sim(p) for p in poses]), jnp.float32)
        if grasps is None:
            acts = [self.task.true_action(p, self.instance) for p in poses]
            g_l = np.stack([np.asarray(a.g_l) for a in acts])
            g_r = np.stack([np.asarray(a.g_r) for a in acts])
        elif grasps is False:
            g_l = g_r = np.full((B, 3), 1e6)  # any points will do: the labels are zeroed below
        else:
            g_l, g_r = (np.broadcast_to(np.asarray(g, np.float64), (B, 3)) for g in grasps)
        keys = jax.random.split(jax.random.PRNGKey(seed), B)
        out = self._scene(self._arrays, keys, w2s, jnp.asarray(g_l, jnp.float32), jnp.asarray(g_r, jnp.float32))
        obs = Observation(*(np.asarray(x) for x in out))
        if grasps is False:  # contact_labels marks a patch round the cloud point nearest g, however far g is
            obs = obs._replace(labels=np.zeros_like(obs.labels))
        empty = np.flatnonzero(obs.n_hits == 0)
        if empty.size and not allow_empty:
            bad = ", ".join(f"{poses[i]}" for i in empty[:3])
            raise ValueError(f"empty segmentation: the camera {self.cfg.camera!r} sees no geom of "
                             f"task {self.task.name!r} instance {self.instance} (bodies under obj_base) "
                             f"at {len(empty)} of {B} poses, e.g. {bad}; the object is out of the "
                             f"{self.cfg.width}x{self.cfg.height} window or hidden")
        return obs


def contact_labels(points: jax.Array, g_l: jax.Array, g_r: jax.Array, radius: float) -> jax.Array:
    """Labels ``(n,)``: 1/2 for points within ``radius`` of the surface anchor of ``g_l``/``g_r``
    (the cloud point nearest to the grasp point), the nearer anchor winning; else 0.
    ``points (n, 3)``, ``g_l, g_r (3,)``, same frame (jit-able)."""
    d = []
    for g in (g_l, g_r):
        anchor = points[jnp.argmin(jnp.linalg.norm(points - g, axis=-1))]
        d.append(jnp.linalg.norm(points - anchor, axis=-1))
    d = jnp.stack(d, -1)
    near = jnp.min(d, -1) < radius
    return jnp.where(near, jnp.argmin(d, -1) + 1, 0).astype(jnp.int32)


@functools.lru_cache(maxsize=None)
def get_camera(task: Task, instance: int = 0, cfg: CameraConfig = CameraConfig()) -> DepthCamera:
    """A cached :class:`DepthCamera` (one compile per task, instance and config)."""
    return DepthCamera(task, instance, cfg)


def observe(task: Task, poses: Sequence[Pose] | Pose, instance: int = 0, cfg: CameraConfig = CameraConfig(),
            seed: int = 0, grasps: Optional[tuple] = None) -> Observation:
    """Shortcut: ``get_camera(task, instance, cfg).capture(poses, seed, grasps)``."""
    if isinstance(poses, Pose):
        poses = [poses]
    return get_camera(task, instance, cfg).capture(poses, seed, grasps)


def example(task: Task, pose: Pose, s_hat, q, instance: int = 0, cfg: CameraConfig = CameraConfig(),
            seed: int = 0, grasps: Optional[tuple] = None) -> Example:
    """A :class:`screwjax.learn.Example` (world frame of ``pose``): the cloud at ``pose``,
    contact labels from the grasp points (default: the task's true ones) and the axis."""
    from screwjax.learn import Example
    obs = observe(task, [pose], instance, cfg, seed, grasps)
    if grasps is None:
        a = task.true_action(pose, instance)
        g_l, g_r = np.asarray(a.g_l, np.float32), np.asarray(a.g_r, np.float32)
    elif grasps is False:
        g_l = g_r = None
    else:
        g_l, g_r = (np.asarray(g, np.float32) for g in grasps)
    return Example(obs.points[0], obs.labels[0], np.asarray(s_hat, np.float32), np.asarray(q, np.float32),
                   g_l, g_r)
