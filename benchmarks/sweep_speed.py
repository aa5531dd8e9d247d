"""The paper's whole grid (both schemes, 0.5° ladders, Floquet multipliers at every rung).

Runs the same tasks as ``bigfoot reproduce`` (`bigfoot_gym.analysis.reproduce.grid_tasks`) with
1 worker and with all cores, and prints the wall times and their ratio.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from bigfoot_gym.analysis.reproduce import StudyConfig, run_grid


def run(jobs: tuple[int, ...] | None = None) -> list[dict]:
    """Wall time of the full grid for each worker count (default: 1 and all cores)."""
    cores = os.cpu_count() or 1
    jobs = jobs or tuple(sorted({1, cores}))
    rows = []
    for n in jobs:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            grid, _ = run_grid(StudyConfig(), Path(tmp), n, quiet=True)
            wall = time.perf_counter() - t0
        rungs = sum(len(r["points"]) for r in grid)
        rows.append({"jobs": n, "wall_s": wall, "ladders": len(grid), "rungs": rungs})
    return rows


def report(rows: list[dict]) -> str:
    """One line per worker count, with the speed-up over the first."""
    ref = rows[0]["wall_s"]
    lines = ["grid sweep (both schemes, Floquet at every rung; budget 300 s)"]
    for r in rows:
        lines.append(
            f"  {r['jobs']} worker(s): {r['wall_s']:.1f} s for {r['ladders']} ladders, "
            f"{r['rungs']} rungs ({ref / r['wall_s']:.2f}x vs {rows[0]['jobs']} worker)"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(report(run()))
