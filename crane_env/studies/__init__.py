"""The paper's parametric studies on the physics core: ``python -m crane_env.studies`` (see :mod:`.figures`)."""

from .figures import Study, main, moving_force_midspan, run_studies, select

__all__ = ["Study", "main", "moving_force_midspan", "run_studies", "select"]
