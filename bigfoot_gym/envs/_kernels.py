"""The environments' step as numba kernels: action decoding, the pulse, termination, observation.

`env_step` is one step of `bigfoot_gym.envs.base.BigFootEnv` for one robot: the action decoded
into a pulse (once, here), the pulse and its step (`bigfoot_gym.actuation.pulse.pulse_step`),
the termination code and stall counter, and the base observation. `env_step_batch` runs it for
N robots in parallel (``numba.prange``), calling `env_step` at its compiled address
(`step_address`) as `env_step` calls the integrator (see `bigfoot_gym.sim.calls`). The single
environment and the batched one (`bigfoot_gym.envs.vector`) call the same function, so they
step identically. `settle` closes n steps after the task's hooks (reward sum, fall penalty,
truncation, clipped observations).

Array layouts (all float64): ``spec`` (`N_SPEC`, the environment's constants, `SP_*`; the
scheme record of `bigfoot_gym.actuation.pulse` at `SP_SCHEME`), ``carry`` (`N_CARRY` per robot,
kept between steps, `CA_*`), ``out`` (`N_OUT` per robot: the pulse's results `OUT_*` shared with
`bigfoot_gym.actuation.pulse` ``PO_*``, the environment's entries, then the 11 base observation
entries from `OUT_OBS`).

The camera (``spec[SP_CAMERA_FPS]`` > 0): the robot is seen only at the frame times
t_k = k / fps of the episode's clock. `env_step` then hands the pulse `camera_advance` in place
of the integrator: it splits each integrator call at the frame times inside it, integrating to
each (`advance` returns there with the event "time" and carries its solver state on) and
recording the angles there into a ring of the last D = obs_delay + 2 frames kept in ``carry``
(from `CA_FRAMES`). The observation's angles and rates are then those of the frames
(`camera_observe`). Without a camera none of this runs: the pulse calls the integrator as
before.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, prange, types

from bigfoot_gym.actuation import pulse as ap
from bigfoot_gym.model.params import P_pitch_limit
from bigfoot_gym.sim import calls
from bigfoot_gym.sim.calls import advance_at
from bigfoot_gym.sim.contacts import reset_contact_stats
from bigfoot_gym.sim.layout import (
    EV_FALL,
    EV_TIME,
    I_DPHI,
    I_DPSI,
    I_DTH1,
    I_DTH2,
    I_PHI,
    I_PSI,
    I_TH1,
    I_TH2,
    N_SOLVER,
    N_Y,
    S_AIRTIME,
    S_IMPULSE_MAX,
    S_MODES,
    S_N_MIN,
    S_RATIO_MAX,
    S_SWITCHES,
    TERMINAL_EVENTS,
    stance_of,
)

# ----------------------------------------------------------------------------- layouts
#: ``spec``: the scheme record (`bigfoot_gym.actuation.pulse` ``SC_*``: trigger, step timeout,
#: t_off, episode time), max_timeouts, steering (1 when the action has the ψ_d component), then
#: the (low, high) range of φ_m, ψ_m, P_m and P_L at SP_RANGES + 2 k (rad, rad, -, s), the
#: camera's frame rate (Hz; 0: no camera) and the observation delay (frames).
SP_SCHEME = 0
SP_HEEL = SP_SCHEME + ap.SC_HEEL
SP_TIMEOUT = SP_SCHEME + ap.SC_TIMEOUT
SP_T_OFF = SP_SCHEME + ap.SC_T_OFF
SP_EPISODE_TIME = SP_SCHEME + ap.SC_T_END
SP_MAX_TIMEOUTS = SP_SCHEME + ap.N_SCHEME
SP_STEERING = SP_MAX_TIMEOUTS + 1
SP_RANGES = SP_STEERING + 1
SP_CAMERA_FPS = SP_RANGES + 8
SP_OBS_DELAY = SP_CAMERA_FPS + 1
N_SPEC = SP_OBS_DELAY + 1
#: ``carry``: the pulse train (`bigfoot_gym.actuation.pulse` ``train``: the side of the next
#: pulse (±1), then the constant pulse wave that the period trigger continues), consecutive
#: steps without a stance switch, the steering angle ψ_d (rad); N_CARRY entries in all. With a
#: camera the frames follow (`carry_length`): the number of frames taken in the episode, then a
#: ring of D slots of the raw angles (θ1, θ2, φ, ψ) at the frame times (rad; frame k in slot
#: k mod D).
CA_TRAIN = 0
CA_NEXT_SIDE = CA_TRAIN + ap.TRAIN_SIDE
CA_TIMEOUTS = CA_TRAIN + ap.N_TRAIN
CA_PSI_D = CA_TIMEOUTS + 1
N_CARRY = CA_PSI_D + 1
CA_FRAMES = N_CARRY
N_FRAME = 4  # entries of one frame
#: The ``state`` of `camera_advance`: the solver state (N_SOLVER entries, as `advance` takes
#: it), the integrator's address, the frame rate (Hz), the ring depth D, then the frames as in
#: ``carry`` from CA_FRAMES.
CS_ADV = N_SOLVER
CS_FPS = CS_ADV + 1
CS_DEPTH = CS_FPS + 1
CS_FRAMES = CS_DEPTH + 1
#: ``out``: the pulse's results (event, stance switch, step duration and displacement,
#: position, heading and time at its end, the field applied), then the termination code
#: (TERM_*), the mean speed since the episode start (m/s; 0 at t = 0), whether the episode
#: time is up, the decoded pulse (`bigfoot_gym.actuation.pulse` ``PL_*``), the step's contacts
#: (the smallest normal force N and the largest |F_t| / N at the ends of the accepted
#: integrator steps of single support, N and -, +inf and 0 if there were none; the number of
#: stance switches and the largest normal impulse of one, N·s, 0 if there were none; the
#: contact states visited, bit k for state k of `bigfoot_gym.sim.layout.MODE_NAMES`; the
#: time spent in flight, s), what a fall crossed (FALL_*), then the base observation at
#: OUT_OBS.
OUT_EVENT = ap.PO_EVENT
OUT_SWITCHED = ap.PO_SWITCHED
OUT_DT = ap.PO_DT
OUT_DX = ap.PO_DX
OUT_DY = ap.PO_DY
OUT_X = ap.PO_X
OUT_Y = ap.PO_Y
OUT_HEADING = ap.PO_HEADING
OUT_T = ap.PO_T
OUT_P_M = ap.PO_P_M
OUT_PHI_M = ap.PO_PHI_M
OUT_PSI_M = ap.PO_PSI_M
OUT_PULSE_LENGTH = ap.PO_PULSE_LENGTH
OUT_PSI_D = ap.PO_PSI_D
OUT_TERM = ap.N_PULSE_OUT
OUT_SPEED = OUT_TERM + 1
OUT_TIME_UP = OUT_TERM + 2
OUT_PULSE = OUT_TERM + 3
OUT_N_MIN = OUT_PULSE + ap.N_PULSE
OUT_RATIO_MAX = OUT_N_MIN + 1
OUT_SWITCHES = OUT_N_MIN + 2
OUT_IMPULSE_MAX = OUT_N_MIN + 3
OUT_CONTACTS = OUT_N_MIN + 4
OUT_AIRTIME = OUT_N_MIN + 5
OUT_FALL = OUT_N_MIN + 6
OUT_OBS = OUT_N_MIN + 7
N_OBS_BASE = 11
N_OUT = OUT_OBS + N_OBS_BASE
#: Termination codes: none, "fell", "failed" (numerical, or a flight that did not land),
#: "stalled". A lift-off is no termination: the robot flies and lands (`bigfoot_gym.sim.free`).
TERM_NONE, TERM_FELL, TERM_FAILED, TERM_STALLED = range(4)
TERM_NAMES = (None, "fell", "failed", "stalled")
#: What a fall crossed (``out[OUT_FALL]``): nothing, an outer edge or the side (roll), leg A's or
#: B's pitch limit.
FALL_NONE, FALL_ROLL, FALL_PITCH_A, FALL_PITCH_B = range(4)
STEP_DONE, STEP_RECORDS = ap.STEP_DONE, ap.STEP_RECORDS
N_PULSE = ap.N_PULSE
#: Index in a decoded pulse of each action component (`bigfoot_gym.envs.base.ACTION_NAMES`).
PULSE_INDEX = {
    "phi_m": ap.PL_PHI_M,
    "psi_m": ap.PL_PSI_M,
    "P_m": ap.PL_P_M,
    "pulse_length": ap.PL_LENGTH,
}


def carry_length(depth: int = 0) -> int:
    """Length of ``carry``: N_CARRY, and with a ring of ``depth`` frames (a camera) the frames."""
    return N_CARRY if depth == 0 else CA_FRAMES + 1 + N_FRAME * depth


def carry_start(depth: int = 0) -> np.ndarray:
    """A robot's ``carry`` at an episode start: the next pulse on A, no wave, ψ_d = 0, no frame.

    ``depth``: the camera's ring depth D (0: no camera).
    """
    carry = np.zeros(carry_length(depth))
    carry[CA_NEXT_SIDE] = 1.0
    return carry


# ----------------------------------------------------------------------------- calls by address
#: The signature of `env_step`.
STEP_SIGNATURE = calls.STEP_RESULT(
    calls.INT,
    calls.INT,
    calls.A1,
    calls.INT,
    calls.FLOAT,
    calls.A1,
    calls.A1,
    calls.A1,
    calls.FLOAT,
    calls.A1,
    calls.INT,
    calls.A1,
    calls.A1,
    calls.A1,
    calls.A1,
    calls.A1,
    calls.A2,
    calls.I1,
    types.boolean,
)


@functools.cache
def step_address() -> int:
    """Address of the compiled `env_step` (what `env_step_batch` calls)."""
    return calls.address_of(env_step, STEP_SIGNATURE)


_step_at = calls.function_at(STEP_SIGNATURE)


@functools.cache
def camera_address() -> int:
    """Address of the compiled `camera_advance` (what `env_step` gives the pulse with a camera).

    `camera_advance` finds the integrator's address in its ``state``, as a float64: exact, as
    an address is below 2^53.
    """
    if calls.advance_address() >= 1 << 53:
        raise RuntimeError("the integrator's address does not fit a float64 exactly")
    return calls.address_of(camera_advance, calls.ADVANCE_SIGNATURE)


# ----------------------------------------------------------------------------- the camera
@njit(cache=True)
def take_frames(frames, depth, fps, t, y):
    """Record the state y at time t as every frame due by then (t_k = k / fps ≤ t).

    ``frames`` is the carry's camera part (from CA_FRAMES: the number of frames taken, then the
    ring of ``depth`` slots); a frame time within rounding of t (1e-12 relative, at least
    1e-12 s) counts as reached.
    """
    eps = 1e-12 * max(1.0, abs(t))
    while True:
        k = frames[0]
        if not k / fps <= t + eps:
            return
        j = 1 + N_FRAME * (int(k) % depth)
        frames[j] = y[I_TH1]
        frames[j + 1] = y[I_TH2]
        frames[j + 2] = y[I_PHI]
        frames[j + 3] = y[I_PSI]
        frames[0] = k + 1.0


@njit(cache=True)
def camera_advance(
    y, mode, t, t_stop, field, beta, p, opts, state, y_pre, rec_t, rec_y, rec_m, nrec, stop_mask
):
    """`advance` with a camera: the integration split at every frame time before t_stop.

    The arguments and results are those of `bigfoot_gym.sim.hybrid.advance`, but ``state`` is
    the camera's (`CS_*`: the solver state, the integrator's address, the frame rate, the ring
    depth and the frames). The integrator runs up to the next frame time (it returns there
    with EV_TIME, its solver state carried on), the frame is recorded (`take_frames`), and it
    goes on; a frame within rounding of t_stop is taken at t_stop. Any other event (or a full
    recording buffer) returns at once, as from `advance`.
    """
    advance = advance_at(int(state[CS_ADV]))
    fps = state[CS_FPS]
    depth = int(state[CS_DEPTH])
    solver = state[:N_SOLVER]
    frames = state[CS_FRAMES:]
    while True:
        take_frames(frames, depth, fps, t, y)
        t_frame = frames[0] / fps
        at_frame = t_frame < t_stop - 1e-12 * max(1.0, abs(t_stop))
        stop = t_frame if at_frame else t_stop
        ev, mode, t, nrec = advance(
            y,
            mode,
            t,
            stop,
            field,
            beta,
            p,
            opts,
            solver,
            y_pre,
            rec_t,
            rec_y,
            rec_m,
            nrec,
            stop_mask,
        )
        if ev != EV_TIME or not at_frame or t != stop:
            take_frames(frames, depth, fps, t, y)
            return ev, mode, t, nrec


@njit(cache=True)
def _frame_angle(frames, depth, k, s, i):
    """Observation entry i (0–3) of frame k in the stance frame of s (as `observe`, unwrapped)."""
    j = 1 + N_FRAME * (k % depth)
    if s >= 0.0:
        return frames[j + i]
    if i == 0:
        return frames[j + 1]
    if i == 1:
        return frames[j]
    return -frames[j + i]


@njit(cache=True)
def _wrap(a):
    """The angle a (rad) modulo 2π, in [−π, π)."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@njit(cache=True)
def camera_observe(spec, carry, mode, out):
    """The observation's angles and rates (OUT_OBS + 0 .. 7) as the camera sees them.

    Frame k = n − 1 − obs_delay of the n taken (frame 0 while k < 0): its angles in the stance
    frame of the contact state ``mode`` (the stance of the observation, entry 8), the yaw
    wrapped into [−π, π); the rates are the backward difference of frames k − 1 and k times
    the frame rate (the yaw difference wrapped into [−π, π)), 0 for frame 0 (the robot starts
    at rest).
    """
    fps = spec[SP_CAMERA_FPS]
    delay = int(spec[SP_OBS_DELAY])
    depth = delay + 2
    frames = carry[CA_FRAMES:]
    k = int(frames[0]) - 1 - delay
    if k < 0:
        k = 0
    s = stance_of(mode)
    o = OUT_OBS
    for i in range(4):
        a = _frame_angle(frames, depth, k, s, i)
        out[o + i] = a
        if k >= 1:
            d = a - _frame_angle(frames, depth, k - 1, s, i)
            if i == 3:
                d = _wrap(d)
            out[o + 4 + i] = d * fps
        else:
            out[o + 4 + i] = 0.0
    out[o + 3] = _wrap(out[o + 3])


@njit(cache=True)
def camera_start(spec, carry, y, mode, out):
    """At an episode start (t = 0): frame 0 of the state y, and the observation of it."""
    depth = int(spec[SP_OBS_DELAY]) + 2
    take_frames(carry[CA_FRAMES:], depth, spec[SP_CAMERA_FPS], 0.0, y)
    camera_observe(spec, carry, mode, out)


# ----------------------------------------------------------------------------- the step
@njit(cache=True)
def decode_action(spec, act, carry, pulse):
    """The pulse (`PL_*`, SI) of an action, into ``pulse``.

    Each component is clipped to [-1, 1] and mapped onto its range; with steering, the fifth
    component sets ψ_d = π·a₄, kept in ``carry`` for the following steps.
    """
    for k in range(4):
        v = act[k]
        v = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
        lo = spec[SP_RANGES + 2 * k]
        pulse[k] = lo + 0.5 * (v + 1.0) * (spec[SP_RANGES + 2 * k + 1] - lo)
    if spec[SP_STEERING] != 0.0:
        v = act[4]
        carry[CA_PSI_D] = math.pi * (-1.0 if v < -1.0 else (1.0 if v > 1.0 else v))
    pulse[ap.PL_PSI_D] = carry[CA_PSI_D]


@njit(cache=True)
def observe(y, mode, t, beta, phase, out):
    """The mean speed and the base observation at OUT_OBS into ``out`` (and the position).

    The Poincaré-section state mirrored into the stance frame (the stance leg first, roll and
    yaw times s; the yaw wrapped into [−π, π)), then s, the slope β and the pulse phase
    (unclipped).
    """
    ap.position(y, t, out)
    x = out[OUT_X]
    out[OUT_SPEED] = x / t if t > 0.0 else 0.0  # the distance from the start at the origin
    s = stance_of(mode)
    k = OUT_OBS
    if s >= 0.0:
        for i in range(8):
            out[k + i] = y[i]
    else:
        out[k] = y[I_TH2]
        out[k + 1] = y[I_TH1]
        out[k + 2] = -y[I_PHI]
        out[k + 3] = -y[I_PSI]
        out[k + 4] = y[I_DTH2]
        out[k + 5] = y[I_DTH1]
        out[k + 6] = -y[I_DPHI]
        out[k + 7] = -y[I_DPSI]
    # yaw accumulates as the robot turns; the observation takes it modulo 2π in [−π, π)
    out[k + 3] = out[k + 3] - 2.0 * math.pi * math.floor((out[k + 3] + math.pi) / (2.0 * math.pi))
    out[k + 8] = s
    out[k + 9] = beta
    out[k + 10] = phase


@njit(cache=True)
def fall_cause(y, p):
    """What a fall's state y crossed (FALL_*): a leg's pitch limit, else the roll.

    A roll fall is the robot tipping over a foot's outer edge or lying on its side.
    """
    pl = p[P_pitch_limit]
    m1 = pl - abs(y[I_TH1])
    m2 = pl - abs(y[I_TH2])
    if min(m1, m2) <= 1e-9 * pl:
        return FALL_PITCH_A if m1 <= m2 else FALL_PITCH_B
    return FALL_ROLL


@njit(cache=True)
def contacts(solver, out):
    """The step's contacts (OUT_N_MIN .. OUT_CONTACTS) from the solver's contact statistics.

    Where there was no single support the smallest normal force stays +inf and the largest
    friction ratio is 0; where there was no stance switch the largest normal impulse is 0
    (values that compare equal and sum into rewards, unlike nan).
    """
    out[OUT_N_MIN] = solver[S_N_MIN]
    ratio = solver[S_RATIO_MAX]
    out[OUT_RATIO_MAX] = ratio if ratio > -math.inf else 0.0
    out[OUT_SWITCHES] = solver[S_SWITCHES]
    out[OUT_IMPULSE_MAX] = solver[S_IMPULSE_MAX] if solver[S_SWITCHES] > 0.0 else 0.0
    out[OUT_CONTACTS] = solver[S_MODES]
    out[OUT_AIRTIME] = solver[S_AIRTIME]


@njit(cache=True)
def env_step(
    adv,
    cam,
    y,
    mode,
    t,
    solver,
    y_pre,
    p,
    beta,
    opts,
    mask,
    spec,
    act,
    carry,
    out,
    rec_t,
    rec_y,
    rec_m,
    resume,
):
    """One environment step of one robot: decode the action, apply its pulse, close the step.

    Args:
        adv: `bigfoot_gym.sim.calls.advance_address()`.
        cam: `camera_address()` where ``spec`` has a camera (unused otherwise: 0).
        y: state (14,), updated in place.
        mode: contact state at t.
        t: time (s).
        solver: carried solver state (see `advance`).
        y_pre: (14,) pre-impact state of the last stance switch.
        p: parameter array.
        beta: slope (rad).
        opts: solver options (`make_opts`).
        mask: `STOP_*` bits; impacts and double-support switches must be among them.
        spec: (N_SPEC,) the environment's constants.
        act: the action (4 or 5 values, clipped to [-1, 1] here).
        carry: (`carry_length`,) per-robot state kept between steps, updated.
        out: (N_OUT,) the step's results.
        rec_t: recording buffer of times (zero length: record nothing), as `advance`.
        rec_y: recording buffer of states.
        rec_m: recording buffer of contact states.
        resume: False to start a step; True to continue one that returned STEP_RECORDS.

    Returns:
        (status, mode, t, nrec), as `bigfoot_gym.actuation.pulse.pulse_step`.
    """
    pulse = out[OUT_PULSE : OUT_PULSE + ap.N_PULSE]
    if not resume:
        decode_action(spec, act, carry, pulse)
        reset_contact_stats(solver, mode)
    fps = spec[SP_CAMERA_FPS]
    scheme = spec[SP_SCHEME : SP_SCHEME + ap.N_SCHEME]
    train = carry[CA_TRAIN : CA_TRAIN + ap.N_TRAIN]
    fn = adv
    st = solver
    depth = 0
    nf = 0
    if fps > 0.0:
        # the pulse integrates through camera_advance, with the solver state and the frames
        depth = int(spec[SP_OBS_DELAY]) + 2
        nf = 1 + N_FRAME * depth
        st = np.empty(CS_FRAMES + nf)
        st[:N_SOLVER] = solver
        st[CS_ADV] = adv
        st[CS_FPS] = fps
        st[CS_DEPTH] = depth
        st[CS_FRAMES:] = carry[CA_FRAMES : CA_FRAMES + nf]
        fn = cam
    status, mode, t, n = ap.pulse_step(
        fn,
        y,
        mode,
        t,
        st,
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
    )
    if fps > 0.0:
        solver[:] = st[:N_SOLVER]
        frames = carry[CA_FRAMES : CA_FRAMES + nf]
        frames[:] = st[CS_FRAMES:]
        if status == STEP_DONE:
            take_frames(frames, depth, fps, t, y)  # a frame at the step's end
    if status != STEP_DONE:
        return status, mode, t, n
    # termination, stall counter and observation
    heel = spec[SP_HEEL] != 0.0
    ev = int(out[OUT_EVENT])
    term = TERM_NONE
    out[OUT_FALL] = FALL_NONE
    if ev == EV_FALL:
        term = TERM_FELL
        out[OUT_FALL] = fall_cause(y, p)
    elif ev in TERMINAL_EVENTS:
        term = TERM_FAILED
    if heel:
        carry[CA_TIMEOUTS] = 0.0 if out[OUT_SWITCHED] != 0.0 else carry[CA_TIMEOUTS] + 1.0
        if term == TERM_NONE and carry[CA_TIMEOUTS] >= spec[SP_MAX_TIMEOUTS]:
            term = TERM_STALLED
    out[OUT_TERM] = term
    contacts(solver, out)
    observe(y, mode, t, beta, 0.0 if heel else carry[CA_NEXT_SIDE], out)
    if fps > 0.0:
        camera_observe(spec, carry, mode, out)
    out[OUT_TIME_UP] = 1.0 if t >= spec[SP_EPISODE_TIME] - 1e-12 else 0.0
    return STEP_DONE, mode, t, 0


def run_step(stepper, spec, action, carry, out_row) -> None:
    """`env_step` on the arrays of one robot's `bigfoot_gym.sim.stepper.Stepper`.

    ``spec``, ``action`` (float64), ``carry`` and ``out_row`` are as in `env_step`; ``carry`` and
    ``out_row`` are updated. Records (rendering) are kept in the stepper as `Stepper.advance`
    keeps them, one chunk per integrator call.
    """
    st = stepper
    rec_t, rec_y, rec_m = st.buffers
    cam = camera_address() if spec[SP_CAMERA_FPS] > 0.0 else 0
    resume = False
    while True:
        status, st.mode, st.t, n = env_step(
            calls.advance_address(),
            cam,
            st.y,
            st.mode,
            st.t,
            st.solver,
            st.y_pre,
            st.p,
            st.slope,
            st.opts,
            st.mask,
            spec,
            action,
            carry,
            out_row,
            rec_t,
            rec_y,
            rec_m,
            resume,
        )
        if n:
            st.keep_records(n)
        if status == STEP_DONE:
            return
        resume = True


@njit(cache=True, parallel=True)
def env_step_batch(
    step, adv, cam, Y, modes, ts, S, Y_pre, P, betas, opts, mask, spec, A, C, OUT, active
):
    """`env_step` for every robot i with ``active[i]``, in parallel (nothing is recorded).

    ``step`` is `step_address()`, ``adv`` `advance_address()`, ``cam`` `camera_address()` (or 0
    without a camera). Row i of Y, S, Y_pre, P, A, C,
    OUT and entry i of modes, ts, betas are robot i's arguments of `env_step`; ``modes`` and
    ``ts`` are updated in place.
    """
    pulse = _step_at(step)
    rec_t = np.empty(0)
    rec_y = np.empty((0, N_Y))
    rec_m = np.empty(0, dtype=np.int64)
    for i in prange(Y.shape[0]):
        if active[i]:
            _, m, t, _ = pulse(
                adv,
                cam,
                Y[i],
                modes[i],
                ts[i],
                S[i],
                Y_pre[i],
                P[i],
                betas[i],
                opts,
                mask,
                spec,
                A[i],
                C[i],
                OUT[i],
                rec_t,
                rec_y,
                rec_m,
                False,
            )
            modes[i] = m
            ts[i] = t


# ----------------------------------------------------------------------------- after the task
@njit(cache=True)
def clip_observations(out, task_obs, lo, hi, obs, clipped):
    """Observations: the base entries of ``out`` then ``task_obs``, clipped into [lo, hi].

    Writes ``obs`` (n, d) float32 and ``clipped`` (n,): whether a value was outside (NaN
    becomes 0, others the nearer bound).
    """
    noisy_observations(out, task_obs, np.empty((0, obs.shape[1])), lo, hi, obs, clipped)


@njit(cache=True)
def noisy_observations(out, task_obs, noise, lo, hi, obs, clipped):
    """`clip_observations` with ``noise`` (n, d) added before the clipping.

    With no rows (shape (0, d)) nothing is added (not even zeros: the signs of zeros stay).
    """
    nb = N_OBS_BASE
    noisy = noise.shape[0] > 0
    for i in range(out.shape[0]):
        cl = False
        for j in range(obs.shape[1]):
            v = out[i, OUT_OBS + j] if j < nb else task_obs[i, j - nb]
            if noisy:
                v = v + noise[i, j]
            if not (lo[j] <= v and v <= hi[j]):
                cl = True
                v = 0.0 if v != v else (lo[j] if v < lo[j] else hi[j])
            obs[i, j] = v
        clipped[i] = cl


@njit(cache=True)
def settle(
    out,
    terms,
    task_code,
    task_obs,
    noise,
    fall_penalty,
    lo,
    hi,
    obs,
    reward,
    code,
    trunc,
    lost,
    clipped,
):
    """Close n steps after the task's hooks: reward, termination, truncation, observation.

    Args:
        out: (n, N_OUT) step results.
        terms: tuple of (n,) task reward terms, summed in order into ``reward``.
        task_code: (n,) the task's termination codes (used where the physics ended nothing).
        task_obs: (n, k) the task's observation entries.
        noise: (n, 11 + k) added to the observations before clipping, or (0, 11 + k): none.
        fall_penalty: subtracted where the robot fell or failed.
        lo: (11 + k,) lower observation bounds.
        hi: (11 + k,) upper observation bounds.
        obs: (n, 11 + k) float32, receives the clipped observations.
        reward: (n,) receives the rewards.
        code: (n,) int, receives the termination codes.
        trunc: (n,) bool, receives whether the episode time is up without termination.
        lost: (n,) bool, receives whether the fall penalty was applied.
        clipped: (n,) bool, receives whether an observation was clipped.

    Returns:
        The number of robots that lost (fell or failed).
    """
    n = out.shape[0]
    n_lost = 0
    for i in range(n):
        r = 0.0
        for v in terms:
            r = r + v[i]
        c = int(out[i, OUT_TERM])
        if c == TERM_NONE:
            c = task_code[i]
        code[i] = c
        lost[i] = c == TERM_FELL or c == TERM_FAILED
        if lost[i]:
            r = r + -fall_penalty
            n_lost += 1
        reward[i] = r
        trunc[i] = c == TERM_NONE and out[i, OUT_TIME_UP] != 0.0
    noisy_observations(out, task_obs, noise, lo, hi, obs, clipped)
    return n_lost
