"""Baselines, scripted maneuvers, the policy registry and the stored search data (agents/)."""

from __future__ import annotations

import ast
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import bigfoot_gym  # noqa: F401  (registers the environments)
from bigfoot_agents import maneuvers
from bigfoot_agents.baselines import (
    BEST_CONSTANT_FILE,
    SCHEME_GRID_FILE,
    ConstantPolicy,
    Pulse,
    load_data,
    params_fingerprint,
)
from bigfoot_agents.envs import task_kind
from bigfoot_agents.policies import make_policy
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


def test_a_pulse_is_a_setting_given_by_its_height():
    from bigfoot_gym.actuation.paper import PHI_M, PSI_M, PulseSetting

    p = Pulse.paper(22.5, 10.0)
    assert isinstance(p, PulseSetting)
    assert (p.phi_m, p.psi_m, p.P_m, p.pulse_length) == (PHI_M, PSI_M, 10 / 22.5, 22.5e-3)
    units = p.paper_units()
    assert "t_off_ms" not in units  # the environment's trigger times the pulses
    back = Pulse.from_paper_units(units)
    assert isinstance(back, Pulse) and back.P_m == p.P_m and back.pulse_length == p.pulse_length
    with pytest.raises(ValueError, match="P_Area"):
        Pulse.paper(22.5, 0.0)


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
        assert grid[env_id]["command"] == f"python -m bigfoot_agents.search --grid --env {env_id}"


def test_best_constant_data_documents_its_search_and_beats_the_grid():
    data = load_data(BEST_CONSTANT_FILE)
    assert "python -m bigfoot_agents.search" in data["command"]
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
    from bigfoot_agents.rollouts import evaluate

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
    from bigfoot_agents import search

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

    from bigfoot_agents import search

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


# ---------------------------------------------------------------------- registry and task kinds
def test_the_registry_names_the_policies_in_order():
    from bigfoot_agents import policies

    assert list(policies.registry()) == [
        "heel-strike",
        "constant-pulse-wave",
        "scripted",
        "best-constant",
        "ppo",
    ]
    assert policies.report_policies() == [
        "heel-strike",
        "heel-strike:22.5/10",
        "constant-pulse-wave",
        "scripted",
        "best-constant",
        "ppo",
    ]
    usage = policies.policy_usage()
    assert "scripted[:P_L/P_Area] (P_L and P_Area in ms; path and maze tasks)" in usage
    assert "ppo[:PATH]" in usage and "best-constant" in usage
    assert policies.applies("scripted", "maze") and not policies.applies("scripted", "speed")
    assert policies.applies("heel-strike:5/10", "speed") and not policies.applies("nope", "speed")


def test_a_registered_policy_is_known_by_name(monkeypatch):
    from bigfoot_agents import policies
    from bigfoot_agents.envs import make_env

    policies.registry()  # the built-in policies, before the registry is swapped for a copy
    monkeypatch.setattr(policies, "_REGISTRY", dict(policies._REGISTRY))

    @policies.register_policy("zero", setting="TAG", note="the zero action", kinds=("speed",))
    def zero(name, env_id, setting, env_kwargs):
        env = make_env(env_id, **env_kwargs)
        action = np.zeros(env.action_space.shape, dtype=np.float32)
        env.close()
        return ConstantPolicy(name, env_id, env_kwargs, action, {"tag": setting})

    policy = make_policy("zero:a", "BigFoot-Speed-v0")
    assert isinstance(policy, ConstantPolicy) and policy.info == {"tag": "a"}
    assert policy(np.zeros(11)).tolist() == [0.0] * 4
    assert "zero[:TAG] (the zero action; speed tasks)" in policies.policy_usage()
    assert policies.report_policies()[-1] == "zero"
    with pytest.raises(ValueError, match="'zero' needs a speed task"):
        make_policy("zero", "BigFoot-Maze-v0")
    with pytest.raises(ValueError, match="registered already"):
        policies.register_policy("heel-strike")(zero)
    with pytest.raises(ValueError, match="without a colon"):
        policies.register_policy("a:b")


def test_the_task_kind_is_declared_by_the_env_class(monkeypatch):
    from gymnasium.envs.registration import EnvSpec, load_env_creator

    from bigfoot_agents.envs import TASK_KINDS
    from bigfoot_gym.envs.base import BigFootEnv
    from bigfoot_gym.envs.tasks import SpeedEnv

    for env_id in IDS:
        assert task_kind(env_id) == load_env_creator(gym.spec(env_id).entry_point).TASK_KIND
    assert {task_kind(env_id) for env_id in IDS} == set(TASK_KINDS)

    class RenamedSpeed(SpeedEnv):
        pass

    renamed = EnvSpec("BigFoot-Renamed-v0", RenamedSpeed)
    monkeypatch.setitem(gym.registry, renamed.id, renamed)
    assert task_kind("BigFoot-Renamed-v0") == "speed"
    spec = EnvSpec("BigFoot-NoKind-v0", "bigfoot_gym.envs.base:BigFootEnv")
    monkeypatch.setitem(gym.registry, spec.id, spec)
    assert not hasattr(BigFootEnv, "TASK_KIND")
    with pytest.raises(ValueError, match="declares no known task kind"):
        task_kind(spec.id)


# ---------------------------------------------------------------------- packaging
REPO = Path(__file__).resolve().parents[1]


def _imported(path: Path) -> set[str]:
    """The top-level names of the modules a Python file imports."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _sources():
    folders = ("agents", "bigfoot_gym", "tests", "benchmarks")
    yield from (p for f in folders for p in sorted((REPO / f).rglob("*.py")))
    yield REPO / "train.py"


def test_nothing_imports_the_folder_name_and_the_simulator_no_agents():
    for path in _sources():
        names = _imported(path)
        assert "agents" not in names, path
        if path.is_relative_to(REPO / "bigfoot_gym"):
            assert "bigfoot_agents" not in names, path
    for nb in sorted((REPO / "notebooks").glob("*.ipynb")):
        for cell in json.loads(nb.read_text(encoding="utf-8"))["cells"]:
            if cell["cell_type"] == "code":
                src = "".join(cell["source"])
                assert not re.search(r"^\s*(from|import)\s+agents\b", src, re.M), nb


def test_pyproject_lists_every_package():
    tomllib = pytest.importorskip("tomllib")
    setup = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {
        ".".join(p.parent.relative_to(REPO).parts)
        for p in (REPO / "bigfoot_gym").rglob("__init__.py")
    }
    found |= {
        ".".join(("bigfoot_agents", *p.parent.relative_to(REPO / "agents").parts))
        for p in (REPO / "agents").rglob("__init__.py")
    }
    assert set(setup["packages"]) == found
    assert setup["package-dir"] == {"bigfoot_agents": "agents"}


def test_the_agents_are_imported_by_their_installed_name(tmp_path):
    code = (
        "import importlib.util, json, bigfoot_agents.evaluate as e, bigfoot_agents.baselines as b, "
        "bigfoot_agents.train as t; spec = importlib.util.find_spec('agents'); "
        "print(json.dumps([e.__name__, b.BEST_CONSTANT_FILE.is_file(), "
        "t.DEFAULT_HYPERPARAMS.is_file(), None if spec is None else spec.origin]))"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    name, data, hyperparams, folder = json.loads(r.stdout)
    assert name == "bigfoot_agents.evaluate" and data and hyperparams
    assert folder is None or not Path(folder).is_relative_to(REPO)
