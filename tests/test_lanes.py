"""The lane form of the Newmark substep (crane_env.physics.lanes) reproduces the scalar one bit for bit, lane by
lane: the same accelerations, coordinates and Newton iteration counts, for mixed cranes (linear and nonlinear
swing, with and without cabin, hoisting, a force on the payload) in full and partial chunks; a lane that fails
(diverges, or runs out of iterations) reports what the scalar code reports and does not disturb the others."""

import numpy as np
import pytest
from crane_env.physics import lanes
from crane_env.physics.equations import STATUS_NON_FINITE, STATUS_NOT_CONVERGED

NEWMARK = (0.02, 0.25, 0.5, 1e-10, 25)  # dt, beta, gamma, tol, max_iter


def _assert_same(chunks, y, dy, ddy, iters, n):
    batch = y.shape[0]
    for name, values in (("y", y), ("dy", dy), ("ddy", ddy)):
        for i in range(n + 2):
            got = lanes.column(chunks[1], lanes.array_row(name) + i, batch)
            np.testing.assert_array_equal(got, values[:, i], err_msg=f"{name}[{i}]")
    np.testing.assert_array_equal(lanes.column(chunks[0], lanes.R_ITERS, batch), iters)


@pytest.mark.parametrize("batch, n, resolve, parallel", [(1, 5, False, False), (45, 5, True, False),
                                                          (70, 3, False, True), (64, 5, True, True)])
def test_lanes_reproduce_the_scalar_substep_bit_for_bit(batch, n, resolve, parallel):
    if parallel:  # the vector env's threading layer (numba fixes its layer at the first threaded call)
        from crane_env.envs.vector_env import select_threading_layer

        select_threading_layer()
    pk, inputs, y, dy, ddy, work = lanes.sample_cranes(batch, n, seed=batch + n)
    chunks = lanes.to_chunks(pk, inputs, y, dy, ddy, n)
    iters = np.zeros(batch, dtype=np.int64)
    lanes.scalar_substeps(pk, inputs, y, dy, ddy, work, *NEWMARK, 12, resolve, iters)
    lanes.run_substeps(chunks, n, batch, *NEWMARK, 12, resolve, parallel)
    _assert_same(chunks, y, dy, ddy, iters, n)
    if batch > 1:
        assert len(set(iters)) > 1  # the lanes did not all converge together: the masking was exercised
    assert np.abs(y[:, n]).max() > 0.01  # the payloads swing


def test_a_failing_lane_reports_the_scalar_status_and_leaves_the_others_alone():
    """With 2 Newton iterations allowed, the lanes that need 3 run out (STATUS_NOT_CONVERGED); an infinite force
    makes one lane non-finite; every other lane is exactly what the scalar code computes."""
    n, batch = 5, 40
    pk, inputs, y, dy, ddy, work = lanes.sample_cranes(batch, n, seed=3)
    inputs[7, 6] = np.inf  # an infinite force on the payload: non-finite accelerations
    chunks = lanes.to_chunks(pk, inputs, y, dy, ddy, n)
    iters = np.zeros(batch, dtype=np.int64)
    dt, beta, gamma, tol, _ = NEWMARK
    lanes.scalar_substeps(pk, inputs, y, dy, ddy, work, dt, beta, gamma, tol, 2, 1, False, iters)
    lanes.run_substeps(chunks, n, batch, dt, beta, gamma, tol, 2, 1, False)
    got = lanes.column(chunks[0], lanes.R_ITERS, batch)
    np.testing.assert_array_equal(got, iters)
    assert iters[7] == STATUS_NON_FINITE
    assert STATUS_NOT_CONVERGED in set(iters) and 2 in set(iters)
    ok = iters > 0
    for name, values in (("y", y), ("dy", dy), ("ddy", ddy)):
        for i in range(n + 2):
            np.testing.assert_array_equal(lanes.column(chunks[1], lanes.array_row(name) + i, batch)[ok], values[ok, i])


def test_mode_count_outside_the_kernel_range_is_refused():
    with pytest.raises(ValueError, match=rf"n_modes in \[1, {lanes.MAX_MODES}\], got {lanes.MAX_MODES + 1}"):
        lanes.chunk_arrays(4, lanes.MAX_MODES + 1)


def test_a_nan_acceleration_is_a_failure_not_a_convergence():
    """max() drops a NaN (max(0.0, nan) == 0.0), so a NaN correction once passed the convergence test as
    'converged': both forms now report STATUS_NON_FINITE."""
    n, batch = 5, 3
    pk, inputs, y, dy, ddy, work = lanes.sample_cranes(batch, n, seed=5)
    inputs[1, 6] = np.nan
    chunks = lanes.to_chunks(pk, inputs, y, dy, ddy, n)
    iters = np.zeros(batch, dtype=np.int64)
    lanes.scalar_substeps(pk, inputs, y, dy, ddy, work, *NEWMARK, 1, False, iters)
    lanes.run_substeps(chunks, n, batch, *NEWMARK, 1, False)
    assert iters[1] == STATUS_NON_FINITE
    np.testing.assert_array_equal(lanes.column(chunks[0], lanes.R_ITERS, batch), iters)


def test_the_inline_sine_and_cosine_give_the_same_motion_to_round_off():
    """fast_trig (trig.sin_cos, within 1 ulp of libm) changes the substep's result only at round-off level."""
    n, batch = 5, 50
    pk, inputs, y, dy, ddy, _ = lanes.sample_cranes(batch, n, seed=11)
    exact = lanes.to_chunks(pk, inputs, y, dy, ddy, n)
    fast = lanes.to_chunks(pk, inputs, y, dy, ddy, n)
    lanes.run_substeps(exact, n, batch, *NEWMARK, 12, True)
    lanes.run_substeps(fast, n, batch, *NEWMARK, 12, True, fast_trig=True)
    for name in ("y", "dy", "ddy"):
        for i in range(n + 2):
            a = lanes.column(exact[1], lanes.array_row(name) + i, batch)
            b = lanes.column(fast[1], lanes.array_row(name) + i, batch)
            scale = np.abs(a).max() + 1e-300
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * scale, err_msg=f"{name}[{i}]")
    assert not all(np.array_equal(lanes.column(exact[1], lanes.array_row("ddy") + i, batch),
                                  lanes.column(fast[1], lanes.array_row("ddy") + i, batch)) for i in range(n + 2))
