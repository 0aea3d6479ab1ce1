"""The session-15 mask-bleed tables: session 12's nets (scratch m1_*, primitives-pretrained prim_*)
on exact masks (their session-12 eval.json) and on masks grown by 2 pixels (this folder's
eval_b2/, copied from run.sh's output), and nets trained on a bled demo, tested on bled masks
(train_b2/) and on exact ones (train_b2_exact/, run_c.sh); per-bottle
means over seeds with TTA, and each row's paired comparison pretrained against scratch.
Usage: python summarize.py (from anywhere)."""
import os, sys

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", ".."))
from tta_table import arm_tables  # noqa: E402

s12 = os.path.join(here, "..", "..", "cpu_2026-12-16", "shape_unseen")
rows = [("trained exact, tested exact (session 12)", s12),
        ("trained exact, tested bleed 2 px", os.path.join(here, "eval_b2")),
        ("trained bleed 2 px, tested bleed 2 px", os.path.join(here, "train_b2")),
        ("trained bleed 2 px, tested exact", os.path.join(here, "train_b2_exact"))]
print(arm_tables(rows, first_col="masks"))
