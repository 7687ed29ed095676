"""One Tune trial: one ordinary ``train.py`` run folder, trained in the trial's process, reported to Tune.

:func:`run_trial` is the Tune function trainable.  It plans the run with
:func:`agents.learning.experiment.plan_run` (the sweep's fixed options plus the trial's config, see
:func:`agents.sweep.space.plan_arguments`), trains it with :func:`agents.learning.experiment.train` in a local
staging folder, and reports through :class:`TuneReporter`:

* at each rollout end (no more often than every ``report_freq`` env steps) the metrics of :data:`METRICS`;
* with a Tune checkpoint whenever the run has written a new checkpoint (``--checkpoint-freq``), and at the end:
  the checkpoint *is the run folder* (model.zip + vecnormalize.pkl as after train.py's Ctrl-C, config.yml,
  command.txt, checkpoints/, tb/, ...), which Tune copies to ``<storage>/<experiment>/<trial>/checkpoint_N/``.

A trial that Tune restarts (a dead worker, ``FailureConfig(max_failures)``, ``--resume``) gets its last Tune
checkpoint back, a run folder, and continues it as ``train.py --resume`` does (its newest readable checkpoint,
the step count, the TensorBoard run).

Threads: torch and numba get the trial's CPU share (``int(CPU)`` of its resources, at least 1).
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from collections import deque
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml
from stable_baselines3.common.callbacks import BaseCallback

from agents.evaluation.done import done_mask, done_time, payload_speed
from agents.learning.experiment import command_line, latest_checkpoint, plan_run, train

from .space import cli_value, plan_arguments

__all__ = ["METRICS", "PHYSICS_METRICS", "TuneReporter", "limit_threads", "run_trial", "train_command",
           "trial_threads"]

#: physics/* scalars of the run's PhysicsLogger (agents.learning.callbacks) reported to Tune, as means over the
#: last ``window`` training episodes (SB3's ``rollout/ep_rew_mean`` window, 100).
PHYSICS_METRICS = ("peak_swing_deg", "residual_swing_deg", "delivered_rate", "episode_time_s",
                   "final_position_error_m", "peak_dynamic_deflection_mm", "rms_cabin_acceleration",
                   "physics_failure_rate")
#: Every metric a trial reports (NaN until known); see docs/sweeps.md.
METRICS = ("timesteps", "timesteps_planned", "episodes", "return_mean", "eval_return", *PHYSICS_METRICS,
           "done_time_s", "done_rate", "seed", "torch_threads", "numba_threads", "node_id")

_DONE_KEYS = ("time", "target", "trolley_position", "trolley_velocity", "payload_position", "swing_angle",
              "swing_rate", "pendulum_length", "rope_length", "target_rope_length", "rope_rate")


def _episode_done_time(rows: list[tuple], terminated_delivered: bool) -> float:
    """The benchmark's done time (:func:`agents.evaluation.done.done_time`, 5 s hold) of one training episode
    from its per-step infos; an episode the env ended on delivery is done at its final run of done samples."""
    a = np.asarray(rows, dtype=float)
    t, target, x, v, xp, th, thd, lp, rope, rope_target, rope_rate = a.T
    mask = done_mask(target, x, v, xp, payload_speed(v, th, thd, lp, rope_rate), rope - rope_target, rope_rate)
    return done_time(t, mask, hold=0.0 if terminated_delivered else 5.0)


class TuneReporter(BaseCallback):
    """Report a run's progress to ``report(metrics, run_dir_or_None)`` at rollout ends.

    Metrics (:data:`METRICS`): ``timesteps``; ``episodes`` (training episodes ended); ``return_mean`` (Monitor
    return over the last ``window`` episodes, as SB3's ``rollout/ep_rew_mean``); ``eval_return`` (the last
    periodic evaluation's mean return); the PhysicsLogger's ``physics/*`` per-episode figures
    (:data:`PHYSICS_METRICS`, read as the run logs them) and ``done_time_s`` / ``done_rate`` (the benchmark's done
    time of each training episode: mean over the done ones, fraction done), each over the last ``window``
    episodes; the run's seed and threads, the Ray node id.  NaN while unknown.

    When the run has written a new checkpoint since the last report, the run folder is first made a complete
    snapshot (model.zip and vecnormalize.pkl of the current model, config.yml ``status: interrupted`` at the current
    step: what train.py leaves after Ctrl-C) and passed as ``run_dir``.
    """

    def __init__(self, plan, report: Callable[[dict, Path | None], None], report_freq: int = 0,
                 extra: dict[str, Any] | None = None, window: int = 100):
        super().__init__()
        self.plan = plan
        self.report = report
        self.report_freq = int(report_freq)
        self.extra = dict(extra or {})
        self.window = int(window)
        self._last_report = -1
        ck = latest_checkpoint(plan.run_dir)
        self._last_checkpoint = ck[1] if ck else None
        self.episodes = 0
        self.eval_return = math.nan

    def _on_training_start(self) -> None:
        n = self.training_env.num_envs
        self._physics = {key: deque(maxlen=self.window) for key in PHYSICS_METRICS}
        self._done_times: deque[float] = deque(maxlen=self.window)
        self._rows: list[list[tuple]] = [[] for _ in range(n)]
        self._tee_logger()

    def _tee_logger(self) -> None:
        """Read the run's own physics/* and eval/mean_reward records as they are logged (whatever SB3's dump
        period): wrap this run's logger's ``record_mean`` and ``record``."""
        logger = self.model.logger
        record_mean, record = logger.record_mean, logger.record

        def _see(key, value):
            if key.startswith("physics/") and key[8:] in self._physics:
                self._physics[key[8:]].append(float(value))
            elif key == "eval/mean_reward":
                self.eval_return = float(value)

        def tee_mean(key, value, exclude=None):
            _see(key, value)
            record_mean(key, value, exclude)

        def tee(key, value, exclude=None):
            _see(key, value)
            record(key, value, exclude)

        logger.record_mean, logger.record = tee_mean, tee

    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        for i, info in enumerate(infos):
            if "trolley_position" not in info:
                continue
            self._rows[i].append(tuple(float(info[k]) for k in _DONE_KEYS))
            if dones[i]:
                self.episodes += 1
                truncated = bool(info.get("TimeLimit.truncated", False))
                if "physics_failure" in info or not self._rows[i]:
                    self._done_times.append(math.nan)
                else:
                    self._done_times.append(_episode_done_time(
                        self._rows[i], bool(info.get("delivered")) and not truncated))
                self._rows[i] = []
        return True

    def metrics(self) -> dict[str, Any]:
        """The metrics now (:data:`METRICS`)."""
        def mean(values) -> float:
            finite = [v for v in values if math.isfinite(v)]
            return float(np.mean(finite)) if finite else math.nan

        buf = getattr(self.model, "ep_info_buffer", None) or []
        if self.model is not None:
            steps = int(self.model.num_timesteps)
        else:  # train() had nothing to do (a resumed run already at its budget)
            steps = int(self.plan.checkpoint[1]) if self.plan.checkpoint else 0
        out: dict[str, Any] = {"timesteps": steps, "timesteps_planned": int(self.plan.timesteps),
                               "episodes": self.episodes, "return_mean": mean([e["r"] for e in buf]),
                               "eval_return": self.eval_return}
        physics = getattr(self, "_physics", {key: () for key in PHYSICS_METRICS})
        out.update({key: mean(values) for key, values in physics.items()})
        done = list(getattr(self, "_done_times", ()))
        out["done_time_s"] = mean(done)
        out["done_rate"] = float(np.mean([math.isfinite(d) for d in done])) if done else math.nan
        out["seed"] = int(self.plan.seed)
        out.update(self.extra)
        return out

    def _on_rollout_end(self) -> None:
        steps = int(self.model.num_timesteps)
        if self._last_report >= 0 and steps - self._last_report < self.report_freq:
            return
        self._last_report = steps
        ck = latest_checkpoint(self.plan.run_dir)
        if ck is not None and ck[1] != self._last_checkpoint:
            self._last_checkpoint = ck[1]
            self._snapshot(steps)
            try:
                self.report(self.metrics(), self.plan.run_dir)
            finally:
                _set_status(self.plan.run_dir, "running", steps)
        else:
            self.report(self.metrics(), None)

    def _snapshot(self, steps: int) -> None:
        """The run folder as train.py leaves it after an interruption now (model, normalisation, status)."""
        from agents.learning.callbacks import describe_model_file

        run_dir = self.plan.run_dir
        self.model.save(str(run_dir / "model.zip"))
        vn = self.model.get_vec_normalize_env()
        if vn is not None:
            vn.save(str(run_dir / "vecnormalize.pkl"))
        _set_status(run_dir, "interrupted", steps)
        describe_model_file(run_dir / "model.zip", run_dir, vn)


def _set_status(run_dir: Path, status: str, steps: int) -> None:
    path = Path(run_dir) / "config.yml"
    cfg = yaml.safe_load(path.read_text())
    cfg.update(status=status, num_timesteps=int(steps))
    path.write_text(yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None))


# ---------------------------------------------------------------------------------------------------------------
def trial_threads(cpus: float) -> int:
    """Threads for a trial of ``cpus`` CPUs: ``int(cpus)``, at least 1."""
    return max(1, int(cpus))


def limit_threads(threads: int) -> int:
    """torch and numba (this thread's parallel kernels) to ``threads`` threads; returns numba's count (capped by
    its NUMBA_NUM_THREADS pool, which the sweep sets to the same share for every Ray worker)."""
    import torch

    torch.set_num_threads(threads)
    try:
        import numba
    except ImportError:  # pragma: no cover - a dependency of crane_env
        return 0
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    return int(numba.get_num_threads())


def train_command(args: dict[str, Any], plan, name: str) -> str:
    """The ``train.py`` command that trains the same run (same recipe, overrides, seed and budget) into
    ``runs/<name>``: recorded in the run's command.txt and config.yml."""
    argv = ["--algo", plan.algo, "--env", plan.env_id]
    if args.get("hyperparams"):
        argv += ["--hyperparams", str(args["hyperparams"])]
    if args.get("env_kwargs"):
        import json

        argv += ["--env-kwargs", json.dumps(args["env_kwargs"], sort_keys=True)]
    argv += ["--timesteps", str(plan.timesteps), "--n-envs", str(plan.n_envs), "--seed", str(plan.seed),
             "--vec", plan.vec]
    for key, value in (args.get("params") or {}).items():
        argv += ["-p", f"{key}={cli_value(value)}"]
    argv += ["--eval-freq", str(plan.eval_freq), "--eval-episodes", str(plan.eval_episodes),
             "--checkpoint-freq", str(plan.checkpoint_freq), "--device", plan.device, "--threads",
             str(plan.threads), "--name", name]
    return command_line(argv)


def _tune_report(metrics: dict, run_dir: Path | None) -> None:
    from ray import tune

    checkpoint = tune.Checkpoint.from_directory(str(run_dir)) if run_dir is not None else None
    tune.report(metrics, checkpoint=checkpoint)


def run_trial(config: dict[str, Any], spec: dict[str, Any]) -> None:
    """Tune function trainable: train the run of ``config`` (sweep keys) under the sweep ``spec`` (a
    :class:`agents.sweep.runner.SweepSpec` as a dict) and report it (module docstring)."""
    import ray
    from ray import tune

    ctx = tune.get_context()
    cpus = float(ctx.get_trial_resources().required_resources.get("CPU", 1.0))
    threads = trial_threads(cpus)
    numba_threads = limit_threads(threads)
    extra = {"torch_threads": threads, "numba_threads": numba_threads,
             "node_id": ray.get_runtime_context().get_node_id()}
    # The staging folder lies in the trial's working directory, inside the Ray session's folder (Tune changes
    # into it unless RAY_CHDIR_TO_TRIAL_DIR=0), so that a trial killed before its cleanup leaves nothing elsewhere.
    in_trial_dir = os.environ.get("RAY_CHDIR_TO_TRIAL_DIR", "1") != "0"
    staging = Path(tempfile.mkdtemp(prefix=f"ladlecrane_{ctx.get_trial_id()}_", dir=os.getcwd() if in_trial_dir
                                    else None))
    run_dir = staging / "run"
    name = f"{spec.get('name') or 'sweep'}_{ctx.get_trial_id()}"  # = agents.sweep.links.run_name
    common = {"threads": threads, "verbose": int(spec.get("verbose", 0)), "progress": False,
              "device": spec["fixed"].get("device") or "cpu"}
    checkpoint = tune.get_checkpoint()
    try:
        if checkpoint is not None:
            checkpoint.to_directory(str(run_dir))
            plan = plan_run(resume=run_dir, command=command_line(["--resume", f"runs/{name}"]), **common)
        else:
            args = plan_arguments(config, spec["fixed"])
            args.pop("device")
            plan = plan_run(**args, run_dir=run_dir, **common)
            plan.command = train_command(args, plan, name)
        reporter = TuneReporter(plan, _tune_report, report_freq=int(spec.get("report_freq") or 0), extra=extra)
        started = time.monotonic()
        train(plan, extra_callbacks=(reporter,))
        metrics = reporter.metrics()
        metrics["train_time_s"] = time.monotonic() - started
        _tune_report(metrics, run_dir)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
