"""Symbolic derivation of the ladle-crane equations of motion from the Lagrangian (see ``docs/model.md``).

Everything is built from positions and energies; nothing is copied from ``crane_env/physics/equations.py``, so that the
tests in ``tests/test_derivation.py`` can compare the two.  Its companion ``paper_derivation.py`` writes down
the paper's own equations (2)-(15) as printed, and the Lagrange equations of the paper's own energies (3)-(9),
so the differences listed in ``docs/model.md`` are checked symbolically rather than by eye.

Conventions (same as the package): x along the beam, z down.  Generalised coordinates for N modes::

    y = [q_1 .. q_N, theta, r]

with w(x, t) = sum_i sin(i pi x / l_b) q_i(t), theta the swing angle (+ when the payload is ahead of the
trolley, +x) and r the stretch of the cabin spring (cabin absolute vertical displacement w(x_d) + r).  The
trolley position X(t) is prescribed, with velocity V and acceleration A.  ``s`` (load share) multiplies the
trolley and payload masses; the cabin hangs with its whole mass.

Hoisting and a force on the payload (``hoisting=True``): the pendulum length l(t) is prescribed too, as the
symbol L with rate Ld = l' and acceleration Ldd = l''; without hoisting the rope length is the constant parameter
l_p.  A horizontal force F [N] (+x) acts on the whole payload; the modelled girder carries the share s of the
payload and so of F, whose virtual work is s F d(x_payload).  The swing row then reads ... - f cos th with
f = F / m_p.  ``prescribed_rows`` gives the generalised forces of the two prescribed coordinates: the trolley
drive force Q_X and the hoist force Q_l (minus the rope tension), whose powers Q_X V and Q_l l' enter the energy
balance d/dt (T + V) = Q_X V + Q_l l' + s F x_payload' - 2 D along solutions.

Usage::

    python -m crane_env.studies.derivation   # prints the residual rows for N = 2 (--hoisting: with l(t) and F)
    from crane_env.studies.derivation import residual_rows, residual_function

Time derivatives are taken with an explicit chain rule (``total_derivative``): d/dt f = sum_k f_{y_k} y'_k +
f_{y'_k} y''_k + f_X V + f_V A + f_L Ld + f_Ld Ldd.  No sympy ``Function`` objects are needed, which keeps N = 3
fast.  (A and Ldd are held fixed: no expression that is differentiated contains them.)
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np
import sympy as sp

__all__ = [
    "PARAM_NAMES",
    "make_symbols",
    "rope_length",
    "hoist_values",
    "total_derivative",
    "crane_energies",
    "payload_position",
    "force_terms",
    "lagrange_rows",
    "mode_shape",
    "unscaled_rows",
    "residual_rows",
    "prescribed_rows",
    "energies",
    "mass_matrix",
    "residual_function",
    "mass_matrix_function",
    "energy_function",
    "prescribed_force_function",
    "param_values",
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
    # hoisting: pendulum length, rate, acceleration (prescribed); horizontal force on the whole payload [N] and
    # that force per payload mass f = F / m_p [m/s^2] (the form the scaled swing row takes)
    S.L = sp.Symbol("L", positive=True)
    S.Ld, S.Ldd = sp.symbols("Ld Ldd", real=True)
    S.F, S.f = sp.symbols("F f", real=True)
    S.x = sp.Symbol("x", real=True)  # position along the beam
    for name in PARAM_NAMES:
        setattr(S, name, sp.Symbol(name, positive=True))
    S.params = [getattr(S, name) for name in PARAM_NAMES]
    S.y = S.q + [S.th, S.r]
    S.dy = S.dq + [S.dth, S.dr]
    S.ddy = S.ddq + [S.ddth, S.ddr]
    return S


def total_derivative(expr, S, coords=None, rates=None, accels=None):
    """d/dt of ``expr`` along a motion: coordinates -> rates -> accelerations, X -> V -> A and L -> Ld -> Ldd
    (A and Ldd piecewise constant)."""
    coords = S.y if coords is None else coords
    rates = S.dy if rates is None else rates
    accels = S.ddy if accels is None else accels
    out = sp.diff(expr, S.X) * S.V + sp.diff(expr, S.V) * S.A + sp.diff(expr, S.L) * S.Ld + sp.diff(expr, S.Ld) * S.Ldd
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
def rope_length(S, hoisting: bool = False):
    """The pendulum length: the prescribed L(t) when hoisting, else the constant parameter l_p."""
    return S.L if hoisting else S.l_p


def payload_position(S, hoisting: bool = False):
    """(x_p, z_p) = (X + l sin th, w(X) + l cos th) [m], z down."""
    ell = rope_length(S, hoisting)
    return S.X + ell * sp.sin(S.th), deflection(S.X, S) + ell * sp.cos(S.th)


def crane_energies(n_modes: int, hoisting: bool = False):
    """Kinetic energy T, potential energy V and Rayleigh dissipation D of the crane (our formulation).

    Positions (z down): beam element (x, w(x)); trolley (X, w(X)); payload (X + l sin th, w(X) + l cos th);
    cabin (x_d, w(x_d) + r).  Trolley mass s m_c and payload mass s m_p act on the girder; the cabin m_d.
    Beam modal damping C_i = 2 xi omega_i M_i with M_i, K_i the modal mass and stiffness and
    omega_i = sqrt(K_i / M_i), so that a bare mode decays with damping ratio xi.  With ``hoisting`` l = L(t)
    (its rate Ld enters the payload's velocity through the chain rule), else l = l_p.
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
    xp, zp = payload_position(S, hoisting)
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


def lagrange_rows(T, V, D, S, coords=None, rates=None, accels=None, forces=None, free=None):
    """E_k = d/dt(dL/dy'_k) - dL/dy_k + dD/dy'_k - Q_k with L = T - V and Q_k the generalised forces of the
    applied forces not in V (``forces``, default none; unscaled: generalised forces).

    Rows for ``coords`` (default the free coordinates ``S.y``); ``free`` = (coordinates, rates, accelerations)
    that d/dt follows besides the prescribed X and L (default: ``coords``, ``rates``, ``accels``; rows of the
    prescribed coordinates themselves pass the free ones here)."""
    coords = S.y if coords is None else coords
    rates = S.dy if rates is None else rates
    accels = S.ddy if accels is None else accels
    forces = [0] * len(coords) if forces is None else forces
    free = (coords, rates, accels) if free is None else free
    L = T - V
    rows = []
    for c, v, Q in zip(coords, rates, forces):
        p = sp.diff(L, v)
        rows.append(sp.expand(total_derivative(p, S, *free) - sp.diff(L, c) + sp.diff(D, v) - Q))
    return rows


@functools.lru_cache(maxsize=None)
def energies(n_modes: int, nonlinear: bool = True, hoisting: bool = False):
    """T, V, D and the payload's horizontal position x_p that the rows of (nonlinear, hoisting) are derived from:
    ``crane_energies``, and for the linear variant the degree-2 Taylor polynomials of T, V and x_p in the small
    quantities (x_p's is X + l th: a constant force's potential -s F x_p truncated the same way)."""
    S = make_symbols(n_modes)
    T, V, D = crane_energies(n_modes, hoisting)
    xp, _ = payload_position(S, hoisting)
    if not nonlinear:
        T = _second_order_truncation(T, S)
        V = _second_order_truncation(V, S)
        xp = _second_order_truncation(xp, S)
    return T, V, D, xp


def force_terms(xp, S, coords):
    """Generalised forces of the horizontal force s F on the (girder's share of the) payload: the virtual work
    s F d(x_p) = sum_k s F (dx_p/dy_k) dy_k."""
    return [sp.expand(S.s * S.F * sp.diff(xp, c)) for c in coords]


@functools.lru_cache(maxsize=None)
def _unscaled_rows(n_modes: int, nonlinear: bool, hoisting: bool = False):
    S = make_symbols(n_modes)
    T, V, D, xp = energies(n_modes, nonlinear, hoisting)
    forces = force_terms(xp, S, S.y) if hoisting else None
    return tuple(lagrange_rows(T, V, D, S, forces=forces)), T


def unscaled_rows(n_modes: int, nonlinear: bool = True, hoisting: bool = False):
    """Lagrange's equations of the crane as they come (generalised forces, N), and the kinetic energy used.
    With ``hoisting`` the rope length is L(t) and the force F acts on the payload."""
    return _unscaled_rows(n_modes, nonlinear, hoisting)


@functools.lru_cache(maxsize=None)
def prescribed_rows(n_modes: int, nonlinear: bool = True):
    """(Q_X, Q_l): the Lagrange rows of the two prescribed coordinates, trolley position X and rope length l,
    with hoisting and the force F: the generalised forces the trolley drive and the hoist must supply so that
    X(t) and l(t) follow their prescriptions (Q_l is minus the rope tension [N]; the force's own share
    s F dx_p/dX, s F dx_p/dl is not included).  Their powers Q_X V and Q_l Ld are the drive's and the hoist's."""
    S = make_symbols(n_modes)
    T, V, D, xp = energies(n_modes, nonlinear, True)
    coords = [S.X, S.L]
    rows = lagrange_rows(T, V, D, S, coords=coords, rates=[S.V, S.Ld], accels=[S.A, S.Ldd],
                         forces=force_terms(xp, S, coords), free=(S.y, S.dy, S.ddy))
    return tuple(rows)


@functools.lru_cache(maxsize=None)
def residual_rows(n_modes: int, nonlinear: bool = True, hoisting: bool = False):
    """The residual rows in the scaling of ``crane_env.physics.equations.eom_residual``.

    Beam rows and the cabin row are Lagrange's equations as they come (newtons); the swing row is divided by
    s m_p l, so it reads l th'' + A cos th + (g - u) sin th (nonlinear) or l th'' + A + g th (linearised).  With
    ``hoisting`` l = L(t), the rows contain Ld, Ldd, and the swing row the force per payload mass f = F / m_p.
    Returns a tuple of sympy expressions, linear in the accelerations ``S.ddy``.
    """
    S = make_symbols(n_modes)
    rows, _ = _unscaled_rows(n_modes, nonlinear, hoisting)
    rows = list(rows)
    swing = sp.expand(rows[n_modes] / (S.s * S.m_p * rope_length(S, hoisting)))
    swing = sp.expand(swing.subs(sp.sin(S.th) ** 2, 1 - sp.cos(S.th) ** 2))  # l (sin^2 + cos^2) th'' -> l th''
    swing = sp.expand(swing.subs(S.F, S.m_p * S.f))  # F / m_p -> f
    if swing.has(S.m_p) or swing.has(S.s):
        raise AssertionError("the swing row did not factor as s m_p l (...)")
    if any(row.has(S.F) for row in rows[:n_modes] + rows[n_modes + 1:]):
        raise AssertionError("a horizontal force on the payload entered a beam or cabin row")
    rows[n_modes] = swing
    return tuple(rows)


@functools.lru_cache(maxsize=None)
def mass_matrix(n_modes: int, nonlinear: bool = True, hoisting: bool = False) -> sp.Matrix:
    """M = d^2 T / dy' dy' (the Hessian of the kinetic energy in the velocities), unscaled rows.

    It is also the coefficient of y'' in Lagrange's equations (checked in the tests)."""
    S = make_symbols(n_modes)
    _, T = _unscaled_rows(n_modes, nonlinear, hoisting)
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


HOIST_SYMBOL_NAMES = ("L", "Ld", "Ldd", "f")


def _hoist_symbols(S):
    return [getattr(S, name) for name in HOIST_SYMBOL_NAMES]


@functools.lru_cache(maxsize=None)
def _residual_callable(n_modes: int, nonlinear: bool, hoisting: bool = False):
    S = make_symbols(n_modes)
    return _lambdify_rows(residual_rows(n_modes, nonlinear, hoisting), S, _hoist_symbols(S) if hoisting else ())


def hoist_values(params, rope_length=None, rope_rate=0.0, rope_acceleration=0.0, payload_force=0.0) -> list:
    """[l, l', l'', f = F / m_p] for the lambdified hoisting functions (l defaults to ``params.rope_length``)."""
    ell = params.rope_length if rope_length is None else float(rope_length)
    if not ell > 0.0:
        raise ValueError(f"rope_length = {rope_length!r} must be > 0 m")
    force = float(payload_force)
    if params.payload_mass > 0.0:
        f = force / params.payload_mass
    elif force == 0.0:
        f = 0.0
    else:
        raise ValueError(f"payload_force = {payload_force!r} N needs payload_mass > 0 kg")
    return [ell, float(rope_rate), float(rope_acceleration), f]


def residual_function(n_modes: int, nonlinear: bool = True, hoisting: bool = False):
    """A numeric residual f(params, x_c, v_c, a_c, y, dy, ddy) -> ndarray, same rows and scaling as
    ``crane_env.physics.equations.eom_residual`` (but computed from the sympy derivation).

    With ``hoisting`` (the derivation with l(t) and the force F) it also takes the keywords ``rope_length``
    [m] (default ``params.rope_length``), ``rope_rate`` [m/s], ``rope_acceleration`` [m/s^2] and
    ``payload_force`` [N], as ``eom_residual`` does."""
    fn = _residual_callable(n_modes, nonlinear, hoisting)

    def residual(params, x_c, v_c, a_c, y, dy, ddy, **hoist):
        args = list(param_values(params)) + [x_c, v_c, a_c] + list(y) + list(dy) + list(ddy)
        if hoisting:
            args += hoist_values(params, **hoist)
        elif hoist:
            raise ValueError(f"{sorted(hoist)}: pass hoisting=True to residual_function for the hoisting rows")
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


@functools.lru_cache(maxsize=None)
def _energy_callable(n_modes: int, nonlinear: bool):
    S = make_symbols(n_modes)
    T, V, _, _ = energies(n_modes, nonlinear, True)
    args = list(S.params) + [S.X, S.V] + list(S.y) + list(S.dy) + [S.L, S.Ld]
    return sp.lambdify(args, [T, V], modules="math", cse=True)


def energy_function(n_modes: int, nonlinear: bool = True):
    """Numeric (T, V) [J] of the derivation with hoisting: f(params, x_c, v_c, y, dy, *, rope_length=None,
    rope_rate=0.0), the quantities ``crane_env.physics.equations.energy`` sums."""
    fn = _energy_callable(n_modes, nonlinear)

    def kinetic_and_potential(params, x_c, v_c, y, dy, *, rope_length=None, rope_rate=0.0):
        ell, ell_rate, _, _ = hoist_values(params, rope_length, rope_rate)
        args = list(param_values(params)) + [x_c, v_c] + list(y) + list(dy) + [ell, ell_rate]
        T, V = fn(*map(float, args))
        return float(T), float(V)

    return kinetic_and_potential


@functools.lru_cache(maxsize=None)
def _prescribed_callable(n_modes: int, nonlinear: bool):
    S = make_symbols(n_modes)
    args = list(S.params) + [S.X, S.V, S.A] + list(S.y) + list(S.dy) + list(S.ddy) + [S.L, S.Ld, S.Ldd, S.F]
    return sp.lambdify(args, list(prescribed_rows(n_modes, nonlinear)), modules="math", cse=True)


def prescribed_force_function(n_modes: int, nonlinear: bool = True):
    """Numeric (Q_X, Q_l) [N] (``prescribed_rows``): f(params, x_c, v_c, a_c, y, dy, ddy, *, rope_length=None,
    rope_rate=0.0, rope_acceleration=0.0, payload_force=0.0).  Q_l l' is the hoist's power [W]."""
    fn = _prescribed_callable(n_modes, nonlinear)

    def forces(params, x_c, v_c, a_c, y, dy, ddy, *, rope_length=None, rope_rate=0.0, rope_acceleration=0.0,
               payload_force=0.0):
        ell, ell_rate, ell_acc, _ = hoist_values(params, rope_length, rope_rate, rope_acceleration, payload_force)
        args = (list(param_values(params)) + [x_c, v_c, a_c] + list(y) + list(dy) + list(ddy)
                + [ell, ell_rate, ell_acc, float(payload_force)])
        return tuple(float(v) for v in fn(*map(float, args)))

    return forces


# ---------------------------------------------------------------------------------------------------------------
# explicit ODE form, for an independent (scipy) integration
def ode_function(rows, S, coords, rates, accels, extra=()):
    """From rows linear in the accelerations, a numeric f(params_tuple, X, V, A, y, dy, *extra_values) -> ddy
    (M ddy = -E|ddy=0, solved densely).  ``extra``: further symbols the rows contain (e.g. L, Ld, Ldd, f for
    the hoisting rows: pass ``[S.L, S.Ld, S.Ldd, S.f]`` and then ``hoist_values(params, ...)`` as the values)."""
    M = sp.Matrix([[sp.diff(row, a) for a in accels] for row in rows])
    rest = [row.xreplace({a: 0 for a in accels}) for row in rows]
    args = list(S.params) + [S.X, S.V, S.A] + list(coords) + list(rates) + list(extra)
    fM = sp.lambdify(args, M.tolist(), modules="math", cse=True)
    fr = sp.lambdify(args, rest, modules="math", cse=True)

    def accel(params_tuple, X, V, A, y, dy, *extra_values):
        if len(extra_values) != len(extra):
            raise ValueError(f"expected {len(extra)} extra values ({[str(e) for e in extra]}), got {len(extra_values)}")
        args_ = list(params_tuple) + [X, V, A] + list(y) + list(dy) + list(extra_values)
        return np.linalg.solve(np.array(fM(*args_)), -np.array(fr(*args_)))

    return accel


def _main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m crane_env.studies.derivation", description=__doc__.split("\n")[0])
    parser.add_argument("--hoisting", action="store_true",
                        help="rope length L(t) with rate Ld, acceleration Ldd, and a force F on the payload")
    args = parser.parse_args(argv)
    n = 2
    S = make_symbols(n)
    names = [str(c) for c in S.y]
    for name, row in zip(names, residual_rows(n, hoisting=args.hoisting)):
        print(f"R[{name}] =", sp.collect(row, S.ddy), "\n")
    print("mass matrix (Hessian of T), row by row:")
    for k, row in enumerate(mass_matrix(n, hoisting=args.hoisting).tolist()):
        print(f"  M[{names[k]}] =", row)
    if args.hoisting:
        QX, Ql = prescribed_rows(n)
        Ql = sp.expand(Ql.subs(sp.sin(S.th) ** 2, 1 - sp.cos(S.th) ** 2))
        print("\nhoist force Q_l (minus the rope tension) =", sp.collect(sp.factor_terms(Ql), S.m_p))
        print("\ntrolley drive force Q_X =", sp.collect(sp.factor_terms(QX), S.m_p))
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
