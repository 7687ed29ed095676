"""The generic Newmark-beta integrator (crane_env.physics.newmark.Newmark) on systems with exact solutions, its argument
validation, and the compiled crane kernel against the generic integrator on the same equations."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from crane_env import CraneParams, Newmark, NewmarkConvergenceError, TrapezoidalProfile, simulate
from crane_env.physics.equations import eom_residual
from helpers import packed_once


# ------------------------------------------------------------------------------------------------------------
# Test systems
# ------------------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Oscillator:
    """y'' + 2 zeta w y' + w^2 y = 0, residual only (Newmark differentiates it numerically)."""

    omega: float
    zeta: float = 0.0

    def residual(self, t, y, dy, ddy):
        return ddy + 2 * self.zeta * self.omega * dy + self.omega**2 * y

    def exact(self, t, y0=1.0):
        w, z = self.omega, self.zeta
        wd = w * math.sqrt(1 - z * z)
        return y0 * np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))


class OscillatorWithJacobians(Oscillator):
    """The same, with the analytic (M, C, K)."""

    def jacobians(self, t, y, dy, ddy):
        n = y.shape[0]
        return np.eye(n), 2 * self.zeta * self.omega * np.eye(n), self.omega**2 * np.eye(n)


@dataclasses.dataclass
class Pendulum:
    """th'' + (g / l) sin th = 0, residual only (Newmark differentiates it numerically)."""

    w2: float = 9.81 / 5.7

    def residual(self, t, y, dy, ddy):
        return ddy + self.w2 * np.sin(y)


def max_error(newmark, model, dt, t_end, y0=1.0, exact=None):
    n = int(round(t_end / dt))
    t, y, _, _ = newmark.integrate(model, 0.0, np.array([y0]), np.array([0.0]), dt, n)
    return np.abs(y[:, 0] - exact(t)).max()


def amplitude(model, y, dy):
    return np.sqrt(y**2 + (dy / model.omega) ** 2)


# ------------------------------------------------------------------------------------------------------------
# Accuracy: order 2 for gamma = 1/2, order 1 above
# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("zeta", [0.0, 0.05])
@pytest.mark.parametrize("with_jacobians", [True, False])
def test_second_order_on_sdof_oscillator(zeta, with_jacobians):
    osc = (OscillatorWithJacobians if with_jacobians else Oscillator)(omega=2 * math.pi, zeta=zeta)
    nm = Newmark()
    errs = [max_error(nm, osc, dt, 5.0, exact=osc.exact) for dt in (0.02, 0.01, 0.005)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 3.8) & (ratios < 4.2)), (errs, ratios)
    # expected size: phase error (w dt)^2 / 12 per radian over 5 periods: 2 pi * 5 * (w dt)^2 / 12
    assert errs[1] < 1.2 * 2 * math.pi * 5 * (2 * math.pi * 0.01) ** 2 / 12
    assert nm.order == 2


def test_gamma_above_half_is_first_order_and_damps():
    osc = Oscillator(omega=2 * math.pi)
    nm = Newmark(gamma=0.6, beta=0.3025)  # beta = (gamma + 1/2)^2 / 4: unconditionally stable
    assert nm.order == 1 and nm.unconditionally_stable
    errs = [max_error(nm, osc, dt, 2.0, exact=osc.exact) for dt in (0.004, 0.002, 0.001)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.2)), (errs, ratios)
    # numerical damping: the amplitude of an undamped oscillator decays
    t, y, dy, _ = nm.integrate(osc, 0.0, np.array([1.0]), np.array([0.0]), 0.05, 200)
    amp = amplitude(osc, y[:, 0], dy[:, 0])
    assert amp[-1] < 0.5 * amp[0]
    assert np.all(np.diff(amp) < 0)


def test_average_acceleration_has_no_numerical_damping_even_for_large_steps():
    osc = Oscillator(omega=1.0)
    for dt in (0.1, 1.0, 10.0):  # w dt up to 10: unconditionally stable, amplitude kept exactly
        t, y, dy, _ = Newmark(tol=1e-14).integrate(osc, 0.0, np.array([1.0]), np.array([0.0]), dt, 500)
        amp = amplitude(osc, y[:, 0], dy[:, 0])
        np.testing.assert_allclose(amp, 1.0, rtol=1e-11)


@pytest.mark.parametrize("wdt", [0.05, 0.2, 0.5, 1.0])
def test_period_elongation(wdt):
    # The average-acceleration step rotates the phase by exactly 2 atan(w dt / 2) per step, so the period grows by
    # T_bar / T = (w dt / 2) / atan(w dt / 2) = 1 + (w dt)^2 / 12 + O((w dt)^4).
    osc = Oscillator(omega=1.0)
    dt = wdt / osc.omega
    _, y, dy, _ = Newmark(tol=1e-14).integrate(osc, 0.0, np.array([1.0]), np.array([0.0]), dt, 400)
    phase = np.unwrap(np.arctan2(-dy[:, 0] / osc.omega, y[:, 0]))
    step = np.polyfit(np.arange(len(phase)), phase, 1)[0]
    assert step == pytest.approx(2 * math.atan(wdt / 2), rel=1e-10)
    elongation = wdt / step - 1
    assert elongation == pytest.approx(wdt**2 / 12, rel=wdt**2 / 5 + 1e-6)


@pytest.mark.parametrize("beta, limit", [(0.0, 2.0), (1.0 / 6.0, 2.0 * math.sqrt(3.0))])
def test_conditionally_stable_presets_have_their_stability_limit(beta, limit):
    nm = Newmark(beta=beta)
    assert not nm.unconditionally_stable
    osc = Oscillator(omega=1.0)
    for wdt, stable in ((0.95 * limit, True), (1.05 * limit, False)):
        _, y, dy, _ = nm.integrate(osc, 0.0, np.array([1.0]), np.array([0.0]), wdt, 300)
        grown = np.abs(y[:, 0]).max()
        assert (grown < 10.0) == stable, (beta, wdt, grown)


def test_nonlinear_pendulum_against_solve_ivp():
    pend = Pendulum()
    theta0 = 1.0
    t_end = 6.0
    ref = solve_ivp(lambda t, z: [z[1], -pend.w2 * math.sin(z[0])], (0, t_end), [theta0, 0.0], method="DOP853",
                    rtol=1e-12, atol=1e-14, dense_output=True)
    errs = []
    iters = []
    for dt in (0.02, 0.01, 0.005):
        n = int(round(t_end / dt))
        nm = Newmark()
        t = 0.0
        y, dy = np.array([theta0]), np.array([0.0])
        ddy = nm.initial_acceleration(pend, 0.0, y, dy)
        assert ddy[0] == pytest.approx(-pend.w2 * math.sin(theta0), rel=1e-12)
        err = 0.0
        for k in range(n):
            y, dy, ddy, it = nm.step(pend, t, y, dy, ddy, dt)
            t = (k + 1) * dt
            iters.append(it)
            err = max(err, abs(y[0] - ref.sol(t)[0]))
        errs.append(err)
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 3.7) & (ratios < 4.3)), (errs, ratios)
    assert errs[-1] < 2e-4
    assert 2 <= max(iters) <= 6  # nonlinear: Newton iterates, and converges fast


# ------------------------------------------------------------------------------------------------------------
# Failures and validation
# ------------------------------------------------------------------------------------------------------------
def test_non_convergence_raises():
    with pytest.raises(NewmarkConvergenceError, match="did not converge in 1 iterations"):
        Newmark(max_iter=1).integrate(Pendulum(), 0.0, np.array([1.0]), np.array([0.0]), 0.1, 10)

    class NaNModel:
        def residual(self, t, y, dy, ddy):
            return ddy + (np.nan if t > 0.25 else 1.0) * y

    with pytest.raises(NewmarkConvergenceError):
        Newmark().integrate(NaNModel(), 0.0, np.array([1.0]), np.array([0.0]), 0.1, 10)

    class NoSolution:  # R = ddy^2 + 1 has no real root
        def residual(self, t, y, dy, ddy):
            return ddy**2 + 1.0

    with pytest.raises(NewmarkConvergenceError, match="initial acceleration"):
        Newmark().initial_acceleration(NoSolution(), 0.0, np.array([0.0]), np.array([0.0]))


@pytest.mark.parametrize("kwargs, field", [
    (dict(gamma=0.4), "gamma"), (dict(gamma=float("nan")), "gamma"), (dict(gamma=float("inf")), "gamma"),
    (dict(beta=-0.1), "beta"), (dict(beta=0.6), "beta"), (dict(beta=float("nan")), "beta"),
    (dict(tol=0.0), "tol"), (dict(tol=-1e-3), "tol"), (dict(tol=float("nan")), "tol"),
    (dict(max_iter=0), "max_iter"),
])
def test_invalid_parameters_raise_value_error(kwargs, field):
    with pytest.raises(ValueError, match=f"Newmark.{field}"):
        Newmark(**kwargs)


@pytest.mark.parametrize("dt", [0.0, -0.01, float("nan"), float("inf")])
def test_invalid_step_raises_value_error(dt):
    with pytest.raises(ValueError, match="dt"):
        Newmark().step(Oscillator(1.0), 0.0, np.array([1.0]), np.array([0.0]), np.array([-1.0]), dt)


def test_stability_classification():
    assert Newmark().unconditionally_stable
    assert Newmark(gamma=0.6, beta=0.3025).unconditionally_stable
    assert not Newmark(gamma=0.6, beta=0.25).unconditionally_stable  # needs beta >= (gamma + 1/2)^2 / 4
    assert not Newmark(beta=1 / 6).unconditionally_stable


# ------------------------------------------------------------------------------------------------------------
# The compiled crane kernel against the generic Newmark on crane_env.physics.equations.eom_residual
# ------------------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class CraneSegment:
    """The crane as a SecondOrderSystem while the trolley moves with constant acceleration ``accel``."""

    params: CraneParams
    profile: object
    accel: float

    def residual(self, t, y, dy, ddy):
        return eom_residual(self.params, float(self.profile.position(t)), float(self.profile.velocity(t)), self.accel,
                        y, dy, ddy)


def test_structured_kernel_matches_generic_newmark_on_the_residual():
    p = CraneParams()
    pc = packed_once(p)
    prof = TrapezoidalProfile(start=8.0, end=8.375, v_max=0.5, accel_time=0.5)
    dt, t_end = 1e-3, 1.5
    r = simulate(p, prof, t_end=t_end, dt=dt, initial_swing_angle=0.2)
    # the same trolley path as simulate: constant acceleration (v(t+dt) - v(t)) / dt over each step
    t = dt * np.arange(r.t.shape[0])
    a_seg = np.diff(prof.velocity(t)) / dt
    nm = Newmark()
    y, dy = r.y[0].copy(), r.dy[0].copy()
    model = CraneSegment(pc, prof, float(a_seg[0]))
    ddy = nm.initial_acceleration(model, 0.0, y, dy)
    ys = [y]
    for k in range(a_seg.shape[0]):
        if k > 0 and a_seg[k] != a_seg[k - 1]:  # the forcing jumps: re-solve the acceleration at the step start
            model = CraneSegment(pc, prof, float(a_seg[k]))
            ddy = nm.initial_acceleration(model, t[k], y, dy, ddy)
        y, dy, ddy, _ = nm.step(model, t[k], y, dy, ddy, dt)
        ys.append(y)
    ys = np.array(ys)
    scale = np.abs(r.y).max(axis=0)
    assert scale[p.n_modes] > 0.1  # a real swing, beam deflection and cabin stretch
    np.testing.assert_allclose(r.y, ys, rtol=0, atol=1e-9 * scale.max())
    np.testing.assert_allclose(r.y[:, -1], ys[:, -1], rtol=0, atol=1e-9 * scale[-1])
