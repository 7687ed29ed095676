"""VecEnv wrappers of the training recipes (``vec_env_wrapper`` in ``agents/hyperparams/*.yml``, rl-zoo3 too):

* :class:`FineFeatures`: appends :func:`agents.learning.features.fine_features` to the observation;
* :class:`SettleReward`: a training-time reward term pricing distance and swing and paying for being settled;
* :class:`VecEpisodeMix`: training episodes pushed toward chosen difficulties (hoist, knock while parked, slow drive,
  length offset) at the ends of the env's own ranges, through per-episode reset options;
* :class:`VecTargetMix`, :class:`VecFeedforwardResidual`: the batched forms of the per-env wrappers
  :class:`agents.learning.wrappers.TargetMix` and :class:`agents.learning.residual_policy.FeedforwardResidual`
  (same observations, rewards and actions for the same seeds: ``tests/test_field_learning_batched.py``), which
  ``train.py --vec batched`` puts in their place (:data:`BATCHED_EQUIVALENTS`).

:class:`agents.learning.rival_residual.RivalResidual` (residual learning on a classical rival) is another one.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnvWrapper

from crane_env.envs.spec import OBS_SIZE, is_settled
from crane_env.physics.checks import number, positive

from .features import N_FINE_FEATURES, fine_feature_scales, fine_features
from .residual_policy import N_INPUTS, _check_scale, compose, make_feedforward, residual_inputs

__all__ = ["BATCHED_EQUIVALENTS", "DoneTimeReward", "EPISODE_FAMILIES", "FineFeatures", "ResidualVecEnvWrapper",
           "SettleReward", "VecEpisodeMix", "VecFeedforwardResidual", "VecTargetMix", "batched_base"]

#: The batched VecEnv wrapper that ``train.py --vec batched`` uses in place of a per-env ``env_wrapper`` entry
#: (class paths; the entry's arguments are passed on unchanged).
BATCHED_EQUIVALENTS = {
    "agents.learning.wrappers.TargetMix": "agents.learning.vec_wrappers.VecTargetMix",
    "agents.learning.residual_policy.FeedforwardResidual": "agents.learning.vec_wrappers.VecFeedforwardResidual",
}


def batched_base(venv, owner: str):
    """The :class:`~agents.learning.sb3_vec_env.BatchedCraneVecEnv` under ``venv`` (ValueError naming ``owner``
    when there is none)."""
    from .sb3_vec_env import BatchedCraneVecEnv

    base = venv.unwrapped
    if not isinstance(base, BatchedCraneVecEnv):
        raise ValueError(f"{owner} needs the batched crane VecEnv underneath (train.py --vec batched, "
                         f"agents.learning.sb3_vec_env.make_batched_vec_env), got {type(base).__name__}")
    return base


class VecTargetMix(VecEnvWrapper):
    """Batched :class:`agents.learning.wrappers.TargetMix`: with probability ``p_rail_end`` an episode's target is
    the far rail end.  Each env has its own random stream, seeded as TargetMix seeds it (``[seed + i, 0x7A16]`` at
    the first seeded reset), so the same seeds give the same episodes as Monitor + TargetMix per env.  Needs
    the batched crane VecEnv with adapter resets (``make_batched_vec_env(..., adapter_resets=True)``; train.py
    builds it so): it sets the target through the reset options of every episode, autoresets included."""

    #: train.py builds the batched env with adapter resets for a recipe holding this wrapper.
    needs_reset_options = True

    def __init__(self, venv, p_rail_end: float = 0.25):
        super().__init__(venv)
        self.p_rail_end = number("TargetMix", "p_rail_end", p_rail_end, low=0.0, high=1.0)
        base = batched_base(venv, "VecTargetMix")
        self.rail_end = float(base.venv.rail_limits[1])
        self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        base.add_reset_options(self._episode_options)

    def _episode_options(self, rows, seeds, options) -> None:
        for i, seed, opts in zip(rows, seeds, options):
            if seed is not None:
                self._rngs[i] = np.random.default_rng([int(seed), 0x7A16])
            if self._rngs[i].random() < self.p_rail_end:
                opts.setdefault("target", self.rail_end)

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


#: The difficulties :class:`VecEpisodeMix` can push an episode toward.
EPISODE_FAMILIES = ("hoist", "knock_parked", "drive", "length_offset", "knock_rest")


class VecEpisodeMix(VecEnvWrapper):
    """Training episodes weighted toward chosen difficulties: at every reset (autoresets included) an env's
    episode is, with probability ``p[family]`` (one family per episode at most; the probabilities sum to at most
    1), pushed to the hard end of the env's own distribution in one respect, the rest drawn from it as usual:

    * ``hoist``: the rope from one end of ``rope_length_range`` to the other end of ``target_rope_length_range``
      (either way, at random);
    * ``knock_parked``: one knock (instead of the drawn ones) at a time uniform in ``knock_time`` [s] (after the
      move, by default), of an impulse uniform in ``knock_impulse`` [N s] (default: the upper half of the env's
      ``knock_impulse_range``) with a random sign;
    * ``drive``: the drive's dead time and lag at the top of ``drive_delay_range`` / ``drive_time_constant_range``;
    * ``length_offset``: the pendulum length offset at the top of ``pendulum_length_offset_range``;
    * ``knock_rest``: no move (the trolley starts at the target, uniform over the positions both
      ``start_range`` and ``target_range`` allow) and one knock as in ``knock_parked``: the recovery after a
      knock without the move before it, so that short training episodes (``episode_time_limit`` a little above
      ``knock_time``'s end) spend their steps where a knock recovery is learnt.

    Each env has its own random stream (``[seed + i, 0xE915]`` at a seeded reset), so the same seeds give the same
    episodes.  Needs the batched crane VecEnv with adapter resets (train.py builds it so:
    :attr:`needs_reset_options`).  Observations, rewards and actions are passed through."""

    needs_reset_options = True

    def __init__(self, venv, p: dict | None = None, knock_time=(35.0, 100.0), knock_impulse=None):
        super().__init__(venv)
        owner = "VecEpisodeMix"
        p = dict(p or {})
        unknown = sorted(set(p) - set(EPISODE_FAMILIES))
        if unknown:
            raise ValueError(f"{owner}.p: unknown families {unknown}; known: {list(EPISODE_FAMILIES)}")
        self.p = {k: number(owner, f"p[{k}]", v, low=0.0, high=1.0) for k, v in p.items()}
        if sum(self.p.values()) > 1.0 + 1e-12:
            raise ValueError(f"{owner}.p: the probabilities sum to {sum(self.p.values())} > 1")
        base = batched_base(venv, owner)
        self.config = base.venv.config
        c = self.config
        lo, hi = (float(x) for x in c.knock_impulse_range)
        self.knock_impulse = tuple(float(x) for x in (knock_impulse or (0.5 * (lo + hi), hi)))
        self.knock_time = tuple(float(x) for x in knock_time)
        for name, pair in (("knock_time", self.knock_time), ("knock_impulse", self.knock_impulse)):
            if len(pair) != 2 or not (0.0 <= pair[0] <= pair[1]):
                raise ValueError(f"{owner}.{name} must be a (low, high) pair with 0 <= low <= high, got {pair}")
        needs = {"hoist": ("rope_length_range", "target_rope_length_range"),
                 "drive": ("drive_delay_range", "drive_time_constant_range"),
                 "length_offset": ("pendulum_length_offset_range",)}
        for family, fields in needs.items():
            missing = [f for f in fields if self.p.get(family, 0.0) > 0.0 and getattr(c, f) is None]
            if missing:
                raise ValueError(f"{owner}: family {family!r} needs the env's {missing} (None here)")
        self._families = list(self.p)
        self._cumulative = np.cumsum([self.p[k] for k in self._families])
        self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        self.counts = dict.fromkeys(EPISODE_FAMILIES, 0)
        base.add_reset_options(self._episode_options)

    def _episode_options(self, rows, seeds, options) -> None:
        c = self.config
        for i, seed, opts in zip(rows, seeds, options):
            if seed is not None:
                self._rngs[i] = np.random.default_rng([int(seed), 0xE915])
            rng = self._rngs[i]
            k = int(np.searchsorted(self._cumulative, rng.random(), side="right"))
            if k >= len(self._families):
                continue  # the plain field draw
            family = self._families[k]
            self.counts[family] += 1
            if family == "hoist":
                up = rng.random() < 0.5
                opts.setdefault("rope_length", float(c.rope_length_range[1 if up else 0]))
                opts.setdefault("target_rope_length", float(c.target_rope_length_range[0 if up else 1]))
            elif family in ("knock_parked", "knock_rest"):
                if family == "knock_rest":
                    x = self._rest_position(rng)
                    opts.setdefault("start", x)
                    opts.setdefault("target", x)
                t = float(rng.uniform(*self.knock_time))
                j = float(rng.uniform(*self.knock_impulse)) * (1.0 if rng.random() < 0.5 else -1.0)
                opts.setdefault("knocks", [[t, j]])
            elif family == "drive":
                opts.setdefault("drive_delay", float(c.drive_delay_range[1]))
                opts.setdefault("drive_time_constant", float(c.drive_time_constant_range[1]))
            else:
                opts.setdefault("pendulum_length_offset", float(c.pendulum_length_offset_range[1]))

    def _rest_position(self, rng) -> float:
        """A trolley position both the env's start and target draws allow (its nominal target if none)."""
        c = self.config
        ranges = [r for r in (c.start_range, c.target_range) if r is not None]
        if not ranges:
            return float(c.target)
        lo, hi = max(r[0] for r in ranges), min(r[1] for r in ranges)
        return float(rng.uniform(lo, hi)) if lo <= hi else float(c.target)

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


class ResidualVecEnvWrapper(VecEnvWrapper):
    """The step of a batched residual wrapper (:class:`agents.learning.vec_wrappers.VecFeedforwardResidual`,
    :class:`agents.learning.rival_residual.RivalResidual`): the agent's action u_rl is a correction to a base
    command (a plan's, a rival's), one base per env, started again when its env resets; the command sent is
    ``compose(u_base, applied, residual_scale)``, the training-time price ``-residual_penalty * applied^2 * dt``
    (``info["reward_residual"]``, added to the Monitor-style episode return too), and
    ``info["terminal_observation"]`` carries the inputs of the episode's last observation on the old base.

    A subclass calls :meth:`_setup` and gives ``_base(obs, state, starts) -> (u_base (n,), inputs (n, k), state)``
    and ``_new_state(n)``; it may give ``_applied(u_rl)`` (the correction applied, in units of residual_scale;
    default clip(u_rl, -1, 1)), ``_sent(state, actions)`` (after the command is chosen; default: nothing) and
    ``_step_info(i, info)`` (more info entries), and names ``owner`` (for errors) and ``base_key`` (the info key
    of the base command)."""

    owner = "ResidualVecEnvWrapper"
    base_key = "base_action"

    def _setup(self, residual_scale: float, residual_penalty: float, control_dt: float, n_inputs: int) -> None:
        self.residual_scale = _check_scale(residual_scale, self.owner)
        self.residual_penalty = number(self.owner, "residual_penalty", residual_penalty, low=0.0)
        self.control_dt = float(control_dt)
        n = self.num_envs
        self._state = self._new_state(n)
        self._u_base = np.zeros(n)
        self._u_rl = np.zeros(n)
        self._applied = np.zeros(n)
        self._inputs = np.zeros((n, n_inputs), dtype=np.float32)
        self._penalty_sum = np.zeros(n)

    # -- what a subclass gives ------------------------------------------------------------------------------------
    def _base(self, obs, state, starts):
        raise NotImplementedError

    def _new_state(self, n: int):
        raise NotImplementedError

    def _applied_correction(self, u_rl: np.ndarray) -> np.ndarray:
        return np.clip(u_rl, -1.0, 1.0)

    def _sent(self, state, actions):
        return state

    def _step_info(self, i: int, info: dict) -> None:
        pass

    # -- the VecEnv ----------------------------------------------------------------------------------------------
    def reset(self):
        obs = self.venv.reset()
        n = self.num_envs
        self._penalty_sum[:] = 0.0
        self._u_base, self._inputs, self._state = self._base(obs, self._new_state(n), np.ones(n, dtype=bool))
        return self._inputs

    def step_async(self, actions) -> None:
        u_rl = np.asarray(actions, dtype=np.float64).reshape(self.num_envs)
        if not np.isfinite(u_rl).all():
            raise ValueError(f"{self.owner}: the actions must be finite, got {u_rl.tolist()!r}")
        self._u_rl = u_rl
        self._applied = self._applied_correction(u_rl)
        a = compose(self._u_base, self._applied, self.residual_scale).astype(np.float32).reshape(self.num_envs, 1)
        self._state = self._sent(self._state, a)
        self.venv.step_async(a)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        n = self.num_envs
        rewards = np.asarray(rewards, dtype=np.float64).copy()
        done_rows = np.flatnonzero(dones)
        last = np.array(obs, dtype=np.float64)
        for i in done_rows:
            last[i] = infos[i]["terminal_observation"]
        # every env's base goes on (the finished ones' on their last observation, for the terminal inputs) ...
        u_base, inputs, state = self._base(last, self._state, np.zeros(n, dtype=bool))
        for i in range(n):
            info = infos[i]
            info[self.base_key] = float(self._u_base[i])
            info["residual_action"] = float(self._u_rl[i])
            self._step_info(i, info)
            if self.residual_penalty > 0.0:
                applied = float(self._applied[i])
                term = -self.residual_penalty * applied * applied * self.control_dt
                info["reward_residual"] = term
                rewards[i] += term
                self._penalty_sum[i] += term
                if dones[i] and "episode" in info:
                    info["episode"] = dict(info["episode"], r=info["episode"]["r"] + self._penalty_sum[i])
        if done_rows.size:
            # ... and the finished ones start again on their reset observation
            for i in done_rows:
                infos[i]["terminal_observation"] = inputs[i].copy()
            u0, x0, s0 = self._base(np.asarray(obs)[done_rows], self._new_state(done_rows.size),
                                    np.ones(done_rows.size, dtype=bool))
            u_base[done_rows], inputs[done_rows], state[done_rows] = u0, x0, s0
            self._penalty_sum[done_rows] = 0.0
        self._u_base, self._state, self._inputs = u_base, state, inputs
        return inputs, rewards.astype(np.float32), dones, infos


class VecFeedforwardResidual(ResidualVecEnvWrapper):
    """Batched :class:`agents.learning.residual_policy.FeedforwardResidual` (same arguments, observations,
    rewards, infos and composed actions): the agent's action is a correction u_rl to a feed-forward plan, one
    plan per env, started again when its env resets (``info["terminal_observation"]`` carries the features of
    the episode's last observation on the old plan, as the per-env wrapper under DummyVecEnv gives them).
    Works over any VecEnv of LadleCrane's 9 raw observations.  The step: :class:`ResidualVecEnvWrapper`."""

    owner = "VecFeedforwardResidual"
    base_key = "feedforward_action"

    def __init__(self, venv, feedforward: str = "zv_fast", residual_scale: float = 0.5,
                 residual_penalty: float = 0.0):
        if venv.observation_space.shape != (OBS_SIZE,):
            raise ValueError(f"VecFeedforwardResidual needs LadleCrane's {OBS_SIZE} raw observations, got shape "
                             f"{venv.observation_space.shape}")
        super().__init__(venv, observation_space=spaces.Box(-100.0, 100.0, shape=(N_INPUTS,), dtype=np.float32),
                         action_space=spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
        self.feedforward_name = str(feedforward)
        limits = {k: float(venv.get_attr(k, [0])[0]) for k in ("max_acceleration", "max_speed", "control_dt")}
        self.feedforward = make_feedforward(self.feedforward_name, **limits)
        self._setup(residual_scale, residual_penalty, limits["control_dt"], N_INPUTS)

    def _new_state(self, n: int):
        return None  # residual_inputs starts every plan

    def _base(self, obs, state, starts):
        return residual_inputs(self.feedforward, obs, state, starts)


class FineFeatures(VecEnvWrapper):
    """Observation features for precision: appends :func:`~agents.learning.features.fine_features`' four
    entries to the 9 raw ones (also to ``info["terminal_observation"]``).  ``load_policy`` applies the same
    function to raw observations, so a policy trained with it still takes raw observations.

    ``scales``: position_scale (0.25 m), speed_scale (0.1), offset_scale (0.02 m), offset_rate_scale (0.02 m/s).
    """

    def __init__(self, venv, **scales):
        self.scales = fine_feature_scales(**scales)
        if venv.observation_space.shape != (OBS_SIZE,):
            raise ValueError(f"FineFeatures needs LadleCrane's {OBS_SIZE} raw observations, got shape "
                             f"{venv.observation_space.shape}")
        low = np.concatenate([venv.observation_space.low, -np.ones(N_FINE_FEATURES, np.float32)])
        high = np.concatenate([venv.observation_space.high, np.ones(N_FINE_FEATURES, np.float32)])
        super().__init__(venv, observation_space=spaces.Box(low, high, dtype=np.float32))

    def reset(self):
        return fine_features(self.venv.reset(), **self.scales)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                info["terminal_observation"] = fine_features(info["terminal_observation"], **self.scales)
        return fine_features(obs, **self.scales), rewards, dones, infos


class _RewardTerm(VecEnvWrapper):
    """A training-time reward term read from ``info``: per step ``keep * r_env + term(info, dt)`` (dt the step's
    length from ``info["time"]``), and the Monitor's episode return (inside) made the same sum, so that
    ``ep_rew_mean`` and the evaluation that keeps the best model see the reward that is optimised."""

    keep_env_reward = 1.0

    def __init__(self, venv):
        super().__init__(venv)
        self._prev_time = np.zeros(self.num_envs)
        self._episode_sum = np.zeros(self.num_envs)

    def term(self, info: dict, dt: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def reset(self):
        self._prev_time[:] = 0.0
        self._episode_sum[:] = 0.0
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        rewards = np.array(rewards, dtype=np.float64) * self.keep_env_reward
        for i, info in enumerate(infos):
            t = info["time"]
            term = self.term(info, t - self._prev_time[i])
            rewards[i] += term
            self._episode_sum[i] += term
            self._prev_time[i] = t
            if dones[i]:
                if "episode" in info:
                    info["episode"] = dict(info["episode"], r=self.keep_env_reward * info["episode"]["r"]
                                           + self._episode_sum[i])
                self._prev_time[i] = 0.0
                self._episode_sum[i] = 0.0
        return obs, rewards.astype(np.float32), dones, infos


class SettleReward(_RewardTerm):
    """Training-time reward term: a price on distance to the target and on any swing, down to millimetres,
    and a bonus while settled.  Per control step of length dt it adds

        - dt * [ arrive_weight * (|e| / distance_scale + 1 - exp(-|e| / position_scale))
                 + swing_weight * 2 (sqrt(1 + A / swing_scale) - 1) ]  +  dt * settle_bonus * [settled]

    with e the trolley's distance to the target [m] and A = l_p sqrt((theta - theta_a)^2 + (theta' / omega)^2)
    the amplitude of the payload's free swing [m]: its oscillation about the angle theta_a = -atan(a / g) at
    which it would hang still under the trolley's current acceleration a (omega = sqrt(g / l_p)).  Once the
    trolley stops, theta_a = 0 and A is the whole swing; during a constant acceleration the steady tilt is
    not charged, only the oscillation on top of it, so a hard but clean (input-shaped) deceleration costs
    nothing and a jerky one costs what it leaves swinging.

    * The first term is a price on distance, paid every second: linear over the whole rail (so that every
      state tells which way is better, and a policy that stays put, say pushing against the rail end where
      nothing swings, pays most), plus a step of ``arrive_weight`` per second that falls to zero over the
      last few ``position_scale`` (a sharp price on a centimetre position error).  Together they give the
      time pressure that the env's ``time`` term gives only when episodes end on delivery.  The env's
      ``progress`` term is a potential difference: it says which way to go but pays a slow move as much as
      a fast one; its ``final_error`` is paid on the last step only, which a policy that does not see the
      time cannot anticipate (the recipe sets ``final_error_weight`` to 0).
    * The second prices swing: about ``swing_weight * A / swing_scale`` per second for swings below
      ``swing_scale`` (2 mm of payload travel), growing as sqrt(A) above.  Its slope at zero keeps paying
      for the last millimetres of a residual swing, where the env's own quadratic swing term
      (``swing_weight * int theta^2 dt``) is worth next to nothing; growing without bound, it also keeps
      large swings during the transfer expensive (a log price, tried first, made a 6-degree swing at cruise
      almost as cheap as a 1-degree one).  It applies everywhere: a price that applied only near the target
      taught the policy to keep away from a target it could not yet reach calmly.
    * The third pays ``settle_bonus`` per second while the crane is settled at the target: the env's delivery
      test (:func:`crane_env.envs.spec.is_settled`) with ``settle_tolerance`` (default 0.02 m, m/s) for
      positions and speeds, every step rather than once.  Without it the policies crept up on the target:
      the dense prices alone make a slow exponential approach nearly as good as a quick stop.

    * ``swing_speed_scale`` (default None: the swing is priced at every speed) limits the swing price to a
      trolley at (or near) rest: it is multiplied by exp(-|v| / swing_speed_scale).  For a residual policy
      on a time-optimal feed-forward (:mod:`agents.learning.residual_policy`), whose bang-coast-bang ramps swing
      the payload freely between their pulses on purpose, a price at every speed makes a slower, gentler move
      as good as the fast one; a stopped trolley still pays for what the evaluation measures, the swing left
      after the stop, wherever it stops (a price gated on the distance to the target instead taught the policy
      to stop short of the target, where its swing was free).

    Everything is read from ``info`` (dt from ``info["time"]``), so it wraps any LadleCrane VecEnv (Dummy,
    Subproc, batched with full infos) and works in rl-zoo3 as ``vec_env_wrapper``.  The term is reported as
    ``info["reward_settle"]`` and added to the Monitor's episode return (``info["episode"]["r"]``), so that
    ``ep_rew_mean`` and the evaluation that keeps the best model see the reward that is optimised.  The
    dynamics are untouched.
    """

    def __init__(self, venv, arrive_weight: float = 1.0, swing_weight: float = 0.1,
                 distance_scale: float = 2.0, position_scale: float = 0.2, swing_scale: float = 0.002,
                 settle_bonus: float = 2.0, settle_tolerance: float = 0.02, gravity: float = 9.81,
                 swing_speed_scale: float | None = None):
        super().__init__(venv)
        owner = "SettleReward"
        self.swing_speed_scale = (None if swing_speed_scale is None
                                  else positive(owner, "swing_speed_scale", swing_speed_scale, unit="m/s"))
        self.arrive_weight = number(owner, "arrive_weight", arrive_weight, low=0.0)
        self.swing_weight = number(owner, "swing_weight", swing_weight, low=0.0)
        self.settle_bonus = number(owner, "settle_bonus", settle_bonus, low=0.0)
        self.distance_scale = positive(owner, "distance_scale", distance_scale, unit="m")
        self.position_scale = positive(owner, "position_scale", position_scale, unit="m")
        self.swing_scale = positive(owner, "swing_scale", swing_scale, unit="m")
        self.settle_tolerance = positive(owner, "settle_tolerance", settle_tolerance)
        self.gravity = positive(owner, "gravity", gravity, unit="m/s^2")

    def term(self, info: dict, dt: float) -> float:
        """The reward term for one step of length ``dt`` that ended in the state described by ``info``."""
        lp = info["pendulum_length"]  # the true pendulum (rewards use the true state)
        th, thd = info["swing_angle"], info["swing_rate"]
        th_a = -math.atan(info["trolley_acceleration"] / self.gravity)
        amp = lp * math.hypot(th - th_a, thd * math.sqrt(lp / self.gravity))
        error = info["target"] - info["trolley_position"]
        err = abs(error)
        tol = self.settle_tolerance
        settled = bool(is_settled(error, info["trolley_velocity"], lp, th, thd, tol, tol))
        gate = (1.0 if self.swing_speed_scale is None
                else math.exp(-abs(info["trolley_velocity"]) / self.swing_speed_scale))
        term = dt * (self.settle_bonus * settled
                     - self.arrive_weight * (err / self.distance_scale + 1.0 - math.exp(-err / self.position_scale))
                     - gate * self.swing_weight * 2.0 * (math.sqrt(1.0 + amp / self.swing_scale) - 1.0))
        info["reward_settle"] = term
        return term


class DoneTimeReward(_RewardTerm):
    """Training-time reward that is the benchmark's headline: ``-done_cost * dt`` for every control step that
    ends with the move not done (the benchmark's done test, :func:`agents.evaluation.done.done_mask`, on the true
    state in ``info``: trolley and payload within 0.02 m of the target and still, the rope at its target length),
    plus ``keep_env_reward`` times the env's own reward (default 0: replaced) and any ``info["reward_residual"]``
    a :class:`agents.learning.rival_residual.RivalResidual` below it charged.  An episode's return is thus minus
    the seconds it was not done (the done time when it stays done), which is what the field suite ranks.  The
    term is in ``info["reward_done"]`` and the Monitor's episode return is this reward's sum."""

    def __init__(self, venv, done_cost: float = 1.0, keep_env_reward: float = 0.0):
        super().__init__(venv)
        self.done_cost = number("DoneTimeReward", "done_cost", done_cost, low=0.0)
        self.keep_env_reward = number("DoneTimeReward", "keep_env_reward", keep_env_reward, low=0.0)

    def term(self, info: dict, dt: float) -> float:
        from agents.evaluation.done import done_mask, payload_speed

        speed = payload_speed(info["trolley_velocity"], info["swing_angle"], info["swing_rate"],
                              info["pendulum_length"], info["rope_rate"])
        done = bool(done_mask(info["target"], info["trolley_position"], info["trolley_velocity"],
                              info["payload_position"], speed, info["rope_length"] - info["target_rope_length"],
                              info["rope_rate"]))
        info["reward_done"] = 0.0 if done else -self.done_cost * dt
        return info["reward_done"] + float(info.get("reward_residual", 0.0))
