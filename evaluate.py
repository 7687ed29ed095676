"""Rank the shipped learned policies against the classical baselines on LadleCrane-v0.

    python evaluate.py --out results             # shipped policies + every baseline, 100 randomised episodes
    python evaluate.py --policies none           # baselines only (into a fresh scratch folder)
    python evaluate.py --policies runs/ppo_0 --controllers lqr,zvd --n-episodes 20
    python evaluate.py --quick                   # a few short, coarse episodes (smoke test)
    python evaluate.py --out results --update-readme   # and rewrite the README's evaluation block
    python evaluate.py --suite field --out results      # the benchmark: every controller on the frozen field suite
    python evaluate.py --suite field --controllers lqr,my_pkg.my_module:make_controller   # plug in your own

Every controller runs the same scenarios with paired seeds (agents.evaluation.scenarios): the paper's nominal
move and ``--n-episodes`` randomised ones; episodes run to a fixed horizon with terminate_on_delivery=False at
the fine physics step ``--physics-dt`` (agents.evaluation.runner).  Metrics: agents.evaluation.metrics; the
report: agents.evaluation.report; documented in docs/evaluation.md.

Prints markdown tables and writes evaluation.csv, evaluation.json, evaluation.md and plots/*.png into ``--out``
(default: a fresh scratch folder, whose path is printed).  Nothing else is written unless asked for.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
import tempfile
from pathlib import Path

# The controllers' Riccati and Kalman solves are on 5 x 5 matrices: a multithreaded BLAS only adds its
# synchronisation (measured: full-state LQR on the field suite 11.3 ms -> 0.66 ms per decision with one thread).
# Set before numpy is imported; an explicit OPENBLAS_NUM_THREADS wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from agents.control.controllers import BASELINE_NAMES


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policies", default="shipped",
                   help="learned policies: 'shipped' (default: those agents.learning.policy ships), 'none', or a "
                        "comma-separated list of shipped names, run folders or model files")
    p.add_argument("--controllers", default="all",
                   help="baselines, comma-separated: 'all' (default), 'none', or names among "
                        + ", ".join(BASELINE_NAMES))
    p.add_argument("--n-episodes", type=int, default=None, help="randomised episodes (default 100; --quick: 3)")
    p.add_argument("--seed", type=int, default=0, help="seed of the randomised scenarios (default 0)")
    p.add_argument("--out", default=None, help="output folder (default: a fresh scratch folder)")
    p.add_argument("--update-readme", action="store_true",
                   help="rewrite README.md's evaluation block from this run (--out must be inside the repository)")
    p.add_argument("--physics-dt", type=float, default=None,
                   help="physics step [s] (default 0.002, resolving the cabin vibration; --quick: 0.02)")
    p.add_argument("--horizon", type=float, default=None, help="episode length [s] (default 90; --quick: 40)")
    p.add_argument("--sweep-points", type=int, default=None,
                   help="rope lengths of the nominal-move rope sweep, evenly 3..12 m (default 10; --quick: 3)")
    p.add_argument("--reference", default=None,
                   help="controller the paired differences are taken against (default: the first learned "
                        "policy, else lqr)")
    p.add_argument("--batch", type=int, default=16,
                   help="episodes stepped together in one vector env (default 16; 1: one env per episode)")
    p.add_argument("--quick", action="store_true",
                   help="smoke test: 3 episodes, physics_dt 0.02 s, 40 s horizon (cabin metrics then coarse)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--suite", default=None, choices=("ideal", "field"),
                   help="run the frozen benchmark suite (agents.evaluation.suites) instead; --controllers may name "
                        "plug-ins 'package.module:factory' (factory(env) -> object with SB3's predict)")
    return p


def _settings(args) -> str | None:
    """Fill the --quick-dependent defaults into ``args``; an error message if a setting is out of range."""
    q = args.quick
    args.n_episodes = args.n_episodes if args.n_episodes is not None else (3 if q else 100)
    args.physics_dt = args.physics_dt if args.physics_dt is not None else (0.02 if q else 0.002)
    args.horizon = args.horizon if args.horizon is not None else (40.0 if q else 90.0)
    args.sweep_points = args.sweep_points if args.sweep_points is not None else (3 if q else 10)
    if args.sweep_points < 0:
        return f"--sweep-points = {args.sweep_points} must be >= 0"
    if args.n_episodes < 0:
        return f"--n-episodes = {args.n_episodes} must be >= 0"
    if not (args.physics_dt > 0 and math.isfinite(args.physics_dt)):
        return f"--physics-dt = {args.physics_dt} must be a finite number > 0 s"
    if not (args.horizon > 5.0 and math.isfinite(args.horizon)):
        return f"--horizon = {args.horizon} must be > 5 s (the residual-swing window)"
    return None


def _entries(args):
    """(entries, reference, None) or (None, None, error message)."""
    from agents.evaluation.entries import PolicyLoadError, baseline_entries, learned_entries, runnable_on
    from agents.evaluation.runner import hold_steps

    try:
        baselines = baseline_entries(args.controllers)
    except ValueError as exc:
        return None, None, f"--controllers: {exc}"
    learned = []
    if args.policies.strip() not in ("", "none"):
        # Only now the learning layer (torch, SB3); sys.modules first, so tests can substitute it.
        try:
            learning = importlib.import_module("agents.learning.policy")
        except ModuleNotFoundError as exc:  # torch / SB3 not installed: the baselines still run
            if args.policies.strip() != "shipped" or exc.name not in ("torch", "stable_baselines3"):
                raise
            print(f"note: learned policies skipped: cannot import agents.learning.policy ({exc})")
            learning = None
        try:
            learned = learned_entries(args.policies, learning) if learning else []
        except PolicyLoadError as exc:
            return None, None, str(exc)
        learned, skipped = runnable_on(learned)  # LadleCrane-v0's observation: the field policies cannot run
        for name, reason in skipped:
            print(f"note: policy {name!r} skipped: {reason}")
        if learned and "torch" in sys.modules:  # small MLPs: one thread is fastest and leaves the other core alone
            sys.modules["torch"].set_num_threads(1)
    entries = learned + baselines
    names = [e.name for e in entries]
    if not entries:
        return None, None, "nothing to evaluate (no controllers, no policies)"
    if len(set(names)) != len(names):
        return None, None, f"duplicate controller names {names}"
    reference = args.reference or (learned[0].name if learned else ("lqr" if "lqr" in names else names[0]))
    if reference not in names:
        return None, None, f"--reference {reference!r} is not among the evaluated controllers {names}"
    for control_dt in {e.control_dt for e in entries}:
        try:
            hold_steps(control_dt, args.physics_dt)
        except ValueError:
            return None, None, f"--physics-dt = {args.physics_dt} s must divide the control period {control_dt} s"
    return entries, reference, None


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.suite:
        from agents.evaluation.suite_report import suite_main

        args.physics_dt = args.physics_dt if args.physics_dt is not None else (0.02 if args.quick else 0.002)
        learned = []
        if args.policies.strip() not in ("", "none"):
            from agents.evaluation.entries import learned_entries

            learned = learned_entries(args.policies, importlib.import_module("agents.learning.policy"))
        return suite_main(args, argv, learned)
    error = _settings(args)
    entries, reference, error = (None, None, error) if error else _entries(args)
    if error:
        print(f"evaluate.py: {error}", file=sys.stderr)
        return 2
    from agents.evaluation import report, runner, scenarios
    from agents.evaluation.metrics import METRIC_UNITS, paired_differences
    from crane_env.docblocks import README, update_readme_block
    from crane_env.envs.spec import RANDOMIZED_KWARGS

    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ladlecrane-evaluation-"))
    report_dir = os.path.relpath(out.resolve(), README.parent)
    if args.update_readme and report_dir.startswith(".."):
        print(f"evaluate.py: --update-readme needs --out inside {README.parent} (the README links to the "
              f"report), got {out}", file=sys.stderr)
        return 2
    print(f"note: output folder {out}", file=sys.stderr)
    dt, horizon = args.physics_dt, args.horizon
    notes = [f"physics_dt = {dt:g} s (cabin metrics resolve up to {0.5 / dt:g} Hz; the env's default 0.02 s "
             f"would not resolve the cabin's vibration above about 10 Hz); control period "
             f"{scenarios.CONTROL_DT:g} s; horizon {horizon:g} s; terminate_on_delivery=False"]
    if dt > 0.005:
        notes.append(f"coarse physics_dt {dt:g} s: the cabin acceleration and W_k figures are not converged")
    dt_check = runner.physics_dt_check(dt, horizon)
    notes.append("physics_dt check (1.2 m/s trapezoid, nominal move, physics_dt vs physics_dt / 4): " + ", ".join(
        f"{k} {100 * v:+.2f} %" for k, v in dt_check.items()))
    notes += [f"{e.name}: {n}" for e in entries for n in e.notes]
    for n in notes:
        print(f"note: {n}")

    ev = runner.evaluate(entries, scenarios.random_scenarios(args.n_episodes, args.seed),
                         scenarios.rope_sweep_scenarios(args.sweep_points), seed=args.seed, physics_dt=dt,
                         horizon=horizon, batch=args.batch, log=lambda s: print(s, file=sys.stderr, flush=True))
    summary = ev.summary()
    paired = paired_differences(ev.per_episode, reference, ev.names) if args.n_episodes > 1 and len(ev.names) > 1 \
        else {}
    config = {"command": ["evaluate.py"] + list(argv if argv is not None else sys.argv[1:]),
              "n_episodes": args.n_episodes, "seed": args.seed, "physics_dt": dt,
              "control_dt": scenarios.CONTROL_DT, "horizon": horizon, "nominal": scenarios.NOMINAL,
              "randomized": {k: list(v) for k, v in RANDOMIZED_KWARGS.items()},
              "controllers": ev.names, "reference": reference, "notes": notes, "physics_dt_check": dt_check,
              "metric_units": METRIC_UNITS, "wall_time_s": ev.wall_time}
    text = report.markdown_report(ev, config, summary, paired)
    print(text)
    written = report.write_report(out, ev, config, summary, paired, text, plots=not args.no_plots)
    print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr)
    if args.update_readme and update_readme_block("evaluation", report.readme_block(ev, config, summary,
                                                                                     report_dir)):
        print(f"updated {README} block evaluation", file=sys.stderr)
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    sys.exit(main())
