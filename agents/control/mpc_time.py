"""The time-optimal move planner of :class:`agents.control.mpc.MPCController` (``planner="time_optimal"``).

At every control step the planner finds, from the estimated state one dead time ahead, the fewest control periods
N in which the crane can come to rest at the target, and plans the move for N + ``margin`` periods.  Model: the
trolley, its drive's first-order lag T (identified) and the linearised pendulum with the length l_k expected at
each control period (the hoist's move plus the identified length offset), s = [e, v, a, theta, omega] with
e = x - target::

    e' = v,  v' = a,  a' = (u - a) / T,  theta' = omega,  omega' = -(g theta + a) / l - 2 l' omega / l

discretised exactly under the zero-order hold of each period (with l and l' of the period's middle; cached per
1 cm, 1 cm/s and 1 ms).  To keep the programs small the commands are held over blocks (:meth:`blocks`): single
periods for the first second, pairs after it, and, on a long move, 2 s blocks over the cruise between the first
and the last 3 s.  The state after k periods is affine in the block commands, s_k = f_k + S_k u, so that both
problems are dense linear programs (``scipy.optimize.linprog``, HiGHS dual simplex):

* feasibility of N: |u_j| <= a_max, |v_k| <= v_max at each block's end, and the terminal band: |e_N|, |v_N|,
  |a_N| and the payload's offset |l_N theta_N| and relative speed |l_N omega_N| within ``tolerance``;
* the plan for N + margin periods under the same constraints, of least total variation sum |u_j - u_j-1|
  (u_-1 the command now acting): the margin leaves the plan room, which it uses for a command that changes
  seldom (a bang-coast-bang with few steps rather than a chattering bang-bang), robust to the estimate's errors.

The rails bound the trolley's position at the same checkpoints when the caller gives the target (``target=``):
rail_low <= x_k <= rail_high, widened to the start position when an estimate already lies beyond a rail (so that
noise never makes the plan infeasible); the env's end-limit brake stays the backstop between checkpoints.  Per control step the caller (:meth:`MPCController._planned_command`) plans for the
last step's N less one period (one linear program, usually feasible), every ``shrink_every`` steps tests one
period fewer, and searches (:meth:`shortest`: doubling steps, then bisection) only when that plan is infeasible
(a knock, a changed estimate) or at an episode's start.  N is the planner's estimate of the time to rest.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse

__all__ = ["TimeOptimalPlanner"]


class TimeOptimalPlanner:
    """Minimum-time rest-to-rest plans on the linear trolley + drive lag + pendulum model (module docstring).

    Args:
        control_dt: the control period [s] (the commands are held over it).
        max_acceleration, max_speed: a_max [m/s^2], v_max [m/s].
        rail_limits: (low, high) trolley positions [m].
        gravity: g [m/s^2].
        tolerance: the terminal band (m, m/s, m/s^2 for e, v, a; m and m/s for the payload's offset and speed).
        margin: control periods the plan is longer than the shortest feasible one.
        max_steps: the longest plan [control periods].
        fine_start, fine_end, coarse, pair: the blocks (:meth:`blocks`) [control periods].
        shrink_every: how often [control steps] the caller tests a plan one period shorter.
    """

    def __init__(self, control_dt: float, max_acceleration: float, max_speed: float, rail_limits, gravity: float,
                 tolerance: float = 0.005, margin: int = 2, max_steps: int = 600, fine_start: int = 10,
                 fine_end: int = 30, coarse: int = 20, pair: int = 2, shrink_every: int = 3):
        self.dt = float(control_dt)
        self.amax = float(max_acceleration)
        self.vmax = float(max_speed)
        self.rails = tuple(map(float, rail_limits))
        self.gravity = float(gravity)
        self.tolerance = float(tolerance)
        self.margin = int(margin)
        self.max_steps = int(max_steps)
        self.fine_start, self.fine_end, self.coarse, self.pair = int(fine_start), int(fine_end), int(coarse), int(pair)
        self.shrink_every = int(shrink_every)
        self._models: dict = {}
        #: Wall time [s] of each linear program (scipy.optimize.linprog, HiGHS, alone).
        self.lp_times: list[float] = []

    # ---- the model ----------------------------------------------------------------------------------------------
    def discrete_model(self, length: float, rate: float, lag: float):
        """(A, B) over one control period for the pendulum length ``length`` [m], its rate ``rate`` [m/s] and the
        drive lag ``lag`` [s] (rounded to 1 cm, 1 cm/s and 1 ms; cached)."""
        key = (round(float(length), 2), round(float(rate), 2), round(float(lag), 3))
        model = self._models.get(key)
        if model is None:
            lp, ld, tc = key
            lp = max(lp, 0.1)
            tau = max(tc, 1e-3)
            m = np.zeros((6, 6))
            m[0, 1] = 1.0
            m[1, 2] = 1.0
            m[2, 2] = -1.0 / tau
            m[2, 5] = 1.0 / tau
            m[3, 4] = 1.0
            m[4, 2] = -1.0 / lp
            m[4, 3] = -self.gravity / lp
            m[4, 4] = -2.0 * ld / lp
            e = scipy.linalg.expm(m * self.dt)
            model = self._models[key] = (e[:5, :5].copy(), e[:5, 5].copy())
        return model

    def models(self, lengths, rates, lag: float):
        """(A (n, 5, 5), B (n, 5)) of the n periods with the pendulum lengths ``lengths`` [m] and rates ``rates``
        [m/s] at their middles."""
        pairs = [self.discrete_model(lk, rk, lag) for lk, rk in zip(lengths, rates)]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    def blocks(self, n: int) -> np.ndarray:
        """The block of each of n periods (one command is held over a block): one period each over the first
        ``fine_start``, then blocks of ``pair`` periods, except for blocks of ``coarse`` periods between the first
        ``fine_start`` + ``fine_end`` and the last ``fine_end`` periods (a long move's cruise)."""
        head, tail, size, pair = self.fine_start, self.fine_end, self.coarse, self.pair
        if n <= head:
            return np.arange(n)
        near = np.arange(n - head) // pair
        if n > 2 * tail + head + size:
            split = head + tail  # periods before the coarse middle
            middle = n - split - tail
            first = near[:tail]
            mid = int(first[-1]) + 1 + np.arange(middle) // size
            last = int(mid[-1]) + 1 + np.arange(tail) // pair
            near = np.concatenate([first, mid, last])
        return np.concatenate([np.arange(head), head + near])

    def condensed(self, a, b, s0, n: int):
        """(block of each period (n,), checkpoints (periods whose speed is constrained), free responses
        f (n + 1, 5), sensitivities S (n + 1, 5, blocks)) of s_k = f_k + S_k u_blocks."""
        block = self.blocks(n)
        nb = int(block[-1]) + 1 if n else 0
        f = np.zeros((n + 1, 5))
        sens = np.zeros((n + 1, 5, nb))
        f[0] = s0
        for k in range(n):
            f[k + 1] = a[k] @ f[k]
            sens[k + 1] = a[k] @ sens[k]
            sens[k + 1, :, block[k]] += b[k]
        checks = np.flatnonzero(np.diff(np.append(block, nb)) != 0) + 1  # the period after each block's last
        return block, checks, f, sens

    def _solve(self, a, b, s0, n, length_end, smooth=False, previous=0.0, target=None):
        """The linear program over the block commands (and, if ``smooth``, t_j >= |u_j - u_j-1| with the cost
        sum t, u_-1 = ``previous``): speed within v_max at the checkpoints, the terminal band at period n.
        Returns (block of each period, commands per block or None when infeasible)."""
        block, checks, f, sens = self.condensed(a, b, s0, n)
        nb = sens.shape[2]
        ln = max(float(length_end), 0.1)
        tol = self.tolerance
        vel, fv = sens[checks, 1, :], f[checks, 1]
        scale = np.array([1.0, 1.0, 1.0, ln, ln])
        term, fterm = sens[n] * scale[:, None], f[n] * scale
        a_ub = np.vstack([vel, -vel, term, -term])
        b_ub = np.concatenate([self.vmax - fv, self.vmax + fv, tol - fterm, tol + fterm])
        if target is not None:  # the rails, on e = x - target: low - target <= e_k <= high - target
            pos, fp = sens[checks, 0, :], f[checks, 0]
            low = min(self.rails[0] - target, float(s0[0])) - 1e-3
            high = max(self.rails[1] - target, float(s0[0])) + 1e-3
            a_ub = np.vstack([a_ub, pos, -pos])
            b_ub = np.concatenate([b_ub, high - fp, fp - low])
        a_ub[np.abs(a_ub) < 1e-9] = 0.0
        bounds = [(-self.amax, self.amax)] * nb
        cost = np.zeros(nb)
        if smooth:
            d = np.eye(nb) - np.eye(nb, k=-1)
            first = np.zeros(nb)
            first[0] = previous
            a_ub = np.block([[a_ub, np.zeros((a_ub.shape[0], nb))], [d, -np.eye(nb)], [-d, -np.eye(nb)]])
            b_ub = np.concatenate([b_ub, first, -first])
            bounds += [(0.0, None)] * nb
            cost = np.concatenate([cost, np.ones(nb)])
        t0 = time.perf_counter()
        r = scipy.optimize.linprog(cost, A_ub=scipy.sparse.csr_matrix(a_ub), b_ub=b_ub, bounds=bounds,
                                   method="highs-ds")
        self.lp_times.append(time.perf_counter() - t0)
        return block, (r.x[:nb] if r.status == 0 else None)

    def feasible(self, a, b, s0, n: int, length_end: float, target: float | None = None) -> bool:
        """Can the crane be brought from ``s0`` into the terminal band in ``n`` periods (models ``a``, ``b``;
        within the rails when ``target`` [m], the position s0 is relative to, is given)?"""
        if n < 1:
            ln = float(length_end)
            return bool(np.all(np.abs(np.asarray(s0) * [1, 1, 1, ln, ln]) <= self.tolerance))
        return self._solve(a, b, s0, n, length_end, target=target)[1] is not None

    def smooth_plan(self, a, b, s0, n: int, length_end: float, previous: float, target: float | None = None):
        """The commands (n,) [m/s^2] of least total variation that reach the band in ``n`` periods, or None."""
        block, u = self._solve(a, b, s0, n, length_end, smooth=True, previous=previous, target=target)
        return None if u is None else u[block]

    def shortest(self, ok, guess: int | None, n_max: int, n_min: int = 0) -> int | None:
        """The fewest periods (<= n_max) for which ``ok(n)`` (feasibility) holds: near ``guess`` (one shorter
        tried, then it, then longer ones at doubling steps and bisection), or by bisection up to n_max when
        ``guess`` is None (from ``n_min``, known infeasible); None when even n_max is not feasible."""
        lo, hi = 0, None  # lo infeasible (0: not checked), hi feasible
        if guess is not None and 1 <= guess <= n_max:
            if guess > 1 and ok(guess - 1):
                return guess - 1
            if ok(guess):
                return guess
            lo = guess
            step = 2
            while hi is None:
                n = min(lo + step, n_max)
                if ok(n):
                    hi = n
                elif n == n_max:
                    return None
                else:
                    lo, step = n, 2 * step
        else:
            if not ok(n_max):
                return None
            lo, hi = max(min(int(n_min), n_max - 1), 0), n_max
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ok(mid):
                hi = mid
            else:
                lo = mid
        return hi

    def rigid_periods(self, distance: float) -> int:
        """The periods the rigid trolley needs at least (bang-coast-bang at a_max, v_max), rounded down: fewer
        cannot bring the pendulum to rest either."""
        d = abs(distance)
        t = d / self.vmax + self.vmax / self.amax if d >= self.vmax ** 2 / self.amax else 2.0 * math.sqrt(d / self.amax)
        return int(t / self.dt)

    def plan_length_bound(self, distance: float) -> int:
        """A first upper guess of the periods needed (the rigid trolley's minimum time plus 10 s)."""
        return min(self.rigid_periods(distance) + int(math.ceil(10.0 / self.dt)), self.max_steps)
