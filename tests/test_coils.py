"""Coils with bandwidth in the compiled core: a first-order lag per coil axis.

The field of each coil axis follows its command through τ ċ = c_cmd − c, τ = 1/(2π f_c); the
tests write that exponential themselves and check the core's closed form against it, the
dynamics under a lagging field against the work-energy theorem, the lift of a foot from rest
against the threshold crossing the exponential predicts, and the ideal limit against today's
pulses.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation import HeelStrike
from bigfoot_gym.analysis.metrics import field_power, field_work
from bigfoot_gym.sim import core
from bigfoot_gym.sim.stepper import Stepper

DEG = math.pi / 180
P0 = BigFootParams()
ROLL = (math.pi / 2, 0.0)  # a vertical field: a pure roll torque at rest


def _lag(fc):
    return dataclasses.replace(P0, coil_cutoff_hz=fc)


def _tau(fc):
    return 1.0 / (2.0 * math.pi * fc)


def _coil_cmd(p, P_m, phi_m, psi_m):
    """k_m P_m j_m in the coils' axes, written out here."""
    c = math.cos(phi_m)
    return p.k_m * P_m * np.array([-c * math.sin(psi_m), c * math.cos(psi_m), math.sin(phi_m)])


def _hs():
    return HeelStrike(60 * DEG, 20 * DEG, 22.5e-3, 10e-3)


@pytest.mark.parametrize("frame", ["platform", "space"])
def test_the_coils_field_follows_the_exponential_of_each_command(frame):
    """From coils off, a command; then another direction: each axis lags from where it was."""
    p = dataclasses.replace(_lag(7.0), field_frame=frame)
    tau = _tau(7.0)
    st = Stepper(p, slope=0.05)
    st.reset()
    assert np.array_equal(st.coil, np.zeros(3))
    cmd1 = (0.3, 40 * DEG, 25 * DEG)
    cmd2 = (0.5, -30 * DEG, 120 * DEG)
    c1 = _coil_cmd(p, *cmd1)
    c2 = _coil_cmd(p, *cmd2)
    t = 0.0
    for t_next in (1e-3, 4e-3, 0.011):  # several calls under the same command carry on
        st.advance(t_next, *cmd1)
        assert st.t == t_next  # nothing ends these calls early (the field is weak)
        t = t_next
        want = c1 * (1.0 - math.exp(-t / tau))
        np.testing.assert_allclose(st.coil, want, rtol=1e-9, atol=1e-9 * np.abs(c1).max())
    c_t = st.coil
    st.advance(t + 0.02, *cmd2)
    want = c2 + (c_t - c2) * math.exp(-0.02 / tau)
    np.testing.assert_allclose(st.coil, want, rtol=1e-9, atol=1e-9 * np.abs(c2).max())


def test_the_field_of_the_samples_is_the_lagging_field():
    """`Trajectory.field` at each sample is S c(t), c from the exponential of its segment."""
    p = _lag(20.0)
    tau = _tau(20.0)
    tr = simulate(p, _hs(), t_end=0.3)
    seg = tr.field_segments
    assert seg.shape[1] == 8 and np.array_equal(seg[0, 5:], np.zeros(3))
    B = tr.field
    checked = 0
    for row in seg:
        t0, t1, P_m, phi_m, psi_m = row[:5]
        cmd = _coil_cmd(p, P_m, phi_m, psi_m)
        inside = (tr.t > t0) & (tr.t < t1)
        for k in np.nonzero(inside)[0]:
            want = cmd + (row[5:] - cmd) * math.exp(-(tr.t[k] - t0) / tau)
            np.testing.assert_allclose(B[k], want, rtol=1e-12, atol=1e-12 * p.k_m)
            checked += 1
        # the carried coil field is the segment's end value
    for a, b in zip(seg[:-1], seg[1:], strict=False):
        cmd = _coil_cmd(p, *a[2:5])
        want = cmd + (a[5:] - cmd) * math.exp(-(a[1] - a[0]) / tau)
        np.testing.assert_allclose(b[5:], want, rtol=1e-12, atol=1e-12 * p.k_m)
    assert checked > 100


def test_ideal_coils_are_the_limit_of_fast_ones():
    """Fast coils delay every pulse by about τ: the impact times converge to the ideal ones
    linearly in τ (the lag's code path, with its steps of τ through each transient)."""
    ideal = simulate(P0, _hs(), t_end=1.0)
    gap = {}
    for fc in (1e5, 1e6, 1e7):
        fast = simulate(_lag(fc), _hs(), t_end=1.0)
        assert len(fast.impacts) == len(ideal.impacts) > 5
        gap[fc] = np.abs(fast.impacts.t - ideal.impacts.t).max()
    assert gap[1e7] < 1e-6
    assert gap[1e5] / gap[1e6] == pytest.approx(10.0, rel=0.05)
    assert gap[1e6] / gap[1e7] == pytest.approx(10.0, rel=0.05)


def test_recording_does_not_change_a_lagging_run():
    """The same run recorded and not: the same end state and about the same steps (a call
    resumed where its buffer filled starts the field's segment again from the coils' field)."""
    p = _lag(200.0)
    a = simulate(p, _hs(), t_end=1.0, record=False)
    b = simulate(p, _hs(), t_end=1.0)
    np.testing.assert_allclose(a.state[-1], b.state[-1], rtol=1e-9, atol=1e-12)
    assert abs(a.stats["steps"] - b.stats["steps"]) <= 0.02 * a.stats["steps"]


def test_ideal_coils_carry_the_command():
    """With f_c = ∞ the coils' field is the last command after every call."""
    st = Stepper(P0)
    st.reset()
    st.advance(5e-3, *(0.4, 60 * DEG, 20 * DEG))
    np.testing.assert_array_equal(st.coil, _coil_cmd(P0, 0.4, 60 * DEG, 20 * DEG))
    st.advance(6e-3, 0.0, 0.0, 0.0)
    np.testing.assert_array_equal(st.coil, np.zeros(3))


@pytest.mark.parametrize("fc", [5.0, 40.0])
def test_the_work_of_a_lagging_field_is_the_energy_gained(fc):
    """Friction and damping off: T + V rises by the field's work, with the lagging field."""
    p = dataclasses.replace(_lag(fc), c_r1=0.0, c_r2=0.0, c_f1=0.0, friction_model="tanh")
    start = [0.0, 0.0, 0.15, 0.0, 0.0, 0.0, 0.0, 0.0]  # on foot A's sole, at rest
    tr = simulate(p, _hs(), t_end=0.02, initial=start, rtol=1e-11, atol=1e-13, hmax=2e-4)
    assert len(tr.impacts) == 0 and tr.status == "ok"
    net, _ = field_work(tr)
    dE = tr.energy[-1] - tr.energy[0]
    assert abs(net) > 0.0
    assert net == pytest.approx(dE, rel=1e-4)
    # and the power is that of the lagging field: the ideal field's differs
    pw = field_power(tr)
    ideal = dataclasses.replace(tr, params=dataclasses.replace(tr.params, coil_cutoff_hz=math.inf))
    assert not np.allclose(pw, field_power(ideal))


def _ds_exit_guard(p, b):
    """The ds exit guards (φ̈ with one foot alone) of the robot at rest under field b."""
    y = np.zeros(core.N_Y)
    w, g, fs = np.empty(core.W_SIZE), np.empty(core.N_GUARDS), np.zeros(3)
    pa = p.to_array()
    core.friction_init(y, core.MODE_DS, pa, 0.0, b, w, fs)
    core.guards(y, core.MODE_DS, pa, 0.0, b, w, g, np.int64(2), fs)
    return g[:2].copy()


def test_a_lagging_field_lifts_a_foot_when_its_torque_reaches_the_threshold():
    """From rest in ds, a vertical field that would lift a foot at once lifts it only when
    the lag has built it up: at rest the exit guard is affine in the field, so it crosses
    zero at t* = τ ln(g_0 − g_T) / (−g_T))... written out below."""
    fc = 5.0
    p = _lag(fc)
    tau = _tau(fc)
    P_m = 1.0
    b_full = np.empty(3)
    core.field_vector(P_m, *ROLL, 0.0, p.to_array(), b_full)
    g_off = _ds_exit_guard(p, np.zeros(3))
    g_on = _ds_exit_guard(p, b_full)
    k = int(np.argmin(g_on))
    assert g_off[k] > 0.0 > g_on[k]  # the full field lifts at once; no field holds
    # g(t) = g_on + (g_off − g_on) e^(−t/τ) = 0
    t_star = tau * math.log((g_off[k] - g_on[k]) / -g_on[k])
    assert 1e-3 < t_star < 0.1
    st = Stepper(p)
    st.reset()
    ev = st.advance(1.0, P_m, *ROLL)
    assert ev == "double_support_exit"
    assert st.t == pytest.approx(t_star, rel=1e-8)
    # ideal coils lift it at once
    st = Stepper(P0)
    st.reset()
    assert st.advance(1.0, P_m, *ROLL) == "double_support_exit" and st.t == 0.0


def test_at_rest_under_a_lagging_field_no_step_is_taken_while_it_holds():
    """Quiescence under lag: at rest, a call that ends before the threshold is crossed takes
    no step; the call that crosses it integrates up to the lift."""
    p = _lag(5.0)
    tau = _tau(5.0)
    b_full = np.empty(3)
    core.field_vector(1.0, *ROLL, 0.0, p.to_array(), b_full)
    g_off, g_on = _ds_exit_guard(p, np.zeros(3)), _ds_exit_guard(p, b_full)
    k = int(np.argmin(g_on))
    t_star = tau * math.log((g_off[k] - g_on[k]) / -g_on[k])
    st = Stepper(p)
    st.reset()
    assert st.advance(0.5 * t_star, 1.0, *ROLL) == "time"
    assert st.stats["steps"] == 0 and st.mode == core.MODE_DS
    assert np.array_equal(st.y, np.zeros(core.N_Y))
    assert st.advance(1.0, 1.0, *ROLL) == "double_support_exit"
    assert st.t == pytest.approx(t_star, rel=1e-8)
    # a field that never reaches the threshold: no step at all, for as long as it is held
    st = Stepper(p)
    st.reset()
    assert st.advance(2.0, 0.3, *ROLL) == "time"
    assert st.stats["steps"] == 0 and st.t == 2.0


def test_the_heel_strike_gait_slows_and_stops_as_the_cut_off_drops():
    """Short pulses through slow coils: the 22.5 ms gait loses speed, and at 5 Hz (the
    prototype's coil) it does not walk; ideal coils walk it."""
    v = {}
    for fc in (math.inf, 50.0, 5.0):
        tr = simulate(_lag(fc), _hs(), t_end=3.0)
        v[fc] = tr.x[-1] / 3.0
    assert v[math.inf] > 0.03
    assert 0.0 < v[50.0] < v[math.inf]
    assert abs(v[5.0]) < 1e-4


def test_environments_carry_the_coils_field_across_steps_and_reset_it():
    """The env's robot keeps its coils' field from step to step (the pulse wave's field
    lags across the half-periods) and starts each episode with the coils off; the batched
    env matches the single one bit for bit under lag, with the camera too."""
    import gymnasium as gym

    from tests.test_vector import _compare

    env = gym.make("BigFoot-Speed-v0", params=_lag(5.0), trigger="period")
    env.reset(seed=0)
    st = env.unwrapped._stepper
    assert np.array_equal(st.coil, np.zeros(3))
    a = env.unwrapped.pulse_to_action(60 * DEG, 20 * DEG, 0.5, 0.1)
    env.step(a)
    c1 = st.coil
    assert np.abs(c1).max() > 0.0
    env.step(a)
    assert not np.array_equal(st.coil, c1)
    env.reset(seed=1)
    assert np.array_equal(env.unwrapped._stepper.coil, np.zeros(3))
    for kw in ({}, {"camera_fps": 30.0}):
        seen, _ = _compare("BigFoot-Speed-v0", n=3, steps=12, params=_lag(20.0), **kw)
        assert seen is not None


def test_return_maps_carry_the_coils_field():
    """With lagging coils the maps' state holds the coils' field at the section: the
    prototype's coils (5 Hz, lab-fixed) drive a stable 100 ms heel-strike gait on the paper's
    feet and contact, which has a fixed point whose coils' part is what the walk's own sections
    converge to, and its multipliers are those of a 10-component map; as the cut-off rises
    they tend to the ideal coils' ones. (The prototype's narrow feet tip over under these
    pulses.)"""
    from bigfoot_gym.actuation import ConstantPulseWave
    from bigfoot_gym.analysis.poincare import PoincareMap, StroboscopicMap, floquet_paper
    from bigfoot_gym.analysis.walk import coil_at_start, heel_strike_floquet, wave_floquet

    proto = BigFootParams.profile("paper", coil_cutoff_hz=5.0, field_frame="space")
    hs = HeelStrike(60 * DEG, 20 * DEG, 0.1, 0.1)
    tr = simulate(proto, hs, t_end=10.0)
    fp = heel_strike_floquet(proto, HeelStrike(60 * DEG, 20 * DEG, 0.1, 0.1), tr, 0.0)
    assert fp is not None and fp.converged and len(fp.xi) == 10 and len(fp.multipliers) == 10
    assert fp.max_multiplier < 1.0
    coil = fp.xi[7:] * proto.k_m
    assert np.abs(coil).max() > 1e-2 * proto.k_m  # the last pulse's field has not died out
    last = tr.impacts.t[np.nonzero(tr.impacts.mode_after == core.MODE_B)[0][-1]]
    np.testing.assert_allclose(coil_at_start(tr, last), coil, rtol=1e-5, atol=1e-9 * proto.k_m)
    pm = PoincareMap(HeelStrike(60 * DEG, 20 * DEG, 0.1, 0.1), proto)
    with pytest.raises(ValueError, match="10 components"):
        pm(fp.xi[:7])
    with pytest.raises(ValueError, match="ideal coils"):
        floquet_paper(pm, fp.xi)
    # the wave's period map: 11 components
    wave = ConstantPulseWave(60 * DEG, 20 * DEG, 0.3, 0.3, 0.06)
    trw = simulate(proto, wave, t_end=10.0)
    fpw = wave_floquet(proto, ConstantPulseWave(60 * DEG, 20 * DEG, 0.3, 0.3, 0.06), trw, 0.0)
    assert fpw is not None and fpw.converged and len(fpw.xi) == 11
    assert StroboscopicMap(wave, proto).dim == 11
    # fast coils: the robot's multipliers tend to the ideal ones, the coils' decay to 0
    tr0 = simulate(P0, _hs(), t_end=5.0)
    ideal = heel_strike_floquet(P0, _hs(), tr0, 0.0)
    fast = heel_strike_floquet(_lag(1e4), _hs(), simulate(_lag(1e4), _hs(), t_end=5.0), 0.0)
    top = np.sort(np.abs(fast.multipliers))[::-1]
    np.testing.assert_allclose(top[:7], np.sort(np.abs(ideal.multipliers))[::-1], atol=1e-3)
    assert np.all(top[7:] < 1e-6)


@pytest.mark.parametrize("frame", ["platform", "space"])
def test_a_lagging_run_is_mirror_symmetric(frame):
    """A ↔ B: the mirrored start under the mirrored commands (φ_m, ψ_m → −φ_m, −ψ_m), with the
    coils' field lagging through both, is the mirror image, on a slope too."""
    from tests.test_physics import MIRROR_MODE, mirror

    p = dataclasses.replace(_lag(10.0), field_frame=frame)
    y0 = np.zeros(core.N_Y)
    y0[core.I_TH1], y0[core.I_TH2], y0[core.I_PHI], y0[core.I_DPHI] = 0.1, -0.05, 0.08, -0.3
    cmds = [(0.02, (0.6, 50 * DEG, 25 * DEG)), (0.05, (0.0, 0.0, 0.0)), (0.08, (0.8, 70 * DEG, 0))]
    ends = []
    for sign, y, mode in ((1.0, y0, core.MODE_A), (-1.0, mirror(y0), core.MODE_B)):
        st = Stepper(p, slope=0.03)
        st.set_state(y, mode)
        for t_stop, (P_m, fm, pm) in cmds:
            while st.t < t_stop:
                ev = st.advance(t_stop, P_m, sign * fm, sign * pm)
                assert ev not in ("fall", "non_finite")
        ends.append((st.y.copy(), st.mode))
    (ya, ma), (yb, mb) = ends
    assert MIRROR_MODE.get(ma, ma) == mb
    np.testing.assert_allclose(mirror(ya), yb, rtol=1e-7, atol=1e-9)
