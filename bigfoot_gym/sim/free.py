"""Flight and unloaded sliding: the floating base with no contact, or with one normal contact.

With no contact the seven floating-base coordinates q = (θ1, θ2, φ, ψ, X, Y, Z) are all
free and Lagrange's equations are the full system

    M(q) q̈ = f,    f = Q − h(q, q̇),

with M and h from the generated kernel that the single-support states share (`free_mass_bias`;
h holds gravity) and Q the field torques on φ, ψ (the paper's Q_3m, Q_4m) and the joint
damping between the legs and the shaft. No rolling friction
acts: nothing rolls. A uniform field exerts no net force, so the centre of mass follows the
parabola of gravity exactly, and with the field and the damping off the energy and the
angular momentum about the centre of mass are conserved.

Sliding, one foot keeps touching the ground with no tangential force: the normal constraint
ġ = J_n q̇ = 0 (J_n the normal row of the contact Jacobian, `kinematics.normal_row`) holds
and its multiplier λ is the normal force,

    M q̈ = f + J_nᵀ λ,    J_n q̈ + J̇_n q̇ = 0,    λ = −(J̇_n q̇ + J_n M⁻¹ f) / (J_n M⁻¹ J_nᵀ).

This is the contact of a foot that carries no load: for every finite friction coefficient μ
the cone |F_t| <= μ N closes as N falls to 0, so a rolling contact whose normal force
reaches zero while free flight would sink into the ground (the rolling contact's tangential
force, or its rolling friction, was holding it down) goes on frictionless. The rolling
friction scales with the load and is absent too. See docs/model.md, "Flight and sliding".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import FRICTION_COULOMB, P_FRICTION_MODEL, P_mu, P_slow_slip_speed
from bigfoot_gym.sim.ds_slide import deriv_dss
from bigfoot_gym.sim.field import magnetic_torque
from bigfoot_gym.sim.friction import forces_tanh, hold_slots, leg_damping, slot_coef
from bigfoot_gym.sim.kinematics import fill_rates, free_rates, normal_row
from bigfoot_gym.sim.layout import (
    FS_SLOT,
    I_DPHI,
    I_DPSI,
    I_DTH1,
    I_DTH2,
    I_DX,
    I_DY,
    I_DZ,
    I_PHI,
    I_PSI,
    I_TH1,
    I_TH2,
    I_X,
    I_Y,
    I_Z,
    MODE_DSS,
    MODE_FLIGHT,
    MODE_SA,
    N_Y,
    SLOW_HYSTERESIS,
    W_FL_F,
    W_FL_J,
    W_FL_M,
    W_FL_SAVE,
    W_FL_X,
    W_FL_Z,
    W_HOLD,
    W_Q,
    W_QD,
    W_QDD,
    W_SLIDE_DIR,
)
from bigfoot_gym.sim.linalg import cholesky_apply, cholesky_factor

_QDD = W_QDD[0]


@njit(cache=True)
def coulomb_slide(mode, p):
    """Whether a state is a loaded slide (finite ``mu``) under the Coulomb law.

    Its rolling friction is then exact Coulomb friction on the slots of its geometry
    (fs[FS_SLOT:]).
    """
    return (
        mode > MODE_FLIGHT
        and mode < MODE_DSS
        and p[P_mu] < math.inf
        and int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB
    )


@njit(cache=True)
def _free_accel(y, mode, p, beta, b, q, qd, J, M, f, x, fs, sv):
    """q, q̇ (and J sliding) of y; M factored, f = Q − h and x = M⁻¹ f with no contact force.

    Q: the field torques and the joint damping; in flight and in an unloaded slide (``mu``
    infinite) no rolling friction acts. A loaded slide (finite ``mu``) keeps the stance foot's
    rolling friction (c_r1 on its leg's pitch, c_r2 on φ and ψ): the foot still rolls and
    pivots on the ground while its contact point slides. Under the regularised law it is
    −c tanh(v/ε) (`friction.forces_tanh`); under the Coulomb law (`coulomb_slide`) it is
    exact on the three slots of the geometry (fs[FS_SLOT + k]): −c_k σ_k on a slipping slot,
    and a stuck slot's acceleration is held at zero. A stuck slot's row and column of M
    become the identity's, its entry of f and its column of J zero, so that M⁻¹ acts on the
    other coordinates alone (the system with the slot held); what they were is saved in
    ``sv`` for its holding torque (`_hold_torques`). False if M is not positive definite.
    """
    free_rates(y, mode, p, q, qd, J)
    gk.free_mass_bias(q, qd, p, beta, M, f)  # M and h of the single-support states' kernel
    coul = coulomb_slide(mode, p)
    if mode != MODE_FLIGHT and p[P_mu] < math.inf and not coul:
        D0, D1, Qphi, Qpsi = forces_tanh(y, mode, p, b)
    else:
        Qphi, Qpsi = magnetic_torque(y, b)
        D0, D1 = leg_damping(y, p)
    f[0] = D0 - f[0]
    f[1] = D1 - f[1]
    f[2] = Qphi - f[2]
    f[3] = Qpsi - f[3]
    for i in range(4, 7):
        f[i] = -f[i]
    if coul:
        hold_slots(M, f, J, mode, p, fs, sv)
    if not cholesky_factor(M, 7):
        return False
    cholesky_apply(M, f, 7, x)
    return True


@njit(cache=True)
def _hold_torques(mode, p, fs, sv, qdd, lam, gx, gy, w):
    """The holding torques τ_k of a Coulomb slide's stuck slots into W_HOLD (0 elsewhere).

    M q̈ = f + Gᵀ λ + Σ e_k τ_k with G = J_n + μ (gx J_x + gy J_y) (the friction on the
    cone's edge), from the rows of M, entries of f and columns of J that `_free_accel` saved.
    """
    mu = p[P_mu]
    for k in range(3):
        w[W_HOLD[0] + k] = 0.0
        if fs[FS_SLOT + k] != 0.0 or not slot_coef(p, k, mode) > 0.0:
            continue
        o = 11 * k
        t = -sv[o + 7]
        for j in range(7):
            t += sv[o + j] * qdd[j]
        G = sv[o + 10] + mu * (gx * sv[o + 8] + gy * sv[o + 9])
        w[W_HOLD[0] + k] = t - G * lam


@njit(cache=True)
def normal_column(J, M, mu, dx, dy, z):
    """Z = M⁻¹ Gᵀ with G = J_n + μ (dx J_x + dy J_y), and J_n z; M holds its Cholesky factor.

    The response of a contact's normal row J_n (row 2 of the contact Jacobian J, 3 x 7) to a
    normal force or impulse λ along G, whose tangential part μ λ (dx, dy) is friction on the
    cone's edge (a slide's kinetic friction: (dx, dy) = −s0; a sliding impact: the direction
    of the sticking impulse). With an infinite ``mu`` G = J_n (no friction). J_n z <= 0 is
    the Painlevé case: no λ >= 0 keeps the contact.
    """
    for j in range(7):
        z[j] = J[2, j]
    if mu < math.inf:
        for j in range(7):
            z[j] += mu * (dx * J[0, j] + dy * J[1, j])
    cholesky_apply(M, z, 7, z)
    c = 0.0
    for j in range(7):
        c += J[2, j] * z[j]
    return c


@njit(cache=True)
def deriv_free(y, mode, p, beta, b, w, out, fs):
    """Write f(y) of flight or sliding into ``out`` (N_Y); False on failure.

    Leaves q̈, q̇, q in W_QDD, W_QD, W_Q (for `dynamics.force_from_rates`: the ground force
    is then 0 in flight, (0, 0, λ) sliding without friction, which tests/test_flight.py
    checks, and (−μ λ d, λ) sliding with a finite ``mu``). The slots that the state does not
    integrate (Z, Ż sliding) get 0. Sliding with a finite ``mu``, fs = (s0_x, s0_y, phase)
    is the slide's state (`slip_start`): the friction direction d is v_t / |v_t| in the fast
    phase (fs[2] = 0) and `slow_direction` from s0 in the slow one (fs[2] = 1). False also
    where the contact problem has no solution (J_n M⁻¹ Gᵀ <= 0: the Painlevé case).
    "ds_slide" is `ds_slide.deriv_dss`.
    """
    if mode == MODE_DSS:
        return deriv_dss(y, p, beta, b, w, out, fs)
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD[0] : W_QD[1]]
    M = w[W_FL_M[0] : W_FL_M[1]].reshape((7, 7))
    f = w[W_FL_F[0] : W_FL_F[1]]
    x = w[W_FL_X[0] : W_FL_X[1]]
    z = w[W_FL_Z[0] : W_FL_Z[1]]
    J = w[W_FL_J[0] : W_FL_J[1]].reshape((3, 7))
    sv = w[W_FL_SAVE[0] : W_FL_SAVE[1]]
    friction = mode != MODE_FLIGHT and p[P_mu] < math.inf
    if friction and fs[2] != 0.0:
        # slow: along the slide's consistent direction nearest s0 (M, J, x as below)
        ok, dx, dy = _slow_direction_at(y, mode, p, beta, b, w, fs)
        if not ok:
            return False
    else:
        if not _free_accel(y, mode, p, beta, b, q, qd, J, M, f, x, fs, sv):
            return False
        dx = fs[0]
        dy = fs[1]
        if friction:
            # fast: exactly against the slip
            vx, vy = slip_velocity(J, qd)
            v = math.sqrt(vx * vx + vy * vy)
            if v > 0.0:
                dx = vx / v
                dy = vy / v
    if mode != MODE_FLIGHT:
        # one normal constraint (the Jacobian is already in J from free_rates)
        # kinetic friction −μ λ d along the slide's friction direction d: the constraint
        # force is Gᵀ λ with G = J_n − μ (d_x J_x + d_y J_y)
        c = normal_column(J, M, p[P_mu], -dx, -dy, z)
        jd = w[W_FL_F[0] : W_FL_F[1]]  # f is no longer needed: reuse it for J̇ q̇
        gk.contact_jdot(mode - MODE_SA, q, qd, p, jd)
        a = jd[2]
        for j in range(7):
            a += J[2, j] * x[j]
        if not c > 0.0:
            return False
        lam = -a / c
        for j in range(7):
            x[j] += lam * z[j]
        if coulomb_slide(mode, p):
            _hold_torques(mode, p, fs, sv, x, lam, -dx, -dy, w)
        if friction:
            w[W_SLIDE_DIR[0]] = dx
            w[W_SLIDE_DIR[0] + 1] = dy
    s = 0.0
    for i in range(7):
        w[_QDD + i] = x[i]
        s += x[i]
    out[I_TH1] = y[I_DTH1]
    out[I_TH2] = y[I_DTH2]
    out[I_PHI] = y[I_DPHI]
    out[I_PSI] = y[I_DPSI]
    out[I_DTH1] = x[0]
    out[I_DTH2] = x[1]
    out[I_DPHI] = x[2]
    out[I_DPSI] = x[3]
    out[I_X] = y[I_DX]
    out[I_Y] = y[I_DY]
    out[I_DX] = x[4]
    out[I_DY] = x[5]
    if mode == MODE_FLIGHT:
        out[I_Z] = y[I_DZ]
        out[I_DZ] = x[6]
    else:
        out[I_Z] = 0.0
        out[I_DZ] = 0.0
    return math.isfinite(s)


@njit(cache=True)
def slide_release(y, mode, p, beta, b, w, fs):
    """Release a Coulomb slide's stuck slots that cannot hold, the largest excess first.

    A stuck slot whose holding torque exceeds its coefficient slips against it (σ = −sgn τ),
    until every stuck one holds (at most four solves). True if a slot was released; nothing
    to do outside `coulomb_slide`.
    """
    if not coulomb_slide(mode, p):
        return False
    changed = False
    dy = np.empty(N_Y)
    for _ in range(4):
        if not deriv_free(y, mode, p, beta, b, w, dy, fs):
            return changed
        worst = -1
        excess = 0.0
        for k in range(3):
            c = slot_coef(p, k, mode)
            if fs[FS_SLOT + k] == 0.0 and c > 0.0:
                e = abs(w[W_HOLD[0] + k]) / c
                if e > 1.0 and e > excess:
                    excess = e
                    worst = k
        if worst < 0:
            return changed
        fs[FS_SLOT + worst] = -1.0 if w[W_HOLD[0] + worst] > 0.0 else 1.0
        changed = True
    return changed


@njit(cache=True)
def slip_velocity(J, qd):
    """The slip v_t = J_t q̇ (m/s, platform x, y) of the contact whose Jacobian is J (3 x 7)."""
    vx = 0.0
    vy = 0.0
    for j in range(7):
        vx += J[0, j] * qd[j]
        vy += J[1, j] * qd[j]
    return vx, vy


@njit(cache=True)
def tangential_accel(y, mode, p, beta, b, w, fs):
    """The contact point's tangential acceleration J_t q̈ + J̇_t q̇ of a slide at y (nan: failed)."""
    dy = np.empty(N_Y)
    if not deriv_free(y, mode, p, beta, b, w, dy, fs):
        return math.nan, math.nan
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD[0] : W_QD[1]]
    J = w[W_FL_J[0] : W_FL_J[1]].reshape((3, 7))
    jd = w[W_FL_F[0] : W_FL_F[1]]
    normal_row(mode, q, p, J)
    gk.contact_jdot(mode - MODE_SA, q, qd, p, jd)
    ax = jd[0]
    ay = jd[1]
    for j in range(7):
        ax += J[0, j] * w[_QDD + j]
        ay += J[1, j] * w[_QDD + j]
    return ax, ay


@njit(cache=True)
def contact_operator(y, mode, p, beta, b, w, W, a0, fs):
    """The contact's Delassus operator W = J M⁻¹ Jᵀ (3 x 3) and free acceleration a0 (3).

    a0 = J M⁻¹ f + J̇ q̇ is the contact point's acceleration with no contact force (f as in
    `deriv_free`); a contact force F adds W F. Under the Coulomb law the stuck slots of ``fs``
    are held (the system of `_free_accel`). False if the mass matrix is not positive.
    Overwrites the scratch region of `deriv_free` and W_Q, W_QD.
    """
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD[0] : W_QD[1]]
    M = w[W_FL_M[0] : W_FL_M[1]].reshape((7, 7))
    f = w[W_FL_F[0] : W_FL_F[1]]
    x = w[W_FL_X[0] : W_FL_X[1]]
    J = w[W_FL_J[0] : W_FL_J[1]].reshape((3, 7))
    sv = w[W_FL_SAVE[0] : W_FL_SAVE[1]]
    if not _free_accel(y, mode, p, beta, b, q, qd, J, M, f, x, fs, sv):
        return False
    jd = np.empty(3)
    gk.contact_jdot(mode - MODE_SA, q, qd, p, jd)
    z = np.empty(7)
    for r in range(3):
        a = jd[r]
        for j in range(7):
            a += J[r, j] * x[j]
        a0[r] = a
    for c in range(3):
        for j in range(7):
            z[j] = J[c, j]
        cholesky_apply(M, z, 7, z)
        for r in range(3):
            s = 0.0
            for j in range(7):
                s += J[r, j] * z[j]
            W[r, c] = s
    return True


@njit(cache=True)
def _slide_accel(W, a0, mu, sx, sy):
    """(λ, a_t) of the slide with kinetic friction along (sx, sy): λ nan where none exists."""
    den = W[2, 2] - mu * (W[2, 0] * sx + W[2, 1] * sy)
    if not den > 0.0:
        return math.nan, 0.0, 0.0
    lam = -a0[2] / den
    ax = a0[0] + lam * (W[0, 2] - mu * (W[0, 0] * sx + W[0, 1] * sy))
    ay = a0[1] + lam * (W[1, 2] - mu * (W[1, 0] * sx + W[1, 1] * sy))
    return lam, ax, ay


@njit(cache=True)
def _turn(W, a0, mu, th):
    """a_t × s of the slide along s = (cos θ, sin θ), its a_t · s and λ."""
    sx = math.cos(th)
    sy = math.sin(th)
    lam, ax, ay = _slide_accel(W, a0, mu, sx, sy)
    return ax * sy - ay * sx, ax * sx + ay * sy, lam


#: The scan of `slow_direction`: brackets of SCAN_STEP (rad) on each side of s0, out to π.
SCAN_STEP = math.pi / 90.0
SCAN_STEPS = 90


@njit(cache=True)
def _bisect(W, a0, mu, lo, hi, clo):
    """The angle of the root of a_t × s on [lo, hi], bisected.

    c(lo) = clo and c(hi) have opposite signs (or c(hi) is 0).
    """
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        cm, _, _ = _turn(W, a0, mu, mid)
        if (cm <= 0.0) == (clo <= 0.0):
            lo = mid
            clo = cm
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(cache=True)
def slow_direction(W, a0, mu, gx, gy):
    """A slow slide's friction direction: the root of a_t(s) × s nearest in angle to (gx, gy).

    c(θ) = a_t(s) × s with s = (cos θ, sin θ) and a_t(s) the slide's tangential acceleration
    with its kinetic friction along −μ λ s (`_slide_accel`). From θ0 = atan2(gy, gx), the
    brackets [θ0 + (k−1)Δ, θ0 + kΔ] and then [θ0 − kΔ, θ0 − (k−1)Δ] (Δ = `SCAN_STEP`, k = 1,
    2, …, `SCAN_STEPS`) are tried in turn; the first over which c changes sign (or reaches 0
    at its far end) is bisected. Where the slip's direction relaxes (its time scale |v_t| /
    (μ λ |W_t|)) the slip lies along such a root, accelerating or stopping. (gx, gy) where c
    has no root (the scan finds no change of sign).
    """
    th0 = math.atan2(gy, gx)
    c0, _, _ = _turn(W, a0, mu, th0)
    if c0 == 0.0:
        return math.cos(th0), math.sin(th0)
    cp = c0
    cm = c0
    for k in range(1, SCAN_STEPS + 1):
        hi = th0 + k * SCAN_STEP
        ch, _, _ = _turn(W, a0, mu, hi)
        if (ch <= 0.0) != (cp <= 0.0) or ch == 0.0:
            th = _bisect(W, a0, mu, hi - SCAN_STEP, hi, cp)
            return math.cos(th), math.sin(th)
        cp = ch
        lo = th0 - k * SCAN_STEP
        cl, _, _ = _turn(W, a0, mu, lo)
        if (cl <= 0.0) != (cm <= 0.0) or cl == 0.0:
            th = _bisect(W, a0, mu, lo + SCAN_STEP, lo, cm)
            return math.cos(th), math.sin(th)
        cm = cl
    return gx, gy


@njit(cache=True)
def consistent_slip(W, a0, mu, gx, gy):
    """The direction s in which a contact at rest starts to slide, nearest the guess (gx, gy).

    The slide with kinetic friction −μ λ s has the normal force λ(s) = −a0_n / (W_nn − μ
    W_n·s) and the tangential acceleration a_t(s) = a0_t + λ (W_tn − μ W_tt s) (W = J M⁻¹ Jᵀ,
    a0 the free contact acceleration, `contact_operator`); it is consistent where a_t(s) =
    α s with α > 0 and λ > 0. The roots of a_t × s on the circle are bracketed on 72 angles
    and bisected; of the consistent ones the one nearest the guess is returned as (s_x, s_y,
    True). (gx, gy, False) where there is none: neither rolling nor sliding is consistent
    (a frictional paradox of the strongly coupled contact).
    """
    n = 72
    best = -2.0
    bx = gx
    by = gy
    th0 = math.atan2(gy, gx)
    c0, _, _ = _turn(W, a0, mu, th0)
    for k in range(1, n + 1):
        th1 = th0 + 2.0 * math.pi * k / n
        c1, _, _ = _turn(W, a0, mu, th1)
        if (c0 <= 0.0) != (c1 <= 0.0) or c1 == 0.0:
            th = _bisect(W, a0, mu, th1 - 2.0 * math.pi / n, th1, c0)
            _, along, lam = _turn(W, a0, mu, th)
            if along > 0.0 and lam > 0.0:
                sx = math.cos(th)
                sy = math.sin(th)
                near = sx * gx + sy * gy
                if near > best:
                    best = near
                    bx = sx
                    by = sy
        c0 = c1
    return bx, by, best > -2.0


@njit(cache=True)
def _slow_direction_at(y, mode, p, beta, b, w, fs):
    """(ok, d_x, d_y): `slow_direction` of the slide at y from its s0 (fs[0], fs[1]).

    Leaves the contact's system in the scratch region of `deriv_free` (`contact_operator`)
    and overwrites W_Q, W_QD; ok False (and s0) where its mass matrix fails.
    """
    W = np.empty((3, 3))
    a0 = np.empty(3)
    if not contact_operator(y, mode, p, beta, b, w, W, a0, fs):
        return False, fs[0], fs[1]
    dx, dy = slow_direction(W, a0, p[P_mu], fs[0], fs[1])
    return True, dx, dy


@njit(cache=True)
def slow_direction_at(y, mode, p, beta, b, w, fs):
    """`slow_direction` of the slide at y from its s0 (fs[0], fs[1]); s0 where M fails.

    Overwrites the scratch region of `deriv_free` and W_Q, W_QD.
    """
    _, dx, dy = _slow_direction_at(y, mode, p, beta, b, w, fs)
    return dx, dy


@njit(cache=True)
def slip_guards(y, mode, p, beta, b, w, fs, g, fresh):
    """The slip guards g4..g6 of a slide with friction (m/s; see `guards.guards`).

    Slow (fs[2] = 1): g4 = v_t · d, d the friction direction at y (the slip along it stops:
    the foot sticks), g5 = +1, g6 = ``slow_slip_speed`` − |v_t| (it turns fast). Fast (fs[2]
    = 0): g4 = v_t · s0 (the slip turned 90° from s0: s0 follows it), g5 = |v_t| −
    SLOW_HYSTERESIS ``slow_slip_speed`` (it turns slow), g6 = +1. ``fresh``: the last
    derivative evaluation was at y, and d is its W_SLIDE_DIR; else d = `slow_direction_at`.
    Overwrites W_Q, W_QD and the scratch region of `deriv_free`.
    """
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD[0] : W_QD[1]]
    J = w[W_FL_J[0] : W_FL_J[1]].reshape((3, 7))
    free_rates(y, mode, p, q, qd, J)
    vx, vy = slip_velocity(J, qd)
    v = math.sqrt(vx * vx + vy * vy)
    if fs[2] != 0.0:
        if fresh:
            dx = w[W_SLIDE_DIR[0]]
            dy = w[W_SLIDE_DIR[0] + 1]
        else:
            dx, dy = slow_direction_at(y, mode, p, beta, b, w, fs)
        g[4] = vx * dx + vy * dy
        g[5] = 1.0
        g[6] = p[P_slow_slip_speed] - v
    else:
        g[4] = vx * fs[0] + vy * fs[1]
        g[5] = v - SLOW_HYSTERESIS * p[P_slow_slip_speed]
        g[6] = 1.0


@njit(cache=True)
def slip_speed(y, mode, p, w):
    """|v_t| (m/s) of a slide at y, and the slip (v_x, v_y)."""
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD[0] : W_QD[1]]
    J = w[W_FL_J[0] : W_FL_J[1]].reshape((3, 7))
    free_rates(y, mode, p, q, qd, J)
    vx, vy = slip_velocity(J, qd)
    return math.sqrt(vx * vx + vy * vy), vx, vy


@njit(cache=True)
def take_off(y, mode, p, w):
    """Turn a rolling or sliding state y into a flight state, in place (q, q̇ continuous)."""
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD[0] : W_QD[1]]
    fill_rates(y, mode, p, q, qd, np.empty(7), np.empty((7, 4)), np.empty((7, 4)))
    y[I_Z] = q[6]
    y[I_DX] = qd[4]
    y[I_DY] = qd[5]
    y[I_DZ] = qd[6]


@njit(cache=True)
def lift_off(y, mode, p, beta, b, w):
    """The rolling state ``mode`` at y has lost its normal force: flight or sliding?

    Flight if the free floating base's stance foot would not sink (its gap's acceleration
    J_n q̈ + J̇_n q̇ >= 0 with no contact force: the constraint then has a zero multiplier),
    else it slides on that foot without load (`deriv_free`; its λ is then > 0, the
    frictionless contact's complementarity). Writes the new state into y and returns the new
    mode, or −1 if the dynamics failed.
    """
    st = mode
    yf = y.copy()
    take_off(yf, mode, p, w)
    dy = np.empty(N_Y)
    if not deriv_free(yf, np.int64(MODE_FLIGHT), p, beta, b, w, dy, np.zeros(3)):
        return -1
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD[0] : W_QD[1]]
    J = w[W_FL_J[0] : W_FL_J[1]].reshape((3, 7))
    jd = w[W_FL_F[0] : W_FL_F[1]]
    normal_row(st, q, p, J)
    gk.contact_jdot(st, q, qd, p, jd)
    acc = jd[2]
    for j in range(7):
        acc += J[2, j] * w[_QDD + j]
    if acc >= 0.0:
        for i in range(N_Y):
            y[i] = yf[i]
        return MODE_FLIGHT
    y[I_DX] = yf[I_DX]
    y[I_DY] = yf[I_DY]
    y[I_Z] = 0.0
    y[I_DZ] = 0.0
    return MODE_SA + st
