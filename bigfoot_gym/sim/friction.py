"""Friction laws of the contact: each law is one full derivative evaluation of the dynamics.

Two laws, selected by the integer code ``p[P_FRICTION_MODEL]`` (`FRICTION_MODEL_CODES`):

- ``tanh`` (`FRICTION_TANH`): the paper's rolling friction −c sgn(v) regularised as
  −c tanh(v / ε); smooth, so the continuous phases need no friction events.
- ``coulomb`` (`FRICTION_COULOMB`): exact sgn friction in single support, with stuck
  coordinates held at zero velocity while the holding torque stays within ±c (three "slots":
  the stance leg's pitch θ with c_r1, φ and ψ with c_r2). Double support keeps the regularised
  law.

Both leave q̈ and q̇ in the scratch array's result regions (`bigfoot_gym.sim.layout`).
`deriv` (at the end) dispatches on the code; a new law is one more function here, one more
branch in `deriv` and one more code in `bigfoot_gym.model.params.FRICTION_MODEL_CODES`.
"""

from __future__ import annotations

import math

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
    I_DPHI,
    I_DPSI,
    I_DTH1,
    I_DTH2,
    I_PHI,
    I_PSI,
    I_TH1,
    I_TH2,
    MODE_A,
    MODE_B,
    MODE_C,
    MODE_D,
    MODE_DS,
    W_FREE_A,
    W_FREE_F,
    W_FREE_IDX,
    W_FREE_X,
    W_HOLD,
    W_STUCK,
    W_SYS_A,
    W_SYS_F,
    W_UDOT,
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
    if mode == MODE_A or mode == MODE_C or mode == MODE_DS:
        Q0 -= cr1 * math.tanh(d1 / eps)
    if mode == MODE_B or mode == MODE_D or mode == MODE_DS:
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
    """Index in u = (θ̇1, θ̇2, φ̇, ψ̇) of friction slot k in a single-support state."""
    if k == 0:
        return 0 if (mode == MODE_A or mode == MODE_C) else 1
    return k + 1


@njit(cache=True)
def slot_coef(p, k):
    """Coulomb coefficient (N·m) of friction slot k."""
    return p[P_c_r1] if k == 0 else p[P_c_r2]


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
        c = slot_coef(p, k)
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

    A zero-velocity slot starts stuck; stuck slots whose holding torque exceeds their
    coefficient are released, the largest excess first, until the state is consistent.
    Double support, flight and sliding have no Coulomb slots (all marked slipping).
    """
    if mode >= MODE_DS:
        fs[0] = 1.0
        fs[1] = 1.0
        fs[2] = 1.0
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
            c = slot_coef(p, k)
            if fs[k] == 0.0 and c > 0.0:
                e = abs(w[_HOLD + k]) / c
                if e > 1.0 and e > excess:
                    excess = e
                    worst = k
        if worst < 0:
            return
        fs[worst] = -1.0 if w[_HOLD + worst] > 0.0 else 1.0


# ----------------------------------------------------------------------------- dispatch
@njit(cache=True)
def deriv(y, mode, p, beta, b, w, fs):
    """(ok, the 10 state derivatives) as a tuple; leaves q̈, q̇ in W_QDD, W_QD.

    The friction law is ``p[P_FRICTION_MODEL]``; ``fs`` is the Coulomb friction state (see
    `bigfoot_gym.sim.friction`), used only with the Coulomb law in single support. An
    unknown law code fails the evaluation (ok = False) instead of running another law.
    """
    law = int(p[P_FRICTION_MODEL])
    if law == FRICTION_COULOMB and mode != MODE_DS:
        return deriv_coulomb(y, mode, p, beta, b, w, fs)
    if law == FRICTION_TANH or law == FRICTION_COULOMB:
        return deriv_tanh(y, mode, p, beta, b, w)
    return (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
