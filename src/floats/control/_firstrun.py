"""A command's first run: compile the numba kernels one boat's run needs, on two processes.

Contract: :func:`compile_first` is called before a command sails or steers: ``floats sail``,
``floats control`` (``model`` None: the engine's kernels only), ``floats serve`` (no
controller: its boat's kernels only) and ``floats run``'s forkserver
(:mod:`floats.experiment._warm`). When numba's on-disk cache (``NUMBA_CACHE_DIR``, or next to
the installed modules) already holds the kernels the run needs it returns False at once,
having read only the cache indexes. Otherwise it calls ``say(COMPILING)`` and compiles them,
on two processes when the engine's kernels are missing, and returns True; the run then loads
every kernel from the cache. It compiles only what the run needs: the simulator's kernels of
its boat model (and the fused control step's, for a fuzzy controller), and for a fuzzy
controller the engine's ``infer`` variant of the centroid form with exact type-reduction and
trapezoid input sets (another type-reduction, centre of sets, other set shapes and general
type-2 compile when the run first uses them, in the run's process).

The split: a helper process (``python -m floats.control._firstrun MODEL``) compiles the
type-reduction kernels and the type-1 centroid of the aggregated set
(``floats.fuzzy._precompile``), says so on its stdout, then the simulator's kernels and the
fused control step's; this process meanwhile compiles the trapezoids' membership kernel (from
``infer``'s argument types: the compiled system makes its output grid with numpy) and the
pieces' kernels, then, once the helper's are cached, the engine's ``infer`` (which only loads
the kernels it calls). Measured per kernel (wall seconds at load ~3, one process alone,
``benchmarks/profile_compile.py``): this process ~1.5 import + 0.5 membership + 4.9 pieces
(seg_end 2.6 of them) + 4.5 infer; the helper ~0.7 import + 3.1 type-reduction + 1.3 type-1
centroid + 9.8 simulator and control step; in CPU seconds of a whole first run (load ~3.5)
this process ~10.2-11.8, the helper ~9.1-9.8. Before, the helper compiled seg_end and this
process every shape's membership kernel (mf_value, 2.5 s, and infer's own compilation grew
with it). Each kernel compiles in one process only
(tests/control/test_firstrun.py). A failed helper costs nothing but time: what it did not
cache compiles here when the run first calls it. Results do not depend on which process
compiled a kernel.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable, Iterable

__all__ = ["COMPILING", "compile_first", "needs_compiling", "uses_study_variant"]

COMPILING = "compiling kernels (first run only)…"


def _indexed(disp) -> bool:
    """Whether numba's on-disk cache holds machine code of ``disp`` for its current source
    (reads the index only). True when that cannot be told (numba's internals changed)."""
    try:
        return bool(disp._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba internals: assume cached (compile on use)
        return True


def _sim_kernels(model: str, fuzzy: bool) -> tuple:
    from floats.sim import _common

    if model == "dynamic":
        from floats.sim import dynamic

        sim = (dynamic.advance, _common.sense)
    else:
        from floats.sim import tracksail

        sim = (tracksail.advance, tracksail.drift_velocity, _common.sense)
    if not fuzzy:
        return sim
    from floats.control import _fast  # the fuzzy controllers' fused step

    return sim + (_fast.pre_engine, _fast.post_engine)


def _engine_cached() -> bool:
    try:
        from floats.fuzzy import _kernels, _membership

        if not _indexed(_membership.trap_moved):
            return False
        idx = _kernels.infer._cache._cache_file._load_index()
        # an entry's key starts with the signature; infer's 5th argument is `general`
        return any(str(key[0][4]) == "none" for key in idx)
    except Exception:  # noqa: BLE001 - numba internals: assume cached
        return True


def uses_study_variant(spec) -> bool:
    """Whether a run of the ControllerSpec ``spec`` calls the engine's study variant (a T1 or
    IT2 controller, centroid form, exact type-reduction for IT2; any type-reduction is exact
    for a type-1 centroid; every input set a triangle, trapezoid or shoulder, as in the
    shipped designs) rather than its general one or general type-2's kernel."""
    if spec.kind not in ("t1", "it2"):
        return False
    from floats.fuzzy import parse_type_reduction

    form, alg = parse_type_reduction(spec.type_reduction)
    if not (form == "centroid" and (spec.kind == "t1" or alg == "exact")):
        return False
    try:  # (a design file may have other shapes: those take the general variant)
        from floats.control.episode import fuzzy_system_for
        from floats.fuzzy._codes import is_trapezoid
        from floats.fuzzy.sets import encode_term

        for var in fuzzy_system_for(spec).inputs:
            for term in var.terms:
                (cu, mu, _), (cl, ml, _) = encode_term(term.mf, [])
                if not (is_trapezoid(cu, mu) and is_trapezoid(cl, ml)):
                    return False
    except Exception:  # noqa: BLE001 - a bad design is the run's to report: assume the study's
        return True
    return True


def needs_compiling(kinds: Iterable[str], model: str | None = "tracksail",
                    study: bool | None = None) -> tuple[bool, bool]:
    """(engine, simulator): whether a run of controllers of these ``kinds`` on the boat
    ``model`` (None: no simulator, as ``floats control`` steering a remote boat) must compile
    the engine's study variant / the simulator's kernels first. ``study``: whether the run
    calls that variant (None: if any controller is fuzzy; see :func:`uses_study_variant`)."""
    kinds = list(kinds)
    fuzzy = any(k != "pid" for k in kinds)
    engine = (fuzzy if study is None else study) and not _engine_cached()
    sim = model is not None and not all(_indexed(d) for d in _sim_kernels(model, fuzzy))
    return engine, sim


def _helper(model: str | None, engine: bool, fuzzy: bool) -> None:
    """The helper process's part (see the module's docstring)."""
    if engine:
        from floats.fuzzy import _precompile

        _precompile.compile_type_reduction()
        _precompile.compile_t1_centroid()
        print("engine", flush=True)
    if model is None:
        return
    from floats.control import ControllerSpec, RunSetup, simulate

    simulate(ControllerSpec("pid"), [RunSetup("double-50", "I", 0)], model=model,
             time_limit_s=5.0)
    if fuzzy:
        from floats.control import _fast

        _fast.warm()


def compile_first(kinds: Iterable[str], model: str | None = "tracksail",
                  say: Callable[[str], None] | None = None, study: bool | None = None,
                  also: tuple = ()) -> bool:
    """Compile, before a run of controllers of these ``kinds`` on the boat ``model`` (None:
    no simulator), the kernels it needs that numba's cache lacks; ``say(COMPILING)`` first if
    there are any. ``study`` as for :func:`needs_compiling` (False: the engine's kernels the
    run calls compile when it first calls them); ``also``: more numba dispatchers the run
    calls, which compile when it first calls them (said here too if the cache lacks them).
    Returns whether there were kernels to compile."""
    kinds = list(kinds)
    fuzzy = any(k != "pid" for k in kinds)
    engine, sim = needs_compiling(kinds, model, study)
    if not (engine or sim):
        if any(not _indexed(d) for d in also):
            if say is not None:
                say(COMPILING)
            return True
        return False
    if say is not None:
        say(COMPILING)
    helper = None
    if engine:  # the helper takes half the engine's kernels and the simulator's
        try:
            helper = subprocess.Popen([sys.executable, "-m", "floats.control._firstrun",
                                       model if sim else "-"], stdout=subprocess.PIPE,
                                      stderr=subprocess.DEVNULL, text=True)
        except OSError:  # no helper: everything compiles here, one kernel after the other
            helper = None
    try:
        if engine:
            import numpy as np

            from floats.control import default_rudder_system
            from floats.fuzzy import _precompile

            system = default_rudder_system()
            _precompile.compile_membership()
            _precompile.compile_pieces()
            if helper is not None:
                helper.stdout.readline()  # the helper's engine kernels are cached ('' if it
                helper.stdout.close()  # failed: infer then compiles them here)
            system.evaluate(np.zeros((1, len(system.inputs))))  # infer, the study's variant
            if helper is not None:
                helper.wait(timeout=600)
            elif sim:
                _helper(model, False, fuzzy)
        else:  # the simulator's only: here (a helper would only add its start-up)
            _helper(model, False, fuzzy)
    finally:
        if helper is not None and helper.poll() is None:
            helper.kill()
            helper.wait()
    return True


if __name__ == "__main__":  # the helper: MODEL ('-': none) and a fuzzy controller's kernels
    _helper(None if sys.argv[1] == "-" else sys.argv[1], True, True)
