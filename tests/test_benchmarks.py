"""The benchmark suite's own logic on tiny sizes (what it measures, not how fast)."""

from __future__ import annotations

import math

import pytest
from numba import njit

from benchmarks import cold_start, ppo_speed, tolerance


def test_one_step_comparison_is_exact_at_the_same_tolerance():
    """Copying a stepper's state (y, y_pre, mode, t, solver memory, carry) reproduces the step
    bit for bit, so the differences the benchmark reports are the tolerance's alone."""
    same = tolerance._one_step_errors({}, n=3, steps=6)
    assert same["one_steps"] >= 6
    assert same["angle_diff_p99"] == 0.0 and same["x_diff_mm_p99"] == 0.0
    assert same["other_event"] == 0.0
    loose = tolerance._one_step_errors({"rtol": 1e-3, "atol": 1e-5, "hmax": 0.05}, n=3, steps=6)
    assert loose["angle_diff_p99"] > 0.0  # the comparison can see a difference


def test_throughput_counts_right_hand_sides_across_resets():
    r = tolerance._throughput({}, n=2, steps=4)
    assert r["steps_per_s"] > 0.0
    # a step integrates a whole pulse: tens to thousands of evaluations, never none
    assert 10.0 < r["rhs_per_step"] < 1e5


def test_gait_speed_is_the_heel_strike_gait():
    v = tolerance._gait_speed({}, 22.5e-3, 10e-3)
    assert 40.0 < v < 70.0  # the paper's 22.5/10 ms gait (about 51 mm/s)


def test_ppo_benchmark_times_the_environment_inside_the_wall_time():
    pytest.importorskip("stable_baselines3")
    r = ppo_speed._one("batched", 4, 64, 1)
    assert r["steps"] >= 64 and math.isfinite(r["steps_per_s"])
    assert 0.0 < r["env_share"] < 1.0
    assert "env share" in ppo_speed.report([r, r])


def test_compile_recorder_splits_self_from_inclusive_time():
    @njit
    def inner(x):
        return 2.0 * x

    @njit
    def outer(x):
        return inner(x) + 1.0

    recorder = cold_start.CompileRecorder().start()
    try:
        outer(1.0)
    finally:
        recorder.stop()
    rows = {r["name"].rsplit(".", 1)[-1]: r for r in recorder.table()}
    assert rows["inner"]["n"] == 1 and rows["outer"]["n"] == 1
    assert rows["inner"]["self_s"] == pytest.approx(rows["inner"]["inclusive_s"])
    assert rows["outer"]["self_s"] == pytest.approx(
        rows["outer"]["inclusive_s"] - rows["inner"]["inclusive_s"]
    )


def test_cold_start_probes_a_command_that_compiles_nothing():
    """The subprocess plumbing on `bigfoot params`: no kernel compiles, no notice."""
    r = cold_start.run(argv=("params",), warm_repeats=1, env_step=False)
    cold, warm = r["simulate"]["empty_cache"], r["simulate"]["warm"]
    assert cold["status"] == 0 and cold["kernels"] == [] and cold["notices"] == 0
    assert 0.0 < warm["wall_s"] and 0.0 < r["floor"]["wall_s"]
    assert "bigfoot params" in cold_start.report(r)


def test_cold_start_report_gives_ratios_targets_and_the_breakdown():
    kernels = [
        {"name": "bigfoot_gym.sim.hybrid.advance", "n": 1, "self_s": 4.0, "inclusive_s": 12.0},
        {"name": "bigfoot_gym._generated.kernels.dyn", "n": 2, "self_s": 3.0, "inclusive_s": 3.0},
    ]
    r = {
        "argv": ["simulate"],
        "floor": {"wall_s": 0.5},
        "simulate": {
            "empty_cache": {"wall_s": 15.0, "notices": 1, "kernels": kernels},
            "warm": {"wall_s": 1.5, "notices": 0, "kernels": []},
        },
    }
    text = cold_start.report(r)
    assert "30x numba's floor" in text and "10x faster" in text
    assert "target <= 20 s: met" in text and "target <= 2 s: met" in text
    assert "1x cold, 0x warm" in text and "generated kernels 3.00 s self" in text
    assert text.index("hybrid.advance") < text.index("gk.dyn")


def test_env_speed_splits_the_step_once_and_reports_uniform_random_actions():
    """The integrator's share of a step is counted once per step (it used to be wrapped again
    every episode), and the uniform-random figures add up."""
    from benchmarks import env_speed

    r = env_speed.run(episodes=2, render_steps=0)
    # each step's integrator time is within that step, so its median is too (the first,
    # untimed pass's median_step_us is another run of the machine, and may be faster)
    assert 0.0 < r["median_core_us"] <= r["median_timed_step_us"]
    assert r["median_shell_us"] >= 0.0
    u = env_speed.uniform_random(episodes=3, max_steps=5)
    assert sum(u["terminations"].values()) == 3
    assert all(0.0 < v <= 1.0 for v in u["time_share_by_state"].values())
    assert "uniform random" in env_speed.report(r, None, u)


def test_env_speed_measures_the_camera_against_no_camera():
    """The camera benchmark times each frame rate beside the env without a camera."""
    from benchmarks import env_speed

    c = env_speed.camera(episodes=1, rates=(50.0,), rounds=1)
    assert c["ratio"][0.0] == 1.0 and c["ratio"][50.0] > 0.0
    assert 1.0 < c["frames_per_step"][50.0] < 20.0  # about 0.13 s of robot time a step
    assert "50 fps" in env_speed.report(env_speed.run(episodes=1, render_steps=0), cam=c)


def test_env_speed_measures_the_prototype_profile_against_the_paper():
    """The profile benchmark times a walking heel-strike step under each profile."""
    from benchmarks import env_speed

    c = env_speed.profiles(episodes=1, rounds=1)
    assert set(c["median_step_us"]) == {"paper", "prototype"}
    assert c["ratio"] > 0.0
    # the paper's steps last about 0.13 s; the prototype rocks from foot to foot faster
    assert 100.0 < c["sim_ms_per_step"]["paper"] < 200.0
    assert 1.0 < c["sim_ms_per_step"]["prototype"] < c["sim_ms_per_step"]["paper"]
    assert "prototype / paper" in env_speed.report(env_speed.run(1, 0), prof=c)
