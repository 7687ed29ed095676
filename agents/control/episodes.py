"""Episode starts seen from the observations alone, for a predictor called the plain way, ``predict(obs)``.

A controller with a plan (the open-loop profiles, the shapers, tracking LQR, a residual policy) must know when an
episode starts.  SB3's ``evaluate_policy`` says so (``episode_start``) and passes the returned ``state`` back; a
plain ``action, _ = policy.predict(obs)`` loop says neither.  :class:`EpisodeStarts` tells it from the
observations, so that the predictor can keep its own state in that case.
"""

from __future__ import annotations

import math

import numpy as np

from crane_env.envs.spec import QUANTITY_INDEX, decode_observation
from crane_env.physics.params import CraneParams

__all__ = ["EpisodeStarts"]


class EpisodeStarts:
    """Which rows of a batch of observations begin a new episode, judged from the previous call's batch, for a
    caller that does not say so (``predict(obs)`` without ``state`` and ``episode_start``).

    A row starts a new episode when (compared with the same row of the previous call) its target error jumps by
    more than the trolley can travel in one control step (v_max dt, plus 1 mm: a new target or a new start),
    its trolley position jumps by more than that (read with the crane's ``beam_length``, with a factor 2 to
    spare), or its rope length changes by more than 1 mm; every row starts on the first call, after
    :meth:`reset`, and when the batch size changes.  A new episode that begins within a control step's travel
    of where the last one ended, toward the same target, with the same rope, is not seen: call ``reset()`` (or
    pass ``episode_start``) there.  With an env ``config`` (field conditions) the margins grow by what the hoist
    can move the rope in a control step and by 8 standard deviations of the difference of two noisy readings.
    """

    TOLERANCE = 1e-3  # [m]: far above float32 rounding of the observation, far below one step's travel

    def __init__(self, max_speed: float, control_dt: float, beam_length: float = CraneParams().beam_length, *,
                 observed=None, config=None):
        self.max_speed = float(max_speed)
        self.beam_length = float(beam_length)
        self.observed = observed
        noise = {}
        rope_travel = 0.0
        if config is not None:
            noise = {name: float(config.noise_std[QUANTITY_INDEX[name]]) for name in QUANTITY_INDEX}
            if config.hoist_control or config.target_rope_length is not None \
                    or config.target_rope_length_range is not None:
                rope_travel = config.hoist_max_speed * float(control_dt)
        margin = 8.0 * math.sqrt(2.0)
        self.travel = self.max_speed * float(control_dt) + self.TOLERANCE + margin * noise.get("trolley_position", 0.0)
        self.rope_tolerance = rope_travel + self.TOLERANCE + margin * noise.get("rope_length", 0.0)
        self._prev = None

    def reset(self) -> None:
        self._prev = None

    def __call__(self, obs) -> np.ndarray:
        """Bool array (n,) for observations (n, k); remembers them for the next call."""
        d = decode_observation(obs, beam_length=self.beam_length, max_speed=self.max_speed, observed=self.observed)
        prev, self._prev = self._prev, d
        n = next(iter(d.values())).shape[0]
        if prev is None or next(iter(prev.values())).shape[0] != n:
            return np.ones(n, dtype=bool)
        new = np.zeros(n, dtype=bool)
        for name, tolerance in (("target_error", self.travel), ("trolley_position", 2.0 * self.travel),
                                ("rope_length", self.rope_tolerance)):
            if name in d:  # an env may not observe it
                new |= np.abs(d[name] - prev[name]) > tolerance
        return new
