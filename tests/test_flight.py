"""Flight and unloaded sliding: invariants that hold whatever backend computes them.

The free floating base (`bigfoot_gym.sim.free`) conserves energy with the field and the
damping off, its centre of mass follows the parabola of gravity, the momenta of its cyclic
coordinates are constant; a touchdown loses kinetic energy; a sliding foot is frictionless
(no tangential ground force, energy conserved) and presses exactly when flight would sink;
a hop and its landing are mirror symmetric. The checks compute the invariants from the
generated kernels (M, the centre of mass, the heights), not from the integrator.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.actuation import PiecewiseConstant
from bigfoot_gym.sim import core
from bigfoot_gym.sim.stepper import Stepper
from tests.test_physics import MIRROR_MODE

P0 = BigFootParams()
MASS = P0.m_A + P0.m_B + P0.m_C
MG = MASS * P0.g
#: field off and no dissipation (the rolling friction does not act off the ground anyway)
FREE = replace(P0, c_f1=0.0, c_r1=0.0, c_r2=0.0)
TIGHT = {"rtol": 1e-11, "atol": 1e-13, "hmax": 1e-4}


def mirror(y):
    """A <-> B mirror image of an internal state (reflection y -> -y of the platform frame)."""
    y = np.asarray(y, dtype=float)
    m = y.copy()
    m[[0, 1]] = y[[1, 0]]
    m[[4, 5]] = y[[5, 4]]
    m[[2, 3, 6, 7]] = -y[[2, 3, 6, 7]]
    m[core.I_Y] = -y[core.I_Y]
    m[core.I_DY] = -y[core.I_DY]
    return m


def q_qd(y, mode, p):
    """q and q̇ (7 each) of a flight or sliding state, from the kinematics kernels."""
    q, qd = np.empty(7), np.empty(7)
    u, B, Vs = np.empty(7), np.empty((7, 4)), np.empty((7, 4))
    core.fill_rates(y, mode, p, q, qd, u, B, Vs)
    return q, qd


def momenta(y, mode, p):
    """The generalized momenta M q̇ (7,)."""
    q, qd = q_qd(y, mode, p)
    M = np.empty((7, 7))
    gk.mass_matrix(q, p, M)
    return M @ qd


def com(y, mode, p):
    """Centre of mass (3,) in the platform frame (m)."""
    q, _ = q_qd(y, mode, p)
    G = np.empty(3)
    gk.com_position(q, p, G)
    return G


def flight_state(rng, height=0.02):
    """A flight state well above the ground: random angles and rates, base velocity."""
    y = np.zeros(core.N_Y)
    y[0:4] = rng.uniform(-0.3, 0.3, 4)
    y[4:8] = rng.uniform(-5.0, 5.0, 4)
    y[core.I_X], y[core.I_Y] = rng.uniform(-0.01, 0.01, 2)
    y[core.I_Z] = height
    y[core.I_DX], y[core.I_DY] = rng.uniform(-0.02, 0.02, 2)
    y[core.I_DZ] = rng.uniform(0.0, 0.05)
    return y


def run(params, y, mode, t_end, slope=0.0, field=(0.0, 0.0, 0.0), **opts):
    """Advance a Stepper from (y, mode) to t_end, stopping on nothing but the end."""
    st = Stepper(params, slope, **opts)
    st.set_state(y, mode)
    ev = st.advance(t_end, *field)
    return st, ev


# ----------------------------------------------------------------------------- geometry
@pytest.mark.parametrize("geometry", range(4))
def test_the_normal_row_is_the_gap_gradient(geometry):
    """J_n q̇ = d/dt (Z − Z_s(q)) for any q̇, and J̇_n q̇ is the time derivative of J_n q̇.

    The contact Jacobian's vertical row is the material velocity of the lowest point; that
    it equals the gap's rate (the lowest point moves along the foot, the foot is tangent to
    the ground there) is what lets sliding and touchdown use it as the normal constraint.
    """
    rng = np.random.default_rng(10 + geometry)
    p = P0.to_array()
    J = np.empty((3, 7))
    for _ in range(20):
        q = np.concatenate([rng.uniform(-0.4, 0.4, 4), rng.uniform(-0.01, 0.01, 3)])
        qd = rng.uniform(-3.0, 3.0, 7)
        gk.contact_jacobian(geometry, q, p, J)
        row = J[2].copy()
        assert row[4] == 0.0 and row[5] == 0.0 and row[6] == 1.0
        eps = 1e-6
        zp = gk.height(geometry, q + eps * qd, p)
        zm = gk.height(geometry, q - eps * qd, p)
        gap_rate = qd[6] - (zp - zm) / (2 * eps)
        assert row @ qd == pytest.approx(gap_rate, rel=1e-7, abs=1e-12)
        Jp, Jm = np.empty((3, 7)), np.empty((3, 7))
        gk.contact_jacobian(geometry, q + eps * qd, p, Jp)
        gk.contact_jacobian(geometry, q - eps * qd, p, Jm)
        jd = np.empty(3)
        gk.contact_jdot(geometry, q, qd, p, jd)
        assert jd[2] == pytest.approx((Jp[2] - Jm[2]) @ qd / (2 * eps), rel=1e-6, abs=1e-9)


def test_a_foots_lowest_point_is_continuous_at_the_edge_sole_switch():
    """Z_s of the inner edge and of the curved sole agree at |φ| = α (the gap is continuous)."""
    p = P0.to_array()
    al = core.alpha_of(p)
    for phi, edge, sole in ((al, core.MODE_A, core.MODE_C), (-al, core.MODE_B, core.MODE_D)):
        q = np.zeros(7)
        q[2] = phi
        assert gk.height(edge, q, p) == pytest.approx(gk.height(sole, q, p), rel=1e-12)
        # beyond α the curved sole reaches lower than the edge: it is the part that touches
        # (inside α the sphere's lowest point is not on the foot, and the edge touches)
        q[2] = phi * 1.1
        assert gk.height(sole, q, p) > gk.height(edge, q, p)


# ----------------------------------------------------------------------------- flight
def test_the_free_base_kernel_is_the_full_mass_matrix_and_bias():
    """`free_mass_bias` (from the single-support states' kernel) equals `mass_matrix`, `bias`."""
    rng = np.random.default_rng(3)
    p = P0.to_array()
    for beta in (0.0, 0.2):
        for _ in range(10):
            q = np.concatenate([rng.uniform(-1, 1, 4), rng.uniform(-0.01, 0.01, 3)])
            qd = rng.uniform(-5, 5, 7)
            M1, h1, M2, h2 = np.empty((7, 7)), np.empty(7), np.empty((7, 7)), np.empty(7)
            gk.free_mass_bias(q, qd, p, beta, M1, h1)
            gk.mass_matrix(q, p, M2)
            gk.bias(q, qd, p, beta, h2)
            np.testing.assert_allclose(M1, M2, rtol=1e-12, atol=1e-12 * np.abs(M2).max())
            np.testing.assert_allclose(h1, h2, rtol=1e-10, atol=1e-12 * np.abs(h2).max())


@pytest.mark.parametrize("seed", [0, 1])
def test_flight_conserves_energy_and_the_cyclic_momenta(seed):
    """Field and damping off, level ground: E, P_X, P_Y and L_z constant, P_Z falls as m g t.

    X, Y are cyclic in flight (gravity along Z): their momenta are the horizontal linear
    momentum. A rotation of the whole robot about the vertical through the origin (ψ → ψ + δ
    with (X, Y) rotated by δ) leaves the Lagrangian unchanged, and its Noether charge is the
    vertical angular momentum L_z = p_ψ + X p_Y − Y p_X; with the linear momentum it gives
    the vertical angular momentum about the centre of mass, constant too.
    """
    p = FREE.to_array()
    y0 = flight_state(np.random.default_rng(seed))
    T = 0.03
    st, ev = run(FREE, y0, core.MODE_FLIGHT, T, **TIGHT)
    assert ev == "time" and st.mode == core.MODE_FLIGHT
    E0 = core.energy(y0, core.MODE_FLIGHT, p, 0.0)
    E1 = core.energy(st.y, core.MODE_FLIGHT, p, 0.0)
    assert abs(E1 - E0) <= 1e-8 * abs(E0)
    m0, m1 = momenta(y0, core.MODE_FLIGHT, p), momenta(st.y, core.MODE_FLIGHT, p)
    scale = np.abs(m0[4:]).max()
    assert abs(m1[4] - m0[4]) <= 1e-9 * scale
    assert abs(m1[5] - m0[5]) <= 1e-9 * scale
    assert m1[6] == pytest.approx(m0[6] - MG * T, rel=1e-8)

    def l_z(y, mom):  # about the origin
        return mom[3] + y[core.I_X] * mom[5] - y[core.I_Y] * mom[4]

    def l_gz(y, mom):  # about the centre of mass
        G = com(y, core.MODE_FLIGHT, p)
        return l_z(y, mom) - (G[0] * mom[5] - G[1] * mom[4])

    L0 = l_gz(y0, m0)
    assert abs(L0) > 1e-10  # a spinning robot: the check is not of a zero
    assert l_z(st.y, m1) == pytest.approx(l_z(y0, m0), rel=1e-8)
    assert l_gz(st.y, m1) == pytest.approx(L0, rel=1e-8)
    # ψ alone is not cyclic: its momentum does change (the check above is not trivial)
    assert abs(m1[3] - m0[3]) > 1e-6 * abs(m0[3])


@pytest.mark.parametrize("slope", [0.0, 0.15])
def test_the_centre_of_mass_follows_the_parabola_of_gravity(slope):
    """With a field on and damping: no net force but gravity, G(t) = G0 + V0 t + g t²/2."""
    p = P0.to_array()
    y0 = flight_state(np.random.default_rng(5))
    T = 0.02
    field = (2.0, math.radians(40.0), math.radians(-25.0))
    st, ev = run(P0, y0, core.MODE_FLIGHT, T, slope=slope, field=field, **TIGHT)
    assert ev == "time"
    q, qd = q_qd(y0, core.MODE_FLIGHT, p)
    Jg = np.empty((3, 7))
    gk.com_jacobian(q, p, Jg)
    V0 = Jg @ qd
    # gravity in the internal platform frame (X = −x: +X is down the slope)
    g_vec = np.array([math.sin(slope), 0.0, -math.cos(slope)]) * P0.g
    expect = com(y0, core.MODE_FLIGHT, p) + V0 * T + 0.5 * g_vec * T * T
    np.testing.assert_allclose(com(st.y, core.MODE_FLIGHT, p), expect, rtol=0, atol=1e-11)
    # and the ground force the dynamics report in flight is zero
    b, w, F = np.empty(3), np.empty(core.W_SIZE), np.empty(3)
    core.field_vector(*field, slope, p, b)
    assert core.contact_force(st.y, core.MODE_FLIGHT, p, slope, b, w, F)
    assert np.abs(F).max() <= 1e-9 * MG


def test_a_flight_that_does_not_land_in_max_flight_ends_as_failed():
    """A documented cap, never a hang: 1 ms of flight allowed, 20 mm to fall."""
    y0 = flight_state(np.random.default_rng(2))
    st, ev = run(P0, y0, core.MODE_FLIGHT, 0.1, max_flight=1e-3)
    assert ev == "flight_timeout"
    assert 1e-3 <= st.t <= 1.5e-3


# ----------------------------------------------------------------------------- touchdown
def test_touchdown_loses_kinetic_energy_and_lands_on_the_lowest_foot():
    """Plastic touchdowns from random falling states: E⁺ <= E⁻, the landing foot's contact holds."""
    rng = np.random.default_rng(7)
    p = P0.to_array()
    w = np.empty(core.W_SIZE)
    n = 0
    for _ in range(60):
        y = flight_state(rng)
        y[core.I_DZ] = -rng.uniform(0.0, 0.1)
        foot = int(rng.integers(2))
        target = core.landing_state(y, p, foot)
        q = np.zeros(7)
        q[:4] = y[:4]
        y[core.I_Z] = gk.height(target, q, p)  # foot on the ground
        assert abs(core.gap(y, p, foot)) <= 1e-15
        out = np.empty(core.N_Y)
        assert core.impact_project(y, core.MODE_FLIGHT, target, p, w, out)
        E0 = core.energy(y, core.MODE_FLIGHT, p, 0.0)
        E1 = core.energy(out, target, p, 0.0)
        V = core.energy(np.concatenate([y[:4], np.zeros(4), y[8:]]), core.MODE_FLIGHT, p, 0.0)
        assert E1 - V <= (E0 - V) * (1 + 1e-12)
        assert np.all(out[core.N_YC :] == 0.0)  # rolling: the base follows the contact
        n += 1
    assert n == 60


# ----------------------------------------------------------------------------- sliding
def sliding_state(rng, geometry):
    """A sliding state on a foot's geometry: rolling angles and rates plus a slip velocity."""
    y = np.zeros(core.N_Y)
    y[0:2] = rng.uniform(-0.3, 0.3, 2)
    al = core.alpha_of(P0.to_array())
    lo, hi = (0.02, al - 0.02) if geometry < 2 else (al + 0.02, 0.6)
    phi = rng.uniform(lo, hi)
    y[2] = phi if geometry in (0, 2) else -phi
    y[3] = rng.uniform(-1, 1)
    y[4:8] = rng.uniform(-2.0, 2.0, 4)
    y[core.I_DX], y[core.I_DY] = rng.uniform(-0.01, 0.01, 2)
    return y


@pytest.mark.parametrize("geometry", range(4))
def test_sliding_is_frictionless_and_presses_exactly_when_flight_would_sink(geometry):
    """λ > 0 if and only if the free base's gap would accelerate downwards; F_t = 0.

    One frictionless unilateral contact: λ = −a_free / (J_n M⁻¹ J_nᵀ), so the slide's
    multiplier and the flight's gap acceleration have opposite signs. Computed from the
    two formulations of `deriv_free` (sliding and flight) at the same q, q̇.
    """
    rng = np.random.default_rng(20 + geometry)
    p = P0.to_array()
    b = np.empty(3)
    signs = set()
    for _ in range(40):
        y = sliding_state(rng, geometry)
        field = (rng.uniform(0, 4), rng.uniform(-math.pi, math.pi), rng.uniform(-1, 1))
        core.field_vector(*field, 0.0, p, b)
        mode = core.MODE_SA + geometry
        w, F = np.empty(core.W_SIZE), np.empty(3)
        assert core.contact_force(y, mode, p, 0.0, b, w, F)
        assert math.hypot(F[0], F[1]) <= 1e-9 * max(abs(F[2]), MG)
        # the same q, q̇ in flight: the gap's acceleration of that foot
        q, qd = q_qd(y, mode, p)
        yf = y.copy()
        yf[core.I_Z], yf[core.I_DZ] = q[6], qd[6]
        dy = np.empty(core.N_Y)
        assert core.deriv_free(yf, core.MODE_FLIGHT, p, 0.0, b, w, dy, np.zeros(3))
        qdd = w[core.W_QDD[0] : core.W_QDD[1]].copy()
        J, jd = np.empty((3, 7)), np.empty(3)
        gk.contact_jacobian(geometry, q, p, J)
        gk.contact_jdot(geometry, q, qd, p, jd)
        a_free = J[2] @ qdd + jd[2]
        assert np.sign(F[2]) == -np.sign(a_free)
        signs.add(np.sign(F[2]))
    assert signs == {-1.0, 1.0}  # both cases were met


def test_sliding_conserves_energy_with_field_and_damping_off():
    """The sliding equations alone (no guards: here a loaded foot would stick at once).

    Integrated by scipy from the core's right-hand side: frictionless, the constraint does
    no work, so T + V is constant and the gap stays closed.
    """
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(31)
    p = FREE.to_array()
    b = np.zeros(3)
    w = np.empty(core.W_SIZE)
    for geometry in range(4):
        y0 = sliding_state(rng, geometry)
        mode = core.MODE_SA + geometry

        def f(t, y, mode=mode):
            dy = np.empty(core.N_Y)
            assert core.rhs(y, mode, p, 0.0, b, w, dy)
            return dy

        sol = solve_ivp(f, (0.0, 0.005), y0, rtol=1e-11, atol=1e-14, method="DOP853")
        assert sol.success
        E0 = core.energy(y0, mode, p, 0.0)
        E1 = core.energy(sol.y[:, -1], mode, p, 0.0)
        assert abs(E1 - E0) <= 1e-8 * abs(E0)
        # the slip is real: the contact point's tangential velocity is not zero
        q, qd = q_qd(sol.y[:, -1], mode, p)
        J = np.empty((3, 7))
        gk.contact_jacobian(geometry, q, p, J)
        assert abs(J[2] @ qd) <= 1e-12
        assert np.hypot(*(J[:2] @ qd)) > 1e-6


# ----------------------------------------------------------------------------- hops
def hop(P_m, on, t_end=0.06, phi=0.2, mirrored=False, backend="numba", **opts):
    sched = PiecewiseConstant(
        [0.0, on], [[P_m, math.radians(90.0 if mirrored else -90.0), 0.0], [0, 0, 0]]
    )
    y0 = [0.0, 0.0, -phi if mirrored else phi, 0, 0, 0, 0, 0]
    return simulate(P0, sched, t_end=t_end, initial=y0, backend=backend, **opts)


def test_a_field_that_pulls_the_foot_off_makes_the_robot_hop_and_land():
    """φ = 0.2 rad at rest, P_m = 5 pulling up for 4 ms: it flies, lands and walks on."""
    tr = hop(5.0, 4e-3)
    names = [e[1] for e in tr.events]
    assert names[:2] == ["lift_off", "touchdown"]
    assert tr.status == "ok"
    assert tr.airtime > 1e-3
    # the base height is continuous through lift-off and touchdown, and above the feet
    z = tr.z
    assert np.all(np.abs(np.diff(z)) < 1e-3)
    air = tr.airborne
    p = P0.to_array()
    Y = tr.internal_states()
    for k in np.flatnonzero(air):
        assert core.gap(Y[k], p, 0) >= -1e-9 and core.gap(Y[k], p, 1) >= -1e-9


def test_a_hop_and_its_landing_are_mirror_symmetric():
    """The mirrored start under the mirrored field flies, lands and walks the mirror image."""
    t1 = hop(4.0, 10e-3, **TIGHT)
    t2 = hop(4.0, 10e-3, mirrored=True, **TIGHT)
    assert "lift_off" in [e[1] for e in t1.events]
    assert_mirror_images(t1, t2)


def assert_mirror_images(t1, t2):
    """Two trajectories are A <-> B mirror images: events, contact states and states.

    The same events at the same times (to 1e-9 s), the mirrored contact states, and each
    state component within 1e-6 of its own scale over the run. Roundoff differs between the
    mirror images, and the integrator's step choices with it: the error estimate of a tight
    tolerance is a difference of nearly equal stages, so the records of the two runs can lie
    up to about 1e-8 s apart; each record of the second run is compared with the first's
    carried over that time difference (at the rate of the second run's neighbouring records).
    """
    assert [e[1] for e in t1.events] == [e[1] for e in t2.events]
    np.testing.assert_allclose([e[0] for e in t1.events], [e[0] for e in t2.events], atol=1e-9)
    assert [MIRROR_MODE[int(m)] for m in t1.mode] == [int(m) for m in t2.mode]
    Y1, Y2 = t1.internal_states(), t2.internal_states()
    dt = np.asarray(t2.t) - np.asarray(t1.t)
    assert np.abs(dt).max() <= 1e-8
    rate = np.zeros_like(Y2)
    T = np.asarray(t2.t)
    for k in range(len(T)):
        lo, hi = max(k - 1, 0), min(k + 1, len(T) - 1)
        while hi > k and T[hi] == T[k]:  # an event point: the same time twice
            hi -= 1
        while lo < k and T[lo] == T[k]:
            lo += 1
        if T[hi] > T[lo]:
            rate[k] = (Y2[hi] - Y2[lo]) / (T[hi] - T[lo])
    scale = np.abs(Y2).max(axis=0) + 1e-12
    carried = np.array([mirror(y) for y in Y1]) + rate * dt[:, None]
    err = np.abs(carried - Y2) / scale
    assert err.max() <= 1e-6


# ----------------------------------------------------------------------------- environments
def test_environment_episodes_fly_on_and_say_why_they_end():
    """Uniform random actions: steps with flight go on, and every termination has its reason.

    A hop is part of an episode (`info["airtime"]`, "flight" among the states visited); the
    reason of a fall names the limit that the final state is on.
    """
    import gymnasium as gym

    env = gym.make("BigFoot-Speed-v0", max_episode_steps=200)
    env.action_space.seed(0)
    flew = ends = 0
    for ep in range(20):
        env.reset(seed=ep)
        for _ in range(200):
            obs, _, term, trunc, info = env.step(env.action_space.sample())
            if info["airtime"] > 0.0:
                flew += 1
                assert "flight" in info["contact_states"]
            else:
                assert "flight" not in info["contact_states"]
            if term:
                ends += 1
                reason = info["termination_reason"]
                assert info["termination"] in ("fell", "failed", "stalled")
                if info["termination"] == "fell":
                    margin = P0.pitch_limit - np.max(np.abs(obs[:2]))
                    on_pitch = margin <= 1e-6 * P0.pitch_limit
                    assert ("pitch" in reason) == on_pitch, (reason, obs[:4])
            else:
                assert "termination_reason" not in info
            if term or trunc:
                break
    assert flew >= 1 and ends >= 10


# ----------------------------------------------------------------------------- drops
def drop(phi, h, rates=(0.0, 0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0)):
    """A flight start (14 values): roll φ, the lower foot h (m) above the ground."""
    q = np.zeros(7)
    q[2] = phi
    geometry = core.landing_state(np.array([0, 0, phi] + [0.0] * 11), P0.to_array(), 0)
    z = gk.height(geometry, q, P0.to_array()) + h
    return [0.0, 0.0, phi, 0.0, *rates, 0.0, 0.0, z, *v]


def test_a_drop_falls_freely_and_lands_on_the_lower_foot():
    """At rest 2 mm above the ground the robot falls as a stone: touchdown at √(2h/g)."""
    h = 2e-3
    tr = simulate(P0, None, t_end=0.05, initial=drop(0.1, h), **TIGHT)
    assert tr.mode[0] == core.MODE_FLIGHT
    t_down = [t for t, e in tr.events if e == "touchdown"]
    assert t_down and t_down[0] == pytest.approx(math.sqrt(2 * h / P0.g), rel=1e-9)
    assert tr.mode[tr.t > t_down[0]][0] == core.MODE_A  # the lower foot: A's inner edge
    k = np.searchsorted(tr.t, t_down[0])
    assert tr.energy[k + 1] < tr.energy[k]  # the plastic touchdown loses energy


def test_a_foot_touches_down_at_the_touch_tolerance_and_not_on_roundoff():
    """The touchdown guard is the gap plus `TOUCH_TOL`: the last flight sample of a drop has
    its gap at −TOUCH_TOL (to roundoff), and a foot released at rest 0.5 pm above the ground
    touches down after falling h + TOUCH_TOL, not at once."""
    tr = simulate(P0, None, t_end=0.05, initial=drop(0.1, 2e-3), **TIGHT)
    air = np.flatnonzero(tr.mode == core.MODE_FLIGHT)
    y = tr.internal_states()[air[-1]]
    assert core.gap(y, P0.to_array(), 0) == pytest.approx(-core.TOUCH_TOL, abs=1e-16)
    h = 0.5 * core.TOUCH_TOL
    low = simulate(P0, None, t_end=1e-3, initial=drop(0.1, h), **TIGHT)
    t_down = [t for t, e in low.events if e == "touchdown"]
    assert t_down and t_down[0] == pytest.approx(
        math.sqrt(2 * (h + core.TOUCH_TOL) / P0.g), rel=1e-3
    )


def test_flight_and_touchdown_converge_as_the_tolerance_tightens():
    """A spinning drop under a field: the touchdown time and the state 20 ms later converge.

    Reference: rtol 1e-12. Each hundredfold tightening shrinks both errors by at least ten.
    """
    from bigfoot_gym.actuation import ConstantField

    start = drop(0.15, 1e-3, rates=(4.0, -3.0, 2.0, 1.0), v=(0.01, 0.0, 0.02))
    field = ConstantField(2.0, math.radians(40.0), math.radians(30.0))

    def run(rtol):
        tr = simulate(P0, field, t_end=0.02, initial=start, rtol=rtol, atol=rtol * 1e-2)
        names = [e[1] for e in tr.events]
        assert names[:1] == ["touchdown"]
        return tr.events[0][0], tr.state[-1]

    t_ref, y_ref = run(1e-12)
    errs = []
    for rtol in (1e-4, 1e-6, 1e-8):
        t, y = run(rtol)
        errs.append((abs(t - t_ref), np.abs(y - y_ref).max()))
    for (t0, y0), (t1, y1) in zip(errs, errs[1:], strict=False):
        assert t1 < t0 / 10 and y1 < y0 / 10, errs
    assert errs[-1][0] < 1e-11 and errs[-1][1] < 1e-6


def test_a_flight_start_with_a_foot_in_the_ground_is_refused():
    with pytest.raises(ValueError, match="into the ground"):
        simulate(P0, None, t_end=0.01, initial=drop(0.1, -1e-4))
    with pytest.raises(ValueError, match="8, 10 or 14"):
        simulate(P0, None, t_end=0.01, initial=[0.0] * 13)


@pytest.mark.parametrize("backend", ["numba", "scipy"])
def test_a_flat_drop_lands_in_double_support(backend):
    """Upright (φ = 0) the two inner edges land together: one touchdown, then double support.

    The second edge strikes right after the first (the Zeno rule's ds_interval), so the
    landing ends on both edges instead of rocking from one to the other.
    """
    tr = simulate(P0, None, t_end=0.03, initial=drop(0.0, 1e-3), backend=backend)
    names = [e[1] for e in tr.events]
    assert names[0] == "touchdown"
    assert names[1] == "double_support_enter"
    assert "impact" not in names and tr.mode[-1] == core.MODE_DS


def test_a_sliding_foot_sticks_only_into_a_contact_that_carries_load():
    """At every stick the rolling contact it enters presses with at least RESTICK·m g."""
    from bigfoot_gym.sim.guards import RESTICK

    p = P0.to_array()
    b, w, F = np.empty(3), np.empty(core.W_SIZE), np.empty(3)
    sticks = 0
    for phi0, seg in (
        (-0.3166, (5.671, math.radians(-21.71), math.radians(32.83), 0.016026)),
        (-0.2611, (2.563, math.radians(77.73), math.radians(48.13), 0.011569)),
    ):
        st = Stepper(P0)
        st.mask |= core.STOP_FLIGHT
        st.reset([0.0, 0.0, phi0, 0.0, 0.0, 0.0, 0.0, 0.0])
        ev = "time"
        for field, t_end in ((seg[:3], seg[3]), ((0.0, 0.0, 0.0), 0.06)):
            core.field_vector(*field, 0.0, p, b)
            while st.t < t_end and ev not in ("fall", "non_finite", "too_many_events"):
                ev = st.advance(t_end, *field)
                if ev == "stick":
                    assert core.is_rolling(st.mode)
                    assert core.contact_force(st.y, st.mode, p, 0.0, b, w, F)
                    assert F[2] >= RESTICK * MG * (1 - 1e-6)
                    sticks += 1
    assert sticks >= 2
