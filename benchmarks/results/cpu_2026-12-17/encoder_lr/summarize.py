"""The session-13 tables: per-arm means over seeds for every bottle (TTA), and the paired
comparison of ``benchmarks/tta_table.py`` of each arm against session 12's scratch nets (same
size, clean labels, seeds and evaluation; unseen = all six unseen bottles).
Usage: python summarize.py (from anywhere; reads this folder and ../../cpu_2026-12-16/shape_unseen)."""
import os, sys

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", ".."))
from tta_table import instance_means, paired, rows_of  # noqa: E402

s12 = os.path.join(here, "..", "..", "cpu_2026-12-16", "shape_unseen")
arms = [("scratch (session 12)", s12, "m1_*"), ("primitives-pre, full rate (session 12)", s12, "prim_*"),
        ("primitives-pre, encoder x 0.1", here, "enc01_*"), ("primitives-pre, encoder frozen", here, "enc0_*")]
table = []
for label, root, pat in arms:
    got, a, n = instance_means(root, pat)
    if not n:
        continue
    names, unseen = got, a[1:].mean(0)
    table.append(f"| {label} ({n} seeds) | " + " | ".join(f"{x:.2f}, {y:.2f}" for x, y in a)
                 + f" | {unseen[0]:.2f}, {unseen[1]:.2f} |")
print("TTA 8, mean over seeds (deg, cm)\n| arm | " + " | ".join(names) + " | unseen mean |\n|"
      + " --- |" * (len(names) + 2))
print("\n".join(table))
first = rows_of(s12, "m1_*")
for label, root, pat in arms[1:]:
    rows = rows_of(root, pat)
    if len(rows) >= 2:
        print(f"\nfirst = scratch, second = {label}")
        print(paired(first, rows))
