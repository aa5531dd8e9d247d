"""The result of a run: `Trajectory` and its stance switches, built alike for both backends."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core

STATE_LABELS = ("theta1", "theta2", "phi", "psi", "dtheta1", "dtheta2", "dphi", "dpsi")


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


def build(
    log,
    samples: tuple[np.ndarray, np.ndarray, np.ndarray],
    params: BigFootParams,
    slope: float,
    stats: dict,
    energy: np.ndarray | None = None,
) -> Trajectory:
    """The `Trajectory` of a drive (`bigfoot_gym.sim.drive.DriveLog`) and its samples.

    Args:
        log: what `bigfoot_gym.sim.drive.drive` returned.
        samples: (t (n,), internal states y (n, 10), contact states (n,)).
        params: the model parameters.
        slope: β (rad).
        stats: the backend's counters.
        energy: the energy per sample (J), or None to compute it on first access.
    """
    T, Y, M = samples
    imp = log.impacts
    impacts = Impacts(
        t=np.array([i[0] for i in imp]),
        pre=np.array([i[1] for i in imp]).reshape(-1, 8),
        post=np.array([i[2] for i in imp]).reshape(-1, 8),
        kind=[i[3] for i in imp],
        mode_before=np.array([i[4] for i in imp], dtype=np.int64),
        mode_after=np.array([i[5] for i in imp], dtype=np.int64),
    )
    return Trajectory(
        t=T,
        state=Y[:, :8].copy(),
        x=-Y[:, core.I_X],
        y=-Y[:, core.I_Y],
        mode=M.astype(np.int64),
        energy=energy,
        impacts=impacts,
        events=log.events,
        status=log.status,
        reason=log.reason,
        params=params,
        slope=slope,
        stats=stats,
        field_segments=np.array(log.segments, dtype=float).reshape(-1, 5),
    )
