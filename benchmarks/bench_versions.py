"""This checkout's speed against an earlier commit's, measured side by side in one run.

    python benchmarks/bench_versions.py --baseline 46c47ce          # prints the table
    python benchmarks/bench_versions.py --baseline HEAD~3 --rounds 5
    python benchmarks/bench_versions.py --baseline 46c47ce --rounds 5 --seconds 3 --update-readme   # README block

The baseline commit is checked out into a temporary git worktree; then, round after round, one fresh process per
version measures (in the same harness, interleaved, so that the machine's load falls on both alike):

* the time of one ``LadleCraneEnv.step`` without gymnasium's wrappers (best of 5);
* LadleCrane-v0 steps/s and Pendulum-v1 steps/s, and their ratio (single env, random actions, reset on episode end);
* LadleCrane-v0's vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``) env-steps/s at
  B = 1024;
* PPO (Stable-Baselines3, 8 envs in a DummyVecEnv, n_steps 256) frames/s on LadleCrane-v0 and on Pendulum-v1, and
  their ratio.

Machines shared with other work also differ from core to core and from minute to minute (seen here: the same code
at 11 us and at 20 us per step in consecutive processes), so the single env's step is also compared within ONE
process: the baseline's ``crane_env`` is copied under the name ``crane_env_baseline`` and both envs step in
alternating bursts (40 pairs); the median of the per-pair ratios is printed.

It prints the median of each figure per version and the new/baseline ratio; ``--update-readme`` also writes the
table into README.md's block ``bench_versions``.  Nothing else is written.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from crane_env.docblocks import update_readme_block

ROOT = Path(__file__).resolve().parents[1]

MEASURE = r'''
import json, sys, time
import numpy as np, gymnasium as gym, torch
import crane_env
torch.set_num_threads(1)
seconds = float(sys.argv[1])

def env_rate(env_id):
    env = gym.make(env_id)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (4096,) + env.action_space.shape).astype(np.float32)
    env.reset(seed=0)
    for k in range(200):
        _, _, te, tr, _ = env.step(acts[k])
        if te or tr:
            env.reset()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for k in range(512):
            _, _, te, tr, _ = env.step(acts[(n + k) % 4096])
            if te or tr:
                env.reset()
        n += 512
    return n / (time.perf_counter() - t0)

def unwrapped_step_us():
    """Best-of-5 wall time of LadleCraneEnv.step itself (no gymnasium wrappers) [us]."""
    env = gym.make("LadleCrane-v0").unwrapped
    env.reset(seed=0)
    a = np.array([0.3], dtype=np.float32)
    def run(n):
        for k in range(n):
            _, _, te, tr, _ = env.step(a if k % 200 < 100 else -a)
            if te or tr:
                env.reset()
    run(2000)
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        run(5000)
        best = min(best, (time.perf_counter() - t0) / 5000)
    return best * 1e6

def vector_rate(b=1024):
    venv = gym.make_vec("LadleCrane-v0", num_envs=b, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    a = np.random.default_rng(0).uniform(-1, 1, (b, 1)).astype(np.float32)
    for _ in range(20):
        venv.step(a)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(10):
            venv.step(a)
        n += 10 * b
    return n / (time.perf_counter() - t0)

def ppo_rate(env_id):
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    venv = make_vec_env(env_id, n_envs=8, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=4, seed=0, device="cpu", verbose=0)
    model.learn(2048)
    t0 = time.perf_counter()
    model.learn(8192, reset_num_timesteps=False)
    return 8192 / (time.perf_counter() - t0)

out = {"step_us": unwrapped_step_us(), "crane": env_rate("LadleCrane-v0"), "pendulum": env_rate("Pendulum-v1"), "vector_1024": vector_rate(),
       "ppo_crane": ppo_rate("LadleCrane-v0"), "ppo_pendulum": ppo_rate("Pendulum-v1")}
out["env_ratio"] = out["crane"] / out["pendulum"]
out["ppo_ratio"] = out["ppo_crane"] / out["ppo_pendulum"]
print(json.dumps(out))
'''

IN_PROCESS = r'''
import json, time
import numpy as np
import crane_env_baseline  # the copied baseline package (on PYTHONPATH)
import crane_env
envs = {"baseline": crane_env_baseline.LadleCraneEnv(), "this": crane_env.LadleCraneEnv()}
a = np.array([0.3], dtype=np.float32)
def burst(env, n):
    t0 = time.perf_counter()
    for k in range(n):
        _, _, te, tr, _ = env.step(a if k % 200 < 100 else -a)
        if te or tr:
            env.reset()
    return (time.perf_counter() - t0) / n
for e in envs.values():
    e.reset(seed=0)
    burst(e, 3000)
times = {k: [] for k in envs}
for r in range(40):
    for k in (("baseline", "this") if r % 2 == 0 else ("this", "baseline")):
        times[k].append(burst(envs[k], 2000))
ratios = [t / b for t, b in zip(times["this"], times["baseline"])]
print(json.dumps({"baseline_us": min(times["baseline"]) * 1e6, "this_us": min(times["this"]) * 1e6,
                  "ratio": float(np.median(ratios))}))
'''

FIGURES = (("step_us", "LadleCraneEnv.step (unwrapped), best of 5 [us]", "{:.2f}"),
           ("crane", "LadleCrane-v0 steps/s", "{:,.0f}"), ("pendulum", "Pendulum-v1 steps/s", "{:,.0f}"),
           ("env_ratio", "ratio LadleCrane / Pendulum", "{:.3f}"),
           ("vector_1024", "vector env env-steps/s, B = 1024", "{:,.0f}"),
           ("ppo_crane", "PPO frames/s, LadleCrane-v0", "{:,.0f}"), ("ppo_pendulum", "PPO frames/s, Pendulum-v1", "{:,.0f}"),
           ("ppo_ratio", "PPO ratio LadleCrane / Pendulum", "{:.3f}"))


def _measure(tree: Path, seconds: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    res = subprocess.run([sys.executable, "-c", MEASURE, str(seconds)], cwd=tree, env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def _in_process(base: Path, tmp: Path) -> dict | None:
    """The single env's step, baseline and this checkout in one process (None if the baseline's package cannot
    be imported under another name, e.g. because it imports itself by absolute name)."""
    folder = tmp / "copied"
    shutil.copytree(base / "crane_env", folder / "crane_env_baseline", ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, PYTHONPATH=f"{folder}{os.pathsep}{ROOT}", OMP_NUM_THREADS="1")
    res = subprocess.run([sys.executable, "-c", IN_PROCESS], cwd=tmp, env=env, capture_output=True, text=True)
    if res.returncode != 0:
        print(f"in-process comparison not possible: {res.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
        return None
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--baseline", required=True, help="the commit to compare against (e.g. 46c47ce, HEAD~3)")
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    p.add_argument("--seconds", type=float, default=2.0, help="length of each env timing [s] (default 2)")
    p.add_argument("--update-readme", action="store_true", help="write the table into README.md's block")
    args = p.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="ladlecrane-baseline-") as tmp:
        base = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(base), args.baseline],
                       check=True)
        try:
            runs: dict[str, list[dict]] = {"baseline": [], "this checkout": []}
            for _ in range(max(1, args.rounds)):
                runs["baseline"].append(_measure(base, args.seconds))
                runs["this checkout"].append(_measure(ROOT, args.seconds))
            same = _in_process(base, Path(tmp))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                         text=True).stdout.strip()
    lines = [f"Baseline {args.baseline} against this checkout ({rev}), medians of {args.rounds} interleaved rounds "
             f"(`python benchmarks/bench_versions.py --baseline {args.baseline} --rounds {args.rounds} --seconds "
             f"{args.seconds:g}`):", "", "| figure | baseline | this checkout | this / baseline |", "|---|---|---|---|"]
    for key, label, fmt in FIGURES:
        a = statistics.median(r[key] for r in runs["baseline"])
        b = statistics.median(r[key] for r in runs["this checkout"])
        lines.append(f"| {label} | {fmt.format(a)} | {fmt.format(b)} | {b / a:.3f} |")
    if same is not None:
        lines += ["", f"In one process, alternating bursts (40 pairs): `LadleCraneEnv.step` {same['baseline_us']:.2f} us "
                  f"(baseline, best) vs {same['this_us']:.2f} us (this checkout, best); median ratio this / baseline "
                  f"{same['ratio']:.3f}."]
    text = "\n".join(lines)
    print(text)
    if args.update_readme and update_readme_block("bench_versions", text):
        print("updated README.md block bench_versions", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
