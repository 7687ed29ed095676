"""The environment layer: the spec of observation, action and reward, the batched step kernel, the single
env ``LadleCraneEnv``, the vector env ``LadleCraneVectorEnv`` and the renderer.  Builds on
:mod:`crane_env.physics` only."""

from .env import LadleCraneEnv
from .vector_env import LadleCraneVectorEnv

__all__ = ["LadleCraneEnv", "LadleCraneVectorEnv"]
