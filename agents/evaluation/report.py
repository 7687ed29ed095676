"""The evaluation's report: Markdown tables, the CSV / JSON / Markdown files and the plots of ``evaluate.py``.

Files written by :func:`write_report` into the output folder: evaluation.csv (one row per episode),
evaluation.json (configuration, summaries with mean, std and 95 % CI, paired differences), evaluation.md (the
printed tables) and plots/*.png.  :func:`readme_block` is the excerpt the README quotes.
"""

from __future__ import annotations

import csv
import json
import math
import shlex
from pathlib import Path

import numpy as np

from crane_env.envs.spec import DELIVERY_TOLERANCE, RANDOMIZED_KWARGS

from .metrics import PAIRED_METRICS

__all__ = ["RANDOM_COLUMNS", "TABLE_COLUMNS", "command_line", "markdown_report", "nominal_table", "paired_table",
           "plot_nominal", "plot_residual_vs_rope", "random_table", "readme_block", "sweep_table", "write_report"]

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


def paired_table(paired: dict, reference: str) -> str:
    ms = PAIRED_METRICS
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




def command_line(command: list[str]) -> str:
    """The shell command of a run, ``python evaluate.py ARGS``, from its recorded argument list."""
    return " ".join(["python"] + [shlex.quote(a) for a in command])


def markdown_report(ev, config: dict, summary: dict, paired: dict) -> str:
    """The printed report (evaluation.md) of an :class:`~agents.evaluation.runner.Evaluation`."""
    n_episodes, seed, names = config["n_episodes"], config["seed"], ev.names
    md = ["# LadleCrane-v0 evaluation", "", f"Command: `{command_line(config['command'])}`", ""]
    md += [f"- {n}" for n in config["notes"]] + [""]
    md += ["## Nominal move (2.25 -> 26.25 m, Table 1, rope 5.7 m, payload at rest)", "",
           nominal_table(ev.nominal_rows), ""]
    if any(ev.sweep_rows.values()):
        md += ["## Rope-length sweep: residual swing [deg] on the nominal move (payload at rest, rope length "
               "varied; shapers *_5.7m are tuned for 5.7 m whatever the rope)", "",
               sweep_table(ev.sweep_rows, names), "",
               f"Settle time [s] (payload within {DELIVERY_TOLERANCE:g} m of the target from then on) on the same "
               "sweep:", "",
               sweep_table(ev.sweep_rows, names, "settle_time", "{:.2f}"), ""]
    if n_episodes:
        r = RANDOMIZED_KWARGS
        md += [f"## Randomised set ({n_episodes} episodes, seed {seed}; rope {r['rope_length_range']} m, "
               f"payload {r['payload_mass_range']} kg, target {r['target_range']} m, initial swing "
               f"{r['initial_swing_range']} rad)", "",
               "Cells: mean (std) ±95 % CI half-width; 'delivered': episodes whose trolley ends inside the "
               f"{DELIVERY_TOLERANCE:g} m band (transfer and settle times average over those that reach their "
               "band).", "",
               random_table(summary, names, n_episodes), ""]
    if paired:
        md += [f"## Paired differences on the randomised set ({config['reference']} - baseline; mean [95 % CI])",
               "", paired_table(paired, config["reference"]), ""]
    if ev.failures:
        md += ["## Physics failures", ""] + [f"- {a} {b} {c}: {d}" for a, b, c, d in ev.failures] + [""]
    md += [f"Wall time {ev.wall_time:.0f} s."]
    return "\n".join(md) + "\n"


def write_report(out: Path, ev, config: dict, summary: dict, paired: dict, text: str, *,
                 plots: bool = True) -> list[Path]:
    """Write evaluation.md (``text``), evaluation.csv, evaluation.json and (``plots``) plots/*.png into ``out``;
    returns the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "evaluation.md").write_text(text)
    with open(out / "evaluation.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(ev.rows[0].keys()))
        w.writeheader()
        for r in ev.rows:
            w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in r.items()})
    doc = {"config": config, "nominal": {r["controller"]: r for r in ev.nominal_rows}, "random_summary": summary,
           "rope_sweep": {n: [{"rope_length": r["rope_length"], "residual_swing": r["residual_swing"],
                               "settle_time": r["settle_time"], "peak_swing": r["peak_swing"]} for r in rows]
                          for n, rows in ev.sweep_rows.items()},
           "paired_differences": paired, "physics_failures": ev.failures}
    (out / "evaluation.json").write_text(json.dumps(_jsonable(doc), indent=1))
    written = [out / "evaluation.csv", out / "evaluation.json", out / "evaluation.md"]
    if plots:
        folder = out / "plots"
        folder.mkdir(exist_ok=True)
        plot_nominal(ev.nominal_histories, folder / "nominal_time_histories.png")
        written.append(folder / "nominal_time_histories.png")
        if config["n_episodes"] or any(ev.sweep_rows.values()):
            plot_residual_vs_rope(ev.sweep_rows, ev.per_episode, folder / "residual_swing_vs_rope_length.png")
            written.append(folder / "residual_swing_vs_rope_length.png")
    return written


def readme_block(ev, config: dict, summary: dict, report_dir: str) -> str:
    """The README's excerpt of a run (nominal move and randomised set) whose files are in ``report_dir``
    (relative to the README)."""
    block = [f"Printed by `{command_line(config['command'])}` (full report: [{report_dir}/evaluation.md]"
             f"({report_dir}/evaluation.md), plots in `{report_dir}/plots/`):", "", "Nominal move:", "",
             nominal_table(ev.nominal_rows), ""]
    if config["n_episodes"]:
        block += [f"Randomised set ({config['n_episodes']} episodes, seed {config['seed']}):", "",
                  random_table(summary, ev.names, config["n_episodes"])]
    return "\n".join(block)
