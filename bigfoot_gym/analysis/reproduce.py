"""`bigfoot reproduce`: the paper's simulation study from one command.

What it runs (SI inside; the data files and the report use the paper's units):

1. **Calibration targets** (`calibrate.evaluate_targets`) beside the paper's values.
2. **The grid**: both schemes over P_L ∈ {5, 22.5, 40} ms × P_Area ∈ {2, 4, 6, 8, 10} ms,
   φ_m = 60°, ψ_m = 20°, t_off = 60 ms, each through the 0.5° slope ladder with the gait class and
   the largest Floquet multiplier at every rung (the sound estimate; for heel strike also the
   paper's averaged finite-difference estimate). Heel-strike ladders continue from a 22.5 ms
   gait walked from rest (as the calibration does); constant-pulse-wave ladders start from rest,
   since the open-loop wave cannot be synchronised with a running gait.
3. **A Poincaré return map** of a quasi-periodic gait: the first grid rung classified
   quasi-periodic, re-run for longer from the same continuation state (or, if the grid has none,
   the first walking rung that is not period-1, said so in the report).
4. **Regimes**: time histories of the heel-strike scheme in the impact regime (5 ms) and in the
   impulsive regime (40 ms), and of the constant pulse wave (22.5 ms), all at P_Area = 10 ms.
5. **The experiment protocols, simulated**: stride length versus slope at the experimental
   inputs (constant pulse wave, φ_m = 60°, ψ_m = 20°, P_m = 0.33, P_L = 300 ms, t_off = 60 ms),
   and stride length versus input frequency on flat ground with the pulse duration raised in
   10 % steps (P_L = 30 ms · 1.1^k up to 300 ms, same P_m and t_off, each run continuing from the
   previous one; the input frequency is the wave's fundamental 1 / (2 P_L + 2 t_off)).

Results go to ``DIR/study.json`` (grid rows also to ``DIR/grid.jsonl`` as they finish, so an
interrupted run resumes), figures to ``DIR/*.png`` (`figures.py`), and the report with every
finding as numbers to ``docs/REPRODUCTION.md`` (`report.py`). ``--quick`` runs a reduced grid with
short runs, for smoke tests.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from bigfoot_gym.actuation.paper import (
    DEG,
    EXPERIMENT_P_M,
    EXPERIMENT_PULSE_LENGTH_MS,
    PHI_M,
    PHI_M_DEG,
    PSI_M,
    PSI_M_DEG,
    PULSE_AREAS_MS,
    PULSE_LENGTHS_MS,
    REFERENCE,
    REFERENCE_MS,
    SCHEMES,
    SLOPE_STEP_DEG,
    T_OFF_MS,
    PulseSetting,
)
from bigfoot_gym.actuation.schemes import make_scheme
from bigfoot_gym.analysis.calibrate import evaluate_targets
from bigfoot_gym.analysis.classify import classify
from bigfoot_gym.analysis.executor import LocalExecutor, RayExecutor, from_args
from bigfoot_gym.analysis.metrics import gait_metrics
from bigfoot_gym.analysis.progress import progress_bar
from bigfoot_gym.analysis.sweep import slope_ladder
from bigfoot_gym.analysis.sweep_cli import ladder_task, task_initial
from bigfoot_gym.analysis.walk import after_last_switch, section_returns, warmup_state
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim.simulate import simulate

#: The experimental inputs of the paper's uphill test (paper units).
EXPERIMENT = {
    "P_m": EXPERIMENT_P_M,
    "pulse_length_ms": EXPERIMENT_PULSE_LENGTH_MS,
    "t_off_ms": T_OFF_MS,
}


@dataclass(frozen=True)
class StudyConfig:
    """Sizes of the study (paper units: ms, degrees, s)."""

    pulse_lengths_ms: tuple[float, ...] = PULSE_LENGTHS_MS
    pulse_areas_ms: tuple[float, ...] = PULSE_AREAS_MS
    duration_s: float = 10.0
    slope_step_deg: float = SLOPE_STEP_DEG
    slope_limit_deg: float = 15.0
    warmup_s: float = 5.0
    return_map_s: float = 60.0
    regime_s: float = 6.0
    regime_window_s: float = 0.8
    frequency_start_ms: float = 30.0
    frequency_stop_ms: float = 300.0
    frequency_ratio: float = 1.1
    experiment_slope_limit_deg: float = 15.0
    #: the model profile (`BigFootParams.profile`); the paper's study is that of "paper"
    profile: str = "paper"


QUICK = StudyConfig(
    pulse_lengths_ms=REFERENCE_MS[:1],
    pulse_areas_ms=REFERENCE_MS[1:],
    duration_s=2.0,
    slope_limit_deg=1.0,
    warmup_s=2.0,
    return_map_s=4.0,
    regime_s=1.5,
    regime_window_s=0.5,
    frequency_start_ms=200.0,
    frequency_ratio=1.25,
    experiment_slope_limit_deg=0.5,
)


def grid_tasks(cfg: StudyConfig) -> list[dict]:
    """One `ladder_task` per scheme and grid setting."""
    tasks = []
    for scheme in SCHEMES:
        warmup_ms = REFERENCE_MS[0] if scheme == "heel-strike" else None
        for pl in cfg.pulse_lengths_ms:
            for pa in cfg.pulse_areas_ms:
                tasks.append(
                    {
                        "scheme": scheme,
                        "phi_m_deg": PHI_M_DEG,
                        "psi_m_deg": PSI_M_DEG,
                        "pulse_length_ms": pl,
                        "pulse_area_ms": pa,
                        "t_off_ms": T_OFF_MS,
                        "step_deg": cfg.slope_step_deg,
                        "slope_limit_deg": cfg.slope_limit_deg,
                        "duration_s": cfg.duration_s,
                        "floquet": True,
                        "paper_floquet": scheme == "heel-strike",
                        "warmup_pulse_length_ms": warmup_ms,
                        "warmup_duration_s": cfg.warmup_s,
                        "profile": cfg.profile,
                    }
                )
    return tasks


def _task_key(task: dict) -> str:
    return json.dumps({k: task[k] for k in sorted(task)}, sort_keys=True)


#: The package folders whose code decides a grid row.
_CODE_DIRS = ("_generated", "model", "sim", "actuation", "analysis")


def code_hash() -> str:
    """SHA-256 (first 16 hex digits) of the sources that decide a grid row.

    A row of ``grid.jsonl`` is resumed only when it was written by the same code: after a
    change of the model, the simulator or the study, every ladder runs again.
    """
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for d in _CODE_DIRS:
        for path in sorted((root / d).glob("*.py")):
            h.update(f"{d}/{path.name}\0".encode())
            h.update(path.read_bytes())
        for path in sorted((root / d).glob("*.json")):
            h.update(f"{d}/{path.name}\0".encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def run_grid(
    cfg: StudyConfig, out: Path, jobs: int | LocalExecutor | RayExecutor, quiet: bool = False
) -> tuple[list[dict], int]:
    """Run (or resume from ``out/grid.jsonl``, rows of the same `code_hash`) every grid ladder.

    Returns the rows in task order and how many of them were resumed from the file.
    """
    tasks = grid_tasks(cfg)
    path = out / "grid.jsonl"
    code = code_hash()
    done: dict[str, dict] = {}
    if path.exists():
        keys = {_task_key(t) for t in tasks}
        lines = path.read_text().splitlines()
        for line in lines:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # cut short by an interrupted run
            if row.get("code") != code:
                continue  # written by other code
            k = _task_key({key: row.get(key) for key in tasks[0]})
            if k in keys:
                done[k] = {key: v for key, v in row.items() if key != "code"}
        if not done and lines:
            path.unlink()  # nothing to resume: start the file afresh
    todo = [t for t in tasks if _task_key(t) not in done]
    with progress_bar(len(tasks), "grid", disable=quiet) as bar, path.open("a") as f:
        bar.update_to(len(done))

        def finished(row):
            done[_task_key({key: row[key] for key in tasks[0]})] = row
            f.write(json.dumps({**row, "code": code}) + "\n")
            f.flush()
            bar.update_to(len(done))

        executor = LocalExecutor(jobs) if isinstance(jobs, int) else jobs
        for _, row in executor.imap_unordered(ladder_task, todo) if todo else ():
            finished(row)
    return [done[_task_key(t)] for t in tasks], len(tasks) - len(todo)


def _series(tr, window: float) -> dict:
    """The last ``window`` seconds of a run as plain lists (ms, degrees, field P_m)."""
    k = tr.t >= tr.t[-1] - window
    t = tr.t[k]
    pm = np.zeros(len(t))
    fs = tr.field_segments if tr.field_segments is not None else ()
    for t0, t1, P_m, *_ in fs:
        pm[(t >= t0) & (t <= t1)] = np.maximum(pm[(t >= t0) & (t <= t1)], P_m)
    imp = tr.impacts.t[tr.impacts.t >= t[0]] if len(tr.impacts) else np.empty(0)
    return {
        "t_ms": (1e3 * t).tolist(),
        "theta1_deg": np.degrees(tr.state[k, 0]).tolist(),
        "theta2_deg": np.degrees(tr.state[k, 1]).tolist(),
        "phi_deg": np.degrees(tr.state[k, 2]).tolist(),
        "psi_deg": np.degrees(tr.state[k, 3]).tolist(),
        "P_m": pm.tolist(),
        "heel_strikes_ms": (1e3 * imp).tolist(),
    }


def _pulse_change(tr, window: float) -> dict | None:
    """How much the state moves during a pulse (impact vs impulsive regime), last window.

    Mean over pulses of |Δφ| (deg) and |Δφ̇| / max|φ̇| across each pulse, with the share of
    time the field is on.
    """
    fs = tr.field_segments if tr.field_segments is not None else ()
    segs = [s for s in fs if s[2] > 0.0 and s[0] >= tr.t[-1] - window]
    if not segs:
        return None
    dphi, drate = [], []
    scale = float(np.max(np.abs(tr.state[:, 6]))) or 1.0
    on = 0.0
    for t0, t1, *_ in segs:
        a = np.interp(t0, tr.t, tr.state[:, 2]), np.interp(t0, tr.t, tr.state[:, 6])
        b = np.interp(t1, tr.t, tr.state[:, 2]), np.interp(t1, tr.t, tr.state[:, 6])
        dphi.append(abs(b[0] - a[0]) / DEG)
        drate.append(abs(b[1] - a[1]) / scale)
        on += t1 - t0
    return {
        "pulses": len(segs),
        "mean_abs_dphi_deg": float(np.mean(dphi)),
        "mean_rel_dphidot": float(np.mean(drate)),
        "duty": on / window,
    }


def run_regimes(params: BigFootParams, cfg: StudyConfig) -> dict:
    """Time histories of the impact and impulsive regimes (at the reference's P_Area)."""
    warm = warmup_state(params, REFERENCE, cfg.warmup_s)
    short, long, ref = PULSE_LENGTHS_MS[0], PULSE_LENGTHS_MS[-1], REFERENCE_MS[0]
    cases = {
        f"heel-strike {short:g} ms (impact regime)": ("heel-strike", short, warm),
        f"heel-strike {long:g} ms (impulsive regime)": ("heel-strike", long, warm),
        f"constant-pulse-wave {ref:g} ms (impulsive regime)": ("constant-pulse-wave", ref, None),
    }
    out = {}
    for label, (scheme, pl_ms, initial) in cases.items():
        pl = pl_ms * 1e-3
        sch = make_scheme(scheme, replace(REFERENCE, pulse_length=pl))
        tr = simulate(params, sch, t_end=cfg.regime_s, initial=initial)
        m = gait_metrics(tr, cfg.regime_s)
        out[label] = {
            "scheme": scheme,
            "pulse_length_ms": 1e3 * pl,
            "status": tr.status,
            "steps": m.steps,
            "step_period_ms": 1e3 * m.step_period if m.steps >= 2 else None,
            "pulse_change": _pulse_change(tr, cfg.regime_window_s),
            "series": _series(tr, cfg.regime_window_s),
        }
    return out


def run_return_map(params: BigFootParams, grid: list[dict], cfg: StudyConfig) -> dict:
    """Return map of the first quasi-periodic rung (or the first walking non-period-1 one)."""
    pick, why = None, ""
    for want in ("quasi-periodic", None):
        for row in grid:
            for pt in row["points"]:
                walks = pt["status"] == "ok" and pt["steps"] >= 2 and pt["velocity_mm_s"] > 0
                if not walks:
                    continue
                if (want and pt["gait"] == want) or (
                    want is None and pt["gait"] not in ("period-1", "transient", None)
                ):
                    pick = (row, pt)
                    break
            if pick:
                break
        if pick:
            why = "quasi-periodic in the grid" if want else "no quasi-periodic rung in the grid"
            break
    if pick is None:
        return {"found": False, "why": "no walking rung other than period-1 or transient"}
    row, pt = pick
    deg = math.radians
    initial = task_initial(row, params)
    setting = PulseSetting.from_paper_units(row)
    slope = deg(pt["slope_deg"])
    if pt["slope_deg"] > 0.0:
        lad = slope_ladder(
            params,
            row["scheme"],
            setting,
            step=deg(row["step_deg"]),
            max_slope=slope - deg(row["step_deg"]) + 1e-9,
            duration=row["duration_s"],
            floquet=False,
            initial=initial,
        )
        initial = lad.final_state
    sch = make_scheme(row["scheme"], setting)
    tr = simulate(params, sch, t_end=cfg.return_map_s, slope=slope, initial=initial)
    xi, x = section_returns(tr)
    g = classify(xi, x, tr.status) if len(xi) else None
    return {
        "found": True,
        "why": why,
        "scheme": row["scheme"],
        "pulse_length_ms": row["pulse_length_ms"],
        "pulse_area_ms": row["pulse_area_ms"],
        "slope_deg": pt["slope_deg"],
        "grid_gait": pt["gait"],
        "duration_s": cfg.return_map_s,
        "gait": g.label if g is not None else None,
        "gait_detail": g.detail if g is not None else None,
        "returns": len(xi),
        "xi": xi.tolist(),
    }


def _frequency_lengths(cfg: StudyConfig) -> list[float]:
    out, pl = [], cfg.frequency_start_ms
    while pl <= cfg.frequency_stop_ms * (1.0 + 1e-9):
        out.append(pl)
        pl *= cfg.frequency_ratio
    return out


def _experiment_setting(pulse_length: float, P_m: float, t_off: float) -> PulseSetting:
    """The experiments' setting at a pulse length (s): their height P_m and off time t_off (s)."""
    return PulseSetting(PHI_M, PSI_M, pulse_length, P_m * pulse_length, t_off)


def run_experiments(params: BigFootParams, cfg: StudyConfig) -> dict:
    """The two experiment protocols as simulations (constant pulse wave, P_m = 0.33)."""
    P_m, t_off = EXPERIMENT["P_m"], EXPERIMENT["t_off_ms"] * 1e-3
    pl = EXPERIMENT["pulse_length_ms"] * 1e-3
    lad = slope_ladder(
        params,
        "constant-pulse-wave",
        _experiment_setting(pl, P_m, t_off),
        duration=cfg.duration_s,
        max_slope=cfg.experiment_slope_limit_deg * DEG,
        floquet=False,
    )
    slope = lad.as_paper_units()
    rows, state = [], None
    for pl_ms in _frequency_lengths(cfg):
        pl = pl_ms * 1e-3
        sch = make_scheme("constant-pulse-wave", _experiment_setting(pl, P_m, t_off))
        tr = simulate(params, sch, t_end=cfg.duration_s, initial=state)
        m = gait_metrics(tr, cfg.duration_s)
        rows.append(
            {
                "pulse_length_ms": pl_ms,
                "frequency_hz": 1.0 / (2.0 * pl + 2.0 * t_off),
                "status": tr.status,
                "steps": m.steps,
                "stride_mm": 1e3 * m.stride,
                "velocity_mm_s": 1e3 * m.velocity,
            }
        )
        nxt = after_last_switch(tr) if tr.status == "ok" else None
        state = nxt  # a run that took no step or fell restarts the next one from rest
    return {"inputs": dict(EXPERIMENT), "slope_ladder": slope, "frequency": rows}


def run_study(
    out: Path,
    cfg: StudyConfig = StudyConfig(),
    jobs: int | LocalExecutor | RayExecutor | None = None,
    quiet: bool = False,
) -> dict:
    """Run everything and return the study's data (paper units); writes ``out/study.json``.

    ``jobs``: worker processes for the grid (default all cores), or an executor.
    """
    out.mkdir(parents=True, exist_ok=True)
    executor = jobs if not isinstance(jobs, (int, type(None))) else LocalExecutor(jobs)
    params = BigFootParams.profile(cfg.profile)
    wall = {}
    t0 = time.perf_counter()
    if cfg == QUICK:
        targets = evaluate_targets(params, warmup=2.0, duration=2.0, ladder_limit=0.5 * DEG)
    else:
        targets = evaluate_targets(params, warmup=cfg.warmup_s, duration=cfg.duration_s)
    wall["targets_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    grid, resumed = run_grid(cfg, out, executor, quiet)
    wall["grid_s"] = time.perf_counter() - t0
    wall["grid_resumed"] = resumed
    t0 = time.perf_counter()
    return_map = run_return_map(params, grid, cfg)
    regimes = run_regimes(params, cfg)
    experiments = run_experiments(params, cfg)
    wall["rest_s"] = time.perf_counter() - t0
    study = {
        "config": asdict(cfg),
        "quick": cfg == QUICK,
        "params": {row["name"]: row["value"] for row in BigFootParams.describe(params)},
        "targets": targets.as_paper_units(),
        "grid": grid,
        "return_map": return_map,
        "regimes": regimes,
        "experiments": experiments,
        "wall": wall,
        "jobs": executor.jobs,
        "executor": executor.describe(),
    }
    (out / "study.json").write_text(json.dumps(study) + "\n")
    return study


def run(args) -> int:
    """Carry out the parsed ``reproduce`` command."""
    from bigfoot_gym.analysis import figures, report

    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs {args.jobs} must be >= 1")
    paper_profile = args.profile == "paper"
    default_out = args.out is None and not args.quick and paper_profile
    suffix = "" if paper_profile else f"-{args.profile}"
    if args.out:
        out = Path(args.out)
    elif args.quick:
        out = Path("reproduction-quick" + suffix)
    else:
        out = Path("docs/reproduction" if paper_profile else "reproduction" + suffix)
    if args.report:
        report_path = Path(args.report)
    else:
        report_path = Path("docs/REPRODUCTION.md") if default_out else out / "REPRODUCTION.md"
    cfg = replace(QUICK if args.quick else StudyConfig(), profile=args.profile)
    t0 = time.perf_counter()
    study = run_study(out, cfg, from_args(args), quiet=args.quiet)
    files = figures.write_all(study, out)
    report.write(study, files, report_path)
    wall = time.perf_counter() - t0
    summary = {
        "out": str(out),
        "report": str(report_path),
        "figures": [str(f) for f in files],
        "wall_s": wall,
        "targets": study["targets"],
        "max_slopes_deg": {
            f"{r['scheme']} {r['pulse_length_ms']:g}/{r['pulse_area_ms']:g}": r["max_slope_deg"]
            for r in study["grid"]
        },
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {len(files)} figures and study.json to {out}, report {report_path}")
        print(f"wall time {wall:.1f} s", file=sys.stdout)
    return 0
