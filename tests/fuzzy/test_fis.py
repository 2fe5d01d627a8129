"""MATLAB .fis files: hand-written files evaluate to hand-computed outputs, TOML -> .fis -> TOML
round trips are exact, and what the engine cannot express is one error naming the line."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from floats.errors import FloatsError
from floats.fuzzy import (
    Bell,
    FuzzySystem,
    Gauss2,
    Gaussian,
    LagSet,
    Rule,
    Term,
    Trapezoid,
    Triangle,
    Variable,
    dumps_system,
    load_system,
    loads_system,
)
from floats.fuzzy.fis import dumps_fis, loads_fis, save_fis

TIPPER = """\
[System]
Name='tipper'
Type='mamdani'
Version=2.0
NumInputs=2
NumOutputs=1
NumRules=3
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='service'
Range=[0 10]
NumMFs=3
MF1='poor':'gaussmf',[1.5 0]
MF2='good':'gaussmf',[1.5 5]
MF3='excellent':'gaussmf',[1.5 10]

[Input2]
Name='food'
Range=[0 10]
NumMFs=2
MF1='rancid':'trapmf',[0 0 1 3]
MF2='delicious':'trapmf',[7 9 10 10]

[Output1]
Name='tip'
Range=[0 30]
NumMFs=3
MF1='cheap':'trimf',[0 5 10]
MF2='average':'trimf',[10 15 20]
MF3='generous':'trimf',[20 25 30]

[Rules]
1 1, 1 (1) : 2
2 0, 2 (1) : 1
3 2, 3 (1) : 2
"""


def test_tipper_matches_matlab_documented_value():
    # MATLAB's documentation of evalfis: evalfis(readfis('tipper'), [1 2]) = 5.5586
    s = loads_fis(TIPPER)
    assert s.n_points == 101 and not s.is_type2
    assert abs(s([[1.0, 2.0]])[0] - 5.5586) < 5e-5


def _file(mf_a: str, rules: str, two_inputs: bool = False, system_extra: str = "",
          ftype: str = "mamdani", mf_b: str = "'trimf',[0 10 20]") -> str:
    second = ""
    if two_inputs:
        second = """
[Input2]
Name='z'
Range=[0 10]
NumMFs=1
MF1='C':'trimf',[0 10 20]
"""
    return f"""[System]
Name='hand'
Type='{ftype}'
NumInputs={2 if two_inputs else 1}
NumOutputs=1
AndMethod='min'
OrMethod='max'
ImpMethod='prod'
AggMethod='max'
DefuzzMethod='centroid'
{system_extra}
[Input1]
Name='x'
Range=[0 10]
NumMFs=2
MF1='A':{mf_a}
MF2='B':{mf_b}
{second}
[Output1]
Name='y'
Range=[0 10]
NumMFs=2
MF1='Left':'trimf',[0 1 2]
MF2='Right':'trimf',[8 9 10]

[Rules]
{rules}
"""


def _y(f1, f2):
    # prod implication, two output sets that never overlap, each symmetric on the 101-point
    # grid: the centroid is the firing-weighted mean of their centres 1 and 9
    return (f1 * 1 + f2 * 9) / (f1 + f2)


@pytest.mark.parametrize("mf_a, x, mu", [
    ("'trimf',[0 5 10]", 2.5, 0.5),
    ("'trapmf',[1 2 3 4]", 3.5, 0.5),
    ("'trapmf',[0 0 1 3]", 2.0, 0.5),
    ("'gaussmf',[2 5]", 7.0, math.exp(-0.5)),
    ("'gauss2mf',[1 2 3 6]", 8.0, math.exp(-0.5 * (2 / 3) ** 2)),
    ("'gauss2mf',[1 2 3 6]", 1.0, math.exp(-0.5)),
    ("'gauss2mf',[1 2 3 6]", 4.0, 1.0),
    ("'gbellmf',[2 4 5]", 7.0, 0.5),
    ("'gbellmf',[2 4 5]", 5.0, 1.0),
])
def test_each_mf_shape_hand_computed(mf_a, x, mu):
    s = loads_fis(_file(mf_a, "1, 1 (1) : 1\n2, 2 (1) : 1"))
    b = x / 10  # trimf [0 10 20]
    assert abs(s([[x]])[0] - _y(mu, b)) < 1e-12


@pytest.mark.parametrize("rules, x, z, f1, f2", [
    ("1 0, 1 (1) : 1\n2 0, 2 (0.5) : 1", 2.5, 5, 0.5, 0.25 * 0.5),  # weight
    ("-1 0, 1 (1) : 1\n2 0, 2 (1) : 1", 2.5, 5, 1 - 0.5, 0.25),  # NOT
    ("1 1, 1 (1) : 1\n2 0, 2 (1) : 1", 2.5, 3, min(0.5, 0.3), 0.25),  # AND (min)
    ("1 1, 1 (1) : 2\n2 0, 2 (1) : 1", 2.5, 8, max(0.5, 0.8), 0.25),  # OR (max)
    ("1 -1, 1 (1) : 2\n2 0, 2 (1) : 1", 2.5, 3, max(0.5, 0.7), 0.25),  # OR with NOT
    ("1 0 1 1 1\n2 0 2 1 1", 2.5, 5, 0.5, 0.25),  # the old all-numbers rule form
    ("1 1, 1 (1) : 1\n2 0, 2 (1) : 1\n0 1, 0 (1) : 1", 2.5, 3, 0.3, 0.25),  # no-output rule
])
def test_rule_forms_hand_computed(rules, x, z, f1, f2):
    s = loads_fis(_file("'trimf',[0 5 10]", rules, two_inputs=True))
    assert abs(s([[x, z]])[0] - _y(f1, f2)) < 1e-12


def test_and_prod():
    text = _file("'trimf',[0 5 10]", "1 1, 1 (1) : 1\n2 0, 2 (1) : 1", two_inputs=True)
    s = loads_fis(text.replace("AndMethod='min'", "AndMethod='prod'"))
    assert abs(s([[2.5, 3]])[0] - _y(0.5 * 0.3, 0.25)) < 1e-12


@pytest.mark.parametrize("spec", [",[0.8 0.2 0.2]", ",[0.8 0.2]",
                                  ",'LowerScale',0.8,'LowerLag',[0.2 0.2]",
                                  ",'LowerScale',0.8,'LowerLag',0.2"])
def test_type2_lower_scale_lag_hand_computed(spec):
    text = _file("'trimf',[0 5 10]" + spec, "1, 1 (1) : 1\n2, 2 (1) : 1",
                 ftype="mamdanitype2", system_extra="TypeReductionMethod='karnikmendel'",
                 mf_b="'trimf',[0 10 20]" + spec)
    s = loads_fis(text)
    assert s.is_type2 and s.type_reduction == "km"
    assert isinstance(s.inputs[0].terms[0].mf, LagSet)
    x = 3.5
    fu1, fu2 = 0.7, 0.35

    def low(u):
        return 0.8 * min(max((u - 0.2) / 0.8, 0.0), 1.0)

    fl1, fl2 = low(fu1), low(fu2)
    r = s.evaluate([[x]])
    # two separated blobs: yl puts upper weight on the left blob and lower on the right one,
    # yr the reverse (both lie between the blobs here)
    yl = (fu1 * 1 + fl2 * 9) / (fu1 + fl2)
    yr = (fl1 * 1 + fu2 * 9) / (fl1 + fu2)
    assert abs(r.yl[0] - yl) < 1e-12 and abs(r.yr[0] - yr) < 1e-12
    assert abs(r.y[0] - 0.5 * (yl + yr)) < 1e-12


def test_explicit_upper_lower_lines():
    text = _file("'trimf',[0 5 10]", "1, 1 (1) : 1\n2, 2 (1) : 1", ftype="mamdanitype2")
    text = text.replace("MF1='A':'trimf',[0 5 10]",
                        "MF1U='A':'trimf',[0 5 10]\nMF1L='A':'trimf',[1 5 9 0.5]")
    s = loads_fis(text)
    up = s.inputs[0].terms[0].mf.upper
    lo = s.inputs[0].terms[0].mf.lower
    assert up == Triangle(0, 5, 10) and lo == Triangle(1, 5, 9, height=0.5)


@pytest.mark.parametrize("edit, line, match", [
    (("Type='mamdani'", "Type='sugeno'"), 3, "only Mamdani"),
    (("AggMethod='max'", "AggMethod='sum'"), 9, "only max aggregation"),
    (("DefuzzMethod='centroid'", "DefuzzMethod='bisector'"), 10, "only centroid"),
    (("AndMethod='min'", "AndMethod='mymin'"), 6, "AndMethod"),
    (("OrMethod='max'", "OrMethod='probor'"), 33, "OrMethod='probor'"),
    (("'trimf',[0 5 10]", "'sigmf',[2 5]"), 16, "sigmf"),
    (("'trimf',[0 5 10]", "'trimf',[0 5]"), 16, "needs 3 parameters"),
    (("'trimf',[0 5 10]", "'trimf',[5 0 10]"), 16, "a <= b <= c"),
    (("1 1, 1 (1) : 2", "1 1, -1 (1) : 2"), 33, "NOT consequent"),
    (("1 1, 1 (1) : 2", "1 1, 3 (1) : 2"), 33, "out of range"),
    (("1 1, 1 (1) : 2", "1 1, 1 (2) : 2"), 33, r"weight 2.0 is not in \[0, 1\]"),
    (("1 1, 1 (1) : 2", "1 1, 1 (1) : 3"), 33, "connection"),
    (("1 1, 1 (1) : 2", "0 0, 1 (1) : 1"), 33, "at least one antecedent"),
    (("1 1, 1 (1) : 2", "1 1 1, 1 (1) : 1"), 33, "3 antecedent indices"),
    (("1 1, 1 (1) : 2", "-2 1, 1 (1) : 1"), 33, None),  # NOT trimf is fine
    (("'gbellmf'", "'gbellmf'"), None, None),
])
def test_unsupported_is_one_error_naming_the_line(edit, line, match):
    text = _file("'trimf',[0 5 10]", "1 1, 1 (1) : 2\n2 0, 2 (1) : 1", two_inputs=True)
    assert edit[0] in text or edit[0] == "'gbellmf'"
    text = text.replace(*edit, 1)
    if match is None:
        loads_fis(text, "f.fis")
        return
    with pytest.raises(FloatsError, match=match) as ei:
        loads_fis(text, "f.fis")
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(f"f.fis: line {line}: "), msg


def test_not_of_a_gaussian_is_an_error_naming_the_line():
    text = _file("'gaussmf',[2 5]", "-1, 1 (1) : 1\n2, 2 (1) : 1")
    with pytest.raises(FloatsError, match=r"line 27: NOT 'A'"):
        loads_fis(text, "f.fis")


def test_not_becomes_a_complement_set():
    s = loads_fis(_file("'trapmf',[2 4 6 8]", "-1, 1 (1) : 1\n2, 2 (1) : 1"))
    t = s.inputs[0].term("NOT A")
    from floats.fuzzy import upper_lower

    xs = np.linspace(0, 10, 101)
    u, _ = upper_lower(t.mf, xs)
    a, _ = upper_lower(Trapezoid(2, 4, 6, 8), xs)
    np.testing.assert_allclose(u, 1 - a, atol=1e-15)


# --- round trips --------------------------------------------------------------------------------
def _ref_system():
    return load_system("tests/fuzzy/data/reference_pd.toml")


def test_reference_round_trips_toml_fis_toml(tmp_path):
    s = _ref_system()
    p = save_fis(s, tmp_path / "ref.fis")
    back = load_system(p)  # load_system reads .fis by the suffix
    assert back == s
    assert loads_system(dumps_system(back)) == s


_shape = st.sampled_from(["tri", "trap", "gauss", "gauss2", "bell", "shoulder"])


@st.composite
def _fis_system(draw, type2):
    def mf(lo, hi):
        k = draw(_shape)
        pts = sorted(draw(st.lists(st.floats(lo - 5, hi + 5, allow_subnormal=False),
                                   min_size=4, max_size=4)))
        w = hi - lo
        if k == "tri":
            m = Triangle(pts[0], pts[1], pts[3])
        elif k == "trap":
            m = Trapezoid(*pts)
        elif k == "shoulder":
            m = Trapezoid(-math.inf, -math.inf, pts[1], pts[2])
        elif k == "gauss":
            m = Gaussian(pts[1], draw(st.floats(0.05 * w, w)))
        elif k == "gauss2":
            m = Gauss2(draw(st.floats(0.05 * w, w)), pts[1], draw(st.floats(0.05 * w, w)),
                       pts[2])
        else:
            m = Bell(draw(st.floats(0.05 * w, w)), draw(st.sampled_from([0.5, 1, 2.5])), pts[1])
        if type2 and draw(st.booleans()):
            m = LagSet(m, draw(st.sampled_from([1.0, 0.9, 0.5])),
                       (draw(st.sampled_from([0.0, 0.2])), draw(st.sampled_from([0.1, 0.3]))))
        return m

    def var(name, out=False):
        lo = draw(st.floats(-100, 100, allow_subnormal=False))
        hi = lo + draw(st.floats(1, 100))
        n = draw(st.integers(1, 4))
        terms = []
        for i in range(n):
            m = mf(lo, hi)
            if out:
                m = Triangle(lo, 0.5 * (lo + hi), hi) if draw(st.booleans()) else m
                from floats.fuzzy import upper_lower

                if not np.any(upper_lower(m, np.linspace(lo, hi, 101))[0] > 0):
                    m = Triangle(lo, 0.5 * (lo + hi), hi)
            terms.append(Term(f"L{i}" if draw(st.booleans()) else f"set {i}", m))
        return Variable(name, (lo, hi), tuple(terms))

    n_in = draw(st.integers(1, 3))
    ins = tuple(var(f"in{j}") for j in range(n_in))
    out = var("out", out=True)
    rules = []
    for _ in range(draw(st.integers(1, 6))):
        used = draw(st.lists(st.integers(0, n_in - 1), min_size=1, max_size=n_in, unique=True))
        rules.append(Rule(tuple((ins[j].name, draw(st.sampled_from(ins[j].labels)))
                                for j in sorted(used)),  # .fis: in input order
                          draw(st.sampled_from(out.labels)), draw(st.sampled_from([1.0, 0.5]))))
    return FuzzySystem(ins, out, tuple(rules),
                       and_op=draw(st.sampled_from(["min", "prod"])),
                       implication=draw(st.sampled_from(["min", "prod"])),
                       defuzzification=draw(st.sampled_from(["centroid", "centre_of_sets"])),
                       type_reduction=draw(st.sampled_from(["exact", "km", "ekm", "eiasc",
                                                            "nie_tan"])),
                       n_points=draw(st.sampled_from([101, 601, 33])),
                       no_fire=draw(st.sampled_from([None, 0.25])),
                       set_centroid_points=draw(st.sampled_from([60001, 2001])),
                       name=draw(st.sampled_from(["", "a system"])))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_fis_system(type2=True))
def test_random_round_trips_type2(s):
    back = loads_fis(dumps_fis(s))
    # LowerScale 1 / LowerLag 0 reads back as the type-1 set it equals
    assert dumps_fis(back) == dumps_fis(s)
    assert loads_system(dumps_system(back)) == back
    x = np.array([[0.5 * sum(v.universe) for v in s.inputs]])
    np.testing.assert_array_equal(back.evaluate(x).y, s.evaluate(x).y)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_fis_system(type2=False))
def test_random_round_trips_type1_exactly(s):
    assert loads_fis(dumps_fis(s)) == s


def test_export_errors_name_the_set():
    from floats.fuzzy import fou_shift

    with pytest.raises(FloatsError, match="input 'e' set 'NB'.*ShiftedSet"):
        dumps_fis(fou_shift(_ref_system(), 10))


def test_cli_import_export(tmp_path, capsys):
    from floats.cli import main

    src = tmp_path / "tipper.fis"
    src.write_text(TIPPER)
    assert main(["fis", "import", str(src), "--out", str(tmp_path / "t.toml")]) == 0
    assert main(["fis", "export", str(tmp_path / "t.toml"), "--out", str(tmp_path / "t.fis")]) == 0
    assert load_system(tmp_path / "t.fis") == load_system(tmp_path / "t.toml")
    bad = tmp_path / "bad.fis"
    bad.write_text(TIPPER.replace("'gaussmf',[1.5 5]", "'sigmf',[1.5 5]"))
    assert main(["fis", "import", str(bad), "--out", str(tmp_path / "b.toml")]) == 2
    err = capsys.readouterr().err
    assert "line 19" in err and "sigmf" in err and "Traceback" not in err
    assert not (tmp_path / "b.toml").exists()
