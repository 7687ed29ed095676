"""Observation features of the learned policies, computed from raw LadleCrane-v0 observations.

The observation's layout and scales are read from :mod:`crane_env.envs.spec` (:data:`OBS_INDEX`,
:data:`OBSERVATION`, :func:`decode_observation`), never restated here.

* :func:`fine_features`: 4 features that resolve the last centimetres (the ``FineFeatures`` VecEnv wrapper of
  :mod:`agents.learning.vec_wrappers` appends them in training, the predictor of :mod:`agents.learning.policy`
  on raw observations);
* :func:`plan_features`: 4 features of a feed-forward plan, for the residual policies of
  :mod:`agents.learning.residual_policy`.
"""

from __future__ import annotations

import math

import numpy as np

from crane_env.physics.checks import positive
from crane_env.envs.spec import OBS_INDEX, OBSERVATION, decode_observation

__all__ = ["FINE_FEATURE_SCALES", "N_FINE_FEATURES", "N_PLAN_FEATURES", "PLAN_FEATURE_SCALES", "fine_feature_scales",
           "fine_features", "plan_features"]

#: Default scales of :func:`fine_features` (its keyword arguments).
FINE_FEATURE_SCALES = {"position_scale": 0.25, "speed_scale": 0.1, "offset_scale": 0.02, "offset_rate_scale": 0.02}
N_FINE_FEATURES = 4
#: Scales of :func:`plan_features`: position [m], speed [fraction of v_max], time [s].
PLAN_FEATURE_SCALES = {"position": 0.25, "speed": 0.1, "time": 10.0}
N_PLAN_FEATURES = 4

_E, _V, _TH, _THD, _LP = (OBS_INDEX[n] for n in ("target_error", "trolley_velocity", "swing_angle", "swing_rate",
                                                  "rope_length"))


def _scale(index: int) -> float:
    """The (numeric) scale of observation entry ``index``: quantity = obs * scale."""
    scale = OBSERVATION[index].scale
    if isinstance(scale, str):
        raise TypeError(f"observation entry {OBSERVATION[index].name!r} has a named scale ({scale})")
    return float(scale)


# Products of scales, applied after the float32 products of observation entries (so that l_p theta, with
# scales 10 m and 0.1 rad, costs one rounding, as the features were trained with).
_E_SCALE = _scale(_E)
_OFFSET_SCALE = _scale(_LP) * _scale(_TH)
_OFFSET_RATE_SCALE = _scale(_LP) * _scale(_THD)


def fine_feature_scales(**scales) -> dict[str, float]:
    """:data:`FINE_FEATURE_SCALES` updated by ``scales``, checked: known names, finite numbers > 0."""
    unknown = sorted(set(scales) - set(FINE_FEATURE_SCALES))
    if unknown:
        raise ValueError(f"fine features: unknown scale(s) {unknown}; allowed: {sorted(FINE_FEATURE_SCALES)}")
    out = {**FINE_FEATURE_SCALES, **scales}
    for name, value in out.items():
        out[name] = positive("FineFeatures", name, value)
    return out


def fine_features(obs, **scales) -> np.ndarray:
    """Raw LadleCrane observations (..., 9) -> (..., 13), float32: the 9 raw entries and 4 features that
    resolve the last centimetres, each tanh(quantity / scale):

    | feature | quantity | default scale |
    |---|---|---|
    | 9  | target error e [m] | 0.25 m |
    | 10 | trolley speed as a fraction of v_max (the observation's trolley_velocity) | 0.1 |
    | 11 | payload offset from the trolley l_p theta [m] | 0.02 m |
    | 12 | its rate l_p theta' [m/s] | 0.02 m/s |

    After VecNormalize, a 2 cm target error is about 0.002 of the raw target-error input's spread (it must
    cover 24 m); these features make it order 0.1, so a small network can act on it.  Computed in float32;
    ``scales``: any of :data:`FINE_FEATURE_SCALES` (position_scale, speed_scale, offset_scale,
    offset_rate_scale)."""
    sc = fine_feature_scales(**scales) if scales else FINE_FEATURE_SCALES
    obs = np.asarray(obs, dtype=np.float32)
    error = obs[..., _E] * _E_SCALE
    offset = obs[..., _LP] * obs[..., _TH] * _OFFSET_SCALE
    offset_rate = obs[..., _LP] * obs[..., _THD] * _OFFSET_RATE_SCALE
    extra = np.stack([np.tanh(error / sc["position_scale"]), np.tanh(obs[..., _V] / sc["speed_scale"]),
                      np.tanh(offset / sc["offset_scale"]), np.tanh(offset_rate / sc["offset_rate_scale"])],
                     axis=-1).astype(np.float32)
    return np.concatenate([obs, extra], axis=-1)


def plan_features(feedforward, obs: np.ndarray, state: np.ndarray, u_ff: np.ndarray) -> np.ndarray:
    """(n, 4) plan features for observations ``obs`` (n, 9) and the feed-forward's state *before* it was
    advanced for this step (rows [steps k, planned distance D, design rope]), with its command ``u_ff`` (n,):

    | feature | quantity | scale |
    |---|---|---|
    | 0 | u_ff, the planned acceleration for this step / a_max | - |
    | 1 | tanh((planned displacement at t_k - actual displacement D - e) / 0.25 m) | 0.25 m |
    | 2 | tanh((planned speed at t_k - v) / (0.1 v_max)) | 0.1 v_max |
    | 3 | time left in the plan, max(K dt - t_k, 0) / 10 s, K = ceil(T_plan / dt) | 10 s |
    """
    dt = feedforward.control_dt
    vmax = feedforward.max_speed
    d = decode_observation(obs, max_speed=vmax)
    errors, speeds = d["target_error"], d["trolley_velocity"]
    out = np.empty((obs.shape[0], N_PLAN_FEATURES), dtype=np.float32)
    for i in range(obs.shape[0]):
        k, distance, rope = state[i]
        pos, vel = feedforward.plan_table(float(distance), float(rope))
        j = min(int(k), pos.size - 1)
        out[i, 0] = u_ff[i]
        out[i, 1] = math.tanh((pos[j] - (distance - errors[i])) / PLAN_FEATURE_SCALES["position"])
        out[i, 2] = math.tanh((vel[j] - speeds[i]) / (PLAN_FEATURE_SCALES["speed"] * vmax))
        out[i, 3] = max((pos.size - 3) * dt - k * dt, 0.0) / PLAN_FEATURE_SCALES["time"]
    return out
