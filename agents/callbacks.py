"""Training callbacks (stable-baselines3 `BaseCallback` subclasses) and episode metrics.

The Big Foot environments report their task metrics in the step ``info`` (SI units):
``speed`` (m/s, mean forward speed since the reset), ``distance`` (m), ``termination`` and, for
some tasks, ``completion`` (0-1) or ``success``. `episode_metrics` turns the last ``info`` of an
episode into paper units (mm/s, mm); `EpisodeMetricsCallback` logs their means over finished
training episodes and `InfoEvalCallback` adds them to every evaluation (``evaluations.npz``,
``evaluations.csv`` and the logger's ``eval/`` keys).
"""

from __future__ import annotations

import csv
import os
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv, sync_envs_normalization

#: Terminations that count as losing the robot (a fall, a numerical failure).
LOST = ("fell", "failed")


def episode_metrics(info: dict[str, Any]) -> dict[str, float]:
    """Task metrics of a finished episode from its last ``info``, in paper units.

    Returns:
        ``speed_mm_s`` (mm/s) and ``distance_mm`` (mm) when the info has them, ``lost`` (1.0
        when the episode ended by a fall, lift-off or numerical failure, else 0.0), and
        ``completion`` (0-1) and ``success`` (0/1) where the task reports them.
    """
    out: dict[str, float] = {}
    if "speed" in info:
        out["speed_mm_s"] = 1e3 * float(info["speed"])
    if "distance" in info:
        out["distance_mm"] = 1e3 * float(info["distance"])
    out["lost"] = 1.0 if info.get("termination") in LOST else 0.0
    if "completion" in info:
        out["completion"] = float(info["completion"])
    if "success" in info:
        out["success"] = float(bool(info["success"]))
    return out


def mean_metrics(episodes: list[dict[str, float]]) -> dict[str, float]:
    """Mean of each metric over the episodes that report it."""
    keys = sorted({k for e in episodes for k in e})
    return {k: float(np.mean([e[k] for e in episodes if k in e])) for k in keys}


def evaluate_with_metrics(
    model, env: VecEnv, n_episodes: int, deterministic: bool = True
) -> tuple[list[float], list[int], list[dict[str, float]]]:
    """Run ``n_episodes`` evaluation episodes on ``env`` (Monitor-wrapped).

    Returns:
        The returns, the lengths (steps) and the `episode_metrics` of each episode.
    """
    episodes: list[dict[str, float]] = []

    def collect(locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        # evaluate_policy counts an episode when Monitor's "episode" entry appears
        if locals_["done"] and "episode" in locals_["info"]:
            episodes.append(episode_metrics(locals_["info"]))

    rewards, lengths = evaluate_policy(
        model,
        env,
        n_eval_episodes=n_episodes,
        deterministic=deterministic,
        return_episode_rewards=True,
        callback=collect,
    )
    return [float(r) for r in rewards], [int(n) for n in lengths], episodes


class EpisodeMetricsCallback(BaseCallback):
    """Log the task metrics of finished training episodes at the end of every rollout.

    Keys ``rollout/ep_<metric>_mean`` (`episode_metrics`: speed in mm/s, distance in mm, the
    fraction of episodes lost, completion and success where reported) over the last
    ``window`` episodes, like SB3's ``rollout/ep_rew_mean``; plus ``rollout/step_duration_ms``,
    the mean simulated duration of a step (one pulse) during the rollout.
    """

    def __init__(self, window: int = 100, verbose: int = 0):
        """Keep the metrics of the last ``window`` episodes."""
        super().__init__(verbose)
        self.episodes: deque[dict[str, float]] = deque(maxlen=window)
        self._durations: list[float] = []

    def _on_step(self) -> bool:
        for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
            if "step_duration" in info:
                self._durations.append(float(info["step_duration"]))
            if done:
                self.episodes.append(episode_metrics(info))
        return True

    def _on_rollout_end(self) -> None:
        if self.episodes:
            for k, v in mean_metrics(list(self.episodes)).items():
                self.logger.record(f"rollout/ep_{k}_mean", v)
        if self._durations:
            self.logger.record("rollout/step_duration_ms", 1e3 * float(np.mean(self._durations)))
            self._durations = []


class InfoEvalCallback(EvalCallback):
    """`EvalCallback` that also records the task metrics of every evaluation episode.

    Besides SB3's ``evaluations.npz`` (``timesteps``, ``results``, ``ep_lengths``) it stores one
    array per metric (``speed_mm_s``, ``distance_mm``, ``lost``, ...; evaluations × episodes)
    in the same file, appends a row of means to ``evaluations.csv`` in ``log_dir``, logs
    ``eval/mean_<metric>`` and, with ``best_model_save_path``, saves the VecNormalize statistics
    beside ``best_model.zip`` as ``best_vecnormalize.pkl``. The evaluation environment must be
    wrapped like the training one (Monitor, and VecNormalize with ``training=False`` when the
    training env is normalized); its statistics are synchronised before each evaluation. With
    ``eval_seed`` the evaluation environment is reseeded before every evaluation, so that each
    one replays the same episodes (same slopes, same noise) and evaluations compare.
    """

    def __init__(
        self,
        eval_env: VecEnv,
        *,
        log_dir: str | os.PathLike,
        eval_seed: int | None = None,
        **kwargs,
    ):
        """Arguments as `EvalCallback`; ``log_dir`` receives the npz and csv files."""
        self.log_dir = Path(log_dir)
        self.eval_seed = eval_seed
        super().__init__(eval_env, log_path=str(self.log_dir), **kwargs)
        self._episodes: list[dict[str, float]] = []
        self.metric_history: list[list[dict[str, float]]] = []
        self.csv_path = self.log_dir / "evaluations.csv"

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        if locals_["done"] and "episode" in locals_["info"]:
            self._episodes.append(episode_metrics(locals_["info"]))
            if len(self._episodes) == self.n_eval_episodes:
                # the last episode of this evaluation: log now, so that the parent's dump
                # writes these keys at the evaluation's own timestep
                for k, v in mean_metrics(self._episodes).items():
                    self.logger.record(f"eval/mean_{k}", v)

    def _on_step(self) -> bool:
        n_before = len(self.evaluations_timesteps)
        best_before = self.best_mean_reward
        self._episodes = []
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0 and self.eval_seed is not None:
            self.eval_env.seed(self.eval_seed)
        keep_going = super()._on_step()
        if len(self.evaluations_timesteps) > n_before:
            self._after_evaluation(best_improved=self.best_mean_reward > best_before)
        return keep_going

    def _after_evaluation(self, best_improved: bool) -> None:
        self.metric_history.append(list(self._episodes))
        keys = sorted({k for ev in self.metric_history for e in ev for k in e})
        arrays = {
            k: np.array([[e.get(k, np.nan) for e in ev] for ev in self.metric_history])
            for k in keys
        }
        np.savez(
            self.log_path,
            timesteps=self.evaluations_timesteps,
            results=self.evaluations_results,
            ep_lengths=self.evaluations_length,
            **arrays,
        )
        self._write_csv()
        if best_improved and self.best_model_save_path is not None:
            vec_normalize = self.model.get_vec_normalize_env()
            if vec_normalize is not None:
                vec_normalize.save(os.path.join(self.best_model_save_path, "best_vecnormalize.pkl"))

    def _write_csv(self) -> None:
        keys = sorted({k for ev in self.metric_history for e in ev for k in e})
        header = ["timesteps", "mean_reward", "std_reward", "mean_ep_length"]
        header += [f"mean_{k}" for k in keys]
        with open(self.csv_path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            for t, r, n, ev in zip(
                self.evaluations_timesteps,
                self.evaluations_results,
                self.evaluations_length,
                self.metric_history,
                strict=True,
            ):
                means = mean_metrics(ev)
                row = [int(t), float(np.mean(r)), float(np.std(r)), float(np.mean(n))]
                row += [means.get(k, float("nan")) for k in keys]
                w.writerow(row)

    def evaluate_now(self, n_episodes: int) -> tuple[list[float], list[int], list[dict]]:
        """One evaluation outside the schedule (the final one), with synchronised statistics."""
        if self.model.get_vec_normalize_env() is not None:
            sync_envs_normalization(self.training_env, self.eval_env)
        if self.eval_seed is not None:
            self.eval_env.seed(self.eval_seed)
        return evaluate_with_metrics(self.model, self.eval_env, n_episodes, self.deterministic)


__all__ = [
    "LOST",
    "EpisodeMetricsCallback",
    "InfoEvalCallback",
    "episode_metrics",
    "evaluate_with_metrics",
    "mean_metrics",
]
