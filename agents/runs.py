"""Run folders: where a training run keeps its model, and reading them back.

A run folder ``<log-dir>/<env id>/<name>_s<seed>/`` (`new_run_dir`) holds the model
(``model.zip``), the VecNormalize statistics (``vecnormalize.pkl``), the resolved configuration
with the arguments it came from (``config.yml``) and the command line (``command.txt``), all
written by `bigfoot_agents.train` through `write_run_files`; `model_files` finds them again
beside any model zip of a run, and `read_config` / `config_env_kwargs` read the configuration
back, for resuming a run and for loading its agent. The committed agents under
``agents/pretrained/<env id>/`` are run folders too.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
CONFIG_FILE = "config.yml"
COMMAND_FILE = "command.txt"
SUMMARY_FILE = "summary.json"


class RunFolderError(ValueError):
    """A run folder, model or configuration that is missing or unreadable."""


def new_run_dir(log_dir: str | Path, env_id: str, name: str, seed: int) -> Path:
    """``<log_dir>/<env_id>/<name>_s<seed>``, or with ``_2``, ``_3``, ... if that exists."""
    base = Path(log_dir) / env_id
    path = base / f"{name}_s{seed}"
    k = 2
    while path.exists():
        path = base / f"{name}_s{seed}_{k}"
        k += 1
    path.mkdir(parents=True)
    return path


def write_run_files(run_dir: Path, config: dict[str, Any], command: str) -> None:
    """Save the configuration (``config.yml``, plain data) and the command beside the model."""
    import yaml

    (run_dir / CONFIG_FILE).write_text(yaml.safe_dump(config, sort_keys=False))
    (run_dir / COMMAND_FILE).write_text(command + "\n")


def model_files(path: str | Path) -> tuple[Path, Path | None, Path | None]:
    """The model, its VecNormalize statistics (or None) and its run's config (or None).

    ``path`` is a run folder (``model.zip``, ``vecnormalize.pkl``), a checkpoint
    (``checkpoints/ppo_<N>_steps.zip`` beside ``ppo_vecnormalize_<N>_steps.pkl``), a
    ``best_model.zip`` (beside ``best_vecnormalize.pkl``) or any model zip (statistics
    ``vecnormalize.pkl`` beside it). The config is the run folder's ``config.yml``.

    Raises:
        RunFolderError: there is no model at ``path``.
    """
    p = Path(path)
    if p.is_dir():
        model, stats = p / MODEL_FILE, p / VECNORMALIZE_FILE
    else:
        model = p
        m = re.fullmatch(r"(.*)_(\d+)_steps\.zip", p.name)
        if m:
            stats = p.with_name(f"{m.group(1)}_vecnormalize_{m.group(2)}_steps.pkl")
        elif p.name == "best_model.zip":
            stats = p.with_name("best_vecnormalize.pkl")
        else:
            stats = p.with_name(VECNORMALIZE_FILE)
    if not model.is_file():
        raise RunFolderError(f"no model at {str(model)!r}")
    config = None
    for folder in (model.parent, model.parent.parent):
        if (folder / CONFIG_FILE).is_file():
            config = folder / CONFIG_FILE
            break
    return model, (stats if stats.is_file() else None), config


def read_config(path: Path) -> dict[str, Any]:
    """A run's ``config.yml`` as a mapping (rl-zoo's list of pairs too; {} if neither).

    Raises:
        RunFolderError: PyYAML is missing or the file is not readable YAML.
    """
    try:
        import yaml
    except ModuleNotFoundError as err:
        raise RunFolderError(f"reading {path} needs PyYAML ({err})") from None
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        first = str(err).splitlines()[0]
        raise RunFolderError(f"{path} is not readable YAML: {first}") from None
    if isinstance(data, list) and all(isinstance(p, list) and len(p) == 2 for p in data):
        data = dict(data)
    return data if isinstance(data, dict) else {}


def config_env_kwargs(path: Path, env_id: str) -> dict[str, Any]:
    """The ``env_kwargs`` of a run's config (of its ``env_id`` block in an rl-zoo file).

    Raises:
        RunFolderError: as `read_config`, or ``env_kwargs`` is not a mapping.
    """
    data = read_config(path)
    if "env_kwargs" not in data and isinstance(data.get(env_id), dict):
        data = data[env_id]
    kw = data.get("env_kwargs") or {}
    if not isinstance(kw, dict):
        raise RunFolderError(f"{path}: env_kwargs must be a mapping")
    return dict(kw)


__all__ = [
    "COMMAND_FILE",
    "CONFIG_FILE",
    "MODEL_FILE",
    "RunFolderError",
    "SUMMARY_FILE",
    "VECNORMALIZE_FILE",
    "config_env_kwargs",
    "model_files",
    "new_run_dir",
    "read_config",
    "write_run_files",
]
