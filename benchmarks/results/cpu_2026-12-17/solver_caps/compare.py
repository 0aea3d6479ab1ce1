"""Cells of success_region.py's grid whose success count differs from the scenes' own caps
(success_region_none): this folder's, or the folder given (python compare.py DIR)."""
import json
import pathlib
import sys

here = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(__file__).parent
base = json.loads((here / "success_region_none" / "success_region.json").read_text())["tasks"]
for d in sorted(here.glob("success_region_*_*")):
    r = json.loads((d / "success_region.json").read_text())["tasks"]
    diffs, total = [], 0
    for t in base:
        for cb, cr in zip(base[t]["cells"], r[t]["cells"]):
            total += 1
            if cb["successes"] != cr["successes"]:
                diffs.append(f"{t} {cb['angle_deg']:g} deg {cb['offset_cm']:g} cm: {cb['successes']} -> {cr['successes']}")
    true_ok = [t for t in base if r[t]["cells"][0]["successes"] == r[t]["cells"][0]["n"]]
    caps = d.name.removeprefix("success_region_").replace("_", ",")
    print(f"caps {caps}: {total - len(diffs)}/{total} cells unchanged; true action 12/12 on {len(true_ok)}/6 tasks"
          + ("".join(f"\n    {x}" for x in diffs)))
