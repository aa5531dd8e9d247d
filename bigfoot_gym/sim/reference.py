"""Reference backend of the hybrid simulator: KKT form, plain numpy, `scipy.integrate.solve_ivp`.

An independent formulation of the model that the compiled core integrates, meant for checking
it. It shares with the core only the generated model expressions, called as plain Python
(the ``.py_func`` of each generated kernel), and the constants that name states, contact modes
and events. The contact kinematics of the feet's outer edges (contact point, Jacobian, J̇ q̇,
height; `edge_offset`, `edge_jacobian`, `edge_jdot`, `edge_height`) and the tipping margin
(`ReferenceModel.tip_margin`) are its own, in numpy.

The floating-base coordinates are q = (θ1, θ2, φ, ψ, X, Y, Z). A contact state is a set of
velocity constraints ``J q̇ = 0`` on the material contact point(s), and its dynamics are the
saddle-point (KKT) system

    [M  −Jᵀ] [q̈]   [Q − h ]
    [J   0 ] [λ ] = [−J̇ q̇ ],

with λ the ground reaction force on the robot at the contact (platform frame, N): λ_z is the
normal force. In single support (a..f) J is the stance contact's 3×7 Jacobian, whose last
three columns are the identity, so the speeds u = (θ̇1, θ̇2, φ̇, ψ̇) of the state vector
give v_D = −J[:, :4] u, and Z is the holonomic height of the state. In double support (ds) J
has five independent rows (contact A: all three; contact B: along i1 = (cos ψ, sin ψ, 0) and
along k) at φ = 0, the independent speeds are (θ̇1, θ̇2) and (φ̇, ψ̇, v_D) follow from the
constraints. A plastic impact onto a new contact set J_new solves

    [M  −J_newᵀ] [q̇⁺]   [M q̇⁻]
    [J_new   0 ] [Λ  ] = [  0  ],

with Λ the impulse of the new contact(s) on the robot (N·s); the old stance foot carries none.

The contact states (`core.MODE_NAMES`): a, b (0, 1) the inner edges of feet A and B, c, d
(2, 3) their curved soles, e, f (4, 5) their outer edges (the circle of radius H_o =
sqrt(H_B² − foot_outer²) about D ∓ foot_outer j2: the inner edge's geometry with L ->
foot_outer), ds (6) double support on both inner edges, flight (7), and 8..13 the slides on
the geometries a..f. With α = asin(L/H_B) and φ_o = asin(foot_outer/H_B), foot A stands on
a for 0 < φ < α, on c for α <= φ <= φ_o and on e beyond (B mirrored); a start, a touchdown
(a for φ <= α, c for φ <= φ_o, else e) and the edge switches follow these regions. The
guards (`ReferenceModel.guard`; an event where one falls from > 0 to <= 0) of a: φ (stance
switch, a plastic impact onto b), α − φ (-> c); c: φ − α (-> a), φ_o − φ (-> e); e: φ − φ_o
(-> c), π/2 − φ (fall: the outer face flat on the platform); then the stance leg's pitch
margin (fall), the normal force (lift-off or an unloaded slide), the Coulomb slots 4..6, the
friction cone 7 (finite μ) and on e, f the tipping margin 8 (`core.G_TIP`, fall: the centre
of mass passes over the outer edge; +1 elsewhere); b, d, f mirrored. The edge switches
(a <-> c at α, c <-> e at φ_o) need no impact: the contact point and its velocity are
continuous there. In flight the roll falls at |φ| = π/2.

With ``friction_model = "coulomb"`` friction is exact Coulomb friction on three "slots" of
the rolling state: in single support the stance leg's pitch θ (coefficient c_r1), φ and ψ
(c_r2); in double support θ1, θ2 (c_r1) and ψ (c_r2), with the velocities θ̇1, θ̇2 and
ψ̇ = k (θ̇1 − θ̇2) (k the constant of the ds velocity map, y[7] = ψ̇). A slipping slot carries
the generalized force −c_k sgn(v_k) on its coordinate; a stuck one is one more constraint row
e_kᵀ q̈ = 0 of the saddle-point system (the rows of E),

    [M  −Jᵀ  −Eᵀ] [q̈]   [Q − h ]
    [J   0    0 ] [λ ] = [−J̇ q̇ ],
    [E   0    0 ] [μ ]   [  0   ]

whose multiplier μ_k is the holding generalized force the ground supplies (N·m); it must stay
within ±c_k. A slipping slot sticks when its velocity reaches zero (the velocity is then set to
exactly zero) unless it cannot be held, a stuck one breaks away when |μ_k| reaches c_k, and it
slips on with the sign −sgn(μ_k). In double support at most one slot is stuck while the robot
moves; two stuck slots hold both speeds, which is the static state with all three stuck. Its
three rows and the five contact rows are redundant (ψ̈ = k (θ̈1 − θ̈2)), so that system is
singular and is not solved: q̈ = 0, and of the one-parameter family of holding forces the one
with the smallest max_k |μ_k| / c_k is taken. Which slots of zero velocity stick in ds is
decided by enumerating the assignments (stuck, +1, −1) and keeping the consistent one
(`ReferenceModel.ds_friction_state`); all stuck is the state where no other is consistent. A
ds state with all slots stuck does not move while the field is constant: `advance` goes to
its end at once. The exits of ds then account for the static roll friction (`guard`).

Flight (no contact) is the full system M q̈ = Q − h, with Q the field torques and the leg
damping (nothing rolls, so no rolling friction); an unloaded sliding foot is the same KKT
form with the one normal row J_n of its contact Jacobian (frictionless: λ is the normal
force). A rolling foot whose normal force reaches zero takes off where the free floating
base would lift it (the gap acceleration J_n q̈ + J̇_n q̇ of free flight >= 0), else it slides;
a sliding foot takes off when λ reaches zero and sticks (a plastic impact onto its rolling
state) when that rolling state would carry load again; a foot whose gap closes in flight
touches down (a plastic impact onto its rolling state). Rolling states integrate the first
ten state components, flight all fourteen, sliding twelve (Z and Ż follow from the contact).

With a finite Coulomb coefficient μ (``params.mu``; inf, the default, is the no-slip contact
and changes nothing) a rolling single-support contact slides when its force leaves the cone
|F_t| <= μ F_z (guard `core.G_CONE`). The slide on the same geometry carries the kinetic
friction −μ λ d along a unit friction direction d exactly: M q̈ − Gᵀ λ = Q − h, J_n q̈ =
−J̇_n q̇ with G = J_n − μ dᵀ J_t; J_n M⁻¹ Gᵀ <= 0 has no solution (Painlevé: a
`DynamicsError`). The slide's state (s0_x, s0_y, phase) holds a reference direction s0 and a
phase, is held between events and carried across calls (`ReferenceRobot.slip`), and d is a
function of the state and it (`ReferenceModel.friction_direction`), evaluated afresh at every
evaluation of the dynamics. Fast (phase 0): d = v_t / |v_t|, exactly against the slip (s0
where v_t = 0). Slow (phase 1): d is the slide's consistent direction nearest s0
(`ReferenceModel.slow_direction`): with a_t(s) the contact point's tangential acceleration of
the slide whose friction acts along s, the root of a_t(s) × s on the circle nearest in angle to
s0 (s0 itself where there is none). Below a few mm/s friction against the slip itself is stiff
(the slip's direction relaxes onto that root far faster than the gait moves), and the slow
phase takes the relaxed direction at once. With v_s = ``params.slow_slip_speed``, a slide
turns fast where |v_t| rises to v_s and slow where it falls to SLOW_HYSTERESIS · v_s, each
time with s0 := v_t / |v_t|. Its guards 4..6 (`ReferenceModel.slip_guards`) are, slow, the
slip along d (v_t · d: where it reaches zero the foot sticks, a plastic impact onto the
rolling state; more than MAX_STICKS sticks within STICK_CHATTER of each other end the run,
EV_FAIL_EVENTS), +1 and v_s − |v_t|; fast, the slip along s0 (v_t · s0: where the slip turns
90° away from s0, s0 := v_t / |v_t|, or the foot sticks with no slip left), |v_t| −
SLOW_HYSTERESIS · v_s and +1. A slide's state at its start is set by the start rule
(`ReferenceModel.slide_start`): the slip's direction where |v_t| > SLIP_STOP, fast above v_s
and slow below, else slow with the consistent slide nearest the force the rolling contact
lacked (`ReferenceModel.consistent_direction`). A stance switch or touchdown onto single
support whose sticking impulse leaves the cone is a sliding impact instead
(`ReferenceModel.sliding_impact`), onto the slide of the target.

A slide with a finite μ keeps its stance foot's rolling friction on the three slots of the
rolling state of its geometry (`slot_index`). With the regularised law it is −c_k tanh(v_k / ε).
With ``friction_model = "coulomb"`` it is exact Coulomb friction on those slots, as in rolling:
the slide's state is then (s0_x, s0_y, phase, σ0, σ1, σ2), a slipping slot (σ_k = ±1) carries
−c_k σ_k and a stuck one (σ_k = 0, c_k > 0) holds q̈_k = 0 with a multiplier τ_k, one more row
e_kᵀ q̈ = 0 of the slide's KKT system, M q̈ = f + Gᵀ λ + Σ_stuck e_k τ_k. The reference solves
it by holding the stuck coordinates: every M⁻¹ of the slide (its acceleration, the contact's
free acceleration and Delassus operator of the start rule and of the slow direction) is the
inverse of M on the free coordinates, zero on the held ones (`ReferenceModel._slide_accel`),
and τ_k = (M q̈ − f − Gᵀ λ)_k. The slots' guards are the reference's own, after the core's
(`_G_SLOT` + k: σ_k q̇_k slipping, c_k − |τ_k| stuck); their events are EV_FRICTION: a slipping
slot whose speed reaches 0 sticks, a stuck one whose |τ_k| reaches c_k slips with −sgn(τ_k),
and then, as at every initialisation of the slots (from the velocities: σ_k = sgn(q̇_k), stuck
where q̇_k = 0; on entering a slide and at the start of every call in one), the release rule
(`ReferenceModel.slide_release`) frees the stuck slot with the largest |τ_k| / c_k > 1 until
all hold. The slots are not carried across calls (`ReferenceRobot.slip` keeps s0 and the
phase): the stuck slots' speeds are exactly zero, so the velocities give them back.

With a finite μ double support has a cone guard too (`ReferenceModel.ds_cone`: the largest
margin over the lateral split of the feet, which share their lateral velocity at φ = 0, and at
rest over the family of holding torques), and where it is violated the robot slides on both
feet: ds_slide (mode 14, `MODE_NAMES`), with q = (θ1, θ2, 0, ψ, X, Y, H) and both normal rows
held, each foot stuck (its three rows) or sliding (its normal row and the kinetic friction
−μ λ_i d_i): one foot along ±i1 with the other stuck, or both, each fast (d_i = v_i / |v_i|)
or slow (its consistent direction; both slow: the pair solved together by Newton's method).
Its state (`ReferenceModel.dss_state`) is the feet's kinds and reference directions and the
slots' σ on θ1, θ2, ψ; its start rule (`ReferenceModel.dss_start`), guards
(`ReferenceModel.dss_guard`) and transitions (`_Integrator._dss_transition`) follow the
single slides'.

The continuous phases are integrated by `scipy.integrate.solve_ivp` with its terminal event
functions for the guards, restarting at every event. The guards, the switching rules and the
way the field schedule is applied are those of the compiled simulator (`simulate`).

The coils. With ``coil_cutoff_hz = inf`` (ideal square pulses) the field is the command,
held constant through each `ReferenceRobot.advance` call. With a finite cut-off f_c each coil
axis lags its command, τ ċ = c_cmd − c (τ = 1/(2π f_c)), with c = k_m P j_m in the coils'
axes (the platform frame, or the lab frame with ``field_frame = "space"``, where the field on
the magnets is b = S(β) c). The reference does not use a closed form for it: c is three more
states of the integrated vector (and the field's work W, dW/dt = Q_φ φ̇ + Q_ψ ψ̇, a fourth),
and every evaluation (the dynamics at each stage, the guards as event functions, the
watches, the checks for missed crossings, the transitions) sets the model's field vector from
the c of its own time. c starts at zero (coils off) and is carried from call to call
(`ReferenceRobot.coil`). The static state of ds (all slots stuck) does not jump to the end of
its call while the coils' field still moves: it integrates c alone with the state's guards as
events, so that a field that grows past the lift or break-away threshold releases the robot
where that guard crosses, and it jumps only once c is within a tiny tolerance of the command
(`_Integrator._rest`).
"""

from __future__ import annotations

import functools
import inspect
import itertools
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from bigfoot_gym._generated import kernels as _gk
from bigfoot_gym.sim import core
from bigfoot_gym.sim.drive import drive
from bigfoot_gym.sim.trajectory import build

__all__ = [
    "DynamicsError",
    "ReferenceModel",
    "ReferenceRobot",
    "contact_forces",
    "make_robot",
    "simulate",
]

# Plain-Python versions of the generated kernels (never the compiled dispatchers).
_MASS_MATRIX = _gk.mass_matrix.py_func
_BIAS = _gk.bias.py_func
_KINETIC = _gk.kinetic_energy.py_func
_POTENTIAL = _gk.potential_energy.py_func
_MAG_FORCE = _gk.mag_force.py_func
_SPACE_TO_PLATFORM = _gk.field_space_to_platform.py_func
# The contact kinematics of the geometries a..d; those of the outer edges e, f are the
# reference's own (`edge_offset`, `edge_jacobian`, `edge_jdot`).
_JACOBIAN = tuple(getattr(_gk, f"contact_jacobian_{s}").py_func for s in "abcd")
_JDOT = tuple(getattr(_gk, f"contact_jdot_{s}").py_func for s in "abcd")
_HEIGHT = tuple(getattr(_gk, f"height_{s}").py_func for s in "abcd")

_A, _B, _C, _D, _DS = core.MODE_A, core.MODE_B, core.MODE_C, core.MODE_D, core.MODE_DS
_E, _F = core.MODE_E, core.MODE_F
_FLIGHT = core.MODE_FLIGHT
_SLIDE = core.MODE_SA  # sliding on the geometry of a..f: _SLIDE + 0..5
#: double support with at least one foot sliding ("ds_slide"; finite μ only)
_DSS = getattr(core, "MODE_DSS", 14)
#: the contact states' names, with the sliding double support after the core's
MODE_NAMES = core.MODE_NAMES if len(core.MODE_NAMES) > _DSS else (*core.MODE_NAMES, "ds_slide")
_G_CONE = core.G_CONE  # guard slot of the friction cone of rolling single support and of ds
_G_TIP = core.G_TIP  # guard slot of the tipping margin on an outer edge (e, f, their slides)
_STANCE_A = (_A, _C, _E, _DS)
_STANCE_B = (_B, _D, _F, _DS)
#: The outer edges and the side of their circle's centre along the shaft axis j2 (foot A's
#: at −foot_outer j2 from D, foot B's at +foot_outer j2).
_OUTER_SIDE = {_E: -1.0, _F: 1.0}
_N_Y = core.N_Y
_CACHE_SIZE = 16
_MAX_STALLED_SWITCHES = 1000
_TERMINAL = (
    core.EV_FALL,
    core.EV_FLIGHT_TIMEOUT,
    core.EV_FAIL_NONFINITE,
    core.EV_FAIL_EVENTS,
)
_FLIGHT_EVENTS = (core.EV_LIFTOFF, core.EV_TOUCHDOWN, core.EV_SLIDE, core.EV_STICK)
#: The components of y that a contact state integrates: rolling (and ds) the first ten,
#: flight all fourteen, sliding the first ten and Ẋ, Ẏ (Z and Ż follow from the contact).
_ACTIVE_ROLLING = np.arange(core.N_YC)
_ACTIVE_FLIGHT = np.arange(_N_Y)
_ACTIVE_SLIDE = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12])
#: ds_slide: θ1, θ2, ψ, their rates, X, Y, Ẋ, Ẏ (φ = φ̇ = 0 and Z, Ż held by both normal rows).
_ACTIVE_DSS = np.array([0, 1, 3, 4, 5, 7, 8, 9, 11, 12])
#: The kinds of a foot in ds_slide (entries 0 and 3 of its state): stuck, sliding along
#: σ i1 with the other foot stuck (a one-foot slide), sliding fast, sliding slow.
_FOOT_STUCK, _FOOT_LINE, _FOOT_FAST, _FOOT_SLOW = 0.0, 1.0, 2.0, 3.0
#: ds_slide, both feet slow: the coarse grid (per angle) of the fallback of the Newton solve,
#: its iterations and the angle step (rad) of its finite-difference Jacobian.
_PAIR_GRID = 8
_PAIR_NEWTON = 30
_PAIR_STEP = 1e-7
#: a root of the pair where one foot's acceleration is below this fraction of the other's
#: (the other's above this fraction of g) is degenerate and is passed over
_DEGENERATE = 1e-6
#: A sliding foot sticks again where the rolling contact, after the plastic impact that
#: stops its slip, would carry more than this fraction of the weight.
RESTICK = 1e-2
#: Time step (s) of the central difference that gives the rates of the force guards
#: of sliding along the flow (the watches for their minima).
_RATE_STEP = 1e-7
_EPS = float(np.finfo(float).eps)
#: The start rule of a slide from rest: the consistent directions are bracketed on this many
#: equal angles of the circle and each bracket bisected this many times.
_START_ANGLES = 72
_START_BISECTIONS = 60
#: The slow direction of a slide: the roots of a_t(s) × s are bracketed on steps of this angle
#: (2°), this many on each side of the reference direction s0 (together the whole circle).
_SLOW_STEP = math.pi / 90.0
_SLOW_BRACKETS = 90
#: Under lagging coils the static state of ds jumps to the end of its call only once every
#: coil axis is this close to its command, in units of k_m (the dimensionless field P j).
_COIL_SETTLED = 1e-13

# Solver options of `core.make_opts` and their defaults (the names `simulate` passes on).
_OPT_DEFAULTS = {
    name: par.default for name, par in inspect.signature(core.make_opts).parameters.items()
}


_N_SLOTS = 3  # Coulomb friction slots: stance pitch, φ, ψ (ds: θ1, θ2, ψ)
#: The guards of a slide's Coulomb slots (friction_model "coulomb", a finite μ) come after the
#: others, in the core's slots: slot k is guard _G_SLOT + k (+1 in every other state); the
#: integrator watches all _N_ALL of them.
_G_SLOT = core.G_SLOT
_N_ALL = core.N_GUARDS
assert _N_ALL == _G_SLOT + _N_SLOTS
#: Index in q of each friction slot of double support: θ1, θ2, ψ.
_DS_SLOTS = (0, 1, 3)
#: The friction state of double support with every slot stuck (u = 0, static).
_ALL_STUCK = (0.0, 0.0, 0.0)


class DynamicsError(RuntimeError):
    """The constrained dynamics could not be evaluated (singular or non-finite)."""


def geometry(mode: int) -> int:
    """The contact geometry (a..f) of a single-support or sliding state; −1 else.

    −1 in ds, ds_slide and flight.
    """
    if mode < _DS:
        return mode
    if _SLIDE <= mode < _DSS:
        return mode - _SLIDE
    return -1


def is_sliding(mode: int) -> bool:
    """Whether ``mode`` is one of the sliding states (on the geometry of a..f)."""
    return _SLIDE <= mode < _DSS


def active(mode: int) -> np.ndarray:
    """Indices of the state components that the contact state integrates."""
    if mode == _FLIGHT:
        return _ACTIVE_FLIGHT
    if mode == _DSS:
        return _ACTIVE_DSS
    if mode >= _SLIDE:
        return _ACTIVE_SLIDE
    return _ACTIVE_ROLLING


def slot_index(mode: int, k: int) -> int:
    """Index in q (and in u = (θ̇1, θ̇2, φ̇, ψ̇)) of friction slot k of a rolling state.

    Single support: slot 0 is the stance leg's pitch (θ1 on leg A, θ2 on leg B), slots 1 and
    2 are φ and ψ. Double support: slots 0, 1, 2 are θ1, θ2 and ψ (q indices 0, 1, 3).
    """
    if mode == _DS:
        return _DS_SLOTS[k]
    if k == 0:
        return 0 if mode in (_A, _C, _E) else 1
    return k + 1


# ------------------------------------------------------------------ edge circles (numpy)
def _cross(a, b) -> tuple:
    """The cross product a × b of two 3-sequences, as a tuple."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def shaft_frame(q) -> tuple:
    """(i1, j2, k2): the yawed x axis and the shaft frame's y and z axes (platform frame).

    i1 = (cos ψ, sin ψ, 0), j2 = cos φ j1 + sin φ k and k2 = −sin φ j1 + cos φ k with
    j1 = (−sin ψ, cos ψ, 0): yaw ψ about k, then roll φ about i1.
    """
    cf, sf = math.cos(q[2]), math.sin(q[2])
    cp, sp = math.cos(q[3]), math.sin(q[3])
    return (cp, sp, 0.0), (-sp * cf, cp * cf, sf), (sp * sf, -cp * sf, cf)


def edge_offset(q, lateral: float, radius: float, side: float) -> tuple:
    """The vector (3, platform frame, m) from D to the lowest point of a foot's edge circle.

    The circle of ``radius`` about D + side·lateral·j2 in the plane normal to the shaft axis
    j2 (side −1: foot A, +1: foot B). Its lowest point above the walking surface (for
    |φ| < π/2) is the centre minus radius·k2, where k2 is the unit vector of that plane
    that points up most: side·lateral·j2 − radius·k2.
    """
    _, j2, k2 = shaft_frame(q)
    a = side * lateral
    return (a * j2[0] - radius * k2[0], a * j2[1] - radius * k2[1], a * j2[2] - radius * k2[2])


def edge_height(q, lateral: float, radius: float, side: float) -> float:
    """The height (m) of D with the lowest point of the edge circle on the ground: −r_z."""
    return -side * lateral * math.sin(q[2]) + radius * math.cos(q[2])


def edge_jacobian(q, lateral: float, radius: float, side: float) -> np.ndarray:
    """Jacobian (3×7) of the material velocity of the edge circle's lowest point.

    The point is fixed in its leg (leg A for side −1, B for +1), whose angular velocity is
    ω = ψ̇ k + φ̇ i1 + θ̇ j2 (θ that leg's pitch): v = v_D + ω × r with r = `edge_offset`.
    The columns are j2 × r (the leg's pitch), 0 (the other leg's), i1 × r (φ), k × r (ψ)
    and the identity (X, Y, Z).
    """
    i1, j2, _ = shaft_frame(q)
    r = edge_offset(q, lateral, radius, side)
    J = np.zeros((3, 7))
    J[:, 0 if side < 0.0 else 1] = _cross(j2, r)
    J[:, 2] = _cross(i1, r)
    J[:, 3] = (-r[1], r[0], 0.0)
    J[0, 4] = J[1, 5] = J[2, 6] = 1.0
    return J


def edge_jdot(q, qd, lateral: float, radius: float, side: float) -> np.ndarray:
    """J̇ q̇ (3) of `edge_jacobian`: the columns' rates along q̇, times q̇.

    r, j2 and k2 are fixed in the shaft frame, which turns with ω2 = ψ̇ k + φ̇ i1, so
    ṙ = ω2 × r and j̇2 = ω2 × j2; i̇1 = ψ̇ k × i1. Then J̇ q̇ = θ̇ (j̇2 × r + j2 × ṙ)
    + φ̇ (i̇1 × r + i1 × ṙ) + ψ̇ (k × ṙ).
    """
    i1, j2, _ = shaft_frame(q)
    r = edge_offset(q, lateral, radius, side)
    dth = float(qd[0 if side < 0.0 else 1])
    dphi, dpsi = float(qd[2]), float(qd[3])
    w2 = (dphi * i1[0], dphi * i1[1], dpsi)
    rd = _cross(w2, r)
    dj2 = _cross(w2, j2)
    di1 = (-dpsi * i1[1], dpsi * i1[0], 0.0)
    a = _cross(dj2, r)
    b = _cross(j2, rd)
    c = _cross(di1, r)
    d = _cross(i1, rd)
    e = (-rd[1], rd[0], 0.0)
    return np.array([dth * (a[i] + b[i]) + dphi * (c[i] + d[i]) + dpsi * e[i] for i in range(3)])


def _held_solve(M, held, B) -> np.ndarray:
    """M⁻¹ B with the coordinates ``held`` (indices in q) held: the x of M x = B + Eᵀ τ, E x = 0.

    E's rows are the unit rows e_k of the held coordinates, so x is zero there and
    M_ff x_f = B_f on the free ones f (the rows of M with a held coordinate carry τ). With
    nothing held it is ``np.linalg.solve(M, B)`` itself.
    """
    if not held:
        return np.linalg.solve(M, B)
    free = [i for i in range(M.shape[0]) if i not in held]
    X = np.zeros(B.shape)
    X[free] = np.linalg.solve(M[np.ix_(free, free)], B[free])
    return X


def _central(a, b, c) -> float:
    """The s that minimises max_k |a_k + s b_k| / c_k (c_k > 0), by its breakpoints.

    The function is convex and piecewise linear, so a minimum lies where two of the lines
    ±(a_k + s b_k) / c_k cross (or anywhere, if all b_k are zero: then s = 0).
    """
    lines = []
    for ak, bk, ck in zip(a, b, c, strict=True):
        lines += [(ak / ck, bk / ck), (-ak / ck, -bk / ck)]
    best, f_best = 0.0, max(abs(ak) / ck for ak, ck in zip(a, c, strict=True))
    for (a1, b1), (a2, b2) in itertools.combinations(lines, 2):
        if b1 != b2:
            s = (a2 - a1) / (b1 - b2)
            f = max(abs(ak + s * bk) / ck for ak, bk, ck in zip(a, b, c, strict=True))
            if f < f_best:
                best, f_best = s, f
    return best


def _worst_slot(tau, stuck, coef):
    """Of the stuck slots, the one whose holding torque most exceeds its coefficient, or −1.

    The largest |τ_k| / c_k above 1 (the release rule's choice).
    """
    worst, excess = -1, 1.0
    for k in stuck:
        e = abs(float(tau[k])) / coef[k]
        if e > excess:
            worst, excess = k, e
    return worst


def _nearest_root(cross, th0):
    """The root of ``cross`` (a function of an angle) nearest θ0, or None where none is found.

    θ0 itself where cross(θ0) = 0; else the brackets of `_SLOW_STEP` out from θ0, above and
    then below in turn, the first whose ends differ in sign (or whose far end is a zero)
    solved by `brentq` to full precision.
    """
    c0 = cross(th0)
    if c0 == 0.0:
        return th0
    c_near = {1.0: c0, -1.0: c0}  # c at the near ends of the next brackets above and below θ0
    for k in range(1, _SLOW_BRACKETS + 1):
        for side in (1.0, -1.0):  # above θ0 first, then below
            near, far = th0 + side * (k - 1) * _SLOW_STEP, th0 + side * k * _SLOW_STEP
            c_far = cross(far)
            if c_far == 0.0:
                return far
            if (c_near[side] < 0.0) != (c_far < 0.0):
                return brentq(
                    cross, min(near, far), max(near, far), xtol=1e-15, rtol=4.0 * _EPS, maxiter=200
                )
            c_near[side] = c_far
    return None


class ReferenceModel:
    """Constrained dynamics, guards, impact map and energy of one parameter set and slope.

    Args:
        params: `BigFootParams`.
        slope: walking-surface inclination β (rad).
    """

    def __init__(self, params, slope: float = 0.0):
        """Store the parameters as a Python list (fast scalar access in the kernels)."""
        self.params = params
        self.p_array = params.to_array()
        self.p = self.p_array.tolist()
        self.beta = float(slope)
        self.alpha = math.asin(params.L / params.H_B)
        #: the roll φ_o = asin(foot_outer / H_B) of the switch between sole and outer edge,
        #: and the outer edge's radius H_o = sqrt(H_B² − foot_outer²)
        self.edge_angle = math.asin(params.foot_outer / params.H_B)
        self.H_o = math.sqrt(params.H_B**2 - params.foot_outer**2)
        self.coulomb = params.friction_model == "coulomb"
        #: the foot's Coulomb coefficient μ; the friction cone and the kinetic friction of
        #: sliding act only where it is finite (μ = inf: the no-slip contact, frictionless
        #: unloaded sliding)
        self.mu = float(params.mu)
        self.cone = math.isfinite(self.mu)
        #: whether a slide's rolling friction is Coulomb friction on its slots (the slide's
        #: state then has six entries: s0_x, s0_y, phase, σ0, σ1, σ2), else regularised
        self.slide_slots = self.coulomb and self.cone
        #: the slip speeds (m/s) at which a slide turns fast (``slow_slip_speed``, rising) and
        #: slow (SLOW_HYSTERESIS times it, falling)
        self.v_slow = float(params.slow_slip_speed)
        self.v_down = core.SLOW_HYSTERESIS * self.v_slow
        self.slot_coef = (params.c_r1, params.c_r2, params.c_r2)
        self.ds_slot_coef = (params.c_r1, params.c_r1, params.c_r2)
        self.b = np.zeros(3)
        self._b_key = (0.0, 0.0, 0.0)
        self._cache: dict = {}
        self._directions: dict = {}  # the friction directions of slides (as `_cache`)
        self._states: dict = {}  # the slide states of the start and release rules (likewise)
        self._ds_memo: tuple = (None, None)  # the last friction state of ds by the rule
        self.evaluations = 0

    def coef(self, mode: int) -> tuple:
        """The Coulomb coefficients (N·m) of the three friction slots of a rolling state.

        Single support: (c_r1, c_r2, c_r2) (stance pitch, φ, ψ); ds: (c_r1, c_r1, c_r2)
        (θ1, θ2, ψ).
        """
        return self.ds_slot_coef if mode == _DS else self.slot_coef

    # ------------------------------------------------------------------ field and forces
    def set_field(self, P_m: float, phi_m: float, psi_m: float) -> None:
        """Set the field vector b = k_m P_m j_m (platform frame, N·m) held from now on.

        j_m = (−cos φ_m sin ψ_m, cos φ_m cos ψ_m, sin φ_m); with ``field_frame = "space"`` it is
        given in lab components and turned into the platform frame by the slope.
        """
        k = self.params.k_m * P_m
        cm = math.cos(phi_m)
        j = np.array([-cm * math.sin(psi_m), cm * math.cos(psi_m), math.sin(phi_m)])
        if self.params.field_frame == "space":
            S = np.empty((3, 3))
            _SPACE_TO_PLATFORM(self.beta, S)
            j = S @ j
        self.set_field_vector(k * j)

    def set_field_vector(self, b) -> None:
        """Set the field vector b (3,; platform frame, N·m) held from now on.

        Under lagging coils the integrator sets it from the coils' field of the time at
        every evaluation (`_Integrator._use_coil`).
        """
        b = np.array(b, dtype=float)
        key = tuple(b.tolist())
        if key != self._b_key:
            self._cache.clear()
            self._directions.clear()  # a slow direction depends on the field too
        self.b = b
        self._b_key = key

    def field_power(self, y, mode: int, fs=None) -> float:
        """Power of the field on the robot (W): its generalized forces times q̇.

        Q_φ φ̇ + Q_ψ ψ̇ of the magnetic torques (the field does no work on θ1, θ2, X, Y, Z)
        with the field vector now set and the velocities of the contact state (``fs`` as in
        `kkt`).
        """
        q, qd, _, _ = self.kkt(y, mode, fs)
        Q = np.empty(7)
        _MAG_FORCE(q, self._b_key, Q)
        return float(Q @ qd)

    def generalized_forces(self, mode: int, q, qd, fs=None) -> np.ndarray:
        """Applied generalized forces Q (7): magnetic torque, friction, leg damping.

        Args:
            mode: contact state.
            q: coordinates (7).
            qd: velocities (7).
            fs: None for the regularised friction law (sgn as tanh(v / ε)); else a Coulomb
                friction state (3, see `friction_state`): slot k carries −c_k fs[k] on its
                coordinate (`slot_index`), and nothing where it is stuck (fs[k] = 0; the
                holding force is a multiplier).
        """
        Q = np.empty(7)
        _MAG_FORCE(q, self._b_key, Q)
        pr = self.params
        if mode >= _FLIGHT:
            pass  # nothing rolls: no rolling friction without a loaded contact
        elif fs is None:
            eps = pr.friction_eps
            if mode in _STANCE_A:
                Q[0] -= pr.c_r1 * math.tanh(qd[0] / eps)
            if mode in _STANCE_B:
                Q[1] -= pr.c_r1 * math.tanh(qd[1] / eps)
            Q[2] -= pr.c_r2 * math.tanh(qd[2] / eps)
            Q[3] -= pr.c_r2 * math.tanh(qd[3] / eps)
        else:
            coef = self.coef(mode)
            for k in range(_N_SLOTS):
                c = coef[k]
                if c > 0.0 and fs[k] != 0.0:
                    Q[slot_index(mode, k)] -= c * fs[k]
        if pr.leg_damping == "relative":
            rel = qd[0] - qd[1]
            Q[0] -= pr.c_f1 * rel
            Q[1] += pr.c_f1 * rel
        else:
            Q[0] -= pr.c_f1 * qd[0]
            Q[1] -= pr.c_f1 * qd[1]
        return Q

    # ------------------------------------------------------------------ kinematics
    def coordinates(self, y, mode: int) -> list:
        """Floating-base coordinates q (7) of the state y in a contact state.

        Z is the state's height in flight, else the height of the contact geometry (a in ds).
        """
        yl = y.tolist() if isinstance(y, np.ndarray) else list(y)
        q = [yl[0], yl[1], yl[2], yl[3], yl[8], yl[9], 0.0]
        if mode == _FLIGHT:
            q[6] = yl[10]
        else:
            q[6] = self.height(_A if mode in (_DS, _DSS) else geometry(mode), q)
        return q

    def height(self, geo: int, q) -> float:
        """Height (m) of D above the walking surface with the contact of geometry ``geo`` (a..f).

        a..d: the generated expressions; the outer edges: `edge_height` of their circle
        (foot_outer sin φ + H_o cos φ for e, −foot_outer sin φ + H_o cos φ for f).
        """
        if geo in _OUTER_SIDE:
            return edge_height(q, self.params.foot_outer, self.H_o, _OUTER_SIDE[geo])
        return _HEIGHT[geo](q, self.p)

    def contact_offset(self, geo: int, q) -> np.ndarray:
        """The vector (3, platform frame, m) from D to the contact point of geometry ``geo``.

        The lowest point of the edge circle (a, b, e, f: `edge_offset`) or of the sole sphere
        (c, d: −H_B k).
        """
        pr = self.params
        if geo in (_C, _D):
            return np.array([0.0, 0.0, -pr.H_B])
        if geo in _OUTER_SIDE:
            return np.array(edge_offset(q, pr.foot_outer, self.H_o, _OUTER_SIDE[geo]))
        return np.array(edge_offset(q, pr.L, pr.H, -1.0 if geo == _A else 1.0))

    def jacobian(self, mode: int, q) -> np.ndarray:
        """Constraint Jacobian of a contact state.

        3×7 in single support, 5×7 in ds, the normal row (1×7) of the foot's contact
        sliding, none (0×7) in flight.
        """
        if mode == _FLIGHT:
            return np.zeros((0, 7))
        if mode == _DSS:  # the normal rows of both feet
            return np.vstack([self.contact_jacobian(_A, q)[2], self.contact_jacobian(_B, q)[2]])
        if mode != _DS:
            J = self.contact_jacobian(geometry(mode), q)
            return J[2:3].copy() if mode >= _SLIDE else J
        Ja = np.empty((3, 7))
        Jb = np.empty((3, 7))
        _JACOBIAN[_A](q, self.p, Ja)
        _JACOBIAN[_B](q, self.p, Jb)
        i1 = np.array([math.cos(q[3]), math.sin(q[3]), 0.0])
        return np.vstack([Ja, i1 @ Jb, Jb[2]])

    def jdot_qd(self, mode: int, q, qd) -> np.ndarray:
        """J̇ q̇ of the contact state's constraint rows."""
        qdl = qd.tolist()
        if mode == _FLIGHT:
            return np.zeros(0)
        if mode == _DSS:
            return np.array([self.contact_jdot(_A, q, qd)[2], self.contact_jdot(_B, q, qd)[2]])
        if mode != _DS:
            out = self.contact_jdot(geometry(mode), q, qd)
            return out[2:3].copy() if mode >= _SLIDE else out
        ja = np.empty(3)
        jb = np.empty(3)
        _JDOT[_A](q, qdl, self.p, ja)
        _JDOT[_B](q, qdl, self.p, jb)
        Jb = np.empty((3, 7))
        _JACOBIAN[_B](q, self.p, Jb)
        c, s = math.cos(q[3]), math.sin(q[3])
        i1 = np.array([c, s, 0.0])
        di1 = qd[3] * np.array([-s, c, 0.0])
        return np.concatenate([ja, [i1 @ jb + di1 @ (Jb @ qd), jb[2]]])

    def velocities(self, y, mode: int, q=None) -> np.ndarray:
        """Generalized velocities q̇ (7) implied by the state and the contact constraints.

        Single support: (u, v_D) with v_D = −J[:, :4] u. Double support: (θ̇1, θ̇2) from the
        state, the other five from the five constraint rows. Flight: all seven are states.
        Sliding: (u, Ẋ, Ẏ) are states and Ż keeps the gap rate J_n q̇ at zero. ds_slide:
        (θ̇1, θ̇2, 0, ψ̇, Ẋ, Ẏ, 0) (φ̇ = Ż = 0, held by both normal rows).
        """
        if q is None:
            q = self.coordinates(y, mode)
        qd = np.empty(7)
        if mode == _DSS:
            qd[:] = (y[4], y[5], 0.0, y[7], y[11], y[12], 0.0)
            return qd
        if mode == _FLIGHT:
            qd[:4] = y[4:8]
            qd[4:] = y[11:14]
            return qd
        J = self.jacobian(mode, q)
        if mode >= _SLIDE:
            qd[:4] = y[4:8]
            qd[4:6] = y[11:13]
            qd[6] = -float(J[0, :6] @ qd[:6]) / J[0, 6]
            return qd
        if mode != _DS:
            qd[:4] = y[4:8]
            qd[4:] = -J[:, :4] @ y[4:8]
        else:
            qd[:2] = y[4:6]
            qd[2:] = np.linalg.solve(J[:, 2:], -J[:, :2] @ y[4:6])
        return qd

    def yaw_rate(self, y) -> float:
        """ψ̇ of a ds state from (θ̇1, θ̇2): the value that y[7] keeps in double support.

        The ψ̇ of `velocities`; with Coulomb friction exactly 0 where θ̇1 = θ̇2 (the yaw
        slot at rest, not to roundoff).
        """
        if self.coulomb and y[4] == y[5]:
            return 0.0
        return float(self.velocities(y, _DS)[3])

    # ------------------------------------------------------------------ dynamics
    def _law(self, y, mode: int, fs):
        """The friction state that a call uses: None or a tuple of 3.

        None with the regularised law, in flight and sliding with μ = inf (no Coulomb
        slots). Sliding with a finite μ: the slide's state (s0_x, s0_y, phase), ``fs`` where
        its s0 is nonzero (a pair is the s0 of a fast slide: phase 0), else by the start rule
        (`slide_start`); with Coulomb friction followed by the slots' σ (`slide_state`): those
        of a six-entry ``fs`` as they are, else initialised at y under its (s0, phase).
        ds_slide: its state of nine (`dss_state`); the feet's six entries of ``fs`` (its first
        six) with the slots from the velocities and the release rule where it has six.
        """
        if mode == _DSS:
            if fs is not None and len(fs) == 9:
                return tuple(float(v) for v in fs)
            if fs is not None and len(fs) == 6:
                return self.dss_state(y, tuple(float(v) for v in fs))
            return self.dss_state(y)
        if mode >= _SLIDE and self.cone:
            if fs is not None and len(fs) in (2, 3, 6) and (fs[0] != 0.0 or fs[1] != 0.0):
                phase = float(fs[2]) if len(fs) > 2 else 0.0
                head = (float(fs[0]), float(fs[1]), phase)
                if not self.slide_slots:
                    return head
                if len(fs) == 6:
                    return head + (float(fs[3]), float(fs[4]), float(fs[5]))
                return self.slide_state(y, mode, head)
            return self.slide_state(y, mode)
        if not self.coulomb or mode > _DS:
            return None
        if fs is None:
            return self.friction_state(y, mode)
        return tuple(float(v) for v in fs)

    def _stuck(self, mode: int, fs) -> list:
        """Slots held by a constraint row: stuck (fs[k] = 0) and with c_k > 0."""
        if fs is None:
            return []
        coef = self.coef(mode)
        return [k for k in range(_N_SLOTS) if fs[k] == 0.0 and coef[k] > 0.0]

    def _solve(self, y, mode: int, fs):
        """KKT solve with an explicit friction law (``fs``: None = regularised, else Coulomb).

        Returns (q, q̇, q̈, λ, μ); μ (3) holds the holding forces of the stuck slots (0 else).
        A stuck slot's acceleration is set to exactly zero; in ds with the yaw slot stuck
        (and not the others) θ̈1 and θ̈2 are both set to their mean, so that θ̇1 − θ̇2 stays
        exactly zero along the flow. All three ds slots stuck: `_solve_all_stuck`.
        """
        key = (mode, fs, y.tobytes())
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        self.evaluations += 1
        if mode == _DSS:
            out = self._solve_dss(y, fs)
            self._keep(key, out)
            return out
        if mode >= _SLIDE and self.cone:
            out = self._solve_slide(y, mode, fs)
            self._keep(key, out)
            return out
        stuck = self._stuck(mode, fs)
        try:
            q = self.coordinates(y, mode)
            qd = self.velocities(y, mode, q)
            J = self.jacobian(mode, q)
            M = np.empty((7, 7))
            h = np.empty(7)
            _MASS_MATRIX(q, self.p, M)
            _BIAS(q, qd.tolist(), self.p, self.beta, h)
            Q = self.generalized_forces(mode, q, qd, fs)
            m = J.shape[0]
            if mode == _DS and len(stuck) == _N_SLOTS:
                out = self._solve_all_stuck(q, qd, J, M, Q - h)
                self._keep(key, out)
                return out
            n = 7 + m + len(stuck)
            A = np.zeros((n, n))
            A[:7, :7] = M
            A[:7, 7 : 7 + m] = -J.T
            A[7 : 7 + m, :7] = J
            for i, k in enumerate(stuck):  # e_kᵀ q̈ = 0, generalized force μ_k e_k
                j = slot_index(mode, k)
                A[j, 7 + m + i] = -1.0
                A[7 + m + i, j] = 1.0
            if n == 7:  # flight: no contact, M q̈ = Q − h
                x = np.linalg.solve(M, Q - h)
            else:
                rhs = np.concatenate([Q - h, -self.jdot_qd(mode, q, qd), np.zeros(len(stuck))])
                x = np.linalg.solve(A, rhs)
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError) as err:
            raise DynamicsError(str(err)) from err
        if not np.all(np.isfinite(x)):
            raise DynamicsError("non-finite accelerations")
        qdd = x[:7].copy()
        mu = np.zeros(_N_SLOTS)
        for i, k in enumerate(stuck):
            qdd[slot_index(mode, k)] = 0.0  # held exactly (not to roundoff)
            mu[k] = x[7 + m + i]
        if mode == _DS and stuck == [2]:  # ψ̈ = k (θ̈1 − θ̈2) = 0: θ̈1 = θ̈2 exactly
            qdd[0] = qdd[1] = 0.5 * (qdd[0] + qdd[1])
        out = (q, qd, qdd, x[7 : 7 + m], mu)
        self._keep(key, out)
        return out

    def _keep(self, key, out) -> None:
        """Put a KKT solution into the cache (first in, first out)."""
        if len(self._cache) >= _CACHE_SIZE:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = out

    def _solve_all_stuck(self, q, qd, J, M, f):
        """The ds KKT system with all three slots stuck; f = Q − h. Returns (q, q̇, q̈, λ, μ).

        The rows θ̈1 = 0, θ̈2 = 0, ψ̈ = 0 and the five contact rows are redundant (ψ̈ =
        k (θ̈1 − θ̈2) on the contact manifold), so the saddle-point matrix is singular and is
        not solved. Instead q̈ has θ̈1 = θ̈2 = ψ̈ = 0 and the rest from the contact rows
        J q̈ = −J̇ q̇ (q̈ = 0 at rest, the only state in which all three are stuck), and the
        multipliers solve the seven equations Jᵀλ + Σ μ_k e_k = M q̈ − f, which leave one
        direction (λ_n, μ_n) free: holding forces μ_n ∝ (k, −k, −1) on (θ1, θ2, ψ), which do
        no work on the contact manifold, with contact forces λ_n that balance them and add
        nothing to the total ground force. Of that line the multipliers returned minimise
        max_k |μ_k| / c_k, so they lie within ±c_k exactly where some holding forces do.
        """
        qdd = np.zeros(7)
        G = np.zeros((7, 8))
        G[:, :5] = J.T
        try:
            qdd[2:] = np.linalg.solve(J[:, 2:], -self.jdot_qd(_DS, q, qd))
            qdd[3] = 0.0  # held exactly
            for i, j in enumerate(_DS_SLOTS):
                G[j, 5 + i] = 1.0
            U, S, Vt = np.linalg.svd(G)
        except (np.linalg.LinAlgError, ValueError) as err:
            raise DynamicsError(str(err)) from err
        if not S[-1] > 1e-12 * S[0]:
            raise DynamicsError("the contact and stuck rows of ds do not span the speeds")
        x = Vt[:7].T @ ((U.T @ (M @ qdd - f)) / S)  # the least-norm solution
        null = Vt[7]
        x = x + _central(x[5:], null[5:], self.ds_slot_coef) * null
        if not np.all(np.isfinite(x)):
            raise DynamicsError("non-finite holding forces")
        return (q, qd, qdd, x[:5], x[5:].copy())

    def kkt(self, y, mode: int, fs=None):
        """Solve the KKT system of a contact state at the state y.

        Args:
            y: state (14).
            mode: contact state.
            fs: Coulomb friction state (3: +1 / −1 slipping with that sign, 0 stuck), used
                with ``friction_model = "coulomb"`` in single and double support; None takes
                it from the velocities (`friction_state`). Ignored with the regularised law.

        Returns:
            (q, q̇, q̈, λ): coordinates (list of 7), velocities (7), accelerations (7) and
            the contact force(s) λ on the robot (3 in single support, 5 in ds, the normal
            force alone sliding, none in flight; N).

        Raises:
            DynamicsError: if the system is singular or the result not finite.
        """
        return self._solve(y, mode, self._law(y, mode, fs))[:4]

    def holding_forces(self, y, mode: int, fs=None) -> np.ndarray:
        """Generalized forces μ_k (3, N·m) that hold the stuck friction slots (0 where slipping).

        μ_k is the multiplier of the row e_kᵀ q̈ = 0: the force the ground supplies on the
        slot's coordinate. ``fs`` as in `kkt`; zeros with the regularised law. With all three
        ds slots stuck the holding forces are not unique; these are the ones that minimise
        max_k |μ_k| / c_k (`_solve_all_stuck`). Sliding with Coulomb friction and a finite μ:
        the holding torques τ_k of the slide's stuck slots (`_solve_slide`).
        """
        return self._solve(y, mode, self._law(y, mode, fs))[4].copy()

    def friction_release(self, y, mode: int, fs) -> tuple:
        """Release stuck slots that cannot hold, the largest excess |μ_k| / c_k first.

        A released slot slips with the sign −sgn(μ_k) (the way the unheld coordinate would
        start to move). Returns the consistent friction state (tuple of 3) of a single-support
        state; in double support (whose state `ds_friction_state` gives) ``fs`` as it is.
        """
        fs = [float(v) for v in fs]
        if not self.coulomb or mode == _DS or all(v != 0.0 for v in fs):
            return tuple(fs)
        for _ in range(_N_SLOTS + 1):
            mu = self._solve(y, mode, tuple(fs))[4]
            worst, excess = -1, 0.0
            for k in range(_N_SLOTS):
                c = self.slot_coef[k]
                if fs[k] == 0.0 and c > 0.0:
                    e = abs(mu[k]) / c
                    if e > 1.0 and e > excess:
                        worst, excess = k, e
            if worst < 0:
                break
            fs[worst] = -1.0 if mu[worst] > 0.0 else 1.0
        return tuple(fs)

    def friction_state(self, y, mode: int) -> tuple:
        """Coulomb friction state (3) from the velocities, as at the start of `advance`.

        Single support: each slot slips with the sign of its velocity, or is stuck (0) where
        that is exactly zero; then `friction_release`. Double support: `ds_friction_state`.
        (1, 1, 1) in flight, sliding with μ = inf and in ds with the regularised law; sliding
        with a finite μ the slide's state of the start rule (`slide_state`: (s0_x, s0_y, phase),
        with Coulomb friction followed by the slots' σ0, σ1, σ2). ds_slide: `dss_state`.
        """
        if mode == _DSS:
            return self.dss_state(y)
        if mode >= _SLIDE and self.cone:
            return self.slide_state(y, mode)
        if mode > _DS or (mode == _DS and not self.coulomb):
            return (1.0, 1.0, 1.0)
        if mode == _DS:
            return self.ds_friction_state(y)
        fs = []
        for k in range(_N_SLOTS):
            v = float(y[4 + slot_index(mode, k)])
            fs.append(1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0))
        return self.friction_release(y, mode, fs)

    def ds_friction_state(self, y, released=None) -> tuple:
        """The Coulomb friction state of a ds state y: the one assignment that is consistent.

        The slots θ1, θ2, ψ have the velocities y[4], y[5] and y[7] (y[7] = ψ̇, see
        `yaw_rate`). Those with a nonzero velocity slip with its sign. Each of the others
        (the set Z, slots with c_k > 0) is stuck, slipping with +1 or with −1; an assignment
        holds at most one slot of Z stuck, or all three where u = (θ̇1, θ̇2) = 0. It is
        consistent where every slipping slot of Z accelerates in the direction of its sign,
        strictly (the slot's velocity derivative from the KKT system, `_solve`), and the
        holding force of a stuck slot satisfies |μ_k| <= c_k. All three stuck is the state
        exactly where no other assignment is consistent (u = 0). The enumeration solves the
        reference's own KKT system for each assignment (`ds_assignments`). Exactly one is
        consistent but at a threshold, where roundoff can make several or none so: of several,
        the one with the most stuck slots is taken, then the first in the order of the slots
        with stuck before +1 before −1; with none and a single slot of zero velocity (its
        |μ_k| just above c_k, its slip's acceleration not yet of the slip's sign), that slot
        slips with −sgn(μ_k), as a released slot does, in agreement with its guard.

        Args:
            y: ds state (14).
            released: None, or (k, s): slot k, stuck until now and with zero velocity, is
                released and slips with the sign s; the others of Z are assigned as above.

        Returns:
            The friction state (tuple of 3: +1 / −1 slipping, 0 stuck; 0 also for a slot
            with c_k = 0 and zero velocity, which carries no force).
        """
        key = (y.tobytes(), self._b_key, released)
        if self._ds_memo[0] == key:
            return self._ds_memo[1]
        cands = self.ds_assignments(y, released)
        if len(cands) == 1:
            best = cands[0][0]  # no zero-velocity slot: nothing to choose
        else:
            best, n_best = None, -1
            for fs, ok in cands:
                n_stuck = fs.count(0.0)
                if ok and n_stuck > n_best:
                    best, n_best = fs, n_stuck
            if best is None:
                fs, zero = self._ds_zero_slots(y, released)
                if released is None and all(y[j] == 0.0 for j in (4, 5, 7)):
                    best = _ALL_STUCK  # no slot can move: all stuck
                elif len(zero) == 1:
                    # one slot of zero velocity, at its break-away threshold: |μ_k| just above
                    # c_k, and the slip's acceleration not yet of its sign (roundoff). It slips
                    # as a released slot does, which agrees with its guard c_k − |μ_k| < 0.
                    k = zero[0]
                    fs[k] = 0.0
                    mu = self._solve(y, _DS, tuple(fs))[4][k]
                    best = self.ds_friction_state(y, (k, -1.0 if mu > 0.0 else 1.0))
                else:  # not a state of the flow (two slots at zero velocity, u != 0)
                    best = max(cands, key=lambda c: c[0].count(0.0))[0]
        self._ds_memo = (key, best)
        return best

    def ds_assignments(self, y, released=None) -> list:
        """The candidate ds friction states of `ds_friction_state` and their consistency.

        Returns a list of (fs, consistent): every assignment of the zero-velocity slots with
        at most one of them stuck (all three stuck is not listed), in the order of the slots
        with stuck before +1 before −1; a single (fs, True) where no slot has zero velocity.
        """
        fs, zero = self._ds_zero_slots(y, released)
        if not zero:
            return [(tuple(fs), True)]
        out = []
        for choice in itertools.product((0.0, 1.0, -1.0), repeat=len(zero)):
            if choice.count(0.0) > 1:
                continue  # two stuck slots hold u: that is all three stuck
            cand = list(fs)
            for k, sk in zip(zero, choice, strict=True):
                cand[k] = sk
            cand = tuple(cand)
            out.append((cand, self._ds_consistent(y, cand, zero)))
        return out

    def _ds_zero_slots(self, y, released):
        """(fs, Z): the signs of the ds slot velocities (0 where zero) and the slots to assign.

        Z: the slots of zero velocity and c_k > 0, less a released one (which takes its sign).
        """
        coef = self.ds_slot_coef
        v = [float(y[4]), float(y[5]), float(y[7])]
        fs = [1.0 if vk > 0.0 else (-1.0 if vk < 0.0 else 0.0) for vk in v]
        if released is not None:
            fs[released[0]] = float(released[1])
        zero = [
            k
            for k in range(_N_SLOTS)
            if v[k] == 0.0 and coef[k] > 0.0 and (released is None or k != released[0])
        ]
        return fs, zero

    def _ds_consistent(self, y, fs, zero) -> bool:
        """Whether the ds friction state fs is consistent at y for the zero-velocity slots."""
        coef = self.ds_slot_coef
        _, _, qdd, _, mu = self._solve(y, _DS, fs)
        for k in zero:
            if fs[k] == 0.0:
                if abs(float(mu[k])) > coef[k]:
                    return False
            elif not fs[k] * float(qdd[_DS_SLOTS[k]]) > 0.0:
                return False
        return True

    def ds_stick(self, y, k: int) -> None:
        """Set the velocities of a ds state for slot k coming to rest, in place.

        Slot 0 or 1: that θ̇ is 0 and y[7] follows (`yaw_rate`); the yaw slot: θ̇1 and θ̇2
        are both their mean and y[7] = 0.
        """
        if k == 2:
            y[4] = y[5] = 0.5 * (float(y[4]) + float(y[5]))
            y[7] = 0.0
        else:
            y[4 + k] = 0.0
            y[7] = self.yaw_rate(y)

    def derivative(self, y, mode: int, fs=None) -> np.ndarray:
        """State derivative dy/dt (14) in a contact state (layout of `core`; ``fs`` as in `kkt`).

        The components the state does not integrate (`active`) get 0.
        """
        _, qd, qdd, _ = self.kkt(y, mode, fs)
        dy = np.zeros(_N_Y)
        dy[0:4] = qd[0:4]
        dy[4:8] = qdd[0:4]
        dy[8:10] = qd[4:6]
        if mode == _DS:
            dy[2] = 0.0
            dy[6] = 0.0
        elif mode == _DSS:
            dy[2] = dy[6] = 0.0  # φ = φ̇ = 0 exactly
            dy[11:13] = qdd[4:6]
        elif mode == _FLIGHT:
            dy[10] = qd[6]
            dy[11:14] = qdd[4:7]
        elif mode >= _SLIDE:
            dy[11:13] = qdd[4:6]
        return dy

    def normal_force(self, y, mode: int, fs=None) -> float:
        """Normal force λ_z of the single stance contact (N; ``fs`` as in `kkt`).

        Rolling or sliding: the sliding state's one multiplier is its normal force.
        """
        lam = self.kkt(y, mode, fs)[3]
        return float(lam[0] if mode >= _SLIDE else lam[2])

    def contact_force(self, y, mode: int, fs=None) -> np.ndarray:
        """Ground reaction force on the robot (3, platform frame, N): sum of the λ of the state.

        In double support the five multipliers are A's three components and B's along i1 and
        k (B's lateral component is not determined separately and is counted in A's).
        Sliding with a finite μ: (−μ λ d, λ), the kinetic friction along the slide's friction
        direction d (`friction_direction`). ``fs`` as in `kkt` (sliding: the slide's state, by
        default the start rule's at y, `slide_start`). ds_slide: the sum of both feet's forces.
        """
        if mode == _DSS:
            lam = self.kkt(y, mode, fs)[3]
            return lam[:3] + lam[3:]
        if mode >= _SLIDE and self.cone:
            fs = self._law(y, mode, fs)
            d = self.friction_direction(y, mode, fs)
            lam = float(self.kkt(y, mode, fs)[3][0])
            return np.array([-self.mu * lam * d[0], -self.mu * lam * d[1], lam])
        q, _, _, lam = self.kkt(y, mode, fs)
        return self.total(q[3], mode, lam)

    @staticmethod
    def total(psi: float, mode: int, lam) -> np.ndarray:
        """The sum (3, platform frame) of the multipliers of a contact state (a copy).

        Single support: λ itself. Double support: A's three components plus B's along
        i1 = (cos ψ, sin ψ, 0) and along k. Sliding: (0, 0, λ); flight: 0. The same for
        forces (N) and impulses (N·s).
        """
        if mode == _FLIGHT:
            return np.zeros(3)
        if mode == _DSS:  # both feet's forces (3 each)
            return np.asarray(lam[:3], dtype=float) + np.asarray(lam[3:6], dtype=float)
        if mode >= _SLIDE:
            return np.array([0.0, 0.0, float(lam[0])])
        if mode != _DS:
            return np.array(lam, dtype=float)
        i1 = np.array([math.cos(psi), math.sin(psi), 0.0])
        return lam[:3] + lam[3] * i1 + lam[4] * np.array([0.0, 0.0, 1.0])

    def impact(self, y_pre, mode_old: int, mode_new: int):
        """Plastic impact onto the contact set of the rolling state (or ds) ``mode_new``.

        A stance switch at φ = 0, a touchdown from flight, a sliding foot that sticks: q̇⁻ is
        that of ``mode_old`` (its own rates in flight and sliding).

        Returns:
            (y⁺, Λ): the post-impact state (14; the base slots Z, Ẋ, Ẏ, Ż cleared) and the
            impulse(s) of the new contact(s) (N·s).
        """
        try:
            q = self.coordinates(y_pre, mode_old)
            qdm = self.velocities(y_pre, mode_old, q)
            y_out = np.array(y_pre, dtype=float)
            y_out[10:] = 0.0
            if mode_new == _DS:
                y_out[2] = 0.0
            q = self.coordinates(y_out, mode_new)
            M = np.empty((7, 7))
            _MASS_MATRIX(q, self.p, M)
            J = self.jacobian(mode_new, q)
            m = J.shape[0]
            A = np.zeros((7 + m, 7 + m))
            A[:7, :7] = M
            A[:7, 7:] = -J.T
            A[7:, :7] = J
            x = np.linalg.solve(A, np.concatenate([M @ qdm, np.zeros(m)]))
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError) as err:
            raise DynamicsError(str(err)) from err
        if not np.all(np.isfinite(x)):
            raise DynamicsError("non-finite impact map")
        y_out[4:8] = x[:4]
        if mode_new == _DS:
            y_out[6] = 0.0
        return y_out, x[7:]

    # ------------------------------------------------------------------ guards and energy
    def guard(self, y, mode: int, k: int, fs=None) -> float:
        """Guard k (0..8) of the contact state; an event is a fall from > 0 to <= 0.

        a: φ (impact), α − φ (-> c), pitch margin of leg A, normal force. c: φ − α (-> a),
        φ_o − φ (-> e), pitch margin, normal force. e: φ − φ_o (-> c), π/2 − φ (fall: the
        outer face flat on the platform), pitch margin, normal force. b, d, f mirrored
        (−φ − α, φ_o + φ; −φ − φ_o, π/2 + φ; the pitch margin of leg B). ds: −φ̈ with A's
        contact alone (-> a), φ̈ with B's alone (-> b), pitch margins of A and B. With the
        regularised law the exits are those of states a and b under it (the roll friction
        vanishes at φ̇ = 0); with Coulomb friction they hold the static roll friction: −φ̈ of
        state a with the friction state (fs[0], +1, fs[2]) (stance pitch θ1, φ slipping
        against the roll, ψ; stuck slots held) and φ̈ of state b with (fs[1], −1, fs[2]),
        both at the ds state (φ = φ̇ = 0).
        4..6: Coulomb friction slot k − 4 (`slot_index`): fs·v while slipping (it reaches
        zero velocity; in ds v is y[4], y[5] or y[7]), c − |μ| while stuck (the holding force
        reaches c); +1 otherwise. In ds with all three slots stuck the state is static:
        guard 4 is +1 where all stuck is still the friction state at y (`ds_friction_state`;
        the field may have changed) and −1 where not, guards 5 and 6 are +1.
        ``fs`` as in `kkt`.

        Flight: the gaps of feet A and B (`gap`: touchdown), the pitch margins of legs A and
        B, π/2 − |φ| (falls). Sliding on a geometry: guards 0..2 of its rolling state,
        the normal force λ (-> flight) and, with μ = inf, `restick_margin` (-> stick), guards 5
        and 6 +1; with a finite μ (``fs`` is the slide's state (s0_x, s0_y, phase) there) the
        slip guards (`slip_guards`): slow (phase 1), 4 is the slip along the friction
        direction, v_t · d (the slip stops: the foot sticks), 5 is +1 and 6 is
        slow_slip_speed − |v_t| (-> fast); fast (phase 0), 4 is the slip along s0, v_t · s0
        (the slip turns 90° away from s0: s0 is re-aimed), 5 is |v_t| − SLOW_HYSTERESIS ·
        slow_slip_speed (-> slow) and 6 is +1.

        7 (`core.G_CONE`): the friction cone of a rolling single-support contact with a finite
        μ, μ F_z − |F_t| of its contact force F (-> sliding); in ds with a finite μ the margin
        of `ds_cone` (-> ds_slide); +1 elsewhere (flight, sliding, μ = inf). ds_slide:
        `dss_guard`.

        8 (`core.G_TIP`): on an outer edge (e, f, rolling or sliding) the tipping margin
        (`tip_margin`, m; -> fall); +1 elsewhere.

        9..11 (`_G_SLOT` + k, the reference's own, after the core's guards): the Coulomb slots
        of a slide with a finite μ (`slot_guard`); +1 elsewhere.
        """
        pr = self.params
        if mode == _DSS:
            return self.dss_guard(y, k, fs)
        if k >= _G_SLOT:
            return self.slot_guard(y, mode, k - _G_SLOT, fs)
        if k == _G_TIP:
            return self.tip_margin(y, mode)
        if k == _G_CONE:
            if self.cone and mode == _DS:
                return self.ds_cone(y, fs)[0]
            if not self.cone or mode >= _DS:
                return 1.0
            lam = self.kkt(y, mode, fs)[3]
            return self.mu * float(lam[2]) - math.hypot(float(lam[0]), float(lam[1]))
        if mode == _FLIGHT:
            if k < 2:
                return self.gap(y, k) + core.TOUCH_TOL  # touchdown below −TOUCH_TOL
            if k < 4:
                return pr.pitch_limit - abs(float(y[k - 2]))
            if k == 4:
                return 0.5 * math.pi - abs(float(y[2]))
            return 1.0
        if mode >= _SLIDE:
            if k < 3:
                return self.guard(y, geometry(mode), k)  # kinematic: reads the angles only
            if k == 3:
                return self.normal_force(y, mode, fs)
            if self.cone:
                return self.slip_guards(y, mode, self._law(y, mode, fs))[k - 4]
            if k == 4:
                return self.restick_margin(y, mode)
            return 1.0
        if k >= 4:
            fs = self._law(y, mode, fs)
            kf = k - 4
            if mode == _DS and fs == _ALL_STUCK:
                if kf > 0:
                    return 1.0
                return 1.0 if self.ds_friction_state(y) == _ALL_STUCK else -1.0
            coef = self.coef(mode)
            if fs is None or not coef[kf] > 0.0:
                return 1.0
            if fs[kf] != 0.0:
                return fs[kf] * float(y[4 + slot_index(mode, kf)])
            return coef[kf] - abs(float(self.holding_forces(y, mode, fs)[kf]))
        if mode == _DS:
            if k < 2 and self.coulomb:
                fs = self._law(y, mode, fs)
                if k == 0:
                    return float(-self._solve(y, _A, (fs[0], 1.0, fs[2]))[2][2])
                return float(self._solve(y, _B, (fs[1], -1.0, fs[2]))[2][2])
            if k == 0:
                return float(-self._solve(y, _A, None)[2][2])
            if k == 1:
                return float(self._solve(y, _B, None)[2][2])
            return pr.pitch_limit - abs(float(y[k - 2]))
        if k == 3:
            return self.normal_force(y, mode, fs)
        if k == 2:
            return pr.pitch_limit - abs(float(y[0 if mode in _STANCE_A else 1]))
        phi = float(y[2])
        sign = 1.0 if mode in _STANCE_A else -1.0
        if mode in (_A, _B):
            return sign * phi if k == 0 else self.alpha - sign * phi
        if mode in (_C, _D):
            return sign * phi - self.alpha if k == 0 else self.edge_angle - sign * phi
        return sign * phi - self.edge_angle if k == 0 else 0.5 * math.pi - sign * phi

    def tip_margin(self, y, mode: int) -> float:
        """How far (m) the centre of mass lies inboard of the outer edge it pivots on.

        On the outer edges (e, f, rolling or sliding; +1 elsewhere): with K = (−sin β, 0,
        cos β) the space vertical, t = j2 × k the edge's tangent at its lowest point C (in
        the platform plane) and n = K × t the horizontal normal of the tipping axis through C,
        the margin of foot A is (r_G − r_C) · n/|n| and that of foot B its negative (0 where
        |n| < 1e-12). r_G − r_D = (m_A (−L_G j2 − H_G k3) + m_B (L_G j2 − H_G k4)) / m with the
        legs' axes k3,4 = sin θ i1 + cos θ k2, r_C − r_D the edge's `edge_offset`. It depends
        on the angles only, is positive while gravity rolls the robot back off the edge and
        falls through 0 where the centre of mass passes over it.
        """
        geo = geometry(mode)
        side = _OUTER_SIDE.get(geo)
        if side is None:
            return 1.0
        pr = self.params
        q = [float(v) for v in y[:4]]
        i1, j2, k2 = shaft_frame(q)
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        s2, c2 = math.sin(q[1]), math.cos(q[1])
        r = edge_offset(q, pr.foot_outer, self.H_o, side)
        m = pr.m_total
        d = [
            (
                pr.m_A * (-pr.L_G * j2[i] - pr.H_G * (s1 * i1[i] + c1 * k2[i]))
                + pr.m_B * (pr.L_G * j2[i] - pr.H_G * (s2 * i1[i] + c2 * k2[i]))
            )
            / m
            - r[i]
            for i in range(3)
        ]
        t = (j2[1], -j2[0], 0.0)  # j2 × k
        n = _cross((-math.sin(self.beta), 0.0, math.cos(self.beta)), t)
        norm = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        if norm < 1e-12:
            return 0.0
        return -side * (d[0] * n[0] + d[1] * n[1] + d[2] * n[2]) / norm

    # ------------------------------------------------------------------ flight and sliding
    def landing(self, y, foot: int) -> int:
        """The rolling state in which foot ``foot`` (0 = A, 1 = B) would touch at y's roll.

        Leg A touches with its inner edge (a) up to φ = α, with its sole (c) up to φ = φ_o,
        beyond with its outer edge (e); leg B mirrored (b for φ >= −α, d for φ >= −φ_o,
        else f). The heights of neighbouring geometries agree at α and φ_o, so the gap is
        continuous.
        """
        phi = float(y[2])
        if foot == 0:
            if phi <= self.alpha:
                return _A
            return _C if phi <= self.edge_angle else _E
        if phi >= -self.alpha:
            return _B
        return _D if phi >= -self.edge_angle else _F

    def start_mode(self, y) -> int:
        """The contact state of a start from the rolling state y: from φ (φ̇ at φ = 0).

        φ > φ_o: e; α <= φ <= φ_o: c; 0 < φ < α: a; then b, d and f mirrored (−α < φ < 0: b,
        −φ_o <= φ <= −α: d, φ < −φ_o: f); at φ = 0, a for φ̇ > 0, b for φ̇ < 0, else ds.
        """
        phi = float(y[2])
        if phi == 0.0:
            dphi = float(y[6])
            return _A if dphi > 0.0 else (_B if dphi < 0.0 else _DS)
        if phi > self.edge_angle:
            return _E
        if phi >= self.alpha:
            return _C
        if phi > 0.0:
            return _A
        if phi > -self.alpha:
            return _B
        return _D if phi >= -self.edge_angle else _F

    def gap(self, y, foot: int) -> float:
        """Height (m) of foot ``foot``'s lowest point above the ground, in flight.

        Z minus the height the base would have with that foot on the ground (the height of
        its `landing` geometry at the same angles).
        """
        q = self.coordinates(y, _FLIGHT)
        return float(y[10]) - self.height(self.landing(y, foot), q)

    def gap_rate(self, y, foot: int) -> float:
        """d/dt of `gap` in flight: the normal row of the landing geometry's Jacobian times q̇.

        The contact point is the foot's lowest point, so the vertical velocity of the material
        point there is the rate of its gap.
        """
        q = self.coordinates(y, _FLIGHT)
        qd = self.velocities(y, _FLIGHT, q)
        J = self.jacobian(_SLIDE + self.landing(y, foot), q)
        return float(J[0] @ qd)

    def take_off(self, y, mode: int) -> None:
        """Turn a rolling or sliding state into a flight state, in place (q, q̇ continuous)."""
        q = self.coordinates(y, mode)
        qd = self.velocities(y, mode, q)
        y[10] = q[6]
        y[11:14] = qd[4:7]

    def lift_off(self, y, mode: int) -> int:
        """A rolling single-support state whose normal force reached zero: flight or sliding?

        The flight state with the same q, q̇ is taken; where the stance foot's gap would
        accelerate downwards in free flight (J_n q̈ + J̇_n q̇ < 0, J_n the normal row of the
        stance geometry) the foot slides without load instead. y is updated in place; returns
        the new contact state.
        """
        yf = np.array(y, dtype=float)
        self.take_off(yf, mode)
        q, qd, qdd, _ = self.kkt(yf, _FLIGHT)
        slide = _SLIDE + geometry(mode)
        acc = float(self.jacobian(slide, q)[0] @ qdd) + float(self.jdot_qd(slide, q, qd)[0])
        if acc >= 0.0:
            y[:] = yf
            return _FLIGHT
        y[11:13] = yf[11:13]
        y[10] = 0.0
        y[13] = 0.0
        return slide

    def restick_margin(self, y, mode: int) -> float:
        """RESTICK·m g − N (N) of the rolling contact a sliding foot would stick into.

        N is the normal force of the rolling state of the same geometry after the plastic
        impact from the sliding q̇, with the friction state from the velocities.
        """
        st = geometry(mode)
        y_r, _ = self.impact(y, mode, st)
        N = self.normal_force(y_r, st, self.friction_state(y_r, st))
        return RESTICK * self.params.m_total * self.params.g - N

    # ------------------------------------------------------------------ the friction cone
    def contact_jacobian(self, geo: int, q) -> np.ndarray:
        """The full 3×7 contact Jacobian of geometry ``geo`` (a..f): rows J_x, J_y, J_n.

        a..d: the generated expressions; the outer edges e, f: `edge_jacobian` of their
        circle (radius H_o about D ∓ foot_outer j2).
        """
        if geo in _OUTER_SIDE:
            return edge_jacobian(q, self.params.foot_outer, self.H_o, _OUTER_SIDE[geo])
        J = np.empty((3, 7))
        _JACOBIAN[geo](q, self.p, J)
        return J

    def contact_jdot(self, geo: int, q, qd) -> np.ndarray:
        """J̇ q̇ (3) of the full contact Jacobian of geometry ``geo`` (e, f: `edge_jdot`)."""
        if geo in _OUTER_SIDE:
            return edge_jdot(q, qd, self.params.foot_outer, self.H_o, _OUTER_SIDE[geo])
        out = np.empty(3)
        _JDOT[geo](q, np.asarray(qd, dtype=float).tolist(), self.p, out)
        return out

    @staticmethod
    def slip(J, qd) -> np.ndarray:
        """v_t = J_t q̇ (2, m/s): the slip velocity of the material contact point."""
        return J[:2] @ qd

    def slip_velocity(self, y, mode: int) -> np.ndarray:
        """v_t (2, m/s) of a sliding (or rolling: zero) state: J_t q̇ of its geometry."""
        q = self.coordinates(y, mode)
        qd = self.velocities(y, mode, q)
        return self.slip(self.contact_jacobian(geometry(mode), q), qd)

    def slip_guards(self, y, mode: int, fs) -> tuple:
        """The slip guards (g4, g5, g6) of a slide with a finite μ in the state ``fs``.

        ``fs`` = (s0_x, s0_y, phase), v_s = ``slow_slip_speed``. Slow (phase != 0): g4 =
        v_t · d with d the slow direction at y (`friction_direction`; the slip along it
        reaches zero: the foot sticks), g5 = +1, g6 = v_s − |v_t| (-> fast). Fast (phase 0):
        g4 = v_t · s0 (the slip turns 90° away from s0: s0 is re-aimed), g5 = |v_t| −
        SLOW_HYSTERESIS v_s (-> slow), g6 = +1.
        """
        vt = self.slip_velocity(y, mode)
        vx, vy = float(vt[0]), float(vt[1])
        speed = math.hypot(vx, vy)
        if fs[2] != 0.0:
            d = self.friction_direction(y, mode, fs)
            return vx * d[0] + vy * d[1], 1.0, self.v_slow - speed
        return vx * fs[0] + vy * fs[1], speed - self.v_down, 1.0

    def _slide_parts(self, y, mode: int, slots=None):
        """(q, q̇, M, f = Q − h, J (3×7), J̇ q̇ (3), held) of a sliding state.

        A slide with a finite μ keeps its foot's rolling friction: with the regularised law
        −c_k tanh(v_k / ε) in f and nothing held; with Coulomb friction the slots' σ
        ``slots`` (3; None: from the velocities, `slot_signs`) give −c_k σ_k in f for each
        slipping slot, and ``held`` lists the q indices of the stuck ones (σ_k = 0, c_k > 0),
        whose accelerations the slide holds at zero. μ = inf: no rolling friction.
        """
        q = self.coordinates(y, mode)
        qd = self.velocities(y, mode, q)
        geo = geometry(mode)
        M = np.empty((7, 7))
        h = np.empty(7)
        _MASS_MATRIX(q, self.p, M)
        _BIAS(q, qd.tolist(), self.p, self.beta, h)
        held = ()
        if self.slide_slots:
            if slots is None:
                slots = self.slot_signs(y, mode)
            f = self.generalized_forces(geo, q, qd, slots) - h
            held = tuple(
                slot_index(geo, k)
                for k in range(_N_SLOTS)
                if slots[k] == 0.0 and self.slot_coef[k] > 0.0
            )
        else:
            # a loaded slide (finite μ) keeps its foot's rolling friction in the regularised form
            f = self.generalized_forces(geo if self.cone else mode, q, qd) - h
        J = self.contact_jacobian(geo, q)
        return q, qd, M, f, J, self.contact_jdot(geo, q, qd), held

    def slot_signs(self, y, mode: int) -> tuple:
        """The slots' σ of a slide from its velocities: sgn(q̇_k), 0 (stuck) where q̇_k = 0.

        Slot k is the coordinate `slot_index` of the slide's rolling geometry (the stance
        leg's pitch, φ, ψ); a slot with c_k = 0 and zero speed reads 0 too, but is never held.
        """
        geo = geometry(mode)
        out = []
        for k in range(_N_SLOTS):
            v = float(y[4 + slot_index(geo, k)])
            out.append(1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0))
        return tuple(out)

    def _slide_accel(self, M, f, J, jd, s_hat, mu: float, held=()):
        """(q̈, λ) of a slide with the kinetic friction −μ λ ŝ (ŝ = ``s_hat``, a unit 2-vector).

        M q̈ − Gᵀ λ = f with G = J_n − μ (ŝ_x J_x + ŝ_y J_y), and J_n q̈ = −J̇_n q̇: with
        a = M⁻¹ f and b = M⁻¹ Gᵀ, λ = −(J̇_n q̇ + J_n a) / (J_n b) and q̈ = a + b λ. The
        coordinates ``held`` (the stuck Coulomb slots) are held, q̈ = 0 there exactly: M⁻¹ is
        then the inverse of M on the free coordinates (`_held_solve`), and M q̈ − Gᵀ λ − f is
        the holding torques on the held ones.

        Raises:
            DynamicsError: J_n M⁻¹ Gᵀ <= 0, where the contact problem has no solution
                (Painlevé), or a singular or non-finite system.
        """
        G = J[2] - mu * (s_hat[0] * J[0] + s_hat[1] * J[1])
        try:
            X = _held_solve(M, held, np.column_stack([f, G]))
        except (np.linalg.LinAlgError, ValueError) as err:
            raise DynamicsError(str(err)) from err
        w = float(J[2] @ X[:, 1])
        if not w > 0.0:
            raise DynamicsError(
                f"no solution of the sliding contact (Painlevé): J_n M⁻¹ Gᵀ = {w:.3g} <= 0"
            )
        lam = -(float(jd[2]) + float(J[2] @ X[:, 0])) / w
        qdd = X[:, 0] + lam * X[:, 1]
        if not (math.isfinite(lam) and np.all(np.isfinite(qdd))):
            raise DynamicsError("non-finite accelerations")
        return qdd, lam

    def _solve_slide(self, y, mode: int, fs):
        """`_solve` of a slide with a finite μ in the state ``fs``: (q, q̇, q̈, [λ], τ).

        The kinetic friction −μ λ d acts along the friction direction d of the state
        (`friction_direction`). With Coulomb friction (``fs`` of six: the slots' σ last) the
        stuck slots are held and τ (3) holds their holding torques, τ_k = (M q̈ − f − Gᵀ λ)_k
        on the slot's coordinate (0 for a slipping slot); zeros with the regularised law.
        """
        slots = fs[3:] if len(fs) == 6 else None
        try:
            q, qd, M, f, J, jd, held = self._slide_parts(y, mode, slots)
        except (ValueError, ZeroDivisionError) as err:
            raise DynamicsError(str(err)) from err
        d = self._direction(y, mode, fs, (qd, M, f, J, jd, held))
        qdd, lam = self._slide_accel(M, f, J, jd, d, self.mu, held)
        tau = np.zeros(_N_SLOTS)
        if held:
            G = J[2] - self.mu * (d[0] * J[0] + d[1] * J[1])
            r = M @ qdd - f - G * lam
            geo = geometry(mode)
            for k in range(_N_SLOTS):
                if slots[k] == 0.0 and self.slot_coef[k] > 0.0:
                    tau[k] = float(r[slot_index(geo, k)])
            if not np.all(np.isfinite(tau)):
                raise DynamicsError("non-finite holding torques")
        return (q, qd, qdd, np.array([lam]), tau)

    def friction_direction(self, y, mode: int, fs=None) -> tuple:
        """The friction direction d (unit 2-vector) of a slide with a finite μ at y.

        The kinetic friction is −μ λ d, with d a function of the state y and the slide's
        state ``fs`` = (s0_x, s0_y, phase) (as in `kkt`; by default the start rule's; with
        Coulomb friction followed by the slots' σ, whose stuck slots the slide holds):
        fast (phase 0), d = v_t / |v_t| (s0 where v_t = 0); slow (phase != 0), the slow
        direction nearest s0 (`slow_direction`).
        """
        fs = self._law(y, mode, fs)
        return self._direction(y, mode, fs, None)

    def _direction(self, y, mode: int, fs, parts) -> tuple:
        """`friction_direction` for the state tuple ``fs``, kept in a cache like `_solve`'s.

        ``parts`` = (q̇, M, f, J, J̇ q̇, held) of the slide at y (`_slide_parts`), or None.
        """
        key = (mode, fs, y.tobytes())
        hit = self._directions.get(key)
        if hit is not None:
            return hit
        if parts is None:
            try:
                _, qd, M, f, J, jd, held = self._slide_parts(
                    y, mode, fs[3:] if len(fs) == 6 else None
                )
            except (ValueError, ZeroDivisionError) as err:
                raise DynamicsError(str(err)) from err
        else:
            qd, M, f, J, jd, held = parts
        if fs[2] == 0.0:
            vt = self.slip(J, qd)
            vx, vy = float(vt[0]), float(vt[1])
            v = math.hypot(vx, vy)
            d = (vx / v, vy / v) if v > 0.0 else (float(fs[0]), float(fs[1]))
        else:
            d = self.slow_direction(M, f, J, jd, (fs[0], fs[1]), held)
        if len(self._directions) >= _CACHE_SIZE:
            self._directions.pop(next(iter(self._directions)))
        self._directions[key] = d
        return d

    def slow_direction(self, M, f, J, jd, s0, held=()) -> tuple:
        """The friction direction of a slow slide: its consistent direction nearest s0.

        With a_t(s) = J_t q̈ + J̇_t q̇ the contact point's tangential acceleration of the
        slide whose kinetic friction is −μ λ s (q̈ and λ of `_slide_accel` with ŝ = s), and
        s(θ) = (cos θ, sin θ), the consistent directions are the roots of c(θ) = a_t(s(θ)) ×
        s(θ) = a_x sin θ − a_y cos θ (a_t parallel to s, either way; the sign of a_t · s and
        of λ are not asked for). Of these the one nearest in angle to θ0 = atan2(s0_y,
        s0_x) is taken: θ0 itself where c(θ0) = 0; else, for k = 1..90 and Δ = 2°, the
        bracket [θ0 + (k−1) Δ, θ0 + k Δ] and then [θ0 − k Δ, θ0 − (k−1) Δ], the first over
        which c changes sign (or whose far end has c = 0), its root solved by `brentq` to
        full precision. s0 itself where no bracket changes sign. Where the slide along s
        has no solution (Painlevé, or a singular system) c(θ) is taken as 0, so that a slow
        slide that reaches such a direction before a root fails there (`DynamicsError`)
        rather than passing it. ``held``: the q indices of the slide's stuck slots, held in
        every slide of the scan (`_slide_accel`).

        Returns:
            d = s(θ*) (a unit 2-vector, a tuple).
        """
        mu = self.mu
        Jt = J[:2]
        jt = jd[:2]

        def cross(th):
            sx, sy = math.cos(th), math.sin(th)
            try:
                qdd, _ = self._slide_accel(M, f, J, jd, (sx, sy), mu, held)
            except DynamicsError:
                return 0.0
            a = Jt @ qdd + jt
            return float(a[0]) * sy - float(a[1]) * sx

        root = _nearest_root(cross, math.atan2(float(s0[1]), float(s0[0])))
        if root is None:
            return (float(s0[0]), float(s0[1]))
        return (math.cos(root), math.sin(root))

    def slide_accel(self, y, mode: int, s_hat, fs=None) -> tuple:
        """(q, q̇, q̈, λ) of the slide at y with its kinetic friction −μ λ ŝ along ``s_hat``.

        The friction along the given unit 2-vector exactly, whatever the slide's direction
        (`_slide_accel`); for checks of the friction directions. With Coulomb friction the
        slots are those of the slide's state ``fs`` (as in `kkt`; by default the start rule's,
        `slide_state`), its stuck slots held.

        Raises:
            DynamicsError: as `_slide_accel`.
        """
        slots = self._law(y, mode, fs)[3:] if self.slide_slots else None
        try:
            q, qd, M, f, J, jd, held = self._slide_parts(y, mode, slots)
        except (ValueError, ZeroDivisionError) as err:
            raise DynamicsError(str(err)) from err
        s_hat = (float(s_hat[0]), float(s_hat[1]))
        qdd, lam = self._slide_accel(M, f, J, jd, s_hat, self.mu, held)
        return q, qd, qdd, lam

    def slide_start(self, y, mode: int) -> tuple:
        """The start rule of a slide at y: its state (s0_x, s0_y, phase), s0 a unit vector.

        (s0, phase) of `slide_state` with no state given: with Coulomb friction the start rule
        of the slots that the release rule leaves held (`_start_rule`).
        """
        return self.slide_state(y, mode)[:3]

    def slide_state(self, y, mode: int, head=None) -> tuple:
        """The state of a slide with a finite μ at y, by the start rule or under ``head``.

        ``head`` = (s0_x, s0_y, phase) or None. With the regularised law the state is
        ``head``, or the start rule's (s0, phase) (`_start_rule`). With Coulomb friction it is
        (s0_x, s0_y, phase, σ0, σ1, σ2): the slots initialised from the velocities
        (`slot_signs`: stuck where q̇_k = 0 exactly) and then the release rule
        (`slide_release`) under ``head``; with no ``head`` under the start rule, which, from
        rest, is taken afresh with the slots that each release leaves held (its direction
        depends on them). Kept in a cache like `_solve`'s.

        Raises:
            DynamicsError: as `_slide_accel` (a Painlevé state on the way).
        """
        if not self.slide_slots:
            return tuple(head) if head is not None else self._start_rule(y, mode, None)
        key = (mode, None if head is None else tuple(head), y.tobytes(), self._b_key)
        hit = self._states.get(key)
        if hit is not None:
            return hit
        out = self.slide_release(y, mode, head, self.slot_signs(y, mode))
        if len(self._states) >= _CACHE_SIZE:
            self._states.pop(next(iter(self._states)))
        self._states[key] = out
        return out

    def slide_release(self, y, mode: int, head, slots) -> tuple:
        """The release rule of a slide's Coulomb slots: the state (s0_x, s0_y, phase, σ0..σ2).

        While some stuck slot (σ_k = 0, c_k > 0) has |τ_k| > c_k under the slide's state
        (``head`` + ``slots``; `holding_forces`), the one with the largest |τ_k| / c_k slips
        with σ_k = −sgn(τ_k) (the way the unheld coordinate would start to move), and the slide
        is solved again; at most 4 times. ``head`` None: the start rule's (s0, phase) for the
        slots of each round (`_start_rule`).

        Raises:
            DynamicsError: as `_slide_accel`.
        """
        slots = [float(v) for v in slots]
        coef = self.slot_coef
        for _ in range(_N_SLOTS + 1):
            h = self._start_rule(y, mode, tuple(slots)) if head is None else tuple(head)
            st = h + tuple(slots)
            stuck = [k for k in range(_N_SLOTS) if slots[k] == 0.0 and coef[k] > 0.0]
            if not stuck:
                return st
            tau = self._solve(y, mode, st)[4]
            worst = _worst_slot(tau, stuck, coef)
            if worst < 0:
                return st
            slots[worst] = -1.0 if tau[worst] > 0.0 else 1.0
        h = self._start_rule(y, mode, tuple(slots)) if head is None else tuple(head)
        return h + tuple(slots)

    def _start_rule(self, y, mode: int, slots) -> tuple:
        """The start rule of a slide at y: its (s0_x, s0_y, phase), s0 a unit vector.

        Where the foot slips faster than ``slow_slip_speed`` (|v_t| > v_s): s0 = v_t / |v_t|,
        fast (phase 0); where SLIP_STOP < |v_t| <= v_s: s0 = v_t / |v_t|, slow (phase 1).
        Otherwise (from rest) the slide starts slow (phase 1), with s0 from the rolling contact
        of the same geometry at the same q and speeds u (its friction state from the
        velocities): where its force F has a tangential part, s0 is the consistent slide
        (a_t = α s0 with α > 0 and λ > 0) nearest the guess −F_t / |F_t|, the
        direction of the force that the rolling contact lacked (`consistent_direction`; the
        guess itself where no slide is consistent); where F_t = 0 or the rolling dynamics
        fail, the direction of the frictionless slide's tangential acceleration J_t q̈ +
        J̇_t q̇, and (1, 0) where that is zero too. With Coulomb friction every slide of the
        rule holds the stuck ones of ``slots`` (the slots' σ; None with the regularised law).

        Raises:
            DynamicsError: as `_slide_accel` (a Painlevé state on the way).
        """
        try:
            _, qd, M, f, J, jd, held = self._slide_parts(y, mode, slots)
        except (ValueError, ZeroDivisionError) as err:
            raise DynamicsError(str(err)) from err
        vt = self.slip(J, qd)
        vx, vy = float(vt[0]), float(vt[1])
        v = math.hypot(vx, vy)
        if v > core.SLIP_STOP:
            return (vx / v, vy / v, 0.0 if v > self.v_slow else 1.0)
        try:
            F = self.contact_force(y, geometry(mode))  # the rolling contact at the same q, u
            ft = math.hypot(float(F[0]), float(F[1]))
        except DynamicsError:
            ft = math.nan
        if ft > 0.0 and math.isfinite(ft):
            guess = (-float(F[0]) / ft, -float(F[1]) / ft)
            try:
                sx, sy = self.consistent_direction(M, f, J, jd, guess, held)
            except DynamicsError:
                sx, sy = guess
            return (sx, sy, 1.0)
        qdd, _ = self._slide_accel(M, f, J, jd, (1.0, 0.0), 0.0, held)
        a = J[:2] @ qdd + jd[:2]
        na = math.hypot(float(a[0]), float(a[1]))
        if not na > 0.0:
            return (1.0, 0.0, 1.0)
        return (float(a[0]) / na, float(a[1]) / na, 1.0)

    def consistent_direction(self, M, f, J, jd, guess, held=()) -> tuple:
        """The direction s in which a contact at rest starts to slide, nearest ``guess``.

        The slide with the kinetic friction −μ λ s of the KKT system M q̈ − Gᵀ λ = f,
        J_n q̈ = −J̇_n q̇ (G = J_n − μ s_x J_x − μ s_y J_y) is linear in s through the
        contact's operator W = J M⁻¹ Jᵀ (3×3) and its free acceleration a0 = J M⁻¹ f + J̇ q̇:
        λ(s) = −a0_n / (W_nn − μ W_n·s) (none where the denominator is <= 0: then a_t is
        taken as 0) and a_t(s) = a0_t + λ (W_tn − μ W_tt s). The slide is consistent where
        a_t(s) = α s with α > 0 and λ > 0. The roots of a_t × s = a_x s_y − a_y s_x on the
        circle are bracketed on `_START_ANGLES` equal angles from the guess's angle (a
        bracket where the sign, <= 0 or > 0, changes, or the value at its upper end is 0) and
        bisected `_START_BISECTIONS` times; of the consistent ones (a_t · s > 0 and λ > 0 at
        the bracket's midpoint) the one with the largest s · guess is returned, and ``guess``
        where there is none (no slide is consistent: a frictional paradox). ``held``: the q
        indices of the slide's stuck slots, held (M⁻¹ on the free coordinates, `_held_solve`).

        Raises:
            DynamicsError: a singular mass matrix.
        """
        try:
            X = _held_solve(M, held, np.column_stack([f, J.T]))
        except (np.linalg.LinAlgError, ValueError) as err:
            raise DynamicsError(str(err)) from err
        W = (J @ X[:, 1:]).tolist()
        a0 = (J @ X[:, 0] + jd).tolist()
        mu = self.mu

        def turn(th):
            """(a_t × s, a_t · s, λ) of the slide along s = (cos θ, sin θ)."""
            sx, sy = math.cos(th), math.sin(th)
            den = W[2][2] - mu * (W[2][0] * sx + W[2][1] * sy)
            if not den > 0.0:
                return 0.0, 0.0, math.nan
            lam = -a0[2] / den
            ax = a0[0] + lam * (W[0][2] - mu * (W[0][0] * sx + W[0][1] * sy))
            ay = a0[1] + lam * (W[1][2] - mu * (W[1][0] * sx + W[1][1] * sy))
            return ax * sy - ay * sx, ax * sx + ay * sy, lam

        gx, gy = float(guess[0]), float(guess[1])
        n = _START_ANGLES
        step = 2.0 * math.pi / n
        th0 = math.atan2(gy, gx)
        best, best_s = -2.0, (gx, gy)
        c0 = turn(th0)[0]
        for k in range(1, n + 1):
            th1 = th0 + 2.0 * math.pi * k / n
            c1 = turn(th1)[0]
            if (c0 <= 0.0) != (c1 <= 0.0) or c1 == 0.0:
                lo, hi, c_lo = th1 - step, th1, c0
                for _ in range(_START_BISECTIONS):
                    mid = 0.5 * (lo + hi)
                    c_mid = turn(mid)[0]
                    if (c_mid <= 0.0) == (c_lo <= 0.0):
                        lo, c_lo = mid, c_mid
                    else:
                        hi = mid
                th = 0.5 * (lo + hi)
                _, along, lam = turn(th)
                if along > 0.0 and lam > 0.0:
                    sx, sy = math.cos(th), math.sin(th)
                    near = sx * gx + sy * gy
                    if near > best:
                        best, best_s = near, (sx, sy)
            c0 = c1
        return best_s

    def slide_from_rolling(self, y, mode: int) -> int:
        """Turn a rolling single-support state into the slide of its geometry, in place.

        q, q̇ continuous: Ẋ, Ẏ of the rolling velocity map, set so that the slip v_t = J_t q̇
        of the slide is exactly zero (the rolling contact point does not slip); Z, Ż slots 0.
        Returns the slide's contact state.
        """
        slide = _SLIDE + geometry(mode)
        q = self.coordinates(y, mode)
        qd = self.velocities(y, mode, q)
        y[10] = 0.0
        y[13] = 0.0
        y[11:13] = qd[4:6]
        self.hold_slip(y, slide)
        return slide

    def hold_slip(self, y, mode: int) -> None:
        """Set Ẋ, Ẏ of a sliding state so that its slip v_t is zero (to the last bit), in place.

        The base columns of J_t are the identity, so v_t moves one for one with Ẋ, Ẏ; a few
        corrections remove the roundoff of the rolling velocity map.
        """
        for _ in range(4):
            vt = self.slip_velocity(y, mode)
            if vt[0] == 0.0 and vt[1] == 0.0:
                return
            y[11:13] -= vt

    def in_cone(self, lam) -> bool:
        """Whether a force or impulse (3, platform frame) lies in the cone |λ_t| <= μ λ_z."""
        return math.hypot(float(lam[0]), float(lam[1])) <= self.mu * float(lam[2])

    def sliding_impact(self, y_pre, mode_old: int, target: int, lam_stick):
        """The sliding plastic impact onto single-support state ``target`` (a..f).

        Replaces a sticking impact whose impulse ``lam_stick`` (3) leaves the cone: with
        d = Λ_t / |Λ_t| of the sticking impulse, at the q of the impact and with the
        target's contact Jacobian J, G = J_n + μ (d_x J_x + d_y J_y), Λ_n = −(J_n q̇⁻) /
        (J_n M⁻¹ Gᵀ) and q̇⁺ = q̇⁻ + M⁻¹ Gᵀ Λ_n; the impulse on the robot is
        Λ_n (μ d_x, μ d_y, 1). q̇⁻ is that of ``mode_old``.

        Returns:
            (y⁺, Λ (3), slide mode): the post-impact state of the slide on the target's
            geometry (Ẋ, Ẏ from q̇⁺, Z and Ż slots 0) and the impulse (N·s).

        Raises:
            DynamicsError: J_n M⁻¹ Gᵀ <= 0 or a non-finite result.
        """
        slide = _SLIDE + geometry(target)
        try:
            q = self.coordinates(y_pre, mode_old)
            qdm = self.velocities(y_pre, mode_old, q)
            y_out = np.array(y_pre, dtype=float)
            y_out[10:] = 0.0
            q = self.coordinates(y_out, target)
            M = np.empty((7, 7))
            _MASS_MATRIX(q, self.p, M)
            J = self.contact_jacobian(geometry(target), q)
            lt = math.hypot(float(lam_stick[0]), float(lam_stick[1]))
            dx, dy = float(lam_stick[0]) / lt, float(lam_stick[1]) / lt
            G = J[2] + self.mu * (dx * J[0] + dy * J[1])
            b = np.linalg.solve(M, G)
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError) as err:
            raise DynamicsError(str(err)) from err
        w = float(J[2] @ b)
        if not w > 0.0:
            raise DynamicsError(f"no sliding impact (Painlevé): J_n M⁻¹ Gᵀ = {w:.3g} <= 0")
        lam_n = -float(J[2] @ qdm) / w
        qdp = qdm + lam_n * b
        if not (math.isfinite(lam_n) and np.all(np.isfinite(qdp))):
            raise DynamicsError("non-finite sliding impact")
        y_out[4:8] = qdp[:4]
        y_out[11:13] = qdp[4:6]
        return y_out, np.array([self.mu * dx * lam_n, self.mu * dy * lam_n, lam_n]), slide

    def guards(self, y, mode: int, fs=None) -> np.ndarray:
        """The guard values of every guard slot (`core.N_GUARDS`; see `guard`).

        A slide's Coulomb slots are the last three.
        """
        fs = self._law(y, mode, fs)
        return np.array([self.guard(y, mode, k, fs) for k in range(_N_ALL)])

    def slot_guard(self, y, mode: int, k: int, fs=None) -> float:
        """Guard `_G_SLOT` + k: Coulomb slot k of a slide with a finite μ (+1 elsewhere).

        Only with ``friction_model = "coulomb"``, and for a slot with c_k > 0 (one with
        c_k = 0 always slips with no torque): slipping (σ_k = ±1), σ_k q̇_k (its speed reaches
        zero: it sticks); stuck, c_k − |τ_k| (its holding torque reaches c_k: it breaks away).
        ``fs`` as in `kkt` (the slide's state with the slots' σ).
        """
        if not (mode >= _SLIDE and self.slide_slots):
            return 1.0
        c = self.slot_coef[k]
        if not c > 0.0:
            return 1.0
        fs = self._law(y, mode, fs)
        sk = fs[3 + k]
        if sk != 0.0:
            return sk * float(y[4 + slot_index(geometry(mode), k)])
        return c - abs(float(self.holding_forces(y, mode, fs)[k]))

    # ------------------------------------------------------------------ the cone of double support
    def ds_rows(self, q) -> tuple:
        """(J_A, J_B, i1, j1): both inner edges' 3×7 contact Jacobians and the yaw frame.

        i1 = (cos ψ, sin ψ, 0) is the longitudinal direction and j1 = (−sin ψ, cos ψ, 0) the
        shaft's lateral direction at φ = 0 (platform frame).
        """
        c, s = math.cos(q[3]), math.sin(q[3])
        return (
            self.contact_jacobian(_A, q),
            self.contact_jacobian(_B, q),
            np.array([c, s, 0.0]),
            np.array([-s, c, 0.0]),
        )

    def ds_cone(self, y, fs=None) -> tuple:
        """The cone margin of double support (N) and the split of the forces at its maximum.

        The ds state's own accelerations q̈ (`_solve`, ``fs`` as in `kkt`) and the generalized
        equations M q̈ − f − E τ = Jᵀ Λ of the floating base, with f = field torques + leg
        damping − h (no rolling friction), τ the rolling friction on the slots θ1, θ2, ψ and
        J's rows n_A, n_B, i1·t_A, i1·t_B, j1·t_A: Λ = (λ_A, λ_B, F_Ax, F_Bx, F_y), F_y the sum
        of the lateral forces (statically indeterminate between the feet, which share their
        lateral velocity at φ = 0). Slipping slots carry −c_k σ_k (regularised: −c_k
        tanh(v_k / ε)); a stuck slot's torque is one more unknown (least squares, rank 6 of 7).
        With every slot stuck (the quiescent state) the eight unknowns have a one-parameter
        family, parameterised by s = τ_ψ; the admissible s (|τ_θ1(s)|, |τ_θ2(s)| <= c_r1,
        |s| <= c_r2) are an interval [lo, hi] (empty: s = (lo + hi) / 2 alone).

        The margin is m = max over s and the lateral split t (F_Ay = t, F_By = F_y − t) of
        min(μ λ_A − |(F_Ax, t)|, μ λ_B − |(F_Bx, F_y − t)|): for a given s the maximum over
        t is exact (t = 0 or F_y where one foot's own best is the smaller, else the crossing of
        the two, by `brentq`); the function of s is concave (jointly concave in (s, t)), and its
        maximum is found by bounded Brent minimisation to 1e-13 of the interval's scale, and
        compared with the ends.

        Returns:
            (m, s*, t*, λ_A, λ_B, F_A, F_B): F_A = F_Ax i1 + t* j1 and F_B = F_Bx i1 +
            (F_y − t*) j1 (2, platform frame, N) at the maximum.
        """
        fs = self._law(y, _DS, fs)
        q, qd, qdd, _, _ = self._solve(y, _DS, fs)
        pr = self.params
        M = np.empty((7, 7))
        h = np.empty(7)
        _MASS_MATRIX(q, self.p, M)
        _BIAS(q, qd.tolist(), self.p, self.beta, h)
        tau = np.zeros(7)
        unknown = []
        coef = self.ds_slot_coef
        for k, j in enumerate(_DS_SLOTS):
            if fs is None:
                tau[j] = -coef[k] * math.tanh(qd[j] / pr.friction_eps)
            elif coef[k] > 0.0:
                if fs[k] != 0.0:
                    tau[j] = -coef[k] * fs[k]
                else:
                    unknown.append(k)
        r = M @ qdd - (self.generalized_forces(_FLIGHT, q, qd) - h) - tau
        Ja, Jb, i1, j1 = self.ds_rows(q)
        G = np.zeros((7, 5 + len(unknown)))
        G[:, 0] = Ja[2]
        G[:, 1] = Jb[2]
        G[:, 2] = i1 @ Ja
        G[:, 3] = i1 @ Jb
        G[:, 4] = j1 @ Ja
        for c, k in enumerate(unknown):
            G[_DS_SLOTS[k], 5 + c] = 1.0
        if len(unknown) == _N_SLOTS:  # quiescent: x(s) = x0 − s x1, s = τ_ψ
            try:
                x0 = np.linalg.solve(G[:, :7], r)
                x1 = np.linalg.solve(G[:, :7], G[:, 7])
            except np.linalg.LinAlgError as err:
                raise DynamicsError(str(err)) from err
            lo, hi = -coef[2], coef[2]
            for c in (5, 6):  # |x0_c − s x1_c| <= c_r1
                a, b, ck = float(x0[c]), float(x1[c]), coef[c - 5]
                if b != 0.0:
                    s1, s2 = sorted(((a - ck) / b, (a + ck) / b))
                    lo, hi = max(lo, s1), min(hi, s2)
            if lo > hi:
                lo = hi = 0.5 * (lo + hi)
        else:
            x0 = np.linalg.lstsq(G, r, rcond=None)[0]
            x1 = np.zeros_like(x0)
            lo = hi = 0.0
        mu = self.mu

        def split(s):
            """(m, t, x) of the best lateral split at s."""
            x = x0 - s * x1
            A, B = mu * float(x[0]), mu * float(x[1])
            a, b, fy = float(x[2]), float(x[3]), float(x[4])

            def ga(t):
                return A - math.hypot(a, t)

            def gb(t):
                return B - math.hypot(b, fy - t)

            if ga(0.0) <= gb(0.0):
                t = 0.0
            elif gb(fy) <= ga(fy):
                t = fy
            else:
                t = brentq(
                    lambda t: ga(t) - gb(t),
                    min(0.0, fy),
                    max(0.0, fy),
                    xtol=1e-300,
                    rtol=4.0 * _EPS,
                    maxiter=400,
                )
            return min(ga(t), gb(t)), t, x

        best = split(lo) + (lo,)
        if hi > lo:
            for s_end in (hi,):
                cand = split(s_end) + (s_end,)
                if cand[0] > best[0]:
                    best = cand
            scale = max(abs(lo), abs(hi))
            res = minimize_scalar(
                lambda s: -split(s)[0],
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 1e-13 * scale, "maxiter": 500},
            )
            cand = split(float(res.x)) + (float(res.x),)
            if cand[0] > best[0]:
                best = cand
        m, t, x, s = best
        FA = float(x[2]) * i1[:2] + t * j1[:2]
        FB = float(x[3]) * i1[:2] + (float(x[4]) - t) * j1[:2]
        return m, s, t, float(x[0]), float(x[1]), FA, FB

    # ------------------------------------------------------------------ ds_slide
    def dss_from_ds(self, y) -> None:
        """Turn a ds state into a ds_slide state with q, q̇ continuous, in place.

        ψ̇ (y[7]) and Ẋ, Ẏ (y[11], y[12]) from the ds velocity map; φ = φ̇ = 0, Z and Ż slots 0.
        """
        qd = self.velocities(y, _DS)
        if self.coulomb and y[4] == y[5]:
            qd[3] = 0.0  # the yaw slot at rest exactly (`yaw_rate`)
        y[2] = y[6] = 0.0
        y[7] = qd[3]
        y[10] = y[13] = 0.0
        y[11:13] = qd[4:6]

    def dss_slot_signs(self, y) -> tuple:
        """The ds_slide slots' σ (θ1, θ2, ψ) from the velocities: sgn, 0 (stuck) where zero."""
        if not self.coulomb:
            return (1.0, 1.0, 1.0)
        out = []
        for j in (4, 5, 7):
            v = float(y[j])
            out.append(1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0))
        return tuple(out)

    def _dss_parts(self, y, slots):
        """(q, q̇, M, f, (J_A, J_B), (J̇_A q̇, J̇_B q̇), held, operator) of a ds_slide state.

        f = Q − h with the rolling friction of ds on θ1, θ2 (c_r1) and ψ (c_r2): −c_k
        tanh(v_k / ε) with the regularised law, else −c_k σ_k of the slipping slots and the
        stuck ones (σ_k = 0, c_k > 0) held (their q indices ``held``); the operator is
        `_dss_operator`'s.
        """
        q = self.coordinates(y, _DSS)
        qd = self.velocities(y, _DSS, q)
        M = np.empty((7, 7))
        h = np.empty(7)
        _MASS_MATRIX(q, self.p, M)
        _BIAS(q, qd.tolist(), self.p, self.beta, h)
        held = ()
        if self.coulomb:
            f = self.generalized_forces(_DS, q, qd, slots) - h
            held = tuple(
                _DS_SLOTS[k]
                for k in range(_N_SLOTS)
                if slots[k] == 0.0 and self.ds_slot_coef[k] > 0.0
            )
        else:
            f = self.generalized_forces(_DS, q, qd) - h
        Ja = self.contact_jacobian(_A, q)
        Jb = self.contact_jacobian(_B, q)
        ja = self.contact_jdot(_A, q, qd)
        jb = self.contact_jdot(_B, q, qd)
        op = self._dss_operator(M, f, (Ja, Jb), (ja, jb), held)
        return q, qd, M, f, (Ja, Jb), (ja, jb), held, op

    @staticmethod
    def _dss_operator(M, f, Js, jds, held):
        """(X, a0, W) of ds_slide: the contact operator of both feet with ``held`` held.

        X = M⁻¹ [f, J_Aᵀ, J_Bᵀ] (M⁻¹ on the free coordinates, `_held_solve`), a0 = J X_f +
        J̇ q̇ the feet's free accelerations (6: A's x, y, n, then B's) and W = J M⁻¹ Jᵀ (6×6)
        their Delassus operator, J = [J_A; J_B].
        """
        J6 = np.vstack([Js[0], Js[1]])
        try:
            X = _held_solve(M, held, np.column_stack([f, J6.T]))
        except (np.linalg.LinAlgError, ValueError) as err:
            raise DynamicsError(str(err)) from err
        a0 = J6 @ X[:, 0] + np.concatenate([jds[0], jds[1]])
        return X, a0, J6 @ X[:, 1:]

    @staticmethod
    def _dss_accel(op, kinds, dirs, mu):
        """The ds_slide contact problem for given friction directions, on the operator ``op``.

        The feet's forces F (6, on the robot, platform frame: F_A, F_B) are a stuck foot's
        three free components, whose contact point does not accelerate (a_i = 0), and a
        sliding foot's λ_i (−μ d_i, 1) along its direction ``dirs[i]``, whose normal
        acceleration is zero; a = a0 + W F and q̈ = X_f + X_J F (`_dss_operator`): the
        saddle-point system M q̈ = f + Jᵀ F + Σ e_k τ_k, J_i q̈ + J̇_i q̇ = 0 (stuck rows),
        J_in q̈ + J̇_in q̇ = 0 (sliding), q̈_k = 0 (held), solved through its Schur complement.

        Returns:
            (q̈ (7), F (6), a_A, a_B (the contact points' tangential accelerations, 2 each)).
        """
        X, a0, W = op
        cols = []
        eqs = []
        for i in (0, 1):
            base = 3 * i
            if kinds[i] == _FOOT_STUCK:
                for r in range(3):
                    e = np.zeros(6)
                    e[base + r] = 1.0
                    cols.append(e)
                    eqs.append(base + r)
            else:
                d = dirs[i]
                e = np.zeros(6)
                e[base : base + 3] = (-mu * d[0], -mu * d[1], 1.0)
                cols.append(e)
                eqs.append(base + 2)
        B = np.array(cols).T
        try:
            z = np.linalg.solve((W @ B)[eqs], -a0[eqs])
        except np.linalg.LinAlgError as err:
            raise DynamicsError(str(err)) from err
        F = B @ z
        a = a0 + W @ F
        qdd = X[:, 0] + X[:, 1:] @ F
        if not (np.all(np.isfinite(qdd)) and np.all(np.isfinite(F))):
            raise DynamicsError("non-finite accelerations")
        qdd[2] = 0.0  # φ̈ = 0 on both normal rows (held to the last bit)
        qdd[6] = 0.0
        return qdd, F, a[0:2], a[3:5]

    def _dss_directions(self, y, fs, parts) -> tuple:
        """The friction directions (d_A, d_B) of the ds_slide state ``fs`` at y (cached).

        A stuck foot: None. A one-foot slide: σ_i i1. Fast: v_i / |v_i| (s0_i where v_i = 0).
        Slow with the other foot fast or on a line: the consistent direction nearest s0_i (the
        root of a_i(d) × d nearest in angle, `_dss_slow_one`); both slow: the pair of
        consistent directions reached from (s0_A, s0_B) (`_dss_slow_pair`).
        """
        key = ("dss", fs, y.tobytes())
        hit = self._directions.get(key)
        if hit is not None:
            return hit
        q, qd, _, _, Js, _, _, op = parts
        i1 = (math.cos(q[3]), math.sin(q[3]))
        dirs = [None, None]
        slow = []
        for i in (0, 1):
            kind = fs[3 * i]
            s0 = (float(fs[3 * i + 1]), float(fs[3 * i + 2]))
            if kind == _FOOT_LINE:
                dirs[i] = (s0[0] * i1[0], s0[0] * i1[1])
            elif kind == _FOOT_FAST:
                v = Js[i][:2] @ qd
                n = math.hypot(float(v[0]), float(v[1]))
                dirs[i] = (float(v[0]) / n, float(v[1]) / n) if n > 0.0 else s0
            elif kind == _FOOT_SLOW:
                dirs[i] = s0
                slow.append(i)
        kinds = (fs[0], fs[3])
        if len(slow) == 1:
            i = slow[0]
            dirs[i] = self._dss_slow_one(op, kinds, dirs, i)
        elif len(slow) == 2:
            dirs = list(self._dss_slow_pair(op, kinds, dirs))
        out = tuple(dirs)
        if len(self._directions) >= _CACHE_SIZE:
            self._directions.pop(next(iter(self._directions)))
        self._directions[key] = out
        return out

    def _dss_slow_one(self, op, kinds, dirs, i) -> tuple:
        """Foot i's slow direction with the other foot's fixed: the single-slide rule.

        c(θ) = a_i(d(θ)) × d(θ), d(θ) = (cos θ, sin θ); θ0 that of s0_i = ``dirs[i]``; the
        brackets of 2° out from θ0, above then below, the first sign change solved by `brentq`
        to full precision; s0_i where none changes sign. A failed solve (Painlevé) reads 0.
        """
        mu = self.mu
        trial = list(dirs)

        def cross(th):
            d = (math.cos(th), math.sin(th))
            trial[i] = d
            try:
                a = self._dss_accel(op, kinds, trial, mu)[2 + i]
            except DynamicsError:
                return 0.0
            return float(a[0]) * d[1] - float(a[1]) * d[0]

        s0 = dirs[i]
        root = _nearest_root(cross, math.atan2(float(s0[1]), float(s0[0])))
        if root is None:
            return (float(s0[0]), float(s0[1]))
        return (math.cos(root), math.sin(root))

    def _dss_slow_pair(self, op, kinds, dirs) -> tuple:
        """Both feet slow: the directions (d_A, d_B) with a_A × d_A = 0 and a_B × d_B = 0.

        Newton's method on the angles (θ_A, θ_B) from those of the references s0 = ``dirs``
        (central-difference Jacobian, step `_PAIR_STEP`), to a residual of a few ulps of the
        accelerations (at least g: a slide that starts on the cone's edge has the references
        as a root with accelerations near zero, which must count as converged). Where it does
        not converge, Newton from the points of a coarse grid
        (`_PAIR_GRID` angles each) in the order of their largest angle from (θ_A0, θ_B0), the
        first that converges; the references themselves where none does.
        """
        mu = self.mu

        def resid(th):
            d = [(math.cos(th[0]), math.sin(th[0])), (math.cos(th[1]), math.sin(th[1]))]
            _, _, aa, ab = self._dss_accel(op, kinds, d, mu)
            ca = float(aa[0]) * d[0][1] - float(aa[1]) * d[0][0]
            cb = float(ab[0]) * d[1][1] - float(ab[1]) * d[1][0]
            na, nb = math.hypot(*aa), math.hypot(*ab)
            big = max(na, nb)
            scale = max(big, self.params.g)
            # degenerate: one foot is held on its cone's edge (its acceleration vanishes
            # against the other's), not sliding; such a root does not count
            degenerate = big > _DEGENERATE * self.params.g and min(na, nb) <= _DEGENERATE * big
            return np.array([ca, cb]), scale, degenerate

        def newton(th):
            th = np.array(th, dtype=float)
            try:
                for _ in range(_PAIR_NEWTON):
                    F, scale, deg = resid(th)
                    if np.max(np.abs(F)) <= 64.0 * _EPS * scale:
                        return None if deg else th
                    Jm = np.empty((2, 2))
                    for c in (0, 1):
                        e = np.zeros(2)
                        e[c] = _PAIR_STEP
                        Jm[:, c] = (resid(th + e)[0] - resid(th - e)[0]) / (2.0 * _PAIR_STEP)
                    step = np.linalg.solve(Jm, -F)
                    if not np.all(np.isfinite(step)):
                        return None
                    n = float(np.max(np.abs(step)))
                    if n > 0.5:  # keep each step within about 30°
                        step *= 0.5 / n
                    th = th + step
                    if n <= 1e-14:
                        F, scale, deg = resid(th)
                        return th if np.max(np.abs(F)) <= 1e-9 * scale and not deg else None
            except (DynamicsError, np.linalg.LinAlgError):
                return None
            return None

        th0 = (math.atan2(dirs[0][1], dirs[0][0]), math.atan2(dirs[1][1], dirs[1][0]))
        th = newton(th0)
        if th is None:
            step = 2.0 * math.pi / _PAIR_GRID
            grid = [
                (th0[0] + i * step, th0[1] + j * step)
                for i in range(-_PAIR_GRID // 2, _PAIR_GRID // 2)
                for j in range(-_PAIR_GRID // 2, _PAIR_GRID // 2)
                if (i, j) != (0, 0)
            ]
            grid.sort(key=lambda p: max(abs(p[0] - th0[0]), abs(p[1] - th0[1])))
            for p in grid:
                th = newton(p)
                if th is not None:
                    break
        if th is None:
            return tuple(dirs)
        return ((math.cos(th[0]), math.sin(th[0])), (math.cos(th[1]), math.sin(th[1])))

    def _solve_dss(self, y, fs):
        """`_solve` of ds_slide in the state ``fs`` (nine entries): (q, q̇, q̈, F (6), τ (3)).

        F holds both feet's forces on the robot (platform frame: F_A, then F_B); τ the holding
        torques of the stuck slots θ1, θ2, ψ (0 where slipping).
        """
        slots = fs[6:9]
        try:
            parts = self._dss_parts(y, slots)
        except (ValueError, ZeroDivisionError) as err:
            raise DynamicsError(str(err)) from err
        q, qd, M, f, Js, jds, held, op = parts
        dirs = self._dss_directions(y, fs, parts)
        qdd, forces, aa, ab = self._dss_accel(op, (fs[0], fs[3]), dirs, self.mu)
        tau = np.zeros(_N_SLOTS)
        if held:  # the holding torques: the residual of the held coordinates' rows
            r = M @ qdd - f - Js[0].T @ forces[:3] - Js[1].T @ forces[3:]
            for k, j in enumerate(_DS_SLOTS):
                if j in held:
                    tau[k] = float(r[j])
        v = (Js[0][:2] @ qd, Js[1][:2] @ qd)
        detail = {"forces": forces, "tau": tau, "qdd": qdd, "v": v, "a": (aa, ab), "d": dirs}
        self._keep(("detail", fs, y.tobytes()), detail)
        return (q, qd, qdd, forces, tau)

    def dss_detail(self, y, fs=None) -> dict:
        """What the ds_slide state ``fs`` (as in `kkt`) gives at y, for guards and checks.

        Keys: ``forces`` (6), ``tau`` (3), ``qdd`` (7), ``v`` (the feet's slips, 2 each),
        ``a`` (their tangential accelerations), ``d`` (the friction directions; None stuck),
        ``fs`` (the state used).
        """
        fs = self._law(y, _DSS, fs)
        key = ("detail", fs, y.tobytes())
        hit = self._cache.get(key)
        if hit is None:
            self._cache.pop((_DSS, fs, y.tobytes()), None)  # solve afresh: it keeps the detail
            self._solve(y, _DSS, fs)
            hit = self._cache[key]
        return {**hit, "fs": fs}

    def dss_guard(self, y, k: int, fs=None) -> float:
        """Guard k of ds_slide (an event where it falls from > 0 to <= 0).

        0: λ_B (foot B lifts: the robot stands on A), 1: λ_A (-> B); 2, 3: the pitch margins
        of legs A and B (fall). 4, 5 (foot A, B): stuck, its cone margin μ λ_i − |F_i| (it
        slides too); on a line (one-foot slide), its slip σ_i i1 · v_i (it sticks); fast,
        v_i · s0_i (the slip turned 90° from s0: re-aim); slow, v_i · d_i (it sticks). 6 (G_CONE
        is 7: foot B) foot A's phase speed: fast |v_A| − SLOW_HYSTERESIS v_s (-> slow), slow
        v_s − |v_A| (-> fast), +1 else; 7 the same of foot B. 8 +1. 9..11: the Coulomb slots
        θ1, θ2, ψ (σ_k v_k slipping, c_k − |τ_k| stuck; +1 with the regularised law).
        """
        pr = self.params
        if k in (2, 3):
            return pr.pitch_limit - abs(float(y[k - 2]))
        if k == _G_TIP:
            return 1.0
        fs = self._law(y, _DSS, fs)
        if k >= _G_SLOT:
            kk = k - _G_SLOT
            c = self.ds_slot_coef[kk]
            if not (self.coulomb and c > 0.0):
                return 1.0
            sk = fs[6 + kk]
            if sk != 0.0:
                return sk * float(y[(4, 5, 7)[kk]])
            return c - abs(float(self._solve(y, _DSS, fs)[4][kk]))
        det = self.dss_detail(y, fs)
        F = det["forces"]
        if k == 0:
            return float(F[5])
        if k == 1:
            return float(F[2])
        i = (k - 4) % 2
        kind = fs[3 * i]
        v = det["v"][i]
        vx, vy = float(v[0]), float(v[1])
        if k in (4, 5):
            if kind == _FOOT_STUCK:
                ft = math.hypot(float(F[3 * i]), float(F[3 * i + 1]))
                return self.mu * float(F[3 * i + 2]) - ft
            if kind == _FOOT_LINE:
                psi = float(y[3])
                return fs[3 * i + 1] * (vx * math.cos(psi) + vy * math.sin(psi))
            if kind == _FOOT_FAST:
                return vx * fs[3 * i + 1] + vy * fs[3 * i + 2]
            d = det["d"][i]
            return vx * d[0] + vy * d[1]
        speed = math.hypot(vx, vy)
        if kind == _FOOT_FAST:
            return speed - self.v_down
        if kind == _FOOT_SLOW:
            return self.v_slow - speed
        return 1.0

    def dss_state(self, y, feet=None) -> tuple:
        """The state (nine entries) of a ds_slide at y: the feet's six, then the slots' σ.

        ``feet`` = (kind_A, s_A, kind_B, s_B) flattened (six; s a 2-vector: σ_i and 0 on a
        line, s0_i sliding fast or slow, zeros stuck), or None: from the slips, each foot
        sliding where |v_i| > SLIP_STOP (both: fast above v_s, else slow, s0_i = v_i / |v_i|;
        one: on a line with σ_i = sgn(i1 · v_i), the other stuck), from rest by the start rule
        (`dss_start`). The slots from the velocities (`dss_slot_signs`) and then the release
        rule (`dss_release`).
        """
        key = ("dss", None if feet is None else tuple(feet), y.tobytes(), self._b_key)
        hit = self._states.get(key)
        if hit is not None:
            return hit
        slots = self.dss_slot_signs(y)
        if feet is None:
            out = self._dss_state_from_slips(y, slots)
        else:
            out = self.dss_release(y, tuple(feet), slots)
        if len(self._states) >= _CACHE_SIZE:
            self._states.pop(next(iter(self._states)))
        self._states[key] = out
        return out

    def _dss_state_from_slips(self, y, slots) -> tuple:
        """`dss_state` with no feet's state given."""
        q = self.coordinates(y, _DSS)
        qd = self.velocities(y, _DSS, q)
        Ja, Jb, i1, _ = self.ds_rows(q)
        vs = [Ja[:2] @ qd, Jb[:2] @ qd]
        sp = [math.hypot(float(v[0]), float(v[1])) for v in vs]
        moving = [s > core.SLIP_STOP for s in sp]
        if all(moving):
            feet = []
            for v, s in zip(vs, sp, strict=True):
                kind = _FOOT_FAST if s > self.v_slow else _FOOT_SLOW
                feet += [kind, float(v[0]) / s, float(v[1]) / s]
            return self.dss_release(y, tuple(feet), slots)
        if any(moving):
            i = 0 if moving[0] else 1
            along = float(i1[:2] @ vs[i])
            feet = [_FOOT_STUCK, 0.0, 0.0, _FOOT_STUCK, 0.0, 0.0]
            feet[3 * i : 3 * i + 3] = [_FOOT_LINE, 1.0 if along > 0.0 else -1.0, 0.0]
            return self.dss_release(y, tuple(feet), slots)
        y_ds = np.array(y, dtype=float)
        y_ds[10:] = 0.0
        return self.dss_start(y, self.ds_cone(y_ds, self.friction_state(y_ds, _DS)))

    def dss_release(self, y, feet, slots) -> tuple:
        """The release rule of ds_slide's Coulomb slots under the feet's state ``feet``.

        While a stuck slot (σ_k = 0, c_k > 0) has |τ_k| > c_k, the one with the largest
        |τ_k| / c_k slips with −sgn(τ_k) and the state is solved again; at most 4 times.
        """
        slots = [float(v) for v in slots]
        coef = self.ds_slot_coef
        for _ in range(_N_SLOTS + 1):
            st = tuple(feet) + tuple(slots)
            if not self.coulomb:
                return st
            stuck = [k for k in range(_N_SLOTS) if slots[k] == 0.0 and coef[k] > 0.0]
            if not stuck:
                return st
            tau = self._solve(y, _DSS, st)[4]
            worst = _worst_slot(tau, stuck, coef)
            if worst < 0:
                return st
            slots[worst] = -1.0 if tau[worst] > 0.0 else 1.0
        return tuple(feet) + tuple(slots)

    def dss_consistent(self, y, fs) -> bool:
        """Whether the ds_slide state ``fs`` is consistent at y (the start rule's test).

        λ_A, λ_B > 0; a foot on a line slips the way it accelerates (σ_i i1 · a_i > 0) with
        the stuck foot inside its cone; both sliding: a_i · d_i > 0 for both.
        """
        try:
            det = self.dss_detail(y, fs)
        except DynamicsError:
            return False
        F = det["forces"]
        if not (F[2] > 0.0 and F[5] > 0.0):
            return False
        psi = float(y[3])
        i1 = (math.cos(psi), math.sin(psi))
        for i in (0, 1):
            kind = fs[3 * i]
            a = det["a"][i]
            if kind == _FOOT_STUCK:
                if math.hypot(float(F[3 * i]), float(F[3 * i + 1])) > self.mu * float(F[3 * i + 2]):
                    return False
            elif kind == _FOOT_LINE:
                if not fs[3 * i + 1] * (float(a[0]) * i1[0] + float(a[1]) * i1[1]) > 0.0:
                    return False
            else:
                d = det["d"][i]
                if not float(a[0]) * d[0] + float(a[1]) * d[1] > 0.0:
                    return False
        return True

    def dss_start(self, y, cone) -> tuple:
        """The start rule of ds_slide from rest at y (a ds_slide state): its state (nine).

        ``cone`` = `ds_cone` of the ds state (its needed forces F_A, F_B at the split of the
        largest margin). 1. Each foot whose longitudinal force alone leaves its cone (μ λ_i <
        |F_ix|, F_ix = i1 · F_i), the more negative μ λ_i − |F_ix| first: the one-foot slide of
        that foot with σ_i = −sgn(F_ix), if consistent (`dss_consistent`). 2. Otherwise both
        slide slow with s0_i = −F_i / |F_i| (directions by the both-slow rule), if consistent.
        3. Coulomb slots (from the velocities): while one cannot hold, the release rule frees
        the worst and 1–2 are redone (at most 4 times). Where nothing is consistent the first
        candidate tried is kept.
        """
        _, _, _, lam_a, lam_b, FA, FB = cone
        psi = float(y[3])
        i1 = np.array([math.cos(psi), math.sin(psi)])
        lams = (lam_a, lam_b)
        Fs = (np.asarray(FA, dtype=float), np.asarray(FB, dtype=float))
        slots = list(self.dss_slot_signs(y))
        coef = self.ds_slot_coef

        def candidates():
            out = []
            line = []
            for i in (0, 1):
                fx = float(i1 @ Fs[i])
                m = self.mu * lams[i] - abs(fx)
                if m < 0.0:
                    line.append((m, i, -1.0 if fx > 0.0 else 1.0))
            for _, i, sigma in sorted(line):
                feet = [_FOOT_STUCK, 0.0, 0.0, _FOOT_STUCK, 0.0, 0.0]
                feet[3 * i : 3 * i + 3] = [_FOOT_LINE, sigma, 0.0]
                out.append(tuple(feet))
            feet = []
            for i in (0, 1):
                n = math.hypot(float(Fs[i][0]), float(Fs[i][1]))
                s0 = (-Fs[i] / n) if n > 0.0 else i1
                feet += [_FOOT_SLOW, float(s0[0]), float(s0[1])]
            out.append(tuple(feet))
            return out

        st = None
        for _ in range(_N_SLOTS + 1):
            cands = candidates()
            st = cands[0] + tuple(slots)
            for feet in cands:
                if self.dss_consistent(y, feet + tuple(slots)):
                    st = feet + tuple(slots)
                    break
            if not self.coulomb:
                return st[:6] + (1.0, 1.0, 1.0)
            stuck = [k for k in range(_N_SLOTS) if slots[k] == 0.0 and coef[k] > 0.0]
            if not stuck:
                return st
            try:
                tau = self._solve(y, _DSS, st)[4]
            except DynamicsError:
                return st
            worst = _worst_slot(tau, stuck, coef)
            if worst < 0:
                return st
            slots[worst] = -1.0 if tau[worst] > 0.0 else 1.0
        return st

    def dss_foot_stick(self, y, foot: int) -> None:
        """The plastic impact that stops foot ``foot``'s slip in ds_slide, in place.

        Rows R: both normal rows and the stopping foot's tangential rows; q̇⁺ = q̇⁻ − M⁻¹ Rᵀ
        (R M⁻¹ Rᵀ)⁻¹ R q̇⁻ (frictionless otherwise). y stays a ds_slide state.
        """
        q = self.coordinates(y, _DSS)
        qd = self.velocities(y, _DSS, q)
        M = np.empty((7, 7))
        _MASS_MATRIX(q, self.p, M)
        Ja, Jb, _, _ = self.ds_rows(q)
        R = np.vstack([Ja[2], Jb[2], (Ja, Jb)[foot][:2]])
        try:
            X = np.linalg.solve(M, R.T)
            qdp = qd - X @ np.linalg.solve(R @ X, R @ qd)
        except np.linalg.LinAlgError as err:
            raise DynamicsError(str(err)) from err
        if not np.all(np.isfinite(qdp)):
            raise DynamicsError("non-finite impact map")
        y[4], y[5], y[7] = qdp[0], qdp[1], qdp[3]
        y[11], y[12] = qdp[4], qdp[5]

    def friction_power(self, y, mode: int, fs=None) -> float:
        """The power (W) of the ground's friction on the robot in ds_slide (0 elsewhere).

        Σ_i F_i,t · v_i over both feet (a sliding foot's −μ λ_i d_i · v_i; a stuck foot's is
        zero but for roundoff) plus the rolling friction of the slots: −c_k σ_k v_k slipping
        (Coulomb; stuck slots do no work) or −c_k tanh(v_k / ε) v_k.
        """
        if mode != _DSS:
            return 0.0
        det = self.dss_detail(y, fs)
        F = det["forces"]
        p = 0.0
        for i in (0, 1):
            v = det["v"][i]
            p += float(F[3 * i]) * float(v[0]) + float(F[3 * i + 1]) * float(v[1])
        fs = det["fs"]
        for k, j in enumerate((4, 5, 7)):
            c, v = self.ds_slot_coef[k], float(y[j])
            if self.coulomb:
                p -= c * fs[6 + k] * v if c > 0.0 else 0.0
            else:
                p -= c * math.tanh(v / self.params.friction_eps) * v
        return p

    def energy(self, y, mode: int) -> float:
        """Total mechanical energy T + V (J)."""
        q = self.coordinates(y, mode)
        qd = self.velocities(y, mode, q).tolist()
        return _KINETIC(q, qd, self.p) + _POTENTIAL(q, self.p, self.beta)


# ---------------------------------------------------------------------------------- driver
class _Integrator:
    """Hybrid integration with `solve_ivp`, one field command per `advance` call.

    With ideal coils (``coil_cutoff_hz = inf``) the field is the command, constant within a
    call. With a cut-off the coils' field c (the coils' axes, N·m) is three more states of
    the integration, τ ċ = c_cmd − c, carried from call to call (`coil`), and every
    evaluation takes the platform-frame field S c of its own time (`_use_coil`); a fourth
    state integrates the field's work (`work`).
    """

    def __init__(
        self,
        model: ReferenceModel,
        rtol,
        atol,
        method,
        max_step,
        first_step,
        ds_speed,
        ds_interval,
        record,
        max_events=math.inf,
        max_flight=_OPT_DEFAULTS["max_flight"],
    ):
        self.model = model
        self.max_events = max_events
        self.max_flight = max_flight
        self.rtol = rtol
        self.atol = np.full(_N_Y, atol)
        self.atol[8:] *= 1e-3  # X, Y, Z are in metres, Ẋ, Ẏ, Ż in m/s
        self.method = method
        self.max_step = max_step
        self.first_step = first_step
        self.ds_speed = ds_speed
        self.ds_interval = ds_interval
        self.record = record
        #: `core.STOP_*` bits: the non-terminal events that end an `advance` call
        self.stop_mask = core.STOP_DEFAULT
        self.t_last_impact = -math.inf
        self.t_lift = -math.inf  # time of the last lift-off (the flight's start)
        self.steps = 0
        self.nfev = 0
        self.rec_t: list = []
        self.rec_y: list = []
        self.rec_m: list = []
        self.y_pre = np.full(_N_Y, np.nan)
        self.impulse = None  # the multipliers Λ of the last impact map (3 or 5)
        self.impulse_total = np.full(3, np.nan)  # their sum (3, platform frame)
        self.mode_pre = -1
        self.fs = (1.0, 1.0, 1.0)  # Coulomb friction state within one `advance` call
        #: the state (s0_x, s0_y, phase) of a slide carried into the next `advance` call (a
        #: finite μ; s0 = (0, 0): none, the start rule sets it). Sliding, ``fs`` is this state.
        self.slip = (0.0, 0.0, 0.0)
        #: the time of the last stick of a sliding foot (s; −inf: none) and how many sticks in
        #: a row came within STICK_CHATTER of the one before (carried across calls)
        self.t_stick = -math.inf
        self.sticks = 0
        self.friction_events = 0
        pr = model.params
        fc = pr.coil_cutoff_hz
        #: the coils' time constant τ = 1 / (2π f_c) (s); 0 for ideal coils
        self.tau = 0.0 if fc == math.inf else 1.0 / (2.0 * math.pi * fc)
        self.lag = self.tau > 0.0
        #: the coils' field now (3, the coils' axes, N·m); zero: coils off
        self.coil = np.zeros(3)
        self.c_cmd = np.zeros(3)  # the command k_m P_m j_m in the coils' axes (N·m)
        #: the field's work on the robot since the start (J), integrated under lagging coils
        self.work = 0.0 if self.lag else math.nan
        self._c_now = self.coil.copy()  # the coils' field of the model's field vector
        self._S = None  # the rotation from the coils' axes into the platform frame (lab coils)
        if pr.field_frame == "space":
            self._S = np.empty((3, 3))
            _SPACE_TO_PLATFORM(model.beta, self._S)
        # the coils' states are the dimensionless field P j times k_m: atol per unit of P
        self.atol_coil = np.full(3, atol * pr.k_m)
        # the work state in J: atol times a work scale m g L (the potential energy per radian)
        self.atol_work = atol * pr.m_total * pr.g * pr.L

    # ------------------------------------------------------------------ the coils
    def command(self, P_m: float, phi_m: float, psi_m: float) -> None:
        """Take the field command of the next `advance` call.

        Ideal coils: the model's field is the command at once (`ReferenceModel.set_field`)
        and `coil` is k_m P_m j_m. Lagging coils: the command is the coils' target c_cmd,
        and the model's field stays that of the coils' field now.
        """
        cm = math.cos(phi_m)
        k = self.model.params.k_m * P_m
        c = k * np.array([-cm * math.sin(psi_m), cm * math.cos(psi_m), math.sin(phi_m)])
        self.c_cmd = c
        if not self.lag:
            self.model.set_field(P_m, phi_m, psi_m)
            self.coil = c.copy()
            return
        self._use_coil(self.coil)

    def _use_coil(self, c) -> None:
        """Set the model's field vector to that of the coils' field c (3, their axes)."""
        c = np.array(c[:3], dtype=float)
        self._c_now = c
        self.model.set_field_vector(c if self._S is None else self._S @ c)

    def _coil_rate(self, c) -> np.ndarray:
        """ċ = (c_cmd − c) / τ of the coils' field c (N·m/s)."""
        return (self.c_cmd - c) / self.tau

    def _commit(self, z, n: int) -> None:
        """Take the coils' field and the work increment from the integrated vector z.

        z holds the contact state's n components, then c (3) and the work since the start of
        its integration (1); the model's field is set to that of c.
        """
        self.coil = np.array(z[n : n + 3], dtype=float)
        self.work += float(z[n + 3])
        self._use_coil(self.coil)

    def _lag_expander(self, idx):
        """`_expander` of the integrated vector under lagging coils: z = (y[idx], c, W).

        The full state it returns comes with the model's field set to that of z's coils'
        field, so that whatever is evaluated at it sees the field of its time.
        """
        base = self._expander(idx)
        n = idx.size

        def expand(z):
            self._use_coil(z[n : n + 3])
            return base(z[:n])

        return expand

    def _coil_ivp(self, t, t_stop, **kwargs):
        """`solve_ivp` of the coils' field alone from `coil` at t toward t_stop."""
        return solve_ivp(
            lambda s, c: self._coil_rate(c),
            (t, t_stop),
            self.coil.copy(),
            method=self.method,
            rtol=self.rtol,
            atol=self.atol_coil,
            **kwargs,
        )

    def _coast(self, t, t_stop) -> None:
        """Integrate the coils' field alone from t to t_stop (no events); into `coil`."""
        if not t_stop > t:
            return
        sol = self._coil_ivp(t, t_stop)
        self.coil = sol.y[:, -1].copy()
        self._use_coil(self.coil)

    def _store(self, t, y, mode):
        if self.record:
            y = np.array(y, dtype=float)
            if mode == _DS:
                y[7] = self.model.yaw_rate(y)
            self.rec_t.append(float(t))
            self.rec_y.append(y)
            self.rec_m.append(mode)

    def stops(self, ev) -> bool:
        """Whether the non-terminal event ``ev`` ends an `advance` call (`stop_mask`)."""
        m = self.stop_mask
        return bool(
            (ev == core.EV_IMPACT and m & core.STOP_IMPACT)
            or (ev in (core.EV_DS_ENTER, core.EV_DS_EXIT) and m & core.STOP_DS)
            or (ev == core.EV_EDGE and m & core.STOP_EDGE)
            or (ev == core.EV_FRICTION and m & core.STOP_FRICTION)
            or (ev in _FLIGHT_EVENTS and m & core.STOP_FLIGHT)
        )

    @staticmethod
    def _expander(idx):
        """The map from the integrated components (``idx`` of y) to the full state (14)."""
        n = idx.size
        if n == _N_Y:
            return lambda z: z
        if np.array_equal(idx, np.arange(n)):

            def expand(z):
                y = np.zeros(_N_Y)
                y[:n] = z
                return y

            return expand

        def expand(z):
            y = np.zeros(_N_Y)
            y[idx] = z
            return y

        return expand

    def _events(self, mode, fs, t0, g0, expand, watches=True):
        """The terminal guards (`_N_ALL`), then the watches of `_watches` (non-terminal).

        ``g0`` are the guards at the start t0. One that is exactly 0 there (the state was
        just put on it by a switch) reads +1 at t0: it counts as crossed only where it ends a
        step below 0 and its root is sought after t0 (solve_ivp's root finder would otherwise
        return t0 itself, even where the guard rose and came back within the first step).
        The functions take the integrated components (``expand`` gives the full state).
        ``watches=False`` leaves the watches out.
        """
        model = self.model
        events = []
        for k in range(_N_ALL):

            def ev(t, z, k=k, on=g0[k] == 0.0):
                if on and t == t0:
                    return 1.0
                return model.guard(expand(z), mode, k, fs)

            ev.terminal = True
            ev.direction = -1.0
            events.append(ev)
        for _, fun, direction in self._watches(mode, fs) if watches else ():

            def watch(t, z, fun=fun):
                return fun(t, expand(z))

            watch.terminal = False
            watch.direction = direction
            events.append(watch)
        return events

    def _watches(self, mode, fs):
        """Functions whose zeros are the local minima of the guards that move with the state.

        solve_ivp compares a guard's signs at the ends of its steps, so a guard that falls
        below 0 and comes back within one step is not seen. The minima of these guards are
        the zeros of their rates, which are state components (or, for a slipping friction
        slot, its acceleration): φ̇ for the roll guards (±φ, α ∓ φ; ±φ − α, φ_o ∓ φ;
        ±φ − φ_o, π/2 ∓ φ), the stance pitch rate for the pitch margins, fs·v̇ for a slipping
        slot. The normal force and the tipping margin on an outer edge (guards 3 and 8) are
        not watched in rolling states: their events are the step-end sign changes. In flight the
        gaps' rates (`ReferenceModel.gap_rate`), θ̇1, θ̇2 and φ̇; sliding, those of the
        rolling geometry and the rates of λ and of the re-stick margin along the flow (a
        central difference; with a finite μ guard 4 is the slip along the friction direction,
        v_t · d slow and v_t · s0 fast). With a finite μ the speed guard of the slide's phase
        is watched too, through a smooth function with the same minima, since |v_t| has a
        kink at v_t = 0 (the central difference there reads the wrong sign): fast, |v_t|²
        (guard 5 = |v_t| − SLOW_HYSTERESIS · slow_slip_speed rises with |v_t|), slow,
        −|v_t|² (guard 6 = slow_slip_speed − |v_t| falls with |v_t|). In single and
        double support with Coulomb friction, fs·v̇ of each slipping slot (v̇ = θ̈1, θ̈2 or ψ̈
        in ds); likewise σ_k q̈_k of each slipping Coulomb slot of a slide (guard
        `_G_SLOT` + k). Each watch is (guard index, function of the full state, direction of
        the zero crossing at a minimum); `_missed` reads them after the integration.
        """
        model = self.model
        out = []
        if mode == _DSS:
            return self._dss_watches(fs)
        if mode == _FLIGHT:
            for foot in (0, 1):
                out.append((foot, lambda t, y, f=foot: model.gap_rate(y, f), 1.0))
            for k, j in ((2, 4), (3, 5), (4, 6)):  # pitch margins and the roll fall (π/2 − |φ|)
                out.append((k, lambda t, y, j=j: y[j], 0.0))
            return out
        if mode == _DS:
            for k, j in ((2, 4), (3, 5)):  # pitch margins of legs A and B: extrema of θ
                out.append((k, lambda t, y, j=j: y[j], 0.0))
        else:
            geo = geometry(mode)
            sign = 1.0 if geo in _STANCE_A else -1.0
            # g0 rises with sign·φ in every single-support state, g1 falls with it
            out.append((0, lambda t, y, s=sign: s * y[6], 1.0))
            out.append((1, lambda t, y, s=sign: s * y[6], -1.0))
            j = 4 if geo in _STANCE_A else 5
            out.append((2, lambda t, y, j=j: y[j], 0.0))
        if mode >= _SLIDE:
            # λ and guard 4 (the re-stick margin, or the slip along the friction direction)
            funs = [(k, lambda y, k=k: model.guard(y, mode, k, fs)) for k in (3, 4)]
            if model.cone:  # the slip's speed: guard 5 fast (rises with it), 6 slow (falls)
                sign = 1.0 if fs[2] == 0.0 else -1.0

                def speed(y, sign=sign):
                    vx, vy = (float(v) for v in model.slip_velocity(y, mode))
                    return sign * (vx * vx + vy * vy)

                funs.append((5 if fs[2] == 0.0 else 6, speed))
            for k, fun in funs:

                def rate(t, y, fun=fun):
                    d = _RATE_STEP * model.derivative(y, mode, fs)
                    if self.lag:  # the field moves along the flow too
                        return self._lag_rate(y, d, fun)
                    return (fun(y + d) - fun(y - d)) / (2.0 * _RATE_STEP)

                out.append((k, rate, 1.0))
            if model.slide_slots:  # the slide's slipping Coulomb slots: σ_k q̈_k
                geo = geometry(mode)
                for k in range(_N_SLOTS):
                    j = 4 + slot_index(geo, k)
                    if fs[3 + k] != 0.0 and model.slot_coef[k] > 0.0:

                        def slot_watch(t, y, k=k, j=j):
                            return fs[3 + k] * model.derivative(y, mode, fs)[j]

                        out.append((_G_SLOT + k, slot_watch, 1.0))
            return out
        coef = model.coef(mode)
        for k in range(_N_SLOTS):
            j = 4 + slot_index(mode, k)
            if model.coulomb and fs[k] != 0.0 and coef[k] > 0.0:

                def watch(t, y, k=k, j=j):
                    # d/dt of the slip guard fs·v: rises through 0 where the guard is smallest
                    return fs[k] * model.derivative(y, mode, fs)[j]

                out.append((4 + k, watch, 1.0))
        return out

    def _dss_watches(self, fs):
        """The watches of ds_slide (as `_watches`).

        θ̇1, θ̇2 for the pitch margins, the rates along the flow (central differences) of λ_B,
        λ_A and the feet's guards 4, 5, the phase speed of a sliding foot through ±|v_i|²
        (fast +, slow −) and σ_k v̇_k of each slipping slot.
        """
        model = self.model
        mode = _DSS
        out = [(2, lambda t, y: y[4], 0.0), (3, lambda t, y: y[5], 0.0)]
        funs = [(k, lambda y, k=k: model.guard(y, mode, k, fs)) for k in (0, 1, 4, 5)]
        for i in (0, 1):
            kind = fs[3 * i]
            if kind in (_FOOT_FAST, _FOOT_SLOW):
                sign = 1.0 if kind == _FOOT_FAST else -1.0

                def speed(y, i=i, sign=sign):
                    v = model.dss_detail(y, fs)["v"][i]
                    return sign * float(v[0] * v[0] + v[1] * v[1])

                funs.append((6 + i, speed))
        for k, fun in funs:

            def rate(t, y, fun=fun):
                d = _RATE_STEP * model.derivative(y, mode, fs)
                if self.lag:
                    return self._lag_rate(y, d, fun)
                return (fun(y + d) - fun(y - d)) / (2.0 * _RATE_STEP)

            out.append((k, rate, 1.0))
        if model.coulomb:
            for k, j in enumerate((4, 5, 7)):
                if fs[6 + k] != 0.0 and model.ds_slot_coef[k] > 0.0:

                    def slot_watch(t, y, k=k, j=j):
                        return fs[6 + k] * model.derivative(y, mode, fs)[j]

                    out.append((_G_SLOT + k, slot_watch, 1.0))
        return out

    def _lag_rate(self, y, d, fun) -> float:
        """The central difference of ``fun`` along the flow (step d of y) under lagging coils.

        ``fun`` is a function of the full state. The coils' field of the model's field vector
        moves with the state, by ±_RATE_STEP ċ; the model's field is left as it was.
        """
        c = self._c_now
        dc = _RATE_STEP * self._coil_rate(c)
        self._use_coil(c + dc)
        g_hi = fun(y + d)
        self._use_coil(c - dc)
        g_lo = fun(y - d)
        self._use_coil(c)
        return (g_hi - g_lo) / (2.0 * _RATE_STEP)

    def _missed(self, sol, mode, fs, expand):
        """A guard that reached zero inside a step and turned back before the step's end.

        Each watch zero is a local minimum of its guard; one at which the guard is <= 0,
        after a step start where it was > 0, brackets a crossing that the step-end signs did
        not show; the root is found on the step's dense output. Returns (t, guard index) of
        the earliest, or None.
        """
        best = None
        watches = self._watches(mode, fs)
        for w, (k, _, _) in enumerate(watches):
            te = sol.t_events[_N_ALL + w]
            for tm, ym in zip(te, sol.y_events[_N_ALL + w], strict=True):
                if best is not None and tm >= best[0]:
                    break
                if self.model.guard(expand(ym), mode, k, fs) > 0.0:
                    continue
                i = int(np.searchsorted(sol.t, tm, side="left"))
                if i == 0:
                    continue
                t_lo = float(sol.t[i - 1])
                if not self.model.guard(expand(sol.y[:, i - 1]), mode, k, fs) > 0.0:
                    continue

                def g(t, k=k):
                    return self.model.guard(expand(sol.sol(t)), mode, k, fs)

                root = brentq(g, t_lo, float(tm), xtol=4 * _EPS, rtol=4 * _EPS)
                if best is None or root < best[0]:
                    best = (root, k)
                break
        return best

    def _violated(self, g, mode):
        """The guard already past its event at the start of a segment, or −1.

        A segment starts with a new field, or just after a switch. In double support: a foot
        whose roll acceleration points out (g0 or g1 <= 0, the more negative first) or a pitch
        margin below 0; elsewhere any guard below 0 (a normal force below 0: the foot lifts;
        a gap below 0 in flight: it touches down). The slip guards 4..6 of a slide with a
        finite μ (m/s) count only below −SLIP_STOP: the slip along the friction direction
        starts at 0 from rest, at |v_t| after a re-aim or a turn to fast and near it after a
        turn to slow (d is then the root nearest s0 = v_t / |v_t|), the speed margins away
        from 0; but a slide carried into a new field can find its slip against the new
        friction direction (g4 well below 0), and then it sticks at once. In ds_slide the slip
        guard of a sliding foot (4, 5) counts only below −SLIP_STOP, its phase speed guard (6,
        7) at or below 1e-9 slow_slip_speed, and first: both feet can reach a threshold at one
        instant (a rigid slide), and the second foot's guard is then within roundoff of 0 after
        the first one's event; its own phase turns before its slip guard, which the first
        foot's turn has changed, says anything.
        """
        if mode == _DS and (g[0] <= 0.0 or g[1] <= 0.0):
            return 0 if g[0] <= g[1] else 1
        below = g < 0.0
        if mode == _DSS:
            for k in (6, 7):  # the phase speed guards, within roundoff of their threshold
                if g[k] <= 1e-9 * self.model.v_slow and self.fs[3 * (k - 6)] in (
                    _FOOT_FAST,
                    _FOOT_SLOW,
                ):
                    return k
            for i in (0, 1):  # a sliding foot's slip guard: below −SLIP_STOP
                if self.fs[3 * i] != _FOOT_STUCK:
                    below[4 + i] = g[4 + i] < -core.SLIP_STOP
        elif mode >= _SLIDE and self.model.cone:
            below[4:7] = g[4:7] < -core.SLIP_STOP
        below = np.flatnonzero(below)
        return int(below[0]) if below.size else -1

    def _settle(self, y, mode, t):
        """Apply at once the transitions of the guards already violated at (t, y).

        Returns (event, mode): the first event, EV_IMPACT for an impact into a double support
        that cannot hold, or a terminal event; None when nothing was violated.
        """
        model = self.model
        ev = None
        for _ in range(8):
            model.derivative(y, mode, self.fs)
            k = self._violated(model.guards(y, mode, self.fs), mode)
            if k < 0:
                return ev, mode
            ev2, mode = self._transition(y, mode, t, k)
            if ev2 in _TERMINAL:
                return ev2, mode
            if ev is None:
                ev = ev2
            elif ev == core.EV_DS_ENTER and ev2 == core.EV_DS_EXIT:
                ev = core.EV_IMPACT
        return core.EV_FAIL_EVENTS, mode

    def advance(self, y, mode, t, t_stop):
        """Integrate from (t, y) until t_stop or the first event that `stops` the call.

        ``y`` (14) is updated in place. Each contact state integrates its own components
        (`active`); under lagging coils the coils' field and the field's work are integrated
        with them (the vector (y[active], c, W)), from the carried `coil`, toward the
        command given to `command`. The Coulomb friction state is set from the velocities
        at the start (stuck where a slot's velocity is exactly zero and it can hold; in ds by
        `ReferenceModel.ds_friction_state`) and after every change of contact state, and
        carried across the friction events in between. Double support with all three slots
        stuck is static: with ideal coils, once the checks at a segment start have passed,
        the call goes to t_stop at once (y unchanged, one record at t_stop) and returns
        EV_TIME; under lagging coils the rest is integrated as the coils' field moves
        (`_rest`). A flight longer than ``max_flight`` ends with EV_FLIGHT_TIMEOUT. Returns
        (event code, mode, t).
        """
        model = self.model
        lag = self.lag
        if lag:
            self._use_coil(self.coil)
        if not np.all(np.isfinite(y)):
            return core.EV_FAIL_NONFINITE, mode, t
        if mode == _FLIGHT and not math.isfinite(self.t_lift):
            self.t_lift = t  # a run that starts in flight
        try:
            if mode == _DS and model.coulomb:
                y[7] = model.yaw_rate(y)
            self.fs = self._initial_state(y, mode)
            ev, mode = self._settle(y, mode, t)  # guards that the new field left violated
        except DynamicsError:
            return core.EV_FAIL_NONFINITE, mode, t
        if ev is not None and ev not in _TERMINAL:
            self._store(t, y, mode)  # the state it switched to (the caller holds the one before)
        if ev is not None and (ev in _TERMINAL or self.stops(ev)):
            return ev, mode, t
        stalled = 0
        n_events = 0
        while t < t_stop:
            if lag:
                self._use_coil(self.coil)  # the field of the time t
            if mode == _DS and model.coulomb and self.fs == _ALL_STUCK:
                if not lag:
                    t = t_stop  # static (quiescent): nothing moves until the field changes
                    self._store(t, y, mode)
                    break
                t_start = t
                try:
                    rest = self._rest(y, mode, t, t_stop)
                except DynamicsError:
                    return core.EV_FAIL_NONFINITE, mode, t
                if rest is None:
                    t = t_stop  # the rest held to the end of the call
                    break
                t, kev = rest
            else:
                t_end = t_stop
                if mode == _FLIGHT:
                    t_end = min(t_stop, self.t_lift + self.max_flight)
                    if not t < t_end:
                        return core.EV_FLIGHT_TIMEOUT, mode, t
                fs = self.fs
                idx = active(mode)
                n_act = idx.size
                z0 = y[idx].copy()
                atol = self.atol[idx]
                if lag:
                    expand = self._lag_expander(idx)
                    z0 = np.concatenate([z0, self.coil, [0.0]])
                    atol = np.concatenate([atol, self.atol_coil, [self.atol_work]])
                else:
                    expand = self._expander(idx)
                try:
                    g = model.guards(y, mode, fs)
                except DynamicsError:
                    return core.EV_FAIL_NONFINITE, mode, t

                if lag:

                    def fun(t, z, mode=mode, fs=fs, idx=idx, expand=expand, n=n_act):
                        y_t = expand(z)  # the model's field is that of z's coils
                        dz = np.empty(n + 4)
                        dz[:n] = model.derivative(y_t, mode, fs)[idx]
                        dz[n : n + 3] = self._coil_rate(z[n : n + 3])
                        dz[n + 3] = model.field_power(y_t, mode, fs)
                        return dz

                else:

                    def fun(t, z, mode=mode, fs=fs, idx=idx, expand=expand):
                        return model.derivative(expand(z), mode, fs)[idx]

                t_start = t
                first = None if self.first_step is None else min(self.first_step, t_end - t)
                try:
                    sol = solve_ivp(
                        fun,
                        (t, t_end),
                        z0,
                        method=self.method,
                        rtol=self.rtol,
                        atol=atol,
                        events=self._events(mode, fs, t, g, expand),
                        max_step=self.max_step,
                        first_step=first,
                        dense_output=True,
                    )
                    missed = None if sol.status == -1 else self._missed(sol, mode, fs, expand)
                except DynamicsError:
                    return core.EV_FAIL_NONFINITE, mode, t
                self.nfev += sol.nfev
                n = sol.t.size
                if missed is not None:  # the solution past the missed crossing is discarded
                    n = int(np.searchsorted(sol.t, missed[0], side="left"))
                self.steps += n - 1
                for i in range(1, n):
                    self._store(sol.t[i], expand(sol.y[:, i]), mode)
                if sol.status == -1:
                    y[:] = expand(sol.y[:, -1])
                    if lag:
                        self._commit(sol.y[:, -1], n_act)
                    return core.EV_FAIL_STEP, mode, float(sol.t[-1])
                if missed is not None:
                    t, kev = missed
                    z_t = sol.sol(t)
                    y[:] = expand(z_t)
                    self.steps += 1
                    self._store(t, y, mode)
                else:
                    z_t = sol.y[:, -1]
                    y[:] = expand(z_t)
                    if mode == _DS:  # the yaw rate of ds follows from the constraints
                        y[7] = model.yaw_rate(y)
                    if sol.status == 0:
                        t = t_end
                        if lag:
                            self._commit(z_t, n_act)
                        if t_end == t_stop:
                            break
                        continue  # the flight's time is up: EV_FLIGHT_TIMEOUT above
                    t = float(sol.t[-1])
                    # the guard that fired first (solve_ivp stops at the earliest terminal root)
                    kev = min(
                        (k for k in range(_N_ALL) if sol.t_events[k].size),
                        key=lambda k: sol.t_events[k][0],
                    )
                t_past = self._past(sol, t, kev, mode, fs, expand)
                if t_past != t:
                    t = t_past
                    z_t = sol.sol(t)
                    y[:] = expand(z_t)
                    if mode == _DS:
                        y[7] = model.yaw_rate(y)
                    if self.record and self.rec_t:  # the event's record moves with it
                        self.rec_t[-1] = t
                        self.rec_y[-1] = y.copy()
                if lag:
                    self._commit(z_t, n_act)  # the event's transitions see the field of t
            n_events += 1
            if n_events > self.max_events:
                return core.EV_FAIL_EVENTS, mode, t
            stalled = stalled + 1 if t == t_start else 0
            if stalled > _MAX_STALLED_SWITCHES:
                return core.EV_FAIL_STEPS, mode, t
            try:
                ev, ev2, mode = self._switch(y, mode, t, kev)
            except DynamicsError:
                return core.EV_FAIL_NONFINITE, mode, t
            if ev in _TERMINAL or self.stops(ev):
                return ev, mode, t
            if ev2 is not None and (ev2 in _TERMINAL or self.stops(ev2)):
                return ev2, mode, t
        return core.EV_TIME, mode, t

    def _initial_state(self, y, mode) -> tuple:
        """The friction state at the start of a call: sliding with a finite μ the carried one.

        A slide goes on in the carried state (s0_x, s0_y, phase) `slip`; with no carried s0
        ((0, 0)) it takes its state by the start rule (`ReferenceModel.slide_state`); every
        other state its friction state from the velocities (`ReferenceModel.friction_state`).
        With Coulomb friction a slide's slots are not carried: they are initialised from the
        velocities at y (stuck where a slot's speed is exactly zero), then the release rule.
        """
        s0 = self.slip
        if mode == _DSS:
            if len(s0) == 6 and (s0[0] != 0.0 or s0[3] != 0.0):
                return self.model.dss_state(y, tuple(float(v) for v in s0))
            return self.model.dss_state(y)
        if mode >= _SLIDE and self.model.cone and (s0[0] != 0.0 or s0[1] != 0.0):
            head = (float(s0[0]), float(s0[1]), float(s0[2]))
            return self.model.slide_state(y, mode, head)  # with Coulomb slots: from y
        return self.model.friction_state(y, mode)

    def _rest(self, y, mode, t, t_stop):
        """The static ds state (all slots stuck, at rest) under lagging coils, from t.

        The quiescence rule of the reference: the robot does not move (q̇ = 0, q̈ = 0), so
        only the coils' field is integrated (three states, τ ċ = c_cmd − c), with the seven
        guards of the static state as terminal events under the field of their time: the
        exits (roll accelerations of a and b), the pitch margins and guard 4, which reads
        −1 once all stuck is no longer the friction state (`ReferenceModel.guard`). A field
        that grows past the lift or break-away threshold releases the robot where that
        guard crosses. There is no jump to t_stop while the field still moves: only once
        every coil axis is within `_COIL_SETTLED` k_m of its command (the dimensionless
        field P j within 1e-13 of the command; a further terminal event) does the rest count
        as holding to t_stop, where the coils' field is then integrated alone (`_coast`).
        The guards are evaluated at step ends; along the coils' path (a straight segment in
        field space, traversed monotonically) the exits are monotone and the static set is
        convex, so a guard does not dip below zero and back within a step.

        Returns:
            None when the rest held to t_stop (`coil` is the coils' field at t_stop, one
            record at t_stop and the steps' ends), else (t, guard index) of the event, past
            its zero (`_past`), with `coil` at that time and a record there.
        """
        model = self.model
        fs = self.fs
        cmd = self.c_cmd
        tol = _COIL_SETTLED * model.params.k_m
        y_rest = y.copy()

        def expand(z):
            self._use_coil(z)
            return y_rest

        def settled(s, z):
            return float(np.max(np.abs(z[:3] - cmd))) - tol

        if not settled(t, self.coil) > 0.0:
            self._coast(t, t_stop)
            self._store(t_stop, y, mode)
            return None
        self._use_coil(self.coil)
        g = model.guards(y, mode, fs)
        events = self._events(mode, fs, t, g, expand, watches=False)
        settled.terminal = True
        settled.direction = -1.0
        events.append(settled)
        sol = self._coil_ivp(
            t,
            t_stop,
            events=events,
            max_step=self.max_step,
            dense_output=True,
        )
        if sol.status == -1:
            raise DynamicsError(f"the coils' field could not be integrated: {sol.message}")
        self.steps += sol.t.size - 1
        for i in range(1, sol.t.size):
            self._store(sol.t[i], y, mode)
        t_new = float(sol.t[-1])
        if sol.status == 0:
            self.coil = sol.y[:, -1].copy()
            self._use_coil(self.coil)
            return None
        kev = min(
            (k for k in range(_N_ALL + 1) if sol.t_events[k].size),
            key=lambda k: sol.t_events[k][0],
        )
        if kev == _N_ALL:  # the field has settled: the rest holds to t_stop
            self.coil = sol.y[:, -1].copy()
            if t_stop > t_new:
                self._coast(t_new, t_stop)
                self._store(t_stop, y, mode)
            self._use_coil(self.coil)
            return None
        t_past = self._past(sol, t_new, kev, mode, fs, expand)
        self.coil = sol.sol(t_past).copy() if t_past != t_new else sol.y[:, -1].copy()
        self._use_coil(self.coil)
        if t_past != t_new and sol.t.size > 1 and self.record:  # the event's record moves
            self.rec_t[-1] = t_past
        return t_past, kev

    def _past(self, sol, t, kev, mode, fs, expand) -> float:
        """The event time moved onto the far side of its guard's zero, where the guard is <= 0.

        The root of a guard comes back to within a few ulps, on either side; an event applied
        a hair before its crossing would find, say, a friction slot released at its threshold
        still able to hold. The time is moved forward in doubling steps from 4 ulps (at most
        1e-9 s) until the guard on the dense output is <= 0.

        Under lagging coils a threshold is often reached by the field alone, from rest, and
        the state the event leaves is decided afresh from the velocities (at the next call as
        well), so the time is moved until the guard is < 0 (a holding force of exactly c_k
        still holds), and for an exit from double support with Coulomb friction until the
        single-support state from the velocities also lets its roll slot slip out (its
        holding force and the exit guard are two solves, whose zeros differ by roundoff).
        """
        if self.lag:
            past = functools.partial(self._beyond, sol, kev, mode, fs, expand)
        else:

            def past(s):
                return not self.model.guard(expand(sol.sol(s)), mode, kev, fs) > 0.0

        if past(t):
            return t
        d = 4.0 * _EPS * max(abs(t), 1e-12)
        while d <= 1e-9:
            if past(t + d):
                return t + d
            d *= 2.0
        return t

    def _beyond(self, sol, kev, mode, fs, expand, s) -> bool:
        """Whether the event of guard ``kev`` is robustly past at time s (`_past`, lag)."""
        model = self.model
        y = np.array(expand(sol.sol(s)), dtype=float)
        if not model.guard(y, mode, kev, fs) < 0.0:
            return False
        if mode == _DS and kev < 2 and model.coulomb:
            y[7] = model.yaw_rate(y)
            side = 1.0 if kev == 0 else -1.0
            return model.friction_state(y, _A if kev == 0 else _B)[1] == side
        return True

    def _switch(self, y, mode, t, kev):
        """The event of guard ``kev`` at (t, y), and the first of those it leaves violated.

        y is updated in place. Returns (event, first settled event or None, mode).
        """
        ev, mode = self._transition(y, mode, t, kev)
        if ev in _TERMINAL:
            return ev, None, mode
        ev2, mode = self._settle(y, mode, t)
        if ev2 in _TERMINAL:
            return ev2, None, mode
        if ev == core.EV_DS_ENTER and ev2 == core.EV_DS_EXIT:
            ev, ev2 = core.EV_IMPACT, None  # a double support that cannot hold
        self._store(t, y, mode)
        return ev, ev2, mode

    def _cone_impact(self, y_pre, mode, target, y_new, lam):
        """The sticking impact (y_new, lam) onto single support ``target``, or the sliding one.

        With a finite μ and a sticking impulse outside the cone, `ReferenceModel.
        sliding_impact` from (y_pre, mode) replaces it and the slide's state is set by the
        start rule (`ReferenceModel.slide_state`: the direction of the slip after the impact,
        fast or slow by its speed, where it exceeds SLIP_STOP; the Coulomb slots from the
        velocities after the impact).
        Returns (y⁺, Λ, new contact state, the slide's state or None).
        """
        model = self.model
        if not model.cone or model.in_cone(lam):
            return y_new, lam, target, None
        y_new, lam, slide = model.sliding_impact(y_pre, mode, target, lam)
        return y_new, lam, slide, model.slide_state(y_new, slide)

    def _note_impact(self, y_new, mode_new, lam):
        """Keep the multipliers Λ of an impact map and their sum."""
        self.impulse = lam
        self.impulse_total = self.model.total(float(y_new[3]), mode_new, lam)

    def _ds_friction_event(self, y, kf):
        """The friction state after the event of ds friction guard 4 + kf at y (in place).

        A slipping slot reached zero velocity: its velocities are set (`ds_stick`), and in a
        state with another slot stuck all of u = (θ̇1, θ̇2) is set to zero, since the two
        slipping slots then move together (with θ1 held, θ̇2 and ψ̇ = −k θ̇2; with θ2 held,
        θ̇1 and ψ̇ = k θ̇1; with ψ held, θ̇1 = θ̇2) and reach zero at the same instant. A
        stuck slot whose holding force reached c_k slips with −sgn(μ_k). All three stuck (at
        a segment start, where that state no longer holds): the state by the rule. The new
        state is `ReferenceModel.ds_friction_state` at the point.
        """
        model = self.model
        fs = self.fs
        if fs == _ALL_STUCK:
            return model.ds_friction_state(y)
        if fs[kf] != 0.0:
            coef = model.ds_slot_coef
            if any(fs[j] == 0.0 and coef[j] > 0.0 for j in range(_N_SLOTS) if j != kf):
                y[4] = y[5] = y[7] = 0.0  # the other slipping slot stops with it
            else:
                model.ds_stick(y, kf)
            return model.ds_friction_state(y)
        mu = model.holding_forces(y, _DS, fs)
        return model.ds_friction_state(y, (kf, -1.0 if mu[kf] > 0.0 else 1.0))

    def _stick_chatter(self, t) -> bool:
        """Count a stick at t; True where more than MAX_STICKS came within STICK_CHATTER."""
        if t - self.t_stick <= core.STICK_CHATTER:
            self.sticks += 1
            if self.sticks > core.MAX_STICKS:
                return True
        else:
            self.sticks = 0
        self.t_stick = t
        return False

    def _dss_transition(self, y, t, kev):
        """The event of ds_slide guard ``kev`` at (t, y); y in place. Returns (event, mode).

        0 / 1 (λ_B / λ_A reached zero): the robot stands on A / B alone, rolling (a / b, q
        and q̇ continuous) where that foot was stuck, else sliding on it (slide_a / slide_b)
        with its reference direction and phase (a foot on a line: σ_i i1, fast or slow by
        |v_i| against v_s), EV_DS_EXIT. 2, 3: EV_FALL. 4, 5 (foot i): stuck, its cone was
        left: both slide, foot i slow with s0_i = −F_i / |F_i|, the other by its slip (fast
        above v_s, else slow, s0 = v / |v|; σ i1 where it does not slip); on a line, its slip
        stopped: a plastic impact onto ds (EV_STICK, the sticks counted); fast, re-aim s0_i :=
        v_i / |v_i| (a stick where v_i = 0); slow, foot i sticks: the plastic impact that stops
        it and a one-foot slide of the other (σ_j = sgn(i1 · v_j)), EV_FRICTION (counted as a
        stick), or, where the other's slip is within SLIP_STOP of 0 too, the plastic impact onto
        ds (EV_STICK). 6, 7: the phase of foot
        A / B turns (fast -> slow, slow -> fast) with s0 := v / |v|, EV_FRICTION. 9..11: a
        Coulomb slot sticks (its speed exactly 0) or breaks away (−sgn(τ_k)), then the release
        rule, EV_FRICTION.
        """
        model = self.model
        fs = self.fs
        det = model.dss_detail(y, fs)
        psi = float(y[3])
        i1 = np.array([math.cos(psi), math.sin(psi)])
        feet = list(fs[:6])
        slots = list(fs[6:])
        if kev in (2, 3) or kev == _G_TIP:
            return core.EV_FALL, _DSS
        if kev in (0, 1):
            i = kev  # the foot that keeps the load: A where λ_B reached zero
            kind = fs[3 * i]
            stance = _A if i == 0 else _B
            y[2] = y[6] = 0.0
            y[10] = y[13] = 0.0
            if kind == _FOOT_STUCK:
                y[11] = y[12] = 0.0
                self.fs = model.friction_state(y, stance)
                return core.EV_DS_EXIT, stance
            v = det["v"][i]
            speed = math.hypot(float(v[0]), float(v[1]))
            if kind == _FOOT_LINE:
                s0 = fs[3 * i + 1] * i1
                phase = 0.0 if speed > model.v_slow else 1.0
            else:
                s0 = np.array(fs[3 * i + 1 : 3 * i + 3])
                phase = 0.0 if kind == _FOOT_FAST else 1.0
            slide = _SLIDE + stance
            self.fs = model.slide_state(y, slide, (float(s0[0]), float(s0[1]), phase))
            return core.EV_DS_EXIT, slide
        if kev >= _G_SLOT:
            kf = kev - _G_SLOT
            if slots[kf] != 0.0:
                y[(4, 5, 7)[kf]] = 0.0
                slots[kf] = 0.0
            else:
                tau = det["tau"]
                slots[kf] = -1.0 if tau[kf] > 0.0 else 1.0
            self.fs = model.dss_release(y, tuple(feet), slots)
            self.friction_events += 1
            return core.EV_FRICTION, _DSS
        i = (kev - 4) % 2
        j = 1 - i
        kind = fs[3 * i]
        v = det["v"][i]
        speed = math.hypot(float(v[0]), float(v[1]))
        if kev in (6, 7):
            feet[3 * i : 3 * i + 3] = [
                _FOOT_SLOW if kind == _FOOT_FAST else _FOOT_FAST,
                float(v[0]) / speed,
                float(v[1]) / speed,
            ]
            self.fs = model.dss_release(y, tuple(feet), slots)
            self.friction_events += 1
            return core.EV_FRICTION, _DSS
        if kind == _FOOT_STUCK:
            F = det["forces"][3 * i : 3 * i + 2]
            n = math.hypot(float(F[0]), float(F[1]))
            s0 = -np.asarray(F, dtype=float) / n if n > 0.0 else i1
            feet[3 * i : 3 * i + 3] = [_FOOT_SLOW, float(s0[0]), float(s0[1])]
            vj = det["v"][j]
            sj = math.hypot(float(vj[0]), float(vj[1]))
            if sj > core.SLIP_STOP:
                kj = _FOOT_FAST if sj > model.v_slow else _FOOT_SLOW
                feet[3 * j : 3 * j + 3] = [kj, float(vj[0]) / sj, float(vj[1]) / sj]
            else:
                dj = fs[3 * j + 1] * i1
                feet[3 * j : 3 * j + 3] = [_FOOT_SLOW, float(dj[0]), float(dj[1])]
            self.fs = model.dss_release(y, tuple(feet), slots)
            self.friction_events += 1
            return core.EV_FRICTION, _DSS
        if kind == _FOOT_FAST and speed > 0.0:
            feet[3 * i : 3 * i + 3] = [_FOOT_FAST, float(v[0]) / speed, float(v[1]) / speed]
            self.fs = model.dss_release(y, tuple(feet), slots)
            self.friction_events += 1
            return core.EV_FRICTION, _DSS
        if self._stick_chatter(t):
            return core.EV_FAIL_EVENTS, _DSS
        if kind == _FOOT_LINE:
            # the one-foot slide's slip stopped: a plastic impact onto double support
            y_new, lam = model.impact(y, _DSS, _DS)
            y[:] = y_new
            y[7] = model.yaw_rate(y)
            self._note_impact(y_new, _DS, lam)
            self.fs = model.friction_state(y, _DS)
            return core.EV_STICK, _DS
        # both slid and foot i stops: a one-foot slide of the other
        model.dss_foot_stick(y, i)
        det = model.dss_detail(y, fs)
        along = float(i1 @ det["v"][j])
        if not abs(along) > core.SLIP_STOP:
            # the other foot's slip went with it: both stopped, a plastic impact onto double
            # support, whose own guards decide what follows
            y_new, lam = model.impact(y, _DSS, _DS)
            y[:] = y_new
            y[7] = model.yaw_rate(y)
            self._note_impact(y_new, _DS, lam)
            self.fs = model.friction_state(y, _DS)
            return core.EV_STICK, _DS
        sigma = 1.0 if along > 0.0 else -1.0
        feet = [_FOOT_STUCK, 0.0, 0.0, _FOOT_STUCK, 0.0, 0.0]
        feet[3 * j : 3 * j + 3] = [_FOOT_LINE, sigma, 0.0]
        self.fs = model.dss_state(y, tuple(feet))
        self.friction_events += 1
        return core.EV_FRICTION, _DSS

    def _transition(self, y, mode, t, kev):
        """Apply the discrete transition of guard ``kev`` at (t, y); y is updated in place.

        With a finite μ: the cone guard of rolling single support starts the slide of its
        geometry (from rest: v_t = 0, its state by the start rule); the slip guards of a
        slide: slow, guard 4 (the slip along the slow direction reached zero) sticks the foot
        whatever |v_t| (a plastic impact onto its rolling state, EV_STICK; the sticks are
        counted, and more than MAX_STICKS in a row, each within STICK_CHATTER of the one
        before, end the run with EV_FAIL_EVENTS), guard 6 (|v_t| rose to slow_slip_speed)
        turns it fast with s0 := v_t / |v_t|; fast, guard 5 (|v_t| fell to SLOW_HYSTERESIS ·
        slow_slip_speed) turns it slow with s0 := v_t / |v_t|, and guard 4 (the slip turned
        90° away from s0) re-aims s0 := v_t / |v_t|, fast, where v_t != 0 and else sticks the
        foot (the same contact state and EV_FRICTION but for a stick); a touchdown or stance
        switch onto
        single support whose sticking impulse leaves the cone is a sliding impact
        (`_cone_impact`). Every new slide state (an edge switch of a slide too) takes its
        state by the start rule. With Coulomb friction the slide's state carries its slots'
        σ: a new slide initialises them from the velocities (a slide from rolling keeps the
        rolling state's stuck slots, which have zero speed, where they hold; `ReferenceModel.
        slide_state`); a change of phase or a re-aim keeps them; a slot guard of the slide
        (`_G_SLOT` + k) sticks a slipping slot whose speed reached zero (its speed set to
        exactly zero) or lets a stuck one whose |τ_k| reached c_k slip with −sgn(τ_k), and then
        applies the release rule (`ReferenceModel.slide_release`), EV_FRICTION.
        """
        model = self.model
        new_mode = mode
        slip = None  # a slide's s0 that this transition sets
        geo = geometry(mode)  # the rolling geometry of a single-support or sliding state
        if mode == _DSS:
            return self._dss_transition(y, t, kev)
        if mode == _DS and kev == _G_CONE:
            # the cone of double support: ds_slide by the start rule, q and q̇ continuous
            cone = model.ds_cone(y, self.fs)
            model.dss_from_ds(y)
            self.fs = model.dss_start(y, cone)
            return core.EV_SLIDE, _DSS
        if mode == _FLIGHT:
            if kev >= 2:
                return core.EV_FALL, mode  # a pitch limit, or on its side, in the air
            # touchdown: a plastic impact onto the rolling state of the foot that touched
            new_mode = model.landing(y, kev)
            y_new, lam = model.impact(y, mode, new_mode)
            target = new_mode
            y_new, lam, new_mode, slip = self._cone_impact(y, mode, target, y_new, lam)
            y[:] = y_new
            self._note_impact(y_new, target, lam)
            self.t_last_impact = t  # a strike of the other foot right after it: double support
            ev = core.EV_TOUCHDOWN
        elif kev == _G_TIP:
            return core.EV_FALL, mode  # the centre of mass passed over the outer edge
        elif mode >= _SLIDE and kev >= _G_SLOT:
            # a Coulomb slot of the slide: a slipping one whose speed reached zero sticks (its
            # speed exactly zero), a stuck one whose holding torque reached c_k breaks away
            # with −sgn(τ_k); then the release rule, under the slide's (s0, phase)
            kf = kev - _G_SLOT
            slots = list(self.fs[3:])
            if slots[kf] != 0.0:
                y[4 + slot_index(geo, kf)] = 0.0
                slots[kf] = 0.0
            else:
                tau = model.holding_forces(y, mode, self.fs)
                slots[kf] = -1.0 if tau[kf] > 0.0 else 1.0
            slip = model.slide_release(y, mode, tuple(self.fs[:3]), slots)
            self.friction_events += 1
            ev = core.EV_FRICTION
        elif mode >= _SLIDE and kev == 3:
            # λ reached zero: into flight with q, q̇ continuous
            model.take_off(y, mode)
            self.t_lift = t
            new_mode, ev = _FLIGHT, core.EV_LIFTOFF
        elif mode >= _SLIDE and 4 <= kev <= 6 and model.cone:
            # slow: the slip along the slow direction stopped (stick) or |v_t| rose to
            # slow_slip_speed (fast); fast: |v_t| fell to SLOW_HYSTERESIS · slow_slip_speed
            # (slow) or the slip turned 90° away from s0 (re-aim, or stick with no slip left)
            vt = model.slip_velocity(y, mode)
            vx, vy = float(vt[0]), float(vt[1])
            speed = math.hypot(vx, vy)
            slow = self.fs[2] != 0.0
            if slow:
                phase = 0.0 if kev == 6 else None
            else:
                phase = 1.0 if kev == 5 else (0.0 if kev == 4 else None)
            if phase is not None and speed > 0.0:
                slip = (vx / speed, vy / speed, phase) + tuple(self.fs[3:])  # the slots go on
                self.friction_events += 1
                ev = core.EV_FRICTION
            else:
                if t - self.t_stick <= core.STICK_CHATTER:
                    self.sticks += 1
                    if self.sticks > core.MAX_STICKS:
                        return core.EV_FAIL_EVENTS, mode  # stick and slip at once, again
                else:
                    self.sticks = 0
                self.t_stick = t
                y_new, lam = model.impact(y, mode, geo)
                y[:] = y_new
                self._note_impact(y_new, geo, lam)
                new_mode, ev = geo, core.EV_STICK
        elif mode >= _SLIDE and kev == 4:
            # the foot would carry load again: a plastic impact stops its slip
            y_new, lam = model.impact(y, mode, geo)
            y[:] = y_new
            self._note_impact(y_new, geo, lam)
            new_mode, ev = geo, core.EV_STICK
        elif kev == _G_CONE:
            # the rolling contact's force left the friction cone: it slides from rest
            new_mode = model.slide_from_rolling(y, mode)
            slip = model.slide_state(y, new_mode)  # the rolling state's stuck slots, if they hold
            ev = core.EV_SLIDE
        elif kev >= 4:
            # Coulomb friction: a slipping slot reached zero velocity (it sticks, with its
            # velocity exactly zero), or a stuck one can no longer be held (it slips on the
            # way the holding force would otherwise push it back)
            kf = kev - 4
            fs = list(self.fs)
            if mode == _DS:
                self.fs = self._ds_friction_event(y, kf)
            elif fs[kf] != 0.0:
                y[4 + slot_index(mode, kf)] = 0.0
                fs[kf] = 0.0
                self.fs = model.friction_release(y, mode, fs)
            else:
                mu = model.holding_forces(y, mode, self.fs)
                fs[kf] = -1.0 if mu[kf] > 0.0 else 1.0
                self.fs = model.friction_release(y, mode, fs)
            self.friction_events += 1
            ev = core.EV_FRICTION
        elif mode == _DS:
            if kev not in (0, 1):
                return core.EV_FALL, mode
            new_mode, ev = (_A if kev == 0 else _B), core.EV_DS_EXIT
            if model.cone:
                cone = model.ds_cone(y, self.fs)
                if cone[0] < 0.0:
                    # ds cannot hold, and if the foot it would stand on cannot roll either
                    # the robot slides on both feet (whose normal forces decide the lift)
                    fr = model.friction_state(y, new_mode)
                    if model.guard(y, new_mode, _G_CONE, fr) < 0.0:
                        model.dss_from_ds(y)
                        self.fs = model.dss_start(y, cone)
                        return core.EV_SLIDE, _DSS
        elif kev == 3:
            # the rolling contact's normal force reached zero: flight, or sliding unloaded
            new_mode = model.lift_off(y, mode)
            if new_mode == _FLIGHT:
                self.t_lift = t
                ev = core.EV_LIFTOFF
            else:
                if model.cone:  # the slide starts from rest: no slip from roundoff
                    model.hold_slip(y, new_mode)
                ev = core.EV_SLIDE
        elif kev == 2:
            return core.EV_FALL, mode
        elif kev == 1:
            if geo in (_E, _F):
                return core.EV_FALL, mode  # on its side: the outer face flat on the platform
            ev = core.EV_EDGE
            if geo in (_A, _B):
                # the same foot on its sole, rolling or sliding as before
                new_mode = mode + ((_C if geo == _A else _D) - geo)
                y[2] = model.alpha if geo == _A else -model.alpha
            else:
                # the same foot on its outer edge (no impact: the contact point is continuous)
                new_mode = mode + ((_E if geo == _C else _F) - geo)
                y[2] = model.edge_angle if geo == _C else -model.edge_angle
        elif geo in (_C, _D):
            ev = core.EV_EDGE
            new_mode = mode + ((_A if geo == _C else _B) - geo)
            y[2] = model.alpha if geo == _C else -model.alpha
        elif geo in (_E, _F):
            ev = core.EV_EDGE  # back onto the sole
            new_mode = mode + ((_C if geo == _E else _D) - geo)
            y[2] = model.edge_angle if geo == _E else -model.edge_angle
        else:
            # stance switch at φ = 0: plastic impact onto the other foot (from rolling or
            # sliding on the inner edge)
            y[2] = 0.0
            self.y_pre = y.copy()
            self.mode_pre = mode
            target = _B if geo == _A else _A
            y_new, lam = model.impact(self.y_pre, mode, target)
            moving_in = y_new[6] < 0.0 if target == _B else y_new[6] > 0.0
            zeno = abs(y_new[6]) < self.ds_speed or t - self.t_last_impact < self.ds_interval
            self.t_last_impact = t
            if moving_in and not zeno:
                new_mode, ev = target, core.EV_IMPACT
                y_new, lam, new_mode, slip = self._cone_impact(self.y_pre, mode, target, y_new, lam)
            else:
                y_new, lam = model.impact(self.y_pre, mode, _DS)
                new_mode, ev = _DS, core.EV_DS_ENTER
            y[:] = y_new
            self._note_impact(y_new, new_mode if new_mode < _SLIDE else target, lam)
        if slip is not None:
            self.fs = slip
        elif new_mode != mode:
            self.fs = model.friction_state(y, new_mode)
        mode = new_mode
        if mode == _DS:
            y[2] = 0.0
            y[6] = 0.0
        return ev, mode


class ReferenceRobot:
    """One robot on the reference integrator, with the interface `drive` expects.

    Args:
        integ: the `_Integrator` (its model holds the parameters, the slope and the field).
        y: internal initial state (14,; a rolling or ds state may be given by its first ten
            entries, the base slots are then 0).
        mode: initial contact state (0..13, `core.MODE_NAMES`); None: the rolling state of
            y's roll (`ReferenceModel.start_mode`: e or f beyond the outer edge's angle).
    """

    def __init__(self, integ: _Integrator, y, mode: int | None):
        """Start at t = 0 from (y, mode)."""
        self.integ = integ
        y = np.array(y, dtype=float).reshape(-1)
        if mode is None:
            mode = integ.model.start_mode(y)
        if y.shape[0] == core.N_YC and int(mode) < _FLIGHT:
            y = np.concatenate([y, np.zeros(_N_Y - core.N_YC)])
        if y.shape[0] != _N_Y:
            raise ValueError(f"an internal state has {_N_Y} values, got {y.shape[0]}")
        self.y = y
        self.mode = int(mode)
        self.t = 0.0
        #: the multipliers Λ (N·s) of the new contact(s) at every stance switch reported
        self.multipliers: list[np.ndarray] = []
        #: the state (s0_x, s0_y, phase) (3,) of the slide at the end of the last call,
        #: carried into the next (a finite μ): its reference direction s0 and its phase
        #: (1 slow, 0 fast); zero: none (a slide entered afresh, or a call that starts
        #: sliding with no s0, takes it by the start rule)
        self.slip = np.zeros(3)

    @property
    def coil(self) -> np.ndarray:
        """The coils' field now (3,; the coils' axes, N·m), a copy; zero at the start.

        The field vector k_m P j before any rotation into the platform frame, as the
        compiled `Stepper`'s ``coil``: with ideal coils the last command; with a cut-off the
        integrated first-order lag of the commands, carried from call to call.
        """
        return self.integ.coil.copy()

    @property
    def field_work(self) -> float:
        """The work of the field on the robot since the start (J); nan with ideal coils.

        Integrated with the motion under lagging coils (dW/dt = Q_φ φ̇ + Q_ψ ψ̇ with the
        field of the time, `ReferenceModel.field_power`); impacts take no work from it.
        """
        return self.integ.work

    @property
    def mask(self) -> int:
        """The `core.STOP_*` bits of the non-terminal events that end an `advance` call.

        `core.STOP_DEFAULT` (stance and double-support switches) unless changed, as the
        compiled `Stepper`'s ``mask``.
        """
        return self.integ.stop_mask

    @mask.setter
    def mask(self, bits: int) -> None:
        self.integ.stop_mask = int(bits)

    @property
    def y_pre(self) -> np.ndarray:
        """State just before the last stance switch."""
        return self.integ.y_pre

    @property
    def mode_pre(self) -> int:
        """Contact state just before the last stance switch."""
        return self.integ.mode_pre

    def impact_detail(self) -> np.ndarray:
        """The ground's impulse on the robot at the last impact map (3, N·s, a copy).

        A stance switch, a touchdown or a sliding foot that sticks: the sum of the new
        contacts' multipliers Λ (`ReferenceModel.total`).
        """
        return self.integ.impulse_total.copy()

    def advance(self, t_stop: float, P_m: float, phi_m: float, psi_m: float) -> str:
        """Integrate under one field command until ``t_stop`` or the first switch; the event name.

        With ideal coils the field is the command, held; with a cut-off the coils' field
        follows it from `coil` through the first-order lag. A stance switch keeps its
        multipliers Λ in `multipliers`. With a finite μ a slide's state (s0 and its phase) is
        carried from call to call in `slip` (cleared where the call ends off a slide; a slip
        of two values is the s0 of a fast slide); its Coulomb slots are not: each call takes
        them from the velocities (`ReferenceModel.slide_state`).
        """
        integ = self.integ
        integ.command(P_m, phi_m, psi_m)
        s = [float(v) for v in np.asarray(self.slip, dtype=float).reshape(-1)]
        if len(s) == 6:  # the feet's state of a ds_slide
            integ.slip = tuple(s)
        else:
            integ.slip = (s[0], s[1], s[2] if len(s) > 2 else 0.0)
        ev, self.mode, self.t = integ.advance(self.y, self.mode, self.t, t_stop)
        if self.mode == _DSS:
            self.slip = np.array(integ.fs[:6], dtype=float)  # the feet's state (not the slots)
        elif integ.model.cone and self.mode >= _SLIDE:
            self.slip = np.array(integ.fs[:3], dtype=float)  # s0, phase (not the slots)
        else:
            self.slip = np.zeros(3)
        if ev in (core.EV_IMPACT, core.EV_DS_ENTER):
            self.multipliers.append(integ.impulse.copy())
        return core.EV_NAMES[ev]

    def take_records(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The records (t, y (n, 14), mode) kept since the last call, and forget them.

        Empty unless the integrator records (``record=True`` in `make_robot`).
        """
        integ = self.integ
        out = (
            np.array(integ.rec_t, dtype=float),
            np.array(integ.rec_y, dtype=float).reshape(-1, _N_Y),
            np.array(integ.rec_m, dtype=np.int64),
        )
        integ.rec_t, integ.rec_y, integ.rec_m = [], [], []
        return out


def make_robot(
    params,
    slope: float,
    y,
    mode: int | None,
    *,
    record: bool = False,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
    **solver_opts,
) -> ReferenceRobot:
    """A `ReferenceRobot` at t = 0 in (y, mode), the reference's counterpart of a `Stepper`.

    Its coils are off (`ReferenceRobot.coil` zero) at the start.

    Args:
        params: `BigFootParams`.
        slope: inclination β (rad).
        y: internal state (14,; or 10 for a rolling or ds state).
        mode: contact state (0..13); None: the rolling state of y's roll
            (`ReferenceModel.start_mode`).
        record: keep every accepted step and event point (`ReferenceRobot.take_records`).
        rtol: relative tolerance of `solve_ivp`.
        atol: absolute tolerance of `solve_ivp` (scaled by 1e-3 for the base's slots; under
            lagging coils by k_m for the coils' field, N·m, and by m g L for the field's
            work, J).
        method: `solve_ivp` method.
        **solver_opts: as in `simulate`.

    Raises:
        TypeError: for an option that `core.make_opts` does not know.
        ValueError: for ``fixed_step`` > 0 (not supported here).
    """
    unknown = set(solver_opts) - set(_OPT_DEFAULTS)
    if unknown:
        raise TypeError(f"unknown solver option(s): {', '.join(sorted(unknown))}")
    opts = {**_OPT_DEFAULTS, **solver_opts}
    if opts["fixed_step"] > 0.0:
        raise ValueError("fixed_step is not supported by the scipy backend")
    h0 = solver_opts.get("h0")  # solve_ivp chooses the first step unless it is given
    integ = _Integrator(
        ReferenceModel(params, slope),
        rtol,
        atol,
        method,
        opts["hmax"],
        h0,
        opts["ds_speed"],
        opts["ds_interval"],
        record,
        opts["max_events"],
        opts["max_flight"],
    )
    return ReferenceRobot(integ, y, mode)


def simulate(
    params,
    schedule,
    t_end: float,
    slope: float,
    y,
    mode: int,
    *,
    record: bool = True,
    stall_time: float = math.inf,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
    **solver_opts,
):
    """Simulate with the reference formulation; same inputs and result as the compiled backend.

    Called by `bigfoot_gym.sim.simulate.simulate` with ``backend="scipy"`` after it has
    validated the inputs and built the internal initial state. Under lagging coils (a finite
    ``coil_cutoff_hz``) the coils' field is integrated with the motion from zero and carried
    across the schedule's commands; the segments record it at their starts.

    Args:
        params: `BigFootParams`.
        schedule: field schedule (``reset``, ``command``, ``notify``).
        t_end: duration (s).
        slope: inclination β (rad).
        y: internal initial state (14,): θ1, θ2, φ, ψ, θ̇1, θ̇2, φ̇, ψ̇, X, Y, then Z, Ẋ, Ẏ, Ż
            (states in flight; see `bigfoot_gym.sim.layout`).
        mode: initial contact state (0..13).
        record: keep every accepted step (True) or only the start and the end (False).
        stall_time: end with status "stalled" after this long (s) in double support without a
            stance switch.
        rtol: relative tolerance of `solve_ivp`.
        atol: absolute tolerance of `solve_ivp` (scaled by 1e-3 for X, Y, in metres).
        method: `solve_ivp` method ("DOP853", "RK45", ...).
        **solver_opts: the other options of `core.make_opts`: ``hmax`` (-> ``max_step``),
            ``h0`` (-> ``first_step``), ``ds_speed``, ``ds_interval``, ``max_events``
            (most events in one constant-field segment) and ``max_flight`` (longest flight,
            s; then "flight_timeout") are used; ``hmin`` and ``max_steps``
            are accepted and ignored (solve_ivp has its own controls).

    Returns:
        A `Trajectory`; ``stats`` holds ``steps``, ``rhs_evaluations`` (KKT solves),
        ``friction_events`` (Coulomb stick and break-away events, and with a finite μ a
        slide's changes of phase and re-aims of its reference direction) and ``impulse``: per stance
        switch, the impulse Λ (N·s) of the new contact(s) (3 components in the platform frame
        for an impact, 5 rows for double support: A's three, B's along i1 and k; their sums
        are ``impacts.impulse``).

    Raises:
        TypeError: for an option that `core.make_opts` does not know.
        ValueError: for ``fixed_step`` > 0 (not supported here).
    """
    robot = make_robot(
        params, slope, y, mode, record=record, rtol=rtol, atol=atol, method=method, **solver_opts
    )
    robot.mask |= core.STOP_FLIGHT  # lift-offs and touchdowns go into the events
    integ, model = robot.integ, robot.integ.model
    integ.record = True
    integ._store(0.0, robot.y, robot.mode)
    integ.record = record
    schedule.reset()
    log = drive(robot, schedule, t_end, stall_time=stall_time)
    if not record:
        integ.record = True
        integ._store(robot.t, robot.y, robot.mode)
    T = np.array(integ.rec_t)
    Yall = np.array(integ.rec_y).reshape(-1, _N_Y)
    Mall = np.array(integ.rec_m, dtype=np.int64)
    energy = np.array([model.energy(Yall[i], int(Mall[i])) for i in range(len(T))])
    stats = {
        "steps": integ.steps,
        "rhs_evaluations": model.evaluations,
        "impulse": robot.multipliers,
        "friction_events": integ.friction_events,
        "backend": "scipy",
        "method": method,
    }
    return build(log, (T, Yall, Mall), params, float(slope), stats, energy, backend="scipy")


def contact_forces(params, slope: float, Y, modes, B) -> np.ndarray:
    """Ground force on the robot (n, 3; platform frame, N) of each state, by the KKT system.

    Row k of Y (n, 14) in contact state ``modes[k]`` with the field vector B[k] (platform
    frame, N·m); the friction state from the velocities (`ReferenceModel.friction_state`);
    in double support the total of both contacts (`ReferenceModel.contact_force`), in flight
    0, sliding (0, 0, λ) with μ = inf and (−μ λ d, λ) with a finite μ (d the friction
    direction of the start rule's state at the sample, `ReferenceModel.slide_state`: against
    the slip above slow_slip_speed, the slow direction below; with Coulomb friction the
    slide's slots from the velocities at the sample). nan where the dynamics fail. The
    reference's form of `bigfoot_gym.sim.core.contact_forces`.
    """
    model = ReferenceModel(params, slope)
    F = np.full((len(Y), 3), np.nan)
    B = np.asarray(B, dtype=float)
    for k in range(len(Y)):
        model.set_field_vector(B[k])
        try:
            F[k] = model.contact_force(Y[k], int(modes[k]))
        except DynamicsError:
            pass
    return F
