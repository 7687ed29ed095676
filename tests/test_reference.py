"""The ideal crane reproduces, bit for bit, what the code gave before the field conditions existed
(``tests/reference/ideal_crane.npz``, written by ``tests/reference/make_reference.py`` at commit d422ca8): with
hoisting, the drive model, sensors and disturbances all off, nothing of the paper's crane may change."""

import numpy as np
import pytest
from reference.make_reference import OUT, episode, vector

from crane_env import CraneParams, TrapezoidalProfile, simulate

REFERENCE = np.load(OUT)


def assert_same(name, value):
    ref = REFERENCE[name]
    assert value.shape == ref.shape, f"{name}: shape {value.shape} != reference {ref.shape}"
    if not np.array_equal(value, ref):
        diff = np.max(np.abs(value.astype(float) - ref.astype(float)))
        raise AssertionError(f"{name} differs from the pre-field-conditions reference (max |diff| = {diff:.3g})")


@pytest.mark.parametrize("name, params, kw", [("nominal", CraneParams(), {}),
                                              ("linear_swing", CraneParams(nonlinear=False),
                                               {"initial_swing_angle": 0.05})])
def test_simulate_reproduces_the_reference_bit_for_bit(name, params, kw):
    r = simulate(params, TrapezoidalProfile(2.25, 26.25, 1.2, 5.0), t_end=36.0, dt=0.02, **kw)
    assert_same(f"simulate_{name}_y", r.y[::3])
    assert_same(f"simulate_{name}_dy", r.dy[::3])
    assert_same(f"simulate_{name}_ddy", r.ddy[::3])
    assert_same(f"simulate_{name}_iters", r.newton_iterations)


@pytest.mark.parametrize("name, env_id", [("ideal", "LadleCrane-v0"), ("random", "LadleCraneRandom-v0")])
def test_env_episodes_reproduce_the_reference_bit_for_bit(name, env_id):
    keys = REFERENCE[f"env_{name}_info_keys"].tolist()
    for key, value in episode(env_id, 300, seed=7, keys=keys).items():
        assert_same(f"env_{name}_{key}", value)


def test_vector_env_reproduces_the_reference_bit_for_bit():
    for key, value in vector("LadleCraneRandom-v0", 4, 200, seed=11).items():
        assert_same(f"vector_random_{key}", value)
