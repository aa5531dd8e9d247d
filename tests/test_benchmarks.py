"""The benchmark suite's own logic on tiny sizes (what it measures, not how fast)."""

from __future__ import annotations

import math

import pytest

from benchmarks import ppo_speed, tolerance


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
