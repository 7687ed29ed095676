"""Each classical controller's defining property, in LadleCrane-v0 itself."""

import math

import gymnasium as gym
import numpy as np
import pytest

import crane_env  # noqa: F401  (registers the env ids)
from agents import LQRController, ShapedController, TrapezoidController, ZeroController, paper_profiles
from agents.control.controllers import baseline_controllers, decode_observation
from crane_env import LadleCraneEnv
from agents.evaluation.metrics import episode_metrics
from agents.evaluation.runner import run_episode
from agents.evaluation.scenarios import NOMINAL
from crane_env.physics.profiles import residual_vibration


def _run_control_rate(ctrl, steps, **env_kw):
    """Run at the env's own control rate; return the infos (reset info first)."""
    env = LadleCraneEnv(terminate_on_delivery=False, **env_kw)
    obs, info = env.reset()
    infos = [info]
    state = None
    for k in range(steps):
        action, state = ctrl.predict(obs, state, episode_start=np.array([k == 0]))
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        assert not terminated
    return infos


@pytest.mark.parametrize("v_max", [0.4, 0.8, 1.2])
def test_paper_trapezoid_delivers_at_its_specified_max_speed(v_max):
    ctrl = paper_profiles()[f"trapezoid_{v_max:g}"]
    duration = 24.0 / v_max + 5.0  # 2.25 -> 26.25 m, 5 s ramps
    infos = _run_control_rate(ctrl, int(round(duration / 0.1)) + 20)
    v = np.array([i["trolley_velocity"] for i in infos])
    x = np.array([i["trolley_position"] for i in infos])
    assert abs(np.max(np.abs(v)) - v_max) < 1e-6
    assert abs(x[-1] - 26.25) < 1e-4  # the obs is float32: 24 m known to ~2e-6 m
    assert abs(v[-1]) < 1e-6  # float32 actions
    # The trolley's speed equals the profile's at every control instant.
    t = np.array([i["time"] for i in infos])
    profile = ctrl.plan(2.25, 26.25)
    assert np.max(np.abs(v - profile.velocity(t))) < 1e-5


def test_user_trapezoid_with_corners_off_the_control_grid_still_delivers():
    ctrl = TrapezoidController(v_max=1.0, accel_time=3.33, decel_time=4.17)
    infos = _run_control_rate(ctrl, 300, target=17.33)
    v = np.array([i["trolley_velocity"] for i in infos])
    assert abs(np.max(np.abs(v)) - 1.0) < 1e-6
    assert abs(infos[-1]["trolley_position"] - 17.33) < 2e-3  # bound: a dt^2 / 8 per corner
    assert abs(v[-1]) < 1e-6  # float32 actions


def test_trapezoid_moves_backwards_too():
    ctrl = TrapezoidController(v_max=0.8, accel_time=4.0)
    infos = _run_control_rate(ctrl, 300, start=20.0, target=6.0)
    v = np.array([i["trolley_velocity"] for i in infos])
    assert abs(np.min(v) + 0.8) < 1e-6 and abs(infos[-1]["trolley_position"] - 6.0) < 1e-3


def test_shaped_move_onto_the_rail_end_stops_there_with_a_fine_physics_step():
    # With 2 ms substeps the rail-end brake can stop the trolley just before the plan ends; the controller
    # must not then drive it back with the rest of the planned deceleration (it did: 13 mm back after 90 s).
    # Within the control interval where the brake acts, the held command may still move it back ~0.01 mm.
    hist, failure = run_episode(ShapedController("zvd"), NOMINAL, physics_dt=0.002, horizon=45.0)
    assert failure is None
    assert abs(hist.trolley_position[-1] - 26.25) < 1e-4 and abs(hist.trolley_velocity[-1]) < 1e-9
    assert np.min(hist.trolley_velocity) > -1e-3


def test_trapezoid_refuses_what_the_env_cannot_do():
    with pytest.raises(ValueError, match="accel_time"):
        TrapezoidController(v_max=1.2, accel_time=2.0)  # 0.6 m/s^2 > a_max 0.5
    with pytest.raises(ValueError, match="v_max"):
        TrapezoidController(v_max=1.5, accel_time=5.0)
    with pytest.raises(ValueError, match="decel_time"):
        TrapezoidController(v_max=1.0, accel_time=5.0, decel_time=1.0)
    # ... unless the env allows it
    TrapezoidController(v_max=1.5, accel_time=2.0, max_speed=2.0, max_acceleration=1.0)


def _residual_amplitude(ctrl, rope_length):
    hist, failure = run_episode(ctrl, dict(NOMINAL, rope_length=rope_length), physics_dt=0.02, horizon=50.0)
    assert failure is None
    return episode_metrics(hist)["residual_swing_amplitude"]


def test_zv_leaves_near_zero_residual_swing_at_its_design_frequency():
    # A 2 s ramp (much shorter than the 4.8 s swing period) swings the payload hard: 6.6 deg left unshaped.
    unshaped = _residual_amplitude(TrapezoidController(0.8, 2.0), 5.7)
    zv = _residual_amplitude(ShapedController("zv", 0.8, 2.0, design_rope_length=5.7), 5.7)
    assert unshaped > 5.0
    assert zv < 1e-3 * unshaped


def test_zvd_stays_low_over_a_band_of_rope_lengths_where_zv_does_not():
    base = _residual_amplitude(TrapezoidController(0.8, 2.0), 5.7)
    zvd = ShapedController("zvd", 0.8, 2.0, design_rope_length=5.7)
    zv = ShapedController("zv", 0.8, 2.0, design_rope_length=5.7)
    limit = 0.025 * base  # ZVD's theoretical residual at +-20 % rope length is 1.9 % and 3.4 %
    for factor in (0.8, 0.9, 1.0, 1.1, 1.2):
        assert _residual_amplitude(zvd, 5.7 * factor) < limit, factor
    assert _residual_amplitude(zv, 5.7 * 1.2) > 4 * limit


def test_shaper_residual_follows_the_theoretical_vibration_ratio():
    # Linear superposition: shaped residual = V(omega_true) x unshaped residual, for a clear mistuning.
    lp = 5.7 * 1.2
    unshaped = _residual_amplitude(TrapezoidController(0.8, 2.0), lp)
    for name in ("zv", "zvd", "ei"):
        ctrl = ShapedController(name, 0.8, 2.0, design_rope_length=5.7)
        amps, times = ctrl.shaper_impulses(5.7)
        ratio = residual_vibration(amps, times, math.sqrt(9.81 / lp))
        assert _residual_amplitude(ctrl, lp) == pytest.approx(ratio * unshaped, rel=0.1), name


def test_shaper_reads_the_rope_length_from_the_observation_when_not_told():
    # An 11 m rope: the unshaped 2 s ramp leaves 7.6 deg, the ZV shaper tuned for 5.7 m still 3.2 deg.
    told = _residual_amplitude(ShapedController("zv", 0.8, 2.0), 11.0)
    wrong = _residual_amplitude(ShapedController("zv", 0.8, 2.0, design_rope_length=5.7), 11.0)
    assert told < 0.01 and wrong > 100 * told


def test_lqr_stabilises_an_initial_swing_where_doing_nothing_does_not():
    theta0 = 0.05
    out = {}
    for name, ctrl in (("lqr", LQRController()), ("zero", ZeroController())):
        env = LadleCraneEnv(start=14.0, target=14.0, terminate_on_delivery=False)
        obs, info = env.reset(options={"initial_swing_angle": theta0})
        for _ in range(300):
            action, _ = ctrl.predict(obs)
            obs, _, _, _, info = env.step(action)
        omega = math.sqrt(9.81 / 5.7)
        out[name] = (math.hypot(info["swing_angle"], info["swing_rate"] / omega), info["trolley_position"])
    assert out["zero"][0] > 0.9 * theta0
    assert out["lqr"][0] < 0.01 * theta0
    assert abs(out["lqr"][1] - 14.0) < 0.02


@pytest.mark.parametrize("rope_length", [3.0, 5.7, 12.0])
def test_lqr_delivers_the_move_within_the_speed_limit(rope_length):
    env = gym.make("LadleCrane-v0")  # terminates on delivery (payload settled within 0.02 m)
    ctrl = LQRController(env=env)
    obs, info = env.reset(options={"rope_length": rope_length})
    vmax = 0.0
    for _ in range(900):
        action, _ = ctrl.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        vmax = max(vmax, abs(info["trolley_velocity"]))
        if terminated or truncated:
            break
    assert terminated and info["delivered"] and "physics_failure" not in info
    assert info["time"] < 40.0
    assert vmax <= 1.2 + 1e-12


def test_lqr_gain_depends_on_rope_length_and_is_stable():
    ctrl = LQRController()
    k3, k12 = ctrl.gain(3.0), ctrl.gain(12.0)
    assert not np.allclose(k3, k12)
    assert ctrl.gain(3.0) is k3  # cached
    for lp in (3.0, 5.7, 12.0):
        assert np.max(np.abs(ctrl.closed_loop_poles(lp))) < 1.0


def test_batch_predict_matches_single_predictions():
    env = LadleCraneEnv(**crane_env.RANDOMIZED_KWARGS)
    obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
    for ctrl in baseline_controllers():
        c = baseline_controllers([ctrl])[ctrl]
        batch, state = c.predict(obs)
        assert batch.shape == (4, 1) and batch.dtype == np.float32
        for i in range(4):
            single, _ = c.predict(obs[i])
            assert single.shape == (1,)
            assert single[0] == batch[i, 0], ctrl


def test_open_loop_state_restarts_on_episode_start():
    ctrl = TrapezoidController(1.2, 5.0)
    env = LadleCraneEnv()
    obs, _ = env.reset()
    a0, state = ctrl.predict(obs)
    for _ in range(60):
        _, state = ctrl.predict(obs, state)
    assert state[0, 0] == 61
    a1, state = ctrl.predict(obs, state, episode_start=np.array([True]))
    assert state[0, 0] == 1 and a1[0] == a0[0]


def test_decode_observation_inverts_the_env_scaling():
    env = LadleCraneEnv()
    obs, info = env.reset(options={"initial_swing_angle": 0.03, "rope_length": 8.0})
    for _ in range(20):
        obs, _, _, _, info = env.step(np.array([0.7], dtype=np.float32))
    d = decode_observation(obs)
    assert d["target_error"][0] == pytest.approx(info["target"] - info["trolley_position"], abs=1e-5)
    assert d["trolley_velocity"][0] == pytest.approx(info["trolley_velocity"], abs=1e-6)
    assert d["swing_angle"][0] == pytest.approx(info["swing_angle"], abs=1e-7)
    assert d["swing_rate"][0] == pytest.approx(info["swing_rate"], abs=1e-7)
    assert d["rope_length"][0] == pytest.approx(8.0, abs=1e-5)


def test_controllers_run_inside_sb3_evaluate_policy():
    from stable_baselines3.common.evaluation import evaluate_policy

    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make("LadleCrane-v0"))
    rewards, lengths = evaluate_policy(ShapedController("zv", env=env), env, n_eval_episodes=1,
                                       return_episode_rewards=True)
    # The ZV-shaped 1.2 m/s move ends with the payload settled at the target (terminated, not truncated).
    assert lengths[0] < 300 and np.isfinite(rewards[0])


# --- FastShapedController (the shortest shaped ramps within a_max) ------------------------------------------
def test_fastest_shaped_ramp_is_twice_as_steep_for_zv_when_its_impulses_do_not_overlap():
    from crane_env.physics.profiles import fastest_shaped_ramp_time, shaped_peak_fraction, zv_shaper, zvd_shaper

    omega = math.sqrt(9.81 / 5.7)  # half period 2.39 s > 1.2 s: the two copies of a 1.2 s ramp never overlap
    amps, times = zv_shaper(omega)
    assert shaped_peak_fraction(amps, times, 1.2) == pytest.approx(0.5)
    assert shaped_peak_fraction(amps, times, 3.0) == pytest.approx(1.0)  # overlapping copies add up
    assert fastest_shaped_ramp_time(amps, times, 1.2, 0.5) == pytest.approx(1.2)
    # ZVD (1/4, 1/2, 1/4): the largest amplitude sets the steepest ramp, 1.2 / 0.5 * 0.5 = 1.2 s
    amps, times = zvd_shaper(omega)
    assert fastest_shaped_ramp_time(amps, times, 1.2, 0.5) == pytest.approx(1.2)
    # A 1 m rope: half period 1.0 s < 1.2 s, the copies of a 1.2 s ramp overlap; no speed-up is possible
    amps, times = zv_shaper(math.sqrt(9.81 / 1.0))
    assert fastest_shaped_ramp_time(amps, times, 1.2, 0.5) == pytest.approx(2.4)


@pytest.mark.parametrize("rope_length", [3.0, 5.7, 12.0])
def test_fast_zv_is_faster_than_zv_within_a_max_and_leaves_as_little_swing(rope_length):
    from agents.control.controllers import FastShapedController

    env_kw = dict(control_dt=0.1, physics_dt=0.005, horizon=45.0)
    scen = dict(NOMINAL, rope_length=rope_length)
    fast_ctrl = FastShapedController("zv")
    fast, _ = run_episode(fast_ctrl, scen, **env_kw)
    slow, _ = run_episode(ShapedController("zv"), scen, **env_kw)
    trap, _ = run_episode(TrapezoidController(1.2, 5.0), scen, **env_kw)
    m_fast, m_slow, m_trap = (episode_metrics(h) for h in (fast, slow, trap))
    # never beyond the env's limits (the env would clip; the plan itself stays within them)
    assert np.max(np.abs(fast.trolley_acceleration)) <= 0.5 + 1e-9
    assert np.max(np.abs(fast.trolley_velocity)) <= 1.2 + 1e-9
    assert m_fast["final_position_error"] < 0.005
    assert m_fast["transfer_time"] < m_slow["transfer_time"] - 1.0
    assert m_fast["transfer_time"] < m_trap["transfer_time"] + 0.2  # 22.7 / 23.4 / 24.4 s vs 24.6 s
    assert m_fast["residual_swing"] < 0.1 * m_trap["residual_swing"]
    assert fast_ctrl.name == "zv_fast"
    assert fast_ctrl.ramp_time(rope_length) == pytest.approx(1.2)


def test_tracking_lqr_keeps_the_fast_plan_and_removes_an_initial_swing_the_plan_cannot():
    from agents.control.controllers import FastShapedController, TrackingLQRController

    env_kw = dict(control_dt=0.1, physics_dt=0.01, horizon=45.0)
    scen = dict(NOMINAL, rope_length=8.0, target=20.0, initial_swing_angle=0.04)
    m_track, m_plan, m_lqr = (episode_metrics(run_episode(c, scen, **env_kw)[0])
                              for c in (TrackingLQRController("zv"), FastShapedController("zv"), LQRController()))
    assert m_plan["residual_swing"] > 1.0  # open loop: the initial 2.3 deg swing stays
    assert m_track["residual_swing"] < 1e-3
    assert m_track["final_position_error"] < 0.002
    assert m_track["transfer_time"] < m_lqr["transfer_time"]  # and sooner than LQR alone
    # On the nominal move (payload at rest) it is the plan: as fast, as calm.
    m_track, m_plan = (episode_metrics(run_episode(c, NOMINAL, **env_kw)[0])
                       for c in (TrackingLQRController("zv"), FastShapedController("zv")))
    assert abs(m_track["transfer_time"] - m_plan["transfer_time"]) < 0.2
    assert m_track["residual_swing"] < 0.01
    ctrl = TrackingLQRController("zv")
    acc, states = ctrl.planned_states(24.0, 5.7)
    assert ctrl.name == "zv_fast_lqr" and np.max(np.abs(acc)) <= 0.5 + 1e-9
    assert abs(states[-1, 0]) < 1e-9 and abs(states[-1, 1]) < 1e-9 and np.max(np.abs(states[:, 2])) > 0.03


@pytest.mark.parametrize("name", ["zv_fast", "zv_fast_lqr", "trapezoid_1.2"])
def test_a_plain_predict_loop_keeps_the_plan_over_two_episodes(name):
    """``action, _ = ctrl.predict(obs)`` without state or episode_start, the usual SB3 loop: the controller keeps
    its own plan and sees the new episode after reset, with the actions of the loop that passes state back."""
    import gymnasium as gym

    def run(plain: bool):
        ctrl = baseline_controllers([name])[name]
        env = gym.make("LadleCrane-v0", terminate_on_delivery=False, episode_time_limit=40.0, max_episode_steps=400)
        actions, delivered = [], []
        for ep in range(2):
            obs, _ = env.reset(seed=ep, options={"target": 26.25 if ep == 0 else 14.0, "start": 2.25})
            state, start = None, True
            done = False
            while not done:
                if plain:
                    a, _ = ctrl.predict(obs)
                else:
                    a, state = ctrl.predict(obs, state=state, episode_start=np.array([start]))
                start = False
                actions.append(float(a[0]))
                obs, _, term, trunc, info = env.step(a)
                done = term or trunc
            delivered.append(info["delivered"])
        return np.array(actions), delivered

    plain, plain_delivered = run(True)
    sb3, sb3_delivered = run(False)
    np.testing.assert_array_equal(plain, sb3)
    assert plain_delivered == sb3_delivered
    if name != "trapezoid_1.2":  # the trapezoid leaves the payload swinging (never settled): same actions suffice
        assert plain_delivered == [True, True]


def test_reset_makes_a_plain_predict_start_a_new_plan():
    ctrl = baseline_controllers(["zv_fast"])["zv_fast"]
    env = LadleCraneEnv()
    obs, _ = env.reset(seed=0)
    first, _ = ctrl.predict(obs)
    for _ in range(3):
        a, _ = ctrl.predict(obs)  # same observation: the plan advances (no new episode is seen)
    assert ctrl._kept_state[0, 0] == 4.0
    ctrl.reset()
    again, _ = ctrl.predict(obs)
    assert ctrl._kept_state[0, 0] == 1.0
    np.testing.assert_array_equal(first, again)
