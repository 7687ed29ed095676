"""Figures 18-19: the linear against the nonlinear model (§4.4)."""

from __future__ import annotations

import numpy as np

from .drawing import envelope, pyplot
from .scenario import TABLE1, Study, case_key, paper_profile, rounded, step_size, variants

# ---- Figures 18-19: linear against nonlinear ------------------------------------------------------------------------
NONLIN = dict(trolley_mass=2000.0, payload_mass=2000.0, cabin_stiffness=1e7)


def _fig1819_cases(quick):
    dt = step_size(quick, 1e-3, 4e-3)
    cases = []
    for nl in (False, True):
        cases += variants(case_key("fig18_19", "nonlinear" if nl else "linear"), TABLE1.replace(nonlinear=nl, **NONLIN),
                           paper_profile(1.2), dt, outputs=("midspan_deflection", "cabin_displacement", "swing_angle"),
                           which=("ours", "zero", "paper", "full", "full_zero", "full_paper"))
    return cases


def _fig1819_assemble(res, ctx):
    plt = pyplot()
    out = {}
    for name, fname, fig_title in (("midspan_deflection", "fig18_nonlinear_beam.png", "Figure 18: main beam midspan"),
                                   ("cabin_displacement", "fig19_nonlinear_cabin.png", "Figure 19: cabin")):
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        for ax, var, ti in zip(axes, ("ours", "zero", "paper"), ("(a) this model, static start",
                                                                   "(b) this model, all-zero start",
                                                                   "(c) paper's formulation")):
            for nl in ("linear", "nonlinear"):
                r = res[case_key("fig18_19", nl, var)]
                ax.plot(*envelope(r["t"], r[name] * 1e3), lw=0.8, ls="-" if nl == "nonlinear" else "--", label=nl)
            ax.set(xlabel="t [s]", title=ti)
            ax.legend(loc="best")
        axes[0].set_ylabel(("midspan deflection" if name == "midspan_deflection" else "cabin displacement")
                           + " [mm, down]")
        fig.suptitle(f"{fig_title}: linear against nonlinear model, m_c = m_p = 2 t, k_d = 1e7 N/m, V_m = 1.2 m/s")
        ctx.save(fig, fname)
    for var in ("ours", "zero", "paper", "full", "full_zero", "full_paper"):
        d = {}
        for nl in ("linear", "nonlinear"):
            r = res[case_key("fig18_19", nl, var)]
            d[f"max_midspan_{nl}_mm"] = r["midspan_deflection"].max() * 1e3
            d[f"max_cabin_{nl}_mm"] = r["cabin_displacement"].max() * 1e3
            d[f"max_swing_{nl}_rad"] = np.abs(r["swing_angle"]).max()
        rl, rn = res[case_key("fig18_19", "linear", var)], res[case_key("fig18_19", "nonlinear", var)]
        d["beam_increase_pct"] = (d["max_midspan_nonlinear_mm"] / d["max_midspan_linear_mm"] - 1) * 100
        d["cabin_increase_pct"] = (d["max_cabin_nonlinear_mm"] / d["max_cabin_linear_mm"] - 1) * 100
        d["max_beam_history_difference_mm"] = np.abs(rn["midspan_deflection"] - rl["midspan_deflection"]).max() * 1e3
        out[var] = {k: rounded(v) for k, v in d.items()}
    return out


STUDIES = (Study("fig18_19", (18, 19), "linear against nonlinear", _fig1819_cases, _fig1819_assemble),)
