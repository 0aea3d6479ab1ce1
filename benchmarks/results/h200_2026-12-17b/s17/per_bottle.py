"""Per-bottle means and paired differences (pretrained - scratch, with TTA) of the paper-size
M1 nets, seeds 0-21, and how the paper's M1 row (training bottle <= 2.1 deg and <= 1 cm)
depends on the demo label's own error. From the repository root:
    python benchmarks/results/h200_2026-12-17b/s17/per_bottle.py > benchmarks/results/h200_2026-12-17b/s17/per_bottle.txt
"""
import glob, json, os, re
import numpy as np

R = "benchmarks/results"
ARMS = {arm: [f"{R}/h100_2026-12-17/s12a/{arm}", f"{R}/h200_2026-12-17/s16/{arm}", f"{R}/h200_2026-12-17b/s17/{arm}"]
        for arm in ("scratch", "pre")}
runs = {}
for arm, roots in ARMS.items():
    for root in roots:
        for f in glob.glob(f"{root}/*/eval.json"):
            runs[arm, int(re.search(r"_(\d+)$", os.path.dirname(f)).group(1))] = json.load(open(f))
seeds = sorted({s for _, s in runs})
assert all((a, s) in runs for a in ARMS for s in seeds), "an arm lacks a seed"
insts = list(runs["scratch", seeds[0]]["per_instance"])
print(f"seeds {seeds[0]}-{seeds[-1]} (n = {len(seeds)}), 8-turn TTA, mean angle (deg) / line distance (cm)")
print("| bottle | scratch | pretrained | pre - scratch deg (+- s.e.) | pre better (deg) | pre - scratch cm | pre better (cm) |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for i in insts:
    v = {a: np.array([[runs[a, s]["per_instance"][i]["axis_error_deg"], runs[a, s]["per_instance"][i]["axis_error_cm"]]
                      for s in seeds]) for a in ARMS}
    d = v["pre"] - v["scratch"]
    print(f"| {i} | {v['scratch'][:, 0].mean():.2f} / {v['scratch'][:, 1].mean():.2f} | {v['pre'][:, 0].mean():.2f} / "
          f"{v['pre'][:, 1].mean():.2f} | {d[:, 0].mean():+.2f} (+- {d[:, 0].std(ddof=1) / np.sqrt(len(d)):.2f}) | "
          f"{(d[:, 0] < 0).sum()}/{len(d)} | {d[:, 1].mean():+.2f} | {(d[:, 1] < 0).sum()}/{len(d)} |")
label = np.array([runs["scratch", s]["label_vs_truth"]["deg"] for s in seeds])
print("\ndemo label's error against the true axis (deg), by seed:", " ".join(f"{x:.1f}" for x in label))
for a in ARMS:
    met = np.array([runs[a, s]["axis_error_deg"] <= 2.1 and runs[a, s]["axis_error_cm"] <= 1.0 for s in seeds])
    print(f"{a}: M1 row met by {met.sum()} of {len(seeds)}; label < 2 deg: {met[label < 2].sum()} of {(label < 2).sum()}, "
          f"label >= 2 deg: {met[label >= 2].sum()} of {(label >= 2).sum()}")
