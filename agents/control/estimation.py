"""State estimation for the ladle crane under field conditions (``LadleCraneField-v0``), batched over envs.

What the sensors give (docs/field_conditions.md): the trolley encoder (position x_c and speed v_c, every control
period, with noise), the swing camera (angle theta and rate theta', sampled every ``sensor_period`` and seen
``sensor_latency`` later, with noise), the hoist encoder (rope length l_r, with noise; the target rope length
follows exactly from ``rope_target_error``, same sample), the load cell (payload mass).  What they do not give:
the drive's dead time tau_d and lag time constant T, and the pendulum length l = l_r + offset (hook block, rigging
and ladle, drawn per episode).  :class:`FieldEstimator` estimates the state and identifies those from the
observations and the commands alone.  It reads only the env's configuration
(:class:`crane_env.envs.config.EnvConfig`: each sensor's noise, latency and period, the control and physics
steps, a_max, v_max, the rails, the hoist's limits and start time, and the *ranges* of dead time, lag and length
offset), never the true state or an episode's drawn values.

Model (rigid trolley, linearised pendulum; docs/model.md section 10)::

    drive     a' = (u(t - tau_d) - a) / T        (u: the command, held over each control period)
    trolley   x_c' = v_c,  v_c' = a_c            (a_c: the drive's output a cut by the speed limit, rail brake)
    pendulum  l theta'' + 2 l' theta' + g theta = -a_c + f,   l = l_r(t) + offset

``f`` (a knock's force per payload mass) is unknown: process noise, and the knock test below.

* **Drive and trolley: a bank of Kalman filters over (tau_d, T).**  Each candidate of a grid over the
  configured ranges (dead time every ``delay_step``, lag every ``lag_step``) runs the drive as the env documents
  it, per physics substep: the buffered commands delayed by its tau_d (a dead time off the substep grid switches
  inside the substep), the exact mean of its first-order lag over the substep, the jerk limit, then the speed
  limit and the rail-end brake.  That acceleration drives a Kalman filter of (x_c, v_c) (white acceleration
  noise ``drive_process_noise`` for what the model misses), updated with the encoder at every control instant.
  The candidates' innovation log-likelihoods weight them: the trolley's speed response to the commands
  identifies the dead time and the lag (their sum within milliseconds from the first ramp, the split from the
  later command changes).  A candidate that falls ``prune`` below the best is dropped for the episode, which
  saves most of the bank's cost once the drive is identified.
* **Pendulum: a bank of Kalman filters over the length offset.**  Each candidate offset (``n_offsets`` values
  over the configured range) runs a filter of (theta, theta') with the pendulum length l_r(t) + offset (exact
  transition over each substep for the substep's length and rate), driven by the trolley acceleration of the
  drive bank (its posterior mean, per substep, kept in a short history).  The filters live at the time of the
  last camera sample: when a new sample arrives (its index follows from the time, the camera's period and
  latency), they are propagated from the previous sample's time to the new one's with the stored accelerations
  and updated, i.e. the filter is re-run over the latency; the present (and the time the next command acts) is
  then a prediction from there that leaves the filters unchanged.  Innovation log-likelihoods, with a forgetting
  factor, weight the candidates; the length estimate is rope + their posterior mean offset.
* **Knocks.**  When the normalised innovation squared of the camera sample (2 degrees of freedom; the smallest
  over the candidates) exceeds ``knock_threshold``, or its exponentially weighted sum over the last samples
  exceeds ``knock_sum_threshold`` (a smaller knock shows over a few samples), the sample shows a knock: the
  swing-rate variance grows by the largest knock's rate change squared (impulse / (payload mass * length)) and
  the angle's by what that rate does over a camera period, before the update, and the sample does not count in
  the likelihoods.  Short of that, a weighted sum above its noise-only mean 2 / (1 - ``knock_memory``) fades the
  filters' memory (their covariances grow by ``fading`` times the excess ratio): a smaller knock, which no single
  sample shows, is followed within a second or two instead of the many seconds the filters' small process noise
  would take.
* **Rope.**  The hoist runs the documented automatic move (the fastest trapezoid at the hoist's limits from
  ``hoist_start_time``) from the start rope length to the target one: the target is exact, the start is the
  running mean of the rope readings less the move's progress.

All of it runs in compiled loops over the envs (:func:`crane_env.physics._jit.cached_njit`); the estimator's whole
memory is one float64 row per env (``state_size`` wide) that the caller keeps, so a controller using it stays a
pure function of (obs, state, episode_start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crane_env.envs.config import EnvConfig
from crane_env.envs.kernel import axis_limits as _limits  # the env's own models: speed limit and rail-end brake,
from crane_env.envs.kernel import hoist_move as _trapezoid  # automatic hoist move,
from crane_env.envs.kernel import lag_segment as _lag_segment  # drive lag over a segment
from crane_env.envs.spec import QUANTITY_INDEX
from crane_env.physics._jit import cached_njit

__all__ = ["FieldEstimator", "PredictedState", "trapezoid"]

GRAVITY = 9.81
#: Smallest sensor noise the filters use [SI] (a noiseless sensor would make the innovation covariance singular).
NOISE_FLOOR = 1e-6

# ---- the configuration vector cf ----------------------------------------------------------------------------
(CF_H, CF_NSUB, CF_AMAX, CF_VMAX, CF_LO, CF_HI, CF_JERK, CF_QD, CF_QS, CF_SX, CF_SV, CF_STH, CF_SOM, CF_LAT,
 CF_PER, CF_HOIST, CF_T0, CF_HVMAX, CF_HAMAX, CF_KNOCK_THR, CF_FORGET, CF_KNOCK_J, CF_TH_VAR0, CF_OM_VAR0,
 CF_MIN_MASS, CF_G, CF_PRUNE, CF_KNOCK_MEMORY, CF_KNOCK_SUM, CF_FADING, CF_FADING_FROM, CF_SIZE) = range(32)

# ---- the row layout lay (offsets of the blocks of a state row, then block sizes) ----------------------------
(L_STEP, L_TARGET, L_ROPE0, L_ROPE1, L_ROPEN, L_MASS, L_CMD, L_DX, L_DV, L_DLAG, L_DOUT, L_DPXX, L_DPXV, L_DPVV,
 L_DLL, L_ACC, L_TH, L_OM, L_PTT, L_PTO, L_POO, L_PLL, L_FILTER, L_SAMPLE, L_KNOCKS, L_NIS, L_NCMD, L_NDRIVE,
 L_NHIST, L_NOFF, L_SIZE) = range(31)

# ---- the observation columns q ------------------------------------------------------------------------------
Q_X, Q_V, Q_TH, Q_OM, Q_ROPE, Q_ROPE_ERR, Q_ERR, Q_MASS, Q_SIZE = range(9)

# ---- the output columns of _predict_rows --------------------------------------------------------------------
(P_X, P_V, P_A, P_W, P_TH, P_OM, P_LEN, P_LRATE, P_T, P_DELAY, P_HORIZON, E_X, E_V, E_A, E_TH, E_OM, E_ROPE,
 E_OFFSET, E_DELAY, E_T, E_KNOCKS, E_TARGET, P_SIZE) = range(23)


# ---- pieces -------------------------------------------------------------------------------------------------
@cached_njit
def trapezoid(t, start, end, v_max, a_max):
    """Position [m] and speed [m/s] at time ``t`` [s] of the fastest rest-to-rest move from ``start`` to ``end``
    with speed limit ``v_max`` and acceleration limit ``a_max`` (the automatic hoist move of the env's docs)."""
    return _trapezoid(t, start, end, v_max, a_max)


@cached_njit(inline="always")
def _rope(row, lay, cf, t):
    """Estimated rope length and rate at time t [s]."""
    start = row[lay[L_ROPE0]]
    if cf[CF_HOIST] < 0.5:
        return start, 0.0
    return _trapezoid(t - cf[CF_T0], start, row[lay[L_ROPE1]], cf[CF_HVMAX], cf[CF_HAMAX])


@cached_njit(inline="always")
def _command(row, lay, index):
    """The command [m/s^2] of control step ``index`` (0 before the episode)."""
    if index < 0:
        return 0.0
    return row[lay[L_CMD] + index % lay[L_NCMD]]


@cached_njit(inline="always")
def _drive(row, lay, cf, g, whole, frac, tau, lag, out):
    """A drive candidate (dead time whole + frac substeps, lag tau substeps) over global substep g: (new lag
    state, the drive's output over the substep after the jerk limit)."""
    nsub = int(cf[CF_NSUB])
    k = g - whole
    if frac > 0.0 and k % nsub == 0:
        lag, first = _lag_segment(lag, _command(row, lay, (k - 1) // nsub), frac, tau)
        lag, second = _lag_segment(lag, _command(row, lay, k // nsub), 1.0 - frac, tau)
        mean = first + second
    else:
        lag, mean = _lag_segment(lag, _command(row, lay, (k - 1) // nsub if frac > 0.0 else k // nsub), 1.0, tau)
    step = cf[CF_JERK] * cf[CF_H]
    if step < math.inf:
        mean = min(max(mean, out - step), out + step)
    return lag, mean


@cached_njit(inline="always")
def _pendulum_matrices(length, rate, h, gravity):
    """Exact transition (p11, p12, p21, p22) and input column (g1, g2) over h of l theta'' + 2 l' theta' +
    g theta = -a with l, l' and a constant."""
    w2 = gravity / length
    c = 2.0 * rate / length
    wd = math.sqrt(max(w2 - 0.25 * c * c, 1e-12))
    e = math.exp(-0.5 * c * h)
    cs = math.cos(wd * h)
    sn = math.sin(wd * h) / wd
    p11 = e * (cs + 0.5 * c * sn)
    p12 = e * sn
    p21 = -w2 * e * sn
    p22 = e * (cs - 0.5 * c * sn)
    return p11, p12, p21, p22, (c * p12 + p22 - 1.0) / (w2 * length), -p12 / length


@cached_njit(inline="always")
def _propagate_pendulum(row, lay, cf, offsets, to_substep):
    """Propagate every offset candidate's filter from the filter time to global substep ``to_substep`` with the
    stored trolley accelerations."""
    h = cf[CF_H]
    q = cf[CF_QS]
    nh = lay[L_NHIST]
    m_count = lay[L_NOFF]
    start = int(row[lay[L_FILTER]])
    for g in range(start, to_substep):
        rope, rate = _rope(row, lay, cf, (g + 0.5) * h)
        acc = row[lay[L_ACC] + g % nh]
        for m in range(m_count):
            p11, p12, p21, p22, g1, g2 = _pendulum_matrices(max(rope + offsets[m], 0.1), rate, h, cf[CF_G])
            th = row[lay[L_TH] + m]
            om = row[lay[L_OM] + m]
            tt = row[lay[L_PTT] + m]
            to = row[lay[L_PTO] + m]
            oo = row[lay[L_POO] + m]
            row[lay[L_TH] + m] = p11 * th + p12 * om + g1 * acc
            row[lay[L_OM] + m] = p21 * th + p22 * om + g2 * acc
            row[lay[L_PTT] + m] = p11 * p11 * tt + 2.0 * p11 * p12 * to + p12 * p12 * oo + q * h * h * h / 3.0
            row[lay[L_PTO] + m] = (p11 * p21 * tt + (p11 * p22 + p12 * p21) * to + p12 * p22 * oo
                                   + q * h * h / 2.0)
            row[lay[L_POO] + m] = p21 * p21 * tt + 2.0 * p21 * p22 * to + p22 * p22 * oo + q * h
    if to_substep > start:
        row[lay[L_FILTER]] = to_substep


@cached_njit(inline="always")
def _camera_update(row, lay, cf, offsets, z_theta, z_omega, scored):
    """Kalman update of every offset candidate with a camera sample; knock test first.  ``scored``: add the
    sample's likelihood to the candidates' (False for the reset's sample, which the prior already holds)."""
    rt = cf[CF_STH] * cf[CF_STH]
    ro = cf[CF_SOM] * cf[CF_SOM]
    m_count = lay[L_NOFF]
    nis_min = math.inf
    for m in range(m_count):
        et = z_theta - row[lay[L_TH] + m]
        eo = z_omega - row[lay[L_OM] + m]
        stt = row[lay[L_PTT] + m] + rt
        sto = row[lay[L_PTO] + m]
        soo = row[lay[L_POO] + m] + ro
        det = stt * soo - sto * sto
        nis_min = min(nis_min, (et * et * soo - 2.0 * et * eo * sto + eo * eo * stt) / det)
    knock = False
    if scored and cf[CF_KNOCK_J] > 0.0:
        nis_sum = cf[CF_KNOCK_MEMORY] * row[lay[L_NIS]] + nis_min
        knock = nis_min > cf[CF_KNOCK_THR] or nis_sum > cf[CF_KNOCK_SUM]
        row[lay[L_NIS]] = 0.0 if knock else nis_sum
        expected = cf[CF_FADING_FROM] * 2.0 / (1.0 - cf[CF_KNOCK_MEMORY])
        if not knock and nis_sum > expected and cf[CF_FADING] > 0.0:
            # more innovation than the noise explains: fade the filters' memory in proportion
            factor = 1.0 + cf[CF_FADING] * (nis_sum / expected - 1.0)
            for m in range(m_count):
                row[lay[L_PTT] + m] *= factor
                row[lay[L_PTO] + m] *= factor
                row[lay[L_POO] + m] *= factor
    if knock:
        row[lay[L_KNOCKS]] += 1.0
        rope, _ = _rope(row, lay, cf, row[lay[L_FILTER]] * cf[CF_H])
        dt = cf[CF_PER] * cf[CF_H]
        for m in range(m_count):
            dv = cf[CF_KNOCK_J] / (row[lay[L_MASS]] * max(rope + offsets[m], 0.1))
            row[lay[L_POO] + m] += dv * dv
            row[lay[L_PTT] + m] += (dv * dt) ** 2
    ll_max = -math.inf
    for m in range(m_count):
        et = z_theta - row[lay[L_TH] + m]
        eo = z_omega - row[lay[L_OM] + m]
        tt = row[lay[L_PTT] + m]
        to = row[lay[L_PTO] + m]
        oo = row[lay[L_POO] + m]
        stt = tt + rt
        sto = to
        soo = oo + ro
        det = stt * soo - sto * sto
        itt, ito, ioo = soo / det, -sto / det, stt / det
        ktt, kto = tt * itt + to * ito, tt * ito + to * ioo
        kot, koo = to * itt + oo * ito, to * ito + oo * ioo
        row[lay[L_TH] + m] += ktt * et + kto * eo
        row[lay[L_OM] + m] += kot * et + koo * eo
        row[lay[L_PTT] + m] = (1.0 - ktt) * tt - kto * to
        row[lay[L_PTO] + m] = (1.0 - ktt) * to - kto * oo
        row[lay[L_POO] + m] = -kot * to + (1.0 - koo) * oo
        if scored and not knock:
            nis = et * et * itt + 2.0 * et * eo * ito + eo * eo * ioo
            row[lay[L_PLL] + m] = cf[CF_FORGET] * row[lay[L_PLL] + m] - 0.5 * (nis + math.log(det))
        ll_max = max(ll_max, row[lay[L_PLL] + m])
    for m in range(m_count):
        row[lay[L_PLL] + m] -= ll_max


@cached_njit(inline="always")
def _camera_sample(cf, g):
    """Index of the camera sample seen at global substep g (the reset's, 0, until the first delayed one)."""
    at = g - int(cf[CF_LAT])
    return 0 if at < 0 else at // int(cf[CF_PER])


# ---- reset, update, predict (loops over the envs) --------------------------------------------------------------
@cached_njit
def _start_rows(state, q, rows, lay, cf, offsets):
    for b in range(state.shape[0]):
        if not rows[b]:
            continue
        row = state[b]
        for i in range(row.shape[0]):
            row[i] = 0.0
        row[lay[L_TARGET]] = q[b, Q_X] + q[b, Q_ERR]
        row[lay[L_ROPE0]] = q[b, Q_ROPE]
        row[lay[L_ROPE1]] = q[b, Q_ROPE] + q[b, Q_ROPE_ERR] if cf[CF_HOIST] > 0.5 else q[b, Q_ROPE]
        row[lay[L_ROPEN]] = 1.0
        row[lay[L_MASS]] = q[b, Q_MASS] if math.isfinite(q[b, Q_MASS]) else cf[CF_MIN_MASS]
        for c in range(lay[L_NDRIVE]):
            row[lay[L_DX] + c] = q[b, Q_X]
            row[lay[L_DPXX] + c] = cf[CF_SX] * cf[CF_SX]
            row[lay[L_DPVV] + c] = 1e-10  # the trolley starts at rest (the env's reset)
        for m in range(lay[L_NOFF]):
            row[lay[L_PTT] + m] = cf[CF_TH_VAR0]
            row[lay[L_POO] + m] = cf[CF_OM_VAR0]
        _camera_update(row, lay, cf, offsets, q[b, Q_TH], q[b, Q_OM], False)  # the reset's sample (time 0)


@cached_njit
def _update_rows(state, q, rows, lay, cf, whole, frac, tau, offsets):
    h = cf[CF_H]
    nsub = int(cf[CF_NSUB])
    qd = cf[CF_QD]
    rx = cf[CF_SX] * cf[CF_SX]
    rv = cf[CF_SV] * cf[CF_SV]
    n_drive = lay[L_NDRIVE]
    nh = lay[L_NHIST]
    mixed = np.zeros(nsub)
    for b in range(state.shape[0]):
        if not rows[b]:
            continue
        row = state[b]
        g0 = int(row[lay[L_STEP]]) * nsub
        ll_max = -math.inf
        for c in range(n_drive):
            ll_max = max(ll_max, row[lay[L_DLL] + c])
        w_sum = 0.0
        for c in range(n_drive):
            w_sum += math.exp(row[lay[L_DLL] + c] - ll_max)
        for j in range(nsub):
            mixed[j] = 0.0
        new_max = -math.inf
        for c in range(n_drive):
            if row[lay[L_DLL] + c] < ll_max - cf[CF_PRUNE]:  # pruned for good: weight below exp(-prune)
                row[lay[L_DLL] + c] = -math.inf
                continue
            w = math.exp(row[lay[L_DLL] + c] - ll_max) / w_sum
            x = row[lay[L_DX] + c]
            v = row[lay[L_DV] + c]
            lag = row[lay[L_DLAG] + c]
            out = row[lay[L_DOUT] + c]
            pxx = row[lay[L_DPXX] + c]
            pxv = row[lay[L_DPXV] + c]
            pvv = row[lay[L_DPVV] + c]
            for j in range(nsub):
                lag, out = _drive(row, lay, cf, g0 + j, whole[c], frac[c], tau[c], lag, out)
                acc = _limits(out, x, v, h, cf[CF_AMAX], cf[CF_VMAX], cf[CF_LO], cf[CF_HI])
                x = min(max(x + v * h + 0.5 * acc * h * h, cf[CF_LO]), cf[CF_HI])
                v = v + acc * h
                pxx, pxv, pvv = (pxx + 2.0 * h * pxv + h * h * pvv + qd * h * h * h / 3.0,
                                 pxv + h * pvv + qd * h * h / 2.0, pvv + qd * h)
                mixed[j] += w * acc
            # the encoder at the new control instant
            ex = q[b, Q_X] - x
            ev = q[b, Q_V] - v
            sxx, sxv, svv = pxx + rx, pxv, pvv + rv
            det = sxx * svv - sxv * sxv
            ixx, ixv, ivv = svv / det, -sxv / det, sxx / det
            kxx, kxv = pxx * ixx + pxv * ixv, pxx * ixv + pxv * ivv
            kvx, kvv = pxv * ixx + pvv * ixv, pxv * ixv + pvv * ivv
            row[lay[L_DX] + c] = x + kxx * ex + kxv * ev
            row[lay[L_DV] + c] = v + kvx * ex + kvv * ev
            row[lay[L_DLAG] + c] = lag
            row[lay[L_DOUT] + c] = out
            row[lay[L_DPXX] + c] = (1.0 - kxx) * pxx - kxv * pxv
            row[lay[L_DPXV] + c] = (1.0 - kxx) * pxv - kxv * pvv
            row[lay[L_DPVV] + c] = -kvx * pxv + (1.0 - kvv) * pvv
            nis = ex * ex * ixx + 2.0 * ex * ev * ixv + ev * ev * ivv
            ll = row[lay[L_DLL] + c] - 0.5 * (nis + math.log(det))
            row[lay[L_DLL] + c] = ll
            new_max = max(new_max, ll)
        for c in range(n_drive):
            row[lay[L_DLL] + c] -= new_max
        for j in range(nsub):
            row[lay[L_ACC] + (g0 + j) % nh] = mixed[j]
        row[lay[L_STEP]] += 1.0
        g = g0 + nsub
        # the rope's start length: running mean of the readings less the move's progress
        count = row[lay[L_ROPEN]] + 1.0
        pos, _ = _rope(row, lay, cf, g * h)
        reading = q[b, Q_ROPE] - (pos - row[lay[L_ROPE0]])
        row[lay[L_ROPE0]] += (reading - row[lay[L_ROPE0]]) / count
        row[lay[L_ROPEN]] = count
        if math.isfinite(q[b, Q_MASS]):
            row[lay[L_MASS]] += (q[b, Q_MASS] - row[lay[L_MASS]]) / count
        # the camera: a new sample?
        sample = _camera_sample(cf, g)
        if sample > row[lay[L_SAMPLE]]:
            _propagate_pendulum(row, lay, cf, offsets, sample * int(cf[CF_PER]))
            row[lay[L_SAMPLE]] = sample
            _camera_update(row, lay, cf, offsets, q[b, Q_TH], q[b, Q_OM], True)


@cached_njit
def _predict_rows(state, lay, cf, whole, frac, tau, lags, delays, offsets, out):
    """Per env: the state when a command sent now starts to act (the most likely drive candidate's dead time
    ahead, whole substeps) and the present estimate; columns P_* and E_* of ``out``."""
    h = cf[CF_H]
    nsub = int(cf[CF_NSUB])
    nh = lay[L_NHIST]
    n_drive = lay[L_NDRIVE]
    m_count = lay[L_NOFF]
    gravity = cf[CF_G]
    th = np.zeros(m_count)
    om = np.zeros(m_count)
    w_off = np.zeros(m_count)
    future = np.zeros(int(np.max(whole)) + 2)
    for b in range(state.shape[0]):
        row = state[b]
        g_now = int(row[lay[L_STEP]]) * nsub
        # drive: posterior means and the most likely candidate
        best = 0
        for c in range(n_drive):
            if row[lay[L_DLL] + c] > row[lay[L_DLL] + best]:
                best = c
        w_sum = 0.0
        ex = ev = ea = ed = et = 0.0
        for c in range(n_drive):
            w = math.exp(row[lay[L_DLL] + c])
            w_sum += w
            ex += w * row[lay[L_DX] + c]
            ev += w * row[lay[L_DV] + c]
            ea += w * row[lay[L_DLAG] + c]
            ed += w * delays[c]
            et += w * lags[c]
        out[b, E_X] = ex / w_sum
        out[b, E_V] = ev / w_sum
        out[b, E_A] = ea / w_sum
        out[b, E_DELAY] = ed / w_sum
        out[b, E_T] = et / w_sum
        # the most likely candidate, predicted over its dead time with the commands already sent
        horizon = whole[best]
        x = row[lay[L_DX] + best]
        v = row[lay[L_DV] + best]
        lag = row[lay[L_DLAG] + best]
        dout = row[lay[L_DOUT] + best]
        for j in range(horizon):
            lag, dout = _drive(row, lay, cf, g_now + j, whole[best], frac[best], tau[best], lag, dout)
            acc = _limits(dout, x, v, h, cf[CF_AMAX], cf[CF_VMAX], cf[CF_LO], cf[CF_HI])
            future[j] = acc
            x = min(max(x + v * h + 0.5 * acc * h * h, cf[CF_LO]), cf[CF_HI])
            v = v + acc * h
        out[b, P_X] = x
        out[b, P_V] = v
        out[b, P_A] = lag
        out[b, P_W] = v + lags[best] * lag
        out[b, P_T] = lags[best]
        out[b, P_DELAY] = delays[best]
        out[b, P_HORIZON] = horizon * h
        # pendulum: from the filter time to now (stored accelerations), then over the horizon
        ll_max = -math.inf
        for m in range(m_count):
            th[m] = row[lay[L_TH] + m]
            om[m] = row[lay[L_OM] + m]
            ll_max = max(ll_max, row[lay[L_PLL] + m])
        w_sum = 0.0
        for m in range(m_count):
            w_off[m] = math.exp(row[lay[L_PLL] + m] - ll_max)
            w_sum += w_off[m]
        offset = 0.0
        for m in range(m_count):
            w_off[m] /= w_sum
            offset += w_off[m] * offsets[m]
        start = int(row[lay[L_FILTER]])
        for g in range(start, g_now + horizon):
            if g == g_now:
                e_th = e_om = 0.0
                for m in range(m_count):
                    e_th += w_off[m] * th[m]
                    e_om += w_off[m] * om[m]
                out[b, E_TH] = e_th
                out[b, E_OM] = e_om
            acc = row[lay[L_ACC] + g % nh] if g < g_now else future[g - g_now]
            rope, rate = _rope(row, lay, cf, (g + 0.5) * h)
            for m in range(m_count):
                p11, p12, p21, p22, g1, g2 = _pendulum_matrices(max(rope + offsets[m], 0.1), rate, h, gravity)
                th[m], om[m] = p11 * th[m] + p12 * om[m] + g1 * acc, p21 * th[m] + p22 * om[m] + g2 * acc
        p_th = p_om = 0.0
        for m in range(m_count):
            p_th += w_off[m] * th[m]
            p_om += w_off[m] * om[m]
        if horizon == 0:  # no dead time: the present is the prediction
            out[b, E_TH] = p_th
            out[b, E_OM] = p_om
        out[b, P_TH] = p_th
        out[b, P_OM] = p_om
        rope, rate = _rope(row, lay, cf, (g_now + horizon) * h)
        out[b, P_LEN] = rope + offset
        out[b, P_LRATE] = rate
        rope_now, _ = _rope(row, lay, cf, g_now * h)
        out[b, E_ROPE] = rope_now
        out[b, E_OFFSET] = offset
        out[b, E_KNOCKS] = row[lay[L_KNOCKS]]
        out[b, E_TARGET] = row[lay[L_TARGET]]


@cached_njit
def _record_commands(state, u, lay):
    for b in range(state.shape[0]):
        row = state[b]
        k = int(row[lay[L_STEP]])
        row[lay[L_CMD] + k % lay[L_NCMD]] = u[b]


# ---- the Python face -------------------------------------------------------------------------------------------
@dataclass
class PredictedState:
    """Per env ((n,) arrays, SI units), at the time a command sent now starts to act (now + the identified dead
    time, whole substeps: ``horizon`` [s]): trolley position ``x`` and speed ``v``, the drive's lag state ``a`` (its
    output), ``w = v + T a`` (the speed the trolley ends at if the command drops to zero), swing angle ``theta`` and
    rate ``omega``, pendulum length ``length`` and its rate ``length_rate``; the identified lag ``T`` and dead time
    ``delay`` [s] (most likely candidate), the episode's ``target`` [m], the identified length ``offset`` [m]
    and lag ``lag_mean`` [s] (posterior means)."""

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    w: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    length: np.ndarray
    length_rate: np.ndarray
    T: np.ndarray
    delay: np.ndarray
    horizon: np.ndarray
    target: np.ndarray
    offset: np.ndarray
    lag_mean: np.ndarray


class FieldEstimator:
    """Kalman filter banks for the trolley + drive and for the pendulum, with the drive's dead time and lag and
    the pendulum length identified (see the module docstring), batched over envs.

    Per control step, on a (n, ``state_size``) float64 array the caller keeps (one row per env): ``start(state,
    rows, q)`` with the reset observation for the rows that begin an episode, ``update(state, q, rows)`` for the
    others (``q``: the decoded observation, {name: (n,) array in SI units}); then ``predict(state)`` (the state
    when the next command acts, for a controller) and ``record_command(state, u)`` with the commands sent
    [m/s^2], as the env applies them (the float32 action times a_max).  ``estimates(state)``: the present estimate
    and the identified parameters.

    Args:
        config: the env's :class:`~crane_env.envs.config.EnvConfig` (``env.unwrapped.config``).
        delay_step, lag_step: grid spacing of the drive bank's dead times and lag time constants [s].
        n_offsets: candidate length offsets over ``pendulum_length_offset_range``.
        drive_process_noise: spectral density of the trolley filters' white acceleration noise [m^2/s^3].
        swing_process_noise: spectral density of the pendulum filters' white angular acceleration noise
            [rad^2/s^3] (knocks too small to detect, the girder's motion, the linearisation).
        knock_threshold: normalised innovation squared (2 dof) above which a camera sample shows a knock.
        knock_memory, knock_sum_threshold: a knock also shows when the sum of the samples' normalised innovations
            squared, each weighted knock_memory^age, exceeds knock_sum_threshold (a smaller knock that persists
            over a few samples; without knocks the sum averages 2 / (1 - knock_memory)).
        fading: how much a weighted innovation sum above its noise-only mean (and below knock_sum_threshold)
            widens the swing filters' covariances: by the factor 1 + fading (sum / mean - 1) (0: never).
        fading_from: the fading starts where the weighted sum exceeds fading_from times its noise-only mean
            (``mean`` above; 1: as soon as it is above the mean, which noise alone does at about 45 % of the
            samples).
        likelihood_memory: the offset candidates' log-likelihoods forget with this time constant [camera samples]
            (inf: never).
        prune: a drive candidate whose log-likelihood falls this far below the best one's is dropped for the rest
            of the episode (its weight is below exp(-prune); saves most of the bank's cost once identified).
        knock_impulse: the largest knock the knock test allows for [N s] (0: no knock test and no fading).  Default:
            the top of the env's ``knock_impulse_range`` when its ``knock_rate`` is > 0, else 0.  Knocks also come
            from ``reset(options={"knocks": ...})`` whatever the rate (the field suite's knock families set
            knock_rate 0 and fix the knock); pass the impulse to be ready for them (the LQG controllers do: with
            the test off, a 1500 N s knock on a parked 12 t payload took the swing estimate ~5 s to follow and the
            payload ~16 s to be still again).
    """

    def __init__(self, config: EnvConfig, *, delay_step: float = 0.01, lag_step: float = 0.0125, n_offsets: int = 17,
                 drive_process_noise: float = 1e-6, swing_process_noise: float = 1e-7, knock_threshold: float = 20.0,
                 knock_memory: float = 0.7, knock_sum_threshold: float = 25.0, fading: float = 1.0,
                 fading_from: float = 1.0,
                 likelihood_memory: float = 300.0,
                 prune: float = 30.0, knock_impulse: float | None = None):
        owner = "FieldEstimator"
        if not isinstance(config, EnvConfig):
            raise ValueError(f"{owner}.config must be an EnvConfig (env.unwrapped.config), got "
                             f"{type(config).__name__}")
        if config.hoist_control:
            raise ValueError(f"{owner}: hoist_control=True (a commanded hoist) is not supported; the estimator "
                             "models the env's automatic hoist move")
        needed = ("target_error", "trolley_position", "trolley_velocity", "swing_angle", "swing_rate", "rope_length")
        missing = [name for name in needed if name not in config.observed]
        self.hoisting = config.target_rope_length is not None or config.target_rope_length_range is not None
        if self.hoisting and "rope_target_error" not in config.observed:
            missing.append("rope_target_error (the env hoists)")
        if missing:
            raise ValueError(f"{owner} needs {', '.join(missing)} in the observation (observed: "
                             f"{', '.join(config.observed)})")
        idx = QUANTITY_INDEX
        nsub = config.n_substeps
        for name in ("trolley_position", "trolley_velocity"):
            if config.latency_substeps[idx[name]] != 0 or config.period_substeps[idx[name]] != nsub:
                raise ValueError(f"{owner}: the {name} sensor must report every control period without latency "
                                 f"(its sensor_latency / sensor_period)")
        th, om = idx["swing_angle"], idx["swing_rate"]
        if config.latency_substeps[th] != config.latency_substeps[om] or \
                config.period_substeps[th] != config.period_substeps[om]:
            raise ValueError(f"{owner}: swing_angle and swing_rate must come from one camera (the same "
                             "sensor_latency and sensor_period)")
        for name, value in (("delay_step", delay_step), ("lag_step", lag_step)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{owner}.{name} = {value!r} s must be > 0")
        if int(n_offsets) < 2:
            raise ValueError(f"{owner}.n_offsets = {n_offsets!r} must be >= 2")
        for name, value in (("drive_process_noise", drive_process_noise),
                            ("swing_process_noise", swing_process_noise), ("knock_threshold", knock_threshold),
                            ("fading", fading)):
            if not value >= 0.0:
                raise ValueError(f"{owner}.{name} = {value!r} must be >= 0")
        if not 0.0 <= knock_memory < 1.0:
            raise ValueError(f"{owner}.knock_memory = {knock_memory!r} must be in [0, 1)")
        if not knock_sum_threshold > 0.0:
            raise ValueError(f"{owner}.knock_sum_threshold = {knock_sum_threshold!r} must be > 0")
        if not prune > 0.0:
            raise ValueError(f"{owner}.prune = {prune!r} must be > 0")
        if not (math.isfinite(fading_from) and fading_from >= 1.0):
            raise ValueError(f"{owner}.fading_from = {fading_from!r} must be >= 1")
        if not likelihood_memory > 0.0:
            raise ValueError(f"{owner}.likelihood_memory = {likelihood_memory!r} must be > 0 (inf: never forget)")
        self.config = config
        self.h = config.physics_dt
        self.nsub = nsub

        def sigma(name):
            return max(float(config.noise_std[idx[name]]), NOISE_FLOOR)

        delays = _grid(config.drive_delay_range, config.drive_delay, delay_step)
        lags = _grid(config.drive_time_constant_range, config.drive_time_constant, lag_step)
        dd, tt = np.meshgrid(delays, lags, indexing="ij")
        #: The drive candidates' dead times and lag time constants [s].
        self.delays, self.lags = dd.ravel().copy(), tt.ravel().copy()
        whole = np.floor(self.delays / self.h + 1e-9)
        frac = self.delays / self.h - whole
        self._whole = whole.astype(np.int64)
        self._frac = np.where(frac > 1e-9, frac, 0.0)
        self._tau = self.lags / self.h
        #: The candidate length offsets [m].
        self.offsets = _grid(config.pendulum_length_offset_range, config.pendulum_length_offset, None,
                             count=int(n_offsets))
        latency = int(config.latency_substeps[th])
        period = int(config.period_substeps[th])
        max_delay = int(self._whole.max()) + 2
        n_cmd = int(math.ceil(max_delay / nsub)) + 3
        history = latency + period + max_delay + 2 * nsub + 2
        n_drive, n_off = self.delays.size, self.offsets.size
        sizes = [("step", 1), ("target", 1), ("rope_start", 1), ("rope_target", 1), ("rope_count", 1), ("mass", 1),
                 ("commands", n_cmd), ("dx", n_drive), ("dv", n_drive), ("dlag", n_drive), ("dout", n_drive),
                 ("dpxx", n_drive), ("dpxv", n_drive), ("dpvv", n_drive), ("dll", n_drive), ("accel", history),
                 ("th", n_off), ("om", n_off), ("ptt", n_off), ("pto", n_off), ("poo", n_off), ("pll", n_off),
                 ("filter_substep", 1), ("sample", 1), ("knocks", 1), ("nis_sum", 1)]
        lay = np.zeros(L_SIZE, dtype=np.int64)
        offset = 0
        self.blocks = {}
        for i, (name, size) in enumerate(sizes):
            lay[i] = offset
            self.blocks[name] = slice(offset, offset + size)
            offset += size
        lay[L_NCMD], lay[L_NDRIVE], lay[L_NHIST], lay[L_NOFF] = n_cmd, n_drive, history, n_off
        self._lay = lay
        self._size = offset
        masses = config.payload_mass_range or (config.params.payload_mass,) * 2
        cf = np.zeros(CF_SIZE)
        cf[CF_H], cf[CF_NSUB] = self.h, nsub
        cf[CF_AMAX], cf[CF_VMAX] = config.max_acceleration, config.max_speed
        cf[CF_LO], cf[CF_HI] = config.rail_limits
        cf[CF_JERK] = math.inf if config.drive_jerk_limit is None else config.drive_jerk_limit
        cf[CF_QD], cf[CF_QS] = drive_process_noise, swing_process_noise
        cf[CF_SX], cf[CF_SV] = sigma("trolley_position"), sigma("trolley_velocity")
        cf[CF_STH], cf[CF_SOM] = sigma("swing_angle"), sigma("swing_rate")
        cf[CF_LAT], cf[CF_PER] = latency, period
        cf[CF_HOIST] = 1.0 if self.hoisting else 0.0
        cf[CF_T0], cf[CF_HVMAX], cf[CF_HAMAX] = (config.hoist_start_time, config.hoist_max_speed,
                                                 config.hoist_max_acceleration)
        cf[CF_KNOCK_THR] = knock_threshold
        cf[CF_FORGET] = 1.0 if not math.isfinite(likelihood_memory) else math.exp(-1.0 / likelihood_memory)
        if knock_impulse is None:
            knock_impulse = float(config.knock_impulse_range[1]) if config.knock_rate > 0.0 else 0.0
        if not (math.isfinite(knock_impulse) and knock_impulse >= 0.0):
            raise ValueError(f"{owner}.knock_impulse = {knock_impulse!r} N s must be >= 0")
        cf[CF_KNOCK_J] = float(knock_impulse)
        cf[CF_TH_VAR0] = _variance(config.initial_swing_range) + 1e-8
        cf[CF_OM_VAR0] = _variance(config.initial_swing_rate_range) + 1e-8
        cf[CF_MIN_MASS] = float(min(masses))
        cf[CF_G] = GRAVITY
        cf[CF_PRUNE] = prune
        cf[CF_KNOCK_MEMORY] = knock_memory
        cf[CF_KNOCK_SUM] = knock_sum_threshold
        cf[CF_FADING] = fading
        cf[CF_FADING_FROM] = fading_from
        self._cf = cf

    @property
    def state_size(self) -> int:
        """Width of the per-env state row."""
        return self._size

    def observation(self, q: dict) -> np.ndarray:
        """The (n, 8) array of the quantities the compiled loops read, from a decoded observation."""
        n = np.asarray(q["trolley_position"]).shape[0]
        out = np.full((n, Q_SIZE), np.nan)
        for col, name in ((Q_X, "trolley_position"), (Q_V, "trolley_velocity"), (Q_TH, "swing_angle"),
                          (Q_OM, "swing_rate"), (Q_ROPE, "rope_length"), (Q_ROPE_ERR, "rope_target_error"),
                          (Q_ERR, "target_error"), (Q_MASS, "payload_mass")):
            if name in q:
                out[:, col] = q[name]
        if not self.hoisting:
            out[:, Q_ROPE_ERR] = 0.0
        return out

    def _check(self, state):
        if not (isinstance(state, np.ndarray) and state.dtype == np.float64 and state.ndim == 2
                and state.shape[1] == self._size and state.flags.c_contiguous):
            raise ValueError(f"FieldEstimator: state must be a C-contiguous float64 array (n, {self._size})")

    def start(self, state: np.ndarray, rows, q: dict) -> None:
        """Initialise the rows ``rows`` (bool (n,)) from their reset observation ``q``: the trolley at rest at the
        measured position (the env's reset), the rope at the measured length, the swing from the camera's first
        sample with the configured initial-swing ranges as prior."""
        self._check(state)
        _start_rows(state, self.observation(q), np.asarray(rows, dtype=np.bool_), self._lay, self._cf,
                    self.offsets)

    def update(self, state: np.ndarray, q: dict, rows=None) -> None:
        """Advance the rows ``rows`` (bool (n,), default all) by one control step under their recorded command and
        update them with the new observation ``q``."""
        self._check(state)
        rows = np.ones(state.shape[0], dtype=np.bool_) if rows is None else np.asarray(rows, dtype=np.bool_)
        _update_rows(state, self.observation(q), rows, self._lay, self._cf, self._whole, self._frac, self._tau,
                     self.offsets)

    def record_command(self, state: np.ndarray, u) -> None:
        """Store the trolley command [m/s^2] sent at this step, per env."""
        self._check(state)
        _record_commands(state, np.ascontiguousarray(np.broadcast_to(np.asarray(u, dtype=np.float64),
                                                                     (state.shape[0],))), self._lay)

    def _outputs(self, state) -> np.ndarray:
        self._check(state)
        out = np.zeros((state.shape[0], P_SIZE))
        _predict_rows(state, self._lay, self._cf, self._whole, self._frac, self._tau, self.lags, self.delays,
                      self.offsets, out)
        return out

    def predict(self, state: np.ndarray) -> PredictedState:
        """The estimated state when a command sent now starts to act (see :class:`PredictedState`)."""
        return self._predicted(self._outputs(state))

    def estimates(self, state: np.ndarray) -> dict:
        """The present estimate per env ((n,) arrays, SI): ``x``, ``v`` and ``drive_acceleration`` (posterior means
        of the drive bank), ``swing_angle`` and ``swing_rate`` (predicted from the last camera sample to now),
        ``rope_length``, ``length_offset`` (posterior mean) and ``pendulum_length``; the identified
        ``drive_delay`` and ``drive_time_constant`` (posterior means) and ``knocks`` (camera samples taken as
        knocks); ``offset_weights`` (n, candidates) and ``drive_weights`` (n, candidates)."""
        return self._estimates(self._outputs(state), state)

    def predict_and_estimates(self, state: np.ndarray) -> tuple[PredictedState, dict]:
        """``(predict(state), estimates(state))`` from one run of the prediction (which both read)."""
        o = self._outputs(state)
        return self._predicted(o), self._estimates(o, state)

    @staticmethod
    def _predicted(o: np.ndarray) -> PredictedState:
        return PredictedState(x=o[:, P_X], v=o[:, P_V], a=o[:, P_A], w=o[:, P_W], theta=o[:, P_TH],
                              omega=o[:, P_OM], length=o[:, P_LEN], length_rate=o[:, P_LRATE], T=o[:, P_T],
                              delay=o[:, P_DELAY], horizon=o[:, P_HORIZON], target=o[:, E_TARGET],
                              offset=o[:, E_OFFSET], lag_mean=o[:, E_T])

    def _estimates(self, o: np.ndarray, state: np.ndarray) -> dict:
        pll = state[:, self.blocks["pll"]]
        dll = state[:, self.blocks["dll"]]
        return {"x": o[:, E_X], "v": o[:, E_V], "drive_acceleration": o[:, E_A], "swing_angle": o[:, E_TH],
                "swing_rate": o[:, E_OM], "rope_length": o[:, E_ROPE], "length_offset": o[:, E_OFFSET],
                "pendulum_length": o[:, E_ROPE] + o[:, E_OFFSET], "drive_delay": o[:, E_DELAY],
                "drive_time_constant": o[:, E_T], "knocks": o[:, E_KNOCKS],
                "offset_weights": _softmax(pll), "drive_weights": _softmax(dll)}


def _softmax(ll: np.ndarray) -> np.ndarray:
    w = np.exp(ll - ll.max(axis=1, keepdims=True))
    return w / w.sum(axis=1, keepdims=True)


def _grid(bounds, value, step, count=None) -> np.ndarray:
    """Candidates over ``bounds`` (every ``step``, or ``count`` of them), or the fixed ``value``."""
    if bounds is None:
        return np.array([float(value)])
    lo, hi = float(bounds[0]), float(bounds[1])
    if hi <= lo:
        return np.array([lo])
    if count is None:
        count = int(round((hi - lo) / step)) + 1
    return np.linspace(lo, hi, max(int(count), 2))


def _variance(bounds) -> float:
    """Variance of a uniform draw from ``bounds`` (0 when fixed)."""
    if bounds is None:
        return 0.0
    return (float(bounds[1]) - float(bounds[0])) ** 2 / 12.0
