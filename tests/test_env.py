"""Tests of the Gymnasium environment LadleCrane-v0 (crane_env/env.py and the batched kernel behind it).

Each test checks a property that the environment could get wrong; the scripted controllers are built from the
public profile API (a ZV-shaped trapezoid through the acceleration action).
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.utils.seeding import np_random as seeded_rng
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import crane_env
from crane_env.envs import spec
from crane_env import (
    RANDOMIZED_KWARGS,
    CraneParams,
    LadleCraneEnv,
    ShapedProfile,
    TrapezoidalProfile,
    simulate,
    zv_shaper,
)
from crane_env.envs.rewards import DEFAULT_WEIGHTS, REWARD_TERMS

A_MAX = 0.5  # default max_acceleration [m/s^2]
PAPER = TrapezoidalProfile(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)  # the paper's 1.2 m/s pattern
ZV = ShapedProfile(PAPER, *zv_shaper(2.0 * math.pi / CraneParams().swing_period))  # ZV for the nominal rope
REQUIRED_INFO = ("time", "trolley_position", "trolley_velocity", "swing_angle", "midspan_deflection",
                 "cabin_acceleration")
TERM_KEYS = tuple("reward_" + t for t in REWARD_TERMS)


def profile_action(profile, k: int, dt: float = 0.1, a_max: float = A_MAX) -> np.ndarray:
    """The acceleration command that makes the trolley follow ``profile`` over control step k (mid-step value:
    exact when the profile's acceleration is constant over the step)."""
    return np.array([float(profile.acceleration(k * dt + 0.5 * dt)) / a_max], dtype=np.float32)


def run_profile(env, profile, *, seed=None, options=None, max_steps=100_000):
    """Follow an open-loop profile until the episode ends; returns (obs list, rewards, infos, terminated,
    truncated) with the reset observation/info first."""
    obs, info = env.reset(seed=seed, options=options)
    observations, rewards, infos = [obs], [], [info]
    terminated = truncated = False
    k = 0
    while not (terminated or truncated) and k < max_steps:
        obs, reward, terminated, truncated, info = env.step(profile_action(profile, k))
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        k += 1
    return observations, rewards, infos, terminated, truncated


def run_actions(env, actions, *, seed=None, options=None):
    obs, info = env.reset(seed=seed, options=options)
    observations, rewards, infos, ends = [obs], [], [info], []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        ends.append((terminated, truncated))
        if terminated or truncated:
            break
    return observations, rewards, infos, ends


# ---- registration, checkers ----------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ["LadleCrane-v0", "LadleCraneRandom-v0"])
def test_gymnasium_and_sb3_checkers_pass_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped)
        sb3_check_env(env.unwrapped, warn=True)
    messages = [f"{w.category.__name__}: {w.message}" for w in caught]
    assert messages == []
    env.close()


def test_make_by_id_and_module_id_spec_and_control_period():
    assert crane_env.LadleCraneEnv is LadleCraneEnv
    for env_id in ("LadleCrane-v0", "crane_env:LadleCrane-v0"):
        env = gym.make(env_id)
        assert env.spec.max_episode_steps == 900
        assert isinstance(env.unwrapped, LadleCraneEnv)
        assert env.unwrapped.dt == 0.1
        assert env.unwrapped.physics_dt == 0.02 and env.unwrapped.n_substeps == 5
        assert env.unwrapped.max_episode_steps == 900
        assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        assert env.observation_space.shape == (9,) and env.observation_space.dtype == np.float32
        env.close()
    random_env = gym.make("LadleCraneRandom-v0")
    assert random_env.spec.max_episode_steps == 900
    for key, value in RANDOMIZED_KWARGS.items():
        assert getattr(random_env.unwrapped, key) == tuple(value)


# ---- reward ----------------------------------------------------------------------------------------------------
def check_reward_sums(rewards, infos):
    for k, (reward, info) in enumerate(zip(rewards, infos[1:])):
        assert set(TERM_KEYS) <= set(info)
        total = sum(info[key] for key in TERM_KEYS)
        assert reward == pytest.approx(total, rel=1e-12, abs=1e-12), f"step {k}"
        assert math.isfinite(reward)


def test_reward_is_the_sum_of_its_terms_random_actions_to_truncation():
    env = gym.make("LadleCraneRandom-v0")
    actions = np.random.default_rng(3).uniform(-1.2, 1.2, size=(900, 1)).astype(np.float32)
    _, rewards, infos, ends = run_actions(env, actions, seed=3)
    assert len(rewards) == 900 and ends[-1] == (False, True)
    check_reward_sums(rewards, infos)
    last = infos[-1]
    # The final-error term is paid on the last step only, as -w |payload position - target|.
    assert all(info["reward_final_error"] == 0.0 for info in infos[1:-1])
    expected = -DEFAULT_WEIGHTS["final_error_weight"] * abs(last["payload_position"] - last["target"])
    assert last["reward_final_error"] == pytest.approx(expected, rel=1e-12)
    assert expected < -1.0  # random actions leave the payload far from the target
    assert all(info["reward_delivery"] == 0.0 for info in infos[1:])


def test_reward_is_the_sum_of_its_terms_on_a_delivery_episode():
    env = gym.make("LadleCrane-v0")
    _, rewards, infos, terminated, truncated = run_profile(env, ZV)
    assert terminated and not truncated and infos[-1]["delivered"]
    check_reward_sums(rewards, infos)
    last = infos[-1]
    assert last["reward_delivery"] == DEFAULT_WEIGHTS["delivery_bonus"]
    assert last["reward_final_error"] == pytest.approx(
        -DEFAULT_WEIGHTS["final_error_weight"] * abs(last["payload_position"] - last["target"]), rel=1e-12)
    assert last["reward_final_error"] != 0.0
    # progress sums to its weight for a complete move (start distance 24 m, ends within the tolerance).
    progress = sum(info["reward_progress"] for info in infos[1:])
    assert progress == pytest.approx(DEFAULT_WEIGHTS["progress_weight"], abs=0.01)
    # the penalties are negative integrals and are actually nonzero during the move
    for key in ("reward_swing", "reward_deflection", "reward_cabin", "reward_time"):
        values = np.array([info[key] for info in infos[1:]])
        assert np.all(values <= 0.0) and values.min() < 0.0, key


def test_reward_weights_are_constructor_arguments():
    actions = [profile_action(PAPER, k) for k in range(60)]
    _, _, base, _ = run_actions(gym.make("LadleCrane-v0"), actions, seed=0)
    doubled = {k: 2.0 * v for k, v in DEFAULT_WEIGHTS.items()}
    _, rewards, scaled, _ = run_actions(gym.make("LadleCrane-v0", **doubled), actions, seed=0)
    check_reward_sums(rewards, scaled)
    for b, s in zip(base[1:], scaled[1:]):
        for key in TERM_KEYS:
            assert s[key] == pytest.approx(2.0 * b[key], rel=1e-12, abs=1e-300), key
    zero = {k: 0.0 for k in DEFAULT_WEIGHTS}
    _, rewards, _, _ = run_actions(gym.make("LadleCrane-v0", **zero), actions, seed=0)
    assert rewards == [0.0] * len(rewards)


# ---- determinism and randomisation -----------------------------------------------------------------------------
def trajectory(env_id, seed, actions, **kwargs):
    env = gym.make(env_id, **kwargs)
    observations, rewards, infos, _ = run_actions(env, actions, seed=seed)
    return np.array(observations), np.array(rewards), infos


def test_same_seed_same_trajectory_under_randomisation():
    actions = np.random.default_rng(0).uniform(-1, 1, size=(150, 1)).astype(np.float32)
    o1, r1, i1 = trajectory("LadleCraneRandom-v0", 11, actions)
    o2, r2, i2 = trajectory("LadleCraneRandom-v0", 11, actions)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and i1 == i2
    o3, r3, i3 = trajectory("LadleCraneRandom-v0", 12, actions)
    assert not np.array_equal(o1[0], o3[0])
    assert i1[0]["rope_length"] != i3[0]["rope_length"]
    assert not np.array_equal(r1, r3)


def test_episode_sequence_is_reproducible_and_unseeded_resets_continue_the_stream():
    def episodes(seed):
        env = gym.make("LadleCraneRandom-v0")
        first = env.reset(seed=seed)[1]
        return [first] + [env.reset()[1] for _ in range(3)]

    a, b = episodes(5), episodes(5)
    assert a == b
    ropes = [info["rope_length"] for info in a]
    assert len(set(ropes)) == 4  # each reset draws a new episode


def test_default_resets_are_the_nominal_move_whatever_the_seed():
    env = gym.make("LadleCrane-v0")
    p = CraneParams()
    obs0, info0 = env.reset(seed=0)
    for seed in (1, 2, 12345, None):
        obs, info = env.reset(seed=seed)
        assert np.array_equal(obs, obs0) and info == info0
    assert info0["rope_length"] == p.rope_length == 5.7
    assert info0["payload_mass"] == p.payload_mass == 20000.0
    assert info0["target"] == 26.25 and info0["trolley_position"] == 2.25
    assert info0["swing_angle"] == 0.0 and info0["swing_rate"] == 0.0
    assert env.unwrapped.episode_params == p
    actions = np.random.default_rng(1).uniform(-1, 1, size=(50, 1)).astype(np.float32)
    o1, r1, i1 = trajectory("LadleCrane-v0", 0, actions)
    o2, r2, i2 = trajectory("LadleCrane-v0", 99, actions)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and i1 == i2


def test_randomised_variant_draws_rope_mass_target_and_swing_from_np_random():
    env = gym.make("LadleCraneRandom-v0")
    ranges = [RANDOMIZED_KWARGS[k] for k in
              ("rope_length_range", "payload_mass_range", "target_range", "initial_swing_range")]
    seen = []
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        rng, _ = seeded_rng(seed)
        expected = [float(rng.uniform(lo, hi)) for lo, hi in ranges]  # drawn in this fixed order
        got = [info["rope_length"], info["payload_mass"], info["target"], info["swing_angle"]]
        assert got == pytest.approx(expected, rel=1e-15, abs=0.0)
        for value, (lo, hi) in zip(got, ranges):
            assert lo <= value <= hi
        assert obs[8] == np.float32(info["rope_length"] / 10.0)  # the rope entry of the observation
        assert obs[3] == np.float32(info["swing_angle"] / 0.1)
        assert obs[0] == np.float32((info["target"] - 2.25) / 10.0)
        assert env.unwrapped.episode_params.rope_length == info["rope_length"]
        assert env.unwrapped.episode_params.payload_mass == info["payload_mass"]
        seen.append(got)
    seen = np.array(seen)
    for column in range(4):
        assert len(np.unique(seen[:, column])) == len(seen)  # every quantity varies


def test_each_randomisation_range_switches_on_only_its_quantity():
    env = gym.make("LadleCrane-v0", rope_length_range=(4.0, 6.0))
    infos = [env.reset(seed=s)[1] for s in range(4)]
    assert len({i["rope_length"] for i in infos}) == 4
    assert {i["payload_mass"] for i in infos} == {20000.0}
    assert {i["target"] for i in infos} == {26.25}
    assert {i["swing_angle"] for i in infos} == {0.0}


def test_reset_options_fix_the_randomised_quantities():
    env = gym.make("LadleCraneRandom-v0")
    opts = {"rope_length": 8.0, "payload_mass": 10000.0, "target": 15.0, "initial_swing_angle": 0.02}
    for seed in (0, 1):
        obs, info = env.reset(seed=seed, options=opts)
        assert info["rope_length"] == 8.0 and info["payload_mass"] == 10000.0
        assert info["target"] == 15.0 and info["swing_angle"] == 0.02
        assert obs[8] == np.float32(0.8) and obs[3] == np.float32(0.2)
        assert env.unwrapped.episode_params == CraneParams(rope_length=8.0, payload_mass=10000.0)
    # The physics uses the fixed rope: released from 0.02 rad with the trolley parked, the payload crosses the
    # vertical after a quarter period (pi / 2) sqrt(l / g) = 1.4185 s for 8 m (1.1973 s for 5.7 m).
    thetas = [info["swing_angle"]]
    for _ in range(20):
        thetas.append(env.step(np.zeros(1, np.float32))[4]["swing_angle"])
    th = np.array(thetas)
    j = int(np.nonzero(np.sign(th[1:]) != np.sign(th[:-1]))[0][0])
    crossing = 0.1 * j + 0.1 * th[j] / (th[j] - th[j + 1])
    assert crossing == pytest.approx(0.5 * math.pi * math.sqrt(8.0 / 9.81), abs=0.01)
    # start can be fixed too
    _, info = env.reset(options={"start": 10.0, "target": 20.0})
    assert info["trolley_position"] == 10.0 and info["target"] == 20.0
    # options hold for one episode only: the default env returns to the nominal move
    nominal = gym.make("LadleCrane-v0")
    _, info = nominal.reset(seed=0, options=opts | {"start": 5.0})
    assert info["rope_length"] == 8.0 and info["trolley_position"] == 5.0
    _, info = nominal.reset()
    assert info["rope_length"] == 5.7 and info["payload_mass"] == 20000.0 and info["target"] == 26.25
    assert info["trolley_position"] == 2.25 and info["swing_angle"] == 0.0
    assert nominal.unwrapped.episode_params == CraneParams()


@pytest.mark.parametrize("options, match", [
    ({"rope": 8.0}, r"unknown options \['rope'\].*allowed"),
    ({"target": 27.0}, r"target = 27.0 is outside the allowed range \[2.25, 26.25\] m \(within the rails\)"),
    ({"start": 1.0}, r"start = 1.0 is outside the allowed range \[2.25, 26.25\] m \(within the rails\)"),
    ({"initial_swing_angle": 1.6}, r"initial_swing_angle = 1.6 is outside the allowed range \(-1.5, 1.5\) rad"),
    ({"rope_length": -1.0}, r"rope_length = -1.0 is outside the allowed range \[0.1, 100\] m"),
    ({"rope_length": float("nan")}, r"rope_length = nan must be a finite number in"),
    ({"payload_mass": -5.0}, r"payload_mass = -5.0 is outside the allowed range \[0, 1e\+06\] kg"),
])
def test_bad_reset_options_raise_naming_the_field_and_range(options, match):
    env = gym.make("LadleCrane-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(options=options)


def test_a_fixed_open_loop_profile_cannot_solve_the_randomised_episodes():
    # The ZV-shaped paper move delivers the nominal episode...
    _, _, infos, terminated, _ = run_profile(gym.make("LadleCrane-v0"), ZV)
    assert terminated and infos[-1]["delivered"]
    # ...but not most randomised ones (other ropes, masses, targets, initial swings).  Neither does the paper's
    # unshaped trapezoid.
    env = gym.make("LadleCraneRandom-v0")
    for profile in (ZV, PAPER):
        delivered = 0
        for seed in range(20):
            _, _, infos, terminated, truncated = run_profile(env, profile, seed=seed)
            assert "physics_failure" not in infos[-1]
            delivered += infos[-1]["delivered"]
        assert delivered <= 5


# ---- actions -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(bad):
    env = gym.make("LadleCrane-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"finite.*NaN or infinite"):
        env.step(np.array([bad], dtype=np.float32))
    with pytest.raises(ValueError, match=r"NaN or infinite"):
        env.unwrapped.step(np.array([bad]))


@pytest.mark.parametrize("shape", [(2,), (0,), (1, 3)])
def test_wrong_action_shape_raises(shape):
    env = gym.make("LadleCrane-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        env.step(np.zeros(shape, dtype=np.float32))


def test_step_before_reset_raises():
    env = LadleCraneEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1, np.float32))


def test_out_of_range_action_is_clipped_to_the_bounds():
    big = [np.array([a], np.float32) for a in (5.0, 5.0, 1.7, -3.0, -1e6, 0.5)]
    unit = [np.array([a], np.float32) for a in (1.0, 1.0, 1.0, -1.0, -1.0, 0.5)]
    o1, r1, i1, _ = run_actions(gym.make("LadleCrane-v0"), big, seed=0)
    o2, r2, i2, _ = run_actions(gym.make("LadleCrane-v0"), unit, seed=0)
    assert np.array_equal(np.array(o1), np.array(o2)) and r1 == r2 and i1 == i2
    assert i1[1]["trolley_acceleration"] == pytest.approx(A_MAX, rel=1e-6)


# ---- constructor validation ------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    (dict(start=1.0), r"start = 1.0 is outside the allowed range \[2.25, 26.25\] m \(within the rails\)"),
    (dict(target=27.0), r"target = 27.0 is outside the allowed range \[2.25, 26.25\] m \(within the rails\)"),
    (dict(target=float("nan")), r"target = nan must be a finite number in \[2.25, 26.25\] m \(within the rails\)"),
    (dict(rail_limits=(-1.0, 20.0)), r"rail_limits = \(-1.0, 20.0\) must satisfy 0 <= low <= high <= 28.5 m"),
    (dict(rail_limits=(2.0, 30.0)), r"rail_limits = \(2.0, 30.0\) must satisfy 0 <= low <= high <= 28.5 m"),
    (dict(rail_limits=(10.0, 10.0)), r"rail_limits .* low < high"),
    (dict(rail_limits=5.0), r"rail_limits must be a \(low, high\) pair"),
    (dict(physics_dt=0.0), r"physics_dt = 0.0 is outside the allowed range \(0, inf\) s"),
    (dict(physics_dt=-0.01), r"physics_dt = -0.01 is outside the allowed range \(0, inf\) s"),
    (dict(control_dt=0.0), r"control_dt = 0.0 is outside the allowed range \(0, inf\) s"),
    (dict(control_dt=float("inf")), r"control_dt = inf must be a finite number in \(0, inf\) s"),
    # a step far too large for the model: rejected, naming the periods it must resolve
    (dict(physics_dt=5.0, control_dt=5.0), r"physics_dt = 5.0 is outside the allowed range \(0, 0.037\d*\] s: it "
                                           r"does not resolve the swing period .* and the first beam mode period"),
    (dict(physics_dt=0.03), r"control_dt = 0.1 s must be a whole multiple \(>= 1\) of physics_dt = 0.03 s"),
    (dict(control_dt=0.01), r"control_dt = 0.01 s must be a whole multiple \(>= 1\) of physics_dt = 0.02"),
    (dict(episode_time_limit=0.0), r"episode_time_limit = 0.0 is outside the allowed range \(0, inf\) s"),
    (dict(max_acceleration=0.0), r"max_acceleration = 0.0 is outside the allowed range \(0, inf\) m/s\^2"),
    (dict(max_speed=-1.0), r"max_speed = -1.0 is outside the allowed range \(0, inf\) m/s"),
    (dict(position_tolerance=0.0), r"position_tolerance = 0.0 is outside the allowed range \(0, inf\) m"),
    (dict(velocity_tolerance=float("nan")), r"velocity_tolerance = nan must be a finite number in \(0, inf\) m/s"),
    (dict(initial_swing_angle=1.6), r"initial_swing_angle = 1.6 is outside the allowed range \(-1.5, 1.5\) rad"),
    (dict(rope_length_range=(5.0, 3.0)), r"rope_length_range = \(5.0, 3.0\) must satisfy 0 <= low <= high"),
    (dict(rope_length_range=(0.0, 3.0)), r"rope_length_range = \(0.0, 3.0\): CraneParams.rope_length = 0.0 is "
                                         r"outside the allowed range \[0.1, 100\] m"),
    (dict(rope_length_range=(3.0, 200.0)), r"rope_length_range = \(3.0, 200.0\): CraneParams.rope_length = 200.0"),
    (dict(rope_length_range=(1.0, float("nan"))), r"rope_length_range = \(1.0, nan\) must satisfy"),
    (dict(rope_length_range=3.0), r"rope_length_range must be a \(low, high\) pair or None"),
    (dict(payload_mass_range=(-1.0, 5.0)), r"payload_mass_range = \(-1.0, 5.0\) must satisfy 0 <= low"),
    (dict(target_range=(1.0, 20.0)), r"target_range = \(1.0, 20.0\) must satisfy 2.25 <= low <= high <= 26.25"),
    (dict(initial_swing_range=(-2.0, 0.0)), r"initial_swing_range = \(-2.0, 0.0\) must satisfy -1.5 <= low"),
    (dict(newton_max_iter=0), r"newton_max_iter = 0 must be an integer >= 1"),
    (dict(newton_tol=0.0), r"newton_tol = 0.0 is outside the allowed range \(0, inf\)"),
    (dict(render_mode="vga"), r"render_mode = 'vga' must be one of \['human', 'rgb_array'\]"),
    (dict(swing_weight=float("nan")), r"swing_weight = nan must be a finite number in \(-inf, inf\)"),
    (dict(params="Table 1"), r"params must be a CraneParams"),
    # valid CraneParams that the default rails do not fit: the rails must lie on the (shorter) beam
    (dict(params=CraneParams(beam_length=20.0)), r"rail_limits = \(2.25, 26.25\) must satisfy 0 <= low <= high "
                                                 r"<= 20 m"),
    (dict(params=CraneParams(beam_length=20.0), rail_limits=(2.0, 18.0)), r"target = 26.25 is outside the "
                                                                          r"allowed range \[2, 18\] m"),
])
@pytest.mark.filterwarnings("ignore:.*render_mode='vga'")  # gymnasium.make's own warning before ours raises
def test_invalid_constructor_arguments_raise_naming_the_field_and_range(kwargs, match):
    with pytest.raises(ValueError, match=r"LadleCraneEnv\." + match):
        gym.make("LadleCrane-v0", **kwargs)


def test_a_physics_step_that_cannot_resolve_the_swing_of_a_short_rope_is_rejected():
    """On a long, slow beam (first mode 4.6 s) physics_dt = 0.1 s resolves the model, but not the 0.63-s swing of
    a 0.1 m rope: rejected when such a rope can be drawn (construction) or is asked for (reset)."""
    slow = dict(params=CraneParams(beam_length=100.0), physics_dt=0.1, control_dt=0.1)
    env = gym.make("LadleCrane-v0", **slow)
    env.reset(seed=0, options={"rope_length": 3.0})  # 3.5-s swing: resolved
    with pytest.raises(ValueError, match=r"LadleCraneEnv.physics_dt \(with the rope_length reset option, 0.1 m\) = "
                                         r"0.1 is outside the allowed range \(0, 0.0634\d*\] s: it does not resolve "
                                         r"the swing period 2 pi sqrt\(l_p/g\) = 0.6344 s"):
        env.reset(options={"rope_length": 0.1})
    with pytest.raises(ValueError, match=r"LadleCraneEnv.physics_dt \(with the shortest rope of rope_length_range, "
                                         r"0.1 m\) = 0.1 is outside the allowed range \(0, 0.0634\d*\] s"):
        gym.make("LadleCrane-v0", rope_length_range=(0.1, 3.0), **slow)


@pytest.mark.parametrize("changes, match", [
    (dict(rope_length=0.0), r"CraneParams.rope_length = 0.0 is outside the allowed range \[0.1, 100\] m"),
    (dict(cabin_position=30.0), r"CraneParams.cabin_position = 30.0 is outside the allowed range \[0, 28.5\] m"),
    (dict(n_modes=0), r"CraneParams.n_modes = 0 must be an integer >= 1"),
    (dict(payload_mass=-1.0), r"CraneParams.payload_mass = -1.0 is outside the allowed range \[0, 1e\+06\] kg"),
    (dict(damping_ratio=1.0), r"CraneParams.damping_ratio = 1.0 is outside the allowed range \[0, 1\)"),
])
def test_invalid_crane_params_passed_as_params_raise(changes, match):
    with pytest.raises(ValueError, match=match):
        gym.make("LadleCrane-v0", params=CraneParams().replace(**changes))


def test_valid_custom_params_are_used():
    env = gym.make("LadleCrane-v0", params=CraneParams(rope_length=4.0, n_modes=3), start=5.0, target=20.0)
    obs, info = env.reset(seed=0)
    assert info["rope_length"] == 4.0 and obs[8] == np.float32(0.4)
    assert info["trolley_position"] == 5.0 and info["target"] == 20.0
    assert info["midspan_deflection"] == pytest.approx(
        CraneParams(rope_length=4.0, n_modes=3).static_midspan_deflection(5.0), rel=1e-12)


# ---- trolley limits ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("direction", [+1, -1])
@pytest.mark.parametrize("max_speed", [1.2, 0.7])
def test_full_throttle_never_exceeds_the_speed_and_stops_at_the_rail_end(direction, max_speed):
    lo, hi = 2.25, 26.25
    start, end = (lo, hi) if direction > 0 else (hi, lo)
    env = gym.make("LadleCrane-v0", max_speed=max_speed, terminate_on_delivery=False)
    env.reset(seed=0, options={"start": start, "target": end})
    xs, vs, accs = [], [], []
    n_steps = int(24.0 / max_speed / 0.1) + 60  # long enough to reach the end and stand there
    for _ in range(n_steps):
        info = env.step(np.array([float(direction)], np.float32))[4]
        xs.append(info["trolley_position"])
        vs.append(info["trolley_velocity"])
        accs.append(info["trolley_acceleration"])
    xs, vs, accs = np.array(xs), direction * np.array(vs), direction * np.array(accs)
    assert np.all(xs >= lo) and np.all(xs <= hi)
    assert np.all(np.abs(vs) <= max_speed * (1 + 1e-12))
    assert vs.max() == pytest.approx(max_speed, rel=1e-9)  # it does reach the speed limit
    # it ends standing exactly on the rail end
    assert xs[-1] == pytest.approx(end, abs=1e-12) and vs[-10:] == pytest.approx(0.0, abs=1e-12)
    assert np.all(accs[-10:] == 0.0)
    # the brake overrides the command: the applied acceleration turns against it, at about a_max
    braking = np.nonzero(accs < 0.0)[0]
    assert len(braking) > 0
    assert -1.05 * A_MAX <= accs.min() <= -0.95 * A_MAX
    first, stop = braking[0], int(np.nonzero(vs == 0.0)[0][0])
    assert np.all(accs[first:stop] < 0.0), "the brake lets go before the trolley stands"
    # the trolley reaches the rail end at rest: never on the end with speed towards it
    at_end = np.abs(xs - end) <= 1e-12
    assert np.all(vs[at_end] <= 1e-12), "the trolley hits the rail end moving"


@pytest.mark.parametrize("direction", [+1, -1])
def test_rail_end_brake_per_physics_substep(direction):
    """With control_dt = physics_dt every applied acceleration is visible: the brake stays within a little more
    than a_max, the speed limit holds, and the trolley stands still whenever it is on the rail end."""
    lo, hi = 2.25, 26.25
    start, end = (lo, hi) if direction > 0 else (hi, lo)
    env = gym.make("LadleCrane-v0", control_dt=0.02, physics_dt=0.02, terminate_on_delivery=False)
    env.reset(seed=0, options={"start": start, "target": end})
    xs, vs, accs = [], [], []
    for _ in range(1300):
        info = env.step(np.array([float(direction)], np.float32))[4]
        xs.append(info["trolley_position"])
        vs.append(direction * info["trolley_velocity"])
        accs.append(direction * info["trolley_acceleration"])
    xs, vs, accs = np.array(xs), np.array(vs), np.array(accs)
    assert np.all((xs >= lo) & (xs <= hi))
    assert np.all(np.abs(vs) <= 1.2 * (1 + 1e-12))
    assert np.all(np.abs(accs) <= 1.05 * A_MAX), f"acceleration up to {np.abs(accs).max():.3f} m/s^2"
    at_end = np.abs(xs - end) <= 1e-12
    assert at_end[-1] and np.all(vs[at_end] <= 1e-12), "the trolley hits the rail end moving"


@pytest.mark.parametrize("seed", [0, 1])
def test_random_commands_near_the_rail_ends_respect_the_limits(seed):
    """Random commands biased towards a rail end (the trolley dithers against it), every substep visible."""
    lo, hi = 2.25, 26.25
    env = gym.make("LadleCrane-v0", control_dt=0.02, physics_dt=0.02, terminate_on_delivery=False)
    rng = np.random.default_rng(seed)
    for start, bias in ((hi - 1.0, +0.4), (lo + 1.0, -0.4)):
        env.reset(seed=seed, options={"start": start, "target": 14.0})
        for _ in range(1500):
            info = env.step(np.array([bias + rng.uniform(-1.0, 1.0)], np.float32))[4]
            x, v, a = info["trolley_position"], info["trolley_velocity"], info["trolley_acceleration"]
            assert lo <= x <= hi
            assert abs(v) <= 1.2 * (1 + 1e-12)
            assert abs(a) <= 1.05 * A_MAX, f"acceleration {a:.3f} m/s^2 at x = {x:.6f} m, v = {v:.6f} m/s"
            if x >= hi - 1e-12:
                assert v <= 1e-12, f"on the rail end {hi} m moving towards it at {v:.4f} m/s"
            if x <= lo + 1e-12:
                assert v >= -1e-12, f"on the rail end {lo} m moving towards it at {v:.4f} m/s"


def test_pushing_into_a_rail_at_standstill_does_nothing():
    env = gym.make("LadleCrane-v0", terminate_on_delivery=False)
    for start, push in ((2.25, -1.0), (26.25, +1.0)):
        obs0, info0 = env.reset(seed=0, options={"start": start, "target": 14.0})
        for _ in range(20):
            obs, _, terminated, truncated, info = env.step(np.array([push], np.float32))
            assert info["trolley_position"] == start
            assert info["trolley_velocity"] == 0.0 and info["trolley_acceleration"] == 0.0
            assert info["swing_angle"] == pytest.approx(0.0, abs=1e-12)
            assert not (terminated or truncated)
        # and the command away from the rail is obeyed
        info = env.step(np.array([-push], np.float32))[4]
        assert np.sign(info["trolley_velocity"]) == -push and abs(info["trolley_acceleration"]) == A_MAX


# ---- delivery and truncation ---------------------------------------------------------------------------------
def test_scripted_zv_move_is_delivered_and_terminates():
    env = gym.make("LadleCrane-v0")
    _, rewards, infos, terminated, truncated = run_profile(env, ZV)
    assert terminated and not truncated
    assert len(rewards) < 400  # about 27 s: delivered when the payload settles, not at the time limit
    last = infos[-1]
    assert last["delivered"] and last["is_success"] and "physics_failure" not in last
    assert last["reward_delivery"] == DEFAULT_WEIGHTS["delivery_bonus"] > 0
    # the documented tolerances hold on the delivery step
    lp = last["rope_length"]
    assert abs(last["trolley_position"] - last["target"]) <= 0.02
    assert abs(last["trolley_velocity"]) <= 0.02
    assert abs(lp * math.sin(last["swing_angle"])) <= 0.02
    assert abs(lp * last["swing_rate"] * math.cos(last["swing_angle"])) <= 0.02
    assert not any(info["delivered"] for info in infos[:-1])


def test_unshaped_paper_move_is_not_delivered_because_the_payload_keeps_swinging():
    env = gym.make("LadleCrane-v0")
    _, _, infos, terminated, truncated = run_profile(env, PAPER)
    assert truncated and not terminated and len(infos) == 901
    last = infos[-1]
    assert abs(last["trolley_position"] - 26.25) < 1e-5 and last["trolley_velocity"] == pytest.approx(0, abs=1e-6)
    assert not last["delivered"]
    # the residual swing (undamped pendulum) stays above the settling tolerance
    assert max(abs(i["swing_rate"]) for i in infos[-50:]) * last["rope_length"] > 0.02


def test_terminate_on_delivery_false_runs_to_the_time_limit():
    env = gym.make("LadleCrane-v0", terminate_on_delivery=False)
    _, rewards, infos, terminated, truncated = run_profile(env, ZV)
    assert len(rewards) == 900 and truncated and not terminated
    assert infos[-1]["time"] == pytest.approx(90.0, abs=1e-9)
    delivered = [info["delivered"] for info in infos[1:]]
    k = delivered.index(True)
    assert 200 < k < 400 and all(delivered[k:])  # delivered once, stays delivered
    bonuses = [info["reward_delivery"] for info in infos[1:]]
    assert bonuses[k] == DEFAULT_WEIGHTS["delivery_bonus"] and sum(bonuses) == bonuses[k]
    check_reward_sums(rewards, infos)
    assert infos[-1]["reward_final_error"] != 0.0 and all(i["reward_final_error"] == 0.0 for i in infos[1:-1])


def test_time_limit_truncation_without_the_wrapper():
    env = LadleCraneEnv(episode_time_limit=2.0)
    env.reset(seed=0)
    ends = [env.step(np.zeros(1, np.float32))[2:4] for _ in range(20)]
    assert ends[:-1] == [(False, False)] * 19 and ends[-1] == (False, True)


# ---- physics failure -----------------------------------------------------------------------------------------
def test_physics_failure_terminates_with_the_last_good_state():
    # Two Newton iterations cannot meet the 1e-10 tolerance once the nonlinear coupling is excited by a violent
    # bang-bang command: a failure by arguments, not by a patched kernel.
    env = gym.make("LadleCrane-v0", newton_max_iter=2, newton_tol=1e-10)
    obs, info = env.reset(seed=0)
    actions = [0.0] * 3 + [0.3] + [1.0, -1.0, 1.0, -1.0, 1.0, 1.0, 1.0, -1.0, -1.0, -1.0] * 20
    failed = False
    good_steps = 0
    for a in actions:
        before = env.unwrapped.physical_state()
        prev_obs, prev_info = obs, info
        obs, reward, terminated, truncated, info = env.step(np.array([a], np.float32))
        if "physics_failure" in info:
            failed = True
            break
        assert not terminated
        good_steps += 1
    assert failed, "no physics failure provoked"
    assert good_steps > 10 and prev_info["time"] > 1.0 and abs(prev_info["trolley_velocity"]) > 0  # failed mid-move
    assert terminated and not truncated
    assert isinstance(info["physics_failure"], str) and info["physics_failure"] == "newton_not_converged"
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    for key, value in info.items():
        if isinstance(value, float):
            assert math.isfinite(value), key
    # the state is the last good one: the one before the failed step
    after = env.unwrapped.physical_state()
    for key in before:
        assert np.array_equal(np.asarray(before[key]), np.asarray(after[key])), key
    assert np.array_equal(obs, prev_obs)
    for key in ("time", "trolley_position", "trolley_velocity", "swing_angle", "swing_rate", "midspan_deflection",
                "midspan_velocity", "cabin_acceleration", "payload_position"):
        assert info[key] == prev_info[key], key
    assert info["reward_failure"] == -DEFAULT_WEIGHTS["failure_penalty"]
    assert reward == pytest.approx(sum(info[t] for t in TERM_KEYS), rel=1e-12)
    # a new episode runs again
    obs, info = env.reset(seed=0)
    assert "physics_failure" not in info and np.all(np.isfinite(obs))


# ---- info ----------------------------------------------------------------------------------------------------
def check_obs_matches_info(obs, info, lb=28.5, v_max=1.2):
    expected = [(info["target"] - info["trolley_position"]) / 10.0, (info["trolley_position"] - lb / 2) / (lb / 2),
                info["trolley_velocity"] / v_max, info["swing_angle"] / 0.1, info["swing_rate"] / 0.1,
                info["midspan_deflection"] / 0.05, info["midspan_velocity"] / 0.05, info["cabin_acceleration"],
                info["rope_length"] / 10.0]
    assert obs.dtype == np.float32
    np.testing.assert_allclose(obs, np.float32(expected), rtol=1e-6, atol=1e-6)


def test_info_at_reset_carries_the_static_equilibrium_in_si_units():
    env = gym.make("LadleCrane-v0")
    obs, info = env.reset(seed=0)
    for key in REQUIRED_INFO:
        assert isinstance(info[key], float) and math.isfinite(info[key]), key
    assert info["time"] == 0.0 and info["trolley_position"] == 2.25 and info["trolley_velocity"] == 0.0
    assert info["swing_angle"] == 0.0
    # beam deflected statically under the loads at the start position (m, down), cabin at rest
    assert info["midspan_deflection"] == pytest.approx(CraneParams().static_midspan_deflection(2.25), rel=1e-12)
    assert 0.005 < info["midspan_deflection"] < 0.05
    assert abs(info["cabin_acceleration"]) < 1e-9
    assert info["payload_position"] == 2.25
    check_obs_matches_info(obs, info)


def test_info_follows_simulate_for_the_paper_trapezoid():
    """The env commanded with the paper's trapezoid integrates the same piecewise-constant acceleration as
    simulate() at dt = physics_dt: the histories agree at the control instants."""
    env = gym.make("LadleCrane-v0", terminate_on_delivery=False)
    obs, info = env.reset(seed=0)
    infos = [info]
    for k in range(300):
        obs, _, _, _, info = env.step(profile_action(PAPER, k))
        infos.append(info)
        check_obs_matches_info(obs, info)
        for key in REQUIRED_INFO:
            assert isinstance(info[key], float) and math.isfinite(info[key]), (k, key)
    r = simulate(CraneParams(), PAPER, t_end=30.0, dt=0.02)
    idx = 5 * np.arange(301)
    hist = {key: np.array([i[key] for i in infos]) for key in infos[0] if isinstance(infos[0][key], float)}
    np.testing.assert_allclose(hist["time"], r.t[idx], atol=1e-9)
    np.testing.assert_allclose(hist["trolley_position"], r.trolley_position[idx], atol=1e-6)
    np.testing.assert_allclose(hist["trolley_velocity"], r.trolley_velocity[idx], atol=1e-6)
    np.testing.assert_allclose(hist["swing_angle"], r.swing_angle[idx], atol=1e-6)
    np.testing.assert_allclose(hist["swing_rate"], r.swing_rate[idx], atol=1e-6)
    np.testing.assert_allclose(hist["midspan_deflection"], r.midspan_deflection[idx], atol=1e-6)
    np.testing.assert_allclose(hist["midspan_velocity"], r.midspan_velocity[idx], atol=1e-6)
    np.testing.assert_allclose(hist["cabin_acceleration"], r.cabin_acceleration[idx], atol=1e-6)
    lp = CraneParams().rope_length
    np.testing.assert_allclose(hist["payload_position"],
                               r.trolley_position[idx] + lp * np.sin(r.swing_angle[idx]), atol=1e-6)
    # the comparison is not vacuous: the move swings the payload by degrees and flexes the beam by centimetres
    assert np.abs(hist["swing_angle"]).max() > 0.04
    assert np.ptp(hist["midspan_deflection"]) > 0.02
    assert np.abs(hist["cabin_acceleration"]).max() > 1e-3


# ---- stepping after the end --------------------------------------------------------------------------------------
def _step_raises_episode_ended(env):
    with pytest.raises(RuntimeError, match=r"the episode has ended .*call reset\(\)"):
        env.step(np.zeros(1, np.float32))


def test_stepping_after_terminated_or_truncated_raises_until_reset():
    # delivered (terminated)
    env = LadleCraneEnv()
    _, _, infos, terminated, _ = run_profile(env, ZV)
    assert terminated and infos[-1]["delivered"]
    _step_raises_episode_ended(env)
    _step_raises_episode_ended(env)  # and stays so
    env.reset(seed=0)
    assert env.step(np.zeros(1, np.float32))[4]["time"] == pytest.approx(0.1)  # a reset starts a new episode
    # the env's own time limit (truncated)
    short = LadleCraneEnv(episode_time_limit=0.3)
    short.reset(seed=0)
    ends = [short.step(np.ones(1, np.float32))[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]
    _step_raises_episode_ended(short)
    # a physics failure (terminated)
    failing = LadleCraneEnv(newton_max_iter=3)
    failing.reset(seed=0, options={"rope_length": 0.1, "initial_swing_angle": 1.2})
    *_, terminated, _, info = failing.step(np.ones(1, np.float32))
    assert terminated and info["physics_failure"] == "newton_not_converged"
    _step_raises_episode_ended(failing)


def test_a_time_limit_wrapper_truncation_is_the_wrappers_the_env_has_not_ended():
    env = gym.make("LadleCrane-v0", max_episode_steps=3)
    env.reset(seed=0)
    ends = [env.step(np.ones(1, np.float32))[2:4] for _ in range(3)]
    assert ends[-1] == (False, True)
    info = env.unwrapped.step(np.ones(1, np.float32))[4]  # the env itself goes on
    assert info["time"] == pytest.approx(0.4)


def test_without_delivery_termination_the_episode_runs_on_after_delivery():
    env = LadleCraneEnv(terminate_on_delivery=False)
    _, rewards, infos, terminated, truncated = run_profile(env, ZV)
    assert truncated and not terminated and len(rewards) == 900
    _step_raises_episode_ended(env)


# ---- the observation, declared once --------------------------------------------------------------------------------
def _docstring_table(doc: str, heading: str) -> list[tuple[str, ...]]:
    section = doc.split(heading, 1)[1].split("##", 1)[0]
    rows = [tuple(c.strip() for c in line.strip().strip("|").split("|"))
            for line in section.splitlines() if line.strip().startswith("|")]
    return [r for r in rows[1:] if not set("".join(r)) <= {"-"}]  # without the header and separator


def test_env_docstring_observation_table_is_the_spec():
    from crane_env.envs.spec import observation_table

    table = _docstring_table(LadleCraneEnv.__doc__, "## Observation Space")
    assert table == observation_table()
    assert [row[1] for row in table[:LadleCraneEnv().observation_space.shape[0]]] == list(spec.DEFAULT_OBSERVED)


def test_env_docstring_arguments_table_names_every_argument():
    """Every argument of EnvConfig is in the docstring's Arguments table (first column, comma-separated names)."""
    import dataclasses

    from crane_env.envs.config import EnvConfig

    rows = _docstring_table(LadleCraneEnv.__doc__, "## Arguments")
    named = {name.strip() for row in rows for name in row[0].split(",") if name.strip()}
    weights = set(EnvConfig().reward_weights)
    missing = [f.name for f in dataclasses.fields(EnvConfig) if f.init and f.name not in named | weights]
    assert missing == []
    assert {"progress_weight ... failure_penalty", "render_mode"} <= named


def test_observation_is_bit_identical_to_the_formulas_of_the_shipped_policies():
    """The spec-driven encoding gives the very float32 numbers of the earlier hand-written one (the shipped
    policies were trained on those): (target - x) / 10, (x - l_b/2) / (l_b/2), v / v_max, theta / 0.1, ..."""
    env = LadleCraneEnv(**RANDOMIZED_KWARGS, max_speed=1.1)
    lb = env.params.beam_length
    obs, info = env.reset(seed=4)
    rng = np.random.default_rng(4)
    for _ in range(200):
        x = info["trolley_position"]
        old = np.array([(info["target"] - x) / 10.0, (x - 0.5 * lb) / (0.5 * lb), info["trolley_velocity"] / 1.1,
                        info["swing_angle"] / 0.1, info["swing_rate"] / 0.1, info["midspan_deflection"] / 0.05,
                        info["midspan_velocity"] / 0.05, info["cabin_acceleration"] / 1.0,
                        info["rope_length"] / 10.0])
        np.testing.assert_array_equal(obs, np.clip(old.astype(np.float32), -100.0, 100.0))
        obs, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, size=1))
        if terminated or truncated:
            obs, info = env.reset()


# ---- layouts and resets ----------------------------------------------------------------------------------------
def test_layout_declares_indices_sizes_and_names_once():
    from crane_env.physics.layout import Layout

    lay = Layout("a", ("b", 3), "c", arrays=("y", "dy"))
    assert lay.names == ("a", "b", "c") and lay.sizes == (1, 3, 1) and lay.size == 5
    assert (lay.index("a"), lay.index("b"), lay.index("c")) == (0, 1, 4)
    assert lay.slice("b") == slice(1, 4)
    assert lay.array_offset("y", 7) == 5 and lay.array_offset("dy", 7) == 12 and lay.row_size(7) == 19
    with pytest.raises(KeyError, match="no field 'z'"):
        lay.index("z")
    with pytest.raises(ValueError, match="duplicate"):
        Layout("a", "a")
    with pytest.raises(ValueError, match="size must be an integer >= 1"):
        Layout(("a", 0))


def test_kernel_outputs_are_the_info_and_the_state_row_is_physical_state():
    from crane_env.envs.kernel import OUT, STATE, state_size

    env = LadleCraneEnv()
    _, info = env.reset(seed=0)
    _, reward, _, _, info = env.step(np.ones(1, np.float32))
    out = env._batch.out[0]
    for name in OUT.names:
        want = reward if name == "reward" else info[name]
        assert out[OUT.index(name)] == want, name
    n = env.params.n_modes
    assert env._batch.state.shape == (1, state_size(n)) == (1, STATE.size + 3 * (n + 2))
    st = env.physical_state()
    row = env._batch.state[0]
    m = n + 2
    np.testing.assert_array_equal(st["modal_coordinates"], row[STATE.array_offset("y", m):][:n])
    np.testing.assert_array_equal(st["modal_accelerations"], row[STATE.array_offset("ddy", m):][:n])
    assert st["swing_angle"] == info["swing_angle"] and st["trolley_position"] == info["trolley_position"]


def test_draw_episode_draws_in_the_fixed_order_and_only_what_is_randomised():
    from crane_env.envs.config import EnvConfig
    from crane_env.envs.resets import draw_episode

    config = EnvConfig(target_range=(8.0, 20.0), initial_swing_range=(-0.05, 0.05))
    rng = np.random.default_rng(9)
    ep = draw_episode(config, rng)
    ref = np.random.default_rng(9)
    assert (ep.target, ep.initial_swing_angle) == (ref.uniform(8.0, 20.0), ref.uniform(-0.05, 0.05))
    assert ep.params is config.params and ep.start == 2.25  # rope and mass are not randomised: nothing drawn
    assert rng.uniform() == ref.uniform()  # exactly two numbers were drawn
    fixed = draw_episode(config, np.random.default_rng(9), {"target": 10.0, "rope_length": 4.0})
    assert fixed.target == 10.0 and fixed.params == CraneParams(rope_length=4.0)
    with pytest.raises(ValueError, match=r"LadleCraneEnv.reset: unknown options \['mass'\]"):
        draw_episode(config, rng, {"mass": 1.0})


def test_env_config_is_the_single_declaration_of_the_arguments():
    from crane_env.envs.config import EnvConfig

    env = LadleCraneEnv(max_speed=0.9, control_dt=0.2)
    assert env.config == EnvConfig(max_speed=0.9, control_dt=0.2)
    assert (env.max_speed, env.n_substeps, env.max_episode_steps) == (0.9, 10, 450)
    assert env.reward_weights == DEFAULT_WEIGHTS
    with pytest.raises(TypeError, match="unexpected keyword argument 'max_sped'"):
        LadleCraneEnv(max_sped=0.9)


def test_substep_trace_equals_the_env_stepped_at_its_physics_step():
    """record_substeps keeps every substep's outputs: the same numbers as an env whose control period is its
    physics step (with the same held command), which records each step's info."""
    from crane_env.envs.kernel import TRACE_NAMES

    coarse = LadleCraneEnv(record_substeps=True, physics_dt=0.002, initial_swing_angle=0.02)
    fine = LadleCraneEnv(control_dt=0.002, physics_dt=0.002, initial_swing_angle=0.02)
    coarse.reset(seed=0)
    fine.reset(seed=0)
    with pytest.raises(RuntimeError, match="record_substeps"):
        fine.substep_trace()
    for k in range(12):
        action = np.array([np.sin(0.5 * k)], np.float32)
        coarse.step(action)
        trace = coarse.substep_trace()
        assert set(trace) == set(TRACE_NAMES) and all(v.shape == (50,) for v in trace.values())
        for j in range(50):
            info = fine.step(action)[4]
            for name in TRACE_NAMES:
                assert trace[name][j] == info[name], (k, j, name)


def test_fast_trig_is_a_flag_and_changes_the_numbers_only_at_round_off():
    with pytest.raises(ValueError, match="fast_trig"):
        LadleCraneEnv(fast_trig="yes")
    fast, libm = LadleCraneEnv(initial_swing_angle=0.05), LadleCraneEnv(initial_swing_angle=0.05, fast_trig=False)
    assert fast.config.fast_trig and not libm.config.fast_trig
    fast.reset(seed=1)
    libm.reset(seed=1)
    for k in range(100):
        action = np.array([np.sin(0.3 * k)], np.float32)
        a, b = fast.step(action)[4], libm.step(action)[4]
    assert a["swing_angle"] != b["swing_angle"] or a["midspan_deflection"] != b["midspan_deflection"]
    assert a["swing_angle"] == pytest.approx(b["swing_angle"], rel=1e-10, abs=1e-15)
    assert a["midspan_deflection"] == pytest.approx(b["midspan_deflection"], rel=1e-10)
