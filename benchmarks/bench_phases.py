"""Where the vector env's chunked step spends its time: the same kernel with parts of it cut out, side by side.

``crane_env.envs.kernel._env_step_chunk`` does, per control step of a chunk of cranes: per lane every substep's
inputs (drive, limits, hoist, knocks) and the state into the lanes ("inputs"); per substep the acceleration
re-solve where an input's acceleration jumped ("re-solve", ``initial_acceleration_chunk``), the Newton-iterated
Newmark substep ("substep", ``newmark_substep_chunk``) and the substep's outputs; per lane the integrals, sensor
history, trace and the state back ("outputs"), then the outputs, reward and observation with the sensors' noise
("finish", ``_finish_step``).  This script copies the package into a temporary folder, switches parts off in the
copy's kernel (compile-time flags: the numbers then are garbage, only the time counts), and times the serial
chunked kernel alone at B = 1024 for LadleCrane-v0 and LadleCraneField-v0 in a child process per variant (numba
cache of its own), the variants interleaved over ``--rounds`` rounds, best of each.  The differences give each
part's cost.  Nothing in the repository is changed; it prints, and writes a report only where asked:

    .venv/bin/python benchmarks/bench_phases.py                # print (compiles 5 variants: a few minutes)
    .venv/bin/python benchmarks/bench_phases.py --out docs/phases.md
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The variants: which parts run ("B": the per-substep loop with its outputs, "R": the re-solve in it, "N": the
#: Newmark substep in it, "F": the finish).  The inputs and the per-lane outputs always run.
VARIANTS = {"BRNF": "the whole step", "BRN": "without the finish", "BN": "without the finish and the re-solve",
            "B": "inputs and outputs only (no physics, no finish)", "F": "inputs, outputs and finish (no physics)"}

#: The text edits that put the flags into the copy's kernel (each must match exactly once).
PATCHES = (
    ("    # ---- per substep: the physics of the chunk\n    for k in range(nsub):",
     "    # ---- per substep: the physics of the chunk\n    for k in range(nsub if _PHB else 0):"),
    ("        if count > 0:  # initial_acceleration", "        if count > 0 and _PHR:  # initial_acceleration"),
    ("        newmark_substep_chunk(S, bs, M, bm, n, nl, dt, beta, gamma, tol, max_iter, fast_trig)",
     "        if _PHN:\n            newmark_substep_chunk(S, bs, M, bm, n, nl, dt, beta, gamma, tol, max_iter, fast_trig)"),
    ("        _finish_step(row_view(pk, b), n,", "        if _PHF:\n            _finish_step(row_view(pk, b), n,"),
    ("def lane_step_rows(",
     "import os as _os\n_PHB, _PHR, _PHN, _PHF = (c in _os.environ['PHASES'] for c in 'BRNF')\n\n\n"
     "def lane_step_rows("),
)

_CHILD = r"""
import json, sys, time
import numpy as np
from crane_env.envs import kernel, spec
from crane_env.envs.vector_env import LadleCraneVectorEnv
out = {}
batch, steps, repeats = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
for name, kw in (("LadleCrane-v0", {}), ("LadleCraneField-v0", spec.FIELD_KWARGS)):
    env = LadleCraneVectorEnv(batch, **kw)
    env.reset(seed=0)
    b = env._batch
    b.settings[:, kernel.SET_MAX_STEPS] = 1e12
    rng = np.random.default_rng(0)
    cmds = rng.uniform(-1, 1, size=(64, batch, 2))
    cmds[..., 0] *= env.max_acceleration
    cmds[..., 1] *= env.config.hoist_max_acceleration
    a = b.kernel_args
    kernel.env_step_serial(a[0], a[1], cmds[0], *a[3:])
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(steps):
            kernel.env_step_serial(a[0], a[1], cmds[i & 63], *a[3:])
        best = min(best, (time.perf_counter() - t0) / steps)
    out[name] = best / batch / int(b.ctrl[kernel.C_NSUB]) * 1e9
print(json.dumps(out))
"""


def patched_copy(folder: Path) -> Path:
    """The package copied into ``folder`` with the phase flags in its kernel; returns the folder."""
    shutil.copytree(ROOT / "crane_env", folder / "crane_env", ignore=shutil.ignore_patterns("__pycache__"))
    path = folder / "crane_env" / "envs" / "kernel.py"
    text = path.read_text()
    for old, new in PATCHES:
        if text.count(old) != 1:
            raise RuntimeError(f"bench_phases: the kernel no longer has exactly one {old.strip()[:60]!r}; update "
                               "PATCHES to the kernel's source")
        text = text.replace(old, new)
    path.write_text(text)
    return folder


def run_variant(folder: Path, variant: str, batch: int, steps: int, repeats: int) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(folder), "PHASES": variant,
           "NUMBA_CACHE_DIR": str(folder / f"numba-{variant}")}
    child = subprocess.run([sys.executable, "-c", _CHILD, str(batch), str(steps), str(repeats)], cwd=folder,
                           env=env, capture_output=True, text=True, check=False)
    if child.returncode != 0:
        raise RuntimeError(f"bench_phases: variant {variant} failed:\n{child.stderr[-2000:]}")
    return json.loads(child.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write the report (markdown) here, e.g. docs/phases.md")
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds over the variants (best counts)")
    ap.add_argument("--steps", type=int, default=100, help="control steps per timed call sequence")
    args = ap.parse_args(argv)
    lines: list[str] = []

    def say(text=""):
        print(text, flush=True)
        lines.append(text)

    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="ladlecrane-phases-") as tmp:
        folder = patched_copy(Path(tmp))
        for variant in VARIANTS:  # compile each variant once (not timed)
            run_variant(folder, variant, 32, 2, 1)
        best: dict[str, dict[str, float]] = {}
        for _ in range(args.rounds):
            for variant in VARIANTS:
                r = run_variant(folder, variant, args.batch, args.steps, 3)
                for env_id, ns in r.items():
                    best.setdefault(variant, {})[env_id] = min(best.get(variant, {}).get(env_id, float("inf")), ns)
    envs = list(best["BRNF"])
    say("<!-- generated by benchmarks/bench_phases.py; do not edit by hand -->")
    say("# Where the chunked env step spends its time")
    say()
    say(f"Generated by `benchmarks/bench_phases.py` on {time.strftime('%Y-%m-%d %H:%M')}: {platform.machine()}, "
        f"{os.cpu_count()} cores, Python {sys.version.split()[0]}; load average at start {load[0]:.2f}.  The "
        f"serial chunked kernel alone (`env_step_serial`), B = {args.batch}, random commands, best of "
        f"{args.rounds} interleaved rounds; parts switched off in a patched copy (the script's docstring).")
    say()
    say("| variant | " + " | ".join(f"{e} ns per env-substep" for e in envs) + " |")
    say("|---|" + "---|" * len(envs))
    for variant, label in VARIANTS.items():
        say(f"| {variant}: {label} | " + " | ".join(f"{best[variant][e]:.0f}" for e in envs) + " |")
    say()
    say("| part (from the differences) | " + " | ".join(f"{e} ns per env-substep" for e in envs) + " | "
        + " | ".join(f"{e} share" for e in envs) + " |")
    say("|---|" + "---|" * (2 * len(envs)))
    parts = {
        "Newmark substep (`newmark_substep_chunk`)": lambda e: best["BN"][e] - best["B"][e],
        "acceleration re-solve (`initial_acceleration_chunk`)": lambda e: best["BRN"][e] - best["BN"][e],
        "finish (outputs, reward, observation, sensor noise)": lambda e: best["BRNF"][e] - best["BRN"][e],
        "inputs, substep outputs, per-lane outputs": lambda e: best["B"][e],
    }
    for label, fn in parts.items():
        say(f"| {label} | " + " | ".join(f"{fn(e):.0f}" for e in envs) + " | "
            + " | ".join(f"{fn(e) / best['BRNF'][e]:.0%}" for e in envs) + " |")
    say()
    import gymnasium as gym

    import crane_env  # noqa: F401  (registers the env ids)
    from crane_env.envs.config import EnvConfig

    substeps = {e: EnvConfig(**gym.spec(e).kwargs).n_substeps for e in envs}
    physics = {e: parts["Newmark substep (`newmark_substep_chunk`)"](e)
               + parts["acceleration re-solve (`initial_acceleration_chunk`)"](e) for e in envs}
    say("The physics (substep and re-solve) alone, at two threads' ideal speed-up: "
        + "; ".join(f"{e} {2.0 / (physics[e] * substeps[e] * 1e-9) / 1e6:.1f}M env-steps/s" for e in envs)
        + " (issue 14's targets: 3M and 2M on two cores).")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("\n".join(lines) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
