"""Closed forms and signal helpers the studies compare the simulations with (numpy only, on the physics layer)."""

from __future__ import annotations

import math

import numpy as np

from ..physics.params import CraneParams
from ..physics.simulate import trolley_grid

__all__ = ["absmax", "moving_force_midspan", "pendulum_reference", "swing_period"]


def moving_force_midspan(params: CraneParams, force: float, speed: float, t: np.ndarray,
                         x: float | None = None) -> np.ndarray:
    """Deflection w(x, t) [m] of an undamped simply supported beam (the params' N modes) under a constant force
    entering at x = 0 at t = 0 with constant ``speed``, from rest (Fryba's modal solution):
    q_i = (2F / m_b l_b) / (w_i^2 - W_i^2) (sin W_i t - W_i / w_i sin w_i t), W_i = i pi v / l_b."""
    lb = params.beam_length
    x = 0.5 * lb if x is None else float(x)
    i = params.mode_numbers
    w = params.modal_frequencies
    big_w = i * math.pi * speed / lb
    t = np.asarray(t, dtype=float)[:, None]
    q = (force / params.modal_mass) / (w**2 - big_w**2) * (np.sin(big_w * t) - (big_w / w) * np.sin(w * t))
    return q @ np.sin(i * math.pi * x / lb)


def pendulum_reference(profile, t_end: float, dt: float, rope_length: float, gravity: float = 9.81,
                       theta0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Swing angle of a linear pendulum on a rigid support, l th'' + g th = -a_c(t), exact for the trolley's
    piecewise-constant acceleration on the time grid of :func:`crane_env.physics.simulate.trolley_grid`."""
    t, _, _, a_seg = trolley_grid(profile, t_end, dt)
    w = math.sqrt(gravity / rope_length)
    c, s = math.cos(w * dt), math.sin(w * dt)
    th = np.empty_like(t)
    th[0] = theta0
    x, xd = theta0, 0.0
    for k, a in enumerate(a_seg):
        eq = -a / gravity
        d = x - eq
        x, xd = eq + d * c + xd / w * s, -d * w * s + xd * c
        th[k + 1] = x
    return t, th


def swing_period(t: np.ndarray, theta: np.ndarray, t0: float, t1: float) -> float:
    """Mean period [s] of theta between t0 and t1 from its upward zero crossings (linear interpolation); nan if
    fewer than two crossings."""
    m = (t >= t0) & (t <= t1)
    tt, th = t[m], theta[m] - 0.5 * (theta[m].max() + theta[m].min())
    idx = np.nonzero((th[:-1] < 0.0) & (th[1:] >= 0.0))[0]
    if idx.size < 2:
        return float("nan")
    tc = tt[idx] - th[idx] * (tt[idx + 1] - tt[idx]) / (th[idx + 1] - th[idx])
    return float((tc[-1] - tc[0]) / (idx.size - 1))


def absmax(t, y, t0=-math.inf, t1=math.inf) -> float:
    m = (t >= t0) & (t <= t1)
    return float(np.abs(y[m]).max()) if m.any() else float("nan")
