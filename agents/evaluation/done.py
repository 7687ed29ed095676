"""The benchmark's headline metric, the **done time**, and the metrics beside it that the suites report.

A crane move is done when the payload hangs still at the target, not when the trolley arrives.  At each sample
of an episode's history the move *is done* when all of these hold (the env's delivery test, on the true state):

* the trolley is within ``tolerance`` (0.02 m) of the target and slower than ``tolerance`` (0.02 m/s);
* the payload is within ``tolerance`` of the target horizontally and its horizontal speed
  x_p' = v_c + l' sin theta + l theta' cos theta is below ``tolerance`` (0.02 m/s: "hangs still");
* the rope is within ``tolerance`` of its target length and its rate is below ``tolerance``.

The **done time** is the time from which the move stays done until the end of the horizon: the first sample of
the last run of done samples, if that run reaches the last sample and lasts at least ``DONE_HOLD`` (5 s; a
payload that drifts into the band in the horizon's last moments is not done, it passes through); an episode that
is not done at its end is *never done* (``nan``) and counts as failed.  Never-done episodes are censored at the horizon by the statistics
(:mod:`agents.evaluation.statistics`), never dropped.

Beside it: ``excess`` (done time minus the scenario's lower bound), command total variation (how much the
command chatters: sum |u_k - u_{k-1}| over control steps, in m/s^2), the tail-mean final error (mean payload
distance from the target over the last 5 s, as cranebench's final error), and the integral of u^2 (cranebench's
effort, in m^2/s^3).
"""

from __future__ import annotations

import math

import numpy as np

from crane_env.envs.spec import DELIVERY_TOLERANCE

__all__ = ["DONE_HOLD", "DONE_TOLERANCE", "command_total_variation", "done_mask", "done_time", "effort_u2", "payload_speed",
           "tail_mean_error"]

#: The done test's band [m] and speed threshold [m/s] (the env's delivery tolerance).
DONE_TOLERANCE = DELIVERY_TOLERANCE
#: The shortest final run of done samples that counts as done [s].
DONE_HOLD = 5.0


def payload_speed(trolley_velocity, swing_angle, swing_rate, pendulum_length, pendulum_rate=0.0):
    """Horizontal payload speed x_p' = v_c + l' sin theta + l theta' cos theta [m/s]."""
    th = np.asarray(swing_angle, dtype=float)
    return (np.asarray(trolley_velocity, dtype=float) + np.asarray(pendulum_rate, dtype=float) * np.sin(th)
            + np.asarray(pendulum_length, dtype=float) * np.asarray(swing_rate, dtype=float) * np.cos(th))


def done_mask(target, trolley_position, trolley_velocity, payload_position, payload_velocity, rope_error=0.0,
              rope_rate=0.0, tolerance: float = DONE_TOLERANCE) -> np.ndarray:
    """Bool array: at each sample, is the move done (see the module docstring)?"""
    tol = float(tolerance)
    return ((np.abs(np.asarray(trolley_position, dtype=float) - target) <= tol)
            & (np.abs(np.asarray(trolley_velocity, dtype=float)) <= tol)
            & (np.abs(np.asarray(payload_position, dtype=float) - target) <= tol)
            & (np.abs(np.asarray(payload_velocity, dtype=float)) <= tol)
            & (np.abs(np.asarray(rope_error, dtype=float)) <= tol)
            & (np.abs(np.asarray(rope_rate, dtype=float)) <= tol))


def done_time(t, done, hold: float = DONE_HOLD) -> float:
    """The time from which ``done`` holds to the end (the first sample of its last run of True values that
    reaches the last sample), or ``nan`` when the last sample is not done or that run is shorter than ``hold``
    seconds."""
    t = np.asarray(t, dtype=float)
    d = np.asarray(done, dtype=bool)
    if t.shape != d.shape or t.ndim != 1 or t.size == 0:
        raise ValueError(f"done_time: t and done must be 1-D arrays of one shape, got {t.shape} and {d.shape}")
    if not d[-1]:
        return math.nan
    not_done = np.flatnonzero(~d)
    start = float(t[0] if not_done.size == 0 else t[not_done[-1] + 1])
    return start if t[-1] - start >= hold - 1e-9 else math.nan


def command_total_variation(commands) -> float:
    """sum_k |u_k - u_{k-1}| over the control steps' commands [m/s^2] (0 for a constant command)."""
    u = np.asarray(commands, dtype=float).reshape(-1)
    return float(np.abs(np.diff(u)).sum()) if u.size > 1 else 0.0


def tail_mean_error(t, payload_position, target, window: float = 5.0) -> float:
    """Mean |x_p - target| [m] over the last ``window`` seconds (cranebench's final error)."""
    t = np.asarray(t, dtype=float)
    tail = t >= t[-1] - window - 1e-9
    return float(np.mean(np.abs(np.asarray(payload_position, dtype=float)[tail] - target)))


def effort_u2(t, acceleration) -> float:
    """Integral of u^2 dt [m^2/s^3] of the trolley acceleration (cranebench's effort; trapezoid rule)."""
    t = np.asarray(t, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    return float(np.trapezoid(a * a, t)) if t.size > 1 else 0.0
