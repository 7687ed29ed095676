"""Residual policies on a feed-forward move (agents.learning.residual_policy): the composition, in training and at evaluation."""

import gymnasium as gym
import numpy as np
import pytest

import crane_env  # noqa: F401  (registers the env ids)
from agents.control.controllers import FastShapedController
from agents.learning.residual_policy import (N_INPUTS, FeedforwardResidual, ResidualPredictor, compose, make_feedforward,
                             residual_inputs)


def _run(env, act, steps):
    obs, info = env.reset(seed=3)
    rows = [info["trolley_position"]]
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(act(obs))
        rows.append(info["trolley_position"])
        assert not (terminated or truncated)
    return np.array(rows), info


def test_zero_residual_reproduces_the_feedforward_controller_exactly():
    kw = dict(terminate_on_delivery=False, rope_length_range=(3.0, 12.0), target_range=(8.0, 26.25),
              initial_swing_range=(-0.05, 0.05))
    wrapped = FeedforwardResidual(gym.make("LadleCrane-v0", **kw))
    x_res, info_res = _run(wrapped, lambda o: np.zeros(1, np.float32), 300)
    ctrl = FastShapedController("zv")
    state = [None]

    def act(obs):
        a, state[0] = ctrl.predict(obs, state[0])
        return a

    x_ff, info_ff = _run(gym.make("LadleCrane-v0", **kw), act, 300)
    np.testing.assert_array_equal(x_res, x_ff)
    assert info_res["feedforward_action"] == 0.0 and info_res["residual_action"] == 0.0
    assert abs(info_res["target"] - x_res[-1]) < 0.01  # the plan delivers the (randomised) move


def test_residual_moves_the_action_by_its_scale_and_the_sum_is_clipped():
    np.testing.assert_allclose(compose(np.array([0.2]), np.array([0.5]), 0.5), [0.45])
    np.testing.assert_allclose(compose(np.array([1.0]), np.array([1.0]), 0.5), [1.0])
    np.testing.assert_allclose(compose(np.array([-0.9]), np.array([-3.0]), 0.5), [-1.0])  # u_rl clipped first
    env = FeedforwardResidual(gym.make("LadleCrane-v0"), residual_scale=0.25)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([-1.0], np.float32))
    # step 0 of zv_fast accelerates at a_max; the correction takes a quarter of it off
    assert info["feedforward_action"] == pytest.approx(1.0)
    assert info["trolley_acceleration"] == pytest.approx(0.75 * 0.5)


def test_network_inputs_are_raw_fine_and_plan_features():
    env = FeedforwardResidual(gym.make("LadleCrane-v0"))
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (N_INPUTS,) == obs.shape
    assert env.observation_space.contains(obs)
    assert obs[13] == pytest.approx(1.0)  # the plan's first command: a_max
    assert obs[14] == pytest.approx(0.0) and obs[15] == pytest.approx(0.0)  # on the plan at t = 0
    assert obs[16] == pytest.approx(2.36, abs=0.02)  # the nominal zv_fast plan lasts 23.6 s
    for _ in range(5):
        obs, *_ = env.step(np.array([-1.0], np.float32))  # slower than planned:
    assert obs[14] > 0.0 and obs[15] > 0.0  # behind the plan in position and speed


def test_predictor_keeps_the_plan_in_the_state_and_matches_the_wrapper():
    env = FeedforwardResidual(gym.make("LadleCrane-v0", rope_length_range=(3.0, 12.0)))
    raw = env.env
    pred = ResidualPredictor()
    obs_raw, _ = raw.reset(seed=5)
    feats_w = env._inputs(obs_raw, np.array([True]))
    u_ff, feats_p, state = pred.inputs(obs_raw, None, None)
    np.testing.assert_array_equal(feats_w, feats_p[0])
    assert state.shape == (1, 3) and state[0, 0] == 1.0  # one step into the plan
    # a batch: rows with episode_start restart their plans, the others go on
    u2, _, state2 = residual_inputs(pred.feedforward, np.stack([obs_raw, obs_raw]),
                                    np.vstack([state, state]), np.array([True, False]))
    assert state2[:, 0].tolist() == [1.0, 2.0]


def test_bad_settings_name_the_field():
    with pytest.raises(ValueError, match="feedforward"):
        make_feedforward("bang_bang")
    with pytest.raises(ValueError, match="residual_scale"):
        FeedforwardResidual(gym.make("LadleCrane-v0"), residual_scale=0.0)
    env = FeedforwardResidual(gym.make("LadleCrane-v0"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan]))


def test_residual_penalty_prices_the_correction_and_reaches_the_monitor_return():
    from stable_baselines3.common.monitor import Monitor

    plain = FeedforwardResidual(Monitor(gym.make("LadleCrane-v0", episode_time_limit=0.5)))
    priced = FeedforwardResidual(Monitor(gym.make("LadleCrane-v0", episode_time_limit=0.5)), residual_penalty=4.0)
    plain.reset(seed=1)
    priced.reset(seed=1)
    total = 0.0
    for k in range(5):
        u = np.array([0.5 if k % 2 else -1.5], np.float32)  # -1.5: the price uses the clipped correction
        _, r0, _, t0, i0 = plain.step(u)
        _, r1, _, t1, i1 = priced.step(u)
        expected = -4.0 * min(1.0, abs(float(u[0]))) ** 2 * 0.1
        assert i1["reward_residual"] == pytest.approx(expected)
        assert r1 == pytest.approx(r0 + expected)
        total += expected
    assert t0 and t1
    assert i1["episode"]["r"] == pytest.approx(i0["episode"]["r"] + total, abs=1e-5)
    assert "reward_residual" not in i0
    with pytest.raises(ValueError, match="residual_penalty"):
        FeedforwardResidual(gym.make("LadleCrane-v0"), residual_penalty=-1.0)


def test_episode_starts_sees_a_new_episode_in_the_observation():
    from agents.control.episodes import EpisodeStarts

    env = gym.make("LadleCrane-v0", rope_length_range=(3.0, 12.0), target_range=(8.0, 26.25))
    starts = EpisodeStarts(max_speed=1.2, control_dt=0.1)
    obs, _ = env.reset(seed=0)
    assert starts(obs[None]).tolist() == [True]  # the first call
    for _ in range(60):  # within an episode: never (the trolley at full speed included)
        obs, *_ = env.step(np.ones(1, np.float32))
        assert starts(obs[None]).tolist() == [False]
    new, _ = env.reset(seed=1)
    assert starts(np.stack([new])).tolist() == [True]
    # each sign of a new episode on its own, row by row
    same = np.stack([new, new, new, new])
    starts(same)
    moved = same.copy()
    moved[1, 0] += 0.2 / 10.0  # the target error jumps by 0.2 m (> v_max dt = 0.12 m)
    moved[2, 8] += 0.01 / 10.0  # the rope is 1 cm longer
    moved[3, 1] += 0.5 / (0.5 * 28.5)  # the trolley jumps 0.5 m
    assert starts(moved).tolist() == [False, True, True, True]
    assert starts(moved[:2]).tolist() == [True, True]  # another batch size
    starts.reset()
    assert starts(moved[:2]).tolist() == [True, True]
