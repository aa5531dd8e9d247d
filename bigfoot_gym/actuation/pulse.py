"""The paper's two schemes as one compiled pulse: the step that the environments take.

A pulse is (φ_m, ψ_m, P_m, P_L, ψ_d) in SI units (`PL_*`), relative to the side it is applied
on: standing on leg A the field is (P_m, +φ_m, +ψ_m + ψ_d), on leg B (P_m, −φ_m, −ψ_m + ψ_d).
The scheme record (`SC_*`) says how the pulses are timed:

- heel strike (`SC_HEEL` = 1, the paper's scheme I): the pulse starts at the step's start
  (a stance switch) on the stance side; the step ends at the next stance switch, or
  ``max(SC_TIMEOUT, P_L)`` after the pulse began if none comes (in double support, where
  there is no stance to read, the side alternates);
- period (`SC_HEEL` = 0, the constant pulse wave, scheme II): the pulse, then `SC_T_OFF`
  seconds off, on alternating sides, open loop.

`SC_T_END` clamps every step to an absolute end time (inf for none). `start_pulse` and
`pulse_field` are the timing and the mirroring of a pulse, once: `pulse_step` (one robot's
environment step) and the heel-strike schedule of `bigfoot_gym.simulate`
(`bigfoot_gym.actuation.schedules.HeelStrikePulse`) both run them. The integrator is called
at its address (`bigfoot_gym.sim.calls`).
"""

from __future__ import annotations

import math

from numba import njit

from bigfoot_gym.sim.calls import advance_at
from bigfoot_gym.sim.layout import (
    EV_BUFFER,
    EV_IMPACT,
    EV_TIME,
    I_PSI,
    I_X,
    I_Y,
    TERMINAL_EVENTS,
    stance_of,
)

#: ``scheme``: heel strike (1) or period (0), step timeout (s), off time (s), end time (s).
SC_HEEL, SC_TIMEOUT, SC_T_OFF, SC_T_END = range(4)
N_SCHEME = 4
#: ``pulse``: field elevation, azimuth (rad), height (-), length (s), steering angle (rad).
PL_PHI_M, PL_PSI_M, PL_P_M, PL_LENGTH, PL_PSI_D = range(5)
N_PULSE = 5
#: ``side``: the side (±1) of the next pulse (alternation; heel strike reads the stance).
SIDE_NEXT = 0
N_SIDE = 1
#: ``out``: the event that ended the step (EV_TIME, EV_IMPACT or a terminal one), whether a
#: stance switch happened, the step duration and displacement (s, m), the position, heading
#: and time at its end (m, rad, s; +x forward), the field applied (P_m, signed φ_m and ψ_m in
#: rad, P_L in s, ψ_d in rad), then entries kept across a resumed step.
(
    PO_EVENT,
    PO_SWITCHED,
    PO_DT,
    PO_DX,
    PO_DY,
    PO_X,
    PO_Y,
    PO_HEADING,
    PO_T,
    PO_P_M,
    PO_PHI_M,
    PO_PSI_M,
    PO_PULSE_LENGTH,
    PO_PSI_D,
    _T0,
    _X0,
    _Y0,
    _T_ON_END,
    _T_END,
    _STAGE,
    _SEG_ON,
    _OFF,  # three zeros: the field of the off segment
    _OFF1,
    _OFF2,
) = range(24)
N_PULSE_OUT = 24
#: `pulse_step` status: the step is complete, or records wait to be taken (call again with
#: ``resume=True``).
STEP_DONE, STEP_RECORDS = 0, 1
_RUN, _AGAIN, _DONE = 0.0, 1.0, 2.0  # stage of the integration loop kept in out[_STAGE]


@njit(cache=True)
def start_pulse(scheme, pulse, side, t, mode):
    """Begin a pulse at t: (its sign, the end of its on segment, the time the next is due).

    The sign is the stance with heel strike (+1 on A, −1 on B) and the alternation otherwise
    (and in double support, where there is no stance to read); ``side`` keeps the alternation.
    The next pulse is due ``max(SC_TIMEOUT, P_L)`` after this one began with heel strike (when
    no stance switch has started it before), ``SC_T_OFF`` after its end with period timing.
    """
    s = side[SIDE_NEXT]
    heel = scheme[SC_HEEL] != 0.0
    if heel:
        st = stance_of(mode)
        if st != 0.0:
            s = st
    side[SIDE_NEXT] = -s
    length = pulse[PL_LENGTH]
    t_on_end = t + length
    if heel:
        t_next = t + max(scheme[SC_TIMEOUT], length)
    else:
        t_next = t_on_end + scheme[SC_T_OFF]
    return s, t_on_end, t_next


@njit(cache=True)
def pulse_field(pulse, s):
    """(P_m, φ_m, ψ_m) of the pulse on side s: the angles mirrored by s, ψ steered by ψ_d."""
    return pulse[PL_P_M], s * pulse[PL_PHI_M], s * pulse[PL_PSI_M] + pulse[PL_PSI_D]


@njit(cache=True)
def position(y, t, out):
    """Position (m, +x forward), heading (rad) and time (s) of the state y into ``out``."""
    out[PO_X] = -y[I_X]
    out[PO_Y] = -y[I_Y]
    out[PO_HEADING] = y[I_PSI]
    out[PO_T] = t


@njit(cache=True)
def pulse_step(
    adv,
    y,
    mode,
    t,
    solver,
    y_pre,
    p,
    beta,
    opts,
    mask,
    scheme,
    pulse,
    side,
    out,
    rec_t,
    rec_y,
    rec_m,
    resume,
):
    """One pulse of one robot and the integration to the end of its step.

    Args:
        adv: `bigfoot_gym.sim.calls.advance_address()`.
        y: state (10,), updated in place.
        mode: contact state at t.
        t: time (s).
        solver: carried solver state (see `advance`).
        y_pre: (10,) pre-impact state of the last stance switch.
        p: parameter array.
        beta: slope (rad).
        opts: solver options (`make_opts`).
        mask: `STOP_*` bits; impacts and double-support switches must be among them.
        scheme: (N_SCHEME,) the timing (`SC_*`).
        pulse: (N_PULSE,) the pulse (`PL_*`), relative to its side.
        side: (N_SIDE,) the alternation state, updated.
        out: (≥ N_PULSE_OUT,) the step's results (`PO_*`).
        rec_t: recording buffer of times (zero length: record nothing), as `advance`.
        rec_y: recording buffer of states.
        rec_m: recording buffer of contact states.
        resume: False to start a step; True to continue one that returned STEP_RECORDS.

    Returns:
        (status, mode, t, nrec): STEP_DONE when the step is complete, STEP_RECORDS when the
        buffers hold ``nrec`` records to take first (then call again with ``resume=True``;
        this happens after every integrator call that recorded).
    """
    advance = advance_at(adv)
    heel = scheme[SC_HEEL] != 0.0
    if not resume:
        s, t_on_end, t_end = start_pulse(scheme, pulse, side, t, mode)
        out[PO_P_M], out[PO_PHI_M], out[PO_PSI_M] = pulse_field(pulse, s)
        out[PO_PULSE_LENGTH] = pulse[PL_LENGTH]
        out[PO_PSI_D] = pulse[PL_PSI_D]
        out[_T0] = t
        out[_X0] = -y[I_X]
        out[_Y0] = -y[I_Y]
        # the step ends when the next pulse is due, at a stance switch (heel strike), and at
        # the end time
        out[_T_ON_END] = t_on_end
        ep = scheme[SC_T_END]
        if ep < math.inf:
            t_end = min(t_end, max(ep, t + 1e-6))
        out[_T_END] = t_end
        out[PO_EVENT] = EV_TIME
        out[PO_SWITCHED] = 0.0
        out[_STAGE] = _RUN
    t_on_end = out[_T_ON_END]
    t_end = out[_T_END]
    field = out[PO_P_M : PO_PSI_M + 1]  # (P_m, φ_m, ψ_m) of the pulse
    off = out[_OFF : _OFF2 + 1]
    off[:] = 0.0
    stage = out[_STAGE]
    while stage != _DONE:
        if stage == _RUN:
            if not t < t_end - 1e-12:
                break
            out[_SEG_ON] = 1.0 if t < t_on_end - 1e-12 else 0.0
        if out[_SEG_ON] != 0.0:
            t_stop = min(t_on_end, t_end)
            f = field
        else:
            t_stop = t_end
            f = off
        ev, mode, t, n = advance(
            y, mode, t, t_stop, f, beta, p, opts, solver, y_pre, rec_t, rec_y, rec_m, 0, mask
        )
        stage = _RUN
        if ev == EV_BUFFER:
            stage = _AGAIN  # the same segment again
        elif ev in TERMINAL_EVENTS:
            out[PO_EVENT] = ev
            stage = _DONE
        elif ev == EV_IMPACT:
            out[PO_SWITCHED] = 1.0
            if heel:
                out[PO_EVENT] = ev
                stage = _DONE
        if n > 0:
            out[_STAGE] = stage
            return STEP_RECORDS, mode, t, n
    position(y, t, out)
    out[PO_DT] = t - out[_T0]
    out[PO_DX] = out[PO_X] - out[_X0]
    out[PO_DY] = out[PO_Y] - out[_Y0]
    return STEP_DONE, mode, t, 0
