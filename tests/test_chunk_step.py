"""The chunked step (``kernel.env_step_serial`` / ``env_step_parallel``: LANES cranes at once, the batch innermost)
computes exactly the numbers of the crane-by-crane step (``kernel.env_step_rows_serial``), in every array the step
writes, under the field conditions, with and without physics failures, in full and partial chunks."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from crane_env.envs import kernel
from crane_env.envs.kernel import F_STATUS, STATUS_OK
from crane_env.envs.vector_env import select_threading_layer
from crane_env.physics.lanes import LANES

#: The step's arguments (CraneBatch.row_kernel_args); ``work`` is scratch, which the two steps use differently.
NAMES = ("pk", "state", "cmd", "settings", "episode", "ctrl", "weights", "obs", "out", "flags", "work", "backup",
         "sensors", "trace")


@pytest.mark.parametrize(("env_id", "kwargs", "expect_failures"), [
    ("LadleCraneField-v0", dict(record_substeps=True), False),
    ("LadleCraneField-v0", dict(hoist_control=True), False),
    ("LadleCraneRandom-v0", {}, False),
    ("LadleCraneField-v0", dict(newton_max_iter=2), True),
])
def test_chunked_step_is_the_crane_by_crane_step(env_id, kwargs, expect_failures):
    select_threading_layer()  # the vector env's layer (numba fixes its layer at the first threaded call)
    batch_size = LANES + 13  # a full chunk and a partial one
    env = gym.make_vec(env_id, num_envs=batch_size, vectorization_mode="vector_entry_point", adaptive_kernel=False,
                       parallel_threshold=10**6, **kwargs)
    env.reset(seed=11)
    batch = env.unwrapped._batch
    rng = np.random.default_rng(3)
    rows = [a.copy() for a in batch.row_kernel_args]
    threaded = [a.copy() for a in batch.kernel_args]
    outcomes = set()
    for step in range(40):
        cmd = rng.uniform(-1.0, 1.0, size=batch.cmd.shape) * [batch.config.max_acceleration, 0.2]
        if step % 7 == 3:
            cmd[:, 0] = batch.cmd[:, 0]  # a repeated command: no acceleration jump
        for args in (batch.kernel_args, rows, threaded):
            args[2][:] = cmd
        kernel.env_step_serial(*batch.kernel_args)
        kernel.env_step_rows_serial(*rows)
        kernel.env_step_parallel(*threaded)
        for k, name in enumerate(NAMES):
            if name == "work":
                continue
            np.testing.assert_array_equal(batch.kernel_args[k], rows[k], err_msg=f"{name} at step {step}")
            np.testing.assert_array_equal(batch.kernel_args[k], threaded[k], err_msg=f"{name} at step {step}")
        outcomes.update(batch.flags[:, F_STATUS].tolist())
    assert (min(outcomes) < STATUS_OK) == expect_failures, outcomes
    if expect_failures:
        assert STATUS_OK in outcomes  # some lanes fail while others go on
    env.close()
