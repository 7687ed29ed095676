"""Integrator stability: the paper's eq. (18) bound for Newmark, and the paper's staggered one-pass scheme (§3) on its
linearised beam + cabin system, against a monolithic step (``python -m crane_env.studies.paper_numbers`` prints
them)."""

from __future__ import annotations

import math

import numpy as np

from crane_env.physics.params import CraneParams

__all__ = ["amplification_matrix", "newmark_sdof_spectral_radius", "staggered_analysis", "staggered_spectral_radius"]


def newmark_sdof_spectral_radius(omega_dt: float, gamma: float, beta: float) -> float:
    """Spectral radius of one Newmark step of u'' + omega^2 u = 0 (state u, v, a; dt = 1)."""
    w2 = omega_dt**2
    amp = np.zeros((3, 3))
    for j in range(3):
        s = np.zeros(3)
        s[j] = 1.0
        u, v, a = s
        u_p = u + v + (0.5 - beta) * a
        v_p = v + (1 - gamma) * a
        a1 = -w2 * u_p / (1 + beta * w2)
        amp[:, j] = (u_p + beta * a1, v_p + gamma * a1, a1)
    return float(np.max(np.abs(np.linalg.eigvals(amp))))


def _paper_linear_matrices(params: CraneParams, trolley_position: float):
    """The paper's linearised beam+cabin system at rest (trolley parked, no swing), in its coordinates (q, z_d):
    beam  (M_b I + M_t phi phi^T + m_d d d^T) q'' + (C + c_d d d^T) q' + (K + k_d d d^T) q
              = d (m_d z'' + c_d z' + k_d z)
    cabin m_d z'' + c_d z' + k_d z = d.(m_d q'' + c_d q' + k_d q)        (eqs. 13, 15 and A.1)"""
    p = params
    i = p.mode_numbers
    phi = np.sin(i * math.pi * trolley_position / p.beam_length)
    d = np.sin(i * math.pi * p.cabin_position / p.beam_length)
    mt = p.girder_trolley_mass + p.girder_payload_mass
    md, kd, cd = p.cabin_mass, p.cabin_stiffness, p.cabin_damping
    Mb = p.modal_mass * np.eye(p.n_modes) + mt * np.outer(phi, phi) + md * np.outer(d, d)
    Cb = np.diag(p.modal_damping) + cd * np.outer(d, d)
    Kb = np.diag(p.modal_stiffness) + kd * np.outer(d, d)
    return Mb, Cb, Kb, d, md, cd, kd


def _newmark_linear_step(M, C, K, f1, u, v, a, dt, beta=0.25, gamma=0.5):
    up = u + dt * v + dt * dt * (0.5 - beta) * a
    vp = v + dt * (1 - gamma) * a
    a1 = np.linalg.solve(M + gamma * dt * C + beta * dt * dt * K, f1 - C @ vp - K @ up)
    return up + beta * dt * dt * a1, vp + gamma * dt * a1, a1


def _coupled_matrices(Mb, Cb, Kb, d, md, cd, kd):
    """The paper's linearised beam+cabin system as one (N+1)-dof system in (q, z_d)."""
    col = d[:, None]
    row = d[None, :]
    M = np.block([[Mb, -md * col], [-md * row, np.array([[md]])]])
    C = np.block([[Cb, -cd * col], [-cd * row, np.array([[cd]])]])
    K = np.block([[Kb, -kd * col], [-kd * row, np.array([[kd]])]])
    return M, C, K


def amplification_matrix(cabin_stiffness: float, dt: float, n_modes: int = 5, staggered: bool = True):
    """One step of the paper's §3 procedure on its linearised beam+cabin system (trolley and payload parked at
    midspan, no swing) as a matrix on the state (q, q', q'', z_d, z_d', z_d''): (1) Newmark on the beam (eq. 16)
    with the cabin force of F(t) (A.1) taken from the previous step, (2) Newmark on the cabin (15) with the new
    beam state.  staggered=False: one Newmark step of the coupled system, as crane_env does.
    Also returns the exact continuous eigenvalues of the system."""
    p = CraneParams(n_modes=n_modes, cabin_stiffness=cabin_stiffness)
    Mb, Cb, Kb, d, md, cd, kd = _paper_linear_matrices(p, 0.5 * p.beam_length)
    M, C, K = _coupled_matrices(Mb, Cb, Kb, d, md, cd, kd)
    n = n_modes
    size = 3 * n + 3
    amp = np.zeros((size, size))
    for j in range(size):
        s = np.zeros(size)
        s[j] = 1.0
        q, dq, ddq = s[:n], s[n:2 * n], s[2 * n:3 * n]
        z, dz, ddz = s[3 * n:3 * n + 1], s[3 * n + 1:3 * n + 2], s[3 * n + 2:]
        if staggered:
            f_beam = d * (md * ddz[0] + cd * dz[0] + kd * z[0])  # cabin state of the previous step
            q1, dq1, ddq1 = _newmark_linear_step(Mb, Cb, Kb, f_beam, q, dq, ddq, dt)
            f_cab = np.array([d @ (md * ddq1 + cd * dq1 + kd * q1)])
            z1, dz1, ddz1 = _newmark_linear_step(np.array([[md]]), np.array([[cd]]), np.array([[kd]]), f_cab,
                                                 z, dz, ddz, dt)
        else:
            u1, v1, a1 = _newmark_linear_step(M, C, K, np.zeros(n + 1), np.r_[q, z], np.r_[dq, dz],
                                              np.r_[ddq, ddz], dt)
            q1, dq1, ddq1, z1, dz1, ddz1 = u1[:n], v1[:n], a1[:n], u1[n:], v1[n:], a1[n:]
        amp[:, j] = np.r_[q1, dq1, ddq1, z1, dz1, ddz1]
    m = n + 1
    state = np.block([[np.zeros((m, m)), np.eye(m)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return amp, np.linalg.eigvals(state)


def staggered_analysis(cabin_stiffness: float, dt: float, n_modes: int = 5, staggered: bool = True) -> dict:
    """Spectral radius of one step (> 1: unstable), the largest growth rate [1/s], and the damping ratio the
    scheme gives the fundamental mode (from the step's eigenvalue nearest the exact fundamental frequency)
    against the exact one."""
    amp, exact = amplification_matrix(cabin_stiffness, dt, n_modes, staggered)
    lam = np.linalg.eigvals(amp)
    rho = float(np.max(np.abs(lam)))
    lam = lam[np.abs(lam) > 1e-9].astype(complex)
    s = np.log(lam) / dt
    s = s[s.imag >= -1e-12]
    exact = exact[exact.imag > 0]
    fund = exact[np.argmin(exact.imag)]
    k = int(np.argmin(np.abs(s - fund)))
    return {
        "rho": rho,
        "max_growth_per_s": float(s.real.max()),
        "growth_frequency": float(abs(s[np.argmax(s.real)].imag)),
        "omega_1": float(fund.imag),
        "zeta_1_exact": float(-fund.real / abs(fund)),
        "zeta_1_scheme": float(-s[k].real / abs(s[k])),
        "omega_1_scheme": float(abs(s[k].imag)),
    }


def staggered_spectral_radius(cabin_stiffness: float, dt: float, n_modes: int = 5, staggered: bool = True) -> float:
    return staggered_analysis(cabin_stiffness, dt, n_modes, staggered)["rho"]
