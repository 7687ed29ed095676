"""Run controllers on a frozen suite (:mod:`agents.evaluation.suites`) and rank them.

Every controller runs every scenario of the suite, batched through the vector env (scenarios that share an env
configuration step together), at the env's control period with ``record_substeps`` so that every physics
substep is recorded (``physics_dt``, 0.002 s by default, resolves the cabin's vibration for the ISO W_k
figure), to the scenario's horizon with ``terminate_on_delivery=False``.

A controller is given as a *factory*: a callable ``factory(env) -> controller`` that receives the vector env
(its ``config`` is the documented spec: observed quantities, sensors, limits; never the true state) and returns
an object with Stable-Baselines3's ``predict(obs, state=None, episode_start=None, deterministic=True) ->
(actions, state)`` for a batch of observations.  :func:`load_factory` turns ``"package.module:name"`` into one.

:func:`evaluate_controller` is the Python entry point: one controller on one suite -> per-scenario rows;
:func:`leaderboard`, :func:`family_table` and :func:`paired_table` turn rows of several controllers into tables.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from gymnasium.utils import seeding

from crane_env.envs.resets import draw_episode
from crane_env.envs.vector_env import LadleCraneVectorEnv

from . import done as done_metrics
from .metrics import iso_weighted_rms, residual_rms
from .statistics import censored, clopper_pearson, mcnemar_exact, paired_bootstrap, restricted_mean
from .suites import Scenario, Suite, lower_bound

__all__ = ["HISTORY_KEYS", "ScenarioResult", "evaluate_controller", "family_table", "leaderboard", "load_factory", "metric_code_hash",
           "paired_table", "rows_as_dicts"]


@dataclass(frozen=True)
class ScenarioResult:
    """One controller on one scenario (SI units unless the name says otherwise)."""

    controller: str
    scenario: str
    family: str
    digest: str
    horizon: float
    lower_bound: float
    done_time: float          # nan: never done
    done: bool
    excess: float             # done time (censored at the horizon) - lower bound
    residual_swing_deg: float
    peak_swing_deg: float
    dynamic_deflection_mm: float
    wk_cabin_rms: float       # ISO 2631-1 W_k weighted rms cabin acceleration [m/s^2]
    effort_u2: float          # integral of u^2 dt [m^2/s^3]
    command_tv: float         # total variation of the command [m/s^2]
    tail_error: float         # mean payload error over the last 5 s [m]
    failure: str


def load_factory(spec: str) -> Callable:
    """``"package.module:name"`` -> the callable ``name`` of that module (a controller factory ``f(env)``)."""
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"a plug-in controller is given as 'package.module:factory', got {spec!r}")
    module = importlib.import_module(module_name)
    try:
        factory = getattr(module, attr)
    except AttributeError:
        raise ValueError(f"module {module_name!r} has no attribute {attr!r}") from None
    if not callable(factory):
        raise ValueError(f"{spec!r} is not callable (a factory f(env) -> controller)")
    return factory


def _groups(suite: Suite, batch: int):
    """Scenarios that share an env configuration, in chunks of at most ``batch``."""
    groups: dict[str, list[Scenario]] = {}
    for s in suite.scenarios:
        key = json.dumps([s.env_id, s.env_kwargs, s.horizon], sort_keys=True, default=str)
        groups.setdefault(key, []).append(s)
    for members in groups.values():
        for i in range(0, len(members), batch):
            yield members[i:i + batch]


def _scenario_metrics(name: str, scenario: Scenario, bound: float, tr: dict, commands: np.ndarray,
                      failure: str | None) -> ScenarioResult:
    t = tr["time"]
    target = tr["target"]
    payload_v = done_metrics.payload_speed(tr["trolley_velocity"], tr["swing_angle"], tr["swing_rate"],
                                           tr["pendulum_length"], tr["rope_rate"])
    mask = done_metrics.done_mask(target, tr["trolley_position"], tr["trolley_velocity"], tr["payload_position"],
                                  payload_v, tr["rope_length"] - tr["target_rope_length"], tr["rope_rate"])
    d_time = math.nan if failure else done_metrics.done_time(t, mask)
    excess = float(censored([d_time], [scenario.horizon])[0] - bound)
    return ScenarioResult(
        controller=name, scenario=scenario.name, family=scenario.family, digest=scenario.digest(),
        horizon=scenario.horizon, lower_bound=bound, done_time=d_time, done=bool(np.isfinite(d_time)),
        excess=excess,
        residual_swing_deg=float(np.degrees(residual_rms(t, tr["swing_angle"], 5.0))),
        peak_swing_deg=float(np.degrees(np.max(np.abs(tr["swing_angle"])))),
        dynamic_deflection_mm=float(1e3 * np.max(np.abs(tr["midspan_deflection"] - tr["quasi_static_deflection"]))),
        wk_cabin_rms=iso_weighted_rms(t, tr["cabin_acceleration"]),
        effort_u2=done_metrics.effort_u2(t, tr["trolley_acceleration"]),
        command_tv=done_metrics.command_total_variation(commands),
        tail_error=done_metrics.tail_mean_error(t, tr["payload_position"], target),
        failure=failure or "",
    )


#: What :func:`evaluate_controller` keeps of a scenario's history when asked (``histories=``), at the control steps.
HISTORY_KEYS = ("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle",
                "payload_position", "rope_length", "command")


def _run_chunk(name: str, factory: Callable, chunk: list[Scenario], physics_dt: float, timings: list | None = None,
               histories: dict | None = None, history_scenarios=()) -> list[ScenarioResult]:
    first = chunk[0]
    kwargs = first.env_arguments(physics_dt=physics_dt, record_substeps=True)
    venv = LadleCraneVectorEnv(len(chunk), **kwargs)
    config = venv.config
    controller = factory(venv)
    obs, info = venv.reset(seed=[s.seed for s in chunk], options=[dict(s.options) for s in chunk])
    episodes = [draw_episode(config, seeding.np_random(s.seed)[0], s.options) for s in chunk]
    bounds = [lower_bound(config, e) for e in episodes]
    keys = ("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle", "swing_rate",
            "payload_position", "midspan_deflection", "quasi_static_deflection", "cabin_acceleration",
            "rope_length", "pendulum_length", "rope_rate")
    rows = {k: [np.asarray(info[k], dtype=float)[:, None]] for k in keys}
    commands = []
    alive = np.ones(len(chunk), dtype=bool)
    failures: list[str | None] = [None] * len(chunk)
    ends = np.full(len(chunk), config.max_episode_steps)
    state = None
    starts = np.ones(len(chunk), dtype=bool)
    for k in range(config.max_episode_steps):
        t_decide = time.perf_counter()
        action, state = controller.predict(obs, state=state, episode_start=starts, deterministic=True)
        if timings is not None:
            timings.append((time.perf_counter() - t_decide) / len(chunk))
        starts = np.zeros(len(chunk), dtype=bool)
        action = np.asarray(action, dtype=np.float32).reshape(len(chunk), -1)
        commands.append(np.clip(action[:, 0], -1.0, 1.0) * config.max_acceleration)
        obs, _, terminated, truncated, info = venv.step(action)
        trace = venv.substep_trace()
        for key in keys:
            rows[key].append(trace[key])
        failed = info.get("_physics_failure")
        if failed is not None:
            for i in np.flatnonzero(failed & alive):
                failures[i] = str(info["physics_failure"][i])
                ends[i] = k
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    venv.close()
    target_rope = np.array([e.rope_target if e.rope_target is not None else e.params.rope_length
                            for e in episodes])
    out = []
    cmd = np.array(commands)
    for i, scenario in enumerate(chunk):
        steps = int(ends[i])
        tr = {key: np.concatenate([r[i] for r in rows[key][:steps + 1]]) for key in keys}
        tr["target"] = episodes[i].target
        tr["target_rope_length"] = target_rope[i]
        out.append(_scenario_metrics(name, scenario, bounds[i], tr, cmd[:steps, i], failures[i]))
        if histories is not None and scenario.name in history_scenarios:
            every = config.n_substeps
            kept = {key: tr[key][::every].copy() for key in HISTORY_KEYS if key in tr}
            kept["command"] = np.append(cmd[:steps, i], np.nan)[:kept["time"].size]
            kept["target"] = float(tr["target"])
            kept["lower_bound"] = bounds[i]
            kept["done_time"] = out[-1].done_time
            histories[(name, scenario.name)] = kept
    return out


def evaluate_controller(factory: Callable, suite: Suite, *, name: str = "controller", physics_dt: float = 0.002,
                        batch: int = 16, log: Callable | None = None, timings: list | None = None,
                        histories: dict | None = None, history_scenarios=()) -> list[ScenarioResult]:
    """Run the controller made by ``factory(env)`` on every scenario of ``suite``; one row per scenario.

    ``timings``: a list that receives, per control step, the wall time of the ``predict`` call divided by the
    number of envs it decided for [s] (wall clock: never part of the rows).  ``histories``: a dict that receives,
    for every scenario named in ``history_scenarios``, ``{(name, scenario name): {key: array}}`` with
    :data:`HISTORY_KEYS` at the control steps, the target, the lower bound and the done time."""
    results = []
    t0 = time.perf_counter()
    for chunk in _groups(suite, batch):
        results += _run_chunk(name, factory, chunk, physics_dt, timings, histories, history_scenarios)
        if log:
            log(f"{name}: {len(results)}/{len(suite.scenarios)} scenarios ({time.perf_counter() - t0:.0f} s)")
    return results


# ---- tables -------------------------------------------------------------------------------------------------------
def _by_controller(rows: list[ScenarioResult]) -> dict[str, list[ScenarioResult]]:
    out: dict[str, list[ScenarioResult]] = {}
    for r in rows:
        out.setdefault(r.controller, []).append(r)
    return out


def leaderboard(rows: list[ScenarioResult]) -> list[dict]:
    """Per controller, ranked by restricted mean done time (ties: residual swing): restricted mean done time,
    mean excess over the bound, delivered rate with its exact 95 % interval, and the means of the others."""
    table = []
    for name, rs in _by_controller(rows).items():
        done = np.array([r.done for r in rs])
        low, high = clopper_pearson(int(done.sum()), done.size)
        table.append({
            "controller": name,
            "restricted_mean_done_time": restricted_mean([r.done_time for r in rs], [r.horizon for r in rs]),
            "mean_excess": float(np.mean([r.excess for r in rs])),
            "mean_lower_bound": float(np.mean([r.lower_bound for r in rs])),
            "delivered": float(done.mean()), "delivered_low": low, "delivered_high": high,
            "residual_swing_deg": float(np.mean([r.residual_swing_deg for r in rs])),
            "peak_swing_deg": float(np.mean([r.peak_swing_deg for r in rs])),
            "wk_cabin_rms": float(np.mean([r.wk_cabin_rms for r in rs])),
            "dynamic_deflection_mm": float(np.mean([r.dynamic_deflection_mm for r in rs])),
            "effort_u2": float(np.mean([r.effort_u2 for r in rs])),
            "command_tv": float(np.mean([r.command_tv for r in rs])),
            "tail_error": float(np.mean([r.tail_error for r in rs])),
            "scenarios": len(rs),
        })
    table.sort(key=lambda row: (row["restricted_mean_done_time"], row["residual_swing_deg"]))
    for rank, row in enumerate(table, 1):
        row["rank"] = rank
    return table


def family_table(rows: list[ScenarioResult]) -> dict[str, dict[str, dict]]:
    """{family: {controller: {"mean_excess", "delivered", "residual_swing_deg"}}}."""
    out: dict[str, dict[str, dict]] = {}
    for r in rows:
        out.setdefault(r.family, {}).setdefault(r.controller, []).append(r)
    return {family: {name: {"mean_excess": float(np.mean([r.excess for r in rs])),
                            "delivered": float(np.mean([r.done for r in rs])),
                            "residual_swing_deg": float(np.mean([r.residual_swing_deg for r in rs]))}
                     for name, rs in by.items()}
            for family, by in out.items()}


def paired_table(rows: list[ScenarioResult], reference: str, *, seed: int = 0) -> dict[str, dict]:
    """Against ``reference``, per other controller: paired bootstrap of the excess difference (other -
    reference, censored done times) and the exact McNemar test of the delivered outcomes."""
    by = _by_controller(rows)
    ref = {r.scenario: r for r in by[reference]}
    out = {}
    for name, rs in by.items():
        if name == reference:
            continue
        pairs = [(r, ref[r.scenario]) for r in rs if r.scenario in ref]
        out[name] = {"excess": paired_bootstrap([a.excess for a, _ in pairs], [b.excess for _, b in pairs],
                                                seed=seed),
                     "delivered": mcnemar_exact([a.done for a, _ in pairs], [b.done for _, b in pairs])}
    return out


def metric_code_hash() -> str:
    """SHA-256 (16 hex digits) of the metric and statistics code: it goes into every results file."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in ("done.py", "statistics.py", "metrics.py", "benchmark.py", "suites.py"):
        h.update((here / name).read_bytes())
    return h.hexdigest()[:16]


def rows_as_dicts(rows: list[ScenarioResult]) -> list[dict]:
    return [asdict(r) for r in rows]
