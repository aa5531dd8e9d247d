"""Dormand–Prince 5(4) with dense output, error norm and event location on the dense output.

Event location has two parts: `first_root` isolates the earliest root of a kinematic guard
(a line in the state) on the step's dense-output polynomial, so that a guard that crosses zero
and comes back within one step is found; `locate` refines a bracket of any guard by the
Illinois method on the dense output.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym.sim.dynamics import rhs_row
from bigfoot_gym.sim.field import field_at
from bigfoot_gym.sim.guards import guards
from bigfoot_gym.sim.layout import F_TAU, G_FRICTION, I_X, N_Y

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
def dense(y0, K, h, theta, out):
    """The dense output at θ ∈ [0, 1] of the step of size h from y0 with stages K, into out."""
    t2 = theta * theta
    t3 = t2 * theta
    t4 = t3 * theta
    for i in range(N_Y):
        s = 0.0
        for k in range(7):
            s += K[k, i] * (_P[k, 0] * theta + _P[k, 1] * t2 + _P[k, 2] * t3 + _P[k, 3] * t4)
        out[i] = y0[i] + h * s


@njit(cache=True)
def dp_step(y, mode, p, beta, b, fld, t, h, K, w, ynew, ytmp, fs, n):
    """One Dormand–Prince step from y at time t with K[0] = f(t, y) already set.

    Fills K[1..6] and ynew. Only the first n components are integrated (the contact state's
    own: `N_YC` rolling); the others are carried over unchanged. Under lagging coils the
    field b is set to each stage's time (`field_at` of the segment ``fld``) and left at
    t + h. Returns False if a stage evaluation failed.
    """
    lag = fld[F_TAU] > 0.0
    for i in range(n, N_Y):
        ytmp[i] = y[i]
        ynew[i] = y[i]
    for i in range(n):
        ytmp[i] = y[i] + h * _A21 * K[0, i]
    if lag:
        field_at(fld, t + _C2 * h, b)
    if not rhs_row(ytmp, mode, p, beta, b, w, K, np.int64(1), fs):
        return False
    for i in range(n):
        ytmp[i] = y[i] + h * (_A31 * K[0, i] + _A32 * K[1, i])
    if lag:
        field_at(fld, t + _C3 * h, b)
    if not rhs_row(ytmp, mode, p, beta, b, w, K, np.int64(2), fs):
        return False
    for i in range(n):
        ytmp[i] = y[i] + h * (_A41 * K[0, i] + _A42 * K[1, i] + _A43 * K[2, i])
    if lag:
        field_at(fld, t + _C4 * h, b)
    if not rhs_row(ytmp, mode, p, beta, b, w, K, np.int64(3), fs):
        return False
    for i in range(n):
        ytmp[i] = y[i] + h * (_A51 * K[0, i] + _A52 * K[1, i] + _A53 * K[2, i] + _A54 * K[3, i])
    if lag:
        field_at(fld, t + _C5 * h, b)
    if not rhs_row(ytmp, mode, p, beta, b, w, K, np.int64(4), fs):
        return False
    for i in range(n):
        ytmp[i] = y[i] + h * (
            _A61 * K[0, i] + _A62 * K[1, i] + _A63 * K[2, i] + _A64 * K[3, i] + _A65 * K[4, i]
        )
    if lag:
        field_at(fld, t + h, b)
    if not rhs_row(ytmp, mode, p, beta, b, w, K, np.int64(5), fs):
        return False
    for i in range(n):
        ynew[i] = y[i] + h * (
            _B1 * K[0, i] + _B3 * K[2, i] + _B4 * K[3, i] + _B5 * K[4, i] + _B6 * K[5, i]
        )
    return rhs_row(ynew, mode, p, beta, b, w, K, np.int64(6), fs)


@njit(cache=True)
def error_norm(y, ynew, K, h, rtol, atol, n):
    """RMS norm of the embedded error estimate over the first n components of the state.

    Scaled by atol + rtol |y|, with atol·1e-3 on the base's position and velocity (m, m/s).
    A rolling contact state integrates the first `N_YC`, flight and sliding all `N_Y`.
    """
    s = 0.0
    for i in range(n):
        e = h * (
            _E1 * K[0, i]
            + _E3 * K[2, i]
            + _E4 * K[3, i]
            + _E5 * K[4, i]
            + _E6 * K[5, i]
            + _E7 * K[6, i]
        )
        a = atol if i < I_X else atol * 1e-3  # X, Y, Z in metres, their rates in m/s
        sc = a + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e / sc) * (e / sc)
    return math.sqrt(s / n)


#: Σ_j |P[k, j]|: a bound of the stage weight |Σ_j P[k, j] θ^(j+1)| of the dense output on
#: [0, 1].
_PB = np.abs(_P).sum(axis=1)


@njit(cache=True)
def dense_reach(K, h, i):
    """A bound of |y_i(θ) − y_i(0)| on the step's dense output for θ ∈ [0, 1] (h Σ |K| PB).

    A guard line further than this from zero at the step start cannot cross it in the step.
    """
    s = 0.0
    for k in range(7):
        s += abs(K[k, i]) * _PB[k]
    return h * s


@njit(cache=True)
def dense_poly(y0, K, h, i, a):
    """Coefficients a[0..4] of component i of the dense output as a polynomial in θ ∈ [0, 1].

    ``dense(y0, K, h, θ)[i] = a0 + a1 θ + a2 θ² + a3 θ³ + a4 θ⁴`` (to roundoff).
    """
    a[0] = y0[i]
    for j in range(4):
        s = 0.0
        for k in range(7):
            s += K[k, i] * _P[k, j]
        a[j + 1] = h * s


@njit(cache=True)
def poly_value(a, th):
    """a0 + a1 θ + … + a4 θ⁴ (Horner)."""
    return (((a[4] * th + a[3]) * th + a[2]) * th + a[1]) * th + a[0]


@njit(cache=True)
def _put(stack, i, b0, b1, b2, b3, b4, lo, hi):
    """Row i of the `first_root` stack: Bernstein coefficients on [lo, hi], lo, hi."""
    stack[i, 0] = b0
    stack[i, 1] = b1
    stack[i, 2] = b2
    stack[i, 3] = b3
    stack[i, 4] = b4
    stack[i, 5] = lo
    stack[i, 6] = hi


@njit(cache=True)
def _row(stack, i):
    """The five Bernstein coefficients of row i of the `first_root` stack."""
    return stack[i, 0], stack[i, 1], stack[i, 2], stack[i, 3], stack[i, 4]


#: Width (in θ) below which an interval of `first_root` is not split further.
ROOT_WIDTH = 1e-13


#: A kinematic guard within this of zero at a step start (rad, rad/s) was just put on it.
ON_GUARD = 1e-12


@njit(cache=True)
def first_root(a, stack):
    """Bracket of the earliest root in (0, 1] of a quartic that starts above zero.

    The quartic a0 + … + a4 θ⁴ is a kinematic guard along a step (`guards.guard_lines` on
    `dense_poly`). The earliest θ where it falls to <= 0 is isolated by subdividing its
    Bernstein form, whose coefficients bound it (all > 0: no root in the interval; a single
    sign change: exactly one), so a guard that dips below zero and comes back within one step
    is found too. A guard that starts within ``ON_GUARD`` of zero was just put on it by a
    switch: it counts as crossed only where it falls below −ON_GUARD (its start on zero and
    the polynomial's truncation error near a tangent start are no event).

    Args:
        a: power coefficients (5,), not modified.
        stack: scratch (64, 7).

    Returns:
        (lo, hi): an interval with the quartic > 0 (or on zero) at lo and <= 0 at hi that
        holds its earliest root; (2.0, 2.0) when it stays > 0 (> −ON_GUARD from zero) on
        (0, 1]; (0.0, 0.0) when it starts past zero.
    """
    c0, c1, c2, c3, c4 = a[0], a[1], a[2], a[3], a[4]
    if c0 < -ON_GUARD:
        return 0.0, 0.0  # already past the event (by roundoff at the end of the last step)
    if c0 <= ON_GUARD:
        c0 = ON_GUARD
    # Bernstein coefficients on [0, 1]: b_i = Σ_{j<=i} C(i, j) / C(4, j) c_j
    top = 0
    _put(
        stack,
        top,
        c0,
        c0 + c1 / 4.0,
        c0 + c1 / 2.0 + c2 / 6.0,
        c0 + 0.75 * c1 + c2 / 2.0 + c3 / 4.0,
        c0 + c1 + c2 + c3 + c4,
        0.0,
        1.0,
    )
    while top >= 0:
        b0, b1, b2, b3, b4 = _row(stack, top)
        lo, hi = stack[top, 5], stack[top, 6]
        top -= 1
        if b1 > 0.0 and b2 > 0.0 and b3 > 0.0 and b4 > 0.0:
            continue  # b0 > 0 too: no root in [lo, hi]
        if b4 <= 0.0:
            # sign changes of (b0 > 0, b1, b2, b3, b4 <= 0): one means a single root
            ch = 0
            prev = b0
            for v in (b1, b2, b3, b4):
                if (v > 0.0) != (prev > 0.0):
                    ch += 1
                prev = v
            if ch == 1 or hi - lo <= ROOT_WIDTH:
                return lo, hi
        elif hi - lo <= ROOT_WIDTH:
            mid = 0.5 * (lo + hi)  # an unresolved touch: does it reach zero?
            if (((c4 * mid + c3) * mid + c2) * mid + c1) * mid + c0 <= 0.0:
                return lo, mid
            continue
        if top + 2 >= stack.shape[0]:
            return lo, hi
        # de Casteljau at the midpoint: right half below, left half on top (searched first)
        l1 = 0.5 * (b0 + b1)
        m12 = 0.5 * (b1 + b2)
        r3 = 0.5 * (b3 + b4)
        m23 = 0.5 * (b2 + b3)
        l2 = 0.5 * (l1 + m12)
        r2 = 0.5 * (m23 + r3)
        m = 0.5 * (m12 + m23)
        l3 = 0.5 * (l2 + m)
        r1 = 0.5 * (m + r2)
        c = 0.5 * (l3 + r1)
        mid = 0.5 * (lo + hi)
        top += 1
        _put(stack, top, c, r1, r2, r3, b4, mid, hi)
        top += 1
        _put(stack, top, b0, l1, l2, l3, c, lo, mid)
    return 2.0, 2.0


@njit(cache=True)
def guards_at(y0, K, h, th, mode, p, beta, b, fld, t0, w, ytmp, g, need_force, fs):
    """The guards (into g) at θ of the step of size h from y0 at time t0 (its dense output).

    Under lagging coils b is set to the field at t0 + θ h first.
    """
    if fld[F_TAU] > 0.0:
        field_at(fld, t0 + th * h, b)
    if th == 0.0:
        guards(y0, mode, p, beta, b, w, g, need_force, fs)
        return
    dense(y0, K, h, th, ytmp)
    guards(ytmp, mode, p, beta, b, w, g, need_force, fs)


@njit(cache=True)
def locate(y0, K, h, mode, p, beta, b, fld, t0, w, k, ytmp, gtmp, need_force, fs, lo, hi):
    """Earliest θ in (lo, hi] with guard k crossing zero on the dense output (Illinois).

    The guard is > 0 (or 0, just put on it) at lo and <= 0 at hi; [0, 1] is the whole step,
    which starts at time t0 (the field of the segment ``fld`` is evaluated at each θ's time).
    The θ returned always has the guard <= 0 there: an event is applied past its crossing,
    never just before it (where a friction slot released at its threshold would still hold).
    """
    guards_at(y0, K, h, lo, mode, p, beta, b, fld, t0, w, ytmp, gtmp, need_force, fs)
    glo = gtmp[k]
    guards_at(y0, K, h, hi, mode, p, beta, b, fld, t0, w, ytmp, gtmp, need_force, fs)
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
        guards_at(y0, K, h, th, mode, p, beta, b, fld, t0, w, ytmp, gtmp, need_force, fs)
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
        if gm <= 0.0 and gm > -1e-15:
            break  # on the far side of the crossing, close enough
    if need_force > 0 and ghi == 0.0 and k >= G_FRICTION:
        # a friction guard exactly on zero (a margin that a lagging field brings to its
        # threshold, say): the event is applied where it is past zero, a little later, so
        # that a slot is not released at its threshold, where it would still hold
        d = max(1e-15, hi - lo)
        for _ in range(40):
            th = min(1.0, hi + d)
            guards_at(y0, K, h, th, mode, p, beta, b, fld, t0, w, ytmp, gtmp, need_force, fs)
            if gtmp[k] < 0.0:
                return th
            if gtmp[k] > 0.0 or th == 1.0:
                break  # back above zero (a touch), or the step's end: keep the zero
            d *= 2.0
    return hi
