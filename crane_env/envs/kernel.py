"""The batched environment step that both ``LadleCraneEnv`` (batch of one) and ``LadleCraneVectorEnv`` (batch of
B) call, and the reset of one row.

Each crane b of a batch is a row of each of these arrays, whose fields are declared once, below, as a
:class:`~crane_env.physics.layout.Layout` (the index constants follow from them):

==========  =================  ===================================================================================
array       layout             contents
==========  =================  ===================================================================================
pk          physics.params     the packed crane parameters of the episode (``CraneParams.packed()``; its
                               rope_length is the pendulum length at the start)
state       ``STATE``          time, trolley kinematics, the pendulum length and its rate and acceleration, the
                               drive's lag state and output, the force per payload mass on the payload, then the
                               generalised coordinates y, dy, ddy (N + 2 each)
cmd         (B, 2)             the commands [m/s^2]: trolley (column 0) and hoist (column 1, with hoist_control)
settings    ``SETTINGS``       fixed per env: limits, tolerances, step limit, hoist limits, drive jerk limit, knock
                               duration, observation offsets, scales and selection, sensor noise/latency/period
episode     ``EPISODE``        the episode: target, start distance, previous error, step, delivered, rope start and
                               target, length offset, payload mass, drive dead time and lag, noise key, knocks,
                               the command history of the dead time
out         ``OUT``            the physical outputs, the reward and its named terms (the env's info)
obs         spec.QUANTITIES    the observed quantities (settings obs_select), float32
flags       ``FLAGS``          terminated, truncated, physics status (int64)
work        --                 Newton work space (``physics.equations.work_size``)
backup      ``STATE``          the state before the step (restored on a physics failure)
sensors     --                 the true quantities of the last ``history_length`` substeps (for latency and sample
                               periods), then one scratch row (``sensor_size``)
trace       ``TRACE``          with ``record_substeps``: the outputs at the end of every substep of the last step,
                               (B, substeps, TRACE.size); else (B, 1, TRACE.size), unused
==========  =================  ===================================================================================

``ctrl`` (``CONTROL``: substeps, Newmark settings, Newton tolerance) and ``weights`` (``rewards.WEIGHT_NAMES``)
are shared by the batch.  Field conditions (docs/field_conditions.md) that are off cost a branch each: with all
of them off the step computes exactly the numbers it did before they existed (tests/test_reference.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..physics._jit import cached_njit
from ..physics.equations import (
    STATUS_NON_FINITE,
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    initial_acceleration,
    mode_values,
    newmark_substep,
    static_state,
    work_size,
)
from ..physics.layout import Layout
from ..physics.params import P_HEADER, P_LB, P_NMODES, P_ROPE, quasi_static_midspan
from .config import CMD_SLOTS, MAX_KNOCKS
from .rewards import N_TERMS, REWARD_TERMS, reward_terms
from .spec import N_QUANTITIES, OBS_BOUND, QUANTITY_INDEX, is_settled

# ---- layouts ----------------------------------------------------------------------------------------------------
STATE = Layout("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "pendulum_length",
               "pendulum_rate", "pendulum_acceleration", "drive_lag", "drive_output", "force_per_mass",
               arrays=("y", "dy", "ddy"))
S_T = STATE.index("time")
S_X = STATE.index("trolley_position")
S_V = STATE.index("trolley_velocity")
S_A = STATE.index("trolley_acceleration")
S_L = STATE.index("pendulum_length")
S_LD = STATE.index("pendulum_rate")
S_LDD = STATE.index("pendulum_acceleration")
S_LAG = STATE.index("drive_lag")
S_DRIVE = STATE.index("drive_output")
S_FP = STATE.index("force_per_mass")
S_Y = STATE.array_offset("y", 0)  # y, dy, ddy follow, each n_modes + 2 long


def state_size(n_modes: int) -> int:
    return STATE.row_size(n_modes + 2)


SETTINGS = Layout("max_acceleration", "max_speed", "rail_low", "rail_high", "position_tolerance",
                  "velocity_tolerance", "max_steps", "terminate_on_delivery", "hoist_max_speed",
                  "hoist_max_acceleration", "rope_low", "rope_high", "hoist_start_time", "hoist_control",
                  "drive_jerk_limit", "knock_duration", "sensors_active", "history_length", "n_observed",
                  "record_substeps",
                  ("obs_offset", N_QUANTITIES), ("obs_scale", N_QUANTITIES), ("obs_select", N_QUANTITIES),
                  ("noise_std", N_QUANTITIES), ("latency_substeps", N_QUANTITIES), ("period_substeps", N_QUANTITIES))
SET_AMAX = SETTINGS.index("max_acceleration")
SET_VMAX = SETTINGS.index("max_speed")
SET_RAIL_LO = SETTINGS.index("rail_low")
SET_RAIL_HI = SETTINGS.index("rail_high")
SET_POS_TOL = SETTINGS.index("position_tolerance")
SET_VEL_TOL = SETTINGS.index("velocity_tolerance")
SET_MAX_STEPS = SETTINGS.index("max_steps")
SET_TERMINATE = SETTINGS.index("terminate_on_delivery")
SET_HOIST_VMAX = SETTINGS.index("hoist_max_speed")
SET_HOIST_AMAX = SETTINGS.index("hoist_max_acceleration")
SET_ROPE_LO = SETTINGS.index("rope_low")
SET_ROPE_HI = SETTINGS.index("rope_high")
SET_HOIST_T0 = SETTINGS.index("hoist_start_time")
SET_HOIST_CONTROL = SETTINGS.index("hoist_control")
SET_JERK = SETTINGS.index("drive_jerk_limit")
SET_KNOCK_DURATION = SETTINGS.index("knock_duration")
SET_SENSORS = SETTINGS.index("sensors_active")
SET_HISTORY = SETTINGS.index("history_length")
SET_N_OBSERVED = SETTINGS.index("n_observed")
SET_RECORD = SETTINGS.index("record_substeps")
SET_OBS_OFFSET = SETTINGS.index("obs_offset")
SET_OBS_SCALE = SETTINGS.index("obs_scale")
SET_OBS_SELECT = SETTINGS.index("obs_select")
SET_NOISE = SETTINGS.index("noise_std")
SET_LATENCY = SETTINGS.index("latency_substeps")
SET_PERIOD = SETTINGS.index("period_substeps")

EPISODE = Layout("target", "distance", "previous_error", "step", "delivered", "rope_start", "rope_target",
                 "length_offset", "payload_mass", "drive_active", "drive_delay_substeps", "drive_delay_fraction",
                 "drive_time_constant", "noise_key", "knock_count", ("knock_substep", MAX_KNOCKS),
                 ("knock_impulse", MAX_KNOCKS), ("command_history", CMD_SLOTS))
EP_TARGET = EPISODE.index("target")
EP_DISTANCE = EPISODE.index("distance")
EP_PREV_ERROR = EPISODE.index("previous_error")
EP_STEP = EPISODE.index("step")
EP_DELIVERED = EPISODE.index("delivered")
EP_ROPE_START = EPISODE.index("rope_start")
EP_ROPE_TARGET = EPISODE.index("rope_target")
EP_OFFSET = EPISODE.index("length_offset")
EP_MASS = EPISODE.index("payload_mass")
EP_DRIVE = EPISODE.index("drive_active")
EP_DELAY_STEPS = EPISODE.index("drive_delay_substeps")
EP_DELAY_FRACTION = EPISODE.index("drive_delay_fraction")
EP_TAU = EPISODE.index("drive_time_constant")
EP_NOISE_KEY = EPISODE.index("noise_key")
EP_KNOCKS = EPISODE.index("knock_count")
EP_KNOCK_T = EPISODE.index("knock_substep")
EP_KNOCK_J = EPISODE.index("knock_impulse")
EP_CMD = EPISODE.index("command_history")

CONTROL = Layout("substeps", "dt", "newmark_beta", "newmark_gamma", "newton_tol", "newton_max_iter")
C_NSUB = CONTROL.index("substeps")
C_DT = CONTROL.index("dt")
C_BETA = CONTROL.index("newmark_beta")
C_GAMMA = CONTROL.index("newmark_gamma")
C_TOL = CONTROL.index("newton_tol")
C_MAXITER = CONTROL.index("newton_max_iter")

#: The physical outputs, in SI units (the env's info keys).
PHYS_NAMES = ("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle",
              "swing_rate", "midspan_deflection", "midspan_velocity", "cabin_acceleration",
              "quasi_static_deflection", "payload_position", "newton_iterations", "rope_length", "rope_rate",
              "pendulum_length", "target_rope_length", "payload_force", "drive_acceleration")
OUT = Layout(*PHYS_NAMES, "reward", *("reward_" + t for t in REWARD_TERMS))
OUT_NAMES = OUT.names
O_T = OUT.index("time")
O_X = OUT.index("trolley_position")
O_V = OUT.index("trolley_velocity")
O_A = OUT.index("trolley_acceleration")
O_TH = OUT.index("swing_angle")
O_THD = OUT.index("swing_rate")
O_W = OUT.index("midspan_deflection")
O_WD = OUT.index("midspan_velocity")
O_CAB = OUT.index("cabin_acceleration")
O_WSTAT = OUT.index("quasi_static_deflection")
O_XP = OUT.index("payload_position")
O_ITERS = OUT.index("newton_iterations")
O_ROPE = OUT.index("rope_length")
O_ROPE_RATE = OUT.index("rope_rate")
O_PENDULUM = OUT.index("pendulum_length")
O_ROPE_TARGET = OUT.index("target_rope_length")
O_FORCE = OUT.index("payload_force")
O_DRIVE = OUT.index("drive_acceleration")
O_REWARD = OUT.index("reward")
O_TERMS = OUT.index("reward_" + REWARD_TERMS[0])

#: What ``record_substeps`` records at the end of every physics substep (the trace array, (B, substeps, ...)).
TRACE = Layout("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle", "swing_rate",
               "payload_position", "midspan_deflection", "quasi_static_deflection", "cabin_acceleration",
               "rope_length", "pendulum_length", "rope_rate", "payload_force")
TRACE_NAMES = TRACE.names

FLAGS = Layout("terminated", "truncated", "status")
F_TERMINATED = FLAGS.index("terminated")
F_TRUNCATED = FLAGS.index("truncated")
F_STATUS = FLAGS.index("status")

# The quantities the kernel measures (crane_env.envs.spec.QUANTITIES), by index.
Q_TARGET_ERROR = QUANTITY_INDEX["target_error"]
Q_X = QUANTITY_INDEX["trolley_position"]
Q_V = QUANTITY_INDEX["trolley_velocity"]
Q_TH = QUANTITY_INDEX["swing_angle"]
Q_THD = QUANTITY_INDEX["swing_rate"]
Q_W = QUANTITY_INDEX["midspan_deflection"]
Q_WD = QUANTITY_INDEX["midspan_velocity"]
Q_CAB = QUANTITY_INDEX["cabin_acceleration"]
Q_ROPE = QUANTITY_INDEX["rope_length"]
Q_ROPE_RATE = QUANTITY_INDEX["rope_rate"]
Q_ROPE_ERROR = QUANTITY_INDEX["rope_target_error"]
Q_MASS = QUANTITY_INDEX["payload_mass"]


def sensor_size(history_length: int) -> int:
    """Length of a row of the ``sensors`` array: ``history_length`` slots of every quantity, then one scratch
    row of them."""
    return (int(history_length) + 1) * N_QUANTITIES


FAILURE_NAMES = {STATUS_NOT_CONVERGED: "newton_not_converged", STATUS_NON_FINITE: "non_finite_state"}


def failure_name(status: int) -> str:
    """The name of a physics failure status (``info["physics_failure"]``)."""
    return FAILURE_NAMES.get(status, f"status {status}")


# ---- pieces of one step -----------------------------------------------------------------------------------------
@cached_njit(inline="always")
def _coordinates(s, m):
    """The views y, dy, ddy (each m = n_modes + 2 long) of a state row."""
    return s[S_Y:S_Y + m], s[S_Y + m:S_Y + 2 * m], s[S_Y + 2 * m:S_Y + 3 * m]


@cached_njit(inline="always")
def _midspan(n, y):
    """sum_i sin(i pi / 2) y_i: the midspan value of the beam field with modal coordinates y[0:n]."""
    w = 0.0
    for i in range(0, n, 2):
        w += (1.0 if (i % 4) == 0 else -1.0) * y[i]
    return w


@cached_njit(inline="always")
def _cabin_acceleration(p, n, ddy):
    """Absolute vertical cabin acceleration d.q'' + r'' [m/s^2, down]."""
    cab = ddy[n + 1]
    for i in range(n):
        cab += p[P_HEADER + 2 * n + i] * ddy[i]
    return cab


@cached_njit(inline="always")
def _rail_end_limit(a, x, v, dt, a_max, edge):
    """In the frame where the rail end lies ahead (+x): keep ``a`` if the trolley neither passes the edge during
    the substep nor ends it unable to stop before the edge at a_max; otherwise brake to stop at the edge."""
    v1 = v + a * dt
    x1 = x + v * dt + 0.5 * a * dt * dt
    if v1 > 0.0:
        ok = x1 <= edge and v1 * v1 <= 2.0 * a_max * (edge - x1)
    elif v > 0.0:
        ok = a < 0.0 and x + v * v / (-2.0 * a) <= edge
    else:
        ok = True
    if ok:
        return a
    room = edge - x
    if v > 0.0 and room > 0.0:
        return min(a, -min(v * v / (2.0 * room), v / dt))
    return min(a, -v / dt)


@cached_njit(inline="always")
def _limits(cmd, x, v, dt, a_max, v_max, low, high):
    """The acceleration an axis (the trolley, or the hoist) actually takes over one substep: the command, cut
    by the speed limit ``v_max`` and then by the end-limit brake at ``low`` / ``high``, which looks one substep
    ahead (see LadleCraneEnv's docstring)."""
    a = cmd
    v_new = v + a * dt
    if v_new > v_max:
        a = (v_max - v) / dt
    elif v_new < -v_max:
        a = (-v_max - v) / dt
    a = _rail_end_limit(a, x, v, dt, a_max, high)
    a = -_rail_end_limit(-a, -x, -v, dt, a_max, -low)
    return a


# ---- the trolley drive ------------------------------------------------------------------------------------------
@cached_njit(inline="always")
def _lag_segment(a, u, d, tau):
    """A first-order lag a' = (u - a) / tau driven by a constant u for the time d (tau, d in substeps): its value
    at the end and its integral over the segment (tau = 0: no lag, a = u at once)."""
    if tau <= 0.0:
        return u, u * d
    e = math.exp(-d / tau)
    return u + (a - u) * e, u * d + (a - u) * tau * (1.0 - e)


@cached_njit(inline="always")
def _past_command(ep, index):
    """The command of control step ``index`` of the episode (0 before the episode started)."""
    if index < 0:
        return 0.0
    return ep[EP_CMD + index % CMD_SLOTS]


@cached_njit(inline="always")
def _drive(st, ep, s, g, nsub, dt):
    """The drive's acceleration over global substep g (from t = g dt to (g + 1) dt): the commands of past control
    steps delayed by the dead time (D + f substeps, 0 <= f < 1), through the first-order lag (time constant tau
    substeps: the substep gets the lag's exact mean, so the trolley speed is the continuous lag's at every substep
    end), then rate-limited by the jerk limit.  Updates the lag state and the drive output in ``s``."""
    d_steps = int(ep[EP_DELAY_STEPS])
    frac = ep[EP_DELAY_FRACTION]
    tau = ep[EP_TAU] / dt
    k = g - d_steps
    a = s[S_LAG]
    if frac > 0.0 and k % nsub == 0:  # the delayed command switches inside this substep, at fraction frac
        a, first = _lag_segment(a, _past_command(ep, (k - 1) // nsub), frac, tau)
        a, second = _lag_segment(a, _past_command(ep, k // nsub), 1.0 - frac, tau)
        mean = first + second
    else:
        a, mean = _lag_segment(a, _past_command(ep, (k - 1) // nsub if frac > 0.0 else k // nsub), 1.0, tau)
    s[S_LAG] = a
    jerk = st[SET_JERK]
    if jerk < math.inf:
        step = jerk * dt
        mean = min(max(mean, s[S_DRIVE] - step), s[S_DRIVE] + step)
    s[S_DRIVE] = mean
    return mean


# ---- the hoist and the knocks -----------------------------------------------------------------------------------
@cached_njit(inline="always")
def _trapezoid(t, start, end, v_max, a_max):
    """Position and speed at time t of the fastest rest-to-rest move from ``start`` to ``end`` with speed and
    acceleration limits (a trapezoidal speed profile; triangular when the distance is short)."""
    dist = abs(end - start)
    sign = 1.0 if end >= start else -1.0
    if t <= 0.0 or dist == 0.0:
        return start, 0.0
    t_acc = v_max / a_max
    if dist < v_max * t_acc:  # triangular
        v_pk = math.sqrt(dist * a_max)
        t_acc = v_pk / a_max
        t_cruise = 0.0
    else:
        v_pk = v_max
        t_cruise = (dist - v_max * t_acc) / v_max
    t_end = 2.0 * t_acc + t_cruise
    if t < t_acc:
        pos, vel = 0.5 * a_max * t * t, a_max * t
    elif t < t_acc + t_cruise:
        pos, vel = 0.5 * a_max * t_acc * t_acc + v_pk * (t - t_acc), v_pk
    elif t < t_end:
        r = t_end - t
        pos, vel = dist - 0.5 * a_max * r * r, a_max * r
    else:
        pos, vel = dist, 0.0
    return start + sign * pos, sign * vel


@cached_njit(inline="always")
def _knock_force(st, ep, e, dt):
    """The horizontal force [N] of the episode's knocks at the end of global substep e - 1 (time e dt): knock k
    starts at substep index ep[knock_time + k] (its time rounded up to the grid) and pushes with J_k / d for the
    d / dt substep ends from there (d = knock_duration, a whole number of substeps; impulse J_k [N s]).  Integer
    indices, so a knock on the grid pushes for exactly d."""
    force = 0.0
    duration = st[SET_KNOCK_DURATION]
    n_push = int(round(duration / dt))
    for k in range(int(ep[EP_KNOCKS])):
        first = int(ep[EP_KNOCK_T + k])
        if first <= e < first + n_push:
            force += ep[EP_KNOCK_J + k] / duration
    return force


#: The env's own models, public for models of the env (the field estimator and the MPC predict with them): the
#: limits of an axis over a substep, the drive's lag over a segment, the automatic hoist move.
axis_limits = _limits
lag_segment = _lag_segment
hoist_move = _trapezoid


# ---- sensors ----------------------------------------------------------------------------------------------------
@cached_njit(inline="always")
def _quantities(p, n, s, ep, q):
    """The true values of every observable quantity (spec.QUANTITIES) of state row ``s`` into ``q``."""
    y, dy, ddy = _coordinates(s, n + 2)
    x = s[S_X]
    rope = s[S_L] - ep[EP_OFFSET]
    q[Q_TARGET_ERROR] = ep[EP_TARGET] - x
    q[Q_X] = x
    q[Q_V] = s[S_V]
    q[Q_TH] = y[n]
    q[Q_THD] = dy[n]
    q[Q_W] = _midspan(n, y)
    q[Q_WD] = _midspan(n, dy)
    q[Q_CAB] = _cabin_acceleration(p, n, ddy)
    q[Q_ROPE] = rope
    q[Q_ROPE_RATE] = s[S_LD]
    q[Q_ROPE_ERROR] = ep[EP_ROPE_TARGET] - rope
    q[Q_MASS] = ep[EP_MASS]


@cached_njit(inline="always")
def _record(p, n, s, ep, st, g, sens):
    """Store the true quantities at global substep g in the sensors' history (slot g mod history_length)."""
    slot = g % int(st[SET_HISTORY])
    _quantities(p, n, s, ep, sens[slot * N_QUANTITIES:(slot + 1) * N_QUANTITIES])


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_TWO_POW_M53 = 1.0 / 9007199254740992.0


@cached_njit(inline="always")
def _splitmix(z):
    z = z + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@cached_njit(inline="always")
def _gaussian(key, sample, channel):
    """A standard normal number that depends only on (key, sample, channel): SplitMix64 hashes and Box-Muller.
    The episode's key comes from the env's ``np_random`` at reset, so the same seed gives the same noise and a
    sample held over several control steps keeps its noise."""
    z = _splitmix(_splitmix(np.uint64(key)) + np.uint64(sample) * np.uint64(N_QUANTITIES) + np.uint64(channel))
    z2 = _splitmix(z)
    u1 = (float(z >> np.uint64(11)) + 0.5) * _TWO_POW_M53
    u2 = float(z2 >> np.uint64(11)) * _TWO_POW_M53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@cached_njit(inline="always")
def _measure(st, ep, g, sens, q):
    """What the sensors report at global substep g, into ``q``: each sensed quantity's latest sample (taken
    every period_substeps, seen latency_substeps later; before the first one arrives, the reset's) plus its
    Gaussian noise; target_error and rope_target_error follow from the measured position and rope length."""
    hist = int(st[SET_HISTORY])
    key = int(ep[EP_NOISE_KEY])
    for k in range(N_QUANTITIES):
        if k == Q_TARGET_ERROR or k == Q_ROPE_ERROR:
            continue
        lat = int(st[SET_LATENCY + k])
        per = int(st[SET_PERIOD + k])
        at = g - lat
        sample = 0 if at < 0 else at // per
        slot = (sample * per) % hist
        value = sens[slot * N_QUANTITIES + k]
        sigma = st[SET_NOISE + k]
        if sigma > 0.0:
            value += sigma * _gaussian(key, sample, k)
        q[k] = value
    q[Q_TARGET_ERROR] = ep[EP_TARGET] - q[Q_X]
    q[Q_ROPE_ERROR] = ep[EP_ROPE_TARGET] - q[Q_ROPE]


# ---- one control step -------------------------------------------------------------------------------------------
@cached_njit(inline="always")
def _substeps(p, n, s, cmd, hoist_cmd, st, ep, ctrl, wk, sens, tr):
    """Advance the state row ``s`` by the control step's Newmark substeps under the commands (the trolley's through
    the drive and its limits, the hoist's or the automatic hoist move, the knocks).

    Returns (status, most Newton iterations of a substep, and over the substeps done: integral of theta^2 dt,
    of (dynamic midspan deflection / 1 mm)^2 dt, of cabin acceleration^2 dt).  On a failure the state is garbage
    (the caller restores it)."""
    y, dy, ddy = _coordinates(s, n + 2)
    dt = ctrl[C_DT]
    beta = ctrl[C_BETA]
    gamma = ctrl[C_GAMMA]
    tol = ctrl[C_TOL]
    max_iter = int(ctrl[C_MAXITER])
    nsub = int(ctrl[C_NSUB])
    step = int(ep[EP_STEP])
    drive = ep[EP_DRIVE] > 0.5
    hoist_control = st[SET_HOIST_CONTROL] > 0.5
    auto_hoist = (not hoist_control) and ep[EP_ROPE_TARGET] != ep[EP_ROPE_START]
    knocks = ep[EP_KNOCKS] > 0.0
    sensors = st[SET_SENSORS] > 0.5
    offset = ep[EP_OFFSET]
    if drive:
        ep[EP_CMD + step % CMD_SLOTS] = cmd
    swing_int = 0.0
    defl_int = 0.0
    cabin_int = 0.0
    iters_max = 0
    for j in range(nsub):
        g = step * nsub + j
        x = s[S_X]
        v = s[S_V]
        u = _drive(st, ep, s, g, nsub, dt) if drive else cmd
        a = _limits(u, x, v, dt, st[SET_AMAX], st[SET_VMAX], st[SET_RAIL_LO], st[SET_RAIL_HI])
        lp = s[S_L]
        lpd = s[S_LD]
        if hoist_control:
            lpdd = _limits(hoist_cmd, lp - offset, lpd, dt, st[SET_HOIST_AMAX], st[SET_HOIST_VMAX],
                           st[SET_ROPE_LO], st[SET_ROPE_HI])
            lp_new = lp + lpd * dt + 0.5 * lpdd * dt * dt
            lp_new = max(min(lp_new, st[SET_ROPE_HI] + offset), st[SET_ROPE_LO] + offset)
            lpd_new = lpd + lpdd * dt
        elif auto_hoist:
            rope_new, lpd_new = _trapezoid(s[S_T] + dt - st[SET_HOIST_T0], ep[EP_ROPE_START], ep[EP_ROPE_TARGET],
                                           st[SET_HOIST_VMAX], st[SET_HOIST_AMAX])
            lp_new = rope_new + offset
            lpdd = (lpd_new - lpd) / dt
        else:
            lp_new = lp
            lpd_new = lpd
            lpdd = 0.0
        fp_new = 0.0
        if knocks and ep[EP_MASS] > 0.0:
            fp_new = _knock_force(st, ep, g + 1, dt) / ep[EP_MASS]
        # Re-solve the acceleration state where an input's acceleration jumps (the hoist's by more than its
        # round-off: l'' is a difference of sampled rates, equal only to round-off within a ramp).
        if a != s[S_A] or abs(lpdd - s[S_LDD]) > 1e-12 * (abs(lpdd) + 1e-6):
            initial_acceleration(p, x, v, a, lp, lpd, lpdd, s[S_FP], y, dy, ddy, wk)
        x_new = x + v * dt + 0.5 * a * dt * dt
        v_new = v + a * dt
        x_new = max(min(x_new, st[SET_RAIL_HI]), st[SET_RAIL_LO])
        it = newmark_substep(p, x_new, v_new, a, lp_new, lpd_new, lpdd, fp_new, y, dy, ddy, dt, beta, gamma, tol,
                             max_iter, wk)
        if it < 0:
            return it, iters_max, swing_int, defl_int, cabin_int
        iters_max = max(iters_max, it)
        s[S_T] += dt
        s[S_X] = x_new
        s[S_V] = v_new
        s[S_A] = a
        s[S_L] = lp_new
        s[S_LD] = lpd_new
        s[S_LDD] = lpdd
        s[S_FP] = fp_new
        th = y[n]
        wdyn = _midspan(n, y) - quasi_static_midspan(p, n, wk[0:n])
        cab = _cabin_acceleration(p, n, ddy)
        swing_int += th * th * dt
        defl_int += (wdyn * 1e3) * (wdyn * 1e3) * dt
        cabin_int += cab * cab * dt
        if sensors:
            _record(p, n, s, ep, st, g + 1, sens)
        if st[SET_RECORD] > 0.5:
            _trace_row(p, n, s, ep, y, dy, wdyn, cab, tr[j])
    return STATUS_OK, iters_max, swing_int, defl_int, cabin_int


@cached_njit(inline="always")
def _trace_row(p, n, s, ep, y, dy, wdyn, cab, row):
    """The substep's outputs (``TRACE``) into ``row``."""
    w = _midspan(n, y)
    row[0] = s[S_T]
    row[1] = s[S_X]
    row[2] = s[S_V]
    row[3] = s[S_A]
    row[4] = y[n]
    row[5] = dy[n]
    row[6] = s[S_X] + s[S_L] * math.sin(y[n])
    row[7] = w
    row[8] = w - wdyn
    row[9] = cab
    row[10] = s[S_L] - ep[EP_OFFSET]
    row[11] = s[S_L]
    row[12] = s[S_LD]
    row[13] = s[S_FP] * ep[EP_MASS]


@cached_njit(inline="always")
def _outputs(p, n, s, ep, iters, wk, ph):
    """The physical outputs of the state row ``s`` into ``ph`` (leaves the reward entries alone)."""
    y, dy, ddy = _coordinates(s, n + 2)
    x = s[S_X]
    lp = s[S_L]
    ph[O_T] = s[S_T]
    ph[O_X] = x
    ph[O_V] = s[S_V]
    ph[O_A] = s[S_A]
    ph[O_TH] = y[n]
    ph[O_THD] = dy[n]
    ph[O_W] = _midspan(n, y)
    ph[O_WD] = _midspan(n, dy)
    ph[O_CAB] = _cabin_acceleration(p, n, ddy)
    mode_values(x, p[P_LB], n, wk)  # phi at the trolley position
    ph[O_WSTAT] = quasi_static_midspan(p, n, wk[0:n])
    ph[O_XP] = x + lp * math.sin(y[n])
    ph[O_ITERS] = iters
    ph[O_ROPE] = lp - ep[EP_OFFSET]
    ph[O_ROPE_RATE] = s[S_LD]
    ph[O_PENDULUM] = lp
    ph[O_ROPE_TARGET] = ep[EP_ROPE_TARGET]
    ph[O_FORCE] = s[S_FP] * ep[EP_MASS]
    ph[O_DRIVE] = s[S_DRIVE] if ep[EP_DRIVE] > 0.5 else s[S_A]


@cached_njit(inline="always")
def _settled(st, ep, ph):
    """Delivered and settled: the payload hangs still at the target (spec.is_settled, with the true pendulum
    length), and the rope is at its target length and still."""
    return (is_settled(ep[EP_TARGET] - ph[O_X], ph[O_V], ph[O_PENDULUM], ph[O_TH], ph[O_THD], st[SET_POS_TOL],
                       st[SET_VEL_TOL])
            and abs(ph[O_ROPE_TARGET] - ph[O_ROPE]) <= st[SET_POS_TOL] and abs(ph[O_ROPE_RATE]) <= st[SET_VEL_TOL])


@cached_njit(inline="always")
def _episode_step(st, ep, ph, failed, fl):
    """Count the step, test delivery and the episode's end (into the flags row ``fl``); returns (progress
    towards the target as a fraction of the start distance, delivered on this step)."""
    abs_err = abs(ep[EP_TARGET] - ph[O_X])
    progress = (ep[EP_PREV_ERROR] - abs_err) / ep[EP_DISTANCE]
    ep[EP_PREV_ERROR] = abs_err
    ep[EP_STEP] += 1.0
    settled = _settled(st, ep, ph)
    delivered_now = settled and ep[EP_DELIVERED] < 0.5
    if delivered_now:
        ep[EP_DELIVERED] = 1.0
    term = failed or (settled and st[SET_TERMINATE] > 0.5)
    trunc = (not term) and ep[EP_STEP] >= st[SET_MAX_STEPS]
    fl[F_TERMINATED] = 1 if term else 0
    fl[F_TRUNCATED] = 1 if trunc else 0
    return progress, delivered_now


@cached_njit(inline="always")
def _observe(p, n, s, st, ep, nsub, sens, obs):
    """The observation: the observed quantities (settings obs_select), each encoded as (quantity - offset) /
    scale and clipped to +-OBS_BOUND; true values, or what the sensors report when sensors are active."""
    hist = int(st[SET_HISTORY])
    q = sens[hist * N_QUANTITIES:(hist + 1) * N_QUANTITIES]
    if st[SET_SENSORS] > 0.5:
        _measure(st, ep, int(ep[EP_STEP]) * nsub, sens, q)
    else:
        _quantities(p, n, s, ep, q)
    for j in range(int(st[SET_N_OBSERVED])):
        k = int(st[SET_OBS_SELECT + j])
        obs[j] = min(OBS_BOUND, max(-OBS_BOUND, (q[k] - st[SET_OBS_OFFSET + k]) / st[SET_OBS_SCALE + k]))


# ---- the step and the reset -------------------------------------------------------------------------------------
@cached_njit
def _env_step_one(b, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                  trace):
    p = pk[b]
    s = state[b]
    st = settings[b]
    ep = episode[b]
    ph = out[b]
    fl = flags[b]
    wk = work[b]
    bk = backup[b]
    sens = sensors[b]
    n = int(p[P_NMODES])
    for i in range(s.shape[0]):
        bk[i] = s[i]
    status, iters, swing_int, defl_int, cabin_int = _substeps(p, n, s, cmd[b, 0], cmd[b, 1], st, ep, ctrl, wk, sens,
                                                              trace[b])
    failed = status != STATUS_OK
    if failed:
        for i in range(s.shape[0]):
            s[i] = bk[i]
    fl[F_STATUS] = status
    _outputs(p, n, s, ep, iters, wk, ph)
    progress, delivered_now = _episode_step(st, ep, ph, failed, fl)
    ph[O_REWARD] = reward_terms(weights, progress, ctrl[C_DT] * int(ctrl[C_NSUB]), swing_int, defl_int, cabin_int,
                                abs(ph[O_XP] - ep[EP_TARGET]), fl[F_TERMINATED] + fl[F_TRUNCATED] > 0,
                                delivered_now, failed, ph[O_TERMS:O_TERMS + N_TERMS])
    _observe(p, n, s, st, ep, int(ctrl[C_NSUB]), sens, obs[b])


@cached_njit
def env_step_serial(pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors, trace):
    """Advance every crane of the batch by one control step (serial loop)."""
    for b in range(state.shape[0]):
        _env_step_one(b, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                      trace)


@cached_njit(parallel=True)
def env_step_parallel(pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                      trace):
    """Advance every crane of the batch by one control step (threads over the batch)."""
    for b in prange(state.shape[0]):
        _env_step_one(b, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                      trace)


@cached_njit
def env_reset_one(b, pk, state, settings, episode, out, obs, flags, work, sensors, ctrl, start, swing_angle,
                  swing_rate):
    """Row b at rest in static equilibrium at ``start`` with the payload at ``swing_angle`` moving at
    ``swing_rate``, a new episode (towards the target and with the drive, hoist, knocks and noise key already in
    its episode row), its outputs and its reset observation."""
    p = pk[b]
    s = state[b]
    ep = episode[b]
    ph = out[b]
    wk = work[b]
    st = settings[b]
    sens = sensors[b]
    n = int(p[P_NMODES])
    y, dy, ddy = _coordinates(s, n + 2)
    s[S_T] = 0.0
    s[S_X] = start
    s[S_V] = 0.0
    s[S_A] = 0.0
    s[S_L] = p[P_ROPE]
    s[S_LD] = 0.0
    s[S_LDD] = 0.0
    s[S_LAG] = 0.0
    s[S_DRIVE] = 0.0
    s[S_FP] = 0.0
    static_state(p, start, swing_angle, y, dy)
    dy[n] = swing_rate
    initial_acceleration(p, start, 0.0, 0.0, s[S_L], 0.0, 0.0, 0.0, y, dy, ddy, wk)
    ep[EP_PREV_ERROR] = abs(ep[EP_TARGET] - start)
    ep[EP_STEP] = 0.0
    ep[EP_DELIVERED] = 0.0
    for k in range(CMD_SLOTS):
        ep[EP_CMD + k] = 0.0
    for k in range(ph.shape[0]):
        ph[k] = 0.0
    _outputs(p, n, s, ep, 0, wk, ph)
    ph[O_WSTAT] = ph[O_W]  # at rest the deflection is the quasi-static one
    for k in range(flags.shape[1]):
        flags[b, k] = 0
    if st[SET_SENSORS] > 0.5:
        _record(p, n, s, ep, st, 0, sens)
    _observe(p, n, s, st, ep, int(ctrl[C_NSUB]), sens, obs[b])


def work_array(batch: int, n_modes: int) -> np.ndarray:
    return np.zeros((batch, work_size(n_modes)))
