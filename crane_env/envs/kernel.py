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
are shared by the batch.

The step (:func:`env_step_serial` / :func:`env_step_parallel`) runs on *chunks* of ``physics.lanes.LANES``
cranes with the batch innermost: beside the rows above, three arrays of rows of LANES numbers, one lane per crane
(``CraneBatch.lanes``: the chunk's per-crane and per-mode rows of ``physics.lanes.CHUNK``, with each crane's
packed parameters put there at its reset; ``CraneBatch.lane_steps``: ``LANE_HEAD`` and one ``SUBSTEP`` block per
substep end).  The state rows stay each crane's record: a step moves y, dy, ddy into the lanes and back.
:func:`env_step_rows_serial` is the same step crane by crane (the numbers of the chunked step, to the bit:
``tests/test_chunk_step.py``); the single env runs it (one lane of a chunk measured about 15 % slower than it
relative to Pendulum-v1), so the vector/single identity tests compare the two forms.

Field conditions (docs/field_conditions.md) that are off cost a branch each: with all of them off the step computes
exactly the numbers it did before they existed (tests/test_reference.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..physics._jit import cached_njit, row_view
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
from ..physics.lanes import (
    LANES,
    R_AC,
    R_ACTIVE,
    R_FP,
    R_ITERS,
    R_LP,
    R_LPD,
    R_LPDD,
    R_MASK,
    R_P,
    R_VC,
    R_XC,
    _U,
    array_row,
    initial_acceleration_chunk,
    newmark_substep_chunk,
)
from ..physics.layout import Layout
from ..physics.params import (
    P_CABIN,
    P_G,
    P_HEADER,
    P_LB,
    P_NMODES,
    P_PAYLOAD,
    P_ROPE,
    P_TROLLEY,
    quasi_static_midspan,
)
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

CONTROL = Layout("substeps", "dt", "newmark_beta", "newmark_gamma", "newton_tol", "newton_max_iter", "fast_trig")
C_NSUB = CONTROL.index("substeps")
C_DT = CONTROL.index("dt")
C_BETA = CONTROL.index("newmark_beta")
C_GAMMA = CONTROL.index("newmark_gamma")
C_TOL = CONTROL.index("newton_tol")
C_MAXITER = CONTROL.index("newton_max_iter")
#: 1 (``EnvConfig.fast_trig``, the default): the substeps take the equations' sines and cosines from the inline
#: ``physics.trig.sin_cos`` (within 1 ulp of the C library's, vectorisable), in the chunked step and the
#: crane-by-crane step alike (bit for bit the same numbers); 0: from the C library (``physics.simulate``'s).
C_FAST_TRIG = CONTROL.index("fast_trig")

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
def _quantity_values(ep, x, v, lp, lpd, th, thd, w, wd, cab, q):
    """Every observable quantity (spec.QUANTITIES) into ``q`` from the trolley position and speed, the pendulum
    length and rate, the swing angle and rate, the midspan deflection and its rate and the cabin acceleration."""
    rope = lp - ep[EP_OFFSET]
    q[Q_TARGET_ERROR] = ep[EP_TARGET] - x
    q[Q_X] = x
    q[Q_V] = v
    q[Q_TH] = th
    q[Q_THD] = thd
    q[Q_W] = w
    q[Q_WD] = wd
    q[Q_CAB] = cab
    q[Q_ROPE] = rope
    q[Q_ROPE_RATE] = lpd
    q[Q_ROPE_ERROR] = ep[EP_ROPE_TARGET] - rope
    q[Q_MASS] = ep[EP_MASS]


@cached_njit(inline="always")
def _quantities(p, n, s, ep, q):
    """The true values of every observable quantity (spec.QUANTITIES) of state row ``s`` into ``q``."""
    y, dy, ddy = _coordinates(s, n + 2)
    _quantity_values(ep, s[S_X], s[S_V], s[S_L], s[S_LD], y[n], dy[n], _midspan(n, y), _midspan(n, dy),
                     _cabin_acceleration(p, n, ddy), q)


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
def _gaussian_keyed(episode_hash, sample, channel):
    """:func:`_gaussian` from the episode key's first hash, ``_splitmix(key)`` (the same for every sample and
    channel of the episode: computed once per reading)."""
    z = _splitmix(episode_hash + np.uint64(sample) * np.uint64(N_QUANTITIES) + np.uint64(channel))
    z2 = _splitmix(z)
    u1 = (float(z >> np.uint64(11)) + 0.5) * _TWO_POW_M53
    u2 = float(z2 >> np.uint64(11)) * _TWO_POW_M53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@cached_njit(inline="always")
def _gaussian(key, sample, channel):
    """A standard normal number that depends only on (key, sample, channel): SplitMix64 hashes and Box-Muller.
    The episode's key comes from the env's ``np_random`` at reset, so the same seed gives the same noise and a
    sample held over several control steps keeps its noise."""
    return _gaussian_keyed(_splitmix(np.uint64(key)), sample, channel)


@cached_njit(inline="always")
def _measure(st, ep, g, sens, q):
    """What the sensors report at global substep g, into ``q``: each sensed quantity's latest sample (taken
    every period_substeps, seen latency_substeps later; before the first one arrives, the reset's) plus its
    Gaussian noise; target_error and rope_target_error follow from the measured position and rope length.

    Substep g's slot in the history is g mod history_length, and history_length > latency + period - 1 for every
    quantity (EnvConfig), so each sample's slot follows from it by one subtraction and at most one wrap: one
    integer division per reading, one more per quantity sampled slower than every substep."""
    hist = int(st[SET_HISTORY])
    episode_hash = _splitmix(np.uint64(int(ep[EP_NOISE_KEY])))
    g_slot = g % hist
    for k in range(N_QUANTITIES):
        if k == Q_TARGET_ERROR or k == Q_ROPE_ERROR:
            continue
        lat = int(st[SET_LATENCY + k])
        per = int(st[SET_PERIOD + k])
        at = g - lat
        if at < 0:
            sample = 0
            slot = 0
        else:
            # sample = at // per; its slot (sample * per) mod hist = (g mod hist) - lat - (at mod per), wrapped
            sample = at if per == 1 else at // per
            slot = g_slot - lat - (at - sample * per)
            if slot < 0:
                slot += hist
        value = sens[slot * N_QUANTITIES + k]
        sigma = st[SET_NOISE + k]
        if sigma > 0.0:
            value += sigma * _gaussian_keyed(episode_hash, sample, k)
        q[k] = value
    q[Q_TARGET_ERROR] = ep[EP_TARGET] - q[Q_X]
    q[Q_ROPE_ERROR] = ep[EP_ROPE_TARGET] - q[Q_ROPE]


# ---- one control step -------------------------------------------------------------------------------------------
@cached_njit(inline="always")
def _substep_inputs(s, cmd, hoist_cmd, st, ep, g, nsub, dt, drive, hoist_control, auto_hoist, knocks):
    """The inputs of global substep g of the state row ``s`` (the trolley's acceleration through the drive and
    its limits, the pendulum length from the hoist's command or the automatic hoist move, the knocks' force per
    payload mass): returns (a, x_new, v_new, lp_new, lpd_new, lpdd, fp_new, whether the acceleration state must
    be re-solved first).  Updates the drive's state in ``s``; these inputs do not depend on the swing or the beam,
    so all substeps of a step can be computed before their physics."""
    x = s[S_X]
    v = s[S_V]
    offset = ep[EP_OFFSET]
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
    resolve = a != s[S_A] or abs(lpdd - s[S_LDD]) > 1e-12 * (abs(lpdd) + 1e-6)
    x_new = x + v * dt + 0.5 * a * dt * dt
    v_new = v + a * dt
    x_new = max(min(x_new, st[SET_RAIL_HI]), st[SET_RAIL_LO])
    return a, x_new, v_new, lp_new, lpd_new, lpdd, fp_new, resolve


@cached_njit(inline="always")
def _put_inputs(s, dt, a, x_new, v_new, lp_new, lpd_new, lpdd, fp_new):
    """The state row's time and inputs (trolley, pendulum length, force per payload mass) at the end of a substep."""
    s[S_T] += dt
    s[S_X] = x_new
    s[S_V] = v_new
    s[S_A] = a
    s[S_L] = lp_new
    s[S_LD] = lpd_new
    s[S_LDD] = lpdd
    s[S_FP] = fp_new


@cached_njit(inline="always")
def _step_modes(st, ep, cmd):
    """Which field conditions a step of this crane uses: (drive, hoist_control, auto_hoist, knocks); records the
    trolley command in the drive's history."""
    drive = ep[EP_DRIVE] > 0.5
    hoist_control = st[SET_HOIST_CONTROL] > 0.5
    auto_hoist = (not hoist_control) and ep[EP_ROPE_TARGET] != ep[EP_ROPE_START]
    knocks = ep[EP_KNOCKS] > 0.0
    if drive:
        ep[EP_CMD + int(ep[EP_STEP]) % CMD_SLOTS] = cmd
    return drive, hoist_control, auto_hoist, knocks


@cached_njit(inline="always")
def _substeps(p, n, s, cmd, hoist_cmd, st, ep, ctrl, wk, sens, tr):
    """Advance the state row ``s`` by the control step's Newmark substeps under the commands (the trolley's through
    the drive and its limits, the hoist's or the automatic hoist move, the knocks), crane by crane: the reference
    of the chunked step (:func:`env_step_serial`), which computes the same numbers.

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
    fast_trig = ctrl[C_FAST_TRIG] > 0.5
    step = int(ep[EP_STEP])
    drive, hoist_control, auto_hoist, knocks = _step_modes(st, ep, cmd)
    sensors = st[SET_SENSORS] > 0.5
    swing_int = 0.0
    defl_int = 0.0
    cabin_int = 0.0
    iters_max = 0
    for j in range(nsub):
        g = step * nsub + j
        x = s[S_X]
        v = s[S_V]
        lp = s[S_L]
        lpd = s[S_LD]
        a, x_new, v_new, lp_new, lpd_new, lpdd, fp_new, resolve = _substep_inputs(
            s, cmd, hoist_cmd, st, ep, g, nsub, dt, drive, hoist_control, auto_hoist, knocks)
        if resolve:
            initial_acceleration(p, x, v, a, lp, lpd, lpdd, s[S_FP], y, dy, ddy, wk, fast_trig)
        it = newmark_substep(p, x_new, v_new, a, lp_new, lpd_new, lpdd, fp_new, y, dy, ddy, dt, beta, gamma, tol,
                             max_iter, wk, fast_trig)
        if it < 0:
            return it, iters_max, swing_int, defl_int, cabin_int
        iters_max = max(iters_max, it)
        _put_inputs(s, dt, a, x_new, v_new, lp_new, lpd_new, lpdd, fp_new)
        th = y[n]
        w = _midspan(n, y)
        wdyn = w - quasi_static_midspan(p, n, wk[0:n])
        cab = _cabin_acceleration(p, n, ddy)
        swing_int += th * th * dt
        defl_int += (wdyn * 1e3) * (wdyn * 1e3) * dt
        cabin_int += cab * cab * dt
        if sensors:
            _record(p, n, s, ep, st, g + 1, sens)
        if st[SET_RECORD] > 0.5:
            _trace_values(ep, s[S_T], s[S_X], s[S_V], s[S_A], th, dy[n], w, wdyn, cab, s[S_L], s[S_LD], s[S_FP],
                          tr[j])
    return STATUS_OK, iters_max, swing_int, defl_int, cabin_int


@cached_njit(inline="always")
def _trace_values(ep, t, x, v, a, th, thd, w, wdyn, cab, lp, lpd, fp, row):
    """A substep's outputs (``TRACE``) into ``row``."""
    row[0] = t
    row[1] = x
    row[2] = v
    row[3] = a
    row[4] = th
    row[5] = thd
    row[6] = x + lp * math.sin(th)
    row[7] = w
    row[8] = w - wdyn
    row[9] = cab
    row[10] = lp - ep[EP_OFFSET]
    row[11] = lp
    row[12] = lpd
    row[13] = fp * ep[EP_MASS]


@cached_njit(inline="always")
def _outputs(p, n, s, ep, iters, wk, ph, fast_trig):
    """The physical outputs of the state row ``s`` into ``ph`` (leaves the reward entries alone); the mode shapes
    at the trolley with the substeps' sine and cosine (``fast_trig``: the substep trace's quasi-static deflection
    is the same number)."""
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
    mode_values(x, p[P_LB], n, wk, fast_trig)  # phi at the trolley position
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
@cached_njit(inline="always")
def _finish_step(p, n, s, st, ep, ctrl, weights, ph, fl, wk, sens, ob, status, iters, swing_int, defl_int,
                 cabin_int):
    """After the substeps of row ``s`` (restored by the caller on a failure): status flag, outputs, the episode's
    bookkeeping, the reward and its terms, the observation."""
    failed = status != STATUS_OK
    fl[F_STATUS] = status
    _outputs(p, n, s, ep, iters, wk, ph, ctrl[C_FAST_TRIG] > 0.5)
    progress, delivered_now = _episode_step(st, ep, ph, failed, fl)
    ph[O_REWARD] = reward_terms(weights, progress, ctrl[C_DT] * int(ctrl[C_NSUB]), swing_int, defl_int, cabin_int,
                                abs(ph[O_XP] - ep[EP_TARGET]), fl[F_TERMINATED] + fl[F_TRUNCATED] > 0,
                                delivered_now, failed, ph[O_TERMS:O_TERMS + N_TERMS])
    _observe(p, n, s, st, ep, int(ctrl[C_NSUB]), sens, ob)


@cached_njit
def _env_step_one(b, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                  trace):
    """One control step of crane b, crane by crane (the reference of the chunked step)."""
    p = row_view(pk, b)
    s = row_view(state, b)
    st = row_view(settings, b)
    ep = row_view(episode, b)
    wk = row_view(work, b)
    bk = row_view(backup, b)
    sens = row_view(sensors, b)
    n = int(p[P_NMODES])
    for i in range(s.shape[0]):
        bk[i] = s[i]
    status, iters, swing_int, defl_int, cabin_int = _substeps(p, n, s, cmd[b, 0], cmd[b, 1], st, ep, ctrl, wk, sens,
                                                              row_view(trace, b))
    if status != STATUS_OK:
        for i in range(s.shape[0]):
            s[i] = bk[i]
    _finish_step(p, n, s, st, ep, ctrl, weights, row_view(out, b), row_view(flags, b), wk, sens, row_view(obs, b),
                 status, iters, swing_int, defl_int, cabin_int)


@cached_njit
def env_step_rows_serial(pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                         trace):
    """Advance every crane of the batch by one control step, crane by crane: the single env's step, with the
    numbers of the chunked :func:`env_step_serial` to the bit."""
    for b in range(state.shape[0]):
        _env_step_one(b, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                      trace)


@cached_njit(parallel=True)
def env_step_rows_parallel(pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                           trace):
    """:func:`env_step_rows_serial` with threads over the batch."""
    for b in prange(state.shape[0]):
        _env_step_one(np.int64(b), pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup,
                      sensors, trace)


# ---- the chunked step: LANES cranes at once, the batch innermost -------------------------------------------------
#: Per chunk and lane, beside the chunk arrays of ``physics.lanes``: whether the lane is still integrating this
#: step, its status and the substep it failed at (n_substeps if none), then one block of ``SUBSTEP`` rows per
#: substep end (block 0: the start of the step).
LANE_HEAD = Layout("alive", "status", "failed_at")
SUBSTEP = Layout("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "pendulum_length",
                 "pendulum_rate", "pendulum_acceleration", "force_per_mass", "resolve", "iterations",
                 "swing_angle", "swing_rate", "midspan_deflection", "midspan_velocity", "dynamic_midspan",
                 "cabin_acceleration")
L_ALIVE = LANE_HEAD.index("alive") * LANES
L_STATUS = LANE_HEAD.index("status") * LANES
L_FAILED = LANE_HEAD.index("failed_at") * LANES
U_T = SUBSTEP.index("time") * LANES
U_X = SUBSTEP.index("trolley_position") * LANES
U_V = SUBSTEP.index("trolley_velocity") * LANES
U_A = SUBSTEP.index("trolley_acceleration") * LANES
U_L = SUBSTEP.index("pendulum_length") * LANES
U_LD = SUBSTEP.index("pendulum_rate") * LANES
U_LDD = SUBSTEP.index("pendulum_acceleration") * LANES
U_FP = SUBSTEP.index("force_per_mass") * LANES
U_RESOLVE = SUBSTEP.index("resolve") * LANES
U_ITERS = SUBSTEP.index("iterations") * LANES
U_TH = SUBSTEP.index("swing_angle") * LANES
U_THD = SUBSTEP.index("swing_rate") * LANES
U_W = SUBSTEP.index("midspan_deflection") * LANES
U_WD = SUBSTEP.index("midspan_velocity") * LANES
U_WDYN = SUBSTEP.index("dynamic_midspan") * LANES
U_CAB = SUBSTEP.index("cabin_acceleration") * LANES
_BLOCK = SUBSTEP.size * LANES
_HEAD = LANE_HEAD.size * LANES
# The chunk rows the step uses (in numbers: row * LANES).
_XC, _VC, _AC, _LP, _LPD, _LPDD, _FPR = (r * LANES for r in (R_XC, R_VC, R_AC, R_LP, R_LPD, R_LPDD, R_FP))
_ACTIVE, _ITERS, _MASK = R_ACTIVE * LANES, R_ITERS * LANES, R_MASK * LANES
_PT, _PP, _PC, _PG = ((R_P + k) * LANES for k in (P_TROLLEY, P_PAYLOAD, P_CABIN, P_G))
_K0, _D0, _Y, _DY, _DDY, _PHI = (array_row(name) * LANES for name in ("modal_stiffness", "cabin_mode_shape", "y",
                                                                       "dy", "ddy", "phi"))


def lane_step_rows(n_substeps: int) -> int:
    """Rows per chunk of the chunked step's per-lane array (``LANE_HEAD``, then n_substeps + 1 ``SUBSTEP`` blocks)."""
    return LANE_HEAD.size + (int(n_substeps) + 1) * SUBSTEP.size


@cached_njit(inline="always")
def _put_block(E, o, j, s):
    """The substep-end row block at offset o, lane j, from the state row ``s``'s scalars."""
    E[o + U_T + j] = s[S_T]
    E[o + U_X + j] = s[S_X]
    E[o + U_V + j] = s[S_V]
    E[o + U_A + j] = s[S_A]
    E[o + U_L + j] = s[S_L]
    E[o + U_LD + j] = s[S_LD]
    E[o + U_LDD + j] = s[S_LDD]
    E[o + U_FP + j] = s[S_FP]


@cached_njit(inline="always")
def _load_inputs(S, bs, E, kin, acc, nl):
    """The lanes' input rows from the substep-end blocks: the kinematics (trolley position and speed, pendulum
    length and rate, force per payload mass) of the block at ``kin``, the accelerations of the block at ``acc``."""
    for j in range(nl):
        S[_U(bs + _XC + j)] = E[_U(kin + U_X + j)]
        S[_U(bs + _VC + j)] = E[_U(kin + U_V + j)]
        S[_U(bs + _AC + j)] = E[_U(acc + U_A + j)]
        S[_U(bs + _LP + j)] = E[_U(kin + U_L + j)]
        S[_U(bs + _LPD + j)] = E[_U(kin + U_LD + j)]
        S[_U(bs + _LPDD + j)] = E[_U(acc + U_LDD + j)]
        S[_U(bs + _FPR + j)] = E[_U(kin + U_FP + j)]


@cached_njit(error_model="numpy")
def _env_step_chunk(c, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                    trace, S3, M3, E3):
    """One control step of the cranes of chunk c (lanes j = cranes c * LANES + j): per lane, every substep's
    inputs (the drive, the limits, the hoist, the knocks do not depend on the swing or the beam); then per
    substep the acceleration re-solve of the lanes whose input acceleration jumped and the Newton-iterated
    Newmark substep of the lanes still integrating (``physics.lanes``, every lane bit for bit the scalar code),
    and the substep's outputs as row loops; then per lane the integrals, the sensors' history, the trace and the
    step's outputs, reward and observation.  A lane that fails stops where the crane-by-crane step
    (:func:`_env_step_one`) returns, and gets its state back: the same numbers, crane for crane."""
    batch = state.shape[0]
    b0 = c * LANES
    nl = min(LANES, batch - b0)
    n = int(pk[b0, P_NMODES])
    m = n + 2
    dt = ctrl[C_DT]
    beta = ctrl[C_BETA]
    gamma = ctrl[C_GAMMA]
    tol = ctrl[C_TOL]
    max_iter = int(ctrl[C_MAXITER])
    nsub = int(ctrl[C_NSUB])
    fast_trig = ctrl[C_FAST_TRIG] > 0.5
    S = S3.reshape(S3.size)
    M = M3.reshape(M3.size)
    E = E3.reshape(E3.size)
    bs = c * S3.shape[1] * LANES
    bm = c * M3.shape[1] * LANES
    be = c * E3.shape[1] * LANES
    # ---- per lane: the state into the lanes, every substep's inputs
    for j in range(nl):
        b = b0 + j
        s = row_view(state, b)
        st = row_view(settings, b)
        ep = row_view(episode, b)
        bk = row_view(backup, b)
        for i in range(s.shape[0]):
            bk[i] = s[i]
        for i in range(m):
            M[bm + _Y + i * LANES + j] = s[S_Y + i]
            M[bm + _DY + i * LANES + j] = s[S_Y + m + i]
            M[bm + _DDY + i * LANES + j] = s[S_Y + 2 * m + i]
        E[be + L_ALIVE + j] = 1.0
        E[be + L_STATUS + j] = STATUS_OK
        E[be + L_FAILED + j] = nsub
        _put_block(E, be + _HEAD, j, s)
        u = cmd[b, 0]
        hoist_cmd = cmd[b, 1]
        drive, hoist_control, auto_hoist, knocks = _step_modes(st, ep, u)
        step = int(ep[EP_STEP])
        for k in range(nsub):
            a, x_new, v_new, lp_new, lpd_new, lpdd, fp_new, resolve = _substep_inputs(
                s, u, hoist_cmd, st, ep, step * nsub + k, nsub, dt, drive, hoist_control, auto_hoist, knocks)
            _put_inputs(s, dt, a, x_new, v_new, lp_new, lpd_new, lpdd, fp_new)
            o = be + _HEAD + (k + 1) * _BLOCK
            _put_block(E, o, j, s)
            E[o + U_RESOLVE + j] = 1.0 if resolve else 0.0
    # ---- per substep: the physics of the chunk
    for k in range(nsub):
        o = be + _HEAD + k * _BLOCK  # the substep's start
        w = o + _BLOCK  # its end
        count = 0
        for j in range(nl):
            r = E[w + U_RESOLVE + j] > 0.5 and E[be + L_ALIVE + j] > 0.5
            S[bs + _MASK + j] = 1.0 if r else 0.0
            if r:
                count += 1
        if count > 0:  # initial_acceleration at the old kinematics with the new accelerations
            _load_inputs(S, bs, E, o, w, nl)
            initial_acceleration_chunk(S, bs, M, bm, n, nl, fast_trig)
        _load_inputs(S, bs, E, w, w, nl)
        for j in range(nl):
            S[_U(bs + _ACTIVE + j)] = E[_U(be + L_ALIVE + j)]
        newmark_substep_chunk(S, bs, M, bm, n, nl, dt, beta, gamma, tol, max_iter, fast_trig)
        for j in range(nl):
            if E[be + L_ALIVE + j] > 0.5:
                it = S[bs + _ITERS + j]
                E[w + U_ITERS + j] = it
                if it < 0.0:
                    E[be + L_ALIVE + j] = 0.0
                    E[be + L_STATUS + j] = it
                    E[be + L_FAILED + j] = k
        # the substep's outputs (_midspan, quasi_static_midspan, _cabin_acceleration as row loops)
        for j in range(nl):
            E[_U(w + U_TH + j)] = M[_U(bm + _Y + n * LANES + j)]
            E[_U(w + U_THD + j)] = M[_U(bm + _DY + n * LANES + j)]
            E[_U(w + U_W + j)] = 0.0
            E[_U(w + U_WD + j)] = 0.0
            E[_U(w + U_WDYN + j)] = 0.0
            E[_U(w + U_CAB + j)] = M[_U(bm + _DDY + (n + 1) * LANES + j)]
        for i in range(0, n, 2):
            sign = 1.0 if (i % 4) == 0 else -1.0
            for j in range(nl):
                E[_U(w + U_W + j)] += sign * M[_U(bm + _Y + i * LANES + j)]
                E[_U(w + U_WD + j)] += sign * M[_U(bm + _DY + i * LANES + j)]
                g = S[_U(bs + _PG + j)]
                load = ((S[_U(bs + _PT + j)] + S[_U(bs + _PP + j)]) * g * M[_U(bm + _PHI + i * LANES + j)]
                        + S[_U(bs + _PC + j)] * g * M[_U(bm + _D0 + i * LANES + j)])
                E[_U(w + U_WDYN + j)] += sign * (load / M[_U(bm + _K0 + i * LANES + j)])
        for j in range(nl):
            E[_U(w + U_WDYN + j)] = E[_U(w + U_W + j)] - E[_U(w + U_WDYN + j)]
        for i in range(n):
            for j in range(nl):
                E[_U(w + U_CAB + j)] += M[_U(bm + _D0 + i * LANES + j)] * M[_U(bm + _DDY + i * LANES + j)]
    # ---- per lane: integrals, sensors, trace, the state back into its row, the step's outputs
    for j in range(nl):
        b = b0 + j
        s = row_view(state, b)
        st = row_view(settings, b)
        ep = row_view(episode, b)
        sens = row_view(sensors, b)
        status = int(E[be + L_STATUS + j])
        done = int(E[be + L_FAILED + j])
        sensing = st[SET_SENSORS] > 0.5
        record = st[SET_RECORD] > 0.5
        hist = int(st[SET_HISTORY])
        slot = (int(ep[EP_STEP]) * nsub) % hist  # the history slot of substep end k + 1: slot + 1 + k, wrapped
        iters_max = 0
        swing_int = 0.0
        defl_int = 0.0
        cabin_int = 0.0
        for k in range(done):
            w = be + _HEAD + (k + 1) * _BLOCK + j
            iters_max = max(iters_max, int(E[w + U_ITERS]))
            th = E[w + U_TH]
            wdyn = E[w + U_WDYN]
            cab = E[w + U_CAB]
            swing_int += th * th * dt
            defl_int += (wdyn * 1e3) * (wdyn * 1e3) * dt
            cabin_int += cab * cab * dt
            if sensing:
                slot = slot + 1 if slot + 1 < hist else 0
                _quantity_values(ep, E[w + U_X], E[w + U_V], E[w + U_L], E[w + U_LD], th, E[w + U_THD], E[w + U_W],
                                 E[w + U_WD], cab, sens[slot * N_QUANTITIES:(slot + 1) * N_QUANTITIES])
            if record:
                _trace_values(ep, E[w + U_T], E[w + U_X], E[w + U_V], E[w + U_A], th, E[w + U_THD], E[w + U_W],
                              wdyn, cab, E[w + U_L], E[w + U_LD], E[w + U_FP], row_view(row_view(trace, b), k))
        if status != STATUS_OK:
            bk = row_view(backup, b)
            for i in range(s.shape[0]):
                s[i] = bk[i]
        else:
            for i in range(m):
                s[S_Y + i] = M[bm + _Y + i * LANES + j]
                s[S_Y + m + i] = M[bm + _DY + i * LANES + j]
                s[S_Y + 2 * m + i] = M[bm + _DDY + i * LANES + j]
        _finish_step(row_view(pk, b), n, s, st, ep, ctrl, weights, row_view(out, b), row_view(flags, b),
                     row_view(work, b), sens, row_view(obs, b), status, iters_max, swing_int, defl_int, cabin_int)


@cached_njit
def env_step_serial(pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors, trace,
                    S3, M3, E3):
    """Advance every crane of the batch by one control step, chunk by chunk (``LANES`` cranes at once)."""
    for c in range(S3.shape[0]):
        _env_step_chunk(c, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                        trace, S3, M3, E3)


@cached_njit(parallel=True)
def env_step_parallel(pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup, sensors,
                      trace, S3, M3, E3):
    """:func:`env_step_serial` with threads over the chunks."""
    for c in prange(S3.shape[0]):  # prange's index is unsigned: int64 keeps to the serial kernel's compilation
        _env_step_chunk(np.int64(c), pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup,
                        sensors, trace, S3, M3, E3)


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
    fast_trig = ctrl[C_FAST_TRIG] > 0.5
    initial_acceleration(p, start, 0.0, 0.0, s[S_L], 0.0, 0.0, 0.0, y, dy, ddy, wk, fast_trig)
    ep[EP_PREV_ERROR] = abs(ep[EP_TARGET] - start)
    ep[EP_STEP] = 0.0
    ep[EP_DELIVERED] = 0.0
    for k in range(CMD_SLOTS):
        ep[EP_CMD + k] = 0.0
    for k in range(ph.shape[0]):
        ph[k] = 0.0
    _outputs(p, n, s, ep, 0, wk, ph, fast_trig)
    ph[O_WSTAT] = ph[O_W]  # at rest the deflection is the quasi-static one
    for k in range(flags.shape[1]):
        flags[b, k] = 0
    if st[SET_SENSORS] > 0.5:
        _record(p, n, s, ep, st, 0, sens)
    _observe(p, n, s, st, ep, int(ctrl[C_NSUB]), sens, obs[b])


def work_array(batch: int, n_modes: int) -> np.ndarray:
    return np.zeros((batch, work_size(n_modes)))
