"""Train PPO (stable-baselines3) on the Big Foot environments.

``python train.py --env BigFoot-Uphill-v0`` reads the hyperparameters of the environment id from
``agents/hyperparams/ppo.yml`` (rl-baselines3-zoo format, with a ``default:`` block), trains with
a Monitor per environment, optional VecNormalize, TensorBoard and CSV logs, periodic
deterministic evaluation on a separate environment (`InfoEvalCallback`) and checkpoints that
carry the VecNormalize statistics, and keeps everything of a run in one folder
``<log-dir>/<env id>/<name>_s<seed>/`` (`bigfoot_agents.runs`; see `docs/TRAINING.md`).
Usage errors print one line ``train.py: error: ...`` to stderr and exit with status 2.

One environment step is one magnetic pulse, a step of variable simulated duration
(``info["step_duration"]``, s): the environments' rewards are used as they are and ``gamma``
discounts per pulse, not per simulated second.
"""

from __future__ import annotations

import argparse
import ast
import datetime
import difflib
import functools
import inspect
import json
import math
import shlex
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from bigfoot_agents.envs import check_env_id, make_env
from bigfoot_agents.runs import (
    MODEL_FILE,
    SUMMARY_FILE,
    VECNORMALIZE_FILE,
    RunFolderError,
    model_files,
    new_run_dir,
    read_config,
    write_run_files,
)

PROG = "train.py"
#: The hyperparameter file read by default.
DEFAULT_HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams" / "ppo.yml"
#: Vectorised environment classes; the default was the faster on two cores (docs/TRAINING.md).
VEC_ENVS = ("dummy", "subproc", "batched")
DEFAULT_VEC_ENV = "dummy"
#: Keys of a hyperparameter block that are not PPO keywords (rl-baselines3-zoo's meaning).
META_KEYS = ("n_envs", "n_timesteps", "normalize", "env_kwargs")
#: rl-baselines3-zoo keys that this trainer does not implement.
UNSUPPORTED_KEYS = (
    "frame_stack",
    "env_wrapper",
    "vec_env_wrapper",
    "callback",
    "monitor_kwargs",
    "noise_type",
    "noise_std",
)
#: PPO keywords that the trainer sets from its own options.
RESERVED_KEYS = ("env", "seed", "device", "verbose", "tensorboard_log", "_init_setup_model")
#: Keyword arguments of VecNormalize accepted in ``normalize``.
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon", "gamma")
#: Schedules given as strings ``lin_<initial value>`` (decaying linearly to 0).
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
#: Info entries written to the Monitor files (monitor/*.monitor.csv) at every episode end.
MONITOR_KEYWORDS = ("speed", "distance", "termination")
#: Evaluation seeds are offset from the training seed by this much.
EVAL_SEED_OFFSET = 10_000
#: Prefix of checkpoint files (``checkpoints/ppo_<steps>_steps.zip`` and
#: ``checkpoints/ppo_vecnormalize_<steps>_steps.pkl``).
CHECKPOINT_PREFIX = "ppo"


class TrainError(Exception):
    """A usage or configuration error, reported on one line with exit status 2."""


class _Parser(argparse.ArgumentParser):
    """Argument parser that raises `TrainError` instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Raise the parse error for `main` to report on one line."""
        raise TrainError(message)


# ---------------------------------------------------------------------------- parsing helpers
def final_eval_headline(fe: dict) -> str:
    """The task's own measure in a final evaluation: success, completion, or speed."""
    if fe.get("mean_success") is not None:
        return f", success {fe['mean_success']:.2f}"
    if fe.get("mean_completion") is not None:
        return f", completion {fe['mean_completion']:.2f}"
    if fe.get("mean_speed_mm_s") is not None:
        return f", speed {fe['mean_speed_mm_s']:.1f} mm/s"
    return ""


def parse_value(text: str) -> Any:
    """A command-line value, parsed as a Python literal where it is one.

    Numbers, bools, None, tuples, lists, dicts and quoted strings are parsed; anything else is
    kept as text (``trigger=period``, ``lin_3e-4``, ``dict(net_arch=[64])``).
    """
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return text


def parse_pairs(items: list[str] | None, option: str) -> dict[str, Any]:
    """``["key=value", ...]`` to a dict (values through `parse_value`)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise TrainError(f"{option}: {item!r} is not of the form key=value")
        out[key] = parse_value(value.strip())
    return out


def _eval_expression(text: str, what: str) -> Any:
    """Evaluate a zoo-style expression (``dict(...)``, ``nn.ReLU``): only ``dict`` and ``nn``.

    ``nn`` is torch.nn; no builtins are in scope.
    """
    import torch.nn as nn

    try:
        return eval(text, {"__builtins__": {}}, {"dict": dict, "nn": nn})  # noqa: S307
    except Exception as err:  # any error in the user's expression is a configuration error
        raise TrainError(f"{what} = {text!r} could not be evaluated ({err})") from None


def load_hyperparams(env_id: str, path: str | Path = DEFAULT_HYPERPARAMS) -> dict[str, Any]:
    """The hyperparameter block of ``env_id``: its entry merged over ``default:``.

    Raises:
        TrainError: if the file cannot be read, is not a mapping, or has neither an entry for
            ``env_id`` nor a ``default:`` block.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise TrainError(f"hyperparameter file {str(path)!r}: {err}") from None
    if not isinstance(data, dict):
        raise TrainError(f"hyperparameter file {str(path)!r} is not a mapping of env ids")
    default = data.get("default") or {}
    entry = data.get(env_id)
    if entry is None and not default:
        raise TrainError(f"{str(path)!r} has no block for {env_id!r} and no 'default:' block")
    if not isinstance(default, dict) or not isinstance(entry or {}, dict):
        raise TrainError(f"{str(path)!r}: the blocks must be mappings of hyperparameters")
    return {**default, **(entry or {})}


def resolve_normalize(hp: dict[str, Any]) -> dict[str, Any] | None:
    """VecNormalize keyword arguments of a block's ``normalize`` (None: no normalization).

    ``gamma`` defaults to the block's discount, as in rl-baselines3-zoo.
    """
    value = hp.get("normalize", False)
    if isinstance(value, str):
        value = _eval_expression(value, "normalize")
    if value is False or value is None:
        return None
    if value is True:
        value = {}
    if not isinstance(value, dict):
        raise TrainError(f"normalize = {value!r} must be true, false or a VecNormalize dict")
    for k in value:
        if k not in NORMALIZE_KEYS:
            raise TrainError(f"normalize: unknown VecNormalize argument {k!r}")
    kwargs = dict(value)
    if "gamma" in hp:
        kwargs.setdefault("gamma", hp["gamma"])
    return kwargs


def ppo_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """PPO keyword arguments of a hyperparameter block (schedules and policy_kwargs resolved).

    Raises:
        TrainError: on a key that PPO does not take, a reserved or unsupported key, or a value
            that cannot be resolved.
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import LinearSchedule

    allowed = set(inspect.signature(PPO.__init__).parameters) - {"self"}
    out: dict[str, Any] = {}
    for key, value in hp.items():
        if key in META_KEYS:
            continue
        if key in UNSUPPORTED_KEYS:
            raise TrainError(f"hyperparameter {key!r} is not supported by {PROG}")
        if key in RESERVED_KEYS:
            raise TrainError(f"hyperparameter {key!r} is set by {PROG}'s own options")
        if key not in allowed:
            close = difflib.get_close_matches(key, sorted(allowed), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise TrainError(f"unknown PPO hyperparameter {key!r}{hint}")
        if key in SCHEDULE_KEYS and isinstance(value, str):
            kind, _, initial = value.partition("_")
            try:
                start = float(initial)
            except ValueError:
                start = math.nan
            if kind != "lin" or not math.isfinite(start) or start <= 0:
                raise TrainError(f"{key} = {value!r}: a schedule must be 'lin_<positive number>'")
            value = LinearSchedule(start, 0.0, 1.0)
        elif key == "policy_kwargs" and isinstance(value, str):
            value = _eval_expression(value, "policy_kwargs")
            if not isinstance(value, dict):
                raise TrainError("policy_kwargs must evaluate to a dict")
        out[key] = value
    out.setdefault("policy", "MlpPolicy")
    return out


def _plain(value: Any) -> Any:
    """A value as YAML-safe plain data (tuples become lists)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, int, float)) or value is None:
        return value
    if isinstance(value, str):
        return str(value)
    return repr(value)


# ---------------------------------------------------------------------------- environments
def check_env_kwargs(env_id: str, env_kwargs: dict[str, Any]) -> None:
    """Build the environment once with ``env_kwargs``; raise `TrainError` if it refuses them."""
    try:
        env = make_env(env_id, **env_kwargs)
        env.reset(seed=0)
    except (TypeError, ValueError) as err:
        msg = " ".join(str(err).split())
        raise TrainError(f"--env-kwargs: {env_id} does not accept {env_kwargs!r}: {msg}") from None
    env.close()


def make_vec(
    env_id: str,
    n_envs: int,
    seed: int,
    env_kwargs: dict[str, Any],
    vec_env: str,
    monitor_dir: Path | None,
):
    """A vectorised environment of ``n_envs`` copies, each wrapped in a Monitor.

    ``vec_env`` "batched" is the package's batched environment (`BigFootSB3VecEnv`: every robot
    stepped in one numba call, parallel over the cores) under one `VecMonitor`.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if vec_env == "batched":
        from bigfoot_gym.envs.sb3_vec import BigFootSB3VecEnv

        venv = BigFootSB3VecEnv(env_id, num_envs=n_envs, **env_kwargs)
        venv.seed(seed)
        if monitor_dir is not None:
            monitor_dir.mkdir(parents=True, exist_ok=True)
        return VecMonitor(
            venv,
            filename=None if monitor_dir is None else str(monitor_dir / "batched"),
            info_keywords=MONITOR_KEYWORDS,
        )
    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    return make_vec_env(
        functools.partial(make_env, env_id),
        n_envs=n_envs,
        seed=seed,
        env_kwargs=env_kwargs,
        monitor_dir=None if monitor_dir is None else str(monitor_dir),
        monitor_kwargs={"info_keywords": MONITOR_KEYWORDS},
        vec_env_cls=cls,
    )


# ---------------------------------------------------------------------------- command line
def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (see `docs/TRAINING.md`)."""
    p = _Parser(
        prog=PROG,
        description="Train PPO on a Big Foot environment; hyperparameters per env id from "
        "agents/hyperparams/ppo.yml. Step counts are environment steps (magnetic pulses).",
    )
    p.add_argument("--env", help="environment id, e.g. BigFoot-Uphill-v0")
    p.add_argument(
        "--timesteps",
        type=int,
        help="environment steps to train (default: the block's n_timesteps; with --resume, "
        "steps added to the loaded model's counter)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--n-envs", type=int, help="parallel environments (default: the block's n_envs)")
    p.add_argument("--log-dir", default="runs", help="folder of the run folders (default runs)")
    p.add_argument("--name", default="ppo", help="run name: <log-dir>/<env>/<name>_s<seed>")
    p.add_argument("--resume", help="run folder or checkpoint .zip to continue from")
    p.add_argument(
        "--eval-freq",
        type=int,
        default=25_000,
        help="evaluate every N steps (default 25000; at most a quarter of the run; 0: only at "
        "the end)",
    )
    p.add_argument("--eval-episodes", type=int, default=5, help="episodes per evaluation (5)")
    p.add_argument(
        "--final-eval-episodes", type=int, default=10, help="episodes of the final evaluation (10)"
    )
    p.add_argument(
        "--save-freq",
        type=int,
        default=100_000,
        help="checkpoint every N steps (default 100000; at most half the run; 0: none)",
    )
    p.add_argument(
        "--env-kwargs", nargs="*", metavar="KEY=VALUE", help="environment arguments (SI units)"
    )
    p.add_argument("--hyperparams", nargs="*", metavar="KEY=VALUE", help="override hyperparameters")
    p.add_argument("--conf-file", default=str(DEFAULT_HYPERPARAMS), help="hyperparameter file")
    p.add_argument(
        "--vec-env",
        choices=VEC_ENVS,
        default=DEFAULT_VEC_ENV,
        help="vectorised env class: SB3's DummyVecEnv or SubprocVecEnv over single envs, or "
        "the batched env (all robots in one numba call)",
    )
    p.add_argument(
        "--vectorized",
        action="store_const",
        const="batched",
        dest="vec_env",
        help="train on the batched env (same as --vec-env batched)",
    )
    p.add_argument("--device", default="cpu", help="torch device (default cpu)")
    p.add_argument("--torch-threads", type=int, default=1, help="torch CPU threads (default 1)")
    p.add_argument(
        "--progress-bar",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="SB3's progress bar (default on)",
    )
    p.add_argument("--verbose", type=int, choices=(0, 1), default=1, help="SB3 verbosity")
    return p


def _validate(args: argparse.Namespace) -> None:
    for name in ("timesteps", "n_envs"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise TrainError(f"--{name.replace('_', '-')} = {v} must be >= 1")
    for name in ("eval_freq", "save_freq"):
        if getattr(args, name) < 0:
            raise TrainError(f"--{name.replace('_', '-')} must be >= 0")
    for name in ("eval_episodes", "final_eval_episodes", "torch_threads"):
        if getattr(args, name) < 1:
            raise TrainError(f"--{name.replace('_', '-')} must be >= 1")
    if args.seed < 0:
        raise TrainError("--seed must be >= 0")


def prepare(argv: list[str]) -> dict[str, Any]:
    """Parse and validate the command line into a resolved configuration (no training).

    Raises:
        TrainError: on any usage or configuration error.
    """
    args = build_parser().parse_args(argv)
    _validate(args)
    resume = None
    old: dict[str, Any] = {}
    if args.resume:
        try:
            model, stats, config = model_files(args.resume)
            old = {} if config is None else read_config(config)
        except RunFolderError as err:
            raise TrainError(f"--resume: {err}") from None
        resume = {"model": str(model), "vecnormalize": None if stats is None else str(stats)}
    env_id = args.env or old.get("env_id")
    if not env_id:
        raise TrainError("--env is required (e.g. --env BigFoot-Uphill-v0)")
    if old.get("env_id") and old["env_id"] != env_id:
        raise TrainError(f"--resume: the run was trained on {old['env_id']}, not {env_id}")
    try:
        check_env_id(env_id)
    except ValueError as err:
        raise TrainError(str(err)) from None
    if old:
        hp = dict(old.get("hyperparams") or {})
    else:
        hp = load_hyperparams(env_id, args.conf_file)
    overrides = parse_pairs(args.hyperparams, "--hyperparams")
    hp.update(overrides)
    env_kwargs = dict(hp.get("env_kwargs") or {})
    env_kwargs.update(parse_pairs(args.env_kwargs, "--env-kwargs"))
    if env_kwargs:
        hp["env_kwargs"] = env_kwargs
    n_envs = args.n_envs or int(hp.get("n_envs", 1))
    hp["n_envs"] = n_envs
    timesteps = args.timesteps or int(hp.get("n_timesteps", 1_000_000))
    if args.timesteps:
        hp["n_timesteps"] = timesteps
    check_env_kwargs(env_id, env_kwargs)
    ppo_kwargs(hp)  # raises on unknown keys and unresolvable values before any run folder exists
    normalize = resolve_normalize(hp)
    if resume and normalize is not None and resume["vecnormalize"] is None:
        raise TrainError(
            f"--resume: the run is normalized but no VecNormalize statistics were found "
            f"beside {resume['model']!r}"
        )
    # at least four evaluations and two checkpoints in a short run
    eval_freq = min(args.eval_freq, max(timesteps // 4, n_envs)) if args.eval_freq else 0
    save_freq = min(args.save_freq, max(timesteps // 2, n_envs)) if args.save_freq else 0
    return {
        "env_id": env_id,
        "algo": "ppo",
        "seed": args.seed,
        "n_envs": n_envs,
        "timesteps": timesteps,
        "vec_env": args.vec_env,
        "device": args.device,
        "torch_threads": args.torch_threads,
        "eval_freq": eval_freq,
        "eval_episodes": args.eval_episodes,
        "final_eval_episodes": args.final_eval_episodes,
        "save_freq": save_freq,
        "env_kwargs": env_kwargs,
        "hyperparams": hp,
        "hyperparams_overrides": overrides,
        "conf_file": None if old else str(Path(args.conf_file).resolve()),
        "normalize": normalize,
        "resume": resume,
        "log_dir": args.log_dir,
        "name": args.name,
        "progress_bar": args.progress_bar,
        "verbose": args.verbose,
    }


# ---------------------------------------------------------------------------- training
def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    import bigfoot_gym

    return {
        "bigfoot_gym": str(bigfoot_gym.__version__),
        "stable_baselines3": str(stable_baselines3.__version__),
        "torch": str(torch.__version__),
        "gymnasium": str(gymnasium.__version__),
        "python": sys.version.split()[0],
    }


def _logger(run_dir: Path, verbose: int):
    from stable_baselines3.common.logger import configure

    formats = ["csv"] + (["stdout"] if verbose else [])
    try:
        import tensorboard  # noqa: F401

        formats.append("tensorboard")
    except ImportError:
        print(f"{PROG}: tensorboard is not installed; logging to CSV only", file=sys.stderr)
    return configure(str(run_dir), formats)


def train(cfg: dict[str, Any], command: str) -> dict[str, Any]:
    """Train as configured by `prepare`; writes the run folder and returns the summary.

    Raises:
        TrainError: if PPO refuses the hyperparameters.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from bigfoot_agents.callbacks import EpisodeMetricsCallback, InfoEvalCallback, mean_metrics

    torch.set_num_threads(cfg["torch_threads"])
    kwargs = ppo_kwargs(cfg["hyperparams"])
    run_dir = new_run_dir(cfg["log_dir"], cfg["env_id"], cfg["name"], cfg["seed"])
    cfg = {**cfg, "run_dir": str(run_dir)}
    config_out = {
        **{k: _plain(v) for k, v in cfg.items()},
        "created": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "versions": _versions(),
    }
    write_run_files(run_dir, config_out, command)
    t_setup = time.perf_counter()

    env_id, n_envs, seed = cfg["env_id"], cfg["n_envs"], cfg["seed"]
    venv = make_vec(env_id, n_envs, seed, cfg["env_kwargs"], cfg["vec_env"], run_dir / "monitor")
    # the evaluation env is wrapped like the training env (EvalCallback syncs VecNormalize
    # statistics through the wrapper chain)
    eval_kind = "batched" if cfg["vec_env"] == "batched" else "dummy"
    eval_venv = make_vec(env_id, 1, seed + EVAL_SEED_OFFSET, cfg["env_kwargs"], eval_kind, None)
    norm = cfg["normalize"]
    resume = cfg["resume"]
    try:
        if norm is not None:
            if resume:
                venv = VecNormalize.load(resume["vecnormalize"], venv)
                venv.training = True
                eval_venv = VecNormalize.load(resume["vecnormalize"], eval_venv)
            else:
                venv = VecNormalize(venv, **norm)
                eval_venv = VecNormalize(eval_venv, **{**norm, "norm_reward": False})
            eval_venv.training = False
            eval_venv.norm_reward = False
        if resume:
            overrides = ppo_kwargs(cfg["hyperparams_overrides"])
            overrides.pop("policy", None)
            model = PPO.load(resume["model"], env=venv, device=cfg["device"], **overrides)
            model.set_random_seed(seed)
        else:
            model = PPO(env=venv, seed=seed, device=cfg["device"], verbose=cfg["verbose"], **kwargs)
    except (TypeError, ValueError, AssertionError, KeyError) as err:
        venv.close()
        eval_venv.close()
        shutil.rmtree(run_dir, ignore_errors=True)
        raise TrainError(f"PPO refused the configuration: {' '.join(str(err).split())}") from None
    model.set_logger(_logger(run_dir, cfg["verbose"]))
    steps_before = model.num_timesteps

    eval_cb = InfoEvalCallback(
        eval_venv,
        log_dir=run_dir,
        eval_seed=seed + EVAL_SEED_OFFSET,
        n_eval_episodes=cfg["eval_episodes"],
        eval_freq=max(cfg["eval_freq"] // n_envs, 1) if cfg["eval_freq"] else 0,
        best_model_save_path=str(run_dir),
        deterministic=True,
        verbose=cfg["verbose"],
    )
    callbacks = [EpisodeMetricsCallback(), eval_cb]
    if cfg["save_freq"]:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(cfg["save_freq"] // n_envs, 1),
                save_path=str(run_dir / "checkpoints"),
                name_prefix=CHECKPOINT_PREFIX,
                save_vecnormalize=True,
            )
        )
    setup_s = time.perf_counter() - t_setup
    interrupted = False
    t0 = time.perf_counter()
    try:
        model.learn(
            total_timesteps=cfg["timesteps"],
            callback=CallbackList(callbacks),
            reset_num_timesteps=resume is None,
            progress_bar=cfg["progress_bar"],
        )
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - t0
    steps = model.num_timesteps - steps_before
    model.save(run_dir / MODEL_FILE)
    if model.get_vec_normalize_env() is not None:
        model.get_vec_normalize_env().save(str(run_dir / VECNORMALIZE_FILE))

    t_eval = time.perf_counter()
    rewards, lengths, episodes = eval_cb.evaluate_now(cfg["final_eval_episodes"])
    final_eval = {
        "episodes": len(rewards),
        "deterministic": True,
        "mean_reward": float(sum(rewards) / len(rewards)),
        "std_reward": float(_std(rewards)),
        "mean_ep_length": float(sum(lengths) / len(lengths)),
        **{f"mean_{k}": v for k, v in mean_metrics(episodes).items()},
        "wall_time_s": time.perf_counter() - t_eval,
    }
    best = None
    if eval_cb.evaluations_timesteps:
        means = [float(sum(r) / len(r)) for r in eval_cb.evaluations_results]
        k = max(range(len(means)), key=means.__getitem__)
        best = {"timesteps": int(eval_cb.evaluations_timesteps[k]), "mean_reward": means[k]}
    summary = {
        "env_id": env_id,
        "run_dir": str(run_dir),
        "seed": seed,
        "n_envs": n_envs,
        "vec_env": cfg["vec_env"],
        "device": cfg["device"],
        "timesteps_requested": cfg["timesteps"],
        "timesteps_run": int(steps),
        "total_timesteps": int(model.num_timesteps),
        "resumed_from": None if resume is None else resume["model"],
        "interrupted": interrupted,
        "setup_s": setup_s,
        "wall_time_s": wall,
        "steps_per_s": steps / wall if wall > 0 else None,
        "evaluations": len(eval_cb.evaluations_timesteps),
        "best_eval": best,
        "final_eval": final_eval,
    }
    (run_dir / SUMMARY_FILE).write_text(json.dumps(summary, indent=2) + "\n")
    venv.close()
    eval_venv.close()
    return summary


def _std(values: list[float]) -> float:
    m = sum(values) / len(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / len(values))


def _error(message: str) -> int:
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0, 2 on a usage error, 130 on Ctrl-C)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = prepare(argv)
        summary = train(cfg, shlex.join(["python", PROG, *argv]))
    except TrainError as err:
        return _error(str(err))
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    fe = summary["final_eval"]
    line = (
        f"{summary['env_id']}: {summary['timesteps_run']} steps in {summary['wall_time_s']:.1f} s "
        f"({summary['steps_per_s'] or 0:.0f} steps/s); final deterministic eval: "
        f"return {fe['mean_reward']:.1f} +/- {fe['std_reward']:.1f}"
    )
    line += final_eval_headline(fe)
    print(f"{line}; run folder {summary['run_dir']}")
    return 130 if summary["interrupted"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
