"""Lagrange's equations of the generated kernels, and the paper's printed generalized forces.

Two groups of checks, each written so that it can fail:

1. **The generated bias is Lagrange's.** With q the seven floating-base coordinates
   (θ1, θ2, φ, ψ, X, Y, Z), the dynamics are ``M(q) q̈ + h(q, q̇) = Q + Jᵀλ``
   (`bigfoot_gym.derivation.model.derive`, `bigfoot_gym.sim.dynamics`), so Lagrange's
   equations ``d/dt ∂T/∂q̇ − ∂T/∂q + ∂V/∂q = Q + Jᵀλ`` require

       h(q, q̇) = Ṁ q̇ − ∂T/∂q + ∂V/∂q,   T = ½ q̇ᵀ M q̇.

   The derivation builds h body by body (Kane's form) instead of differentiating M, so this
   is a real check of the generated ``bias`` against the generated ``mass_matrix``,
   ``kinetic_energy`` and ``potential_energy`` (whose T and V `tests/test_physics.py`
   compares with independent numpy kinematics). Ṁ q̇ and the gradients are taken by
   five-point central differences. Their error is checked in the test itself: the result at
   step ε and at 2ε differ by less than a tenth of the tolerance (a fourth-order stencil's
   error at ε is about 1/15 of that difference; observed: ≲ 2e-11 for the velocity terms,
   ≲ 4e-10 for the gravity terms, whose differences of V are round-off-limited), and the
   tolerance (1e-8 of the size of the terms) is still more than six orders of magnitude below
   what a dropped or sign-flipped term does (it changes some component by O(1) of its size).

2. **The paper's printed generalized forces** (``shared/paper/bigfoot-model.tex``, section
   "Constraint Forces" and "Magnetic Moment"), written below in numpy from the printed
   expressions with the readings of ``shared/MODEL-NOTES.md``, against what the code computes:

   - Q_3m, Q_4m against the generated ``mag_force`` of the field vector that the core builds
     (`bigfoot_gym.sim.field.field_vector`, ``field_frame="platform"``, the paper's frame).
   - Q_1c … Q_6c are the generalized forces of the horizontal contact force (r_x, r_y) in the
     paper's reduced coordinates q_p = (θ1, θ2, φ, ψ, x, y), where (x, y) is the stance hip
     and Z is eliminated by the holonomic height constraint. The code has no such
     coordinates: it uses the floating base q and, per contact state, the Jacobian J of the
     material contact point (generated ``contact_jacobian_*``), through which a contact force
     λ acts as Jᵀλ. The honest comparison is therefore ``Eᵀ Jᵀ λ = Q_c(r_x, r_y)``, with E =
     ∂q/∂q_p the Jacobian of the paper's coordinates into the code's, written from the
     paper's position vectors (r_D = r_A ± L j2, the Z formulas); the normal component of λ
     must do no work in the paper's coordinates.
   - The paper's reduced equations of motion as a whole: the accelerations and the ground
     reaction that the compiled core computes (`core.contact_force`, which runs the projected
     dynamics), mapped to the paper's coordinates, satisfy
     ``Eᵀ (M q̈ + h) = Q_c(F_x, F_y) + Q_r + Q_f + Q_m`` with every right-hand term as printed
     (exact sgn friction: the default Coulomb law, all velocities non-zero). The left side is
     the paper's ``d/dt ∂L/∂q̇_p − ∂L/∂q_p`` by the chain rule (q = f(q_p) is a holonomic
     embedding), not an independent evaluation of the paper's Lagrangian.

   Readings applied (MODEL-NOTES, "Geometry that makes the paper's equations consistent"):
   roll is about i1 (so j2 = (−sin ψ cos φ, cos ψ cos φ, sin φ), i2 = i1); H = √(H_B² − L²);
   the shaft centre is r_D = r_A + (a + c − b − d) L j2 (printed: (a − b) L j2); the field
   direction j_m is in the platform frame ("Field frame"); the paper's k_m p_m is the code's
   k_m·P_m (only the product is identifiable). One typo is not in the notes: the
   printed Q_3c opens a parenthesis it never closes, ``(r_y cos ψ − r_x sin ψ (H (a + b) cos φ
   + …)``; the only dimensionally consistent reading (a force times a length) is
   ``(r_y cos ψ − r_x sin ψ)(H (a + b) cos φ + H_B (c + d) + L (d − c) sin φ)``, used below.
   With these readings every printed term agrees with the code to round-off; with the printed
   r_D the curved-sole states c and d disagree (a test below keeps that visible).

   Not compared: the paper's impact impulses (its second Q_1c … Q_7c); the impact map is
   checked by its own invariants in `tests/test_physics.py` and against the KKT reference in
   `tests/test_reference.py`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core

P0 = BigFootParams()
PA = P0.to_array()
STATES = ("a", "b", "c", "d")

# ----------------------------------------------------------------------------- 1. Lagrange
FD_STEP = 1e-3  # rad (angles); the five-point stencil's error is checked at ε and 2ε
RTOL_FD = 1e-8  # of the size of the terms of each component


def _mass_matrix(q):
    M = np.empty((7, 7))
    gk.mass_matrix(q, PA, M)
    return M


def _bias(q, qd, beta):
    h = np.empty(7)
    gk.bias(q, qd, PA, beta, h)
    return h


def _d5(f, x, v, h):
    """d/ds f(x + s v) at s = 0 by the five-point central difference with step h."""
    return (-f(x + 2 * h * v) + 8 * f(x + h * v) - 8 * f(x - h * v) + f(x - 2 * h * v)) / (12 * h)


def lagrange_terms(q, qd, beta, step=FD_STEP):
    """(Ṁ q̇, ∂T/∂q, ∂V/∂q) by finite differences of the generated M, T and V.

    Ṁ q̇ = (d/dt M(q + t q̇)) q̇ at t = 0, with t stepped so that no angle moves by more
    than ``step``; the gradients step each coordinate by ``step`` (the positions X, Y, Z too:
    V is linear in them and T does not depend on them, so any step is exact there).
    """
    t = step / np.max(np.abs(qd[:4]))
    Mdot_qd = _d5(_mass_matrix, q, qd, t) @ qd
    eye = np.eye(7)
    dT = np.array([_d5(lambda x: gk.kinetic_energy(x, qd, PA), q, e, step) for e in eye])
    dV = np.array([_d5(lambda x: gk.potential_energy(x, PA, beta), q, e, step) for e in eye])
    return Mdot_qd, dT, dV


def _random_floating_base(rng):
    """q, q̇ (7 each) anywhere in the floating base (no contact), and a slope β ≠ 0."""
    q = np.concatenate([rng.uniform(-1.2, 1.2, 4), rng.uniform(-0.01, 0.01, 3)])
    qd = np.concatenate([rng.uniform(-3.0, 3.0, 4), rng.uniform(-0.05, 0.05, 3)])
    beta = rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.3)
    return q, qd, beta


def lagrange_residuals(bias, q, qd, beta):
    """Relative residuals of ``bias`` against Lagrange's equations at one state.

    Args:
        bias: ``bias(q, qd, beta) -> h`` (7), the function under test.
        q, qd, beta: The state and the slope.

    Returns:
        (velocity, gravity, fd_error): the largest residual of the velocity part
        h(q, q̇) − h(q, 0) against Ṁ q̇ − ∂T/∂q, of the gravity part h(q, 0) against ∂V/∂q,
        and of the finite differences at ε against those at 2ε; each relative to the size of
        the terms of its component (floored at 1e-6 of the largest component of its unit, for
        components that vanish identically, such as ∂V/∂Y, whose differences are round-off).
    """
    Mdot_qd, dT, dV = lagrange_terms(q, qd, beta)
    Mdot_qd2, dT2, dV2 = lagrange_terms(q, qd, beta, 2 * FD_STEP)
    h_grav = bias(q, np.zeros(7), beta)
    h_vel = bias(q, qd, beta) - h_grav

    def scale(*terms):
        s = np.sum([np.abs(x) for x in terms], axis=0)
        floor = np.empty(7)
        floor[:4] = 1e-6 * np.max(s[:4])  # N·m (angle rows)
        floor[4:] = 1e-6 * np.max(s[4:])  # N (position rows)
        return np.maximum(s, floor)

    s_vel = scale(Mdot_qd, dT)
    s_grav = scale(dV)
    velocity = np.max(np.abs(h_vel - (Mdot_qd - dT)) / s_vel)
    gravity = np.max(np.abs(h_grav - dV) / s_grav)
    fd_error = max(
        np.max(np.abs((Mdot_qd - dT) - (Mdot_qd2 - dT2)) / s_vel),
        np.max(np.abs(dV - dV2) / s_grav),
    )
    return velocity, gravity, fd_error


def test_kinetic_energy_is_the_quadratic_form_of_the_mass_matrix():
    """T = ½ q̇ᵀ M q̇ with M symmetric positive definite (M is the Hessian of T in the derivation)."""
    rng = np.random.default_rng(10)
    for _ in range(10):
        q, qd, _ = _random_floating_base(rng)
        M = _mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0
        assert gk.kinetic_energy(q, qd, PA) == pytest.approx(0.5 * qd @ M @ qd, rel=1e-12)


def test_generated_bias_satisfies_lagrange_equations():
    """h(q, q̇) = Ṁ q̇ − ∂T/∂q + ∂V/∂q at random states on slopes β ≠ 0 (finite differences)."""
    rng = np.random.default_rng(11)
    for _ in range(12):
        q, qd, beta = _random_floating_base(rng)
        velocity, gravity, fd_error = lagrange_residuals(_bias, q, qd, beta)
        assert fd_error < 0.1 * RTOL_FD  # the differences are converged at this step
        assert velocity < RTOL_FD
        assert gravity < RTOL_FD


def test_bias_does_not_depend_on_the_base_velocity():
    """h ignores Ẋ, Ẏ, Ż (`mass_bias` relies on it): the base velocity couples to the angles
    only through d/dt of the centre of mass, whose terms cancel in Lagrange's equations (the
    finite-difference check above runs with non-zero base velocities), and M's translational
    block is the constant m_total I."""
    rng = np.random.default_rng(12)
    for _ in range(5):
        q, qd, beta = _random_floating_base(rng)
        other = qd.copy()
        other[4:] = rng.uniform(-0.05, 0.05, 3)
        np.testing.assert_allclose(_bias(q, qd, beta), _bias(q, other, beta), rtol=1e-12, atol=0)
        M = _mass_matrix(q)
        np.testing.assert_allclose(M[4:, 4:], P0.m_total * np.eye(3), rtol=1e-14, atol=0)


# ----------------------------------------------------------------------------- 2. the paper
RTOL_PAPER = 1e-11  # round-off only (observed ≲ 1e-14): the same quantities in two forms


def _indicators(state):
    """The paper's contact-state flags (a, b, c, d): 1 for the state, 0 for the others."""
    return tuple(1.0 if s == state else 0.0 for s in STATES)


def paper_constraint_forces(state, phi, psi, r_x, r_y, p=P0):
    """The paper's Q_1c … Q_6c (section "Constraint Forces"), as printed.

    Q_3c with its parenthesis closed after ``r_x sin ψ`` (module docstring).
    """
    a, b, c, d = _indicators(state)
    H, H_B, L = p.H, p.H_B, p.L
    along_i1 = r_x * math.cos(psi) + r_y * math.sin(psi)
    across = r_y * math.cos(psi) - r_x * math.sin(psi)
    return np.array(
        [
            -(a * H + c * H_B * math.cos(phi)) * along_i1,
            -(b * H + d * H_B * math.cos(phi)) * along_i1,
            across * (H * (a + b) * math.cos(phi) + H_B * (c + d) + L * (d - c) * math.sin(phi)),
            (-r_x * math.cos(psi) - r_y * math.sin(psi))
            * (H * (a + b) * math.sin(phi) + L * (c - d) * math.cos(phi)),
            r_x,
            r_y,
        ]
    )


def paper_magnetic_forces(phi, psi, phi_m, psi_m, k_m_p_m):
    """The paper's Q_3m = τ_m·i1 and Q_4m = τ_m·k (section "Magnetic Moment"), as printed."""
    return (
        k_m_p_m
        * (
            math.sin(phi_m) * math.cos(phi)
            - math.cos(phi_m) * math.sin(phi) * math.cos(psi_m - psi)
        ),
        k_m_p_m * math.cos(phi_m) * math.cos(phi) * math.sin(psi_m - psi),
    )


def paper_friction_forces(state, u, p=P0):
    """The paper's Q_r (rolling, with its (a + c), (b + d) factors) and Q_f (leg damping), as
    printed on (θ1, θ2, φ, ψ); sgn exact, which the default Coulomb law applies while slipping."""
    a, b, c, d = _indicators(state)
    dth1, dth2, dphi, dpsi = u
    return np.array(
        [
            -(a + c) * p.c_r1 * np.sign(dth1) - p.c_f1 * dth1,
            -(b + d) * p.c_r1 * np.sign(dth2) - p.c_f1 * dth2,
            -p.c_r2 * np.sign(dphi),
            -p.c_r2 * np.sign(dpsi),
        ]
    )


def paper_embedding(state, phi, psi, p=P0, shaft_offset=None):
    """E = ∂q/∂q_p (7 x 6): the paper's coordinates (θ1, θ2, φ, ψ, x, y) into the code's.

    The paper's (x, y, Z) is the stance hip r_A (MODEL-NOTES); the shaft centre is
    r_D = r_A + s L j2 with s = a + c − b − d (printed: a − b; ``shaft_offset`` overrides s),
    and the hip height is the paper's integrated k-constraint: Z = H cos φ (a, b),
    H_B − L sin φ (c), H_B + L sin φ (d).
    """
    a, b, c, d = _indicators(state)
    s = a + c - b - d if shaft_offset is None else shaft_offset
    cphi, sphi, cpsi, spsi = math.cos(phi), math.sin(phi), math.cos(psi), math.sin(psi)
    # j2 = (−sin ψ cos φ, cos ψ cos φ, sin φ) and its partial derivatives
    dj2_dphi = np.array([spsi * sphi, -cpsi * sphi, cphi])
    dj2_dpsi = np.array([-cpsi * cphi, -spsi * cphi, 0.0])
    dZ_dphi = (a + b) * (-p.H * sphi) + c * (-p.L * cphi) + d * (p.L * cphi)
    E = np.zeros((7, 6))
    E[0, 0] = E[1, 1] = E[2, 2] = E[3, 3] = 1.0
    E[4, 4] = E[5, 5] = 1.0
    E[4:7, 2] = s * p.L * dj2_dphi + np.array([0.0, 0.0, dZ_dphi])
    E[4:7, 3] = s * p.L * dj2_dpsi
    return E


def _contact_jacobian(state, q):
    J = np.empty((3, 7))
    gk.contact_jacobian(STATES.index(state), q, PA, J)
    return J


def _random_contact_state(rng, mode, p=P0):
    """A state y (10) inside the region of single-support state ``mode``, speeds away from 0."""
    y = np.zeros(core.N_Y)
    y[0:2] = rng.uniform(-0.8, 0.8, 2)
    y[3] = rng.uniform(-math.pi, math.pi)
    y[4:8] = rng.choice([-1.0, 1.0], 4) * rng.uniform(0.1, 3.0, 4)
    y[8:10] = rng.uniform(-0.01, 0.01, 2)
    lo, hi = {0: (0.0, p.alpha), 1: (-p.alpha, 0.0), 2: (p.alpha, 1.2), 3: (-1.2, -p.alpha)}[mode]
    y[2] = rng.uniform(lo + 1e-3, hi - 1e-3)
    return y


def _assert_close_by_unit(got, want, rtol):
    """Agreement relative to the largest component of each unit (N·m rows, then N rows)."""
    got, want = np.asarray(got), np.asarray(want)
    for rows in (slice(0, 4), slice(4, None)):
        scale = np.max(np.abs(want[rows]))
        np.testing.assert_allclose(got[rows], want[rows], rtol=rtol, atol=rtol * scale)


def test_magnetic_generalized_forces_are_the_papers():
    """Generated mag_force of the core's field vector = the printed Q_3m, Q_4m (and 0 elsewhere)."""
    rng = np.random.default_rng(20)
    b = np.empty(3)
    Q = np.empty(7)
    for _ in range(20):
        q = np.zeros(7)
        q[:3] = rng.uniform(-1.3, 1.3, 3)
        q[3] = rng.uniform(-math.pi, math.pi)
        P_m = rng.uniform(0.1, 2.0)
        phi_m, psi_m = rng.uniform(-math.pi / 2, math.pi / 2), rng.uniform(-math.pi, math.pi)
        beta = rng.uniform(-0.3, 0.3)
        core.field_vector(P_m, phi_m, psi_m, beta, PA, b)
        gk.mag_force(q, b, Q)
        Q3m, Q4m = paper_magnetic_forces(q[2], q[3], phi_m, psi_m, P0.k_m * P_m)
        want = np.array([0.0, 0.0, Q3m, Q4m, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(Q, want, rtol=RTOL_PAPER, atol=RTOL_PAPER * P0.k_m * P_m)


def test_printed_magnetic_forces_need_the_platform_field_frame():
    """With lab-fixed coils on a slope the printed Q_3m, Q_4m no longer hold (MODEL-NOTES,
    "Field frame"): the test above compares the frame the paper's expressions are for."""
    space = BigFootParams(field_frame="space").to_array()
    b = np.empty(3)
    Q = np.empty(7)
    phi, psi, phi_m, psi_m, beta = 0.3, 0.2, math.radians(60), math.radians(20), math.radians(5)
    core.field_vector(1.0, phi_m, psi_m, beta, space, b)
    gk.mag_force(np.array([0.0, 0.0, phi, psi, 0.0, 0.0, 0.0]), b, Q)
    Q3m, Q4m = paper_magnetic_forces(phi, psi, phi_m, psi_m, P0.k_m)
    assert abs(Q[2] - Q3m) > 1e-2 * abs(Q3m)


@pytest.mark.parametrize("state", STATES)
def test_contact_generalized_forces_are_the_papers(state):
    """Eᵀ Jᵀ λ = the printed Q_1c … Q_6c (r_x, r_y), and the normal force does no work in the
    paper's coordinates (its hip height is the holonomic constraint)."""
    rng = np.random.default_rng(30 + STATES.index(state))
    mode = STATES.index(state)
    q = np.empty(7)
    for _ in range(10):
        y = _random_contact_state(rng, mode)
        core.fill_q(y, mode, PA, q)
        lam = rng.normal(0.0, 3e-3, 3)  # N, about m g
        E = paper_embedding(state, q[2], q[3])
        Q_code = E.T @ _contact_jacobian(state, q).T @ lam
        Q_paper = paper_constraint_forces(state, q[2], q[3], lam[0], lam[1])
        _assert_close_by_unit(Q_code, Q_paper, RTOL_PAPER)
        normal = E.T @ _contact_jacobian(state, q).T @ np.array([0.0, 0.0, 1.0])
        assert np.max(np.abs(normal[:4])) < 1e-14 * P0.H_B and np.max(np.abs(normal[4:])) == 0.0


@pytest.mark.parametrize("state", ["c", "d"])
def test_printed_shaft_offset_does_not_give_the_printed_forces(state):
    """With the printed r_D = r_A + (a − b) L j2 (no offset on the curved soles) the printed
    Q_3c, Q_4c of states c, d do not follow: MODEL-NOTES' (a + c − b − d) is needed."""
    rng = np.random.default_rng(40)
    mode = STATES.index(state)
    q = np.empty(7)
    y = _random_contact_state(rng, mode)
    core.fill_q(y, mode, PA, q)
    lam = np.array([2e-3, -1e-3, 3e-3])
    E = paper_embedding(state, q[2], q[3], shaft_offset=0.0)
    Q_code = E.T @ _contact_jacobian(state, q).T @ lam
    Q_paper = paper_constraint_forces(state, q[2], q[3], lam[0], lam[1])
    assert np.max(np.abs(Q_code[2:4] - Q_paper[2:4])) > 0.1 * np.max(np.abs(Q_paper[2:4]))


@pytest.mark.parametrize("state", STATES)
def test_core_dynamics_satisfy_the_papers_reduced_equations(state):
    """The core's q̈ and ground force F, in the paper's coordinates, satisfy its printed
    equations of motion: Eᵀ (M q̈ + h) = Q_c(F_x, F_y) + Q_r + Q_f + Q_m, on a slope, with a
    field, Coulomb friction slipping on every coordinate and absolute leg damping (as printed).
    """
    rng = np.random.default_rng(50 + STATES.index(state))
    mode = STATES.index(state)
    assert (P0.friction_model, P0.leg_damping, P0.field_frame) == (
        "coulomb",
        "absolute",
        "platform",
    )
    w = np.empty(core.W_SIZE)
    q = np.empty(7)
    b = np.empty(3)
    F = np.empty(3)
    M = np.empty((7, 7))
    h = np.empty(7)
    for _ in range(10):
        y = _random_contact_state(rng, mode)
        beta = rng.choice([-1.0, 1.0]) * rng.uniform(0.02, 0.15)
        P_m, phi_m, psi_m = rng.uniform(0.1, 1.5), rng.uniform(-1.2, 1.2), rng.uniform(-1.0, 1.0)
        core.field_vector(P_m, phi_m, psi_m, beta, PA, b)
        assert core.contact_force(y, mode, PA, beta, b, w, F)
        qdd = w[core.W_QDD[0] : core.W_QDD[1]].copy()
        qd = w[core.W_QD[0] : core.W_QD[1]].copy()
        core.fill_q(y, mode, PA, q)
        gk.mass_matrix(q, PA, M)
        gk.bias(q, qd, PA, beta, h)
        E = paper_embedding(state, q[2], q[3])
        lhs = E.T @ (M @ qdd + h)
        rhs = paper_constraint_forces(state, q[2], q[3], F[0], F[1])
        rhs[:4] += paper_friction_forces(state, y[4:8])
        Q3m, Q4m = paper_magnetic_forces(q[2], q[3], phi_m, psi_m, P0.k_m * P_m)
        rhs[2] += Q3m
        rhs[3] += Q4m
        _assert_close_by_unit(lhs, rhs, RTOL_PAPER)
