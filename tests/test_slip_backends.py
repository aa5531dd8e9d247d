"""The friction cone with sliding on both backends: the compiled core against the reference.

The core (`bigfoot_gym.sim.hybrid`, `free`, `dynamics`, `impact`) and the reference
(`bigfoot_gym.sim.reference`, its own KKT formulation on `solve_ivp`) implement the same rules
(docs/model.md, "The friction cone with sliding"): the cone guard of rolling single support,
kinetic friction against the slip (fast) or along the consistent direction (slow), the start
direction from the contact's Delassus operator, the phases and their switches, sticks with
their chatter counter, and sliding impacts. Here they go through the same slip episodes: a
heel-strike gait that slides and sticks (the same events, contact states and states, with the
core at its default tolerance and, converging, at a tight one), a contact at rest that needs
more than μ (the same start direction and state), a stance switch whose impact slides, and the
state where a stick-slip paradox used to end the runs (both go on alike).

The core runs at its defaults (rtol 1e-6, atol 1e-8) unless said otherwise, the reference at
its own (rtol 1e-10, atol 1e-12); the differences below are the core's tolerance: with the core
at rtol 1e-10 they shrink by two to three orders of magnitude.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation import HeelStrike
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import make_robot
from bigfoot_gym.sim.stepper import Stepper
from tests.test_slip import _at_rest_on_one_foot

P0 = BigFootParams()
TIGHT = {"rtol": 1e-10, "atol": 1e-12}
TERMINAL = ("fall", "non_finite", "step_underflow", "too_many_steps", "too_many_events")


def _with(mu):
    return dataclasses.replace(P0, mu=mu)


def _heel_strike(pulse_length, pulse_area=10e-3):
    return HeelStrike(math.radians(60), math.radians(20), pulse_length, pulse_area)


def _group_scales(ys):
    """A scale per state entry: the largest |value| of its group (angles and rates, positions,
    base velocities), so that small entries are compared in their group's units."""
    ys = np.abs(np.atleast_2d(np.asarray(ys)))
    scale = np.empty(core.N_Y)
    for lo, hi in ((0, 8), (8, 11), (11, 14)):
        scale[lo:hi] = max(ys[:, lo:hi].max(), 1e-300)
    return scale


def _visits(modes):
    """The contact states in the order visited (the steps within each may differ)."""
    m = np.asarray(modes).tolist()
    return [x for i, x in enumerate(m) if i == 0 or x != m[i - 1]]


# ----------------------------------------------------------------------------- a sliding gait
@functools.cache
def _gait(backend, tight=False):
    """The 5 ms heel-strike gait (P_Area = 10 ms) on μ = 1 from rest, 0.3 s: it rolls, and
    near t = 0.184 s its contact leaves the cone, slides and sticks again; an impact follows."""
    opts = TIGHT if tight else {}
    return simulate(_with(1.0), _heel_strike(5e-3), 0.3, backend=backend, **opts)


@pytest.mark.parametrize("tight", [False, True], ids=["core-default", "core-tight"])
def test_backends_agree_through_the_slip_episode_of_a_gait(tight):
    fast, ref = _gait("numba", tight), _gait("scipy")
    assert fast.status == ref.status == "ok"
    names = [e[1] for e in fast.events]
    assert names == [e[1] for e in ref.events]
    assert {"slide", "stick"} <= set(names) and names.count("impact") >= 3
    assert names.index("slide") < names.index("stick") < len(names) - names[::-1].index("impact")
    assert _visits(fast.mode) == _visits(ref.mode)
    assert core.MODE_SA in _visits(fast.mode)
    t_fast = np.array([e[0] for e in fast.events])
    t_ref = np.array([e[0] for e in ref.events])
    # the core's default tolerance: 1.3e-9 s measured; at rtol 1e-10: 1.8e-12 s
    np.testing.assert_allclose(t_ref, t_fast, rtol=0.0, atol=1e-10 if tight else 1e-7)
    Yf, Yr = fast.internal_states(), ref.internal_states()
    scale = _group_scales(Yf)
    bound = 1e-9 if tight else 1e-6  # measured 1.3e-7 and 5.3e-11
    for tf, tr in zip(t_fast, t_ref, strict=True):  # the state each event leaves
        kf = np.flatnonzero(fast.t == tf)[-1]
        kr = np.flatnonzero(ref.t == tr)[-1]
        assert fast.mode[kf] == ref.mode[kr]
        assert np.all(np.abs(Yr[kr] - Yf[kf]) <= bound * scale)
    assert fast.mode[-1] == ref.mode[-1]
    assert np.all(np.abs(Yr[-1] - Yf[-1]) <= bound * scale)
    # the slides' contact forces: on the cone's edge on both
    for tr in (fast, ref):
        sl = tr.mode >= core.MODE_SA
        np.testing.assert_allclose(tr.friction_ratio[sl], 1.0, rtol=1e-9)


# ----------------------------------------------------------------------------- at rest
def _rest_start():
    """At rest on leg A's inner edge (φ = 1e-3) on a slope of 0.3 rad: the internal state, and
    the friction ratio |F_t| / N that its rolling contact needs (the core's force)."""
    st, F = _at_rest_on_one_foot(math.inf, slope=0.3)
    return st.y.copy(), 0.3, math.hypot(F[0], F[1]) / F[2]


@pytest.mark.parametrize("tight", [False, True], ids=["core-default", "core-tight"])
def test_backends_agree_on_the_slide_of_a_contact_that_needs_more_than_mu(tight):
    """μ = 0.9 × the ratio the rolling contact needs at rest: both slide at t = 0 with the
    same start direction (the consistent slide nearest the lacking force, to roundoff), are in
    the same state after 1 ms of the slow slide, and turn fast before the first stance
    switch, with the same slide direction there."""
    y0, slope, need = _rest_start()
    p = _with(0.9 * need)
    st = Stepper(p, slope, **(TIGHT if tight else {}))
    st.mask |= core.STOP_FLIGHT
    st.set_state(y0, core.MODE_A)
    robot = make_robot(p, slope, y0, core.MODE_A)
    robot.mask |= core.STOP_FLIGHT
    assert st.advance(0.2) == robot.advance(0.2, 0.0, 0.0, 0.0) == "slide"
    assert st.t == robot.t == 0.0 and st.mode == robot.mode == core.MODE_SA
    s_fast = st.solver[core.S_SLIP : core.S_SLIP + 3].copy()
    assert s_fast[2] == robot.slip[2] == 1.0  # slow, from rest
    np.testing.assert_allclose(robot.slip, s_fast, rtol=0.0, atol=1e-12)  # measured: 0
    assert st.advance(1e-3) == robot.advance(1e-3, 0.0, 0.0, 0.0) == "time"
    assert st.mode == robot.mode == core.MODE_SA
    # measured 7.2e-8 and 1.2e-12 of the group scales
    bound = 1e-11 if tight else 5e-7
    assert np.all(np.abs(robot.y - st.y) <= bound * _group_scales(st.y))
    s_fast = st.solver[core.S_SLIP : core.S_SLIP + 3].copy()
    assert s_fast[2] == robot.slip[2] == 1.0  # still slow (0.47 mm/s): s0 as it started
    np.testing.assert_allclose(robot.slip, s_fast, rtol=0.0, atol=1e-12)
    # on to the first stance switch: both turned fast, with the slip's direction as s0
    # (measured 1.7e-8 and 2.3e-12)
    assert st.advance(5e-3) == robot.advance(5e-3, 0.0, 0.0, 0.0) == "impact"
    assert st.mode == robot.mode and st.mode >= core.MODE_SA
    s_fast = st.solver[core.S_SLIP : core.S_SLIP + 3]
    assert s_fast[2] == robot.slip[2] == 0.0
    np.testing.assert_allclose(robot.slip, s_fast, rtol=0.0, atol=1e-11 if tight else 1e-7)
    assert np.all(np.abs(robot.y - st.y) <= 10.0 * bound * _group_scales(st.y))


# ----------------------------------------------------------------------------- a sliding impact
@pytest.mark.parametrize("tight", [False, True], ids=["core-default", "core-tight"])
def test_backends_agree_on_an_impact_that_slides(tight):
    """The first stance switch of the no-slip 5 ms gait (P_Area = 4 ms), replayed with μ = 0.1
    from a rolling state 0.2 ms or more before it (field off): on both backends the foot
    slides into the switch and the impact slides too, with the same impulse (on the cone's
    edge), time and state after it, converging with the core's tolerance."""
    free = simulate(P0, _heel_strike(5e-3, 4e-3), 0.05)
    imp = free.impacts
    t_imp = imp.t[[k == "impact" for k in imp.kind]][0]
    T, M = free.t, free.mode
    k = np.flatnonzero((T <= t_imp - 2e-4) & (M < core.MODE_DS))[-1]
    assert np.all(free.field[(T >= T[k]) & (T < t_imp)] == 0.0)
    y0, mode0, t_stop = free.internal_states()[k], int(M[k]), t_imp - T[k] + 1e-3
    p = _with(0.1)
    st = Stepper(p, **(TIGHT if tight else {}))
    st.mask |= core.STOP_FLIGHT
    st.set_state(y0, mode0)
    robot = make_robot(p, 0.0, y0, mode0)
    robot.mask |= core.STOP_FLIGHT
    out = []
    for adv in (lambda: st.advance(t_stop), lambda: robot.advance(t_stop, 0.0, 0.0, 0.0)):
        events = []
        while not events or events[-1] not in ("impact", "time", *TERMINAL):
            events.append(adv())
        out.append(events)
    assert out[0] == out[1] and out[0][-1] == "impact" and "slide" in out[0]
    assert st.mode == robot.mode and st.mode >= core.MODE_SA
    # measured at the core's default tolerance (tight): 2.5e-12 s (3.6e-15 s), the impulse to
    # 8.1e-9 (2.7e-13) of its size, the state to 4.2e-7 (8.5e-12) of its scales and s0 to
    # 3.0e-9 (4.6e-13); the slide into the switch is fast, its friction against the slip
    bounds = (1e-13, 1e-11, 1e-10, 1e-11) if tight else (1e-10, 5e-8, 2e-6, 3e-8)
    assert robot.t == pytest.approx(st.t, abs=bounds[0])
    lam_fast = st.solver[core.S_IMPULSE : core.S_IMPULSE + 3]
    lam_ref = robot.impact_detail()
    np.testing.assert_allclose(np.hypot(*lam_fast[:2]), 0.1 * lam_fast[2], rtol=1e-9)
    np.testing.assert_allclose(lam_ref, lam_fast, rtol=0.0, atol=bounds[1] * np.abs(lam_fast).max())
    assert np.all(np.abs(robot.y - st.y) <= bounds[2] * _group_scales(st.y))
    np.testing.assert_allclose(
        robot.slip, st.solver[core.S_SLIP : core.S_SLIP + 3], rtol=0.0, atol=bounds[3]
    )


# ----------------------------------------------------------------------------- the paradox
def test_backends_go_on_from_a_former_stick_slip_paradox_alike():
    """The 5 ms gait (P_Area = 10 ms) on μ = 0.25 rolls at t = 0.2253 s with the field off,
    0.1 ms before its foot slides.

    At this slide a slide without the foot's rolling friction had no consistent motion (stick
    and slip alternated at one instant until too_many_events, at 0.2261 s); the loaded slide
    that keeps it (regularised) goes on. From the state at 0.2253 s (the core's) both backends
    slide (slow, then fast, then slow again), stick and roll on with the same events, at the
    same times, for 60 ms (the stick comes at 52.1 ms).
    """
    p = _with(0.25)
    tr = simulate(p, _heel_strike(5e-3), 0.2253)
    assert tr.status == "ok" and tr.mode[-1] == core.MODE_C
    assert np.all(tr.field[-1] == 0.0)
    y0 = tr.internal_states()[-1]
    st = Stepper(p, **TIGHT)
    st.mask |= core.STOP_FLIGHT
    st.set_state(y0, core.MODE_C)
    robot = make_robot(p, 0.0, y0, core.MODE_C)
    robot.mask |= core.STOP_FLIGHT
    out = []
    for adv, now in (
        (lambda: st.advance(0.06), lambda: st.t),
        (lambda: robot.advance(0.06, 0.0, 0.0, 0.0), lambda: robot.t),
    ):
        events = []
        while not events or events[-1][0] not in ("time", *TERMINAL):
            events.append((adv(), now()))
        out.append(events)
    names = [e for e, _ in out[0]]
    assert names == [e for e, _ in out[1]]
    assert names[0] == "slide" and "stick" in names and names[-1] == "time"
    t_fast = np.array([t for _, t in out[0]])
    t_ref = np.array([t for _, t in out[1]])
    np.testing.assert_allclose(t_ref, t_fast, rtol=0.0, atol=1e-7)
    assert st.solver[core.S_STICKS] == robot.integ.sticks == 0  # no stick chatter


# ----------------------------------------------------------------------------- a new field
def test_a_slide_carried_into_a_field_against_its_slip_sticks_at_once():
    """The slow slide from rest of `_rest_start` (1 ms, slipping at about 0.5 mm/s), then a
    field (P_m = 1, φ_m = 45°, ψ_m = −60°) under which its consistent friction direction
    points against the slip: on both backends the foot sticks at once (a friction along that
    direction would drive the slip, with positive power), and the events after it agree."""
    y0, slope, need = _rest_start()
    p = _with(0.9 * need)
    field = (1.0, math.radians(45.0), math.radians(-60.0))
    st = Stepper(p, slope)
    st.mask |= core.STOP_FLIGHT | core.STOP_FRICTION
    st.set_state(y0, core.MODE_A)
    robot = make_robot(p, slope, y0, core.MODE_A)
    robot.mask |= core.STOP_FLIGHT | core.STOP_FRICTION
    assert st.advance(0.2) == robot.advance(0.2, 0.0, 0.0, 0.0) == "slide"
    while st.t < 1e-3:
        st.advance(1e-3)
    while robot.t < 1e-3:
        robot.advance(1e-3, 0.0, 0.0, 0.0)
    assert st.mode == robot.mode == core.MODE_SA
    assert st.solver[core.S_SLIP + 2] == robot.slip[2] == 1.0  # slow
    out = []
    for adv, now in (
        (lambda: st.advance(2e-3, *field), lambda: st.t),
        (lambda: robot.advance(2e-3, *field), lambda: robot.t),
    ):
        out.append([(adv(), now()) for _ in range(4)])
    assert out[0][0] == out[1][0] == ("stick", 1e-3)
    assert [e for e, _ in out[0]] == [e for e, _ in out[1]]
    np.testing.assert_allclose([t for _, t in out[1]], [t for _, t in out[0]], rtol=0, atol=1e-9)
