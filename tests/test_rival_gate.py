"""The done-band gate of RivalResidual (``gate="band"``; ``"after_plan"`` is closed during the move as well): the
correction is multiplied by zero while the rival's estimate says the payload is in the done band and the rival is
past its plan, and applied in full outside it; the wrapper (training) and the predictor (load_policy, SB3's and
the plain predict(obs) loop) apply the same.  Also VecEpisodeMix, the training episodes weighted toward the
rival's weak families."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import DummyVecEnv

import crane_env  # noqa: F401  (registers the env ids)
from agents.learning.rival_residual import RivalResidual, RivalResidualPredictor
from agents.learning.sb3_vec_env import make_batched_vec_env
from agents.learning.vec_wrappers import VecEpisodeMix

# Short moves without hoisting or knocks: the rival has the payload in the band well within 40 s.
CALM = {"episode_time_limit": 40.0, "terminate_on_delivery": False, "start_range": (10.0, 11.0),
        "target_range": (13.0, 14.0), "hoist_probability": 0.0, "knock_rate": 0.0}
SCALE, PENALTY, N = 0.3, 2.0, 2
PUSH = ((1.0, 3.0), (25.0, np.inf))  # [s] when the test 'network' pushes with u_rl = 1 (0 otherwise)


def _network(inputs, deterministic=True):
    """u_rl = 1 while the time input (the one before the gate) is in a PUSH window (the move's start, when the
    gate is open, and after the rival has had time to bring the payload into the band), else 0."""
    t = np.asarray(inputs, dtype=np.float64)[:, -2] * CALM["episode_time_limit"]
    return np.any([(t >= a) & (t < b) for a, b in PUSH], axis=0).astype(np.float32)


def test_the_gate_adds_one_input_and_rejects_unknown_gates():
    venv = make_batched_vec_env(1, seed=0, env_id="LadleCraneField-v0", env_kwargs=CALM)
    plain = RivalResidual(venv)
    gated = RivalResidual(venv, gate="band")
    assert gated.observation_space.shape[0] == plain.observation_space.shape[0] + 1
    with pytest.raises(ValueError, match="gate"):
        RivalResidual(venv, gate="always")
    with pytest.raises(ValueError, match="gate_width"):
        RivalResidual(venv, gate="band", gate_width=0.0)


def test_the_gate_is_a_smooth_factor_of_the_band_measure_and_open_before_the_plan_ends():
    venv = make_batched_vec_env(1, seed=0, env_id="LadleCraneField-v0", env_kwargs=CALM)
    ri = RivalResidual(venv, gate="band", gate_tolerance=0.02, gate_width=1.0).rival_inputs
    zero = np.zeros(5)
    distance = np.array([0.0, 0.019, 0.03, 0.04, 0.5])
    est = {"distance": distance, "v": zero, "swing_angle": zero, "swing_rate": zero,
           "pendulum_length": np.full(5, 6.0)}
    state = ri.new_state(5)  # no plan (v_cruise 0): past it
    g = ri._gate(est, state)
    assert g[0] == 0.0 and g[1] == 0.0          # in the band
    assert 0.0 < g[2] < 1.0                     # between the tolerance and (1 + width) times it
    assert g[3] == 1.0 and g[4] == 1.0          # outside
    # the payload's swing counts: a still trolley at the target under a 1 cm/s swing rate (l theta') is out
    swinging = dict(est, distance=np.zeros(5), swing_rate=np.full(5, 0.05 / 6.0))
    assert np.all(ri._gate(swinging, state) == 1.0)
    # before the plan's end the gate is open whatever the estimate ("band") or closed ("after_plan")
    ri.past_plan = lambda s: np.zeros(s.shape[0], dtype=bool)
    assert np.all(ri._gate(est, state) == 1.0)
    after = RivalResidual(venv, gate="after_plan", gate_tolerance=0.02, gate_width=1.0).rival_inputs
    np.testing.assert_array_equal(after._gate(est, state), g)  # the same band measure once past the plan
    after.past_plan = lambda s: np.zeros(s.shape[0], dtype=bool)
    assert np.all(after._gate(est, state) == 0.0)
    # "after_knock": closed until the estimator has seen a knock, then the after-plan gate
    knock = RivalResidual(venv, gate="after_knock", gate_tolerance=0.02, gate_width=1.0).rival_inputs
    knocked = np.array([0.0, 1.0, 0.0, 2.0, 1.0])
    np.testing.assert_array_equal(knock._gate(dict(est, knocks=knocked), state), np.where(knocked > 0, g, 0.0))
    assert np.all(knock._gate(dict(est, knocks=np.zeros(5)), state) == 0.0)
    knock.past_plan = lambda s: np.zeros(s.shape[0], dtype=bool)
    assert np.all(knock._gate(dict(est, knocks=knocked), state) == 0.0)


def test_the_after_settle_gate_opens_only_after_the_estimate_has_held_in_the_band():
    venv = make_batched_vec_env(1, seed=0, env_id="LadleCraneField-v0", env_kwargs=CALM)
    ri = RivalResidual(venv, gate="after_settle", gate_tolerance=0.02, gate_width=1.0, settle_time=0.3).rival_inputs
    assert ri.settle_steps == 3
    zero = np.zeros(2)
    inside = {"distance": zero, "v": zero, "swing_angle": zero, "swing_rate": zero, "pendulum_length": np.full(2, 6.0)}
    out = dict(inside, distance=np.full(2, 0.5))
    state = ri.new_state(2)  # the default rival without a plan: past it
    for _ in range(2):  # two steps in the band: not yet settled
        ri._count_settled(inside, state)
    assert not ri.settled(state).any() and np.all(ri._gate(out, state) == 0.0)
    ri._count_settled(out, state)  # leaving the band before settle_time starts the count again
    ri._count_settled(inside, state)
    ri._count_settled(inside, state)
    assert not ri.settled(state).any()
    ri._count_settled(inside, state)
    assert ri.settled(state).all()
    np.testing.assert_array_equal(ri._gate(inside, state), 0.0)  # in the band: closed
    ri._count_settled(out, state)  # settled stays settled: a disturbance opens the gate
    assert ri.settled(state).all() and np.all(ri._gate(out, state) == 1.0)
    ri.past_plan = lambda s: np.zeros(s.shape[0], dtype=bool)  # before the plan's end nothing counts
    fresh = ri.new_state(2)
    for _ in range(5):
        ri._count_settled(inside, fresh)
    assert not ri.settled(fresh).any() and np.all(ri._gate(out, fresh) == 0.0)
    with pytest.raises(ValueError, match="settle_time"):
        RivalResidual(venv, gate="after_settle", settle_time=-1.0)


def test_the_after_settle_gate_opens_after_a_knock_the_knock_test_misses():
    """A 1500 N s knock on a parked 10 t payload: the estimator's knock test does not fire (the after_knock gate
    stays shut), the after_settle gate opens within a second of it and closes again once the rival has the payload
    back in the band."""
    import gymnasium as gym

    from agents.learning.rival_residual import RivalInputs

    env = gym.make("LadleCraneField-v0", terminate_on_delivery=False, episode_time_limit=20.0).unwrapped
    gates = {g: RivalInputs(env, features=("rival",), gate=g) for g in ("after_settle", "after_knock")}
    obs, _ = env.reset(seed=1, options={"start": 12.0, "target": 12.0, "knocks": [[5.0, 1500.0]], "payload_mass": 1e4,
                                        "initial_swing_angle": 0.0, "initial_swing_rate": 0.0})
    states = {g: np.zeros((1, ri.state_size)) for g, ri in gates.items()}
    opened = {g: [] for g in gates}
    for k in range(200):
        for g, ri in gates.items():
            u, inputs, states[g] = ri.inputs(obs[None], states[g], np.array([k == 0]))
            opened[g].append(float(inputs[0, -1]))
            a = np.array([u[0]], dtype=np.float32)  # no correction: the rival's command (the same for both)
            states[g] = ri.commit(states[g], a[None])
        obs, *_ = env.step(a)
    t = 0.1 * np.arange(200)
    settle = np.array(opened["after_settle"])
    assert max(opened["after_knock"]) == 0.0
    assert np.all(settle[t < 5.0] == 0.0) and settle[(t >= 5.0) & (t < 6.5)].max() == 1.0
    assert np.all(settle[t >= 17.0] < 0.5)


def test_the_gate_zeroes_the_correction_in_the_band_and_not_outside():
    venv = RivalResidual(make_batched_vec_env(N, seed=3, env_id="LadleCraneField-v0", env_kwargs=CALM),
                         residual_scale=SCALE, residual_penalty=PENALTY, gate="band")
    x = venv.reset()
    h = venv.rival_inputs.n_inputs - 4  # the last columns: history (2), time, gate
    pushed_closed, pushed_open = 0, 0
    for _ in range(int(CALM["episode_time_limit"] / 0.1) - 1):
        u_rl = _network(x)
        g = x[:, -1].astype(np.float64)
        x, _, dones, infos = venv.step(u_rl.reshape(N, 1))
        assert not dones.any()
        sent = x[:, h]  # the command sent this step (the history's newest entry)
        u_rival = np.array([i["rival_action"] for i in infos])
        np.testing.assert_array_equal(sent, np.clip(u_rival + SCALE * g * u_rl, -1.0, 1.0).astype(np.float32))
        for i, info in enumerate(infos):
            assert info["residual_gate"] == pytest.approx(g[i])
            assert info["reward_residual"] == pytest.approx(-PENALTY * (g[i] * u_rl[i]) ** 2 * 0.1)
            if u_rl[i] > 0 and g[i] == 0.0:  # in the band: the rival's own command, untouched, and no price
                pushed_closed += 1
                assert sent[i] == np.float32(u_rival[i]) and info["reward_residual"] == 0.0
            if u_rl[i] > 0 and g[i] == 1.0 and abs(u_rival[i]) < 0.7:  # outside: the whole correction
                pushed_open += 1
                assert sent[i] == pytest.approx(u_rival[i] + SCALE, abs=1e-6)
    assert pushed_closed > 50 and pushed_open > 10
    venv.close()


def test_predictor_and_wrapper_apply_the_same_gate_in_sb3_and_plain_loops():
    venv = RivalResidual(make_batched_vec_env(N, seed=5, env_id="LadleCraneField-v0", env_kwargs=CALM),
                         residual_scale=SCALE, gate="band")
    env_ref = gym.make_vec("LadleCraneField-v0", num_envs=N, vectorization_mode="vector_entry_point",
                           autoreset_mode=AutoresetMode.SAME_STEP, **CALM)
    kwargs = {"residual_scale": SCALE, "gate": "band", "residual_penalty": PENALTY}
    sb3_way = RivalResidualPredictor.for_wrapper(_network, env_ref, kwargs)
    plain = RivalResidualPredictor.for_wrapper(_network, env_ref, kwargs)
    x = venv.reset()
    obs, _ = env_ref.reset(seed=5)
    state, starts = None, np.ones(N, dtype=bool)
    pushed_in_band, pushed_outside = 0, 0
    for _ in range(int(CALM["episode_time_limit"] / 0.1) - 1):
        u_rl = _network(x)
        pushed_in_band += int(np.sum((u_rl > 0) & (x[:, -1] == 0.0)))
        pushed_outside += int(np.sum((u_rl > 0) & (x[:, -1] > 0.0)))
        x, _, _, infos = venv.step(u_rl.reshape(N, 1))
        sent = x[:, -4]
        a, state = sb3_way.predict(obs, state=state, episode_start=starts)
        a_plain, _ = plain.predict(obs)
        starts = np.zeros(N, dtype=bool)
        np.testing.assert_array_equal(a[:, 0], sent)
        np.testing.assert_array_equal(a_plain, a)
        obs, *_ = env_ref.step(a)
    assert pushed_in_band > 0 and pushed_outside > 0  # both sides of the gate were exercised
    venv.close()
    env_ref.close()


def test_episode_mix_pushes_episodes_to_the_ends_of_the_env_ranges_and_checks_its_arguments():
    base = make_batched_vec_env(4, seed=21, env_id="LadleCraneField-v0", env_kwargs=CALM, adapter_resets=True)
    mix = VecEpisodeMix(base, p={"hoist": 1.0})
    obs = mix.reset()
    rope = obs[:, 5] * 10.0  # rope_length, observed / 10 m
    target = rope + obs[:, 7] * 10.0  # the rope's target error, observed / 10 m
    lo, hi = base.venv.config.rope_length_range
    assert np.all(np.isclose(rope, lo, atol=0.05) | np.isclose(rope, hi, atol=0.05))
    np.testing.assert_allclose(np.abs(target - rope), hi - lo, atol=0.1)  # from one end to the other
    assert mix.counts["hoist"] == 4
    knock = VecEpisodeMix(make_batched_vec_env(1, env_id="LadleCraneField-v0", adapter_resets=True),
                          p={"knock_parked": 1.0}, knock_time=(40.0, 50.0), knock_impulse=(900.0, 1000.0))
    options = [{}]
    knock._episode_options(np.array([0]), [7], options)
    (t, j), = options[0]["knocks"]
    assert 40.0 <= t <= 50.0 and 900.0 <= abs(j) <= 1000.0
    rest = VecEpisodeMix(make_batched_vec_env(3, seed=5, env_id="LadleCraneField-v0", adapter_resets=True),
                         p={"knock_rest": 1.0}, knock_time=(2.0, 6.0))
    obs = rest.reset()
    np.testing.assert_allclose(obs[:, 0] * 10.0, 0.0, atol=0.02)  # target error: no move (sensor noise 2 mm)
    c = rest.config
    x = [rest._rest_position(np.random.default_rng(i)) for i in range(50)]
    assert max(c.start_range[0], c.target_range[0]) <= min(x) and max(x) <= min(c.start_range[1], c.target_range[1])
    options = [{}]
    rest._episode_options(np.array([0]), [3], options)
    (t, j), = options[0]["knocks"]
    assert options[0]["start"] == options[0]["target"] and 2.0 <= t <= 6.0
    assert rest.knock_impulse[0] <= abs(j) <= rest.knock_impulse[1] and rest.counts["knock_rest"] == 4
    drive = VecEpisodeMix(make_batched_vec_env(1, env_id="LadleCraneField-v0", adapter_resets=True),
                          p={"drive": 1.0})
    options = [{"drive_delay": 0.05}]  # an option already set is kept
    drive._episode_options(np.array([0]), [None], options)
    assert options[0]["drive_delay"] == 0.05
    assert options[0]["drive_time_constant"] == drive.config.drive_time_constant_range[1]
    with pytest.raises(ValueError, match="unknown families"):
        VecEpisodeMix(base, p={"camera": 0.5})
    with pytest.raises(ValueError, match="sum"):
        VecEpisodeMix(base, p={"hoist": 0.6, "drive": 0.6})
    with pytest.raises(ValueError, match="batched"):
        VecEpisodeMix(DummyVecEnv([lambda: gym.make("LadleCraneField-v0")]), p={"hoist": 0.5})
