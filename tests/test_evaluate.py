"""``bigfoot evaluate``: the metrics, the JSON, the error lines, PPO loading and --all."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import bigfoot_gym  # noqa: F401  (registers the environments)
from bigfoot_agents import ppo, report, rollouts
from bigfoot_agents.baselines import BEST_CONSTANT_FILE, load_data
from bigfoot_agents.envs import task_kind
from bigfoot_agents.policies import make_policy
from bigfoot_gym.cli import main

IDS = sorted(k for k in gym.registry if k.startswith("BigFoot-"))
SMALL = ["--max-steps", "8", "--max-slope", "0.5", "--json"]
TASK_KEYS = {
    "speed": {"speed_mm_s", "mean_distance_mm"},
    "uphill": {"max_slope_deg", "top_rung_speed_mm_s", "speed_mm_s"},
    "path": {"completion", "mean_cross_track_mm", "max_cross_track_mm"},
    "maze": {"success_rate", "progress"},
}
COMMON = {"metric", "metric_name", "episodes", "seed", "policy", "mean_return", "wall_time_s"}


def _cases():
    stored = load_data(BEST_CONSTANT_FILE).get("tasks", {})
    for env_id in IDS:
        names = ["heel-strike", "constant-pulse-wave"]
        if task_kind(env_id) in ("path", "maze"):
            names.append("scripted")
        if env_id in stored:
            names.append("best-constant")
        for n in names:
            yield env_id, n


@pytest.mark.parametrize(("env_id", "name"), list(_cases()))
def test_cli_json_on_each_baseline(env_id, name, capsys):
    assert main(["evaluate", "--env", env_id, "--policy", name, *SMALL]) == 0
    out = json.loads(capsys.readouterr().out)
    kind = task_kind(env_id)
    assert COMMON | TASK_KEYS[kind] <= set(out)
    assert out["metric_name"] == rollouts.METRIC_NAMES[kind]
    assert out["metric"] == out[out["metric_name"]]
    assert out["policy"] == name and out["episodes"] == 1 and out["seed"] == 0
    assert out["mean_length"] <= 8
    if kind == "uphill":
        assert out["max_slope_deg"] in (None, 0.0, 0.5)
    if kind == "path":
        assert 0.0 <= out["completion"] <= 1.0
        assert out["max_cross_track_mm"] >= out["mean_cross_track_mm"] >= 0.0
    if kind == "maze":
        assert out["success_rate"] in (0.0, 1.0) and 0.0 <= out["progress"] <= 1.0


def test_text_output_and_episodes(capsys):
    args = ["evaluate", "--env", "BigFoot-Uphill-v0", "--policy", "heel-strike:22.5/10"]
    assert (
        main([*args, "--episodes", "2", "--seed", "3", "--max-steps", "6", "--max-slope", "1"]) == 0
    )
    out = capsys.readouterr().out
    assert "max_slope_deg" in out and "over 2 episode(s) from seed 3" in out


def test_speed_metric_is_distance_over_the_episode_time():
    policy = make_policy("heel-strike:22.5/10", "BigFoot-Speed-v0")
    r = rollouts.evaluate(policy, "BigFoot-Speed-v0")
    env = policy.make_env()
    obs, _ = env.reset(seed=0)
    while True:
        obs, _, term, trunc, info = env.step(policy(obs))
        if term or trunc:
            break
    assert info["time"] == pytest.approx(10.0)
    assert r["speed_mm_s"] == pytest.approx(100.0 * info["distance"])
    assert 20.0 < r["speed_mm_s"] < 150.0  # the 22.5 ms gait walks (about 50 mm/s)


def test_uphill_ladder_and_top_rung_speed():
    policy = make_policy("heel-strike:22.5/10", "BigFoot-Uphill-v0")
    r = rollouts.evaluate(policy, "BigFoot-Uphill-v0", ladder_max_deg=1.0, max_steps=4)
    assert r["max_slope_deg"] == 1.0 and r["ladder"]["step_deg"] == 0.5
    assert r["top_rung_speed_mm_s"] > 5.0  # it walks up 1 deg, not creeps
    rung = rollouts.ladder_rung(policy, 1.0, 0)
    assert rung["pulses"] == rollouts.LADDER_PULSES and rung["termination"] is None
    assert r["top_rung_speed_mm_s"] == pytest.approx(rung["distance_mm"] / rung["time_s"])


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--env", "BigFoot-Speed-v0", "--policy", "nope"], "unknown policy 'nope'"),
        (["--env", "Nope-v0", "--policy", "heel-strike"], "not a registered environment"),
        (["--env", "BigFoot-Speed-v0", "--policy", "heel-strike:abc"], "P_L/P_Area"),
        (["--env", "BigFoot-Speed-v0", "--policy", "scripted"], "path or maze"),
        (["--env", "BigFoot-Speed-v0", "--policy", "ppo:/no/such/model.zip"], "no model at"),
        (["--env", "BigFoot-Speed-v0"], "needs --env ID and --policy"),
        (
            ["--env", "BigFoot-Speed-v0", "--policy", "heel-strike", "--episodes", "0"],
            "must be >= 1",
        ),
        (["--env", "BigFoot-Speed-v0", "--policy", "heel-strike", "--seed", "-1"], "must be >= 0"),
        (["--all", "--policy", "heel-strike"], "leave out --policy"),
    ],
)
def test_error_lines(argv, needle, capsys):
    assert main(["evaluate", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bigfoot: error:") and needle in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_ppo_without_a_pretrained_agent_fails_with_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ppo, "PRETRAINED_DIR", tmp_path)
    assert main(["evaluate", "--env", "BigFoot-Speed-v0", "--policy", "ppo"]) == 2
    err = capsys.readouterr().err
    assert "no pretrained PPO agent for BigFoot-Speed-v0" in err and err.count("\n") == 1


def test_ppo_run_folder_with_vecnormalize_and_config(tmp_path, monkeypatch, capsys):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    env_id = "BigFoot-Speed-v0"
    run = tmp_path / env_id
    run.mkdir()
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(env_id, trigger="period")]))
    PPO("MlpPolicy", venv, n_steps=8, batch_size=8, device="cpu", seed=0).save(run / "model.zip")
    venv.obs_rms.mean[:] = 0.5  # distinguishable statistics: they must be the ones applied
    venv.save(run / "vecnormalize.pkl")
    (run / "config.yml").write_text("env_kwargs:\n  trigger: period\n")
    assert main(["evaluate", "--env", env_id, "--policy", f"ppo:{run}", *SMALL]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["description"]["env_kwargs"] == {"trigger": "period"}
    assert out["description"]["vecnormalize"].endswith("vecnormalize.pkl")
    policy = ppo.load_ppo(f"ppo:{run / 'model.zip'}", env_id)
    assert np.allclose(policy.vecnormalize.obs_rms.mean, 0.5)
    monkeypatch.setattr(ppo, "PRETRAINED_DIR", tmp_path)  # the same folder as the pretrained one
    assert main(["evaluate", "--env", env_id, "--policy", "ppo", *SMALL]) == 0
    assert json.loads(capsys.readouterr().out)["policy"] == "ppo"
    bad = tmp_path / "wrong"
    bad.mkdir()
    (bad / "model.zip").write_bytes((run / "model.zip").read_bytes())
    assert main(["evaluate", "--env", "BigFoot-Square-v0", "--policy", f"ppo:{bad}"]) == 2
    assert "does not fit" in capsys.readouterr().err


def test_all_writes_the_table_and_the_plots(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ppo, "PRETRAINED_DIR", tmp_path / "none")
    for env_id, robust in (("BigFoot-Speed-v0", "0"), ("BigFoot-Maze-v0", "2")):
        argv = [
            "evaluate",
            "--all",
            "--env",
            env_id,
            "--out-dir",
            str(tmp_path),
            "--max-steps",
            "6",
            "--robust-episodes",
            robust,
        ]
        assert main(argv) == 0
    md = (tmp_path / "RESULTS.md").read_text()
    assert "| `heel-strike:22.5/10` |" in md and "| Speed | Maze |" in md
    assert "`ppo`: no pretrained PPO agent" in md
    assert (tmp_path / "results" / "speed.png").stat().st_size > 1000
    assert (tmp_path / "results" / "maze.png").stat().st_size > 1000
    store = json.loads((tmp_path / "results" / "results.json").read_text())
    assert set(store["tasks"]) == {"BigFoot-Speed-v0", "BigFoot-Maze-v0"}
    maze = {r["policy"]: r for r in store["tasks"]["BigFoot-Maze-v0"]}
    assert "scripted" in maze and len(maze["scripted"]["trail_mm"]) == 7
    # the robustness table: only the task evaluated with perturbed episodes
    robust = store["robustness"]
    assert set(robust["tasks"]) == {"BigFoot-Maze-v0"} and robust["episodes"] == 2
    perturbed = {r["policy"]: r for r in robust["tasks"]["BigFoot-Maze-v0"]}
    assert set(perturbed) == {n for n, r in maze.items() if "missing" not in r}
    assert perturbed["scripted"]["env_kwargs"] == json.loads(json.dumps(report.ROBUSTNESS_KWARGS))
    assert perturbed["scripted"]["episodes"] == 2
    assert "## Robustness" in md and "k_m ×[0.95, 1.05]" in md
    capsys.readouterr()


def test_env_kwargs_perturb_the_episodes_and_are_recorded(capsys):
    policy = make_policy("heel-strike:22.5/10", "BigFoot-Square-v0")
    plain = rollouts.evaluate(policy, "BigFoot-Square-v0", episodes=2, max_steps=12)
    noisy = rollouts.evaluate(
        policy,
        "BigFoot-Square-v0",
        episodes=2,
        max_steps=12,
        env_kwargs=report.ROBUSTNESS_KWARGS,
        keep_trails=True,
    )
    assert plain["env_kwargs"] == {} and noisy["env_kwargs"] == report.ROBUSTNESS_KWARGS
    assert plain["std_return"] == 0.0  # no noise: the same episode twice
    a, b = noisy["trails"]
    assert a != b  # seeded noise: two different episodes
    again = rollouts.evaluate(
        policy, "BigFoot-Square-v0", episodes=2, max_steps=12, env_kwargs=report.ROBUSTNESS_KWARGS
    )
    assert again["mean_return"] == noisy["mean_return"]  # and reproducible
    argv = ["evaluate", "--env", "BigFoot-Square-v0", "--policy", "heel-strike", *SMALL]
    assert main([*argv, "--env-kwargs", "reset_noise_scale=0.05", "--episodes", "2"]) == 0
    assert json.loads(capsys.readouterr().out)["env_kwargs"] == {"reset_noise_scale": 0.05}


def test_uphill_ladders_under_noise():
    policy = make_policy("heel-strike:22.5/10", "BigFoot-Uphill-v0")
    r = rollouts.evaluate(
        policy,
        "BigFoot-Uphill-v0",
        ladder_max_deg=2.0,
        max_steps=4,
        ladders=3,
        env_kwargs={"reset_noise_scale": 0.05},
    )
    tops = r["ladder"]["max_slopes_deg"]
    assert len(tops) == 3 and r["ladder"]["ladders"] == 3
    assert r["max_slope_deg"] == pytest.approx(np.mean([t or 0.0 for t in tops]))
    if tops[0] is not None:  # the climbing speed is that of a rung walked, the first ladder's
        rung = rollouts.ladder_rung(policy, tops[0], 0, {"reset_noise_scale": 0.05})
        assert r["top_rung_speed_mm_s"] == pytest.approx(rung["distance_mm"] / rung["time_s"])
    with pytest.raises(ValueError, match="ladders"):
        rollouts.evaluate(policy, "BigFoot-Uphill-v0", ladders=0)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--env-kwargs", "no_such_argument=1"], "rejects env_kwargs"),
        (["--env-kwargs", "reset_noise_scale=-1"], "reset_noise_scale"),
        (["--env-kwargs", "oops"], "key=value"),
    ],
)
def test_bad_env_kwargs_fail_with_one_line(extra, needle, capsys):
    argv = ["evaluate", "--env", "BigFoot-Speed-v0", "--policy", "heel-strike", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert main(["evaluate", "--all", "--env-kwargs", "reset_noise_scale=0.05"]) == 2
    assert "leave out --env-kwargs" in capsys.readouterr().err


def test_training_conditions_are_not_evaluation_conditions(tmp_path):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    env_id = "BigFoot-Uphill-v0"
    run = tmp_path / "run"
    run.mkdir()
    PPO("MlpPolicy", gym.make(env_id), n_steps=8, batch_size=8, device="cpu").save(
        run / "model.zip"
    )
    (run / "config.yml").write_text(
        "env_kwargs:\n  slope_range_deg: [0.0, 14.0]\n  reset_noise_scale: 0.02\n"
        "  action_ranges: {P_m: [0.0, 1.0]}\n"
    )
    policy = ppo.load_ppo(f"ppo:{run}", env_id)
    assert policy.env_kwargs == {"action_ranges": {"P_m": [0.0, 1.0]}}
    assert policy.info["training_conditions"] == {
        "slope_range_deg": [0.0, 14.0],
        "reset_noise_scale": 0.02,
    }
    lo, hi = policy.make_env().unwrapped.slope_range
    assert (lo, hi) == pytest.approx((0.0, np.radians(6.0)))  # the task's own


@pytest.mark.parametrize(
    "env_id",
    [
        "BigFoot-Speed-v0",
        "BigFoot-Uphill-v0",
        "BigFoot-Square-v0",
        "BigFoot-Circle-v0",
        "BigFoot-Figure8-v0",
        "BigFoot-Maze-v0",
    ],
)
def test_pretrained_agent_exports_and_evaluates(env_id, tmp_path):
    import json
    import subprocess
    import sys

    from bigfoot_agents.pretrained import export

    src = ppo.PRETRAINED_DIR / env_id
    if not (src / "model.zip").exists():
        pytest.skip(f"no pretrained agent for {env_id}")
    dest = export(src, tmp_path)  # a committed folder is itself a valid run folder
    assert (dest / "model.zip").read_bytes() == (src / "model.zip").read_bytes()
    assert "timesteps" in (dest / "RECORD.md").read_text()
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "bigfoot_gym",
            "evaluate",
            "--env",
            env_id,
            "--policy",
            "ppo",
            "--max-steps",
            "10",
            "--max-slope",
            "0.5",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["metric"] is not None and d["policy"] == "ppo"
