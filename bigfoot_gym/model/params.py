"""Physical parameters of the Big Foot model: one frozen dataclass, SI units throughout.

Every number of the model lives in :class:`BigFootParams`. Each field carries, in its
``dataclasses.field`` metadata, its unit, a one-line description, its admissible range (numeric
fields) or allowed values (options) and its provenance:

- ``"measured"``: read from the prototype or a physical constant;
- ``"dimensions"``: estimated from the prototype's dimensions and materials;
- ``"calibrated"``: fitted so that the model reproduces the paper's simulation results;
- ``"convention"``: a modelling choice (regularisation, fall criteria, formulation options).

The default set is the continuation-based calibration recorded in the model notes (H_B = 8 mm
sphere radius; masses, geometry, magnet strength and friction fitted, inertias about twice the
dimension-based estimates). It walks but sits close to the edge of the walking region; see
``docs/model.md``.

Compiled code receives the parameters as one flat ``float64`` array (:meth:`BigFootParams.to_array`)
indexed by the ``P_*`` constants of this module.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "BigFootParams",
    "CALIBRATION_FILE",
    "DIMENSION_INERTIAS",
    "FIELD_FRAME_CODES",
    "FIELD_FRAME_PLATFORM",
    "FIELD_FRAME_SPACE",
    "FRICTION_COULOMB",
    "FRICTION_MODEL_CODES",
    "FRICTION_TANH",
    "LEG_DAMPING_ABSOLUTE",
    "LEG_DAMPING_CODES",
    "LEG_DAMPING_RELATIVE",
    "N_PARAMS",
    "OPTION_NAMES",
    "PARAM_NAMES",
    "PROFILES",
    "PROFILE_NAMES",
    "PROVENANCES",
]  # and every index constant P_<name>, generated below from the dataclass

#: Allowed values of the ``provenance`` metadata key.
PROVENANCES: tuple[str, ...] = ("measured", "dimensions", "calibrated", "convention")

#: Integer code of each ``field_frame`` option in :meth:`BigFootParams.to_array` (compiled code
#: compares ``int(p[P_FIELD_FRAME])`` with the named codes below, never a float threshold).
FIELD_FRAME_CODES: dict[str, int] = {"platform": 0, "space": 1}
#: Integer code of each ``leg_damping`` option in :meth:`BigFootParams.to_array`.
LEG_DAMPING_CODES: dict[str, int] = {"absolute": 0, "relative": 1}
#: Integer code of each ``friction_model`` option in :meth:`BigFootParams.to_array`.
FRICTION_MODEL_CODES: dict[str, int] = {"tanh": 0, "coulomb": 1}
FIELD_FRAME_PLATFORM = FIELD_FRAME_CODES["platform"]
FIELD_FRAME_SPACE = FIELD_FRAME_CODES["space"]
LEG_DAMPING_ABSOLUTE = LEG_DAMPING_CODES["absolute"]
LEG_DAMPING_RELATIVE = LEG_DAMPING_CODES["relative"]
FRICTION_TANH = FRICTION_MODEL_CODES["tanh"]
FRICTION_COULOMB = FRICTION_MODEL_CODES["coulomb"]

#: The calibration that supplies the defaults of every "calibrated" field (`bigfoot calibrate`).
CALIBRATION_FILE = Path(__file__).with_name("calibration.json")

#: Dimension-based principal inertias (kg*m^2): leg + foot block about its COM (legs A and B),
#: and shaft cylinder + shaft about D. The calibration scales them by one common factor.
DIMENSION_INERTIAS: dict[str, float] = {
    "I_A_xx": 4.3e-10,
    "I_A_yy": 5.5e-10,
    "I_A_zz": 4.6e-10,
    "I_B_xx": 4.3e-10,
    "I_B_yy": 5.5e-10,
    "I_B_zz": 4.6e-10,
    "I_C_xx": 1.6e-10,
    "I_C_yy": 0.74e-10,
    "I_C_zz": 1.6e-10,
}


def _load_calibration() -> dict[str, float]:
    """The calibrated default values, from `CALIBRATION_FILE`."""
    record = json.loads(CALIBRATION_FILE.read_text())
    return {k: float(v) for k, v in record["parameters"].items()}


_CAL = _load_calibration()

_MASS_BOUNDS = (1e-6, 1e-2)  # kg
_INERTIA_BOUNDS = (1e-14, 1e-6)  # kg*m^2
_FRICTION_BOUNDS = (0.0, 1e-3)  # N*m or N*m*s


def _number(
    default: float,
    unit: str,
    doc: str,
    bounds: tuple[float, float],
    provenance: str,
    *,
    positive: bool = False,
    infinite: bool = False,
) -> Any:
    """Declare a numeric parameter field with its unit, range and provenance.

    ``positive``: the lower bound is excluded (the value must be > min); ``infinite``: +inf is
    an allowed value (the field's ideal limit; the upper bound is then inf).
    """
    lo, hi = bounds
    return field(
        default=default,
        metadata={
            "unit": unit,
            "doc": doc,
            "min": float(lo),
            "max": float(hi),
            "provenance": provenance,
            "positive": positive,
            "infinite": infinite,
        },
    )


def _option(default: str, codes: dict[str, float], doc: str) -> Any:
    """Declare a string option field; its allowed values are the keys of ``codes``."""
    return field(
        default=default,
        metadata={
            "unit": "",
            "doc": doc,
            "allowed": tuple(codes),
            "provenance": "convention",
        },
    )


def _leg_inertia(default: float, leg: str, axis: str) -> Any:
    """Declare one principal inertia of a leg (leg + foot about its COM, leg frame)."""
    return _number(
        default,
        "kg*m^2",
        f"principal inertia of leg {leg} + foot about its COM, {axis} axis of the leg frame "
        "(x forward, y along the shaft, z along the leg); a calibrated multiple of "
        "DIMENSION_INERTIAS",
        _INERTIA_BOUNDS,
        "calibrated",
    )


def _shaft_inertia(default: float, axis: str) -> Any:
    """Declare one principal inertia of the shaft body (about D, shaft frame)."""
    return _number(
        default,
        "kg*m^2",
        f"principal inertia of the shaft body about its centre D, {axis} axis of the shaft frame "
        "(y along the shaft); a calibrated multiple of DIMENSION_INERTIAS",
        _INERTIA_BOUNDS,
        "calibrated",
    )


@dataclass(frozen=True)
class BigFootParams:
    """Parameters of the Big Foot model, in SI units, validated on construction.

    The instance is immutable; derive variants with ``dataclasses.replace(params, L=2.5e-3)``
    (the new instance is validated again). Units, ranges, provenance and a description of every
    field are in the field metadata and are listed by :meth:`describe` (``bigfoot params`` on the
    command line).

    Raises:
        ValueError: If a field is not a finite real number within its range, a mass or inertia
            is not strictly positive, ``L >= H_B``, ``foot_outer`` is not in (L, H_B), a
            body's principal inertias violate the triangle inequality, or an option is not one
            of its allowed values.
    """

    # Masses.
    m_A: float = _number(
        _CAL["m_A"], "kg", "mass of leg A with its foot", _MASS_BOUNDS, "calibrated"
    )
    m_B: float = _number(
        _CAL["m_B"], "kg", "mass of leg B with its foot", _MASS_BOUNDS, "calibrated"
    )
    m_C: float = _number(
        _CAL["m_C"],
        "kg",
        "mass of the shaft body: cylinder, shaft, magnets and collars (0.3 g total minus two legs)",
        _MASS_BOUNDS,
        "calibrated",
    )
    # Geometry.
    L: float = _number(
        _CAL["L"],
        "m",
        "half hip spacing: lateral offset of each foot's inner face from the shaft centre D",
        (1e-4, 2e-2),
        "calibrated",
    )
    H_B: float = _number(
        8e-3,
        "m",
        "radius of the sole sphere, centred on the shaft centre D (the prototype's 8 mm sphere "
        "read as a radius)",
        (1e-3, 5e-2),
        "measured",
    )
    foot_outer: float = _number(
        7.708465e-3,
        "m",
        "lateral offset of each foot's outer face from the shaft centre D: the sole sphere ends "
        "there in the outer edge, a circle of radius sqrt(H_B**2 - foot_outer**2) on which the "
        "robot pivots beyond the roll asin(foot_outer/H_B)",
        (1e-4, 5e-2),
        "convention",
    )
    L_G: float = _number(
        _CAL["L_G"],
        "m",
        "lateral offset of each leg's centre of mass from D, outboard",
        (0.0, 2e-2),
        "calibrated",
    )
    H_G: float = _number(
        _CAL["H_G"],
        "m",
        "distance of each leg's centre of mass below the hip, along the leg",
        (0.0, 5e-2),
        "calibrated",
    )
    # Inertias.
    I_A_xx: float = _leg_inertia(_CAL["I_A_xx"], "A", "x")
    I_A_yy: float = _leg_inertia(_CAL["I_A_yy"], "A", "y")
    I_A_zz: float = _leg_inertia(_CAL["I_A_zz"], "A", "z")
    I_B_xx: float = _leg_inertia(_CAL["I_B_xx"], "B", "x")
    I_B_yy: float = _leg_inertia(_CAL["I_B_yy"], "B", "y")
    I_B_zz: float = _leg_inertia(_CAL["I_B_zz"], "B", "z")
    I_C_xx: float = _shaft_inertia(_CAL["I_C_xx"], "x")
    I_C_yy: float = _shaft_inertia(_CAL["I_C_yy"], "y")
    I_C_zz: float = _shaft_inertia(_CAL["I_C_zz"], "z")
    # Gravity and actuation.
    g: float = _number(9.81, "m/s^2", "gravitational acceleration", (0.0, 100.0), "measured")
    k_m: float = _number(
        _CAL["k_m"],
        "N*m",
        "magnet strength times field magnitude at pulse magnitude P_m = 1 (only the product "
        "k_m*p_m is identifiable); the magnetic torque is k_m*P_m*(j2 x j_m)",
        (0.0, 1e-2),
        "calibrated",
    )
    # Dissipation.
    c_r1: float = _number(
        _CAL["c_r1"],
        "N*m",
        "rolling resistance of the stance foot, acting on the leg pitch angles theta_i",
        _FRICTION_BOUNDS,
        "calibrated",
    )
    c_r2: float = _number(
        _CAL["c_r2"],
        "N*m",
        "roll and pivot (drilling) friction, acting on phi and psi",
        _FRICTION_BOUNDS,
        "calibrated",
    )
    c_f1: float = _number(
        _CAL["c_f1"],
        "N*m*s",
        "viscous damping of the leg joints (form chosen by leg_damping)",
        _FRICTION_BOUNDS,
        "calibrated",
    )
    friction_eps: float = _number(
        0.02,
        "rad/s",
        "width of the tanh(v/eps) regularisation of sgn(v) in the friction terms "
        "(smaller is stiffer)",
        (1e-6, 10.0),
        "convention",
    )
    # Fall criteria.
    pitch_limit: float = _number(
        1.2,
        "rad",
        "|theta| of the stance leg beyond which the contact leaves the sole (fall)",
        (0.1, math.pi),
        "convention",
    )
    # Coils.
    coil_cutoff_hz: float = _number(
        math.inf,
        "Hz",
        "cut-off frequency of a first-order lag from each coil axis's commanded voltage to its "
        "field (tau = 1/(2*pi*f_c)); inf gives ideal square pulses, as the paper's simulation; "
        "the prototype's largest coil cuts off near 5 Hz",
        (0.0, math.inf),
        "convention",
        positive=True,
        infinite=True,
    )
    # Contact friction.
    mu: float = _number(
        math.inf,
        "1",
        "Coulomb friction coefficient between foot and platform: a single-support contact "
        "slides when its tangential force leaves the cone |F_t| <= mu*N (kinetic friction "
        "-mu*N along the slip); inf is the paper's no-slip rolling contact",
        (0.0, math.inf),
        "convention",
        positive=True,
        infinite=True,
    )
    slow_slip_speed: float = _number(
        1e-3,
        "m/s",
        "slip speed below which a slide's kinetic friction acts along the slide's consistent "
        "direction (where the slip's direction relaxes to within |v_t|/(mu N |W_t|), far "
        "faster than the gait), not against the slip itself (too stiff there for an explicit "
        "integrator); it turns back below half this speed",
        (1e-5, 1e-2),
        "convention",
    )
    # Formulation options.
    field_frame: str = _option(
        "platform",
        FIELD_FRAME_CODES,
        "frame of the field direction: 'platform' (fixed to the walking surface, tilts with the "
        "slope, as in the paper) or 'space' (lab-fixed coils)",
    )
    leg_damping: str = _option(
        "absolute",
        LEG_DAMPING_CODES,
        "leg joint damping: 'absolute' (Q_i = -c_f1*dtheta_i, as printed in the paper) or "
        "'relative' (Q_1 = -c_f1*(dtheta_1 - dtheta_2), Q_2 = +c_f1*(dtheta_1 - dtheta_2))",
    )
    friction_model: str = _option(
        "coulomb",
        FRICTION_MODEL_CODES,
        "law of the rolling, roll and pivot friction: 'tanh' (sgn(v) regularised as "
        "tanh(v/friction_eps)) or 'coulomb' (exact sgn(v) with stick-slip events, in single "
        "and double support and in a loaded slide)",
    )

    def __post_init__(self) -> None:
        """Coerce numeric fields to float and validate every field."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if "allowed" in f.metadata:
                _check_option(f, value)
            else:
                object.__setattr__(self, f.name, _check_number(f, value))
        for name in _STRICTLY_POSITIVE:
            value = getattr(self, name)
            if value <= 0.0:
                raise ValueError(f"BigFootParams.{name} = {value!r} {_unit(name)} must be > 0")
        if not self.L < self.H_B:
            raise ValueError(
                f"BigFootParams.L = {self.L!r} m must be < H_B = {self.H_B!r} m "
                "(the foot's inner face must cut the sole sphere)"
            )
        if not self.L < self.foot_outer < self.H_B:
            raise ValueError(
                f"BigFootParams.foot_outer = {self.foot_outer!r} m must be in (L, H_B) = "
                f"({self.L!r}, {self.H_B!r}) m (the foot's outer face lies outboard of its "
                "inner face and cuts the sole sphere)"
            )
        for body in ("A", "B", "C"):
            _check_triangle(self, body)

    @property
    def H(self) -> float:
        """Radius of the circle where the sole sphere meets a foot's inner face, m.

        ``H = sqrt(H_B**2 - L**2)``; it is not a free parameter.
        """
        return math.sqrt(self.H_B**2 - self.L**2)

    @property
    def alpha(self) -> float:
        """Roll angle at which the contact switches between inner edge and sole, rad.

        ``alpha = asin(L / H_B)``.
        """
        return math.asin(self.L / self.H_B)

    @property
    def H_o(self) -> float:
        """Radius of a foot's outer edge (where the sole sphere meets its outer face), m.

        ``H_o = sqrt(H_B**2 - foot_outer**2)``.
        """
        return math.sqrt(self.H_B**2 - self.foot_outer**2)

    @property
    def edge_angle(self) -> float:
        """Roll angle at which the contact switches between sole and outer edge, rad.

        ``asin(foot_outer / H_B)``: beyond it the robot pivots on the outer edge.
        """
        return math.asin(self.foot_outer / self.H_B)

    def tipping_angle(self, foot: str = "A") -> float:
        """Static roll at which the robot, at rest on flat ground, tips over an outer edge, rad.

        With both legs vertical the centre of mass lies ``h = H_G (m_A + m_B) / m`` below D and
        ``y = L_G (m_B - m_A) / m`` along the shaft axis j2. Pivoting on foot A's outer edge
        (at ``-foot_outer j2 - H_o k2`` from D) its lever arm about the edge is
        ``(foot_outer + y) cos(phi) - (H_o - h) sin(phi)`` (inboard positive), zero at
        ``tan(phi) = (foot_outer + y) / (H_o - h)``; foot B mirrors it (``-y``). Where that
        angle exceeds pi/2 the outer face lies flat on the platform first: the angle returned is
        then pi/2. This is the derived quantity that replaces a roll limit; the simulation's
        fall is the dynamic version (the centre of mass passes over the edge with the legs where
        they are, or the face reaches the platform).

        Args:
            foot: "A" or "B".
        """
        if foot not in ("A", "B"):
            raise ValueError(f"foot = {foot!r} must be 'A' or 'B'")
        m = self.m_total
        h = self.H_G * (self.m_A + self.m_B) / m
        y = self.L_G * (self.m_B - self.m_A) / m
        arm = self.foot_outer + (y if foot == "A" else -y)
        return min(math.atan2(arm, self.H_o - h), math.pi / 2)

    @property
    def m_total(self) -> float:
        """Total mass of the robot ``m_A + m_B + m_C``, kg."""
        return self.m_A + self.m_B + self.m_C

    def to_array(self) -> np.ndarray:
        """Flatten the parameters for compiled code.

        Returns:
            A ``float64`` array of length :data:`N_PARAMS`: the numeric fields in declaration order
            (indices ``P_<name>``), then the ``field_frame`` code at :data:`P_FIELD_FRAME` and the
            ``leg_damping`` code at :data:`P_LEG_DAMPING` and the ``friction_model`` code at
            :data:`P_FRICTION_MODEL` (see :data:`FIELD_FRAME_CODES`, :data:`LEG_DAMPING_CODES`,
            :data:`FRICTION_MODEL_CODES`).
        """
        values = [getattr(self, name) for name in PARAM_NAMES]
        values += [_OPTION_CODES[name][getattr(self, name)] for name in OPTION_NAMES]
        return np.array(values, dtype=np.float64)

    @classmethod
    def profile(cls, name: str = "paper", **changes: Any) -> BigFootParams:
        """The parameters of a model profile, with optional further changes.

        ``"paper"`` is the paper's model as calibrated here (no slip, ideal square pulses, the
        field in the platform frame): the defaults. ``"prototype"`` is the hardware as the lab
        has it: the differences are listed in `PROFILES`, each with its provenance (and in
        ``docs/model.md``, "Model profiles").

        Args:
            name: one of `PROFILE_NAMES`.
            **changes: fields to set on top of the profile (validated as any field).

        Raises:
            ValueError: an unknown profile name (the message lists the known ones), or a
                change that is not a valid field value.
        """
        if not isinstance(name, str) or name not in PROFILES:
            known = ", ".join(repr(k) for k in PROFILES)
            raise ValueError(f"profile = {name!r} is not one of {known}")
        values = {field_name: value for field_name, (value, _) in PROFILES[name].items()}
        unknown = [k for k in changes if k not in _FIELDS]
        if unknown:
            raise ValueError(f"BigFootParams.profile: unknown field(s) {', '.join(unknown)}")
        return cls(**{**values, **changes})

    @classmethod
    def describe(cls, params: BigFootParams | None = None) -> list[dict[str, Any]]:
        """List every field with its value, unit, range, provenance and description.

        Args:
            params: Instance whose values are reported; the defaults when omitted.

        Returns:
            One dict per field, in declaration order, with keys ``name``, ``value``, ``unit``,
            ``min``, ``max`` (``None`` for options), ``positive`` (whether min itself is
            excluded), ``allowed`` (``None`` for numeric fields), ``provenance`` and ``doc``.
        """
        source = cls() if params is None else params
        return [
            {
                "name": f.name,
                "value": getattr(source, f.name),
                "unit": f.metadata["unit"],
                "min": f.metadata.get("min"),
                "max": f.metadata.get("max"),
                "allowed": list(f.metadata["allowed"]) if "allowed" in f.metadata else None,
                "positive": f.metadata.get("positive", False),
                "provenance": f.metadata["provenance"],
                "doc": f.metadata["doc"],
            }
            for f in dataclasses.fields(cls)
        ]


_FIELDS = {f.name: f for f in dataclasses.fields(BigFootParams)}

#: The model profiles: name -> {field: (value, provenance of the value)} for every field that
#: differs from the paper's profile (the defaults). `BigFootParams.profile` builds them.
PROFILES: dict[str, dict[str, tuple[Any, str]]] = {
    "paper": {},
    "prototype": {
        "coil_cutoff_hz": (
            5.0,
            "measured: the paper reports a cut-off near 5 Hz for its largest Helmholtz coil "
            "(the y coil, 46 cm across), the reason the experiments used 300 ms pulses; the "
            "smaller x and z coils are faster, so one cut-off of 5 Hz is the slowest axis",
        ),
        "field_frame": (
            "space",
            "measured: the prototype's coils are fixed to the lab; its slopes are 3D-printed ramps "
            "hooked onto the bottom coil, so the field does not tilt with the walking surface",
        ),
        "mu": (
            1.0,
            "dimensions: the feet are SLA-printed resin and the foam platform carries "
            "an ultra-thin 10A silicone rubber sheet 'to prevent slipping'; a hard smooth plastic "
            "on soft silicone rubber is commonly quoted at about 1 or above, so 1 is the "
            "conservative round value (no measurement; the sensitivity is in docs/model.md)",
        ),
        "foot_outer": (
            4.1e-3,
            "dimensions: an estimate, the foot's lateral extent is not stated; a sole section "
            "symmetric about the leg's centre of mass (L_G outboard of D) spans from the inner "
            "face L to 2 L_G - L = 4.1 mm (edge at 31 deg, static tipping near 50 deg)",
        ),
    },
}
#: The profile names `BigFootParams.profile` knows.
PROFILE_NAMES: tuple[str, ...] = tuple(PROFILES)

#: Names of the numeric fields, in declaration order (= their index in ``to_array()``).
PARAM_NAMES: tuple[str, ...] = tuple(
    name for name, f in _FIELDS.items() if "allowed" not in f.metadata
)

_INERTIAS = {
    body: tuple(f"I_{body}_{axis}" for axis in ("xx", "yy", "zz")) for body in ("A", "B", "C")
}
_STRICTLY_POSITIVE: tuple[str, ...] = ("m_A", "m_B", "m_C") + tuple(
    name for names in _INERTIAS.values() for name in names
)

#: Names of the option fields, in declaration order (their codes follow the numbers in
#: ``to_array()``).
OPTION_NAMES: tuple[str, ...] = tuple(
    name for name, f in _FIELDS.items() if "allowed" in f.metadata
)
_OPTION_CODES = {
    "field_frame": FIELD_FRAME_CODES,
    "leg_damping": LEG_DAMPING_CODES,
    "friction_model": FRICTION_MODEL_CODES,
}


def _index_table() -> dict[str, int]:
    """The indices into ``BigFootParams.to_array()``, generated from the dataclass.

    ``P_<name>`` for each numeric field, ``P_<NAME>`` (upper case) for each option's code.
    They are module globals, so numba compiles them as constants.
    """
    table = {f"P_{name}": i for i, name in enumerate(PARAM_NAMES)}
    for k, name in enumerate(OPTION_NAMES):
        table[f"P_{name.upper()}"] = len(PARAM_NAMES) + k
    return table


_INDEX = _index_table()
globals().update(_INDEX)
__all__ += list(_INDEX)
#: Length of ``BigFootParams.to_array()``.
N_PARAMS = len(PARAM_NAMES) + len(OPTION_NAMES)


def _unit(name: str) -> str:
    """Unit of a field, for messages."""
    return _FIELDS[name].metadata["unit"]


def _check_number(f: dataclasses.Field, value: object) -> float:
    """Validate one numeric field and return it as a float.

    Raises:
        ValueError: If the value is not a finite real number within the field's range.
    """
    unit, lo, hi = f.metadata["unit"], f.metadata["min"], f.metadata["max"]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(
            f"BigFootParams.{f.name} = {value!r} is not a real number "
            f"(expected {unit} within [{lo!r}, {hi!r}])"
        )
    x = float(value)
    positive = f.metadata.get("positive", False)
    interval = f"{'(' if positive else '['}{lo!r}, {hi!r}]"
    if x == math.inf and f.metadata.get("infinite", False):
        return x
    if not math.isfinite(x):
        raise ValueError(
            f"BigFootParams.{f.name} = {x!r} {unit} is not finite (allowed range {interval})"
        )
    if not lo <= x <= hi or (positive and x == lo):
        raise ValueError(f"BigFootParams.{f.name} = {x!r} {unit} is outside {interval}")
    return x


def _check_option(f: dataclasses.Field, value: object) -> None:
    """Validate one string option field.

    Raises:
        ValueError: If the value is not one of the field's allowed strings.
    """
    allowed = f.metadata["allowed"]
    if not isinstance(value, str) or value not in allowed:
        choices = ", ".join(repr(a) for a in allowed)
        raise ValueError(f"BigFootParams.{f.name} = {value!r} is not one of {choices}")


def _check_triangle(params: BigFootParams, body: str) -> None:
    """Check that a body's principal inertias satisfy the triangle inequalities.

    Raises:
        ValueError: If one principal inertia exceeds the sum of the other two.
    """
    names = _INERTIAS[body]
    values = [getattr(params, name) for name in names]
    for i, name in enumerate(names):
        others = [names[j] for j in range(3) if j != i]
        bound = sum(values[j] for j in range(3) if j != i)
        if values[i] > bound:
            raise ValueError(
                f"BigFootParams.{name} = {values[i]!r} {_unit(name)} must be <= "
                f"{others[0]} + {others[1]} = {bound:.6g} {_unit(name)} "
                f"(triangle inequality of body {body}'s principal inertias)"
            )
