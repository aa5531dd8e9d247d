"""The friction cone with sliding (a finite ``mu``) in the reference backend alone.

A rolling single-support contact whose force leaves the cone |F_t| <= μ N slides, the kinetic
friction −μ N ŝ acts along the slip, a slide whose slip stops sticks, and an impact whose
sticking impulse leaves the cone slides. Here, on `bigfoot_gym.sim.reference` only: μ = inf
changes nothing and a wide cone never slides; a slope too steep for the cone slides downhill at
once and a wide one rolls on; the friction dissipates (the energy falls by its work); the
contact force stays in the cone and on its surface while sliding; impacts respect the cone;
the slip episodes are mirror symmetric; a decelerating slide sticks inside the cone; a Painlevé
state fails loudly; the start rule's direction is the consistent one; and the slide's direction
is carried across calls.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest
from scipy.integrate import simpson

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

P0 = BigFootParams()  # calibrated: Coulomb rolling friction, mu = inf
#: at rest on the inner edge of foot A (contact state a), φ = 0.2 rad
REST = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
MIRROR_MODE = {0: 1, 1: 0, 2: 3, 3: 2, 4: 4, 5: 5, 6: 7, 7: 6, 8: 9, 9: 8}
SLOPE = 0.3  # rad: the slope of the slope tests
TERMINAL = {"fall", "non_finite", "step_underflow", "too_many_steps", "too_many_events"}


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


def _tangential_acc(model, y, mode, s0):
    """a_t = J_t q̈ + J̇_t q̇ (2) of a slide with reference direction s0, from the kernels."""
    q, qd, qdd, _ = model.kkt(y, mode, s0)
    geo = mode - core.MODE_SA
    J = np.empty((3, 7))
    jd = np.empty(3)
    getattr(gk, f"contact_jacobian_{'abcd'[geo]}").py_func(q, model.p, J)
    getattr(gk, f"contact_jdot_{'abcd'[geo]}").py_func(q, qd.tolist(), model.p, jd)
    return J[:2] @ qdd + jd[:2]


def _newton_force(model, y, mode, s0):
    """m (a_G − g) from the reference's q̈: the ground force by Newton's law (platform frame)."""
    q, qd, qdd, _ = model.kkt(y, mode, s0)
    J = np.empty((3, 7))
    cb = np.empty(3)
    gk.com_jacobian.py_func(q, model.p, J)
    gk.com_bias.py_func(q, qd.tolist(), model.p, cb)
    m, g, beta = P0.m_total, P0.g, model.beta
    F = m * (J @ qdd + cb)
    F[0] -= m * g * math.sin(beta)
    F[2] += m * g * math.cos(beta)
    return F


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
    t = 0 and its contact point slips downhill (+X: the potential falls with X), which on flat
    ground (the same margin) it does not: there the slip is lateral alone."""
    robot, p, ev = _slope_slide()
    assert ev == "slide" and robot.t == 0.0 and robot.mode == core.MODE_SA
    s0 = robot.slip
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


# ----------------------------------------------------------------------------- 3. dissipation
@pytest.mark.parametrize("damping", ["off", "on"])
def test_sliding_friction_dissipates(damping):
    """Along a slide (field off) the contact force's power F_t · v_t is <= 0 at every sample;
    with the leg damping off too the energy never rises through the slide, its rate is that
    power at every sample, and its loss is the integrated friction work."""
    robot, p, ev = _slope_slide(c_f1=0.0 if damping == "off" else None, hmax=2e-4)
    assert ev == "slide"
    assert robot.advance(0.05, 0.0, 0.0, 0.0) == "impact"  # the slide ends at the stance switch
    t, Y, M = robot.take_records()
    n = int(np.argmax(M != core.MODE_SA))  # the slide on the inner edge, up to the switch
    assert n > 50 and np.all(M[:n] == core.MODE_SA)
    t, Y, M = t[:n], Y[:n], M[:n]
    model = ReferenceModel(p, SLOPE)
    F = contact_forces(p, SLOPE, Y, M, np.zeros((len(M), 3)))
    V = _slips(model, Y, M)
    power = np.einsum("ij,ij->i", F[:, :2], V)
    scale = p.mu * P0.m_total * P0.g * np.abs(V).max()
    assert np.all(power <= 1e-14 * scale)
    assert np.sum(power < -1e-6 * scale) > 0.8 * len(power)  # it does dissipate
    if damping == "on":
        return
    E = np.array([model.energy(y, int(m)) for y, m in zip(Y, M, strict=True)])
    assert np.all(np.diff(E) <= 1e-11 * np.abs(E).max())
    loss = E[0] - E[-1]
    assert loss > 1e-3 * np.abs(E).max()  # a real loss, not roundoff
    np.testing.assert_allclose(-simpson(power, x=t), loss, rtol=1e-4)
    # pointwise: dE/dt along the flow (a central difference) is the friction power
    h = 1e-7
    for k in range(1, len(Y), 7):
        d = h * model.derivative(Y[k], int(M[k]), tuple(robot.slip))
        rate = (model.energy(Y[k] + d, int(M[k])) - model.energy(Y[k] - d, int(M[k]))) / (2 * h)
        assert rate == pytest.approx(power[k], rel=1e-6, abs=1e-9 * scale)


# ----------------------------------------------------------------------------- 4. the cone
def test_the_contact_force_stays_in_the_cone_along_a_sliding_gait():
    """P_L = 5 ms pulses (P_Area = 10 ms) with μ = 0.5: the robot slides at times; sliding,
    |F_t| = μ N (up to roundoff: ŝ is a unit vector) and F is Newton's law of the sliding q̈;
    rolling, |F_t| <= μ N, but at the instants where the contact leaves the cone (a new pulse
    at a stance switch), where the next record, at the same time, slides."""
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
    """μ = 0.1, P_L = 5 ms, P_Area = 4 ms: every stance switch onto one foot has an impulse in
    the cone; those whose sticking impulse left it slide (onto the slide state) with the
    impulse on the cone's surface. Without the cone the same gait's impulses leave it."""
    mu = 0.1
    tr = _gait(mu, 5.0, 4.0)
    assert tr.status == "ok"
    imp = tr.impacts
    single = np.array([k == "impact" for k in imp.kind])
    assert single.sum() >= 5
    lam = imp.impulse[single]
    assert np.all(lam[:, 2] > 0.0)
    lt = np.hypot(lam[:, 0], lam[:, 1])
    assert np.all(lt <= mu * lam[:, 2] * (1.0 + 1e-9))
    sliding = imp.mode_after[single] >= core.MODE_SA
    assert sliding.sum() >= 2
    np.testing.assert_allclose(lt[sliding], mu * lam[sliding, 2], rtol=1e-12)
    # the stats keep the same impulses (3 per single-support switch)
    kept = [np.asarray(v) for v in tr.stats["impulse"] if len(v) == 3]
    np.testing.assert_array_equal(np.array(kept), lam)
    free = _gait(None, 5.0, 4.0)
    fi = free.impacts.impulse[np.array([k == "impact" for k in free.impacts.kind])]
    assert np.any(np.hypot(fi[:, 0], fi[:, 1]) > mu * fi[:, 2])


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
    """The sliding gait of the cone test: each stick ends a slide whose slip fell from well
    above SLIP_STOP to at most SLIP_STOP; the rolling contact after it is inside the cone."""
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
        assert V.max() > 1e3 * core.SLIP_STOP
        assert V[-1] <= core.SLIP_STOP
        assert V[-1] < 1e-3 * V.max()
        assert math.hypot(F[post, 0], F[post, 1]) <= mu * F[post, 2] * (1.0 + 1e-9)
        np.testing.assert_array_equal(Y[post, core.N_YC :], 0.0)


# ----------------------------------------------------------------------------- 8. Painlevé
def test_a_painleve_slide_fails_loudly():
    """A slide whose friction direction lifts the contact's normal response (J_n M⁻¹ Gᵀ <= 0
    with G = J_n − μ ŝᵀ J_t) has no solution: the dynamics raise DynamicsError, and a robot
    started there ends its call with "non_finite" instead of integrating a nan."""
    y = _full(REST)
    q = ReferenceModel(P0).coordinates(y, core.MODE_A)
    qd = ReferenceModel(P0).velocities(y, core.MODE_A, q)
    y[core.I_DX : core.I_DY + 1] = qd[4:6]  # the slide at rest (v_t = 0)
    M, J = np.empty((7, 7)), np.empty((3, 7))
    gk.mass_matrix.py_func(q, P0.to_array(), M)
    gk.contact_jacobian_a.py_func(q, P0.to_array(), J)
    A = J @ np.linalg.solve(M, J.T)
    c = A[2, :2]  # J_n M⁻¹ J_tᵀ: w = A_nn − μ ŝ · c
    s0 = tuple(c / np.hypot(*c))
    mu = 2.0 * A[2, 2] / np.hypot(*c)  # w = −A_nn
    p = dataclasses.replace(P0, mu=mu)
    model = ReferenceModel(p)
    with pytest.raises(DynamicsError, match="Painlev"):
        model.kkt(y, core.MODE_SA, s0)
    robot = make_robot(p, 0.0, y, core.MODE_SA)
    robot.slip = np.array(s0)
    assert robot.advance(0.01, 0.0, 0.0, 0.0) == "non_finite"
    assert np.all(np.isfinite(robot.y))
    # the counterpart: against the other way the same slide is fine
    _, _, qdd, lam = model.kkt(y, core.MODE_SA, (-s0[0], -s0[1]))
    assert np.all(np.isfinite(qdd)) and lam[0] > 0.0


# ----------------------------------------------------------------------------- start rule
def _plain_iteration(model, y, mode, n=50, tol=1e-12):
    """The start rule's fixed-point iteration alone: (direction, converged)."""
    p0 = dataclasses.replace(model.params, mu=1e-300)  # μ -> 0: the frictionless slide
    free = ReferenceModel(p0, model.beta)
    a = _tangential_acc(free, y, mode, (1.0, 0.0))
    s = a / np.hypot(*a)
    for _ in range(n):
        a = _tangential_acc(model, y, mode, tuple(s))
        s_new = a / np.hypot(*a)
        if np.hypot(*(s_new - s)) < tol:
            return s_new, True
        s = s_new
    return s, False


@pytest.mark.parametrize("ratio", [10.0, 3.0, 1.2, 1.02])
def test_the_start_direction_is_the_consistent_slide(ratio):
    """From rest the slide starts along s0 with a_t = k s0, k > 0: its friction opposes the
    slip it starts. Far outside the cone (μ = ρ0 / 10) the start rule's fixed-point iteration
    converges to it within its 50 iterations; at μ = ρ0 / 3 it needs more, and closer to the
    cone (ρ0 / 1.2, ρ0 / 1.02) it turns back and forth for ever; there the reference solves for
    the same fixed point directly."""
    p = dataclasses.replace(P0, mu=_rest_ratio(SLOPE) / ratio)
    model = ReferenceModel(p, SLOPE)
    y = _full(REST)
    model.slide_from_rolling(y, core.MODE_A)
    s0 = np.array(model.slide_start(y, core.MODE_SA))
    assert np.hypot(*s0) == pytest.approx(1.0, abs=1e-14)
    a = _tangential_acc(model, y, core.MODE_SA, tuple(s0))
    assert float(a @ s0) > 0.0
    assert abs(a[0] * s0[1] - a[1] * s0[0]) <= 1e-9 * np.hypot(*a)
    s_plain, converged = _plain_iteration(model, y, core.MODE_SA)
    assert converged == (ratio == 10.0)
    if ratio <= 3.0:
        s_plain, converged = _plain_iteration(model, y, core.MODE_SA, n=2000)
        assert converged == (ratio == 3.0)
    if converged:
        np.testing.assert_allclose(s0, s_plain, atol=1e-11)


# ----------------------------------------------------------------------------- carried s0
def test_the_slide_direction_is_carried_across_calls():
    """A slide split into calls carries its s0 (`ReferenceRobot.slip`) and ends where one call
    ends; a call that ends off a slide clears it."""
    robot, p, _ = _slope_slide()
    s0 = robot.slip.copy()
    t_end = 4e-3
    assert robot.advance(t_end, 0.0, 0.0, 0.0) == "time" and robot.mode == core.MODE_SA
    np.testing.assert_array_equal(robot.slip, s0)  # no re-aim on the way
    split, _, _ = _slope_slide()
    for t_stop in np.linspace(1e-3, t_end, 4):
        assert split.advance(t_stop, 0.0, 0.0, 0.0) == "time"
        np.testing.assert_array_equal(split.slip, s0)
    scale = np.abs(robot.y).max()
    np.testing.assert_allclose(split.y, robot.y, rtol=1e-8, atol=1e-10 * scale)
    while robot.mode >= core.MODE_SA:  # on to the end of the slide
        ev = robot.advance(0.1, 0.0, 0.0, 0.0)
        assert ev not in TERMINAL
        assert (np.hypot(*robot.slip) > 0.0) == (robot.mode >= core.MODE_SA)
    np.testing.assert_array_equal(robot.slip, 0.0)
