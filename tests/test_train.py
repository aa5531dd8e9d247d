"""Tests of the PPO training plumbing (train.py, bigfoot_agents.train, .runs and .plots)."""

import importlib.util
import json
import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import bigfoot_gym  # noqa: F401
from bigfoot_agents import runs
from bigfoot_agents import train as T

REPO = Path(__file__).resolve().parents[1]
BIGFOOT_IDS = sorted(k for k in gym.registry if k.startswith("BigFoot-"))
#: A few hundred steps: tiny rollouts, one epoch, one evaluation episode.
TINY = [
    "--hyperparams",
    "n_steps=64",
    "batch_size=64",
    "n_epochs=1",
    "--eval-episodes",
    "1",
    "--final-eval-episodes",
    "1",
    "--no-progress-bar",
    "--verbose",
    "0",
]


def run_cli(*args, cwd=REPO, module=None):
    cmd = [sys.executable, *(["-m", module] if module else [str(REPO / "train.py")]), *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    log = tmp_path_factory.mktemp("runs")
    r = run_cli(
        "--env",
        "BigFoot-Speed-v0",
        "--timesteps",
        "256",
        "--n-envs",
        "2",
        "--log-dir",
        str(log),
        *TINY,
    )
    assert r.returncode == 0, r.stderr
    return log, log / "BigFoot-Speed-v0" / "ppo_s0", r


def test_smoke_run_writes_a_loadable_run_folder(first_run):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    _, run, r = first_run
    for name in (
        "model.zip",
        "vecnormalize.pkl",
        "config.yml",
        "command.txt",
        "summary.json",
        "evaluations.npz",
        "evaluations.csv",
        "progress.csv",
        "best_model.zip",
    ):
        assert (run / name).is_file(), name
    assert list((run / "monitor").glob("*.monitor.csv"))
    assert list((run / "checkpoints").glob("ppo_vecnormalize_*_steps.pkl"))
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["env_id"] == "BigFoot-Speed-v0" and cfg["n_envs"] == 2
    assert cfg["hyperparams"]["n_steps"] == 64 and cfg["hyperparams"]["learning_rate"] == "lin_3e-4"
    assert cfg["env_kwargs"] == T.load_hyperparams("BigFoot-Speed-v0")["env_kwargs"]
    assert cfg["normalize"]["norm_obs"] is True
    assert "--timesteps 256" in (run / "command.txt").read_text()
    summary = json.loads((run / "summary.json").read_text())
    assert summary["total_timesteps"] == summary["timesteps_run"] >= 256
    assert summary["steps_per_s"] > 0 and summary["final_eval"]["episodes"] == 1
    assert np.isfinite(summary["final_eval"]["mean_speed_mm_s"])
    ev = np.load(run / "evaluations.npz")
    # the run is 256 steps long: the evaluation frequency was cut to a quarter of it
    assert list(ev["timesteps"]) == [64, 128, 192, 256]
    assert ev["speed_mm_s"].shape == ev["results"].shape == (4, 1)
    assert "run folder" in r.stdout

    model = PPO.load(run / "model.zip", device="cpu")
    venv = VecNormalize.load(
        str(run / "vecnormalize.pkl"), DummyVecEnv([lambda: gym.make("BigFoot-Speed-v0")])
    )
    venv.training = False
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (1, 4) and np.all(np.isfinite(action))
    venv.close()


def test_resume_keeps_the_step_counter_and_statistics(first_run):
    log, run, _ = first_run
    first = json.loads((run / "summary.json").read_text())["total_timesteps"]
    r = run_cli("--resume", str(run), "--timesteps", "128", "--log-dir", str(log), *TINY)
    assert r.returncode == 0, r.stderr
    resumed = log / "BigFoot-Speed-v0" / "ppo_s0_2"
    summary = json.loads((resumed / "summary.json").read_text())
    assert summary["resumed_from"] == str(run / "model.zip")
    assert summary["total_timesteps"] == first + summary["timesteps_run"] >= first + 128
    # the normalization statistics went on from the loaded ones
    old = pickle.loads((run / "vecnormalize.pkl").read_bytes()).obs_rms.count
    new = pickle.loads((resumed / "vecnormalize.pkl").read_bytes()).obs_rms.count
    assert new > old > 256
    assert yaml.safe_load((resumed / "config.yml").read_text())["env_id"] == "BigFoot-Speed-v0"


def test_resume_from_a_checkpoint_finds_its_statistics(first_run):
    _, run, _ = first_run
    ckpt = sorted((run / "checkpoints").glob("ppo_*_steps.zip"))[0]
    model, stats, config = runs.model_files(ckpt)
    assert model == ckpt and stats is not None and stats.is_file()
    assert config == run / "config.yml"
    with pytest.raises(runs.RunFolderError, match="no model"):
        runs.model_files(run / "missing.zip")


def test_learning_curve_png(first_run, tmp_path):
    from bigfoot_agents.plots import learning_curve

    _, run, _ = first_run
    out = learning_curve(run, tmp_path / "curve.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_error_is_one_line_with_status_2():
    r = run_cli("--env", "BigFoot-Sped-v0")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("train.py: error: unknown environment id")
    assert "BigFoot-Speed-v0" in lines[0]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--env", "BigFoot-Speed-v0", "--env-kwargs", "trigger=sometimes"], "--env-kwargs"),
        (["--env", "BigFoot-Speed-v0", "--env-kwargs", "no_such_arg=1"], "--env-kwargs"),
        (["--env", "BigFoot-Speed-v0", "--env-kwargs", "trigger"], "key=value"),
        (["--env", "BigFoot-Speed-v0", "--hyperparams", "n_step=64"], "did you mean 'n_steps'"),
        (["--env", "BigFoot-Speed-v0", "--hyperparams", "learning_rate=exp_1"], "schedule"),
        (["--env", "BigFoot-Speed-v0", "--hyperparams", "seed=3"], "own options"),
        (["--env", "BigFoot-Speed-v0", "--timesteps", "0"], "--timesteps"),
        (["--env", "BigFoot-Speed-v0", "--vec-env", "ray"], "invalid choice"),
        (["--resume", "/nonexistent/run"], "no model"),
        ([], "--env is required"),
    ],
)
def test_usage_errors(argv, message, tmp_path, capsys):
    assert T.main([*argv, "--log-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("train.py: error:") and message in err
    assert not any(tmp_path.iterdir())  # no run folder for a refused command


def test_parse_values():
    assert T.parse_pairs(
        ["a=1", "b=2.5e-3", "c=(0, 3)", "d=period", "e=lin_3e-4", "f=True"], "--x"
    ) == {"a": 1, "b": 2.5e-3, "c": (0, 3), "d": "period", "e": "lin_3e-4", "f": True}


@pytest.mark.parametrize("env_id", BIGFOOT_IDS)
def test_every_env_has_a_complete_block(env_id):
    data = yaml.safe_load(T.DEFAULT_HYPERPARAMS.read_text())
    # rl_zoo3 reads an env's block alone, without the default: each block must merge it
    assert env_id in data and set(data["default"]) <= set(data[env_id])
    hp = T.load_hyperparams(env_id)
    kwargs = T.ppo_kwargs(hp)
    assert callable(kwargs["learning_rate"]) and kwargs["learning_rate"](1.0) == 3e-4
    assert isinstance(kwargs["policy_kwargs"], dict)
    assert T.resolve_normalize(hp)["gamma"] == hp["gamma"]
    assert hp["n_steps"] * hp["n_envs"] % hp["batch_size"] == 0


def test_rl_zoo3_trains_with_the_conf_file(tmp_path):
    # find_spec, not importorskip: importing rl_zoo3 patches gymnasium's TimeLimit in this
    # process (an extra "TimeLimit.truncated" info key), which other tests would then see
    if importlib.util.find_spec("rl_zoo3") is None:
        pytest.skip("rl_zoo3 is not installed")
    r = run_cli(
        "--algo",
        "ppo",
        "--env",
        "BigFoot-Uphill-v0",
        "--gym-packages",
        "bigfoot_gym",
        "--conf-file",
        str(T.DEFAULT_HYPERPARAMS),
        "-n",
        "200",
        "-f",
        str(tmp_path),
        "--hyperparams",
        "n_steps:64",
        "n_epochs:1",
        "--seed",
        "0",
        "--num-threads",
        "1",
        module="rl_zoo3.train",
    )
    assert r.returncode == 0, r.stderr[-2000:]
    models = list(tmp_path.glob("ppo/BigFoot-Uphill-v0_*/BigFoot-Uphill-v0.zip"))
    assert models, r.stdout[-2000:]
    assert (models[0].parent / "BigFoot-Uphill-v0" / "vecnormalize.pkl").is_file()


def test_vectorized_run_trains_on_the_batched_env(tmp_path):
    r = run_cli(
        "--env",
        "BigFoot-Speed-v0",
        "--timesteps",
        "256",
        "--n-envs",
        "4",
        "--vectorized",
        "--log-dir",
        str(tmp_path),
        *TINY,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    run = tmp_path / "BigFoot-Speed-v0" / "ppo_s0"
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["vec_env"] == "batched"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["total_timesteps"] >= 256
    from stable_baselines3 import PPO

    model = PPO.load(run / "model.zip")
    obs = gym.make("BigFoot-Speed-v0").reset(seed=0)[0]
    action, _ = model.predict(obs, deterministic=True)
    assert np.all(np.isfinite(action)) and action.shape == (4,)
