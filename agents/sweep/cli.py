"""``python -m agents.sweep``: seeds and hyperparameter sweeps of any train.py recipe on Ray Tune.

    python -m agents.sweep --algo ppo --timesteps 200000 --grid seed=0,1,2 learning_rate=1e-3,3e-4
    python -m agents.sweep --algo ppo --search optuna --num-samples 16 --scheduler asha \\
        --space learning_rate=loguniform:1e-4:3e-3 gamma=uniform:0.98:0.999 n_steps=choice:128,256
    python -m agents.sweep --address auto --storage /shared/sweeps --name ppo_seeds --grid seed=0,1,2,3
    python -m agents.sweep --resume runs/sweeps/ppo_seeds        # after Ctrl-C, a crash, failed trials

Each trial is one train.py run folder (Tune's checkpoint of the trial); the sweep writes
``<storage>/<name>/summary.md`` and ``summary.csv`` and prints the best trial's export command.  Guide:
docs/sweeps.md.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from agents.learning.hyperparams import ALGOS, ConfigError, parse_key_values

__all__ = ["build_parser", "main", "spec_from_args"]

#: Options that define a sweep: they cannot change on --resume (sweep.json fixes them).
_SWEEP_OPTIONS = ("algo", "env", "env_kwargs", "timesteps", "n_envs", "seed", "vec", "hyperparams", "params",
                  "eval_freq", "eval_episodes", "checkpoint_freq", "device", "grid", "space", "search", "num_samples",
                  "search_seed", "scheduler", "grace_period", "reduction_factor", "metric", "mode", "cpus_per_trial",
                  "gpus_per_trial", "max_concurrent", "max_failures", "report_freq", "verbose")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m agents.sweep", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="Sweep keys: seed, n_envs, env.KEY (an env argument), or a hyperparameter. "
                                       "Guide: docs/sweeps.md")
    run = p.add_argument_group("the runs (train.py's options, shared by every trial)")
    run.add_argument("--algo", choices=ALGOS, default=None, help="algorithm (default ppo)")
    run.add_argument("--env", default=None, help="Gymnasium env id (default LadleCrane-v0)")
    run.add_argument("--env-kwargs", nargs="+", metavar="K=V", default=None, help="env arguments of every trial")
    run.add_argument("--timesteps", type=int, default=None, help="env steps per trial (default: the recipe's)")
    run.add_argument("--n-envs", type=int, default=None, help="parallel envs per trial (default: the recipe's)")
    run.add_argument("--seed", type=int, default=None, help="seed of every trial when seed is not swept "
                     "(default: drawn per trial and recorded)")
    run.add_argument("--vec", choices=("dummy", "subproc", "batched"), default=None,
                     help="vector env of each trial (subproc: give each trial --cpus-per-trial >= n_envs)")
    run.add_argument("--hyperparams", type=Path, default=None, help="hyperparameter YAML (default: the algo's)")
    run.add_argument("-p", "--param", dest="params", nargs="+", action="extend", metavar="K=V", default=[],
                     help="hyperparameter overrides of every trial")
    run.add_argument("--eval-freq", type=int, default=None, help="periodic evaluation every N env steps (0: off)")
    run.add_argument("--eval-episodes", type=int, default=None, help="episodes per evaluation")
    run.add_argument("--checkpoint-freq", type=int, default=None,
                     help="checkpoint every N env steps: also how often Tune gets the run folder and where a "
                          "failed trial resumes from (default 100000; 0: only at the end)")
    run.add_argument("--device", choices=("cpu", "auto", "cuda"), default="cpu",
                     help="torch device of each trial (default cpu; cuda needs --gpus-per-trial)")
    run.add_argument("--verbose", type=int, default=0, choices=(0, 1), help="SB3 console logging of each trial")

    sweep = p.add_argument_group("what varies")
    sweep.add_argument("--grid", nargs="+", metavar="K=V1,V2", default=[], help="grid over values, e.g. "
                       "seed=0,1 learning_rate=1e-3,3e-4 (every combination)")
    sweep.add_argument("--space", nargs="+", metavar="K=DIST:ARGS", default=[],
                       help="sampled keys: uniform|loguniform:LOW:HIGH, quniform|qloguniform:LOW:HIGH:Q, "
                            "randint|lograndint:LOW:HIGH, qrandint:LOW:HIGH:Q, choice:V1,V2,...")
    sweep.add_argument("--search", choices=("random", "optuna"), default="random",
                       help="random: the grid x --num-samples draws of the space; optuna: Optuna's sampler through "
                            "Tune (--space only)")
    sweep.add_argument("--num-samples", type=int, default=1, help="draws of the space (with a grid: repeats of it)")
    sweep.add_argument("--search-seed", type=int, default=None, help="seed of the search's sampler")
    sweep.add_argument("--scheduler", choices=("fifo", "asha"), default="fifo",
                       help="asha: stop poor trials early (on env steps; needs --metric that every report has)")
    sweep.add_argument("--grace-period", type=int, default=None,
                       help="ASHA: env steps before a trial can be stopped (default timesteps/16)")
    sweep.add_argument("--reduction-factor", type=float, default=4.0, help="ASHA: keep 1 in this many per rung")
    sweep.add_argument("--metric", default="return_mean",
                       help="what 'best' is, and what ASHA/Optuna optimise (default return_mean; e.g. eval_return, "
                            "residual_swing_deg, done_time_s)")
    sweep.add_argument("--mode", choices=("min", "max"), default=None,
                       help="default: max for returns and rates, min otherwise")

    where = p.add_argument_group("where it runs")
    where.add_argument("--address", default=None,
                       help="join a running Ray cluster: auto, HOST:PORT, or ray://HOST:10001 (default: start a "
                            "local Ray on this machine's cores)")
    where.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: all cores)")
    where.add_argument("--ray-temp-dir", default=None, help="session folder of the local Ray (default /tmp/ray)")
    where.add_argument("--cpus-per-trial", type=float, default=1.0,
                       help="CPUs per trial (its torch and numba threads: int of it, at least 1)")
    where.add_argument("--gpus-per-trial", type=float, default=0.0, help="GPUs per trial")
    where.add_argument("--max-concurrent", type=int, default=None, help="at most this many trials at once")
    where.add_argument("--max-failures", type=int, default=2,
                       help="restarts of a failed trial from its last checkpoint (default 2)")
    where.add_argument("--report-freq", type=int, default=0,
                       help="env steps between reports to Tune (default 0: every rollout end; raise it for SAC)")
    where.add_argument("--storage", default="runs/sweeps",
                       help="parent of the experiment folder: a path (shared by all nodes on a cluster) or a URI "
                            "(s3://..., gs://...); default runs/sweeps")
    where.add_argument("--name", default=None, help="experiment folder name (default <algo>_<timestamp>)")
    where.add_argument("--resume", nargs="?", const="", default=None, metavar="EXPERIMENT",
                       help="continue a sweep: EXPERIMENT folder, or --storage/--name")
    return p


def spec_from_args(args: argparse.Namespace, command: str = ""):
    """The :class:`agents.sweep.runner.SweepSpec` of parsed arguments."""
    from .runner import SweepSpec
    from .space import parse_grid, parse_space

    fixed = {
        "algo": args.algo, "env": args.env, "timesteps": args.timesteps, "n_envs": args.n_envs, "seed": args.seed,
        "vec": args.vec, "hyperparams": None if args.hyperparams is None else str(args.hyperparams.resolve()),
        "env_kwargs": None if args.env_kwargs is None else parse_key_values(args.env_kwargs, "--env-kwargs"),
        "params": parse_key_values(args.params, "-p/--param"), "eval_freq": args.eval_freq,
        "eval_episodes": args.eval_episodes, "checkpoint_freq": args.checkpoint_freq, "device": args.device,
    }
    grid, space = parse_grid(args.grid), parse_space(args.space)
    return SweepSpec(
        fixed=fixed, grid=grid, space=space, search=args.search, num_samples=args.num_samples,
        search_seed=args.search_seed, scheduler=args.scheduler, grace_period=args.grace_period,
        reduction_factor=args.reduction_factor, metric=args.metric, mode=args.mode,
        cpus_per_trial=args.cpus_per_trial, gpus_per_trial=args.gpus_per_trial, max_concurrent=args.max_concurrent,
        max_failures=args.max_failures, report_freq=args.report_freq, verbose=args.verbose, storage=args.storage,
        name=args.name or "", command=command)


def main(argv=None) -> int:
    """Command-line entry point; returns the exit status (0; 1 with failed trials; 130 with unfinished ones; 2
    for a sweep that cannot start)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        import ray  # noqa: F401
    except ImportError:
        print("python -m agents.sweep: Ray Tune is not installed; pip install -e '.[train,sweep]'", file=sys.stderr)
        return 2
    from .runner import resume_sweep, run_sweep

    command = " ".join(shlex.quote(a) for a in [sys.executable, "-m", "agents.sweep",
                                                 *(sys.argv[1:] if argv is None else argv)])
    try:
        if args.resume is not None:
            defaults = parser.parse_args([])
            changed = [f"--{k.replace('_', '-')}" for k in _SWEEP_OPTIONS if getattr(args, k) != getattr(defaults, k)]
            if changed:
                raise ConfigError(f"--resume: {', '.join(changed)} cannot change on resume (the sweep's sweep.json "
                                  "fixes them)")
            experiment = args.resume
            if not experiment:
                if not args.name:
                    raise ConfigError("--resume needs the experiment folder, or --storage and --name")
                experiment = f"{args.storage.rstrip('/')}/{args.name}"
            outcome = resume_sweep(experiment, address=args.address, num_cpus=args.num_cpus,
                                   ray_temp_dir=args.ray_temp_dir)
        else:
            outcome = run_sweep(spec_from_args(args, command), address=args.address, num_cpus=args.num_cpus,
                                ray_temp_dir=args.ray_temp_dir)
    except ConfigError as exc:
        print(f"python -m agents.sweep: {exc}", file=sys.stderr)
        return 2
    return outcome.exit_status
