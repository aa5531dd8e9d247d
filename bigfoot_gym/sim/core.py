"""Numba core of the hybrid simulator: right-hand side, impact map, guards, integrator.

Pure functions of arrays (no RNG, no Python objects). The integrated state is

    y = (θ1, θ2, φ, ψ, θ̇1, θ̇2, φ̇, ψ̇, X, Y)    (rad, rad/s, m)

where (X, Y) is the shaft centre D in the platform frame (a quadrature: it does not enter
the dynamics); its height Z follows from φ and the contact state (holonomic constraint).
Contact states ("modes"): 0 = a (leg-A inner edge), 1 = b (leg-B inner edge), 2 = c (leg-A
curved sole), 3 = d (leg-B curved sole), 4 = double support on both inner edges.

Every contact state is a set of no-slip constraints q̇ = B(q) u on the 7 floating-base
coordinates q = (θ1, θ2, φ, ψ, X, Y, Z); the dynamics are the projection
Bᵀ M B u̇ = Bᵀ (Q − h − M Ḃ u) with M, h, B, Ḃu from the generated kernels.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import (
    P_FIELD_FRAME,
    P_FRICTION_MODEL,
    P_H_B,
    P_L,
    P_LEG_DAMPING,
    P_c_f1,
    P_c_r1,
    P_c_r2,
    P_friction_eps,
    P_g,
    P_k_m,
    P_m_A,
    P_m_B,
    P_m_C,
    P_pitch_limit,
    P_roll_limit,
)

# ----------------------------------------------------------------------------- layout
N_Y = 10
I_TH1, I_TH2, I_PHI, I_PSI, I_DTH1, I_DTH2, I_DPHI, I_DPSI, I_X, I_Y = range(N_Y)
MODE_A, MODE_B, MODE_C, MODE_D, MODE_DS = 0, 1, 2, 3, 4
MODE_NAMES = ("a", "b", "c", "d", "ds")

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

# Solver options array (`opts`), all SI.
O_RTOL, O_ATOL, O_H0, O_HMAX, O_HMIN, O_MAXSTEPS, O_DS_SPEED, O_DS_INTERVAL, O_FIXED = range(9)
O_MAXEVENTS = 9
N_OPTS = 10
# Work array layout
W_SIZE = 256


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


# ----------------------------------------------------------------------------- small linear algebra
@njit(cache=True)
def _cholesky_solve(A, b, n, x):
    """Solve A x = b for a symmetric positive-definite n x n A (overwrites A). False if not SPD."""
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]
    return True


# ----------------------------------------------------------------------------- kinematics
@njit(cache=True)
def alpha_of(p):
    """Edge <-> sole switch angle α = asin(L / H_B) (rad)."""
    return math.asin(p[P_L] / p[P_H_B])


@njit(cache=True)
def fill_q(y, mode, p, q):
    """Floating-base coordinates q (7) from the state y and the contact state."""
    q[0] = y[I_TH1]
    q[1] = y[I_TH2]
    q[2] = y[I_PHI]
    q[3] = y[I_PSI]
    q[4] = y[I_X]
    q[5] = y[I_Y]
    st = mode if mode < 4 else 0
    q[6] = gk.height(st, q, p)


@njit(cache=True)
def fill_B(mode, q, p, B, Vs):
    """Velocity map B (7 x n): q̇ = B u. Returns n (4 in single support, 2 in double)."""
    if mode == MODE_DS:
        gk.ds_map(q, p, Vs[:, :2])
        for i in range(7):
            B[i, 0] = Vs[i, 0]
            B[i, 1] = Vs[i, 1]
        return 2
    gk.stance_map(mode, q, p, Vs[:3, :])
    for i in range(7):
        for j in range(4):
            B[i, j] = 0.0
    for j in range(4):
        B[j, j] = 1.0
        B[4, j] = Vs[0, j]
        B[5, j] = Vs[1, j]
        B[6, j] = Vs[2, j]
    return 4


@njit(cache=True)
def fill_u(y, mode, u):
    """Independent speeds of the contact state from y."""
    if mode == MODE_DS:
        u[0] = y[I_DTH1]
        u[1] = y[I_DTH2]
        return 2
    u[0] = y[I_DTH1]
    u[1] = y[I_DTH2]
    u[2] = y[I_DPHI]
    u[3] = y[I_DPSI]
    return 4


@njit(cache=True)
def field_vector(P_m, phi_m, psi_m, beta, p, b):
    """B = k_m P_m j_m in platform coordinates (N·m).

    j_m = (−cos φ_m sin ψ_m, cos φ_m cos ψ_m, sin φ_m) is the y-axis of the paper's field
    frame R_x(φ_m) R_z(ψ_m). With ``field_frame = space`` these are lab (space-frame)
    components, rotated into the platform frame by the slope.
    """
    k = p[P_k_m] * P_m
    cm = math.cos(phi_m)
    jx = -cm * math.sin(psi_m)
    jy = cm * math.cos(psi_m)
    jz = math.sin(phi_m)
    if p[P_FIELD_FRAME] > 0.5:
        S = np.empty((3, 3))
        gk.field_space_to_platform(beta, S)
        for i in range(3):
            b[i] = k * (S[i, 0] * jx + S[i, 1] * jy + S[i, 2] * jz)
    else:
        b[0] = k * jx
        b[1] = k * jy
        b[2] = k * jz


@njit(cache=True)
def generalized_forces(y, mode, p, b):
    """Applied generalized forces (Q_θ1, Q_θ2, Q_φ, Q_ψ): field, friction, leg damping.

    Paper's Q_ir (with sgn regularised as tanh(v / ε)), Q_if (absolute or relative leg
    damping) and Q_3m, Q_4m (the generated magnetic kernel). All are pure torques: nothing
    acts on X, Y, Z.
    """
    Qphi, Qpsi = gk.mag_torque(y[I_PHI], y[I_PSI], b[0], b[1], b[2])
    eps = p[P_friction_eps]
    cr1 = p[P_c_r1]
    cr2 = p[P_c_r2]
    cf = p[P_c_f1]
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
    if p[P_LEG_DAMPING] > 0.5:
        rel = cf * (d1 - d2)
        Q0 -= rel
        Q1 += rel
    else:
        Q0 -= cf * d1
        Q1 -= cf * d2
    return Q0, Q1, Qphi, Qpsi


@njit(cache=True)
def _store_rates(y, dphi, r, w):
    """Leave q̈ and q̇ (from a `dyn`-shaped result r) in w[0:14], the angles in w[16:20]."""
    w[0] = r[1]
    w[1] = r[2]
    w[2] = r[3]
    w[3] = r[4]
    w[4] = r[8]
    w[5] = r[9]
    w[6] = r[10]
    w[7] = y[I_DTH1]
    w[8] = y[I_DTH2]
    w[9] = dphi
    w[10] = r[11]
    w[11] = r[5]
    w[12] = r[6]
    w[13] = r[7]
    w[16] = y[I_TH1]
    w[17] = y[I_TH2]
    w[18] = y[I_PHI]
    w[19] = y[I_PSI]


@njit(cache=True)
def _dyn_regularised(y, mode, p, beta, b):
    """The generated reduced dynamics with the regularised (tanh) friction law."""
    Q0, Q1, Q2, Q3 = generalized_forces(y, mode, p, b)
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
def _deriv(y, mode, p, beta, b, w, fs):
    """Core of `rhs`: (ok, the 10 derivatives) as a tuple; leaves q̈, q̇ in w[0:14].

    ``fs`` is the Coulomb friction state (see `_deriv_coulomb`); it is used only with
    ``friction_model = coulomb`` in single support.
    """
    if p[P_FRICTION_MODEL] > 0.5 and mode != MODE_DS:
        return _deriv_coulomb(y, mode, p, beta, b, w, fs)
    r = _dyn_regularised(y, mode, p, beta, b)
    dphi = 0.0 if mode == MODE_DS else y[I_DPHI]
    _store_rates(y, dphi, r, w)
    ok = r[0] != 0.0
    return (ok, y[I_DTH1], y[I_DTH2], dphi, r[11], r[1], r[2], r[3], r[4], r[5], r[6])


# ----------------------------------------------------------------------------- Coulomb friction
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
def _deriv_coulomb(y, mode, p, beta, b, w, fs):
    """`_deriv` with exact sgn friction and stuck coordinates (single support only).

    Solves A u̇ = f + Σ_stuck λ_k e_k with u̇_k = 0 for the stuck slots; leaves the holding
    torques λ_k (N·m) in w[20:23] (0 for slipping slots).
    """
    Qphi, Qpsi = gk.mag_torque(y[I_PHI], y[I_PSI], b[0], b[1], b[2])
    cf = p[P_c_f1]
    d1 = y[I_DTH1]
    d2 = y[I_DTH2]
    if p[P_LEG_DAMPING] > 0.5:
        Q0 = -cf * (d1 - d2)
        Q1 = cf * (d1 - d2)
    else:
        Q0 = -cf * d1
        Q1 = -cf * d2
    st = w[28:32]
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
        w[20] = 0.0
        w[21] = 0.0
        w[22] = 0.0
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
        _store_rates(y, y[I_DPHI], rr, w)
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
    A = w[40:56].reshape((4, 4))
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
    f = w[56:60]
    f[0] = r[10]
    f[1] = r[11]
    f[2] = r[12]
    f[3] = r[13]
    # free subsystem
    Af = w[64:80].reshape((4, 4))
    ff = w[80:84]
    xf = w[84:88]
    free = w[88:92]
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
    ud = w[92:96]
    ud[0] = 0.0
    ud[1] = 0.0
    ud[2] = 0.0
    ud[3] = 0.0
    ok = True
    if nf > 0:
        ok = _cholesky_solve(Af, ff, nf, xf)
        for a in range(nf):
            ud[int(free[a])] = xf[a]
    for k in range(3):
        idx = slot_index(mode, k)
        lam = 0.0
        if st[idx] != 0.0:
            lam = -f[idx]
            for j in range(4):
                lam += A[idx, j] * ud[j]
        w[20 + k] = lam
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
    _store_rates(y, y[I_DPHI], res, w)
    return (ok, d1, d2, y[I_DPHI], y[I_DPSI], ud[0], ud[1], ud[2], ud[3], r[29], r[30])


@njit(cache=True)
def friction_init(y, mode, p, beta, b, w, fs):
    """Friction state from the velocities: slipping where nonzero, else stuck if it can hold.

    A zero-velocity slot starts stuck; stuck slots whose holding torque exceeds their
    coefficient are released, the largest excess first, until the state is consistent.
    """
    if mode == MODE_DS:
        fs[0] = 1.0
        fs[1] = 1.0
        fs[2] = 1.0
        return
    for k in range(3):
        v = y[4 + slot_index(mode, k)]
        fs[k] = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    friction_release(y, mode, p, beta, b, w, fs)


@njit(cache=True)
def friction_release(y, mode, p, beta, b, w, fs):
    """Release stuck slots that cannot hold (largest excess first), until consistent."""
    if p[P_FRICTION_MODEL] < 0.5 or mode == MODE_DS:
        return
    if fs[0] != 0.0 and fs[1] != 0.0 and fs[2] != 0.0:
        return
    for _ in range(4):
        _deriv_coulomb(y, mode, p, beta, b, w, fs)
        worst = -1
        excess = 0.0
        for k in range(3):
            c = slot_coef(p, k)
            if fs[k] == 0.0 and c > 0.0:
                e = abs(w[20 + k]) / c
                if e > 1.0 and e > excess:
                    excess = e
                    worst = k
        if worst < 0:
            return
        fs[worst] = -1.0 if w[20 + worst] > 0.0 else 1.0


@njit(cache=True)
def _rhs_row(y, mode, p, beta, b, w, K, row, fs):
    """Write f(y) into K[row]; False on failure (singular system or non-finite result)."""
    r = _deriv(y, mode, p, beta, b, w, fs)
    K[row, 0] = r[1]
    K[row, 1] = r[2]
    K[row, 2] = r[3]
    K[row, 3] = r[4]
    K[row, 4] = r[5]
    K[row, 5] = r[6]
    K[row, 6] = r[7]
    K[row, 7] = r[8]
    K[row, 8] = r[9]
    K[row, 9] = r[10]
    s = r[1] + r[2] + r[3] + r[4] + r[5] + r[6] + r[7] + r[8] + r[9] + r[10]
    return r[0] and math.isfinite(s)


@njit(cache=True)
def rhs(y, mode, p, beta, b, w, dy):
    """State derivative dy = f(y) in the given contact state. Returns False on failure.

    ``w`` is a work array of size W_SIZE; on return ``w[0:7]`` holds q̈ and ``w[7:14]`` q̇.
    The reduced dynamics Bᵀ M B u̇ = Bᵀ (Q − h − M Ḃu) are the generated `dyn` kernels.
    With ``friction_model = coulomb`` the friction state is taken from the velocities
    (`friction_init`).
    """
    fs = np.empty(3)
    friction_init(y, mode, p, beta, b, w, fs)
    r = _deriv(y, mode, p, beta, b, w, fs)
    dy[0] = r[1]
    dy[1] = r[2]
    dy[2] = r[3]
    dy[3] = r[4]
    dy[4] = r[5]
    dy[5] = r[6]
    dy[6] = r[7]
    dy[7] = r[8]
    dy[8] = r[9]
    dy[9] = r[10]
    if not r[0]:
        return False
    for i in range(N_Y):
        if not math.isfinite(dy[i]):
            return False
    return True


@njit(cache=True)
def _force_from_rates(p, beta, w, F):
    """Ground reaction F from the q̈, q̇ that the last `rhs` call left in w[0:14]."""
    q = w[16:23]
    J = w[40:61].reshape((3, 7))
    cb = w[61:64]
    gk.com_jacobian(q, p, J)
    gk.com_bias(q, w[7:14], p, cb)
    m = p[P_m_A] + p[P_m_B] + p[P_m_C]
    for k in range(3):
        s = cb[k]
        for j in range(7):
            s += J[k, j] * w[j]
        F[k] = m * s
    F[0] -= m * p[P_g] * math.sin(beta)
    F[2] += m * p[P_g] * math.cos(beta)


@njit(cache=True)
def contact_force(y, mode, p, beta, b, w, F):
    """Total ground reaction force F (3, platform frame, N) from Newton's law for the whole robot.

    Magnetic and friction loads are pure torques, so the ground force is
    m (a_G − g_vec) with a_G = J_G q̈ + J̇_G q̇. Returns False if the dynamics failed.
    """
    dy = w[230:240]
    if not rhs(y, mode, p, beta, b, w, dy):
        return False
    _force_from_rates(p, beta, w, F)
    return True


# ----------------------------------------------------------------------------- impact map
@njit(cache=True)
def impact_project(y, mode_old, mode_new, p, w, y_out):
    """Plastic impact: q̇⁺ = B_new u⁺ with Bᵀ_new M (q̇⁺ − q̇⁻) = 0 (no bounce, no slip).

    The impulse acts only at the new contact point, so momentum balance projected on the
    new state's admissible motions gives u⁺ = (Bᵀ M B)⁻¹ Bᵀ M q̇⁻. Returns False on failure.
    Angles are unchanged; in double support φ is set to 0 and φ̇ = 0.
    """
    q = w[16:23]
    qdm = w[23:30]
    u = w[30:34]
    M = w[40:89].reshape((7, 7))
    B = w[103:131].reshape((7, 4))
    Vs = w[131:159].reshape((7, 4))
    Mr = w[166:182].reshape((4, 4))
    fr = w[182:186]
    up = w[186:190]
    Mq = w[190:197]
    fill_q(y, mode_old, p, q)
    n = fill_B(mode_old, q, p, B, Vs)
    fill_u(y, mode_old, u)
    for i in range(7):
        s = 0.0
        for j in range(n):
            s += B[i, j] * u[j]
        qdm[i] = s
    for i in range(N_Y):
        y_out[i] = y[i]
    if mode_new == MODE_DS:
        y_out[I_PHI] = 0.0
    fill_q(y_out, mode_new, p, q)
    gk.mass_matrix(q, p, M)
    n = fill_B(mode_new, q, p, B, Vs)
    for i in range(7):
        s = 0.0
        for j in range(7):
            s += M[i, j] * qdm[j]
        Mq[i] = s
    for a in range(n):
        s = 0.0
        for i in range(7):
            s += B[i, a] * Mq[i]
        fr[a] = s
        for c in range(n):
            s = 0.0
            for i in range(7):
                for j in range(7):
                    s += B[i, a] * M[i, j] * B[j, c]
            Mr[a, c] = s
    if not _cholesky_solve(Mr, fr, n, up):
        return False
    # q̇⁺ = B u⁺ -> the state's rates
    for i in range(4):
        s = 0.0
        for a in range(n):
            s += B[i, a] * up[a]
        y_out[I_DTH1 + i] = s
    if mode_new == MODE_DS:
        y_out[I_DPHI] = 0.0
    return True


# ----------------------------------------------------------------------------- guards
N_GUARDS = 7


@njit(cache=True)
def _phi_accel_tanh(y, mode, p, beta, b, w):
    """φ̈ in a single-support state with the regularised friction law (for ds exits).

    At φ̇ = 0 the regularised roll friction vanishes, so a foot lifts out of double support
    when the roll torque beats gravity, for either friction law.
    """
    r = _dyn_regularised(y, mode, p, beta, b)
    if r[0] == 0.0 or not math.isfinite(r[3]):
        return math.nan
    return r[3]


@njit(cache=True)
def guards(y, mode, p, beta, b, w, g, need_force, fs):
    """Guard values g[k] (event when g[k] falls from > 0 to <= 0) for the contact state.

    a: g0 = φ (impact onto B), g1 = α − φ (-> c), g2 = pitch margin of leg A, g3 = N.
    c: g0 = φ − α (-> a), g1 = roll_limit − φ (fall), g2 = pitch margin, g3 = N.
    b, d: mirror images. ds: g0 = −φ̈ with A alone on the ground (B lifts, -> a),
    g1 = φ̈ with B alone on the ground (A lifts, -> b), g2, g3 = pitch margins.
    g4..g6: Coulomb friction slots (see `_deriv_coulomb`): fs[k]·v_k while slipping (the
    velocity reaches zero), c_k − |λ_k| while stuck (the holding torque reaches c_k); +1
    with the regularised law.
    ``need_force``: 0 skips the force-based guards (they are then +1), 1 computes them,
    2 takes q̈ from the `rhs` call at y that the caller has just made (single support).
    """
    al = alpha_of(p)
    rl = p[P_roll_limit]
    pl = p[P_pitch_limit]
    phi = y[I_PHI]
    g[4] = 1.0
    g[5] = 1.0
    g[6] = 1.0
    if mode == MODE_A:
        g[0] = phi
        g[1] = al - phi
        g[2] = pl - abs(y[I_TH1])
    elif mode == MODE_C:
        g[0] = phi - al
        g[1] = rl - phi
        g[2] = pl - abs(y[I_TH1])
    elif mode == MODE_B:
        g[0] = -phi
        g[1] = al + phi
        g[2] = pl - abs(y[I_TH2])
    elif mode == MODE_D:
        g[0] = -phi - al
        g[1] = rl + phi
        g[2] = pl - abs(y[I_TH2])
    else:
        g[2] = pl - abs(y[I_TH1])
        g[3] = pl - abs(y[I_TH2])
        if need_force > 0:
            a_ = _phi_accel_tanh(y, MODE_A, p, beta, b, w)
            g[0] = -a_ if math.isfinite(a_) else 1.0
            b_ = _phi_accel_tanh(y, MODE_B, p, beta, b, w)
            g[1] = b_ if math.isfinite(b_) else 1.0
        else:
            g[0] = 1.0
            g[1] = 1.0
        return
    if need_force == 1:
        r = _deriv(y, mode, p, beta, b, w, fs)
        if not r[0]:
            need_force = 0
    if need_force > 0:
        F = w[250:253]
        _force_from_rates(p, beta, w, F)
        g[3] = F[2]
    else:
        g[3] = 1.0
    if p[P_FRICTION_MODEL] > 0.5:
        for k in range(3):
            c = slot_coef(p, k)
            if c <= 0.0:
                continue
            if fs[k] != 0.0:
                g[4 + k] = fs[k] * y[4 + slot_index(mode, k)]
            elif need_force > 0:
                g[4 + k] = c - abs(w[20 + k])


# ----------------------------------------------------------------------------- Dormand–Prince 5(4)
_C2, _C3, _C4, _C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63, _A64, _A65 = (
    9017.0 / 3168.0,
    -355.0 / 33.0,
    46732.0 / 5247.0,
    49.0 / 176.0,
    -5103.0 / 18656.0,
)
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
_E1, _E3, _E4, _E5, _E6, _E7 = (
    -71.0 / 57600.0,
    71.0 / 16695.0,
    -71.0 / 1920.0,
    17253.0 / 339200.0,
    -22.0 / 525.0,
    1.0 / 40.0,
)
# Dense output (Hairer's continuous extension of order 4), as P[stage, power-1].
_P = np.array(
    [
        [
            1.0,
            -8048581381.0 / 2820520608.0,
            8663915743.0 / 2820520608.0,
            -12715105075.0 / 11282082432.0,
        ],
        [0.0, 0.0, 0.0, 0.0],
        [
            0.0,
            131558114200.0 / 32700410799.0,
            -68118460800.0 / 10900136933.0,
            87487479700.0 / 32700410799.0,
        ],
        [
            0.0,
            -1754552775.0 / 470086768.0,
            14199869525.0 / 1410260304.0,
            -10690763975.0 / 1880347072.0,
        ],
        [
            0.0,
            127303824393.0 / 49829197408.0,
            -318862633887.0 / 49829197408.0,
            701980252875.0 / 199316789632.0,
        ],
        [0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0, -1453857185.0 / 822651844.0],
        [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0],
    ]
)


@njit(cache=True)
def _dense(y0, K, h, theta, out):
    t2 = theta * theta
    t3 = t2 * theta
    t4 = t3 * theta
    for i in range(N_Y):
        s = 0.0
        for k in range(7):
            s += K[k, i] * (_P[k, 0] * theta + _P[k, 1] * t2 + _P[k, 2] * t3 + _P[k, 3] * t4)
        out[i] = y0[i] + h * s


@njit(cache=True)
def _dp_step(y, mode, p, beta, b, h, K, w, ynew, ytmp, fs):
    """One Dormand–Prince step from y with K[0] = f(y) already set. Fills K[1..6], ynew.

    Returns False if a stage evaluation failed.
    """
    for i in range(N_Y):
        ytmp[i] = y[i] + h * _A21 * K[0, i]
    if not _rhs_row(ytmp, mode, p, beta, b, w, K, 1, fs):
        return False
    for i in range(N_Y):
        ytmp[i] = y[i] + h * (_A31 * K[0, i] + _A32 * K[1, i])
    if not _rhs_row(ytmp, mode, p, beta, b, w, K, 2, fs):
        return False
    for i in range(N_Y):
        ytmp[i] = y[i] + h * (_A41 * K[0, i] + _A42 * K[1, i] + _A43 * K[2, i])
    if not _rhs_row(ytmp, mode, p, beta, b, w, K, 3, fs):
        return False
    for i in range(N_Y):
        ytmp[i] = y[i] + h * (_A51 * K[0, i] + _A52 * K[1, i] + _A53 * K[2, i] + _A54 * K[3, i])
    if not _rhs_row(ytmp, mode, p, beta, b, w, K, 4, fs):
        return False
    for i in range(N_Y):
        ytmp[i] = y[i] + h * (
            _A61 * K[0, i] + _A62 * K[1, i] + _A63 * K[2, i] + _A64 * K[3, i] + _A65 * K[4, i]
        )
    if not _rhs_row(ytmp, mode, p, beta, b, w, K, 5, fs):
        return False
    for i in range(N_Y):
        ynew[i] = y[i] + h * (
            _B1 * K[0, i] + _B3 * K[2, i] + _B4 * K[3, i] + _B5 * K[4, i] + _B6 * K[5, i]
        )
    return _rhs_row(ynew, mode, p, beta, b, w, K, 6, fs)


@njit(cache=True)
def _error_norm(y, ynew, K, h, rtol, atol):
    s = 0.0
    for i in range(N_Y):
        e = h * (
            _E1 * K[0, i]
            + _E3 * K[2, i]
            + _E4 * K[3, i]
            + _E5 * K[4, i]
            + _E6 * K[5, i]
            + _E7 * K[6, i]
        )
        a = atol if i < I_X else atol * 1e-3  # X, Y are in metres
        sc = a + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e / sc) * (e / sc)
    return math.sqrt(s / N_Y)


# ----------------------------------------------------------------------------- event handling
@njit(cache=True)
def _locate(y0, K, h, mode, p, beta, b, w, k, ytmp, gtmp, need_force, fs):
    """Earliest θ in (0, 1] with guard k crossing zero on the dense output (Illinois)."""
    lo, hi = 0.0, 1.0
    guards(y0, mode, p, beta, b, w, gtmp, need_force, fs)
    glo = gtmp[k]
    _dense(y0, K, h, 1.0, ytmp)
    guards(ytmp, mode, p, beta, b, w, gtmp, need_force, fs)
    ghi = gtmp[k]
    side = 0
    for _ in range(80):
        if hi - lo <= 1e-14:
            break
        if ghi != glo:
            th = hi - ghi * (hi - lo) / (ghi - glo)
        else:
            th = 0.5 * (lo + hi)
        if not (lo < th < hi):
            th = 0.5 * (lo + hi)
        _dense(y0, K, h, th, ytmp)
        guards(ytmp, mode, p, beta, b, w, gtmp, need_force, fs)
        gm = gtmp[k]
        if gm > 0.0:
            lo, glo = th, gm
            if side == 1:
                ghi *= 0.5
            side = 1
        else:
            hi, ghi = th, gm
            if side == -1:
                glo *= 0.5
            side = -1
        if abs(gm) < 1e-15:
            hi = th
            break
    return hi


@njit(cache=True)
def enter_mode(y, mode, p):
    """Snap the state onto the guard surface it was switched at (removes roundoff drift)."""
    if mode == MODE_DS:
        y[I_PHI] = 0.0
        y[I_DPHI] = 0.0


@njit(cache=True)
def mode_from_phi(phi, p):
    """Single-support contact state implied by the roll angle."""
    al = alpha_of(p)
    if phi >= al:
        return MODE_C
    if phi > 0.0:
        return MODE_A
    if phi > -al:
        return MODE_B
    return MODE_D


# stop masks for `advance`
STOP_IMPACT = 1
STOP_DS = 2
STOP_EDGE = 4
STOP_FRICTION = 8
STOP_DEFAULT = STOP_IMPACT | STOP_DS


@njit(cache=True)
def advance(
    y, mode, t, t_stop, field, beta, p, opts, state, y_pre, rec_t, rec_y, rec_m, nrec, stop_mask
):
    """Advance the hybrid system with a constant field until t_stop or the first stop event.

    Args:
        y: state (10,), updated in place.
        mode: contact state at t.
        t: start time (s).
        t_stop: end time (s).
        field: (P_m, φ_m, ψ_m): dimensionless power and field angles (rad), held constant.
        beta: slope (rad).
        p: parameter array (`BigFootParams.to_array`).
        opts: solver options (see `make_opts`).
        state: (5,) carried solver state between calls: [h, time of last impact,
            number of accepted steps, number of rhs evaluations, rejected steps].
        y_pre: (10,) receives the pre-impact state when the call ends on an impact.
        rec_t: recording buffer of times (accepted step ends and event points); pass
            zero-length buffers to record nothing.
        rec_y: recording buffer of states (n, 10).
        rec_m: recording buffer of contact states.
        nrec: number of records already in the buffers.
        stop_mask: STOP_* bits: which non-terminal events end the call.

    Returns:
        (event, mode, t, nrec): the event code (EV_*), the contact state, time and record count.
    """
    cap = rec_t.shape[0]
    w = np.empty(W_SIZE)
    K = np.empty((7, N_Y))
    ynew = np.empty(N_Y)
    ytmp = np.empty(N_Y)
    ye = np.empty(N_Y)
    g0 = np.empty(N_GUARDS)
    g1 = np.empty(N_GUARDS)
    gt = np.empty(N_GUARDS)
    b = np.empty(3)
    field_vector(field[0], field[1], field[2], beta, p, b)
    rtol, atol = opts[O_RTOL], opts[O_ATOL]
    hmax, hmin = opts[O_HMAX], opts[O_HMIN]
    fixed = opts[O_FIXED]
    h = state[0] if state[0] > 0.0 else opts[O_H0]
    if fixed > 0.0:
        h = fixed
    max_steps = int(opts[O_MAXSTEPS])
    max_events = int(opts[O_MAXEVENTS])
    n_events = 0
    steps = 0
    rejected = False
    err_old = 1e-4
    # state validity and immediate exits of double support
    for i in range(N_Y):
        if not math.isfinite(y[i]):
            return EV_FAIL_NONFINITE, mode, t, nrec
    fs = np.empty(3)
    friction_init(y, mode, p, beta, b, w, fs)
    if not _rhs_row(y, mode, p, beta, b, w, K, 0, fs):
        return EV_FAIL_NONFINITE, mode, t, nrec
    state[3] += 1
    guards(y, mode, p, beta, b, w, g0, 2, fs)
    if mode == MODE_DS:
        if g0[0] <= 0.0 or g0[1] <= 0.0:
            mode = MODE_A if g0[0] <= g0[1] else MODE_B
            if stop_mask & STOP_DS:
                return EV_DS_EXIT, mode, t, nrec
            friction_init(y, mode, p, beta, b, w, fs)
            if not _rhs_row(y, mode, p, beta, b, w, K, 0, fs):
                return EV_FAIL_NONFINITE, mode, t, nrec
            guards(y, mode, p, beta, b, w, g0, 2, fs)
    while t < t_stop:
        if steps >= max_steps:
            state[0] = h
            return EV_FAIL_STEPS, mode, t, nrec
        if nrec >= cap and cap > 0:
            state[0] = h
            return EV_BUFFER, mode, t, nrec
        hh = min(h, t_stop - t)
        last = hh >= t_stop - t
        ok = _dp_step(y, mode, p, beta, b, hh, K, w, ynew, ytmp, fs)
        state[3] += 6
        if fixed > 0.0:
            err = 0.0 if ok else 2.0
        else:
            err = _error_norm(y, ynew, K, hh, rtol, atol) if ok else 2.0
            if not math.isfinite(err):
                err = 2.0
        if err > 1.0:
            if fixed > 0.0 and not ok:
                return EV_FAIL_NONFINITE, mode, t, nrec
            # rejected: shrink, and do not grow on the next accepted step (Hairer's DOPRI5)
            h = hh * max(0.2, 0.9 * err**-0.2)
            rejected = True
            state[4] += 1
            if h < hmin:
                state[0] = h
                return EV_FAIL_STEP, mode, t, nrec
            continue
        steps += 1
        state[2] += 1
        # guards at the end of the step
        guards(ynew, mode, p, beta, b, w, g1, 2, fs)
        kev = -1
        th_ev = 2.0
        for k in range(N_GUARDS):
            # A guard that starts at exactly 0 (the state was just put on it by a switch)
            # counts as crossed when it ends below 0: it must have risen and come back.
            if (g0[k] > 0.0 and g1[k] <= 0.0) or (g0[k] == 0.0 and g1[k] < 0.0):
                # only the force-based guards need the dynamics at the trial points
                force_based = (
                    (mode == MODE_DS and k < 2)
                    or (mode != MODE_DS and k == 3)
                    or (k >= 4 and fs[k - 4] == 0.0)
                )
                nf = 1 if force_based else 0
                th = _locate(y, K, hh, mode, p, beta, b, w, k, ytmp, gt, nf, fs)
                if th < th_ev:
                    th_ev = th
                    kev = k
        if fixed <= 0.0:
            # PI step-size control (Gustafsson; β = 0.04 as in Hairer's DOPRI5)
            e = max(err, 1e-10)
            fac = 0.9 * e**-0.17 * err_old**0.04
            fac = min(1.0 if rejected else 10.0, max(0.2, fac))
            err_old = max(e, 1e-4)
            rejected = False
            if not last:
                h = min(hmax, hh * fac)
        if kev < 0:
            t = t_stop if last else t + hh
            for i in range(N_Y):
                y[i] = ynew[i]
            for i in range(N_Y):
                K[0, i] = K[6, i]
            for k in range(N_GUARDS):
                g0[k] = g1[k]
            if cap > 0:
                rec_t[nrec] = t
                rec_m[nrec] = mode
                for i in range(N_Y):
                    rec_y[nrec, i] = y[i]
                nrec += 1
            continue
        # ---- an event inside the step: move to it
        n_events += 1
        if n_events > max_events:
            state[0] = h
            return EV_FAIL_EVENTS, mode, t, nrec
        _dense(y, K, hh, th_ev, ye)
        t = t + th_ev * hh
        for i in range(N_Y):
            y[i] = ye[i]
        if cap > 0 and nrec < cap:
            rec_t[nrec] = t
            rec_m[nrec] = mode
            for i in range(N_Y):
                rec_y[nrec, i] = y[i]
            nrec += 1
        ev = -1
        new_mode = mode
        if kev >= 4:
            # Coulomb friction: a slipping coordinate reached zero velocity, or a stuck one
            # can no longer be held
            kf = kev - 4
            if fs[kf] != 0.0:
                y[4 + slot_index(mode, kf)] = 0.0
                fs[kf] = 0.0
            else:
                _deriv_coulomb(y, mode, p, beta, b, w, fs)
                fs[kf] = -1.0 if w[20 + kf] > 0.0 else 1.0
            friction_release(y, mode, p, beta, b, w, fs)
            ev = EV_FRICTION
        elif mode == MODE_DS:
            if kev == 0:
                new_mode = MODE_A
                ev = EV_DS_EXIT
            elif kev == 1:
                new_mode = MODE_B
                ev = EV_DS_EXIT
            else:
                ev = EV_FALL
        elif kev == 3:
            ev = EV_LIFTOFF
        elif kev == 2:
            ev = EV_FALL
        elif kev == 1:
            if mode == MODE_A or mode == MODE_B:
                ev = EV_EDGE
                new_mode = MODE_C if mode == MODE_A else MODE_D
                y[I_PHI] = alpha_of(p) if mode == MODE_A else -alpha_of(p)
            else:
                ev = EV_FALL
        else:  # kev == 0
            if mode == MODE_C or mode == MODE_D:
                ev = EV_EDGE
                new_mode = MODE_A if mode == MODE_C else MODE_B
                y[I_PHI] = alpha_of(p) if mode == MODE_C else -alpha_of(p)
            else:
                # stance switch at φ = 0: plastic impact
                y[I_PHI] = 0.0
                for i in range(N_Y):
                    y_pre[i] = y[i]
                target = MODE_B if mode == MODE_A else MODE_A
                if not impact_project(y_pre, mode, target, p, w, y):
                    return EV_FAIL_NONFINITE, mode, t, nrec
                moving_in = y[I_DPHI] < 0.0 if target == MODE_B else y[I_DPHI] > 0.0
                zeno = (abs(y[I_DPHI]) < opts[O_DS_SPEED]) or (t - state[1] < opts[O_DS_INTERVAL])
                state[1] = t
                if moving_in and not zeno:
                    new_mode = target
                    ev = EV_IMPACT
                else:
                    if not impact_project(y_pre, mode, MODE_DS, p, w, y):
                        return EV_FAIL_NONFINITE, mode, t, nrec
                    new_mode = MODE_DS
                    ev = EV_DS_ENTER
        state[0] = h
        if ev == EV_FALL or ev == EV_LIFTOFF:
            return ev, mode, t, nrec
        if new_mode != mode:
            friction_init(y, new_mode, p, beta, b, w, fs)
        mode = new_mode
        enter_mode(y, mode, p)
        if not _rhs_row(y, mode, p, beta, b, w, K, 0, fs):
            return EV_FAIL_NONFINITE, mode, t, nrec
        state[3] += 1
        guards(y, mode, p, beta, b, w, g0, 2, fs)
        if mode == MODE_DS and (g0[0] <= 0.0 or g0[1] <= 0.0):
            # double support that cannot hold: leave it at once
            mode = MODE_A if g0[0] <= g0[1] else MODE_B
            friction_init(y, mode, p, beta, b, w, fs)
            if not _rhs_row(y, mode, p, beta, b, w, K, 0, fs):
                return EV_FAIL_NONFINITE, mode, t, nrec
            guards(y, mode, p, beta, b, w, g0, 2, fs)
            if ev == EV_DS_ENTER:
                ev = EV_IMPACT
        if cap > 0 and nrec < cap:
            rec_t[nrec] = t
            rec_m[nrec] = mode
            for i in range(N_Y):
                rec_y[nrec, i] = y[i]
            nrec += 1
        stop = (
            (ev == EV_IMPACT and (stop_mask & STOP_IMPACT))
            or ((ev == EV_DS_ENTER or ev == EV_DS_EXIT) and (stop_mask & STOP_DS))
            or (ev == EV_EDGE and (stop_mask & STOP_EDGE))
            or (ev == EV_FRICTION and (stop_mask & STOP_FRICTION))
        )
        if stop:
            return ev, mode, t, nrec
    state[0] = h
    return EV_TIME, mode, t, nrec


# ----------------------------------------------------------------------------- energy
@njit(cache=True)
def energy(y, mode, p, beta):
    """Total mechanical energy T + V (J) of the state in the given contact state."""
    w = np.empty(W_SIZE)
    q = w[16:23]
    qd = w[23:30]
    u = w[30:34]
    B = w[103:131].reshape((7, 4))
    Vs = w[131:159].reshape((7, 4))
    fill_q(y, mode, p, q)
    n = fill_B(mode, q, p, B, Vs)
    fill_u(y, mode, u)
    for i in range(7):
        s = 0.0
        for j in range(n):
            s += B[i, j] * u[j]
        qd[i] = s
    return gk.kinetic_energy(q, qd, p) + gk.potential_energy(q, p, beta)


@njit(cache=True)
def energies(Y, modes, p, beta):
    """Total mechanical energy (J) of each row of Y in its contact state."""
    n = Y.shape[0]
    out = np.empty(n)
    for k in range(n):
        out[k] = energy(Y[k], modes[k], p, beta)
    return out
