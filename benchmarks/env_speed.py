"""Cost of one environment step (one heel-strike pulse, about 130 ms of robot time).

Runs BigFoot-Speed-v0 with the constant action that replays the paper's heel-strike scheme
(60°, 20°, 22.5 ms, P_Area 10 ms), after a warm-up episode, and prints the median step cost,
steps per second and simulated seconds per wall second. The core alone on the same gait is the
reference printed beside it (`core_speed`).
"""

from __future__ import annotations

import math
import statistics
import time

import gymnasium as gym

import bigfoot_gym  # noqa: F401


def run(episodes: int = 5) -> dict:
    """Measure; returns the figures as a dict."""
    env = gym.make("BigFoot-Speed-v0").unwrapped
    a = env.pulse_to_action(math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3)
    costs, sim_time, wall = [], 0.0, 0.0
    for ep in range(episodes + 1):
        env.reset(seed=ep)
        while True:
            t0 = time.perf_counter()
            *_, term, trunc, info = env.step(a)
            dt = time.perf_counter() - t0
            if ep > 0:  # episode 0 warms up (loads the kernels)
                costs.append(dt)
                wall += dt
                sim_time += info["step_duration"]
            if term or trunc:
                break
    return {
        "median_step_us": 1e6 * statistics.median(costs),
        "steps_per_s": len(costs) / wall,
        "realtime_x": sim_time / wall,
        "steps": len(costs),
    }


def report(r: dict) -> str:
    """One line."""
    return (
        f"env step: BigFoot-Speed-v0, heel-strike pulse: median {r['median_step_us']:.0f} us"
        f", {r['steps_per_s']:.0f} steps/s, {r['realtime_x']:.0f}x real time "
        f"({r['steps']} steps)"
    )


if __name__ == "__main__":
    print(report(run()))
