"""Model-predictive control of the trolley (issue 11, section 4): :class:`MPCController`.

The controller re-plans the trolley's acceleration command at every control step on a model of what the field
crane is: a rigid beam, a trolley driven through a dead time and a first-order lag, and a pendulum whose length
changes with the hoist.  It needs CasADi (``pip install -e .[mpc]``); the package imports without it.

What it does by default, on an env whose observation allows it (LadleCraneField-v0, LadleCrane-v0):

1. **Estimate and identify** with :class:`agents.control.estimation.FieldEstimator` (``estimator="field"``):
   the state, the drive's dead time and lag (a filter bank over their ranges) and the pendulum length (rope plus
   the identified offset), predicted to the instant the next command acts (one identified dead time ahead).
2. **Re-plan a time-optimal move** from that prediction (``planner="time_optimal"``,
   :class:`agents.control.mpc_time.TimeOptimalPlanner`): the fewest control periods N in which the linearised
   model with the identified lag and length (and the hoist's move) comes to rest at the target, within a
   5 mm band, under a_max and v_max; the command is the first of the plan for N + 2 periods of least total
   variation.  Where it finds no plan (beyond its longest), the receding-horizon QP below acts.
3. **Hold** near the target: once the predicted trolley error and speed and the payload's offset and relative
   speed are all within ``hold_enter`` (5 cm, 5 cm/s), an LQR (the gains of
   :class:`agents.control.field_controllers.LQGController` for the identified length and lag, weights
   :data:`DEFAULT_HOLD_WEIGHTS`) regulates instead of
   re-planning on every noisy camera sample, until one of them exceeds ``hold_exit`` (0.3 m, 0.3 m/s; a knock).

``planner="receding"`` keeps the receding-horizon QP (the optimal control problem below) on every step (with the
hold, unless ``hold=False``); ``estimator="latency"`` (or an estimator object of the protocol below) the older
:class:`LatencyKalmanEstimator`, which does not identify the drive (it uses the middle of the configured ranges),
and then the QP plans without the time-optimal planner and the hold.

The receding-horizon QP:

Prediction model (state s = [x, v, a, theta, omega], input the command u [m/s^2], piecewise constant)::

    x' = v,   v' = a,   a' = (u(t - tau_d) - a) / T             (trolley x_c, v_c; drive output a; dead time
    l theta'' + 2 l' theta' + a cos theta + g sin theta = 0       tau_d, lag T; docs/model.md section 10 with a
                                                                  rigid beam and no payload force)

with the pendulum length l(t) (rope plus length offset) following the hoist.  Over a stage of length h with a
constant command the drive and the trolley are integrated exactly (a = u + (a0 - u) exp(-t / T)); the swing by
one classical Runge-Kutta step whose node values of the drive output are chosen so that Simpson's rule gives
the exact mean of a over the stage (exact velocity impulse on the payload for any T, T = 0 included).  The dead
time is bridged before the optimisation: the state is predicted over tau_d with the commands already issued
(kept by the controller), so the first planned command acts on the predicted state, at once.

Optimal control problem over the stages k = 0 .. N-1 (default :data:`DEFAULT_STAGE_STEPS`: 10 stages of one
control period, 10 of two, 12 of four: 7.8 s, long enough to stop from v_max and cancel the swing), one
command u_k per stage, the state s_k+1 at the stage's end, the payload's offset l theta and its speed relative to
the trolley l omega (the quantities of the delivery test)::

    min  sum_k h_k [w_e rho_d(x_k+1 - x_t) + w_th rho_ds(l theta_k+1) + w_om rho_ds(l omega_k+1) + w_u u_k^2]
         + w_du sum_k (u_k - u_k-1)^2                                          (u_-1: the command now acting)
         + W_e rho_d(x_N - x_t) + W_v v_N^2 + W_a a_N^2 + W_th (l theta_N)^2 + W_om (l omega_N)^2
         + rho_1 (sigma_v + sigma_x) + rho_2 (sigma_v^2 + sigma_x^2)
    s.t. |u_k| <= a_max,  |v_k+1| <= v_max + sigma_v,  rail_low - sigma_x <= x_k+1 <= rail_high + sigma_x

with the pseudo-Huber penalty rho_d(e) = 2 d (sqrt(1 + (e / d)^2) - 1): e^2 / d within about d of zero, 2 |e|
beyond (d = ``position_scale``, 5 cm, for the trolley; ``swing_scale``, 2 cm, the delivery tolerance, for the
payload).  Far from the target the cost thus grows with the distance, not its square: the pull toward the
target does not swamp the swing terms (which would leave the payload swinging on the way), and it does not
fade near the target either (which would make the last centimetres a slow creep); the same for the swing,
so the payload is stilled rather than slowly damped.  A summed absolute error is the usual convex stand-in for
the time to deliver.  The terminal terms bring the payload to rest at the target at the horizon's end, or, far
away, as near to it as the horizon allows: the trolley then travels at v_max with a plan to stop that moves
on with the horizon.  The speed and rail constraints are soft (exact penalty, slacks sigma >= 0), so that a
noisy estimate beyond a limit never makes the problem infeasible; the command bounds are hard.

Solvers (``solver=``), on the same residuals and constraints, built once per controller with CasADi SX:

* ``"rti"`` (default): a real-time iteration.  One Gauss-Newton step per control step, the nonlinear
  single-shooting model linearised at the previous plan shifted by one control period (the warm start), the
  quadratic program solved by qpOASES (dense, 34 variables).  The model is nearly linear in the commands (only
  sin theta and cos theta are not), so this step lands on the converged plan to well within the estimation
  error (``tests/test_mpc.py`` compares it with IPOPT).
* ``"ipopt"``: the nonlinear program solved to convergence by IPOPT, warm-started the same way (a reference:
  about 120 ms per step on the nominal move against 2-3 ms, for the same delivery to 0.1 s).

State estimate: an ``estimator`` object with ``reset(n)`` and ``update(obs, last_action) -> {name: (n,) array}``
(``last_action``: the env actions of the previous step, fractions of a_max, shape (n,); zeros at the episode's
start) giving at least :data:`ESTIMATE_NAMES` at the control instant of ``obs``, such as
:class:`LatencyKalmanEstimator`; or a :class:`~agents.control.estimation.FieldEstimator` (the default), whose
prediction to the instant the command acts replaces the bridge over the dead time.  A vector env whose rows start episodes at different times needs an estimator with
``reset_rows(rows)`` (a boolean mask) too.  The controller and the default estimator read only the observation
and the env's documented config (``env.unwrapped.config``), never ``info`` or the episode's drawn values.
"""

from __future__ import annotations

import math
import os
import sys
import time
from contextlib import contextmanager
from functools import lru_cache

import numpy as np

from crane_env.envs.kernel import lag_segment as _lag_segment  # the env's drive lag over a segment
from crane_env.envs.spec import QUANTITY_INDEX, decode_observation

from .controllers import Controller
from .estimation import FieldEstimator, trapezoid
from .mpc_time import TimeOptimalPlanner

__all__ = ["DEFAULT_POSITION_SCALE", "DEFAULT_STAGE_STEPS", "DEFAULT_SWING_SCALE", "DEFAULT_WEIGHTS",
           "ESTIMATE_NAMES", "LatencyKalmanEstimator", "MPCController", "drive_coefficients", "hoist_forecast",
           "stage_step"]

#: Lengths of the prediction stages in control periods (10 x 1, 10 x 2, 12 x 4: 78 periods, 7.8 s at 0.1 s).
DEFAULT_STAGE_STEPS = (1,) * 10 + (2,) * 10 + (4,) * 12
#: The cost weights (see the module docstring): ``position`` w_e [1 / (m s)], ``swing`` w_th [1 / (m s)],
#: ``swing_rate`` w_om [1 / m], ``command`` w_u [s^3 / m^2], ``command_change`` w_du [s^4 / m^2],
#: ``terminal_position`` W_e [1 / m], ``terminal_velocity`` W_v [s^2 / m^2], ``terminal_drive`` W_a [s^4 / m^2],
#: ``terminal_swing`` W_th [1 / m^2], ``terminal_swing_rate`` W_om [s^2 / m^2], ``slack_linear`` rho_1 and
#: ``slack_quadratic`` rho_2 (per m or m/s, and its square).  Chosen on the nominal move of LadleCrane-v0 and
#: ten LadleCraneField-v0 episodes (seeds 1000000-1000009) among a few dozen settings: within a factor 2-3 of
#: these the delivery times change by tenths of a second; swing weights well above w_e slow the moves (gentle
#: ramps), well below it leave the payload swinging at the end.
DEFAULT_WEIGHTS = {
    "position": 1.0,
    "swing": 1.0,
    "swing_rate": 1.0,
    "payload": 0.0,
    "command": 0.1,
    "command_change": 1.0,
    "terminal_position": 10.0,
    "terminal_velocity": 1e3,
    "terminal_drive": 1e3,
    "terminal_swing": 1e3,
    "terminal_swing_rate": 1e3,
    "slack_linear": 1e3,
    "slack_quadratic": 1e4,
}
#: d [m] of the trolley's position penalty rho_d (see the module docstring).
DEFAULT_POSITION_SCALE = 0.05
#: d [m, m/s] of the payload's offset and relative speed penalties: the delivery tolerance.
DEFAULT_SWING_SCALE = 0.02
#: The hold (see :class:`MPCController`): entered when the trolley's error [m] and speed [m/s], the payload's
#: offset [m] and relative speed [m/s] (predicted one dead time ahead) are all within DEFAULT_HOLD_ENTER, left
#: when one exceeds DEFAULT_HOLD_EXIT.
DEFAULT_HOLD_ENTER = 0.05
DEFAULT_HOLD_EXIT = 0.3
#: LQR weights of the hold's regulator (:class:`agents.control.field_controllers.LQGController`'s arguments).
DEFAULT_HOLD_WEIGHTS = {"q_position": 10.0, "q_velocity": 1.0}
#: What an estimator's ``update`` must give, each an (n,) array in SI units at the observation's control instant.
ESTIMATE_NAMES = ("trolley_position", "trolley_velocity", "drive_acceleration", "swing_angle", "swing_rate",
                  "pendulum_length", "pendulum_rate", "drive_delay", "drive_time_constant")

_INSTALL_HINT = "pip install -e .[mpc]"


@contextmanager
def _quiet_stdout():
    """Send what C code writes to the process's standard output to /dev/null for the duration."""
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real file behind sys.stdout: nothing to silence
        yield
        return
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def _import_casadi():
    """The casadi module, or ImportError saying how to install it."""
    try:
        import casadi
    except ImportError as exc:
        raise ImportError(f"MPCController needs CasADi, the optional extra 'mpc': {_INSTALL_HINT}") from exc
    return casadi


# ---- the prediction model (numpy arrays or CasADi symbols alike) ----------------------------------------------
def drive_coefficients(h, time_constant):
    """Coefficients of the drive's exact response over a stage of length ``h`` [s] with lag ``time_constant`` T
    [s] (arrays broadcast; T = 0 is the ideal drive): (E, F_half, F_0, C, D), with a(t) = u + (a0 - u) phi(t),
    phi = exp(-t / T)::

        E = phi(h),  F_half = phi(h / 2),  C = (1 / h) int_0^h phi dt,  D = (1 / h^2) int_0^h int_0^t phi ds dt,
        F_0 = 6 C - 4 F_half - E   (Simpson's rule with nodes F_0, F_half, E gives the exact mean C)

    so that a(h) = u + (a0 - u) E, v(h) = v0 + h (u + (a0 - u) C), x(h) = x0 + v0 h + h^2 (u / 2 + (a0 - u) D)."""
    h = np.asarray(h, dtype=float)
    tc = np.broadcast_to(np.asarray(time_constant, dtype=float), np.broadcast(h, time_constant).shape)
    lag = tc > 0.0
    ratio = np.where(lag, tc, 1.0) / h
    e = np.where(lag, np.exp(-1.0 / ratio), 0.0)
    half = np.where(lag, np.exp(-0.5 / ratio), 0.0)
    c = np.where(lag, ratio * (1.0 - e), 0.0)
    d = np.where(lag, ratio * (1.0 - c), 0.0)
    f0 = 6.0 * c - 4.0 * half - e
    return e, half, f0, c, d


def stage_step(state, u, h, coefficients, hoist, gravity, lib=np):
    """The model state after a stage of length ``h`` [s] under the constant command ``u`` [m/s^2].

    ``state``: (x, v, a, theta, omega); ``coefficients``: :func:`drive_coefficients` for h; ``hoist``: (l, l', l'')
    the pendulum length [m], its rate and acceleration at the stage start (l(t) = l + l' t + l'' t^2 / 2);
    ``lib``: math or numpy for numbers, casadi for symbols.  Returns the state tuple at the stage end."""
    x, v, a, th, om = state
    e, half, f0, c, d = coefficients
    l0, ld, ldd = hoist

    def rates(t, theta, omega, phi):
        length = l0 + ld * t + 0.5 * ldd * t * t
        rate = ld + ldd * t
        drive = u + (a - u) * phi
        return omega, -(gravity * lib.sin(theta) + drive * lib.cos(theta) + 2.0 * rate * omega) / length

    k1 = rates(0.0, th, om, f0)
    k2 = rates(0.5 * h, th + 0.5 * h * k1[0], om + 0.5 * h * k1[1], half)
    k3 = rates(0.5 * h, th + 0.5 * h * k2[0], om + 0.5 * h * k2[1], half)
    k4 = rates(h, th + h * k3[0], om + h * k3[1], e)
    th1 = th + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    om1 = om + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    x1 = x + v * h + h * h * (0.5 * u + (a - u) * d)
    v1 = v + h * (u + (a - u) * c)
    a1 = u + (a - u) * e
    return x1, v1, a1, th1, om1


def hoist_forecast(length, rate, target, max_speed, max_acceleration, times, start_delay=0.0):
    """(l, l') [m, m/s] at ``times`` [s from now] (array) of the fastest move of a hoist now at ``length`` with
    ``rate`` to ``target`` under its speed and acceleration limits, starting after ``start_delay`` [s] (the
    automatic hoist move of the env: a trapezoid at the hoist's limits; from a state off the trapezoid, e.g. a
    noisy reading, the time-optimal continuation: brake if needed, accelerate, cruise, brake to rest)."""
    times = np.asarray(times, dtype=float)
    segments = []  # (start time, position, speed, acceleration)
    t, p, v = 0.0, float(length), float(rate)
    amax, vmax = float(max_acceleration), float(max_speed)
    if start_delay > 0.0 and v == 0.0:
        segments.append((t, p, 0.0, 0.0))
        t = start_delay
    dist = float(target) - p
    sign = 1.0 if dist > 0.0 or (dist == 0.0 and v >= 0.0) else -1.0
    if sign * v < 0.0 or v * v / (2.0 * amax) > abs(dist) + 1e-12:  # moving away or overshooting: stop first
        stop = abs(v) / amax
        segments.append((t, p, v, -math.copysign(amax, v)))
        p, t, v = p + 0.5 * v * stop, t + stop, 0.0
        dist = float(target) - p
        sign = 1.0 if dist >= 0.0 else -1.0
    d, w = abs(dist), sign * v  # in the frame of the move: distance d ahead, speed w >= 0
    peak = min(vmax, math.sqrt(max(amax * d + 0.5 * w * w, 0.0)))
    if w > peak:  # too fast (a reading above the limit): brake to the peak
        segments.append((t, p, v, -sign * amax))
        dt1 = (w - peak) / amax
    else:
        segments.append((t, p, v, sign * amax))
        dt1 = (peak - w) / amax
    d1 = abs(peak * peak - w * w) / (2.0 * amax)
    t, p, v = t + dt1, p + sign * d1, sign * peak
    d3 = peak * peak / (2.0 * amax)
    cruise = max(d - d1 - d3, 0.0)
    if peak > 0.0 and cruise > 0.0:
        segments.append((t, p, v, 0.0))
        t, p = t + cruise / peak, p + sign * cruise
    segments.append((t, p, v, -sign * amax))
    t, p = t + peak / amax, float(target) if d > 0.0 else p
    segments.append((t, p, 0.0, 0.0))
    starts = np.array([s[0] for s in segments])
    idx = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(segments) - 1)
    seg = np.array(segments)[idx]
    tau = times - seg[:, 0]
    return seg[:, 1] + seg[:, 2] * tau + 0.5 * seg[:, 3] * tau * tau, seg[:, 2] + seg[:, 3] * tau


@lru_cache(maxsize=1024)
def _drive_coefficients_float(h: float, time_constant: float) -> tuple:
    """:func:`drive_coefficients` of one stage, as floats (cached)."""
    return tuple(float(c) for c in drive_coefficients(h, time_constant))


def _range_middle(value, bounds):
    """The middle of ``bounds`` (a (low, high) range of the config) if it is set, else ``value``."""
    return float(value) if bounds is None else 0.5 * (float(bounds[0]) + float(bounds[1]))


# ---- the built-in state estimate ------------------------------------------------------------------------------
class LatencyKalmanEstimator:
    """A small state estimate from the observation alone: Kalman filters on the trolley and the rope, and an
    extended Kalman filter on the swing that knows the camera's latency and sample period and estimates the
    pendulum length offset.

    From ``config`` (an :class:`crane_env.envs.config.EnvConfig`, the env's documented arguments) it takes the
    control and physics steps, a_max and v_max, the sensors' noise, latency and sample period, the drive's dead
    time tau_d and lag T (their configured values, or the middle of their ranges), the length offset's value or
    range (the filter's prior: the middle, with the range's uniform variance) and gravity.

    * Trolley: state [x, v, a] (a the drive output); each control step predicts it through the drive model
      at the physics substeps (the delayed commands, the lag's exact substep means, the speed limit: the env's
      drive, with the assumed tau_d and T), and corrects it with the measured position and speed.
    * Rope: state [l_r, l_r'] (constant rate with process noise), corrected by the rope length and rate
      readings where observed.
    * Swing: state [theta, theta', delta] (delta the pendulum length offset, l = l_r + delta), kept at the time
      of the camera sample last seen.  A new sample (its time follows from the step count, the latency and the
      period, as the env's sensors take it) is reached by integrating the pendulum over the physics substeps
      in between, driven by the trolley acceleration the trolley filter gave for them, and corrected; the
      estimate at the control instant is the same integration from the sample to now.

    ``update(obs, last_action)`` returns :data:`ESTIMATE_NAMES` and ``pendulum_length_offset``."""

    #: Standard deviations of the process noise per second^(1/2): drive output [m/s^2] (the unknown dead time and
    #: lag), swing rate [rad/s] (model errors; knocks are caught by KNOCK_GATE), rope acceleration [m/s^2], length
    #: offset [m].  On ten LadleCraneField-v0 moves (seeds 1000000-1000009) under this controller the swing
    #: estimate's RMS error is 0.0012 rad and 0.0018 rad/s (the camera: 0.0035 rad and 0.01 rad/s of noise, 0.1 s
    #: late), the length's about 2 cm once the first swing period has passed.
    DRIVE_NOISE = 0.3
    SWING_RATE_NOISE = 0.001
    ROPE_NOISE = 0.1
    OFFSET_NOISE = 0.002
    #: A camera sample whose normalised innovation squared exceeds this is taken for a knock: the swing's
    #: variance grows by the innovation squared before the correction.
    KNOCK_GATE = 25.0
    #: Smallest measurement standard deviations assumed (a noise-free sensor is trusted nearly, not exactly).
    FLOOR = {"trolley_position": 1e-4, "trolley_velocity": 1e-4, "swing_angle": 1e-5, "swing_rate": 1e-5,
             "rope_length": 1e-4, "rope_rate": 1e-4}

    def __init__(self, config):
        self.config = config
        self.observed = tuple(config.observed)
        for name in ("trolley_position", "trolley_velocity", "swing_angle", "rope_length"):
            if name not in self.observed:
                raise ValueError(f"LatencyKalmanEstimator needs the {name} observation; the env observes "
                                 f"{', '.join(self.observed)}")
        self.dt = float(config.control_dt)
        self.n_substeps = int(config.n_substeps)
        self.substep = float(config.physics_dt)
        self.max_acceleration = float(config.max_acceleration)
        self.max_speed = float(config.max_speed)
        self.beam_length = float(config.params.beam_length)
        self.gravity = float(config.params.gravity)
        self.drive_delay = _range_middle(config.drive_delay, config.drive_delay_range)
        self.drive_time_constant = _range_middle(config.drive_time_constant, config.drive_time_constant_range)
        self.offset_prior = _range_middle(config.pendulum_length_offset, config.pendulum_length_offset_range)
        bounds = config.pendulum_length_offset_range
        self.offset_bounds = (self.offset_prior, self.offset_prior) if bounds is None else tuple(map(float, bounds))
        self.offset_variance = (self.offset_bounds[1] - self.offset_bounds[0]) ** 2 / 12.0
        self.sigma = {name: max(float(config.noise_std[QUANTITY_INDEX[name]]), floor)
                      for name, floor in self.FLOOR.items()}
        swing = QUANTITY_INDEX["swing_angle"]
        self.camera_latency = int(config.latency_substeps[swing])
        self.camera_period = int(config.period_substeps[swing])
        rate = QUANTITY_INDEX["swing_rate"]
        self.rate_observed = "swing_rate" in self.observed
        if self.rate_observed and (int(config.latency_substeps[rate]) != self.camera_latency
                                   or int(config.period_substeps[rate]) != self.camera_period):
            raise ValueError("LatencyKalmanEstimator: swing_angle and swing_rate must share their sensor latency "
                             "and sample period (one camera)")
        # The drive's dead time in whole substeps and the fraction left (the kernel's rounding: envs.resets).
        whole = math.floor(self.drive_delay / self.substep + 1e-9)
        fraction = self.drive_delay / self.substep - whole
        self._delay_substeps, self._delay_fraction = whole, (fraction if fraction > 1e-9 else 0.0)
        # Substeps of history: from now back to the oldest camera sample still to be reached.
        self.history = self.camera_latency + 2 * self.camera_period + 2 * self.n_substeps + 2
        self.command_slots = int(math.ceil(self.drive_delay / self.dt)) + 3
        # Trolley filter over one control step: sensitivity to the drive state (exact for the lag alone), noise.
        e, _, _, c, dd = (float(v) for v in drive_coefficients(self.dt, self.drive_time_constant))
        dt = self.dt
        self._trolley_f = np.array([[1.0, dt, dt * dt * dd], [0.0, 1.0, dt * c], [0.0, 0.0, e]])
        self._trolley_q = self.DRIVE_NOISE ** 2 * dt * np.diag([dt ** 4 / 20, dt ** 2 / 3, 1.0])
        self._trolley_h = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        self._trolley_r = np.diag([self.sigma["trolley_position"] ** 2, self.sigma["trolley_velocity"] ** 2])
        self._rope_f = np.array([[1.0, dt], [0.0, 1.0]])
        self._rope_q = self.ROPE_NOISE ** 2 * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])
        rope_rows = [0, 1] if "rope_rate" in self.observed else [0]
        self._rope_h = np.eye(2)[rope_rows]
        self._rope_r = np.diag([self.sigma["rope_length"] ** 2, self.sigma["rope_rate"] ** 2])[np.ix_(rope_rows,
                                                                                                          rope_rows)]
        swing_rows = [0, 1] if self.rate_observed else [0]
        self._swing_h = np.eye(3)[swing_rows]
        self._swing_r = np.diag([self.sigma["swing_angle"] ** 2, self.sigma["swing_rate"] ** 2])[np.ix_(swing_rows,
                                                                                                           swing_rows)]
        self._swing_q = np.diag([0.0, self.SWING_RATE_NOISE ** 2, self.OFFSET_NOISE ** 2]) * self.substep
        self._rows: list = []

    # -- the interface ----------------------------------------------------------------------------------------
    def reset(self, n: int) -> None:
        """Forget everything: ``n`` rows, each starting an episode at its next update."""
        self._rows = [None] * int(n)

    def reset_rows(self, rows) -> None:
        """Rows (a boolean mask) start an episode at their next update."""
        for i in np.flatnonzero(np.asarray(rows, dtype=bool)):
            self._rows[i] = None

    def update(self, obs, last_action) -> dict:
        """The estimate at the control instant of ``obs`` (n, k); ``last_action`` (n,): the env actions of the
        previous step (fractions of a_max; ignored on a row's first update)."""
        d = decode_observation(obs, beam_length=self.beam_length, max_speed=self.max_speed, observed=self.observed)
        n = next(iter(d.values())).shape[0]
        if n != len(self._rows):
            raise ValueError(f"LatencyKalmanEstimator.update: {n} observations for {len(self._rows)} rows; call "
                             "reset(n)")
        u = np.asarray(last_action, dtype=float).reshape(n) * self.max_acceleration
        out = np.empty((n, 10))
        for i in range(n):
            z = {name: float(values[i]) for name, values in d.items()}
            row = self._rows[i]
            if row is None:
                row = self._rows[i] = self._start(z)
            else:
                row.step += 1
                row.commands.insert(0, float(u[i]))
                del row.commands[self.command_slots:]
                self._advance_rope(row, z)
                self._advance_trolley(row, z)
            self._camera(row, z)
            out[i] = self._estimate(row)
        return {name: out[:, j].copy() for j, name in enumerate(_ESTIMATE_ORDER)}

    # -- internals ----------------------------------------------------------------------------------------------
    def _start(self, z) -> "_FilterRow":
        row = _FilterRow()
        row.step = 0
        row.commands = []
        row.trolley = np.array([z["trolley_position"], z["trolley_velocity"], 0.0])
        row.trolley_cov = np.diag([self.sigma["trolley_position"] ** 2, self.sigma["trolley_velocity"] ** 2, 1e-6])
        row.rope = np.array([z["rope_length"], z.get("rope_rate", 0.0)])
        row.rope_cov = np.diag([self.sigma["rope_length"] ** 2, self.sigma["rope_rate"] ** 2])
        row.swing = np.array([z["swing_angle"], z.get("swing_rate", 0.0), self.offset_prior])
        rate_var = self.sigma["swing_rate"] ** 2 if self.rate_observed else 0.05 ** 2
        row.swing_cov = np.diag([self.sigma["swing_angle"] ** 2, rate_var, self.offset_variance])
        row.sample = 0
        row.accel = np.zeros(self.history)
        row.rope_length = np.full(self.history, row.rope[0])
        row.rope_rate = np.full(self.history, row.rope[1])
        return row

    def _advance_rope(self, row, z) -> None:
        """Rope filter over the last step; fills the rope history of its substeps (linear in between)."""
        before = row.rope.copy()
        x = self._rope_f @ row.rope
        p = self._rope_f @ row.rope_cov @ self._rope_f.T + self._rope_q
        meas = np.array([z["rope_length"], z.get("rope_rate", 0.0)])[: self._rope_h.shape[0]]
        row.rope, row.rope_cov = _kalman_update(x, p, meas, self._rope_h, self._rope_r)
        first = (row.step - 1) * self.n_substeps
        for j in range(self.n_substeps):
            w = j / self.n_substeps
            slot = (first + j) % self.history
            row.rope_length[slot] = (1.0 - w) * before[0] + w * row.rope[0]
            row.rope_rate[slot] = (1.0 - w) * before[1] + w * row.rope[1]

    def _past_command(self, row, step: int) -> float:
        """The command [m/s^2] of control step ``step`` (0 before the episode started)."""
        back = row.step - 1 - step
        return row.commands[back] if step >= 0 and 0 <= back < len(row.commands) else 0.0

    def _advance_trolley(self, row, z) -> None:
        """Trolley filter over the last step through the drive model at the substeps; fills the acceleration
        history of those substeps."""
        h, nsub = self.substep, self.n_substeps
        tau = self.drive_time_constant / h
        frac = self._delay_fraction
        x, v, a = (float(c) for c in row.trolley)
        first = (row.step - 1) * nsub
        means = []
        for j in range(nsub):
            k = first + j - self._delay_substeps  # the substep of the delayed command stream
            if frac > 0.0:
                a, part1 = _lag_segment(a, self._past_command(row, (k - 1) // nsub), frac, tau)
                a, part2 = _lag_segment(a, self._past_command(row, k // nsub), 1.0 - frac, tau)
                mean = part1 + part2
            else:
                a, mean = _lag_segment(a, self._past_command(row, k // nsub), 1.0, tau)
            mean = min(max(mean, (-self.max_speed - v) / h), (self.max_speed - v) / h)
            x += v * h + 0.5 * mean * h * h
            v += mean * h
            means.append(mean)
        p = self._trolley_f @ row.trolley_cov @ self._trolley_f.T + self._trolley_q
        meas = np.array([z["trolley_position"], z["trolley_velocity"]])
        row.trolley, row.trolley_cov = _kalman_update(np.array([x, v, a]), p, meas, self._trolley_h,
                                                      self._trolley_r)
        # The pendulum is driven by the model's substep shape, shifted so that the step's speed change is the
        # filtered one.
        shift = (row.trolley[1] - v) / self.dt
        for j, mean in enumerate(means):
            row.accel[(first + j) % self.history] = mean + shift

    def _camera(self, row, z) -> None:
        """Bring the swing filter to the camera sample the observation shows, and correct it there."""
        now = row.step * self.n_substeps
        seen = max(now - self.camera_latency, 0) // self.camera_period * self.camera_period
        if seen <= row.sample:
            return
        x, p = self._pendulum(row, row.swing, row.swing_cov, row.sample, seen)
        meas = np.array([z["swing_angle"], z.get("swing_rate", 0.0)])[: self._swing_h.shape[0]]
        innovation = meas - self._swing_h @ x
        s = self._swing_h @ p @ self._swing_h.T + self._swing_r
        if float(innovation @ np.linalg.solve(s, innovation)) > self.KNOCK_GATE:
            # A knock (or a model error as large): forget the swing, not the length offset.
            grow = np.zeros(2)
            grow[: innovation.size] = innovation ** 2
            p = p.copy()
            p[:2, :2] += np.diag(grow)
            p[:2, 2] = p[2, :2] = 0.0
        x, p = _kalman_update(x, p, meas, self._swing_h, self._swing_r)
        x[2] = min(max(x[2], self.offset_bounds[0]), self.offset_bounds[1])
        row.swing, row.swing_cov, row.sample = x, p, seen

    def _pendulum(self, row, state, cov, start: int, stop: int):
        """The swing filter's state [theta, theta', delta] (and its covariance unless ``cov`` is None) integrated
        from substep ``start`` to ``stop`` of the episode."""
        h, g = self.substep, self.gravity
        th, om, off = (float(c) for c in state)
        for k in range(start, stop):
            slot = k % self.history
            acc, rate = float(row.accel[slot]), float(row.rope_rate[slot])
            length = float(row.rope_length[slot]) + off
            if cov is not None:
                s, c = math.sin(th), math.cos(th)
                jac = np.array([[0.0, h, 0.0],
                                [-(g * c - acc * s) / length * h, -2.0 * rate / length * h,
                                 (g * s + acc * c + 2.0 * rate * om) / length ** 2 * h],
                                [0.0, 0.0, 0.0]])
                phi = np.eye(3) + jac + 0.5 * jac @ jac
                cov = phi @ cov @ phi.T + self._swing_q
            th, om = _swing_substep(th, om, acc, length, rate, h, g)
        return np.array([th, om, off]), cov

    def _estimate(self, row) -> list:
        swing, _ = self._pendulum(row, row.swing, None, row.sample, row.step * self.n_substeps)
        return [row.trolley[0], row.trolley[1], row.trolley[2], swing[0], swing[1], row.rope[0] + row.swing[2],
                row.rope[1], self.drive_delay, self.drive_time_constant, row.swing[2]]


#: The order of LatencyKalmanEstimator's outputs.
_ESTIMATE_ORDER = ESTIMATE_NAMES + ("pendulum_length_offset",)


class _FilterRow:
    """One row's filter state (see LatencyKalmanEstimator)."""

    __slots__ = ("step", "commands", "trolley", "trolley_cov", "rope", "rope_cov", "swing", "swing_cov", "sample",
                 "accel", "rope_length", "rope_rate")


def _swing_substep(th, om, acc, length, rate, h, g):
    """theta, theta' after ``h`` [s] of l theta'' + 2 l' theta' + acc cos theta + g sin theta = 0 (constant
    trolley acceleration ``acc``, length ``length`` + ``rate`` t): one classical Runge-Kutta step."""
    def f(t, a, b):
        return b, -(g * math.sin(a) + acc * math.cos(a) + 2.0 * rate * b) / (length + rate * t)

    k1 = f(0.0, th, om)
    k2 = f(0.5 * h, th + 0.5 * h * k1[0], om + 0.5 * h * k1[1])
    k3 = f(0.5 * h, th + 0.5 * h * k2[0], om + 0.5 * h * k2[1])
    k4 = f(h, th + h * k3[0], om + h * k3[1])
    return (th + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            om + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]))


def _kalman_update(x, p, z, h, r):
    """Kalman correction of the state ``x`` (m,) with covariance ``p`` by the measurement ``z`` = h x + noise of
    covariance ``r``: (x, p)."""
    s = h @ p @ h.T + r
    gain = np.linalg.solve(s, h @ p).T
    x = x + gain @ (z - h @ x)
    p = p - gain @ h @ p
    return x, 0.5 * (p + p.T)


# ---- the controller --------------------------------------------------------------------------------------------
class MPCController(Controller):
    """Model-predictive control of the trolley acceleration on the rigid-beam pendulum and drive model (see the
    module docstring for the model, the optimal control problem and the solvers).

    Args:
        env: the LadleCraneEnv (or a wrapper, or a LadleCraneVectorEnv) whose documented config gives the limits
            (a_max, v_max, the rails, the control period), the hoist's limits and gravity; required.  An env
            with ``hoist_control`` is refused (this controller commands the trolley only).
        estimator: the state estimate (see the module docstring); None: :class:`LatencyKalmanEstimator` of the
            env's config.
        stage_steps: lengths of the prediction stages in control periods (one planned command each).
        weights: cost weights overriding :data:`DEFAULT_WEIGHTS` (same keys).
        position_scale, swing_scale: d [m] of the pseudo-Huber penalties on the trolley's position error and on
            the payload's offset and relative speed (None: plain squares).
        solver: "rti" (one Gauss-Newton quadratic program per step, qpOASES) or "ipopt".
        estimator: "field" (default: a FieldEstimator of the env's config), "latency" (LatencyKalmanEstimator),
            a FieldEstimator built on this env's config, or an object of the ``update(obs, last_action)`` protocol.
        planner: "time_optimal" (default; with a FieldEstimator) or "receding" (the QP on every step).
        planner_tolerance: the planner's terminal band [m, m/s, m/s^2]; planner_margin: the periods its plan is
            longer than the shortest.
        hold, hold_enter, hold_exit, hold_weights: the hold (with a FieldEstimator): on/off, its entry and exit
            thresholds [m, m/s] and its LQR weights (LQGController's arguments, over :data:`DEFAULT_HOLD_WEIGHTS`).

    The defaults of the planner and the hold were chosen on LadleCraneField-v0 episodes with the field-suite
    families' options and seeds of their own (70001000 + 1000 f, one per family, and 71001000 + 1000 f + i, two
    each of five families; never the suite's seeds >= 2^33), from a handful of settings each: planner_margin 2
    against 4, hold_enter 0.05 against 0.03, hold_exit 0.3 against 1 (no difference), the hold's swing weights
    q_swing, q_swing_rate (1e3, 1e2) (LQGController's) against (3e3, 3e2) and (1e4, 1e3).  The stronger ones
    settled the residual swing of long moves faster on the second set (mean excess 5.6 s against 6.6 s) but
    chattered on the noisier estimate after random knocks (once run on the suite, (3e3, 3e2): command total
    variation up by half in its ``mixed`` family and the mean excess 13.5 s against 12.0 s), so the hold keeps
    LQGController's.

    Attributes after running: ``solve_times`` (s, one per row and step: the step's optimisation alone, from its
    inputs to its result: the QP, or the planner's linear programs with their set-up, or the hold's LQR command;
    ``solve_modes`` says which: "qp", "lp", "hold"), ``holding`` (per row: in the hold), ``step_times`` (s, one per call of ``predict``: estimate, dead-time bridge and solves),
    ``solve_failures`` (count of solves whose result was not used: the shifted previous plan was applied),
    ``last_estimate`` (the estimator's last output) and :meth:`planned_trajectory` (a row's last plan).
    The controller keeps its estimator, plans and commands per row of the batch: use one instance per env (or
    vector env), and call :meth:`reset` (or pass ``episode_start``) where episodes start unnoticed.  It must be
    called once per control period of ``env`` (its ``control_dt``): an env stepped finer, with the action held
    (``agents.evaluation.runner``), needs the controller built on an env of the period it is called at.
    """

    name = "mpc"
    state_size = 1  # [steps since the episode start]
    reads = ("target_error", "trolley_position", "trolley_velocity", "swing_angle", "rope_length")
    SOLVERS = ("rti", "ipopt")
    PLANNERS = ("time_optimal", "receding")
    #: Commands kept for the dead-time bridge (the env's drive keeps as many: crane_env.envs.config.CMD_SLOTS).
    COMMAND_SLOTS = 32

    def __init__(self, *, env=None, estimator=None, stage_steps=DEFAULT_STAGE_STEPS, weights=None,
                 position_scale: float | None = DEFAULT_POSITION_SCALE,
                 swing_scale: float | None = DEFAULT_SWING_SCALE, solver: str = "rti",
                 hold: bool = True, hold_enter: float = DEFAULT_HOLD_ENTER, hold_exit: float = DEFAULT_HOLD_EXIT,
                 hold_weights=None, planner: str = "time_optimal", planner_tolerance: float = 0.005,
                 planner_margin: int = 2):
        casadi = _import_casadi()
        if env is None:
            raise ValueError("MPCController needs env= (its documented config gives the limits and the sensors)")
        super().__init__(env=env)
        config = getattr(env, "unwrapped", env).config
        if config.hoist_control:
            raise ValueError("MPCController commands the trolley only; the env has hoist_control=True")
        if solver not in self.SOLVERS:
            raise ValueError(f"MPCController.solver = {solver!r} must be one of {self.SOLVERS}")
        steps = tuple(stage_steps)
        if not steps or any(isinstance(s, bool) or int(s) != s or s < 1 for s in steps):
            raise ValueError(f"MPCController.stage_steps = {stage_steps!r} must be whole numbers >= 1 of control "
                             "periods")
        unknown = set(weights or {}) - set(DEFAULT_WEIGHTS)
        if unknown:
            raise ValueError(f"MPCController.weights: unknown {sorted(unknown)}; known: {', '.join(DEFAULT_WEIGHTS)}")
        self.weights = {**DEFAULT_WEIGHTS, **(weights or {})}
        bad = {k: w for k, w in self.weights.items() if not (math.isfinite(w) and w >= 0.0)}
        if bad:
            raise ValueError(f"MPCController.weights {bad} must be finite numbers >= 0")
        for name, scale in (("position_scale", position_scale), ("swing_scale", swing_scale)):
            if scale is not None and not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
                raise ValueError(f"MPCController.{name} = {scale!r} must be a number > 0 [m] or None")
        self.position_scale = None if position_scale is None else float(position_scale)
        self.swing_scale = None if swing_scale is None else float(swing_scale)
        self.config = config
        self.solver = solver
        self.gravity = float(config.params.gravity)
        self.rail_limits = tuple(map(float, config.rail_limits))
        self.stage_durations = np.array(steps, dtype=float) * self.control_dt
        self.stage_starts = np.concatenate([[0.0], np.cumsum(self.stage_durations)[:-1]])
        self.horizon = float(np.sum(self.stage_durations))
        # The hoist moves on its own toward a target rope length the observation shows.
        self.forecast_hoist = ("rope_target_error" in self.observed
                               and (config.target_rope_length is not None or config.target_rope_length_range
                                    is not None))
        if estimator is None or estimator == "field":
            estimator = FieldEstimator(config)
        elif estimator == "latency":
            estimator = LatencyKalmanEstimator(config)
        elif isinstance(estimator, str):
            raise ValueError(f"MPCController.estimator = {estimator!r} must be 'field', 'latency' or an estimator "
                             "object")
        if isinstance(estimator, FieldEstimator) and estimator.config is not config:
            raise ValueError("MPCController.estimator: a FieldEstimator must be built on this env's config")
        self.estimator = estimator
        self._field = isinstance(estimator, FieldEstimator)
        for name, value in (("hold_enter", hold_enter), ("hold_exit", hold_exit)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"MPCController.{name} = {value!r} must be a number > 0 [m, m/s]")
        if hold_exit < hold_enter:
            raise ValueError(f"MPCController.hold_exit = {hold_exit!r} must be >= hold_enter = {hold_enter!r}")
        self.hold_enter, self.hold_exit = float(hold_enter), float(hold_exit)
        if planner not in self.PLANNERS:
            raise ValueError(f"MPCController.planner = {planner!r} must be one of {self.PLANNERS}")
        #: The time-optimal planner (:mod:`agents.control.mpc_time`; None: the receding-horizon QP plans).
        self.planner = None
        if planner == "time_optimal" and self._field:
            self.planner = TimeOptimalPlanner(self.control_dt, self.max_acceleration, self.max_speed,
                                              config.rail_limits, float(config.params.gravity),
                                              tolerance=planner_tolerance, margin=planner_margin)
        #: The regulator of the hold (its LQR gains; None: no hold).
        self.regulator = None
        if hold and self._field:
            from .field_controllers import LQGController
            self.regulator = LQGController(env=env, estimator=estimator, **{**DEFAULT_HOLD_WEIGHTS,
                                                                            **(hold_weights or {})})
        self._build(casadi)
        # The previous plan's command at each stage start one control period later (the warm start).
        later = self.stage_starts + self.control_dt + 1e-9
        self._shift = np.searchsorted(self.stage_starts, later, side="right") - 1
        self._shift[later >= self.horizon] = -1
        self._rows = 0
        self.solve_times: list[float] = []
        #: What each entry of solve_times timed: "qp" (the receding-horizon QP), "lp" (the time-optimal
        #: planner's linear programs) or "hold" (the hold's LQR command).
        self.solve_modes: list[str] = []
        self.step_times: list[float] = []
        self.solve_failures = 0

    # -- building the optimisation ---------------------------------------------------------------------------
    def _build(self, ca) -> None:
        n_stages = self.stage_durations.size
        w = self.weights
        u = ca.SX.sym("u", n_stages)
        p = ca.SX.sym("p", 7 + 8 * n_stages)  # s0 (5), target, previous command, per stage: drive (5), hoist (3)
        s = tuple(p[i] for i in range(5))
        target, previous = p[5], p[6]

        def huber(e, d):  # a residual r with r^2 = rho_d(e) (the module docstring); d = None: r = e
            return e if d is None else e * ca.sqrt(2.0 / (d * (ca.sqrt(1.0 + (e / d) ** 2) + 1.0)))

        residuals, speeds, positions = [], [], []
        for k, h in enumerate(self.stage_durations):
            base = 7 + 8 * k
            coef = tuple(p[base + i] for i in range(5))
            hoist = tuple(p[base + 5 + i] for i in range(3))
            s = stage_step(s, u[k], float(h), coef, hoist, self.gravity, lib=ca)
            length = hoist[0] + hoist[1] * h + 0.5 * hoist[2] * h * h
            residuals += [math.sqrt(w["position"] * h) * huber(s[0] - target, self.position_scale),
                          math.sqrt(w["swing"] * h) * huber(length * s[3], self.swing_scale),
                          math.sqrt(w["swing_rate"] * h) * huber(length * s[4], self.swing_scale),
                          math.sqrt(w["payload"] * h) * huber(s[0] + length * s[3] - target, self.position_scale),
                          math.sqrt(w["command"] * h) * u[k],
                          math.sqrt(w["command_change"]) * (u[k] - (previous if k == 0 else u[k - 1]))]
            speeds.append(s[1])
            positions.append(s[0])
        residuals += [math.sqrt(w["terminal_position"]) * huber(s[0] - target, self.position_scale),
                      math.sqrt(w["terminal_velocity"]) * s[1], math.sqrt(w["terminal_drive"]) * s[2],
                      math.sqrt(w["terminal_swing"]) * length * s[3],
                      math.sqrt(w["terminal_swing_rate"]) * length * s[4]]
        r = ca.vertcat(*residuals)
        c = ca.vertcat(*speeds, *positions)
        self._n_stages, self._n_params = n_stages, p.shape[0]
        #: (residuals, [speeds, positions]) of a plan: the cost is sum(residuals^2) + the slack terms.
        self.residual_function = ca.Function("mpc_residuals", [u, p], [r, c])
        vmax, (low, high) = self.max_speed, self.rail_limits
        rho1, rho2 = w["slack_linear"], w["slack_quadratic"]
        if self.solver == "ipopt":
            sv, sx = ca.SX.sym("sigma_v"), ca.SX.sym("sigma_x")
            nlp = {"x": ca.vertcat(u, sv, sx), "p": p,
                   "f": ca.sumsqr(r) + rho1 * (sv + sx) + rho2 * (sv * sv + sx * sx),
                   "g": ca.vertcat(c[:n_stages] - sv, c[:n_stages] + sv, c[n_stages:] - sx, c[n_stages:] + sx)}
            opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-8,
                    "ipopt.warm_start_init_point": "yes"}
            self._nlp = ca.nlpsol("mpc_nlp", "ipopt", nlp, opts)
            inf = np.inf
            self._nlp_bounds = {
                "lbx": np.r_[np.full(n_stages, -self.max_acceleration), 0.0, 0.0],
                "ubx": np.r_[np.full(n_stages, self.max_acceleration), inf, inf],
                "lbg": np.r_[np.full(n_stages, -inf), np.full(n_stages, -vmax), np.full(n_stages, -inf),
                             np.full(n_stages, low)],
                "ubg": np.r_[np.full(n_stages, vmax), np.full(n_stages, inf), np.full(n_stages, high),
                             np.full(n_stages, inf)]}
            return
        # Real-time iteration: the Gauss-Newton quadratic program in (du, sigma_v, sigma_x) at the guess u.
        jr, jc = ca.jacobian(r, u), ca.jacobian(c, u)
        lin = ca.Function("mpc_linearisation", [u, p], [r, jr, c, jc])
        ug, pm = ca.MX.sym("u", n_stages), ca.MX.sym("p", p.shape[0])
        r_, jr_, c_, jc_ = lin(ug, pm)
        zero2 = ca.MX(n_stages, 2)
        hess = ca.blockcat([[2.0 * ca.mtimes(jr_.T, jr_), zero2], [zero2.T, ca.MX(2.0 * rho2 * ca.DM.eye(2))]])
        grad = ca.vertcat(2.0 * ca.mtimes(jr_.T, r_), rho1, rho1)
        one, nil = ca.DM.ones(n_stages, 1), ca.DM.zeros(n_stages, 1)
        jv, jx, cv, cx = jc_[:n_stages, :], jc_[n_stages:, :], c_[:n_stages], c_[n_stages:]
        a = ca.vertcat(ca.horzcat(jv, -one, nil), ca.horzcat(jv, one, nil),
                       ca.horzcat(jx, nil, -one), ca.horzcat(jx, nil, one))
        inf = ca.DM.inf(n_stages, 1)
        uba = ca.vertcat(vmax - cv, inf, high - cx, inf)
        lba = ca.vertcat(-inf, -vmax - cv, -inf, low - cx)
        lbx = ca.vertcat(-self.max_acceleration - ug, 0.0, 0.0)
        ubx = ca.vertcat(self.max_acceleration - ug, ca.inf, ca.inf)
        self._qp_data = ca.Function("mpc_qp_data", [ug, pm], [ca.densify(hess), grad, ca.densify(a), lba, uba,
                                                                lbx, ubx])
        with _quiet_stdout():  # qpOASES prints its licence banner on construction
            self._qp = ca.conic("mpc_qp", "qpoases", {"h": ca.Sparsity.dense(n_stages + 2, n_stages + 2),
                                                      "a": ca.Sparsity.dense(4 * n_stages, n_stages + 2)},
                                {"printLevel": "none", "error_on_fail": False, "hessian_type": "posdef"})

    def _optimise(self, guess: np.ndarray, params: np.ndarray):
        """(commands (N,), sigma_v, sigma_x, success) from the warm start ``guess`` for the parameters."""
        if self.solver == "ipopt":
            sol = self._nlp(x0=np.r_[guess, 0.0, 0.0], p=params, **self._nlp_bounds)
            x = sol["x"].full().ravel()
            ok = bool(self._nlp.stats()["success"])
            return x[:-2], x[-2], x[-1], ok
        h, g, a, lba, uba, lbx, ubx = self._qp_data(guess, params)
        sol = self._qp(h=h, g=g, a=a, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
        x = sol["x"].full().ravel()
        ok = bool(self._qp.stats()["success"]) and bool(np.all(np.isfinite(x)))
        return guess + x[:-2], x[-2], x[-1], ok

    # -- per-row bookkeeping -----------------------------------------------------------------------------------
    def reset(self) -> None:
        super().reset()
        self._rows = 0

    def _allocate(self, n: int) -> None:
        self._rows = n
        self._plans = np.zeros((n, self._n_stages))
        self._params = np.zeros((n, self._n_params))
        self._delays = np.zeros(n)
        self._commands = np.zeros((n, self.COMMAND_SLOTS))  # [row, j]: command of step k - 1 - j [m/s^2]
        self._last_action = np.zeros(n)
        self.holding = np.zeros(n, dtype=bool)
        self._remaining = np.zeros(n, dtype=int)  # the planner's periods to rest (0: none yet)
        if self._field:
            self._est_state = np.zeros((n, self.estimator.state_size))
        else:
            self.estimator.reset(n)

    def _start_rows(self, starts: np.ndarray) -> None:
        if self._field:
            pass  # FieldEstimator.start in _act
        elif np.all(starts):
            self.estimator.reset(self._rows)
        else:
            reset_rows = getattr(self.estimator, "reset_rows", None)
            if reset_rows is None:
                raise ValueError("MPCController: rows of the batch start episodes at different times; the "
                                 "estimator needs a reset_rows(rows) method for that")
            reset_rows(starts)
        self._plans[starts] = 0.0
        self.holding[starts] = False
        self._remaining[starts] = 0
        self._commands[starts] = 0.0
        self._last_action[starts] = 0.0

    def _act(self, obs, state, starts):
        t0 = time.perf_counter()
        n = obs.shape[0]
        if n != self._rows:
            self._allocate(n)
            starts = np.ones(n, dtype=bool)
        elif np.any(starts):
            self._start_rows(starts)
        state[starts, 0] = 0.0
        d = self.decode(obs)
        rows = self._field_rows(d, starts) if self._field else self._protocol_rows(obs, d, state[:, 0])
        out = np.empty(n)
        for i in range(n):
            hold = self.regulator is not None and self._hold_test(i, rows[i])
            if self.planner is None:
                out[i] = self._command(i, rows[i], int(state[i, 0]))
                if hold:
                    out[i] = self._hold_command(rows[i])
            elif hold:
                t1 = time.perf_counter()
                out[i] = self._hold_command(rows[i])
                self._remaining[i] = 0
                self.solve_times.append(time.perf_counter() - t1)
                self.solve_modes.append("hold")
            else:
                out[i] = self._planned_command(i, rows[i], int(state[i, 0]))
        action = np.clip(out / self.max_acceleration, -1.0, 1.0).astype(np.float32).astype(np.float64)
        applied = action * self.max_acceleration  # what the env applies (the float32 action times a_max)
        self._commands = np.roll(self._commands, 1, axis=1)
        self._commands[:, 0] = applied
        if self._field:
            self.estimator.record_command(self._est_state, applied)
        self._last_action = action
        state[:, 0] += 1.0
        self.step_times.append(time.perf_counter() - t0)
        return self._last_action.copy()

    # -- the state a row's plan starts from ----------------------------------------------------------------------
    def _field_rows(self, d: dict, starts: np.ndarray) -> list:
        """Per row, from the :class:`FieldEstimator`: (model state one identified dead time ahead, the dead time,
        the identified lag, pendulum lengths and rates at the stage starts and the horizon's end, target)."""
        fe, es = self.estimator, self._est_state
        fe.update(es, d, rows=~starts)
        fe.start(es, starts, d)
        p, now = fe.predict_and_estimates(es)
        c = self.config
        rope_start, rope_target = es[:, fe.blocks["rope_start"]][:, 0], es[:, fe.blocks["rope_target"]][:, 0]
        step = es[:, fe.blocks["step"]][:, 0]
        times = np.concatenate([self.stage_starts, [self.horizon]])
        rows, rope_rate = [], np.zeros(es.shape[0])
        for i in range(es.shape[0]):
            delay = float(p.horizon[i])
            t_now = float(step[i]) * self.control_dt
            if fe.hoisting:
                rope_rate[i] = trapezoid(t_now - c.hoist_start_time, rope_start[i], rope_target[i],
                                         c.hoist_max_speed, c.hoist_max_acceleration)[1]
                lr = [trapezoid(t_now + delay + t - c.hoist_start_time, rope_start[i], rope_target[i],
                                c.hoist_max_speed, c.hoist_max_acceleration) for t in times]
                lengths = np.array([v[0] for v in lr]) + float(p.offset[i])
                rates = np.array([v[1] for v in lr])
            else:
                lengths, rates = np.full(times.size, float(p.length[i])), np.zeros(times.size)
            s = (float(p.x[i]), float(p.v[i]), float(p.a[i]), float(p.theta[i]), float(p.omega[i]))
            hoist = ((t_now + delay, float(rope_start[i]), float(rope_target[i]), float(p.offset[i]))
                     if fe.hoisting else float(p.length[i]))
            rows.append((s, delay, float(p.T[i]), lengths, rates, float(p.target[i]), hoist))
        self.last_estimate = {
            "trolley_position": now["x"], "trolley_velocity": now["v"], "drive_acceleration": now["drive_acceleration"],
            "swing_angle": now["swing_angle"], "swing_rate": now["swing_rate"],
            "pendulum_length": now["pendulum_length"], "pendulum_rate": rope_rate, "drive_delay": now["drive_delay"],
            "drive_time_constant": now["drive_time_constant"], "pendulum_length_offset": now["length_offset"]}
        return rows

    def _protocol_rows(self, obs, d: dict, steps) -> list:
        """Per row, from an estimator of the ``update(obs, last_action)`` protocol: as :meth:`_field_rows`, the
        dead time bridged with the commands kept here and the hoist forecast from the estimated rope."""
        n = obs.shape[0]
        est = self.estimator.update(obs, self._last_action.copy())
        self.last_estimate = est
        missing = [k for k in ESTIMATE_NAMES if k not in est]
        if missing:
            raise ValueError(f"MPCController: the estimator's update gave no {', '.join(missing)} (needs "
                             f"{', '.join(ESTIMATE_NAMES)})")
        est = {k: np.broadcast_to(np.asarray(est[k], dtype=float).reshape(-1), (n,)) for k in ESTIMATE_NAMES}
        target = d["trolley_position"] + d["target_error"]
        rope_target = (est["pendulum_length"] + d["rope_target_error"]) if self.forecast_hoist else None
        times = np.concatenate([self.stage_starts, [self.horizon]])
        rows = []
        for i in range(n):
            e = {k: float(v[i]) for k, v in est.items()}
            s, length, rate, delay = self.bridged_state(i, e)
            if rope_target is None:
                lengths, rates = np.full(times.size, length), np.zeros(times.size)
            else:
                elapsed = float(steps[i]) * self.control_dt + delay
                wait = max(self.config.hoist_start_time - elapsed, 0.0)
                lengths, rates = hoist_forecast(length, rate, float(rope_target[i]), self.config.hoist_max_speed,
                                                self.config.hoist_max_acceleration, times, start_delay=wait)
            rows.append((s, delay, max(e["drive_time_constant"], 0.0), lengths, rates, float(target[i])))
        return rows

    # -- one row's command ---------------------------------------------------------------------------------------
    def bridged_state(self, i: int, est: dict) -> tuple:
        """Row ``i``'s model state (x, v, a, theta, omega) one dead time tau_d ahead of the estimate ``est`` (its
        scalars), predicted with the commands already issued, and the pendulum length and rate there."""
        dt = self.control_dt
        delay, tc = max(est["drive_delay"], 0.0), max(est["drive_time_constant"], 0.0)
        s = (est["trolley_position"], est["trolley_velocity"], est["drive_acceleration"], est["swing_angle"],
             est["swing_rate"])
        length, rate = est["pendulum_length"], est["pendulum_rate"]
        whole = math.floor(delay / dt + 1e-9)
        rest = delay - whole * dt
        segments = ([(rest, whole)] if rest > 1e-9 else []) + [(dt, j) for j in range(whole - 1, -1, -1)]
        for h, j in segments:  # the command of step k - 1 - j acts over this part of the dead time
            cmd = self._commands[i, j] if j < self.COMMAND_SLOTS else 0.0
            s = stage_step(s, cmd, h, _drive_coefficients_float(h, tc), (length, rate, 0.0), self.gravity, lib=math)
            length += rate * h
        return s, length, rate, delay

    def _hold_test(self, i: int, row: tuple) -> bool:
        """Is row ``i`` in the hold (updated): it enters when the predicted trolley error and speed and the payload's
        offset and relative speed are all within hold_enter, leaves when one exceeds hold_exit."""
        (x, v, a, th, om), _, tc, lengths, _, target = row[:6]
        length = float(lengths[0])
        worst = max(abs(x - target), abs(v + tc * a), abs(length * th), abs(length * om))
        self.holding[i] = worst <= (self.hold_exit if self.holding[i] else self.hold_enter)
        return bool(self.holding[i])

    def _hold_command(self, row: tuple) -> float:
        """The hold's command [m/s^2]: LQR (the regulator's gain for the identified length and lag) on the state
        predicted one dead time ahead, saturated, and cut so that w = v + T a stays within v_max."""
        (x, v, a, th, om), _, tc, lengths, _, target = row[:6]
        k = self.regulator.gain(float(lengths[0]), tc)
        u = -float(k @ np.array([x - target, v, a, th, om]))
        u = min(max(u, -self.max_acceleration), self.max_acceleration)
        w, dt = v + tc * a, self.control_dt
        return min(max(u, (-self.max_speed - w) / dt), (self.max_speed - w) / dt)

    def pendulum_schedule(self, hoist, times):
        """Pendulum lengths [m] and rates [m/s] at ``times`` [s from the plan's start] for a row's ``hoist``
        (:meth:`_field_rows`: the plan's start time, rope start and target lengths and the identified offset, or
        the constant length)."""
        times = np.asarray(times, dtype=float)
        if not isinstance(hoist, tuple):
            return np.full(times.size, float(hoist)), np.zeros(times.size)
        t0, start, end, offset = hoist
        c = self.config
        lr = np.array([trapezoid(t0 + t - c.hoist_start_time, start, end, c.hoist_max_speed,
                                 c.hoist_max_acceleration) for t in times])
        return lr[:, 0] + offset, lr[:, 1]

    def _planned_command(self, i: int, row: tuple, step: int) -> float:
        """Row ``i``'s command [m/s^2] from the time-optimal planner (the receding-horizon QP where it finds no
        plan within its longest)."""
        t0 = time.perf_counter()
        pl = self.planner
        (x, v, a, th, om), delay, tc, _, _, target, hoist = row
        self._delays[i] = delay
        guess = int(self._remaining[i]) - 1 if self._remaining[i] > 0 else None
        if guess is None:
            n_cap = pl.plan_length_bound(x - target)
        else:
            n_cap = min(guess + 30, pl.max_steps)
        n_all = n_cap + pl.margin
        lengths, rates = self.pendulum_schedule(hoist, (np.arange(n_all) + 0.5) * self.control_dt)
        a_k, b_k = pl.models(lengths, rates, tc)
        s0 = np.array([x - target, v, a, th, om])

        def ok(k):
            return pl.feasible(a_k, b_k, s0, k, lengths[max(k - 1, 0)], target)

        previous = float(self._commands[i, 0])
        plan, n = None, None
        if guess is not None and guess >= 1:  # the last plan's time less one period: usually still feasible
            plan = pl.smooth_plan(a_k, b_k, s0, guess + pl.margin, lengths[guess + pl.margin - 1], previous,
                                  target)
            if plan is not None:
                n = guess
                if step % pl.shrink_every == 0 and guess > 1 and ok(guess - 1):
                    n = guess - 1
        if plan is None:
            n = pl.shortest(ok, guess, n_cap, n_min=pl.rigid_periods(x - target) - 1)
            if n is not None:
                m = n + pl.margin
                plan = pl.smooth_plan(a_k, b_k, s0, m, lengths[m - 1], previous, target)
        self.solve_times.append(time.perf_counter() - t0)
        self.solve_modes.append("lp")
        if plan is None:
            self._remaining[i] = 0
            return self._command(i, row, step)
        self._remaining[i] = n
        return float(np.clip(plan[0], -self.max_acceleration, self.max_acceleration))

    def _stage_parameters(self, tc: float, lengths: np.ndarray, rates: np.ndarray):
        """(N, 8) per-stage parameters: drive coefficients for T = ``tc``, then the pendulum length, rate and
        acceleration at each stage start (from ``lengths`` and ``rates`` at the stage starts and the horizon's
        end)."""
        h = self.stage_durations
        coef = np.stack(drive_coefficients(h, tc), axis=1)
        accel = np.diff(rates) / h
        return np.concatenate([coef, np.stack([lengths[:-1], rates[:-1], accel], axis=1)], axis=1)

    def _command(self, i: int, row: tuple, step: int) -> float:
        """Row ``i``'s command [m/s^2] for this control step from its ``row`` of :meth:`_field_rows`."""
        s, delay, tc, lengths, rates, target = row[:6]
        self._delays[i] = delay
        stages = self._stage_parameters(tc, lengths, rates)
        params = np.concatenate([s, [target, self._commands[i, 0]], stages.ravel()])
        old = self._plans[i]
        guess = np.where(self._shift >= 0, old[np.maximum(self._shift, 0)], 0.0)
        t0 = time.perf_counter()
        plan, _, _, ok = self._optimise(guess, params)
        self.solve_times.append(time.perf_counter() - t0)
        self.solve_modes.append("qp")
        if not ok:
            self.solve_failures += 1
            plan = guess
        plan = np.clip(plan, -self.max_acceleration, self.max_acceleration)
        self._plans[i] = plan
        self._params[i] = params
        return float(plan[0])

    def planned_trajectory(self, i: int = 0):
        """Row ``i``'s last plan: (times [s] from the last control instant, model states (N + 1, 5) [x, v, a,
        theta, omega] at the stage ends, the first row one dead time ahead; planned commands (N,) [m/s^2])."""
        params, plan = self._params[i], self._plans[i]
        s = tuple(float(c) for c in params[:5])
        states = [s]
        for k, h in enumerate(self.stage_durations):
            stage = params[7 + 8 * k: 15 + 8 * k]
            s = stage_step(s, float(plan[k]), float(h), tuple(stage[:5]), tuple(stage[5:]), self.gravity, lib=math)
            states.append(s)
        delay = float(self._delays[i])
        times = delay + np.concatenate([[0.0], np.cumsum(self.stage_durations)])
        return times, np.array(states), plan.copy()
