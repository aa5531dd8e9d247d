"""Friction laws of the contact: each law is one full derivative evaluation of the dynamics.

Two laws, selected by the integer code ``p[P_FRICTION_MODEL]`` (`FRICTION_MODEL_CODES`):

- ``tanh`` (`FRICTION_TANH`): the paper's rolling friction −c sgn(v) regularised as
  −c tanh(v / ε); smooth, so the continuous phases need no friction events.
- ``coulomb`` (`FRICTION_COULOMB`): exact sgn friction, with stuck coordinates held at zero
  velocity while the holding torque stays within ±c. Single support has three "slots" (the
  stance leg's pitch θ with c_r1, φ and ψ with c_r2); double support has θ1, θ2 (c_r1) and ψ
  (c_r2) on its two speeds, decided by maximal dissipation (`deriv_coulomb_ds`).

Both leave q̈ and q̇ in the scratch array's result regions (`bigfoot_gym.sim.layout`).
`deriv` (at the end) dispatches on the code; a new law is one more function here, one more
branch in `deriv` and one more code in `bigfoot_gym.model.params.FRICTION_MODEL_CODES`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import (
    FRICTION_COULOMB,
    FRICTION_TANH,
    LEG_DAMPING_RELATIVE,
    P_FRICTION_MODEL,
    P_LEG_DAMPING,
    P_c_f1,
    P_c_r1,
    P_c_r2,
    P_friction_eps,
)
from bigfoot_gym.sim.field import magnetic_torque
from bigfoot_gym.sim.kinematics import store_rates
from bigfoot_gym.sim.layout import (
    FS_SLOT,
    I_DPHI,
    I_DPSI,
    I_DTH1,
    I_DTH2,
    I_PHI,
    I_PSI,
    I_TH1,
    I_TH2,
    MODE_DS,
    MODE_DSS,
    MODE_FLIGHT,
    N_FS,
    W_FREE_A,
    W_FREE_F,
    W_FREE_IDX,
    W_FREE_X,
    W_HOLD,
    W_STUCK,
    W_SYS_A,
    W_SYS_F,
    W_UDOT,
    on_leg_a,
)
from bigfoot_gym.sim.linalg import cholesky_solve

_HOLD = W_HOLD[0]


@njit(cache=True)
def leg_damping(y, p):
    """Joint damping torques (Q_θ1, Q_θ2) (N·m), as ``p[P_LEG_DAMPING]`` selects.

    Absolute: −c_f1 θ̇_i on each leg; relative (between the legs): −c_f1 (θ̇1 − θ̇2) on leg A
    and its opposite on B.
    """
    cf = p[P_c_f1]
    d1 = y[I_DTH1]
    d2 = y[I_DTH2]
    if int(p[P_LEG_DAMPING]) == LEG_DAMPING_RELATIVE:
        rel = cf * (d1 - d2)
        return -rel, rel
    return -(cf * d1), -(cf * d2)


# ----------------------------------------------------------------------------- regularised law
@njit(cache=True)
def forces_tanh(y, mode, p, b):
    """Applied generalized forces (Q_θ1, Q_θ2, Q_φ, Q_ψ) with the regularised friction law.

    Paper's Q_ir (with sgn regularised as tanh(v / ε)), Q_if (absolute or relative leg
    damping) and Q_3m, Q_4m (the generated magnetic kernel). All are pure torques: nothing
    acts on X, Y, Z.
    """
    Qphi, Qpsi = magnetic_torque(y, b)
    eps = p[P_friction_eps]
    cr1 = p[P_c_r1]
    cr2 = p[P_c_r2]
    d1 = y[I_DTH1]
    d2 = y[I_DTH2]
    Q0 = 0.0
    Q1 = 0.0
    la = on_leg_a(mode)
    if la or mode == MODE_DS:
        Q0 -= cr1 * math.tanh(d1 / eps)
    if not la or mode == MODE_DS:
        Q1 -= cr1 * math.tanh(d2 / eps)
    Qphi -= cr2 * math.tanh(y[I_DPHI] / eps)
    Qpsi -= cr2 * math.tanh(y[I_DPSI] / eps)
    D0, D1 = leg_damping(y, p)
    return Q0 + D0, Q1 + D1, Qphi, Qpsi


@njit(cache=True)
def deriv_tanh_raw(y, mode, p, beta, b):
    """The generated reduced dynamics with the regularised (tanh) friction law."""
    Q0, Q1, Q2, Q3 = forces_tanh(y, mode, p, b)
    return gk.dyn(
        mode,
        y[I_TH1],
        y[I_TH2],
        y[I_PHI],
        y[I_PSI],
        y[I_DTH1],
        y[I_DTH2],
        y[I_DPHI],
        y[I_DPSI],
        p,
        beta,
        Q0,
        Q1,
        Q2,
        Q3,
    )


@njit(cache=True)
def deriv_tanh(y, mode, p, beta, b, w):
    """(ok, the 10 state derivatives) with the regularised law; q̈, q̇ left in W_QDD, W_QD."""
    r = deriv_tanh_raw(y, mode, p, beta, b)
    dphi = 0.0 if mode == MODE_DS else y[I_DPHI]
    store_rates(y, dphi, r, w)
    ok = r[0] != 0.0
    return (ok, y[I_DTH1], y[I_DTH2], dphi, r[11], r[1], r[2], r[3], r[4], r[5], r[6])


# ----------------------------------------------------------------------------- Coulomb law
# Friction "slots" of single support: 0 = the stance leg's pitch θ (c_r1), 1 = φ and
# 2 = ψ (c_r2). The state fs[k] is +1 or -1 (slipping: the velocity has that sign and the
# friction is -c_k fs[k]) or 0 (stuck: the velocity is held at exactly zero and the friction
# is whatever keeps it there, which must stay within ±c_k).
@njit(cache=True)
def slot_index(mode, k):
    """Index in u = (θ̇1, θ̇2, φ̇, ψ̇) of friction slot k in a single-support state or ds.

    Single support: 0 = the stance leg's pitch, 1 = φ, 2 = ψ. Double support: 0 = θ1,
    1 = θ2, 2 = ψ.
    """
    if mode == MODE_DS:
        return k if k < 2 else 3
    if k == 0:
        return 0 if on_leg_a(mode) else 1
    return k + 1


@njit(cache=True)
def slot_coef(p, k, mode):
    """Coulomb coefficient (N·m) of friction slot k: c_r1 on a pitch, c_r2 on φ and ψ."""
    if mode == MODE_DS:
        return p[P_c_r1] if k < 2 else p[P_c_r2]
    return p[P_c_r1] if k == 0 else p[P_c_r2]


@njit(cache=True)
def hold_slots(M, f, J, geo, p, fs, sv):
    """Apply the Coulomb slots fs[FS_SLOT:] of a floating-base system M q̈ = f + Jᵀ Λ.

    A slipping slot k adds −c_k σ_k to f; a stuck one is held (q̈_k = 0): its row and column
    of M become the identity's, its entry of f and its column of J (rows × 7) zero, so that
    M⁻¹ acts on the other coordinates alone. What they were is saved in ``sv`` (per slot its
    row of M, its entry of f and its column of J: 8 + rows values) for the holding torque
    τ_k = (M q̈)_k − f_k − (Jᵀ Λ)_k. ``geo`` names the slots (`slot_index`, `slot_coef`).
    """
    nr = J.shape[0]
    for k in range(3):
        c = slot_coef(p, k, geo)
        if not c > 0.0:
            continue
        i = slot_index(geo, k)
        s = fs[FS_SLOT + k]
        if s != 0.0:
            f[i] -= c * s
            continue
        o = (8 + nr) * k
        for j in range(7):
            sv[o + j] = M[i, j]
        sv[o + 7] = f[i]
        for r in range(nr):
            sv[o + 8 + r] = J[r, i]
        for j in range(7):
            M[i, j] = 0.0
            M[j, i] = 0.0
        M[i, i] = 1.0
        f[i] = 0.0
        for r in range(nr):
            J[r, i] = 0.0


@njit(cache=True)
def deriv_coulomb(y, mode, p, beta, b, w, fs):
    """`deriv` with exact sgn friction and stuck coordinates (single support only).

    Solves A u̇ = f + Σ_stuck λ_k e_k with u̇_k = 0 for the stuck slots; leaves the holding
    torques λ_k (N·m) in W_HOLD (0 for slipping slots), q̈ and q̇ in W_QDD, W_QD.
    """
    Qphi, Qpsi = magnetic_torque(y, b)
    d1 = y[I_DTH1]
    d2 = y[I_DTH2]
    Q0, Q1 = leg_damping(y, p)
    st = w[W_STUCK[0] : W_STUCK[1]]
    st[0] = 0.0
    st[1] = 0.0
    st[2] = 0.0
    st[3] = 0.0
    for k in range(3):
        c = slot_coef(p, k, mode)
        idx = slot_index(mode, k)
        if c <= 0.0:
            continue
        if fs[k] == 0.0:
            st[idx] = 1.0
        else:
            fk = -c * fs[k]
            if idx == 0:
                Q0 += fk
            elif idx == 1:
                Q1 += fk
            elif idx == 2:
                Qphi += fk
            else:
                Qpsi += fk
    if st[0] + st[1] + st[2] + st[3] == 0.0:
        # nothing stuck (the common case): the solved kernel, as for the regularised law
        w[_HOLD] = 0.0
        w[_HOLD + 1] = 0.0
        w[_HOLD + 2] = 0.0
        rr = gk.dyn(
            mode,
            y[I_TH1],
            y[I_TH2],
            y[I_PHI],
            y[I_PSI],
            d1,
            d2,
            y[I_DPHI],
            y[I_DPSI],
            p,
            beta,
            Q0,
            Q1,
            Qphi,
            Qpsi,
        )
        store_rates(y, y[I_DPHI], rr, w)
        return (
            rr[0] != 0.0,
            d1,
            d2,
            y[I_DPHI],
            y[I_DPSI],
            rr[1],
            rr[2],
            rr[3],
            rr[4],
            rr[5],
            rr[6],
        )
    r = gk.sys(
        mode,
        y[I_TH1],
        y[I_TH2],
        y[I_PHI],
        y[I_PSI],
        d1,
        d2,
        y[I_DPHI],
        y[I_DPSI],
        p,
        beta,
        Q0,
        Q1,
        Qphi,
        Qpsi,
    )
    A = w[W_SYS_A[0] : W_SYS_A[1]].reshape((4, 4))
    A[0, 0] = r[0]
    A[0, 1] = r[1]
    A[0, 2] = r[2]
    A[0, 3] = r[3]
    A[1, 1] = r[4]
    A[1, 2] = r[5]
    A[1, 3] = r[6]
    A[2, 2] = r[7]
    A[2, 3] = r[8]
    A[3, 3] = r[9]
    for i in range(4):
        for j in range(i):
            A[i, j] = A[j, i]
    f = w[W_SYS_F[0] : W_SYS_F[1]]
    f[0] = r[10]
    f[1] = r[11]
    f[2] = r[12]
    f[3] = r[13]
    # free subsystem
    Af = w[W_FREE_A[0] : W_FREE_A[1]].reshape((4, 4))
    ff = w[W_FREE_F[0] : W_FREE_F[1]]
    xf = w[W_FREE_X[0] : W_FREE_X[1]]
    free = w[W_FREE_IDX[0] : W_FREE_IDX[1]]
    nf = 0
    for i in range(4):
        if st[i] == 0.0:
            free[nf] = i
            nf += 1
    for a in range(nf):
        ia = int(free[a])
        ff[a] = f[ia]
        for c in range(nf):
            Af[a, c] = A[ia, int(free[c])]
    ud = w[W_UDOT[0] : W_UDOT[1]]
    ud[0] = 0.0
    ud[1] = 0.0
    ud[2] = 0.0
    ud[3] = 0.0
    ok = True
    if nf > 0:
        ok = cholesky_solve(Af, ff, nf, xf)
        for a in range(nf):
            ud[int(free[a])] = xf[a]
    for k in range(3):
        idx = slot_index(mode, k)
        lam = 0.0
        if st[idx] != 0.0:
            lam = -f[idx]
            for j in range(4):
                lam += A[idx, j] * ud[j]
        w[_HOLD + k] = lam
    ax = r[14] + r[15] * ud[0] + r[16] * ud[1] + r[17] * ud[2] + r[18] * ud[3]
    ay = r[19] + r[20] * ud[0] + r[21] * ud[1] + r[22] * ud[2] + r[23] * ud[3]
    az = r[24] + r[25] * ud[0] + r[26] * ud[1] + r[27] * ud[2] + r[28] * ud[3]
    res = (
        1.0 if ok else 0.0,
        ud[0],
        ud[1],
        ud[2],
        ud[3],
        r[29],
        r[30],
        r[31],
        ax,
        ay,
        az,
        y[I_DPSI],
    )
    store_rates(y, y[I_DPHI], res, w)
    return (ok, d1, d2, y[I_DPHI], y[I_DPSI], ud[0], ud[1], ud[2], ud[3], r[29], r[30])


@njit(cache=True)
def friction_init(y, mode, p, beta, b, w, fs):
    """Friction state from the velocities: slipping where nonzero, else stuck if it can hold.

    Single support: a zero-velocity slot starts stuck; stuck slots whose holding torque
    exceeds their coefficient are released, the largest excess first, until the state is
    consistent. Double support under the Coulomb law: `ds_friction_state`. Flight and the
    regularised law have no Coulomb slots (all marked slipping); a slide's own slots
    (fs[FS_SLOT:], where ``fs`` has room) start from the velocities alone.
    """
    if mode == MODE_DS and int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB:
        ds_friction_state(y, p, beta, b, fs)
        return
    if mode >= MODE_DS:
        fs[0] = 1.0
        fs[1] = 1.0
        fs[2] = 1.0
        if mode > MODE_FLIGHT and fs.shape[0] >= N_FS:
            # a slide's Coulomb slots (`free.coulomb_slide`), from the velocities; the
            # slide's start releases those that cannot hold (`free.slide_release`); those
            # of ds_slide are the slots of ds
            geo = np.int64(MODE_DS) if mode == MODE_DSS else mode
            for k in range(3):
                v = y[I_DTH1 + slot_index(geo, k)]
                fs[FS_SLOT + k] = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        return
    for k in range(3):
        v = y[I_DTH1 + slot_index(mode, k)]
        fs[k] = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    friction_release(y, mode, p, beta, b, w, fs)


@njit(cache=True)
def friction_release(y, mode, p, beta, b, w, fs):
    """Release stuck slots that cannot hold (largest excess first), until consistent."""
    if int(p[P_FRICTION_MODEL]) != FRICTION_COULOMB or mode >= MODE_DS:
        return
    if fs[0] != 0.0 and fs[1] != 0.0 and fs[2] != 0.0:
        return
    for _ in range(4):
        deriv_coulomb(y, mode, p, beta, b, w, fs)
        worst = -1
        excess = 0.0
        for k in range(3):
            c = slot_coef(p, k, mode)
            if fs[k] == 0.0 and c > 0.0:
                e = abs(w[_HOLD + k]) / c
                if e > 1.0 and e > excess:
                    excess = e
                    worst = k
        if worst < 0:
            return
        fs[worst] = -1.0 if w[_HOLD + worst] > 0.0 else 1.0


# ----------------------------------------------------------------------------- Coulomb law, ds
# Double support has two speeds u = (θ̇1, θ̇2) and three friction slots: 0 = θ1 and 1 = θ2
# (c_r1, the feet's rolling friction), 2 = ψ (c_r2, the pivot friction), whose velocity is
# ψ̇ = k·u with k the ψ row of the ds map (differential drive). The reduced dynamics are
# A u̇ = f + Σ_k F_k n_k with n_0 = (1, 0), n_1 = (0, 1), n_2 = k, and the friction forces
# F ∈ −c ∂|n·u| (maximal dissipation). One stuck slot is a constraint n_j·u̇ = 0 with the
# holding force λ_j (N·m; within ±c_j); two stuck slots fix u̇ = 0, so "stuck" means one slot or
# all three (u = 0; the state is then at rest, `ds_rest_margin`).
DS_ALL = 3


@njit(cache=True)
def ds_held(p, fs):
    """The stuck slot of a ds friction state: −1 none, 0..2 that slot, `DS_ALL` all."""
    n = 0
    last = -1
    for k in range(3):
        if fs[k] == 0.0 and slot_coef(p, k, MODE_DS) > 0.0:
            n += 1
            last = k
    if n == 0:
        return -1
    return last if n == 1 else DS_ALL


@njit(cache=True)
def quiescent(mode, p, fs):
    """Whether the robot is at rest for good: ds, Coulomb law, every friction slot stuck.

    Then u = 0 and q̇ = 0, and nothing moves until the field changes.
    """
    return (
        mode == MODE_DS
        and int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB
        and ds_held(p, fs) == DS_ALL
    )


@njit(cache=True)
def _ds_forces(y, p, b, fs):
    """(Q_θ1, Q_θ2, Q_φ, Q_ψ) in ds: field, leg damping and the slipping slots' −c_k fs[k].

    A stuck slot, or one without a coefficient, adds nothing.
    """
    Qphi, Qpsi = magnetic_torque(y, b)
    Q0, Q1 = leg_damping(y, p)
    c1 = p[P_c_r1]
    c2 = p[P_c_r2]
    if fs[0] != 0.0 and c1 > 0.0:
        Q0 -= c1 * fs[0]
    if fs[1] != 0.0 and c1 > 0.0:
        Q1 -= c1 * fs[1]
    if fs[2] != 0.0 and c2 > 0.0:
        Qpsi -= c2 * fs[2]
    return Q0, Q1, Qphi, Qpsi


@njit(cache=True)
def _ds_system(y, p, beta, b, fs):
    """The generated unsolved ds system (`sys_ds`) with the slipping slots' forces in Q."""
    Q0, Q1, Qphi, Qpsi = _ds_forces(y, p, b, fs)
    return gk.sys_ds(
        y[I_TH1],
        y[I_TH2],
        y[I_PHI],
        y[I_PSI],
        y[I_DTH1],
        y[I_DTH2],
        y[I_DPHI],
        y[I_DPSI],
        p,
        beta,
        Q0,
        Q1,
        Qphi,
        Qpsi,
    )


@njit(cache=True)
def _yaw_gain(y, p, beta, b):
    """(k0, k1): ψ̇ = k0 θ̇1 + k1 θ̇2 in ds, the ψ row of the ds map (from `sys_ds`)."""
    r = _ds_system(y, p, beta, b, (1.0, 1.0, 1.0))
    return r[6], r[7]


@njit(cache=True)
def _ds_one_stuck(a00, a01, a11, f0, f1, k0, k1, j):
    """(u̇0, u̇1, λ_j) with slot j alone stuck: n_j·u̇ = 0, A u̇ = f + λ_j n_j; ok flag first."""
    if j == 0:
        if not a11 > 0.0:
            return False, 0.0, 0.0, 0.0
        u1 = f1 / a11
        return True, 0.0, u1, a01 * u1 - f0
    if j == 1:
        if not a00 > 0.0:
            return False, 0.0, 0.0, 0.0
        u0 = f0 / a00
        return True, u0, 0.0, a01 * u0 - f1
    d0 = -k1
    d1 = k0
    den = d0 * (a00 * d0 + a01 * d1) + d1 * (a01 * d0 + a11 * d1)
    if not den > 0.0:
        return False, 0.0, 0.0, 0.0
    t = (d0 * f0 + d1 * f1) / den
    u0 = t * d0
    u1 = t * d1
    r0 = a00 * u0 + a01 * u1 - f0
    r1 = a01 * u0 + a11 * u1 - f1
    return True, u0, u1, (r0 * k0 + r1 * k1) / (k0 * k0 + k1 * k1)


@njit(cache=True)
def deriv_coulomb_ds(y, p, beta, b, w, fs):
    """`deriv` of double support with exact Coulomb friction (the slots above).

    Leaves the holding force of a single stuck slot in W_HOLD (0 elsewhere), q̈ and q̇ in
    W_QDD, W_QD. All stuck: u̇ = 0 and the robot at rest (its velocities are zero).
    """
    w[_HOLD] = 0.0
    w[_HOLD + 1] = 0.0
    w[_HOLD + 2] = 0.0
    held = ds_held(p, fs)
    d1 = y[I_DTH1]
    d2 = y[I_DTH2]
    if held < 0:
        Q0, Q1, Qphi, Qpsi = _ds_forces(y, p, b, fs)
        rr = gk.dyn_ds(
            y[I_TH1],
            y[I_TH2],
            y[I_PHI],
            y[I_PSI],
            d1,
            d2,
            y[I_DPHI],
            y[I_DPSI],
            p,
            beta,
            Q0,
            Q1,
            Qphi,
            Qpsi,
        )
        store_rates(y, 0.0, rr, w)
        return (rr[0] != 0.0, d1, d2, 0.0, rr[11], rr[1], rr[2], rr[3], rr[4], rr[5], rr[6])
    r = _ds_system(y, p, beta, b, fs)
    ok = True
    if held == DS_ALL:
        u0 = 0.0
        u1 = 0.0
    else:
        ok, u0, u1, lam = _ds_one_stuck(r[0], r[1], r[2], r[3], r[4], r[6], r[7], held)
        w[_HOLD + held] = lam
    if held == 2 or held == DS_ALL:
        psidd = 0.0  # held exactly, not to roundoff
    else:
        psidd = r[5] + r[6] * u0 + r[7] * u1
    ax = r[8] + r[9] * u0 + r[10] * u1
    ay = r[11] + r[12] * u0 + r[13] * u1
    az = r[14] + r[15] * u0 + r[16] * u1
    res = (1.0 if ok else 0.0, u0, u1, 0.0, psidd, r[18], r[19], r[20], ax, ay, az, r[17])
    store_rates(y, 0.0, res, w)
    return (ok, d1, d2, 0.0, r[17], u0, u1, 0.0, psidd, r[18], r[19])


@njit(cache=True)
def ds_rest_margin(y, p, beta, b):
    """How far (N·m) the ds state at rest is inside the set of forces friction can hold.

    With u = 0 every slot is stuck iff the reduced force f (no friction) lies in the
    zonotope c_r1 [−1, 1] n_0 + c_r1 [−1, 1] n_1 + c_r2 [−1, 1] n_2, the hexagon
    |f0| ≤ c_r1 + c_r2 |k|, |f1| ≤ c_r1 + c_r2 |k|, |f0 + f1| ≤ 2 c_r1 (k = (|k|, −|k|)
    in ds). Returns the smallest of the three margins: ≥ 0 holds, < 0 breaks away.
    """
    return _rest_margin(p, _ds_system(y, p, beta, b, (0.0, 0.0, 0.0)))


@njit(cache=True)
def _rest_margin(p, r):
    """`ds_rest_margin` from the ds system ``r`` (`sys_ds` at rest with no slip force)."""
    c1 = p[P_c_r1]
    c2k = p[P_c_r2] * abs(r[6])
    f0 = r[3]
    f1 = r[4]
    return min(c1 + c2k - abs(f0), c1 + c2k - abs(f1), 2.0 * c1 - abs(f0 + f1))


@njit(cache=True)
def _ds_phi(a00, a01, a11, f0, f1, c, n0, n1, z, x0, x1):
    """Φ(x) = ½ xᵀA x − f·x + Σ_{k in z} c_k |n_k·x| (the maximal-dissipation objective)."""
    v = 0.5 * (a00 * x0 * x0 + 2.0 * a01 * x0 * x1 + a11 * x1 * x1) - f0 * x0 - f1 * x1
    for k in range(3):
        if z[k]:
            v += c[k] * abs(n0[k] * x0 + n1[k] * x1)
    return v


@njit(cache=True)
def ds_friction_state(y, p, beta, b, fs):
    """The ds friction state at y by maximal dissipation; into ``fs``.

    Slots with a nonzero velocity (θ̇1, θ̇2, k·u) slip with its sign. One zero-velocity slot
    j (u ≠ 0) sticks iff its holding force |λ_j| ≤ c_j (else it slips the way λ_j would
    push it back). At u = 0 all stick iff `ds_rest_margin` ≥ 0; else u̇ is the minimiser of
    ½ u̇ᵀA u̇ − f·u̇ + Σ c_k |n_k·u̇| among the other candidates (one slot stuck, u̇ along its
    line; or none, in each sign pattern), and the slots take the signs of n_k·u̇ there.
    y is not changed.
    """
    c1 = p[P_c_r1]
    c2 = p[P_c_r2]
    d1 = y[I_DTH1]
    d2 = y[I_DTH2]
    k0, k1 = _yaw_gain(y, p, beta, b)
    v = (d1, d2, k0 * d1 + k1 * d2)
    c = (c1, c1, c2)
    rest = d1 == 0.0 and d2 == 0.0
    nz = 0
    for k in range(3):
        if rest or v[k] == 0.0:
            fs[k] = 0.0 if c[k] > 0.0 else 1.0
            if c[k] > 0.0:
                nz += 1
        else:
            fs[k] = 1.0 if v[k] > 0.0 else -1.0
    if nz == 0:
        return
    r = _ds_system(y, p, beta, b, fs)
    a00, a01, a11, f0, f1 = r[0], r[1], r[2], r[3], r[4]
    if not rest:
        for j in range(3):
            if fs[j] == 0.0 and c[j] > 0.0:
                ok, _, _, lam = _ds_one_stuck(a00, a01, a11, f0, f1, k0, k1, j)
                if ok and abs(lam) > c[j]:
                    fs[j] = -1.0 if lam > 0.0 else 1.0
                return
        return
    if _rest_margin(p, r) >= 0.0:  # r is the system at rest: every slot without force
        return  # all stuck
    n0 = (1.0, 0.0, k0)
    n1 = (0.0, 1.0, k1)
    z = (c[0] > 0.0, c[1] > 0.0, c[2] > 0.0)
    best = math.inf
    bx0 = 0.0
    bx1 = 0.0
    bj = -1
    # one slot stuck, u̇ = t d along its line: the 1-D problem has its kink at t = 0
    for j in range(3):
        if not z[j]:
            continue
        e0 = -n1[j]
        e1 = n0[j]
        dad = a00 * e0 * e0 + 2.0 * a01 * e0 * e1 + a11 * e1 * e1
        fd = f0 * e0 + f1 * e1
        sh = 0.0
        for k in range(3):
            if z[k] and k != j:
                sh += c[k] * abs(n0[k] * e0 + n1[k] * e1)
        if not dad > 0.0 or abs(fd) <= sh:
            continue
        t = (abs(fd) - sh) / dad
        if fd < 0.0:
            t = -t
        val = _ds_phi(a00, a01, a11, f0, f1, c, n0, n1, z, t * e0, t * e1)
        if val < best:
            best, bx0, bx1, bj = val, t * e0, t * e1, j
    # no slot stuck: A u̇ = f − Σ c_k s_k n_k in each sign pattern s
    det = a00 * a11 - a01 * a01
    if det > 0.0:
        for pat in range(8):
            g0 = f0
            g1 = f1
            for k in range(3):
                if z[k]:
                    sk = 1.0 if (pat >> k) & 1 else -1.0
                    g0 -= c[k] * sk * n0[k]
                    g1 -= c[k] * sk * n1[k]
            x0 = (a11 * g0 - a01 * g1) / det
            x1 = (a00 * g1 - a01 * g0) / det
            val = _ds_phi(a00, a01, a11, f0, f1, c, n0, n1, z, x0, x1)
            if val < best * (1.0 + 1e-12) - 1e-300 and val < best:
                best, bx0, bx1, bj = val, x0, x1, -1
    if best == math.inf:
        return  # nothing moves: leave all stuck
    for k in range(3):
        if not z[k]:
            continue
        if k == bj:
            fs[k] = 0.0
        else:
            s = n0[k] * bx0 + n1[k] * bx1
            fs[k] = 1.0 if s > 0.0 else -1.0


@njit(cache=True)
def ds_friction_event(y, kf, p, beta, b, w, fs):
    """A ds friction event of slot ``kf``; updates y (snaps) and ``fs`` in place.

    A slipping slot that reached zero velocity: that velocity is set to exactly zero (the yaw
    slot: θ̇1 = θ̇2 = their mean; two zero slots: u = 0), ψ̇ = k·u, and the state is decided
    again (`ds_friction_state`). One stuck slot that can no longer hold slips the way its
    holding force pushed (−sgn λ); all stuck at a rest that no longer holds: decided again.
    """
    held = ds_held(p, fs)
    if fs[kf] == 0.0 and held != DS_ALL:
        deriv_coulomb_ds(y, p, beta, b, w, fs)
        fs[kf] = -1.0 if w[_HOLD + kf] > 0.0 else 1.0
        return
    if fs[kf] != 0.0:
        k0, k1 = _yaw_gain(y, p, beta, b)
        if held >= 0:
            y[I_DTH1] = 0.0
            y[I_DTH2] = 0.0
        elif kf < 2:
            y[I_DTH1 + kf] = 0.0
        else:
            m = 0.5 * (y[I_DTH1] + y[I_DTH2])
            y[I_DTH1] = m
            y[I_DTH2] = m
        y[I_DPSI] = k0 * y[I_DTH1] + k1 * y[I_DTH2]
        if y[I_DTH1] == 0.0 and y[I_DTH2] == 0.0:
            y[I_DPSI] = 0.0
    ds_friction_state(y, p, beta, b, fs)


# ----------------------------------------------------------------------------- dispatch
@njit(cache=True)
def deriv(y, mode, p, beta, b, w, fs):
    """(ok, the 10 state derivatives) as a tuple; leaves q̈, q̇ in W_QDD, W_QD.

    The friction law is ``p[P_FRICTION_MODEL]``; ``fs`` is the Coulomb friction state (see
    `bigfoot_gym.sim.friction`), used only with the Coulomb law in single support. An
    unknown law code fails the evaluation (ok = False) instead of running another law.
    """
    law = int(p[P_FRICTION_MODEL])
    if law == FRICTION_COULOMB:
        if mode == MODE_DS:
            return deriv_coulomb_ds(y, p, beta, b, w, fs)
        return deriv_coulomb(y, mode, p, beta, b, w, fs)
    if law == FRICTION_TANH or law == FRICTION_COULOMB:
        return deriv_tanh(y, mode, p, beta, b, w)
    return (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
