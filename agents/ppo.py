"""Trained PPO agents as policies: ``ppo`` (the pretrained agent of a task) and ``ppo:PATH``.

``PATH`` is a run folder of `bigfoot_agents.train` or a model zip in one (a checkpoint, the best
model); `bigfoot_agents.runs.model_files` finds its VecNormalize statistics and config. The
pretrained agents are the run folders ``agents/pretrained/<env id>/`` (`PRETRAINED_DIR`).
Stable-Baselines3 is imported only when an agent is loaded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bigfoot_agents.envs import make_env
from bigfoot_agents.policies import Policy, Unavailable, register_policy
from bigfoot_agents.runs import MODEL_FILE, RunFolderError, config_env_kwargs, model_files

#: The committed agents, one run folder per environment id.
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"

#: Environment arguments of a run's config that set the training conditions, not the agent's
#: interface: dropped when an agent is loaded, so that it is evaluated on the task as every
#: other policy is (pass them back with ``env_kwargs`` / ``--env-kwargs`` to evaluate there).
TRAINING_CONDITIONS = frozenset(
    {
        "slope_range_deg",
        "curriculum",
        "curriculum_step_deg",
        "curriculum_progress",
        "reset_noise_scale",
        "domain_randomization",
    }
)


class PPOPolicy(Policy):
    """A Stable-Baselines3 PPO model, with its VecNormalize observation statistics if saved.

    Attributes:
        name, env_id, env_kwargs, info: as `bigfoot_agents.policies.Policy`.
        model: the loaded PPO model.
        vecnormalize: the loaded `VecNormalize` (or None).
    """

    def __init__(self, name, env_id, model, obs_rms=None, env_kwargs=None, info=None):
        """Wrap a loaded model; ``obs_rms`` is a loaded `VecNormalize` (or None)."""
        super().__init__(name, env_id, env_kwargs or {}, info)
        self.model = model
        self.vecnormalize = obs_rms

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's predict, after normalising the observation as in training."""
        obs = np.asarray(observation, dtype=np.float32)
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(obs).astype(np.float32)
        return self.model.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )


def load_ppo(name: str, env_id: str, env_kwargs: dict | None = None) -> PPOPolicy:
    """``ppo`` (the pretrained agent of ``env_id``) or ``ppo:PATH`` (a model zip or run folder).

    A run folder holds ``model.zip`` and optionally ``vecnormalize.pkl`` and ``config.yml``
    (whose ``env_kwargs``, less the `TRAINING_CONDITIONS`, build the environment, over
    ``env_kwargs``); a checkpoint or best-model zip finds its statistics and config as
    `bigfoot_agents.runs.model_files` lays them out.

    Raises:
        Unavailable: no such model, SB3 missing, or a model that does not fit the task.
    """
    _, _, arg = name.partition(":")
    path = Path(arg) if arg else PRETRAINED_DIR / env_id
    model_zip = path / MODEL_FILE if path.is_dir() or not arg else path
    if not model_zip.is_file():
        if not arg:
            raise Unavailable(
                f"no pretrained PPO agent for {env_id} (agents/pretrained/{env_id}/model.zip "
                "does not exist yet); train one or pass --policy ppo:PATH"
            )
        raise Unavailable(f"--policy {name}: no model at {model_zip}")
    zip_path, vn_path, config = model_files(path)
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    except ModuleNotFoundError as err:
        raise Unavailable(
            f"--policy ppo needs stable-baselines3 (pip install -e '.[train]'): {err}"
        ) from None
    try:
        from_config = {} if config is None else config_env_kwargs(config, env_id)
    except RunFolderError as err:
        raise Unavailable(str(err)) from None
    trained_in = {k: from_config.pop(k) for k in list(from_config) if k in TRAINING_CONDITIONS}
    kwargs = {**(env_kwargs or {}), **from_config}
    try:
        env = make_env(env_id, **kwargs)
    except (TypeError, ValueError) as err:
        raise Unavailable(f"{config}: {env_id} rejects env_kwargs {kwargs}: {err}") from None
    try:
        model = PPO.load(str(zip_path), device="cpu")
    except Exception as err:  # a corrupt or foreign zip: report it on one line
        env.close()
        raise Unavailable(f"cannot load {zip_path}: {type(err).__name__}: {err}") from None
    for what, ms, es in (
        ("observation", model.observation_space, env.observation_space),
        ("action", model.action_space, env.action_space),
    ):
        if getattr(ms, "shape", None) != getattr(es, "shape", None):
            env.close()
            raise Unavailable(
                f"{zip_path}: the model's {what} space {ms.shape} does not fit {env_id} {es.shape}"
            )
    vn = None
    if vn_path is not None:
        vn = VecNormalize.load(str(vn_path), DummyVecEnv([lambda: env]))
        vn.training = False
        vn.norm_reward = False
    else:
        env.close()
    info = {
        "model": str(zip_path),
        "vecnormalize": None if vn_path is None else str(vn_path),
        "config": None if config is None else str(config),
        "training_conditions": trained_in,
    }
    return PPOPolicy(name, env_id, model, vn, kwargs, info)


@register_policy(
    "ppo", setting="PATH", note="the pretrained agent, or a model zip or run folder at PATH"
)
def ppo_policy(name: str, env_id: str, setting: str, env_kwargs: dict) -> PPOPolicy:
    """``ppo[:PATH]`` (the registered factory): see `load_ppo`."""
    return load_ppo(name, env_id, env_kwargs)


__all__ = ["PPOPolicy", "PRETRAINED_DIR", "TRAINING_CONDITIONS", "load_ppo", "ppo_policy"]
