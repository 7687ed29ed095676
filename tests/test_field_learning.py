"""Residual learning on a classical rival (agents.learning.rival_residual): with a zero correction RivalResidual
sends exactly the rival's commands on LadleCraneField-v0 (auto-resets included), the rival's state restarts with
each episode, the correction and its price, and the predictor answers SB3's predict and a plain loop alike."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import crane_env  # noqa: F401  (registers the env ids)
from agents.control.field_controllers import TrackingLQGController
from agents.learning.rival_residual import FEATURE_SIZES, FEATURES, RivalResidual, RivalResidualPredictor
from agents.learning.sb3_vec_env import make_batched_vec_env

# Short episodes: every env resets within the comparison (the field env ends on delivery or at its time limit).
SHORT = {"episode_time_limit": 4.0}
N, SEED, STEPS = 3, 7, 100


def _direct_rival_run(steps: int):
    """The rival run on the vector env itself, SB3's way (state passed back, episode_start after each end)."""
    venv = gym.make_vec("LadleCraneField-v0", num_envs=N, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, **SHORT)
    rival = TrackingLQGController(env=venv)
    obs, _ = venv.reset(seed=SEED)
    state, starts = None, np.ones(N, dtype=bool)
    actions, observations, dones = [], [], []
    for _ in range(steps):
        a, state = rival.predict(obs, state=state, episode_start=starts, deterministic=True)
        obs, _, term, trunc, _ = venv.step(a)
        starts = term | trunc
        actions.append(a[:, 0].copy())
        observations.append(obs.copy())
        dones.append(starts.copy())
    venv.close()
    return np.array(actions), np.array(observations), np.array(dones)


def test_zero_residual_reproduces_the_rival_bit_for_bit_across_autoresets():
    a_ref, o_ref, d_ref = _direct_rival_run(STEPS)
    assert d_ref.sum() >= N  # every env ended an episode at least once
    venv = RivalResidual(make_batched_vec_env(N, seed=SEED, env_id="LadleCraneField-v0", env_kwargs=SHORT),
                         residual_scale=1.0)
    x = venv.reset()
    assert x.shape == (N, venv.observation_space.shape[0])
    n_obs = venv.rival_inputs.n_obs
    sent = []
    for k in range(STEPS):
        x, _, dones, infos = venv.step(np.zeros((N, 1), np.float32))
        sent.append([info["rival_action"] for info in infos])
        np.testing.assert_array_equal(x[:, :n_obs], o_ref[k].astype(np.float32))
        np.testing.assert_array_equal(dones, d_ref[k])
        for i in np.flatnonzero(dones):
            assert infos[i]["terminal_observation"].shape == x[i].shape
    np.testing.assert_array_equal(np.array(sent, dtype=np.float32), a_ref)
    venv.close()


def test_the_inputs_hold_the_rival_command_and_the_estimate_and_the_correction_moves_the_action():
    venv = RivalResidual(make_batched_vec_env(2, seed=1, env_id="LadleCraneField-v0"), residual_scale=0.5,
                         residual_penalty=2.0)
    assert venv.observation_space.shape == (9 + sum(FEATURE_SIZES[f] for f in FEATURES),)
    x = venv.reset()
    u_rival = x[:, 9].astype(np.float64)
    assert np.all(np.abs(u_rival) <= 1.0)
    l_est = x[:, 9 + 1 + 5] * 10.0  # the pendulum length estimate: rope 4-8 m plus an offset of 0.5-2.5 m
    assert np.all((l_est > 4.0) & (l_est < 10.6))
    x1, _, _, infos = venv.step(np.array([[1.0], [-3.0]], np.float32))
    assert [i["rival_action"] for i in infos] == pytest.approx(u_rival.tolist())
    assert [i["residual_action"] for i in infos] == [1.0, -3.0]
    assert [i["reward_residual"] for i in infos] == pytest.approx([-2.0 * 0.1, -2.0 * 0.1])  # clipped to 1
    # the history holds the commands sent, clip(u_rival + 0.5 u_rl), newest first; then the time, one step
    np.testing.assert_allclose(x1[:, -3], np.clip(u_rival + 0.5 * np.array([1.0, -1.0]), -1, 1), atol=1e-6)
    np.testing.assert_array_equal(x1[:, -2], [0.0, 0.0])
    np.testing.assert_allclose(x1[:, -1], 0.1 / 120.0, rtol=1e-6)
    x2, *_ = venv.step(np.zeros((2, 1), np.float32))
    np.testing.assert_array_equal(x2[:, -2], x1[:, -3])
    venv.close()


def test_a_rival_state_left_over_from_the_last_episode_is_cleared_at_a_start():
    venv = make_batched_vec_env(1, seed=4, env_id="LadleCraneField-v0")
    wrapped = RivalResidual(venv, features=("rival",))
    ri = wrapped.rival_inputs
    obs = venv.reset()
    fresh = ri.inputs(obs, ri.new_state(1), np.ones(1, bool))
    stale = ri.new_state(1) + 123.0
    again = ri.inputs(obs, stale, np.ones(1, bool))
    np.testing.assert_array_equal(fresh[1], again[1])
    np.testing.assert_array_equal(fresh[2], again[2])
    with pytest.raises(ValueError, match="features"):
        RivalResidual(venv, features=("rival", "memory"))
    with pytest.raises(ValueError, match="package.module:name"):
        RivalResidual(venv, controller="TrackingLQGController")


def test_the_predictor_gives_the_wrapper_actions_in_sb3_and_plain_loops():
    """A fixed 'network' (a linear function of the inputs) run through the wrapper and through the predictor."""
    rng = np.random.default_rng(0)
    venv = RivalResidual(make_batched_vec_env(2, seed=9, env_id="LadleCraneField-v0", env_kwargs=SHORT),
                         residual_scale=0.3)
    weights = rng.normal(scale=0.3, size=venv.observation_space.shape[0])

    def network(inputs, deterministic=True):
        return np.tanh(np.asarray(inputs, dtype=np.float64) @ weights).astype(np.float32)  # as SB3 predicts

    x = venv.reset()
    env_ref = gym.make_vec("LadleCraneField-v0", num_envs=2, vectorization_mode="vector_entry_point",
                           autoreset_mode=AutoresetMode.SAME_STEP, **SHORT)
    sb3_way = RivalResidualPredictor(network, env_ref, residual_scale=0.3)
    plain = RivalResidualPredictor(network, env_ref, residual_scale=0.3)
    obs, _ = env_ref.reset(seed=9)
    state, starts = None, np.ones(2, dtype=bool)
    for _ in range(30):  # within the first episode (4 s)
        u_rl = network(x)
        x, _, _, infos = venv.step(u_rl.reshape(2, 1).astype(np.float32))
        sent = np.clip(np.array([i["rival_action"] for i in infos]) + 0.3 * np.clip(u_rl.astype(np.float64), -1, 1), -1, 1)
        a, state = sb3_way.predict(obs, state=state, episode_start=starts)
        a_plain, _ = plain.predict(obs)
        starts = np.zeros(2, dtype=bool)
        np.testing.assert_array_equal(a[:, 0], sent.astype(np.float32))
        np.testing.assert_array_equal(a_plain, a)
        obs, *_ = env_ref.step(a)
    venv.close()
    env_ref.close()


def test_a_run_trained_under_rival_residual_loads_as_a_predictor_on_raw_observations(tmp_path):
    from agents.learning import experiment
    from agents.learning.policy import load_policy

    params = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "policy_kwargs": "dict(net_arch=[16, 16])"}
    plan = experiment.plan_run(algo="ppo", env="LadleCraneField-v0", hyperparams="agents/hyperparams/ppo_field.yml",
                               vec="batched", timesteps=128, n_envs=2, seed=3, run_dir=tmp_path / "run",
                               params=params, env_kwargs={"episode_time_limit": 4.0}, eval_freq=0,
                               checkpoint_freq=0, progress=False, verbose=0)
    assert experiment.train(plan) == 0
    policy = load_policy(tmp_path / "run")
    assert policy.rival is not None and policy.rival_kwargs["residual_scale"] == 0.3
    # The policy on the field env, SB3's way and the plain way: the same actions; and the composition by hand.
    venv = gym.make_vec("LadleCraneField-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, episode_time_limit=4.0)
    policy.bind(venv)
    obs, _ = venv.reset(seed=21)
    plain = load_policy(tmp_path / "run").bind(venv)
    model, stats = policy.model, policy.normalizer
    ri = policy.rival.rival_inputs
    state, starts = None, np.ones(2, dtype=bool)
    hand_state = ri.new_state(2)
    for _ in range(10):
        a, state = policy.predict(obs, state=state, episode_start=starts)
        a_plain, _ = plain.predict(obs)
        u_rival, x, hand_state = ri.inputs(obs, hand_state, starts)
        u_rl, _ = model.predict(stats(x), deterministic=True)
        by_hand = np.clip(u_rival + 0.3 * np.clip(u_rl[:, 0].astype(np.float64), -1, 1), -1, 1).astype(np.float32)
        hand_state = ri.commit(hand_state, by_hand)
        starts = np.zeros(2, dtype=bool)
        np.testing.assert_array_equal(a[:, 0], by_hand)
        np.testing.assert_array_equal(a_plain, a)
        obs, *_ = venv.step(a)
    venv.close()


def test_the_field_recipes_plan_and_sac_trains_on_the_rival_residual(tmp_path):
    from agents.learning import experiment
    from agents.learning.hyperparams import import_object, wrapper_specs
    from agents.learning.policy import load_policy

    for algo in ("ppo", "sac"):
        plan = experiment.plan_run(algo=algo, env="LadleCraneField-v0", vec="batched", timesteps=64,
                                   hyperparams=f"agents/hyperparams/{algo}_field.yml", run_dir=tmp_path / f"p_{algo}")
        assert plan.n_envs == 16
        chain, resets = experiment.batched_wrappers(plan.env_wrappers, plan.vec_env_wrappers)
        assert [p.rsplit(".", 1)[1] for p, _ in chain] == ["RivalResidual", "SettleReward"] and not resets
        for path, _ in wrapper_specs(plan.hyperparams["vec_env_wrapper"], "vec_env_wrapper"):
            assert isinstance(import_object(path), type)
    params = {"learning_starts": 32, "batch_size": 32, "buffer_size": 1000, "policy_kwargs": "dict(net_arch=[16, 16])"}
    plan = experiment.plan_run(algo="sac", env="LadleCraneField-v0", hyperparams="agents/hyperparams/sac_field.yml",
                               vec="batched", timesteps=96, n_envs=2, seed=1, run_dir=tmp_path / "sac", params=params,
                               env_kwargs={"episode_time_limit": 3.0}, eval_freq=0, checkpoint_freq=0,
                               progress=False, verbose=0)
    assert experiment.train(plan) == 0
    policy = load_policy(tmp_path / "sac")
    assert policy.algo == "sac" and policy.rival is not None
    obs, _ = gym.make("LadleCraneField-v0").reset(seed=0)
    action, state = policy.predict(obs)  # a plain call on one raw field observation
    assert action.shape == (1,) and abs(float(action[0])) <= 1.0 and state.shape[0] == 1


def test_done_time_reward_charges_every_second_the_move_is_not_done():
    """DoneTimeReward on LadleCraneField-v0: away from the target every 0.1 s step costs exactly 0.1 (the env's
    own reward replaced); parked at the target with the payload still and no hoisting, nothing; the episode
    return is the sum of what it paid."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.learning.vec_wrappers import DoneTimeReward

    def make(options):
        def thunk():
            env = Monitor(gym.make("LadleCraneField-v0", knock_rate=0.0, hoist_probability=0.0,
                                   initial_swing_range=None, initial_swing_rate_range=None,
                                   episode_time_limit=2.0, terminate_on_delivery=False))
            env.reset = (lambda reset: (lambda **kw: reset(**{**kw, "options": options})))(env.reset)
            return env
        return thunk

    moving = DoneTimeReward(DummyVecEnv([make({"start": 5.0, "target": 20.0})]))
    moving.seed(0)
    moving.reset()
    paid = []
    for _ in range(20):
        _, r, d, infos = moving.step(np.zeros((1, 1), np.float32))
        paid.append(float(r[0]))
    assert np.allclose(paid, -0.1, atol=1e-6) and d[0]
    assert infos[0]["episode"]["r"] == pytest.approx(-2.0, abs=1e-5)
    parked = DoneTimeReward(DummyVecEnv([make({"start": 13.0, "target": 13.0, "initial_swing_angle": 0.0,
                                              "initial_swing_rate": 0.0})]))
    parked.seed(0)
    parked.reset()
    _, r, _, infos = parked.step(np.zeros((1, 1), np.float32))
    assert r[0] == 0.0 and infos[0]["reward_done"] == 0.0
