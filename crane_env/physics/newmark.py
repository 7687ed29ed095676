"""The Newmark-beta method for second-order systems ``R(t, y, y', y'') = 0``, generic over the model.

Newmark's update, for a step ``dt`` from (y_n, v_n, a_n) to the unknown acceleration a_{n+1}::

    y_{n+1} = y_n + dt v_n + dt^2 [(1/2 - beta) a_n + beta a_{n+1}]
    v_{n+1} = v_n + dt [(1 - gamma) a_n + gamma a_{n+1}]

and a_{n+1} solves the equations of motion at t_{n+1}.  For a nonlinear system that is a nonlinear equation in
a_{n+1}; it is solved by Newton's method with the effective matrix ``dR/da = M + gamma dt C_t + beta dt^2 K_t``
(mass, tangent damping and tangent stiffness), iterated until the correction is below a tolerance.  A step that
does not converge raises :class:`NewmarkConvergenceError`; it never returns a silent result.

Presets (Hughes, *The Finite Element Method*, ch. 9):

========================  =====  =====  =======================================================
name                      gamma  beta   properties
========================  =====  =====  =======================================================
average acceleration      1/2    1/4    2nd order, unconditionally stable, no numerical damping
linear acceleration       1/2    1/6    2nd order, stable for omega dt <= 2 sqrt(3)
central difference        1/2    0      2nd order, explicit, stable for omega dt <= 2
========================  =====  =====  =======================================================

Unconditional stability needs ``gamma >= 1/2`` and ``beta >= (gamma + 1/2)^2 / 4`` (the square is missing in the
paper's eq. 18).  ``gamma > 1/2`` adds numerical damping and drops the order to one.

The compiled crane kernel in :mod:`crane_env.physics.equations` uses the predictor/corrector helpers below, with a Newton
solve specialised to the crane's matrix structure; :class:`Newmark` is the plain-numpy reference for any model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import checks
from ._jit import cached_njit

__all__ = ["Newmark", "NewmarkConvergenceError", "SecondOrderSystem", "newmark_correct", "newmark_predict"]


class NewmarkConvergenceError(RuntimeError):
    """The Newton iteration of a Newmark step did not converge."""


class SecondOrderSystem(Protocol):
    """What :class:`Newmark` needs from a model: the residual of its equations of motion.

    ``residual(t, y, dy, ddy) -> R`` with R = 0 on the solution.  Optionally ``jacobians(t, y, dy, ddy) ->
    (dR/dddy, dR/ddy, dR/dy)``; without it Newmark differentiates the residual numerically.
    """

    def residual(self, t: float, y: np.ndarray, dy: np.ndarray, ddy: np.ndarray) -> np.ndarray: ...


@cached_njit(inline="always")
def newmark_predict(y, dy, ddy, dt, beta, gamma, y_pred, dy_pred):
    """The parts of y_{n+1} and v_{n+1} known before a_{n+1}: writes them into ``y_pred`` and ``dy_pred``."""
    c_y = dt * dt * (0.5 - beta)
    c_v = dt * (1.0 - gamma)
    for i in range(y.shape[0]):
        y_pred[i] = y[i] + dt * dy[i] + c_y * ddy[i]
        dy_pred[i] = dy[i] + c_v * ddy[i]


@cached_njit(inline="always")
def newmark_correct(y_pred, dy_pred, ddy_new, dt, beta, gamma, y_out, dy_out):
    """y_{n+1} and v_{n+1} from the predictor and a_{n+1}."""
    c_y = beta * dt * dt
    c_v = gamma * dt
    for i in range(y_pred.shape[0]):
        y_out[i] = y_pred[i] + c_y * ddy_new[i]
        dy_out[i] = dy_pred[i] + c_v * ddy_new[i]


@dataclass(frozen=True)
class Newmark:
    """Newmark-beta time stepping with a Newton solve per step (plain numpy; any :class:`SecondOrderSystem`).

    Attributes:
        gamma, beta: the Newmark parameters (default 1/2, 1/4: average acceleration).
        tol: a step has converged when ``max|delta a| <= tol * (max|a| + accel_scale)``.
        accel_scale: absolute floor of that test, in the units of ddy.
        max_iter: Newton iterations allowed per step before :class:`NewmarkConvergenceError`.
    """

    gamma: float = 0.5
    beta: float = 0.25
    tol: float = 1e-10
    accel_scale: float = 1.0
    max_iter: int = 25

    def __post_init__(self) -> None:
        checks.number("Newmark", "gamma", self.gamma, low=0.5)  # below 1/2 the method is unstable
        checks.number("Newmark", "beta", self.beta, low=0.0, high=0.5)
        checks.positive("Newmark", "tol", self.tol)
        checks.integer("Newmark", "max_iter", self.max_iter, low=1)

    @property
    def order(self) -> int:
        """Order of accuracy: 2 for gamma = 1/2, else 1."""
        return 2 if abs(self.gamma - 0.5) < 1e-12 else 1

    @property
    def unconditionally_stable(self) -> bool:
        return self.gamma >= 0.5 and self.beta >= 0.25 * (self.gamma + 0.5) ** 2 - 1e-15

    # ---------------------------------------------------------------------------------------------------------
    def _dR_dddy_total(self, model, t, y, dy, ddy, dt) -> np.ndarray:
        """dR/da_{n+1} along the Newmark path: M + gamma dt C + beta dt^2 K."""
        jac = getattr(model, "jacobians", None)
        if jac is not None:
            m, c, k = jac(t, y, dy, ddy)
            return m + self.gamma * dt * c + self.beta * dt * dt * k
        n = y.shape[0]
        out = np.empty((n, n))
        r0 = model.residual(t, y, dy, ddy)
        for j in range(n):
            h = 1e-7 * max(1.0, abs(ddy[j]))
            e = np.zeros(n)
            e[j] = h
            r1 = model.residual(t, y + self.beta * dt * dt * e, dy + self.gamma * dt * e, ddy + e)
            out[:, j] = (r1 - r0) / h
        return out

    def initial_acceleration(self, model, t: float, y: np.ndarray, dy: np.ndarray,
                             ddy_guess: np.ndarray | None = None) -> np.ndarray:
        """The acceleration that satisfies the equations of motion at (t, y, dy): solves R(t, y, dy, a) = 0."""
        a = np.zeros_like(y) if ddy_guess is None else np.array(ddy_guess, dtype=float)
        for _ in range(self.max_iter):
            r = model.residual(t, y, dy, a)
            jac = self._dR_dddy_total(model, t, y, dy, a, 0.0)
            da = np.linalg.solve(jac, -r)
            a = a + da
            if np.max(np.abs(da)) <= self.tol * (np.max(np.abs(a)) + self.accel_scale):
                return a
        raise NewmarkConvergenceError(f"initial acceleration did not converge in {self.max_iter} iterations")

    def step(self, model, t: float, y: np.ndarray, dy: np.ndarray, ddy: np.ndarray, dt: float):
        """One step from t to t + dt.  Returns (y, dy, ddy, iterations)."""
        checks.positive("Newmark.step", "dt", dt, unit="s")
        y_pred = y + dt * dy + dt * dt * (0.5 - self.beta) * ddy
        dy_pred = dy + dt * (1.0 - self.gamma) * ddy
        a = np.array(ddy, dtype=float)
        t1 = t + dt
        for it in range(1, self.max_iter + 1):
            y1 = y_pred + self.beta * dt * dt * a
            dy1 = dy_pred + self.gamma * dt * a
            r = model.residual(t1, y1, dy1, a)
            jac = self._dR_dddy_total(model, t1, y1, dy1, a, dt)
            da = np.linalg.solve(jac, -r)
            a = a + da
            if not np.all(np.isfinite(a)):
                raise NewmarkConvergenceError(f"non-finite acceleration at t = {t1:.6g} s")
            if np.max(np.abs(da)) <= self.tol * (np.max(np.abs(a)) + self.accel_scale):
                return y_pred + self.beta * dt * dt * a, dy_pred + self.gamma * dt * a, a, it
        raise NewmarkConvergenceError(
            f"Newmark step at t = {t1:.6g} s did not converge in {self.max_iter} iterations"
        )

    def integrate(self, model, t0: float, y0, dy0, dt: float, n_steps: int,
                  callback: Callable | None = None):
        """Integrate ``n_steps`` steps from (t0, y0, dy0); returns arrays t, y, dy, ddy with n_steps + 1 rows."""
        y = np.array(y0, dtype=float)
        dy = np.array(dy0, dtype=float)
        ddy = self.initial_acceleration(model, t0, y, dy)
        n = y.shape[0]
        ts = t0 + dt * np.arange(n_steps + 1)
        ys = np.empty((n_steps + 1, n))
        dys = np.empty_like(ys)
        ddys = np.empty_like(ys)
        ys[0], dys[0], ddys[0] = y, dy, ddy
        for k in range(n_steps):
            y, dy, ddy, _ = self.step(model, ts[k], y, dy, ddy, dt)
            ys[k + 1], dys[k + 1], ddys[k + 1] = y, dy, ddy
            if callback is not None:
                callback(k + 1, ts[k + 1], y, dy, ddy)
        return ts, ys, dys, ddys
