"""Resets, as plain functions both envs use: draw an episode from a random generator (:func:`draw_episode`),
then put it into a row of a :class:`~crane_env.envs.batch.CraneBatch` (:func:`reset_row`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..physics.params import CraneParams
from .batch import CraneBatch
from .config import OWNER, EnvConfig
from .kernel import EP_DISTANCE, EP_TARGET, env_reset_one

__all__ = ["RESET_OPTIONS", "Episode", "draw_episode", "reset_row"]

#: The keys of ``reset(options=...)``: each fixes that value for one episode (overriding randomisation).
RESET_OPTIONS = ("rope_length", "payload_mass", "target", "start", "initial_swing_angle")


@dataclass(frozen=True)
class Episode:
    """What a reset decides: the crane (rope length and payload mass may vary), the trolley's start, the target
    and the payload's initial swing angle."""

    params: CraneParams
    start: float
    target: float
    initial_swing_angle: float


def _uniform(rng: np.random.Generator, bounds: tuple[float, float] | None, default: float) -> float:
    """One number drawn uniformly from ``bounds`` with ``rng``, or ``default`` (nothing drawn) when None."""
    return default if bounds is None else float(rng.uniform(*bounds))


def draw_episode(config: EnvConfig, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> Episode:
    """The next episode of an env with this configuration: rope length, payload mass, target and initial swing
    are drawn from ``rng`` in this fixed order, each only when its range is set (so a seed fixes the episode);
    then ``options`` (keys :data:`RESET_OPTIONS`) override them."""
    options = dict(options or {})
    unknown = set(options) - set(RESET_OPTIONS)
    if unknown:
        raise ValueError(f"{OWNER}.reset: unknown options {sorted(unknown)}; allowed: {', '.join(RESET_OPTIONS)}")
    p = config.params
    rope = _uniform(rng, config.rope_length_range, p.rope_length)
    mass = _uniform(rng, config.payload_mass_range, p.payload_mass)
    target = _uniform(rng, config.target_range, config.target)
    swing = _uniform(rng, config.initial_swing_range, config.initial_swing_angle)
    rope = options.get("rope_length", rope)
    mass = options.get("payload_mass", mass)
    target = config.on_rails("target", options.get("target", target))
    start = config.on_rails("start", options.get("start", config.start))
    swing = config.swing("initial_swing_angle", options.get("initial_swing_angle", swing))
    if rope != p.rope_length or mass != p.payload_mass:
        p = p.replace(rope_length=rope, payload_mass=mass)
    if "rope_length" in options:
        config.check_rope(p.rope_length, "the rope_length reset option")
    return Episode(p, start, target, swing)


def reset_row(batch: CraneBatch, i: int, episode: Episode) -> None:
    """Row i of ``batch`` at the start of ``episode``: crane at rest in static equilibrium, the episode's
    bookkeeping new, outputs and observation of the reset, flags cleared."""
    batch.pk[i] = episode.params.packed()
    ep = batch.episode[i]
    ep[EP_TARGET] = episode.target
    ep[EP_DISTANCE] = max(abs(episode.target - episode.start), 1.0)
    env_reset_one(i, batch.pk, batch.state, batch.settings, batch.episode, batch.out, batch.obs, batch.flags,
                  batch.work, episode.start, episode.initial_swing_angle)
