"""trig.sin_cos against the C library: within 1 ulp over the range the crane needs and far beyond it."""

import numpy as np
import pytest
from numba import njit

from crane_env.physics.trig import sin_cos


@njit
def _evaluate(x, s, c):
    for i in range(x.size):
        s[i], c[i] = sin_cos(x[i])


@pytest.mark.parametrize("low, high", [(-1e-3, 1e-3), (-np.pi, np.pi), (-40.0, 40.0), (-1e5, 1e5)])
def test_within_one_ulp_of_libm(low, high):
    x = np.random.default_rng(0).uniform(low, high, 200_000)
    s, c = np.empty_like(x), np.empty_like(x)
    _evaluate(x, s, c)
    for got, want in ((s, np.sin(x)), (c, np.cos(x))):
        ulps = np.abs(got - want) / np.spacing(np.abs(want))
        assert ulps.max() <= 1.0
        assert np.mean(got == want) > 0.9  # mostly the very same double


def test_special_values():
    x = np.array([0.0, -0.0, np.pi / 2, np.inf, -np.inf, np.nan])
    s, c = np.empty_like(x), np.empty_like(x)
    _evaluate(x, s, c)
    assert s[0] == 0.0 and c[0] == 1.0 and np.signbit(s[1])
    assert s[2] == 1.0 and abs(c[2]) < 1e-16
    assert np.all(np.isnan(s[3:])) and np.all(np.isnan(c[3:]))
