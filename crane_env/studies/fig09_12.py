"""Figures 9-12: the rope length (§4.2.2), the cabin mass and the cabin position (§4.3)."""

from __future__ import annotations

import math

import numpy as np

from .drawing import deg_axis, envelope, pyplot
from .fig05_08 import mass_study
from .scenario import TABLE1, Case, Study, case_key, horizon, paper_profile, rounded, step_size, swing_numbers

# ---- Figures 9-10: rope length ------------------------------------------------------------------------------------
ROPE_PERIODS = (4.79, 5.35, 6.18, 7.57)     # §4.2.2 [s]; l_p = g (T / 2 pi)^2
ROPE_SPEED = 0.4                             # the text's phases (0-5, 5-60, 60-65 s) are those of V_m = 0.4 m/s


def rope_from_period(period: float, g: float = 9.81) -> float:
    return g * (period / (2 * math.pi)) ** 2


def _fig910_cases(quick):
    dt = step_size(quick, 1e-3, 4e-3)
    pr = paper_profile(ROPE_SPEED)
    return [Case(case_key("fig09_10", f"T={T}", "ours"), TABLE1.replace(rope_length=round(rope_from_period(T), 3)), pr,
                 horizon(pr), dt) for T in ROPE_PERIODS]


def _fig910_assemble(res, ctx):
    plt = pyplot()
    fig9, ax9 = plt.subplots(figsize=(7, 3.8))
    fig10, ax10 = plt.subplots(figsize=(7, 3.8))
    pr = paper_profile(ROPE_SPEED)
    out = {}
    for T in ROPE_PERIODS:
        lp = round(rope_from_period(T), 3)
        r = res[case_key("fig09_10", f"T={T}", "ours")]
        lab = f"l_p = {lp:.2f} m (T = {T} s)"
        ax9.plot(*envelope(r["t"], r["midspan_deflection"] * 1e3), lw=0.8, label=lab)
        ax10.plot(*envelope(r["t"], np.degrees(r["swing_angle"])), lw=0.9, label=lab)
        d = {"rope_length_m": lp, "max_midspan_mm": r["midspan_deflection"].max() * 1e3}
        d.update(swing_numbers(r, pr, lp))
        d["period_formula_s"] = 2 * math.pi * math.sqrt(lp / 9.81)
        out[f"T={T}"] = {k: rounded(v, 5) for k, v in d.items()}
    ax9.set(xlabel="t [s]", ylabel="midspan deflection [mm, down]",
            title="Figure 9: rope length (from the paper's periods), V_m = 0.4 m/s, static start")
    ax9.legend(loc="lower center")
    ax10.set(xlabel="t [s]", ylabel="swing angle [deg]", title="Figure 10: swing angle for the four rope lengths, "
             "V_m = 0.4 m/s")
    deg_axis(ax10)
    ax10.legend(loc="lower right", ncol=2)
    for f, n in ((fig9, "fig09_rope_deflection.png"), (fig10, "fig10_rope_swing.png")):
        ctx.save(f, n)
    return out


# ---- Figures 11-12: cabin mass and position -----------------------------------------------------------------------
CABIN_MASSES = (0.0, 1000.0, 2000.0, 4000.0)     # not given in the paper
CABIN_POSITIONS = (3.0, 5.0, 9.0, 14.25)          # not given in the paper


def _fig11_cases(quick):
    dt = step_size(quick, 1e-3, 4e-3)
    pr = paper_profile(1.2)
    return [Case(case_key("fig11", f"md={m:g}", "ours"), TABLE1.replace(cabin_mass=m), pr, horizon(pr), dt,
                 outputs=("midspan_deflection", "cabin_acceleration")) for m in CABIN_MASSES]


def _fig11_assemble(res, ctx):
    out = mass_study(res, ctx, "fig11", "md", CABIN_MASSES, "fig11_cabin_mass.png",
                      "Figure 11: cabin mass m_d (chosen: 0, 1, 2, 4 t at x_d = 5 m; V_m = 1.2 m/s, static start)",
                      unit_scale=1e-3, extra="m_d")
    return out


def _fig12_cases(quick):
    dt = step_size(quick, 1e-3, 4e-3)
    pr = paper_profile(1.2)
    return [Case(case_key("fig12", f"xd={x:g}", "ours"), TABLE1.replace(cabin_position=x), pr, horizon(pr), dt,
                 outputs=("midspan_deflection", "cabin_displacement", "cabin_acceleration"))
            for x in CABIN_POSITIONS]


def _fig12_assemble(res, ctx):
    plt = pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    out = {}
    for x in CABIN_POSITIONS:
        r = res[case_key("fig12", f"xd={x:g}", "ours")]
        ax.plot(*envelope(r["t"], r["midspan_deflection"] * 1e3), lw=0.8, label=f"x_d = {x:g} m")
        ax2.plot(*envelope(r["t"], r["cabin_displacement"] * 1e3), lw=0.8, label=f"x_d = {x:g} m")
        p = TABLE1.replace(cabin_position=x)
        out[f"xd={x:g}"] = {k: rounded(v) for k, v in {
            "max_midspan_mm": r["midspan_deflection"].max() * 1e3,
            "max_cabin_displacement_mm": r["cabin_displacement"].max() * 1e3,
            "max_cabin_acceleration_m_s2": np.abs(r["cabin_acceleration"]).max(),
            "cabin_weight_share_of_static_midspan_mm": (p.static_midspan_deflection()
                                                        - p.replace(cabin_mass=0).static_midspan_deflection()) * 1e3,
        }.items()}
    ax.set(xlabel="t [s]", ylabel="midspan deflection [mm, down]", title="beam midspan")
    ax2.set(xlabel="t [s]", ylabel="cabin displacement [mm, down]", title="cabin")
    ax.legend(loc="lower center")
    ax2.legend(loc="upper left")
    fig.suptitle("Figure 12: cabin position x_d (chosen: 3, 5, 9, 14.25 m; m_d = 2 t, V_m = 1.2 m/s, static start)")
    ctx.save(fig, "fig12_cabin_position.png")
    return out


STUDIES = (
    Study("fig09_10", (9, 10), "rope length", _fig910_cases, _fig910_assemble),
    Study("fig11", (11,), "cabin mass", _fig11_cases, _fig11_assemble),
    Study("fig12", (12,), "cabin position", _fig12_cases, _fig12_assemble),
)
