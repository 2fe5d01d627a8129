"""Sail trim: one type-1 rule, the same for every rudder controller.

The sail command is the sheet: the largest angle the boom may swing out from the centreline,
[0, 90] degrees. With θ the angle off the wind (0 = head to wind, 180 = dead downwind, folded from
the wind angle to the bow), the boom streams at θ on the leeward side unless the sheet stops it.
The thrust is V·|sin(θ − boom)|, which is largest for

    sheet = clip(θ − 90, 0, 90)

(sheeted hard in below a beam reach, eased so that the sail stands square to the wind beyond).
This is Tracksail's best trim; the same rule is used for the dynamic boat so that every rudder
controller sees the same sail behaviour.

A NaN or infinite wind angle gives sheet 0 (hard in): a finite, safe command.
"""

from __future__ import annotations

import numpy as np


def angle_off_wind(wind_angle_deg):
    """Fold a wind angle to the bow (where the wind comes from, clockwise from the bow, degrees)
    into the angle off the wind in [0, 180]."""
    a = np.asarray(wind_angle_deg, dtype=float)
    a = np.where(np.isfinite(a), a, 0.0) % 360.0  # a broken reading counts as head to wind
    return np.where(a > 180.0, 360.0 - a, a)


def sail_trim(wind_angle_deg):
    """Sheet angle in degrees, [0, 90], for each boat's wind angle to the bow."""
    theta = angle_off_wind(wind_angle_deg)
    return np.clip(theta - 90.0, 0.0, 90.0)
