"""Run studies: every case of the selected studies in a process pool (longest first), each study's figures drawn
in the pool as soon as its last case is done; the numba kernels are loaded once before the pool forks."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np

from ..physics.params import CraneParams
from ..physics.simulate import simulate
from .drawing import Ctx, set_resolution
from .registry import STUDIES
from .scenario import Case, Study, paper_profile
from .statics import statics

__all__ = ["NoBar", "run_case", "run_studies", "warm_up"]


def run_case(case: Case) -> tuple[str, dict]:
    """Run one case; returns (key, {"t": ..., output: array, ..., "wall": seconds})."""
    t0 = time.perf_counter()
    if case.model == "ours":
        r = simulate(case.params, case.profile, case.t_end, case.dt, initial_state=case.initial_state,
                     initial_swing_angle=case.initial_swing_angle)
    elif case.model == "paper":
        from ..physics.paper_equations import paper_simulate

        r = paper_simulate(case.params, case.profile, case.t_end, case.dt, initial_state=case.initial_state,
                           initial_swing_angle=case.initial_swing_angle, damping_factor=case.damping_factor)
    else:
        raise ValueError(f"Case.model = {case.model!r} must be 'ours' or 'paper'")
    out = {"t": r.t, "trolley_position": r.trolley_position, "trolley_velocity": r.trolley_velocity}
    for name in case.outputs:
        out[name] = np.asarray(getattr(r, name))
    out["wall"] = time.perf_counter() - t0
    return case.key, out


def warm_up() -> None:
    """Load (or compile) the numba kernels once, before the pool forks, so workers inherit them."""
    p = CraneParams(n_modes=2)
    simulate(p, paper_profile(1.2), 0.01, 1e-3)
    from ..physics.paper_equations import paper_simulate

    paper_simulate(p, paper_profile(1.2), 0.01, 1e-3)


class NoBar:
    """The progress bar when tqdm is not installed (the bar is a convenience): counts nothing, shows nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(total: int, enabled: bool):
    try:
        from tqdm import tqdm
    except ImportError:
        return NoBar()
    return tqdm(total=total, desc="studies", unit="task", disable=not enabled)


def _assemble_one(name: str, results: dict, out: Path, quick: bool, dpi: int) -> tuple[str, dict, list]:
    """Draw one study's figures and compute its key numbers (runs in a worker)."""
    ctx = Ctx(out=out, quick=quick, dpi=dpi)
    set_resolution(quick)
    nums = STUDIES[name].assemble(results, ctx)
    return name, nums, ctx.written


def _run_serial(order: list[Case], by_study: dict[str, list], draw: tuple, bar) -> list[tuple]:
    """Every case, then every study's figures, in this process; returns the studies' (name, numbers, files)."""
    results = {}
    for c in order:
        k, r = run_case(c)
        results[k] = r
        bar.update()
    drawn = []
    for name, keys in by_study.items():
        drawn.append(_assemble_one(name, {k: results[k] for k in keys}, *draw))
        bar.update()
    return drawn


def _release(pending: dict[str, set], key: str) -> list[str]:
    """Mark case ``key`` done; returns the studies it completes (whose figures can now be drawn)."""
    complete = []
    for name, keys in pending.items():
        if key in keys:
            keys.discard(key)
            if not keys:
                complete.append(name)
    return complete


def _run_pool(order: list[Case], by_study: dict[str, list], draw: tuple, jobs: int, bar) -> list[tuple]:
    """The same in ``jobs`` worker processes; a study is drawn (in the pool too) as soon as its last case is done,
    so plotting overlaps the remaining simulations."""
    results, drawn = {}, []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        pending = {name: set(keys) for name, keys in by_study.items()}
        ready = [name for name, keys in pending.items() if not keys]   # studies whose figures can be drawn
        queue = list(reversed(order))
        running: dict = {}
        while queue or ready or running:
            # Keep jobs + 1 tasks in flight; drawing a finished study goes before the next simulation.
            while len(running) <= jobs and (ready or queue):
                if ready:
                    name = ready.pop(0)
                    sub = {k: results[k] for k in by_study[name]}
                    running[pool.submit(_assemble_one, name, sub, *draw)] = "plot"
                else:
                    running[pool.submit(run_case, queue.pop())] = "case"
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in done:
                if running.pop(f) == "plot":
                    drawn.append(f.result())
                else:
                    k, r = f.result()
                    results[k] = r
                    ready += _release(pending, k)
                bar.update()
    return drawn


def run_studies(studies: Sequence[Study], out: Path, *, quick: bool = False, jobs: int | None = None,
                progress: bool = True, dpi: int | None = None) -> dict:
    """Run the cases of ``studies`` in a process pool, draw the figures into ``out``; returns the key numbers."""
    out.mkdir(parents=True, exist_ok=True)
    cases = [c for s in studies for c in s.cases(quick)]
    keys = [c.key for c in cases]
    if len(set(keys)) != len(keys):
        raise RuntimeError("duplicate case keys")
    jobs = max(1, int(jobs or os.cpu_count() or 1))
    warm_up()
    draw = (out, quick, dpi or (60 if quick else 110))
    by_study = {s.name: [c.key for c in s.cases(quick)] for s in studies}
    # Longest first keeps the workers busy to the end.
    order = sorted(cases, key=lambda c: -c.t_end / c.dt * (5.0 if c.model == "paper" else 1.0))
    bar = _progress_bar(len(cases) + len(studies), progress)
    if jobs == 1:
        drawn = _run_serial(order, by_study, draw, bar)
    else:
        drawn = _run_pool(order, by_study, draw, jobs, bar)
    bar.close()
    by_name = {name: nums for name, nums, _ in drawn}
    numbers = {s.name: by_name[s.name] for s in studies}   # the order of the registry
    numbers["statics"] = statics()
    numbers["_meta"] = {"quick": quick, "figures": sorted(Path(p).name for _, _, files in drawn for p in files),
                        "simulated_steps": int(sum(round(c.t_end / c.dt) for c in cases)),
                        "cases": len(cases)}
    return numbers
