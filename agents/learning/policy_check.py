"""A quick check of controllers and policies against the issue's targets (the scratch checks of docs/training.md).

    python -m agents.learning.policy_check SPEC[,SPEC...] [N_EPISODES] [PHYSICS_DT] [SEED]

SPEC: a baseline name (``zv_fast``, ``lqr``, ...), a shipped policy name (``ppo``, ``ppo_direct``) or a run folder
or model file.  Prints, per controller: on the nominal move the transfer time (within 0.02 m of the target for
good), residual swing (RMS over the last 5 s of 90 s) and final error; on N randomised episodes
(``agents.evaluation.scenarios.random_scenarios(N, SEED)``, default 30 and seed 0) the mean residual swing, how many end within
0.02 m, the mean transfer time and the median final error.  Physics step PHYSICS_DT (default 0.02 s, the env's:
faster than evaluate.py's 0.002 s, and close to it for these metrics).  evaluate.py is the reference; this is for
comparing training runs quickly.
"""

from __future__ import annotations

import sys

import numpy as np

from agents.control.controllers import baseline_controllers
from agents.evaluation.metrics import episode_metrics
from agents.evaluation.runner import run_episode, run_episodes
from agents.evaluation.scenarios import NOMINAL, random_scenarios
from crane_env.envs.spec import DELIVERY_TOLERANCE


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    specs = argv[0].split(",")
    n = int(argv[1]) if len(argv) > 1 else 30
    physics_dt = float(argv[2]) if len(argv) > 2 else 0.02
    seed = int(argv[3]) if len(argv) > 3 else 0
    scenarios = random_scenarios(n, seed)
    for spec in specs:
        try:
            ctrl = baseline_controllers([spec])[spec]
        except ValueError:
            import torch

            from .policy import load_policy

            ctrl = load_policy(spec)
            torch.set_num_threads(1)
        hist, _ = run_episode(ctrl, NOMINAL, physics_dt=physics_dt, horizon=90.0)
        m = episode_metrics(hist)
        res = [episode_metrics(h) for h, _ in run_episodes(ctrl, scenarios, physics_dt=physics_dt, horizon=90.0)]
        resid = np.array([r["residual_swing"] for r in res])
        err = np.array([r["final_position_error"] for r in res])
        transfer = np.array([r["transfer_time"] for r in res])
        print(f"{spec:40s} NOMINAL transfer {m['transfer_time']:.2f} s, residual {m['residual_swing']:.4f} deg, "
              f"final error {1000 * m['final_position_error']:.1f} mm | RANDOMISED (n={n}, seed {seed}) residual "
              f"{resid.mean():.4f} deg, delivered {int(np.sum(err <= DELIVERY_TOLERANCE))}/{n}, transfer "
              f"{np.nanmean(transfer):.2f} s, median final error {1000 * np.median(err):.1f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
