"""The gym frame draws what ``floats view`` draws: the wind arrow (checked by its pixels), the
gauges, the readouts, and no label over another."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from floats.envs import SailingEnv  # noqa: E402
from floats.envs.render import WIND_COLOUR, CourseRenderer  # noqa: E402
from floats.sim import STUDY_COURSES, get_course  # noqa: E402


def _fleet(wind_from, speed=5.0, heading=0.0, rudder=0.0, sheet=0.0, wp=0, t=0.0):
    s = SimpleNamespace(heading_deg=[heading], wind_dir_deg=[wind_from], wind_speed_ms=[speed],
                        time_s=[t], waypoint_index=[wp])
    return SimpleNamespace(s=s, e=[0.0], rudder=[rudder], sheet=[sheet],
                           metrics=lambda i: {"rmse_deg": 1.5})


def _wind_pixels(r: CourseRenderer, frame):
    """Row/column offsets, from the inset's centre, of the pixels in the arrow's colour."""
    rgb = np.array([int(WIND_COLOUR[k:k + 2], 16) for k in (1, 3, 5)])
    H = frame.shape[0]
    wi = r._wind_ax
    bb = wi.get_window_extent()
    cx, cy = wi.transData.transform((0.0, 0.0))
    rows, cols = np.nonzero(np.abs(frame.astype(int) - rgb).sum(axis=2) < 40)
    inside = (cols >= bb.x0) & (cols <= bb.x1) & (rows >= H - bb.y1) & (rows <= H - bb.y0)
    return rows[inside] - (H - cy), cols[inside] - cx, int((~inside).sum())


@pytest.mark.parametrize("wind_from", [0.0, 45.0, 90.0, 168.0, 180.0, 270.0, 330.0])
def test_the_wind_arrow_is_drawn_pointing_downwind(wind_from):
    r = CourseRenderer()
    course = get_course("double-50")
    frame = r.draw(course, [course.start_xy], _fleet(wind_from), 0)
    dr, dc, outside = _wind_pixels(r, frame)
    assert len(dr) > 150, "no arrow in the wind inset"
    assert outside == 0, "the wind colour is used outside the inset"
    # the arrow head (the heavy end) is downwind of the centre, so the pixels' centroid lies
    # along the downwind direction (rows grow southwards, columns eastwards)
    to = np.deg2rad(wind_from + 180.0)
    south, east = -np.cos(to), np.sin(to)
    along = dr.mean() * south + dc.mean() * east
    across = dr.mean() * east - dc.mean() * south
    assert along > 1.5 and abs(across) < 1.0, (along, across)
    # the arrow's far end (its tip) is downwind too
    tip = np.argmax(dr * south + dc * east)
    assert dr[tip] * south + dc[tip] * east > 20
    # and the arrow is long: from one side of the compass circle to the other
    extent = np.hypot(dr, dc).max()
    assert extent > 20
    text = r._wind_text.get_text()
    assert text == f"wind from {wind_from:.0f}°\n5.0 m/s"


def test_the_arrow_follows_the_wind_as_it_changes():
    env = SailingEnv(render_mode="rgb_array", course="single-25", wind="D")
    env.reset(seed=3)
    r0 = env.render()
    d0 = float(env.unwrapped.fleet.s.wind_dir_deg[0])
    for _ in range(12):  # wind D changes every 4 s
        env.step(np.zeros(1, np.float32))
    r1 = env.render()
    d1 = float(env.unwrapped.fleet.s.wind_dir_deg[0])
    rend = env.unwrapped._renderer
    assert abs(d1 - d0) > 1.0
    a0, a1 = _wind_pixels(rend, r0), _wind_pixels(rend, r1)
    assert len(a0[0]) > 150 and len(a1[0]) > 150
    assert (a0[0].mean(), a0[1].mean()) != pytest.approx((a1[0].mean(), a1[1].mean()), abs=0.1)
    assert rend._wind_text.get_text().startswith(f"wind from {d1:.0f}°")
    env.close()


def _texts(fig):
    """Every label the frame shows: figure and axes texts, axis titles, and the tick labels of
    ticks inside the axes' view (matplotlib keeps, but does not draw, the others)."""
    found = [t for t in fig.texts]
    axes = list(fig.get_axes())
    axes += [c for ax in axes for c in ax.child_axes]  # the wind inset
    for ax in axes:
        found += list(ax.texts) + [ax.xaxis.label, ax.yaxis.label, ax.title]
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            for loc, lab in zip(axis.get_ticklocs(), axis.get_ticklabels()):
                if lo - 1e-9 <= loc <= hi + 1e-9:
                    found.append(lab)
    return [(t.get_text(), t.get_window_extent()) for t in found
            if t.get_visible() and t.get_text().strip()]


@pytest.mark.parametrize("course", STUDY_COURSES)
def test_no_label_over_another(course):
    c = get_course(course)
    r = CourseRenderer()
    track = [c.start_xy, (c.start_xy[0] + 5.0, c.start_xy[1] + 60.0)]
    r.draw(c, track, _fleet(168.0, rudder=-35.0, sheet=60.0, wp=1, t=123.0), 0)
    texts = _texts(r._fig)
    names = [t for t, _ in texts]
    assert any(n.startswith("wind from 168°") for n in names)
    assert "rudder -35°" in names and "sheet 60°" in names
    assert any(n.startswith("t = 123 s") and "RMSE 1.50°" in n for n in names)
    assert "x (m, east)" in names and "y (m, north)" in names
    for i, (ta, a) in enumerate(texts):
        for tb, b in texts[i + 1:]:
            assert not a.overlaps(b), f"{ta!r} overlaps {tb!r}"
    inset = r._wind_ax.get_window_extent()
    for t, bb in texts:
        if t.startswith("WP"):
            assert not bb.overlaps(inset), f"{t} under the wind inset"
    # every label inside the frame
    W, H = r.size_px
    for t, bb in texts:
        assert bb.x0 >= 0 and bb.y0 >= 0 and bb.x1 <= W and bb.y1 <= H, t


def test_gauges_show_rudder_and_sheet():
    r = CourseRenderer()
    c = get_course("single-25")
    r.draw(c, [c.start_xy], _fleet(0.0, rudder=45.0, sheet=90.0), 0)
    rb, _ = r._gauges["rudder"]
    sb, _ = r._gauges["sheet"]
    assert (rb.get_x(), rb.get_width()) == (0.0, 45.0)
    assert (sb.get_x(), sb.get_width()) == (0.0, 90.0)
    r.draw(c, [c.start_xy], _fleet(0.0, rudder=-200.0, sheet=float("nan")), 0)
    assert (rb.get_x(), rb.get_width()) == (-90.0, 90.0) and sb.get_width() == 0.0
