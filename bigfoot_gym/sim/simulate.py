"""`simulate`: run the hybrid model under a field schedule and return a `Trajectory`.

Units are SI throughout. Positions are reported in the walking-surface frame with +x
forward and up the slope (the platform frame of the derivation turned 180° about its
normal: x = −X, y = −Y); the heading of the robot in that frame is ψ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bigfoot_gym.actuation.schedules import NoField
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core

STATE_LABELS = ("theta1", "theta2", "phi", "psi", "dtheta1", "dtheta2", "dphi", "dpsi")

_STATUS = {
    core.EV_FALL: ("fell", "fall"),
    core.EV_LIFTOFF: (
        "lifted",
        "the stance foot's normal force reached zero (flight is not modelled)",
    ),
    core.EV_FAIL_NONFINITE: ("failed", "non-finite state or singular dynamics"),
    core.EV_FAIL_STEP: ("failed", "step size underflow"),
    core.EV_FAIL_STEPS: ("failed", "too many steps"),
    core.EV_FAIL_EVENTS: ("failed", "too many events"),
}
_EVENT_NAMES = {
    core.EV_IMPACT: "impact",
    core.EV_DS_ENTER: "double_support_enter",
    core.EV_DS_EXIT: "double_support_exit",
}


@dataclass
class Impacts:
    """Stance switches: times (s), pre- and post-switch states (k x 8), kinds.

    ``kind`` is "impact" (single -> single support) or "double_support_enter".
    ``mode_before``/``mode_after`` are contact-state codes (0..4 = a, b, c, d, ds).
    """

    t: np.ndarray
    pre: np.ndarray
    post: np.ndarray
    kind: list[str]
    mode_before: np.ndarray
    mode_after: np.ndarray

    def __len__(self) -> int:
        """Number of stance switches."""
        return len(self.t)


class _LazyEnergy:
    """Descriptor: the energy column is computed on first access unless it was given."""

    def __get__(self, obj, owner=None):
        if obj is None:
            return None  # the dataclass default
        value = obj.__dict__.get("_energy")
        if value is None:
            y = np.empty((len(obj.t), core.N_Y))
            y[:, :8] = obj.state
            y[:, core.I_X] = -obj.x
            y[:, core.I_Y] = -obj.y
            value = core.energies(y, obj.mode, obj.params.to_array(), obj.slope)
            obj.__dict__["_energy"] = value
        return value

    def __set__(self, obj, value):
        obj.__dict__["_energy"] = None if value is None else np.asarray(value, dtype=float)


@dataclass
class Trajectory:
    """Result of `simulate`.

    Attributes:
        t: sample times (s), every accepted integrator step and every event.
        state: (N, 8) θ1, θ2, φ, ψ (rad), θ̇1, θ̇2, φ̇, ψ̇ (rad/s).
        x, y: shaft centre on the walking surface (m); +x forward and up the slope.
        mode: contact state per sample (0..4 = a, b, c, d, ds; `MODE_NAMES`).
        energy: total mechanical energy T + V (J); computed on first access.
        impacts: stance switches (see `Impacts`).
        events: list of (t, name) of every event that ended a segment.
        status: "ok" (reached t_end), "fell", "lifted", "stalled" or "failed".
        reason: human-readable detail of the status.
        params, slope: the inputs.
        stats: solver counters (steps, rhs evaluations).
        field_segments: (n, 5) segments of constant field: t_start, t_end (s), P_m, φ_m, ψ_m (rad).
    """

    t: np.ndarray
    state: np.ndarray
    x: np.ndarray
    y: np.ndarray
    mode: np.ndarray
    energy: np.ndarray | None = _LazyEnergy()
    impacts: Impacts | None = None
    events: list = field(default_factory=list)
    status: str = "ok"
    reason: str = ""
    params: BigFootParams | None = None
    slope: float = 0.0
    stats: dict = field(default_factory=dict)
    field_segments: np.ndarray | None = None

    MODE_NAMES = core.MODE_NAMES

    @property
    def heading(self) -> np.ndarray:
        """Heading of the robot in the walking-surface frame (rad), = ψ."""
        return self.state[:, 3]

    @property
    def final(self) -> np.ndarray:
        """Last state (10,): the 8 dynamic states and x, y."""
        return np.concatenate([self.state[-1], [self.x[-1], self.y[-1]]])

    @property
    def final_mode(self) -> int:
        """Contact state at the end."""
        return int(self.mode[-1])


def initial_state(initial, params: BigFootParams) -> tuple[np.ndarray, int]:
    """Internal state y (10,) and contact state from a user's initial condition.

    ``initial`` is None (upright at rest in double support), or 8 values (θ1, θ2, φ, ψ,
    θ̇1, θ̇2, φ̇, ψ̇) or 10 (plus x, y in metres). The contact state follows from φ (and
    from φ̇ at φ = 0: at rest or with φ̇ = 0 that is double support, whose yaw rate is then
    set by its kinematics).
    """
    y = np.zeros(core.N_Y)
    if initial is not None:
        v = np.asarray(initial, dtype=float).reshape(-1)
        if v.shape[0] not in (8, 10):
            raise ValueError(f"initial must have 8 or 10 values, got {v.shape[0]}")
        if not np.all(np.isfinite(v)):
            raise ValueError("initial state must be finite")
        y[:8] = v[:8]
        if v.shape[0] == 10:
            y[core.I_X] = -v[8]
            y[core.I_Y] = -v[9]
    phi = y[core.I_PHI]
    if abs(phi) >= params.roll_limit:
        raise ValueError(f"initial roll |phi| = {abs(phi):.4g} rad is beyond roll_limit")
    if phi == 0.0:
        if y[core.I_DPHI] > 0.0:
            mode = core.MODE_A
        elif y[core.I_DPHI] < 0.0:
            mode = core.MODE_B
        else:
            mode = core.MODE_DS
            H = params.H
            y[core.I_DPSI] = H * (y[core.I_DTH1] - y[core.I_DTH2]) / (2.0 * params.L)
    else:
        mode = int(core.mode_from_phi(phi, params.to_array()))
    return y, mode


def simulate(
    params: BigFootParams | None = None,
    schedule=None,
    t_end: float = 1.0,
    slope: float = 0.0,
    initial=None,
    *,
    backend: str = "numba",
    record: bool = True,
    stall_time: float = math.inf,
    **solver_opts,
) -> Trajectory:
    """Simulate the robot from ``initial`` for ``t_end`` seconds under ``schedule``.

    Args:
        params: model parameters (default `BigFootParams()`).
        schedule: field command over time (see `bigfoot_gym.actuation.schedules`);
            None means no field.
        t_end: duration (s).
        slope: walking-surface inclination β (rad); > 0 means forward (+x) is uphill.
        initial: see `initial_state`.
        backend: "numba" (the compiled core) or "scipy" (the reference: the same equations
            in a KKT form, plain numpy, `scipy.integrate.solve_ivp`).
        record: keep every step (True) or only events and the end point (False).
        stall_time: end with status "stalled" after this long (s) in double support with
            no stance switch.
        **solver_opts: passed to `core.make_opts` (rtol, atol, hmax, fixed_step, ...).

    Returns:
        The `Trajectory`.
    """
    if params is None:
        params = BigFootParams()
    if not isinstance(params, BigFootParams):
        raise TypeError("params must be a BigFootParams")
    t_end = float(t_end)
    if not (math.isfinite(t_end) and t_end > 0.0):
        raise ValueError(f"t_end = {t_end!r} s must be a positive finite number")
    slope = float(slope)
    if not (math.isfinite(slope) and abs(slope) < math.pi / 2):
        raise ValueError(f"slope = {slope!r} rad must be finite and within (-pi/2, pi/2)")
    if schedule is None:
        schedule = NoField()
    y, mode = initial_state(initial, params)
    if backend == "scipy":
        from bigfoot_gym.sim import reference

        return reference.simulate(
            params,
            schedule,
            t_end,
            slope,
            y,
            mode,
            record=record,
            stall_time=stall_time,
            **solver_opts,
        )
    if backend != "numba":
        raise ValueError(f"backend = {backend!r} must be 'numba' or 'scipy'")
    return _simulate_numba(params, schedule, t_end, slope, y, mode, record, stall_time, solver_opts)


def _simulate_numba(params, schedule, t_end, slope, y, mode, record, stall_time, solver_opts):
    p = params.to_array()
    opts = core.make_opts(**solver_opts)
    cap = 4096 if record else 0
    rec_t = np.empty(cap)
    rec_y = np.empty((cap, core.N_Y))
    rec_m = np.empty(cap, dtype=np.int64)
    chunks = []
    nrec = 0
    solver = np.array([0.0, -math.inf, 0.0, 0.0, 0.0])
    y_pre = np.empty(core.N_Y)
    field_cmd = np.zeros(3)
    t = 0.0
    samples_t = [np.array([0.0])]
    samples_y = [y[None, :].copy()]
    samples_m = [np.array([mode])]
    imp_t, imp_pre, imp_post, imp_kind, imp_mb, imp_ma = [], [], [], [], [], []
    events = []
    segments = []
    status, reason = "ok", f"reached t_end = {t_end:g} s"
    schedule.reset()
    t_last_switch = 0.0
    while t < t_end:
        P_m, phi_m, psi_m, t_until = schedule.command(t, y, mode)
        field_cmd[0], field_cmd[1], field_cmd[2] = P_m, phi_m, psi_m
        t_seg = t
        t_stop = min(t_end, t_until)
        if not t_stop > t:
            t_stop = min(t_end, t + 1e-9)
        if mode == core.MODE_DS and math.isfinite(stall_time):
            t_stop = min(t_stop, t_last_switch + stall_time + 1e-12)
        ev, mode, t, nrec = core.advance(
            y,
            mode,
            t,
            t_stop,
            field_cmd,
            slope,
            p,
            opts,
            solver,
            y_pre,
            rec_t,
            rec_y,
            rec_m,
            nrec,
            core.STOP_DEFAULT,
        )
        segments.append((t_seg, t, P_m, phi_m, psi_m))
        if ev == core.EV_BUFFER or (record and nrec >= cap):
            chunks.append((rec_t[:nrec].copy(), rec_y[:nrec].copy(), rec_m[:nrec].copy()))
            nrec = 0
            if ev == core.EV_BUFFER:
                continue
        if ev in _STATUS:
            status, reason = _STATUS[ev]
            reason = f"{reason} at t = {t:.6g} s"
            events.append((t, core.EV_NAMES[ev]))
            break
        if ev in _EVENT_NAMES:
            name = _EVENT_NAMES[ev]
            events.append((t, name))
            if ev in (core.EV_IMPACT, core.EV_DS_ENTER):
                imp_t.append(t)
                imp_pre.append(y_pre[:8].copy())
                imp_post.append(y[:8].copy())
                imp_kind.append(name)
                # stance switches happen only from an inner edge: a when rolling down onto B
                imp_mb.append(core.MODE_A if y_pre[core.I_DPHI] < 0.0 else core.MODE_B)
                imp_ma.append(mode)
                t_last_switch = t
            schedule.notify(name, t, y, mode)
        if mode == core.MODE_DS and t - t_last_switch >= stall_time and t < t_end:
            status, reason = "stalled", f"in double support since t = {t_last_switch:.6g} s"
            break
    if nrec:
        chunks.append((rec_t[:nrec].copy(), rec_y[:nrec].copy(), rec_m[:nrec].copy()))
    for ct, cy, cm in chunks:
        samples_t.append(ct)
        samples_y.append(cy)
        samples_m.append(cm)
    if not record:
        samples_t.append(np.array([t]))
        samples_y.append(y[None, :].copy())
        samples_m.append(np.array([mode]))
    T = np.concatenate(samples_t)
    Yall = np.concatenate(samples_y)
    Mall = np.concatenate(samples_m).astype(np.int64)
    impacts = Impacts(
        t=np.array(imp_t),
        pre=np.array(imp_pre).reshape(-1, 8),
        post=np.array(imp_post).reshape(-1, 8),
        kind=imp_kind,
        mode_before=np.array(imp_mb, dtype=np.int64),
        mode_after=np.array(imp_ma, dtype=np.int64),
    )
    return Trajectory(
        t=T,
        state=Yall[:, :8].copy(),
        x=-Yall[:, core.I_X],
        y=-Yall[:, core.I_Y],
        mode=Mall,
        impacts=impacts,
        events=events,
        status=status,
        reason=reason,
        params=params,
        slope=slope,
        stats={
            "steps": int(solver[2]),
            "rhs_evaluations": int(solver[3]),
            "rejected_steps": int(solver[4]),
        },
        field_segments=np.array(segments, dtype=float).reshape(-1, 5),
    )
