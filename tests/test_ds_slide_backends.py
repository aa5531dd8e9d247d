"""Sliding in double support on both backends: the compiled core against the reference.

The core (`bigfoot_gym.sim.ds_slide`) and the reference (`bigfoot_gym.sim.reference`, its own
KKT formulation of both feet's contacts on `solve_ivp`) implement the same rules
(docs/model.md, "Sliding in double support"): the cone of ds with the best split of its
lateral force, the slide on one foot or both, the feet's phases, sticks and exits. Here they go
through the same episodes: the slide across a slope from rest, a yawed robot rolling down a
slope until ds cannot hold, one that slides from rest while it rolls, and a pulse on flat
ground that slides the robot on both feet and on one and sticks it back into ds.

The core runs at its defaults (rtol 1e-6, atol 1e-8) unless said otherwise, the reference at
its own (rtol 1e-10, atol 1e-12).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import make_robot
from bigfoot_gym.sim.stepper import Stepper
from tests.test_slip_backends import TERMINAL, _group_scales, _visits

TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def _at_rest(psi):
    y0 = np.zeros(10)
    y0[core.I_PSI] = psi
    return y0


def _agree(fast, ref, t_bound, y_bound):
    """Same events, contact states visited and end state; event times and the states each
    event leaves within the bounds (s; of the group scales)."""
    assert fast.status == ref.status == "ok"
    assert [e[1] for e in fast.events] == [e[1] for e in ref.events]
    assert _visits(fast.mode) == _visits(ref.mode)
    t_fast = np.array([e[0] for e in fast.events])
    t_ref = np.array([e[0] for e in ref.events])
    np.testing.assert_allclose(t_ref, t_fast, rtol=0.0, atol=t_bound)
    Yf, Yr = fast.internal_states(), ref.internal_states()
    scale = _group_scales(Yf)
    for tf, tr in zip(t_fast, t_ref, strict=True):
        kf = np.flatnonzero(fast.t == tf)[-1]
        kr = np.flatnonzero(ref.t == tr)[-1]
        assert fast.mode[kf] == ref.mode[kr]
        assert np.all(np.abs(Yr[kr] - Yf[kf]) <= y_bound * scale)
    assert fast.mode[-1] == ref.mode[-1]
    err = np.abs(Yr[-1] - Yf[-1]) / scale
    assert err.max() <= y_bound, err.max()
    return np.abs(t_ref - t_fast).max() if len(t_fast) else 0.0, err.max()


@pytest.mark.parametrize("tight", [False, True], ids=["core-default", "core-tight"])
def test_backends_agree_on_the_slide_across_a_slope(tight):
    """Across 0.15 rad on μ = 0.5 tan β both slide at t = 0 and are in the same state 20 ms on."""
    p = BigFootParams(mu=0.5 * math.tan(0.15))
    kw = dict(t_end=0.02, slope=0.15, initial=_at_rest(0.5 * math.pi))
    fast = simulate(p, None, **kw, **(TIGHT if tight else {}))
    ref = simulate(p, None, **kw, backend="scipy")
    assert [e[1] for e in fast.events] == ["slide"]
    # measured: the slide at t = 0 on both, the end state to 1.4e-15 of its scales
    _agree(fast, ref, 1e-12, 1e-12)


@pytest.mark.parametrize("tight", [False, True], ids=["core-default", "core-tight"])
def test_backends_agree_when_ds_rolling_down_a_slope_cannot_hold(tight):
    """Headed down 0.3 rad on μ = 0.2 the robot rolls in ds until its cone fails (17.4 ms),
    then slides on both feet: the same slide time and states on both."""
    p = BigFootParams(mu=0.2)
    kw = dict(t_end=0.025, slope=0.3, initial=_at_rest(0.0))
    fast = simulate(p, None, **kw, **(TIGHT if tight else {}))
    ref = simulate(p, None, **kw, backend="scipy")
    assert fast.events[0][1] == "slide" and fast.events[0][0] == pytest.approx(0.0174, abs=2e-4)
    # measured (tight): the slide's time to 3.6e-11 s (3.9e-13 s), the state it leaves to
    # 5.8e-9 (1.3e-11) and the end state to 9.0e-8 (2.1e-11) of the group scales
    _agree(fast, ref, 1e-12 if tight else 2e-10, 1e-10 if tight else 5e-7)


@pytest.mark.parametrize("tight", [False, True], ids=["core-default", "core-tight"])
def test_backends_agree_on_a_yawed_slide_from_rest(tight):
    """Yawed (ψ = 1.2) on 0.3 rad, μ = 0.2: both feet slide from rest while the legs roll."""
    p = BigFootParams(mu=0.2)
    kw = dict(t_end=0.02, slope=0.3, initial=_at_rest(1.2))
    fast = simulate(p, None, **kw, **(TIGHT if tight else {}))
    ref = simulate(p, None, **kw, backend="scipy")
    assert core.MODE_DSS in _visits(fast.mode)
    assert [e[1] for e in fast.events] == ["slide"]
    # measured: the end state to 3.1e-7 (tight: 5.5e-8) of the group scales; the tight run
    # gains little: both solve the pair of slow directions to about 1e-9 of the accelerations
    _agree(fast, ref, 1e-12, 1e-6 if tight else 2e-6)


#: the pulse of tests/test_ds_slide.py: on flat ground it slides the robot at rest in ds on
#: both feet (spinning it), then on one, and sticks it back into ds
FIELD = (2.0, 0.0, 0.7)


@pytest.mark.parametrize("tight", [False, True], ids=["core-default", "core-tight"])
def test_backends_agree_on_a_pulse_that_slides_and_sticks(tight):
    p = BigFootParams(mu=0.3)
    y0 = np.zeros(core.N_Y)
    st = Stepper(p, 0.0, **(TIGHT if tight else {}))
    st.mask |= core.STOP_FLIGHT | core.STOP_FRICTION
    st.set_state(y0, core.MODE_DS)
    robot = make_robot(p, 0.0, y0, core.MODE_DS)
    robot.mask |= core.STOP_FLIGHT | core.STOP_FRICTION
    out = []
    for adv, obj in ((st.advance, st), (robot.advance, robot)):
        evs = []
        while obj.t < 0.01:
            ev = adv(0.01, *FIELD)
            assert ev not in TERMINAL
            if ev != "time":
                evs.append((obj.t, ev, obj.mode))
        out.append(evs)
    fast, ref = out
    assert [e[1:] for e in fast] == [e[1:] for e in ref]
    # from rest both feet slide slow (it spins), turn fast together at 0.35 ms and slow
    # together at 6.16 ms, and stop together at 6.30 ms: the impact onto ds
    assert [e[1] for e in fast] == ["slide", "friction", "friction", "stick"]
    dt = np.abs(np.array([e[0] for e in fast]) - np.array([e[0] for e in ref])).max()
    assert dt <= (1e-10 if tight else 1e-7)
    assert st.mode == robot.mode == core.MODE_DS
    # it spins in place: X, Y stay at roundoff, compared in micrometres
    scale = np.maximum(_group_scales(st.y), 1e-6)
    err = np.abs(robot.y - st.y) / scale
    assert err.max() <= (1e-11 if tight else 5e-8)  # measured 4e-13 and 1.9e-8
