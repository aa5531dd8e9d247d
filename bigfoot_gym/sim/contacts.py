"""What a run reports of its contacts: impulses, normal forces, friction ratios, states.

Kept in the carried solver state of `bigfoot_gym.sim.hybrid.advance` (`S_IMPULSE`,
`S_SWITCHES`, `S_IMPULSE_MAX`, `S_N_MIN`, `S_RATIO_MAX`, `S_MODES` of
`bigfoot_gym.sim.layout`); the caller restarts the statistics with `reset_contact_stats`
(the environments at every step). The hooks only read what the step has computed anyway: the
impulse that the impact map leaves in W_IMPULSE and the ground force that the guards leave in
W_FORCE.
"""

from __future__ import annotations

import math

from numba import njit

from bigfoot_gym.sim.layout import (
    MODE_DS,
    MODE_DSS,
    MODE_FLIGHT,
    S_AIRTIME,
    S_IMPULSE,
    S_IMPULSE_MAX,
    S_MODES,
    S_N_MIN,
    S_RATIO_MAX,
    S_SWITCHES,
    W_FORCE,
    W_IMPULSE,
)

_FORCE = W_FORCE[0]
_IMPULSE = W_IMPULSE[0]


@njit(cache=True)
def reset_contact_stats(state, mode):
    """Restart the contact statistics of a carried solver state (only ``mode`` visited).

    The time in flight restarts too.
    """
    state[S_SWITCHES] = 0.0
    state[S_IMPULSE_MAX] = -math.inf
    state[S_N_MIN] = math.inf
    state[S_RATIO_MAX] = -math.inf
    state[S_MODES] = float(1 << mode)
    state[S_AIRTIME] = 0.0


@njit(cache=True)
def note_impulse(w, state):
    """A stance switch: keep its impulse (N·s, left in W_IMPULSE by the impact map), count it.

    The largest normal impulse since `reset_contact_stats` is kept too.
    """
    for k in range(3):
        state[S_IMPULSE + k] = w[_IMPULSE + k]
    state[S_SWITCHES] += 1.0
    if w[_IMPULSE + 2] > state[S_IMPULSE_MAX]:
        state[S_IMPULSE_MAX] = w[_IMPULSE + 2]


@njit(cache=True)
def friction_ratio(w, mode):
    """|F_t| / N of the ground force in W_FORCE (single support, sliding; else or N <= 0: nan).

    Valid right after `guards` with need_force 2 at the state in question.
    """
    N = w[_FORCE + 2]
    if mode == MODE_DS or mode == MODE_FLIGHT or mode == MODE_DSS or not N > 0.0:
        return math.nan
    return math.sqrt(w[_FORCE] * w[_FORCE] + w[_FORCE + 1] * w[_FORCE + 1]) / N


@njit(cache=True)
def note_mode(state, mode):
    """Mark the contact state ``mode`` visited."""
    state[S_MODES] = float(int(state[S_MODES]) | (1 << mode))


@njit(cache=True)
def note_step(state, mode, N, ratio):
    """An accepted step ended in ``mode`` with normal force N (N) and |F_t| / N = ``ratio``.

    N and the ratio count in single support and sliding only (in double support N is not
    computed, in flight there is none; on both feet, sliding, it is two).
    """
    note_mode(state, mode)
    if mode != MODE_DS and mode != MODE_FLIGHT and mode != MODE_DSS:
        if N < state[S_N_MIN]:
            state[S_N_MIN] = N
        if ratio > state[S_RATIO_MAX]:
            state[S_RATIO_MAX] = ratio
