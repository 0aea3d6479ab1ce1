"""The session-15 mask-bleed tables: session 12's nets (scratch m1_*, primitives-pretrained prim_*)
on exact masks (their session-12 eval.json) and on masks grown by 2 pixels (this folder's
eval_b2/, copied from run.sh's output), and nets trained on a bled demo, tested on bled masks
(train_b2/) and on exact ones (train_b2_exact/, run_c.sh); per-bottle
means over seeds with TTA, and each row's paired comparison pretrained against scratch.
Usage: python summarize.py (from anywhere)."""
import os, sys

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", ".."))
from tta_table import instance_means, paired, rows_of  # noqa: E402

s12 = os.path.join(here, "..", "..", "cpu_2026-12-16", "shape_unseen")
rows = [("trained exact, tested exact (session 12)", s12),
        ("trained exact, tested bleed 2 px", os.path.join(here, "eval_b2")),
        ("trained bleed 2 px, tested bleed 2 px", os.path.join(here, "train_b2")),
        ("trained bleed 2 px, tested exact", os.path.join(here, "train_b2_exact"))]
print("TTA 8, mean over seeds (deg, cm)")
head = False
for label, root in rows:
    for arm, pat in (("scratch", "m1_*"), ("primitives-pre", "prim_*")):
        names, a, n = instance_means(root, pat)
        if not n:
            continue
        if not head:
            print("| masks | arm | " + " | ".join(names) + " | unseen mean |\n|" + " --- |" * (len(names) + 3))
            head = True
        u = a[1:].mean(0)
        print(f"| {label} | {arm} ({n}) | " + " | ".join(f"{x:.2f}, {y:.2f}" for x, y in a) + f" | {u[0]:.2f}, {u[1]:.2f} |")
for label, root in rows:
    first, second = rows_of(root, "m1_*"), rows_of(root, "prim_*")
    if len(first) >= 2 and len(second) >= 2:
        print(f"\n{label}: first = scratch, second = primitives-pre")
        print(paired(first, second))
