"""Imported by the local executor's forkserver (preload): sails two tiny runs so that the
simulator's, controllers' and engine's numba kernels are loaded once in the forkserver and every
worker forked from it starts warm. Best effort: any failure is ignored (workers then warm up on
their first batch, as without this module)."""

from __future__ import annotations


def _warm() -> None:
    try:
        from floats.control import ControllerSpec, RunSetup, simulate

        for spec in (ControllerSpec("t1"), ControllerSpec("it2", fou=10.0)):
            simulate(spec, [RunSetup("double-50", "I", 0)], time_limit_s=5.0)
    except Exception:  # noqa: BLE001 - warming is an optimisation only
        pass


_warm()
