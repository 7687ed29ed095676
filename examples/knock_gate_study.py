"""How often a knock opens the gated residual's gate (issue 12, docs/training.md "Knock recoveries").

The field policies are residuals on the rival ``zv_fast_lqg`` whose correction is gated by the rival's own
estimate (``agents.learning.rival_residual``: ``after_knock`` opens once the estimator's knock test fires,
``after_settle`` once the estimate, held in the done band for a second, leaves it).  This script runs the rival
alone (zero correction) on knock-recovery training episodes (``VecEpisodeMix`` family ``knock_rest``: no move,
one knock of 1000-1500 N s at 8-16 s, 36 s episodes, the field distributions otherwise) and prints, per gate, the
share of control steps with the gate open, beside the share of steps on which the benchmark's done test fails on
the true state after the knock: the steps a policy could shorten, and the steps it is allowed to act on.

    .venv/bin/python examples/knock_gate_study.py [--envs 8] [--episodes 2]
"""

from __future__ import annotations

import argparse

import numpy as np

from agents.learning.rival_residual import RivalResidual
from agents.learning.sb3_vec_env import make_batched_vec_env
from agents.learning.vec_wrappers import DoneTimeReward, VecEpisodeMix

EPISODE = 36.0
KNOCK_TIME = (8.0, 16.0)
KNOCK_IMPULSE = (1000.0, 1500.0)


def gate_shares(gate: str, n_envs: int, episodes: int, seed: int = 3) -> dict:
    """{"open": share of steps with gate > 0.5, "ajar": gate > 0, "not_done_after_knock": share of the steps
    after the knock on which the true state fails the done test} over ``episodes`` episodes of ``n_envs`` envs."""
    kwargs = {"terminate_on_delivery": False, "episode_time_limit": EPISODE, "final_error_weight": 0.0}
    base = make_batched_vec_env(n_envs, seed=seed, env_id="LadleCraneField-v0", env_kwargs=kwargs,
                                adapter_resets=True, full_info=True)
    venv = RivalResidual(base, gate=gate, features=["rival"])
    mix = VecEpisodeMix(venv, p={"knock_rest": 1.0}, knock_time=KNOCK_TIME, knock_impulse=KNOCK_IMPULSE)
    env = DoneTimeReward(mix)
    knock_at = np.full(n_envs, np.inf)

    def record(rows, seeds, options):  # runs after VecEpisodeMix's hook: the knock time it chose
        for i, opts in zip(rows, options):
            knock_at[i] = float(opts["knocks"][0][0])

    base.add_reset_options(record)
    env.reset()
    steps = int(round(EPISODE / 0.1)) * episodes
    gates, not_done = np.zeros((steps, n_envs)), np.zeros((steps, n_envs), dtype=bool)
    after = np.zeros((steps, n_envs), dtype=bool)
    for k in range(steps):
        knocks = knock_at.copy()  # this step's episodes (a reset at its end draws the next ones)
        _, _, _, infos = env.step(np.zeros((n_envs, 1), dtype=np.float32))
        for i, info in enumerate(infos):
            gates[k, i] = info["residual_gate"]
            not_done[k, i] = info["reward_done"] < 0.0
            after[k, i] = info["time"] >= knocks[i]
    env.close()
    return {"open": float(np.mean(gates > 0.5)), "ajar": float(np.mean(gates > 0.0)),
            "not_done_after_knock": float(np.mean(not_done[after])) if after.any() else float("nan")}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--episodes", type=int, default=2)
    args = p.parse_args(argv)
    print(f"knock_rest episodes: {args.envs} envs x {args.episodes} episodes of {EPISODE:g} s, knocks "
          f"{KNOCK_IMPULSE[0]:g}-{KNOCK_IMPULSE[1]:g} N s at {KNOCK_TIME[0]:g}-{KNOCK_TIME[1]:g} s, rival alone")
    for gate in ("after_knock", "after_settle"):
        s = gate_shares(gate, args.envs, args.episodes)
        print(f"{gate:>12}: gate > 0.5 on {100 * s['open']:.1f} % of the steps, > 0 on {100 * s['ajar']:.1f} %; "
              f"the true state not done on {100 * s['not_done_after_knock']:.1f} % of the steps after the knock")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
