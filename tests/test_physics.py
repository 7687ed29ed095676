"""Physics validation of the crane model (issue 2, section 5).

Every expected value here comes from a closed form or from an independent solver, never from the code's own
output:

* static deflections: the Euler-Bernoulli closed forms P l^3 / (48 E I) and the off-centre point-load formula;
* the bare beam: the closed-form damped step response of each mode (frequency (i pi / l)^2 sqrt(EI / m_b) and
  decay ratio xi);
* a moving constant force: the exact modal solution (Fryba), written below;
* the pendulum: 2 pi sqrt(l / g) and the elliptic-integral period 4 sqrt(l / g) K(sin^2(theta0 / 2));
* the linear pendulum under piecewise-constant trolley acceleration: its closed form;
* the coupled crane: an independent Newton-Euler formulation written in this file (``crane_ode``), integrated by
  scipy's DOP853 at rtol 1e-10..1e-11, and a first-order ODE built from ``crane_env.physics.equations.eom_residual`` for
  Newmark's order of convergence.

DOP853 is used for the references, also for the stiff cabin (k_d = 1e10): at these tolerances the step size is
set by accuracy, not by the stability limit, and DOP853 agrees with Radau to < 1e-9 m/s^2 there (checked offline;
Radau takes ~10x longer).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from crane_env import (
    ConstantSpeedProfile,
    CraneParams,
    NewmarkConvergenceError,
    StationaryProfile,
    TrapezoidalProfile,
    simulate,
)
from crane_env.physics.equations import (
    STATUS_NON_FINITE,
    STATUS_NOT_CONVERGED,
    energy,
    midspan_shape,
    eom_residual,
    static_state,
)
from crane_env.physics.paper_equations import paper_simulate
from crane_env.physics.simulate import simulate_kernel, trolley_grid
from helpers import packed_once

# ------------------------------------------------------------------------------------------------------------
# Independent reference: Newton-Euler equations of the crane, written here from scratch.
#
# Beam (modal, simply supported): M_b q_i'' + C_i q_i' + K_i q_i = phi_i F_t + d_i F_d, where F_t is the vertical
# force of trolley + rope on the beam under the trolley and F_d the cabin suspension force at x_d (down positive):
#   F_t = m_c (g - u) + m_p (g - z_p''),   u = d^2/dt^2 w(x_c(t), t),   z_p'' = u - l (sin th th'' + cos th th'^2)
#   F_d = k_d r + c_d r'                   (r: spring stretch; cabin: m_d (d.q'' + r'') = m_d g - F_d)
# Payload (massive point on a rigid rope, tangential balance): l th'' + a_c cos th + (g - u) sin th = 0.
# nonlinear=False: l th'' + a_c + g th = 0 and no rope term in F_t beyond m_p (g - u).
# cabin="rigid": the cabin is a point mass bolted to the beam at x_d (the k_d -> infinity limit).
# Masses on the girder: load_share * m_c, load_share * m_p; the cabin with its whole mass.
# ------------------------------------------------------------------------------------------------------------


def crane_ode(p: CraneParams, accel: float, t0: float, x0: float, v0: float, cabin: str = "spring"):
    """Right-hand side z' = f(t, z), z = [q, th, r, q', th', r'], while the trolley moves with constant accel."""
    n = p.n_modes
    m = n + 2
    k = np.arange(1, n + 1) * math.pi / p.beam_length
    mb = p.beam_density * p.beam_area * p.beam_length / 2.0
    kq = p.youngs_modulus * p.beam_inertia * k**4 * p.beam_length / 2.0
    cq = 2.0 * p.damping_ratio * np.sqrt(kq / mb) * mb
    mc = p.load_share * p.trolley_mass
    mp = p.load_share * p.payload_mass
    md, kd, cd = p.cabin_mass, p.cabin_stiffness, p.cabin_damping
    lp, g = p.rope_length, p.gravity
    d = np.sin(k * p.cabin_position)

    def f(t, z):
        tau = t - t0
        x = x0 + v0 * tau + 0.5 * accel * tau * tau
        v = v0 + accel * tau
        q, th, r = z[:n], z[n], z[n + 1]
        qd, thd, rd = z[m:m + n], z[m + n], z[m + n + 1]
        phi = np.sin(k * x)
        dphi = k * np.cos(k * x)
        ddphi = -k * k * phi
        conv = 2.0 * v * (dphi @ qd) + (accel * dphi + v * v * ddphi) @ q  # u = phi.q'' + conv
        a_mat = np.zeros((m, m))
        b = np.zeros(m)
        # beam: M_b q'' - phi F_t(q'', th'') = -C q' - K q + (known part of phi F_t) + d F_d
        a_mat[:n, :n] = mb * np.eye(n) + (mc + mp) * np.outer(phi, phi)
        b[:n] = -cq * qd - kq * q + phi * (mc + mp) * (g - conv)
        a_mat[n, n] = lp
        if p.nonlinear:
            a_mat[:n, n] = -mp * lp * math.sin(th) * phi
            b[:n] += phi * mp * lp * math.cos(th) * thd**2
            a_mat[n, :n] = -math.sin(th) * phi
            b[n] = -accel * math.cos(th) - (g - conv) * math.sin(th)
        else:
            b[n] = -accel - g * th
        if md > 0.0 and cabin == "spring":
            fd = kd * r + cd * rd
            b[:n] += d * fd
            a_mat[n + 1, :n] = d          # cabin absolute acceleration d.q'' + r''
            a_mat[n + 1, n + 1] = 1.0
            b[n + 1] = g - fd / md
        elif md > 0.0 and cabin == "rigid":
            a_mat[:n, :n] += md * np.outer(d, d)
            b[:n] += d * md * g
            a_mat[n + 1, n + 1] = 1.0
        else:
            a_mat[n + 1, n + 1] = 1.0
        return np.concatenate([z[m:], np.linalg.solve(a_mat, b)])

    return f


def residual_ode(p: CraneParams, accel: float, t0: float, x0: float, v0: float):
    """z' = f(t, z) from crane_env.physics.equations.eom_residual: R is linear in ddy at fixed (y, dy), so
    M = [R(e_j) - R(0)]_j, ddy = -M^-1 R(0)."""
    p = packed_once(p)
    m = p.n_modes + 2
    eye = np.eye(m)
    zero = np.zeros(m)

    def f(t, z):
        tau = t - t0
        x = x0 + v0 * tau + 0.5 * accel * tau * tau
        v = v0 + accel * tau
        y, dy = z[:m], z[m:]
        r0 = eom_residual(p, x, v, accel, y, dy, zero)
        mass = np.column_stack([eom_residual(p, x, v, accel, y, dy, eye[j]) - r0 for j in range(m)])
        return np.concatenate([dy, np.linalg.solve(mass, -r0)])

    return f


def solve_reference(p, prof, corners, z0, t_eval, *, ode=crane_ode, rtol=1e-11, atol=1e-15, **kw):
    """Integrate segment by segment between the trolley's acceleration corners (the forcing is discontinuous
    there).  Returns the states at t_eval and the accelerations there."""
    m = p.n_modes + 2
    states = np.empty((len(t_eval), 2 * m))
    accs = np.empty((len(t_eval), m))
    z = np.array(z0, dtype=float)
    for ta, tb in zip(corners[:-1], corners[1:]):
        a = float(prof.acceleration(0.5 * (ta + tb)))
        f = ode(p, a, ta, float(prof.position(ta)), float(prof.velocity(ta)), **kw)
        sol = solve_ivp(f, (ta, tb), z, method="DOP853", rtol=rtol, atol=atol, dense_output=True)
        assert sol.success, sol.message
        sel = (t_eval >= ta - 1e-12) & (t_eval <= tb + 1e-12)
        states[sel] = sol.sol(t_eval[sel]).T
        for j in np.nonzero(sel)[0]:
            accs[j] = f(t_eval[j], states[j])[m:]
        z = sol.y[:, -1]
    return states, accs


def cabin_shape(p):
    return np.sin(p.mode_numbers * math.pi * p.cabin_position / p.beam_length)


def crossing_times(t, x):
    """Times of sign changes of x (linear interpolation)."""
    k = np.nonzero(np.sign(x[1:]) != np.sign(x[:-1]))[0]
    return t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])


def swing_period(r):
    tc = crossing_times(r.t, r.swing_angle)
    assert len(tc) >= 4
    return 2.0 * float(np.mean(np.diff(tc)))


# A short move whose corners (0, 0.5, 0.75, 1.25 s) lie on every grid tested below.
SHORT_MOVE = TrapezoidalProfile(start=8.0, end=8.375, v_max=0.5, accel_time=0.5)
SHORT_CORNERS = [0.0, 0.5, 0.75, 1.25, 1.5]


# ============================================================================================================
# Statics
# ============================================================================================================
def test_static_midspan_deflection_converges_to_beam_theory():
    errors = []
    for n in (1, 3, 5, 7, 9):
        p = CraneParams(cabin_mass=0.0, n_modes=n)
        load = p.load_share * (p.trolley_mass + p.payload_mass) * p.gravity
        exact = load * p.beam_length**3 / (48.0 * p.youngs_modulus * p.beam_inertia)
        r = simulate(p, StationaryProfile(p.beam_length / 2), t_end=0.2, dt=1e-3)
        # static start: the beam stays at rest in its deflected shape
        assert np.ptp(r.midspan_deflection) < 1e-12 * exact
        errors.append(abs(r.midspan_deflection[-1] - exact) / exact)
        # the modal series truncates from below: 96/pi^4 sum_{odd i <= N} i^-4
        series = 96.0 / math.pi**4 * sum(i**-4.0 for i in range(1, n + 1, 2))
        assert r.midspan_deflection[-1] == pytest.approx(series * exact, rel=1e-12)
    assert all(e2 < e1 for e1, e2 in zip(errors, errors[1:])), errors
    assert errors[0] > 0.01  # one mode: -1.45 %
    assert errors[3] < 1e-3  # N = 7: < 0.1 %


def test_static_deflection_off_centre_load_and_cabin_superpose():
    # Trolley+payload at x = 9 m (load_share of their weight), cabin (whole weight) at x_d = 5 m: the midspan
    # deflection is the sum of the point-load closed forms w(x) = P b x (l^2 - b^2 - x^2) / (6 l E I), x <= a.
    p = CraneParams(n_modes=25)
    ell, ei = p.beam_length, p.youngs_modulus * p.beam_inertia

    def point_load_midspan(load, a):
        x = ell / 2
        if x <= a:
            b = ell - a
            return load * b * x * (ell**2 - b**2 - x**2) / (6.0 * ell * ei)
        return load * a * (ell - x) * (ell**2 - a**2 - (ell - x) ** 2) / (6.0 * ell * ei)

    exact = point_load_midspan(0.5 * 40000.0 * 9.81, 9.0) + point_load_midspan(2000.0 * 9.81, 5.0)
    r = simulate(p, StationaryProfile(9.0), t_end=0.1, dt=1e-3)
    assert r.midspan_deflection[-1] == pytest.approx(exact, rel=2e-5)
    # cabin spring stretched statically by m_d g / k_d
    assert r.cabin_relative_displacement[-1] == pytest.approx(2000.0 * 9.81 / 1e8, rel=1e-12)


def test_zero_start_oscillates_about_the_static_deflection():
    # Heavy modal damping (xi = 0.2 of the bare beam; the loaded mode decays as exp(-1.4 t)) so that the
    # sudden-load oscillation dies out within the test.
    p = CraneParams(cabin_mass=0.0, damping_ratio=0.2, n_modes=7)
    load = p.load_share * (p.trolley_mass + p.payload_mass) * p.gravity
    exact = load * p.beam_length**3 / (48.0 * p.youngs_modulus * p.beam_inertia)
    r = simulate(p, StationaryProfile(p.beam_length / 2), t_end=8.0, dt=1e-3, initial_state="zero")
    w = r.midspan_deflection
    assert w[0] == 0.0
    assert w.max() > 1.5 * exact  # sudden load: overshoot towards twice the static deflection
    # time means over successive 2-s windows (~3.5 loaded beam periods each) converge to the static value
    errs = [abs(np.mean(w[(r.t >= t0) & (r.t < t0 + 2.0)]) / exact - 1.0) for t0 in (0.0, 2.0, 4.0, 6.0)]
    assert all(b < a for a, b in zip(errs, errs[1:])), errs
    assert errs[-1] < 1e-3  # the modal truncation (N = 7) alone is -0.03 %
    assert np.ptp(w[r.t >= 7.0]) < 1e-3 * exact


def test_bare_beam_modes_ring_at_their_frequency_and_decay_with_the_damping_ratio():
    # A negligible mass (1e-6 kg) dropped on the bare beam at x = 0.3 l: every modal coordinate is the closed-form
    # step response q_i^s [1 - e^{-xi w t} (cos w_d t + xi / sqrt(1 - xi^2) sin w_d t)] with
    # w_i = (i pi / l)^2 sqrt(E I / (rho A)).
    xi = 0.02
    p = CraneParams(trolley_mass=1e-6, payload_mass=0.0, cabin_mass=0.0, damping_ratio=xi, load_share=1.0,
                    n_modes=4)
    x0 = 0.3 * p.beam_length
    r = simulate(p, StationaryProfile(x0), t_end=1.5, dt=1e-4, initial_state="zero")
    i = np.arange(1, 5)
    k = i * math.pi / p.beam_length
    omega = k**2 * math.sqrt(p.youngs_modulus * p.beam_inertia / (p.beam_density * p.beam_area))
    q_static = 1e-6 * p.gravity * np.sin(k * x0) / (p.youngs_modulus * p.beam_inertia * k**4 * p.beam_length / 2)
    t = r.t[:, None]

    def step_response(w, z):
        wd = w * math.sqrt(1 - z**2)
        return q_static * (1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z**2) * np.sin(wd * t)))

    def error(expected):
        return np.abs(r.modal_coordinates - expected).max(axis=0) / np.abs(q_static)

    err = error(step_response(omega, xi))
    assert np.all(err < 2e-3), err
    # the test discriminates: a frequency off by 1 % or a damping ratio off by 10 % fails it in every mode
    assert np.all(error(step_response(1.01 * omega, xi)) > 5 * 2e-3)
    assert np.all(error(step_response(omega, 1.1 * xi)) > 5 * 2e-3)


# ============================================================================================================
# Moving force / moving mass (paper section 4.1.1 beam)
# ============================================================================================================
FRYBA_BEAM = dict(beam_length=10.0, beam_area=9.0024e-4, beam_inertia=1.04e-6, beam_density=7820.0,
                  youngs_modulus=2.068e11, payload_mass=0.0, cabin_mass=0.0, load_share=1.0, n_modes=5)
FRYBA_SPEED = 3.34


def moving_force_midspan(p: CraneParams, force: float, speed: float, t: np.ndarray) -> np.ndarray:
    """Exact midspan deflection of a simply supported beam under a constant force entering at x = 0 at t = 0:
    each mode solves q'' + 2 xi w q' + w^2 q = (P / M) sin(Omega t), Omega = i pi v / l, q(0) = q'(0) = 0."""
    ell = p.beam_length
    mass = p.beam_density * p.beam_area * ell / 2.0
    xi = p.damping_ratio
    out = np.zeros_like(t)
    for i in range(1, p.n_modes + 1):
        w = (i * math.pi / ell) ** 2 * math.sqrt(p.youngs_modulus * p.beam_inertia / (p.beam_density * p.beam_area))
        big = i * math.pi * speed / ell
        f0 = force / mass
        # particular solution A sin + B cos
        den = (w * w - big * big) ** 2 + (2 * xi * w * big) ** 2
        a = f0 * (w * w - big * big) / den
        b = -f0 * 2 * xi * w * big / den
        wd = w * math.sqrt(1 - xi * xi)
        c = -b
        d = (-a * big - xi * w * b) / wd
        q = a * np.sin(big * t) + b * np.cos(big * t) + np.exp(-xi * w * t) * (c * np.cos(wd * t) + d * np.sin(wd * t))
        out += q * math.sin(i * math.pi / 2)
    return out


@pytest.mark.parametrize("xi", [0.0, 0.02])
def test_moving_mass_tends_to_the_moving_force_solution(xi):
    p0 = CraneParams(trolley_mass=1.0, damping_ratio=xi, **FRYBA_BEAM)
    t_end = 0.999 * p0.beam_length / FRYBA_SPEED
    prof = ConstantSpeedProfile(0.0, FRYBA_SPEED)
    masses = np.array([1e-3, 1e-2, 1e-1, 1.0, 10.0])
    rel = []
    for mass in masses:
        p = p0.replace(trolley_mass=float(mass))
        r = simulate(p, prof, t_end=t_end, dt=1e-4, initial_state="zero")
        ref = moving_force_midspan(p, mass * p.gravity, FRYBA_SPEED, r.t)
        rel.append(np.abs(r.midspan_deflection - ref).max() / np.abs(ref).max())
    rel = np.array(rel)
    assert rel[0] < 1e-4
    assert np.all(np.diff(rel) > 0)
    # the difference is the mass's inertia: first order in the mass (log-log slope ~ 1 over 1e-3 .. 1 kg)
    slopes = np.diff(np.log(rel[:4])) / np.diff(np.log(masses[:4]))
    assert np.all((slopes > 0.85) & (slopes < 1.1)), slopes


def test_moving_mass_70kg_inertia_effect_against_independent_solver():
    # The paper's 70 kg mass on its 70 kg beam: the mass's inertia changes the response noticeably, and the
    # model agrees with the classical moving-mass equations integrated independently.
    # three modes keep the explicit reference solver cheap (the fifth mode at 431 rad/s dominates its cost)
    p = CraneParams(trolley_mass=70.0, damping_ratio=0.0, **{**FRYBA_BEAM, "n_modes": 3})
    t_end = 0.999 * p.beam_length / FRYBA_SPEED
    prof = ConstantSpeedProfile(0.0, FRYBA_SPEED)
    r = simulate(p, prof, t_end=t_end, dt=2e-4, initial_state="zero")
    t_eval = r.t[::10]
    states, _ = solve_reference(p, prof, [0.0, t_end], np.zeros(2 * (p.n_modes + 2)), t_eval, rtol=1e-10,
                                atol=1e-13)
    w_ref = states[:, :p.n_modes] @ midspan_shape(p.n_modes)
    w = r.midspan_deflection[::10]
    assert np.abs(w - w_ref).max() < 1e-4 * np.abs(w_ref).max()
    force = moving_force_midspan(p, 70.0 * p.gravity, FRYBA_SPEED, t_eval)
    inertia_effect = np.abs(w_ref - force).max() / np.abs(force).max()
    assert 0.03 < inertia_effect < 0.3, inertia_effect
    # the static deflection of 70 kg at midspan is P l^3 / 48 EI = 6.65 cm; both peaks are near it
    static = 70.0 * p.gravity * p.beam_length**3 / (48 * p.youngs_modulus * p.beam_inertia)
    assert 0.9 * static < w.max() < 1.2 * static


# ============================================================================================================
# Pendulum
# ============================================================================================================
def test_small_amplitude_swing_period():
    p = CraneParams()
    assert p.swing_period == pytest.approx(4.789, abs=5e-4)
    expected = 2 * math.pi * math.sqrt(p.rope_length / p.gravity)
    for e_mod in (p.youngs_modulus, 1e3 * p.youngs_modulus):  # flexible Table-1 beam, near-rigid beam
        r = simulate(p.replace(youngs_modulus=e_mod), StationaryProfile(14.25), t_end=20.0, dt=1e-3,
                     initial_swing_angle=0.002)
        assert swing_period(r) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("theta0", [0.3, 0.6, 1.0])
def test_large_amplitude_swing_period_elliptic(theta0):
    p = CraneParams()
    exact = 4 * math.sqrt(p.rope_length / p.gravity) * ellipk(math.sin(theta0 / 2) ** 2)
    small = 2 * math.pi * math.sqrt(p.rope_length / p.gravity)
    assert exact / small - 1 > theta0**2 / 16 * 0.9  # the correction is real
    stiff = simulate(p.replace(youngs_modulus=1e3 * p.youngs_modulus), StationaryProfile(14.25), t_end=21.0,
                     dt=1e-3, initial_swing_angle=theta0)
    assert swing_period(stiff) == pytest.approx(exact, rel=1e-5)
    assert np.abs(stiff.swing_angle).max() == pytest.approx(theta0, rel=1e-5)
    # On the flexible Table-1 beam the tension's oscillation at twice the swing frequency bounces the trolley;
    # measured: +0.04 % (0.3 rad), +0.13 % (0.6), +0.27 % (1.0).  Longer, and well below 1 %.
    flex = simulate(p, StationaryProfile(14.25), t_end=21.0, dt=1e-3, initial_swing_angle=theta0)
    shift = swing_period(flex) / exact - 1
    assert 0 < shift < 0.005 * theta0


def test_energy_conserved_without_damping_and_drift_shrinks_as_dt_squared():
    p = CraneParams(damping_ratio=0.0, cabin_damping=0.0)
    theta0 = 0.3
    x0 = 10.0
    scale = p.girder_payload_mass * p.gravity * p.rope_length * (1 - math.cos(theta0))  # swing energy
    drifts = []
    for dt in (2e-3, 1e-3):
        r = simulate(p, StationaryProfile(x0), t_end=10.0, dt=dt, initial_swing_angle=theta0)
        stride = int(round(4e-3 / dt))
        e = np.array([energy(p, x0, 0.0, r.y[k], r.dy[k]) for k in range(0, len(r.t), stride)])
        drifts.append(np.abs(e - e[0]).max() / scale)
    assert drifts[1] < 1e-7
    assert 3.5 < drifts[0] / drifts[1] < 4.6, drifts
    # and energy is not trivially constant: with damping it decays
    r = simulate(p.replace(cabin_damping=1e5, damping_ratio=0.01), StationaryProfile(x0), t_end=2.0, dt=1e-3,
                 initial_swing_angle=theta0, initial_state="zero")
    e0 = energy(p, x0, 0.0, r.y[0], r.dy[0])
    e1 = energy(p, x0, 0.0, r.y[-1], r.dy[-1])
    assert e1 < e0 - 1e-3 * abs(e0)


# ============================================================================================================
# Newmark's order on the crane, against solve_ivp of crane_env.physics.equations.eom_residual
# ============================================================================================================
def test_newmark_second_order_on_the_crane_against_solve_ivp():
    p = CraneParams()  # Table 1, N = 5, cabin on k_d = 1e8
    n = p.n_modes
    t_grid = np.arange(751) * 2e-3
    first = simulate(p, SHORT_MOVE, t_end=1.5, dt=2e-3)
    states, _ = solve_reference(p, SHORT_MOVE, SHORT_CORNERS, np.concatenate([first.y[0], first.dy[0]]), t_grid,
                                ode=residual_ode, rtol=1e-11, atol=1e-15)
    th_ref = states[:, n]
    w_ref = states[:, :n] @ midspan_shape(n)
    assert np.abs(th_ref).max() > 0.02  # the move swings the payload by ~1.4 deg
    e_th, e_w = [], []
    for dt in (2e-3, 1e-3, 5e-4):
        r = first if dt == 2e-3 else simulate(p, SHORT_MOVE, t_end=1.5, dt=dt)
        s = int(round(2e-3 / dt))
        np.testing.assert_allclose(r.t[::s], t_grid, atol=1e-12)
        e_th.append(np.abs(r.swing_angle[::s] - th_ref).max())
        e_w.append(np.abs(r.midspan_deflection[::s] - w_ref).max())
    for e in (e_th, e_w):
        ratios = np.array(e[:-1]) / np.array(e[1:])
        assert np.all((ratios > 3.3) & (ratios < 4.7)), (e, ratios)
    assert e_th[1] < 2e-8  # dt = 1 ms: swing error < 2e-8 rad (of 0.025 rad)
    assert e_w[1] < 1e-7   # midspan error < 0.1 um (of 4 cm)


def test_model_equations_agree_with_independent_newton_euler_formulation():
    # Large initial swing (0.4 rad) during a move: exercises every nonlinear coupling term.
    p = CraneParams(n_modes=3)
    n = p.n_modes
    t_grid = np.arange(1501) * 1e-3
    errs = []
    for dt in (1e-3, 5e-4):
        r = simulate(p, SHORT_MOVE, t_end=1.5, dt=dt, initial_swing_angle=0.4)
        if dt == 1e-3:
            states, accs = solve_reference(p, SHORT_MOVE, SHORT_CORNERS, np.concatenate([r.y[0], r.dy[0]]), t_grid)
        s = int(round(1e-3 / dt))
        errs.append([np.abs(r.swing_angle[::s] - states[:, n]).max(),
                     np.abs(r.midspan_deflection[::s] - states[:, :n] @ midspan_shape(n)).max(),
                     np.abs(r.cabin_relative_displacement[::s] - states[:, n + 1]).max()])
    errs = np.array(errs)
    assert errs[1, 0] < 5e-8 and errs[1, 1] < 1e-6 and errs[1, 2] < 1e-7, errs
    ratios = errs[0] / errs[1]
    assert np.all((ratios > 3.5) & (ratios < 4.5)), ratios  # converging to the reference, not just near it


# ============================================================================================================
# Cabin over the stiffness range 1e7 .. 1e10 N/m
# ============================================================================================================
@pytest.mark.parametrize("kd", [1e7, 1e8, 1e9, 1e10])
def test_static_cabin_stretch_exact_over_stiffness_range(kd):
    p = CraneParams(cabin_stiffness=kd)
    r = simulate(p, StationaryProfile(14.0), t_end=1.0, dt=1e-3)
    stretch = p.cabin_mass * p.gravity / kd
    np.testing.assert_allclose(r.cabin_relative_displacement, stretch, rtol=1e-9, atol=0)
    assert np.abs(r.cabin_acceleration).max() < 1e-9
    # the cabin hangs w(x_d) + m_d g / k_d below the undeflected beam
    np.testing.assert_allclose(r.cabin_displacement, r.deflection_at(p.cabin_position) + stretch, rtol=1e-12)


CABIN_MOVE = TrapezoidalProfile(start=8.0, end=8.06, v_max=0.2, accel_time=0.2)  # corners 0, .2, .3, .5 s
CABIN_CORNERS = [0.0, 0.2, 0.3, 0.5, 0.6]


def test_stiff_cabin_acceleration_against_reference_at_1e10():
    p = CraneParams(cabin_stiffness=1e10, n_modes=3)
    n = p.n_modes
    t_grid = np.arange(601) * 1e-3
    r = simulate(p, CABIN_MOVE, t_end=0.6, dt=5e-5)
    states, accs = solve_reference(p, CABIN_MOVE, CABIN_CORNERS, np.concatenate([r.y[0], r.dy[0]]), t_grid,
                                   rtol=1e-10)
    d = cabin_shape(p)
    cab_ref = accs[:, :n] @ d + accs[:, n + 1]
    s = 20
    # the reported absolute acceleration is the beam's at x_d plus the relative part r''
    np.testing.assert_allclose(r.cabin_acceleration, r.ddy[:, :n] @ d + r.ddy[:, n + 1], rtol=0, atol=1e-12)
    # ... and it obeys the cabin's own equation m_d a = m_d g - k_d r - c_d r' (spring force from r, exactly)
    balance = p.cabin_mass * (p.gravity - r.cabin_acceleration) - p.cabin_stiffness * r.y[:, n + 1] \
        - p.cabin_damping * r.dy[:, n + 1]
    assert np.abs(balance).max() < 1e-9 * p.cabin_mass * p.gravity
    # ... and agrees with the reference (dt resolves the cabin mode: sqrt(k_d/m_d) dt = 0.11)
    peak = np.abs(cab_ref).max()
    assert np.abs(r.cabin_acceleration[::s] - cab_ref).max() < 0.01 * peak
    np.testing.assert_allclose(r.cabin_relative_displacement[::s], states[:, n + 1], rtol=0, atol=1e-4 * 2e-6)
    # second order in dt even at this stiffness
    r2 = simulate(p, CABIN_MOVE, t_end=0.6, dt=1e-4)
    ratio = np.abs(r2.cabin_acceleration[::10] - cab_ref).max() / np.abs(r.cabin_acceleration[::s] - cab_ref).max()
    assert 3.0 < ratio < 5.0, ratio


def test_cabin_tends_to_rigid_attachment_as_stiffness_grows():
    # With a well-damped suspension (c_d = 1e6 N s/m: the suspension's ringing after each jump of the trolley's
    # acceleration decays as exp(-c_d t / 2 m_d) = exp(-250 t)), the cabin follows a rigidly bolted point mass.
    p0 = CraneParams(n_modes=3, cabin_damping=1e6)
    n = p0.n_modes
    t_grid = np.arange(601) * 1e-3
    first = simulate(p0.replace(cabin_stiffness=1e10), CABIN_MOVE, t_end=0.6, dt=5e-5)
    states, accs = solve_reference(p0, CABIN_MOVE, CABIN_CORNERS, np.concatenate([first.y[0], first.dy[0]]),
                                   t_grid, rtol=1e-10, cabin="rigid")
    w_rigid = states[:, :n] @ midspan_shape(n)
    cab_rigid = accs[:, :n] @ cabin_shape(p0)
    quiet = np.ones_like(t_grid, dtype=bool)
    for tc in CABIN_CORNERS[:-1]:
        quiet &= ~((t_grid >= tc) & (t_grid < tc + 0.06))
    dyn_force, w_err, cab_err = [], [], []
    for kd in (1e7, 1e8, 1e9, 1e10):
        p = p0.replace(cabin_stiffness=kd)
        r = first if kd == 1e10 else simulate(p, CABIN_MOVE, t_end=0.6, dt=5e-5)
        rdyn = r.cabin_relative_displacement - p.cabin_mass * p.gravity / kd
        dyn_force.append(kd * np.abs(rdyn).max())
        w_err.append(np.abs(r.midspan_deflection[::20] - w_rigid).max())
        cab_err.append(np.abs(r.cabin_acceleration[::20] - cab_rigid)[quiet].max())
    # the dynamic stretch vanishes like 1/k_d: the suspension's dynamic force k_d r_dyn stays bounded
    assert max(dyn_force) < 2.0 * min(dyn_force), dyn_force
    assert all(b < 0.3 * a for a, b in zip(w_err, w_err[1:])), w_err  # measured ratios 0.27, 0.14, 0.11
    assert all(b < 0.5 * a for a, b in zip(cab_err, cab_err[1:])), cab_err
    assert cab_err[-1] < 1e-3 * np.abs(cab_rigid).max()


# ============================================================================================================
# Removing bodies, the linear variant
# ============================================================================================================
def test_payload_mass_zero_removes_its_load_but_keeps_the_pendulum():
    p = CraneParams(payload_mass=0.0, n_modes=3)
    n = p.n_modes
    # static: only the trolley's share loads the beam (cabin too, checked in the off-centre test)
    q = p.replace(cabin_mass=0.0)
    exact = q.load_share * q.trolley_mass * q.gravity * q.beam_length**3 / (48 * q.youngs_modulus * q.beam_inertia)
    assert simulate(q.replace(n_modes=25), StationaryProfile(q.beam_length / 2), t_end=0.01,
                    dt=1e-3).midspan_deflection[0] == pytest.approx(exact, rel=2e-5)
    # dynamic: the beam's response does not depend on the (massless) pendulum at all ...
    r1 = simulate(p, SHORT_MOVE, t_end=1.5, dt=1e-3)
    r2 = simulate(p.replace(rope_length=2.0), SHORT_MOVE, t_end=1.5, dt=1e-3, initial_swing_angle=0.5)
    np.testing.assert_allclose(r2.modal_coordinates, r1.modal_coordinates, rtol=0, atol=1e-13)
    assert np.abs(r2.swing_angle - r1.swing_angle).max() > 0.3  # ... while the pendulums differ
    # ... and everything matches the independent equations with m_p = 0 (pendulum driven by the trolley)
    t_grid = np.arange(1501) * 1e-3
    states, _ = solve_reference(p, SHORT_MOVE, SHORT_CORNERS, np.concatenate([r1.y[0], r1.dy[0]]), t_grid)
    assert np.abs(r1.swing_angle - states[:, n]).max() < 2e-8
    assert np.abs(r1.midspan_deflection - states[:, :n] @ midspan_shape(n)).max() < 1e-7
    assert np.abs(r1.swing_angle).max() > 0.02


def test_cabin_mass_zero_removes_the_cabin():
    p = CraneParams(cabin_mass=0.0, n_modes=3)
    n = p.n_modes
    runs = [simulate(p.replace(cabin_stiffness=kd, cabin_damping=cd), SHORT_MOVE, t_end=1.5, dt=1e-3)
            for kd, cd in ((0.0, 0.0), (1e8, 1e5), (1e10, 0.0))]
    for r in runs:
        assert np.all(r.cabin_relative_displacement == 0.0)
        np.testing.assert_allclose(r.y, runs[0].y, rtol=0, atol=1e-14)
        np.testing.assert_allclose(r.cabin_displacement, r.deflection_at(p.cabin_position), atol=1e-15)
    t_grid = np.arange(1501) * 1e-3
    r = runs[0]
    states, _ = solve_reference(p, SHORT_MOVE, SHORT_CORNERS, np.concatenate([r.y[0], r.dy[0]]), t_grid)
    assert np.abs(r.midspan_deflection - states[:, :n] @ midspan_shape(n)).max() < 1e-7
    assert np.abs(r.swing_angle - states[:, n]).max() < 2e-8
    # a light cabin is close to no cabin (continuity), the default 2 t cabin is not
    light = simulate(p.replace(cabin_mass=1e-3, cabin_stiffness=1e8), SHORT_MOVE, t_end=1.5, dt=1e-3)
    heavy = simulate(p.replace(cabin_mass=2000.0, cabin_stiffness=1e8), SHORT_MOVE, t_end=1.5, dt=1e-3)
    assert np.abs(light.midspan_deflection - r.midspan_deflection).max() < 1e-8
    assert np.abs(heavy.midspan_deflection - r.midspan_deflection).max() > 1e-4


def linear_pendulum_closed_form(prof, t, lp, g):
    """theta(t) of l th'' + a(t) + g th = 0 from rest at 0, a(t) piecewise constant (exact, segment by segment)."""
    w = math.sqrt(g / lp)
    t1 = prof.peak_speed / prof.acceleration_rate
    t3 = prof.duration
    t2 = t3 - prof.peak_speed / prof.deceleration_rate
    corners = np.array([0.0, t1, t2, t3, np.inf])  # the trapezoid's corners (t_start = 0)
    th = np.empty_like(t)
    th0, thd0 = 0.0, 0.0
    for ta, tb in zip(corners[:-1], corners[1:]):
        a = float(prof.acceleration(ta + 1e-9)) if np.isfinite(tb) else 0.0
        sel = (t >= ta) & (t <= tb)
        eq = -a / g
        tau = t[sel] - ta
        th[sel] = eq + (th0 - eq) * np.cos(w * tau) + thd0 / w * np.sin(w * tau)
        if np.isfinite(tb):
            tau = tb - ta
            th0, thd0 = eq + (th0 - eq) * math.cos(w * tau) + thd0 / w * math.sin(w * tau), \
                -(th0 - eq) * w * math.sin(w * tau) + thd0 * math.cos(w * tau)
    return th


def test_linear_variant_follows_the_linear_pendulum_exactly():
    prof = TrapezoidalProfile(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)
    p = CraneParams(nonlinear=False)
    r = simulate(p, prof, t_end=30.0, dt=1e-3)
    th = linear_pendulum_closed_form(prof, r.t, p.rope_length, p.gravity)
    amp = np.abs(th).max()
    # a step in acceleration tilts the pendulum up to twice the static angle a/g during the 5-s ramp
    assert np.abs(th[r.t <= 5.0]).max() == pytest.approx(2 * 0.24 / 9.81, rel=1e-3)
    assert np.abs(r.swing_angle - th).max() < 1e-5 * amp
    # in the first (constant acceleration) phase: -(a/g)(1 - cos w t); Newmark's period error (w dt)^2 / 12
    # = 1.4e-7 accumulates to a phase error of (a/g) w t (w dt)^2 / 12 <= 2.3e-8 rad by t = 5 s
    first = r.t <= 5.0
    np.testing.assert_allclose(r.swing_angle[first], -(0.24 / 9.81) * (1 - np.cos(p.swing_frequency * r.t[first])),
                               rtol=0, atol=3e-8)
    # for small swings the nonlinear model agrees closely (cubic terms, beam bounce), but not exactly
    nl = simulate(p.replace(nonlinear=True), prof, t_end=30.0, dt=1e-3)
    diff = np.abs(nl.swing_angle - r.swing_angle).max() / amp
    assert 1e-6 < diff < 0.01, diff


# ============================================================================================================
# Failures
# ============================================================================================================
def _kernel_run(p, prof, t_end, dt, theta0):
    """simulate()'s compiled loop at any step (simulate itself refuses steps that do not resolve the model):
    (steps completed, steps, status of the failed step or 0, out_y, out_ddy)."""
    t, x, v, a_seg = trolley_grid(prof, t_end, dt)
    m = p.n_modes + 2
    y, dy, ddy = np.zeros(m), np.zeros(m), np.zeros(m)
    static_state(p.packed(), x[0], theta0, y, dy)
    steps = a_seg.shape[0]
    out_y, out_dy, out_ddy = (np.empty((steps + 1, m)) for _ in range(3))
    iters = np.zeros(steps + 1, dtype=np.int64)
    lengths, zeros = np.full(steps + 1, p.rope_length), np.zeros(steps + 1)
    done = simulate_kernel(p.packed(), x, v, a_seg, lengths, zeros, zeros, zeros, dt, 0.25, 0.5, 1e-10, 25, y, dy,
                           ddy, out_y, out_dy, out_ddy, iters)
    return done, steps, (int(iters[done + 1]) if done < steps else 0), out_y[:done + 1], out_ddy[:done + 1]


def test_failed_integration_raises_never_nan():
    prof = TrapezoidalProfile(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)
    with pytest.raises(NewmarkConvergenceError, match=r"t = 0\.001 s did not converge"):
        simulate(CraneParams(), prof, t_end=1.0, dt=1e-3, max_iter=1)
    # absurd steps (simulate refuses them, see test_simulate_refuses_a_step_that_cannot_resolve_the_model): the
    # compiled loop either stops with a failure status or returns finite numbers; never NaN
    done, steps, status, _, _ = _kernel_run(CraneParams(), prof, 24.0, 2.0, 1.2)
    assert done < steps and status == STATUS_NOT_CONVERGED
    for dt in (0.5, 1.0, 2.0, 4.0):
        for theta0 in (0.0, 1.2, 1.5):
            done, steps, status, y, ddy = _kernel_run(CraneParams(), prof, 24.0, dt, theta0)
            assert status in (0, STATUS_NOT_CONVERGED, STATUS_NON_FINITE)
            assert np.all(np.isfinite(y)) and np.all(np.isfinite(ddy))


def test_simulate_refuses_a_step_that_cannot_resolve_the_model():
    # dt = 5 s used to return a peak swing 58 % wrong without a word (Newmark is unconditionally stable)
    prof = TrapezoidalProfile(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)
    p = CraneParams()
    for run in (simulate, paper_simulate):
        with pytest.raises(ValueError, match=r"\.dt = 5\.0 is outside the allowed range \(0, 0\.0373769\] s: it "
                                             r"does not resolve the swing period 2 pi sqrt\(l_p/g\) = 4\.789 s"):
            run(p, prof, t_end=30.0, dt=5.0)
    stiff = p.replace(youngs_modulus=100 * p.youngs_modulus)
    with pytest.raises(ValueError, match=r"simulate\.dt = 0\.02 .* does not resolve the first beam mode period "
                                         r"2 pi/omega_1 = 0\.03738 s \("):
        simulate(stiff, StationaryProfile(14.25), t_end=1.0, dt=0.02)
    # the defaults and the env's step pass; the cabin's 36 Hz mode is not required to be resolved
    assert simulate(p, StationaryProfile(14.25), t_end=0.1).dt == pytest.approx(1e-3)
    r = simulate(p, StationaryProfile(14.25), t_end=0.1, dt=0.02)
    assert r.dt == pytest.approx(0.02) and 0.02 > 0.1 * 2 * math.pi / p.cabin_frequency
    for bad in (dict(t_end=0.0), dict(t_end=float("nan")), dict(initial_swing_angle=1.6), dict(max_iter=0),
                dict(initial_state="rest")):
        name = next(iter(bad))
        with pytest.raises(ValueError, match=f"simulate.{name}"):
            simulate(p, StationaryProfile(14.25), **{"t_end": 0.1, **bad})


def test_simulate_from_an_arbitrary_initial_state_rings_down_as_the_closed_form():
    # Bare beam (no masses to speak of), first mode displaced by 1 mm and released: q_1(t) =
    # a e^{-xi w t} (cos w_d t + xi / sqrt(1 - xi^2) sin w_d t); the other modes stay at rest.
    xi = 0.02
    p = CraneParams(trolley_mass=1e-9, payload_mass=0.0, cabin_mass=0.0, damping_ratio=xi, load_share=1.0,
                    n_modes=3)
    m = p.n_modes + 2
    y0 = np.zeros(m)
    y0[0] = 1e-3
    r = simulate(p, StationaryProfile(0.0), t_end=1.0, dt=1e-4, initial_y=y0)
    w = (math.pi / p.beam_length) ** 2 * math.sqrt(p.youngs_modulus * p.beam_inertia / (p.beam_density * p.beam_area))
    wd = w * math.sqrt(1 - xi * xi)
    expected = 1e-3 * np.exp(-xi * w * r.t) * (np.cos(wd * r.t) + xi / math.sqrt(1 - xi * xi) * np.sin(wd * r.t))
    assert np.abs(r.modal_coordinates[:, 0] - expected).max() < 2e-3 * 1e-3
    assert np.abs(r.modal_coordinates[:, 1:]).max() < 1e-12
    # an initial rate instead: q_1(t) = (v / w_d) e^{-xi w t} sin w_d t
    dy0 = np.zeros(m)
    dy0[0] = 0.05
    r = simulate(p, StationaryProfile(0.0), t_end=1.0, dt=1e-4, initial_y=np.zeros(m), initial_dy=dy0)
    expected = 0.05 / wd * np.exp(-xi * w * r.t) * np.sin(wd * r.t)
    assert np.abs(r.modal_coordinates[:, 0] - expected).max() < 2e-3 * np.abs(expected).max()
    with pytest.raises(ValueError, match="initial_y must have N \\+ 2 = 5 entries"):
        simulate(p, StationaryProfile(0.0), t_end=0.1, initial_y=np.zeros(3))
    with pytest.raises(ValueError, match="initial_dy must be finite"):
        simulate(p, StationaryProfile(0.0), t_end=0.1, initial_dy=np.full(m, np.nan))
    with pytest.raises(ValueError, match="swing angle"):
        simulate(p, StationaryProfile(0.0), t_end=0.1, initial_y=np.r_[np.zeros(3), 2.0, 0.0])
