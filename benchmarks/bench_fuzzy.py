"""Time per inference of the floats fuzzy engine against pyit2fls, scikit-fuzzy and simpful.

The test case is the reference PD controller of tests/data/fuzzy_engine_vectors.json (2 inputs,
5 + 5 triangles, 25 rules, min / min / max, 601 output points); IT2 = every input set moved by
FOU 10. floats is timed one row per call and batched (10^4 and 10^5 rows) for T1 and for IT2
with every type-reduction algorithm; the peers one row per call (pyit2fls IT2 with KM; simpful
and scikit-fuzzy T1) and scikit-fuzzy also batched (its control API takes arrays). Every number
is the best of several repeats (taken round-robin over the cases) of wall-clock time per
inference, on one pinned core with
single-threaded numeric libraries. The agreement of each peer with floats on the rows it ran is
printed too (a peer that discretises differently differs by its discretisation error).

Issue 14 rows: IT2 consequents (the output sets moved by FOU 10 too) against the same IT2
inference with type-1 consequents, and general type-2 zSlices systems (K = 1 and K = 4 slices of
the FOU-10 shift, triangular secondary MF) against one IT2 inference.

Run:  .venv/bin/python benchmarks/bench_fuzzy.py [--quick] [--repeats N]
(needs the ``bench`` extra: pyit2fls, scikit-fuzzy + networkx, simpful; a missing peer is
skipped with a note).

Old against new: ``--old REF`` times the floats rows of this code and of git commit REF
(its ``src/`` extracted with ``git archive`` into a temporary directory) in separate processes,
alternately, ``--rounds`` times each (default 2), keeps the best per row and prints both
columns and the ratio old / new. The peers are left out then.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS",
           "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
REF_TOML = ROOT / "tests" / "fuzzy" / "data" / "reference_pd.toml"
LABELS = ["NB", "NS", "Z", "PS", "PB"]
E_C = [-180.0, -90.0, 0.0, 90.0, 180.0]
DE_C = [-90.0, -45.0, 0.0, 45.0, 90.0]
U_SETS = [(-30, -30, -15), (-30, -15, 0), (-15, 0, 15), (0, 15, 30), (15, 30, 30)]
FOU = 10.0
ALGS = ["exact", "km", "ekm", "eiasc", "nie_tan", "wu_mendel", "bmm"]


def _table_cell(i: int, j: int) -> str:
    return LABELS[min(max(i + j - 4, -2), 2) + 2]


def _shifted_upper(tri):
    """The upper MF (a trapezoid) of a triangle moved by up to FOU each way."""
    a, b, c = tri.params
    return (a - FOU, b - FOU, b + FOU, c + FOU)


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _inputs(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-180, 180, n), rng.uniform(-90, 90, n)])


# --- peers --------------------------------------------------------------------------------------
def make_pyit2fls():
    from pyit2fls import IT2FS, IT2Mamdani, max_s_norm, min_t_norm, trapezoid_mf, tri_mf

    dom_u = np.linspace(-30, 30, 601)
    fls = IT2Mamdani(min_t_norm, max_s_norm, method="Centroid", algorithm="KM")
    fls.add_input_variable("e")
    fls.add_input_variable("de")
    fls.add_output_variable("u")

    def shifted(c, w, dom):
        # upper = trapezoid (c-w-d, c-d, c+d, c+w+d); lower = triangle apex (w-d)/w
        return IT2FS(dom, trapezoid_mf, [c - w - FOU, c - FOU, c + FOU, c + w + FOU, 1.0],
                     tri_mf, [c - w + FOU, c, c + w - FOU, (w - FOU) / w])

    e_sets = [shifted(c, 90.0, np.linspace(-180, 180, 361)) for c in E_C]
    de_sets = [shifted(c, 45.0, np.linspace(-90, 90, 181)) for c in DE_C]
    u_sets = [IT2FS(dom_u, tri_mf, [a, b, c, 1.0], tri_mf, [a, b, c, 1.0]) for a, b, c in U_SETS]
    for i in range(5):
        for j in range(5):
            k = LABELS.index(_table_cell(i, j))
            fls.add_rule([("e", e_sets[i]), ("de", de_sets[j])], [("u", u_sets[k])])

    def one(e, de):
        _, tr = fls.evaluate({"e": e, "de": de})
        yl, yr = tr["u"]
        return 0.5 * (yl + yr)

    return one


def make_skfuzzy():
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    e = ctrl.Antecedent(np.linspace(-180, 180, 3601), "e")
    de = ctrl.Antecedent(np.linspace(-90, 90, 1801), "de")
    u = ctrl.Consequent(np.linspace(-30, 30, 601), "u", defuzzify_method="centroid")
    for lab, c in zip(LABELS, E_C):
        e[lab] = fuzz.trimf(e.universe, [c - 90, c, c + 90])
    for lab, c in zip(LABELS, DE_C):
        de[lab] = fuzz.trimf(de.universe, [c - 45, c, c + 45])
    for lab, (a, b, c) in zip(LABELS, U_SETS):
        u[lab] = fuzz.trimf(u.universe, [a, b, c])
    rules = [ctrl.Rule(e[LABELS[i]] & de[LABELS[j]], u[_table_cell(i, j)])
             for i in range(5) for j in range(5)]
    system = ctrl.ControlSystem(rules)
    sim = ctrl.ControlSystemSimulation(system, cache=False)

    def run(ev, dev):
        sim.input["e"] = ev
        sim.input["de"] = dev
        sim.compute()
        return sim.output["u"]

    return run


def make_simpful():
    import simpful as sf

    with contextlib.redirect_stdout(io.StringIO()):
        fs = sf.FuzzySystem(show_banner=False)
        fs.add_linguistic_variable("e", sf.LinguisticVariable(
            [sf.FuzzySet(function=sf.Triangular_MF(c - 90, c, c + 90), term=lab)
             for lab, c in zip(LABELS, E_C)], universe_of_discourse=[-180, 180]))
        fs.add_linguistic_variable("de", sf.LinguisticVariable(
            [sf.FuzzySet(function=sf.Triangular_MF(c - 45, c, c + 45), term=lab)
             for lab, c in zip(LABELS, DE_C)], universe_of_discourse=[-90, 90]))
        fs.add_linguistic_variable("u", sf.LinguisticVariable(
            [sf.FuzzySet(function=sf.Triangular_MF(a, b, c), term=lab)
             for lab, (a, b, c) in zip(LABELS, U_SETS)], universe_of_discourse=[-30, 30]))
        fs.add_rules([f"IF (e IS {LABELS[i]}) AND (de IS {LABELS[j]}) THEN (u IS "
                      f"{_table_cell(i, j)})" for i in range(5) for j in range(5)])

    def one(e, de):
        fs.set_variable("e", e, verbose=False)
        fs.set_variable("de", de, verbose=False)
        with contextlib.redirect_stdout(io.StringIO()):
            return fs.Mamdani_inference(["u"])["u"]

    return one


def floors_13(res, batches) -> str:
    lines = []
    for name, mode, lim in [("floats T1 centroid", f"batch {n:.0e}", 0.5) for n in batches] + [
            ("floats IT2 exact", f"batch {n:.0e}", 1.0) for n in batches] + [
            ("floats IT2 exact", "1 row/call", 5.0)]:
        v = res.get((name, mode))
        if v is not None:
            v *= 1e6
            lines.append(f"  {name[7:]} {mode}: {v:.2f} us  "
                         f"{'ok' if v <= lim else 'ABOVE FLOOR'}")
    return "\n".join(lines)


def old_against_new(args) -> int:
    """Time this code's engine and REF's in alternate processes; print both and the ratio."""
    tmp = Path(tempfile.mkdtemp(prefix="floats-bench-old-"))
    try:
        tar = subprocess.run(["git", "-C", str(ROOT), "archive", args.old, "src"],
                             capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tmp)], input=tar, check=True)
    except subprocess.CalledProcessError as exc:
        print(f"bench_fuzzy: error: --old {args.old}: {exc.stderr.decode().strip()}",
              file=sys.stderr)
        return 2
    sides = {"old": str(tmp / "src"), "new": str(ROOT / "src")}
    best: dict[str, dict[str, float]] = {"old": {}, "new": {}}
    extra = ["--quick"] if args.quick else []
    for r in range(max(1, args.rounds)):
        for side, src in sides.items():
            out = tmp / f"{side}-{r}.json"
            env = dict(os.environ, FLOATS_BENCH_SRC=src, PYTHONPATH=src)
            subprocess.run([sys.executable, __file__, "--repeats", str(args.repeats),
                            "--json", str(out), *extra], env=env, check=True,
                           stdout=subprocess.DEVNULL)
            for k, v in json.loads(out.read_text()).items():
                best[side][k] = min(best[side].get(k, float("inf")), v)
    print(f"floats fuzzy engine, {args.old} (old) against this tree (new): best of "
          f"{args.rounds} processes x {args.repeats} repeats each, alternating, pinned to "
          f"core 0; microseconds per inference")
    print()
    keys = list(best["new"])
    names = list(dict.fromkeys(k.split("|")[0] for k in keys))
    modes = list(dict.fromkeys(k.split("|")[1] for k in keys))
    w = max(len(n) for n in names) + 2
    head = "".join(f"{m + ' old':>18}{m + ' new':>18}{'old/new':>9}" for m in modes)
    print("engine".ljust(w) + head)
    for n in names:
        cells = []
        for m in modes:
            o, v = best["old"].get(f"{n}|{m}"), best["new"].get(f"{n}|{m}")
            cells.append((f"{o * 1e6:.2f}" if o else "-").rjust(18))
            cells.append((f"{v * 1e6:.2f}" if v else "-").rjust(18))
            cells.append((f"{o / v:.2f}x" if o and v else "-").rjust(9))
        print(n.ljust(w) + "".join(cells))
    batches = sorted({int(float(m.split()[1])) for m in modes if m.startswith("batch")})
    res_new = {tuple(k.split("|")): v for k, v in best["new"].items()}
    print()
    print("floors (issue 13), new:")
    print(floors_13(res_new, batches))
    print("floors (issue 14), new: IT2 consequents <= 1.5x, zSlices K = 4 <= 5x one IT2 inference")
    for a, b, lim in (("IT2+IT2-cons exact", "IT2 exact", 1.5), ("IT2+IT2-cons km", "IT2 km", 1.5),
                      ("IT2+IT2-cons centre of sets exact", "IT2 centre of sets exact", 1.5),
                      ("GT2 zSlices K=4 exact", "IT2 exact", 5.0),
                      ("GT2 zSlices K=4 km", "IT2 km", 5.0)):
        for m in modes:
            v, w = res_new.get((f"floats {a}", m)), res_new.get((f"floats {b}", m))
            if v and w:
                print(f"  {a} / {b} ({m}): {v / w:.2f}x  {'ok' if v / w <= lim else 'ABOVE FLOOR'}")
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


# --- main ---------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer rows (a smoke run)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats per timing (best is kept)")
    ap.add_argument("--peer-rows", type=int, default=None, help="rows per peer, one per call")
    ap.add_argument("--old", metavar="REF", help="also time this git commit's engine")
    ap.add_argument("--rounds", type=int, default=2, help="with --old: processes per side")
    ap.add_argument("--no-peers", action="store_true", help="time floats only")
    ap.add_argument("--json", type=Path, help=argparse.SUPPRESS)  # (used by --old)
    args = ap.parse_args(argv)
    if args.old:
        return old_against_new(args)
    try:
        os.sched_setaffinity(0, {0})
        pinned = "pinned to core 0"
    except (AttributeError, OSError):
        pinned = "not pinned (no sched_setaffinity)"
    warnings.filterwarnings("ignore")
    sys.path.insert(0, os.environ.get("FLOATS_BENCH_SRC", str(ROOT / "src")))
    from floats.fuzzy import fou_shift, load_system

    quick = args.quick
    reps = max(1, args.repeats)
    t1 = load_system(REF_TOML)
    it2 = fou_shift(t1, FOU)
    n_single = 300 if quick else 3000
    batches = [10_000] if quick else [10_000, 100_000]
    peer_rows = args.peer_rows or (20 if quick else 200)
    xs = _inputs(max(batches))
    t1.evaluate(xs[:4])  # compile (or load the cached kernels)
    for alg in ALGS + ["centre_of_sets:exact"]:
        it2.evaluate(xs[:4], alg)

    res: dict[tuple[str, str], float] = {}

    def single(system, tr, repeats):
        rows = xs[:n_single]

        def go():
            for r in rows:
                system.evaluate(r, tr)
        return _best(go, repeats) / n_single

    def batched(system, tr, n, repeats):
        x = xs[:n]
        return _best(lambda: system.evaluate(x, tr), repeats) / n

    cases = [("floats T1 centroid", t1, None), ("floats T1 centre of sets", t1, "centre_of_sets")]
    cases += [(f"floats IT2 {a}", it2, a) for a in ALGS]
    cases += [("floats IT2 centre of sets exact", it2, "centre_of_sets:exact")]
    # issue 14: IT2 consequents (output sets moved by FOU too), against the rows above
    it2c = fou_shift(t1, FOU, consequents=True)
    for alg in ("exact", "km", "centre_of_sets:exact"):
        it2c.evaluate(xs[:4], alg)
    # the same IT2 inference with type-1 consequents as wide as the IT2 ones' upper MFs: the
    # aggregated sets then span as many grid points, which is what the iterative methods cost
    from dataclasses import replace

    from floats.fuzzy import Term, Trapezoid

    wide = tuple(Term(t.label, Trapezoid(*_shifted_upper(t.mf))) for t in t1.output.terms)
    it2w = fou_shift(replace(t1, output=replace(t1.output, terms=wide)), FOU)
    for alg in ("exact", "km"):
        it2w.evaluate(xs[:4], alg)
    cases += [("floats IT2 T1-cons as wide, exact", it2w, "exact"),
              ("floats IT2 T1-cons as wide, km", it2w, "km")]
    cases += [("floats IT2+IT2-cons exact", it2c, "exact"),
              ("floats IT2+IT2-cons km", it2c, "km"),
              ("floats IT2+IT2-cons centre of sets exact", it2c, "centre_of_sets:exact")]
    # issue 14: general type-2 (zSlices, triangular secondary MF over the FOU-10 shift)
    gt2 = {k: fou_shift(t1, FOU, zslices=k) for k in (1, 4)}
    for g in gt2.values():
        g.evaluate(xs[:4], "exact")
        g.evaluate(xs[:4], "km")
    cases += [("floats GT2 zSlices K=1 exact", gt2[1], "exact"),
              ("floats GT2 zSlices K=4 exact", gt2[4], "exact"),
              ("floats GT2 zSlices K=4 km", gt2[4], "km")]
    # round-robin: every repeat times every case once, so a burst of load on the shared
    # machine hits all cases alike; the best of the repeats is kept per case
    for _ in range(reps):
        for name, system, tr in cases:
            timed = [("1 row/call", single(system, tr, 1))]
            timed += [(f"batch {n:.0e}", batched(system, tr, n, 1)) for n in batches]
            for key, v in timed:
                res[(name, key)] = min(res.get((name, key), float("inf")), v)

    notes = []
    if args.json:
        args.json.write_text(json.dumps({f"{k[0]}|{k[1]}": v for k, v in res.items()}))
    prow = xs[:peer_rows]
    if args.no_peers or args.json:
        peers = []
    else:
        peers = [("pyit2fls IT2 KM", make_pyit2fls, it2, "km"),
                 ("scikit-fuzzy T1", make_skfuzzy, t1, None),
                 ("simpful T1", make_simpful, t1, None)]
    agree = {}
    for name, make, ours, tr in peers:
        try:
            fn = make()
        except Exception as exc:  # a missing or broken peer must not stop the benchmark
            notes.append(f"{name}: skipped ({type(exc).__name__}: {exc})")
            continue
        out = np.array([fn(float(a), float(b)) for a, b in prow])
        agree[name] = float(np.max(np.abs(out - ours.evaluate(prow, tr).y)))

        def go(fn=fn):
            for a, b in prow:
                fn(float(a), float(b))
        res[(name, "1 row/call")] = _best(go, max(1, min(reps, 3))) / peer_rows
        if name.startswith("scikit"):
            nb = 2000 if quick else 10_000
            xb = xs[:nb]
            res[(name, f"batch {nb:.0e}")] = _best(lambda fn=fn, xb=xb: fn(xb[:, 0], xb[:, 1]),
                                                   1) / nb

    # --- report ---------------------------------------------------------------------------------
    us = 1e6
    modes = ["1 row/call"] + [f"batch {n:.0e}" for n in batches]
    print(f"floats fuzzy benchmark: reference PD controller, 25 rules, 601 output points, "
          f"IT2 = FOU {FOU:g}; {pinned}; best of {reps} (peers: best of {min(reps, 3)}), "
          f"wall-clock microseconds per inference")
    print()
    w = max(len(k[0]) for k in res) + 2
    print("engine".ljust(w) + "".join(m.rjust(14) for m in modes))
    for name in dict.fromkeys(k[0] for k in res):
        cells = []
        for m in modes:
            v = res.get((name, m))
            cells.append((f"{v * us:,.2f}" if v is not None else "-").rjust(14))
        print(name.ljust(w) + "".join(cells))
    print()
    print("ratios (peer time / floats time, per inference):")

    def ratio(peer, pm, ours, om):
        a, b = res.get((peer, pm)), res.get((ours, om))
        if a is None or b is None:
            return None
        return a / b

    lines = [
        ("pyit2fls IT2 KM, 1 row/call", "floats IT2 km, 1 row/call",
         "pyit2fls IT2 KM", "1 row/call", "floats IT2 km", "1 row/call"),
        ("pyit2fls IT2 KM, 1 row/call", "floats IT2 exact, 1 row/call",
         "pyit2fls IT2 KM", "1 row/call", "floats IT2 exact", "1 row/call"),
    ]
    for n in batches:
        lines.append(("pyit2fls IT2 KM, 1 row/call (no batch API)", f"floats IT2 exact, "
                      f"batch {n:.0e}", "pyit2fls IT2 KM", "1 row/call", "floats IT2 exact",
                      f"batch {n:.0e}"))
        lines.append(("pyit2fls IT2 KM, 1 row/call (no batch API)", f"floats IT2 km, "
                      f"batch {n:.0e}", "pyit2fls IT2 KM", "1 row/call", "floats IT2 km",
                      f"batch {n:.0e}"))
    for peer in ("scikit-fuzzy T1", "simpful T1"):
        lines.append((f"{peer}, 1 row/call", "floats T1, 1 row/call", peer, "1 row/call",
                      "floats T1 centroid", "1 row/call"))
    skb = next((k[1] for k in res if k[0] == "scikit-fuzzy T1" and k[1].startswith("batch")),
               None)
    for n in batches:
        lines.append((f"scikit-fuzzy T1, {skb or 'batch'}", f"floats T1, batch {n:.0e}",
                      "scikit-fuzzy T1", skb or "-", "floats T1 centroid", f"batch {n:.0e}"))
        lines.append(("simpful T1, 1 row/call (no batch API)", f"floats T1, batch {n:.0e}",
                      "simpful T1", "1 row/call", "floats T1 centroid", f"batch {n:.0e}"))
    wl = max(len(a) for a, *_ in lines) + 2
    for a, b, *key in lines:
        r = ratio(*key)
        cell = f"{r:10.0f}x" if r else "         -"
        print(f"  {a.ljust(wl)} vs {b.ljust(34)} {cell}")
    print()
    print("floors (issue 2): IT2 exact batched <= 5 us; IT2 one row/call <= 100 us; "
          ">= 100x pyit2fls")
    for n in batches:
        v = res[("floats IT2 exact", f"batch {n:.0e}")] * us
        print(f"  IT2 exact batch {n:.0e}: {v:.2f} us  {'ok' if v <= 5 else 'ABOVE FLOOR'}")
    v = res[("floats IT2 exact", "1 row/call")] * us
    print(f"  IT2 exact 1 row/call: {v:.2f} us  {'ok' if v <= 100 else 'ABOVE FLOOR'}")
    for mode in ("1 row/call", f"batch {batches[-1]:.0e}"):
        r = ratio("pyit2fls IT2 KM", "1 row/call", "floats IT2 exact", mode)
        if r:
            print(f"  pyit2fls / floats IT2 exact ({mode}): {r:.0f}x  "
                  f"{'ok' if r >= 100 else 'BELOW 100x'}")
    print()
    print("floors (issue 13): T1 centroid batched <= 0.5 us; IT2 exact batched <= 1 us; "
          "IT2 exact one row/call <= 5 us")
    print(floors_13(res, batches))
    print()
    print("floors (issue 14): IT2 consequents <= 1.5x the same IT2 inference with T1 "
          "consequents")
    for new, old in (("floats IT2+IT2-cons exact", "floats IT2 exact"),
                     ("floats IT2+IT2-cons km", "floats IT2 km"),
                     ("floats IT2+IT2-cons km", "floats IT2 T1-cons as wide, km"),
                     ("floats IT2+IT2-cons centre of sets exact",
                      "floats IT2 centre of sets exact")):
        for mode in modes:
            r = ratio(new, mode, old, mode)
            print(f"  {new[7:]} / {old[7:]} ({mode}): {r:.2f}x  "
                  f"{'ok' if r <= 1.5 else 'ABOVE FLOOR'}")
    print("floors (issue 14): a K = 4 zSlices inference <= 5x one IT2 inference")
    for new, old in (("floats GT2 zSlices K=4 exact", "floats IT2 exact"),
                     ("floats GT2 zSlices K=4 km", "floats IT2 km"),
                     ("floats GT2 zSlices K=1 exact", "floats IT2 exact")):
        for mode in modes:
            r = ratio(new, mode, old, mode)
            lim = 5.0 if "K=4" in new else 1.5
            print(f"  {new[7:]} / {old[7:]} ({mode}): {r:.2f}x  "
                  f"{'ok' if r <= lim else 'ABOVE FLOOR'}")
    print()
    print("agreement with floats on the peers' rows (max |difference| of y):")
    for k, v in agree.items():
        print(f"  {k}: {v:.3g}")
    print("  (pyit2fls computes the same discrete KM centroid; scikit-fuzzy and simpful "
          "defuzzify differently, so they differ by their discretisation)")
    if skb:
        print(f"scikit-fuzzy batched (its control API with array inputs): {skb.split()[-1]} rows")
    print("pyit2fls and simpful have no batch API: their per-row time is the batched cost")
    for n in notes:
        print("note:", n)
    return 0


if __name__ == "__main__":
    sys.exit(main())
