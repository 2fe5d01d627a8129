"""The exact centroid of an IT2 system with type-1 consequents by pieces
(``floats.fuzzy._kernels._pieces`` / ``_seg_end``): the aggregated sets as a few pieces (a
consequent's MF or a constant) whose sums come from prefix sums, against the grid path that
adds up every grid point (``_system_arrays(form, pieces=False)``, the code every other
type-reduction still runs). The two sum in different orders, so they agree to rounding, not to
the bit; where the consequents lack the structure the pieces need, the grid path runs and the
outputs are its bits."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from floats.fuzzy import Term, Trapezoid, Triangle, _kernels, fou_shift
from floats.fuzzy._compiled import CompiledSystem, _exact_prefix
from floats.fuzzy.sets import Gaussian

TOL = 1e-11  # absolute, on an output universe 60 wide (measured: at most 6.5e-13)


def _rows(n, seed):
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(-200, 200, n), rng.uniform(-100, 100, n)])
    x[:4] = [[0.0, 0.0], [-180.0, 90.0], [180.0, -90.0], [90.0, 45.0]]
    return x


def _both(system, x):
    """(pieces, grid, pieces used): y, yl, yr stacked, by each path."""
    cs = CompiledSystem(system)
    form, alg = cs.parse("exact")
    out = []
    for pieces in (True, False):
        arrays = cs._system_arrays(form, pieces=pieces)
        r = np.empty((3, x.shape[0]))
        _kernels.infer(x, form, alg, 0.0, None, r[0], r[1], r[2], *arrays)
        out.append(r)
    return out[0], out[1], bool(cs._system_arrays(form)[11][4])


@pytest.mark.parametrize("and_op", ["min", "prod"])
@pytest.mark.parametrize("implication", ["min", "prod"])
@pytest.mark.parametrize("fou", [0.5, 3.0, 10.0, 25.0])
def test_pieces_agree_with_the_grid(reference_system, and_op, implication, fou):
    system = fou_shift(replace(reference_system, and_op=and_op, implication=implication), fou)
    x = _rows(3000, int(fou * 10))
    got, want, used = _both(system, x)
    assert used
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.nanmax(np.abs(got - want)) <= TOL
    assert np.all(got[1] <= got[0]) and np.all(got[0] <= got[2])
    # the pieces path ran for most rows (it changed their last bits)
    assert np.mean(got[0] != want[0]) > 0.5


def test_a_row_does_not_depend_on_its_batch(reference_system):
    system = fou_shift(reference_system, 10.0)
    x = _rows(300, 5)
    batch = system.evaluate(x, "exact")
    back = system.evaluate(x[::-1].copy(), "exact")
    for i in range(0, 300, 7):
        one = system.evaluate(x[i], "exact")
        for f in ("y", "yl", "yr"):
            a = getattr(batch, f)[i]
            assert getattr(one, f)[0] == a
            assert getattr(back, f)[299 - i] == a


def _with_outputs(reference_system, mfs):
    terms = tuple(Term(t.label, mf) for t, mf in zip(reference_system.output.terms, mfs))
    return fou_shift(replace(reference_system, output=replace(reference_system.output,
                                                              terms=terms)), 10.0)


def test_random_consequent_layouts(reference_system):
    """Triangles and trapezoids of random widths, heights and places (gaps between them,
    plateaus, sets clipped by the universe): where the structure holds the pieces agree with
    the grid; where it does not (a support inside another, three sets over a point) the grid
    path runs, bit for bit."""
    rng = np.random.default_rng(11)
    x = _rows(400, 3)
    seen = {True: 0, False: 0}
    for _ in range(60):
        gaps = rng.uniform(5, 18, 6)
        centres = -40 + np.cumsum(gaps)[:5]
        mfs = []
        for j, c in enumerate(centres):
            p = float(rng.choice([0.0, rng.uniform(0, 0.15 * gaps[j])]))
            w1 = gaps[j] * rng.uniform(0.2, 1.05) - 2 * p
            w2 = gaps[j + 1] * rng.uniform(0.2, 1.05) - 2 * p
            w1, w2 = max(w1, 0.5), max(w2, 0.5)
            h = float(rng.choice([1.0, rng.uniform(0.2, 1.0)]))
            if p == 0.0:
                mfs.append(Triangle(c - w1, c, c + w2, h))
            else:
                mfs.append(Trapezoid(c - p - w1, c - p, c + p, c + p + w2, h))
        try:
            system = _with_outputs(reference_system, mfs)
            got, want, used = _both(system, x)
        except Exception as exc:  # a set entirely outside the output universe
            assert "zero over the whole output universe" in str(exc)
            continue
        seen[used] += 1
        assert np.array_equal(np.isnan(got), np.isnan(want))
        if used:
            assert np.nanmax(np.abs(got - want)) <= TOL
        else:
            assert np.array_equal(got, want, equal_nan=True)
    assert seen[True] >= 5 and seen[False] >= 5, seen


def test_shapes_without_the_structure_take_the_grid_path(reference_system):
    # Gaussians: every one is above zero over the whole grid (supports inside one another)
    gauss = _with_outputs(reference_system, [Gaussian(c, 6.0) for c in (-30, -15, 0, 15, 30)])
    # wide trapezoids: three sets over some points
    wide = _with_outputs(reference_system, [Trapezoid(a - 10, b - 10, b + 10, c + 10) for a, b, c
                                            in ((-30, -30, -15), (-30, -15, 0), (-15, 0, 15),
                                                (0, 15, 30), (15, 30, 30))])
    x = _rows(300, 9)
    for system in (gauss, wide):
        got, want, used = _both(system, x)
        assert not used
        assert np.array_equal(got, want, equal_nan=True)


def test_other_forms_and_algorithms_keep_the_grid_path(reference_system):
    cs = CompiledSystem(fou_shift(reference_system, 10.0))
    assert cs._system_arrays(_kernels.FORM_CENTROID)[11][4] == 1
    assert cs._system_arrays(_kernels.FORM_COS)[11][4] == 0
    assert CompiledSystem(reference_system)._system_arrays(_kernels.FORM_CENTROID)[11][4] == 0
    # IT2 consequents: the grid path, unless their lower MFs are their upper ones on the grid
    cons = CompiledSystem(fou_shift(reference_system, 10.0, consequents=True))
    assert cons._system_arrays(_kernels.FORM_CENTROID)[11][4] == 0
    cons0 = CompiledSystem(fou_shift(reference_system, 10.0, consequents=0.0))
    assert cons0._system_arrays(_kernels.FORM_CENTROID)[11][4] == 1


def test_exact_prefix_sums():
    from fractions import Fraction

    rng = np.random.default_rng(2)
    v = np.concatenate([rng.uniform(-30, 30, 200) * rng.uniform(0, 1, 200) ** 8,
                        [1e-300, 0.0, -5e-200, 3.0]])
    hi, lo = _exact_prefix(v)
    exact = Fraction(0)
    for i, t in enumerate(v):
        exact += Fraction(float(t))
        assert hi[i + 1] == float(exact)  # correctly rounded
        assert abs(Fraction(float(hi[i + 1])) + Fraction(float(lo[i + 1])) - exact) <= abs(
            exact) * Fraction(1, 2**104) + Fraction(1, 2**1074)
