# Session 20: the paper-size M1 nets of seeds 0-21 (both arms, 8-turn TTA) against the paper's
# M1 row (<= 2.1 deg, <= 1 cm), measured two ways on the training bottle's 10 novel poses:
# against the truth, and against the net's own training label (the level-3 demo's fitted axis,
# carried to each pose). From the repository root:
#   python benchmarks/results/h200_2026-12-17b/s17/m1_vs_label.py
import glob, json
import numpy as np

DIRS = ("benchmarks/results/h100_2026-12-17/s12a", "benchmarks/results/h200_2026-12-17/s16",
        "benchmarks/results/h200_2026-12-17b/s17")
for arm in ("scratch", "pre"):
    rows = []
    for f in sorted(set(sum((glob.glob(f"{d}/{arm}/{arm}_*/eval.json") for d in DIRS), []))):
        d = json.load(open(f))
        t = d["per_instance"]["training object"]
        assert d["tta"] == 8, f
        rows.append((int(f.split("/")[-2].split("_")[1]), t["vs_label_deg"], t["vs_label_cm"],
                     t["axis_error_deg"], t["axis_error_cm"], d["label_vs_truth"]["deg"]))
    rows.sort()
    a = np.array([r[1:] for r in rows])
    met = lambda deg, cm: int(((deg <= 2.1) & (cm <= 1.0)).sum())
    print(f"{arm}: {len(rows)} nets, seeds {rows[0][0]}-{rows[-1][0]}")
    print(f"  against its own training label: mean {a[:, 0].mean():.2f} deg, {a[:, 1].mean():.2f} cm; "
          f"worst {a[:, 0].max():.2f} deg, {a[:, 1].max():.2f} cm; M1 row met by {met(a[:, 0], a[:, 1])} of {len(a)}")
    print(f"  against the truth:              mean {a[:, 2].mean():.2f} deg, {a[:, 3].mean():.2f} cm; "
          f"M1 row met by {met(a[:, 2], a[:, 3])} of {len(a)}")
    print(f"  the labels' own error against the truth: mean {a[:, 4].mean():.2f} deg "
          f"({a[:, 4].min():.2f}-{a[:, 4].max():.2f})")
