"""Simulated seconds per wall second of the numba core and of the scipy reference.

Both run the same 10 s heel-strike gait (the paper's φ_m = 60°, ψ_m = 20°, P_L = 22.5 ms,
P_Area = 10 ms, flat ground, default parameters) at the same tolerances, in one process.
The numba figure is the best of several repeats after a warm-up (compilation excluded);
the reference runs once.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation.schedules import HeelStrikePulse


def _gait():
    return HeelStrikePulse(math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3)


def run(
    duration: float = 10.0,
    repeats: int = 5,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    reference: bool = True,
    params: BigFootParams | None = None,
) -> dict:
    """Measure both backends; returns the figures as a dict."""
    p = params if params is not None else BigFootParams()
    opts = {"rtol": rtol, "atol": atol}
    simulate(p, _gait(), t_end=0.2, **opts)  # warm-up: load or compile the kernels
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        tr = simulate(p, _gait(), t_end=duration, **opts)
        best = min(best, time.perf_counter() - t0)
    out = {
        "friction_model": p.friction_model,
        "duration_s": duration,
        "rtol": rtol,
        "atol": atol,
        "numba_wall_s": best,
        "numba_realtime_x": duration / best,
        "numba_steps": tr.stats["steps"],
        "numba_rhs_evaluations": tr.stats["rhs_evaluations"],
        "numba_velocity_mm_s": 1e3 * tr.x[-1] / duration,
        "impacts": len(tr.impacts),
    }
    if reference:
        t0 = time.perf_counter()
        ref = simulate(p, _gait(), t_end=duration, backend="scipy", **opts)
        wall = time.perf_counter() - t0
        out.update(
            {
                "scipy_wall_s": wall,
                "scipy_realtime_x": duration / wall,
                "scipy_velocity_mm_s": 1e3 * ref.x[-1] / duration,
                "speedup_x": wall / best,
            }
        )
    return out


def report(r: dict) -> str:
    """A short table of the figures."""
    lines = [
        f"core speed: {r['duration_s']:g} s heel-strike gait, friction {r['friction_model']}, "
        f"rtol {r['rtol']:g}, atol {r['atol']:g} ({r['impacts']} impacts)",
        f"  numba  {r['numba_wall_s'] * 1e3:9.1f} ms  {r['numba_realtime_x']:8.0f}x real time  "
        f"({r['numba_steps']} steps, {r['numba_rhs_evaluations']} rhs; "
        f"{r['numba_velocity_mm_s']:.3f} mm/s)",
    ]
    if "scipy_wall_s" in r:
        lines.append(
            f"  scipy  {r['scipy_wall_s'] * 1e3:9.1f} ms  {r['scipy_realtime_x']:8.2f}x real time  "
            f"({r['scipy_velocity_mm_s']:.3f} mm/s)"
        )
        lines.append(f"  ratio  numba is {r['speedup_x']:.0f}x faster than the reference")
    return "\n".join(lines)


def main(argv=None) -> None:
    """Command-line entry: ``python -m benchmarks.core_speed``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time (s)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-reference", action="store_true", help="skip the scipy reference")
    ap.add_argument("--friction-model", choices=["tanh", "coulomb"], default=None)
    a = ap.parse_args(argv)
    p = BigFootParams()
    if a.friction_model:
        p = dataclasses.replace(p, friction_model=a.friction_model)
    print(report(run(a.duration, a.repeats, reference=not a.no_reference, params=p)))


if __name__ == "__main__":
    main()
