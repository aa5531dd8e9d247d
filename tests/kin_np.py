"""Independent numpy kinematics of the robot, written from the paper's definitions.

Used by the physics tests to check the generated kernels against a second, hand-written
implementation (frames, body positions, angular velocities, energies, momenta).
"""

from __future__ import annotations

import numpy as np


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def frames(th1, th2, phi, psi):
    """Columns = unit vectors of frames 1, 2, 3, 4 in platform coordinates."""
    C1 = rz(psi).T
    C2 = C1 @ rx(phi).T
    C3 = C2 @ ry(th1).T
    C4 = C2 @ ry(th2).T
    return C1, C2, C3, C4


def bodies(q, qd, p):
    """[(m, r_G, v_G, ω, I_world)] for legs A, B and the shaft body.

    q = (θ1, θ2, φ, ψ, X, Y, Z); qd its rates; p a BigFootParams.
    Velocities are computed by central finite differences of positions along qd and from the
    paper's angular velocity formulas.
    """
    q = np.asarray(q, float)
    qd = np.asarray(qd, float)

    def positions(qq):
        C1, C2, C3, C4 = frames(*qq[:4])
        D = qq[4:7]
        j2 = C2[:, 1]
        return (
            D - p.L_G * j2 - p.H_G * C3[:, 2],
            D + p.L_G * j2 - p.H_G * C4[:, 2],
            D.copy(),
        )

    eps = 1e-7
    rp = positions(q + eps * qd)
    rm = positions(q - eps * qd)
    r0 = positions(q)
    C1, C2, C3, C4 = frames(*q[:4])
    k = np.array([0.0, 0.0, 1.0])
    i1 = C1[:, 0]
    j2 = C2[:, 1]
    dth1, dth2, dphi, dpsi = qd[:4]
    wA = dpsi * k + dphi * i1 + dth1 * j2
    wB = dpsi * k + dphi * i1 + dth2 * j2
    wC = dpsi * k + dphi * i1
    IA = C3 @ np.diag([p.I_A_xx, p.I_A_yy, p.I_A_zz]) @ C3.T
    IB = C4 @ np.diag([p.I_B_xx, p.I_B_yy, p.I_B_zz]) @ C4.T
    IC = C2 @ np.diag([p.I_C_xx, p.I_C_yy, p.I_C_zz]) @ C2.T
    out = []
    for m, r, a, b_, w, inertia in (
        (p.m_A, r0[0], rp[0], rm[0], wA, IA),
        (p.m_B, r0[1], rp[1], rm[1], wB, IB),
        (p.m_C, r0[2], rp[2], rm[2], wC, IC),
    ):
        out.append((m, r, (a - b_) / (2 * eps), w, inertia))
    return out


def kinetic_energy(q, qd, p):
    return sum(0.5 * m * v @ v + 0.5 * w @ inertia @ w for m, _, v, w, inertia in bodies(q, qd, p))


def potential_energy(q, p, beta):
    K = np.array([-np.sin(beta), 0.0, np.cos(beta)])
    return sum(m * p.g * (K @ r) for m, r, *_ in bodies(q, np.zeros(7), p))


def angular_momentum(q, qd, p, point):
    """Angular momentum of the robot about a fixed point (platform frame)."""
    Hm = np.zeros(3)
    for m, r, v, w, inertia in bodies(q, qd, p):
        Hm += np.cross(r - point, m * v) + inertia @ w
    return Hm


def linear_momentum(q, qd, p):
    return sum(m * v for m, _, v, _, _ in bodies(q, qd, p))


def contact_point(q, p, state):
    """Contact point (platform frame) of state 'a'..'d', from the sole geometry."""
    C1, C2, C3, C4 = frames(*q[:4])
    D = np.asarray(q[4:7], float)
    j2, k2 = C2[:, 1], C2[:, 2]
    H = np.sqrt(p.H_B**2 - p.L**2)
    k = np.array([0.0, 0.0, 1.0])
    return {
        "a": D - p.L * j2 - H * k2,
        "b": D + p.L * j2 - H * k2,
        "c": D - p.H_B * k,
        "d": D - p.H_B * k,
    }[state]


def stance_omega(qd, q, state):
    C1, C2, _, _ = frames(*q[:4])
    k = np.array([0.0, 0.0, 1.0])
    dth1, dth2, dphi, dpsi = qd[:4]
    th = dth1 if state in ("a", "c") else dth2
    return dpsi * k + dphi * C1[:, 0] + th * C2[:, 1]


def lowest_foot_point(q, p, leg, n=4001):
    """Lowest point of a foot's sole (sphere zone outboard of the inner face) and edge.

    The foot of leg A occupies the part of the sphere of radius H_B about D with lateral
    coordinate (along j2) <= -L; leg B the part >= +L. Returned by brute-force sampling.
    """
    C1, C2, _, _ = frames(*q[:4])
    D = np.asarray(q[4:7], float)
    i2, j2, k2 = C2[:, 0], C2[:, 1], C2[:, 2]
    s = -1.0 if leg == "A" else 1.0
    H = np.sqrt(p.H_B**2 - p.L**2)
    best = None
    # inner edge circle
    t = np.linspace(-np.pi, np.pi, n)
    pts = D + s * p.L * j2 + H * (np.cos(t)[:, None] * (-k2) + np.sin(t)[:, None] * i2)
    # sphere zone: lateral coordinate from L to H_B
    lat = np.linspace(p.L, p.H_B, 400)
    ang = np.linspace(-np.pi, np.pi, 400)
    LA, AN = np.meshgrid(lat, ang)
    rad = np.sqrt(np.maximum(p.H_B**2 - LA**2, 0.0))
    zone = (
        D
        + (s * LA)[..., None] * j2
        + (rad * np.cos(AN))[..., None] * (-k2)
        + (rad * np.sin(AN))[..., None] * i2
    ).reshape(-1, 3)
    allp = np.vstack([pts, zone])
    best = allp[np.argmin(allp[:, 2])]
    return best
