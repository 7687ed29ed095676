"""agents.evaluation.metrics on signals with known answers, the ISO 2631-1 W_k weighting against the standard's table,
and the two ways of building an episode history agreeing."""

import math

import numpy as np
import pytest
from scipy import signal

from crane_env import CraneParams, TrapezoidalProfile, simulate
from agents.evaluation.metrics import (
    EpisodeHistory,
    control_effort,
    episode_metrics,
    history_from_infos,
    history_from_simulation,
    iso_weighted_rms,
    residual_rms,
    settle_time,
    time_rms,
    wk_gain,
    wk_weighting_sos,
)


# ISO 2631-1:1997 Table 3, W_k weighting factors (x 1000 in the standard) at the one-third-octave band centres.
ISO_WK_TABLE = {0.5: 0.418, 0.63: 0.459, 0.8: 0.477, 1.0: 0.482, 1.25: 0.484, 1.6: 0.494, 2.0: 0.531,
                2.5: 0.631, 3.15: 0.804, 4.0: 0.967, 5.0: 1.039, 6.3: 1.054, 8.0: 1.036, 10.0: 0.988,
                12.5: 0.902, 16.0: 0.768, 20.0: 0.636, 25.0: 0.513, 31.5: 0.405, 40.0: 0.314, 50.0: 0.246,
                63.0: 0.186, 80.0: 0.132}


def test_wk_analogue_gain_matches_the_iso_table():
    # The table rounds to three significant digits (<= 0.12 % here): 0.5 % tolerance.
    f = np.array(list(ISO_WK_TABLE))
    assert wk_gain(f) == pytest.approx(np.array(list(ISO_WK_TABLE.values())), rel=5e-3)


def test_wk_peaks_near_6_hz_and_falls_off_outside_the_band():
    f = np.logspace(-1, 2.5, 2000)
    g = wk_gain(f)
    assert 5.0 < f[np.argmax(g)] < 7.5 and 1.05 < g.max() < 1.06
    assert wk_gain(0.05) < 0.02 and wk_gain(300.0) < 0.01


def test_digital_wk_follows_the_analogue_weighting():
    # Bilinear transform without prewarping: frequency warping grows towards Nyquist.
    fs = 500.0
    f = np.array([0.5, 1.0, 2.0, 4.0, 6.3, 8.0, 16.0, 31.5])
    _, h = signal.sosfreqz(wk_weighting_sos(fs), worN=f, fs=fs)
    err = np.abs(h) / wk_gain(f) - 1.0
    assert np.all(np.abs(err[f <= 16.0]) < 3e-3)
    assert abs(err[-1]) < 0.02
    _, h = signal.sosfreqz(wk_weighting_sos(5000.0), worN=f, fs=5000.0)
    assert np.abs(h) == pytest.approx(wk_gain(f), rel=2e-4)


@pytest.mark.parametrize("f0", [1.0, 6.3, 16.0])
def test_iso_weighted_rms_of_a_sine_is_its_rms_times_the_weighting(f0):
    fs = 1000.0
    t = np.arange(0.0, 60.0, 1.0 / fs)
    a = 0.3 * np.sin(2.0 * math.pi * f0 * t)
    expected = 0.3 / math.sqrt(2.0) * float(wk_gain(f0))
    assert iso_weighted_rms(t, a) == pytest.approx(expected, rel=5e-3)  # start-up transient of the filter


def test_iso_weighted_rms_needs_uniform_sampling():
    t = np.cumsum(np.r_[0.0, np.full(99, 0.01), np.full(100, 0.02)])
    with pytest.raises(ValueError, match="uniformly"):
        iso_weighted_rms(t, np.sin(t))


def test_rms_of_a_sine_over_whole_periods():
    t = np.linspace(0.0, 10.0, 10001)
    assert time_rms(t, 2.0 * np.sin(2.0 * math.pi * 0.5 * t)) == pytest.approx(math.sqrt(2.0), rel=1e-6)
    # residual window: only the last 5 s count
    x = np.where(t >= 5.0, np.sin(2.0 * math.pi * t), 0.0)
    assert residual_rms(t, x, 5.0) == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-3)
    with pytest.raises(ValueError, match="shorter"):
        residual_rms(t, x, 20.0)


def test_settle_time_of_a_first_order_step():
    tau = 2.0
    t = np.linspace(0.0, 30.0, 30001)
    x = 1.0 - np.exp(-t / tau)
    # |x - 1| <= 0.02  <=>  t >= tau ln 50
    assert settle_time(t, x, 1.0, 0.02) == pytest.approx(tau * math.log(50.0), abs=2e-3)


def test_settle_time_counts_only_the_final_entry_into_the_band():
    t = np.linspace(0.0, 10.0, 1001)
    x = np.where(t < 2.0, 0.0, 1.0)
    x[(t > 5.0) & (t < 6.0)] = 1.5  # leaves the band again
    assert settle_time(t, x, 1.0, 0.02) == pytest.approx(6.0, abs=0.011)
    x[-1] = 1.5
    assert math.isnan(settle_time(t, x, 1.0, 0.02))
    assert settle_time(t, np.ones_like(t), 1.0, 0.02) == 0.0


def test_control_effort_of_a_bang_bang_move():
    t = np.linspace(0.0, 8.0, 801)
    a = np.zeros_like(t)
    a[1:] = np.where(t[1:] <= 2.0, 0.5, np.where(t[1:] <= 4.0, -0.5, 0.0))  # a[k] acts over (t[k-1], t[k]]
    effort, rms = control_effort(t, a)
    assert effort == pytest.approx(2.0, rel=1e-9)
    assert rms == pytest.approx(0.5 * math.sqrt(4.0 / 8.0), rel=1e-9)


def _synthetic_history(**over):
    t = np.linspace(0.0, 20.0, 2001)
    z = np.zeros_like(t)
    kw = dict(t=t, trolley_position=np.full_like(t, 5.0), trolley_velocity=z, trolley_acceleration=z,
              swing_angle=0.01 * np.sin(2.0 * t), swing_rate=0.02 * np.cos(2.0 * t), payload_position=z + 5.0,
              midspan_deflection=z + 0.03, quasi_static_deflection=z + 0.03, cabin_acceleration=z, target=5.0,
              rope_length=9.81 / 4.0)
    kw.update(over)
    return EpisodeHistory(**kw)


def test_episode_metrics_on_a_free_swing():
    m = episode_metrics(_synthetic_history())
    assert m["transfer_time"] == 0.0 and m["final_position_error"] == 0.0
    assert m["peak_swing"] == pytest.approx(math.degrees(0.01), rel=1e-4)
    # omega = sqrt(g / l) = 2 rad/s: the amplitude sqrt(theta^2 + (theta'/omega)^2) is exactly 0.01 rad.
    assert m["residual_swing_amplitude"] == pytest.approx(math.degrees(0.01), rel=1e-9)
    assert m["residual_swing"] == pytest.approx(math.degrees(0.01) / math.sqrt(2.0), rel=0.03)  # 5 s != k T
    assert m["dynamic_midspan_deflection"] == 0.0 and m["peak_midspan_deflection"] == pytest.approx(30.0)


def test_episode_history_rejects_bad_input():
    with pytest.raises(ValueError, match="trolley_position"):
        _synthetic_history(trolley_position=np.zeros(5))
    with pytest.raises(ValueError, match="increasing"):
        _synthetic_history(t=np.r_[np.linspace(0.0, 20.0, 2000), 19.0])


def test_env_infos_and_simulate_give_the_same_metrics():
    """The env's per-physics-step infos and simulate() of the same trapezoid are the same physics."""
    from agents import TrapezoidController
    from agents.evaluation.runner import run_episode
    from agents.evaluation.scenarios import NOMINAL

    h_env, failure = run_episode(TrapezoidController(1.2, 5.0), NOMINAL, physics_dt=0.02, horizon=40.0)
    assert failure is None
    r = simulate(CraneParams(), TrapezoidalProfile(2.25, 26.25, 1.2, 5.0), t_end=40.0, dt=0.02)
    h_sim = history_from_simulation(r, target=26.25)
    m_env, m_sim = episode_metrics(h_env), episode_metrics(h_sim)
    for key in m_env:  # the controller plans from a float32 observation: ~1e-6 relative differences
        assert m_env[key] == pytest.approx(m_sim[key], rel=1e-3, abs=1e-5), key
    assert m_sim["transfer_time"] == pytest.approx(24.6, abs=0.05)
    assert m_sim["peak_trolley_speed"] == pytest.approx(1.2)


def test_history_from_infos_reads_an_env_run():
    from crane_env import LadleCraneEnv

    env = LadleCraneEnv(terminate_on_delivery=False)
    _, info = env.reset()
    infos = [info]
    for _ in range(100):
        infos.append(env.step(np.array([0.5], dtype=np.float32))[4])
    h = history_from_infos(infos)
    assert h.t[-1] == pytest.approx(10.0) and h.target == 26.25
    # 0.5 m/s^2 from rest for 10 s ... capped by the 1.2 m/s speed limit after 2.4 s
    assert h.trolley_velocity[-1] == pytest.approx(1.2)
    effort, _ = control_effort(h.t, h.trolley_acceleration)
    assert effort == pytest.approx(1.2, rel=1e-9)
    with pytest.raises(ValueError, match="lack"):
        history_from_infos([{"time": 0.0}, {"time": 0.1}])


def test_history_from_simulation_quasi_static_deflection_is_the_params_one():
    """history_from_simulation takes the quasi-static deflection from CraneParams.static_midspan_deflection: at
    each sample the static deflection with the trolley there, and at rest (t = 0) the deflection itself."""
    p = CraneParams(n_modes=3, rope_length=6.0)
    r = simulate(p, TrapezoidalProfile(4.0, 20.0, 1.0, 3.0), t_end=20.0, dt=0.02)
    h = history_from_simulation(r)
    assert h.quasi_static_deflection.shape == h.t.shape
    for k in (0, len(h.t) // 3, len(h.t) - 1):
        assert h.quasi_static_deflection[k] == pytest.approx(
            p.static_midspan_deflection(float(r.trolley_position[k])), rel=1e-13)
    assert h.quasi_static_deflection[0] == pytest.approx(r.midspan_deflection[0], rel=1e-12)
    assert np.ptp(h.quasi_static_deflection) > 1e-3  # it follows the trolley along the beam
