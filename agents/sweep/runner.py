"""Running a sweep on Ray Tune: the sweep's specification, Ray (local or a cluster), the Tuner, resuming, and
the summary.

    spec = SweepSpec(fixed={"algo": "ppo", "timesteps": 200_000}, grid={"seed": [0, 1, 2]},
                     storage="runs/sweeps", name="ppo_seeds")
    outcome = run_sweep(spec)                    # a local Ray on this machine's cores
    outcome = run_sweep(spec, address="auto")    # a running cluster
    outcome = resume_sweep("runs/sweeps/ppo_seeds")
    print(outcome.summary.markdown())

The experiment folder ``<storage>/<name>/`` holds Tune's state, ``sweep.json`` (the :class:`SweepSpec`, read
back by :func:`resume_sweep`), ``summary.md`` / ``summary.csv``, and one folder per trial whose
``checkpoint_<N>/`` is the trial's run folder (:mod:`agents.sweep.trial`).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.learning.hyperparams import ConfigError

from .space import param_space, plan_arguments
from .summary import Summary, summarize
from .trial import run_trial, trial_threads

__all__ = ["MODES", "SweepOutcome", "SweepSpec", "connect_ray", "experiment_path", "read_spec", "resume_sweep",
           "run_sweep", "thread_env", "trial_dirname", "validate_spec"]

#: The natural direction of each metric (``--mode`` default): more is better for returns and rates.
MODES = {"return_mean": "max", "eval_return": "max", "delivered_rate": "max", "done_rate": "max"}
SPEC_FILE = "sweep.json"


@dataclass
class SweepSpec:
    """A sweep, JSON-serialisable (``sweep.json``).

    ``fixed``: train.py's options shared by every trial (keys of :func:`agents.sweep.space.plan_arguments`:
    algo, env, env_kwargs, timesteps, n_envs, seed, vec, hyperparams, params, eval_freq, eval_episodes,
    checkpoint_freq, device); ``grid`` / ``space``: what varies (:mod:`agents.sweep.space`); ``search``:
    "random" (Tune's variant generator: the grid x ``num_samples`` draws of the space) or "optuna";
    ``scheduler``: "fifo" or "asha" (on ``timesteps``, from ``grace_period`` env steps, keeping 1 in
    ``reduction_factor``); ``metric``/``mode``: what "best" means (ASHA and Optuna optimise it);
    ``cpus_per_trial``/``gpus_per_trial``: each trial's Ray resources (its torch and numba threads follow);
    ``max_failures``: restarts of a failed trial from its last checkpoint; ``report_freq``: env steps between
    reports to Tune (0: every rollout end); ``storage``: where results go (a path or a URI such as s3://...).
    """

    fixed: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list] = field(default_factory=dict)
    space: dict[str, list] = field(default_factory=dict)
    search: str = "random"
    num_samples: int = 1
    search_seed: int | None = None
    scheduler: str = "fifo"
    grace_period: int | None = None
    reduction_factor: float = 4.0
    metric: str = "return_mean"
    mode: str | None = None
    cpus_per_trial: float = 1.0
    gpus_per_trial: float = 0.0
    max_concurrent: int | None = None
    max_failures: int = 2
    report_freq: int = 0
    verbose: int = 0
    storage: str = "runs/sweeps"
    name: str = ""
    command: str = ""
    created: str = ""
    planned_timesteps: int | None = None

    def __post_init__(self):
        self.mode = self.mode or MODES.get(self.metric, "min")
        if not self.name:
            self.name = f"{self.fixed.get('algo') or 'ppo'}_{_dt.datetime.now():%Y%m%d-%H%M%S}"
        if not re.match(r"^\w+://", self.storage):
            self.storage = str(Path(self.storage).expanduser().resolve())

    @property
    def keys(self) -> list[str]:
        """The sweep keys (grid first, then space)."""
        return [*self.grid, *(k for k in self.space if k not in self.grid)]

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSpec:
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` returns: the experiment folder, Tune's ResultGrid, the summary, the wall time."""

    experiment: str
    results: Any
    summary: Summary
    wall_time_s: float
    exit_status: int


def experiment_path(spec: SweepSpec) -> str:
    return f"{spec.storage.rstrip('/')}/{spec.name}"


def _filesystem(path: str):
    """(pyarrow filesystem, path on it) of a local path or a URI."""
    import pyarrow.fs

    if re.match(r"^\w+://", path) and not path.startswith("file://"):
        return pyarrow.fs.FileSystem.from_uri(path)
    return pyarrow.fs.LocalFileSystem(), str(Path(path.removeprefix("file://")).resolve())


def _write_text(path: str, text: str) -> None:
    fs, fs_path = _filesystem(path)
    fs.create_dir(fs_path.rpartition("/")[0], recursive=True)
    with fs.open_output_stream(fs_path) as f:
        f.write(text.encode())


def _read_text(path: str) -> str | None:
    import pyarrow.fs

    fs, fs_path = _filesystem(path)
    if fs.get_file_info(fs_path).type != pyarrow.fs.FileType.File:
        return None
    with fs.open_input_stream(fs_path) as f:
        return f.read().decode()


def read_spec(experiment: str) -> SweepSpec:
    """The :class:`SweepSpec` in ``experiment/sweep.json``."""
    text = _read_text(f"{experiment.rstrip('/')}/{SPEC_FILE}")
    if text is None:
        raise ConfigError(f"--resume: {experiment}/{SPEC_FILE} not found (is {experiment} a sweep's experiment "
                          "folder, <storage>/<name>?)")
    return SweepSpec.from_dict(json.loads(text))


def _validation_configs(spec: SweepSpec) -> list[dict[str, Any]]:
    """One config per grid value and per space end / choice: every key and value gets planned once."""
    configs: list[dict[str, Any]] = [{}]
    for key, values in spec.grid.items():
        configs += [{key: v} for v in values]
    for key, (dist, *args) in spec.space.items():
        if dist == "choice":
            configs += [{key: v} for v in args[0]]
        else:
            low, high = args[0], args[1]
            configs += [{key: low}, {key: (high - 1) if "randint" in dist else high}]
    return configs


def validate_spec(spec: SweepSpec) -> int:
    """Check the sweep before anything runs: the options, and every swept value through
    :func:`agents.learning.experiment.plan_run` (hyperparameter keys, env arguments: one env is built per
    value).  Returns the planned env steps per trial.  Raises ConfigError."""
    from agents.learning.experiment import plan_run

    if spec.search not in ("random", "optuna"):
        raise ConfigError(f"--search = {spec.search!r} must be 'random' or 'optuna'")
    if spec.scheduler not in ("fifo", "asha"):
        raise ConfigError(f"--scheduler = {spec.scheduler!r} must be 'fifo' or 'asha'")
    if spec.mode not in ("min", "max"):
        raise ConfigError(f"--mode = {spec.mode!r} must be 'min' or 'max'")
    if spec.search == "optuna":
        if spec.grid:
            raise ConfigError("--search optuna samples --space; it takes no --grid (Optuna cannot search a grid: "
                              "put the values under --space KEY=choice:V1,V2)")
        if not spec.space:
            raise ConfigError("--search optuna needs a --space to search")
    if spec.num_samples < 1 or spec.cpus_per_trial <= 0 or spec.max_failures < 0 or spec.report_freq < 0:
        raise ConfigError("--num-samples and --cpus-per-trial must be > 0, --max-failures and --report-freq >= 0")
    with tempfile.TemporaryDirectory() as tmp:
        planned = None
        for i, config in enumerate(_validation_configs(spec)):
            try:
                plan = plan_run(**plan_arguments(config, spec.fixed), run_dir=Path(tmp) / f"check{i}", verbose=0,
                                progress=False)
            except ConfigError as exc:
                raise ConfigError(f"{config or 'the fixed options'}: {exc}") from None
            planned = plan.timesteps if planned is None else planned
    if spec.scheduler == "asha" and spec.grace_period is not None and not 0 < spec.grace_period <= planned:
        raise ConfigError(f"--grace-period = {spec.grace_period} must be in (0, --timesteps = {planned}]")
    return int(planned)


def thread_env(cpus_per_trial: float) -> dict[str, str]:
    """Environment of every Ray worker of the sweep: numba's, OpenMP's and MKL's thread pools sized to a trial's
    CPU share (torch is set in the trial); one OpenBLAS thread as train.py (an explicit OPENBLAS_NUM_THREADS
    wins)."""
    n = str(trial_threads(cpus_per_trial))
    return {"NUMBA_NUM_THREADS": n, "OMP_NUM_THREADS": n, "MKL_NUM_THREADS": n,
            "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}


def connect_ray(address: str | None = None, *, num_cpus: int | None = None, temp_dir: str | None = None,
                env_vars: dict[str, str] | None = None) -> bool:
    """Start a local Ray (``address`` None: ``num_cpus`` CPUs, default all; ``temp_dir`` its session folder) or
    join a cluster (``"auto"``, ``"HOST:PORT"``, ``"ray://HOST:10001"``), with ``env_vars`` for every worker.
    Returns whether this call connected (False: Ray was already initialised, nothing changes)."""
    # Tune warns at every experiment-state snapshot a checkpoint triggers within 5 s: frequent for short trials
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    import ray

    if ray.is_initialized():
        return False
    runtime_env = {"env_vars": dict(env_vars or {})}
    if address:
        if num_cpus is not None or temp_dir is not None:
            raise ConfigError("--num-cpus and --ray-temp-dir are for the local Ray (no --address); a cluster has "
                              "its own (ray start --num-cpus / --temp-dir)")
        ray.init(address=address, runtime_env=runtime_env)
    else:
        ray.init(address="local", num_cpus=num_cpus or os.cpu_count(), include_dashboard=False,
                 _temp_dir=None if temp_dir is None else str(Path(temp_dir).resolve()), runtime_env=runtime_env)
    return True


def trial_dirname(trial) -> str:
    """Trial folders are ``trial_<id>`` (the summary maps them to their configs)."""
    return f"trial_{trial.trial_id}"


def _trainable(spec: SweepSpec):
    from ray import tune

    resources = {"cpu": float(spec.cpus_per_trial)}
    if spec.gpus_per_trial:
        resources["gpu"] = float(spec.gpus_per_trial)
    return tune.with_resources(tune.with_parameters(run_trial, spec=spec.to_dict()), resources)


def _tuner(spec: SweepSpec):
    from ray import tune

    search_alg = None
    if spec.search == "optuna":
        from ray.tune.search.optuna import OptunaSearch

        search_alg = OptunaSearch(seed=spec.search_seed)
    elif spec.search_seed is not None:
        from ray.tune.search.basic_variant import BasicVariantGenerator

        search_alg = BasicVariantGenerator(random_state=spec.search_seed)
    scheduler = None
    if spec.scheduler == "asha":
        from ray.tune.schedulers import ASHAScheduler

        max_t = int(spec.planned_timesteps)
        scheduler = ASHAScheduler(time_attr="timesteps", max_t=max_t,
                                  grace_period=int(spec.grace_period or max(max_t // 16, 1)),
                                  reduction_factor=float(spec.reduction_factor))
    tune_config = tune.TuneConfig(
        metric=spec.metric, mode=spec.mode, search_alg=search_alg, scheduler=scheduler,
        num_samples=int(spec.num_samples), max_concurrent_trials=spec.max_concurrent,
        trial_dirname_creator=trial_dirname)
    from .links import RunFolderLinks

    run_config = tune.RunConfig(
        name=spec.name, storage_path=spec.storage,
        failure_config=tune.FailureConfig(max_failures=int(spec.max_failures)),
        checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
        callbacks=[RunFolderLinks(experiment_path(spec), spec.name)])
    return tune.Tuner(_trainable(spec), param_space=param_space(spec.grid, spec.space), tune_config=tune_config,
                      run_config=run_config)


def _run_folders(spec: SweepSpec, results) -> dict[str, str]:
    """Trial id -> its run folder: the link ``<experiment>/runs/<name>_<id>`` (refreshed) on a file system."""
    from .links import link_run_folder, run_name

    out = {}
    for result in results:
        trial_id = (result.metrics or {}).get("trial_id")
        if trial_id and result.checkpoint is not None:
            try:
                link = link_run_folder(experiment_path(spec), run_name(spec.name, trial_id), result.checkpoint.path)
            except OSError:
                link = None
            if link is not None:
                out[trial_id] = str(link)
    return out


def _summary(spec: SweepSpec, results, wall_time_s: float, ended=None) -> Summary:
    experiment = experiment_path(spec)
    header = [f"# Sweep `{spec.name}`", "",
              f"- command: `{spec.command}`" if spec.command else "- command: (in Python)",
              f"- experiment folder: `{experiment}`",
              f"- metric: {spec.mode} `{spec.metric}`; search: {spec.search}; scheduler: {spec.scheduler}",
              f"- wall time of this invocation: {wall_time_s:.1f} s", ""]
    name = re.sub(r"\W+", "_", spec.name).strip("_") or "sweep_best"
    return summarize(results, spec.keys, spec.metric, spec.mode, storage=spec.storage, experiment=experiment,
                     export_name=name, header=header, run_folders=_run_folders(spec, results), ended=ended)


def _links_callback(tuner):
    """The RunFolderLinks callback the tuner runs with (None through Ray Client, where it runs remotely)."""
    from .links import RunFolderLinks

    local = getattr(tuner, "_local_tuner", None)  # (no public accessor of a restored tuner's run config)
    callbacks = local.get_run_config().callbacks if local is not None else None
    return next((c for c in callbacks or [] if isinstance(c, RunFolderLinks)), None)


def _fit(spec: SweepSpec, tuner, started: float, log, ended_before=()) -> SweepOutcome:
    callback = _links_callback(tuner)
    results = tuner.fit()
    wall = time.monotonic() - started
    ended = None if callback is None else {*callback.ended, *ended_before}
    summary = _summary(spec, results, wall, ended)
    experiment = experiment_path(spec)
    _write_text(f"{experiment}/summary.md", summary.markdown())
    _write_text(f"{experiment}/summary.csv", summary.csv())
    statuses = [row["status"] for row in summary.rows]
    print(f"\n{summary.markdown()}\nsummary: {experiment}/summary.md and summary.csv", file=log)
    status = 0
    if "unfinished" in statuses or "error" in statuses:
        status = 130 if "unfinished" in statuses else 1
        print(f"{statuses.count('unfinished')} unfinished and {statuses.count('error')} failed trial(s); "
              f"continue with: python -m agents.sweep --resume {experiment}", file=log)
    return SweepOutcome(experiment, results, summary, wall, status)


def run_sweep(spec: SweepSpec, *, address: str | None = None, num_cpus: int | None = None,
              ray_temp_dir: str | None = None, log=None) -> SweepOutcome:
    """Check ``spec`` (:func:`validate_spec`), connect Ray (:func:`connect_ray`), write ``sweep.json`` and run the
    sweep; write ``summary.md`` / ``summary.csv`` into the experiment folder.  Ray is shut down afterwards if
    this call started or joined it.  Raises ConfigError (nothing is written) for a sweep that cannot start."""
    log = sys.stdout if log is None else log
    started = time.monotonic()
    spec.planned_timesteps = validate_spec(spec)
    experiment = experiment_path(spec)
    if _read_text(f"{experiment}/{SPEC_FILE}") is not None:
        raise ConfigError(f"{experiment} already holds a sweep; continue it with --resume {experiment}, or choose "
                          "another --name")
    spec.created = spec.created or _dt.datetime.now().isoformat(timespec="seconds")
    connected = connect_ray(address, num_cpus=num_cpus, temp_dir=ray_temp_dir,
                            env_vars=thread_env(spec.cpus_per_trial))
    try:
        _write_text(f"{experiment}/{SPEC_FILE}", json.dumps(spec.to_dict(), indent=1, default=str) + "\n")
        return _fit(spec, _tuner(spec), started, log)
    finally:
        if connected:
            import ray

            ray.shutdown()


def resume_sweep(experiment: str, *, address: str | None = None, num_cpus: int | None = None,
                 ray_temp_dir: str | None = None, log=None) -> SweepOutcome:
    """Continue the sweep in ``experiment`` (``<storage>/<name>``) after Ctrl-C, a crash or failed trials
    (``Tuner.restore``: unfinished trials go on and errored ones resume from their last checkpoint; finished
    ones stay as they are), then write its summary."""
    from ray import tune

    log = sys.stdout if log is None else log
    started = time.monotonic()
    if not re.match(r"^\w+://", experiment):
        experiment = str(Path(experiment).expanduser().resolve())
    spec = read_spec(experiment)
    spec.storage, spec.name = experiment.rstrip("/").rpartition("/")[0], experiment.rstrip("/").rpartition("/")[2]
    connected = connect_ray(address, num_cpus=num_cpus, temp_dir=ray_temp_dir,
                            env_vars=thread_env(spec.cpus_per_trial))
    try:
        if not tune.Tuner.can_restore(experiment):
            raise ConfigError(f"--resume: {experiment} holds no Tune experiment state to restore")
        tuner = tune.Tuner.restore(experiment, trainable=_trainable(spec), resume_unfinished=True,
                                   resume_errored=True)
        # the trials that had ended before (completed, or stopped by the scheduler) stay as they are
        analysis = getattr(tuner.get_results(), "_experiment_analysis", None)
        ended_before = [t.trial_id for t in getattr(analysis, "trials", None) or [] if t.status == "TERMINATED"]
        return _fit(spec, tuner, started, log, ended_before)
    finally:
        if connected:
            import ray

            ray.shutdown()

