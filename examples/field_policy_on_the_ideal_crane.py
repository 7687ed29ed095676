"""The shipped field policy (``load_policy("ppo_field")``) on the paper's ideal crane: the nominal move of the
``ideal`` suite on LadleCrane-v0 with the field env's sensor set (the quantities the policy observes; no noise,
latency, lag or knocks), beside ``zv_fast_lqr`` on LadleCrane-v0 itself and the policy's rival ``zv_fast_lqg`` on
the same env.  Issue 12's target: done time within 5 % of zv_fast_lqr's, residual swing below 0.01 deg.  Prints the
figures docs/training.md quotes (``tests/test_learned.py`` asserts the target):

    .venv/bin/python examples/field_policy_on_the_ideal_crane.py
"""

from __future__ import annotations

import dataclasses

from agents import load_policy
from agents.evaluation import benchmark as bm
from agents.evaluation import suites
from agents.evaluation.suite_report import FIELD_RIVALS, _baseline_factory, _policy_factory
from crane_env.envs.spec import FIELD_OBSERVED


def nominal_runs() -> dict:
    """{name: ScenarioResult} of zv_fast_lqr, zv_fast_lqg and ppo_field on the ideal nominal move."""
    ideal = suites.get_suite("ideal")
    nominal = next(s for s in ideal.scenarios if s.family == "nominal")
    sensed = dataclasses.replace(nominal, env_kwargs={**nominal.env_kwargs, "observed": list(FIELD_OBSERVED)})
    runs = {"zv_fast_lqr": (_baseline_factory("zv_fast_lqr"), nominal),
            "zv_fast_lqg": (FIELD_RIVALS["zv_fast_lqg"], sensed),
            "ppo_field": (_policy_factory(load_policy("ppo_field")), sensed)}
    return {name: bm.evaluate_controller(factory, suites.Suite("ideal", ideal.version, (scenario,)), name=name,
                                         batch=1)[0]
            for name, (factory, scenario) in runs.items()}


def main() -> int:
    results = nominal_runs()
    for name, r in results.items():
        print(f"{name}: done at {r.done_time:.2f} s, residual swing {r.residual_swing_deg:.4f} deg")
    ratio = results["ppo_field"].done_time / results["zv_fast_lqr"].done_time
    print(f"ppo_field / zv_fast_lqr done time: {ratio:.3f} (target <= 1.05); residual swing "
          f"{results['ppo_field'].residual_swing_deg:.4f} deg (target < 0.01)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
