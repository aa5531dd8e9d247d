"""`bigfoot sweep`: the slope ladder for one setting or the paper's grid (paper units)."""

from __future__ import annotations

import json
import math
import time

from bigfoot_gym.analysis.sweep import slope_ladder
from bigfoot_gym.analysis.walk import warmup_state
from bigfoot_gym.model.params import BigFootParams

PAPER_PULSE_LENGTHS_MS = (5.0, 22.5, 40.0)
PAPER_PULSE_AREAS_MS = (2.0, 4.0, 6.0, 8.0, 10.0)


def run(args) -> int:
    """Carry out the parsed ``sweep`` command."""
    if args.t_off < 0.0:
        raise ValueError(f"--t-off {args.t_off:g} ms must be >= 0 ms")
    if (args.pulse_length is None) != (args.pulse_area is None):
        raise ValueError("give both --pulse-length and --pulse-area, or neither (the grid)")
    if args.pulse_length is None:
        grid = [(pl, pa) for pl in PAPER_PULSE_LENGTHS_MS for pa in PAPER_PULSE_AREAS_MS]
    else:
        grid = [(args.pulse_length, args.pulse_area)]
    params = BigFootParams()
    results = []
    t0 = time.perf_counter()
    for pl, pa in grid:
        initial = None
        if args.warmup_pulse_length is not None:
            initial = warmup_state(
                params,
                math.radians(args.phi_m),
                math.radians(args.psi_m),
                args.warmup_pulse_length * 1e-3,
                pa * 1e-3,
                duration=args.warmup_duration,
            )
        lad = slope_ladder(
            params,
            args.scheme,
            math.radians(args.phi_m),
            math.radians(args.psi_m),
            pl * 1e-3,
            pa * 1e-3,
            t_off=args.t_off * 1e-3,
            step=math.radians(args.step),
            max_slope=math.radians(args.max_slope),
            duration=args.duration,
            floquet=not args.no_floquet,
            initial=initial,
        )
        results.append({"pulse_length_ms": pl, "pulse_area_ms": pa, **lad.as_paper_units()})
        if not args.json:
            r = results[-1]
            ms = r["max_slope_deg"]
            print(
                f"P_L {pl:5g} ms  P_Area {pa:4g} ms  max slope "
                + (f"{ms:4.1f} deg" if ms is not None else "   - ")
                + f"  ({r['stop_reason']})"
            )
    wall = time.perf_counter() - t0
    if args.json:
        out = {
            "scheme": args.scheme,
            "phi_m_deg": args.phi_m,
            "psi_m_deg": args.psi_m,
            "t_off_ms": args.t_off if args.scheme == "constant-pulse-wave" else None,
            "step_deg": args.step,
            "duration_s": args.duration,
            "wall_s": wall,
        }
        if len(results) == 1:
            out.update(results[0])
        else:
            out["grid"] = results
        print(json.dumps(out))
    else:
        print(f"wall time {wall:.1f} s")
    return 0
