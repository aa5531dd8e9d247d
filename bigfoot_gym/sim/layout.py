"""Layout of the compiled core: state indices, contact states, events, options, scratch array.

Every integer code and every slot of the arrays that the kernels pass around is named here,
once. The state vector is

    y = (θ1, θ2, φ, ψ, θ̇1, θ̇2, φ̇, ψ̇, X, Y, Z, Ẋ, Ẏ, Ż)    (rad, rad/s, m, m/s)

where (X, Y, Z) is the shaft centre D in the platform frame. In a rolling contact state X, Y
are a quadrature (they do not enter the dynamics) and Z, Ẋ, Ẏ, Ż follow from the
constraints (their slots hold 0); sliding on a foot, Ẋ, Ẏ are states too (Z, Ż follow from
the one normal constraint: slots 0); in flight all fourteen are states.

Contact states ("modes"): 0 = a (leg-A inner edge), 1 = b (leg-B inner edge), 2 = c (leg-A
curved sole), 3 = d (leg-B curved sole), 4 = e (leg-A outer edge), 5 = f (leg-B outer edge),
6 = double support on both inner edges, 7 = flight (no contact: the free floating base),
8..13 = sliding on the geometry of a..f (`geometry_of`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "MAX_STICKS",
    "STICK_CHATTER",
    "TOUCH_TOL",
    "S_STICKS",
    "S_T_STICK",
    "SLIP_STOP",
    "SLOW_HYSTERESIS",
    "S_SLIP",
    "G_CONE",
    "G_TIP",
    "G_SLOT",
    "N_FS",
    "FS_SLOT",
    "FS_FOOT_B",
    "PH_FAST",
    "PH_SLOW",
    "PH_STUCK",
    "PH_ONE",
    "EV_BUFFER",
    "EV_DS_ENTER",
    "EV_DS_EXIT",
    "EV_EDGE",
    "EV_FAIL_EVENTS",
    "EV_FAIL_NONFINITE",
    "EV_FAIL_STEP",
    "EV_FAIL_STEPS",
    "EV_FALL",
    "EV_FLIGHT_TIMEOUT",
    "EV_FRICTION",
    "EV_IMPACT",
    "EV_LIFTOFF",
    "EV_NAMES",
    "EV_SLIDE",
    "EV_STICK",
    "EV_TIME",
    "EV_TOUCHDOWN",
    "F_START",
    "F_T0",
    "F_TARGET",
    "F_TAU",
    "FAILURE_EVENTS",
    "G_FRICTION",
    "I_DPHI",
    "I_DPSI",
    "I_DTH1",
    "I_DTH2",
    "I_DX",
    "I_DY",
    "I_DZ",
    "I_PHI",
    "I_PSI",
    "I_TH1",
    "I_TH2",
    "I_X",
    "I_Y",
    "I_Z",
    "MODE_A",
    "MODE_B",
    "MODE_C",
    "MODE_D",
    "MODE_DS",
    "MODE_FLIGHT",
    "MODE_NAMES",
    "MODE_SA",
    "MODE_SB",
    "MODE_SC",
    "MODE_SD",
    "MODE_SE",
    "MODE_SF",
    "MODE_DSS",
    "MODE_E",
    "MODE_F",
    "N_MODES",
    "N_FIELD",
    "N_GUARDS",
    "N_OPTS",
    "N_SOLVER",
    "N_Y",
    "N_YC",
    "O_ATOL",
    "O_DS_INTERVAL",
    "O_DS_SPEED",
    "O_FIXED",
    "O_H0",
    "O_HMAX",
    "O_HMIN",
    "O_MAXEVENTS",
    "O_MAXFLIGHT",
    "O_MAXSTEPS",
    "O_RTOL",
    "STOP_DEFAULT",
    "STOP_DS",
    "STOP_EDGE",
    "STOP_FLIGHT",
    "STOP_FRICTION",
    "STOP_IMPACT",
    "S_AIRTIME",
    "S_COIL",
    "S_H",
    "S_IMPULSE",
    "S_IMPULSE_MAX",
    "S_MODE_PRE",
    "S_MODES",
    "S_N_MIN",
    "S_RATIO_MAX",
    "S_REJECTED",
    "S_RHS",
    "S_STEPS",
    "S_SWITCHES",
    "S_T_IMPACT",
    "S_T_LIFT",
    "TERMINAL_EVENTS",
    "W_BMAP",
    "W_COM_BIAS",
    "W_COM_J",
    "W_DS_FS",
    "W_DSS",
    "W_DY",
    "W_FL_F",
    "W_FL_J",
    "W_FL_M",
    "W_FL_X",
    "W_FL_Z",
    "W_FL_SAVE",
    "W_FORCE",
    "W_FRED",
    "W_FREE_A",
    "W_FREE_F",
    "W_FREE_IDX",
    "W_FREE_X",
    "W_HOLD",
    "W_SLIDE_DIR",
    "W_IMPULSE",
    "W_MASS",
    "W_MQD",
    "W_MRED",
    "W_Q",
    "W_QD",
    "W_QDD",
    "W_QD_PRE",
    "W_RESULTS",
    "W_SCRATCH",
    "W_SIZE",
    "W_STUCK",
    "W_SYS_A",
    "W_SYS_F",
    "W_U",
    "W_UDOT",
    "W_UPOST",
    "W_VMAP",
    "geometry_of",
    "is_rolling",
    "is_slide",
    "make_opts",
    "new_solver_state",
    "on_leg_a",
    "stance_of",
]

# ----------------------------------------------------------------------------- state and modes
N_Y = 14
#: The components of y that a rolling contact state integrates (the first ten).
N_YC = 10
I_TH1, I_TH2, I_PHI, I_PSI, I_DTH1, I_DTH2, I_DPHI, I_DPSI, I_X, I_Y = range(N_YC)
I_Z, I_DX, I_DY, I_DZ = range(N_YC, N_Y)
MODE_A, MODE_B, MODE_C, MODE_D, MODE_E, MODE_F = 0, 1, 2, 3, 4, 5
MODE_DS, MODE_FLIGHT = 6, 7
MODE_SA, MODE_SB, MODE_SC, MODE_SD, MODE_SE, MODE_SF = 8, 9, 10, 11, 12, 13
#: double support with at least one foot sliding (`bigfoot_gym.sim.ds_slide`)
MODE_DSS = 14
N_MODES = 15
MODE_NAMES = (
    "a",
    "b",
    "c",
    "d",
    "e",
    "f",
    "ds",
    "flight",
    "slide_a",
    "slide_b",
    "slide_c",
    "slide_d",
    "slide_e",
    "slide_f",
    "ds_slide",
)


@njit(cache=True)
def geometry_of(mode):
    """The contact geometry (0..5 = a..f) of a single-support or sliding state; −1 otherwise."""
    if mode < MODE_DS:
        return mode
    if mode >= MODE_SA and mode < MODE_DSS:
        return mode - MODE_SA
    return -1


@njit(cache=True)
def is_slide(mode):
    """Whether ``mode`` is a single-support sliding state (8..13; not "ds_slide")."""
    return mode >= MODE_SA and mode < MODE_DSS


@njit(cache=True)
def is_rolling(mode):
    """Whether ``mode`` is a rolling single-support state (a..f)."""
    return mode < MODE_DS


@njit(cache=True)
def stance_of(mode):
    """+1 standing (rolling or sliding) on leg A, −1 on B, 0 in double support and flight."""
    s = geometry_of(mode)
    if s < 0:
        return 0.0
    return 1.0 if s % 2 == 0 else -1.0


@njit(cache=True)
def on_leg_a(mode):
    """Whether the contact geometry of ``mode`` (a..f, or sliding on one) is on leg A's foot."""
    s = geometry_of(mode)
    return s >= 0 and s % 2 == 0


# Calls between kernels pass constant integers as ``np.int64(c)``: numba compiles a separate
# specialisation of the callee (and of everything it calls) for each literal integer argument,
# which multiplies the compile time and changes nothing in the machine code's results.

# ----------------------------------------------------------------------------- events
# Events returned by `advance` (what ended the call).
EV_TIME = 0  # reached t_stop
EV_IMPACT = 1  # stance switch at φ = 0 with the plastic impact map (single -> single support)
EV_DS_ENTER = 2  # impact or Zeno rocking ended in double support
EV_DS_EXIT = 3  # a foot lifted out of double support
EV_EDGE = 4  # edge <-> curved sole switch at |φ| = α or at the outer edge's angle (no impact)
EV_FALL = 5  # over an outer edge, on the side (|φ| = π/2) or a stance leg's |θ| at pitch_limit
EV_LIFTOFF = 6  # the stance foot's normal force reached zero and the robot took off (flight)
EV_FAIL_NONFINITE = 7  # the state or its derivative became non-finite
EV_FAIL_STEP = 8  # step size underflow
EV_FAIL_STEPS = 9  # too many steps in one call
EV_BUFFER = 10  # recording buffer full (the call can be resumed)
EV_FRICTION = 11  # Coulomb friction: a coordinate stuck or broke away (friction_model="coulomb")
EV_FAIL_EVENTS = 12  # too many events in one call (chattering)
EV_TOUCHDOWN = 13  # a foot touched the ground after a flight (plastic impact onto it)
EV_FLIGHT_TIMEOUT = 14  # a flight lasted longer than the max_flight option (it did not land)
EV_SLIDE = 15  # the stance foot's normal force reached zero but flight would sink: it slides
EV_STICK = 16  # a sliding foot took load again: it sticks (plastic tangential impact)
EV_NAMES = (
    "time",
    "impact",
    "double_support_enter",
    "double_support_exit",
    "edge_switch",
    "fall",
    "lift_off",
    "non_finite",
    "step_underflow",
    "too_many_steps",
    "buffer_full",
    "friction",
    "too_many_events",
    "touchdown",
    "flight_timeout",
    "slide",
    "stick",
)
#: The events after which the run cannot go on: the robot fell, did not land or the
#: integration failed.
TERMINAL_EVENTS = (
    EV_FALL,
    EV_FLIGHT_TIMEOUT,
    EV_FAIL_NONFINITE,
    EV_FAIL_STEP,
    EV_FAIL_STEPS,
    EV_FAIL_EVENTS,
)
#: The numerical failures among them.
FAILURE_EVENTS = (EV_FAIL_NONFINITE, EV_FAIL_STEP, EV_FAIL_STEPS, EV_FAIL_EVENTS)

# stop masks for `advance`: which non-terminal events end the call
STOP_IMPACT = 1
STOP_DS = 2
STOP_EDGE = 4
STOP_FRICTION = 8
STOP_FLIGHT = 16  # lift-off, touchdown, slide and stick
STOP_DEFAULT = STOP_IMPACT | STOP_DS

# ----------------------------------------------------------------------------- guards
#: Guard slots (see `bigfoot_gym.sim.guards.guards`): 0..3 geometric and force guards of the
#: contact state, 4..6 the Coulomb friction slots (sliding: the re-stick, or the slip guards
#: of the slide's phase), 7 the friction cone of a rolling contact (finite ``mu``; in ds
#: both feet's, with the best split), 8 the tipping margin on an outer edge (e, f and their
#: slides), 9..11 the Coulomb friction slots of a loaded slide (finite ``mu``,
#: ``friction_model = coulomb``). "ds_slide" uses them its own way (`ds_slide.dss_guards`).
N_GUARDS = 12
G_FRICTION = 4
G_CONE = 7
G_TIP = 8
G_SLOT = 9
#: The friction state ``fs`` of a segment (N_FS entries): the Coulomb slots of a rolling state
#: (0..2: 0 stuck, ±1 slipping with that sign), or of a slide its reference direction and
#: phase (0..2, `free.slip_guards`) and its Coulomb slots (FS_SLOT..FS_SLOT + 2). In
#: "ds_slide" (`bigfoot_gym.sim.ds_slide`) 0..2 are foot A's state and FS_FOOT_B.. foot B's:
#: (s0_x, s0_y, phase) with the phases PH_FAST, PH_SLOW (both feet slide), PH_STUCK and
#: PH_ONE (the other foot is stuck: the foot slides along σ î, σ = ±1 in s0_x).
N_FS = 9
FS_SLOT = 3
FS_FOOT_B = 6
PH_FAST = 0.0
PH_SLOW = 1.0
PH_STUCK = 2.0
PH_ONE = 3.0

# ----------------------------------------------------------------------------- sliding
#: Sliding with a finite friction coefficient, the kinetic friction −μ λ d acts along a
#: direction d that depends on the slide's phase (fs[2], `free.friction_direction`):
#: - fast (fs[2] = 0): d = v_t / |v_t|, exactly against the slip;
#: - slow (fs[2] = 1): d = the slide's consistent direction, the root of a_t(s) × s = 0
#:   nearest in angle to the slide's reference direction s0 (`free.slow_direction`). Below
#:   a few mm/s friction against the slip itself is stiff: for the 0.3 g robot the slip's
#:   direction relaxes onto that root within |v_t| / (μ λ |W_t|) (near 1e-7 s at 1e-6 m/s),
#:   far below the steps of the gait; the slow phase takes the relaxed direction at once.
#: A slide turns fast when |v_t| rises to the parameter ``slow_slip_speed`` and slow when it
#: falls to SLOW_HYSTERESIS times it (the gap keeps the two from switching at one speed).
#: A slow slide sticks when the slip along d reaches zero (the plastic tangential impact
#: removes the rest); a fast one takes s0 := v_t / |v_t| where the slip turns 90° from s0.
#: A slide that starts from rolling (|v_t| <= SLIP_STOP) starts slow with s0 the direction
#: in which the slide is consistent (`dynamics.slip_start`).
SLOW_HYSTERESIS = 0.5
#: Below this slip speed (m/s) a slide is at rest for the start rule.
SLIP_STOP = 1e-6
#: Sticks of a sliding foot that come within STICK_CHATTER (s) of each other, more than
#: MAX_STICKS times in a row, end the run (EV_FAIL_EVENTS): stick and slip both fail to hold
#: there (a frictional paradox), and the run would make no progress.
STICK_CHATTER = 1e-9
MAX_STICKS = 50

# ----------------------------------------------------------------------------- flight
#: In flight a foot touches down when its gap falls below −TOUCH_TOL (m), not at 0: a foot
#: that has just left the ground unloaded, grazing it (its gap's acceleration zero to
#: roundoff), would otherwise touch down again at the next step on a gap of −1e-16 m, and
#: take off again, every 0.1 µs. A picometre of penetration is far below any length of the
#: model; the touchdown's impact map and the rolling state's height remove it.
TOUCH_TOL = 1e-12

# ----------------------------------------------------------------------------- solver options
# Solver options array (`opts`), all SI.
O_RTOL, O_ATOL, O_H0, O_HMAX, O_HMIN, O_MAXSTEPS, O_DS_SPEED, O_DS_INTERVAL, O_FIXED = range(9)
O_MAXEVENTS = 9
O_MAXFLIGHT = 10
N_OPTS = 11
#: Carried solver state (`advance`'s ``state``): step size, time of the last impact,
#: accepted steps, right-hand-side evaluations, rejected steps; then what the run reports of
#: its contacts (`bigfoot_gym.sim.contacts`): the impulse of the
#: ground on the robot at the last stance switch (3 slots from S_IMPULSE: X, Y, Z components
#: in the platform frame, N·s), and since the caller last reset them (`reset_contact_stats`)
#: the number of stance switches, the largest normal impulse of one (N·s; −inf: none), the
#: smallest normal force N at the end of an accepted step of single support (N; +inf: none),
#: the largest |F_t| / N there (−inf: none) and the contact states visited (a bitmask, bit k
#: for state k); then the time spent in flight (s, cumulative since the reset) and the time
#: of the last lift-off (s), the contact state before the last stance switch (−1: none yet);
#: then the field of the coils at the call's end (3 slots from S_COIL: the coils' axes, N·m,
#: the field vector k_m P j before any rotation into the platform frame; zero: coils off);
#: last, the reference direction s0 of a slide and its phase (3 slots from S_SLIP:
#: platform x, y, then 1 slow, 0 fast; zero: none, a slide entered
#: afresh sets it; "ds_slide": 6 slots, the states of feet A and B, as in its ``fs``);
#: the time of the last stick of a sliding foot (s) and how many sticks came
#: within STICK_CHATTER of the one before (`hybrid.transition`).
S_H, S_T_IMPACT, S_STEPS, S_RHS, S_REJECTED = range(5)
S_IMPULSE = 5
S_SWITCHES = S_IMPULSE + 3
S_IMPULSE_MAX = S_SWITCHES + 1
S_N_MIN = S_IMPULSE_MAX + 1
S_RATIO_MAX = S_N_MIN + 1
S_MODES = S_RATIO_MAX + 1
S_AIRTIME = S_MODES + 1
S_T_LIFT = S_AIRTIME + 1
S_MODE_PRE = S_T_LIFT + 1
S_COIL = S_MODE_PRE + 1
S_SLIP = S_COIL + 3
S_T_STICK = S_SLIP + 6
S_STICKS = S_T_STICK + 1
N_SOLVER = S_STICKS + 1

# ----------------------------------------------------------------------------- field record
#: The field of one `advance` call (`bigfoot_gym.sim.field.field_record`): the commanded
#: field vector in the platform frame (3 slots from F_TARGET, N·m), the field at the call's
#: start in the platform frame (3 from F_START), the start time F_T0 (s) and the coils' time
#: constant F_TAU (s; 0 for ideal coils, whose field is the command at once).
F_TARGET = 0
F_START = 3
F_T0 = 6
F_TAU = 7
N_FIELD = 8


def new_solver_state() -> np.ndarray:
    """A fresh carried solver state: no step size yet, no impact yet, zero counters.

    The impulse of the last stance switch is nan (none yet) and the contact statistics are
    empty (no state visited).
    """
    s = np.zeros(N_SOLVER)
    s[S_T_IMPACT] = -math.inf
    s[S_IMPULSE : S_IMPULSE + 3] = math.nan
    s[S_IMPULSE_MAX] = -math.inf
    s[S_N_MIN] = math.inf
    s[S_RATIO_MAX] = -math.inf
    s[S_T_LIFT] = -math.inf
    s[S_MODE_PRE] = -1.0
    s[S_T_STICK] = -math.inf
    return s


def make_opts(
    rtol: float = 1e-6,
    atol: float = 1e-8,
    h0: float = 1e-4,
    hmax: float = 5e-3,
    hmin: float = 1e-12,
    max_steps: int = 2_000_000,
    ds_speed: float = 1e-3,
    ds_interval: float = 2e-4,
    fixed_step: float = 0.0,
    max_events: int = 100_000,
    max_flight: float = 1.0,
) -> np.ndarray:
    """Solver options array for `advance` (SI units).

    Args:
        rtol: relative error tolerance of the embedded Dormand–Prince 5(4) pair.
        atol: absolute tolerance (rad, rad/s; scaled by 1e-3 for X, Y, which are in metres).
        h0: initial step (s).
        hmax: largest step (s).
        hmin: smallest step (s); below it the run fails with "step size underflow".
        max_steps: most accepted steps in one call of `advance`.
        ds_speed: an impact whose post-impact roll rate |φ̇⁺| is below this (rad/s) ends in
            double support (Zeno rocking).
        ds_interval: so does an impact less than this (s) after the previous one.
        fixed_step: > 0 uses this fixed step (s) without error control.
        max_events: most events (contact switches, impacts, friction) in one call of
            `advance`; more ends the run with "too many events".
        max_flight: longest flight (s); a flight that has not landed by then ends the run
            with "flight_timeout" (under a uniform field the centre of mass falls back as
            under gravity alone, so this is a numerical failure).

    Raises:
        ValueError: an option that is not a finite number in its range.
    """
    for name, v, low, strict in (
        ("rtol", rtol, 0.0, True),
        ("atol", atol, 0.0, True),
        ("h0", h0, 0.0, True),
        ("hmax", hmax, 0.0, True),
        ("hmin", hmin, 0.0, True),
        ("max_steps", max_steps, 1.0, False),
        ("ds_speed", ds_speed, 0.0, False),
        ("ds_interval", ds_interval, 0.0, False),
        ("fixed_step", fixed_step, 0.0, False),
        ("max_events", max_events, 1.0, False),
        ("max_flight", max_flight, 0.0, True),
    ):
        ok = isinstance(v, (int, float, np.number)) and not isinstance(v, bool) and math.isfinite(v)
        if not (ok and (v > low if strict else v >= low)):
            raise ValueError(
                f"{name} = {v!r} must be a finite number {'>' if strict else '>='} {low:g}"
            )
    if hmin > hmax:
        raise ValueError(f"hmin = {hmin!r} s must not exceed hmax = {hmax!r} s")
    o = np.empty(N_OPTS)
    o[O_RTOL] = rtol
    o[O_ATOL] = atol
    o[O_H0] = h0
    o[O_HMAX] = hmax
    o[O_HMIN] = hmin
    o[O_MAXSTEPS] = max_steps
    o[O_DS_SPEED] = ds_speed
    o[O_DS_INTERVAL] = ds_interval
    o[O_FIXED] = fixed_step
    o[O_MAXEVENTS] = max_events
    o[O_MAXFLIGHT] = max_flight
    return o


# ----------------------------------------------------------------------------- scratch array
# The kernels share one float64 work array ``w`` of `W_SIZE` entries. Its regions are named
# here as (start, stop). The *result* regions carry values from one kernel to the next and
# never overlap anything; the *scratch* regions are private to one kernel during one call, and
# may overlap the scratch of other kernels (never a result region). tests/test_architecture.py
# checks both rules.
#: results: q̈ and q̇ (7 each) of the last derivative evaluation, the coordinates q (7; of
#: the angles only after a derivative evaluation), the Coulomb holding torques (3, N·m), the
#: impulse of the last impact map (3, N·s, platform frame: the total ground impulse on the
#: robot, `bigfoot_gym.sim.impact.impact_project`).
W_QDD = (0, 7)
W_QD = (7, 14)
#: (sliding with a finite ``mu``: the friction direction d of the last derivative evaluation)
W_SLIDE_DIR = (14, 16)
W_Q = (16, 23)
W_HOLD = (36, 39)
W_IMPULSE = (253, 256)
#: ("ds_slide": λ_A, λ_B, the friction directions d_A, d_B (a stuck foot: 0) and the
#: tangential forces F_A, F_B of the feet, platform frame, of the last derivative evaluation;
#: in ds, the forces of the cone's best split, `ds_slide.ds_cone_margin`)
W_DSS = (320, 330)
W_RESULTS = {
    "W_QDD": W_QDD,
    "W_QD": W_QD,
    "W_SLIDE_DIR": W_SLIDE_DIR,
    "W_Q": W_Q,
    "W_HOLD": W_HOLD,
    "W_IMPULSE": W_IMPULSE,
    "W_DSS": W_DSS,
}
#: scratch of the Coulomb solve (`bigfoot_gym.sim.friction.deriv_coulomb`)
W_STUCK = (28, 32)
W_SYS_A = (40, 56)
W_SYS_F = (56, 60)
W_FREE_A = (64, 80)
W_FREE_F = (80, 84)
W_FREE_X = (84, 88)
W_FREE_IDX = (88, 92)
W_UDOT = (92, 96)
#: scratch of the ground force (`bigfoot_gym.sim.dynamics.force_from_rates`)
W_COM_J = (40, 61)
W_COM_BIAS = (61, 64)
#: scratch of the impact map (`bigfoot_gym.sim.impact.impact_project`) and the energy
W_QD_PRE = (23, 30)
W_U = (30, 34)
W_MASS = (40, 89)
W_BMAP = (103, 131)
W_VMAP = (131, 159)
W_MRED = (166, 182)
W_FRED = (182, 186)
W_UPOST = (186, 190)
W_MQD = (190, 197)
#: scratch of flight and sliding (`bigfoot_gym.sim.free.deriv_free`): the mass matrix, the
#: applied forces, M⁻¹ f, M⁻¹ Jᵀ and the contact Jacobian (3 x 7)
W_FL_M = (256, 305)
W_FL_F = (305, 312)
W_FL_X = (40, 47)
W_FL_Z = (47, 54)
W_FL_J = (54, 75)
#: (the stuck slots of a loaded slide under the Coulomb law: each one's row of M, its entry
#: of f and its column of the contact Jacobian, 11 values a slot, before they are replaced)
W_FL_SAVE = (197, 230)
#: scratch of the ds exits under the Coulomb law (`bigfoot_gym.sim.guards.phi_accel_coulomb`):
#: the single-support friction state they evaluate
W_DS_FS = (312, 315)
#: scratch of `contact_force` and of the guards
W_DY = (230, 244)
W_FORCE = (250, 253)
W_SCRATCH = {
    "deriv_coulomb": (
        "W_STUCK",
        "W_SYS_A",
        "W_SYS_F",
        "W_FREE_A",
        "W_FREE_F",
        "W_FREE_X",
        "W_FREE_IDX",
        "W_UDOT",
    ),
    "force_from_rates": ("W_COM_J", "W_COM_BIAS"),
    "impact_project": (
        "W_QD_PRE",
        "W_U",
        "W_MASS",
        "W_BMAP",
        "W_VMAP",
        "W_MRED",
        "W_FRED",
        "W_UPOST",
        "W_MQD",
    ),
    "energy": ("W_QD_PRE", "W_U", "W_BMAP", "W_VMAP"),
    "contact_force": ("W_DY",),
    "guards": ("W_FORCE",),
    "phi_accel_coulomb": ("W_DS_FS",),
    "deriv_free": ("W_FL_M", "W_FL_F", "W_FL_X", "W_FL_Z", "W_FL_J", "W_FL_SAVE"),
    "sliding_impact": ("W_U", "W_BMAP", "W_VMAP", "W_FL_M", "W_FL_Z", "W_FL_J"),
}
W_SIZE = 336
