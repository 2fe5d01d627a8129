"""Start the boatd daemon (PyPI ``boatd`` 3.2.0) with floats' driver, or with any config.

Why a launcher and not boatd's own ``boatd`` command: boatd 3.2.0 reads its YAML with
``yaml.load(f)`` and no ``Loader``, which PyYAML 6 (the only PyYAML that installs on today's
Pythons: 5.4.1's source no longer builds) refuses with a TypeError, so the ``boatd`` command
fails before it starts. :func:`run_boatd` gives boatd's config module a ``yaml`` whose ``load``
uses PyYAML's ``SafeLoader`` (only that module sees it; nothing else in the process changes),
then calls ``boatd.run()`` exactly as the ``boatd`` command would. It also checks the config
first, because boatd fails with a traceback on a config without ``plugins:`` or ``behaviours:``
(lists, which may be empty) and on a missing ``boatd:`` section.

boatd imports the ``imp`` module, removed in Python 3.12: there :func:`boatd_unavailable` says
so and floats cannot start boatd (``floats control --boatd`` needs no boatd import and works on
any Python).

:func:`write_config` writes a working config for floats' driver
(:mod:`floats.protocol.boatd_driver`) and a ``waypoint_file`` with the course's waypoints, so
boatd's ``GET /waypoints`` serves them.
"""

from __future__ import annotations

import importlib.util
import math
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

from floats.errors import FloatsError

from .simboat import ServeConfig, check_boat_settings

STARTS = ("command", "now")


@dataclass(frozen=True)
class DriverConfig:
    """The ``floats:`` section of boatd's YAML: what the driver simulates."""

    course: str = "single-25"
    wind: str = "A"
    seed: int = 0
    model: str = "tracksail"
    speed: float = 1.0
    time_limit_s: float = 600.0
    start: str = "command"
    log: str | None = None
    sync_s: float | None = None

    def __post_init__(self):
        if self.start not in STARTS:
            raise FloatsError(f"floats.start: must be one of {', '.join(STARTS)}, "
                              f"got {self.start!r}")
        check_boat_settings(self, ("speed", "time_limit_s"), lambda name: f"floats.{name}")
        if self.sync_s is not None and (
                isinstance(self.sync_s, bool) or not isinstance(self.sync_s, (int, float))
                or not math.isfinite(self.sync_s) or self.sync_s <= 0):
            raise FloatsError(f"floats.sync_s: must be a number of seconds > 0 or null, "
                              f"got {self.sync_s!r}")
        from floats.sim.courses import get_course
        from floats.sim.wind import get_wind

        for name, get in (("course", get_course), ("wind", get_wind)):
            try:
                get(getattr(self, name))
            except FloatsError as exc:
                msg = str(exc)
                raise FloatsError(f"floats.{name}: {msg.removeprefix(name + ': ')}") from None

    def serve_config(self) -> ServeConfig:
        return ServeConfig(course=self.course, wind=self.wind, seed=self.seed, model=self.model,
                           speed=self.speed, time_limit_s=self.time_limit_s,
                           start="connect", on_end="exit", log_path=self.log)

    @classmethod
    def from_mapping(cls, section) -> DriverConfig:
        """From the parsed ``floats:`` section (a dict, or None for every default)."""
        if section is None:
            section = {}
        if not isinstance(section, dict):
            raise FloatsError("floats: expected a mapping of the driver's settings, got "
                              f"{type(section).__name__}")
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(section) - known)
        if unknown:
            raise FloatsError(f"floats.{unknown[0]}: unknown setting (known: "
                              f"{', '.join(sorted(known))})")
        kw = dict(section)
        for name in ("course", "wind", "model", "start"):
            if name in kw and not isinstance(kw[name], str):
                raise FloatsError(f"floats.{name}: expected a string, got {kw[name]!r}")
        if kw.get("log") is not None and not isinstance(kw["log"], str):
            raise FloatsError(f"floats.log: expected a file name or null, got {kw['log']!r}")
        return cls(**kw)


class BoatdUnavailable(FloatsError):
    """boatd cannot be imported here: a runtime failure (exit 1), not bad input."""

    exit_code = 1


def boatd_unavailable() -> str | None:
    """Why boatd cannot be used here (one line), or None when it can."""
    if importlib.util.find_spec("boatd") is None:
        return ("boatd is not installed (pip install 'floats[boatd]'; it needs Python <= 3.11, "
                f"this is {sys.version_info.major}.{sys.version_info.minor})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # boatd imports imp
            import boatd  # noqa: F401
    except ImportError as exc:
        return (f"boatd cannot be imported on Python {sys.version_info.major}."
                f"{sys.version_info.minor} ({exc}; boatd 3.2.0 needs the imp module, removed "
                "in Python 3.12)")
    return None


def driver_file() -> str:
    """The file of floats' boatd driver, for a config's ``driver: file:``."""
    spec = importlib.util.find_spec("floats.protocol.boatd_driver")
    return str(Path(spec.origin).resolve())


def _yaml_str(v) -> str:
    import json

    return json.dumps(v)  # a JSON string is a YAML string


def write_config(directory, *, course: str = "single-25", wind: str = "A", seed: int = 0,
                 model: str = "tracksail", speed: float = 1.0, time_limit_s: float = 600.0,
                 host: str = "127.0.0.1", port: int = 2222, start: str = "command",
                 log: str | None = None, sync_s: float | None = None,
                 wind_filtering: bool = False) -> Path:
    """Write ``boatd-config.yaml`` (and ``waypoints.txt``) for floats' driver into
    ``directory``; returns the config's path. Checks the driver's settings first."""
    from floats.sim import geo, get_course

    DriverConfig(course=course, wind=wind, seed=seed, model=model, speed=speed,
                 time_limit_s=time_limit_s, start=start, log=log, sync_s=sync_s)
    if not 0 <= int(port) <= 65535:
        raise FloatsError(f"--port: must be in 0..65535, got {port!r}")
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    c = get_course(course)
    wp = d / "waypoints.txt"
    lines = []
    for x, y in c.waypoints:
        lat, lon = geo.to_latlon(float(x), float(y))
        lines.append(f"{lat!r} {lon!r}\n")
    wp.write_text("".join(lines))
    text = f"""\
# boatd 3.2.0 config for floats' simulated boat (written by floats boatd)
boatd:
    port: {int(port)}
    interface: {host}

plugins: []        # boatd fails without this list (it may be empty)
behaviours: []     # behaviours boatd may start itself; floats control --boatd runs outside

driver:
    file: {_yaml_str(driver_file())}

# boatd averages the driver's wind direction unless this is off; floats' driver reports the
# simulated wind as it is
wind_filtering:
    enabled: {'true' if wind_filtering else 'false'}

waypoint_file: {_yaml_str(str(wp.resolve()))}

floats:
    course: {_yaml_str(course)}
    wind: {_yaml_str(wind)}
    seed: {int(seed)}
    model: {_yaml_str(model)}
    speed: {float(speed)!r}
    time_limit_s: {float(time_limit_s)!r}
    start: {_yaml_str(start)}
    log: {_yaml_str(log) if log is not None else 'null'}
    sync_s: {repr(float(sync_s)) if sync_s is not None else 'null'}
"""
    path = d / "boatd-config.yaml"
    path.write_text(text)
    return path


def read_yaml(path, what: str) -> dict:
    """A YAML mapping from ``path`` (PyYAML's safe loader); FloatsError names ``what``."""
    import yaml

    try:
        doc = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise FloatsError(f"{what}: cannot read {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise FloatsError(f"{what}: {path} is not valid YAML: "
                          f"{' '.join(str(exc).split())}") from None
    if not isinstance(doc, dict):
        raise FloatsError(f"{what}: {path} is not a YAML mapping")
    return doc


def check_config(path) -> dict:
    """Read a boatd YAML and check what boatd 3.2.0 needs but does not check itself; returns
    the parsed document. A FloatsError names the file and the key at fault."""
    p = Path(path)
    doc = read_yaml(p, "--config")
    b = doc.get("boatd")
    if not isinstance(b, dict) or "port" not in b or "interface" not in b:
        raise FloatsError(f"--config: {p}: needs boatd: with port: and interface:")
    port = b["port"]
    if isinstance(port, bool) or not isinstance(port, int) or not 0 < port <= 65535:
        raise FloatsError(f"--config: {p}: boatd.port must be an integer in 1..65535, "
                          f"got {port!r}")
    for key in ("plugins", "behaviours"):
        if not isinstance(doc.get(key), list):
            raise FloatsError(f"--config: {p}: needs {key}: as a list (boatd 3.2.0 fails "
                              f"without it; {key}: [] for none)")
    drv = doc.get("driver")
    if not isinstance(drv, dict) or ("file" in drv) == ("module" in drv):
        raise FloatsError(f"--config: {p}: needs driver: with one of file: or module:")
    if "file" in drv and not Path(str(drv["file"])).expanduser().is_file():
        raise FloatsError(f"--config: {p}: driver.file: no such file: {drv['file']}")
    wf = doc.get("waypoint_file")
    if wf is not None and not Path(str(wf)).is_file():
        raise FloatsError(f"--config: {p}: waypoint_file: no such file: {wf}")
    if "file" in drv and Path(str(drv["file"])).resolve() == Path(driver_file()):
        try:
            DriverConfig.from_mapping(doc.get("floats"))
        except FloatsError as exc:
            raise FloatsError(f"--config: {p}: {exc}") from None
    return doc


class _SafeYaml:
    """What boatd's config module sees as ``yaml``: ``load`` with PyYAML's SafeLoader."""

    def __init__(self, yaml):
        self._yaml = yaml

    def load(self, stream, Loader=None):  # noqa: N803 - PyYAML's keyword
        return self._yaml.load(stream, Loader=Loader or self._yaml.SafeLoader)

    def __getattr__(self, name):
        return getattr(self._yaml, name)


def run_boatd(config_path) -> None:
    """Run boatd on ``config_path`` in this process until it quits (``POST /`` with
    ``{"quit": true}``, Ctrl-C or SIGTERM). Raises FloatsError when boatd cannot be
    imported or the config is bad."""
    reason = boatd_unavailable()
    if reason:
        raise BoatdUnavailable(reason)
    path = str(Path(config_path).resolve())
    check_config(path)
    import yaml

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import boatd
        import boatd.config

    boatd.config.yaml = _SafeYaml(yaml)
    argv = sys.argv
    sys.argv = ["boatd", path]  # boatd parses its own command line; the driver reads it too
    try:
        boatd.run()
    finally:
        sys.argv = argv


__all__ = ["DriverConfig", "boatd_unavailable", "driver_file", "write_config", "check_config",
           "run_boatd", "BoatdUnavailable"]
