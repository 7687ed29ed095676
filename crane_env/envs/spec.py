"""The specification of ``LadleCrane-v0``, declared once: the observable quantities (name, unit, definition,
scale), the default observation, the nominal move and the env's default limits, the delivery ("settled") test,
and the randomisation of ``LadleCraneRandom-v0``.

:data:`QUANTITIES` lists every quantity an observation can carry; an env observes the ones its ``observed``
argument names, in :data:`QUANTITIES` order (default :data:`DEFAULT_OBSERVED`, the nine entries of
:data:`OBSERVATION`, the observation of ``LadleCrane-v0``).  The kernel encodes observations from them (through
:func:`observation_scaling`), the controllers and feature transforms decode them with
:func:`decode_observation`, and the tables in ``LadleCraneEnv``'s docstring are checked against
:func:`observation_table` by a test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ..physics._jit import cached_njit
from ..physics.params import CraneParams

__all__ = [
    "DEFAULT_CONTROL_DT", "DEFAULT_MAX_ACCELERATION", "DEFAULT_MAX_SPEED", "DEFAULT_OBSERVED", "DEFAULT_PHYSICS_DT",
    "DELIVERY_TOLERANCE", "DERIVED_QUANTITIES", "NOMINAL_MOVE", "OBSERVATION", "OBS_BOUND", "OBS_INDEX", "OBS_NAMES",
    "OBS_SIZE", "N_QUANTITIES", "QUANTITIES", "QUANTITY_INDEX", "QUANTITY_NAMES", "SENSED_QUANTITIES", "observed_names",
    "FIELD_KWARGS", "FIELD_OBSERVED", "RANDOMIZED_KWARGS", "ObservationEntry", "action_space", "decode_observation", "encode_observation", "is_settled",
    "observation_scaling", "observation_space", "observation_table",
]


@dataclass(frozen=True)
class ObservationEntry:
    """One entry of the observation: ``obs = (quantity - offset) / scale``.

    ``scale`` and ``offset`` are numbers, or the name of an env quantity they equal: ``"half_beam_length"``
    (l_b / 2 of the episode's crane, m) or ``"max_speed"`` (the env's v_max, m/s)."""

    name: str
    unit: str
    definition: str
    scale: float | str
    offset: float | str = 0.0

    def describe(self, value) -> str:
        if isinstance(value, str):
            return {"half_beam_length": "l_b/2", "max_speed": "v_max"}[value]
        return f"{value:g}"


#: Every quantity an observation can carry, in the order an observation lists them.
QUANTITIES = (
    ObservationEntry("target_error", "m", "target - trolley position", 10.0),
    ObservationEntry("trolley_position", "m", "x_c, along the beam", "half_beam_length", "half_beam_length"),
    ObservationEntry("trolley_velocity", "m/s", "v_c", "max_speed"),
    ObservationEntry("swing_angle", "rad", "theta (+: payload ahead of trolley)", 0.1),
    ObservationEntry("swing_rate", "rad/s", "d theta / dt", 0.1),
    ObservationEntry("midspan_deflection", "m", "w(l_b/2), down, from the unloaded beam", 0.05),
    ObservationEntry("midspan_velocity", "m/s", "d w(l_b/2) / dt", 0.05),
    ObservationEntry("cabin_acceleration", "m/s^2", "vertical cabin acceleration, down", 1.0),
    ObservationEntry("rope_length", "m", "rope paid out, l_r (hoist encoder)", 10.0),
    ObservationEntry("rope_rate", "m/s", "d l_r / dt (hoist encoder)", 0.2),
    ObservationEntry("rope_target_error", "m", "target rope length - rope length", 10.0),
    ObservationEntry("payload_mass", "kg", "m_p (load cell)", 2e4),
)
QUANTITY_NAMES = tuple(e.name for e in QUANTITIES)
QUANTITY_INDEX = {name: i for i, name in enumerate(QUANTITY_NAMES)}
N_QUANTITIES = len(QUANTITIES)
#: Quantities computed from another one's measurement (same sample, same noise), not sensed on their own.
DERIVED_QUANTITIES = {"target_error": "trolley_position", "rope_target_error": "rope_length"}
#: The quantities a sensor measures (each may have its own noise, latency and sample period).
SENSED_QUANTITIES = tuple(n for n in QUANTITY_NAMES if n not in DERIVED_QUANTITIES)

#: What LadleCrane-v0 observes (the default of the ``observed`` argument).
DEFAULT_OBSERVED = QUANTITY_NAMES[:9]
#: The observation of LadleCrane-v0, in order (OBS_NAMES, OBS_INDEX and OBS_SIZE describe it).
OBSERVATION = tuple(e for e in QUANTITIES if e.name in DEFAULT_OBSERVED)
OBS_NAMES = tuple(e.name for e in OBSERVATION)
OBS_INDEX = {name: i for i, name in enumerate(OBS_NAMES)}
OBS_SIZE = len(OBSERVATION)
#: Observations are clipped to [-OBS_BOUND, OBS_BOUND] (far outside normal operation).
OBS_BOUND = 100.0



def observation_space(size: int = OBS_SIZE) -> spaces.Box:
    """The observation space of one crane observing ``size`` quantities: ``Box(-OBS_BOUND, OBS_BOUND, (size,),
    float32)``."""
    return spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(size,), dtype=np.float32)


def action_space(size: int = 1) -> spaces.Box:
    """The action space of one crane: ``Box(-1, 1, (1,), float32)``, the trolley acceleration command / a_max;
    with ``size=2`` (``hoist_control``) the second entry is the hoist acceleration command / its maximum."""
    return spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)


def observed_names(observed=None) -> tuple[str, ...]:
    """The names an env with this ``observed`` argument observes, in :data:`QUANTITIES` order (None: the
    default).  ValueError for an unknown or repeated name or an empty choice."""
    if observed is None:
        return DEFAULT_OBSERVED
    if isinstance(observed, str):
        observed = (observed,)
    names = tuple(observed)
    unknown = [n for n in names if n not in QUANTITY_INDEX]
    if unknown or not names or len(set(names)) != len(names):
        raise ValueError(f"LadleCraneEnv.observed = {observed!r} must be distinct names among "
                         f"{', '.join(QUANTITY_NAMES)} (at least one)" + (f"; unknown: {unknown}" if unknown else ""))
    return tuple(n for n in QUANTITY_NAMES if n in names)


# ---- the nominal move and the env's default limits --------------------------------------------------------------
_TABLE1 = CraneParams()
#: The paper's nominal move: Table 1's crane, from x_s = 2.25 m to l_b - x_e = 26.25 m, payload at rest.
NOMINAL_MOVE = {"start": 2.25, "target": 26.25, "rope_length": _TABLE1.rope_length,
                "payload_mass": _TABLE1.payload_mass, "initial_swing_angle": 0.0}
DEFAULT_RAIL_LIMITS = (2.25, 26.25)
DEFAULT_MAX_ACCELERATION = 0.5   # a_max [m/s^2]
DEFAULT_MAX_SPEED = 1.2          # v_max [m/s]
DEFAULT_CONTROL_DT = 0.1         # control period [s]
DEFAULT_PHYSICS_DT = 0.02        # Newmark step [s]
#: Delivery test: trolley within this of the target [m] and slower than it [m/s]; payload within it of the trolley
#: horizontally [m] and slower than it relative to the trolley [m/s].
DELIVERY_TOLERANCE = 0.02

#: Randomisation of the registered ``LadleCraneRandom-v0`` (and of evaluate.py's randomised scenarios).
RANDOMIZED_KWARGS = {
    "rope_length_range": (3.0, 12.0),
    "payload_mass_range": (5000.0, 40000.0),
    "target_range": (8.0, 26.25),
    "initial_swing_range": (-0.05, 0.05),
}


#: What LadleCraneField-v0 observes: what a ladle crane's sensors give (trolley encoder, swing camera, hoist
#: encoder, load cell); no beam or cabin sensor.
FIELD_OBSERVED = ("target_error", "trolley_position", "trolley_velocity", "swing_angle", "swing_rate", "rope_length",
                  "rope_rate", "rope_target_error", "payload_mass")

#: The field conditions of the registered ``LadleCraneField-v0`` (docs/field_conditions.md gives the reasons
#: for each value).
FIELD_KWARGS = {
    "start_range": (2.25, 26.25),
    "target_range": (2.25, 26.25),
    "rope_length_range": (4.0, 8.0),
    "target_rope_length_range": (4.0, 8.0),
    "hoist_probability": 0.8,
    "rope_length_limits": (2.0, 12.0),
    "hoist_max_speed": 0.15,
    "hoist_max_acceleration": 0.2,
    "payload_mass_range": (5000.0, 40000.0),
    "drive_delay_range": (0.04, 0.2),
    "drive_time_constant_range": (0.1, 0.5),
    "observed": FIELD_OBSERVED,
    "sensor_noise": {"trolley_position": 0.002, "trolley_velocity": 0.005, "swing_angle": 0.0035,
                     "swing_rate": 0.01, "rope_length": 0.01, "rope_rate": 0.005, "payload_mass": 200.0},
    "sensor_latency": {"swing_angle": 0.1, "swing_rate": 0.1},
    "sensor_period": {"swing_angle": 0.04, "swing_rate": 0.04},
    "pendulum_length_offset_range": (0.5, 2.5),
    "initial_swing_range": (-0.03, 0.03),
    "initial_swing_rate_range": (-0.02, 0.02),
    "knock_rate": 1.0 / 60.0,
    "knock_impulse_range": (200.0, 1500.0),
    "episode_time_limit": 120.0,
}
#: Control steps of a LadleCraneField-v0 episode (its registered max_episode_steps).
FIELD_MAX_EPISODE_STEPS = 1200


# ---- encoding and decoding ----------------------------------------------------------------------------------------
def observation_scaling(beam_length: float, max_speed: float, observed=None) -> tuple[np.ndarray, np.ndarray]:
    """(offsets, scales), float64 arrays with one entry per observed quantity (``observed``: names, None: the
    default observation), for a crane of span ``beam_length`` [m] and an env with speed limit ``max_speed`` [m/s]."""
    named = {"half_beam_length": 0.5 * float(beam_length), "max_speed": float(max_speed)}
    entries = [QUANTITIES[QUANTITY_INDEX[n]] for n in observed_names(observed)]
    offsets = np.array([named[e.offset] if isinstance(e.offset, str) else e.offset for e in entries])
    scales = np.array([named[e.scale] if isinstance(e.scale, str) else e.scale for e in entries])
    return offsets, scales


def encode_observation(quantities, *, beam_length: float = _TABLE1.beam_length,
                       max_speed: float = DEFAULT_MAX_SPEED, observed=None) -> np.ndarray:
    """Physical quantities (..., n) in SI units, in the order of the observed names -> observations, float32."""
    offsets, scales = observation_scaling(beam_length, max_speed, observed)
    q = np.asarray(quantities, dtype=np.float64)
    return np.clip((q - offsets) / scales, -OBS_BOUND, OBS_BOUND).astype(np.float32)


def decode_observation(obs, *, beam_length: float = _TABLE1.beam_length,
                       max_speed: float = DEFAULT_MAX_SPEED, observed=None) -> dict[str, np.ndarray]:
    """The physical quantities [SI] in a (batch of) observation(s): {name: array of shape (n,)}, for an env
    observing ``observed`` (None: the default observation)."""
    names = observed_names(observed)
    offsets, scales = observation_scaling(beam_length, max_speed, names)
    o = np.asarray(obs, dtype=np.float64).reshape(-1, len(names))
    q = o * scales + offsets
    return {name: q[:, i] for i, name in enumerate(names)}


def observation_table(observed=QUANTITY_NAMES) -> list[tuple[str, str, str, str, str, str]]:
    """Rows (index, name, unit, definition, scale, offset), as text, as the env docstring's table states them
    (default: every quantity, indexed in :data:`QUANTITIES`)."""
    names = observed_names(observed)
    return [(str(i), e.name, e.unit, e.definition, e.describe(e.scale), e.describe(e.offset))
            for i, e in enumerate(QUANTITIES[QUANTITY_INDEX[n]] for n in names)]


# ---- the delivery test --------------------------------------------------------------------------------------------
@cached_njit(inline="always")
def is_settled(target_error, trolley_velocity, rope_length, swing_angle, swing_rate, position_tolerance,
               velocity_tolerance):
    """The payload is delivered and hangs still: trolley within ``position_tolerance`` of the target and slower
    than ``velocity_tolerance``, the payload within ``position_tolerance`` of the trolley horizontally
    (|l_p sin theta|) and slower than ``velocity_tolerance`` relative to it (|l_p theta' cos theta|)."""
    return (abs(target_error) <= position_tolerance and abs(trolley_velocity) <= velocity_tolerance
            and abs(rope_length * math.sin(swing_angle)) <= position_tolerance
            and abs(rope_length * swing_rate * math.cos(swing_angle)) <= velocity_tolerance)
