"""The physics core: parameters, equations of motion, Newmark integration, trolley profiles and input shapers,
and ``simulate()``.  Imports only numpy, scipy and numba; nothing here knows about Gymnasium."""

from .newmark import Newmark, NewmarkConvergenceError
from .params import CraneParams
from .profiles import (
    ConstantSpeedProfile,
    ShapedProfile,
    StationaryProfile,
    TrapezoidalProfile,
    ei_shaper,
    zv_shaper,
    zvd_shaper,
)
from .simulate import SimulationResult, simulate

__all__ = [
    "ConstantSpeedProfile",
    "CraneParams",
    "Newmark",
    "NewmarkConvergenceError",
    "ShapedProfile",
    "SimulationResult",
    "StationaryProfile",
    "TrapezoidalProfile",
    "ei_shaper",
    "simulate",
    "zv_shaper",
    "zvd_shaper",
]
