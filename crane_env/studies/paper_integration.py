"""The paper's equations (13)-(15) integrated independently (scipy), to size each of its errors on the nominal move
(``python -m crane_env.studies.paper_numbers`` prints them)."""

from __future__ import annotations

import numpy as np

from crane_env.physics.equations import static_state
from crane_env.physics.params import CraneParams
from crane_env.physics.simulate import simulate

from .scenario import DT, START, paper_profile

__all__ = ["integrate_rows", "paper_equation_effects"]


def _segments(prof, t_end):
    knots = sorted({0.0, *[float(x) for x in _corner_times(prof)], t_end})
    return [(a, b) for a, b in zip(knots[:-1], knots[1:]) if b > a and a < t_end]


def _corner_times(prof):
    _, t_acc, t_cruise, t_dec = prof._phases
    t0 = prof.t_start
    return [t0, t0 + t_acc, t0 + t_acc + t_cruise, t0 + t_acc + t_cruise + t_dec]


def integrate_rows(rows, S, coords, rates, accels, params: CraneParams, prof, t_end: float, y0, dy0,
                   rtol: float = 1e-7):
    """Integrate rows(y, y', y'') = 0 (linear in y'') with scipy DOP853, segment by segment between the profile's
    corners (the trolley acceleration jumps there).  Returns t, Y (2n x steps), the accelerations on the grid."""
    from scipy.integrate import solve_ivp

    from . import derivation as de

    acc = de.ode_function(rows, S, coords, rates, accels)
    pv = de.param_values(params)
    m = len(coords)
    state = np.r_[y0, dy0]
    ts, ys, dds = [], [], []
    for a, b in _segments(prof, t_end):
        A = float(prof.acceleration(0.5 * (a + b)))

        def f(t, s, A=A):
            X = float(prof.position(t))
            V = float(prof.velocity(t))
            return np.r_[s[m:], acc(pv, X, V, A, s[:m], s[m:])]

        k = max(1, int(round((b - a) / DT)))
        grid = np.linspace(a, b, k + 1)
        sol = solve_ivp(f, (a, b), state, method="DOP853", rtol=rtol, atol=1e-12, t_eval=grid)
        if sol.status != 0:
            raise RuntimeError(sol.message)
        state = sol.y[:, -1]
        ts.append(sol.t[:-1])
        ys.append(sol.y[:, :-1])
        dds.append(np.array([f(tt, ss)[m:] for tt, ss in zip(sol.t[:-1], sol.y[:, :-1].T)]).T)
    ts.append(np.array([t_end]))
    ys.append(state[:, None])
    dds.append(f(t_end, state)[m:][:, None])
    return np.concatenate(ts), np.concatenate(ys, axis=1), np.concatenate(dds, axis=1)


def paper_equation_effects(n_modes: int = 3, cabin_stiffness: float = 1e8, initial_state: str = "static",
                           include_ours_scipy: bool = True, paper: bool = True) -> dict:
    """Peak midspan deflection [mm], and after the first second (past the start transient of the cabin)
    the peak |cabin acceleration| [m/s^2] and peak |spring stretch - static stretch| [mm], on the nominal
    move: our equations (simulate, and the sympy rows integrated by scipy) against the paper's (13)-(15) as
    printed and with its errors corrected one at a time.
    initial_state "static" (equilibrium) or "zero" (the paper's §3 start: every coordinate zero)."""
    from . import derivation as de

    from . import paper_derivation as pd

    p = CraneParams(n_modes=n_modes, cabin_stiffness=cabin_stiffness)
    n = n_modes
    prof = paper_profile(1.2)
    t_end = prof.duration
    mid = np.sin(np.arange(1, n + 1) * np.pi / 2).round(15)
    dvec = np.sin(np.arange(1, n + 1) * np.pi * p.cabin_position / p.beam_length)
    y0 = np.zeros(n + 2)
    dy0 = np.zeros(n + 2)
    if initial_state == "static":
        static_state(p.packed(), START, 0.0, y0, dy0)
    stretch0 = p.cabin_mass * p.gravity / p.cabin_stiffness

    def summary(t, w, cab_acc, stretch):
        late = t >= 1.0
        return (1e3 * float(np.max(w)), float(np.abs(cab_acc[late]).max()),
                1e3 * float(np.abs(stretch[late] - stretch0).max()))

    out = {}
    sim = simulate(p, prof, t_end=t_end, dt=DT, initial_state=initial_state)
    out["ours (simulate)"] = summary(sim.t, sim.midspan_deflection, sim.cabin_acceleration,
                                     sim.cabin_relative_displacement)
    S = de.make_symbols(n)
    if include_ours_scipy:
        t, Y, DD = integrate_rows(de.residual_rows(n), S, S.y, S.dy, S.ddy, p, prof, t_end, y0, dy0)
        out["ours (sympy rows, scipy)"] = summary(t, mid @ Y[:n], dvec @ DD[:n] + DD[n + 1], Y[n + 1])
    if not paper:
        return out
    P = pd.paper_symbols(n)
    z0 = y0.copy()
    if initial_state == "static":
        z0[n + 1] = dvec @ y0[:n] + stretch0  # the paper's z_d: absolute cabin displacement
    variants = {
        "paper (13)-(15) as printed": ("printed", "printed"),
        "paper, x_c'' corrected": ("corrected", "printed"),
        "paper, x_c'' and damping corrected": ("corrected", "corrected"),
    }
    for name, (xc, dc) in variants.items():
        rows = pd.paper_printed_rows(n, xc_term=xc, damping_coefficient=dc)
        t, Y, DD = integrate_rows(rows, P, P.y, P.dy, P.ddy, p, prof, t_end, z0, dy0)
        out[name] = summary(t, mid @ Y[:n], DD[n + 1], Y[n + 1] - dvec @ Y[:n])
    return out
