"""Calibration of the model's free parameters to the paper's three simulation targets.

The targets (from the model notes; the paper's other results are kept aside for validation):

1. heel strike, P_L = 22.5 ms, P_Area = 10 ms, φ_m = 60°, ψ_m = 20°, flat ground:
   velocity ≈ 50 mm/s and stride ≈ 8 mm;
2. heel strike, P_L = 40 ms, P_Area = 10 ms: maximum slope ≈ 4.5° (the 0.5° slope ladder);
3. heel strike walks forward on flat ground at every P_L ∈ {5, 22.5, 40} ms, P_Area = 10 ms.

Protocol (`evaluate_targets`), fixed and documented because the structural choices are part of
the calibration: a 22.5 ms heel-strike walk from rest for ``warmup`` seconds gives the running
gait that every measurement continues from, as the paper continues each run from the previous
fixed point. Target 1 is measured over the next 10 s from that state; target 3 runs 10 s at
5 ms and at 40 ms from it (walking = status ok, forward progress and a stance switch within the
last second); target 2 is the slope ladder at 40 ms from it (`slope_ladder`, as ``bigfoot
sweep --warmup-pulse-length 22.5`` runs it).

The free parameters and their bounds (`FREE`) are physically plausible ranges around the
dimension-based estimates: magnet strength K = k_m, the three friction/damping coefficients,
the half hip spacing L, the leg COM position (H_G, L_G), the leg mass (m_A = m_B, the shaft body
takes the rest of 0.3 g) and one scale factor on both bodies' dimension-based inertia diagonals.
The sole radius H_B, g and the fall criteria stay fixed.

The search (`calibrate`) is a seeded elitist evolution strategy in normalised coordinates
(logarithmic for K, friction and inertia scale) that starts from the current defaults, with a
fixed budget of target evaluations run in parallel. Its three best distinct points are then
tested for robustness: each free parameter is moved by ±10 % one at a time and the targets are
re-evaluated; the chosen point minimises cost + `ROBUSTNESS_WEIGHT` × (fraction of perturbed
runs that miss a target). Everything it did is returned as data, and `write_calibration` stores
the result as the package's default parameters (`bigfoot_gym/model/calibration.json`).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from bigfoot_gym.actuation.paper import DEG, PULSE_LENGTHS, REFERENCE
from bigfoot_gym.actuation.schemes import make_scheme
from bigfoot_gym.analysis.executor import LocalExecutor, from_args
from bigfoot_gym.analysis.metrics import gait_metrics
from bigfoot_gym.analysis.sweep import slope_ladder
from bigfoot_gym.analysis.walk import after_last_switch
from bigfoot_gym.model.params import CALIBRATION_FILE, DIMENSION_INERTIAS, BigFootParams
from bigfoot_gym.sim.simulate import simulate

#: Target 1 is measured at `REFERENCE`; target 3 at every pulse length of the paper's grid and
#: target 2 at its longest one (s), all at the reference's field direction and pulse area.
SLOPE_TARGET_PULSE_LENGTH = PULSE_LENGTHS[-1]
#: Robot mass shared by the legs and the shaft body (kg): the prototype's 0.3 g.
TOTAL_MASS = 0.3e-3

#: Target values (SI): velocity (m/s), stride (m), max slope at 40 ms (rad).
TARGETS = {"velocity": 50e-3, "stride": 8e-3, "max_slope": 4.5 * DEG}
#: A target counts as met within these tolerances (relative for 1, absolute for 2).
TOLERANCES = {"velocity": 0.2, "stride": 0.2, "max_slope": 1.0 * DEG}
#: Cost weights of the squared relative residuals and of each pulse length that does not walk.
WEIGHTS = {"velocity": 1.0, "stride": 1.0, "max_slope": 1.0, "walk": 2.0}
ROBUSTNESS_WEIGHT = 1.0
#: A short protocol for smoke tests (`evaluate_targets` keyword arguments); not the calibration.
QUICK_PROTOCOL = {"warmup": 2.0, "duration": 2.0, "ladder_limit": 1.0 * DEG}
ROBUSTNESS_STEP = 0.10

#: Free parameters: (lower, upper bound, scale) in SI; "log" scales search in log space.
FREE: dict[str, tuple[float, float, str]] = {
    "k_m": (1.5e-5, 3.5e-5, "log"),  # 2-4 magnets x ~8e-4 A m^2 x 5-10 mT
    "c_r1": (5e-8, 6e-7, "log"),  # rolling resistance on silicone
    "c_r2": (5e-8, 6e-7, "log"),  # roll / pivot friction
    "c_f1": (1e-8, 2e-7, "log"),  # leg damping ratio ~0.05-0.5
    "L": (2.0e-3, 3.0e-3, "lin"),  # 0.79 mm legs + clearance on a ~4 mm shaft body
    "H_G": (4.0e-3, 7.0e-3, "lin"),  # leg + foot COM below the hip
    "L_G": (2.5e-3, 3.6e-3, "lin"),  # ... and outboard
    "m_leg": (90e-6, 115e-6, "lin"),  # leg + foot; shaft body = 0.3 g - 2 m_leg
    "inertia_scale": (1.0, 2.5, "log"),  # x the dimension-based inertia diagonals
}


def free_values(params: BigFootParams) -> dict[str, float]:
    """The free parameters of a parameter set (the inertia scale read from the shaft's xx)."""
    out = {k: getattr(params, k) for k in ("k_m", "c_r1", "c_r2", "c_f1", "L", "H_G", "L_G")}
    out["m_leg"] = params.m_A
    out["inertia_scale"] = params.I_C_xx / DIMENSION_INERTIAS["I_C_xx"]
    return out


def with_free(params: BigFootParams, values: dict[str, float]) -> BigFootParams:
    """A copy of ``params`` with the free parameters set (validated by `BigFootParams`)."""
    v = dict(values)
    m_leg = v.pop("m_leg")
    scale = v.pop("inertia_scale")
    inertias = {name: scale * value for name, value in DIMENSION_INERTIAS.items()}
    return replace(params, **v, m_A=m_leg, m_B=m_leg, m_C=TOTAL_MASS - 2.0 * m_leg, **inertias)


def _to_unit(values: dict[str, float]) -> np.ndarray:
    """Free values → the unit cube of the search."""
    u = []
    for k, (lo, hi, sc) in FREE.items():
        x = values[k]
        u.append(
            (math.log(x) - math.log(lo)) / (math.log(hi) - math.log(lo))
            if sc == "log"
            else (x - lo) / (hi - lo)
        )
    return np.clip(np.array(u), 0.0, 1.0)


def _from_unit(u: np.ndarray) -> dict[str, float]:
    """Unit cube → free values."""
    out = {}
    for (k, (lo, hi, sc)), x in zip(FREE.items(), np.clip(u, 0.0, 1.0)):
        out[k] = (
            math.exp(math.log(lo) + x * (math.log(hi) - math.log(lo)))
            if sc == "log"
            else lo + x * (hi - lo)
        )
    return out


@dataclass
class TargetValues:
    """What the model gives for the three targets (SI; None where a run did not walk)."""

    velocity: float | None
    stride: float | None
    max_slope: float | None
    walks: dict[str, bool]
    max_roll: float | None
    wall_s: float = 0.0

    @property
    def cost(self) -> float:
        """Weighted squared relative residuals plus a penalty per pulse length not walking."""
        c = WEIGHTS["walk"] * sum(not w for w in self.walks.values())
        for key in ("velocity", "stride"):
            value = getattr(self, key)
            r = 1.0 if value is None else (value - TARGETS[key]) / TARGETS[key]
            c += WEIGHTS[key] * r * r
        ms = 0.0 if self.max_slope is None else self.max_slope
        r = (ms - TARGETS["max_slope"]) / TARGETS["max_slope"]
        return c + WEIGHTS["max_slope"] * r * r

    def met(self) -> dict[str, bool]:
        """Which targets are met within `TOLERANCES`."""

        def rel_ok(key):
            v = getattr(self, key)
            return v is not None and abs(v - TARGETS[key]) <= TOLERANCES[key] * TARGETS[key]

        return {
            "1_velocity_stride": rel_ok("velocity") and rel_ok("stride"),
            "2_max_slope": self.max_slope is not None
            and abs(self.max_slope - TARGETS["max_slope"]) <= TOLERANCES["max_slope"] + 1e-9,
            "3_walks_all": all(self.walks.values()),
        }

    def as_paper_units(self) -> dict:
        """The values in mm/s, mm and degrees, with the cost and which targets are met."""

        def conv(x, f):
            return None if x is None else f * x

        return {
            "velocity_mm_s": conv(self.velocity, 1e3),
            "stride_mm": conv(self.stride, 1e3),
            "max_slope_deg": conv(self.max_slope, 1.0 / DEG),
            "walks": dict(self.walks),
            "max_roll_deg": conv(self.max_roll, 1.0 / DEG),
            "cost": self.cost,
            "met": self.met(),
        }


def _still_walking(tr, duration: float) -> bool:
    """Status ok, forward progress, and a stance switch within the run's last second."""
    if tr.status != "ok" or len(tr.impacts) < 2:
        return False
    if not tr.x[-1] > tr.x[0]:
        return False
    return float(tr.impacts.t[-1]) >= float(tr.t[0]) + duration - 1.0


def evaluate_targets(
    params: BigFootParams,
    *,
    warmup: float = 5.0,
    duration: float = 10.0,
    ladder_limit: float = 10.0 * DEG,
) -> TargetValues:
    """The model's values for the three targets under the calibration protocol (SI)."""
    t0 = time.perf_counter()
    walks = {f"{1e3 * pl:g}": False for pl in PULSE_LENGTHS}
    hs = make_scheme("heel-strike", REFERENCE)
    warm = simulate(params, hs, t_end=warmup)
    state = after_last_switch(warm)
    if warm.status != "ok" or state is None:
        return TargetValues(None, None, None, walks, None, time.perf_counter() - t0)
    hs = make_scheme("heel-strike", REFERENCE)
    tr = simulate(params, hs, t_end=duration, initial=state)
    m = gait_metrics(tr, duration)
    ref = f"{1e3 * REFERENCE.pulse_length:g}"
    walks[ref] = _still_walking(tr, duration)
    velocity = m.velocity if walks[ref] else None
    stride = m.stride if walks[ref] else None
    max_roll = float(np.max(np.abs(tr.state[:, 2])))
    for pl in PULSE_LENGTHS:
        if pl == REFERENCE.pulse_length:
            continue
        sch = make_scheme("heel-strike", replace(REFERENCE, pulse_length=pl))
        trp = simulate(params, sch, t_end=duration, initial=state)
        walks[f"{1e3 * pl:g}"] = _still_walking(trp, duration)
        max_roll = max(max_roll, float(np.max(np.abs(trp.state[:, 2]))))
    lad = slope_ladder(
        params,
        "heel-strike",
        replace(REFERENCE, pulse_length=SLOPE_TARGET_PULSE_LENGTH),
        duration=duration,
        floquet=False,
        initial=state,
        max_slope=ladder_limit,
    )
    return TargetValues(velocity, stride, lad.max_slope, walks, max_roll, time.perf_counter() - t0)


def _evaluate_free(args: tuple[dict, dict, dict]) -> TargetValues | None:
    """Worker: targets of the base parameters with these free values (None if invalid)."""
    base, values, kwargs = args
    try:
        params = with_free(BigFootParams(**base), values)
    except ValueError:
        return None
    return evaluate_targets(params, **kwargs)


def _map(fn: Callable, items: list, jobs):
    """Fn over items in order: ``jobs`` local processes, or an executor (`executor.py`)."""
    executor = LocalExecutor(jobs) if isinstance(jobs, int) else jobs
    return executor.map(fn, items)


def _cost(tv: TargetValues | None) -> float:
    return math.inf if tv is None else tv.cost


def robustness(
    base: BigFootParams,
    values: dict[str, float],
    *,
    step: float = ROBUSTNESS_STEP,
    jobs: int = 1,
    eval_kwargs: dict | None = None,
) -> dict:
    """Targets under ±``step`` changes of each free parameter, one at a time.

    Returns a dict with ``rows`` (parameter, sign, values in paper units, targets met) and
    ``fraction_missed`` (share of perturbed runs that miss at least one target).
    """
    kw = eval_kwargs or {}
    items, labels = [], []
    for k in FREE:
        for sign in (-1.0, 1.0):
            v = dict(values)
            v[k] = values[k] * (1.0 + sign * step)
            items.append((asdict_params(base), v, kw))
            labels.append((k, sign))
    res = _map(_evaluate_free, items, jobs)
    rows, missed = [], 0
    for (k, sign), tv in zip(labels, res):
        if tv is None:
            rows.append({"parameter": k, "change": sign * step, "valid": False})
            missed += 1
            continue
        met = tv.met()
        missed += not all(met.values())
        rows.append({"parameter": k, "change": sign * step, "valid": True, **tv.as_paper_units()})
    return {"step": step, "rows": rows, "fraction_missed": missed / max(1, len(rows))}


def asdict_params(params: BigFootParams) -> dict:
    """The constructor arguments of a parameter set (picklable for worker processes)."""
    return asdict(params)


@dataclass
class CalibrationResult:
    """What `calibrate` did and found."""

    values: dict[str, float]
    targets: TargetValues
    start_values: dict[str, float]
    start_targets: TargetValues
    robustness: dict
    history: list[dict]
    settings: dict
    wall_s: float

    def params(self, base: BigFootParams | None = None) -> BigFootParams:
        """The calibrated parameter set."""
        return with_free(base or BigFootParams(), self.values)

    def residuals(self) -> dict:
        """Model minus target for each target value (paper units), and the walks."""
        t = self.targets.as_paper_units()

        def diff(value, target):
            return None if value is None else value - target

        return {
            "velocity_mm_s": diff(t["velocity_mm_s"], 1e3 * TARGETS["velocity"]),
            "stride_mm": diff(t["stride_mm"], 1e3 * TARGETS["stride"]),
            "max_slope_deg": diff(t["max_slope_deg"], TARGETS["max_slope"] / DEG),
            "walks": t["walks"],
        }

    def as_dict(self) -> dict:
        """JSON-ready record (paper units for the targets, SI for the parameters)."""
        return {
            "values": self.values,
            "targets": self.targets.as_paper_units(),
            "residuals": self.residuals(),
            "start_values": self.start_values,
            "start_targets": self.start_targets.as_paper_units(),
            "robustness": self.robustness,
            "history": self.history,
            "settings": self.settings,
            "wall_s": self.wall_s,
        }


def calibrate(
    base: BigFootParams | None = None,
    *,
    budget: int = 96,
    population: int = 8,
    sigma: float = 0.08,
    seed: int = 0,
    jobs: int | None = None,
    candidates: int = 3,
    eval_kwargs: dict | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> CalibrationResult:
    """Fit the free parameters to the targets, starting from ``base`` (the defaults).

    Args:
        base: start point and the fixed parameters (default `BigFootParams()`).
        budget: number of target evaluations of the search (excluding the robustness runs).
        population: candidates per generation.
        sigma: initial step size in the unit cube of `FREE`.
        seed: seed of the search's random generator.
        jobs: worker processes (default: all cores), or an executor (`executor.py`).
        candidates: how many of the best distinct points get the robustness test (the start
            point is always tested too).
        eval_kwargs: keyword arguments of `evaluate_targets` (protocol durations).
        progress: called as progress(done, total, best_cost) after each generation.
    """
    if budget < 0 or population < 1 or not sigma > 0.0 or candidates < 1:
        raise ValueError("budget >= 0, population >= 1, sigma > 0 and candidates >= 1 required")
    t_start = time.perf_counter()
    base = base or BigFootParams()
    if jobs is None or isinstance(jobs, int):
        jobs = LocalExecutor(jobs)
    kw = eval_kwargs or {}
    bd = asdict_params(base)
    rng = np.random.default_rng(seed)
    start = free_values(base)
    u_best = _to_unit(start)
    start_tv = _evaluate_free((bd, _from_unit(u_best), kw))
    if start_tv is None:
        raise ValueError("the start parameters are invalid")
    archive: list[tuple[float, dict, TargetValues]] = [
        (start_tv.cost, _from_unit(u_best), start_tv)
    ]
    best_cost = start_tv.cost
    history = [{"evaluations": 1, "best_cost": best_cost, "sigma": sigma}]
    done = 0
    total = budget
    while done < budget:
        n = min(population, budget - done)
        us = [np.clip(u_best + sigma * rng.standard_normal(len(FREE)), 0.0, 1.0) for _ in range(n)]
        vals = [_from_unit(u) for u in us]
        res = _map(_evaluate_free, [(bd, v, kw) for v in vals], jobs)
        done += n
        costs = [_cost(tv) for tv in res]
        for c, v, tv in zip(costs, vals, res):
            if tv is not None:
                archive.append((c, v, tv))
        j = int(np.argmin(costs))
        if costs[j] < best_cost:
            best_cost, u_best = costs[j], us[j]
            sigma = min(0.5, sigma * 1.3)
        else:
            sigma = max(0.005, sigma * 0.8)
        history.append({"evaluations": done + 1, "best_cost": best_cost, "sigma": sigma})
        if progress is not None:
            progress(done, total, best_cost)
    archive.sort(key=lambda r: r[0])
    # The start point always competes, so the result never scores worse than the defaults.
    chosen: list[tuple[float, dict, TargetValues]] = [(start_tv.cost, start, start_tv)]
    for c, v, tv in archive:
        if len(chosen) >= candidates + 1:
            break
        u = _to_unit(v)
        if all(np.max(np.abs(u - _to_unit(w))) > 1e-3 for _, w, _ in chosen) and math.isfinite(c):
            chosen.append((c, v, tv))
    scored = []
    for c, v, tv in chosen:
        rob = robustness(base, v, jobs=jobs, eval_kwargs=kw)
        scored.append((c + ROBUSTNESS_WEIGHT * rob["fraction_missed"], c, v, tv, rob))
    scored.sort(key=lambda r: r[0])
    _, _, values, targets, rob = scored[0]
    rob["candidates"] = [
        {"cost": c, "fraction_missed": r["fraction_missed"], "score": s, "is_start": v is start}
        for s, c, v, _, r in scored
    ]
    settings = {
        "budget": budget,
        "population": population,
        "sigma0": history[0]["sigma"],
        "seed": seed,
        "candidates": candidates,
        "robustness_weight": ROBUSTNESS_WEIGHT,
        "protocol": {
            "warmup_s": kw.get("warmup", 5.0),
            "duration_s": kw.get("duration", 10.0),
            "ladder_limit_deg": kw.get("ladder_limit", 10.0 * DEG) / DEG,
            "continuation": "every measurement continues from a 22.5 ms heel-strike gait "
            "walked from rest",
        },
        "free": {k: {"lower": lo, "upper": hi, "scale": sc} for k, (lo, hi, sc) in FREE.items()},
        "targets": {
            "velocity_mm_s": 1e3 * TARGETS["velocity"],
            "stride_mm": 1e3 * TARGETS["stride"],
            "max_slope_deg": TARGETS["max_slope"] / DEG,
            "walks_at_ms": [1e3 * pl for pl in PULSE_LENGTHS],
        },
        "tolerances": {
            "velocity_rel": TOLERANCES["velocity"],
            "stride_rel": TOLERANCES["stride"],
            "max_slope_deg": TOLERANCES["max_slope"] / DEG,
        },
        "weights": dict(WEIGHTS),
        "structure": {
            "H_B": base.H_B,
            "foot_outer": base.foot_outer,
            "pitch_limit": base.pitch_limit,
            "friction_model": base.friction_model,
            "leg_damping": base.leg_damping,
            "field_frame": base.field_frame,
        },
    }
    return CalibrationResult(
        values=values,
        targets=targets,
        start_values=start,
        start_targets=start_tv,
        robustness=rob,
        history=history,
        settings=settings,
        wall_s=time.perf_counter() - t_start,
    )


def write_calibration(result: CalibrationResult, path: Path | str = CALIBRATION_FILE) -> Path:
    """Store a calibration as the package's default parameters (read by `BigFootParams`)."""
    params = result.params()
    fields = ["m_A", "m_B", "m_C", "L", "L_G", "H_G", "k_m", "c_r1", "c_r2", "c_f1"] + list(
        DIMENSION_INERTIAS
    )
    record = {
        "description": "Default parameters fitted by `bigfoot calibrate` to the paper's three "
        "calibration targets (SI units). Regenerate with `bigfoot calibrate`.",
        "parameters": {k: getattr(params, k) for k in fields},
        **result.as_dict(),
    }
    path = Path(path)
    path.write_text(json.dumps(record, indent=1, sort_keys=False) + "\n")
    return path


def run(args) -> int:
    """Carry out the parsed ``calibrate`` command (prints residuals in the paper's units)."""
    from bigfoot_gym.analysis.progress import progress_bar

    if args.budget < 0:
        raise ValueError(f"--budget {args.budget} must be >= 0")
    if args.population < 1:
        raise ValueError(f"--population {args.population} must be >= 1")
    kw = QUICK_PROTOCOL if args.quick else None
    with progress_bar(total=args.budget, desc="calibrate", disable=args.quiet) as bar:
        result = calibrate(
            budget=args.budget,
            population=args.population,
            seed=args.seed,
            jobs=from_args(args),
            eval_kwargs=kw,
            progress=lambda done, total, best: bar.update_to(done, best_cost=f"{best:.4g}"),
        )
    path = None if args.no_write else write_calibration(result, args.out or CALIBRATION_FILE)
    record = result.as_dict()
    if args.json:
        print(json.dumps({**record, "written_to": str(path) if path else None}))
        return 0
    t, s = record["targets"], record["start_targets"]
    r = record["residuals"]

    def fmt(x, spec):
        return "-" if x is None else format(x, spec)

    print(f"{'target':28s} {'paper':>8s} {'start':>8s} {'fitted':>8s} {'residual':>9s}")
    for label, key, paper in (
        ("1 velocity (mm/s), 22.5 ms", "velocity_mm_s", 1e3 * TARGETS["velocity"]),
        ("1 stride (mm), 22.5 ms", "stride_mm", 1e3 * TARGETS["stride"]),
        ("2 max slope (deg), 40 ms", "max_slope_deg", TARGETS["max_slope"] / DEG),
    ):
        print(
            f"{label:28s} {paper:8.2f} {fmt(s[key], '8.2f')} {fmt(t[key], '8.2f')} "
            f"{fmt(r[key], '+9.2f')}"
        )
    walks = ", ".join(f"{k} ms {'yes' if v else 'no'}" for k, v in t["walks"].items())
    print(f"3 walks on flat ground: {walks}")
    roll = fmt(t["max_roll_deg"], ".1f")
    print(f"cost {t['cost']:.4g} (start {s['cost']:.4g}); max roll {roll} deg")
    rob = record["robustness"]
    print(
        f"robustness: {100 * rob['fraction_missed']:.0f} % of the ±{100 * rob['step']:.0f} % "
        "one-at-a-time changes miss a target"
    )
    for row in rob["rows"]:
        if row.get("valid") and not all(row["met"].values()):
            missed = ", ".join(k for k, v in row["met"].items() if not v)
            print(f"  {row['parameter']} {100 * row['change']:+.0f} %: misses {missed}")
    print("fitted parameters (SI): " + ", ".join(f"{k} {v:.4g}" for k, v in result.values.items()))
    print(f"written to {path}" if path else "not written (--no-write)")
    print(f"wall time {result.wall_s:.1f} s")
    return 0
