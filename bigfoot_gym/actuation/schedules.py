"""Field commands over time: what `bigfoot_gym.simulate` applies to the shaft magnets.

A schedule is any object with ``reset``, ``command`` and ``notify`` (the protocol is written
out in `bigfoot_gym.sim.schedule`, where the drivers that consume it live).

Angles are in radians and times in seconds here; the command line speaks ms and degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bigfoot_gym.actuation import pulse as ap
from bigfoot_gym.actuation.checks import check_range
from bigfoot_gym.actuation.paper import PHI_M_BOUND, PSI_M_BOUND
from bigfoot_gym.sim.schedule import NoField

__all__ = ["ConstantField", "HeelStrikePulse", "NoField", "PiecewiseConstant"]

_INF = math.inf


@dataclass
class ConstantField:
    """A constant field (P_m, φ_m, ψ_m) for the whole run."""

    P_m: float
    phi_m: float
    psi_m: float

    def __post_init__(self):
        """Validate the arguments."""
        self.P_m = check_range("P_m", self.P_m, 0.0, 1e3, "(dimensionless)")
        self.phi_m = check_range("phi_m", self.phi_m, -math.pi, math.pi, "rad")
        self.psi_m = check_range("psi_m", self.psi_m, -4 * math.pi, 4 * math.pi, "rad")

    def reset(self) -> None:
        """Nothing to reset."""

    def command(self, t, y, mode):
        """The constant field."""
        return self.P_m, self.phi_m, self.psi_m, _INF

    def notify(self, event, t, y, mode) -> None:
        """Ignores events."""


@dataclass
class PiecewiseConstant:
    """Field values held on consecutive time intervals.

    Args:
        times: increasing interval starts (s); the last value holds to the end of the run.
            Before ``times[0]`` the field is off.
        values: (n, 3) array of (P_m, φ_m, ψ_m) per interval.
    """

    times: np.ndarray
    values: np.ndarray

    def __post_init__(self):
        """Validate the arguments."""
        self.times = np.asarray(self.times, dtype=float).reshape(-1)
        self.values = np.asarray(self.values, dtype=float).reshape(-1, 3)
        if len(self.times) != len(self.values):
            raise ValueError("times and values must have the same length")
        if not (np.all(np.isfinite(self.times)) and np.all(np.isfinite(self.values))):
            raise ValueError("times and values must be finite")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError("times must be strictly increasing")

    def reset(self) -> None:
        """Nothing to reset."""

    def command(self, t, y, mode):
        """The value of the interval containing ``t``."""
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        nxt = self.times[k + 1] if k + 1 < len(self.times) else _INF
        if k < 0:
            return 0.0, 0.0, 0.0, float(self.times[0])
        P_m, phi_m, psi_m = self.values[k]
        return float(P_m), float(phi_m), float(psi_m), float(nxt)

    def notify(self, event, t, y, mode) -> None:
        """Ignores events."""


@dataclass
class HeelStrikePulse:
    """The paper's heel-strike scheme: a square pulse right after each stance switch.

    After a stance switch onto leg A (φ > 0) the field is (P_m, +φ_in, +ψ_in + ψ_d) for
    ``pulse_length`` seconds; onto leg B (φ < 0) it is (P_m, −φ_in, −ψ_in + ψ_d). The run
    starts with a pulse at its first command. Fallback (not in the paper): when no stance
    switch has come ``fallback`` seconds after the last pulse began (the rocking died, or
    the robot rests in double support), the next pulse starts anyway, mirrored from the
    previous one, so that a run never waits forever.

    Args:
        phi_in, psi_in: field angles (rad). P_m: pulse height (dimensionless, P_Area / P_L).
        pulse_length: P_L (s). psi_d: steering angle added to ψ_m (rad). fallback: (s).
    """

    phi_in: float
    psi_in: float
    P_m: float
    pulse_length: float
    psi_d: float = 0.0
    fallback: float = 0.5
    _scheme: np.ndarray = field(init=False, repr=False, compare=False)
    _pulse: np.ndarray = field(init=False, repr=False, compare=False)
    _train: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        """Validate the arguments."""
        self.phi_in = check_range("phi_in", self.phi_in, -PHI_M_BOUND, PHI_M_BOUND, "rad")
        self.psi_in = check_range("psi_in", self.psi_in, -PSI_M_BOUND, PSI_M_BOUND, "rad")
        self.P_m = check_range("P_m", self.P_m, 0.0, 1e3, "(dimensionless)")
        self.pulse_length = check_range(
            "pulse_length", self.pulse_length, 0.0, 10.0, "s", open_lo=True
        )
        self.psi_d = check_range("psi_d", self.psi_d, -4 * math.pi, 4 * math.pi, "rad")
        self.fallback = check_range("fallback", self.fallback, 0.0, 1e3, "s", open_lo=True)
        if self.fallback < self.pulse_length:
            raise ValueError(
                f"fallback = {self.fallback} s must be >= pulse_length = {self.pulse_length} s"
            )
        self._scheme = np.zeros(ap.N_SCHEME)
        self._pulse = np.zeros(ap.N_PULSE)
        self._train = np.zeros(ap.N_TRAIN)
        self.reset()

    def reset(self) -> None:
        """Forget the previous run: the first command starts a pulse (on A from rest)."""
        self._train[ap.TRAIN_SIDE] = 1.0
        self._t_on_end = -_INF
        self._t_next = -_INF
        self._field = (0.0, 0.0, 0.0)

    def _start(self, t: float, mode: int) -> None:
        """A pulse from t (`bigfoot_gym.actuation.pulse.start_pulse`, as the environments)."""
        sc, pl = self._scheme, self._pulse
        sc[ap.SC_HEEL], sc[ap.SC_TIMEOUT], sc[ap.SC_T_END] = 1.0, self.fallback, _INF
        pl[ap.PL_PHI_M], pl[ap.PL_PSI_M], pl[ap.PL_P_M] = self.phi_in, self.psi_in, self.P_m
        pl[ap.PL_LENGTH], pl[ap.PL_PSI_D] = self.pulse_length, self.psi_d
        s, self._t_on_end, self._t_next = ap.start_pulse(sc, pl, self._train, t, mode)
        self._field = ap.pulse_field(pl, s)

    def command(self, t, y, mode):
        """Pulse while it runs; otherwise off until the fallback time."""
        if t >= self._t_next:
            self._start(t, mode)
        if t < self._t_on_end:
            P_m, phi_m, psi_m = self._field
            return P_m, phi_m, psi_m, self._t_on_end
        return 0.0, 0.0, 0.0, self._t_next

    def notify(self, event, t, y, mode) -> None:
        """A stance switch starts the next pulse."""
        if event == "impact":
            self._start(t, mode)
