"""Figures 2-4: the validations of §4.1 (a moving mass on a pinned beam, the swing angle) and the speed patterns."""

from __future__ import annotations

import math

import numpy as np

from ..physics.params import CraneParams
from ..physics.profiles import ConstantSpeedProfile, TrapezoidalProfile
from .drawing import deg_axis, envelope, pyplot
from .references import moving_force_midspan, pendulum_reference, swing_period
from .scenario import SETTLE, SPEEDS, Case, Study, case_key, paper_profile, phase_times, rounded, step_size

# ---- Figure 2: moving mass on a pinned beam (§4.1.1) ------------------------------------------------------------
FIG2 = dict(beam_length=10.0, beam_area=9.0024e-4, beam_inertia=1.04e-6, beam_density=7820.0,
            youngs_modulus=2.068e11, payload_mass=0.0, cabin_mass=0.0, damping_ratio=0.0, load_share=1.0,
            n_modes=9)
FIG2_MASS, FIG2_SPEED = 70.0, 3.34


def _fig2_params(mass: float) -> CraneParams:
    return CraneParams(trolley_mass=mass, **FIG2)


def _fig2_cases(quick):
    dt = step_size(quick, 1e-4, 5e-4)
    t_cross = FIG2["beam_length"] / FIG2_SPEED
    t_end = math.floor(t_cross / dt) * dt
    prof = ConstantSpeedProfile(0.0, FIG2_SPEED)
    return [Case(case_key("fig02", f"m={m:g}"), _fig2_params(m), prof, t_end, dt, outputs=("midspan_deflection",))
            for m in (FIG2_MASS, FIG2_MASS / 1000.0)]


def _fig2_assemble(res, ctx):
    plt = pyplot()
    out = {}
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for m in (FIG2_MASS, FIG2_MASS / 1000.0):
        r = res[case_key("fig02", f"m={m:g}")]
        p = _fig2_params(m)
        t, w = r["t"], r["midspan_deflection"]
        wf = moving_force_midspan(p, m * p.gravity, FIG2_SPEED, t)
        xs = r["trolley_position"]
        w_qs = np.array([p.replace(cabin_mass=0.0).static_midspan_deflection(x) for x in xs[:: max(1, len(xs) // 400)]])
        d = {"peak_moving_mass_mm": w.max() * 1e3, "peak_moving_force_mm": wf.max() * 1e3,
             "peak_ratio_mass_over_force": w.max() / wf.max(),
             "max_history_difference_over_peak": np.abs(w - wf).max() / wf.max(),
             "rms_history_difference_over_peak": float(np.sqrt(np.mean((w - wf) ** 2)) / wf.max()),
             "static_midspan_PL3_48EI_mm": m * p.gravity * p.beam_length**3 / (48 * p.bending_stiffness) * 1e3,
             "t_peak_moving_mass": float(t[w.argmax()]), "t_peak_moving_force": float(t[wf.argmax()])}
        out[f"mass_{m:g}kg"] = {k: rounded(v) for k, v in d.items()}
        if m == FIG2_MASS:
            ax.plot(t, w * 1e3, label=f"moving mass {m:g} kg (this model)")
            ax.plot(t, wf * 1e3, "--", label=f"moving force {m * p.gravity:.1f} N (closed form)")
            ax.plot(t[:: max(1, len(xs) // 400)], w_qs * 1e3, ":", color="gray", label="static deflection")
        else:
            ax2.plot(t, (w - wf) / wf.max() * 100, label=f"moving mass {m:g} kg - moving force")
    r = res[case_key("fig02", f"m={FIG2_MASS:g}")]
    wf = moving_force_midspan(_fig2_params(FIG2_MASS), FIG2_MASS * 9.81, FIG2_SPEED, r["t"])
    ax2.plot(r["t"], (r["midspan_deflection"] - wf) / wf.max() * 100, label=f"moving mass {FIG2_MASS:g} kg - moving force")
    p = _fig2_params(FIG2_MASS)
    out["beam_mass_kg"] = rounded(p.beam_mass)
    out["mass_ratio_moving_over_beam"] = rounded(FIG2_MASS / p.beam_mass)
    out["first_frequency_hz"] = rounded(p.modal_frequencies[0] / (2 * math.pi))
    out["speed_parameter_alpha"] = rounded(FIG2_SPEED * math.pi / (p.beam_length * p.modal_frequencies[0]))
    out["n_modes"] = p.n_modes
    ax.set(xlabel="t [s]", ylabel="midspan deflection [mm, down]",
           title=f"L = 10 m pinned beam, v = {FIG2_SPEED} m/s (beam mass {p.beam_mass:.1f} kg)")
    ax.legend()
    ax2.set(xlabel="t [s]", ylabel="difference [% of moving-force peak]",
            title="moving mass minus moving force (mass-ratio effect -> 0 as m -> 0)")
    ax2.legend()
    fig.suptitle("Figure 2 (§4.1.1): moving mass on a pinned-pinned beam, against the closed-form moving force")
    ctx.save(fig, "fig02_moving_mass.png")
    return out


# ---- Figure 3: swing-angle validation (§4.1.2) -------------------------------------------------------------------
FIG3_ROPE = 1.0   # the paper does not give it; see docs/paper-comparison.md
FIG3 = dict(trolley_mass=97.9, payload_mass=97.9, cabin_mass=0.0, beam_length=6.0, beam_area=2.04e-2,
            beam_inertia=2.13e-7, beam_density=8000.0, youngs_modulus=2.11e11, damping_ratio=0.0, load_share=1.0,
            rope_length=FIG3_ROPE)
FIG3_V, FIG3_T1, FIG3_T2, FIG3_T3, FIG3_TH0 = 0.1333, 15.0, 45.0, 60.0, -0.01


def _fig3_profile():
    return TrapezoidalProfile(0.0, FIG3_V * FIG3_T2, FIG3_V, FIG3_T1, FIG3_T3 - FIG3_T2)


def _fig3_cases(quick):
    return [Case("fig03", CraneParams(**FIG3), _fig3_profile(), FIG3_T3 + SETTLE, step_size(quick, 1e-3, 4e-3),
                 initial_swing_angle=FIG3_TH0, outputs=("midspan_deflection", "swing_angle"))]


def _fig3_assemble(res, ctx):
    plt = pyplot()
    r = res["fig03"]
    p = CraneParams(**FIG3)
    t, th = r["t"], r["swing_angle"]
    _, th_ref = pendulum_reference(_fig3_profile(), FIG3_T3 + SETTLE, t[1] - t[0], p.rope_length, p.gravity,
                                   FIG3_TH0)
    fig, (ax, ax1, ax2) = plt.subplots(1, 3, figsize=(14, 3.8))
    ax.plot(*envelope(t, np.degrees(th)), lw=0.8, label="this model (flexible beam, nonlinear)")
    ax.plot(*envelope(t, np.degrees(th_ref)), "--", lw=0.8, label="linear pendulum, rigid support (closed form)")
    ax.set(xlabel="t [s]", ylabel="swing angle [deg]", title=f"rope length l_p = {FIG3_ROPE:g} m (not given in the paper)")
    deg_axis(ax)
    ax.legend(loc="lower right", fontsize=7)
    ax1.plot(*envelope(t, (th - th_ref) * 1e6))
    ax1.set(xlabel="t [s]", ylabel="difference [urad]", title="this model minus the rigid linear pendulum")
    ax2.plot(*envelope(t, r["midspan_deflection"] * 1e3))
    ax2.set(xlabel="t [s]", ylabel="midspan deflection [mm, down]",
            title="beam: l_b = 6 m, A = 2.04e-2 m^2, I = 2.13e-7 m^4")
    fig.suptitle("Figure 3 (§4.1.2): swing angle, m_c = m_p = 97.9 kg, V = 0.1333 m/s, t1/t2/t3 = 15/45/60 s, "
                 "theta0 = -0.01 rad")
    ctx.save(fig, "fig03_swing_validation.png")
    a = FIG3_V / FIG3_T1
    ei = p.bending_stiffness
    return {k: rounded(v) for k, v in {
        "rope_length_chosen_m": FIG3_ROPE,
        "max_abs_swing_rad": np.abs(th).max(),
        "max_diff_to_rigid_linear_pendulum_rad": np.abs(th - th_ref).max(),
        "period_measured_s": swing_period(t, th, 0.0, FIG3_T3 + SETTLE),
        "period_formula_s": p.swing_period,
        "quasi_static_angle_accel_rad": a / p.gravity,
        "beam_mass_kg": p.beam_mass,
        "beam_mass_over_trolley_mass": p.beam_mass / FIG3["trolley_mass"],
        "static_midspan_full_load_mm": (FIG3["trolley_mass"] + FIG3["payload_mass"]) * p.gravity
        * p.beam_length**3 / (48 * ei) * 1e3,
        "max_midspan_deflection_mm": r["midspan_deflection"].max() * 1e3,
        "implied_rect_section_depth_mm": math.sqrt(12 * p.beam_inertia / p.beam_area) * 1e3,
        "first_beam_frequency_hz": p.modal_frequencies[0] / (2 * math.pi),
    }.items()}


# ---- Figure 4: the three speed patterns (no simulation) ---------------------------------------------------------------------------
def _fig4_assemble(res, ctx):
    plt = pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    out = {}
    for v in SPEEDS:
        pr = paper_profile(v)
        t = np.linspace(0, pr.duration + SETTLE, 2000)
        ax.plot(t, pr.velocity(t), label=f"V_m = {v} m/s")
        ax2.plot(t, pr.position(t), label=f"V_m = {v} m/s")
        t1, t2, t3 = phase_times(pr)
        out[f"v={v}"] = {"acceleration_m_s2": rounded(pr.acceleration_rate), "t_accel_end_s": rounded(t1),
                         "t_decel_start_s": rounded(t2), "t_stop_s": rounded(t3)}
    ax.set(xlabel="t [s]", ylabel="trolley speed [m/s]", title="5 s ramps, 2.25 m -> 26.25 m")
    ax2.set(xlabel="t [s]", ylabel="trolley position x_c [m]")
    ax.legend()
    ax2.legend()
    fig.suptitle("Figure 4: the three speed patterns of the trolley")
    ctx.save(fig, "fig04_speed_patterns.png")
    return out


def _no_cases(quick):
    return []


STUDIES = (
    Study("fig02", (2,), "moving mass on a pinned beam", _fig2_cases, _fig2_assemble),
    Study("fig03", (3,), "swing-angle validation", _fig3_cases, _fig3_assemble),
    Study("fig04", (4,), "speed patterns", _no_cases, _fig4_assemble),
)
