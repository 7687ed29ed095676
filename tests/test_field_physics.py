"""Physics of hoisting and of a horizontal force on the payload (``simulate(hoist=..., payload_force=...)``).

Every expected value comes from a closed form or from an independent solver, never from the code's own output:

* energy: E(t) - E(0) of :func:`crane_env.physics.equations.energy` equals the work of the hoist, int Q_l l' dt,
  and of the force, with the hoist's generalised force Q_l derived here (below) and evaluated on the simulated
  histories;
* the adiabatic invariant of a slowly hoisted pendulum: amplitude proportional to l^(-3/4);
* a constant force: the pendulum in the tilted gravity (g, f), equilibrium angle atan(F / (m_p g));
* the coupled crane while hoisting under a force: an independent Newton-Euler formulation with a dense mass matrix
  written in this file (``hoisting_crane_ode``), integrated by scipy's DOP853 at rtol 1e-11;
* constant length and zero force: bit for bit the results without the arguments.

The hoist's generalised force.  With the trolley parked at x_c, the payload (on the girder: M_p = load_share m_p)
is at (x_c + l sin th, w_c + l cos th), z down, w_c = phi.q the beam's deflection under the trolley, u_c = phi.q'
its rate.  L = T - V with T_p = M_p/2 [(l' sin th + l cos th th')^2 + (u_c + l' cos th - l sin th th')^2] and
V_p = -M_p g (w_c + l cos th) gives dL/dl' = M_p (l' + u_c cos th) and dL/dl = M_p (l th'^2 - u_c sin th th' +
g cos th), so the force the hoist must exert along l (the rope's constraint force) is

    Q_l = d/dt dL/dl' - dL/dl - Q_l,ext = M_p (l'' - l th'^2 + (u - g) cos th) - F_g sin th,   u = phi.q'',

where F_g sin th is the l-component of the horizontal force F_g on the girder's payload share.  Since R_th has the
force as f = F / m_p (m_p the whole payload), the girder's share of the force is F_g = M_p f = load_share F.  The
energy then changes as dE/dt = Q_l l' + F_g x_p' (x_p = x_c + l sin th the payload's horizontal position).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from crane_env import ConstantSpeedProfile, CraneParams, StationaryProfile, TrapezoidalProfile, simulate
from crane_env.physics.equations import energy, midspan_shape

# ------------------------------------------------------------------------------------------------------------
# Independent reference: Newton-Euler equations of the crane with a prescribed rope length l(t) and a horizontal
# force F(t) on the payload, written here from scratch with a dense mass matrix.
#
# Payload (whole mass m_p) at (x_c + l sin th, w(x_c) + l cos th); its tangential balance along (cos th, -sin th):
#   l th'' + 2 l' th' + a_c cos th - u sin th = (F / m_p) cos th - g sin th,    u = d^2/dt^2 w(x_c(t), t).
# Beam (modal): M_b q'' + C q' + K q = phi F_t + d F_d, with the vertical force under the trolley
#   F_t = M_c (g - u) + M_p (g - z_p''),  z_p'' = u + l'' cos th - 2 l' th' sin th - l (sin th th'' + cos th th'^2)
# (the payload's vertical balance: the rope's vertical pull is M_p (g - z_p''); F is horizontal and does not load
# the beam directly), M_c, M_p the girder shares.  Cabin: m_d (d.q'' + r'') = m_d g - k_d r - c_d r'.
# ------------------------------------------------------------------------------------------------------------


class HoistingCrane:
    """The reference equations for one CraneParams: ``accelerations`` solves the dense mass-matrix system."""

    def __init__(self, p: CraneParams):
        self.p = p
        n = p.n_modes
        self.n = n
        self.k = np.arange(1, n + 1) * math.pi / p.beam_length
        self.mb = p.beam_density * p.beam_area * p.beam_length / 2.0
        self.kq = p.youngs_modulus * p.beam_inertia * self.k**4 * p.beam_length / 2.0
        self.cq = 2.0 * p.damping_ratio * np.sqrt(self.kq / self.mb) * self.mb
        self.mc = p.load_share * p.trolley_mass
        self.mp = p.load_share * p.payload_mass
        self.d = np.sin(self.k * p.cabin_position)

    def accelerations(self, x, v, a, lp, lpd, lpdd, force, y, dy):
        """ddy = [q'', th'', r''] at the state (y, dy), trolley (x, v, a), rope (l, l', l'') and force F [N]."""
        p, n, k = self.p, self.n, self.k
        m = n + 2
        g, mc, mp, md = p.gravity, self.mc, self.mp, p.cabin_mass
        q, th, r = y[:n], y[n], y[n + 1]
        qd, thd, rd = dy[:n], dy[n], dy[n + 1]
        phi = np.sin(k * x)
        dphi = k * np.cos(k * x)
        ddphi = -k * k * phi
        conv = 2.0 * v * (dphi @ qd) + (a * dphi + v * v * ddphi) @ q  # u = phi.q'' + conv
        st, ct = math.sin(th), math.cos(th)
        f = force / p.payload_mass if p.payload_mass > 0.0 else 0.0
        mass = np.zeros((m, m))
        rhs = np.zeros(m)
        # beam rows: M_b q'' - phi F_t = -C q' - K q + d F_d, F_t's q'' and th'' parts moved to the left
        mass[:n, :n] = self.mb * np.eye(n) + (mc + mp) * np.outer(phi, phi)
        mass[:n, n] = -mp * lp * st * phi
        rhs[:n] = -self.cq * qd - self.kq * q + phi * ((mc + mp) * (g - conv)
                                                       + mp * (-lpdd * ct + 2.0 * lpd * thd * st + lp * ct * thd**2))
        # swing row: l th'' - sin th phi.q'' = -2 l' th' - a_c cos th - (g - conv) sin th + f cos th
        mass[n, :n] = -st * phi
        mass[n, n] = lp
        rhs[n] = -2.0 * lpd * thd - a * ct - (g - conv) * st + f * ct
        if md > 0.0:
            fd = p.cabin_stiffness * r + p.cabin_damping * rd
            rhs[:n] += self.d * fd
            mass[n + 1, :n] = self.d
            mass[n + 1, n + 1] = 1.0
            rhs[n + 1] = g - fd / md
        else:
            mass[n + 1, n + 1] = 1.0
        return np.linalg.solve(mass, rhs)


def hoisting_crane_ode(model: HoistingCrane, trolley, hoist, payload_force, ta: float, tb: float):
    """z' = f(t, z), z = [y, y'], on a segment [ta, tb] over which the trolley's and the rope's accelerations
    are constant (their profiles' values at the midpoint); positions and rates from the segment's start."""
    m = model.n + 2
    tm = 0.5 * (ta + tb)
    a, x0, v0 = float(trolley.acceleration(tm)), float(trolley.position(ta)), float(trolley.velocity(ta))
    ldd, l0, ld0 = float(hoist.acceleration(tm)), float(hoist.position(ta)), float(hoist.velocity(ta))

    def f(t, z):
        tau = t - ta
        x, v = x0 + v0 * tau + 0.5 * a * tau * tau, v0 + a * tau
        lp, lpd = l0 + ld0 * tau + 0.5 * ldd * tau * tau, ld0 + ldd * tau
        return np.concatenate([z[m:], model.accelerations(x, v, a, lp, lpd, ldd, payload_force(t), z[:m], z[m:])])

    return f


def solve_hoisting_reference(p, trolley, hoist, payload_force, corners, z0, t_eval, rtol=1e-11, atol=1e-15):
    """DOP853, segment by segment between the corners of both profiles; the states at t_eval."""
    model = HoistingCrane(p)
    states = np.empty((len(t_eval), len(z0)))
    z = np.array(z0, dtype=float)
    for ta, tb in zip(corners[:-1], corners[1:]):
        f = hoisting_crane_ode(model, trolley, hoist, payload_force, ta, tb)
        sol = solve_ivp(f, (ta, tb), z, method="DOP853", rtol=rtol, atol=atol, dense_output=True)
        assert sol.success, sol.message
        sel = (t_eval >= ta - 1e-12) & (t_eval <= tb + 1e-12)
        states[sel] = sol.sol(t_eval[sel]).T
        z = sol.y[:, -1]
    return states


# ============================================================================================================
# Energy: E(t) - E(0) = work of the hoist and of the force
# ============================================================================================================
PARKED_AT = 10.0
# lowers the payload by 4 m: corners at 0, 1, 10, 11 s, on every grid used here
LOWER_4M = TrapezoidalProfile(start=5.7, end=9.7, v_max=0.4, accel_time=1.0)


def energy_balance(p: CraneParams, dt: float, hoist, force: float, t_end: float = 12.0, theta0: float = 0.1,
                   drop_beam_term: bool = False):
    """Run the parked crane and return (E - E0 - W, W, t) at every 4 ms, W the work of the hoist and the force
    from the simulated histories (see the module docstring for Q_l).  ``drop_beam_term``: leave u = phi.q'' out
    of Q_l (to show that the balance sees it)."""
    model = HoistingCrane(p)
    n = p.n_modes
    r = simulate(p, StationaryProfile(PARKED_AT), t_end=t_end, dt=dt, initial_swing_angle=theta0, hoist=hoist,
                 payload_force=None if force == 0.0 else (lambda t: force))
    mp, g = p.girder_payload_mass, p.gravity
    f_girder = mp * force / p.payload_mass  # the girder's share of the force
    phi = np.sin(model.k * PARKED_AT)
    th, thd = r.swing_angle, r.swing_rate
    lp, lpd = r.rope_length, r.rope_rate
    ldd_seg = r.rope_acceleration[:-1]  # l'' over step k (t_k -> t_k+1)
    u_right = r.ddy[:, :n] @ phi  # after a corner of the hoist, the acceleration is that of the new segment ...
    u_left = u_right.copy()
    for j in np.nonzero(np.diff(ldd_seg) != 0.0)[0] + 1:  # ... so the left limit there is solved independently
        u_left[j] = phi @ model.accelerations(PARKED_AT, 0.0, 0.0, lp[j], lpd[j], ldd_seg[j - 1], force, r.y[j],
                                              r.dy[j])[:n]
    if drop_beam_term:
        u_right = u_left = np.zeros_like(u_right)

    def hoist_power(ldd, u, sl):
        q_l = mp * (ldd - lp[sl] * thd[sl] ** 2 + (u[sl] - g) * np.cos(th[sl])) - f_girder * np.sin(th[sl])
        return q_l * lpd[sl]

    power_start = hoist_power(ldd_seg, u_right, slice(0, -1))
    power_end = hoist_power(ldd_seg, u_left, slice(1, None))
    work = np.concatenate([[0.0], np.cumsum(0.5 * dt * (power_start + power_end))])
    work += f_girder * (r.payload_position - r.payload_position[0])
    stride = int(round(4e-3 / dt))
    e = np.array([energy(p, PARKED_AT, 0.0, r.y[k], r.dy[k], rope_length=lp[k], rope_rate=lpd[k])
                  for k in range(0, len(r.t), stride)])
    return e - e[0] - work[::stride], work[::stride], r.t[::stride]


UNDAMPED = CraneParams(damping_ratio=0.0, cabin_damping=0.0)
SWING_ENERGY = UNDAMPED.girder_payload_mass * UNDAMPED.gravity * UNDAMPED.rope_length * (1 - math.cos(0.1))


@pytest.mark.parametrize("hoist, force", [(LOWER_4M, 0.0), (None, 0.05 * 20000.0 * 9.81),
                                          (LOWER_4M, 0.05 * 20000.0 * 9.81)],
                         ids=["hoist", "force", "hoist+force"])
def test_energy_changes_by_the_work_of_hoist_and_force(hoist, force):
    # Trolley parked, no damping, payload released from 0.1 rad (swing energy 2.8 kJ).  Measured mismatch at
    # dt = 2 ms / 1 ms: hoist 4.8e-3 / 1.2e-3 J (ratio 3.94), force 5.2e-6 / 1.4e-6 J (3.77), both 1.3e-3 /
    # 3.3e-4 J (4.00), against a work of 393 kJ (lowering 4 m: about -M_p g 4 m) and 2.8 kJ (the force).
    mismatch = []
    for dt in (2e-3, 1e-3):
        err, work, _ = energy_balance(UNDAMPED, dt, hoist, force)
        mismatch.append(np.abs(err).max())
    assert np.abs(work).max() > 0.5 * SWING_ENERGY  # the work is not negligible ...
    assert mismatch[1] < 1e-6 * SWING_ENERGY  # ... and the balance closes to < 3 mJ
    assert 3.5 < mismatch[0] / mismatch[1] < 4.6, mismatch  # Newmark's second order: the balance is exact
    if hoist is not None:
        # the balance sees the beam: without the trolley's vertical acceleration u in Q_l it misses by ~50 J
        err, _, _ = energy_balance(UNDAMPED, 1e-3, hoist, force, drop_beam_term=True)
        assert np.abs(err).max() > 1e4 * mismatch[1]


# ============================================================================================================
# Adiabatic invariant of the slowly hoisted pendulum
# ============================================================================================================
def swing_amplitude(r) -> np.ndarray:
    """Amplitude [rad] of a rigid pendulum of the current length with the current (theta, theta'): from its
    energy per mass e = l^2 th'^2 / 2 + g l (1 - cos th) = g l (1 - cos amplitude).  Constant along a free swing
    of any amplitude (unlike max |theta| it needs no turning point, unlike sqrt(th^2 + (th'/omega)^2) it has no
    th^4 ripple)."""
    g, lp = r.params.gravity, r.rope_length
    e = 0.5 * lp**2 * r.swing_rate**2 + g * lp * (1.0 - np.cos(r.swing_angle))
    return np.arccos(1.0 - e / (g * lp))


@pytest.mark.parametrize("l0, l1", [(5.7, 11.4), (11.4, 5.7)], ids=["lowering", "lifting"])
def test_slow_hoisting_keeps_the_adiabatic_invariant(l0, l1):
    # J = E / omega ~ l^(3/2) amplitude^2 is conserved when l changes slowly against the swing: amplitude ~
    # l^(-3/4).  Here (l'/l) / omega <= 0.003: 0.02 m/s for 285 s after 10-s ramps.  Measured deviation from the
    # law: -3.5e-6 (lowering), -3.4e-5 (lifting); the test allows 0.2 % (the brief: 2 %), which a coefficient of
    # l' th' in R_th off by 0.006 from 2 would already exceed (amplitude ~ l^(1/4 - c/2)).
    theta0 = 0.02
    hoist = TrapezoidalProfile(start=l0, end=l1, v_max=0.02, accel_time=10.0)
    r = simulate(CraneParams(rope_length=l0), StationaryProfile(14.25), t_end=hoist.duration + 30.0, dt=0.01,
                 initial_swing_angle=theta0, hoist=hoist)
    amplitude = swing_amplitude(r)
    assert amplitude[0] == pytest.approx(theta0, rel=1e-12)
    after = r.t > hoist.duration
    assert np.all(r.rope_length[after] == l1)
    assert np.ptp(amplitude[after]) < 1e-4 * theta0  # the estimator is steady once the hoist stops
    expected = (l1 / l0) ** -0.75
    assert amplitude[after].mean() / theta0 == pytest.approx(expected, rel=2e-3)
    # the swing does change (by 2^(-/+ 3/4) = 0.59 / 1.68): the law is not passed by a constant amplitude
    assert abs(np.abs(r.swing_angle[after]).max() / theta0 - 1.0) > 0.3


# ============================================================================================================
# Constant rope length and zero force change nothing, bit for bit
# ============================================================================================================
@pytest.mark.parametrize("nonlinear", [True, False])
def test_constant_length_and_zero_force_are_bit_for_bit_the_defaults(nonlinear):
    p = CraneParams(nonlinear=nonlinear)
    move = TrapezoidalProfile(start=8.0, end=8.375, v_max=0.5, accel_time=0.5)
    kw = dict(t_end=1.5, dt=1e-3, initial_swing_angle=0.1)
    base = simulate(p, move, **kw)
    fields = [name for name, value in vars(base).items() if isinstance(value, np.ndarray)]
    assert {"y", "dy", "ddy", "swing_angle", "midspan_deflection", "cabin_acceleration"} <= set(fields)
    variants = [dict(hoist=ConstantSpeedProfile(p.rope_length, 0.0)), dict(hoist=StationaryProfile(p.rope_length)),
                dict(payload_force=lambda t: 0.0),
                dict(hoist=ConstantSpeedProfile(p.rope_length, 0.0), payload_force=lambda t: 0.0)]
    for extra in variants:
        r = simulate(p, move, **kw, **extra)
        for name in fields:
            assert np.array_equal(getattr(r, name), getattr(base, name)), (extra, name)
    assert np.all(base.rope_length == p.rope_length) and not np.any(base.rope_rate)
    assert not np.any(base.rope_acceleration) and not np.any(base.payload_force)
    # a zero force on a massless payload is allowed too (and changes nothing)
    light = p.replace(payload_mass=0.0)
    np.testing.assert_array_equal(simulate(light, move, **kw, payload_force=lambda t: 0.0).y,
                                  simulate(light, move, **kw).y)
    # ... and the comparison is sensitive: a 1 N force or a 1 um/s hoist do change the results
    assert not np.array_equal(simulate(p, move, **kw, payload_force=lambda t: 1.0).y, base.y)
    assert not np.array_equal(simulate(p, move, **kw, hoist=ConstantSpeedProfile(p.rope_length, 1e-6)).y, base.y)


# ============================================================================================================
# Hoisting under a force while the trolley moves, against the independent equations
# ============================================================================================================
def test_hoisting_under_a_force_agrees_with_independent_equations_at_second_order():
    # The trolley moves 0.375 m (corners 0, 0.5, 0.75, 1.25 s) while the payload is lifted 0.5 m at up to
    # 2 m/s^2 (corners 0, 0.25, 1.0, 1.25 s: on every grid) under F = 4 kN sin(4 t), from a 0.2-rad swing.
    # Measured errors at dt = 2 / 1 / 0.5 ms: swing 1.30e-7 / 3.25e-8 / 8.14e-9 rad, midspan 7.8e-6 / 2.1e-6 /
    # 5.2e-7 m (of 4.8 cm; the hoist's 20-kN load steps ring the beam), ratios 3.8 .. 4.0.
    p = CraneParams(n_modes=3)
    n = p.n_modes
    trolley = TrapezoidalProfile(start=8.0, end=8.375, v_max=0.5, accel_time=0.5)
    hoist = TrapezoidalProfile(start=5.7, end=5.2, v_max=0.5, accel_time=0.25)

    def force(t):
        return 4000.0 * math.sin(4.0 * t)

    corners = [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5]
    kw = dict(t_end=1.5, hoist=hoist, payload_force=force, initial_swing_angle=0.2)
    t_grid = np.arange(751) * 2e-3
    first = simulate(p, trolley, dt=2e-3, **kw)
    states = solve_hoisting_reference(p, trolley, hoist, force, corners, np.concatenate([first.y[0], first.dy[0]]),
                                      t_grid)
    th_ref = states[:, n]
    w_ref = states[:, :n] @ midspan_shape(n)
    # hoist and force matter: without them the swing differs by ~0.02 rad and the midspan by ~8 mm
    plain = simulate(p, trolley, t_end=1.5, dt=2e-3, initial_swing_angle=0.2)
    assert np.abs(plain.swing_angle - th_ref).max() > 0.01
    assert np.abs(plain.midspan_deflection - w_ref).max() > 4e-3
    e_th, e_w = [], []
    for dt in (2e-3, 1e-3, 5e-4):
        r = first if dt == 2e-3 else simulate(p, trolley, dt=dt, **kw)
        s = int(round(2e-3 / dt))
        np.testing.assert_allclose(r.t[::s], t_grid, atol=1e-12)
        e_th.append(np.abs(r.swing_angle[::s] - th_ref).max())
        e_w.append(np.abs(r.midspan_deflection[::s] - w_ref).max())
    for e in (e_th, e_w):
        ratios = np.array(e[:-1]) / np.array(e[1:])
        assert np.all((ratios > 3.3) & (ratios < 4.7)), (e, ratios)
    assert e_th[1] < 1e-7  # dt = 1 ms: swing error < 1e-7 rad (of 0.2 rad)
    assert e_w[1] < 5e-6   # midspan error < 5 um (of 4.8 cm)


# ============================================================================================================
# A constant horizontal force: the pendulum in the tilted gravity (g, F / m_p)
# ============================================================================================================
def test_constant_force_holds_the_payload_at_the_static_angle():
    # l th'' = f cos th - g sin th = -sqrt(g^2 + f^2) sin(th - th_s), th_s = atan(F / (m_p g)), m_p the whole payload
    # (the force acts on the payload; the girder's share load_share does not enter the angle).
    p = CraneParams()
    force = 0.1 * p.payload_mass * p.gravity
    th_s = math.atan(force / (p.payload_mass * p.gravity))
    # started at th_s at rest it stays (the rope's vertical pull is still M_p g, so the static beam is static too)
    r = simulate(p, StationaryProfile(14.25), t_end=10.0, dt=1e-3, initial_swing_angle=th_s,
                 payload_force=lambda t: force)
    assert np.abs(r.swing_angle - th_s).max() < 1e-12
    assert np.abs(r.midspan_deflection - r.midspan_deflection[0]).max() < 1e-12
    # started hanging at 0 it swings about th_s with amplitude th_s (0 .. 2 th_s), with the pendulum's period in
    # g_eff = sqrt(g^2 + f^2): 4 sqrt(l / g_eff) K(sin^2(th_s / 2)).  Measured on the flexible beam: centre
    # (max + min) / 2 off by -4.4e-5 th_s, time mean over 4 whole periods by 9e-6 th_s, period by 5.5e-5.
    g_eff = math.hypot(p.gravity, force / p.payload_mass)
    period = 4.0 * math.sqrt(p.rope_length / g_eff) * ellipk(math.sin(th_s / 2) ** 2)
    r = simulate(p, StationaryProfile(14.25), t_end=5 * period + 0.5, dt=1e-3, payload_force=lambda t: force)
    th, t = r.swing_angle, r.t
    assert 0.5 * (th.max() + th.min()) == pytest.approx(th_s, rel=1e-3)
    assert th.max() == pytest.approx(2.0 * th_s, rel=1e-3)
    assert th.min() > -1e-9
    rate = r.swing_rate
    peaks = np.nonzero((rate[:-1] > 0) & (rate[1:] <= 0))[0]  # turning points at the far side
    assert len(peaks) >= 5
    whole = slice(peaks[0], peaks[-1] + 1)
    mean = np.trapezoid(th[whole], t[whole]) / (t[peaks[-1]] - t[peaks[0]])
    assert mean == pytest.approx(th_s, rel=1e-3)
    assert np.diff(t[peaks]).mean() == pytest.approx(period, rel=1e-3)


# ============================================================================================================
# Argument checks
# ============================================================================================================
def test_hoist_and_force_arguments_are_validated():
    p = CraneParams()
    parked = StationaryProfile(14.25)
    with pytest.raises(ValueError, match=r"hoist profile starts at 6\.0 m but params\.rope_length = 5\.7 m"):
        simulate(p, parked, t_end=1.0, hoist=TrapezoidalProfile(start=6.0, end=8.0, v_max=0.5, accel_time=1.0))
    for end, shown in ((0.05, r"0\.05 \.\. 5\.7 m"), (120.0, r"5\.7 \.\. 120 m")):
        with pytest.raises(ValueError, match=r"rope length must stay in \[0\.1, 100\] m, got " + shown):
            simulate(p, parked, t_end=60.0, dt=0.02,
                     hoist=TrapezoidalProfile(start=5.7, end=end, v_max=5.0, accel_time=1.0))
    with pytest.raises(ValueError, match=r"payload_force needs payload_mass > 0 kg"):
        simulate(p.replace(payload_mass=0.0), parked, t_end=1.0, payload_force=lambda t: 100.0)
    with pytest.raises(TypeError, match=r"payload_force must be a callable t \[s\] -> F \[N\], got float"):
        simulate(p, parked, t_end=1.0, payload_force=100.0)
    with pytest.raises(ValueError, match=r"payload_force must be finite"):
        simulate(p, parked, t_end=1.0, payload_force=lambda t: math.nan)
    with pytest.raises(TypeError, match=r"hoist must be a profile with position\(t\) and velocity\(t\)"):
        simulate(p, parked, t_end=1.0, hoist=9.7)
    # A rope hoisted so short that dt no longer resolves its swing: on a soft beam (first mode 3.7 s, so dt =
    # 0.1 s resolves the beam and the 5.7-m swing) the 0.2-m pendulum's 0.897-s period needs dt <= 0.0897 s.
    soft = p.replace(youngs_modulus=p.youngs_modulus / 100.0)
    assert simulate(soft, parked, t_end=0.2, dt=0.1).dt == pytest.approx(0.1)
    short = TrapezoidalProfile(start=5.7, end=0.2, v_max=1.0, accel_time=1.0)
    with pytest.raises(ValueError, match=r"simulate\.dt \(at the hoist's shortest rope, 0\.2 m\) = 0\.1 is outside "
                                         r"the allowed range \(0, 0\.0897.*\] s: it does not resolve the swing period"):
        simulate(soft, parked, t_end=10.0, dt=0.1, hoist=short)
