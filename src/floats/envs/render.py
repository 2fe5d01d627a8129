"""Rendering a sailing episode: a course-plot frame (waypoints, track so far, boat, wind).

``rgb_array``: an (H, W, 3) uint8 array drawn off-screen with matplotlib's Agg canvas (no pyplot,
no global backend change), 480 × 400 pixels by default. ``human``: the same picture in a pyplot
window, refreshed at ``render_fps``; where no window can be opened (no display, or a
non-interactive matplotlib backend) the env warns once, says why, and draws nothing — use
``rgb_array`` there. matplotlib is imported only when a frame is first drawn.
"""

from __future__ import annotations

import numpy as np


class CourseRenderer:
    def __init__(self, human: bool = False, fps: float = 10.0, size_px=(400, 480), dpi=80):
        self.human = human
        self.fps = float(fps)
        self.size_px = size_px
        self.dpi = dpi
        self._fig = None
        self._course = None
        self._disabled = False

    def _setup(self, course, wind_from_deg):
        from floats.analysis.course_plot import draw_course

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
        ax = fig.add_subplot(1, 1, 1)
        draw_course(ax, course, wind_from_deg=wind_from_deg)
        (self._line,) = ax.plot([], [], lw=1.5, color="tab:green", label="track")
        (self._boat,) = ax.plot([], [], marker=(3, 0, 0), ms=10, color="tab:red", ls="none")
        pts = np.array([course.start_xy, *course.waypoints], dtype=float)
        pad = max(course.radius_m * 3.0, 0.15 * max(np.ptp(pts[:, 0]), np.ptp(pts[:, 1]), 1.0))
        ax.set_xlim(pts[:, 0].min() - pad, pts[:, 0].max() + pad)
        ax.set_ylim(pts[:, 1].min() - pad, pts[:, 1].max() + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=7)
        fig.subplots_adjust(left=0.14, right=0.97, bottom=0.1, top=0.9)
        self._title = ax.set_title("", fontsize=8)
        self._fig, self._ax, self._course = fig, ax, course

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
            self._setup(course, float(s.wind_dir_deg[i]))
        xy = np.asarray(track, dtype=float).reshape(-1, 2)
        self._line.set_data(xy[:, 0], xy[:, 1])
        # a triangle marker rotated to the heading (matplotlib's angle is counter-clockwise
        # from pointing up, compass headings are clockwise from north)
        self._boat.set_marker((3, 0, -float(s.heading_deg[i])))
        self._boat.set_data([xy[-1, 0]], [xy[-1, 1]])
        m = fleet.metrics(i)
        self._title.set_text(f"t = {float(s.time_s[i]):.0f} s   e = {float(fleet.e[i]):+.1f}°   "
                             f"rudder {float(fleet.rudder[i]):+.0f}°   RMSE {m['rmse_deg']:.2f}°")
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
