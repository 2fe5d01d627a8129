"""The compiled system's direct kernel call (issue 25): after the first call through numba's
dispatcher the compiled overload is called directly, for every kind of input array."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from floats.errors import FloatsError
from floats.fuzzy import _kernels, fou_shift, load_system

REF = Path(__file__).parent / "data" / "reference_pd.toml"


def _rows(n=40, seed=3):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-200, 200, n), rng.uniform(-100, 100, n)])


@pytest.mark.parametrize("tr", [None, "exact", "km", "centre_of_sets"])
def test_direct_call_equals_dispatcher(tr):
    it2 = fou_shift(load_system(REF), 10.0)
    x = _rows()
    first = it2.evaluate(x, tr)
    call = it2.compiled()._calls[tr]
    assert call[0] is not _kernels.infer  # resolved to the compiled overload
    again = it2.evaluate(x, tr)
    for a, b in zip(first, again):
        assert a.tobytes() == b.tobytes()
    one = [it2.evaluate(r, tr) for r in x]  # one row per call, each a 1-D view
    for k in range(3):
        assert np.array([o[k][0] for o in one]).tobytes() == first[k].tobytes()


def test_inputs_of_every_layout_are_copied_to_the_kernels_layout():
    t1 = load_system(REF)
    x = _rows()
    want = t1.evaluate(x).y.tobytes()
    ro = x.copy()
    ro.flags.writeable = False
    wide = np.zeros((x.shape[0], 4))
    wide[:, ::2] = x
    for v in (ro, np.asfortranarray(x), wide[:, ::2], x.astype(">f8"), x.astype(np.float32),
              x.tolist()):
        y = t1.evaluate(v).y
        if isinstance(v, np.ndarray) and v.dtype == np.float32:
            assert y.tobytes() == t1.evaluate(v.astype(np.float64)).y.tobytes()
        else:
            assert y.tobytes() == want
    assert t1.evaluate(wide[0, ::2]).y.tobytes() == t1.evaluate(x[:1]).y.tobytes()
    with pytest.raises(FloatsError, match=r"x: expected shape \(n, 2\)"):
        t1.evaluate(np.zeros((3, 3)))
    with pytest.raises(FloatsError, match=r"x: expected shape"):
        t1.evaluate(1.0)


def test_one_row_fast_path_takes_only_the_kernels_kind_of_row():
    """A 1-D float64 row that is C-contiguous, aligned and writeable goes to the kernel as a
    (1, n) view; any other row is checked and copied as before: same bits, same errors."""
    t1 = load_system(REF)
    x = _rows(5)
    want = [t1.evaluate(x[i:i + 1]).y.tobytes() for i in range(5)]
    for i in range(5):
        row = x[i].copy()
        ro = row.copy()
        ro.flags.writeable = False
        for v in (row, ro, row.astype(">f8"), row.tolist()):
            assert t1.evaluate(v).y.tobytes() == want[i]
        assert row.tobytes() == x[i].tobytes()  # the input is not written
    for bad in (np.zeros(3), np.zeros(1), np.zeros(0)):
        with pytest.raises(FloatsError, match=r"x: expected shape \(n, 2\)"):
            t1.evaluate(bad)


def _gaussian_inputs(system):
    """``system`` with every input set a Gaussian of the triangle's centre and half-width / 2."""
    from dataclasses import replace

    from floats.fuzzy import Gaussian, Term

    def gauss(t):
        a, b, c = (t.mf.a, t.mf.b, t.mf.c) if hasattr(t.mf, "c") else (None, None, None)
        if a is None or not (math.isfinite(a) and math.isfinite(c)):
            return t
        return Term(t.label, Gaussian(b, max((c - a) / 4.0, 1.0)))

    return replace(system, inputs=tuple(replace(v, terms=tuple(gauss(t) for t in v.terms))
                                        for v in system.inputs))


def test_the_study_variant_is_for_trapezoid_sets_only():
    """The centroid's exact variant (general None) compiles only the trapezoid sets' membership
    (a first run compiles no other shape's kernel); a system with other shapes takes the
    general variant, and a trapezoid system gives the same bits in either variant."""
    it2 = fou_shift(load_system(REF), 10.0)
    x = _rows()
    study = it2.evaluate(x, "exact")
    c = it2.compiled()
    assert c._traps and c._calls["exact"][3] is None
    c._traps = False  # the same system through the general variant
    c._calls.clear()
    general = it2.evaluate(x, "exact")
    assert c._calls["exact"][3] is not None
    for a, b in zip(study, general):
        assert a.tobytes() == b.tobytes()
    gauss = _gaussian_inputs(load_system(REF))
    assert any(t.mf.__class__.__name__ == "Gaussian" for v in gauss.inputs for t in v.terms)
    y = gauss.evaluate(x, "exact")
    assert not gauss.compiled()._traps and gauss.compiled()._calls["exact"][3] is not None
    assert np.isfinite(y.y).all()
