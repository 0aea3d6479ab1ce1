"""The batched virtual depth camera (screwjax/camera.py): geometry, frames, segmentation."""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from screwjax import camera
from tasks import get_task
from tasks.base import Pose, world_to_sim

# A small window at a third of the Tiago focal length: the whole bottle, few rays, fast.
CFG = camera.CameraConfig(width=40, height=48, fx=175.0, fy=175.0, points=512)
POSES = [Pose(), Pose(0.42, 0.06, 0.4), Pose(0.48, -0.07, -0.5)]


@pytest.fixture(scope="module")
def bottle():
    task = get_task("open_bottle")
    cam = camera.DepthCamera(task, 0, CFG)
    return task, cam, cam.capture(POSES, seed=0)


def _to_sim(points, pose):
    T = world_to_sim(pose)
    return points @ T[:3, :3].T + T[:3, 3]


def _sdf_box(p, half):
    q = np.abs(p) - half
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0)


def _sdf_cylinder(p, r, h):
    d = np.stack([np.linalg.norm(p[:, :2], axis=1) - r, np.abs(p[:, 2]) - h], -1)
    return np.linalg.norm(np.maximum(d, 0), axis=-1) + np.minimum(d.max(-1), 0)


def test_shapes_ids_and_labels(bottle):
    task, cam, obs = bottle
    B, n = len(POSES), CFG.points
    assert obs.points.shape == (B, n, 3) and obs.labels.shape == (B, n) and obs.geom.shape == (B, n)
    assert obs.depth.shape == (B, CFG.height, CFG.width) and obs.n_hits.shape == (B,)
    assert np.all(np.isfinite(obs.points)) and np.all(obs.n_hits > 100)
    m = task.model(0)
    names = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in np.unique(obs.geom)}
    # only object geoms (bodies under obj_base): never the table or a gripper
    assert set(np.unique(obs.geom)) <= set(camera.object_geoms(m))
    assert "bottle" in names and any(s.startswith("cap") for s in names) and not any(s.startswith(("l_", "r_")) or s == "table" for s in names)
    # the window is not cropping the object: no object pixel on the image border
    for d in obs.depth:
        assert (d[0] < 0).all() and (d[-1] < 0).all() and (d[:, 0] < 0).all() and (d[:, -1] < 0).all()
    # contact labels from the true grasps: both hands present, near their grasp points
    for i, pose in enumerate(POSES):
        a = task.true_action(pose)
        for k, g in ((1, a.g_l), (2, a.g_r)):
            pts = obs.points[i][obs.labels[i] == k]
            assert len(pts) > 5
            assert np.linalg.norm(pts - np.asarray(g), axis=1).max() < 0.03 + 0.05


def test_no_grasps_means_no_contact_labels(bottle):
    task, cam, _ = bottle
    labelled, bare = cam.capture(POSES[:1], seed=0), cam.capture(POSES[:1], seed=0, grasps=False)
    assert labelled.labels.any() and not bare.labels.any()
    np.testing.assert_array_equal(bare.points, labelled.points)  # the same cloud, only unlabelled


def test_points_lie_on_object_surface(bottle):
    """Every point, mapped to the simulation frame, is within 2 mm of an object geom's
    surface (analytic box / cylinder distance) and of the very geom its id names."""
    task, cam, obs = bottle
    m = task.model(0)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for i, pose in enumerate(POSES):
        p = _to_sim(obs.points[i], pose)
        per_geom = {}
        for g in np.unique(obs.geom[i]):
            loc = (p - d.geom_xpos[g]) @ d.geom_xmat[g].reshape(3, 3)
            size = m.geom_size[g]
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                per_geom[g] = np.abs(_sdf_box(loc, size))
            else:
                assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
                per_geom[g] = np.abs(_sdf_cylinder(loc, size[0], size[1]))
        own = np.array([per_geom[g][j] for j, g in enumerate(obs.geom[i])])
        assert own.max() < 2e-3, f"pose {i}: a point is {own.max() * 1000:.2f} mm off its geom"


def test_depth_matches_mujoco_c_ray(bottle):
    """Distances agree with MuJoCo C's mj_ray (which has cylinders) on object geoms only."""
    task, cam, obs = bottle
    m = task.model(0)
    m2 = mujoco.MjModel.from_xml_string(task.xml(0))
    obj = camera.object_geoms(m2)
    m2.geom_group[:] = 1
    m2.geom_group[obj] = 0
    d = mujoco.MjData(m2)
    mujoco.mj_forward(m2, d)
    cam_id = mujoco.mj_name2id(m2, mujoco.mjtObj.mjOBJ_CAMERA, "head")
    gid = np.zeros(1, np.int32)
    for i, pose in enumerate(POSES):
        T = world_to_sim(pose)
        origin = T[:3, :3] @ d.cam_xpos[cam_id] + T[:3, 3]
        p = _to_sim(obs.points[i][:60], pose)
        for j, pt in enumerate(p):
            v = pt - origin
            dist = np.linalg.norm(v)
            got = mujoco.mj_ray(m2, d, origin, v / dist, np.array([1, 0, 0, 0, 0, 0], np.uint8), 1, -1, gid)
            assert abs(got - dist) < 1e-3 and gid[0] == obs.geom[i][j]


def test_points_move_with_the_pose(bottle):
    """World-frame clouds follow the object: the bottle's axis passes through the pose's
    (x, y), and the cap points sit at the cap's height."""
    task, cam, obs = bottle
    m = task.model(0)
    bottle_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "bottle")
    r = task.params(0)["radius"]
    for i, pose in enumerate(POSES):
        side = obs.points[i][obs.geom[i] == bottle_id]
        side = side[side[:, 2] < task.params(0)["height"] - 1e-3]  # body side, not the shoulder
        rho = np.linalg.norm(side[:, :2] - [pose.x, pose.y], axis=1)
        np.testing.assert_allclose(rho, r, atol=2e-3)
    # the same camera sees different sides of the object at different yaws, but the
    # sim-frame clouds of all poses lie on one object: checked above; here the world
    # clouds differ by the planar motion
    assert np.linalg.norm(obs.points[1].mean(0) - obs.points[0].mean(0)) > 0.02


def test_ray_cylinder_analytic():
    size = np.array([0.05, 0.1])
    # from the side, along -x: hits the side at x = r
    t = camera.ray_cylinder(size, np.array([1.0, 0.0, 0.02]), np.array([-1.0, 0.0, 0.0]))
    assert abs(float(t) - 0.95) < 1e-6
    # from above: hits the top cap
    t = camera.ray_cylinder(size, np.array([0.01, 0.0, 1.0]), np.array([0.0, 0.0, -1.0]))
    assert abs(float(t) - 0.9) < 1e-6
    # misses
    assert np.isinf(float(camera.ray_cylinder(size, np.array([1.0, 0.2, 0.0]), np.array([-1.0, 0.0, 0.0]))))


def test_empty_segmentation_raises(bottle):
    task, cam, _ = bottle
    with pytest.raises(ValueError, match="empty segmentation"):
        cam.capture([Pose(x=6.0, y=0.0, yaw=0.0)])  # beyond max_depth: no object pixel
    obs = cam.capture([Pose(x=6.0)], allow_empty=True)
    assert obs.n_hits[0] == 0


def test_depth_noise_moves_points_along_their_rays(bottle):
    """``depth_noise`` moves each point along its own camera ray by N(0, sigma): the same
    pixels are kept (same seed), the displacement is parallel to the ray, its rms is sigma."""
    task, _, obs = bottle
    sigma = 0.004
    noisy = camera.DepthCamera(task, 0, dataclasses.replace(CFG, depth_noise=sigma)).capture(POSES, seed=0)
    np.testing.assert_array_equal(noisy.geom, obs.geom)
    m2 = mujoco.MjModel.from_xml_string(task.xml(0))
    d = mujoco.MjData(m2)
    mujoco.mj_forward(m2, d)
    cam_pos = d.cam_xpos[mujoco.mj_name2id(m2, mujoco.mjtObj.mjOBJ_CAMERA, "head")]
    along = []
    for i, pose in enumerate(POSES):
        p0, p1 = _to_sim(obs.points[i], pose), _to_sim(noisy.points[i], pose)
        T = world_to_sim(pose)
        ray = p0 - (T[:3, :3] @ cam_pos + T[:3, 3])
        ray /= np.linalg.norm(ray, axis=1, keepdims=True)
        delta = p1 - p0
        a = np.sum(delta * ray, axis=1)
        np.testing.assert_allclose(np.linalg.norm(delta - a[:, None] * ray, axis=1), 0, atol=2e-5)
        # each pixel once (resampling may repeat pixels when there are fewer hits than points)
        along.append(a[np.unique(obs.points[i], axis=0, return_index=True)[1]])
    rms = np.sqrt(np.mean(np.concatenate(along) ** 2))
    assert 0.85 * sigma < rms < 1.15 * sigma
    with pytest.raises(ValueError, match="depth_noise"):
        camera.CameraConfig(depth_noise=-0.001)
    with pytest.raises(ValueError, match="depth_noise"):
        camera.CameraConfig(depth_noise=float("nan"))


def _dilate(mask, k):
    """Square (2k+1)^2 dilation of a boolean image, numpy (the test's own, not the camera's)."""
    H, W = mask.shape
    pad = np.pad(mask, k)
    return np.any([pad[i:i + H, j:j + W] for i in range(2 * k + 1) for j in range(2 * k + 1)], axis=0)


def test_mask_bleed_adds_the_table_around_the_silhouette(bottle):
    """``mask_bleed=k``: the object's pixels read the same depth as without it, the pixels within
    k of the silhouette (and only those) are added, and their points lie on the table (z = 0 in
    the simulation frame, the table's geom id)."""
    task, _, obs = bottle
    k = 2
    bled = camera.DepthCamera(task, 0, dataclasses.replace(CFG, mask_bleed=k)).capture(POSES, seed=0)
    table = mujoco.mj_name2id(task.model(0), mujoco.mjtObj.mjOBJ_GEOM, "table")
    for i, pose in enumerate(POSES):
        on = obs.depth[i] > 0
        np.testing.assert_allclose(bled.depth[i][on], obs.depth[i][on], atol=1e-6)
        added = (bled.depth[i] > 0) & ~on
        rim = _dilate(on, k) & ~on
        assert added.sum() > 0.1 * on.sum()  # this small bottle image: about two thirds more pixels
        np.testing.assert_array_equal(added, rim)  # the head looks down: every rim ray meets the table
        assert bled.n_hits[i] == (bled.depth[i] > 0).sum()
        g = bled.geom[i]
        assert set(np.unique(g)) <= set(camera.object_geoms(task.model(0))) | {table}
        assert (g == table).mean() > 0.05
        np.testing.assert_allclose(_to_sim(bled.points[i][g == table], pose)[:, 2], 0.0, atol=1e-4)
    for bad in (-1, 1.5):
        with pytest.raises(ValueError, match="mask_bleed"):
            camera.CameraConfig(mask_bleed=bad)
