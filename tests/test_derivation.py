"""The equations of motion in crane_env.physics.equations against an independent sympy derivation from the Lagrangian
(crane_env/studies/derivation.py, written up in docs/model.md), and the paper's equations (13)-(15) against both.

Symbolic work is cached at module scope (lru_cache in derive_eom), N <= 3.
"""

import math

import numpy as np
import pytest
import sympy as sp

from crane_env import CraneParams
from crane_env.physics import equations as model

from crane_env.studies import derivation as de
from crane_env.studies import paper_derivation as pd
from crane_env.studies import paper_numbers as pn


def random_params(rng, n_modes, nonlinear=True):
    """Table 1 perturbed: every parameter that enters the equations is drawn, so no term can hide behind a
    particular value (e.g. load_share = 0.5 or x_d = 5 m)."""
    return CraneParams(
        trolley_mass=rng.uniform(5e3, 4e4), payload_mass=rng.uniform(5e3, 4e4), cabin_mass=rng.uniform(500, 4000),
        beam_length=rng.uniform(15, 35), beam_density=rng.uniform(7000, 8000), beam_area=rng.uniform(0.05, 0.2),
        beam_inertia=rng.uniform(0.005, 0.05), youngs_modulus=rng.uniform(1.9e11, 2.1e11),
        rope_length=rng.uniform(2, 12), damping_ratio=rng.uniform(0.001, 0.05), gravity=rng.uniform(9.7, 9.9),
        cabin_stiffness=10 ** rng.uniform(7, 10), cabin_damping=10 ** rng.uniform(4, 6),
        cabin_position=rng.uniform(1, 10), n_modes=n_modes, load_share=rng.uniform(0.3, 1.0), nonlinear=nonlinear,
    )


def random_state(rng, p):
    """A state away from every special point: beam deflected and moving, swing of up to 0.6 rad, cabin
    spring stretched; trolley anywhere on the beam, moving and accelerating."""
    n = p.n_modes
    y = np.r_[rng.normal(0, 0.02, n), rng.uniform(-0.6, 0.6), rng.normal(2e-4, 1e-4)]
    dy = np.r_[rng.normal(0, 0.1, n), rng.uniform(-0.5, 0.5), rng.normal(0, 1e-3)]
    ddy = np.r_[rng.normal(0, 2.0, n), rng.uniform(-1, 1), rng.normal(0, 1.0)]
    xc = rng.uniform(0.05, 0.95) * p.beam_length
    vc = rng.choice([-1, 1]) * rng.uniform(0.3, 1.5)
    ac = rng.choice([-1, 1]) * rng.uniform(0.1, 0.5)
    return xc, vc, ac, y, dy, ddy


def assert_rows_close(sym, num, n, rtol=1e-9):
    """Beam and cabin rows (N) relative to the largest force row; the swing row (m/s^2) relative to g."""
    force_scale = max(np.abs(num[:n]).max(), abs(num[n + 1]), 1.0)
    swing_scale = max(abs(num[n]), 9.81)
    np.testing.assert_allclose(sym[:n], num[:n], rtol=0, atol=rtol * force_scale)
    np.testing.assert_allclose(sym[n], num[n], rtol=0, atol=rtol * swing_scale)
    np.testing.assert_allclose(sym[n + 1], num[n + 1], rtol=0, atol=rtol * force_scale)


# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n_modes", [1, 2, 3])
def test_model_residual_equals_lagrange_derivation(n_modes):
    f = de.residual_function(n_modes, nonlinear=True)
    for seed in range(4):
        rng = np.random.default_rng(100 * n_modes + seed)
        p = random_params(rng, n_modes)
        xc, vc, ac, y, dy, ddy = random_state(rng, p)
        sym = f(p, xc, vc, ac, y, dy, ddy)
        num = model.eom_residual(p, xc, vc, ac, y, dy, ddy)
        assert np.all(np.abs(num) > 0)
        assert_rows_close(sym, num, n_modes)


@pytest.mark.parametrize("n_modes", [1, 3])
def test_table1_defaults_agree_too(n_modes):
    """The paper's own parameters (load share 0.5), where gravity dominates the rows."""
    p = CraneParams(n_modes=n_modes)
    f = de.residual_function(n_modes)
    rng = np.random.default_rng(7)
    xc, vc, ac, y, dy, ddy = random_state(rng, p)
    assert_rows_close(f(p, xc, vc, ac, y, dy, ddy), model.eom_residual(p, xc, vc, ac, y, dy, ddy), n_modes)


def test_no_payload_and_no_cabin_remove_those_bodies():
    """m_p = 0: no payload load on the beam (the swing row stays a kinematic pendulum); m_d = 0: no cabin
    force on the beam.  The beam and swing rows still follow the Lagrangian."""
    n = 2
    f = de.residual_function(n)
    rng = np.random.default_rng(3)
    p = random_params(rng, n).replace(payload_mass=0.0, cabin_mass=0.0)
    xc, vc, ac, y, dy, ddy = random_state(rng, p)
    sym = f(p, xc, vc, ac, y, dy, ddy)
    num = model.eom_residual(p, xc, vc, ac, y, dy, ddy)
    np.testing.assert_allclose(sym[:n + 1], num[:n + 1], rtol=1e-9, atol=1e-9 * np.abs(num[:n]).max())
    assert num[n + 1] == ddy[n + 1]  # the documented placeholder row r'' = 0


# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n_modes", [1, 2, 3])
def test_mass_matrix_is_symmetric_positive_definite_and_is_the_y2_coefficient(n_modes):
    S = de.make_symbols(n_modes)
    M = de.mass_matrix(n_modes)
    assert sp.expand(M - M.T) == sp.zeros(n_modes + 2, n_modes + 2)
    rows, _ = de.unscaled_rows(n_modes, True)
    for k, row in enumerate(rows):
        for j, a in enumerate(S.ddy):
            assert sp.expand(sp.diff(row, a) - M[k, j]) == 0
        # Lagrange's rows are linear in the accelerations
        assert all(sp.diff(row, a, 2) == 0 for a in S.ddy)
    fm = de.mass_matrix_function(n_modes)
    for seed in range(3):
        rng = np.random.default_rng(seed)
        p = random_params(rng, n_modes)
        xc, vc, ac, y, dy, ddy = random_state(rng, p)
        Mn = fm(p, xc, y)
        np.testing.assert_allclose(Mn, Mn.T, rtol=0, atol=1e-9 * np.abs(Mn).max())
        assert np.linalg.eigvalsh(Mn).min() > 0
        np.linalg.cholesky(Mn)


@pytest.mark.parametrize("n_modes", [1, 3])
def test_structured_solve_equals_dense_solve_of_the_derived_system(n_modes):
    """model.initial_acceleration (the O(N) elimination) against a dense solve of the sympy rows."""
    S = de.make_symbols(n_modes)
    acc = de.ode_function(de.residual_rows(n_modes), S, S.y, S.dy, S.ddy)
    rng = np.random.default_rng(11)
    p = random_params(rng, n_modes)
    xc, vc, ac, y, dy, _ = random_state(rng, p)
    ddy_dense = acc(de.param_values(p), xc, vc, ac, y, dy)
    ddy = np.zeros(n_modes + 2)
    model.initial_acceleration(p.packed(), xc, vc, ac, p.rope_length, 0.0, 0.0, 0.0, y.copy(), dy.copy(), ddy, np.zeros(model.work_size(n_modes)))
    np.testing.assert_allclose(ddy, ddy_dense, rtol=1e-8, atol=1e-10 * np.abs(ddy_dense).max())


# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n_modes", [1, 2, 3])
def test_linear_variant_is_lagrange_of_the_second_order_lagrangian(n_modes):
    """nonlinear=False = Lagrange's equations of the degree-2 Taylor polynomial of T and V in the small
    quantities (q, q', theta, theta', r, r') about the undeflected, hanging state."""
    f = de.residual_function(n_modes, nonlinear=False)
    for seed in range(3):
        rng = np.random.default_rng(500 + seed)
        p = random_params(rng, n_modes, nonlinear=False)
        xc, vc, ac, y, dy, ddy = random_state(rng, p)
        assert_rows_close(f(p, xc, vc, ac, y, dy, ddy), model.eom_residual(p, xc, vc, ac, y, dy, ddy), n_modes)


def test_linear_variant_matches_the_documented_equations():
    """docs/model.md, 'The nonlinear=False variant', written out in numpy."""
    n = 3
    rng = np.random.default_rng(21)
    p = random_params(rng, n, nonlinear=False)
    xc, vc, ac, y, dy, ddy = random_state(rng, p)
    k = p.mode_numbers * math.pi / p.beam_length
    phi, dphi, ddphi = np.sin(k * xc), k * np.cos(k * xc), -k * k * np.sin(k * xc)
    d = np.sin(k * p.cabin_position)
    q, qd, qdd = y[:n], dy[:n], ddy[:n]
    th, thdd = y[n], ddy[n]
    r, rd, rdd = y[n + 1], dy[n + 1], ddy[n + 1]
    mt = p.girder_trolley_mass + p.girder_payload_mass
    u = phi @ qdd + 2 * vc * dphi @ qd + (ac * dphi + vc**2 * ddphi) @ q
    cab = p.cabin_mass * (d @ qdd + rdd - p.gravity)
    expect = np.r_[
        p.modal_mass * qdd + p.modal_damping * qd + p.modal_stiffness * q + phi * mt * (u - p.gravity) + d * cab,
        p.rope_length * thdd + ac + p.gravity * th,
        cab + p.cabin_damping * rd + p.cabin_stiffness * r,
    ]
    assert_rows_close(expect, model.eom_residual(p, xc, vc, ac, y, dy, ddy), n)
    # and the nonlinear model differs from it at this state (so the check above can fail)
    nl = model.eom_residual(p.replace(nonlinear=True), xc, vc, ac, y, dy, ddy)
    assert abs(nl[n] - expect[n]) > 1e-3


# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", [1, 2, 3])
def test_bare_beam_mode_decays_with_the_stated_damping_ratio(mode):
    """No trolley, payload or cabin mass: mode i released from rest decays with ratio xi (log decrement of the
    Newmark run), not the 2 xi of the paper's eqs. (11)/(13)/(A.1)."""
    for xi in (0.001, 0.02):
        b = pn.bare_mode_decay(mode, xi, n_modes=3)
        assert b["peaks"] >= 30
        assert abs(b["zeta"] / xi - 1) < 1e-3
        assert abs(b["model_ratio"] / xi - 1) < 1e-12
        assert b["other_modes_max"] == 0.0  # bare sine modes do not couple
    paper = pn.paper_damping_ratio(CraneParams(damping_ratio=0.004), mode)
    assert paper["eq13_ratio"] == pytest.approx(0.008, rel=1e-12)
    assert paper["appendix_ratio"] == pytest.approx(0.008, rel=1e-12)


# ---------------------------------------------------------------------------------------------------------------
# the paper's equations
N_PAPER = 2


def _zero(expr):
    th = de.make_symbols(N_PAPER).th
    return sp.expand(sp.expand(expr).subs(sp.sin(th) ** 2, 1 - sp.cos(th) ** 2)) == 0


def test_paper_eq14_is_our_swing_row():
    P = pd.paper_symbols(N_PAPER)
    printed = pd.paper_printed_rows(N_PAPER)
    assert _zero(printed[N_PAPER] - de.residual_rows(N_PAPER)[N_PAPER])
    lagr = pd.paper_lagrange_rows(N_PAPER)
    assert _zero(printed[N_PAPER] - lagr[N_PAPER] / (P.s * P.m_p * P.l_p))


def test_paper_eq15_is_lagrange_of_its_own_energies():
    assert _zero(pd.paper_printed_rows(N_PAPER)[N_PAPER + 1] - pd.paper_lagrange_rows(N_PAPER)[N_PAPER + 1])


def test_paper_eq13_differs_from_its_lagrangian_only_by_xc_dot_and_the_damping():
    """(13) as printed = Lagrange of (3), (8), (9) + M_t phi_j (x_c' - x_c'') sum phi_i' q_i, with (13)'s own
    damping coefficient 2 xi m_b l_b omega_j (eq. 11's 2 xi m_b omega_j differs from it by the factor l_b)."""
    P = pd.paper_symbols(N_PAPER)
    printed = pd.paper_printed_rows(N_PAPER)
    corrected = pd.paper_printed_rows(N_PAPER, xc_term="corrected")
    lagr13 = pd.paper_lagrange_rows(N_PAPER, damping="eq13")
    lagr11 = pd.paper_lagrange_rows(N_PAPER, damping="eq11")
    x = P.x
    for j in range(N_PAPER):
        phi_j = de.mode_shape(j + 1, P.X, P)
        dphi_q = sum(sp.diff(de.mode_shape(i + 1, x, P), x).subs(x, P.X) * P.q[i] for i in range(N_PAPER))
        extra = P.s * (P.m_c + P.m_p) * phi_j * (P.V - P.A) * dphi_q
        assert _zero(printed[j] - lagr13[j] - extra)
        assert _zero(corrected[j] - lagr13[j])
        omega_j = (j + 1) ** 2 * sp.pi**2 / P.l_b**2 * sp.sqrt(P.EI / P.m_b)
        assert _zero(corrected[j] - lagr11[j] - 2 * P.xi * P.m_b * omega_j * (P.l_b - 1) * P.dq[j])


def test_paper_cabin_feeds_back_only_its_static_weight():
    """(13)_j + phi_j(x_d) (15) leaves, of all cabin terms, only -m_d g phi_j(x_d); and (15) in e = z_d - w(x_d)
    is a fixed-base oscillator m_d e'' + c_d e' + k_d e = m_d g."""
    P = pd.paper_symbols(N_PAPER)
    rows = pd.paper_printed_rows(N_PAPER, xc_term="corrected")
    no_cabin = {P.m_d: 0, P.k_d: 0, P.c_d: 0}
    for j in range(N_PAPER):
        dj = de.mode_shape(j + 1, P.x_d, P)
        assert _zero(rows[j] + dj * rows[N_PAPER + 1] - rows[j].subs(no_cabin) + P.m_d * P.g * dj)
    e, de_, dde = sp.symbols("e de dde")
    d = [de.mode_shape(i + 1, P.x_d, P) for i in range(N_PAPER)]
    sub = {P.z: e + sum(d[i] * P.q[i] for i in range(N_PAPER)),
           P.dz: de_ + sum(d[i] * P.dq[i] for i in range(N_PAPER)),
           P.ddz: dde + sum(d[i] * P.ddq[i] for i in range(N_PAPER))}
    assert _zero(rows[N_PAPER + 1].xreplace(sub) - (P.m_d * dde + P.c_d * de_ + P.k_d * e - P.m_d * P.g))


def test_paper_eq13_corrected_and_without_cabin_is_our_beam_row():
    """With x_c'' restored, the damping halved and the cabin removed, (13) is exactly our beam row."""
    P = pd.paper_symbols(N_PAPER)
    S = de.make_symbols(N_PAPER)
    rows = pd.paper_printed_rows(N_PAPER, xc_term="corrected", damping_coefficient="corrected")
    ours = de.residual_rows(N_PAPER)
    for j in range(N_PAPER):
        assert _zero(ours[j].subs({S.m_d: 0}) - rows[j].subs({P.m_d: 0, P.k_d: 0, P.c_d: 0}))
        # ... and with the cabin the two differ (the paper's cabin inertia and spring terms are not ours)
        assert not _zero(ours[j] - rows[j])


def test_paper_damping_coefficient_is_twice_the_ratio():
    """The coefficient of q_j' in (13) over 2 omega_j times the modal mass m_b l_b / 2 is 2 xi."""
    P = pd.paper_symbols(N_PAPER)
    rows = pd.paper_printed_rows(N_PAPER)
    for j in range(N_PAPER):
        c = sp.diff(rows[j], P.dq[j]).subs({P.m_c: 0, P.m_p: 0, P.c_d: 0})
        omega_j = (j + 1) ** 2 * sp.pi**2 / P.l_b**2 * sp.sqrt(P.EI / P.m_b)
        assert sp.simplify(c / (2 * omega_j * P.m_b * P.l_b / 2) - 2 * P.xi) == 0


# ---------------------------------------------------------------------------------------------------------------
# hoisting (pendulum length l(t) prescribed, with l' and l'') and a horizontal force F on the payload
def random_hoist(rng, p):
    """A pendulum length, its rate and acceleration (hoisting or lowering, either sign) and a horizontal force
    of up to 0.3 times the payload's weight, either sign."""
    return dict(rope_length=rng.uniform(1.5, 12.0), rope_rate=rng.choice([-1, 1]) * rng.uniform(0.1, 1.0),
                rope_acceleration=rng.choice([-1, 1]) * rng.uniform(0.05, 0.5),
                payload_force=rng.choice([-1, 1]) * rng.uniform(0.02, 0.3) * p.payload_mass * p.gravity)


@pytest.mark.parametrize("nonlinear", [True, False])
@pytest.mark.parametrize("n_modes", [1, 2, 3])
def test_model_residual_with_hoisting_and_force_equals_lagrange_derivation(n_modes, nonlinear):
    """eom_residual with l, l', l'', F against the Lagrange rows with l = L(t) and the virtual work of F; the
    linear variant against Lagrange's equations of its own degree-2 Lagrangian (the same derivation path as
    test_linear_variant_is_lagrange_of_the_second_order_lagrangian)."""
    f = de.residual_function(n_modes, nonlinear=nonlinear, hoisting=True)
    for seed in range(3):
        rng = np.random.default_rng(900 + 10 * n_modes + seed + (0 if nonlinear else 5))
        p = random_params(rng, n_modes, nonlinear=nonlinear)
        xc, vc, ac, y, dy, ddy = random_state(rng, p)
        hoist = random_hoist(rng, p)
        sym = f(p, xc, vc, ac, y, dy, ddy, **hoist)
        num = model.eom_residual(p, xc, vc, ac, y, dy, ddy, **hoist)
        assert_rows_close(sym, num, n_modes)
        # the hoisting terms are not negligible at these states, so the comparison above can fail: the residual
        # at the fixed length params.rope_length, without rate, acceleration or force, is far from it
        still = model.eom_residual(p, xc, vc, ac, y, dy, ddy)
        force_scale = np.abs(num[:n_modes]).max()
        assert np.abs(still[:n_modes] - num[:n_modes]).max() > 1e-6 * force_scale
        assert abs(still[n_modes] - num[n_modes]) > 1e-3


@pytest.mark.parametrize("nonlinear", [True, False])
def test_hoisting_rows_at_constant_length_and_no_force_are_the_fixed_length_rows(nonlinear):
    """L = l_p, l' = l'' = f = 0 in the hoisting derivation gives the fixed-length derivation term for term."""
    n = 2
    S = de.make_symbols(n)
    fixed = {S.L: S.l_p, S.Ld: 0, S.Ldd: 0, S.f: 0}
    for a, b in zip(de.residual_rows(n, nonlinear, hoisting=True), de.residual_rows(n, nonlinear)):
        assert sp.expand(a.xreplace(fixed) - b) == 0
    # ... and the hoisting rows do contain l' and l'' in the beam and swing rows, f only in the swing row
    rows = de.residual_rows(n, nonlinear, hoisting=True)
    assert all(rows[j].has(S.Ldd) for j in range(n)) and rows[n].has(S.Ld) and rows[n].has(S.f)
    assert not any(row.has(S.f) or row.has(S.F) for row in rows[:n] + rows[n + 1:])


@pytest.mark.parametrize("nonlinear", [True, False])
def test_hoisting_rows_match_the_documented_equations(nonlinear):
    """docs/model.md section 10 (hoisting and a force on the payload), its R_q and R_th written out in numpy."""
    n = 3
    rng = np.random.default_rng(31 if nonlinear else 32)
    p = random_params(rng, n, nonlinear=nonlinear)
    xc, vc, ac, y, dy, ddy = random_state(rng, p)
    hoist = random_hoist(rng, p)
    ell, ell1, ell2 = hoist["rope_length"], hoist["rope_rate"], hoist["rope_acceleration"]
    f_p = hoist["payload_force"] / p.payload_mass
    k = p.mode_numbers * math.pi / p.beam_length
    phi, dphi, ddphi = np.sin(k * xc), k * np.cos(k * xc), -k * k * np.sin(k * xc)
    d = np.sin(k * p.cabin_position)
    q, qd, qdd = y[:n], dy[:n], ddy[:n]
    th, thd, thdd = y[n], dy[n], ddy[n]
    r, rd, rdd = y[n + 1], dy[n + 1], ddy[n + 1]
    mt, mp = p.girder_trolley_mass + p.girder_payload_mass, p.girder_payload_mass
    u = phi @ qdd + 2 * vc * dphi @ qd + (ac * dphi + vc**2 * ddphi) @ q
    cab = p.cabin_mass * (d @ qdd + rdd - p.gravity)
    if nonlinear:
        load = (mt * (u - p.gravity) - mp * ell * (math.sin(th) * thdd + math.cos(th) * thd**2)
                + mp * (ell2 * math.cos(th) - 2 * ell1 * thd * math.sin(th)))
        swing = (ell * thdd + 2 * ell1 * thd + ac * math.cos(th) + (p.gravity - u) * math.sin(th)
                 - f_p * math.cos(th))
    else:
        load = mt * (u - p.gravity) + mp * ell2
        swing = ell * thdd + 2 * ell1 * thd + ac + p.gravity * th - f_p
    expect = np.r_[p.modal_mass * qdd + p.modal_damping * qd + p.modal_stiffness * q + phi * load + d * cab, swing,
                   cab + p.cabin_damping * rd + p.cabin_stiffness * r]
    assert_rows_close(expect, de.residual_function(n, nonlinear, hoisting=True)(p, xc, vc, ac, y, dy, ddy, **hoist), n)


@pytest.mark.parametrize("nonlinear", [True, False])
@pytest.mark.parametrize("n_modes", [1, 3])
def test_structured_solve_with_hoisting_equals_dense_solve_of_the_derived_system(n_modes, nonlinear):
    """model.initial_acceleration (O(N) elimination) with l, l', l'', f against a dense solve of the sympy hoisting
    rows; and one Newton correction of the Newmark step (J = dR/dy'' + c_v dR/dy' + c_x dR/dy along the path)
    against a dense solve with the Jacobian differentiated from the sympy rows."""
    S = de.make_symbols(n_modes)
    rows = de.residual_rows(n_modes, nonlinear, hoisting=True)
    extra = [S.L, S.Ld, S.Ldd, S.f]
    acc = de.ode_function(rows, S, S.y, S.dy, S.ddy, extra=extra)
    cv, cx = sp.symbols("c_v c_x", real=True)
    J = sp.Matrix([[sp.diff(row, S.ddy[j]) + cv * sp.diff(row, S.dy[j]) + cx * sp.diff(row, S.y[j])
                    for j in range(n_modes + 2)] for row in rows])
    args = list(S.params) + [S.X, S.V, S.A] + S.y + S.dy + S.ddy + extra + [cv, cx]
    fJ = sp.lambdify(args, J.tolist(), modules="math", cse=True)
    fR = de.residual_function(n_modes, nonlinear, hoisting=True)
    rng = np.random.default_rng(41 + n_modes + (0 if nonlinear else 7))
    p = random_params(rng, n_modes, nonlinear=nonlinear)
    xc, vc, ac, y, dy, ddy = random_state(rng, p)
    hoist = random_hoist(rng, p)
    hv = de.hoist_values(p, **hoist)
    ddy_dense = acc(de.param_values(p), xc, vc, ac, y, dy, *hv)
    work = np.zeros(model.work_size(n_modes))
    ddy0 = np.zeros(n_modes + 2)
    model.initial_acceleration(p.packed(), xc, vc, ac, *hv, y.copy(), dy.copy(), ddy0, work)
    np.testing.assert_allclose(ddy0, ddy_dense, rtol=1e-8, atol=1e-10 * np.abs(ddy_dense).max())
    # the hoisting inputs matter for the accelerations
    assert np.abs(acc(de.param_values(p), xc, vc, ac, y, dy, p.rope_length, 0.0, 0.0, 0.0) - ddy_dense).max() > 1e-3
    # Newmark's effective matrix, dt = 10 ms, beta = 1/4, gamma = 1/2
    c_v, c_x = 0.5 * 0.01, 0.25 * 0.01**2
    Jn = np.array(fJ(*map(float, list(de.param_values(p)) + [xc, vc, ac] + list(y) + list(dy) + list(ddy) + hv
                         + [c_v, c_x])))
    R = fR(p, xc, vc, ac, y, dy, ddy, **hoist)
    delta_dense = np.linalg.solve(Jn, -R)
    res, delta = np.zeros(n_modes + 2), np.zeros(n_modes + 2)
    model._residual_and_solve(p.packed(), n_modes, xc, vc, ac, *hv, y.copy(), dy.copy(), ddy.copy(), c_v, c_x,
                              np.zeros(model.work_size(n_modes)), res, delta)
    assert_rows_close(R, res, n_modes)
    np.testing.assert_allclose(delta, delta_dense, rtol=1e-8, atol=1e-9 * np.abs(delta_dense).max())


@pytest.mark.parametrize("n_modes", [1, 2, 3])
def test_energy_with_rope_rate_equals_the_derived_kinetic_plus_potential_energy(n_modes):
    """model.energy(rope_length=l, rope_rate=l') against T + V of the derivation with l = L(t) (the payload's
    velocity then has the l' sin th, l' cos th terms)."""
    fe = de.energy_function(n_modes)
    for seed in range(3):
        rng = np.random.default_rng(700 + 10 * n_modes + seed)
        p = random_params(rng, n_modes)
        xc, vc, _, y, dy, _ = random_state(rng, p)
        hoist = random_hoist(rng, p)
        ell, ell1 = hoist["rope_length"], hoist["rope_rate"]
        T, V = fe(p, xc, vc, y, dy, rope_length=ell, rope_rate=ell1)
        num = model.energy(p, xc, vc, y, dy, rope_length=ell, rope_rate=ell1)
        assert num == pytest.approx(T + V, rel=1e-10, abs=1e-10 * (abs(T) + abs(V)))
        # the rope rate's kinetic energy is there: without it the energy differs by far more than the tolerance
        T0, V0 = fe(p, xc, vc, y, dy, rope_length=ell)
        assert V0 == V and abs(T - T0) > 1e-3 * abs(T)


def _rope_tension_form(S, nonlinear):
    """Q_l = -(rope tension) from Newton's law along the rope (unit vector (sin th, cos th), z down): the rope
    tension is M_p g cos th + s F sin th - M_p a_p.e_l with a_p.e_l = l'' - l th'^2 + a_c sin th + u cos th.
    For the linear variant the same with sin th -> th, cos th -> 1 - th^2/2 (degree 2: the hanging-state
    truncation that variant's Lagrangian makes)."""
    n = S.n
    x = S.x
    phi = [de.mode_shape(i + 1, S.X, S) for i in range(n)]
    dphi = [sp.diff(de.mode_shape(i + 1, x, S), x).subs(x, S.X) for i in range(n)]
    ddphi = [sp.diff(de.mode_shape(i + 1, x, S), x, 2).subs(x, S.X) for i in range(n)]
    u = sum(phi[i] * S.ddq[i] + 2 * S.V * dphi[i] * S.dq[i] + (S.A * dphi[i] + S.V**2 * ddphi[i]) * S.q[i]
            for i in range(n))
    sin_th, cos_th = (sp.sin(S.th), sp.cos(S.th)) if nonlinear else (S.th, 1 - S.th**2 / 2)
    Mp = S.s * S.m_p
    tension = Mp * S.g * cos_th + S.s * S.F * sin_th - Mp * (S.Ldd - S.L * S.dth**2 + S.A * sin_th + u * cos_th)
    return -tension


@pytest.mark.parametrize("nonlinear", [True, False])
def test_hoist_force_is_minus_the_rope_tension(nonlinear):
    """The Lagrange row of the rope length (the hoist's generalised force Q_l) equals minus the rope tension of
    Newton's law along the rope; for the linear variant up to terms of degree 3 in the small quantities, which
    its degree-2 Lagrangian drops (the products of u's q-terms with th^2)."""
    n = 2
    S = de.make_symbols(n)
    _, Ql = de.prescribed_rows(n, nonlinear)
    diff = sp.expand(Ql - _rope_tension_form(S, nonlinear))
    diff = sp.expand(diff.subs(sp.sin(S.th) ** 2, 1 - sp.cos(S.th) ** 2))
    if not nonlinear:
        eps = sp.Symbol("epsilon")
        diff = sp.expand(diff.xreplace({c: eps * c for c in S.y + S.dy + S.ddy}))
        diff = sum(diff.coeff(eps, k) for k in range(3))  # the terms of degree <= 2 in the small quantities
    assert sp.expand(diff) == 0
    # parked trolley (V = A = 0), no force: Q_l = M_p (l'' - l th'^2 + u cos th - g cos th)
    if nonlinear:
        parked = {S.V: 0, S.A: 0, S.F: 0}
        u = sum(de.mode_shape(i + 1, S.X, S) * S.ddq[i] for i in range(n))
        expect = S.s * S.m_p * (S.Ldd - S.L * S.dth**2 + u * sp.cos(S.th) - S.g * sp.cos(S.th))
        assert sp.expand(sp.expand(Ql.xreplace(parked) - expect).subs(sp.sin(S.th) ** 2, 1 - sp.cos(S.th) ** 2)) == 0


@pytest.mark.parametrize("nonlinear", [True, False])
@pytest.mark.parametrize("n_modes", [1, 2])
def test_energy_balance_with_the_work_of_hoist_trolley_drive_and_force(n_modes, nonlinear):
    """d/dt (T + V) = Q_l l' + Q_X v_c + s F x_p' - 2 D + sum_k y_k' R_k identically, R_k the (unscaled) rows of
    the free coordinates: along solutions (R = 0) the energy changes by the hoist's power Q_l l', the trolley
    drive's Q_X v_c and the force's s F x_p' (the girder's share s of F), less the dissipation 2 D.  For the
    linear variant with its own T, V and x_p = x_c + l th."""
    S = de.make_symbols(n_modes)
    T, V, D, xp = de.energies(n_modes, nonlinear, True)
    rows, _ = de.unscaled_rows(n_modes, nonlinear, hoisting=True)
    QX, Ql = de.prescribed_rows(n_modes, nonlinear)
    power = Ql * S.Ld + QX * S.V + S.s * S.F * de.total_derivative(xp, S) - 2 * D
    balance = de.total_derivative(T + V, S) - power - sum(v * row for v, row in zip(S.dy, rows))
    assert sp.expand(sp.expand(balance).subs(sp.sin(S.th) ** 2, 1 - sp.cos(S.th) ** 2)) == 0
    # the identity needs every power: without the hoist's it fails
    assert sp.expand(sp.expand(balance + Ql * S.Ld).subs(sp.sin(S.th) ** 2, 1 - sp.cos(S.th) ** 2)) != 0
