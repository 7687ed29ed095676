"""Trolley profiles and input shapers: kinematics checked by independent integration/differentiation and closed
forms; shapers against the impulse-response definition of residual vibration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from crane_env import (
    ConstantSpeedProfile,
    CraneParams,
    ShapedProfile,
    StationaryProfile,
    TrapezoidalProfile,
    ei_shaper,
    simulate,
    zv_shaper,
    zvd_shaper,
)
from crane_env.physics.profiles import SHAPERS, residual_vibration

PAPER = dict(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)


def check_kinematics(prof, t_end, dt=1e-4):
    """position' = velocity and velocity' = acceleration, by independent numerical integration."""
    t = np.arange(0.0, t_end + dt / 2, dt)
    x, v, a = prof.position(t), prof.velocity(t), prof.acceleration(t)
    np.testing.assert_allclose(x[0] + cumulative_trapezoid(v, t, initial=0.0), x, rtol=0, atol=1e-8)
    # each jump of the acceleration costs the trapezoid rule up to |jump| dt / 2
    jumps = np.abs(np.diff(a)).sum()
    np.testing.assert_allclose(v[0] + cumulative_trapezoid(a, t, initial=0.0), v, rtol=0, atol=jumps * dt + 1e-12)
    return t, x, v, a


# ------------------------------------------------------------------------------------------------------------
# TrapezoidalProfile
# ------------------------------------------------------------------------------------------------------------
def test_paper_trapezoid_phases():
    prof = TrapezoidalProfile(**PAPER)
    assert prof.decel_time == 5.0  # defaults to accel_time
    assert prof.peak_speed == 1.2
    assert prof.acceleration_rate == pytest.approx(0.24) and prof.deceleration_rate == pytest.approx(0.24)
    # 24 m: 3 m accelerating, 18 m cruising (15 s), 3 m braking
    assert prof.duration == pytest.approx(25.0)
    assert prof.velocity(2.5) == pytest.approx(0.6)
    assert prof.velocity(5.0) == pytest.approx(1.2)
    assert prof.velocity(12.0) == pytest.approx(1.2)
    assert prof.velocity(22.5) == pytest.approx(0.6)
    assert prof.position(5.0) == pytest.approx(2.25 + 3.0)
    assert prof.position(20.0) == pytest.approx(2.25 + 21.0)
    assert prof.acceleration(1.0) == pytest.approx(0.24) and prof.acceleration(10.0) == 0.0
    assert prof.acceleration(21.0) == pytest.approx(-0.24)
    # exact end, at rest, and it stays there
    for t in (25.0, 26.0, 1e3):
        assert prof.position(t) == 26.25 and prof.velocity(t) == 0.0 and prof.acceleration(t) == 0.0
    assert prof.position(0.0) == 2.25 and prof.velocity(0.0) == 0.0
    t, x, v, a = check_kinematics(prof, 30.0)
    assert v.max() == pytest.approx(1.2) and v.min() == 0.0
    assert np.all(np.diff(x) >= 0)


def test_vectorised_and_scalar_agree():
    prof = TrapezoidalProfile(**PAPER)
    t = np.linspace(-1, 30, 97)
    np.testing.assert_array_equal(prof.position(t), [prof.position(float(s)) for s in t])
    np.testing.assert_array_equal(prof.velocity(t), [prof.velocity(float(s)) for s in t])


def test_separate_deceleration_time_and_start_delay():
    prof = TrapezoidalProfile(start=0.0, end=10.0, v_max=1.0, accel_time=2.0, decel_time=4.0, t_start=1.5)
    assert prof.deceleration_rate == pytest.approx(0.25)
    # 1 m accelerating, 2 m braking, 7 m cruising at 1 m/s
    assert prof.duration == pytest.approx(1.5 + 2.0 + 7.0 + 4.0)
    assert prof.position(1.5) == 0.0 and prof.velocity(1.4) == 0.0
    assert prof.velocity(1.5 + 1.0) == pytest.approx(0.5)
    assert prof.velocity(1.5 + 9.0 + 2.0) == pytest.approx(0.5)
    assert prof.position(prof.duration) == 10.0
    check_kinematics(prof, 16.0)


def test_triangular_when_too_short_for_full_speed():
    # 1 m with 0.24 m/s^2 both ways: peak sqrt(a d) = sqrt(0.24), reached at half the distance
    prof = TrapezoidalProfile(start=5.0, end=6.0, v_max=1.2, accel_time=5.0)
    v_peak = math.sqrt(0.24 * 1.0)
    assert prof.peak_speed == pytest.approx(v_peak)
    assert prof.duration == pytest.approx(2 * v_peak / 0.24)
    t, x, v, a = check_kinematics(prof, 6.0)
    assert v.max() == pytest.approx(v_peak, rel=1e-4)
    assert prof.position(prof.duration / 2) == pytest.approx(5.5)
    assert prof.position(prof.duration) == 6.0
    # unequal rates: peak from d = v^2 / 2 (1/a + 1/b)
    tri = TrapezoidalProfile(start=0.0, end=1.0, v_max=2.0, accel_time=2.0, decel_time=4.0)
    assert tri.peak_speed == pytest.approx(math.sqrt(2.0 / (1 / 1.0 + 1 / 0.5)))
    assert tri.position(tri.duration) == 1.0
    check_kinematics(tri, tri.duration + 1)


def test_reverse_direction():
    fwd = TrapezoidalProfile(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)
    rev = TrapezoidalProfile(start=26.25, end=2.25, v_max=1.2, accel_time=5.0)
    assert rev.direction == -1.0
    t = np.linspace(0, 30, 301)
    np.testing.assert_allclose(rev.velocity(t), -fwd.velocity(t), atol=1e-15)
    np.testing.assert_allclose(rev.acceleration(t), -fwd.acceleration(t), atol=1e-15)
    np.testing.assert_allclose(rev.position(t) - 26.25, -(fwd.position(t) - 2.25), atol=1e-12)
    assert rev.position(25.0) == 2.25
    check_kinematics(rev, 27.0)


def test_zero_distance_stays_put():
    prof = TrapezoidalProfile(start=3.0, end=3.0, v_max=1.0, accel_time=1.0)
    t = np.linspace(0, 5, 11)
    assert np.all(prof.position(t) == 3.0) and np.all(prof.velocity(t) == 0.0)


@pytest.mark.parametrize("kwargs, field", [
    (dict(v_max=0.0), "v_max"), (dict(v_max=-1.0), "v_max"), (dict(accel_time=0.0), "accel_time"),
    (dict(decel_time=-1.0), "decel_time"), (dict(decel_time=0.0), "decel_time"), (dict(t_start=-0.1), "t_start"),
    (dict(start=float("nan")), "start"), (dict(end=float("inf")), "end"), (dict(v_max=float("nan")), "v_max"),
    (dict(accel_time=float("inf")), "accel_time"), (dict(decel_time=float("nan")), "decel_time"),
])
def test_trapezoid_validation(kwargs, field):
    args = dict(PAPER)
    args.update(kwargs)
    with pytest.raises(ValueError, match=f"TrapezoidalProfile.{field}"):
        TrapezoidalProfile(**args)


# ------------------------------------------------------------------------------------------------------------
# ConstantSpeed, Stationary
# ------------------------------------------------------------------------------------------------------------
def test_constant_speed_and_stationary():
    c = ConstantSpeedProfile(start=1.0, speed=3.34)
    t = np.linspace(0, 2, 5)
    np.testing.assert_allclose(c.position(t), 1.0 + 3.34 * t)
    np.testing.assert_array_equal(c.velocity(t), 3.34)
    np.testing.assert_array_equal(c.acceleration(t), 0.0)
    assert c.position(2.0) == pytest.approx(7.68)
    s = StationaryProfile(14.25)
    np.testing.assert_array_equal(s.position(t), 14.25)
    np.testing.assert_array_equal(s.velocity(t), 0.0)
    np.testing.assert_array_equal(s.acceleration(t), 0.0)
    assert s.position(0.0) == 14.25
    for bad in (dict(start=float("nan"), speed=1.0), dict(start=0.0, speed=float("inf"))):
        with pytest.raises(ValueError, match="ConstantSpeedProfile"):
            ConstantSpeedProfile(**bad)
    with pytest.raises(ValueError, match="StationaryProfile.position"):
        StationaryProfile(float("nan"))


# ------------------------------------------------------------------------------------------------------------
# Shapers
# ------------------------------------------------------------------------------------------------------------
def residual_from_impulses(amps, times, omega, zeta):
    """Residual vibration from the definition: the response of a damped oscillator to the impulse train, relative
    to its response to one unit impulse at the last time (sum of e^{-zeta w (t - t_k)} e^{i w_d (t - t_k)})."""
    wd = omega * math.sqrt(1 - zeta * zeta)
    tn = times[-1]
    s = np.sum(amps * np.exp(-zeta * omega * (tn - times)) * np.exp(-1j * wd * times))
    return abs(s) / np.sum(amps)


OMEGA = math.sqrt(9.81 / 5.7)


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.2])
def test_zv_and_zvd_cancel_vibration_at_the_design_frequency(zeta):
    for shaper in (zv_shaper, zvd_shaper):
        amps, times = shaper(OMEGA, zeta)
        assert amps.sum() == pytest.approx(1.0, abs=1e-15) and np.all(amps > 0)
        assert times[0] == 0.0
        half = math.pi / (OMEGA * math.sqrt(1 - zeta**2))  # half a damped period
        np.testing.assert_allclose(np.diff(times), half, rtol=1e-14)
        assert residual_from_impulses(amps, times, OMEGA, zeta) < 1e-14
        assert residual_vibration(amps, times, OMEGA, zeta) < 1e-14
        # ... but not at a different frequency
        assert residual_from_impulses(amps, times, 1.3 * OMEGA, zeta) > 0.01
    # an unshaped step leaves all the vibration
    assert residual_vibration([1.0], [0.0], OMEGA, zeta) == pytest.approx(1.0)


def test_residual_vibration_matches_definition_off_design():
    for name, shaper in SHAPERS.items():
        amps, times = shaper(OMEGA, 0.05)
        for w in np.linspace(0.3, 2.0, 18) * OMEGA:
            for z in (0.0, 0.05, 0.1):
                assert residual_vibration(amps, times, w, z) == pytest.approx(
                    residual_from_impulses(amps, times, w, z), rel=1e-12, abs=1e-15), (name, w, z)


def test_zvd_derivative_zero_at_design_frequency():
    amps, times = zvd_shaper(OMEGA, 0.0)
    zv_amps, zv_times = zv_shaper(OMEGA, 0.0)
    h = 1e-4 * OMEGA
    for a, t, flat in ((amps, times, True), (zv_amps, zv_times, False)):
        slope = (residual_from_impulses(a, t, OMEGA + h, 0.0) - residual_from_impulses(a, t, OMEGA - h, 0.0)) / (2 * h)
        growth = residual_from_impulses(a, t, OMEGA + h, 0.0) / h  # V(w + h) / h: finite at a simple zero
        if flat:
            assert abs(slope) * OMEGA < 1e-3 and growth * OMEGA < 1e-3  # double zero: V ~ (dw)^2
        else:
            assert growth * OMEGA > 0.5  # ZV: a simple zero, V grows linearly
    # hence ZVD is more robust: 10 % frequency error
    assert residual_from_impulses(amps, times, 1.1 * OMEGA, 0.0) < 0.3 * residual_from_impulses(
        zv_amps, zv_times, 1.1 * OMEGA, 0.0)


def test_ei_shaper_stays_within_vtol_over_a_band():
    vtol = 0.05
    amps, times = ei_shaper(OMEGA, 0.0, vtol)
    assert amps.sum() == pytest.approx(1.0)
    # EI: V = vtol exactly at the design frequency, zeros either side, <= vtol in between.  Closed form:
    # V(r) = |(1 - vtol)/2 + (1 + vtol)/2 cos(pi r)|, r = w / w_design, so V <= vtol for |r - 1| <= 0.1995
    # (vtol = 0.05) and the zeros sit at r = 1 +- 0.1402.
    assert residual_from_impulses(amps, times, OMEGA, 0.0) == pytest.approx(vtol, rel=1e-12)
    band = np.linspace(0.805, 1.195, 79) * OMEGA
    v = np.array([residual_from_impulses(amps, times, w, 0.0) for w in band])
    assert np.all(v <= vtol + 1e-12)
    for r0 in (1 - 0.14016, 1 + 0.14016):
        assert residual_from_impulses(amps, times, r0 * OMEGA, 0.0) < 1e-4
    for r_out in (0.78, 1.22):  # just outside the band
        assert residual_from_impulses(amps, times, r_out * OMEGA, 0.0) > vtol
    # wider than ZVD's 5 % band (about +-14 %)
    z_amps, z_times = zvd_shaper(OMEGA, 0.0)
    vz = np.array([residual_from_impulses(z_amps, z_times, w, 0.0) for w in band])
    assert vz.max() > vtol
    with pytest.raises(ValueError, match="vtol"):
        ei_shaper(OMEGA, 0.0, 1.5)


@pytest.mark.parametrize("shaper", [zv_shaper, zvd_shaper, ei_shaper])
def test_shaper_validation(shaper):
    for omega in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="omega"):
            shaper(omega)
    for zeta in (-0.1, 1.0, float("nan")):
        with pytest.raises(ValueError, match="zeta"):
            shaper(1.0, zeta)


# ------------------------------------------------------------------------------------------------------------
# ShapedProfile
# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["zv", "zvd", "ei"])
def test_shaped_profile_reaches_the_same_end(name):
    base = TrapezoidalProfile(**PAPER)
    amps, times = SHAPERS[name](OMEGA)
    prof = ShapedProfile(base, amps, times)
    assert prof.duration == pytest.approx(base.duration + times[-1])
    t_end = prof.duration
    assert prof.position(t_end) == pytest.approx(26.25, abs=1e-12)
    assert prof.velocity(t_end) == 0.0 and prof.position(t_end + 10) == pytest.approx(26.25, abs=1e-12)
    assert prof.position(0.0) == pytest.approx(2.25)
    t, x, v, a = check_kinematics(prof, t_end + 1)
    assert v.max() <= 1.2 + 1e-12  # a convex combination never exceeds the base speed
    assert np.abs(a).max() <= 0.24 + 1e-12
    assert v[t > 6.0].max() == pytest.approx(1.2)


def test_shaped_move_leaves_no_residual_swing():
    # The linear pendulum (nonlinear=False) driven by a ZV-shaped paper move: residual swing after the move is a
    # tiny fraction of the unshaped move's (measured 1.7e-9 rad against 7.1e-3 rad).
    p = CraneParams(nonlinear=False)
    base = TrapezoidalProfile(**PAPER)
    amps, times = zv_shaper(p.swing_frequency)
    runs = {}
    for label, prof in (("plain", base), ("zv", ShapedProfile(base, amps, times))):
        r = simulate(p, prof, t_end=prof.duration + 10.0, dt=1e-3)
        after = r.t >= prof.duration
        runs[label] = np.abs(r.swing_angle[after]).max()
    assert runs["plain"] > 0.005
    assert runs["zv"] < 1e-4 * runs["plain"], runs


def test_shaped_profile_validation():
    base = TrapezoidalProfile(**PAPER)
    with pytest.raises(ValueError, match="sum to 1"):
        ShapedProfile(base, [0.5, 0.6], [0.0, 1.0])
    with pytest.raises(ValueError, match="equal length"):
        ShapedProfile(base, [1.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="non-empty"):
        ShapedProfile(base, [], [])
    with pytest.raises(ValueError, match=">= 0"):
        ShapedProfile(base, [0.5, 0.5], [-1.0, 1.0])
