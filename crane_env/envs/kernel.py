"""The batched environment step that both ``LadleCraneEnv`` (batch of one) and ``LadleCraneVectorEnv`` (batch of
B) call, and the reset of one row.

Each crane b of a batch is a row of each of these arrays, whose fields are declared once, below, as a
:class:`~crane_env.physics.layout.Layout` (the index constants follow from them):

==========  =================  ===================================================================================
array       layout             contents
==========  =================  ===================================================================================
pk          physics.params     the packed crane parameters of the episode (``CraneParams.packed()``)
state       ``STATE``          time, trolley kinematics, then the generalised coordinates y, dy, ddy (N + 2 each)
settings    ``SETTINGS``       fixed per env: limits, tolerances, step limit, observation offsets and scales
episode     ``EPISODE``        the episode so far: target, start distance, previous error, step, delivered
out         ``OUT``            the physical outputs, the reward and its named terms (the env's info)
obs         spec.OBSERVATION   the observation, float32
flags       ``FLAGS``          terminated, truncated, physics status (int64)
work        --                 Newton work space (``physics.equations.work_size``)
backup      ``STATE``          the state before the step (restored on a physics failure)
==========  =================  ===================================================================================

``ctrl`` (``CONTROL``: substeps, Newmark settings, Newton tolerance) and ``weights`` (``rewards.WEIGHT_NAMES``)
are shared by the batch.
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
from .rewards import N_TERMS, REWARD_TERMS, reward_terms
from .spec import OBS_BOUND, OBS_INDEX, OBS_SIZE, is_settled

# ---- layouts ----------------------------------------------------------------------------------------------------
STATE = Layout("time", "trolley_position", "trolley_velocity", "trolley_acceleration", arrays=("y", "dy", "ddy"))
S_T = STATE.index("time")
S_X = STATE.index("trolley_position")
S_V = STATE.index("trolley_velocity")
S_A = STATE.index("trolley_acceleration")
S_Y = STATE.array_offset("y", 0)  # y, dy, ddy follow, each n_modes + 2 long


def state_size(n_modes: int) -> int:
    return STATE.row_size(n_modes + 2)


SETTINGS = Layout("max_acceleration", "max_speed", "rail_low", "rail_high", "position_tolerance",
                  "velocity_tolerance", "max_steps", "terminate_on_delivery", ("obs_offset", OBS_SIZE),
                  ("obs_scale", OBS_SIZE))
SET_AMAX = SETTINGS.index("max_acceleration")
SET_VMAX = SETTINGS.index("max_speed")
SET_RAIL_LO = SETTINGS.index("rail_low")
SET_RAIL_HI = SETTINGS.index("rail_high")
SET_POS_TOL = SETTINGS.index("position_tolerance")
SET_VEL_TOL = SETTINGS.index("velocity_tolerance")
SET_MAX_STEPS = SETTINGS.index("max_steps")
SET_TERMINATE = SETTINGS.index("terminate_on_delivery")
SET_OBS_OFFSET = SETTINGS.index("obs_offset")
SET_OBS_SCALE = SETTINGS.index("obs_scale")

EPISODE = Layout("target", "distance", "previous_error", "step", "delivered")
EP_TARGET = EPISODE.index("target")
EP_DISTANCE = EPISODE.index("distance")
EP_PREV_ERROR = EPISODE.index("previous_error")
EP_STEP = EPISODE.index("step")
EP_DELIVERED = EPISODE.index("delivered")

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
              "quasi_static_deflection", "payload_position", "newton_iterations")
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
O_REWARD = OUT.index("reward")
O_TERMS = OUT.index("reward_" + REWARD_TERMS[0])

FLAGS = Layout("terminated", "truncated", "status")
F_TERMINATED = FLAGS.index("terminated")
F_TRUNCATED = FLAGS.index("truncated")
F_STATUS = FLAGS.index("status")

# The observation entries the kernel encodes (crane_env.envs.spec.OBSERVATION).
OB_TARGET_ERROR = OBS_INDEX["target_error"]
OB_X = OBS_INDEX["trolley_position"]
OB_V = OBS_INDEX["trolley_velocity"]
OB_TH = OBS_INDEX["swing_angle"]
OB_THD = OBS_INDEX["swing_rate"]
OB_W = OBS_INDEX["midspan_deflection"]
OB_WD = OBS_INDEX["midspan_velocity"]
OB_CAB = OBS_INDEX["cabin_acceleration"]
OB_ROPE = OBS_INDEX["rope_length"]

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
def _limits(cmd, x, v, dt, st):
    """The acceleration the trolley actually takes over one substep: the command, cut by the speed limit and
    then by the rail-end brake, which looks one substep ahead (see LadleCraneEnv's docstring)."""
    v_max = st[SET_VMAX]
    a = cmd
    v_new = v + a * dt
    if v_new > v_max:
        a = (v_max - v) / dt
    elif v_new < -v_max:
        a = (-v_max - v) / dt
    a = _rail_end_limit(a, x, v, dt, st[SET_AMAX], st[SET_RAIL_HI])
    a = -_rail_end_limit(-a, -x, -v, dt, st[SET_AMAX], -st[SET_RAIL_LO])
    return a


@cached_njit(inline="always")
def _substeps(p, n, s, cmd, st, ctrl, wk):
    """Advance the state row ``s`` by the control step's Newmark substeps under the (limited) command.

    Returns (status, most Newton iterations of a substep, and over the substeps done: integral of theta^2 dt,
    of (dynamic midspan deflection / 1 mm)^2 dt, of cabin acceleration^2 dt).  On a failure the state is garbage
    (the caller restores it)."""
    y, dy, ddy = _coordinates(s, n + 2)
    dt = ctrl[C_DT]
    beta = ctrl[C_BETA]
    gamma = ctrl[C_GAMMA]
    tol = ctrl[C_TOL]
    max_iter = int(ctrl[C_MAXITER])
    swing_int = 0.0
    defl_int = 0.0
    cabin_int = 0.0
    iters_max = 0
    for _ in range(int(ctrl[C_NSUB])):
        x = s[S_X]
        v = s[S_V]
        a = _limits(cmd, x, v, dt, st)
        if a != s[S_A]:
            initial_acceleration(p, x, v, a, p[P_ROPE], 0.0, 0.0, 0.0, y, dy, ddy, wk)
        x_new = x + v * dt + 0.5 * a * dt * dt
        v_new = v + a * dt
        x_new = max(min(x_new, st[SET_RAIL_HI]), st[SET_RAIL_LO])
        it = newmark_substep(p, x_new, v_new, a, p[P_ROPE], 0.0, 0.0, 0.0, y, dy, ddy, dt, beta, gamma, tol, max_iter, wk)
        if it < 0:
            return it, iters_max, swing_int, defl_int, cabin_int
        iters_max = max(iters_max, it)
        s[S_T] += dt
        s[S_X] = x_new
        s[S_V] = v_new
        s[S_A] = a
        th = y[n]
        wdyn = _midspan(n, y) - quasi_static_midspan(p, n, wk[0:n])
        cab = _cabin_acceleration(p, n, ddy)
        swing_int += th * th * dt
        defl_int += (wdyn * 1e3) * (wdyn * 1e3) * dt
        cabin_int += cab * cab * dt
    return STATUS_OK, iters_max, swing_int, defl_int, cabin_int


@cached_njit(inline="always")
def _outputs(p, n, s, iters, wk, ph):
    """The physical outputs of the state row ``s`` into ``ph`` (leaves the reward entries alone)."""
    y, dy, ddy = _coordinates(s, n + 2)
    x = s[S_X]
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
    ph[O_XP] = x + p[P_ROPE] * math.sin(y[n])
    ph[O_ITERS] = iters


@cached_njit(inline="always")
def _settled(st, ep, rope, ph):
    return is_settled(ep[EP_TARGET] - ph[O_X], ph[O_V], rope, ph[O_TH], ph[O_THD], st[SET_POS_TOL],
                      st[SET_VEL_TOL])


@cached_njit(inline="always")
def _episode_step(st, ep, rope, ph, failed, fl):
    """Count the step, test delivery and the episode's end (into the flags row ``fl``); returns (progress
    towards the target as a fraction of the start distance, delivered on this step)."""
    abs_err = abs(ep[EP_TARGET] - ph[O_X])
    progress = (ep[EP_PREV_ERROR] - abs_err) / ep[EP_DISTANCE]
    ep[EP_PREV_ERROR] = abs_err
    ep[EP_STEP] += 1.0
    settled = _settled(st, ep, rope, ph)
    delivered_now = settled and ep[EP_DELIVERED] < 0.5
    if delivered_now:
        ep[EP_DELIVERED] = 1.0
    term = failed or (settled and st[SET_TERMINATE] > 0.5)
    trunc = (not term) and ep[EP_STEP] >= st[SET_MAX_STEPS]
    fl[F_TERMINATED] = 1 if term else 0
    fl[F_TRUNCATED] = 1 if trunc else 0
    return progress, delivered_now


@cached_njit(inline="always")
def _encode(st, k, quantity, obs):
    obs[k] = min(OBS_BOUND, max(-OBS_BOUND, (quantity - st[SET_OBS_OFFSET + k]) / st[SET_OBS_SCALE + k]))


@cached_njit(inline="always")
def _observe(st, ep, rope, ph, obs):
    """The observation (spec.OBSERVATION): (quantity - offset) / scale, clipped to +-OBS_BOUND."""
    _encode(st, OB_TARGET_ERROR, ep[EP_TARGET] - ph[O_X], obs)
    _encode(st, OB_X, ph[O_X], obs)
    _encode(st, OB_V, ph[O_V], obs)
    _encode(st, OB_TH, ph[O_TH], obs)
    _encode(st, OB_THD, ph[O_THD], obs)
    _encode(st, OB_W, ph[O_W], obs)
    _encode(st, OB_WD, ph[O_WD], obs)
    _encode(st, OB_CAB, ph[O_CAB], obs)
    _encode(st, OB_ROPE, rope, obs)


# ---- the step and the reset -------------------------------------------------------------------------------------
@cached_njit
def _env_step_one(b, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup):
    p = pk[b]
    s = state[b]
    st = settings[b]
    ep = episode[b]
    ph = out[b]
    fl = flags[b]
    wk = work[b]
    bk = backup[b]
    n = int(p[P_NMODES])
    rope = p[P_ROPE]
    for i in range(s.shape[0]):
        bk[i] = s[i]
    status, iters, swing_int, defl_int, cabin_int = _substeps(p, n, s, cmd[b], st, ctrl, wk)
    failed = status != STATUS_OK
    if failed:
        for i in range(s.shape[0]):
            s[i] = bk[i]
    fl[F_STATUS] = status
    _outputs(p, n, s, iters, wk, ph)
    progress, delivered_now = _episode_step(st, ep, rope, ph, failed, fl)
    ph[O_REWARD] = reward_terms(weights, progress, ctrl[C_DT] * int(ctrl[C_NSUB]), swing_int, defl_int, cabin_int,
                                abs(ph[O_XP] - ep[EP_TARGET]), fl[F_TERMINATED] + fl[F_TRUNCATED] > 0,
                                delivered_now, failed, ph[O_TERMS:O_TERMS + N_TERMS])
    _observe(st, ep, rope, ph, obs[b])


@cached_njit
def env_step_serial(pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup):
    """Advance every crane of the batch by one control step (serial loop)."""
    for b in range(state.shape[0]):
        _env_step_one(b, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup)


@cached_njit(parallel=True)
def env_step_parallel(pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup):
    """Advance every crane of the batch by one control step (threads over the batch)."""
    for b in prange(state.shape[0]):
        _env_step_one(b, pk, state, cmd, settings, episode, ctrl, weights, obs, out, flags, work, backup)


@cached_njit
def env_reset_one(b, pk, state, settings, episode, out, obs, flags, work, start, swing_angle):
    """Row b at rest in static equilibrium at ``start`` with the payload at ``swing_angle``, a new episode
    (towards the target already in its episode row), its outputs and its reset observation."""
    p = pk[b]
    s = state[b]
    ep = episode[b]
    ph = out[b]
    wk = work[b]
    n = int(p[P_NMODES])
    y, dy, ddy = _coordinates(s, n + 2)
    s[S_T] = 0.0
    s[S_X] = start
    s[S_V] = 0.0
    s[S_A] = 0.0
    static_state(p, start, swing_angle, y, dy)
    initial_acceleration(p, start, 0.0, 0.0, p[P_ROPE], 0.0, 0.0, 0.0, y, dy, ddy, wk)
    ep[EP_PREV_ERROR] = abs(ep[EP_TARGET] - start)
    ep[EP_STEP] = 0.0
    ep[EP_DELIVERED] = 0.0
    for k in range(ph.shape[0]):
        ph[k] = 0.0
    _outputs(p, n, s, 0, wk, ph)
    ph[O_WSTAT] = ph[O_W]  # at rest the deflection is the quasi-static one
    for k in range(flags.shape[1]):
        flags[b, k] = 0
    _observe(settings[b], ep, p[P_ROPE], ph, obs[b])


def work_array(batch: int, n_modes: int) -> np.ndarray:
    return np.zeros((batch, work_size(n_modes)))
