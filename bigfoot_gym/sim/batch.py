"""One environment step (one magnetic pulse) as one numba function, for one robot or for N.

`pulse_step` is the physics of one step of `bigfoot_gym.envs.base.BigFootEnv` for one robot:
the action mapped to a pulse and mirrored by the stance, the pulse segment, the off segment until
the next stance switch or the timeout (trigger ``heel_strike``) or for ``t_off`` (trigger
``period``), double-support entries and exits, the clamp to the episode time, the terminal
events and the stall counter; it leaves the step's results and the base observation in ``out``.
`pulse_step_batch` runs it for N robots, parallel over cores (``numba.prange``). The single
environment (through `Stepper.pulse`) and the batched one (`bigfoot_gym.envs.vector`) call the
same function, so they step identically.

Both call the integrator `core.advance` through its compiled address (a first-class function
pointer, `advance_address`) instead of as an ordinary callee: numba would otherwise link the
integrator and the generated dynamics into each new kernel and optimise them again, which
costs about as much as compiling the core itself. Called through the pointer, the very same
machine code runs, and the new kernels compile in seconds; `pulse_step_batch` calls
`pulse_step` the same way (`step_address`).

Array layouts (all float64): ``spec`` (`N_SPEC`, the environment's constants, `SP_*`),
``carry`` (`N_CARRY` per robot, kept between steps, `CA_*`), ``out`` (`N_OUT` per robot, the
step's results, `OUT_*`, then the 11 base observation entries from `OUT_OBS`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from bigfoot_gym.sim import core

# ----------------------------------------------------------------------------- layouts
#: ``spec``: trigger (1 heel strike, 0 period), step timeout (s), t_off (s), episode time (s,
#: inf for none), max_timeouts, steering (1 when the action has the ψ_d component), then the
#: (low, high) range of φ_m, ψ_m, P_m and P_L at SP_RANGES + 2 k (rad, rad, -, s).
SP_HEEL, SP_TIMEOUT, SP_T_OFF, SP_EPISODE_TIME, SP_MAX_TIMEOUTS, SP_STEERING, SP_RANGES = range(7)
N_SPEC = SP_RANGES + 8
#: ``carry``: the side of the next pulse (±1), consecutive steps without a stance switch,
#: the steering angle ψ_d (rad).
CA_NEXT_SIDE, CA_TIMEOUTS, CA_PSI_D = range(3)
N_CARRY = 3
#: ``out``: the event that ended the step (core.EV_*: EV_TIME, EV_IMPACT or a terminal one),
#: the termination code (TERM_*), whether a stance switch happened, the step duration and
#: displacement (s, m), the position, heading and time at its end (m, rad, s), the mean
#: speed since the episode start (m/s; 0 at t = 0), whether the episode time is up, the
#: pulse applied (P_m, signed φ_m and ψ_m in rad, P_L in s, ψ_d in rad), then internal
#: entries and the base observation at OUT_OBS.
(
    OUT_EVENT,
    OUT_TERM,
    OUT_SWITCHED,
    OUT_DT,
    OUT_DX,
    OUT_DY,
    OUT_X,
    OUT_Y,
    OUT_HEADING,
    OUT_T,
    OUT_SPEED,
    OUT_TIME_UP,
    OUT_P_M,
    OUT_PHI_M,
    OUT_PSI_M,
    OUT_PULSE_LENGTH,
    OUT_PSI_D,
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
) = range(27)
OUT_OBS = 27
N_OBS_BASE = 11
N_OUT = OUT_OBS + N_OBS_BASE
#: Termination codes: none, "fell", "lifted", "failed" (numerical), "stalled".
TERM_NONE, TERM_FELL, TERM_LIFTED, TERM_FAILED, TERM_STALLED = range(5)
TERM_NAMES = (None, "fell", "lifted", "failed", "stalled")
#: `pulse_step` status: the step is complete, or records wait to be taken (call again with
#: ``resume=True``).
STEP_DONE, STEP_RECORDS = 0, 1
_RUN, _AGAIN, _DONE = 0.0, 1.0, 2.0  # stage of the integration loop kept in out[_STAGE]

# ----------------------------------------------------------------------------- calls by address
_A1 = types.Array(types.float64, 1, "C")
_A2 = types.Array(types.float64, 2, "C")
_I1 = types.Array(types.int64, 1, "C")
_I, _F = types.int64, types.float64
_STEP_RESULT = types.Tuple((_I, _I, _F, _I))
#: The signature of `core.advance` as the environments call it.
ADVANCE_SIGNATURE = _STEP_RESULT(
    _A1, _I, _F, _F, _A1, _F, _A1, _A1, _A1, _A1, _A1, _A2, _I1, _I, _I
)
#: The signature of `pulse_step`.
STEP_SIGNATURE = _STEP_RESULT(
    _I, _A1, _I, _F, _A1, _A1, _A1, _F, _A1, _I, _A1, _A1, _A1, _A1, _A1, _A2, _I1, types.boolean
)


def _address_of(dispatcher, signature) -> int:
    """Address of a jitted function compiled (or loaded from the cache) for ``signature``."""
    cres = dispatcher.get_compile_result(signature)
    return cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)


@functools.cache
def advance_address() -> int:
    """Address of the compiled `core.advance` (compiled or loaded from the cache on first use)."""
    return _address_of(core.advance, ADVANCE_SIGNATURE)


@functools.cache
def step_address() -> int:
    """Address of the compiled `pulse_step` (what `pulse_step_batch` calls)."""
    return _address_of(pulse_step, STEP_SIGNATURE)


def _function_at(signature):
    """An intrinsic: the function of ``signature`` at an address, as a first-class function.

    The call goes through the pointer in numba's calling convention, to the very code the
    dispatcher runs; the callee is not linked into (nor optimised again with) the caller.
    """
    fn_type = types.FunctionType(signature)

    def at(typingctx, addr):
        def codegen(context, builder, sig, args):
            fn = cgutils.create_struct_proxy(fn_type)(context, builder)
            null = context.get_constant_null(types.voidptr)
            fn.c_addr = null
            fn.py_addr = null
            fn.jit_addr = builder.inttoptr(args[0], context.get_value_type(types.voidptr))
            return fn._getvalue()

        return fn_type(types.intp), codegen

    return intrinsic(at)


_advance_at = _function_at(ADVANCE_SIGNATURE)
_step_at = _function_at(STEP_SIGNATURE)


# ----------------------------------------------------------------------------- the step
@njit(cache=True)
def stance_of(mode):
    """+1 standing on leg A (contact states a, c), −1 on B (b, d), 0 in double support."""
    if mode == core.MODE_A or mode == core.MODE_C:
        return 1.0
    if mode == core.MODE_B or mode == core.MODE_D:
        return -1.0
    return 0.0


@njit(cache=True)
def observe(y, mode, t, beta, phase, out):
    """Position, heading, time and speed into ``out``, and the base observation at OUT_OBS.

    The Poincaré-section state mirrored into the stance frame (the stance leg first, roll and
    yaw times s; the yaw wrapped into [−π, π)), then s, the slope β and the pulse phase
    (unclipped).
    """
    x = -y[core.I_X]
    out[OUT_X] = x
    out[OUT_Y] = -y[core.I_Y]
    out[OUT_HEADING] = y[core.I_PSI]
    out[OUT_T] = t
    out[OUT_SPEED] = x / t if t > 0.0 else 0.0  # the distance from the start at the origin
    s = stance_of(mode)
    k = OUT_OBS
    if s >= 0.0:
        for i in range(8):
            out[k + i] = y[i]
    else:
        out[k] = y[core.I_TH2]
        out[k + 1] = y[core.I_TH1]
        out[k + 2] = -y[core.I_PHI]
        out[k + 3] = -y[core.I_PSI]
        out[k + 4] = y[core.I_DTH2]
        out[k + 5] = y[core.I_DTH1]
        out[k + 6] = -y[core.I_DPHI]
        out[k + 7] = -y[core.I_DPSI]
    # yaw accumulates as the robot turns; the observation takes it modulo 2π in [−π, π)
    out[k + 3] = out[k + 3] - 2.0 * math.pi * math.floor((out[k + 3] + math.pi) / (2.0 * math.pi))
    out[k + 8] = s
    out[k + 9] = beta
    out[k + 10] = phase


#: The events that end an episode (`bigfoot_gym.sim.stepper.TERMINAL_EVENTS`).
_TERMINAL_EVENTS = (
    core.EV_FALL,
    core.EV_LIFTOFF,
    core.EV_FAIL_NONFINITE,
    core.EV_FAIL_STEP,
    core.EV_FAIL_STEPS,
    core.EV_FAIL_EVENTS,
)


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
    spec,
    act,
    carry,
    out,
    rec_t,
    rec_y,
    rec_m,
    resume,
):
    """One environment step of one robot: apply the action's pulse and integrate to the step end.

    Args:
        adv: `advance_address()`.
        y: state (10,), updated in place.
        mode: contact state at t.
        t: time (s).
        solver: (5,) carried solver state (see `core.advance`).
        y_pre: (10,) pre-impact state of the last stance switch.
        p: parameter array.
        beta: slope (rad).
        opts: solver options (`core.make_opts`).
        mask: `core.STOP_*` bits; impacts and double-support switches must be among them.
        spec: (N_SPEC,) the environment's constants.
        act: the action (4 or 5 values, clipped to [-1, 1] here).
        carry: (N_CARRY,) per-robot state kept between steps, updated.
        out: (N_OUT,) the step's results.
        rec_t: recording buffer of times (zero length: record nothing), as `core.advance`.
        rec_y: recording buffer of states.
        rec_m: recording buffer of contact states.
        resume: False to start a step; True to continue one that returned STEP_RECORDS.

    Returns:
        (status, mode, t, nrec): STEP_DONE when the step is complete, STEP_RECORDS when the
        buffers hold ``nrec`` records to take first (then call again with ``resume=True``;
        this happens after every integrator call that recorded, as `Stepper.advance` keeps them).
    """
    advance = _advance_at(adv)
    heel = spec[SP_HEEL] != 0.0
    if not resume:
        # the pulse: each action component clipped to [-1, 1], mapped onto its range
        pulse = np.empty(4)
        for k in range(4):
            v = act[k]
            v = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
            lo = spec[SP_RANGES + 2 * k]
            pulse[k] = lo + 0.5 * (v + 1.0) * (spec[SP_RANGES + 2 * k + 1] - lo)
        if spec[SP_STEERING] != 0.0:
            v = act[4]
            carry[CA_PSI_D] = math.pi * (-1.0 if v < -1.0 else (1.0 if v > 1.0 else v))
        # its side: the stance (heel strike; the alternation in double support) or alternating
        side = carry[CA_NEXT_SIDE]
        if heel:
            s = stance_of(mode)
            if s != 0.0:
                side = s
        carry[CA_NEXT_SIDE] = -side
        out[OUT_P_M] = pulse[2]
        out[OUT_PHI_M] = side * pulse[0]
        out[OUT_PSI_M] = side * pulse[1] + carry[CA_PSI_D]
        out[OUT_PULSE_LENGTH] = pulse[3]
        out[OUT_PSI_D] = carry[CA_PSI_D]
        out[_T0] = t
        out[_X0] = -y[core.I_X]
        out[_Y0] = -y[core.I_Y]
        # the step ends at the next stance switch or the timeout (heel strike), or t_off after
        # the pulse (period), and at the episode time
        out[_T_ON_END] = t + pulse[3]
        if heel:
            t_end = t + max(spec[SP_TIMEOUT], pulse[3])
        else:
            t_end = out[_T_ON_END] + spec[SP_T_OFF]
        ep = spec[SP_EPISODE_TIME]
        if ep < math.inf:
            t_end = min(t_end, max(ep, t + 1e-6))
        out[_T_END] = t_end
        out[OUT_EVENT] = core.EV_TIME
        out[OUT_SWITCHED] = 0.0
        out[_STAGE] = _RUN
    t_on_end = out[_T_ON_END]
    t_end = out[_T_END]
    field = out[OUT_P_M : OUT_PSI_M + 1]  # (P_m, φ_m, ψ_m) of the pulse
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
        if ev == core.EV_BUFFER:
            stage = _AGAIN  # the same segment again (as `Stepper.advance` resumes it)
        elif ev in _TERMINAL_EVENTS:
            out[OUT_EVENT] = ev
            stage = _DONE
        elif ev == core.EV_IMPACT:
            out[OUT_SWITCHED] = 1.0
            if heel:
                out[OUT_EVENT] = ev
                stage = _DONE
        if n > 0:
            out[_STAGE] = stage
            return STEP_RECORDS, mode, t, n
    # termination, stall counter, displacement and observation
    ev = int(out[OUT_EVENT])
    term = TERM_NONE
    if ev == core.EV_FALL:
        term = TERM_FELL
    elif ev == core.EV_LIFTOFF:
        term = TERM_LIFTED
    elif ev in _TERMINAL_EVENTS:
        term = TERM_FAILED
    if heel:
        carry[CA_TIMEOUTS] = 0.0 if out[OUT_SWITCHED] != 0.0 else carry[CA_TIMEOUTS] + 1.0
        if term == TERM_NONE and carry[CA_TIMEOUTS] >= spec[SP_MAX_TIMEOUTS]:
            term = TERM_STALLED
    out[OUT_TERM] = term
    observe(y, mode, t, beta, 0.0 if heel else carry[CA_NEXT_SIDE], out)
    out[OUT_DT] = t - out[_T0]
    out[OUT_DX] = out[OUT_X] - out[_X0]
    out[OUT_DY] = out[OUT_Y] - out[_Y0]
    out[OUT_TIME_UP] = 1.0 if t >= spec[SP_EPISODE_TIME] - 1e-12 else 0.0
    return STEP_DONE, mode, t, 0


@njit(cache=True, parallel=True)
def pulse_step_batch(
    step, adv, Y, modes, ts, S, Y_pre, P, betas, opts, mask, spec, A, C, OUT, active
):
    """`pulse_step` for every robot i with ``active[i]``, in parallel (nothing is recorded).

    ``step`` is `step_address()`, ``adv`` `advance_address()`. Row i of Y, S, Y_pre, P, A, C,
    OUT and entry i of modes, ts, betas are robot i's arguments of `pulse_step`; ``modes`` and
    ``ts`` are updated in place.
    """
    pulse = _step_at(step)
    rec_t = np.empty(0)
    rec_y = np.empty((0, core.N_Y))
    rec_m = np.empty(0, dtype=np.int64)
    for i in prange(Y.shape[0]):
        if active[i]:
            _, m, t, _ = pulse(
                adv,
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
    nb = N_OBS_BASE
    for i in range(out.shape[0]):
        cl = False
        for j in range(obs.shape[1]):
            v = out[i, OUT_OBS + j] if j < nb else task_obs[i, j - nb]
            if not (lo[j] <= v and v <= hi[j]):
                cl = True
                v = 0.0 if v != v else (lo[j] if v < lo[j] else hi[j])
            obs[i, j] = v
        clipped[i] = cl


@njit(cache=True)
def settle(
    out, terms, task_code, task_obs, fall_penalty, lo, hi, obs, reward, code, trunc, lost, clipped
):
    """Close n steps after the task's hooks: reward, termination, truncation, observation.

    Args:
        out: (n, N_OUT) step results.
        terms: tuple of (n,) task reward terms, summed in order into ``reward``.
        task_code: (n,) the task's termination codes (used where the physics ended nothing).
        task_obs: (n, k) the task's observation entries.
        fall_penalty: subtracted where the robot fell, lifted off or failed.
        lo: (11 + k,) lower observation bounds.
        hi: (11 + k,) upper observation bounds.
        obs: (n, 11 + k) float32, receives the clipped observations.
        reward: (n,) receives the rewards.
        code: (n,) int, receives the termination codes.
        trunc: (n,) bool, receives whether the episode time is up without termination.
        lost: (n,) bool, receives whether the fall penalty was applied.
        clipped: (n,) bool, receives whether an observation was clipped.

    Returns:
        The number of robots that lost (fell, lifted off or failed).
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
        lost[i] = c == TERM_FELL or c == TERM_LIFTED or c == TERM_FAILED
        if lost[i]:
            r = r + -fall_penalty
            n_lost += 1
        reward[i] = r
        trunc[i] = c == TERM_NONE and out[i, OUT_TIME_UP] != 0.0
    clip_observations(out, task_obs, lo, hi, obs, clipped)
    return n_lost
