"""Classical controllers that are fair under field conditions (``LadleCraneField-v0``): they read the observation
and the env's documented configuration only, and get the state, the drive and the pendulum length from
:class:`agents.control.estimation.FieldEstimator`.

* :class:`LQGController`: the estimator plus discrete LQR on the estimate.  The model is
  :class:`~agents.control.controllers.LQRController`'s trolley + pendulum with the drive's first-order lag as a
  fifth state, s = [e, v_c, a, theta, theta'] (e = x_c - target, a the drive's output)::

      e' = v_c,  v_c' = a,  a' = (u - a) / T,  theta'' = -(g / l) theta - a / l

  discretised under the zero-order hold of the control period; the gain is scheduled on the estimated pendulum
  length l (rope + identified offset, so it follows the hoist) and the identified lag T.  The dead time is
  compensated by feeding back the state predicted to the moment the command starts to act (now + tau_d, with the
  commands still in the drive's buffer).  As in LQRController, far from the target the position error fed back is
  clipped to +-e_max = speed_margin v_max K_v / K_e (the closed loop then cruises at speed_margin v_max), the
  command is saturated to a_max and cut so that the speed the trolley would end at if the command dropped to zero,
  w = v + T a, stays within v_max after the step (w' = u exactly for the lagged drive).
* :class:`TrackingLQGController`: a ZV-shaped fastest move (as ``zv_fast``, at plan_speed v_max and
  plan_acceleration a_max, which leaves the feedback some headroom) as feed-forward, plus the same LQG on the
  deviation from a reference state: u = u_plan - K (s_predicted - s_ref).  The move's two ramps are planned
  separately: the acceleration for the pendulum length expected then with the middle of the offset range (the
  length is not identified yet), the deceleration re-planned at every step until it starts, for the identified
  length expected at the deceleration, starting when the reference, run on to rest, stops at the target.  The
  reference's trolley is kept as z = x + T v and w = v + T a (z' = w, w' = u whatever the lag, so where it stops is
  exact) and shown to the feedback with the identified lag; each ramp's reference swing runs in the model of the
  ramp's own design length (which its shaper cancels), so that the swing the acceleration leaves through its
  length error is a deviation the feedback damps during the cruise.  From the plan's end on, the feedback uses a
  stiffer *regulation* LQR (its own weights: the residual swing is damped about twice as fast); past the plan's
  end and five lag time constants, LQG regulation at the target.  ``shaper="zvd"`` / ``"ei"`` plan the same way
  with the robust shapers (a whole swing period per ramp instead of half of one); EI's design leaves 5 % of the
  unshaped swing at the design length by construction, which at the field's speeds is several centimetres of
  payload swing for the regulation to remove.

Both are :class:`~agents.control.controllers.Controller` subclasses built with ``env=`` (they need the env's
configuration), answer SB3's ``predict`` and keep everything in the returned per-env state.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from crane_env.physics.checks import positive
from crane_env.physics.profiles import SHAPERS, fastest_shaped_ramp_time

from .controllers import Controller
from .estimation import GRAVITY, FieldEstimator, PredictedState, trapezoid

__all__ = ["LQGController", "TrackingLQGController"]


class LQGController(Controller):
    """Kalman-filter estimate (:class:`~agents.control.estimation.FieldEstimator`) + LQR with the drive's lag,
    length-scheduled, dead time compensated by prediction (see the module docstring).

    Args:
        env: the env (a LadleCraneEnv, a wrapper of one or a LadleCraneVectorEnv): its configuration sets the
            estimator and the limits.
        q_position, q_velocity, q_drive, q_swing, q_swing_rate, r: LQR weights on e [m], v_c [m/s], the drive's
            output a [m/s^2], theta [rad], theta' [rad/s] and the command u [m/s^2] (LQRController's, with
            q_position and q_velocity picked on LadleCraneField-v0 seeds 0-19 from a grid over 1-30 and 1-10,
            q_swing over 300-3000, by the mean time to delivery).
        speed_margin: cruise speed / v_max of the clipped-error regulation.
        estimator: a FieldEstimator for this env (default: one with its default settings).
    """

    name = "lqg"
    reads = ("target_error", "trolley_position", "trolley_velocity", "swing_angle", "swing_rate", "rope_length")

    def __init__(self, *, env, q_position: float = 4.0, q_velocity: float = 3.0, q_drive: float = 1e-3,
                 q_swing: float = 1e3, q_swing_rate: float = 1e2, r: float = 1.0 / 0.3 ** 2,
                 speed_margin: float = 0.98, estimator: FieldEstimator | None = None):
        owner = type(self).__name__
        if env is None:
            raise ValueError(f"{owner} needs env= (it reads the env's configuration)")
        super().__init__(env=env)
        config = getattr(env, "unwrapped", env).config
        if estimator is None:
            estimator = FieldEstimator(config, **self.estimator_options(config))
        elif not isinstance(estimator, FieldEstimator) or estimator.config is not config:
            raise ValueError(f"{owner}.estimator must be a FieldEstimator built on this env's config")
        self.estimator = estimator
        self.weights = np.array([positive(owner, "q_position", q_position), positive(owner, "q_velocity", q_velocity),
                                 positive(owner, "q_drive", q_drive), positive(owner, "q_swing", q_swing),
                                 positive(owner, "q_swing_rate", q_swing_rate)])
        self.r = positive(owner, "r", r)
        if not 0.0 < float(speed_margin) <= 1.0:
            raise ValueError(f"{owner}.speed_margin = {speed_margin!r} must be in (0, 1]")
        self.speed_margin = float(speed_margin)
        self._models: dict = {}
        self._gains: dict = {}
        self.state_size = self.estimator.state_size + self.plan_size

    #: Extra per-env state after the estimator's (subclasses keep their plan there).
    plan_size = 0

    @staticmethod
    def estimator_options(config) -> dict:
        """The FieldEstimator settings the controllers use by default: the knock test always on, for knocks up to
        the top of the env's ``knock_impulse_range`` (a knock can come from the reset options when the env's
        knock_rate is 0), at thresholds 30 (one sample) and 40 (the weighted sum) instead of 20 and 25 (at
        those, false alarms on a parked payload kicked it out of the band late in 2 of 8 hoist_up /
        payload_heavy tuning episodes), and the filters' fading only from 2.5 times the innovation sum's
        noise-only mean (from 1 times, noise alone fades the filters at about 45 % of the camera samples and the
        noisy estimate lets the parked payload wander out of the 2 cm band).  Picked on LadleCraneField-v0 seeds
        20 000 000 + 1000 (family + 1) + i (the field suite's families, 4 each, i < 4): the knock_parked
        family's time from the knock to done 12.8 s -> 7.6 s (fading from 1x: 27 s and a quarter never done;
        from 2x: 7.6 s but the camera family 1 s slower)."""
        return {"knock_impulse": float(config.knock_impulse_range[1]), "fading_from": 2.5, "knock_threshold": 30.0,
                "knock_sum_threshold": 40.0}

    # ---- the model and its gains ------------------------------------------------------------------------------
    @staticmethod
    def _key(length: float, lag: float):
        return round(float(length), 2), round(float(lag), 4)

    def discrete_model(self, length: float, lag: float):
        """(A_d, B_d) of s = [e, v, a, theta, theta'] under the zero-order hold of the control period, for the
        pendulum length ``length`` [m] and the drive lag ``lag`` [s] (rounded to 1 cm and 0.1 ms; cached)."""
        key = self._key(length, lag)
        model = self._models.get(key)
        if model is None:
            lp, lag = key
            if not (math.isfinite(lp) and lp > 0.0):
                raise ValueError(f"{type(self).__name__}: pendulum length {length!r} m must be > 0")
            tau = max(lag, 1e-3)
            m = np.zeros((6, 6))
            m[0, 1] = 1.0
            m[1, 2] = 1.0
            m[2, 2] = -1.0 / tau
            m[3, 4] = 1.0
            m[4, 2] = -1.0 / lp
            m[4, 3] = -GRAVITY / lp
            m[2, 5] = 1.0 / tau
            e = scipy.linalg.expm(m * self.control_dt)
            model = self._models[key] = (e[:5, :5], e[:5, 5])
        return model

    #: Spacing of the pendulum lengths [m] and of the drive lags [s] at which gains are solved; between them
    #: they are interpolated (bilinearly).
    GAIN_LENGTH_STEP = 0.25
    GAIN_LAG_STEP = 0.05

    def _weight_set(self, phase: str):
        """(state weights (5,), command weight) of the LQR of ``phase`` ("track": the default set)."""
        return self.weights, self.r

    def _solved_gain(self, length: float, lag: float, phase: str = "track") -> np.ndarray:
        key = self._key(length, lag)
        k = self._gains.get((phase, key))
        if k is None:
            ad, bd = self.discrete_model(*key)
            b = bd[:, None]
            weights, r = self._weight_set(phase)
            p = scipy.linalg.solve_discrete_are(ad, b, np.diag(weights), np.array([[r]]))
            k = self._gains[(phase, key)] = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ ad).reshape(5)
        return k

    def gain(self, length: float, lag: float, phase: str = "track") -> np.ndarray:
        """The LQR gain K (5,) for the pendulum length ``length`` [m] and the drive lag ``lag`` [s]: u = -K s
        (``scipy.linalg.solve_discrete_are`` on a grid GAIN_LENGTH_STEP by GAIN_LAG_STEP, bilinear in between;
        interpolated gains are within 0.2 % of the solved ones over the field ranges).  ``phase``: which weight
        set ("track", the constructor's weights; TrackingLQGController also has "regulate")."""
        if not (math.isfinite(length) and length > 0.0):
            raise ValueError(f"{type(self).__name__}: pendulum length {length!r} m must be > 0")
        if not (math.isfinite(lag) and lag >= 0.0):
            raise ValueError(f"{type(self).__name__}: drive lag {lag!r} s must be >= 0")
        x, y = float(length) / self.GAIN_LENGTH_STEP, float(lag) / self.GAIN_LAG_STEP
        i, j = max(math.floor(x), 1), math.floor(y)
        wx, wy = min(max(x - i, 0.0), 1.0), y - j
        k = 0.0
        for di, fx in ((0, 1.0 - wx), (1, wx)):
            for dj, fy in ((0, 1.0 - wy), (1, wy)):
                if fx * fy > 1e-12:
                    k = k + fx * fy * self._solved_gain((i + di) * self.GAIN_LENGTH_STEP,
                                                        (j + dj) * self.GAIN_LAG_STEP, phase)
        return k

    def closed_loop_poles(self, length: float, lag: float, phase: str = "track") -> np.ndarray:
        """Eigenvalues of A_d - B_d K (inside the unit circle)."""
        ad, bd = self.discrete_model(length, lag)
        return np.linalg.eigvals(ad - np.outer(bd, self.gain(length, lag, phase)))

    # ---- the step ---------------------------------------------------------------------------------------------
    def _act(self, obs, state, starts):
        q = self.decode(obs)
        size = self.estimator.state_size
        es = np.ascontiguousarray(state[:, :size])
        self.estimator.update(es, q, rows=~starts)
        self.estimator.start(es, starts, q)
        predicted = self.estimator.predict(es)
        u = self._command(predicted, state, starts, es)
        action = np.clip(u / self.max_acceleration, -1.0, 1.0).astype(np.float32)
        self.estimator.record_command(es, action.astype(np.float64) * self.max_acceleration)
        state[:, :size] = es
        return action.astype(np.float64)

    def _limit(self, u, p: PredictedState):
        """Saturate to a_max and keep w = v + T a within v_max after the step."""
        dt, vmax = self.control_dt, self.max_speed
        u = np.clip(u, -self.max_acceleration, self.max_acceleration)
        return np.clip(u, (-vmax - p.w) / dt, (vmax - p.w) / dt)

    def _state_vectors(self, p: PredictedState) -> np.ndarray:
        return np.stack([p.x - p.target, p.v, p.a, p.theta, p.omega], axis=1)

    def _command(self, p: PredictedState, state, starts, es):
        s = self._state_vectors(p)
        u = np.empty(s.shape[0])
        for i in range(s.shape[0]):
            k = self.gain(p.length[i], p.T[i])
            e_max = self.speed_margin * self.max_speed * abs(k[1] / k[0])
            si = s[i].copy()
            si[0] = min(max(si[0], -e_max), e_max)
            u[i] = -float(k @ si)
        return self._limit(u, p)


class TrackingLQGController(LQGController):
    """A ZV-shaped fastest move as feed-forward plus LQG on the deviation from its reference (see the module
    docstring).

    Args:
        shaper: "zv" (default), "zvd" or "ei" (:data:`crane_env.physics.profiles.SHAPERS`).
        plan_speed: the plan's cruise speed / v_max (headroom for the feedback at cruise).
        plan_acceleration: the plan's largest acceleration / a_max (headroom for the feedback in the ramps).
        q_position, q_velocity, q_swing, q_swing_rate: the tracking LQR's weights (as :class:`LQGController`);
            q_position, q_velocity, plan_speed and plan_acceleration were picked on LadleCraneField-v0 seeds 0-19
            (mean time to delivery, grid over q_position 1-30, q_velocity 1-3, q_swing 1e3-3e3, plan_speed
            0.95-1, plan_acceleration 0.8-1); q_swing 3e3 and q_swing_rate 3e2 (were 1e3, 1e2), and a re-check of
            plan_speed 0.98-1 and plan_acceleration 0.9-1 (1 and 1 cost 0.4-1.6 s per family: the feedback needs
            the headroom), on the field suite's families with seeds 20 000 000 + 1000 (family + 1) + i, i < 4
            (mean excess over the lower bound).
        regulation: the regulation LQR's weights from the plan's end on, a dict with any of q_position,
            q_velocity, q_drive, q_swing, q_swing_rate, r (default :attr:`REGULATION`; picked on those seeds from
            {q_swing 1e4, 3e4} x {r 1, 3.7} x {q_position 10, 30}: the mean excess over the families 4.02 ->
            3.84 s, knock_parked's recovery 7.7 -> 7.4 s; stiffer (q_swing 3e4, r 1) was slower on short moves
            and in the drive and camera families).
        Others as :class:`LQGController`.
    """

    #: plan fields after the estimator's state
    _FIELDS = ("started", "step", "sign", "v_cruise", "distance", "accel_length", "accel_ramp", "decel_length",
               "decel_ramp", "decel_start", "decel_locked", "e0", "z", "w", "drive", "ra_lag", "ra_a", "ra_th",
               "ra_om", "rd_lag", "rd_a", "rd_th", "rd_om")
    plan_size = len(_FIELDS)

    def __init__(self, shaper: str = "zv", *, env, plan_speed: float = 0.98, plan_acceleration: float = 0.9,
                 q_position: float = 10.0, q_velocity: float = 1.0, q_swing: float = 3e3, q_swing_rate: float = 3e2,
                 regulation: dict | None = None, **kw):
        if shaper not in SHAPERS:
            raise ValueError(f"TrackingLQGController.shaper = {shaper!r} must be one of {sorted(SHAPERS)}")
        super().__init__(env=env, q_position=q_position, q_velocity=q_velocity, q_swing=q_swing,
                         q_swing_rate=q_swing_rate, **kw)
        if not 0.0 < float(plan_speed) <= 1.0:
            raise ValueError(f"TrackingLQGController.plan_speed = {plan_speed!r} must be in (0, 1]")
        if not 0.0 < float(plan_acceleration) <= 1.0:
            raise ValueError(f"TrackingLQGController.plan_acceleration = {plan_acceleration!r} must be in (0, 1]")
        self.shaper = shaper
        reg = dict(self.REGULATION if regulation is None else regulation)
        unknown = set(reg) - set(self.REGULATION)
        if unknown:
            raise ValueError(f"TrackingLQGController.regulation: unknown weights {sorted(unknown)}; known: "
                             f"{', '.join(self.REGULATION)}")
        reg = {**dict(zip(("q_position", "q_velocity", "q_drive", "q_swing", "q_swing_rate"), self.weights),
                      r=self.r), **reg}
        #: The regulation LQR's state weights (5,) and command weight, used from the plan's end on.
        self.regulation_weights = np.array([positive("TrackingLQGController", f"regulation {n}", reg[n])
                                            for n in ("q_position", "q_velocity", "q_drive", "q_swing",
                                                      "q_swing_rate")])
        self.regulation_r = positive("TrackingLQGController", "regulation r", reg["r"])
        self.plan_speed = float(plan_speed)
        self.plan_acceleration = float(plan_acceleration)
        self.name = f"{shaper}_fast_lqg"
        self._index = {name: self.estimator.state_size + i for i, name in enumerate(self._FIELDS)}
        config = self.estimator.config
        lo, hi = config.pendulum_length_offset_range or (config.pendulum_length_offset,) * 2
        #: The length offset the acceleration is planned for (the middle of its range: not yet identified).
        self.prior_offset = 0.5 * (float(lo) + float(hi))

    #: The regulation weights from the plan's end on (the tracking weights where not given).
    REGULATION = {"q_position": 30.0, "q_velocity": 3.0, "q_drive": 1e-3, "q_swing": 1e4, "q_swing_rate": 1e3,
                  "r": 1.0 / 0.52 ** 2}

    def _weight_set(self, phase: str):
        if phase == "regulate":
            return self.regulation_weights, self.regulation_r
        return self.weights, self.r

    # ---- shaped ramps -----------------------------------------------------------------------------------------
    def shaper_impulses(self, length: float):
        """(amplitudes, times) of the shaper for a pendulum of ``length`` [m] (cached: the planner asks for the
        same lengths at every step)."""
        return self._cached("_impulse_cache", (float(length),),
                            lambda: SHAPERS[self.shaper](math.sqrt(GRAVITY / length), 0.0))

    def ramp_time(self, length: float, speed: float) -> float:
        """The base ramp time [s] from rest to ``speed`` whose shaped acceleration stays within plan_acceleration
        a_max (cached)."""
        def solve():
            amps, times = self.shaper_impulses(length)
            return fastest_shaped_ramp_time(amps, times, speed, self.plan_acceleration * self.max_acceleration)

        return self._cached("_ramp_cache", (float(length), float(speed)), solve)

    def _cached(self, name: str, key: tuple, compute):
        """compute() once per key (a bounded per-instance dict: pure functions of the key, so the answers are
        the same bits as without it)."""
        cache = self.__dict__.setdefault(name, {})
        try:
            return cache[key]
        except KeyError:
            if len(cache) >= 8192:
                cache.clear()
            value = cache[key] = compute()
            return value

    @staticmethod
    def _remaining(now, start, ramp):
        """Integral from ``now`` to infinity of (1 - ramp progress) for a ramp from ``start`` lasting ``ramp``."""
        if now <= start:
            return start - now + 0.5 * ramp
        if now >= start + ramp:
            return 0.0
        return (start + ramp - now) ** 2 / (2.0 * ramp)

    @staticmethod
    def _ramp_mean(t0, t1, start, amps, times, ramp):
        """Mean over [t0, t1] of the shaped ramp's acceleration per unit speed change."""
        total = 0.0
        for a, t in zip(amps, times):
            lo, hi = max(t0, start + t), min(t1, start + t + ramp)
            if hi > lo:
                total += a * (hi - lo) / ramp
        return total / (t1 - t0)

    def _centroid(self, length, ramp):
        amps, times = self.shaper_impulses(length)
        return float(np.sum(amps * (times + 0.5 * ramp)))

    def _cruise_speed(self, distance, accel_length, decel_length):
        """The fastest cruise speed (<= plan_speed v_max) whose deceleration does not start before the base
        acceleration ends."""
        vmax = self.plan_speed * self.max_speed

        def slack(v):
            ta, td = self.ramp_time(accel_length, v), self.ramp_time(decel_length, v)
            return distance / v + self._centroid(accel_length, ta) - self._centroid(decel_length, td) - ta

        if slack(vmax) >= 0.0:
            return vmax
        lo, hi = 1e-4, vmax
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if slack(mid) >= 0.0 else (lo, mid)
        return lo

    def _length_at(self, es, i, t, offset):
        """The pendulum length [m] expected at time ``t`` [s] from the episode start for the length offset
        ``offset`` [m] (the estimated rope move plus the offset)."""
        block = self.estimator.blocks
        start, target = float(es[i, block["rope_start"]][0]), float(es[i, block["rope_target"]][0])
        if not self.estimator.hoisting:
            return start + offset
        c = self.estimator.config
        rope, _ = trapezoid(t - c.hoist_start_time, start, target, c.hoist_max_speed, c.hoist_max_acceleration)
        return rope + offset

    # ---- the plan ---------------------------------------------------------------------------------------------
    def _start_plan(self, state, i, p: PredictedState, es):
        f = self._index
        row = state[i]
        for name in self._FIELDS:
            row[f[name]] = 0.0
        e0 = p.x[i] - p.target[i]
        distance = abs(e0)
        row[f["started"]] = 1.0
        row[f["e0"]] = e0
        row[f["ra_lag"]] = row[f["rd_lag"]] = p.lag_mean[i]
        row[f["sign"]] = -1.0 if e0 > 0.0 else 1.0
        row[f["distance"]] = distance
        if distance < 1e-6:
            row[f["decel_locked"]] = 1.0
            row[f["decel_start"]] = -1e9
            return
        delay = p.horizon[i]  # plan time 0 is when the first command acts
        la = self._length_at(es, i, delay + 1.0, self.prior_offset)
        ld = self._length_at(es, i, delay + distance / (self.plan_speed * self.max_speed), self.prior_offset)
        la, ld = round(la, 2), round(ld, 2)  # design lengths on a 1 cm grid (the reference models' cache keys)
        v = self._cruise_speed(distance, la, ld)
        row[f["v_cruise"]] = v
        row[f["accel_length"]] = la
        row[f["accel_ramp"]] = self.ramp_time(la, v)
        row[f["decel_length"]] = ld
        row[f["decel_ramp"]] = self.ramp_time(ld, v)
        row[f["decel_start"]] = distance / v + self._centroid(la, row[f["accel_ramp"]]) \
            - self._centroid(ld, row[f["decel_ramp"]])

    def _replan_deceleration(self, state, i, p: PredictedState, es):
        """Re-plan the deceleration for the identified length, so that the reference stops at the target."""
        f = self._index
        row = state[i]
        now = row[f["step"]] * self.control_dt
        v = row[f["v_cruise"]]
        sign = row[f["sign"]]
        offset = float(p.offset[i])
        delay = p.horizon[i]  # plan time t is the time t + delay from the episode start
        td = row[f["decel_start"]]
        amps_a, times_a = self.shaper_impulses(row[f["accel_length"]])
        tau_a = row[f["accel_ramp"]]
        z = row[f["e0"]] + row[f["z"]]  # where the reference would stop if the plan ended now
        row[f["rd_lag"]] = p.T[i]  # the deceleration's reference runs with the lag identified when it starts
        for _ in range(2):
            ld = round(self._length_at(es, i, delay + td + 0.5 * self._decel_duration(row[f["decel_length"]], v),
                                       offset), 2)
            tau_d = self.ramp_time(ld, v)
            remaining_accel = sum(a * self._remaining(now, t, tau_a) for a, t in zip(amps_a, times_a))
            td = now - self._centroid(ld, tau_d) - z * sign / v + remaining_accel
            row[f["decel_length"]] = ld
            row[f["decel_ramp"]] = tau_d
        if td <= now + self.control_dt:
            td = max(td, now)
            row[f["decel_locked"]] = 1.0
        row[f["decel_start"]] = td

    def _decel_duration(self, length, v):
        amps, times = self.shaper_impulses(length)
        return float(times[-1]) + self.ramp_time(length, v)

    def _plan_commands(self, row, now):
        """The plan's two ramps' mean accelerations [m/s^2] over the control period from plan time ``now``."""
        f = self._index
        v = row[f["v_cruise"]]
        if v <= 0.0:
            return 0.0, 0.0
        sign = row[f["sign"]]
        t1 = now + self.control_dt
        amps_a, times_a = self.shaper_impulses(row[f["accel_length"]])
        amps_d, times_d = self.shaper_impulses(row[f["decel_length"]])
        ua = sign * v * self._ramp_mean(now, t1, 0.0, amps_a, times_a, row[f["accel_ramp"]])
        ud = -sign * v * self._ramp_mean(now, t1, row[f["decel_start"]], amps_d, times_d, row[f["decel_ramp"]])
        return ua, ud

    def past_plan(self, state) -> np.ndarray:
        """Per row of the controller's state (n, state size): whether its move's plan has ended (the controller
        regulates or holds at the target from there), bool (n,)."""
        state = np.atleast_2d(state)
        steps = state[:, self._index["step"]]
        ends = np.array([self._plan_end(row) for row in state])
        return steps * self.control_dt >= ends

    def _plan_end(self, row):
        f = self._index
        if row[f["v_cruise"]] <= 0.0:
            return 0.0
        return row[f["decel_start"]] + self._decel_duration(row[f["decel_length"]], row[f["v_cruise"]])

    def _reference(self, row, lag) -> np.ndarray:
        """The reference state [e, v, a, theta, theta'] for the drive lag ``lag`` [s]."""
        f = self._index
        a = row[f["drive"]]
        v = row[f["w"]] - lag * a
        return np.array([row[f["e0"]] + row[f["z"]] - lag * v, v, a, row[f["ra_th"]] + row[f["rd_th"]],
                         row[f["ra_om"]] + row[f["rd_om"]]])

    def _advance_reference(self, row, ua, ud, lag):
        """One control period of the reference under the plan's commands.  The trolley is kept as z = x + T v
        and w = v + T a (z' = w, w' = u whatever the lag T: where the reference stops does not depend on it) and
        the drive's output a, with the lag ``lag`` (the best estimate, so that x = z - T v, v = w - T a is the
        trolley of the identified drive).  Each ramp's swing runs in the lagged drive + pendulum model of its own
        design length and of the lag it was planned with (fixed for the ramp, so that the ramp's shaper cancels
        the swing it causes in the reference)."""
        f = self._index
        dt = self.control_dt
        u = ua + ud
        row[f["z"]] += row[f["w"]] * dt + 0.5 * u * dt * dt
        row[f["w"]] += u * dt
        e = math.exp(-dt / max(lag, 1e-6))
        row[f["drive"]] = u + (row[f["drive"]] - u) * e
        for p, length, command in (("ra_", row[f["accel_length"]], ua), ("rd_", row[f["decel_length"]], ud)):
            names = [p + n for n in ("a", "th", "om")]
            if length <= 0.0 or (command == 0.0 and not any(row[f[n]] for n in names)):
                continue  # at rest (a ramp not begun)
            ad, bd = self.discrete_model(length, row[f[p + "lag"]])
            r = ad[2:, 2:] @ np.array([row[f[n]] for n in names]) + bd[2:] * command
            for n, value in zip(names, r):
                row[f[n]] = value

    def _command(self, p: PredictedState, state, starts, es):
        f = self._index
        s = self._state_vectors(p)
        u = np.empty(s.shape[0])
        for i in range(s.shape[0]):
            row = state[i]
            if starts[i] or row[f["started"]] < 0.5:
                self._start_plan(state, i, p, es)
            now = row[f["step"]] * self.control_dt
            if row[f["decel_locked"]] < 0.5 and row[f["v_cruise"]] > 0.0:
                self._replan_deceleration(state, i, p, es)
            ua, ud = self._plan_commands(row, now)
            ref = np.zeros(5)
            if now <= self._plan_end(row) + 5.0 * row[f["rd_lag"]] + 1.0:
                ref[:] = self._reference(row, p.T[i])
                u_ff = ua + ud
            else:
                u_ff = 0.0
            k = self.gain(p.length[i], p.T[i], "track" if now < self._plan_end(row) else "regulate")
            u[i] = u_ff - float(k @ (s[i] - ref))
            self._advance_reference(row, ua, ud, p.T[i])
            row[f["step"]] += 1.0
        return self._limit(u, p)
