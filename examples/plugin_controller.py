"""A controller defined outside the package, plugged into the benchmark with one flag:

    python evaluate.py --suite field --controllers lqr,examples.plugin_controller:make_controller

(run from the repository root, or put the module anywhere on ``PYTHONPATH`` and name it ``module:factory``).

The protocol: ``make_controller(env)`` receives the vector env the suite runs (a ``LadleCraneVectorEnv``) and
returns an object with Stable-Baselines3's ``predict(obs, state=None, episode_start=None, deterministic=True) ->
(actions, state)`` for a batch of observations (``obs`` of shape (n, k), actions (n, 1) in [-1, 1], or (n, 2)
with ``hoist_control``).  It may read the observation and the env's documented spec (``env.config``: the
observed quantities and their scaling, the sensors' noise, latency and sample period, the limits, the ranges
the env draws from), never the true state: ``info`` is not passed, and the benchmark scores on the true state.
``episode_start`` is True for every row on an episode's first step; keep per-episode memory in ``state``.

This one is a plain PD law on the observed target error and trolley speed with a swing-damping term: simple,
and a fair example of what the field suite does to a controller that trusts its noisy, delayed observation.
"""

from __future__ import annotations

import numpy as np

from crane_env.envs.spec import decode_observation


class SwingDampingPD:
    def __init__(self, env, k_position: float = 0.5, k_velocity: float = 1.2, k_swing: float = 3.0):
        config = env.config
        self.observed = config.observed
        self.beam_length = config.params.beam_length
        self.max_speed = config.max_speed
        self.max_acceleration = config.max_acceleration
        self.n_actions = env.single_action_space.shape[0]
        self.gains = (k_position, k_velocity, k_swing)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        q = decode_observation(obs, beam_length=self.beam_length, max_speed=self.max_speed, observed=self.observed)
        kp, kv, ks = self.gains
        accel = kp * q["target_error"] - kv * q["trolley_velocity"] + ks * 9.81 * q["swing_angle"]
        actions = np.zeros((len(accel), self.n_actions), dtype=np.float32)
        actions[:, 0] = np.clip(accel / self.max_acceleration, -1.0, 1.0)
        return actions, state


def make_controller(env):
    return SwingDampingPD(env)
