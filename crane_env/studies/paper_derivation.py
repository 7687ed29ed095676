"""The paper's own equations (2)-(15) as printed, and the Lagrange equations of the paper's own energies (3)-(9),
symbolically (sympy), beside the derivation of ``crane_env.studies.derivation`` whose symbols and chain rule they
use.  ``docs/model.md`` lists where they differ; ``tests/test_derivation.py`` checks each difference."""

from __future__ import annotations

import functools
from types import SimpleNamespace

import sympy as sp

from .derivation import lagrange_rows, make_symbols, mode_shape

__all__ = ["paper_energies", "paper_lagrange_rows", "paper_printed_rows", "paper_symbols"]


# ---------------------------------------------------------------------------------------------------------------
# the paper's equations, as printed, and the Lagrange equations of the paper's own energies
@functools.lru_cache(maxsize=None)
def paper_symbols(n_modes: int) -> SimpleNamespace:
    """The paper's coordinates (q, theta, z_d) with z_d the cabin coordinate of eqs. (2), (3), (6), (15)."""
    S = make_symbols(n_modes)
    P = SimpleNamespace(**vars(S))
    P.z, P.dz, P.ddz = sp.symbols("z_d dz_d ddz_d", real=True)
    P.y = S.q + [S.th, P.z]
    P.dy = S.dq + [S.dth, P.dz]
    P.ddy = S.ddq + [S.ddth, P.ddz]
    return P


def paper_energies(n_modes: int, damping: str = "eq11"):
    """T, U, D of the paper's eqs. (3), (5)-(9), with the masses m_c, m_p multiplied by the load share s.

    damping: "eq11" uses c_i = 2 xi m_b omega_i (eq. 11, as printed, a per-length quantity);
    "eq13" uses the coefficient 2 xi m_b l_b omega_i that eq. (13) shows.
    """
    P = paper_symbols(n_modes)
    n = n_modes
    Mc, Mp, md = P.s * P.m_c, P.s * P.m_p, P.m_d
    phi_c = [mode_shape(i + 1, P.X, P) for i in range(n)]
    dphi_c = [sp.diff(mode_shape(i + 1, P.x, P), P.x).subs(P.x, P.X) for i in range(n)]
    phi_d = [mode_shape(i + 1, P.x_d, P) for i in range(n)]
    uc = P.V * sum(dphi_c[i] * P.q[i] for i in range(n)) + sum(phi_c[i] * P.dq[i] for i in range(n))
    wd_dot = sum(phi_d[i] * P.dq[i] for i in range(n))
    half = sp.Rational(1, 2)
    T_b = sp.Rational(1, 4) * P.m_b * P.l_b * sum(v**2 for v in P.dq)
    T_c = half * Mc * (P.V**2 + uc**2)
    T_p = half * Mp * (uc**2 + P.V**2 + P.l_p**2 * P.dth**2 + 2 * P.l_p * P.V * P.dth * sp.cos(P.th)
                       - 2 * P.l_p * P.dth * sp.sin(P.th) * uc)
    T_d = half * md * (wd_dot**2 - 2 * P.dz * wd_dot + P.dz**2)
    U_b = P.EI * sp.pi**4 / (4 * P.l_b**3) * sum((i + 1) ** 4 * P.q[i] ** 2 for i in range(n))
    U_d = half * P.k_d * (P.z - sum(phi_d[i] * P.q[i] for i in range(n))) ** 2
    W = (Mc + Mp) * P.g * sum(phi_c[i] * P.q[i] for i in range(n)) + Mp * P.g * P.l_p * sp.cos(P.th) \
        + md * P.g * P.z
    U = U_b + U_d - W
    omega = [(i + 1) ** 2 * sp.pi**2 / P.l_b**2 * sp.sqrt(P.EI / P.m_b) for i in range(n)]
    if damping == "eq11":
        c = [2 * P.xi * P.m_b * w for w in omega]
    elif damping == "eq13":
        c = [2 * P.xi * P.m_b * P.l_b * w for w in omega]
    else:
        raise ValueError(f"damping = {damping!r} must be 'eq11' or 'eq13'")
    D = half * sum(c[i] * P.dq[i] ** 2 for i in range(n)) + half * P.c_d * (P.dz - wd_dot) ** 2
    return T_b + T_c + T_p + T_d, U, D


def paper_lagrange_rows(n_modes: int, damping: str = "eq11"):
    """Lagrange's equations (12) of the paper's energies: rows for q_j, theta, z_d (unscaled)."""
    P = paper_symbols(n_modes)
    T, U, D = paper_energies(n_modes, damping)
    return lagrange_rows(T, U, D, P, P.y, P.dy, P.ddy)


def paper_printed_rows(n_modes: int, xc_term: str = "printed", damping_coefficient: str = "printed",
                       mass_factor=None):
    """The paper's eqs. (13), (14), (15) exactly as printed (masses m_c, m_p times the share s).

    xc_term: "printed" keeps eq. (13)'s x_c' in front of sum phi_i'(x_c) q_i; "corrected" puts x_c''.
    damping_coefficient: "printed" = 2 xi_j m_b l_b omega_j (eq. 13); "corrected" = xi_j m_b l_b omega_j
    (= 2 xi omega_j times the modal mass m_b l_b / 2).
    Rows: N beam rows (N), the swing row (14) (m/s^2, as printed), the cabin row (15) (N).
    """
    P = paper_symbols(n_modes)
    n = n_modes
    Mt = P.s * (P.m_c + P.m_p)
    Mp = P.s * P.m_p
    md, kd, cd = P.m_d, P.k_d, P.c_d
    x = P.x
    phi = [mode_shape(i + 1, P.X, P) for i in range(n)]
    dphi = [sp.diff(mode_shape(i + 1, x, P), x).subs(x, P.X) for i in range(n)]
    ddphi = [sp.diff(mode_shape(i + 1, x, P), x, 2).subs(x, P.X) for i in range(n)]
    d = [mode_shape(i + 1, P.x_d, P) for i in range(n)]
    omega = [(i + 1) ** 2 * sp.pi**2 / P.l_b**2 * sp.sqrt(P.EI / P.m_b) for i in range(n)]
    S_phi_ddq = sum(phi[i] * P.ddq[i] for i in range(n))
    S_d_ddq = sum(d[i] * P.ddq[i] for i in range(n))
    S_dphi_dq = sum(dphi[i] * P.dq[i] for i in range(n))
    S_d_dq = sum(d[i] * P.dq[i] for i in range(n))
    S_dphi_q = sum(dphi[i] * P.q[i] for i in range(n))
    S_ddphi_q = sum(ddphi[i] * P.q[i] for i in range(n))
    S_d_q = sum(d[i] * P.q[i] for i in range(n))
    xc_coef = {"printed": P.V, "corrected": P.A}[xc_term]
    dcoef = {"printed": 2, "corrected": 1}[damping_coefficient]
    pend = P.ddth * sp.sin(P.th) + P.dth**2 * sp.cos(P.th)
    rows = []
    for j in range(n):
        e = (sp.Rational(1, 2) * P.m_b * P.l_b * P.ddq[j] + Mt * phi[j] * S_phi_ddq + md * d[j] * S_d_ddq
             + 2 * Mt * phi[j] * P.V * S_dphi_dq + dcoef * P.xi * P.m_b * P.l_b * omega[j] * P.dq[j]
             + cd * d[j] * S_d_dq + Mt * phi[j] * (xc_coef * S_dphi_q + P.V**2 * S_ddphi_q)
             + kd * d[j] * S_d_q + P.EI * sp.pi**4 * (j + 1) ** 4 / (2 * P.l_b**3) * P.q[j]
             - Mt * P.g * phi[j] - kd * P.z * d[j] - Mp * P.l_p * phi[j] * pend - md * d[j] * P.ddz
             - cd * d[j] * P.dz)
        rows.append(sp.expand(e))
    bracket = (P.V * S_dphi_dq + S_phi_ddq) + P.A * S_dphi_q + P.V * (P.V * S_ddphi_q + S_dphi_dq)
    rows.append(sp.expand(P.l_p * P.ddth - bracket * sp.sin(P.th) + P.g * sp.sin(P.th) + P.A * sp.cos(P.th)))
    rows.append(sp.expand(md * (P.ddz - S_d_ddq) + kd * P.z - kd * S_d_q - md * P.g + cd * P.dz - cd * S_d_dq))
    return rows
