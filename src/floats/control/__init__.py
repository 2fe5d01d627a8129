"""floats.control: rudder controllers (T1, IT2, PID), sail trim, navigation, and simulate().

The names load on first use (PEP 562), so that importing a light submodule (``designs``,
``sail``, ``navigation``) does not load the simulator and its compiled kernels: the report
builds a design's system to draw its sets without them."""

from importlib import import_module

_WHERE = {
    **dict.fromkeys(("CONTROLLER_KINDS", "TRACE_FIELDS", "ControllerSpec", "RunResult",
                     "RunSetup", "default_rudder_system_path", "fuzzy_system_for",
                     "make_rudder", "simulate", "ticks_per_step"), "episode"),
    **dict.fromkeys(("default_rudder_system", "design_system"), "designs"),
    **dict.fromkeys(("Navigator", "heading_error", "wrap_180"), "navigation"),
    **dict.fromkeys(("FuzzyRudder", "PIDGains", "PIDRudder"), "rudder"),
    **dict.fromkeys(("angle_off_wind", "sail_trim"), "sail"),
}

__all__ = [
    "CONTROLLER_KINDS", "TRACE_FIELDS", "ControllerSpec", "RunResult", "RunSetup",
    "default_rudder_system", "default_rudder_system_path", "design_system",
    "fuzzy_system_for", "make_rudder", "simulate", "ticks_per_step", "Navigator",
    "heading_error", "wrap_180", "FuzzyRudder", "PIDGains", "PIDRudder", "angle_off_wind",
    "sail_trim",
]


def __getattr__(name: str):
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'floats.control' has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{where}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
