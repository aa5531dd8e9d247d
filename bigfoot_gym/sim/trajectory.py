"""The result of a run: `Trajectory` and its stance switches, built alike for both backends."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core

STATE_LABELS = ("theta1", "theta2", "phi", "psi", "dtheta1", "dtheta2", "dphi", "dpsi")


@dataclass
class Impacts:
    """Stance switches: times (s), pre- and post-switch states (k x 8), kinds, impulses.

    ``kind`` is "impact" (single -> single support) or "double_support_enter".
    ``mode_before``/``mode_after`` are contact-state codes (`core.MODE_NAMES`: a, b, ds, ...).
    ``impulse`` (k x 3) is the impulse of the ground on the robot of each switch (N·s;
    platform-frame X, Y, Z components, Z along the surface normal; the total of both edges
    for an impact into double support), from the impact map that produced ``post``.
    """

    t: np.ndarray
    pre: np.ndarray
    post: np.ndarray
    kind: list[str]
    mode_before: np.ndarray
    mode_after: np.ndarray
    impulse: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))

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
            y = obj.internal_states()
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
        mode: contact state per sample (0..5 = a..f, 6 = ds, 7 = flight, 8..13 = sliding
            on the geometry of a..f; `MODE_NAMES`).
        energy: total mechanical energy T + V (J); computed on first access.
        impacts: stance switches (see `Impacts`).
        events: list of (t, name) of every event that ended a segment.
        status: "ok" (reached t_end), "fell", "stalled" or "failed".
        reason: human-readable detail of the status.
        params, slope: the inputs.
        stats: solver counters (steps, rhs evaluations).
        field_segments: (n, 8) segments of one field command: t_start, t_end (s), P_m, φ_m,
            ψ_m (rad), and the coils' field at the start (3, the coils' axes, N·m); `field`
            holds the field vector per sample.
        backend: "numba" (the compiled core) or "scipy" (the reference) made it; the contact
            forces below are evaluated by the same backend.
        base: (N, 4) the internal base slots Z (m), Ẋ, Ẏ, Ż (m/s) of each sample, states in
            flight (Ẋ, Ẏ also sliding) and 0 where the contact determines them (X = −x, so
            Ẋ = −ẋ); see `z` and `airborne` for what a user reads.

    Contact forces (computed on first access from the recorded states, by the backend's own
    dynamics, with the field of each sample, `field`: that of its segment, `segment_of_samples`;
    at a field switch the state before it has the old field and the state an event left
    there, such as the state right after a stance switch, the new one):

    - `contact_force` (N, 3): the ground's force on the robot (newtons; platform frame, Z
      along the surface normal; in double support the total of both edges);
    - `normal_force` (N,): its normal component (newtons);
    - `friction_ratio` (N,): |F_t| / F_z, the friction coefficient that the no-slip rolling
      contact needs (nan where F_z <= 0; in double support the ratio of the totals, which
      each edge may exceed).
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
    backend: str = "numba"
    base: np.ndarray | None = None

    MODE_NAMES = core.MODE_NAMES

    def internal_states(self) -> np.ndarray:
        """The internal states y (N, 14) of the samples (`bigfoot_gym.sim.layout`)."""
        y = np.zeros((len(self.t), core.N_Y))
        y[:, :8] = self.state
        y[:, core.I_X] = -self.x
        y[:, core.I_Y] = -self.y
        if self.base is not None:
            y[:, core.N_YC :] = self.base
        return y

    @property
    def airborne(self) -> np.ndarray:
        """Whether each sample is in flight (N,), bool."""
        return self.mode == core.MODE_FLIGHT

    @property
    def airtime(self) -> float:
        """Time spent in flight (s): the sum of the sample intervals that start in flight."""
        if len(self.t) < 2:
            return 0.0
        return float(np.sum(np.diff(self.t)[self.airborne[:-1]]))

    @cached_property
    def z(self) -> np.ndarray:
        """Height of the shaft centre above the walking surface per sample (N,), in metres."""
        out = np.empty(len(self.t))
        core.base_heights(self.internal_states(), self.mode, self.params.to_array(), out)
        return out

    @cached_property
    def field(self) -> np.ndarray:
        """The field vector on the magnets per sample (N, 3; platform frame, N·m).

        k_m P j_m of each sample's segment (`segment_of_samples`), lagging the command where
        the coils have a cut-off (`bigfoot_gym.sim.field.segment_fields`).
        """
        seg = self.field_segments
        if seg is None or len(seg) == 0:
            seg = np.array([[0.0, np.inf, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
        seg = np.ascontiguousarray(seg, dtype=float)
        index = segment_of_samples(self.t, seg[:, 1])
        B = np.empty((len(self.t), 3))
        core.segment_fields(self.t, index, seg, self.params.to_array(), self.slope, B)
        return B

    @cached_property
    def contact_force(self) -> np.ndarray:
        """Ground force on the robot per sample (N, 3), in newtons; see the class docstring."""
        y = self.internal_states()
        if self.backend == "scipy":
            from bigfoot_gym.sim import reference

            return reference.contact_forces(self.params, self.slope, y, self.mode, self.field)
        F = np.empty((len(self.t), 3))
        core.contact_forces(y, self.mode, self.field, self.params.to_array(), self.slope, F)
        return F

    @property
    def normal_force(self) -> np.ndarray:
        """Normal force of the ground on the robot per sample (N,), in newtons (total in ds)."""
        return self.contact_force[:, 2]

    @property
    def friction_ratio(self) -> np.ndarray:
        """|F_t| / F_z per sample (N,): the friction coefficient no-slip rolling needs.

        nan where F_z <= 0 (or where the dynamics failed).
        """
        F = self.contact_force
        N = F[:, 2]
        ft = np.sqrt(F[:, 0] * F[:, 0] + F[:, 1] * F[:, 1])  # as the step kernels compute it
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(N > 0.0, ft / np.where(N > 0.0, N, 1.0), np.nan)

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


def segment_of_samples(t: np.ndarray, t_end: np.ndarray) -> np.ndarray:
    """The constant-field segment of each sample (index into ``t_end``, the segments' ends).

    A sample belongs to the first segment that ends at or after its time, which recorded
    it, except the last of several samples at the time a segment ends: that is the state an
    event left there (after an impact, say), from which the next segment starts.
    """
    m = len(t_end)
    index = np.minimum(np.searchsorted(t_end, t, side="left"), m - 1)
    if len(t) > 1:
        repeated = np.zeros(len(t), dtype=bool)
        repeated[1:] = t[1:] == t[:-1]
        last = np.ones(len(t), dtype=bool)
        last[:-1] = t[:-1] != t[1:]
        index += repeated & last & (t == t_end[index]) & (index < m - 1)
    return index


def build(
    log,
    samples: tuple[np.ndarray, np.ndarray, np.ndarray],
    params: BigFootParams,
    slope: float,
    stats: dict,
    energy: np.ndarray | None = None,
    backend: str = "numba",
) -> Trajectory:
    """The `Trajectory` of a drive (`bigfoot_gym.sim.drive.DriveLog`) and its samples.

    Args:
        log: what `bigfoot_gym.sim.drive.drive` returned.
        samples: (t (n,), internal states y (n, 14), contact states (n,)).
        params: the model parameters.
        slope: β (rad).
        stats: the backend's counters.
        energy: the energy per sample (J), or None to compute it on first access.
        backend: "numba" or "scipy": whose dynamics evaluate the contact forces.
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
        impulse=np.array([i[6] for i in imp], dtype=float).reshape(-1, 3),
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
        field_segments=np.array(log.segments, dtype=float).reshape(-1, 8),
        backend=backend,
        base=Y[:, core.N_YC :].copy() if Y.shape[1] == core.N_Y else None,
    )
