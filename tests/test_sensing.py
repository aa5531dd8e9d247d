"""Sensing as the lab has it: camera frames, observation delay and observation noise."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import bigfoot_gym  # noqa: F401  (registers the environments)
from bigfoot_gym.envs import _kernels as kernels
from bigfoot_gym.envs.tasks import SpeedEnv
from bigfoot_gym.envs.vector import BigFootVectorEnv
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim.layout import stance_of
from bigfoot_gym.sim.stepper import TERMINAL_EVENTS, Stepper
from tests.step_ref import Train, documented_step
from tests.test_vector import _compare

DEG = math.pi / 180
PAPER = SpeedEnv().pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
VEP = "vector_entry_point"


def _actions(steps, dim=4, seed=0, random=0):
    """The paper's pulse with small variations (a walk), then ``random`` random actions (which
    usually end it by a fall)."""
    rng = np.random.default_rng(seed)
    a = np.zeros((steps + random, dim), dtype=np.float32)
    a[:, :4] = np.clip(PAPER + rng.uniform(-0.03, 0.03, (steps + random, 4)), -1, 1)
    a[steps:] = rng.uniform(-1, 1, (random, dim))
    return a


def _rollout(env, acts, seed=0):
    """Observations (reset first), step infos and the carries of a rollout, until it ends."""
    obs, _ = env.reset(seed=seed)
    observations, infos, carries = [obs], [], [env.unwrapped._carry[0].copy()]
    for a in acts:
        obs, _, term, trunc, info = env.step(a)
        observations.append(obs)
        infos.append(info)
        carries.append(env.unwrapped._carry[0].copy())
        if term or trunc:
            break
    return np.array(observations), infos, carries


def _run(env, acts, seed=0):
    """Observations and step infos of ``acts`` run on through resets (reset observations too)."""
    obs, _ = env.reset(seed=seed)
    observations, infos = [obs], []
    for a in acts:
        obs, _, term, trunc, info = env.step(a)
        observations.append(obs)
        infos.append(info)
        if term or trunc:
            obs, _ = env.reset()
            observations.append(obs)
    return np.array(observations), infos


def _wrap(a):
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


def _mirror(raw, s):
    """Raw (θ1, θ2, φ, ψ) into the stance frame of s (as the observation; yaw unwrapped)."""
    if s >= 0.0:
        return np.array(raw, dtype=float)
    return np.array([raw[1], raw[0], -raw[2], -raw[3]])


def _camera_obs(frames, k, s, fps):
    """Entries 0–7 the camera gives from frame k (frame k − 1 for the rates), stance s."""
    k = max(k, 0)
    a = _mirror(frames[k], s)
    rates = np.zeros(4)
    if k >= 1:
        d = a - _mirror(frames[k - 1], s)
        d[3] = _wrap(d[3])
        rates = d * fps
    a[3] = _wrap(a[3])
    return np.concatenate([a, rates])


class FramedStepper(Stepper):
    """A bare stepper that takes camera frames: each `advance` stops at the frame times inside
    it (t_k = k / fps), keeps (θ1, θ2, φ, ψ) there and goes on; a frame within rounding of
    t_stop is taken at t_stop."""

    def __init__(self, fps, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.fps = fps
        self.frames: list[np.ndarray] = []

    def take(self):
        t = self.t
        while len(self.frames) / self.fps <= t + 1e-12 * max(1.0, abs(t)):
            self.frames.append(self.y[:4].copy())

    def advance(self, t_stop, *field):
        while True:
            self.take()
            t_frame = len(self.frames) / self.fps
            if not t_frame < t_stop - 1e-12 * max(1.0, abs(t_stop)):
                ev = super().advance(t_stop, *field)
                self.take()
                return ev
            ev = super().advance(t_frame, *field)
            if ev != "time":
                self.take()
                return ev


# ----------------------------------------------------------------------------- defaults
@pytest.mark.parametrize(
    ("env_id", "trigger"), [("BigFoot-Speed-v0", "heel_strike"), ("BigFoot-Square-v0", "period")]
)
def test_the_defaults_are_the_environment_without_the_options(env_id, trigger):
    plain = gym.make(env_id, trigger=trigger, reset_noise_scale=0.02)
    dim = plain.action_space.shape[0]
    d = plain.observation_space.shape[0]
    acts = _actions(30, dim, seed=1, random=10)
    o1, i1, c1 = _rollout(plain, acts, seed=4)
    for kw in (
        {"camera_fps": None, "obs_delay": 0, "obs_noise": 0.0},
        {"obs_noise": [0.0] * d},  # no noise anywhere: nothing is drawn
    ):
        env = gym.make(env_id, trigger=trigger, reset_noise_scale=0.02, **kw)
        o2, i2, c2 = _rollout(env, acts, seed=4)
        assert o1.tobytes() == o2.tobytes()  # bit for bit, signed zeros too
        assert [(i["x"], i["time"], i["step_duration"]) for i in i1] == [
            (i["x"], i["time"], i["step_duration"]) for i in i2
        ]
        assert len(c2[0]) == kernels.N_CARRY  # no frames are kept
        # the generator is where the plain environment left it (no draws)
        state = env.unwrapped.np_random.bit_generator.state
        assert state == plain.unwrapped.np_random.bit_generator.state


# ----------------------------------------------------------------------------- the camera
@pytest.mark.parametrize(("trigger", "fps"), [("heel_strike", 30.0), ("period", 100.0)])
def test_camera_observations_are_the_frames_of_an_independent_simulation(trigger, fps):
    """The angles are those of the last frame at or before the step's end, the rates the
    frame difference times the frame rate, against the documented step on a bare stepper
    that takes the frames itself."""
    env = gym.make("BigFoot-Speed-v0", trigger=trigger, camera_fps=fps)
    acts = _actions(40, seed=2, random=15)
    obs, infos, carries = _rollout(env, acts)
    ref = FramedStepper(fps, BigFootParams())
    ref.reset(None)
    ref.take()  # frame 0 at the reset
    np.testing.assert_array_equal(obs[0][:8], np.float32(_camera_obs(ref.frames, 0, 0.0, fps)))
    train = Train()
    n_frames, switches = [1], 0
    for k, info in enumerate(infos):
        event, switched, _ = documented_step(
            ref, acts[k].astype(np.float64), trigger == "heel_strike", train
        )
        ref.take()
        switches += switched
        assert event == info["event"]
        assert ref.t == info["time"]  # the same motion: the frames split it the same way
        last = len(ref.frames) - 1
        assert last / fps <= info["time"] + 1e-12 < (last + 1) / fps  # the last frame by the end
        s = stance_of(ref.mode)
        assert obs[k + 1][8] == s
        want = _camera_obs(ref.frames, last, s, fps)
        np.testing.assert_allclose(obs[k + 1][:8], want, rtol=0.0, atol=1e-6 * max(1.0, fps / 30))
        # the frames kept by the environment: the raw angles of the last two frames
        carry = carries[k + 1]
        depth = 2
        assert carry[kernels.CA_FRAMES] == len(ref.frames)
        for j in (last - 1, last):
            slot = kernels.CA_FRAMES + 1 + kernels.N_FRAME * (j % depth)
            np.testing.assert_array_equal(carry[slot : slot + 4], ref.frames[j])
        n_frames.append(len(ref.frames))
        if event in TERMINAL_EVENTS:
            break
    assert len(infos) >= 40 and switches >= 30  # a walk, many frames
    assert n_frames[-1] > 2 * len(infos)


def test_the_camera_moves_the_motion_within_solver_tolerance_and_starts_at_rest():
    acts = np.tile(PAPER, (12, 1))
    plain, cam = gym.make("BigFoot-Speed-v0"), gym.make("BigFoot-Speed-v0", camera_fps=30)
    o1, i1, _ = _rollout(plain, acts)
    o2, i2, _ = _rollout(cam, acts)
    assert len(i1) == len(i2) == len(acts)
    for a, b in zip(i1, i2, strict=True):
        assert a["event"] == b["event"]
        assert abs(a["time"] - b["time"]) < 1e-6 and abs(a["x"] - b["x"]) < 1e-6
    # the camera sees the last frame before the step's end, its rates are estimates
    assert np.abs(o2[1:, :8] - o1[1:, :8]).max() > 0.1
    # a start with random rates: the reset observation has the angles and rates 0
    env = gym.make("BigFoot-Speed-v0", camera_fps=30, reset_noise_scale=0.05)
    without = gym.make("BigFoot-Speed-v0", reset_noise_scale=0.05)
    o, _ = env.reset(seed=3)
    w, _ = without.reset(seed=3)
    assert np.any(w[4:8] != 0.0)
    np.testing.assert_array_equal(o[:4], w[:4])
    assert np.all(o[4:8] == 0.0)
    np.testing.assert_array_equal(o[8:], w[8:])  # stance, slope, phase: not the camera's


@pytest.mark.parametrize("delay", [1, 2, 5])
def test_a_delay_of_k_frames_is_the_observation_k_frames_earlier(delay):
    fps = 8.0  # about one frame per heel-strike step: many steps end k frames apart
    acts = _actions(50, seed=3)
    o0, i0, c0 = _rollout(gym.make("BigFoot-Speed-v0", camera_fps=fps), acts)
    env = gym.make("BigFoot-Speed-v0", camera_fps=fps, obs_delay=delay)
    od, idl, cd = _rollout(env, acts)
    # the motion does not depend on the delay
    assert [(i["x"], i["time"]) for i in i0] == [(i["x"], i["time"]) for i in idl]
    assert len(cd[0]) == kernels.carry_length(delay + 2)

    def raw(o):  # entries 0–7 out of the stance frame of entry 8
        o = o.astype(np.float64)
        ang, rate = o[:4], o[4:8]
        if o[8] < 0:
            ang, rate = ang[[1, 0, 2, 3]] * [1, 1, -1, -1], rate[[1, 0, 2, 3]] * [1, 1, -1, -1]
        return np.concatenate([ang, rate])

    last = [int(c[kernels.CA_FRAMES]) - 1 for c in c0]  # the last frame at each observation
    matched = 0
    for n in range(len(od)):
        earlier = [m for m in range(len(o0)) if last[m] == max(last[n] - delay, 0)]
        for m in earlier:
            a, b = raw(od[n]), raw(o0[m])
            a[3], b[3] = _wrap(a[3]), _wrap(b[3])
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-5)
            matched += 1
        np.testing.assert_array_equal(od[n][8:], o0[n][8:])  # not delayed
    assert matched >= 20
    assert not np.allclose(od[5:, :8], o0[5:, :8])


# ----------------------------------------------------------------------------- noise
def test_noise_has_the_requested_deviation_zero_mean_and_comes_from_the_seed():
    sigma, steps = 0.02, 400
    acts = np.tile(PAPER, (steps, 1))
    clean = gym.make("BigFoot-Speed-v0")
    noisy = gym.make("BigFoot-Speed-v0", obs_noise=sigma)
    oc, _ = _run(clean, acts, seed=5)
    on, _ = _run(noisy, acts, seed=5)
    assert len(oc) > steps + 2  # through resets (their observations have the noise too)
    e = on.astype(np.float64) - oc.astype(np.float64)
    np.testing.assert_array_equal(e[:, 8:], 0.0)  # a number: entries 0–7 only
    inside = np.abs(oc[:, :8]) < 0.9 * noisy.observation_space.high[:8]  # nothing clipped
    z = e[:, :8][inside]
    assert len(z) > 0.99 * 8 * len(oc)
    assert abs(z.std() / sigma - 1.0) < 0.08
    assert abs(z.mean()) < 5 * sigma / math.sqrt(len(z))
    for j in range(8):  # each entry has it
        assert abs(e[:, j].std() / sigma - 1.0) < 0.25
    # reproducible from the seed, different for another one
    again, _ = _run(gym.make("BigFoot-Speed-v0", obs_noise=sigma), acts[:20], seed=5)
    np.testing.assert_array_equal(again, on[:21])
    other, _ = _run(gym.make("BigFoot-Speed-v0", obs_noise=sigma), acts[:20], seed=6)
    assert not np.array_equal(other[:, :8], on[:21, :8])
    np.testing.assert_array_equal(other[:, 8:], on[:21, 8:])


def test_noise_per_entry_reaches_the_task_entries_and_works_with_the_camera():
    env = gym.make("BigFoot-Square-v0", trigger="period", camera_fps=50, obs_delay=1)
    d = env.observation_space.shape[0]
    sigma = np.zeros(d)
    sigma[[0, 5, 9, 11]] = [0.01, 0.5, 0.02, 1e-3]  # an angle, a rate, the slope, cross-track
    noisy = gym.make(
        "BigFoot-Square-v0", trigger="period", camera_fps=50, obs_delay=1, obs_noise=tuple(sigma)
    )
    assert noisy.unwrapped.obs_noise == tuple(sigma)
    acts = _actions(150, dim=5, seed=6)
    oc, ic = _run(env, acts, seed=2)
    on, inn = _run(noisy, acts, seed=2)
    assert [i["x"] for i in ic] == [i["x"] for i in inn]  # the noise moves nothing
    e = on.astype(np.float64) - oc.astype(np.float64)
    quiet = sigma == 0.0
    np.testing.assert_array_equal(e[:, quiet], 0.0)
    for j in np.flatnonzero(~quiet):
        assert abs(e[:, j].std() / sigma[j] - 1.0) < 0.3, (j, e[:, j].std())


# ----------------------------------------------------------------------------- batched env
@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        (
            "BigFoot-Speed-v0",
            {
                "trigger": "heel_strike",
                "camera_fps": 30.0,
                "obs_delay": 2,
                "obs_noise": 0.01,
                "episode_time": 0.8,
            },
        ),
        (
            "BigFoot-Uphill-v0",
            {
                "trigger": "period",
                "camera_fps": 100,
                "obs_delay": 1,
                "obs_noise": 0.05,
                "reset_noise_scale": 0.02,
                "domain_randomization": {"k_m": (0.8, 1.2)},
                "slope_range_deg": (0.0, 3.0),
                "episode_time": 0.6,
            },
        ),
        (
            "BigFoot-Square-v0",
            {
                "trigger": "heel_strike",
                "camera_fps": 24,
                "obs_delay": 3,
                "obs_noise": [0.01] * 8 + [0.0, 0.01, 0.0] + [1e-3] * 5,
                "max_cross_track": 4e-3,
            },
        ),
    ],
)
def test_batched_env_matches_single_envs_bit_for_bit_with_sensing(env_id, kwargs):
    seen, vec = _compare(env_id, n=4, steps=25, max_episode_steps=8, **kwargs)
    assert seen["ends"] >= 6 and seen["mixed"] >= 2  # autoresets while others walk on
    assert vec.env.camera_fps == float(kwargs["camera_fps"])
    assert vec._C.shape[1] == kernels.carry_length(kwargs["obs_delay"] + 2)


# ----------------------------------------------------------------------------- arguments
BAD = [
    ({"camera_fps": 0.0}, "camera_fps"),
    ({"camera_fps": -30.0}, "camera_fps"),
    ({"camera_fps": math.nan}, "camera_fps"),
    ({"camera_fps": math.inf}, "camera_fps"),
    ({"camera_fps": "30"}, "camera_fps"),
    ({"camera_fps": True}, "camera_fps"),
    ({"camera_fps": 30, "obs_delay": -1}, "obs_delay"),
    ({"camera_fps": 30, "obs_delay": 1.5}, "obs_delay"),
    ({"camera_fps": 30, "obs_delay": 2.0}, "obs_delay"),
    ({"camera_fps": 30, "obs_delay": True}, "obs_delay"),
    ({"obs_delay": 1}, "obs_delay"),
    ({"obs_noise": -0.1}, "obs_noise"),
    ({"obs_noise": math.nan}, "obs_noise"),
    ({"obs_noise": math.inf}, "obs_noise"),
    ({"obs_noise": "0.1"}, "obs_noise"),
    ({"obs_noise": [0.1] * 3}, "obs_noise"),
    ({"obs_noise": [0.1] * 12}, "obs_noise"),
    ({"obs_noise": [0.1] * 10 + [-0.1]}, "obs_noise"),
    ({"obs_noise": [0.1] * 10 + [math.nan]}, "obs_noise"),
    ({"obs_noise": np.full((11, 1), 0.1)}, "obs_noise"),
]


@pytest.mark.parametrize(
    ("kwargs", "name"), BAD, ids=lambda v: repr(v) if isinstance(v, dict) else v
)
def test_bad_sensing_arguments_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("BigFoot-Speed-v0", **kwargs)


def test_bad_arguments_raise_in_every_task_and_the_batched_env():
    with pytest.raises(ValueError, match="obs_noise"):
        gym.make("BigFoot-Square-v0", obs_noise=[0.1] * 11)  # 16 entries there
    with pytest.raises(ValueError, match="camera_fps"):
        gym.make_vec("BigFoot-Maze-v0", num_envs=2, vectorization_mode=VEP, camera_fps=-1)
    with pytest.raises(ValueError, match="obs_delay"):
        gym.make_vec("BigFoot-Speed-v0", num_envs=2, vectorization_mode=VEP, obs_delay=2)


def test_the_options_pass_through_make_make_vec_and_the_command_line_pairs():
    from bigfoot_agents.train import parse_pairs

    kw = parse_pairs(["camera_fps=30", "obs_delay=2", "obs_noise=[0.01]*11"], "--env-kwargs")
    assert kw["camera_fps"] == 30 and kw["obs_delay"] == 2
    with pytest.raises(ValueError, match="obs_noise"):  # not a literal: kept as text
        gym.make("BigFoot-Speed-v0", **kw)
    kw = parse_pairs(["camera_fps=30", "obs_delay=2", "obs_noise=0.01"], "--env-kwargs")
    env = gym.make("BigFoot-Speed-v0", **kw).unwrapped
    assert (env.camera_fps, env.obs_delay, env.obs_noise) == (30.0, 2, 0.01)
    vec = gym.make_vec("BigFoot-Speed-v0", num_envs=2, vectorization_mode=VEP, **kw)
    assert isinstance(vec, BigFootVectorEnv)
    assert (vec.env.camera_fps, vec.env.obs_delay, vec.env.obs_noise) == (30.0, 2, 0.01)
    vec.close()


@pytest.mark.parametrize(
    ("env_id", "trigger"), [("BigFoot-Speed-v0", "heel_strike"), ("BigFoot-Maze-v0", "period")]
)
def test_the_gymnasium_env_checker_passes_with_sensing(env_id, trigger):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, trigger=trigger, camera_fps=30, obs_delay=2, obs_noise=0.01).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_rendering_with_the_camera_does_not_change_the_motion():
    acts = _actions(15, seed=7)
    kw = {"trigger": "heel_strike", "camera_fps": 60, "obs_delay": 1}
    o1, i1, _ = _rollout(gym.make("BigFoot-Speed-v0", **kw), acts)
    env = gym.make("BigFoot-Speed-v0", render_mode="rgb_array_list", **kw)
    o2, i2, _ = _rollout(env, acts)  # records the motion inside the steps (small buffers)
    np.testing.assert_array_equal(o1, o2)
    assert [(i["x"], i["time"]) for i in i1] == [(i["x"], i["time"]) for i in i2]
