"""`bigfoot simulate`: one walk under a pulse scheme, reported in the paper's units.

Inputs arrive in ms and degrees; outputs are mm, mm/s, ms and degrees. Velocity and stride
follow the paper's definitions: velocity = forward distance / duration, stride length =
distance / number of steps (stance switches).
"""

from __future__ import annotations

import json
import math
import time

from bigfoot_gym.actuation.schedules import HeelStrikePulse
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim.simulate import simulate


def walk_summary(tr, duration: float) -> dict:
    """Headline numbers of a trajectory in the paper's units."""
    steps = len(tr.impacts)
    x, y = float(tr.x[-1]), float(tr.y[-1])
    return {
        "status": tr.status,
        "reason": tr.reason,
        "duration_s": duration,
        "simulated_s": float(tr.t[-1]),
        "steps": steps,
        "distance_mm": 1e3 * x,
        "lateral_mm": 1e3 * y,
        "velocity_mm_s": 1e3 * x / duration,
        "stride_mm": 1e3 * x / steps if steps else 0.0,
        "final_heading_deg": math.degrees(float(tr.heading[-1])),
        "max_roll_deg": math.degrees(float(abs(tr.state[:, 2]).max())),
    }


def run(args) -> int:
    """Carry out the parsed ``simulate`` command. Returns the exit status."""
    P_L = args.pulse_length * 1e-3
    P_m = args.pulse_area / args.pulse_length
    schedule = HeelStrikePulse(math.radians(args.phi_m), math.radians(args.psi_m), P_m, P_L)
    t0 = time.perf_counter()
    tr = simulate(BigFootParams(), schedule, t_end=args.duration, slope=math.radians(args.slope))
    wall = time.perf_counter() - t0
    out = {
        "scheme": args.scheme,
        "phi_m_deg": args.phi_m,
        "psi_m_deg": args.psi_m,
        "pulse_length_ms": args.pulse_length,
        "pulse_area_ms": args.pulse_area,
        "P_m": P_m,
        "slope_deg": args.slope,
        **walk_summary(tr, args.duration),
        "wall_s": wall,
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(
        f"{args.scheme}: phi_m {args.phi_m:g} deg, psi_m {args.psi_m:g} deg, "
        f"P_L {args.pulse_length:g} ms, P_Area {args.pulse_area:g} ms (P_m {P_m:.3g}), "
        f"slope {args.slope:g} deg"
    )
    print(
        f"status {out['status']} ({out['reason']}); {out['steps']} steps in "
        f"{out['simulated_s']:.3g} s"
    )
    print(
        f"velocity {out['velocity_mm_s']:.2f} mm/s, stride {out['stride_mm']:.2f} mm, "
        f"lateral drift {out['lateral_mm']:.2f} mm, max roll {out['max_roll_deg']:.1f} deg"
    )
    print(f"wall time {wall * 1e3:.0f} ms (including kernel loading)")
    return 0
