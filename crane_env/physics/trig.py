"""``sin_cos(x)``: sine and cosine without a libm call, so that loops over many cranes stay vectorised.

numba compiles ``math.sin`` / ``math.cos`` to calls of the C library (this numba has no vector math library),
and a call inside a loop keeps LLVM from packing the loop into SIMD instructions.  ``sin_cos`` is plain
arithmetic without branches: the argument reduced by the nearest multiple of pi/2 (Cody-Waite, pi/2 split in
three parts as in fdlibm's ``__ieee754_rem_pio2``), then the minimax kernels of fdlibm / musl (``__sin``,
``__cos``, errors below 1 ulp on [-pi/4, pi/4]), and the quadrant's signs and swap as selects.

Accuracy (``tests/test_trig.py``): within 1 ulp of the C library's sin and cos for |x| <= 1e5 (the swing angle
and pi x_c / l_b are within a few radians); the reduction is exact enough to about |x| = 1e9 and meaningless
beyond (NaN for inf and NaN).
"""

from __future__ import annotations

import math

from ._jit import cached_njit

__all__ = ["sin_cos", "sin_cos_of"]

_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00  # first 33 bits of pi/2
_PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
_PIO2_2T = 2.02226624879595063154e-21  # pi/2 - (PIO2_1 + PIO2_2)
_ROUND = 6755399441055744.0  # 1.5 * 2^52: (t + ROUND) - ROUND rounds t to the nearest integer (|t| < 2^51)

_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10

_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@cached_njit(inline="always", error_model="numpy")
def sin_cos(x):
    """(sin x, cos x) for a float x, within 1 ulp of libm for |x| <= 1e5 (module docstring)."""
    fn = (x * _TWO_OVER_PI + _ROUND) - _ROUND
    # x - fn pi/2 in two doubles (r, rr), pi/2 in three parts: exact products for |fn| < 2^20
    t = x - fn * _PIO2_1
    w = fn * _PIO2_2
    r = t - w
    w = fn * _PIO2_2T - ((t - r) - w)
    y0 = r - w
    y1 = (r - y0) - w
    z = y0 * y0
    zz = z * z
    # musl __sin(y0, y1, 1)
    rs = _S2 + z * (_S3 + z * _S4) + z * zz * (_S5 + z * _S6)
    v = z * y0
    s = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * _S1)
    # musl __cos(y0, y1)
    rc = z * (_C1 + z * (_C2 + z * _C3)) + zz * zz * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    wc = 1.0 - hz
    c = wc + (((1.0 - wc) - hz) + (z * rc - y0 * y1))
    q = fn - 4.0 * ((fn * 0.25 + _ROUND) - _ROUND)  # fn mod 4 in {-2, ..., 2} (round to nearest)
    q = q + 4.0 if q < 0.0 else q  # 0, 1, 2, 3 (4 is 0 as well)
    odd = q == 1.0 or q == 3.0
    sin_x = c if odd else s
    cos_x = s if odd else c
    sin_x = -sin_x if q == 2.0 or q == 3.0 else sin_x
    cos_x = -cos_x if q == 1.0 or q == 2.0 else cos_x
    return sin_x, cos_x


@cached_njit(inline="always", error_model="numpy")
def sin_cos_of(x, fast_trig):
    """(sin x, cos x): the C library's, or with ``fast_trig`` the inline :func:`sin_cos` (within 1 ulp of it, and
    vectorisable), for the equations of the single env (``physics.equations``) and of the lanes alike, so that the
    two compute the same numbers.  ``fast_trig`` is the same for a whole loop, which the compiler unswitches."""
    if fast_trig:
        return sin_cos(x)
    return math.sin(x), math.cos(x)
