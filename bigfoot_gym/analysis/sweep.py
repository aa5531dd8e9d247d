"""The paper's slope protocol: raise the slope in 0.5° steps until the gait is lost.

Each run starts on a 0° slope; after it, the slope is raised by one step
(`bigfoot_gym.actuation.paper.SLOPE_STEP`) and the walk goes on
from where the previous run left it (continuation, as the paper continues from the previous
fixed point): the next run starts from the state right after the previous run's last stance
switch, which is where the heel-strike scheme starts a pulse. The ladder stops when the robot
walks backward or loses locomotion (falls, lifts off, stalls, or takes no step). The maximum
slope is the steepest one on which it still walked forward.

SI inside (rad, s); `as_paper_units` reports degrees, mm, mm/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from bigfoot_gym.actuation.paper import SLOPE_STEP, PulseSetting
from bigfoot_gym.actuation.schemes import make_scheme
from bigfoot_gym.analysis.metrics import gait_metrics
from bigfoot_gym.analysis.poincare import PoincareMap, floquet_paper
from bigfoot_gym.analysis.walk import (
    after_last_switch,
    classify_run,
    heel_strike_floquet,
    wave_floquet,
)
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim.simulate import simulate


@dataclass
class SlopePoint:
    """One rung of the ladder."""

    slope: float
    status: str
    gait: str | None
    velocity: float
    stride: float
    steps: int
    max_floquet: float | None
    paper_floquet: float | None = None

    @property
    def walks_forward(self) -> bool:
        """Kept walking forward: ran to the end, stepped, and progressed."""
        return self.status == "ok" and self.steps >= 2 and self.velocity > 0.0

    def as_paper_units(self) -> dict:
        """The point in degrees, mm and mm/s."""
        return {
            "slope_deg": math.degrees(self.slope),
            "status": self.status,
            "gait": self.gait,
            "max_floquet": self.max_floquet,
            "paper_floquet": self.paper_floquet,
            "velocity_mm_s": 1e3 * self.velocity,
            "stride_mm": 1e3 * self.stride,
            "steps": self.steps,
        }


@dataclass
class SlopeLadder:
    """Result of `slope_ladder`."""

    points: list[SlopePoint] = field(default_factory=list)
    stop_reason: str = ""
    #: State (10,) right after the last stance switch of the last rung that walked forward
    #: (where a continuation would start); None if no rung did.
    final_state: object = None

    @property
    def max_slope(self) -> float | None:
        """Steepest slope (rad) walked forward before the ladder stopped (None if none)."""
        ok = [pt.slope for pt in self.points if pt.walks_forward]
        return max(ok) if ok else None

    def as_paper_units(self) -> dict:
        """The ladder in degrees, mm and mm/s."""
        ms = self.max_slope
        return {
            "max_slope_deg": math.degrees(ms) if ms is not None else None,
            "stop_reason": self.stop_reason,
            "points": [pt.as_paper_units() for pt in self.points],
        }


def slope_ladder(
    params: BigFootParams,
    scheme: str,
    setting: PulseSetting,
    *,
    step: float = SLOPE_STEP,
    max_slope: float = math.radians(30.0),
    duration: float = 10.0,
    floquet: bool = True,
    paper_floquet: bool = False,
    initial=None,
) -> SlopeLadder:
    """Run the paper's slope protocol for one setting of the scheme (SI arguments).

    Args:
        params: model parameters.
        scheme: "heel-strike" or "constant-pulse-wave".
        setting: field direction, pulse and off time (the constant pulse wave's).
        step: slope increment (rad, the paper's 0.5°).
        max_slope: stop there at the latest (rad).
        duration: simulated time per rung (s).
        floquet: compute the largest Floquet multiplier of each rung's fixed point (heel strike)
            or periodic wave state (constant pulse wave).
        paper_floquet: also the paper's finite-difference estimate (average over δ of the
            largest multiplier, `floquet_paper`) at heel-strike fixed points.
        initial: start state of the first rung (None: upright at rest).
    """
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"step = {step!r} rad must be positive")
    out = SlopeLadder()
    state = initial
    k = 0
    while True:
        slope = k * step
        if slope > max_slope + 1e-12:
            out.stop_reason = "reached max_slope"
            break
        sch = make_scheme(scheme, setting)
        tr = simulate(params, sch, t_end=duration, slope=slope, initial=state)
        m = gait_metrics(tr, duration)
        g = classify_run(tr)
        fp = None
        paper = None
        if floquet and tr.status == "ok" and m.steps >= 4:
            fresh = make_scheme(scheme, setting)
            if scheme == "heel-strike":
                fp = heel_strike_floquet(params, fresh, tr, slope)
                if fp is not None and paper_floquet and not math.isfinite(params.coil_cutoff_hz):
                    pm = PoincareMap(fresh, params, slope)
                    paper = floquet_paper(pm, fp.xi).average
                    paper = paper if math.isfinite(paper) else None
            else:
                fp = wave_floquet(params, fresh, tr, slope)
        pt = SlopePoint(
            slope,
            tr.status,
            g.label if g is not None else None,
            m.velocity,
            m.stride,
            m.steps,
            fp.max_multiplier if fp is not None else None,
            paper,
        )
        out.points.append(pt)
        if tr.status != "ok":
            out.stop_reason = f"lost locomotion ({tr.status}) at {math.degrees(slope):g} deg"
            break
        if m.steps < 2:
            out.stop_reason = f"no steps at {math.degrees(slope):g} deg"
            break
        if m.velocity <= 0.0:
            out.stop_reason = f"walked backward at {math.degrees(slope):g} deg"
            break
        state = after_last_switch(tr)
        out.final_state = state
        k += 1
    return out
