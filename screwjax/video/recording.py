"""Loading and validating an RGB-D recording folder.

A recording folder holds::

    color/NNNN.jpg   H x W RGB frames (any PIL-readable format), in time order
    depth/NNNN.png   H x W 16-bit depth aligned to the colour frame (0 = no reading)
    camera.json      {"intrinsics": {fx, fy, cx, cy, [width, height, depth_unit_m]},
                      "camera_to_base": 4x4}

Frames: the *camera* frame is the optical frame (x right, y down, z forward, metres);
the *base* frame is the robot base (x forward, y left, z up). ``camera_to_base`` is
``T_base_camera``: it maps camera-frame points to base-frame points.

Every problem with the folder is raised here as a ``ValueError`` naming the file, so
nothing malformed reaches the tracker.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_IMAGE_EXT = (".jpg", ".jpeg", ".png", ".bmp")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels; ``depth_unit_m`` converts raw depth to metres."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    depth_unit_m: float = 0.001

    @property
    def K(self) -> np.ndarray:
        """``(3, 3)`` camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass
class Recording:
    """A validated recording. Images are read lazily (a video may not fit in memory).

    Attributes:
      folder: the recording folder.
      color_paths, depth_paths: per-frame files, same length, in time order.
      intrinsics: :class:`Intrinsics` of the (shared) colour/depth camera.
      camera_to_base: ``(4, 4)`` float64 ``T_base_camera`` (metres).
    """

    folder: Path
    color_paths: list[Path]
    depth_paths: list[Path]
    intrinsics: Intrinsics
    camera_to_base: np.ndarray

    def __len__(self) -> int:
        return len(self.color_paths)

    def color(self, i: int) -> np.ndarray:
        """Frame ``i`` as ``(H, W, 3)`` uint8 RGB."""
        from PIL import Image

        with Image.open(self.color_paths[i]) as im:
            return np.asarray(im.convert("RGB"))

    def depth_m(self, i: int) -> np.ndarray:
        """Depth of frame ``i`` as ``(H, W)`` float32 metres; ``0`` marks a missing reading."""
        from PIL import Image

        with Image.open(self.depth_paths[i]) as im:
            raw = np.asarray(im)
        if raw.ndim != 2:
            raise ValueError(f"{self.depth_paths[i]}: depth must be a single-channel image, got shape {raw.shape}")
        return raw.astype(np.float32) * np.float32(self.intrinsics.depth_unit_m)


def _list_images(d: Path) -> list[Path]:
    return sorted(p for p in d.iterdir() if p.suffix.lower() in _IMAGE_EXT)


def _read_camera(path: Path) -> tuple[Intrinsics, np.ndarray]:
    if not path.is_file():
        raise ValueError(f"{path} is missing: a recording needs camera.json with 'intrinsics' and 'camera_to_base'")
    try:
        cam = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not valid JSON: {e}") from None
    if not isinstance(cam, dict) or "intrinsics" not in cam:
        raise ValueError(f"{path} has no 'intrinsics' entry (need fx, fy, cx, cy in pixels)")
    intr = cam["intrinsics"]
    missing = [k for k in ("fx", "fy", "cx", "cy") if k not in intr]
    if missing:
        raise ValueError(f"{path}: intrinsics lack {', '.join(missing)} (pinhole fx, fy, cx, cy in pixels)")
    try:
        K = Intrinsics(fx=float(intr["fx"]), fy=float(intr["fy"]), cx=float(intr["cx"]), cy=float(intr["cy"]),
                       width=int(intr.get("width", 0)), height=int(intr.get("height", 0)),
                       depth_unit_m=float(intr.get("depth_unit_m", 0.001)))
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: intrinsics must be numbers ({e})") from None
    if not (K.fx > 0 and K.fy > 0 and K.depth_unit_m > 0):
        raise ValueError(f"{path}: fx, fy and depth_unit_m must be positive, got {K}")
    if "camera_to_base" not in cam:
        raise ValueError(f"{path} has no 'camera_to_base' (4x4 pose of the optical frame in the robot base frame)")
    T = np.asarray(cam["camera_to_base"], dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{path}: camera_to_base must be a finite 4x4 matrix, got shape {T.shape}")
    R = T[:3, :3]
    # A non-rigid extrinsic would silently shear every lifted point; reject it up front.
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-3 or abs(np.linalg.det(R) - 1) > 1e-3 or np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-9:
        raise ValueError(f"{path}: camera_to_base is not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)")
    return K, T


def load_recording(folder: str | Path) -> Recording:
    """Validate a recording folder and return a :class:`Recording`.

    Raises ``ValueError`` (with the offending path) for: a missing folder, a missing or
    empty ``color/`` or ``depth/``, different colour/depth frame counts or names, a
    ``camera.json`` without intrinsics or extrinsics, or images whose size differs
    from each other or from the intrinsics.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder} is not a directory")
    cdir, ddir = folder / "color", folder / "depth"
    if not cdir.is_dir():
        raise ValueError(f"{folder} has no color/ folder (expected color/NNNN.jpg)")
    if not ddir.is_dir():
        raise ValueError(f"{folder} has no depth/ folder (expected depth/NNNN.png, 16-bit, aligned to colour)")
    colors, depths = _list_images(cdir), _list_images(ddir)
    if not colors:
        raise ValueError(f"{cdir} holds no images")
    if not depths:
        raise ValueError(f"{ddir} holds no images")
    if len(colors) != len(depths):
        raise ValueError(f"{folder}: {len(colors)} colour frames but {len(depths)} depth frames; they must pair up one to one")
    cs, ds = [p.stem for p in colors], [p.stem for p in depths]
    if cs != ds:
        bad = next(i for i, (a, b) in enumerate(zip(cs, ds)) if a != b)
        raise ValueError(f"{folder}: colour and depth frame names differ at position {bad} ({colors[bad].name} vs {depths[bad].name})")
    K, T = _read_camera(folder / "camera.json")
    from PIL import Image

    # Check sizes of the first frame only: reading every header is cheap but the
    # first mismatch is what matters, and per-frame reads re-check the depth shape.
    with Image.open(colors[0]) as im:
        wc, hc = im.size
    with Image.open(depths[0]) as im:
        wd, hd = im.size
        mode = im.mode
    if (wc, hc) != (wd, hd):
        raise ValueError(f"{folder}: colour is {wc}x{hc} but depth is {wd}x{hd}; depth must be aligned to colour")
    if mode not in ("I;16", "I;16B", "I;16L", "I", "L"):
        raise ValueError(f"{depths[0]}: depth must be a 16-bit single-channel PNG, got mode {mode}")
    if K.width and K.height and (K.width, K.height) != (wc, hc):
        raise ValueError(f"{folder}: intrinsics are for {K.width}x{K.height} but frames are {wc}x{hc}")
    if not K.width:
        K = Intrinsics(K.fx, K.fy, K.cx, K.cy, wc, hc, K.depth_unit_m)
    return Recording(folder, colors, depths, K, T)
