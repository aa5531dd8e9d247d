"""Environment contract tests, over every registered id and both triggers."""

from __future__ import annotations

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import bigfoot_gym  # noqa: F401  (registers the environments)
from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation import ConstantPulseWave, HeelStrike
from bigfoot_gym.sim import core

IDS = [k for k in gym.registry if k.startswith("BigFoot-")]
TRIGGERS = ["heel_strike", "period"]
DEG = math.pi / 180


def test_ids_are_registered():
    assert {
        "BigFoot-Speed-v0",
        "BigFoot-Uphill-v0",
        "BigFoot-Square-v0",
        "BigFoot-Circle-v0",
        "BigFoot-Figure8-v0",
    } <= set(IDS)
    env = gym.make("bigfoot_gym:BigFoot-Uphill-v0")
    assert env.spec.max_episode_steps > 0


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("trigger", TRIGGERS)
def test_gymnasium_and_sb3_env_checkers_pass_without_warnings(env_id, trigger):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make(env_id, trigger=trigger).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
        sb3_check(env, warn=True)


def _rollout(env, seed, n, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("trigger", TRIGGERS)
def test_same_seed_same_rollout_and_pickling(env_id, trigger):
    a = _rollout(gym.make(env_id, trigger=trigger), 3, 25)
    b = _rollout(gym.make(env_id, trigger=trigger), 3, 25)
    np.testing.assert_array_equal(a, b)
    env = gym.make(env_id, trigger=trigger)
    env.reset(seed=1)
    env.step(env.action_space.sample())
    clone = pickle.loads(pickle.dumps(env))
    act = np.zeros(env.action_space.shape, dtype=np.float32)
    o1 = env.step(act)[0]
    o2 = clone.step(act)[0]
    np.testing.assert_array_equal(o1, o2)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("trigger", TRIGGERS)
def test_random_steps_are_finite_and_rewards_decompose(env_id, trigger):
    env = gym.make(env_id, trigger=trigger)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    seen = [obs]
    for _ in range(150):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert r == pytest.approx(sum(terms), abs=1e-9)
        for key in ("x", "y", "heading", "distance", "speed", "step_duration", "pulse"):
            assert key in info
        assert info["step_duration"] >= 0.0
        # the contacts: N >= 0 wherever the step was in single support (+inf and a ratio of
        # 0 where it never was); an impulse where there was a stance switch
        n_min, ratio = info["min_normal_force"], info["max_friction_ratio"]
        states = info["contact_states"]
        assert type(states) is tuple and states and set(states) <= set(core.MODE_NAMES)
        assert n_min >= 0.0 and ratio >= 0.0 and math.isfinite(ratio)
        if not set(states) - {"ds"}:
            assert (n_min, ratio) == (math.inf, 0.0)
        n_sw, imp = info["stance_switches"], info["max_normal_impulse"]
        assert type(n_sw) is int and n_sw >= 0 and math.isfinite(imp) and (n_sw or imp == 0.0)
        seen.append(obs)
        if term or trunc:
            assert term == (info["termination"] is not None)
            obs, _ = env.reset()
    assert np.ptp(np.array(seen), axis=0)[:8].max() > 0.0  # observations are not constant


@pytest.mark.parametrize("env_id", IDS)
def test_bad_actions_and_arguments(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    bad = np.zeros(n, dtype=np.float32)
    bad[0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        env.step(bad)
    with pytest.raises(ValueError, match="components"):
        env.step(np.zeros(n - 1, dtype=np.float32))
    # out-of-range values are clipped, not an error
    env.step(np.array([5.0, -5.0, 2.0, -9.0, 7.0][:n], dtype=np.float32))
    for kwargs in (
        {"trigger": "sometimes"},
        {"t_off": -1.0},
        {"slope_range_deg": (0, 90)},
        {"action_ranges": {"P_m": (1.0, 0.5)}},
        {"action_ranges": {"foo": (0, 1)}},
        {"domain_randomization": {"nope": (0.9, 1.1)}},
        {"params": 3},
    ):
        with pytest.raises(ValueError):
            gym.make(env_id, **kwargs)
    for opts in ({"rtl": 1e-6}, {"rtol": -1.0}, {"hmax": float("nan")}, {"hmin": 1.0}):
        with pytest.raises(ValueError, match="solver_opts"):  # at construction, not at reset
            gym.make(env_id, solver_opts=opts)


def test_action_pulse_mapping_round_trip():
    env = gym.make("BigFoot-Speed-v0").unwrapped
    a = env.pulse_to_action(60 * DEG, 20 * DEG, 0.5, 22.5e-3)
    p = env.action_to_pulse(a)
    assert p["phi_m"] == pytest.approx(60 * DEG, rel=1e-6)
    assert p["psi_m"] == pytest.approx(20 * DEG, rel=1e-6)
    assert p["P_m"] == pytest.approx(0.5, rel=1e-6)
    assert p["pulse_length"] == pytest.approx(22.5e-3, rel=1e-6)
    assert env.action_to_pulse([-1, -1, -1, -1])["pulse_length"] == pytest.approx(1e-3)
    assert env.action_to_pulse([1, 1, 1, 1])["pulse_length"] == pytest.approx(0.3)


def test_constant_action_replays_the_papers_schemes():
    """A constant action of the heel_strike trigger is the paper's heel-strike scheme: the env
    walks exactly as `simulate` does (the period trigger's constant pulse wave: the next test)."""
    p = BigFootParams()
    env = gym.make("BigFoot-Speed-v0").unwrapped
    a = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    pulse = env.action_to_pulse(a)
    env.reset(seed=0)
    while True:
        *_, term, trunc, info = env.step(a)
        if term or trunc:
            break
    tr = simulate(
        p,
        HeelStrike(
            pulse["phi_m"],
            pulse["psi_m"],
            pulse["pulse_length"],
            pulse["P_m"] * pulse["pulse_length"],
        ),
        t_end=10.0,
    )
    assert len(tr.impacts) > 50
    assert (info["x"], info["y"]) == (tr.x[-1], tr.y[-1])
    np.testing.assert_array_equal(env._stepper.y[:8], tr.state[-1])


def test_the_step_contacts_are_those_of_the_simulated_walk():
    """The contacts that a step reports are `simulate`'s: the largest normal impulse of the
    step's stance switches, the smallest normal force and the largest friction ratio over the
    ends of its integrator steps (the samples of the walk that are not event points) in
    single support, the contact states of its samples, bit for bit."""
    env = gym.make("BigFoot-Speed-v0").unwrapped
    a = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    pulse = env.action_to_pulse(a)
    obs, info = env.reset(seed=0)
    assert "min_normal_force" not in info and "contact_states" not in info
    infos = [env.step(a)[4] for _ in range(25)]
    scheme = HeelStrike(
        pulse["phi_m"], pulse["psi_m"], pulse["pulse_length"], pulse["P_m"] * pulse["pulse_length"]
    )
    tr = simulate(BigFootParams(), scheme, t_end=infos[-1]["time"] + 0.1)
    t, N, ratio = tr.t, tr.normal_force, tr.friction_ratio
    step_end = np.ones(len(t), dtype=bool)  # samples that are not event points (pairs)
    step_end[1:] &= t[1:] != t[:-1]
    step_end[:-1] &= t[:-1] != t[1:]
    step_end &= tr.mode != core.MODE_DS
    t0 = 0.0
    for k, info in enumerate(infos):
        t1 = info["time"]
        inside = (t > t0) & (t <= t1)
        ends = inside & step_end
        assert ends.any() and info["min_normal_force"] == N[ends].min(), k
        assert info["max_friction_ratio"] == ratio[ends].max(), k
        switches = (tr.impacts.t > t0) & (tr.impacts.t <= t1)
        assert info["stance_switches"] == switches.sum() >= 1, k
        assert info["max_normal_impulse"] == tr.impacts.impulse[switches, 2].max(), k
        # the state the step started from: the first record at t0 (a step that switches at
        # its start records the state it switched to after it)
        first = np.searchsorted(t, t0, side="left")
        visited = {core.MODE_NAMES[m] for m in tr.mode[inside]} | {core.MODE_NAMES[tr.mode[first]]}
        assert info["contact_states"] == tuple(n for n in core.MODE_NAMES if n in visited), k
        t0 = t1
    assert infos[0]["contact_states"] == ("a", "b", "ds")  # from rest in double support


@pytest.mark.parametrize(("P_m", "pulse_length"), [(10 / 22.5, 22.5e-3), (1.0, 10e-3)])
def test_a_constant_action_of_the_period_trigger_is_the_constant_pulse_wave(P_m, pulse_length):
    """The period trigger reads the wave of `ConstantPulseWave` (`actuation.pulse.wave_at`):
    10 s under a constant action are `simulate` of the wave from t0 = 0, bit for bit, also at
    22.5/10 ms, where the gait is not periodic and round-off decides where it goes."""
    env = gym.make("BigFoot-Speed-v0", trigger="period").unwrapped
    a = env.pulse_to_action(60 * DEG, 20 * DEG, P_m, pulse_length)
    pulse = env.action_to_pulse(a)
    area = pulse["P_m"] * pulse["pulse_length"]
    wave = ConstantPulseWave(pulse["phi_m"], pulse["psi_m"], pulse["pulse_length"], area, 0.06)
    assert wave.P_m == pulse["P_m"]  # the same field (area / length gives the height back)
    env.reset(seed=0)
    times, steps = [0.0], 0
    while True:
        *_, term, trunc, info = env.step(a)
        times.append(info["time"])
        steps += 1
        if term or trunc:
            break
    tr = simulate(BigFootParams(), wave, t_end=10.0, record=False)
    st = env._stepper
    assert trunc and steps > 100 and len(tr.impacts) > 50
    assert st.t == tr.t[-1] == 10.0
    np.testing.assert_array_equal(st.y[:8], tr.state[-1])
    assert (info["x"], info["y"]) == (tr.x[-1], tr.y[-1])
    # a step is a half-period: it ends where the schedule's next pulse begins
    seg = tr.field_segments  # (t_start, t_end, P_m, φ_m, ψ_m)
    starts = [seg[0, 0]] + [v[0] for u, v in zip(seg[:-1], seg[1:]) if u[2] == 0.0 < v[2]]
    assert starts == times[:-1]


def test_uphill_slope_option_and_backward_termination():
    env = gym.make("BigFoot-Uphill-v0")
    obs, info = env.reset(seed=0, options={"slope": 3.0})
    assert info["slope"] == pytest.approx(3.0 * DEG)
    assert obs[9] == pytest.approx(3.0 * DEG)
    slopes = {round(env.reset(seed=s)[1]["slope"], 6) for s in range(5)}
    assert len(slopes) > 1 and all(0.0 <= s <= 6.0 * DEG + 1e-12 for s in slopes)
    # a steep slope with weak pulses slides the robot back, or it stalls
    env = gym.make("BigFoot-Uphill-v0", slope_range_deg=(20.0, 20.0))
    env.reset(seed=0)
    a = env.unwrapped.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    for _ in range(100):
        *_, term, trunc, info = env.step(a)
        if term or trunc:
            break
    assert term and info["termination"] in ("backward", "stalled", "fell")


def test_path_geometry_and_the_papers_square_maneuver():
    """Projection onto the path, and the scripted square (straights, +90° on ψ_d) progresses
    along it with a bounded cross-track error."""
    from bigfoot_gym.envs.paths import circle_path, figure8_path, square_path

    sq = square_path(0.2)
    assert sq.shape == (5, 2) and np.allclose(sq[0], sq[-1])
    c = circle_path(0.5)
    r = 0.5 / (2 * math.pi)
    assert np.allclose(np.hypot(c[:, 0], c[:, 1] - r), r)
    assert len(figure8_path()) > len(circle_path())
    env = gym.make("BigFoot-Square-v0").unwrapped
    s, e, tangent = env.project(0.05, 0.003)
    assert s == pytest.approx(0.05) and e == pytest.approx(0.003) and tangent == 0.0
    env.reset(seed=0)
    base = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    heading, steps = 0.0, 0
    info = {}
    for _ in range(200):
        side = min(3, int(info.get("completion", 0.0) * 4 + 1e-9))
        heading = side * math.pi / 2
        a = np.append(base, np.float32(math.remainder(heading, 2 * math.pi) / math.pi))
        *_, term, trunc, info = env.step(a)
        steps += 1
        if term or trunc:
            break
    assert info["completion"] > 0.1
    assert info["mean_cross_track_mm"] < 20.0


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec(mode):
    envs = gym.make_vec("BigFoot-Speed-v0", num_envs=2, vectorization_mode=mode)
    try:
        obs, _ = envs.reset(seed=0)
        assert obs.shape == (2, 11)
        for _ in range(3):
            obs, r, term, trunc, info = envs.step(envs.action_space.sample())
            assert np.all(np.isfinite(obs)) and r.shape == (2,)
    finally:
        envs.close()


def test_domain_randomization_changes_the_model_per_episode():
    env = gym.make("BigFoot-Speed-v0", domain_randomization={"k_m": (0.8, 1.2)}).unwrapped
    ks = set()
    for s in range(4):
        env.reset(seed=s)
        ks.add(env._stepper.params.k_m)
    assert len(ks) == 4 and all(0.8 * 2.3e-5 <= k <= 1.2 * 2.3e-5 for k in ks)


def test_maze_layout_distance_field_and_walls():
    from bigfoot_gym.envs.maze import PITCH, corridor_maze

    env = gym.make("BigFoot-Maze-v0").unwrapped
    obs, info = env.reset(seed=0)
    assert info["wall_clearance_mm"] == pytest.approx(3.5 * PITCH * 1e3)
    d0 = info["exit_distance_mm"]
    assert np.isfinite(d0) and d0 > 300.0
    # the distance falls along the first corridor and is zero in the exit
    assert env.exit_distance(10 * PITCH, 0.0) < env.exit_distance(0.0, 0.0)
    iy, ix = np.argwhere(env._exit)[0]
    assert env._dist[iy, ix] == 0.0
    # walking into the side wall (steering 90° right) ends the episode
    base = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    for _ in range(300):
        *_, term, trunc, info = env.step(np.append(base, np.float32(-0.5)))
        if term or trunc:
            break
    assert info["termination"] == "hit_wall" and not info["success"]
    # layouts are data: validation and generation
    for bad in ((), ("#S#", "##"), ("#S#", "#x#"), ("###", "#.#"), ("#SS#", "#EE#")):
        with pytest.raises(ValueError):
            gym.make("BigFoot-Maze-v0", maze=bad)
    with pytest.raises(ValueError, match="reachable"):
        gym.make("BigFoot-Maze-v0", maze=("#####", "#S#E#", "#####"))
    small = corridor_maze(((0, 12),), width=7)
    env = gym.make("BigFoot-Maze-v0", maze=small).unwrapped
    env.reset(seed=0)
    for _ in range(100):
        *_, term, trunc, info = env.step(np.append(base, np.float32(0.0)))
        if term or trunc:
            break
    assert info["termination"] in ("completed", "hit_wall")


@pytest.mark.parametrize("env_id", ["BigFoot-Speed-v0", "BigFoot-Maze-v0"])
def test_rgb_array_rendering(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    n = env.action_space.shape[0]
    act = np.zeros(n, dtype=np.float32)  # the paper's heel-strike pulse: it walks
    act[:4] = env.unwrapped.pulse_to_action(math.radians(60), math.radians(20), 10 / 22.5, 22.5e-3)
    first = None
    for _ in range(4):
        env.step(act)
        img = env.render()
        assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
        first = img if first is None else first
    assert np.any(img != first)  # the trail moved
    plain = gym.make(env_id)
    plain.reset(seed=0)
    assert plain.render() is None  # no render mode, no frame
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)


def test_uphill_curriculum_and_max_slope_metric():
    from bigfoot_gym.envs.metrics import constant_policy, uphill_max_slope

    env = gym.make(
        "BigFoot-Uphill-v0", curriculum=True, slope_range_deg=(0.0, 1.0), episode_time=1.5
    ).unwrapped
    a = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    tops = []
    for ep in range(4):
        env.reset(seed=ep)
        assert env.slope <= env.curriculum_max + 1e-12
        while True:
            *_, term, trunc, info = env.step(a)
            if term or trunc:
                break
        tops.append(env.curriculum_max)
    env.reset(seed=9)
    assert env.curriculum_max == pytest.approx(1.0 * DEG)  # rose in 0.5° steps, capped
    assert tops[0] == 0.0
    walks = uphill_max_slope(constant_policy(a), steps=30, max_deg=3.0)
    assert walks is not None and walks >= 2.0
    idle = constant_policy(env.pulse_to_action(0.1, 0.0, 0.0, 0.02))
    assert uphill_max_slope(idle, steps=6) is None
    # a rung counts only at a mean uphill speed of at least min_speed_mm_s
    assert uphill_max_slope(constant_policy(a), steps=30, max_deg=0.0, min_speed_mm_s=0.0) == 0.0
    assert uphill_max_slope(constant_policy(a), steps=30, max_deg=0.0, min_speed_mm_s=1e4) is None
    with pytest.raises(ValueError, match="min_speed_mm_s"):
        uphill_max_slope(constant_policy(a), min_speed_mm_s=-1.0)


@pytest.mark.parametrize("env_id", IDS)
def test_docstring_is_the_manual(env_id):
    from bigfoot_gym.envs._doc import SECTIONS

    doc = type(gym.make(env_id).unwrapped).__doc__
    positions = [doc.find(f"## {s}\n") for s in SECTIONS]
    assert all(p >= 0 for p in positions), [s for s, p in zip(SECTIONS, positions) if p < 0]
    assert positions == sorted(positions)
    assert "| unit |" in doc or "| unit" in doc  # the units tables
