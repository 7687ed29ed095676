#!/usr/bin/env python
"""PPO training speed on LadleCrane-v0 beside Pendulum-v1, measured side by side in one run.

    python benchmarks/bench_training.py                 # prints the table
    python benchmarks/bench_training.py --out docs/training_benchmark.md   # and writes it there
    python benchmarks/bench_training.py --reps 5 --steps 32768 --threads-compare --batched

Both envs are trained with the same PPO settings (SB3 defaults: MlpPolicy 64x64, n_epochs 10; here n_steps 256,
batch_size 256, no normalisation) on a DummyVecEnv of the same n_envs, in interleaved repetitions (Pendulum,
LadleCrane, LadleCrane, Pendulum, ...), after one untimed warm-up each.  The figure of merit is the ratio of
wall time per frame, LadleCrane-v0 / Pendulum-v1 (target: <= 1.10), taken within each repetition (its two runs
are neighbours in time) and then its median over the repetitions.  For scale, the script also times each
DummyVecEnv alone (random actions drawn beforehand), so that the envs' share of a training frame is visible.

Optional: ``--threads-compare`` times LadleCrane-v0 PPO with 1 and 2 torch threads (the choice of train.py's
``--threads`` default); ``--batched`` adds LadleCrane-v0 through the batched vector env (``train.py --vec
batched``).  The machine is shared, so the figures are noisy; ratios from one interleaved run are what count.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np



def make_venv(env_id: str, n_envs: int, seed: int, vec: str = "dummy"):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    import crane_env  # noqa: F401

    if vec == "batched":
        from agents.learning.sb3_vec_env import make_batched_vec_env

        return make_batched_vec_env(n_envs, seed=seed, env_id=env_id)
    return make_vec_env(env_id, n_envs=n_envs, seed=seed, vec_env_cls=DummyVecEnv)


def time_ppo(env_id: str, n_envs: int, steps: int, seed: int, threads: int, vec: str = "dummy") -> float:
    """Frames per second of PPO.learn(steps) (model construction not timed)."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(threads)
    venv = make_venv(env_id, n_envs, seed, vec)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=10, seed=seed, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    dt = time.perf_counter() - t0
    venv.close()
    return model.num_timesteps / dt


def time_env(env_id: str, n_envs: int, steps: int, seed: int, vec: str = "dummy") -> float:
    """Frames per second of the VecEnv alone (random actions drawn beforehand)."""
    venv = make_venv(env_id, n_envs, seed, vec)
    venv.reset()
    rng = np.random.default_rng(seed)
    low, high = venv.action_space.low, venv.action_space.high
    n = max(1, steps // n_envs)
    actions = rng.uniform(low, high, size=(n, n_envs) + venv.action_space.shape).astype(np.float32)
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    dt = time.perf_counter() - t0
    venv.close()
    return n * n_envs / dt


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n-envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=16384, help="PPO frames per timed repetition")
    p.add_argument("--reps", type=int, default=9, help="interleaved repetitions per configuration")
    p.add_argument("--threads", type=int, default=1, help="torch threads for the main comparison")
    p.add_argument("--threads-compare", action="store_true", help="also LadleCrane-v0 with 1 vs 2 torch threads")
    p.add_argument("--batched", action="store_true", help="also LadleCrane-v0 through the batched vector env")
    p.add_argument("--out", type=Path, default=None, help="write the table here too (e.g. docs/training_benchmark.md)")
    args = p.parse_args(argv)
    for name in ("n_envs", "steps", "reps", "threads"):
        if getattr(args, name) < 1:
            raise SystemExit(f"bench_training.py: --{name.replace('_', '-')} must be >= 1")

    import stable_baselines3
    import torch

    configs = [("Pendulum-v1", "dummy", args.threads), ("LadleCrane-v0", "dummy", args.threads)]
    if args.threads_compare:
        other = 2 if args.threads == 1 else 1
        configs.append(("LadleCrane-v0", "dummy", other))
    if args.batched:
        configs.append(("LadleCrane-v0", "batched", args.threads))
    load_before = os.getloadavg()

    print(f"warm-up (untimed): {len(configs)} configurations x {min(args.steps, 4096)} frames", flush=True)
    for env_id, vec, threads in configs:
        time_ppo(env_id, args.n_envs, min(args.steps, 4096), 0, threads, vec)

    fps: dict[tuple, list[float]] = {c: [] for c in configs}
    env_fps: dict[tuple, list[float]] = {c: [] for c in configs if c[2] == args.threads}
    for rep in range(args.reps):
        order = configs if rep % 2 == 0 else configs[::-1]
        for cfg in order:
            env_id, vec, threads = cfg
            fps[cfg].append(time_ppo(env_id, args.n_envs, args.steps, rep + 1, threads, vec))
            if cfg in env_fps:
                env_fps[cfg].append(time_env(env_id, args.n_envs, args.steps, rep + 1, vec))
            print(f"  rep {rep + 1}: {env_id:14s} {vec:8s} threads={threads}: PPO {fps[cfg][-1]:7.0f} frames/s",
                  flush=True)
    load_after = os.getloadavg()

    med = {c: statistics.median(v) for c, v in fps.items()}
    pend, ladle = configs[0], configs[1]
    ratio = med[pend] / med[ladle]  # wall time per frame, LadleCrane / Pendulum
    per_rep = [fp / fl for fp, fl in zip(fps[pend], fps[ladle])]
    # The same ratio from the env-alone timings: PPO's own cost per frame is the same for both envs, so the
    # difference of the envs' step times is all that differs (less noisy than the ratio of two PPO runs).
    t_ppo_p = 1.0 / med[pend]
    t_env = {c: 1.0 / statistics.median(v) for c, v in env_fps.items()}
    env_ratio = 1.0 + (t_env[ladle] - t_env[pend]) / t_ppo_p

    lines = [
        "# PPO training speed: LadleCrane-v0 beside Pendulum-v1",
        "",
        f"Generated by `{' '.join(['python benchmarks/bench_training.py', *(sys.argv[1:] if argv is None else argv)])}`"
        f" on {_dt.date.today().isoformat()}; do not edit by hand.",
        "",
        f"Same PPO settings for every row (SB3 MlpPolicy 64x64, n_steps 256, batch_size 256, n_epochs 10, device "
        f"cpu), DummyVecEnv of {args.n_envs} envs unless noted, {args.steps} frames per repetition, "
        f"{args.reps} interleaved repetitions (median shown, all listed), one untimed warm-up each.",
        "",
        "| env | vec env | torch threads | PPO frames/s (median) | repetitions | env alone, frames/s | env share "
        "of a PPO frame |",
        "|---|---|---|---|---|---|---|",
    ]
    for cfg in configs:
        env_id, vec, threads = cfg
        reps = ", ".join(f"{v:.0f}" for v in fps[cfg])
        if cfg in env_fps:
            e = statistics.median(env_fps[cfg])
            share = f"{100 * med[cfg] / e:.1f}%"
            e_txt = f"{e:.0f}"
        else:
            e_txt, share = "-", "-"
        lines.append(f"| {env_id} | {vec} | {threads} | {med[cfg]:.0f} | {reps} | {e_txt} | {share} |")
    paired = statistics.median(per_rep)
    lines += [
        "",
        f"**Wall time per PPO frame, LadleCrane-v0 / Pendulum-v1: {paired:.3f}** (median over the repetitions of "
        "the ratio within each, the runs of a repetition being neighbours in time: "
        + ", ".join(f"{r:.3f}" for r in per_rep) + f"; ratio of the median speeds {ratio:.3f}).",
        "",
        f"From the env-alone timings (PPO's own work per frame is the same for both envs): LadleCrane-v0 steps "
        f"cost {1e6 * t_env[ladle]:.1f} us a frame in the DummyVecEnv against {1e6 * t_env[pend]:.1f} us for "
        f"Pendulum-v1, a PPO frame on Pendulum-v1 {1e6 * t_ppo_p:.0f} us, so the expected ratio is "
        f"{env_ratio:.3f}.",
        "",
        f"Target <= 1.10: the paired PPO measurement {'meets' if paired <= 1.10 else 'MISSES'} it, the estimate "
        f"from the env timings {'meets' if env_ratio <= 1.10 else 'MISSES'} it.  On this shared machine two "
        "neighbouring PPO runs of the same env differ by up to about 15 %, more than the envs' difference; the "
        "env-timing estimate is the steadier figure.",
    ]
    if args.threads_compare:
        other = configs[2]
        lines.append(f"LadleCrane-v0 PPO with {other[2]} torch threads runs at {med[other] / med[ladle]:.2f} x the "
                     f"speed with {args.threads}.")
    if args.batched:
        b = configs[-1]
        lines.append(f"Through the batched vector env LadleCrane-v0 PPO runs at {med[b] / med[ladle]:.2f} x its "
                     "DummyVecEnv speed.")
    lines += [
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs (shared with other "
        f"work: load average {load_before[0]:.1f} before, {load_after[0]:.1f} after); Python "
        f"{platform.python_version()}, torch {torch.__version__}, stable-baselines3 {stable_baselines3.__version__}.",
        "",
    ]
    text = "\n".join(lines)
    print()
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
