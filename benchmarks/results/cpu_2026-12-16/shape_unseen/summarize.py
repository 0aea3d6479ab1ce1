"""The session-12 tables: per-arm means over seeds for every bottle (TTA), and the paired
comparison of ``benchmarks/tta_table.py`` (pretrained - scratch) with "unseen" taken as the
size-varied bottles (instances 1-3) and as the shape-varied ones (4-6).
Usage: python summarize.py DIR (holding m1_S/eval.json and prim_S/eval.json)."""
import glob, json, os, sys
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", ".."))
from tta_table import paired, rows_of  # noqa: E402

d = sys.argv[1]
evals = {arm: [json.load(open(f))["per_instance"] for f in glob.glob(os.path.join(d, f"{arm}_*", "eval.json"))]
         for arm in ("m1", "prim")}
if not all(evals.values()):
    sys.exit(f"no m1_S/eval.json or prim_S/eval.json under {d}")
names = list(evals["m1"][0])
print("| arm | " + " | ".join(names) + " |\n|" + " --- |" * (len(names) + 1))
for arm, label in (("m1", "scratch"), ("prim", "primitives-pre")):
    a = np.mean([[(v["axis_error_deg"], v["axis_error_cm"]) for v in pi.values()] for pi in evals[arm]], 0)
    print(f"| {label} (TTA, deg, cm) | " + " | ".join(f"{x:.2f}, {y:.2f}" for x, y in a) + " |")
for g, insts in {"sizes 1-3": (1, 2, 3), "shapes 4-6": (4, 5, 6)}.items():
    print(f"\nunseen = {g}; first = scratch, second = primitives-pretrained")
    print(paired(rows_of(d, "m1_*", insts), rows_of(d, "prim_*", insts)))
