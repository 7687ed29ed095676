"""The ideal crane reproduces, bit for bit, what the code gave before the field conditions existed
(``tests/reference/ideal_crane.npz``, written by ``tests/reference/make_reference.py`` at commit d422ca8): with
hoisting, the drive model, sensors and disturbances all off, nothing of the paper's crane may change.  The envs
compute it with the C library's sine and cosine (``fast_trig=False``; ``simulate`` always does); with their
default inline sine and cosine (within 1 ulp) the same episodes agree to round-off."""

import numpy as np
import pytest
from reference.make_reference import OUT, episode, vector

from crane_env import CraneParams, TrapezoidalProfile, simulate

REFERENCE = np.load(OUT)


def assert_close(name, value, rtol=1e-11):
    """Within ``rtol`` of the reference, relative to the reference quantity's largest magnitude (the inline sine
    and cosine differ from libm's by at most 1 ulp; the crane is not chaotic over these episodes: measured 4e-13
    at most, session 9)."""
    if np.asarray(value).dtype.kind in "USO":  # names: the same
        assert_same(name, value)
        return
    ref = REFERENCE[name].astype(float)
    assert value.shape == ref.shape, f"{name}: shape {value.shape} != reference {ref.shape}"
    scale = max(float(np.max(np.abs(ref))), 1e-300)
    diff = float(np.max(np.abs(value.astype(float) - ref)))
    assert diff <= rtol * scale, f"{name}: max |diff| {diff:.3g} > {rtol:g} x {scale:.3g}"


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
    for key, value in episode(env_id, 300, seed=7, keys=keys, fast_trig=False).items():
        assert_same(f"env_{name}_{key}", value)


def test_vector_env_reproduces_the_reference_bit_for_bit():
    for key, value in vector("LadleCraneRandom-v0", 4, 200, seed=11, fast_trig=False).items():
        assert_same(f"vector_random_{key}", value)


@pytest.mark.parametrize("name, env_id", [("ideal", "LadleCrane-v0"), ("random", "LadleCraneRandom-v0")])
def test_env_episodes_with_the_inline_sine_agree_with_the_reference_to_round_off(name, env_id):
    keys = REFERENCE[f"env_{name}_info_keys"].tolist()
    for key, value in episode(env_id, 300, seed=7, keys=keys).items():
        if key == "newton_iterations":  # a count: may differ by one where the tolerance test is on the edge
            assert np.max(np.abs(value - REFERENCE[f"env_{name}_{key}"])) <= 1, key
            continue
        assert_close(f"env_{name}_{key}", value)


def test_vector_env_with_the_inline_sine_agrees_with_the_reference_to_round_off():
    for key, value in vector("LadleCraneRandom-v0", 4, 200, seed=11).items():
        assert_close(f"vector_random_{key}", value)
