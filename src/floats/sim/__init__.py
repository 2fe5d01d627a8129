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
from floats.sim.world import MODELS, Sensors, World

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
