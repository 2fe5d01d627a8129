"""A first run (floats.control._firstrun.compile_first, what `floats sail`, `floats control`
and `floats run`'s forkserver call) in a fresh numba cache, for the engine (as `floats
control`; the simulator's kernels a helper compiles by sailing a run): it says it compiles,
splits the engine's kernels over two processes without compiling any of them twice (that
works only while floats.fuzzy._precompile compiles them with exactly the argument types infer
calls them with; this process compiles none of the helper's: the type-reduction kernels and
the type-1 centroid),
compiles only the study's variant of the engine (trapezoid sets: no other shape's kernel),
leaves everything in the cache (a second process compiles nothing and says nothing, and
infers the same bits)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

MAIN = """
import json, sys
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, e):
        f = e.data["dispatcher"].py_func
        if f.__module__.startswith("floats."):
            compiled.append(f.__name__)
    def on_end(self, e):
        pass
event.register("numba:compile", Listener())
import numpy as np
from floats.control import _firstrun, default_rudder_system
from floats.fuzzy import _kernels, fou_shift
said = []
first = _firstrun.compile_first(["it2"], None, say=said.append)  # the engine's (as control)
before = set(compiled)
system = default_rudder_system()
x = np.array([[-30.0, 2.0], [5.0, -1.0], [60.0, 0.5]])
ys = [system.evaluate(x).y.tolist(), fou_shift(system, 10.0).evaluate(x, "exact").y.tolist()]
# the variants in the cache, as floats.experiment.progress.kernels_cached reads them
variants = sorted({str(k[0][4]) for k in _kernels.infer._cache._cache_file._load_index()})
print(json.dumps({"first": first, "said": said, "compiled": sorted(before), "variants": variants,
                  "then": sorted(set(compiled) - before), "ys": ys,
                  "needs": _firstrun.needs_compiling(["t1"], None)}))
"""

HELPERS = {"reduce_interval", "centroid", "_sums", "_exact", "max_centroid", "_max_at"}


def _run(cache):
    env = {"NUMBA_CACHE_DIR": str(cache), "PATH": "/usr/bin:/bin",
           **{k: v for k, v in os.environ.items() if k == "PYTHONPATH"}}
    out = subprocess.run([sys.executable, "-c", MAIN], env=env, check=True, timeout=600,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_a_first_run_compiles_on_two_processes_once(tmp_path):
    first = _run(tmp_path / "cache")
    assert first["first"] is True
    assert first["said"] == ["compiling kernels (first run only)…"]
    compiled = set(first["compiled"])
    assert {"infer", "trap_moved", "set_pieces", "piece_sums", "seg_end"} <= compiled
    assert "mf_values" not in compiled  # (the output grid's triangles: numpy)
    assert "mf_value" not in compiled  # (other shapes than trapezoids: the general variant)
    assert not compiled & {"advance", "sense", "pre_engine", "post_engine"}  # no simulator
    assert not compiled & HELPERS, compiled & HELPERS  # the helper's, loaded from the cache
    # the general type-reductions are not compiled (the study needs only the exact one)
    assert not compiled & {"_km_side", "_ekm_side", "_eiasc", "_wu_mendel", "exact_end",
                           "_chain_up", "_chain_down"}
    assert first["variants"] == ["none"]
    assert first["then"] == []  # nothing left to compile
    assert first["needs"] == [False, False]
    again = _run(tmp_path / "cache")
    assert again["first"] is False and again["said"] == []
    assert again["compiled"] + again["then"] == []
    assert again["ys"] == first["ys"]


def test_floats_control_compiles_the_engine_only_and_says_so(monkeypatch, capsys):
    """`floats control` steers a remote boat: it asks for the engine's kernels, not the
    simulator's, and says so before it connects (a PID needs nothing compiled)."""
    import socket

    from floats.cli import main
    from floats.control import _firstrun

    asked = []

    def needs(kinds, model, study=None):
        asked.append((list(kinds), model, study))
        return False, True

    monkeypatch.setattr(_firstrun, "needs_compiling", needs)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert main(["control", "--port", str(port), "--connect-wait", "0.05",
                 "--controller", "it2"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("floats control: compiling kernels (first run only)…\n"), err
    assert asked == [(["it2"], None, True)]
    asked.clear()  # KM type-reduction: the engine's general variant, compiled when first called
    assert main(["control", "--port", str(port), "--connect-wait", "0.05",
                 "--controller", "it2", "--type-reduction", "km"]) == 1
    assert asked == [(["it2"], None, False)]
    capsys.readouterr()
    monkeypatch.undo()
    assert _firstrun.needs_compiling(["pid"], None) == (False, False)
    assert _firstrun.needs_compiling(["it2"], None, study=False) == (False, False)


def test_which_runs_call_the_engines_study_variant():
    from floats.control import ControllerSpec
    from floats.control._firstrun import uses_study_variant

    assert uses_study_variant(ControllerSpec("it2", fou=10.0))
    assert uses_study_variant(ControllerSpec("t1"))
    assert uses_study_variant(ControllerSpec("t1", type_reduction="km"))  # T1: one centroid
    assert not uses_study_variant(ControllerSpec("it2", fou=10.0, type_reduction="km"))
    assert not uses_study_variant(ControllerSpec("it2", fou=10.0, type_reduction="cos"))
    assert not uses_study_variant(ControllerSpec("pid"))


def test_the_gym_envs_compile_their_boats_kernels_when_made_and_say_so(monkeypatch):
    """SailingEnv and SailingVectorEnv compile their boat's kernels when made (not on the
    first step) and warn that they do; the vector env's own kernels count too."""
    import pytest

    pytest.importorskip("gymnasium")
    from floats.control import _firstrun
    from floats.envs import SailingEnv
    from floats.envs.vector import SailingVectorEnv

    ran = []
    monkeypatch.setattr(_firstrun, "_helper", lambda *a: ran.append(a))
    monkeypatch.setattr(_firstrun, "needs_compiling", lambda *a: (False, True))
    with pytest.warns(UserWarning, match=r"SailingEnv: compiling kernels \(first run only\)"):
        SailingEnv(model="dynamic")
    assert ran == [("dynamic", False, False)]  # the simulator's, in this process
    with pytest.warns(UserWarning, match="SailingVectorEnv: compiling kernels"):
        SailingVectorEnv(2)
    monkeypatch.setattr(_firstrun, "needs_compiling", lambda *a: (False, False))
    monkeypatch.setattr(_firstrun, "_indexed", lambda d: d.py_func.__name__ != "observe")
    with pytest.warns(UserWarning, match="SailingVectorEnv: compiling kernels"):
        SailingVectorEnv(2)
    monkeypatch.setattr(_firstrun, "_indexed", lambda d: True)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        SailingEnv()
        SailingVectorEnv(2)


def test_a_design_of_other_shapes_does_not_call_the_study_variant(tmp_path):
    """A design file with Gaussian input sets takes the engine's general variant (the study
    variant compiles only triangles, trapezoids and shoulders), so a first run does not
    compile the study variant for it."""
    from dataclasses import replace

    from floats.control import ControllerSpec
    from floats.control._firstrun import uses_study_variant
    from floats.control.episode import fuzzy_system_for
    from floats.fuzzy import Gaussian, Term, save_system

    base = fuzzy_system_for(ControllerSpec("t1"))
    first = base.inputs[0]
    t0 = first.terms[len(first.terms) // 2]
    gauss = replace(base, inputs=(replace(first, terms=tuple(
        Term(t.label, Gaussian(0.0, 10.0)) if t is t0 else t for t in first.terms)),
        *base.inputs[1:]))
    path = save_system(gauss, tmp_path / "gauss.toml")
    assert uses_study_variant(ControllerSpec("t1"))
    assert uses_study_variant(ControllerSpec("t1", design=str(path))) is False
    assert uses_study_variant(ControllerSpec("it2", fou=10.0, design=str(path))) is False
