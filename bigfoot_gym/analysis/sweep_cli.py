"""`bigfoot sweep`: the slope ladder for one setting or the paper's grid (paper units).

Grid settings run in parallel through `executor` (local worker processes, ``--jobs``, all cores
by default, or Ray with ``--executor ray``), with a progress bar on a terminal's stderr; with
``--out FILE`` each finished setting is appended to FILE as one JSON line, and a rerun with the
same options skips the settings already there (resume).
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

from bigfoot_gym.actuation.paper import GRID_MS, PulseSetting
from bigfoot_gym.analysis.executor import from_args
from bigfoot_gym.analysis.progress import progress_bar
from bigfoot_gym.analysis.sweep import slope_ladder
from bigfoot_gym.analysis.walk import warmup_state
from bigfoot_gym.model.params import BigFootParams


def task_initial(task: dict, params: BigFootParams):
    """The start state of a grid task: its warm-up gait's state, or None (from rest)."""
    if task["warmup_pulse_length_ms"] is None:
        return None
    setting = PulseSetting.from_paper_units(task)
    warmup = replace(setting, pulse_length=task["warmup_pulse_length_ms"] * 1e-3)
    return warmup_state(params, warmup, duration=task["warmup_duration_s"])


def ladder_task(task: dict) -> dict:
    """One grid setting (paper units in and out); runs in a worker process."""
    params = BigFootParams.profile(task.get("profile", "paper"))
    deg = math.radians
    initial = task_initial(task, params)
    lad = slope_ladder(
        params,
        task["scheme"],
        PulseSetting.from_paper_units(task),
        step=deg(task["step_deg"]),
        max_slope=deg(task["slope_limit_deg"]),
        duration=task["duration_s"],
        floquet=task["floquet"],
        paper_floquet=task.get("paper_floquet", False),
        initial=initial,
    )
    return {**task, **lad.as_paper_units()}


def _key(task: dict) -> tuple:
    return tuple(sorted((k, v) for k, v in task.items() if not isinstance(v, (list, dict))))


def _tasks(args) -> list[dict]:
    if args.pulse_length is None:
        grid = list(GRID_MS)
    else:
        grid = [(args.pulse_length, args.pulse_area)]
    return [
        {
            "scheme": args.scheme,
            "phi_m_deg": args.phi_m,
            "psi_m_deg": args.psi_m,
            "pulse_length_ms": pl,
            "pulse_area_ms": pa,
            "t_off_ms": args.t_off,
            "step_deg": args.step,
            "slope_limit_deg": args.max_slope,
            "duration_s": args.duration,
            "floquet": not args.no_floquet,
            "warmup_pulse_length_ms": args.warmup_pulse_length,
            "warmup_duration_s": args.warmup_duration,
            "profile": args.profile,
        }
        for pl, pa in grid
    ]


def _load(path: Path | None, tasks: list[dict]) -> dict:
    """Finished results in the output file, by task key (a resumed run skips them)."""
    done = {}
    if path is None or not path.exists():
        return done
    wanted = {_key(t) for t in tasks}
    for line in path.read_text().splitlines():
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut short by an interrupted run
        task = {k: r.get(k) for k in tasks[0]}
        if _key(task) in wanted:
            done[_key(task)] = r
    return done


def run(args) -> int:
    """Carry out the parsed ``sweep`` command."""
    if args.t_off < 0.0:
        raise ValueError(f"--t-off {args.t_off:g} ms must be >= 0 ms")
    if (args.pulse_length is None) != (args.pulse_area is None):
        raise ValueError("give both --pulse-length and --pulse-area, or neither (the grid)")
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs {args.jobs} must be >= 1")
    tasks = _tasks(args)
    out_path = Path(args.out) if args.out else None
    done = _load(out_path, tasks)
    todo = [t for t in tasks if _key(t) not in done]
    t0 = time.perf_counter()

    def finished(r):
        done[_key({k: r[k] for k in tasks[0]})] = r
        if out_path is not None:
            with out_path.open("a") as f:
                f.write(json.dumps(r) + "\n")
        if not args.json or len(tasks) > 1:
            ms = r["max_slope_deg"]
            print(
                f"[{len(done)}/{len(tasks)}] P_L {r['pulse_length_ms']:5g} ms  P_Area "
                f"{r['pulse_area_ms']:4g} ms  max slope "
                + (f"{ms:4.1f} deg" if ms is not None else "   - ")
                + f"  ({r['stop_reason']})",
                file=sys.stderr if args.json else sys.stdout,
            )

    executor = from_args(args) if todo else None
    with progress_bar(len(tasks), "sweep", disable=len(tasks) == 1) as bar:
        bar.update_to(len(done))
        for _, r in executor.imap_unordered(ladder_task, todo) if todo else ():
            finished(r)
            bar.update_to(len(done))
    wall = time.perf_counter() - t0
    results = [done[_key(t)] for t in tasks]
    if args.json:
        common = {
            k: v for k, v in tasks[0].items() if k not in ("pulse_length_ms", "pulse_area_ms")
        }
        out = {**common, "wall_s": wall}
        if len(results) == 1:
            out.update(results[0])
        else:
            out["grid"] = results
        print(json.dumps(out))
    else:
        print(
            f"wall time {wall:.1f} s ({len(todo)} settings run, {len(tasks) - len(todo)} resumed)"
        )
    return 0
