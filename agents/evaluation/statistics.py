"""Statistics fit for the benchmark's censored done times and paired scenarios (numpy and scipy only).

An episode that is never done has no done time; it is *censored* at the horizon, not dropped:

* :func:`restricted_mean` -- the restricted mean done time up to the horizon (never done counts as the horizon),
  the censoring-aware summary the leaderboard ranks by;
* :func:`paired_bootstrap` -- a seeded, paired bootstrap interval of the mean difference of a per-scenario
  quantity between two controllers (resampling scenarios, each controller's values of a scenario kept together);
* :func:`clopper_pearson` -- the exact binomial interval of a delivered rate;
* :func:`mcnemar_exact` -- the exact McNemar test of two controllers' paired delivered outcomes.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

__all__ = ["censored", "clopper_pearson", "mcnemar_exact", "paired_bootstrap", "restricted_mean"]


def censored(done_times, horizons) -> np.ndarray:
    """Done times with never-done episodes (nan) set to their horizon: min(done time, horizon)."""
    d = np.asarray(done_times, dtype=float)
    h = np.broadcast_to(np.asarray(horizons, dtype=float), d.shape)
    return np.where(np.isfinite(d), np.minimum(d, h), h)


def restricted_mean(done_times, horizons) -> float:
    """Restricted mean done time [s] up to the horizon: mean of min(done time, horizon), never done = horizon."""
    c = censored(done_times, horizons)
    return float(c.mean()) if c.size else math.nan


def paired_bootstrap(a, b, *, n_resamples: int = 10000, seed: int = 0, confidence: float = 0.95) -> dict:
    """Mean of a - b over paired scenarios and its percentile bootstrap interval (scenarios resampled with
    replacement, ``numpy.random.default_rng(seed)``): {"mean", "low", "high", "n"}.  Pairs with a nan are left
    out (pass censored values to keep never-done episodes in)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired_bootstrap: a and b must pair up, got shapes {a.shape} and {b.shape}")
    d = (a - b)[np.isfinite(a - b)]
    n = int(d.size)
    if n == 0:
        return {"mean": math.nan, "low": math.nan, "high": math.nan, "n": 0}
    rng = np.random.default_rng(seed)
    means = d[rng.integers(0, n, size=(n_resamples, n))].mean(axis=1)
    tail = 0.5 * (1.0 - confidence)
    low, high = np.quantile(means, [tail, 1.0 - tail])
    return {"mean": float(d.mean()), "low": float(low), "high": float(high), "n": n}


def clopper_pearson(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a binomial proportion."""
    k, n = int(successes), int(trials)
    if n <= 0:
        return math.nan, math.nan
    alpha = 1.0 - confidence
    low = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
    high = 1.0 if k == n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
    return low, high


def mcnemar_exact(a, b) -> dict:
    """Exact McNemar test of paired bool outcomes (e.g. delivered): the discordant pairs (a only, b only) and the
    two-sided binomial p-value of their split (1.0 without discordant pairs)."""
    a = np.asarray(a, dtype=bool)
    b = np.asarray(b, dtype=bool)
    only_a = int(np.sum(a & ~b))
    only_b = int(np.sum(~a & b))
    n = only_a + only_b
    p = 1.0 if n == 0 else float(stats.binomtest(only_a, n, 0.5).pvalue)
    return {"a_only": only_a, "b_only": only_b, "p_value": p}
