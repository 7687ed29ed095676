"""Resets, as plain functions both envs use: draw an episode from a random generator (:func:`draw_episode`),
then put it into a row of a :class:`~crane_env.envs.batch.CraneBatch` (:func:`reset_row`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..physics import checks
from ..physics.params import CraneParams
from .batch import CraneBatch
from .config import CMD_SLOTS, MAX_KNOCKS, MAX_SWING_RATE, OWNER, EnvConfig
from .kernel import (
    EP_DELAY_FRACTION,
    EP_DELAY_STEPS,
    EP_DISTANCE,
    EP_DRIVE,
    EP_KNOCK_J,
    EP_KNOCK_T,
    EP_KNOCKS,
    EP_MASS,
    EP_NOISE_KEY,
    EP_OFFSET,
    EP_ROPE_START,
    EP_ROPE_TARGET,
    EP_TARGET,
    EP_TAU,
    env_reset_one,
)

__all__ = ["RESET_OPTIONS", "Episode", "draw_episode", "reset_row"]

#: The keys of ``reset(options=...)``: each fixes that value for one episode (overriding randomisation).
#: ``knocks`` is a sequence of (time [s], impulse [N s]) pairs.
RESET_OPTIONS = ("rope_length", "payload_mass", "target", "start", "initial_swing_angle", "initial_swing_rate",
                 "target_rope_length", "pendulum_length_offset", "drive_delay", "drive_time_constant", "knocks")


@dataclass(frozen=True)
class Episode:
    """What a reset decides: the crane (its ``rope_length`` is the pendulum length at the start: rope paid out
    plus the length offset; payload mass may vary), the trolley's start and target, the payload's initial swing,
    the rope's start and target lengths, the drive, the knocks and the sensors' noise key."""

    params: CraneParams
    start: float
    target: float
    initial_swing_angle: float
    initial_swing_rate: float = 0.0
    rope_start: float | None = None
    rope_target: float | None = None
    pendulum_length_offset: float = 0.0
    drive_delay: float = 0.0
    drive_time_constant: float = 0.0
    knocks: tuple[tuple[float, float], ...] = ()
    noise_key: int = 0


def _uniform(rng: np.random.Generator, bounds: tuple[float, float] | None, default: float) -> float:
    """One number drawn uniformly from ``bounds`` with ``rng``, or ``default`` (nothing drawn) when None."""
    return default if bounds is None else float(rng.uniform(*bounds))


def _draw_knocks(config: EnvConfig, rng: np.random.Generator) -> tuple[tuple[float, float], ...]:
    """Poisson(knock_rate * episode_time_limit) knocks (at most MAX_KNOCKS) at uniform times, with impulses
    uniform in knock_impulse_range and a random sign."""
    if config.knock_rate <= 0.0:
        return ()
    count = min(int(rng.poisson(config.knock_rate * config.episode_time_limit)), MAX_KNOCKS)
    times = np.sort(rng.uniform(0.0, config.episode_time_limit, size=count))
    impulses = rng.uniform(*config.knock_impulse_range, size=count) * rng.choice((-1.0, 1.0), size=count)
    return tuple((float(t), float(j)) for t, j in zip(times, impulses))


def _knocks_option(value) -> tuple[tuple[float, float], ...]:
    try:
        pairs = [(float(t), float(j)) for t, j in value]
    except (TypeError, ValueError):
        raise ValueError(f"{OWNER}.reset: options['knocks'] must be a sequence of (time [s], impulse [N s]) "
                         f"pairs, got {value!r}") from None
    if len(pairs) > MAX_KNOCKS:
        raise ValueError(f"{OWNER}.reset: options['knocks'] has {len(pairs)} knocks; at most {MAX_KNOCKS}")
    for t, j in pairs:
        checks.number(OWNER, "reset options['knocks'] time", t, low=0.0, unit="s")
        checks.number(OWNER, "reset options['knocks'] impulse", j, low=-1e7, high=1e7, unit="N s")
    return tuple(sorted(pairs))


def draw_episode(config: EnvConfig, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> Episode:
    """The next episode of an env with this configuration.  Drawn from ``rng`` in this fixed order, each only when
    its range is set (so a seed fixes the episode, and the ideal crane's draws are those of before the field
    conditions): rope length, payload mass, target, initial swing; then start, target rope length (and whether
    this episode hoists), length offset, drive dead time, drive time constant, initial swing rate, knocks, the
    sensors' noise key.  Then ``options`` (keys :data:`RESET_OPTIONS`) override them."""
    options = dict(options or {})
    unknown = set(options) - set(RESET_OPTIONS)
    if unknown:
        raise ValueError(f"{OWNER}.reset: unknown options {sorted(unknown)}; allowed: {', '.join(RESET_OPTIONS)}")
    p = config.params
    rope = _uniform(rng, config.rope_length_range, p.rope_length)
    mass = _uniform(rng, config.payload_mass_range, p.payload_mass)
    target = _uniform(rng, config.target_range, config.target)
    swing = _uniform(rng, config.initial_swing_range, config.initial_swing_angle)
    start = _uniform(rng, config.start_range, config.start)
    rope_target = config.target_rope_length
    if config.target_rope_length_range is not None:
        rope_target = float(rng.uniform(*config.target_rope_length_range))
        if config.hoist_probability < 1.0 and rng.uniform() >= config.hoist_probability:
            rope_target = None
    offset = _uniform(rng, config.pendulum_length_offset_range, config.pendulum_length_offset)
    delay = _uniform(rng, config.drive_delay_range, config.drive_delay)
    tau = _uniform(rng, config.drive_time_constant_range, config.drive_time_constant)
    swing_rate = _uniform(rng, config.initial_swing_rate_range, config.initial_swing_rate)
    knocks = _draw_knocks(config, rng)
    noise_key = int(rng.integers(0, 2**52)) if np.any(config.noise_std > 0.0) else 0

    limits = config.rope_length_limits
    if "rope_length" in options:
        rope = checks.number(OWNER, "rope_length", options["rope_length"], low=limits[0], high=limits[1],
                             unit="m (reset option, within rope_length_limits)")
    mass = options.get("payload_mass", mass)
    target = config.on_rails("target", options.get("target", target))
    start = config.on_rails("start", options.get("start", start))
    swing = config.swing("initial_swing_angle", options.get("initial_swing_angle", swing))
    swing_rate = checks.number(OWNER, "initial_swing_rate", options.get("initial_swing_rate", swing_rate),
                               low=-MAX_SWING_RATE, high=MAX_SWING_RATE, unit="rad/s")
    rope_target = options.get("target_rope_length", rope_target)
    rope_target = rope if rope_target is None else checks.number(
        OWNER, "target_rope_length", rope_target, low=limits[0], high=limits[1], unit="m (within rope_length_limits)")
    offset = checks.number(OWNER, "pendulum_length_offset", options.get("pendulum_length_offset", offset),
                           low=-5.0, high=10.0, unit="m")
    delay = checks.number(OWNER, "drive_delay", options.get("drive_delay", delay), low=0.0,
                          high=(CMD_SLOTS - 2) * config.control_dt, unit=f"s (at most {CMD_SLOTS - 2} control periods)")
    tau = checks.number(OWNER, "drive_time_constant", options.get("drive_time_constant", tau), low=0.0, high=60.0,
                        unit="s")
    if "knocks" in options:
        knocks = _knocks_option(options["knocks"])
    pendulum = rope + offset
    if min(pendulum, rope_target + offset) < 0.1:
        raise ValueError(f"{OWNER}.reset: the pendulum (rope {min(rope, rope_target):g} m + pendulum_length_offset "
                         f"{offset:g} m) must be >= 0.1 m")
    if pendulum != p.rope_length or mass != p.payload_mass:
        p = p.replace(rope_length=pendulum, payload_mass=mass)
    asked = [k for k in ("rope_length", "target_rope_length", "pendulum_length_offset") if k in options]
    if asked:
        what = " and ".join(asked) + " reset option" + ("s" if len(asked) > 1 else "")
        for length in sorted({pendulum, rope_target + offset}):
            config.check_rope(length, f"the {what}")
    return Episode(p, start, target, swing, swing_rate, rope, rope_target, offset, delay, tau, knocks, noise_key)


def reset_row(batch: CraneBatch, i: int, episode: Episode) -> None:
    """Row i of ``batch`` at the start of ``episode``: crane at rest in static equilibrium, the episode's
    bookkeeping new, outputs and observation of the reset, flags cleared."""
    config = batch.config
    batch.set_params(i, episode.params.packed())
    ep = batch.episode[i]
    ep[EP_TARGET] = episode.target
    ep[EP_DISTANCE] = max(abs(episode.target - episode.start), 1.0)
    rope_start = episode.params.rope_length if episode.rope_start is None else episode.rope_start
    ep[EP_ROPE_START] = rope_start
    ep[EP_ROPE_TARGET] = rope_start if episode.rope_target is None else episode.rope_target
    ep[EP_OFFSET] = episode.pendulum_length_offset
    ep[EP_MASS] = episode.params.payload_mass
    h = config.physics_dt
    whole = math.floor(episode.drive_delay / h + 1e-9)
    fraction = episode.drive_delay / h - whole
    ep[EP_DELAY_STEPS] = whole
    ep[EP_DELAY_FRACTION] = fraction if fraction > 1e-9 else 0.0
    ep[EP_TAU] = episode.drive_time_constant
    ep[EP_DRIVE] = 1.0 if (episode.drive_delay > 0.0 or episode.drive_time_constant > 0.0
                           or config.drive_jerk_limit is not None) else 0.0
    ep[EP_NOISE_KEY] = float(episode.noise_key)
    ep[EP_KNOCKS] = len(episode.knocks)
    for k, (t, j) in enumerate(episode.knocks):
        ep[EP_KNOCK_T + k] = math.ceil(t / h - 1e-9)  # the first substep end at or after t
        ep[EP_KNOCK_J + k] = j
    env_reset_one(i, batch.pk, batch.state, batch.settings, batch.episode, batch.out, batch.obs, batch.flags,
                  batch.work, batch.sensors, batch.ctrl, episode.start, episode.initial_swing_angle,
                  episode.initial_swing_rate)
