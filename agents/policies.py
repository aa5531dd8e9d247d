"""Policies by name: the `Policy` interface and the one registry of named policies.

A module makes a policy available by decorating its factory with `register_policy`; its name
is then what ``make_policy``, ``bigfoot evaluate --policy`` and ``bigfoot evaluate --all`` know.
A factory is called as ``factory(name, env_id, setting, env_kwargs)``: ``name`` is the full
name (``heel-strike:22.5/10``), ``setting`` the text after its colon ("" without one),
``env_kwargs`` further environment keyword arguments. The package's own policies are those of
`BUILTIN_MODULES` (the baselines and the PPO agents), imported on the first look-up.

Example, a policy that always sends the same action::

    @register_policy("zero", note="the zero action")
    def zero(name, env_id, setting, env_kwargs):
        env = make_env(env_id, **env_kwargs)
        action = np.zeros(env.action_space.shape, dtype=np.float32)
        env.close()
        return ConstantPolicy(name, env_id, env_kwargs, action)
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from bigfoot_agents.envs import check_env_id, make_env, task_kind

#: Modules whose import registers the package's own policies, in the order they are listed.
BUILTIN_MODULES = ("bigfoot_agents.baselines", "bigfoot_agents.ppo")


class Unavailable(ValueError):
    """A policy that cannot be built yet: its stored data or its trained model is missing."""


class Policy:
    """A policy bound to one environment id, with the environment keyword arguments it needs.

    Subclasses implement `_act` (or `predict`). `predict` accepts one observation (1-D) or a
    batch (2-D), like Stable-Baselines3; the recurrent ``state`` is the per-environment step
    counter of scripted policies (None for memoryless ones).

    Attributes:
        name: the policy's full name (e.g. ``heel-strike:22.5/10``).
        env_id: registered environment id.
        env_kwargs: keyword arguments for ``gym.make(env_id, ...)``.
        info: a JSON-able description (pulse in paper units, trigger, data source, ...).
    """

    stateful = False

    def __init__(self, name: str, env_id: str, env_kwargs: dict, info: dict | None = None):
        """Store the policy's identity; see the class docstring."""
        self.name = name
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs)
        self.info = dict(info or {})

    def make_env(self, **extra):
        """``gym.make(env_id)`` with the policy's keyword arguments (``extra`` added)."""
        return make_env(self.env_id, **{**self.env_kwargs, **extra})

    def predict(
        self,
        observation,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Action(s) for an observation or a batch of them (SB3's signature).

        Args:
            observation: one observation (1-D) or a batch (2-D).
            state: the previous call's returned state (step counters), or None at the start.
            episode_start: per environment, True where an episode starts (resets the counter).
            deterministic: accepted for compatibility; every baseline is deterministic.

        Returns:
            (action, state): the action (batch) as float32 and the next state.
        """
        obs = np.asarray(observation)
        single = obs.ndim == 1
        n = 1 if single else obs.shape[0]
        if self.stateful:
            k = np.zeros(n, dtype=np.int64) if state is None else np.array(state, dtype=np.int64)
            if k.shape != (n,):
                raise ValueError(f"state must hold one step counter per observation, got {k.shape}")
            if episode_start is not None:
                k = np.where(np.asarray(episode_start, dtype=bool).reshape(n), 0, k)
            actions = np.stack([self._act(int(i)) for i in k])
            new_state = k + 1
        else:
            actions = np.stack([self._act(0)] * n)
            new_state = None
        return (actions[0] if single else actions), new_state

    def _act(self, step: int) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, observation) -> np.ndarray:
        """Memoryless use (``policy(obs) -> action``), for memoryless policies only."""
        if self.stateful:
            raise TypeError(f"{self.name} keeps a step count; call predict with its state")
        return self.predict(observation)[0]

    def __repr__(self) -> str:
        """Name, environment and keyword arguments."""
        return f"{type(self).__name__}({self.name!r}, {self.env_id!r}, {self.env_kwargs!r})"


#: The factory of a named policy: (name, env_id, setting, env_kwargs) -> policy.
Factory = Callable[[str, str, str, dict], Any]


@dataclass(frozen=True)
class PolicyEntry:
    """A registered policy.

    Attributes:
        name: the name before the colon (``heel-strike``).
        factory: builds the policy (see the module docstring).
        setting: what may follow the colon, for the usage text (``P_L/P_Area``), or None when
            the policy takes no setting.
        note: a few words for the usage text.
        kinds: the task kinds the policy applies to (None: every kind).
        report: the names ``bigfoot evaluate --all`` evaluates.
    """

    name: str
    factory: Factory
    setting: str | None = None
    note: str = ""
    kinds: tuple[str, ...] | None = None
    report: tuple[str, ...] = ()

    def usage(self) -> str:
        """The name as the command line takes it, e.g. ``scripted[:P_L/P_Area] (...)``."""
        text = self.name + (f"[:{self.setting}]" if self.setting else "")
        notes = [self.note] if self.note else []
        if self.kinds is not None:
            notes.append(f"{' and '.join(self.kinds)} tasks")
        return text + (f" ({'; '.join(notes)})" if notes else "")


_REGISTRY: dict[str, PolicyEntry] = {}


def register_policy(
    name: str,
    *,
    setting: str | None = None,
    note: str = "",
    kinds: tuple[str, ...] | None = None,
    report: tuple[str, ...] | None = None,
) -> Callable[[Factory], Factory]:
    """Decorator: register ``factory`` as the policy ``name`` (see `PolicyEntry`).

    ``report`` defaults to ``(name,)``.

    Raises:
        ValueError: ``name`` is empty, holds a colon, or names another registered factory.
    """
    if not name or ":" in name:
        raise ValueError(f"policy name {name!r} must be non-empty and without a colon")

    def decorate(factory: Factory) -> Factory:
        old = _REGISTRY.get(name)
        if old is not None and _origin(old.factory) != _origin(factory):
            raise ValueError(f"policy {name!r} is registered already (by {old.factory!r})")
        _REGISTRY[name] = PolicyEntry(
            name, factory, setting, note, kinds, (name,) if report is None else tuple(report)
        )
        return factory

    return decorate


def _origin(factory: Factory) -> tuple[str | None, str | None]:
    """Where a factory is defined (a module imported again registers the same names again)."""
    return getattr(factory, "__module__", None), getattr(factory, "__qualname__", None)


def registry() -> dict[str, PolicyEntry]:
    """The registered policies by name: those of `BUILTIN_MODULES` first, in their order."""
    for module in BUILTIN_MODULES:
        importlib.import_module(module)

    def rank(entry: PolicyEntry) -> int:
        module = getattr(entry.factory, "__module__", None)
        return BUILTIN_MODULES.index(module) if module in BUILTIN_MODULES else len(BUILTIN_MODULES)

    return {e.name: e for e in sorted(_REGISTRY.values(), key=rank)}


def policy_usage() -> str:
    """The registered names as the command line takes them, one after another."""
    return ", ".join(e.usage() for e in registry().values())


def report_policies() -> list[str]:
    """The names ``bigfoot evaluate --all`` evaluates, in the order of its tables."""
    return [n for e in registry().values() for n in e.report]


def applies(name: str, kind: str) -> bool:
    """Whether the policy called ``name`` applies to tasks of ``kind`` (False if unknown)."""
    entry = registry().get(name.partition(":")[0])
    return entry is not None and (entry.kinds is None or kind in entry.kinds)


def make_policy(name: str, env_id: str, env_kwargs: dict | None = None):
    """The policy called ``name`` for ``env_id`` (see `policy_usage` for the names).

    Args:
        name: e.g. ``heel-strike``, ``heel-strike:22.5/10``, ``constant-pulse-wave:5/10``,
            ``scripted``, ``best-constant``, ``ppo``, ``ppo:PATH``.
        env_id: registered environment id.
        env_kwargs: further environment keyword arguments (e.g. ``params``); the policy's
            own (a baseline's trigger, an agent's action ranges) take precedence.

    Raises:
        ValueError: unknown name, a malformed setting, a policy that does not apply to the
            task; `Unavailable` when its stored data or model is missing.
    """
    check_env_id(env_id)
    if not isinstance(name, str) or not name:
        raise ValueError("policy name must be a non-empty string")
    base, _, setting = name.partition(":")
    entry = registry().get(base)
    if entry is None:
        raise ValueError(f"unknown policy {name!r}; one of: {policy_usage()}")
    if entry.kinds is not None and task_kind(env_id) not in entry.kinds:
        raise ValueError(f"policy {base!r} needs a {' or '.join(entry.kinds)} task, not {env_id}")
    return entry.factory(name, env_id, setting, dict(env_kwargs or {}))


def describe(policy: Any) -> dict:
    """The JSON-able description of a policy (its ``info`` and keyword arguments)."""
    kw = {k: v for k, v in getattr(policy, "env_kwargs", {}).items() if _jsonable(v)}
    return {"name": policy.name, "env_kwargs": kw, **getattr(policy, "info", {})}


def _jsonable(v) -> bool:
    try:
        json.dumps(v)
    except (TypeError, ValueError):
        return False
    return True


__all__ = [
    "BUILTIN_MODULES",
    "Policy",
    "PolicyEntry",
    "Unavailable",
    "applies",
    "describe",
    "make_policy",
    "policy_usage",
    "register_policy",
    "registry",
    "report_policies",
]
