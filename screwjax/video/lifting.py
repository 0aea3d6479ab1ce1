"""2D hand landmarks + aligned depth -> 3D wrist poses in the robot base frame.

Frames and units: pixels ``(u, v)`` (u right, v down); the camera optical frame
(x right, y down, z forward, metres); the robot base frame (x forward, y left, z up,
metres) reached with ``T_base_camera`` (``camera_to_base`` of the recording).

Depth images are ``(H, W)`` float metres with ``0`` (or NaN) for a missing reading.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from screwjax.video.tracking import INDEX_MCP, MIDDLE_MCP, PINKY_MCP, WRIST, HandDetection, landmark_chirality


# One set of constants for every recording (never tuned per recording).
PATCH_RADIUS_PX = 3  # half-size of the median patch around a landmark
MAX_SEARCH_PX = 15  # how far to look for valid depth around a hole
PALM_DEPTH_TOL_M = 0.03  # a palm landmark this far from the palm's depth hit another surface
FG_BAND_M = 0.04  # depth band above the nearest surface that still counts as the hand
MIN_RANGE_M, MAX_RANGE_M = 0.25, 2.5  # plausible camera range of a hand (Astra S: ~0.4-2 m)
JUMP_M = 0.10  # a wrist this far from its neighbours' consensus is an outlier
MAX_GAP = 3  # interior gaps up to this many frames are interpolated, longer ones dropped
ROT_JUMP_DEG = 30.0  # a palm orientation this far from its neighbours' mean is an outlier
ORIENT_FROM_TRACKER = True  # palm orientation from the tracker's relative landmark depth when it has one
SMOOTH_HALF_WINDOW = 2  # rotations averaged over +-this many frames (0: off)


def backproject(uv: np.ndarray, z: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels ``uv (..., 2)`` with depth ``z (...)`` (metres) -> camera points ``(..., 3)`` m."""
    uv = np.asarray(uv, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    x = (uv[..., 0] - K[0, 2]) / K[0, 0] * z
    y = (uv[..., 1] - K[1, 2]) / K[1, 1] * z
    return np.stack([x, y, z], -1)


def project(p_cam: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Camera points ``(..., 3)`` m -> pixels ``(..., 2)``. Points need ``z > 0``."""
    p = np.asarray(p_cam, dtype=np.float64)
    z = p[..., 2]
    return np.stack([K[0, 0] * p[..., 0] / z + K[0, 2], K[1, 1] * p[..., 1] / z + K[1, 2]], -1)


def transform_points(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Apply a ``(4, 4)`` transform to points ``(..., 3)``."""
    p = np.asarray(p, dtype=np.float64)
    return p @ T[:3, :3].T + T[:3, 3]


def depth_to_points(depth: np.ndarray, K: np.ndarray,
                    mask: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
    """Depth ``(H, W)`` m -> camera points ``(N, 3)`` m and their pixel indices ``(N, 2)`` (row, col).

    Only valid (finite, > 0) pixels, and only those inside ``mask (H, W)`` when given.
    """
    d = np.nan_to_num(np.asarray(depth, dtype=np.float64), nan=0.0)
    ok = d > 0
    if mask is not None:
        ok &= mask
    r, c = np.nonzero(ok)
    pts = backproject(np.stack([c, r], -1).astype(np.float64), d[r, c], K)
    return pts, np.stack([r, c], -1)


def sample_depth(depth: np.ndarray, u: float, v: float, radius: int = PATCH_RADIUS_PX,
                 max_search: int = MAX_SEARCH_PX) -> tuple[float, int]:
    """Robust depth (m) at pixel ``(u, v)``: median of the valid pixels in a square patch.

    The patch half-size starts at ``radius`` and grows (doubling) up to ``max_search`` px
    until it holds valid readings, so a landmark on a depth hole (dark skin edges,
    specular objects, IR shadow) still gets the depth of its surroundings.

    Returns:
      ``(z, r)``: depth in metres (``nan`` if nothing valid within ``max_search``) and
      the half-size ``r`` actually used (``-1`` when the pixel is outside the image).
    """
    H, W = depth.shape
    ui, vi = int(round(u)), int(round(v))
    if not (0 <= ui < W and 0 <= vi < H):
        return float("nan"), -1
    r = max(int(radius), 0)
    while True:
        patch = depth[max(vi - r, 0):vi + r + 1, max(ui - r, 0):ui + r + 1]
        vals = patch[np.isfinite(patch) & (patch > 0)]
        if vals.size:
            return float(np.median(vals)), r
        if r >= max_search:
            return float("nan"), r
        r = min(max(2 * r, 1), max_search)


def foreground_depth(depth: np.ndarray, u: float, v: float, radius: int, band: float = FG_BAND_M) -> float:
    """Depth (m) of the nearest surface around ``(u, v)``: median of the valid readings within
    ``band`` of the window's 10th percentile. ``nan`` if the window has no valid depth.

    Why: in the shared recordings colour and depth of a *moving* hand are offset by up to
    ~20-30 px (static scene edges line up, the hand's do not: the two streams are not
    captured at the same instant), so a patch at a landmark often reads the table or the
    object behind the hand. The hand is the closest thing in its neighbourhood, so the
    near end of the depth histogram around the palm is the hand.
    """
    H, W = depth.shape
    ui, vi = int(round(u)), int(round(v))
    patch = depth[max(vi - radius, 0):min(vi + radius + 1, H), max(ui - radius, 0):min(ui + radius + 1, W)]
    vals = patch[np.isfinite(patch) & (patch > 0)]
    if vals.size == 0:
        return float("nan")
    lo = np.percentile(vals, 10)
    return float(np.median(vals[vals <= lo + band]))


def palm_frame(p_wrist: np.ndarray, p_index: np.ndarray, p_middle: np.ndarray, p_pinky: np.ndarray,
               hand: str) -> np.ndarray:
    """Rotation ``(3, 3)`` of a hand from four palm points (any common frame, metres).

    Columns: ``x`` from the wrist towards the middle-finger knuckle; ``z`` the palm
    normal pointing out of the palm (``(index - wrist) x (pinky - wrist)`` for a right
    hand, the mirrored product for a left one, so both hands use the same anatomical
    convention); ``y = z x x``.
    """
    x = p_middle - p_wrist
    x = x / np.linalg.norm(x)
    a, b = p_index - p_wrist, p_pinky - p_wrist
    n = np.cross(a, b) if hand == "right" else np.cross(b, a)
    n = n - np.dot(n, x) * x
    z = n / np.linalg.norm(n)
    y = np.cross(z, x)
    return np.stack([x, y, z], 1)


@dataclass
class LiftedHand:
    """A hand lifted to 3D in one frame.

    Attributes:
      pose: ``(4, 4)`` ``T_base_hand``: origin at the wrist landmark, axes from
        :func:`palm_frame`, metres, base frame; ``None`` when lifting failed.
      points: ``(21, 3)`` every landmark in the base frame (NaN where depth was missing).
      reason: why lifting failed (``""`` on success).
      notes: non-fatal remarks (hole search used, palm landmark depth replaced).
      chirality: ``"left"`` / ``"right"``: chirality of the skeleton the landmarks describe
        (:func:`~screwjax.video.tracking.landmark_chirality`), used for the palm frame.
    """

    pose: Optional[np.ndarray]
    points: np.ndarray
    reason: str = ""
    notes: list[str] = field(default_factory=list)
    chirality: str = ""


def lift_hand(det: HandDetection, depth: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray,
              hand: str) -> LiftedHand:
    """Lift one detection to a 3D wrist pose in the base frame.

    Each landmark gets :func:`sample_depth`. The four palm landmarks (wrist, index,
    middle, pinky MCP) lie within a few cm of each other in depth; one that differs from
    their median by more than ``PALM_DEPTH_TOL_M`` hit the object or background behind
    the hand, so its depth is replaced by that median (a note records it).

    Args:
      det: the detection (pixels); depth: ``(H, W)`` m; K: ``(3, 3)``;
      T_base_cam: ``(4, 4)``; hand: ``"left"`` or ``"right"``.
    """
    lm = det.landmarks_px
    notes: list[str] = []
    z = np.full(len(lm), np.nan)
    for i, (u, v) in enumerate(lm):
        z[i], r = sample_depth(depth, u, v)
        if i in (WRIST,) and r > PATCH_RADIUS_PX:
            notes.append(f"wrist depth from a {2 * r + 1}px window (hole at the landmark)")
    palm = [WRIST, INDEX_MCP, MIDDLE_MCP, PINKY_MCP]
    zp = z[palm]
    pts_all = transform_points(T_base_cam, backproject(lm, z, K))
    centre = lm[palm].mean(0)
    size = max(float(np.linalg.norm(lm[MIDDLE_MCP] - lm[WRIST])), 10.0)  # palm length, px
    zf = foreground_depth(depth, centre[0], centre[1], int(round(size)))
    if not np.isfinite(zf):
        return LiftedHand(None, pts_all, f"no valid depth within {int(size)}px of the palm centre")
    if not (MIN_RANGE_M <= zf <= MAX_RANGE_M):
        return LiftedHand(None, pts_all, f"implausible palm depth {zf:.2f} m (outside {MIN_RANGE_M}-{MAX_RANGE_M} m)")
    # Landmarks whose own patch reads something else than the hand (object, table, hole)
    # take the palm's depth; all 21 are fixed the same way for the contact test.
    tol = np.full(len(z), 2.5 * PALM_DEPTH_TOL_M)  # fingers reach further from the palm plane
    tol[palm] = PALM_DEPTH_TOL_M
    z = np.where(~np.isfinite(z) | (np.abs(z - zf) > tol), zf, z)
    pts_all = transform_points(T_base_cam, backproject(lm, z, K))
    bad = ~np.isfinite(zp) | (np.abs(zp - zf) > PALM_DEPTH_TOL_M)
    if bad.any():
        names = np.array(["wrist", "index MCP", "middle MCP", "pinky MCP"])[bad]
        notes.append(f"depth of {', '.join(names)} replaced by the palm's foreground depth")
    zp = z[palm]
    P = backproject(lm[palm], zp, K)
    # The palm frame needs the chirality of the skeleton the landmarks describe, which is
    # not always the assigned hand's (a right hand tracked as a mirrored left one).
    chir = landmark_chirality(det, hand)
    if chir != hand:
        notes.append(f"landmarks are a {chir}-hand fit (tracker handedness {det.model_p_left:.2f} left); "
                     f"palm frame computed with {chir}-hand chirality")
    rel = getattr(det, "rel_depth_px", None)
    if ORIENT_FROM_TRACKER and rel is not None and np.all(np.isfinite(np.asarray(rel)[palm])):
        # Orientation from the tracker's own relative depth (pixels, same scale as u at
        # the image plane -> metres at depth zf: * zf / fx) around the palm's measured depth;
        # the sensor depth (misaligned on moving hands) only places the wrist.
        rp = np.asarray(rel, np.float64)[palm]
        zo = zf + (rp - rp.mean()) * zf / K[0, 0]
        Po = backproject(lm[palm], zo, K)
        R_cam = palm_frame(Po[0], Po[1], Po[2], Po[3], chir)
    else:
        R_cam = palm_frame(P[0], P[1], P[2], P[3], chir)
    T_cam_hand = np.eye(4)
    T_cam_hand[:3, :3], T_cam_hand[:3, 3] = R_cam, P[0]
    return LiftedHand(T_base_cam @ T_cam_hand, pts_all, "", notes, chir)


def chirality_outliers(chir: Sequence[Optional[str]]) -> list[int]:
    """Frames whose landmark chirality is the minority one of a hand's track.

    ``chir``: per frame ``"left"`` / ``"right"`` (chirality of the skeleton fitted to the
    hand, see :func:`~screwjax.video.tracking.landmark_chirality`) or ``None`` (not lifted).
    A hand fitted with the mirrored skeleton has its landmarks, wrist included, displaced
    systematically (the wrong hand model is matched to the silhouette), and the palm frame
    of a mirrored fit is only approximately the true one. A *constant* bias of one hand is
    harmless to the screw axis (it is absorbed into the initial pose ``T0``), a switch
    between the two fits in the middle of a track is a step in both position and
    orientation. So a track keeps its majority chirality and the minority frames are
    dropped (short interior gaps are interpolated later). Ties keep every frame.
    """
    c = [x for x in chir if x]
    n_l, n_r = c.count("left"), c.count("right")
    if n_l == n_r:
        return []
    major = "left" if n_l > n_r else "right"
    return [t for t, x in enumerate(chir) if x and x != major]


@dataclass
class Trajectory:
    """A hand's pose over the video after cleaning.

    Attributes:
      poses: ``(T, 4, 4)`` base-frame poses; NaN rows for dropped frames.
      status: length-T list: ``"measured"``, ``"interpolated"`` or ``"dropped"``.
      reasons: ``{frame: reason}`` for every frame that is not ``"measured"``.
    """

    poses: np.ndarray
    status: list[str]
    reasons: dict[int, str]

    @property
    def usable(self) -> np.ndarray:
        """``(T,)`` bool: measured or interpolated."""
        return np.array([s != "dropped" for s in self.status])


def _slerp(Ra: np.ndarray, Rb: np.ndarray, w: float) -> np.ndarray:
    # Geodesic interpolation R_a exp(w log(R_a^T R_b)); numpy Rodrigues to stay off jax here.
    Rr = Ra.T @ Rb
    c = np.clip((np.trace(Rr) - 1) / 2, -1.0, 1.0)
    th = np.arccos(c)
    if th < 1e-9:
        return Ra.copy()
    if np.pi - th < 1e-6:  # axis from the symmetric part near pi
        k = np.sqrt(np.maximum((np.diag(Rr) + 1) / 2, 0))
        k /= np.linalg.norm(k)
    else:
        k = np.array([Rr[2, 1] - Rr[1, 2], Rr[0, 2] - Rr[2, 0], Rr[1, 0] - Rr[0, 1]]) / (2 * np.sin(th))
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = w * th
    return Ra @ (np.eye(3) + np.sin(a) * Kx + (1 - np.cos(a)) * Kx @ Kx)


def _geodesic_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1.0, 1.0))))


def rotation_outliers(P: np.ndarray, ok: np.ndarray, rot_jump_deg: float = ROT_JUMP_DEG) -> list[tuple[int, float]]:
    """Frames whose palm orientation is an outlier, found greedily (worst first).

    A frame is an outlier when its rotation is more than ``rot_jump_deg`` from the chordal
    mean of its up-to-4 nearest valid neighbours in time and more than 3x their own spread
    about that mean (a fast but smooth rotation spreads the neighbours, so it is kept). The
    worst one is removed and the test repeated, so two adjacent flips do not hide each other.
    Seen on the shared recordings: MediaPipe's landmarks of a hand turning edge-on flip
    the palm normal for a frame or two (``insert_roll_1`` frames 21-22, 25-26: 40-130 deg).
    """
    ok = np.asarray(ok, bool).copy()
    out: list[tuple[int, float]] = []
    while True:
        idx = np.nonzero(ok)[0]
        worst = None
        for t in idx:
            others = idx[idx != t]
            if len(others) < 2:
                continue
            near = others[np.argsort(np.abs(others - t), kind="stable")[:4]]
            Rm = mean_rotation(P[near, :3, :3])
            d = _geodesic_deg(P[t, :3, :3], Rm)
            spread = float(np.median([_geodesic_deg(P[s, :3, :3], Rm) for s in near]))
            if d > rot_jump_deg and d > 3 * spread and (worst is None or d > worst[1]):
                worst = (int(t), d)
        if worst is None:
            return sorted(out)
        ok[worst[0]] = False
        out.append(worst)


def clean_trajectory(poses: Sequence[Optional[np.ndarray]], reasons: dict[int, str], jump_m: float = JUMP_M,
                     max_gap: int = MAX_GAP, rot_jump_deg: float = ROT_JUMP_DEG) -> Trajectory:
    """Drop outliers and fill short gaps of a per-frame pose list; every change is reported.

    A measured wrist is an outlier (``"depth jump"``) when it lies more than ``jump_m``
    from the median of its up-to-4 nearest measured neighbours in time while those
    neighbours agree among themselves (so a genuinely fast motion, where neighbours are
    spread out, is kept). Interior gaps of at most ``max_gap`` frames are interpolated
    (linear position, geodesic rotation); leading/trailing or longer gaps are dropped.

    Args:
      poses: T entries, ``(4, 4)`` base-frame pose or ``None`` (failed frames).
      reasons: ``{frame: reason}`` for the ``None`` entries (kept in the output).
    """
    T = len(poses)
    P = np.full((T, 4, 4), np.nan)
    ok = np.zeros(T, bool)
    rs = dict(reasons)
    for t, p in enumerate(poses):
        if p is not None:
            P[t], ok[t] = p, True
        else:
            rs.setdefault(t, "not measured")
    idx = np.nonzero(ok)[0]
    out = []
    for t in idx:
        others = idx[idx != t]
        if len(others) < 2:
            continue
        near = others[np.argsort(np.abs(others - t), kind="stable")[:4]]
        nb = P[near, :3, 3]
        med = np.median(nb, 0)
        spread = np.median(np.linalg.norm(nb - med, axis=1))
        d = np.linalg.norm(P[t, :3, 3] - med)
        if d > jump_m and d > 3 * spread:
            out.append((t, d))
    for t, d in out:
        ok[t] = False
        rs[t] = f"depth jump / outlier: wrist {d * 100:.0f} cm from its neighbours' median"
    for t, d in rotation_outliers(P, ok, rot_jump_deg):
        ok[t] = False
        rs[t] = f"orientation jump / outlier: palm {d:.0f} deg from its neighbours' mean"
    status = ["measured" if o else "dropped" for o in ok]
    idx = np.nonzero(ok)[0]
    Q = P.copy()
    Q[~ok] = np.nan
    for a, b in zip(idx[:-1], idx[1:]):
        if 1 < b - a <= max_gap + 1:
            for t in range(a + 1, b):
                w = (t - a) / (b - a)
                Q[t] = np.eye(4)
                Q[t, :3, 3] = (1 - w) * P[a, :3, 3] + w * P[b, :3, 3]
                Q[t, :3, :3] = _slerp(P[a, :3, :3], P[b, :3, :3], w)
                status[t] = "interpolated"
                rs[t] = f"interpolated between frames {a} and {b} ({rs.get(t, 'missing')})"
    for t in range(T):
        if status[t] == "dropped" and t in rs and not rs[t].startswith("dropped"):
            rs[t] = f"dropped: {rs[t]}"
    return Trajectory(Q, status, {t: rs[t] for t in range(T) if status[t] != "measured"})


def mean_rotation(Rs: np.ndarray, w: Optional[np.ndarray] = None) -> np.ndarray:
    """Chordal L2 mean of rotations ``(n, 3, 3)`` (optional weights ``(n,)``): the rotation
    nearest (Frobenius) to their weighted sum, via SVD."""
    Rs = np.asarray(Rs, np.float64)
    w = np.ones(len(Rs)) if w is None else np.asarray(w, np.float64)
    M = np.einsum("n,nij->ij", w, Rs)
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def smooth_rotations(traj: Trajectory, half_window: int = SMOOTH_HALF_WINDOW) -> Trajectory:
    """Average each usable frame's rotation with its usable neighbours within ``half_window``
    frames (chordal mean, triangular weights); positions are left as measured.

    Why: per-frame palm orientation noise (several degrees from landmark jitter) makes
    a rotation between the hands appear where there is none; a hand's orientation changes
    little over +-1 frame of these recordings, while its noise is independent per frame.
    """
    if half_window <= 0:
        return traj
    P = traj.poses.copy()
    ok = traj.usable
    for t in np.nonzero(ok)[0]:
        nb = [s for s in range(t - half_window, t + half_window + 1) if 0 <= s < len(ok) and ok[s]]
        w = np.array([half_window + 1 - abs(s - t) for s in nb], np.float64)
        P[t, :3, :3] = mean_rotation(traj.poses[nb, :3, :3], w)
    return Trajectory(P, list(traj.status), dict(traj.reasons))
