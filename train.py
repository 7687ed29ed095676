#!/usr/bin/env python
"""Train a PPO or SAC policy on LadleCrane-v0 with Stable-Baselines3.

    python train.py --algo ppo                       # the shipped recipe (agents/hyperparams/ppo.yml)
    python train.py --algo ppo --timesteps 200000 --n-envs 8 --seed 1 -p learning_rate=1e-4
    python train.py --algo ppo --env-kwargs swing_weight=300 terminate_on_delivery=false
    python train.py --resume runs/ppo_20250101-120000          # continue from its last checkpoint
    python train.py --export runs/ppo_20250101-120000 --export-name ppo   # -> agents/policies/ppo.zip

Hyperparameters come from ``agents/hyperparams/<algo>.yml`` (or ``--hyperparams FILE``), a file in
rl-zoo3's format keyed by env id (``default`` as fallback), so ``python -m rl_zoo3.train --algo ppo --env
LadleCrane-v0 --gym-packages crane_env --conf-file agents/hyperparams/ppo.yml`` trains the same recipe
(keys: :mod:`agents.learning.hyperparams`).  This file is the command line only: the runs are
:mod:`agents.learning.experiment` (plan_run, train, export_policy), the callbacks
:mod:`agents.learning.callbacks`.

Each run writes ``runs/<algo>_<timestamp>/`` (or ``--run-dir``):

    command.txt            the exact command line(s) (one per invocation, resumes appended)
    config.yml             the resolved configuration: algo, env id, env_kwargs, hyperparameters, seed, n_envs,
                           timesteps, vec, device, versions, status, num_timesteps
    hyperparams.yml        the hyperparameters in the input file's layout: --hyperparams it to repeat the run
    model.zip              the final (or interrupted) model, with vecnormalize.pkl
    best_model.zip         the best model of the periodic evaluation, with best_model_vecnormalize.pkl
    checkpoints/           model_<steps>_steps.zip + model_<steps>_steps_vecnormalize.pkl (+ replay buffer)
    evaluations.npz        the periodic evaluation results (SB3's EvalCallback format)
    tb/                    TensorBoard logs: SB3's training scalars, physics/* (per-episode peak swing, residual
                           swing, peak dynamic deflection, RMS cabin acceleration, delivered rate, ...) and
                           reward_terms/* (per-episode sum of every reward term)

Ctrl-C (or SIGTERM) stops at the next env step and saves the model, the normalisation and a checkpoint; a
second Ctrl-C interrupts at once (still saving).  A start that fails (an unknown -p key, a bad --env-kwargs)
writes nothing.  ``--export`` writes one self-describing file (model, metadata and normalisation statistics).
See docs/training.md.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

# One BLAS thread, set before numpy is imported (an explicit OPENBLAS_NUM_THREADS wins), as evaluate.py does: the
# classical rivals' Riccati solves (RivalResidual's controller) run many times faster single-threaded on small
# matrices, and torch's own threads are set by --threads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from agents.learning.hyperparams import ALGOS, ConfigError, parse_key_values

ROOT = Path(__file__).resolve().parent


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="train.py", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Hyperparameter files: agents/hyperparams/{ppo,sac}.yml.  Full guide: docs/training.md")
    p.add_argument("--algo", choices=ALGOS, default=None, help="algorithm (default ppo; with --resume: the run's)")
    p.add_argument("--env", default=None, help="Gymnasium env id (default LadleCrane-v0)")
    p.add_argument("--env-kwargs", nargs="+", metavar="K=V", default=None,
                   help="env arguments (key=value pairs or one JSON object), merged over the file's env_kwargs")
    p.add_argument("--timesteps", type=int, default=None, help="total env steps (default: n_timesteps of the file)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: n_envs of the file)")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: drawn and recorded)")
    p.add_argument("--vec", choices=("dummy", "subproc", "batched"), default=None,
                   help="vector env: DummyVecEnv (default), SubprocVecEnv, or the batched numba LadleCraneVectorEnv")
    p.add_argument("--hyperparams", type=Path, default=None, help="hyperparameter YAML (default: "
                   "agents/hyperparams/<algo>.yml)")
    p.add_argument("-p", "--param", "--hyperparams-override", dest="params", nargs="+", action="extend",
                   metavar="K=V", default=[], help="override hyperparameters, e.g. -p learning_rate=1e-4 gamma=0.99")
    p.add_argument("--out", type=Path, default=ROOT / "runs", help="parent folder of run folders (default runs/)")
    p.add_argument("--name", default=None, help="run folder name (default <algo>_<timestamp>)")
    p.add_argument("--run-dir", type=Path, default=None, help="exact run folder (overrides --out/--name)")
    p.add_argument("--resume", type=Path, default=None, metavar="RUN",
                   help="continue RUN from its last checkpoint, keeping its step count and TensorBoard run")
    p.add_argument("--eval-freq", type=int, default=None, help="evaluate every N env steps (0: never; "
                   "default 50000)")
    p.add_argument("--eval-episodes", type=int, default=None, help="episodes per evaluation (default 10)")
    p.add_argument("--checkpoint-freq", type=int, default=None, help="checkpoint every N env steps "
                   "(0: only at the end; default 100000)")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto",
                   help="torch device (auto: cuda when available)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1: fastest for these "
                   "small MLPs on two cores, see docs/training_benchmark.md)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--verbose", type=int, default=1, choices=(0, 1), help="SB3 console logging")
    p.add_argument("--export", type=Path, default=None, metavar="RUN",
                   help="copy RUN's model into agents/policies/ as the shipped policy (no training)")
    p.add_argument("--export-name", default=None, help="shipped name for --export (default: the run's algo)")
    p.add_argument("--export-model", choices=("final", "best"), default="final",
                   help="which model of RUN to export")
    p.add_argument("--export-dir", type=Path, default=ROOT / "agents" / "policies", help=argparse.SUPPRESS)
    return p


def main(argv=None) -> int:
    """Command-line entry point (``argv`` without the program name); returns the exit status (0, or 130 after
    Ctrl-C).  A configuration error exits with its message (status 2)."""
    args = build_parser().parse_args(argv)
    from agents.learning import experiment

    command = experiment.command_line(argv)
    try:
        if args.export is not None:
            experiment.export_policy(args.export, args.export_name, args.export_model, args.export_dir, command)
            return 0
        plan = experiment.plan_run(
            algo=args.algo, env=args.env, timesteps=args.timesteps, n_envs=args.n_envs, seed=args.seed,
            vec=args.vec, hyperparams=args.hyperparams,
            env_kwargs=None if args.env_kwargs is None else parse_key_values(args.env_kwargs, "--env-kwargs"),
            params=parse_key_values(args.params, "-p/--param"), out=args.out, name=args.name,
            run_dir=args.run_dir, resume=args.resume, eval_freq=args.eval_freq, eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq, device=args.device, threads=args.threads,
            verbose=args.verbose, progress=not args.no_progress, command=command)
    except ConfigError as exc:
        print(f"train.py: {exc}", file=sys.stderr)
        return 2
    return experiment.train(plan)


if __name__ == "__main__":
    sys.exit(main())
