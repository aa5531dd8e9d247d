"""Double support with a friction cone, and sliding on both feet ("ds_slide").

The invariants: the lateral slip the two feet share, the slope test at atan μ, the energy the
slides lose, Newton's law for the whole robot against the feet's forces, the cone at every
record, mirror symmetry, convergence, the call split, and μ = ∞ unchanged.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import bigfoot_gym.sim.core as core
from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import ds_slide
from bigfoot_gym.sim.simulate import simulate
from bigfoot_gym.sim.stepper import TERMINAL_EVENTS, Stepper

SLOPE = 0.3  # rad; tan = 0.309
#: across the slope (ψ = π/2) the robot tips over its downhill foot at atan(L / H) = 0.31 rad:
#: the atan μ tests stay well below it
ACROSS = 0.15
M = BigFootParams().m_A + BigFootParams().m_B + BigFootParams().m_C


def _params(mu, **kw):
    return BigFootParams(mu=mu, **kw)


def _at_rest(psi):
    y0 = np.zeros(10)
    y0[core.I_PSI] = psi
    return y0


def _ds_records(tr):
    Y = tr.internal_states()
    keep = np.asarray(tr.mode) == core.MODE_DSS
    return np.asarray(tr.t)[keep], Y[keep]


def _feet(y, p):
    """λ, d, F of the ds_slide at y (the feet's states rebuilt from the velocities)."""
    w = np.empty(core.W_SIZE)
    dy = np.empty(core.N_Y)
    assert core.rhs(y, core.MODE_DSS, p.to_array(), SLOPE, np.zeros(3), w, dy)
    r = w[core.W_DSS[0] : core.W_DSS[1]]
    return r[:2].copy(), r[2:6].reshape(2, 2).copy(), r[6:10].reshape(2, 2).copy(), dy


# ----------------------------------------------------------------------------- geometry
def test_the_feet_share_their_lateral_slip_in_double_support():
    """At φ = 0 the contact points' velocities along ĵ = (−sin ψ, cos ψ) are the same for
    every q̇ (both feet on their inner edges), while their longitudinal ones differ."""
    rng = np.random.default_rng(3)
    pa = BigFootParams().to_array()
    for _ in range(50):
        q = rng.uniform(-1.0, 1.0, 7)
        q[2] = 0.0
        qd = rng.normal(0.0, 1.0, 7)
        Ja = np.empty((3, 7))
        Jb = np.empty((3, 7))
        gk.contact_jacobian(0, q, pa, Ja)
        gk.contact_jacobian(1, q, pa, Jb)
        j = np.array([-math.sin(q[3]), math.cos(q[3])])
        va = Ja[:2] @ qd
        vb = Jb[:2] @ qd
        assert abs(j @ va - j @ vb) <= 1e-12 * (1.0 + np.abs(qd).max())
    i = np.array([math.cos(q[3]), math.sin(q[3])])
    assert abs(i @ va - i @ vb) > 1e-6


# ----------------------------------------------------------------------------- the slope test
@pytest.mark.parametrize("ratio", [0.5, 0.999])
def test_across_a_slope_steeper_than_atan_mu_it_slides_down_at_g_sin_minus_mu_cos(ratio):
    """Yawed across the slope (ψ = π/2) the robot cannot roll downhill: with tan β > μ it
    slides on both feet from the start, as a rigid body (legs and yaw held), at
    g (sin β − μ cos β) down the slope; the energy it loses is μ m g cos β per metre."""
    mu = ratio * math.tan(ACROSS)
    p = _params(mu)
    tr = simulate(p, None, t_end=0.02, slope=ACROSS, initial=_at_rest(0.5 * math.pi))
    assert tr.events[0] == (0.0, "slide")
    assert [e[1] for e in tr.events] == ["slide"]
    t, Y = _ds_records(tr)
    assert len(t) > 3 and t[-1] == pytest.approx(0.02)
    a_exp = p.g * (math.sin(ACROSS) - mu * math.cos(ACROSS))
    k = len(t) // 2
    a = (Y[-1, core.I_DX] - Y[k, core.I_DX]) / (t[-1] - t[k])
    assert a == pytest.approx(a_exp, rel=1e-6)
    scale = Y[-1, core.I_DX]
    assert np.abs(Y[:, core.I_DY]).max() <= 1e-8 * scale
    assert np.abs(Y[:, [core.I_DTH1, core.I_DTH2, core.I_DPSI]]).max() <= 1e-8 * scale / p.H
    E = np.asarray(tr.energy)
    Yall = tr.internal_states()
    drop = E[0] - E[-1]
    dist = Yall[-1, core.I_X] - Yall[0, core.I_X]
    assert dist > 0.0
    assert drop == pytest.approx(mu * M * p.g * math.cos(ACROSS) * dist, rel=1e-6)


@pytest.mark.parametrize("ratio", [1.001, 1.3])
def test_across_a_slope_below_atan_mu_it_holds(ratio):
    """With tan β < μ the same robot stays at rest in double support: no event, no motion."""
    p = _params(ratio * math.tan(ACROSS))
    tr = simulate(p, None, t_end=0.02, slope=ACROSS, initial=_at_rest(0.5 * math.pi))
    assert tr.events == []
    assert set(np.asarray(tr.mode).tolist()) == {core.MODE_DS}
    Y = tr.internal_states()
    assert np.abs(Y[-1] - Y[0]).max() == 0.0


def test_the_ds_cone_margin_at_rest_is_the_atan_mu_margin():
    """At rest across the slope the feet need only the total force, μ N − |F_t| of the whole
    robot, m g (μ cos β − sin β): the margin has its sign. While the split can make both
    feet equally far inside (|μ (λ_A − λ_B)| <= |F_y|), each is half of it; beyond, the foot
    with the smaller load carries no lateral force and the margin is its μ λ."""
    for mu in (0.1, 0.14, 0.16, 0.25, 0.6):
        p = _params(mu)
        st = Stepper(p, ACROSS)
        st.reset(_at_rest(0.5 * math.pi))
        w = np.empty(core.W_SIZE)
        fs = np.zeros(core.N_FS)
        pa = p.to_array()
        core.friction_init(st.y, core.MODE_DS, pa, ACROSS, np.zeros(3), w, fs)
        m = ds_slide.ds_cone_margin(st.y, pa, ACROSS, np.zeros(3), w, fs)
        lam = w[core.W_DSS[0] : core.W_DSS[0] + 2]
        F = w[core.W_DSS[0] + 6 : core.W_DSS[0] + 10].reshape(2, 2)
        total = M * p.g * (mu * math.cos(ACROSS) - math.sin(ACROSS))
        assert np.sign(m) == np.sign(total)
        np.testing.assert_allclose(F.sum(axis=0), [-M * p.g * math.sin(ACROSS), 0.0], atol=1e-12)
        assert lam.sum() == pytest.approx(M * p.g * math.cos(ACROSS), rel=1e-12)
        if abs(mu * (lam[0] - lam[1])) <= abs(F.sum(axis=0)[0]):
            assert m == pytest.approx(0.5 * total, rel=1e-9)
        else:
            assert m == pytest.approx(mu * lam.min(), rel=1e-9)
            assert mu > 0.3


# ----------------------------------------------------------------------------- a yawed slide
def _yawed(psi=1.2, mu=0.2, t_end=0.02, **kw):
    p = _params(mu, c_f1=0.0, **kw)
    return p, simulate(p, None, t_end=t_end, slope=SLOPE, initial=_at_rest(psi), hmax=2e-5)


def test_a_yawed_slide_keeps_every_contact_force_in_its_cone():
    """Down the slope at ψ = 1.2 the robot rolls and slides: at every ds_slide record both
    normal forces are >= 0, a sliding foot's force is μ λ against its direction and does
    no positive work, and the feet's forces add up to Newton's law for the whole robot."""
    p, tr = _yawed()
    t, Y = _ds_records(tr)
    assert len(t) > 20
    pa = p.to_array()
    F_all = np.empty((len(t), 3))
    core.contact_forces(Y, np.full(len(t), core.MODE_DSS), np.zeros((len(t), 3)), pa, SLOPE, F_all)
    for k in range(len(t)):
        lam, d, F, _ = _feet(Y[k], p)
        v = ds_slide.slips(Y[k], pa).reshape(2, 2)
        assert lam.min() >= 0.0
        for i in range(2):
            if np.abs(d[i]).max() == 0.0:  # stuck
                assert np.hypot(*F[i]) <= p.mu * lam[i] * (1 + 1e-9)
                assert np.abs(v[i]).max() <= 1e-9
            else:
                np.testing.assert_allclose(F[i], -p.mu * lam[i] * d[i], rtol=1e-12, atol=1e-18)
                assert F[i] @ v[i] <= 1e-18
        tot = np.array([*(F[0] + F[1]), lam.sum()])
        np.testing.assert_allclose(tot, F_all[k], rtol=0.0, atol=1e-9 * M * p.g)


def test_a_yawed_slide_loses_the_work_of_its_friction():
    """Field and damping off: the energy falls by the work of the feet's kinetic friction
    and of the rolling friction (−c |v| per slipping slot), integrated over the records."""
    p, tr = _yawed()
    t, Y = _ds_records(tr)
    pa = p.to_array()
    E = core.energies(Y, np.full(len(t), core.MODE_DSS), pa, SLOPE)
    P = np.empty(len(t))
    for k in range(len(t)):
        lam, d, F, _ = _feet(Y[k], p)
        v = ds_slide.slips(Y[k], pa).reshape(2, 2)
        P[k] = F[0] @ v[0] + F[1] @ v[1]
        P[k] -= p.c_r1 * (abs(Y[k, core.I_DTH1]) + abs(Y[k, core.I_DTH2]))
        P[k] -= p.c_r2 * abs(Y[k, core.I_DPSI])
    assert P.max() <= 0.0
    work = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(t))])
    loss = E[0] - E[-1]
    assert loss > 0.0
    np.testing.assert_allclose(E - E[0], work, rtol=0.0, atol=1e-4 * loss)


def test_a_yawed_slide_is_mirror_symmetric():
    """A ↔ B: ψ → −ψ on the same slope is the mirror image: the same events at the same
    times, and the mirrored state at every event and at the end (the pair of slow directions
    is solved to about 1e-9 of the accelerations, so the two runs' steps part at that level:
    their records are compared where both have one)."""
    from tests.test_flight import mirror

    p = _params(0.2)
    kw = dict(t_end=0.02, slope=SLOPE, rtol=1e-10, atol=1e-12)
    t1 = simulate(p, None, initial=_at_rest(1.2), **kw)
    t2 = simulate(p, None, initial=_at_rest(-1.2), **kw)
    assert core.MODE_DSS in set(np.asarray(t1.mode).tolist())
    assert [e[1] for e in t1.events] == [e[1] for e in t2.events]
    np.testing.assert_allclose([e[0] for e in t1.events], [e[0] for e in t2.events], atol=1e-12)
    Y1, Y2 = t1.internal_states(), t2.internal_states()
    scale = np.abs(Y2).max(axis=0) + 1e-12
    common = [(np.flatnonzero(t1.t == t)[-1], k) for k, t in enumerate(t2.t) if t in set(t1.t)]
    assert len(common) >= 3  # t = 0, the slide's start, the end
    for i, k in common:
        assert np.abs(mirror(Y1[i]) - Y2[k]).max() <= 1e-7 * scale.max()
        assert (np.abs(mirror(Y1[i]) - Y2[k]) / scale).max() <= 1e-6


# ----------------------------------------------------------------------------- a pulsed slide
#: On flat ground, a field that pushes the robot at rest in ds off its cone: both feet slide
#: (it spins), turn fast together and slow together, and stop together back into ds.
FIELD = (2.0, 0.0, 0.7)


def _pulsed(p, t_end=0.01, chunks=1, **opts):
    st = Stepper(p, 0.0, **opts)
    st.reset(_at_rest(0.0))
    st.mask = core.STOP_FLIGHT | core.STOP_FRICTION | core.STOP_DS | core.STOP_IMPACT
    evs = []
    for c in range(1, chunks + 1):
        while st.t < t_end * c / chunks:
            ev = st.advance(t_end * c / chunks, *FIELD)
            assert ev not in TERMINAL_EVENTS
            if ev != "time":
                evs.append((st.t, ev, st.mode))
    return st, evs


def test_a_pulse_slides_the_robot_on_both_feet_and_it_sticks():
    st, evs = _pulsed(_params(0.3))
    assert [e[1] for e in evs] == ["slide", "friction", "friction", "stick"]
    assert evs[0][0] == 0.0 and evs[-1][2] == core.MODE_DS


def test_a_pulsed_slide_converges_as_the_tolerance_tightens():
    """Event times and the end state of the pulsed slide converge with rtol."""
    runs = []
    for rtol in (1e-7, 1e-9, 1e-11):
        st, evs = _pulsed(_params(0.3), rtol=rtol, atol=1e-2 * rtol)
        runs.append((np.array([e[0] for e in evs]), [e[1] for e in evs], st.y.copy()))
    assert runs[0][1] == runs[1][1] == runs[2][1]
    e1 = np.abs(runs[0][0] - runs[2][0]).max()
    e2 = np.abs(runs[1][0] - runs[2][0]).max()
    assert e2 <= max(0.1 * e1, 1e-12)
    assert e2 <= 1e-7


def test_a_pulsed_slide_is_the_same_in_chunks():
    """Split into calls (the feet's states carried in S_SLIP) the run has the same events."""
    st1, ev1 = _pulsed(_params(0.3))
    st2, ev2 = _pulsed(_params(0.3), chunks=7)
    assert [e[1] for e in ev1] == [e[1] for e in ev2]
    np.testing.assert_allclose([e[0] for e in ev1], [e[0] for e in ev2], rtol=0, atol=1e-9)


def test_infinite_mu_leaves_double_support_unchanged():
    """With μ = ∞ the cone is not evaluated: ds rolling down the slope is the same run as
    with a huge finite μ, record for record, and neither slides."""
    kw = dict(t_end=0.02, slope=SLOPE, initial=_at_rest(0.0))
    a = simulate(BigFootParams(), None, **kw)
    b = simulate(_params(1e6), None, **kw)
    assert a.events == b.events == []
    np.testing.assert_array_equal(a.internal_states(), b.internal_states())
    np.testing.assert_array_equal(a.t, b.t)


def test_a_ds_slide_needs_a_finite_mu():
    w = np.empty(core.W_SIZE)
    dy = np.empty(core.N_Y)
    y = np.zeros(core.N_Y)
    assert not core.rhs(y, core.MODE_DSS, BigFootParams().to_array(), 0.0, np.zeros(3), w, dy)
    p = dataclasses.replace(BigFootParams(), mu=0.3)
    assert core.rhs(y, core.MODE_DSS, p.to_array(), 0.0, np.zeros(3), w, dy)


# ----------------------------------------------------------------------------- exits that slide
#: Just after a stance switch that ended in ds (uniform random pulses on 0.1 rad, μ = 0.3):
#: foot A's roll acceleration would lift B (the exit to a), but ds is outside its cone and A
#: cannot roll either; sliding on A the robot rolled straight back onto B.
ZENO_DS = [1.0664348203419696, -0.48039284885772754, 0.0, 0.1307372016872335]
ZENO_DS += [43.50956535661541, -49.479444400685324, 0.0, 144.2331032307082]
ZENO_DS += [0.0011793199078424267, 0.0002772595887444697, 0.0, 0.0, 0.0, 0.0]
ZENO_FIELD = (0.7059670020829536, 1.1226087709306323, 1.6625317552424157)


@pytest.mark.parametrize("backend", ["numba", "scipy"])
def test_an_exit_onto_a_foot_that_cannot_roll_slides_on_both_feet(backend):
    """An exit from ds onto a foot that cannot roll (its own cone violated, and ds's) slides
    on both feet instead, whose normal forces decide whether one lifts. The exit to a
    (whose rolling contact left its cone too, so that it slid and fell back onto B within
    3.4 µs) made about 600 switches in 2 ms; through the slide on both feet it makes fewer
    than 200 (B grazes the ground at near-zero load: it lifts and lands again every 33 µs)."""
    from bigfoot_gym.sim.reference import make_robot

    p = _params(0.3)
    y0 = np.array(ZENO_DS)
    if backend == "numba":
        robot = Stepper(p, 0.1)
        robot.set_state(y0, core.MODE_DS)
    else:
        robot = make_robot(p, 0.1, y0, core.MODE_DS)
    robot.mask |= core.STOP_FLIGHT | core.STOP_FRICTION
    assert robot.advance(2e-3, *ZENO_FIELD) == "slide"
    assert robot.t == 0.0 and robot.mode == core.MODE_DSS
    if backend == "scipy":
        return  # the reference's agreement on ds_slide: tests/test_ds_slide_backends.py
    n = 0
    while robot.t < 2e-3:
        assert robot.advance(2e-3, *ZENO_FIELD) not in TERMINAL_EVENTS
        n += 1
    assert n < 200


def test_the_impact_onto_double_support_pulls_one_foot_down():
    """The Zeno impact onto ds is not held to the cone: its plastic map needs a normal impulse
    below 0 at one foot, so no split of it lies in the cones (docs/model.md). Its impulses
    Λ5 solve J5ᵀ Λ5 = M (q̇⁺ − q̇⁻); on random pre-impact states of a none has both positive."""
    rng = np.random.default_rng(1)
    pa = _params(0.2).to_array()
    w = np.empty(core.W_SIZE)
    scratch = (np.empty(7), np.empty((7, 4)), np.empty((7, 4)))
    for _ in range(300):
        y = np.zeros(core.N_Y)
        y[core.I_TH1], y[core.I_TH2] = rng.uniform(-0.3, 0.3, 2)
        y[core.I_PSI] = rng.uniform(-3.0, 3.0)
        y[core.I_DTH1], y[core.I_DTH2], y[core.I_DPSI] = rng.normal(0.0, 3.0, 3)
        y[core.I_DPHI] = -abs(rng.normal(0.0, 1.0))
        yo = np.empty(core.N_Y)
        assert core.impact_project(y, core.MODE_A, core.MODE_DS, pa, w, yo)
        q, qm, qp = np.empty(7), np.empty(7), np.empty(7)
        core.fill_rates(y, core.MODE_A, pa, q, qm, *scratch)
        core.fill_rates(yo, core.MODE_DS, pa, q, qp, *scratch)
        M = np.empty((7, 7))
        gk.mass_matrix(q, pa, M)
        Ja, Jb = np.empty((3, 7)), np.empty((3, 7))
        gk.contact_jacobian(0, q, pa, Ja)
        gk.contact_jacobian(1, q, pa, Jb)
        c, s = math.cos(q[3]), math.sin(q[3])
        J5 = np.array(
            [Ja[2], Jb[2], c * Ja[0] + s * Ja[1], c * Jb[0] + s * Jb[1], -s * Ja[0] + c * Ja[1]]
        )
        r = M @ (qp - qm)
        lam, *_ = np.linalg.lstsq(J5.T, r, rcond=None)
        np.testing.assert_allclose(J5.T @ lam, r, atol=1e-9 * np.abs(r).max())
        assert min(lam[0], lam[1]) < 0.0
