"""The scenarios every controller runs in ``evaluate.py``: the paper's nominal move, randomised moves, a rope sweep.

A scenario is a dict of ``LadleCraneEnv.reset(options=...)`` keys (:data:`SCENARIO_KEYS`).  The nominal move is
:data:`crane_env.envs.spec.NOMINAL_MOVE`; the randomised ones are drawn from
:data:`crane_env.envs.spec.RANDOMIZED_KWARGS` (the start stays the nominal 2.25 m).
"""

from __future__ import annotations

import numpy as np

from crane_env.envs.spec import DEFAULT_CONTROL_DT, NOMINAL_MOVE, RANDOMIZED_KWARGS

__all__ = ["CONTROL_DT", "NOMINAL", "SCENARIO_KEYS", "random_scenarios", "rope_sweep_scenarios"]

#: Keys of a scenario, in the order of the evaluation's CSV columns.
SCENARIO_KEYS = ("rope_length", "payload_mass", "target", "start", "initial_swing_angle")
#: The paper's nominal move (2.25 m -> 26.25 m, Table 1, rope 5.7 m, payload at rest) as a scenario.
NOMINAL = {k: NOMINAL_MOVE[k] for k in SCENARIO_KEYS}
#: The control period the baselines are built for [s] (the env's default).
CONTROL_DT = DEFAULT_CONTROL_DT


def random_scenarios(n: int, seed: int) -> list[dict]:
    """``n`` scenarios drawn uniformly from RANDOMIZED_KWARGS with ``numpy.random.default_rng(seed)`` (order of
    the draws: rope, mass, target, swing, as the env)."""
    r = RANDOMIZED_KWARGS
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append({
            "rope_length": float(rng.uniform(*r["rope_length_range"])),
            "payload_mass": float(rng.uniform(*r["payload_mass_range"])),
            "target": float(rng.uniform(*r["target_range"])),
            "start": NOMINAL["start"],
            "initial_swing_angle": float(rng.uniform(*r["initial_swing_range"])),
        })
    return out


def rope_sweep_scenarios(n: int) -> list[dict]:
    """The nominal move with ``n`` rope lengths evenly over RANDOMIZED_KWARGS' range (payload at rest)."""
    lo, hi = RANDOMIZED_KWARGS["rope_length_range"]
    return [dict(NOMINAL, rope_length=float(lp)) for lp in np.linspace(lo, hi, n)] if n else []
