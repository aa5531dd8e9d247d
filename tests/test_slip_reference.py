"""The friction cone with sliding (a finite ``mu``) in the reference backend alone.

A rolling single-support contact whose force leaves the cone |F_t| <= μ N slides; the kinetic
friction −μ N d acts along a friction direction d set by the slide's phase: fast, d = v_t / |v_t|
exactly; slow, d is the slide's consistent direction (a root of a_t(s) × s) nearest its
reference direction s0. A slide from rest starts slow, with s0 the consistent direction nearest
the force the rolling contact lacked; it turns fast where |v_t| rises to slow_slip_speed and
slow where it falls to SLOW_HYSTERESIS times that, each time with s0 := v_t / |v_t|; a slow
slide whose slip along d stops sticks; an impact whose sticking impulse leaves the cone slides.
Here, on `bigfoot_gym.sim.reference` only: μ = inf changes nothing and a wide cone never slides;
a slope too steep for the cone slides downhill at once and a wide one rolls on; a contact at
rest that needs more than μ slides against the force it lacked; the friction dissipates (fast,
exactly against the slip; slow, never along it; the energy falls by its work); the phases
switch at their speeds and the slow direction is the nearest root; the contact force stays in
the cone and on its surface while sliding; impacts respect the cone; the slip episodes are
mirror symmetric; a decelerating slide sticks inside the cone; a former stick-slip paradox
slides and sticks once; a Painlevé state fails loudly; the start rule's direction is the
consistent one nearest the lacking force; and the slide's state is carried across calls.
A loaded slide keeps the stance foot's rolling friction on the slots of its rolling state
(stance pitch, φ, ψ): under ``friction_model = "coulomb"`` exact Coulomb friction (a stuck
slot held by a torque within ±c_k, a slipping one −c_k σ_k; their stick and break-away events),
whose holding torques stay within their limits, whose work is the rest of the energy loss, and
which a slide from rolling takes over with its stuck slots and a continuous contact force;
under "tanh" the regularised form of before, unchanged.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math

import numpy as np
import pytest
from scipy.integrate import simpson
from scipy.optimize import brentq

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.actuation.paper import PHI_M, PSI_M
from bigfoot_gym.actuation.schedules import HeelStrikePulse, PiecewiseConstant
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import (
    DynamicsError,
    ReferenceModel,
    contact_forces,
    make_robot,
)
from bigfoot_gym.sim.simulate import simulate
from tests.test_edge_reference import MIRROR_MODE
from tests.test_flight import mirror
from tests.test_flight_reference import _newton_force

P0 = BigFootParams()  # calibrated: Coulomb rolling friction, mu = inf
#: at rest on the inner edge of foot A (contact state a), φ = 0.2 rad
REST = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
SLOPE = 0.3  # rad: the slope of the slope tests
TERMINAL = ("fall", "non_finite", "step_underflow", "too_many_steps", "too_many_events")


def _hs(pulse_ms, area_ms):
    """The heel-strike scheme at the paper's field direction: P_L (ms), P_Area (ms)."""
    return HeelStrikePulse(PHI_M, PSI_M, area_ms / pulse_ms, pulse_ms * 1e-3)


@functools.cache
def _gait(mu, pulse_ms, area_ms, t_end=0.3):
    """A heel-strike gait from rest on the reference backend (``mu`` None: the default)."""
    p = P0 if mu is None else dataclasses.replace(P0, mu=mu)
    return simulate(p, _hs(pulse_ms, area_ms), t_end, backend="scipy")


def _sliding(modes):
    return np.asarray(modes) >= core.MODE_SA


def _ratio(F):
    return np.hypot(F[:, 0], F[:, 1]) / F[:, 2]


def _full(y):
    y = np.asarray(y, dtype=float)
    return np.concatenate([y, np.zeros(core.N_Y - y.size)])


def _rest_ratio(slope):
    """|F_t| / N of the rolling contact at REST (the friction the contact needs there)."""
    F = ReferenceModel(P0, slope).contact_force(_full(REST), core.MODE_A)
    return math.hypot(F[0], F[1]) / F[2]


def _slips(model, Y, M):
    """v_t (n, 2) of each sliding state."""
    return np.array([model.slip_velocity(y, int(m)) for y, m in zip(Y, M, strict=True)])


def _tangential_acc(model, y, mode, s, fs=None):
    """a_t = J_t q̈ + J̇_t q̇ (2) of the slide whose kinetic friction acts along the unit vector
    s (its first two entries) exactly (`ReferenceModel.slide_accel`), J_t and J̇_t q̇ from the
    kernels. ``fs``: the slide's state whose Coulomb slots it holds (by default the start
    rule's)."""
    q, qd, qdd, _ = model.slide_accel(y, mode, s[:2], fs)
    geo = mode - core.MODE_SA
    J = np.empty((3, 7))
    jd = np.empty(3)
    getattr(gk, f"contact_jacobian_{'abcdef'[geo]}").py_func(q, model.p, J)
    getattr(gk, f"contact_jdot_{'abcdef'[geo]}").py_func(q, qd.tolist(), model.p, jd)
    return J[:2] @ qdd + jd[:2]


def _cross(model, y, mode, th, fs=None):
    """c(θ) = a_t(s) × s with s = (cos θ, sin θ), and |a_t| (`_tangential_acc`)."""
    s = (math.cos(th), math.sin(th))
    a = _tangential_acc(model, y, mode, s, fs)
    return float(a[0] * s[1] - a[1] * s[0]), float(np.hypot(*a))


def _check_slow_direction(model, y, mode, s0, d, n=24):
    """d (the slow direction of the slide from y with reference direction s0) is a root of
    c(θ) = a_t(s(θ)) × s(θ) (to 1e-9 of |a_t|) and the nearest one to s0 in the scan's order: c
    keeps the sign of c(θ0) strictly between θ0 and d (n samples), and on the other side of θ0
    over the same angle less one bracket (2°). s0 is the slide's state (s0, phase), whose
    Coulomb slots every slide of the check holds."""
    fs = tuple(s0)

    def cross(th):
        return _cross(model, y, mode, th, fs)

    c, a = cross(math.atan2(d[1], d[0]))
    assert abs(c) <= 1e-9 * a
    th0 = math.atan2(s0[1], s0[0])
    delta = math.atan2(s0[0] * d[1] - s0[1] * d[0], s0[0] * d[0] + s0[1] * d[1])
    c0 = cross(th0)[0]
    if abs(delta) < 1e-12 or c0 == 0.0:
        return
    other = max(abs(delta) - math.pi / 90.0, 0.0) * (-1.0 if delta > 0.0 else 1.0)
    for w in np.linspace(0.0, 1.0, n + 2)[1:-1]:
        for th in (th0 + w * delta, th0 + w * other):
            if th != th0:
                assert cross(th)[0] * c0 > 0.0


def _slope_slide(c_f1=None, hmax=math.inf, slope=SLOPE, ratio=1.2):
    """REST on the slope with μ = (the friction REST needs) / ``ratio``, the field off: the
    robot, after its first call (the slide at t = 0), and its parameters."""
    p = dataclasses.replace(P0, mu=_rest_ratio(slope) / ratio)
    if c_f1 is not None:
        p = dataclasses.replace(p, c_f1=c_f1)
    robot = make_robot(p, slope, REST, core.MODE_A, record=True, hmax=hmax)
    robot.mask |= core.STOP_FLIGHT
    ev = robot.advance(0.05, 0.0, 0.0, 0.0)
    return robot, p, ev


# ----------------------------------------------------------------------------- 1. mu = inf
def test_infinite_mu_changes_nothing_and_a_wide_cone_never_slides():
    """mu = inf given explicitly is the default bit for bit; mu = 1e3 on the calibrated gait
    never leaves the cone (no slide), and agrees with mu = inf to the solver's tolerance."""
    default = _gait(None, 22.5, 10.0)
    explicit = _gait(math.inf, 22.5, 10.0)
    np.testing.assert_array_equal(explicit.t, default.t)
    np.testing.assert_array_equal(explicit.internal_states(), default.internal_states())
    np.testing.assert_array_equal(explicit.mode, default.mode)
    wide = _gait(1e3, 22.5, 10.0)
    assert wide.status == default.status == "ok" and len(default.impacts) >= 3
    assert not _sliding(wide.mode).any()
    assert [e[1] for e in wide.events] == [e[1] for e in default.events]
    np.testing.assert_allclose([e[0] for e in wide.events], [e[0] for e in default.events])
    a, b = wide.internal_states()[-1], default.internal_states()[-1]
    np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-7 * np.abs(b).max())
    # the calibrated gait does need friction: a cone of 0.2 would have been left
    assert np.nanmax(_ratio(default.contact_force)[default.mode < core.MODE_DS]) > 0.2


# ----------------------------------------------------------------------------- 2. slope
def test_a_slope_steeper_than_the_cone_slides_downhill_at_once():
    """The contact at REST on the slope needs |F_t| / N = ρ0; with μ = ρ0 / 1.2 it slides at
    t = 0 (from rest: the slide's phase is slow) and its contact point slips downhill
    (+X: the potential falls with X), which on flat ground (the same margin) it does not: there
    the slip is lateral alone."""
    robot, p, ev = _slope_slide()
    assert ev == "slide" and robot.t == 0.0 and robot.mode == core.MODE_SA
    s0 = robot.slip[:2]
    assert robot.slip[2] == 1.0
    assert np.hypot(*s0) == pytest.approx(1.0, abs=1e-14)
    assert s0[0] > 0.2  # along +X, downhill
    ev = robot.advance(0.05, 0.0, 0.0, 0.0)
    assert ev not in TERMINAL
    t, Y, M = robot.take_records()
    sl = _sliding(M)
    assert sl.sum() > 10 and t[sl][-1] > 5e-3
    V = _slips(ReferenceModel(p, SLOPE), Y[sl], M[sl])
    assert np.all(V[1:] @ s0 > 0.0)  # it slips on, along s0
    assert V[-1, 0] > 1e-3  # m/s, downhill
    assert simpson(V[:, 0], x=t[sl]) > 1e-5  # m of slip downhill
    # flat ground: the slip starts sideways (the platform's y), with no component along X
    flat, _, ev = _slope_slide(slope=0.0)
    assert ev == "slide" and flat.t == 0.0
    assert abs(flat.slip[0]) < 1e-12 and abs(flat.slip[1]) == pytest.approx(1.0)
    assert flat.slip[2] == 1.0


def test_a_cone_wider_than_the_slope_needs_rolls_to_the_stance_switch():
    """With μ = (the largest |F_t| / N of the no-slip roll down to the stance switch) / 0.8 the
    robot rolls as with μ = inf: no slide before the first stance switch, same states."""

    def roll(mu):
        robot = make_robot(dataclasses.replace(P0, mu=mu), SLOPE, REST, core.MODE_A, record=True)
        robot.mask |= core.STOP_FLIGHT
        ev = robot.advance(0.1, 0.0, 0.0, 0.0)
        return (ev, robot.t, *robot.take_records())

    ev_inf, t_inf, T1, Y1, M1 = roll(math.inf)
    rho = _ratio(contact_forces(P0, SLOPE, Y1, M1, np.zeros((len(M1), 3))))[M1 < core.MODE_DS]
    assert 0.2 < rho.max() < 1.0
    ev_mu, t_mu, T2, Y2, M2 = roll(rho.max() / 0.8)
    assert ev_inf == ev_mu == "impact"
    assert t_mu == pytest.approx(t_inf, abs=1e-12)
    n = len(T1) - 1  # up to the switch (the last record is the post-impact state)
    assert np.all(M2[:n] == core.MODE_A)
    np.testing.assert_allclose(Y2[:n], Y1[:n], rtol=1e-10, atol=1e-14)


def _at_rest_on_one_foot(mu, slope=SLOPE):
    """A robot at rest on leg A's inner edge (φ = 1e-3) on the slope, stopping at every slide
    and stick, and the force its rolling contact needs there."""
    y0 = _full([0.0, 0.0, 1e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    F = ReferenceModel(P0, slope).contact_force(y0, core.MODE_A)
    robot = make_robot(dataclasses.replace(P0, mu=mu), slope, y0, core.MODE_A, record=True)
    robot.mask |= core.STOP_FLIGHT
    return robot, F


def test_a_contact_that_needs_more_than_mu_at_rest_slides_against_the_force_it_lacks():
    """At rest on one foot the contact needs |F_t| / N = ρ; with μ = 0.9 ρ it slides at t = 0,
    slow (phase 1) along an s0 against the force it lacked, and the foot's contact point
    slips along s0 (turning by a few degrees within a millisecond as the speeds grow under the
    rolling friction that a loaded slide keeps); with μ = 1.1 ρ it holds."""
    _, F = _at_rest_on_one_foot(math.inf)
    need = math.hypot(F[0], F[1]) / F[2]
    robot, _ = _at_rest_on_one_foot(0.9 * need)
    assert robot.advance(0.2, 0.0, 0.0, 0.0) == "slide" and robot.t == 0.0
    assert robot.mode == core.MODE_SA and robot.slip[2] == 1.0
    s0 = robot.slip[:2].copy()
    assert np.dot(s0, -F[:2]) > 0.9 * np.hypot(*F[:2])  # nearly against the lacking force
    robot.take_records()
    assert robot.advance(1e-3, 0.0, 0.0, 0.0) == "time" and robot.mode == core.MODE_SA
    t, Y, M = robot.take_records()
    V = _slips(ReferenceModel(robot.integ.model.params, SLOPE), Y, M)
    # the contact point's slip: along s0 at first (the first 10 µs), then turning a little
    # over the first millisecond as the speeds grow
    early = t <= 1e-5
    first = simpson(V[early], x=t[early], axis=0)
    assert np.dot(first, s0) > 0.9999 * np.hypot(*first)
    slip = simpson(V, x=t, axis=0)
    assert np.dot(slip, s0) > 0.99 * np.hypot(*slip)
    assert np.hypot(*slip) > 1e-9  # m
    hold, _ = _at_rest_on_one_foot(1.1 * need)
    assert hold.advance(0.2, 0.0, 0.0, 0.0) != "slide" and hold.t > 1e-4


# ----------------------------------------------------------------------------- 3. dissipation
def _slide_calls(robot, t_stop):
    """Drive a sliding robot call by call, every friction event (a change of phase or a re-aim)
    ending a call, up to the first event that is not one. Returns the samples (t, y, the
    slide's state of the call) of the slide, the event and the robot's time."""
    robot.mask |= core.STOP_FRICTION
    rows = []
    while True:
        s = tuple(robot.slip)
        ev = robot.advance(t_stop, 0.0, 0.0, 0.0)
        t, Y, M = robot.take_records()
        if ev != "time":  # the last record is the state after the event's transition
            t, Y, M = t[:-1], Y[:-1], M[:-1]
        rows += [(tk, yk, s) for tk, yk, mk in zip(t, Y, M, strict=True) if mk >= core.MODE_SA]
        if ev != "friction":
            return rows, ev


@pytest.mark.parametrize("damping", ["off", "on"])
def test_sliding_friction_dissipates(damping):
    """Along a slide (field off), with the slide's state that each stretch integrates: fast,
    the kinetic friction is exactly against the slip, F_t · v_t <= −(1 − 1e-9) |F_t| |v_t|
    (every fast sample has |v_t| >= SLOW_HYSTERESIS · slow_slip_speed > SLIP_STOP); slow,
    F_t · v_t <= 0; the kinetic friction's work is negative. With the leg damping off too the
    energy never rises through the slide, its rate is that power plus the power of the
    rolling friction that a loaded slide keeps (Coulomb, on its slots: −c_k |q̇_k| of each
    slipping slot, none of a stuck one) at every sample, and its loss is the integrated work
    of both."""
    robot, p, ev = _slope_slide(c_f1=0.0 if damping == "off" else None, hmax=2e-4)
    assert ev == "slide"
    rows, ev = _slide_calls(robot, 0.05)
    assert ev == "impact"  # the slide ends at the stance switch
    assert len(rows) > 50
    t = np.array([r[0] for r in rows])
    assert np.all(np.diff(t) > 0.0)
    model = ReferenceModel(p, SLOPE)
    F = np.array([model.contact_force(y, core.MODE_SA, s) for _, y, s in rows])
    V = _slips(model, [r[1] for r in rows], [core.MODE_SA] * len(rows))
    v = np.hypot(V[:, 0], V[:, 1])
    power = np.einsum("ij,ij->i", F[:, :2], V)
    scale = np.hypot(F[:, 0], F[:, 1]) * v
    fast = np.array([s[2] == 0.0 for _, _, s in rows])
    assert fast.sum() > 0.5 * len(rows) and (~fast).sum() >= 5  # both phases, well sampled
    assert np.all(v[fast] >= core.SLOW_HYSTERESIS * p.slow_slip_speed * (1.0 - 1e-9))
    assert np.all(v[fast] > core.SLIP_STOP)
    assert np.all(power[fast] <= -(1.0 - 1e-9) * scale[fast])
    assert np.all(power[~fast] <= 0.0)
    assert simpson(power, x=t) < 0.0 and power.sum() < 0.0
    np.testing.assert_allclose(np.hypot(F[:, 0], F[:, 1]), p.mu * F[:, 2], rtol=1e-12)
    if damping == "on":
        return
    E = np.array([model.energy(y, core.MODE_SA) for _, y, _ in rows])
    assert np.all(np.diff(E) <= 1e-11 * np.abs(E).max())
    loss = E[0] - E[-1]
    assert loss > 1e-3 * np.abs(E).max()  # a real loss, not roundoff
    # the loaded slide keeps the foot's rolling friction (Coulomb slots of its stance pitch
    # θ1, φ and ψ): the power −c_k |q̇_k| of the slipping ones, written out (a stuck slot's
    # speed is exactly zero)
    Y = np.array([y for _, y, _ in rows])
    rolling = -sum(c * np.abs(Y[:, i]) for c, i in ((p.c_r1, 4), (p.c_r2, 6), (p.c_r2, 7)))
    assert np.all(rolling <= 0.0) and -simpson(rolling, x=t) > 0.1 * loss
    power = power + rolling
    np.testing.assert_allclose(-simpson(power, x=t), loss, rtol=1e-4)
    # pointwise: dE/dt along the flow (a central difference) is the friction power, to the
    # difference's roundoff (a few ulps of E over 2h)
    h = 1e-6
    roundoff = 1e-15 * np.abs(E).max() / h
    for k in range(1, len(rows), 7):
        _, y, s = rows[k]
        d = h * model.derivative(y, core.MODE_SA, s)
        rate = (model.energy(y + d, core.MODE_SA) - model.energy(y - d, core.MODE_SA)) / (2 * h)
        assert rate == pytest.approx(power[k], rel=1e-5, abs=1e-9 * scale.max() + roundoff)


def _paradox_robot(record=False):
    """The robot at `PARADOX` (μ = 0.25, rolling on c, field off), stopping at every slide and
    stick."""
    robot = make_robot(dataclasses.replace(P0, mu=0.25), 0.0, PARADOX, core.MODE_C, record=record)
    robot.mask |= core.STOP_FLIGHT
    return robot


@pytest.mark.parametrize("case", ["slope", "paradox"])
def test_a_slide_from_rest_starts_slow_and_switches_phase_at_its_speeds(case):
    """A slide from rest (the slope's at t = 0; the paradox state's about 0.1 ms on, which
    slows down again and sticks) starts slow (phase 1) with s0 the consistent direction
    (a_t(s0) = α s0, α > 0, λ > 0); it turns fast exactly where |v_t| reaches slow_slip_speed
    (|v_t| there to 1e-9, s0 := v_t / |v_t|) and slow exactly where |v_t| falls to
    SLOW_HYSTERESIS times it (likewise); a fast slide is re-aimed only where its slip turns
    90° from s0; between the events the speeds stay in their phase's range; in the slow phase
    the friction direction is the root of a_t(s) × s nearest s0 (`_check_slow_direction`) and
    the slip along it stays >= 0, reaching 0 at the stick. The friction events that keep s0 and
    the phase are those of the slide's Coulomb slots (the paradox's slide has one)."""
    if case == "slope":
        robot, p, ev = _slope_slide()
        model = ReferenceModel(p, SLOPE)
        t_stop, last, slide = 0.05, "impact", core.MODE_SA
    else:
        robot = _paradox_robot(record=True)
        p = robot.integ.model.params
        model = ReferenceModel(p)
        ev = robot.advance(0.1, 0.0, 0.0, 0.0)
        t_stop, last, slide = 0.1, "stick", core.MODE_SC
    assert ev == "slide" and robot.mode == slide
    robot.take_records()
    v_s, v_down = p.slow_slip_speed, core.SLOW_HYSTERESIS * p.slow_slip_speed
    s = robot.slip.copy()
    assert s[2] == 1.0 and np.hypot(*model.slip_velocity(robot.y, robot.mode)) == 0.0
    np.testing.assert_allclose(s, model.slide_start(robot.y, robot.mode), rtol=0, atol=1e-15)
    if case == "slope":  # outside the cone at once: a consistent slide that accelerates
        a = _tangential_acc(model, robot.y, robot.mode, s, s)
        assert a @ s[:2] > 0.0 and abs(a[0] * s[1] - a[1] * s[0]) <= 1e-9 * np.hypot(*a)
        assert model.slide_accel(robot.y, robot.mode, s[:2], s)[3] > 0.0
    else:  # leaving the cone: a slide from a_t = 0 (to roundoff), λ > 0
        a = _tangential_acc(model, robot.y, robot.mode, s, s)
        assert np.hypot(*a) <= 1e-9 and model.slide_accel(robot.y, robot.mode, s[:2], s)[3] > 0.0
    robot.mask |= core.STOP_FRICTION
    events, n_slow, n_slots = [], 0, 0
    while True:
        s = robot.slip.copy()
        slots = model.slide_state(robot.y, robot.mode, tuple(s))[3:]
        ev = robot.advance(t_stop, 0.0, 0.0, 0.0)
        _, Y, M = robot.take_records()
        pre = Y[-2] if ev != "time" else Y[-1]  # the state at the event, before its transition
        for k, y in enumerate(Y[:-1] if ev != "time" else Y):
            assert M[k] == slide
            w = model.slip_velocity(y, slide)
            speed = np.hypot(*w)
            if s[2] == 0.0:
                assert speed >= v_down * (1.0 - 1e-9) and w @ s[:2] >= -1e-12 * speed
            else:
                assert speed <= v_s * (1.0 + 1e-9)
                d = model.friction_direction(y, slide, tuple(s))
                assert w @ d >= -1e-9 * v_s
                if k % 5 == 0 or k == len(Y) - 2:
                    _check_slow_direction(model, y, slide, s, d)
                    n_slow += 1
        if ev != "friction":
            break
        if np.array_equal(robot.slip, s):  # a slot event: the slots change, s0 and phase go on
            assert tuple(robot.integ.fs[3:]) != slots
            n_slots += 1
            continue
        vt = model.slip_velocity(robot.y, robot.mode)
        events.append((s, vt, robot.slip.copy()))
    assert ev == last and n_slow >= 2
    assert n_slots >= (1 if case == "paradox" else 0)
    s_last = s  # the state of the last stretch
    phases = [(s[2], s_new[2]) for s, _, s_new in events]
    assert phases[0] == (1.0, 0.0)  # the first change: slow to fast
    for s, vt, s_new in events:
        speed = np.hypot(*vt)
        np.testing.assert_allclose(s_new[:2], vt / speed, rtol=0, atol=1e-15)
        if s[2] == 1.0:  # slow -> fast at slow_slip_speed
            assert s_new[2] == 0.0 and speed == pytest.approx(v_s, rel=1e-9)
        elif s_new[2] == 1.0:  # fast -> slow at SLOW_HYSTERESIS · slow_slip_speed
            assert speed == pytest.approx(v_down, rel=1e-9)
        else:  # a re-aim of a fast slide: the slip at 90° from s0
            assert abs(vt @ s[:2]) <= 1e-9 * speed
    if case == "paradox":  # it slowed down, and stuck where its slip along d reached zero
        assert (0.0, 1.0) in phases and s_last[2] == 1.0
        w = model.slip_velocity(pre, slide)
        d = model.friction_direction(pre, slide, tuple(s_last))
        assert abs(w @ d) <= 1e-9 * v_s
        assert robot.mode == core.MODE_C


# ----------------------------------------------------------------------------- 4. the cone
def test_the_contact_force_stays_in_the_cone_along_a_sliding_gait():
    """P_L = 5 ms pulses (P_Area = 10 ms) with μ = 0.5: the robot slides at times; sliding,
    |F_t| = μ N (up to roundoff: s0 is a unit vector) and F is Newton's law of the sliding q̈;
    rolling, |F_t| <= μ N, but at the instants where the contact leaves the cone (a new pulse
    at a stance switch), where the next record, at the same time, slides; every impact's
    impulse lies in the cone."""
    mu = 0.5
    tr = _gait(mu, 5.0, 10.0)
    assert tr.status == "ok"
    F, M, t = tr.contact_force, tr.mode, tr.t
    sl = _sliding(M)
    starts = np.flatnonzero(sl[1:] & ~sl[:-1])
    assert sl.sum() > 50 and len(starts) >= 2  # slip episodes, each well resolved
    ratio = _ratio(F)
    np.testing.assert_allclose(ratio[sl], mu, rtol=1e-12)
    assert np.all(F[sl, 2] > 0.0)
    roll = M < core.MODE_DS
    out = np.flatnonzero(roll & (ratio > mu * (1.0 + 1e-9)))
    slides = {e[0] for e in tr.events if e[1] == "slide"}
    for k in out:  # only a state that slides at once: the next record slides
        assert k + 1 < len(M) and sl[k + 1] and t[k] in slides
    assert len(out) <= len(slides)
    lam = tr.impacts.impulse
    assert len(lam) >= 2
    assert np.all(np.hypot(lam[:, 0], lam[:, 1]) <= mu * lam[:, 2] * (1.0 + 1e-9))
    model = ReferenceModel(dataclasses.replace(P0, mu=mu))
    Y, B = tr.internal_states(), tr.field
    for k in np.flatnonzero(sl)[::25]:
        model.set_field_vector(B[k])
        s0 = model.slide_start(Y[k], int(M[k]))
        np.testing.assert_allclose(
            _newton_force(model, Y[k], int(M[k]), s0), F[k], rtol=1e-8, atol=1e-10 * F[k, 2]
        )


# ----------------------------------------------------------------------------- 5. impacts
def test_impacts_respect_the_cone():
    """The stance switches of the no-slip gait (P_L = 5 ms, P_Area = 4 ms) have impulses outside
    the cone of μ = 0.1. Each replayed with μ = 0.1 from a rolling state before it (field off
    there): the robot slides into the switch, and its impact is a sliding one, onto the slide
    of the new foot, with its impulse on the cone's surface and no normal velocity after it;
    the new slide's s0 is the slip's direction, fast or slow by the slip's speed."""
    mu = 0.1
    free = _gait(None, 5.0, 4.0)
    imp = free.impacts
    single = np.array([k == "impact" for k in imp.kind])
    assert single.sum() >= 5
    lam = imp.impulse[single]
    assert np.all(np.hypot(lam[:, 0], lam[:, 1]) > 2.0 * mu * lam[:, 2])
    p = dataclasses.replace(P0, mu=mu)
    model = ReferenceModel(p)
    Y, M, T, B = free.internal_states(), free.mode, free.t, free.field
    for t_imp in imp.t[single]:
        k = np.flatnonzero((T <= t_imp - 2e-4) & (M < core.MODE_DS))[-1]
        assert np.all(B[(T >= T[k]) & (T < t_imp)] == 0.0)  # the field is off before it
        robot = make_robot(p, 0.0, Y[k], int(M[k]))
        robot.mask |= core.STOP_FLIGHT
        events = []
        while not events or events[-1] not in ("impact", "time", *TERMINAL):
            events.append(robot.advance(t_imp - T[k] + 1e-3, 0.0, 0.0, 0.0))
        assert events[-1] == "impact" and "slide" in events
        new = core.MODE_B if M[k] in (core.MODE_A, core.MODE_C) else core.MODE_A
        assert robot.mode == core.MODE_SA + new
        Lam = robot.impact_detail()
        assert Lam[2] > 0.0
        np.testing.assert_allclose(np.hypot(Lam[0], Lam[1]), mu * Lam[2], rtol=1e-12)
        np.testing.assert_array_equal(robot.multipliers[-1], Lam)
        q = model.coordinates(robot.y, robot.mode)
        qd = model.velocities(robot.y, robot.mode, q)
        J = model.contact_jacobian(new, q)
        assert abs(J[2] @ qd) <= 1e-12 * np.abs(J[:, 4:] @ qd[4:]).max()
        vt = J[:2] @ qd
        assert np.hypot(*vt) > core.SLIP_STOP
        assert robot.slip[2] == (0.0 if np.hypot(*vt) > p.slow_slip_speed else 1.0)
        np.testing.assert_allclose(robot.slip[:2], vt / np.hypot(*vt), rtol=0, atol=1e-14)


# ----------------------------------------------------------------------------- 6. mirror
def test_slip_episodes_are_mirror_symmetric():
    """A ↔ B: the mirrored start under the mirrored field (φ_m, ψ_m -> −φ_m, −ψ_m), on a slope,
    slides, switches edge while sliding and sticks as the mirror image."""
    p = dataclasses.replace(P0, mu=0.3)
    runs = []
    for sign in (1.0, -1.0):
        sched = PiecewiseConstant([0.0, 5e-3], [[2.0, sign * PHI_M, sign * PSI_M], [0.0, 0.0, 0.0]])
        y0 = np.array(REST[:8]) if sign > 0 else mirror(_full(REST))[:8]
        runs.append(
            simulate(p, sched, 0.025, 0.05, initial=y0, backend="scipy", rtol=1e-11, atol=1e-13)
        )
    a, b = runs
    names = [e[1] for e in a.events]
    assert "slide" in names and "stick" in names
    assert names == [e[1] for e in b.events]
    np.testing.assert_allclose([e[0] for e in a.events], [e[0] for e in b.events], atol=1e-9)

    def visits(tr):  # the contact states in their order (the steps within may differ)
        m = tr.mode.tolist()
        return [x for i, x in enumerate(m) if i == 0 or x != m[i - 1]]

    assert {core.MODE_SA, core.MODE_SC} <= set(visits(a))
    assert [MIRROR_MODE[m] for m in visits(a)] == visits(b)
    Ya, Yb = a.internal_states(), b.internal_states()
    scale = np.abs(Yb).max(axis=0) + 1e-12
    for ts in [e[0] for e in a.events] + [a.t[-1]]:  # the states after each event, the end
        ka = np.flatnonzero(np.abs(a.t - ts) <= 1e-9)[-1]
        kb = np.flatnonzero(np.abs(b.t - ts) <= 1e-9)[-1]
        assert MIRROR_MODE[int(a.mode[ka])] == int(b.mode[kb])
        assert (np.abs(mirror(Ya[ka]) - Yb[kb]) / scale).max() <= 1e-6


# ----------------------------------------------------------------------------- 7. stick
def test_a_decelerating_slide_sticks_inside_the_cone():
    """The sliding gait of the cone test: each stick ends a slide whose slip rose above
    slow_slip_speed (fast) and fell below SLOW_HYSTERESIS times it (slow) to a small fraction of
    its peak; the rolling contact after it is inside the cone."""
    mu = 0.5
    tr = _gait(mu, 5.0, 10.0)
    sticks = [e[0] for e in tr.events if e[1] == "stick"]
    assert len(sticks) >= 2
    model = ReferenceModel(dataclasses.replace(P0, mu=mu))
    Y, M, F, t = tr.internal_states(), tr.mode, tr.contact_force, tr.t
    for ts in sticks:
        at = np.flatnonzero(t == ts)
        pre = [k for k in at if M[k] >= core.MODE_SA][-1]
        post = at[-1]
        assert M[post] == M[pre] - core.MODE_SA  # the rolling state of the slide's geometry
        first = pre
        while first > 0 and M[first - 1] == M[pre]:
            first -= 1
        V = np.hypot(*_slips(model, Y[first : pre + 1], M[first : pre + 1]).T)
        assert V.max() > model.v_slow
        assert V[-1] < core.SLOW_HYSTERESIS * model.v_slow
        assert V[-1] < 0.1 * V.max()
        assert math.hypot(F[post, 0], F[post, 1]) <= mu * F[post, 2] * (1.0 + 1e-9)
        np.testing.assert_array_equal(Y[post, core.N_YC :], 0.0)


# ----------------------------------------------------------------------------- 8. paradox
#: A state of the 5 ms heel-strike gait (P_Area = 10 ms) with μ = 0.25 at t = 0.2261 s (the
#: compiled core's run, 9 digits), rolling on the sole of A (contact state c), field off: about
#: 95 µs later its contact leaves the cone, and no slide is consistent there.
PARADOX = [
    4.92314895e-02,
    -4.76143039e-01,
    8.21183559e-01,
    -1.53362124e-01,
    -8.96578820e00,
    4.37465011e-01,
    1.04441303e01,
    1.59882251e01,
    -1.02652137e-02,
    -3.12970978e-03,
]


def test_a_former_stick_slip_paradox_slides_and_sticks_once():
    """Where the rolling contact needs more than μ and a slide without the foot's rolling
    friction decelerated at once (stick and slip alternated at one instant, until MAX_STICKS
    sticks ended the run with "too_many_events"), the loaded slide that keeps the rolling
    friction (here exact Coulomb friction on its slots) is consistent: the foot slides
    (within 1 ms of the start; slow,
    then fast for tens of ms, then slow again), sticks once, and the run goes on."""
    robot = _paradox_robot()
    events = []
    while not events or events[-1][0] not in ("time", *TERMINAL):
        events.append((robot.advance(0.06, 0.0, 0.0, 0.0), robot.t))
    assert [e for e, _ in events] == ["slide", "stick", "time"]
    assert 5e-5 < events[0][1] < 1e-3 and events[1][1] > events[0][1] + 1e-2
    assert robot.integ.sticks == 0


def test_stick_chatter_at_one_instant_ends_the_run():
    """The guard against stick-slip chatter (`_Integrator._transition`): a slide that stops and
    sticks again and again within STICK_CHATTER counts its sticks, and the stick after
    MAX_STICKS such ones ends the run with EV_FAIL_EVENTS; sticks further apart reset the
    count."""
    p = dataclasses.replace(P0, mu=0.5)
    y = _full(REST)
    integ = make_robot(p, 0.0, y, core.MODE_A).integ
    out = [integ._transition(y.copy(), core.MODE_SA, 0.1, 4)[0] for _ in range(core.MAX_STICKS + 2)]
    assert out[: core.MAX_STICKS + 1] == [core.EV_STICK] * (core.MAX_STICKS + 1)
    assert out[-1] == core.EV_FAIL_EVENTS
    integ.sticks, integ.t_stick = 0, -math.inf
    for k in range(core.MAX_STICKS + 5):
        assert integ._transition(y.copy(), core.MODE_SA, 0.1 + 1e-6 * k, 4)[0] == core.EV_STICK
    assert integ.sticks == 0


# ----------------------------------------------------------------------------- 9. Painlevé
def test_a_painleve_slide_fails_loudly():
    """A slide whose friction direction lifts the contact's normal response (J_n M⁻¹ Gᵀ <= 0
    with G = J_n − μ s0ᵀ J_t) has no solution: the dynamics raise DynamicsError, and a robot
    started there ends its call with "non_finite" instead of integrating a nan."""
    y = _full(REST)
    q = ReferenceModel(P0).coordinates(y, core.MODE_A)
    qd = ReferenceModel(P0).velocities(y, core.MODE_A, q)
    y[core.I_DX : core.I_DY + 1] = qd[4:6]  # the slide at rest (v_t = 0)
    M, J = np.empty((7, 7)), np.empty((3, 7))
    gk.mass_matrix.py_func(q, P0.to_array(), M)
    gk.contact_jacobian_a.py_func(q, P0.to_array(), J)
    A = J @ np.linalg.solve(M, J.T)
    c = A[2, :2]  # J_n M⁻¹ J_tᵀ: w = A_nn − μ s0 · c
    s0 = tuple(c / np.hypot(*c))
    mu = 2.0 * A[2, 2] / np.hypot(*c)  # w = −A_nn
    p = dataclasses.replace(P0, mu=mu)
    model = ReferenceModel(p)
    with pytest.raises(DynamicsError, match="Painlev"):
        model.kkt(y, core.MODE_SA, (*s0, 1.0))
    robot = make_robot(p, 0.0, y, core.MODE_SA)
    robot.slip = np.array([*s0, 1.0])
    assert robot.advance(0.01, 0.0, 0.0, 0.0) == "non_finite"
    assert np.all(np.isfinite(robot.y))
    # the counterpart: against the other way the same slide is fine
    _, _, qdd, lam = model.kkt(y, core.MODE_SA, (-s0[0], -s0[1], 1.0))
    assert np.all(np.isfinite(qdd)) and lam[0] > 0.0


# ----------------------------------------------------------------------------- start rule
def _consistent_slides(model, y, mode, n=3600):
    """Every direction s with a_t(s) = α s, α > 0, λ > 0 of the slide from y: the roots of
    a_t × s on a fine grid of the circle, each refined by brentq, with a_t from the KKT
    system of the slide along s (`_tangential_acc`, not the Delassus form of the start rule),
    each holding the Coulomb slots that the start rule holds."""

    def cross(th):
        s = (math.cos(th), math.sin(th), 1.0)
        try:
            a = _tangential_acc(model, y, mode, s)
        except DynamicsError:
            return math.nan
        return a[0] * s[1] - a[1] * s[0]

    th = np.linspace(-math.pi, math.pi, n + 1)
    c = np.array([cross(x) for x in th])
    out = []
    for k in np.flatnonzero(np.isfinite(c[:-1]) & np.isfinite(c[1:]) & (c[:-1] * c[1:] < 0.0)):
        root = brentq(cross, th[k], th[k + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps)
        s = np.array([math.cos(root), math.sin(root)])
        a = _tangential_acc(model, y, mode, (*s, 1.0))
        lam = model.slide_accel(y, mode, s)[3]
        if a @ s > 0.0 and lam > 0.0:
            out.append(s)
    return out


@pytest.mark.parametrize("ratio", [10.0, 3.0, 1.2, 1.02])
def test_the_start_direction_is_the_consistent_slide_nearest_the_lacking_force(ratio):
    """From rest (μ = ρ0 / ratio on the slope) the slide starts, phase 1, along an s0 with
    a_t = α s0, α > 0 and λ > 0: its friction opposes the slip it starts; of all such
    directions (found here on a fine grid from the KKT system of the slide) it is the one
    nearest −F_t / |F_t| of the rolling contact, the force that the rolling contact lacked."""
    p = dataclasses.replace(P0, mu=_rest_ratio(SLOPE) / ratio)
    model = ReferenceModel(p, SLOPE)
    y = _full(REST)
    F = model.contact_force(y, core.MODE_A)
    guess = -F[:2] / np.hypot(*F[:2])
    model.slide_from_rolling(y, core.MODE_A)
    start = model.slide_start(y, core.MODE_SA)
    assert start[2] == 1.0
    s0 = np.array(start[:2])
    assert np.hypot(*s0) == pytest.approx(1.0, abs=1e-14)
    a = _tangential_acc(model, y, core.MODE_SA, start)
    assert float(a @ s0) > 0.0
    assert abs(a[0] * s0[1] - a[1] * s0[0]) <= 1e-9 * np.hypot(*a)
    assert model.kkt(y, core.MODE_SA, start)[3][0] > 0.0
    roots = _consistent_slides(model, y, core.MODE_SA)
    assert roots
    nearest = max(roots, key=lambda s: s @ guess)
    np.testing.assert_allclose(s0, nearest, rtol=0, atol=1e-10)


def test_the_start_rule_follows_a_slip_above_slip_stop():
    """A slide whose slip exceeds slow_slip_speed starts fast (phase 0) along the slip; one
    whose slip lies in (SLIP_STOP, slow_slip_speed] starts slow (phase 1) along the slip, its
    friction then along the slow direction nearest it; at or below SLIP_STOP it starts slow by
    the rule from rest, in the consistent direction of its state."""
    p = dataclasses.replace(P0, mu=_rest_ratio(SLOPE) / 1.2)
    model = ReferenceModel(p, SLOPE)
    y = _full(REST)
    model.slide_from_rolling(y, core.MODE_A)
    d = np.array([0.6, -0.8])
    v_s = p.slow_slip_speed
    for speed, phase in ((2.0 * core.SLIP_STOP, 1.0), (0.5 * v_s, 1.0), (2.0 * v_s, 0.0)):
        ys = y.copy()
        ys[core.I_DX : core.I_DY + 1] += speed * d  # v_t moves one for one with Ẋ, Ẏ
        vt = model.slip_velocity(ys, core.MODE_SA)
        s = model.slide_start(ys, core.MODE_SA)
        assert s[2] == phase
        np.testing.assert_allclose(s[:2], vt / np.hypot(*vt), rtol=0, atol=1e-15)
        f = model.friction_direction(ys, core.MODE_SA, s)
        if phase == 0.0:
            assert f == (vt[0] / np.hypot(*vt), vt[1] / np.hypot(*vt))  # exactly the slip's
        else:
            _check_slow_direction(model, ys, core.MODE_SA, s, f)
    ys = y.copy()
    ys[core.I_DX : core.I_DY + 1] += 0.5 * core.SLIP_STOP * d
    s = model.slide_start(ys, core.MODE_SA)
    assert s[2] == 1.0
    a = _tangential_acc(model, ys, core.MODE_SA, s)
    assert abs(a[0] * s[1] - a[1] * s[0]) <= 1e-9 * np.hypot(*a) and a @ s[:2] > 0.0


# ----------------------------------------------------------------------------- carried s0
def test_the_slide_state_is_carried_across_calls():
    """A slide split into calls carries its state (s0 and phase, `ReferenceRobot.slip`): a
    call that starts in a slide goes on along the carried s0, in its phase, and the split run
    agrees with the one in a single call; a call that ends off a slide clears it."""
    robot, p, _ = _slope_slide()
    start = robot.slip.copy()
    assert start[2] == 1.0
    # early in the slow phase (|v_t| < SLIP_STOP for a while) the next call goes on in the
    # carried state, which the start rule at its own state would not give to the last bit
    assert robot.advance(1e-6, 0.0, 0.0, 0.0) == "time"
    model = ReferenceModel(p, SLOPE)
    assert np.hypot(*model.slip_velocity(robot.y, robot.mode)) < core.SLIP_STOP
    np.testing.assert_array_equal(robot.slip, start)
    assert model.slide_start(robot.y, robot.mode) != tuple(start)
    t_end = 4e-3
    assert robot.advance(t_end, 0.0, 0.0, 0.0) == "time" and robot.mode == core.MODE_SA
    assert robot.slip[2] == 0.0  # fast by now
    split, _, _ = _slope_slide()
    phases = []
    for t_stop in np.linspace(1e-3, t_end, 4):
        assert split.advance(t_stop, 0.0, 0.0, 0.0) == "time"
        assert split.mode == core.MODE_SA
        phases.append(split.slip[2])
    assert phases[0] == 1.0 and phases[-1] == 0.0  # slow at 1 ms, fast later (one switch)
    assert phases == sorted(phases, reverse=True)
    scale = np.abs(robot.y).max()
    np.testing.assert_allclose(split.y, robot.y, rtol=1e-8, atol=1e-10 * scale)
    np.testing.assert_allclose(split.slip, robot.slip, rtol=0, atol=1e-8)
    while core.MODE_SA <= robot.mode < core.MODE_DSS:  # on to the end of the slide
        ev = robot.advance(0.1, 0.0, 0.0, 0.0)
        assert ev not in TERMINAL
        assert (np.hypot(*robot.slip[:2]) > 0.0) == (robot.mode >= core.MODE_SA)
    # it ends in double support, which cannot hold on this slope: it slides on both feet,
    # whose states are carried instead
    assert robot.mode == core.MODE_DSS and robot.t < 0.1
    assert np.abs(robot.slip).max() > 0.0


# ----------------------------------------------------------------------------- Coulomb slots
#: every event of a run ends a call: the slide's state (s0, phase and its slots) is constant
#: within each
_ALL_STOPS = core.STOP_FLIGHT | core.STOP_FRICTION | core.STOP_EDGE


def _slot_coords(mode):
    """The q indices of the slots 0, 1, 2 of a rolling or sliding state on a geometry a..f:
    the stance leg's pitch (θ1 on a, c, e; θ2 on b, d, f), φ, ψ."""
    geo = mode - core.MODE_SA if mode >= core.MODE_SA else mode
    return (0 if geo in (core.MODE_A, core.MODE_C, core.MODE_E) else 1, 2, 3)


@functools.cache
def _slot_run(mu, c_f1=None, hmax=math.inf, t_stop=0.1):
    """REST on the slope with the field off, every event ending a call, up to double support (or
    t_stop): the model and, per call, (start mode, start state, the state it integrates, event,
    t, Y, M, the integrator's state after it). The integrated state is rebuilt at the call's
    start as `advance` does: the rolling friction state from the velocities, a slide's by the
    start rule or, carried (s0, phase), with its slots from the velocities and the release rule
    (`ReferenceModel.slide_state`)."""
    p = dataclasses.replace(P0, mu=mu)
    if c_f1 is not None:
        p = dataclasses.replace(p, c_f1=c_f1)
    robot = make_robot(p, SLOPE, REST, core.MODE_A, record=True, hmax=hmax)
    robot.mask |= _ALL_STOPS
    model = ReferenceModel(p, SLOPE)
    calls = []
    while True:
        y0, m0, slip = robot.y.copy(), robot.mode, tuple(robot.slip)
        if m0 >= core.MODE_SA:
            fs = model.slide_state(y0, m0, slip if slip[0] or slip[1] else None)
        else:
            fs = model.friction_state(y0, m0)
        ev = robot.advance(t_stop, 0.0, 0.0, 0.0)
        t, Y, M = robot.take_records()
        calls.append((m0, y0, fs, ev, robot.t, t, Y, M, tuple(robot.integ.fs)))
        if ev in ("time", "double_support_enter", *TERMINAL):
            return model, calls


def _slide_samples(calls):
    """(call index, record index, y, mode, the call's slide state, last) of every record that a
    slide integrates (not the state after a call's event), ``last`` for the one at the event."""
    out = []
    for i, (m0, _, fs, ev, _, t, Y, M, _) in enumerate(calls):
        if m0 < core.MODE_SA:
            continue
        n = len(t) if ev == "time" else len(t) - 1
        for k in range(n):
            assert M[k] == m0
            out.append((i, k, Y[k], m0, fs, ev != "time" and k == n - 1))
    return out


def _slot_events(calls):
    """The calls in a slide that end with an event of its slots: a friction event that keeps s0
    and the phase and changes the slots. (call index, slots before, slots after)."""
    out = []
    for i, (m0, _, fs, ev, _, _, _, M, fs_end) in enumerate(calls):
        if m0 >= core.MODE_SA and ev == "friction" and M[-1] == m0 and fs_end[:3] == fs[:3]:
            assert fs_end[3:] != fs[3:]
            out.append((i, fs[3:], fs_end[3:]))
    return out


def _friction_residual(model, y, mode, fs):
    """r = M q̈ + h − Jᵀ F − Q_d (7) at a slide state (field off): the generalized force of the
    foot's rolling friction, from the kernels, with q̈ of the reference's dynamics, F its
    contact force (−μ λ d, λ) and Q_d the leg damping; and the scale of the terms."""
    q, qd, qdd, _ = model.kkt(y, mode, fs)
    F = model.contact_force(y, mode, fs)
    p = model.params
    M, h, J = np.empty((7, 7)), np.empty(7), np.empty((3, 7))
    gk.mass_matrix.py_func(q, model.p, M)
    gk.bias.py_func(q, qd.tolist(), model.p, model.beta, h)
    getattr(gk, f"contact_jacobian_{'abcdef'[mode - core.MODE_SA]}").py_func(q, model.p, J)
    assert p.leg_damping == "absolute"
    damping = np.zeros(7)
    damping[:2] = -p.c_f1 * qd[:2]
    terms = (M @ qdd, h, J.T @ F, damping)
    return M @ qdd + h - J.T @ F - damping, max(float(np.abs(x).max()) for x in terms)


def test_a_slides_coulomb_slots_hold_within_their_limits_and_slip_against_their_speeds():
    """REST on the slope with μ = 0.2 (field off): it rolls with ψ stuck, leaves the cone and
    slides on with ψ stuck, switches stance while sliding, and its slots come to rest in the
    slides (events of the slots: at least 3), to double support. At every sample of a slide,
    in the state it integrates: the generalized force of the rolling
    friction (Newton's residual from the kernels, `_friction_residual`) is −c_k σ_k exactly on
    each slipping slot, whose σ_k = sgn(q̇_k) (at the event that stops it q̇_k is zero to
    roundoff), and the holding torque τ_k on each stuck one, whose speed and acceleration are
    exactly 0 and |τ_k| <= c_k (1 + 1e-9); nothing on the other coordinates. At each slot
    event one slot changes, at zero speed: one that came to rest sticks where its holding
    torque is within c_k (at least once), else slips back with −sgn(τ_k) (the release rule; at
    least once); one that breaks away reached |τ_k| = c_k and slips with −sgn(τ_k). The slots
    are not carried across calls: the velocities give them back (the state after each event
    is the one the next call starts from)."""
    model, calls = _slot_run(0.2)
    assert calls[-1][3] == "double_support_enter"
    coef = model.slot_coef
    samples = _slide_samples(calls)
    n_stuck = n_slip = 0
    for _, _, y, mode, fs, last in samples:
        assert len(fs) == 6
        r, scale = _friction_residual(model, y, mode, fs)
        qdd = model.derivative(y, mode, fs)
        tau = model.holding_forces(y, mode, fs)
        expected = np.zeros(7)
        for k, j in enumerate(_slot_coords(mode)):
            sk = fs[3 + k]
            if sk == 0.0:
                n_stuck += 1
                assert y[4 + j] == 0.0 and qdd[4 + j] == 0.0
                assert abs(tau[k]) <= coef[k] * (1.0 + 1e-9)
                expected[j] = tau[k]
            else:
                n_slip += 1
                assert tau[k] == 0.0
                v = y[4 + j]
                assert np.sign(v) == sk or (last and abs(v) <= 1e-12)
                expected[j] = -coef[k] * sk
        np.testing.assert_allclose(r, expected, rtol=0, atol=1e-9 * scale)
    assert n_stuck >= 10 and n_slip >= 10
    # the slot events: a slipping slot that comes to rest sticks where it can hold, else slips
    # back at once (the release rule); a stuck one breaks away (`test_a_stuck_slot_of_a_...`)
    events = _slot_events(calls)
    kinds = []
    for i, before, after in events:
        _, _, fs, _, _, _, Y, M, fs_end = calls[i]
        pre, post, mode = Y[-2], Y[-1], int(M[-1])
        changed = [k for k in range(3) if before[k] != after[k]]
        assert len(changed) == 1
        k = changed[0]
        j = _slot_coords(mode)[k]
        assert post[4 + j] == 0.0  # at its event a slot's speed is zero
        if before[k] == 0.0:  # broke away: |τ_k| reached c_k, it slips against τ_k
            tau = model.holding_forces(pre, mode, fs)[k]
            assert abs(tau) >= coef[k] * (1.0 - 1e-9) and after[k] == -np.sign(tau)
            kinds.append("break")
            continue
        assert abs(pre[4 + j]) <= 1e-12  # came to rest
        held = fs_end[:3] + tuple(0.0 if m == k else after[m] for m in range(3))
        tau = model.holding_forces(post, mode, held)[k]
        if after[k] == 0.0:  # it holds
            assert abs(tau) <= coef[k]
            kinds.append("stick")
        else:  # it cannot: released against its holding torque, the way it came from
            assert abs(tau) > coef[k] and after[k] == -np.sign(tau) == -before[k]
            kinds.append("reversal")
    assert kinds.count("stick") >= 1 and kinds.count("reversal") >= 1
    # the velocities give the slots back: the next call in the same slide starts in the state
    # the event left
    n_back = 0
    for prev, nxt in itertools.pairwise(calls):
        if prev[3] == "friction" and nxt[0] >= core.MODE_SA and prev[7][-1] == nxt[0]:
            assert nxt[2] == prev[8]
            n_back += 1
    assert n_back >= len(events)


def test_a_slides_energy_loss_is_the_work_of_its_kinetic_friction_and_its_slots():
    """The run of the slot test (μ = 0.2) with the leg damping off (field off): through every
    slide stretch (each call; its slots, s0 and phase constant) the energy never rises, and
    over the slides the energy lost is the work of the kinetic friction, F_t · v_t, and of the
    slots, −c_k |q̇_k| of each slipping one (a stuck one's speed is exactly 0), integrated
    call by call, to 1e-3 relative; the slots' share is a real part of it."""
    model, calls = _slot_run(0.2, c_f1=0.0, hmax=2e-4)
    assert calls[-1][3] == "double_support_enter"
    assert len(_slot_events(calls)) >= 3
    p = model.params
    loss = kinetic = slots = 0.0
    n = 0
    for prev, (m0, _, fs, ev, _, t, Y, M, _) in itertools.pairwise(calls):
        if m0 < core.MODE_SA:
            continue
        # the call starts from the state its predecessor left (the record after its event)
        keep = len(t) if ev == "time" else len(t) - 1
        T = np.concatenate([[prev[5][-1]], t[:keep]])
        Ys = np.vstack([prev[6][-1], Y[:keep]])
        assert prev[7][-1] == m0 and np.all(M[:keep] == m0) and np.all(np.diff(T) > 0.0)
        E = np.array([model.energy(y, m0) for y in Ys])
        assert np.all(np.diff(E) <= 1e-11 * np.abs(E).max())
        F = np.array([model.contact_force(y, m0, fs) for y in Ys])
        V = _slips(model, Ys, [m0] * len(Ys))
        j = _slot_coords(m0)
        c = model.slot_coef
        P_slots = -sum(c[k] * np.abs(Ys[:, 4 + j[k]]) for k in range(3))
        loss += E[0] - E[-1]
        kinetic += simpson(np.einsum("ij,ij->i", F[:, :2], V), x=T)
        slots += simpson(P_slots, x=T)
        n += len(T)
    assert n > 100 and p.c_f1 == 0.0
    assert loss > 0.0 and kinetic < 0.0 and slots < -0.05 * loss
    assert -(kinetic + slots) == pytest.approx(loss, rel=1e-3)


def test_a_slide_from_rolling_takes_over_its_stuck_slots_and_its_contact_force():
    """REST on the slope with μ = 0.25 (field off) rolls with ψ stuck until its contact force
    leaves the cone (|F_t| = μ N there, to 1e-9): the slide starts with the rolling state's
    slots (ψ stuck, θ1 and φ slipping as they were), its first record holds them (the next
    call rebuilds the same state from the velocities, ψ̇ = 0 exactly), and the contact force is
    continuous across the start: the rolling force just before and the slide's just after
    agree to 1e-6 of m g, and so do ψ's holding torques (to 1e-6 of c_r2)."""
    model, calls = _slot_run(0.25)
    m0, _, fs_roll, ev, t_slide, t, Y, M, fs_slide = calls[0]
    assert m0 == core.MODE_A and ev == "slide" and t_slide > 0.01
    assert fs_roll == (1.0, -1.0, 0.0)  # rolling: θ1 and φ slip, ψ is stuck
    assert M[-2] == core.MODE_A and M[-1] == core.MODE_SA and t[-2] == t[-1] == t_slide
    pre, post = Y[-2], Y[-1]
    assert fs_slide[3:] == fs_roll and post[7] == 0.0
    # the first slide record's state: the next call starts in it
    m1, y1, fs1 = calls[1][:3]
    assert m1 == core.MODE_SA and np.array_equal(y1, post) and fs1 == fs_slide
    F_roll = model.contact_force(pre, core.MODE_A, fs_roll)
    assert math.hypot(F_roll[0], F_roll[1]) == pytest.approx(model.mu * F_roll[2], rel=1e-9)
    F_slide = model.contact_force(post, core.MODE_SA, fs_slide)
    mg = P0.m_total * P0.g
    np.testing.assert_allclose(F_slide, F_roll, rtol=0, atol=1e-6 * mg)
    tau_roll = model.holding_forces(pre, core.MODE_A, fs_roll)[2]
    tau_slide = model.holding_forces(post, core.MODE_SA, fs_slide)[2]
    assert 0.0 < abs(tau_roll) < P0.c_r2
    assert tau_slide == pytest.approx(tau_roll, rel=0, abs=1e-6 * P0.c_r2)


def test_a_stuck_slot_of_a_slide_breaks_away_where_its_holding_torque_reaches_its_limit():
    """The slide of the takeover test (ψ stuck) under a yaw field that grows through the coils'
    lag (20 Hz; P_m = 0.5, ψ_m = −1): ψ's holding torque reaches c_r2 within the slide, where
    ψ breaks away (a friction event that keeps s0, the phase and the other slots) and slips
    with −sgn(τ_ψ) from exactly zero speed; on the next call ψ slips with that sign."""
    p = dataclasses.replace(P0, mu=0.25, coil_cutoff_hz=20.0)
    robot = make_robot(p, SLOPE, REST, core.MODE_A, record=True)
    robot.mask |= _ALL_STOPS
    assert robot.advance(0.1, 0.0, 0.0, 0.0) == "slide"
    before = tuple(robot.integ.fs)
    assert len(before) == 6 and before[5] == 0.0
    t_slide = robot.t
    robot.take_records()
    cmd = (0.5, 0.0, -1.0)
    assert robot.advance(t_slide + 0.02, *cmd) == "friction" and robot.mode == core.MODE_SA
    assert robot.t > t_slide
    t, Y, M = robot.take_records()
    after = tuple(robot.integ.fs)
    assert after[:5] == before[:5] and after[5] != 0.0
    model = ReferenceModel(p, SLOPE)
    model.set_field_vector(robot.coil)  # the coils' field at the event (platform frame)
    tau = model.holding_forces(Y[-2], core.MODE_SA, before)[2]
    assert abs(tau) == pytest.approx(p.c_r2, rel=1e-9)
    assert after[5] == -np.sign(tau) and Y[-1][7] == 0.0
    assert robot.advance(t_slide + 0.02, *cmd) not in TERMINAL and robot.t > t[-1]
    _, Y, M = robot.take_records()
    sl = M == core.MODE_SA
    assert sl.sum() >= 2 and np.all(np.sign(Y[sl, 7]) == after[5])


#: The regularised slide (friction_model "tanh") of the slope (μ = ρ0 / 1.2, REST, field off),
#: every friction event ending a call, to 0.04 s, on the reference as it was before the loaded
#: slide's Coulomb slots (commit df6d922): its events and its state at the end (slide b).
_TANH_EVENTS = [
    ("slide", 0.0),
    ("friction", 0.0015289226541121631),
    ("impact", 0.030600866015398343),
    ("time", 0.04),
]
_TANH_END = [
    0.1540343403389154,
    0.039140967275469334,
    -0.03283535536140486,
    -0.008890898312180878,
    2.5199115608733313,
    7.299797957584077,
    0.32382466967703855,
    -0.7093646872532436,
    0.001999551658242161,
    0.0015641845309918253,
    0.0,
    0.09345680293600436,
    0.02654663620313836,
    0.0,
]


def test_a_regularised_slide_is_unchanged():
    """Under friction_model = "tanh" a loaded slide keeps the foot's rolling friction in the
    regularised form −c_k tanh(q̇_k / ε) on its slots and holds nothing: at every sample of the
    slope slide (and of the slide after its stance switch) Newton's residual from the kernels
    (`_friction_residual`) is that formula, written out here, with no holding torques and a
    slide state of three (no slots); and the run's events and end state are those of the
    reference before the slots (`_TANH_EVENTS`, `_TANH_END`)."""
    p = dataclasses.replace(P0, mu=_rest_ratio(SLOPE) / 1.2, friction_model="tanh")
    robot = make_robot(p, SLOPE, REST, core.MODE_A, record=True)
    robot.mask |= core.STOP_FLIGHT | core.STOP_FRICTION
    model = ReferenceModel(p, SLOPE)
    events, n = [], 0
    while not events or events[-1][0] not in ("time", *TERMINAL):
        s = tuple(robot.slip)
        ev = robot.advance(0.04, 0.0, 0.0, 0.0)
        events.append((ev, robot.t))
        t, Y, M = robot.take_records()
        if not (s[0] or s[1]):
            continue  # the call that starts the slide
        assert len(robot.integ.fs) == 3
        keep = len(t) if ev == "time" else len(t) - 1
        for y, m in zip(Y[:keep], M[:keep], strict=True):
            assert m >= core.MODE_SA
            r, scale = _friction_residual(model, y, int(m), s)
            expected = np.zeros(7)
            for k, j in enumerate(_slot_coords(int(m))):
                c = p.c_r1 if k == 0 else p.c_r2
                expected[j] = -c * math.tanh(y[4 + j] / p.friction_eps)
            np.testing.assert_allclose(r, expected, rtol=0, atol=1e-9 * scale)
            np.testing.assert_array_equal(model.holding_forces(y, int(m), s), 0.0)
            n += 1
    assert n > 100
    assert [e for e, _ in events] == [e for e, _ in _TANH_EVENTS]
    np.testing.assert_allclose([t for _, t in events], [t for _, t in _TANH_EVENTS], rtol=1e-9)
    assert robot.mode == core.MODE_SB
    np.testing.assert_allclose(robot.y, _TANH_END, rtol=1e-8, atol=1e-12)
