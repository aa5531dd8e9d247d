"""Exact Coulomb friction in double support, on the reference backend alone.

In ds the friction slots are θ1, θ2 (c_r1) and ψ (c_r2), with ψ̇ = k (θ̇1 − θ̇2). A state at
rest holds (all three slots stuck) exactly where the holding forces can balance the reduced
generalized force f = Bᵀ(Q − h) within their bounds; B is the ds velocity map, here read from
`ReferenceModel.velocities`. Here: a torque below break-away does not creep at all, break-away
happens at the predicted field strength (from the physics of a pure yaw torque, and from a
linear program for a general state), the energy never rises with the field off and the
holding forces stay within their bounds, the enumeration of friction states finds exactly one
consistent assignment and agrees with the linear program and with the analytic hexagon, and
the regularised law converges to the exact one as its width ε shrinks.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import linprog

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.actuation import ConstantField
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import ReferenceModel, make_robot
from bigfoot_gym.sim.simulate import simulate

P = BigFootParams()  # calibrated, Coulomb friction (the default)
DS = core.MODE_DS
RTOL, ATOL = 1e-10, 1e-12
COEF = np.array([P.c_r1, P.c_r1, P.c_r2])  # slots θ1, θ2, ψ
SLOT_Q = (0, 1, 3)  # their indices in q
UPRIGHT = np.zeros(core.N_Y)  # upright at rest in double support (θ1 = θ2 = ψ = 0)


def _ds_map(model, y):
    """The ds velocity map B (7×2): q̇ = B (θ̇1, θ̇2), column by column from `velocities`."""
    cols = []
    for u in ((1.0, 0.0), (0.0, 1.0)):
        yu = np.array(y, dtype=float)
        yu[4:6] = u
        cols.append(model.velocities(yu, DS))
    return np.array(cols).T


def _k(model):
    """The constant k of ψ̇ = k (θ̇1 − θ̇2), read from the ds map."""
    return float(_ds_map(model, UPRIGHT)[3, 0])


def _at_rest_terms(model, y):
    """J (5×7) and Q − h (7) of a ds state at rest (no friction in Q: the slots are rows)."""
    q = model.coordinates(y, DS)
    J = model.jacobian(DS, q)
    h = np.empty(7)
    gk.bias.py_func(q, [0.0] * 7, model.p, model.beta, h)
    Q = model.generalized_forces(DS, q, np.zeros(7), (0.0, 0.0, 0.0))
    return J, Q - h


def _lp_min_ratio(model, y):
    """min over the holding forces of max_k |μ_k| / c_k at a ds state at rest, by linprog.

    The seven equations of M q̈ − Jᵀλ − Σ μ_k e_k = Q − h with q̈ = 0, in the unknowns λ (5),
    μ̃ = μ / c (3) and t, minimising t subject to |μ̃_k| <= t. All stuck can hold iff the
    optimum is <= 1. Rows and the λ columns are scaled to order one for the solver.
    """
    J, f = _at_rest_terms(model, y)
    A = np.zeros((7, 9))
    A[:, :5] = J.T
    for i, j in enumerate(SLOT_Q):
        A[j, 5 + i] = COEF[i]
    b = -f
    col = np.ones(9)
    col[:5] = 1.0 / max(np.abs(A[:, :5]).max(), 1e-300)
    A = A * col
    row = 1.0 / np.maximum(np.abs(A[:, :8]).max(axis=1), np.abs(b))
    A, b = A * row[:, None], b * row
    A_ub = np.zeros((6, 9))
    for i in range(3):
        A_ub[2 * i, 5 + i], A_ub[2 * i, 8] = 1.0, -1.0
        A_ub[2 * i + 1, 5 + i], A_ub[2 * i + 1, 8] = -1.0, -1.0
    cost = np.zeros(9)
    cost[8] = 1.0
    res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(6), A_eq=A, b_eq=b, bounds=[(None, None)] * 9)
    assert res.status == 0, res.message
    return float(res.x[8])


def _hexagon_margin(model, y):
    """The analytic test of all stuck (the spec's hexagon on f = Bᵀ(Q − h)): min margin (N·m)."""
    _, f = _at_rest_terms(model, y)
    f0, f1 = _ds_map(model, y).T @ f
    wide = P.c_r1 + P.c_r2 * abs(_k(model))
    return min(wide - abs(f0), wide - abs(f1), 2.0 * P.c_r1 - abs(f0 + f1))


def _yaw_field(scale):
    """(P_m, φ_m, ψ_m) of a horizontal field across the platform: a pure yaw torque at ψ = 0."""
    return (scale, 0.0, 0.5 * math.pi)


def _unit_yaw_torque():
    """Q_ψ (N·m) of the field of `_yaw_field`(1) on the upright robot; asserts it is pure yaw."""
    model = ReferenceModel(P)
    model.set_field(*_yaw_field(1.0))
    q = model.coordinates(UPRIGHT, DS)
    Q = model.generalized_forces(DS, q, np.zeros(7), (0.0, 0.0, 0.0))
    others = np.delete(Q, 3)
    assert np.abs(others).max() <= 1e-12 * abs(Q[3])
    return float(Q[3])


def _breakaway_torque():
    """τ* = c_r2 + c_r1 / |k|: a pure yaw torque τ on the robot at a pitch equilibrium gives
    f = τ (k, −k), which the holding forces balance while |k τ| <= c_r1 + c_r2 |k|."""
    return P.c_r2 + P.c_r1 / abs(_k(ReferenceModel(P)))


# ----------------------------------------------------------------------------- 1. no creep
def test_torque_below_breakaway_does_not_creep():
    model = ReferenceModel(P)
    _, f = _at_rest_terms(model, UPRIGHT)
    assert np.abs(_ds_map(model, UPRIGHT).T @ f).max() < 1e-20  # upright: a pitch equilibrium
    scale = 0.5 * _breakaway_torque() / _unit_yaw_torque()  # Q_ψ = τ*/2
    tr = simulate(P, ConstantField(*_yaw_field(scale)), 1.0, backend="scipy", rtol=RTOL, atol=ATOL)
    assert tr.status == "ok" and np.all(tr.mode == DS)
    assert np.abs(tr.state[:, 3]).max() <= 1e-9  # ψ
    np.testing.assert_array_equal(tr.state, np.zeros_like(tr.state))  # not even roundoff
    assert tr.stats["steps"] <= 2 and tr.stats["friction_events"] == 0
    assert tr.t[-1] == 1.0


# ----------------------------------------------------------------------------- 2. break-away
def _run_still(y0, slope, field, t_end=0.02):
    """(moved, steps, friction state at the start) of a run from the ds state y0 at rest."""
    model = ReferenceModel(P, slope)
    model.set_field(*field)
    fs = model.ds_friction_state(y0)
    tr = simulate(
        P, ConstantField(*field), t_end, slope, y0[:8], backend="scipy", rtol=RTOL, atol=ATOL
    )
    assert tr.status == "ok" and np.all(tr.mode == DS)
    moved = float(np.abs(tr.state[:, :8] - y0[:8]).max())
    return moved, tr.stats["steps"], fs


def test_breakaway_of_a_pure_yaw_torque_at_the_predicted_threshold():
    """τ of the state is the field's Q_ψ (pure: Q has no other component, see
    `_unit_yaw_torque`); the threshold τ* = c_r2 + c_r1/|k|, k from the ds map."""
    tau_star = _breakaway_torque()
    scale_star = tau_star / _unit_yaw_torque()
    model = ReferenceModel(P)
    model.set_field(*_yaw_field(scale_star))
    assert _lp_min_ratio(model, UPRIGHT) == pytest.approx(1.0, abs=1e-7)  # the LP agrees
    moved, steps, fs = _run_still(UPRIGHT, 0.0, _yaw_field(0.999 * scale_star))
    assert moved == 0.0 and steps == 0 and fs == (0.0, 0.0, 0.0)
    moved, steps, fs = _run_still(UPRIGHT, 0.0, _yaw_field(1.001 * scale_star))
    assert moved > 1e-8 and steps > 0
    sk = math.copysign(1.0, _k(model))  # θ1 forward, θ2 back, ψ with sgn(k)
    assert fs == (1.0, -1.0, sk)


def test_breakaway_of_a_general_state_where_the_lp_says():
    """A tilted state on a slope under a field at an angle: gravity alone is held; the
    break-away field strength is where the LP's least max |μ_k|/c_k reaches 1."""
    slope = 0.02
    y0 = np.zeros(core.N_Y)
    y0[[0, 1, 3]] = (0.02, -0.01, 0.4)
    direction = (0.3, 2.0)  # φ_m, ψ_m
    model = ReferenceModel(P, slope)

    def ratio(scale):
        model.set_field(scale, *direction)
        return _lp_min_ratio(model, y0)

    assert ratio(0.0) < 0.9  # gravity alone is held
    lo, hi = 0.0, 1.0
    assert ratio(hi) > 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ratio(mid) <= 1.0 else (lo, mid)
    scale_star = 0.5 * (lo + hi)
    moved, steps, fs = _run_still(y0, slope, (0.999 * scale_star, *direction))
    assert moved == 0.0 and steps == 0 and fs == (0.0, 0.0, 0.0)
    moved, steps, fs = _run_still(y0, slope, (1.001 * scale_star, *direction))
    assert moved > 1e-9 and steps > 0 and fs != (0.0, 0.0, 0.0)


# ----------------------------------------------------------------------------- 3. energy
def _moving_ds_state(rng):
    y = np.zeros(core.N_Y)
    y[0:2] = rng.uniform(-0.3, 0.3, 2)
    y[3] = rng.uniform(-math.pi, math.pi)
    y[4:6] = rng.normal(0.0, 2.0, 2)
    return y


@pytest.mark.parametrize("slope", [0.0, 0.12], ids=["flat", "slope"])
def test_energy_never_rises_and_holding_forces_stay_bounded(slope):
    """Field off: friction and damping only take energy. Every record of every run, with the
    friction state the integrator had there: stuck slots at exactly zero velocity and
    |μ_k| <= c_k; energy (sampled densely, max_step 0.5 ms) non-increasing in ds."""
    rng = np.random.default_rng(7 if slope == 0.0 else 8)
    model = ReferenceModel(P, slope)
    model.set_field(0.0, 0.0, 0.0)
    seen = set()
    for _ in range(4):
        y0 = _moving_ds_state(rng)
        y0[7] = model.yaw_rate(y0)
        robot = make_robot(P, slope, y0, DS, record=True, rtol=RTOL, atol=ATOL, hmax=5e-4)
        integ = robot.integ
        states = []
        store = integ._store

        def keep(t, y, mode, store=store, integ=integ, states=states):
            store(t, y, mode)
            states.append(integ.fs)

        integ._store = keep
        integ.fs = model.friction_state(robot.y, DS)  # as `advance` sets it
        integ._store(0.0, robot.y, robot.mode)
        while robot.t < 0.15:
            ev = robot.advance(0.15, 0.0, 0.0, 0.0)
            assert ev not in ("fall", "non_finite", "step_underflow", "too_many_events")
        t, Y, modes = robot.take_records()
        assert len(states) == len(t) > 50
        E = np.array([model.energy(Y[i], int(modes[i])) for i in range(len(t))])
        for i in range(len(t)):
            if modes[i] != DS:
                continue
            fs = states[i]
            seen.add(fs.count(0.0))
            v = (Y[i, 4], Y[i, 5], Y[i, 7])
            mu = model.holding_forces(Y[i], DS, fs)
            for k in range(3):
                if fs[k] == 0.0:
                    assert v[k] == 0.0
                    assert abs(mu[k]) <= COEF[k] * (1.0 + 1e-9)
                else:  # (at an event's root, before the switch, v is 0 to roundoff)
                    assert mu[k] == 0.0 and fs[k] * v[k] >= -1e-12
            if i and modes[i - 1] == DS:
                assert E[i] <= E[i - 1] + 1e-12 * abs(E[i - 1]) + 1e-15
        assert E[-1] < E[0]
    assert {0, 1, 3} <= seen  # slipping, one slot stuck, and all three at rest


# ----------------------------------------------------------------------------- 4. consistency
def _rest_state(rng):
    y = np.zeros(core.N_Y)
    y[0:2] = rng.normal(0.0, 0.03, 2)
    y[3] = rng.uniform(-math.pi, math.pi)
    return y


def _one_zero_state(rng, model):
    """A moving ds state with exactly one slot at zero velocity (θ̇1, θ̇2 or ψ̇)."""
    y = _rest_state(rng)
    y[4:6] = rng.normal(0.0, 0.5, 2)
    kind = rng.integers(3)
    if kind < 2:
        y[4 + kind] = 0.0
    else:
        y[5] = y[4]
    y[7] = model.yaw_rate(y)
    return y


def test_ds_friction_state_is_the_one_consistent_assignment():
    """Random ds states with zero velocities under random fields and slopes. At rest: all
    three stuck exactly where no other assignment is consistent, and that is where the LP
    (and the analytic hexagon) say the holding forces fit; moving with one slot at zero
    velocity: exactly one assignment consistent. Cases within 1e-6 of a threshold are counted
    as degenerate and not judged."""
    rng = np.random.default_rng(11)
    scale_star = _breakaway_torque() / _unit_yaw_torque()
    outcomes = {"all stuck": 0, "one stuck": 0, "slipping": 0}
    degenerate = 0
    for i in range(60):
        slope = rng.choice([0.0, 0.05, -0.08])
        model = ReferenceModel(P, slope)
        model.set_field(rng.uniform(0.0, 2.0) * scale_star, rng.uniform(-1, 1), rng.uniform(-3, 3))
        y = _rest_state(rng) if i % 2 == 0 else _one_zero_state(rng, model)
        cands = model.ds_assignments(y)
        n_ok = sum(ok for _, ok in cands)
        fs = model.ds_friction_state(y)
        if i % 2 == 0:
            assert len(cands) == 20  # at most one of the three stuck: 8 + 3·4
            ratio = _lp_min_ratio(model, y)
            margin = _hexagon_margin(model, y)
            if abs(ratio - 1.0) < 1e-6:
                degenerate += 1
                continue
            assert (ratio <= 1.0) == (margin >= 0.0)
            assert (fs == (0.0, 0.0, 0.0)) == (ratio <= 1.0) == (n_ok == 0)
            if ratio <= 1.0:
                mu = model.holding_forces(y, DS, fs)
                assert np.abs(mu).max() <= COEF.max()
                assert np.max(np.abs(mu) / COEF) == pytest.approx(ratio, rel=1e-6)
                outcomes["all stuck"] += 1
                continue
        assert n_ok == 1, (y[4:8], cands)
        assert fs == next(c for c, ok in cands if ok)
        outcomes["one stuck" if 0.0 in fs else "slipping"] += 1
    print(f"ds friction states: {outcomes}, degenerate cases: {degenerate}")
    assert degenerate == 0
    assert min(outcomes.values()) >= 5


# ----------------------------------------------------------------------------- 5. convergence
def test_regularised_law_converges_to_coulomb_in_ds():
    """A yaw slip under a field at twice the break-away torque for 20 ms (all three slots
    slip): the regularised law's final yaw approaches the exact law's, the error falling in
    proportion to ε."""
    field = ConstantField(*_yaw_field(2.0 * _breakaway_torque() / _unit_yaw_torque()))
    exact = simulate(P, field, 0.02, backend="scipy", rtol=RTOL, atol=ATOL)
    assert np.all(exact.mode == DS) and exact.final[3] > 0.01
    errors = []
    for eps in (1e-2, 1e-3, 1e-4):
        p = dataclasses.replace(P, friction_model="tanh", friction_eps=eps)
        tr = simulate(p, field, 0.02, backend="scipy", rtol=RTOL, atol=ATOL)
        assert np.all(tr.mode == DS)
        errors.append(abs(tr.final[3] - exact.final[3]))
    print(f"final yaw error per ε (1e-2, 1e-3, 1e-4): {errors}")
    assert errors[0] < 1e-3
    for coarse, fine in zip(errors, errors[1:], strict=False):
        assert 5.0 < coarse / fine < 20.0


# ----------------------------------------------------------------------------- 6. events
def test_ds_friction_events_snap_velocities_and_release_against_the_holding_force():
    """Random ds runs under random fields, every friction event checked where it happens: a
    slot that sticks has exactly zero velocity (θ̇1 = θ̇2 and ψ̇ = 0 for the yaw slot, ψ̇ =
    k (θ̇1 − θ̇2) recomputed for a pitch slot), a released slot slips with −sgn(μ_k), and the
    new friction state is the rule's at the point."""
    rng = np.random.default_rng(3)
    scale_star = _breakaway_torque() / _unit_yaw_torque()
    kinds = set()
    for _ in range(10):
        slope = float(rng.choice([0.0, 0.05]))
        field = (rng.uniform(0, 3) * scale_star, rng.uniform(-1, 1), rng.uniform(-3, 3))
        model = ReferenceModel(P, slope)
        model.set_field(*field)
        y0 = _moving_ds_state(rng)
        y0[4:6] *= 0.5
        y0[7] = model.yaw_rate(y0)
        robot = make_robot(P, slope, y0, DS, rtol=RTOL, atol=ATOL)
        integ = robot.integ
        event = integ._ds_friction_event

        def check(y, kf, integ=integ, event=event, model=model):
            before, y_pre = integ.fs, y.copy()
            mu = model.holding_forces(y_pre, DS, before)
            after = event(y, kf)
            if before == (0.0, 0.0, 0.0):
                kinds.add("all stuck breaks")
            elif before[kf] == 0.0:
                kinds.add("release")
                assert after[kf] == -math.copysign(1.0, mu[kf])
                assert np.array_equal(y, y_pre)
                assert after == model.ds_friction_state(y, (kf, after[kf]))
            else:
                kinds.add(f"stick {kf}")
                if 0.0 in before:  # the two slipping slots stop together
                    assert y[4] == y[5] == y[7] == 0.0
                elif kf == 2:
                    assert y[4] == y[5] == pytest.approx(0.5 * (y_pre[4] + y_pre[5]))
                    assert y[7] == 0.0
                else:
                    assert y[4 + kf] == 0.0 and y[5 - kf] == y_pre[5 - kf]
                    assert y[7] == model.velocities(y, DS)[3]
                assert after == model.ds_friction_state(y)
            if after == (0.0, 0.0, 0.0):
                kinds.add("all stuck")
            for k in range(3):
                if after[k] == 0.0:
                    assert (y[4], y[5], y[7])[k] == 0.0
            if y[4] == y[5] == 0.0:
                assert y[7] == 0.0
            return after

        integ._ds_friction_event = check
        ev = robot.advance(0.1, *field)
        assert ev == "time" and robot.mode == DS
    assert kinds >= {"stick 0", "stick 1", "stick 2", "release", "all stuck"}
