"""Run a prescribed trolley motion through the crane model and return the time histories.

>>> from crane_env import CraneParams, TrapezoidalProfile, simulate
>>> r = simulate(CraneParams(), TrapezoidalProfile(2.25, 26.25, 1.2, 5.0), t_end=30.0, dt=1e-3)
>>> round(r.swing_period_estimate(), 2)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import checks
from ._jit import cached_njit
from .equations import _force_per_mass, initial_acceleration, midspan_shape, newmark_substep, static_state, work_size
from .newmark import NewmarkConvergenceError
from .params import P_NMODES, CraneParams, check_time_step

__all__ = ["SimulationResult", "simulate", "trolley_grid"]


@cached_njit
def simulate_kernel(pk, xs, vs, accs, ls, lds, ldds, fps, dt, beta, gamma, tol, max_iter, y, dy, ddy, out_y, out_dy,
                    out_ddy, out_iters):
    """Run the prescribed trolley motion and rope length: step k moves the trolley from (xs[k], vs[k]) to
    (xs[k+1], vs[k+1]) with the constant acceleration accs[k], and the pendulum length from (ls[k], lds[k]) to
    (ls[k+1], lds[k+1]) with the constant acceleration ldds[k]; fps[k] is the force per payload mass on the payload
    at t_k.  Where accs or ldds changes, the acceleration state is re-solved at the start of the step (the forcing
    is discontinuous there), which keeps Newmark second order.  Returns the number of steps completed (len(accs)
    on success) and writes each step's state into the out arrays (row 0: initial)."""
    n = int(pk[P_NMODES])
    m = n + 2
    work = np.zeros(work_size(n))
    n_steps = accs.shape[0]
    initial_acceleration(pk, xs[0], vs[0], accs[0], ls[0], lds[0], ldds[0], fps[0], y, dy, ddy, work)
    for i in range(m):
        out_y[0, i] = y[i]
        out_dy[0, i] = dy[i]
        out_ddy[0, i] = ddy[i]
    out_iters[0] = 0
    for k in range(n_steps):
        if k > 0 and (abs(accs[k] - accs[k - 1]) > 1e-12 * (abs(accs[k]) + 1e-6)
                      or abs(ldds[k] - ldds[k - 1]) > 1e-12 * (abs(ldds[k]) + 1e-6)):  # a corner of a profile
            initial_acceleration(pk, xs[k], vs[k], accs[k], ls[k], lds[k], ldds[k], fps[k], y, dy, ddy, work)
            for i in range(m):
                out_ddy[k, i] = ddy[i]
        it = newmark_substep(pk, xs[k + 1], vs[k + 1], accs[k], ls[k + 1], lds[k + 1], ldds[k], fps[k + 1], y, dy,
                             ddy, dt, beta, gamma, tol, max_iter, work)
        if it < 0:
            out_iters[k + 1] = it
            return k
        for i in range(m):
            out_y[k + 1, i] = y[i]
            out_dy[k + 1, i] = dy[i]
            out_ddy[k + 1, i] = ddy[i]
        out_iters[k + 1] = it
    return n_steps


@dataclass(frozen=True)
class SimulationResult:
    """Time histories of a simulation, all in SI units, one row per time step (row 0: the initial state).

    Attributes:
        t [s]; trolley_position x_c [m]; trolley_velocity [m/s]; trolley_acceleration [m/s^2];
        swing_angle theta [rad] (+ when the payload is ahead of the trolley); swing_rate [rad/s];
        midspan_deflection w(l_b/2) [m, down, from the unloaded beam]; midspan_velocity [m/s];
        modal_coordinates q [m], shape (steps + 1, N); cabin_displacement [m, down, absolute: w(x_d) + r];
        cabin_relative_displacement r [m, spring stretch, cabin relative to its attachment, incl. the static
        m_d g / k_d]; cabin_acceleration [m/s^2, down, absolute]; newton_iterations per step;
        y, dy, ddy: the full generalised state (q, theta, r);
        rope_length l [m], rope_rate l' [m/s], rope_acceleration l'' [m/s^2]: the pendulum length (constant
        ``params.rope_length`` without ``hoist``); payload_force F [N, +x] on the payload (zero without
        ``payload_force``).
    """

    params: CraneParams
    t: np.ndarray
    trolley_position: np.ndarray
    trolley_velocity: np.ndarray
    trolley_acceleration: np.ndarray
    swing_angle: np.ndarray
    swing_rate: np.ndarray
    midspan_deflection: np.ndarray
    midspan_velocity: np.ndarray
    modal_coordinates: np.ndarray
    cabin_displacement: np.ndarray
    cabin_relative_displacement: np.ndarray
    cabin_acceleration: np.ndarray
    newton_iterations: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    ddy: np.ndarray
    rope_length: np.ndarray
    rope_rate: np.ndarray
    rope_acceleration: np.ndarray
    payload_force: np.ndarray

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def payload_position(self) -> np.ndarray:
        """Horizontal payload position x_c + l sin theta [m]."""
        return self.trolley_position + self.rope_length * np.sin(self.swing_angle)

    def deflection_at(self, x: float) -> np.ndarray:
        """Beam deflection w(x, t) [m, down] at position x."""
        i = self.params.mode_numbers
        return self.modal_coordinates @ np.sin(i * math.pi * x / self.params.beam_length)


def trolley_grid(profile, t_end: float, dt: float):
    """Time grid and the trolley's piecewise-constant-acceleration path on it: (t, x, v, a_segment)."""
    dt = checks.positive("trolley_grid", "dt", dt, unit="s")
    t_end = checks.positive("trolley_grid", "t_end", t_end, unit="s")
    n_steps = int(math.ceil(t_end / dt - 1e-9))
    t = dt * np.arange(n_steps + 1)
    x = np.asarray(profile.position(t), dtype=float)
    v = np.asarray(profile.velocity(t), dtype=float)
    a_seg = np.diff(v) / dt
    return t, x, v, a_seg


def validated_grid(caller: str, params, profile, t_end: float, dt: float, initial_state: str,
                   initial_swing_angle: float, max_iter: int):
    """Check the arguments shared by the simulators (``dt`` must resolve the model's periods:
    :func:`crane_env.physics.params.check_time_step`) and return the trolley grid (t, x, v, a_segment)."""
    if not isinstance(params, CraneParams):
        raise TypeError(f"{caller}: params must be a CraneParams, got {type(params).__name__}")
    if initial_state not in ("static", "zero"):
        raise ValueError(f"{caller}.initial_state = {initial_state!r} must be 'static' or 'zero'")
    checks.number(caller, "initial_swing_angle", initial_swing_angle, low=-math.pi / 2, high=math.pi / 2,
                  low_open=True, high_open=True, unit="rad")
    checks.integer(caller, "max_iter", max_iter, low=1)
    checks.positive(caller, "t_end", t_end, unit="s")
    t, x, v, a_seg = trolley_grid(profile, t_end, check_time_step(caller, "dt", dt, params))
    if np.any(~np.isfinite(x)) or np.any(~np.isfinite(v)):
        raise ValueError(f"{caller}: the profile gave non-finite positions or velocities")
    lb = params.beam_length
    if np.any(x < 0.0) or np.any(x > lb):
        raise ValueError(f"{caller}: the trolley leaves the beam [0, {lb:g}] m (profile positions "
                         f"{x.min():.4g} .. {x.max():.4g} m)")
    return t, x, v, a_seg


def _initial_vector(name: str, value, m: int, n: int) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (m,):
        raise ValueError(f"simulate: {name} must have N + 2 = {m} entries (N = {n} modal coordinates [m], the "
                         f"swing angle theta [rad], the cabin spring stretch r [m]), got shape {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"simulate: {name} must be finite, got {arr.tolist()}")
    return arr


def hoist_grid(params: CraneParams, hoist, t: np.ndarray, dt: float):
    """The pendulum length on the time grid: (l, l', l''_segment), from a ``hoist`` profile (``position(t)`` =
    length [m], ``velocity(t)`` = its rate) or constant ``params.rope_length`` for ``hoist=None``.  The profile
    must start at ``params.rope_length``, stay in CraneParams' rope range, and ``dt`` must resolve the swing at
    its shortest length."""
    steps = t.shape[0] - 1
    if hoist is None:
        return np.full(steps + 1, params.rope_length), np.zeros(steps + 1), np.zeros(steps)
    for name in ("position", "velocity"):
        if not callable(getattr(hoist, name, None)):
            raise TypeError(f"simulate: hoist must be a profile with position(t) and velocity(t) (the rope length "
                            f"[m] and its rate [m/s]), got {type(hoist).__name__}")
    lengths = np.asarray(hoist.position(t), dtype=float)
    rates = np.asarray(hoist.velocity(t), dtype=float)
    if not (np.all(np.isfinite(lengths)) and np.all(np.isfinite(rates))):
        raise ValueError("simulate: the hoist profile gave non-finite lengths or rates")
    l0 = params.rope_length
    if abs(lengths[0] - l0) > 1e-9 * max(1.0, l0):
        raise ValueError(f"simulate: the hoist profile starts at {float(lengths[0])!r} m but params.rope_length = "
                         f"{l0!r} m; they must be equal (the rope length at t = 0)")
    low, high = 0.1, 100.0  # CraneParams' rope_length range
    if lengths.min() < low or lengths.max() > high:
        raise ValueError(f"simulate: the hoist profile's rope length must stay in [{low:g}, {high:g}] m, got "
                         f"{lengths.min():.4g} .. {lengths.max():.4g} m")
    check_time_step("simulate", f"dt (at the hoist's shortest rope, {lengths.min():.4g} m)", dt,
                    params.replace(rope_length=float(lengths.min())))
    return lengths, rates, np.diff(rates) / dt


def force_grid(params: CraneParams, payload_force, t: np.ndarray):
    """The horizontal payload force F(t) [N] on the grid and F / m_p [m/s^2] (zeros for ``payload_force=None``)."""
    if payload_force is None:
        zeros = np.zeros(t.shape[0])
        return zeros, zeros.copy()
    if not callable(payload_force):
        raise TypeError(f"simulate: payload_force must be a callable t [s] -> F [N], got "
                        f"{type(payload_force).__name__}")
    force = np.array([float(payload_force(float(tk))) for tk in t])
    return force, np.asarray(_force_per_mass(params, force, "simulate"), dtype=float)


def simulate(params: CraneParams, profile, t_end: float, dt: float = 1e-3, *, initial_swing_angle: float = 0.0,
             initial_state: str = "static", initial_y=None, initial_dy=None, gamma: float = 0.5,
             beta: float = 0.25, tol: float = 1e-10, max_iter: int = 25, hoist=None,
             payload_force=None) -> SimulationResult:
    """Simulate the crane while the trolley follows ``profile`` from t = 0 to ``t_end`` with time step ``dt``.

    Args:
        params: the crane.
        profile: any object with ``position(t)`` and ``velocity(t)`` (see :mod:`crane_env.physics.profiles`).  Over each
            step the trolley moves with the constant acceleration (v(t+dt) - v(t)) / dt, which is exact for the
            piecewise-linear speed of a trapezoid whose corners lie on the time grid.
        t_end, dt: duration and Newmark step [s].  ``dt`` must resolve the swing and the first beam mode with
            10 steps per period each (``params.max_time_step``: 0.0374 s for Table 1; see
            :func:`crane_env.physics.params.check_time_step`), since the unconditionally stable Newmark rule
            would otherwise give wrong results without failing.
        initial_swing_angle: theta(0) [rad], with the payload at rest.
        initial_state: ``"static"`` (default): beam deflected under the loads at the start position, cabin
            spring stretched, payload hanging at rest.  ``"zero"``: every coordinate zero, as the paper does
            (the loads are applied suddenly at t = 0; see docs/paper-comparison.md for the difference).
        initial_y, initial_dy: an arbitrary initial state instead: the generalised coordinates y = (q_1 .. q_N
            [m], theta [rad], r [m]) and their rates (N + 2 entries each; ``initial_dy`` defaults to zeros).
            ``initial_y`` replaces ``initial_state`` and ``initial_swing_angle``; the initial accelerations
            follow from the equations of motion.
        gamma, beta: Newmark parameters; tol, max_iter: Newton convergence per step.
        hoist: the pendulum length as a profile like ``profile`` (``position(t)``: length [m], ``velocity(t)``:
            its rate), e.g. ``TrapezoidalProfile(start=5.7, end=9.7, v_max=0.3, accel_time=1.0)`` lowers the
            payload by 4 m from t = 0.  It must start at ``params.rope_length``.  Over each step the length
            changes with the constant acceleration (l'(t+dt) - l'(t)) / dt, as the trolley does.  ``None``: the
            length stays ``params.rope_length`` (the results are then bit for bit those without the argument).
        payload_force: a callable t [s] -> F [N]: a horizontal force on the payload (+x), sampled at each time
            step.  ``None``: no force.

    Raises:
        ValueError: for invalid arguments (naming the argument and its allowed range).  NewmarkConvergenceError: if a step does not converge (the
        message says when).
    """
    t, x, v, a_seg = validated_grid("simulate", params, profile, t_end, dt, initial_state, initial_swing_angle,
                                    max_iter)
    lengths, rates, l_seg = hoist_grid(params, hoist, t, float(dt))
    force, force_per_mass = force_grid(params, payload_force, t)
    lb = params.beam_length
    pk = params.packed()
    n = params.n_modes
    m = n + 2
    y = np.zeros(m)
    dy = np.zeros(m)
    ddy = np.zeros(m)
    if initial_y is not None:
        y[:] = _initial_vector("initial_y", initial_y, m, n)
        if abs(y[n]) >= math.pi / 2:
            raise ValueError(f"simulate: initial_y[{n}] (the swing angle) = {y[n]!r} must be in (-pi/2, pi/2) rad")
    elif initial_state == "static":
        static_state(pk, x[0], float(initial_swing_angle), y, dy)
    else:
        y[n] = float(initial_swing_angle)
    if initial_dy is not None:
        dy[:] = _initial_vector("initial_dy", initial_dy, m, n)
    steps = a_seg.shape[0]
    out_y = np.empty((steps + 1, m))
    out_dy = np.empty((steps + 1, m))
    out_ddy = np.empty((steps + 1, m))
    iters = np.zeros(steps + 1, dtype=np.int64)
    done = simulate_kernel(pk, x, v, a_seg, lengths, rates, np.append(l_seg, 0.0), force_per_mass, float(dt),
                           float(beta), float(gamma), float(tol), int(max_iter),
                           y, dy, ddy, out_y, out_dy, out_ddy, iters)
    if done < steps:
        raise NewmarkConvergenceError(
            f"simulate: the Newmark step at t = {t[done + 1]:.6g} s did not converge "
            f"(status {int(iters[done + 1])}); try a smaller dt"
        )
    acc_hist = np.empty(steps + 1)
    acc_hist[:-1] = a_seg
    acc_hist[-1] = a_seg[-1] if steps else 0.0
    l_acc = np.empty(steps + 1)
    l_acc[:-1] = l_seg
    l_acc[-1] = l_seg[-1] if steps else 0.0
    q = out_y[:, :n]
    shape_mid = midspan_shape(n)
    dvec = np.sin(params.mode_numbers * math.pi * params.cabin_position / lb)
    r = out_y[:, n + 1]
    return SimulationResult(
        params=params, t=t, trolley_position=x, trolley_velocity=v, trolley_acceleration=acc_hist,
        swing_angle=out_y[:, n].copy(), swing_rate=out_dy[:, n].copy(),
        midspan_deflection=q @ shape_mid, midspan_velocity=out_dy[:, :n] @ shape_mid,
        modal_coordinates=q.copy(), cabin_displacement=q @ dvec + r, cabin_relative_displacement=r.copy(),
        cabin_acceleration=out_ddy[:, :n] @ dvec + out_ddy[:, n + 1], newton_iterations=iters,
        y=out_y, dy=out_dy, ddy=out_ddy, rope_length=lengths, rope_rate=rates, rope_acceleration=l_acc,
        payload_force=force,
    )
