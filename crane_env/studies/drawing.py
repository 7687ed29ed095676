"""Drawing: matplotlib (Agg) set up once, the figure context :class:`Ctx` that writes the PNGs, and the min/max
envelope that keeps peaks visible when a long history is decimated for plotting."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

_BINS = [2500]   # plot resolution of this process; --quick lowers it (set_resolution)


def set_resolution(quick: bool) -> None:
    """Bins of :func:`envelope` in this process: 400 for --quick, else 2500."""
    _BINS[0] = 400 if quick else 2500


def envelope(t: np.ndarray, y: np.ndarray, n_bins: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Decimate for plotting, keeping each bin's min and max (peaks stay visible)."""
    n_bins = n_bins or _BINS[0]
    n = t.shape[0]
    if n <= 2 * n_bins:
        return t, y
    w = n // n_bins
    k = w * n_bins
    yb = y[:k].reshape(n_bins, w)
    base = np.arange(n_bins) * w
    i_min = base + yb.argmin(axis=1)
    i_max = base + yb.argmax(axis=1)
    idx = np.sort(np.concatenate([i_min, i_max, np.arange(k, n)]))
    return t[idx], y[idx]


@dataclass
class Ctx:
    """Where a study's figures go: ``out`` folder, --quick, resolution; ``written`` lists the files saved."""

    out: Path
    quick: bool
    dpi: int
    written: list = field(default_factory=list)

    def save(self, fig, name: str, layout: bool = True) -> None:
        """Write the PNG (tight layout except in --quick, where it is half the drawing time)."""
        if layout and not self.quick:
            fig.tight_layout()
        path = self.out / name
        fig.savefig(path, dpi=self.dpi)
        import matplotlib.pyplot as plt

        plt.close(fig)
        self.written.append(str(path))


def pyplot():
    """matplotlib.pyplot on the Agg backend, with the studies' font sizes and grid."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise SystemExit("crane_env.studies needs matplotlib: pip install -e '.[render]' (or '.[train]')") from exc

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "legend.fontsize": 8,
                         "axes.titlesize": 9, "figure.titlesize": 10})
    return plt


def deg_axis(ax):
    """A right-hand axis in rad beside a left-hand axis in degrees."""
    ax.secondary_yaxis("right", functions=(np.radians, np.degrees)).set_ylabel("rad")
