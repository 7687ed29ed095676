"""``cached_njit``: numba's ``njit`` with an on-disk cache that knows about calls across modules.

numba keys a cached function on the source file that defines it, not on the files of the functions it calls
(which it compiles into it).  The compiled kernels here call across several modules (the equations of motion,
the Newmark substep, the reward terms, the step kernel), so a cache keyed on one file would serve stale machine
code after an edit of another.  ``cached_njit`` gives each of its functions a numba cache whose freshness stamp
also holds a digest of every module listed in :data:`JIT_SOURCES`: after any of them changes, numba finds the
stamp changed and compiles afresh (overwriting its own index entry).  No file is deleted and no numba setting
is touched; functions not made by ``cached_njit`` are unaffected.

``tests/test_layout.py`` checks that every module using ``cached_njit`` is listed here.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from numba import njit, types
from numba.core import cgutils
from numba.core.caching import FunctionCache
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array

#: The package's modules with compiled code, relative to the ``crane_env`` folder.
JIT_SOURCES = (
    "physics/_jit.py",
    "physics/params.py",
    "physics/layout.py",
    "physics/newmark.py",
    "physics/equations.py",
    "physics/simulate.py",
    "physics/paper_equations.py",
    "physics/lanes.py",
    "physics/trig.py",
    "envs/spec.py",
    "envs/rewards.py",
    "envs/kernel.py",
)


@lru_cache(maxsize=1)
def sources_digest() -> str:
    """SHA-256 over the sources of :data:`JIT_SOURCES` (missing files count as empty)."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in JIT_SOURCES:
        digest.update(name.encode())
        try:
            digest.update((root / name).read_bytes())
        except OSError:
            pass
    return digest.hexdigest()


class _DependencyAwareCache(FunctionCache):
    """numba's per-function cache with the package's source digest added to the freshness stamp."""

    def __init__(self, py_func):
        super().__init__(py_func)
        f = self._cache_file
        f._source_stamp = (f._source_stamp, sources_digest())


def cached_njit(*args, **options):
    """``numba.njit(**options)`` with the dependency-aware disk cache (use instead of ``cache=True``)."""
    options.pop("cache", None)

    def decorate(func):
        dispatcher = njit(**options)(func)
        try:
            dispatcher._cache = _DependencyAwareCache(dispatcher.py_func)
        except RuntimeError:  # no writable cache location: compile in memory, as numba itself would
            pass
        return dispatcher

    if args and callable(args[0]):
        return decorate(args[0])
    return decorate


def row_view(array, index):
    """``array[index]`` for a C-contiguous array of 2 or more dimensions, as a view that holds no reference.

    numba's own ``array[index]`` view shares the array's reference count, so making one (and dropping it) is an
    atomic increment and decrement of that count: in the step kernels, a dozen views per crane per step cost about
    a tenth of the step, and more with threads (both cores update the same count).  This view has no memory owner
    (meminfo NULL, so numba's reference counting skips it); it is valid only while ``array`` is alive, which for
    the kernels' arguments is the whole call.  No bounds check: ``index`` must be in [0, len(array)).

    Called from Python (e.g. a kernel's ``py_func``), it is ``array[index]``."""
    return array[index]


@overload(row_view, inline="always")
def _row_view_overload(array, index):
    if isinstance(array, types.Array) and array.ndim >= 2 and array.layout == "C" and isinstance(index, types.Integer):
        return lambda array, index: _row_view(array, index)
    return None


@intrinsic
def _row_view(typingctx, array, index):
    """The compiled form of :func:`row_view`."""
    if not (isinstance(array, types.Array) and array.ndim >= 2 and array.layout == "C"
            and isinstance(index, types.Integer)):
        return None
    result = types.Array(array.dtype, array.ndim - 1, "C")

    def codegen(context, builder, signature, args):
        array_type, index_type = signature.args
        source = make_array(array_type)(context, builder, args[0])
        i = context.cast(builder, args[1], index_type, types.intp)
        shape = cgutils.unpack_tuple(builder, source.shape)
        strides = cgutils.unpack_tuple(builder, source.strides)
        zero = context.get_constant(types.intp, 0)
        data = cgutils.get_item_pointer2(context, builder, source.data, shape, strides, "C",
                                         [i] + [zero] * (array_type.ndim - 1), wraparound=False)
        view = make_array(result)(context, builder)
        populate_array(view, data=data, shape=shape[1:], strides=strides[1:], itemsize=source.itemsize,
                       meminfo=None)
        return view._getvalue()

    return result(array, index), codegen
