#!/usr/bin/env python
"""Table II runs of ``scripts/self_improve.py``, scratch against pretrained, as one Markdown table.

    python benchmarks/table2_pairs.py RUN/self_improve.json [...]

Each file's own config says its task, seed and arm (``pretrained`` set or not), so the files
may be named anything. Prints one row per run, (epochs, episodes) to success per stage and
the predicted axis's angle error per stage, then per arm: stages that succeed and episodes
spent (a failed stage counts its whole budget, epochs x population), and per stage its
successes and mean predicted angle error.
"""
from __future__ import annotations

import argparse
import json
import sys

CELLS = ("same object M1", "same object M2", "new object M2", "new object M3")


def load(paths) -> list[dict]:
    runs = []
    for path in paths:
        r = json.load(open(path))
        if not all(k in r for k in ("config", "stages", "table", "demo")):
            raise SystemExit(f"{path}: not a self_improve.json (needs config, stages, table, demo)")
        c = r["config"]
        runs.append(dict(task=c["task"], seed=c["seed"], arm="pretrained" if c.get("pretrained") else "scratch",
                         label_deg=r["demo"]["demo_axis_error_deg"], table=r["table"], stages=r["stages"],
                         budget=c["epochs"] * c["population"]))
    return sorted(runs, key=lambda r: (r["task"], r["seed"], r["arm"] != "scratch"))


def table(runs: list[dict]) -> str:
    lines = ["| task | seed (demo label vs truth, deg) | arm | " + " | ".join(CELLS) + " | predicted (deg) |",
             "| --- | --- | --- | " + " | ".join("---" for _ in CELLS) + " | --- |"]
    for r in runs:
        lines.append(f"| {r['task']} | {r['seed']} ({r['label_deg']:.1f}) | {r['arm']} | "
                     + " | ".join(r["table"][c] for c in CELLS) + " | "
                     + ", ".join(f"{s['init_axis_error_deg']:.1f}" for s in r["stages"]) + " |")
    for arm in ("scratch", "pretrained"):
        mine = [r for r in runs if r["arm"] == arm]
        if not mine:
            continue
        ok = [s["success"] for r in mine for s in r["stages"]]
        episodes = sum(s["episodes"] if s["success"] else r["budget"] for r in mine for s in r["stages"])
        per = []
        for i, c in enumerate(CELLS):
            st = [r["stages"][i] for r in mine]
            per.append(f"{c} {sum(s['success'] for s in st)}/{len(st)} "
                       f"({sum(s['init_axis_error_deg'] for s in st) / len(st):.1f} deg)")
        lines.append(f"{arm}: {sum(ok)} of {len(ok)} stages succeed, {episodes} episodes; per stage "
                     f"(successes, mean predicted error): " + ", ".join(per))
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", help="self_improve.json files")
    print(table(load(p.parse_args(argv).files)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
