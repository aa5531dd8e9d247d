"""Guards of the contact states: the functions whose zero crossings are the hybrid events.

An event happens when a guard falls from > 0 to <= 0 (the direction is stated per guard in
`guards`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import (
    FRICTION_COULOMB,
    P_FRICTION_MODEL,
    P_g,
    P_m_A,
    P_m_B,
    P_m_C,
    P_mu,
    P_pitch_limit,
)
from bigfoot_gym.sim.ds_slide import ds_cone_margin, dss_guard_active, dss_guards
from bigfoot_gym.sim.dynamics import force_from_rates
from bigfoot_gym.sim.free import coulomb_slide, deriv_free, slip_guards
from bigfoot_gym.sim.friction import (
    DS_ALL,
    deriv,
    deriv_coulomb,
    deriv_coulomb_ds,
    deriv_tanh_raw,
    ds_held,
    ds_rest_margin,
    friction_init,
    slot_coef,
    slot_index,
)
from bigfoot_gym.sim.impact import impact_project
from bigfoot_gym.sim.kinematics import alpha_of, edge_of
from bigfoot_gym.sim.layout import (
    FS_SLOT,
    G_CONE,
    G_FRICTION,
    G_SLOT,
    G_TIP,
    I_DTH1,
    I_PHI,
    I_PSI,
    I_TH1,
    I_TH2,
    I_X,
    I_Y,
    I_Z,
    MODE_A,
    MODE_B,
    MODE_C,
    MODE_D,
    MODE_DS,
    MODE_DSS,
    MODE_E,
    MODE_F,
    MODE_FLIGHT,
    N_GUARDS,
    N_Y,
    TOUCH_TOL,
    W_DS_FS,
    W_FORCE,
    W_HOLD,
    geometry_of,
    on_leg_a,
)

_HOLD = W_HOLD[0]

#: A sliding foot sticks again when the rolling contact, after the plastic tangential impact
#: that stops its slip, would carry more than this fraction of the robot's weight. Not at 0:
#: the slide began where that normal force was 0, and a decision on roundoff would switch
#: back and forth at one instant.
RESTICK = 1e-2


@njit(cache=True)
def landing_state(y, p, foot):
    """The rolling contact state in which foot ``foot`` (0 = A, 1 = B) touches at y's roll.

    Foot A: its inner edge (a) up to φ = α, its sole (c) up to the outer edge's angle φ_o
    (`kinematics.edge_of`), its outer edge (e) beyond; foot B mirrors it.
    """
    al = alpha_of(p)
    phi = y[I_PHI]
    if foot == 0:
        if phi <= al:
            return MODE_A
        return MODE_C if phi <= edge_of(p) else MODE_E
    if phi >= -al:
        return MODE_B
    return MODE_D if phi >= -edge_of(p) else MODE_F


@njit(cache=True)
def tip_margin(y, mode, p, beta):
    """How far (m) the centre of mass lies inboard of the outer edge the robot pivots on.

    For the outer-edge geometries e, f (rolling or sliding): with K the space vertical and
    t = j2 × k the edge's tangent at its lowest point C, n = K × t is the horizontal normal of
    the tipping axis through C, and the margin is (r_G − r_C)·n/|n| for foot A (n points
    inboard, along +j2), its negative for foot B (the generated ``tip_margin_e``,
    ``tip_margin_f``). It falls through 0 when the centre of mass passes over the edge: from
    there gravity tips the robot over it (a fall). +1 elsewhere.
    """
    st = geometry_of(mode)
    if st != MODE_E and st != MODE_F:
        return 1.0
    q = np.empty(7)
    q[0] = y[I_TH1]
    q[1] = y[I_TH2]
    q[2] = y[I_PHI]
    q[3] = y[I_PSI]
    q[4] = 0.0
    q[5] = 0.0
    q[6] = 0.0
    m = gk.tip_margin_e(q, p, beta) if st == MODE_E else gk.tip_margin_f(q, p, beta)
    return m if math.isfinite(m) else 0.0


@njit(cache=True)
def gap(y, p, foot):
    """Height (m) of foot ``foot``'s lowest point above the ground in flight.

    Z − Z_s, where Z_s is the height the base has with the foot's contact point of state
    s = `landing_state` on the ground (the generated ``height`` kernel; Z_s is continuous at
    |φ| = α, where the inner edge and the curved sole share their lowest point).
    """
    q = np.empty(7)
    q[0] = y[I_TH1]
    q[1] = y[I_TH2]
    q[2] = y[I_PHI]
    q[3] = 0.0
    q[4] = y[I_X]
    q[5] = y[I_Y]
    q[6] = 0.0
    return y[I_Z] - gk.height(landing_state(y, p, foot), q, p)


@njit(cache=True)
def restick_margin(y, mode, p, beta, b, w):
    """RESTICK·m g − N (N) of the rolling contact a sliding foot would stick into.

    N is the normal force after the plastic tangential impact onto the rolling state of the
    same geometry, with the friction law's state from the velocities. Overwrites the
    scratch and result regions of w (call it last). nan if the map or the dynamics fail.
    """
    st = geometry_of(mode)
    yr = np.empty(N_Y)
    if not impact_project(y, mode, st, p, w, yr):
        return math.nan
    fs = np.empty(3)
    friction_init(yr, st, p, beta, b, w, fs)
    r = deriv(yr, st, p, beta, b, w, fs)
    if not r[0]:
        return math.nan
    F = np.empty(3)
    force_from_rates(p, beta, w, F)
    mg = (p[P_m_A] + p[P_m_B] + p[P_m_C]) * p[P_g]
    return RESTICK * mg - F[2]


@njit(cache=True)
def phi_accel_tanh(y, mode, p, beta, b, w):
    """φ̈ in a single-support state with the regularised friction law (for ds exits).

    At φ̇ = 0 the regularised roll friction vanishes, so a foot lifts out of double support
    when the roll torque beats gravity, for either friction law.
    """
    r = deriv_tanh_raw(y, mode, p, beta, b)
    if r[0] == 0.0 or not math.isfinite(r[3]):
        return math.nan
    return r[3]


@njit(cache=True)
def phi_accel_coulomb(y, stance, p, beta, b, w, fs):
    """φ̈ of single support ``stance`` (a or b) at a ds state, with the static roll friction.

    The exit from ds under the Coulomb law: the stance leg's pitch and ψ keep their ds
    friction states (stuck ones held), and φ slips outwards (friction −c_r2 sgn φ̇ with φ̇
    of the exit's sign), so the foot lifts only where the roll torque beats gravity and the
    static roll friction. Overwrites W_QDD, W_QD, W_HOLD and the Coulomb solve's scratch.
    """
    fa = w[W_DS_FS[0] : W_DS_FS[1]]
    if stance == MODE_A:
        fa[0] = fs[0]
        fa[1] = 1.0
    else:
        fa[0] = fs[1]
        fa[1] = -1.0
    fa[2] = fs[2]
    r = deriv_coulomb(y, stance, p, beta, b, w, fa)
    if not r[0] or not math.isfinite(r[7]):
        return math.nan
    return r[7]


@njit(cache=True)
def guard_lines(mode, k, p, fs, L):
    """The kinematic guard k of a contact state as lines in the state: g = min_j s_j y[i_j] + c_j.

    Fills the rows (i_j, s_j, c_j) of L (2, 3) and returns their number: 1 or 2 for a guard
    that is the smallest of one or two linear functions of the state (φ, α ∓ φ, the pitch
    margins pl − |θ| = min(pl − θ, pl + θ), a slipping friction slot's fs·v), 0 for a guard
    that depends on the dynamics (a normal force, a roll acceleration of double support, a
    stuck slot's holding torque) and −1 for an inactive one (+1 throughout).

    Along a step a line is a polynomial in θ on the dense output, whose roots can be isolated
    exactly (`integrator.first_root`). `guards` writes the same lines out for speed;
    `tests/test_events.py` holds the two equal in every state.
    """
    if mode == MODE_DSS:
        # ds_slide: the pitch margins, its slipping slots; the rest depend on the dynamics
        if k == 2 or k == 3:
            return _pitch_lines(I_TH1 if k == 2 else I_TH2, p, L)
        if not dss_guard_active(k, p, fs):
            return -1
        if k >= G_SLOT and fs[FS_SLOT + k - G_SLOT] != 0.0:
            L[0, 0] = I_DTH1 + slot_index(np.int64(MODE_DS), k - G_SLOT)
            L[0, 1] = fs[FS_SLOT + k - G_SLOT]
            L[0, 2] = 0.0
            return 1
        return 0
    if k == G_CONE:
        # the friction cone of a rolling contact (single or double support) depends on its
        # force
        return 0 if mode <= MODE_DS and p[P_mu] < math.inf else -1
    if k == G_TIP:
        # the tipping margin on an outer edge depends on the positions nonlinearly
        st = geometry_of(mode)
        return 0 if st == MODE_E or st == MODE_F else -1
    if k >= G_SLOT:
        # a Coulomb slide's slots: a stuck one's holding torque, a slipping one's velocity
        kf = k - G_SLOT
        if not coulomb_slide(mode, p) or slot_coef(p, kf, mode) <= 0.0:
            return -1
        if fs[FS_SLOT + kf] == 0.0:
            return 0
        L[0, 0] = I_DTH1 + slot_index(mode, kf)
        L[0, 1] = fs[FS_SLOT + kf]
        L[0, 2] = 0.0
        return 1
    if mode == MODE_FLIGHT:
        if k < 2 or k > G_FRICTION:
            return 0 if k < 2 else -1  # the feet's gaps are not lines in the state
        if k == G_FRICTION:  # on its side: an outer face flat on the platform
            L[0, 0] = I_PHI
            L[0, 1] = -1.0
            L[0, 2] = 0.5 * math.pi
            L[1, 0] = I_PHI
            L[1, 1] = 1.0
            L[1, 2] = 0.5 * math.pi
            return 2
        pitch = I_TH1 if k == 2 else I_TH2
        return _pitch_lines(pitch, p, L)
    if mode > MODE_FLIGHT:  # sliding: the rolling geometry's lines, λ, the re-stick or slip
        if k == 3 or k == G_FRICTION:
            return 0
        if k <= G_FRICTION + 2 and p[P_mu] < math.inf:
            return 0
        if k > G_FRICTION:
            return -1
        mode = geometry_of(mode)
    if k >= G_FRICTION:
        kf = k - G_FRICTION
        if int(p[P_FRICTION_MODEL]) != FRICTION_COULOMB:
            return -1
        if slot_coef(p, kf, mode) <= 0.0:
            return -1
        if fs[kf] == 0.0:
            return 0
        L[0, 0] = I_DTH1 + slot_index(mode, kf)
        L[0, 1] = fs[kf]
        L[0, 2] = 0.0
        return 1
    if mode == MODE_DS:
        if k < 2:
            return 0
        pitch = I_TH1 if k == 2 else I_TH2
    else:
        if k == 3:
            return 0
        stance_a = on_leg_a(mode)
        pitch = I_TH1 if stance_a else I_TH2
        if k < 2:
            sg = 1.0 if stance_a else -1.0
            L[0, 0] = I_PHI
            L[0, 1] = sg if k == 0 else -sg
            if mode == MODE_A or mode == MODE_B:
                # g0 = ±φ (the stance switch), g1 = α ∓ φ (onto the curved sole)
                L[0, 2] = 0.0 if k == 0 else alpha_of(p)
            elif mode == MODE_C or mode == MODE_D:
                # g0 = ±φ − α (back onto the inner edge), g1 = φ_o ∓ φ (onto the outer edge)
                L[0, 2] = -alpha_of(p) if k == 0 else edge_of(p)
            else:
                # g0 = ±φ − φ_o (back onto the sole), g1 = π/2 ∓ φ (on its side: fall)
                L[0, 2] = -edge_of(p) if k == 0 else 0.5 * math.pi
            return 1
    return _pitch_lines(pitch, p, L)


@njit(cache=True)
def _pitch_lines(pitch, p, L):
    """The pitch margin pl − |θ| of the leg angle at index ``pitch`` as two lines."""
    pl = p[P_pitch_limit]
    L[0, 0] = pitch
    L[0, 1] = -1.0
    L[0, 2] = pl
    L[1, 0] = pitch
    L[1, 1] = 1.0
    L[1, 2] = pl
    return 2


@njit(cache=True)
def line_value(y, L, n):
    """min_j s_j y[i_j] + c_j over the n rows of L (`guard_lines`)."""
    v = math.inf
    for j in range(n):
        e = L[j, 1] * y[int(L[j, 0])] + L[j, 2]
        if e < v:
            v = e
    return v


@njit(cache=True)
def guards(y, mode, p, beta, b, w, g, need_force, fs):
    """Guard values g[k] (event when g[k] falls from > 0 to <= 0) for the contact state.

    a: g0 = φ (impact onto B), g1 = α − φ (-> c), g2 = pitch margin of leg A, g3 = N.
    c: g0 = φ − α (-> a), g1 = φ_o − φ (-> e), g2 = pitch margin, g3 = N.
    e: g0 = φ − φ_o (-> c), g1 = π/2 − φ (fall: the outer face flat on the platform),
    g2 = pitch margin, g3 = N, g8 = `tip_margin` (fall: over the outer edge).
    b, d, f: mirror images. ds: g0 = −φ̈ with A alone on the ground (B lifts, -> a),
    g1 = φ̈ with B alone on the ground (A lifts, -> b), g2, g3 = pitch margins; under the
    Coulomb law φ̈ includes the static roll friction (`phi_accel_coulomb`).
    g4..g6: Coulomb friction slots (see `deriv_coulomb`, `deriv_coulomb_ds`): fs[k]·v_k while
    slipping (the velocity reaches zero), c_k − |λ_k| while stuck (the holding torque
    reaches c_k), in ds at rest with every slot stuck g4 = `ds_rest_margin`; +1 with the
    regularised law.
    flight: g0, g1 = the gaps of feet A and B plus `TOUCH_TOL` (`gap`: touchdown), g2, g3 =
    pitch margins of legs A and B, g4 = π/2 − |φ| (all falls).
    sliding on the geometry of a..f: g0..g2 (and g8) as there, g3 = λ (the normal force: into
    flight), g4 = `restick_margin` (the foot sticks again) with ``mu = inf``; with a finite ``mu``
    g4..g6 the slip guards of its phase (`free.slip_guards`: the slip stops or turns, the
    slide turns fast or slow), and under the Coulomb law g9..g11 its friction slots (as
    g4..g6 of its rolling geometry: σ_k v_k slipping, c_k − |τ_k| stuck, τ_k from
    `free.deriv_free`); +1 elsewhere.
    g7: μ N − |F_t| of a rolling single-support contact with a finite ``mu`` (the friction
    cone: it starts to slide), in ds both feet's cone margin with the best split of the
    lateral force (`ds_slide.ds_cone_margin`: it slides on both feet); +1 elsewhere.
    ds_slide: `ds_slide.dss_guards`.
    The kinematic guards are the lines of `guard_lines` (written out here for speed).
    ``need_force``: 0 skips the force-based guards (they are then +1), 1 computes them,
    2 takes q̈ from the `rhs` call at y that the caller has just made (single support,
    sliding).
    """
    if mode == MODE_DSS:
        for k in range(N_GUARDS):
            g[k] = 1.0
        g[2] = p[P_pitch_limit] - abs(y[I_TH1])
        g[3] = p[P_pitch_limit] - abs(y[I_TH2])
        dss_guards(y, p, beta, b, w, g, need_force, fs)
        return
    if mode >= MODE_FLIGHT:
        _free_guards(y, mode, p, beta, b, w, g, need_force, fs)
        return
    # the kinematic guards, written out (they are the lines of `guard_lines`; a test holds
    # the two equal): this runs at every step end and every trial point of an event
    pl = p[P_pitch_limit]
    g[G_FRICTION] = 1.0
    g[G_FRICTION + 1] = 1.0
    g[G_FRICTION + 2] = 1.0
    g[G_CONE] = 1.0
    g[G_SLOT] = 1.0
    g[G_SLOT + 1] = 1.0
    g[G_SLOT + 2] = 1.0
    if mode < MODE_DS:
        _single_guards(y, mode, p, beta, g)
    else:
        g[G_TIP] = 1.0
        g[2] = pl - abs(y[I_TH1])
        g[3] = pl - abs(y[I_TH2])
        if int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB:
            _ds_coulomb_guards(y, p, beta, b, w, g, need_force, fs)
        elif need_force > 0:
            a_ = phi_accel_tanh(y, np.int64(MODE_A), p, beta, b, w)
            g[0] = -a_ if math.isfinite(a_) else 1.0
            b_ = phi_accel_tanh(y, np.int64(MODE_B), p, beta, b, w)
            g[1] = b_ if math.isfinite(b_) else 1.0
        else:
            g[0] = 1.0
            g[1] = 1.0
        if p[P_mu] < math.inf and need_force > 0:
            # both feet's cones, with the best split of the lateral force (last: it
            # evaluates the dynamics again)
            m = ds_cone_margin(y, p, beta, b, w, fs)
            g[G_CONE] = m if math.isfinite(m) else 1.0
        return
    g[3] = 1.0
    coulomb = int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB
    if coulomb:
        for k in range(3):
            if fs[k] != 0.0 and slot_coef(p, k, mode) > 0.0:
                g[G_FRICTION + k] = fs[k] * y[I_DTH1 + slot_index(mode, k)]
    if need_force == 1:
        r = deriv(y, mode, p, beta, b, w, fs)
        if not r[0]:
            need_force = 0
    if need_force > 0:
        F = w[W_FORCE[0] : W_FORCE[1]]
        force_from_rates(p, beta, w, F)
        g[3] = F[2]
        mu = p[P_mu]
        if mu < math.inf:
            g[G_CONE] = mu * F[2] - math.sqrt(F[0] * F[0] + F[1] * F[1])
    if coulomb:
        for k in range(3):
            if fs[k] == 0.0 and slot_coef(p, k, mode) > 0.0 and need_force > 0:
                g[G_FRICTION + k] = slot_coef(p, k, mode) - abs(w[_HOLD + k])


@njit(cache=True)
def _ds_coulomb_guards(y, p, beta, b, w, g, need_force, fs):
    """The exits g0, g1 and the friction slots g4..g6 of ds under the Coulomb law.

    A slipping slot: fs·v (θ̇1, θ̇2 or ψ̇); the one stuck slot: c − |λ|; all stuck (at rest):
    g4 = `ds_rest_margin`, g5 = g6 = +1. The exits: −φ̈ of a and φ̈ of b from
    `phi_accel_coulomb`. The stuck slot's λ is read before the exits overwrite W_HOLD.
    """
    held = ds_held(p, fs)
    for k in range(3):
        if fs[k] != 0.0 and slot_coef(p, k, MODE_DS) > 0.0:
            g[G_FRICTION + k] = fs[k] * y[I_DTH1 + slot_index(MODE_DS, k)]
    if need_force == 0:
        g[0] = 1.0
        g[1] = 1.0
        return
    if held == DS_ALL:
        g[G_FRICTION] = ds_rest_margin(y, p, beta, b)
    elif held >= 0:
        ok = True
        if need_force == 1:
            ok = deriv_coulomb_ds(y, p, beta, b, w, fs)[0]
        if ok:
            g[G_FRICTION + held] = slot_coef(p, held, MODE_DS) - abs(w[_HOLD + held])
    a_ = phi_accel_coulomb(y, np.int64(MODE_A), p, beta, b, w, fs)
    g[0] = -a_ if math.isfinite(a_) else 1.0
    b_ = phi_accel_coulomb(y, np.int64(MODE_B), p, beta, b, w, fs)
    g[1] = b_ if math.isfinite(b_) else 1.0


@njit(cache=True)
def _single_guards(y, st, p, beta, g):
    """The kinematic guards g0..g2 and the tipping margin g8 of the geometry ``st`` (a..f)."""
    pl = p[P_pitch_limit]
    phi = y[I_PHI]
    g[G_TIP] = 1.0
    if st == MODE_A:
        g[0] = phi
        g[1] = alpha_of(p) - phi
        g[2] = pl - abs(y[I_TH1])
    elif st == MODE_C:
        g[0] = phi - alpha_of(p)
        g[1] = edge_of(p) - phi
        g[2] = pl - abs(y[I_TH1])
    elif st == MODE_B:
        g[0] = -phi
        g[1] = alpha_of(p) + phi
        g[2] = pl - abs(y[I_TH2])
    elif st == MODE_D:
        g[0] = -phi - alpha_of(p)
        g[1] = edge_of(p) + phi
        g[2] = pl - abs(y[I_TH2])
    elif st == MODE_E:
        g[0] = phi - edge_of(p)
        g[1] = 0.5 * math.pi - phi
        g[2] = pl - abs(y[I_TH1])
        g[G_TIP] = tip_margin(y, st, p, beta)
    else:
        g[0] = -phi - edge_of(p)
        g[1] = 0.5 * math.pi + phi
        g[2] = pl - abs(y[I_TH2])
        g[G_TIP] = tip_margin(y, st, p, beta)


@njit(cache=True)
def _free_guards(y, mode, p, beta, b, w, g, need_force, fs):
    """`guards` of flight and of sliding."""
    pl = p[P_pitch_limit]
    g[5] = 1.0
    g[6] = 1.0
    g[G_CONE] = 1.0
    g[G_SLOT] = 1.0
    g[G_SLOT + 1] = 1.0
    g[G_SLOT + 2] = 1.0
    if mode == MODE_FLIGHT:
        g[0] = gap(y, p, np.int64(0)) + TOUCH_TOL
        g[1] = gap(y, p, np.int64(1)) + TOUCH_TOL
        g[2] = pl - abs(y[I_TH1])
        g[3] = pl - abs(y[I_TH2])
        g[G_FRICTION] = 0.5 * math.pi - abs(y[I_PHI])
        g[G_TIP] = 1.0
        return
    # sliding: the kinematic guards of the rolling geometry
    _single_guards(y, geometry_of(mode), p, beta, g)
    g[3] = 1.0
    g[G_FRICTION] = 1.0
    friction = p[P_mu] < math.inf
    if need_force == 1:
        dy = np.empty(N_Y)
        if not deriv_free(y, mode, p, beta, b, w, dy, fs):
            need_force = 0
    if need_force > 0:
        F = w[W_FORCE[0] : W_FORCE[1]]
        force_from_rates(p, beta, w, F)
        g[3] = F[2]
    if coulomb_slide(mode, p):
        # the slide's Coulomb slots: c_k − |τ_k| while stuck (τ_k from the derivative at y,
        # W_HOLD), σ_k v_k while slipping
        for k in range(3):
            c = slot_coef(p, k, mode)
            s = fs[FS_SLOT + k]
            if not c > 0.0:
                continue
            if s != 0.0:
                g[G_SLOT + k] = s * y[I_DTH1 + slot_index(mode, k)]
            elif need_force > 0:
                g[G_SLOT + k] = c - abs(w[W_HOLD[0] + k])
    if friction:
        # kinetic friction: the slip stops or turns, the slide turns fast or slow
        slip_guards(y, mode, p, beta, b, w, fs, g, need_force > 0)
        return
    if need_force == 0:
        return
    m = restick_margin(y, mode, p, beta, b, w)
    g[G_FRICTION] = m if math.isfinite(m) else 1.0
