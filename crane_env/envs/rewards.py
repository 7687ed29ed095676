"""Named reward terms of LadleCrane-v0, summed in one place (:func:`reward_terms`).

=================  ===========================================================  ===========================
term               value per control step                                       weight argument (default)
=================  ===========================================================  ===========================
``progress``       w (|e_prev| - |e|) / D: e trolley-to-target error, D start   ``progress_weight`` (10)
                   distance (>= 1 m); sums to w for a complete move
``time``           -w dt                                                        ``time_weight`` (0.1 /s)
``swing``          -w int theta^2 dt   [rad^2 s]                                ``swing_weight`` (100)
``deflection``     -w int (w_dyn / 1 mm)^2 dt: w_dyn = midspan deflection       ``deflection_weight`` (2)  
                   minus its quasi-static value for the current load position
``cabin``          -w int a_cabin^2 dt  [m^2/s^3]: vertical cabin acceleration  ``cabin_weight`` (100)
``final_error``    -w |x_payload - target| [m], on the episode's last step       ``final_error_weight`` (10)
``delivery``       +w once, on the step the payload is first delivered/settled  ``delivery_bonus`` (10)
``failure``        -w on a physics failure (the episode then terminates)        ``failure_penalty`` (100)
=================  ===========================================================  ===========================

The integrals run over the physics substeps of the control step.
"""

from __future__ import annotations

from ..physics._jit import cached_njit

REWARD_TERMS = ("progress", "time", "swing", "deflection", "cabin", "final_error", "delivery", "failure")
(R_PROGRESS, R_TIME, R_SWING, R_DEFLECTION, R_CABIN, R_FINAL_ERROR, R_DELIVERY, R_FAILURE) = range(8)
N_TERMS = len(REWARD_TERMS)

DEFAULT_WEIGHTS = {
    "progress_weight": 10.0,
    "time_weight": 0.1,
    "swing_weight": 100.0,
    "deflection_weight": 2.0,
    "cabin_weight": 100.0,
    "final_error_weight": 10.0,
    "delivery_bonus": 10.0,
    "failure_penalty": 100.0,
}
WEIGHT_NAMES = tuple(DEFAULT_WEIGHTS)


@cached_njit(inline="always")
def reward_terms(weights, progress, dt, swing_integral, deflection_integral, cabin_integral, final_error,
                 is_last, delivered_now, failed, out):
    """Fill ``out`` with the named terms and return their sum (the reward)."""
    out[R_PROGRESS] = weights[R_PROGRESS] * progress
    out[R_TIME] = -weights[R_TIME] * dt
    out[R_SWING] = -weights[R_SWING] * swing_integral
    out[R_DEFLECTION] = -weights[R_DEFLECTION] * deflection_integral
    out[R_CABIN] = -weights[R_CABIN] * cabin_integral
    out[R_FINAL_ERROR] = -weights[R_FINAL_ERROR] * final_error if is_last else 0.0
    out[R_DELIVERY] = weights[R_DELIVERY] if delivered_now else 0.0
    out[R_FAILURE] = -weights[R_FAILURE] if failed else 0.0
    total = 0.0
    for k in range(out.shape[0]):
        total += out[k]
    return total
