"""Rendering a sailing episode: the picture of ``floats view``'s page, drawn with matplotlib.

The frame shows what the page shows: the course (start, the legs, every mark with its reach
circle and name), the track so far, the boat as a triangle along its heading, the wind as an
arrow blowing downwind with its direction and speed (an inset in the top-left corner of the
chart, redrawn as the wind changes), the rudder and sheet as gauges under the chart, and a
title with the time, the waypoint, the heading error and the RMSE so far. Labels have places of
their own (the title above the chart, the gauges below the axis title, the wind's text inside
its inset), so none is drawn over another.

``rgb_array``: an (H, W, 3) uint8 array drawn off-screen with matplotlib's Agg canvas (no pyplot,
no global backend change), 480 × 400 pixels (H × W) by default. ``human``: the same picture in a
pyplot window, refreshed at ``render_fps``; where no window can be opened (no display, or a
non-interactive matplotlib backend) the env warns once, says why, and draws nothing — use
``rgb_array`` there. matplotlib is imported only when a frame is first drawn.
"""

from __future__ import annotations

import math

import numpy as np

WIND_COLOUR = "#1f77b4"  # the page's wind colour (matplotlib's tab:blue)
MARK_COLOUR = "#ff7f0e"
BOAT_COLOUR = "#d62728"  # the page's first boat colour
GAUGE_COLOUR = "#3b6ea5"
CHART = (0.15, 0.23, 0.82, 0.67)  # the course chart, figure fractions (left, bottom, w, h)
WIND_INSET = (0.02, 0.67, 0.23, 0.31)  # the wind inset, fractions of the chart


def wind_arrow_xy(wind_from_deg: float, length: float = 0.8):
    """Tail and head of the wind arrow in a unit inset (y up): it blows towards
    ``wind_from_deg + 180``, centred on the origin."""
    to = math.radians((wind_from_deg + 180.0) % 360.0)
    dx, dy = math.sin(to) * length, math.cos(to) * length
    return (-dx, -dy), (dx, dy)


class CourseRenderer:
    def __init__(self, human: bool = False, fps: float = 10.0, size_px=(400, 480), dpi=80):
        self.human = human
        self.fps = float(fps)
        self.size_px = size_px
        self.dpi = dpi
        self._fig = None
        self._course = None
        self._disabled = False

    def _setup(self, course):
        from matplotlib.patches import Circle, FancyArrow

        w, h = self.size_px
        if self.human:
            import matplotlib.pyplot as plt

            plt.ion()
            fig = plt.figure(figsize=(w / self.dpi, h / self.dpi), dpi=self.dpi)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            fig = Figure(figsize=(w / self.dpi, h / self.dpi), dpi=self.dpi)
            FigureCanvasAgg(fig)
        ax = fig.add_axes(CHART)
        pts = np.array([course.start_xy, *course.waypoints], dtype=float)
        ax.plot(pts[:, 0], pts[:, 1], ls=":", color="0.5", lw=1)
        ax.plot(*course.start_xy, marker="s", color="k", ms=5, ls="none")
        for i, (x, y) in enumerate(course.waypoints):
            ax.add_patch(Circle((x, y), course.radius_m, fill=False, color=MARK_COLOUR, lw=1.5))
            ax.annotate(f"WP{i}", (x + course.radius_m, y), xytext=(3, 2),
                        textcoords="offset points", fontsize=7, color="#a55")
        (self._line,) = ax.plot([], [], lw=1.5, color=BOAT_COLOUR)
        (self._boat,) = ax.plot([], [], marker=(3, 0, 0), ms=10, color=BOAT_COLOUR, ls="none",
                                mec="k", mew=0.8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (m, east)", fontsize=7, labelpad=1)
        ax.set_ylabel("y (m, north)", fontsize=7, labelpad=1)
        self._pts = pts
        self._pad = max(course.radius_m * 3.0,
                        0.15 * max(np.ptp(pts[:, 0]), np.ptp(pts[:, 1]), 1.0))

        # the wind: an inset in the chart's top-left corner (axes coordinates, so it stays put)
        wi = ax.inset_axes(WIND_INSET)
        cw, ch = self._px()
        iw, ih = WIND_INSET[2] * cw, WIND_INSET[3] * ch
        half = 3.2 * iw / ih / 2.0  # equal scales: y spans -2.0..1.2
        wi.set_xlim(-half, half)
        wi.set_ylim(-2.0, 1.2)
        wi.set_xticks([])
        wi.set_yticks([])
        wi.set_facecolor((1, 1, 1, 0.92))
        for sp in wi.spines.values():
            sp.set_color("#99a")
        wi.add_patch(Circle((0, 0), 0.95, fill=False, color="#ccd", lw=1))
        wi.text(0, 1.0, "N", fontsize=6, color="#777", ha="center", va="bottom")
        self._wind_text = wi.text(0, -1.12, "", fontsize=6.5, color="0.15", ha="center",
                                  va="top", linespacing=1.1)
        self._wind_arrow = None
        self._wind_ax = wi
        self._arrow_cls = FancyArrow

        # the gauges under the chart: rudder (centre zero, ±90°) and sheet (0..90°)
        self._gauges = {}
        for name, rect, lo, hi in (("rudder", (0.15, 0.045, 0.36, 0.03), -90.0, 90.0),
                                   ("sheet", (0.61, 0.045, 0.36, 0.03), 0.0, 90.0)):
            g = fig.add_axes(rect)
            g.set_xlim(lo, hi)
            g.set_ylim(0, 1)
            g.set_yticks([])
            g.set_xticks([lo, 0.0, hi] if lo < 0 else [lo, hi])
            g.tick_params(labelsize=6, length=2, pad=1)
            g.set_facecolor("#e6e9ee")
            if lo < 0:
                g.axvline(0.0, color="#555", lw=0.8)
            bar = g.barh([0.5], [0.0], left=[0.0], height=1.0, color=GAUGE_COLOUR)[0]
            label = g.text(0.0, 1.25, "", transform=g.transAxes, fontsize=7, ha="left",
                           va="bottom")
            self._gauges[name] = (bar, label)
        self._title = fig.text(0.5, 0.985, "", fontsize=8, ha="center", va="top",
                               linespacing=1.3)
        self._fig, self._ax, self._course = fig, ax, course

    def _set_wind(self, wind_from_deg: float, speed_ms: float) -> None:
        if self._wind_arrow is not None:
            self._wind_arrow.remove()
            self._wind_arrow = None
        if math.isfinite(wind_from_deg):
            (x0, y0), (x1, y1) = wind_arrow_xy(wind_from_deg)
            self._wind_arrow = self._wind_ax.add_patch(self._arrow_cls(
                x0, y0, x1 - x0, y1 - y0, width=0.09, head_width=0.38, head_length=0.38,
                length_includes_head=True, color=WIND_COLOUR))
            self._wind_text.set_text(f"wind from {wind_from_deg:.0f}°\n{speed_ms:.1f} m/s")
        else:
            self._wind_text.set_text("wind –")

    def _px(self, rect=CHART):
        """The pixel size of a figure-fraction rectangle (the chart's position is fixed)."""
        W, H = self.size_px
        return rect[2] * W, rect[3] * H

    def _set_limits(self, xy) -> None:
        """Everything in view (course and track), centred, with equal scales on both axes."""
        pts = np.vstack([self._pts, xy]) if len(xy) else self._pts
        p = self._pad
        x0, x1 = pts[:, 0].min() - p, pts[:, 0].max() + p
        y0, y1 = pts[:, 1].min() - p, pts[:, 1].max() + p
        w, h = self._px()
        scale = max((x1 - x0) / w, (y1 - y0) / h)  # metres per pixel
        cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
        self._ax.set_xlim(cx - scale * w / 2.0, cx + scale * w / 2.0)
        self._ax.set_ylim(cy - scale * h / 2.0, cy + scale * h / 2.0)

    def draw(self, course, track, fleet, i: int):
        if self._disabled:
            return None
        if self.human:
            from .sailing import display_available

            ok, why = display_available()
            if not ok:
                import gymnasium as gym

                gym.logger.warn(f"render: human mode needs a window and cannot open one: {why}; "
                                "nothing is drawn (use render_mode='rgb_array')")
                self._disabled = True
                return None
        s = fleet.s
        if self._fig is None or course is not self._course:
            self.close()
            self._setup(course)
        xy = np.asarray(track, dtype=float).reshape(-1, 2)
        self._line.set_data(xy[:, 0], xy[:, 1])
        # a triangle marker rotated to the heading (matplotlib's angle is counter-clockwise
        # from pointing up, compass headings are clockwise from north)
        self._boat.set_marker((3, 0, -float(s.heading_deg[i])))
        self._boat.set_data([xy[-1, 0]], [xy[-1, 1]])
        self._set_limits(xy)
        self._set_wind(float(s.wind_dir_deg[i]), float(s.wind_speed_ms[i]))
        rudder, sheet = float(fleet.rudder[i]), float(fleet.sheet[i])
        for name, v in (("rudder", rudder), ("sheet", sheet)):
            bar, label = self._gauges[name]
            lo, hi = (-90.0, 90.0) if name == "rudder" else (0.0, 90.0)
            v = min(max(v, lo), hi) if math.isfinite(v) else 0.0
            bar.set_x(min(0.0, v))
            bar.set_width(abs(v))
            label.set_text(f"{name} {v:+.0f}°" if name == "rudder" else f"{name} {v:.0f}°")
        m = fleet.metrics(i)
        n_wp = len(course.waypoints)
        wp = min(int(s.waypoint_index[i]), n_wp)
        self._title.set_text(f"t = {float(s.time_s[i]):.0f} s   waypoint {wp} / {n_wp}\n"
                             f"e = {float(fleet.e[i]):+.1f}°   RMSE {m['rmse_deg']:.2f}°")
        fig = self._fig
        if self.human:
            import matplotlib.pyplot as plt

            fig.canvas.draw_idle()
            plt.pause(1.0 / self.fps)
            return None
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self):
        if self._fig is not None and self.human:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = None
        self._course = None
