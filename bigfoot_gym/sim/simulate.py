"""`simulate`: run the hybrid model under a field schedule and return a `Trajectory`.

Both backends run the same loop (`bigfoot_gym.sim.drive.drive`) on their own robot: the
compiled core's `Stepper` or the scipy reference's `ReferenceRobot`.

Units are SI throughout. Positions are reported in the walking-surface frame with +x
forward and up the slope (the platform frame of the derivation turned 180° about its
normal: x = −X, y = −Y); the heading of the robot in that frame is ψ.
"""

from __future__ import annotations

import math

import numpy as np

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.drive import drive
from bigfoot_gym.sim.schedule import NoField
from bigfoot_gym.sim.stepper import Stepper, initial_state
from bigfoot_gym.sim.trajectory import STATE_LABELS, Impacts, Trajectory, build

__all__ = ["STATE_LABELS", "Impacts", "Trajectory", "initial_state", "simulate"]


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
    profile: str | None = None,
    **solver_opts,
) -> Trajectory:
    """Simulate the robot from ``initial`` for ``t_end`` seconds under ``schedule``.

    Args:
        params: model parameters (default `BigFootParams()`, or the profile's).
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
        profile: a model profile's name instead of ``params`` ("paper", "prototype":
            `BigFootParams.profile`).
        **solver_opts: passed to `core.make_opts` (rtol, atol, hmax, fixed_step, ...).

    Returns:
        The `Trajectory`.
    """
    if profile is not None:
        if params is not None:
            raise ValueError(f"give params or profile = {profile!r}, not both")
        params = BigFootParams.profile(profile)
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
    robot = Stepper(params, slope, **solver_opts)
    robot.mask |= core.STOP_FLIGHT  # lift-offs and touchdowns go into the events
    robot.set_state(y, mode)
    if record:
        robot.record(4096, cumulative=True)
    start = (np.array([0.0]), y[None, :].copy(), np.array([mode]))
    schedule.reset()
    log = drive(robot, schedule, t_end, stall_time=stall_time)
    parts = [start, robot.take_records()]
    if not record:
        parts.append((np.array([robot.t]), robot.y[None, :].copy(), np.array([robot.mode])))
    samples = tuple(np.concatenate(c) for c in zip(*parts, strict=True))
    return build(log, samples, params, slope, robot.stats)
