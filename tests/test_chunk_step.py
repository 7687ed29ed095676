"""The chunked step (``kernel.env_step_serial`` / ``env_step_parallel``: LANES cranes at once, the batch innermost)
computes exactly the numbers of the crane-by-crane step it replaced (``kernel.env_step_rows_serial``), in every
array the step writes, step by step, under the field conditions, with and without physics failures, in full and
partial chunks: the digests in ``tests/reference/field_steps.json`` (written by the crane-by-crane step, see
``tests/reference/field_steps.py``)."""

from __future__ import annotations

import json

import pytest
from reference.field_steps import ARRAYS, CASES, OUT, run

from crane_env.envs import kernel
from crane_env.envs.kernel import STATUS_OK
from crane_env.envs.vector_env import select_threading_layer

REFERENCE = json.loads(OUT.read_text())


@pytest.mark.parametrize("name, env_id, kwargs", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("threaded", [False, True], ids=["serial", "threaded"])
def test_chunked_step_is_the_crane_by_crane_step(name, env_id, kwargs, threaded):
    select_threading_layer()  # the vector env's layer (numba fixes its layer at the first threaded call)
    step = kernel.env_step_parallel if threaded else kernel.env_step_serial
    digests, statuses = run(env_id, kwargs, step, rows=False)
    ref = REFERENCE[name]
    for k, (got, want) in enumerate(zip(digests, ref["digests"])):
        differ = [a for a, g, w in zip(ARRAYS, got, want) if g != w]
        assert not differ, f"{name}: step {k}: {differ} differ from the crane-by-crane step"
    assert statuses == ref["statuses"]
    if name == "field_failing":  # some lanes fail while others go on
        assert min(statuses) < STATUS_OK and STATUS_OK in statuses
    else:
        assert statuses == [STATUS_OK]
