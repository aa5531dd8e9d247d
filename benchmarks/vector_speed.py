"""Steps per second of N robots: the batched vector env against a SyncVectorEnv, and compile time.

Runs BigFoot-Speed-v0 (heel-strike trigger) with the constant action that replays the paper's
heel-strike scheme (60°, 20°, 22.5 ms, P_Area 10 ms) on every robot, after a warm-up, and prints
robot steps per second of the single environment (``gymnasium.make``), of
``gymnasium.make_vec(..., vectorization_mode="sync")`` and of the batched
``vectorization_mode="vector_entry_point"`` (one parallel numba call per step), with the ratios.
The reference in the same process is the SyncVectorEnv of the same environments.

Compile time: a child process with an empty ``NUMBA_CACHE_DIR`` (the integrator's own cache,
when there is one, copied in, so that only the kernels added for the batched stepping compile
cold) times the first call of each new kernel group, then a second child the same calls with the
cache warm.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import bigfoot_gym  # noqa: F401  (registers the environments)

DEG = math.pi / 180


def _paper_action(env_id: str) -> np.ndarray:
    """The paper's heel-strike pulse as an action of ``env_id`` (steering 0)."""
    env = gym.make(env_id).unwrapped
    a = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    if env.action_space.shape[0] == 5:
        a = np.append(a, np.float32(0.0))
    return a


def _rate(step, n_robots: int, seconds: float) -> float:
    """Robot steps per second of ``step()`` (one call advances ``n_robots``), over ``seconds``."""
    for _ in range(3):
        step()
    calls, t0 = 0, time.perf_counter()
    while True:
        step()
        calls += 1
        wall = time.perf_counter() - t0
        if wall >= seconds:
            return calls * n_robots / wall


def run(
    num_envs: int = 64, seconds: float = 3.0, env_id: str = "BigFoot-Speed-v0", **kwargs
) -> dict:
    """Measure the three ways of stepping; returns steps per second and their ratios."""
    import numba

    a = _paper_action(env_id)
    single = gym.make(env_id, **kwargs)
    single.reset(seed=0)

    def step_single():
        *_, term, trunc, _ = single.step(a)
        if term or trunc:
            single.reset()

    actions = np.tile(a, (num_envs, 1))
    out = {"env_id": env_id, "num_envs": num_envs, "threads": numba.get_num_threads()}
    out["single_steps_per_s"] = _rate(step_single, 1, seconds)
    for mode in ("sync", "vector_entry_point"):
        venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode, **kwargs)
        venv.reset(seed=0)
        out[f"{mode}_steps_per_s"] = _rate(lambda v=venv: v.step(actions), num_envs, seconds)
        venv.close()
    out["batched_vs_sync"] = out["vector_entry_point_steps_per_s"] / out["sync_steps_per_s"]
    out["batched_vs_single"] = out["vector_entry_point_steps_per_s"] / out["single_steps_per_s"]
    out["sync_vs_single"] = out["sync_steps_per_s"] / out["single_steps_per_s"]
    return out


# ----------------------------------------------------------------------------- compile time
_CHILD = r"""
import json, sys, time
t = {}
t0 = time.perf_counter()
from bigfoot_gym.sim.stepper import Stepper
st = Stepper(); st.reset(None); st.advance(0.01, 1.0, 1.0, 0.3)
t["integrator (core.advance; copied cache unless absent)"] = time.perf_counter() - t0
import numpy as np
from bigfoot_gym.envs.maze import MazeEnv
from bigfoot_gym.envs.paths import PathEnv
from bigfoot_gym.envs.tasks import SpeedEnv, UphillEnv
from bigfoot_gym.envs.vector import SpeedVectorEnv
def first(label, make, n_action):
    t0 = time.perf_counter()
    env = make()
    env.reset(seed=0)
    env.step(np.zeros(n_action) if not hasattr(env, "num_envs") else np.zeros((2, n_action)))
    t[label] = time.perf_counter() - t0
first("single env step (pulse_step, observe, settle, progress terms)", SpeedEnv, 4)
first("uphill termination (_backward)", UphillEnv, 4)
first("path projection (_project)", PathEnv, 5)
first("maze geometry (_maze_distances, _maze_obs)", MazeEnv, 5)
first("batched step (pulse_step_batch, parallel)", lambda: SpeedVectorEnv(num_envs=2), 4)
json.dump(t, sys.stdout)
"""


def _cache_subdir(source: Path) -> str:
    """Numba's folder name under NUMBA_CACHE_DIR for the kernels of ``source``."""
    folder = os.path.dirname(os.path.abspath(source))
    return "_".join([os.path.split(folder)[-1], hashlib.sha1(folder.encode()).hexdigest()])


def compile_times() -> dict:
    """Cold and warm first-call times (s) of the new kernels, in child processes."""
    root = Path(bigfoot_gym.__file__).parent
    with tempfile.TemporaryDirectory() as cache:
        for src in (root / "sim" / "core.py", root / "_generated" / "kernels.py"):
            dst = Path(cache) / _cache_subdir(src)
            dst.mkdir(parents=True, exist_ok=True)
            for f in (src.parent / "__pycache__").glob(f"{src.stem}.*.nb[ic]"):
                shutil.copy2(f, dst)
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = []
        for _ in range(2):  # cold, then warm
            res = subprocess.run(
                [sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, check=True
            )
            runs.append(json.loads(res.stdout))
    return {"cold": runs[0], "warm": runs[1]}


def report(r: dict, c: dict | None = None) -> str:
    """A table of the figures."""
    lines = [
        f"vector speed: {r['env_id']}, heel-strike pulse, {r['num_envs']} robots, "
        f"{r['threads']} numba threads (robot steps per second)",
        f"  single env            {r['single_steps_per_s']:9.0f}  1.00x",
        f"  SyncVectorEnv ({r['num_envs']})    {r['sync_steps_per_s']:9.0f}  "
        f"{r['sync_vs_single']:.2f}x",
        f"  batched ({r['num_envs']})          {r['vector_entry_point_steps_per_s']:9.0f}  "
        f"{r['batched_vs_single']:.2f}x",
        f"  ratio  batched is {r['batched_vs_sync']:.2f}x the SyncVectorEnv",
    ]
    if c is not None:
        lines.append("compile time of the new kernels (first call, s): cold / cached")
        for k, cold in c["cold"].items():
            lines.append(f"  {k:62s} {cold:6.2f} / {c['warm'][k]:5.2f}")
        new = [k for k in c["cold"] if not k.startswith("integrator")]
        total = sum(c["cold"][k] for k in new)
        lines.append(
            f"  {'new kernels in all':62s} {total:6.2f} / {sum(c['warm'][k] for k in new):5.2f}"
        )
    return "\n".join(lines)


def main(argv=None) -> None:
    """Command-line entry: ``python -m benchmarks.vector_speed``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=3.0, help="timed wall time per variant")
    ap.add_argument("--env-id", default="BigFoot-Speed-v0")
    ap.add_argument("--trigger", choices=["heel_strike", "period"], default="heel_strike")
    ap.add_argument("--no-compile", action="store_true", help="skip the compile-time children")
    a = ap.parse_args(argv)
    r = run(a.num_envs, a.seconds, a.env_id, trigger=a.trigger)
    print(report(r, None if a.no_compile else compile_times()))


if __name__ == "__main__":
    main()
