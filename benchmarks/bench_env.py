"""Speed of LadleCrane-v0 and of simulate(), measured side by side in one run.

1. Environment steps per second through ``gymnasium.make``: LadleCrane-v0 next to gymnasium's Pendulum-v1 in the
   same harness (actions pre-sampled from a seeded generator, not ``action_space.sample()`` in the loop; reset on
   episode end; the repetitions of the two environments interleaved; the median reported, and the ratio).
2. ``simulate()`` of the paper's 25-s scenario, ``TrapezoidalProfile(2.25, 26.25, 1.2, 5.0)``, t_end = 25 s,
   dt = 1 ms, numba kernels already loaded: wall time and simulated seconds per wall second.
3. First-call cost: a fresh ``python -c "import crane_env; simulate(...)"`` subprocess with numba's on-disk cache
   warm, and with it dropped (``NUMBA_CACHE_DIR`` pointed at an empty temporary directory, so numba compiles
   anew); the same for a first ``gymnasium.make("LadleCrane-v0")`` + reset + step.

Targets (issue 2): LadleCrane-v0 / Pendulum-v1 >= 1.0; simulate() of the scenario < 0.5 s.

Prints the report (with the date, nproc and the versions); writes it only where asked.

    .venv/bin/python benchmarks/bench_env.py --output docs/benchmarks.md --update-readme   # the committed figures
    .venv/bin/python benchmarks/bench_env.py --quick      # fewer repetitions, print only
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numba
import numpy as np

import crane_env  # noqa: F401  (registers LadleCrane-v0)
from crane_env import CraneParams, TrapezoidalProfile, simulate
from crane_env.docblocks import update_readme_block

ENV_IDS = ("Pendulum-v1", "LadleCrane-v0")
SCENARIO = dict(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)
T_END, DT = 25.0, 1e-3
RATIO_TARGET, SIMULATE_TARGET = 1.0, 0.5

CHILD_SIMULATE = f"""
import json, time
t0 = time.perf_counter()
import crane_env
from crane_env import CraneParams, TrapezoidalProfile, simulate
from crane_env.physics.equations import work_size
t1 = time.perf_counter()
work_size(5)  # a trivial cached kernel: numba's one-off start-up (LLVM and target initialisation)
t2 = time.perf_counter()
simulate(CraneParams(), TrapezoidalProfile(**{SCENARIO!r}), t_end={T_END!r}, dt={DT!r})
t3 = time.perf_counter()
simulate(CraneParams(), TrapezoidalProfile(**{SCENARIO!r}), t_end={T_END!r}, dt={DT!r})
t4 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "startup": t2 - t1, "first": t3 - t2, "second": t4 - t3}}))
"""

CHILD_ENV = """
import json, time
t0 = time.perf_counter()
import gymnasium as gym
import numpy as np
import crane_env
from crane_env.physics.equations import work_size
t1 = time.perf_counter()
work_size(5)  # numba's one-off start-up
t2 = time.perf_counter()
env = gym.make("LadleCrane-v0")
env.reset(seed=0)
env.step(np.array([0.5], dtype=np.float32))
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "startup": t2 - t1, "first": t3 - t2}))
"""


def env_steps_per_second(env, actions) -> float:
    """Steps per second of ``env`` over the pre-sampled ``actions`` (reset on episode end)."""
    step = env.step
    reset = env.reset
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        if terminated or truncated:
            reset()
    return len(actions) / (time.perf_counter() - t0)


def bench_envs(n_steps: int, reps: int) -> dict[str, list[float]]:
    envs, actions = {}, {}
    for k, env_id in enumerate(ENV_IDS):
        env = gym.make(env_id)
        env.reset(seed=k)
        space = env.action_space
        rng = np.random.default_rng(1000 + k)
        actions[env_id] = rng.uniform(space.low, space.high, size=(n_steps, *space.shape)).astype(space.dtype)
        env_steps_per_second(env, actions[env_id][:2000])  # warm-up: kernels loaded, caches filled
        envs[env_id] = env
    results = {env_id: [] for env_id in ENV_IDS}
    for _ in range(reps):  # interleaved, so that machine-load drifts hit both alike
        for env_id in ENV_IDS:
            envs[env_id].reset(seed=0)
            results[env_id].append(env_steps_per_second(envs[env_id], actions[env_id]))
    for env in envs.values():
        env.close()
    return results


def bench_simulate(reps: int) -> list[float]:
    params, profile = CraneParams(), TrapezoidalProfile(**SCENARIO)
    simulate(params, profile, t_end=T_END, dt=DT)  # loads (or compiles) the kernel
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        simulate(params, profile, t_end=T_END, dt=DT)
        times.append(time.perf_counter() - t0)
    return times


def run_child(code: str, cache_dir: str | None) -> dict[str, float]:
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["wall"] = wall
    return result


def bench_first_call(code: str, reps_warm: int, reps_cold: int) -> dict[str, list[dict[str, float]]]:
    run_child(code, None)  # make sure the package cache is warm
    warm = [run_child(code, None) for _ in range(reps_warm)]
    cold = []
    for _ in range(reps_cold):
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as d:
            cold.append(run_child(code, d))
    return {"warm": warm, "cold": cold}


def med(values) -> float:
    return statistics.median(values)


def machine_lines() -> list[str]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return [
        f"- date: {datetime.datetime.now().isoformat(timespec='seconds')}",
        f"- machine: {os.cpu_count()} logical CPUs (nproc {len(os.sched_getaffinity(0))}), {cpu}, "
        f"{platform.system()} {platform.release()}",
        f"- python {sys.version.split()[0]}, numpy {np.__version__}, numba {numba.__version__}, "
        f"gymnasium {gym.__version__}",
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="env steps per repetition")
    ap.add_argument("--reps", type=int, default=7, help="repetitions of each env and of simulate()")
    ap.add_argument("--subprocess-reps", type=int, default=3, help="fresh-process runs (warm and cold cache)")
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    ap.add_argument("--output", type=Path, default=None, help="write the report here too (e.g. docs/benchmarks.md)")
    ap.add_argument("--update-readme", action="store_true", help="write the summary into README.md's block bench_env")
    args = ap.parse_args(argv)
    if args.quick:
        args.steps, args.reps, args.subprocess_reps = 5000, 3, 1

    envs = bench_envs(args.steps, args.reps)
    sims = bench_simulate(args.reps)
    first_sim = bench_first_call(CHILD_SIMULATE, args.subprocess_reps, args.subprocess_reps)
    first_env = bench_first_call(CHILD_ENV, args.subprocess_reps, max(1, args.subprocess_reps - 1))

    pend, crane = envs["Pendulum-v1"], envs["LadleCrane-v0"]
    ratio = med(crane) / med(pend)
    rep_ratios = [c / p for c, p in zip(crane, pend)]
    sim_wall = med(sims)
    startup_warm = med([r["startup"] for r in first_sim["warm"]])
    first_warm = med([r["first"] for r in first_sim["warm"]])
    first_cold = med([r["first"] for r in first_sim["cold"]])

    lines = ["# Benchmarks", "",
             "Generated by `benchmarks/bench_env.py` (do not edit by hand; rerun it: `python benchmarks/bench_env.py "
             "--output docs/benchmarks.md`). Figures on a shared machine are "
             "noisy; the ratio is measured side by side, interleaved, in one run.", ""]
    lines += machine_lines()
    lines += [
        "",
        f"## Environment steps per second (through gymnasium.make; {args.steps} pre-sampled random actions per "
        f"repetition, reset on episode end, {args.reps} interleaved repetitions)",
        "",
        "| environment | median steps/s | min | max |",
        "|---|---|---|---|",
    ]
    for env_id in ENV_IDS:
        v = envs[env_id]
        lines.append(f"| {env_id} | {med(v):,.0f} | {min(v):,.0f} | {max(v):,.0f} |")
    lines += [
        "",
        f"Ratio LadleCrane-v0 / Pendulum-v1 (medians): **{ratio:.2f}** (per-repetition ratios "
        f"{min(rep_ratios):.2f} .. {max(rep_ratios):.2f}; target >= {RATIO_TARGET:g}: "
        f"{'met' if ratio >= RATIO_TARGET else 'NOT met'}). One LadleCrane-v0 step is a 0.1-s control period of "
        "5 Newmark substeps (physics_dt = 0.02 s) of the coupled 7-coordinate model with a Newton solve each.",
        "",
        f"## simulate() of the paper's 25-s scenario (TrapezoidalProfile(2.25, 26.25, 1.2, 5.0), t_end = {T_END:g} s, "
        f"dt = {DT:g} s, {int(round(T_END / DT))} Newmark steps; kernels loaded; {args.reps} repetitions)",
        "",
        "| median wall time | min | max | simulated s per wall s |",
        "|---|---|---|---|",
        f"| {sim_wall * 1e3:.1f} ms | {min(sims) * 1e3:.1f} ms | {max(sims) * 1e3:.1f} ms | "
        f"{T_END / sim_wall:,.0f} |",
        "",
        f"Target < {SIMULATE_TARGET:g} s: {'met' if sim_wall < SIMULATE_TARGET else 'NOT met'}.",
        "",
        "## First-call cost (fresh Python processes; median of the runs)",
        "",
        "Warm: numba's on-disk cache (crane_env/physics/__pycache__, crane_env/envs/__pycache__) holds the compiled kernels. Cold: `NUMBA_CACHE_DIR` "
        "points at an empty temporary directory, so the kernels are compiled anew (what a first run after "
        "installing or after a change of the kernel sources costs; the cache is then written). 'numba start-up' "
        "is the first call of a trivial cached kernel (`crane_env.physics.equations.work_size`): numba's one-off "
        "initialisation in a process, paid by whichever kernel is called first; 'first call' comes after it.",
        "",
        "| process | cache | runs | process wall time | import | numba start-up | first call | second call |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, res in (("`import crane_env; simulate(...)` (25-s scenario)", first_sim),
                      ("`gym.make('LadleCrane-v0')`, reset, one step", first_env)):
        for cache in ("warm", "cold"):
            runs = res[cache]
            second = (f"{med([r['second'] for r in runs]) * 1e3:.1f} ms" if "second" in runs[0] else "-")
            lines.append(f"| {name} | {cache} | {len(runs)} | {med([r['wall'] for r in runs]):.2f} s | "
                         f"{med([r['import'] for r in runs]):.2f} s | {med([r['startup'] for r in runs]):.3f} s | "
                         f"{med([r['first'] for r in runs]):.3f} s | "
                         f"{second} |")
    lines += [
        "",
        "## Summary",
        "",
        f"- LadleCrane-v0: {med(crane):,.0f} steps/s vs Pendulum-v1 {med(pend):,.0f} steps/s in the same harness "
        f"(ratio {ratio:.2f}).",
        f"- simulate(), 25-s paper scenario at dt = 1 ms: {sim_wall * 1e3:.0f} ms ({T_END / sim_wall:,.0f} simulated "
        f"s per wall s); in a fresh process, numba's start-up {startup_warm:.2f} s plus a first call of "
        f"{first_warm:.3f} s with the cache warm ({startup_warm + first_warm:.2f} s in all; target < "
        f"{SIMULATE_TARGET:g} s: {'met' if startup_warm + first_warm < SIMULATE_TARGET else 'NOT met'}), "
        f"{first_cold:.1f} s compiling from scratch.",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.output is not None:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text)
        print(f"wrote {args.output}", file=sys.stderr)
    if args.update_readme:
        summary = text.split("## Summary", 1)[1]
        if update_readme_block("bench_env", summary + "\n(from `benchmarks/bench_env.py`, full report in "
                               "[docs/benchmarks.md](docs/benchmarks.md))"):
            print("updated README.md block bench_env", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
