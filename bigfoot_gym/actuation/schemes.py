"""The paper's two actuation schemes, in its own parameters, and the coil mapping.

Both schemes apply a square pulse of height P_m = P_Area / P_L (dimensionless) and length P_L,
with the field direction mirrored by stance: (+φ_m, +ψ_m + ψ_d) for a step on leg A,
(−φ_m, −ψ_m + ψ_d) for a step on leg B, where ψ_d is the steering angle (ψ_m → ψ_m + ψ_d).
Angles are in radians and times in seconds (the command line converts from degrees and ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bigfoot_gym.actuation import pulse as ap
from bigfoot_gym.actuation.checks import check_range
from bigfoot_gym.actuation.paper import (
    PHI_M_BOUND,
    PSI_M_BOUND,
    SCHEMES,
    PulseSetting,
    pulse_height,
)
from bigfoot_gym.actuation.schedules import HeelStrikePulse


class HeelStrike(HeelStrikePulse):
    """Heel-strike scheme: a pulse right after every stance switch (paper, scheme I).

    Args:
        phi_m, psi_m: field angles φ_in, ψ_in (rad).
        pulse_length: P_L (s).
        pulse_area: P_Area = P_L · P_m (s).
        psi_d: steering angle added to ψ_m (rad).
        fallback: when no stance switch comes this long (s) after the last pulse began, the
            next pulse starts anyway (not in the paper; a dead gait must not hang a run).
    """

    def __init__(
        self,
        phi_m: float,
        psi_m: float,
        pulse_length: float,
        pulse_area: float,
        psi_d: float = 0.0,
        fallback: float = 0.5,
    ):
        """Build the scheme; see the class docstring."""
        self.pulse_area = float(pulse_area)
        super().__init__(
            phi_m,
            psi_m,
            pulse_height(pulse_length, pulse_area),
            pulse_length,
            psi_d=psi_d,
            fallback=fallback,
        )


@dataclass
class ConstantPulseWave:
    """Constant-period scheme: an open-loop square wave (paper, scheme II).

    With t1 = P_L, t2 = P_L + t_off, t3 = 2 P_L + t_off, t4 = 2 P_L + 2 t_off and
    τ = mod(t − t0, t4): the field is (P_m, +φ_m, +ψ_m + ψ_d) for 0 ≤ τ < t1,
    (P_m, −φ_m, −ψ_m + ψ_d) for t2 ≤ τ < t3, and off otherwise. No heel strike is sensed.
    The wave is the compiled record of `bigfoot_gym.actuation.pulse` (``WV_*``, its first pulse
    on A) read by `bigfoot_gym.actuation.pulse.wave_at`, as the environments' period trigger
    reads it: a constant action of that trigger replays this schedule from t0 = 0.

    Args:
        phi_m, psi_m: field angles (rad). pulse_length: P_L (s). pulse_area: P_Area (s).
        t_off: off time between pulses (s). psi_d: steering angle (rad).
        t0: time of the wave's first rising edge (s).
    """

    phi_m: float
    psi_m: float
    pulse_length: float
    pulse_area: float
    t_off: float
    psi_d: float = 0.0
    t0: float = 0.0
    _wave: np.ndarray = field(init=False, repr=False, compare=False)
    _pulse: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        """Validate the arguments."""
        self.phi_m = check_range("phi_m", self.phi_m, -PHI_M_BOUND, PHI_M_BOUND, "rad")
        self.psi_m = check_range("psi_m", self.psi_m, -PSI_M_BOUND, PSI_M_BOUND, "rad")
        self.P_m = pulse_height(self.pulse_length, self.pulse_area)
        self.pulse_length = float(self.pulse_length)
        self.t_off = check_range("t_off", self.t_off, 0.0, 10.0, "s")
        self.psi_d = check_range("psi_d", self.psi_d, -4 * math.pi, 4 * math.pi, "rad")
        self.t0 = check_range("t0", self.t0, -1e6, 1e6, "s")
        self._wave = np.zeros(ap.N_WAVE)
        self._pulse = np.zeros(ap.N_PULSE)

    def _records(self) -> tuple[np.ndarray, np.ndarray]:
        """The wave (``WV_*``) and its pulse (``PL_*``) as compiled records, from the fields."""
        w, pl = self._wave, self._pulse
        w[ap.WV_T0], w[ap.WV_LENGTH], w[ap.WV_T_OFF] = self.t0, self.pulse_length, self.t_off
        w[ap.WV_SIDE] = 1.0
        pl[ap.PL_PHI_M], pl[ap.PL_PSI_M], pl[ap.PL_P_M] = self.phi_m, self.psi_m, self.P_m
        pl[ap.PL_LENGTH], pl[ap.PL_PSI_D] = self.pulse_length, self.psi_d
        return w, pl

    @property
    def period(self) -> float:
        """t4 = 2 P_L + 2 t_off (s): one pulse on each leg."""
        return ap.wave_period(self._records()[0])

    def phase(self, t: float) -> float:
        """τ / t4 in [0, 1): the wave's phase at time t (for the non-autonomous section)."""
        return ((t - self.t0) % self.period) / self.period

    def reset(self) -> None:
        """Nothing to reset: the wave depends on time only."""

    def command(self, t, y, mode):
        """The wave's value at t and the time of its next edge (always later than t)."""
        wave, pulse = self._records()
        s, on, t_until, _ = ap.wave_at(wave, float(t))
        if on:
            P_m, phi_m, psi_m = ap.pulse_field(pulse, s)
            return P_m, phi_m, psi_m, t_until
        return 0.0, 0.0, 0.0, t_until

    def notify(self, event, t, y, mode) -> None:
        """Open loop: ignores events."""


def make_scheme(scheme: str, setting: PulseSetting, psi_d: float = 0.0):
    """The paper's scheme ``scheme`` (one of `SCHEMES`) at a setting.

    Args:
        scheme: "heel-strike" (`HeelStrike`) or "constant-pulse-wave" (`ConstantPulseWave`).
        setting: field direction, pulse and off time (the heel-strike scheme has no off time).
        psi_d: steering angle added to ψ_m (rad).
    """
    args = (setting.phi_m, setting.psi_m, setting.pulse_length, setting.pulse_area)
    if scheme == "heel-strike":
        return HeelStrike(*args, psi_d=psi_d)
    if scheme == "constant-pulse-wave":
        return ConstantPulseWave(*args, setting.t_off, psi_d=psi_d)
    raise ValueError(f"scheme = {scheme!r} must be one of {', '.join(SCHEMES)}")


# ------------------------------------------------------------------------------------ coils
def coil_voltages(
    P: float, phi_m: float, psi_m: float, k: tuple[float, float, float] = (1.0, 1.0, 1.0)
) -> tuple[float, float, float]:
    """The paper's coil equations: (P_x, P_y, P_z) from power P and field angles (rad).

    P_x = P cos φ_m cos ψ_m k_x, P_y = P cos φ_m sin ψ_m k_y, P_z = P sin φ_m k_z, with the
    correction factors k = (k_x, k_y, k_z) > 0. The coils' axes are the lab frame of the
    experiment: the model's field direction j_m = (−cos φ_m sin ψ_m, cos φ_m cos ψ_m, sin φ_m)
    is the same vector with the model's x axis along the coils' −y and its y axis along the
    coils' x.
    """
    kx, ky, kz = _check_k(k)
    P = check_range("P", P, 0.0, 1e6, "(power)")
    c = math.cos(phi_m)
    return P * c * math.cos(psi_m) * kx, P * c * math.sin(psi_m) * ky, P * math.sin(phi_m) * kz


def field_from_coils(
    Px: float, Py: float, Pz: float, k: tuple[float, float, float] = (1.0, 1.0, 1.0)
) -> tuple[float, float, float]:
    """Inverse of `coil_voltages`: (P, φ_m, ψ_m) with φ_m in [−π/2, π/2], ψ_m in (−π, π]."""
    kx, ky, kz = _check_k(k)
    for name, v in (("P_x", Px), ("P_y", Py), ("P_z", Pz)):
        if not math.isfinite(float(v)):
            raise ValueError(f"{name} = {v!r} must be finite")
    ux, uy, uz = Px / kx, Py / ky, Pz / kz
    P = math.sqrt(ux * ux + uy * uy + uz * uz)
    if P == 0.0:
        return 0.0, 0.0, 0.0
    return P, math.asin(max(-1.0, min(1.0, uz / P))), math.atan2(uy, ux)


def _check_k(k) -> tuple[float, float, float]:
    if len(k) != 3:
        raise ValueError("k must have three correction factors (k_x, k_y, k_z)")
    out = tuple(float(v) for v in k)
    for name, v in zip(("k_x", "k_y", "k_z"), out, strict=True):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"{name} = {v!r} must be a positive finite number")
    return out
