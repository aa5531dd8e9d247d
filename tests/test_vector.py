"""The batched vector environments: the same results as a SyncVectorEnv, the SB3 adapter."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import bigfoot_gym  # noqa: F401  (registers the environments)
from bigfoot_gym.envs import _kernels as kernels
from bigfoot_gym.envs.maze import PITCH, MazeEnv, corridor_maze
from bigfoot_gym.envs.paths import PathEnv
from bigfoot_gym.envs.tasks import SpeedEnv
from bigfoot_gym.envs.vector import BigFootVectorEnv
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.stepper import TERMINAL_EVENTS, Stepper
from tests.step_ref import Train, documented_step

IDS = [k for k in gym.registry if k.startswith("BigFoot-")]
DEG = math.pi / 180
PAPER = SpeedEnv().pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
VEP = "vector_entry_point"


def _actions(steps, n, dim, seed):
    """Per robot: every third random in [-1.3, 1.3] (falls, clipping), the others the paper's
    pulse with small variations (walks, so that episodes also run to their limits)."""
    rng = np.random.default_rng(seed)
    a = np.empty((steps, n, dim), dtype=np.float32)
    for i in range(n):
        if i % 3 == 0:
            a[:, i] = rng.uniform(-1.3, 1.3, (steps, dim))
        else:
            a[:, i, :4] = np.clip(PAPER + rng.uniform(-0.15, 0.15, (steps, 4)), -1, 1)
            if dim == 5:
                a[:, i, 4] = rng.uniform(-0.1, 0.1, steps)
    return a


def _same_info(a: dict, b: dict, path: str = "") -> None:
    """Vector infos equal: keys, masks, dtypes and values bit for bit (signed zeros too)."""
    assert set(a) == set(b), (path, sorted(set(a) ^ set(b)))
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, dict):
            _same_info(x, y, f"{path}{k}.")
            continue
        assert x.dtype == y.dtype, (path + k, x.dtype, y.dtype)
        if x.dtype == object:
            assert x.tolist() == y.tolist(), (path + k, x, y)
        else:
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (path + k, x, y)
            if x.dtype.kind == "f":
                assert np.array_equal(np.signbit(x), np.signbit(y)), (path + k, "signed zero")


def _compare(env_id, n=5, steps=30, seed=3, reset_kwargs=None, **kwargs):
    """Step a SyncVectorEnv and the batched env side by side; returns what was seen."""
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs)
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    assert isinstance(vec, BigFootVectorEnv)
    acts = _actions(steps, n, vec.single_action_space.shape[0], seed)
    reset_kwargs = reset_kwargs or {"seed": seed}
    o1, i1 = sync.reset(**reset_kwargs)
    o2, i2 = vec.reset(**reset_kwargs)
    np.testing.assert_array_equal(o1, o2)
    _same_info(i1, i2)
    seen = {"ends": 0, "mixed": 0, "terminations": set(), "truncations": 0}
    for k in range(steps):
        r1, r2 = sync.step(acts[k]), vec.step(acts[k])
        for name, x, y in zip(("obs", "reward", "term", "trunc"), r1[:4], r2[:4], strict=True):
            assert x.dtype == y.dtype and x.shape == y.shape, (name, x.dtype, y.dtype)
            assert np.array_equal(x, y), (k, name, x, y)
        _same_info(r1[4], r2[4], f"step {k}: ")
        assert vec.observation_space.contains(r2[0])
        done = r1[2] | r1[3]
        seen["ends"] += int(done.sum())
        seen["truncations"] += int(r1[3].sum())
        seen["mixed"] += int(0 < done.sum() < n)
        for i in np.flatnonzero(r1[2]):
            seen["terminations"].add(r1[4]["termination"][i])
    sync.close()
    vec.close()
    return seen, vec


# ----------------------------------------------------------------------------- make_vec
@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_builds_the_batched_env_for_every_id(env_id):
    single = gym.make(env_id, trigger="period", t_off=0.05)
    vec = gym.make_vec(
        env_id, num_envs=3, vectorization_mode="vector_entry_point", trigger="period", t_off=0.05
    )
    assert isinstance(vec, BigFootVectorEnv) and vec.num_envs == 3
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert vec.env.trigger == "period" and vec.env.t_off == 0.05  # kwargs passed through
    assert vec.max_episode_steps == gym.spec(env_id).max_episode_steps
    assert vec.spec.id == env_id
    assert vec.single_observation_space == single.observation_space
    assert vec.single_action_space == single.action_space
    assert vec.observation_space.shape == (3, *single.observation_space.shape)
    assert vec.action_space.shape == (3, *single.action_space.shape)
    obs, info = vec.reset(seed=0)
    assert obs.dtype == np.float32 and vec.observation_space.contains(obs)
    assert info["_x"].all() and info["event"].tolist() == [""] * 3
    obs, r, term, trunc, info = vec.step(vec.action_space.sample())
    assert r.dtype == np.float64 and term.dtype == trunc.dtype == bool
    assert np.all(np.isfinite(obs)) and np.all(info["step_duration"] > 0.0)
    vec.close()


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("trigger", ["heel_strike", "period"])
def test_batched_env_matches_sync_vector_env_step_by_step(env_id, trigger):
    """Bit for bit, through terminations, truncations and NEXT_STEP autoresets."""
    kwargs = {"trigger": trigger, "max_episode_steps": 8}
    if env_id in ("BigFoot-Speed-v0", "BigFoot-Uphill-v0"):
        kwargs["episode_time"] = 0.8  # also truncations by simulated time
    if env_id == "BigFoot-Maze-v0":
        kwargs["maze"] = corridor_maze(((0, 6),), width=5)  # a short one: exits are reached
    if env_id in ("BigFoot-Square-v0", "BigFoot-Circle-v0", "BigFoot-Figure8-v0"):
        kwargs["max_cross_track"] = 4e-3  # robots also leave the path
    seen, _ = _compare(env_id, **kwargs)
    assert seen["ends"] >= 10 and seen["mixed"] >= 3  # resets while other robots walk on
    assert seen["truncations"] >= 1 and seen["terminations"]
    assert "fell" in seen["terminations"]


def test_batched_env_matches_sync_with_randomization_curriculum_and_reset_options():
    seen, vec = _compare(
        "BigFoot-Uphill-v0",
        steps=40,
        reset_kwargs={"seed": [5, 16, 7, 8, 9]},
        curriculum=True,
        curriculum_progress=2e-3,
        slope_range_deg=(0.0, 3.0),
        episode_time=0.6,
        reset_noise_scale=0.02,
        domain_randomization={"k_m": (0.8, 1.2), "c_r2": (0.7, 1.3)},
    )
    assert seen["truncations"] >= 5
    assert vec._ts["curriculum_max"].max() > 0.0  # the per-robot curriculum rose
    assert len({p.k_m for p in vec.params}) == vec.num_envs  # per-robot parameters
    # a fixed slope for every robot, then a partial reset
    kw = {"max_episode_steps": 5}
    sync = gym.make_vec("BigFoot-Uphill-v0", num_envs=4, vectorization_mode="sync", **kw)
    vec = gym.make_vec("BigFoot-Uphill-v0", num_envs=4, vectorization_mode=VEP, **kw)
    for env in (sync, vec):
        env.reset(seed=1, options={"slope": 2.0})
        env.step(np.tile(PAPER, (4, 1)))
    mask = np.array([True, False, True, False])
    r1 = sync.reset(seed=[3, None, 4, None], options={"reset_mask": mask.copy()})
    r2 = vec.reset(seed=[3, None, 4, None], options={"reset_mask": mask.copy()})
    np.testing.assert_array_equal(r1[0], r2[0])
    _same_info(r1[1], r2[1])
    np.testing.assert_allclose(vec.slopes, [r1[1]["slope"][0], 2 * DEG, r1[1]["slope"][2], 2 * DEG])
    for _ in range(6):
        s1, s2 = sync.step(np.tile(PAPER, (4, 1))), vec.step(np.tile(PAPER, (4, 1)))
        for x, y in zip(s1[:4], s2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        _same_info(s1[4], s2[4])


def test_results_do_not_depend_on_the_number_of_threads():
    import numba

    runs = []
    for threads in (1, numba.config.NUMBA_NUM_THREADS):
        numba.set_num_threads(threads)
        try:
            vec = gym.make_vec("BigFoot-Circle-v0", num_envs=4, vectorization_mode=VEP)
            vec.reset(seed=2)
            runs.append([vec.step(a)[0] for a in _actions(6, 4, 5, seed=1)])
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


# ----------------------------------------------------------------------------- the shared step
@pytest.mark.parametrize("trigger", ["heel_strike", "period"])
def test_the_step_kernel_is_the_documented_loop_on_a_bare_stepper(trigger):
    """`kernels.run_step` (the numba step both environments use) and the same loop written
    out on `Stepper.advance` give identical states, also when recording with a small buffer
    (every resumed integrator call), as the single environment did before the kernel."""
    env = SpeedEnv(trigger=trigger)
    heel = trigger == "heel_strike"
    ref, new = Stepper(BigFootParams()), Stepper(BigFootParams())
    for st in (ref, new):
        st.reset(None)
        st.record(64)  # small: buffers fill inside a step
    carry, out = kernels.carry_start(), np.zeros(kernels.N_OUT)
    train, switches = Train(), 0
    acts = np.vstack([np.tile(PAPER, (12, 1)), _actions(18, 1, 4, seed=4)[:, 0]])
    for a in acts.astype(np.float64):
        event, switched, _ = documented_step(ref, a, heel, train)
        kernels.run_step(new, env._spec, a, carry, out)
        assert core.EV_NAMES[int(out[kernels.OUT_EVENT])] == event
        assert bool(out[kernels.OUT_SWITCHED]) == switched
        assert carry[kernels.CA_NEXT_SIDE] == train.next_side
        np.testing.assert_array_equal(new.y, ref.y)
        assert (new.mode, new.t) == (ref.mode, ref.t)
        np.testing.assert_array_equal(new.solver, ref.solver)
        for x, y in zip(new.take_records(), ref.take_records(), strict=True):
            np.testing.assert_array_equal(x, y)
        switches += switched
        if event in TERMINAL_EVENTS:
            break
    assert switches >= 10


@pytest.mark.parametrize("env_id", ["BigFoot-Speed-v0", "BigFoot-Square-v0"])
def test_the_pulse_applied_is_action_to_pulse_mirrored_by_the_side(env_id):
    env = gym.make(env_id, action_ranges={"P_m": (0.2, 1.5)}).unwrapped
    env.reset(seed=0)
    acts = _actions(12, 1, env.action_space.shape[0], seed=6)[:, 0]
    for a in acts:
        side = env.stance or env._carry[0, kernels.CA_NEXT_SIDE]
        *_, term, trunc, info = env.step(a)
        want = env.action_to_pulse(a)
        psi_d = math.pi * min(1.0, max(-1.0, float(a[4]))) if len(a) == 5 else 0.0
        assert info["pulse"] == {
            "P_m": want["P_m"],
            "phi_m": side * want["phi_m"],
            "psi_m": side * want["psi_m"] + psi_d,
            "pulse_length": want["pulse_length"],
            "psi_d": psi_d,
        }
        if term or trunc:
            break


def test_the_kernel_ends_episodes_on_the_steppers_terminal_events():
    assert {core.EV_NAMES[e] for e in core.TERMINAL_EVENTS} == set(TERMINAL_EVENTS)


def test_numerical_failure_ends_the_episode_with_a_reason():
    """The integrator gives up (too many steps): "failed", finite observations, no exception;
    the batched env resets that robot on the next step."""
    kw = {"solver_opts": {"max_steps": 3}}
    single = gym.make("BigFoot-Speed-v0", **kw)
    single.reset(seed=0)
    obs, r, term, trunc, info = single.step(PAPER)
    assert term and info["termination"] == "failed" and info["event"] == "too_many_steps"
    assert np.all(np.isfinite(obs)) and info["reward_fall"] == -100.0
    vec = gym.make_vec("BigFoot-Speed-v0", num_envs=2, vectorization_mode=VEP, **kw)
    vec.reset(seed=0)
    obs, r, term, trunc, info = vec.step(np.tile(PAPER, (2, 1)))
    assert term.all() and info["termination"].tolist() == ["failed"] * 2
    assert np.all(np.isfinite(obs)) and info["_reward_fall"].all()
    obs, r, term, trunc, info = vec.step(np.tile(PAPER, (2, 1)))
    assert not term.any() and (r == 0.0).all() and info["event"].tolist() == ["", ""]


def test_observations_are_clipped_and_nan_becomes_zero():
    out = np.zeros((2, kernels.N_OUT))
    out[0, kernels.OUT_OBS + 4] = 500.0  # a rate beyond its bound
    out[1, kernels.OUT_OBS + 2] = np.nan
    lo, hi = np.full(12, -1.0), np.full(12, 1.0)
    task = np.array([[0.5], [-3.0]])
    obs, clipped = np.empty((2, 12), np.float32), np.empty(2, bool)
    kernels.clip_observations(out, task, lo, hi, obs, clipped)
    assert clipped.tolist() == [True, True]
    assert obs[0, 4] == 1.0 and obs[0, 11] == 0.5 and obs[1, 2] == 0.0 and obs[1, 11] == -1.0


# ----------------------------------------------------------------------------- task geometry
def test_path_projection_matches_a_plain_segment_loop():
    env = PathEnv(path="figure8")
    rng = np.random.default_rng(0)
    s_hint = rng.uniform(0.0, env.path_length, 300)
    x = np.interp(s_hint, env._cum, env.path[:, 0]) + rng.normal(0, 4e-3, 300)
    y = np.interp(s_hint, env._cum, env.path[:, 1]) + rng.normal(0, 4e-3, 300)
    s, e, tangent = env.project_many(x, y, s_hint)
    ties = 0
    for i in range(300):  # the original scalar loop
        lo = np.searchsorted(env._cum, s_hint[i] - 0.05, side="right") - 1
        hi = np.searchsorted(env._cum, s_hint[i] + 0.05, side="left")
        lo, hi = max(lo, 0), min(max(hi, lo + 1), len(env._seg))
        best = None
        for k in range(lo, hi):
            d = env._seg[k] / env._seg_len[k]
            rel = np.array([x[i], y[i]]) - env.path[k]
            u = min(max(float(rel @ d), 0.0), env._seg_len[k])
            foot = env.path[k] + u * d
            dist = math.hypot(*(np.array([x[i], y[i]]) - foot))
            if best is None or dist < best[0]:
                side = d[0] * rel[1] - d[1] * rel[0]
                best = (dist, env._cum[k] + u, math.copysign(dist, side), math.atan2(d[1], d[0]))
        assert s[i] == pytest.approx(best[1], abs=1e-12)
        assert e[i] == pytest.approx(best[2], abs=1e-12)
        # beside a vertex both segments' nearest point is the vertex: a tie within rounding
        ties += tangent[i] != best[3]
    assert ties <= 6


def test_maze_geometry_matches_plain_cell_loops():
    env = MazeEnv()
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.02, 0.3, 60)
    y = rng.uniform(-0.2, 0.03, 60)
    h = rng.uniform(-math.pi, math.pi, 60)
    d, clear, at_exit = env._distances(x, y)
    rays = env._task_obs(None, _Motion(x, y, h))
    ny, nx = env._wall.shape

    def wall(iy, ix):
        return not (0 <= iy < ny and 0 <= ix < nx) or bool(env._wall[iy, ix])

    def cell(px, py):
        return int(math.floor((py + env._origin[1]) / PITCH)), int(
            math.floor((px + env._origin[0]) / PITCH)
        )

    for i in range(60):
        iy, ix = cell(x[i], y[i])
        assert d[i] == (math.inf if wall(iy, ix) else env._dist[iy, ix])
        assert bool(at_exit[i]) == (not wall(iy, ix) and bool(env._exit[iy, ix]))
        gx, gy = x[i] + env._origin[0], y[i] + env._origin[1]
        best = math.inf
        for jy in range(iy - 13, iy + 14):
            for jx in range(ix - 13, ix + 14):
                if wall(jy, jx):
                    cx = min(max(gx, jx * PITCH), (jx + 1) * PITCH)
                    cy = min(max(gy, jy * PITCH), (jy + 1) * PITCH)
                    best = min(best, math.hypot(gx - cx, gy - cy))
        assert clear[i] == pytest.approx(best, abs=1e-15)
        for k in range(8):
            a = h[i] + k * 2 * math.pi / 8
            hit = 0.1
            for j in range(1, int(0.1 / (PITCH / 4)) + 1):
                r = j * (PITCH / 4)
                if wall(*cell(x[i] + r * math.cos(a), y[i] + r * math.sin(a))):
                    hit = r
                    break
            assert rays[i, k] == hit
        gxs = gys = 0.0
        if not wall(iy, ix):
            for dy, dx in env._NEIGHBOURS:
                if env._passable(iy, ix, dy, dx):
                    n = math.hypot(dy, dx)
                    gain = (env._dist[iy, ix] - env._dist[iy + dy, ix + dx]) / (PITCH * n)
                    if gain > 0.0:
                        gxs += gain * dx / n
                        gys += gain * dy / n
        rel = (math.atan2(gys, gxs) if (gxs or gys) else 0.0) - h[i]
        assert rays[i, 8] == pytest.approx(math.sin(rel), abs=1e-12)
        assert rays[i, 9] == pytest.approx(math.cos(rel), abs=1e-12)


class _Motion:
    def __init__(self, x, y, h):
        self.x, self.y, self.heading = x, y, h


# ----------------------------------------------------------------------------- bad input
def test_bad_input_raises_clear_errors():
    mk = gym.make_vec
    for kwargs in ({"trigger": "sometimes"}, {"render_mode": "rgb_array"}, {"num_envs": 0}):
        kw = {"num_envs": 2, **kwargs}
        with pytest.raises(ValueError):
            mk("BigFoot-Speed-v0", vectorization_mode="vector_entry_point", **kw)
    with pytest.raises(ValueError, match="solver_opts"):
        mk("BigFoot-Speed-v0", num_envs=2, vectorization_mode=VEP, solver_opts={"bogus": 1})
    vec = mk("BigFoot-Speed-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((2, 4), np.float32))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((2, 5), np.float32))
    bad = np.zeros((2, 4), np.float32)
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"NaN.*\[1\]"):
        vec.step(bad)
    with pytest.raises(ValueError, match="seeds"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(options={"reset_mask": np.array([1, 0])})
    with pytest.raises(ValueError, match="slope"):
        vec.reset(options={"slope": 45.0})


# ----------------------------------------------------------------------------- Stable-Baselines3
def _same_sb3_info(a: dict, b: dict) -> None:
    assert set(a) == set(b), sorted(set(a) ^ set(b))
    for k in a:
        if isinstance(a[k], dict):
            _same_sb3_info(a[k], b[k])
        elif isinstance(a[k], np.ndarray):
            assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k
        else:
            assert a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]), (k, a[k], b[k])


@pytest.mark.parametrize("env_id", ["BigFoot-Speed-v0", "BigFoot-Maze-v0"])
def test_sb3_adapter_matches_dummy_vec_env(env_id):
    """Same-step autoreset with terminal_observation and TimeLimit.truncated, as DummyVecEnv."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from bigfoot_gym.envs.sb3_vec import BigFootSB3VecEnv

    n, kw = 4, {"max_episode_steps": 6}
    dummy = DummyVecEnv([lambda: gym.make(env_id, **kw) for _ in range(n)])
    ours = BigFootSB3VecEnv(env_id, num_envs=n, **kw)
    dummy.seed(11)
    ours.seed(11)
    np.testing.assert_array_equal(dummy.reset(), ours.reset())
    for i in range(n):
        _same_sb3_info(dummy.reset_infos[i], ours.reset_infos[i])
    acts = _actions(20, n, ours.action_space.shape[0], seed=2)
    ends = truncated = 0
    for a in acts:
        r1, r2 = dummy.step(a), ours.step(a)
        for x, y in zip(r1[:3], r2[:3], strict=True):
            assert x.dtype == y.dtype and np.array_equal(x, y)
        for i in range(n):
            _same_sb3_info(r1[3][i], r2[3][i])
            _same_sb3_info(dummy.reset_infos[i], ours.reset_infos[i])
        ends += int(r1[2].sum())
        truncated += sum(info["TimeLimit.truncated"] for info in r1[3])
    assert ends >= 8 and truncated >= 2


def test_ppo_learns_on_the_sb3_adapter_and_sb3_wrappers_accept_it():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import _check_box_obs, _check_obs
    from stable_baselines3.common.vec_env import VecCheckNan, VecMonitor, VecNormalize

    from bigfoot_gym.envs.sb3_vec import BigFootSB3VecEnv

    venv = BigFootSB3VecEnv("BigFoot-Speed-v0", num_envs=4, max_episode_steps=10)
    _check_box_obs(venv.observation_space)
    obs = venv.reset()
    for o in obs:
        _check_obs(o, venv.observation_space, "reset")
    assert venv.get_attr("trigger") == ["heel_strike"] * 4
    assert venv.get_attr("render_mode", indices=[0]) == [None]
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 4
    a = venv.env_method("pulse_to_action", 60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3, indices=0)
    np.testing.assert_array_equal(a[0], PAPER)
    with pytest.raises(AttributeError):
        venv.set_attr("trigger", "period")
    wrapped = VecNormalize(VecMonitor(VecCheckNan(venv, raise_exception=True)))
    model = PPO("MlpPolicy", wrapped, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    assert model.num_timesteps == 64
    wrapped.close()


@pytest.mark.parametrize("psi", [0.3, 3.0, 3.5, -3.5, 7.0, -20.0])
def test_yaw_observation_is_wrapped_not_clipped(psi):
    from bigfoot_gym.envs import _kernels as kernels
    from bigfoot_gym.sim import core

    for mode, s in ((core.MODE_A, 1.0), (core.MODE_B, -1.0)):
        y = np.zeros(core.N_Y)
        y[core.I_PSI] = psi
        out = np.zeros(kernels.N_OUT)
        kernels.observe(y, mode, 0.1, 0.0, 0.0, out)
        yaw = out[kernels.OUT_OBS + 3]
        assert -math.pi <= yaw < math.pi
        assert math.cos(yaw) == pytest.approx(math.cos(s * psi), abs=1e-12)
        assert math.sin(yaw) == pytest.approx(math.sin(s * psi), abs=1e-12)
        assert out[kernels.OUT_HEADING] == psi  # the heading in info stays cumulative


# ----------------------------------------------------------------------------- a new task
def test_a_task_registered_in_one_call_makes_and_batches(tmp_path, monkeypatch):
    """`register_task` with a task class of another module: gym.make and make_vec both work,
    and the batched robots step as the single environment does."""
    (tmp_path / "bigfoot_probe_task.py").write_text(
        "import numpy as np\n"
        "from bigfoot_gym.envs.tasks import SpeedEnv\n\n"
        "class ProbeEnv(SpeedEnv):\n"
        "    TASK_KIND = 'speed'\n\n"
        "    def _task_reward(self, ts, m):\n"
        "        return {'heading': -np.abs(m.heading)}\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    from bigfoot_gym import register_task

    register_task("BigFoot-Probe-v0", "bigfoot_probe_task:ProbeEnv", {}, 5)
    try:
        single = gym.make("BigFoot-Probe-v0")
        vec = gym.make_vec("BigFoot-Probe-v0", num_envs=2, vectorization_mode="vector_entry_point")
        assert type(vec).__name__ == "ProbeVectorEnv"
        obs_v, _ = vec.reset(seed=0)
        obs_s, _ = single.reset(seed=0)
        np.testing.assert_array_equal(obs_v[0], obs_s)
        a = np.tile(PAPER, (2, 1)).astype(np.float32)
        ov, rv, *_ = vec.step(a)
        os_, rs, *_, info = single.step(a[0])
        np.testing.assert_array_equal(ov[0], os_)
        assert rv[0] == rs == info["reward_heading"]
    finally:
        gym.registry.pop("BigFoot-Probe-v0", None)
