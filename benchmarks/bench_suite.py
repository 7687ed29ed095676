"""What a new user waits for: numba's first compile of the env, and the test suite.

    python benchmarks/bench_suite.py                   # prints the figures
    python benchmarks/bench_suite.py --update-readme   # and writes them into README.md's block "bench_suite"
    python benchmarks/bench_suite.py --skip-tests      # only the compile figures

The compile figures run in fresh processes with numba's cache in an empty temporary folder
(``NUMBA_CACHE_DIR``), so they are what the first ``gymnasium.make("LadleCrane-v0")`` after an install costs, and
then the same with that cache warm.  The suite is timed as CI runs it (``python -m pytest``), with a warm cache.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from crane_env.docblocks import update_readme_block

ROOT = Path(__file__).resolve().parents[1]
FIRST_STEP = ("import gymnasium as gym, numpy as np, crane_env; env = gym.make('LadleCrane-v0'); env.reset(seed=0); "
              "env.step(np.array([0.5], dtype=np.float32)); "
              "crane_env.simulate(crane_env.CraneParams(), crane_env.StationaryProfile(2.25), t_end=0.1, dt=1e-3)")


def _timed(cmd, env=None, cwd=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--update-readme", action="store_true", help="write the figures into README.md")
    p.add_argument("--skip-tests", action="store_true", help="do not time the test suite")
    args = p.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="ladlecrane-numba-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = _timed([sys.executable, "-c", FIRST_STEP], env=env)
        warm = min(_timed([sys.executable, "-c", FIRST_STEP], env=env) for _ in range(3))
    lines = [f"- First `gymnasium.make(\"LadleCrane-v0\")` + reset + step + `simulate()` in a fresh process: "
             f"{cold:.1f} s with an empty numba cache (numba compiles the kernels and caches them), {warm:.1f} s "
             "with the cache warm (Python, numpy, gymnasium and numba imports included)."]
    if not args.skip_tests:
        suite = _timed([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"], cwd=ROOT)
        lines.append(f"- Test suite (`python -m pytest`, numba cache warm): {suite:.0f} s wall on this machine "
                     f"({os.cpu_count()} CPUs).")
    text = "\n".join(lines) + "\n\n(from `benchmarks/bench_suite.py`)"
    print(text)
    if args.update_readme and update_readme_block("bench_suite", text):
        print("updated README.md block bench_suite", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
