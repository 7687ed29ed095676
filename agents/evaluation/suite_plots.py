"""The plots of ``evaluate.py --suite NAME``: done time per family per controller, and one scenario's time histories
per family.  Both are drawn from what :func:`agents.evaluation.benchmark.evaluate_controller` returns (its rows and
the ``histories=`` it kept), so they show exactly the numbers of the tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .statistics import restricted_mean

__all__ = ["history_scenarios", "plot_done_times", "plot_histories"]


def history_scenarios(suite) -> list[str]:
    """The scenario whose histories are plotted for each family: the family's first."""
    firsts: dict[str, str] = {}
    for s in suite.scenarios:
        firsts.setdefault(s.family, s.name)
    return list(firsts.values())


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_done_times(rows, suite, path: Path) -> None:
    """One row per family: each controller's restricted mean done time [s] (never done = the horizon) as a
    marker (hollow when an episode of the family was never done), the family's mean lower bound as a black bar.
    Controllers never done in any scenario are listed in the title, not drawn."""
    plt = _pyplot()
    names = list(dict.fromkeys(r.controller for r in rows))
    never = [n for n in names if not any(r.done for r in rows if r.controller == n)]
    drawn = [n for n in names if n not in never]
    families = list(suite.families)
    fig, ax = plt.subplots(figsize=(12, 0.45 * len(families) + 2.0))
    cmap = plt.get_cmap("tab10")
    markers = "osD^v<>phX*"
    spread = 0.6 / max(len(drawn), 1)
    for j, name in enumerate(drawn):
        for i, family in enumerate(families):
            rs = [r for r in rows if r.controller == name and r.family == family]
            if not rs:
                continue
            value = restricted_mean([r.done_time for r in rs], [r.horizon for r in rs])
            failed = not all(r.done for r in rs)
            y = i - 0.3 + (j + 0.5) * spread
            ax.plot(value, y, markers[j % len(markers)], ms=6, color=cmap(j % 10),
                    mfc="none" if failed else cmap(j % 10), label=name if i == 0 else None)
    for i, family in enumerate(families):
        rs = [r for r in rows if r.family == family]
        if rs:
            bound = float(np.mean([r.lower_bound for r in rs if r.controller == rs[0].controller]))
            ax.plot([bound, bound], [i - 0.4, i + 0.4], color="black", lw=2)
    ax.set_yticks(range(len(families)), families)
    ax.set_ylim(len(families) - 0.5, -0.5)
    ax.set_xlabel("restricted mean done time [s] (never done = horizon; hollow: some episode never done; "
                  "black bar: mean lower bound)")
    title = f"Done time per family: suite {suite.label()}"
    if never:
        title += f"\nnever done anywhere (not drawn): {', '.join(never)}"
    ax.set_title(title, fontsize=8)
    if drawn:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_histories(histories: dict, suite, path: Path) -> None:
    """One scenario per family (rows): the payload's distance from the target [m] and the swing angle [deg]
    against time, every controller; dashed: the lower bound, dots: each controller's done time."""
    plt = _pyplot()
    scenarios = history_scenarios(suite)
    names = list(dict.fromkeys(name for name, _ in histories))
    fig, axes = plt.subplots(len(scenarios), 2, figsize=(14, 2.2 * len(scenarios) + 1), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for i, scenario in enumerate(scenarios):
        for j, name in enumerate(names):
            h = histories.get((name, scenario))
            if h is None:
                continue
            color = cmap(j % 10)
            error = h["payload_position"] - h["target"]
            axes[i, 0].plot(h["time"], error, lw=0.8, color=color, label=name)
            axes[i, 1].plot(h["time"], np.degrees(h["swing_angle"]), lw=0.8, color=color)
            if np.isfinite(h["done_time"]):
                k = int(np.searchsorted(h["time"], h["done_time"]))
                k = min(k, error.size - 1)
                axes[i, 0].plot(h["done_time"], error[k], "o", ms=4, color=color)
            if j == 0:
                for ax in axes[i]:
                    ax.axvline(h["lower_bound"], color="black", ls="--", lw=0.8)
        axes[i, 0].set_ylabel(f"{scenario}\npayload - target [m]", fontsize=8)
        axes[i, 0].set_yscale("symlog", linthresh=0.02)
        axes[i, 1].set_ylabel("swing [deg]", fontsize=8)
        for ax in axes[i]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(f"One scenario per family: suite {suite.label()} (dashed: lower bound; dots: done time)",
                 fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.4 / (2.2 * len(scenarios) + 1)))
    fig.savefig(path, dpi=80)
    plt.close(fig)
