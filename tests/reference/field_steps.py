"""Write ``field_steps.json``: digests of every array the env step writes, step by step, under the field conditions,
as the crane-by-crane step (``kernel.env_step_rows_serial``) computes them.

Generated with the crane-by-crane step of commit 5f8361b's physics (the step before it ran on chunks); regenerated
in session 9 when the envs' default became ``fast_trig=True`` (the inline sine and cosine, within 1 ulp of libm):
the ``field_libm`` case (``fast_trig=False``) has the digests of the earlier ``field_trace``, bit for bit.  By::

    python tests/reference/field_steps.py

``tests/test_chunk_step.py`` checks that the chunked step (``kernel.env_step_serial`` / ``env_step_parallel``)
reproduces them bit for bit.  Regenerate only when a change of the physics or of the step is intended (and say so).
"""

from __future__ import annotations

import hashlib
import json
import pathlib

import gymnasium as gym
import numpy as np

import crane_env  # noqa: F401  (registers the envs)
from crane_env.envs.kernel import F_STATUS
from crane_env.physics.lanes import LANES

OUT = pathlib.Path(__file__).with_name("field_steps.json")

#: (name, env id, env keyword arguments): the field conditions with the substep trace, with the hoist commanded,
#: the randomised ideal crane, and too few Newton iterations (lanes fail while others go on); and the field
#: conditions with the trace on the C library's sine and cosine (``fast_trig=False``).
CASES = (("field_trace", "LadleCraneField-v0", dict(record_substeps=True)),
         ("field_libm", "LadleCraneField-v0", dict(record_substeps=True, fast_trig=False)),
         ("field_hoist_control", "LadleCraneField-v0", dict(hoist_control=True)),
         ("random", "LadleCraneRandom-v0", {}),
         ("field_failing", "LadleCraneField-v0", dict(newton_max_iter=2)))
#: The arrays the step writes (``work`` is scratch: the two steps use it differently), in CraneBatch's attributes.
ARRAYS = ("state", "episode", "obs", "out", "flags", "backup", "sensors", "trace")
BATCH = LANES + 13  # a full chunk and a partial one
STEPS = 40


def run(env_id: str, kwargs: dict, step_kernel, rows: bool) -> tuple[list[list[str]], list[int]]:
    """``STEPS`` steps of ``BATCH`` cranes by ``step_kernel`` (on ``CraneBatch.row_kernel_args`` if ``rows``, else
    ``kernel_args``) at seeded random commands: per step the digest of each of ``ARRAYS``, and the statuses seen."""
    env = gym.make_vec(env_id, num_envs=BATCH, vectorization_mode="vector_entry_point", adaptive_kernel=False,
                       parallel_threshold=10**6, **kwargs)
    env.reset(seed=11)
    batch = env.unwrapped._batch
    args = getattr(batch, "row_kernel_args", batch.kernel_args) if rows else batch.kernel_args  # (before the
    # chunked step, CraneBatch had only the crane-by-crane kernel's arguments)
    rng = np.random.default_rng(3)
    digests, statuses = [], set()
    for step in range(STEPS):
        cmd = rng.uniform(-1.0, 1.0, size=batch.cmd.shape) * [batch.config.max_acceleration, 0.2]
        if step % 7 == 3:
            cmd[:, 0] = batch.cmd[:, 0]  # a repeated command: no acceleration jump
        batch.cmd[:] = cmd
        step_kernel(*args)
        digests.append([hashlib.sha256(np.ascontiguousarray(getattr(batch, name)).tobytes()).hexdigest()[:16]
                        for name in ARRAYS])
        statuses.update(int(s) for s in batch.flags[:, F_STATUS])
    env.close()
    return digests, sorted(statuses)


def main() -> None:
    from crane_env.envs import kernel

    rows_step = getattr(kernel, "env_step_rows_serial", None) or kernel.env_step_serial  # (the name before chunks)
    data = {}
    for name, env_id, kwargs in CASES:
        digests, statuses = run(env_id, kwargs, rows_step, rows=True)
        data[name] = {"digests": digests, "statuses": statuses}
    OUT.write_text(json.dumps(data, indent=0) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
