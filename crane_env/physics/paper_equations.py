"""The paper's own formulation of the crane, eqs. (13)-(15) and the Appendix, for side-by-side comparisons.

This module exists only so that ``docs/paper-comparison.md`` can show what the paper's equations give next to
the corrected model of :mod:`crane_env.physics.equations` (derivation and errata: ``docs/model.md``).  The physics core never
imports it.  It is an independent implementation (its own residual, a dense Newton solve with a finite-difference
Jacobian, its own Newmark loop), so agreement with the core where the two formulations coincide is a check of
both.

What is the paper's, and kept here on purpose:

* **The cabin** (eqs. 2, 3, 6, 9, 15).  The paper's cabin coordinate ``z_d`` enters the kinetic energy, the spring
  and the damper only through ``s = z_d - w(x_d)``: T_d = m_d (z_d' - w_d')^2 / 2, U_d = k_d (z_d - w_d)^2 / 2,
  D_d = c_d (z_d' - w_d')^2 / 2, while gravity works on ``z_d``.  Eq. (15) is then
  ``m_d s'' + c_d s' + k_d s = m_d g``: a fixed-base oscillator that the beam never excites, and the cabin terms of
  eq. (13) add up to ``-phi_j(x_d) [m_d s'' + c_d s' + k_d s] = -phi_j(x_d) m_d g``: the beam feels the cabin's
  static weight only, whatever k_d.  (The correct kinetic energy is m_d z_d'^2 / 2, see ``docs/model.md``.)
  Here ``z_d`` is read as the cabin's absolute displacement (down) and ``z_d - w(x_d)`` as the relative one.
* **The beam damping** (eq. 13 / Appendix): ``2 xi_j m_b l_b omega_j q_j'`` on a modal mass ``m_b l_b / 2``, i.e.
  twice the stated ratio; ``damping_factor`` (default 2.0, the paper) multiplies the correct ``2 xi omega M_b``.
* **The start** (§3, step 1): every displacement, velocity and acceleration zero (``initial_state="zero"``,
  the default here); ``"static"`` starts from the paper model's own static equilibrium instead.

What is taken from the Appendix rather than the printed eq. (13): the ``x_c'' phi'(x_c) q`` term (eq. 13 prints
``x_c'``).  The loads on the girder are ``load_share * m_c`` and ``load_share * m_p`` of the given
:class:`CraneParams` (§4.2 says half; the Appendix's ``P_M = 2 (m_c + m_p) / m_b l_b`` has the whole masses: choose
with ``load_share``).  The time integration is monolithic (every coordinate solved together to a tolerance), not
the paper's staggered single pass: the comparison is between formulations, not between solvers.
``nonlinear=False`` drops the payload's pendulum force on the beam and linearises eq. (14), as the core does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import checks
from ._jit import cached_njit
from .newmark import NewmarkConvergenceError
from .params import CraneParams
from .simulate import SimulationResult, validated_grid

__all__ = ["PaperResult", "paper_packed", "paper_residual", "paper_simulate"]

# Packed layout (private to this module, so the compiled code never depends on the core's layout constants).
_MT, _MP, _MD, _LP, _G, _KD, _CD, _XD, _LB, _MB, _NL, _N = range(12)
_HDR = 12


def paper_packed(params: CraneParams, damping_factor: float = 2.0) -> np.ndarray:
    """The paper model's parameters as a flat vector: header, then K_i, C_i (times ``damping_factor``), d_i."""
    checks.number("paper_packed", "damping_factor", damping_factor, low=0.0)
    p = params
    n = p.n_modes
    out = np.zeros(_HDR + 3 * n)
    out[_MT] = p.girder_trolley_mass + p.girder_payload_mass
    out[_MP] = p.girder_payload_mass
    out[_MD] = p.cabin_mass
    out[_LP] = p.rope_length
    out[_G] = p.gravity
    has_cabin = p.cabin_mass > 0.0
    out[_KD] = p.cabin_stiffness if has_cabin else 0.0
    out[_CD] = p.cabin_damping if has_cabin else 0.0
    out[_XD] = p.cabin_position
    out[_LB] = p.beam_length
    out[_MB] = p.modal_mass
    out[_NL] = 1.0 if p.nonlinear else 0.0
    out[_N] = n
    out[_HDR:_HDR + n] = p.modal_stiffness
    out[_HDR + n:_HDR + 2 * n] = damping_factor * p.modal_damping
    out[_HDR + 2 * n:_HDR + 3 * n] = np.sin(p.mode_numbers * math.pi * p.cabin_position / p.beam_length)
    return out


@cached_njit
def _modes(pk, xc, modes):
    """phi_i, phi_i', phi_i'' at the trolley (rows 0-2 of ``modes``), i = 1..N."""
    n = int(pk[_N])
    lb = pk[_LB]
    for i in range(n):
        k = (i + 1) * math.pi / lb
        modes[0, i] = math.sin(k * xc)
        modes[1, i] = k * math.cos(k * xc)
        modes[2, i] = -k * k * modes[0, i]


@cached_njit
def _residual(pk, modes, vc, ac, y, dy, ddy, res):
    """Residual of eqs. (13)-(15) (Appendix form), rows: N beam rows [N], swing [m/s^2], cabin [N]; ``modes``
    from :func:`_modes` at the trolley position."""
    n = int(pk[_N])
    mt = pk[_MT]
    mp = pk[_MP]
    md = pk[_MD]
    lp = pk[_LP]
    g = pk[_G]
    kd = pk[_KD]
    cd = pk[_CD]
    mb = pk[_MB]
    u = 0.0
    wd = 0.0
    wd_dot = 0.0
    wd_ddot = 0.0
    for i in range(n):
        u += modes[0, i] * ddy[i] + 2.0 * vc * modes[1, i] * dy[i] + (ac * modes[1, i] + vc * vc * modes[2, i]) * y[i]
        d = pk[_HDR + 2 * n + i]
        wd += d * y[i]
        wd_dot += d * dy[i]
        wd_ddot += d * ddy[i]
    th = y[n]
    thd = dy[n]
    thdd = ddy[n]
    z = y[n + 1]
    zd = dy[n + 1]
    zdd = ddy[n + 1]
    if pk[_NL] > 0.5:
        pend = -mp * lp * (math.sin(th) * thdd + math.cos(th) * thd * thd)
        res[n] = lp * thdd + ac * math.cos(th) + (g - u) * math.sin(th)
    else:
        pend = 0.0
        res[n] = lp * thdd + ac + g * th
    # Cabin terms of eq. (13): m_d d_j (w_d'' - z_d'') + c_d d_j (w_d' - z_d') + k_d d_j (w_d - z_d).
    cab = md * (wd_ddot - zdd) + cd * (wd_dot - zd) + kd * (wd - z)
    load = mt * (u - g) + pend
    for i in range(n):
        res[i] = (mb * ddy[i] + pk[_HDR + n + i] * dy[i] + pk[_HDR + i] * y[i] + modes[0, i] * load
                  + pk[_HDR + 2 * n + i] * cab)
    if md > 0.0:
        res[n + 1] = md * (zdd - wd_ddot) + cd * (zd - wd_dot) + kd * (z - wd) - md * g  # eq. (15)
    else:
        res[n + 1] = zdd


@cached_njit
def _lu_factor(a, piv):
    """In-place LU factorisation with partial pivoting (row swaps recorded in ``piv``)."""
    m = a.shape[0]
    for col in range(m):
        p = col
        big = abs(a[col, col])
        for r in range(col + 1, m):
            if abs(a[r, col]) > big:
                big = abs(a[r, col])
                p = r
        piv[col] = p
        if p != col:
            for c in range(m):
                tmp = a[col, c]
                a[col, c] = a[p, c]
                a[p, c] = tmp
        for r in range(col + 1, m):
            a[r, col] /= a[col, col]
            f = a[r, col]
            if f != 0.0:
                for c in range(col + 1, m):
                    a[r, c] -= f * a[col, c]


@cached_njit
def _lu_solve(a, piv, b, x):
    """Solve with the factors of :func:`_lu_factor`; ``b`` is overwritten."""
    m = b.shape[0]
    for col in range(m):
        p = piv[col]
        if p != col:
            tmp = b[col]
            b[col] = b[p]
            b[p] = tmp
    for r in range(m):
        s = b[r]
        for c in range(r):
            s -= a[r, c] * b[c]
        b[r] = s
    for r in range(m - 1, -1, -1):
        s = b[r]
        for c in range(r + 1, m):
            s -= a[r, c] * x[c]
        x[r] = s / a[r, r]


@cached_njit
def _newton(pk, xc, vc, ac, y_pred, dy_pred, ddy, cx, cv, tol, max_iter, y, dy):
    """Solve R(y_pred + cx a, dy_pred + cv a, a) = 0 for a (in ``ddy``, updated in place); y, dy on return hold
    the state at the solution.  Returns the iteration count, or -1 (no convergence) / -2 (non-finite).

    The Jacobian dR/da (finite differences along the Newmark path) is formed and factorised on the first
    iteration and again every fifth: R is affine in a except through the swing angle, so the first one nearly
    always suffices."""
    m = ddy.shape[0]
    modes = np.empty((3, m - 2))
    _modes(pk, xc, modes)
    res = np.empty(m)
    res2 = np.empty(m)
    jac = np.empty((m, m))
    piv = np.empty(m, dtype=np.int64)
    rhs = np.empty(m)
    delta = np.empty(m)
    trial = np.empty(m)
    for it in range(1, max_iter + 1):
        for i in range(m):
            y[i] = y_pred[i] + cx * ddy[i]
            dy[i] = dy_pred[i] + cv * ddy[i]
        _residual(pk, modes, vc, ac, y, dy, ddy, res)
        if (it - 1) % 5 == 0:
            for k in range(m):
                h = 1e-6 * (1.0 + abs(ddy[k]))
                for i in range(m):
                    trial[i] = ddy[i]
                trial[k] += h
                for i in range(m):
                    y[i] = y_pred[i] + cx * trial[i]
                    dy[i] = dy_pred[i] + cv * trial[i]
                _residual(pk, modes, vc, ac, y, dy, trial, res2)
                for i in range(m):
                    jac[i, k] = (res2[i] - res[i]) / h
            _lu_factor(jac, piv)
        for i in range(m):
            rhs[i] = -res[i]
        _lu_solve(jac, piv, rhs, delta)
        amax = 0.0
        dmax = 0.0
        check = 0.0  # NaN or inf if any entry is: max() would drop a NaN
        for i in range(m):
            ddy[i] += delta[i]
            amax = max(amax, abs(ddy[i]))
            dmax = max(dmax, abs(delta[i]))
            check += abs(ddy[i]) + abs(delta[i])
        if not math.isfinite(check):
            return -2
        if dmax <= tol * (amax + 1.0):
            for i in range(m):
                y[i] = y_pred[i] + cx * ddy[i]
                dy[i] = dy_pred[i] + cv * ddy[i]
            return it
    return -1


@cached_njit
def _paper_kernel(pk, xs, vs, accs, dt, beta, gamma, tol, max_iter, y, dy, ddy, out_y, out_dy, out_ddy, iters):
    m = y.shape[0]
    y_pred = np.empty(m)
    dy_pred = np.empty(m)
    y0 = y.copy()
    dy0 = dy.copy()
    # Consistent acceleration at the start and wherever the trolley's acceleration jumps (R is linear in ddy at
    # a fixed state, so two Newton passes with cx = cv = 0 solve it).
    it0 = _newton(pk, xs[0], vs[0], accs[0], y0, dy0, ddy, 0.0, 0.0, tol, max_iter, y, dy)
    if it0 < 0:
        iters[0] = it0
        return -1
    for i in range(m):
        out_y[0, i] = y[i]
        out_dy[0, i] = dy[i]
        out_ddy[0, i] = ddy[i]
    n_steps = accs.shape[0]
    for k in range(n_steps):
        if k > 0 and accs[k] != accs[k - 1]:
            for i in range(m):
                y0[i] = y[i]
                dy0[i] = dy[i]
            it0 = _newton(pk, xs[k], vs[k], accs[k], y0, dy0, ddy, 0.0, 0.0, tol, max_iter, y, dy)
            if it0 < 0:
                iters[k + 1] = it0
                return k
            for i in range(m):
                out_ddy[k, i] = ddy[i]
        cy = dt * dt * (0.5 - beta)
        cvp = dt * (1.0 - gamma)
        for i in range(m):
            y_pred[i] = y[i] + dt * dy[i] + cy * ddy[i]
            dy_pred[i] = dy[i] + cvp * ddy[i]
        it = _newton(pk, xs[k + 1], vs[k + 1], accs[k], y_pred, dy_pred, ddy, beta * dt * dt, gamma * dt, tol,
                     max_iter, y, dy)
        iters[k + 1] = it
        if it < 0:
            return k
        for i in range(m):
            out_y[k + 1, i] = y[i]
            out_dy[k + 1, i] = dy[i]
            out_ddy[k + 1, i] = ddy[i]
    return n_steps


def paper_residual(params: CraneParams, trolley_position: float, trolley_velocity: float,
                   trolley_acceleration: float, y, dy, ddy, damping_factor: float = 2.0) -> np.ndarray:
    """Residual of the paper's equations at (y, dy, ddy), y = [q_1..q_N, theta, z_d] (a new array)."""
    pk = paper_packed(params, damping_factor)
    n = params.n_modes
    arrs = [np.ascontiguousarray(a, dtype=float) for a in (y, dy, ddy)]
    if any(a.shape != (n + 2,) for a in arrs):
        raise ValueError(f"paper_residual: y, dy, ddy must have shape ({n + 2},) for n_modes = {n}")
    res = np.zeros(n + 2)
    modes = np.empty((3, n))
    _modes(pk, float(trolley_position), modes)
    _residual(pk, modes, float(trolley_velocity), float(trolley_acceleration), *arrs, res)
    return res


@dataclass(frozen=True)
class PaperResult(SimulationResult):
    """Time histories of :func:`paper_simulate`, with the attribute names of :class:`SimulationResult`.

    ``y`` = [q_1..q_N, theta, z_d]; ``cabin_displacement`` = z_d [m, down]; ``cabin_relative_displacement`` =
    z_d - w(x_d) [m]; ``cabin_acceleration`` = z_d'' [m/s^2].
    """


def paper_simulate(params: CraneParams, profile, t_end: float, dt: float = 1e-3, *, initial_swing_angle: float = 0.0,
                   initial_state: str = "zero", damping_factor: float = 2.0, gamma: float = 0.5, beta: float = 0.25,
                   tol: float = 1e-10, max_iter: int = 25) -> PaperResult:
    """Simulate the paper's formulation (see the module docstring) along a prescribed trolley ``profile``.

    Args mirror :func:`crane_env.physics.simulate`; ``initial_state`` defaults to the paper's ``"zero"``;
    ``damping_factor`` multiplies the correct modal damping (2.0 = the paper's eq. 13).
    """
    t, x, v, a_seg = validated_grid("paper_simulate", params, profile, t_end, dt, initial_state,
                                    initial_swing_angle, max_iter)
    lb = params.beam_length
    pk = paper_packed(params, damping_factor)
    n = params.n_modes
    m = n + 2
    y = np.zeros(m)
    dy = np.zeros(m)
    ddy = np.zeros(m)
    dvec = pk[_HDR + 2 * n:_HDR + 3 * n]
    if initial_state == "static":
        phi = np.sin(params.mode_numbers * math.pi * x[0] / lb)
        # The paper's beam carries the trolley, the payload and (through eq. 13 + 15) the cabin's weight.
        y[:n] = (pk[_MT] * params.gravity * phi + pk[_MD] * params.gravity * dvec) / pk[_HDR:_HDR + n]
        if pk[_MD] > 0:
            y[n + 1] = dvec @ y[:n] + pk[_MD] * params.gravity / pk[_KD]
    y[n] = float(initial_swing_angle)
    steps = a_seg.shape[0]
    out_y = np.empty((steps + 1, m))
    out_dy = np.empty((steps + 1, m))
    out_ddy = np.empty((steps + 1, m))
    iters = np.zeros(steps + 1, dtype=np.int64)
    done = _paper_kernel(pk, x, v, a_seg, float(dt), float(beta), float(gamma), float(tol), int(max_iter), y, dy,
                         ddy, out_y, out_dy, out_ddy, iters)
    if done < steps:
        at = t[max(done, 0) + 1] if done >= 0 else t[0]
        raise NewmarkConvergenceError(f"paper_simulate: the step at t = {at:.6g} s did not converge; try a smaller dt")
    acc_hist = np.append(a_seg, a_seg[-1] if steps else 0.0)
    q = out_y[:, :n]
    mid = np.sin(params.mode_numbers * math.pi / 2.0).round(15)
    wd = q @ dvec
    return PaperResult(
        params=params, t=t, trolley_position=x, trolley_velocity=v, trolley_acceleration=acc_hist,
        swing_angle=out_y[:, n].copy(), swing_rate=out_dy[:, n].copy(), midspan_deflection=q @ mid,
        midspan_velocity=out_dy[:, :n] @ mid, modal_coordinates=q.copy(), cabin_displacement=out_y[:, n + 1].copy(),
        cabin_relative_displacement=out_y[:, n + 1] - wd, cabin_acceleration=out_ddy[:, n + 1].copy(),
        newton_iterations=iters, y=out_y, dy=out_dy, ddy=out_ddy, rope_length=np.full(steps + 1, params.rope_length),
        rope_rate=np.zeros(steps + 1), rope_acceleration=np.zeros(steps + 1), payload_force=np.zeros(steps + 1),
    )
