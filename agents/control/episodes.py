"""Episode starts seen from the observations alone, for a predictor called the plain way, ``predict(obs)``.

A controller with a plan (the open-loop profiles, the shapers, tracking LQR, a residual policy) must know when an
episode starts.  SB3's ``evaluate_policy`` says so (``episode_start``) and passes the returned ``state`` back; a
plain ``action, _ = policy.predict(obs)`` loop says neither.  :class:`EpisodeStarts` tells it from the
observations, so that the predictor can keep its own state in that case.
"""

from __future__ import annotations

import numpy as np

from crane_env.envs.spec import decode_observation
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
    pass ``episode_start``) there.
    """

    TOLERANCE = 1e-3  # [m]: far above float32 rounding of the observation, far below one step's travel

    def __init__(self, max_speed: float, control_dt: float, beam_length: float = CraneParams().beam_length):
        self.max_speed = float(max_speed)
        self.beam_length = float(beam_length)
        self.travel = self.max_speed * float(control_dt) + self.TOLERANCE
        self._prev = None

    def reset(self) -> None:
        self._prev = None

    def __call__(self, obs) -> np.ndarray:
        """Bool array (n,) for observations (n, 9); remembers them for the next call."""
        d = decode_observation(obs, beam_length=self.beam_length, max_speed=self.max_speed)
        prev, self._prev = self._prev, d
        n = d["target_error"].shape[0]
        if prev is None or prev["target_error"].shape[0] != n:
            return np.ones(n, dtype=bool)
        return ((np.abs(d["target_error"] - prev["target_error"]) > self.travel)
                | (np.abs(d["trolley_position"] - prev["trolley_position"]) > 2.0 * self.travel)
                | (np.abs(d["rope_length"] - prev["rope_length"]) > self.TOLERANCE))
