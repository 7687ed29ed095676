"""Helpers shared by the physics tests."""

from __future__ import annotations

import dataclasses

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
