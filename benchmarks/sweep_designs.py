"""How the shipped T1 designs were chosen: a sweep of type-1 rudder designs, judged on T1 alone.

The study's verdict (does IT2 beat T1?) depends on the T1 it starts from, so the two shipped
designs are chosen here from the behaviour of the **type-1 controller only**; no IT2 result is
computed, so the choice cannot favour either type.

The family: the shipped 5 x 5 PD rule table (``du = clip(e + de)`` in label index) with

    input sets   "tuned": half-width 30 in e and in de (de universe +-90), the shipped sets
                 "wide":  half-width 60 in e and 120 in de (de universe +-180)
    output sets  five triangles of half-width h centred at -2h, -h, 0, h, 2h on [-3h, 3h]
                 (h = 20 g is the tuned design at gain g, h = 220 g the weaving one at g:
                 the same runs, bit for bit, as ``ControllerSpec(design=..., gain=g)``)

Each design sails T1 on the six study courses with turns x winds A, E, I x seeds 0-4 (90 runs,
Tracksail boat, 1 Hz), with exact readings and with Tracksail's integer readings. Per design and
readings the table gives:

    slope    the crisp du at (e = 1, de = 0): degrees of rudder change per degree of heading
             error per step, the gain near zero
    rmse     mean RMSE of the true heading error (deg); dnf the number of runs not finished
    effort   mean |delta r| per control step (deg)
    rev      rudder reversals (sign changes of delta r, |delta r| >= 0.5) per 100 s in the
             settled part of each leg: from 15 s after a waypoint switch to the next switch or
             the finish, all 90 runs
    p2p      the heading error that does not decay: its peak-to-peak over the last 10 s of each
             settled leg window, median over legs (deg)
    A:p2p    the same in wind A alone. Wind A is steady (no noise), so what oscillates there
             oscillates on its own.

On the Tracksail boat every design hunts: the boat turns only for |rudder| >= 10 deg, in steps
of 4 deg of heading per second per 10 deg of rudder, so an incremental T1 settles into a cycle
of about one heading step (p2p about 4 deg) whatever its gain. Weaving is the heading
oscillation beyond that: above a gain the p2p jumps to three steps and more (11-40 deg) and the
rudder reverses at nearly every control step. The criteria (set after a first look at traces
had shown the hunting floor):

    damped   A:p2p < 10 deg with both readings (the heading settles to the hunting floor)
    weaves   A:p2p >= 10 deg and rev >= 50 per 100 s with both readings: the heading keeps
             oscillating after the kick and the rudder reverses at least every 2 s, an
             oscillation at the 1 Hz control rate (a design too slow to settle within a leg
             also has A:p2p >= 10, but reverses seldom: "sluggish")
    tuned    the "tuned"-input design at the elbow: the lowest damped h from which doubling the
             gain lowers the mean RMSE (exact readings) by less than 20 %
    weaving  among the "wide"-input designs, the lowest gain at which the T1 weaves

The script checks that the shipped files are the chosen family members (rule table, operators
and sets compared as TOML text) and exits 1 if not.

    python benchmarks/sweep_designs.py            # about 10 s (plus the first compile)
"""

from __future__ import annotations

import math
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from floats.control import ControllerSpec, RunSetup, simulate
from floats.control.designs import load_design
from floats.fuzzy import Term, Trapezoid, Triangle, Variable, dumps_system, save_system
from floats.sim import STUDY_COURSES

LABELS = ("NB", "NS", "Z", "PS", "PB")
COURSES = tuple(c for c in STUDY_COURSES if c != "single-0")
WINDS = ("A", "E", "I")
SEEDS = range(5)
RUNS = [RunSetup(c, w, s) for c in COURSES for w in WINDS for s in SEEDS]
READINGS = ("exact", "tracksail")
INPUT_SETS = {"tuned": (30.0, 30.0, 90.0), "wide": (60.0, 120.0, 180.0)}  # w_e, w_de, de range
HALF_WIDTHS = {"tuned": (10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 80.0, 90.0, 100.0, 120.0),
               "wide": (20.0, 45.0, 90.0, 120.0, 150.0, 180.0, 200.0, 210.0, 220.0, 230.0,
                        240.0, 360.0)}
SETTLE_S = 15.0        # a leg's settled window starts this long after the waypoint switch
TAIL_S = 10.0          # the undecayed heading error is measured over the window's last 10 s
DR_EPS = 0.5           # |delta r| below this is no move (for reversals)
WEAVE_P2P = 10.0       # A:p2p at or above this: the heading does not settle (below: damped)
FAST_REV = 50.0        # ... and rev at least this (a reversal every 2 s or sooner): it weaves
ELBOW = 0.20           # tuned: doubling the gain gains less than this fraction of RMSE


def _inputs(w: float, name: str, half_range: float) -> Variable:
    inf = math.inf
    return Variable(name, (-half_range, half_range), (
        Term("NB", Trapezoid(-inf, -inf, -2 * w, -w)),
        Term("NS", Triangle(-2 * w, -w, 0.0)),
        Term("Z", Triangle(-w, 0.0, w)),
        Term("PS", Triangle(0.0, w, 2 * w)),
        Term("PB", Trapezoid(w, 2 * w, inf, inf)),
    ))


def family_system(input_sets: str, h: float):
    """The shipped tuned system with the given input sets and output half-width ``h``."""
    base = load_design("tuned")
    w_e, w_de, de_range = INPUT_SETS[input_sets]
    out = replace(base.output, universe=(-3 * h, 3 * h), terms=tuple(
        Term(lab, Triangle((k - 1) * h, k * h, (k + 1) * h))
        for lab, k in zip(LABELS, range(-2, 3))))
    return replace(base, inputs=(_inputs(w_e, "e", 180.0), _inputs(w_de, "de", de_range)),
                   output=out)


def _body(system) -> str:
    """A system's TOML without its name line (to compare a family member with a shipped file)."""
    return "\n".join(ln for ln in dumps_system(system).splitlines() if not ln.startswith("name"))


def shipped_member(design: str):
    """(input sets, h) of the family member a shipped design is, or None."""
    shipped = _body(load_design(design))
    for sets, hs in HALF_WIDTHS.items():
        for h in hs:
            if _body(family_system(sets, h)) == shipped:
                return sets, h
    return None


def leg_windows(trace: dict):
    """(start, stop) step indices of the settled part of each leg after a waypoint switch:
    from SETTLE_S after the switch to the next switch (or the end of the run)."""
    t = trace["time_s"]
    switches = list(np.nonzero(np.diff(trace["waypoint_index"]))[0] + 1)
    out = []
    for k, end in zip(switches, switches[1:] + [len(t)]):
        start = int(np.searchsorted(t, t[k] + SETTLE_S))
        if end - start > TAIL_S:
            out.append((start, end))
    return out


def weave_metrics(trace: dict):
    """(rudder reversals, seconds, [heading-error peak-to-peak over each window's tail])."""
    r, e, t = trace["rudder_deg"], trace["e_deg"], trace["time_s"]
    reversals, seconds, p2p = 0, 0.0, []
    for a, b in leg_windows(trace):
        dr = np.diff(r[a:b])
        s = np.sign(dr[np.abs(dr) >= DR_EPS])
        reversals += int(np.count_nonzero(s[1:] != s[:-1]))
        seconds += float(t[b - 1] - t[a])
        tail = e[a:b][t[a:b] >= t[b - 1] - TAIL_S]
        p2p.append(float(np.ptp(tail)))
    return reversals, seconds, p2p


def slope_near_zero(system) -> float:
    return float(system.evaluate(np.array([[1.0, 0.0]])).y[0])


def measure(path: str, readings: str) -> dict:
    """The T1 of the design file at ``path`` on RUNS: the table's metrics."""
    res = simulate(ControllerSpec("t1", design=path), RUNS, readings=readings, keep_trace=True)
    rev = sec = 0.0
    p2p, p2p_a = [], []
    for run, r in zip(RUNS, res):
        c, s, p = weave_metrics(r.trace)
        rev += c
        sec += s
        p2p += p
        if run.wind == "A":
            p2p_a += p
    return {
        "rmse": float(np.mean([r.rmse_deg for r in res])),
        "dnf": sum(not r.finished for r in res),
        "effort": float(np.mean([r.rudder_effort_deg for r in res])),
        "rev": 100.0 * rev / sec,
        "p2p": float(np.median(p2p)),
        "a_p2p": float(np.median(p2p_a)),
    }


def sweep() -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for sets, hs in HALF_WIDTHS.items():
            for h in hs:
                system = family_system(sets, h)
                path = str(Path(tmp) / f"{sets}_{h:g}.toml")
                save_system(system, path)
                row = {"sets": sets, "h": h, "slope": slope_near_zero(system)}
                for rd in READINGS:
                    row[rd] = measure(path, rd)
                row["class"] = classify(row)
                rows.append(row)
    return rows


def classify(row: dict) -> str:
    """damped (the heading settles to the hunting floor in wind A with both readings), weaves
    (it does not, and the rudder reverses at least every 2 s: a self-sustained oscillation at
    the control rate) or sluggish (it does not settle, slowly)."""
    if all(row[rd]["a_p2p"] < WEAVE_P2P for rd in READINGS):
        return "damped"
    if all(row[rd]["rev"] >= FAST_REV for rd in READINGS):
        return "weaves"
    return "sluggish"


def choose(rows: list[dict]):
    """(tuned row, weaving row) by the criteria of the module docstring (None if none fits)."""
    tuned_rows = {r["h"]: r for r in rows if r["sets"] == "tuned"}
    tuned = None
    for h in sorted(tuned_rows):
        r, r2 = tuned_rows[h], tuned_rows.get(2 * h)
        if r["class"] == "damped" and r2 is not None and \
                r2["exact"]["rmse"] > (1.0 - ELBOW) * r["exact"]["rmse"]:
            tuned = r
            break
    weaving = next((r for r in rows if r["sets"] == "wide" and r["class"] == "weaves"), None)
    return tuned, weaving


def main() -> int:
    print(f"T1 only; {len(RUNS)} runs per cell: courses {', '.join(COURSES)} x winds "
          f"{', '.join(WINDS)} x seeds 0-4, Tracksail boat, 1 Hz")
    rows = sweep()
    base_h = {}
    for design in ("tuned", "weaving"):
        member = shipped_member(design)
        if member is not None:
            base_h[member[0]] = (design, member[1])
    print("g: the row as the gain of the shipped design with the same input sets "
          "(h / that design's h)")
    print("| inputs | h | g | slope | " + " | ".join(
        f"{rd}: rmse / dnf / effort / rev / p2p / A:p2p" for rd in READINGS) + " | T1 |")
    print("|---|---|---|---|" + "---|" * len(READINGS) + "---|")
    for row in rows:
        cells = [f"{m['rmse']:.2f} / {m['dnf']} / {m['effort']:.2f} / {m['rev']:.0f} / "
                 f"{m['p2p']:.1f} / {m['a_p2p']:.1f}" for m in (row[rd] for rd in READINGS)]
        design, h0 = base_h.get(row["sets"], (None, None))
        g = f"{design} × {row['h'] / h0:.3g}" if design else "-"
        print(f"| {row['sets']} | {row['h']:g} | {g} | {row['slope']:.2f} | " + " | ".join(cells)
              + f" | {row['class']} |")
    tuned, weaving = choose(rows)
    ok = True
    for name, pick in (("tuned", tuned), ("weaving", weaving)):
        shipped = shipped_member(name)
        chosen = None if pick is None else (pick["sets"], pick["h"])
        same = chosen is not None and chosen == shipped
        ok = ok and same
        print(f"{name}: the sweep chooses inputs {chosen[0]}, h = {chosen[1]:g}; the shipped "
              f"file is {'that design' if same else shipped}" if chosen else
              f"{name}: no design meets the criterion")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
