"""The paper's parametric studies on the physics core: ``python -m crane_env.studies`` (see :mod:`.cli`)."""

from .cli import main
from .references import moving_force_midspan
from .registry import select
from .runner import run_studies, warm_up
from .scenario import Study

__all__ = ["Study", "main", "moving_force_midspan", "run_studies", "select", "warm_up"]
