"""Course plots: waypoints as circles of the reach radius, one or more tracks, and the wind.

Used by ``floats sail --plot`` and by the report's course figures. matplotlib is imported inside
the functions (Agg backend), so importing this module costs nothing.
"""

from __future__ import annotations

import numpy as np


def draw_course(ax, course, *, wind_from_deg: float | None = None) -> None:
    """Draw a course on an axes: start, waypoints as reach circles, the ideal legs, and an arrow
    showing where the wind blows (from ``wind_from_deg``, compass degrees)."""
    from matplotlib.patches import Circle

    pts = np.array([course.start_xy, *course.waypoints], dtype=float)
    ax.plot(pts[:, 0], pts[:, 1], ls=":", color="0.5", lw=1, label="legs")
    ax.plot(*course.start_xy, marker="s", color="k", ms=5, ls="none", label="start")
    for i, (x, y) in enumerate(course.waypoints):
        ax.add_patch(Circle((x, y), course.radius_m, fill=False, color="tab:orange", lw=1.5))
        ax.annotate(f"WP{i}", (x, y), xytext=(6, 6), textcoords="offset points", fontsize=8)
    if wind_from_deg is not None and np.isfinite(wind_from_deg):
        span = max(np.ptp(pts[:, 1]), np.ptp(pts[:, 0]), 100.0)
        to = np.deg2rad((wind_from_deg + 180.0) % 360.0)
        x0 = pts[:, 0].min() - 0.25 * span
        y0 = pts[:, 1].min() + 0.5 * span
        L = 0.15 * span
        ax.annotate("", xy=(x0 + L * np.sin(to), y0 + L * np.cos(to)), xytext=(x0, y0),
                    arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 2})
        ax.text(x0, y0 - 0.05 * span, f"wind from {wind_from_deg:.0f}°", color="tab:blue",
                fontsize=8, ha="center", va="top")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")


def plot_run(path, course, tracks, *, title: str = "", wind_from_deg: float | None = None):
    """Save a course plot with one or more tracks to ``path`` (PNG/SVG by extension).

    ``tracks`` is a sequence of ``(label, x_m, y_m)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 7), layout="constrained")
    draw_course(ax, course, wind_from_deg=wind_from_deg)
    for label, x, y in tracks:
        ax.plot(x, y, lw=1.5, label=label)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
