"""Wall time of the paper's studies: the full set and ``--quick``, on all cores (and, with --serial, on one).

    .venv/bin/python benchmarks/bench_studies.py            # full + quick, --jobs = os.cpu_count()
    .venv/bin/python benchmarks/bench_studies.py --serial   # also the full set with --jobs 1 (parallel speed-up)

Figures go to a temporary directory, so docs/ is left alone.  The numba kernels are loaded from the on-disk
cache; a first run after a change of the core sources also pays the compile (printed separately below).
Target (issue 5): the full set in under 2 minutes on the 2-core machine, --quick in seconds.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time
from pathlib import Path


def _run(args: list[str]) -> tuple[float, dict]:
    from crane_env import studies

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            studies.main([*args, "--out", tmp, "--no-progress"])
        wall = time.perf_counter() - t0
        meta = json.loads((Path(tmp) / "studies.json").read_text())["_meta"]
    return wall, meta


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--serial", action="store_true", help="also time the full set with --jobs 1")
    args = ap.parse_args(argv)
    jobs = os.cpu_count() or 1
    t0 = time.perf_counter()
    from crane_env import studies

    studies.warm_up()
    warm = time.perf_counter() - t0
    rows = [("kernel load/compile + imports", warm, None)]
    for label, extra in (("full set", []), ("--quick", ["--quick"])):
        wall, meta = _run([*extra, "--jobs", str(jobs)])
        rows.append((f"{label}, --jobs {jobs}", wall, meta))
    if args.serial:
        wall, meta = _run(["--jobs", "1"])
        rows.append(("full set, --jobs 1", wall, meta))
    print(f"{'run':34s} {'wall [s]':>9s} {'runs':>5s} {'figures':>8s} {'Newmark steps':>14s}")
    for label, wall, meta in rows:
        if meta is None:
            print(f"{label:34s} {wall:9.2f}")
        else:
            print(f"{label:34s} {wall:9.2f} {meta['cases']:5d} {len(meta['figures']):8d} {meta['simulated_steps']:14,d}")
    full = rows[1][1]
    print(f"target: full set < 120 s -> {'met' if full < 120 else 'NOT met'} ({full:.1f} s); "
          f"load average at the end: {os.getloadavg()[0]:.1f} on {jobs} cores")
    if args.serial:
        print(f"parallel speed-up of the full set: {rows[-1][1] / full:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
