"""The paper's actuation settings: its protocol constants, its grid, and a setting as data.

Every number of the paper's protocol is stated here once, in SI, beside the degrees and ms that
the command lines and the data files speak (the `*_DEG` and `*_MS` names):

- section "Actuation Schemes": a scheme's setting is the field direction (φ_m, ψ_m), the pulse
  length P_L, the pulse area P_Area = P_L · P_m and, for the constant pulse wave, the off time
  t_off between pulses (`PulseSetting`); the two schemes are `SCHEMES`;
- section "Simulations" (the protocol of the sweeps): φ_m = 60°, ψ_m = 20° (`PHI_M`, `PSI_M`),
  t_off = 60 ms (`T_OFF`), the grid P_L ∈ {5, 22.5, 40} ms × P_Area ∈ {2, 4, 6, 8, 10} ms
  (`PULSE_LENGTHS`, `PULSE_AREAS`, `GRID_MS`), and the slope raised in 0.5° steps from 0° until
  the robot walks backward or loses locomotion (`SLOPE_STEP`);
- section "Experimental Results": the uphill test's inputs, the constant pulse wave with the
  same φ_m, ψ_m and t_off, P_m = 33 % and P_L = 300 ms (`EXPERIMENT_P_M`,
  `EXPERIMENT_PULSE_LENGTH`).

`REFERENCE` is the heel-strike setting of the model's first calibration target (P_L = 22.5 ms,
P_Area = 10 ms at the paper's field direction): the gait that the calibration and the
reproduction continue from, that the default paths are sized for and that ``bigfoot simulate``
runs by default.

This module imports nothing of the compiled core; `bigfoot_gym.actuation.schemes.make_scheme`
builds a scheme from a setting.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from bigfoot_gym.actuation.checks import check_range

#: One degree (rad).
DEG = math.pi / 180.0

#: Field elevation φ_m of the paper's sweeps and uphill test (deg, rad).
PHI_M_DEG = 60.0
PHI_M = PHI_M_DEG * DEG
#: Field azimuth ψ_m of the paper's sweeps and uphill test (deg, rad).
PSI_M_DEG = 20.0
PSI_M = PSI_M_DEG * DEG
#: Off time t_off of the paper's constant pulse wave (ms, s).
T_OFF_MS = 60.0
T_OFF = T_OFF_MS * 1e-3

#: The paper's grid: pulse lengths P_L (ms, s) ...
PULSE_LENGTHS_MS = (5.0, 22.5, 40.0)
PULSE_LENGTHS = tuple(v * 1e-3 for v in PULSE_LENGTHS_MS)
#: ... times pulse areas P_Area (ms, s) ...
PULSE_AREAS_MS = (2.0, 4.0, 6.0, 8.0, 10.0)
PULSE_AREAS = tuple(v * 1e-3 for v in PULSE_AREAS_MS)
#: ... as (P_L, P_Area) pairs in ms, P_L the outer loop (15 settings).
GRID_MS = tuple((pl, pa) for pl in PULSE_LENGTHS_MS for pa in PULSE_AREAS_MS)

#: Slope increment of the paper's slope protocol (deg, rad).
SLOPE_STEP_DEG = 0.5
SLOPE_STEP = SLOPE_STEP_DEG * DEG

#: The uphill experiment's pulse height P_m (dimensionless) and pulse length P_L (ms, s).
EXPERIMENT_P_M = 0.33
EXPERIMENT_PULSE_LENGTH_MS = 300.0
EXPERIMENT_PULSE_LENGTH = EXPERIMENT_PULSE_LENGTH_MS * 1e-3

#: The paper's two schemes by name: heel strike (its scheme I) and the constant pulse wave (II).
SCHEMES = ("heel-strike", "constant-pulse-wave")

#: Field angles a setting may have (rad): elevation within ±π/2, azimuth within ±π.
PHI_M_BOUND = math.pi / 2
PSI_M_BOUND = math.pi


def pulse_height(pulse_length: float, pulse_area: float) -> float:
    """P_m = P_Area / P_L (both in the same time unit), validated."""
    pl = check_range("pulse_length", pulse_length, 0.0, 10.0, "s", open_lo=True)
    pa = check_range("pulse_area", pulse_area, 0.0, 1e3, "s", open_lo=True)
    return pa / pl


@dataclass(frozen=True)
class PulseSetting:
    """One setting of the paper's schemes (SI): the field direction, the pulse and the off time.

    The field of a pulse is (P_m, +φ_m, +ψ_m) on leg A and (P_m, −φ_m, −ψ_m) on leg B (a
    steering angle ψ_d, when there is one, is added to the azimuth by the scheme). Validated at
    construction; `from_paper_units` and `paper_units` convert from and to degrees and ms.

    Attributes:
        phi_m: field elevation φ_m (rad), within ±π/2.
        psi_m: field azimuth ψ_m relative to the stance (rad), within ±π.
        pulse_length: P_L (s), in (0, 10].
        pulse_area: P_Area = P_L · P_m (s), in (0, 1000].
        t_off: off time between the pulses of the constant pulse wave (s), in [0, 10]; the
            heel-strike scheme does not use it.
        P_m: the pulse height (dimensionless), P_Area / P_L; a setting made by `from_height`
            keeps the height it was given.
    """

    phi_m: float
    psi_m: float
    pulse_length: float
    pulse_area: float
    t_off: float = T_OFF
    _P_m: float = field(init=False, repr=False)

    def __post_init__(self):
        """Check every field (finite and within its bounds) and store it as a float."""
        checks = (
            ("phi_m", -PHI_M_BOUND, PHI_M_BOUND, "rad", False),
            ("psi_m", -PSI_M_BOUND, PSI_M_BOUND, "rad", False),
            ("t_off", 0.0, 10.0, "s", False),
        )
        for name, lo, hi, unit, open_lo in checks:
            value = check_range(name, getattr(self, name), lo, hi, unit, open_lo=open_lo)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "pulse_length", float(self.pulse_length))
        object.__setattr__(self, "pulse_area", float(self.pulse_area))
        object.__setattr__(self, "_P_m", pulse_height(self.pulse_length, self.pulse_area))

    @property
    def P_m(self) -> float:
        """The pulse height P_m (dimensionless)."""
        return self._P_m

    @classmethod
    def from_height(
        cls, phi_m: float, psi_m: float, P_m: float, pulse_length: float, t_off: float = T_OFF
    ) -> PulseSetting:
        """The setting of a pulse given by its height (SI), as an environment's action gives it.

        Its area is P_m · P_L; its `P_m` is ``P_m`` itself.
        """
        height = check_range("P_m", P_m, 0.0, 1e3, "(dimensionless)", open_lo=True)
        length = check_range("pulse_length", pulse_length, 0.0, 10.0, "s", open_lo=True)
        setting = cls(phi_m, psi_m, length, height * length, t_off)
        object.__setattr__(setting, "_P_m", height)
        return setting

    @classmethod
    def from_paper_units(cls, units: Mapping) -> PulseSetting:
        """The setting of a mapping in the paper's units (the keys of `paper_units`).

        Reads ``phi_m_deg``, ``psi_m_deg`` (deg), ``pulse_length_ms`` (ms), the height ``P_m``
        if the mapping has one (then the area is P_m · P_L, see `from_height`) or else
        ``pulse_area_ms`` (ms), and ``t_off_ms`` (ms; `T_OFF_MS` where it is missing or None).
        Other keys are ignored, so that a record that holds a setting among other entries can
        be read.

        Raises:
            KeyError: a required key is missing.
            ValueError: a value is out of range (see the class docstring).
        """
        phi_m = float(units["phi_m_deg"]) * DEG
        psi_m = float(units["psi_m_deg"]) * DEG
        pulse_length = float(units["pulse_length_ms"]) * 1e-3
        t_off_ms = units.get("t_off_ms")
        t_off = (T_OFF_MS if t_off_ms is None else float(t_off_ms)) * 1e-3
        if units.get("P_m") is not None:
            return cls.from_height(phi_m, psi_m, float(units["P_m"]), pulse_length, t_off)
        return cls(phi_m, psi_m, pulse_length, float(units["pulse_area_ms"]) * 1e-3, t_off)

    def paper_units(self) -> dict:
        """The setting in the paper's units: degrees, ms, its height P_m and area P_m · P_L."""
        return {
            "phi_m_deg": self.phi_m / DEG,
            "psi_m_deg": self.psi_m / DEG,
            "P_m": self.P_m,
            "pulse_length_ms": 1e3 * self.pulse_length,
            "pulse_area_ms": 1e3 * self.P_m * self.pulse_length,
            "t_off_ms": 1e3 * self.t_off,
        }


#: The reference heel-strike setting: P_L = 22.5 ms, P_Area = 10 ms at (`PHI_M`, `PSI_M`).
REFERENCE_MS = (22.5, 10.0)
REFERENCE = PulseSetting(PHI_M, PSI_M, REFERENCE_MS[0] * 1e-3, REFERENCE_MS[1] * 1e-3)


__all__ = [
    "DEG",
    "EXPERIMENT_PULSE_LENGTH",
    "EXPERIMENT_PULSE_LENGTH_MS",
    "EXPERIMENT_P_M",
    "GRID_MS",
    "PHI_M",
    "PHI_M_BOUND",
    "PHI_M_DEG",
    "PSI_M",
    "PSI_M_BOUND",
    "PSI_M_DEG",
    "PULSE_AREAS",
    "PULSE_AREAS_MS",
    "PULSE_LENGTHS",
    "PULSE_LENGTHS_MS",
    "PulseSetting",
    "REFERENCE",
    "REFERENCE_MS",
    "SCHEMES",
    "SLOPE_STEP",
    "SLOPE_STEP_DEG",
    "T_OFF",
    "T_OFF_MS",
    "pulse_height",
]
