"""Layout of the compiled core: state indices, contact states, events, options, scratch array.

Every integer code and every slot of the arrays that the kernels pass around is named here,
once. The state vector is

    y = (θ1, θ2, φ, ψ, θ̇1, θ̇2, φ̇, ψ̇, X, Y)    (rad, rad/s, m)

where (X, Y) is the shaft centre D in the platform frame (a quadrature: it does not enter the
dynamics). Contact states ("modes"): 0 = a (leg-A inner edge), 1 = b (leg-B inner edge),
2 = c (leg-A curved sole), 3 = d (leg-B curved sole), 4 = double support on both inner edges.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "EV_BUFFER",
    "EV_DS_ENTER",
    "EV_DS_EXIT",
    "EV_EDGE",
    "EV_FAIL_EVENTS",
    "EV_FAIL_NONFINITE",
    "EV_FAIL_STEP",
    "EV_FAIL_STEPS",
    "EV_FALL",
    "EV_FRICTION",
    "EV_IMPACT",
    "EV_LIFTOFF",
    "EV_NAMES",
    "EV_TIME",
    "FAILURE_EVENTS",
    "G_FRICTION",
    "I_DPHI",
    "I_DPSI",
    "I_DTH1",
    "I_DTH2",
    "I_PHI",
    "I_PSI",
    "I_TH1",
    "I_TH2",
    "I_X",
    "I_Y",
    "MODE_A",
    "MODE_B",
    "MODE_C",
    "MODE_D",
    "MODE_DS",
    "MODE_NAMES",
    "N_GUARDS",
    "N_OPTS",
    "N_SOLVER",
    "N_Y",
    "O_ATOL",
    "O_DS_INTERVAL",
    "O_DS_SPEED",
    "O_FIXED",
    "O_H0",
    "O_HMAX",
    "O_HMIN",
    "O_MAXEVENTS",
    "O_MAXSTEPS",
    "O_RTOL",
    "STOP_DEFAULT",
    "STOP_DS",
    "STOP_EDGE",
    "STOP_FRICTION",
    "STOP_IMPACT",
    "S_H",
    "S_IMPULSE",
    "S_IMPULSE_MAX",
    "S_MODES",
    "S_N_MIN",
    "S_RATIO_MAX",
    "S_REJECTED",
    "S_RHS",
    "S_STEPS",
    "S_SWITCHES",
    "S_T_IMPACT",
    "TERMINAL_EVENTS",
    "W_BMAP",
    "W_COM_BIAS",
    "W_COM_J",
    "W_DY",
    "W_FORCE",
    "W_FRED",
    "W_FREE_A",
    "W_FREE_F",
    "W_FREE_IDX",
    "W_FREE_X",
    "W_HOLD",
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
    "make_opts",
    "new_solver_state",
    "stance_of",
]

# ----------------------------------------------------------------------------- state and modes
N_Y = 10
I_TH1, I_TH2, I_PHI, I_PSI, I_DTH1, I_DTH2, I_DPHI, I_DPSI, I_X, I_Y = range(N_Y)
MODE_A, MODE_B, MODE_C, MODE_D, MODE_DS = 0, 1, 2, 3, 4
MODE_NAMES = ("a", "b", "c", "d", "ds")


@njit(cache=True)
def stance_of(mode):
    """+1 standing on leg A (contact states a, c), −1 on B (b, d), 0 in double support."""
    if mode == MODE_A or mode == MODE_C:
        return 1.0
    if mode == MODE_B or mode == MODE_D:
        return -1.0
    return 0.0


# Calls between kernels pass constant integers as ``np.int64(c)``: numba compiles a separate
# specialisation of the callee (and of everything it calls) for each literal integer argument,
# which multiplies the compile time and changes nothing in the machine code's results.

# ----------------------------------------------------------------------------- events
# Events returned by `advance` (what ended the call).
EV_TIME = 0  # reached t_stop
EV_IMPACT = 1  # stance switch at φ = 0 with the plastic impact map (single -> single support)
EV_DS_ENTER = 2  # impact or Zeno rocking ended in double support
EV_DS_EXIT = 3  # a foot lifted out of double support
EV_EDGE = 4  # inner edge <-> curved sole switch at |φ| = α (no impact)
EV_FALL = 5  # |φ| reached roll_limit or the stance leg's |θ| reached pitch_limit
EV_LIFTOFF = 6  # normal force of the single stance foot would turn negative (flight)
EV_FAIL_NONFINITE = 7  # the state or its derivative became non-finite
EV_FAIL_STEP = 8  # step size underflow
EV_FAIL_STEPS = 9  # too many steps in one call
EV_BUFFER = 10  # recording buffer full (the call can be resumed)
EV_FRICTION = 11  # Coulomb friction: a coordinate stuck or broke away (friction_model="coulomb")
EV_FAIL_EVENTS = 12  # too many events in one call (chattering)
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
)
#: The events after which the run cannot go on: the robot fell, lost contact or the
#: integration failed.
TERMINAL_EVENTS = (
    EV_FALL,
    EV_LIFTOFF,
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
STOP_DEFAULT = STOP_IMPACT | STOP_DS

# ----------------------------------------------------------------------------- guards
#: Guard slots (see `bigfoot_gym.sim.guards.guards`): 0..3 geometric and force guards of the
#: contact state, 4..6 the Coulomb friction slots.
N_GUARDS = 7
G_FRICTION = 4

# ----------------------------------------------------------------------------- solver options
# Solver options array (`opts`), all SI.
O_RTOL, O_ATOL, O_H0, O_HMAX, O_HMIN, O_MAXSTEPS, O_DS_SPEED, O_DS_INTERVAL, O_FIXED = range(9)
O_MAXEVENTS = 9
N_OPTS = 10
#: Carried solver state (`advance`'s ``state``): step size, time of the last impact,
#: accepted steps, right-hand-side evaluations, rejected steps; then what the run reports of
#: its contacts (`bigfoot_gym.sim.contacts`): the impulse of the
#: ground on the robot at the last stance switch (3 slots from S_IMPULSE: X, Y, Z components
#: in the platform frame, N·s), and since the caller last reset them (`reset_contact_stats`)
#: the number of stance switches, the largest normal impulse of one (N·s; −inf: none), the
#: smallest normal force N at the end of an accepted step of single support (N; +inf: none),
#: the largest |F_t| / N there (−inf: none) and the contact states visited (a bitmask, bit k
#: for state k).
S_H, S_T_IMPACT, S_STEPS, S_RHS, S_REJECTED = range(5)
S_IMPULSE = 5
S_SWITCHES = S_IMPULSE + 3
S_IMPULSE_MAX = S_SWITCHES + 1
S_N_MIN = S_IMPULSE_MAX + 1
S_RATIO_MAX = S_N_MIN + 1
S_MODES = S_RATIO_MAX + 1
N_SOLVER = S_MODES + 1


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
W_Q = (16, 23)
W_HOLD = (36, 39)
W_IMPULSE = (253, 256)
W_RESULTS = {"W_QDD": W_QDD, "W_QD": W_QD, "W_Q": W_Q, "W_HOLD": W_HOLD, "W_IMPULSE": W_IMPULSE}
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
#: scratch of `contact_force` and of the guards
W_DY = (230, 240)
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
}
W_SIZE = 256
