"""The feet's outer edges (contact states e, f) in the compiled core.

Beyond the roll φ_o = asin(foot_outer / H_B) the robot pivots on the circle where the sole
sphere meets the foot's outer face (`BigFootParams.foot_outer`); it falls when its centre of
mass passes over that edge (the tipping margin, guard `core.G_TIP`) or when the outer face
lies flat on the platform (|φ| = π/2). Narrow feet (4.2 mm, φ_o ≈ 31.7°, static tipping at
about 50.6°) make the edge reachable; the default foot (the sole reaching where the first
calibration's roll limit sat) tips only past π/2, so it falls on its side.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.actuation.schedules import ConstantField
from bigfoot_gym.sim import core
from bigfoot_gym.sim.guards import tip_margin
from tests import kin_np
from tests.test_flight import assert_mirror_images, mirror

P0 = BigFootParams()
NARROW = dataclasses.replace(P0, foot_outer=4.2e-3)
CONSERVATIVE = dataclasses.replace(NARROW, c_r1=0.0, c_r2=0.0, c_f1=0.0)
TIGHT = {"rtol": 1e-11, "atol": 1e-13}
E, F = core.MODE_E, core.MODE_F


def names(tr):
    """The contact states a trajectory visits, in order (each once)."""
    return [core.MODE_NAMES[m] for m in dict.fromkeys(tr.mode.tolist())]


def switch_times(tr):
    """The times at which the recorded contact state changes (the events' samples)."""
    return tr.t[1:][np.diff(tr.mode) != 0]


def rest_on(phi):
    """At rest with both legs vertical at roll φ (8 values)."""
    return [0.0, 0.0, phi, 0.0, 0.0, 0.0, 0.0, 0.0]


# ----------------------------------------------------------------------------- geometry
def test_the_outer_edge_contact_is_the_lowest_point_of_the_edge_circle_and_rolls():
    """Independent construction: the circle of radius H_o at lateral offset foot_outer.

    At random poses on the edge, the contact point of state e (f) is the lowest point of leg
    A's (B's) outer-edge circle, at height 0 with the base height of the state, and the
    core's base velocity makes that material point's velocity zero (no slip), from the
    independent frames and angular velocities of `tests.kin_np`.
    """
    p = NARROW
    pa = p.to_array()
    rng = np.random.default_rng(4)
    ang = np.linspace(-math.pi, math.pi, 400001)
    for mode, side in ((E, -1.0), (F, 1.0)):
        for _ in range(10):
            phi = -side * rng.uniform(p.edge_angle, 1.4)
            y = np.zeros(core.N_Y)
            y[:4] = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), phi, rng.uniform(-3, 3)]
            y[4:8] = rng.normal(size=4)
            y[8:10] = rng.normal(scale=1e-3, size=2)
            q, qd = np.empty(7), np.empty(7)
            core.fill_rates(y, mode, pa, q, qd, np.empty(4), np.empty((7, 4)), np.empty((3, 4)))
            C1, C2, C3, C4 = kin_np.frames(*q[:4])
            i2, j2, k2 = C2[:, 0], C2[:, 1], C2[:, 2]
            centre = q[4:7] + side * p.foot_outer * j2
            circle = centre[:, None] + p.H_o * (
                np.cos(ang)[None, :] * i2[:, None] + np.sin(ang)[None, :] * k2[:, None]
            )
            low = circle[:, np.argmin(circle[2])]
            assert low[2] == pytest.approx(0.0, abs=1e-9)
            offset = np.empty(3)
            gk.contact_offset(mode, q, pa, offset)
            np.testing.assert_allclose(q[4:7] + offset, low, atol=1e-9)
            # the material point of the stance leg at the contact does not move
            w_leg = kin_np.bodies(q, qd, p)[0 if mode == E else 1][3]
            v = qd[4:7] + np.cross(w_leg, offset)
            assert np.max(np.abs(v)) <= 1e-12 * (1 + np.max(np.abs(qd)))


def test_the_edge_switch_is_continuous_in_contact_point_height_and_velocity():
    """At |φ| = φ_o the sole's and the outer edge's contact points and base velocities agree."""
    pa = NARROW.to_array()
    rng = np.random.default_rng(5)
    for sole, edge, sign in ((core.MODE_C, E, 1.0), (core.MODE_D, F, -1.0)):
        y = np.zeros(core.N_Y)
        y[:4] = [0.2, -0.3, sign * NARROW.edge_angle, 0.7]
        y[4:8] = rng.normal(size=4)
        qa, qda, qb, qdb = (np.empty(7) for _ in range(4))
        scratch = (np.empty(4), np.empty((7, 4)), np.empty((3, 4)))
        core.fill_rates(y, sole, pa, qa, qda, *scratch)
        core.fill_rates(y, edge, pa, qb, qdb, *scratch)
        np.testing.assert_allclose(qa, qb, atol=1e-15)
        np.testing.assert_allclose(qda, qdb, atol=1e-12)
        oa, ob = np.empty(3), np.empty(3)
        gk.contact_offset(sole, qa, pa, oa)
        gk.contact_offset(edge, qb, pa, ob)
        np.testing.assert_allclose(oa, ob, atol=1e-15)


# ----------------------------------------------------------------------------- tipping
def test_the_tipping_margin_vanishes_at_the_static_tipping_angle():
    """The generated margin is zero at `tipping_angle` (a hand formula), with its sign change.

    Equal and unequal leg masses, both feet, any yaw (flat ground).
    """
    for p in (NARROW, dataclasses.replace(NARROW, m_A=0.115e-3, m_B=0.09e-3)):
        pa = p.to_array()
        for mode, foot, sign in ((E, "A", 1.0), (F, "B", -1.0)):
            phi = p.tipping_angle(foot)
            for psi in (0.0, 1.1, -2.5):
                y = np.zeros(core.N_Y)
                y[core.I_PHI] = sign * phi
                y[core.I_PSI] = psi
                assert abs(tip_margin(y, np.int64(mode), pa, 0.0)) < 1e-12
                y[core.I_PHI] = sign * (phi - 1e-4)
                assert tip_margin(y, np.int64(mode), pa, 0.0) > 0.0
                y[core.I_PHI] = sign * (phi + 1e-4)
                assert tip_margin(y, np.int64(mode), pa, 0.0) < 0.0
    # the margin is a length: about foot_outer at the edge angle on flat ground (COM below D)
    y = np.zeros(core.N_Y)
    y[core.I_PHI] = NARROW.edge_angle
    assert 0.5e-3 < tip_margin(y, np.int64(E), NARROW.to_array(), 0.0) < NARROW.foot_outer


@pytest.mark.parametrize("delta, outcome", [(-0.01, "rolls back"), (0.01, "falls")])
def test_at_rest_on_the_edge_it_rolls_back_below_the_tipping_angle_and_falls_above(delta, outcome):
    """The static tipping angle is where the robot's fate changes (field and friction off).

    (With the calibrated roll friction c_r2 the small restoring torque near the tipping angle
    is held: 0.02 rad inside it, m g times the margin is below c_r2.)
    """
    phi = CONSERVATIVE.tipping_angle() + delta
    tr = simulate(CONSERVATIVE, None, t_end=0.3, initial=rest_on(phi))
    assert tr.mode[0] == E
    if outcome == "falls":
        assert tr.status == "fell"
        assert tr.events == [(0.0, "fall")]  # the margin is already past zero: at once
    else:
        assert tr.status == "ok"
        assert names(tr)[:3] == ["e", "c", "a"]


def test_a_slope_moves_the_tipping_angle_towards_downhill_of_the_gravity_vertical():
    """On a slope the margin uses the space vertical: the downhill foot tips earlier.

    With the shaft pointing down the slope line (ψ = π/2: j2 along the slope's x), rolling
    toward the downhill side tips at a smaller roll than on flat ground, and toward the
    uphill side at a larger one; the shift is the slope angle to first order.
    """
    pa = NARROW.to_array()
    beta = math.radians(5)

    def tip_phi(mode, psi, beta):
        sign = 1.0 if mode == E else -1.0
        y = np.zeros(core.N_Y)
        y[core.I_PSI] = psi

        def m(phi):
            y[core.I_PHI] = sign * phi
            return tip_margin(y, np.int64(mode), pa, beta)

        lo, hi = NARROW.edge_angle, 1.5
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if m(mid) > 0 else (lo, mid)
        return lo

    flat = tip_phi(E, math.pi / 2, 0.0)
    assert flat == pytest.approx(NARROW.tipping_angle(), abs=1e-12)
    a = tip_phi(E, math.pi / 2, beta)
    b = tip_phi(F, math.pi / 2, beta)
    assert sorted([a, b])[0] < flat < sorted([a, b])[1]
    assert abs(a - flat) == pytest.approx(beta, rel=0.05)
    assert abs(b - flat) == pytest.approx(beta, rel=0.05)


def test_a_held_roll_field_tips_the_robot_over_its_edge():
    """A constant field at 60° elevation (beyond the tipping angle): onto the edge, then over."""
    tr = simulate(NARROW, ConstantField(1.0, math.radians(60), 0.0), t_end=0.5, **TIGHT)
    assert tr.status == "fell"
    assert names(tr)[-2:] == ["c", "e"]
    y = tr.internal_states()[-1]
    assert abs(tip_margin(y, np.int64(E), NARROW.to_array(), 0.0)) < 1e-10
    assert NARROW.edge_angle < y[core.I_PHI] < math.pi / 2


def test_the_default_feet_fall_on_their_side():
    """The default sole tips only past π/2: the robot falls when its outer face is flat."""
    assert P0.tipping_angle() == math.pi / 2
    tr = simulate(P0, None, t_end=0.2, initial=[0.0, 0.0, 1.4, 0.0, 0.0, 0.0, 12.0, 0.0])
    assert names(tr) == ["e"]
    assert tr.status == "fell"
    assert tr.state[-1, 2] == pytest.approx(math.pi / 2, abs=1e-9)
    pa = P0.to_array()
    Y = tr.internal_states()
    margins = [tip_margin(y, np.int64(m), pa, 0.0) for y, m in zip(Y, tr.mode, strict=True)]
    assert min(margins) > 0.0


# ----------------------------------------------------------------------------- invariants
@pytest.mark.parametrize(
    "initial",
    [rest_on(0.7), [0.1, -0.1, 0.7, 0.0, 1.0, -1.0, 0.5, 0.3], [0.0, 0.0, 0.45, 0.0, 0, 0, 9.0, 0]],
    ids=["from-the-edge", "spinning", "onto-the-edge"],
)
def test_energy_is_conserved_through_edge_switches(initial):
    """Friction, damping and field off: T + V is constant between impacts, across c <-> e."""
    tr = simulate(CONSERVATIVE, None, t_end=0.3, initial=initial, **TIGHT)
    assert tr.status == "ok"
    assert "e" in names(tr) and "c" in names(tr)
    cuts = [0.0] + list(tr.impacts.t) + [np.inf]
    checked = 0
    for t0, t1 in zip(cuts[:-1], cuts[1:], strict=True):
        idx = np.nonzero((tr.t > t0) & (tr.t < t1))[0]
        if len(idx) < 3 or not np.any(tr.mode[idx] == E):
            continue
        E_ = tr.energy[idx]
        assert np.max(np.abs(E_ - E_[0])) <= 1e-8 * np.max(np.abs(E_))
        checked += 1
    assert checked >= 1


def test_an_edge_episode_is_mirror_symmetric():
    """A spinning roll onto leg A's edge and back, and its mirror image onto B's."""
    y0 = np.zeros(core.N_Y)
    y0[:8] = [0.1, -0.2, 0.45, 0.3, 1.0, -0.5, 9.0, 0.4]
    t1 = simulate(NARROW, None, t_end=0.15, initial=y0[:10], **TIGHT)
    t2 = simulate(NARROW, None, t_end=0.15, initial=mirror(y0)[:10], **TIGHT)
    assert "e" in names(t1) and "f" in names(t2)
    assert_mirror_images(t1, t2)


def test_the_edge_switch_converges_as_the_tolerance_tightens():
    """The times of the c -> e -> c -> a switches converge as rtol tightens (ref: 1e-12)."""
    y0 = [0.1, -0.2, 0.45, 0.3, 1.0, -0.5, 9.0, 0.4]

    def run(rtol):
        tr = simulate(NARROW, None, t_end=0.08, initial=y0, rtol=rtol, atol=1e-3 * rtol)
        return switch_times(tr)[:3]

    ref = run(1e-12)
    assert len(ref) == 3
    errs = [np.max(np.abs(run(r) - ref)) for r in (1e-6, 1e-8, 1e-10)]
    assert errs[0] < 1e-6
    assert errs[1] < errs[0] and errs[2] < errs[1]


def test_touchdown_beyond_the_edge_angle_lands_on_the_outer_edge():
    """A flight whose lower foot is rolled past φ_o lands on that foot's outer edge."""
    p = NARROW
    pa = p.to_array()
    for foot, phi, state in ((0, 0.8, E), (1, -0.8, F)):
        y = np.zeros(core.N_Y)
        y[core.I_PHI] = phi
        assert core.landing_state(y, pa, foot) == state
        q = np.zeros(7)
        q[2] = phi
        z = gk.height(state, q, pa) + 1e-3
        initial = [0.0, 0.0, phi, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, z, 0.0, 0.0, 0.0]
        tr = simulate(p, None, t_end=0.05, initial=initial, **TIGHT)
        assert tr.mode[0] == core.MODE_FLIGHT
        touch = [t for t, e in tr.events if e == "touchdown"]
        assert touch and touch[0] == pytest.approx(math.sqrt(2e-3 / p.g), rel=1e-9)
        assert tr.mode[tr.t > touch[0]][0] == state
