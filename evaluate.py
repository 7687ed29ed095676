"""Rank the shipped learned policies against the classical baselines on LadleCrane-v0.

    python evaluate.py                      # shipped policies + every baseline, 100 randomised episodes
    python evaluate.py --policies none      # baselines only
    python evaluate.py --policies runs/ppo_0 --controllers lqr,zvd --n-episodes 20
    python evaluate.py --quick --out /tmp/eval   # a few short, coarse episodes (smoke test)

Every controller runs the same scenarios with paired seeds: the paper's nominal move (2.25 m -> 26.25 m, Table 1
parameters, 5.7 m rope, payload at rest) and ``--n-episodes`` randomised ones (rope length, payload mass,
target and initial swing drawn uniformly from ``crane_env.RANDOMIZED_KWARGS`` with ``numpy.random.default_rng
(--seed)``; the start stays 2.25 m).  Episodes run to a fixed horizon (``--horizon``, default the env's 90 s)
with ``terminate_on_delivery=False``, so the swing left after stopping is measured.

The cabin metrics need the physics at a fine step: the env is stepped with its control period equal to
``--physics-dt`` (default 0.002 s) and each controller's action is held for the control period it was built for
(0.1 s), which reproduces exactly an env with control_dt = 0.1 s and physics_dt = --physics-dt while recording
every physics step.  Metrics: :mod:`agents.evaluation.metrics`; documented in docs/evaluation.md.

Prints markdown tables and writes, into ``--out`` (default results/): evaluation.csv (one row per episode),
evaluation.json (configuration, summaries with mean, std and 95 % CI, paired differences), evaluation.md (the
printed tables) and plots/*.png.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import os
import shlex
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
DEFAULT_OUT = ROOT / "results"
NOMINAL = {"rope_length": 5.7, "payload_mass": 20000.0, "target": 26.25, "start": 2.25, "initial_swing_angle": 0.0}
CONTROL_DT = 0.1
# Keys of a policy's env_kwargs that do not change the physics or the controller's view of it; the evaluation
# sets or overrides them itself.
_IGNORED_ENV_KEYS = {"rope_length_range", "payload_mass_range", "target_range", "initial_swing_range",
                     "render_mode", "terminate_on_delivery", "episode_time_limit", "physics_dt"}
_REWARD_KEYS = {"progress_weight", "time_weight", "swing_weight", "deflection_weight", "cabin_weight",
                "final_error_weight", "delivery_bonus", "failure_penalty"}

#: Columns of the printed tables: (metric, header, scale, format).
TABLE_COLUMNS = (
    ("transfer_time", "transfer [s]", 1.0, "{:.2f}"),
    ("settle_time", "settle [s]", 1.0, "{:.2f}"),
    ("final_position_error", "final err [mm]", 1e3, "{:.1f}"),
    ("peak_swing", "peak swing [deg]", 1.0, "{:.2f}"),
    ("residual_swing", "residual swing [deg]", 1.0, "{:.4f}"),
    ("peak_midspan_deflection", "peak defl [mm]", 1.0, "{:.2f}"),
    ("dynamic_midspan_deflection", "dyn defl [mm]", 1.0, "{:.4f}"),
    ("peak_cabin_acceleration", "peak cabin [mm/s^2]", 1e3, "{:.2f}"),
    ("rms_cabin_acceleration", "RMS cabin [mm/s^2]", 1e3, "{:.3f}"),
    ("iso_wk_rms_cabin_acceleration", "a_w W_k [mm/s^2]", 1e3, "{:.3f}"),
    ("control_effort", "effort int abs(a) dt [m/s]", 1.0, "{:.2f}"),
)
RANDOM_COLUMNS = ("transfer_time", "settle_time", "peak_swing", "residual_swing", "dynamic_midspan_deflection",
                  "iso_wk_rms_cabin_acceleration", "control_effort")


# ---------------------------------------------------------------------------------------------------------------
def random_scenarios(n: int, seed: int) -> list[dict]:
    """``n`` scenarios drawn uniformly from RANDOMIZED_KWARGS (order: rope, mass, target, swing, as the env)."""
    from crane_env import RANDOMIZED_KWARGS as R

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append({
            "rope_length": float(rng.uniform(*R["rope_length_range"])),
            "payload_mass": float(rng.uniform(*R["payload_mass_range"])),
            "target": float(rng.uniform(*R["target_range"])),
            "start": NOMINAL["start"],
            "initial_swing_angle": float(rng.uniform(*R["initial_swing_range"])),
        })
    return out


def rope_sweep_scenarios(n: int) -> list[dict]:
    """The nominal move with ``n`` rope lengths evenly over RANDOMIZED_KWARGS' range (payload at rest)."""
    from crane_env import RANDOMIZED_KWARGS as R

    lo, hi = R["rope_length_range"]
    return [dict(NOMINAL, rope_length=float(lp)) for lp in np.linspace(lo, hi, n)] if n else []


def eval_env_kwargs(policy) -> tuple[dict, float, list[str]]:
    """(env kwargs that matter for the physics, control period, notes) for a learned policy: its
    ``dynamics_kwargs`` (agents.learning.policy) or ``env_kwargs``, less what the evaluation sets itself (randomisation,
    reward weights, horizon, termination; physics_dt is --physics-dt for every controller)."""
    kw = getattr(policy, "dynamics_kwargs", None)
    if kw is None:
        kw = getattr(policy, "env_kwargs", None)
    kw = dict(kw or {})
    notes = []
    control_dt = float(kw.pop("control_dt", CONTROL_DT))
    trained_dt = kw.get("physics_dt")
    for key in list(kw):
        if key in _IGNORED_ENV_KEYS or key in _REWARD_KEYS:
            kw.pop(key)
    if "params" in kw and isinstance(kw["params"], dict):
        from crane_env import CraneParams

        kw["params"] = CraneParams(**kw["params"])
    if kw or control_dt != CONTROL_DT:
        shown = dict(kw, control_dt=control_dt)
        notes.append(f"runs in its own training env settings {shown} (baselines use the env defaults)")
    if trained_dt is not None:
        notes.append(f"trained with physics_dt = {trained_dt:g} s, evaluated with --physics-dt like every "
                     "controller")
    return kw, control_dt, notes


_RECORD_KEYS = ("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle", "swing_rate",
                "payload_position", "midspan_deflection", "quasi_static_deflection", "cabin_acceleration")


def _hold_steps(control_dt: float, physics_dt: float) -> int:
    hold = int(round(control_dt / physics_dt))
    if hold < 1 or abs(hold * physics_dt - control_dt) > 1e-9 * control_dt:
        raise ValueError(f"--physics-dt = {physics_dt!r} s must divide the control period {control_dt!r} s")
    return hold


def _fine_env_kwargs(env_kwargs, physics_dt, horizon) -> dict:
    kw = dict(env_kwargs or {})
    kw.update(control_dt=physics_dt, physics_dt=physics_dt, episode_time_limit=horizon,
              terminate_on_delivery=False)
    return kw


def _history(rec: np.ndarray, target: float, rope_length: float, gravity: float):
    from agents.evaluation.metrics import EpisodeHistory

    cols = {k: np.ascontiguousarray(v, dtype=float) for k, v in zip(_RECORD_KEYS, rec)}  # copies of views
    t = cols.pop("time")
    return EpisodeHistory(t=t, target=target, rope_length=rope_length, gravity=gravity, **cols)


def run_episode(controller, scenario: dict, *, env_kwargs: dict | None = None, control_dt: float = CONTROL_DT,
                physics_dt: float = 0.002, horizon: float = 90.0):
    """Run ``controller`` on one scenario to the fixed ``horizon`` in a ``LadleCraneEnv``; returns
    (EpisodeHistory, physics_failure name or None).

    The env steps one physics step at a time (control_dt = physics_dt) and the action is held for
    ``control_dt``, so every physics step is recorded.  After a physics failure the history stops at the last
    good state."""
    from crane_env import LadleCraneEnv

    hold = _hold_steps(control_dt, physics_dt)
    env = LadleCraneEnv(**_fine_env_kwargs(env_kwargs, physics_dt, horizon))
    obs, info = env.reset(options=scenario)
    rows = [[info[k] for k in _RECORD_KEYS]]
    state = None
    action = None
    failure = None
    for k in range(env.max_episode_steps):
        if k % hold == 0:
            action, state = controller.predict(obs, state=state, episode_start=np.array([k == 0]),
                                               deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if "physics_failure" in info:
            failure = info["physics_failure"]
            break
        rows.append([info[key] for key in _RECORD_KEYS])
        if terminated or truncated:
            break
    env.close()
    hist = _history(np.array(rows, dtype=float).T, float(info["target"]), float(info["rope_length"]),
                    env.episode_params.gravity)
    return hist, failure


def run_episodes(controller, scenarios: list[dict], *, env_kwargs: dict | None = None,
                 control_dt: float = CONTROL_DT, physics_dt: float = 0.002, horizon: float = 90.0,
                 batch: int = 16):
    """:func:`run_episode` for many scenarios, ``batch`` at a time in one ``LadleCraneVectorEnv`` (the same
    kernel, bit for bit; the controller sees a batch of observations).  Yields (history, failure) in the order
    of ``scenarios``."""
    try:
        from crane_env.envs.vector_env import LadleCraneVectorEnv
    except ImportError:  # pragma: no cover - the vector env is part of the package
        LadleCraneVectorEnv = None
    hold = _hold_steps(control_dt, physics_dt)
    kw = _fine_env_kwargs(env_kwargs, physics_dt, horizon)
    step = 1 if LadleCraneVectorEnv is None else max(1, int(batch))
    for lo in range(0, len(scenarios), step):
        chunk = scenarios[lo:lo + step]
        b = len(chunk)
        if b == 1:
            yield run_episode(controller, chunk[0], env_kwargs=env_kwargs, control_dt=control_dt,
                              physics_dt=physics_dt, horizon=horizon)
            continue
        # Serial kernel: the evaluation keeps to one core (the parallel one gives identical numbers).
        venv = LadleCraneVectorEnv(b, parallel_threshold=10**9, **kw)
        obs, info = venv.reset(options=list(chunk))
        n_steps = venv.prototype.max_episode_steps
        rec = np.empty((len(_RECORD_KEYS), n_steps + 1, b))
        for j, key in enumerate(_RECORD_KEYS):
            rec[j, 0] = info[key]
        end = np.full(b, n_steps + 1)
        failure = [None] * b
        alive = np.ones(b, dtype=bool)
        state = None
        action = None
        starts = np.ones(b, dtype=bool)
        for k in range(n_steps):
            if k % hold == 0:
                action, state = controller.predict(obs, state=state, episode_start=starts, deterministic=True)
                starts = np.zeros(b, dtype=bool)
            obs, _, terminated, truncated, info = venv.step(action)
            for j, key in enumerate(_RECORD_KEYS):
                rec[j, k + 1] = info[key]
            done = (terminated | truncated) & alive
            if done.any():
                fails = info.get("physics_failure")
                for i in np.flatnonzero(done):
                    if fails is not None and fails[i] is not None:
                        failure[i] = str(fails[i])
                        end[i] = k + 1  # the failed step's row repeats the last good state: drop it
                    else:
                        end[i] = k + 2
                alive &= ~done
                if not alive.any():
                    break
        gravity = venv.prototype.params.gravity
        targets = venv.episode_targets
        ropes = [p.rope_length for p in venv.episode_params]
        venv.close()
        for i in range(b):
            yield _history(rec[:, :end[i], i], float(targets[i]), ropes[i], gravity), failure[i]
        del rec


# ---------------------------------------------------------------------------------------------------------------
def physics_dt_check(physics_dt: float, horizon: float) -> dict:
    """How far the cabin and deflection metrics at ``physics_dt`` are from those at physics_dt / 4: the paper's
    1.2 m/s trapezoid on the nominal move through ``simulate`` (the same model and integrator as the env).
    Returns {metric: relative difference}."""
    from crane_env import CraneParams, TrapezoidalProfile, simulate
    from agents.evaluation.metrics import episode_metrics, history_from_simulation

    profile = TrapezoidalProfile(NOMINAL["start"], NOMINAL["target"], 1.2, 5.0)
    ms = [episode_metrics(history_from_simulation(simulate(CraneParams(), profile, t_end=horizon, dt=dt),
                                                  NOMINAL["target"])) for dt in (physics_dt, physics_dt / 4.0)]
    keys = ("peak_cabin_acceleration", "rms_cabin_acceleration", "iso_wk_rms_cabin_acceleration",
            "dynamic_midspan_deflection", "peak_swing", "residual_swing")
    return {k: ms[0][k] / ms[1][k] - 1.0 for k in keys}


def summarise(values) -> dict:
    """n (finite values), n_missing, mean, std (ddof 1), 95 % CI (Student t) of the finite values."""
    from scipy import stats

    v = np.asarray([x for x in values], dtype=float)
    fin = v[np.isfinite(v)]
    n = int(fin.size)
    out = {"n": n, "n_missing": int(v.size - n), "mean": math.nan, "std": math.nan, "ci95_low": math.nan,
           "ci95_high": math.nan}
    if n:
        mean = float(fin.mean())
        out["mean"] = mean
        out["ci95_low"] = out["ci95_high"] = mean
        if n > 1:
            std = float(fin.std(ddof=1))
            half = float(stats.t.ppf(0.975, n - 1) * std / math.sqrt(n))
            out.update(std=std, ci95_low=mean - half, ci95_high=mean + half)
    return out


def _fmt(value: float, scale: float, fmt: str) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return fmt.format(value * scale)


def nominal_table(rows: list[dict]) -> str:
    head = "| controller | " + " | ".join(c[1] for c in TABLE_COLUMNS) + " |"
    sep = "|" + "---|" * (len(TABLE_COLUMNS) + 1)
    lines = [head, sep]
    for r in rows:
        cells = [_fmt(r[m], s, f) for m, _, s, f in TABLE_COLUMNS]
        lines.append(f"| {r['controller']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def random_table(summary: dict, names: list[str], n_episodes: int) -> str:
    cols = [c for c in TABLE_COLUMNS if c[0] in RANDOM_COLUMNS]
    head = "| controller | delivered | " + " | ".join(c[1] for c in cols) + " |"
    sep = "|" + "---|" * (len(cols) + 2)
    lines = [head, sep]
    for name in names:
        s = summary[name]
        cells = [f"{s['transfer_time']['n']}/{n_episodes}"]
        for m, _, scale, fmt in cols:
            st = s[m]
            if not st["n"]:
                cells.append("-")
                continue
            half = 0.5 * (st["ci95_high"] - st["ci95_low"])
            cell = f"{_fmt(st['mean'], scale, fmt)} ({_fmt(st['std'], scale, fmt)}) ±{_fmt(half, scale, fmt)}"
            if st["n_missing"]:
                cell += f" [n={st['n']}]"
            cells.append(cell)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def sweep_table(sweep_rows: dict, names: list[str], metric: str = "residual_swing", fmt: str = "{:.4f}") -> str:
    ropes = [r["rope_length"] for r in sweep_rows[names[0]]]
    head = "| controller | " + " | ".join(f"l = {lp:.1f} m" for lp in ropes) + " |"
    lines = [head, "|" + "---|" * (len(ropes) + 1)]
    for name in names:
        lines.append(f"| {name} | " + " | ".join(_fmt(r[metric], 1.0, fmt) for r in sweep_rows[name]) + " |")
    return "\n".join(lines)


def paired_differences(per_episode: dict, reference: str, names: list[str], metrics=("residual_swing",
                       "settle_time", "transfer_time")) -> dict:
    """Mean paired difference (reference - other) per metric over the episodes both finished, with 95 % CI."""
    out = {}
    ref = per_episode[reference]
    for name in names:
        if name == reference:
            continue
        other = per_episode[name]
        out[name] = {}
        for m in metrics:
            d = [a[m] - b[m] for a, b in zip(ref, other)]
            out[name][m] = summarise(d)
    return out


def paired_table(paired: dict, reference: str) -> str:
    ms = ("residual_swing", "settle_time", "transfer_time")
    units = {"residual_swing": "deg", "settle_time": "s", "transfer_time": "s"}
    head = "| baseline | " + " | ".join(f"{reference} - baseline: {m} [{units[m]}]" for m in ms) + " |"
    lines = [head, "|" + "---|" * (len(ms) + 1)]
    for name, d in paired.items():
        cells = []
        for m in ms:
            s = d[m]
            if not s["n"]:
                cells.append("-")
            else:
                cells.append(f"{s['mean']:+.4f} [{s['ci95_low']:+.4f}, {s['ci95_high']:+.4f}] (n={s['n']})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------------------
def plot_nominal(histories: dict, path: Path) -> None:
    """Time histories on the nominal move (in the manner of the paper's Figures 5 and 6): trolley speed, swing
    angle, midspan deflection, cabin acceleration; the paper's trapezoids left, the other controllers right (the
    *_5.7m shapers are left out: on the nominal move they are the shapers told the true rope length)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paper = [n for n in histories if n.startswith("trapezoid_")]
    others = [n for n in histories if n not in paper
              and not (n.endswith("_5.7m") and n[: -len("_5.7m")] in histories)]
    groups = [(t, g) for t, g in (("paper's trapezoidal profiles", paper), ("shapers, LQR, learned", others)) if g]
    panels = (("trolley_velocity", "trolley speed [m/s]", 1.0), ("swing_angle", "swing angle [deg]",
              180.0 / math.pi), ("midspan_deflection", "midspan deflection [mm]", 1e3),
              ("cabin_acceleration", "cabin acceleration [mm/s$^2$]", 1e3))
    fig, axes = plt.subplots(4, len(groups), figsize=(7 * len(groups), 11), sharex=True, squeeze=False)
    cmap = plt.get_cmap("tab10")
    for col, (title, group) in enumerate(groups):
        for i, name in enumerate(group):
            h = histories[name]
            for row, (key, _, scale) in enumerate(panels):
                axes[row, col].plot(h.t, scale * getattr(h, key), lw=0.8, color=cmap(i % 10), label=name)
        axes[0, col].set_title(f"Nominal move 2.25 -> 26.25 m: {title}")
        axes[0, col].legend(fontsize=8, loc="upper right")
        axes[-1, col].set_xlabel("time [s]")
        for row, (_, label, _) in enumerate(panels):
            axes[row, col].set_ylabel(label)
            axes[row, col].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_residual_vs_rope(sweep_rows: dict, per_episode: dict, path: Path) -> None:
    """Residual swing against rope length: the nominal-move sweep (left) and the randomised set (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(14, 6), sharey=True)
    cmap = plt.get_cmap("tab20")
    floor = 1e-6
    edges = np.linspace(3.0, 12.0, 10)
    for i, name in enumerate(per_episode):
        color = cmap(i % 20)
        rows = sweep_rows.get(name) or []
        if rows:
            lp = [r["rope_length"] for r in rows]
            res = np.maximum([r["residual_swing"] for r in rows], floor)
            axes[0].plot(lp, res, "-o", ms=3, color=color, label=name)
        rows = per_episode[name]
        if rows:
            lp = np.array([r["rope_length"] for r in rows])
            res = np.maximum(np.array([r["residual_swing"] for r in rows]), floor)
            axes[1].scatter(lp, res, s=8, alpha=0.35, color=color)
            idx = np.clip(np.digitize(lp, edges) - 1, 0, len(edges) - 2)
            centers = [0.5 * (edges[b] + edges[b + 1]) for b in range(len(edges) - 1) if np.any(idx == b)]
            means = [res[idx == b].mean() for b in range(len(edges) - 1) if np.any(idx == b)]
            axes[1].plot(centers, means, "-", color=color, label=name)
    axes[0].set_title("Nominal move, payload at rest, rope length swept")
    axes[1].set_title("Randomised set (dots: episodes; lines: mean per 1 m bin)")
    for ax in axes:
        ax.axvline(5.7, color="k", lw=0.6, ls=":")
        ax.set_yscale("log")
        ax.set_xlabel("rope length [m]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel(f"residual swing: RMS over the last 5 s [deg] (floored at {floor:g})")
    axes[0].legend(ncol=2, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------------------------
def _split(text: str) -> list[str]:
    return [p for p in (s.strip() for s in text.replace(",", " ").split()) if p]


def load_learned(spec: str):
    """[(name, predictor, notes)] for the --policies spec; 'shipped' tolerates missing policies (noted and
    skipped), explicitly named ones must load."""
    items = _split(spec)
    if not items or items == ["none"]:
        return []
    shipped = items == ["shipped"]
    try:
        learned = importlib.import_module("agents.learning.policy")  # (sys.modules first: tests can substitute it)
    except ModuleNotFoundError as exc:
        if shipped and exc.name in ("agents.learning.policy", "torch", "stable_baselines3"):
            print(f"note: learned policies skipped: cannot import agents.learning.policy ({exc})")
            return []
        raise
    if shipped:
        items = list(getattr(learned, "SHIPPED", ("ppo", "sac")))
    out = []
    for spec_i in items:
        try:
            policy = learned.load_policy(spec_i)
        except Exception as exc:  # noqa: BLE001 - report any loading failure with the policy's name
            if shipped:
                print(f"note: shipped policy {spec_i!r} skipped: {type(exc).__name__}: {exc}")
                continue
            raise SystemExit(f"evaluate.py: cannot load policy {spec_i!r}: {type(exc).__name__}: {exc}") from exc
        if shipped or spec_i.lower() in getattr(learned, "SHIPPED", ()):
            name = spec_i.lower()
        else:
            path = Path(spec_i)
            name = path.stem if path.suffix == ".zip" else path.name
        out.append((name, policy))
    if out and "torch" in sys.modules:  # small MLPs: one thread is fastest and leaves the other core alone
        sys.modules["torch"].set_num_threads(1)
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policies", default="shipped",
                   help="learned policies: 'shipped' (default: those agents.learning.policy ships), 'none', or a "
                        "comma-separated list of ppo, sac, run folders or model files")
    p.add_argument("--controllers", default="all",
                   help="baselines, comma-separated: 'all' (default), 'none', or names among "
                        "trapezoid_0.4, trapezoid_0.8, trapezoid_1.2, zv, zvd, ei, zv_5.7m, zvd_5.7m, ei_5.7m, lqr")
    p.add_argument("--n-episodes", type=int, default=None, help="randomised episodes (default 100; --quick: 3)")
    p.add_argument("--seed", type=int, default=0, help="seed of the randomised scenarios (default 0)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default results/)")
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
    return p


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    n_episodes = args.n_episodes if args.n_episodes is not None else (3 if args.quick else 100)
    physics_dt = args.physics_dt if args.physics_dt is not None else (0.02 if args.quick else 0.002)
    horizon = args.horizon if args.horizon is not None else (40.0 if args.quick else 90.0)
    if args.sweep_points is None:
        args.sweep_points = 3 if args.quick else 10
    if args.sweep_points < 0:
        print(f"evaluate.py: --sweep-points = {args.sweep_points} must be >= 0", file=sys.stderr)
        return 2
    if n_episodes < 0:
        print(f"evaluate.py: --n-episodes = {n_episodes} must be >= 0", file=sys.stderr)
        return 2
    if not (physics_dt > 0 and math.isfinite(physics_dt)):
        print(f"evaluate.py: --physics-dt = {physics_dt} must be a finite number > 0 s", file=sys.stderr)
        return 2
    if not (horizon > 5.0 and math.isfinite(horizon)):
        print(f"evaluate.py: --horizon = {horizon} must be > 5 s (the residual-swing window)", file=sys.stderr)
        return 2

    from agents.control.controllers import BASELINE_NAMES, baseline_controllers
    from crane_env import RANDOMIZED_KWARGS
    from agents.evaluation.metrics import METRIC_UNITS, episode_metrics

    ctrl_spec = _split(args.controllers)
    if ctrl_spec == ["all"]:
        ctrl_names = list(BASELINE_NAMES)
    elif ctrl_spec == ["none"]:
        ctrl_names = []
    else:
        ctrl_names = ctrl_spec
    try:
        baselines = baseline_controllers(ctrl_names)
    except ValueError as exc:
        print(f"evaluate.py: --controllers: {exc}", file=sys.stderr)
        return 2
    learned = load_learned(args.policies)

    # (name, predictor, env_kwargs, control_dt, notes)
    entries = []
    for name, policy in learned:
        kw, cdt, notes = eval_env_kwargs(policy)
        entries.append((name, policy, kw, cdt, notes))
    for name, ctrl in baselines.items():
        entries.append((name, ctrl, {}, CONTROL_DT, []))
    if not entries:
        print("evaluate.py: nothing to evaluate (no controllers, no policies)", file=sys.stderr)
        return 2
    names = [e[0] for e in entries]
    if len(set(names)) != len(names):
        print(f"evaluate.py: duplicate controller names {names}", file=sys.stderr)
        return 2
    reference = args.reference or (learned[0][0] if learned else ("lqr" if "lqr" in names else names[0]))
    if reference not in names:
        print(f"evaluate.py: --reference {reference!r} is not among the evaluated controllers {names}",
              file=sys.stderr)
        return 2
    for cdt in {e[3] for e in entries}:
        ratio = cdt / physics_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            print(f"evaluate.py: --physics-dt = {physics_dt} s must divide the control period {cdt} s",
                  file=sys.stderr)
            return 2

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = random_scenarios(n_episodes, args.seed)
    sweep = rope_sweep_scenarios(args.sweep_points)
    notes = [f"physics_dt = {physics_dt:g} s (cabin metrics resolve up to {0.5 / physics_dt:g} Hz; the env's "
             f"default 0.02 s would not resolve the cabin's vibration above about 10 Hz); control period "
             f"{CONTROL_DT:g} s; horizon {horizon:g} s; terminate_on_delivery=False"]
    if physics_dt > 0.005:
        notes.append(f"coarse physics_dt {physics_dt:g} s: the cabin acceleration and W_k figures are not "
                     "converged")
    dt_check = physics_dt_check(physics_dt, horizon)
    notes.append("physics_dt check (1.2 m/s trapezoid, nominal move, physics_dt vs physics_dt / 4): " + ", ".join(
        f"{k} {100 * v:+.2f} %" for k, v in dt_check.items()))
    for name, _, _, _, ns in entries:
        notes += [f"{name}: {n}" for n in ns]
    for n in notes:
        print(f"note: {n}")

    t_start = time.perf_counter()
    nominal_hist = {}
    nominal_rows = []
    per_episode = {}
    sweep_rows = {}
    csv_rows = []
    failures = []
    for name, ctrl, kw, cdt, _ in entries:
        t0 = time.perf_counter()
        runs = [("nominal", -1, dict(NOMINAL))] + [("rope_sweep", i, s) for i, s in enumerate(sweep)] + \
            [("random", i, s) for i, s in enumerate(scenarios)]
        per_episode[name] = []
        sweep_rows[name] = []
        results = run_episodes(ctrl, [sc for _, _, sc in runs], env_kwargs=kw, control_dt=cdt,
                               physics_dt=physics_dt, horizon=horizon, batch=args.batch)
        for (kind, idx, sc), (hist, failure) in zip(runs, results):
            m = episode_metrics(hist)
            row = {"controller": name, "scenario": kind, "episode": idx, "seed": args.seed, **sc,
                   "physics_failure": failure or "", **m}
            csv_rows.append(row)
            if failure:
                failures.append((name, kind, idx, failure))
            if kind == "nominal":
                nominal_hist[name] = hist
                nominal_rows.append(row)
            elif kind == "rope_sweep":
                sweep_rows[name].append(row)
            else:
                per_episode[name].append(row)
        print(f"[{name}] {len(runs)} episodes in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t_start

    metric_names = list(METRIC_UNITS)
    summary = {name: {m: summarise([r[m] for r in per_episode[name]]) for m in metric_names} for name in names}
    paired = {}
    if n_episodes > 1 and len(names) > 1:
        paired = paired_differences(per_episode, reference, names)

    # ---- report ----------------------------------------------------------------------------------------------
    cmd_args = argv if argv is not None else sys.argv[1:]
    command = " ".join(["python evaluate.py"] + [shlex.quote(a) for a in cmd_args])
    md = ["# LadleCrane-v0 evaluation", "", f"Command: `{command}`", ""]
    md += [f"- {n}" for n in notes] + [""]
    md += ["## Nominal move (2.25 -> 26.25 m, Table 1, rope 5.7 m, payload at rest)", "",
           nominal_table(nominal_rows), ""]
    if sweep:
        md += ["## Rope-length sweep: residual swing [deg] on the nominal move (payload at rest, rope length "
               "varied; shapers *_5.7m are tuned for 5.7 m whatever the rope)", "",
               sweep_table(sweep_rows, names), "",
               "Settle time [s] (payload within 0.02 m of the target from then on) on the same sweep:", "",
               sweep_table(sweep_rows, names, "settle_time", "{:.2f}"), ""]
    if n_episodes:
        r = RANDOMIZED_KWARGS
        md += [f"## Randomised set ({n_episodes} episodes, seed {args.seed}; rope {r['rope_length_range']} m, "
               f"payload {r['payload_mass_range']} kg, target {r['target_range']} m, initial swing "
               f"{r['initial_swing_range']} rad)", "",
               "Cells: mean (std) ±95 % CI half-width; 'delivered': episodes whose trolley ends inside the "
               "0.02 m band (transfer and settle times average over those that reach their band).", "",
               random_table(summary, names, n_episodes), ""]
    if paired:
        md += [f"## Paired differences on the randomised set ({reference} - baseline; mean [95 % CI])", "",
               paired_table(paired, reference), ""]
    if failures:
        md += ["## Physics failures", ""] + [f"- {a} {b} {c}: {d}" for a, b, c, d in failures] + [""]
    md += [f"Wall time {wall:.0f} s."]
    text = "\n".join(md) + "\n"
    print(text)

    (out / "evaluation.md").write_text(text)
    fields = list(csv_rows[0].keys())
    with open(out / "evaluation.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in csv_rows:
            w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in r.items()})
    config = {"command": ["evaluate.py"] + list(argv if argv is not None else sys.argv[1:]),
              "n_episodes": n_episodes, "seed": args.seed, "physics_dt": physics_dt, "control_dt": CONTROL_DT,
              "horizon": horizon, "nominal": NOMINAL, "randomized": {k: list(v) for k, v in RANDOMIZED_KWARGS.items()},
              "controllers": names, "reference": reference, "notes": notes,
              "physics_dt_check": dt_check, "metric_units": METRIC_UNITS,
              "wall_time_s": wall}
    doc = {"config": config, "nominal": {r["controller"]: r for r in nominal_rows}, "random_summary": summary,
           "rope_sweep": {n: [{"rope_length": r["rope_length"], "residual_swing": r["residual_swing"],
                               "settle_time": r["settle_time"], "peak_swing": r["peak_swing"]} for r in rows]
                          for n, rows in sweep_rows.items()},
           "paired_differences": paired, "physics_failures": failures}
    (out / "evaluation.json").write_text(json.dumps(_jsonable(doc), indent=1))
    if not args.no_plots:
        plots = out / "plots"
        plots.mkdir(exist_ok=True)
        plot_nominal(nominal_hist, plots / "nominal_time_histories.png")
        if n_episodes or sweep:
            plot_residual_vs_rope(sweep_rows, per_episode, plots / "residual_swing_vs_rope_length.png")
    print(f"wrote {out / 'evaluation.csv'}, {out / 'evaluation.json'}, {out / 'evaluation.md'}"
          + ("" if args.no_plots else f", {out / 'plots'}/*.png"), file=sys.stderr)
    if out.resolve() == (ROOT / "results").resolve():
        # The README quotes exactly what this run printed (nominal move and randomised set).
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from readme_block import update_readme_block

        block = ["Printed by `" + command + "` (full report: [results/evaluation.md](results/evaluation.md), "
                 "plots in `results/plots/`):", "", "Nominal move:", "", nominal_table(nominal_rows), ""]
        if n_episodes:
            block += [f"Randomised set ({n_episodes} episodes, seed {args.seed}):", "",
                      random_table(summary, names, n_episodes)]
        if update_readme_block("evaluation", "\n".join(block)):
            print("updated README.md block evaluation", file=sys.stderr)
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    sys.exit(main())
