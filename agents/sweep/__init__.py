"""Seeds and hyperparameter sweeps of train.py's recipes on Ray Tune (``python -m agents.sweep``, docs/sweeps.md).

* :mod:`agents.sweep.space`: what varies (``--grid``, ``--space``) and a trial's train.py arguments;
* :mod:`agents.sweep.trial`: one Tune trial = one train.py run folder (:func:`run_trial`, :class:`TuneReporter`);
* :mod:`agents.sweep.runner`: the sweep (:class:`SweepSpec`, :func:`run_sweep`, :func:`resume_sweep`), Ray;
* :mod:`agents.sweep.summary`: the table of trials and the best one;
* :mod:`agents.sweep.cli`: the command line.

Needs the ``sweep`` extra (``pip install -e '.[train,sweep]'``: ray[tune], optuna).  ``import agents.sweep`` does
not import Ray; running a sweep does.
"""

from __future__ import annotations

from .runner import SweepOutcome, SweepSpec, resume_sweep, run_sweep
from .summary import Summary, summarize

__all__ = ["Summary", "SweepOutcome", "SweepSpec", "resume_sweep", "run_sweep", "summarize"]
