"""The field estimator (agents/control/estimation.py) and the LQG controllers built on it
(agents/control/field_controllers.py): the models against closed forms and independent solvers, the estimate
against the true state of a noisy LadleCraneField-v0 run (read from info, which the estimator never sees), and
the controllers in the field env."""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import crane_env  # noqa: F401  (registers the env ids)
from agents.control.controllers import Controller, LQRController
from agents.control.estimation import FieldEstimator, _pendulum_matrices, trapezoid
from agents.control.field_controllers import LQGController, TrackingLQGController
from crane_env import LadleCraneEnv, LadleCraneVectorEnv
from crane_env.envs.spec import FIELD_KWARGS, FIELD_OBSERVED
from crane_env.physics.profiles import TrapezoidalProfile

CAMERA_NOISE = FIELD_KWARGS["sensor_noise"]["swing_angle"]
# Off the estimator's grids (dead time every 10 ms, lag every 12.5 ms, 17 offsets 0.125 m apart).
DRIVE = {"drive_delay": 0.137, "drive_time_constant": 0.262, "pendulum_length_offset": 1.37}


def _open_loop_command(t: float) -> float:
    """Accelerate, coast, brake, then a slow square wave (the action, a fraction of a_max)."""
    if t < 2.0:
        return 1.0
    if 6.0 <= t < 8.0:
        return -1.0
    if t >= 12.0:
        return 0.3 * math.copysign(1.0, math.sin(0.7 * t))
    return 0.0


def _run_estimator(env, estimator, steps, options, command=_open_loop_command):
    """Drive ``env`` open loop and feed the estimator; per step (info, estimates)."""
    config = env.unwrapped.config
    reader = Controller(env=env)  # only for decoding observations
    obs, info = env.reset(seed=1, options=options)
    state = np.zeros((1, estimator.state_size))
    estimator.start(state, [True], reader.decode(obs))
    out = []
    for k in range(steps):
        action = np.array([command(k * config.control_dt)], dtype=np.float32)
        estimator.record_command(state, float(action[0]) * config.max_acceleration)
        obs, _, _, _, info = env.step(action)
        estimator.update(state, reader.decode(obs))
        out.append((info, estimator.estimates(state)))
        if k % 50 == 0:  # the MPC's one-pass form gives both
            predicted, now = estimator.predict_and_estimates(state)
            alone = estimator.predict(state)
            assert all(np.array_equal(getattr(predicted, f.name), getattr(alone, f.name))
                       for f in dataclasses.fields(alone))
            assert all(np.array_equal(now[key], out[-1][1][key]) for key in now)
    return out


# ---- models ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("length, rate", [(4.5, 0.0), (9.0, 0.15), (6.0, -0.15)])
def test_pendulum_substep_is_the_matrix_exponential(length, rate):
    """l theta'' + 2 l' theta' + g theta = -a over one substep, against scipy's expm of the augmented system."""
    h, g = 0.02, 9.81
    p11, p12, p21, p22, g1, g2 = _pendulum_matrices(length, rate, h, g)
    m = np.zeros((3, 3))
    m[0, 1] = 1.0
    m[1, 0] = -g / length
    m[1, 1] = -2.0 * rate / length
    m[1, 2] = -1.0 / length
    e = scipy.linalg.expm(m * h)
    assert np.allclose([[p11, p12], [p21, p22]], e[:2, :2], rtol=0, atol=1e-13)
    assert np.allclose([g1, g2], e[:2, 2], rtol=0, atol=1e-13)


@pytest.mark.parametrize("start, end", [(4.0, 8.0), (7.5, 4.2), (5.0, 5.1)])
def test_hoist_model_is_the_fastest_trapezoid(start, end):
    """The rope model against TrapezoidalProfile at the hoist's limits (0.15 m/s, 0.2 m/s^2)."""
    profile = TrapezoidalProfile(start=start, end=end, v_max=0.15, accel_time=0.15 / 0.2)
    for t in np.linspace(-1.0, 40.0, 411):
        pos, vel = trapezoid(t, start, end, 0.15, 0.2)
        assert abs(pos - profile.position(max(t, 0.0))) < 1e-12
        assert abs(vel - profile.velocity(max(t, 0.0))) < 1e-12


def test_drive_model_follows_the_closed_form_step_response():
    """Noise-free encoder, dead time and lag on the bank's grid: the estimated trolley speed is the step response
    v(t) = a0 [(t - tau) - T (1 - exp(-(t - tau) / T))] and the bank picks the true candidate."""
    env = LadleCraneEnv(**{**FIELD_KWARGS, "sensor_noise": None, "knock_rate": 0.0})
    estimator = FieldEstimator(env.config)
    tau, lag, a0 = 0.13, 0.275, 0.5
    steps = _run_estimator(env, estimator, 20, {"drive_delay": tau, "drive_time_constant": lag, "start": 5.0},
                           command=lambda t: 1.0)
    for info, est in steps:
        t = info["time"] - tau
        v = a0 * (t - lag * (1.0 - math.exp(-t / lag))) if t > 0.0 else 0.0
        assert abs(est["v"][0] - v) < 1e-6
        assert abs(info["trolley_velocity"] - v) < 1e-9
    assert abs(steps[-1][1]["drive_delay"][0] - tau) < 1e-6
    assert abs(steps[-1][1]["drive_time_constant"][0] - lag) < 1e-6


# ---- the estimate on a noisy field run ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def field_run():
    env = gym.make("LadleCraneField-v0")
    estimator = FieldEstimator(env.unwrapped.config)
    return _run_estimator(env, estimator, 400, {**DRIVE, "knocks": []})


def test_swing_estimate_is_well_below_the_camera_noise(field_run):
    late = [(info, est) for info, est in field_run if info["time"] >= 20.0]
    angle = np.array([est["swing_angle"][0] - info["swing_angle"] for info, est in late])
    rate = np.array([est["swing_rate"][0] - info["swing_rate"] for info, est in late])
    swing = np.array([info["swing_angle"] for info, _ in late])
    assert np.sqrt(np.mean(swing ** 2)) > 5.0 * CAMERA_NOISE  # the payload does swing
    # present-time estimate (the camera's samples are 0.1-0.12 s old and 3.5 mrad noisy)
    assert np.sqrt(np.mean(angle ** 2)) < 0.3 * CAMERA_NOISE
    assert np.sqrt(np.mean(rate ** 2)) < 0.1 * FIELD_KWARGS["sensor_noise"]["swing_rate"]
    trolley = np.array([est["x"][0] - info["trolley_position"] for info, est in late])
    assert np.sqrt(np.mean(trolley ** 2)) < 0.5 * FIELD_KWARGS["sensor_noise"]["trolley_position"]


def test_length_dead_time_and_lag_are_identified(field_run):
    info, est = field_run[-1]
    assert abs(est["pendulum_length"][0] / info["pendulum_length"] - 1.0) < 0.02
    assert abs(est["length_offset"][0] - DRIVE["pendulum_length_offset"]) < 0.15
    assert abs(est["drive_delay"][0] - DRIVE["drive_delay"]) < 0.015
    assert abs(est["drive_time_constant"][0] - DRIVE["drive_time_constant"]) < 0.025
    assert est["knocks"][0] == 0  # no knock in this run, none seen


def test_a_knock_is_seen_and_the_estimate_recovers():
    """A 1500 N s knock on a 5 t payload (0.3 m/s): the knock test sees it and widens the covariance; from a
    second after it the estimate is within half the camera noise, where a filter without the test and the
    fading is off by several times the camera noise."""
    env = gym.make("LadleCraneField-v0")
    config = env.unwrapped.config
    options = {**DRIVE, "knocks": [(15.0, 1500.0)], "payload_mass": 5000.0}
    errors = {}
    for name, kw in (("tested", {}), ("blind", {"knock_threshold": math.inf, "knock_sum_threshold": math.inf,
                                                 "fading": 0.0})):
        run = _run_estimator(env, FieldEstimator(config, **kw), 220, options)
        errors[name] = np.array([abs(est["swing_angle"][0] - info["swing_angle"]) for info, est in run
                                 if 16.0 <= info["time"] <= 22.0])
        if name == "tested":
            assert run[-1][1]["knocks"][0] >= 1
            assert max(abs(info["payload_force"]) for info, _ in run) > 0.0
    assert np.sqrt(np.mean(errors["tested"] ** 2)) < 0.5 * CAMERA_NOISE
    assert np.sqrt(np.mean(errors["blind"] ** 2)) > 2.0 * CAMERA_NOISE


def test_estimator_rows_are_independent():
    """A batch of two envs gives each row the numbers it gets alone."""
    kw = {**FIELD_KWARGS, "terminate_on_delivery": False}
    venv = LadleCraneVectorEnv(2, **kw, autoreset_mode="disabled")
    single = LadleCraneEnv(**kw)
    estimator = FieldEstimator(venv.config)
    reader = Controller(env=venv)
    obs, _ = venv.reset(seed=[5, 6])
    obs1, _ = single.reset(seed=6)
    both, alone = np.zeros((2, estimator.state_size)), np.zeros((1, estimator.state_size))
    estimator.start(both, [True, True], reader.decode(obs))
    estimator.start(alone, [True], reader.decode(obs1))
    for _ in range(30):
        u = np.array([[0.8], [-0.6]], dtype=np.float32)
        estimator.record_command(both, u[:, 0].astype(float) * 0.5)
        estimator.record_command(alone, float(u[1, 0]) * 0.5)
        obs, *_ = venv.step(u)
        obs1, *_ = single.step(u[1])
        estimator.update(both, reader.decode(obs))
        estimator.update(alone, reader.decode(obs1))
    assert np.array_equal(both[1], alone[0])
    assert not np.array_equal(both[0], both[1])


def test_estimator_rejects_what_it_cannot_model():
    with pytest.raises(ValueError, match="hoist_control"):
        FieldEstimator(LadleCraneEnv(**{**FIELD_KWARGS, "hoist_control": True}).config)
    with pytest.raises(ValueError, match="rope_target_error"):
        FieldEstimator(LadleCraneEnv(**{**FIELD_KWARGS, "observed": FIELD_OBSERVED[:7]}).config)
    with pytest.raises(ValueError, match="EnvConfig"):
        FieldEstimator(FIELD_KWARGS)
    with pytest.raises(ValueError, match="env="):
        LQGController(env=None)


# ---- the controllers ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("length, lag", [(2.5, 0.1), (6.0, 0.3), (14.5, 0.5)])
def test_lqg_gain_stabilises_the_lagged_model(length, lag):
    ctrl = LQGController(env=gym.make("LadleCraneField-v0"))
    assert np.max(np.abs(ctrl.closed_loop_poles(length, lag))) < 1.0


def test_lqg_beats_lqr_fed_the_noisy_camera():
    """Ideal drive, known length, every field sensor's noise (camera 3.5 mrad): regulating at the target after
    the nominal 24 m move, LQG keeps the trolley nearer the target and the payload stiller than LQRController
    fed the noisy observation."""
    kw = {"observed": FIELD_OBSERVED, "sensor_noise": FIELD_KWARGS["sensor_noise"], "terminate_on_delivery": False}
    scores = {}
    for name in ("lqr", "lqg"):
        env = LadleCraneEnv(**kw)
        ctrl = LQRController(env=env) if name == "lqr" else LQGController(env=env)
        obs, _ = env.reset(seed=3)
        state, errors, speeds = None, [], []
        for k in range(600):
            action, state = ctrl.predict(obs, state, episode_start=np.array([k == 0]))
            obs, _, _, _, info = env.step(action)
            if info["time"] >= 40.0:
                errors.append(info["target"] - info["trolley_position"])
                speeds.append(info["pendulum_length"] * info["swing_rate"])
        scores[name] = (np.sqrt(np.mean(np.square(errors))), np.sqrt(np.mean(np.square(speeds))))
    assert scores["lqg"][0] < 0.5 * scores["lqr"][0]
    assert scores["lqg"][1] < 0.5 * scores["lqr"][1]
    assert scores["lqg"][0] < 0.005 and scores["lqg"][1] < 0.005


@pytest.mark.parametrize("controller", [LQGController, TrackingLQGController])
def test_lqg_delivers_in_the_field(controller):
    """Four LadleCraneField-v0 episodes (hoisting, drive, camera, offset, knocks as drawn): delivered, i.e. the
    env's own test (trolley within 2 cm of the target and slower than 2 cm/s, payload within 2 cm of the
    trolley horizontally and slower than 2 cm/s relative to it, rope at its target and still)."""
    seeds = [11, 12, 13, 14]
    venv = LadleCraneVectorEnv(len(seeds), **{**FIELD_KWARGS, "terminate_on_delivery": False},
                               autoreset_mode="disabled")
    ctrl = controller(env=venv)
    obs, _ = venv.reset(seed=seeds)
    state, delivered = None, np.zeros(len(seeds), dtype=bool)
    for k in range(600):
        action, state = ctrl.predict(obs, state, episode_start=np.full(len(seeds), k == 0))
        obs, _, _, _, info = venv.step(action)
        delivered |= info["delivered"]
        if delivered.all():
            break
    assert delivered.all(), f"not delivered within 60 s: seeds {np.array(seeds)[~delivered]}"


def test_plain_predict_keeps_the_state_itself():
    """predict(obs) without state and episode_start gives the actions of the SB3-style loop."""
    env = gym.make("LadleCraneField-v0")
    actions = {}
    for mode in ("sb3", "plain"):
        ctrl = TrackingLQGController(env=env)
        obs, _ = env.reset(seed=4)
        state, out = None, []
        for k in range(40):
            if mode == "sb3":
                action, state = ctrl.predict(obs, state, episode_start=np.array([k == 0]))
            else:
                action, _ = ctrl.predict(obs)
            out.append(action)
            obs, *_ = env.step(action)
        actions[mode] = np.array(out)
    assert np.array_equal(actions["sb3"], actions["plain"])
