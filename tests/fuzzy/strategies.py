"""Hypothesis strategies: random membership functions, IT2 sets and whole fuzzy systems."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from floats.fuzzy import (
    Bell,
    FuzzySystem,
    Gauss2,
    Gaussian,
    IntervalSet,
    LagSet,
    PiecewiseLinear,
    Rule,
    ShiftedSet,
    Term,
    Trapezoid,
    Triangle,
    Variable,
)


def _r(v: float) -> float:
    return round(float(v), 3)


coord = st.floats(-100, 100).map(_r)
height = st.sampled_from([1.0, 1.0, 0.75, 0.5])


@st.composite
def t1_mf(draw, lo=-100.0, hi=100.0):
    kind = draw(st.sampled_from(["triangle", "trapezoid", "gaussian", "piecewise", "shoulder",
                                 "gauss2", "bell"]))
    span = hi - lo
    pts = sorted(draw(st.lists(st.floats(lo - 0.2 * span, hi + 0.2 * span).map(_r),
                               min_size=4, max_size=4)))
    h = draw(height)
    if kind == "triangle":
        return Triangle(pts[0], pts[1], pts[3], height=h)
    if kind == "trapezoid":
        return Trapezoid(*pts, height=h)
    if kind == "shoulder":
        if draw(st.booleans()):
            return Trapezoid(-math.inf, -math.inf, pts[1], pts[2], height=h)
        return Trapezoid(pts[1], pts[2], math.inf, math.inf, height=h)
    if kind == "gaussian":
        sigma = draw(st.floats(0.02 * span, 0.5 * span))
        return Gaussian(pts[1], sigma, height=h)
    if kind == "gauss2":
        s1 = draw(st.floats(0.02 * span, 0.4 * span))
        s2 = draw(st.floats(0.02 * span, 0.4 * span))
        c1, c2 = (pts[1], pts[2]) if draw(st.booleans()) else (pts[2], pts[1])
        return Gauss2(s1, c1, s2, c2, height=h)
    if kind == "bell":
        a = draw(st.floats(0.02 * span, 0.4 * span))
        return Bell(a, draw(st.sampled_from([0.5, 1.0, 2.0, 4.0])), pts[1], height=h)
    ys = draw(st.lists(st.sampled_from([0.0, 0.25, 0.5, 1.0]), min_size=4, max_size=4))
    if max(ys) == 0:
        ys[1] = 1.0
    return PiecewiseLinear(tuple(zip(pts, ys)))


@st.composite
def it2_set(draw, lo=-100.0, hi=100.0):
    base = draw(t1_mf(lo, hi))
    how = draw(st.sampled_from(["t1", "shift", "shift0", "lag", "explicit"]))
    if how == "t1":
        return base
    if how == "shift":
        return ShiftedSet(base, draw(st.floats(0, 0.3 * (hi - lo))))
    if how == "shift0":
        return ShiftedSet(base, 0.0)
    if how == "lag":
        return LagSet(base, draw(st.sampled_from([1.0, 0.8, 0.5])),
                      (draw(st.sampled_from([0.0, 0.2, 0.5])),
                       draw(st.sampled_from([0.0, 0.1, 0.6]))))
    # explicit: the lower MF is a scaled copy of a triangle inside the upper one
    up = Triangle(*sorted(draw(st.lists(coord, min_size=3, max_size=3))))
    if up.a == up.c:
        return base
    f = draw(st.sampled_from([0.0, 0.2, 0.4]))
    w = up.c - up.a
    low = Triangle(up.a + f * (up.b - up.a), up.b, up.c - f * (up.c - up.b),
                   height=draw(st.sampled_from([1.0, 0.6])))
    if not (low.a <= low.b <= low.c) or w <= 0:
        return base
    return IntervalSet(up, low)


@st.composite
def variable(draw, name, type2=True, output=False, cons_type2=False):
    lo = float(draw(st.integers(-100, 50)))
    hi = lo + float(draw(st.integers(5, 150)))
    n = draw(st.integers(2, 4))
    terms = []
    for i in range(n):
        if output:
            mf = draw(it2_set(lo, hi) if cons_type2 else t1_mf(lo, hi))
            # an output set must be non-zero somewhere inside the universe
            if not _nonzero_inside(mf, lo, hi):
                mf = Triangle(lo, 0.5 * (lo + hi), hi)
        else:
            mf = draw(it2_set(lo, hi) if type2 else t1_mf(lo, hi))
        terms.append(Term(f"S{i}", mf))
    return Variable(name, (lo, hi), tuple(terms))


def _nonzero_inside(mf, lo, hi) -> bool:
    from floats.fuzzy import upper_lower

    u, _ = upper_lower(mf, np.linspace(lo, hi, 2001))  # the systems use 2001
    return bool(np.any(u > 0))


@st.composite
def system(draw, type2=True, n_points=None, cons_type2=False):
    n_in = draw(st.integers(1, 3))
    inputs = tuple(draw(variable(f"x{j}", type2)) for j in range(n_in))
    output = draw(variable("y", output=True, cons_type2=cons_type2))
    n_rules = draw(st.integers(1, 8))
    rules = []
    for _ in range(n_rules):
        used = draw(st.lists(st.integers(0, n_in - 1), min_size=1, max_size=n_in, unique=True))
        ante = tuple((inputs[j].name, draw(st.sampled_from(inputs[j].labels))) for j in used)
        rules.append(Rule(ante, draw(st.sampled_from(output.labels)),
                          draw(st.sampled_from([1.0, 1.0, 0.5, 0.0]))))
    return FuzzySystem(
        inputs, output, tuple(rules),
        and_op=draw(st.sampled_from(["min", "prod"])),
        implication=draw(st.sampled_from(["min", "prod"])),
        n_points=n_points or draw(st.sampled_from([2, 3, 17, 101, 601])),
        set_centroid_points=2001,
    )


@st.composite
def rows(draw, sys, max_rows=6):
    n = draw(st.integers(1, max_rows))
    out = []
    for _ in range(n):
        row = []
        for v in sys.inputs:
            lo, hi = v.universe
            span = hi - lo
            row.append(draw(st.one_of(
                st.floats(lo, hi),
                st.floats(lo - span, hi + span),
                st.sampled_from([lo, hi, 0.5 * (lo + hi)]),
            )))
        out.append(row)
    return np.array(out, dtype=float)
