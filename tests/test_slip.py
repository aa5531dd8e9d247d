"""The friction cone with sliding (finite ``mu``) in the compiled core.

A single-support contact whose tangential force leaves the cone |F_t| <= μ N slides with
kinetic friction −μ N d: exactly against the slip while it is fast, along the slide's
consistent direction while it is slow; it sticks again when its slip stops; impacts whose
sticking impulse leaves the cone slide on the cone's edge. ``mu = inf`` is the paper's no-slip
model, bit for bit.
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
from tests.test_flight import assert_mirror_images

P0 = BigFootParams()
SLIDES = tuple(range(core.MODE_SA, core.MODE_DSS))
ROLLING = (core.MODE_A, core.MODE_B, core.MODE_C, core.MODE_D)


def _gait(pulse_length=5e-3, pulse_area=10e-3):
    return HeelStrike(math.radians(60), math.radians(20), pulse_length, pulse_area)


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
    """F_t · v_t <= 0 wherever the slip is tracked (|v_t| > SLIP_STOP), and exactly against
    the slip wherever the slide must be fast (|v_t| > ``slow_slip_speed``: a slow slide turns
    fast there).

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
    fast = v > tr.params.slow_slip_speed * (1.0 + 1e-9)
    assert tracked.sum() > 50 and fast.sum() > 20 and (tracked & ~fast).sum() > 20
    assert np.all(power[tracked] <= 1e-9 * scale[tracked])
    assert np.all(power[~tracked] <= tr.params.mu * N[~tracked] * core.SLIP_STOP)
    assert np.sum(power[tracked]) < 0.0  # the slides do dissipate
    assert np.all(power[fast] <= -(1.0 - 1e-9) * scale[fast])  # exactly against the slip


@pytest.mark.parametrize("law", ["coulomb", "tanh"])
def test_a_slide_loses_the_work_of_its_kinetic_and_rolling_friction(law):
    """Field and leg damping off, the slide from rest on a slope: the energy it loses is the
    work of the kinetic friction F_t · v_t plus that of the rolling friction the loaded slide
    keeps on the stance leg's pitch, φ and ψ: −c |v| on a slipping Coulomb slot (a stuck one
    does no work), −c tanh(v/ε) v regularised; and the rolling part is a real share of it."""
    _, F = _at_rest_on_one_foot(math.inf)
    p = _with(0.9 * math.hypot(F[0], F[1]) / F[2], c_f1=0.0, friction_model=law)
    y0 = np.zeros(8)
    y0[2] = 1e-3
    tr = simulate(p, None, t_end=0.0019, slope=0.3, initial=y0, rtol=1e-10, atol=1e-12, hmax=2e-6)
    assert [e for _, e in tr.events] == ["slide"]
    k = np.flatnonzero(tr.mode == core.MODE_SA)
    k = k[np.diff(tr.t[k], prepend=-1.0) > 0.0]  # one sample per time
    assert len(k) > 100
    Y = tr.internal_states()[k]
    Fk = tr.contact_force[k]
    pa = p.to_array()
    w = np.empty(core.W_SIZE)
    slips = np.array([slip_speed(y, core.MODE_SA, pa, w)[1:] for y in Y])
    kinetic = np.einsum("ij,ij->i", Fk[:, :2], slips)
    eps = p.friction_eps
    slots = ((p.c_r1, core.I_DTH1), (p.c_r2, core.I_DPHI), (p.c_r2, core.I_DPSI))
    if law == "coulomb":
        rolling = -sum(c * np.abs(Y[:, i]) for c, i in slots)
    else:
        rolling = -sum(c * np.tanh(Y[:, i] / eps) * Y[:, i] for c, i in slots)
    t = tr.t[k]
    E = tr.energy[k]
    loss = E[0] - E[-1]
    work_k = -np.trapezoid(kinetic, t)
    work_r = -np.trapezoid(rolling, t)
    assert loss > 0.0 and work_r > 0.1 * loss
    assert work_k + work_r == pytest.approx(loss, rel=1e-3)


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


def test_a_coulomb_slide_holds_a_stuck_slot_and_the_regularised_one_creeps():
    """The slide from rest on a slope: under the Coulomb law its yaw slot (c_r2 on ψ) starts
    stuck and holds (ψ̇ exactly 0 until the stance switch; the holding torque it needs stays
    within ±c_r2 and is not 0), where the regularised law of the slide yaws the robot."""
    from bigfoot_gym.sim.dynamics import rhs

    _, F = _at_rest_on_one_foot(math.inf)
    y0 = np.zeros(8)
    y0[2] = 1e-3
    yaw = {}
    for law in ("coulomb", "tanh"):
        p = _with(0.9 * math.hypot(F[0], F[1]) / F[2], friction_model=law)
        tr = simulate(p, None, t_end=0.0019, slope=0.3, initial=y0, hmax=2e-5)
        assert [e for _, e in tr.events] == ["slide"]
        k = np.flatnonzero(tr.mode == core.MODE_SA)
        assert len(k) > 5
        Y = tr.internal_states()[k]
        yaw[law] = np.abs(Y[:, core.I_DPSI]).max()
        if law == "coulomb":
            pa, w = p.to_array(), np.zeros(core.W_SIZE)
            for y in Y:
                assert rhs(y, np.int64(core.MODE_SA), pa, 0.3, np.zeros(3), w, np.zeros(core.N_Y))
                tau = w[core.W_HOLD[0] + 2]
                assert 0.0 < abs(tau) <= p.c_r2
    assert yaw["coulomb"] == 0.0
    assert yaw["tanh"] > 1e-6  # rad/s: the regularised slide creeps in yaw


def test_a_former_stick_slip_paradox_of_random_pulses_goes_on():
    """An episode of uniform random pulses at μ = 1 (`SpeedEnv`, reset seed 17, its first
    action) whose slide, with the regularised rolling friction in slides, started without the
    holding torques of the rolling state's stuck slots and alternated stick and slip at one
    instant until the run failed: with the slide's own Coulomb slots it goes on."""
    from bigfoot_gym.envs.tasks import SpeedEnv

    env = SpeedEnv(params=_with(1.0))
    env.reset(seed=17)
    action = np.array([0.10522302, 0.1878484, 0.69658244, -0.7090529], dtype=np.float32)
    *_, term, trunc, info = env.step(action)
    assert info["termination"] != "failed"
    assert {"slide_a", "slide_c"} & set(info["contact_states"])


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


@pytest.mark.parametrize(
    "mu, pulse_length, pulse_area",
    [(0.3, 22.5e-3, 10e-3), (0.2, 5e-3, 10e-3), (1.0, 0.1, 0.1)],
    ids=["0.3-22.5ms", "0.2-5ms", "1-100ms-Pm1"],
)
def test_gaits_that_met_a_stick_slip_paradox_walk_on(mu, pulse_length, pulse_area):
    """Gaits whose slides met a stick-slip paradox (stick and slip alternating at one instant,
    ending the run as "failed") while a slide dropped the foot's rolling friction: a loaded
    slide keeps it (regularised), and they walk through their slides for 2 s."""
    tr = simulate(_with(mu), _gait(pulse_length, pulse_area), t_end=2.0)
    assert tr.status == "ok", tr.reason
    names = {core.MODE_NAMES[m] for m in np.unique(tr.mode)}
    assert any(n.startswith("slide") for n in names)
    assert tr.x[-1] > 0.03  # m: it walks forward


def test_stick_chatter_at_one_instant_ends_the_run():
    """The guard against stick-slip chatter (`hybrid.transition`): a slide that stops and
    sticks again and again within STICK_CHATTER counts its sticks, and the stick after
    MAX_STICKS such ones ends the run with EV_FAIL_EVENTS instead of letting it hang."""
    from bigfoot_gym.sim.hybrid import transition

    p = _with(0.5).to_array()
    y = np.zeros(core.N_Y)
    y[core.I_PHI] = 0.2  # at rest on leg A's inner edge, sliding with zero slip
    state = core.new_solver_state()
    opts = core.make_opts()
    w = np.zeros(core.W_SIZE)
    b = np.zeros(3)
    y_pre = np.zeros(core.N_Y)
    out = []
    for _ in range(core.MAX_STICKS + 2):
        fs = np.array([1.0, 0.0, 0.0])
        yy = y.copy()
        ev, mode = transition(
            yy,
            np.int64(core.MODE_SA),
            np.int64(core.G_FRICTION),
            0.1,
            p,
            0.0,
            b,
            opts,
            state,
            w,
            fs,
            y_pre,
        )
        out.append(int(ev))
    assert out[: core.MAX_STICKS + 1] == [core.EV_STICK] * (core.MAX_STICKS + 1)
    assert out[-1] == core.EV_FAIL_EVENTS
    assert state[core.S_STICKS] == core.MAX_STICKS + 1
    # sticks further apart than STICK_CHATTER reset the count
    state = core.new_solver_state()
    for k in range(core.MAX_STICKS + 5):
        ev, _ = transition(
            y.copy(),
            np.int64(core.MODE_SA),
            np.int64(core.G_FRICTION),
            0.1 + 1e-6 * k,
            p,
            0.0,
            b,
            opts,
            state,
            w,
            np.array([1.0, 0.0, 0.0]),
            y_pre,
        )
        assert ev == core.EV_STICK
    assert state[core.S_STICKS] == 0.0


def test_slip_episodes_are_mirror_symmetric():
    """The mirrored start (leg B, −φ) on the same slope slides in the mirror image.

    The slide from rest and the three stance switches that follow it, each onto a sliding
    foot (4.6 ms). The double support that comes next is left out: its Coulomb friction
    state amplifies roundoff to about 5e-6 of the scales within 15 ms.
    """
    _, F = _at_rest_on_one_foot(math.inf)
    mu = 0.9 * math.hypot(F[0], F[1]) / F[2]
    runs = []
    for sign in (1.0, -1.0):
        y0 = np.zeros(8)
        y0[2] = sign * 1e-3
        runs.append(
            simulate(_with(mu), None, t_end=0.0046, slope=0.3, initial=y0, rtol=1e-10, atol=1e-12)
        )
    t1, t2 = runs
    assert [e[1] for e in t1.events] == ["slide", "impact", "impact", "impact"]
    assert {core.MODE_NAMES[m] for m in t1.mode} == {"a", "slide_a", "slide_b"}
    assert_mirror_images(t1, t2)


def test_a_slip_episode_converges_as_the_tolerance_tightens():
    """Event times and the final state of a slide on a slope converge with rtol (1e-6 .. 1e-12)."""
    _, F = _at_rest_on_one_foot(math.inf)
    mu = 0.9 * math.hypot(F[0], F[1]) / F[2]
    y0 = np.zeros(8)
    y0[2] = 1e-3
    runs = {}
    for rtol in (1e-6, 1e-8, 1e-10, 1e-12):
        tr = simulate(
            _with(mu), None, t_end=0.02, slope=0.3, initial=y0, rtol=rtol, atol=1e-2 * rtol
        )
        runs[rtol] = (np.array([e[0] for e in tr.events]), [e[1] for e in tr.events], tr.final)
    t_ref, names, y_ref = runs[1e-12]
    assert names[0] == "slide" and "impact" in names
    errors = []
    for rtol in (1e-6, 1e-8, 1e-10):
        t_ev, n, y = runs[rtol]
        assert n == names
        errors.append((np.abs(t_ev - t_ref).max(), np.abs(y - y_ref).max()))
    errors = np.array(errors)
    assert np.all(np.diff(errors, axis=0) < 0.0)  # both shrink at every tightening
    assert errors[-1, 0] < 1e-10 and errors[-1, 1] < 1e-8


def test_a_painleve_slide_has_no_dynamics_in_the_core():
    """A slide whose friction direction makes the normal response J_n M⁻¹ Gᵀ <= 0 (G = J_n −
    μ s0ᵀ J_t) has no solution: the core's sliding dynamics report a failure (which ends the
    run as "non_finite") instead of returning a negative or infinite normal force; the slide
    the other way is fine.

    The Delassus entries come from the generated mass matrix and contact Jacobian, solved in
    numpy; μ is chosen so that J_n M⁻¹ Gᵀ = −J_n M⁻¹ J_nᵀ along s0.
    """
    from bigfoot_gym._generated import kernels as gk

    y = np.zeros(core.N_Y)
    y[core.I_PHI] = 0.2  # at rest on leg A's inner edge (the slide's rates are all 0)
    pa = P0.to_array()
    q = np.zeros(7)
    q[2] = 0.2
    q[6] = gk.height(core.MODE_A, q, pa)
    M, J = np.empty((7, 7)), np.empty((3, 7))
    gk.mass_matrix(q, pa, M)
    gk.contact_jacobian(core.MODE_A, q, pa, J)
    A = J @ np.linalg.solve(M, J.T)
    c = A[2, :2]
    s0 = c / np.hypot(*c)
    mu = 2.0 * A[2, 2] / np.hypot(*c)
    p = dataclasses.replace(P0, mu=mu).to_array()
    w = np.zeros(core.W_SIZE)
    dy = np.zeros(core.N_Y)
    b = np.zeros(3)
    # a fast slide at rest (v_t = 0) takes its friction along s0; its Coulomb slots slip (a
    # stuck one would hold its coordinate and change J_n M⁻¹ Gᵀ)
    slots = [1.0, 1.0, 1.0]
    fs = np.array([*s0, 0.0, *slots])
    assert not core.deriv_free(y, np.int64(core.MODE_SA), p, 0.0, b, w, dy, fs)
    fs = np.array([*-s0, 0.0, *slots])
    assert core.deriv_free(y, np.int64(core.MODE_SA), p, 0.0, b, w, dy, fs)
    assert np.all(np.isfinite(dy))
    from bigfoot_gym.sim.dynamics import force_from_rates

    F = np.empty(3)
    force_from_rates(p, 0.0, w, F)  # the ground force of the last dynamics (the slide along −s0)
    assert F[2] > 0.0
    np.testing.assert_allclose(F[:2], mu * F[2] * s0, rtol=1e-9)  # −μ λ (−s0): on the cone


def test_the_slide_converges_as_its_slow_phase_shrinks():
    """The slow phase (`slow_slip_speed`, below which the friction acts along the slide's
    consistent direction): as it shrinks, the slide from rest on a slope and its three
    sliding stance switches converge to the limit of friction against the slip down to 5e-6
    m/s (reference: 1e-5 m/s). Measured: the switch times within 6.6e-8 s at the default
    1e-3 m/s and 5.3e-9 s at 1e-4 m/s."""
    _, F = _at_rest_on_one_foot(math.inf)
    mu = 0.9 * math.hypot(F[0], F[1]) / F[2]
    y0 = np.zeros(8)
    y0[2] = 1e-3

    def run(speed):
        p = _with(mu, slow_slip_speed=speed)
        tr = simulate(p, None, t_end=0.0046, slope=0.3, initial=y0, rtol=1e-10, atol=1e-12)
        assert [e for _, e in tr.events] == ["slide", "impact", "impact", "impact"]
        return np.array([t for t, e in tr.events if e == "impact"]), tr.internal_states()[-1]

    t_ref, y_ref = run(1e-5)
    errs_t, errs_y = [], []
    for speed in (1e-3, 5e-4, 2.5e-4, 1e-4):
        t, y = run(speed)
        errs_t.append(np.max(np.abs(t - t_ref)))
        errs_y.append(np.max(np.abs(y - y_ref)) / np.abs(y_ref).max())
    assert all(a > b for a, b in zip(errs_t, errs_t[1:], strict=False))
    assert all(a > b for a, b in zip(errs_y, errs_y[1:], strict=False))
    assert errs_t[0] > 5.0 * errs_t[-1]  # it is the slow phase that matters, not roundoff
    assert errs_t[0] < 2e-7 and errs_y[-1] < 1e-5


def test_a_slow_slide_takes_a_root_of_its_turn_and_a_fast_one_the_slip():
    """`free.slow_direction` returns a root of c(θ) = a_t(s) × s (checked from the Delassus
    operator in numpy), the one nearest in angle to the guess; the fast phase's friction is
    against the slip: a slide with rates along a chosen slip gets (−μ λ v̂, λ)."""
    from bigfoot_gym.sim.free import contact_operator, slow_direction

    y = np.zeros(core.N_Y)
    y[core.I_PHI] = 0.2
    y[core.I_DTH1] = 3.0
    y[core.I_DPSI] = 2.0
    y[core.I_DPHI] = -1.5
    mu = 0.4
    p = _with(mu).to_array()
    w = np.zeros(core.W_SIZE)
    b = np.zeros(3)
    W, a0 = np.empty((3, 3)), np.empty(3)
    slots = [1.0, -1.0, 1.0]  # the Coulomb slots slip, along the rates (θ̇1, φ̇, ψ̇)
    fs = np.array([1.0, 0.0, 0.0, *slots])
    assert contact_operator(y, np.int64(core.MODE_SA), p, 0.0, b, w, W, a0, fs)

    def turn(th):
        s = np.array([math.cos(th), math.sin(th)])
        lam = -a0[2] / (W[2, 2] - mu * W[2, :2] @ s)
        at = a0[:2] + lam * (W[:2, 2] - mu * W[:2, :2] @ s)
        return at[0] * s[1] - at[1] * s[0], np.hypot(*at)

    grid = np.linspace(-math.pi, math.pi, 3601)
    c = np.array([turn(th)[0] for th in grid])
    roots = grid[np.flatnonzero(np.sign(c[1:]) != np.sign(c[:-1]))]
    assert len(roots) >= 1
    for guess in (0.3, 2.0, -2.5):
        sx, sy = slow_direction(W, a0, mu, math.cos(guess), math.sin(guess))
        th = math.atan2(sy, sx)
        cr, scale = turn(th)
        assert abs(cr) <= 1e-9 * scale
        gap = np.abs(np.angle(np.exp(1j * (roots - guess))))
        assert abs(np.angle(np.exp(1j * (th - guess)))) <= gap.min() + 2.0 * (grid[1] - grid[0])
    # fast: against the slip the rates give
    dy = np.zeros(core.N_Y)
    assert core.deriv_free(y, np.int64(core.MODE_SA), p, 0.0, b, w, dy, fs)
    from bigfoot_gym.sim.dynamics import force_from_rates

    F = np.empty(3)
    force_from_rates(p, 0.0, w, F)
    v, vx, vy = slip_speed(y, np.int64(core.MODE_SA), p, w)
    assert v > 1e-3 and min(abs(vx), abs(vy)) > 0.1 * v and F[2] > 0.0
    np.testing.assert_allclose(F[:2], -mu * F[2] * np.array([vx, vy]) / v, rtol=1e-9, atol=0.0)
