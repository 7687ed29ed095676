"""Symbolic derivation of the ladle-crane equations of motion from the Lagrangian (see ``docs/model.md``).

Everything is built from positions and energies; nothing is copied from ``crane_env/physics/equations.py``, so that the
tests in ``tests/test_derivation.py`` can compare the two.  The module also writes down the paper's own
equations (2)-(15) as printed, and the Lagrange equations of the paper's own energies (3)-(9), so the
differences listed in ``docs/model.md`` are checked symbolically rather than by eye.

Conventions (same as the package): x along the beam, z down.  Generalised coordinates for N modes::

    y = [q_1 .. q_N, theta, r]

with w(x, t) = sum_i sin(i pi x / l_b) q_i(t), theta the swing angle (+ when the payload is ahead of the
trolley, +x) and r the stretch of the cabin spring (cabin absolute vertical displacement w(x_d) + r).  The
trolley position X(t) is prescribed, with velocity V and acceleration A.  ``s`` (load share) multiplies the
trolley and payload masses; the cabin hangs with its whole mass.

Usage::

    python -m crane_env.studies.derivation   # prints the residual rows for N = 2
    from crane_env.studies.derivation import residual_rows, residual_function

Time derivatives are taken with an explicit chain rule (``total_derivative``): d/dt f = sum_k f_{y_k} y'_k +
f_{y'_k} y''_k + f_X V + f_V A.  No sympy ``Function`` objects are needed, which keeps N = 3 fast.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np
import sympy as sp

__all__ = [
    "PARAM_NAMES",
    "make_symbols",
    "total_derivative",
    "crane_energies",
    "lagrange_rows",
    "mode_shape",
    "unscaled_rows",
    "residual_rows",
    "mass_matrix",
    "residual_function",
    "mass_matrix_function",
    "param_values",
    "paper_symbols",
    "paper_energies",
    "paper_lagrange_rows",
    "paper_printed_rows",
    "ode_function",
]

#: Parameter symbols, in the order the lambdified functions take them (see ``param_values``).
PARAM_NAMES = ("m_c", "m_p", "s", "m_d", "l_p", "g", "k_d", "c_d", "x_d", "l_b", "m_b", "EI", "xi")


# ---------------------------------------------------------------------------------------------------------------
# symbols and the chain rule
@functools.lru_cache(maxsize=None)
def make_symbols(n_modes: int) -> SimpleNamespace:
    """All symbols for N = ``n_modes``: coordinates, their rates and accelerations, trolley kinematics, parameters."""
    if n_modes < 1:
        raise ValueError(f"n_modes = {n_modes!r} must be >= 1")
    n = n_modes
    S = SimpleNamespace(n=n)
    S.q = list(sp.symbols(f"q1:{n + 1}", real=True))
    S.dq = list(sp.symbols(f"dq1:{n + 1}", real=True))
    S.ddq = list(sp.symbols(f"ddq1:{n + 1}", real=True))
    S.th, S.dth, S.ddth = sp.symbols("theta dtheta ddtheta", real=True)
    S.r, S.dr, S.ddr = sp.symbols("r dr ddr", real=True)
    S.X, S.V, S.A = sp.symbols("X V A", real=True)  # trolley position, velocity, acceleration (prescribed)
    S.x = sp.Symbol("x", real=True)  # position along the beam
    for name in PARAM_NAMES:
        setattr(S, name, sp.Symbol(name, positive=True))
    S.params = [getattr(S, name) for name in PARAM_NAMES]
    S.y = S.q + [S.th, S.r]
    S.dy = S.dq + [S.dth, S.dr]
    S.ddy = S.ddq + [S.ddth, S.ddr]
    return S


def total_derivative(expr, S, coords=None, rates=None, accels=None):
    """d/dt of ``expr`` along a motion: coordinates -> rates -> accelerations, X -> V -> A (A piecewise constant)."""
    coords = S.y if coords is None else coords
    rates = S.dy if rates is None else rates
    accels = S.ddy if accels is None else accels
    out = sp.diff(expr, S.X) * S.V + sp.diff(expr, S.V) * S.A
    for c, v, a in zip(coords, rates, accels):
        out += sp.diff(expr, c) * v + sp.diff(expr, v) * a
    return out


def mode_shape(i: int, x, S):
    """phi_i(x) = sin(i pi x / l_b): the i-th mode of the simply supported beam."""
    return sp.sin(i * sp.pi * x / S.l_b)


def deflection(x, S, q=None):
    """w(x) = sum_i phi_i(x) q_i."""
    q = S.q if q is None else q
    return sum(mode_shape(i + 1, x, S) * q[i] for i in range(S.n))


@functools.lru_cache(maxsize=None)
def _beam_integrals(n_modes: int):
    """Modal mass and stiffness from the integrals over the span (orthogonality is derived, not assumed).

    Returns (T_b, U_b) with T_b = m_b/2 int (dw/dt)^2 dx and U_b = EI/2 int (d^2w/dx^2)^2 dx."""
    S = make_symbols(n_modes)
    x, lb = S.x, S.l_b
    T = sp.Integer(0)
    U = sp.Integer(0)
    for i in range(1, n_modes + 1):
        for j in range(1, n_modes + 1):
            pi_pj = sp.integrate(mode_shape(i, x, S) * mode_shape(j, x, S), (x, 0, lb))
            ci_cj = sp.integrate(sp.diff(mode_shape(i, x, S), x, 2) * sp.diff(mode_shape(j, x, S), x, 2),
                                 (x, 0, lb))
            T += sp.Rational(1, 2) * S.m_b * sp.simplify(pi_pj) * S.dq[i - 1] * S.dq[j - 1]
            U += sp.Rational(1, 2) * S.EI * sp.simplify(ci_cj) * S.q[i - 1] * S.q[j - 1]
    return sp.expand(T), sp.expand(U)


# ---------------------------------------------------------------------------------------------------------------
# our model
def crane_energies(n_modes: int):
    """Kinetic energy T, potential energy V and Rayleigh dissipation D of the crane (our formulation).

    Positions (z down): beam element (x, w(x)); trolley (X, w(X)); payload (X + l sin th, w(X) + l cos th);
    cabin (x_d, w(x_d) + r).  Trolley mass s m_c and payload mass s m_p act on the girder; the cabin m_d.
    Beam modal damping C_i = 2 xi omega_i M_i with M_i, K_i the modal mass and stiffness and
    omega_i = sqrt(K_i / M_i), so that a bare mode decays with damping ratio xi.
    """
    S = make_symbols(n_modes)
    T_b, U_b = _beam_integrals(n_modes)
    Mc = S.s * S.m_c
    Mp = S.s * S.m_p
    wc = deflection(S.X, S)
    wd = deflection(S.x_d, S)
    # trolley
    xc_dot, zc_dot = S.V, total_derivative(wc, S)
    T_c = sp.Rational(1, 2) * Mc * (xc_dot**2 + zc_dot**2)
    V_c = -Mc * S.g * wc
    # payload
    xp = S.X + S.l_p * sp.sin(S.th)
    zp = wc + S.l_p * sp.cos(S.th)
    T_p = sp.Rational(1, 2) * Mp * (total_derivative(xp, S) ** 2 + total_derivative(zp, S) ** 2)
    V_p = -Mp * S.g * zp
    # cabin: absolute vertical displacement w(x_d) + r, spring stretch r
    zd = wd + S.r
    T_d = sp.Rational(1, 2) * S.m_d * total_derivative(zd, S) ** 2
    V_d = sp.Rational(1, 2) * S.k_d * S.r**2 - S.m_d * S.g * zd
    # dissipation
    D = sp.Rational(1, 2) * S.c_d * S.dr**2
    for i in range(n_modes):
        Mi = sp.diff(T_b, S.dq[i], 2)
        Ki = sp.diff(U_b, S.q[i], 2)
        Ci = 2 * S.xi * sp.sqrt(Ki / Mi) * Mi
        D += sp.Rational(1, 2) * Ci * S.dq[i] ** 2
    T = T_b + T_c + T_p + T_d
    V = U_b + V_c + V_p + V_d
    return T, V, D


def _second_order_truncation(expr, S):
    """The Taylor polynomial of degree 2 of ``expr`` in the small quantities (q, q', theta, theta', r, r')
    about the undeflected, hanging state; the trolley kinematics X, V, A are not small."""
    eps = sp.Symbol("epsilon")
    small = {c: eps * c for c in S.y + S.dy}
    e = expr.xreplace(small)
    out = e.subs(eps, 0)
    d1 = sp.diff(e, eps)
    out += d1.subs(eps, 0)
    out += sp.Rational(1, 2) * sp.diff(d1, eps).subs(eps, 0)
    return sp.expand(out)


def lagrange_rows(T, V, D, S, coords=None, rates=None, accels=None):
    """E_k = d/dt(dL/dy'_k) - dL/dy_k + dD/dy'_k with L = T - V (unscaled: generalised forces)."""
    coords = S.y if coords is None else coords
    rates = S.dy if rates is None else rates
    accels = S.ddy if accels is None else accels
    L = T - V
    rows = []
    for c, v in zip(coords, rates):
        p = sp.diff(L, v)
        rows.append(sp.expand(total_derivative(p, S, coords, rates, accels) - sp.diff(L, c) + sp.diff(D, v)))
    return rows


@functools.lru_cache(maxsize=None)
def _unscaled_rows(n_modes: int, nonlinear: bool):
    S = make_symbols(n_modes)
    T, V, D = crane_energies(n_modes)
    if not nonlinear:
        T = _second_order_truncation(T, S)
        V = _second_order_truncation(V, S)
    return tuple(lagrange_rows(T, V, D, S)), T


def unscaled_rows(n_modes: int, nonlinear: bool = True):
    """Lagrange's equations of the crane as they come (generalised forces, N), and the kinetic energy used."""
    return _unscaled_rows(n_modes, nonlinear)


@functools.lru_cache(maxsize=None)
def residual_rows(n_modes: int, nonlinear: bool = True):
    """The residual rows in the scaling of ``crane_env.physics.equations.eom_residual``.

    Beam rows and the cabin row are Lagrange's equations as they come (newtons); the swing row is divided by
    s m_p l_p, so it reads l th'' + A cos th + (g - u) sin th (nonlinear) or l th'' + A + g th (linearised).
    Returns a tuple of sympy expressions, linear in the accelerations ``S.ddy``.
    """
    S = make_symbols(n_modes)
    rows, _ = _unscaled_rows(n_modes, nonlinear)
    rows = list(rows)
    swing = sp.expand(rows[n_modes] / (S.s * S.m_p * S.l_p))
    swing = sp.expand(swing.subs(sp.sin(S.th) ** 2, 1 - sp.cos(S.th) ** 2))  # l (sin^2 + cos^2) th'' -> l th''
    if swing.has(S.m_p) or swing.has(S.s):
        raise AssertionError("the swing row did not factor as s m_p l_p (...)")
    rows[n_modes] = swing
    return tuple(rows)


@functools.lru_cache(maxsize=None)
def mass_matrix(n_modes: int, nonlinear: bool = True) -> sp.Matrix:
    """M = d^2 T / dy' dy' (the Hessian of the kinetic energy in the velocities), unscaled rows.

    It is also the coefficient of y'' in Lagrange's equations (checked in the tests)."""
    S = make_symbols(n_modes)
    _, T = _unscaled_rows(n_modes, nonlinear)
    return sp.hessian(T, S.dy)


def param_values(params) -> tuple:
    """The numeric values of ``PARAM_NAMES`` for a ``crane_env.CraneParams``."""
    p = params
    return (p.trolley_mass, p.payload_mass, p.load_share, p.cabin_mass, p.rope_length, p.gravity,
            p.cabin_stiffness, p.cabin_damping, p.cabin_position, p.beam_length, p.beam_mass_per_length,
            p.youngs_modulus * p.beam_inertia, p.damping_ratio)


def _lambdify_rows(rows, S, extra=()):
    args = list(S.params) + [S.X, S.V, S.A] + list(S.y) + list(S.dy) + list(S.ddy) + list(extra)
    return sp.lambdify(args, list(rows), modules="math", cse=True)


@functools.lru_cache(maxsize=None)
def _residual_callable(n_modes: int, nonlinear: bool):
    S = make_symbols(n_modes)
    return _lambdify_rows(residual_rows(n_modes, nonlinear), S)


def residual_function(n_modes: int, nonlinear: bool = True):
    """A numeric residual f(params, x_c, v_c, a_c, y, dy, ddy) -> ndarray, same rows and scaling as
    ``crane_env.physics.equations.eom_residual`` (but computed from the sympy derivation)."""
    fn = _residual_callable(n_modes, nonlinear)

    def residual(params, x_c, v_c, a_c, y, dy, ddy):
        args = list(param_values(params)) + [x_c, v_c, a_c] + list(y) + list(dy) + list(ddy)
        return np.array(fn(*map(float, args)), dtype=float)

    return residual


@functools.lru_cache(maxsize=None)
def _mass_callable(n_modes: int, nonlinear: bool):
    S = make_symbols(n_modes)
    M = mass_matrix(n_modes, nonlinear)
    args = list(S.params) + [S.X, S.V, S.A] + list(S.y) + list(S.dy)
    return sp.lambdify(args, M.tolist(), modules="math", cse=True)


def mass_matrix_function(n_modes: int, nonlinear: bool = True):
    """Numeric M(params, x_c, y) (unscaled rows: the Hessian of T), as an (N+2, N+2) array."""
    fn = _mass_callable(n_modes, nonlinear)
    n = n_modes + 2

    def mass(params, x_c, y, v_c=0.0, a_c=0.0, dy=None):
        dy = np.zeros(n) if dy is None else dy
        args = list(param_values(params)) + [x_c, v_c, a_c] + list(y) + list(dy)
        return np.array(fn(*map(float, args)), dtype=float)

    return mass


# ---------------------------------------------------------------------------------------------------------------
# the paper's equations, as printed, and the Lagrange equations of the paper's own energies
@functools.lru_cache(maxsize=None)
def paper_symbols(n_modes: int) -> SimpleNamespace:
    """The paper's coordinates (q, theta, z_d) with z_d the cabin coordinate of eqs. (2), (3), (6), (15)."""
    S = make_symbols(n_modes)
    P = SimpleNamespace(**vars(S))
    P.z, P.dz, P.ddz = sp.symbols("z_d dz_d ddz_d", real=True)
    P.y = S.q + [S.th, P.z]
    P.dy = S.dq + [S.dth, P.dz]
    P.ddy = S.ddq + [S.ddth, P.ddz]
    return P


def paper_energies(n_modes: int, damping: str = "eq11"):
    """T, U, D of the paper's eqs. (3), (5)-(9), with the masses m_c, m_p multiplied by the load share s.

    damping: "eq11" uses c_i = 2 xi m_b omega_i (eq. 11, as printed, a per-length quantity);
    "eq13" uses the coefficient 2 xi m_b l_b omega_i that eq. (13) shows.
    """
    P = paper_symbols(n_modes)
    n = n_modes
    Mc, Mp, md = P.s * P.m_c, P.s * P.m_p, P.m_d
    phi_c = [mode_shape(i + 1, P.X, P) for i in range(n)]
    dphi_c = [sp.diff(mode_shape(i + 1, P.x, P), P.x).subs(P.x, P.X) for i in range(n)]
    phi_d = [mode_shape(i + 1, P.x_d, P) for i in range(n)]
    uc = P.V * sum(dphi_c[i] * P.q[i] for i in range(n)) + sum(phi_c[i] * P.dq[i] for i in range(n))
    wd_dot = sum(phi_d[i] * P.dq[i] for i in range(n))
    half = sp.Rational(1, 2)
    T_b = sp.Rational(1, 4) * P.m_b * P.l_b * sum(v**2 for v in P.dq)
    T_c = half * Mc * (P.V**2 + uc**2)
    T_p = half * Mp * (uc**2 + P.V**2 + P.l_p**2 * P.dth**2 + 2 * P.l_p * P.V * P.dth * sp.cos(P.th)
                       - 2 * P.l_p * P.dth * sp.sin(P.th) * uc)
    T_d = half * md * (wd_dot**2 - 2 * P.dz * wd_dot + P.dz**2)
    U_b = P.EI * sp.pi**4 / (4 * P.l_b**3) * sum((i + 1) ** 4 * P.q[i] ** 2 for i in range(n))
    U_d = half * P.k_d * (P.z - sum(phi_d[i] * P.q[i] for i in range(n))) ** 2
    W = (Mc + Mp) * P.g * sum(phi_c[i] * P.q[i] for i in range(n)) + Mp * P.g * P.l_p * sp.cos(P.th) \
        + md * P.g * P.z
    U = U_b + U_d - W
    omega = [(i + 1) ** 2 * sp.pi**2 / P.l_b**2 * sp.sqrt(P.EI / P.m_b) for i in range(n)]
    if damping == "eq11":
        c = [2 * P.xi * P.m_b * w for w in omega]
    elif damping == "eq13":
        c = [2 * P.xi * P.m_b * P.l_b * w for w in omega]
    else:
        raise ValueError(f"damping = {damping!r} must be 'eq11' or 'eq13'")
    D = half * sum(c[i] * P.dq[i] ** 2 for i in range(n)) + half * P.c_d * (P.dz - wd_dot) ** 2
    return T_b + T_c + T_p + T_d, U, D


def paper_lagrange_rows(n_modes: int, damping: str = "eq11"):
    """Lagrange's equations (12) of the paper's energies: rows for q_j, theta, z_d (unscaled)."""
    P = paper_symbols(n_modes)
    T, U, D = paper_energies(n_modes, damping)
    return lagrange_rows(T, U, D, P, P.y, P.dy, P.ddy)


def paper_printed_rows(n_modes: int, xc_term: str = "printed", damping_coefficient: str = "printed",
                       mass_factor=None):
    """The paper's eqs. (13), (14), (15) exactly as printed (masses m_c, m_p times the share s).

    xc_term: "printed" keeps eq. (13)'s x_c' in front of sum phi_i'(x_c) q_i; "corrected" puts x_c''.
    damping_coefficient: "printed" = 2 xi_j m_b l_b omega_j (eq. 13); "corrected" = xi_j m_b l_b omega_j
    (= 2 xi omega_j times the modal mass m_b l_b / 2).
    Rows: N beam rows (N), the swing row (14) (m/s^2, as printed), the cabin row (15) (N).
    """
    P = paper_symbols(n_modes)
    n = n_modes
    Mt = P.s * (P.m_c + P.m_p)
    Mp = P.s * P.m_p
    md, kd, cd = P.m_d, P.k_d, P.c_d
    x = P.x
    phi = [mode_shape(i + 1, P.X, P) for i in range(n)]
    dphi = [sp.diff(mode_shape(i + 1, x, P), x).subs(x, P.X) for i in range(n)]
    ddphi = [sp.diff(mode_shape(i + 1, x, P), x, 2).subs(x, P.X) for i in range(n)]
    d = [mode_shape(i + 1, P.x_d, P) for i in range(n)]
    omega = [(i + 1) ** 2 * sp.pi**2 / P.l_b**2 * sp.sqrt(P.EI / P.m_b) for i in range(n)]
    S_phi_ddq = sum(phi[i] * P.ddq[i] for i in range(n))
    S_d_ddq = sum(d[i] * P.ddq[i] for i in range(n))
    S_dphi_dq = sum(dphi[i] * P.dq[i] for i in range(n))
    S_d_dq = sum(d[i] * P.dq[i] for i in range(n))
    S_dphi_q = sum(dphi[i] * P.q[i] for i in range(n))
    S_ddphi_q = sum(ddphi[i] * P.q[i] for i in range(n))
    S_d_q = sum(d[i] * P.q[i] for i in range(n))
    xc_coef = {"printed": P.V, "corrected": P.A}[xc_term]
    dcoef = {"printed": 2, "corrected": 1}[damping_coefficient]
    pend = P.ddth * sp.sin(P.th) + P.dth**2 * sp.cos(P.th)
    rows = []
    for j in range(n):
        e = (sp.Rational(1, 2) * P.m_b * P.l_b * P.ddq[j] + Mt * phi[j] * S_phi_ddq + md * d[j] * S_d_ddq
             + 2 * Mt * phi[j] * P.V * S_dphi_dq + dcoef * P.xi * P.m_b * P.l_b * omega[j] * P.dq[j]
             + cd * d[j] * S_d_dq + Mt * phi[j] * (xc_coef * S_dphi_q + P.V**2 * S_ddphi_q)
             + kd * d[j] * S_d_q + P.EI * sp.pi**4 * (j + 1) ** 4 / (2 * P.l_b**3) * P.q[j]
             - Mt * P.g * phi[j] - kd * P.z * d[j] - Mp * P.l_p * phi[j] * pend - md * d[j] * P.ddz
             - cd * d[j] * P.dz)
        rows.append(sp.expand(e))
    bracket = (P.V * S_dphi_dq + S_phi_ddq) + P.A * S_dphi_q + P.V * (P.V * S_ddphi_q + S_dphi_dq)
    rows.append(sp.expand(P.l_p * P.ddth - bracket * sp.sin(P.th) + P.g * sp.sin(P.th) + P.A * sp.cos(P.th)))
    rows.append(sp.expand(md * (P.ddz - S_d_ddq) + kd * P.z - kd * S_d_q - md * P.g + cd * P.dz - cd * S_d_dq))
    return rows


# ---------------------------------------------------------------------------------------------------------------
# explicit ODE form, for an independent (scipy) integration
def ode_function(rows, S, coords, rates, accels):
    """From rows linear in the accelerations, a numeric f(params_tuple, X, V, A, y, dy) -> ddy
    (M ddy = -E|ddy=0, solved densely)."""
    M = sp.Matrix([[sp.diff(row, a) for a in accels] for row in rows])
    rest = [row.xreplace({a: 0 for a in accels}) for row in rows]
    args = list(S.params) + [S.X, S.V, S.A] + list(coords) + list(rates)
    fM = sp.lambdify(args, M.tolist(), modules="math", cse=True)
    fr = sp.lambdify(args, rest, modules="math", cse=True)

    def accel(params_tuple, X, V, A, y, dy):
        args_ = list(params_tuple) + [X, V, A] + list(y) + list(dy)
        return np.linalg.solve(np.array(fM(*args_)), -np.array(fr(*args_)))

    return accel


def _main() -> int:
    n = 2
    S = make_symbols(n)
    names = [str(c) for c in S.y]
    for name, row in zip(names, residual_rows(n)):
        print(f"R[{name}] =", sp.collect(row, S.ddy), "\n")
    print("mass matrix (Hessian of T), row by row:")
    for k, row in enumerate(mass_matrix(n).tolist()):
        print(f"  M[{names[k]}] =", row)
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
