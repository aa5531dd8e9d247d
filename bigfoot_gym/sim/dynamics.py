"""Dynamics of a contact state: the state derivative, the ground force and the energy.

Flight and sliding are `bigfoot_gym.sim.free`. Every rolling contact state is a set of
no-slip constraints q̇ = B(q) u on the 7 floating-base coordinates q = (θ1, θ2, φ, ψ, X, Y,
Z); the dynamics are the projection Bᵀ M B u̇ = Bᵀ (Q − h − M Ḃ u) with M, h, B, Ḃu from the
generated kernels, evaluated by the friction law that ``p[P_FRICTION_MODEL]`` selects
(`bigfoot_gym.sim.friction.deriv`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import (
    P_g,
    P_m_A,
    P_m_B,
    P_m_C,
    P_mu,
    P_slow_slip_speed,
)
from bigfoot_gym.sim.ds_slide import dss_begin
from bigfoot_gym.sim.free import (
    consistent_slip,
    contact_operator,
    deriv_free,
    slide_release,
    slip_speed,
    tangential_accel,
)
from bigfoot_gym.sim.friction import deriv, friction_init
from bigfoot_gym.sim.kinematics import fill_q, fill_rates
from bigfoot_gym.sim.layout import (
    MODE_DSS,
    MODE_FLIGHT,
    N_FS,
    N_Y,
    N_YC,
    SLIP_STOP,
    W_BMAP,
    W_COM_BIAS,
    W_COM_J,
    W_DY,
    W_Q,
    W_QD,
    W_QD_PRE,
    W_QDD,
    W_SIZE,
    W_U,
    W_VMAP,
    geometry_of,
)

_QDD = W_QDD[0]


@njit(cache=True)
def rhs_row(y, mode, p, beta, b, w, K, row, fs):
    """Write f(y) into K[row]; False on failure (singular system or non-finite result).

    In a rolling contact state the slots it does not integrate (Z, Ẋ, Ẏ, Ż) get 0.
    """
    if mode >= MODE_FLIGHT:
        return deriv_free(y, mode, p, beta, b, w, K[row], fs)
    for i in range(N_YC, N_Y):
        K[row, i] = 0.0
    r = deriv(y, mode, p, beta, b, w, fs)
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

    ``w`` is a work array of size W_SIZE; on return W_QDD holds q̈ and W_QD q̇.
    The reduced dynamics Bᵀ M B u̇ = Bᵀ (Q − h − M Ḃu) are the generated `dyn` kernels.
    With ``friction_model = coulomb`` the friction state is taken from the velocities
    (`friction_init`); a slide with a finite ``mu`` starts its reference direction
    (`slip_start`). dy must hold N_Y entries, w W_SIZE, and y N_Y in flight and sliding
    (N_YC suffices in a rolling state); False otherwise: numba does not check bounds, so a
    shorter array would be read or written past its end.
    """
    need = N_Y if mode >= MODE_FLIGHT else N_YC
    if y.shape[0] < need or dy.shape[0] < N_Y or w.shape[0] < W_SIZE:
        return False
    fs = np.empty(N_FS)
    if mode >= MODE_FLIGHT:
        fs[:] = 0.0
        if mode == MODE_DSS:
            if not p[P_mu] < math.inf:
                return False  # no slide on both feet without a friction cone
            friction_init(y, mode, p, beta, b, w, fs)
            dss_begin(y, p, beta, b, w, fs)
        elif mode > MODE_FLIGHT and p[P_mu] < math.inf:
            friction_init(y, mode, p, beta, b, w, fs)
            slide_begin(y, mode, p, beta, b, w, fs)
        return deriv_free(y, mode, p, beta, b, w, dy, fs)
    for i in range(N_YC, N_Y):
        dy[i] = 0.0
    friction_init(y, mode, p, beta, b, w, fs)
    r = deriv(y, mode, p, beta, b, w, fs)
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
    for i in range(N_YC):
        if not math.isfinite(dy[i]):
            return False
    return True


@njit(cache=True)
def slide_begin(y, mode, p, beta, b, w, fs):
    """A slide with a finite ``mu`` starts at y: its direction state and the slots that hold.

    Its reference direction and phase come from `slip_start`; under the Coulomb law its slots
    that cannot hold are released (`free.slide_release`; fs[FS_SLOT:] from the velocities
    first, `friction.friction_init`). The start direction and the slots that hold decide
    each other: the direction is found again after a release, until both agree (at most four
    rounds).
    """
    for _ in range(4):
        slip_start(y, mode, p, beta, b, w, fs)
        if not slide_release(y, mode, p, beta, b, w, fs):
            return


@njit(cache=True)
def slip_start(y, mode, p, beta, b, w, fs):
    """The reference direction s0 of a slide starting at y, into (fs[0], fs[1]); fs[2] its phase.

    A foot that already slips (|v_t| > SLIP_STOP) slips on along v_t: fast (fs[2] = 0) above
    the parameter ``slow_slip_speed``, slow (fs[2] = 1) below (`free.slip_guards`). A slide
    that starts from rolling (v_t = 0 up to roundoff) starts slow, with s0 the direction in
    which the slide is consistent, `free.consistent_slip` (its tangential acceleration
    along s0), from the guess s0 = −F_t / |F_t|, F_t the tangential force that the rolling
    contact of the same geometry needs at y (the answer on the cone's edge). Where the rolling
    contact needs no
    tangential force, the direction of the frictionless slide's tangential acceleration; (1,
    0) where that is 0 too. Overwrites the scratch and result regions of w.
    """
    v, vx, vy = slip_speed(y, mode, p, w)
    if v > SLIP_STOP:
        fs[0] = vx / v
        fs[1] = vy / v
        fs[2] = 0.0 if v > p[P_slow_slip_speed] else 1.0
        return
    fs[2] = 1.0
    st = geometry_of(mode)
    yr = y.copy()
    fr = np.empty(3)
    friction_init(yr, st, p, beta, b, w, fr)
    r = deriv(yr, st, p, beta, b, w, fr)
    if r[0]:
        F = np.empty(3)
        force_from_rates(p, beta, w, F)
        ft = math.sqrt(F[0] * F[0] + F[1] * F[1])
        if ft > 0.0 and math.isfinite(ft):
            sx = -F[0] / ft
            sy = -F[1] / ft
            W = np.empty((3, 3))
            a0 = np.empty(3)
            if contact_operator(y, mode, p, beta, b, w, W, a0, fs):
                sx, sy, _ = consistent_slip(W, a0, p[P_mu], sx, sy)
            fs[0] = sx
            fs[1] = sy
            return
    p0 = p.copy()
    p0[P_mu] = 0.0
    ax, ay = tangential_accel(y, mode, p0, beta, b, w, fs)
    a = math.sqrt(ax * ax + ay * ay)
    if a > 0.0:
        fs[0] = ax / a
        fs[1] = ay / a
    else:
        fs[0] = 1.0
        fs[1] = 0.0


@njit(cache=True)
def force_from_rates(p, beta, w, F):
    """Ground reaction F from the q̈, q̇ that the last derivative evaluation left in ``w``.

    Reads W_QDD, W_QD and the angles of W_Q (the centre-of-mass kinematics do not depend on
    the position X, Y, Z).
    """
    q = w[W_Q[0] : W_Q[1]]
    J = w[W_COM_J[0] : W_COM_J[1]].reshape((3, 7))
    cb = w[W_COM_BIAS[0] : W_COM_BIAS[1]]
    gk.com_jacobian(q, p, J)
    gk.com_bias(q, w[W_QD[0] : W_QD[1]], p, cb)
    m = p[P_m_A] + p[P_m_B] + p[P_m_C]
    for k in range(3):
        s = cb[k]
        for j in range(7):
            s += J[k, j] * w[_QDD + j]
        F[k] = m * s
    F[0] -= m * p[P_g] * math.sin(beta)
    F[2] += m * p[P_g] * math.cos(beta)


@njit(cache=True)
def contact_force(y, mode, p, beta, b, w, F):
    """Total ground reaction force F (3, platform frame, N) from Newton's law for the whole robot.

    Magnetic and friction loads are pure torques, so the ground force is
    m (a_G − g_vec) with a_G = J_G q̈ + J̇_G q̇. Returns False if the dynamics failed.
    """
    dy = w[W_DY[0] : W_DY[1]]
    if not rhs(y, mode, p, beta, b, w, dy):
        return False
    force_from_rates(p, beta, w, F)
    return True


@njit(cache=True)
def contact_forces(Y, modes, B, p, beta, F):
    """Ground force on the robot (platform frame, N) of each row of Y, into F (n, 3).

    Row k is evaluated by `contact_force` in contact state ``modes[k]`` with the field
    vector B[k] (platform frame, N·m; `bigfoot_gym.sim.field.segment_fields`). In double
    support F is the total of both contacts. A row whose dynamics fail gets nan.
    """
    w = np.empty(W_SIZE)
    for k in range(Y.shape[0]):
        if not contact_force(Y[k], modes[k], p, beta, B[k], w, F[k]):
            F[k, 0] = math.nan
            F[k, 1] = math.nan
            F[k, 2] = math.nan


@njit(cache=True)
def energy(y, mode, p, beta):
    """Total mechanical energy T + V (J) of the state in the given contact state."""
    w = np.empty(W_SIZE)
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD_PRE[0] : W_QD_PRE[1]]
    u = w[W_U[0] : W_U[1]]
    B = w[W_BMAP[0] : W_BMAP[1]].reshape((7, 4))
    Vs = w[W_VMAP[0] : W_VMAP[1]].reshape((7, 4))
    fill_rates(y, mode, p, q, qd, u, B, Vs)
    return gk.kinetic_energy(q, qd, p) + gk.potential_energy(q, p, beta)


@njit(cache=True)
def energies(Y, modes, p, beta):
    """Total mechanical energy (J) of each row of Y in its contact state."""
    n = Y.shape[0]
    out = np.empty(n)
    for k in range(n):
        out[k] = energy(Y[k], modes[k], p, beta)
    return out


@njit(cache=True)
def base_heights(Y, modes, p, out):
    """Height Z (m) of the shaft centre of each row of Y in its contact state, into ``out``."""
    q = np.empty(7)
    for k in range(Y.shape[0]):
        fill_q(Y[k], modes[k], p, q)
        out[k] = q[6]
