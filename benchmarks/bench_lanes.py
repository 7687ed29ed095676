"""The Newmark substep with the batch innermost (crane_env.physics.lanes) beside today's per-crane substep
(equations.newmark_substep in a loop over the cranes), in one run: ns per env-substep at B = 256, 1024, 4096, the
lanes serial and threaded (1 and 2 threads), with the C library's sine/cosine (bit for bit the scalar code) and
with the inline ``trig.sin_cos``; and how much of each compiled loop is packed SIMD (counts of packed vs scalar
double-precision instructions in its assembly).  Prints everything; writes docs/lanes.md only when asked.

    .venv/bin/python benchmarks/bench_lanes.py                  # print only
    .venv/bin/python benchmarks/bench_lanes.py --out docs/lanes.md   # the committed figures
    .venv/bin/python benchmarks/bench_lanes.py --quick          # shorter timings

Same cranes, same inputs (lanes.sample_cranes: mixed linear/nonlinear swing, with and without cabin, half of
them hoisting, a force on the payload), 20 substeps per timed call, best of ``--repeats``; the machine is shared,
so the ratios measured side by side are the figures to read.
"""

from __future__ import annotations

import argparse
import collections
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from crane_env.physics import lanes

BATCHES = (256, 1024, 4096)
NEWMARK = (0.02, 0.25, 0.5, 1e-10, 25)
N_MODES = 5


def instruction_mix(dispatcher) -> tuple[int, int]:
    """(packed, scalar) double-precision arithmetic/move instructions in the compiled code of ``dispatcher``
    (compiled afresh from its Python source for its signatures: numba shows no assembly for cached code)."""
    if not dispatcher.signatures:
        raise RuntimeError(f"instruction_mix: {dispatcher.py_func.__name__} has not been compiled in this process "
                           "(call it once first: compile_callees)")
    options = {k: v for k, v in dispatcher.targetoptions.items() if k not in ("cache", "nopython")}
    fresh = numba.njit(**options)(dispatcher.py_func)
    for sig in dispatcher.signatures:
        fresh.compile(sig)
    asm = "\n".join(fresh.inspect_asm(sig) for sig in fresh.signatures)
    ops = collections.Counter(m.group(1) for m in re.finditer(r"^\s+(v\w+)\s", asm, re.M))
    packed = sum(v for k, v in ops.items() if k.endswith("pd"))
    scalar = sum(v for k, v in ops.items() if k.endswith("sd"))
    return packed, scalar


_REMARKS_CHILD = r"""
import llvmlite.binding as llvm
llvm.set_option("", "-pass-remarks=loop-vectorize")
llvm.set_option("", "-pass-remarks-missed=loop-vectorize")
import numba
from crane_env.physics import lanes
for name in ("_mode_values_chunk", "_residual_and_solve", "initial_acceleration_chunk", "newmark_substep_chunk"):
    setattr(lanes, name, numba.njit(error_model="numpy", debug=True)(getattr(lanes, name).py_func))
chunks = lanes.chunk_arrays(4, 5)
fresh = numba.njit(error_model="numpy", debug=True)(lanes._run_serial.py_func)
fresh(chunks[0], chunks[1], 5, 4, 0.02, 0.25, 0.5, 1e-10, 25, 1, True, True)
"""


def compile_callees() -> None:
    """Call the functions the instruction mix reads that only compiled code calls (the lanes' solve functions,
    the chunk step): loaded with their callers from numba's cache, they have no signatures in this process until
    called once, with the argument types their callers give them (arrays, int64 offsets and counts, float
    coefficients, a bool; zeroed chunks: the numbers do not matter here)."""
    from crane_env.envs import kernel
    from crane_env.envs.vector_env import LadleCraneVectorEnv

    scalars, modes = (a.reshape(-1) for a in lanes.chunk_arrays(lanes.LANES, N_MODES))
    for fn in (lanes._mode_values_chunk, lanes._residual_and_solve):
        fn(scalars, 0, modes, 0, N_MODES, lanes.LANES, 0.0, 0.0, False)
    lanes.initial_acceleration_chunk(scalars, 0, modes, 0, N_MODES, lanes.LANES, False)
    lanes.newmark_substep_chunk(scalars, 0, modes, 0, N_MODES, lanes.LANES, *NEWMARK[:4], 2, False)
    env = LadleCraneVectorEnv(lanes.LANES)
    env.reset(seed=0)
    kernel._env_step_chunk(0, *env._batch.kernel_args)
    kernel._env_step_one(0, *env._batch.row_kernel_args)
    env.close()


def vectoriser_remarks() -> collections.Counter:
    """LLVM's loop-vectoriser remarks on the lanes' loops (``lanes.py`` lines), compiled afresh in a child process
    with debug line information: how many loops were vectorised and why the others were not."""
    child = subprocess.run([sys.executable, "-c", _REMARKS_CHILD], capture_output=True, text=True,
                           env={**os.environ, "NUMBA_CACHE_DIR": tempfile.mkdtemp()})
    remarks = collections.Counter()
    for line in child.stderr.splitlines():
        m = re.search(r"lanes\.py:(\d+):\d+: (.*)$", line)
        if m:
            remarks[m.group(2).split(". Use #pragma")[0]] += 1
    return remarks


def best_ns(fn, substeps, batch, repeats) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(substeps)
        times.append(time.perf_counter() - t0)
    return min(times) / substeps / batch * 1e9


def measure(batch: int, substeps: int, repeats: int) -> dict[str, float]:
    pk, inputs, y, dy, ddy, work = lanes.sample_cranes(batch, N_MODES, seed=batch)
    chunks = lanes.to_chunks(pk, inputs, y, dy, ddy, N_MODES)
    iters = np.zeros(batch, dtype=np.int64)
    threads = numba.config.NUMBA_NUM_THREADS

    def scalar(k):
        lanes.scalar_substeps(pk, inputs, y, dy, ddy, work, *NEWMARK, k, False, iters)

    def lane(fast, parallel, n_threads=1):
        def run(k):
            numba.set_num_threads(n_threads)
            lanes.run_substeps(chunks, N_MODES, batch, *NEWMARK, k, False, parallel, fast)
        return run

    cases = {"scalar (today's substep, per crane)": scalar,
             "lanes, libm sin/cos, serial": lane(False, False),
             "lanes, inline sin_cos, serial": lane(True, False),
             "lanes, inline sin_cos, threads: 1": lane(True, True, 1)}
    if threads >= 2:
        cases["lanes, inline sin_cos, threads: 2"] = lane(True, True, 2)
    for fn in cases.values():  # compile and warm
        fn(1)
    out = {name: best_ns(fn, substeps, batch, repeats) for name, fn in cases.items()}
    numba.set_num_threads(threads)
    out["mean Newton iterations"] = float(np.mean(iters))
    return out


ENV_IDS = ("LadleCrane-v0", "LadleCraneField-v0")


def measure_env_step(env_id: str, batch: int, steps: int, repeats: int) -> dict[str, float]:
    """ns per env-substep of one control step of the whole batch (the env kernel, reset rows, random commands),
    crane by crane (``env_step_rows_serial`` / ``_parallel``) and chunked (``env_step_serial`` / ``_parallel``),
    interleaved; each kernel starts every repetition from the same arrays."""
    import gymnasium as gym

    import crane_env  # noqa: F401  (registers the envs)
    from crane_env.envs import kernel

    env = gym.make_vec(env_id, num_envs=batch, vectorization_mode="vector_entry_point", adaptive_kernel=False,
                       parallel_threshold=10**9)
    env.reset(seed=batch)
    bt = env.unwrapped._batch
    bt.settings[:, kernel.SET_MAX_STEPS] = 1e12  # never truncate inside the timing
    nsub = int(bt.ctrl[kernel.C_NSUB])
    commands = np.random.default_rng(0).uniform(-0.5, 0.5, (steps, batch)) * bt.config.max_acceleration
    threads = numba.config.NUMBA_NUM_THREADS
    cases = {"crane by crane (today's env kernel), serial": (kernel.env_step_rows_serial, bt.row_kernel_args, 1),
             "chunked, serial": (kernel.env_step_serial, bt.kernel_args, 1),
             "chunked, threads: 1": (kernel.env_step_parallel, bt.kernel_args, 1)}
    if threads >= 2:
        cases["crane by crane (today's env kernel), threads: 2"] = (kernel.env_step_rows_parallel,
                                                                    bt.row_kernel_args, 2)
        cases["chunked, threads: 2"] = (kernel.env_step_parallel, bt.kernel_args, 2)
    start = [a.copy() for a in bt.kernel_args]
    best = {name: float("inf") for name in cases}
    for rep in range(repeats + 1):  # the first round compiles and warms
        for name, (fn, args, n_threads) in cases.items():
            for a, a0 in zip(bt.kernel_args, start):
                a[...] = a0
            numba.set_num_threads(n_threads)
            t0 = time.perf_counter()
            for k in range(steps):
                bt.cmd[:, 0] = commands[k]
                fn(*args)
            if rep:
                best[name] = min(best[name], time.perf_counter() - t0)
    numba.set_num_threads(threads)
    env.close()
    return {name: t / steps / batch / nsub * 1e9 for name, t in best.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the report (markdown) here, e.g. docs/lanes.md")
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter timings")
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    substeps = 5 if args.quick else 20
    lines: list[str] = []

    def say(text=""):
        print(text, flush=True)
        lines.append(text)

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    say("<!-- generated by benchmarks/bench_lanes.py; do not edit by hand -->")
    say("# The Newmark substep with the batch innermost (`crane_env.physics.lanes`)")
    say()
    say("The first part of issue 14's kernel: the Newton-iterated Newmark substep of the coupled model for chunks "
        "of `LANES` cranes stored as rows (the batch innermost), every lane bit for bit the scalar "
        "`equations.newmark_substep` (`tests/test_lanes.py`).  How it is laid out and what made the compiler "
        "vectorise it: the module docstring of `crane_env/physics/lanes.py`.  The env kernel "
        "(`crane_env/envs/kernel.py`) runs it: the vector env steps on chunks (next section).")
    say()
    say(f"Generated by `benchmarks/bench_lanes.py` on {time.strftime('%Y-%m-%d %H:%M')}: {platform.machine()}, "
        f"{os.cpu_count()} cores, Python {sys.version.split()[0]}, numpy {np.__version__}, numba {numba.__version__}."
        f"  Load average at start: {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}.  N = {N_MODES} modes, "
        f"{lanes.LANES} lanes per chunk; best of {repeats} calls of {substeps} substeps.")
    say()
    results = {b: measure(b, substeps, repeats) for b in BATCHES}
    names = [k for k in results[BATCHES[0]] if k != "mean Newton iterations"]
    say("| ns per env-substep | " + " | ".join(f"B = {b}" for b in BATCHES) + " |")
    say("|---|" + "---|" * len(BATCHES))
    for name in names:
        say(f"| {name} | " + " | ".join(f"{results[b][name]:.0f}" for b in BATCHES) + " |")
    say("| mean Newton iterations per substep | "
        + " | ".join(f"{results[b]['mean Newton iterations']:.2f}" for b in BATCHES) + " |")
    say()
    base = "scalar (today's substep, per crane)"
    for name in names[1:]:
        ratios = ", ".join(f"{results[b][base] / results[b][name]:.2f}x" for b in BATCHES)
        say(f"- {name}: {ratios} faster than the scalar substep (B = {', '.join(map(str, BATCHES))}).")
    say()
    say("## The env step on chunks")
    say()
    say("The vector env's step (`crane_env.envs.kernel.env_step_serial` / `env_step_parallel`) on chunks of `LANES` "
        "cranes: per lane the drive, limits, hoist and knocks of all the "
        "step's substeps (they do not depend on the swing or the beam), then per substep the lanes' re-solve and "
        "Newmark substep and the substep's outputs as row loops, then per lane the integrals, sensors, trace, "
        "outputs, reward and observation.  Beside it today's crane-by-crane step (`env_step_rows_serial` / "
        "`_parallel`: the same numbers, `tests/test_chunk_step.py` checks every array bit for bit; the single env runs it, "
        "since one lane of a chunk measured about 15 % slower relative to Pendulum-v1).  "
        f"ns per env-substep (5 substeps per env-step), best of {repeats} runs of {10 if args.quick else 40} "
        "steps of the whole batch from the same reset, kernels interleaved:")
    say()
    steps = 10 if args.quick else 40
    for env_id in ENV_IDS:
        env_results = {b: measure_env_step(env_id, b, steps, repeats) for b in BATCHES}
        names = list(env_results[BATCHES[0]])
        say(f"| `{env_id}`: ns per env-substep | " + " | ".join(f"B = {b}" for b in BATCHES) + " |")
        say("|---|" + "---|" * len(BATCHES))
        for name in names:
            say(f"| {name} | " + " | ".join(f"{env_results[b][name]:.0f}" for b in BATCHES) + " |")
        say()
        rates = ", ".join(f"{name}: {1e9 / (env_results[1024][name] * 5) / 1e6:.2f}M" for name in names)
        say(f"- `{env_id}` env-steps per second at B = 1024: {rates}.")
        base = names[0]
        for name in names[1:]:
            ratios = ", ".join(f"{env_results[b][base] / env_results[b][name]:.2f}x" for b in BATCHES)
            say(f"- {name}: {ratios} the speed of the crane-by-crane serial step.")
        say()
    say("Instruction mix of the compiled code (double-precision `v...pd` packed vs `v...sd` scalar instructions in "
        "the assembly; the scalar driver is today's per-crane code):")
    say()
    say("| compiled function | packed | scalar |")
    say("|---|---|---|")
    from crane_env.envs import kernel

    compile_callees()
    for label, dispatcher in (("lanes: `_mode_values_chunk` (both sin/cos variants)", lanes._mode_values_chunk),
                              ("lanes: `_residual_and_solve`", lanes._residual_and_solve),
                              ("lanes: `newmark_substep_chunk` (its Newmark loops)", lanes.newmark_substep_chunk),
                              ("lanes: `initial_acceleration_chunk`", lanes.initial_acceleration_chunk),
                              ("env: `_env_step_chunk` (the per-lane work and the row loops around them)",
                               kernel._env_step_chunk),
                              ("scalar driver (`scalar_substeps`: today's substep, per crane)",
                               lanes.scalar_substeps),
                              ("env: `_env_step_one` (today's env step, per crane)", kernel._env_step_one)):
        packed, scalar = instruction_mix(dispatcher)
        say(f"| {label} | {packed} | {scalar} |")
    say()
    say("LLVM's loop-vectoriser remarks on the loops of `lanes.py` (a fresh compilation with line information):")
    say()
    for remark, count in sorted(vectoriser_remarks().items(), key=lambda kv: -kv[1]):
        say(f"- {count} x {remark}")
    say()
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("\n".join(lines) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
