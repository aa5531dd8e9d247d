"""The feet's outer edges (contact states e, f) in the reference backend alone.

Beyond the roll φ_o = asin(foot_outer / H_B) a foot stands on its outer edge, the circle of
radius H_o = sqrt(H_B² − foot_outer²) where the sole sphere meets the foot's outer face. The
reference (`bigfoot_gym.sim.reference`) computes that contact itself (`edge_offset`,
`edge_jacobian`, `edge_jdot`, `edge_height`) and the tipping margin (`ReferenceModel.
tip_margin`). Here, without the compiled core: the contact point is the lowest point of the
circle and rolls without slip (against a construction of the circle from rotation matrices,
and the derivation's expressions); energy is conserved through the edge switches c -> e -> c
with the friction and the field off; at rest on the edge the robot rolls back inside its
tipping angle and falls beyond it (guard `core.G_TIP`, zero at `params.tipping_angle`); an edge
episode is mirror symmetric; where the outer face reaches the platform first (H_o < h) it falls
at φ = π/2; a flight lands on the outer edge beyond φ_o; the starts, the landing states and the
guard slots follow the regions a, c, e (b, d, f).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import ReferenceModel, make_robot, slot_index
from tests.test_flight import mirror

#: a small foot whose outer edge is in reach: φ_o ≈ 31.7°, tipping angle ≈ 50.6° (< π/2)
P_SMALL = BigFootParams(foot_outer=4.2e-3)
#: the same with the rolling friction and the leg damping off
FREE = dataclasses.replace(P_SMALL, c_r1=0.0, c_r2=0.0, c_f1=0.0)
#: the default foot (foot_outer = H_B sin 1.3): H_o < h, the outer face lies flat first
P_WIDE = dataclasses.replace(BigFootParams(), c_r1=0.0, c_r2=0.0, c_f1=0.0)
E, F = core.MODE_E, core.MODE_F
TIGHT = {"rtol": 1e-11, "atol": 1e-13}
TERMINAL = {"fall", "flight_timeout", "non_finite", "step_underflow", "too_many_steps"}
TERMINAL |= {"too_many_events"}
#: the A <-> B mirror image of each contact state (a <-> b, c <-> d, e <-> f, their slides)
MIRROR_MODE = {
    core.MODE_A: core.MODE_B,
    core.MODE_B: core.MODE_A,
    core.MODE_C: core.MODE_D,
    core.MODE_D: core.MODE_C,
    core.MODE_E: core.MODE_F,
    core.MODE_F: core.MODE_E,
    core.MODE_DS: core.MODE_DS,
    core.MODE_FLIGHT: core.MODE_FLIGHT,
    core.MODE_SA: core.MODE_SB,
    core.MODE_SB: core.MODE_SA,
    core.MODE_SC: core.MODE_SD,
    core.MODE_SD: core.MODE_SC,
    core.MODE_SE: core.MODE_SF,
    core.MODE_SF: core.MODE_SE,
}


def _state(phi, rates=(0.0, 0.0, 0.0, 0.0), th=(0.0, 0.0), psi=0.0):
    """A rolling state (14): pitches ``th``, roll φ, yaw ψ and the four rates."""
    y = np.zeros(core.N_Y)
    y[0:2] = th
    y[2] = phi
    y[3] = psi
    y[4:8] = rates
    return y


def _random_edge_state(rng, mode, p):
    """A rolling state on the outer edge ``mode`` (φ beyond ±φ_o), random angles and rates."""
    y = np.zeros(core.N_Y)
    y[0:2] = rng.uniform(-1.0, 1.0, 2)
    phi = rng.uniform(p.edge_angle + 0.01, 0.5 * math.pi - 0.01)
    y[2] = phi if mode == E else -phi
    y[3] = rng.uniform(-math.pi, math.pi)
    y[4:8] = rng.normal(0.0, 3.0, 4)
    y[8:10] = rng.uniform(-0.01, 0.01, 2)
    return y


def _episode(p, y, mode, t_end, field=(0.0, 0.0, 0.0), slope=0.0, until=None, **opts):
    """Advance a reference robot from (y, mode), stopping at every edge switch and flight event.

    Returns the events [(t, name, mode after, y after)] (a terminal one last, or "time" at
    t_end) and the records (t, y, mode). ``until`` (event name, mode): stop after the first
    such event.
    """
    robot = make_robot(p, slope, y, mode, record=True, **{**TIGHT, **opts})
    robot.mask |= core.STOP_EDGE | core.STOP_FLIGHT
    events = []
    while True:
        ev = robot.advance(t_end, *field)
        events.append((robot.t, ev, robot.mode, robot.y.copy()))
        if ev == "time" or ev in TERMINAL or (ev, robot.mode) == until:
            break
    return events, robot.take_records(), robot


def _frames(q):
    """The shaft frame and the legs' frames (columns in the platform frame) by rotations.

    Yaw ψ about k, roll φ about the new x axis, then each leg's pitch about the shaft axis.
    """
    shaft = Rotation.from_euler("ZX", [q[3], q[2]]).as_matrix()
    leg_a = Rotation.from_euler("ZXY", [q[3], q[2], q[0]]).as_matrix()
    leg_b = Rotation.from_euler("ZXY", [q[3], q[2], q[1]]).as_matrix()
    return shaft, leg_a, leg_b


def _lowest_point_of_circle(centre, u, v, radius):
    """The lowest point of the circle centre + radius (cos s u + sin s v), and its s.

    The circle is sampled on 3600 angles; the minimum's neighbourhood is refined by the root of
    dz/ds = radius (−sin s u_z + cos s v_z).
    """
    s = np.linspace(0.0, 2.0 * math.pi, 3600, endpoint=False)
    z = centre[2] + radius * (np.cos(s) * u[2] + np.sin(s) * v[2])
    k = int(np.argmin(z))
    ds = 2.0 * math.pi / 3600

    def slope(t):
        return -math.sin(t) * u[2] + math.cos(t) * v[2]

    s_min = brentq(slope, s[k] - ds, s[k] + ds, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return centre + radius * (math.cos(s_min) * u + math.sin(s_min) * v), s_min


# ----------------------------------------------------------------------------- 1. the contact
@pytest.mark.parametrize("mode", [E, F], ids=["e", "f"])
def test_the_outer_edge_contact_is_the_lowest_point_of_its_circle_and_rolls_without_slip(mode):
    """The contact point of e (f) is the lowest point of the outer edge's circle, built here
    from rotation matrices (radius H_o about D ∓ foot_outer j2, in the plane normal to j2),
    at height 0; the material point of the stance leg there has zero velocity in the rolling
    motion, the leg's points beside it on the circle do not."""
    p = P_SMALL
    model = ReferenceModel(p, 0.1)
    rng = np.random.default_rng(11 + mode)
    side = -1.0 if mode == E else 1.0
    for _ in range(10):
        y = _random_edge_state(rng, mode, p)
        q = np.array(model.coordinates(y, mode))
        qd = model.velocities(y, mode, q.tolist())
        shaft, leg_a, leg_b = _frames(q)
        u, j2, v = shaft[:, 0], shaft[:, 1], shaft[:, 2]
        D = q[4:7]
        centre = D + side * p.foot_outer * j2
        low, s_low = _lowest_point_of_circle(centre, u, v, p.H_o)
        assert abs(low[2]) <= 1e-12 * p.H_B  # it touches the ground
        np.testing.assert_allclose(
            D + model.contact_offset(mode, q.tolist()), low, rtol=0.0, atol=1e-12 * p.H_B
        )
        # the stance leg's material point at the contact: zero velocity along the motion
        leg = leg_a if mode == E else leg_b
        h = 1e-6
        scale = np.abs(qd[4:7]).max()
        assert scale > 1e-3  # the robot moves

        def material_velocity(point, leg=leg, q=q, qd=qd):
            rho = leg.T @ (point - q[4:7])  # fixed in the leg

            def at(qq):
                return qq[4:7] + _frames(qq)[1 if mode == E else 2] @ rho

            return (at(q + h * qd) - at(q - h * qd)) / (2.0 * h)

        assert np.abs(material_velocity(low)).max() <= 1e-9 * scale
        beside = centre + p.H_o * (math.cos(s_low + 0.3) * u + math.sin(s_low + 0.3) * v)
        assert np.abs(material_velocity(beside)).max() > 1e-3 * scale


@pytest.mark.parametrize("mode", [E, F], ids=["e", "f"])
def test_the_outer_edge_kinematics_are_the_derivations(mode):
    """The reference's own Jacobian, J̇ q̇ and height of e, f are the derivation's (the
    generated expressions), and J̇ q̇ is the rate of J along q̇ (a central difference)."""
    p = P_SMALL
    pa = p.to_array()
    model = ReferenceModel(p)
    name = core.MODE_NAMES[mode]
    rng = np.random.default_rng(21 + mode)
    for _ in range(10):
        y = _random_edge_state(rng, mode, p)
        q = model.coordinates(y, mode)
        qd = model.velocities(y, mode, q)
        J = model.contact_jacobian(mode, q)
        jd = model.contact_jdot(mode, q, qd)
        J_gen, jd_gen = np.empty((3, 7)), np.empty(3)
        getattr(gk, f"contact_jacobian_{name}").py_func(q, pa, J_gen)
        getattr(gk, f"contact_jdot_{name}").py_func(q, qd.tolist(), pa, jd_gen)
        np.testing.assert_allclose(J, J_gen, rtol=0.0, atol=1e-15)
        np.testing.assert_allclose(jd, jd_gen, rtol=0.0, atol=1e-13 * np.abs(jd_gen).max())
        assert model.height(mode, q) == pytest.approx(
            getattr(gk, f"height_{name}").py_func(q, pa), rel=1e-15
        )
        h = 1e-6
        qa = np.asarray(q)
        dJ = (
            model.contact_jacobian(mode, (qa + h * qd).tolist())
            - model.contact_jacobian(mode, (qa - h * qd).tolist())
        ) / (2.0 * h)
        np.testing.assert_allclose(jd, dJ @ qd, rtol=0.0, atol=1e-7 * np.abs(jd).max())
        # the rolling velocities keep the contact point at rest
        assert np.abs(J @ qd).max() <= 1e-15


# ----------------------------------------------------------------------------- 2. energy
def test_energy_is_conserved_through_the_edge_switches_sole_edge_sole():
    """Friction, damping and field off: from the sole of A (c) a roll rate carries the robot
    onto its outer edge (e) and back onto the sole and the inner edge (a); no impact on the
    way, the switches at exactly φ_o, and the energy constant to 1e-8."""
    y0 = _state(0.45, rates=(1.0, -2.0, 9.0, 0.5))
    events, (T, Y, M), _ = _episode(FREE, y0, core.MODE_C, 0.2, until=("edge_switch", core.MODE_A))
    assert [(e[1], e[2]) for e in events] == [
        ("edge_switch", E),
        ("edge_switch", core.MODE_C),
        ("edge_switch", core.MODE_A),
    ]
    assert events[1][0] - events[0][0] > 5e-3  # a while on the outer edge
    for _, _, mode, y in events[:2]:
        assert y[core.I_PHI] == FREE.edge_angle
    model = ReferenceModel(FREE)
    on_edge = M == E
    assert on_edge.sum() >= 3 and Y[on_edge, 2].max() > FREE.edge_angle + 0.01
    En = np.array([model.energy(y, int(m)) for y, m in zip(Y, M, strict=True)])
    assert np.ptp(En) <= 1e-8 * np.abs(En).max()


def test_rolling_friction_on_the_outer_edge_acts_on_the_stance_leg_and_loses_energy():
    """The counterpart of the test above: with the rolling friction on (c_r1 on θ1, c_r2 on φ
    and ψ, as on a and c) the same run loses energy on the edge."""
    assert [slot_index(E, k) for k in range(3)] == [0, 2, 3]
    assert [slot_index(F, k) for k in range(3)] == [1, 2, 3]
    p = dataclasses.replace(FREE, c_r1=P_SMALL.c_r1, c_r2=P_SMALL.c_r2)
    y0 = _state(0.45, rates=(1.0, -2.0, 12.0, 0.5))
    events, (T, Y, M), _ = _episode(p, y0, core.MODE_C, 0.05, until=("edge_switch", core.MODE_C))
    assert events[0][1:3] == ("edge_switch", E)
    model = ReferenceModel(p)
    En = np.array([model.energy(y, int(m)) for y, m in zip(Y, M, strict=True)])
    on_edge = np.flatnonzero(M == E)
    assert En[on_edge[-1]] < En[on_edge[0]] - 1e-4 * abs(En[on_edge[0]])
    y_e = _state(0.7, rates=(1.5, -2.0, 3.0, 0.7), th=(0.2, -0.1))
    for friction in ("tanh", "coulomb"):
        m = ReferenceModel(dataclasses.replace(p, friction_model=friction))
        for mode, y, stance, swing in ((E, y_e, 0, 1), (F, mirror(y_e), 1, 0)):
            q = m.coordinates(y, mode)
            qd = m.velocities(y, mode, q)
            Q = m.generalized_forces(mode, q, qd, m._law(y, mode, None))
            dQ = Q - ReferenceModel(FREE).generalized_forces(mode, q, qd, None)
            # the stance leg's pitch, not the other's; the roll and the yaw
            assert dQ[stance] * y[4 + stance] < 0.0 and dQ[swing] == 0.0
            assert dQ[2] * y[6] < 0.0 and dQ[3] * y[7] < 0.0


# ----------------------------------------------------------------------------- 3. tipping
def test_the_tipping_margin_is_zero_at_the_static_tipping_angle():
    """At rest with the legs vertical on flat ground the margin of e vanishes at
    `tipping_angle("A")` (f at −`tipping_angle("B")`), positive inside it, negative beyond;
    the guard slot G_TIP is +1 off the outer edges and follows the slide on one."""
    p = P_SMALL
    model = ReferenceModel(p)
    tip = p.tipping_angle("A")
    assert tip < 0.5 * math.pi and tip > p.edge_angle
    for mode, sign, foot in ((E, 1.0, "A"), (F, -1.0, "B")):
        phi = sign * p.tipping_angle(foot)
        assert abs(model.guard(_state(phi), mode, core.G_TIP)) <= 1e-12 * p.H_B
        assert model.guard(_state(phi - sign * 0.02), mode, core.G_TIP) > 1e-6
        assert model.guard(_state(phi + sign * 0.02), mode, core.G_TIP) < -1e-6
        slide = core.MODE_SA + mode
        y = _state(phi + sign * 0.02, th=(0.3, -0.2), psi=0.4)
        assert model.guard(y, slide, core.G_TIP) == model.tip_margin(y, mode)
    for mode in (core.MODE_A, core.MODE_C, core.MODE_SC, core.MODE_DS, core.MODE_FLIGHT):
        assert model.guard(_state(0.5 if mode != core.MODE_DS else 0.0), mode, core.G_TIP) == 1.0


def test_at_rest_on_the_outer_edge_it_rolls_back_inside_and_tips_over_beyond():
    """At rest on the outer edge (θ = 0, β = 0), 0.02 rad inside the tipping angle it rolls
    back onto the sole (c); 0.02 rad beyond it falls at once, by the tipping margin; rolled
    outward from inside, it falls where the margin crosses zero."""
    tip = FREE.tipping_angle("A")
    events, _, _ = _episode(FREE, _state(tip - 0.02), E, 0.2)
    assert (events[0][1], events[0][2]) == ("edge_switch", core.MODE_C)
    model = ReferenceModel(FREE)
    for phi, dphi, t_fall in ((tip + 0.02, 0.0, 0.0), (tip - 0.03, 1.5, None)):
        events, (T, Y, M), robot = _episode(FREE, _state(phi, rates=(0.0, 0.0, dphi, 0.0)), E, 0.2)
        assert [e[1] for e in events] == ["fall"] and robot.mode == E
        g = model.guards(robot.y, E)
        assert g[core.G_TIP] <= 0.0
        assert min(g[1], g[2], g[3]) > 0.0  # not on its side, nor the pitch, nor lifted
        if t_fall is not None:
            assert robot.t == t_fall
        else:
            assert robot.t > 1e-3 and abs(g[core.G_TIP]) <= 1e-12 * FREE.H_B
            assert np.all([model.tip_margin(y, E) > 0.0 for y in Y[:-1]])


def test_an_outer_edge_contact_that_needs_more_than_mu_slides_on_the_edge():
    """At rest on the outer edge with μ half the |F_t| / N its rolling contact needs: it slides
    at once (slide_e), rolls back and switches onto the sole still sliding (slide_c) at φ_o
    exactly, the energy never rising (field and damping off); rolled outward instead, the
    slide sticks onto e and the robot tips over the edge (the margin G_TIP at 0)."""
    tip = FREE.tipping_angle("A")
    model = ReferenceModel(FREE)
    y0 = _state(tip - 0.1)
    F0 = model.contact_force(y0, E)
    p = dataclasses.replace(FREE, mu=0.5 * math.hypot(F0[0], F0[1]) / F0[2])
    events, (T, Y, M), _ = _episode(p, y0, E, 0.05)
    assert [(e[1], e[2]) for e in events[:2]] == [
        ("slide", core.MODE_SE),
        ("edge_switch", core.MODE_SC),
    ]
    assert events[0][0] == 0.0 and events[1][3][core.I_PHI] == FREE.edge_angle
    m = ReferenceModel(p)
    En = np.array([m.energy(y, int(k)) for y, k in zip(Y, M, strict=True)])
    assert np.all(np.diff(En) <= 1e-12 * np.abs(En).max()) and En[-1] < En[0]
    sliding = np.flatnonzero(M == core.MODE_SE)
    assert sliding.size >= 3
    for y in Y[sliding]:
        assert m.guard(y, core.MODE_SE, core.G_TIP) == m.tip_margin(y, E) > 0.0
    y1 = _state(tip - 0.03, rates=(0.0, 0.0, 1.5, 0.0))
    F1 = model.contact_force(y1, E)
    p = dataclasses.replace(FREE, mu=0.5 * math.hypot(F1[0], F1[1]) / F1[2])
    events, _, robot = _episode(p, y1, E, 0.1)
    assert [(e[1], e[2]) for e in events] == [
        ("slide", core.MODE_SE),
        ("stick", E),
        ("fall", E),
    ]
    assert abs(m.guard(robot.y, E, core.G_TIP)) <= 1e-12 * FREE.H_B


# ----------------------------------------------------------------------------- 4. mirror
def test_an_edge_episode_is_mirror_symmetric():
    """A <-> B: the mirrored start under the mirrored field (φ_m, ψ_m -> −φ_m, −ψ_m) goes
    through the same edge switches d -> f -> d as c -> e -> c, at the same times, in the mirror
    image states (the default rolling friction on)."""
    p = P_SMALL
    y0 = _state(0.45, rates=(1.0, -2.0, 12.0, 0.5), th=(0.1, -0.2), psi=0.3)
    field = (1.0, 0.4, 0.3)
    a_ev, (Ta, Ya, Ma), _ = _episode(p, y0, core.MODE_C, 0.08, field=field)
    b_ev, (Tb, Yb, Mb), _ = _episode(
        p, mirror(y0), core.MODE_D, 0.08, field=(field[0], -field[1], -field[2])
    )
    names = [(e[1], e[2]) for e in a_ev]
    assert ("edge_switch", E) in names and ("edge_switch", core.MODE_C) in names
    assert [(n, MIRROR_MODE[m]) for n, m in names] == [(e[1], e[2]) for e in b_ev]
    np.testing.assert_allclose([e[0] for e in a_ev], [e[0] for e in b_ev], rtol=0.0, atol=1e-9)
    scale = np.abs(np.array([e[3] for e in b_ev])).max(axis=0) + 1e-12
    for ea, eb in zip(a_ev, b_ev, strict=True):
        assert (np.abs(mirror(ea[3]) - eb[3]) / scale).max() <= 1e-6

    def visits(M):  # the contact states in their order
        m = M.tolist()
        return [x for i, x in enumerate(m) if i == 0 or x != m[i - 1]]

    assert [MIRROR_MODE[m] for m in visits(Ma)] == visits(Mb)


# ----------------------------------------------------------------------------- 5. on its side
def test_where_the_outer_face_lies_flat_first_the_fall_is_at_half_pi():
    """The default foot (H_o < h below D): the centre of mass stays inboard of the outer edge
    up to φ = π/2 (tipping angle π/2), so a robot rolled hard over its outer edge falls on its
    side, at φ = π/2 (guard 1, π/2 − φ), the tipping margin positive all the way there (it
    is 0 only within 1e-12 of π/2, where its axis' normal n = K × t vanishes); too slow a
    roll comes back onto the sole."""
    p = P_WIDE
    h = p.H_G * (p.m_A + p.m_B) / p.m_total
    assert p.H_o < h and p.tipping_angle("A") == 0.5 * math.pi
    model = ReferenceModel(p)
    for phi in np.linspace(p.edge_angle, 0.5 * math.pi - 1e-6, 20):
        assert model.tip_margin(_state(phi), E) > 1e-4
    for dphi in (15.0, 20.0):
        y0 = _state(p.edge_angle + 0.05, rates=(0.0, 0.0, dphi, 0.0))
        events, (T, Y, M), robot = _episode(p, y0, E, 0.05)
        assert [e[1] for e in events] == ["fall"] and robot.mode == E and robot.t > 5e-3
        assert robot.y[core.I_PHI] == pytest.approx(0.5 * math.pi, abs=1e-9)
        assert model.normal_force(robot.y, E) > 0.0  # on the ground to the end
        assert np.all([model.tip_margin(y, E) > 1e-4 for y in Y[:-1]])
    events, _, _ = _episode(p, _state(p.edge_angle + 0.05, rates=(0.0, 0.0, 5.0, 0.0)), E, 0.05)
    assert (events[0][1], events[0][2]) == ("edge_switch", core.MODE_C)
    # in flight the roll falls at |φ| = π/2 too
    y = _state(-1.2)
    assert model.guard(y, core.MODE_FLIGHT, 4) == pytest.approx(0.5 * math.pi - 1.2, rel=1e-15)


# ----------------------------------------------------------------------------- 6. landing
def test_a_flight_beyond_the_outer_edge_angle_lands_on_the_outer_edge():
    """Dropped 1 mm with φ = ±(φ_o + 0.1) the robot touches down on the outer edge (e, f),
    with its gap at zero; the landing states follow the regions a, c, e (b, d, f) and the gap
    is continuous across α and φ_o."""
    p = P_SMALL
    model = ReferenceModel(p)
    for sign, foot, mode in ((1.0, 0, E), (-1.0, 1, F)):
        y = _state(sign * (p.edge_angle + 0.1))
        q = model.coordinates(y, mode)
        y[core.I_Z] = q[6] + 1e-3
        assert model.landing(y, foot) == mode
        assert model.gap(y, foot) == pytest.approx(1e-3, rel=1e-12)
        events, (T, Y, M), robot = _episode(p, y, core.MODE_FLIGHT, 0.05)
        assert (events[0][1], events[0][2]) == ("touchdown", mode)
        assert events[0][0] == pytest.approx(math.sqrt(2e-3 / p.g), rel=1e-3)
        air = np.flatnonzero(M == core.MODE_FLIGHT)
        # it touches down where the gap reaches −TOUCH_TOL
        assert model.gap(Y[air[-1]], foot) == pytest.approx(-core.TOUCH_TOL, abs=1e-15)
    cases = [
        (p.alpha - 1e-9, core.MODE_A, core.MODE_B),
        (p.alpha + 1e-9, core.MODE_C, core.MODE_B),
        (p.edge_angle - 1e-9, core.MODE_C, core.MODE_B),
        (p.edge_angle + 1e-9, E, core.MODE_B),
    ]
    for phi, landing_a, landing_b in cases:
        assert model.landing(_state(phi), 0) == landing_a
        assert model.landing(_state(phi), 1) == landing_b
        assert model.landing(_state(-phi), 1) == MIRROR_MODE[landing_a]
    for edge in (p.alpha, p.edge_angle):
        for sign, foot in ((1.0, 0), (-1.0, 1)):
            lo, hi = _state(sign * (edge - 1e-9)), _state(sign * (edge + 1e-9))
            assert abs(model.gap(lo, foot) - model.gap(hi, foot)) <= 1e-11 * p.H_B


def test_a_start_beyond_the_outer_edge_angle_is_on_the_outer_edge():
    """The start rule of the reference (`ReferenceModel.start_mode`, and ``mode=None`` of
    `make_robot`): e beyond φ_o, c up to it, a inside α; b, d, f mirrored; ds at φ = φ̇ = 0."""
    p = P_SMALL
    model = ReferenceModel(p)
    cases = [
        (p.edge_angle + 1e-9, E),
        (p.edge_angle, core.MODE_C),
        (p.alpha, core.MODE_C),
        (p.alpha - 1e-9, core.MODE_A),
    ]
    for phi, mode in cases:
        assert model.start_mode(_state(phi)) == mode
        assert model.start_mode(_state(-phi)) == MIRROR_MODE[mode]
    assert model.start_mode(_state(0.0)) == core.MODE_DS
    assert model.start_mode(_state(0.0, rates=(0.0, 0.0, 1.0, 0.0))) == core.MODE_A
    assert model.start_mode(_state(0.0, rates=(0.0, 0.0, -1.0, 0.0))) == core.MODE_B
    robot = make_robot(p, 0.0, _state(-(p.edge_angle + 0.05))[: core.N_YC], None)
    assert robot.mode == F
