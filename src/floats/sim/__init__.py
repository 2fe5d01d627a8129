"""floats.sim: the sailing simulator (Tracksail-faithful boat, dynamic boat, wind, courses, world).

See ``docs/simulator.md`` for the models, and each module's docstring for its equations:
:mod:`~floats.sim.tracksail`, :mod:`~floats.sim.dynamic`, :mod:`~floats.sim.wind`,
:mod:`~floats.sim.courses`, :mod:`~floats.sim.world`, :mod:`~floats.sim.geo`.
"""

from floats.sim.courses import STUDY_COURSES, Course, get_course, load_course
from floats.sim.geo import from_latlon, to_latlon
from floats.sim.wind import (
    WIND_CONFIGS,
    WIND_LEVELS,
    WindConfig,
    constant_wind,
    get_wind,
    uniform_wind,
    wind_series,
)

_LAZY = {"World": "floats.sim.world", "Sensors": "floats.sim.world", "MODELS": "floats.sim.world"}


def __getattr__(name: str):
    """``World``, ``Sensors`` and ``MODELS`` are imported on first use: they load numba and the
    boat kernels, which reading a store (courses and winds only) does not need."""
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'floats.sim' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


__all__ = [
    "Course",
    "STUDY_COURSES",
    "get_course",
    "load_course",
    "WindConfig",
    "WIND_CONFIGS",
    "WIND_LEVELS",
    "get_wind",
    "constant_wind",
    "uniform_wind",
    "wind_series",
    "World",
    "Sensors",
    "MODELS",
    "to_latlon",
    "from_latlon",
]
