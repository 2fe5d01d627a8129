"""floats.control: rudder controllers (T1, IT2, PID), sail trim, navigation, and simulate()."""

from .episode import (
    CONTROLLER_KINDS,
    TRACE_FIELDS,
    ControllerSpec,
    RunResult,
    RunSetup,
    default_rudder_system,
    default_rudder_system_path,
    fuzzy_system_for,
    make_rudder,
    simulate,
    ticks_per_step,
)
from .navigation import Navigator, heading_error, wrap_180
from .rudder import FuzzyRudder, PIDGains, PIDRudder
from .sail import angle_off_wind, sail_trim

__all__ = [
    "CONTROLLER_KINDS", "TRACE_FIELDS", "ControllerSpec", "RunResult", "RunSetup",
    "default_rudder_system", "default_rudder_system_path", "fuzzy_system_for", "make_rudder",
    "simulate", "ticks_per_step", "Navigator", "heading_error", "wrap_180", "FuzzyRudder",
    "PIDGains", "PIDRudder", "angle_off_wind", "sail_trim",
]
