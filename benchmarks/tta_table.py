#!/usr/bin/env python
"""Plain vs test-time-augmented axis errors of several evaluated M1 nets, as a Markdown table.

    python benchmarks/tta_table.py benchmarks/results/cpu_2026-12-15/tta_m1_small

Reads every ``RUN/eval.json`` under the folder (written by ``scripts/evaluate.py --tta K``
with K > 1, which keeps the unturned prediction's errors as ``no_tta``) and prints, per run,
the training object's and the unseen instances' mean angle (deg) and line distance (cm)
against the true axis, without and with TTA, plus the mean over runs.

    python benchmarks/tta_table.py SCRATCH [SCRATCH2 ...] --paired PRETRAINED [PRETRAINED2 ...]

pairs the runs of two folders by the seed their names end in (``m1_3`` with ``prim_3``) and
prints, per error, both means, the mean paired difference (second minus first) with its
standard error, in how many pairs the second folder's run is better, and a one-sided sign
test's p-value: whether a gain is beyond the seed-to-seed spread.
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import sys
from typing import Optional, Sequence

import numpy as np

from screwjax.cli import finite_number, read_json_object


def _exit(msg: str):
    raise SystemExit(msg)


EVAL = "an eval.json written by scripts/evaluate.py"


def read_eval(path: str, plain: bool, fail=_exit) -> dict:
    """``path`` parsed, or ``fail`` (default: exit with the message) naming the file when it is
    a folder, unreadable, not JSON, or lacks the ``per_instance`` errors (and, with ``plain``,
    the ``tta`` K > 1 and each instance's ``no_tta`` errors) that the tables read."""
    try:
        r = read_json_object(path, EVAL)
    except ValueError as e:
        fail(str(e))
    tta = r.get("tta", 1)
    if isinstance(tta, bool) or not isinstance(tta, int):
        fail(f"{path}: tta is {tta!r}, expected an integer (evaluate.py --tta K); not {EVAL}?")
    if plain and tta < 2:
        fail(f"{path}: evaluated without --tta K > 1, so it holds no plain/TTA pair")
    pi = r.get("per_instance")
    if not isinstance(pi, dict) or not pi:
        fail(f"{path}: lacks per_instance (errors per evaluated object); not {EVAL} --tta K > 1")
    for name, v in pi.items():
        for x, where in ((v, ""), *(((v.get("no_tta") if isinstance(v, dict) else None, ".no_tta"),) if plain else ())):
            if not isinstance(x, dict) or not all(k in x and finite_number(x[k]) for k in ("axis_error_deg", "axis_error_cm")):
                fail(f"{path}: per_instance[{name!r}]{where} lacks the finite numbers axis_error_deg and axis_error_cm; "
                     f"expected {EVAL} --tta K > 1")
    if not (r.get("checkpoint_step") is None or finite_number(r["checkpoint_step"])) or not isinstance(r.get("label_vs_truth") or {}, dict):
        fail(f"{path}: checkpoint_step or label_vs_truth of the wrong type; expected {EVAL}")
    return r


def rows_of(root: str, runs: str = "*", unseen_instances: Optional[Sequence[int]] = None,
            fail=_exit) -> list[tuple]:
    """``(run, step, label_deg, 8 errors)`` per ``root/RUNS/eval.json``; errors in the order
    training plain (deg, cm), training TTA, unseen plain, unseen TTA. ``unseen_instances``
    (1-based, in evaluation order) restricts the unseen mean to those instances; default all.
    A malformed file goes to ``fail`` (:func:`read_eval`)."""
    out = []
    for path in sorted(glob.glob(os.path.join(root, runs, "eval.json"))):
        r = read_eval(path, True, fail)
        pi = r["per_instance"]
        first, *unseen = pi.values()
        if unseen_instances is not None:
            unseen = [unseen[i - 1] for i in unseen_instances]

        def pair(v, plain):
            x = v["no_tta"] if plain else v
            return x["axis_error_deg"], x["axis_error_cm"]

        errs = [*pair(first, True), *pair(first, False)]
        for plain in (True, False):
            errs += list(np.mean([pair(v, plain) for v in unseen], 0)) if unseen else [np.nan, np.nan]
        out.append((os.path.basename(os.path.dirname(path)), r.get("checkpoint_step"),
                    (r.get("label_vs_truth") or {}).get("deg"), *errs))
    return out


def instance_means(root: str, runs: str = "*", fail=_exit) -> tuple[list[str], np.ndarray, int]:
    """Per evaluated instance, the TTA errors' mean over the runs ``root/RUNS/eval.json``:
    ``(instance names, (I, 2) [deg, cm], number of runs)``; no runs: ``([], empty, 0)``."""
    evals = [read_eval(p, False, fail)["per_instance"]
             for p in sorted(glob.glob(os.path.join(root, runs, "eval.json")))]
    if not evals:
        return [], np.zeros((0, 2)), 0
    errs = [[(v["axis_error_deg"], v["axis_error_cm"]) for v in pi.values()] for pi in evals]
    return list(evals[0]), np.mean(errs, 0), len(evals)


COLUMNS = ("training plain deg", "training plain cm", "training TTA deg", "training TTA cm",
           "unseen plain deg", "unseen plain cm", "unseen TTA deg", "unseen TTA cm")


def _seed_of(run: str) -> str:
    return run.rsplit("_", 1)[-1]


def paired(first: list[tuple], second: list[tuple]) -> str:
    """Markdown: per error column, the paired comparison of ``second`` against ``first``
    (rows of :func:`rows_of`, matched by the seed their run names end in)."""
    for rows in (first, second):  # folders of one arm from two sessions must not both hold a seed
        names = [_seed_of(r[0]) for r in rows]
        if len(set(names)) < len(names):
            raise SystemExit(f"--paired: seed(s) {sorted({k for k in names if names.count(k) > 1})} "
                             "appear in more than one run of an arm")
    a = {_seed_of(r[0]): np.asarray(r[3:], float) for r in first}
    b = {_seed_of(r[0]): np.asarray(r[3:], float) for r in second}
    seeds = sorted(set(a) & set(b), key=lambda k: (len(k), k))  # 2 before 10
    if len(seeds) < 2:
        raise SystemExit(f"--paired: need at least 2 seeds present in both folders, found {seeds}")
    A, B = np.stack([a[k] for k in seeds]), np.stack([b[k] for k in seeds])
    n, d = len(seeds), B - A
    lines = [f"paired over seeds {', '.join(seeds)} (n = {n}); difference = second - first",
             "| error | first | second | difference (+- s.e.) | second better | sign test p (one-sided) |",
             "| --- | --- | --- | --- | --- | --- |"]
    for j, name in enumerate(COLUMNS):
        wins = int(np.sum(d[:, j] < 0))
        p = sum(math.comb(n, k) for k in range(wins, n + 1)) / 2 ** n
        lines.append(f"| {name} | {A[:, j].mean():.2f} | {B[:, j].mean():.2f} | {d[:, j].mean():+.2f} "
                     f"(+- {d[:, j].std(ddof=1) / math.sqrt(n):.2f}) | {wins}/{n} | {p:.2f} |")
    return "\n".join(lines)


ARMS = (("scratch", "m1_*"), ("primitives-pre", "prim_*"))


def arm_tables(conditions: list[tuple[str, str]], arms=ARMS, first_col: str = "condition") -> str:
    """Markdown for results scripts that compare arms under several conditions: per condition
    ``(label, root folder)`` and arm ``(name, run pattern)`` the per-instance TTA means over the
    runs (:func:`instance_means`, plus the unseen instances' mean), then per condition the
    paired comparison of the second arm against the first (:func:`paired`)."""
    lines = ["TTA 8, mean over seeds (deg, cm)"]
    for label, root in conditions:
        for arm, pat in arms:
            names, a, n = instance_means(root, pat)
            if not n:
                continue
            if len(lines) == 1:
                lines.append(f"| {first_col} | arm | " + " | ".join(names) + " | unseen mean |\n|"
                             + " --- |" * (len(names) + 3))
            u = a[1:].mean(0)
            lines.append(f"| {label} | {arm} ({n}) | " + " | ".join(f"{x:.2f}, {y:.2f}" for x, y in a)
                         + f" | {u[0]:.2f}, {u[1]:.2f} |")
    for label, root in conditions:
        first, second = rows_of(root, arms[0][1]), rows_of(root, arms[1][1])
        if len(first) >= 2 and len(second) >= 2:
            lines.append(f"\n{label}: first = {arms[0][0]}, second = {arms[1][0]}")
            lines.append(paired(first, second))
    return "\n".join(lines)


def _rows_or_exit(folders: Sequence[str], fail=_exit) -> list[tuple]:
    rows = []
    for folder in folders:
        if not os.path.isdir(folder):
            fail(f"{folder}: {'is a file' if os.path.exists(folder) else 'no such folder'}; give a folder "
                 f"holding RUN/eval.json files (scripts/evaluate.py --tta K > 1)")
        found = rows_of(folder, fail=fail)
        if not found:
            fail(f"{folder}: no */eval.json found (scripts/evaluate.py --tta K > 1 writes RUN/eval.json)")
        rows += found
    return rows


class Refused(SystemExit):
    """argparse's usage error (exit status 2) that keeps its message as its text."""

    def __init__(self, msg: str):
        super().__init__(2)
        self.msg = msg

    def __str__(self) -> str:
        return self.msg


def _parser_fail(p):
    """``fail`` for main: argparse's usage and message on stderr, exit status 2."""
    def fail(msg):
        try:
            p.error(msg)
        except SystemExit:
            raise Refused(msg) from None
    return fail


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", nargs="+", help="folder(s) holding RUN/eval.json files (several: one arm's runs "
                                             "split over sessions or machines)")
    p.add_argument("--paired", metavar="FOLDER", nargs="+", help="second arm's folder(s), compared seed by seed")
    args = p.parse_args(argv)
    fail = _parser_fail(p)
    rows = _rows_or_exit(args.folder, fail)
    if args.paired:
        print(paired(rows, _rows_or_exit(args.paired, fail)))
        return 0
    k = json.load(open(sorted(glob.glob(os.path.join(args.folder[0], "*", "eval.json")))[0]))["tta"]
    # "-": no unseen instance was evaluated (evaluate.py --synthetic/--demo-dir of one object).
    cell = lambda d, c: "-" if not (math.isfinite(d) and math.isfinite(c)) else f"{d:.2f} deg, {c:.2f} cm"  # noqa: E731
    lab = lambda x: "-" if x is None else f"{x:.2f}"  # noqa: E731
    print(f"| run | step | label vs truth (deg) | training object, plain | training object, TTA {k} "
          f"| unseen mean, plain | unseen mean, TTA {k} |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, step, label, *e in rows:
        print(f"| {name} | {step} | {lab(label)} | {cell(*e[0:2])} | {cell(*e[2:4])} | {cell(*e[4:6])} | {cell(*e[6:8])} |")
    m = np.mean([r[3:] for r in rows], 0)
    print(f"| mean of {len(rows)} | | | {cell(*m[0:2])} | {cell(*m[2:4])} | {cell(*m[4:6])} | {cell(*m[6:8])} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
