"""Trolley motion profiles and input shapers (pure numpy).

A profile is a value object with ``position(t)``, ``velocity(t)`` and ``acceleration(t)`` (vectorised over t,
SI units) and a ``duration``.  Shapers are pure functions returning ``(amplitudes, times)``; ``ShapedProfile``
convolves a profile with one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import checks

__all__ = [
    "SHAPERS",
    "ConstantSpeedProfile",
    "ShapedProfile",
    "StationaryProfile",
    "TrapezoidalProfile",
    "ei_shaper",
    "fastest_shaped_ramp_time",
    "residual_vibration",
    "shaped_peak_fraction",
    "zv_shaper",
    "zvd_shaper",
]


@dataclass(frozen=True)
class TrapezoidalProfile:
    """Accelerate at a constant rate for ``accel_time`` to ``v_max``, cruise, decelerate over ``decel_time``
    and stop at ``end`` (the paper's Figure 4 speed patterns).  Motion starts at ``t_start``.

    If the distance is too short to reach ``v_max``, the profile is triangular: the same acceleration and
    deceleration rates, with a lower peak speed (``peak_speed``).

    Args:
        start, end: positions [m].
        v_max: cruise speed [m/s] (> 0).
        accel_time: time to reach v_max from rest [s] (> 0).
        decel_time: time to stop from v_max [s]; defaults to ``accel_time``.
        t_start: time the motion starts [s] (>= 0).
    """

    start: float
    end: float
    v_max: float
    accel_time: float
    decel_time: float | None = None
    t_start: float = 0.0
    _phases: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "TrapezoidalProfile"
        checks.number(owner, "start", self.start, unit="m")
        checks.number(owner, "end", self.end, unit="m")
        checks.positive(owner, "v_max", self.v_max, unit="m/s")
        checks.positive(owner, "accel_time", self.accel_time, unit="s")
        if self.decel_time is None:
            object.__setattr__(self, "decel_time", float(self.accel_time))
        checks.positive(owner, "decel_time", self.decel_time, unit="s")
        checks.number(owner, "t_start", self.t_start, low=0.0, unit="s")
        distance = abs(self.end - self.start)
        acc = self.v_max / self.accel_time
        dec = self.v_max / self.decel_time
        full = 0.5 * self.v_max * (self.accel_time + self.decel_time)
        if distance >= full:
            v_peak = self.v_max
            t_acc, t_dec = self.accel_time, self.decel_time
            t_cruise = (distance - full) / self.v_max
        else:
            v_peak = math.sqrt(2.0 * distance / (1.0 / acc + 1.0 / dec))
            t_acc, t_dec = v_peak / acc, v_peak / dec
            t_cruise = 0.0
        object.__setattr__(self, "_phases", (v_peak, t_acc, t_cruise, t_dec))

    @property
    def direction(self) -> float:
        return 1.0 if self.end >= self.start else -1.0

    @property
    def peak_speed(self) -> float:
        return self._phases[0]

    @property
    def acceleration_rate(self) -> float:
        return self.v_max / self.accel_time

    @property
    def deceleration_rate(self) -> float:
        return self.v_max / self.decel_time

    @property
    def duration(self) -> float:
        """Time from t = 0 to standstill at ``end`` [s]."""
        _, t_acc, t_cruise, t_dec = self._phases
        return self.t_start + t_acc + t_cruise + t_dec

    def _local(self, t):
        v_peak, t_acc, t_cruise, t_dec = self._phases
        tau = np.asarray(t, dtype=float) - self.t_start
        t1, t2, t3 = t_acc, t_acc + t_cruise, t_acc + t_cruise + t_dec
        return tau, v_peak, t1, t2, t3

    def velocity(self, t):
        tau, v_peak, t1, t2, t3 = self._local(t)
        acc, dec = self.acceleration_rate, self.deceleration_rate
        v = np.where(tau < t1, acc * tau, v_peak)
        v = np.where(tau >= t2, v_peak - dec * (tau - t2), v)
        v = np.where((tau <= 0) | (tau >= t3), 0.0, v)
        return self.direction * v

    def acceleration(self, t):
        tau, _, t1, t2, t3 = self._local(t)
        a = np.where((tau >= 0) & (tau < t1), self.acceleration_rate, 0.0)
        a = np.where((tau >= t2) & (tau < t3), -self.deceleration_rate, a)
        return self.direction * a

    def position(self, t):
        tau, v_peak, t1, t2, t3 = self._local(t)
        acc, dec = self.acceleration_rate, self.deceleration_rate
        tc = np.clip(tau, 0.0, t3)
        s = np.where(tc < t1, 0.5 * acc * tc**2, 0.5 * acc * t1**2 + v_peak * (tc - t1))
        td = np.clip(tc - t2, 0.0, None)
        s = np.where(tc > t2, s - 0.5 * dec * td**2, s)
        s = np.where(tau >= t3, abs(self.end - self.start), s)
        return self.start + self.direction * s


@dataclass(frozen=True)
class ConstantSpeedProfile:
    """The trolley passes ``start`` at t = 0 moving at constant ``speed`` [m/s] (paper §4.1.1, moving mass)."""

    start: float
    speed: float

    def __post_init__(self) -> None:
        checks.number("ConstantSpeedProfile", "start", self.start, unit="m")
        checks.number("ConstantSpeedProfile", "speed", self.speed, unit="m/s")

    duration = math.inf

    def position(self, t):
        return self.start + self.speed * np.asarray(t, dtype=float)

    def velocity(self, t):
        return np.full_like(np.asarray(t, dtype=float), self.speed)

    def acceleration(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))


@dataclass(frozen=True)
class StationaryProfile:
    """The trolley parked at ``position`` [m]."""

    position_m: float

    def __init__(self, position: float):
        object.__setattr__(self, "position_m", checks.number("StationaryProfile", "position", position,
                                                                      unit="m"))

    duration = 0.0

    def position(self, t):
        return np.full_like(np.asarray(t, dtype=float), self.position_m)

    def velocity(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))

    def acceleration(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))


# ---------------------------------------------------------------------------------------------------------------
# Input shapers: (amplitudes, times) for a mode of natural frequency omega [rad/s] and damping ratio zeta.
def _damped_half_period(omega: float, zeta: float) -> tuple[float, float]:
    checks.positive("shaper", "omega", omega, unit="rad/s")
    checks.number("shaper", "zeta", zeta, low=0.0, high=1.0, high_open=True)
    wd = omega * math.sqrt(1.0 - zeta * zeta)
    k = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))
    return math.pi / wd, k


def zv_shaper(omega: float, zeta: float = 0.0):
    """Zero-vibration shaper: two impulses half a damped period apart (Singer & Seering 1990)."""
    half, k = _damped_half_period(omega, zeta)
    amps = np.array([1.0, k]) / (1.0 + k)
    return amps, np.array([0.0, half])


def zvd_shaper(omega: float, zeta: float = 0.0):
    """Zero-vibration-and-derivative shaper: three impulses, robust to frequency errors."""
    half, k = _damped_half_period(omega, zeta)
    amps = np.array([1.0, 2.0 * k, k * k]) / (1.0 + k) ** 2
    return amps, np.array([0.0, half, 2.0 * half])


def ei_shaper(omega: float, zeta: float = 0.0, vtol: float = 0.05):
    """Extra-insensitive shaper (undamped design formula) with tolerable residual vibration ``vtol``."""
    half, _ = _damped_half_period(omega, zeta)
    checks.number("ei_shaper", "vtol", vtol, low=0.0, high=1.0, low_open=True, high_open=True)
    amps = np.array([(1.0 + vtol) / 4.0, (1.0 - vtol) / 2.0, (1.0 + vtol) / 4.0])
    return amps, np.array([0.0, half, 2.0 * half])


SHAPERS = {"zv": zv_shaper, "zvd": zvd_shaper, "ei": ei_shaper}


def shaped_peak_fraction(amplitudes, times, ramp_time: float) -> float:
    """Peak of sum_k A_k 1[t_k <= t < t_k + ramp_time] over t: the largest fraction of a constant-rate ramp of
    length ``ramp_time`` [s] that the shaper's overlapping copies add up to (1 for any shaper if the ramp is
    longer than the shaper, its largest amplitude if the ramp is shorter than every impulse spacing)."""
    amps = np.asarray(amplitudes, dtype=float)
    ts = np.asarray(times, dtype=float)
    checks.positive("shaped_peak_fraction", "ramp_time", ramp_time, unit="s")
    return float(max(amps[(ts <= ti) & (ts > ti - ramp_time)].sum() for ti in ts))


def fastest_shaped_ramp_time(amplitudes, times, v_max: float, a_max: float) -> float:
    """The shortest ramp time tau [s] (rest to ``v_max``) whose shaped acceleration stays within ``a_max``.

    A ramp at v_max / tau convolved with the shaper accelerates at (v_max / tau) * shaped_peak_fraction(tau)
    at most.  With every impulse spacing longer than tau the copies do not overlap and the ramp can be
    1 / max A_k times steeper than a_max (twice as steep for ZV): the shaper then costs less time than on a
    ramp at a_max.  The answer is one of the candidates tau_s = v_max s / a_max, s a sum of consecutive
    amplitudes; the smallest feasible one is returned."""
    amps = np.asarray(amplitudes, dtype=float)
    checks.positive("fastest_shaped_ramp_time", "v_max", v_max, unit="m/s")
    checks.positive("fastest_shaped_ramp_time", "a_max", a_max, unit="m/s^2")
    sums = {float(amps[i:j].sum()) for i in range(amps.size) for j in range(i + 1, amps.size + 1)}
    for s in sorted(sums):
        tau = v_max * s / a_max
        if shaped_peak_fraction(amps, times, tau) <= s * (1.0 + 1e-12):
            return tau
    return v_max / a_max  # pragma: no cover - s = 1 (all impulses) is always feasible


def residual_vibration(amplitudes, times, omega: float, zeta: float = 0.0) -> float:
    """Residual vibration ratio of a shaper at (omega, zeta): 1 for no shaping, 0 for a perfect cancel."""
    amps = np.asarray(amplitudes, dtype=float)
    ts = np.asarray(times, dtype=float)
    wd = omega * math.sqrt(1.0 - zeta * zeta)
    decay = np.exp(zeta * omega * (ts - ts[-1]))
    c = np.sum(amps * decay * np.cos(wd * ts))
    s = np.sum(amps * decay * np.sin(wd * ts))
    return float(math.hypot(c, s) / np.sum(amps))


@dataclass(frozen=True)
class ShapedProfile:
    """A profile convolved with a shaper: sum_k A_k base(t - t_k).  Reaches the same end position."""

    base: object
    amplitudes: tuple
    times: tuple

    def __init__(self, base, amplitudes, times):
        amps = tuple(float(a) for a in amplitudes)
        ts = tuple(float(t) for t in times)
        if len(amps) != len(ts) or not amps:
            raise ValueError("ShapedProfile: amplitudes and times must be non-empty and of equal length")
        if abs(sum(amps) - 1.0) > 1e-9:
            raise ValueError(f"ShapedProfile: amplitudes must sum to 1, got {sum(amps)!r}")
        if any(t < 0 for t in ts):
            raise ValueError("ShapedProfile: impulse times must be >= 0")
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "amplitudes", amps)
        object.__setattr__(self, "times", ts)

    @property
    def duration(self) -> float:
        return self.base.duration + max(self.times)

    def _sum(self, fn, t):
        t = np.asarray(t, dtype=float)
        return sum(a * fn(t - tk) for a, tk in zip(self.amplitudes, self.times))

    def position(self, t):
        return self._sum(self.base.position, t)

    def velocity(self, t):
        return self._sum(self.base.velocity, t)

    def acceleration(self, t):
        return self._sum(self.base.acceleration, t)
