"""The benchmark's frozen scenario suites: ``ideal`` (LadleCrane-v0) and ``field`` (LadleCraneField-v0).

A :class:`Scenario` is an env id, env arguments on top of the registered ones, reset options and one reset seed:
the env draws whatever the options do not fix from its own distributions with that seed, so a scenario is one
fixed episode.  Scenarios come in families (one difficulty each); a :class:`Suite` is a named, versioned list
of them.  Every scenario's configuration has a digest (SHA-256 of its canonical JSON); ``SUITE_DIGESTS`` below
freezes them, and a test fails when a scenario changes without the suite's version being bumped (bump the
version, then update the digests with ``python -m agents.evaluation.suites --digests``).

Evaluation seeds start at :data:`EVALUATION_SEED_BASE` = 2^33; training draws its seed below 2^31 and offsets it
by at most the env count, 10 000 (its evaluation env) and the steps already trained, all far below 2^33 (a test
checks the recipes), so no benchmark episode is ever a training episode.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

import crane_env  # noqa: F401  (registers the env ids the scenarios name)
from crane_env.envs.spec import FIELD_KWARGS, NOMINAL_MOVE, RANDOMIZED_KWARGS

from .done import DONE_HOLD, DONE_TOLERANCE

__all__ = ["EVALUATION_SEED_BASE", "FIELD_KNOCK_MARGIN", "SUITES", "SUITE_DIGESTS", "Scenario", "Suite", "get_suite",
           "late_knocks", "lower_bound", "trolley_time_bound"]

#: Every evaluation seed is at least this (2^33); training seeds stay below it.
EVALUATION_SEED_BASE = 2**33


def _canonical(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, float) and value.is_integer():
        return float(value)
    return value


@dataclass(frozen=True)
class Scenario:
    """One fixed episode of the benchmark.

    Attributes:
        suite, family, index: where it belongs; ``name`` is ``family/index``.
        env_id: the registered env (its registered arguments apply first).
        env_kwargs: further env arguments (override the registered ones).
        options: ``reset(options=...)`` values fixed for the episode.
        seed: the reset seed (draws what ``options`` does not fix).
        horizon: episode length [s]; the episode runs to it (``terminate_on_delivery=False``).
    """

    suite: str
    family: str
    index: int
    env_id: str
    env_kwargs: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    seed: int = EVALUATION_SEED_BASE
    horizon: float = 90.0

    @property
    def name(self) -> str:
        return f"{self.family}/{self.index}"

    def config(self) -> dict:
        """The canonical configuration (what the digest covers): the env id, every env argument (the registered
        ones included, so a change of e.g. ``FIELD_KWARGS`` changes the digest), the options, seed and horizon."""
        return _canonical({"env_id": self.env_id, "env_arguments": self.env_arguments(), "options": self.options,
                           "seed": self.seed, "horizon": self.horizon})

    def digest(self) -> str:
        text = json.dumps(self.config(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def episode(self):
        """(EnvConfig, Episode): the env's validated configuration and the episode its reset draws (what the
        benchmark runner computes the lower bound from)."""
        from gymnasium.utils import seeding

        from crane_env.envs.config import EnvConfig
        from crane_env.envs.resets import draw_episode

        config = EnvConfig(**self.env_arguments())
        return config, draw_episode(config, seeding.np_random(self.seed)[0], dict(self.options))

    def env_arguments(self, **overrides) -> dict:
        """The env's keyword arguments: registered ones, then ``env_kwargs``, then the evaluation's own
        (``episode_time_limit`` = horizon, ``terminate_on_delivery=False``), then ``overrides``."""
        kw = dict(gym.spec(self.env_id).kwargs)
        kw.update(self.env_kwargs)
        kw.update(episode_time_limit=self.horizon, terminate_on_delivery=False)
        kw.update(overrides)
        return kw


@dataclass(frozen=True)
class Suite:
    name: str
    version: int
    scenarios: tuple[Scenario, ...]

    @property
    def families(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s.family for s in self.scenarios))

    def digest(self) -> str:
        """Digest of the whole suite (its version and every scenario's digest, in order)."""
        text = json.dumps([self.name, self.version, [s.digest() for s in self.scenarios]])
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def label(self) -> str:
        """What every table prints: ``field v1 (digest ...)``."""
        return f"{self.name} v{self.version} ({len(self.scenarios)} scenarios, digest {self.digest()})"


# ---- the suites ---------------------------------------------------------------------------------------------------
def _ideal_suite() -> Suite:
    scenarios = [Scenario("ideal", "nominal", 0, "LadleCrane-v0", options={}, seed=EVALUATION_SEED_BASE)]
    lo, hi = RANDOMIZED_KWARGS["rope_length_range"]
    for i in range(10):
        rope = round(lo + (hi - lo) * i / 9, 6)
        scenarios.append(Scenario("ideal", "rope_sweep", i, "LadleCrane-v0", options={"rope_length": rope},
                                  seed=EVALUATION_SEED_BASE + 100 + i))
    for i in range(20):
        scenarios.append(Scenario("ideal", "randomised", i, "LadleCraneRandom-v0",
                                  options={"start": NOMINAL_MOVE["start"]}, seed=EVALUATION_SEED_BASE + 200 + i))
    return Suite("ideal", 1, tuple(scenarios))


#: The field suite's families: options and env arguments on top of LadleCraneField-v0, each isolating one
#: difficulty at the hard end of the field distribution.  Random knocks are off (knock_rate 0) except in
#: ``mixed``, so that a family measures its own difficulty.
FIELD_FAMILIES: dict[str, dict] = {
    "hoist_up": {"options": {"rope_length": 8.0, "target_rope_length": 4.0}},
    "hoist_down": {"options": {"rope_length": 4.0, "target_rope_length": 8.0}},
    "long_forward": {"options": {"start": 2.25, "target": 26.25, "rope_length": 6.0, "target_rope_length": 6.0}},
    "long_reverse": {"options": {"start": 26.25, "target": 2.25, "rope_length": 6.0, "target_rope_length": 6.0}},
    "short_forward": {"options": {"start": 10.0, "target": 13.0, "rope_length": 6.0, "target_rope_length": 6.0}},
    "short_reverse": {"options": {"start": 16.0, "target": 13.0, "rope_length": 6.0, "target_rope_length": 6.0}},
    "drive": {"options": {"drive_delay": 0.2, "drive_time_constant": 0.5}},
    "camera": {"env_kwargs": {"sensor_noise": dict(FIELD_KWARGS["sensor_noise"], swing_angle=0.0105,
                                                   swing_rate=0.03),
                              "sensor_latency": {"swing_angle": 0.2, "swing_rate": 0.2}}},
    "length_offset": {"options": {"pendulum_length_offset": 2.5}},
    "payload_heavy": {"options": {"payload_mass": 40000.0}},
    "payload_light": {"options": {"payload_mass": 5000.0}},
    "knock_moving": {"options": {"start": 2.25, "target": 26.25, "knocks": [[8.0, 1500.0]]}},
    "knock_parked": {"options": {"knocks": [[70.0, -1500.0]]}},
    "initial_swing": {"options": {"initial_swing_angle": 0.05, "initial_swing_rate": 0.03}},
    "mixed": {"random_knocks": True},
}
FIELD_SCENARIOS_PER_FAMILY = 4
FIELD_HORIZON = 120.0
#: What every scenario of the field suite leaves after each knock that takes the payload out of the done test
#: (one that changes its speed by more than the done tolerance): 10 s to recover (the best rival takes 8-11 s
#: after a knock while parked) and the DONE_HOLD to hold.  A later knock makes the scenario infeasible for any
#: controller that does not know the knock in advance (:func:`late_knocks`).
FIELD_KNOCK_MARGIN = 10.0 + DONE_HOLD
#: The seed offsets of the mixed family's scenarios (field v2): the first 8 from 0 without a late knock.  Offset
#: 5 (v1's mixed/5: 1164 N s on 31.3 t, 0.037 m/s, at 116.7 s) is left out; ``tests/test_benchmark.py`` checks
#: that no scenario of the suite has a late knock.
FIELD_MIXED_SEED_OFFSETS = (0, 1, 2, 3, 4, 6, 7, 8)


def late_knocks(config, episode, horizon: float, tolerance: float | None = None) -> list[float]:
    """The times [s] of the episode's knocks that change the payload's speed by more than the done test's
    ``tolerance`` (|J| / m_p > tol: a payload that hung still leaves the done test) later than ``horizon -
    FIELD_KNOCK_MARGIN``: after such a knock a controller that holds the payload still and learns of the knock
    only when it happens cannot recover and hold it still for DONE_HOLD before the horizon ends (only a payload
    swinging the other way at that instant, by luck, could stay done across it)."""
    tol = float(DONE_TOLERANCE if tolerance is None else tolerance)
    mass = episode.params.payload_mass
    return [float(t) for t, impulse in episode.knocks
            if abs(impulse) / mass > tol and t > horizon - FIELD_KNOCK_MARGIN]


def _field_suite() -> Suite:
    scenarios = []
    for f, (family, spec) in enumerate(FIELD_FAMILIES.items()):
        offsets = FIELD_MIXED_SEED_OFFSETS if family == "mixed" else range(FIELD_SCENARIOS_PER_FAMILY)
        env_kwargs = dict(spec.get("env_kwargs", {}))
        if not spec.get("random_knocks"):
            env_kwargs["knock_rate"] = 0.0
        for i, offset in enumerate(offsets):
            scenarios.append(Scenario("field", family, i, "LadleCraneField-v0", env_kwargs=env_kwargs,
                                      options=dict(spec.get("options", {})),
                                      seed=EVALUATION_SEED_BASE + 1000 * (f + 1) + offset, horizon=FIELD_HORIZON))
    return Suite("field", 2, tuple(scenarios))


SUITES: dict[str, Suite] = {"ideal": _ideal_suite(), "field": _field_suite()}

#: The frozen digests of every suite (``python -m agents.evaluation.suites --digests`` prints them).
SUITE_DIGESTS: dict[str, str] = {"ideal": "b815e175028a6674", "field": "ce4cdc9d8a308b54"}


def get_suite(name: str) -> Suite:
    try:
        return SUITES[name]
    except KeyError:
        raise ValueError(f"unknown suite {name!r}; suites: {', '.join(SUITES)}") from None


# ---- the lower bound ----------------------------------------------------------------------------------------------
def trolley_time_bound(distance: float, max_acceleration: float, max_speed: float, end_speed: float = 0.0) -> float:
    """Minimum time [s] of a rigid move from rest over ``distance`` [m] with |a| <= a_max and |v| <= v_max that
    ends at a speed of at most ``end_speed`` [m/s] (bang-coast-bang; triangular when the distance is short).
    With ``end_speed`` = 0 it is the rest-to-rest time d / v_max + v_max / a_max (long) or 2 sqrt(d / a_max)."""
    d = abs(float(distance))
    a, v = float(max_acceleration), float(max_speed)
    vf = min(max(float(end_speed), 0.0), v)
    if d <= 0.0:
        return 0.0
    if a * d <= vf * vf / 2.0:  # accelerating all the way does not reach end_speed: no braking needed
        return math.sqrt(2.0 * d / a)
    if d >= (2.0 * v * v - vf * vf) / (2.0 * a):  # reaches v_max: accelerate, cruise, brake down to end_speed
        return v / a + (v - vf) / a + (d - (2.0 * v * v - vf * vf) / (2.0 * a)) / v
    peak = math.sqrt(a * d + vf * vf / 2.0)  # triangular: up to the peak speed, down to end_speed
    return peak / a + (peak - vf) / a


def lower_bound(config, episode, tolerance: float | None = None) -> float:
    """A lower bound [s] on any controller's done time in this episode (``config``: the env's EnvConfig,
    ``episode``: the reset's :class:`crane_env.envs.resets.Episode`; ``tolerance``: the done test's band and speed
    threshold, :data:`agents.evaluation.done.DONE_TOLERANCE` by default).  The largest of:

    * the trolley: the rigid trolley's minimum time under a_max and v_max to come within the band of the target
      (the distance less the tolerance) at a speed within the tolerance, plus the drive's dead time;
    * the hoist, when the rope must change length: ``hoist_start_time`` plus the same minimum time of the rope under
      the hoist's own limits;
    * every knock within the episode (before ``config.episode_time_limit``; a later one never happens) after
      which the payload cannot still be done: its time.  Done just before the knock and again at
      its end (duration d) needs the payload's speed within the tolerance at both, a change of at most 2 tol; the
      knock changes it by |J| / m_p, the rope by at most d g_t |sin theta| with |l sin theta| <= 2 tol + |J| d /
      m_p (trolley and payload in the band, plus the payload's travel during the knock), l the shortest pendulum of
      the episode and g_t = 1.1 g (the rope tension's share of its dynamics, a margin).  A knock with
      |J| / m_p > 2 tol + d g_t (2 tol + |J| d / m_p) / l therefore cannot lie inside the final done run.

    Swing, lag and sensing only add to it."""
    tol = float(DONE_TOLERANCE if tolerance is None else tolerance)
    distance = abs(episode.target - episode.start) - tol
    trolley = 0.0
    if distance > 0.0:
        trolley = trolley_time_bound(distance, config.max_acceleration, config.max_speed, tol) + episode.drive_delay
    hoist = 0.0
    if episode.rope_target is not None and episode.rope_start is not None \
            and abs(episode.rope_target - episode.rope_start) > tol:
        hoist = config.hoist_start_time + trolley_time_bound(abs(episode.rope_target - episode.rope_start) - tol,
                                                             config.hoist_max_acceleration, config.hoist_max_speed,
                                                             tol)
    return max([trolley, hoist] + _bounding_knocks(config, episode, tol))


def _bounding_knocks(config, episode, tol: float) -> list[float]:
    """The times [s] of the knocks that the payload cannot be done across (see :func:`lower_bound`)."""
    if not episode.knocks:
        return []
    ropes = [r for r in (episode.rope_start, episode.rope_target) if r is not None]
    shortest = min(ropes + [episode.params.rope_length - episode.pendulum_length_offset]) \
        + episode.pendulum_length_offset
    d = config.knock_duration
    g_t = 1.1 * episode.params.gravity
    out = []
    for t, impulse in episode.knocks:
        if t >= config.episode_time_limit:
            continue  # after the episode's end: it never happens
        dv = abs(impulse) / episode.params.payload_mass
        if dv > 2.0 * tol + d * g_t * (2.0 * tol + dv * d) / shortest:
            out.append(float(t))
    return out


def _main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    for suite in SUITES.values():
        print(suite.label())
        if "--digests" in argv:
            print(f'    "{suite.name}": "{suite.digest()}",')
        else:
            for s in suite.scenarios:
                print(f"  {s.name:18s} {s.digest()}  {s.env_id} seed {s.seed} options {s.options} "
                      f"env_kwargs {s.env_kwargs}")
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
