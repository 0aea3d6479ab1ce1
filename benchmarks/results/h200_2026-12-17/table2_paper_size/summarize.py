"""Table II at paper size, scratch vs primitives-pretrained, from the self_improve.json files
here (session 16, one H200): python summarize.py > summary.txt"""
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
RUNS = {"open_bottle": ["si", "ob_s1", "ob_s2"], "insert_roll": ["ir_s0", "ir_s1", "ir_s2"]}  # seeds 0, 1, 2
CELLS = ("same object M1", "same object M2", "new object M2", "new object M3")
print("| task | seed (demo label vs truth) | arm | " + " | ".join(CELLS) + " | predicted axis error per stage (deg) |")
print("| --- | --- | --- | " + " | ".join("---" for _ in CELLS) + " | --- |")
total = {}
for task, runs in RUNS.items():
    for seed, run in enumerate(runs):
        for arm in ("scratch", "pre"):
            r = json.load(open(os.path.join(HERE, f"{run}_{arm}.json")))
            assert r["config"]["seed"] == seed and r["config"]["task"] == task
            assert bool(r["config"].get("pretrained")) == (arm == "pre")
            ok = [s["success"] for s in r["stages"]]
            total.setdefault(arm, []).extend(ok)
            print(f"| {task} | {seed} ({r['demo']['demo_axis_error_deg']:.1f}) | {arm} | "
                  + " | ".join(r["table"][c] for c in CELLS) + " | "
                  + ", ".join(f"{s['init_axis_error_deg']:.1f}" for s in r["stages"]) + " |")
for arm, ok in total.items():
    print(f"{arm}: {sum(ok)} of {len(ok)} stages succeed")
