"""Argument checks shared by every layer: each raises ``ValueError`` naming ``owner.name``, the value and the
allowed range (with its unit), and returns the value converted to float / int.

    >>> number("LadleCraneEnv", "control_dt", 0.1, low=0.0, low_open=True, unit="s")
    0.1
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["integer", "number", "pair", "positive", "time_step"]

_NUMBER_TYPES = (int, float, np.integer, np.floating)


def _allowed(low: float, high: float, low_open: bool, high_open: bool, unit: str) -> str:
    lo = "-inf" if math.isinf(low) else f"{low:g}"
    hi = "inf" if math.isinf(high) else f"{high:g}"
    return f"{'(' if low_open else '['}{lo}, {hi}{')' if high_open else ']'} {unit}".rstrip()


def number(owner: str, name: str, value, *, low: float = -math.inf, high: float = math.inf,
           low_open: bool = False, high_open: bool = False, unit: str = "") -> float:
    """A finite real number in the interval [low, high] (ends open as asked)."""
    allowed = _allowed(low, high, low_open or math.isinf(low), high_open or math.isinf(high), unit)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, _NUMBER_TYPES):
        raise ValueError(f"{owner}.{name} = {value!r} must be a finite number in {allowed}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{owner}.{name} = {value!r} must be a finite number in {allowed}")
    too_low = value <= low if low_open else value < low
    too_high = value >= high if high_open else value > high
    if too_low or too_high:
        raise ValueError(f"{owner}.{name} = {value!r} is outside the allowed range {allowed}")
    return value


def positive(owner: str, name: str, value, unit: str = "") -> float:
    """A finite number > 0."""
    return number(owner, name, value, low=0.0, low_open=True, unit=unit)


def integer(owner: str, name: str, value, *, low: int = 1, high: int | None = None) -> int:
    """A whole number (int, or a float with an integer value; not bool) in [low, high]."""
    ok = (not isinstance(value, (bool, np.bool_)) and isinstance(value, _NUMBER_TYPES) and math.isfinite(value)
          and float(value).is_integer() and value >= low and (high is None or value <= high))
    if not ok:
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{owner}.{name} = {value!r} must be an integer {bound}")
    return int(value)


def pair(owner: str, name: str, value, *, low: float, high: float, unit: str = "") -> tuple[float, float] | None:
    """None, or a (lo, hi) pair of finite numbers with low <= lo <= hi <= high."""
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a (low, high) pair or None, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and low <= lo <= hi <= high):
        raise ValueError(f"{owner}.{name} = {value!r} must satisfy {low:g} <= low <= high <= {high:g} {unit}"
                         .rstrip())
    return lo, hi


def time_step(owner: str, name: str, value, periods: dict[str, float], steps_per_period: int) -> float:
    """A time step > 0 [s] that resolves every period in ``periods`` ({what: period [s]}) with at least
    ``steps_per_period`` steps.  The message names each period it does not resolve and the largest allowed step."""
    dt = positive(owner, name, value, unit="s")
    largest = min(periods.values()) / steps_per_period
    unresolved = [f"the {what} = {period:.4g} s" for what, period in periods.items()
                  if dt > period / steps_per_period]
    if unresolved:
        raise ValueError(
            f"{owner}.{name} = {value!r} is outside the allowed range {_allowed(0.0, largest, True, False, 's')}: "
            f"it does not resolve {' and '.join(unresolved)} (at least {steps_per_period} steps per period are "
            f"needed; the Newmark average-acceleration rule is unconditionally stable, so a larger step gives wrong "
            f"periods and amplitudes without failing)")
    return dt
