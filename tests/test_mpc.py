"""The model-predictive controller (agents/control/mpc.py): its prediction model against closed forms, its
real-time iteration against IPOPT, its state estimate against the truth, and the moves it makes on the ideal and
the field crane.  Needs the optional extra ``mpc`` (casadi): ``pip install -e .[mpc]``."""

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import crane_env  # noqa: F401  (registers the env ids)
from agents.control.estimation import FieldEstimator
from agents.control.mpc import (
    ESTIMATE_NAMES,
    LatencyKalmanEstimator,
    MPCController,
    drive_coefficients,
    hoist_forecast,
    stage_step,
)
from agents.control.mpc_time import TimeOptimalPlanner

G = 9.81


def _rollout(u, h, n, time_constant, length=5.7, state=(0.0, 0.0, 0.0, 0.0, 0.0)):
    """Model states after each of ``n`` stages of length ``h`` under the constant command ``u``."""
    coef = tuple(float(c) for c in drive_coefficients(h, time_constant))
    out, s = [], state
    for _ in range(n):
        s = stage_step(s, u, h, coef, (length, 0.0, 0.0), G, lib=math)
        out.append(s)
    return np.array(out)


@pytest.mark.parametrize("time_constant", [0.0, 0.1, 0.37])
@pytest.mark.parametrize("h", [0.1, 0.4])
def test_drive_and_trolley_follow_the_closed_form_step_response(time_constant, h):
    """a(t) = a0 (1 - exp(-t / T)), v = a0 [t - T (1 - exp(-t / T))], x = a0 [t^2 / 2 - T t + T^2 (1 - exp(-t / T))]
    (docs/field_conditions.md section 2, without the dead time), to rounding for any stage length."""
    a0, n = 0.5, 30
    states = _rollout(a0, h, n, time_constant)
    t = h * np.arange(1, n + 1)
    decay = np.exp(-t / time_constant) if time_constant > 0 else np.zeros_like(t)
    tc = time_constant
    np.testing.assert_allclose(states[:, 2], a0 * (1.0 - decay), atol=1e-12)
    np.testing.assert_allclose(states[:, 1], a0 * (t - tc * (1.0 - decay)), atol=1e-12)
    np.testing.assert_allclose(states[:, 0], a0 * (0.5 * t * t - tc * t + tc * tc * (1.0 - decay)), atol=1e-11)


@pytest.mark.parametrize("time_constant", [0.0, 0.3])
def test_swing_follows_the_small_angle_closed_form(time_constant):
    """Under a(t) = a0 (1 - exp(-t / T)) from rest, the linearised pendulum l theta'' + g theta = -a gives
    theta = -(a0 / g)(1 - cos w t) + (a0 / l) / (w^2 + T^-2) [exp(-t / T) - cos w t + sin(w t) / (w T)]
    (w^2 = g / l).  a0 is small (theta ~ 1e-5 rad), so the model's sin and cos are the linear terms; 0.1 s
    stages over 20 s (four swing periods) agree to 1e-4 of the amplitude."""
    a0, length, h, n = 1e-4, 5.7, 0.1, 200
    states = _rollout(a0, h, n, time_constant, length)
    t = h * np.arange(1, n + 1)
    w = math.sqrt(G / length)
    theta = -(a0 / G) * (1.0 - np.cos(w * t))
    if time_constant > 0:
        k = (a0 / length) / (w * w + time_constant ** -2)
        theta += k * (np.exp(-t / time_constant) - np.cos(w * t) + np.sin(w * t) / (w * time_constant))
    amplitude = 2.0 * a0 / G
    assert np.max(np.abs(states[:, 3] - theta)) < 1e-4 * amplitude


def test_hoist_forecast_is_the_trapezoid_to_the_target():
    """From rest: the fastest rest-to-rest move (speed limit 0.15 m/s, acceleration 0.2 m/s^2); from a state on
    the way the rest of the same move; it ends at the target, at rest."""
    vmax, amax, start, target = 0.15, 0.2, 5.0, 8.0
    t = np.linspace(0.0, 30.0, 301)
    length, rate = hoist_forecast(start, 0.0, target, vmax, amax, t)
    ramp = vmax / amax
    cruise = (target - start) / vmax - ramp
    expected = np.where(t < ramp, start + 0.5 * amax * t ** 2,
                        np.where(t < ramp + cruise, start + 0.5 * vmax * ramp + vmax * (t - ramp),
                                 target - 0.5 * amax * np.clip(2 * ramp + cruise - t, 0.0, None) ** 2))
    np.testing.assert_allclose(length, expected, atol=1e-12)
    assert np.max(rate) == pytest.approx(vmax) and rate[-1] == 0.0
    mid = 100  # 10 s in: cruising
    later, _ = hoist_forecast(length[mid], rate[mid], target, vmax, amax, t[mid:] - t[mid])
    np.testing.assert_allclose(later, length[mid:], atol=1e-12)


def test_the_package_imports_without_casadi_and_the_controller_says_how_to_install_it():
    code = (
        "import sys\n"
        "import gymnasium as gym\n"
        "import crane_env, agents, agents.control.mpc as mpc\n"
        "assert 'casadi' not in sys.modules, 'importing agents.control.mpc imported casadi'\n"
        "sys.modules['casadi'] = None  # as if it were not installed\n"
        "try:\n"
        "    mpc.MPCController(env=gym.make('LadleCrane-v0'))\n"
        "except ImportError as exc:\n"
        "    print('ImportError:', exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "ImportError:" in out.stdout and "pip install -e .[mpc]" in out.stdout


def test_arguments_are_checked():
    env = gym.make("LadleCrane-v0")
    with pytest.raises(ValueError, match="env="):
        MPCController()
    with pytest.raises(ValueError, match="hoist_control"):
        MPCController(env=gym.make("LadleCrane-v0", hoist_control=True))
    with pytest.raises(ValueError, match="solver"):
        MPCController(env=env, solver="snopt")
    with pytest.raises(ValueError, match="unknown"):
        MPCController(env=env, weights={"swingg": 1.0})
    with pytest.raises(ValueError, match="stage_steps"):
        MPCController(env=env, stage_steps=(1, 0, 2))
    with pytest.raises(ValueError, match="planner"):
        MPCController(env=env, planner="fastest")
    with pytest.raises(ValueError, match="estimator"):
        MPCController(env=env, estimator="kalman")
    with pytest.raises(ValueError, match="hold_exit"):
        MPCController(env=env, hold_enter=0.1, hold_exit=0.05)
    with pytest.raises(ValueError, match="FieldEstimator"):
        MPCController(env=env, estimator=FieldEstimator(gym.make("LadleCraneField-v0").unwrapped.config))


def test_one_gauss_newton_step_per_control_step_lands_on_the_converged_plan():
    """The real-time iteration (one quadratic program per step, from the previous plan shifted) against IPOPT
    solving the same nonlinear program to convergence, along a move with swing: the first commands (the only ones
    applied) agree to 0.02 m/s^2, and iterating the Gauss-Newton steps converges to IPOPT's plan (1e-5 m/s^2)."""
    env = gym.make("LadleCrane-v0", initial_swing_angle=0.05)
    rti = MPCController(env=env, planner="receding", hold=False)  # the receding-horizon QP on every step
    nlp = MPCController(env=env, solver="ipopt", planner="receding", hold=False)
    obs, _ = env.reset(seed=0)
    worst = 0.0
    for k in range(60):
        action, _ = rti.predict(obs)
        params, plan = rti._params[0], rti._plans[0]
        if k % 10 == 9:
            converged, _, _, ok = nlp._optimise(plan, params)
            assert ok
            worst = max(worst, abs(converged[0] - plan[0]))
            iterate = plan
            for _ in range(25):
                iterate, _, _, ok = rti._optimise(iterate, params)
                assert ok
            np.testing.assert_allclose(iterate, converged, atol=1e-5)
        obs, *_ = env.step(action)
    assert worst < 0.02


def _run(env, ctrl, seed, steps, options=None):
    obs, info = env.reset(seed=seed, options=options)
    infos, actions = [info], []
    for _ in range(steps):
        action, _ = ctrl.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        actions.append(float(action[0]))
        if terminated or truncated:
            break
    return infos, np.array(actions)


def test_ideal_crane_nominal_move_is_fast_still_and_within_the_limits():
    """LadleCrane-v0's nominal move (24 m; the rigid trolley at a_max 0.5 m/s^2 and v_max 1.2 m/s needs 22.4 s):
    delivered within 2 s of that, the payload left with under 0.01 rad of swing for the 15 s after, and the trolley
    never beyond a_max or v_max."""
    env = gym.make("LadleCrane-v0", terminate_on_delivery=False, episode_time_limit=40.0, max_episode_steps=400)
    ctrl = MPCController(env=env)
    infos, actions = _run(env, ctrl, 0, 400)
    t = np.array([i["time"] for i in infos])
    delivered = next(k for k, i in enumerate(infos) if i["delivered"])
    assert t[delivered] <= 22.4 + 2.0
    after = t >= t[delivered]
    assert np.max(np.abs([i["swing_angle"] for i in infos])[after]) < 0.01
    assert t[-1] >= t[delivered] + 15.0
    assert np.max(np.abs([i["trolley_acceleration"] for i in infos])) <= 0.5 + 1e-9
    assert np.max(np.abs([i["trolley_velocity"] for i in infos])) <= 1.2 + 1e-9
    assert np.max(np.abs(actions)) <= 1.0
    assert ctrl.solve_failures == 0 and len(ctrl.solve_times) == len(actions)


@pytest.mark.parametrize("seed", [1000000, 1000001, 1000002])
def test_field_crane_delivers(seed):
    """LadleCraneField-v0 (drive dead time and lag, camera latency, noise, unknown length offset, hoisting,
    knocks): the move is delivered well within the 120 s episode."""
    env = gym.make("LadleCraneField-v0")
    infos, _ = _run(env, MPCController(env=env), seed, 1200)
    assert infos[-1]["delivered"] and infos[-1]["time"] < 40.0


def test_estimate_beats_the_delayed_noisy_camera():
    """On a field move (camera 0.1 s late, 25 Hz, 0.0035 rad and 0.01 rad/s noise; unknown length offset), the
    built-in estimate of the swing at the control instant is at least 3 times closer to the truth than the camera
    reading, and its pendulum length ends within 0.1 m of the true one."""
    env = gym.make("LadleCraneField-v0", terminate_on_delivery=False, episode_time_limit=30.0, max_episode_steps=300)
    ctrl = MPCController(env=env)
    obs, info = env.reset(seed=1000003, options={"knocks": []})
    est_err, cam_err = [], []
    for _ in range(300):
        action, _ = ctrl.predict(obs)
        est = ctrl.last_estimate
        camera = ctrl.decode(obs[None])
        est_err.append([est["swing_angle"][0] - info["swing_angle"], est["swing_rate"][0] - info["swing_rate"]])
        cam_err.append([camera["swing_angle"][0] - info["swing_angle"], camera["swing_rate"][0] - info["swing_rate"]])
        obs, _, _, _, info = env.step(action)
    rms_est = np.sqrt(np.mean(np.square(est_err), axis=0))
    rms_cam = np.sqrt(np.mean(np.square(cam_err), axis=0))
    assert np.all(rms_est < rms_cam / 3.0), (rms_est, rms_cam)
    assert abs(ctrl.last_estimate["pendulum_length"][0] - info["pendulum_length"]) < 0.1


class _RecordingEstimator:
    """An estimator of the documented protocol that delegates to the built-in one and records its calls."""

    def __init__(self, config, drop=None):
        self.inner = LatencyKalmanEstimator(config)  # the update(obs, last_action) protocol
        self.resets, self.updates, self.drop = [], 0, drop

    def reset(self, n):
        self.resets.append(n)
        self.inner.reset(n)

    def update(self, obs, last_action):
        self.updates += 1
        out = self.inner.update(obs, last_action)
        return {k: v for k, v in out.items() if k != self.drop}


def test_the_estimator_is_pluggable():
    env = gym.make("LadleCraneField-v0")
    est = _RecordingEstimator(env.unwrapped.config)
    ctrl = MPCController(env=env, estimator=est)
    obs, _ = env.reset(seed=1000004)
    for _ in range(5):
        action, _ = ctrl.predict(obs)
        obs, *_ = env.step(action)
    assert est.resets == [1] and est.updates == 5
    bad = MPCController(env=env, estimator=_RecordingEstimator(env.unwrapped.config, drop="drive_delay"))
    with pytest.raises(ValueError, match="drive_delay"):
        bad.predict(obs)
    assert set(ESTIMATE_NAMES) <= set(ctrl.last_estimate)


def test_rows_of_a_batch_are_independent_episodes():
    """A vector env's rows (each its own estimate, plan and commands) give the actions the single envs of the
    same seeds give, also when one row starts over (``episode_start``) while the other runs on."""
    from crane_env.envs.spec import FIELD_KWARGS
    from crane_env.envs.vector_env import LadleCraneVectorEnv

    venv = LadleCraneVectorEnv(2, **FIELD_KWARGS)
    batch = MPCController(env=venv)
    obs, _ = venv.reset(seed=1000005)
    singles = [gym.make("LadleCraneField-v0") for _ in range(2)]
    ctrls = [MPCController(env=e) for e in singles]
    single_obs = [e.reset(seed=1000005 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(single_obs))
    state = None
    for k in range(30):
        restart = k == 15
        action, state = batch.predict(obs, state, episode_start=np.array([k == 0, k == 0 or restart]))
        if restart:
            ctrls[1].reset()
        for i in range(2):
            single, _ = ctrls[i].predict(single_obs[i])
            np.testing.assert_allclose(action[i], single, atol=1e-6)
            single_obs[i] = singles[i].step(action[i])[0]
        obs = venv.step(action)[0]


def test_the_planner_finds_the_shortest_swing_free_move_of_its_model():
    """A 3 m move of a 7.8 m pendulum with a 0.3 s drive lag: the rigid trolley needs 4.9 s; the plan brings the
    linear model to rest at the target (within the band) in N periods, one period fewer is infeasible, N is
    within the physical limits (|u| <= a_max, |v| <= v_max along the way) and the swing makes it at least 1 s
    longer than the rigid move, at most 3 s."""
    pl = TimeOptimalPlanner(0.1, 0.5, 1.2, (0.0, 28.5), G, tolerance=0.005)
    n_max = 150
    a, b = pl.models(np.full(n_max, 7.8), np.zeros(n_max), 0.3)
    s0 = np.array([-3.0, 0.0, 0.0, 0.0, 0.0])
    n = pl.shortest(lambda k: pl.feasible(a, b, s0, k, 7.8), None, n_max, n_min=pl.rigid_periods(3.0) - 1)
    assert n is not None and not pl.feasible(a, b, s0, n - 1, 7.8)
    assert 4.9 + 1.0 <= n * 0.1 <= 4.9 + 3.0
    u = pl.smooth_plan(a, b, s0, n + 2, 7.8, 0.0)
    assert u is not None and np.all(np.abs(u) <= 0.5 + 1e-9)
    s = s0.copy()
    for k in range(n + 2):
        s = a[k] @ s + b[k] * u[k]
        assert abs(s[1]) <= 1.2 + 1e-6
    assert np.all(np.abs(s * [1, 1, 1, 7.8, 7.8]) <= 0.005 + 1e-6)


def test_the_planner_keeps_the_trolley_within_the_rails_when_told_the_target():
    """Parked at the rail end (the target, 26.25 m) with the payload swinging 0.05 rad: the fastest plan that
    stills it without the rails moves the trolley past the rail; with ``target=`` every checkpoint's position
    stays within the rail, and the plan still ends in the band, no sooner than the free one."""
    rail = 26.25
    pl = TimeOptimalPlanner(0.1, 0.5, 1.2, (2.25, rail), G, tolerance=0.005)
    n_max = 150
    a, b = pl.models(np.full(n_max, 6.0), np.zeros(n_max), 0.3)
    s0 = np.array([0.0, 0.0, 0.0, 0.05, 0.0])

    def run(u, m):
        s, x = s0.copy(), []
        for k in range(m):
            s = a[k] @ s + b[k] * u[k]
            x.append(s[0] + rail)
        return np.array(x), s

    free = pl.shortest(lambda k: pl.feasible(a, b, s0, k, 6.0), None, n_max)
    railed = pl.shortest(lambda k: pl.feasible(a, b, s0, k, 6.0, target=rail), None, n_max)
    assert free is not None and railed is not None and railed >= free
    x_free, _ = run(pl.smooth_plan(a, b, s0, free + 2, 6.0, 0.0), free + 2)
    assert x_free.max() > rail + 0.01
    u = pl.smooth_plan(a, b, s0, railed + 2, 6.0, 0.0, target=rail)
    _, checks, _, _ = pl.condensed(a, b, s0, railed + 2)
    x, end = run(u, railed + 2)
    assert np.all(x[checks - 1] <= rail + 1e-3 + 1e-9)
    assert np.all(np.abs(end * [1, 1, 1, 6.0, 6.0]) <= 0.005 + 1e-6)


def test_the_field_estimator_identifies_the_drive_and_the_length_for_the_plan():
    """On a field move with a slow drive (0.2 s dead time, 0.5 s lag) and a 2.5 m length offset, the default
    estimate (FieldEstimator) identifies the dead time within 0.03 s, the lag within 0.1 s and the pendulum
    length within 0.15 m, and the plan starts one identified dead time ahead."""
    env = gym.make("LadleCraneField-v0", knock_rate=0.0)
    ctrl = MPCController(env=env)
    assert isinstance(ctrl.estimator, FieldEstimator) and ctrl.planner is not None
    obs, info = env.reset(seed=1000006, options={"drive_delay": 0.2, "drive_time_constant": 0.5,
                                                  "pendulum_length_offset": 2.5, "start": 5.0, "target": 20.0})
    for _ in range(150):
        action, _ = ctrl.predict(obs)
        obs, _, _, _, info = env.step(action)
    est = ctrl.last_estimate
    assert abs(est["drive_delay"][0] - 0.2) < 0.03
    assert abs(est["drive_time_constant"][0] - 0.5) < 0.1
    assert abs(est["pendulum_length"][0] - info["pendulum_length"]) < 0.15
    assert abs(ctrl._delays[0] - 0.2) < 0.03


def test_after_delivery_the_hold_keeps_the_payload_still_without_chatter():
    """A field move without knocks or hoisting: done (trolley and payload within 0.02 m of the target and slower
    than 0.02 m/s, the benchmark's test on the true state) from before 25 s to the end of a 60 s episode (the
    benchmark's done time; the hold's gentle LQR on the estimate, not a re-plan on every noisy sample), with little command
    activity: total variation under 1.5 m/s^2 over the last 30 s (sensor noise alone; the receding MPC without
    the hold chattered at tens of m/s^2 per episode)."""
    from agents.evaluation.done import done_mask, done_time, payload_speed

    env = gym.make("LadleCraneField-v0", knock_rate=0.0, terminate_on_delivery=False, episode_time_limit=60.0,
                   max_episode_steps=600)
    ctrl = MPCController(env=env)
    options = {"start": 8.0, "target": 20.0, "rope_length": 6.0, "target_rope_length": 6.0}
    infos, actions = _run(env, ctrl, 1000007, 600, options=options)
    get = {k: np.array([i[k] for i in infos]) for k in ("time", "trolley_position", "trolley_velocity",
                                                       "payload_position", "swing_angle", "swing_rate",
                                                       "pendulum_length")}
    speed = payload_speed(get["trolley_velocity"], get["swing_angle"], get["swing_rate"], get["pendulum_length"])
    done = done_mask(20.0, get["trolley_position"], get["trolley_velocity"], get["payload_position"], speed)
    assert done_time(get["time"], done) < 25.0  # nan (never done to the end) fails too
    tail = actions[-300:] * 0.5
    assert np.abs(np.diff(tail)).sum() < 1.5
    assert ctrl.holding[0]
