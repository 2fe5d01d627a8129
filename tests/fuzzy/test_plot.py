"""Plots: one PNG per variable, a surface only for two inputs."""

import numpy as np
import pytest

from floats.errors import FloatsError
from floats.fuzzy import FuzzySystem, Rule, Term, Triangle, Variable, fou_shift
from floats.fuzzy.plot import plot_system, surface


def _one_input():
    x = Variable("speed ms", (0, 1), (Term("lo", Triangle(0, 0, 1)), Term("hi", Triangle(0, 1, 1))))
    y = Variable("y", (0, 1), (Term("a", Triangle(0, 0, 1)), Term("b", Triangle(0, 1, 1))))
    return FuzzySystem((x,), y, (Rule({"speed ms": "lo"}, "a"), Rule({"speed ms": "hi"}, "b")))


def test_one_input_system_has_no_surface(tmp_path):
    paths = plot_system(fou_shift(_one_input(), 0.1), tmp_path)
    assert sorted(p.name for p in paths) == ["sets_speed_ms.png", "sets_y.png"]
    assert all(p.stat().st_size > 3000 for p in paths)
    with pytest.raises(FloatsError, match="two-input"):
        surface(_one_input())


def test_surface_grid_matches_evaluate(reference_system):
    g0, g1, y = surface(reference_system, n=5)
    assert y.shape == (5, 5)
    assert y[2, 2] == reference_system.evaluate([[g0[2, 2], g1[2, 2]]]).y[0]
    assert np.all(np.diff(y, axis=1) >= -1e-9)  # monotone in e for this PD table
