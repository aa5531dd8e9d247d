"""Symbolic derivation of the Big Foot hybrid model (pure sympy).

Everything the simulator evaluates is derived here and turned into numba kernels by
:mod:`bigfoot_gym.derivation.codegen`. The derivation follows the paper's model section
(frames, position vectors, angular velocities, energies, rolling constraints, magnetic
moment, impact map) with the readings of ``docs/model.md``:

* Frames are passive rotations (Ginsberg): platform ``s`` -> ``1`` (yaw ψ about k) ->
  ``2`` (roll φ about **i1**; the paper's text says j1, its matrices need i1) -> ``3``/``4``
  (leg pitch θ1, θ2 about j2, the shaft axis).
* The curved soles of both feet are one sphere of radius ``H_B`` centred on the shaft
  centre D; the inner edge of each foot is the circle where that sphere meets the foot's
  inner face at lateral offset ``L``, of radius ``H = sqrt(H_B**2 - L**2)``.
* The model is written as a floating base in ``q = (θ1, θ2, φ, ψ, X, Y, Z)`` (X, Y, Z: the
  shaft centre D in the platform frame) with one mass matrix for all contact states. Each
  contact state is a set of no-slip constraints on the material contact point; the state's
  independent speeds ``u`` give ``q̇ = B(q) u`` and the equations of motion are the
  projection ``Bᵀ (M q̈ + h − Q) = 0`` (Kane's form of the constrained Lagrange equations,
  valid for the non-holonomic rolling constraints). The paper's reduced equations with
  multipliers r_x, r_y are the same equations written with the stance hip as reference.
* Gravity acts along the space vertical, which in platform coordinates is
  ``K = (−sin β, 0, cos β)``: for β > 0 the walking surface rises toward −i_s, the direction
  the paper's actuation (φ_m = 60°, ψ_m = 20°) drives the robot. The package reports
  positions in a frame turned 180° about k (x = −X, y = −Y), so that forward and uphill are +x.

Contact states (integer codes used everywhere): ``a`` = 0 (leg-A inner edge), ``b`` = 1
(leg-B inner edge), ``c`` = 2 (leg-A curved sole), ``d`` = 3 (leg-B curved sole), ``e`` = 4
(leg-A outer edge), ``f`` = 5 (leg-B outer edge) and ``ds`` = 6 (double support on both inner
edges); the outer edges and ds are not in the paper. The outer edge is the circle where the
sole sphere meets the foot's outer face at lateral offset ``foot_outer``, of radius
``H_o = sqrt(H_B**2 - foot_outer**2)``: the inner edge's geometry with ``L -> foot_outer``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from bigfoot_gym.model.params import PARAM_NAMES

# --------------------------------------------------------------------------------------
# Symbols
# --------------------------------------------------------------------------------------
th1, th2, phi, psi = sp.symbols("th1 th2 phi psi", real=True)
X, Y, Z = sp.symbols("X Y Z", real=True)
dth1, dth2, dphi, dpsi = sp.symbols("dth1 dth2 dphi dpsi", real=True)
dX, dY, dZ = sp.symbols("dX dY dZ", real=True)
beta = sp.Symbol("beta", real=True)
bx, by, bz = sp.symbols("bx by bz", real=True)

ANGLES = (th1, th2, phi, psi)
Q = sp.Matrix([th1, th2, phi, psi, X, Y, Z])
QD = sp.Matrix([dth1, dth2, dphi, dpsi, dX, dY, dZ])
U4 = sp.Matrix([dth1, dth2, dphi, dpsi])

P = {name: sp.Symbol(name, positive=True) for name in PARAM_NAMES}
m_A, m_B, m_C = P["m_A"], P["m_B"], P["m_C"]
L, H_B, L_G, H_G, g = P["L"], P["H_B"], P["L_G"], P["H_G"], P["g"]
L_o = P["foot_outer"]
# The radii of the inner and outer edges are not free parameters (docs/model.md, "Geometry").
H = sp.sqrt(H_B**2 - L**2)
H_o = sp.sqrt(H_B**2 - L_o**2)

STATE_NAMES = ("a", "b", "c", "d", "e", "f")


# --------------------------------------------------------------------------------------
# Frames (columns are the unit vectors of the frame, in platform coordinates)
# --------------------------------------------------------------------------------------
def _rx(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), sp.sin(a)], [0, -sp.sin(a), sp.cos(a)]])


def _ry(a):
    return sp.Matrix([[sp.cos(a), 0, -sp.sin(a)], [0, 1, 0], [sp.sin(a), 0, sp.cos(a)]])


def _rz(a):
    return sp.Matrix([[sp.cos(a), sp.sin(a), 0], [-sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


# Passive rotations: v_child = R v_parent, so the child's unit vectors are the rows of R,
# i.e. the columns of C = R^T expressed in the parent frame.
C1 = _rz(psi).T
C2 = C1 * _rx(phi).T
C3 = C2 * _ry(th1).T
C4 = C2 * _ry(th2).T

k_s = sp.Matrix([0, 0, 1])
i1 = C1[:, 0]
j2, k2 = C2[:, 1], C2[:, 2]
k3, k4 = C3[:, 2], C4[:, 2]
# Space-frame vertical in platform coordinates (see module docstring).
K_space = sp.Matrix([-sp.sin(beta), 0, sp.cos(beta)])
I_space = sp.Matrix([sp.cos(beta), 0, sp.sin(beta)])
J_space = sp.Matrix([0, 1, 0])


# --------------------------------------------------------------------------------------
# Bodies: positions of the centres of mass, angular velocities, inertias
# --------------------------------------------------------------------------------------
r_D = sp.Matrix([X, Y, Z])
r_GA = r_D - L_G * j2 - H_G * k3  # paper eq. (position vectors), leg A
r_GB = r_D + L_G * j2 - H_G * k4  # leg B
r_GC = r_D  # shaft body

# Angular velocities (paper eq. (angular velocities); ω2 there reads φ̇ i, a typo for i1).
w_A = dpsi * k_s + dphi * i1 + dth1 * j2
w_B = dpsi * k_s + dphi * i1 + dth2 * j2
w_C = dpsi * k_s + dphi * i1


def _inertia(prefix: str, frame: sp.Matrix) -> sp.Matrix:
    diag = sp.diag(P[f"{prefix}_xx"], P[f"{prefix}_yy"], P[f"{prefix}_zz"])
    return frame * diag * frame.T


I_A = _inertia("I_A", C3)
I_B = _inertia("I_B", C4)
I_C = _inertia("I_C", C2)

BODIES = (
    (m_A, r_GA, w_A, I_A),
    (m_B, r_GB, w_B, I_B),
    (m_C, r_GC, w_C, I_C),
)
M_TOTAL = m_A + m_B + m_C


def _time_derivative(expr, rates: dict):
    """d/dt of an expression of the coordinates, with q̇ given by ``rates``."""
    terms = [sp.diff(expr, qk) * v for qk, v in rates.items()]
    total = terms[0]
    for t in terms[1:]:
        total = total + t
    return total


FULL_RATES = dict(zip(list(Q), list(QD), strict=True))


def _velocity(r):
    return _time_derivative(r, FULL_RATES)


# --------------------------------------------------------------------------------------
# Contact geometry of the four single-support states
# --------------------------------------------------------------------------------------
# Vector from D to the contact point, and the angular velocity of the body that carries it.
# a: leg-A inner edge, lowest point of the circle of radius H centred at D - L j2.
# c: leg-A curved sole, lowest point of the sphere of radius H_B centred at D.
# e: leg-A outer edge, lowest point of the circle of radius H_o centred at D - L_o j2.
CONTACT = {
    "a": (-L * j2 - H * k2, w_A),
    "b": (L * j2 - H * k2, w_B),
    "c": (-H_B * k_s, w_A),
    "d": (-H_B * k_s, w_B),
    "e": (-L_o * j2 - H_o * k2, w_A),
    "f": (L_o * j2 - H_o * k2, w_B),
}
# Height of D above the walking surface in each state (the k-component of the rolling
# constraint, integrated; the paper's Z formulas are the hip heights Z_D -/+ L sin φ).
HEIGHT = {
    "a": L * sp.sin(phi) + H * sp.cos(phi),
    "b": -L * sp.sin(phi) + H * sp.cos(phi),
    "c": H_B,
    "d": H_B,
    "e": L_o * sp.sin(phi) + H_o * sp.cos(phi),
    "f": -L_o * sp.sin(phi) + H_o * sp.cos(phi),
}
# Which leg carries the stance foot (0 = A, 1 = B).
STANCE_LEG = {"a": 0, "b": 1, "c": 0, "d": 1, "e": 0, "f": 1}
# The outer edges, and the side on which their foot's inboard lies (+j2 for A, −j2 for B).
OUTER_EDGES = {"e": 1, "f": -1}


@dataclass
class Derivation:
    """All symbolic objects that the code generator and the tests need."""

    mass_matrix: sp.Matrix
    bias: sp.Matrix
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr
    com: sp.Matrix
    com_jacobian: sp.Matrix
    com_bias: sp.Matrix
    mag_force: sp.Matrix
    field_space_to_platform: sp.Matrix
    stance_map: dict = field(default_factory=dict)
    stance_bias: dict = field(default_factory=dict)
    contact_offset: dict = field(default_factory=dict)
    contact_jacobian: dict = field(default_factory=dict)
    contact_jdot: dict = field(default_factory=dict)
    height: dict = field(default_factory=dict)
    tip_margin: dict = field(default_factory=dict)
    ds_map: sp.Matrix | None = None
    ds_bias: sp.Matrix | None = None
    ds_jacobian: sp.Matrix | None = None


def _stance_map(state: str) -> sp.Matrix:
    """V(q) with v_D = V u, from the no-slip condition v_D + ω × r_DC = 0.

    These are the paper's rolling constraints a-d, written for the shaft centre instead of
    the stance hip.
    """
    r, w = CONTACT[state]
    v_D = r.cross(w)  # = -ω × r
    return v_D.jacobian(U4)


def _contact_jacobian(state: str) -> sp.Matrix:
    """Jacobian (3x7) of the material velocity of the contact point, v_D + ω × r_DC."""
    r, w = CONTACT[state]
    v = sp.Matrix([dX, dY, dZ]) + w.cross(r)
    return v.jacobian(QD)


def _double_support_map() -> tuple[sp.Matrix, sp.Matrix]:
    """Independent speeds (θ̇1, θ̇2) of double support on both inner edges at φ = 0.

    The two no-slip conditions give six equations of rank five; solving them for
    (v_D, φ̇, ψ̇) gives the differential-drive kinematics ψ̇ = H (θ̇1 − θ̇2) / (2 L).
    Returns the map B (7x2) and the 5x7 Jacobian of independent constraint rows
    (contact A: all three; contact B: along i1 and k).
    """
    eqs = []
    for state in ("a", "b"):
        r, w = CONTACT[state]
        v = sp.Matrix([dX, dY, dZ]) + w.cross(r)
        eqs.extend(list(v.subs(phi, 0)))
    sol = sp.solve(eqs, [dX, dY, dZ, dphi, dpsi], dict=True)
    if len(sol) != 1:
        raise RuntimeError("double-support constraints have no unique solution")
    sol = sol[0]
    qd_ds = sp.Matrix([dth1, dth2, sol[dphi], sol[dpsi], sol[dX], sol[dY], sol[dZ]])
    B = sp.simplify(qd_ds.jacobian(sp.Matrix([dth1, dth2])))
    Ja = _contact_jacobian("a").subs(phi, 0)
    Jb = _contact_jacobian("b").subs(phi, 0)
    i1_0 = i1.subs(phi, 0)
    J = sp.Matrix.vstack(Ja, i1_0.T * Jb, k_s.T * Jb)
    return B, J


def _tip_margin(com: sp.Matrix, state: str, side: int) -> sp.Expr:
    """How far (m) the centre of mass lies inboard of the outer edge of ``state`` (e or f).

    The robot pivots on the edge's lowest point C; the tipping axis is the edge's tangent
    there, t = j2 × k (in the platform plane), and n = K × t is its horizontal normal (K the
    space vertical), which points along +j2's horizontal part. The margin
    side·(r_G − r_C)·n/|n| is positive while gravity rolls the robot back off the edge and
    falls through 0 when the centre of mass passes over the edge.
    """
    t = j2.cross(k_s)
    n = K_space.cross(t)
    lever = ((com - r_D) - CONTACT[state][0]).subs({X: 0, Y: 0, Z: 0})  # X, Y, Z cancel
    return side * (lever.T * n)[0] / sp.sqrt((n.T * n)[0])


def derive() -> Derivation:
    """Derive every expression of the model. Takes a few seconds."""
    # Kinetic and potential energy (paper: T_t + T_r, V).
    T = sp.S.Zero
    V = sp.S.Zero
    for m, r, w, inertia in BODIES:
        v = _velocity(r)
        T += m * (v.T * v)[0] / 2 + (w.T * inertia * w)[0] / 2
        V += m * g * (K_space.T * r)[0]
    # Mass matrix and the velocity-product + gravity terms of Lagrange's equations:
    #   d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q = M q̈ + h.
    # h is built from the bodies (Kane's form, identical to Lagrange's for these holonomic
    # coordinates) because it stays far smaller than differentiating M entry by entry.
    M = sp.hessian(T, list(QD))
    h = sp.zeros(7, 1)
    for m, r, w, inertia in BODIES:
        Jv = _velocity(r).jacobian(QD)
        Jw = w.jacobian(QD)
        a_bias = _time_derivative(Jv * QD, FULL_RATES)
        w_bias = _time_derivative(Jw * QD, FULL_RATES)
        h += Jv.T * (m * a_bias) + Jw.T * (inertia * w_bias + w.cross(inertia * w))
    h += sp.Matrix([sp.diff(V, qk) for qk in Q])

    com = sum((m * r for m, r, _, _ in BODIES), sp.zeros(3, 1)) / M_TOTAL
    com_j = _velocity(com).jacobian(QD)
    com_b = _time_derivative(com_j * QD, FULL_RATES)

    # Magnetic moment τ = (k_m j2) × (p_m j_m) (paper eq. MagneticMoment) with the field
    # b = k_m P_m j_m given in platform coordinates; Q = J_ωCᵀ τ (paper's Q3m, Q4m).
    b = sp.Matrix([bx, by, bz])
    tau = j2.cross(b)
    mag = w_C.jacobian(QD).T * tau
    # Space-frame (lab-fixed) field components -> platform components.
    space_to_platform = sp.Matrix.hstack(I_space, J_space, K_space)

    d = Derivation(
        mass_matrix=M,
        bias=h,
        kinetic_energy=T,
        potential_energy=V,
        com=com,
        com_jacobian=com_j,
        com_bias=com_b,
        mag_force=mag,
        field_space_to_platform=space_to_platform,
    )
    rates4 = dict(zip(ANGLES, list(U4), strict=True))
    for s in STATE_NAMES:
        Vs = _stance_map(s)
        d.stance_map[s] = Vs
        d.stance_bias[s] = _time_derivative(Vs * U4, rates4)
        d.contact_offset[s] = CONTACT[s][0]
        d.contact_jacobian[s] = _contact_jacobian(s)
        # J̇ q̇ of the contact point (for the KKT form of the reference implementation).
        d.contact_jdot[s] = _time_derivative(d.contact_jacobian[s] * QD, FULL_RATES)
        d.height[s] = HEIGHT[s]
    for s, side in OUTER_EDGES.items():
        d.tip_margin[s] = _tip_margin(com, s, side)
    B_ds, J_ds = _double_support_map()
    d.ds_map = B_ds
    u_ds = sp.Matrix([dth1, dth2])
    qd_ds = B_ds * u_ds
    rates_ds = {th1: dth1, th2: dth2, psi: qd_ds[3]}
    d.ds_bias = _time_derivative(qd_ds, rates_ds)
    d.ds_jacobian = J_ds
    return d
