"""Event detection: guards already violated at a segment start, and crossings inside a step.

The compiled core isolates the roots of its kinematic guards on the dense-output polynomial
(`integrator.first_root`) and acts at once on guards that a field switch or an impact left
violated (`hybrid.settle`); the reference backend finds the same events its own way (watch
events at the guards' minima, its own `_violated`). The invariants here do not depend on
either: the ground never pulls on the robot, and the event sequence does not change when the
largest step is cut a hundredfold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation import ConstantField
from bigfoot_gym.sim import core
from bigfoot_gym.sim.integrator import ON_GUARD, ROOT_WIDTH, first_root
from bigfoot_gym.sim.stepper import Stepper

P0 = BigFootParams()
MG = (P0.m_A + P0.m_B + P0.m_C) * P0.g
TERMINAL = {"fall", "lift_off", "non_finite", "step_underflow", "too_many_steps", "too_many_events"}


# ----------------------------------------------------------------------- root isolation
def _earliest_root(a, on):
    """Earliest root in (0, 1] of the quartic a (power coefficients), by numpy's eigenvalues."""
    r = np.roots(a[::-1])
    r = r[np.abs(r.imag) < 1e-9].real
    lo = 1e-9 if on else 0.0
    r = np.sort(r[(r > lo) & (r <= 1.0)])
    return r


def _dips(rng):
    """A quartic positive at 0 and 1 whose minimum dips just below zero in between."""
    t1, t2 = np.sort(rng.uniform(0.05, 0.95, 2))
    while t2 - t1 < 1e-3:
        t1, t2 = np.sort(rng.uniform(0.05, 0.95, 2))
    c3 = rng.uniform(1.5, 3.0)
    # (θ − t1)(θ − t2)(θ² + c3) has its only roots in (0, 1) at t1 and t2, both simple
    quad = np.polynomial.polynomial.polyfromroots([t1, t2])
    return np.polynomial.polynomial.polymul(quad, [c3, 0.0, 1.0])


@pytest.mark.parametrize("seed", range(4))
def test_first_root_brackets_the_earliest_root_of_random_quartics(seed):
    rng = np.random.default_rng(seed)
    stack = np.empty((64, 7))
    checked = 0
    for _ in range(500):
        a = rng.normal(size=5)
        a[0] = abs(a[0]) + 1e-3
        roots = _earliest_root(a, False)
        lo, hi = first_root(a, stack)
        if roots.size == 0:
            assert (lo, hi) == (2.0, 2.0), a
            continue
        checked += 1
        r = roots[0]
        assert lo - 1e-12 <= r <= hi + 1e-12, (a, r, lo, hi)
        pv = np.polynomial.polynomial.polyval
        assert pv(lo, a) > 0.0 and pv(hi, a) <= 1e-12
        # the bracket holds one root, or is at the resolution of the search
        assert np.sum((roots > lo) & (roots <= hi)) == 1 or hi - lo <= ROOT_WIDTH
    assert checked > 100


def test_first_root_finds_a_dip_that_comes_back_within_the_step():
    """Positive at both ends, two roots inside: the end-point signs alone would miss both."""
    rng = np.random.default_rng(5)
    stack = np.empty((64, 7))
    for _ in range(200):
        a = _dips(rng)
        roots = _earliest_root(a, False)
        assert roots.size == 2 and np.polynomial.polynomial.polyval(1.0, a) > 0.0
        lo, hi = first_root(a, stack)
        assert lo <= roots[0] <= hi < roots[1], (roots, lo, hi)


def test_first_root_from_a_guard_it_was_just_put_on():
    """On the guard at θ = 0: the start does not count, a fall below −ON_GUARD does."""
    stack = np.empty((64, 7))
    # θ (0.5 − θ)(1 + θ²): leaves zero upward, comes back at 0.5
    a = np.polynomial.polynomial.polymul([0.0, 0.5, -1.0], [1.0, 0.0, 1.0])
    lo, hi = first_root(a, stack)
    assert lo <= 0.5 <= hi and hi > 0.0  # the root at 0.5 counts, the start does not
    # moving into the violated side at once: the event is right after the start
    lo, hi = first_root(np.array([0.0, -1.0, 0.0, 0.0, 0.0]), stack)
    assert 0.0 <= lo <= ON_GUARD <= hi
    # leaving upward and staying above
    assert first_root(np.array([0.0, 1.0, 0.0, 0.0, 0.0]), stack) == (2.0, 2.0)
    # a tangent start (zero rate) whose dense output dips by 1e-18 only: no event (this one
    # came from a random pulse train, where counting it repeated an impact at one instant)
    a = np.array([0.0, -0.0, -4.07197574e-10, 2.81941688e-06, -5.95462751e-08])
    assert first_root(a, stack) == (2.0, 2.0)
    # already past the event at the start
    assert first_root(np.array([-1e-9, 1.0, 0.0, 0.0, 0.0]), stack) == (0.0, 0.0)


# -------------------------------------------------------------- violated at the start
def _rest(phi):
    return [0.0, 0.0, phi, 0.0, 0.0, 0.0, 0.0, 0.0]


def _onset_normal_force(P_m, phi_m, y, mode):
    p = P0.to_array()
    b = np.empty(3)
    core.field_vector(P_m, phi_m, 0.0, 0.0, p, b)
    w, F = np.empty(core.W_SIZE), np.empty(3)
    assert core.contact_force(y, mode, p, 0.0, b, w, F)
    return F[2]


@pytest.mark.parametrize("backend", ["numba", "scipy"])
@pytest.mark.parametrize("P_m", [5.0, 4.0])
def test_a_field_that_pulls_the_foot_off_lifts_it_at_once(backend, P_m):
    """φ = 0.2 rad at rest and a field pulling up: N < 0 at onset, so the foot leaves at t = 0.

    Before, the guard N fired only on a sign change inside a step and the robot was
    integrated with the ground pulling it down (N reached −3 mg over 6.6 ms at P_m = 5).
    """
    phi_m = math.radians(-90.0)
    st = Stepper(P0)
    st.reset(_rest(0.2))
    assert _onset_normal_force(P_m, phi_m, st.y, st.mode) < 0.0
    tr = simulate(
        P0, ConstantField(P_m, phi_m, 0.0), t_end=0.05, initial=_rest(0.2), backend=backend
    )
    assert tr.events[0] == (0.0, "lift_off")  # at once, in the air
    assert "touchdown" in [e[1] for e in tr.events]
    assert tr.status in ("ok", "fell") and tr.airtime > 1e-3
    # the trajectory's contact force is the onset force: the ground would pull, N < 0, and
    # no friction coefficient can hold that (the ratio is nan)
    assert tr.normal_force[0] < 0.0 and math.isnan(tr.friction_ratio[0])
    assert tr.normal_force[0] == pytest.approx(_onset_normal_force(P_m, phi_m, st.y, st.mode))


@pytest.mark.parametrize("backend", ["numba", "scipy"])
def test_a_field_that_presses_the_foot_down_does_not_lift_it(backend):
    """The same state with the field reversed: N > 0 at onset and the run goes on."""
    st = Stepper(P0)
    st.reset(_rest(0.2))
    assert _onset_normal_force(1.0, math.radians(90.0), st.y, st.mode) > 0.0
    tr = simulate(
        P0,
        ConstantField(1.0, math.radians(90.0), 0.0),
        t_end=0.02,
        initial=_rest(0.2),
        backend=backend,
    )
    assert tr.status == "ok" and tr.t[-1] == pytest.approx(0.02)
    assert "lift_off" not in [e[1] for e in tr.events] and tr.airtime == 0.0


def test_the_two_backends_find_the_same_events_after_a_violent_onset():
    """Both integrate the same pulse train through impacts and end in the same way."""
    sched = ConstantField(2.0, math.radians(30.0), math.radians(10.0))
    a = simulate(P0, sched, t_end=0.08, initial=_rest(0.15))
    b = simulate(P0, sched, t_end=0.08, initial=_rest(0.15), backend="scipy")
    assert a.status == b.status
    assert len(a.impacts) == len(b.impacts)
    np.testing.assert_allclose(a.impacts.t, b.impacts.t, atol=1e-6)


# --------------------------------------------------------- random pulse trains
def _train(rng, n=3):
    """Pulses with powers up to the environments' range, 1–300 ms, with rests in between."""
    segs = []
    for _ in range(n):
        segs.append(
            (
                rng.uniform(0.0, 4.0),
                rng.uniform(-math.pi / 2, math.pi / 2),
                rng.uniform(-math.pi / 2, math.pi / 2),
                rng.uniform(1e-3, 0.3),
            )
        )
        segs.append((0.0, 0.0, 0.0, rng.uniform(1e-3, 0.1)))
    return segs


def _run(segs, **opts):
    """The events (name, contact state after) of each constant-field segment, and its end state."""
    st = Stepper(P0, stop_on_edge=True, **opts)
    st.mask |= core.STOP_FLIGHT  # lift-offs, touchdowns, slides and sticks are events too
    st.reset()
    t = 0.0
    out = []
    for P_m, phi_m, psi_m, d in segs:
        t += d
        evs = []
        while True:
            ev = st.advance(t, P_m, phi_m, psi_m)
            if ev == "time":
                break
            evs.append((ev, st.mode))
            if ev in TERMINAL:
                break
        out.append((tuple(evs), st.mode))
        if evs and evs[-1][0] in TERMINAL:
            break
    return out, st


@pytest.mark.parametrize("chunk", range(10))
def test_random_pulse_trains_give_the_same_events_with_a_hundredfold_smaller_step(chunk):
    """500 trains in 10 chunks: default settings and hmax = 50 µs agree pulse by pulse.

    The stream (seed 7) holds trains 216 and 459 (chunks 4 and 9), where the end-point sign
    test of the guards gave other events at the default settings than at hmax = 50 µs (a
    lift-off and an impact missed inside a step: the guard crossed zero and came back).
    """
    rng = np.random.default_rng(7)
    trains = [_train(rng) for _ in range(50 * (chunk + 1))][50 * chunk :]
    for i, segs in enumerate(trains):
        a, _ = _run(segs)
        b, _ = _run(segs, hmax=5e-5)
        assert a == b, (50 * chunk + i, segs)


@pytest.mark.parametrize("seed", range(2))
def test_the_ground_never_pulls_in_random_pulse_trains(seed):
    """At every recorded state of single support the normal force is >= 0 (to 1e-6 m g).

    A negative normal force is a missed lift-off: the ground would hold the foot down. In
    flight no foot's lowest point is below the ground (a missed touchdown).
    """
    rng = np.random.default_rng(2000 + seed)
    p = P0.to_array()
    w, F, b = np.empty(core.W_SIZE), np.empty(3), np.empty(3)
    n_checked = n_air = 0
    for _ in range(25):
        st = Stepper(P0, stop_on_edge=True)
        st.reset()
        st.record(1 << 15)
        t = 0.0
        for P_m, phi_m, psi_m, d in _train(rng):
            t += d
            core.field_vector(P_m, phi_m, psi_m, 0.0, p, b)
            ev = "impact"
            while ev != "time" and ev not in TERMINAL:
                ev = st.advance(t, P_m, phi_m, psi_m)
                T, Y, M = st.take_records()
                for k in range(len(T)):
                    if M[k] == core.MODE_DS:
                        continue
                    if M[k] == core.MODE_FLIGHT:  # in the air no foot is below the ground
                        assert min(core.gap(Y[k], p, 0), core.gap(Y[k], p, 1)) >= -1e-9
                        n_air += 1
                        continue
                    assert core.contact_force(Y[k], int(M[k]), p, 0.0, b, w, F)
                    assert F[2] >= -1e-6 * MG, (T[k], F[2] / MG)
                    n_checked += 1
            if ev in TERMINAL:
                break
    assert n_checked > 500 and n_air > 0


@pytest.mark.parametrize("mode", range(core.MODE_DS + 1), ids=core.MODE_NAMES[: core.MODE_DS + 1])
def test_the_kinematic_guards_are_the_references(mode):
    """The lines of `guard_lines` (the polynomials searched for roots) are the reference guards."""
    from bigfoot_gym.sim.guards import guard_lines, line_value
    from bigfoot_gym.sim.reference import ReferenceModel

    rng = np.random.default_rng(mode)
    p = P0.to_array()
    model = ReferenceModel(P0)
    L = np.empty((2, 3))
    alpha, edge, side = core.alpha_of(p), P0.edge_angle, 0.5 * math.pi
    lo, hi = {
        core.MODE_A: (0, alpha),
        core.MODE_B: (-alpha, 0),
        core.MODE_C: (alpha, edge),
        core.MODE_D: (-edge, -alpha),
        core.MODE_E: (edge, side),
        core.MODE_F: (-side, -edge),
        core.MODE_DS: (0, 0),
    }[mode]
    for _ in range(20):
        y = rng.normal(scale=0.5, size=core.N_Y)
        y[core.I_PHI] = rng.uniform(lo, hi)
        fs = rng.choice([-1.0, 1.0], 3)  # slipping friction slots (a line each)
        kin = 0
        for k in range(core.N_GUARDS):
            n = guard_lines(mode, k, p, fs, L)
            if n > 0:
                kin += 1
                ref = model.guard(y, mode, k, tuple(fs))
                assert line_value(y, L, n) == pytest.approx(ref, abs=1e-15), k
        assert kin == (5 if mode == core.MODE_DS else 6)


def test_a_drive_whose_events_do_not_move_the_time_ends_as_failed():
    """A backend that keeps switching at one instant (Zeno) cannot hang `drive`."""
    from bigfoot_gym.sim.drive import MAX_FROZEN_EVENTS, drive
    from bigfoot_gym.sim.schedule import NoField

    class Stuck:
        y = np.zeros(core.N_Y)
        y_pre = np.zeros(core.N_Y)
        mode = core.MODE_A
        mode_pre = core.MODE_A
        t = 0.01
        coil = np.zeros(3)
        calls = 0

        def advance(self, t_stop, P_m, phi_m, psi_m):
            self.calls += 1
            return "impact"

        def impact_detail(self):
            return None

    robot = Stuck()
    log = drive(robot, NoField(), 1.0)
    assert log.status == "failed" and "Zeno" in log.reason
    assert robot.calls == MAX_FROZEN_EVENTS + 1


@pytest.mark.parametrize("mode", range(5))
@pytest.mark.parametrize("law", ["coulomb", "tanh"])
def test_the_written_out_guards_are_the_lines(mode, law):
    """`guards` writes the kinematic guards out for speed; they equal `guard_lines`' lines."""
    from dataclasses import replace

    from bigfoot_gym.sim.guards import guard_lines, line_value

    rng = np.random.default_rng(10 + mode)
    p = replace(P0, friction_model=law).to_array()
    L, g, w, b = np.empty((2, 3)), np.empty(core.N_GUARDS), np.empty(core.W_SIZE), np.zeros(3)
    for _ in range(50):
        y = rng.normal(scale=0.6, size=core.N_Y)
        fs = rng.choice([-1.0, 0.0, 1.0], 3)
        core.guards(y, mode, p, 0.0, b, w, g, 0, fs)
        for k in range(core.N_GUARDS):
            n = guard_lines(mode, k, p, fs, L)
            if n > 0:
                assert g[k] == line_value(y, L, n), (k, n)
            elif n < 0:
                assert g[k] == 1.0


def test_the_reach_bound_holds_on_the_dense_output():
    """No component of the dense output moves further within a step than `dense_reach` says,
    so skipping a guard line that starts further from zero cannot miss a crossing."""
    from bigfoot_gym.sim.integrator import dense, dense_reach

    rng = np.random.default_rng(3)
    out = np.empty(core.N_Y)
    for _ in range(200):
        y0 = rng.normal(size=core.N_Y)
        K = rng.normal(scale=rng.uniform(0.1, 100.0), size=(7, core.N_Y))
        h = rng.uniform(1e-6, 5e-3)
        reach = np.array([dense_reach(K, h, i) for i in range(core.N_Y)])
        for th in np.linspace(0.0, 1.0, 41):
            dense(y0, K, h, th, out)
            assert np.all(np.abs(out - y0) <= reach * (1 + 1e-12) + 1e-300)


def test_the_parabola_check_finds_a_dip_between_two_positive_ends():
    """`_dip` points at the minimum of a force guard that dips below half its end values, and
    at nothing for one that stays high or is monotone."""
    from bigfoot_gym.sim.hybrid import _dip

    # g(θ) = (θ − 0.4)² − 0.01 through θ = 0, 1 and the midpoint: minimum −0.01 at 0.4
    g = lambda th: (th - 0.4) ** 2 - 0.01  # noqa: E731
    th = _dip(g(0.0), g(1.0), 0.5, g(0.5))
    assert th == pytest.approx(0.4, abs=1e-12)
    # the same parabola through the previous step's start (θ = −0.7)
    assert _dip(g(0.0), g(1.0), -0.7, g(-0.7)) == pytest.approx(0.4, abs=1e-12)
    assert _dip(1.0, 0.9, 0.5, 0.95) == 2.0  # monotone
    assert _dip(1.0, 1.0, 0.5, 0.9) == 2.0  # dips, but stays above half the ends
