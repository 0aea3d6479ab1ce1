#!/usr/bin/env python
"""From a real RGB-D human video to a screw action (paper section IV-A).

Reads a recording folder (color/NNNN.jpg, depth/NNNN.png in mm, camera.json with
intrinsics and camera_to_base), tracks both hands (MediaPipe by default), lifts the
wrists to 3D in the robot base frame, finds the grasp points and the object cloud, fits
the screw axis (screwjax.extract.fit_screw) and writes, in --out:

  screw_action.json  kind, s_hat, q (robot base frame, m), g_l, g_r, per-type scores,
                     frames used / dropped / interpolated with reasons
                     (loadable with screwjax.screw.ScrewAction.from_dict)
  cloud.npy          (2048, 3) float32 object points, base frame, metres
  demo.png           hand trajectories and the axis over the cloud (3D) and over the
                     first colour frame (projected)

Needs the video extra:  pip install -e ".[video]"
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def plot_result(res, path: Path, title: str = "") -> None:
    """Two panels: 3D cloud + wrist trajectories + axis (base frame), and the first colour
    frame with the same things projected through the camera."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from screwjax.video.lifting import project, transform_points

    rec = res.recording
    K, Tbc = rec.intrinsics.K, rec.camera_to_base
    Tcb = np.linalg.inv(Tbc)
    L, R = res.left.poses[:, :3, 3], res.right.poses[:, :3, 3]
    s = res.s_hat / np.linalg.norm(res.s_hat)
    # Draw the axis through the point of the line closest to the cloud centroid.
    c = res.cloud.mean(0).astype(float)
    q0 = res.q + np.dot(c - res.q, s) * s
    seg = np.stack([q0 - 0.15 * s, q0 + 0.15 * s])
    op = res.report.get("object_prior")
    fitted = None  # the fitted axis before the object prior moved it (same direction)
    if op and op["shift_m"] > 0:
        fitted = seg + (np.asarray(op["q_fitted"]) - res.q)
    fig = plt.figure(figsize=(13, 5.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.scatter(*res.cloud.T, s=1, c="0.6", label="object cloud")
    ax.plot(*L[res.left.usable].T, "-o", c="tab:blue", ms=3, label="left wrist")
    ax.plot(*R[res.right.usable].T, "-o", c="tab:orange", ms=3, label="right wrist")
    ax.plot(*seg.T, c="red", lw=3, label=f"axis ({res.kind})")
    if fitted is not None:
        ax.plot(*fitted.T, "--", c="red", lw=1.5, alpha=0.6, label="fitted axis, before the object prior")
    ax.scatter(*res.g_l, c="tab:blue", marker="*", s=150, label="g_l")
    ax.scatter(*res.g_r, c="tab:orange", marker="*", s=150, label="g_r")
    allp = np.concatenate([res.cloud, L[res.left.usable], R[res.right.usable], seg] + ([fitted] if fitted is not None else []))
    mid, half = (allp.max(0) + allp.min(0)) / 2, (allp.max(0) - allp.min(0)).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("x fwd (m)")
    ax.set_ylabel("y left (m)")
    ax.set_zlabel("z up (m)")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("robot base frame")
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.imshow(rec.color(0))

    def proj(P):
        Pc = transform_points(Tcb, P)
        return project(Pc, K)

    for P, col, nm in ((L, "tab:blue", "left"), (R, "tab:orange", "right")):
        ok = np.all(np.isfinite(P), 1)
        uv = proj(P[ok])
        ax2.plot(uv[:, 0], uv[:, 1], "-o", c=col, ms=3, label=f"{nm} wrist")
    uv = proj(res.cloud[::4].astype(float))
    ax2.scatter(uv[:, 0], uv[:, 1], s=0.5, c="lime", alpha=0.4)
    uv = proj(seg)
    ax2.plot(uv[:, 0], uv[:, 1], c="red", lw=3, label="axis")
    if fitted is not None:
        uv = proj(fitted)
        ax2.plot(uv[:, 0], uv[:, 1], "--", c="red", lw=1.5, alpha=0.6, label="fitted, before the object prior")
    for g, col in ((res.g_l, "tab:blue"), (res.g_r, "tab:orange")):
        u = proj(np.asarray(g)[None])[0]
        ax2.scatter([u[0]], [u[1]], marker="*", s=150, c=col, edgecolors="k")
    ax2.set_xlim(0, rec.intrinsics.width)
    ax2.set_ylim(rec.intrinsics.height, 0)
    ax2.legend(fontsize=7)
    ax2.set_title("first colour frame (projected)")
    dg = res.report["diagnostics"]
    fig.suptitle(f"{title}  kind={res.kind}  axis vs vertical {dg['angle_to_vertical_deg']:.1f} deg; "
                 f"frames used {len(res.used)}/{len(rec)}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def check_png(ap, args) -> None:
    """``--png``: a file name with a picture format matplotlib writes, in a writable place."""
    from matplotlib.backend_bases import FigureCanvasBase

    from screwjax.cli import require_writable
    if not args.png.strip():
        ap.error("--png: empty file name; give one like demo.png")
    kinds = FigureCanvasBase.get_supported_filetypes()
    ext = Path(args.png).suffix.lower().lstrip(".")
    if ext not in kinds:
        ap.error(f"--png {args.png}: unknown picture format {ext or '(no extension)'!r}; "
                 f"accepted: {', '.join(sorted(kinds))}")
    require_writable(ap, argparse.Namespace(png=args.out / args.png), png="file")


def main(argv=None) -> int:
    from screwjax.cli import path_arg
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", type=path_arg, help="recording folder (color/, depth/, camera.json)")
    ap.add_argument("--out", required=True, help="output directory (created if missing)")
    ap.add_argument("--seed", type=int, default=0, help="seed of RANSAC and cloud resampling (default 0)")
    ap.add_argument("--no-progress", action="store_true", help="hide the tqdm progress bars")
    ap.add_argument("--no-object-prior", action="store_true",
                    help="keep the fitted revolute axis even where it misses the object (by default it is moved "
                         "parallel to itself onto the object's surface; screwjax.video.pipeline.axis_onto_object)")
    ap.add_argument("--png", default="demo.png", help="name of the picture written in --out (default demo.png)")
    args = ap.parse_args(argv)
    from screwjax.cli import SEED_RANGE, require, require_writable, write_json
    require(ap, args, seed=SEED_RANGE)
    require_writable(ap, args, out="dir")
    args.out = Path(args.out)
    check_png(ap, args)

    from screwjax.video.recording import load_recording
    try:  # the whole folder, camera.json and every frame's header, before the hand tracker loads
        load_recording(args.folder)
    except ValueError as e:
        ap.error(str(e))

    from screwjax.video.pipeline import extract_demo

    try:
        res = extract_demo(args.folder, progress=not args.no_progress, seed=args.seed,
                           object_prior=not args.no_object_prior)
    except (ValueError, ImportError) as e:
        print(f"extract_demo: {e}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "screw_action.json", res.report)
    np.save(args.out / "cloud.npy", res.cloud.astype(np.float32))
    (args.out / args.png).parent.mkdir(parents=True, exist_ok=True)
    plot_result(res, args.out / args.png, title=args.folder.name)
    dg = res.report["diagnostics"]
    print(f"{args.folder.name}: kind={res.kind} scores={ {k: round(v, 3) for k, v in res.scores.items()} }")
    print(f"  s_hat={np.round(res.s_hat, 3).tolist()} q={np.round(res.q, 3).tolist()} (base, m)")
    print(f"  axis vs vertical {dg['angle_to_vertical_deg']:.1f} deg; to cloud centroid {dg['axis_to_cloud_centroid_m'] * 100:.1f} cm")
    nz = res.report.get("noise", {})
    if nz:
        print(f"  stated noise: sigma_pos {nz['sigma_pos_m'] * 1000:.1f} mm, sigma_rot {np.degrees(nz['sigma_rot_rad']):.1f} deg "
              f"(raw tracker, rotations smoothed over +-{nz['smooth_half_window']} frames); "
              f"fitted in the {nz.get('reference_hand', 'left')} hand's frame"
              + (" (held fixed at its mean pose)" if nz.get("reference_pose") == "fixed" else ""))
    op = res.report.get("object_prior")
    if op and op["shift_m"] > 0:
        print(f"  object prior: the fitted axis missed the object; moved {op['shift_m'] * 100:.1f} cm onto its surface "
              f"(fitted q={np.round(op['q_fitted'], 3).tolist()})")
    print(f"  frames used {len(res.used)}/{len(res.recording)}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
