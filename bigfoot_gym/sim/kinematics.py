"""Kinematics of the contact states, sliding and flight: coordinates, velocity maps, speeds."""

from __future__ import annotations

import math

from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import P_H_B, P_L, P_foot_outer
from bigfoot_gym.sim.layout import (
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
    MODE_A,
    MODE_B,
    MODE_C,
    MODE_D,
    MODE_DS,
    MODE_DSS,
    MODE_E,
    MODE_F,
    MODE_FLIGHT,
    W_Q,
    W_QD,
    W_QDD,
    geometry_of,
    is_slide,
)

_QDD, _QD, _Q = W_QDD[0], W_QD[0], W_Q[0]


@njit(cache=True)
def alpha_of(p):
    """Edge <-> sole switch angle α = asin(L / H_B) (rad)."""
    return math.asin(p[P_L] / p[P_H_B])


@njit(cache=True)
def edge_of(p):
    """Sole <-> outer edge switch angle φ_o = asin(foot_outer / H_B) (rad)."""
    return math.asin(p[P_foot_outer] / p[P_H_B])


@njit(cache=True)
def mode_from_phi(phi, p):
    """Single-support contact state implied by the roll angle."""
    al = alpha_of(p)
    if phi > edge_of(p):
        return MODE_E
    if phi >= al:
        return MODE_C
    if phi > 0.0:
        return MODE_A
    if phi > -al:
        return MODE_B
    if phi >= -edge_of(p):
        return MODE_D
    return MODE_F


@njit(cache=True)
def fill_q(y, mode, p, q):
    """Floating-base coordinates q (7) from the state y and the contact state."""
    q[0] = y[I_TH1]
    q[1] = y[I_TH2]
    q[2] = y[I_PHI]
    q[3] = y[I_PSI]
    q[4] = y[I_X]
    q[5] = y[I_Y]
    if mode == MODE_FLIGHT:
        q[6] = y[I_Z]
        return
    st = geometry_of(mode)
    q[6] = gk.height(st if st >= 0 else 0, q, p)


@njit(cache=True)
def normal_row(mode, q, p, J):
    """The normal constraint row of a foot's contact geometry: ġ = Σ_j J[2, j] q̇_j.

    J (3 x 7) receives the contact Jacobian of the geometry (`geometry_of`); its third row
    is the gradient of the foot's gap Z − Z_s(q) (the contact point is the lowest point, so
    the material velocity there has the gap's rate as its vertical component: checked in
    tests/test_flight.py), with 1 in the column of Z and 0 in those of X, Y.
    """
    gk.contact_jacobian(geometry_of(mode), q, p, J)


@njit(cache=True)
def free_rates(y, mode, p, q, qd, J):
    """The coordinates q and rates q̇ (7 each) of a flight or sliding state; J (3 x 7) scratch.

    In flight every rate is a state. Sliding, Ẋ, Ẏ are states and Ż keeps the foot on the
    ground (the normal row of `normal_row`: J[2] q̇ = 0). In "ds_slide" Ż = 0 (φ̇ = 0 and
    Z = H: both normal rows); J is not filled.
    """
    fill_q(y, mode, p, q)
    for i in range(4):
        qd[i] = y[I_DTH1 + i]
    qd[4] = y[I_DX]
    qd[5] = y[I_DY]
    if mode == MODE_FLIGHT:
        qd[6] = y[I_DZ]
        return
    if mode == MODE_DSS:
        qd[6] = 0.0
        return
    normal_row(mode, q, p, J)
    s = 0.0
    for j in range(6):
        s += J[2, j] * qd[j]
    qd[6] = -s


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
def fill_rates(y, mode, p, q, qd, u, B, Vs):
    """Coordinates q (7) and their rates q̇ = B u (7) of the state y in its contact state.

    ``u``, ``B`` and ``Vs`` are scratch (the speeds and the velocity map); returns n, the
    number of independent speeds (7 in flight, 6 sliding, 5 in ds_slide: `free_rates`, B not
    filled).
    """
    if mode == MODE_FLIGHT or is_slide(mode) or mode == MODE_DSS:
        free_rates(y, mode, p, q, qd, Vs.reshape(28)[:21].reshape((3, 7)))
        return 7 if mode == MODE_FLIGHT else (5 if mode == MODE_DSS else 6)
    fill_q(y, mode, p, q)
    n = fill_B(mode, q, p, B, Vs)
    fill_u(y, mode, u)
    for i in range(7):
        s = 0.0
        for j in range(n):
            s += B[i, j] * u[j]
        qd[i] = s
    return n


@njit(cache=True)
def store_rates(y, dphi, r, w):
    """Leave q̈, q̇ (from a `dyn`-shaped result r) in W_QDD, W_QD and the angles in W_Q."""
    w[_QDD + 0] = r[1]
    w[_QDD + 1] = r[2]
    w[_QDD + 2] = r[3]
    w[_QDD + 3] = r[4]
    w[_QDD + 4] = r[8]
    w[_QDD + 5] = r[9]
    w[_QDD + 6] = r[10]
    w[_QD + 0] = y[I_DTH1]
    w[_QD + 1] = y[I_DTH2]
    w[_QD + 2] = dphi
    w[_QD + 3] = r[11]
    w[_QD + 4] = r[5]
    w[_QD + 5] = r[6]
    w[_QD + 6] = r[7]
    w[_Q + 0] = y[I_TH1]
    w[_Q + 1] = y[I_TH2]
    w[_Q + 2] = y[I_PHI]
    w[_Q + 3] = y[I_PSI]
