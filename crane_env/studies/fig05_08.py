"""Figures 5-8: the trolley's speed, the trolley mass and the payload mass (§4.2.1)."""

from __future__ import annotations

import math

import numpy as np

from .drawing import deg_axis, envelope, pyplot
from .references import absmax
from .scenario import (SPEEDS, TABLE1, Case, Study, case_key, horizon, linear_fit, paper_profile, phase_times, recon,
                       rounded, step_size, swing_numbers, variants)

# ---- Figures 5-6: speed -------------------------------------------------------------------------------------------


def _fig56_cases(quick):
    dt = step_size(quick, 1e-3, 4e-3)
    cases = []
    for v in SPEEDS:
        cases += variants(case_key("fig05_06", f"v={v}"), TABLE1, paper_profile(v), dt,
                           which=("ours", "zero", "paper", "recon", "recon_load", "full"))
    return cases


def _fig56_assemble(res, ctx):
    plt = pyplot()
    out = {}
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    fig6, ax6 = plt.subplots(figsize=(7, 3.8))
    for v in SPEEDS:
        pr = paper_profile(v)
        key = case_key("fig05_06", f"v={v}")
        d = {}
        for var in ("ours", "zero", "paper", "recon", "recon_load", "full"):
            d[f"max_midspan_{var}_mm"] = res[case_key(key, var)]["midspan_deflection"].max() * 1e3
        r = res[case_key(key, "ours")]
        sw = swing_numbers(r, pr, TABLE1.rope_length)
        d.update(sw)
        d["accel_phase_max_deg"] = math.degrees(sw["accel_phase_max_rad"])
        d["decel_phase_max_deg"] = math.degrees(sw["decel_phase_max_rad"])
        d["paper_formulation_accel_phase_max_rad"] = absmax(res[case_key(key, "paper")]["t"],
                                                             res[case_key(key, "paper")]["swing_angle"], 0, phase_times(pr)[0])
        out[f"v={v}"] = {k: rounded(x) for k, x in d.items()}
        for ax, var in zip(axes, ("ours", "paper")):
            rr = res[case_key(key, var)]
            ax.plot(*envelope(rr["t"], rr["midspan_deflection"] * 1e3), lw=0.8, label=f"V_m = {v} m/s")
        ax6.plot(*envelope(r["t"], np.degrees(r["swing_angle"])), lw=0.9, label=f"V_m = {v} m/s")
    out["swing_period_formula_s"] = rounded(TABLE1.swing_period, 6)
    axes[0].set(xlabel="t [s]", ylabel="midspan deflection [mm, down]",
                title="(a) this model, Table 1, static start, xi = 0.001")
    axes[1].set(xlabel="t [s]", title="(b) paper's formulation: all-zero start, damping 2 xi, fixed-base cabin")
    for ax in axes:
        ax.legend(loc="lower center")
    fig.suptitle("Figure 5: midspan deflection for the three speed patterns (Table 1: I = 0.0093 m^4, half loads)")
    ctx.save(fig, "fig05_speed_deflection.png")
    ax6.set(xlabel="t [s]", ylabel="swing angle [deg]", title="Figure 6: payload swing angle, l_p = 5.7 m "
            f"(period 2 pi sqrt(l_p/g) = {TABLE1.swing_period:.4f} s)")
    deg_axis(ax6)
    ax6.legend(loc="upper right")
    ctx.save(fig6, "fig06_speed_swing.png")
    return out


# ---- Figure 7: trolley mass ---------------------------------------------------------------------------------------
TROLLEY_MASSES = (10e3, 20e3, 30e3)


def _fig7_cases(quick):
    dt = step_size(quick, 1e-3, 4e-3)
    cases = []
    for mc in TROLLEY_MASSES:
        p = TABLE1.replace(trolley_mass=mc)
        cases += variants(case_key("fig07", f"mc={mc:g}"), p, paper_profile(1.2), dt, outputs=("midspan_deflection",),
                           which=("ours", "paper", "recon"))
        cases += [Case(case_key("fig07", f"mc={mc:g}", "recon0.4"), recon(p), paper_profile(0.4),
                       horizon(paper_profile(0.4)), dt, model="paper", initial_state="zero",
                       outputs=("midspan_deflection",))]
    return cases


def mass_study(res, ctx, prefix, field_name, masses, fname, title, unit_scale=1e-3, unit="t", extra=None):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    out = {}
    peaks, statics = [], []
    for m in masses:
        r = res[case_key(prefix, f"{field_name}={m:g}", "ours")]
        ax.plot(*envelope(r["t"], r["midspan_deflection"] * 1e3), lw=0.8, label=f"{m * unit_scale:g} {unit}")
        p = TABLE1.replace(**{FIELDS[field_name]: m})
        peaks.append(r["midspan_deflection"].max())
        statics.append(p.static_midspan_deflection())
        d = {"max_midspan_ours_mm": peaks[-1] * 1e3, "static_midspan_at_midspan_mm": statics[-1] * 1e3}
        for var in ("paper", "recon", "recon0.4"):
            kk = case_key(prefix, f"{field_name}={m:g}", var)
            if kk in res:
                d[f"max_midspan_{var}_mm"] = res[kk]["midspan_deflection"].max() * 1e3
        out[f"{field_name}={m:g}"] = {k: rounded(v) for k, v in d.items()}
    s, i, dev = linear_fit(masses, peaks)
    s2, i2, dev2 = linear_fit(masses, statics)
    out["linear_fit_peak"] = {"slope_mm_per_t": rounded(s * 1e6), "intercept_mm": rounded(i * 1e3), "max_rel_deviation": rounded(dev)}
    out["linear_fit_static"] = {"slope_mm_per_t": rounded(s2 * 1e6), "intercept_mm": rounded(i2 * 1e3),
                                "max_rel_deviation": rounded(dev2)}
    ax.set(xlabel="t [s]", ylabel="midspan deflection [mm, down]", title=title)
    ax.legend(loc="lower center", title=extra)
    ctx.save(fig, fname)
    return out


FIELDS = {"mc": "trolley_mass", "mp": "payload_mass", "md": "cabin_mass", "xd": "cabin_position",
          "kd": "cabin_stiffness", "xi": "damping_ratio"}


def _fig7_assemble(res, ctx):
    return mass_study(res, ctx, "fig07", "mc", TROLLEY_MASSES, "fig07_trolley_mass.png",
                       "Figure 7: trolley mass m_c (Table 1 otherwise, V_m = 1.2 m/s, static start)",
                       extra="m_c")


# ---- Figure 8: payload mass ---------------------------------------------------------------------------------------
PAYLOAD_MASSES = (0.0, 10e3, 20e3, 40e3)   # not given in the paper


def _fig8_cases(quick):
    dt = step_size(quick, 1e-3, 4e-3)
    return [Case(case_key("fig08", f"mp={m:g}", "ours"), TABLE1.replace(payload_mass=m), paper_profile(1.2),
                 horizon(paper_profile(1.2)), dt, outputs=("midspan_deflection", "swing_angle"))
            for m in PAYLOAD_MASSES]


def _fig8_assemble(res, ctx):
    out = mass_study(res, ctx, "fig08", "mp", PAYLOAD_MASSES, "fig08_payload_mass.png",
                      "Figure 8: payload mass m_p (chosen: 0, 10, 20, 40 t; V_m = 1.2 m/s, static start)",
                      extra="m_p")
    for m in PAYLOAD_MASSES:
        r = res[case_key("fig08", f"mp={m:g}", "ours")]
        out[f"mp={m:g}"]["max_swing_rad"] = rounded(np.abs(r["swing_angle"]).max())
    return out


STUDIES = (
    Study("fig05_06", (5, 6), "trolley speed", _fig56_cases, _fig56_assemble),
    Study("fig07", (7,), "trolley mass", _fig7_cases, _fig7_assemble),
    Study("fig08", (8,), "payload mass", _fig8_cases, _fig8_assemble),
)
