"""Helpers shared by the tests."""

from __future__ import annotations

import dataclasses

import numpy as np

from crane_env import CraneParams


class _PackedOnce(CraneParams):
    """CraneParams whose packed() vector is computed once (the residual-based references call it ~1e5 times)."""

    def packed(self):
        pk = self.__dict__.get("_pk")
        if pk is None:
            pk = super().packed()
            object.__setattr__(self, "_pk", pk)
        return pk


def packed_once(p: CraneParams) -> CraneParams:
    """A copy of ``p`` that computes its packed parameter vector only once."""
    return _PackedOnce(**{f.name: getattr(p, f.name) for f in dataclasses.fields(CraneParams)})


def assert_same_infos(got, want, where):
    """Vector-env infos equal, key by key, dtype by dtype (masks and object arrays included)."""
    assert got.keys() == want.keys(), (where, sorted(set(got) ^ set(want)))
    for key, w in want.items():
        g = got[key]
        if isinstance(w, dict):
            assert_same_infos(g, w, f"{where}/{key}")
        elif w.dtype == object:
            assert g.dtype == object, (where, key)
            for gi, wi in zip(g, w):
                assert (gi is None and wi is None) or np.array_equal(gi, wi), (where, key, g, w)
        else:
            assert g.dtype == w.dtype, (where, key, g.dtype, w.dtype)
            np.testing.assert_array_equal(g, w, err_msg=f"{where}: info[{key!r}]")
