"""Navigation: the desired heading, and the heading error the rudder controllers act on.

Desired heading = compass bearing to the current waypoint (the study's rule). For a boat that
cannot sail close to the wind (the dynamic model), a bearing inside the no-go zone is replaced by
a close-hauled heading on one tack, and the boat changes tack only when the other tack has become
clearly better (hysteresis), so it does not chatter between tacks:

    no-go zone   |off| < no_go_deg, with off = wrap(bearing − wind_from)
    tack heading wind_from + s·no_go_deg, s = +1 (clockwise of the wind) or −1
    hysteresis   a boat on tack s keeps it until the bearing has crossed the wind axis by more
                 than hysteresis_deg (s·off < −hysteresis_deg); a boat entering the zone takes the
                 tack nearer the bearing

All angles are compass degrees; arrays have shape (n,).

``reset(n)`` starts a batch of n boats afresh; ``reset(n, mask)`` restarts only the boats in
``mask`` (a boolean array of shape (n,), n the current batch size) and keeps the others' state,
for batches whose boats start new episodes at different times (the Gymnasium vector env). The
rudder controllers (``floats.control.rudder``) follow the same rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from floats.errors import FloatsError


def reset_mask(n, mask, current_n: int):
    """Check a ``reset(n, mask)`` call of a batch controller holding ``current_n`` boats: the
    boolean mask of shape (n,), or None for a full reset (then only ``n`` is checked)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise FloatsError(f"n: expected an integer >= 0 (number of boats), got {n!r}")
    if mask is None:
        return None
    if n != current_n:
        raise FloatsError(f"n: a masked reset keeps the batch size ({current_n} boats), got {n}")
    m = np.asarray(mask)
    if m.dtype != np.bool_ or m.shape != (n,):
        raise FloatsError(f"mask: expected a boolean array of shape ({n},), got "
                          f"{m.dtype} {m.shape}")
    return m


def wrap_180(angle_deg):
    """Wrap degrees to [−180, 180)."""
    return (np.asarray(angle_deg, dtype=float) + 180.0) % 360.0 - 180.0


def heading_error(desired_deg, heading_deg):
    """e = desired − current, wrapped to [−180, 180); positive means turn right."""
    return wrap_180(np.asarray(desired_deg, dtype=float) - np.asarray(heading_deg, dtype=float))


@dataclass
class Navigator:
    """Chooses the desired heading for a batch of boats.

    With ``no_go_deg = 0`` (the default, right for the Tracksail boat, which the study sailed
    straight at its waypoints) the desired heading is the waypoint bearing. With ``no_go_deg > 0``
    a bearing in the no-go zone is sailed as a close-hauled tack with hysteresis (see module doc).
    """

    no_go_deg: float = 0.0
    hysteresis_deg: float = 10.0

    def __post_init__(self):
        self._tack = np.zeros(0)

    def reset(self, n: int, mask=None) -> None:
        """Forget the tack state of n boats; with ``mask`` (bool, shape (n,), n the current
        batch size) only of the masked boats."""
        m = reset_mask(n, mask, self._tack.shape[0])
        if m is None:
            self._tack = np.zeros(n)  # 0 = not tacking, +1 / −1 = tack side
        else:
            self._tack = np.where(m, 0.0, self._tack)

    def desired_heading(self, bearing_deg, wind_dir_deg):
        """Desired compass heading (n,) from the waypoint bearing and the true wind direction
        (where the wind comes from)."""
        bearing = np.asarray(bearing_deg, dtype=float)
        if self.no_go_deg <= 0.0:
            return bearing % 360.0
        if self._tack.shape != bearing.shape:
            self.reset(bearing.shape[0])
        off = wrap_180(bearing - np.asarray(wind_dir_deg, dtype=float))
        in_zone = np.abs(off) < self.no_go_deg
        nearer = np.where(off >= 0.0, 1.0, -1.0)
        s = self._tack
        switched = np.where(s * off < -self.hysteresis_deg, -s, s)
        tack = np.where(in_zone, np.where(s == 0.0, nearer, switched), 0.0)
        self._tack = tack
        tacked = np.asarray(wind_dir_deg, dtype=float) + tack * self.no_go_deg
        return np.where(tack != 0.0, tacked, bearing) % 360.0

    def heading_for(self, bearing_deg, wind_dir_deg):
        """The desired heading for other readings of the bearing and wind, on the tacks the last
        ``desired_heading`` call chose (the state is not changed): what the navigator's choice
        means in true values when it steered on rounded readings."""
        bearing = np.asarray(bearing_deg, dtype=float)
        if self.no_go_deg <= 0.0:
            return bearing % 360.0
        tacked = np.asarray(wind_dir_deg, dtype=float) + self._tack * self.no_go_deg
        return np.where(self._tack != 0.0, tacked, bearing) % 360.0
