"""`Stepper`: one robot on the compiled core, the allocation-light interface drivers build on.

One `Stepper` holds the parameter array, the solver options and the carried solver state of
one robot; `advance` integrates with a constant field until a given time or the first stop
event and says which event ended it. Nothing is recorded and nothing is allocated per call
except the small return tuple, unless `record` asks for the intermediate states. It is the
compiled backend of `bigfoot_gym.sim.drive.drive` (and so of `simulate`) and the robot the
environments' step kernel runs on.
"""

from __future__ import annotations

import math

import numpy as np

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core


def initial_state(initial, params: BigFootParams) -> tuple[np.ndarray, int]:
    """Internal state y (14,) and contact state from a user's initial condition.

    ``initial`` is None (upright at rest in double support), or 8 values (θ1, θ2, φ, ψ,
    θ̇1, θ̇2, φ̇, ψ̇) or 10 (plus x, y in metres). The contact state follows from φ (and
    from φ̇ at φ = 0: at rest or with φ̇ = 0 that is double support, whose yaw rate is then
    set by its kinematics). 14 values (plus z, the shaft centre's height above the walking
    surface, m, and its velocity ẋ, ẏ, ż, m/s) start in flight: a drop, say. The feet
    must then be clear of the ground (z above the height at which the lower foot touches).
    """
    y = np.zeros(core.N_Y)
    if initial is not None:
        v = np.asarray(initial, dtype=float).reshape(-1)
        if v.shape[0] not in (8, 10, 14):
            raise ValueError(f"initial must have 8, 10 or 14 values, got {v.shape[0]}")
        if not np.all(np.isfinite(v)):
            raise ValueError("initial state must be finite")
        y[:8] = v[:8]
        if v.shape[0] >= 10:
            y[core.I_X] = -v[8]
            y[core.I_Y] = -v[9]
        if v.shape[0] == 14:
            y[core.I_Z] = v[10]
            y[core.I_DX] = -v[11]
            y[core.I_DY] = -v[12]
            y[core.I_DZ] = v[13]
    phi = y[core.I_PHI]
    if abs(phi) >= 0.5 * math.pi:
        raise ValueError(
            f"initial roll |phi| = {abs(phi):.4g} rad is not below pi/2 (the robot on its side)"
        )
    if initial is not None and v.shape[0] == 14:
        p = params.to_array()
        clear = min(core.gap(y, p, 0), core.gap(y, p, 1))
        if not clear > 0.0:
            raise ValueError(
                f"initial z = {1e3 * v[10]:.4g} mm puts a foot {-1e3 * clear:.4g} mm into the "
                "ground: a flight start needs both feet above it"
            )
        return y, core.MODE_FLIGHT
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


#: Names of the events after which a run cannot go on (`core.TERMINAL_EVENTS`).
TERMINAL_EVENTS = frozenset(core.EV_NAMES[e] for e in core.TERMINAL_EVENTS)


class Stepper:
    """Advance one robot segment by segment.

    Args:
        params: model parameters.
        slope: walking-surface inclination β (rad), > 0 uphill for forward (+x) walking.
        stop_on_edge: also stop at edge <-> sole switches (by default they are handled inside).
        **solver_opts: see `core.make_opts`.

    Attributes:
        y: internal state (14,): θ1, θ2, φ, ψ, θ̇1, θ̇2, φ̇, ψ̇, X, Y (X = −x, Y = −y), then
            Z, Ẋ, Ẏ, Ż (the base, states in flight; see `bigfoot_gym.sim.layout`).
        mode: contact state (0..4 = a, b, c, d, double support, 5 = flight, 6..9 = sliding
            on the geometry of a..d; `core.MODE_NAMES`).
        t: time (s).
        y_pre: state just before the last stance switch.
        solver: the carried solver state (`core.new_solver_state`; counters and step size).
        p: the parameter array (`BigFootParams.to_array`).
        opts: the solver options array (`core.make_opts`).
        mask: the `core.STOP_*` bits of the events that end an `advance` call.
    """

    def __init__(
        self,
        params: BigFootParams | None = None,
        slope: float = 0.0,
        stop_on_edge: bool = False,
        **solver_opts,
    ):
        """Build a stepper; call `reset` before the first `advance`."""
        self.params = params if params is not None else BigFootParams()
        slope = float(slope)
        if not (math.isfinite(slope) and abs(slope) < math.pi / 2):
            raise ValueError(f"slope = {slope!r} rad must be finite and within (-pi/2, pi/2)")
        self.slope = slope
        self.p = self.params.to_array()
        self.opts = core.make_opts(**solver_opts)
        self.mask = core.STOP_DEFAULT | (core.STOP_EDGE if stop_on_edge else 0)
        self.solver = core.new_solver_state()
        self._field = np.zeros(3)
        self._none_t = np.empty(0)
        self._none_y = np.empty((0, core.N_Y))
        self._none_m = np.empty(0, dtype=np.int64)
        self._rec = (self._none_t, self._none_y, self._none_m)
        self._chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._cumulative = False
        self._pending = 0  # records in the buffers not yet kept (cumulative recording)
        self.y = np.zeros(core.N_Y)
        self.y_pre = np.zeros(core.N_Y)
        self.mode = core.MODE_DS
        self.t = 0.0

    def reset(self, initial=None, t: float = 0.0, coil=None) -> None:
        """Start from ``initial`` (see `simulate.initial_state`; None = upright at rest).

        ``coil``: the coils' field at the start (3,; the coils' axes, N·m; None: off).
        """
        y, mode = initial_state(initial, self.params)
        self.set_state(y, mode, t, coil)

    def set_state(self, y: np.ndarray, mode: int, t: float = 0.0, coil=None) -> None:
        """Start from the internal state y (14,) in contact state ``mode`` at time t (s).

        A state of a rolling contact state may also be given by its first ten entries (the
        base slots are then 0). The solver memory and the records are cleared; the coils
        start with the field ``coil`` (3,; the coils' axes, N·m; None: off).
        """
        y = np.array(y, dtype=float).reshape(-1)
        if y.shape[0] == core.N_YC and int(mode) < core.MODE_FLIGHT:
            y = np.concatenate([y, np.zeros(core.N_Y - core.N_YC)])
        if y.shape[0] != core.N_Y:
            raise ValueError(f"an internal state has {core.N_Y} values, got {y.shape[0]}")
        self.y = y
        self.mode = int(mode)
        self.t = float(t)
        self.solver[:] = core.new_solver_state()
        if coil is not None:
            c = np.asarray(coil, dtype=float).reshape(-1)
            if c.shape != (3,) or not np.all(np.isfinite(c)):
                raise ValueError(f"coil must be 3 finite values (N·m), got {coil!r}")
            self.solver[core.S_COIL : core.S_COIL + 3] = c
        self._chunks.clear()
        self._pending = 0

    def advance(
        self, t_stop: float, P_m: float = 0.0, phi_m: float = 0.0, psi_m: float = 0.0
    ) -> str:
        """Integrate with the field (P_m, φ_m, ψ_m) held until ``t_stop`` or the first event.

        Returns:
            The event that ended the call: "time", "impact", "double_support_enter",
            "double_support_exit", or a terminal one ("fall", "flight_timeout", "non_finite",
            "step_underflow", "too_many_steps", "too_many_events"); "edge_switch" only with
            ``stop_on_edge``; "lift_off", "touchdown", "slide", "stick" only where ``mask``
            has `core.STOP_FLIGHT` (`simulate` sets it; the environments do not: their
            steps fly through).
        """
        f = self._field
        f[0], f[1], f[2] = P_m, phi_m, psi_m
        rec_t, rec_y, rec_m = self.buffers
        cap = rec_t.shape[0]
        while True:
            ev, self.mode, self.t, n = core.advance(
                self.y,
                self.mode,
                self.t,
                float(t_stop),
                f,
                self.slope,
                self.p,
                self.opts,
                self.solver,
                self.y_pre,
                rec_t,
                rec_y,
                rec_m,
                self._pending,
                self.mask,
            )
            if self._cumulative:  # the buffers fill across calls; keep them when full
                self._pending = n
                if ev == core.EV_BUFFER or (cap > 0 and n >= cap):
                    self.keep_records(n)
                    self._pending = 0
                    if ev == core.EV_BUFFER:
                        continue
            elif n:  # recording: keep the records; resume a call that filled the buffer
                self.keep_records(n)
                if ev == core.EV_BUFFER:
                    continue
            return core.EV_NAMES[ev]

    @property
    def mode_pre(self) -> int:
        """Contact state just before the last stance switch (−1 before the first).

        A stance switch happens from an inner edge, rolling (a, b) or sliding on it (slide_a,
        slide_b).
        """
        return int(self.solver[core.S_MODE_PRE])

    @property
    def coil(self) -> np.ndarray:
        """The coils' field now (3,), a copy: the field vector k_m P j in the coils' axes (N·m).

        With ideal coils (``coil_cutoff_hz = inf``) the last command; with a cut-off it lags
        the commands (`bigfoot_gym.sim.field`); zero after `reset` (coils off).
        """
        return self.solver[core.S_COIL : core.S_COIL + 3].copy()

    def impact_detail(self) -> np.ndarray:
        """The ground's impulse on the robot at the last stance switch (3,), a copy.

        Platform-frame components (N·s), the total of both edges for an impact into double
        support; nan before the first stance switch (`bigfoot_gym.sim.impact.impact_project`).
        """
        return self.solver[core.S_IMPULSE : core.S_IMPULSE + 3].copy()

    def record(self, capacity: int = 8192, cumulative: bool = False) -> None:
        """Keep every accepted step and event point of the following `advance` calls.

        Recording does not change the integration, except that a call is resumed where its
        buffer filled, which restarts the step-size controller (the trajectory can then differ
        in its last digits). Per call (``cumulative=False``) the buffer fills when one call
        makes more than ``capacity`` records: choose ``capacity`` above the number of solver
        steps of one call. Cumulative, the buffer fills across calls and is kept when full
        (what `simulate` does). ``capacity = 0`` stops recording. Read the records with
        `take_records`.
        """
        if not (isinstance(capacity, int) and capacity >= 0):
            raise ValueError(f"capacity = {capacity!r} must be an integer >= 0")
        self._flush()
        self._cumulative = bool(cumulative) and capacity > 0
        if capacity == 0:
            self._rec = (self._none_t, self._none_y, self._none_m)
        else:
            self._rec = (
                np.empty(capacity),
                np.empty((capacity, core.N_Y)),
                np.empty(capacity, dtype=np.int64),
            )

    @property
    def buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The recording buffers (t, y, mode) that kernels driving this robot write into.

        They have zero length when not recording; `keep_records` keeps what a kernel wrote.
        """
        return self._rec

    def keep_records(self, n: int) -> None:
        """Keep the first ``n`` records of the buffers (a kernel call just wrote them)."""
        rec_t, rec_y, rec_m = self._rec
        self._chunks.append((rec_t[:n].copy(), rec_y[:n].copy(), rec_m[:n].copy()))

    def _flush(self) -> None:
        """Keep the records still pending in the buffers (cumulative recording)."""
        if self._pending:
            self.keep_records(self._pending)
            self._pending = 0

    def take_records(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The records kept since the last call, and forget them.

        Returns:
            (t (n,) in s, y (n, 14) internal states as `y`, mode (n,) contact states), in time
            order; an event appears twice at its time, before and after the switch.
        """
        self._flush()
        ch = self._chunks
        if not ch:
            return np.empty(0), np.empty((0, core.N_Y)), np.empty(0, dtype=np.int64)
        t, y, m = (np.concatenate(c) for c in zip(*ch, strict=True))
        ch.clear()
        return t, y, m

    @property
    def x(self) -> float:
        """Forward position of the shaft centre (m)."""
        return -float(self.y[core.I_X])

    @property
    def lateral(self) -> float:
        """Lateral position of the shaft centre (m)."""
        return -float(self.y[core.I_Y])

    @property
    def heading(self) -> float:
        """Heading (rad)."""
        return float(self.y[core.I_PSI])

    @property
    def state(self) -> np.ndarray:
        """The paper's dynamic state (8,), a copy."""
        return self.y[:8].copy()

    @property
    def stats(self) -> dict:
        """Solver counters since the last reset."""
        return {
            "steps": int(self.solver[2]),
            "rhs_evaluations": int(self.solver[3]),
            "rejected_steps": int(self.solver[4]),
        }
