"""Physics invariants of the hybrid model (each one a check that could fail)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.actuation.schedules import ConstantField, HeelStrikePulse
from bigfoot_gym.sim import core
from tests import kin_np

P0 = BigFootParams()
CONSERVATIVE = dataclasses.replace(P0, c_r1=0.0, c_r2=0.0, c_f1=0.0)
TIGHT = {"rtol": 1e-11, "atol": 1e-13}
STATES = ("a", "b", "c", "d")


def paper_hs(**kw):
    """The paper's heel-strike scheme: φ_m = 60°, ψ_m = 20°, P_L = 22.5 ms, P_Area = 10 ms."""
    return HeelStrikePulse(math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3, **kw)


def random_state(rng, mode, p=P0):
    """A random state y (14,) inside the region of contact state `mode`."""
    al = p.alpha
    y = np.zeros(core.N_Y)
    y[0:2] = rng.uniform(-0.6, 0.6, 2)
    y[3] = rng.uniform(-1.0, 1.0)
    y[4:8] = rng.uniform(-3.0, 3.0, 4)
    y[8:10] = rng.uniform(-0.01, 0.01, 2)
    lo, hi = {0: (0.0, al), 1: (-al, 0.0), 2: (al, 1.2), 3: (-1.2, -al)}[mode]
    y[2] = rng.uniform(lo + 1e-3, hi - 1e-3)
    return y


def q_qd(y, mode, p=P0):
    """Floating-base q (7) and q̇ (7) of a state, from the core's own maps."""
    pa = p.to_array()
    q = np.zeros(7)
    core.fill_q(y, mode, pa, q)
    B = np.zeros((7, 4))
    Vs = np.zeros((7, 4))
    n = core.fill_B(mode, q, pa, B, Vs)
    u = np.zeros(4)
    core.fill_u(y, mode, u)
    return q, B[:, :n] @ u[:n]


def mirror(y):
    """A <-> B mirror image (reflection y -> -y of the platform frame)."""
    m = np.array(y, dtype=float).copy()
    m[[0, 1]] = y[[1, 0]]
    m[[4, 5]] = y[[5, 4]]
    m[[2, 3, 6, 7]] = -np.asarray(y)[[2, 3, 6, 7]]
    if len(m) >= 10:
        m[9] = -y[9]
    if len(m) == 14:
        m[12] = -y[12]  # Ẏ
    return m


def _mirror_name(name: str) -> str:
    """The contact state's name under the A <-> B mirror (a <-> b, c <-> d, e <-> f)."""
    swap = {"a": "b", "b": "a", "c": "d", "d": "c", "e": "f", "f": "e"}
    if len(name) == 1 or name.startswith("slide_"):
        return name[:-1] + swap[name[-1]]
    return name  # ds, flight, ds_slide: their own mirror images


#: The mirror image of each contact state code (by name, so it holds for every numbering).
MIRROR_MODE = {
    k: core.MODE_NAMES.index(_mirror_name(name)) for k, name in enumerate(core.MODE_NAMES)
}


# ----------------------------------------------------------------------------- kinematics
@pytest.mark.parametrize("state", STATES)
def test_contact_point_is_lowest_point_of_its_foot(state):
    """The contact point of each state is the lowest point of that state's foot, at z = 0."""
    rng = np.random.default_rng(1)
    mode = STATES.index(state)
    for _ in range(5):
        y = random_state(rng, mode)
        q, _ = q_qd(y, mode)
        c = kin_np.contact_point(q, P0, state)
        assert abs(c[2]) < 1e-12
        low = kin_np.lowest_foot_point(q, P0, "A" if state in "ac" else "B")
        assert -1e-12 < low[2] < 1e-6  # nothing of the foot below the ground; touches it
        assert np.linalg.norm(low - c) < 2e-4  # sampling resolution of the brute-force search
        other = kin_np.lowest_foot_point(q, P0, "B" if state in "ac" else "A")
        assert other[2] > 0.0  # the swing foot is off the ground


@pytest.mark.parametrize("state", STATES)
def test_no_slip_material_contact_velocity_is_zero(state):
    """v_D + ω_stance × (C − D) = 0, with ω and C from the independent numpy kinematics."""
    rng = np.random.default_rng(2)
    mode = STATES.index(state)
    for _ in range(10):
        y = random_state(rng, mode)
        q, qd = q_qd(y, mode)
        c = kin_np.contact_point(q, P0, state)
        w = kin_np.stance_omega(qd, q, state)
        v_material = qd[4:7] + np.cross(w, c - q[4:7])
        assert np.linalg.norm(v_material) < 1e-12 * max(1.0, np.linalg.norm(qd))


def test_height_constraint_along_a_gait_and_no_slip_by_finite_differences():
    """Along a walking trajectory, D moves as the rolling constraint says (finite differences)."""
    tr = simulate(P0, paper_hs(), t_end=0.3, hmax=1e-5, **TIGHT)
    assert tr.status == "ok"
    t, Y = tr.t, tr.state
    X, Yp = -tr.x, -tr.y
    errs, speeds = [], []
    for k in range(1, len(t) - 1):
        if not (tr.mode[k - 1] == tr.mode[k] == tr.mode[k + 1] and tr.mode[k] < 4):
            continue
        dt1, dt2 = t[k] - t[k - 1], t[k + 1] - t[k]
        if min(dt1, dt2) < 5e-6:
            continue
        v_fd = np.array([X[k + 1] - X[k - 1], Yp[k + 1] - Yp[k - 1]]) / (dt1 + dt2)
        y10 = np.concatenate([Y[k], [X[k], Yp[k]]])
        q, qd = q_qd(y10, tr.mode[k])
        st = STATES[tr.mode[k]]
        c = kin_np.contact_point(q, P0, st)
        w = kin_np.stance_omega(qd, q, st)
        vD = -np.cross(w, c - q[4:7])
        errs.append(np.linalg.norm(v_fd - vD[:2]))
        speeds.append(np.linalg.norm(vD))
    errs, speeds = np.array(errs), np.array(speeds)
    assert len(errs) > 1000
    # finite-difference error only: tiny almost everywhere, bounded where the motion is sharp
    assert np.median(errs / np.maximum(speeds, 1e-6)) < 1e-6
    assert np.max(errs) < 1e-2 * np.max(speeds)


def test_kinetic_and_potential_energy_match_independent_kinematics():
    """Generated T and V equal the hand-written numpy kinematics of the paper's definitions."""
    rng = np.random.default_rng(3)
    pa = P0.to_array()
    for _ in range(20):
        q = np.concatenate([rng.uniform(-1, 1, 4), rng.uniform(-0.01, 0.01, 3)])
        qd = rng.uniform(-2, 2, 7) * np.array([1, 1, 1, 1, 1e-2, 1e-2, 1e-2])
        beta = rng.uniform(-0.2, 0.2)
        T = gk.kinetic_energy(q, qd, pa)
        V = gk.potential_energy(q, pa, beta)
        assert T == pytest.approx(kin_np.kinetic_energy(q, qd, P0), rel=1e-7)
        assert V == pytest.approx(kin_np.potential_energy(q, P0, beta), rel=1e-9, abs=1e-15)


# ----------------------------------------------------------------------------- energy
def _phases(tr):
    """Index arrays of the samples strictly between consecutive stance switches."""
    cuts = list(tr.impacts.t) + [np.inf]
    start = -np.inf
    for c in cuts:
        idx = np.nonzero((tr.t > start) & (tr.t < c))[0]
        if len(idx) > 2:
            yield idx
        start = c


@pytest.mark.parametrize("slope_deg", [0.0, 3.0])
def test_energy_conserved_in_continuous_phases_without_dissipation(slope_deg):
    """Friction, damping and field off: T + V constant along every continuous phase."""
    tr = simulate(
        CONSERVATIVE,
        None,
        t_end=1.0,
        slope=math.radians(slope_deg),
        initial=[0.2, -0.1, 0.45, 0.1, 1.0, -2.0, 0.0, 0.5],
        **TIGHT,
    )
    assert tr.status in ("ok", "stalled")
    assert len(tr.impacts) >= 5
    # the trajectory visits both inner edges and a curved sole
    modes = set(np.unique(tr.mode).tolist())
    assert {0, 1} <= modes and (2 in modes or 3 in modes)
    nphase = 0
    for idx in _phases(tr):
        E = tr.energy[idx]
        assert np.max(np.abs(E - E[0])) <= 1e-7 * abs(E[0])
        nphase += 1
    assert nphase >= 5


def test_impacts_lose_energy():
    """Every stance switch is plastic: kinetic energy lost, never gained."""
    tr = simulate(
        CONSERVATIVE, None, t_end=1.0, initial=[0.2, -0.1, 0.45, 0.1, 1.0, -2.0, 0.0, 0.5], **TIGHT
    )
    pa = CONSERVATIVE.to_array()
    imp = tr.impacts
    assert len(imp) >= 5
    for k in range(len(imp)):
        pre = np.concatenate([imp.pre[k], [0.0, 0.0]])
        post = np.concatenate([imp.post[k], [0.0, 0.0]])
        Em = core.energy(pre, int(imp.mode_before[k]), pa, 0.0)
        Ep = core.energy(post, int(imp.mode_after[k]), pa, 0.0)
        assert Ep < Em


def test_energy_with_constant_field_conserves_magnetic_potential():
    """A uniform constant field is conservative: T + V − k_m P_m (j2 · j_m) is constant."""
    Pm, fm, pm = 0.3, math.radians(30), math.radians(40)
    tr = simulate(
        CONSERVATIVE,
        ConstantField(Pm, fm, pm),
        t_end=0.4,
        initial=[0.1, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
        **TIGHT,
    )
    jm = np.array([-math.cos(fm) * math.sin(pm), math.cos(fm) * math.cos(pm), math.sin(fm)])
    nphase = 0
    for idx in _phases(tr):
        U = []
        for k in idx:
            C2 = kin_np.frames(*tr.state[k, :4])[1]
            U.append(-CONSERVATIVE.k_m * Pm * (C2[:, 1] @ jm))
        E = tr.energy[idx] + np.array(U)
        assert np.max(np.abs(E - E[0])) <= 1e-7 * np.max(np.abs(tr.energy[idx]))
        # and the torque does work: without the magnetic potential the energy is not constant
        assert np.ptp(tr.energy[idx]) > 1e3 * np.max(np.abs(E - E[0]))
        nphase += 1
    assert nphase >= 1


@pytest.mark.parametrize("damping", ["absolute", "relative"])
def test_power_balance_of_friction_and_damping(damping):
    """dE/dt equals the power of the dissipative generalized forces (both damping forms)."""
    p = dataclasses.replace(P0, leg_damping=damping, friction_eps=0.5, friction_model="tanh")
    tr = simulate(p, None, t_end=0.06, initial=[0.3, -0.2, 0.2, 0.0, 4.0, -3.0, 1.0, 2.0], **TIGHT)
    idx = next(_phases(tr))
    t, E, Y = tr.t[idx], tr.energy[idx], tr.state[idx]
    assert len(idx) > 20
    eps = p.friction_eps
    dth1, dth2, dphi, dpsi = Y[:, 4], Y[:, 5], Y[:, 6], Y[:, 7]
    stance = tr.mode[idx]
    onA = np.isin(stance, [0, 2, 4])
    onB = np.isin(stance, [1, 3, 4])
    P = -p.c_r2 * (np.tanh(dphi / eps) * dphi + np.tanh(dpsi / eps) * dpsi)
    P -= p.c_r1 * (onA * np.tanh(dth1 / eps) * dth1 + onB * np.tanh(dth2 / eps) * dth2)
    if damping == "absolute":
        P -= p.c_f1 * (dth1**2 + dth2**2)
    else:
        P -= p.c_f1 * (dth1 - dth2) ** 2
    # trapezoidal integral of the power equals the energy change
    W = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(t))])
    err = np.max(np.abs((E - E[0]) - W))
    assert err < 1e-3 * np.max(np.abs(W))
    assert np.all(np.diff(E) <= 1e-12 * abs(E[0]))  # never increases


def test_energy_never_increases_with_dissipation_and_no_field():
    tr = simulate(P0, None, t_end=1.0, initial=[0.2, -0.1, 0.45, 0.1, 1.0, -2.0, 0.0, 0.5], **TIGHT)
    assert np.all(np.diff(tr.energy) <= 1e-10 * abs(tr.energy[0]))


# ----------------------------------------------------------------------------- symmetry
def test_rhs_mirror_symmetry_pointwise():
    """f(mirror(y)) = mirror(f(y)) in every contact state, with the field mirrored too."""
    rng = np.random.default_rng(4)
    pa = P0.to_array()
    w = np.empty(core.W_SIZE)
    for mode in range(4):
        for _ in range(10):
            y = random_state(rng, mode)
            fm, pm, beta = rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.1, 0.1)
            b, bm = np.empty(3), np.empty(3)
            core.field_vector(0.7, fm, pm, beta, pa, b)
            core.field_vector(0.7, -fm, -pm, beta, pa, bm)
            d1, d2 = np.empty(core.N_Y), np.empty(core.N_Y)
            assert core.rhs(y, mode, pa, beta, b, w, d1)
            assert core.rhs(mirror(y), MIRROR_MODE[mode], pa, beta, bm, w, d2)
            np.testing.assert_allclose(d2, mirror(d1), rtol=1e-10, atol=1e-10)


def test_trajectory_mirror_symmetry():
    """The mirrored start under the (self-mirroring) heel-strike scheme walks the mirror path."""
    y0 = np.array([0.05, -0.05, 0.2, 0.0, 0.0, 0.0, -1.0, 0.0])
    tr1 = simulate(P0, paper_hs(), t_end=0.5, initial=y0, **TIGHT)
    tr2 = simulate(P0, paper_hs(), t_end=0.5, initial=mirror(y0), **TIGHT)
    assert len(tr1.impacts) == len(tr2.impacts) >= 4
    np.testing.assert_allclose(tr1.impacts.t, tr2.impacts.t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mirror(tr1.state[-1]), tr2.state[-1], atol=1e-7)
    assert tr2.x[-1] == pytest.approx(tr1.x[-1], abs=1e-9)
    assert tr2.y[-1] == pytest.approx(-tr1.y[-1], abs=1e-9)


# ----------------------------------------------------------------------------- impacts
def _impact_cases():
    rng = np.random.default_rng(5)
    for old, new in ((0, 1), (1, 0)):
        for _ in range(8):
            y = random_state(rng, old)
            y[2] = 0.0
            y[6] = -abs(rng.uniform(1.0, 8.0)) if old == 0 else abs(rng.uniform(1.0, 8.0))
            yield old, new, y


@pytest.mark.parametrize("case", list(_impact_cases()))
def test_impact_map(case):
    """Plastic impact: new constraint satisfied, energy lost, Λ_z > 0, L about C conserved."""
    old, new, y = case
    pa = P0.to_array()
    w = np.empty(core.W_SIZE)
    yp = np.empty(core.N_Y)
    assert core.impact_project(y, old, new, pa, w, yp)
    q, qdm = q_qd(y, old)
    _, qdp = q_qd(yp, new)
    # angles unchanged
    np.testing.assert_array_equal(yp[:4], y[:4])
    # new stance contact point at rest (independent kinematics)
    st = STATES[new]
    c = kin_np.contact_point(q, P0, st)
    wv = kin_np.stance_omega(qdp, q, st)
    assert np.linalg.norm(qdp[4:7] + np.cross(wv, c - q[4:7])) < 1e-12
    # energy lost
    Tm = kin_np.kinetic_energy(q, qdm, P0)
    Tp = kin_np.kinetic_energy(q, qdp, P0)
    assert Tp < Tm
    # the impulse acts at the new contact only: angular momentum about it is conserved
    Hm = kin_np.angular_momentum(q, qdm, P0, c)
    Hp = kin_np.angular_momentum(q, qdp, P0, c)
    np.testing.assert_allclose(Hp, Hm, rtol=1e-6, atol=1e-6 * np.linalg.norm(Hm))
    # the normal impulse pushes up (the striking foot is stopped by the ground)
    Lam = kin_np.linear_momentum(q, qdp, P0) - kin_np.linear_momentum(q, qdm, P0)
    assert Lam[2] > 0.0


def test_double_support_impact_and_rest():
    """A slow landing ends in double support: both edges at rest, φ̇ = 0, energy lost."""
    pa = P0.to_array()
    w = np.empty(core.W_SIZE)
    y = np.zeros(core.N_Y)
    y[[0, 1, 4, 5, 6, 7]] = [0.1, -0.1, 0.5, -0.2, -0.3, 0.4]
    yp = np.empty(core.N_Y)
    assert core.impact_project(y, 0, core.MODE_DS, pa, w, yp)
    assert yp[2] == 0.0 and yp[6] == 0.0
    q, qdm = q_qd(y, 0)
    _, qdp = q_qd(yp, core.MODE_DS)
    for st in ("a", "b"):
        c = kin_np.contact_point(q, P0, st)
        wv = kin_np.stance_omega(qdp, q, st)
        assert np.linalg.norm(qdp[4:7] + np.cross(wv, c - q[4:7])) < 1e-12
    assert kin_np.kinetic_energy(q, qdp, P0) < kin_np.kinetic_energy(q, qdm, P0)


def test_zeno_rocking_ends_in_double_support():
    """Free rocking with plastic impacts dies out in finite time into double support."""
    tr = simulate(CONSERVATIVE, None, t_end=1.0, initial=[0.0, 0.0, 0.3, 0, 0, 0, 0, 0], **TIGHT)
    assert tr.status == "ok"
    assert "double_support_enter" in [e for _, e in tr.events]
    assert tr.mode[-1] == core.MODE_DS
    assert abs(tr.state[-1, 2]) == 0.0
    # the rocking decays geometrically: each impact keeps a fixed share of |φ̇|
    r = np.abs(tr.impacts.post[1:-1, 6]) / np.abs(tr.impacts.post[:-2, 6])
    assert np.all(r < 1.0)


# ----------------------------------------------------------------------------- statics
def test_upright_rest_is_an_equilibrium():
    tr = simulate(P0, None, t_end=0.5)
    assert tr.status == "ok"
    assert np.all(tr.mode == core.MODE_DS)
    np.testing.assert_allclose(tr.state[-1], 0.0, atol=1e-12)
    assert tr.x[-1] == 0.0 and tr.y[-1] == 0.0


@pytest.mark.parametrize("factor, lifts", [(0.9, False), (1.1, True)])
def test_static_lift_threshold(factor, lifts):
    """A roll torque k_m P_m sin φ_m below m g L cannot lift a foot; above it, it does."""
    fm = math.radians(60)
    Pm = factor * P0.m_total * P0.g * P0.L / (P0.k_m * math.sin(fm))
    tr = simulate(P0, ConstantField(Pm, fm, 0.0), t_end=0.1)
    assert tr.status == "ok"
    left_ds = np.any(tr.mode != core.MODE_DS)
    assert left_ds == lifts
    if lifts:
        assert np.max(tr.state[:, 2]) > 0.01


# ----------------------------------------------------------------------------- walking
def test_heel_strike_scheme_walks_forward_on_flat_ground():
    """The paper's heel-strike pulses (60°, 20°, 22.5 ms, 10 ms area) walk forward, sustained."""
    tr = simulate(P0, paper_hs(), t_end=3.0)
    assert tr.status == "ok"
    imp = tr.impacts
    assert len(imp) >= 15
    assert imp.t[-1] > 3.0 - 0.3  # still stepping at the end
    assert tr.x[-1] > 0.045  # > 15 mm/s on average, forward (+x)
    # progress in every half of the run
    half = np.searchsorted(tr.t, 1.5)
    assert tr.x[half] > 0.01 and tr.x[-1] - tr.x[half] > 0.01
    assert abs(tr.y[-1]) < 0.5 * tr.x[-1]  # mostly straight


def test_results_converge_as_tolerances_tighten():
    ref = simulate(P0, paper_hs(), t_end=1.0, rtol=1e-12, atol=1e-14)
    errs = []
    for rtol in (1e-6, 1e-8, 1e-10):
        tr = simulate(P0, paper_hs(), t_end=1.0, rtol=rtol, atol=rtol * 1e-2)
        assert len(tr.impacts) == len(ref.impacts)
        errs.append(np.max(np.abs(tr.final - ref.final)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[1] < 1e-5


@pytest.mark.parametrize("tight", [False, True])
def test_no_event_is_missed_with_the_default_step_limit(tight):
    """A hundred times smaller largest step gives the same events and walk, at the default
    tolerances and at tight ones (random pulse trains: `tests/test_events.py`)."""
    tol = dict(rtol=1e-9, atol=1e-11) if tight else {}
    a = simulate(P0, paper_hs(), t_end=2.0, **tol)
    b = simulate(P0, paper_hs(), t_end=2.0, hmax=5e-5, **tol)
    assert [e for _, e in a.events] == [e for _, e in b.events]
    np.testing.assert_allclose(a.impacts.t, b.impacts.t, atol=1e-9 if tight else 1e-6)
    assert abs(a.x[-1] - b.x[-1]) < (1e-8 if tight else 1e-6)


def test_fixed_step_error_is_bounded():
    ref = simulate(P0, paper_hs(), t_end=0.5, rtol=1e-12, atol=1e-14)
    tr = simulate(P0, paper_hs(), t_end=0.5, fixed_step=5e-5)
    assert len(tr.impacts) == len(ref.impacts)
    np.testing.assert_allclose(tr.impacts.t, ref.impacts.t, atol=1e-6)
    assert np.max(np.abs(tr.final[:8] - ref.final[:8])) < 1e-4


# ----------------------------------------------------------------------------- options
def test_field_frames():
    """'space' equals 'platform' on flat ground; on a slope a vertical lab field is vertical."""
    pa = P0.to_array()
    ps = dataclasses.replace(P0, field_frame="space").to_array()
    b1, b2 = np.empty(3), np.empty(3)
    core.field_vector(1.0, 0.3, 0.4, 0.0, pa, b1)
    core.field_vector(1.0, 0.3, 0.4, 0.0, ps, b2)
    np.testing.assert_allclose(b1, b2, atol=1e-15)
    beta = math.radians(10)
    core.field_vector(1.0, math.pi / 2, 0.0, beta, ps, b2)
    np.testing.assert_allclose(b2 / P0.k_m, [-math.sin(beta), 0.0, math.cos(beta)], atol=1e-15)
    core.field_vector(1.0, math.pi / 2, 0.0, beta, pa, b1)
    np.testing.assert_allclose(b1 / P0.k_m, [0.0, 0.0, 1.0], atol=1e-15)
    # and the runs differ on a slope
    hs = dict(t_end=0.3, slope=beta)
    t1 = simulate(P0, paper_hs(), **hs)
    t2 = simulate(dataclasses.replace(P0, field_frame="space"), paper_hs(), **hs)
    assert abs(t1.final[2] - t2.final[2]) + abs(t1.x[-1] - t2.x[-1]) > 1e-6


def test_friction_regularisation_width_matters_and_converges():
    """A smaller ε approaches sign friction: the tanh law's walk tends to the Coulomb law's."""
    opts = dict(t_end=1.0, rtol=1e-9, atol=1e-11)
    x_sign = simulate(dataclasses.replace(P0, friction_model="coulomb"), paper_hs(), **opts).x[-1]
    errors = []
    for eps in (0.1, 0.025, 0.00625):
        p = dataclasses.replace(P0, friction_eps=eps, friction_model="tanh")
        errors.append(abs(simulate(p, paper_hs(), **opts).x[-1] - x_sign))
    assert errors[0] > 1e-7  # the width matters
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.1 * errors[0]


# ----------------------------------------------------------------------------- failures
def test_numerical_failure_is_reported_not_raised():
    tr = simulate(P0, paper_hs(), t_end=1.0, max_steps=5)
    assert tr.status == "failed"
    assert "too many steps" in tr.reason
    assert np.all(np.isfinite(tr.state))


def test_too_many_events_is_reported():
    tr = simulate(P0, paper_hs(), t_end=1.0, max_events=1)
    assert tr.status == "failed"
    assert "too many events" in tr.reason


def test_bad_input_raises_clear_errors():
    with pytest.raises(ValueError, match="initial"):
        simulate(P0, None, t_end=0.1, initial=[np.nan] * 8)
    with pytest.raises(ValueError, match="t_end"):
        simulate(P0, None, t_end=-1.0)
    with pytest.raises(ValueError, match="slope"):
        simulate(P0, None, t_end=0.1, slope=float("nan"))
    with pytest.raises(ValueError, match="backend"):
        simulate(P0, None, t_end=0.1, backend="fortran")
    with pytest.raises(ValueError, match="pulse_length"):
        HeelStrikePulse(1.0, 0.3, 0.5, -1.0)
    for opts, name in (
        ({"rtol": 0.0}, "rtol"),
        ({"atol": -1e-8}, "atol"),
        ({"hmax": math.inf}, "hmax"),
        ({"max_steps": 0}, "max_steps"),
        ({"fixed_step": -1e-4}, "fixed_step"),
        ({"hmin": 1e-2, "hmax": 1e-3}, "hmin"),
    ):
        with pytest.raises(ValueError, match=name):
            simulate(P0, None, t_end=0.1, **opts)


def test_fall_is_detected():
    """A held roll pulse tips a robot with narrow feet over an outer edge: 'fell' there.

    The field's 60° elevation is past the tipping angle of 4.2 mm feet (about 51°): the robot
    pivots onto the outer edge and its centre of mass passes over it.
    """
    from bigfoot_gym.sim.guards import tip_margin

    p = dataclasses.replace(P0, foot_outer=4.2e-3)
    assert p.tipping_angle() < math.radians(60)
    tr = simulate(p, ConstantField(1.0, math.radians(60), 0.0), t_end=0.5)
    assert tr.status == "fell"
    assert core.MODE_NAMES[tr.final_mode] == "e"
    assert tr.state[-1, 2] > p.edge_angle
    y = tr.internal_states()[-1]
    assert abs(tip_margin(y, np.int64(tr.final_mode), p.to_array(), 0.0)) < 1e-9
    assert np.all(np.isfinite(tr.state))


def test_a_field_strong_enough_to_lift_the_robot_throws_it_into_the_air():
    """P_m = 20 straight up: the foot unloads, the robot flies and lands, and then it falls.

    Lift-off is no end of the run: the flight (`bigfoot_gym.sim.free`) is integrated, and the
    run ends by the physics (here the violent roll topples it after the landing).
    """
    tr = simulate(P0, ConstantField(20.0, math.radians(90), 0.0), t_end=0.5)
    names = [e[1] for e in tr.events]
    assert "lift_off" in names and "touchdown" in names
    assert names.index("lift_off") < names.index("touchdown")
    assert tr.airtime > 0.0 and tr.status == "fell"
    assert np.all(np.isfinite(tr.state))


# ----------------------------------------------------------------------------- stepping API
def test_stepper_reproduces_simulate():
    """Driving the Stepper pulse by pulse gives the same walk as `simulate` with the scheme."""
    from bigfoot_gym.sim.stepper import Stepper

    fm, pm, Pm, PL = math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3
    ref = simulate(P0, paper_hs(), t_end=1.0)
    st = Stepper(P0)
    st.reset()
    sign, t_on, impacts = 1.0, 0.0, []
    while st.t < 1.0:
        if st.t < t_on + PL:
            ev = st.advance(min(1.0, t_on + PL), Pm, sign * fm, sign * pm)
        else:
            ev = st.advance(min(1.0, t_on + 0.5))
            if ev == "time" and st.t >= t_on + 0.5:  # fallback, as HeelStrikePulse does
                t_on, sign = st.t, (-sign if st.mode == core.MODE_DS else sign)
        assert ev not in {"fall", "lift_off", "non_finite", "step_underflow", "too_many_steps"}
        if ev == "impact":
            impacts.append(st.t)
            t_on, sign = st.t, (1.0 if st.mode in (0, 2) else -1.0)
    np.testing.assert_allclose(impacts, ref.impacts.t, atol=1e-12)
    assert st.x == pytest.approx(ref.x[-1], abs=1e-12)


def test_normal_force_stays_positive_along_the_gait():
    """The stance foot is pressed on the ground throughout the walk (no hidden lift-off)."""
    tr = simulate(P0, paper_hs(), t_end=1.0)
    pa = P0.to_array()
    w = np.empty(core.W_SIZE)
    F = np.empty(3)
    N = []
    for k in range(len(tr.t)):
        if tr.mode[k] == core.MODE_DS:
            continue
        y = np.concatenate([tr.state[k], [0.0, 0.0]])
        b = np.zeros(3)  # the field that was on at that time
        Pm, fm, pm, _ = _field_at(tr, tr.t[k])
        core.field_vector(Pm, fm, pm, 0.0, pa, b)
        assert core.contact_force(y, int(tr.mode[k]), pa, 0.0, b, w, F)
        N.append(F[2])
    assert len(N) > 100
    assert min(N) > 0.0


def test_impulses_of_the_papers_gait():
    """At every stance switch of the paper's gait the ground's impulse pushes (Λ_z > 0), it is
    the change of the robot's linear momentum (independent kinematics), and the switch loses
    kinetic energy."""
    tr = simulate(P0, paper_hs(), t_end=2.0)
    imp = tr.impacts
    assert len(imp) >= 10 and imp.impulse.shape == (len(imp), 3)
    for k in range(len(imp)):
        mb, ma = int(imp.mode_before[k]), int(imp.mode_after[k])
        q, qdm = q_qd(np.concatenate([imp.pre[k], [0.0, 0.0]]), mb)
        _, qdp = q_qd(np.concatenate([imp.post[k], [0.0, 0.0]]), ma)
        assert imp.impulse[k, 2] > 0.0, k
        dp = kin_np.linear_momentum(q, qdp, P0) - kin_np.linear_momentum(q, qdm, P0)
        np.testing.assert_allclose(imp.impulse[k], dp, rtol=1e-9, atol=1e-9 * np.abs(dp).max())
        assert kin_np.kinetic_energy(q, qdp, P0) < kin_np.kinetic_energy(q, qdm, P0), k


def test_trajectory_contact_forces_take_the_field_of_their_time():
    """`Trajectory.normal_force` is the ground force of each sample under the field on at its
    time (the heel-strike field rebuilt here from the stance switches); the state right after a
    switch already has the new pulse. The friction ratio is |F_t| / N."""
    tr = simulate(P0, paper_hs(), t_end=1.0)
    pa = P0.to_array()
    w, F, b = np.empty(core.W_SIZE), np.empty(3), np.empty(3)
    on_edge = np.isin(tr.t, tr.field_segments[:, 1])  # samples at a field switch
    after = np.zeros(len(tr.t), dtype=bool)  # the states right after a stance switch
    after[np.searchsorted(tr.t, tr.impacts.t, side="right") - 1] = True
    checked = 0
    for k in range(len(tr.t)):
        if on_edge[k] and not after[k]:
            continue  # the field changes at its time: the state before a switch has the old one
        y = np.concatenate([tr.state[k], [0.0, 0.0]])
        Pm, fm, pm, _ = _field_at(tr, tr.t[k])
        core.field_vector(Pm, fm, pm, 0.0, pa, b)
        assert core.contact_force(y, int(tr.mode[k]), pa, 0.0, b, w, F)
        np.testing.assert_allclose(tr.contact_force[k], F, rtol=1e-12, atol=1e-12 * abs(F[2]))
        checked += 1
    assert checked > 0.9 * len(tr.t) and after.sum() == len(tr.impacts)
    single = tr.mode != core.MODE_DS
    Fa = tr.contact_force
    np.testing.assert_allclose(
        tr.friction_ratio[single], np.hypot(Fa[single, 0], Fa[single, 1]) / Fa[single, 2], 1e-15
    )
    assert np.all(tr.normal_force[single] > 0.0) and np.all(tr.friction_ratio[single] < 1.0)


def _field_at(tr, t):
    """Field of the paper's heel-strike scheme at time t of a trajectory."""
    fm, pm, Pm, PL = math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3
    starts = np.concatenate([[0.0], tr.impacts.t])
    k = np.searchsorted(starts, t, side="right") - 1
    if t - starts[k] >= PL:
        return 0.0, 0.0, 0.0, None
    if k == 0:
        s = 1.0
    else:
        s = 1.0 if tr.impacts.mode_after[k - 1] in (0, 2) else -1.0
    return Pm, s * fm, s * pm, None


# ----------------------------------------------------------------------------- Coulomb friction
COULOMB = dataclasses.replace(P0, friction_model="coulomb")


def test_coulomb_static_friction_holds_and_releases():
    """A yaw torque below the pivot friction c_r2 leaves ψ exactly at rest while the robot
    rocks; twice c_r2 turns it. The regularised law cannot hold: it creeps."""
    y0 = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]  # rocking in roll only, legs hanging

    def run(params, torque):
        # a horizontal field along -i: pure yaw torque k_m P_m cos φ on the upright robot
        Pm = torque / params.k_m
        return simulate(
            params, ConstantField(Pm, 0.0, math.pi / 2), t_end=0.04, initial=y0, **TIGHT
        )

    held = run(COULOMB, 0.5 * P0.c_r2)
    assert np.ptp(held.state[:, 2]) > 0.05  # it did rock (and strike: symmetric, no yaw)
    assert np.all(held.state[:, 3] == 0.0) and np.all(held.state[:, 7] == 0.0)
    turns = run(COULOMB, 2.0 * P0.c_r2)
    assert abs(turns.state[-1, 3]) > 1e-4
    creep = run(dataclasses.replace(P0, friction_model="tanh"), 0.5 * P0.c_r2)
    assert abs(creep.state[-1, 3]) > 1e-7


def test_coulomb_power_balance():
    """dE/dt = −Σ c_k |v_k| over slipping coordinates − leg damping; stuck ones do no work."""
    tr = simulate(
        COULOMB, None, t_end=0.06, initial=[0.3, -0.2, 0.2, 0.0, 4.0, -3.0, 1.0, 2.0], **TIGHT
    )
    idx = next(_phases(tr))
    t, E, Y, m = tr.t[idx], tr.energy[idx], tr.state[idx], tr.mode[idx]
    assert len(idx) > 20 and np.all(m < 4)
    stance = np.where(np.isin(m, [0, 2]), Y[:, 4], Y[:, 5])
    P = -COULOMB.c_r1 * np.abs(stance) - COULOMB.c_r2 * (np.abs(Y[:, 6]) + np.abs(Y[:, 7]))
    P -= COULOMB.c_f1 * (Y[:, 4] ** 2 + Y[:, 5] ** 2)
    W = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(t))])
    assert np.max(np.abs((E - E[0]) - W)) < 2e-3 * np.max(np.abs(W))
    assert np.all(np.diff(E) <= 1e-12 * abs(E[0]))


def test_coulomb_is_the_limit_of_the_regularised_law():
    """As ε shrinks, the tanh law's walk approaches the exact Coulomb law's."""
    ref = simulate(COULOMB, paper_hs(), t_end=1.0, rtol=1e-9, atol=1e-11)
    d = []
    for eps in (0.08, 0.01):
        p = dataclasses.replace(P0, friction_eps=eps, friction_model="tanh")
        tr = simulate(p, paper_hs(), t_end=1.0, rtol=1e-9, atol=1e-11)
        d.append(abs(tr.x[-1] - ref.x[-1]) + abs(tr.y[-1] - ref.y[-1]))
    assert d[1] < d[0]
    assert d[1] < 0.02 * abs(ref.x[-1])


def test_coulomb_walks_and_is_mirror_symmetric():
    tr = simulate(COULOMB, paper_hs(), t_end=3.0)
    assert tr.status == "ok" and len(tr.impacts) >= 15 and tr.x[-1] > 0.045
    y0 = np.array([0.05, -0.05, 0.2, 0.0, 0.0, 0.0, -1.0, 0.0])
    t1 = simulate(COULOMB, paper_hs(), t_end=0.5, initial=y0, **TIGHT)
    t2 = simulate(COULOMB, paper_hs(), t_end=0.5, initial=mirror(y0), **TIGHT)
    np.testing.assert_allclose(t1.impacts.t, t2.impacts.t, atol=1e-9)
    np.testing.assert_allclose(mirror(t1.state[-1]), t2.state[-1], atol=1e-7)


def test_coulomb_energy_never_increases_and_sticking_happens():
    tr = simulate(
        COULOMB, None, t_end=1.0, initial=[0.2, -0.1, 0.45, 0.1, 1.0, -2.0, 0.0, 0.5], **TIGHT
    )
    assert np.all(np.diff(tr.energy) <= 1e-10 * abs(tr.energy[0]))
    # some coordinate is held at exactly zero velocity for a while
    assert np.any(tr.state[:, 7] == 0.0) or np.any(tr.state[:, 4] == 0.0)


def test_kernels_refuse_arrays_too_short_for_the_state():
    """numba does not check bounds: the kernels that write a state refuse a short array."""
    pa = P0.to_array()
    b = np.zeros(3)
    w = np.empty(core.W_SIZE)
    y = np.zeros(core.N_Y)
    short = np.full(core.N_YC + 4, 7.0)
    guard = short.copy()
    assert core.rhs(y, core.MODE_DS, pa, 0.0, b, w, np.empty(core.N_Y))
    assert not core.rhs(y, core.MODE_DS, pa, 0.0, b, w, short[: core.N_YC])
    # a rolling state may be given by its first ten entries; a flight state may not
    assert core.rhs(y[: core.N_YC], core.MODE_DS, pa, 0.0, b, w, np.empty(core.N_Y))
    assert not core.rhs(y[: core.N_YC], core.MODE_FLIGHT, pa, 0.0, b, w, np.empty(core.N_Y))
    assert not core.rhs(y, core.MODE_DS, pa, 0.0, b, w[:100], np.empty(core.N_Y))
    assert not core.impact_project(y, core.MODE_A, core.MODE_B, pa, w, short[: core.N_YC])
    assert core.impact_project(y[: core.N_YC], core.MODE_A, core.MODE_B, pa, w, y.copy())
    assert not core.impact_project(y[: core.N_YC], core.MODE_FLIGHT, core.MODE_B, pa, w, y.copy())
    np.testing.assert_array_equal(short, guard)  # nothing was written
