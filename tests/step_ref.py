"""The env step of the environment docstring, written out on a bare `Stepper.advance`.

One plain re-implementation shared by the tests that check the env's step and the batched
kernel against it (so both compare with the same written-out semantics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bigfoot_gym.actuation import ConstantPulseWave
from bigfoot_gym.envs.base import DEFAULT_ACTION_RANGES
from bigfoot_gym.sim import core
from bigfoot_gym.sim.stepper import TERMINAL_EVENTS

NAMES = ("phi_m", "psi_m", "P_m", "pulse_length")


def action_to_pulse(act) -> dict:
    """The pulse of a normalized action in [-1, 1]^4 (SI), over the default ranges."""
    pulse = {}
    for k, v in zip(NAMES, act.tolist(), strict=True):
        lo, hi = DEFAULT_ACTION_RANGES[k]
        pulse[k] = lo + 0.5 * (min(1.0, max(-1.0, v)) + 1.0) * (hi - lo)
    return pulse


def stance_sign(mode: int) -> float:
    """+1 on leg A (modes A, C), -1 on leg B, 0 in double support."""
    if mode in (core.MODE_A, core.MODE_C):
        return 1.0
    return -1.0 if mode != core.MODE_DS else 0.0


@dataclass
class Train:
    """The pulse train between steps: the side of the next pulse and, for the period trigger,
    the constant pulse wave that the steps continue and when its next pulse is due (s)."""

    next_side: float = 1.0
    wave: ConstantPulseWave | None = None
    due: float = math.nan


def documented_step(st, act, heel, train, timeout=0.5, t_off=0.06, episode_time=10.0):
    """One env step on ``st``: returns (event, switched, side); ``train`` is updated.

    ``heel`` selects the heel-strike trigger (the pulse on the stance side, the step ends at
    the first impact or after ``timeout``), otherwise the fixed period: the step is the next
    half-period of a `ConstantPulseWave` (the pulse, then ``t_off`` off; sides alternate),
    read at every segment start as `simulate` reads it; one wave while the pulse length stays
    the same and each step starts where the last ended, else a new wave from the step's start.
    """
    core.reset_contact_stats(st.solver, st.mode)  # the step's contact statistics start
    pulse = action_to_pulse(act)
    length = pulse["pulse_length"]
    stance = stance_sign(st.mode)
    side = (stance or train.next_side) if heel else train.next_side
    train.next_side = -side
    limit = max(episode_time, st.t + 1e-6)
    field = (pulse["P_m"], side * pulse["phi_m"], side * pulse["psi_m"])
    event, switched = "time", False
    if heel:
        on_end = st.t + length
        end = min(st.t + max(timeout, length), limit)
    else:  # the wave's timing; its half-periods are the signs of φ_m = ±1 rad
        w = train.wave
        if w is None or w.pulse_length != length or st.t != train.due:
            w = train.wave = ConstantPulseWave(1.0, 0.0, length, length, t_off, t0=st.t)
        half = w.command(st.t, None, st.mode)[1]
    while True:
        if heel:
            if not st.t < end - 1e-12:
                break
            on, t_stop = st.t < on_end - 1e-12, end
            if on:
                t_stop = min(on_end, end)
        else:
            _, phi, _, until = w.command(st.t, None, st.mode)
            if phi == -half:  # the next half-period's pulse
                train.due = st.t
                break
            if not st.t < limit - 1e-12:
                break
            on, t_stop = phi != 0.0, min(until, limit)
        ev = st.advance(t_stop, *field) if on else st.advance(t_stop)
        if ev in TERMINAL_EVENTS:
            event = ev
            break
        if ev == "impact":
            switched = True
            if heel:
                event = ev
                break
    return event, switched, side
