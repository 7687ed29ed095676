"""The generated blocks of docs/paper-comparison.md, rendered from the studies' key numbers (studies.json): one
function per table, the figure gallery, and :func:`update_doc` that rewrites a document's generated blocks."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from .fig02_04 import FIG2_MASS
from .fig05_08 import PAYLOAD_MASSES, TROLLEY_MASSES
from .fig09_12 import CABIN_MASSES, CABIN_POSITIONS, ROPE_PERIODS
from .fig13_17 import CONVERGENCE_DTS, DAMPINGS, STIFFNESSES
from .scenario import RECON_INERTIA, SPEEDS, TABLE1, linear_fit

__all__ = ["CAPTIONS", "render_figures_block", "render_tables", "update_doc"]


def _fmt(x, nd=3):
    """``nd`` significant digits, plain notation unless the number is tiny or huge."""
    if x is None:
        return "-"
    if isinstance(x, (list, tuple)):
        return " / ".join(_fmt(v, nd) for v in x)
    return f"{x:.{nd}g}"


def _join(vals, nd=3):
    return " / ".join(_fmt(v, nd) for v in vals)


def _statics_table(st: dict) -> str:
    """What Table 1 implies (studies.json "statics")."""
    return "\n".join([
        "| quantity | value |", "|---|---|",
        f"| E I of Table 1 | {st['EI_Nm2']:.4g} N m^2 |",
        f"| P l^3 / 48 E I, half loads ((20+20)/2 t at midspan) | {_fmt(st['half_loads_PL3_48EI_mm'])} mm |",
        f"| the same, full loads (40 t) | {_fmt(st['full_loads_PL3_48EI_mm'])} mm |",
        f"| modal static deflection (N = 5), half loads + cabin 2 t at 5 m | "
        f"{_fmt(st['half_loads_modal_with_cabin_mm'])} mm (cabin: {_fmt(st['cabin_weight_contribution_mm'])} mm) |",
        f"| E I implied by the paper's 3.6 mm at m_c = 20 t (Fig. 7), half loads | "
        f"{st['EI_implied_by_3p6mm_at_20t_Nm2']:.4g} N m^2 = {_fmt(st['ratio_EI_implied_over_table1'])} x Table 1 "
        f"(I = {_fmt(st['I_implied_by_3p6mm_at_20t_m4'])} m^4 at E = 2.06e11) |",
        f"| P l^3 / 48 E I with I = {RECON_INERTIA} m^4 (Table 1's A), half loads | "
        f"{_fmt(st['recon_I_0p128_half_loads_PL3_48EI_mm'])} mm |",
        f"| the same for m_c = 10 / 20 / 30 t | {_join(st['recon_I_0p128_trolley_10_20_30t_mm'])} mm |",
        f"| Table 1 (I = 0.0093) static, m_c = 10 / 20 / 30 t, with cabin | "
        f"{_join(st['table1_trolley_10_20_30t_mm'])} mm |",
        f"| §4.4 case (m_c = m_p = 2 t), half loads + cabin, static | {_fmt(st['sec44_half_loads_modal_with_cabin_mm'])} mm |",
        f"| rated 100 t ladle + 20 t trolley, half per girder, I = 0.0093 | "
        f"{_fmt(st['rated_100t_two_girders_PL3_48EI_mm'])} mm (a common limit, l_b/800, is "
        f"{_fmt(st['span_over_800_mm'])} mm) |",
        f"| first bending frequency, Table 1 / with I = {RECON_INERTIA} | {_fmt(st['first_frequency_table1_hz'])} Hz / "
        f"{_fmt(st['first_frequency_recon_hz'])} Hz |",
        f"| first frequency, Table 1, trolley and payload (half) at midspan | "
        f"{_fmt(st['first_frequency_loaded_at_midspan_hz'])} Hz |",
    ])


def _row(item, paper, ours, other, why) -> str:
    return f"| {item} | {paper} | {ours} | {other} | {why} |"


def _rows_fig05_06(s56: dict, st: dict):
    """Comparison rows of Figures 5-6 and §4.2.1: speed, swing."""
    v = [s56[f"v={x}"] for x in SPEEDS]
    yield _row("Fig. 5: max midspan deflection at 0.4 / 0.8 / 1.2 m/s", "3.7 / 3.8 / 3.9 mm",
               _join([d["max_midspan_ours_mm"] for d in v]) + " mm",
               "zero start: " + _join([d["max_midspan_zero_mm"] for d in v]) + " mm; paper's formulation: "
               + _join([d["max_midspan_paper_mm"] for d in v]) + " mm; **reconstruction**: "
               + _join([d["max_midspan_recon_mm"] for d in v]) + " mm",
               f"{_fmt(st.get('ratio_EI_implied_over_table1'))}x: Table 1's E I cannot give 3.8 mm (see statics); whole masses on the girder (Appendix) double it: "
               + _join([d["max_midspan_full_mm"] for d in v]) + " mm. Reconstruction = paper's formulation with "
               "I = 0.128 m^4 and no cabin weight. The rise with speed is the all-zero start's transient "
               "(less decayed when the trolley reaches midspan sooner); from static equilibrium it is flat.")
    yield _row("Fig. 6 / §4.2.1: swing amplitude at 1.2 m/s, acceleration / deceleration", "2.75 deg / 3.15 deg",
               f"{_fmt(v[2]['accel_phase_max_deg'])} deg / {_fmt(v[2]['decel_phase_max_deg'])} deg",
               f"rigid linear pendulum: {_fmt(math.degrees(v[2]['rigid_linear_accel_max_rad']))} / "
               f"{_fmt(math.degrees(v[2]['rigid_linear_decel_max_rad']))} deg",
               "agrees (2 a / g = 0.0489 rad during the ramp; deceleration adds the residual swing).")
    yield _row("§4.2.1: max swing, acceleration phase, 0.4 / 0.8 / 1.2 m/s", "0.17 / 0.32 / 0.49 'rad'",
               _join([d["accel_phase_max_rad"] for d in v]) + " rad",
               "x10: " + _join([10 * d["accel_phase_max_rad"] for d in v]),
               "units slip: the paper's values are 10x the angle in rad (0.049 rad = 2.8 deg, its own 2.75 deg).")
    yield _row("§4.2.1: max swing, deceleration phase, 0.4 / 0.8 / 1.2 m/s", "0.18 / 0.38 / 0.55 'rad'",
               _join([d["decel_phase_max_rad"] for d in v]) + " rad",
               "x10: " + _join([10 * d["decel_phase_max_rad"] for d in v]), "same units slip.")
    yield _row("§4.2.1: swing period in the cruise phase", "4.7894 s", f"{_fmt(v[2]['cruise_period_s'], 5)} s (measured)",
               f"2 pi sqrt(l_p/g) = {_fmt(s56['swing_period_formula_s'], 5)} s", "agrees.")


def _rows_fig07(s7: dict, st: dict):
    """Comparison rows of Figure 7: trolley mass."""
    k7 = [s7[f"mc={m:g}"] for m in TROLLEY_MASSES]
    yield _row("Fig. 7: max midspan deflection, m_c = 10 / 20 / 30 t", "2.7 / 3.6 / 4.4 mm",
               _join([d["max_midspan_ours_mm"] for d in k7]) + " mm",
               "paper's formulation: " + _join([d["max_midspan_paper_mm"] for d in k7]) + " mm; reconstruction at "
               "1.2 / 0.4 m/s: " + _join([d["max_midspan_recon_mm"] for d in k7]) + " / "
               + _join([d["max_midspan_recon0.4_mm"] for d in k7]) + " mm",
               f"same {_fmt(st.get('ratio_EI_implied_over_table1'))}x stiffness gap. Linear in m_c (real statics): slope {_fmt(s7['linear_fit_peak']['slope_mm_per_t'])} "
               f"mm/t here (max deviation from a line {_fmt(s7['linear_fit_peak']['max_rel_deviation'])}); the paper's "
               f"numbers are nearly linear too ({_fmt(linear_fit(TROLLEY_MASSES, (2.7, 3.6, 4.4))[0] * 1e3)} mm/t).")


def _rows_fig14(s14: dict, st: dict):
    """Comparison rows of Figure 14: damping."""
    a, b = s14["xi=0.001"], s14["xi=0.007"]
    yield _row("Fig. 14: max midspan deflection, xi = 0.001 / 0.007", "3.8 / 3.55 mm (ratio 0.934)",
               f"{_fmt(a['max_midspan_ours_mm'])} / {_fmt(b['max_midspan_ours_mm'])} mm (ratio {_fmt(s14['ratio_ours'], 4)})",
               f"zero start: {_fmt(a['max_midspan_zero_mm'])} / {_fmt(b['max_midspan_zero_mm'])} (ratio "
               f"{_fmt(s14['ratio_zero'])}); paper's formulation: {_fmt(a['max_midspan_paper_mm'])} / "
               f"{_fmt(b['max_midspan_paper_mm'])} (ratio {_fmt(s14['ratio_paper'])}); reconstruction: "
               f"{_fmt(a['max_midspan_recon_mm'])} / {_fmt(b['max_midspan_recon_mm'])} mm",
               "the damping effect is the decay of the start transient: none from static equilibrium. The paper's "
               "damping is 2 xi (eq. 13), which strengthens it.")


def _rows_fig13_17(s13: dict, st: dict):
    """Comparison rows of Figures 13, 15-17: cabin stiffness."""
    k = [s13[f"kd={kd:g}"] for kd in STIFFNESSES]
    yield _row("Fig. 13: beam amplitude 'inversely proportional' to k_d (1e9, 1e10)", "decreasing with k_d",
               _join([d["max_midspan_ours_mm"] for d in k], 5) + " mm (k_d = 1e7..1e10)",
               "paper's formulation: " + _join([d["max_midspan_paper_mm"] for d in k], 5) + " mm",
               f"not reproducible: relative spread of the four peaks {_fmt(s13['beam_peak_spread_ours_rel'])} (ours), "
               f"{_fmt(s13['beam_peak_spread_zero_rel'])} (zero start), {_fmt(s13['beam_peak_spread_paper_rel'])} "
               "(paper's eqs: the cabin feeds back only m_d g).")
    d7 = k[0]
    yield _row("Fig. 15: max cabin displacement at k_d = 1e7", "7.7 mm", f"{_fmt(d7['max_cabin_displacement_ours_mm'])} mm",
               f"zero start: {_fmt(d7['max_cabin_displacement_zero_mm'])} mm; paper's formulation: "
               f"{_fmt(d7['max_cabin_displacement_paper_mm'])} mm",
               "the cabin rides on the beam at x_d = 5 m (w(x_d) dominates with Table 1's I). 'Stiffer, smaller' "
               "holds, by the static stretch m_d g / k_d: max over k_d = 1e7..1e10 "
               + _join([d["max_cabin_displacement_ours_mm"] for d in k]) + " mm.")
    yield _row("Fig. 16: relative displacement at k_d = 1e7 / 1e9 / 1e10", "5.2 mm / ~0 / ~0",
               f"{_fmt(d7['max_abs_relative_ours_mm'])} mm (static m_d g / k_d = {_fmt(d7['static_stretch_mm'])} mm; "
               f"dynamic range {_fmt(d7['relative_dynamic_range_ours_mm'])} mm) / "
               f"{_fmt(k[2]['max_abs_relative_ours_mm'])} / {_fmt(k[3]['max_abs_relative_ours_mm'])} mm",
               f"zero start: {_fmt(d7['max_abs_relative_zero_mm'])} mm; paper's formulation: "
               f"{_fmt(d7['max_abs_relative_paper_mm'])} mm",
               "the stretch is m_d g / k_d plus a small dynamic part; a sudden start overshoots it. 5.2 mm is not "
               "reached by any variant.")
    yield _row("Fig. 17: cabin acceleration falls with k_d", "decreasing",
               _join([d["max_abs_cabin_acceleration_ours_m_s2"] for d in k]) + " m/s^2",
               "paper's formulation (t >= 1 s): " + _join([d["max_abs_cabin_acceleration_after_1s_paper_m_s2"]
                                                           for d in k]) + " m/s^2",
               "from static equilibrium the cabin follows the beam: its acceleration barely depends on k_d.")


def _rows_fig18_19(s18: dict, st: dict):
    """Comparison rows of Figures 18-19: linear against nonlinear."""
    o, z, pp = s18["ours"], s18["zero"], s18["paper"]
    yield _row("Figs. 18-19: max beam / cabin, linear", "10.1 / 5.1 mm",
               f"{_fmt(o['max_midspan_linear_mm'])} / {_fmt(o['max_cabin_linear_mm'])} mm",
               f"zero start: {_fmt(z['max_midspan_linear_mm'])} / {_fmt(z['max_cabin_linear_mm'])} mm; paper's "
               f"formulation: {_fmt(pp['max_midspan_linear_mm'])} / {_fmt(pp['max_cabin_linear_mm'])} mm",
               "§4.4's beam value matches Table 1's I (0.0093) with the sudden start and half loads, unlike §4.2's "
               f"values. Whole masses on the girder (Appendix): static {_fmt(s18['full']['max_midspan_linear_mm'])} / "
               f"{_fmt(s18['full']['max_cabin_linear_mm'])} mm, zero start {_fmt(s18['full_zero']['max_midspan_linear_mm'])}"
               f" / {_fmt(s18['full_zero']['max_cabin_linear_mm'])} mm, paper's formulation "
               f"{_fmt(s18['full_paper']['max_midspan_linear_mm'])} / {_fmt(s18['full_paper']['max_cabin_linear_mm'])} mm.")
    yield _row("Figs. 18-19: max beam / cabin, nonlinear", "10.7 / 5.5 mm",
               f"{_fmt(o['max_midspan_nonlinear_mm'])} / {_fmt(o['max_cabin_nonlinear_mm'])} mm",
               f"zero start: {_fmt(z['max_midspan_nonlinear_mm'])} / {_fmt(z['max_cabin_nonlinear_mm'])} mm; paper's "
               f"formulation: {_fmt(pp['max_midspan_nonlinear_mm'])} / {_fmt(pp['max_cabin_nonlinear_mm'])} mm", "")
    yield _row("§4.4: nonlinear increase, beam / cabin", "+5.9 % / +7.8 %",
               f"{o['beam_increase_pct']:+.2g} % / {o['cabin_increase_pct']:+.2g} %",
               f"zero start: {z['beam_increase_pct']:+.2g} % / {z['cabin_increase_pct']:+.2g} %; paper's formulation: "
               f"{pp['beam_increase_pct']:+.2g} % / {pp['cabin_increase_pct']:+.2g} %",
               "not reproducible: the only nonlinear terms act at O(theta^2) ~ 1e-3 of the payload weight.")


def _rows_fig09_10(s910: dict, st: dict):
    """Comparison rows of Figures 9-10: rope length."""
    r = [s910[f"T={T}"] for T in ROPE_PERIODS]
    yield _row("§4.2.2: swing periods (rope lengths chosen from them)", "4.79 / 5.35 / 6.18 / 7.57 s",
               _join([d["cruise_period_s"] for d in r], 4) + " s (measured)",
               "l_p = " + _join([d["rope_length_m"] for d in r], 4) + " m",
               "agrees (l_p = g T^2 / 4 pi^2, the paper does not list the lengths).")
    yield _row("Fig. 9: rope length has little effect on the beam", "little effect",
               _join([d["max_midspan_mm"] for d in r], 5) + " mm", "", "agrees (real physics: the payload weight "
               "does not depend on l_p).")
    yield _row("Fig. 10: swing amplitude in the cruise phase vs rope length", "increases with l_p",
               _join([d["cruise_max_rad"] for d in r], 3) + " rad", "", "follows 2 (a/g) abs(sin(pi t_a / T)): not "
               "monotonic in general, here it happens to increase (t_a = 5 s is just above T for 5.7 m).")


def _rows_fig08(s8: dict, st: dict):
    """Comparison rows of Figure 8: payload mass."""
    r = [s8[f"mp={m:g}"] for m in PAYLOAD_MASSES]
    yield _row("Fig. 8: deflection rises with payload mass", "increases",
               _join([d["max_midspan_ours_mm"] for d in r]) + " mm (m_p = 0 / 10 / 20 / 40 t)",
               f"slope {_fmt(s8['linear_fit_peak']['slope_mm_per_t'])} mm/t", "real statics (linear).")


def _rows_fig11(s11: dict, st: dict):
    """Comparison rows of Figure 11: cabin mass."""
    r = [s11[f"md={m:g}"] for m in CABIN_MASSES]
    yield _row("Fig. 11: cabin mass raises the beam amplitude a little", "small increase",
               _join([d["max_midspan_ours_mm"] for d in r]) + " mm (m_d = 0 / 1 / 2 / 4 t)", "",
               "real statics: the cabin's weight at x_d = 5 m.")


def _rows_fig12(s12: dict, st: dict):
    """Comparison rows of Figure 12: cabin position."""
    r = [s12[f"xd={x:g}"] for x in CABIN_POSITIONS]
    yield _row("Fig. 12: cabin nearer midspan -> larger amplitude", "increases",
               _join([d["max_midspan_mm"] for d in r]) + " mm (x_d = 3 / 5 / 9 / 14.25 m)",
               "cabin displacement: " + _join([d["max_cabin_displacement_mm"] for d in r]) + " mm",
               "real physics (the cabin's weight and its ride on the beam grow toward midspan).")


def _rows_fig02(s2: dict, st: dict):
    """Comparison rows of Figure 2: moving mass."""
    m = s2[f"mass_{FIG2_MASS:g}kg"]
    light = s2[f"mass_{FIG2_MASS / 1000:g}kg"]
    yield _row("Fig. 2: moving mass 70 kg, 3.34 m/s (validation)", "curves agree with refs [5, 14]",
               f"peak {_fmt(m['peak_moving_mass_mm'])} mm (moving force {_fmt(m['peak_moving_force_mm'])} mm)",
               f"history difference {_fmt(100 * m['max_history_difference_over_peak'])} % of peak; "
               f"m = {FIG2_MASS / 1000:g} kg: {_fmt(100 * light['max_history_difference_over_peak'])} %",
               f"the moving mass is not light (beam {_fmt(s2['beam_mass_kg'])} kg): its inertia shifts the "
               "oscillation; as m -> 0 the closed form is recovered.")


def _rows_fig03(s3: dict, st: dict):
    """Comparison rows of Figure 3: swing validation."""
    yield _row("Fig. 3: swing validation (l_p not given)", "similar to ref. [16]",
               f"max abs(theta) {_fmt(s3['max_abs_swing_rad'])} rad, period {_fmt(s3['period_measured_s'], 4)} s",
               f"rigid linear pendulum: max difference {_fmt(s3['max_diff_to_rigid_linear_pendulum_rad'])} rad",
               f"l_p = {s3['rope_length_chosen_m']:g} m chosen.")


_COMPARISON_ROWS = (("fig05_06", _rows_fig05_06), ("fig07", _rows_fig07), ("fig14", _rows_fig14), ("fig13_17", _rows_fig13_17), ("fig18_19", _rows_fig18_19), ("fig09_10", _rows_fig09_10), ("fig08", _rows_fig08), ("fig11", _rows_fig11), ("fig12", _rows_fig12), ("fig02", _rows_fig02), ("fig03", _rows_fig03))


def _comparison_table(n: dict, st: dict) -> str | None:
    """The paper's claims against ours and the variants, for the studies that were run; None if none was."""
    rows = [r for name, rows_of in _COMPARISON_ROWS if n.get(name) for r in rows_of(n[name], st)]
    if not rows:
        return None
    assert all(r.count("|") == 6 for r in rows), "a '|' inside a table cell"
    return "\n".join(["| item | paper | ours (static start) | variants | why they differ |",
                      "|---|---|---|---|---|"] + rows)


def _details_fig02(s2: dict) -> str:
    """A details line: §4.1.1's beam and moving mass."""
    return (f"- §4.1.1: beam mass {_fmt(s2['beam_mass_kg'])} kg, moving mass / beam mass "
            f"{_fmt(s2['mass_ratio_moving_over_beam'])}, first frequency {_fmt(s2['first_frequency_hz'])} Hz, "
            f"speed parameter alpha = v pi / (l omega_1) = {_fmt(s2['speed_parameter_alpha'])}; static "
            f"P l^3 / 48 E I = {_fmt(s2[f'mass_{FIG2_MASS:g}kg']['static_midspan_PL3_48EI_mm'])} mm; peak "
            f"ratio moving mass / moving force {_fmt(s2[f'mass_{FIG2_MASS:g}kg']['peak_ratio_mass_over_force'], 4)}"
            f", rms difference {_fmt(100 * s2[f'mass_{FIG2_MASS:g}kg']['rms_history_difference_over_peak'])} % "
            "of the peak.")


def _details_fig03(s3: dict) -> str:
    """A details line: §4.1.2's beam and pendulum."""
    return (f"- §4.1.2: beam mass {_fmt(s3['beam_mass_kg'])} kg = {_fmt(s3['beam_mass_over_trolley_mass'])} "
            f"x m_c; a rectangular section with A and I as printed is {_fmt(s3['implied_rect_section_depth_mm'])}"
            f" mm deep; static midspan deflection under both masses {_fmt(s3['static_midspan_full_load_mm'])} "
            f"mm (l_b / {_fmt(6000 / s3['static_midspan_full_load_mm'], 2)}); first beam frequency "
            f"{_fmt(s3['first_beam_frequency_hz'])} Hz; the ramps' quasi-static angle a/g = "
            f"{_fmt(s3['quasi_static_angle_accel_rad'])} rad against theta0 = 0.01 rad; period "
            f"{_fmt(s3['period_measured_s'], 4)} s measured, {_fmt(s3['period_formula_s'], 4)} s formula.")


def _details_fig13_17(s13: dict) -> str:
    """A details line: the cabin oscillator at k_d = 1e7."""
    d7 = s13["kd=1e+07"]
    p = TABLE1.replace(cabin_stiffness=1e7)
    zeta = p.cabin_damping / (2 * math.sqrt(p.cabin_stiffness * p.cabin_mass))
    step = p.cabin_mass * p.gravity / p.cabin_stiffness * (1 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)))
    return (f"- Cabin, k_d = 1e7 N/m: zeta_d = c_d / 2 sqrt(k_d m_d) = {_fmt(zeta)}; the paper's fixed-base "
            f"oscillator from rest peaks at (m_d g / k_d)(1 + exp(-zeta pi / sqrt(1 - zeta^2))) = "
            f"{_fmt(step * 1e3)} mm, its simulated relative displacement {_fmt(d7['max_abs_relative_paper_mm'])}"
            f" mm. Cabin acceleration after the first second, all-zero start, k_d = 1e7 .. 1e10: ours "
            + _join([s13[f"kd={kd:g}"]["max_abs_cabin_acceleration_after_1s_zero_m_s2"] for kd in STIFFNESSES])
            + " m/s^2, paper's formulation "
            + _join([s13[f"kd={kd:g}"]["max_abs_cabin_acceleration_after_1s_paper_m_s2"] for kd in STIFFNESSES])
            + " m/s^2 (static start: " + _join([s13[f"kd={kd:g}"]["max_abs_cabin_acceleration_ours_m_s2"]
                                                  for kd in STIFFNESSES]) + " m/s^2).")


def _details_fig18_19(s18: dict) -> str:
    """A details line: §4.4's nonlinearity."""
    return (f"- §4.4: largest |nonlinear - linear| midspan difference over the whole history: "
            f"{_fmt(s18['ours']['max_beam_history_difference_mm'])} mm (ours), "
            f"{_fmt(s18['paper']['max_beam_history_difference_mm'])} mm (paper's formulation); peak swing "
            f"{_fmt(s18['ours']['max_swing_nonlinear_rad'])} rad, theta^2 = "
            f"{_fmt(s18['ours']['max_swing_nonlinear_rad'] ** 2)}.")


_DETAILS = (("fig02", _details_fig02), ("fig03", _details_fig03), ("fig13_17", _details_fig13_17), ("fig18_19", _details_fig18_19))


def _convergence_table(s13: dict) -> str:
    """Peak cabin acceleration of k_d = 1e9, 1e10 at each step of CONVERGENCE_DTS."""
    conv = s13["convergence_peak_cabin_acceleration_m_s2"]
    lines = ["| k_d [N/m] | " + " | ".join(f"dt = {dt:g} s" for dt in CONVERGENCE_DTS) + " |",
             "|---|" + "---|" * len(CONVERGENCE_DTS)]
    for kd in (1e9, 1e10):
        lines.append(f"| {kd:.0e} | " + " | ".join(_fmt(conv.get(f"kd={kd:g}/dt={dt:g}"), 4)
                                                 for dt in CONVERGENCE_DTS) + " |")
    return "\n".join(lines)


def _start_condition_table(s56: dict, s14: dict | None) -> str:
    """Peak midspan deflection of each start condition and formulation (Figures 5 and 14)."""
    lines = ["| V_m [m/s] | ours static [mm] | ours zero start [mm] | paper's formulation [mm] | "
             f"reconstruction, I = 0.128 [mm] | alternative, loads / {_fmt(RECON_INERTIA / TABLE1.beam_inertia)} [mm] | paper [mm] |",
             "|---|---|---|---|---|---|---|"]
    for x, pv in zip(SPEEDS, (3.7, 3.8, 3.9)):
        d = s56[f"v={x}"]
        lines.append(f"| {x} | {_fmt(d['max_midspan_ours_mm'])} | {_fmt(d['max_midspan_zero_mm'])} | "
                     f"{_fmt(d['max_midspan_paper_mm'])} | {_fmt(d['max_midspan_recon_mm'])} | "
                     f"{_fmt(d['max_midspan_recon_load_mm'])} | {pv} |")
    if s14:
        for xi, pv in zip(DAMPINGS, (3.8, 3.55)):
            d = s14[f"xi={xi:g}"]
            lines.append(f"| 1.2, xi = {xi:g} | {_fmt(d['max_midspan_ours_mm'])} | {_fmt(d['max_midspan_zero_mm'])} | "
                         f"{_fmt(d['max_midspan_paper_mm'])} | {_fmt(d['max_midspan_recon_mm'])} | "
                         f"{_fmt(d['max_midspan_recon_load_mm'])} | {pv} |")
    return "\n".join(lines)


def render_tables(n: dict) -> dict[str, str]:
    """Markdown blocks keyed by marker name; a block is left out when its studies were not run."""
    blocks = {}
    st = n.get("statics", {})
    if st:
        blocks["statics"] = _statics_table(st)
    comparison = _comparison_table(n, st)
    if comparison:
        blocks["comparison"] = comparison
    details = [lines_of(n[name]) for name, lines_of in _DETAILS if n.get(name)]
    if details:
        blocks["details"] = "\n".join(details)
    if n.get("fig13_17"):
        blocks["cabin_convergence"] = _convergence_table(n["fig13_17"])
    if n.get("fig05_06"):
        blocks["start_condition"] = _start_condition_table(n["fig05_06"], n.get("fig14"))
    return blocks


CAPTIONS = {
    "fig02_moving_mass.png": "§4.1.1: 70 kg at 3.34 m/s over a pinned 10 m beam (A = 9.0024e-4 m^2, I = 1.04e-6 m^4, "
    "rho = 7820, E = 2.068e11, undamped, N = 9 modes), against the closed-form moving force; right: the difference, "
    "and the same for a 1000x lighter mass.",
    "fig03_swing_validation.png": "§4.1.2: m_c = m_p = 97.9 kg on a 6 m beam (A = 2.04e-2 m^2 as printed, "
    "I = 2.13e-7 m^4, rho = 8000, E = 2.11e11), 0 -> 6 m with t1/t2/t3 = 15/45/60 s, V = 0.1333 m/s, theta0 = "
    "-0.01 rad, no cabin, no damping, full loads; rope length 1 m (chosen, not given), against the rigid-support "
    "linear pendulum.",
    "fig04_speed_patterns.png": "Figure 4: 2.25 m -> 26.25 m with 5 s ramps at V_m = 0.4, 0.8, 1.2 m/s.",
    "fig05_speed_deflection.png": "Figure 5: midspan deflection, Table 1; (a) this model from static equilibrium, "
    "(b) the paper's formulation (all-zero start, damping 2 xi, fixed-base cabin).",
    "fig06_speed_swing.png": "Figure 6: swing angle for the three speed patterns (this model; the paper's "
    "formulation gives the same swing).",
    "fig07_trolley_mass.png": "Figure 7: m_c = 10, 20, 30 t, V_m = 1.2 m/s (the paper does not say which pattern; "
    "Table 1's V_max).",
    "fig08_payload_mass.png": "Figure 8: m_p = 0, 10, 20, 40 t (chosen), V_m = 1.2 m/s.",
    "fig09_rope_deflection.png": "Figure 9: rope lengths g T^2 / 4 pi^2 for the paper's periods 4.79, 5.35, 6.18, "
    "7.57 s (5.70, 7.11, 9.49, 14.24 m), V_m = 0.4 m/s (the text's 0-5 / 5-60 / 60-65 s phases).",
    "fig10_rope_swing.png": "Figure 10: swing angle for the same four rope lengths.",
    "fig11_cabin_mass.png": "Figure 11: m_d = 0, 1, 2, 4 t (chosen) at x_d = 5 m, V_m = 1.2 m/s.",
    "fig12_cabin_position.png": "Figure 12: x_d = 3, 5, 9, 14.25 m (chosen), m_d = 2 t, V_m = 1.2 m/s; beam and "
    "cabin.",
    "fig13_stiffness_beam.png": "Figure 13: k_d = 1e7 .. 1e10 N/m, beam midspan; (a) this model, (b) the paper's "
    "formulation.",
    "fig14_damping.png": "Figure 14: xi = 0.001 and 0.007; (a) this model from static equilibrium, (b) this model "
    "from the all-zero start, (c) the paper's formulation.",
    "fig15_cabin_displacement.png": "Figure 15: cabin displacement for k_d = 1e7 .. 1e10 N/m (dt 1e-3, 1e-3, 2e-4, "
    "1e-4 s).",
    "fig16_cabin_relative.png": "Figure 16: cabin-beam relative displacement; (c) its dynamic part in this model.",
    "fig17_cabin_acceleration.png": "Figure 17: cabin acceleration; (b) from t = 1 s (the all-zero start drops the "
    "cabin at t = 0).",
    "fig18_nonlinear_beam.png": "Figure 18: linear (dashed) against nonlinear, m_c = m_p = 2 t, k_d = 1e7 N/m, "
    "V_m = 1.2 m/s, beam midspan.",
    "fig19_nonlinear_cabin.png": "Figure 19: the same, cabin displacement.",
}


def render_figures_block(names: Sequence[str]) -> str:
    lines = []
    for name in sorted(names):
        lines.append(f"![{name}](figures/{name})\n\n*{name}* - {CAPTIONS.get(name, '')}\n")
    return "\n".join(lines)


def update_doc(doc: Path, blocks: dict[str, str]) -> list[str]:
    """Replace each ``<!-- BEGIN GENERATED: name -->`` ... ``<!-- END GENERATED: name -->`` block of ``doc``."""
    text = doc.read_text()
    done = []
    for name, body in blocks.items():
        begin, end = f"<!-- BEGIN GENERATED: {name} -->", f"<!-- END GENERATED: {name} -->"
        i, j = text.find(begin), text.find(end)
        if i < 0 or j < i:
            continue
        text = text[:i + len(begin)] + "\n" + body + "\n" + text[j:]
        done.append(name)
    doc.write_text(text)
    return done
