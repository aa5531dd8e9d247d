"""The plastic impact maps: zero restitution, sticking (no slip) or sliding on the cone's edge."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import P_mu
from bigfoot_gym.sim.free import normal_column
from bigfoot_gym.sim.kinematics import fill_B, fill_q, fill_rates
from bigfoot_gym.sim.layout import (
    I_DPHI,
    I_DTH1,
    I_DX,
    I_DY,
    I_DZ,
    I_PHI,
    I_Z,
    MODE_DS,
    MODE_FLIGHT,
    MODE_SA,
    N_Y,
    N_YC,
    W_BMAP,
    W_FL_J,
    W_FL_M,
    W_FL_Z,
    W_FRED,
    W_IMPULSE,
    W_MASS,
    W_MQD,
    W_MRED,
    W_Q,
    W_QD_PRE,
    W_SIZE,
    W_U,
    W_UPOST,
    W_VMAP,
)
from bigfoot_gym.sim.linalg import cholesky_factor, cholesky_solve


@njit(cache=True)
def impact_project(y, mode_old, mode_new, p, w, y_out):
    """Plastic impact: q̇⁺ = B_new u⁺ with Bᵀ_new M (q̇⁺ − q̇⁻) = 0 (no bounce, no slip).

    The impulse acts only at the new contact point, so momentum balance projected on the
    new state's admissible motions gives u⁺ = (Bᵀ M B)⁻¹ Bᵀ M q̇⁻. Returns False on failure.
    Angles are unchanged; in double support φ is set to 0 and φ̇ = 0. The old state may be
    flight or sliding (a touchdown, a foot that sticks again): its q̇⁻ is read from the
    state (`kinematics.free_rates`); the new one is a rolling state, whose base slots (Z, Ẋ,
    Ẏ, Ż) are cleared.

    The ground's impulse on the robot is left in W_IMPULSE (a result region): M (q̇⁺ − q̇⁻)
    = Σ J_cᵀ Λ_c over the new contact(s), and the contact Jacobians' last three columns (X,
    Y, Z) are the identity, so rows 4..6 of M (q̇⁺ − q̇⁻) are the total impulse Λ (N·s,
    platform frame; both edges together in double support).

    y_out must hold N_Y entries, w W_SIZE, and y N_Y from flight or sliding (N_YC from a
    rolling state); False otherwise: numba does not check bounds, so a shorter array would
    be read or written past its end.
    """
    need = N_Y if mode_old >= MODE_FLIGHT else N_YC
    if y.shape[0] < need or y_out.shape[0] < N_Y or w.shape[0] < W_SIZE:
        return False
    q = w[W_Q[0] : W_Q[1]]
    qdm = w[W_QD_PRE[0] : W_QD_PRE[1]]
    u = w[W_U[0] : W_U[1]]
    M = w[W_MASS[0] : W_MASS[1]].reshape((7, 7))
    B = w[W_BMAP[0] : W_BMAP[1]].reshape((7, 4))
    Vs = w[W_VMAP[0] : W_VMAP[1]].reshape((7, 4))
    Mr = w[W_MRED[0] : W_MRED[1]].reshape((4, 4))
    fr = w[W_FRED[0] : W_FRED[1]]
    up = w[W_UPOST[0] : W_UPOST[1]]
    Mq = w[W_MQD[0] : W_MQD[1]]
    fill_rates(y, mode_old, p, q, qdm, u, B, Vs)
    for i in range(N_YC):
        y_out[i] = y[i]
    for i in range(N_YC, N_Y):
        y_out[i] = 0.0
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
    if not cholesky_solve(Mr, fr, n, up):
        return False
    # q̇⁺ = B u⁺ -> the state's rates
    for i in range(4):
        s = 0.0
        for a in range(n):
            s += B[i, a] * up[a]
        y_out[I_DTH1 + i] = s
    if mode_new == MODE_DS:
        y_out[I_DPHI] = 0.0
    # the total impulse: rows X, Y, Z of M (B u⁺ − q̇⁻)
    lam = w[W_IMPULSE[0] : W_IMPULSE[1]]
    for k in range(3):
        s = -Mq[4 + k]
        for j in range(7):
            v = 0.0
            for a in range(n):
                v += B[j, a] * up[a]
            s += M[4 + k, j] * v
        lam[k] = s
    return True


@njit(cache=True)
def outside_cone(p, w):
    """Whether the impulse in W_IMPULSE leaves the friction cone |Λ_t| <= μ Λ_n (finite ``mu``)."""
    mu = p[P_mu]
    if not mu < math.inf:
        return False
    lam = w[W_IMPULSE[0] : W_IMPULSE[1]]
    return math.sqrt(lam[0] * lam[0] + lam[1] * lam[1]) > mu * lam[2]


@njit(cache=True)
def sliding_impact(y, mode_old, target, p, w, y_out):
    """The plastic impact onto foot geometry ``target`` (a..d) that slides on the cone's edge.

    Call it right after `impact_project` onto ``target`` whose impulse Λ left the cone
    (`outside_cone`): Λ stays in W_IMPULSE on entry. The normal velocity of the new contact
    goes to zero (plastic) and the tangential impulse lies on the cone's edge along the
    sticking impulse's direction d = Λ_t / |Λ_t|: with G = J_n + μ (d_x J_x + d_y J_y) of the
    target's contact Jacobian J at the impact's configuration,

        Λ_n = −J_n q̇⁻ / (J_n M⁻¹ Gᵀ),    q̇⁺ = q̇⁻ + M⁻¹ Gᵀ Λ_n,

    and the impulse Λ_n (μ d_x, μ d_y, 1) replaces Λ in W_IMPULSE. y_out receives the
    sliding state on the target geometry (mode MODE_SA + target: Ẋ, Ẏ are states, Z and Ż
    slots 0). Returns False if the map failed (J_n M⁻¹ Gᵀ <= 0 or a non-finite result).
    """
    mu = p[P_mu]
    lam = w[W_IMPULSE[0] : W_IMPULSE[1]]
    lt = math.sqrt(lam[0] * lam[0] + lam[1] * lam[1])
    if not lt > 0.0:
        return False
    dx = lam[0] / lt
    dy = lam[1] / lt
    q = np.empty(7)
    qdm = np.empty(7)
    fill_rates(
        y,
        mode_old,
        p,
        q,
        qdm,
        w[W_U[0] : W_U[1]],
        w[W_BMAP[0] : W_BMAP[1]].reshape((7, 4)),
        w[W_VMAP[0] : W_VMAP[1]].reshape((7, 4)),
    )
    for i in range(N_YC):
        y_out[i] = y[i]
    for i in range(N_YC, N_Y):
        y_out[i] = 0.0
    slide = MODE_SA + target
    fill_q(y_out, slide, p, q)
    M = w[W_FL_M[0] : W_FL_M[1]].reshape((7, 7))
    J = w[W_FL_J[0] : W_FL_J[1]].reshape((3, 7))
    z = w[W_FL_Z[0] : W_FL_Z[1]]
    gk.mass_matrix(q, p, M)
    gk.contact_jacobian(target, q, p, J)
    if not cholesky_factor(M, 7):
        return False
    c = normal_column(J, M, mu, dx, dy, z)
    vn = 0.0
    for j in range(7):
        vn += J[2, j] * qdm[j]
    if not c > 0.0:
        return False
    ln = max(0.0, -vn / c)
    s = 0.0
    for j in range(7):
        qdm[j] += ln * z[j]
        s += qdm[j]
    for i in range(4):
        y_out[I_DTH1 + i] = qdm[i]
    y_out[I_DX] = qdm[4]
    y_out[I_DY] = qdm[5]
    y_out[I_Z] = 0.0
    y_out[I_DZ] = 0.0
    lam[0] = mu * dx * ln
    lam[1] = mu * dy * ln
    lam[2] = ln
    return math.isfinite(s)
