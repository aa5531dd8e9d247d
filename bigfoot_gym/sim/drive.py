"""The drive loop: a field schedule commands a robot, the robot advances, the schedule hears.

`drive` is the one loop of command → advance → notify that every run goes through: `simulate`
with either backend, the Poincaré and stroboscopic maps. A *robot* is anything with the
`bigfoot_gym.sim.stepper.Stepper` interface: the compiled core (`Stepper`) or the scipy
reference (`bigfoot_gym.sim.reference.ReferenceRobot`):

- ``y`` (14,), ``mode``, ``t``: the internal state, contact state and time;
- ``advance(t_stop, P_m, phi_m, psi_m) -> str``: integrate with a constant field until
  ``t_stop`` or the first stance switch or double-support switch, and name the event;
- ``y_pre``, ``mode_pre``: the state and contact state just before the last stance switch;
- ``impact_detail()``: the impulse of the ground on the robot at the last stance switch
  (3,): platform-frame components (N·s), the total of both edges for an impact into double
  support;
- ``coil``: the coils' field now (3,; the coils' axes, N·m), which the segments record.

The schedule protocol is `bigfoot_gym.sim.schedule`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from bigfoot_gym.sim import core

#: Run status and reason of each terminal event.
STATUS = {
    "fall": ("fell", "fall"),
    "flight_timeout": (
        "failed",
        "a flight did not land within the max_flight option (under a uniform field the "
        "centre of mass falls back as under gravity: a numerical failure)",
    ),
    "non_finite": ("failed", "non-finite state or singular dynamics"),
    "step_underflow": ("failed", "step size underflow"),
    "too_many_steps": ("failed", "too many steps"),
    "too_many_events": ("failed", "too many events"),
}
#: Events in a row at one instant after which a drive ends as "failed" (it would not end).
MAX_FROZEN_EVENTS = 1000
#: The events a schedule is told of.
SWITCH_EVENTS = ("impact", "double_support_enter", "double_support_exit")
#: The events of flight and sliding (recorded in `DriveLog.events`; not told to a schedule).
FLIGHT_EVENTS = ("lift_off", "touchdown", "slide", "stick")
#: The events that are stance switches (recorded in `DriveLog.impacts`).
STANCE_SWITCHES = ("impact", "double_support_enter")


@dataclass
class DriveLog:
    """What happened in a drive.

    Attributes:
        status: "ok" (reached the end time), "fell", "failed", "stalled", or
            "stopped" (``until`` ended it).
        reason: human-readable detail of the status.
        events: (t, name) of every event that ended an `advance` call and is not a plain
            time-out: stance and double-support switches, lift-offs, touchdowns, slides and
            sticks (where the robot stops on them), and the terminal event.
        impacts: per stance switch (t, pre (8,), post (8,), kind, mode before, mode after,
            impulse (3,), N·s).
        segments: (t_start, t_end, P_m, φ_m, ψ_m, c_x, c_y, c_z) of every segment of one
            field command: its times (s), the command, and the coils' field at its start
            (``robot.coil``, N·m).
    """

    status: str = "ok"
    reason: str = ""
    events: list = field(default_factory=list)
    impacts: list = field(default_factory=list)
    segments: list = field(default_factory=list)

    @property
    def steps(self) -> int:
        """Number of single-to-single-support stance switches ("impact")."""
        return sum(1 for i in self.impacts if i[3] == "impact")


def drive(robot, schedule, t_end: float, *, stall_time: float = math.inf, until=None) -> DriveLog:
    """Run ``robot`` under ``schedule`` from its current time to ``t_end`` (s).

    Args:
        robot: see the module docstring; its state is advanced in place.
        schedule: ``command`` and ``notify`` (the caller resets it).
        t_end: end time (s, absolute).
        stall_time: end with status "stalled" after this long (s) in double support with no
            stance switch.
        until: ``until(event, robot) -> bool``, asked after every switch event (after the
            schedule heard it); True ends the drive with status "stopped".

    Returns:
        The `DriveLog`.
    """
    log = DriveLog(reason=f"reached t_end = {t_end:g} s")
    t_last_switch = robot.t
    frozen = 0  # events in a row that did not move the time
    while robot.t < t_end:
        t = robot.t
        P_m, phi_m, psi_m, t_until = schedule.command(t, robot.y, robot.mode)
        t_stop = min(t_end, t_until)
        if not t_stop > t:
            t_stop = min(t_end, t + 1e-9)
        if robot.mode == core.MODE_DS and math.isfinite(stall_time):
            t_stop = min(t_stop, t_last_switch + stall_time + 1e-12)
        coil = robot.coil
        ev = robot.advance(t_stop, P_m, phi_m, psi_m)
        log.segments.append((t, robot.t, P_m, phi_m, psi_m, coil[0], coil[1], coil[2]))
        frozen = frozen + 1 if robot.t == t else 0
        if frozen > MAX_FROZEN_EVENTS:
            log.status = "failed"
            log.reason = f"{frozen} events without progress in time (Zeno) at t = {robot.t:.6g} s"
            log.events.append((robot.t, ev))
            break
        if ev in STATUS:
            log.status, reason = STATUS[ev]
            log.reason = f"{reason} at t = {robot.t:.6g} s"
            log.events.append((robot.t, ev))
            break
        if ev in FLIGHT_EVENTS:
            log.events.append((robot.t, ev))
        elif ev in SWITCH_EVENTS:
            log.events.append((robot.t, ev))
            if ev in STANCE_SWITCHES:
                log.impacts.append(
                    (
                        robot.t,
                        robot.y_pre[:8].copy(),
                        robot.y[:8].copy(),
                        ev,
                        robot.mode_pre,
                        robot.mode,
                        robot.impact_detail(),
                    )
                )
                t_last_switch = robot.t
            schedule.notify(ev, robot.t, robot.y, robot.mode)
            if until is not None and until(ev, robot):
                log.status, log.reason = "stopped", f"stopped after {ev} at t = {robot.t:.6g} s"
                break
        if robot.mode == core.MODE_DS and robot.t - t_last_switch >= stall_time and robot.t < t_end:
            log.status = "stalled"
            log.reason = f"in double support since t = {t_last_switch:.6g} s"
            break
    return log
