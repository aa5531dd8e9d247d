"""Property-based test of the environments over actions, slopes and randomized parameters."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import bigfoot_gym  # noqa: F401

_ENVS = {}


def _env(env_id, trigger, randomize):
    key = (env_id, trigger, randomize)
    if key not in _ENVS:
        dr = {"k_m": (0.7, 1.3), "c_r2": (0.5, 2.0), "L": (0.9, 1.1)} if randomize else None
        _ENVS[key] = gym.make(
            env_id, trigger=trigger, domain_randomization=dr, slope_range_deg=(-5.0, 10.0)
        ).unwrapped
    return _ENVS[key]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    env_id=st.sampled_from(["BigFoot-Speed-v0", "BigFoot-Uphill-v0", "BigFoot-Circle-v0"]),
    trigger=st.sampled_from(["heel_strike", "period"]),
    randomize=st.booleans(),
    seed=st.integers(0, 2**31 - 1),
    actions=st.lists(
        st.lists(st.floats(-3.0, 3.0), min_size=5, max_size=5), min_size=1, max_size=6
    ),
)
def test_any_actions_give_finite_observations_and_consistent_rewards(
    env_id, trigger, randomize, seed, actions
):
    env = _env(env_id, trigger, randomize)
    obs, _ = env.reset(seed=seed)
    n = env.action_space.shape[0]
    for a in actions:
        obs, r, term, trunc, info = env.step(np.array(a[:n], dtype=np.float32))
        assert env.observation_space.contains(obs)
        assert np.isfinite(r)
        assert r == sum(v for k, v in info.items() if k.startswith("reward_"))
        if term or trunc:
            break
