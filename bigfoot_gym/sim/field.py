"""The uniform magnetic field on the shaft magnets: field vector and its generalized torques."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import FIELD_FRAME_SPACE, P_FIELD_FRAME, P_k_m
from bigfoot_gym.sim.layout import I_PHI, I_PSI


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
    if int(p[P_FIELD_FRAME]) == FIELD_FRAME_SPACE:
        S = np.empty((3, 3))
        gk.field_space_to_platform(beta, S)
        for i in range(3):
            b[i] = k * (S[i, 0] * jx + S[i, 1] * jy + S[i, 2] * jz)
    else:
        b[0] = k * jx
        b[1] = k * jy
        b[2] = k * jz


@njit(cache=True)
def magnetic_torque(y, b):
    """Generalized torques (Q_φ, Q_ψ) (N·m) of the field vector ``b`` on the shaft magnets.

    The paper's Q_3m, Q_4m (the generated kernel); the field does no work on θ1, θ2, X, Y, Z.
    """
    return gk.mag_torque(y[I_PHI], y[I_PSI], b[0], b[1], b[2])
