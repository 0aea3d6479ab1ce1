"""Depth noise of the paper's own head camera (Orbbec Astra S), from the four shared recordings.

Scratch diagnostic (session 14), numpy only: what noise should the simulated depth camera add
so that its clouds look like the real ones? Two estimates per recording, binned by depth:
  temporal: per-pixel std over the frames, on pixels valid in every frame whose depth never
    moves by more than 15 mm (static scene; the hands are excluded by that bound);
  spatial: rms residual of a plane fitted to each 9x9 patch of the first frame (all pixels
    valid; the 25th percentile over patches, so that edges and curved surfaces do not count).
Run: python probe.py ../../../../../shared/data/screwmimic_demos
"""
import glob, json, os, sys
import numpy as np
from PIL import Image

root = sys.argv[1]
bins = [(0.5, 0.8), (0.8, 1.0), (1.0, 1.2), (1.2, 1.6)]
for rec in sorted(os.listdir(root)):
    d = os.path.join(root, rec)
    if not os.path.isdir(d):
        continue
    cam = json.load(open(os.path.join(d, "camera.json")))["intrinsics"]
    D = np.stack([np.asarray(Image.open(f), np.float64) for f in sorted(glob.glob(os.path.join(d, "depth", "*.png")))]) / 1000.0
    valid = (D > 0).all(0)
    static = valid & (D.max(0) - D.min(0) < 0.015)
    tstd, mean = D.std(0, ddof=1), D.mean(0)
    # spatial: 9x9 patches of frame 0 back-projected to camera coordinates
    z0 = D[0]
    H, W = z0.shape
    v, u = np.mgrid[0:H, 0:W]
    X = (u - cam["cx"]) / cam["fx"] * z0
    Y = (v - cam["cy"]) / cam["fy"] * z0
    res, zc = [], []
    k = 9
    for i in range(0, H - k, k):
        for j in range(0, W - k, k):
            z = z0[i:i + k, j:j + k].ravel()
            if (z <= 0).any():
                continue
            A = np.c_[X[i:i + k, j:j + k].ravel(), Y[i:i + k, j:j + k].ravel(), np.ones(k * k)]
            coef, *_ = np.linalg.lstsq(A, z, rcond=None)
            res.append(np.sqrt(np.mean((A @ coef - z) ** 2)))
            zc.append(z.mean())
    res, zc = np.array(res), np.array(zc)
    print(f"{rec}: {len(D)} frames, static pixels {static.sum()}, patches {len(res)}")
    for lo, hi in bins:
        m = static & (mean >= lo) & (mean < hi)
        p = (zc >= lo) & (zc < hi)
        t = f"temporal median std {1000 * np.median(tstd[m]):.1f} mm (n={m.sum()})" if m.sum() > 100 else "temporal -"
        s = f"spatial p25 rms {1000 * np.percentile(res[p], 25):.1f} mm, median {1000 * np.median(res[p]):.1f} mm (n={p.sum()})" if p.sum() > 20 else "spatial -"
        print(f"  {lo:.1f}-{hi:.1f} m: {t}; {s}")
    # depth quantisation: the distinct depth steps near 1 m
    vals = np.unique(D[0][(D[0] > 0.95) & (D[0] < 1.05)])
    if len(vals) > 1:
        print(f"  distinct readings 0.95-1.05 m: {len(vals)}, median step {1000 * np.median(np.diff(vals)):.1f} mm")
