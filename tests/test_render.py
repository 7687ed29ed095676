"""Rendering of LadleCrane-v0 (pygame, headless: tests/conftest.py sets SDL_VIDEODRIVER=dummy)."""

from __future__ import annotations

import os
import warnings

import gymnasium as gym
import numpy as np
import pygame  # the [render] extra; a missing pygame fails here rather than skipping
import pytest

import crane_env  # noqa: F401  (registers the ids)

WIDTH, HEIGHT, MARGIN, SPAN = 800, 400, 40.0, 28.5
TROLLEY_RGB = (30, 80, 200)


def trolley_column(frame: np.ndarray) -> float:
    """Mean pixel column of the trolley's colour in the frame."""
    mask = np.all(frame == np.array(TROLLEY_RGB, dtype=np.uint8), axis=-1)
    assert mask.sum() > 100, "no trolley drawn"
    return float(np.nonzero(mask)[1].mean())


def expected_column(x: float) -> float:
    return MARGIN + x * (WIDTH - 2 * MARGIN) / SPAN


def test_rgb_array_frames_show_the_moving_trolley():
    env = gym.make("LadleCrane-v0", render_mode="rgb_array")
    _, info = env.reset(seed=0)
    first = env.render()
    assert isinstance(first, np.ndarray) and first.shape == (HEIGHT, WIDTH, 3) and first.dtype == np.uint8
    assert trolley_column(first) == pytest.approx(expected_column(info["trolley_position"]), abs=3.0)
    for _ in range(80):
        info = env.step(np.array([1.0], np.float32))[4]
    later = env.render()
    assert later.shape == (HEIGHT, WIDTH, 3) and later.dtype == np.uint8
    assert info["trolley_position"] > 10.0
    assert np.count_nonzero(np.any(first != later, axis=-1)) > 500  # the picture changes...
    # ...and the trolley is drawn where the state says it is
    assert trolley_column(later) == pytest.approx(expected_column(info["trolley_position"]), abs=3.0)
    # a frame is a copy, not a view of the drawing surface
    again = env.render()
    again[:] = 0
    assert np.array_equal(env.render(), later)
    env.close()


def test_rgb_array_shows_the_swing_and_the_beam_deflection():
    env = gym.make("LadleCrane-v0", render_mode="rgb_array")
    env.reset(seed=0)
    still = env.render()
    env.reset(seed=0, options={"initial_swing_angle": 0.5})
    swung = env.render()
    assert np.count_nonzero(np.any(still != swung, axis=-1)) > 100  # rope and payload move
    # an unloaded girder is drawn straighter than one with the trolley at midspan
    env.reset(seed=0, options={"start": 14.25})
    mid = env.render()
    assert np.count_nonzero(np.any(mid != still, axis=-1)) > 100
    env.close()


def test_human_mode_runs_headless():
    assert os.environ.get("SDL_VIDEODRIVER") == "dummy"
    env = gym.make("LadleCrane-v0", render_mode="human")
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.array([0.5], np.float32))
    assert env.render() is None
    screen = env.unwrapped._renderer.screen
    assert screen.get_size() == (WIDTH, HEIGHT)
    env.close()
    assert env.unwrapped._renderer is None


def test_render_without_render_mode_warns_and_returns_none():
    env = gym.make("LadleCrane-v0")
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert env.unwrapped.render() is None
    assert any("LadleCraneEnv.render() called without a render_mode" in str(w.message) for w in caught)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert env.render() is None  # through gymnasium.make's wrappers too
    assert any("render_mode" in str(w.message) for w in caught)
    assert env.unwrapped._renderer is None  # nothing was drawn
    env.close()


def test_rendering_starts_no_audio():
    """Only pygame's display is initialised (pygame.init() would start the mixer: ALSA/XDG errors without sound,
    e.g. under gymnasium's check_env)."""
    for mode in ("rgb_array", "human"):
        env = gym.make("LadleCrane-v0", render_mode=mode)
        env.reset(seed=0)
        env.render()
        assert pygame.mixer.get_init() is None, mode
        env.close()
    assert pygame.mixer.get_init() is None


def test_check_env_prints_no_sdl_or_audio_errors_on_a_machine_without_a_display():
    """gymnasium's check_env renders every declared mode ("human" too): on a headless machine that used to print
    SDL's ALSA / XDG_RUNTIME_DIR errors.  Run as a user would, without the tests' SDL settings."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items()
           if k not in ("SDL_VIDEODRIVER", "SDL_AUDIODRIVER", "DISPLAY", "WAYLAND_DISPLAY", "XDG_RUNTIME_DIR")}
    code = ("import gymnasium as gym, crane_env\n"
            "from gymnasium.utils.env_checker import check_env\n"
            "check_env(gym.make('LadleCrane-v0').unwrapped)\n")
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    for text in ("XDG_RUNTIME_DIR", "ALSA", "error:"):
        assert text not in res.stderr and text not in res.stdout, (text, res.stderr)
