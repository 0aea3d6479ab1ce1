#!/usr/bin/env python
"""Controlled noise study of screw-axis extraction (paper appendix, "Robustness to Noisy
Demonstrations"), vectorised with jax.vmap.

For each of three true axes (revolute bottle cap, prismatic zipper, revolute3d stirring)
the noise-free relative trajectory of the right hand in the left hand's frame is
generated with ``screw.screw_waypoints``; for each paper noise level 1-5 (positions
N(0, 1.0..3.0 cm) per component, orientations: a body-frame rotation vector with
N(0, 2.5..12.5 deg) per component, see ``screwjax/noise.py``) ``--trajectories`` noisy
copies are drawn and fitted. On the revolute case the paper's own method (per-frame matrix
log, averaged) runs on the same noisy trajectories.

Writes DIR/sweep_noise.json and DIR/sweep_noise.png and prints a table.

    python scripts/sweep_noise.py --out results/noise
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

# jax and the fits are imported where they run: --help and argument errors stay fast.
from screwjax.cli import exits_on_out_of_memory, path_arg  # noqa: E402

PAPER_DISTANCE_CM = [0.5, 0.8, 1.1, 1.7, 2.1]
PAPER_ANGLE_DEG = [4.0, 6.5, 9.4, 11.1, 13.1]


def true_setups(n_frames: int) -> dict:
    """Ground-truth axes and noise-free relative trajectories, all in the left-hand frame.

    revolute: bottle cap, vertical axis, right hand grasping the cap 4 cm off-axis with the
      gripper pointing down; theta = 0, 0.2, ..., 0.2 (n_frames - 1) rad (the authors'
      waypoints 0 -> 4.0 rad in 0.2 rad steps for n_frames = 21).
    prismatic: zipper, displacement 0, 0.015, ... m (authors' 0.015 m steps, 0.30 m for 21).
    revolute3d: stirring, 6 cm radius, one full turn spread over the frames, orientation fixed.
    """
    from screwjax import lie, screw
    k = np.arange(n_frames, dtype=np.float64)
    down = np.asarray(lie.rot_axis_angle(np.array([1.0, 0.0, 0.0]), math.pi))
    setups = {}
    s, q = np.array([0.0, 0.0, 1.0]), np.array([0.04, -0.03, 0.15])
    p0 = q + np.array([0.04, 0.0, 0.03])
    setups["revolute"] = (s, q, p0, 0.2 * k)
    s = np.array([1.0, 0.2, -0.1]) / np.linalg.norm([1.0, 0.2, -0.1])
    p0 = np.array([0.10, 0.05, 0.0])
    setups["prismatic"] = (s, p0, p0, 0.015 * k)
    s = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    q = np.array([0.25, 0.10, 0.05])
    e1 = np.cross(s, [1.0, 0.0, 0.0])
    p0 = q + 0.06 * e1 / np.linalg.norm(e1)
    setups["revolute3d"] = (s, q, p0, 2 * math.pi * k / (n_frames - 1))
    out = {}
    for kind, (s, q, p0, theta) in setups.items():
        T0 = np.asarray(lie.make_se3(down, p0))
        T = np.asarray(screw.screw_waypoints(screw.kind_code(kind), s, q, T0, theta))
        out[kind] = {"T": T, "s_hat": s, "q": q, "p0": p0, "theta": theta}
    return out


def _stats(x: np.ndarray) -> dict:
    """Mean and std over trajectories of an ``(levels, trajectories)`` array."""
    return {"mean": x.mean(1).tolist(), "std": x.std(1).tolist()}


def run_sweep(trajectories: int = 20, seed: int = 0, n_frames: int = 21,
              progress: bool = True) -> dict:
    """Run the whole study; returns the JSON-ready result dict (see docs/extraction.md)."""
    import jax
    import jax.numpy as jnp
    from tqdm import tqdm
    from screwjax import extract, metrics, noise, screw
    if trajectories < 1 or n_frames < 3:
        raise ValueError(f"need trajectories >= 1 and n_frames >= 3, got {trajectories}, {n_frames}")
    t_start = time.perf_counter()
    cfg = extract.FitConfig()
    setups = true_setups(n_frames)
    levels = noise.PAPER_LEVELS

    perturb = jax.jit(jax.vmap(noise.perturb_poses, in_axes=(0, None, None, None)))
    fit = jax.jit(jax.vmap(lambda T: extract.fit_kinds(T, cfg)))
    paper = jax.jit(jax.vmap(extract.fit_revolute_paper))
    paper_aligned = jax.jit(jax.vmap(lambda T: extract.fit_revolute_paper(T, align_signs=True)))

    key = jax.random.PRNGKey(seed)
    results = {}
    jobs = [(kind, li) for kind in setups for li in range(len(levels))]
    acc = {kind: {"s": [], "q": [], "kind": [], "ps": [], "pq": [], "as": [], "aq": []}
           for kind in setups}
    for kind, li in tqdm(jobs, desc="fitting", disable=not progress):
        st = setups[kind]
        key, sub = jax.random.split(key)
        keys = jax.random.split(sub, trajectories)
        T = jnp.asarray(st["T"], jnp.float32)
        Tn = perturb(keys, T, levels[li].sigma_pos, levels[li].sigma_rot)
        fits, scores = fit(Tn)
        chosen = np.asarray(jnp.argmax(scores, -1))
        f = fits[kind]  # error metrics use the fit of the true kind
        acc[kind]["s"].append(np.asarray(f.s_hat))
        acc[kind]["q"].append(np.asarray(f.q))
        acc[kind]["kind"].append(chosen)
        if kind == "revolute":
            ps, pq = paper(Tn)
            acc[kind]["ps"].append(np.asarray(ps))
            acc[kind]["pq"].append(np.asarray(pq))
            ps, pq = paper_aligned(Tn)
            acc[kind]["as"].append(np.asarray(ps))
            acc[kind]["aq"].append(np.asarray(pq))

    for kind, a in acc.items():
        st = setups[kind]
        s = np.stack(a["s"]).astype(np.float64)
        q = np.stack(a["q"]).astype(np.float64)
        ang = np.asarray(metrics.axis_angle_error_deg(s, st["s_hat"]))
        chosen = np.stack(a["kind"])
        code = screw.kind_code(kind)
        counts = [[int((c == j).sum()) for j in range(len(screw.KINDS))] for c in chosen]
        res = {"ours": {"angle_deg": _stats(ang)},
               "type_accuracy": (chosen == code).mean(1).tolist(),
               "type_counts": counts}
        if kind == "prismatic":
            # A prismatic line's position is arbitrary: only the direction is meaningful.
            res["ours"]["distance_cm"] = None
        else:
            dist = 100 * np.asarray(metrics.line_distance(s, q, st["s_hat"], st["q"]))
            off = 100 * np.asarray(metrics.offset_at_point(s, q, st["s_hat"], st["q"], st["p0"]))
            res["ours"]["distance_cm"] = _stats(dist)
            res["ours"]["offset_at_grasp_cm"] = _stats(off)
        if kind == "revolute":
            for name, ks, kq in (("paper_method", "ps", "pq"), ("paper_method_aligned", "as", "aq")):
                ps = np.stack(a[ks]).astype(np.float64)
                pq = np.stack(a[kq]).astype(np.float64)
                res[name] = {
                    "angle_deg": _stats(np.asarray(metrics.axis_angle_error_deg(ps, st["s_hat"]))),
                    "distance_cm": _stats(100 * np.asarray(metrics.line_distance(ps, pq, st["s_hat"], st["q"]))),
                    "offset_at_grasp_cm": _stats(100 * np.asarray(
                        metrics.offset_at_point(ps, pq, st["s_hat"], st["q"], st["p0"]))),
                }
        results[kind] = res

    runtime = time.perf_counter() - t_start
    out = {
        "machine": f"{os.cpu_count()}-core CPU ({platform.processor() or platform.machine()}), "
                   f"jax {jax.__version__}, backend {jax.default_backend()}",
        "runtime_s": runtime,
        "config": {
            "trajectories": trajectories, "seed": seed, "n_frames": n_frames,
            "noise": "p' = p + N(0, sigma_pos^2 I) in the left-hand frame; R' = R exp([n]), "
                     "n ~ N(0, sigma_rot^2 I) (body frame); independent frames",
            "fit": cfg._asdict(),
            "setups": {k: {"s_hat": v["s_hat"].tolist(), "q": v["q"].tolist(),
                           "p0": v["p0"].tolist(), "theta_first_last": [v["theta"][0], v["theta"][-1]]}
                       for k, v in setups.items()},
        },
        "kinds": list(screw.KINDS),
        "levels": [{"level": i + 1, "sigma_pos_cm": 100 * lv.sigma_pos,
                    "sigma_rot_deg": math.degrees(lv.sigma_rot)} for i, lv in enumerate(levels)],
        "paper_published": {"distance_cm": PAPER_DISTANCE_CM, "angle_deg": PAPER_ANGLE_DEG},
        "results": results,
    }
    out["acceptance"] = acceptance(out)
    return out


def acceptance(out: dict) -> dict:
    """The issue's acceptance checks on the revolute case and the type accuracy."""
    r = out["results"]["revolute"]
    ours_a = np.array(r["ours"]["angle_deg"]["mean"])
    ours_d = np.array(r["ours"]["distance_cm"]["mean"])
    pm_a = np.array(r["paper_method"]["angle_deg"]["mean"])
    pm_d = np.array(r["paper_method"]["distance_cm"]["mean"])
    pub_a = np.array(PAPER_ANGLE_DEG)[: len(ours_a)]
    pub_d = np.array(PAPER_DISTANCE_CM)[: len(ours_d)]
    al_a = np.array(r["paper_method_aligned"]["angle_deg"]["mean"])
    al_d = np.array(r["paper_method_aligned"]["distance_cm"]["mean"])
    checks = {
        "angle <= 0.5 x published": bool((ours_a <= 0.5 * pub_a).all()),
        "angle <= 0.4 x paper method": bool((ours_a <= 0.4 * pm_a).all()),
        "distance <= published": bool((ours_d <= pub_d).all()),
        "distance <= 0.6 x paper method": bool((ours_d <= 0.6 * pm_d).all()),
    }
    for kind, res in out["results"].items():
        checks[f"type accuracy {kind} level 5 >= 95%"] = bool(res["type_accuracy"][-1] >= 0.95)
    # Not part of the checks: the same ratios against the sign-aligned variant.
    info = {"angle / aligned paper method": (ours_a / al_a).round(3).tolist(),
            "distance / aligned paper method": (ours_d / al_d).round(3).tolist(),
            "angle / paper method": (ours_a / pm_a).round(3).tolist(),
            "distance / paper method": (ours_d / pm_d).round(3).tolist()}
    return {"checks": checks, "all_pass": all(checks.values()), "ratios": info}


def format_table(out: dict) -> str:
    """Plain-text tables of the sweep, paper numbers side by side."""
    n = out["config"]["trajectories"]
    lines = [f"Revolute (bottle cap), {n} noisy trajectories per level, mean +- std",
             "level  pos   orn  | angle err (deg)                  | axis distance (cm)               | offset@grasp (cm) | type",
             "       (cm) (deg) | paper pub  paper-method   ours   | paper pub  paper-method   ours   | paper-m.   ours   | acc"]
    r = out["results"]["revolute"]
    for i, lv in enumerate(out["levels"]):
        o, p = r["ours"], r["paper_method"]
        lines.append(
            f"  {lv['level']}   {lv['sigma_pos_cm']:4.1f} {lv['sigma_rot_deg']:5.1f} |"
            f"  {PAPER_ANGLE_DEG[i]:5.1f}   {p['angle_deg']['mean'][i]:5.2f}+-{p['angle_deg']['std'][i]:4.2f}"
            f"  {o['angle_deg']['mean'][i]:4.2f}+-{o['angle_deg']['std'][i]:4.2f} |"
            f"  {PAPER_DISTANCE_CM[i]:5.1f}   {p['distance_cm']['mean'][i]:5.2f}+-{p['distance_cm']['std'][i]:4.2f}"
            f"  {o['distance_cm']['mean'][i]:4.2f}+-{o['distance_cm']['std'][i]:4.2f} |"
            f" {p['offset_at_grasp_cm']['mean'][i]:5.2f}  {o['offset_at_grasp_cm']['mean'][i]:5.2f}  |"
            f" {100 * r['type_accuracy'][i]:3.0f}%")
    lines += ["", "Other kinds (ours): angle err (deg), axis distance (cm), joint-type accuracy",
              "level | prismatic angle    type | revolute3d angle   distance    type"]
    pr, r3 = out["results"]["prismatic"], out["results"]["revolute3d"]
    for i, lv in enumerate(out["levels"]):
        lines.append(
            f"  {lv['level']}   |   {pr['ours']['angle_deg']['mean'][i]:5.2f}+-{pr['ours']['angle_deg']['std'][i]:4.2f}"
            f"    {100 * pr['type_accuracy'][i]:3.0f}% |"
            f"  {r3['ours']['angle_deg']['mean'][i]:5.2f}+-{r3['ours']['angle_deg']['std'][i]:4.2f}"
            f"   {r3['ours']['distance_cm']['mean'][i]:4.2f}+-{r3['ours']['distance_cm']['std'][i]:4.2f}"
            f"   {100 * r3['type_accuracy'][i]:3.0f}%")
    al = r["paper_method_aligned"]
    lines += ["", "Paper method with sign-aligned s_k (charitable variant), same data:",
              "level | angle (deg)   distance (cm) | ours/aligned angle  distance"]
    for i, lv in enumerate(out["levels"]):
        lines.append(f"  {lv['level']}   | {al['angle_deg']['mean'][i]:5.2f}+-{al['angle_deg']['std'][i]:4.2f}"
                     f"  {al['distance_cm']['mean'][i]:4.2f}+-{al['distance_cm']['std'][i]:4.2f}  |"
                     f"   {out['acceptance']['ratios']['angle / aligned paper method'][i]:5.2f}"
                     f"          {out['acceptance']['ratios']['distance / aligned paper method'][i]:5.2f}")
    lines.append("")
    for name, ok in out["acceptance"]["checks"].items():
        lines.append(f"  [{'PASS' if ok else 'FAIL'}] {name}")
    lines.append(f"runtime {out['runtime_s']:.1f} s on {out['machine']}")
    return "\n".join(lines)


def plot(out: dict, path: Path) -> None:
    """Angle error, distance error and type accuracy against noise level."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lv = [d["level"] for d in out["levels"]]
    r = out["results"]["revolute"]
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    for a, metric, pub, unit in ((ax[0], "angle_deg", PAPER_ANGLE_DEG, "deg"),
                                 (ax[1], "distance_cm", PAPER_DISTANCE_CM, "cm")):
        a.plot(lv, pub[: len(lv)], "k--o", label="paper (published)")
        for name, style in (("paper_method", "s-"), ("paper_method_aligned", "d-"), ("ours", "o-")):
            m = np.array(r[name][metric]["mean"])
            sd = np.array(r[name][metric]["std"])
            a.errorbar(lv, m, yerr=sd, fmt=style, capsize=3,
                       label={"paper_method": "paper method, same data",
                              "paper_method_aligned": "paper method, sign-aligned",
                              "ours": "ours (ML)"}[name])
        if metric == "angle_deg":
            a.plot(lv, out["results"]["revolute3d"]["ours"][metric]["mean"], "^:", label="ours, revolute3d")
            a.plot(lv, out["results"]["prismatic"]["ours"][metric]["mean"], "v:", label="ours, prismatic")
        a.set_xlabel("noise level")
        a.set_ylabel(f"revolute axis error ({unit})" if metric != "angle_deg" else "axis angle error (deg)")
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    for kind, res in out["results"].items():
        ax[2].plot(lv, 100 * np.array(res["type_accuracy"]), "o-", label=kind)
    ax[2].set_ylim(0, 105)
    ax[2].set_xlabel("noise level")
    ax[2].set_ylabel("joint-type accuracy (%)")
    ax[2].legend(fontsize=8)
    ax[2].grid(alpha=0.3)
    fig.suptitle(f"Screw-axis extraction under noise ({out['config']['trajectories']} trajectories per level)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# Far beyond the paper's 20 a level; a count past int32 once aborted inside XLA.
MAX_TRAJECTORIES = 100_000


@exits_on_out_of_memory("lower --trajectories or --frames")
def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, type=path_arg, help="output directory (created if missing)")
    ap.add_argument("--trajectories", type=int, default=20, help="noisy trajectories per level (default 20)")
    ap.add_argument("--seed", type=int, default=0, help="PRNG seed (default 0)")
    ap.add_argument("--frames", type=int, default=21,
                    help="frames per trajectory (default 21: the authors' 20 waypoints plus the start)")
    ap.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = ap.parse_args(argv)
    if not 1 <= args.trajectories <= MAX_TRAJECTORIES:
        ap.error(f"--trajectories must be an integer in 1..{MAX_TRAJECTORIES:,}, got {args.trajectories}")
    if not 3 <= args.frames <= 10_000:
        ap.error(f"--frames must be an integer in 3..10000, got {args.frames}")
    from screwjax.cli import SEED_RANGE, require, require_writable, write_json
    require(ap, args, seed=SEED_RANGE)
    require_writable(ap, args, out="dir")
    args.out.mkdir(parents=True, exist_ok=True)
    out = run_sweep(args.trajectories, args.seed, args.frames, progress=not args.no_progress)
    write_json(args.out / "sweep_noise.json", out)
    plot(out, args.out / "sweep_noise.png")
    print(format_table(out))
    print(f"wrote {args.out / 'sweep_noise.json'} and {args.out / 'sweep_noise.png'}")
    return out


if __name__ == "__main__":
    main()
