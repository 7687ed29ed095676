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
    P = de.paper_symbols(N_PAPER)
    printed = de.paper_printed_rows(N_PAPER)
    assert _zero(printed[N_PAPER] - de.residual_rows(N_PAPER)[N_PAPER])
    lagr = de.paper_lagrange_rows(N_PAPER)
    assert _zero(printed[N_PAPER] - lagr[N_PAPER] / (P.s * P.m_p * P.l_p))


def test_paper_eq15_is_lagrange_of_its_own_energies():
    assert _zero(de.paper_printed_rows(N_PAPER)[N_PAPER + 1] - de.paper_lagrange_rows(N_PAPER)[N_PAPER + 1])


def test_paper_eq13_differs_from_its_lagrangian_only_by_xc_dot_and_the_damping():
    """(13) as printed = Lagrange of (3), (8), (9) + M_t phi_j (x_c' - x_c'') sum phi_i' q_i, with (13)'s own
    damping coefficient 2 xi m_b l_b omega_j (eq. 11's 2 xi m_b omega_j differs from it by the factor l_b)."""
    P = de.paper_symbols(N_PAPER)
    printed = de.paper_printed_rows(N_PAPER)
    corrected = de.paper_printed_rows(N_PAPER, xc_term="corrected")
    lagr13 = de.paper_lagrange_rows(N_PAPER, damping="eq13")
    lagr11 = de.paper_lagrange_rows(N_PAPER, damping="eq11")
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
    P = de.paper_symbols(N_PAPER)
    rows = de.paper_printed_rows(N_PAPER, xc_term="corrected")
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
    P = de.paper_symbols(N_PAPER)
    S = de.make_symbols(N_PAPER)
    rows = de.paper_printed_rows(N_PAPER, xc_term="corrected", damping_coefficient="corrected")
    ours = de.residual_rows(N_PAPER)
    for j in range(N_PAPER):
        assert _zero(ours[j].subs({S.m_d: 0}) - rows[j].subs({P.m_d: 0, P.k_d: 0, P.c_d: 0}))
        # ... and with the cabin the two differ (the paper's cabin inertia and spring terms are not ours)
        assert not _zero(ours[j] - rows[j])


def test_paper_damping_coefficient_is_twice_the_ratio():
    """The coefficient of q_j' in (13) over 2 omega_j times the modal mass m_b l_b / 2 is 2 xi."""
    P = de.paper_symbols(N_PAPER)
    rows = de.paper_printed_rows(N_PAPER)
    for j in range(N_PAPER):
        c = sp.diff(rows[j], P.dq[j]).subs({P.m_c: 0, P.m_p: 0, P.c_d: 0})
        omega_j = (j + 1) ** 2 * sp.pi**2 / P.l_b**2 * sp.sqrt(P.EI / P.m_b)
        assert sp.simplify(c / (2 * omega_j * P.m_b * P.l_b / 2) - 2 * P.xi) == 0
