"""floats.fuzzy: type-1 and interval type-2 Mamdani fuzzy systems, batch-first and compiled.

Public API::

    Triangle, Trapezoid, Gaussian, Gauss2, Bell,
    PiecewiseLinear                                    type-1 membership functions
    IntervalSet, ShiftedSet, LagSet                    interval type-2 sets (inputs and outputs)
    ZSlices                                            general type-2 sets (zSlices)
    Term, Variable, Rule, rule_table, FuzzySystem      building systems
    fou_shift(system, fou, consequents=False)          IT2 by moving sets sideways
    system.evaluate(x, type_reduction=None) -> Inference(y, yl, yr)
    fou_shift(system, fou, zslices=K)                  general type-2 (triangular secondary MF)
    load_system(path), save_system(system, path)       TOML (docs/fuzzy-toml.md); .fis too
    floats.fuzzy.fis: load_fis, dumps_fis, save_fis     MATLAB .fis files (docs/fuzzy-fis.md)
    centroid_interval(x, lower, upper, algorithm)      type-reduce one IT2 set on points x

The numba kernels are compiled on first use (and cached on disk), not at import.
"""

from floats.fuzzy.io import dumps_system, load_system, loads_system, save_system
from floats.fuzzy.sets import (
    Bell,
    Gauss2,
    Gaussian,
    IntervalSet,
    LagSet,
    PiecewiseLinear,
    ShiftedSet,
    Term,
    Trapezoid,
    Triangle,
    ZSlices,
    upper_lower,
)
from floats.fuzzy.system import (
    ALGORITHMS,
    FORMS,
    FuzzySystem,
    Inference,
    Rule,
    Variable,
    fou_shift,
    parse_type_reduction,
    rule_table,
    type1_of,
)
from floats.fuzzy.typereduce import centroid_interval

__all__ = [
    "ALGORITHMS",
    "Bell",
    "FORMS",
    "FuzzySystem",
    "Gauss2",
    "Gaussian",
    "Inference",
    "IntervalSet",
    "LagSet",
    "PiecewiseLinear",
    "Rule",
    "ShiftedSet",
    "Term",
    "Trapezoid",
    "Triangle",
    "Variable",
    "ZSlices",
    "centroid_interval",
    "dumps_system",
    "fou_shift",
    "load_system",
    "loads_system",
    "parse_type_reduction",
    "rule_table",
    "save_system",
    "type1_of",
    "upper_lower",
]
