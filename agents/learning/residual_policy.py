"""Residual learning on a feed-forward move: the policy adds a correction to a planned acceleration.

The shipped PPO (``agents/policies/ppo.zip``) is trained this way.  A classical open-loop controller (by default
:class:`agents.control.controllers.FastShapedController` with a ZV shaper, ``"zv_fast"``) plans the move at episode
start from the observed distance and rope length; at every control step the action sent to the crane is

    a = clip(u_ff + residual_scale * u_rl, -1, 1)          (fractions of a_max)

with u_ff the plan's acceleration command for this step and u_rl in [-1, 1] the network's output.  The
network sees the 9 raw observations, the 4 :func:`agents.learning.features.fine_features`, and 4 features of the
plan (:func:`agents.learning.features.plan_features`): the feed-forward command u_ff it is about to be added to, the trolley's position and
speed relative to the plan, and the time left in the plan.  Feedback (swing damping, initial swing, the last
centimetres, holding still after arrival) is the network's job; the feed-forward gives it the time-optimal
shape of the move, which PPO commanding the acceleration directly did not find in 3 M steps (docs/training.md).

:class:`FeedforwardResidual` is the training-time ``gym.Wrapper`` (an ``env_wrapper`` of the hyperparameter
file, rl-zoo3 too); :class:`ResidualPredictor` applies the same composition at evaluation time inside
``load_policy``'s predictor, so the policy still takes raw observations from ``gymnasium.make("LadleCrane-v0")``
and returns the acceleration action.  Both use :func:`residual_inputs`, one implementation.
:class:`EpisodeStarts` tells a predictor that is not told where episodes start (``predict(obs)`` without
``state``) which observations begin a new one.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from crane_env.envs.spec import OBS_SIZE
from crane_env.physics.checks import number

from ..control.controllers import baseline_controllers
from .features import N_FINE_FEATURES, N_PLAN_FEATURES, fine_features, plan_features

__all__ = ["FEEDFORWARDS", "N_INPUTS", "FeedforwardResidual", "ResidualPredictor", "compose",
           "make_feedforward", "residual_inputs"]

#: Feed-forward controllers a residual policy can be built on (names of :func:`agents.baseline_controllers`).
FEEDFORWARDS = ("zv_fast", "zvd_fast", "zv", "zvd", "trapezoid_1.2")

#: Width of the network's input: 9 raw observations, 4 fine features, 4 plan features.
N_INPUTS = OBS_SIZE + N_FINE_FEATURES + N_PLAN_FEATURES


def make_feedforward(name: str, **limits):
    """The feed-forward controller called ``name`` (one of :data:`FEEDFORWARDS`) for the env limits
    ``limits`` (max_acceleration, max_speed, control_dt, beam_length: see :class:`agents.control.Controller`)."""
    if name not in FEEDFORWARDS:
        raise ValueError(f"FeedforwardResidual.feedforward = {name!r} must be one of {list(FEEDFORWARDS)}")
    return baseline_controllers([name], **limits)[name]


def residual_inputs(feedforward, obs, state, starts):
    """One step of the composition for a batch: returns (u_ff (n,), network inputs (n, 17), new state).

    ``state`` is the feed-forward's per-env state (None: all start), ``starts`` a bool array of episode starts
    (None: none, as in SB3's ``predict``).  With both None (a plain ``predict(obs)`` call) the feed-forward
    controller keeps its plan itself (:meth:`agents.control.controllers.Controller.predict`).
    """
    o = np.asarray(obs, dtype=np.float64).reshape(-1, OBS_SIZE)
    n = o.shape[0]
    if state is None and starts is None:
        u_ff, new_state = feedforward.predict(o)
    else:
        if state is None:
            state = np.zeros((n, feedforward.state_size))
            starts = np.ones(n, dtype=bool)
        state = np.array(state, dtype=np.float64).reshape(n, feedforward.state_size)
        starts = np.zeros(n, dtype=bool) if starts is None else np.broadcast_to(np.asarray(starts, bool), (n,)).copy()
        u_ff, new_state = feedforward.predict(o, state=state, episode_start=starts)
    # The controller plans on an episode start and then advances its step counter; read the state the command
    # belongs to (after the planning, before the advance) for the plan features.
    before = new_state.copy()
    before[:, 0] -= 1.0
    u_ff = np.asarray(u_ff, dtype=np.float64).reshape(n)
    feats = np.concatenate([fine_features(o.astype(np.float32)),
                            plan_features(feedforward, o, before, u_ff)], axis=-1).astype(np.float32)
    return u_ff, feats, new_state


def compose(u_ff, u_rl, residual_scale: float) -> np.ndarray:
    """The action sent to the crane: clip(u_ff + residual_scale * u_rl, -1, 1)."""
    u_rl = np.clip(np.asarray(u_rl, dtype=np.float64).reshape(np.shape(u_ff)), -1.0, 1.0)
    return np.clip(u_ff + residual_scale * u_rl, -1.0, 1.0)


def _check_scale(value, owner: str = "FeedforwardResidual") -> float:
    return number(owner, "residual_scale", value, low=0.0, high=2.0, low_open=True, unit="(fractions of a_max)")
class FeedforwardResidual(gym.Wrapper):
    """Training-time wrapper: the agent's action is a correction to a feed-forward plan (module docstring).

    Args:
        env: a LadleCrane env (or a wrapper of one: its ``unwrapped`` gives the limits).
        feedforward: the planned move, one of :data:`FEEDFORWARDS` (default "zv_fast").
        residual_scale: the correction's range, a fraction of a_max (default 0.5).
        residual_penalty: a training-time price on the correction, ``-residual_penalty * u_rl^2 * dt`` per
            control step (default 0: none), reported as ``info["reward_residual"]``: it keeps the policy on
            the plan where the plan needs no correction (residual-RL practice), instead of letting the
            exploration noise it learned under turn into small biases that leave the payload swinging.

    Observation: ``Box(-100, 100, (17,))`` (see :func:`residual_inputs`); action ``Box(-1, 1, (1,))``, the
    correction u_rl.  ``info["feedforward_action"]`` and ``info["residual_action"]`` report the two parts.
    When an inner ``Monitor`` reports the episode (``info["episode"]``), its return includes the price.
    """

    def __init__(self, env: gym.Env, feedforward: str = "zv_fast", residual_scale: float = 0.5,
                 residual_penalty: float = 0.0):
        super().__init__(env)
        self.residual_penalty = number("FeedforwardResidual", "residual_penalty", residual_penalty, low=0.0)
        self._penalty_sum = 0.0
        base = env.unwrapped
        if env.observation_space.shape != (OBS_SIZE,):
            raise ValueError(f"FeedforwardResidual needs LadleCrane's {OBS_SIZE} raw observations, got shape "
                             f"{env.observation_space.shape}")
        self.feedforward_name = str(feedforward)
        self.feedforward = make_feedforward(self.feedforward_name, max_acceleration=base.max_acceleration,
                                            max_speed=base.max_speed, control_dt=base.control_dt)
        self.residual_scale = _check_scale(residual_scale)
        self.observation_space = spaces.Box(-100.0, 100.0, shape=(N_INPUTS,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._state = None
        self._u_ff = 0.0

    def _inputs(self, obs, starts):
        u_ff, feats, self._state = residual_inputs(self.feedforward, obs, self._state, starts)
        self._u_ff = float(u_ff[0])
        return feats[0]

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._state = None
        self._penalty_sum = 0.0
        return self._inputs(obs, np.array([True])), info

    def step(self, action):
        u_rl = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if not math.isfinite(u_rl):
            raise ValueError(f"FeedforwardResidual: the action must be finite, got {u_rl!r}")
        a = compose(np.array([self._u_ff]), np.array([u_rl]), self.residual_scale)
        obs, reward, terminated, truncated, info = self.env.step(a.astype(np.float32))
        info["feedforward_action"] = self._u_ff
        info["residual_action"] = u_rl
        if self.residual_penalty > 0.0:
            clipped = min(1.0, max(-1.0, u_rl))
            term = -self.residual_penalty * clipped * clipped * self.env.unwrapped.control_dt
            info["reward_residual"] = term
            reward = float(reward) + term
            self._penalty_sum += term
            if "episode" in info:  # an inner Monitor recorded the env's return: report the one optimised
                info["episode"] = dict(info["episode"], r=info["episode"]["r"] + self._penalty_sum)
        return self._inputs(obs, np.array([False])), reward, terminated, truncated, info


class ResidualPredictor:
    """Evaluation-time composition for a network trained under :class:`FeedforwardResidual`: raw observations
    in, crane actions out; the feed-forward's plan travels in the SB3 ``state`` (one row per env).
    (``FeedforwardResidual``'s ``residual_penalty`` is a training-time price: it has no part here.)"""

    def __init__(self, feedforward: str = "zv_fast", residual_scale: float = 0.5, **limits):
        self.feedforward_name = str(feedforward)
        self.feedforward = make_feedforward(self.feedforward_name, **limits)
        self.residual_scale = _check_scale(residual_scale)

    @classmethod
    def for_wrapper(cls, wrapper_kwargs: dict, **limits) -> ResidualPredictor:
        """The predictor of a network trained under ``FeedforwardResidual(**wrapper_kwargs)`` (its recorded
        arguments; the training-time ``residual_penalty`` is left out) in an env with ``limits``."""
        return cls(**{k: wrapper_kwargs[k] for k in ("feedforward", "residual_scale") if k in wrapper_kwargs},
                   **limits)

    def inputs(self, obs, state, episode_start):
        """(u_ff (n,), network inputs (n, 17), new state)."""
        return residual_inputs(self.feedforward, obs, state, episode_start)

    def action(self, u_ff, u_rl):
        return compose(u_ff, u_rl, self.residual_scale)


