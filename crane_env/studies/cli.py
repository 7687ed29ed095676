"""Reproduce every study of the paper's §4 as a figure, with its key numbers, and regenerate the comparison table.

Run from the repository root::

    python -m crane_env.studies --out docs/figures --update-docs
                                                # all studies -> docs/figures/*.png, docs/figures/studies.json,
                                                #   and the generated tables of docs/paper-comparison.md
    python -m crane_env.studies --only fig05_06,fig14 --jobs 2     # into a fresh scratch folder
    python -m crane_env.studies --quick         # coarser steps, fewer runs: seconds (scratch folder)

Nothing in the repository is written unless asked for: without ``--out`` the figures go to a fresh scratch
folder (its path is printed), and docs/paper-comparison.md is rewritten only with ``--update-docs``.

Each study is a set of independent simulation *cases* (one :func:`crane_env.physics.simulate` run, or one run of the
paper's formulation in :mod:`crane_env.physics.paper_equations`); all cases of the selected studies run in parallel in a
process pool (``--jobs``, default ``os.cpu_count()``), then each study draws its figure(s) and returns its key
numbers.  The numbers go to ``studies.json``; the comparison table of ``docs/paper-comparison.md`` is rendered from
them (between ``<!-- BEGIN GENERATED: name -->`` / ``<!-- END GENERATED: name -->`` markers).

Where things are: :mod:`.scenario` (Table 1, the speed patterns, :class:`Case`, :class:`Study`), one module per
figure group (:mod:`.fig02_04`, :mod:`.fig05_08`, :mod:`.fig09_12`, :mod:`.fig13_17`, :mod:`.fig18_19`) and
:mod:`.statics`, :mod:`.registry` (all studies by name), :mod:`.runner` (the process pool), :mod:`.tables` (the
document's tables) and this command line.

Units in the figures: deflections and displacements in mm (down positive, from the unloaded beam), swing angles
in degrees (right axis: rad), time in s.  Where the paper does not give a value, the value chosen here is stated
in the figure title, in ``studies.json`` and in the comparison document.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .registry import STUDIES, select
from .runner import run_studies
from .tables import render_figures_block, render_tables, update_doc

__all__ = ["DEFAULT_DOC", "DEFAULT_OUT", "main"]

DEFAULT_OUT = Path("docs/figures")
DEFAULT_DOC = Path("docs/paper-comparison.md")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m crane_env.studies", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", action="append", metavar="NAME",
                    help="study name or figure number (repeatable, or a comma list): " + ", ".join(STUDIES))
    ap.add_argument("--quick", action="store_true", help="coarser steps and fewer runs (seconds; for the tests)")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"output directory (default: a fresh scratch folder; the committed figures: {DEFAULT_OUT})")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (default: all cores)")
    ap.add_argument("--update-docs", type=Path, nargs="?", const=DEFAULT_DOC, default=None, metavar="DOC",
                    help=f"rewrite the generated blocks of DOC (default {DEFAULT_DOC}); without it the tables go "
                         "to OUT/comparison_table.md")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def _write_numbers(args, numbers: dict, studies) -> dict:
    """Write OUT/studies.json (a partial run, --only, merges into the one there) and return what it holds."""
    json_path = args.out / "studies.json"
    merged = {}
    if args.only and json_path.exists():
        try:
            merged = json.loads(json_path.read_text())
        except (OSError, ValueError):
            merged = {}
    merged.update(_jsonable(numbers))
    if args.only:   # a partial run: the figure list is what the directory now holds
        merged["_meta"]["figures"] = sorted(p.name for p in args.out.glob("fig*.png"))
        merged["_meta"]["studies_of_last_run"] = [s.name for s in studies]
    json_path.write_text(json.dumps(merged, indent=1, sort_keys=True) + "\n")
    return merged


def _write_tables(args, merged: dict) -> None:
    """The tables and the figure gallery: into the --update-docs document, else OUT/comparison_table.md."""
    blocks = render_tables(merged)
    figs = sorted(p.name for p in args.out.glob("fig*.png"))
    if figs:
        blocks["figures"] = render_figures_block(figs)
    if args.update_docs is not None:
        done = update_doc(args.update_docs, blocks)
        print(f"updated {args.update_docs}: {', '.join(done) or 'no generated blocks found'}")
    else:
        # No document to update: the tables go beside the figures.
        (args.out / "comparison_table.md").write_text(
            "\n\n".join(f"## {k}\n\n{v}" for k, v in blocks.items()) + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs = {args.jobs} must be >= 1")
    studies = select(args.only)
    if args.out is None:
        args.out = Path(tempfile.mkdtemp(prefix="ladlecrane-studies-"))
        print(f"output folder {args.out}")
    t0 = time.perf_counter()
    numbers = run_studies(studies, args.out, quick=args.quick, jobs=args.jobs, progress=not args.no_progress)
    wall = time.perf_counter() - t0
    merged = _write_numbers(args, numbers, studies)
    if args.update_docs is not None and not args.update_docs.is_file():
        ap.error(f"--update-docs: {args.update_docs} does not exist")
    _write_tables(args, merged)
    print(f"{len(numbers['_meta']['figures'])} figures, {numbers['_meta']['cases']} runs, "
          f"{numbers['_meta']['simulated_steps']} steps in {wall:.1f} s -> {args.out}")
    return 0
