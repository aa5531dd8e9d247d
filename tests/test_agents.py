"""Baselines, scripted maneuvers and the stored search data (agents/)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import bigfoot_gym  # noqa: F401  (registers the environments)
from agents import maneuvers
from agents.baselines import (
    BEST_CONSTANT_FILE,
    SCHEME_GRID_FILE,
    ConstantPolicy,
    Pulse,
    load_data,
    make_policy,
    params_fingerprint,
    task_kind,
)
from bigfoot_gym.envs.maze import DEFAULT_MAZE, PITCH, corridor_maze

IDS = sorted(k for k in gym.registry if k.startswith("BigFoot-"))
STEERING = [i for i in IDS if task_kind(i) in ("path", "maze")]
DEG = math.pi / 180


def _names(env_id):
    names = ["heel-strike", "heel-strike:22.5/10", "constant-pulse-wave", "constant-pulse-wave:5/8"]
    if env_id in STEERING:
        names.append("scripted")
    if env_id in load_data(BEST_CONSTANT_FILE).get("tasks", {}):
        names.append("best-constant")
    return names


CASES = [(i, n) for i in IDS for n in _names(i)]


@pytest.mark.parametrize(("env_id", "name"), CASES)
def test_baseline_acts_validly_in_its_env(env_id, name):
    policy = make_policy(name, env_id)
    env = policy.make_env()
    obs, _ = env.reset(seed=0)
    state = None
    for k in range(4):
        action, state = policy.predict(obs, state=state, episode_start=np.array([k == 0]))
        assert action.dtype == np.float32 and env.action_space.contains(action), action
        obs, _, term, trunc, info = env.step(action)
        assert np.all(np.isfinite(obs))
        if term or trunc:
            break
    base = env.unwrapped
    if name.startswith("heel-strike") or name == "scripted":
        assert base.trigger == "heel_strike"
    if name.startswith("constant-pulse-wave"):
        assert base.trigger == "period" and base.t_off == pytest.approx(0.06)
    env.close()


@pytest.mark.parametrize(
    ("name", "trigger", "pl", "pa"),
    [
        ("heel-strike:22.5/10", "heel_strike", 22.5, 10.0),
        ("constant-pulse-wave:5/8", "period", 5, 8),
    ],
)
def test_scheme_action_decodes_to_the_paper_pulse(name, trigger, pl, pa):
    policy = make_policy(name, "BigFoot-Speed-v0")
    env = policy.make_env().unwrapped
    pulse = env.action_to_pulse(policy.action)
    assert env.trigger == trigger
    assert pulse["phi_m"] == pytest.approx(60 * DEG, rel=1e-5)
    assert pulse["psi_m"] == pytest.approx(20 * DEG, rel=1e-5)
    assert pulse["pulse_length"] == pytest.approx(pl * 1e-3, rel=1e-5)
    assert pulse["P_m"] * pulse["pulse_length"] == pytest.approx(pa * 1e-3, rel=1e-5)
    assert policy.info["setting"].endswith(f"{pl:g}/{pa:g}")


def test_plain_scheme_name_is_the_stored_grid_best():
    grid = load_data(SCHEME_GRID_FILE)["tasks"]
    for env_id in IDS:
        for scheme in ("heel-strike", "constant-pulse-wave"):
            entry = grid[env_id][scheme]
            scores = [r["score"] for r in entry["results"]]
            assert len(scores) == 15
            best = entry["results"][int(np.argmax(scores))]
            assert entry["best"]["pulse_length_ms"] == best["pulse_length_ms"]
            assert entry["best"]["pulse_area_ms"] == best["pulse_area_ms"]
            p = make_policy(scheme, env_id)
            assert p.info["setting"] == f"{scheme}:{best['pulse_length_ms']:g}/" + (
                f"{best['pulse_area_ms']:g}"
            )
        assert grid[env_id]["command"] == f"python -m agents.search --grid --env {env_id}"


def test_best_constant_data_documents_its_search_and_beats_the_grid():
    data = load_data(BEST_CONSTANT_FILE)
    assert "python -m agents.search" in data["command"]
    grid = load_data(SCHEME_GRID_FILE)["tasks"]
    assert data["tasks"], "no best-constant entry stored"
    for env_id, e in data["tasks"].items():
        s = e["search"]
        assert {"seed", "evaluations", "grid_levels", "refine", "wall_time_s"} <= set(s)
        assert e["trigger"] in ("heel_strike", "period")
        if task_kind(env_id) in ("speed", "uphill"):
            # the search's grid holds the paper's settings, so it cannot score below them
            top = max(grid[env_id][k]["best"]["score"] for k in grid[env_id] if "-" in k)
            assert e["score"] >= top - 1e-3 * max(1.0, abs(top))


def test_best_constant_speed_reproduces_its_stored_metric():
    entry = load_data(BEST_CONSTANT_FILE).get("tasks", {}).get("BigFoot-Speed-v0")
    if entry is None or entry["params_fingerprint"] != params_fingerprint():
        pytest.skip("no best-constant Speed entry for the current default parameters")
    from agents.evaluate import evaluate

    r = evaluate(make_policy("best-constant", "BigFoot-Speed-v0"), "BigFoot-Speed-v0")
    assert r["speed_mm_s"] == pytest.approx(entry["metric"], rel=1e-6)


def test_bad_names_raise_clear_errors():
    with pytest.raises(ValueError, match="unknown policy"):
        make_policy("nope", "BigFoot-Speed-v0")
    with pytest.raises(ValueError, match="P_L/P_Area"):
        make_policy("heel-strike:22.5", "BigFoot-Speed-v0")
    with pytest.raises(ValueError, match="positive"):
        make_policy("heel-strike:-5/10", "BigFoot-Speed-v0")
    with pytest.raises(ValueError, match="outside the environment's range"):
        make_policy("heel-strike:1000/10", "BigFoot-Speed-v0")
    with pytest.raises(ValueError, match="path or maze"):
        make_policy("scripted", "BigFoot-Uphill-v0")
    with pytest.raises(ValueError, match="not a registered"):
        make_policy("heel-strike", "BigFoot-Nope-v0")


# ---------------------------------------------------------------------- scripts
def _psi_sequence(policy, n):
    obs = np.zeros(policy.make_env().observation_space.shape, dtype=np.float32)
    state, out = None, []
    for _ in range(n):
        a, state = policy.predict(obs, state=state)
        out.append(180.0 * float(a[4]))
    return np.array(out)


def _turns(seq):
    return (np.diff(seq) + 180.0) % 360.0 - 180.0


def test_square_script_turns_90_degrees_every_36_steps():
    seq = _psi_sequence(make_policy("scripted", "BigFoot-Square-v0"), 4 * 36 + 5)
    d = _turns(seq)
    turns = np.nonzero(np.abs(d) > 1e-4)[0] + 1
    assert turns.tolist() == [36, 72, 108, 144]
    assert d[turns - 1] == pytest.approx([90.0] * 4, abs=1e-4)
    assert seq[:36] == pytest.approx(0.0)


def test_circle_and_figure8_scripts():
    seq = _psi_sequence(make_policy("scripted", "BigFoot-Circle-v0"), 81)
    d = _turns(seq)
    assert d[0::2] == pytest.approx([4.0] * 40, abs=1e-4)
    assert d[1::2] == pytest.approx([5.0] * 40, abs=1e-4)
    assert np.sum(d[:80]) == pytest.approx(360.0)
    f8 = maneuvers.Figure8Script()
    raw = np.array([f8(k) for k in range(161)])
    assert raw[80] == pytest.approx(360.0) and raw[160] == pytest.approx(0.0)
    assert np.all(np.diff(raw[:81]) > 0) and np.all(np.diff(raw[80:]) < 0)
    assert maneuvers.wrap_deg(-180.0) == 180.0 and maneuvers.wrap_deg(270.0) == -90.0


def test_positive_steering_turns_left_like_the_square():
    policy = make_policy("scripted", "BigFoot-Square-v0")
    env = policy.make_env(max_cross_track=1.0)
    obs, info = env.reset(seed=0)
    state, start = None, np.array([True])
    for _ in range(36 + 20):
        a, state = policy.predict(obs, state=state, episode_start=start)
        start = np.array([False])
        obs, _, term, trunc, info = env.step(a)
        assert not term
    assert info["x"] > 0.15  # the first side walked forward
    assert info["y"] > 0.08  # then turned left: +y, as the square path does
    env.close()


def test_batched_predict_keeps_one_counter_per_env():
    policy = make_policy("scripted", "BigFoot-Square-v0")
    obs = np.zeros((2, 16), dtype=np.float32)
    state = np.array([35, 10])
    a, state = policy.predict(obs, state=state, episode_start=np.array([False, True]))
    assert a.shape == (2, 5) and state.tolist() == [36, 1]
    a, _ = policy.predict(obs, state=state)
    assert 180 * a[0, 4] == pytest.approx(90.0) and a[1, 4] == 0.0
    const = make_policy("heel-strike:22.5/10", "BigFoot-Speed-v0")
    assert isinstance(const, ConstantPolicy)
    b, s = const.predict(np.zeros((3, 11), dtype=np.float32))
    assert b.shape == (3, 4) and s is None


# ---------------------------------------------------------------------- maze plan
def test_maze_legs_follow_the_layout():
    legs = maneuvers.maze_legs(DEFAULT_MAZE)
    assert [(g.direction, g.turn_deg) for g in legs] == [(0, -90.0), (3, -90.0), (2, None)]
    # corridor_maze's legs: 30 and 20 cells to the corner centres; the last ends at the exit
    assert [g.length / PITCH for g in legs] == pytest.approx([30, 20, 22.5])
    left = maneuvers.maze_legs(corridor_maze(legs=((0, 12), (1, 9), (2, 14)), width=5))
    assert [(g.direction, g.turn_deg) for g in left] == [(0, 90.0), (1, 90.0), (2, None)]
    assert [g.length / PITCH for g in left] == pytest.approx([12, 9, 11.5])
    bad = list(DEFAULT_MAZE)
    row = next(i for i, r in enumerate(bad) if "S" in r)
    bad[row - 1] = "#" * len(bad[row - 1])  # a wall right beside the start: not centred
    with pytest.raises(ValueError, match="not centred"):
        maneuvers.maze_legs(bad)


def test_maze_plan_uses_the_measured_stride():
    pulse = Pulse.paper(22.5, 10.0)
    prof = maneuvers.measure_turn(pulse, {"trigger": "heel_strike"})
    assert 3e-3 < prof.stride < 12e-3
    script, plan = maneuvers.maze_script(DEFAULT_MAZE, pulse, {"trigger": "heel_strike"})
    n1, n2 = (leg["steps"] for leg in plan["legs"][:2])
    # the predicted corner positions are within one stride of the corner centres
    x1 = prof.from_rest[n1] if n1 < len(prof.from_rest) else None
    assert x1 is not None and abs(x1 + prof.overshoot - 0.24) < prof.stride
    assert abs(prof.after_turn[n2] + prof.overshoot - 0.16) < prof.stride
    assert script(n1 - 1) == 0.0 and script(n1) == -90.0 and script(n1 + n2) == -180.0
    assert script(10_000) == -180.0


# ---------------------------------------------------------------------- the search
def test_search_coordinates_round_trip_and_cover_the_box():
    from agents import search

    p = Pulse.paper(22.5, 10.0)
    back = search.z_to_pulse(search.pulse_to_z(p))
    assert back.phi_m == pytest.approx(p.phi_m) and back.P_m == pytest.approx(p.P_m)
    lo, hi = search.z_to_pulse([0, 0, 0, 0]), search.z_to_pulse([1, 1, 1, 1])
    assert (lo.pulse_length, hi.pulse_length) == pytest.approx((1e-3, 0.3))
    assert (lo.P_m, hi.P_m) == pytest.approx((0.02, 4.0))
    env = gym.make("BigFoot-Speed-v0")
    assert np.all(np.abs(hi.action(env)) <= 1.0)


def test_search_smoke_dry_run(capsys):
    import json

    from agents import search

    argv = ["--env", "BigFoot-Speed-v0", "--levels", "1", "--starts", "1", "--maxfev", "4"]
    assert search.main([*argv, "--dry-run"]) == 0
    entry = json.loads(capsys.readouterr().out)["BigFoot-Speed-v0"]
    assert entry["search"]["evaluations"] <= 2 * (1 + 15) + 4 + 1
    assert entry["metric"] == pytest.approx(entry["score"], rel=1e-9)
    # the grid holds the paper's settings: heel-strike 5/10 walks at about 85 mm/s
    paper, _ = search.candidate_score("BigFoot-Speed-v0", Pulse.paper(5.0, 10.0), "heel_strike")
    assert paper > 20.0 and entry["score"] >= paper - 1e-3
    assert search.main(["--env", "BigFoot-Nope-v0"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
