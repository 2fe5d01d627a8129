"""Rudder controllers, batch-first: one call steers every boat of a batch.

Every controller is called once per control step with the heading error ``e_deg`` of each boat
(shape (n,), degrees, positive = turn right) and returns the rudder position in [−90, 90] degrees.

Fuzzy rudder (the study's controller):
    de_k  = e_k − e_{k−1}              change of heading error per control step (0 at the first),
                                       the study's definition (``de="error"``); it jumps when the
                                       waypoint switches, because e does
       or = −wrap(h_k − h_{k−1})       minus the change of heading (``de="heading"``): the same
                                       as Δe while the desired heading is fixed, but no kick when
                                       the waypoint (and so the desired heading) switches
    Δr_k  = FLC(e_k, de_k)             Mamdani T1 or IT2 system, output the rudder *change*
    r_k   = clip(r_{k−1} + Δr_k, −90, 90)

The system's first input is e and its second de, each clipped to its universe. The IT2 controller
is the T1 one with every antecedent set moved horizontally by the FOU size (``fou_shift``);
nothing else differs, so FOU 0 sails the T1 trajectory bit for bit.

PID rudder (non-fuzzy baseline), on the same e, de and control period T:
    r_k = clip(kp·e_k + ki·I_k + kd·de_k/T, −90, 90),   I_k = Σ e·T, clamped to ±i_max

Non-finite input (NaN or ±inf heading error, e.g. from a broken sensor): that boat's rudder is
held where it is and its memory of e is left unchanged; the output is always finite.

State: ``reset(n)`` starts n boats afresh (rudder centred, no previous e; PID integral 0);
``reset(n, mask)`` does so only for the boats in ``mask`` (bool, shape (n,), n the current batch
size) and keeps the others' state, so a boat restarted in the middle of a batch steers exactly as
a controller reset for it alone would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .navigation import reset_mask

RUDDER_LIMIT_DEG = 90.0
DE_DEFINITIONS = ("error", "heading")


def check_de(de: str) -> str:
    """A de definition (``error`` or ``heading``), or a one-line error naming the field."""
    if de not in DE_DEFINITIONS:
        from floats.errors import FloatsError

        raise FloatsError(f"de: expected one of {', '.join(DE_DEFINITIONS)}, got {de!r}")
    return de


class _RudderState:
    """Per-boat memory shared by the rudder controllers: the rudder, the previous heading error
    (NaN before the first step), and the last de and Δr (for traces and rudder-effort metrics).
    ``_STATE`` maps each state array to its value after a reset."""

    _STATE = {"rudder_deg": 0.0, "prev_e_deg": np.nan, "prev_heading_deg": np.nan,
              "last_de_deg": 0.0, "last_delta_deg": 0.0}
    de: str = "error"

    def reset(self, n: int, mask=None) -> None:
        """Start n boats afresh; with ``mask`` (bool (n,), n the current batch size) only the
        masked boats."""
        current = getattr(self, "rudder_deg", np.zeros(0)).shape[0]
        m = reset_mask(n, mask, current)
        for name, value in self._STATE.items():
            setattr(self, name, np.full(n, value) if m is None
                    else np.where(m, value, getattr(self, name)))

    def _error_and_change(self, e_deg, heading_deg=None):
        """(ok, e, de): which errors are finite, the errors with non-finite ones as 0, and de
        (0 at the first step and for non-finite e): the change of error since the previous step
        (``de="error"``) or minus the change of heading, wrapped (``de="heading"``, which needs
        ``heading_deg``)."""
        e = np.asarray(e_deg, dtype=float)
        ok = np.isfinite(e)
        first = np.isnan(self.prev_e_deg)
        e0 = np.where(ok, e, 0.0)
        if self.de == "heading":
            if heading_deg is None:
                from floats.errors import FloatsError

                raise FloatsError("de: 'heading' needs the heading at every step "
                                  "(step(e_deg, heading_deg))")
            h = np.broadcast_to(np.asarray(heading_deg, dtype=float), e.shape)
            ok = ok & np.isfinite(h)
            first = first | np.isnan(self.prev_heading_deg)
            dh = (h - np.where(first, 0.0, self.prev_heading_deg) + 180.0) % 360.0 - 180.0
            de = np.where(first | ~ok, 0.0, -dh)
            e0 = np.where(ok, e0, 0.0)
            self.prev_heading_deg = np.where(ok, h, self.prev_heading_deg)
        else:
            de = np.where(first | ~ok, 0.0, e0 - np.where(first, 0.0, self.prev_e_deg))
        self.prev_e_deg = np.where(ok, e, self.prev_e_deg)
        self.last_de_deg = de
        return ok, e0, de


class FuzzyRudder(_RudderState):
    """Incremental fuzzy rudder controller (T1 or IT2) for a batch of boats."""

    def __init__(self, system, type_reduction: str | None = None,
                 rudder_limit_deg: float = RUDDER_LIMIT_DEG, de: str = "error"):
        self.system = system
        self.type_reduction = type_reduction
        self.rudder_limit_deg = float(rudder_limit_deg)
        self.de = check_de(de)
        self.reset(0)

    def evaluate_rows(self, x: np.ndarray, active=None) -> np.ndarray:
        """The system's Δr (n,) for inputs ``x`` (n, 2); with ``active`` (bool (n,)) only
        those rows are evaluated and the others are 0."""
        if active is None or active.all():
            return self.system.evaluate(x, type_reduction=self.type_reduction).y
        idx = np.flatnonzero(active)
        delta = np.zeros(x.shape[0])
        if idx.size:
            delta[idx] = self.system.evaluate(x[idx], type_reduction=self.type_reduction).y
        return delta

    def step(self, e_deg, heading_deg=None, active=None) -> np.ndarray:
        """Rudder (n,) for heading errors ``e_deg`` (n,); ``heading_deg`` (n,) is needed for
        ``de="heading"`` and ignored otherwise. ``active`` (bool (n,), optional): only these
        boats are steered (the fuzzy system is evaluated for their rows only); the others keep
        their rudder (Δr = 0). Each boat's rudder is the same whatever the other rows are."""
        ok, e, de = self._error_and_change(e_deg, heading_deg)
        delta = self.evaluate_rows(np.column_stack([e, de]), active)
        delta = np.where(ok & np.isfinite(delta), delta, 0.0)
        self.rudder_deg = np.clip(self.rudder_deg + delta,
                                  -self.rudder_limit_deg, self.rudder_limit_deg)
        self.last_delta_deg = delta
        return self.rudder_deg.copy()


@dataclass(frozen=True)
class PIDGains:
    """PID gains on the heading error (degrees of rudder per degree, per degree·s, per degree/s).

    The defaults come from a sweep of kp ∈ {0.5, 1, 1.5, 2, 3} × kd ∈ {0, 0.5, 1, 2} (ki = 0) on
    the six courses with turns, winds A, E and I, seeds 0–4, Tracksail boat (docs/controllers.md):
    kp = 2, kd = 0.5 gives a mean RMSE of 3.6° with moderate rudder work (2.3° per step); larger
    gains track a little better but work the rudder much harder, and kd = 2 makes it chatter.
    No integral action: a waypoint course has no steady heading disturbance to integrate out."""

    kp: float = 2.0
    ki: float = 0.0
    kd: float = 0.5
    i_max: float = 200.0


class PIDRudder(_RudderState):
    """PID rudder controller for a batch of boats (absolute rudder, not incremental)."""

    _STATE = {**_RudderState._STATE, "integral": 0.0}

    def __init__(self, gains: PIDGains = PIDGains(), period_s: float = 1.0,
                 rudder_limit_deg: float = RUDDER_LIMIT_DEG, de: str = "error"):
        self.gains = gains
        self.period_s = float(period_s)
        self.rudder_limit_deg = float(rudder_limit_deg)
        self.de = check_de(de)
        self.reset(0)

    def step(self, e_deg, heading_deg=None, active=None) -> np.ndarray:
        """Rudder (n,) for heading errors ``e_deg`` (n,); ``active`` is accepted for the same
        call as :meth:`FuzzyRudder.step` (the PID law is cheap: every boat is computed)."""
        g = self.gains
        ok, e, de = self._error_and_change(e_deg, heading_deg)
        self.integral = np.where(
            ok, np.clip(self.integral + e * self.period_s, -g.i_max, g.i_max), self.integral)
        r = g.kp * e + g.ki * self.integral + g.kd * de / self.period_s
        r = np.clip(r, -self.rudder_limit_deg, self.rudder_limit_deg)
        r = np.where(ok, r, self.rudder_deg)
        self.last_delta_deg = r - self.rudder_deg
        self.rudder_deg = r
        return r.copy()
