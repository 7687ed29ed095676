"""The specification of ``LadleCrane-v0``, declared once: the observation entries (name, unit, definition,
scale), the nominal move and the env's default limits, the delivery ("settled") test, and the randomisation of
``LadleCraneRandom-v0``.

The kernel encodes observations from :data:`OBSERVATION` (through :func:`observation_scaling`), the
controllers and feature transforms decode them with :func:`decode_observation`, and the table in
``LadleCraneEnv``'s docstring is checked against :func:`observation_table` by a test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ..physics._jit import cached_njit
from ..physics.params import CraneParams

__all__ = [
    "DEFAULT_CONTROL_DT", "DEFAULT_MAX_ACCELERATION", "DEFAULT_MAX_SPEED", "DEFAULT_PHYSICS_DT",
    "DELIVERY_TOLERANCE", "NOMINAL_MOVE", "OBSERVATION", "OBS_BOUND", "OBS_INDEX", "OBS_NAMES", "OBS_SIZE",
    "RANDOMIZED_KWARGS", "ObservationEntry", "action_space", "decode_observation", "encode_observation", "is_settled",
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


#: The observation of LadleCrane-v0, in order.
OBSERVATION = (
    ObservationEntry("target_error", "m", "target - trolley position", 10.0),
    ObservationEntry("trolley_position", "m", "x_c, along the beam", "half_beam_length", "half_beam_length"),
    ObservationEntry("trolley_velocity", "m/s", "v_c", "max_speed"),
    ObservationEntry("swing_angle", "rad", "theta (+: payload ahead of trolley)", 0.1),
    ObservationEntry("swing_rate", "rad/s", "d theta / dt", 0.1),
    ObservationEntry("midspan_deflection", "m", "w(l_b/2), down, from the unloaded beam", 0.05),
    ObservationEntry("midspan_velocity", "m/s", "d w(l_b/2) / dt", 0.05),
    ObservationEntry("cabin_acceleration", "m/s^2", "vertical cabin acceleration, down", 1.0),
    ObservationEntry("rope_length", "m", "l_p (varies under randomisation)", 10.0),
)
OBS_NAMES = tuple(e.name for e in OBSERVATION)
OBS_INDEX = {name: i for i, name in enumerate(OBS_NAMES)}
OBS_SIZE = len(OBSERVATION)
#: Observations are clipped to [-OBS_BOUND, OBS_BOUND] (far outside normal operation).
OBS_BOUND = 100.0



def observation_space() -> spaces.Box:
    """The observation space of one crane: ``Box(-OBS_BOUND, OBS_BOUND, (OBS_SIZE,), float32)``."""
    return spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(OBS_SIZE,), dtype=np.float32)


def action_space() -> spaces.Box:
    """The action space of one crane: ``Box(-1, 1, (1,), float32)``, the acceleration command / a_max."""
    return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)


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


# ---- encoding and decoding ----------------------------------------------------------------------------------------
def observation_scaling(beam_length: float, max_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(offsets, scales), float64 arrays of length :data:`OBS_SIZE`, for a crane of span ``beam_length`` [m]
    and an env with speed limit ``max_speed`` [m/s]."""
    named = {"half_beam_length": 0.5 * float(beam_length), "max_speed": float(max_speed)}
    offsets = np.array([named[e.offset] if isinstance(e.offset, str) else e.offset for e in OBSERVATION])
    scales = np.array([named[e.scale] if isinstance(e.scale, str) else e.scale for e in OBSERVATION])
    return offsets, scales


def encode_observation(quantities, *, beam_length: float = _TABLE1.beam_length,
                       max_speed: float = DEFAULT_MAX_SPEED) -> np.ndarray:
    """Physical quantities (..., OBS_SIZE) in SI units, in :data:`OBS_NAMES` order -> observations, float32."""
    offsets, scales = observation_scaling(beam_length, max_speed)
    q = np.asarray(quantities, dtype=np.float64)
    return np.clip((q - offsets) / scales, -OBS_BOUND, OBS_BOUND).astype(np.float32)


def decode_observation(obs, *, beam_length: float = _TABLE1.beam_length,
                       max_speed: float = DEFAULT_MAX_SPEED) -> dict[str, np.ndarray]:
    """The physical quantities [SI] in a (batch of) observation(s): {name: array of shape (n,)}."""
    offsets, scales = observation_scaling(beam_length, max_speed)
    o = np.asarray(obs, dtype=np.float64).reshape(-1, OBS_SIZE)
    q = o * scales + offsets
    return {name: q[:, i] for i, name in enumerate(OBS_NAMES)}


def observation_table() -> list[tuple[str, str, str, str, str, str]]:
    """Rows (index, name, unit, definition, scale, offset), as text, as the env docstring's table states them."""
    return [(str(i), e.name, e.unit, e.definition, e.describe(e.scale), e.describe(e.offset))
            for i, e in enumerate(OBSERVATION)]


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
