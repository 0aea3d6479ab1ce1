"""Per-arm means (TTA and plain) over seeds for the training bottle, the size-varied unseen
bottles (instances 1-3) and the shape-varied ones (4-6), and paired differences
(pretrained - scratch, mean +- standard error, how many seeds the pretrained net is better).
Usage: python summarize.py DIR (holding m1_S/eval.json and prim_S/eval.json)."""
import glob, json, os, sys
import numpy as np

d = sys.argv[1]
groups = {"training": lambda k: k == "training object",
          "sizes 1-3": lambda k: k.startswith("instance") and int(k.split()[1]) <= 3,
          "shapes 4-6": lambda k: k.startswith("instance") and int(k.split()[1]) >= 4}
res = {}
for arm in ("m1", "prim"):
    for f in sorted(glob.glob(os.path.join(d, f"{arm}_*", "eval.json"))):
        seed = int(os.path.basename(os.path.dirname(f)).split("_")[1])
        pi = json.load(open(f))["per_instance"]
        row = {}
        for g, sel in groups.items():
            ks = [k for k in pi if sel(k)]
            row[g] = dict(tta=(np.mean([pi[k]["axis_error_deg"] for k in ks]), np.mean([pi[k]["axis_error_cm"] for k in ks])),
                          plain=(np.mean([pi[k]["no_tta"]["axis_error_deg"] for k in ks]),
                                 np.mean([pi[k]["no_tta"]["axis_error_cm"] for k in ks])))
        res.setdefault(arm, {})[seed] = row
seeds = sorted(set(res.get("m1", {})) & set(res.get("prim", {})))
if not seeds:
    sys.exit(f"no seed with both m1_S/eval.json and prim_S/eval.json under {d}")
print(f"paired seeds: {seeds}")
print("| arm | " + " | ".join(f"{g} TTA (deg, cm)" for g in groups) + " | " + " | ".join(f"{g} plain" for g in groups) + " |")
print("| --- " * (1 + 2 * len(groups)) + "|")
for arm, name in (("m1", "scratch"), ("prim", "primitives-pre")):
    cells = []
    for mode in ("tta", "plain"):
        for g in groups:
            a = np.array([res[arm][s][g][mode] for s in seeds])
            cells.append(f"{a[:, 0].mean():.2f}, {a[:, 1].mean():.2f}")
    print(f"| {name} | " + " | ".join(cells) + " |")
print("\npaired, pretrained - scratch (deg): mean +- s.e., pretrained better in")
for mode in ("tta", "plain"):
    for g in groups:
        dd = np.array([res["prim"][s][g][mode][0] - res["m1"][s][g][mode][0] for s in seeds])
        se = dd.std(ddof=1) / np.sqrt(len(dd)) if len(dd) > 1 else float("nan")
        print(f"  {mode:5s} {g:10s} {dd.mean():+.2f} +- {se:.2f}  ({int((dd < 0).sum())}/{len(dd)})")
