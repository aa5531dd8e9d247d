"""The friction cone with sliding (finite ``mu``) in the compiled core.

A single-support contact whose tangential force leaves the cone |F_t| <= μ N slides with
kinetic friction −μ N s0 along its reference direction s0; it sticks again when its slip
stops; impacts whose sticking impulse leaves the cone slide on the cone's edge. ``mu = inf``
is the paper's no-slip model, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation import HeelStrike
from bigfoot_gym.sim import core
from bigfoot_gym.sim.free import slip_speed
from bigfoot_gym.sim.stepper import Stepper

P0 = BigFootParams()
SLIDES = tuple(range(core.MODE_SA, core.MODE_SA + 4))
ROLLING = (core.MODE_A, core.MODE_B, core.MODE_C, core.MODE_D)


def _gait(pulse_length=5e-3):
    return HeelStrike(math.radians(60), math.radians(20), pulse_length, 10e-3)


def _with(mu, **changes):
    return dataclasses.replace(P0, mu=mu, **changes)


def _last_at_each_time(t):
    """Indices of the last record at each time (the state that the run continues from)."""
    return np.flatnonzero(np.append(np.diff(t) > 0.0, True))


@pytest.fixture(scope="module")
def sliding_gait():
    """The 5 ms heel-strike gait on μ = 1: its pulses need a friction ratio up to 1.9."""
    tr = simulate(_with(1.0), _gait(), t_end=1.0)
    assert tr.status == "ok"
    return tr


def test_a_huge_mu_changes_nothing_in_a_gait_that_stays_inside_the_cone():
    ref = simulate(P0, _gait(), t_end=0.6)
    assert np.nanmax(ref.friction_ratio) < 1e3
    big = simulate(_with(1e6), _gait(), t_end=0.6)
    assert np.array_equal(ref.t, big.t)
    assert np.array_equal(ref.internal_states(), big.internal_states())
    assert np.array_equal(ref.mode, big.mode)


def test_mu_inf_spelled_out_is_the_default():
    a = simulate(P0, _gait(), t_end=0.3)
    b = simulate(_with(math.inf), _gait(), t_end=0.3)
    assert np.array_equal(a.internal_states(), b.internal_states())


def test_the_gait_slides_where_it_needs_more_than_mu(sliding_gait):
    tr = sliding_gait
    assert np.isin(tr.mode, SLIDES).any()
    assert any(e == "slide" for _, e in tr.events)
    # the paper's model on the same gait needs more than μ = 1 somewhere
    assert np.nanmax(simulate(P0, _gait(), t_end=1.0).friction_ratio) > 1.0


def test_rolling_stays_inside_the_cone_and_sliding_is_on_its_edge(sliding_gait):
    tr = sliding_gait
    keep = _last_at_each_time(tr.t)
    ratio = tr.friction_ratio[keep]
    mode = tr.mode[keep]
    rolling = np.isin(mode, ROLLING)
    sliding = np.isin(mode, SLIDES)
    assert rolling.sum() > 50 and sliding.sum() > 50
    assert np.nanmax(ratio[rolling]) <= 1.0 + 1e-6
    np.testing.assert_allclose(ratio[sliding], 1.0, rtol=1e-9)


def test_kinetic_friction_dissipates(sliding_gait):
    """F_t · v_t <= 0 wherever the slip is tracked (|v_t| > SLIP_STOP).

    Below SLIP_STOP the slide is about to stick (the plastic stick removes what is left):
    there the power is at most μ N SLIP_STOP.
    """
    tr = sliding_gait
    Y = tr.internal_states()
    F = tr.contact_force
    p = tr.params.to_array()
    w = np.empty(core.W_SIZE)
    rows = []
    for i in np.flatnonzero(np.isin(tr.mode, SLIDES)):
        v, vx, vy = slip_speed(Y[i], int(tr.mode[i]), p, w)
        rows.append((F[i, 0] * vx + F[i, 1] * vy, math.hypot(F[i, 0], F[i, 1]) * v, v, F[i, 2]))
    power, scale, v, N = np.array(rows).T
    tracked = v > core.SLIP_STOP
    assert tracked.sum() > 50
    assert np.all(power[tracked] <= 1e-9 * scale[tracked])
    assert np.all(power[~tracked] <= tr.params.mu * N[~tracked] * core.SLIP_STOP)
    assert np.sum(power[tracked]) < 0.0  # the slides do dissipate
    assert np.all(power[tracked] <= -0.99 * scale[tracked])  # against the slip, to SLIP_ANGLE


def test_impacts_stay_inside_the_cone():
    mu = 0.1
    st = Stepper(_with(mu))
    st.mask |= core.STOP_FLIGHT
    st.reset()
    imp = []
    t = 0.0
    sched_on = True
    while st.t < 0.6:
        t_stop = st.t + (5e-3 if sched_on else 0.05)
        ev = st.advance(t_stop, 2.0 if sched_on else 0.0, math.radians(60), math.radians(20))
        if ev in ("impact", "touchdown"):
            imp.append(st.solver[core.S_IMPULSE : core.S_IMPULSE + 3].copy())
            sched_on = True
        elif ev == "time":
            sched_on = not sched_on
        elif ev in core.EV_NAMES and core.EV_NAMES.index(ev) in core.TERMINAL_EVENTS:
            break
        t += 1
    imp = np.array(imp)
    assert len(imp) >= 3
    lt = np.hypot(imp[:, 0], imp[:, 1])
    assert np.all(lt <= mu * imp[:, 2] * (1 + 1e-9) + 1e-18)
    assert np.any(lt >= mu * imp[:, 2] * (1 - 1e-9))  # some impacts slide on the cone's edge


def _at_rest_on_one_foot(mu, slope=0.3):
    """A robot at rest on leg A's inner edge (φ = 1e-3) on a slope, and the friction ratio
    its rolling contact needs there."""
    st = Stepper(_with(mu), slope)
    st.mask |= core.STOP_FLIGHT
    y0 = np.zeros(8)
    y0[2] = 1e-3
    st.reset(y0)
    assert st.mode == core.MODE_A
    F = np.empty(3)
    assert core.contact_force(st.y, st.mode, st.p, slope, np.zeros(3), np.empty(core.W_SIZE), F)
    return st, F


def test_a_contact_that_needs_more_than_mu_at_rest_slides_at_once():
    _, F = _at_rest_on_one_foot(math.inf)
    need = math.hypot(F[0], F[1]) / F[2]
    st, _ = _at_rest_on_one_foot(0.9 * need)
    assert st.advance(0.2) == "slide" and st.t == 0.0
    assert st.mode == core.MODE_SA
    s0 = st.solver[core.S_SLIP : core.S_SLIP + 2]
    assert np.dot(s0, -F[:2]) > 0.0  # it slips against the force it lacked
    st.mask &= ~core.STOP_FLIGHT
    y0 = st.y.copy()
    st.advance(1e-3)
    slip = st.y[[core.I_X, core.I_Y]] - y0[[core.I_X, core.I_Y]]
    assert np.dot(-slip, s0) > 0.0  # the foot moves along s0 (X, Y are minus the position)


def test_a_contact_that_needs_less_than_mu_at_rest_holds():
    _, F = _at_rest_on_one_foot(math.inf)
    need = math.hypot(F[0], F[1]) / F[2]
    st, _ = _at_rest_on_one_foot(1.1 * need)
    st.advance(0.2)
    assert st.t > 1e-4


def test_a_stick_slip_paradox_ends_the_run_with_a_reason():
    # μ = 0.3 on the paper's 22.5 ms gait: rolling needs more than μ, and the slide with
    # kinetic friction decelerates at once (strong normal-tangential coupling of the
    # contact): neither holds, and the run stops instead of chattering forever
    tr = simulate(_with(0.3), _gait(22.5e-3), t_end=2.0)
    assert tr.status == "failed"
    assert "events" in tr.reason
