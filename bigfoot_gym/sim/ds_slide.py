"""Double support with a friction cone, and sliding on both feet: the state "ds_slide".

Double support (ds) keeps both inner edges on the ground at φ = 0. At φ = 0 the velocities
of the two contact points along the shaft's lateral direction ĵ = (−sin ψ, cos ψ) are the
same for every q̇ (the legs pitch about the shaft axis, and the lateral velocity of a point
on that axis does not depend on the pitch rates), so only the sum of the feet's lateral
forces acts: their split is statically indeterminate. With a finite ``mu`` double support
holds while *some* split puts both feet inside their cones (`ds_cone_margin`); when none
does, the robot slides on both feet.

"ds_slide" (`MODE_DSS`) is the floating base (`bigfoot_gym.sim.free`) with both normal
constraints, which hold φ = 0 and Z = H; θ1, θ2, ψ, X, Y and their rates are integrated
(y[I_Z] = y[I_DZ] = 0 and φ, φ̇ stay exactly 0). Each foot is stuck or slides, never both
stuck (that is ds):

- a stuck foot adds its two tangential rows to the constraints (a foot's force inside its
  cone is its guard, `G_CONE`);
- a sliding foot gets kinetic friction −μ λ_i d_i. When the other foot is stuck the shared
  lateral slip is zero and the foot slides along σ î (σ = ±1, phase `PH_ONE`); when both
  slide each foot's d_i follows its own phase, as a single slide's does (`free`): fast,
  d_i = v_i / |v_i|; slow, its consistent direction, a_i × d_i = 0 (one slow foot: the root
  nearest its reference s0_i; both slow: the pair that Newton's method reaches from the two
  references).

The rolling friction of both feet acts as in ds: c_r1 on θ1 and θ2 and c_r2 on ψ, as −c
tanh(v / ε) under the regularised law and as exact Coulomb slots (fs[FS_SLOT:]) under the
Coulomb law, held the way a loaded slide holds its slots (`free._free_accel`).

All contact forces come from one operator: with the six rows J6 = (n_A, n_B, x_A, y_A,
x_B, y_B) of both feet's contact Jacobians (platform frame), the forces Λ6 add W Λ6 to the
contact accelerations a0 = J6 M⁻¹ f + J̇6 q̇ (W = J6 M⁻¹ J6ᵀ, of rank 5) and M⁻¹ J6ᵀ Λ6 to
q̈. See docs/model.md, "Sliding in double support".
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
    P_mu,
    P_slow_slip_speed,
)
from bigfoot_gym.sim.field import magnetic_torque
from bigfoot_gym.sim.friction import (
    DS_ALL,
    deriv,
    ds_held,
    forces_tanh,
    hold_slots,
    leg_damping,
    slot_coef,
    slot_index,
)
from bigfoot_gym.sim.kinematics import fill_q, fill_rates
from bigfoot_gym.sim.layout import (
    FS_FOOT_B,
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
    MODE_DS,
    PH_FAST,
    PH_ONE,
    PH_SLOW,
    PH_STUCK,
    SLIP_STOP,
    SLOW_HYSTERESIS,
    W_DSS,
    W_HOLD,
    W_Q,
    W_QD,
    W_QDD,
)
from bigfoot_gym.sim.linalg import cholesky_apply, cholesky_factor, gauss_solve

_QDD, _QD, _Q, _HOLD, _DSS = W_QDD[0], W_QD[0], W_Q[0], W_HOLD[0], W_DSS[0]

# the local work array of the ds_slide system (`_system`): its views
_M, _F, _X, _J, _JD, _Z, _W, _A0, _QQ, _QV, _SV = 0, 49, 56, 63, 105, 111, 153, 189, 195, 202, 209
_WS = 251
#: The scan of one slow foot's direction: brackets of SCAN_STEP (rad) out from s0.
SCAN_STEP = math.pi / 90.0
SCAN_STEPS = 90


@njit(cache=True)
def _views(ws):
    M = ws[_M:_F].reshape((7, 7))
    J = ws[_J:_JD].reshape((6, 7))
    Z = ws[_Z:_W].reshape((6, 7))
    W = ws[_W:_A0].reshape((6, 6))
    return M, ws[_F:_X], ws[_X:_J], J, ws[_JD:_Z], Z, W, ws[_A0:_QQ], ws[_QQ:_QV], ws[_QV:_SV]


@njit(cache=True)
def both_rows(q, qd, p, J6, jd6):
    """The six contact rows of both feet at ds (n_A, n_B, x_A, y_A, x_B, y_B) and J̇6 q̇."""
    Ja = np.empty((3, 7))
    Jb = np.empty((3, 7))
    ja = np.empty(3)
    jb = np.empty(3)
    gk.contact_jacobian(0, q, p, Ja)
    gk.contact_jacobian(1, q, p, Jb)
    gk.contact_jdot(0, q, qd, p, ja)
    gk.contact_jdot(1, q, qd, p, jb)
    for j in range(7):
        J6[0, j] = Ja[2, j]
        J6[1, j] = Jb[2, j]
        J6[2, j] = Ja[0, j]
        J6[3, j] = Ja[1, j]
        J6[4, j] = Jb[0, j]
        J6[5, j] = Jb[1, j]
    jd6[0] = ja[2]
    jd6[1] = jb[2]
    jd6[2] = ja[0]
    jd6[3] = ja[1]
    jd6[4] = jb[0]
    jd6[5] = jb[1]


@njit(cache=True)
def dss_rates(y, p, q, qd):
    """The coordinates q and rates q̇ (7 each) of a ds_slide state: Z = H, Ż = 0 (φ = φ̇ = 0)."""
    fill_q(y, MODE_DS, p, q)
    for i in range(4):
        qd[i] = y[I_DTH1 + i]
    qd[4] = y[I_DX]
    qd[5] = y[I_DY]
    qd[6] = 0.0


@njit(cache=True)
def slips(y, p):
    """The slips v_A, v_B (platform x, y; m/s) of the feet of a ds_slide state."""
    q = np.empty(7)
    qd = np.empty(7)
    dss_rates(y, p, q, qd)
    J6 = np.empty((6, 7))
    jd6 = np.empty(6)
    both_rows(q, qd, p, J6, jd6)
    v = np.zeros(4)
    for r in range(4):
        for j in range(7):
            v[r] += J6[2 + r, j] * qd[j]
    return v


@njit(cache=True)
def _system(y, p, beta, b, fs, ws):
    """The ds_slide system at y into the work array ``ws`` (`_views`); False if M fails.

    M (factored, the stuck Coulomb slots held as in `free._free_accel`), f = Q − h, x = M⁻¹ f,
    J6 (the stuck slots' columns zeroed), J̇6 q̇, Z = (M⁻¹ J6ᵀ)ᵀ, W = J6 M⁻¹ J6ᵀ and a0.
    The stuck slots' rows of M, entries of f and columns of J6 are saved for `_hold`.
    """
    M, f, x, J6, jd6, Z, W, a0, q, qd = _views(ws)
    sv = ws[_SV:_WS]
    dss_rates(y, p, q, qd)
    gk.free_mass_bias(q, qd, p, beta, M, f)
    coul = int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB
    if coul:
        Qphi, Qpsi = magnetic_torque(y, b)
        D0, D1 = leg_damping(y, p)
    else:
        D0, D1, Qphi, Qpsi = forces_tanh(y, np.int64(MODE_DS), p, b)
    f[0] = D0 - f[0]
    f[1] = D1 - f[1]
    f[2] = Qphi - f[2]
    f[3] = Qpsi - f[3]
    for i in range(4, 7):
        f[i] = -f[i]
    both_rows(q, qd, p, J6, jd6)
    if coul:
        hold_slots(M, f, J6, np.int64(MODE_DS), p, fs, sv)
    if not cholesky_factor(M, 7):
        return False
    cholesky_apply(M, f, 7, x)
    for c in range(6):
        for j in range(7):
            Z[c, j] = J6[c, j]
        cholesky_apply(M, Z[c], 7, Z[c])
    for r in range(6):
        s = jd6[r]
        for j in range(7):
            s += J6[r, j] * x[j]
        a0[r] = s
        for c in range(6):
            s = 0.0
            for j in range(7):
                s += J6[r, j] * Z[c, j]
            W[r, c] = s
    return True


@njit(cache=True)
def _both(W, a0, mu, ax, ay, bx, by, L):
    """Λ6 into L with both feet sliding, friction along −(ax, ay) and −(bx, by); ok flag."""
    k00 = W[0, 0] - mu * (W[0, 2] * ax + W[0, 3] * ay)
    k01 = W[0, 1] - mu * (W[0, 4] * bx + W[0, 5] * by)
    k10 = W[1, 0] - mu * (W[1, 2] * ax + W[1, 3] * ay)
    k11 = W[1, 1] - mu * (W[1, 4] * bx + W[1, 5] * by)
    det = k00 * k11 - k01 * k10
    if not abs(det) > 0.0:
        return False
    la = (-a0[0] * k11 + a0[1] * k01) / det
    lb = (-a0[1] * k00 + a0[0] * k10) / det
    L[0] = la
    L[1] = lb
    L[2] = -mu * la * ax
    L[3] = -mu * la * ay
    L[4] = -mu * lb * bx
    L[5] = -mu * lb * by
    return True


@njit(cache=True)
def _one(W, a0, mu, stuck, dx, dy, L):
    """Λ6 into L with foot ``stuck`` (0 = A, 1 = B) stuck and the other along −μ λ (dx, dy)."""
    rows = (0, 1, 2, 3) if stuck == 0 else (0, 1, 4, 5)
    A = np.empty((4, 4))
    r4 = np.empty(4)
    z = np.empty(4)
    for i in range(4):
        r = rows[i]
        if stuck == 0:
            A[i, 0] = W[r, 0]
            A[i, 1] = W[r, 1] - mu * (W[r, 4] * dx + W[r, 5] * dy)
            A[i, 2] = W[r, 2]
            A[i, 3] = W[r, 3]
        else:
            A[i, 0] = W[r, 0] - mu * (W[r, 2] * dx + W[r, 3] * dy)
            A[i, 1] = W[r, 1]
            A[i, 2] = W[r, 4]
            A[i, 3] = W[r, 5]
        r4[i] = -a0[r]
    if not gauss_solve(A, r4, 4, z):
        return False
    L[0] = z[0]
    L[1] = z[1]
    if stuck == 0:
        L[2] = z[2]
        L[3] = z[3]
        L[4] = -mu * z[1] * dx
        L[5] = -mu * z[1] * dy
    else:
        L[2] = -mu * z[0] * dx
        L[3] = -mu * z[0] * dy
        L[4] = z[2]
        L[5] = z[3]
    return True


@njit(cache=True)
def _accel(W, a0, L, a):
    """The contact accelerations a = a0 + W Λ6 (6)."""
    for r in range(6):
        s = a0[r]
        for c in range(6):
            s += W[r, c] * L[c]
        a[r] = s


@njit(cache=True)
def _residual(W, a0, mu, ta, tb):
    """(a_A × d_A, a_B × d_B, a_A·d_A, a_B·d_B, λ_A, λ_B) with both sliding along the angles."""
    ax = math.cos(ta)
    ay = math.sin(ta)
    bx = math.cos(tb)
    by = math.sin(tb)
    L = np.empty(6)
    if not _both(W, a0, mu, ax, ay, bx, by, L):
        return math.nan, math.nan, math.nan, math.nan, math.nan, math.nan
    a = np.empty(6)
    _accel(W, a0, L, a)
    return (
        a[2] * ay - a[3] * ax,
        a[4] * by - a[5] * bx,
        a[2] * ax + a[3] * ay,
        a[4] * bx + a[5] * by,
        L[0],
        L[1],
    )


@njit(cache=True)
def _foot_res(W, a0, mu, foot, th, other):
    """a_i × d_i of foot ``foot`` along angle ``th``, the other foot along angle ``other``."""
    if foot == 0:
        return _residual(W, a0, mu, th, other)[0]
    return _residual(W, a0, mu, other, th)[1]


@njit(cache=True)
def one_slow(W, a0, mu, foot, other, t0):
    """The slow direction (angle) of one foot, the other's fixed at angle ``other``.

    The root of a_i(θ) × d_i(θ) nearest in angle to ``t0`` (its reference s0): brackets of
    SCAN_STEP out from t0 on either side in turn, the first with a change of sign bisected;
    t0 where there is none (the single slide's rule, `free.slow_direction`).
    """
    c0 = _foot_res(W, a0, mu, foot, t0, other)
    if c0 == 0.0 or not math.isfinite(c0):
        return t0
    cp = c0
    cm = c0
    for k in range(1, SCAN_STEPS + 1):
        for side in range(2):
            sg = 1.0 if side == 0 else -1.0
            far = t0 + sg * k * SCAN_STEP
            near = far - sg * SCAN_STEP
            cn = cp if side == 0 else cm
            cf = _foot_res(W, a0, mu, foot, far, other)
            if (cf <= 0.0) != (cn <= 0.0) or cf == 0.0:
                lo = near
                hi = far
                clo = cn
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    cmid = _foot_res(W, a0, mu, foot, mid, other)
                    if (cmid <= 0.0) == (clo <= 0.0):
                        lo = mid
                        clo = cmid
                    else:
                        hi = mid
                return 0.5 * (lo + hi)
            if side == 0:
                cp = cf
            else:
                cm = cf
    return t0


@njit(cache=True)
def _pair_res(W, a0, mu, x0, x1, g):
    """The residuals of the pair at the angles (x0, x1), their scale and whether it is degenerate.

    (a_A × d_A, a_B × d_B, max(|a_A|, |a_B|, g), degenerate): one foot's acceleration below
    DEGENERATE of the other's while that one is above DEGENERATE g (the foot does not slip:
    it is held on its cone's edge).
    """
    r = _residual(W, a0, mu, x0, x1)
    # |a_i| from its components across and along d_i
    na = math.sqrt(r[0] * r[0] + r[2] * r[2])
    nb = math.sqrt(r[1] * r[1] + r[3] * r[3])
    big = max(na, nb)
    deg = big > DEGENERATE * g and min(na, nb) <= DEGENERATE * big
    return r[0], r[1], max(big, g), deg


#: A pair of slow directions where one foot's acceleration is below this fraction of the
#: other's (and the other's above this fraction of g) is degenerate: that foot is held on
#: its cone's edge rather than sliding, and `both_slow` looks further.
DEGENERATE = 1e-6
#: Newton's method for the pair: iterations, the finite-difference step (rad), the largest
#: step (rad), the residual of convergence (ulps of the scale of `_pair_res`).
PAIR_NEWTON = 30
PAIR_STEP = 1e-7
PAIR_MAX_STEP = 0.5
PAIR_ULPS = 64.0


@njit(cache=True)
def both_slow(W, a0, mu, ta, tb, g):
    """The pair of slow directions (angles) that Newton's method reaches from (ta, tb).

    Solves a_A × d_A = 0 and a_B × d_B = 0 (central-difference Jacobian, steps of at most
    PAIR_MAX_STEP), to a residual of PAIR_ULPS ulps of the accelerations (at least g: a slide
    that starts on the cone's edge has its references as a root with accelerations near
    zero), or a step below 1e-14 rad with a residual below 1e-9 of them. (ok, θ_A, θ_B); not
    ok (and the start) where it does not converge or converges to a degenerate pair.
    """
    eps = 2.220446049250313e-16
    x0 = ta
    x1 = tb
    h = PAIR_STEP
    for _ in range(PAIR_NEWTON):
        r0, r1, sc, deg = _pair_res(W, a0, mu, x0, x1, g)
        if not (math.isfinite(r0) and math.isfinite(r1)):
            return False, ta, tb
        if max(abs(r0), abs(r1)) <= PAIR_ULPS * eps * sc:
            return (not deg), x0, x1
        pa0, pa1, _, _ = _pair_res(W, a0, mu, x0 + h, x1, g)
        ma0, ma1, _, _ = _pair_res(W, a0, mu, x0 - h, x1, g)
        pb0, pb1, _, _ = _pair_res(W, a0, mu, x0, x1 + h, g)
        mb0, mb1, _, _ = _pair_res(W, a0, mu, x0, x1 - h, g)
        j00 = (pa0 - ma0) / (2.0 * h)
        j10 = (pa1 - ma1) / (2.0 * h)
        j01 = (pb0 - mb0) / (2.0 * h)
        j11 = (pb1 - mb1) / (2.0 * h)
        det = j00 * j11 - j01 * j10
        if not abs(det) > 0.0 or not math.isfinite(det):
            return False, ta, tb
        s0 = -(j11 * r0 - j01 * r1) / det
        s1 = -(j00 * r1 - j10 * r0) / det
        n = max(abs(s0), abs(s1))
        if not math.isfinite(n):
            return False, ta, tb
        if n > PAIR_MAX_STEP:
            s0 *= PAIR_MAX_STEP / n
            s1 *= PAIR_MAX_STEP / n
        x0 += s0
        x1 += s1
        if n <= 1e-14:
            r0, r1, sc, deg = _pair_res(W, a0, mu, x0, x1, g)
            if max(abs(r0), abs(r1)) <= 1e-9 * sc and not deg:
                return True, x0, x1
            return False, ta, tb
    return False, ta, tb


#: The fallback of `both_slow`: Newton from the points of a grid of PAIR_GRID angles a foot
#: around the references, nearest (in the larger of the two angles) first.
PAIR_GRID = 8


@njit(cache=True)
def _pair_grid(W, a0, mu, ta, tb, g):
    """`both_slow` from the grid points around (ta, tb), nearest first; the first that converges.

    (ok, θ_A, θ_B); not ok (and the references) where none does.
    """
    step = 2.0 * math.pi / PAIR_GRID
    h = PAIR_GRID // 2
    for ring in range(1, h + 1):
        for i in range(-h, h):
            for j in range(-h, h):
                if max(abs(i), abs(j)) != ring:
                    continue
                ok, x0, x1 = both_slow(W, a0, mu, ta + i * step, tb + j * step, g)
                if ok:
                    return True, x0, x1
    return False, ta, tb


@njit(cache=True)
def _directions(y, p, fs, W, a0, J6, qd):
    """The friction directions (d_A, d_B) of a ds_slide in which both feet slide.

    Fast: along the slip (s0 where it is 0); slow: `one_slow` or `both_slow` from s0.
    """
    mu = p[P_mu]
    d = np.empty(4)
    v = np.zeros(4)
    for r in range(4):
        for j in range(7):
            v[r] += J6[2 + r, j] * qd[j]
    for foot in range(2):
        o = 0 if foot == 0 else FS_FOOT_B
        vx = v[2 * foot]
        vy = v[2 * foot + 1]
        n = math.sqrt(vx * vx + vy * vy)
        if fs[o + 2] == PH_FAST and n > 0.0:
            d[2 * foot] = vx / n
            d[2 * foot + 1] = vy / n
        else:
            d[2 * foot] = fs[o]
            d[2 * foot + 1] = fs[o + 1]
    sa = fs[2] == PH_SLOW
    sb = fs[FS_FOOT_B + 2] == PH_SLOW
    ta = math.atan2(d[1], d[0])
    tb = math.atan2(d[3], d[2])
    if sa and sb:
        ok, ta2, tb2 = both_slow(W, a0, mu, ta, tb, p[P_g])
        if not ok:
            ok, ta2, tb2 = _pair_grid(W, a0, mu, ta, tb, p[P_g])
        if ok:
            ta = ta2
            tb = tb2
    elif sa:
        ta = one_slow(W, a0, mu, 0, ta, tb)
    elif sb:
        tb = one_slow(W, a0, mu, 1, tb, ta)
    if sa:
        d[0] = math.cos(ta)
        d[1] = math.sin(ta)
    if sb:
        d[2] = math.cos(tb)
        d[3] = math.sin(tb)
    return d


@njit(cache=True)
def stuck_foot(fs):
    """The stuck foot of a ds_slide (0 = A, 1 = B), or −1 when both slide."""
    if fs[2] == PH_STUCK:
        return 0
    if fs[FS_FOOT_B + 2] == PH_STUCK:
        return 1
    return -1


@njit(cache=True)
def _solve(y, p, beta, b, fs, ws, L, d):
    """Λ6 (into L) and the directions d (4; a stuck foot's 0) of the ds_slide at y."""
    M, f, x, J6, jd6, Z, W, a0, q, qd = _views(ws)
    mu = p[P_mu]
    st = stuck_foot(fs)
    if st >= 0:
        o = FS_FOOT_B if st == 0 else 0
        c = math.cos(y[I_PSI])
        s = math.sin(y[I_PSI])
        dx = fs[o] * c
        dy = fs[o] * s
        for i in range(4):
            d[i] = 0.0
        d[2 * (1 - st)] = dx
        d[2 * (1 - st) + 1] = dy
        return _one(W, a0, mu, st, dx, dy, L)
    dd = _directions(y, p, fs, W, a0, J6, qd)
    for i in range(4):
        d[i] = dd[i]
    return _both(W, a0, mu, d[0], d[1], d[2], d[3], L)


@njit(cache=True)
def _forces(y, p, beta, b, fs, ws, L, d):
    """The ds_slide system at y into ``ws`` (`_system`), Λ6 into L and the directions into d."""
    if not _system(y, p, beta, b, fs, ws):
        return False
    return _solve(y, p, beta, b, fs, ws, L, d)


@njit(cache=True)
def _hold(p, fs, ws, qdd, L, w):
    """The holding torques of the stuck Coulomb slots into W_HOLD (0 elsewhere)."""
    sv = ws[_SV:_WS]
    coul = int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB
    for k in range(3):
        w[_HOLD + k] = 0.0
        if not coul or fs[FS_SLOT + k] != 0.0 or not slot_coef(p, k, np.int64(MODE_DS)) > 0.0:
            continue
        o = 14 * k
        t = -sv[o + 7]
        for j in range(7):
            t += sv[o + j] * qdd[j]
        for r in range(6):
            t -= sv[o + 8 + r] * L[r]
        w[_HOLD + k] = t


@njit(cache=True)
def deriv_dss(y, p, beta, b, w, out, fs):
    """Write f(y) of ds_slide into ``out`` (N_Y); False on failure.

    Leaves q̈, q̇, q in W_QDD, W_QD, W_Q (the ground force of `force_from_rates` is then the
    total of both feet), λ_A, λ_B, d_A, d_B, F_A, F_B in W_DSS and the stuck slots' holding
    torques in W_HOLD. λ may come out negative: the guards catch it where it reaches zero.
    """
    ws = np.empty(_WS)
    L = np.empty(6)
    d = np.empty(4)
    if not _forces(y, p, beta, b, fs, ws, L, d):
        return False
    M, f, x, J6, jd6, Z, W, a0, q, qd = _views(ws)
    qdd = np.empty(7)
    s = 0.0
    for j in range(7):
        v = x[j]
        for c in range(6):
            v += Z[c, j] * L[c]
        qdd[j] = v
    qdd[2] = 0.0  # φ and Z are held by the two normal rows: exactly, not to roundoff
    qdd[6] = 0.0
    _hold(p, fs, ws, qdd, L, w)
    for j in range(7):
        w[_QDD + j] = qdd[j]
        w[_QD + j] = qd[j]
        w[_Q + j] = q[j]
        s += qdd[j]
    w[_DSS] = L[0]
    w[_DSS + 1] = L[1]
    for i in range(4):
        w[_DSS + 2 + i] = d[i]
        w[_DSS + 6 + i] = L[2 + i]
    out[I_TH1] = y[I_DTH1]
    out[I_TH2] = y[I_DTH2]
    out[I_PHI] = 0.0
    out[I_PSI] = y[I_DPSI]
    out[I_DTH1] = qdd[0]
    out[I_DTH2] = qdd[1]
    out[I_DPHI] = 0.0
    out[I_DPSI] = qdd[3]
    out[I_X] = y[I_DX]
    out[I_Y] = y[I_DY]
    out[I_Z] = 0.0
    out[I_DX] = qdd[4]
    out[I_DY] = qdd[5]
    out[I_DZ] = 0.0
    return math.isfinite(s)


@njit(cache=True)
def dss_release(y, p, beta, b, w, fs):
    """Release the stuck Coulomb slots of a ds_slide that cannot hold, the largest excess first.

    As `free.slide_release` (at most four solves); True if a slot was released.
    """
    if int(p[P_FRICTION_MODEL]) != FRICTION_COULOMB:
        return False
    changed = False
    dy = np.empty(14)
    for _ in range(4):
        if not deriv_dss(y, p, beta, b, w, dy, fs):
            return changed
        worst = -1
        excess = 0.0
        for k in range(3):
            c = slot_coef(p, k, np.int64(MODE_DS))
            if fs[FS_SLOT + k] == 0.0 and c > 0.0:
                e = abs(w[_HOLD + k]) / c
                if e > 1.0 and e > excess:
                    excess = e
                    worst = k
        if worst < 0:
            return changed
        fs[FS_SLOT + worst] = -1.0 if w[_HOLD + worst] > 0.0 else 1.0
        changed = True
    return changed


@njit(cache=True)
def dss_guards(y, p, beta, b, w, g, need_force, fs):
    """The force and slip guards of ds_slide (see `guards.guards`); the pitch margins are set.

    g0 = λ_B (B lifts: on A alone), g1 = λ_A; per sliding foot (A: g4, g5; B: g6, g8) as a
    single slide's slip guards (`free.slip_guards`; a PH_ONE foot: g = σ î·v_i, it stops);
    the stuck foot's cone μ λ − |F| (g7); the Coulomb slots g9..g11 (σ_k v_k slipping,
    c_k − |τ_k| stuck). ``need_force`` 1 evaluates the derivative at y first; 2 reads the
    one just made there; 0 leaves the force guards at +1.
    """
    if need_force == 1:
        dy = np.empty(14)
        if not deriv_dss(y, p, beta, b, w, dy, fs):
            need_force = 0
    coul = int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB
    for k in range(3):
        c = slot_coef(p, k, np.int64(MODE_DS))
        s = fs[FS_SLOT + k]
        if coul and c > 0.0 and s != 0.0:
            g[9 + k] = s * y[I_DTH1 + slot_index(np.int64(MODE_DS), k)]
        elif coul and c > 0.0 and need_force > 0:
            g[9 + k] = c - abs(w[_HOLD + k])
    if need_force == 0:
        return
    mu = p[P_mu]
    vs = p[P_slow_slip_speed]
    g[0] = w[_DSS + 1]
    g[1] = w[_DSS]
    v = slips(y, p)
    c = math.cos(y[I_PSI])
    s = math.sin(y[I_PSI])
    for foot in range(2):
        o = 0 if foot == 0 else FS_FOOT_B
        k1 = 4 if foot == 0 else 6
        k2 = 5 if foot == 0 else 8
        ph = fs[o + 2]
        vx = v[2 * foot]
        vy = v[2 * foot + 1]
        if ph == PH_STUCK:
            fx = w[_DSS + 6 + 2 * foot]
            fy = w[_DSS + 7 + 2 * foot]
            g[7] = mu * w[_DSS + foot] - math.sqrt(fx * fx + fy * fy)
        elif ph == PH_ONE:
            g[k1] = fs[o] * (c * vx + s * vy)
        elif ph == PH_SLOW:
            g[k1] = vx * w[_DSS + 2 + 2 * foot] + vy * w[_DSS + 3 + 2 * foot]
            g[k2] = vs - math.sqrt(vx * vx + vy * vy)
        else:
            g[k1] = vx * fs[o] + vy * fs[o + 1]
            g[k2] = math.sqrt(vx * vx + vy * vy) - SLOW_HYSTERESIS * vs


@njit(cache=True)
def dss_guard_active(k, p, fs):
    """Whether guard k of ds_slide is active with the friction state ``fs`` (lines aside)."""
    if k < 2:
        return True
    if k == 7:
        return stuck_foot(fs) >= 0
    if k == 4 or k == 5 or k == 6 or k == 8:
        o = 0 if k < 6 else FS_FOOT_B
        ph = fs[o + 2]
        if ph == PH_STUCK:
            return False
        return not (ph == PH_ONE and (k == 5 or k == 8))
    if k >= 9:
        kf = k - 9
        return (
            int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB
            and slot_coef(p, kf, np.int64(MODE_DS)) > 0.0
        )
    return False


# ----------------------------------------------------------------------------- the ds cone
@njit(cache=True)
def _split(la, lb, fa, fb, fy, mu):
    """The max over t of min(μ λ_A − |(F_A, t)|, μ λ_B − |(F_B, F_y − t)|), and the best t.

    Along t from 0 to F_y the first term falls and the second rises: the best t is an end
    or where they cross (bisected).
    """
    ma0 = mu * la - abs(fa)
    mb0 = mu * lb - math.sqrt(fb * fb + fy * fy)
    if ma0 <= mb0:
        return ma0, 0.0
    ma1 = mu * la - math.sqrt(fa * fa + fy * fy)
    mb1 = mu * lb - abs(fb)
    if ma1 >= mb1:
        return mb1, fy
    lo = 0.0
    hi = fy
    for _ in range(80):
        t = 0.5 * (lo + hi)
        ma = mu * la - math.sqrt(fa * fa + t * t)
        mb = mu * lb - math.sqrt(fb * fb + (fy - t) * (fy - t))
        if ma > mb:
            lo = t
        else:
            hi = t
    t = 0.5 * (lo + hi)
    ma = mu * la - math.sqrt(fa * fa + t * t)
    mb = mu * lb - math.sqrt(fb * fb + (fy - t) * (fy - t))
    return min(ma, mb), t


@njit(cache=True)
def _split_at(z0, z1, s, mu):
    """`_split`'s margin of the family's member s (forces z0 + s z1)."""
    return _split(
        z0[0] + s * z1[0],
        z0[1] + s * z1[1],
        z0[2] + s * z1[2],
        z0[3] + s * z1[3],
        z0[4] + s * z1[4],
        mu,
    )[0]


@njit(cache=True)
def _ds_rows5(q, p, J5):
    """The five independent contact rows of ds: n_A, n_B, î·t_A, î·t_B, ĵ·t_A."""
    J6 = np.empty((6, 7))
    jd6 = np.empty(6)
    both_rows(q, np.zeros(7), p, J6, jd6)
    c = math.cos(q[3])
    s = math.sin(q[3])
    for j in range(7):
        J5[0, j] = J6[0, j]
        J5[1, j] = J6[1, j]
        J5[2, j] = c * J6[2, j] + s * J6[3, j]
        J5[3, j] = c * J6[4, j] + s * J6[5, j]
        J5[4, j] = -s * J6[2, j] + c * J6[3, j]


@njit(cache=True)
def _lstsq(A, r, n, m, z):
    """Least squares of A z = r (A n x m, n >= m, full column rank) by its normal equations."""
    N = np.empty((m, m))
    v = np.empty(m)
    for a in range(m):
        s = 0.0
        for i in range(n):
            s += A[i, a] * r[i]
        v[a] = s
        for c in range(m):
            s = 0.0
            for i in range(n):
                s += A[i, a] * A[i, c]
            N[a, c] = s
    return gauss_solve(N, v, m, z)


@njit(cache=True)
def ds_cone_margin(y, p, beta, b, w, fs):
    """How far (N) the contact forces of ds at y are inside both feet's friction cones.

    The forces Λ5 = (λ_A, λ_B, F_A·î, F_B·î, F_y) solve J5ᵀ Λ5 = M q̈ + h − Q (the ds state's
    q̈; Q the field, the leg damping and the slipping slots' friction), F_y the sum of the
    lateral forces. A stuck Coulomb slot's holding torque is an unknown too; at rest with
    every slot stuck (`DS_ALL`) the eight unknowns have a one-parameter family, taken as
    s = τ_ψ over the values where each slot's torque stays within its coefficient. The
    margin is max over the split (and s) of min(μ λ_A − |F_A|, μ λ_B − |F_B|) (`_split`;
    golden section over s, on which it is concave): ≥ 0 holds, < 0 slides. The best
    split's λ and platform-frame forces go to W_DSS (d = 0). nan if the dynamics fail.
    """
    r0 = deriv(y, np.int64(MODE_DS), p, beta, b, w, fs)
    if not r0[0]:
        return math.nan
    mu = p[P_mu]
    q = np.empty(7)
    fill_q(y, np.int64(MODE_DS), p, q)
    qd = np.empty(7)
    qdd = np.empty(7)
    for j in range(7):
        qd[j] = w[_QD + j]
        qdd[j] = w[_QDD + j]
    M = np.empty((7, 7))
    h = np.empty(7)
    gk.free_mass_bias(q, qd, p, beta, M, h)
    coul = int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB
    if coul:
        Qphi, Qpsi = magnetic_torque(y, b)
        D0, D1 = leg_damping(y, p)
        Q = np.array([D0, D1, Qphi, Qpsi, 0.0, 0.0, 0.0])
        for k in range(3):
            c = slot_coef(p, k, np.int64(MODE_DS))
            if fs[k] != 0.0 and c > 0.0:
                Q[slot_index(np.int64(MODE_DS), k)] -= c * fs[k]
    else:
        D0, D1, Qphi, Qpsi = forces_tanh(y, np.int64(MODE_DS), p, b)
        Q = np.array([D0, D1, Qphi, Qpsi, 0.0, 0.0, 0.0])
    r = np.empty(7)
    for i in range(7):
        s = h[i] - Q[i]
        for j in range(7):
            s += M[i, j] * qdd[j]
        r[i] = s
    J5 = np.empty((5, 7))
    _ds_rows5(q, p, J5)
    held = ds_held(p, fs) if coul else -1
    lam = np.empty(5)
    c1 = slot_coef(p, 0, np.int64(MODE_DS))
    c2 = slot_coef(p, 2, np.int64(MODE_DS))
    if held == DS_ALL and c2 > 0.0:
        # the family: [J5ᵀ e_θ1 e_θ2] z = r − e_ψ s, affine in s
        z0 = np.empty(7)
        z1 = np.empty(7)
        for rep in range(2):
            A = np.zeros((7, 7))
            rr = r.copy()
            for i in range(7):
                for a in range(5):
                    A[i, a] = J5[a, i]
            A[0, 5] = 1.0
            A[1, 6] = 1.0
            rr[3] -= float(rep)
            if not gauss_solve(A, rr, 7, z0 if rep == 0 else z1):
                return math.nan
        for i in range(7):
            z1[i] -= z0[i]  # the change per unit s
        lo = -c2
        hi = c2
        for k in range(2):
            t0 = z0[5 + k]
            dt = z1[5 + k]
            if dt != 0.0:
                a_ = (-c1 - t0) / dt
                b_ = (c1 - t0) / dt
                lo = max(lo, min(a_, b_))
                hi = min(hi, max(a_, b_))
        if lo > hi:
            lo = hi = 0.5 * (lo + hi)
        g = 0.5 * (math.sqrt(5.0) - 1.0)
        a_ = lo
        b_ = hi
        for _ in range(90):
            if b_ - a_ <= 1e-15 * max(1.0, abs(a_) + abs(b_)):
                break
            m1 = b_ - g * (b_ - a_)
            m2 = a_ + g * (b_ - a_)
            v1 = _split_at(z0, z1, m1, mu)
            v2 = _split_at(z0, z1, m2, mu)
            if v1 < v2:
                a_ = m1
            else:
                b_ = m2
        sbest = 0.5 * (a_ + b_)
        for i in range(5):
            lam[i] = z0[i] + sbest * z1[i]
    else:
        # the stuck slots' holding torques are unknowns too: one slot, or at rest without
        # pivot friction both pitch slots (the system is then square)
        A = np.zeros((7, 7))
        for i in range(7):
            for a in range(5):
                A[i, a] = J5[a, i]
        cols = 5
        if held == DS_ALL:
            A[0, 5] = 1.0
            A[1, 6] = 1.0
            cols = 7
        elif held >= 0:
            A[slot_index(np.int64(MODE_DS), held), 5] = 1.0
            cols = 6
        z = np.empty(cols)
        if cols == 7:
            ok = gauss_solve(A, r.copy(), 7, z)
        else:
            ok = _lstsq(A[:, :cols], r, 7, cols, z)
        if not ok:
            return math.nan
        for i in range(5):
            lam[i] = z[i]
    m, t = _split(lam[0], lam[1], lam[2], lam[3], lam[4], mu)
    c = math.cos(q[3])
    s = math.sin(q[3])
    w[_DSS] = lam[0]
    w[_DSS + 1] = lam[1]
    for i in range(4):
        w[_DSS + 2 + i] = 0.0
    ty = lam[4] - t
    w[_DSS + 6] = c * lam[2] - s * t
    w[_DSS + 7] = s * lam[2] + c * t
    w[_DSS + 8] = c * lam[3] - s * ty
    w[_DSS + 9] = s * lam[3] + c * ty
    return m


# ----------------------------------------------------------------------------- entry and exit
@njit(cache=True)
def dss_enter(y, p):
    """Switch ds → ds_slide at y, in place (q, q̇ continuous): Ẋ, Ẏ become states, Z, Ż slots 0."""
    q = np.empty(7)
    qd = np.empty(7)
    fill_rates(y, np.int64(MODE_DS), p, q, qd, np.empty(7), np.empty((7, 4)), np.empty((7, 4)))
    y[I_DX] = qd[4]
    y[I_DY] = qd[5]
    y[I_Z] = 0.0
    y[I_DZ] = 0.0
    y[I_DPSI] = qd[3]


@njit(cache=True)
def _consistent(y, p, beta, b, fs):
    """Whether the ds_slide feet's states ``fs`` are consistent at y (a slide that starts).

    λ_A, λ_B > 0; a stuck foot inside its cone; a PH_ONE foot's slip accelerating along
    σ î; both sliding, each a_i · d_i > 0.
    """
    ws = np.empty(_WS)
    L = np.empty(6)
    d = np.empty(4)
    if not _forces(y, p, beta, b, fs, ws, L, d):
        return False
    M, f, x, J6, jd6, Z, W, a0, q, qd = _views(ws)
    if not (L[0] > 0.0 and L[1] > 0.0):
        return False
    a = np.empty(6)
    _accel(W, a0, L, a)
    mu = p[P_mu]
    for foot in range(2):
        o = 0 if foot == 0 else FS_FOOT_B
        ph = fs[o + 2]
        ax = a[2 + 2 * foot]
        ay = a[3 + 2 * foot]
        if ph == PH_STUCK:
            fx = L[2 + 2 * foot]
            fy = L[3 + 2 * foot]
            if math.sqrt(fx * fx + fy * fy) > mu * L[foot] * (1.0 + 1e-12):
                return False
        elif not ax * d[2 * foot] + ay * d[2 * foot + 1] > 0.0:
            return False
    return True


@njit(cache=True)
def _set_foot(fs, foot, sx, sy, ph):
    o = 0 if foot == 0 else FS_FOOT_B
    fs[o] = sx
    fs[o + 1] = sy
    fs[o + 2] = ph


@njit(cache=True)
def dss_start(y, p, beta, b, w, fs):
    """The feet's states (into fs) of a ds_slide that starts from rest at y.

    From the forces of ds's best split (`ds_cone_margin`, with the slots of fs): a foot whose
    longitudinal force alone leaves its cone slides alone (PH_ONE, σ = −sgn F·î, the other
    stuck), the worse one first, if that is consistent (`_consistent`); else both slide,
    slow, from s0_i = −F_i / |F_i|. Where nothing is consistent the first state tried is
    kept (the run goes on).
    """
    mu = p[P_mu]
    yd = y.copy()
    for i in range(I_Z, 14):
        yd[i] = 0.0
    fd = np.empty(9)
    for k in range(3):
        fd[k] = fs[FS_SLOT + k]
    ds_cone_margin(yd, p, beta, b, w, fd)
    la = w[_DSS]
    lb = w[_DSS + 1]
    F = np.empty(4)
    for i in range(4):
        F[i] = w[_DSS + 6 + i]
    c = math.cos(y[I_PSI])
    s = math.sin(y[I_PSI])
    fla = c * F[0] + s * F[1]
    flb = c * F[2] + s * F[3]
    ea = mu * la - abs(fla)
    eb = mu * lb - abs(flb)
    first = np.empty(9)
    have = False
    order = (0, 1) if ea <= eb else (1, 0)
    for foot in order:
        e = ea if foot == 0 else eb
        fl = fla if foot == 0 else flb
        if not e < 0.0:
            continue
        _set_foot(fs, foot, -1.0 if fl > 0.0 else 1.0, 0.0, PH_ONE)
        _set_foot(fs, 1 - foot, 0.0, 0.0, PH_STUCK)
        if not have:
            first[:] = fs
            have = True
        if _consistent(y, p, beta, b, fs):
            return
    for foot in range(2):
        fx = F[2 * foot]
        fy = F[2 * foot + 1]
        n = math.sqrt(fx * fx + fy * fy)
        if n > 0.0:
            _set_foot(fs, foot, -fx / n, -fy / n, PH_SLOW)
        else:
            _set_foot(fs, foot, c, s, PH_SLOW)
    if _consistent(y, p, beta, b, fs) or not have:
        return
    fs[:] = first


@njit(cache=True)
def dss_begin(y, p, beta, b, w, fs):
    """The feet's states of a ds_slide entered at y, into fs (its slots from the velocities).

    Feet that already slip (|v| > SLIP_STOP) slide on along their slips, fast or slow by
    their speed (one alone: PH_ONE along σ î, the other stuck); from rest, `dss_start`. Under
    the Coulomb law the slots that cannot hold are released and the start found again, until
    both agree (at most four rounds).
    """
    v = slips(y, p)
    na = math.sqrt(v[0] * v[0] + v[1] * v[1])
    nb = math.sqrt(v[2] * v[2] + v[3] * v[3])
    if na > SLIP_STOP or nb > SLIP_STOP:
        vs = p[P_slow_slip_speed]
        c = math.cos(y[I_PSI])
        s = math.sin(y[I_PSI])
        for foot in range(2):
            n = na if foot == 0 else nb
            other = nb if foot == 0 else na
            vx = v[2 * foot]
            vy = v[2 * foot + 1]
            if n <= SLIP_STOP:
                _set_foot(fs, foot, 0.0, 0.0, PH_STUCK)
            elif other <= SLIP_STOP:
                _set_foot(fs, foot, 1.0 if c * vx + s * vy > 0.0 else -1.0, 0.0, PH_ONE)
            else:
                _set_foot(fs, foot, vx / n, vy / n, PH_FAST if n > vs else PH_SLOW)
        dss_release(y, p, beta, b, w, fs)
        return
    for _ in range(4):
        dss_start(y, p, beta, b, w, fs)
        if not dss_release(y, p, beta, b, w, fs):
            return


@njit(cache=True)
def foot_stick(y, p, foot):
    """The plastic impact that stops foot ``foot``'s slip in ds_slide, y in place.

    q̇⁺ = q̇⁻ − M⁻¹ Rᵀ (R M⁻¹ Rᵀ)⁻¹ R q̇⁻ with R the rows n_A, n_B and the foot's x, y (its
    slip goes to zero and both stay on the ground; the other foot's slip keeps only its
    longitudinal part, the lateral one being shared). False if the map failed.
    """
    q = np.empty(7)
    qd = np.empty(7)
    dss_rates(y, p, q, qd)
    M = np.empty((7, 7))
    gk.mass_matrix(q, p, M)
    J6 = np.empty((6, 7))
    jd6 = np.empty(6)
    both_rows(q, qd, p, J6, jd6)
    if not cholesky_factor(M, 7):
        return False
    rows = (0, 1, 2 + 2 * foot, 3 + 2 * foot)
    Z = np.empty((4, 7))
    K = np.empty((4, 4))
    rv = np.empty(4)
    nu = np.empty(4)
    for a in range(4):
        for j in range(7):
            Z[a, j] = J6[rows[a], j]
        cholesky_apply(M, Z[a], 7, Z[a])
    for a in range(4):
        s = 0.0
        for j in range(7):
            s += J6[rows[a], j] * qd[j]
        rv[a] = s
        for c in range(4):
            s = 0.0
            for j in range(7):
                s += J6[rows[a], j] * Z[c, j]
            K[a, c] = s
    if not gauss_solve(K, rv, 4, nu):
        return False
    for j in range(7):
        for a in range(4):
            qd[j] -= Z[a, j] * nu[a]
    y[I_DTH1] = qd[0]
    y[I_DTH2] = qd[1]
    y[I_DPHI] = 0.0
    y[I_DPSI] = qd[3]
    y[I_DX] = qd[4]
    y[I_DY] = qd[5]
    return math.isfinite(qd[0] + qd[1] + qd[3] + qd[4] + qd[5])
