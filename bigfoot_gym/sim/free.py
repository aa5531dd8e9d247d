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
from bigfoot_gym.sim.field import magnetic_torque
from bigfoot_gym.sim.friction import leg_damping
from bigfoot_gym.sim.kinematics import fill_rates, free_rates, normal_row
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
    MODE_FLIGHT,
    MODE_SA,
    N_Y,
    W_FL_F,
    W_FL_J,
    W_FL_M,
    W_FL_X,
    W_FL_Z,
    W_Q,
    W_QD,
    W_QDD,
)
from bigfoot_gym.sim.linalg import cholesky_apply, cholesky_factor

_QDD = W_QDD[0]


@njit(cache=True)
def deriv_free(y, mode, p, beta, b, w, out):
    """Write f(y) of flight or sliding into ``out`` (N_Y); False on failure.

    Leaves q̈, q̇, q in W_QDD, W_QD, W_Q (for `dynamics.force_from_rates`: the ground force
    is then 0 in flight and (0, 0, λ) sliding, which tests/test_flight.py checks). The slots
    that the state does not integrate (Z, Ż sliding) get 0.
    """
    q = w[W_Q[0] : W_Q[1]]
    qd = w[W_QD[0] : W_QD[1]]
    M = w[W_FL_M[0] : W_FL_M[1]].reshape((7, 7))
    f = w[W_FL_F[0] : W_FL_F[1]]
    x = w[W_FL_X[0] : W_FL_X[1]]
    z = w[W_FL_Z[0] : W_FL_Z[1]]
    J = w[W_FL_J[0] : W_FL_J[1]].reshape((3, 7))
    free_rates(y, mode, p, q, qd, J)
    gk.free_mass_bias(q, qd, p, beta, M, f)  # M and h of the single-support states' kernel
    Qphi, Qpsi = magnetic_torque(y, b)
    D0, D1 = leg_damping(y, p)
    f[0] = D0 - f[0]
    f[1] = D1 - f[1]
    f[2] = Qphi - f[2]
    f[3] = Qpsi - f[3]
    for i in range(4, 7):
        f[i] = -f[i]
    if not cholesky_factor(M, 7):
        return False
    cholesky_apply(M, f, 7, x)
    if mode != MODE_FLIGHT:
        # one normal constraint (the Jacobian is already in J from free_rates)
        for j in range(7):
            z[j] = J[2, j]
        cholesky_apply(M, z, 7, z)
        jd = w[W_FL_F[0] : W_FL_F[1]]  # f is no longer needed: reuse it for J̇ q̇
        gk.contact_jdot(mode - MODE_SA, q, qd, p, jd)
        a = jd[2]
        c = 0.0
        for j in range(7):
            a += J[2, j] * x[j]
            c += J[2, j] * z[j]
        if not c > 0.0:
            return False
        lam = -a / c
        for j in range(7):
            x[j] += lam * z[j]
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
    if not deriv_free(yf, np.int64(MODE_FLIGHT), p, beta, b, w, dy):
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
