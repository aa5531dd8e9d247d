"""The reference backend (KKT form, solve_ivp) against the compiled core and its driver."""

import dataclasses
import functools
import itertools
import math

import numpy as np
import pytest

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.actuation.schedules import HeelStrikePulse
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import ReferenceModel, slot_index
from bigfoot_gym.sim.simulate import simulate

RTOL_DYN = 1e-9
RTOL_IMPACT = 1e-10
N_STATES = 20

PARAMS = BigFootParams(friction_model="tanh")  # the coulomb law is tested below
# Both formulation options and a lab-fixed field, to cover every branch of the forces.
PARAMS_ALT = dataclasses.replace(PARAMS, field_frame="space", leg_damping="relative")
FIELDS = [
    pytest.param(PARAMS, 0.0, (0.0, 0.0, 0.0), id="no-field"),
    pytest.param(PARAMS, 0.15, (0.7, math.radians(60), math.radians(20)), id="field-slope"),
    pytest.param(PARAMS_ALT, -0.1, (1.3, -0.4, 2.0), id="space-field-relative-damping"),
]


def _random_state(rng, mode, p):
    """A state (14) with φ inside the region of ``mode`` (ds: φ = φ̇ = 0, consistent ψ̇)."""
    al, ao = p.alpha, p.edge_angle
    y = np.zeros(core.N_Y)
    y[0:2] = rng.uniform(-1.0, 1.0, 2)
    y[3] = rng.uniform(-math.pi, math.pi)
    y[4:8] = rng.normal(0.0, 3.0, 4)
    y[8:10] = rng.uniform(-0.05, 0.05, 2)
    lo, hi = {
        core.MODE_A: (0.0, al),
        core.MODE_B: (-al, 0.0),
        core.MODE_C: (al, ao),
        core.MODE_D: (-ao, -al),
        core.MODE_E: (ao, 0.5 * math.pi - 0.01),
        core.MODE_F: (-0.5 * math.pi + 0.01, -ao),
        core.MODE_DS: (0.0, 0.0),
    }[mode]
    y[2] = rng.uniform(lo, hi)
    if mode == core.MODE_DS:
        y[6] = 0.0
        y[7] = p.H * (y[4] - y[5]) / (2.0 * p.L)
    return y


#: the rolling contact states: single support on the six geometries a..f, and ds
ROLLING = [
    core.MODE_A,
    core.MODE_B,
    core.MODE_C,
    core.MODE_D,
    core.MODE_E,
    core.MODE_F,
    core.MODE_DS,
]


def _core_field(p, slope, field):
    b = np.empty(3)
    core.field_vector(field[0], field[1], field[2], slope, p.to_array(), b)
    return b


def _model(p, slope, field):
    model = ReferenceModel(p, slope)
    model.set_field(*field)
    return model


def _assert_close(actual, expected, rtol):
    """Agreement relative to the size of the expected vector (its components mix units)."""
    expected = np.asarray(expected)
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=rtol * np.max(np.abs(expected)))


# ----------------------------------------------------------------------------- 1. dynamics
@pytest.mark.parametrize("p, slope, field", FIELDS)
def test_field_vector_matches_core(p, slope, field):
    np.testing.assert_allclose(
        _model(p, slope, field).b, _core_field(p, slope, field), rtol=1e-14, atol=1e-20
    )


@pytest.mark.parametrize("mode", ROLLING, ids=[core.MODE_NAMES[m] for m in ROLLING])
@pytest.mark.parametrize("p, slope, field", FIELDS)
def test_kkt_accelerations_match_core_rhs(mode, p, slope, field):
    rng = np.random.default_rng(100 + mode)
    model = _model(p, slope, field)
    b = _core_field(p, slope, field)
    pa = p.to_array()
    w = np.empty(core.W_SIZE)
    dy = np.empty(core.N_Y)
    for _ in range(N_STATES):
        y = _random_state(rng, mode, p)
        assert core.rhs(y, mode, pa, slope, b, w, dy)
        _assert_close(model.derivative(y, mode), dy, RTOL_DYN)


@pytest.mark.parametrize("mode", ROLLING, ids=[core.MODE_NAMES[m] for m in ROLLING])
@pytest.mark.parametrize("p, slope, field", FIELDS)
def test_kkt_contact_force_matches_core(mode, p, slope, field):
    """λ of the KKT system = Newton's law for the whole robot (core.contact_force)."""
    rng = np.random.default_rng(200 + mode)
    model = _model(p, slope, field)
    b = _core_field(p, slope, field)
    pa = p.to_array()
    w = np.empty(core.W_SIZE)
    F = np.empty(3)
    for _ in range(N_STATES):
        y = _random_state(rng, mode, p)
        assert core.contact_force(y, mode, pa, slope, b, w, F)
        _assert_close(model.contact_force(y, mode), F, RTOL_DYN)
        if mode != core.MODE_DS:
            assert model.normal_force(y, mode) == pytest.approx(
                F[2], rel=RTOL_DYN, abs=RTOL_DYN * np.abs(F).max()
            )


def test_double_support_keeps_phi_zero():
    rng = np.random.default_rng(3)
    model = _model(PARAMS, 0.1, (0.5, 0.3, 0.2))
    for _ in range(N_STATES):
        y = _random_state(rng, core.MODE_DS, PARAMS)
        _, qd, qdd, _ = model.kkt(y, core.MODE_DS)
        assert abs(qd[2]) < 1e-12 and abs(qdd[2]) < 1e-9 * np.abs(qdd).max()
        assert qd[3] == pytest.approx(y[7], rel=1e-12)


# ----------------------------------------------------------------------------- 2. impacts
IMPACTS = [
    (core.MODE_A, core.MODE_B),
    (core.MODE_B, core.MODE_A),
    (core.MODE_A, core.MODE_DS),
    (core.MODE_B, core.MODE_DS),
]


@pytest.mark.parametrize("old, new", IMPACTS, ids=lambda m: core.MODE_NAMES[m])
def test_kkt_impact_map_matches_core(old, new):
    rng = np.random.default_rng(300 + 5 * old + new)
    model = ReferenceModel(PARAMS)
    pa = PARAMS.to_array()
    w = np.empty(core.W_SIZE)
    y_core = np.empty(core.N_Y)
    for _ in range(N_STATES):
        y = _random_state(rng, old, PARAMS)
        y[2] = 0.0
        y_ref, lam = model.impact(y, old, new)
        assert core.impact_project(y, old, new, pa, w, y_core)
        _assert_close(y_ref, y_core, RTOL_IMPACT)
        # momentum balance: M (q̇⁺ − q̇⁻) = J_newᵀ Λ, and the new contact(s) at rest
        q = model.coordinates(y_ref, new)
        M = np.empty((7, 7))
        gk.mass_matrix.py_func(q, model.p, M)
        dq = model.velocities(y_ref, new) - model.velocities(y, old)
        J = model.jacobian(new, q)
        _assert_close(M @ dq, J.T @ lam, 1e-9)
        assert np.abs(J @ model.velocities(y_ref, new)).max() < 1e-12


def test_downward_roll_impact_pushes_up():
    """Rolling down from leg A onto B: the impulse of B's edge on the robot points up."""
    model = ReferenceModel(PARAMS)
    y = np.array([0.2, -0.1, 0.0, 0.1, 0.5, -0.5, -3.0, 0.2, 0.0, 0.0])
    y_post, lam = model.impact(y, core.MODE_A, core.MODE_B)
    assert lam[2] > 0.0
    assert y_post[6] < 0.0  # keeps rolling onto B
    y_mirror = y * np.array([1, 1, -1, 1, 1, 1, -1, 1, 1, 1])
    y_mirror[6] = 3.0
    _, lam_a = model.impact(y_mirror, core.MODE_B, core.MODE_A)
    assert lam_a[2] > 0.0


# ----------------------------------------------------------------------------- 3. simulate
FREE = dataclasses.replace(PARAMS, c_r1=0.0, c_r2=0.0, c_f1=0.0)
RUNS = {
    "rocking": (FREE, None, 0.15, [0.1, -0.1, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0]),
    "walking": (PARAMS, "heel-strike", 1.0, None),
    # starts on the curved sole (c): edge switch c -> a, then impacts; friction ends it in ds
    "sole-to-ds": (PARAMS, None, 0.6, [0.2, 0.1, 0.5, 0.3, 1.0, 0.0, 0.0, 0.0]),
}


def _schedule(name):
    if name == "heel-strike":
        return HeelStrikePulse(math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3)
    return None


@functools.cache
def _run(name):
    p, sched, t_end, initial = RUNS[name]
    slope = 0.1 if name == "sole-to-ds" else 0.0
    fast = simulate(p, _schedule(sched), t_end, slope, initial, rtol=1e-10, atol=1e-12)
    ref = simulate(
        p, _schedule(sched), t_end, slope, initial, backend="scipy", rtol=1e-10, atol=1e-12
    )
    return name, fast, ref


@pytest.fixture(params=sorted(RUNS))
def pair(request):
    return _run(request.param)


def test_backends_same_events(pair):
    name, fast, ref = pair
    assert fast.status == ref.status == "ok"
    assert [e for _, e in fast.events] == [e for _, e in ref.events]
    assert fast.impacts.kind == ref.impacts.kind
    np.testing.assert_array_equal(fast.impacts.mode_after, ref.impacts.mode_after)
    np.testing.assert_allclose(
        [t for t, _ in fast.events], [t for t, _ in ref.events], rtol=0.0, atol=1e-9
    )
    if name != "sole-to-ds":
        assert len(ref.impacts) >= 3
    else:
        assert ref.events[-1][1] == "double_support_enter"


def test_backends_same_states(pair):
    _, fast, ref = pair
    assert len(fast.impacts) == len(ref.impacts)
    np.testing.assert_allclose(ref.impacts.t, fast.impacts.t, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(ref.impacts.pre, fast.impacts.pre, rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(ref.impacts.post, fast.impacts.post, rtol=0.0, atol=1e-6)
    assert ref.t[-1] == fast.t[-1]
    np.testing.assert_allclose(ref.final, fast.final, rtol=0.0, atol=1e-6)
    assert ref.final_mode == fast.final_mode
    assert ref.energy[-1] == pytest.approx(fast.energy[-1], rel=1e-6)


def test_backends_same_impulses(pair):
    """The impulse of every stance switch: rows X, Y, Z of M (q̇⁺ − q̇⁻) and the sum of Λ."""
    _, fast, ref = pair
    assert fast.impacts.impulse.shape == ref.impacts.impulse.shape == (len(ref.impacts), 3)
    for got, want in zip(fast.impacts.impulse, ref.impacts.impulse, strict=True):
        _assert_close(got, want, 1e-6)


def test_backends_same_contact_forces(pair):
    """Contact forces of the samples: the same states through both formulations, and each
    backend along its own run at the stance switches (where the two runs have samples at the
    same times)."""
    _, fast, ref = pair
    F = fast.contact_force
    assert F.shape == (len(fast.t), 3) and np.all(np.isfinite(F))
    F_kkt = dataclasses.replace(fast, backend="scipy").contact_force
    for got, want in zip(F, F_kkt, strict=True):
        _assert_close(got, want, RTOL_DYN)
    np.testing.assert_array_equal(fast.normal_force, F[:, 2])
    i_fast = np.searchsorted(fast.t, fast.impacts.t)  # the sample just before each switch
    i_ref = np.searchsorted(ref.t, ref.impacts.t)
    np.testing.assert_allclose(fast.normal_force[i_fast], ref.normal_force[i_ref], rtol=1e-6)
    np.testing.assert_allclose(fast.friction_ratio[i_fast], ref.friction_ratio[i_ref], rtol=1e-6)


@functools.cache
def _paper_gait():
    """The paper's heel-strike gait (Coulomb friction, the default) on both backends."""
    runs = [
        simulate(
            BigFootParams(),
            HeelStrikePulse(math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3),
            1.0,
            backend=backend,
            rtol=1e-10,
            atol=1e-12,
        )
        for backend in ("numba", "scipy")
    ]
    return tuple(runs)


def test_paper_gait_impulses_agree_between_backends():
    """The core's impulse (M (q̇⁺ − q̇⁻), rows X, Y, Z) is the reference's Λ to 1e-9."""
    fast, ref = _paper_gait()
    assert fast.impacts.kind == ref.impacts.kind and len(fast.impacts) >= 6
    for got, want in zip(fast.impacts.impulse, ref.impacts.impulse, strict=True):
        _assert_close(got, want, 1e-9)
    # the impulses are the sums of the reference's multipliers (5 rows into double support)
    for lam, total, post in zip(
        ref.stats["impulse"], ref.impacts.impulse, ref.impacts.post, strict=True
    ):
        mode = core.MODE_DS if len(lam) == 5 else core.MODE_A
        np.testing.assert_array_equal(ReferenceModel.total(post[3], mode, lam), total)


def test_reference_trajectory_is_consistent(pair):
    _, _, ref = pair
    n = len(ref.t)
    assert ref.state.shape == (n, 8) and ref.mode.shape == ref.energy.shape == (n,)
    assert np.all(np.diff(ref.t) >= 0.0)
    assert len(ref.stats["impulse"]) == len(ref.impacts)
    for lam, kind in zip(ref.stats["impulse"], ref.impacts.kind, strict=True):
        assert lam.shape == ((3,) if kind == "impact" else (5,))
    # every impact happens on the inner edge at φ = 0, from a or b
    assert np.all(np.isin(ref.impacts.mode_before, [core.MODE_A, core.MODE_B]))
    np.testing.assert_array_equal(ref.impacts.pre[:, 2], 0.0)


def test_numba_mode_before_is_pre_impact_state():
    _, fast, ref = _run("sole-to-ds")  # starts a core.advance call on the curved sole
    np.testing.assert_array_equal(fast.impacts.mode_before, ref.impacts.mode_before)


def test_unknown_option_rejected():
    with pytest.raises(TypeError):
        simulate(PARAMS, None, 0.01, backend="scipy", rtool=1e-8)
    with pytest.raises(ValueError):
        simulate(PARAMS, None, 0.01, backend="scipy", fixed_step=1e-4)


def test_record_false_keeps_start_and_end():
    ini = [0.1, -0.1, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0]
    full = simulate(FREE, None, 0.02, initial=ini, backend="scipy")
    short = simulate(FREE, None, 0.02, initial=ini, backend="scipy", record=False)
    assert short.t.tolist() == [0.0, 0.02]
    np.testing.assert_allclose(short.final, full.final, rtol=0.0, atol=1e-12)


# ----------------------------------------------------------------------------- 4. Coulomb friction
SINGLE = [core.MODE_A, core.MODE_B, core.MODE_C, core.MODE_D, core.MODE_E, core.MODE_F]
COULOMB_FIELDS = [
    pytest.param(dataclasses.replace(p, friction_model="coulomb"), slope, field, id=par.id)
    for par in FIELDS
    for p, slope, field in [par.values]
]
# every friction state of the three slots (stance pitch, φ, ψ): +1 / −1 slipping, 0 stuck
FRICTION_STATES = list(itertools.product([-1.0, 0.0, 1.0], repeat=3))


def _with_friction_state(y, mode, fs):
    """The state with each slot's velocity of the sign of fs (exactly 0 where stuck)."""
    y = y.copy()
    for k in range(3):
        j = 4 + slot_index(mode, k)
        y[j] = fs[k] * abs(y[j])
    return y


@pytest.mark.parametrize("mode", SINGLE, ids=[core.MODE_NAMES[m] for m in SINGLE])
@pytest.mark.parametrize("p, slope, field", COULOMB_FIELDS)
def test_coulomb_dynamics_and_holding_forces_match_core(mode, p, slope, field):
    """Stuck slots as KKT rows e_kᵀ q̈ = 0: the same accelerations, multipliers and guards."""
    rng = np.random.default_rng(400 + mode)
    model = _model(p, slope, field)
    b = _core_field(p, slope, field)
    pa = p.to_array()
    w = np.empty(core.W_SIZE)
    g = np.empty(core.N_GUARDS)
    for combo in FRICTION_STATES:
        fs = np.array(combo)
        y = _with_friction_state(_random_state(rng, mode, p), mode, fs)
        ok, *dy = core.deriv(y, mode, pa, slope, b, w, fs)
        assert ok
        lam = w[core.W_HOLD[0] : core.W_HOLD[1]].copy()
        d_ref = model.derivative(y, mode, fs)[: core.N_YC]  # a rolling state: the first ten
        _assert_close(d_ref, dy, RTOL_DYN)
        _assert_close(model.holding_forces(y, mode, fs), lam, RTOL_DYN)
        for k in range(3):
            if fs[k] == 0.0:  # held exactly, not to roundoff
                assert d_ref[4 + slot_index(mode, k)] == 0.0
            else:
                assert lam[k] == 0.0
        core.guards(y, mode, pa, slope, b, w, g, 1, fs)
        _assert_close(model.guards(y, mode, fs)[3:], g[3:], RTOL_DYN)


@pytest.mark.parametrize("mode", SINGLE, ids=[core.MODE_NAMES[m] for m in SINGLE])
def test_coulomb_friction_state_matches_core(mode):
    """Zero velocities start stuck; those that cannot hold are released, the worst first."""
    p = dataclasses.replace(PARAMS, friction_model="coulomb", c_r1=1e-6, c_r2=1e-6)
    rng = np.random.default_rng(500 + mode)
    model = ReferenceModel(p)
    pa = p.to_array()
    w = np.empty(core.W_SIZE)
    fs = np.empty(3)
    outcomes = set()
    for _ in range(N_STATES):
        y = _random_state(rng, mode, p)
        y[4:8] *= 0.1
        for k in range(3):
            if rng.random() < 0.7:
                y[4 + slot_index(mode, k)] = 0.0
        core.friction_init(y, mode, pa, 0.0, np.zeros(3), w, fs)
        assert model.friction_state(y, mode) == tuple(fs)
        outcomes.update(fs[k] for k in range(3) if y[4 + slot_index(mode, k)] == 0.0)
    assert outcomes == {-1.0, 0.0, 1.0}  # held, and released either way


COULOMB = dataclasses.replace(PARAMS, friction_model="coulomb")
# c_r2 above the roll holding torque of the tilted robot at rest (3.1e-6 N·m at α − 0.005)
COULOMB_STICKY = dataclasses.replace(COULOMB, c_r2=5e-6)
TILTED = [0.0, 0.0, PARAMS.alpha - 0.005, 0.0, 0.0, 0.0, 0.0, 0.0]
COULOMB_RUNS = {
    "walking": (COULOMB, "heel-strike", 0.5, 0.0, None),
    # the default c_r2 cannot hold the tilted robot: it breaks away at once and rocks down
    "tilted": (COULOMB, None, 0.2, 0.0, TILTED),
    "tilted-held": (COULOMB_STICKY, None, 0.2, 0.0, TILTED),
    # edge switch c -> a, stick-slip while rocking, Zeno rocking into ds
    "sole-to-ds": (COULOMB, None, 0.6, 0.1, [0.2, 0.1, 0.5, 0.3, 1.0, 0.0, 0.0, 0.0]),
}


@functools.cache
def _coulomb_run(name):
    p, sched, t_end, slope, initial = COULOMB_RUNS[name]
    fast = simulate(p, _schedule(sched), t_end, slope, initial, rtol=1e-10, atol=1e-12)
    ref = simulate(
        p, _schedule(sched), t_end, slope, initial, backend="scipy", rtol=1e-10, atol=1e-12
    )
    return name, fast, ref


@pytest.mark.parametrize("name", sorted(COULOMB_RUNS))
def test_coulomb_backends_agree(name):
    _, fast, ref = _coulomb_run(name)
    assert fast.status == ref.status == "ok"
    assert [e for _, e in fast.events] == [e for _, e in ref.events]
    assert fast.impacts.kind == ref.impacts.kind
    np.testing.assert_array_equal(fast.impacts.mode_after, ref.impacts.mode_after)
    np.testing.assert_allclose(ref.impacts.t, fast.impacts.t, rtol=0.0, atol=1e-8)
    np.testing.assert_allclose(ref.impacts.pre, fast.impacts.pre, rtol=0.0, atol=1e-6)
    assert ref.t[-1] == fast.t[-1]
    np.testing.assert_allclose(ref.final, fast.final, rtol=0.0, atol=1e-6)
    assert ref.final_mode == fast.final_mode
    assert ref.energy[-1] == pytest.approx(fast.energy[-1], rel=1e-6)


def test_coulomb_runs_stick_and_slip():
    _, _, walk = _coulomb_run("walking")
    assert len(walk.impacts) >= 3 and walk.stats["friction_events"] > 10
    assert np.any(walk.state[:, 4:8] == 0.0)  # some slot held at exactly zero velocity
    _, _, tilted = _coulomb_run("tilted")
    assert tilted.stats["friction_events"] > 0 and len(tilted.impacts) > 0
    assert tilted.final_mode == core.MODE_DS


def test_coulomb_static_friction_holds_tilted_robot_exactly():
    _, fast, ref = _coulomb_run("tilted-held")
    for tr in (fast, ref):
        assert np.all(tr.mode == core.MODE_A) and not tr.impacts.t.size
        np.testing.assert_array_equal(tr.state, np.tile(TILTED, (len(tr.t), 1)))
    assert ref.stats["friction_events"] == 0


def test_coulomb_event_cap_ends_both_backends():
    """Both backends count the events of one constant-field segment against max_events."""
    initial = [0.2, -0.1, 0.45, 0.1, 1.0, -2.0, 0.0, 0.5]
    for backend in ("numba", "scipy"):
        tr = simulate(COULOMB, None, 0.3, initial=initial, backend=backend, max_events=1)
        assert tr.status == "failed" and tr.reason.startswith("too many events")
        assert 0.01 < tr.t[-1] < 0.015  # the second event: a stick near t = 12 ms


def test_reference_converges_as_tolerances_tighten():
    """The reference's own error falls with its tolerance (against a tighter run of itself)."""
    hs = functools.partial(HeelStrikePulse, math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3)
    ref = simulate(PARAMS, hs(), 0.3, backend="scipy", rtol=1e-12, atol=1e-14)
    errs = []
    for rtol in (1e-6, 1e-8, 1e-10):
        tr = simulate(PARAMS, hs(), 0.3, backend="scipy", rtol=rtol, atol=rtol * 1e-2)
        assert len(tr.impacts) == len(ref.impacts)
        errs.append(np.max(np.abs(tr.state[-1] - ref.state[-1])))
    assert errs[0] > errs[1] > errs[2]
