"""LadleCrane: a flexible-beam ladle crane with a swinging payload and a suspended cabin.

Layers, each importing only the ones before it:

* :mod:`crane_env.physics`: parameters, equations of motion, Newmark, profiles and shapers, ``simulate()``
  (numpy, scipy, numba);
* :mod:`crane_env.envs`: the Gymnasium environments ``LadleCrane-v0`` / ``LadleCraneRandom-v0`` and their
  vector env, on one batched kernel;
* :mod:`crane_env.studies`: the paper's parametric studies (``python -m crane_env.studies``), on the physics only.

Importing this package registers the environments with Gymnasium and does nothing else.
"""

from gymnasium.envs.registration import register, registry

from .envs import LadleCraneEnv, LadleCraneVectorEnv
from .envs.spec import FIELD_KWARGS, FIELD_MAX_EPISODE_STEPS, RANDOMIZED_KWARGS
from .physics import (
    ConstantSpeedProfile,
    CraneParams,
    Newmark,
    NewmarkConvergenceError,
    ShapedProfile,
    SimulationResult,
    StationaryProfile,
    TrapezoidalProfile,
    ei_shaper,
    simulate,
    zv_shaper,
    zvd_shaper,
)

__all__ = [
    "FIELD_KWARGS",
    "RANDOMIZED_KWARGS",
    "ConstantSpeedProfile",
    "CraneParams",
    "LadleCraneEnv",
    "LadleCraneVectorEnv",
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

for _id, _kwargs, _steps in (("LadleCrane-v0", {}, 900), ("LadleCraneRandom-v0", dict(RANDOMIZED_KWARGS), 900),
                             ("LadleCraneField-v0", dict(FIELD_KWARGS), FIELD_MAX_EPISODE_STEPS)):
    if _id not in registry:
        register(
            id=_id,
            entry_point="crane_env.envs.env:LadleCraneEnv",
            vector_entry_point="crane_env.envs.vector_env:LadleCraneVectorEnv",
            max_episode_steps=_steps,
            kwargs=_kwargs,
        )
