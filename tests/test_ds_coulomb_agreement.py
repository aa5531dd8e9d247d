"""Exact double-support friction: the compiled core against the reference, event by event.

The core solves double support in its two speeds (the generated `sys_ds`, a one-slot or an
all-slot hold, the rest hexagon, break-away by maximal dissipation); the reference adds stuck
rows to its 7-coordinate KKT system with the five contact rows and decides break-away by
enumerating the friction states. Both stop at every friction event and every entry into and
exit from double support, and must agree on the sequence, the times and the states.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.reference import make_robot
from bigfoot_gym.sim.stepper import Stepper
from tests.test_flight_reference import _drive  # (t, event, mode, y, impulse) per stop

P0 = BigFootParams()
RTOL, ATOL = 1e-10, 1e-12
K = P0.H / (2.0 * P0.L)
TAU_STAR = P0.c_r2 + P0.c_r1 / K
YAW = (0.0, math.pi / 2)
ROLL = (math.pi / 2, 0.0)


def _yaw_torque_per_power():
    """Q_ψ at rest of the field YAW at P_m = 1 (the generated magnetic torque)."""
    b = np.empty(3)
    core.field_vector(1.0, *YAW, 0.0, P0.to_array(), b)
    return core.magnetic_torque(np.zeros(core.N_Y), b)[1]


_QPSI = _yaw_torque_per_power()

#: name: (initial (θ1, θ2, φ, ψ, θ̇1, θ̇2, φ̇, ψ̇), slope, [(P_m, φ_m, ψ_m, duration)])
PROGRAMS = {
    # turning and rolling, field off: the slots stick one after the other, then all
    "spin-stops": ([0.1, -0.05, 0, 0, 3.0, -2.0, 0, 0], 0.0, [(0.0, 0.0, 0.0, 0.4)]),
    # at rest, legs apart: a yaw torque of twice the break-away value, then off (it stops)
    "break-away": (
        [0.1, -0.05, 0, 0, 0, 0, 0, 0],
        0.0,
        [(2.0 * TAU_STAR / _QPSI, *YAW, 0.06), (0.0, 0.0, 0.0, 0.3)],
    ),
    # rolling straight downhill (the yaw slot has no velocity from the start)
    "roll-straight": ([0.05, 0.05, 0, 0.3, 1.5, 1.5, 0, 0], 0.05, [(0.0, 0.0, 0.0, 0.3)]),
    # a field across the shaft that rolls and turns, on a slope
    "drive-on-slope": (
        [0.0, 0.0, 0, 0, 0.0, 0.0, 0, 0],
        0.08,
        [(0.03, 0.2, 2.0, 0.1), (0.0, 0.0, 0.0, 0.2)],
    ),
    # a roll torque that lifts a foot out of double support from rest
    "exit": (None, 0.0, [(0.5, *ROLL, 0.03), (0.0, 0.0, 0.0, 0.05)]),
}


@functools.cache
def _program(name):
    initial, slope, segs = PROGRAMS[name]
    stepper = Stepper(P0, slope=slope, rtol=RTOL, atol=ATOL)
    stepper.mask |= core.STOP_FRICTION | core.STOP_DS | core.STOP_FLIGHT | core.STOP_EDGE
    stepper.reset(initial)
    robot = make_robot(P0, slope, stepper.y.copy(), stepper.mode, rtol=RTOL, atol=ATOL)
    robot.mask = stepper.mask
    return _drive(stepper, segs), _drive(robot, segs)


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_backends_agree_through_double_support_friction(name):
    fast, ref = _program(name)
    assert [(e[1], e[2]) for e in ref] == [(e[1], e[2]) for e in fast]
    n_friction = sum(e[1] == "friction" for e in fast)
    assert n_friction >= (0 if name == "exit" else 1)
    np.testing.assert_allclose([e[0] for e in ref], [e[0] for e in fast], rtol=0, atol=1e-8)
    y_fast = np.array([e[3] for e in fast])
    y_ref = np.array([e[3] for e in ref])
    scale = max(np.abs(y_fast[:, :8]).max(), 1e-3)
    assert np.all(np.abs(y_ref[:, :8] - y_fast[:, :8]) <= 1e-6 * scale)
    pos = max(np.abs(y_fast[:, 8:10]).max(), 1e-6)
    assert np.all(np.abs(y_ref[:, 8:10] - y_fast[:, 8:10]) <= 1e-6 * pos)


def test_the_programs_cover_the_double_support_friction_states():
    """Between them the programs stick each slot, come to rest, break away and exit."""
    seen = set()
    for name in PROGRAMS:
        fast, _ = _program(name)
        for _, ev, mode, y, _ in fast:
            if mode == core.MODE_DS and ev in ("friction", "time"):
                rest = y[core.I_DTH1] == 0.0 and y[core.I_DTH2] == 0.0
                seen.add("rest" if rest else "moving")
                if not rest and y[core.I_DPSI] == 0.0:
                    seen.add("yaw held")
                if not rest and 0.0 in (y[core.I_DTH1], y[core.I_DTH2]):
                    seen.add("pitch held")
            seen.add(ev)
    assert {"rest", "moving", "yaw held", "friction", "double_support_exit"} <= seen, seen


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_a_slot_released_at_its_threshold_does_not_chatter(name):
    """Events are applied past their crossing: a stuck slot that breaks away is not found
    stuck again by the next call's friction state (which the stop at every event forces)."""
    fast, _ = _program(name)
    t = np.array([e[0] for e in fast if e[1] == "friction"])
    assert np.all(np.diff(t) > 1e-9), np.diff(t).min()
