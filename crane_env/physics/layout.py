"""``Layout``: the fields of a flat array row declared once, by name, in order.

The compiled kernels keep each crane's data in float64 rows (packed parameters, state, settings, outputs, ...).
A ``Layout`` names the fields of such a row; the index constants, the row size and the name tuples all follow
from it, so a field is added or moved in one place::

    >>> STATE = Layout("time", "trolley_position", arrays=("y", "dy"))
    >>> STATE.index("trolley_position"), STATE.size, STATE.row_size(3), STATE.array_offset("dy", 3)
    (1, 2, 8, 5)
    >>> Layout("reward", ("terms", 3)).slice("terms")
    slice(1, 4, None)

A field has a fixed size (1 unless given as ``(name, size)``).  ``arrays`` are trailing fields whose common
length is only known per row (e.g. one entry per beam mode): they follow the fixed fields, each ``length`` long.
Modules with numba kernels derive module-level int constants from a Layout (``S_X = STATE.index(...)``); numba
freezes such globals at compile time, so they cost nothing in the compiled code.
"""

from __future__ import annotations

__all__ = ["Layout"]


class Layout:
    """Ordered named fields of a flat row: ``Layout("a", ("b", 3), arrays=("y",))``."""

    def __init__(self, *fields: str | tuple[str, int], arrays: tuple[str, ...] = ()):
        names, sizes = [], []
        for field in fields:
            name, size = (field, 1) if isinstance(field, str) else field
            if not isinstance(size, int) or size < 1:
                raise ValueError(f"Layout field {name!r}: size must be an integer >= 1, got {size!r}")
            names.append(name)
            sizes.append(size)
        every = names + list(arrays)
        if len(set(every)) != len(every):
            raise ValueError(f"Layout: duplicate field names in {every}")
        #: The fixed fields' names, in order.
        self.names: tuple[str, ...] = tuple(names)
        #: Each fixed field's size.
        self.sizes: tuple[int, ...] = tuple(sizes)
        #: The trailing per-row arrays' names, in order.
        self.arrays: tuple[str, ...] = tuple(arrays)
        offsets, at = {}, 0
        for name, size in zip(names, sizes):
            offsets[name] = at
            at += size
        self._offsets = offsets
        #: Total size of the fixed fields (where the trailing arrays start).
        self.size: int = at

    def index(self, name: str) -> int:
        """Position of field ``name`` (its first entry for a field of size > 1)."""
        try:
            return self._offsets[name]
        except KeyError:
            raise KeyError(f"Layout has no field {name!r}; fields: {self.names}") from None

    def slice(self, name: str) -> slice:
        """The entries of field ``name``."""
        start = self.index(name)
        return slice(start, start + self.sizes[self.names.index(name)])

    def array_offset(self, name: str, length: int) -> int:
        """Start of the trailing array ``name`` when each trailing array is ``length`` long."""
        try:
            k = self.arrays.index(name)
        except ValueError:
            raise KeyError(f"Layout has no trailing array {name!r}; arrays: {self.arrays}") from None
        return self.size + k * length

    def row_size(self, length: int = 0) -> int:
        """Size of a whole row whose trailing arrays are each ``length`` long."""
        return self.size + len(self.arrays) * length

    def __repr__(self) -> str:
        fields = ", ".join(n if s == 1 else f"{n}[{s}]" for n, s in zip(self.names, self.sizes))
        tail = "".join(f", {a}[...]" for a in self.arrays)
        return f"Layout({fields}{tail})"
