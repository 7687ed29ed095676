"""Speed of LadleCrane-v0, LadleCraneField-v0 and simulate(), measured side by side in one run.

1. Environment steps per second through ``gymnasium.make``: LadleCrane-v0 and LadleCraneField-v0 (the field
   conditions: hoisting, drive dead time and lag, sensors, knocks) next to gymnasium's Pendulum-v1 in the same
   harness (actions pre-sampled from a seeded generator, not ``action_space.sample()`` in the loop; reset on
   episode end; the repetitions of the environments interleaved; the medians reported, and their ratios).
2. ``simulate()`` of the paper's 25-s scenario, ``TrapezoidalProfile(2.25, 26.25, 1.2, 5.0)``, t_end = 25 s,
   dt = 1 ms, numba kernels already loaded: wall time and simulated seconds per wall second; the same move with
   hoisting (``hoist=TrapezoidalProfile(5.7, 9.7, 0.3, 1.0)``: 4 m of rope paid out at 0.3 m/s from t = 0), with
   a knock on the payload (``payload_force``: 1000 N s over 0.2 s from t = 5 s) and with both, interleaved with
   the plain move, medians and their ratios to it; and the Python-side sampling of the hoist profile and of the
   force callable (``hoist_grid`` / ``force_grid``) alone.
3. First-call cost: a fresh ``python -c "import crane_env; simulate(...)"`` subprocess with numba's on-disk cache
   warm, and with it dropped (``NUMBA_CACHE_DIR`` pointed at an empty temporary directory, so numba compiles
   anew); the same for a first ``gymnasium.make("LadleCrane-v0")`` + reset + step.

Targets (issue 2): LadleCrane-v0 / Pendulum-v1 >= 1.0; simulate() of the scenario < 0.5 s.  Field conditions:
LadleCraneField-v0 / Pendulum-v1 >= 0.8; simulate() with the hoist <= 1.5 x without.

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
from crane_env.physics.simulate import force_grid, hoist_grid, trolley_grid

ENV_IDS = ("Pendulum-v1", "LadleCrane-v0", "LadleCraneField-v0")
REFERENCE_ENV = "Pendulum-v1"
#: Steps/s of each env over Pendulum-v1's, at least.
RATIO_TARGETS = {"LadleCrane-v0": 1.0, "LadleCraneField-v0": 0.8}
SCENARIO = dict(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)
T_END, DT = 25.0, 1e-3
SIMULATE_TARGET = 0.5
#: The hoist of the field-conditions target: the rope (Table 1: 5.7 m) paid out to 9.7 m at 0.3 m/s, 1-s ramps.
HOIST = dict(start=5.7, end=9.7, v_max=0.3, accel_time=1.0)
#: A knock on the payload: impulse J [N s] spread over KNOCK_DURATION [s] from KNOCK_TIME [s].
KNOCK_TIME, KNOCK_DURATION, KNOCK_IMPULSE = 5.0, 0.2, 1000.0
#: simulate() with the hoist at most this many times its time without.
HOIST_COST_TARGET = 1.5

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


def knock_force(t: float) -> float:
    """The knock's horizontal force on the payload [N] at time t [s] (``simulate``'s ``payload_force``)."""
    return KNOCK_IMPULSE / KNOCK_DURATION if KNOCK_TIME <= t < KNOCK_TIME + KNOCK_DURATION else 0.0


#: The simulate() variants of the scenario: label -> keyword arguments.
SIMULATE_CASES = {
    "nominal move": {},
    "with hoist": {"hoist": TrapezoidalProfile(**HOIST)},
    "with payload_force (knock)": {"payload_force": knock_force},
    "with hoist and payload_force": {"hoist": TrapezoidalProfile(**HOIST), "payload_force": knock_force},
}


def bench_simulate(reps: int) -> dict[str, list[float]]:
    """Wall times [s] of simulate() of the scenario in each of SIMULATE_CASES, interleaved, kernels loaded."""
    params, profile = CraneParams(), TrapezoidalProfile(**SCENARIO)
    for kwargs in SIMULATE_CASES.values():  # loads (or compiles) the kernel, warms the caches
        simulate(params, profile, t_end=T_END, dt=DT, **kwargs)
    times = {name: [] for name in SIMULATE_CASES}
    for _ in range(reps):
        for name, kwargs in SIMULATE_CASES.items():
            t0 = time.perf_counter()
            simulate(params, profile, t_end=T_END, dt=DT, **kwargs)
            times[name].append(time.perf_counter() - t0)
    return times


def bench_grids(reps: int) -> dict[str, float]:
    """Median wall times [s] of the Python-side sampling that simulate() does before its kernel: the trolley
    grid, the hoist profile (``hoist_grid``) and the force callable (``force_grid``) on the scenario's grid."""
    params, profile, hoist = CraneParams(), TrapezoidalProfile(**SCENARIO), TrapezoidalProfile(**HOIST)
    t = trolley_grid(profile, T_END, DT)[0]
    parts = {"trolley grid (trolley_grid)": lambda: trolley_grid(profile, T_END, DT),
             "hoist profile (hoist_grid)": lambda: hoist_grid(params, hoist, t, DT),
             "payload_force callable (force_grid)": lambda: force_grid(params, knock_force, t)}
    out = {}
    for name, fn in parts.items():
        fn()
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        out[name] = med(times)
    return out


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
    sim_cases = bench_simulate(args.reps)
    grids = bench_grids(args.reps)
    sims = sim_cases["nominal move"]
    first_sim = bench_first_call(CHILD_SIMULATE, args.subprocess_reps, args.subprocess_reps)
    first_env = bench_first_call(CHILD_ENV, args.subprocess_reps, max(1, args.subprocess_reps - 1))

    pend, crane, field = envs[REFERENCE_ENV], envs["LadleCrane-v0"], envs["LadleCraneField-v0"]
    ratios = {env_id: med(envs[env_id]) / med(pend) for env_id in RATIO_TARGETS}
    rep_ratios = {env_id: [c / p for c, p in zip(envs[env_id], pend)] for env_id in RATIO_TARGETS}
    ratio = ratios["LadleCrane-v0"]
    field_ratio = ratios["LadleCraneField-v0"]
    sim_wall = med(sims)
    sim_med = {name: med(v) for name, v in sim_cases.items()}
    sim_ratio = {name: v / sim_wall for name, v in sim_med.items()}
    # per-repetition ratios (the cases of a repetition ran back to back)
    sim_rep_ratio = {name: [a / b for a, b in zip(v, sims)] for name, v in sim_cases.items()}
    hoist_ratio = sim_ratio["with hoist"]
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
        "| environment | median steps/s | min | max | / Pendulum-v1 (medians) | per-repetition ratios | target |",
        "|---|---|---|---|---|---|---|",
    ]
    for env_id in ENV_IDS:
        v = envs[env_id]
        if env_id in RATIO_TARGETS:
            r, target = ratios[env_id], RATIO_TARGETS[env_id]
            cells = (f"**{r:.2f}**", f"{min(rep_ratios[env_id]):.2f} .. {max(rep_ratios[env_id]):.2f}",
                     f">= {target:g}: {'met' if r >= target else 'NOT met'}")
        else:
            cells = ("1", "-", "-")
        lines.append(f"| {env_id} | {med(v):,.0f} | {min(v):,.0f} | {max(v):,.0f} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"LadleCraneField-v0 / LadleCrane-v0 (medians): {med(field) / med(crane):.2f}. One LadleCrane-v0 step is a "
        "0.1-s control period of 5 Newmark substeps (physics_dt = 0.02 s) of the coupled 7-coordinate model with a "
        "Newton solve each. A LadleCraneField-v0 step adds, in the same compiled kernel, the drive's dead time and "
        "first-order lag, the automatic hoist move (the pendulum length changing), the knocks on the payload and "
        "the sensors (history, latency, sample periods, Gaussian noise); its episodes are drawn from wider ranges "
        "(start, target, rope, payload mass) and run up to 1200 steps.",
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
        f"### The same move with hoisting and a payload force ({args.reps} interleaved repetitions; median wall "
        "time, and its ratio to the plain move)",
        "",
        f"Hoist: `hoist=TrapezoidalProfile({HOIST['start']:g}, {HOIST['end']:g}, {HOIST['v_max']:g}, "
        f"{HOIST['accel_time']:g})` (the rope paid out from 5.7 m to 9.7 m over the first "
        f"{(HOIST['end'] - HOIST['start']) / HOIST['v_max'] + HOIST['accel_time']:.1f} s). Payload force: "
        f"`payload_force=knock_force`, a Python function giving {KNOCK_IMPULSE / KNOCK_DURATION:g} N over "
        f"[{KNOCK_TIME:g}, {KNOCK_TIME + KNOCK_DURATION:g}) s and 0 otherwise (a {KNOCK_IMPULSE:g}-N s knock).",
        "",
        "| simulate() of the scenario | median wall time | min | max | / nominal move | per-repetition ratios |",
        "|---|---|---|---|---|---|",
    ]
    for name, v in sim_cases.items():
        rr = sim_rep_ratio[name]
        lines.append(f"| {name} | {sim_med[name] * 1e3:.1f} ms | {min(v) * 1e3:.1f} ms | {max(v) * 1e3:.1f} ms | "
                     f"**{sim_ratio[name]:.2f}** | {min(rr):.2f} .. {max(rr):.2f} |")
    lines += [
        "",
        f"Target: hoisting costs simulate() <= {HOIST_COST_TARGET:g}x: "
        f"{'met' if hoist_ratio <= HOIST_COST_TARGET else 'NOT met'} ({hoist_ratio:.2f}x).",
        "",
        "Python-side sampling on the scenario's grid before the kernel runs (medians; part of the times above):",
        "",
        "| part of simulate() | median wall time |",
        "|---|---|",
    ]
    lines += [f"| {name} | {v * 1e3:.2f} ms |" for name, v in grids.items()]
    lines += [
        "",
        f"The hoist profile is sampled as arrays (vectorised); `payload_force` is a Python callable called once per "
        f"time step ({int(round(T_END / DT)) + 1} calls): {grids['payload_force callable (force_grid)'] * 1e3:.1f} ms "
        f"of the {(sim_med['with payload_force (knock)'] - sim_wall) * 1e3:.1f} ms a payload force adds to the "
        "median.",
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
        f"- LadleCraneField-v0 (field conditions): {med(field):,.0f} steps/s, {field_ratio:.2f} x Pendulum-v1 "
        f"(target >= {RATIO_TARGETS['LadleCraneField-v0']:g}: "
        f"{'met' if field_ratio >= RATIO_TARGETS['LadleCraneField-v0'] else 'NOT met'}), "
        f"{med(field) / med(crane):.2f} x LadleCrane-v0.",
        f"- simulate() with hoisting ({HOIST['start']:g} m to {HOIST['end']:g} m at {HOIST['v_max']:g} m/s): "
        f"{sim_med['with hoist'] * 1e3:.0f} ms, {hoist_ratio:.2f} x the plain move (target <= "
        f"{HOIST_COST_TARGET:g}: {'met' if hoist_ratio <= HOIST_COST_TARGET else 'NOT met'}); with a payload force "
        f"(a Python callable) {sim_ratio['with payload_force (knock)']:.2f} x, with both "
        f"{sim_ratio['with hoist and payload_force']:.2f} x.",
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
