"""TOML load / save: exact round trips and one-line errors naming the field."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from floats.errors import FloatsError
from floats.fuzzy import (
    FuzzySystem,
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
    dumps_system,
    fou_shift,
    load_system,
    loads_system,
    save_system,
)

from .strategies import system


def _every_kind_system():
    e = Variable("e", (-10.0, 10.0), (
        Term("L", Trapezoid(-math.inf, -math.inf, -5, 0)),
        Term("M", ShiftedSet(Triangle(-5, 0.1, 5.3, height=0.9), 1.25)),
        Term("H", Trapezoid(0, 5, math.inf, math.inf)),
        Term("G", LagSet(Gaussian(2.0, 1.0 / 3.0), 0.7, (0.1, 0.25))),
        Term("P", IntervalSet(PiecewiseLinear(((0, 0), (1, 1), (2, 0))),
                              Triangle(0.5, 1, 1.5, height=0.5))),
    ))
    speed = Variable("speed ms", (0.0, 1.0), (Term("slow", Gaussian(0, 0.3)),
                                              Term("fast", PiecewiseLinear(((0.5, 0), (1, 1))))))
    out = Variable("u", (-1.0, 1.0), (Term("neg", Triangle(-1, -1, 0)),
                                      Term("pos", Triangle(0, 1, 1))))
    rules = (Rule({"e": "L", "speed ms": "slow"}, "neg", 0.75), Rule({"e": "H"}, "pos"),
             Rule({"speed ms": "fast", "e": "G"}, "pos", 0.1), Rule({"e": "P"}, "neg"))
    return FuzzySystem((e, speed), out, rules, and_op="prod", implication="prod",
                       defuzzification="centre_of_sets", type_reduction="eiasc", n_points=333,
                       no_fire=0.125, set_centroid_points=1001, name="every kind")


def test_round_trip_every_kind(tmp_path):
    s = _every_kind_system()
    p = save_system(s, tmp_path / "s.toml")
    back = load_system(p)
    assert back == s
    x = np.array([[-7.0, 0.2], [3.0, 0.9], [1.0, 0.5]])
    for tr in ("exact", "centroid:km", "nie_tan"):
        assert np.array_equal(back.evaluate(x, tr).y, s.evaluate(x, tr).y, equal_nan=True)
    assert dumps_system(back) == dumps_system(s)


def test_reference_file_round_trip(reference_system, tmp_path):
    for s in (reference_system, fou_shift(reference_system, 10)):
        assert loads_system(dumps_system(s)) == s
    # the rule table expanded to 25 rules
    assert len(reference_system.rules) == 25


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(system())
def test_round_trip_random(s):
    assert loads_system(dumps_system(s)) == s


BASE = """
[[inputs]]
name = "e"
universe = [-1, 1]
sets = [{ label = "N", kind = "triangle", params = [-1, -1, 0] },
        { label = "P", kind = "triangle", params = [0, 1, 1] }]
[output]
name = "u"
universe = [-1, 1]
sets = [{ label = "N", kind = "triangle", params = [-1, -1, 0] },
        { label = "P", kind = "triangle", params = [0, 1, 1] }]
[[rules]]
if = { e = "N" }
then = "N"
"""


def test_minimal_file_loads():
    s = loads_system(BASE)
    assert s.evaluate([-1.0]).y[0] == pytest.approx(-2 / 3, abs=2e-3)


@pytest.mark.parametrize("edit, match", [
    (lambda t: t.replace('if = { e = "N" }', 'if = { e = "Z" }'),
     r"rules\[0\]: unknown label 'Z' for input 'e'"),
    (lambda t: t.replace('then = "N"', 'then = "Q"'), r"rules\[0\]: unknown output label 'Q'"),
    (lambda t: t.replace("universe = [-1, 1]", "universe = [1, 1]", 1),
     r"inputs\[0\]\(e\): variable 'e': universe: empty universe"),
    (lambda t: t.replace("params = [0, 1, 1] }]", "params = [0, 1, 1], "
                         "lower = { kind = \"triangle\", params = [-0.5, 0.5, 1.5] } }]", 1),
     r"inputs\[0\]\(e\).*sets.P: lower MF above upper MF"),
    (lambda t: t.replace("params = [-1, -1, 0] }", "params = [-1, 0] }", 1),
     r"inputs\[0\]\(e\)\.sets\[0\]\(N\)\.params: triangle needs 3 numbers"),
    (lambda t: t.replace("params = [-1, -1, 0] }", "params = [0, -1, -1] }", 1),
     r"sets\[0\]\(N\): params: triangle needs a <= b <= c"),
    (lambda t: t.replace('kind = "triangle"', 'kind = "blob"', 1), r"kind: expected one of"),
    (lambda t: t + "\nfoo = 1\n", r"unknown key 'foo'"),
    (lambda t: t.replace("then =", "thn ="), r"rules\[0\]: unknown key 'thn'"),
    (lambda t: 'and = "max"\n' + t, r"and: unknown operator 'max'"),
    (lambda t: "n_points = 1\n" + t, r"n_points: must be an integer >= 2"),
    (lambda t: "bogus = 1\n" + t, r"\(top level\): unknown key 'bogus'"),
    (lambda t: t + "\n[[rules\n", r"invalid TOML"),
    (lambda t: t.replace('{ label = "P", kind = "triangle", params = [0, 1, 1] }]',
                         '{ label = "N", kind = "triangle", params = [0, 1, 1] }]', 1),
     r"duplicate label 'N'"),
    (lambda t: t.replace("[output]", "[outpt]"), r"unknown key 'outpt'"),
    (lambda t: t.replace("params = [0, 1, 1] }]", "params = [0, 1, 1], fou = -2 }]", 1),
     r"fou: must be a finite number >= 0"),
])
def test_bad_files_give_one_line_naming_the_field(edit, match):
    with pytest.raises(FloatsError, match=match) as ei:
        loads_system(edit(BASE), "sys.toml")
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith("sys.toml: ")


def test_missing_file(tmp_path):
    with pytest.raises(FloatsError, match="no such file"):
        load_system(tmp_path / "nope.toml")


def test_rule_tables_in_toml():
    t = BASE.replace('[[rules]]\nif = { e = "N" }\nthen = "N"\n', "")
    t = t.replace('universe = [-1, 1]\nsets = [{ label = "N", kind = "triangle", params = '
                  '[-1, -1, 0] },\n        { label = "P", kind = "triangle", params = [0, 1, 1] }]'
                  '\n[output]',
                  'universe = [-1, 1]\nsets = [{ label = "N", kind = "triangle", params = '
                  '[-1, -1, 0] },\n        { label = "P", kind = "triangle", params = [0, 1, 1] }]'
                  '\n[[inputs]]\nname = "d"\nuniverse = [0, 2]\nsets = [{ label = "S", kind = '
                  '"gaussian", params = [0, 1] }]\n[output]', 1)
    t += ('\n[[rule_tables]]\nrows = "e"\ncols = "d"\nrow_labels = ["N", "P"]\n'
          'col_labels = ["S"]\ncells = [["N"], ["-"]]\nweight = 0.5\n')
    s = loads_system(t)
    assert s.rules == (Rule((("e", "N"), ("d", "S")), "N", 0.5),)
    bad = t.replace('cells = [["N"], ["-"]]', 'cells = [["N"]]')
    with pytest.raises(FloatsError, match=r"rule_tables\[0\]: rule_table: 1 rows"):
        loads_system(bad)


def test_lag_number_and_default_lag():
    t = BASE.replace("params = [0, 1, 1] }]", "params = [0, 1, 1], lower_lag = 0.2 }]", 1)
    s = loads_system(t)
    mf = s.inputs[0].terms[1].mf
    assert isinstance(mf, LagSet) and mf.lag == (0.2, 0.2) and mf.scale == 1.0
    assert loads_system(dumps_system(s)) == s


def test_fou_and_lower_together_rejected():
    t = BASE.replace("params = [0, 1, 1] }]", "params = [0, 1, 1], fou = 0.1, lower_scale = 0.5 }]",
                     1)
    with pytest.raises(FloatsError, match="only one of"):
        loads_system(t)


def test_inline_floats_are_exact():
    s = fou_shift(loads_system(BASE), 0.1 + 0.2)  # 0.30000000000000004
    back = loads_system(dumps_system(s))
    assert back.inputs[0].terms[0].mf.fou == 0.1 + 0.2
    assert st is not None
