"""The summary table of a sweep: one row per trial (status, swept values, seed, final metrics, node, run
folder), the best trial by the sweep's metric, and the command that exports it; as Markdown and CSV.

:func:`summarize` builds a :class:`Summary` from Tune's results (``ResultGrid``) or from plain rows.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from dataclasses import dataclass, field
from typing import Any

__all__ = ["METRIC_COLUMNS", "Summary", "summarize", "trial_status"]

#: Final metrics shown per trial (see agents.sweep.trial.METRICS).
METRIC_COLUMNS = ("timesteps", "return_mean", "eval_return", "residual_swing_deg", "peak_swing_deg",
                  "delivered_rate", "done_time_s", "done_rate", "episodes", "time_total_s")


def _number(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def trial_status(metrics: dict, error, terminated: bool | None) -> str:
    """``completed`` (trained its whole budget), ``error`` (failed more than max_failures), ``stopped`` (ended
    early by the scheduler) or ``unfinished`` (the sweep was interrupted: ``--resume`` continues it)."""
    if error is not None:
        return "error"
    steps, planned = _number(metrics.get("timesteps")), _number(metrics.get("timesteps_planned"))
    if math.isfinite(steps) and math.isfinite(planned) and steps >= planned:
        return "completed"
    return "stopped" if terminated else "unfinished"


@dataclass
class Summary:
    """Rows (dicts keyed by :attr:`columns`), the best row, and how it was chosen."""

    rows: list[dict[str, Any]]
    keys: list[str]
    metric: str
    mode: str
    experiment: str = ""
    best: dict[str, Any] | None = None
    export_name: str = "sweep_best"
    header: list[str] = field(default_factory=list)

    @property
    def columns(self) -> list[str]:
        extra = [self.metric] if self.metric not in METRIC_COLUMNS else []
        return ["trial", "status", *self.keys, *(["seed"] if "seed" not in self.keys else []), *METRIC_COLUMNS,
                *extra, "node_id", "node_ip", "run_folder", "best"]

    def export_command(self) -> str | None:
        """``python train.py --export BEST_RUN --export-name NAME`` (None without a best trial)."""
        if self.best is None:
            return None
        return f"python train.py --export {self.best['run_folder']} --export-name {self.export_name}"

    def csv(self) -> str:
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=self.columns, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        for row in self.rows:
            writer.writerow({k: row.get(k, "") for k in self.columns})
        return out.getvalue()

    def markdown(self) -> str:
        def cell(key, value) -> str:
            if key == "run_folder" and value and self.experiment and not re.match(r"^\w+://", str(value)):
                try:
                    return os.path.relpath(str(value), self.experiment)
                except ValueError:
                    return str(value)
            if key == "node_id":
                return str(value)[:8]
            if isinstance(value, float):
                return "nan" if not math.isfinite(value) else f"{value:.4g}"
            return "" if value is None else str(value).replace("|", "\\|")

        lines = list(self.header)
        lines += ["| " + " | ".join(self.columns) + " |", "|" + "---|" * len(self.columns)]
        lines += ["| " + " | ".join(cell(k, row.get(k, "")) for k in self.columns) + " |" for row in self.rows]
        lines.append("")
        if self.best is None:
            lines.append(f"No best trial: no trial reported a finite `{self.metric}` with a run folder.")
        else:
            lines += [f"Best ({self.mode} `{self.metric}` = {self.best.get(self.metric):.6g}): trial "
                      f"`{self.best['trial']}`, run folder `{self.best['run_folder']}`.", "",
                      "Export it as a shipped policy (from the repository root):", "", "```bash",
                      self.export_command(), "```"]
        return "\n".join(lines) + "\n"


def _storage_uri(path: str, storage: str) -> str:
    """A checkpoint's path with the scheme of an object store (pyarrow paths drop it)."""
    scheme = re.match(r"^(\w+)://", storage or "")
    if scheme and scheme.group(1) != "file" and not re.match(r"^\w+://", path):
        return f"{scheme.group(1)}://{path}"
    return path


def summarize(results, keys, metric: str, mode: str, *, storage: str = "", experiment: str = "",
              export_name: str = "sweep_best", header=(), run_folders: dict[str, str] | None = None,
              ended=None) -> Summary:
    """The summary of Tune's ``results`` (a ``ResultGrid``; or rows, dicts with the columns) for the sweep keys
    ``keys``; best = the row of extreme finite ``metric`` (``mode`` "max"/"min") that has a run folder.
    ``run_folders``: trial id -> run folder, instead of the trial's checkpoint path; ``ended``: the ids of the
    trials that ended (a trial neither ended nor complete is ``unfinished``; None: Tune's trial status decides)."""
    run_folders = run_folders or {}
    rows = []
    if results and isinstance(next(iter(results)), dict):
        rows = [dict(r) for r in results]
    else:
        statuses = {}
        analysis = getattr(results, "_experiment_analysis", None)  # the trials' own status (no public accessor)
        for trial in getattr(analysis, "trials", None) or []:
            statuses[trial.trial_id] = trial.status == "TERMINATED"
        if ended is not None:  # which trials ended (returned, or stopped by the scheduler): the others did not
            statuses = {tid: tid in ended for tid in statuses}
        for result in results:
            metrics = dict(result.metrics or {})
            config = dict(result.config or {})
            trial_id = metrics.get("trial_id") or os.path.basename(str(result.path))
            row = {"trial": trial_id, **{k: config.get(k, metrics.get(k)) for k in keys}}
            row.update({k: metrics.get(k) for k in ("seed", *METRIC_COLUMNS, metric, "node_id", "node_ip")})
            row["run_folder"] = run_folders.get(trial_id) or (
                _storage_uri(result.checkpoint.path, storage) if result.checkpoint else "")
            row["status"] = trial_status(metrics, result.error, statuses.get(trial_id))
            rows.append(row)
    rows.sort(key=lambda r: str(r.get("trial")))
    sign = 1.0 if mode == "max" else -1.0
    candidates = [r for r in rows if r.get("run_folder") and math.isfinite(_number(r.get(metric)))]
    best = max(candidates, key=lambda r: sign * _number(r.get(metric))) if candidates else None
    for row in rows:
        row["best"] = "yes" if row is best else ""
    return Summary(rows=rows, keys=list(keys), metric=metric, mode=mode, experiment=experiment, best=best,
                   export_name=export_name, header=list(header))
