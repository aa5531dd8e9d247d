"""Searches behind the stored baselines: the scheme grid and the best constant pulse.

``python -m bigfoot_agents.search --grid --env ID`` evaluates the paper's grid (P_L ∈ {5, 22.5,
40} ms × P_Area ∈ {2, 4, 6, 8, 10} ms, φ_m = 60°, ψ_m = 20°) under both fixed schemes (heel
strike; constant pulse wave with t_off = 60 ms) on one task and stores every score and the best
setting per scheme in ``agents/data/scheme_grid.json``: that choice is what the plain names
``heel-strike`` and ``constant-pulse-wave`` mean on the task.

``python -m bigfoot_agents.search --env ID`` searches the best constant pulse for the task and
stores it in ``agents/data/best_constant.json`` with the settings, seed, budget and score:

1. Search coordinates z ∈ [0, 1]^4 over the action box: φ_m = 90° z0, ψ_m = −90° + 180° z1,
   P_L log-uniform over [1, 300] ms, P_m log-uniform over [0.02, 4] (the box's lower ends of
   P_L and P_m are degenerate, and the paper's settings sit at the box's short-pulse end,
   where a linear grid would have almost no points).
2. A coarse grid of ``levels`` points per coordinate at (i + ½) / levels, plus the paper's 15
   settings, for each trigger (heel strike; period with t_off = 60 ms).
3. Nelder–Mead (scipy, bounded to the unit box, initial simplex steps ½ / levels, at most
   ``maxfev`` evaluations) from each of the ``starts`` best grid points, the trigger held.

The score of a candidate is its evaluation score (`score`) on one episode from reset seed
``seed`` (the environments' default start has no noise, so one episode is the evaluation).
On the path and maze tasks a constant pulse cannot steer: there a candidate is the constant
pulse plus the task's scripted turns (`bigfoot_agents.maneuvers`; for the maze the legs' steps
follow from that pulse's own measured stride), so best-constant is "the best forward pulse for
the paper's maneuver".

Scores (larger is better): Speed, mean speed (mm/s); Uphill, the ladder's steepest rung (deg)
plus 0.45° × the fraction of the next rung's 40 pulses survived (halved when it survived
without net progress), −0.5 when 0° fails, so that plateaus of the ladder still rank; paths,
completion − 0.1 × min(1, mean cross-track error / the task's allowance); Maze, the progress
toward the exit (1 on success) plus, on success, 0.1 × (1 − steps / the step limit).

Both files record the parameter fingerprint of `BigFootParams()` they were computed with; a
policy built from data of other parameters says so (``stale_data`` in its description).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from collections.abc import Callable

import numpy as np

from bigfoot_agents.baselines import (
    BEST_CONSTANT_FILE,
    SCHEME_GRID_FILE,
    SCHEMES,
    Pulse,
    format_setting,
    load_data,
    params_fingerprint,
    pulse_policy,
)
from bigfoot_agents.envs import check_env_id, registered_ids, task_kind
from bigfoot_agents.rollouts import (
    LADDER_PULSES,
    LADDER_STEP_DEG,
    METRIC_NAMES,
    evaluate,
    ladder_rung,
)
from bigfoot_gym.actuation.paper import DEG, GRID_MS, T_OFF_MS
from bigfoot_gym.argtypes import integer

#: Search box in the search coordinates (see the module docstring).
PHI_RANGE_DEG = (0.0, 90.0)
PSI_RANGE_DEG = (-90.0, 90.0)
PULSE_LENGTH_RANGE_MS = (1.0, 300.0)
P_M_RANGE = (0.02, 4.0)
#: Triggers searched, with their environment keyword arguments.
TRIGGERS = {"heel_strike": SCHEMES["heel-strike"], "period": SCHEMES["constant-pulse-wave"]}
#: Default budget.
DEFAULT_LEVELS = 4
DEFAULT_STARTS = 2
DEFAULT_MAXFEV = 80
COMMAND_GRID = "python -m bigfoot_agents.search --grid --env {env}"
COMMAND_BEST = "python -m bigfoot_agents.search --env {env}"


def z_to_pulse(z) -> Pulse:
    """The pulse (SI) at search coordinates z ∈ [0, 1]^4 (clipped into the box)."""
    z = np.clip(np.asarray(z, dtype=float), 0.0, 1.0)
    phi = PHI_RANGE_DEG[0] + z[0] * (PHI_RANGE_DEG[1] - PHI_RANGE_DEG[0])
    psi = PSI_RANGE_DEG[0] + z[1] * (PSI_RANGE_DEG[1] - PSI_RANGE_DEG[0])
    pl = math.exp(
        math.log(PULSE_LENGTH_RANGE_MS[0])
        + z[2] * math.log(PULSE_LENGTH_RANGE_MS[1] / PULSE_LENGTH_RANGE_MS[0])
    )
    pm = math.exp(math.log(P_M_RANGE[0]) + z[3] * math.log(P_M_RANGE[1] / P_M_RANGE[0]))
    return Pulse.from_height(phi * DEG, psi * DEG, pm, pl * 1e-3)


def pulse_to_z(p: Pulse) -> np.ndarray:
    """Inverse of `z_to_pulse`."""
    return np.array(
        [
            (p.phi_m / DEG - PHI_RANGE_DEG[0]) / (PHI_RANGE_DEG[1] - PHI_RANGE_DEG[0]),
            (p.psi_m / DEG - PSI_RANGE_DEG[0]) / (PSI_RANGE_DEG[1] - PSI_RANGE_DEG[0]),
            math.log(1e3 * p.pulse_length / PULSE_LENGTH_RANGE_MS[0])
            / math.log(PULSE_LENGTH_RANGE_MS[1] / PULSE_LENGTH_RANGE_MS[0]),
            math.log(p.P_m / P_M_RANGE[0]) / math.log(P_M_RANGE[1] / P_M_RANGE[0]),
        ]
    )


# ------------------------------------------------------------------------------ scores
def _rung_fraction(policy, slope_deg: float, seed: int) -> float:
    """Fraction of a ladder rung's pulses survived (halved without net progress)."""
    rung = ladder_rung(policy, slope_deg, seed)
    f = rung["pulses"] / LADDER_PULSES
    return f if rung["distance_mm"] > 0.0 else 0.5 * f


def score(result: dict, policy=None) -> float:
    """The search score of an evaluation result (larger is better; see the module docstring).

    ``policy`` is needed on Uphill, for the tie-break rung.
    """
    kind = task_kind(result["env"])
    if kind == "speed":
        return float(result["speed_mm_s"])
    if kind == "uphill":
        ms = result["max_slope_deg"]
        nxt = 0.0 if ms is None else ms + LADDER_STEP_DEG
        f = 0.0 if policy is None or nxt > 30.0 else _rung_fraction(policy, nxt, result["seed"])
        return (-LADDER_STEP_DEG if ms is None else ms) + 0.9 * LADDER_STEP_DEG * f
    if kind == "path":
        import gymnasium as gym

        allowance = 1e3 * gym.spec(result["env"]).kwargs.get("max_cross_track", 0.02)
        ct = min(1.0, result["mean_cross_track_mm"] / allowance)
        return float(result["completion"]) - 0.1 * ct
    bonus = 0.0
    if result["success_rate"] > 0.0:  # among successes, the quicker run
        import gymnasium as gym

        limit = result["max_steps"] or gym.spec(result["env"]).max_episode_steps
        bonus = 0.1 * result["success_rate"] * max(0.0, 1.0 - result["mean_length"] / limit)
    return float(result["progress"]) + bonus


#: Score of a candidate that cannot even be built (a maze plan from a scheme that falls).
WORST = -1.0


def candidate_score(
    env_id: str,
    pulse: Pulse,
    trigger: str,
    seed: int = 0,
    *,
    steer: bool | None = None,
    env_kwargs: dict | None = None,
) -> tuple[float, dict | None]:
    """(score, result) of one constant pulse under one trigger on ``env_id``.

    ``steer`` adds the scripted turns (default: on path and maze tasks).
    """
    kind = task_kind(env_id)
    if steer is None:
        steer = kind in ("path", "maze")
    try:
        policy = pulse_policy(
            env_id,
            pulse,
            TRIGGERS[trigger],
            name="candidate",
            steer=steer,
            env_kwargs=env_kwargs,
        )
        result = evaluate(policy, env_id, episodes=1, seed=seed)
    except ValueError:
        return WORST, None
    return score(result, policy), result


# ------------------------------------------------------------------------------ the grid
def scheme_grid(env_id: str, seed: int = 0, progress: Callable | None = None) -> dict:
    """Scores of the paper's 15 settings under both schemes on ``env_id``, and the best.

    The schemes' action is constant: on path and maze tasks the steering angle stays 0.
    """
    check_env_id(env_id)
    t0 = time.perf_counter()
    out = {}
    for scheme, kw in SCHEMES.items():
        rows = []
        for pl, pa in GRID_MS:
            s, r = candidate_score(env_id, Pulse.paper(pl, pa), kw["trigger"], seed, steer=False)
            rows.append(
                {
                    "pulse_length_ms": pl,
                    "pulse_area_ms": pa,
                    "score": s,
                    "metric": None if r is None else r["metric"],
                    "termination": None if r is None else r["terminations"],
                }
            )
            if progress:
                progress(f"{env_id} {scheme}:{format_setting(pl, pa)} score {s:.4g}")
        best = max(rows, key=lambda r: r["score"])  # first of equals: the grid order
        out[scheme] = {
            "best": {k: best[k] for k in ("pulse_length_ms", "pulse_area_ms", "score", "metric")},
            "results": rows,
        }
    out["metric_name"] = _metric_name(env_id)
    out["seed"] = seed
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def _metric_name(env_id):
    return METRIC_NAMES[task_kind(env_id)]


# ------------------------------------------------------------------------------ best constant
def _round(z) -> np.ndarray:
    """Search coordinates clipped into the box and rounded to 1e-6 (the evaluation cache key)."""
    return np.round(np.clip(np.asarray(z, dtype=float), 0.0, 1.0), 6)


def best_constant(
    env_id: str,
    *,
    levels: int = DEFAULT_LEVELS,
    starts: int = DEFAULT_STARTS,
    maxfev: int = DEFAULT_MAXFEV,
    seed: int = 0,
    progress: Callable | None = None,
) -> dict:
    """Search the best constant pulse for ``env_id`` (see the module docstring)."""
    from scipy.optimize import minimize

    check_env_id(env_id)
    for name, v, lo in (("levels", levels, 1), ("starts", starts, 1), ("maxfev", maxfev, 0)):
        if not (isinstance(v, int) and v >= lo):
            raise ValueError(f"{name} = {v!r} must be an integer >= {lo}")
    t0 = time.perf_counter()
    cache: dict = {}
    n_eval = [0]

    def f(trigger, z):
        key = (trigger, tuple(_round(z)))
        if key not in cache:
            n_eval[0] += 1
            cache[key] = candidate_score(env_id, z_to_pulse(key[1]), trigger, seed)[0]
        return cache[key]

    axis = [(i + 0.5) / levels for i in range(levels)]
    points = [np.array(z) for z in itertools.product(axis, repeat=4)]
    points += [pulse_to_z(Pulse.paper(pl, pa)) for pl, pa in GRID_MS]
    grid = []
    for trigger in TRIGGERS:
        for z in points:
            grid.append((f(trigger, z), trigger, _round(z)))
        if progress:
            top = max(g[0] for g in grid if g[1] == trigger)
            progress(f"{env_id} grid {trigger}: {len(points)} points, best score {top:.4g}")
    grid.sort(key=lambda g: -g[0])
    chosen = []
    for g in grid:
        if len(chosen) == starts:
            break
        if all(g[1] != c[1] or np.max(np.abs(g[2] - c[2])) > 1e-9 for c in chosen):
            chosen.append(g)
    best = max(grid, key=lambda g: g[0])
    refinements = []
    step = 0.5 / levels
    for s0, trigger, z0 in chosen:
        if maxfev == 0:
            break
        simplex = [z0] + [
            np.clip(z0 + step * e * (1 if z0[i] <= 0.5 else -1), 0.0, 1.0)
            for i, e in enumerate(np.eye(4))
        ]
        res = minimize(
            lambda z, t=trigger: -f(t, z),
            z0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * 4,
            options={
                "maxfev": maxfev,
                "initial_simplex": np.array(simplex),
                "xatol": 1e-3,
                "fatol": 1e-4,
            },
        )
        z1 = _round(res.x)
        s1 = f(trigger, z1)
        refinements.append(
            {"trigger": trigger, "start_score": s0, "score": s1, "evaluations": int(res.nfev)}
        )
        if progress:
            progress(f"{env_id} Nelder-Mead from {trigger} score {s0:.4g}: {s1:.4g}")
        if s1 > best[0]:
            best = (s1, trigger, z1)
    s_best, trigger, z = best
    pulse = z_to_pulse(z)
    _, result = candidate_score(env_id, pulse, trigger, seed)
    entry = {
        "trigger": trigger,
        "pulse": pulse.paper_units(),
        "score": s_best,
        "metric_name": _metric_name(env_id),
        "metric": None if result is None else result["metric"],
        "search": {
            "coordinates": "z in [0, 1]^4: phi_m linear over [0, 90] deg, psi_m linear over "
            "[-90, 90] deg, P_L log-uniform over [1, 300] ms, P_m log-uniform over [0.02, 4]",
            "grid_levels": levels,
            "grid": f"{levels}^4 points at (i + 1/2)/{levels} plus the paper's 15 settings, "
            "per trigger",
            "triggers": {"heel_strike": {}, "period": {"t_off_ms": T_OFF_MS}},
            "refine": f"Nelder-Mead (scipy, bounded) from the {starts} best grid points, "
            f"initial steps {step:g}, maxfev {maxfev} each",
            "refinements": refinements,
            "seed": seed,
            "evaluations": n_eval[0],
            "wall_time_s": time.perf_counter() - t0,
        },
    }
    if trigger == "period":
        entry["t_off_ms"] = T_OFF_MS
    if result is not None and "maneuver" in result["description"]:
        entry["maneuver"] = result["description"]["maneuver"]
    return entry


# ------------------------------------------------------------------------------ storing
def store(path, env_id: str, entry: dict, description: str, command: str) -> None:
    """Merge ``entry`` for ``env_id`` into the data file at ``path``."""
    from bigfoot_gym import __version__

    data = load_data(path)
    data["description"] = description
    data["command"] = command
    tasks = data.setdefault("tasks", {})
    entry = {
        **entry,
        "params_fingerprint": params_fingerprint(),
        "bigfoot_gym": __version__,
        "command": command.format(env=env_id),
    }
    tasks[env_id] = entry
    data["tasks"] = dict(sorted(tasks.items()))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


GRID_DESCRIPTION = (
    "The paper's grid (P_L in {5, 22.5, 40} ms x P_Area in {2, 4, 6, 8, 10} ms, phi_m = 60 deg, "
    "psi_m = 20 deg) under the heel-strike scheme and the constant pulse wave (t_off = 60 ms), "
    "one episode from reset seed 'seed' per setting, scored by bigfoot_agents.search.score; 'best' "
    "is the setting that the plain names heel-strike / constant-pulse-wave mean on the task."
)
BEST_DESCRIPTION = (
    "The best constant pulse per task (plus the scripted turns on the path and maze tasks), "
    "found by bigfoot_agents.search.best_constant: a coarse grid over the action box, then "
    "Nelder-Mead; scored by bigfoot_agents.search.score on one episode from reset seed 'seed'."
)


class _Parser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one line on stderr (exit status 2)."""

    def error(self, message: str):  # type: ignore[override]
        """Print ``message`` on one line and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv=None) -> int:
    """``python -m bigfoot_agents.search``: see the module docstring."""
    p = _Parser(
        prog="python -m bigfoot_agents.search",
        description="Search the best constant pulse of a task (default) or evaluate the paper's "
        "scheme grid on it (--grid); the result is merged into agents/data/.",
    )
    p.add_argument("--env", required=True, metavar="ID", help="environment id, or 'all'")
    p.add_argument("--grid", action="store_true", help="the paper's scheme grid instead")
    p.add_argument("--levels", type=integer(1), default=DEFAULT_LEVELS, help="grid points per axis")
    p.add_argument("--starts", type=integer(1), default=DEFAULT_STARTS, help="Nelder-Mead starts")
    p.add_argument(
        "--maxfev", type=integer(1), default=DEFAULT_MAXFEV, help="evaluations per start"
    )
    p.add_argument("--seed", type=integer(0), default=0, help="reset seed of the episodes")
    p.add_argument("--dry-run", action="store_true", help="print the entry, store nothing")
    args = p.parse_args(argv)
    try:
        ids = registered_ids() if args.env == "all" else [args.env]
        for env_id in ids:
            check_env_id(env_id)
        for env_id in ids:

            def say(m):
                print(m, file=sys.stderr, flush=True)

            if args.grid:
                entry = scheme_grid(env_id, seed=args.seed, progress=say)
                target, desc, cmd = SCHEME_GRID_FILE, GRID_DESCRIPTION, COMMAND_GRID
            else:
                entry = best_constant(
                    env_id,
                    levels=args.levels,
                    starts=args.starts,
                    maxfev=args.maxfev,
                    seed=args.seed,
                    progress=say,
                )
                target, desc, cmd = BEST_CONSTANT_FILE, BEST_DESCRIPTION, COMMAND_BEST
            if args.dry_run:
                print(json.dumps({env_id: entry}, indent=1))
            else:
                store(target, env_id, entry, desc, cmd)
                print(f"{env_id}: stored in {target}", file=sys.stderr)
    except ValueError as err:
        print(f"python -m bigfoot_agents.search: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
