"""``floats report`` and ``floats reproduce``: the study's statistics, tables, figures, report."""

from __future__ import annotations

import sys


def _analysis_options(p) -> None:
    p.add_argument("--fou", type=float, metavar="F",
                   help="FOU size of the fixed-FOU table and figure (default: the most often best)")
    p.add_argument("--alpha", type=float, default=0.0005, metavar="A",
                   help="significance threshold on one-sided p (default 0.0005)")
    p.add_argument("--test", choices=("ranksum", "signedrank"), default="ranksum",
                   help="test behind verdicts, markers and summary (both are always tabled)")
    p.add_argument("--dnf", choices=("worst", "rmse"), default="worst",
                   help="DNF runs in the tests: rank worst (default) or by sailed-part RMSE")
    p.add_argument("--svg", action="store_true",
                   help="every figure as SVG too, besides the PNG (about a third more time)")


def _analysis_cmd_report(args) -> int:
    from floats.analysis.build import build_report

    def notify(line: str) -> None:  # what it does, at once (on a terminal and piped)
        print(f"floats report: {line}", file=sys.stderr, flush=True)

    rep = build_report(args.dir, fou=args.fou, alpha=args.alpha, test=args.test, dnf=args.dnf,
                       svg=args.svg, progress=False if args.quiet else None,
                       notify=None if args.quiet else notify)
    print(f"report: {rep.index}")
    return 0


def _analysis_cmd_reproduce(args) -> int:
    from floats.analysis.build import reproduce
    from floats.experiment.progress import ProgressReporter

    reporter = ProgressReporter(sys.stderr, enabled=not args.quiet)

    def notify(line: str) -> None:  # what it does, at once (on a terminal and piped)
        reporter.close()
        print(f"floats reproduce: {line}", file=sys.stderr, flush=True)

    try:
        run, rep = reproduce(args.out, preset=args.preset, executor=args.executor,
                             workers=args.workers, scheduler=args.scheduler, progress=reporter,
                             fou=args.fou, alpha=args.alpha, test=args.test, dnf=args.dnf,
                             svg=args.svg, notify=None if args.quiet else notify)
    finally:
        reporter.close()
    if rep is None:
        term = getattr(run, "terminated", False)
        print(f"floats reproduce: {'terminated (SIGTERM)' if term else 'interrupted'}; rerun "
              "the same command to resume", file=sys.stderr)
        return 143 if term else 130
    print(f"{run.name}: {run.already + run.written}/{run.total} runs stored in {run.exp_dir}"
          + (f" ({run.failed} failed this session)" if run.failed else ""))
    print(f"report: {rep.index}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("report", help="statistics, tables, figures and the HTML report of DIR")
    p.add_argument("dir", metavar="DIR", help="experiment directory (from `floats run`)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress output (only the report's path)")
    _analysis_options(p)
    p.set_defaults(func=_analysis_cmd_report)

    p = sub.add_parser("reproduce", help="run the study (the `paper` preset), then its report")
    p.add_argument("--out", default="floats-paper", metavar="DIR",
                   help="experiment directory (default ./floats-paper); rerun to resume")
    p.add_argument("--preset", default="paper", metavar="NAME",
                   help="preset grid to run (default paper; smoke for a quick check)")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    from floats.cli.common import count
    from floats.limits import MAX_WORKERS

    p.add_argument("--workers", type=count(1, MAX_WORKERS), metavar="N",
                   help=f"worker processes (default: cores; at most {MAX_WORKERS})")
    p.add_argument("--scheduler", metavar="ADDR", help="dask scheduler, tcp://HOST:PORT")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    _analysis_options(p)
    p.set_defaults(func=_analysis_cmd_reproduce)
