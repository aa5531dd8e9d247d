"""The worked examples of docs/extending.md run as written."""

from __future__ import annotations

import re
import sys
import types
from pathlib import Path

import gymnasium as gym
import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"


def _examples() -> dict[str, str]:
    """The python blocks of the guide that start with ``# example: NAME``."""
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    out = {}
    for b in blocks:
        m = re.match(r"# example: (\w+)\n", b)
        if m:
            out[m.group(1)] = b
    return out


def _run(name: str, code: str) -> dict:
    """Execute ``code`` as the body of an importable module and return its namespace."""
    mod = types.ModuleType(f"bigfoot_example_{name}")
    sys.modules[mod.__name__] = mod
    try:
        exec(compile(code, f"{DOC.name}:{name}", "exec"), mod.__dict__)
    finally:
        sys.modules.pop(mod.__name__, None)
    return mod.__dict__


def test_the_guide_has_its_worked_examples_of_code():
    assert set(_examples()) == {"task", "scheme", "policy"}  # the friction law edits sources


def test_the_task_example_makes_a_single_and_a_batched_env():
    sys_mod = "bigfoot_example_task"
    try:
        sys.modules[sys_mod] = types.ModuleType(sys_mod)  # importable while the example runs
        mod = sys.modules[sys_mod]
        exec(compile(_examples()["task"], "extending.md:task", "exec"), mod.__dict__)
        ns = mod.__dict__
        assert type(ns["vec"]).__name__ == "StraightVectorEnv"
        assert "reward_heading" in ns["info"]
        assert gym.spec("BigFoot-Straight-v0").max_episode_steps == 400
        ns["vec"].close()
    finally:
        gym.registry.pop("BigFoot-Straight-v0", None)
        sys.modules.pop(sys_mod, None)


def test_the_scheme_example_walks_through_simulate(capsys):
    ns = _run("scheme", _examples()["scheme"])
    tr = ns["tr"]
    assert tr.status == "ok" and len(tr.impacts) > 0
    assert "stance switches" in capsys.readouterr().out


def test_the_policy_example_registers_and_acts():
    pytest.importorskip("stable_baselines3")
    from bigfoot_agents import policies

    try:
        ns = _run("policy", _examples()["policy"])
        assert (ns["action"] == -1.0).all()
        assert "gentle" in policies.registry()
    finally:
        policies._REGISTRY.pop("gentle", None)
