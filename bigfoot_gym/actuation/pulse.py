"""The paper's two schemes as one compiled pulse: the step that the environments take.

A pulse is (φ_m, ψ_m, P_m, P_L, ψ_d) in SI units (`PL_*`), relative to the side it is applied
on: standing on leg A the field is (P_m, +φ_m, +ψ_m + ψ_d), on leg B (P_m, −φ_m, −ψ_m + ψ_d).
The scheme record (`SC_*`) says how the pulses are timed:

- heel strike (`SC_HEEL` = 1, the paper's scheme I): the pulse starts at the step's start
  (a stance switch) on the stance side; the step ends at the next stance switch, or
  ``max(SC_TIMEOUT, P_L)`` after the pulse began if none comes (in double support, where
  there is no stance to read, the side alternates);
- period (`SC_HEEL` = 0, scheme II): the step is the next half-period of a constant pulse
  wave (`WV_*`, below): the pulse, then `SC_T_OFF` seconds off, on alternating sides, open
  loop. Consecutive steps continue one wave while the pulse length is unchanged and each
  starts where the last ended; otherwise the step starts a new wave at its start. The wave
  is read again at every segment start (after every event), as `bigfoot_gym.simulate`
  reads a schedule.

The constant pulse wave is data (`WV_*`): the time t0 of its first rising edge, P_L, t_off and
the side s0 of its first pulse. With t1 = P_L, t2 = P_L + t_off, t3 = t2 + P_L,
t4 = 2 (P_L + t_off) and τ = mod(t − t0, t4), the pulse is on side s0 for 0 ≤ τ < t1, off
until t2, on side −s0 until t3 and off until t4. Each edge is an offset from the start of its
period, t0 + k t4, not a sum of the pulses before it, so the periods of a wave start on
t0 + k t4 (the section of the stroboscopic map). `wave_at` reads it; the schedule of
`bigfoot_gym.simulate` and of the stroboscopic map
(`bigfoot_gym.actuation.schemes.ConstantPulseWave`) and the period timing of `start_pulse`
and `pulse_step` both run it, so that a constant action of the period trigger replays the
schedule from t0 = 0 bit for bit.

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
#: ``wave``: the constant pulse wave (see the module docstring): the time of its first rising
#: edge t0 (s), the pulse length P_L (s), the off time t_off (s), the side (±1) of its first
#: pulse.
WV_T0, WV_LENGTH, WV_T_OFF, WV_SIDE = range(4)
N_WAVE = 4
#: ``train``: the pulse train between pulses: the side (±1) of the next pulse (alternation;
#: heel strike reads the stance), the time the wave's next pulse is due (s; where the last
#: half-period ended), then the wave that the period timing continues (`WV_*`; a pulse length
#: of 0: none yet).
TRAIN_SIDE, TRAIN_DUE, TRAIN_WAVE = range(3)
N_TRAIN = TRAIN_WAVE + N_WAVE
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
    _SIDE,
    _T_ON_END,
    _T_END,
    _T_STOP,
    _STAGE,
    _SEG_ON,
    _OFF,  # three zeros: the field of the off segment
    _OFF1,
    _OFF2,
) = range(26)
N_PULSE_OUT = 26
#: `pulse_step` status: the step is complete, or records wait to be taken (call again with
#: ``resume=True``).
STEP_DONE, STEP_RECORDS = 0, 1
_RUN, _AGAIN, _DONE = 0.0, 1.0, 2.0  # stage of the integration loop kept in out[_STAGE]


@njit(cache=True)
def wave_period(wave):
    """t4 = 2 (P_L + t_off) (s): the period of a wave (`WV_*`), one pulse on each side."""
    return 2.0 * (wave[WV_LENGTH] + wave[WV_T_OFF])


@njit(cache=True)
def wave_at(wave, t):
    """The wave (`WV_*`) at time t (s): (s, on, t_until, t_next).

    ``s`` is the side (±1) of the half-period containing t, ``on`` whether its pulse is on at
    t, ``t_until`` the end of the segment (on or off) containing t and ``t_next`` the end of
    the half-period, when the next pulse is due (both absolute, s, always later than t). An
    edge within rounding of t (1e-12 relative, at least 1e-12 s) counts as passed.
    """
    length = wave[WV_LENGTH]
    t0 = wave[WV_T0]
    t1 = length
    t2 = t1 + wave[WV_T_OFF]
    t3 = t2 + length
    t4 = wave_period(wave)
    eps = 1e-12 * max(1.0, abs(t))
    base = t0 + math.floor((t - t0) / t4) * t4  # the start of the period containing t
    if base + t4 <= t + eps:
        base += t4
    elif base > t + eps:
        base -= t4
    tau = t - base
    s = wave[WV_SIDE]
    if tau < t1 - eps:
        return s, True, base + t1, base + t2
    if tau < t2 - eps:
        return s, False, base + t2, base + t2
    if tau < t3 - eps:
        return -s, True, base + t3, base + t4
    return -s, False, base + t4, base + t4


@njit(cache=True)
def start_pulse(scheme, pulse, train, t, mode):
    """Begin a pulse at t: (its sign, the end of its on segment, the time the next is due).

    Heel strike: the sign is the stance (+1 on A, −1 on B), and the alternation in double
    support, where there is no stance to read; the next pulse is due ``max(SC_TIMEOUT, P_L)``
    after this one began (when no stance switch has started it before).

    Period: the pulse is the next half-period of the wave kept in ``train`` (`wave_at`), whose
    sides alternate. The wave goes on when its pulse length and off time are the pulse's and
    t is when its next pulse is due; otherwise a new wave starts at t on the side due.

    ``train`` (`TRAIN_*`) keeps the alternation and the wave, updated.
    """
    length = pulse[PL_LENGTH]
    if scheme[SC_HEEL] != 0.0:
        s = train[TRAIN_SIDE]
        st = stance_of(mode)
        if st != 0.0:
            s = st
        train[TRAIN_SIDE] = -s
        return s, t + length, t + max(scheme[SC_TIMEOUT], length)
    wave = train[TRAIN_WAVE : TRAIN_WAVE + N_WAVE]
    t_off = scheme[SC_T_OFF]
    if not (wave[WV_LENGTH] == length and wave[WV_T_OFF] == t_off and t == train[TRAIN_DUE]):
        wave[WV_T0] = t
        wave[WV_LENGTH] = length
        wave[WV_T_OFF] = t_off
        wave[WV_SIDE] = train[TRAIN_SIDE]
    s, _, t_on_end, t_next = wave_at(wave, t)
    train[TRAIN_SIDE] = -s
    train[TRAIN_DUE] = t_next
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
    train,
    out,
    rec_t,
    rec_y,
    rec_m,
    resume,
):
    """One pulse of one robot and the integration to the end of its step.

    Args:
        adv: `bigfoot_gym.sim.calls.advance_address()`.
        y: state (14,), updated in place.
        mode: contact state at t.
        t: time (s).
        solver: carried solver state (see `advance`).
        y_pre: (14,) pre-impact state of the last stance switch.
        p: parameter array.
        beta: slope (rad).
        opts: solver options (`make_opts`).
        mask: `STOP_*` bits; impacts and double-support switches must be among them.
        scheme: (N_SCHEME,) the timing (`SC_*`).
        pulse: (N_PULSE,) the pulse (`PL_*`), relative to its side.
        train: (N_TRAIN,) the pulse train (`TRAIN_*`: alternation, wave), updated.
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
    wave = train[TRAIN_WAVE : TRAIN_WAVE + N_WAVE]
    if not resume:
        s, t_on_end, t_next = start_pulse(scheme, pulse, train, t, mode)
        out[PO_P_M], out[PO_PHI_M], out[PO_PSI_M] = pulse_field(pulse, s)
        out[PO_PULSE_LENGTH] = pulse[PL_LENGTH]
        out[PO_PSI_D] = pulse[PL_PSI_D]
        out[_T0] = t
        out[_X0] = -y[I_X]
        out[_Y0] = -y[I_Y]
        out[_SIDE] = s
        out[_T_ON_END] = t_on_end
        # every step ends at the end time; with heel strike also when the next pulse is due
        # and at a stance switch, with period timing where the wave's half-period ends
        t_end = math.inf
        ep = scheme[SC_T_END]
        if ep < math.inf:
            t_end = max(ep, t + 1e-6)
        out[_T_END] = min(t_next, t_end) if heel else t_end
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
        if stage == _RUN:  # a segment starts at t
            if not heel:
                # the wave read at every segment start, as `simulate` reads its schedule
                s, on, t_until, _ = wave_at(wave, t)
                if s != out[_SIDE]:
                    train[TRAIN_DUE] = t  # the half-period is over: the next pulse is due
                    break
                out[_SEG_ON] = 1.0 if on else 0.0
                out[_T_STOP] = min(t_until, t_end)
            if not t < t_end - 1e-12:
                break
            if heel:
                on = t < t_on_end - 1e-12
                out[_SEG_ON] = 1.0 if on else 0.0
                out[_T_STOP] = min(t_on_end, t_end) if on else t_end
        f = field if out[_SEG_ON] != 0.0 else off
        ev, mode, t, n = advance(
            y, mode, t, out[_T_STOP], f, beta, p, opts, solver, y_pre, rec_t, rec_y, rec_m, 0, mask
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
