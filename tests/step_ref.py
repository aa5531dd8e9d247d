"""The env step of the environment docstring, written out on a bare `Stepper.advance`.

One plain re-implementation shared by the tests that check the env's step and the batched
kernel against it (so both compare with the same written-out semantics).
"""

from __future__ import annotations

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


def documented_step(st, act, heel, next_side, timeout=0.5, t_off=0.06, episode_time=10.0):
    """One env step on ``st``: returns (event, switched, side, the next side).

    ``heel`` selects the heel-strike trigger (the pulse on the stance side, the step ends at
    the first impact or after ``timeout``), otherwise the fixed period (sides alternate, the
    step lasts the pulse plus ``t_off``).
    """
    pulse = action_to_pulse(act)
    stance = stance_sign(st.mode)
    side = (stance or next_side) if heel else next_side
    on_end = st.t + pulse["pulse_length"]
    end = st.t + max(timeout, pulse["pulse_length"]) if heel else on_end + t_off
    end = min(end, max(episode_time, st.t + 1e-6))
    event, switched = "time", False
    while st.t < end - 1e-12:
        if st.t < on_end - 1e-12:
            ev = st.advance(
                min(on_end, end), pulse["P_m"], side * pulse["phi_m"], side * pulse["psi_m"]
            )
        else:
            ev = st.advance(end)
        if ev in TERMINAL_EVENTS:
            event = ev
            break
        if ev == "impact":
            switched = True
            if heel:
                event = ev
                break
    return event, switched, side, -side
