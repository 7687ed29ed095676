"""The field rivals of agents/control/field_controllers.py beyond tests/test_estimation.py: the knock test that
stays on when the env's knock_rate is 0 (knocks from the reset options), the regulation LQR after the plan, and
the robust-shaper variants (TrackingLQGController(shaper="zvd" | "ei")) as the benchmark builds them."""

import gymnasium as gym
import numpy as np
import pytest

import crane_env  # noqa: F401  (registers the env ids)
from agents.control.controllers import Controller
from agents.control.estimation import FieldEstimator
from agents.control.field_controllers import LQGController, TrackingLQGController
from crane_env import LadleCraneEnv, LadleCraneVectorEnv
from crane_env.envs.spec import FIELD_KWARGS

NO_RANDOM_KNOCKS = {**FIELD_KWARGS, "knock_rate": 0.0, "terminate_on_delivery": False}


def _run(env, ctrl, steps, options, seed=3):
    """Run ``ctrl`` on the single env ``env``; per step (info, controller state row)."""
    obs, info = env.reset(seed=seed, options=options)
    state, out = None, []
    for k in range(steps):
        action, state = ctrl.predict(obs, state, episode_start=np.array([k == 0]))
        obs, _, _, _, info = env.step(action)
        out.append((info, state[0].copy()))
    return out


def test_estimator_options_are_checked():
    config = LadleCraneEnv(**NO_RANDOM_KNOCKS).config
    with pytest.raises(ValueError, match="knock_impulse"):
        FieldEstimator(config, knock_impulse=-1.0)
    with pytest.raises(ValueError, match="fading_from"):
        FieldEstimator(config, fading_from=0.5)
    with pytest.raises(ValueError, match="regulation"):
        TrackingLQGController(env=LadleCraneEnv(**NO_RANDOM_KNOCKS), regulation={"q_swingrate": 1.0})


def test_a_knock_from_the_reset_options_is_seen_with_knock_rate_zero():
    """knock_rate 0 (as the field suite's knock families) and a 1500 N s knock fixed by the reset options on a
    parked 10 t payload: the controllers' estimator flags it; a FieldEstimator with its default settings (knock
    test only when knock_rate > 0) does not."""
    env = LadleCraneEnv(**NO_RANDOM_KNOCKS)
    options = {"start": 10.0, "target": 10.0, "payload_mass": 10000.0, "knocks": [(3.0, 1500.0)],
               "initial_swing_angle": 0.0, "initial_swing_rate": 0.0}
    ctrl = LQGController(env=env)
    default = FieldEstimator(env.config)  # fed the same observations and commands alongside
    reader = Controller(env=env)
    obs, _ = env.reset(seed=3, options=options)
    st = np.zeros((1, default.state_size))
    default.start(st, [True], reader.decode(obs))
    state = None
    for k in range(80):
        action, state = ctrl.predict(obs, state, episode_start=np.array([k == 0]))
        default.record_command(st, float(action[0]) * env.config.max_acceleration)
        obs, *_ = env.step(action)
        default.update(st, reader.decode(obs))
    size = ctrl.estimator.state_size
    assert ctrl.estimator.estimates(np.ascontiguousarray(state[:, :size]))["knocks"][0] >= 1
    assert default.estimates(st)["knocks"][0] == 0


def test_regulation_gain_damps_the_swing_faster_than_the_tracking_gain():
    """The closed loop's most oscillatory pole pair (the swing's) decays at least 1.5x faster with the regulation
    weights used from the plan's end on; both loops are stable."""
    ctrl = TrackingLQGController(env=gym.make("LadleCraneField-v0"))
    for length, lag in ((4.5, 0.1), (8.0, 0.3), (10.5, 0.5)):
        rate = {}
        for phase in ("track", "regulate"):
            poles = ctrl.closed_loop_poles(length, lag, phase)
            assert np.max(np.abs(poles)) < 1.0
            s = np.log(poles.astype(complex)) / ctrl.control_dt
            rate[phase] = -s[np.argmax(np.abs(s.imag))].real
        assert rate["regulate"] > 1.5 * rate["track"]


@pytest.mark.parametrize("shaper", ["zv", "zvd"])
def test_shaped_plan_reference_ends_without_swing(shaper):
    """A 10 m move without hoisting: each ramp's reference swing runs in the model of its design length, which
    its shaper cancels, so the reference's swing is ~0 once the plan is over; the trolley stops at the target.
    (EI is left out: by design it leaves 5 % of the unshaped swing at its design frequency.)"""
    env = LadleCraneEnv(**{**NO_RANDOM_KNOCKS, "hoist_probability": 0.0})
    ctrl = TrackingLQGController(shaper=shaper, env=env)
    f = ctrl._index
    run = _run(env, ctrl, 400, {"start": 5.0, "target": 15.0})
    row = run[-1][1]
    end = ctrl._plan_end(row)
    assert row[f["decel_locked"]] == 1.0 and 0.0 < end < 30.0
    after = [r for info, r in run if info["time"] > end + 2.0]
    assert after
    swing = max(abs(r[f["ra_th"]] + r[f["rd_th"]]) for r in after)
    moving_swing = max(abs(r[f["ra_th"]] + r[f["rd_th"]]) for _, r in run)
    assert moving_swing > 0.01  # the reference does swing during the move
    assert swing < 0.02 * moving_swing
    assert abs(row[f["e0"]] + row[f["z"]]) < 1e-3  # the reference stops at the target (to 1 mm)
    assert abs(run[-1][0]["trolley_position"] - 15.0) < 0.02


def test_robust_shapers_take_longer_plans_than_zv():
    """ZVD and EI last a whole period per ramp where ZV lasts half of one: the same move's plan ends later."""
    env = LadleCraneEnv(**{**NO_RANDOM_KNOCKS, "hoist_probability": 0.0})
    ends = {}
    for shaper in ("zv", "zvd", "ei"):
        ctrl = TrackingLQGController(shaper=shaper, env=env)
        assert ctrl.name == f"{shaper}_fast_lqg"
        run = _run(env, ctrl, 5, {"start": 5.0, "target": 20.0})
        ends[shaper] = ctrl._plan_end(run[-1][1])
    assert ends["zv"] + 1.0 < ends["zvd"]
    assert ends["zv"] + 1.0 < ends["ei"]


@pytest.mark.parametrize("shaper", ["zvd", "ei"])
def test_robust_shaper_rivals_deliver_in_the_field(shaper):
    """As the benchmark builds them (TrackingLQGController(shaper=..., env=vector env)): two LadleCraneField-v0
    episodes delivered (the env's own test) within 60 s."""
    seeds = [21, 22]
    venv = LadleCraneVectorEnv(len(seeds), **{**FIELD_KWARGS, "terminate_on_delivery": False},
                               autoreset_mode="disabled")
    ctrl = TrackingLQGController(shaper=shaper, env=venv)
    obs, _ = venv.reset(seed=seeds)
    state, delivered = None, np.zeros(len(seeds), dtype=bool)
    for k in range(600):
        action, state = ctrl.predict(obs, state, episode_start=np.full(len(seeds), k == 0))
        obs, _, _, _, info = venv.step(action)
        delivered |= info["delivered"]
        if delivered.all():
            break
    assert delivered.all(), f"not delivered within 60 s: seeds {np.array(seeds)[~delivered]}"
