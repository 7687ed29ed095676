"""Classical controllers for LadleCrane-v0, each answering Stable-Baselines3's ``predict`` call.

``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``, for one observation
(shape (9,)) -> action shape (1,), or a batch (n, 9) -> actions (n, 1).  Controllers read what they need from
the observation (the table in :class:`crane_env.LadleCraneEnv`'s docstring: target error x 10 m, trolley speed
x v_max, swing angle and rate x 0.1, rope length x 10 m) and from their constructor: the env's
``max_acceleration`` (0.5 m/s^2), ``max_speed`` (1.2 m/s) and ``control_dt`` (0.1 s) must match the env's, so
pass them or pass ``env=`` to read them from it.

* :class:`TrapezoidController`: a trapezoidal speed profile (the paper's Figure 4 patterns:
  :func:`paper_profiles`) planned at episode start from the observed distance to the target and followed open
  loop through the acceleration action.
* :class:`ShapedController`: the same trapezoid convolved with a ZV, ZVD or EI input shaper tuned to the swing
  frequency sqrt(g / l) of the rope length it is told (``design_rope_length``) or observes (None).
* :class:`LQRController`: discrete LQR on the linearised trolley + pendulum, with the speed limit built in.
* :class:`ZeroController`, :class:`ConstantController`: fixed actions, for tests.

Open-loop controllers keep their plan in the returned ``state`` (one row per environment: steps since the
episode start, planned distance, design rope length), so they are pure functions of (obs, state,
episode_start) and work inside SB3's ``evaluate_policy`` loop.  ``state=None`` starts a new episode.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import scipy.linalg

from crane_env.envs.spec import NOMINAL_MOVE, decode_observation, observed_names
from crane_env.physics.checks import positive
from crane_env.physics.params import CraneParams
from crane_env.physics.profiles import SHAPERS, ShapedProfile, TrapezoidalProfile, fastest_shaped_ramp_time

from .episodes import EpisodeStarts

__all__ = [
    "BASELINE_NAMES",
    "ConstantController",
    "Controller",
    "FastShapedController",
    "LQRController",
    "ShapedController",
    "TrackingLQRController",
    "TrapezoidController",
    "ZeroController",
    "baseline_controllers",
    "decode_observation",
    "paper_profiles",
]

NOMINAL_ROPE_LENGTH = NOMINAL_MOVE["rope_length"]
NOMINAL_BEAM_LENGTH = CraneParams().beam_length


def _per_instance_cache(owner, key: str, fn, maxsize: int = 256):
    """An ``lru_cache`` of ``fn`` kept on ``owner`` under ``key`` (made on first use)."""
    cache = owner.__dict__.get(key)
    if cache is None:
        cache = owner.__dict__[key] = lru_cache(maxsize=maxsize)(fn)
    return cache


class Controller:
    """Base class: env limits, observation batching and the SB3 ``predict`` signature.

    Args:
        max_acceleration: a_max [m/s^2] of the env (the action is the acceleration / a_max).
        max_speed: v_max [m/s] of the env (the observation's speed is v / v_max).
        control_dt: the env's control period [s].
        beam_length: l_b [m] of the crane (to read trolley positions from the observation).
        observed: the names of the quantities the env observes (its ``observed`` argument; None: LadleCrane-v0's
            nine); the controller reads target_error, trolley_velocity, swing_angle, swing_rate and rope_length.
        env: a LadleCraneEnv (or a wrapper of one, or a LadleCraneVectorEnv) to read all of those from instead.
    """

    name = "controller"
    state_size = 0  # width of the per-environment recurrent state (0: stateless, returns None)

    def __init__(self, *, max_acceleration: float = 0.5, max_speed: float = 1.2, control_dt: float = 0.1,
                 beam_length: float = NOMINAL_BEAM_LENGTH, observed=None, env=None):
        owner = type(self).__name__
        config = None
        if env is not None:
            base = getattr(env, "unwrapped", env)
            config = base.config
            max_acceleration, max_speed, control_dt = config.max_acceleration, config.max_speed, config.control_dt
            beam_length = config.params.beam_length
            observed = config.observed
        self.max_acceleration = positive(owner, "max_acceleration", max_acceleration)
        self.max_speed = positive(owner, "max_speed", max_speed)
        self.control_dt = positive(owner, "control_dt", control_dt)
        self.beam_length = positive(owner, "beam_length", beam_length, "m")
        self.observed = observed_names(observed)
        #: The env's configuration when built with ``env=`` (its documented spec), else None.
        self.env_config = config
        missing = [q for q in self.reads if q not in self.observed]
        if missing:
            raise ValueError(f"{owner} reads {', '.join(missing)} from the observation, which this env does not "
                             f"observe (observed: {', '.join(self.observed)})")
        self._episode_starts = EpisodeStarts(self.max_speed, self.control_dt, self.beam_length,
                                             observed=self.observed, config=config)
        self._kept_state = None

    #: The observed quantities the controller reads (spec.QUANTITIES names).
    reads: tuple[str, ...] = ("target_error", "trolley_velocity", "swing_angle", "swing_rate", "rope_length")

    def decode(self, obs) -> dict:
        """The physical quantities of a batch (n, k) of observations: {name: (n,) array}."""
        return decode_observation(obs, beam_length=self.beam_length, max_speed=self.max_speed,
                                  observed=self.observed)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}>"

    # -- SB3 interface ----------------------------------------------------------------------------------------
    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """Action(s) for observation(s): (action float32 (1,) or (n, 1), state (n, k) or None).

        SB3's way (``evaluate_policy``): pass back the returned ``state`` and ``episode_start``.  Called the plain
        way, ``predict(obs)`` with neither, a controller with a plan keeps its state itself and starts a new plan
        where the observations show a new episode (:class:`agents.control.episodes.EpisodeStarts`); call
        :meth:`reset` before an episode that could not be told from the last one."""
        o = np.asarray(obs, dtype=np.float64)
        k = len(self.observed)
        if o.shape[-1:] != (k,) or o.ndim not in (1, 2):
            raise ValueError(f"{type(self).__name__}.predict: obs must have shape ({k},) or (n, {k}) (observed: "
                             f"{', '.join(self.observed)}), got {o.shape}")
        single = o.ndim == 1
        o = o.reshape(-1, k)
        n = o.shape[0]
        st, starts = None, None
        if self.state_size and state is None and episode_start is None:
            starts = self._episode_starts(o)
            kept = self._kept_state
            st = kept if kept is not None and kept.shape[0] == n else np.zeros((n, self.state_size))
            self._kept_state = st
        elif self.state_size:
            if state is None:
                st = np.zeros((n, self.state_size))
                starts = np.ones(n, dtype=bool)
            else:
                st = np.array(state, dtype=np.float64).reshape(n, self.state_size)
                starts = np.zeros(n, dtype=bool)
            if episode_start is not None:
                starts = starts | np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
        u = np.clip(self._act(o, st, starts), -1.0, 1.0).astype(np.float32)
        action = u.reshape(1) if single else u.reshape(n, 1)
        return action, (None if st is None else st.copy())

    def reset(self) -> None:
        """Forget the state kept for plain ``predict(obs)`` calls: the next call starts a new episode."""
        self._kept_state = None
        self._episode_starts.reset()

    def _act(self, obs: np.ndarray, state, starts) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


class ZeroController(Controller):
    """Always commands zero acceleration (the trolley coasts)."""

    name = "zero"

    def _act(self, obs, state, starts):
        return np.zeros(obs.shape[0])


class ConstantController(Controller):
    """Always commands ``action`` (a fraction of a_max, in [-1, 1])."""

    def __init__(self, action: float = 0.0, **kw):
        super().__init__(**kw)
        action = float(action)
        if not (math.isfinite(action) and -1.0 <= action <= 1.0):
            raise ValueError(f"ConstantController.action = {action!r} must be in [-1, 1]")
        self.action = action
        self.name = f"constant_{action:g}"

    def _act(self, obs, state, starts):
        return np.full(obs.shape[0], self.action)


# ---------------------------------------------------------------------------------------------------------------
class _OpenLoopProfileController(Controller):
    """Plans a profile at episode start and follows it through the acceleration action.

    Over control interval k, [t_k, t_k+1] with t_k = k dt, the action is the profile's mean acceleration
    (v(t_k+1) - v(t_k)) / dt / a_max.  Under the env's zero-order hold the trolley's speed then equals the
    profile's at every control instant, exactly, wherever the profile's corners fall, and its position differs
    from the profile's by at most a_max dt^2 / 8 per corner.  (The acceleration sampled at the middle of the
    interval is the same value except on an interval holding a corner; there it leaves a speed error of up to
    a dt / 2 that integrates into centimetres of position error over the cruise.)  The command never reverses
    the trolley against the direction of the move: a drive decelerating to a stop stops at zero speed.
    """

    state_size = 3  # [steps since episode start, planned distance, design rope length]

    def _plan(self, distance: float, rope_length: float):  # pragma: no cover - abstract
        raise NotImplementedError

    def _design_rope_length(self, observed: float) -> float:
        return observed

    def plan_table(self, distance: float, rope_length: float):
        """(positions, velocities) of the plan for ``distance`` [m] and ``rope_length`` [m] at the control
        instants t_k = k dt, k = 0 .. K (K dt past the plan's end; beyond it the plan rests at its end).
        Cached: the open-loop step and :mod:`agents.learning.residual_policy` read these tables."""
        return _per_instance_cache(self, "_table_cache", self._make_table)(float(distance), float(rope_length))

    def _make_table(self, distance: float, rope_length: float):
        profile = self._plan(distance, rope_length)
        n = int(math.ceil(profile.duration / self.control_dt)) + 2
        t = np.arange(n + 1, dtype=float) * self.control_dt
        pos, vel = np.asarray(profile.position(t), dtype=float), np.asarray(profile.velocity(t), dtype=float)
        pos.flags.writeable = False
        vel.flags.writeable = False
        return pos, vel

    def _start_plans(self, d: dict, state, starts) -> None:
        """Rows of ``state`` that start an episode: step 0, the observed distance, the design rope length."""
        for i in np.flatnonzero(starts):
            state[i, 0] = 0.0
            state[i, 1] = d["target_error"][i]
            state[i, 2] = self._design_rope_length(float(d["rope_length"][i]))

    def _act(self, obs, state, starts):
        d = self.decode(obs)
        self._start_plans(d, state, starts)
        out = np.empty(obs.shape[0])
        dt = self.control_dt
        for i in range(obs.shape[0]):
            k = state[i, 0]
            _, vel = self.plan_table(float(state[i, 1]), float(state[i, 2]))
            j = min(int(k), vel.size - 2)
            v0, v1 = vel[j], vel[j + 1]
            a = (v1 - v0) / dt
            # Never reverse: a drive decelerating to a stop stops at zero speed.  (The env's rail-end brake can
            # stop the trolley a few steps before the plan does when a move ends on the rail end; the rest of
            # the planned deceleration would then drive it backwards.)
            direction = math.copysign(1.0, state[i, 1])
            v_obs = float(d["trolley_velocity"][i])
            if direction * v1 >= 0.0 and direction * (v_obs + a * dt) < 0.0:
                a = -v_obs / dt
            out[i] = a / self.max_acceleration
            state[i, 0] = k + 1.0
        return out


class TrapezoidController(_OpenLoopProfileController):
    """Follow a trapezoidal speed profile open loop: accelerate at v_max / accel_time to ``v_max``, cruise,
    decelerate at v_max / decel_time to stop at the target observed at episode start (triangular when the
    distance is too short; see :class:`crane_env.TrapezoidalProfile`).

    Args:
        v_max: cruise speed [m/s], <= the env's max_speed.
        accel_time, decel_time: [s] from rest to v_max and back (decel_time defaults to accel_time); the rates
            must not exceed the env's max_acceleration.
        max_acceleration, max_speed, control_dt, env: the env's limits (see :class:`Controller`).
    """

    def __init__(self, v_max: float = 1.2, accel_time: float = 5.0, decel_time: float | None = None, **kw):
        super().__init__(**kw)
        owner = type(self).__name__
        self.v_max = positive(owner, "v_max", v_max)
        self.accel_time = positive(owner, "accel_time", accel_time)
        self.decel_time = self.accel_time if decel_time is None else positive(owner, "decel_time", decel_time)
        if self.v_max > self.max_speed * (1 + 1e-12):
            raise ValueError(f"{owner}.v_max = {v_max!r} m/s exceeds the env's max_speed = {self.max_speed:g} m/s")
        for name, tau in (("accel_time", self.accel_time), ("decel_time", self.decel_time)):
            if self.v_max / tau > self.max_acceleration * (1 + 1e-12):
                raise ValueError(
                    f"{owner}.{name} = {tau!r} s gives an acceleration v_max / {name} = {self.v_max / tau:.4g} "
                    f"m/s^2 above the env's max_acceleration = {self.max_acceleration:g} m/s^2; it must be >= "
                    f"{self.v_max / self.max_acceleration:.4g} s")
        self.name = f"trapezoid_{self.v_max:g}"
        self._cached_plan = lru_cache(maxsize=256)(self._make_plan)

    def plan(self, start: float, target: float, rope_length: float = NOMINAL_ROPE_LENGTH):
        """The profile this controller follows for a move from ``start`` to ``target`` (positions [m])."""
        return self._make_plan(float(target) - float(start), float(rope_length), start=float(start))

    def _trapezoid(self, distance: float, start: float = 0.0) -> TrapezoidalProfile:
        return TrapezoidalProfile(start=start, end=start + distance, v_max=self.v_max, accel_time=self.accel_time,
                                  decel_time=self.decel_time)

    def _make_plan(self, distance: float, rope_length: float, start: float = 0.0):
        return self._trapezoid(distance, start)

    def _plan(self, distance, rope_length):
        return self._cached_plan(distance, rope_length)


class ShapedController(TrapezoidController):
    """The trapezoid of :class:`TrapezoidController` convolved with an input shaper (``"zv"``, ``"zvd"`` or
    ``"ei"``, :data:`crane_env.physics.profiles.SHAPERS`) tuned to the pendulum frequency sqrt(g / l).

    Args:
        shaper: "zv" (two impulses, zero residual swing at the design frequency), "zvd" (three, robust to
            frequency errors) or "ei" (three, extra-insensitive with residual ``vtol`` at the design frequency).
        v_max, accel_time, decel_time: the trapezoid (defaults: the paper's 1.2 m/s, 5 s).
        design_rope_length: the rope length l [m] the shaper is tuned for; None reads the true one from the
            observation at episode start.  A wrong value shows the shaper's robustness.
        zeta: damping ratio of the swing mode (0: the pendulum is undamped).
        vtol: tolerated residual vibration of the EI shaper.
        gravity: g [m/s^2].
    """

    def __init__(self, shaper: str = "zv", v_max: float = 1.2, accel_time: float = 5.0,
                 decel_time: float | None = None, design_rope_length: float | None = None, *, zeta: float = 0.0,
                 vtol: float = 0.05, gravity: float = 9.81, **kw):
        if shaper not in SHAPERS:
            raise ValueError(f"ShapedController.shaper = {shaper!r} must be one of {sorted(SHAPERS)}")
        super().__init__(v_max=v_max, accel_time=accel_time, decel_time=decel_time, **kw)
        self.shaper = shaper
        self.design_rope_length = (None if design_rope_length is None
                                   else positive("ShapedController", "design_rope_length", design_rope_length))
        self.gravity = positive("ShapedController", "gravity", gravity)
        if not 0.0 <= float(zeta) < 1.0:
            raise ValueError(f"ShapedController.zeta = {zeta!r} must be in [0, 1)")
        self.zeta = float(zeta)
        self.vtol = float(vtol)
        self.name = shaper if design_rope_length is None else f"{shaper}_{self.design_rope_length:g}m"

    def shaper_impulses(self, rope_length: float):
        """(amplitudes, times) of the shaper for a rope of ``rope_length`` [m]."""
        omega = math.sqrt(self.gravity / rope_length)
        if self.shaper == "ei":
            return SHAPERS["ei"](omega, self.zeta, self.vtol)
        return SHAPERS[self.shaper](omega, self.zeta)

    def _design_rope_length(self, observed: float) -> float:
        return observed if self.design_rope_length is None else self.design_rope_length

    def plan(self, start: float, target: float, rope_length: float = NOMINAL_ROPE_LENGTH):
        """The shaped profile for a move from ``start`` to ``target``, the rope being ``rope_length`` long (used
        only when ``design_rope_length`` is None)."""
        return self._make_plan(float(target) - float(start), self._design_rope_length(float(rope_length)),
                               start=float(start))

    def _make_plan(self, distance: float, rope_length: float, start: float = 0.0):
        amps, times = self.shaper_impulses(rope_length)
        return ShapedProfile(self._trapezoid(distance, start), amps, times)


class FastShapedController(ShapedController):
    """The input-shaped move at the shortest ramp its shaper allows within the env's a_max.

    :class:`ShapedController` shapes a trapezoid that already accelerates at up to a_max, and the shaper then
    stretches each ramp by its length (half a swing period for ZV).  Here the base trapezoid's ramp time tau is
    the shortest whose *shaped* acceleration stays within a_max (:func:`crane_env.physics.profiles.fastest_shaped_ramp_time`):
    for ZV with tau shorter than half the swing period, a ramp at 2 a_max, so the shaped move accelerates at
    a_max for v_max / (2 a_max), coasts, and accelerates at a_max again half a swing period after it started
    (a two-pulse, bang-coast-bang acceleration).  Nominal move (evaluate.py): within 0.02 m of the target from
    23.3 s instead of ZV's 26.8 s, residual swing 0.003 deg; the price is a harder ride (peak swing 4.1 deg
    against 1.4, W_k-weighted cabin vibration 1.8 mm/s^2 against 0.24).  tau is chosen per plan (it depends
    on the rope length).  Arguments as :class:`ShapedController` without ``accel_time``; names ``zv_fast``,
    ``zvd_fast``, ``ei_fast`` (``zv_fast_5.7m`` with a design rope length).
    """

    def __init__(self, shaper: str = "zv", v_max: float = 1.2, design_rope_length: float | None = None, **kw):
        # accel_time: a placeholder that passes ShapedController's rate check; tau is chosen per plan.
        super().__init__(shaper, v_max=v_max, accel_time=1e9, design_rope_length=design_rope_length, **kw)
        self.accel_time = self.decel_time = None
        suffix = "" if design_rope_length is None else f"_{self.design_rope_length:g}m"
        self.name = f"{shaper}_fast{suffix}"

    def ramp_time(self, rope_length: float) -> float:
        """tau [s]: the base trapezoid's ramp time for a rope of ``rope_length`` [m]."""
        amps, times = self.shaper_impulses(rope_length)
        return fastest_shaped_ramp_time(amps, times, self.v_max, self.max_acceleration)

    def _make_plan(self, distance: float, rope_length: float, start: float = 0.0):
        amps, times = self.shaper_impulses(rope_length)
        tau = fastest_shaped_ramp_time(amps, times, self.v_max, self.max_acceleration)
        base = TrapezoidalProfile(start=start, end=start + distance, v_max=self.v_max, accel_time=tau,
                                  decel_time=tau)
        return ShapedProfile(base, amps, times)


def paper_profiles(**kw) -> dict:
    """The paper's three trolley speed patterns (Figure 4): 0.4, 0.8 and 1.2 m/s, 5 s acceleration and
    deceleration, as {name: TrapezoidController}."""
    ctrls = [TrapezoidController(v_max=v, accel_time=5.0, decel_time=5.0, **kw) for v in (0.4, 0.8, 1.2)]
    return {c.name: c for c in ctrls}


# ---------------------------------------------------------------------------------------------------------------
class LQRController(Controller):
    """Discrete-time LQR on the linearised trolley + pendulum, with a speed limit built in.

    Model (about the hanging equilibrium, the beam taken rigid), input the trolley acceleration a [m/s^2]::

        state s = [e, v, theta, theta'],  e = x_c - target
        e' = v,  v' = a,  theta'' = -(g / l) theta - a / l

    discretised with the zero-order hold of the control period (``scipy.linalg.expm``), then
    ``scipy.linalg.solve_discrete_are`` with Q = diag(q_position, q_velocity, q_swing, q_swing_rate) and R = r
    gives u = -K s.  The default weights follow Bryson's rule (1 / acceptable excursion^2): e 1 m, v 1 m/s,
    theta 0.032 rad (1.8 deg), theta' 0.1 rad/s, a 0.3 m/s^2, picked from a grid (q_position 0.5..4,
    q_velocity 0.1..1, q_swing and q_swing_rate 10..1000) as the setting whose settle time on the nominal move
    stays about the same for 3, 5.7 and 12 m ropes (docs/evaluation.md).  The gain is recomputed for the rope
    length observed (cached per length).

    Far from the target the error fed back is clipped to +-e_max = speed_margin v_max K_v / K_e: with theta = 0
    the closed loop then settles on the cruise speed speed_margin v_max instead of asking for more than the
    trolley can give.  The command is saturated to [-a_max, a_max] and cut so that |v + a dt| <= v_max.
    """

    name = "lqr"

    def __init__(self, q_position: float = 1.0, q_velocity: float = 1.0, q_swing: float = 1e3,
                 q_swing_rate: float = 1e2, r: float = 1.0 / 0.3 ** 2, *, speed_margin: float = 0.98,
                 gravity: float = 9.81, **kw):
        super().__init__(**kw)
        owner = "LQRController"
        self.q = np.array([positive(owner, "q_position", q_position), positive(owner, "q_velocity", q_velocity),
                           positive(owner, "q_swing", q_swing), positive(owner, "q_swing_rate", q_swing_rate)])
        self.r = positive(owner, "r", r)
        if not 0.0 < float(speed_margin) <= 1.0:
            raise ValueError(f"LQRController.speed_margin = {speed_margin!r} must be in (0, 1]")
        self.speed_margin = float(speed_margin)
        self.gravity = positive(owner, "gravity", gravity)
        self._gains: dict[float, np.ndarray] = {}
        cfg = self.env_config
        moving_rope = cfg is not None and (cfg.sensors_active or cfg.hoist_control
                                           or cfg.target_rope_length is not None
                                           or cfg.target_rope_length_range is not None)
        #: The gain is scheduled on the observed rope length rounded to this [m]: exact (1e-9) on the ideal
        #: crane, 1 mm where the rope reading is noisy or the rope moves (one Riccati solve per millimetre).
        self.gain_resolution = 1e-3 if moving_rope else 1e-9

    def model(self, rope_length: float):
        """Continuous (A, B) of the linearised trolley + pendulum for a rope of ``rope_length`` [m]."""
        lp = float(rope_length)
        a = np.array([[0.0, 1.0, 0.0, 0.0],
                      [0.0, 0.0, 0.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0],
                      [0.0, 0.0, -self.gravity / lp, 0.0]])
        b = np.array([[0.0], [1.0], [0.0], [-1.0 / lp]])
        return a, b

    def discrete_model(self, rope_length: float):
        """(A_d, B_d) under the zero-order hold of the control period."""
        a, b = self.model(rope_length)
        m = np.zeros((5, 5))
        m[:4, :4] = a
        m[:4, 4:] = b
        e = scipy.linalg.expm(m * self.control_dt)
        return e[:4, :4], e[:4, 4:]

    def gain(self, rope_length: float) -> np.ndarray:
        """The LQR gain K (shape (4,)) for a rope of ``rope_length`` [m]: u = -K s."""
        res = self.gain_resolution
        key = round(float(rope_length), 9) if res <= 1e-9 else round(round(float(rope_length) / res) * res, 9)
        k = self._gains.get(key)
        if k is None:
            if not (math.isfinite(key) and key > 0):
                raise ValueError(f"LQRController: rope length {rope_length!r} m must be a finite number > 0")
            ad, bd = self.discrete_model(key)
            q = np.diag(self.q)
            r = np.array([[self.r]])
            p = scipy.linalg.solve_discrete_are(ad, bd, q, r)
            k = np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad).reshape(4)
            self._gains[key] = k
        return k

    def closed_loop_poles(self, rope_length: float) -> np.ndarray:
        """Eigenvalues of A_d - B_d K (all inside the unit circle)."""
        ad, bd = self.discrete_model(rope_length)
        return np.linalg.eigvals(ad - bd @ self.gain(rope_length)[None, :])

    def _act(self, obs, state, starts):
        d = self.decode(obs)
        out = np.empty(obs.shape[0])
        vmax = self.max_speed
        for i in range(obs.shape[0]):
            k = self.gain(float(d["rope_length"][i]))
            e_max = self.speed_margin * vmax * abs(k[1] / k[0])
            e = float(np.clip(-d["target_error"][i], -e_max, e_max))
            v = float(d["trolley_velocity"][i])
            u = -(k[0] * e + k[1] * v + k[2] * d["swing_angle"][i] + k[3] * d["swing_rate"][i])
            u = min(max(u, -self.max_acceleration), self.max_acceleration)
            u = min(max(u, (-vmax - v) / self.control_dt), (vmax - v) / self.control_dt)
            out[i] = u / self.max_acceleration
        return out


class TrackingLQRController(FastShapedController):
    """Two-degree-of-freedom control: the ``zv_fast`` plan as feed-forward, LQR on the deviation from it.

    The classical rival of the shipped residual PPO policy, with the same structure (a planned move plus
    feedback).  At episode start it plans the :class:`FastShapedController` move and propagates it through the
    linearised trolley + pendulum of :class:`LQRController` under the zero-order hold, which gives the planned
    state s_plan,k = [e, v, theta, theta'] at every control instant (the swing the plan itself causes between
    its pulses included).  The command is

        a_k = a_plan,k - K (s_k - s_plan,k)

    with K the LQR gain for the observed rope length (same weights as ``LQRController``), saturated to
    [-a_max, a_max] and cut so that |v + a dt| <= v_max.  After the plan ends it is LQR regulation at the target.

    Args:
        shaper: the feed-forward's shaper ("zv" by default: ``zv_fast_lqr``).
        lqr: the :class:`LQRController` whose model and gains are used (default weights if None).
        Others as :class:`FastShapedController`.
    """

    def __init__(self, shaper: str = "zv", v_max: float = 1.2, *, lqr: "LQRController | None" = None, **kw):
        super().__init__(shaper, v_max=v_max, **kw)
        limits = dict(max_acceleration=self.max_acceleration, max_speed=self.max_speed, control_dt=self.control_dt)
        self.lqr = LQRController(**limits) if lqr is None else lqr
        self.name = f"{shaper}_fast_lqr"

    def planned_states(self, distance: float, rope_length: float):
        """(accelerations a_plan,k [m/s^2] (K,), planned states s_plan,k (K + 1, 4)) of the linearised model
        driven by the plan from rest: s = [x - target, v, theta, theta']."""
        return _per_instance_cache(self, "_states_cache", self._make_states)(float(distance), float(rope_length))

    def _make_states(self, distance: float, rope_length: float):
        pos, vel = self.plan_table(distance, rope_length)
        acc = np.diff(vel) / self.control_dt
        ad, bd = self.lqr.discrete_model(rope_length)
        states = np.empty((pos.size, 4))
        states[0] = [pos[0] - distance, vel[0], 0.0, 0.0]
        for k in range(acc.size):
            states[k + 1] = ad @ states[k] + bd[:, 0] * acc[k]
        states[:, 0] = pos - distance  # the exact positions of the plan (the propagation agrees to rounding)
        acc.flags.writeable = False
        states.flags.writeable = False
        return acc, states

    def _act(self, obs, state, starts):
        d = self.decode(obs)
        self._start_plans(d, state, starts)
        out = np.empty(obs.shape[0])
        vmax, dt = self.max_speed, self.control_dt
        for i in range(obs.shape[0]):
            k = int(state[i, 0])
            acc, plan = self.planned_states(float(state[i, 1]), float(state[i, 2]))
            j = min(k, acc.size)
            a_ff = acc[j] if j < acc.size else 0.0
            ref = plan[min(j, plan.shape[0] - 1)]
            if j >= acc.size:  # past the plan: regulate about the target at rest
                ref = np.zeros(4)
            gain = self.lqr.gain(float(d["rope_length"][i]))
            v = float(d["trolley_velocity"][i])
            s_obs = np.array([-d["target_error"][i], v, d["swing_angle"][i], d["swing_rate"][i]])
            u = a_ff - float(gain @ (s_obs - ref))
            u = min(max(u, -self.max_acceleration), self.max_acceleration)
            u = min(max(u, (-vmax - v) / dt), (vmax - v) / dt)
            out[i] = u / self.max_acceleration
            state[i, 0] = k + 1.0
        return out


# ---------------------------------------------------------------------------------------------------------------
#: The baselines evaluate.py runs, in its table order.
BASELINE_NAMES = ("trapezoid_0.4", "trapezoid_0.8", "trapezoid_1.2", "zv", "zvd", "ei", "zv_5.7m", "zvd_5.7m",
                  "ei_5.7m", "zv_fast", "zvd_fast", "lqr", "zv_fast_lqr")


def baseline_controllers(names=None, **kw) -> dict:
    """{name: controller} for the baselines ``names`` (default :data:`BASELINE_NAMES`): the paper's three
    trapezoids, ZV/ZVD/EI on the 1.2 m/s, 5 s trapezoid told the true rope length (read from the observation)
    and told the nominal 5.7 m (``*_5.7m``), ZV and ZVD on the shortest ramps they allow within a_max
    (``*_fast``, :class:`FastShapedController`), LQR, and LQR tracking the ZV one (``zv_fast_lqr``,
    :class:`TrackingLQRController`).  ``kw``: the env limits (see :class:`Controller`)."""
    names = BASELINE_NAMES if names is None else tuple(names)
    out = {}
    for name in names:
        if name.startswith("trapezoid_"):
            try:
                v = float(name.split("_", 1)[1])
            except ValueError:
                raise ValueError(f"unknown controller {name!r}: trapezoid_<v_max in m/s>, e.g. trapezoid_1.2") \
                    from None
            ctrl = TrapezoidController(v_max=v, accel_time=5.0, **kw)
        elif name in SHAPERS:
            ctrl = ShapedController(name, v_max=1.2, accel_time=5.0, **kw)
        elif name.endswith("_fast") and name[:-5] in SHAPERS:
            ctrl = FastShapedController(name[:-5], v_max=1.2, **kw)
        elif name.endswith("_fast_lqr") and name[:-9] in SHAPERS:
            ctrl = TrackingLQRController(name[:-9], v_max=1.2, **kw)
        elif name.split("_", 1)[0] in SHAPERS and name.endswith("m"):
            shaper, length = name.split("_", 1)
            try:
                lp = float(length[:-1])
            except ValueError:
                raise ValueError(f"unknown controller {name!r}: <shaper>_<rope length>m, e.g. zvd_5.7m") from None
            ctrl = ShapedController(shaper, v_max=1.2, accel_time=5.0, design_rope_length=lp, **kw)
        elif name == "lqr":
            ctrl = LQRController(**kw)
        elif name == "zero":
            ctrl = ZeroController(**kw)
        else:
            raise ValueError(f"unknown controller {name!r}; known: {', '.join(BASELINE_NAMES)}, zero, "
                             "trapezoid_<v>, <zv|zvd|ei>_<l>m, <zv|zvd|ei>_fast, <zv|zvd|ei>_fast_lqr")
        out[name] = ctrl
    return out
