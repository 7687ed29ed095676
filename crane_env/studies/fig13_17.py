"""Figures 13-17: the cabin connection stiffness (13, 15-17, with a step-convergence check) and the structural
damping (14)."""

from __future__ import annotations

import math

import numpy as np

from .drawing import envelope, pyplot
from .references import absmax
from .scenario import TABLE1, Case, Study, case_key, horizon, paper_profile, rounded, step_size, variants

# ---- Figures 13, 15-17: cabin connection stiffness ------------------------------------------------------------------
STIFFNESSES = (1e7, 1e8, 1e9, 1e10)
CABIN_OUT = ("midspan_deflection", "cabin_displacement", "cabin_relative_displacement", "cabin_acceleration")


def _kd_dt(kd: float, quick: bool) -> float:
    """The step for each stiffness (full, quick): the full run keeps omega_d dt <= 0.23 (k_d = 1e10: omega_d =
    2236 rad/s, dt = 1e-4 s); the convergence table in the comparison document shows the peak cabin acceleration
    settled to < 1 % at these steps."""
    table = {1e7: (1e-3, 4e-3), 1e8: (1e-3, 1e-3), 1e9: (2e-4, 1e-3), 1e10: (1e-4, 5e-4)}
    if kd in table:
        return table[kd][1 if quick else 0]
    return min(1e-3, 0.2 / math.sqrt(kd / TABLE1.cabin_mass))


CONVERGENCE_DTS = (4e-4, 2e-4, 1e-4, 5e-5)


def _fig1317_cases(quick):
    pr = paper_profile(1.2)
    cases = []
    for kd in STIFFNESSES:
        cases += variants(case_key("fig13_17", f"kd={kd:g}"), TABLE1.replace(cabin_stiffness=kd), pr, _kd_dt(kd, quick),
                           outputs=CABIN_OUT)
    dts = CONVERGENCE_DTS[:2] if quick else CONVERGENCE_DTS
    for kd in (1e9, 1e10):
        for dt in dts:
            if dt == _kd_dt(kd, quick):
                continue   # the main run of this stiffness is the point at this step
            cases.append(Case(case_key("fig13_17", "conv", f"kd={kd:g}", f"dt={dt:g}"), TABLE1.replace(cabin_stiffness=kd),
                              pr, horizon(pr), dt, outputs=("cabin_acceleration",)))
    return cases


_CABIN_FIGURES = (   # (output, scale, y label, file, title)
    ("midspan_deflection", 1e3, "midspan deflection [mm, down]", "fig13_stiffness_beam.png",
     "Figure 13: cabin connection stiffness k_d - beam midspan deflection"),
    ("cabin_displacement", 1e3, "cabin displacement [mm, down]", "fig15_cabin_displacement.png",
     "Figure 15: cabin vertical displacement (absolute, from the unloaded beam)"),
    ("cabin_relative_displacement", 1e3, "cabin - beam at x_d [mm]", "fig16_cabin_relative.png",
     "Figure 16: relative displacement between cabin and beam (spring stretch, incl. static m_d g / k_d)"),
    ("cabin_acceleration", 1.0, "cabin acceleration [m/s^2, down]", "fig17_cabin_acceleration.png",
     "Figure 17: cabin vertical acceleration"))


def _dynamic_stretch_panel(fig, axes, res, name):
    """Figure 16's third panel: the spring stretch minus its static part m_d g / k_d, in this model."""
    ax3 = fig.add_subplot(1, 3, 3)
    for ax, pos in zip(axes, (0, 1)):
        ax.set_position([0.06 + pos * 0.32, 0.12, 0.26, 0.72])
    ax3.set_position([0.72, 0.12, 0.26, 0.72])
    for kd in STIFFNESSES:
        r = res[case_key("fig13_17", f"kd={kd:g}", "ours")]
        dyn = (r[name] - TABLE1.cabin_mass * TABLE1.gravity / kd) * 1e6
        ax3.plot(*envelope(r["t"], dyn), lw=1.2, label=f"k_d = {kd:.0e} N/m")
    ax3.set(xlabel="t [s]", ylabel="stretch - m_d g / k_d [um]", title="(c) this model: dynamic part")
    ax3.legend(loc="best", ncol=2)


def _draw_cabin_figure(plt, res, ctx, name, scale, ylabel, fname, title):
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for j, kd in enumerate(STIFFNESSES):
        for ax, var in zip(axes, ("ours", "paper")):
            r = res[case_key("fig13_17", f"kd={kd:g}", var)]
            y = r[name] * scale
            t = r["t"]
            if name == "cabin_acceleration" and var == "paper":
                m = t >= 1.0   # the all-zero start lets the cabin fall at t = 0: hide the first second
                t, y = t[m], y[m]
            # Thick to thin, so that curves that coincide stay visible under each other.
            ax.plot(*envelope(t, y), lw=2.4 - 0.6 * j, label=f"k_d = {kd:.0e} N/m")
    axes[0].set(xlabel="t [s]", ylabel=ylabel, title="(a) this model (static start)")
    axes[1].set(xlabel="t [s]", title="(b) paper's formulation (zero start, 2 xi, fixed-base cabin)"
                + (", t >= 1 s" if name == "cabin_acceleration" else ""))
    if name == "cabin_relative_displacement":
        _dynamic_stretch_panel(fig, axes, res, name)
    for ax in axes:
        ax.legend(loc="best")
    fig.suptitle(title + " (Table 1, V_m = 1.2 m/s)")
    if name == "cabin_relative_displacement":
        fig.set_size_inches(14, 3.8)
    ctx.save(fig, fname, layout=name != "cabin_relative_displacement")


def _stiffness_numbers(res, kd, quick):
    d = {"dt_s": _kd_dt(kd, quick), "cabin_frequency_hz": math.sqrt(kd / TABLE1.cabin_mass) / (2 * math.pi),
         "static_stretch_mm": TABLE1.cabin_mass * TABLE1.gravity / kd * 1e3}
    for var in ("ours", "zero", "paper"):
        r = res[case_key("fig13_17", f"kd={kd:g}", var)]
        t = r["t"]
        d[f"max_midspan_{var}_mm"] = r["midspan_deflection"].max() * 1e3
        d[f"max_cabin_displacement_{var}_mm"] = r["cabin_displacement"].max() * 1e3
        d[f"max_abs_relative_{var}_mm"] = np.abs(r["cabin_relative_displacement"]).max() * 1e3
        rel = r["cabin_relative_displacement"]
        d[f"relative_dynamic_range_{var}_mm"] = (rel.max() - rel.min()) * 1e3
        d[f"max_abs_cabin_acceleration_{var}_m_s2"] = np.abs(r["cabin_acceleration"]).max()
        d[f"max_abs_cabin_acceleration_after_1s_{var}_m_s2"] = absmax(t, r["cabin_acceleration"], 1.0)
    return {k: rounded(v) for k, v in d.items()}


def _convergence(res, quick):
    """Peak cabin acceleration at each step of CONVERGENCE_DTS (the main run where its step is one of them)."""
    conv = {}
    for kd in (1e9, 1e10):
        for dt in CONVERGENCE_DTS:
            kk = case_key("fig13_17", "conv", f"kd={kd:g}", f"dt={dt:g}")
            if dt == _kd_dt(kd, quick):
                kk = case_key("fig13_17", f"kd={kd:g}", "ours")
            if kk in res:
                conv[f"kd={kd:g}/dt={dt:g}"] = rounded(np.abs(res[kk]["cabin_acceleration"]).max(), 5)
    return conv


def _fig1317_assemble(res, ctx):
    plt = pyplot()
    for spec in _CABIN_FIGURES:
        _draw_cabin_figure(plt, res, ctx, *spec)
    out = {f"kd={kd:g}": _stiffness_numbers(res, kd, ctx.quick) for kd in STIFFNESSES}
    out["convergence_peak_cabin_acceleration_m_s2"] = _convergence(res, ctx.quick)
    for var in ("ours", "zero", "paper"):
        peaks = [res[case_key("fig13_17", f"kd={kd:g}", var)]["midspan_deflection"].max() for kd in STIFFNESSES]
        out[f"beam_peak_spread_{var}_rel"] = rounded((max(peaks) - min(peaks)) / max(peaks), 3)
    return out


# ---- Figure 14: structural damping --------------------------------------------------------------------------------
DAMPINGS = (0.001, 0.007)


def _fig14_cases(quick):
    dt = step_size(quick, 1e-3, 4e-3)
    cases = []
    for xi in DAMPINGS:
        cases += variants(case_key("fig14", f"xi={xi:g}"), TABLE1.replace(damping_ratio=xi), paper_profile(1.2), dt,
                           outputs=("midspan_deflection",), which=("ours", "zero", "paper", "recon", "recon_load"))
    return cases


def _fig14_assemble(res, ctx):
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    titles = ("(a) this model, static start", "(b) this model, all-zero start",
              "(c) paper's formulation (zero start, 2 xi)")
    out = {}
    for xi in DAMPINGS:
        d = {}
        for ax, var, ti in zip(axes, ("ours", "zero", "paper"), titles):
            r = res[case_key("fig14", f"xi={xi:g}", var)]
            ax.plot(*envelope(r["t"], r["midspan_deflection"] * 1e3), lw=0.7, label=f"xi = {xi:g}")
            ax.set(xlabel="t [s]", title=ti)
        for var in ("ours", "zero", "paper", "recon", "recon_load"):
            d[f"max_midspan_{var}_mm"] = res[case_key("fig14", f"xi={xi:g}", var)]["midspan_deflection"].max() * 1e3
        out[f"xi={xi:g}"] = {k: rounded(v) for k, v in d.items()}
    for var in ("ours", "zero", "paper", "recon", "recon_load"):
        a = out[f"xi={DAMPINGS[0]:g}"][f"max_midspan_{var}_mm"]
        b = out[f"xi={DAMPINGS[1]:g}"][f"max_midspan_{var}_mm"]
        out[f"ratio_{var}"] = rounded(b / a)
    axes[0].set_ylabel("midspan deflection [mm, down]")
    for ax in axes:
        ax.legend(loc="lower center")
    fig.suptitle("Figure 14: structural damping ratio xi (Table 1, V_m = 1.2 m/s)")
    ctx.save(fig, "fig14_damping.png")
    return out


STUDIES = (
    Study("fig13_17", (13, 15, 16, 17), "cabin connection stiffness", _fig1317_cases, _fig1317_assemble),
    Study("fig14", (14,), "structural damping", _fig14_cases, _fig14_assemble),
)
