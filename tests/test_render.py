"""Rendering: frames inside the steps, clips, the window, and that none of it moves the robot."""

from __future__ import annotations

import math
import pickle
import sys
import time
import types
import warnings

import gymnasium as gym
import numpy as np
import pytest

import bigfoot_gym  # noqa: F401  (registers the environments)
from bigfoot_gym.envs.tasks import SpeedEnv
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim.stepper import TERMINAL_EVENTS, Stepper
from tests.step_ref import Train, documented_step, stance_sign

DEG = math.pi / 180


def _paper_action(env):
    """The paper's heel-strike scheme (60°, 20°, P_L 22.5 ms, P_Area 10 ms) as an action."""
    a = env.unwrapped.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    if env.action_space.shape[0] == 5:
        a = np.append(a, np.float32(0.0))
    return a


def _actions(n, dim, seed=0):
    """The paper's pulse with small random variations (the robot keeps walking)."""
    rng = np.random.default_rng(seed)
    base = SpeedEnv().pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    a = np.clip(base + rng.uniform(-0.15, 0.15, (n, 4)), -1, 1).astype(np.float32)
    if dim == 5:
        a = np.hstack([a, rng.uniform(-0.05, 0.05, (n, 1)).astype(np.float32)])
    return a


def _rollout(env, actions, seed=3):
    obs, _ = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, {})]
    for a in actions:
        step = env.step(a)
        out.append(step)
        if step[2] or step[3]:
            break
    return out


def _assert_same(a, b):
    assert len(a) == len(b)
    for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, te1, tr1) == (r2, te2, tr2)
        assert i1.keys() == i2.keys()
        for k in i1:
            assert repr(i1[k]) == repr(i2[k]), k


# ----------------------------------------------------------------------------- arguments
def test_render_arguments_are_validated():
    for kw in (
        {"render_mode": "video"},
        {"render_fps": 0},
        {"render_fps": -30},
        {"render_fps": float("nan")},
        {"render_fps": True},
        {"render_slowdown": 0.0},
        {"render_slowdown": float("inf")},
        {"render_slowdown": "2"},
    ):
        name = next(iter(kw))
        with pytest.raises(ValueError, match=name):
            SpeedEnv(**kw)
    env = SpeedEnv(render_mode="rgb_array_list", render_fps=24, render_slowdown=3)
    assert env.metadata["render_fps"] == 24 and SpeedEnv.metadata["render_fps"] == 30
    assert set(SpeedEnv.metadata["render_modes"]) == {"human", "rgb_array", "rgb_array_list"}


def test_no_render_mode_renders_nothing_and_records_nothing():
    env = gym.make("BigFoot-Speed-v0")
    env.reset(seed=0)
    env.step(_paper_action(env))
    assert env.render() is None
    st = env.unwrapped._stepper
    assert st._rec[0].size == 0 and not st._chunks  # the integrator keeps no intermediate state
    assert env.unwrapped._frames == []
    assert SpeedEnv(render_mode="rgb_array_list").render() is None  # before reset


# ----------------------------------------------------------------------------- frames
@pytest.mark.parametrize("env_id", ["BigFoot-Speed-v0", "BigFoot-Square-v0"])
def test_rgb_array_list_frames_follow_simulated_time(env_id):
    fps, slow = 20, 1.5
    env = gym.make(env_id, render_mode="rgb_array_list", render_fps=fps, render_slowdown=slow)
    env.reset(seed=0)
    rate = fps * slow  # frames per simulated second
    first = env.render()
    assert len(first) == 1  # the initial state
    assert env.render() == []  # render() hands each frame out once
    a = _paper_action(env)
    t_prev, total = 0.0, 1
    for k in range(4):
        *_, term, trunc, info = env.step(a)
        frames = env.render()
        t = info["time"]
        expected = math.floor(t * rate + 1e-9) - math.floor(t_prev * rate + 1e-9)
        assert abs(len(frames) - expected) <= 1, (len(frames), expected, info["step_duration"])
        if k > 0:  # the first step starts from rest and is short
            assert len(frames) >= 2  # a heel-strike step (~0.1 s) spans several frames
        for f in frames:
            assert isinstance(f, np.ndarray) and f.dtype == np.uint8
            assert f.shape == first[0].shape and f.shape[2] == 3
        # consecutive frames of a step differ (the robot rocks between them)
        for f0, f1 in zip(frames[:-1], frames[1:], strict=True):
            assert np.any(f0 != f1)
        total += len(frames)
        t_prev = t
        assert not (term or trunc)
    # the counts telescope: one frame per 1 / rate s of simulated time, plus the initial one
    assert total == 1 + math.floor(t_prev * rate + 1e-9)


def test_samples_lie_inside_the_step_and_follow_the_stance():
    """In heel-strike mode a step is one stance: every sample inside it rolls onto that foot."""
    env = SpeedEnv(render_mode="rgb_array_list")
    env.reset(seed=0)
    a = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    env.step(a)
    env._frames.clear()  # samples only: nothing is drawn in this test
    dt = 1.0 / (30 * 2.0)
    checked = 0
    for _ in range(12):
        t0, stance = env._stepper.t, env.stance
        *_, term, trunc, info = env.step(a)
        samples, env._frames = env._frames, []
        assert info["event"] == "impact"
        for t, state, x, y, n_trail in samples:
            assert t0 < t <= info["time"] + 1e-12
            assert abs(t / dt - round(t / dt)) < 1e-6  # on the grid of the frame rate
            assert stance * state[2] >= -1e-9, (t, state[2], stance)
            assert n_trail == len(env._trail) - 1
            checked += 1
        assert not (term or trunc)
    assert checked > 50


def test_final_frame_is_the_state_at_the_end_of_the_episode():
    env = SpeedEnv(render_mode="rgb_array_list", episode_time=0.3)
    env.reset(seed=0)
    a = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
    while True:
        *_, term, trunc, info = env.step(a)
        if term or trunc:
            break
    t, state, x, y, _ = env._frames[-1]
    assert t == pytest.approx(info["time"], abs=1e-12)
    np.testing.assert_array_equal(state, env._stepper.state)
    assert (x, y) == (info["x"], info["y"])


@pytest.mark.parametrize("env_id", ["BigFoot-Speed-v0", "BigFoot-Maze-v0"])
def test_rgb_array_is_the_last_state_with_front_and_side_views(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    a = _paper_action(env)
    imgs = []
    for _ in range(2):
        env.step(a)
        img = env.render()
        assert isinstance(img, np.ndarray) and img.dtype == np.uint8 and img.shape == (480, 640, 3)
        imgs.append(img)
    # the front and side views (right third of the frame) change from step to step
    assert np.any(imgs[0][:, 440:] != imgs[1][:, 440:])
    assert env.render().shape == imgs[-1].shape  # rendering again is allowed
    clone = pickle.loads(pickle.dumps(env))  # the figure is not pickled, and is rebuilt
    assert clone.render().shape == (480, 640, 3)
    env.close()  # drops the figure; rendering again builds a new one
    assert env.render().shape == (480, 640, 3)


def test_gymnasium_render_checks_pass_for_every_declared_mode():
    """check_env makes the env in each declared mode (headless: "human" shows nothing)."""
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("BigFoot-Speed-v0", render_mode="rgb_array_list").unwrapped)


def test_draw_frame_one_shot_and_bad_state():
    from bigfoot_gym.render import FrameRenderer, draw_frame

    trail = np.array([[0.0, 0.0], [1e-3, 0.0]])
    img = draw_frame(trail, np.zeros(8), size=(320, 240), title="one shot")
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    r = FrameRenderer.from_params(BigFootParams(), size=(320, 240))
    with pytest.raises(ValueError, match="finite"):
        r.draw(trail, np.full(8, np.nan))
    with pytest.raises(ValueError, match="extent"):
        r.draw(trail, np.zeros(8), extent=(1.0, 0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="size"):
        FrameRenderer(size=(10, 10))


# ----------------------------------------------------------------------------- physics
@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("BigFoot-Speed-v0", {}),
        ("BigFoot-Speed-v0", {"trigger": "period"}),
        ("BigFoot-Uphill-v0", {"reset_noise_scale": 0.02}),
        ("BigFoot-Circle-v0", {}),
    ],
)
def test_rendering_does_not_change_the_rollout(env_id, kwargs):
    plain = gym.make(env_id, **kwargs)
    dim = plain.action_space.shape[0]
    acts = _actions(40, dim)
    rendered = gym.make(env_id, render_mode="rgb_array_list", **kwargs)
    a, b = _rollout(plain, acts), _rollout(rendered, acts)
    _assert_same(a, b)
    assert len(rendered.unwrapped._frames) > 2 * len(a)  # frames were sampled (not drawn)


def _reference(actions, trigger, t_off=0.06, timeout=0.5, episode_time=10.0):
    """The step semantics of the env docstring on a bare Stepper: observations and rewards."""
    st = Stepper(BigFootParams(), 0.0)
    st.reset(None)
    train, timeouts, out = Train(), 0, []
    for act in actions:
        x0, y0 = st.x, st.lateral
        event, switched, _ = documented_step(
            st, act, trigger == "heel_strike", train, timeout, t_off, episode_time
        )
        done = event in TERMINAL_EVENTS
        timeouts = 0 if switched else timeouts + 1
        y = st.y
        s = stance_sign(st.mode)
        k = -1.0 if s < 0 else 1.0
        i, j = (0, 1) if s >= 0 else (1, 0)
        phase = 0.0 if trigger == "heel_strike" else train.next_side
        yaw = (k * y[3] + math.pi) % (2 * math.pi) - math.pi  # wrapped into [-pi, pi)
        obs = [y[i], y[j], k * y[2], yaw, y[4 + i], y[4 + j], k * y[6], k * y[7], s, 0.0]
        obs.append(phase)
        bound = [math.pi] * 4 + [200.0] * 4 + [1.0, math.pi / 2, 1.0]  # the documented bounds
        obs = np.clip(np.array(obs), -np.array(bound), bound)
        dx, dy = st.x - x0, st.lateral - y0
        reward = 1e3 * dx - 0.1 * 1e3 * abs(dy) - (100.0 if done else 0.0)  # fall_penalty
        out.append((obs.astype(np.float32), reward))
        stalled = trigger == "heel_strike" and timeouts >= 3  # max_timeouts
        if done or stalled or st.t >= episode_time - 1e-12:
            break
    return out


@pytest.mark.parametrize("trigger", ["heel_strike", "period"])
def test_env_step_matches_the_documented_loop_on_a_bare_stepper(trigger):
    """The env's step (its fast Python shell) reproduces a plain re-implementation."""
    acts = _actions(60, 4, seed=5)
    env = SpeedEnv(trigger=trigger)
    env.reset(seed=0)
    ref = _reference(acts, trigger)
    n = 0
    for a, (obs_ref, r_ref) in zip(acts, ref, strict=False):
        obs, r, term, trunc, info = env.step(a)
        np.testing.assert_allclose(obs, obs_ref, rtol=1e-6, atol=1e-7)
        assert r == pytest.approx(r_ref, rel=1e-9, abs=1e-12)
        n += 1
        if term or trunc:
            break
    assert n == len(ref) and n >= 20


# ----------------------------------------------------------------------------- clips
@pytest.fixture
def fake_moviepy(monkeypatch):
    """A stand-in for moviepy's ImageSequenceClip that keeps what it would write."""
    written = []

    class ImageSequenceClip:
        def __init__(self, frames, fps=None, **kwargs):
            self.frames, self.fps = list(frames), fps

        def write_videofile(self, path, logger=None, **kwargs):
            written.append((path, self.frames, self.fps))

    mods = {}
    for name in (
        "moviepy",
        "moviepy.video",
        "moviepy.video.io",
        "moviepy.video.io.ImageSequenceClip",
    ):
        mods[name] = types.ModuleType(name)
    mods["moviepy.video.io.ImageSequenceClip"].ImageSequenceClip = ImageSequenceClip
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    return written


def _record(wrapper_cls, tmp_path, steps=3, **kwargs):
    env = gym.make("BigFoot-Speed-v0", render_mode="rgb_array_list", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium warns about an existing video folder
        env = wrapper_cls(env, str(tmp_path), episode_trigger=lambda ep: ep == 0)
    env.reset(seed=0)
    a = _paper_action(env)
    t = 0.0
    for _ in range(steps):
        *_, info = env.step(a)
        t = info["time"]
    env.close()
    return t


def test_record_video_keeps_every_frame_of_each_step(fake_moviepy, tmp_path):
    from bigfoot_gym.render import RecordVideo

    t = _record(RecordVideo, tmp_path, render_fps=25, render_slowdown=2)
    ((path, frames, fps),) = fake_moviepy
    assert path.endswith(".mp4") and fps == 25
    assert len(frames) == 1 + math.floor(t * 25 * 2 + 1e-9)
    assert all(f.shape == (480, 640, 3) and f.dtype == np.uint8 for f in frames)


def test_gymnasium_record_video_keeps_one_frame_per_step(fake_moviepy, tmp_path):
    """Why bigfoot_gym.render.RecordVideo exists: gymnasium's keeps the last frame of each list."""
    from gymnasium.wrappers import RecordVideo

    _record(RecordVideo, tmp_path, steps=3)
    ((_, frames, _),) = fake_moviepy
    assert len(frames) == 1 + 3


def test_record_video_writes_a_clip(tmp_path):
    pytest.importorskip("moviepy")
    from moviepy import VideoFileClip

    from bigfoot_gym.render import RecordVideo

    t = _record(RecordVideo, tmp_path, steps=2, render_fps=20, render_slowdown=1)
    (clip,) = list(tmp_path.glob("*.mp4"))
    assert clip.stat().st_size > 1000
    with VideoFileClip(str(clip)) as v:
        assert v.size == [640, 480]
        assert v.duration == pytest.approx((1 + math.floor(t * 20 + 1e-9)) / 20, abs=0.11)


# ----------------------------------------------------------------------------- human
@pytest.mark.platform_skip(
    not sys.platform.startswith("linux"), reason="display variables of Linux"
)
def test_human_mode_without_a_display_warns_and_shows_nothing(monkeypatch, caplog):
    from bigfoot_gym.render.human import check_display

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ValueError, match="render_mode='human' needs a display.*rgb_array_list"):
        check_display()
    with caplog.at_level("WARNING", logger="bigfoot_gym.envs.base"):
        env = gym.make("BigFoot-Speed-v0", render_mode="human")
    assert "needs a display" in caplog.text and "shows nothing" in caplog.text
    env.reset(seed=0)
    a = _paper_action(env)
    t0 = time.perf_counter()
    for _ in range(5):
        env.step(a)
    assert time.perf_counter() - t0 < 1.0  # no pacing, no drawing
    assert env.render() is None and env.unwrapped._viewer is None
    assert env.unwrapped._frames == [] and env.unwrapped._stepper._rec[0].size == 0
    env.close()


def test_human_mode_shows_the_frames_paced_in_one_window(monkeypatch):
    """Headless: the window logic on matplotlib's Agg backend (plt.pause then just waits)."""
    import matplotlib.pyplot as plt

    from bigfoot_gym.render import human

    monkeypatch.setattr(human, "check_display", lambda: "agg")
    prev = plt.get_backend()
    plt.switch_backend("agg")
    try:
        fps = 60
        env = SpeedEnv(render_mode="human", render_fps=fps, render_slowdown=1.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # Agg "cannot be shown"
            env.reset(seed=0)
            viewer = env._viewer
            assert viewer is not None and viewer.shown == 1 and env.render() is None
            a = env.pulse_to_action(60 * DEG, 20 * DEG, 10 / 22.5, 22.5e-3)
            env.step(a)
            n0 = viewer.shown
            t0 = time.perf_counter()
            env.step(a)
            wall, shown = time.perf_counter() - t0, viewer.shown - n0
            assert shown >= 4  # one heel-strike step, about 0.13 s, at 60 frames per s
            assert wall >= 0.8 * (shown - 1) / fps  # paced in wall time
            n = viewer.shown
            fig = viewer._fig
            assert len(plt.get_fignums()) >= 1 and fig is not None
            plt.close(fig)  # the user closes the window: no more frames, no waiting
            t0 = time.perf_counter()
            env.step(a)
            assert viewer.closed and viewer.shown == n
            assert time.perf_counter() - t0 < 0.5
            env.reset(seed=1)  # a new episode opens a new window
            assert not viewer.closed and viewer.shown == n + 1
            env.close()
            assert env._viewer is None
    finally:
        plt.close("all")
        plt.switch_backend(prev)
