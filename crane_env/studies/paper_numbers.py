"""Every number that ``docs/model.md`` quotes about the paper, computed from Table 1 and the model.

    python -m crane_env.studies.paper_numbers            # everything (about a minute on this machine)
    python -m crane_env.studies.paper_numbers --quick    # skip the independent scipy integrations of the paper's equations

Sections: Table 1's derived values; the static midspan deflection Table 1 implies against the deflections the
paper reports, with the factor each candidate misprint would need; the swing angles and the paper's units
slip; the swing period; the static start against the paper's all-zero start; the damping ratio a bare beam mode
decays with (ours against the paper's eq. 11/13/Appendix); the effect of each of the paper's equation errors on
the nominal move (the paper's eqs. 13-15 integrated independently with scipy); the stability of Newmark with
the paper's eq. (18) bound and of the paper's staggered one-pass scheme (§3).

The functions are importable (tests/test_paper_numbers.py uses them); ``main()`` prints.  The scipy
integrations live in :mod:`.paper_integration`, the stability analyses in :mod:`.paper_stability`.  All runs use the
paper's Table 1 (``CraneParams()``) unless a line says otherwise, load share 0.5 (§4.2), dt = 1 ms.
"""

from __future__ import annotations

import argparse
import functools
import math

import numpy as np

from crane_env.physics.params import CraneParams
from crane_env.physics.profiles import StationaryProfile
from crane_env.physics.simulate import simulate, simulate_kernel

from .paper_integration import paper_equation_effects
from .paper_stability import newmark_sdof_spectral_radius, staggered_analysis
from .scenario import ACCEL_TIME, DT, START, TABLE1, paper_profile


# ---- what the paper reports (section: value) -------------------------------------------------------------------
PAPER = {
    "deflection_by_speed_mm": {0.4: 3.7, 0.8: 3.8, 1.2: 3.9},          # §4.2.1, Fig. 5
    "deflection_by_trolley_mass_mm": {10e3: 2.7, 20e3: 3.6, 30e3: 4.4},  # §4.2.1, Fig. 7
    "deflection_by_damping_mm": {0.001: 3.8, 0.007: 3.55},              # §4.2.4, Fig. 14
    "deflection_linear_nonlinear_mm": (10.1, 10.7),                     # §4.4 (m_c = m_p = 2000 kg, k_d = 1e7)
    "cabin_linear_nonlinear_mm": (5.1, 5.5),                            # §4.4
    "cabin_kd1e7_displacement_mm": 7.7,                                 # §4.3, Fig. 15
    "cabin_kd1e7_relative_mm": 5.2,                                     # §4.3, Fig. 16
    "swing_deg": {"accel": 2.75, "decel": 3.15},                         # §4.2.1 at 1.2 m/s
    "swing_rad": {0.4: (0.17, 0.18), 0.8: (0.32, 0.38), 1.2: (0.49, 0.55)},  # §4.2.1 (accel, decel) "rad"
    "swing_period_s": 4.7894,                                            # §4.2.1
}


@functools.lru_cache(maxsize=None)
def run(params: CraneParams = TABLE1, v_max: float = 1.2, initial_state: str = "static",
        extra_time: float = 0.0, dt: float = DT):
    """simulate() of the paper's move (cached)."""
    prof = paper_profile(v_max)
    return simulate(params, prof, t_end=prof.duration + extra_time, dt=dt, initial_state=initial_state)


# ---------------------------------------------------------------------------------------------------------------
# static deflections
def point_load_midspan(params: CraneParams, load: float, a: float) -> float:
    """Euler-Bernoulli midspan deflection [m] of a simply supported beam under a point load at x = a."""
    lb, ei = params.beam_length, params.bending_stiffness
    a = min(a, lb - a)  # symmetric
    x = 0.5 * lb
    return load * a * (lb - x) * (2 * lb * x - x * x - a * a) / (6 * lb * ei)


def static_numbers(params: CraneParams = TABLE1) -> dict:
    """Static midspan deflections Table 1 implies (trolley and payload parked at midspan)."""
    p = params
    g, lb, ei = p.gravity, p.beam_length, p.bending_stiffness
    half = p.load_share * (p.trolley_mass + p.payload_mass) * g
    full = (p.trolley_mass + p.payload_mass) * g
    out = {
        "P_half_N": half,
        "half_load_mm": 1e3 * half * lb**3 / (48 * ei),
        "full_load_mm": 1e3 * full * lb**3 / (48 * ei),
        "cabin_mm": 1e3 * point_load_midspan(p, p.cabin_mass * g, p.cabin_position),
        "self_weight_mm": 1e3 * 5 * p.beam_mass_per_length * g * lb**4 / (384 * ei),
        "modal_N5_mm": 1e3 * p.replace(n_modes=5).static_midspan_deflection(),
        "modal_N5_no_cabin_mm": 1e3 * p.replace(n_modes=5, cabin_mass=0.0).static_midspan_deflection(),
        "modal_N1_no_cabin_mm": 1e3 * p.replace(n_modes=1, cabin_mass=0.0).static_midspan_deflection(),
        "per_tonne_trolley_mm": 1e3 * p.load_share * 1000.0 * g * lb**3 / (48 * ei),
    }
    out["half_plus_cabin_mm"] = out["half_load_mm"] + out["cabin_mm"]
    return out


def fit_line(xs, ys):
    """Least-squares slope and intercept."""
    slope, intercept = np.polyfit(np.asarray(xs, float), np.asarray(ys, float), 1)
    return float(slope), float(intercept)


def peak_mm(params: CraneParams = TABLE1, v_max: float = 1.2, initial_state: str = "static") -> float:
    return 1e3 * float(run(params, v_max, initial_state).midspan_deflection.max())


def deflection_studies() -> dict:
    """Our peak midspan deflection for every case where the paper reports one (static and all-zero start)."""
    p = TABLE1
    out = {}
    for st in ("static", "zero"):
        out[("speed", st)] = {v: peak_mm(p, v, st) for v in (0.4, 0.8, 1.2)}
        out[("trolley", st)] = {m: peak_mm(p.replace(trolley_mass=m), 1.2, st) for m in (10e3, 20e3, 30e3)}
        out[("damping", st)] = {xi: peak_mm(p.replace(damping_ratio=xi), 1.2, st) for xi in (0.001, 0.007)}
        # the paper's damping is twice the stated ratio (eqs. 11, 13, Appendix): what its runs would show
        out[("damping_paper_doubled", st)] = {xi: peak_mm(p.replace(damping_ratio=2 * xi), 1.2, st)
                                              for xi in (0.001, 0.007)}
        p44 = p.replace(trolley_mass=2000.0, payload_mass=2000.0, cabin_stiffness=1e7)
        lin = run(p44.replace(nonlinear=False), 1.2, st)
        non = run(p44, 1.2, st)
        out[("sec4.4", st)] = {
            "linear_mm": 1e3 * lin.midspan_deflection.max(), "nonlinear_mm": 1e3 * non.midspan_deflection.max(),
            "cabin_linear_mm": 1e3 * np.abs(lin.cabin_displacement).max(),
            "cabin_nonlinear_mm": 1e3 * np.abs(non.cabin_displacement).max(),
            "static_mm": 1e3 * p44.static_midspan_deflection(),
        }
        kd7 = run(p.replace(cabin_stiffness=1e7), 1.2, st)
        out[("cabin_kd1e7", st)] = {"displacement_mm": 1e3 * np.abs(kd7.cabin_displacement).max(),
                                    "relative_mm": 1e3 * np.abs(kd7.cabin_relative_displacement).max(),
                                    "static_stretch_mm": 1e3 * p.cabin_mass * p.gravity / 1e7}
    return out


def hypotheses() -> list[tuple[str, float, float | None]]:
    """Candidate misprints/assumptions behind the paper's 3.7-3.9 mm: (name, the static midspan deflection it
    gives [mm], the peak midspan of the 1.2 m/s move from the paper's all-zero start [mm] or None)."""
    p = TABLE1
    s = static_numbers(p)
    g = p.gravity
    cases = [
        ("Table 1 as printed, half loads + cabin (N = 5)", p),
        ("full trolley + payload on the girder (Appendix P_M)", p.replace(load_share=1.0)),
        ("I = 0.093 m^4 (I off by 10)", p.replace(beam_inertia=0.093)),
        ("I = 0.128 m^4 (Table 1's value of A)", p.replace(beam_inertia=0.128)),
        ("I = 0.128 m^4 and no cabin on the beam (eq. 2 reading)", p.replace(beam_inertia=0.128, cabin_mass=0.0)),
        ("E I ten times larger, any cause (same as I x 10)", p.replace(youngs_modulus=10 * p.youngs_modulus)),
        ("m_c = m_p = 2000 kg (as in the paper's §4.4)", p.replace(trolley_mass=2000.0, payload_mass=2000.0)),
        ("m_c = m_p = 2000 kg, no cabin", p.replace(trolley_mass=2000.0, payload_mass=2000.0, cabin_mass=0.0)),
        ("all masses / 10 (m_c, m_p, m_d)", p.replace(trolley_mass=2000.0, payload_mass=2000.0, cabin_mass=200.0)),
        ("one mode only (N = 1)", p.replace(n_modes=1)),
    ]
    rows = [(name, 1e3 * q.static_midspan_deflection(), peak_mm(q, 1.2, "zero")) for name, q in cases]
    rows.insert(1, ("  the same, closed form P l^3/48EI + cabin point load", s["half_plus_cabin_mm"], None))
    rows.append(("gravity left out (loads in kgf read as N)", s["modal_N5_mm"] / g, None))
    rows.append(("beam self-weight added (5 m_b g l^4/384 EI)", s["modal_N5_mm"] + s["self_weight_mm"], None))
    return rows


def reconstruction() -> dict:
    """The one set of assumptions we found that reproduces the paper's §4.2 deflections (also found independently
    in docs/paper-comparison.md): I = 0.128 m^4 (the number Table 1 prints for A), no cabin load on the beam (the
    cabin decoupled, as eq. (2)'s reading of the cabin gives, section 12 item 3 of docs/model.md), the paper's
    doubled damping (2 xi) and its all-zero start.  Our peak midspan deflection [mm] for every §4.2 case, and
    what the same I gives for the §4.4 case (with its cabin)."""
    base = TABLE1.replace(beam_inertia=0.128, cabin_mass=0.0)
    out = {}
    for st in ("zero", "static"):
        q = base.replace(damping_ratio=2 * TABLE1.damping_ratio)
        out[("speed", st)] = {v: peak_mm(q, v, st) for v in (0.4, 0.8, 1.2)}
        out[("trolley", st)] = {m: peak_mm(q.replace(trolley_mass=m), 1.2, st) for m in (10e3, 20e3, 30e3)}
        out[("damping", st)] = {xi: peak_mm(base.replace(damping_ratio=2 * xi), 1.2, st) for xi in (0.001, 0.007)}
    p44 = TABLE1.replace(beam_inertia=0.128, trolley_mass=2000.0, payload_mass=2000.0, cabin_stiffness=1e7,
                         damping_ratio=2 * TABLE1.damping_ratio)
    out["sec4.4_zero_mm"] = peak_mm(p44, 1.2, "zero")
    out["sec4.4_static_mm"] = 1e3 * p44.static_midspan_deflection()
    return out


# ---------------------------------------------------------------------------------------------------------------
# swing
def swing_amplitudes(v_max: float, params: CraneParams = TABLE1, dt: float = DT) -> dict:
    """Peak |theta| [rad] in the acceleration phase, the cruise, the deceleration phase and after the stop
    (15 s), with the quasi-static angle atan(a/g) of the ramp."""
    prof = paper_profile(v_max)
    r = run(params, v_max, "static", 15.0, dt)
    t, th = r.t, np.abs(r.swing_angle)
    t_dec = prof.duration - ACCEL_TIME
    a = v_max / ACCEL_TIME
    return {
        "accel": float(th[t <= ACCEL_TIME + 1e-9].max()),
        "cruise": float(th[(t > ACCEL_TIME) & (t < t_dec)].max()),
        "decel": float(th[(t >= t_dec) & (t <= prof.duration + 1e-9)].max()),
        "after": float(th[t > prof.duration].max()),
        "quasi_static": math.atan(a / params.gravity),
        "residual_after_ramp": 2 * math.atan(a / params.gravity)
        * abs(math.sin(math.pi * ACCEL_TIME / params.swing_period)),
    }


def zero_crossing_period(t, x) -> float:
    """Mean period from the linearly interpolated zero crossings of x(t) (one crossing per half period)."""
    s = np.sign(x)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    tz = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    if tz.size < 3:
        raise ValueError("not enough zero crossings to measure a period")
    return float(2.0 * np.mean(np.diff(tz)))


def swing_periods(params: CraneParams = TABLE1) -> dict:
    """Formula, the cruise phase of the nominal move, and a free swing of 0.05 rad on the parked trolley."""
    r = run(params, 1.2, "static")
    m = (r.t > ACCEL_TIME) & (r.t < paper_profile(1.2).duration - ACCEL_TIME)
    free = simulate(params, StationaryProfile(START), t_end=30.0, dt=DT, initial_swing_angle=0.05)
    th0 = 0.05
    return {
        "formula": params.swing_period,
        "cruise_phase": zero_crossing_period(r.t[m], r.swing_angle[m]),
        "free_0.05rad": zero_crossing_period(free.t, free.swing_angle),
        "free_0.05rad_theory": params.swing_period * (1 + th0**2 / 16 + 11 * th0**4 / 3072),
    }


def pendulum_load_ratio(params: CraneParams = TABLE1) -> float:
    """max |M_p l (sin th th'' + cos th th'^2)| / (M_t g) on the nominal move: the largest relative change of
    the load on the beam that the swing nonlinearity (the only term nonlinear=False drops) can make."""
    r = run(params, 1.2, "static")
    n = params.n_modes
    th, thd, thdd = r.y[:, n], r.dy[:, n], r.ddy[:, n]
    pend = params.girder_payload_mass * params.rope_length * (np.sin(th) * thdd + np.cos(th) * thd**2)
    return float(np.abs(pend).max() / ((params.girder_trolley_mass + params.girder_payload_mass) * params.gravity))


# ---------------------------------------------------------------------------------------------------------------
# damping
def bare_mode_decay(mode: int, damping_ratio: float, n_modes: int = 3, t_end: float | None = None,
                    dt: float = 2e-4, amplitude: float = 1e-3) -> dict:
    """Release mode ``mode`` of the bare beam (no trolley, payload or cabin mass) from q = amplitude at rest,
    integrate with the package's Newmark kernel (the engine of ``simulate``, which cannot set a modal initial
    displacement), and measure the damping ratio from the logarithmic decrement of the peaks.

    Returns measured zeta, the model's C_i / (2 sqrt(K_i M_i)), and the largest other modal coordinate."""
    p = CraneParams(trolley_mass=0.0, payload_mass=0.0, cabin_mass=0.0, damping_ratio=damping_ratio,
                    n_modes=n_modes)
    n = n_modes
    omega = float(p.modal_frequencies[mode - 1])
    period = 2 * math.pi / omega
    if t_end is None:
        t_end = 40 * period
    steps = int(round(t_end / dt))
    xs = np.full(steps + 1, START)
    vs = np.zeros(steps + 1)
    accs = np.zeros(steps)
    y = np.zeros(n + 2)
    dy = np.zeros(n + 2)
    ddy = np.zeros(n + 2)
    y[mode - 1] = amplitude
    out_y = np.empty((steps + 1, n + 2))
    out_dy = np.empty_like(out_y)
    out_ddy = np.empty_like(out_y)
    iters = np.zeros(steps + 1, dtype=np.int64)
    lengths, zeros = np.full(steps + 1, p.rope_length), np.zeros(steps + 1)
    done = simulate_kernel(p.packed(), xs, vs, accs, lengths, zeros, zeros, zeros, dt, 0.25, 0.5, 1e-12, 25, y, dy,
                           ddy, out_y, out_dy, out_ddy, iters)
    if done != steps:
        raise RuntimeError("bare-beam run did not complete")
    t = dt * np.arange(steps + 1)
    q = out_y[:, mode - 1]
    k = np.nonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:]))[0] + 1
    # parabolic refinement of each peak
    y0, y1, y2 = q[k - 1], q[k], q[k + 1]
    denom = y0 - 2 * y1 + y2
    shift = 0.5 * (y0 - y2) / denom
    peaks = y1 - 0.25 * (y0 - y2) * shift
    tp = t[k] + shift * dt
    slope, _ = np.polyfit(tp, np.log(peaks), 1)
    zeta_omega = -slope
    # log decrement delta = zeta omega T_d -> zeta = delta / sqrt(4 pi^2 + delta^2)
    td = float(np.mean(np.diff(tp)))
    delta = zeta_omega * td
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    i = mode - 1
    model_ratio = p.modal_damping[i] / (2 * math.sqrt(p.modal_stiffness[i] * p.modal_mass))
    others = np.delete(out_y[:, :n], i, axis=1)
    return {"zeta": zeta, "model_ratio": float(model_ratio), "omega": omega, "peaks": int(k.size),
            "other_modes_max": float(np.abs(others).max()) if others.size else 0.0}


def paper_damping_ratio(params: CraneParams = TABLE1, mode: int = 1) -> dict:
    """The damping ratio the paper's eqs. (13) and (A.1) give to a bare mode: (13) has 2 xi m_b l_b omega_j
    over the modal mass m_b l_b / 2; the Appendix has 4 xi omega in the unit-mass form."""
    p = params
    i = mode - 1
    om = float(p.modal_frequencies[i])
    c13 = 2 * p.damping_ratio * p.beam_mass_per_length * p.beam_length * om
    cA = 4 * p.damping_ratio * om
    c11 = 2 * p.damping_ratio * p.beam_mass_per_length * om  # N s/m per metre: dimensionally not a modal coefficient
    return {
        "eq13_ratio": c13 / (2 * om * p.modal_mass),
        "appendix_ratio": cA / (2 * om),
        "eq11_ratio_if_read_as_modal": c11 / (2 * om * p.modal_mass),
        "stated": p.damping_ratio,
    }


# ---------------------------------------------------------------------------------------------------------------
def _fmt(x, nd=3):
    return f"{x:.{nd}f}"


def _paper_trolley_line() -> tuple[float, float]:
    """The line through the paper's 10 / 20 / 30 t deflections: (slope [mm/t], intercept [mm])."""
    return fit_line([10, 20, 30], list(PAPER["deflection_by_trolley_mass_mm"].values()))


def _print_table1(p: CraneParams) -> None:
    """Table 1's derived values."""
    print("== Table 1, derived ==")
    print(f"m_b = rho A = {p.beam_mass_per_length:.2f} kg/m; girder mass {p.beam_mass:.0f} kg; "
          f"modal mass m_b l_b/2 = {p.modal_mass:.1f} kg; EI = {p.bending_stiffness:.4e} N m^2")
    print("omega_i [rad/s] =", np.round(p.modal_frequencies, 3), " f_1 =", _fmt(p.modal_frequencies[0] / 2 / math.pi),
          "Hz")
    print(f"cabin on a rigid beam: sqrt(k_d/m_d) = {p.cabin_frequency:.1f} rad/s; zeta_d = c_d/(2 sqrt(k_d m_d)) = "
          f"{p.cabin_damping / (2 * math.sqrt(p.cabin_stiffness * p.cabin_mass)):.4f}")
    print(f"swing period 2 pi sqrt(l_p/g) = {p.swing_period:.4f} s")
    mt = p.girder_trolley_mass + p.girder_payload_mass
    print(f"modal stiffness K_1 = EI (pi/l_b)^4 l_b/2 = {p.modal_stiffness[0]:.4e} N/m; the spurious stiffness "
          f"of eq. (13)'s x_c' term, M_t v_c pi/l_b at 1.2 m/s = {mt * 1.2 * math.pi / p.beam_length:.4e} N/m "
          f"({mt * 1.2 * math.pi / p.beam_length / p.modal_stiffness[0]:.2e} K_1)")


def _print_statics(p: CraneParams) -> dict:
    """The static midspan deflection Table 1 implies; returns static_numbers()."""
    print("\n== Static midspan deflection Table 1 implies (trolley + payload at midspan) ==")
    s = static_numbers(p)
    print(f"half of trolley+payload, P = {s['P_half_N']:.0f} N: P l^3/48EI = {s['half_load_mm']:.2f} mm "
          f"(full loads: {s['full_load_mm']:.2f} mm)")
    print(f"cabin m_d g at x_d = 5 m adds {s['cabin_mm']:.3f} mm at midspan; half loads + cabin = "
          f"{s['half_plus_cabin_mm']:.2f} mm")
    print(f"modal model N = 5: {s['modal_N5_mm']:.2f} mm with cabin, {s['modal_N5_no_cabin_mm']:.2f} mm without "
          f"(N = 1: {s['modal_N1_no_cabin_mm']:.2f} mm)")
    print(f"beam self-weight alone (5 m_b g l^4 / 384 EI, not part of the model's deflection): "
          f"{s['self_weight_mm']:.2f} mm")
    print(f"slope: {s['per_tonne_trolley_mm']:.4f} mm per tonne of trolley mass (load share 0.5)")
    return s


def _print_deflections(p: CraneParams) -> None:
    """The deflections the paper reports against ours, from both starts."""
    print("\n== Reported deflections against ours (peak midspan, mm) ==")
    studies = deflection_studies()
    for st in ("static", "zero"):
        print(f"-- start: {st}")
        sp_ = studies[("speed", st)]
        for v, paper in PAPER["deflection_by_speed_mm"].items():
            print(f"  v = {v} m/s: paper {paper} mm, ours {sp_[v]:.2f} mm, ratio ours/paper {sp_[v] / paper:.1f}")
        tr = studies[("trolley", st)]
        for m, paper in PAPER["deflection_by_trolley_mass_mm"].items():
            print(f"  trolley {m / 1e3:.0f} t: paper {paper} mm, ours {tr[m]:.2f} mm, ratio {tr[m] / paper:.1f}")
        ps, pi_ = _paper_trolley_line()
        os_, oi = fit_line([10, 20, 30], [tr[m] for m in (10e3, 20e3, 30e3)])
        print(f"  line through 10/20/30 t: paper {ps:.4f} mm/t + {pi_:.3f} mm; ours {os_:.4f} mm/t + {oi:.3f} mm; "
              f"slope ratio {os_ / ps:.2f}, intercept ratio {oi / pi_:.2f}")
        dm = studies[("damping", st)]
        dd = studies[("damping_paper_doubled", st)]
        print(f"  xi 0.001 / 0.007: paper 3.8 / 3.55 mm (ratio {3.8 / 3.55:.4f}); ours {dm[0.001]:.3f} / "
              f"{dm[0.007]:.3f} mm (ratio {dm[0.001] / dm[0.007]:.4f}); with the paper's doubled damping "
              f"{dd[0.001]:.3f} / {dd[0.007]:.3f} mm (ratio {dd[0.001] / dd[0.007]:.4f})")
        s44 = studies[("sec4.4", st)]
        print(f"  §4.4 (m_c = m_p = 2000 kg, k_d = 1e7): paper linear/nonlinear 10.1 / 10.7 mm, ours "
              f"{s44['linear_mm']:.3f} / {s44['nonlinear_mm']:.3f} mm (static {s44['static_mm']:.3f} mm); cabin paper "
              f"5.1 / 5.5 mm, ours {s44['cabin_linear_mm']:.3f} / {s44['cabin_nonlinear_mm']:.3f} mm")
        kd7 = studies[("cabin_kd1e7", st)]
        print(f"  k_d = 1e7 (Table 1 otherwise): cabin displacement paper 7.7 mm, ours {kd7['displacement_mm']:.2f} mm;"
              f" spring stretch paper 5.2 mm, ours {kd7['relative_mm']:.3f} mm (static stretch "
              f"{kd7['static_stretch_mm']:.3f} mm)")
    zeta_d7 = p.cabin_damping / (2 * math.sqrt(1e7 * p.cabin_mass))
    step_peak = (1 + math.exp(-math.pi * zeta_d7 / math.sqrt(1 - zeta_d7**2))) * p.cabin_mass * p.gravity / 1e7
    print(f"  paper's own eq. (15) in e = z_d - w_d: m_d e'' + c_d e' + k_d e = m_d g whatever the beam does; from the "
          f"zero start e peaks at {1e3 * step_peak:.3f} mm for k_d = 1e7 (zeta_d = {zeta_d7:.4f}); no step response of "
          f"a damped oscillator exceeds 2 m_d g/k_d = {2e3 * p.cabin_mass * p.gravity / 1e7:.3f} mm")
    print(f"  swing-load nonlinearity on the nominal move: max |M_p l (sin th th'' + cos th th'^2)| / (M_t g) = "
          f"{pendulum_load_ratio(p):.2e}")


def _print_hypotheses(s: dict) -> None:
    """The candidate misprints behind the paper's 3.7-3.9 mm."""
    ps, pi_ = _paper_trolley_line()
    print("\n-- candidate explanations of the paper's 3.7-3.9 mm (static midspan deflection each gives) --")
    lo, hi = 3.7, 3.9
    print(f"  {'hypothesis':58s} {'static':>8s}  factor to 3.9..3.7 | {'zero-start peak, 1.2 m/s':>24s}  factor")
    for name, val, zero in hypotheses():
        z = f"{zero:8.3f} mm  {zero / hi:6.2f} .. {zero / lo:6.2f}" if zero is not None else "       -"
        print(f"  {name:58s} {val:8.3f} mm  {val / hi:6.2f} .. {val / lo:6.2f} | {z}")
    print(f"  single stiffness (or load) factor that fits 10/20/30 t: slope {s['per_tonne_trolley_mm'] / ps:.2f}; "
          f"intercept (payload + cabin, static) "
          f"{(s['modal_N5_mm'] - 20 * s['per_tonne_trolley_mm']) / pi_:.2f}; cabin share of the intercept: ours "
          f"{s['cabin_mm'] / (s['modal_N5_mm'] - 20 * s['per_tonne_trolley_mm']):.3f}")
    pay_only = (s["modal_N5_mm"] - 20 * s["per_tonne_trolley_mm"] - s["cabin_mm"])
    print(f"  if only m_c, m_p were scaled by 1/{s['per_tonne_trolley_mm'] / ps:.1f} (a mass-unit slip), the intercept "
          f"would be {pay_only / (s['per_tonne_trolley_mm'] / ps) + s['cabin_mm']:.3f} mm, not the paper's {pi_:.3f} mm")


def _print_reconstruction() -> None:
    """The reconstruction (I = 0.128 m^4, no cabin weight, 2 xi, zero start)."""
    print("\n-- reconstruction: I = 0.128 m^4, no cabin on the beam, damping 2 xi (the paper's), all-zero start --")
    rec = reconstruction()
    for st in ("zero", "static"):
        sp_, tr, dm = rec[("speed", st)], rec[("trolley", st)], rec[("damping", st)]
        print(f"  {st:6s} start: v 0.4/0.8/1.2: " + " / ".join(f"{sp_[v]:.3f}" for v in (0.4, 0.8, 1.2))
              + " mm (paper 3.7 / 3.8 / 3.9); trolley 10/20/30 t: "
              + " / ".join(f"{tr[m]:.3f}" for m in (10e3, 20e3, 30e3)) + " mm (paper 2.7 / 3.6 / 4.4); xi 0.001/0.007: "
              + f"{dm[0.001]:.3f} / {dm[0.007]:.3f} mm (paper 3.8 / 3.55)")
    print(f"  the same I for §4.4 (m_c = m_p = 2000 kg, k_d = 1e7, with its cabin): {rec['sec4.4_zero_mm']:.3f} mm from "
          f"the zero start, {rec['sec4.4_static_mm']:.3f} mm static (paper 10.1 / 10.7 mm)")


def _print_swing(p: CraneParams) -> None:
    """Swing angles (the units slip) and the swing period."""
    print("\n== Swing angles (static start, dt = 1 ms) ==")
    for v in (0.4, 0.8, 1.2):
        a = swing_amplitudes(v, p)
        pa, pd = PAPER["swing_rad"][v]
        print(f"  v = {v}: accel ours {a['accel']:.5f} rad ({math.degrees(a['accel']):.3f} deg), paper '{pa} rad' -> "
              f"{pa / 10:.3f} rad = {math.degrees(pa / 10):.3f} deg; decel ours {a['decel']:.5f} rad "
              f"({math.degrees(a['decel']):.3f} deg), paper '{pd} rad' -> {pd / 10:.3f} rad = "
              f"{math.degrees(pd / 10):.3f} deg")
        print(f"          paper/ours: accel {pa / a['accel']:.2f}, decel {pd / a['decel']:.2f}; 2 atan(a/g) = "
              f"{2 * a['quasi_static']:.5f} rad; cruise residual ours {a['cruise']:.5f} rad (theory "
              f"{a['residual_after_ramp']:.5f}); after the stop {a['after']:.5f} rad")
    a12 = swing_amplitudes(1.2, p)
    print(f"  paper's degrees at 1.2 m/s: 2.75 / 3.15 deg; ours {math.degrees(a12['accel']):.3f} / "
          f"{math.degrees(a12['decel']):.3f} deg; 2.75 deg = {math.radians(2.75):.4f} rad, 3.15 deg = "
          f"{math.radians(3.15):.4f} rad")

    print("\n== Swing period ==")
    per = swing_periods(p)
    print(f"  formula {per['formula']:.4f} s; cruise phase of the 1.2 m/s move {per['cruise_phase']:.4f} s; free swing "
          f"0.05 rad {per['free_0.05rad']:.4f} s (large-amplitude theory {per['free_0.05rad_theory']:.4f} s)")


def _print_start_conditions(p: CraneParams) -> None:
    """The static start against the paper's all-zero start."""
    print("\n== Static start against the paper's all-zero start (nominal 1.2 m/s move) ==")
    for st in ("static", "zero"):
        r = run(p, 1.2, st)
        ca = np.abs(r.cabin_acceleration)
        print(f"  {st:6s}: peak midspan {1e3 * r.midspan_deflection.max():.3f} mm at t = "
              f"{r.t[np.argmax(r.midspan_deflection)]:.2f} s; peak |cabin accel| {ca.max():.4f} m/s^2 "
              f"(after 1 s: {ca[r.t >= 1].max():.4f}, after 5 s: {ca[r.t >= 5].max():.4f}); peak spring stretch "
              f"{1e3 * r.cabin_relative_displacement.max():.4f} mm")


def _print_damping(p: CraneParams) -> None:
    """The damping ratio a bare beam mode decays with, ours against the paper's."""
    print("\n== Damping: bare beam modes released from rest (Newmark kernel, dt = 0.2 ms) ==")
    for mode in (1, 2, 3):
        for xi in (0.001, 0.02):
            b = bare_mode_decay(mode, xi)
            print(f"  mode {mode}, xi = {xi}: measured zeta {b['zeta']:.6f} (ratio to xi {b['zeta'] / xi:.4f}) over "
                  f"{b['peaks']} peaks; model C_i/(2 sqrt(K_i M_i)) = {b['model_ratio']:.6f}")
    pdmp = paper_damping_ratio(p)
    print(f"  paper: eq. (13) gives zeta = {pdmp['eq13_ratio']:.4f}, Appendix 4 xi omega gives "
          f"{pdmp['appendix_ratio']:.4f}, for a stated xi = {pdmp['stated']}; eq. (11) read as a modal "
          f"coefficient: {pdmp['eq11_ratio_if_read_as_modal']:.2e}")


def _print_integrators(p: CraneParams) -> None:
    """Newmark's stability and the paper's staggered scheme (§3)."""
    print("\n== Integrators ==")
    for g_, b_ in ((0.5, 0.25), (0.6, 0.275), (0.9, 0.35)):
        ok_paper = b_ >= 0.25 * (0.5 + g_) - 1e-12
        ok_true = b_ >= 0.25 * (0.5 + g_) ** 2 - 1e-12
        rho = [newmark_sdof_spectral_radius(w, g_, b_) for w in (1.0, 10.0, 100.0)]
        print(f"  gamma {g_}, beta {b_}: paper's eq.(18) says stable: {ok_paper}; beta >= (gamma+1/2)^2/4: {ok_true}; "
              f"2 beta >= gamma: {2 * b_ >= g_}; spectral radius at omega dt = 1, 10, 100: "
              + ", ".join(f"{x:.4f}" for x in rho))
    print(f"  linear acceleration (beta = 1/6) is stable only for omega dt <= 2 sqrt(3) = {2 * math.sqrt(3):.3f}: "
          f"dt <= {1e3 * 2 * math.sqrt(3) / p.modal_frequencies[-1]:.2f} ms for mode 5, "
          f"{1e3 * 2 * math.sqrt(3) / math.sqrt(1e10 / p.cabin_mass):.2f} ms for the k_d = 1e10 cabin")
    print("  paper's staggered one-pass scheme (§3) on its linearised beam+cabin system (eqs. 13, 15, A.1; trolley and")
    print("  payload parked at midspan, N = 5).  rho: spectral radius of a step (> 1 unstable); growth: largest")
    print("  growth rate; zeta_1: damping ratio of the fundamental (exact value in brackets)")
    for kd in (1e7, 1e8, 1e9, 1e10):
        for dt in (1e-2, 1e-3, 1e-4):
            a = staggered_analysis(kd, dt)
            b = staggered_analysis(kd, dt, staggered=False)
            print(f"    k_d {kd:.0e}, dt {dt:g}: staggered rho {a['rho']:.5f}, growth {a['max_growth_per_s']:+.3f} 1/s"
                  f" (at {a['growth_frequency']:.0f} rad/s), zeta_1 {a['zeta_1_scheme']:.5f} "
                  f"[{a['zeta_1_exact']:.5f}], omega_1 {a['omega_1_scheme']:.3f} [{a['omega_1']:.3f}] | monolithic "
                  f"rho {b['rho']:.5f}, zeta_1 {b['zeta_1_scheme']:.5f}")


def _print_equation_effects() -> None:
    """Each of the paper's equation errors (scipy integrations)."""
    print("\n== Each of the paper's equation errors on the nominal move (N = 3, scipy DOP853, rtol 1e-7) ==")
    print("  columns: peak midspan [mm]; after t = 1 s: peak |cabin accel| [m/s^2], peak |stretch - static| [mm]")
    for st in ("static", "zero"):
        print(f"  start: {st}, k_d = 1e8")
        for name, (w, ca, st_) in paper_equation_effects(3, 1e8, st, include_ours_scipy=(st == "static")).items():
            print(f"    {name:38s} {w:9.4f}   {ca:9.5f}   {st_:9.6f}")
        print(f"  start: {st}, k_d = 1e7 (the paper's beam does not depend on k_d: see the k_d = 1e8 rows)")
        for name, (w, ca, st_) in paper_equation_effects(3, 1e7, st, False, paper=False).items():
            print(f"    {name:38s} {w:9.4f}   {ca:9.5f}   {st_:9.6f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the scipy integrations of the paper's equations")
    args = ap.parse_args(argv)
    p = TABLE1
    _print_table1(p)
    s = _print_statics(p)
    _print_deflections(p)
    _print_hypotheses(s)
    _print_reconstruction()
    _print_swing(p)
    _print_start_conditions(p)
    _print_damping(p)
    _print_integrators(p)
    if not args.quick:
        _print_equation_effects()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
