"""The Newmark substep of many cranes at once, with the batch innermost (issue 14's kernel, first part).

:func:`crane_env.physics.equations.newmark_substep` advances one crane; its loops run over the N beam modes, so
the compiler sees 5-long loops and a Newton loop per crane and emits scalar code.  Here ``LANES`` cranes of a
*chunk* are stored side by side: every quantity of the chunk is a row of ``LANES`` numbers (one per crane, a
"lane"), and every loop's innermost index is the lane.  Each row operation is then one stride-1 loop over the
lanes, which LLVM turns into packed SIMD instructions (4 doubles per AVX2 instruction).

A chunk is two arrays of rows of ``LANES`` float64 numbers, row r of lane l at ``r * LANES + l``
(:func:`chunk_arrays` makes them, (chunks, rows, LANES) each).  The rows are :data:`CHUNK`'s: in the first array
the inputs of the substep (trolley kinematics, pendulum length and its rates, force per payload mass, all at the
end of the substep), the per-lane Newton bookkeeping and scratch, the packed parameters' header; in the second
the per-mode arrays (the packed parameters' modal stiffness, damping and cabin mode shape, the coordinates y, dy,
ddy and the Newton/Newmark scratch vectors), ``ARRAY_ROWS`` rows each.

The arithmetic of each lane is the scalar code's, operation for operation and in the same order (the sums run
over the modes in the same order; no fast-math, no fused multiply-add the scalar code does not have), so every
lane reproduces ``newmark_substep`` / ``initial_acceleration`` bit for bit (``tests/test_lanes.py``).  The lanes
iterate Newton together: a lane that has converged keeps its acceleration (a select, not an update), so its
result and its iteration count are what it would get alone; the chunk stops when every lane has converged,
failed or run out of iterations.

What makes LLVM vectorise (measured, ``benchmarks/bench_lanes.py``):

* the lane count ``LANES`` and the position of every row are compile-time constants (each trailing array has
  ``ARRAY_ROWS`` rows whatever N is; N is only a loop bound), so the distance between any two rows of an array
  is known;
* every index is unsigned (``np.uint64``), so numba emits no negative-index wraparound, a select that makes an
  address look non-affine to the vectoriser ("unsafe indirect dependence");
* the per-crane rows and the per-mode rows are two arrays: a mode row's position depends on the mode index, and
  within one array its distance to a per-crane row would be unknown ("unsafe dependent memory operations");
  across two arrays the compiler checks the overlap once at run time;
* every select takes values already loaded (no load inside a branch), ``error_model="numpy"`` (no Python
  ZeroDivisionError checks), and the sine/cosine either in loops of their own (libm calls: bit for bit the scalar
  code) or inline (``trig.sin_cos``, ``fast_trig=True``).

LLVM's remarks (``-pass-remarks-missed=loop-vectorize``) then report every row loop vectorised (4 doubles, AVX2),
except the per-lane convergence bookkeeping.  ``benchmarks/bench_lanes.py`` measures it beside the scalar code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ._jit import cached_njit
from .equations import (
    STATUS_NON_FINITE,
    STATUS_NOT_CONVERGED,
    coupled_corrections,
    initial_acceleration,
    newmark_substep,
    static_state,
    work_size,
)
from .layout import Layout
from .trig import sin_cos_of as _sin_cos
from .params import (
    P_CABIN,
    P_CD,
    P_G,
    P_HEADER,
    P_KD,
    P_LB,
    P_MODAL_MASS,
    P_NONLINEAR,
    P_PAYLOAD,
    P_TROLLEY,
    PACKED,
    CraneParams,
)

__all__ = ["CHUNK", "LANES", "MAX_MODES", "array_row", "chunk_arrays", "initial_acceleration_chunk",
           "newmark_substep_chunk", "put_params", "run_substeps"]

#: Cranes per chunk (the SIMD lanes of one row loop; 32 doubles = 8 AVX2 registers per row).
LANES = 32

_TEMPORARIES = ("sum_phi_ddq", "sum_convective", "sum_cabin_ddq", "sin_a", "cos_a", "load", "sq", "jtt", "st_eff",
                "jrr", "cabin_force", "ey0", "ea", "ed", "dy0", "da", "dd", "c_a", "c_d", "amax", "dmax", "check")
#: The rows of a chunk.  Inputs: x_c, v_c, a_c [m, m/s, m/s^2] (trolley), l, l', l'' (pendulum length), f = F/m_p
#: [m/s^2]; ``active`` (1: iterate this lane), ``iterations`` (Newton iterations of the last substep, or a
#: negative ``equations.STATUS_*``), ``mask`` (lanes to re-solve in ``lanes_initial_acceleration``); scratch;
#: the packed parameters' header.  The per-mode arrays (the packed parameters' modal arrays, then y, dy, ddy and the
#: scratch vectors) are a second array, ARRAY_ROWS rows each (n + 2 used; the modal ones use n).
CHUNK = Layout("trolley_position", "trolley_velocity", "trolley_acceleration", "pendulum_length", "pendulum_rate",
               "pendulum_acceleration", "force_per_mass", "active", "iterations", "mask", *_TEMPORARIES,
               ("params", P_HEADER),
               arrays=(*PACKED.arrays, "y", "dy", "ddy", "phi", "dphi", "ddphi", "e", "inv", "res", "delta",
                       "y_pred", "dy_pred"))

R_XC = CHUNK.index("trolley_position")
R_VC = CHUNK.index("trolley_velocity")
R_AC = CHUNK.index("trolley_acceleration")
R_LP = CHUNK.index("pendulum_length")
R_LPD = CHUNK.index("pendulum_rate")
R_LPDD = CHUNK.index("pendulum_acceleration")
R_FP = CHUNK.index("force_per_mass")
R_ACTIVE = CHUNK.index("active")
R_ITERS = CHUNK.index("iterations")
R_MASK = CHUNK.index("mask")
R_AQDD = CHUNK.index("sum_phi_ddq")
R_CONV = CHUNK.index("sum_convective")
R_DQDD = CHUNK.index("sum_cabin_ddq")
R_SIN = CHUNK.index("sin_a")
R_COS = CHUNK.index("cos_a")
R_LOAD = CHUNK.index("load")
R_SQ = CHUNK.index("sq")
R_JTT = CHUNK.index("jtt")
R_STEFF = CHUNK.index("st_eff")
R_JRR = CHUNK.index("jrr")
R_CF = CHUNK.index("cabin_force")
R_EY0 = CHUNK.index("ey0")
R_EA = CHUNK.index("ea")
R_ED = CHUNK.index("ed")
R_DY0 = CHUNK.index("dy0")
R_DA = CHUNK.index("da")
R_DD = CHUNK.index("dd")
R_CA = CHUNK.index("c_a")
R_CD = CHUNK.index("c_d")
R_AMAX = CHUNK.index("amax")
R_DMAX = CHUNK.index("dmax")
R_CHECK = CHUNK.index("check")
R_P = CHUNK.index("params")


#: Rows reserved for each per-mode array: the mode count is a run-time loop bound, but every row's position is a
#: compile-time constant (so the compiler knows no two rows overlap).  Hence at most MAX_MODES modes.  33, not 32:
#: arrays 33 x 256 bytes apart do not all fall on the same cache sets (multiples of 4 KiB would).
ARRAY_ROWS = 33
MAX_MODES = ARRAY_ROWS - 2


def array_row(name: str) -> int:
    """First row of the per-mode array ``name`` (``CHUNK.arrays``) in the second array of :func:`chunk_arrays`."""
    return CHUNK.array_offset(name, ARRAY_ROWS) - CHUNK.size


def _check_modes(n_modes: int) -> None:
    if not 1 <= n_modes <= MAX_MODES:
        raise ValueError(f"the batched kernel takes n_modes in [1, {MAX_MODES}], got {n_modes}")


def chunk_arrays(batch: int, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """Zeroed storage for ``batch`` cranes of ``n_modes`` modes (the last chunk's spare lanes stay unused): the
    per-crane numbers (chunks, CHUNK.size, LANES) and the per-mode arrays (chunks, len(CHUNK.arrays) * ARRAY_ROWS,
    LANES).  Two arrays, not one: a row of one whose position depends on the mode index would otherwise lie at an
    unknown distance from the per-crane rows, which stops the vectoriser."""
    _check_modes(n_modes)
    chunks = (batch + LANES - 1) // LANES
    return np.zeros((chunks, CHUNK.size, LANES)), np.zeros((chunks, len(CHUNK.arrays) * ARRAY_ROWS, LANES))


#: Index type of every access: unsigned, so numba emits no negative-index wraparound (a select the vectoriser
#: cannot see through).
_U = np.uint64


# Row offsets (in numbers, i.e. row * LANES) of the trailing arrays, for n modes: compile-time constants when n is.
@cached_njit(inline="always")
def _offsets(n):
    m = ARRAY_ROWS
    k0 = 0
    return (k0, k0 + m * LANES, k0 + 2 * m * LANES,  # modal stiffness, damping, cabin mode shape
            k0 + 3 * m * LANES, k0 + 4 * m * LANES, k0 + 5 * m * LANES,  # y, dy, ddy
            k0 + 6 * m * LANES, k0 + 7 * m * LANES, k0 + 8 * m * LANES,  # phi, phi', phi''
            k0 + 9 * m * LANES, k0 + 10 * m * LANES,  # e, 1/diag
            k0 + 11 * m * LANES, k0 + 12 * m * LANES,  # residual, Newton correction
            k0 + 13 * m * LANES, k0 + 14 * m * LANES)  # Newmark predictors


@cached_njit(error_model="numpy")
def _mode_values_chunk(S, bs, M, bm, n, nl, cv, cx, fast_trig):
    """What the residual needs from the trolley's position, speed and acceleration alone (computed once per
    Newton solve): phi, phi', phi'' at x_c (``mode_values``: the angle-addition recurrence), the vector e of the
    load's Jacobian and 1 / diag of the modal block."""
    K0, C0, _, _, _, _, PHI, DPHI, DDPHI, E, INV, _, _, _, _ = _offsets(n)
    P = R_P * LANES
    for j in range(nl):
        alpha = math.pi * S[_U(bs + R_XC * LANES + j)] / S[_U(bs + P + P_LB * LANES + j)]
        S[_U(bs + R_SIN * LANES + j)], S[_U(bs + R_COS * LANES + j)] = _sin_cos(alpha, fast_trig)
    for j in range(nl):
        M[_U(bm + PHI + j)] = S[_U(bs + R_SIN * LANES + j)]
        M[_U(bm + E + j)] = S[_U(bs + R_COS * LANES + j)]
    for j in range(nl):
        k = math.pi / S[_U(bs + P + P_LB * LANES + j)]
        M[_U(bm + DPHI + j)] = k * M[_U(bm + E + j)]
        M[_U(bm + DDPHI + j)] = -k * k * M[_U(bm + PHI + j)]
    for i in range(1, n):
        for j in range(nl):
            s1 = S[_U(bs + R_SIN * LANES + j)]
            c1 = S[_U(bs + R_COS * LANES + j)]
            # phi_i from phi_{i-1} and its cosine (stashed in e_{i-1})
            sp = M[_U(bm + PHI + (i - 1) * LANES + j)]
            cp = M[_U(bm + E + (i - 1) * LANES + j)]
            s = sp * c1 + cp * s1
            c = cp * c1 - sp * s1
            k = (i + 1) * math.pi / S[_U(bs + P + P_LB * LANES + j)]
            M[_U(bm + PHI + i * LANES + j)] = s
            M[_U(bm + DPHI + i * LANES + j)] = k * c
            M[_U(bm + DDPHI + i * LANES + j)] = -k * k * s
            M[_U(bm + E + i * LANES + j)] = c
    for i in range(n):
        for j in range(nl):
            vc = S[_U(bs + R_VC * LANES + j)]
            ac = S[_U(bs + R_AC * LANES + j)]
            dph = M[_U(bm + DPHI + i * LANES + j)]
            M[_U(bm + E + i * LANES + j)] = (M[_U(bm + PHI + i * LANES + j)] + cv * 2.0 * vc * dph
                                             + cx * (ac * dph + (vc * vc) * M[_U(bm + DDPHI + i * LANES + j)]))
            M[_U(bm + INV + i * LANES + j)] = 1.0 / (S[_U(bs + P + P_MODAL_MASS * LANES + j)]
                                                     + cv * M[_U(bm + C0 + i * LANES + j)]
                                                     + cx * M[_U(bm + K0 + i * LANES + j)])


@cached_njit(error_model="numpy")
def _residual_and_solve(S, bs, M, bm, n, nl, cv, cx, fast_trig):
    """Lane form of ``equations._residual_and_solve``: the residual into the ``res`` rows and the Newton
    correction into the ``delta`` rows, for the lanes 0..nl-1 of the chunk at offset ``b`` (after
    :func:`_mode_values_chunk` at the same trolley kinematics)."""
    K0, C0, D0, Y, DY, DDY, PHI, DPHI, DDPHI, E, INV, RES, DEL, _, _ = _offsets(n)
    P = R_P * LANES
    for j in range(nl):
        S[_U(bs + R_AQDD * LANES + j)] = 0.0
        S[_U(bs + R_CONV * LANES + j)] = 0.0
        S[_U(bs + R_DQDD * LANES + j)] = 0.0
    for i in range(n):
        for j in range(nl):
            vc = S[_U(bs + R_VC * LANES + j)]
            ac = S[_U(bs + R_AC * LANES + j)]
            dph = M[_U(bm + DPHI + i * LANES + j)]
            S[_U(bs + R_AQDD * LANES + j)] += M[_U(bm + PHI + i * LANES + j)] * M[_U(bm + DDY + i * LANES + j)]
            S[_U(bs + R_CONV * LANES + j)] += (2.0 * vc * dph * M[_U(bm + DY + i * LANES + j)]
                                          + (ac * dph + (vc * vc) * M[_U(bm + DDPHI + i * LANES + j)])
                                          * M[_U(bm + Y + i * LANES + j)])
            S[_U(bs + R_DQDD * LANES + j)] += M[_U(bm + D0 + i * LANES + j)] * M[_U(bm + DDY + i * LANES + j)]
    for j in range(nl):
        S[_U(bs + R_SIN * LANES + j)], S[_U(bs + R_COS * LANES + j)] = _sin_cos(M[_U(bm + Y + n * LANES + j)], fast_trig)
    for j in range(nl):
        mp = S[_U(bs + P + P_PAYLOAD * LANES + j)]
        mt = S[_U(bs + P + P_TROLLEY * LANES + j)] + mp
        md = S[_U(bs + P + P_CABIN * LANES + j)]
        g = S[_U(bs + P + P_G * LANES + j)]
        kd = S[_U(bs + P + P_KD * LANES + j)]
        cd = S[_U(bs + P + P_CD * LANES + j)]
        nonlinear = S[_U(bs + P + P_NONLINEAR * LANES + j)] > 0.5
        ac = S[_U(bs + R_AC * LANES + j)]
        lp = S[_U(bs + R_LP * LANES + j)]
        lpd = S[_U(bs + R_LPD * LANES + j)]
        lpdd = S[_U(bs + R_LPDD * LANES + j)]
        fp = S[_U(bs + R_FP * LANES + j)]
        th = M[_U(bm + Y + n * LANES + j)]
        thd = M[_U(bm + DY + n * LANES + j)]
        thdd = M[_U(bm + DDY + n * LANES + j)]
        r = M[_U(bm + Y + (n + 1) * LANES + j)]
        rd = M[_U(bm + DY + (n + 1) * LANES + j)]
        rdd = M[_U(bm + DDY + (n + 1) * LANES + j)]
        u = S[_U(bs + R_AQDD * LANES + j)] + S[_U(bs + R_CONV * LANES + j)]
        cabin_force = md * (S[_U(bs + R_DQDD * LANES + j)] + rdd - g)
        st = S[_U(bs + R_SIN * LANES + j)]
        ct = S[_U(bs + R_COS * LANES + j)]
        # Both forms are computed and one is selected (a branch per lane would stop the vectoriser).
        pend_nl = -mp * lp * (st * thdd + ct * thd * thd) + mp * (lpdd * ct - 2.0 * lpd * thd * st)
        sq_nl = (-mp * lp * (st + cx * (ct * thdd - st * thd * thd) + cv * 2.0 * ct * thd)
                 - mp * (lpdd * st * cx + 2.0 * lpd * (cv * st + cx * ct * thd)))
        rth_nl = lp * thdd + ac * ct + (g - u) * st + 2.0 * lpd * thd - fp * ct
        jtt_nl = lp + cx * (-ac * st + (g - u) * ct + fp * st) + cv * 2.0 * lpd
        pend_l = mp * lpdd
        rth_l = lp * thdd + ac + g * th + 2.0 * lpd * thd - fp
        jtt_l = lp + cx * g + cv * 2.0 * lpd
        pend = pend_nl if nonlinear else pend_l
        S[_U(bs + R_SQ * LANES + j)] = sq_nl if nonlinear else 0.0
        M[_U(bm + RES + n * LANES + j)] = rth_nl if nonlinear else rth_l
        S[_U(bs + R_JTT * LANES + j)] = jtt_nl if nonlinear else jtt_l
        S[_U(bs + R_STEFF * LANES + j)] = st if nonlinear else 0.0
        S[_U(bs + R_LOAD * LANES + j)] = mt * (u - g) + pend
        S[_U(bs + R_CF * LANES + j)] = cabin_force
        has_cabin = md > 0.0
        r_cabin = cabin_force + cd * rd + kd * r
        j_cabin = md + cv * cd + cx * kd
        M[_U(bm + RES + (n + 1) * LANES + j)] = r_cabin if has_cabin else rdd
        S[_U(bs + R_JRR * LANES + j)] = j_cabin if has_cabin else 1.0
        S[_U(bs + R_EY0 * LANES + j)] = 0.0
        S[_U(bs + R_EA * LANES + j)] = 0.0
        S[_U(bs + R_ED * LANES + j)] = 0.0
        S[_U(bs + R_DY0 * LANES + j)] = 0.0
        S[_U(bs + R_DA * LANES + j)] = 0.0
        S[_U(bs + R_DD * LANES + j)] = 0.0
    for i in range(n):
        for j in range(nl):
            ph = M[_U(bm + PHI + i * LANES + j)]
            dvec = M[_U(bm + D0 + i * LANES + j)]
            res = (S[_U(bs + P + P_MODAL_MASS * LANES + j)] * M[_U(bm + DDY + i * LANES + j)]
                   + M[_U(bm + C0 + i * LANES + j)] * M[_U(bm + DY + i * LANES + j)]
                   + M[_U(bm + K0 + i * LANES + j)] * M[_U(bm + Y + i * LANES + j)] + ph * S[_U(bs + R_LOAD * LANES + j)]
                   + dvec * S[_U(bs + R_CF * LANES + j)])
            M[_U(bm + RES + i * LANES + j)] = res
            inv = M[_U(bm + INV + i * LANES + j)]
            e = M[_U(bm + E + i * LANES + j)]
            y0 = -res * inv
            ya = ph * inv
            yd = dvec * inv
            S[_U(bs + R_EY0 * LANES + j)] += e * y0
            S[_U(bs + R_EA * LANES + j)] += e * ya
            S[_U(bs + R_ED * LANES + j)] += e * yd
            S[_U(bs + R_DY0 * LANES + j)] += dvec * y0
            S[_U(bs + R_DA * LANES + j)] += dvec * ya
            S[_U(bs + R_DD * LANES + j)] += dvec * yd
    for j in range(nl):
        md = S[_U(bs + P + P_CABIN * LANES + j)]
        mt = S[_U(bs + P + P_TROLLEY * LANES + j)] + S[_U(bs + P + P_PAYLOAD * LANES + j)]
        sq = S[_U(bs + R_SQ * LANES + j)]
        jtt = S[_U(bs + R_JTT * LANES + j)]
        st_eff = S[_U(bs + R_STEFF * LANES + j)]
        jrr = S[_U(bs + R_JRR * LANES + j)]
        r_th = M[_U(bm + RES + n * LANES + j)]
        r_r = M[_U(bm + RES + (n + 1) * LANES + j)]
        ea = S[_U(bs + R_EA * LANES + j)]
        ed = S[_U(bs + R_ED * LANES + j)]
        da = S[_U(bs + R_DA * LANES + j)]
        dd = S[_U(bs + R_DD * LANES + j)]
        c_a, c_d, d_th, d_r = coupled_corrections(mt, md, sq, st_eff, jtt, jrr, r_th, r_r,
                                                  S[_U(bs + R_EY0 * LANES + j)], ea, ed,
                                                  S[_U(bs + R_DY0 * LANES + j)], da, dd)
        S[_U(bs + R_CA * LANES + j)] = c_a
        S[_U(bs + R_CD * LANES + j)] = c_d
        M[_U(bm + DEL + n * LANES + j)] = d_th
        M[_U(bm + DEL + (n + 1) * LANES + j)] = d_r
    for i in range(n):
        for j in range(nl):
            M[_U(bm + DEL + i * LANES + j)] = ((-M[_U(bm + RES + i * LANES + j)]
                                           - M[_U(bm + PHI + i * LANES + j)] * S[_U(bs + R_CA * LANES + j)]
                                           - M[_U(bm + D0 + i * LANES + j)] * S[_U(bs + R_CD * LANES + j)])
                                          * M[_U(bm + INV + i * LANES + j)])


@cached_njit(error_model="numpy")
def initial_acceleration_chunk(S, bs, M, bm, n, nl, fast_trig=False):
    """Lane form of ``equations.initial_acceleration`` for the lanes whose ``mask`` row is set: their ddy
    becomes the solution of the equations of motion at (y, dy) and the chunk's inputs; other lanes keep ddy."""
    _, _, _, _, _, DDY, _, _, _, _, _, _, DEL, _, _ = _offsets(n)
    m = n + 2
    for i in range(m):
        for j in range(nl):
            kept = M[_U(bm + DDY + i * LANES + j)]
            M[_U(bm + DDY + i * LANES + j)] = 0.0 if S[_U(bs + R_MASK * LANES + j)] > 0.5 else kept
    _mode_values_chunk(S, bs, M, bm, n, nl, 0.0, 0.0, fast_trig)
    _residual_and_solve(S, bs, M, bm, n, nl, 0.0, 0.0, fast_trig)
    for i in range(m):
        for j in range(nl):
            masked = S[_U(bs + R_MASK * LANES + j)] > 0.5
            solved = M[_U(bm + DEL + i * LANES + j)]
            kept = M[_U(bm + DDY + i * LANES + j)]
            M[_U(bm + DDY + i * LANES + j)] = solved if masked else kept


@cached_njit(inline="always", error_model="numpy")
def _correct(M, bm, n, nl, cx, cv):
    """Lane form of ``newmark.newmark_correct``: y, dy from the predictors and ddy."""
    _, _, _, Y, DY, DDY, _, _, _, _, _, _, _, YP, DYP = _offsets(n)
    for i in range(n + 2):
        for j in range(nl):
            M[_U(bm + Y + i * LANES + j)] = M[_U(bm + YP + i * LANES + j)] + cx * M[_U(bm + DDY + i * LANES + j)]
            M[_U(bm + DY + i * LANES + j)] = M[_U(bm + DYP + i * LANES + j)] + cv * M[_U(bm + DDY + i * LANES + j)]


@cached_njit(error_model="numpy")
def newmark_substep_chunk(S, bs, M, bm, n, nl, dt, beta, gamma, tol, max_iter, fast_trig=False):
    """Lane form of ``equations.newmark_substep`` for the ``active`` lanes 0..nl-1 of the chunk at offset b: on
    entry (y, dy, ddy) is each lane's state at the start of the substep and the input rows hold the trolley,
    pendulum and force at its end; on return the state at the end, and the ``iterations`` row holds each active
    lane's Newton iterations (or STATUS_NOT_CONVERGED / STATUS_NON_FINITE: that lane's state is then garbage).
    Lanes inactive on entry are left as they are (their arithmetic runs, their results are not kept)."""
    _, _, _, Y, DY, DDY, _, _, _, _, _, _, DEL, YP, DYP = _offsets(n)
    m = n + 2
    c_y = dt * dt * (0.5 - beta)
    c_v = dt * (1.0 - gamma)
    cx = beta * dt * dt
    cv = gamma * dt
    for i in range(m):
        for j in range(nl):
            M[_U(bm + YP + i * LANES + j)] = (M[_U(bm + Y + i * LANES + j)] + dt * M[_U(bm + DY + i * LANES + j)]
                                         + c_y * M[_U(bm + DDY + i * LANES + j)])
            M[_U(bm + DYP + i * LANES + j)] = M[_U(bm + DY + i * LANES + j)] + c_v * M[_U(bm + DDY + i * LANES + j)]
    left = 0
    for j in range(nl):
        if S[_U(bs + R_ACTIVE * LANES + j)] > 0.5:
            left += 1
    for it in range(1, max_iter + 1):
        if left == 0:
            break
        _correct(M, bm, n, nl, cx, cv)
        if it == 1:
            _mode_values_chunk(S, bs, M, bm, n, nl, cv, cx, fast_trig)
        _residual_and_solve(S, bs, M, bm, n, nl, cv, cx, fast_trig)
        for j in range(nl):
            S[_U(bs + R_AMAX * LANES + j)] = 0.0
            S[_U(bs + R_DMAX * LANES + j)] = 0.0
            S[_U(bs + R_CHECK * LANES + j)] = 0.0
        for i in range(m):
            for j in range(nl):
                active = S[_U(bs + R_ACTIVE * LANES + j)] > 0.5
                old = M[_U(bm + DDY + i * LANES + j)]
                d = M[_U(bm + DEL + i * LANES + j)]
                new = old + d
                M[_U(bm + DDY + i * LANES + j)] = new if active else old
                S[_U(bs + R_AMAX * LANES + j)] = max(S[_U(bs + R_AMAX * LANES + j)], abs(new))
                S[_U(bs + R_DMAX * LANES + j)] = max(S[_U(bs + R_DMAX * LANES + j)], abs(d))
                S[_U(bs + R_CHECK * LANES + j)] += abs(new) + abs(d)
        left = 0
        for j in range(nl):
            if S[_U(bs + R_ACTIVE * LANES + j)] > 0.5:
                amax = S[_U(bs + R_AMAX * LANES + j)]
                dmax = S[_U(bs + R_DMAX * LANES + j)]
                if not math.isfinite(S[_U(bs + R_CHECK * LANES + j)]):
                    S[_U(bs + R_ACTIVE * LANES + j)] = 0.0
                    S[_U(bs + R_ITERS * LANES + j)] = STATUS_NON_FINITE
                elif dmax <= tol * (amax + 1.0):
                    S[_U(bs + R_ACTIVE * LANES + j)] = 0.0
                    S[_U(bs + R_ITERS * LANES + j)] = it
                else:
                    left += 1
    for j in range(nl):
        if S[_U(bs + R_ACTIVE * LANES + j)] > 0.5:  # ran out of iterations
            S[_U(bs + R_ACTIVE * LANES + j)] = 0.0
            S[_U(bs + R_ITERS * LANES + j)] = STATUS_NOT_CONVERGED
    _correct(M, bm, n, nl, cx, cv)


#: The packed parameters' per-mode arrays (the first rows of the second chunk array).
_PARAM_ARRAYS = len(PACKED.arrays)


@cached_njit
def put_params(S3, M3, b, p, n):
    """Crane b's packed parameters ``p`` (``CraneParams.packed()``, n modes) into its lane of the chunk arrays."""
    c = b // LANES
    j = b % LANES
    for k in range(P_HEADER):
        S3[c, R_P + k, j] = p[k]
    for a in range(_PARAM_ARRAYS):
        for i in range(n):
            M3[c, a * ARRAY_ROWS + i, j] = p[P_HEADER + a * n + i]


# ---- drivers over whole batches (tests and benchmarks; the env kernel calls the chunk functions) --------------
@cached_njit(inline="always", error_model="numpy")
def _substeps_of_chunk(S3, M3, c, n, batch, dt, beta, gamma, tol, max_iter, substeps, resolve, fast_trig):
    bs = max(0, c * S3.shape[1] * LANES)
    bm = max(0, c * M3.shape[1] * LANES)
    nl = min(LANES, batch - c * LANES)
    S = S3.reshape(S3.size)
    M = M3.reshape(M3.size)
    for _ in range(substeps):
        if resolve:
            initial_acceleration_chunk(S, bs, M, bm, n, nl, fast_trig)
        for j in range(nl):
            S[_U(bs + R_ACTIVE * LANES + j)] = 1.0
        newmark_substep_chunk(S, bs, M, bm, n, nl, dt, beta, gamma, tol, max_iter, fast_trig)


@cached_njit(error_model="numpy")
def _run_serial(S3, M3, n, batch, dt, beta, gamma, tol, max_iter, substeps, resolve, fast_trig):
    for c in range(S3.shape[0]):
        _substeps_of_chunk(S3, M3, c, n, batch, dt, beta, gamma, tol, max_iter, substeps, resolve, fast_trig)


@cached_njit(error_model="numpy", parallel=True)
def _run_parallel(S3, M3, n, batch, dt, beta, gamma, tol, max_iter, substeps, resolve, fast_trig):
    for c in prange(S3.shape[0]):
        _substeps_of_chunk(S3, M3, np.int64(c), n, batch, dt, beta, gamma, tol, max_iter, substeps, resolve, fast_trig)


def run_substeps(chunks, n, batch, dt, beta, gamma, tol, max_iter, substeps, resolve, parallel=False,
                 fast_trig=False):
    """``substeps`` Newmark substeps of the ``batch`` cranes in ``chunks`` (the pair of :func:`chunk_arrays`) at
    fixed inputs; with ``resolve`` each substep first re-solves the masked lanes' acceleration
    (``initial_acceleration_chunk``).  ``parallel``: threads over the chunks; ``fast_trig``: the inline sine and
    cosine (``trig.sin_cos``) instead of the C library's."""
    _check_modes(n)
    run = _run_parallel if parallel else _run_serial
    run(chunks[0], chunks[1], int(n), int(batch), float(dt), float(beta), float(gamma), float(tol), int(max_iter),
        int(substeps), bool(resolve), bool(fast_trig))


# ---- reference and test support ------------------------------------------------------------------------------
@cached_njit
def scalar_substeps(pk, inputs, y, dy, ddy, work, dt, beta, gamma, tol, max_iter, substeps, resolve, iters):
    """The same substeps crane by crane with the scalar ``equations`` functions (rows: packed parameters, the 7
    inputs of ``CHUNK``'s first rows, y, dy, ddy, work; ``iters`` gets each crane's last iteration count): the
    reference the lanes are tested and benchmarked against."""
    for _ in range(substeps):
        for b in range(y.shape[0]):
            xc, vc, ac, lp, lpd, lpdd, fp = inputs[b]
            if resolve:
                initial_acceleration(pk[b], xc, vc, ac, lp, lpd, lpdd, fp, y[b], dy[b], ddy[b], work[b])
            iters[b] = newmark_substep(pk[b], xc, vc, ac, lp, lpd, lpdd, fp, y[b], dy[b], ddy[b], dt, beta, gamma,
                                       tol, max_iter, work[b])


def sample_cranes(batch, n, seed):
    """Random cranes (tests and benchmarks), each at a consistent state (its acceleration solved) and with random inputs."""
    rng = np.random.default_rng(seed)
    pk = np.zeros((batch, PACKED.row_size(n)))
    inputs = np.zeros((batch, 7))
    y = np.zeros((batch, n + 2))
    dy, ddy, work = np.zeros_like(y), np.zeros_like(y), np.zeros((batch, work_size(n)))
    for b in range(batch):
        p = CraneParams(n_modes=n, nonlinear=bool(rng.random() < 0.75),
                        cabin_mass=0.0 if rng.random() < 0.25 else 2000.0, payload_mass=rng.uniform(5e3, 4e4),
                        rope_length=rng.uniform(3.0, 12.0))
        pk[b] = p.packed()
        hoisting = rng.random() < 0.5
        inputs[b] = [rng.uniform(2.0, 26.0), rng.uniform(-1.2, 1.2), rng.uniform(-0.5, 0.5), p.rope_length,
                     rng.uniform(-0.3, 0.3) * hoisting, rng.uniform(-0.2, 0.2) * hoisting, rng.uniform(-0.5, 0.5)]
        static_state(pk[b], inputs[b, 0], rng.uniform(-0.3, 0.3), y[b], dy[b])
        dy[b, n] = rng.uniform(-0.3, 0.3)
        initial_acceleration(pk[b], *inputs[b], y[b], dy[b], ddy[b], work[b])
    return pk, inputs, y, dy, ddy, work


def to_chunks(pk, inputs, y, dy, ddy, n):
    """The chunk arrays of cranes given as rows (as :func:`sample_cranes` returns them), every lane masked."""
    batch = y.shape[0]
    scalars, modes = chunk_arrays(batch, n)
    chunks = scalars.shape[0]

    def put(array, row, values):
        full = np.zeros(chunks * LANES)
        full[:batch] = values
        array[:, row, :] = full.reshape(chunks, LANES)

    for k in range(7):
        put(scalars, R_XC + k, inputs[:, k])
    for b in range(batch):
        put_params(scalars, modes, b, pk[b], n)
    for name, values in (("y", y), ("dy", dy), ("ddy", ddy)):
        for i in range(n + 2):
            put(modes, array_row(name) + i, values[:, i])
    put(scalars, R_MASK, 1.0)
    return scalars, modes


def column(array, row, batch):
    """Row ``row`` of every chunk, as one (batch,) array."""
    return array[:, row, :].reshape(-1)[:batch]
