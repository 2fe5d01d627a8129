"""General type-2 zSlices: K = 1 is the IT2 system bit for bit; K > 1 against a slow direct
implementation written here (per slice the numpy reference of test_it2_consequents, then the
z-weighted mean of the slice outputs, Wagner & Hagras / Juzzy)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from floats.errors import FloatsError
from floats.fuzzy import (
    FuzzySystem,
    IntervalSet,
    ShiftedSet,
    Term,
    Triangle,
    Variable,
    dumps_system,
    fou_shift,
    loads_system,
    type1_of,
)
from floats.fuzzy.sets import ZSlices

from .strategies import rows, system
from .test_it2_consequents import reference

SETTINGS = settings(max_examples=40, deadline=None,
                    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target,
                            Phase.shrink],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
ALL = ["exact", "km", "ekm", "eiasc", "nie_tan", "wu_mendel", "bmm"]


def _to_zslices(sys, k, shrink):
    """Every shifted set -> ZSlices.from_fou(base, fou, k); every other IT2 set -> k copies of
    itself (a uniform secondary grade); type-1 sets stay."""

    def conv(v):
        terms = []
        for t in v.terms:
            if isinstance(t.mf, ShiftedSet) and shrink:
                terms.append(Term(t.label, ZSlices.from_fou(t.mf.base, t.mf.fou, k)))
            elif t.is_type2:
                terms.append(Term(t.label, ZSlices((t.mf,) * k)))
            else:
                terms.append(t)
        return Variable(v.name, v.universe, tuple(terms))

    return FuzzySystem(tuple(conv(v) for v in sys.inputs), conv(sys.output), sys.rules,
                       and_op=sys.and_op, implication=sys.implication,
                       n_points=sys.n_points, set_centroid_points=sys.set_centroid_points)


@SETTINGS
@given(st.data())
def test_k1_is_the_it2_system_bit_for_bit(data):
    sys = data.draw(system(cons_type2=data.draw(st.booleans())))
    x = data.draw(rows(sys))
    g = _to_zslices(sys, 1, shrink=True)
    if not g.zslices:
        return
    assert g.zslices == 1
    for form in ("centroid", "centre_of_sets"):
        for alg in ALL:
            a = sys.evaluate(x, f"{form}:{alg}")
            b = g.evaluate(x, f"{form}:{alg}")
            for f in ("y", "yl", "yr"):
                assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), (form, alg)


def slow_gt2(g: FuzzySystem, row, form):
    """Direct zSlices inference of one row: per slice level k, rebuild the IT2 system by hand,
    evaluate it with the numpy reference, and combine the fired slices' outputs weighted by
    z_k = (k + 1) / K."""
    k_n = g.zslices
    sentinel = 1e300
    num = numl = numr = den = 0.0
    for k in range(k_n):
        def var(v, k=k):
            return Variable(v.name, v.universe, tuple(
                Term(t.label, t.mf.slices[k] if isinstance(t.mf, ZSlices) else t.mf)
                for t in v.terms))
        sk = FuzzySystem(tuple(var(v) for v in g.inputs), var(g.output), g.rules,
                         and_op=g.and_op, implication=g.implication, n_points=g.n_points,
                         set_centroid_points=g.set_centroid_points, no_fire=sentinel)
        y, yl, yr = reference(sk, row, form)
        if y == sentinel:
            continue
        z = (k + 1) / k_n
        num += z * y
        numl += z * yl
        numr += z * yr
        den += z
    if den == 0:
        nf = g.no_fire_value
        return nf, nf, nf
    return num / den, numl / den, numr / den


@SETTINGS
@given(st.data())
def test_zslices_against_slow_direct_implementation(data):
    sys = data.draw(system(n_points=data.draw(st.sampled_from([17, 101])),
                           cons_type2=data.draw(st.booleans())))
    k = data.draw(st.integers(2, 4))
    g = _to_zslices(sys, k, shrink=True)
    if not g.zslices:
        return
    x = data.draw(rows(sys, max_rows=3))
    span = g.output.universe[1] - g.output.universe[0]
    for form in ("centroid", "centre_of_sets"):
        r = g.evaluate(x, f"{form}:exact")
        for i, row in enumerate(x):
            y, yl, yr = slow_gt2(g, row, form)
            assert abs(r.y[i] - y) <= 1e-8 * span, (form, i)
            assert abs(r.yl[i] - yl) <= 1e-8 * span, (form, i)
            assert abs(r.yr[i] - yr) <= 1e-8 * span, (form, i)


def test_from_fou_construction_and_levels():
    base = Triangle(-10, 0, 10)
    z = ZSlices.from_fou(base, 4.0, 4)
    assert z.z == (0.25, 0.5, 0.75, 1.0)
    assert [s.fou for s in z.slices] == [4.0, 3.0, 2.0, 1.0]
    assert z.shift_origin() == (base, 4.0)
    assert ZSlices.from_fou(base, 4.0, 1).slices == (ShiftedSet(base, 4.0),)
    with pytest.raises(FloatsError, match="integer >= 1"):
        ZSlices.from_fou(base, 4.0, 0)


def test_uniform_secondary_grade_is_the_it2_answer(reference_system):
    # K copies of the same IT2 set: every slice gives the IT2 output, so their z-weighted mean
    # is that output (up to the rounding of the mean)
    it2 = fou_shift(reference_system, 10)
    g = _to_zslices(it2, 3, shrink=False)
    x = np.random.default_rng(1).uniform([-180, -90], [180, 90], (300, 2))
    np.testing.assert_allclose(g.evaluate(x).y, it2.evaluate(x).y, rtol=0, atol=1e-12)


def test_gt2_lies_between_t1_and_it2_in_width(reference_system):
    x = np.random.default_rng(2).uniform([-180, -90], [180, 90], (500, 2))
    it2 = fou_shift(reference_system, 20).evaluate(x)
    g4 = fou_shift(reference_system, 20, zslices=4).evaluate(x)
    # narrower slices have narrower centroid intervals: the z-weighted interval is narrower
    assert np.all(g4.yr - g4.yl <= it2.yr - it2.yl + 1e-9)
    assert np.mean(g4.yr - g4.yl) < np.mean(it2.yr - it2.yl)


def test_no_fire_and_nan_rows():
    x = Variable("x", (0, 10), (Term("a", ZSlices.from_fou(Triangle(0, 1, 2), 0.5, 3)),))
    y = Variable("y", (0, 1), (Term("o", Triangle(0, 0.5, 1)),))
    from floats.fuzzy import Rule

    s = FuzzySystem((x,), y, (Rule({"x": "a"}, "o"),), no_fire=0.1)
    r = s.evaluate([[1.0], [9.0], [np.nan], [2.4]])
    assert abs(r.y[0] - 0.5) < 1e-12
    assert r.y[1] == r.yl[1] == r.yr[1] == 0.1  # no slice fires
    assert np.isnan(r.y[2]) and np.isnan(r.yl[2])
    # x = 2.4 fires only the widest slice (upper reaches 2.5): its answer alone
    sl = s.compiled().evaluate_slices([[2.4]])
    assert np.isnan(sl.y[1:, 0]).all() and not np.isnan(sl.y[0, 0])
    assert r.y[3] == sl.y[0, 0]


def test_k1_one_row_no_fire_and_nan_are_the_it2_answers():
    # K = 1 answers through the IT2 slice system itself (its one-row path too): the same
    # floats as the IT2 system for a 1-D row, a row firing nothing and a NaN row
    x = Variable("x", (0, 10), (Term("a", ZSlices.from_fou(Triangle(0, 1, 2), 0.5, 1)),))
    y = Variable("y", (0, 1), (Term("o", Triangle(0, 0.5, 1)),))
    from floats.fuzzy import Rule

    g = FuzzySystem((x,), y, (Rule({"x": "a"}, "o"),), no_fire=0.1)
    it2 = FuzzySystem((Variable("x", (0, 10), (Term("a", ShiftedSet(Triangle(0, 1, 2), 0.5)),)),),
                      y, (Rule({"x": "a"}, "o"),), no_fire=0.1)
    for alg in ALL:
        for row in ([1.3], [9.0], [np.nan]):
            for _ in range(2):  # the first call and the resolved kernel's
                a = it2.evaluate(np.array(row), alg)
                b = g.evaluate(np.array(row), alg)
                for f in ("y", "yl", "yr"):
                    assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), alg
    r = g.evaluate(np.array([9.0]))
    assert r.y[0] == r.yl[0] == r.yr[0] == 0.1
    assert np.isnan(g.evaluate(np.array([np.nan])).y[0])


def _gt2_file_system():
    from floats.fuzzy import Rule

    inp = Variable("x", (0, 10), (
        Term("a", ZSlices.from_fou(Triangle(0, 2, 4), 1.0, 3)),
        Term("b", ZSlices((IntervalSet(Triangle(2, 6, 10), Triangle(3, 6, 9)),
                           IntervalSet(Triangle(2, 6, 10), Triangle(2.5, 6, 9.5)),
                           Triangle(2, 6, 10)))),
        Term("c", Triangle(5, 8, 10)),
    ))
    out = Variable("y", (0, 1), (Term("o", Triangle(0, 0.5, 1)), Term("p", Triangle(0, 1, 1))))
    return FuzzySystem((inp,), out, (Rule({"x": "a"}, "o"), Rule({"x": "b"}, "p"),
                                     Rule({"x": "c"}, "p")))


def test_toml_forms_round_trip():
    s = _gt2_file_system()
    text = dumps_system(s)
    assert "fou = 1.0, zslices = 3" in text
    assert "zslices = [" in text
    assert loads_system(text) == s
    # a slice may omit kind / params: it takes the set's own
    short = text.replace('zslices = [{ kind = "triangle", params = [2.0, 6.0, 10.0], lower',
                         'zslices = [{ lower')
    assert short != text
    assert loads_system(short) == s


@pytest.mark.parametrize("old, new, match", [
    ("fou = 1.0, zslices = 3", "zslices = 3", "zslices = K needs fou"),
    ("fou = 1.0, zslices = 3", "fou = 1.0, zslices = 0", "integer >= 1"),
    ("fou = 1.0, zslices = 3", "lower_scale = 0.5, zslices = 3", "goes with fou"),
    ("fou = 1.0, zslices = 3", "zslices = []", "non-empty array"),
    ("fou = 1.0, zslices = 3", "fou = 1.0, zslices = [{ fou = 1.0 }]", "inside each slice"),
    ("fou = 1.0, zslices = 3", "zslices = [{ fou = 1.0, label = 'q' }]", "unknown key"),
])
def test_toml_errors(old, new, match):
    text = dumps_system(_gt2_file_system())
    assert old in text
    with pytest.raises(FloatsError, match=match) as ei:
        loads_system(text.replace(old, new, 1), "g.toml")
    assert "inputs[0](x).sets[0](a)" in str(ei.value)


def test_mixed_k_is_an_error():
    from floats.fuzzy import Rule

    inp = Variable("x", (0, 10), (Term("a", ZSlices.from_fou(Triangle(0, 2, 4), 1.0, 3)),
                                  Term("b", ZSlices.from_fou(Triangle(2, 4, 6), 1.0, 2))))
    out = Variable("y", (0, 1), (Term("o", Triangle(0, 0.5, 1)),))
    with pytest.raises(FloatsError, match="same number of slices"):
        FuzzySystem((inp,), out, (Rule({"x": "a"}, "o"),))


def test_fou_shift_zslices_and_type1_of(reference_system):
    g = fou_shift(reference_system, 10, consequents=3, zslices=4)
    assert g.zslices == 4
    assert g.output.terms[0].mf.slices[0].fou == 3
    assert type1_of(g) == reference_system
    assert fou_shift(g, 5, consequents=True) == fou_shift(reference_system, 5, consequents=True)
    with pytest.raises(FloatsError, match="zslices"):
        fou_shift(reference_system, 10, zslices=0)


def test_plot_zslices(tmp_path):
    from floats.fuzzy import Rule
    from floats.fuzzy.plot import plot_system, plot_zslices

    g = fou_shift(FuzzySystem(
        (Variable("x", (0, 1), (Term("lo", Triangle(0, 0, 1)), Term("hi", Triangle(0, 1, 1)))),),
        Variable("y", (0, 1), (Term("a", Triangle(0, 0, 1)), Term("b", Triangle(0, 1, 1)))),
        (Rule({"x": "lo"}, "a"),)), 0.1, zslices=3)
    paths = plot_system(g, tmp_path)
    assert all(p.stat().st_size > 3000 for p in paths)
    ax = plot_zslices(g.inputs[0].terms[0].mf, (0, 1))
    ax.figure.savefig(tmp_path / "z.png")
    assert (tmp_path / "z.png").stat().st_size > 3000
    with pytest.raises(FloatsError, match="zSlices"):
        plot_zslices(Triangle(0, 1, 2), (0, 2))
