"""Grasp points and the object point cloud from depth (paper section IV-A).

All points are ``(N, 3)`` metres in the robot base frame unless a docstring says
otherwise. The table is the dominant near-horizontal plane (RANSAC); the object is what
stays above it once the hands are masked out, restricted to the connected pieces the
hands touch.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from screwjax.video.tracking import FINGERTIPS

PLANE_THRESH_M = 0.012  # RANSAC inlier band; Astra depth noise at ~0.8 m is a few mm
ABOVE_TABLE_M = 0.015  # object points must stand this far above the table plane
MAX_TILT_DEG = 30.0  # the table normal is within this angle of base +z
VOXEL_M = 0.015  # connectivity grid for object segmentation
CONTACT_M = 0.03  # a fingertip within this distance of the object touches it
MIN_TIPS = 2  # fingertips that must touch for a grasp
KEEP_NEAR_M = 0.05  # object segments within this distance of a grasp point are kept
HAND_DILATE_PX = 25  # margin around the landmark hull that is treated as hand (cloud)
CONTACT_DILATE_PX = 12  # smaller margin for the contact test, so the touched surface stays
CONTACT_WINDOW_PX = 40  # contact test looks this far (px) around each fingertip


def fit_plane_ransac(points: np.ndarray, rng: np.random.Generator, n_iter: int = 300,
                     thresh: float = PLANE_THRESH_M, up: Optional[np.ndarray] = None,
                     max_tilt_deg: float = MAX_TILT_DEG) -> tuple[np.ndarray, float, np.ndarray]:
    """Dominant plane ``n . p + d = 0`` of ``points (N, 3)`` by RANSAC, then least squares.

    Args:
      rng: source of the random minimal samples (reproducible).
      thresh: inlier distance, metres.
      up: optional ``(3,)`` direction; planes whose normal is more than ``max_tilt_deg``
        from it are not considered (keeps walls off the table) and ``n`` is oriented
        along it.
    Returns:
      ``(n (3,), d, inliers (N,) bool)``.
    Raises:
      ValueError: fewer than 3 points, or no plane with the required orientation.
    """
    P = np.asarray(points, dtype=np.float64)
    if len(P) < 3:
        raise ValueError(f"plane fit needs at least 3 points, got {len(P)}")
    cos_max = np.cos(np.deg2rad(max_tilt_deg))
    best, best_n = None, -1
    for _ in range(n_iter):
        a, b, c = P[rng.choice(len(P), 3, replace=False)]
        n = np.cross(b - a, c - a)
        nn = np.linalg.norm(n)
        if nn < 1e-9:
            continue
        n /= nn
        if up is not None and abs(np.dot(n, up)) < cos_max:
            continue
        d = -np.dot(n, a)
        cnt = int((np.abs(P @ n + d) < thresh).sum())
        if cnt > best_n:
            best, best_n = (n, d), cnt
    if best is None:
        raise ValueError("no plane found" + (f" within {max_tilt_deg} deg of the up direction" if up is not None else ""))
    n, d = best
    inl = np.abs(P @ n + d) < thresh
    # Least-squares refinement on the inliers (smallest singular vector).
    c = P[inl].mean(0)
    n2 = np.linalg.svd(P[inl] - c, full_matrices=False)[2][-1]
    if np.dot(n2, n) < 0:
        n2 = -n2
    n, d = n2, -np.dot(n2, c)
    if up is not None and np.dot(n, up) < 0:
        n, d = -n, -d
    inl = np.abs(P @ n + d) < thresh
    return n, float(d), inl


def above_plane(points: np.ndarray, n: np.ndarray, d: float, min_height: float = ABOVE_TABLE_M) -> np.ndarray:
    """``(N,)`` bool: points more than ``min_height`` m on the ``n`` side of the plane."""
    return np.asarray(points) @ n + d > min_height


def resample_cloud(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Exactly ``n`` points from ``points (N, 3)``: a random subset, or all points plus
    random repeats when ``N < n``. Returns ``(n, 3)`` in the input dtype.

    Raises ``ValueError`` for an empty cloud.
    """
    P = np.asarray(points)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got {P.shape}")
    if len(P) == 0:
        raise ValueError("cannot resample an empty point cloud")
    if len(P) >= n:
        idx = rng.choice(len(P), n, replace=False)
    else:
        idx = np.concatenate([np.arange(len(P)), rng.choice(len(P), n - len(P), replace=True)])
        rng.shuffle(idx)
    return P[idx]


def voxel_components(points: np.ndarray, voxel: float = VOXEL_M) -> np.ndarray:
    """Connected components of ``points (N, 3)`` on a ``voxel``-m grid (26-neighbourhood).

    Returns ``(N,)`` int labels (0..K-1).
    """
    P = np.asarray(points, dtype=np.float64)
    if len(P) == 0:
        return np.zeros(0, int)
    ijk = np.floor((P - P.min(0)) / voxel).astype(np.int64) + 1
    dims = ijk.max(0) + 2
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    uk, inv = np.unique(key, return_inverse=True)
    lab = np.arange(len(uk))
    offs = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) > (0, 0, 0)]
    pairs = []
    for a, b, c in offs:
        nk = uk + (a * dims[1] + b) * dims[2] + c
        j = np.searchsorted(uk, nk)
        j = np.minimum(j, len(uk) - 1)
        hit = uk[j] == nk
        pairs.append(np.stack([np.nonzero(hit)[0], j[hit]], 1))
    E = np.concatenate(pairs) if pairs else np.zeros((0, 2), int)
    # Min-label propagation with pointer jumping: a few dozen sweeps at most here.
    while True:
        m = np.minimum(lab[E[:, 0]], lab[E[:, 1]])
        new = lab.copy()
        np.minimum.at(new, E[:, 0], m)
        np.minimum.at(new, E[:, 1], m)
        new = new[new]
        if np.array_equal(new, lab):
            break
        lab = new
    _, comp = np.unique(lab, return_inverse=True)
    return comp[inv]


def _convex_hull(pts: np.ndarray) -> np.ndarray:
    # Andrew's monotone chain; pts (N, 2).
    P = sorted(map(tuple, np.asarray(pts, float)))
    if len(P) < 3:
        return np.array(P)

    def half(seq):
        h = []
        for p in seq:
            while len(h) >= 2 and ((h[-1][0] - h[-2][0]) * (p[1] - h[-2][1]) - (h[-1][1] - h[-2][1]) * (p[0] - h[-2][0])) <= 0:
                h.pop()
            h.append(p)
        return h

    lo, up = half(P), half(P[::-1])
    return np.array(lo[:-1] + up[:-1])


def hand_mask(landmarks_px: Sequence[np.ndarray], shape: tuple[int, int], dilate_px: int = HAND_DILATE_PX,
              forearm: bool = True) -> np.ndarray:
    """``(H, W)`` bool mask of the hands: convex hull of each ``(21, 2)`` landmark set,
    grown by ``dilate_px`` pixels (landmarks sit inside the fingers, not on their edge),
    plus (``forearm``) a band along the forearm direction out to the image border."""
    from PIL import Image, ImageDraw

    H, W = shape
    im = Image.new("L", (W, H), 0)
    dr = ImageDraw.Draw(im)
    for lm in landmarks_px:
        hull = [tuple(p) for p in _convex_hull(lm)]
        if len(hull) >= 3:
            dr.polygon(hull, fill=1, outline=1)
            dr.line(hull + [hull[0]], fill=1, width=2 * dilate_px, joint="curve")
        if forearm and len(lm) == 21:
            # The forearm continues the middle-MCP -> wrist direction; mask a band of palm
            # width along it so the arm is not taken for the object.
            w0, m0 = np.asarray(lm[0], float), np.asarray(lm[9], float)
            dvec = w0 - m0
            L = np.linalg.norm(dvec)
            if L > 1:
                end = w0 + dvec / L * 3 * max(H, W)
                width = int(max(np.linalg.norm(np.subtract(lm[5], lm[17])), L) + 2 * dilate_px)
                dr.line([tuple(w0), tuple(end)], fill=1, width=width)
        for p in hull:
            dr.ellipse([p[0] - dilate_px, p[1] - dilate_px, p[0] + dilate_px, p[1] + dilate_px], fill=1)
    return np.asarray(im, dtype=bool)


def nearest_distance(a: np.ndarray, b: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """For each point of ``a (M, 3)``, the distance (m) to its nearest point in ``b (N, 3)``."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    if len(b) == 0:
        return np.full(len(a), np.inf)
    out = np.empty(len(a))
    for s in range(0, len(a), chunk):
        d2 = ((a[s:s + chunk, None, :] - b[None, :, :]) ** 2).sum(-1) if len(b) <= 20000 else None
        if d2 is None:  # keep memory bounded for big clouds
            d2 = np.stack([((b - p) ** 2).sum(-1).min() for p in a[s:s + chunk]])
            out[s:s + chunk] = np.sqrt(d2)
        else:
            out[s:s + chunk] = np.sqrt(d2.min(1))
    return out


@dataclass
class Contact:
    """First grasp of one hand.

    Attributes:
      frame: first frame index where at least ``MIN_TIPS`` fingertips touch the object
        (or the frame of closest approach when they never do, see ``touched``).
      point: ``(3,)`` grasp point g (m, base): the object point nearest the touching fingertips.
      tips_in_contact: how many fingertips touched in that frame.
      touched: False when the hand never met the test (the point is then a fallback).
    """

    frame: int
    point: np.ndarray
    tips_in_contact: int
    touched: bool


def near_tip_points(depth: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray, plane: tuple, not_hand: np.ndarray,
                    tips_px: np.ndarray, window_px: int = CONTACT_WINDOW_PX) -> np.ndarray:
    """Object candidate points around fingertips in one frame (the depth contact test's input).

    Args:
      depth: ``(H, W)`` m; K: ``(3, 3)``; T_base_cam: ``(4, 4)``; plane: ``(n, d)`` table
        in the base frame; not_hand: ``(H, W)`` bool, False on the hands;
      tips_px: ``(5, 2)`` fingertip pixels.
    Returns:
      ``(M, 3)`` base-frame points that are in a ``window_px`` square around a fingertip,
      off the hand mask and above the table.
    """
    from screwjax.video.lifting import backproject, transform_points

    H, W = depth.shape
    sel = np.zeros((H, W), bool)
    for u, v in np.asarray(tips_px):
        if np.isfinite(u) and np.isfinite(v):
            ui, vi = int(round(u)), int(round(v))
            sel[max(vi - window_px, 0):max(vi + window_px + 1, 0), max(ui - window_px, 0):max(ui + window_px + 1, 0)] = True
    sel &= not_hand & np.isfinite(depth) & (depth > 0)
    r, c = np.nonzero(sel)
    if len(r) == 0:
        return np.zeros((0, 3))
    P = transform_points(T_base_cam, backproject(np.stack([c, r], -1).astype(float), depth[r, c], K))
    return P[above_plane(P, plane[0], plane[1])]


def first_contact(tip_points: Sequence[Optional[np.ndarray]], candidates: Sequence[Optional[np.ndarray]],
                  contact_m: float = CONTACT_M, min_tips: int = MIN_TIPS) -> Optional[Contact]:
    """First frame where a hand meets the object (depth-based test near the fingertips).

    Args:
      tip_points: per frame ``(5, 3)`` fingertip positions (m, base; NaN rows allowed) or
        ``None`` when the hand is not usable in that frame.
      candidates: per frame ``(N_t, 3)`` object candidate points near the fingertips
        (above the table, off the hands; see :func:`near_tip_points`) or ``None``.
    Returns:
      :class:`Contact`: the first frame with ``min_tips`` fingertips within ``contact_m``
      of a candidate; failing that the frame of closest approach (``touched=False``);
      ``None`` when no frame has valid fingertips and candidates.
    """
    best = None
    for t, (tips, cand) in enumerate(zip(tip_points, candidates)):
        if tips is None or cand is None or len(cand) == 0:
            continue
        tips = np.asarray(tips)[np.all(np.isfinite(tips), 1)]
        if len(tips) == 0:
            continue
        d = nearest_distance(tips, cand)
        touch = d < contact_m
        if touch.sum() >= min_tips:
            c = tips[touch].mean(0)
            g = cand[np.argmin(((cand - c) ** 2).sum(1))]
            return Contact(t, g, int(touch.sum()), True)
        k = float(np.sort(d)[:min_tips].mean())
        if best is None or k < best[0]:
            c = tips[np.argsort(d)[:min_tips]].mean(0)
            best = (k, t, cand[np.argmin(((cand - c) ** 2).sum(1))])
    if best is None:
        return None
    return Contact(best[1], best[2], 0, False)


def fingertips(points21: np.ndarray) -> np.ndarray:
    """``(21, 3)`` landmarks -> ``(5, 3)`` fingertips (thumb, index, middle, ring, pinky)."""
    return np.asarray(points21)[list(FINGERTIPS)]
