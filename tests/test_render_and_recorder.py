import os
import subprocess
import sys

import gymnasium as gym
import imageio_ffmpeg
import numpy as np
import pytest
from gymnasium.wrappers import RecordVideo

from coachgan_envs.datasets import ISVDataset
from coachgan_envs.registration import ENVS
from coachgan_envs.wrappers import ISVRecorder


def colour_present(frame: np.ndarray, rgb: tuple[int, int, int]) -> bool:
    return bool(np.any(np.all(frame == np.array(rgb, dtype=np.uint8), axis=-1)))


def test_rgb_array_draws_the_scene_without_a_display():
    with gym.make("Tennis2D-v0", render_mode="rgb_array") as env:
        env.reset(seed=0)
        first = env.render()
        for _ in range(10):
            env.step(env.action_space.sample())
        frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[:2] == (400, 640)
    from coachgan_envs.tennis import render

    for colour in (render._BALL, render._BAT, render._TARGET, render._LINK, render._FLOOR):
        assert colour_present(frame, colour), colour
    assert not np.array_equal(first, frame)  # the ball and the arm moved


def test_human_mode_opens_a_window(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", os.environ.get("SDL_VIDEODRIVER", "dummy"))
    with gym.make("Tennis2D-v0", render_mode="human") as env:
        env.reset(seed=0)
        env.step(env.action_space.sample())
        import pygame

        assert pygame.display.get_surface() is not None
        assert pygame.display.get_surface().get_size() == (640, 400)
    assert not pygame.display.get_init()


_RENDER_MUJOCO_ENVS = """
import gc, sys
import gymnasium as gym
import coachgan_envs

close = sys.argv[1] == "close"
envs = []
for env_id in ("PlanarReacher-v0", "PlanarReacherGoal-v0", "UnityReacher-v0"):
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.std() > 1, (env_id, frame.shape)
    if close:
        env.close()
    envs.append(env)
if not close:
    del env, envs[0]  # the first env is garbage collected unclosed, the others left open
    gc.collect()
print("rendered")
"""


@pytest.mark.parametrize("how", ["close", "never close"])
def test_mujoco_envs_free_their_renderers_quietly(how):
    """Regression: the exit printed "Exception ignored in: OffScreenViewer.__del__ ...
    'NoneType' object has no attribute 'OSMesaDestroyContext'", closed or not."""
    run = subprocess.run(
        [sys.executable, "-c", _RENDER_MUJOCO_ENVS, how],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0 and "rendered" in run.stdout, run.stderr
    assert "Exception ignored" not in run.stderr and "Traceback" not in run.stderr, run.stderr


@pytest.mark.parametrize("env_id", list(ENVS))
def test_every_env_checks_render_mode_and_actions_alike(env_id):
    """The checks of coachgan_envs.env_checks: one message for every env."""
    with pytest.raises(ValueError, match=r"render_mode must be None or one of \['human', "):
        gym.make(env_id, render_mode="ascii")
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    (n,) = env.action_space.shape
    with pytest.raises(ValueError, match=rf"action must have shape \({n},\), got \(1, {n}\)"):
        env.step(np.zeros((1, n)))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.full(n, np.nan))
    env.close()


@pytest.mark.parametrize("env_id", list(ENVS))
def test_record_video_writes_an_episode_of_every_env(env_id, tmp_path):
    """Gymnasium's RecordVideo (MoviePy, the video extra) writes an mp4 of the episode's frames."""
    env = gym.make(env_id, render_mode="rgb_array", max_episode_steps=12)
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda _: True, disable_logger=True)
    env.reset(seed=0)
    env.action_space.seed(0)
    done, steps = False, 0
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done, steps = terminated or truncated, steps + 1
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert steps <= frames <= steps + 1  # a frame a step (and the reset's)


def test_recorder_rows_match_the_episode_infos(tmp_path):
    env = ISVRecorder(gym.make("Tennis2D-v0", n_joints=5, control="pose"))
    env.reset(seed=0)
    last_infos = []
    while len(last_infos) < 40:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            last_infos.append(info)
            env.reset()
    env.reset()  # an unfinished episode is not recorded
    ds = env.dataset()
    assert len(ds) == env.n_episodes == 40
    assert ds.n_joints == 5 and ds.arm["n_joints"] == 5
    assert ds.metadata["env_id"] == "Tennis2D-v0" and ds.metadata["control"] == "pose"
    for i, info in enumerate(last_infos):
        np.testing.assert_array_equal(ds.condition[i], info["condition"])
        assert ds.intercepted[i] == info["intercepted"]
        assert ds.success[i] == info["is_success"]
        assert ds.contact_step[i] == info["contact_step"]
        if info["bat_contact"]:
            np.testing.assert_array_equal(ds.bat_position[i], info["bat_position"])
            np.testing.assert_array_equal(ds.rebound_velocity[i], info["rebound_velocity"])
        else:
            assert np.all(np.isnan(ds.bat_position[i]))
    assert len(env.dataset(start=30)) == 10

    path = env.save(tmp_path / "isv")
    loaded = ISVDataset.load(path)
    assert loaded.equals(ds)
    env.clear()
    assert env.n_episodes == 0


def test_recorder_refuses_other_envs():
    with pytest.raises(TypeError, match="Tennis2D"):
        ISVRecorder(gym.make("Pendulum-v1"))
