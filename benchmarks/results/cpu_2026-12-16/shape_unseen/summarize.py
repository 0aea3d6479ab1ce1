"""The session-12 tables: per-arm means over seeds for every bottle (TTA), and the paired
comparison of ``benchmarks/tta_table.py`` (pretrained - scratch) with "unseen" taken as the
size-varied bottles (instances 1-3) and as the shape-varied ones (4-6).
Usage: python summarize.py [DIR] (default: this folder; holding m1_S/eval.json and prim_S/eval.json)."""
import os, sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", ".."))
from tta_table import instance_means, paired, rows_of  # noqa: E402

d = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
means = {arm: instance_means(d, f"{arm}_*") for arm in ("m1", "prim")}
if not all(n for _, _, n in means.values()):
    sys.exit(f"no m1_S/eval.json or prim_S/eval.json under {d}")
names = means["m1"][0]
print("| arm | " + " | ".join(names) + " |\n|" + " --- |" * (len(names) + 1))
for arm, label in (("m1", "scratch"), ("prim", "primitives-pre")):
    print(f"| {label} (TTA, deg, cm) | " + " | ".join(f"{x:.2f}, {y:.2f}" for x, y in means[arm][1]) + " |")
for g, insts in {"sizes 1-3": (1, 2, 3), "shapes 4-6": (4, 5, 6)}.items():
    print(f"\nunseen = {g}; first = scratch, second = primitives-pretrained")
    print(paired(rows_of(d, "m1_*", insts), rows_of(d, "prim_*", insts)))
