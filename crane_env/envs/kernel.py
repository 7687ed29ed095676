"""Compiled drivers of the crane model: a prescribed-motion simulation loop, and the batched environment step
that both ``LadleCraneEnv`` (batch of one) and ``LadleCraneVectorEnv`` (batch of B) call.

Environment state of one crane, a float64 row of length ``state_size(N)``::

    [t, x_c, v_c, a_c, y (N+2), dy (N+2), ddy (N+2)]

Task row (``T_*`` indices), control row (``C_*``) and outputs are documented next to their constants.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..physics._jit import cached_njit

from ..physics.equations import (
    mode_values,
    STATUS_NON_FINITE,
    STATUS_NOT_CONVERGED,
    initial_acceleration,
    newmark_substep,
    static_state,
    work_size,
)
from ..physics.params import P_CABIN, P_G, P_HEADER, P_NMODES, P_PAYLOAD, P_ROPE, P_TROLLEY
from .spec import OBS_BOUND, OBS_NAMES, OBS_SIZE  # noqa: F401 - the kernel's observation
from .rewards import N_TERMS, REWARD_TERMS, reward_terms

# ---- state layout ----------------------------------------------------------------------------------------------
S_T, S_X, S_V, S_A = 0, 1, 2, 3
S_Y = 4


def state_size(n_modes: int) -> int:
    return 4 + 3 * (n_modes + 2)


# ---- task row ---------------------------------------------------------------------------------------------------
(T_TARGET, T_DISTANCE, T_PREV_ERROR, T_AMAX, T_VMAX, T_RAIL_LO, T_RAIL_HI, T_STEP, T_MAX_STEPS,
 T_TERMINATE_ON_DELIVERY, T_DELIVERED, T_POS_TOL, T_VEL_TOL) = range(13)
TASK_SIZE = 13

# ---- control row ------------------------------------------------------------------------------------------------
C_NSUB, C_DT, C_BETA, C_GAMMA, C_TOL, C_MAXITER = range(6)
CTRL_SIZE = 6

# ---- physical outputs -------------------------------------------------------------------------------------------
PHYS_NAMES = ("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle",
              "swing_rate", "midspan_deflection", "midspan_velocity", "cabin_acceleration",
              "quasi_static_deflection", "payload_position", "newton_iterations")
(O_T, O_X, O_V, O_A, O_TH, O_THD, O_W, O_WD, O_CAB, O_WSTAT, O_XP, O_ITERS) = range(12)
PHYS_SIZE = len(PHYS_NAMES)
O_REWARD = PHYS_SIZE          # out row: [physical outputs..., reward, reward terms...]
O_TERMS = PHYS_SIZE + 1
OUT_SIZE = O_TERMS + N_TERMS
OUT_NAMES = PHYS_NAMES + ("reward",) + tuple("reward_" + t for t in REWARD_TERMS)
F_TERMINATED, F_TRUNCATED, F_STATUS = range(3)  # flags row (int64)
FLAGS_SIZE = 3

# ---- observation: crane_env.envs.spec ------------------------------------------------------------------

# ---- status codes -----------------------------------------------------------------------------------------------
STATUS_OK = 0
FAILURE_NAMES = {STATUS_NOT_CONVERGED: "newton_not_converged", STATUS_NON_FINITE: "non_finite_state"}


@cached_njit(inline="always")
def _midspan(pk, n, y, offset):
    w = 0.0
    for i in range(0, n, 2):
        w += (1.0 if (i % 4) == 0 else -1.0) * y[offset + i]
    return w


@cached_njit(inline="always")
def _cabin_acceleration(p, n, ddy):
    """Absolute vertical cabin acceleration d.q'' + r'' [m/s^2, down]."""
    cab = ddy[n + 1]
    for i in range(n):
        cab += p[P_HEADER + 2 * n + i] * ddy[i]
    return cab


@cached_njit(inline="always")
def _quasi_static_from_phi(pk, n, phi):
    mt = pk[P_TROLLEY] + pk[P_PAYLOAD]
    md = pk[P_CABIN]
    g = pk[P_G]
    w = 0.0
    for i in range(0, n, 2):
        load = mt * g * phi[i] + md * g * pk[P_HEADER + 2 * n + i]
        w += (1.0 if (i % 4) == 0 else -1.0) * load / pk[P_HEADER + i]
    return w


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
def _trolley_acceleration(cmd, x, v, dt, a_max, v_max, lo, hi):
    """The acceleration the trolley actually takes over one substep: the command, cut by the speed limit and
    then by the rail-end brake, which looks one substep ahead (see LadleCraneEnv's docstring)."""
    a = cmd
    v_new = v + a * dt
    if v_new > v_max:
        a = (v_max - v) / dt
    elif v_new < -v_max:
        a = (-v_max - v) / dt
    a = _rail_end_limit(a, x, v, dt, a_max, hi)
    a = -_rail_end_limit(-a, -x, -v, dt, a_max, -lo)
    return a


@cached_njit
def _env_step_one(b, pk, state, cmd, task, ctrl, weights, obs, out, flags, work, backup):
    n = int(pk[b, P_NMODES])
    m = n + 2
    s = state[b]
    tk = task[b]
    n_sub = int(ctrl[C_NSUB])
    dt = ctrl[C_DT]
    beta = ctrl[C_BETA]
    gamma = ctrl[C_GAMMA]
    tol = ctrl[C_TOL]
    max_iter = int(ctrl[C_MAXITER])
    p = pk[b]
    wk = work[b]
    lp = p[P_ROPE]
    for i in range(s.shape[0]):
        backup[b, i] = s[i]
    y = s[S_Y:S_Y + m]
    dy = s[S_Y + m:S_Y + 2 * m]
    ddy = s[S_Y + 2 * m:S_Y + 3 * m]
    swing_int = 0.0
    defl_int = 0.0
    cabin_int = 0.0
    iters_max = 0
    st = STATUS_OK
    for _ in range(n_sub):
        x = s[S_X]
        v = s[S_V]
        a = _trolley_acceleration(cmd[b], x, v, dt, tk[T_AMAX], tk[T_VMAX], tk[T_RAIL_LO], tk[T_RAIL_HI])
        if a != s[S_A]:
            initial_acceleration(p, x, v, a, y, dy, ddy, wk)
        x_new = x + v * dt + 0.5 * a * dt * dt
        v_new = v + a * dt
        x_new = min(x_new, tk[T_RAIL_HI])
        x_new = max(x_new, tk[T_RAIL_LO])
        it = newmark_substep(p, x_new, v_new, a, y, dy, ddy, dt, beta, gamma, tol, max_iter, wk)
        if it < 0:
            st = it
            break
        iters_max = max(iters_max, it)
        s[S_T] += dt
        s[S_X] = x_new
        s[S_V] = v_new
        s[S_A] = a
        th = y[n]
        wdyn = _midspan(p, n, y, 0) - _quasi_static_from_phi(p, n, wk[0:n])
        cab = _cabin_acceleration(p, n, ddy)
        swing_int += th * th * dt
        defl_int += (wdyn * 1e3) * (wdyn * 1e3) * dt
        cabin_int += cab * cab * dt

    failed = st != STATUS_OK
    if failed:
        for i in range(s.shape[0]):
            s[i] = backup[b, i]
    flags[b, F_STATUS] = st

    x = s[S_X]
    v = s[S_V]
    th = y[n]
    thd = dy[n]
    target = tk[T_TARGET]
    xp = x + lp * math.sin(th)
    err = target - x
    abs_err = abs(err)
    progress = (tk[T_PREV_ERROR] - abs_err) / tk[T_DISTANCE]
    tk[T_PREV_ERROR] = abs_err
    tk[T_STEP] += 1.0
    settled = (abs_err <= tk[T_POS_TOL] and abs(v) <= tk[T_VEL_TOL] and abs(lp * math.sin(th)) <= tk[T_POS_TOL]
               and abs(lp * thd * math.cos(th)) <= tk[T_VEL_TOL])
    delivered_now = settled and tk[T_DELIVERED] < 0.5
    if delivered_now:
        tk[T_DELIVERED] = 1.0
    term = failed or (settled and tk[T_TERMINATE_ON_DELIVERY] > 0.5)
    trunc = (not term) and tk[T_STEP] >= tk[T_MAX_STEPS]
    flags[b, F_TERMINATED] = 1 if term else 0
    flags[b, F_TRUNCATED] = 1 if trunc else 0
    ob = out[b]
    ob[O_REWARD] = reward_terms(weights, progress, dt * n_sub, swing_int, defl_int, cabin_int, abs(xp - target),
                                term or trunc, delivered_now, failed, ob[O_TERMS:O_TERMS + N_TERMS])

    # physical outputs
    wmid = _midspan(p, n, y, 0)
    wmid_dot = _midspan(p, n, dy, 0)
    cab = _cabin_acceleration(p, n, ddy)
    lb = p[8]
    ph = out[b]
    ph[O_T] = s[S_T]
    ph[O_X] = x
    ph[O_V] = v
    ph[O_A] = s[S_A]
    ph[O_TH] = th
    ph[O_THD] = thd
    ph[O_W] = wmid
    ph[O_WD] = wmid_dot
    ph[O_CAB] = cab
    mode_values(x, lb, n, wk)  # phi at the (possibly restored) trolley position
    ph[O_WSTAT] = _quasi_static_from_phi(p, n, wk[0:n])
    ph[O_XP] = xp
    ph[O_ITERS] = iters_max
    _observe(p, s, tk, ph, obs[b])


@cached_njit(inline="always")
def _observe(p, s, tk, ph, out):
    lb = p[8]
    out[0] = (tk[T_TARGET] - ph[O_X]) / 10.0
    out[1] = (ph[O_X] - 0.5 * lb) / (0.5 * lb)
    out[2] = ph[O_V] / tk[T_VMAX]
    out[3] = ph[O_TH] / 0.1
    out[4] = ph[O_THD] / 0.1
    out[5] = ph[O_W] / 0.05
    out[6] = ph[O_WD] / 0.05
    out[7] = ph[O_CAB] / 1.0
    out[8] = p[P_ROPE] / 10.0
    for k in range(out.shape[0]):
        out[k] = min(OBS_BOUND, max(-OBS_BOUND, out[k]))


@cached_njit
def env_step_serial(pk, state, cmd, task, ctrl, weights, obs, out, flags, work, backup):
    """Advance every crane of the batch by one control step (serial loop)."""
    for b in range(state.shape[0]):
        _env_step_one(b, pk, state, cmd, task, ctrl, weights, obs, out, flags, work, backup)


@cached_njit(parallel=True)
def env_step_parallel(pk, state, cmd, task, ctrl, weights, obs, out, flags, work, backup):
    """Advance every crane of the batch by one control step (threads over the batch)."""
    for b in prange(state.shape[0]):
        _env_step_one(b, pk, state, cmd, task, ctrl, weights, obs, out, flags, work, backup)


@cached_njit
def env_reset_one(b, pk, state, task, out, obs, x0, swing_angle, work):
    """Static equilibrium at x0 with the payload at ``swing_angle``; fills the outputs for the reset observation."""
    n = int(pk[b, P_NMODES])
    m = n + 2
    s = state[b]
    p = pk[b]
    s[S_T] = 0.0
    s[S_X] = x0
    s[S_V] = 0.0
    s[S_A] = 0.0
    y = s[S_Y:S_Y + m]
    dy = s[S_Y + m:S_Y + 2 * m]
    ddy = s[S_Y + 2 * m:S_Y + 3 * m]
    static_state(p, x0, swing_angle, y, dy)
    initial_acceleration(p, x0, 0.0, 0.0, y, dy, ddy, work[b])
    tk = task[b]
    tk[T_PREV_ERROR] = abs(tk[T_TARGET] - x0)
    tk[T_STEP] = 0.0
    tk[T_DELIVERED] = 0.0
    lp = p[P_ROPE]
    ph = out[b]
    for k in range(ph.shape[0]):
        ph[k] = 0.0
    cab = _cabin_acceleration(p, n, ddy)
    ph[O_T] = 0.0
    ph[O_X] = x0
    ph[O_V] = 0.0
    ph[O_A] = 0.0
    ph[O_TH] = y[n]
    ph[O_THD] = 0.0
    ph[O_W] = _midspan(p, n, y, 0)
    ph[O_WD] = 0.0
    ph[O_CAB] = cab
    ph[O_WSTAT] = ph[O_W]
    ph[O_XP] = x0 + lp * math.sin(y[n])
    ph[O_ITERS] = 0
    _observe(p, s, tk, ph, obs[b])


def work_array(batch: int, n_modes: int) -> np.ndarray:
    return np.zeros((batch, work_size(n_modes)))

