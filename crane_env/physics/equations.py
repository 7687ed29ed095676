"""Equations of motion of the ladle crane (derivation: ``docs/model.md``), compiled with numba.

Generalised coordinates, for N beam modes (n = N + 2 in all)::

    y = [q_1 .. q_N,  theta,  r]

* ``q_i`` [m]: modal coordinates of the beam deflection w(x, t) = sum_i sin(i pi x / l_b) q_i(t), down positive;
* ``theta`` [rad]: payload swing angle, positive when the payload is ahead of the trolley (+x);
* ``r`` [m]: stretch of the cabin spring (cabin below its attachment point on the beam, down positive), so that
  the cabin's absolute displacement is w(x_d) + r.  Integrating r instead of the cabin's absolute position keeps
  the spring force k_d r accurate for very stiff suspensions.

The trolley moves on a prescribed path x_c(t) with velocity v_c and a piecewise-constant acceleration a_c; it is
a kinematic input, not a coordinate.  So is the pendulum length l(t) (hoisting: rate l', acceleration l''), and
a horizontal force F(t) on the payload enters as f = F / m_p (m_p the whole payload mass).  The residual
R(y, y', y'') = 0 of the equations of motion is, with phi = sin(i pi x_c / l_b), phi' and phi'' its x-derivatives
at the trolley, d = sin(i pi x_d / l_b), M_t and M_p the trolley+payload and payload masses on the girder, and
u = d^2 w(x_c(t), t)/dt^2 the trolley's vertical acceleration::

    u    = phi.q'' + 2 v_c phi'.q' + (a_c phi' + v_c^2 phi'').q
    R_q  = M_b q'' + C q' + K q + phi [M_t (u - g) - M_p l (sin th th'' + cos th th'^2)
                                        + M_p (l'' cos th - 2 l' th' sin th)] + d m_d (d.q'' + r'' - g)
    R_th = l th'' + 2 l' th' + a_c cos th + (g - u) sin th - f cos th
    R_r  = m_d (d.q'' + r'' - g) + c_d r' + k_d r

(docs/model.md derives them; with l' = l'' = f = 0 they are the paper's crane and the code computes exactly the same
numbers as before hoisting existed.)  ``nonlinear=False`` (paper §4.4) drops the swing's coupling to the beam: the
pendulum term in R_q is removed (the hoist's vertical load M_p l'' stays) and R_th = l th'' + 2 l' th' + a_c +
g th - f.  Without a cabin (m_d = 0) the cabin row is r'' = 0.

Every function takes the packed parameter vector of :meth:`CraneParams.packed` and works on one crane; the
drivers in :mod:`crane_env.envs.kernel` loop them over a batch.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import cached_njit
from .newmark import newmark_correct, newmark_predict
from .trig import sin_cos_of as _sin_cos
from .params import (
    P_CABIN,
    P_CD,
    P_G,
    P_HEADER,
    P_KD,
    P_LB,
    P_MODAL_MASS,
    P_NMODES,
    P_NONLINEAR,
    P_PAYLOAD,
    P_TROLLEY,
    CraneParams,
    static_modal_coordinate,
)

__all__ = [
    "energy",
    "eom_residual",
    "initial_acceleration",
    "midspan_shape",
    "mode_values",
    "newmark_substep",
    "static_state",
    "work_size",
]

STATUS_OK = 0
STATUS_NOT_CONVERGED = -1
STATUS_NON_FINITE = -2


@cached_njit(inline="always")
def mode_values(x, beam_length, n, work, fast_trig=False):
    """phi_i(x) = sin(i pi x / l_b) and its first two x-derivatives, i = 1..n, into work[0:n], work[n:2n] and
    work[2n:3n] (angle-addition recurrence: one sine and cosine for all modes; ``fast_trig``: :func:`crane_env.physics.trig.sin_cos_of`)."""
    alpha = math.pi * x / beam_length
    s1, c1 = _sin_cos(alpha, fast_trig)
    s = s1
    c = c1
    for i in range(n):
        k = (i + 1) * math.pi / beam_length
        work[i] = s
        work[n + i] = k * c
        work[2 * n + i] = -k * k * s
        s, c = s * c1 + c * s1, c * c1 - s * s1


@cached_njit
def work_size(n):
    """Scratch length for n modes: phi, phi', phi'', e and 1/diag(J) (n each), and four vectors of n + 2
    (residual, Newton correction, Newmark predictors)."""
    return 5 * n + 4 * (n + 2)


@cached_njit(inline="always")
def _residual_and_solve(pk, n, xc, vc, ac, lp, lpd, lpdd, fp, y, dy, ddy, cv, cx, work, res, delta, cached=False,
                        fast_trig=False):
    """Residual R at (y, dy, ddy) into ``res``, and the Newton correction delta = -J^-1 R into ``delta``, with
    the trolley at (x_c, v_c, a_c), the pendulum length l = lp with rate lpd and acceleration lpdd, and the force
    per payload mass fp = F / m_p on the payload.

    J = dR/dddy along the Newmark path (dy = dy* + cv ddy, y = y* + cx ddy): with cv = gamma dt, cx = beta dt^2 it
    is Newmark's effective matrix; with cv = cx = 0 it is the mass matrix.  J is diagonal plus low rank, so the
    solve eliminates theta and r and reduces to a 2x2 system: O(N) work.  ``fast_trig``: sines and cosines from
    :func:`crane_env.physics.trig.sin_cos_of`'s inline approximation.
    """
    mt = pk[P_TROLLEY] + pk[P_PAYLOAD]
    mp = pk[P_PAYLOAD]
    md = pk[P_CABIN]
    g = pk[P_G]
    kd = pk[P_KD]
    cd = pk[P_CD]
    lb = pk[P_LB]
    mb = pk[P_MODAL_MASS]
    nonlinear = pk[P_NONLINEAR] > 0.5
    K0 = P_HEADER
    C0 = P_HEADER + n
    D0 = P_HEADER + 2 * n
    if not cached:  # x_c, v_c, a_c, cv, cx are fixed over a substep: phi.., evec and 1/Dg too
        mode_values(xc, lb, n, work, fast_trig)

    th = y[n]
    thd = dy[n]
    thdd = ddy[n]
    r = y[n + 1]
    rd = dy[n + 1]
    rdd = ddy[n + 1]

    aqdd = 0.0
    conv = 0.0
    dqdd = 0.0
    vc2 = vc * vc
    for i in range(n):
        aqdd += work[i] * ddy[i]
        conv += 2.0 * vc * work[n + i] * dy[i] + (ac * work[n + i] + vc2 * work[2 * n + i]) * y[i]
        dqdd += pk[D0 + i] * ddy[i]
    u = aqdd + conv
    has_cabin = md > 0.0
    cabin_force = md * (dqdd + rdd - g)

    if nonlinear:
        st, ct = _sin_cos(th, fast_trig)
        # Each hoisting / force term is added last, so that with l' = l'' = f = 0 every number is the same as
        # without them, bit for bit (x + 0.0 == x).
        pend = -mp * lp * (st * thdd + ct * thd * thd) + mp * (lpdd * ct - 2.0 * lpd * thd * st)
        sq = (-mp * lp * (st + cx * (ct * thdd - st * thd * thd) + cv * 2.0 * ct * thd)
              - mp * (lpdd * st * cx + 2.0 * lpd * (cv * st + cx * ct * thd)))
        res[n] = lp * thdd + ac * ct + (g - u) * st + 2.0 * lpd * thd - fp * ct
        jtt = lp + cx * (-ac * st + (g - u) * ct + fp * st) + cv * 2.0 * lpd
        st_eff = st
    else:
        pend = mp * lpdd
        sq = 0.0
        res[n] = lp * thdd + ac + g * th + 2.0 * lpd * thd - fp
        jtt = lp + cx * g + cv * 2.0 * lpd
        st_eff = 0.0

    load = mt * (u - g) + pend
    for i in range(n):
        res[i] = mb * ddy[i] + pk[C0 + i] * dy[i] + pk[K0 + i] * y[i] + work[i] * load + pk[D0 + i] * cabin_force
    if has_cabin:
        res[n + 1] = cabin_force + cd * rd + kd * r
        jrr = md + cv * cd + cx * kd
    else:
        res[n + 1] = rdd
        jrr = 1.0

    # --- structured solve of J delta = -res ---------------------------------------------------------------
    ey0 = 0.0
    ea = 0.0
    ed = 0.0
    dy0 = 0.0
    da = 0.0
    dd = 0.0
    for i in range(n):
        if not cached:
            work[3 * n + i] = work[i] + cv * 2.0 * vc * work[n + i] + cx * (ac * work[n + i] + vc2 * work[2 * n + i])
            work[4 * n + i] = 1.0 / (mb + cv * pk[C0 + i] + cx * pk[K0 + i])
        inv = work[4 * n + i]
        y0 = -res[i] * inv
        ya = work[i] * inv
        yd = pk[D0 + i] * inv
        ey0 += work[3 * n + i] * y0
        ea += work[3 * n + i] * ya
        ed += work[3 * n + i] * yd
        dy0 += pk[D0 + i] * y0
        da += pk[D0 + i] * ya
        dd += pk[D0 + i] * yd
    c_a, c_d, d_th, d_r = coupled_corrections(mt, md, sq, st_eff, jtt, jrr, res[n], res[n + 1], ey0, ea, ed, dy0,
                                              da, dd)
    delta[n] = d_th
    delta[n + 1] = d_r
    for i in range(n):
        delta[i] = (-res[i] - work[i] * c_a - pk[D0 + i] * c_d) * work[4 * n + i]


@cached_njit(inline="always")
def coupled_corrections(mt, md, sq, st_eff, jtt, jrr, r_th, r_r, ey0, ea, ed, dy0, da, dd):
    """The 2x2 heart of the structured solve (shared with the lane form, ``physics.lanes``): from the sums over
    the modes of e_i, phi_i and d_i against the diagonal solves (ey0, ea, ed, dy0, da, dd), the swing and cabin rows'
    residuals r_th, r_r and pivots jtt, jrr, returns (c_a, c_d, delta theta'', delta r''), where every modal
    correction is (-R_i - phi_i c_a - d_i c_d) / Dg_i."""
    a1 = mt + sq * st_eff / jtt
    b1 = -sq * r_th / jtt
    a2 = md * (1.0 - md / jrr)
    b2 = -md * r_r / jrr
    m11 = 1.0 + ea * a1
    m12 = ed * a2
    m21 = da * a1
    m22 = 1.0 + dd * a2
    f1 = ey0 - ea * b1 - ed * b2
    f2 = dy0 - da * b1 - dd * b2
    det = m11 * m22 - m12 * m21
    s_proj = (f1 * m22 - m12 * f2) / det
    t_proj = (m11 * f2 - m21 * f1) / det
    return a1 * s_proj + b1, a2 * t_proj + b2, (-r_th + st_eff * s_proj) / jtt, (-r_r - md * t_proj) / jrr


@cached_njit
def initial_acceleration(pk, xc, vc, ac, lp, lpd, lpdd, fp, y, dy, ddy, work, fast_trig=False):
    """Solve the equations of motion for ddy at the state (y, dy), trolley kinematics (x_c, v_c, a_c), pendulum
    length, rate and acceleration (lp, lpd, lpdd) and force per payload mass fp.

    R is linear in ddy at a fixed state, so one solve with the mass matrix is exact.  Writes ``ddy`` in place.
    ``fast_trig``: as :func:`newmark_substep`.
    """
    n = int(pk[P_NMODES])
    m = n + 2
    base = 5 * n
    res = work[base:base + m]
    delta = work[base + m:base + 2 * m]
    for i in range(m):
        ddy[i] = 0.0
    _residual_and_solve(pk, n, xc, vc, ac, lp, lpd, lpdd, fp, y, dy, ddy, 0.0, 0.0, work, res, delta, False,
                        fast_trig)
    for i in range(m):
        ddy[i] = delta[i]


@cached_njit
def newmark_substep(pk, xc, vc, ac, lp, lpd, lpdd, fp, y, dy, ddy, dt, beta, gamma, tol, max_iter, work,
                    fast_trig=False):
    """One Newmark step of the crane to a trolley state (x_c, v_c, a_c), pendulum length (lp, lpd, lpdd) and
    payload force per mass fp at the end of the step.

    On entry (y, dy, ddy) is the state at the start; on return, the state at the end.  The nonlinear equations
    are solved by Newton's method until max|delta ddy| <= tol (max|ddy| + 1 m/s^2).  Returns the number of
    iterations, or STATUS_NOT_CONVERGED / STATUS_NON_FINITE (the arrays then hold garbage: keep a copy).
    ``fast_trig``: the sines and cosines of the equations from the inline :func:`crane_env.physics.trig.sin_cos`
    (within 1 ulp of the C library's; the envs' default) instead of libm (:func:`crane_env.physics.simulate.simulate`'s).
    """
    n = int(pk[P_NMODES])
    m = n + 2
    base = 5 * n
    res = work[base:base + m]
    delta = work[base + m:base + 2 * m]
    y_pred = work[base + 2 * m:base + 3 * m]
    dy_pred = work[base + 3 * m:base + 4 * m]
    newmark_predict(y, dy, ddy, dt, beta, gamma, y_pred, dy_pred)
    cx = beta * dt * dt
    cv = gamma * dt
    for it in range(1, max_iter + 1):
        newmark_correct(y_pred, dy_pred, ddy, dt, beta, gamma, y, dy)
        _residual_and_solve(pk, n, xc, vc, ac, lp, lpd, lpdd, fp, y, dy, ddy, cv, cx, work, res, delta, it > 1,
                            fast_trig)
        amax = 0.0
        dmax = 0.0
        check = 0.0  # NaN or inf if any entry is: max() would drop a NaN
        for i in range(m):
            ddy[i] += delta[i]
            a_abs = abs(ddy[i])
            d_abs = abs(delta[i])
            amax = max(amax, a_abs)
            dmax = max(dmax, d_abs)
            check += a_abs + d_abs
        if not math.isfinite(check):
            return STATUS_NON_FINITE
        if dmax <= tol * (amax + 1.0):
            newmark_correct(y_pred, dy_pred, ddy, dt, beta, gamma, y, dy)
            return it
    return STATUS_NOT_CONVERGED


@cached_njit
def static_state(pk, xc, swing_angle, y, dy):
    """Static equilibrium with the trolley parked at x_c: beam deflected under the loads
    (:func:`crane_env.physics.params.static_modal_coordinate`), cabin spring stretched by m_d g / k_d, payload at
    ``swing_angle`` (0: hanging at rest), all velocities zero."""
    n = int(pk[P_NMODES])
    md = pk[P_CABIN]
    lb = pk[P_LB]
    for i in range(n):
        y[i] = static_modal_coordinate(pk, n, i, math.sin((i + 1) * math.pi * xc / lb))
    y[n] = swing_angle
    y[n + 1] = md * pk[P_G] / pk[P_KD] if md > 0.0 else 0.0
    for i in range(n + 2):
        dy[i] = 0.0


def midspan_shape(n_modes: int) -> np.ndarray:
    """sin(i pi / 2) for i = 1..N: midspan deflection = midspan_shape(N) @ q."""
    return np.sin(np.arange(1, n_modes + 1) * np.pi / 2.0).round(15)


def eom_residual(params: CraneParams, trolley_position: float, trolley_velocity: float, trolley_acceleration: float,
                 y, dy, ddy, *, rope_length: float | None = None, rope_rate: float = 0.0,
                 rope_acceleration: float = 0.0, payload_force: float = 0.0) -> np.ndarray:
    """The residual R(y, dy, ddy) of the equations of motion (see the module docstring), as a new array: zero on
    a solution.  (Not the residual policy, nor the residual swing of the evaluation metrics.)

    ``rope_length`` l [m] (default ``params.rope_length``), ``rope_rate`` l' [m/s] and ``rope_acceleration``
    l'' [m/s^2]: the pendulum length while hoisting; ``payload_force`` F [N]: horizontal force on the payload
    (+x)."""
    pk = params.packed()
    lp = params.rope_length if rope_length is None else float(rope_length)
    fp = _force_per_mass(params, payload_force, "eom_residual")
    n = params.n_modes
    y = np.ascontiguousarray(y, dtype=float)
    dy = np.ascontiguousarray(dy, dtype=float)
    ddy = np.ascontiguousarray(ddy, dtype=float)
    if y.shape != (n + 2,) or dy.shape != (n + 2,) or ddy.shape != (n + 2,):
        raise ValueError(f"y, dy, ddy must have shape ({n + 2},) for n_modes = {n}")
    work = np.zeros(work_size(n))
    res = np.zeros(n + 2)
    delta = np.zeros(n + 2)
    _residual_and_solve(pk, n, float(trolley_position), float(trolley_velocity), float(trolley_acceleration),
                        lp, float(rope_rate), float(rope_acceleration), fp, y, dy, ddy, 0.0, 0.0, work, res, delta)
    return res


def _force_per_mass(params: CraneParams, force, owner: str):
    """F / m_p [m/s^2] for a horizontal force F [N] (scalar or array) on the payload; a force on a payload of no
    mass is an error (it would accelerate it infinitely)."""
    f = np.asarray(force, dtype=float)
    if not np.all(np.isfinite(f)):
        raise ValueError(f"{owner}: payload_force must be finite [N]")
    if params.payload_mass <= 0.0:
        if np.any(f != 0.0):
            raise ValueError(f"{owner}: payload_force needs payload_mass > 0 kg (a force on a massless payload)")
        return f * 0.0 if f.ndim else 0.0
    out = f / params.payload_mass
    return out if f.ndim else float(out)


def energy(params: CraneParams, trolley_position: float, trolley_velocity: float, y, dy, *,
           rope_length: float | None = None, rope_rate: float = 0.0) -> float:
    """Total mechanical energy T + V [J] (gravity potential zero at the undeflected configuration), with the
    pendulum length ``rope_length`` [m] (default ``params.rope_length``) changing at ``rope_rate`` [m/s].

    Conserved when the trolley is parked, the rope length constant and all damping zero; while hoisting it
    changes by the hoist's work (docs/model.md)."""
    p = params
    n = p.n_modes
    y = np.asarray(y, dtype=float)
    dy = np.asarray(dy, dtype=float)
    i = p.mode_numbers
    k = i * np.pi / p.beam_length
    phi = np.sin(k * trolley_position)
    dphi = k * np.cos(k * trolley_position)
    dvec = np.sin(k * p.cabin_position)
    q, qd = y[:n], dy[:n]
    th, thd = y[n], dy[n]
    r, rd = y[n + 1], dy[n + 1]
    mc, mp, md = p.girder_trolley_mass, p.girder_payload_mass, p.cabin_mass
    lp = p.rope_length if rope_length is None else float(rope_length)
    lpd = float(rope_rate)
    g = p.gravity
    vc = trolley_velocity
    uc = phi @ qd + vc * (dphi @ q)  # vertical velocity of the trolley
    kinetic = 0.5 * p.modal_mass * (qd @ qd) + 0.5 * mc * (vc**2 + uc**2)
    kinetic += 0.5 * mp * ((vc + lpd * np.sin(th) + lp * np.cos(th) * thd) ** 2
                           + (uc + lpd * np.cos(th) - lp * np.sin(th) * thd) ** 2)
    kinetic += 0.5 * md * (dvec @ qd + rd) ** 2
    potential = 0.5 * np.sum(p.modal_stiffness * q**2) - (mc + mp) * g * (phi @ q) - mp * g * lp * np.cos(th)
    potential += 0.5 * p.cabin_stiffness * r**2 - md * g * (dvec @ q + r)
    return float(kinetic + potential)
