"""The session-14 depth-noise tables: session 12's nets (scratch m1_*, primitives-pretrained
prim_*) evaluated on exact clouds (their session-12 eval.json) and on clouds with 1 and 3 mm of
depth noise (this folder's n0.001/, n0.003/, copied from run.sh's output); per-bottle means over
seeds with TTA, and each noise level's paired comparison pretrained against scratch.
Usage: python summarize.py (from anywhere)."""
import os, sys

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", ".."))
from tta_table import instance_means, paired, rows_of  # noqa: E402

s12 = os.path.join(here, "..", "..", "cpu_2026-12-16", "shape_unseen")
levels = [("exact (session 12)", s12), ("1 mm", os.path.join(here, "n0.001")), ("3 mm", os.path.join(here, "n0.003"))]
print("TTA 8, mean over seeds (deg, cm)")
for label, root in levels:
    for arm, pat in (("scratch", "m1_*"), ("primitives-pre", "prim_*")):
        names, a, n = instance_means(root, pat)
        if not n:
            continue
        if label == levels[0][0] and arm == "scratch":
            print("| noise | arm | " + " | ".join(names) + " | unseen mean |\n|" + " --- |" * (len(names) + 3))
        u = a[1:].mean(0)
        print(f"| {label} | {arm} ({n}) | " + " | ".join(f"{x:.2f}, {y:.2f}" for x, y in a) + f" | {u[0]:.2f}, {u[1]:.2f} |")
for label, root in levels:
    first, second = rows_of(root, "m1_*"), rows_of(root, "prim_*")
    if len(first) >= 2 and len(second) >= 2:
        print(f"\n{label}: first = scratch, second = primitives-pre")
        print(paired(first, second))
