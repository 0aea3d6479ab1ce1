"""RGB-D human video -> screw action (paper section IV-A), backend independent.

:func:`extract_demo` chains :mod:`recording` (load + validate), a
:class:`~screwjax.video.tracking.HandDetector` (MediaPipe by default),
:func:`~screwjax.video.tracking.assign_hands`, :mod:`lifting` (3D wrist poses in the
robot base frame, outliers dropped / short gaps interpolated, all reported),
:mod:`contact` (grasp points and object cloud) and ``screwjax.extract.fit_screw``
(screw axis of the right hand relative to the left). Everything returned is in the
robot base frame, metres.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from screwjax.video import contact as C
from screwjax.video import lifting as L
from screwjax.video.recording import Recording, load_recording
from screwjax.video.tracking import HandAssignment, HandDetector, assign_hands

N_CLOUD = 2048
MIN_FRAMES = 3  # frames with both hands needed to fit a screw
NOISE_FLOOR_M, NOISE_FLOOR_RAD = 2e-3, float(np.radians(1.0))  # same floors as fit_screw's own estimate
PLANE_SAMPLES = 30000  # RANSAC runs on a random subset of the depth points (speed)
# Which hand's frame the relative motion is fitted in: "still" = the hand that moves least
# in the base frame (reference_hand), "left" = always the left one (the paper's convention).
REFERENCE = "still"
# How the fitted axis goes to the base frame: "mean" = through every used frame of the
# reference hand (axis_to_base), "first" = through its first used frame only.
AXIS_TO_BASE = "mean"
HAND_SCALE_M = 0.10  # size of a hand: turns a rotation spread into a point displacement
# How the reference hand's pose enters the relative motion: "fixed" = it holds the object
# still in the base frame, so its mean pose over the used frames stands for every frame
# (fixed_reference); "tracked" = its per-frame pose (the paper's inv(T_left_k) @ T_right_k).
REFERENCE_POSE = "fixed"
# The object prior (axis_onto_object): a revolute joint's axis belongs to the object, so an
# axis that misses the space the object may occupy is moved, parallel to itself, the least
# distance that makes it touch the object's visible surface. False: keep the fitted axis.
OBJECT_PRIOR = True
SILHOUETTE_CELL_PX = 8  # the object's silhouette and z-buffer are kept on cells this size
FRONT_MARGIN_M = 0.01  # an axis point this little in front of the visible surface still meets it
NEAR_POINTS = 10  # the axis is moved to its NEAR_POINTS-th nearest cloud point (robust to strays)


def hand_motion(P: np.ndarray) -> float:
    """How much a hand moves in the base frame over poses ``P (N, 4, 4)``: rms distance of
    its wrist from the mean position plus ``HAND_SCALE_M`` times the rms angle (rad) of its
    orientation from the chordal mean (a point on the hand ``HAND_SCALE_M`` from the wrist)."""
    p = P[:, :3, 3]
    dp = float(np.sqrt(np.mean(np.sum((p - p.mean(0)) ** 2, 1))))
    Rm = L.mean_rotation(P[:, :3, :3])
    ang = [np.arccos(np.clip((np.trace(Rm.T @ R) - 1) / 2, -1.0, 1.0)) for R in P[:, :3, :3]]
    return dp + HAND_SCALE_M * float(np.sqrt(np.mean(np.square(ang))))


def reference_hand(left: np.ndarray, right: np.ndarray) -> str:
    """The hand that moves least in the base frame (ties: ``"left"``, the paper's choice)."""
    return "right" if hand_motion(right) < hand_motion(left) else "left"


def fixed_reference(P: np.ndarray) -> np.ndarray:
    """The reference hand modelled as still in the base frame: its mean pose over the
    frames ``P (N, 4, 4)`` (chordal mean rotation, mean position), repeated ``N`` times.

    Why: the relative motion ``inv(T_ref_k) @ T_act_k`` puts the acting wrist's position in
    the reference hand's frame, so every per-frame orientation error of the reference hand
    (3-4 deg on the shared recordings) moves it by that angle times the distance between the
    hands (20-35 cm). Measured by ``tracker_noise`` on the raw poses of the shared recordings:
    10.6 / 15.7 / 5.3 / 9.1 mm position noise of the relative motion (bottle / laptop / roll /
    stir) against 2.1 / 2.6 / 2.4 / 4.7 mm for the acting wrist alone in the base frame.
    Modelling the reference hand's motion as a line or parabola in time instead of a constant
    was worse on all four recordings (docs/video.md), so what it measures is mostly error.
    Assumption: the hand that moves least holds the object's static part still (true of the
    shared table-top tasks); a demonstration where it really moves needs ``"tracked"``.
    """
    P = np.asarray(P, np.float64)
    M = np.eye(4)
    M[:3, :3] = L.mean_rotation(P[:, :3, :3])
    M[:3, 3] = P[:, :3, 3].mean(0)
    return np.broadcast_to(M, P.shape).copy()


def axis_to_base(P: np.ndarray, s: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis ``(s, q)`` fixed in a hand's frame -> base frame, using every pose ``P (N, 4, 4)``.

    The joint's axis is fixed relative to both hands, so each frame ``k`` maps it to the same
    base-frame line ``(R_k s, R_k q + p_k)`` up to that frame's pose error. The direction is
    the normalised mean of the ``R_k s``; the point is the least-squares point nearest to all
    ``N`` lines (its position along the axis fixed at the mean of the ``R_k q + p_k``).
    """
    S = np.einsum("kij,j->ki", P[:, :3, :3], s)
    Q = np.einsum("kij,j->ki", P[:, :3, :3], q) + P[:, :3, 3]
    sm = S.mean(0)
    sm /= np.linalg.norm(sm)
    A = sum(np.eye(3) - np.outer(a, a) for a in S) + np.outer(sm, sm)
    b = sum((np.eye(3) - np.outer(a, a)) @ c for a, c in zip(S, Q)) + sm * np.dot(sm, Q.mean(0))
    return sm, np.linalg.solve(A, b)


def axis_meets_object(s: np.ndarray, q: np.ndarray, cloud: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray,
                      shape: tuple[int, int], n: int = 60) -> np.ndarray:
    """Which of ``n`` points of the axis line lie where the object may be, as the camera sees it.

    The line ``(s, q)`` (base frame, m) is sampled over the span of ``cloud (M, 3)`` (base, m)
    along ``s``. A sample may be inside the object when it projects (intrinsics ``K (3, 3)``,
    camera-to-base ``T_base_cam (4, 4)``, image ``shape (H, W)``) into the object's silhouette
    (the cloud's pixels on ``SILHOUETTE_CELL_PX`` cells, one cell dilated) and is not more than
    ``FRONT_MARGIN_M`` in front of the nearest visible object surface there: the camera cannot
    tell a point behind the surface from one inside the object. Returns ``(n,)`` bool.
    """
    s = np.asarray(s, float) / np.linalg.norm(s)
    T_cam_base = np.linalg.inv(T_base_cam)
    H, W = shape
    h, w = H // SILHOUETTE_CELL_PX + 1, W // SILHOUETTE_CELL_PX + 1

    def cells(P_base):
        Pc = L.transform_points(T_cam_base, P_base)
        ij = np.floor(L.project(Pc, K)[:, ::-1] / SILHOUETTE_CELL_PX).astype(int)
        ok = (Pc[:, 2] > 0) & (ij[:, 0] >= 0) & (ij[:, 0] < h) & (ij[:, 1] >= 0) & (ij[:, 1] < w)
        return Pc[:, 2], ij, ok

    z, ij, ok = cells(np.asarray(cloud, float))
    zbuf = np.full((h, w), np.inf)
    np.minimum.at(zbuf, (ij[ok, 0], ij[ok, 1]), z[ok])
    zp = np.pad(zbuf, 1, constant_values=np.inf)  # min filter: gaps in the resampled cloud stay inside
    zbuf = np.min([zp[1 + a:h + 1 + a, 1 + b:w + 1 + b] for a in (-1, 0, 1) for b in (-1, 0, 1)], axis=0)
    t = (np.asarray(cloud, float) - q) @ s
    za, ija, oka = cells(q + np.linspace(t.min(), t.max(), n)[:, None] * s)
    meets = np.zeros(n, bool)
    meets[oka] = za[oka] >= zbuf[ija[oka, 0], ija[oka, 1]] - FRONT_MARGIN_M
    return meets


def axis_onto_object(s: np.ndarray, q: np.ndarray, cloud: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray,
                     shape: tuple[int, int], apply: bool = True) -> tuple[np.ndarray, dict]:
    """The object prior for a revolute axis: ``(q_new (3,), report)``, base frame, m.

    A revolute joint turns a part of the object about an axis fixed in the object (a cap
    about the bottle's centre line, a lid about its hinge), so the axis passes through the
    object or along its surface. If no point of the line meets the object
    (:func:`axis_meets_object`), the line is moved parallel to itself towards its
    ``NEAR_POINTS`` nearest cloud points, the least distance that makes it touch them; its
    direction is unchanged. Why: the wrist position and palm rotation of a turning hand fix
    the axis position through the ratio of the two, and MediaPipe under-states the rotation
    of a hand turning a cap (``open_bottle_1``: the palm turns ~60 deg while the wrist sweeps
    ~100 deg about the bottle), which puts the fitted axis beside the object. Limitation: the
    axis of a hollow object seen from its open side (a pot's) runs through empty space in
    front of the visible surface and would be moved onto the surface; revolute3d and
    prismatic motions (hand motions, not object joints) are not given this prior. With
    ``apply=False`` only the report is made (``q`` is returned unchanged).
    """
    s = np.asarray(s, float) / np.linalg.norm(s)
    q = np.asarray(q, float)
    meets = axis_meets_object(s, q, cloud, K, T_base_cam, shape)
    D = np.asarray(cloud, float) - q
    D -= np.outer(D @ s, s)  # perpendicular offsets of the cloud points from the line
    dist = np.linalg.norm(D, axis=1)
    near = np.argsort(dist)[:NEAR_POINTS]
    rep = {"applied": bool(apply), "axis_meets_object": bool(meets.any()),
           "axis_to_near_points_m": float(dist[near[-1]]), "shift_m": 0.0}
    u = D[near].mean(0)
    if meets.any() or not apply or np.linalg.norm(u) < 1e-9:  # (nearest points on both sides: no direction)
        return q, rep
    u /= np.linalg.norm(u)
    rep["shift_m"] = float(dist[near[-1]])
    return q + rep["shift_m"] * u, rep


@dataclass
class DemoResult:
    """Everything :func:`extract_demo` measured.

    Attributes:
      kind, s_hat (3,), q (3,): fitted screw, base frame (m); scores: kind -> score.
      s_hat_left, q_left: the same axis in the left hand's frame at the first used frame.
      g_l, g_r: ``(3,)`` grasp points (m, base). contact_frames: hand -> frame index.
      cloud: ``(2048, 3)`` float32 object points (m, base).
      left, right: :class:`~screwjax.video.lifting.Trajectory` of each wrist (base).
      lifted: hand -> per-frame :class:`~screwjax.video.lifting.LiftedHand` or None.
      used: frame indices fed to ``fit_screw`` (both hands measured or interpolated).
      assignment: tracker output after left/right assignment.
      plane: ``(n (3,), d)`` table plane in the base frame. ref_frame: frame the cloud came from.
      report: JSON-friendly summary (also written by ``scripts/extract_demo.py``).
    """

    kind: str
    s_hat: np.ndarray
    q: np.ndarray
    scores: dict
    s_hat_left: np.ndarray
    q_left: np.ndarray
    g_l: np.ndarray
    g_r: np.ndarray
    contact_frames: dict
    cloud: np.ndarray
    left: L.Trajectory
    right: L.Trajectory
    lifted: dict
    used: list[int]
    assignment: HandAssignment
    plane: tuple
    ref_frame: int
    recording: Recording
    report: dict = field(default_factory=dict)


def cloud_frame(n_det: list[int], first_used: int) -> tuple[int, bool]:
    """Which frame the object cloud is taken from, and whether its hands must be masked.

    The cloud must show the object as it was before the manipulation (the predictor learns
    the screw action from the unmoved object), so a hand-free frame counts only before
    ``first_used``, the first frame in which both hands are tracked: one after it shows the
    object moved (a lid closed, a roll inside its box) or hands the detector missed.

    Args:
      n_det: (T,) number of hands detected in each frame.
      first_used: index of the first frame whose two hand poses enter the fit.
    Returns:
      ``(frame, mask_hands)``: the first hand-free frame before ``first_used`` and False, or
      frame 0 and True (its detected hands and forearms are then masked out of the depth).
    """
    if not 0 <= first_used < len(n_det):
        raise ValueError(f"first_used={first_used} is not a frame of a {len(n_det)}-frame recording")
    before = [t for t in range(first_used) if n_det[t] == 0]
    return (before[0], False) if before else (0, True)


def _default_fit():
    try:
        from screwjax.extract import fit_screw
    except ImportError as e:
        raise ImportError(f"screwjax.extract.fit_screw is not available ({e})") from None
    return fit_screw


def _transform_axis(T: np.ndarray, s: np.ndarray, q: np.ndarray):
    from screwjax.screw import transform_axis

    sa, qa = transform_axis(np.asarray(T, np.float64), np.asarray(s, np.float64), np.asarray(q, np.float64))
    return np.asarray(sa, np.float64), np.asarray(qa, np.float64)


def axis_diagnostics(s_hat: np.ndarray, q: np.ndarray, cloud: np.ndarray) -> dict:
    """Angles of the axis to base ``+z`` and to the horizontal plane (deg), and the
    distance (m) from the axis line to the cloud centroid and to the centre of a circle
    fitted to the cloud's horizontal footprint (a partial view of an upright cylinder has
    a centroid biased towards the camera; the circle centre is not)."""
    s = np.asarray(s_hat, float) / np.linalg.norm(s_hat)
    ang_v = float(np.degrees(np.arccos(min(abs(s[2]), 1.0))))
    c = cloud.astype(float).mean(0)

    def line_dist(p):
        d = p - q
        return float(np.linalg.norm(d - np.dot(d, s) * s))

    # Kasa circle fit on (x, y): x^2 + y^2 = 2 a x + 2 b y + c.
    xy = cloud[:, :2].astype(float)
    A = np.c_[2 * xy, np.ones(len(xy))]
    sol = np.linalg.lstsq(A, (xy ** 2).sum(1), rcond=None)[0]
    ctr = np.array([sol[0], sol[1], c[2]])
    rad = float(np.sqrt(max(sol[2] + sol[0] ** 2 + sol[1] ** 2, 0)))
    return {"angle_to_vertical_deg": ang_v, "angle_to_horizontal_deg": 90.0 - ang_v,
            "axis_to_cloud_centroid_m": line_dist(c), "cloud_centroid": c.tolist(),
            "axis_to_footprint_circle_centre_m": line_dist(ctr), "footprint_circle_centre": ctr.tolist(),
            "footprint_circle_radius_m": rad}


def tracker_noise(left: np.ndarray, right: np.ndarray, half_window: Optional[int] = None) -> dict:
    """Noise scales of the relative motion, measured on the *unsmoothed* wrist poses
    ``left, right (N, 4, 4)`` and stated to ``fit_screw`` for the smoothed ones.

    ``screwjax.extract.estimate_noise`` (second differences of ``inv(left) @ right``) on the
    raw poses gives the per-frame tracker noise, floored at ``NOISE_FLOOR_M`` /
    ``NOISE_FLOOR_RAD`` (``fit_screw`` would estimate it on the smoothed poses, where it is
    far too small: smoothing removes exactly the high frequencies that estimate looks at).

    The rotation scale stated is the raw per-frame one, not the smaller ``f * sigma`` of the
    averaged rotations (``f = sqrt(sum w^2) / sum w`` for the smoothing weights ``w``): the
    averaged residuals are correlated over about ``1 / f^2`` frames, and an i.i.d.
    likelihood with ``sigma`` instead of ``f * sigma`` divides the evidence by that
    correlation length (the effective number of independent frames). ``f`` is reported.
    """
    from screwjax.extract import estimate_noise, relative_motion

    hw = L.SMOOTH_HALF_WINDOW if half_window is None else half_window
    sp, sr = (float(x) for x in estimate_noise(relative_motion(np.asarray(left), np.asarray(right))))
    sp, sr = max(sp, NOISE_FLOOR_M), max(sr, NOISE_FLOOR_RAD)
    w = np.array([hw + 1 - abs(k) for k in range(-hw, hw + 1)], np.float64)
    f = float(np.sqrt((w ** 2).sum()) / w.sum())
    return {"sigma_pos_m": sp, "sigma_rot_rad": sr, "smoothed_rot_noise_factor": f, "smooth_half_window": int(hw)}


def extract_demo(folder: str | Path, detector: Optional[HandDetector] = None, progress: bool = False,
                 fit_fn: Optional[Callable] = None, seed: int = 0, object_prior: bool = OBJECT_PRIOR) -> DemoResult:
    """Run the whole front end on a recording folder (see :mod:`recording` for the layout).

    Args:
      folder: recording folder.
      detector: hand-tracking backend; default :class:`~screwjax.video.tracking.MediaPipeHands`.
      progress: tqdm bars for the per-frame loops.
      fit_fn: ``fit_screw(left (N,4,4), right (N,4,4))``; default ``screwjax.extract.fit_screw``.
      seed: RNG seed of RANSAC and the cloud resampling.
      object_prior: move a revolute axis that misses the object onto it (:func:`axis_onto_object`).
    Raises:
      ValueError: bad folder (see :func:`load_recording`), no hands in the whole video, fewer
        than ``MIN_FRAMES`` frames with both hands, or no table plane / object points.
    """
    rec = load_recording(folder)
    rng = np.random.default_rng(seed)
    T = len(rec)
    K, Tbc = rec.intrinsics.K, rec.camera_to_base
    images = [rec.color(i) for i in range(T)]
    if detector is None:
        from screwjax.video.tracking import MediaPipeHands

        detector = MediaPipeHands()
    dets = detector.detect_sequence(images, progress=progress)
    if len(dets) != T:
        raise ValueError(f"hand detector returned {len(dets)} frames for a {T}-frame video")
    n_det = [len(d) for d in dets]
    if sum(n_det) == 0:
        raise ValueError(f"{rec.folder}: no hands found in any of the {T} frames; the demo needs both hands "
                         "visible (check lighting, that the hands are in view, and that colour frames are RGB)")
    asg = assign_hands(dets)

    depths = []
    lifted: dict[str, list[Optional[L.LiftedHand]]] = {"left": [None] * T, "right": [None] * T}
    fails: dict[str, dict[int, str]] = {"left": {}, "right": {}}
    notes: list[tuple[int, str]] = list(asg.notes)
    it = range(T)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="lifting to 3D", unit="frame")
    for t in it:
        depth = rec.depth_m(t)
        depths.append(depth)
        for hand, det in (("left", asg.left[t]), ("right", asg.right[t])):
            if det is None:
                fails[hand][t] = "no detection"
                continue
            lh = L.lift_hand(det, depth, K, Tbc, hand)
            lifted[hand][t] = lh
            if lh.pose is None:
                fails[hand][t] = lh.reason
            notes += [(t, f"{hand}: {n}") for n in lh.notes]
    for hand in ("left", "right"):
        chir = [lh.chirality if lh is not None and lh.pose is not None else None for lh in lifted[hand]]
        for t in L.chirality_outliers(chir):
            fails[hand][t] = (f"mirrored skeleton: landmarks fitted as a {chir[t]} hand in this frame, "
                              f"as the other chirality in most frames of this hand")
            lifted[hand][t] = dataclasses.replace(lifted[hand][t], pose=None, reason=fails[hand][t])
    raw = {h: L.clean_trajectory([lh.pose if lh is not None else None for lh in lifted[h]], fails[h])
           for h in ("left", "right")}
    trajs = {h: L.smooth_rotations(raw[h]) for h in ("left", "right")}
    both = trajs["left"].usable & trajs["right"].usable
    used = [int(t) for t in np.nonzero(both)[0]]
    if len(used) < MIN_FRAMES:
        raise ValueError(f"{rec.folder}: only {len(used)} frames have both hands (need {MIN_FRAMES}); "
                         f"hands detected per frame: {n_det}; left: {trajs['left'].reasons}; right: {trajs['right'].reasons}")

    ref = reference_hand(trajs["left"].poses[used], trajs["right"].poses[used]) if REFERENCE == "still" else "left"
    act = "right" if ref == "left" else "left"
    P_ref, P_ref_raw = trajs[ref].poses[used], raw[ref].poses[used]
    if REFERENCE_POSE == "fixed":
        P_ref, P_ref_raw = fixed_reference(P_ref), fixed_reference(P_ref_raw)
    noise = tracker_noise(P_ref_raw, raw[act].poses[used])
    noise["reference_hand"] = ref
    noise["reference_pose"] = REFERENCE_POSE
    noise["reference_hand_motion_m"] = hand_motion(trajs[ref].poses[used])
    noise["acting_hand_motion_m"] = hand_motion(trajs[act].poses[used])
    if fit_fn is None:
        fit = _default_fit()(P_ref, trajs[act].poses[used],
                             sigma_pos=noise["sigma_pos_m"], sigma_rot=noise["sigma_rot_rad"])
    else:
        fit = fit_fn(P_ref, trajs[act].poses[used])
    s_ref, q_ref = np.asarray(fit.s_hat, float), np.asarray(fit.q, float)
    if AXIS_TO_BASE == "mean":
        s_base, q_base = axis_to_base(P_ref, s_ref, q_ref)
    else:
        s_base, q_base = _transform_axis(P_ref[0], s_ref, q_ref)
    if ref == "right":
        # The same joint seen from the other hand turns the other way: keep the paper's
        # sign convention (right hand relative to left).
        s_base = -s_base
    Tl0 = np.linalg.inv(trajs["left"].poses[used[0]])
    s_left, q_left = Tl0[:3, :3] @ s_base, Tl0[:3, :3] @ q_base + Tl0[:3, 3]

    # --- object cloud: the scene before the hands arrive if such a frame exists ---
    ref, mask_hands = cloud_frame(n_det, used[0])
    mask = None
    if mask_hands:
        # No hand-free frame: mask the hands of frame 0 (tight margin, or the grasped
        # object would vanish under the mask) plus their forearms.
        mask = ~C.hand_mask([d.landmarks_px for d in dets[ref]], depths[ref].shape, C.CONTACT_DILATE_PX)
    pts_cam, _ = L.depth_to_points(depths[ref], K, mask)
    rng_ok = (pts_cam[:, 2] > L.MIN_RANGE_M) & (pts_cam[:, 2] < L.MAX_RANGE_M)
    pts = L.transform_points(Tbc, pts_cam[rng_ok])
    if len(pts) < 100:
        raise ValueError(f"{rec.depth_paths[ref]}: only {len(pts)} valid depth points; cannot find the table or object")
    sub = pts[rng.choice(len(pts), min(PLANE_SAMPLES, len(pts)), replace=False)]
    n, d, _ = C.fit_plane_ransac(sub, rng, up=np.array([0.0, 0.0, 1.0]))
    cand = pts[C.above_plane(pts, n, d)]
    if len(cand) == 0:
        raise ValueError(f"{rec.folder}: nothing stands above the table plane in frame {ref}")

    contacts = {}
    not_hand = [~C.hand_mask([d.landmarks_px for d in dets[t]], depths[t].shape, C.CONTACT_DILATE_PX)
                for t in range(T)]
    for hand in ("left", "right"):
        tips, cands = [], []
        for t in range(T):
            lh = lifted[hand][t]
            ok = lh is not None and lh.pose is not None and trajs[hand].status[t] == "measured"
            tips.append(C.fingertips(lh.points) if ok else None)
            det = getattr(asg, hand)[t]
            cands.append(C.near_tip_points(depths[t], K, Tbc, (n, d), not_hand[t], C.fingertips(det.landmarks_px))
                         if ok else None)
        c = C.first_contact(tips, cands)
        if c is None:
            raise ValueError(f"{rec.folder}: the {hand} hand has no frame with valid fingertip depth near an object")
        contacts[hand] = c
        if not c.touched:
            notes.append((c.frame, f"{hand}: fingertips never within {C.CONTACT_M * 100:.0f} cm of the object; "
                                   "grasp point from the closest approach"))
    lab = C.voxel_components(cand)
    keep = np.zeros(len(cand), bool)
    for c in contacts.values():
        dist = np.linalg.norm(cand - c.point, axis=1)
        near = dist < C.KEEP_NEAR_M
        if not near.any():  # grasp point seen in a later frame only: nearest segment
            near = dist == dist.min()
            notes.append((ref, f"no object point within {C.KEEP_NEAR_M * 100:.0f} cm of g_{hand[0]} in the cloud frame; "
                               f"kept the nearest segment ({dist.min() * 100:.1f} cm away)"))
        keep |= np.isin(lab, np.unique(lab[near]))
    obj = cand[keep]
    cloud = C.resample_cloud(obj, N_CLOUD, rng).astype(np.float32)
    prior = None
    if fit.kind == "revolute":
        q_fit = q_base
        q_base, prior = axis_onto_object(s_base, q_base, cloud, K, Tbc, depths[0].shape, object_prior)
        prior["q_fitted"] = q_fit.tolist()
        if prior["shift_m"] > 0:
            notes.append((ref, f"object prior: the fitted axis missed the object by {prior['shift_m'] * 100:.1f} cm; "
                               "moved parallel to itself onto the object's surface"))
            s_left, q_left = Tl0[:3, :3] @ s_base, Tl0[:3, :3] @ q_base + Tl0[:3, 3]

    res = DemoResult(kind=str(fit.kind), s_hat=s_base, q=q_base, scores={k: float(v) for k, v in dict(fit.scores).items()},
                     s_hat_left=s_left, q_left=q_left, g_l=contacts["left"].point, g_r=contacts["right"].point,
                     contact_frames={h: c.frame for h, c in contacts.items()}, cloud=cloud,
                     left=trajs["left"], right=trajs["right"], lifted=lifted, used=used, assignment=asg,
                     plane=(n, d), ref_frame=ref, recording=rec)
    res.report = _report(res, n_det, notes, len(obj), contacts)
    res.report["noise"] = noise
    res.report["object_prior"] = prior
    return res


def _report(r: DemoResult, n_det: list[int], notes, n_obj: int, contacts) -> dict:
    def traj(tr: L.Trajectory):
        return {"measured": [t for t, s in enumerate(tr.status) if s == "measured"],
                "interpolated": {str(t): tr.reasons[t] for t, s in enumerate(tr.status) if s == "interpolated"},
                "dropped": {str(t): tr.reasons[t] for t, s in enumerate(tr.status) if s == "dropped"}}

    return {
        "kind": r.kind, "s_hat": r.s_hat.tolist(), "q": r.q.tolist(), "h": 0.0,
        "g_l": np.asarray(r.g_l).tolist(), "g_r": np.asarray(r.g_r).tolist(),
        "frame": "robot base (x forward, y left, z up), metres",
        "scores": r.scores,
        "axis_in_left_hand_frame": {"s_hat": r.s_hat_left.tolist(), "q": r.q_left.tolist(), "at_frame": r.used[0]},
        "frames": {"total": len(r.recording), "used": r.used, "dropped": [t for t in range(len(r.recording)) if t not in r.used],
                   "hands_detected_per_frame": n_det, "left": traj(r.left), "right": traj(r.right)},
        "contact": {h: {"frame": c.frame, "fingertips_touching": c.tips_in_contact, "touched": c.touched}
                    for h, c in contacts.items()},
        "cloud": {"n_points": int(len(r.cloud)), "object_points_before_resampling": int(n_obj),
                  "reference_frame": r.ref_frame, "table_plane": {"n": r.plane[0].tolist(), "d": r.plane[1]}},
        "diagnostics": axis_diagnostics(r.s_hat, r.q, r.cloud),
        "notes": [{"frame": int(t), "note": m} for t, m in sorted(notes, key=lambda x: x[0])],
        "recording": str(r.recording.folder),
    }
