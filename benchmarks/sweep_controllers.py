"""How the default controllers were chosen: a small sweep on the study's courses.

Sweeps the output range of the fuzzy rudder (the input sets are fixed by the study's FOU design:
half-width 30 in e and de) and the PID gains, on the six courses with turns × winds A, E, I ×
seeds 0–4 with the Tracksail boat, printing the mean RMSE of the heading error, the DNF count and
the mean rudder work per control step. The T1 system is evaluated as is and as IT2 at FOU 10, 20,
25 (exact type-reduction) to see that the choice does not favour either type.

    python benchmarks/sweep_controllers.py
"""

from __future__ import annotations

import math

import numpy as np

from floats.control import PIDGains, PIDRudder, RunSetup, episode
from floats.control.rudder import FuzzyRudder
from floats.fuzzy import FuzzySystem, Term, Trapezoid, Triangle, Variable, fou_shift, rule_table
from floats.sim import STUDY_COURSES

LABELS = ["NB", "NS", "Z", "PS", "PB"]
RUNS = [RunSetup(c, w, s) for c in STUDY_COURSES if c != "single-0" for w in "AEI"
        for s in range(5)]


def rudder_system(out_w: float, w: float = 30.0) -> FuzzySystem:
    """The default rudder system's shape with output set spacing ``out_w`` (the shipped file
    has out_w = 20)."""
    inf = math.inf

    def var(name, half_range):
        return Variable(name, (-half_range, half_range), (
            Term("NB", Trapezoid(-inf, -inf, -2 * w, -w)),
            Term("NS", Triangle(-2 * w, -w, 0.0)),
            Term("Z", Triangle(-w, 0.0, w)),
            Term("PS", Triangle(0.0, w, 2 * w)),
            Term("PB", Trapezoid(w, 2 * w, inf, inf)),
        ))

    out = Variable("du", (-3 * out_w, 3 * out_w), tuple(
        Term(lab, Triangle((k - 1) * out_w, k * out_w, (k + 1) * out_w))
        for lab, k in zip(LABELS, range(-2, 3))))
    table = [[LABELS[min(4, max(0, i + j - 2))] for j in range(5)] for i in range(5)]
    return FuzzySystem((var("e", 180.0), var("de", 90.0)), out,
                       rule_table("e", "de", LABELS, LABELS, table), name="rudder")


def sail_with(make) -> tuple[float, int, float]:
    original = episode.make_rudder
    episode.make_rudder = lambda spec, rate_hz=1.0: make()
    try:
        res = episode.simulate(episode.ControllerSpec("t1"), RUNS)
    finally:
        episode.make_rudder = original
    return (float(np.mean([r.rmse_deg for r in res])), sum(not r.finished for r in res),
            float(np.mean([r.rudder_effort_deg for r in res])))


def main() -> None:
    print(f"{len(RUNS)} runs per cell; columns: mean RMSE (deg) / DNFs / rudder work (deg/step)")
    print("fuzzy rudder, output spacing out_w:   T1   |  IT2 FOU 10  |  IT2 FOU 20  |  IT2 FOU 25")
    for out_w in (5, 10, 15, 20, 25):
        t1 = rudder_system(out_w)
        cells = [sail_with(lambda t1=t1: FuzzyRudder(t1))]
        for fou in (10, 20, 25):
            it2 = fou_shift(t1, fou)
            cells.append(sail_with(lambda it2=it2: FuzzyRudder(it2, "exact")))
        print(f"  out_w={out_w:<3}" + " | ".join(f"{m:6.2f} {d:3d} {e:5.2f}" for m, d, e in cells))
    print("PID (ki = 0):")
    for kp in (0.5, 1.0, 1.5, 2.0, 3.0):
        row = [sail_with(lambda kp=kp, kd=kd: PIDRudder(PIDGains(kp=kp, kd=kd)))
               for kd in (0.0, 0.5, 1.0, 2.0)]
        print(f"  kp={kp:<4}" + " | ".join(f"kd={kd}: {m:6.2f} {d:2d} {e:6.2f}"
                                          for kd, (m, d, e) in zip((0.0, 0.5, 1.0, 2.0), row)))


if __name__ == "__main__":
    main()
