"""Guards of the contact states: the functions whose zero crossings are the hybrid events.

An event happens when a guard falls from > 0 to <= 0 (the direction is stated per guard in
`guards`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym.model.params import FRICTION_COULOMB, P_FRICTION_MODEL, P_pitch_limit, P_roll_limit
from bigfoot_gym.sim.dynamics import force_from_rates
from bigfoot_gym.sim.friction import deriv, deriv_tanh_raw, slot_coef, slot_index
from bigfoot_gym.sim.kinematics import alpha_of
from bigfoot_gym.sim.layout import (
    G_FRICTION,
    I_DTH1,
    I_PHI,
    I_TH1,
    I_TH2,
    MODE_A,
    MODE_B,
    MODE_C,
    MODE_D,
    W_FORCE,
    W_HOLD,
)

_HOLD = W_HOLD[0]


@njit(cache=True)
def phi_accel_tanh(y, mode, p, beta, b, w):
    """φ̈ in a single-support state with the regularised friction law (for ds exits).

    At φ̇ = 0 the regularised roll friction vanishes, so a foot lifts out of double support
    when the roll torque beats gravity, for either friction law.
    """
    r = deriv_tanh_raw(y, mode, p, beta, b)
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
    g4..g6: Coulomb friction slots (see `deriv_coulomb`): fs[k]·v_k while slipping (the
    velocity reaches zero), c_k − |λ_k| while stuck (the holding torque reaches c_k); +1
    with the regularised law.
    ``need_force``: 0 skips the force-based guards (they are then +1), 1 computes them,
    2 takes q̈ from the `rhs` call at y that the caller has just made (single support).
    """
    al = alpha_of(p)
    rl = p[P_roll_limit]
    pl = p[P_pitch_limit]
    phi = y[I_PHI]
    g[G_FRICTION] = 1.0
    g[G_FRICTION + 1] = 1.0
    g[G_FRICTION + 2] = 1.0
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
            a_ = phi_accel_tanh(y, np.int64(MODE_A), p, beta, b, w)
            g[0] = -a_ if math.isfinite(a_) else 1.0
            b_ = phi_accel_tanh(y, np.int64(MODE_B), p, beta, b, w)
            g[1] = b_ if math.isfinite(b_) else 1.0
        else:
            g[0] = 1.0
            g[1] = 1.0
        return
    if need_force == 1:
        r = deriv(y, mode, p, beta, b, w, fs)
        if not r[0]:
            need_force = 0
    if need_force > 0:
        F = w[W_FORCE[0] : W_FORCE[1]]
        force_from_rates(p, beta, w, F)
        g[3] = F[2]
    else:
        g[3] = 1.0
    if int(p[P_FRICTION_MODEL]) == FRICTION_COULOMB:
        for k in range(3):
            c = slot_coef(p, k)
            if c <= 0.0:
                continue
            if fs[k] != 0.0:
                g[G_FRICTION + k] = fs[k] * y[I_DTH1 + slot_index(mode, k)]
            elif need_force > 0:
                g[G_FRICTION + k] = c - abs(w[_HOLD + k])
