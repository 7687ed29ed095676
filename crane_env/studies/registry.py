"""Every study of the paper's §4 by name, in the paper's order, and :func:`select` (``--only``)."""

from __future__ import annotations

from collections.abc import Sequence

from . import fig02_04, fig05_08, fig09_12, fig13_17, fig18_19
from .scenario import Study

STUDIES: dict[str, Study] = {s.name: s for group in (fig02_04, fig05_08, fig09_12, fig13_17, fig18_19)
                             for s in group.STUDIES}


def select(names: Sequence[str] | None) -> list[Study]:
    """Studies by name (``fig05_06``) or by any figure number they draw (``fig6``, ``6``); all when empty."""
    if not names:
        return list(STUDIES.values())
    chosen = []
    for raw in names:
        for name in (n.strip() for n in raw.split(",")):
            if not name:
                continue
            if name in STUDIES:
                s = STUDIES[name]
            else:
                num = name.lower().removeprefix("fig").removeprefix("ure")
                hits = [s for s in STUDIES.values() if num.isdigit() and int(num) in s.figures]
                if not hits:
                    raise SystemExit(f"--only: unknown study {name!r}; choose from {', '.join(STUDIES)} "
                                     "or a figure number 2-19")
                s = hits[0]
            if s not in chosen:
                chosen.append(s)
    return chosen
