"""The paper's actuation schemes and the coil mapping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation import (
    ConstantPulseWave,
    HeelStrike,
    coil_voltages,
    field_from_coils,
    pulse_height,
)

DEG = math.pi / 180


def test_pulse_height_is_area_over_length():
    assert pulse_height(22.5e-3, 10e-3) == pytest.approx(10 / 22.5)
    for bad in ((0.0, 1e-3), (-1e-3, 1e-3), (1e-3, 0.0), (math.nan, 1e-3)):
        with pytest.raises(ValueError):
            pulse_height(*bad)


def test_constant_pulse_wave_timing_matches_the_paper():
    """t1 = P_L, t2 = P_L + t_off, t3 = 2 P_L + t_off, t4 = 2 P_L + 2 t_off; mirrored halves."""
    PL, toff = 22.5e-3, 60e-3
    w = ConstantPulseWave(60 * DEG, 20 * DEG, PL, 10e-3, toff, psi_d=5 * DEG)
    t1, t2, t3, t4 = PL, PL + toff, 2 * PL + toff, 2 * PL + 2 * toff
    assert w.period == pytest.approx(t4)
    Pm = 10 / 22.5
    for k in range(3):
        base = k * t4
        assert w.command(base + 0.1 * t1, None, 0) == pytest.approx(
            (Pm, 60 * DEG, 25 * DEG, base + t1)
        )
        assert w.command(base + 0.5 * (t1 + t2), None, 0)[:3] == (0.0, 0.0, 0.0)
        assert w.command(base + 0.5 * (t1 + t2), None, 0)[3] == pytest.approx(base + t2)
        assert w.command(base + 0.5 * (t2 + t3), None, 0) == pytest.approx(
            (Pm, -60 * DEG, -15 * DEG, base + t3)
        )
        assert w.command(base + 0.5 * (t3 + t4), None, 0)[3] == pytest.approx(base + t4)
    assert w.phase(t4 * 2.25) == pytest.approx(0.25)


def test_constant_pulse_wave_duty_integral():
    """Integrated over many periods, the field is on for 2 P_L per period."""
    w = ConstantPulseWave(60 * DEG, 20 * DEG, 5e-3, 10e-3, 60e-3)
    t, on = 0.0, 0.0
    while t < 10 * w.period - 1e-12:
        Pm, _, _, nxt = w.command(t, None, 0)
        nxt = min(nxt, 10 * w.period)
        on += (nxt - t) * (Pm > 0)
        t = nxt
    assert on == pytest.approx(10 * 2 * 5e-3)


def test_heel_strike_scheme_parameters_and_steering():
    hs = HeelStrike(60 * DEG, 20 * DEG, 22.5e-3, 10e-3, psi_d=90 * DEG)
    assert hs.P_m == pytest.approx(10 / 22.5)
    hs.reset()
    Pm, fm, pm, t_off = hs.command(0.0, None, 0)  # first pulse, standing on A
    assert (Pm, fm, pm, t_off) == pytest.approx((10 / 22.5, 60 * DEG, 110 * DEG, 22.5e-3))
    hs.notify("impact", 0.1, None, 1)  # now on B: mirrored, steering kept
    assert hs.command(0.1, None, 1)[1:3] == pytest.approx((-60 * DEG, 70 * DEG))


def test_steering_turns_the_walk():
    """ψ_d = 90° makes the heel-strike gait head along +y instead of +x."""
    straight = simulate(BigFootParams(), HeelStrike(60 * DEG, 20 * DEG, 22.5e-3, 10e-3), t_end=3.0)
    turned = simulate(
        BigFootParams(), HeelStrike(60 * DEG, 20 * DEG, 22.5e-3, 10e-3, psi_d=90 * DEG), t_end=3.0
    )
    assert straight.x[-1] > 3 * abs(straight.y[-1])
    assert turned.y[-1] > 3 * abs(turned.x[-1])


def test_coil_mapping_round_trip():
    rng = np.random.default_rng(0)
    k = (1.3, 0.7, 2.1)
    for _ in range(50):
        P = rng.uniform(0.01, 5.0)
        fm = rng.uniform(-89, 89) * DEG
        pm = rng.uniform(-179, 179) * DEG
        volts = coil_voltages(P, fm, pm, k)
        assert field_from_coils(*volts, k=k) == pytest.approx((P, fm, pm), rel=1e-12, abs=1e-12)
    assert coil_voltages(2.0, 0.0, 0.0) == pytest.approx((2.0, 0.0, 0.0))
    assert coil_voltages(2.0, 90 * DEG, 0.0) == pytest.approx((0.0, 0.0, 2.0))
    with pytest.raises(ValueError, match="k_y"):
        coil_voltages(1.0, 0.1, 0.1, (1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="P_x"):
        field_from_coils(math.nan, 0.0, 0.0)


# ----------------------------------------------------------------------------- the shared pulse
def test_start_pulse_times_and_sides_a_pulse_for_both_timings():
    from bigfoot_gym.actuation import pulse as ap
    from bigfoot_gym.sim import core

    pl = np.zeros(ap.N_PULSE)
    pl[ap.PL_PHI_M], pl[ap.PL_PSI_M], pl[ap.PL_P_M], pl[ap.PL_LENGTH] = 0.5, 0.2, 1.5, 0.02
    pl[ap.PL_PSI_D] = 0.1
    heel = np.array([1.0, 0.01, 0.06, np.inf])  # timeout shorter than the pulse
    train = np.zeros(ap.N_TRAIN)
    train[ap.TRAIN_SIDE] = 1.0
    s, on_end, nxt = ap.start_pulse(heel, pl, train, 1.0, core.MODE_B)
    assert (s, on_end, nxt) == (-1.0, 1.0 + 0.02, 1.0 + 0.02)  # the stance; max(timeout, P_L)
    s, *_ = ap.start_pulse(heel, pl, train, 2.0, core.MODE_DS)
    assert s == 1.0  # double support: the other side than the last pulse
    assert ap.pulse_field(pl, -1.0) == (1.5, -0.5, -0.2 + 0.1)
    period = np.array([0.0, 0.5, 0.06, np.inf])
    train[:] = 0.0
    train[ap.TRAIN_SIDE] = 1.0
    signs = [ap.start_pulse(period, pl, train, 0.0, core.MODE_A)[0] for _ in range(3)]
    assert signs == [1.0, -1.0, 1.0]  # alternating, whatever the stance
    assert ap.start_pulse(period, pl, train, 1.0, core.MODE_A)[1:] == (1.0 + 0.02, 1.0 + 0.08)


def test_the_constant_pulse_wave_schedule_reads_the_compiled_wave():
    """`ConstantPulseWave.command` is `wave_at` and `pulse_field` on its record, bit for bit,
    at sampled times, at its edges and along the edges it returns (as `simulate` walks it)."""
    from bigfoot_gym.actuation import pulse as ap

    cases = ((0.0, 0.0, 22.5e-3, 60e-3), (0.0123, 0.3, 5e-3, 50e-3), (-1.5, 0.0, 40e-3, 0.0))
    for t0, psi_d, L, toff in cases:
        w = ConstantPulseWave(60 * DEG, 20 * DEG, L, 8e-3, toff, psi_d=psi_d, t0=t0)
        wave = np.array([t0, L, toff, 1.0])  # WV_T0, WV_LENGTH, WV_T_OFF, WV_SIDE
        pl = np.array([60 * DEG, 20 * DEG, 8e-3 / L, L, psi_d])  # PL_*
        assert w.period == ap.wave_period(wave) == 2.0 * (L + toff)
        T = w.period
        times = list(np.linspace(-0.5, 2.0, 401))
        times += [t0 + k * T + d for k in range(-2, 20) for d in (0.0, L, L + toff, 2 * L + toff)]
        t = t0
        for _ in range(100):
            times.append(t)
            t = w.command(t, None, 0)[3]
        for t in times:
            s, on, until, _ = ap.wave_at(wave, t)
            want = (*ap.pulse_field(pl, s), until) if on else (0.0, 0.0, 0.0, until)
            assert w.command(t, None, 0) == want
            assert until > t
        assert w.command(t0 + 3 * T, None, 0)[3] == t0 + 3 * T + L  # a period starts on t0 + k T


def test_the_period_timing_continues_the_wave_of_the_schedule():
    """`start_pulse` with period timing: pulses of one length, each started where the last
    half-period ended, are the half-periods of `ConstantPulseWave` from the first one's start
    (the same edges, bit for bit); another length or another start time begins a new wave."""
    from bigfoot_gym.actuation import pulse as ap
    from bigfoot_gym.sim import core

    L, toff = 22.5e-3, 60e-3
    w = ConstantPulseWave(60 * DEG, 20 * DEG, L, 10e-3, toff)
    scheme = np.array([0.0, 0.5, toff, np.inf])
    pl = np.array([60 * DEG, 20 * DEG, 10e-3 / L, L, 0.0])
    train = np.zeros(ap.N_TRAIN)
    train[ap.TRAIN_SIDE] = 1.0
    t = 0.0
    for k in range(300):  # 25 s: edges summed pulse by pulse would have drifted off the wave's
        s, on_end, nxt = ap.start_pulse(scheme, pl, train, t, core.MODE_A)
        assert w.command(t, None, 0) == (*ap.pulse_field(pl, s), on_end)
        assert s == (1.0 if k % 2 == 0 else -1.0)
        t = w.command(on_end, None, 0)[3]  # where the half-period ends, read as simulate reads
        assert t == pytest.approx(nxt, abs=1e-14)
        train[ap.TRAIN_DUE] = t  # as `pulse_step` leaves it
    wave = train[ap.TRAIN_WAVE : ap.TRAIN_WAVE + ap.N_WAVE]
    assert wave.tolist() == [0.0, L, toff, 1.0]  # one wave
    # a step that does not start when the next pulse is due begins a new wave, on the side due
    s, on_end, nxt = ap.start_pulse(scheme, pl, train, t + 1e-3, core.MODE_A)
    assert (s, on_end, nxt) == (1.0, (t + 1e-3) + L, (t + 1e-3) + (L + toff))
    assert wave.tolist() == [t + 1e-3, L, toff, 1.0]
    # so does another pulse length
    pl[ap.PL_LENGTH] = 5e-3
    s, on_end, nxt = ap.start_pulse(scheme, pl, train, nxt, core.MODE_A)
    assert s == -1.0 and wave[ap.WV_SIDE] == -1.0 and wave[ap.WV_LENGTH] == 5e-3


def test_the_heel_strike_schedule_times_its_pulses_as_the_environment_step():
    from bigfoot_gym.actuation import HeelStrikePulse
    from bigfoot_gym.actuation import pulse as ap
    from bigfoot_gym.sim import core

    hs = HeelStrikePulse(0.5, 0.2, 1.5, 0.02, psi_d=0.1, fallback=0.3)
    hs.reset()
    rec = np.array([1.0, 0.3, 0.0, np.inf])
    pl = np.array([0.5, 0.2, 1.5, 0.02, 0.1])
    train = np.zeros(ap.N_TRAIN)
    train[ap.TRAIN_SIDE] = 1.0
    for t, mode, event in (
        (0.0, core.MODE_DS, None),
        (0.1, core.MODE_B, "impact"),
        (0.4, core.MODE_DS, None),
        (0.7, core.MODE_DS, None),
    ):
        if event:
            hs.notify(event, t, None, mode)
        P, phi, psi, until = hs.command(t, None, mode)
        s, on_end, _ = ap.start_pulse(rec, pl, train, t, mode)
        assert (P, phi, psi, until) == (*ap.pulse_field(pl, s), on_end)
