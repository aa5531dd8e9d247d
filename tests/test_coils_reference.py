"""Coil bandwidth on the reference backend: the coils' field as states of solve_ivp.

The reference integrates each coil axis's first-order lag τ ċ = c_cmd − c as three more
states (and the field's work as a fourth), with no closed form; these tests hold it to the
exponential written here, to its own ideal path (bit for bit), to the energy balance, and
to the compiled core, whose coils are the closed-form exponential.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams
from bigfoot_gym.actuation import HeelStrike
from bigfoot_gym.actuation.schedules import ConstantField
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import ReferenceModel, make_robot
from bigfoot_gym.sim.simulate import simulate
from bigfoot_gym.sim.stepper import Stepper
from tests.test_ds_coulomb_agreement import PROGRAMS
from tests.test_flight_reference import _drive

P0 = BigFootParams()
RTOL, ATOL = 1e-10, 1e-12
CUTOFFS = (5.0, 20.0)
ROLL = (math.pi / 2, 0.0)  # a vertical field: a roll torque only, at φ = ψ = 0
#: a roll field below the lift threshold of the robot at rest (P_m ≈ 0.33 lifts foot B)
WEAK_ROLL = (0.2, *ROLL)
#: a roll field that lifts foot B at once with ideal coils
LIFT = (0.5, *ROLL)
#: a field that turns the robot in double support (breaks the yaw slot away and spins it)
SPIN = (0.3, 0.4, 1.0)


def _lag(fc, **changes):
    return dataclasses.replace(P0, coil_cutoff_hz=fc, **changes)


def _tau(fc):
    return 1.0 / (2.0 * math.pi * fc)


def _command(p, P_m, phi_m, psi_m):
    """The commanded coils' field k_m P_m j_m (the coils' axes, N·m)."""
    k = p.k_m * P_m
    cm = math.cos(phi_m)
    return k * np.array([-cm * math.sin(psi_m), cm * math.cos(psi_m), math.sin(phi_m)])


def _lagged(c_from, c_cmd, dt, fc):
    """The coils' field dt after a command c_cmd from c_from: c_cmd + (c_from − c_cmd) e^(−dt/τ)."""
    return c_cmd + (c_from - c_cmd) * math.exp(-dt / _tau(fc))


def _advance_to(robot, t_stop, field):
    """Advance under one command until t_stop, across the calls that events end."""
    while robot.t < t_stop:
        ev = robot.advance(t_stop, *field)
        assert ev not in {core.EV_NAMES[k] for k in core.TERMINAL_EVENTS}, ev


def _assert_coil(got, want):
    """Per axis to 1e-9 relative (an axis near zero to 1e-12 k_m: 1e-12 in units of P j)."""
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * P0.k_m)


# ----------------------------------------------------------------------------- 1. the lag
@pytest.mark.parametrize("fc", CUTOFFS)
@pytest.mark.parametrize("case", ["rest", "moving"])
def test_coil_follows_the_exponential_from_off(case, fc):
    """A step command from coils off: c(t) = c_cmd (1 − e^(−t/τ)) per axis, whether the robot
    stays at rest in ds (the static state: a field below the lift threshold, integrated for
    50 τ, past the point where the coils' field has settled) or turns in ds."""
    p = _lag(fc)
    field, t_end = (WEAK_ROLL, 50.0 * _tau(fc)) if case == "rest" else (SPIN, 0.05)
    robot = make_robot(p, 0.0, np.zeros(core.N_YC), core.MODE_DS, rtol=RTOL, atol=ATOL)
    np.testing.assert_array_equal(robot.coil, np.zeros(3))  # coils off at the start
    y0 = robot.y.copy()
    assert robot.advance(t_end, *field) == "time"
    assert robot.t == t_end and robot.mode == core.MODE_DS
    c_cmd = _command(p, *field)
    _assert_coil(robot.coil, c_cmd * (1.0 - math.exp(-t_end / _tau(fc))))
    if case == "rest":
        np.testing.assert_array_equal(robot.y, y0)  # held exactly
    else:
        assert abs(robot.y[core.I_PSI]) > 0.1  # it turned


@pytest.mark.parametrize("frame, slope", [("platform", 0.0), ("space", 0.1)])
def test_a_new_command_lags_from_the_carried_coils(frame, slope):
    """Commands in sequence: each axis lags from the coils' field the previous one left,
    c(t1 + t2) = c_B + (c(t1) − c_B) e^(−t2/τ), on the reference and on the core alike (the
    coils' axes are the lab's with a space-fixed field; the command is still k_m P j)."""
    fc = 20.0
    p = _lag(fc, field_frame=frame)
    program = [(WEAK_ROLL, 1.5), ((0.25, -0.6, 2.0), 2.0), ((0.0, 0.0, 0.0), 1.0), (SPIN, 0.5)]
    robot = make_robot(p, slope, np.zeros(core.N_YC), core.MODE_DS, rtol=RTOL, atol=ATOL)
    stepper = Stepper(p, slope=slope, rtol=RTOL, atol=ATOL)
    stepper.reset(None)
    want = np.zeros(3)
    t = 0.0
    for field, n_tau in program:
        t += n_tau * _tau(fc)
        for r in (robot, stepper):
            _advance_to(r, t, field)
            assert r.t == t
        dt = n_tau * _tau(fc)
        want = _lagged(want, _command(p, *field), dt, fc)
        _assert_coil(robot.coil, want)
        _assert_coil(stepper.coil, want)
        assert np.any(np.abs(want - _command(p, *field)) > 0.1 * np.abs(want).max())  # lags


# ----------------------------------------------------------------------------- 2. ideal coils
HEEL = (math.radians(60), math.radians(20), 22.5e-3, 10e-3)


def test_ideal_coils_leave_the_reference_bit_identical():
    """coil_cutoff_hz = inf (the default) is the path without coil states, bit for bit."""
    runs = [
        simulate(p, HeelStrike(*HEEL), 0.25, backend="scipy", rtol=RTOL, atol=ATOL)
        for p in (P0, BigFootParams(coil_cutoff_hz=math.inf))
    ]
    a, b = runs
    assert a.events == b.events and len(a.impacts) >= 2
    for name in ("t", "state", "mode", "energy", "final", "field_segments"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.impacts.pre, b.impacts.pre)
    # the coils' field at each segment's start (read before its call): the command before
    np.testing.assert_array_equal(a.field_segments[0, 5:8], np.zeros(3))
    for before, seg in zip(a.field_segments[:-1], a.field_segments[1:], strict=True):
        np.testing.assert_array_equal(seg[5:8], _command(P0, *before[2:5]))


def test_ideal_coils_give_the_command_at_once():
    """Through make_robot with several calls: the coils' field is each command, the model's
    field vector that of the command, and no work state is integrated."""
    robot = make_robot(P0, 0.05, np.zeros(core.N_YC), core.MODE_DS, rtol=RTOL, atol=ATOL)
    model = ReferenceModel(P0, 0.05)
    t = 0.0
    for field in (WEAK_ROLL, (0.4, 0.3, -1.0), (0.0, 0.0, 0.0), LIFT):
        t += 2e-3
        robot.advance(t, *field)
        np.testing.assert_array_equal(robot.coil, _command(P0, *field))
        model.set_field(*field)
        np.testing.assert_array_equal(robot.integ.model.b, model.b)
        assert math.isnan(robot.field_work)


# ----------------------------------------------------------------------------- 3. energy
FREE_LAW = ["tanh", "coulomb"]


@pytest.mark.parametrize("fc", CUTOFFS)
@pytest.mark.parametrize("law", FREE_LAW)
def test_energy_changes_by_the_work_of_the_lagging_field(law, fc):
    """No friction, no damping, no impact: E(t) − E(0) is the work of the lagging field (the
    robot's own work state), across three commands (at 20 Hz through edge switches a → c → a)."""
    p = _lag(fc, c_r1=0.0, c_r2=0.0, c_f1=0.0, friction_model=law)
    y0 = [0.1, -0.1, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # rocking on the inner edge of A
    robot = make_robot(p, 0.0, y0, core.MODE_A, rtol=RTOL, atol=ATOL)
    model = robot.integ.model
    e0 = model.energy(robot.y, robot.mode)
    assert robot.field_work == 0.0
    gaps, works, modes = [], [], {robot.mode}
    program = [((0.6, math.radians(60), math.radians(20)), 0.01), ((0.0, 0.0, 0.0), 0.02)]
    program.append(((0.8, -0.5, 1.0), 0.03))
    for field, t_stop in program:
        for k in range(1, 6):  # five calls per command: the coils are carried between them
            t = robot.t + (t_stop - robot.t) / (6 - k)
            assert robot.advance(t, *field) == "time"
            modes.add(robot.mode)
            gaps.append(model.energy(robot.y, robot.mode) - e0 - robot.field_work)
            works.append(robot.field_work)
    assert modes == ({core.MODE_A, core.MODE_C} if fc == 20.0 else {core.MODE_A})
    scale = np.abs(works).max()
    assert scale > 1e-8  # J: the field did work
    assert np.abs(gaps).max() <= 1e-8 * scale, np.abs(gaps).max() / scale


# ----------------------------------------------------------------------------- 4. the core
GAITS = {
    # (cut-off, heel-strike setting, duration, slope, field frame)
    "5Hz": (5.0, (math.radians(60), math.radians(20), 22.5e-3, 30e-3), 1.0, 0.0, "platform"),
    "20Hz": (20.0, HEEL, 0.6, 0.0, "platform"),
    "20Hz-space-slope": (20.0, HEEL, 0.3, 0.05, "space"),
}


@pytest.mark.parametrize("name", sorted(GAITS))
def test_heel_strike_gait_under_lag_agrees_with_core(name):
    """The heel-strike gait under lagging coils on both backends: the same events, impacts and
    end, and the same coils' field at every segment start (carried across the calls)."""
    fc, setting, t_end, slope, frame = GAITS[name]
    p = _lag(fc, field_frame=frame)
    fast, ref = (
        simulate(p, HeelStrike(*setting), t_end, slope, backend=b, rtol=RTOL, atol=ATOL)
        for b in ("numba", "scipy")
    )
    assert fast.status == ref.status == "ok"
    assert [e for _, e in fast.events] == [e for _, e in ref.events]
    assert fast.events[0][1] == "double_support_exit" and fast.events[0][0] > 1e-3  # lag
    assert len(ref.impacts) >= 5
    assert fast.impacts.kind == ref.impacts.kind
    np.testing.assert_array_equal(fast.impacts.mode_after, ref.impacts.mode_after)
    np.testing.assert_allclose(
        [t for t, _ in ref.events], [t for t, _ in fast.events], rtol=0.0, atol=1e-8
    )
    np.testing.assert_allclose(ref.impacts.pre, fast.impacts.pre, rtol=0.0, atol=1e-6)
    assert ref.t[-1] == fast.t[-1]
    np.testing.assert_allclose(ref.final, fast.final, rtol=0.0, atol=1e-6)
    assert ref.energy[-1] == pytest.approx(fast.energy[-1], rel=1e-6)
    assert ref.field_segments.shape == fast.field_segments.shape
    coils = fast.field_segments[:, 5:8]
    np.testing.assert_allclose(
        ref.field_segments[:, 5:8], coils, rtol=0.0, atol=1e-6 * np.abs(coils).max()
    )


def _exit_guard(model, c):
    """Guard 0 of ds at rest (−φ̈ of state a, the roll slot slipping, the others stuck) under
    the coils' field c (platform frame)."""
    model.set_field_vector(c)
    return model.guard(np.zeros(core.N_Y), core.MODE_DS, 0, (0.0, 0.0, 0.0))


@pytest.mark.parametrize("fc", CUTOFFS)
def test_lift_from_rest_is_delayed_by_the_lag(fc):
    """From rest in ds under a roll field that lifts foot B at once with ideal coils: the lag
    delays the lift, to the same time on both backends, the threshold crossing predicted by
    the exponential. At rest (q̇ = 0) the exit guard is affine in the field: g(c) = g(0) +
    (g(c_cmd) − g(0)) s with c = s c_cmd, s = 1 − e^(−t/τ), so it crosses zero at
    t* = τ ln((g(0) − g(c_cmd)) / (−g(c_cmd)))."""
    p = _lag(fc)
    model = ReferenceModel(p)
    c_cmd = _command(p, *LIFT)
    g0, g1, g_half = (_exit_guard(model, s * c_cmd) for s in (0.0, 1.0, 0.5))
    assert g0 > 0.0 > g1
    assert g_half == pytest.approx(0.5 * (g0 + g1), rel=1e-9)  # affine in the field
    t_star = _tau(fc) * math.log((g0 - g1) / -g1)
    ideal = simulate(P0, ConstantField(*LIFT), 0.01, backend="scipy", rtol=RTOL, atol=ATOL)
    assert ideal.events[0] == (0.0, "double_support_exit")
    t_end = 1.5 * t_star
    runs = [
        simulate(p, ConstantField(*LIFT), t_end, backend=b, rtol=RTOL, atol=ATOL)
        for b in ("numba", "scipy")
    ]
    for tr in runs:
        assert tr.status == "ok"
        t_lift, ev = tr.events[0]
        assert ev == "double_support_exit" and tr.mode[-1] == core.MODE_A
        assert t_lift == pytest.approx(t_star, rel=1e-9)
        assert np.all(tr.state[tr.t < t_lift] == 0.0)  # held at rest until then
    fast, ref = runs
    assert ref.events[0][0] == pytest.approx(fast.events[0][0], rel=0.0, abs=1e-10)


#: event-by-event programs (those of test_ds_coulomb_agreement) under lagging coils: the
#: break-away of the yaw slot under a ramping torque (then the field off: the robot stops and
#: rests while the coils' field decays; a second break-away, from the carried field), an exit
#: from rest under a ramping roll torque (the lift of `LIFT`), and a drive on a slope.
_BREAK = PROGRAMS["break-away"]
LAG_PROGRAMS = {
    "break-away": (_BREAK[0], _BREAK[1], [*_BREAK[2][:1], (0.0, 0.0, 0.0, 0.4), _BREAK[2][0]]),
    "exit": (None, 0.0, [(*LIFT, 0.06), (0.0, 0.0, 0.0, 0.05)]),
    "drive-on-slope": PROGRAMS["drive-on-slope"],
}


@functools.cache
def _lag_program(name, fc):
    initial, slope, segs = LAG_PROGRAMS[name]
    p = _lag(fc)
    stepper = Stepper(p, slope=slope, rtol=RTOL, atol=ATOL)
    stepper.mask |= core.STOP_FRICTION | core.STOP_DS | core.STOP_FLIGHT | core.STOP_EDGE
    stepper.reset(initial)
    robot = make_robot(p, slope, stepper.y.copy(), stepper.mode, rtol=RTOL, atol=ATOL)
    robot.mask = stepper.mask
    return _drive(stepper, segs), _drive(robot, segs), stepper.coil, robot.coil


def _merge_ties(events):
    """The stops with a friction stop less than 1e-9 s after the one before it, in the same
    contact state, folded into it (a friction state decided again at its threshold: the
    earlier stop changed nothing that lasts)."""
    out = []
    for e in events:
        if out and e[1] == "friction" and e[0] - out[-1][0] < 1e-9 and e[2] == out[-1][2]:
            out[-1] = e
        else:
            out.append(e)
    return out


@pytest.mark.parametrize("fc", CUTOFFS)
@pytest.mark.parametrize("name", sorted(LAG_PROGRAMS))
def test_friction_events_under_lag_agree_with_core(name, fc):
    """Stopping at every friction event and contact switch: the same sequence, times and
    states on both backends, and the same coils' field at the end. Neither repeats a friction
    stop at its threshold within 1e-9 s: both apply an event past a threshold the field
    reaches from rest (where the friction state is decided again)."""
    fast, ref, coil_fast, coil_ref = _lag_program(name, fc)
    assert _merge_ties(ref) == ref
    assert _merge_ties(fast) == fast  # the core applies a friction event past its zero too
    assert [(e[1], e[2]) for e in ref] == [(e[1], e[2]) for e in fast]
    if name == "exit":
        assert ref[0][1] == "double_support_exit" and ref[0][0] > 5e-3  # delayed by the lag
    else:
        assert sum(e[1] == "friction" for e in ref) >= 3
    np.testing.assert_allclose([e[0] for e in ref], [e[0] for e in fast], rtol=0, atol=1e-8)
    y_fast = np.array([e[3] for e in fast])
    y_ref = np.array([e[3] for e in ref])
    scale = max(np.abs(y_fast[:, :8]).max(), 1e-3)
    assert np.all(np.abs(y_ref[:, :8] - y_fast[:, :8]) <= 1e-6 * scale)
    _assert_coil(coil_ref, coil_fast)
