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
    side = np.ones(ap.N_SIDE)
    s, on_end, nxt = ap.start_pulse(heel, pl, side, 1.0, core.MODE_B)
    assert (s, on_end, nxt) == (-1.0, 1.0 + 0.02, 1.0 + 0.02)  # the stance; max(timeout, P_L)
    s, *_ = ap.start_pulse(heel, pl, side, 2.0, core.MODE_DS)
    assert s == 1.0  # double support: the other side than the last pulse
    assert ap.pulse_field(pl, -1.0) == (1.5, -0.5, -0.2 + 0.1)
    period = np.array([0.0, 0.5, 0.06, np.inf])
    side[:] = 1.0
    signs = [ap.start_pulse(period, pl, side, 0.0, core.MODE_A)[0] for _ in range(3)]
    assert signs == [1.0, -1.0, 1.0]  # alternating, whatever the stance
    assert ap.start_pulse(period, pl, side, 1.0, core.MODE_A)[2] == (1.0 + 0.02) + 0.06


def test_the_heel_strike_schedule_times_its_pulses_as_the_environment_step():
    from bigfoot_gym.actuation import HeelStrikePulse
    from bigfoot_gym.actuation import pulse as ap
    from bigfoot_gym.sim import core

    hs = HeelStrikePulse(0.5, 0.2, 1.5, 0.02, psi_d=0.1, fallback=0.3)
    hs.reset()
    rec = np.array([1.0, 0.3, 0.0, np.inf])
    pl = np.array([0.5, 0.2, 1.5, 0.02, 0.1])
    side = np.ones(ap.N_SIDE)
    for t, mode, event in (
        (0.0, core.MODE_DS, None),
        (0.1, core.MODE_B, "impact"),
        (0.4, core.MODE_DS, None),
        (0.7, core.MODE_DS, None),
    ):
        if event:
            hs.notify(event, t, None, mode)
        P, phi, psi, until = hs.command(t, None, mode)
        s, on_end, _ = ap.start_pulse(rec, pl, side, t, mode)
        assert (P, phi, psi, until) == (*ap.pulse_field(pl, s), on_end)
