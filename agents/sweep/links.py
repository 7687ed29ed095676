"""Readable names for the trials' run folders: ``<experiment>/runs/<name>_<trial id>`` -> the trial's latest
Tune checkpoint (``../trial_<id>/checkpoint_<N>``), a relative symlink kept current while the sweep runs
(:class:`RunFolderLinks`, a Tune callback on the driver) and when its summary is written.

Tune names every checkpoint folder ``checkpoint_<N>``, so two trials' run folders would look alike to tools that
name a policy after its folder (``evaluate.py --policies A,B`` refuses duplicate names); the links give
``evaluate.py``, ``load_policy``, ``train.py --export/--resume`` and ``tensorboard --logdir <experiment>/runs``
one folder per trial under the name its ``command.txt`` uses.  Only on a file system (local or shared): an
object store has no symlinks, and there the checkpoint's own URI is the run folder.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from ray import tune

__all__ = ["RunFolderLinks", "link_run_folder", "run_name"]


def run_name(experiment_name: str, trial_id: str) -> str:
    """The run name of a trial (its link, and ``--name`` in its command.txt)."""
    return f"{experiment_name or 'sweep'}_{trial_id}"


def link_run_folder(experiment: str, name: str, checkpoint_path: str) -> Path | None:
    """Point ``experiment/runs/name`` at ``checkpoint_path`` (atomically replaced); None on an object store."""
    if re.match(r"^\w+://", str(experiment)) or not Path(checkpoint_path).is_dir() \
            or not Path(checkpoint_path).resolve().is_relative_to(Path(experiment).resolve()):
        return None  # an object store, or a checkpoint elsewhere (a moved experiment's stale callback)
    runs = Path(experiment) / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    link = runs / name
    tmp = runs / f".{name}.tmp"
    tmp.unlink(missing_ok=True)
    os.symlink(os.path.relpath(checkpoint_path, runs), tmp)
    os.replace(tmp, link)
    return link


class RunFolderLinks(tune.Callback):
    """Tune callback on the driver: after each reported checkpoint, link the trial's run folder
    (:func:`link_run_folder`); and note which trials ended (:attr:`ended`: trial id -> "complete" when it returned
    or a scheduler stopped it, "error" after its last failure), which tells an interrupted sweep's unfinished
    trials from the ones ASHA stopped."""

    def __init__(self, experiment: str, experiment_name: str):
        self.experiment = experiment
        self.experiment_name = experiment_name
        self.ended: dict[str, str] = {}

    def __setstate__(self, state):  # a tuner.pkl of an older version: no "ended" yet
        self.__dict__.update({"ended": {}, **state})

    def on_checkpoint(self, iteration, trials, trial, checkpoint, **info):
        try:
            link_run_folder(self.experiment, run_name(self.experiment_name, trial.trial_id), checkpoint.path)
        except OSError as exc:  # a file system without symlinks: the checkpoint path stays the run folder
            print(f"agents.sweep: cannot link the run folder of {trial.trial_id}: {exc}")

    def on_trial_complete(self, iteration, trials, trial, **info):
        self.ended[trial.trial_id] = "complete"

    def on_trial_error(self, iteration, trials, trial, **info):
        self.ended[trial.trial_id] = "error"
