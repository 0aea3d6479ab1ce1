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
import math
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

        try:
            with Image.open(self.color_paths[i]) as im:
                return np.asarray(im.convert("RGB"))
        except OSError as e:  # a file whose header reads but whose data is cut short or corrupt
            raise ValueError(f"{self.color_paths[i]}: cannot decode the colour frame ({e})") from None

    def depth_m(self, i: int) -> np.ndarray:
        """Depth of frame ``i`` as ``(H, W)`` float32 metres; ``0`` marks a missing reading."""
        from PIL import Image

        try:
            with Image.open(self.depth_paths[i]) as im:
                raw = np.asarray(im)
        except OSError as e:
            raise ValueError(f"{self.depth_paths[i]}: cannot decode the depth frame ({e})") from None
        if raw.ndim != 2:
            raise ValueError(f"{self.depth_paths[i]}: depth must be a single-channel image, got shape {raw.shape}")
        return raw.astype(np.float32) * np.float32(self.intrinsics.depth_unit_m)


def _list_images(d: Path) -> list[Path]:
    paths = sorted(p for p in d.iterdir() if p.suffix.lower() in _IMAGE_EXT)
    for p in paths:
        if not p.is_file():
            raise ValueError(f"{p} is a folder, not an image; a frame must be a file "
                             f"({', '.join(_IMAGE_EXT)}): move or rename it")
    return paths


def _finite(path: Path, field: str, v, positive: bool = False) -> float:
    """``v`` (a JSON value) as a finite float, or ``ValueError`` naming ``path`` and ``field``."""
    what = "a finite number" + (" > 0" if positive else "")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{path}: {field} must be {what}, got {v!r}")
    try:
        x = float(v)
    except OverflowError:
        raise ValueError(f"{path}: {field} must be {what}, got a number too large for a float") from None
    if not math.isfinite(x) or (positive and x <= 0):
        raise ValueError(f"{path}: {field} must be {what}, got {v!r}")
    return x


def _size(path: Path, field: str, v) -> int:
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ValueError(f"{path}: {field} must be an integer >= 1 (pixels), got {v!r}")
    return v


def _read_camera(path: Path) -> tuple[Intrinsics, np.ndarray]:
    if not path.is_file():
        what = "is a folder" if path.is_dir() else "is missing"
        raise ValueError(f"{path} {what}: a recording needs camera.json with 'intrinsics' and 'camera_to_base'")
    from screwjax.cli import read_json_object
    cam = read_json_object(path, "camera.json with 'intrinsics' and 'camera_to_base'")
    if "intrinsics" not in cam:
        raise ValueError(f"{path} has no 'intrinsics' entry (need fx, fy, cx, cy in pixels)")
    intr = cam["intrinsics"]
    if not isinstance(intr, dict):
        raise ValueError(f"{path}: intrinsics must be an object {{fx, fy, cx, cy, [width, height, depth_unit_m]}}, "
                         f"got {type(intr).__name__} {intr!r:.60}")
    missing = [k for k in ("fx", "fy", "cx", "cy") if k not in intr]
    if missing:
        raise ValueError(f"{path}: intrinsics lack {', '.join(missing)} (pinhole fx, fy, cx, cy in pixels)")
    f = {k: _finite(path, f"intrinsics.{k}", intr[k], positive=k in ("fx", "fy")) for k in ("fx", "fy", "cx", "cy")}
    unit = _finite(path, "intrinsics.depth_unit_m", intr.get("depth_unit_m", 0.001), positive=True)
    if ("width" in intr) != ("height" in intr):
        raise ValueError(f"{path}: intrinsics give {'width' if 'width' in intr else 'height'} without "
                         f"{'height' if 'width' in intr else 'width'}; give both (pixels) or neither")
    w, h = ((_size(path, "intrinsics.width", intr["width"]), _size(path, "intrinsics.height", intr["height"]))
            if "width" in intr else (0, 0))
    K = Intrinsics(fx=f["fx"], fy=f["fy"], cx=f["cx"], cy=f["cy"], width=w, height=h, depth_unit_m=unit)
    if "camera_to_base" not in cam:
        raise ValueError(f"{path} has no 'camera_to_base' (4x4 pose of the optical frame in the robot base frame)")
    raw = cam["camera_to_base"]
    rows_ok = (isinstance(raw, list) and len(raw) == 4
               and all(isinstance(r, list) and len(r) == 4 for r in raw))
    if not rows_ok or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for r in raw for x in r):
        raise ValueError(f"{path}: camera_to_base must be a 4x4 matrix, a list of 4 rows of 4 numbers "
                         f"(T_base_camera, metres), got {json.dumps(raw)[:80]}")
    try:
        T = np.asarray(raw, dtype=np.float64)
    except OverflowError:
        T = np.full((4, 4), np.inf)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{path}: camera_to_base must be a finite 4x4 matrix, got {json.dumps(raw)[:80]}")
    R = T[:3, :3]
    # A non-rigid extrinsic would silently shear every lifted point; reject it up front.
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-3 or abs(np.linalg.det(R) - 1) > 1e-3 or np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-9:
        raise ValueError(f"{path}: camera_to_base is not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)")
    return K, T


def _header(path: Path, what: str) -> tuple[tuple[int, int], str]:
    """``(size (W, H), mode)`` of an image file from its header, or ``ValueError`` naming it."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            return im.size, im.mode
    except UnidentifiedImageError:
        raise ValueError(f"{path}: not a readable image (corrupt or not {what})") from None
    except OSError as e:
        raise ValueError(f"{path}: cannot be read as {what} ({e.strerror or e})") from None


def load_recording(folder: str | Path) -> Recording:
    """Validate a recording folder and return a :class:`Recording`.

    Raises ``ValueError`` (with the offending path) for: a missing folder, a missing or
    empty ``color/`` or ``depth/``, a folder named like a frame, different colour/depth frame
    counts or names, a ``camera.json`` that is not JSON, lacks intrinsics or extrinsics or holds
    a field of the wrong type or a non-finite number, an unreadable (corrupt) image, or images
    whose size differs from each other or from the intrinsics.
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
    # Every frame's header (cheap): a corrupt file or one frame of another size must be refused
    # here, naming the file, not as a traceback from the tracker or the lifting halfway through.
    (wc, hc), _ = _header(colors[0], "a colour image")
    for p in colors[1:]:
        size, _ = _header(p, "a colour image")
        if size != (wc, hc):
            raise ValueError(f"{p}: colour frame is {size[0]}x{size[1]} but {colors[0].name} is {wc}x{hc}; "
                             "every frame must have one size")
    for p in depths:
        (wd, hd), mode = _header(p, "a 16-bit depth PNG")
        if (wd, hd) != (wc, hc):
            raise ValueError(f"{p}: depth is {wd}x{hd} but colour is {wc}x{hc}; depth must be aligned to colour")
        if mode not in ("I;16", "I;16B", "I;16L", "I"):
            raise ValueError(f"{p}: depth must be a 16-bit single-channel PNG, got mode {mode}"
                             + (" (8 bits hold at most 255 depth units, 0.255 m in millimetres)" if mode == "L" else ""))
    if K.width and K.height and (K.width, K.height) != (wc, hc):
        raise ValueError(f"{folder}: intrinsics are for {K.width}x{K.height} but frames are {wc}x{hc}")
    if not K.width:
        K = Intrinsics(K.fx, K.fy, K.cx, K.cy, wc, hc, K.depth_unit_m)
    return Recording(folder, colors, depths, K, T)
