"""The uniform magnetic field on the shaft magnets: the coils, the field vector, its torques.

The field is the coils' field: each coil axis follows its command through a first-order lag
of cut-off ``coil_cutoff_hz`` (ideal square pulses when it is infinite). Within one field
command the field is then an exponential in time, known in closed form (`field_record`,
`field_at`); the coils' field is carried from one command to the next (`coil_after`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import FIELD_FRAME_SPACE, P_FIELD_FRAME, P_coil_cutoff_hz, P_k_m
from bigfoot_gym.sim.layout import F_START, F_T0, F_TARGET, F_TAU, I_PHI, I_PSI, N_FIELD


@njit(cache=True)
def field_direction(phi_m, psi_m):
    """The field direction j_m in the coils' axes.

    j_m = (−cos φ_m sin ψ_m, cos φ_m cos ψ_m, sin φ_m), the y-axis of the paper's field frame
    R_x(φ_m) R_z(ψ_m).
    """
    cm = math.cos(phi_m)
    return -cm * math.sin(psi_m), cm * math.cos(psi_m), math.sin(phi_m)


@njit(cache=True)
def field_vector(P_m, phi_m, psi_m, beta, p, b):
    """B = k_m P_m j_m in platform coordinates (N·m).

    j_m is `field_direction`. With ``field_frame = space`` its components are lab
    (space-frame) ones, rotated into the platform frame by the slope.
    """
    k = p[P_k_m] * P_m
    jx, jy, jz = field_direction(phi_m, psi_m)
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


@njit(cache=True)
def coil_vector(P_m, phi_m, psi_m, p, c):
    """The commanded field k_m P_m j_m in the coils' axes (N·m), into c.

    The coils' axes are the platform frame (``field_frame = platform``) or the lab frame
    (``space``); `coils_to_platform` rotates them into the platform frame.
    """
    k = p[P_k_m] * P_m
    jx, jy, jz = field_direction(phi_m, psi_m)
    c[0] = k * jx
    c[1] = k * jy
    c[2] = k * jz


@njit(cache=True)
def coils_to_platform(c, beta, p, b):
    """The coils' field c (their axes, N·m) in platform coordinates, into b."""
    if int(p[P_FIELD_FRAME]) == FIELD_FRAME_SPACE:
        S = np.empty((3, 3))
        gk.field_space_to_platform(beta, S)
        for i in range(3):
            b[i] = S[i, 0] * c[0] + S[i, 1] * c[1] + S[i, 2] * c[2]
    else:
        b[0] = c[0]
        b[1] = c[1]
        b[2] = c[2]


@njit(cache=True)
def coil_tau(p):
    """The coils' time constant τ = 1 / (2π f_c) (s); 0 for ideal coils (f_c = ∞)."""
    fc = p[P_coil_cutoff_hz]
    if fc == math.inf:
        return 0.0
    return 1.0 / (2.0 * math.pi * fc)


@njit(cache=True)
def field_record(field, beta, p, coil, t0, fld):
    """The field of a segment that starts at t0 with the coils' field ``coil``, into ``fld``.

    ``field`` is the command (P_m, φ_m, ψ_m). Each coil axis is a first-order lag of its
    command, τ ċ = c_cmd − c, so between two commands c(t) = c_cmd + (c(t0) − c_cmd)
    e^(−(t − t0)/τ); the slope's rotation is fixed within the segment, so the platform-frame
    field b = S c follows the same exponential, from S c(t0) (F_START) to the command's
    `field_vector` (F_TARGET). Ideal coils (τ = 0) give the command at once.
    """
    target = fld[F_TARGET : F_TARGET + 3]
    field_vector(field[0], field[1], field[2], beta, p, target)
    tau = coil_tau(p)
    fld[F_T0] = t0
    fld[F_TAU] = tau
    start = fld[F_START : F_START + 3]
    if tau > 0.0:
        coils_to_platform(coil, beta, p, start)
    else:
        for i in range(3):
            start[i] = target[i]


@njit(cache=True)
def field_at(fld, t, b):
    """The platform-frame field vector b (N·m) at time t of the segment ``fld`` (`field_record`)."""
    tau = fld[F_TAU]
    if tau == 0.0:
        b[0] = fld[F_TARGET]
        b[1] = fld[F_TARGET + 1]
        b[2] = fld[F_TARGET + 2]
        return
    e = math.exp(-(t - fld[F_T0]) / tau)
    for i in range(3):
        b[i] = fld[F_TARGET + i] + (fld[F_START + i] - fld[F_TARGET + i]) * e


@njit(cache=True)
def coil_after(field, p, coil, dt):
    """The coils' field (their axes, N·m) dt (s) after the command ``field``, c in place."""
    c = np.empty(3)
    coil_vector(field[0], field[1], field[2], p, c)
    tau = coil_tau(p)
    if tau == 0.0:
        for i in range(3):
            coil[i] = c[i]
        return
    e = math.exp(-dt / tau)
    for i in range(3):
        coil[i] = c[i] + (coil[i] - c[i]) * e


@njit(cache=True)
def segment_fields(T, index, segments, p, beta, B):
    """The platform-frame field vector (N·m) at each time T[k] of segment index[k], into B.

    A row of ``segments`` is (t_start, t_end, P_m, φ_m, ψ_m, c_x, c_y, c_z): the command and
    the coils' field at its start (`bigfoot_gym.sim.drive.DriveLog.segments`).
    """
    fld = np.empty(N_FIELD)
    last = -1
    for k in range(T.shape[0]):
        j = index[k]
        if j != last:
            field_record(segments[j, 2:5], beta, p, segments[j, 5:8], segments[j, 0], fld)
            last = j
        field_at(fld, T[k], B[k])
