"""Field conditions of LadleCrane-v0 (hoist, drive, sensors, pendulum length offset, knocks) and LadleCraneField-v0.

Every expected value is a closed form or an independent computation, never the env's own output:

* the drive: the trolley speed of a dead time tau followed by a first-order lag T, driven by piecewise-constant
  commands, is a sum of delayed ramp responses, v(t) = sum_k du_k R(t - t_k - tau), R(s) = s - T (1 - e^(-s/T));
  the jerk limit ramps at J;
* the automatic hoist: the rest-to-rest trapezoid (``TrapezoidalProfile``), and the crane's swing while hoisting
  from ``simulate(hoist=...)`` (the physics layer, run on its own);
* the sensors: a model of sampling (every period), latency and Gaussian noise written here and applied to the true
  states the env reports in ``info``;
* the pendulum length offset: the small-swing period 2 pi sqrt(l_p / g);
* knocks: the swing rate after a rectangular force pulse of the linear pendulum, (f / l) sin(w d) / w;
* the vector env: B single envs of ``vectorization_mode="sync"``, bit for bit.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from helpers import assert_same_infos

import crane_env  # noqa: F401  (registers the env ids)
from crane_env import CraneParams, LadleCraneEnv, StationaryProfile, TrapezoidalProfile, simulate
from crane_env.envs.spec import FIELD_KWARGS, QUANTITY_NAMES, decode_observation, encode_observation

TABLE1 = CraneParams()
H = 0.02  # physics_dt [s]
#: A parked trolley far from both rail ends and from its target (nothing ends the episode early).
PARKED = dict(start=10.0, target=20.0)


def hold(action, size: int = 1) -> np.ndarray:
    """The float32 action of an env with action size ``size`` (the trolley command first)."""
    return np.asarray(action, dtype=np.float32).reshape(size)


def applied(command: float, a_max: float = 0.5) -> float:
    """The acceleration [m/s^2] the env applies for a float32 action entry ``command``."""
    return float(np.float32(command)) * a_max


def run(env, actions, *, seed=0, options=None):
    """Reset, then step through ``actions`` (stopping at an episode end): (observations, infos, ends), the reset's
    observation and info first."""
    obs, info = env.reset(seed=seed, options=options)
    observations, infos, ends = [obs], [info], []
    for a in actions:
        obs, _, terminated, truncated, info = env.step(a)
        observations.append(obs)
        infos.append(info)
        ends.append((terminated, truncated))
        if terminated or truncated:
            break
    return np.array(observations), infos, ends


def series(infos, key) -> np.ndarray:
    return np.array([info[key] for info in infos])


def encoded(name: str, value) -> np.ndarray:
    """The float32 observation entry of quantity ``name`` with the true value(s) ``value``."""
    return encode_observation(np.asarray(value, dtype=np.float64).reshape(-1, 1), observed=(name,))[:, 0]


# ---- checkers ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("env_id", "kwargs"), [("LadleCraneField-v0", {}),
                                                ("LadleCraneField-v0", {"hoist_control": True}),
                                                ("LadleCrane-v0", {"hoist_control": True})])
def test_gymnasium_and_sb3_checkers_pass_without_warnings(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    assert env.action_space.shape == ((2,) if kwargs.get("hoist_control") else (1,))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped)
        sb3_check_env(env.unwrapped, warn=True)
    messages = [f"{w.category.__name__}: {w.message}" for w in caught]
    assert messages == []
    env.close()


def test_field_env_is_registered_with_the_field_kwargs():
    env = gym.make("LadleCraneField-v0")
    assert env.spec.max_episode_steps == 1200
    assert env.unwrapped.max_episode_steps == 1200
    for key, value in FIELD_KWARGS.items():
        got = getattr(env.unwrapped, key)
        assert (got == tuple(value)) if isinstance(value, tuple | list) else (got == value), key
    assert env.observation_space.shape == (len(FIELD_KWARGS["observed"]),)
    env.close()


# ---- the drive -----------------------------------------------------------------------------------------------------
def lagged_delayed_speed(t: float, commands, control_dt: float, tau: float, lag: float) -> float:
    """Trolley speed [m/s] at time t from rest, for accelerations ``commands[k]`` [m/s^2] commanded over
    [k dt, (k+1) dt), delayed by the dead time ``tau`` and passed through the first-order lag of time constant
    ``lag``: the superposition of the ramp responses of the command's steps."""
    v = 0.0
    previous = 0.0
    for k, u in enumerate(commands):
        s = t - (k * control_dt + tau)
        if s <= 0.0:
            break
        ramp = s - (lag * (1.0 - math.exp(-s / lag)) if lag > 0.0 else 0.0)
        v += (u - previous) * ramp
        previous = u
    return v


DRIVES = [(0.3, 0.0, 0.1), (0.05, 0.0, 0.1), (0.3, 0.4, 0.1), (0.05, 0.4, 0.1), (0.17, 0.4, 0.1),
          (0.05, 0.4, H), (0.0, 0.4, 0.1)]


@pytest.mark.parametrize("via_options", [False, True])
@pytest.mark.parametrize(("tau", "lag", "control_dt"), DRIVES)
def test_constant_command_through_dead_time_and_lag(tau, lag, control_dt, via_options):
    """0.3 s = 15 substeps, 0.05 s = 2.5 substeps, 0.17 s = 8.5 substeps (more than a control period)."""
    drive = dict(drive_delay=tau, drive_time_constant=lag)
    env = LadleCraneEnv(control_dt=control_dt, physics_dt=H, episode_time_limit=4.0, **PARKED,
                        **({} if via_options else drive))
    steps = round(4.0 / control_dt)
    _, infos, ends = run(env, [hold(0.4)] * steps, options=drive if via_options else None)
    assert len(ends) == steps and not any(te for te, _ in ends)
    a0 = applied(0.4)
    worst = 0.0
    for info in infos:
        t = info["time"]
        s = t - tau
        v = info["trolley_velocity"]
        assert abs(v) < env.max_speed  # the speed limit never cuts in
        if s <= 1e-12:
            assert v == 0.0, (t, v)  # the dead time is exact
        else:
            want = a0 * (s - (lag * (1.0 - math.exp(-s / lag)) if lag > 0.0 else 0.0))
            worst = max(worst, abs(v - want))
    assert worst < 1e-12
    assert infos[-1]["trolley_velocity"] > 0.5 * a0 * (4.0 - tau - lag)


@pytest.mark.parametrize(("tau", "lag", "control_dt"), [(0.05, 0.0, 0.1), (0.13, 0.25, 0.1), (0.05, 0.3, H),
                                                        (0.3, 0.0, H)])
def test_changing_commands_through_dead_time_and_lag(tau, lag, control_dt):
    env = LadleCraneEnv(control_dt=control_dt, physics_dt=H, episode_time_limit=3.0, drive_delay=tau,
                        drive_time_constant=lag, **PARKED)
    steps = round(3.0 / control_dt)
    hold_steps = round(0.3 / control_dt)  # a new random command every 0.3 s
    blocks = np.random.default_rng(7).uniform(-0.6, 0.6, size=(steps // hold_steps + 1, 1))
    actions = np.repeat(blocks, hold_steps, axis=0)[:steps].astype(np.float32)
    commands = [applied(a[0]) for a in actions]
    _, infos, _ = run(env, actions)
    assert len(infos) == steps + 1
    got = series(infos, "trolley_velocity")
    want = np.array([lagged_delayed_speed(info["time"], commands, control_dt, tau, lag) for info in infos])
    assert np.max(np.abs(got)) < env.max_speed
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.max(np.abs(want)) > 0.05


def test_jerk_limit_ramps_the_drive_at_the_limit():
    jerk = 1.0  # J [m/s^3]
    env = LadleCraneEnv(drive_jerk_limit=jerk, control_dt=H, physics_dt=H, episode_time_limit=2.0, **PARKED)
    actions = [hold(0.4)] * 30 + [hold(-0.4)] * 40
    _, infos, _ = run(env, actions)
    a0 = applied(0.4)
    drive = series(infos, "drive_acceleration")
    t = series(infos, "time")
    assert drive[0] == 0.0
    assert np.max(np.abs(np.diff(drive))) <= jerk * H + 1e-12
    switch = 30 * H
    want = np.where(t <= switch + 1e-12, np.minimum(jerk * t, a0), np.maximum(a0 - jerk * (t - switch), -a0))
    np.testing.assert_allclose(drive, want, rtol=0, atol=1e-12)
    reached = math.ceil(a0 / jerk / H - 1e-9)  # the first step at or after a0 / J
    assert drive[reached] == pytest.approx(a0, abs=1e-12) and drive[reached - 1] < a0
    # no speed or rail limit on this short move: the trolley does what the drive does
    np.testing.assert_array_equal(series(infos, "trolley_acceleration"), drive)


def test_without_drive_arguments_the_trolley_takes_the_command_exactly():
    env = LadleCraneEnv(episode_time_limit=2.0, **PARKED)
    commands = [0.4, -0.7, 1.0, 0.123, -1.0, 3.0]
    _, infos, _ = run(env, [hold(c) for c in commands])
    for c, info in zip(commands, infos[1:]):
        assert info["trolley_acceleration"] == applied(min(c, 1.0))
        assert info["drive_acceleration"] == info["trolley_acceleration"]


# ---- the hoist -----------------------------------------------------------------------------------------------------
def hoist_profile(start, end, v_max=0.15, a_max=0.2, t_start=0.0) -> TrapezoidalProfile:
    return TrapezoidalProfile(start, end, v_max, accel_time=v_max / a_max, t_start=t_start)


def first_settled_time(profile: TrapezoidalProfile, end: float, times, tol: float = 0.02) -> float:
    """The first of ``times`` at which the rope is within ``tol`` of ``end`` and slower than ``tol``."""
    for t in times:
        if abs(end - float(profile.position(t))) <= tol and abs(float(profile.velocity(t))) <= tol:
            return t
    raise AssertionError("the hoist never settles")


@pytest.mark.parametrize(("end", "v_max", "a_max", "t_start"), [(7.0, 0.15, 0.2, 0.5), (5.75, 0.15, 0.2, 0.0),
                                                                (4.2, 0.3, 0.1, 0.33)])
def test_automatic_hoist_follows_the_trapezoid_and_delivery_waits_for_it(end, v_max, a_max, t_start):
    """The trolley starts at its target: delivered only once the rope is at its target length and still.
    5.75 m: a short, triangular move."""
    env = LadleCraneEnv(target_rope_length=end, hoist_max_speed=v_max, hoist_max_acceleration=a_max,
                        hoist_start_time=t_start, start=10.0, target=10.0, episode_time_limit=20.0)
    profile = hoist_profile(TABLE1.rope_length, end, v_max, a_max, t_start)
    _, infos, ends = run(env, [hold(0.0)] * 200)
    t = series(infos, "time")
    np.testing.assert_allclose(series(infos, "rope_length"), profile.position(t), rtol=0, atol=1e-9)
    np.testing.assert_allclose(series(infos, "rope_rate"), profile.velocity(t), rtol=0, atol=1e-9)
    assert all(info["target_rope_length"] == end for info in infos)
    assert np.all(series(infos, "swing_angle") == 0.0)
    delivery = first_settled_time(profile, end, t[1:])
    assert ends[-1] == (True, False) and infos[-1]["delivered"]
    assert t[-1] == delivery
    assert not any(info["delivered"] for info in infos[:-1])
    # the same crane without a hoist move is delivered on its first step
    _, infos, ends = run(LadleCraneEnv(start=10.0, target=10.0, episode_time_limit=20.0), [hold(0.0)] * 200)
    assert len(ends) == 1 and ends[0] == (True, False) and infos[-1]["delivered"]


@pytest.mark.parametrize(("end", "t_start", "offset"), [(7.5, 0.3, 0.0), (4.0, 0.0, 0.0), (7.0, 0.45, 1.0)])
def test_hoisting_a_swinging_payload_agrees_with_simulate(end, t_start, offset):
    env = LadleCraneEnv(target_rope_length=end, hoist_start_time=t_start, pendulum_length_offset=offset,
                        initial_swing_angle=0.03, start=8.0, target=20.0, episode_time_limit=12.0)
    _, infos, _ = run(env, [hold(0.0)] * 120)
    assert len(infos) == 121
    l0 = TABLE1.rope_length + offset
    reference = simulate(TABLE1.replace(rope_length=l0), StationaryProfile(8.0), 12.0, dt=H,
                         hoist=hoist_profile(l0, end + offset, t_start=t_start), initial_swing_angle=0.03)
    rows = np.arange(121) * 5
    np.testing.assert_allclose(series(infos, "time"), reference.t[rows], rtol=0, atol=1e-9)
    np.testing.assert_allclose(series(infos, "pendulum_length"), reference.rope_length[rows], rtol=0, atol=1e-9)
    np.testing.assert_allclose(series(infos, "rope_length"), reference.rope_length[rows] - offset, rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(series(infos, "swing_angle"), reference.swing_angle[rows], rtol=0, atol=1e-9)
    np.testing.assert_allclose(series(infos, "swing_rate"), reference.swing_rate[rows], rtol=0, atol=1e-8)
    assert abs(infos[-1]["rope_length"] - TABLE1.rope_length) > 1.0 and np.ptp(series(infos, "swing_angle")) > 0.05


def test_hoist_control_accelerates_the_rope_at_the_command_up_to_the_speed_limit():
    env = LadleCraneEnv(hoist_control=True, rope_length_limits=(2.0, 12.0), control_dt=H, physics_dt=H,
                        episode_time_limit=4.0, **PARKED)
    assert env.action_space.shape == (2,)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(hold(0.0))
    _, infos, _ = run(env, [hold([0.0, 0.75], 2)] * 150)
    a = applied(0.75, env.hoist_max_acceleration)  # 0.15 m/s^2: the speed limit is reached on a substep end
    v_max = env.hoist_max_speed
    t = series(infos, "time")
    t_acc = v_max / a
    np.testing.assert_allclose(series(infos, "rope_rate"), np.minimum(a * t, v_max), rtol=0, atol=1e-12)
    rope = np.where(t <= t_acc, 0.5 * a * t * t, 0.5 * a * t_acc**2 + v_max * (t - t_acc)) + TABLE1.rope_length
    np.testing.assert_allclose(series(infos, "rope_length"), rope, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(series(infos, "trolley_velocity"), 0.0)  # the trolley command was 0
    # the automatic hoist move is off under hoist control: a 0 command keeps the rope
    _, infos, _ = run(env, [hold([0.0, 0.0], 2)] * 20, options={"target_rope_length": 8.0})
    np.testing.assert_array_equal(series(infos, "rope_length"), TABLE1.rope_length)


@pytest.mark.parametrize("command", [1.0, -1.0])
def test_hoist_control_never_leaves_the_rope_length_limits(command):
    low, high = 4.0, 6.5
    env = LadleCraneEnv(hoist_control=True, rope_length_limits=(low, high), control_dt=H, physics_dt=H,
                        episode_time_limit=20.0, **PARKED)
    _, infos, _ = run(env, [hold([0.0, command], 2)] * 1000)
    rope = series(infos, "rope_length")
    rate = series(infos, "rope_rate")
    assert np.all((rope >= low) & (rope <= high))
    edge = high if command > 0 else low
    assert rope[-1] == pytest.approx(edge, abs=1e-12) and rate[-1] == 0.0
    assert np.max(np.abs(rate)) <= env.hoist_max_speed + 1e-12
    assert np.max(np.abs(np.diff(rate))) <= env.hoist_max_acceleration * H + 1e-12  # it brakes at its own a_max
    arrived = int(np.argmax(np.abs(rope - edge) < 1e-12))
    np.testing.assert_allclose(rope[arrived:], edge, rtol=0, atol=1e-12)
    assert np.ptp(rope) > 0.5


# ---- sensors -------------------------------------------------------------------------------------------------------
def decoded(env, observations, name) -> np.ndarray:
    return decode_observation(observations, observed=env.unwrapped.observed)[name]


def test_sensor_noise_has_the_requested_std_and_follows_the_seed():
    sigma = 0.004  # [rad]
    n = 2000
    env = LadleCraneEnv(sensor_noise={"swing_angle": sigma}, control_dt=H, physics_dt=H, episode_time_limit=60.0,
                        initial_swing_angle=0.02, **PARKED)
    observations, infos, _ = run(env, [hold(0.0)] * n, seed=5)
    error = decoded(env, observations, "swing_angle") - series(infos, "swing_angle")
    assert abs(np.std(error) / sigma - 1.0) < 0.05
    assert abs(np.mean(error)) < 4.0 * sigma / math.sqrt(n + 1)
    assert abs(np.corrcoef(error[:-1], error[1:])[0, 1]) < 4.0 / math.sqrt(n)  # a new sample every step
    # the other quantities are the true state
    np.testing.assert_array_equal(observations[:, 1], encoded("trolley_position", series(infos, "trolley_position")))
    again, infos_again, _ = run(env, [hold(0.0)] * n, seed=5)
    other, infos_other, _ = run(env, [hold(0.0)] * n, seed=6)
    np.testing.assert_array_equal(again, observations)
    assert np.mean(other[:, 3] != observations[:, 3]) > 0.99
    others = [k for k in range(observations.shape[1]) if k != 3]
    np.testing.assert_array_equal(other[:, others], observations[:, others])
    np.testing.assert_array_equal(series(infos_other, "swing_angle"), series(infos, "swing_angle"))  # info is true


def test_sensor_latency_shows_the_state_of_earlier_steps():
    latency = 0.3  # 3 control steps
    env = LadleCraneEnv(sensor_latency={"swing_angle": latency}, initial_swing_angle=0.02, episode_time_limit=8.0,
                        **PARKED)
    observations, infos, _ = run(env, [hold(0.3)] * 60)
    lag = round(latency / env.control_dt)
    true = encoded("swing_angle", series(infos, "swing_angle"))
    np.testing.assert_array_equal(observations[lag:, 3], true[:-lag])
    np.testing.assert_array_equal(observations[:lag, 3], true[0])  # the reset sample until the first delayed one
    assert len(set(true[:-lag])) > 50
    # the undelayed entries are the current state
    np.testing.assert_array_equal(observations[:, 2], encoded("trolley_velocity", series(infos, "trolley_velocity")))


def true_substep_swing(control_dt_steps: int, steps: int) -> np.ndarray:
    """The true swing angle at every physics substep of the SENSED run below (a run with control_dt = physics_dt and
    no sensors, under the same constant command, has the same physics)."""
    env = LadleCraneEnv(control_dt=H, physics_dt=H, initial_swing_angle=0.02, episode_time_limit=20.0, **PARKED)
    _, infos, _ = run(env, [hold(0.3)] * (control_dt_steps * steps))
    return series(infos, "swing_angle")


@pytest.mark.parametrize(("control_dt", "latency", "period"), [(H, 0.1, None), (H, 0.0, 0.06), (H, 0.04, 0.1),
                                                               (0.1, 0.04, None), (0.1, 0.1, 0.04),
                                                               (0.1, 0.0, 0.3), (0.1, 0.06, 0.14)])
def test_sampling_and_latency_follow_the_sensor_model(control_dt, latency, period):
    """The observation at substep g is the sample taken at substep floor((g - L) / P) P (the reset's for g < L),
    L = latency / physics_dt, P = period / physics_dt (default: the control period)."""
    kwargs = {"sensor_latency": {"swing_angle": latency}} if latency else {}
    if period:
        kwargs["sensor_period"] = {"swing_angle": period}
    env = LadleCraneEnv(control_dt=control_dt, physics_dt=H, initial_swing_angle=0.02, episode_time_limit=20.0,
                        **PARKED, **kwargs)
    substeps = env.n_substeps
    steps = 300 // substeps
    observations, infos, _ = run(env, [hold(0.3)] * steps)
    true = true_substep_swing(substeps, steps)
    g = np.arange(steps + 1) * substeps
    np.testing.assert_array_equal(series(infos, "swing_angle"), true[g])  # the same physics
    lat = round(latency / H)
    per = round((period or control_dt) / H)
    source = np.where(g < lat, 0, (g - lat) // per * per)
    np.testing.assert_array_equal(observations[:, 3], encoded("swing_angle", true[source]))


def test_a_sample_period_holds_the_observation_and_its_noise():
    period = 0.3  # 3 control steps
    env = LadleCraneEnv(sensor_period={"swing_angle": period, "trolley_velocity": period},
                        sensor_noise={"swing_angle": 0.002}, initial_swing_angle=0.02, episode_time_limit=8.0,
                        **PARKED)
    observations, infos, _ = run(env, [hold(0.3)] * 60)
    every = round(period / env.control_dt)
    k = np.arange(len(observations))
    for column in (2, 3):
        changed = observations[1:, column] != observations[:-1, column]
        np.testing.assert_array_equal(changed, k[1:] % every == 0)
    held = k - k % every
    np.testing.assert_array_equal(observations[:, 2], encoded("trolley_velocity",
                                                              series(infos, "trolley_velocity")[held]))
    noise = decoded(env, observations, "swing_angle") - series(infos, "swing_angle")[held]
    assert 0.0005 < np.std(noise) < 0.005
    np.testing.assert_array_equal(observations[:, 1], encoded("trolley_position", series(infos, "trolley_position")))


def test_derived_quantities_follow_the_measured_ones():
    env = LadleCraneEnv(observed=QUANTITY_NAMES, target_rope_length=6.0,
                        sensor_noise={"trolley_position": 0.01, "rope_length": 0.01},
                        sensor_latency={"trolley_position": 0.2}, episode_time_limit=4.0, **PARKED)
    observations, infos, _ = run(env, [hold(0.5)] * 30)
    q = decode_observation(observations, observed=env.observed)
    np.testing.assert_allclose(q["target_error"], 20.0 - q["trolley_position"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(q["rope_target_error"], 6.0 - q["rope_length"], rtol=0, atol=1e-5)
    assert np.std(q["trolley_position"][3:] - series(infos, "trolley_position")[1:-2]) > 0.003


def test_observed_selects_the_quantities_in_table_order():
    env = LadleCraneEnv(observed=("rope_target_error", "swing_angle", "trolley_position", "payload_mass"),
                        target_rope_length=6.5, initial_swing_angle=0.02, episode_time_limit=4.0, **PARKED)
    assert env.observed == ("trolley_position", "swing_angle", "rope_target_error", "payload_mass")
    assert env.observation_space.shape == (4,)
    observations, infos, _ = run(env, [hold(0.3)] * 20)
    assert observations.shape == (21, 4)
    true = np.array([[i["trolley_position"], i["swing_angle"], i["target_rope_length"] - i["rope_length"],
                      i["payload_mass"]] for i in infos])
    np.testing.assert_array_equal(observations, encode_observation(true, observed=env.observed))
    q = decode_observation(observations, observed=env.observed)
    assert list(q) == list(env.observed)


@pytest.mark.parametrize(("kwargs", "argument"), [
    ({"sensor_noise": {"swing": 0.01}}, "sensor_noise"),
    ({"sensor_latency": {"target_error": 0.1}}, "sensor_latency"),
    ({"sensor_latency": {"swing_angle": 0.03}}, "sensor_latency"),
    ({"sensor_period": {"swing_angle": 0.05}}, "sensor_period"),
    ({"sensor_period": {"swing_angle": 0.0}}, "sensor_period"),
    ({"sensor_noise": {"swing_angle": -0.01}}, "sensor_noise"),
    ({"sensor_noise": [0.01]}, "sensor_noise"),
    ({"observed": ("swing_angle", "sway")}, "observed"),
    ({"observed": ()}, "observed"),
])
def test_bad_sensor_arguments_raise_naming_the_argument(kwargs, argument):
    with pytest.raises(ValueError, match=argument):
        LadleCraneEnv(**kwargs)


# ---- pendulum length offset, initial swing rate ----------------------------------------------------------------
@pytest.mark.parametrize("offset", [1.5, -2.0])
def test_pendulum_length_offset_sets_the_swing_period_but_not_the_rope_reading(offset):
    env = LadleCraneEnv(pendulum_length_offset=offset, initial_swing_angle=0.01, control_dt=H, physics_dt=H,
                        episode_time_limit=30.0, **PARKED)
    observations, infos, _ = run(env, [hold(0.0)] * 1500)
    length = TABLE1.rope_length + offset
    assert all(info["pendulum_length"] == length and info["rope_length"] == TABLE1.rope_length for info in infos)
    np.testing.assert_array_equal(observations[:, 8], encoded("rope_length", TABLE1.rope_length)[0])
    t, theta = series(infos, "time"), series(infos, "swing_angle")
    down = np.nonzero((theta[:-1] > 0.0) & (theta[1:] <= 0.0))[0]
    crossings = t[down] + theta[down] / (theta[down] - theta[down + 1]) * H
    assert len(crossings) >= 4
    period = float(np.mean(np.diff(crossings)))
    assert period == pytest.approx(2.0 * math.pi * math.sqrt(length / TABLE1.gravity), rel=5e-3)


def test_initial_swing_rate_shows_in_the_reset_info():
    env = LadleCraneEnv(initial_swing_rate=0.015, **PARKED)
    _, info = env.reset(seed=0)
    assert info["swing_rate"] == 0.015 and info["swing_angle"] == 0.0
    _, info = env.reset(seed=0, options={"initial_swing_rate": -0.02, "initial_swing_angle": 0.01})
    assert info["swing_rate"] == -0.02 and info["swing_angle"] == 0.01
    ranged = LadleCraneEnv(initial_swing_rate_range=(0.01, 0.02), **PARKED)
    rates = [ranged.reset(seed=s)[1]["swing_rate"] for s in range(5)]
    assert all(0.01 <= r <= 0.02 for r in rates) and len(set(rates)) == 5
    with pytest.raises(ValueError, match="initial_swing_rate"):
        env.reset(options={"initial_swing_rate": 3.0})


# ---- knocks --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("impulse", "duration", "mass", "offset"), [(1000.0, 0.2, 20000.0, 0.0),
                                                                     (-1500.0, 0.1, 8000.0, 1.0),
                                                                     (800.0, H, 20000.0, 0.0)])
def test_a_knock_kicks_the_swing_rate_by_its_impulse(impulse, duration, mass, offset):
    t0 = 1.01  # [s], off the time grid
    env = LadleCraneEnv(knock_duration=duration, pendulum_length_offset=offset, control_dt=H, physics_dt=H,
                        episode_time_limit=4.0, **PARKED)
    _, infos, _ = run(env, [hold(0.0)] * 150, options={"knocks": [(t0, impulse)], "payload_mass": mass})
    t, force, rate = series(infos, "time"), series(infos, "payload_force"), series(infos, "swing_rate")
    pushing = (t >= t0) & (t < t0 + duration)
    assert pushing.sum() == round(duration / H)
    np.testing.assert_allclose(force[pushing], impulse / duration, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(force[~pushing], 0.0)
    before = int(np.nonzero(t < t0)[0][-1])
    after = int(np.nonzero(t >= t0 + duration)[0][0])
    assert np.all(rate[:before + 1] == 0.0)  # at rest until the knock
    length = TABLE1.rope_length + offset
    kick = rate[after] - rate[before]
    assert kick == pytest.approx(impulse / (mass * length), rel=0.03)
    omega = math.sqrt(TABLE1.gravity / length)  # the linear pendulum under the rectangular pulse
    assert kick == pytest.approx(impulse / (duration * mass * length) * math.sin(omega * duration) / omega, rel=0.01)


def test_knock_rate_draws_random_knocks():
    low, high = 300.0, 900.0
    env = LadleCraneEnv(knock_rate=0.5, knock_duration=H, knock_impulse_range=(low, high), control_dt=H,
                        physics_dt=H, episode_time_limit=4.0, **PARKED)
    counts, impulses = [], []
    for seed in range(40):
        _, infos, _ = run(env, [hold(0.0)] * 200, seed=seed)
        force = series(infos, "payload_force")
        knocks = force[force != 0.0] * H  # a knock of one physics step shows on exactly one step
        counts.append(len(knocks))
        impulses.extend(knocks)
    impulses = np.abs(impulses)
    assert np.all((impulses >= low - 1e-9) & (impulses <= high + 1e-9))
    assert np.mean(counts) == pytest.approx(0.5 * 4.0, abs=4.0 * math.sqrt(2.0 / 40))  # Poisson(rate * T)
    assert max(counts) <= 8
    signs = np.sign(np.concatenate([series(run(env, [hold(0.0)] * 200, seed=s)[1], "payload_force")
                                    for s in range(5)]))
    assert {-1.0, 1.0} <= set(signs)
    no_knocks = LadleCraneEnv(knock_duration=H, control_dt=H, physics_dt=H, episode_time_limit=4.0, **PARKED)
    _, infos, _ = run(no_knocks, [hold(0.0)] * 200)
    np.testing.assert_array_equal(series(infos, "payload_force"), 0.0)


# ---- the vector env ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("hoist_control", [False, True])
@pytest.mark.parametrize("threshold", [1, 10**6])
def test_field_vector_env_is_bit_identical_to_single_envs(threshold, hoist_control):
    """threshold 1: the threaded kernel; 10**6: the serial one.  Short episodes: autoresets within the run."""
    b = 5
    kwargs = dict(episode_time_limit=8.0, max_episode_steps=80, knock_rate=0.5, hoist_control=hoist_control)
    vec = gym.make_vec("LadleCraneField-v0", num_envs=b, vectorization_mode="vector_entry_point",
                       parallel_threshold=threshold, adaptive_kernel=False, **kwargs)
    ref = gym.make_vec("LadleCraneField-v0", num_envs=b, vectorization_mode="sync", **kwargs)
    size = 2 if hoist_control else 1
    assert vec.action_space.shape == ref.action_space.shape == (b, size)
    obs, info = vec.reset(seed=11)
    obs_ref, info_ref = ref.reset(seed=11)
    np.testing.assert_array_equal(obs, obs_ref)
    assert_same_infos(info, info_ref, "reset")
    rng = np.random.default_rng(2)
    resets = knocked = 0
    for t in range(200):
        action = rng.uniform(-1.0, 1.0, size=(b, size)).astype(np.float32)
        out, out_ref = vec.step(action), ref.step(action)
        for k, name in enumerate(("obs", "reward", "terminated", "truncated")):
            assert out[k].dtype == out_ref[k].dtype, (t, name)
            np.testing.assert_array_equal(out[k], out_ref[k], err_msg=f"step {t}: {name}")
        assert_same_infos(out[4], out_ref[4], f"step {t}")
        resets += int((out[4]["time"] == 0.0).sum())
        knocked += int((out[4]["payload_force"] != 0.0).sum())
    assert resets >= 2 * b and knocked > 0
    vec.close()
    ref.close()


# ---- regressions ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("t0", [0.1, 0.2, 1.0, 0.02])
def test_a_knock_on_the_time_grid_pushes_for_exactly_its_duration(t0):
    """Knock times on the grid push for exactly knock_duration (integer substep indices, no float drift)."""
    env = LadleCraneEnv(knock_duration=0.2, control_dt=0.02, physics_dt=0.02, episode_time_limit=4.0, start=10.0,
                        target=20.0)
    env.reset(seed=0, options={"knocks": [(t0, 1000.0)]})
    pushed = 0
    for _ in range(100):
        info = env.step(np.zeros(1, np.float32))[4]
        pushed += info["payload_force"] != 0.0
    assert pushed * 0.02 * 1000.0 / 0.2 == pytest.approx(1000.0)  # the impulse delivered is J


def test_reset_option_rope_length_must_lie_within_rope_length_limits():
    env = LadleCraneEnv(hoist_control=True, rope_length_limits=(4.0, 6.5))
    with pytest.raises(ValueError, match="rope_length"):
        env.reset(seed=0, options={"rope_length": 8.0})


def test_a_reset_option_pendulum_shorter_than_0_1_m_names_the_offset():
    env = LadleCraneEnv(rope_length_limits=(0.5, 20.0), params=crane_env.CraneParams(rope_length=5.7))
    with pytest.raises(ValueError, match="pendulum_length_offset"):
        env.reset(seed=0, options={"rope_length": 0.7, "pendulum_length_offset": -5.0})
