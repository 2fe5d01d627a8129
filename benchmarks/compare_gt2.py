"""Counts of significant cells for T1 vs IT2 and T1 vs general type-2 (zSlices) in one
experiment, per T1 design, with the statistics of ``floats report`` (floats.analysis.analyse:
one-sided Mann-Whitney U, DNF ranked worst, alpha 0.0005, wind x FOU cells per course with
turns).

``floats report`` compares T1 with the ``it2`` arms only; this script runs the same analysis a
second time with the ``gt2`` arms in the IT2 role (one gt2 controller per FOU and design, e.g.
a single ``zslices`` value), so both counts come from the same code.

Run:  .venv/bin/python benchmarks/compare_gt2.py DIR     (DIR from `floats run` of a grid with
kind = "t1", "it2" and "gt2" controllers, e.g. benchmarks/grid_t1_it2_gt2.toml)
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("exp_dir", metavar="DIR")
    ap.add_argument("--alpha", type=float, default=0.0005)
    args = ap.parse_args(argv)

    from floats.analysis.cells import AnalysisConfig, analyse
    from floats.experiment.store import read_runs, read_spec

    runs = read_runs(args.exp_dir)
    spec = read_spec(args.exp_dir)
    course_defs = dict(spec.get("course_defs") or {})
    cfg = AnalysisConfig(alpha=args.alpha)
    ctl = runs["controller"]
    print(f"{args.exp_dir}: {ctl.size} runs; one-sided Mann-Whitney U, DNF ranked worst, "
          f"alpha {args.alpha:g}; cells = wind x FOU over every course with turns")
    print()
    head = (f"{'design':10} {'arm':22} {'cells':>6} {'better':>7} {'worse':>6} "
            f"{'better (Holm)':>14} {'worse (Holm)':>13} {'median RMSE':>12}")
    print(head)
    for design in sorted(set(runs["design"][ctl != "pid"].tolist())):
        mine = runs["design"] == design
        t1 = mine & (ctl == "t1")
        print(f"{design:10} {'T1':22} {'':>6} {'':>7} {'':>6} {'':>14} {'':>13} "
              f"{np.median(runs['rmse_deg'][t1]):12.2f}")
        for arm in ("it2", "gt2"):
            sel = mine & np.isin(ctl, ("t1", arm))
            if not (mine & (ctl == arm)).any():
                continue
            sub = {k: v[sel] for k, v in runs.items()}
            if arm == "gt2":
                labels = set(sub["label"][sub["controller"] == "gt2"].tolist())
                fous = sub["fou"][sub["controller"] == "gt2"]
                if len(labels) != len(set(fous.tolist())):
                    print(f"{design:10} gt2: more than one gt2 controller per FOU "
                          f"({', '.join(sorted(labels))}); skipped")
                    continue
                sub["controller"] = np.where(sub["controller"] == "gt2", "it2",
                                             sub["controller"])
            a = analyse(sub, cfg, course_defs=course_defs)
            c = a.counts
            row = [i for i in range(c["course"].size)
                   if c["course"][i] == "all courses with turns" and c["test"][i] == "ranksum"][0]
            name = "IT2"
            if arm == "gt2":
                label = sorted(set(runs["label"][mine & (ctl == "gt2")].tolist()))[0]
                name = f"GT2 zSlices K={label.split('-z')[1].split('-')[0].split('[')[0]}"
            arm_rmse = np.median(runs["rmse_deg"][mine & (ctl == arm)])
            print(f"{design:10} {name:22} {c['n_comparisons'][row]:6d} {c['better'][row]:7d} "
                  f"{c['worse'][row]:6d} {c['better_holm'][row]:14d} {c['worse_holm'][row]:13d} "
                  f"{arm_rmse:12.2f}")
    print()
    print("median RMSE (deg) per arm and FOU, all courses and winds of the grid:")
    for design in sorted(set(runs["design"][ctl != "pid"].tolist())):
        mine = runs["design"] == design
        fous = sorted({float(f) for f in runs["fou"][mine & (ctl != "t1")]})
        cells = []
        for arm in ("it2", "gt2"):
            vals = [np.median(runs["rmse_deg"][mine & (ctl == arm) & (runs["fou"] == f)])
                    if (mine & (ctl == arm) & (runs["fou"] == f)).any() else float("nan")
                    for f in fous]
            cells.append(f"{arm}: " + ", ".join(f"FOU {f:g} {v:.2f}" for f, v in zip(fous, vals)))
        print(f"  {design}: " + "; ".join(cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
