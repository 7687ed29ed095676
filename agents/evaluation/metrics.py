"""Episode metrics for LadleCrane: how fast, how still, how hard on the girder and on the driver.

One module computes every figure ``evaluate.py`` reports (documented in ``docs/evaluation.md``); it needs numpy
and scipy only.  Input is an :class:`EpisodeHistory`, the time histories of one episode, built from

* the ``info`` dicts of a ``LadleCraneEnv`` run (:func:`history_from_infos`; include the reset ``info`` as the
  first row, and run with ``terminate_on_delivery=False`` to a fixed horizon so the swing left after stopping is
  measured), or
* a :class:`crane_env.SimulationResult` (:func:`history_from_simulation`).

The cabin metrics need the cabin acceleration sampled finely: the env's ``info`` comes once per control step
(10 Hz by default), which cannot represent the cabin's vibration (the cabin on its spring rings near 36 Hz, beam
modes 2..5 lie between about 10 and 90 Hz).  ``evaluate.py`` therefore steps an env whose control period equals
its physics step (0.002 s) and holds each controller action for 0.1 s, so every physics substep is recorded.

:func:`episode_metrics` returns a flat dict of floats (units in the key names' docs, :data:`METRIC_UNITS`).
:func:`wk_weighting_sos` and :func:`wk_gain` implement the ISO 2631-1:1997 W_k frequency weighting (Annex A).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal, stats

from crane_env.envs.spec import DELIVERY_TOLERANCE

__all__ = [
    "METRIC_UNITS",
    "PAIRED_METRICS",
    "WK_PARAMETERS",
    "EpisodeHistory",
    "control_effort",
    "episode_metrics",
    "history_from_infos",
    "history_from_simulation",
    "iso_weighted_rms",
    "paired_differences",
    "residual_rms",
    "settle_time",
    "summarise",
    "time_rms",
    "wk_filter",
    "wk_gain",
    "wk_weighting_sos",
]

#: Unit of every metric returned by :func:`episode_metrics`.
METRIC_UNITS = {
    "transfer_time": "s",
    "settle_time": "s",
    "final_position_error": "m",
    "final_payload_error": "m",
    "peak_swing": "deg",
    "residual_swing": "deg",
    "residual_swing_amplitude": "deg",
    "peak_midspan_deflection": "mm",
    "dynamic_midspan_deflection": "mm",
    "peak_cabin_acceleration": "m/s^2",
    "rms_cabin_acceleration": "m/s^2",
    "iso_wk_rms_cabin_acceleration": "m/s^2",
    "control_effort": "m/s",
    "rms_trolley_acceleration": "m/s^2",
    "peak_trolley_speed": "m/s",
}


# ---------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class EpisodeHistory:
    """Time histories of one episode, SI units, one row per sample (row 0: the initial state).

    ``trolley_acceleration[k]`` is the acceleration applied over the interval ending at ``t[k]``
    (``(t[k-1], t[k]]``; row 0 is unused), the convention of the env's ``info``.  ``payload_position`` is the
    payload's horizontal position x_c + l_p sin(theta); ``quasi_static_deflection`` the midspan deflection the
    loads would cause at rest at the current trolley position.
    """

    t: np.ndarray
    trolley_position: np.ndarray
    trolley_velocity: np.ndarray
    trolley_acceleration: np.ndarray
    swing_angle: np.ndarray
    swing_rate: np.ndarray
    payload_position: np.ndarray
    midspan_deflection: np.ndarray
    quasi_static_deflection: np.ndarray
    cabin_acceleration: np.ndarray
    target: float
    rope_length: float
    gravity: float = 9.81

    def __post_init__(self) -> None:
        n = None
        for name in ("t", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle",
                     "swing_rate", "payload_position", "midspan_deflection", "quasi_static_deflection",
                     "cabin_acceleration"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 1:
                raise ValueError(f"EpisodeHistory.{name} must be one-dimensional, got shape {arr.shape}")
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise ValueError(f"EpisodeHistory.{name} has {arr.shape[0]} samples, t has {n}")
            object.__setattr__(self, name, arr)
        if n < 2:
            raise ValueError(f"EpisodeHistory.t must hold at least 2 samples, got {n}")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError("EpisodeHistory.t must be strictly increasing")
        for name in ("target", "rope_length", "gravity"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"EpisodeHistory.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, value)
        if self.rope_length <= 0 or self.gravity <= 0:
            raise ValueError("EpisodeHistory.rope_length and gravity must be > 0")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def sample_rate(self) -> float:
        """1 / dt [Hz] (the histories must be uniformly sampled for the ISO weighting)."""
        return 1.0 / float(np.median(np.diff(self.t)))


_INFO_KEYS = ("time", "trolley_position", "trolley_velocity", "trolley_acceleration", "swing_angle", "swing_rate",
              "payload_position", "midspan_deflection", "quasi_static_deflection", "cabin_acceleration")


def history_from_infos(infos, *, gravity: float = 9.81) -> EpisodeHistory:
    """An :class:`EpisodeHistory` from a sequence of env ``info`` dicts (reset info first, then each step's)."""
    infos = list(infos)
    if len(infos) < 2:
        raise ValueError("history_from_infos: need the reset info and at least one step info")
    missing = [k for k in _INFO_KEYS + ("target", "pendulum_length") if k not in infos[0]]
    if missing:
        raise ValueError(f"history_from_infos: info dicts lack the keys {missing}")
    cols = {k: np.array([float(i[k]) for i in infos]) for k in _INFO_KEYS}
    t = cols.pop("time")
    return EpisodeHistory(t=t, target=float(infos[-1]["target"]), rope_length=float(infos[-1]["pendulum_length"]),
                          gravity=gravity, **cols)


def history_from_simulation(result, target: float | None = None) -> EpisodeHistory:
    """An :class:`EpisodeHistory` from a :class:`crane_env.SimulationResult` (``target`` defaults to the
    trolley's final position)."""
    p = result.params
    x = np.asarray(result.trolley_position, dtype=float)
    acc = np.zeros_like(x)
    acc[1:] = np.asarray(result.trolley_acceleration, dtype=float)[:-1]  # simulate's row k covers [t_k, t_k+1)
    th = np.asarray(result.swing_angle, dtype=float)
    return EpisodeHistory(
        t=result.t, trolley_position=x, trolley_velocity=result.trolley_velocity, trolley_acceleration=acc,
        swing_angle=th, swing_rate=result.swing_rate, payload_position=x + p.rope_length * np.sin(th),
        midspan_deflection=result.midspan_deflection, quasi_static_deflection=p.static_midspan_deflection(x),
        cabin_acceleration=result.cabin_acceleration, target=float(x[-1] if target is None else target),
        rope_length=p.rope_length, gravity=p.gravity)


# ---------------------------------------------------------------------------------------------------------------
# Building blocks on plain arrays
def settle_time(t, values, reference: float, tolerance: float = DELIVERY_TOLERANCE) -> float:
    """First time from which ``|values - reference| <= tolerance`` holds to the end of the record (the first
    sample of the final in-band run); NaN if the last sample is outside the band."""
    t = np.asarray(t, dtype=float)
    outside = np.abs(np.asarray(values, dtype=float) - reference) > tolerance
    if outside[-1]:
        return math.nan
    idx = np.flatnonzero(outside)
    return float(t[0] if idx.size == 0 else t[idx[-1] + 1])


def _interval_weights(t):
    """Trapezoid-rule weights of each sample for integrals over the record."""
    dt = np.diff(t)
    w = np.zeros_like(t)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return w


def time_rms(t, values) -> float:
    """RMS over time, sqrt(int x^2 dt / T) with the trapezoid rule (exact mean square for sampled sines of whole
    periods, up to sampling)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(values, dtype=float)
    w = _interval_weights(t)
    return float(math.sqrt(np.sum(w * x * x) / (t[-1] - t[0])))


def residual_rms(t, values, window: float = 5.0) -> float:
    """RMS of ``values`` over the last ``window`` seconds of the record."""
    t = np.asarray(t, dtype=float)
    if not window > 0:
        raise ValueError(f"residual window = {window!r} must be > 0 s")
    if t[-1] - t[0] < window:
        raise ValueError(f"the record ({t[-1] - t[0]:g} s) is shorter than the residual window ({window:g} s)")
    sel = t >= t[-1] - window - 1e-9
    return time_rms(t[sel], np.asarray(values, dtype=float)[sel])


def control_effort(t, acceleration) -> tuple[float, float]:
    """(int |a| dt [m/s], RMS a [m/s^2]) of a piecewise-constant acceleration, ``acceleration[k]`` held over
    ``(t[k-1], t[k]]`` (row 0 unused)."""
    t = np.asarray(t, dtype=float)
    a = np.asarray(acceleration, dtype=float)[1:]
    dt = np.diff(t)
    total = t[-1] - t[0]
    return float(np.sum(np.abs(a) * dt)), float(math.sqrt(np.sum(a * a * dt) / total))


# ---------------------------------------------------------------------------------------------------------------
# ISO 2631-1:1997 W_k frequency weighting (Annex A, Table A.2)
#: Parameters of W_k (vertical whole-body vibration, seated/standing/recumbent), ISO 2631-1:1997 Table A.2:
#: band limits f1, f2 (Butterworth, Q = 1/sqrt 2); a-v transition f3, f4, Q4; upward step f5, Q5, f6, Q6.
WK_PARAMETERS = {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63, "f5": 2.37, "Q5": 0.91,
                 "f6": 3.35, "Q6": 0.91}


def _wk_analog_sections():
    """The four second-order analogue sections of W_k as (b, a) polynomial pairs in s (highest power first)."""
    p = WK_PARAMETERS
    w1, w2, w3, w4, w5, w6 = (2.0 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6"))
    q1 = 1.0 / math.sqrt(2.0)
    # High pass (band limit): H_h = 1 / (1 + sqrt2 w1/s + (w1/s)^2) = s^2 / (s^2 + w1/Q1 s + w1^2)
    high = ([1.0, 0.0, 0.0], [1.0, w1 / q1, w1 * w1])
    # Low pass (band limit): H_l = 1 / (1 + sqrt2 s/w2 + (s/w2)^2)
    low = ([w2 * w2], [1.0, w2 / q1, w2 * w2])
    # Acceleration-velocity transition: H_t = (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)
    trans = ([w4 * w4 / w3, w4 * w4], [1.0, w4 / p["Q4"], w4 * w4])
    # Upward step: H_s = (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2) * (w5/w6)^2
    step = ([1.0, w5 / p["Q5"], w5 * w5], [1.0, w6 / p["Q6"], w6 * w6])
    return [high, low, trans, step]


def wk_gain(frequency) -> np.ndarray:
    """|W_k(j 2 pi f)| of the analogue weighting (the standard's definition) at ``frequency`` [Hz]."""
    s = 2j * math.pi * np.asarray(frequency, dtype=float)
    h = np.ones_like(s)
    for b, a in _wk_analog_sections():
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return np.abs(h)


def wk_weighting_sos(sample_rate: float) -> np.ndarray:
    """Second-order sections of the digital W_k filter at ``sample_rate`` [Hz]: each analogue section mapped by
    the bilinear transform (no prewarping).  Warping moves a digital frequency f to the analogue frequency
    (fs / pi) tan(pi f / fs): at fs = 500 Hz, 1.3 % at 31.5 Hz, 16 % at 100 Hz (where W_k is already < 0.09)."""
    fs = float(sample_rate)
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"sample_rate = {sample_rate!r} must be a finite number > 0 Hz")
    rows = []
    for b, a in _wk_analog_sections():
        bz, az = signal.bilinear(b, a, fs=fs)
        bz = np.concatenate([np.zeros(3 - len(bz)), bz]) if len(bz) < 3 else bz
        rows.append(np.concatenate([bz / az[0], az / az[0]]))
    return np.array(rows)


def wk_filter(values, sample_rate: float) -> np.ndarray:
    """The W_k-weighted signal (filter state starting at rest: pass signals that start from equilibrium)."""
    return signal.sosfilt(wk_weighting_sos(sample_rate), np.asarray(values, dtype=float))


def iso_weighted_rms(t, acceleration) -> float:
    """ISO 2631-1 frequency-weighted RMS acceleration a_w [m/s^2] (W_k) over the whole record.  The record must
    be uniformly sampled; content above the Nyquist frequency 1 / (2 dt) is not represented."""
    t = np.asarray(t, dtype=float)
    dt = np.diff(t)
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean():
        raise ValueError("iso_weighted_rms: the record must be uniformly sampled")
    aw = wk_filter(acceleration, 1.0 / dt.mean())
    return time_rms(t, aw)


# ---------------------------------------------------------------------------------------------------------------
def episode_metrics(h: EpisodeHistory, *, position_tolerance: float = DELIVERY_TOLERANCE,
                    residual_window: float = 5.0) -> dict:
    """Every metric of one episode (units: :data:`METRIC_UNITS`); see docs/evaluation.md for the definitions."""
    t = h.t
    omega = math.sqrt(h.gravity / h.rope_length)
    tail = t >= t[-1] - residual_window - 1e-9
    amplitude = np.sqrt(h.swing_angle[tail] ** 2 + (h.swing_rate[tail] / omega) ** 2)
    effort, rms_a = control_effort(t, h.trolley_acceleration)
    return {
        "transfer_time": settle_time(t, h.trolley_position, h.target, position_tolerance),
        "settle_time": settle_time(t, h.payload_position, h.target, position_tolerance),
        "final_position_error": float(abs(h.trolley_position[-1] - h.target)),
        "final_payload_error": float(abs(h.payload_position[-1] - h.target)),
        "peak_swing": float(np.degrees(np.max(np.abs(h.swing_angle)))),
        "residual_swing": float(np.degrees(residual_rms(t, h.swing_angle, residual_window))),
        "residual_swing_amplitude": float(np.degrees(np.mean(amplitude))),
        "peak_midspan_deflection": float(1e3 * np.max(h.midspan_deflection)),
        "dynamic_midspan_deflection": float(1e3 * np.max(np.abs(h.midspan_deflection - h.quasi_static_deflection))),
        "peak_cabin_acceleration": float(np.max(np.abs(h.cabin_acceleration))),
        "rms_cabin_acceleration": time_rms(t, h.cabin_acceleration),
        "iso_wk_rms_cabin_acceleration": iso_weighted_rms(t, h.cabin_acceleration),
        "control_effort": effort,
        "rms_trolley_acceleration": rms_a,
        "peak_trolley_speed": float(np.max(np.abs(h.trolley_velocity))),
    }


# ---------------------------------------------------------------------------------------------------------------
# Statistics over episodes
def summarise(values) -> dict:
    """n (finite values), n_missing, mean, std (ddof 1), 95 % CI (Student t) of the finite values."""
    v = np.asarray(list(values), dtype=float)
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


#: The metrics whose paired differences the evaluation reports.
PAIRED_METRICS = ("residual_swing", "settle_time", "transfer_time")


def paired_differences(per_episode: dict, reference: str, names, metrics=PAIRED_METRICS) -> dict:
    """Mean paired difference (reference - other) per metric over the episodes both finished, with 95 % CI:
    {name: {metric: :func:`summarise` of the differences}} for every name but ``reference``."""
    ref = per_episode[reference]
    return {name: {m: summarise([a[m] - b[m] for a, b in zip(ref, per_episode[name])]) for m in metrics}
            for name in names if name != reference}
