"""``evaluate.py --suite NAME``: every controller on every scenario of a frozen suite, ranked, with provenance.

Writes into the output folder ``<suite>_results.csv`` (one row per controller and scenario), ``<suite>_results.json``
(the rows, the leaderboard, the per-family and paired tables, and the provenance: suite version and digest, every
scenario's digest, the metric code's hash, package versions, the command) and ``<suite>_report.md``.  Nothing in
them depends on the wall clock, so a rerun with the same code and library versions gives the same bytes; the
run's wall time is printed only.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from importlib import metadata
from pathlib import Path

import numpy as np

from agents.control.controllers import BASELINE_NAMES, baseline_controllers

from . import benchmark as bm
from .entries import _names, _trained_observed, eval_env_kwargs, layout_mismatch, split_names
from .suites import Suite

__all__ = ["FIELD_RIVALS", "controller_factories", "markdown", "provenance", "run_suite", "timing_markdown",
           "write_results"]

_VERSIONED = ("numpy", "scipy", "numba", "gymnasium", "stable-baselines3", "torch", "casadi")


def _baseline_factory(name: str) -> Callable:
    def factory(env):
        return baseline_controllers([name], env=env)[name]

    return factory


def _mpc_factory(env):
    from agents.control.mpc import MPCController

    return MPCController(env=env)


def _lqg_factory(env):
    from agents.control.field_controllers import LQGController

    return LQGController(env=env)


def _tracking_lqg_factory(shaper: str) -> Callable:
    def factory(env):
        from agents.control.field_controllers import TrackingLQGController

        return TrackingLQGController(shaper, env=env)

    return factory


#: Rivals built for the field conditions (they read the env's spec through ``env=``), beside the baselines:
#: LQG (estimator + LQR, dead-time predictor), LQG tracking the fastest ZV-, ZVD- and EI-shaped plans re-planned
#: on the identified length (the robust shapers planned on the measured rope), and the MPC.
FIELD_RIVALS: dict[str, Callable] = {"lqg": _lqg_factory, "zv_fast_lqg": _tracking_lqg_factory("zv"),
                                     "zvd_lqg": _tracking_lqg_factory("zvd"), "ei_lqg": _tracking_lqg_factory("ei"),
                                     "mpc": _mpc_factory}


def _policy_factory(policy) -> Callable:
    def factory(env):
        bind = getattr(policy, "bind", None)  # a policy on a classical rival builds the rival for this env
        return bind(env) if bind is not None else policy

    return factory


def controller_factories(controllers: str, policies: list, suite: Suite,
                         skipped: list | None = None) -> list[tuple[str, Callable, list[str]]]:
    """(name, factory, notes) for a ``--controllers`` spec (``all``: every baseline and every rival of
    :data:`FIELD_RIVALS`; ``none``; names; or plug-ins ``package.module:factory``) and loaded learned policies (entries of :mod:`agents.evaluation.entries`).  A
    learned policy whose observation is not the suite's (it names its ``observed`` quantities in its env
    arguments, default LadleCrane-v0's) is left out with a note (appended to ``skipped`` as (name, reason)),
    unless it is a shipped family with a member that observes the suite's quantities (``LearnedPolicy.variant_for``:
    "ppo" runs as the field PPO on the field suite, under its own name); a second name for a model already in the
    list is left out the same way."""
    names = split_names(controllers)
    if names == ["all"]:
        names = list(BASELINE_NAMES) + list(FIELD_RIVALS)
    elif names == ["none"]:
        names = []
    out = []
    for name in names:
        if ":" in name:
            out.append((name.rpartition(":")[2], bm.load_factory(name), [f"plug-in {name}"]))
        elif name in FIELD_RIVALS:
            out.append((name, FIELD_RIVALS[name], []))
        else:
            baseline_controllers([name])  # ValueError for an unknown name, before anything runs
            out.append((name, _baseline_factory(name), []))
    observed = suite.scenarios[0].env_arguments().get("observed")
    models = {}  # model file -> the name it runs under on this suite
    for entry in policies:
        trained = _trained_observed(entry)
        variant_for = getattr(entry.predictor, "variant_for", None)
        variant = variant_for(observed) if variant_for is not None and _names(trained) != _names(observed) else None
        if variant is not None:  # a shipped family ("ppo"): the member that observes the suite's quantities
            kw, control_dt, notes = eval_env_kwargs(variant)
            entry = dataclasses.replace(entry, env_kwargs=kw, control_dt=control_dt,
                                        notes=[*notes, f"{entry.name} bound to this suite's env: {variant.path.name}"])
            trained = _trained_observed(dataclasses.replace(entry, predictor=variant))
        path = getattr(variant or entry.predictor, "path", None)
        if path is not None and Path(path).resolve() in models:
            reason = f"the same model as {models[Path(path).resolve()]!r} on this suite"
            print(f"note: policy {entry.name!r} skipped on suite {suite.name!r}: {reason}")
            if skipped is not None:
                skipped.append((entry.name, reason))
            continue
        if _names(trained) != _names(observed):
            reason = layout_mismatch(trained, observed, "the suite's env")
            print(f"note: policy {entry.name!r} skipped on suite {suite.name!r}: {reason}")
            if skipped is not None:
                skipped.append((entry.name, reason))
            continue
        if path is not None:
            models[Path(path).resolve()] = entry.name
        out.append((entry.name, _policy_factory(entry.predictor), list(entry.notes)))
    return out


def run_suite(suite: Suite, factories, *, physics_dt: float, batch: int, log=None, timing: dict | None = None,
              histories: dict | None = None) -> list:
    """Every controller on every scenario.  ``timing`` receives per controller the decision time per env and
    control step (mean and 99th percentile [ms]) and the controller's wall time [s]; ``histories`` the histories
    of :func:`agents.evaluation.suite_plots.history_scenarios`."""
    from .suite_plots import history_scenarios

    rows = []
    wanted = set(history_scenarios(suite)) if histories is not None else ()
    for name, factory, _ in factories:
        t0 = time.perf_counter()
        steps: list[float] = []
        rows += bm.evaluate_controller(factory, suite, name=name, physics_dt=physics_dt, batch=batch, log=log,
                                       timings=steps, histories=histories, history_scenarios=wanted)
        wall = time.perf_counter() - t0
        if timing is not None:
            ms = 1e3 * np.asarray(steps)
            timing[name] = {"decision_ms_mean": float(ms.mean()), "decision_ms_p99": float(np.percentile(ms, 99)),
                            "wall_time_s": wall}
        if log:
            log(f"{name}: done in {wall:.1f} s")
    return rows


def timing_markdown(timing: dict, batch: int) -> str:
    """The wall-clock table (not part of the results files: it changes from run to run)."""
    lines = [f"Decision time per env and control step (the controller's `predict` on a batch of up to {batch} envs, "
             "divided by the batch; wall clock on this machine) and each controller's wall time for the suite:", "",
             "| controller | decision mean [ms] | decision p99 [ms] | suite wall time [s] |", "|---|---|---|---|"]
    for name, t in timing.items():
        lines.append(f"| {name} | {t['decision_ms_mean']:.3f} | {t['decision_ms_p99']:.3f} | {t['wall_time_s']:.0f} |")
    return "\n".join(lines) + "\n"


def provenance(suite: Suite, command: list[str], physics_dt: float) -> dict:
    versions = {}
    for package in _VERSIONED:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return {"suite": suite.name, "suite_version": suite.version, "suite_digest": suite.digest(),
            "scenario_digests": {s.name: s.digest() for s in suite.scenarios},
            "metric_code_hash": bm.metric_code_hash(), "physics_dt": physics_dt, "python": platform.python_version(),
            "versions": versions, "command": list(command)}


def _fmt(x, spec="{:.2f}") -> str:
    return "never" if isinstance(x, float) and math.isnan(x) else spec.format(x)


def markdown(suite: Suite, rows: list, reference: str | None, skipped: list | None = None) -> str:
    board = bm.leaderboard(rows)
    lines = [f"### Leaderboard: suite {suite.label()}", "",
             f"Ranked by restricted mean done time (never done = the {max(sc.horizon for sc in suite.scenarios):g} s "
             "horizon; ties by residual swing). "
             "Excess: done time minus the scenario's lower bound (the rigid trolley's minimum time into the "
             "0.02 m band at a_max, v_max plus the dead time; the hoist's when slower; a knock's time when the "
             "payload cannot be done across it).", "",
             "| rank | controller | mean done time [s] | mean excess [s] | delivered [95 % CI] | residual swing "
             "[deg] | peak swing [deg] | W_k cabin [m/s^2] | command TV [m/s^2] | effort [m^2/s^3] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in board:
        lines.append(f"| {r['rank']} | {r['controller']} | {r['restricted_mean_done_time']:.2f} | "
                     f"{r['mean_excess']:.2f} | {100 * r['delivered']:.0f} % [{100 * r['delivered_low']:.0f}, "
                     f"{100 * r['delivered_high']:.0f}] | {r['residual_swing_deg']:.3f} | {r['peak_swing_deg']:.2f} | "
                     f"{r['wk_cabin_rms']:.4f} | {r['command_tv']:.1f} | {r['effort_u2']:.2f} |")
    for name, reason in skipped or ():
        lines.append(f"| - | {name} | not run: {reason} | | | | | | | |")
    fam = bm.family_table(rows)
    names = [r["controller"] for r in board]
    lines += ["", "### Mean excess over the lower bound per family [s] (delivered share)", "",
              "| family | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for family in suite.families:
        cells = [f"{fam[family][n]['mean_excess']:.1f} ({100 * fam[family][n]['delivered']:.0f} %)"
                 if n in fam.get(family, {}) else "" for n in names]
        lines.append(f"| {family} | " + " | ".join(cells) + " |")
    if reference and reference in names and len(names) > 1:
        paired = bm.paired_table(rows, reference)
        lines += ["", f"### Paired against {reference}: excess difference (other - {reference}) with a paired "
                  "bootstrap 95 % interval; delivered: exact McNemar", "",
                  "| controller | mean difference [s] | 95 % interval | delivered only by it / only by reference | "
                  "McNemar p |", "|---|---|---|---|---|"]
        for name in names:
            if name == reference:
                continue
            p = paired[name]
            lines.append(f"| {name} | {p['excess']['mean']:+.2f} | [{p['excess']['low']:+.2f}, "
                         f"{p['excess']['high']:+.2f}] | {p['delivered']['a_only']} / {p['delivered']['b_only']} | "
                         f"{p['delivered']['p_value']:.3g} |")
    return "\n".join(lines) + "\n"


def write_results(out: Path, suite: Suite, rows: list, reference: str | None, prov: dict, text: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    dicts = [asdict(r) for r in rows]
    csv_path = out / f"{suite.name}_results.csv"
    with csv_path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(dicts[0]) if dicts else ["controller"])
        writer.writeheader()
        writer.writerows(dicts)
    payload = {"provenance": prov, "leaderboard": bm.leaderboard(rows), "families": bm.family_table(rows),
               "paired": bm.paired_table(rows, reference) if reference and len({r.controller for r in rows}) > 1
               else {}, "rows": dicts}
    json_path = out / f"{suite.name}_results.json"
    json_path.write_text(json.dumps(_clean(payload), indent=1, sort_keys=True, allow_nan=False) + "\n")
    md_path = out / f"{suite.name}_report.md"
    md_path.write_text(text + "\n```\n" + json.dumps(prov, indent=1, sort_keys=True) + "\n```\n")
    return [csv_path, json_path, md_path]


def _clean(x):
    """JSON-ready: nan / inf -> None (never done), tuples -> lists."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


#: ``--quick``: the shortest horizon [s], and how much a scenario's horizon leaves after its lower bound and the
#: done hold (so that a smoke run can be done in every scenario and never reports a negative excess).
QUICK_HORIZON, QUICK_MARGIN = 20.0, 10.0


def quick_scenario(scenario):
    """The scenario of a ``--quick`` smoke run: its horizon cut to QUICK_HORIZON, or to what its lower bound
    needs (bound + DONE_HOLD + QUICK_MARGIN, whole seconds; a knock inside the longer horizon can raise the
    bound, hence the loop), never beyond the suite's own horizon."""
    import dataclasses

    from .done import DONE_HOLD
    from .suites import lower_bound

    horizon = min(scenario.horizon, QUICK_HORIZON)
    for _ in range(4):
        short = dataclasses.replace(scenario, horizon=horizon)
        config, episode = short.episode()
        need = min(scenario.horizon, math.ceil(lower_bound(config, episode) + DONE_HOLD + QUICK_MARGIN))
        if need <= horizon:
            break
        horizon = need
    return short


def suite_main(args, argv, learned_entries: list) -> int:
    """``evaluate.py --suite``: run, print, write (into ``args.out`` or a fresh scratch folder), plot, and with
    ``--update-readme`` rewrite the README's ``benchmark_<suite>`` block."""
    import tempfile

    from crane_env.docblocks import README, update_readme_block

    from .suites import get_suite

    suite = get_suite(args.suite)
    if args.quick:  # a smoke run: one scenario per family, a short horizon, the env's physics step
        firsts = {}
        for s in suite.scenarios:
            firsts.setdefault(s.family, quick_scenario(s))
        suite = Suite(suite.name, suite.version, tuple(firsts.values()))
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix=f"ladlecrane-{suite.name}-"))
    report_dir = os.path.relpath(out.resolve(), README.parent)
    if args.update_readme and (report_dir.startswith("..") or args.quick):
        print(f"evaluate.py: --update-readme needs the full suite and --out inside {README.parent} (the README "
              f"links to the report), got {out}{' with --quick' if args.quick else ''}", file=sys.stderr)
        return 2
    physics_dt = args.physics_dt
    skipped: list = []
    factories = controller_factories(args.controllers, learned_entries, suite, skipped)
    if not factories:
        print("evaluate.py: nothing to evaluate on the suite", file=sys.stderr)
        return 2
    names = [n for n, _, _ in factories]
    reference = args.reference if args.reference in names else names[0]
    print(f"note: suite {suite.label()}; output folder {out}", file=sys.stderr)
    t0 = time.perf_counter()
    timing: dict = {}
    histories: dict | None = None if args.no_plots else {}
    rows = run_suite(suite, factories, physics_dt=physics_dt, batch=args.batch,
                     log=lambda m: print(m, file=sys.stderr, flush=True), timing=timing, histories=histories)
    wall = time.perf_counter() - t0
    text = markdown(suite, rows, reference, skipped)
    timing_text = timing_markdown(timing, args.batch)
    print(text)
    print(timing_text)
    written = write_results(out, suite, rows, reference, provenance(suite, command_of(argv), physics_dt), text)
    timing_path = out / f"{suite.name}_timing.json"
    timing_path.write_text(json.dumps({"batch": args.batch, "episodes": len(rows), "wall_time_s": wall,
                                       "controllers": timing}, indent=1, sort_keys=True) + "\n")
    written.append(timing_path)
    if histories is not None:
        from .suite_plots import plot_done_times, plot_histories

        (out / "plots").mkdir(exist_ok=True)
        plot_done_times(rows, suite, out / "plots" / f"{suite.name}_done_times.png")
        plot_histories(histories, suite, out / "plots" / f"{suite.name}_histories.png")
        written += [out / "plots" / f"{suite.name}_done_times.png", out / "plots" / f"{suite.name}_histories.png"]
    print(f"wrote {', '.join(str(p) for p in written)} ({len(rows)} episodes, {wall:.0f} s)", file=sys.stderr)
    if args.update_readme:
        block = readme_block(suite, text, timing_text, report_dir, len(rows), wall, command_of(argv))
        if update_readme_block(f"benchmark_{suite.name}", block):
            print(f"updated {README} block benchmark_{suite.name}", file=sys.stderr)
    return 0


def readme_block(suite: Suite, text: str, timing_text: str, report_dir: str, episodes: int, wall: float,
                 command: list[str]) -> str:
    """The README's excerpt: the leaderboard (the report's first table), the timing, links to the report."""
    leaderboard = text.split("\n### ", 1)[0].split("\n", 1)[1]  # the first table, without its heading
    return (f"Suite {suite.label()}, generated by `python {' '.join(command)}` ({episodes} episodes, "
            f"{wall / 60:.1f} min on this machine); per-family and paired tables in "
            f"[{report_dir}/{suite.name}_report.md]({report_dir}/{suite.name}_report.md), plots in "
            f"[{report_dir}/plots]({report_dir}/plots).\n\n" + leaderboard.strip() + "\n\n" + timing_text)


def command_of(argv) -> list[str]:
    return ["evaluate.py"] + list(argv if argv is not None else sys.argv[1:])
