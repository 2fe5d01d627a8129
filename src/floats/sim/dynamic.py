"""A 3-DOF sailing boat with inertia, in the style of Jaulin's sailboat model.

State per boat: position ``(x, y)`` (m, x east, y north), heading, speed ``v`` through the water
along the heading (m/s) and turn rate. The equations are written in the mathematical frame
(angle ``a`` counter-clockwise from east, ``a = 90 deg - compass heading``); the world converts
to compass degrees. The true wind has speed ``V`` and blows towards the mathematical angle
``psi = 90 deg - (w + 180 deg)`` where ``w`` is the compass direction it comes from.

Apparent wind in the boat's frame and the sail (boom) angle ``ds`` limited by the sheet
``ds_max`` (the sheet command in radians)::

    W_ap = (V cos(psi - a) - v,  V sin(psi - a)),   psi_ap = atan2(W_ap[1], W_ap[0])
    ds   = pi + psi_ap                 if cos(psi_ap) + cos(ds_max) <= 0   (sail free, luffing)
         = -sign(sin psi_ap) * ds_max  otherwise                           (sheet taut)

Forces and motion (explicit Euler over the tick ``dt_s``)::

    fs = p4 |W_ap| sin(ds - psi_ap)                     sail force
    fr = p5 v sin(dr)                                   rudder force
    dx/dt = v cos a + p1 V cos psi                      (drift downwind)
    dy/dt = v sin a + p1 V sin psi
    da/dt = omega
    dv/dt     = (fs sin ds - p11 fr sin dr - p2 v) / p9
    domega/dt = (fs (p6 - p7 cos ds) - p8 fr cos dr - (p3 |v| + p12) omega) / p10

Actuators follow the shared conventions: the rudder command ``r`` in [-90, 90] degrees (positive
turns clockwise) sets the blade angle ``dr = r * rudder_max_deg / 90`` (a real blade stalls past
about 45 deg, so full command = ``rudder_max_deg``, default 45); with Jaulin's signs a positive
``dr`` gives a negative ``domega/dt``, i.e. a clockwise turn. The sheet command is ``ds_max``.

Differences from the textbook constants (p1 = 0.1, p2 = 1, p3 = 6000, p4 = 1000, p5 = 2000, p6 = 1,
p7 = 1, p8 = 2, p9 = 300, p10 = 10000, p11 = 1), which make the boat faster than the wind: hull
friction is linear (``p2 v``, so every speed scales with the wind and the polar is one curve), the
sail and rudder forces are smaller, the rudder brakes less (``p11``), and a small constant yaw
damping ``p12`` keeps a stopped boat from spinning; the sail's lever arms and the yaw inertia
are smaller (see below). Our constants (:data:`DEFAULT_PARAMS`)::

    p1 = 0.05  drift (as Tracksail)       p2 = 60    hull friction (N s/m)
    p3 = 1000  yaw damping with speed     p4 = 120   sail lift
    p5 = 300   rudder lift                p6 = p7 = 0.2  sail lever arms (m)
    p8 = 2     rudder lever arm (m)       p9 = 300   mass (kg)
    p10 = 2000 yaw inertia (kg m^2)       p11 = 0.2  rudder brake
    p12 = 500  yaw damping at rest

Polar (steady speed / wind speed at the best sheet, heading held, :func:`polar_speed_ms`):
0 head to wind, about 0.06 at 20 deg off the wind, 0.12 at 30, 0.23 at 45, 0.36 at 60,
0.58 abeam (90), 0.69 at 120, 0.70 at 150 and 0.67 dead downwind: never faster than the wind, so
close-hauled work is slow and navigation should tack (no-go zone roughly inside 40 deg).
Acceleration time constant ``p9 / p2 = 5 s``. Full rudder at 3 m/s turns at about 15 deg/s
(yaw time constant ``p10 / (p3 v + p12)`` = 0.6 s). The sail's lever arms p6 = p7 = 0.2 give a
mild weather helm; with Jaulin's p6 = p7 = 1 (and our first p10 = 4000) the sail's yaw moment
when running is a fifth of full rudder and flips side at every gybe, and the study's 1 Hz fuzzy
rudder oscillates by +-50 deg (heading-error RMSE ~40 deg); with ours it holds courses to RMSE
~4 deg and finishes every study run (T1 controller, 7 courses x 9 winds x 10 seeds).

Sensors: ``speed_ms`` is ``v``; ``heading_deg`` is the compass heading (a float).

Options (``World(..., model="dynamic", **options)``): ``rudder_max_deg`` (0-90, default 45) and
any of ``p1``..``p12`` to override a constant. ``dt_s`` must be <= 0.25 s (explicit Euler).

A boat head to wind with no way on stays "in irons": the rudder force needs speed, and a luffing
sail gives neither drive nor yaw moment; only the leeway drift moves it. Left alone, the sail's
lever arm (``p6 - p7 cos ds``) makes the boat round up into the wind (weather helm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from floats.errors import FloatsError
from floats.sim._common import after_move, wind_index, wrap360

__all__ = ["DynamicOptions", "DEFAULT_PARAMS", "dynamic_options", "polar_speed_ms", "advance"]

DEFAULT_PARAMS: dict[str, float] = {
    "p1": 0.05,
    "p2": 60.0,
    "p3": 1000.0,
    "p4": 120.0,
    "p5": 300.0,
    "p6": 0.2,
    "p7": 0.2,
    "p8": 2.0,
    "p9": 300.0,
    "p10": 2000.0,
    "p11": 0.2,
    "p12": 500.0,
}

_POSITIVE = ("p9", "p10")

#: Largest tick for the explicit Euler integration (yaw time constant 0.19 s at 10 m/s: Euler is
#: stable below twice that).
MAX_DT_S = 0.25


@dataclass(frozen=True)
class DynamicOptions:
    rudder_max_deg: float = 45.0
    params: tuple[float, ...] = tuple(DEFAULT_PARAMS.values())


def dynamic_options(dt_s: float, **options) -> DynamicOptions:
    """Validate the model options (FloatsError naming the option)."""
    known = {"rudder_max_deg", *DEFAULT_PARAMS}
    params = dict(DEFAULT_PARAMS)
    rudder_max = 45.0
    for key, value in options.items():
        if key not in known:
            raise FloatsError(
                f"model option {key!r}: unknown for model 'dynamic' "
                f"(known: rudder_max_deg, p1..p12)"
            )
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise FloatsError(f"{key}: expected a number, got {value!r}") from None
        if not math.isfinite(v) or v < 0 or (key in _POSITIVE and v == 0):
            bound = "> 0" if key in _POSITIVE else ">= 0"
            raise FloatsError(f"{key}: must be a finite number {bound}, got {value!r}")
        if key == "rudder_max_deg":
            if v > 90:
                raise FloatsError(f"rudder_max_deg: must be in [0, 90], got {value!r}")
            rudder_max = v
        else:
            params[key] = v
    if dt_s > MAX_DT_S:
        raise FloatsError(
            f"dt_s: the dynamic model's explicit Euler step needs dt_s <= {MAX_DT_S}, got {dt_s!r}"
        )
    return DynamicOptions(rudder_max, tuple(params[k] for k in DEFAULT_PARAMS))


@njit(cache=True, inline="always")
def _derivs(a, v, omega, V, psi, ds_max, dr, p):
    """(dv/dt, domega/dt) and the drift-free velocity, for one boat."""
    wx = V * math.cos(psi - a) - v
    wy = V * math.sin(psi - a)
    psi_ap = math.atan2(wy, wx)
    w_ap = math.sqrt(wx * wx + wy * wy)
    if math.cos(psi_ap) + math.cos(ds_max) <= 0.0:
        ds = math.pi + psi_ap
    else:
        ds = -ds_max if math.sin(psi_ap) >= 0.0 else ds_max
    fs = p[3] * w_ap * math.sin(ds - psi_ap)
    fr = p[4] * v * math.sin(dr)
    dv = (fs * math.sin(ds) - p[10] * fr * math.sin(dr) - p[1] * v) / p[8]
    torque = fs * (p[5] - p[6] * math.cos(ds)) - p[7] * fr * math.cos(dr)
    dw = (torque - (p[2] * abs(v) + p[11]) * omega) / p[9]
    return dv, dw


@njit(cache=True)
def advance(
    n_ticks, x, y, heading, speed, omega, dist, ticks, wp, active, finished, dnf,
    wpx, wpy, n_wp, radius, wdir, wspd, tpp, rudder, sail,
    dt, limit_ticks, rudder_scale, p,
):  # fmt: skip
    """Advance every active boat by up to ``n_ticks`` ticks (in place). ``heading`` is compass
    degrees, ``omega`` the mathematical turn rate (rad/s, counter-clockwise positive)."""
    n = x.shape[0]
    n_val = wdir.shape[1]
    deg = math.pi / 180.0
    for i in range(n):
        if not active[i]:
            continue
        dr = rudder[i] * rudder_scale * deg
        ds_max = sail[i] * deg
        h = heading[i]
        v = speed[i]
        om = omega[i]
        for _ in range(n_ticks):
            # the angle is re-derived from the stored compass heading every tick, so that one
            # call of n ticks is bit-identical to n calls of one tick
            a = (90.0 - h) * deg
            j = wind_index(ticks[i], tpp[i], n_val)
            V = wspd[i, j]
            psi = (90.0 - (wdir[i, j] + 180.0)) * deg
            dv, dw = _derivs(a, v, om, V, psi, ds_max, dr, p)
            vx = v * math.cos(a) + p[0] * V * math.cos(psi)
            vy = v * math.sin(a) + p[0] * V * math.sin(psi)
            x[i] += vx * dt
            y[i] += vy * dt
            dist[i] += math.sqrt(vx * vx + vy * vy) * dt
            h = wrap360(h - om * dt / deg)
            v += dv * dt
            om += dw * dt
            ticks[i] += 1
            heading[i] = h
            speed[i] = v
            omega[i] = om
            if not after_move(
                i, x, y, ticks, wp, active, finished, dnf, wpx, wpy, n_wp, radius, limit_ticks
            ):
                break


def polar_speed_ms(
    wind_angle_deg, wind_speed_ms=1.0, sheet_deg=None, params=None, dt_s=0.1, duration_s=120.0
):
    """Steady speed (m/s) with the heading held at ``wind_angle_deg`` off the wind (degrees,
    either side) and the given sheet; ``sheet_deg=None`` takes the best sheet of 0, 2, ..., 90.
    Array-friendly in ``wind_angle_deg``; used to document and test the polar."""
    p = np.asarray(params if params is not None else tuple(DEFAULT_PARAMS.values()), float)
    angles = np.atleast_1d(np.asarray(wind_angle_deg, float))
    sheets = np.arange(0.0, 91.0, 2.0) if sheet_deg is None else np.atleast_1d(float(sheet_deg))
    out = np.array([_steady(abs(th), float(wind_speed_ms), sheets, p, dt_s, duration_s)
                    for th in angles])
    return out if np.ndim(wind_angle_deg) else float(out[0])


@njit(cache=True)
def _steady(theta_deg, V, sheets, p, dt, duration):
    deg = math.pi / 180.0
    best = -1e300
    n = int(duration / dt)
    for s in sheets:
        a = 0.0
        psi = math.pi - theta_deg * deg  # wind from theta off the bow, blowing towards psi
        v = 0.0
        for _ in range(n):
            dv, _dw = _derivs(a, v, 0.0, V, psi, s * deg, 0.0, p)
            v += dv * dt
        if v > best:
            best = v
    return best
