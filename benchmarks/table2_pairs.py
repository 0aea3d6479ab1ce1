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
import sys

from screwjax.cli import finite_number, read_json_object

CELLS = ("same object M1", "same object M2", "new object M2", "new object M3")


def _exit(msg: str):
    raise SystemExit(msg)


def _check(r) -> str:
    """What keeps ``r`` (a parsed file) from being a self_improve.json this script reads; '' if nothing."""
    if not isinstance(r, dict):
        return f"a JSON {type(r).__name__}, not an object"
    missing = [k for k in ("config", "stages", "table", "demo") if k not in r]
    if missing:
        return f"lacks {', '.join(missing)}"
    c, d, t, st = r["config"], r["demo"], r["table"], r["stages"]
    if not isinstance(c, dict) or [k for k in ("task", "seed", "epochs", "population") if k not in c]:
        return "config lacks " + (", ".join(k for k in ("task", "seed", "epochs", "population") if k not in c)
                                  if isinstance(c, dict) else "everything (not an object)")
    if not all(finite_number(c[k]) for k in ("seed", "epochs", "population")):
        return "config's seed, epochs and population must be finite numbers"
    if not isinstance(d, dict) or not finite_number(d.get("demo_axis_error_deg")):
        return "demo lacks the finite number demo_axis_error_deg"
    if not isinstance(t, dict) or [k for k in CELLS if not isinstance(t.get(k), str)]:
        return f"table must map {', '.join(CELLS)} to text"
    if not isinstance(st, list) or len(st) != len(CELLS):
        return f"stages must be a list of {len(CELLS)} stages"
    for i, x in enumerate(st):
        if not isinstance(x, dict) or not isinstance(x.get("success"), bool) or not all(
                finite_number(x.get(k)) for k in ("episodes", "init_axis_error_deg")):
            return f"stage {i} lacks success (true/false), episodes or init_axis_error_deg (finite numbers)"
    return ""


def load(paths, fail=_exit) -> list[dict]:
    """The runs of ``self_improve.json`` files; a file that is missing, a folder, not JSON or
    without what the table reads goes to ``fail`` (default: exit with the message)."""
    what = "a self_improve.json written by scripts/self_improve.py"
    runs = []
    for path in paths:
        try:
            r = read_json_object(path, what)
        except ValueError as e:
            fail(str(e))
        why = _check(r)
        if why:
            fail(f"{path}: not {what} ({why})")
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
    p.add_argument("files", nargs="+", help="self_improve.json files (written by scripts/self_improve.py)")
    print(table(load(p.parse_args(argv).files, fail=p.error)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
