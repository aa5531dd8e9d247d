"""Evaluate policies on the tasks: ``bigfoot evaluate`` and the results table.

One evaluator serves baselines (`agents.baselines`) and trained PPO agents: any object with
SB3's ``predict(obs, state, episode_start, deterministic)`` and an ``env_kwargs`` attribute.
Metrics, in the paper's units (the library works in SI):

- Speed: ``speed_mm_s``, the mean over the episodes of distance / episode time (10 s); an
  episode that ends early (a fall) counts the distance it reached. Also ``mean_distance_mm``.
- Uphill: ``max_slope_deg``, the steepest rung of the 0.5° slope ladder walked uphill
  (`bigfoot_gym.envs.metrics.uphill_max_slope`: 40 pulses a rung from rest, up to
  ``ladder_max_deg``, stopping at the first rung that fails); null when even 0° fails. Also
  ``top_rung_speed_mm_s``, the climbing speed over that rung's 40 pulses (a creep of a
  fraction of a millimetre passes a rung), and ``speed_mm_s`` on the episodes' random slopes
  (0–6°).
- Square, Circle, Figure8: ``completion`` (0–1 of the path length, mean over the episodes),
  ``mean_cross_track_mm`` (mean over the episodes), ``max_cross_track_mm`` (the largest).
- Maze: ``success_rate`` (fraction of the episodes that reach an exit) and ``progress`` (the
  fraction of the start's distance to the exit covered, 1 on success).

Every result also holds the episodes, seed, policy (with its description), mean and standard
deviation of the return, mean episode length (steps), the terminations and the wall time.
Episodes reset with seeds ``seed, seed + 1, ...``; the environments' default starting state has
no noise, so a deterministic policy gives the same episode every time unless ``env_kwargs`` add
reset noise or random slopes (Uphill draws its slope from the seed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.baselines import Unavailable, describe, make_policy, task_kind
from bigfoot_gym.argtypes import integer, real

#: Metric name of each task kind.
METRIC_NAMES = {
    "speed": "speed_mm_s",
    "uphill": "max_slope_deg",
    "path": "completion",
    "maze": "success_rate",
}
#: The slope ladder of the Uphill metric (the paper's protocol: 0.5° rungs).
LADDER_STEP_DEG = 0.5
LADDER_PULSES = 40
LADDER_MAX_DEG = 30.0
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
#: Baselines evaluated by ``--all`` (``scripted`` only where the task steers).
ALL_POLICIES = (
    "heel-strike",
    "heel-strike:22.5/10",
    "constant-pulse-wave",
    "scripted",
    "best-constant",
    "ppo",
)


#: A policy that cannot be built for a task (missing stored data or a missing trained agent).
PolicyUnavailable = Unavailable


# ------------------------------------------------------------------------------ PPO agents
class PPOPolicy:
    """A Stable-Baselines3 PPO model, with its VecNormalize observation statistics if saved.

    Attributes:
        name, env_id, env_kwargs, info: as `agents.baselines.Policy`.
    """

    stateful = False

    def __init__(self, name, env_id, model, obs_rms=None, env_kwargs=None, info=None):
        """Wrap a loaded model; ``obs_rms`` is a loaded `VecNormalize` (or None)."""
        self.name = name
        self.env_id = env_id
        self.model = model
        self.vecnormalize = obs_rms
        self.env_kwargs = dict(env_kwargs or {})
        self.info = dict(info or {})

    def make_env(self, **extra):
        """``gym.make(env_id)`` with the agent's keyword arguments."""
        import gymnasium as gym

        return gym.make(self.env_id, **{**self.env_kwargs, **extra})

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's predict, after normalising the observation as in training."""
        obs = np.asarray(observation, dtype=np.float32)
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(obs).astype(np.float32)
        return self.model.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )

    def __call__(self, observation):
        """Memoryless use: the deterministic action."""
        return self.predict(observation)[0]


def _read_config(path: Path, env_id: str) -> dict:
    """``env_kwargs`` of a run's ``config.yml`` (a mapping, or rl-zoo's list of pairs)."""
    try:
        import yaml
    except ModuleNotFoundError as err:
        raise PolicyUnavailable(f"reading {path} needs PyYAML ({err})") from None
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        first = str(err).splitlines()[0]
        raise PolicyUnavailable(f"{path} is not readable YAML: {first}") from None
    if isinstance(data, list) and all(isinstance(p, list) and len(p) == 2 for p in data):
        data = dict(data)
    if not isinstance(data, dict):
        return {}
    if "env_kwargs" not in data and isinstance(data.get(env_id), dict):
        data = data[env_id]
    kw = data.get("env_kwargs") or {}
    if not isinstance(kw, dict):
        raise PolicyUnavailable(f"{path}: env_kwargs must be a mapping")
    return dict(kw)


#: Environment arguments of a run's config that set the training conditions, not the agent's
#: interface: dropped when an agent is loaded, so that it is evaluated on the task as every
#: other policy is (pass them back with ``env_kwargs`` / ``--env-kwargs`` to evaluate there).
TRAINING_CONDITIONS = frozenset(
    {
        "slope_range_deg",
        "curriculum",
        "curriculum_step_deg",
        "curriculum_progress",
        "reset_noise_scale",
        "domain_randomization",
    }
)


def load_ppo(name: str, env_id: str) -> PPOPolicy:
    """``ppo`` (the pretrained agent of ``env_id``) or ``ppo:PATH`` (a model zip or run folder).

    A run folder holds ``model.zip`` and optionally ``vecnormalize.pkl`` and ``config.yml``
    (whose ``env_kwargs``, less the `TRAINING_CONDITIONS`, build the environment); a checkpoint
    or best-model zip finds its statistics and config as ``agents.train.resume_files`` lays
    them out.

    Raises:
        PolicyUnavailable: no such model, SB3 missing, or a model that does not fit the task.
    """
    _, _, arg = name.partition(":")
    path = Path(arg) if arg else PRETRAINED_DIR / env_id
    model_zip = path / "model.zip" if path.is_dir() or not arg else path
    if not model_zip.is_file():
        if not arg:
            raise PolicyUnavailable(
                f"no pretrained PPO agent for {env_id} (agents/pretrained/{env_id}/model.zip "
                "does not exist yet); train one or pass --policy ppo:PATH"
            )
        raise PolicyUnavailable(f"--policy {name}: no model at {model_zip}")
    from agents.train import resume_files  # the one definition of the run-folder layout

    zip_path, vn_path, config = resume_files(path)
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    except ModuleNotFoundError as err:
        raise PolicyUnavailable(
            f"--policy ppo needs stable-baselines3 (pip install -e '.[train]'): {err}"
        ) from None
    env_kwargs = {} if config is None else _read_config(config, env_id)
    trained_in = {k: env_kwargs.pop(k) for k in list(env_kwargs) if k in TRAINING_CONDITIONS}
    import gymnasium as gym

    import bigfoot_gym  # noqa: F401

    try:
        env = gym.make(env_id, **env_kwargs)
    except (TypeError, ValueError) as err:
        raise PolicyUnavailable(
            f"{config}: {env_id} rejects env_kwargs {env_kwargs}: {err}"
        ) from None
    try:
        model = PPO.load(str(zip_path), device="cpu")
    except Exception as err:  # a corrupt or foreign zip: report it on one line
        env.close()
        raise PolicyUnavailable(f"cannot load {zip_path}: {type(err).__name__}: {err}") from None
    for what, ms, es in (
        ("observation", model.observation_space, env.observation_space),
        ("action", model.action_space, env.action_space),
    ):
        if getattr(ms, "shape", None) != getattr(es, "shape", None):
            env.close()
            raise PolicyUnavailable(
                f"{zip_path}: the model's {what} space {ms.shape} does not fit {env_id} {es.shape}"
            )
    vn = None
    if vn_path is not None:
        vn = VecNormalize.load(str(vn_path), DummyVecEnv([lambda: env]))
        vn.training = False
        vn.norm_reward = False
    else:
        env.close()
    info = {
        "model": str(zip_path),
        "vecnormalize": None if vn_path is None else str(vn_path),
        "config": None if config is None else str(config),
        "training_conditions": trained_in,
    }
    return PPOPolicy(name, env_id, model, vn, env_kwargs, info)


def resolve_policy(name: str, env_id: str):
    """A policy by name: a baseline (`agents.baselines.make_policy`), ``ppo`` or ``ppo:PATH``."""
    if name == "ppo" or name.startswith("ppo:"):
        from agents.baselines import check_env_id

        check_env_id(env_id)
        return load_ppo(name, env_id)
    return make_policy(name, env_id)


# ------------------------------------------------------------------------------ evaluation
@dataclass
class Episode:
    """One evaluated episode."""

    ret: float
    length: int
    info: dict
    first_info: dict
    trail: list = field(default_factory=list)


def run_episode(policy, env, seed: int | None, options: dict | None = None) -> Episode:
    """Roll out one episode of ``policy`` in ``env`` (deterministic actions)."""
    obs, info = env.reset(seed=seed, options=options)
    first = dict(info)
    trail = [(info["x"], info["y"])]
    state, start = None, np.ones(1, dtype=bool)
    total, n = 0.0, 0
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, r, term, trunc, info = env.step(action)
        total += float(r)
        n += 1
        trail.append((info["x"], info["y"]))
        if term or trunc:
            return Episode(total, n, dict(info), first, trail)


def ladder_rung(policy, slope_deg: float, seed: int, env_kwargs: dict | None = None) -> dict:
    """One rung of the slope ladder: ``LADDER_PULSES`` pulses from rest on a fixed slope.

    ``env_kwargs`` are added to the policy's environment arguments.

    Returns:
        pulses (survived without termination), termination (or None), distance_mm, time_s.
    """
    env = policy.make_env(**(env_kwargs or {}))
    obs, info = env.reset(seed=seed, options={"slope": slope_deg})
    n, term = 0, False
    for _ in range(LADDER_PULSES):
        obs, _, term, trunc, info = env.step(policy(obs))
        if term:
            break
        n += 1
        if trunc:
            break
    env.close()
    return {
        "pulses": n,
        "termination": info["termination"] if term else None,
        "distance_mm": 1e3 * info["distance"],
        "time_s": info["time"],
    }


def _maze_progress(e: Episode) -> float:
    """Fraction of the start's distance to the exit covered (1 on success)."""
    if e.info["success"]:
        return 1.0
    d0, d1 = e.first_info["exit_distance_mm"], e.info["exit_distance_mm"]
    if not (math.isfinite(d0) and math.isfinite(d1) and d0 > 0.0):
        return 0.0
    return max(0.0, 1.0 - d1 / d0)


def _finite(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def evaluate(
    policy,
    env_id: str,
    *,
    episodes: int = 1,
    seed: int = 0,
    max_steps: int | None = None,
    ladder_max_deg: float = LADDER_MAX_DEG,
    keep_trails: bool = False,
    env_kwargs: dict | None = None,
    ladders: int = 1,
) -> dict:
    """Evaluate ``policy`` on ``env_id``; returns the result dict (JSON-able, no NaN).

    Args:
        policy: a baseline or `PPOPolicy` (or anything with ``predict`` and ``env_kwargs``).
        env_id: registered environment id.
        episodes: number of episodes (>= 1), reset with seeds seed, seed + 1, ...
        seed: first reset seed (>= 0).
        max_steps: cap on the steps of an episode (the registration's limit otherwise).
        ladder_max_deg: top of the Uphill slope ladder (deg).
        keep_trails: add each episode's (x, y) trail (mm) under ``"trails"``.
        env_kwargs: environment arguments added to the policy's (SI units), e.g. reset noise
            or domain randomization for a robustness test; recorded under ``"env_kwargs"``.
        ladders: Uphill: slope ladders, reset with seeds seed, seed + 1, ...; with more than
            one, ``max_slope_deg`` is their mean (a ladder that fails at 0° counts as 0°),
            ``ladder["max_slopes_deg"]`` lists each and ``top_rung_speed_mm_s`` is the first
            ladder's.
    """
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ValueError(f"env_kwargs must be a dict, not {type(env_kwargs).__name__}")
    env_kwargs = dict(env_kwargs or {})
    if not (isinstance(episodes, int) and episodes >= 1):
        raise ValueError(f"episodes = {episodes!r} must be an integer >= 1")
    if not (isinstance(ladders, int) and ladders >= 1):
        raise ValueError(f"ladders = {ladders!r} must be an integer >= 1")
    if not (isinstance(seed, int) and seed >= 0):
        raise ValueError(f"seed = {seed!r} must be an integer >= 0")
    if max_steps is not None and not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"max_steps = {max_steps!r} must be an integer >= 1")
    if not (math.isfinite(ladder_max_deg) and 0.0 <= ladder_max_deg <= 30.0):
        raise ValueError(f"ladder_max_deg = {ladder_max_deg!r} deg must be within [0, 30]")
    kind = task_kind(env_id)
    t0 = time.perf_counter()
    extra = dict(env_kwargs)
    if max_steps is not None:
        extra["max_episode_steps"] = max_steps
    try:
        env = policy.make_env(**extra)
    except TypeError as err:  # an unknown keyword
        raise ValueError(f"{env_id} rejects env_kwargs {env_kwargs}: {err}") from None
    eps = [run_episode(policy, env, seed + i) for i in range(episodes)]
    base = env.unwrapped
    out: dict[str, Any] = {"env": env_id, "policy": policy.name, "description": describe(policy)}
    rets = np.array([e.ret for e in eps])
    if kind == "speed":
        horizon = base.episode_time
        speeds = [1e3 * e.info["distance"] / (horizon or e.info["time"]) for e in eps]
        out["speed_mm_s"] = float(np.mean(speeds))
        out["mean_distance_mm"] = float(np.mean([1e3 * e.info["distance"] for e in eps]))
    elif kind == "uphill":
        from bigfoot_gym.envs.metrics import uphill_max_slope

        if getattr(policy, "stateful", False):
            raise ValueError(
                f"{policy.name} keeps a step count; the slope ladder needs a memoryless policy"
            )
        tops = [
            _finite(
                uphill_max_slope(
                    policy,
                    env_kwargs={**policy.env_kwargs, **env_kwargs},
                    step_deg=LADDER_STEP_DEG,
                    max_deg=ladder_max_deg,
                    steps=LADDER_PULSES,
                    seed=seed + i,
                )
            )
            for i in range(ladders)
        ]
        if ladders == 1 or all(v is None for v in tops):
            out["max_slope_deg"] = tops[0] if ladders == 1 else None
        else:  # a ladder that fails at 0° counts as 0°
            out["max_slope_deg"] = float(np.mean([v or 0.0 for v in tops]))
        out["ladder"] = {
            "step_deg": LADDER_STEP_DEG,
            "pulses_per_rung": LADDER_PULSES,
            "max_deg": ladder_max_deg,
            "ladders": ladders,
            "max_slopes_deg": tops,
        }
        # how well it climbs on its steepest rung (the ladder counts from 1 mm/s); with several
        # ladders, on the first one's (their mean need not be a rung)
        top = None
        if tops[0] is not None:
            rung = ladder_rung(policy, tops[0], seed, env_kwargs)
            top = rung["distance_mm"] / rung["time_s"] if rung["time_s"] > 0 else 0.0
        out["top_rung_speed_mm_s"] = top
        horizon = base.episode_time
        out["speed_mm_s"] = float(
            np.mean([1e3 * e.info["distance"] / (horizon or e.info["time"]) for e in eps])
        )
        out["slopes_deg"] = [math.degrees(e.info["slope"]) for e in eps]
    elif kind == "path":
        out["completion"] = float(np.mean([e.info["completion"] for e in eps]))
        out["mean_cross_track_mm"] = float(np.mean([e.info["mean_cross_track_mm"] for e in eps]))
        out["max_cross_track_mm"] = float(np.max([e.info["max_cross_track_mm"] for e in eps]))
        out["path_length_mm"] = 1e3 * base.path_length
    else:
        out["success_rate"] = float(np.mean([bool(e.info["success"]) for e in eps]))
        prog = [_maze_progress(e) for e in eps]
        out["progress"] = float(np.mean(prog))
    env.close()
    out["metric_name"] = METRIC_NAMES[kind]
    out["metric"] = out[METRIC_NAMES[kind]]
    terms: dict[str, int] = {}
    for e in eps:
        key = e.info["termination"] or "truncated"
        terms[key] = terms.get(key, 0) + 1
    out.update(
        episodes=episodes,
        seed=seed,
        max_steps=max_steps,
        env_kwargs=env_kwargs,
        mean_return=float(rets.mean()),
        std_return=float(rets.std()),
        mean_length=float(np.mean([e.length for e in eps])),
        terminations=terms,
        wall_time_s=time.perf_counter() - t0,
    )
    if keep_trails:
        out["trails"] = [[[1e3 * x, 1e3 * y] for x, y in e.trail] for e in eps]
    return out


def format_metric(result: dict) -> str:
    """The metric of a result in words and paper units."""
    name, v = result["metric_name"], result["metric"]
    if name == "speed_mm_s":
        return f"{v:.1f} mm/s"
    if name == "max_slope_deg":
        return "none (0° fails)" if v is None else f"{v:.1f}°"
    if name == "completion":
        return (
            f"{100 * v:.0f}% (cross-track mean {result['mean_cross_track_mm']:.1f} mm, "
            f"max {result['max_cross_track_mm']:.1f} mm)"
        )
    return f"{100 * v:.0f}% success (progress {100 * result['progress']:.0f}%)"


def _text(result: dict) -> str:
    d = result["description"]
    lines = [f"{result['env']}  policy {result['policy']}"]
    if "setting" in d:
        lines[0] += f" ({d['setting']})"
    if "pulse" in d:
        p = d["pulse"]
        lines.append(
            f"  pulse: phi_m {p['phi_m_deg']:.1f} deg, psi_m {p['psi_m_deg']:.1f} deg, "
            f"P_m {p['P_m']:.3g}, P_L {p['pulse_length_ms']:.3g} ms "
            f"(P_Area {p['pulse_area_ms']:.3g} ms), trigger {d.get('trigger', '?')}"
        )
    lines.append(f"  {result['metric_name']}: {format_metric(result)}")
    terms = ", ".join(f"{k} {v}" for k, v in result["terminations"].items())
    lines.append(
        f"  mean return {result['mean_return']:.2f} over {result['episodes']} episode(s) from "
        f"seed {result['seed']}; mean length {result['mean_length']:.0f} steps; {terms}"
    )
    lines.append(f"  wall time {result['wall_time_s']:.2f} s")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ --all
#: The perturbed conditions of the robustness table of ``--all``: reset noise of half-width
#: 0.05 (rad, rad/s) on the leg angles and rates, and per episode the field constant k_m
#: within ±5 % and the rolling friction and joint damping coefficients within ±10 %.
ROBUSTNESS_KWARGS = {
    "reset_noise_scale": 0.05,
    "domain_randomization": {
        "k_m": (0.95, 1.05),
        "c_r1": (0.9, 1.1),
        "c_r2": (0.9, 1.1),
        "c_f1": (0.9, 1.1),
    },
}
ROBUST_EPISODES = 10


def evaluate_all(
    env_ids: list[str],
    *,
    episodes: int = 1,
    seed: int = 0,
    max_steps: int | None = None,
    ladder_max_deg: float = LADDER_MAX_DEG,
    out_dir: Path = Path("docs"),
    plots: bool = True,
    progress=None,
    robust_episodes: int = ROBUST_EPISODES,
) -> dict:
    """Every baseline (and ppo where present) on each task; writes the table and the plots.

    Then, with ``robust_episodes`` > 0, every policy again over that many episodes under
    `ROBUSTNESS_KWARGS` (on Uphill, as many slope ladders), for the robustness table.

    Results are merged into ``out_dir/results/results.json`` (one entry per task, replaced when
    the task is evaluated again), from which ``out_dir/RESULTS.md`` and the plots under
    ``out_dir/results/`` are regenerated.
    """
    if not (isinstance(robust_episodes, int) and robust_episodes >= 0):
        raise ValueError(f"robust_episodes = {robust_episodes!r} must be an integer >= 0")
    results_dir = out_dir / "results"
    results_dir.mkdir(parents=True, exist_ok=True)
    store_path = results_dir / "results.json"
    store = json.loads(store_path.read_text(encoding="utf-8")) if store_path.exists() else {}
    store.setdefault("tasks", {})
    robust = store.setdefault("robustness", {"tasks": {}})
    for env_id in env_ids:
        kind = task_kind(env_id)
        rows, robust_rows = [], []
        for name in ALL_POLICIES:
            if name == "scripted" and kind not in ("path", "maze"):
                continue
            if progress is not None:
                progress(f"{env_id}: {name}")
            try:
                policy = resolve_policy(name, env_id)
                r = evaluate(
                    policy,
                    env_id,
                    episodes=episodes,
                    seed=seed,
                    max_steps=max_steps,
                    ladder_max_deg=ladder_max_deg,
                    keep_trails=kind in ("path", "maze"),
                )
            except ValueError as err:  # missing data or model; a maze plan of a scheme that falls
                rows.append({"policy": name, "missing": str(err)})
                continue
            if "trails" in r:
                r["trail_mm"] = r.pop("trails")[0]
            rows.append(r)
            if robust_episodes:
                if progress is not None:
                    progress(f"{env_id}: {name}, perturbed")
                try:
                    rr = evaluate(
                        policy,
                        env_id,
                        episodes=robust_episodes,
                        seed=seed,
                        max_steps=max_steps,
                        ladder_max_deg=ladder_max_deg,
                        env_kwargs=ROBUSTNESS_KWARGS,
                        ladders=robust_episodes if kind == "uphill" else 1,
                    )
                except ValueError as err:
                    rr = {"policy": name, "missing": str(err)}
                robust_rows.append(rr)
        store["tasks"][env_id] = rows
        if robust_episodes:
            robust["tasks"][env_id] = robust_rows
        else:
            robust["tasks"].pop(env_id, None)
    store["settings"] = {
        "episodes": episodes,
        "seed": seed,
        "max_steps": max_steps,
        "ladder_max_deg": ladder_max_deg,
    }
    if robust_episodes:
        robust.update(episodes=robust_episodes, seed=seed, env_kwargs=ROBUSTNESS_KWARGS)
    store_path.write_text(json.dumps(store, indent=1) + "\n", encoding="utf-8")
    figures = write_plots(store, results_dir) if plots else []
    (out_dir / "RESULTS.md").write_text(results_markdown(store, figures), encoding="utf-8")
    return store


def _cell(r: dict) -> str:
    if "missing" in r:
        return "missing"
    v = r["metric"]
    name = r["metric_name"]
    if name == "speed_mm_s":
        return f"{v:.1f} mm/s"
    if name == "max_slope_deg":
        return "none" if v is None else f"{v:.1f}°"
    if name == "completion":
        return f"{100 * v:.0f}%"
    return f"{100 * v:.0f}% ({100 * r['progress']:.0f}% progress)"


def _policy_table(tasks: dict, cell) -> list[str]:
    """A Markdown table: a row per policy (in `ALL_POLICIES` order), a column per task."""
    ids = sorted(tasks, key=_task_order)
    names = []
    for env_id in ids:
        names += [r["policy"] for r in tasks[env_id] if r["policy"] not in names]
    order = {n: i for i, n in enumerate(ALL_POLICIES)}
    names.sort(key=lambda n: order.get(n, len(order)))
    out = ["| policy | " + " | ".join(_short(i) for i in ids) + " |", "|---|" + "---|" * len(ids)]
    for n in names:
        cells = []
        for env_id in ids:
            r = next((r for r in tasks[env_id] if r["policy"] == n), None)
            cells.append("–" if r is None else cell(r))
        out.append(f"| `{n}` | " + " | ".join(cells) + " |")
    return out


def results_markdown(store: dict, figures: list[str]) -> str:
    """RESULTS.md from the stored results."""
    tasks = store["tasks"]
    ids = sorted(tasks, key=_task_order)
    s = store.get("settings", {})
    out = [
        "# Results",
        "",
        "Generated by `bigfoot evaluate --all` (do not edit by hand; rerun it). Episodes: "
        f"{s.get('episodes')} per task and policy, reset seeds from {s.get('seed')}"
        + (f", at most {s['max_steps']} steps each" if s.get("max_steps") else "")
        + ". Metrics (paper units): Speed, mean speed over the 10 s episode; Uphill, the "
        "steepest rung of the 0.5° slope ladder walked uphill (40 pulses a rung, from rest; "
        "a rung counts when the robot climbs at 1 mm/s or more without a fall; the per-task "
        "table adds the climbing speed on the top rung); "
        "paths, completion of the path; Maze, success rate. The metrics are defined in "
        "`agents/evaluate.py`, the policies in `agents/baselines.py`.",
        "",
        *_policy_table(tasks, _cell),
    ]
    out += ["", *_targets_markdown(tasks, ids), *_robustness_markdown(store), "## Per task", ""]
    for env_id in ids:
        out += [f"### {env_id}", ""]
        kind = task_kind(env_id)
        extra = {
            "speed": ("distance (mm)", lambda r: f"{r['mean_distance_mm']:.1f}"),
            "uphill": (
                "climb on the top rung / on 0–6° (mm/s)",
                lambda r: f"{_num(r['top_rung_speed_mm_s'])} / {r['speed_mm_s']:.1f}",
            ),
            "path": (
                "cross-track mean / max (mm)",
                lambda r: f"{r['mean_cross_track_mm']:.1f} / {r['max_cross_track_mm']:.1f}",
            ),
            "maze": ("progress", lambda r: f"{100 * r['progress']:.0f}%"),
        }[kind]
        out += [
            f"| policy | setting | metric | {extra[0]} | return | steps | end |",
            "|---|---|---|---|---|---|---|",
        ]
        missing = []
        for r in tasks[env_id]:
            if "missing" in r:
                missing.append(f"- `{r['policy']}`: {r['missing']}")
                continue
            d = r["description"]
            setting = d.get("setting") or _pulse_text(d)
            ends = ", ".join(f"{k} {v}" for k, v in r["terminations"].items())
            out.append(
                f"| `{r['policy']}` | {setting} | {_cell(r)} | {extra[1](r)} | "
                f"{r['mean_return']:.1f} | {r['mean_length']:.0f} | {ends} |"
            )
        if missing:
            out += ["", "Missing:", *missing]
        out.append("")
    if figures:
        out += ["## Figures", ""] + [f"![{f}](results/{f})" for f in figures] + [""]
    return "\n".join(out)


def _targets_markdown(tasks: dict, ids: list[str]) -> list[str]:
    """The pretrained agents against the targets, and against the best constant pulse."""

    def row(env_id, name):
        r = next((r for r in tasks[env_id] if r["policy"] == name), None)
        return None if r is None or "missing" in r or r.get("metric") is None else r

    out = [
        "## The pretrained agents against the targets",
        "",
        "Targets: Uphill at least 1° steeper than the best of the paper's schemes; Speed at least "
        "20 % faster than the best of them; each path completed with a mean cross-track error "
        "at most half the scripted maneuver's; the Maze solved in at least 90 % of the episodes. "
        "The last column compares with the best constant pulse (`best-constant`).",
        "",
        "| task | ppo | target | met | best-constant |",
        "|---|---|---|---|---|",
    ]
    for env_id in ids:
        kind = task_kind(env_id)
        ppo, best = row(env_id, "ppo"), row(env_id, "best-constant")
        paper = [row(env_id, n) for n in ("heel-strike", "constant-pulse-wave")]
        paper = [r["metric"] for r in paper if r is not None]
        scripted = row(env_id, "scripted")
        if kind == "speed" and paper:
            target, goal = f"≥ {1.2 * max(paper):.1f} mm/s", 1.2 * max(paper)
        elif kind == "uphill" and paper:
            target, goal = f"≥ {max(paper) + 1.0:.1f}°", max(paper) + 1.0
        elif kind == "path" and scripted is not None:
            goal = 0.5 * scripted["mean_cross_track_mm"]
            target = f"completed, mean cross-track ≤ {goal:.1f} mm"
        elif kind == "maze":
            target, goal = "success ≥ 90 %", 0.9
        else:
            target, goal = "–", None
        if ppo is None:
            met = "no agent yet"
        elif kind in ("speed", "uphill", "maze"):
            met = "yes" if goal is not None and ppo["metric"] >= goal else "no"
        else:
            ok = ppo["completion"] >= 1.0 and goal is not None
            met = "yes" if ok and ppo["mean_cross_track_mm"] <= goal else "no"
        out.append(
            f"| {_short(env_id)} | {'–' if ppo is None else _cell(ppo)} | {target} | {met} | "
            f"{'–' if best is None else _cell(best)} |"
        )
    return out + [""]


def _robust_cell(r: dict) -> str:
    """`_cell`, with the spread of the ladders, the cross-track error, no maze progress."""
    name = r.get("metric_name")
    if name == "max_slope_deg" and r["metric"] is not None:
        tops = [t or 0.0 for t in r["ladder"]["max_slopes_deg"]]
        return f"{_cell(r)} ({min(tops):.1f}–{max(tops):.1f})"
    if name == "completion":
        return f"{_cell(r)}, {r['mean_cross_track_mm']:.1f} mm"
    if name == "success_rate":
        return f"{100 * r['metric']:.0f}%"
    return _cell(r)


def _robustness_markdown(store: dict) -> list[str]:
    """The table of every policy under the perturbed conditions (empty if none ran)."""
    robust = store.get("robustness") or {}
    tasks = robust.get("tasks") or {}
    if not tasks:
        return []
    kw = robust.get("env_kwargs") or ROBUSTNESS_KWARGS
    dr = ", ".join(f"{k} ×[{lo:g}, {hi:g}]" for k, (lo, hi) in kw["domain_randomization"].items())
    return [
        "## Robustness",
        "",
        f"Every policy again over {robust.get('episodes')} episodes (reset seeds from "
        f"{robust.get('seed')}; on Uphill, as many slope ladders), each starting with uniform "
        f"noise of half-width {kw['reset_noise_scale']:g} rad (rad/s) on the leg angles and "
        f"rates and with the model parameters rescaled per episode: {dr} (`ROBUSTNESS_KWARGS` "
        "in `agents/evaluate.py`). The open-loop baselines act the same whatever happens; the "
        "PPO agents see the state. Cells: Speed, mean speed; Uphill, mean of the ladders' top "
        "rungs (lowest–highest); paths, mean completion and mean cross-track error; Maze, "
        "success rate.",
        "",
        *_policy_table(tasks, _robust_cell),
        "",
    ]


def _num(v, fmt: str = ".1f") -> str:
    return "–" if v is None else format(v, fmt)


def _pulse_text(d: dict) -> str:
    p = d.get("pulse")
    if not p:
        return "–"
    trig = d.get("trigger", "?")
    return (
        f"{p['phi_m_deg']:.0f}°/{p['psi_m_deg']:.0f}°, P_L {p['pulse_length_ms']:.3g} ms, "
        f"P_Area {p['pulse_area_ms']:.3g} ms, {trig}"
    )


def _short(env_id: str) -> str:
    return env_id.removeprefix("BigFoot-").removesuffix("-v0")


def _task_order(env_id: str):
    order = ["Speed", "Uphill", "Square", "Circle", "Figure8", "Maze"]
    s = _short(env_id)
    return (order.index(s) if s in order else len(order), env_id)


def write_plots(store: dict, results_dir: Path) -> list[str]:
    """Trajectories over each path and maze, and speed and slope bars; returns the file names."""
    import matplotlib

    matplotlib.use("Agg")
    import gymnasium as gym
    import matplotlib.pyplot as plt

    files = []
    for env_id, rows in sorted(store["tasks"].items(), key=lambda kv: _task_order(kv[0])):
        kind = task_kind(env_id)
        ok = [r for r in rows if "missing" not in r]
        if not ok:
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        if kind in ("path", "maze"):
            env = gym.make(env_id)
            path, walls = env.unwrapped._render_geometry()  # the env's own drawing hook
            env.close()
            if path is not None:
                ax.plot(1e3 * path[:, 0], 1e3 * path[:, 1], "k--", lw=1.5, label="path")
            for x0, y0, x1, y1 in walls or []:
                ax.add_patch(
                    plt.Rectangle(
                        (1e3 * x0, 1e3 * y0), 1e3 * (x1 - x0), 1e3 * (y1 - y0), color="0.6"
                    )
                )
            for r in ok:
                tr = np.array(r.get("trail_mm") or [[0.0, 0.0]])
                ax.plot(tr[:, 0], tr[:, 1], lw=1.2, label=f"{r['policy']}: {_cell(r)}")
            ax.set_aspect("equal")
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.autoscale_view()
            ax.legend(fontsize=7, loc="best")
        else:
            vals = [0.0 if r["metric"] is None else r["metric"] for r in ok]
            ax.bar(range(len(ok)), vals, color="C0")
            ax.set_xticks(range(len(ok)), [r["policy"] for r in ok], rotation=30, ha="right")
            ax.set_ylabel("speed (mm/s)" if kind == "speed" else "max slope (deg)")
            for i, r in enumerate(ok):
                ax.text(i, vals[i], _cell(r), ha="center", va="bottom", fontsize=8)
        ax.set_title(env_id)
        fig.tight_layout()
        name = f"{_short(env_id).lower()}.png"
        fig.savefig(results_dir / name, dpi=110)
        plt.close(fig)
        files.append(name)
    return files


# ------------------------------------------------------------------------------ command line
def add_evaluate_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``evaluate`` subcommand to the ``bigfoot`` command line."""
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate a baseline or a PPO agent on a task (metrics in paper units)",
        description="Evaluate a policy on a task. Policies: heel-strike[:P_L/P_Area], "
        "constant-pulse-wave[:P_L/P_Area] (P_L and P_Area in ms), scripted[:P_L/P_Area] (path "
        "and maze tasks), best-constant, ppo (the pretrained agent) or ppo:PATH (a model zip "
        "or a run folder). Metrics: Speed mm/s, Uphill the steepest 0.5 deg rung walked, paths "
        "completion and cross-track error in mm, Maze success rate.",
    )
    p.add_argument("--env", metavar="ID", help="environment id, e.g. BigFoot-Speed-v0")
    p.add_argument("--policy", metavar="NAME", help="policy name (see above)")
    p.add_argument(
        "--episodes",
        type=integer(1),
        default=1,
        metavar="N",
        help="episodes per evaluation (default: %(default)s)",
    )
    p.add_argument(
        "--seed", type=integer(0), default=0, metavar="S", help="first reset seed (default: 0)"
    )
    p.add_argument(
        "--max-steps",
        type=integer(1),
        default=None,
        metavar="N",
        help="cap on the steps (pulses) of an episode (default: the registration's limit)",
    )
    p.add_argument(
        "--max-slope",
        type=real("deg", low=0.0, high=30.0),
        default=LADDER_MAX_DEG,
        metavar="DEG",
        help="top of the Uphill slope ladder in degrees (default: %(default)s)",
    )
    p.add_argument(
        "--env-kwargs",
        nargs="*",
        default=None,
        metavar="KEY=VALUE",
        help="environment arguments added to the policy's (SI units; Python literals), e.g. "
        "reset_noise_scale=0.05 or \"domain_randomization={'k_m': (0.95, 1.05)}\"",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument(
        "--all",
        action="store_true",
        help="evaluate every baseline and ppo (where present) on --env or on every task, and "
        "write RESULTS.md and plots under --out-dir",
    )
    p.add_argument(
        "--out-dir",
        default="docs",
        metavar="DIR",
        help="with --all: where RESULTS.md and results/ go (default: %(default)s)",
    )
    p.add_argument("--no-plots", action="store_true", help="with --all: skip the plots")
    p.add_argument(
        "--robust-episodes",
        type=integer(0),
        default=ROBUST_EPISODES,
        metavar="N",
        help="with --all: episodes of each policy under reset noise and parameter "
        "randomization, for the robustness table (0: skip; default: %(default)s)",
    )
    p.set_defaults(handler=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Carry out ``bigfoot evaluate``; usage errors raise ValueError (one line, exit 2)."""
    from agents.baselines import check_env_id, registered_ids
    from agents.train import TrainError, parse_pairs

    try:
        env_kwargs = parse_pairs(getattr(args, "env_kwargs", None), "--env-kwargs")
    except TrainError as err:
        raise ValueError(str(err)) from None
    if args.all:
        if env_kwargs:
            raise ValueError("--all evaluates on the tasks as registered: leave out --env-kwargs")
        if args.policy is not None:
            raise ValueError("--all evaluates every policy: leave out --policy")
        if args.env is not None:
            check_env_id(args.env)
        ids = [args.env] if args.env else registered_ids()
        store = evaluate_all(
            ids,
            episodes=args.episodes,
            seed=args.seed,
            max_steps=args.max_steps,
            ladder_max_deg=args.max_slope,
            out_dir=Path(args.out_dir),
            plots=not args.no_plots,
            robust_episodes=args.robust_episodes,
            progress=None if args.json else lambda m: print(m, file=sys.stderr, flush=True),
        )
        if args.json:
            slim = {
                k: [{kk: vv for kk, vv in r.items() if kk != "trail_mm"} for r in v]
                for k, v in store["tasks"].items()
                if k in ids
            }
            print(json.dumps(slim, indent=2, allow_nan=False))
        else:
            print(f"wrote {Path(args.out_dir) / 'RESULTS.md'}")
        return 0
    if args.env is None or args.policy is None:
        raise ValueError("evaluate needs --env ID and --policy NAME (or --all)")
    check_env_id(args.env)
    policy = resolve_policy(args.policy, args.env)
    result = evaluate(
        policy,
        args.env,
        episodes=args.episodes,
        seed=args.seed,
        max_steps=args.max_steps,
        ladder_max_deg=args.max_slope,
        env_kwargs=env_kwargs,
    )
    print(json.dumps(result, indent=2, allow_nan=False) if args.json else _text(result))
    return 0


__all__ = [
    "ALL_POLICIES",
    "METRIC_NAMES",
    "PPOPolicy",
    "PolicyUnavailable",
    "add_evaluate_parser",
    "evaluate",
    "evaluate_all",
    "load_ppo",
    "resolve_policy",
    "run",
    "run_episode",
]
