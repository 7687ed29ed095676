"""Controllers for LadleCrane-v0, their evaluation, and learned policies.

Layers, each importing only the ones before it (and :mod:`crane_env`):

* :mod:`agents.control`: classical controllers (trapezoids, input shapers, LQR) answering SB3's ``predict``;
* :mod:`agents.evaluation`: metrics, scenarios, the episode runner and the report of ``evaluate.py``;
* :mod:`agents.learning`: Stable-Baselines3 training (run folders, callbacks, wrappers) and ``load_policy``:
  the only layer that imports torch / Stable-Baselines3.

``import agents`` gives the controllers; :func:`load_policy` imports the learning layer when called.
"""

from __future__ import annotations

from .control.controllers import (
    BASELINE_NAMES,
    ConstantController,
    Controller,
    FastShapedController,
    LQRController,
    ShapedController,
    TrackingLQRController,
    TrapezoidController,
    ZeroController,
    baseline_controllers,
    paper_profiles,
)

__all__ = [
    "BASELINE_NAMES",
    "ConstantController",
    "Controller",
    "FastShapedController",
    "LQRController",
    "ShapedController",
    "TrackingLQRController",
    "TrapezoidController",
    "ZeroController",
    "baseline_controllers",
    "load_policy",
    "paper_profiles",
]


def load_policy(name_or_path, **kwargs):
    """:func:`agents.learning.policy.load_policy` (imports torch and Stable-Baselines3 on first call)."""
    from .learning.policy import load_policy as _load_policy

    return _load_policy(name_or_path, **kwargs)
