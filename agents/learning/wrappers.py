"""Gymnasium env wrappers of the training recipes (``env_wrapper`` in ``agents/hyperparams/*.yml``, rl-zoo3 too).
:class:`agents.learning.residual_policy.FeedforwardResidual` is the other one."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from crane_env.physics.checks import number

__all__ = ["TargetMix"]


class TargetMix(gym.Wrapper):
    """Training-time episode mix: with probability ``p_rail_end`` an episode's target is the far rail end.

    Under ``target_range`` randomisation a target exactly at the rail end never occurs, yet the paper's
    nominal move ends there (26.25 m), where the env's end-limit brake acts and the trolley cannot move
    further to catch a swing.  The other randomised draws (rope, payload, initial swing) are kept.  Its
    random stream is seeded from the first ``reset(seed=...)``.  An env wrapper (``env_wrapper`` in the
    hyperparameter file, rl-zoo3 too); the batched vector env cannot take it.
    """

    def __init__(self, env: gym.Env, p_rail_end: float = 0.25):
        super().__init__(env)
        self.p_rail_end = number("TargetMix", "p_rail_end", p_rail_end, low=0.0, high=1.0)
        self._rng = np.random.default_rng()

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = np.random.default_rng([int(seed), 0x7A16])
        if self._rng.random() < self.p_rail_end:
            options = dict(options or {})
            options.setdefault("target", float(self.env.unwrapped.rail_limits[1]))
        return self.env.reset(seed=seed, options=options)
