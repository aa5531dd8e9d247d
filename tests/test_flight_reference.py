"""Flight and unloaded sliding in the reference backend, and against the compiled core.

The reference (`bigfoot_gym.sim.reference`) integrates flight as M q̈ = Q − h and sliding as
a KKT system with the foot's normal contact row, decides lift-off from the free gap
acceleration and lands, sticks and switches stance by its own impact map. Here: the two
backends go through the same hops (event by event: names, contact states, times, states,
impulses), the reference's flight and sliding conserve energy with the field and the
damping off, the sliding ground force is normal, and max_flight ends a flight.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.actuation import ConstantField
from bigfoot_gym.actuation.schedules import PiecewiseConstant
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core, reference
from bigfoot_gym.sim.reference import ReferenceModel, make_robot
from bigfoot_gym.sim.simulate import simulate
from bigfoot_gym.sim.stepper import Stepper

P0 = BigFootParams()
#: field and damping off: only gravity and the ground act
P_FREE = dataclasses.replace(P0, c_f1=0.0)
RTOL, ATOL = 1e-9, 1e-11
REST = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]  # φ = 0.2 rad at rest (contact state a)
TERMINAL = {"fall", "flight_timeout", "non_finite", "step_underflow", "too_many_steps"}
TERMINAL |= {"too_many_events"}
FLIGHT_EVENTS = {"lift_off", "touchdown", "slide", "stick"}
#: (P_m, φ_m (rad), ψ_m, duration (s)) segments: a field that pulls the foot off the ground
HOPS = {
    "P5-4ms": ((5.0, math.radians(-90.0), 0.0, 0.004), (0.0, 0.0, 0.0, 0.056)),
    "P4-10ms": ((4.0, math.radians(-90.0), 0.0, 0.010), (0.0, 0.0, 0.0, 0.050)),
    # two in which a sliding foot sticks again (from other starts: see START)
    "stick-hop": (
        (2.563, math.radians(77.73), math.radians(48.13), 0.011569),
        (0.0, 0.0, 0.0, 0.048431),
    ),
    "stick-slide": (
        (5.671, math.radians(-21.71), math.radians(32.83), 0.016026),
        (0.0, 0.0, 0.0, 0.043974),
    ),
}
#: the start of each program other than REST: at rest with this roll φ (rad)
START = {"stick-hop": -0.2611, "stick-slide": -0.3166}


def _drive(robot, segs):
    """(t, event, contact state, y, impulse) of every event that ends an advance call."""
    t = 0.0
    out = []
    for P_m, phi_m, psi_m, d in segs:
        t += d
        while True:
            ev = robot.advance(t, P_m, phi_m, psi_m)
            if ev == "time":
                break
            out.append((robot.t, ev, robot.mode, robot.y.copy(), robot.impact_detail()))
            if ev in TERMINAL:
                return out
    out.append((robot.t, "time", robot.mode, robot.y.copy(), robot.impact_detail()))
    return out


@functools.cache
def _hop(name):
    """The hop on the core's Stepper and on the reference robot, both stopping at every
    flight event and edge switch."""
    stepper = Stepper(P0, rtol=RTOL, atol=ATOL)
    stepper.mask |= core.STOP_FLIGHT | core.STOP_EDGE
    start = list(REST)
    start[2] = START.get(name, REST[2])
    stepper.reset(start)
    robot = make_robot(P0, 0.0, stepper.y.copy(), stepper.mode, rtol=RTOL, atol=ATOL)
    robot.mask |= core.STOP_FLIGHT | core.STOP_EDGE
    return _drive(stepper, HOPS[name]), _drive(robot, HOPS[name])


def _group_scales(ys):
    """A scale per state entry: the largest |value| of its group over the events (angles and
    rates, positions, base velocities), so that small entries are compared in their units."""
    ys = np.abs(np.asarray(ys))
    scale = np.empty(core.N_Y)
    for lo, hi in ((0, 8), (8, 11), (11, 14)):
        scale[lo:hi] = max(ys[:, lo:hi].max(), 1e-300)
    return scale


@pytest.mark.parametrize("name", sorted(HOPS))
def test_backends_take_the_same_hop(name):
    fast, ref = _hop(name)
    assert [(e[1], e[2]) for e in ref] == [(e[1], e[2]) for e in fast]
    names = {e[1] for e in fast}
    assert {"lift_off", "touchdown"} <= names or {"slide", "stick"} <= names
    if name == "P4-10ms":  # touchdown, the foot slides unloaded and takes off again
        assert "slide" in names and [e[1] for e in fast].count("lift_off") >= 2
        assert any(core.MODE_SA <= e[2] <= core.MODE_SF for e in fast)
    t_fast = np.array([e[0] for e in fast])
    t_ref = np.array([e[0] for e in ref])
    np.testing.assert_allclose(t_ref, t_fast, rtol=0.0, atol=1e-7)
    y_fast = np.array([e[3] for e in fast])
    y_ref = np.array([e[3] for e in ref])
    scale = _group_scales(y_fast)
    assert np.all(np.abs(y_ref - y_fast) <= 1e-6 * scale)


@pytest.mark.parametrize("name", sorted(HOPS))
def test_backends_land_with_the_same_impulse(name):
    """The impulse of each touchdown: the reference's Λ, the core's M (q̇⁺ − q̇⁻) rows X, Y, Z."""
    fast, ref = _hop(name)
    landings = [i for i, e in enumerate(fast) if e[1] in ("touchdown", "stick")]
    assert landings
    for i in landings:
        want = fast[i][4]
        assert np.all(np.isfinite(want)) and np.abs(want).max() > 0.0
        np.testing.assert_allclose(ref[i][4], want, rtol=1e-6, atol=1e-6 * np.abs(want).max())


@pytest.mark.parametrize("name", sorted(HOPS))
def test_flight_and_sliding_states_are_consistent(name):
    """Flight carries Z, Ẋ, Ẏ, Ż (a foot touches down with its gap at 0); sliding and rolling
    hold 0 in the slots they do not integrate."""
    _, ref = _hop(name)
    model = ReferenceModel(P0)
    for i, (_, ev, mode, y, _) in enumerate(ref):
        if mode == core.MODE_FLIGHT:
            assert y[core.I_Z] > 0.0 and min(model.gap(y, 0), model.gap(y, 1)) >= 0.0
        elif mode >= core.MODE_SA:
            assert y[core.I_Z] == 0.0 and y[core.I_DZ] == 0.0
        else:
            np.testing.assert_array_equal(y[core.N_YC :], 0.0)
        if ev == "touchdown":  # the state before it: the foot's gap had closed
            y_air = ref[i - 1][3] if ref[i - 1][2] == core.MODE_FLIGHT else None
            assert y_air is None or y_air[core.I_Z] > 0.0


def _hop_schedule(name):
    (P_m, phi_m, psi_m, d), _ = HOPS[name]
    return PiecewiseConstant([0.0, d], [[P_m, phi_m, psi_m], [0.0, 0.0, 0.0]])


@pytest.mark.parametrize("name", sorted(HOPS))
def test_simulate_records_flight_and_sliding_modes(name):
    start = list(REST)
    start[2] = START.get(name, REST[2])
    kw = {"initial": start, "rtol": RTOL, "atol": ATOL}
    t_end = sum(s[3] for s in HOPS[name])
    fast = simulate(P0, _hop_schedule(name), t_end, **kw)
    ref = simulate(P0, _hop_schedule(name), t_end, backend="scipy", **kw)
    assert ref.status == fast.status
    assert set(ref.mode.tolist()) == set(fast.mode.tolist())
    assert np.any(ref.mode >= core.MODE_FLIGHT)
    F = ref.contact_force
    air = ref.mode == core.MODE_FLIGHT
    np.testing.assert_array_equal(F[air], 0.0)
    slide = ref.mode >= core.MODE_SA
    np.testing.assert_array_equal(F[slide, :2], 0.0)
    assert np.all(F[slide, 2] > -1e-9 * P0.m_total * P0.g)


# ----------------------------------------------------------------------------- flight
def _flight_state(model, lift=1e-3, vz=0.05):
    """A flight state: a rolling state of contact state a lifted by ``lift`` (m), its base
    moving up by ``vz`` (m/s) more than the rolling kinematics give."""
    y = np.zeros(core.N_Y)
    y[:8] = [0.1, -0.15, 0.12, 0.3, 2.0, -1.5, 1.0, 0.5]
    q = model.coordinates(y, core.MODE_A)
    qd = model.velocities(y, core.MODE_A, q)
    y[core.I_Z] = q[6] + lift
    y[core.I_DX : core.I_DZ + 1] = qd[4:7]
    y[core.I_DZ] += vz
    return y


def test_flight_conserves_energy_with_field_and_damping_off():
    model = ReferenceModel(P_FREE)
    y0 = _flight_state(model)
    assert min(model.gap(y0, 0), model.gap(y0, 1)) > 0.0
    robot = make_robot(
        P_FREE, 0.0, y0, core.MODE_FLIGHT, record=True, rtol=1e-10, atol=1e-13, hmax=2e-4
    )
    robot.mask |= core.STOP_FLIGHT
    ev = robot.advance(0.05, 0.0, 0.0, 0.0)
    t, Y, M = robot.take_records()
    air = M == core.MODE_FLIGHT
    assert ev == "touchdown" and robot.t > 5e-3 and air.sum() > 20
    E = np.array([model.energy(y, core.MODE_FLIGHT) for y in Y[air]])
    assert np.ptp(E) <= 1e-8 * abs(E[0])
    # with no contact the total horizontal momentum (rows X, Y of M q̇) is constant
    mom = []
    for y in Y[air]:
        q = model.coordinates(y, core.MODE_FLIGHT)
        qd = model.velocities(y, core.MODE_FLIGHT, q)
        Mq = np.empty((7, 7))
        gk.mass_matrix.py_func(q, model.p, Mq)
        mom.append((Mq @ qd)[4:6])
    mom = np.array(mom)
    np.testing.assert_allclose(
        mom, np.broadcast_to(mom[0], mom.shape), rtol=0.0, atol=1e-8 * np.abs(mom[0]).max()
    )


def test_flight_with_damping_loses_energy():
    """The counterpart: leg damping on, the flight energy falls (the test above can fail)."""
    p = dataclasses.replace(P0, c_f1=1e-6)
    model = ReferenceModel(p)
    robot = make_robot(p, 0.0, _flight_state(model), core.MODE_FLIGHT, record=True)
    robot.mask |= core.STOP_FLIGHT
    robot.advance(0.003, 0.0, 0.0, 0.0)
    _, Y, M = robot.take_records()
    E = [model.energy(y, core.MODE_FLIGHT) for y in Y[M == core.MODE_FLIGHT]]
    assert E[-1] < E[0] - 1e-6 * abs(E[0])


def test_max_flight_ends_a_flight_that_does_not_land():
    model = ReferenceModel(P_FREE)
    robot = make_robot(P_FREE, 0.0, _flight_state(model, vz=0.5), core.MODE_FLIGHT, max_flight=2e-3)
    assert robot.advance(0.05, 0.0, 0.0, 0.0) == "flight_timeout"
    assert robot.t == pytest.approx(2e-3, abs=1e-12) and robot.mode == core.MODE_FLIGHT


def test_max_flight_passes_through_simulate():
    """P_m = 5 pulls the foot off for about 6 ms: a shorter max_flight fails both backends."""
    kw = {"initial": REST, "rtol": RTOL, "atol": ATOL, "max_flight": 1e-3}
    fast = simulate(P0, _hop_schedule("P5-4ms"), 0.06, **kw)
    ref = simulate(P0, _hop_schedule("P5-4ms"), 0.06, backend="scipy", **kw)
    assert ref.status == fast.status == "failed"
    assert ref.events[-1][1] == fast.events[-1][1] == "flight_timeout"
    assert ref.t[-1] == pytest.approx(1e-3, abs=1e-6)
    long = simulate(P0, _hop_schedule("P5-4ms"), 0.06, backend="scipy", **{**kw, "max_flight": 1.0})
    assert long.status == "ok"


# ----------------------------------------------------------------------------- sliding
def _slide_state(rng, mode):
    """A sliding state on the geometry of ``mode`` (8..13), φ inside its region."""
    al, ao = P0.alpha, P0.edge_angle
    geo = mode - core.MODE_SA
    lo, hi = {
        core.MODE_A: (0.02, al - 0.02),
        core.MODE_B: (-al + 0.02, -0.02),
        core.MODE_C: (al + 0.02, ao - 0.02),
        core.MODE_D: (-ao + 0.02, -al - 0.02),
        core.MODE_E: (ao + 0.02, 0.5 * math.pi - 0.1),
        core.MODE_F: (-0.5 * math.pi + 0.1, -ao - 0.02),
    }[geo]
    y = np.zeros(core.N_Y)
    y[0:2] = rng.uniform(-0.4, 0.4, 2)
    y[2] = rng.uniform(lo, hi)
    y[3] = rng.uniform(-math.pi, math.pi)
    y[4:8] = rng.normal(0.0, 0.5, 4)
    y[8:10] = rng.uniform(-0.01, 0.01, 2)
    y[core.I_DX : core.I_DY + 1] = rng.normal(0.0, 0.01, 2)
    return y


def _newton_force(model, y, mode, fs=None):
    """m (a_G − g) from the reference's q̈: Newton's law for the whole robot (platform frame).

    ``fs``: the friction state of `ReferenceModel.kkt` (a slide's reference direction).
    """
    q, qd, qdd, _ = model.kkt(y, mode, fs)
    J = np.empty((3, 7))
    cb = np.empty(3)
    gk.com_jacobian.py_func(q, model.p, J)
    gk.com_bias.py_func(q, qd.tolist(), model.p, cb)
    m, g, beta = P0.m_total, P0.g, model.beta
    F = m * (J @ qdd + cb)
    F[0] -= m * g * math.sin(beta)
    F[2] += m * g * math.cos(beta)
    return F


@pytest.mark.parametrize(
    "mode",
    [core.MODE_SA, core.MODE_SB, core.MODE_SC, core.MODE_SD, core.MODE_SE, core.MODE_SF],
)
@pytest.mark.parametrize("field", [(0.0, 0.0, 0.0), (3.0, -1.2, 0.4)], ids=["off", "on"])
def test_sliding_ground_force_is_normal_and_is_lambda(mode, field):
    """The sliding multiplier λ is the whole ground force: Newton's law for the robot gives
    (0, 0, λ), the tangential force vanishes (frictionless), on a slope too."""
    rng = np.random.default_rng(40 + mode)
    for slope in (0.0, 0.12):
        model = ReferenceModel(P0, slope)
        model.set_field(*field)
        for _ in range(10):
            y = _slide_state(rng, mode)
            lam = model.normal_force(y, mode)
            F = _newton_force(model, y, mode)
            scale = P0.m_total * P0.g
            assert F[2] == pytest.approx(lam, rel=1e-9, abs=1e-12 * scale)
            assert np.hypot(F[0], F[1]) <= 1e-9 * scale
            np.testing.assert_array_equal(model.contact_force(y, mode), [0.0, 0.0, lam])
            # the foot stays on the ground: the gap rate J_n q̇ is zero
            q = model.coordinates(y, mode)
            qd = model.velocities(y, mode, q)
            assert abs(float(model.jacobian(mode, q)[0] @ qd)) <= 1e-12 * np.abs(qd).max()


def test_rolling_ground_force_is_not_normal():
    """The counterpart: a rolling contact does carry a tangential force (the check above can
    tell the two apart)."""
    rng = np.random.default_rng(5)
    model = ReferenceModel(P0)
    y = _slide_state(rng, core.MODE_SA)
    y[core.N_YC :] = 0.0
    F = _newton_force(model, y, core.MODE_A)
    assert np.hypot(F[0], F[1]) > 1e-3 * P0.m_total * P0.g


@pytest.mark.parametrize("mode", [core.MODE_SA, core.MODE_SD])
def test_sliding_conserves_energy_with_field_and_damping_off(mode):
    """The sliding vector field alone (the reference's derivative over its twelve states):
    with the field and the damping off, the frictionless normal contact does no work."""
    rng = np.random.default_rng(70 + mode)
    model = ReferenceModel(P_FREE)
    y0 = _slide_state(rng, mode)
    idx = reference.active(mode)
    assert idx.size == 12
    assert model.normal_force(y0, mode) > 0.0

    def full(z):
        y = np.zeros(core.N_Y)
        y[idx] = z
        return y

    sol = solve_ivp(
        lambda t, z: model.derivative(full(z), mode)[idx],
        (0.0, 2e-3),
        y0[idx],
        method="DOP853",
        rtol=1e-11,
        atol=1e-14,
        dense_output=True,
    )
    assert sol.success
    Ys = [full(z) for z in sol.sol(np.linspace(0.0, 2e-3, 41)).T]
    assert all(model.normal_force(y, mode) > 0.0 for y in Ys)  # it stays a sliding contact
    E = np.array([model.energy(y, mode) for y in Ys])
    assert np.ptp(E) <= 1e-8 * np.abs(E).max()
    # and it moves: the base slides and the angles change
    assert abs(Ys[-1][core.I_PHI] - Ys[0][core.I_PHI]) > 1e-4


def test_contact_forces_in_flight_and_sliding():
    rng = np.random.default_rng(9)
    model = ReferenceModel(P0)
    Y = np.array([_flight_state(model), _slide_state(rng, core.MODE_SB)])
    modes = np.array([core.MODE_FLIGHT, core.MODE_SB])
    F = reference.contact_forces(P0, 0.0, Y, modes, np.zeros((2, 3)))
    np.testing.assert_array_equal(F[0], 0.0)
    np.testing.assert_array_equal(F[1], [0.0, 0.0, model.normal_force(Y[1], core.MODE_SB)])


def test_a_rolling_foot_pulled_off_takes_off_in_the_reference():
    """The onset of test_events' lift-off state: N < 0 at t = 0, and the reference now flies
    (the free floating base's foot rises) instead of ending the run."""
    robot = make_robot(P0, 0.0, np.r_[REST, 0.0, 0.0], core.MODE_A)
    robot.mask |= core.STOP_FLIGHT
    assert robot.advance(0.01, 5.0, math.radians(-90.0), 0.0) == "lift_off"
    assert robot.t == 0.0 and robot.mode == core.MODE_FLIGHT
    sim = simulate(P0, ConstantField(5.0, math.radians(-90.0), 0.0), 0.002, initial=REST)
    assert sim.mode[1] == core.MODE_FLIGHT


@pytest.mark.parametrize("name", sorted(START))
def test_the_sticking_programs_stick(name):
    """The programs chosen to compare the stick rule do exercise it (in both backends)."""
    core_run, ref_run = _hop(name)
    assert "stick" in [e[1] for e in core_run]
    assert "stick" in [e[1] for e in ref_run]
