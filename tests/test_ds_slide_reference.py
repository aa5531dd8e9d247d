"""Double support with a friction cone, and sliding in double support, in the reference backend.

With a finite ``mu`` double support (ds) has a cone guard: the largest margin over the
statically indeterminate lateral split (and, at rest, over the family of holding torques) of
min(μ λ_A − |F_A|, μ λ_B − |F_B|). When it is violated the robot slides on both feet
("ds_slide", mode 14): one foot along i1 with the other stuck, or both, each fast (against its
slip) or slow (its consistent direction). Here, on `bigfoot_gym.sim.reference` only: the feet
share their lateral velocity at φ = 0; a slope steeper than atan μ slides downhill at
g (sin β − μ cos β) on both feet and a shallower one holds; the energy falls by the friction's
work; a yawed slide is mirror symmetric; the forces of every ds_slide record respect the cone
(a stuck foot inside, a sliding one on its edge against its direction); μ = inf changes
nothing in ds.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import simpson

from bigfoot_gym.actuation.schedules import PiecewiseConstant
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import MODE_NAMES, ReferenceModel, make_robot
from bigfoot_gym.sim.simulate import simulate
from tests.test_flight import mirror

DSS = getattr(core, "MODE_DSS", 14)
P0 = BigFootParams()
BETA = math.radians(15.0)
#: legs held by their rolling friction through the slides of the slope (the calibrated c_r1
#: cannot hold a leg's pitch against the kinetic friction at its foot)
C_R1_HOLD = 1e-5
#: a yaw slot that lets the yawed slide turn (the calibrated c_r2 holds it)
C_R2_TURN = 1e-7
OFF = PiecewiseConstant([0.0], [[0.0, 0.0, 0.0]])


def _params(mu, **kw):
    return dataclasses.replace(P0, mu=mu, c_r1=C_R1_HOLD, **kw)


def _run(p, y0, t_end, slope=BETA, hmax=math.inf):
    """Events (t, name, mode, state) and records of a reference run with the field off."""
    robot = make_robot(p, slope, y0, core.MODE_DS, record=True, hmax=hmax)
    robot.mask |= core.STOP_FLIGHT | core.STOP_FRICTION
    events = []
    while robot.t < t_end:
        ev = robot.advance(t_end, 0.0, 0.0, 0.0)
        events.append((robot.t, ev, robot.mode, tuple(robot.integ.fs)))
        assert ev not in ("fall", "non_finite", "too_many_events", "step_underflow"), ev
    T, Y, M = robot.take_records()
    return robot, events, (T, Y, M)


def test_the_feet_share_their_lateral_velocity_at_zero_roll():
    model = ReferenceModel(P0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = [*rng.uniform(-1.0, 1.0, 2), 0.0, rng.uniform(-np.pi, np.pi), *rng.normal(size=2), 0]
        q[6] = model.height(core.MODE_A, q)
        qd = rng.normal(size=7)
        Ja, Jb, _, j1 = model.ds_rows(q)
        va, vb = Ja @ qd, Jb @ qd
        assert abs(j1 @ va - j1 @ vb) <= 1e-12 * (1.0 + np.abs(qd).max())


def test_a_slope_steeper_than_the_cone_slides_downhill_on_both_feet():
    mu = 0.2
    p = _params(mu)
    tr = simulate(p, OFF, 0.05, slope=BETA, backend="scipy")
    assert MODE_NAMES[DSS] == "ds_slide"
    assert tr.mode[-1] == DSS and "slide" in [n for _, n in tr.events]
    _, events, (T, Y, M) = _run(p, np.zeros(14), 0.05)
    assert events[0][:3] == (0.0, "slide", DSS)
    k = M == DSS
    assert k.sum() >= 5
    t, vx = T[k], Y[k, core.I_DX]
    X = Y[k, core.I_X]
    assert np.all(np.diff(X) >= 0.0) and X[-1] > X[0]  # down the slope: +X (x = −X is up it)
    acc = np.polyfit(t, vx, 1)[0]
    expected = p.g * (math.sin(BETA) - mu * math.cos(BETA))
    assert acc == pytest.approx(expected, rel=1e-3)
    np.testing.assert_allclose(vx, expected * t, rtol=1e-6, atol=1e-12)
    assert np.all(Y[k, :8] == 0.0)  # the legs' pitch, roll and yaw held
    for _, _, mode, fs in events:
        if mode == DSS:  # both feet slide, every slot stuck
            assert fs[0] != 0.0 and fs[3] != 0.0 and fs[6:] == (0.0, 0.0, 0.0)


def test_a_slope_within_the_cone_holds_in_double_support():
    p = _params(0.4)
    robot, events, (T, Y, M) = _run(p, np.zeros(14), 0.05)
    assert [e[1] for e in events] == ["time"]
    assert np.all(M == core.MODE_DS) and np.all(robot.y == 0.0)
    m = robot.integ.model
    assert m.ds_cone(np.zeros(14), m.friction_state(np.zeros(14), core.MODE_DS))[0] > 0.0


def _yawed(psi=math.radians(30.0)):
    y = np.zeros(14)
    y[core.I_PSI] = psi
    return y


def _yawed_params():
    return _params(0.2, c_r2=C_R2_TURN, c_f1=0.0)


def test_the_energy_falls_by_the_work_of_friction_through_a_yawed_slide():
    p = _yawed_params()
    robot, events, (T, Y, M) = _run(p, _yawed(), 0.02, hmax=2e-5)
    model = robot.integ.model
    assert np.all(M == DSS)
    kinds = {(fs[0], fs[3]) for _, _, _, fs in events}
    assert len(kinds) >= 2  # the feet change phase, one after the other
    E = np.array([model.energy(y, DSS) for y in Y])
    P = np.array([model.friction_power(y, DSS) for y in Y])
    assert np.all(P <= 0.0)
    # the power is smooth between events: integrate each segment on its own
    cuts = [0] + [int(np.searchsorted(T, t, side="right")) for t, *_ in events[:-1]] + [len(T)]
    work = 0.0
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        if b - a >= 3:
            work += simpson(P[a:b], x=T[a:b])
        elif b - a == 2:
            work += 0.5 * (P[a] + P[a + 1]) * (T[a + 1] - T[a])
        if b < len(T) and a < b:
            work += 0.5 * (P[b - 1] + P[b]) * (T[b] - T[b - 1])
    loss = E[0] - E[-1]
    assert loss > 0.0
    assert abs((E[-1] - E[0]) - work) <= 1e-4 * loss


def test_a_yawed_slide_is_mirror_symmetric():
    p = _yawed_params()
    _, ev_a, (Ta, Ya, _) = _run(p, _yawed(), 0.02)
    _, ev_b, (Tb, Yb, _) = _run(p, mirror(_yawed()), 0.02)
    assert [e[1] for e in ev_a] == [e[1] for e in ev_b]
    np.testing.assert_allclose([e[0] for e in ev_a], [e[0] for e in ev_b], rtol=0, atol=1e-9)
    for (_, _, _, fa), (_, _, _, fb) in zip(ev_a, ev_b, strict=True):
        assert (fa[0], fa[3]) == (fb[3], fb[0])  # the feet's kinds swap
    scale = np.abs(Ya[-1]).max()
    np.testing.assert_allclose(mirror(Ya[-1]), Yb[-1], rtol=0, atol=1e-7 * scale)


def test_every_ds_slide_record_respects_the_cone():
    p = _yawed_params()
    robot, events, (T, Y, M) = _run(p, _yawed(), 0.02)
    model = robot.integ.model
    mg = p.m_total * p.g
    fs_at = [e[3] for e in events]
    t_ev = [e[0] for e in events]
    for t, y in zip(T, Y, strict=True):
        fs = fs_at[min(int(np.searchsorted(t_ev, t, side="left")), len(fs_at) - 1)]
        det = model.dss_detail(y, fs)
        F = det["forces"]
        assert F[2] >= 0.0 and F[5] >= 0.0
        for i in (0, 1):
            Fi = F[3 * i : 3 * i + 3]
            if fs[3 * i] == 0.0:
                assert math.hypot(Fi[0], Fi[1]) <= p.mu * Fi[2] + 1e-9 * mg
            else:
                d = det["d"][i]
                np.testing.assert_allclose(Fi[:2], -p.mu * Fi[2] * np.array(d), rtol=1e-14)
                assert math.hypot(*d) == pytest.approx(1.0, abs=1e-15)


def test_an_infinite_mu_leaves_double_support_unchanged():
    """A ds run with a field and yawing legs, against the values before the cone of ds."""
    y = np.zeros(14)
    y[4], y[5] = 3.0, -1.0
    robot = make_robot(P0, 0.1, y, core.MODE_DS)
    robot.mask |= core.STOP_FRICTION
    robot.y[7] = robot.integ.model.yaw_rate(robot.y)
    out = []
    while robot.t < 0.03:
        out.append((robot.advance(0.03, 0.2, 0.3, 0.1), robot.t, robot.mode))
    assert out == [("friction", 0.0072805992480763386, 6), ("time", 0.03, 6)]
    before = [0.10368446286881086, 0.015967291360540533, 0.0, 0.13605607680175097]
    before += [2.9502793279734156, 1.6775227920595832, 0.0, 1.9741432381218116]
    before += [0.0004535300780471973, 3.898603006046951e-05]
    np.testing.assert_array_equal(robot.y[:10], before)
