"""The session-14 depth-noise tables: session 12's nets (scratch m1_*, primitives-pretrained
prim_*) evaluated on exact clouds (their session-12 eval.json) and on clouds with 1 and 3 mm of
depth noise (this folder's n0.001/, n0.003/, copied from run.sh's output); per-bottle means over
seeds with TTA, and each noise level's paired comparison pretrained against scratch.
Usage: python summarize.py (from anywhere)."""
import os, sys

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", ".."))
from tta_table import arm_tables  # noqa: E402

s12 = os.path.join(here, "..", "..", "cpu_2026-12-16", "shape_unseen")
levels = [("exact (session 12)", s12), ("1 mm", os.path.join(here, "n0.001")), ("3 mm", os.path.join(here, "n0.003"))]
print(arm_tables(levels, first_col="noise"))
