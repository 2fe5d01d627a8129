"""The CPU time of a report's figures alone, drawn one after another in one process (as one
figure worker draws them), this code against an older commit, and whether they wrote the same
PNG bytes.

    .venv/bin/python benchmarks/bench_figures.py --store runs/paper
    .venv/bin/python benchmarks/bench_figures.py --store runs/paper --old 92e2d51 --repeat 3

For each code (``--old REF``: its ``src/`` extracted by ``git archive``, on PYTHONPATH) a first
process records the figure tasks the report of ``--store`` submits (the store is read and
analysed, nothing is drawn or written); then each repeat is a new process that imports what
the figure pool's forkserver imports (``floats.analysis._figure_warm``: matplotlib, and with
this code one figure of every kind drawn ahead) and draws every task, timing each with
``time.process_time``; old and new repeats interleave. Printed: per figure kind the count and
the mean CPU milliseconds (best repeat), the total, and how many PNGs' pixels differ between
old and new, per kind (decoded; the store and its report are not touched: figures go to a
temporary directory).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_report import _env, _extract  # noqa: E402 - old code from git, PYTHONPATH to it

_RECORD = r"""
import os, pickle, sys
os.environ["FLOATS_REPORT_CACHE"] = "0"
os.environ["FLOATS_REPORT_WORKERS"] = "1"
from concurrent.futures import Future
from floats.analysis import figures
from floats.analysis.build import build_report
tasks = []
def submit(self, task):
    tasks.append(task)
    fut = Future()
    fut.set_result(None)
    return fut
figures.FigurePool.submit = submit
try:
    build_report(sys.argv[1])
except Exception:  # the page cannot be written without figures: the tasks are recorded
    pass
with open(sys.argv[2], "wb") as f:
    pickle.dump(tasks, f)
"""

_DRAW = r"""
import json, pickle, sys, time
from dataclasses import replace
from pathlib import Path
import floats.analysis._figure_warm  # noqa: F401 - what the forkserver preloads
tasks = pickle.load(open(sys.argv[1], "rb"))
root, out = sys.argv[2], Path(sys.argv[3])
def move(v):
    if isinstance(v, Path) and str(v).startswith(root):
        return out / str(v)[len(root):].lstrip("/")
    return v
times = []
for t in tasks:
    t = replace(t, args=tuple(move(a) for a in t.args),
                kwargs={k: move(v) for k, v in t.kwargs.items()})
    t0 = time.process_time()
    t.run()
    times.append((t.name, time.process_time() - t0))
print(json.dumps(times))
"""


def _kind(name: str) -> str:
    for kind in ("rmse_vs_fou", "rmse_diff", "rmse_by_wind", "course", "membership",
                 "trajectory", "heatmap"):
        if name.startswith(kind):
            return kind
    return name


def _pixels(png: Path):
    """A PNG's mode, size, resolution and pixels (two encoders write the same pixels in other
    bytes)."""
    import numpy as np
    import PIL.Image

    with PIL.Image.open(png) as im:
        return im.mode, im.size, im.info.get("dpi"), np.asarray(im).tobytes()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", required=True, type=Path, help="experiment directory")
    ap.add_argument("--old", metavar="REF", help="also time this git commit's code")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    store = args.store.resolve()
    if not (store / "floats.sqlite").is_file():
        ap.error(f"--store: no floats store in {str(store)!r}")
    print(f"store {store}; load average {os.getloadavg()[0]:.2f}; best of {args.repeat}")
    with tempfile.TemporaryDirectory(prefix="floats-benchfig-") as tmp:
        tmp = Path(tmp)
        # the tasks are recorded from a copy: building a report rewrites the store's report
        # (its pages, and no figures, since none is drawn), which must stay as it is
        copy = tmp / "store"
        shutil.copytree(store, copy, ignore=shutil.ignore_patterns("report"))
        root = str(copy / "report")
        codes = [("new", None)]
        if args.old:
            (tmp / "old").mkdir()
            codes.insert(0, ("old", _extract(args.old, tmp / "old")))
        for label, src in codes:
            subprocess.run([sys.executable, "-c", _RECORD, str(copy), str(tmp / f"{label}.tasks")],
                           check=True, env=_env(src), stdout=subprocess.DEVNULL)
        runs: dict[str, list] = {label: [] for label, _ in codes}
        for i in range(args.repeat):
            for label, src in (codes if i % 2 == 0 else codes[::-1]):
                out = subprocess.run([sys.executable, "-c", _DRAW, str(tmp / f"{label}.tasks"),
                                      root, str(tmp / f"{label}-figures")], check=True,
                                     env=_env(src), capture_output=True, text=True).stdout
                runs[label].append(json.loads(out.strip().splitlines()[-1]))
        for label, _ in codes:
            best = min(runs[label], key=lambda r: sum(t for _, t in r))
            kinds: dict[str, list] = {}
            for name, t in best:
                kinds.setdefault(_kind(name), []).append(t)
            totals = sorted(sum(t for _, t in r) for r in runs[label])
            print(f"{label}: {len(best)} figures, {totals[0]:.2f} CPU-s best, "
                  f"{totals[len(totals) // 2]:.2f} median")
            for kind, ts in sorted(kinds.items()):
                print(f"  {kind:13s} {len(ts):3d} x {1e3 * sum(ts) / len(ts):6.1f} ms")
        if args.old:
            a, b = tmp / "old-figures", tmp / "new-figures"
            pngs = sorted(p.relative_to(a) for p in a.rglob("*.png"))
            differ = [str(p) for p in pngs
                      if not (b / p).is_file() or _pixels(a / p) != _pixels(b / p)]
            by_kind: dict[str, int] = {}
            for p in differ:
                by_kind[_kind(Path(p).name)] = by_kind.get(_kind(Path(p).name), 0) + 1
            print(f"PNGs: {len(pngs) - len(differ)} of {len(pngs)} the same pixels; differ: "
                  f"{', '.join(f'{k} {n}' for k, n in sorted(by_kind.items())) or 'none'}")
            old = min(sum(t for _, t in r) for r in runs["old"])
            new = min(sum(t for _, t in r) for r in runs["new"])
            print(f"new / old CPU (best): {new / old:.2f}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
