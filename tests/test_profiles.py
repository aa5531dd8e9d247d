"""Model profiles: the paper's and the prototype's parameter sets, selectable everywhere."""

from __future__ import annotations

import dataclasses
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import bigfoot_gym  # noqa: F401  (registers the environments)
from bigfoot_gym import BigFootParams
from bigfoot_gym.analysis import reproduce, sweep_cli
from bigfoot_gym.cli import main
from bigfoot_gym.model.params import PROFILE_NAMES, PROFILES
from tests.test_vector import _compare

DEG = math.pi / 180


def test_the_paper_profile_is_the_defaults():
    assert PROFILE_NAMES == ("paper", "prototype")
    assert BigFootParams.profile() == BigFootParams.profile("paper") == BigFootParams()


def test_the_prototype_profile_and_the_provenance_of_each_difference():
    proto = BigFootParams.profile("prototype")
    paper = BigFootParams()
    differ = {
        f.name
        for f in dataclasses.fields(proto)
        if getattr(proto, f.name) != getattr(paper, f.name)
    }
    assert differ == set(PROFILES["prototype"]) >= {"coil_cutoff_hz", "field_frame", "mu"}
    assert "foot_outer" in differ
    assert proto.coil_cutoff_hz == 5.0 and proto.field_frame == "space"
    for name, (value, note) in PROFILES["prototype"].items():
        assert getattr(proto, name) == value
        assert note.split(":")[0] in ("measured", "dimensions", "calibrated", "convention"), note
        assert len(note) > 40, name
    # changes on top of a profile
    q = BigFootParams.profile("prototype", coil_cutoff_hz=2.0)
    assert q.coil_cutoff_hz == 2.0 and q.field_frame == "space"


@pytest.mark.parametrize("name", ["lab", "", "Paper", 3, None])
def test_an_unknown_profile_is_refused_with_the_known_ones(name):
    with pytest.raises(ValueError, match="'paper', 'prototype'"):
        BigFootParams.profile(name)


def test_profile_changes_are_validated():
    with pytest.raises(ValueError, match="unknown field"):
        BigFootParams.profile("prototype", coil_cutof_hz=2.0)
    with pytest.raises(ValueError, match=r"coil_cutoff_hz = -1.0 Hz is outside"):
        BigFootParams.profile("prototype", coil_cutoff_hz=-1.0)


@pytest.mark.parametrize("env_id", ["BigFoot-Speed-v0", "BigFoot-Square-v0"])
def test_environments_take_a_profile(env_id):
    env = gym.make(env_id, profile="prototype")
    assert env.unwrapped.params == BigFootParams.profile("prototype")
    assert env.unwrapped.profile == "prototype"
    env.reset(seed=0)
    assert env.unwrapped._stepper.params.coil_cutoff_hz == 5.0
    assert gym.make(env_id).unwrapped.params == BigFootParams()
    with pytest.raises(ValueError, match="not one of 'paper', 'prototype'"):
        gym.make(env_id, profile="hardware")
    with pytest.raises(ValueError, match="not both"):
        gym.make(env_id, profile="prototype", params=BigFootParams())


def test_the_batched_env_takes_a_profile_and_matches_the_single_one():
    seen, vec = _compare("BigFoot-Speed-v0", n=3, steps=10, trigger="period", profile="prototype")
    assert vec.env.params.coil_cutoff_hz == 5.0


@pytest.mark.parametrize(
    "dr",
    [
        {"coil_cutoff_hz": (1.0,)},
        {"coil_cutoff_hz": (2.0, 1.0)},
        {"coil_cutoff_hz": (-1.0, 1.0)},
        {"coil_cutoff_hz": (0.5, math.inf)},
        {"coil_cutoff_hz": "wide"},
        {"field_frame": (0.5, 2.0)},
        {"no_such": (0.5, 2.0)},
    ],
)
def test_bad_domain_randomization_is_refused_at_construction(dr):
    with pytest.raises(ValueError, match="domain_randomization"):
        gym.make("BigFoot-Speed-v0", domain_randomization=dr)


def test_domain_randomization_ranges_over_the_cut_off_and_the_noise():
    """Per episode: the coils' cut-off drawn in its range, the observation noise scaled;
    the batched env draws the same, bit for bit."""
    dr = {"coil_cutoff_hz": (0.5, 2.0), "obs_noise": (0.0, 3.0)}
    env = gym.make("BigFoot-Speed-v0", profile="prototype", domain_randomization=dr, obs_noise=0.01)
    cuts, spread = set(), []
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        cuts.add(env.unwrapped._stepper.params.coil_cutoff_hz)
        spread.append(abs(float(obs[0])))  # leg angle 0 at rest: only noise
    assert len(cuts) == 6 and all(2.5 <= c <= 10.0 for c in cuts)
    assert max(spread) > 3 * min(spread)
    # a noise factor of 0 silences the noise
    quiet = gym.make(
        "BigFoot-Speed-v0", domain_randomization={"obs_noise": (0.0, 0.0)}, obs_noise=0.01
    )
    obs, _ = quiet.reset(seed=1)
    assert obs[0] == 0.0
    _compare(
        "BigFoot-Speed-v0",
        n=3,
        steps=8,
        trigger="period",
        profile="prototype",
        domain_randomization=dr,
        obs_noise=0.01,
    )


def test_the_cli_runs_a_profile(capsys):
    assert main(["simulate", "--profile", "prototype", "--duration", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["profile"] == "prototype"
    assert main(["simulate", "--duration", "0.3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["profile"] == "paper"
    assert main(["sweep", "--profile", "hardware"]) == 2


def test_sweep_and_reproduce_tasks_carry_the_profile(monkeypatch):
    """The grid's worker tasks build the profile's parameters (what a ladder runs with)."""
    cfg = dataclasses.replace(reproduce.QUICK, profile="prototype")
    tasks = reproduce.grid_tasks(cfg)
    assert tasks and all(t["profile"] == "prototype" for t in tasks)
    seen = []

    def ladder(params, *args, **kwargs):
        seen.append(params)
        raise StopIteration

    monkeypatch.setattr(sweep_cli, "slope_ladder", ladder)
    task = {**tasks[0], "warmup_pulse_length_ms": None}
    with pytest.raises(StopIteration):
        sweep_cli.ladder_task(task)
    assert seen == [BigFootParams.profile("prototype")]
    assert np.isfinite(seen[0].coil_cutoff_hz)


def test_the_side_by_side_comparison_runs_each_profile():
    """`analysis.profiles` (the table of docs/model.md) on short runs: one column per profile.

    The prototype's 5 Hz coils do not lift a foot under the paper's 22.5 ms pulses; they drive
    100 ms pulses, which tip the prototype's narrow feet over their edge.
    """
    from bigfoot_gym.analysis import profiles

    rows = profiles.compare(warmup=0.6, duration=0.6, ladder_limit_deg=0.5)
    assert list(rows) == ["paper", "prototype"]
    assert rows["paper"]["reference_from_rest"]["steps"] > 0
    assert rows["prototype"]["reference_from_rest"]["steps"] == 0
    # 100 ms pulses at P_m = 1: 5 Hz coils drive them, but the prototype's narrow feet tip over
    coils = BigFootParams.profile("paper", coil_cutoff_hz=5.0)
    run = profiles._run(coils, "heel-strike", profiles.LONG_PULSE_SETTING, 0.6)
    assert run["steps"] > 0 and run["status"] == "ok"
    assert rows["prototype"]["long_pulse"]["status"] == "fell"
    assert "max_floquet" in rows["paper"]["long_pulse"]
    table = profiles.markdown(rows)
    lines = table.splitlines()
    assert lines[0] == "| quantity | `paper` | `prototype` |"
    assert all(line.count("|") == 4 for line in lines)


def test_the_single_changes_differ_from_the_paper_in_one_field_each():
    """`profiles.variants`: the paper profile with each prototype difference alone."""
    import dataclasses

    from bigfoot_gym.analysis import profiles

    sets = profiles.variants(single_changes=True)
    singles = [f"paper + {f}" for f in PROFILES["prototype"]]
    assert list(sets) == ["paper", *singles, "prototype"]
    paper = dataclasses.asdict(sets["paper"])
    for field, (value, _) in PROFILES["prototype"].items():
        got = dataclasses.asdict(sets[f"paper + {field}"])
        assert {k for k in got if got[k] != paper[k]} == {field}
        assert got[field] == value
    assert list(profiles.variants(single_changes=False)) == ["paper", "prototype"]


def test_simulate_takes_a_profile():
    from bigfoot_gym import simulate
    from bigfoot_gym.actuation import HeelStrike

    hs = HeelStrike(60 * DEG, 20 * DEG, 22.5e-3, 10e-3)
    tr = simulate(None, hs, t_end=0.3, profile="prototype")
    assert tr.params == BigFootParams.profile("prototype") and len(tr.impacts) == 0
    assert len(simulate(None, hs, t_end=0.3, profile="paper").impacts) > 0
    with pytest.raises(ValueError, match="not both"):
        simulate(BigFootParams(), hs, t_end=0.1, profile="paper")
    with pytest.raises(ValueError, match="not one of"):
        simulate(None, hs, t_end=0.1, profile="lab")
