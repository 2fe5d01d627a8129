"""Courses: the study's seven layouts and any waypoint list (Python or TOML).

Every study course starts at (0, 0) heading north (0 deg), with the wind's mean direction from
astern (180 = from the south). Legs are 250 m long along north; ``v`` is the sideways (east)
offset of the middle waypoint:

=============  ===================================  ======================================
name           waypoints (x east, y north), metres  turns
=============  ===================================  ======================================
``single-0``   (0, 250) -> (0, 500)                 none (a straight line)
``single-v``   (0, 250) -> (v, 500)                 one of atan(v / 250)
``double-v``   (0, 250) -> (v, 500) -> (0, 750)     a second one, twice as large
=============  ===================================  ======================================

for v in {25, 50, 100}. A waypoint counts as reached within ``radius_m`` = 15 m (Tracksail's rule,
the gate's midpoint treated as a point); the course is finished when the last one is reached.

TOML format (``get_course(path)``)::

    name = "zigzag"                   # optional (default: the file's stem)
    waypoints = [[0, 250], [40, 500]] # at least one [x, y] pair, metres
    start = [0, 0]                    # optional
    start_heading_deg = 0             # optional
    radius_m = 15                     # optional
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from floats.errors import FloatsError

__all__ = ["Course", "STUDY_COURSES", "get_course", "load_course"]

#: The seven study courses in study order.
STUDY_COURSES: tuple[str, ...] = (
    "single-0",
    "single-25",
    "single-50",
    "single-100",
    "double-25",
    "double-50",
    "double-100",
)


@dataclass(frozen=True)
class Course:
    """A waypoint course. ``waypoints`` is a tuple of ``(x_m, y_m)``; the first leg runs from
    ``start_xy`` to ``waypoints[0]``."""

    name: str
    waypoints: tuple[tuple[float, float], ...]
    start_xy: tuple[float, float] = (0.0, 0.0)
    start_heading_deg: float = 0.0
    radius_m: float = 15.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "waypoints", _points(self.waypoints))
        start = _points([self.start_xy], field="course.start_xy")
        object.__setattr__(self, "start_xy", start[0])
        h = _finite(self.start_heading_deg, "course.start_heading_deg")
        h = h % 360.0
        object.__setattr__(self, "start_heading_deg", h - 360.0 if h >= 360.0 else h)
        r = _finite(self.radius_m, "course.radius_m")
        if r <= 0:
            raise FloatsError(f"course.radius_m: must be > 0, got {r!r}")
        object.__setattr__(self, "radius_m", r)

    @property
    def has_turns(self) -> bool:
        """True when any leg changes direction (False for ``single-0``)."""
        pts = (self.start_xy, *self.waypoints)
        for a, b, c in zip(pts, pts[1:], pts[2:]):
            cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
            if abs(cross) > 1e-9:
                return True
        return False

    @property
    def length_m(self) -> float:
        """Length of the polyline start -> waypoints."""
        pts = (self.start_xy, *self.waypoints)
        return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:]))


def _finite(value, field: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FloatsError(f"{field}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise FloatsError(f"{field}: must be finite, got {value!r}")
    return v


def _points(points, field: str = "course.waypoints") -> tuple[tuple[float, float], ...]:
    try:
        pts = [tuple(p) for p in points]
    except TypeError:
        raise FloatsError(f"{field}: expected a list of (x, y) pairs, got {points!r}") from None
    if len(pts) < 1:
        raise FloatsError(f"{field}: needs at least one waypoint")
    out = []
    for p in pts:
        if len(p) != 2:
            raise FloatsError(f"{field}: each point needs two numbers (x, y), got {p!r}")
        out.append((_finite(p[0], field), _finite(p[1], field)))
    return tuple(out)


def _study(name: str) -> Course | None:
    kind, _, v = name.partition("-")
    if kind not in ("single", "double") or v not in ("0", "25", "50", "100"):
        return None
    if kind == "double" and v == "0":
        return None
    off = float(v)
    pts = [(0.0, 250.0), (off, 500.0)]
    if kind == "double":
        pts.append((0.0, 750.0))
    return Course(name=name, waypoints=tuple(pts))


def load_course(path) -> Course:
    """Read a course from a TOML file (format in the module docstring)."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise FloatsError(f"course: no such course file {str(p)!r}") from None
    except tomllib.TOMLDecodeError as exc:
        raise FloatsError(f"course: {p}: not valid TOML ({exc})") from None
    known = {"name", "waypoints", "start", "start_heading_deg", "radius_m"}
    extra = sorted(set(data) - known)
    if extra:
        names = ", ".join(sorted(known))
        raise FloatsError(f"course: {p}: unknown key {extra[0]!r} (known: {names})")
    if "waypoints" not in data:
        raise FloatsError(f"course.waypoints: {p}: missing")
    return Course(
        name=str(data.get("name", p.stem)),
        waypoints=data["waypoints"],
        start_xy=tuple(data.get("start", (0.0, 0.0))),
        start_heading_deg=data.get("start_heading_deg", 0.0),
        radius_m=data.get("radius_m", 15.0),
    )


def get_course(name_or_path) -> Course:
    """A study course by name (see :data:`STUDY_COURSES`), a :class:`Course` as is, or a course
    read from a ``.toml`` file path."""
    if isinstance(name_or_path, Course):
        return name_or_path
    if isinstance(name_or_path, Path):
        return load_course(name_or_path)
    if not isinstance(name_or_path, str):
        raise FloatsError(f"course: expected a course name or a TOML path, got {name_or_path!r}")
    key = name_or_path.strip()
    course = _study(key.lower())
    if course is not None:
        return course
    if key.lower().endswith(".toml") or Path(key).is_file():
        return load_course(key)
    known = ", ".join(STUDY_COURSES)
    raise FloatsError(f"course: unknown course {name_or_path!r} (known: {known}, or a .toml file)")
