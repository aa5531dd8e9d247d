"""Exact Coulomb friction in double support (the compiled core).

Double support has the speeds u = (θ̇1, θ̇2) and three friction slots: the feet's rolling
friction on θ1 and θ2 (c_r1) and the pivot friction on ψ (c_r2), whose velocity is
ψ̇ = k (θ̇1 − θ̇2). The checks here do not go through the integrator where they can avoid
it: the stuck solution against the solved generated kernel, the holding set against a linear
programme built from M, h and the ds map, the friction state against a numerical minimiser
of the dissipation objective, and then whole runs for creep, break-away, energy, the exits
and the limit of the regularised law.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import linprog, minimize

from bigfoot_gym import BigFootParams
from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.sim import core
from bigfoot_gym.sim import friction as fr
from bigfoot_gym.sim.stepper import Stepper
from tests.test_physics import mirror

P0 = BigFootParams()
assert P0.friction_model == "coulomb"
K = P0.H / (2.0 * P0.L)  # ψ̇ = K (θ̇1 − θ̇2)
#: the yaw torque that starts a robot at rest at its pitch equilibrium turning: both feet
#: roll in opposite senses (c_r1 each, on the lever 1/(2K)) and the pivot turns (c_r2)
TAU_STAR = P0.c_r2 + P0.c_r1 / K
YAW = (0.0, math.pi / 2)  # a horizontal field across the shaft: a pure yaw torque at rest
ROLL = (math.pi / 2, 0.0)  # a vertical field: a pure roll torque at rest


def _torques(field, y=None):
    b = np.empty(3)
    core.field_vector(1.0, field[0], field[1], 0.0, P0.to_array(), b)
    return core.magnetic_torque(np.zeros(core.N_Y) if y is None else y, b)


def _ds_state(rng, moving=True):
    y = np.zeros(core.N_Y)
    y[core.I_TH1], y[core.I_TH2] = rng.uniform(-0.4, 0.4, 2)
    y[core.I_PSI] = rng.uniform(-math.pi, math.pi)
    if moving:
        y[core.I_DTH1], y[core.I_DTH2] = rng.normal(scale=2.0, size=2)
    y[core.I_DPSI] = K * (y[core.I_DTH1] - y[core.I_DTH2])
    return y


def _field(rng):
    b = np.empty(3)
    P_m = rng.uniform(0.0, 0.05)
    core.field_vector(
        P_m, rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi), 0.0, P0.to_array(), b
    )
    return b


def test_yaw_gain_of_the_ds_map():
    """ψ̇ = K (θ̇1 − θ̇2) in the generated map (the hexagon in `ds_rest_margin` assumes it)."""
    B = np.empty((7, 2))
    gk.ds_map(np.zeros(7), P0.to_array(), B)
    assert B[3, 0] == pytest.approx(K, rel=1e-14)
    assert B[3, 1] == -B[3, 0]


@pytest.mark.parametrize("slot", range(3))
def test_one_stuck_slot_is_the_dynamics_under_its_holding_force(slot):
    """With slot j held, u̇ is the solved ds dynamics under the applied force λ_j, n_j·u̇ = 0."""
    rng = np.random.default_rng(slot)
    p = P0.to_array()
    w = np.empty(core.W_SIZE)
    for _ in range(30):
        y = _ds_state(rng)
        if slot < 2:
            y[core.I_DTH1 + slot] = 0.0
        else:
            y[core.I_DTH2] = y[core.I_DTH1]
        y[core.I_DPSI] = K * (y[core.I_DTH1] - y[core.I_DTH2])
        b = _field(rng)
        fs = np.where(rng.random(3) < 0.5, -1.0, 1.0)
        fs[slot] = 0.0
        r = fr.deriv_coulomb_ds(y, p, 0.1, b, w, fs)
        assert r[0]
        ud = np.array([r[5], r[6]])
        lam = w[core.W_HOLD[0] + slot]
        # the same robot with λ applied as a generalized force, by the solved kernel
        Qphi, Qpsi = core.magnetic_torque(y, b)
        Q = [-P0.c_f1 * y[core.I_DTH1], -P0.c_f1 * y[core.I_DTH2], Qphi, Qpsi]
        for k, i in ((0, 0), (1, 1), (2, 3)):
            if fs[k] != 0.0:
                Q[i] -= (P0.c_r1 if k < 2 else P0.c_r2) * fs[k]
        Q[(0, 1, 3)[slot]] += lam
        s = gk.dyn_ds(*y[:8], p, 0.1, *Q)
        np.testing.assert_allclose(ud, [s[1], s[2]], rtol=1e-9, atol=1e-9 * np.abs(ud).max())
        held = (ud[0], ud[1], r[8])[slot]
        assert held == 0.0
        # the rest of q̈ (ψ̈, Ẍ, Ÿ) is the solved kernel's too
        qdd = w[core.W_QDD[0] : core.W_QDD[1]]
        np.testing.assert_allclose(qdd[4:6], [s[8], s[9]], rtol=1e-9, atol=1e-12)


def _reduced_force_at_rest(y, b, beta):
    """f = Bᵀ (Q − h) at rest from M, h, the ds map and the field torques (no sys_ds)."""
    p = P0.to_array()
    q = np.array([y[0], y[1], 0.0, y[3], 0.0, 0.0, 0.0])
    B = np.empty((7, 2))
    gk.ds_map(q, p, B)
    h = np.empty(7)
    gk.bias(q, np.zeros(7), p, beta, h)
    Q = np.empty(7)
    gk.mag_force(q, b, Q)
    return B.T @ (Q - h), B[3]


def _holds(f, k):
    """Whether friction can hold f at rest: a linear programme over the three slots."""
    c1, c2 = P0.c_r1, P0.c_r2
    A = np.array([[c1, 0.0, c2 * k[0]], [0.0, c1, c2 * k[1]]])
    res = linprog(np.zeros(3), A_eq=A, b_eq=f, bounds=[(-1, 1)] * 3, method="highs")
    return res.status == 0


def test_rest_margin_is_the_set_friction_can_hold():
    """The sign of `ds_rest_margin` is the feasibility of the holding forces (an LP)."""
    rng = np.random.default_rng(11)
    p = P0.to_array()
    n_hold = n_slip = 0
    for _ in range(300):
        y = _ds_state(rng, moving=False)
        beta = rng.uniform(-0.15, 0.15)
        b = _field(rng) * rng.uniform(0.0, 0.05)
        m = fr.ds_rest_margin(y, p, beta, b)
        f, k = _reduced_force_at_rest(y, b, beta)
        # the margin's f is this f (the generated reduced system at rest)
        r = gk.sys_ds(
            *y[:8], p, beta, *(np.array([0.0, 0.0]).tolist() + list(core.magnetic_torque(y, b)))
        )
        np.testing.assert_allclose([r[3], r[4]], f, rtol=1e-9, atol=1e-9 * P0.c_r1)
        if abs(m) < 1e-6 * P0.c_r1:
            continue
        assert (m >= 0.0) == _holds(f, k), (m, f)
        n_hold += m >= 0.0
        n_slip += m < 0.0
    assert n_hold > 20 and n_slip > 20


def _objective(A, f, k, x):
    c = (P0.c_r1, P0.c_r1, P0.c_r2)
    n = ((1.0, 0.0), (0.0, 1.0), (k[0], k[1]))
    return (
        0.5 * x @ A @ x - f @ x + sum(ci * abs(ni[0] * x[0] + ni[1] * x[1]) for ci, ni in zip(c, n))
    )


def test_break_away_from_rest_is_the_maximal_dissipation_choice():
    """At rest the friction state's u̇ minimises ½ u̇ᵀA u̇ − f·u̇ + Σ c_k |n_k·u̇|."""
    rng = np.random.default_rng(12)
    p = P0.to_array()
    w = np.empty(core.W_SIZE)
    fs = np.empty(3)
    seen = set()
    for _ in range(200):
        y = _ds_state(rng, moving=False)
        beta = rng.uniform(-0.15, 0.15)
        b = _field(rng)
        if fr.ds_rest_margin(y, p, beta, b) >= 0.0:
            continue
        fr.ds_friction_state(y, p, beta, b, fs)
        assert fr.ds_held(p, fs) != fr.DS_ALL
        r = fr.deriv_coulomb_ds(y, p, beta, b, w, fs)
        assert r[0]
        x = np.array([r[5], r[6]])
        s = gk.sys_ds(*y[:8], p, beta, 0.0, 0.0, *core.magnetic_torque(y, b))
        A = np.array([[s[0], s[1]], [s[1], s[2]]])
        f = np.array([s[3], s[4]])
        k = (s[6], s[7])
        best = min(
            (
                minimize(
                    lambda z: _objective(A, f, k, z),
                    x0,
                    method="Nelder-Mead",
                    options={"xatol": 1e-10, "fatol": 1e-16, "maxiter": 4000},
                )
                for x0 in (x, np.zeros(2), 2 * x, rng.normal(size=2) * np.abs(x).max())
            ),
            key=lambda res: res.fun,
        )
        phi = _objective(A, f, k, x)
        assert phi <= best.fun + 1e-9 * abs(best.fun), (phi, best.fun)
        # every slipping slot accelerates the way it slips
        v = (x[0], x[1], k[0] * x[0] + k[1] * x[1])
        for j in range(3):
            if fs[j] != 0.0:
                assert fs[j] * v[j] > 0.0
            else:
                assert abs(v[j]) <= 1e-12 * np.abs(x).max()
        seen.add(fr.ds_held(p, fs))
    assert seen >= {-1, 2}  # both a free break-away and a straight roll (yaw held) occur


def _run(params, field, P_m, t_end, initial=None, slope=0.0, capacity=1 << 14):
    st = Stepper(params, slope=slope)
    st.reset(initial)
    st.record(capacity)
    events = []
    while st.t < t_end:
        ev = st.advance(t_end, P_m, *field)
        events.append(ev)
        if ev in ("fall", "non_finite", "too_many_events", "too_many_steps", "step_underflow"):
            break
    T, Y, M = st.take_records()
    return st, events, T, Y, M


def test_no_creep_under_half_the_break_away_torque():
    """At rest under half the break-away yaw torque the robot does not turn at all in 1 s."""
    Qphi, Qpsi = _torques(YAW)
    assert Qphi == 0.0 and Qpsi > 0.0
    st, events, T, Y, M = _run(P0, YAW, 0.5 * TAU_STAR / Qpsi, 1.0)
    assert events == ["time"] and st.mode == core.MODE_DS and st.t == 1.0
    assert abs(st.y[core.I_PSI]) <= 1e-9
    assert st.stats["steps"] == 0  # at rest for good: no step integrated
    # the regularised law creeps where Coulomb friction holds
    tanh = dataclasses.replace(P0, friction_model="tanh")
    st, *_ = _run(tanh, YAW, 0.5 * TAU_STAR / Qpsi, 1.0)
    assert abs(st.y[core.I_PSI]) > 1e-3


@pytest.mark.parametrize("frac", [0.999, 1.001])
def test_break_away_exactly_at_the_threshold(frac):
    """The yaw torque c_r2 + c_r1 / K starts a robot at rest turning: not below it, above it."""
    _, Qpsi = _torques(YAW)
    st, events, T, Y, M = _run(P0, YAW, frac * TAU_STAR / Qpsi, 0.2)
    assert st.mode == core.MODE_DS and "fall" not in events
    if frac < 1.0:
        assert st.y[core.I_PSI] == 0.0 and st.stats["steps"] == 0
    else:
        assert st.y[core.I_PSI] > 1e-6
        # it turns on the spot: the feet roll in opposite senses at equal speed
        assert st.y[core.I_DTH1] == pytest.approx(-st.y[core.I_DTH2], rel=1e-6)


@pytest.mark.parametrize("slope", [0.0, 0.1])
def test_energy_never_increases_in_double_support(slope):
    """Field off, Coulomb friction: T + V never rises along ds motion that comes to rest."""
    rng = np.random.default_rng(int(slope * 10) + 3)
    p = P0.to_array()
    n_rest = 0
    for _ in range(6):
        y = _ds_state(rng)
        init = np.concatenate([y[:2], [0.0, y[3]], y[4:6], [0.0, 0.0]])
        st, events, T, Y, M = _run(P0, (0.0, 0.0), 0.0, 0.5, init, slope)
        keep = M == core.MODE_DS
        E = core.energies(Y[keep], M[keep].astype(np.int64), p, slope)
        assert keep.sum() > 10
        scale = np.abs(E).max() + 1e-12
        assert np.all(np.diff(E) <= 1e-11 * scale), np.diff(E).max() / scale
        n_rest += st.mode == core.MODE_DS and st.y[core.I_DTH1] == st.y[core.I_DTH2] == 0.0
    assert n_rest >= 1


def _exit_power(params, t_end=0.05):
    """The smallest P_m of a vertical field that takes a robot at rest out of ds (bisection)."""
    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        _, events, *_ = _run(params, ROLL, mid, t_end)
        if "double_support_exit" in events:
            hi = mid
        else:
            lo = mid
    return hi


def test_the_exit_from_double_support_overcomes_the_static_roll_friction():
    """Coulomb: a foot lifts when the roll torque beats gravity plus c_r2 (tanh: gravity)."""
    Qphi, Qpsi = _torques(ROLL)
    assert Qpsi == 0.0 and Qphi > 0.0
    tanh = dataclasses.replace(P0, friction_model="tanh")
    t_coulomb = _exit_power(P0) * Qphi
    t_tanh = _exit_power(tanh) * Qphi
    assert t_coulomb - t_tanh == pytest.approx(P0.c_r2, rel=1e-4)


def test_regularised_law_converges_to_coulomb():
    """A turn on the spot that friction brings to rest: tanh(v/ε) → sgn as ε → 0."""
    y = np.zeros(8)
    y[4], y[5] = 3.0, -3.0  # θ̇1 = −θ̇2: turning
    _, Qpsi = _torques(YAW)
    P_m = 0.5 * TAU_STAR / Qpsi  # a torque that holds once the robot has stopped
    st, *_ = _run(P0, YAW, P_m, 0.4, y)
    assert st.y[core.I_DTH1] == 0.0 and st.y[core.I_DTH2] == 0.0  # stopped and stuck
    psi = st.y[core.I_PSI]
    errs = []
    for eps in (1e-2, 1e-3, 1e-4):
        tanh = dataclasses.replace(P0, friction_model="tanh", friction_eps=eps)
        st, *_ = _run(tanh, YAW, P_m, 0.4, y)
        errs.append(abs(st.y[core.I_PSI] - psi))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.3 * errs[1] and errs[1] < 0.3 * errs[0]


def test_double_support_friction_is_mirror_symmetric():
    """A ↔ B: the mirrored start under the mirrored field gives the mirrored run, event by event."""
    rng = np.random.default_rng(21)
    n_events = n_held = 0
    for _ in range(4):
        y = np.zeros(8)
        y[0], y[1] = rng.uniform(-0.3, 0.3, 2)
        y[4], y[5] = rng.normal(scale=1.5, size=2)
        phi_m, psi_m = rng.uniform(-0.6, 0.6), rng.uniform(-math.pi, math.pi)
        P_m = rng.uniform(0.0, 0.06)
        st1, ev1, T1, Y1, M1 = _run(P0, (phi_m, psi_m), P_m, 0.3, y)
        st2, ev2, T2, Y2, M2 = _run(P0, (-phi_m, -psi_m), P_m, 0.3, mirror(y))
        assert ev1 == ev2
        np.testing.assert_allclose(T1, T2, rtol=0, atol=1e-9)
        np.testing.assert_allclose(mirror(st1.y), st2.y, rtol=0, atol=1e-7)
        n_events += len(T1)
        n_held += int(np.any((Y1[:, 4] == 0.0) | (Y1[:, 5] == 0.0) | (Y1[:, 7] == 0.0)))
    assert n_events > 20 and n_held >= 2  # runs in which a slot sticks
