"""MATLAB Fuzzy Logic Toolbox ``.fis`` files: read and write Mamdani type-1 and interval type-2
systems (the format and what maps to what are documented in ``docs/fuzzy-fis.md``).

``loads_fis(text)`` / ``load_fis(path)`` parse a ``.fis`` file into a :class:`FuzzySystem`;
anything the engine cannot express (Sugeno systems, OR of several antecedents, sum aggregation,
other defuzzifiers, unknown MF types, a NOT consequent, ...) raises one
:class:`~floats.errors.FloatsError` naming the file and the line. ``dumps_fis(system)`` /
``save_fis(system, path)`` write one; settings MATLAB has no key for (the output grid
``n_points``, ``no_fire``, the centre-of-sets form, ...) are written as ``% floats:`` comment
lines, so ``loads_fis(dumps_fis(s)) == s``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from floats.errors import FloatsError
from floats.fuzzy.sets import (
    Bell,
    Gauss2,
    Gaussian,
    IntervalSet,
    LagSet,
    PiecewiseLinear,
    Term,
    Trapezoid,
    Triangle,
    is_type1_mf,
)
from floats.fuzzy.system import FuzzySystem, Rule, Variable

__all__ = ["load_fis", "loads_fis", "dumps_fis", "save_fis", "MATLAB_SAMPLE_POINTS"]

MATLAB_SAMPLE_POINTS = 101  # evalfis' default NumSamplePoints: the grid an imported file gets
_MF_TYPES = {"trimf": 3, "trapmf": 4, "gaussmf": 2, "gauss2mf": 4, "gbellmf": 3}
_TYPE_RED = {"karnikmendel": "km", "karnik_mendel": "km", "km": "km", "ekm": "ekm",
             "iasc": "eiasc", "eiasc": "eiasc", "wm": "wu_mendel", "wu_mendel": "wu_mendel",
             "nt": "nie_tan", "nie_tan": "nie_tan", "bmm": "bmm", "exact": "exact"}
_TYPE_RED_OUT = {"km": "karnikmendel", "ekm": "ekm", "eiasc": "eiasc"}
_FLOATS_KEYS = {"n_points": int, "set_centroid_points": int, "no_fire": float,
                "defuzzification": str, "type_reduction": str}


class _Err:
    def __init__(self, source: str):
        self.source = source

    def __call__(self, line: int | None, msg: str) -> FloatsError:
        where = f"{self.source}: line {line}" if line else self.source
        return FloatsError(f"{where}: {msg}")


# ---------------------------------------------------------------------------------------------
# reading
_TOKEN = re.compile(r"\s*(\[[^\]]*\]|'[^']*'|[^,\[\]']+)\s*(?:,|$)")


def _tokens(text: str) -> list[str] | None:
    out = []
    pos = 0
    text = text.strip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            return None
        out.append(m.group(1).strip())
        pos = m.end()
    return out


def _number(tok: str) -> float:
    t = tok.strip()
    low = t.lower()
    if low in ("inf", "+inf"):
        return math.inf
    if low == "-inf":
        return -math.inf
    v = float(t)
    if math.isnan(v):
        raise ValueError("NaN")
    return v


def _vector(tok: str) -> list[float]:
    t = tok.strip()
    if not (t.startswith("[") and t.endswith("]")):
        raise ValueError(f"expected [numbers], got {tok!r}")
    body = t[1:-1].replace(",", " ").replace(";", " ").split()
    return [_number(v) for v in body]


def _string(tok: str) -> str:
    t = tok.strip()
    if len(t) >= 2 and t[0] == t[-1] == "'":
        return t[1:-1]
    raise ValueError(f"expected a quoted string, got {tok!r}")


def _t1_mf(kind: str, params: list[float]):
    if kind == "trimf":
        return Triangle(*params)
    if kind == "trapmf":
        return Trapezoid(*params)
    if kind == "gaussmf":
        return Gaussian(params[1], params[0])
    if kind == "gauss2mf":
        return Gauss2(*params)
    return Bell(*params)


def _complement(mf, err, line: int, label: str):
    """The set NOT label (1 - membership) as a piecewise-linear set (exact for triangles and
    trapezoids); interval sets complement to (1 - lower, 1 - upper)."""
    if isinstance(mf, IntervalSet) or isinstance(mf, LagSet):
        raise err(line, f"NOT {label!r}: the complement of an interval type-2 set is not "
                        f"expressible as a LowerScale/LowerLag set")
    if isinstance(mf, Triangle | Trapezoid):
        h = mf.height
        a, b, c, d = (mf.a, mf.b, mf.b, mf.c) if isinstance(mf, Triangle) else mf.params
        pts = []
        if math.isfinite(a):
            pts += [(a, 1.0), (b, 1.0 - h)]
        else:
            pts += [(c, 1.0 - h)] if math.isfinite(c) else []
        if math.isfinite(d):
            pts += [(c, 1.0 - h), (d, 1.0)]
        else:
            pts += [(b, 1.0 - h)] if math.isfinite(b) else []
        # drop repeated points, keep order
        clean = []
        for p in pts:
            if not clean or clean[-1] != p:
                clean.append(p)
        if len(clean) < 2:
            raise err(line, f"NOT {label!r}: the complement is empty")
        return PiecewiseLinear(tuple(clean))
    raise err(line, f"NOT {label!r}: the engine has no NOT; a complement is expressible for "
                    f"trimf and trapmf sets only (this one is {type(mf).__name__})")


def _parse_mf(rest: str, err, line: int, type2: bool):
    """'label':'type',[params][, type-2 lower spec] -> (label, kind, mf)."""
    m = re.match(r"\s*'([^']*)'\s*:\s*(.*)$", rest)
    if not m:
        raise err(line, "expected MFn='label':'type',[params]")
    label = m.group(1)
    toks = _tokens(m.group(2))
    if not toks or len(toks) < 2:
        raise err(line, f"MF {label!r}: expected 'type',[params]")
    try:
        kind = _string(toks[0])
    except ValueError as exc:
        raise err(line, f"MF {label!r}: {exc}") from None
    if kind not in _MF_TYPES:
        raise err(line, f"MF {label!r}: MF type {kind!r} is not supported (supported: "
                        f"{', '.join(_MF_TYPES)})")
    try:
        params = _vector(toks[1])
    except ValueError as exc:
        raise err(line, f"MF {label!r}: params: {exc}") from None
    n = _MF_TYPES[kind]
    height = 1.0
    if len(params) == n + 1:  # explicit lower MFs of interval files may carry a height
        height = params.pop()
    if len(params) != n:
        raise err(line, f"MF {label!r}: {kind} needs {n} parameters, got {len(params)}")
    extra = toks[2:]
    scale, lag = 1.0, (0.0, 0.0)
    try:
        base = _t1_mf(kind, params)
        if height != 1.0:
            base = type(base)(*base.params, height=height)
        if extra:
            if extra[0].startswith("["):  # [LowerScale LowerLag] or [scale lagL lagR]
                v = _vector(extra[0])
                if len(extra) != 1 or len(v) not in (2, 3):
                    raise ValueError("type-2 MF: expected [LowerScale LowerLag] or "
                                     "[LowerScale LowerLagLeft LowerLagRight]")
                scale, lag = v[0], (v[1], v[1]) if len(v) == 2 else (v[1], v[2])
            else:  # 'LowerScale',k,'LowerLag',l or [l1 l2]
                if len(extra) % 2:
                    raise ValueError("type-2 MF: expected name, value pairs")
                for name_t, val_t in zip(extra[::2], extra[1::2]):
                    name = _string(name_t).lower()
                    if name == "lowerscale":
                        scale = _number(val_t)
                    elif name == "lowerlag":
                        v = _vector(val_t) if val_t.startswith("[") else [_number(val_t)]
                        if len(v) not in (1, 2):
                            raise ValueError("LowerLag: one or two numbers")
                        lag = (v[0], v[-1])
                    else:
                        raise ValueError(f"unknown MF property {name_t}")
            if not type2:
                raise ValueError("LowerScale/LowerLag need Type='mamdanitype2'")
            # LowerScale 1, LowerLag 0: lower == upper, i.e. the type-1 set itself
            mf = base if scale == 1.0 and lag == (0.0, 0.0) else LagSet(base, scale, lag)
        else:
            mf = base
    except (FloatsError, ValueError) as exc:
        raise err(line, f"MF {label!r}: {exc}") from None
    return label, mf


def _parse_rule(text: str, n_in: int, err, line: int):
    m = re.match(r"^([-\d\s.]+),([-\d\s.]+)\(\s*([^)]*)\)\s*:\s*(\d+)\s*$", text)
    if m:
        try:
            ante = [int(float(v)) for v in m.group(1).split()]
            cons = [int(float(v)) for v in m.group(2).split()]
            weight = float(m.group(3))
            conn = int(m.group(4))
        except ValueError:
            raise err(line, f"malformed rule {text!r}") from None
    else:  # the old all-numbers form: antecedents, consequent, weight, connection
        try:
            vals = [float(v) for v in text.replace(",", " ").replace(":", " ")
                    .replace("(", " ").replace(")", " ").split()]
        except ValueError:
            raise err(line, f"malformed rule {text!r} (expected 'i1 i2, o (w) : c')") from None
        if len(vals) != n_in + 3:
            raise err(line, f"malformed rule {text!r} (expected 'i1 i2, o (w) : c')")
        ante = [int(v) for v in vals[:n_in]]
        cons = [int(vals[n_in])]
        weight, conn = vals[n_in + 1], int(vals[n_in + 2])
    if len(ante) != n_in:
        raise err(line, f"rule has {len(ante)} antecedent indices for {n_in} inputs")
    if len(cons) != 1:
        raise err(line, f"rule has {len(cons)} consequent indices (one output is supported)")
    if conn not in (1, 2):
        raise err(line, f"rule connection must be 1 (AND) or 2 (OR), got {conn}")
    return ante, cons[0], weight, conn


def loads_fis(text: str, source: str = "<string>") -> FuzzySystem:
    """Parse a MATLAB ``.fis`` text (``source`` names it in error messages)."""
    err = _Err(source)
    sections: list[tuple[str, int, list[tuple[int, str]]]] = []
    floats_opts: dict = {}
    for no, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("%") or s.startswith("#"):
            m = re.match(r"^[%#]\s*floats:\s*([a-z_]+)\s*=\s*(.*?)\s*$", s)
            if m:
                key, val = m.groups()
                if key not in _FLOATS_KEYS:
                    raise err(no, f"unknown floats setting {key!r} (known: "
                                  f"{', '.join(_FLOATS_KEYS)})")
                try:
                    floats_opts[key] = _FLOATS_KEYS[key](val)
                except ValueError:
                    raise err(no, f"floats setting {key}: bad value {val!r}") from None
            continue
        m = re.match(r"^\[(\w+)\]$", s)
        if m:
            sections.append((m.group(1), no, []))
            continue
        if not sections:
            raise err(no, f"expected a [System] section first, got {s!r}")
        sections[-1][2].append((no, s))
    if not sections or sections[0][0] != "System":
        raise err(None, "no [System] section (is this a MATLAB .fis file?)")

    def kv(no, s):
        if "=" not in s:
            raise err(no, f"expected Key=Value, got {s!r}")
        k, v = s.split("=", 1)
        return k.strip(), v.strip()

    sysd: dict[str, tuple[int, str]] = {}
    for no, s in sections[0][2]:
        k, v = kv(no, s)
        sysd[k] = (no, v)

    def sval(key, default=None):
        if key not in sysd:
            if default is None:
                raise err(sections[0][1], f"[System] has no {key}")
            return default
        no, v = sysd[key]
        try:
            return _string(v)
        except ValueError:
            raise err(no, f"{key}: {v!r} is not a quoted string") from None

    def line_of(key):
        return sysd[key][0] if key in sysd else sections[0][1]

    ftype = sval("Type", "mamdani").lower()
    if ftype not in ("mamdani", "mamdanitype2"):
        raise err(line_of("Type"), f"Type={ftype!r}: only Mamdani systems ('mamdani', "
                                   f"'mamdanitype2') are supported")
    type2 = ftype == "mamdanitype2"
    name = sval("Name", "'untitled'") if "Name" in sysd else ""
    and_m = sval("AndMethod", "min").lower()
    if and_m not in ("min", "prod"):
        raise err(line_of("AndMethod"), f"AndMethod={and_m!r}: supported are min, prod")
    or_m = sval("OrMethod", "max").lower()
    imp = sval("ImpMethod", "min").lower()
    if imp not in ("min", "prod"):
        raise err(line_of("ImpMethod"), f"ImpMethod={imp!r}: supported are min, prod")
    agg = sval("AggMethod", "max").lower()
    if agg != "max":
        raise err(line_of("AggMethod"), f"AggMethod={agg!r}: only max aggregation is supported")
    dfz = sval("DefuzzMethod", "centroid").lower()
    if dfz != "centroid":
        raise err(line_of("DefuzzMethod"), f"DefuzzMethod={dfz!r}: only centroid is supported")
    tr = "km" if type2 else "exact"
    for key in ("TypeReductionMethod", "TypeRedMethod"):
        if key in sysd:
            v = re.sub(r"[\s-]", "_", sval(key).lower())
            v = v.replace("karnik_mendel", "karnikmendel")
            if v not in _TYPE_RED:
                raise err(line_of(key), f"{key}={sval(key)!r}: supported are "
                                        f"karnikmendel, ekm, iasc, eiasc, wm, nt, bmm")
            tr = _TYPE_RED[v]
    for key in ("NumOutputs",):
        if key in sysd and sysd[key][1] != "1":
            raise err(line_of(key), f"{key}={sysd[key][1]}: one output is supported")

    def variable(sec):
        title, no0, lines = sec
        d = {}
        mfs = []
        for no, s in lines:
            m = re.match(r"^MF(\d+)([UL]?)\s*=\s*(.*)$", s)
            if m:
                mfs.append((no, int(m.group(1)), m.group(2), m.group(3)))
                continue
            k, v = kv(no, s)
            d[k] = (no, v)
        if "Name" not in d:
            raise err(no0, f"[{title}] has no Name")
        try:
            vname = _string(d["Name"][1])
        except ValueError:
            raise err(d["Name"][0], "Name: expected a quoted string") from None
        if "Range" not in d:
            raise err(no0, f"[{title}] has no Range")
        try:
            rng = _vector(d["Range"][1])
            if len(rng) != 2:
                raise ValueError("two numbers")
        except ValueError as exc:
            raise err(d["Range"][0], f"Range: expected [lo hi] ({exc})") from None
        terms = []
        uppers: dict[int, tuple] = {}
        lowers: dict[int, tuple] = {}
        for no, idx, ul, rest in mfs:
            label, mf = _parse_mf(rest, err, no, type2 and not ul)
            if ul == "U":
                uppers[idx] = (no, label, mf)
            elif ul == "L":
                lowers[idx] = (no, label, mf)
            else:
                terms.append((idx, no, Term(label, mf)))
        for idx in sorted(set(uppers) | set(lowers)):
            if idx not in uppers or idx not in lowers:
                no = (uppers.get(idx) or lowers.get(idx))[0]
                raise err(no, f"MF{idx}: an explicit interval set needs both MF{idx}U and "
                              f"MF{idx}L")
            no, label, up = uppers[idx]
            try:
                terms.append((idx, no, Term(label, IntervalSet(up, lowers[idx][2]))))
            except FloatsError as exc:
                raise err(no, f"MF{idx}: {exc}") from None
        terms.sort(key=lambda t: t[0])
        if [t[0] for t in terms] != list(range(1, len(terms) + 1)):
            raise err(no0, f"[{title}]: MFs must be numbered MF1, MF2, ... without gaps")
        if "NumMFs" in d and d["NumMFs"][1] != str(len(terms)):
            raise err(d["NumMFs"][0], f"NumMFs={d['NumMFs'][1]} but {len(terms)} MFs given")
        try:
            var = Variable(vname, (rng[0], rng[1]), tuple(t[2] for t in terms))
        except FloatsError as exc:
            raise err(no0, f"[{title}]: {exc}") from None
        return var, [t[1] for t in terms]

    inputs, outputs, rule_sec = [], [], None
    for sec in sections[1:]:
        title = sec[0]
        if re.match(r"^Input\d+$", title):
            inputs.append((int(title[5:]), sec))
        elif re.match(r"^Output\d+$", title):
            outputs.append((int(title[6:]), sec))
        elif title == "Rules":
            rule_sec = sec
        else:
            raise err(sec[1], f"unknown section [{title}]")
    inputs.sort(key=lambda t: t[0])
    if [i for i, _ in inputs] != list(range(1, len(inputs) + 1)) or not inputs:
        raise err(None, "inputs must be sections [Input1], [Input2], ... (at least one)")
    if len(outputs) != 1 or outputs[0][0] != 1:
        raise err(outputs[1][1][1] if len(outputs) > 1 else None,
                  "exactly one output section [Output1] is supported")
    in_vars = [variable(sec) for _, sec in inputs]
    out_var, _ = variable(outputs[0][1])
    if "NumInputs" in sysd and sysd["NumInputs"][1] != str(len(in_vars)):
        raise err(line_of("NumInputs"), f"NumInputs={sysd['NumInputs'][1]} but "
                                        f"{len(in_vars)} [Input] sections")
    # NOT antecedents become complement sets added to their input
    extra_terms: list[list[Term]] = [[] for _ in in_vars]
    rules = []
    for no, s in (rule_sec[2] if rule_sec else []):
        ante, cons, weight, conn = _parse_rule(s, len(in_vars), err, no)
        if cons < 0:
            raise err(no, "a NOT consequent (negative output index) is not supported")
        if cons == 0:
            continue  # no output: the rule contributes nothing
        if cons > len(out_var.terms):
            raise err(no, f"output MF index {cons} out of range (1..{len(out_var.terms)})")
        used = [(j, a) for j, a in enumerate(ante) if a != 0]
        if not used:
            raise err(no, "a rule needs at least one antecedent (all indices are 0)")
        if conn == 2 and len(used) > 1 and or_m != "max":
            raise err(no, f"OR of several antecedents with OrMethod={or_m!r} is not supported "
                          f"(only max, which splits into one rule per antecedent)")
        pairs = []
        for j, a in used:
            var = in_vars[j][0]
            if abs(a) > len(var.terms):
                raise err(no, f"input {j + 1} MF index {a} out of range (1..{len(var.terms)})")
            t = var.terms[abs(a) - 1]
            if a > 0:
                pairs.append((var.name, t.label))
                continue
            nlabel = f"NOT {t.label}"
            if nlabel not in var.labels and all(x.label != nlabel for x in extra_terms[j]):
                extra_terms[j].append(Term(nlabel, _complement(t.mf, err, no, t.label)))
            pairs.append((var.name, nlabel))
        if not 0.0 <= weight <= 1.0:
            raise err(no, f"rule weight {weight} is not in [0, 1]")
        label = out_var.terms[cons - 1].label
        if conn == 2:
            # A OR B -> C with OrMethod max equals the rules A -> C and B -> C under max
            # aggregation (imp(max(a, b), C) = max(imp(a, C), imp(b, C)) for min and prod)
            rules.extend(Rule((p,), label, weight) for p in pairs)
        else:
            rules.append(Rule(tuple(pairs), label, weight))
    if not rules:
        raise err(rule_sec[1] if rule_sec else None, "no rules")
    inputs_final = []
    for (var, _), extra in zip(in_vars, extra_terms):
        if extra:
            var = Variable(var.name, var.universe, var.terms + tuple(extra))
        inputs_final.append(var)
    kw = dict(and_op=and_m, implication=imp, aggregation="max", defuzzification="centroid",
              type_reduction=tr, n_points=MATLAB_SAMPLE_POINTS, name=name)
    kw.update(floats_opts)
    try:
        return FuzzySystem(tuple(inputs_final), out_var, tuple(rules), **kw)
    except FloatsError as exc:
        raise err(None, str(exc)) from None


def load_fis(path) -> FuzzySystem:
    """Read a system from a MATLAB ``.fis`` file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise FloatsError(f"{p}: no such file") from None
    except UnicodeDecodeError:
        try:
            text = p.read_text(encoding="latin-1")
        except OSError as exc:
            raise FloatsError(f"{p}: cannot read ({exc})") from None
    except OSError as exc:
        raise FloatsError(f"{p}: cannot read ({exc})") from None
    return loads_fis(text, str(p))


# ---------------------------------------------------------------------------------------------
# writing
def _g(v: float) -> str:
    v = float(v)
    if math.isinf(v):
        return "Inf" if v > 0 else "-Inf"
    r = repr(v)
    return r[:-2] if r.endswith(".0") else r


def _vec(vals) -> str:
    return "[" + " ".join(_g(v) for v in vals) + "]"


def _q(text: str, what: str) -> str:
    if "'" in text or "\n" in text:
        raise FloatsError(f"{what} {text!r}: a MATLAB .fis name cannot contain quotes or "
                          f"newlines")
    return f"'{text}'"


def _mf_text(mf, where: str) -> tuple[str, list[float]]:
    if not is_type1_mf(mf) or isinstance(mf, PiecewiseLinear):
        raise FloatsError(f"{where}: a {type(mf).__name__} has no MATLAB MF type (supported: "
                          f"triangle, trapezoid, gaussian, gauss2, bell)")
    if mf.height != 1.0:
        raise FloatsError(f"{where}: MATLAB MFs have no height (height = {mf.height:g})")
    if isinstance(mf, Triangle):
        return "trimf", list(mf.params)
    if isinstance(mf, Trapezoid):
        return "trapmf", list(mf.params)
    if isinstance(mf, Gaussian):
        return "gaussmf", [mf.sigma, mf.mean]
    if isinstance(mf, Gauss2):
        return "gauss2mf", list(mf.params)
    return "gbellmf", list(mf.params)


def _var_text(title: str, var: Variable, type2: bool, what: str) -> list[str]:
    lines = [f"[{title}]", f"Name={_q(var.name, what)}", f"Range={_vec(var.universe)}",
             f"NumMFs={len(var.terms)}"]
    for i, t in enumerate(var.terms, start=1):
        where = f"{what} {var.name!r} set {t.label!r}"
        mf = t.mf
        extra = ""
        if isinstance(mf, LagSet):
            base = mf.upper
            extra = f",{_vec([mf.scale, mf.lag[0], mf.lag[1]])}"
        elif is_type1_mf(mf):
            base = mf
            if type2:
                extra = ",[1 0 0]"
        else:
            raise FloatsError(
                f"{where}: MATLAB type-2 sets are LowerScale/LowerLag forms of their upper MF; "
                f"a {type(mf).__name__} (fou shift, explicit lower MF or zSlices) has no .fis "
                f"form")
        kind, par = _mf_text(base, where)
        lines.append(f"MF{i}={_q(t.label, 'label')}:'{kind}',{_vec(par)}{extra}")
    return lines + [""]


def dumps_fis(system: FuzzySystem) -> str:
    """The ``.fis`` text of a system (Mamdani; ``mamdanitype2`` if any set is IT2)."""
    s = system
    type2 = s.is_type2
    lines = ["[System]", f"Name={_q(s.name, 'name')}",
             f"Type='{'mamdanitype2' if type2 else 'mamdani'}'",
             f"Version={'3.0' if type2 else '2.0'}",
             f"NumInputs={len(s.inputs)}", "NumOutputs=1", f"NumRules={len(s.rules)}",
             f"AndMethod='{s.and_op}'", "OrMethod='max'", f"ImpMethod='{s.implication}'",
             "AggMethod='max'", "DefuzzMethod='centroid'"]
    if type2:
        lines.append(f"TypeReductionMethod='{_TYPE_RED_OUT.get(s.type_reduction, 'karnikmendel')}'")
    # what MATLAB has no key for, as comments readfis skips and loads_fis reads back
    lines.append(f"% floats: n_points={s.n_points}")
    if s.set_centroid_points != 60001:
        lines.append(f"% floats: set_centroid_points={s.set_centroid_points}")
    if s.no_fire is not None:
        lines.append(f"% floats: no_fire={s.no_fire!r}")
    if s.defuzzification != "centroid":
        lines.append(f"% floats: defuzzification={s.defuzzification}")
    default_tr = s.type_reduction in _TYPE_RED_OUT if type2 else s.type_reduction == "exact"
    if not default_tr:
        lines.append(f"% floats: type_reduction={s.type_reduction}")
    lines.append("")
    for j, v in enumerate(s.inputs, start=1):
        lines += _var_text(f"Input{j}", v, type2, "input")
    lines += _var_text("Output1", s.output, type2, "output")
    lines.append("[Rules]")
    for r in s.rules:
        idx = []
        names = dict(r.antecedent)
        for v in s.inputs:
            idx.append(str(v.labels.index(names[v.name]) + 1) if v.name in names else "0")
        c = s.output.labels.index(r.consequent) + 1
        lines.append(f"{' '.join(idx)}, {c} ({_g(r.weight)}) : 1")
    return "\n".join(lines) + "\n"


def save_fis(system: FuzzySystem, path) -> Path:
    """Write a system as a MATLAB ``.fis`` file; returns the path."""
    text = dumps_fis(system)
    p = Path(path)
    try:
        p.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise FloatsError(f"{p}: cannot write ({exc})") from None
    return p
