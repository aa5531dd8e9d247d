"""`Stepper`: the allocation-light stepping interface that environments build on.

One `Stepper` holds the parameter array, the solver options and the carried solver state of
one robot; `advance` integrates with a constant field until a given time or the first stop
event and says which event ended it. Nothing is recorded and nothing is allocated per call
except the small return tuple, unless `record` asks for the intermediate states (rendering).
"""

from __future__ import annotations

import math

import numpy as np

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import batch, core
from bigfoot_gym.sim.simulate import initial_state

TERMINAL_EVENTS = frozenset(
    {"fall", "lift_off", "non_finite", "step_underflow", "too_many_steps", "too_many_events"}
)


def lost_status(event: str) -> str:
    """Run status of a terminal event: "fell", "lifted" or (numerical) "failed"."""
    return {"fall": "fell", "lift_off": "lifted"}.get(event, "failed")


class Stepper:
    """Advance one robot segment by segment.

    Args:
        params: model parameters.
        slope: walking-surface inclination β (rad), > 0 uphill for forward (+x) walking.
        stop_on_edge: also stop at edge <-> sole switches (by default they are handled inside).
        **solver_opts: see `core.make_opts`.

    Attributes:
        y: internal state (10,): θ1, θ2, φ, ψ, θ̇1, θ̇2, φ̇, ψ̇, X, Y (X = −x, Y = −y).
        mode: contact state (0..4 = a, b, c, d, double support).
        t: time (s).
        y_pre: state just before the last stance switch.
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
        self._p = self.params.to_array()
        self._opts = core.make_opts(**solver_opts)
        self._mask = core.STOP_DEFAULT | (core.STOP_EDGE if stop_on_edge else 0)
        self._solver = np.array([0.0, -math.inf, 0.0, 0.0, 0.0])
        self._field = np.zeros(3)
        self._none_t = np.empty(0)
        self._none_y = np.empty((0, core.N_Y))
        self._none_m = np.empty(0, dtype=np.int64)
        self._rec = (self._none_t, self._none_y, self._none_m)
        self._chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.y = np.zeros(core.N_Y)
        self.y_pre = np.zeros(core.N_Y)
        self.mode = core.MODE_DS
        self.t = 0.0

    def reset(self, initial=None, t: float = 0.0) -> None:
        """Start from ``initial`` (see `simulate.initial_state`; None = upright at rest)."""
        self.y, self.mode = initial_state(initial, self.params)
        self.t = float(t)
        self._solver[:] = (0.0, -math.inf, 0.0, 0.0, 0.0)
        self._chunks.clear()

    def advance(
        self, t_stop: float, P_m: float = 0.0, phi_m: float = 0.0, psi_m: float = 0.0
    ) -> str:
        """Integrate with the field (P_m, φ_m, ψ_m) held until ``t_stop`` or the first event.

        Returns:
            The event that ended the call: "time", "impact", "double_support_enter",
            "double_support_exit", or a terminal one ("fall", "lift_off", "non_finite",
            "step_underflow", "too_many_steps"); "edge_switch" only with ``stop_on_edge``.
        """
        f = self._field
        f[0], f[1], f[2] = P_m, phi_m, psi_m
        rec_t, rec_y, rec_m = self._rec
        while True:
            ev, self.mode, self.t, n = core.advance(
                self.y,
                self.mode,
                self.t,
                float(t_stop),
                f,
                self.slope,
                self._p,
                self._opts,
                self._solver,
                self.y_pre,
                rec_t,
                rec_y,
                rec_m,
                0,
                self._mask,
            )
            if n:  # recording: keep the records; resume a call that filled the buffer
                self._chunks.append((rec_t[:n].copy(), rec_y[:n].copy(), rec_m[:n].copy()))
                if ev == core.EV_BUFFER:
                    continue
            return core.EV_NAMES[ev]

    def pulse(
        self, spec: np.ndarray, action: np.ndarray, carry: np.ndarray, out: np.ndarray
    ) -> None:
        """One environment step: `bigfoot_gym.sim.batch.pulse_step` on this robot.

        ``spec``, ``action`` (float64), ``carry`` and ``out`` are as there; ``carry`` and
        ``out`` are updated. Records are kept as in `advance` (one chunk per integrator call).
        """
        rec_t, rec_y, rec_m = self._rec
        resume = False
        while True:
            status, self.mode, self.t, n = batch.pulse_step(
                batch.advance_address(),
                self.y,
                self.mode,
                self.t,
                self._solver,
                self.y_pre,
                self._p,
                self.slope,
                self._opts,
                self._mask,
                spec,
                action,
                carry,
                out,
                rec_t,
                rec_y,
                rec_m,
                resume,
            )
            if n:
                self._chunks.append((rec_t[:n].copy(), rec_y[:n].copy(), rec_m[:n].copy()))
            if status == batch.STEP_DONE:
                return
            resume = True

    def record(self, capacity: int = 8192) -> None:
        """Keep every accepted step and event point of the following `advance` calls.

        Recording does not change the integration, except that a call with more than
        ``capacity`` records is resumed where its buffer filled, which restarts the step-size
        controller (the trajectory can then differ in its last digits); choose ``capacity``
        above the number of solver steps of one call. ``capacity = 0`` stops recording.
        Read the records with `take_records`.
        """
        if not (isinstance(capacity, int) and capacity >= 0):
            raise ValueError(f"capacity = {capacity!r} must be an integer >= 0")
        if capacity == 0:
            self._rec = (self._none_t, self._none_y, self._none_m)
        else:
            self._rec = (
                np.empty(capacity),
                np.empty((capacity, core.N_Y)),
                np.empty(capacity, dtype=np.int64),
            )

    def take_records(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The records kept since the last call, and forget them.

        Returns:
            (t (n,) in s, y (n, 10) internal states as `y`, mode (n,) contact states), in time
            order; an event appears twice at its time, before and after the switch.
        """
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
            "steps": int(self._solver[2]),
            "rhs_evaluations": int(self._solver[3]),
            "rejected_steps": int(self._solver[4]),
        }
