"""Cost of one environment step (one heel-strike pulse, about 130 ms of robot time).

Runs BigFoot-Speed-v0 (no wrappers, ``render_mode=None``) with the constant action that replays
the paper's heel-strike scheme (60°, 20°, 22.5 ms, P_Area 10 ms), after a warm-up episode, and
prints the median step cost, steps per second and simulated seconds per wall second. The
reference in the same process is the integrator itself: a second pass times the
`BigFootEnv._step_robot` call of each step (the numba step: pulse, off segment, events), which
splits the median step into the core and the Python shell around it. Last, the cost of a frame with
``render_mode="rgb_array_list"``. Then `random_pulses`: the cost of steps under random actions
(early training) and the share of it in long steps, most of which end in double support; and
`uniform_random`: uniform random actions over the default ranges, the cost per step (mean) and
the share of the time by contact state visited; `camera`: the heel-strike step with the
environment's camera on (`camera_fps`) against the same env without it, interleaved; and
`profiles`: the heel-strike step under the "prototype" model profile against the "paper" one.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from bigfoot_gym.envs.tasks import SpeedEnv
from bigfoot_gym.sim import core


def _episodes(env, action, episodes: int, seed0: int = 0) -> tuple[list[float], float]:
    """Per-step wall times (s) and the simulated time (s) of ``episodes`` episodes."""
    costs, sim_time = [], 0.0
    for ep in range(episodes):
        env.reset(seed=seed0 + ep)
        while True:
            t0 = time.perf_counter()
            *_, term, trunc, info = env.step(action)
            costs.append(time.perf_counter() - t0)
            sim_time += info["step_duration"]
            if term or trunc:
                break
    return costs, sim_time


def run(episodes: int = 5, render_steps: int = 10) -> dict:
    """Measure; returns the figures as a dict (times in µs unless named otherwise)."""
    env = SpeedEnv()
    a = env.pulse_to_action(math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3)
    _episodes(env, a, 1)  # warm-up (loads the kernels)
    costs, sim_time = _episodes(env, a, episodes, seed0=1)
    wall = sum(costs)
    out = {
        "median_step_us": 1e6 * statistics.median(costs),
        "steps_per_s": len(costs) / wall,
        "realtime_x": sim_time / wall,
        "steps": len(costs),
    }
    # the same steps again, with every integrator call timed
    core_time = [0.0]

    def timed_stepper(env):
        pulse = env._step_robot

        def wrapper(*args):
            t0 = time.perf_counter()
            pulse(*args)
            core_time[0] += time.perf_counter() - t0

        env._step_robot = wrapper

    step_costs, core_costs = [], []
    timed_stepper(env)  # once: a wrapper per episode would nest and count the core again
    for ep in range(episodes):
        env.reset(seed=1 + ep)
        while True:
            core_time[0] = 0.0
            t0 = time.perf_counter()
            *_, term, trunc, _ = env.step(a)
            step_costs.append(time.perf_counter() - t0)
            core_costs.append(core_time[0])
            if term or trunc:
                break
    # the integrator's share, against the steps of the same (timed) pass
    out["median_timed_step_us"] = 1e6 * statistics.median(step_costs)
    out["median_core_us"] = 1e6 * statistics.median(core_costs)
    out["median_shell_us"] = 1e6 * statistics.median(
        [s - c for s, c in zip(step_costs, core_costs, strict=True)]
    )
    if render_steps > 0:
        renv = SpeedEnv(render_mode="rgb_array_list")
        renv.reset(seed=0)
        renv.render()  # the first frame builds the figure
        frames, t0 = 0, time.perf_counter()
        for _ in range(render_steps):
            renv.step(a)
            frames += len(renv.render())
        dt = time.perf_counter() - t0
        out["render_frames"] = frames
        out["render_ms_per_frame"] = 1e3 * dt / max(frames, 1)
        out["render_frames_per_step"] = frames / render_steps
        renv.close()
    return out


def random_pulses(episodes: int = 40, seed: int = 0, long_steps: int = 300) -> dict:
    """Where random pulses (early training) spend their time, on one environment.

    Seeded random actions around the middle of the training ranges of
    `agents/hyperparams/ppo.yml`. Returns the right-hand sides per step and their cost (µs),
    the share of the steps (and of their time) that take more than ``long_steps`` integrator
    steps, and the fraction of those that end in double support.
    """
    env = SpeedEnv(action_ranges={"P_m": (0.0, 1.0), "pulse_length": (0.005, 0.045)})
    rng = np.random.default_rng(seed)
    cost, rhs, steps, ds = [], [], [], []
    for ep in range(episodes):
        env.reset(seed=ep)
        st = env._stepper
        while True:
            a = np.clip(rng.normal(0.0, 0.5, 4), -1.0, 1.0).astype(np.float32)
            s0 = st.stats
            t0 = time.perf_counter()
            *_, term, trunc, _ = env.step(a)
            cost.append(time.perf_counter() - t0)
            s1 = st.stats
            rhs.append(s1["rhs_evaluations"] - s0["rhs_evaluations"])
            steps.append(s1["steps"] - s0["steps"])
            ds.append(st.mode == core.MODE_DS)
            if term or trunc:
                break
    cost, rhs, steps, ds = map(np.array, (cost, rhs, steps, ds))
    long = steps > long_steps
    return {
        "steps": len(cost),
        "rhs_per_step": float(rhs.mean()),
        "us_per_rhs": 1e6 * float(cost.sum() / rhs.sum()),
        "long_step_fraction": float(long.mean()),
        "long_step_time_share": float(cost[long].sum() / cost.sum()),
        "long_steps_in_double_support": float(ds[long].mean()) if long.any() else math.nan,
    }


def uniform_random(
    episodes: int = 60, max_steps: int = 200, seed: int = 0, profile: str = "paper"
) -> dict:
    """Uniform random actions over the default ranges: cost per step and where it goes.

    ``profile`` is the model profile of the environment (the "prototype" one slides: μ = 1).

    Returns the mean and median step cost (µs; the target is a mean of at most 300 µs), the
    right-hand sides per step, the median episode length, the termination mix, and for each
    contact state the share of the steps' time spent in steps that visited it (from
    ``info["contact_states"]``; a step that visits several states counts in each).
    """
    env = SpeedEnv(profile=profile)
    env.action_space.seed(seed)
    cost, rhs, lengths, mix = [], [], [], {}
    by_state = {name: 0.0 for name in core.MODE_NAMES}
    for ep in range(episodes):
        env.reset(seed=ep)
        st = env._stepper
        for k in range(max_steps):
            a = env.action_space.sample()
            s0 = st.stats["rhs_evaluations"]
            t0 = time.perf_counter()
            *_, term, trunc, info = env.step(a)
            dt = time.perf_counter() - t0
            cost.append(dt)
            rhs.append(st.stats["rhs_evaluations"] - s0)
            for name in info["contact_states"]:
                by_state[name] += dt
            if term or trunc:
                break
        lengths.append(k + 1)
        end = info["termination"] if term else "truncated"
        mix[end] = mix.get(end, 0) + 1
    total = sum(cost)
    return {
        "mean_step_us": 1e6 * total / len(cost),
        "median_step_us": 1e6 * statistics.median(cost),
        "rhs_per_step": float(np.mean(rhs)),
        "median_episode_length": float(np.median(lengths)),
        "terminations": mix,
        "time_share_by_state": {k: v / total for k, v in by_state.items() if v > 0.0},
    }


def camera(episodes: int = 3, rates: tuple[float, ...] = (30.0, 100.0), rounds: int = 3) -> dict:
    """The heel-strike step with the camera at each frame rate (Hz) against no camera.

    The settings take turns, ``rounds`` times ``episodes`` episodes each, and each keeps the
    best of its rounds' medians (the reference, no camera, is measured in the same turns).
    Returns the median step cost (µs) of each setting, its ratio to no camera and the frames
    taken per step.
    """
    envs = {0.0: SpeedEnv()}
    for fps in rates:
        envs[fps] = SpeedEnv(camera_fps=fps)
    a = envs[0.0].pulse_to_action(math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3)
    for env in envs.values():
        _episodes(env, a, 1)  # warm-up
    best = {fps: math.inf for fps in envs}
    per_step = {}
    for _ in range(rounds):
        for fps, env in envs.items():
            costs, sim_time = _episodes(env, a, episodes, seed0=1)
            best[fps] = min(best[fps], statistics.median(costs))
            per_step[fps] = fps * sim_time / len(costs)
    return {
        "median_step_us": {fps: 1e6 * v for fps, v in best.items()},
        "ratio": {fps: best[fps] / best[0.0] for fps in envs},
        "frames_per_step": {fps: per_step[fps] for fps in rates},
    }


#: The heel-strike pulse (φ_m deg, ψ_m deg, P_m, P_L s) timed under each profile: the paper's
#: reference pulse, and for the prototype (5 Hz coils, narrow feet that tip near 49°) 100 ms
#: pulses at P_m = 0.55 and 45° elevation, which it survives (it rocks from foot to foot and
#: shuffles at about 0.5 mm/s: no pulse tried walks under the prototype at this calibration).
PROFILE_PULSES = {"paper": (60.0, 20.0, 10 / 22.5, 22.5e-3), "prototype": (45.0, 20.0, 0.55, 0.1)}


def profiles(episodes: int = 3, rounds: int = 3) -> dict:
    """The heel-strike step under each model profile, in turns (best of the rounds' medians).

    Returns the median step cost (µs), the simulated time per step (ms) and the cost per
    simulated second (ms/s) of each profile, and the ratio of the prototype's to the paper's.
    """
    envs, actions = {}, {}
    for name, (phi, psi, P_m, PL) in PROFILE_PULSES.items():
        envs[name] = SpeedEnv(profile=name)
        actions[name] = envs[name].pulse_to_action(math.radians(phi), math.radians(psi), P_m, PL)
        _episodes(envs[name], actions[name], 1)  # warm-up
    best = dict.fromkeys(envs, math.inf)
    sim_per_step = {}
    for _ in range(rounds):
        for name, env in envs.items():
            costs, sim_time = _episodes(env, actions[name], episodes, seed0=1)
            best[name] = min(best[name], statistics.median(costs))
            sim_per_step[name] = sim_time / len(costs)
    return {
        "median_step_us": {k: 1e6 * v for k, v in best.items()},
        "sim_ms_per_step": {k: 1e3 * v for k, v in sim_per_step.items()},
        "ms_per_sim_s": {k: 1e3 * best[k] / sim_per_step[k] for k in envs},
        "ratio": best["prototype"] / best["paper"],
    }


def report(
    r: dict,
    rand: dict | None = None,
    uni: dict | None = None,
    cam: dict | None = None,
    prof: dict | None = None,
    uni_proto: dict | None = None,
) -> str:
    """One line per measurement."""
    lines = [
        f"env step: BigFoot-Speed-v0, heel-strike pulse: median {r['median_step_us']:.0f} us"
        f", {r['steps_per_s']:.0f} steps/s, {r['realtime_x']:.0f}x real time "
        f"({r['steps']} steps); of a step, integrator {r['median_core_us']:.0f} us"
        f" + Python shell {r['median_shell_us']:.0f} us (medians)"
    ]
    if "render_frames" in r:
        lines.append(
            f"env render: rgb_array_list, {r['render_frames_per_step']:.1f} frames per step, "
            f"{r['render_ms_per_frame']:.1f} ms per frame ({r['render_frames']} frames)"
        )
    if rand is not None:
        lines.append(
            f"env step under random pulses: {rand['rhs_per_step']:.0f} right-hand sides per "
            f"step, {rand['us_per_rhs']:.2f} us each; {100 * rand['long_step_fraction']:.0f} % "
            f"of the steps take over 300 integrator steps and "
            f"{100 * rand['long_step_time_share']:.0f} % of the time "
            f"({100 * rand['long_steps_in_double_support']:.0f} % of them end in double support)"
        )
    for label, u in (("", uni), (" under the prototype profile", uni_proto)):
        if u is None:
            continue
        shares = ", ".join(
            f"{k} {100 * v:.0f} %" for k, v in sorted(u["time_share_by_state"].items())
        )
        lines.append(
            f"env step under uniform random actions (default ranges){label}: mean "
            f"{u['mean_step_us']:.0f} us (target <= 300 on the paper's), median "
            f"{u['median_step_us']:.0f} us, {u['rhs_per_step']:.0f} right-hand sides per step; "
            f"median episode {u['median_episode_length']:.0f} steps, ends {u['terminations']}; "
            f"time in steps visiting each contact state: {shares}"
        )
    if cam is not None:
        off = cam["median_step_us"][0.0]
        parts = [
            f"{fps:.0f} fps {us:.0f} us ({cam['ratio'][fps]:.2f}x, "
            f"{cam['frames_per_step'][fps]:.1f} frames a step)"
            for fps, us in cam["median_step_us"].items()
            if fps > 0.0
        ]
        lines.append(
            f"env step with the camera (heel-strike pulse, best of rounds): off {off:.0f} us, "
            + ", ".join(parts)
        )
    if prof is not None:
        parts = [
            f"{k} {us:.0f} us ({prof['sim_ms_per_step'][k]:.0f} ms of robot time a step, "
            f"{prof['ms_per_sim_s'][k]:.1f} ms per simulated s)"
            for k, us in prof["median_step_us"].items()
        ]
        lines.append(
            "env step by profile (heel-strike, best of rounds, the pulses of PROFILE_PULSES): "
            f"{', '.join(parts)}; prototype / paper "
            f"{prof['ratio']:.2f}x (target: prototype <= 400 us)"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=5, help="timed episodes (10 s each)")
    ap.add_argument("--render-steps", type=int, default=10, help="steps rendered (0: none)")
    args = ap.parse_args()
    print(
        report(
            run(args.episodes, args.render_steps),
            random_pulses(),
            uniform_random(),
            camera(),
            profiles(),
            uniform_random(episodes=20, profile="prototype"),
        )
    )
