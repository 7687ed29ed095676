"""``evaluate.py --suite NAME``: every controller on every scenario of a frozen suite, ranked, with provenance.

Writes into the output folder ``<suite>_results.csv`` (one row per controller and scenario), ``<suite>_results.json``
(the rows, the leaderboard, the per-family and paired tables, and the provenance: suite version and digest, every
scenario's digest, the metric code's hash, package versions, the command) and ``<suite>_report.md``.  Nothing in
them depends on the wall clock, so a rerun with the same code and library versions gives the same bytes; the
run's wall time is printed only.
"""

from __future__ import annotations

import csv
import json
import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from importlib import metadata
from pathlib import Path

from agents.control.controllers import BASELINE_NAMES, baseline_controllers

from . import benchmark as bm
from .entries import split_names
from .suites import Suite

__all__ = ["controller_factories", "markdown", "provenance", "run_suite", "write_results"]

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


def _tracking_lqg_factory(env):
    from agents.control.field_controllers import TrackingLQGController

    return TrackingLQGController(env=env)


#: Rivals built for the field conditions (they read the env's spec through ``env=``), beside the baselines:
#: LQG (estimator + LQR, dead-time predictor), LQG tracking the zv_fast plan re-planned on the identified length,
#: and the MPC.
FIELD_RIVALS: dict[str, Callable] = {"lqg": _lqg_factory, "zv_fast_lqg": _tracking_lqg_factory,
                                     "mpc": _mpc_factory}


def _policy_factory(policy) -> Callable:
    def factory(env):
        return policy

    return factory


def controller_factories(controllers: str, policies: list, suite: Suite) -> list[tuple[str, Callable, list[str]]]:
    """(name, factory, notes) for a ``--controllers`` spec (``all``: every baseline and every rival of
    :data:`FIELD_RIVALS`; ``none``; names; or plug-ins ``package.module:factory``) and loaded learned policies (entries of :mod:`agents.evaluation.entries`).  A
    learned policy whose observation is not the suite's (it names its ``observed`` quantities in its env
    arguments, default LadleCrane-v0's) is left out with a note."""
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
    for entry in policies:
        trained = (entry.env_kwargs or {}).get("observed")
        if _names(trained) != _names(observed):
            print(f"note: policy {entry.name!r} skipped on suite {suite.name!r}: it observes "
                  f"{_names(trained)}, the suite's env observes {_names(observed)}")
            continue
        out.append((entry.name, _policy_factory(entry.predictor), list(entry.notes)))
    return out


def _names(observed) -> tuple[str, ...]:
    from crane_env.envs.spec import observed_names

    return observed_names(observed)


def run_suite(suite: Suite, factories, *, physics_dt: float, batch: int, log=None) -> list:
    rows = []
    for name, factory, _ in factories:
        t0 = time.perf_counter()
        rows += bm.evaluate_controller(factory, suite, name=name, physics_dt=physics_dt, batch=batch, log=log)
        if log:
            log(f"{name}: done in {time.perf_counter() - t0:.1f} s")
    return rows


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


def markdown(suite: Suite, rows: list, reference: str | None) -> str:
    board = bm.leaderboard(rows)
    lines = [f"### Leaderboard: suite {suite.label()}", "",
             f"Ranked by restricted mean done time (never done = the {max(sc.horizon for sc in suite.scenarios):g} s "
             "horizon; ties by residual swing). "
             "Excess: done time minus the scenario's lower bound (rigid trolley at a_max, v_max plus the dead "
             "time; the hoist's minimum time when slower).", "",
             "| rank | controller | mean done time [s] | mean excess [s] | delivered [95 % CI] | residual swing "
             "[deg] | peak swing [deg] | W_k cabin [m/s^2] | command TV [m/s^2] | effort [m^2/s^3] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in board:
        lines.append(f"| {r['rank']} | {r['controller']} | {r['restricted_mean_done_time']:.2f} | "
                     f"{r['mean_excess']:.2f} | {100 * r['delivered']:.0f} % [{100 * r['delivered_low']:.0f}, "
                     f"{100 * r['delivered_high']:.0f}] | {r['residual_swing_deg']:.3f} | {r['peak_swing_deg']:.2f} | "
                     f"{r['wk_cabin_rms']:.4f} | {r['command_tv']:.1f} | {r['effort_u2']:.2f} |")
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


def suite_main(args, argv, learned_entries: list) -> int:
    """``evaluate.py --suite``: run, print, write (into ``args.out`` or a fresh scratch folder)."""
    import tempfile

    from .suites import get_suite

    suite = get_suite(args.suite)
    if args.quick:  # a smoke run: one scenario per family, a short horizon, the env's physics step
        import dataclasses

        firsts = {}
        for s in suite.scenarios:
            firsts.setdefault(s.family, dataclasses.replace(s, horizon=min(s.horizon, 20.0)))
        suite = Suite(suite.name, suite.version, tuple(firsts.values()))
    physics_dt = args.physics_dt
    factories = controller_factories(args.controllers, learned_entries, suite)
    if not factories:
        print("evaluate.py: nothing to evaluate on the suite", file=sys.stderr)
        return 2
    names = [n for n, _, _ in factories]
    reference = args.reference if args.reference in names else names[0]
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix=f"ladlecrane-{suite.name}-"))
    print(f"note: suite {suite.label()}; output folder {out}", file=sys.stderr)
    t0 = time.perf_counter()
    rows = run_suite(suite, factories, physics_dt=physics_dt, batch=args.batch,
                     log=lambda m: print(m, file=sys.stderr, flush=True))
    text = markdown(suite, rows, reference)
    print(text)
    written = write_results(out, suite, rows, reference, provenance(suite, command_of(argv), physics_dt), text)
    print(f"wrote {', '.join(str(p) for p in written)} ({len(rows)} episodes, {time.perf_counter() - t0:.0f} s)",
          file=sys.stderr)
    return 0


def command_of(argv) -> list[str]:
    return ["evaluate.py"] + list(argv if argv is not None else sys.argv[1:])
