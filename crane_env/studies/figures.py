"""Reproduce every study of the paper's §4 as a figure, with its key numbers, and regenerate the comparison table.

Run from the repository root::

    python -m crane_env.studies                 # all studies -> docs/figures/*.png, docs/figures/studies.json,
                                                #   and the generated tables of docs/paper-comparison.md
    python -m crane_env.studies --only fig05_06,fig14 --jobs 2
    python -m crane_env.studies --quick --out /tmp/studies   # coarser steps, fewer runs: seconds

Each study is a set of independent simulation *cases* (one :func:`crane_env.physics.simulate` run, or one run of the
paper's formulation in :mod:`crane_env.physics.paper_equations`); all cases of the selected studies run in parallel in a
process pool (``--jobs``, default ``os.cpu_count()``), then each study draws its figure(s) and returns its key
numbers.  The numbers go to ``studies.json``; the comparison table of ``docs/paper-comparison.md`` is rendered from
them (between ``<!-- BEGIN GENERATED: name -->`` / ``<!-- END GENERATED: name -->`` markers).

Units in the figures: deflections and displacements in mm (down positive, from the unloaded beam), swing angles
in degrees (right axis: rad), time in s.  Where the paper does not give a value, the value chosen here is stated
in the figure title, in ``studies.json`` and in the comparison document.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..physics.params import CraneParams
from ..physics.profiles import ConstantSpeedProfile, TrapezoidalProfile
from ..physics.simulate import simulate, trolley_grid

__all__ = ["STUDIES", "Case", "Study", "main", "moving_force_midspan", "pendulum_reference", "run_case",
           "run_studies", "swing_period"]

DEFAULT_OUT = Path("docs/figures")
DEFAULT_DOC = Path("docs/paper-comparison.md")

# ---------------------------------------------------------------------------------------------------------------
# The paper's scenarios
TABLE1 = CraneParams()                 # Table 1, load_share 0.5 (§4.2), N = 5 modes
SPEEDS = (0.4, 0.8, 1.2)               # §4.2.1, Figure 4: V_m^1..V_m^3 [m/s]
START, END, ACCEL_TIME = 2.25, 26.25, 5.0  # Table 1 x_s, l_b - x_e; §4.2.1: 5 s acceleration and deceleration
SETTLE = 5.0                           # simulated time after the trolley stops [s]
RECON_INERTIA = 0.128                  # the I that the paper's §4.2 deflections imply (Table 1's value of A)


def paper_profile(v_max: float) -> TrapezoidalProfile:
    """The paper's speed pattern: 2.25 m -> 26.25 m, 5 s ramps, cruise at ``v_max``."""
    return TrapezoidalProfile(START, END, v_max, ACCEL_TIME)


def phase_times(profile: TrapezoidalProfile) -> tuple[float, float, float]:
    """(end of acceleration, start of deceleration, stop) [s] of a trapezoidal profile."""
    t1 = profile.t_start + profile.peak_speed / profile.acceleration_rate
    t3 = profile.duration
    t2 = t3 - profile.peak_speed / profile.deceleration_rate
    return t1, t2, t3


# ---------------------------------------------------------------------------------------------------------------
# Cases and the worker
@dataclass(frozen=True)
class Case:
    """One simulation: ``model`` "ours" (crane_env.physics.simulate) or "paper" (crane_env.physics.paper_equations.paper_simulate)."""

    key: str
    params: CraneParams
    profile: object
    t_end: float
    dt: float
    model: str = "ours"
    initial_state: str = "static"
    initial_swing_angle: float = 0.0
    damping_factor: float = 2.0
    outputs: tuple = ("midspan_deflection", "swing_angle")


def run_case(case: Case) -> tuple[str, dict]:
    """Run one case; returns (key, {"t": ..., output: array, ..., "wall": seconds})."""
    t0 = time.perf_counter()
    if case.model == "ours":
        r = simulate(case.params, case.profile, case.t_end, case.dt, initial_state=case.initial_state,
                     initial_swing_angle=case.initial_swing_angle)
    elif case.model == "paper":
        from ..physics.paper_equations import paper_simulate

        r = paper_simulate(case.params, case.profile, case.t_end, case.dt, initial_state=case.initial_state,
                           initial_swing_angle=case.initial_swing_angle, damping_factor=case.damping_factor)
    else:
        raise ValueError(f"Case.model = {case.model!r} must be 'ours' or 'paper'")
    out = {"t": r.t, "trolley_position": r.trolley_position, "trolley_velocity": r.trolley_velocity}
    for name in case.outputs:
        out[name] = np.asarray(getattr(r, name))
    out["wall"] = time.perf_counter() - t0
    return case.key, out


def _warm_up() -> None:
    """Load (or compile) the numba kernels once, before the pool forks, so workers inherit them."""
    p = CraneParams(n_modes=2)
    simulate(p, paper_profile(1.2), 0.01, 1e-3)
    from ..physics.paper_equations import paper_simulate

    paper_simulate(p, paper_profile(1.2), 0.01, 1e-3)


# ---------------------------------------------------------------------------------------------------------------
# Closed forms and signal helpers
def moving_force_midspan(params: CraneParams, force: float, speed: float, t: np.ndarray,
                         x: float | None = None) -> np.ndarray:
    """Deflection w(x, t) [m] of an undamped simply supported beam (the params' N modes) under a constant force
    entering at x = 0 at t = 0 with constant ``speed``, from rest (Fryba's modal solution):
    q_i = (2F / m_b l_b) / (w_i^2 - W_i^2) (sin W_i t - W_i / w_i sin w_i t), W_i = i pi v / l_b."""
    lb = params.beam_length
    x = 0.5 * lb if x is None else float(x)
    i = params.mode_numbers
    w = params.modal_frequencies
    big_w = i * math.pi * speed / lb
    t = np.asarray(t, dtype=float)[:, None]
    q = (force / params.modal_mass) / (w**2 - big_w**2) * (np.sin(big_w * t) - (big_w / w) * np.sin(w * t))
    return q @ np.sin(i * math.pi * x / lb)


def pendulum_reference(profile, t_end: float, dt: float, rope_length: float, gravity: float = 9.81,
                       theta0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Swing angle of a linear pendulum on a rigid support, l th'' + g th = -a_c(t), exact for the trolley's
    piecewise-constant acceleration on the time grid of :func:`crane_env.physics.simulate.trolley_grid`."""
    t, _, _, a_seg = trolley_grid(profile, t_end, dt)
    w = math.sqrt(gravity / rope_length)
    c, s = math.cos(w * dt), math.sin(w * dt)
    th = np.empty_like(t)
    th[0] = theta0
    x, xd = theta0, 0.0
    for k, a in enumerate(a_seg):
        eq = -a / gravity
        d = x - eq
        x, xd = eq + d * c + xd / w * s, -d * w * s + xd * c
        th[k + 1] = x
    return t, th


def swing_period(t: np.ndarray, theta: np.ndarray, t0: float, t1: float) -> float:
    """Mean period [s] of theta between t0 and t1 from its upward zero crossings (linear interpolation); nan if
    fewer than two crossings."""
    m = (t >= t0) & (t <= t1)
    tt, th = t[m], theta[m] - 0.5 * (theta[m].max() + theta[m].min())
    idx = np.nonzero((th[:-1] < 0.0) & (th[1:] >= 0.0))[0]
    if idx.size < 2:
        return float("nan")
    tc = tt[idx] - th[idx] * (tt[idx + 1] - tt[idx]) / (th[idx + 1] - th[idx])
    return float((tc[-1] - tc[0]) / (idx.size - 1))


def _absmax(t, y, t0=-math.inf, t1=math.inf) -> float:
    m = (t >= t0) & (t <= t1)
    return float(np.abs(y[m]).max()) if m.any() else float("nan")


_BINS = [2500]   # plot resolution; --quick lowers it (set per process by _assemble_one)


def _envelope(t: np.ndarray, y: np.ndarray, n_bins: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Decimate for plotting, keeping each bin's min and max (peaks stay visible)."""
    n_bins = n_bins or _BINS[0]
    n = t.shape[0]
    if n <= 2 * n_bins:
        return t, y
    w = n // n_bins
    k = w * n_bins
    yb = y[:k].reshape(n_bins, w)
    base = np.arange(n_bins) * w
    i_min = base + yb.argmin(axis=1)
    i_max = base + yb.argmax(axis=1)
    idx = np.sort(np.concatenate([i_min, i_max, np.arange(k, n)]))
    return t[idx], y[idx]


def _r(x, nd=4):
    """Round for the JSON (significant digits)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return None
    if isinstance(x, (list, tuple)):
        return [_r(v, nd) for v in x]
    x = float(x)
    return 0.0 if x == 0 else float(f"{x:.{nd}g}")


# ---------------------------------------------------------------------------------------------------------------
# Studies
@dataclass
class Study:
    """A study: ``cases(quick)`` lists its simulations; ``assemble(res, ctx)`` draws its figures and returns its
    key numbers (``res`` maps case key -> output dict)."""

    name: str
    figures: tuple
    title: str
    cases: Callable[[bool], list]
    assemble: Callable[[dict, "Ctx"], dict]


@dataclass
class Ctx:
    out: Path
    quick: bool
    dpi: int
    written: list = field(default_factory=list)

    def save(self, fig, name: str, layout: bool = True) -> None:
        """Write the PNG (tight layout except in --quick, where it is half the drawing time)."""
        if layout and not self.quick:
            fig.tight_layout()
        path = self.out / name
        fig.savefig(path, dpi=self.dpi)
        import matplotlib.pyplot as plt

        plt.close(fig)
        self.written.append(str(path))


def _plt():
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise SystemExit("crane_env.studies needs matplotlib: pip install -e '.[render]' (or '.[train]')") from exc

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "legend.fontsize": 8,
                         "axes.titlesize": 9, "figure.titlesize": 10})
    return plt


def _deg_axis(ax):
    ax.secondary_yaxis("right", functions=(np.radians, np.degrees)).set_ylabel("rad")


def _dt(quick: bool, full: float, coarse: float) -> float:
    return coarse if quick else full


def _k(*parts) -> str:
    return "/".join(str(p) for p in parts)


def _horizon(profile) -> float:
    return profile.duration + SETTLE


# ---- Figure 2: moving mass on a pinned beam (§4.1.1) ------------------------------------------------------------
FIG2 = dict(beam_length=10.0, beam_area=9.0024e-4, beam_inertia=1.04e-6, beam_density=7820.0,
            youngs_modulus=2.068e11, payload_mass=0.0, cabin_mass=0.0, damping_ratio=0.0, load_share=1.0,
            n_modes=9)
FIG2_MASS, FIG2_SPEED = 70.0, 3.34


def _fig2_params(mass: float) -> CraneParams:
    return CraneParams(trolley_mass=mass, **FIG2)


def _fig2_cases(quick):
    dt = _dt(quick, 1e-4, 5e-4)
    t_cross = FIG2["beam_length"] / FIG2_SPEED
    t_end = math.floor(t_cross / dt) * dt
    prof = ConstantSpeedProfile(0.0, FIG2_SPEED)
    return [Case(_k("fig02", f"m={m:g}"), _fig2_params(m), prof, t_end, dt, outputs=("midspan_deflection",))
            for m in (FIG2_MASS, FIG2_MASS / 1000.0)]


def _fig2_assemble(res, ctx):
    plt = _plt()
    out = {}
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for m in (FIG2_MASS, FIG2_MASS / 1000.0):
        r = res[_k("fig02", f"m={m:g}")]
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
        out[f"mass_{m:g}kg"] = {k: _r(v) for k, v in d.items()}
        if m == FIG2_MASS:
            ax.plot(t, w * 1e3, label=f"moving mass {m:g} kg (this model)")
            ax.plot(t, wf * 1e3, "--", label=f"moving force {m * p.gravity:.1f} N (closed form)")
            ax.plot(t[:: max(1, len(xs) // 400)], w_qs * 1e3, ":", color="gray", label="static deflection")
        else:
            ax2.plot(t, (w - wf) / wf.max() * 100, label=f"moving mass {m:g} kg - moving force")
    r = res[_k("fig02", f"m={FIG2_MASS:g}")]
    wf = moving_force_midspan(_fig2_params(FIG2_MASS), FIG2_MASS * 9.81, FIG2_SPEED, r["t"])
    ax2.plot(r["t"], (r["midspan_deflection"] - wf) / wf.max() * 100, label=f"moving mass {FIG2_MASS:g} kg - moving force")
    p = _fig2_params(FIG2_MASS)
    out["beam_mass_kg"] = _r(p.beam_mass)
    out["mass_ratio_moving_over_beam"] = _r(FIG2_MASS / p.beam_mass)
    out["first_frequency_hz"] = _r(p.modal_frequencies[0] / (2 * math.pi))
    out["speed_parameter_alpha"] = _r(FIG2_SPEED * math.pi / (p.beam_length * p.modal_frequencies[0]))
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
    return [Case("fig03", CraneParams(**FIG3), _fig3_profile(), FIG3_T3 + SETTLE, _dt(quick, 1e-3, 4e-3),
                 initial_swing_angle=FIG3_TH0, outputs=("midspan_deflection", "swing_angle"))]


def _fig3_assemble(res, ctx):
    plt = _plt()
    r = res["fig03"]
    p = CraneParams(**FIG3)
    t, th = r["t"], r["swing_angle"]
    _, th_ref = pendulum_reference(_fig3_profile(), FIG3_T3 + SETTLE, t[1] - t[0], p.rope_length, p.gravity,
                                   FIG3_TH0)
    fig, (ax, ax1, ax2) = plt.subplots(1, 3, figsize=(14, 3.8))
    ax.plot(*_envelope(t, np.degrees(th)), lw=0.8, label="this model (flexible beam, nonlinear)")
    ax.plot(*_envelope(t, np.degrees(th_ref)), "--", lw=0.8, label="linear pendulum, rigid support (closed form)")
    ax.set(xlabel="t [s]", ylabel="swing angle [deg]", title=f"rope length l_p = {FIG3_ROPE:g} m (not given in the paper)")
    _deg_axis(ax)
    ax.legend(loc="lower right", fontsize=7)
    ax1.plot(*_envelope(t, (th - th_ref) * 1e6))
    ax1.set(xlabel="t [s]", ylabel="difference [urad]", title="this model minus the rigid linear pendulum")
    ax2.plot(*_envelope(t, r["midspan_deflection"] * 1e3))
    ax2.set(xlabel="t [s]", ylabel="midspan deflection [mm, down]",
            title="beam: l_b = 6 m, A = 2.04e-2 m^2, I = 2.13e-7 m^4")
    fig.suptitle("Figure 3 (§4.1.2): swing angle, m_c = m_p = 97.9 kg, V = 0.1333 m/s, t1/t2/t3 = 15/45/60 s, "
                 "theta0 = -0.01 rad")
    ctx.save(fig, "fig03_swing_validation.png")
    a = FIG3_V / FIG3_T1
    ei = p.bending_stiffness
    return {k: _r(v) for k, v in {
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


# ---- Figure 4: the three speed patterns ---------------------------------------------------------------------------
def _fig4_assemble(res, ctx):
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    out = {}
    for v in SPEEDS:
        pr = paper_profile(v)
        t = np.linspace(0, pr.duration + SETTLE, 2000)
        ax.plot(t, pr.velocity(t), label=f"V_m = {v} m/s")
        ax2.plot(t, pr.position(t), label=f"V_m = {v} m/s")
        t1, t2, t3 = phase_times(pr)
        out[f"v={v}"] = {"acceleration_m_s2": _r(pr.acceleration_rate), "t_accel_end_s": _r(t1),
                         "t_decel_start_s": _r(t2), "t_stop_s": _r(t3)}
    ax.set(xlabel="t [s]", ylabel="trolley speed [m/s]", title="5 s ramps, 2.25 m -> 26.25 m")
    ax2.set(xlabel="t [s]", ylabel="trolley position x_c [m]")
    ax.legend()
    ax2.legend()
    fig.suptitle("Figure 4: the three speed patterns of the trolley")
    ctx.save(fig, "fig04_speed_patterns.png")
    return out


# ---- Figures 5-6: speed -------------------------------------------------------------------------------------------
def _recon(p: CraneParams) -> CraneParams:
    """The reconstruction of the paper's §4.2 numbers: I = 0.128 m^4 and no cabin weight on the beam."""
    return p.replace(beam_inertia=RECON_INERTIA, cabin_mass=0.0)


def _recon_load(p: CraneParams) -> CraneParams:
    """The alternative that fits the statics equally: Table 1's I, the loads divided by I_recon / I, no cabin."""
    f = RECON_INERTIA / p.beam_inertia
    return p.replace(trolley_mass=p.trolley_mass / f, payload_mass=p.payload_mass / f, cabin_mass=0.0)


def _variants(prefix, p, prof, dt, outputs=("midspan_deflection", "swing_angle"), which=("ours", "zero", "paper")):
    """Cases of one scenario: ours (static start), ours (zero start), the paper's formulation, reconstruction."""
    t_end = _horizon(prof)
    cases = []
    if "ours" in which:
        cases.append(Case(_k(prefix, "ours"), p, prof, t_end, dt, outputs=outputs))
    if "zero" in which:
        cases.append(Case(_k(prefix, "zero"), p, prof, t_end, dt, initial_state="zero", outputs=outputs))
    if "paper" in which:
        cases.append(Case(_k(prefix, "paper"), p, prof, t_end, dt, model="paper", initial_state="zero",
                          outputs=outputs))
    if "recon" in which:
        cases.append(Case(_k(prefix, "recon"), _recon(p), prof, t_end, dt, model="paper", initial_state="zero",
                          outputs=outputs))
    if "recon_load" in which:
        cases.append(Case(_k(prefix, "recon_load"), _recon_load(p), prof, t_end, dt, model="paper",
                          initial_state="zero", outputs=outputs))
    full = p.replace(load_share=1.0)   # the Appendix's P_M = 2 (m_c + m_p) / m_b l_b: whole masses on the girder
    if "full" in which:
        cases.append(Case(_k(prefix, "full"), full, prof, t_end, dt, outputs=outputs))
    if "full_zero" in which:
        cases.append(Case(_k(prefix, "full_zero"), full, prof, t_end, dt, initial_state="zero", outputs=outputs))
    if "full_paper" in which:
        cases.append(Case(_k(prefix, "full_paper"), full, prof, t_end, dt, model="paper", initial_state="zero",
                          outputs=outputs))
    return cases


def _fig56_cases(quick):
    dt = _dt(quick, 1e-3, 4e-3)
    cases = []
    for v in SPEEDS:
        cases += _variants(_k("fig05_06", f"v={v}"), TABLE1, paper_profile(v), dt,
                           which=("ours", "zero", "paper", "recon", "recon_load", "full"))
    return cases


def _swing_numbers(r, prof, rope, g=9.81):
    t, th = r["t"], r["swing_angle"]
    t1, t2, t3 = phase_times(prof)
    _, ref = pendulum_reference(prof, t[-1], t[1] - t[0], rope, g)
    return {
        "accel_phase_max_rad": _absmax(t, th, 0.0, t1), "decel_phase_max_rad": _absmax(t, th, t2, t3),
        "cruise_max_rad": _absmax(t, th, t1, t2), "residual_after_stop_rad": _absmax(t, th, t3),
        "rigid_linear_accel_max_rad": _absmax(t, ref, 0.0, t1), "rigid_linear_decel_max_rad": _absmax(t, ref, t2, t3),
        "cruise_period_s": swing_period(t, th, t1, t2),
    }


def _fig56_assemble(res, ctx):
    plt = _plt()
    out = {}
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    fig6, ax6 = plt.subplots(figsize=(7, 3.8))
    for v in SPEEDS:
        pr = paper_profile(v)
        key = _k("fig05_06", f"v={v}")
        d = {}
        for var in ("ours", "zero", "paper", "recon", "recon_load", "full"):
            d[f"max_midspan_{var}_mm"] = res[_k(key, var)]["midspan_deflection"].max() * 1e3
        r = res[_k(key, "ours")]
        sw = _swing_numbers(r, pr, TABLE1.rope_length)
        d.update(sw)
        d["accel_phase_max_deg"] = math.degrees(sw["accel_phase_max_rad"])
        d["decel_phase_max_deg"] = math.degrees(sw["decel_phase_max_rad"])
        d["paper_formulation_accel_phase_max_rad"] = _absmax(res[_k(key, "paper")]["t"],
                                                             res[_k(key, "paper")]["swing_angle"], 0, phase_times(pr)[0])
        out[f"v={v}"] = {k: _r(x) for k, x in d.items()}
        for ax, var in zip(axes, ("ours", "paper")):
            rr = res[_k(key, var)]
            ax.plot(*_envelope(rr["t"], rr["midspan_deflection"] * 1e3), lw=0.8, label=f"V_m = {v} m/s")
        ax6.plot(*_envelope(r["t"], np.degrees(r["swing_angle"])), lw=0.9, label=f"V_m = {v} m/s")
    out["swing_period_formula_s"] = _r(TABLE1.swing_period, 6)
    axes[0].set(xlabel="t [s]", ylabel="midspan deflection [mm, down]",
                title="(a) this model, Table 1, static start, xi = 0.001")
    axes[1].set(xlabel="t [s]", title="(b) paper's formulation: all-zero start, damping 2 xi, fixed-base cabin")
    for ax in axes:
        ax.legend(loc="lower center")
    fig.suptitle("Figure 5: midspan deflection for the three speed patterns (Table 1: I = 0.0093 m^4, half loads)")
    ctx.save(fig, "fig05_speed_deflection.png")
    ax6.set(xlabel="t [s]", ylabel="swing angle [deg]", title="Figure 6: payload swing angle, l_p = 5.7 m "
            f"(period 2 pi sqrt(l_p/g) = {TABLE1.swing_period:.4f} s)")
    _deg_axis(ax6)
    ax6.legend(loc="upper right")
    ctx.save(fig6, "fig06_speed_swing.png")
    return out


# ---- Figure 7: trolley mass ---------------------------------------------------------------------------------------
TROLLEY_MASSES = (10e3, 20e3, 30e3)


def _fig7_cases(quick):
    dt = _dt(quick, 1e-3, 4e-3)
    cases = []
    for mc in TROLLEY_MASSES:
        p = TABLE1.replace(trolley_mass=mc)
        cases += _variants(_k("fig07", f"mc={mc:g}"), p, paper_profile(1.2), dt, outputs=("midspan_deflection",),
                           which=("ours", "paper", "recon"))
        cases += [Case(_k("fig07", f"mc={mc:g}", "recon0.4"), _recon(p), paper_profile(0.4),
                       _horizon(paper_profile(0.4)), dt, model="paper", initial_state="zero",
                       outputs=("midspan_deflection",))]
    return cases


def _linear_fit(xs, ys):
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    slope, icpt = np.polyfit(xs, ys, 1)
    dev = np.abs(ys - (slope * xs + icpt)).max() / np.abs(ys).max()
    return float(slope), float(icpt), float(dev)


def _mass_study(res, ctx, prefix, field_name, masses, fname, title, unit_scale=1e-3, unit="t", extra=None):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    out = {}
    peaks, statics = [], []
    for m in masses:
        r = res[_k(prefix, f"{field_name}={m:g}", "ours")]
        ax.plot(*_envelope(r["t"], r["midspan_deflection"] * 1e3), lw=0.8, label=f"{m * unit_scale:g} {unit}")
        p = TABLE1.replace(**{FIELDS[field_name]: m})
        peaks.append(r["midspan_deflection"].max())
        statics.append(p.static_midspan_deflection())
        d = {"max_midspan_ours_mm": peaks[-1] * 1e3, "static_midspan_at_midspan_mm": statics[-1] * 1e3}
        for var in ("paper", "recon", "recon0.4"):
            kk = _k(prefix, f"{field_name}={m:g}", var)
            if kk in res:
                d[f"max_midspan_{var}_mm"] = res[kk]["midspan_deflection"].max() * 1e3
        out[f"{field_name}={m:g}"] = {k: _r(v) for k, v in d.items()}
    s, i, dev = _linear_fit(masses, peaks)
    s2, i2, dev2 = _linear_fit(masses, statics)
    out["linear_fit_peak"] = {"slope_mm_per_t": _r(s * 1e6), "intercept_mm": _r(i * 1e3), "max_rel_deviation": _r(dev)}
    out["linear_fit_static"] = {"slope_mm_per_t": _r(s2 * 1e6), "intercept_mm": _r(i2 * 1e3),
                                "max_rel_deviation": _r(dev2)}
    ax.set(xlabel="t [s]", ylabel="midspan deflection [mm, down]", title=title)
    ax.legend(loc="lower center", title=extra)
    ctx.save(fig, fname)
    return out


FIELDS = {"mc": "trolley_mass", "mp": "payload_mass", "md": "cabin_mass", "xd": "cabin_position",
          "kd": "cabin_stiffness", "xi": "damping_ratio"}


def _fig7_assemble(res, ctx):
    return _mass_study(res, ctx, "fig07", "mc", TROLLEY_MASSES, "fig07_trolley_mass.png",
                       "Figure 7: trolley mass m_c (Table 1 otherwise, V_m = 1.2 m/s, static start)",
                       extra="m_c")


# ---- Figure 8: payload mass ---------------------------------------------------------------------------------------
PAYLOAD_MASSES = (0.0, 10e3, 20e3, 40e3)   # not given in the paper


def _fig8_cases(quick):
    dt = _dt(quick, 1e-3, 4e-3)
    return [Case(_k("fig08", f"mp={m:g}", "ours"), TABLE1.replace(payload_mass=m), paper_profile(1.2),
                 _horizon(paper_profile(1.2)), dt, outputs=("midspan_deflection", "swing_angle"))
            for m in PAYLOAD_MASSES]


def _fig8_assemble(res, ctx):
    out = _mass_study(res, ctx, "fig08", "mp", PAYLOAD_MASSES, "fig08_payload_mass.png",
                      "Figure 8: payload mass m_p (chosen: 0, 10, 20, 40 t; V_m = 1.2 m/s, static start)",
                      extra="m_p")
    for m in PAYLOAD_MASSES:
        r = res[_k("fig08", f"mp={m:g}", "ours")]
        out[f"mp={m:g}"]["max_swing_rad"] = _r(np.abs(r["swing_angle"]).max())
    return out


# ---- Figures 9-10: rope length ------------------------------------------------------------------------------------
ROPE_PERIODS = (4.79, 5.35, 6.18, 7.57)     # §4.2.2 [s]; l_p = g (T / 2 pi)^2
ROPE_SPEED = 0.4                             # the text's phases (0-5, 5-60, 60-65 s) are those of V_m = 0.4 m/s


def rope_from_period(period: float, g: float = 9.81) -> float:
    return g * (period / (2 * math.pi)) ** 2


def _fig910_cases(quick):
    dt = _dt(quick, 1e-3, 4e-3)
    pr = paper_profile(ROPE_SPEED)
    return [Case(_k("fig09_10", f"T={T}", "ours"), TABLE1.replace(rope_length=round(rope_from_period(T), 3)), pr,
                 _horizon(pr), dt) for T in ROPE_PERIODS]


def _fig910_assemble(res, ctx):
    plt = _plt()
    fig9, ax9 = plt.subplots(figsize=(7, 3.8))
    fig10, ax10 = plt.subplots(figsize=(7, 3.8))
    pr = paper_profile(ROPE_SPEED)
    out = {}
    for T in ROPE_PERIODS:
        lp = round(rope_from_period(T), 3)
        r = res[_k("fig09_10", f"T={T}", "ours")]
        lab = f"l_p = {lp:.2f} m (T = {T} s)"
        ax9.plot(*_envelope(r["t"], r["midspan_deflection"] * 1e3), lw=0.8, label=lab)
        ax10.plot(*_envelope(r["t"], np.degrees(r["swing_angle"])), lw=0.9, label=lab)
        d = {"rope_length_m": lp, "max_midspan_mm": r["midspan_deflection"].max() * 1e3}
        d.update(_swing_numbers(r, pr, lp))
        d["period_formula_s"] = 2 * math.pi * math.sqrt(lp / 9.81)
        out[f"T={T}"] = {k: _r(v, 5) for k, v in d.items()}
    ax9.set(xlabel="t [s]", ylabel="midspan deflection [mm, down]",
            title="Figure 9: rope length (from the paper's periods), V_m = 0.4 m/s, static start")
    ax9.legend(loc="lower center")
    ax10.set(xlabel="t [s]", ylabel="swing angle [deg]", title="Figure 10: swing angle for the four rope lengths, "
             "V_m = 0.4 m/s")
    _deg_axis(ax10)
    ax10.legend(loc="lower right", ncol=2)
    for f, n in ((fig9, "fig09_rope_deflection.png"), (fig10, "fig10_rope_swing.png")):
        ctx.save(f, n)
    return out


# ---- Figures 11-12: cabin mass and position -----------------------------------------------------------------------
CABIN_MASSES = (0.0, 1000.0, 2000.0, 4000.0)     # not given in the paper
CABIN_POSITIONS = (3.0, 5.0, 9.0, 14.25)          # not given in the paper


def _fig11_cases(quick):
    dt = _dt(quick, 1e-3, 4e-3)
    pr = paper_profile(1.2)
    return [Case(_k("fig11", f"md={m:g}", "ours"), TABLE1.replace(cabin_mass=m), pr, _horizon(pr), dt,
                 outputs=("midspan_deflection", "cabin_acceleration")) for m in CABIN_MASSES]


def _fig11_assemble(res, ctx):
    out = _mass_study(res, ctx, "fig11", "md", CABIN_MASSES, "fig11_cabin_mass.png",
                      "Figure 11: cabin mass m_d (chosen: 0, 1, 2, 4 t at x_d = 5 m; V_m = 1.2 m/s, static start)",
                      unit_scale=1e-3, extra="m_d")
    return out


def _fig12_cases(quick):
    dt = _dt(quick, 1e-3, 4e-3)
    pr = paper_profile(1.2)
    return [Case(_k("fig12", f"xd={x:g}", "ours"), TABLE1.replace(cabin_position=x), pr, _horizon(pr), dt,
                 outputs=("midspan_deflection", "cabin_displacement", "cabin_acceleration"))
            for x in CABIN_POSITIONS]


def _fig12_assemble(res, ctx):
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    out = {}
    for x in CABIN_POSITIONS:
        r = res[_k("fig12", f"xd={x:g}", "ours")]
        ax.plot(*_envelope(r["t"], r["midspan_deflection"] * 1e3), lw=0.8, label=f"x_d = {x:g} m")
        ax2.plot(*_envelope(r["t"], r["cabin_displacement"] * 1e3), lw=0.8, label=f"x_d = {x:g} m")
        p = TABLE1.replace(cabin_position=x)
        out[f"xd={x:g}"] = {k: _r(v) for k, v in {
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
        cases += _variants(_k("fig13_17", f"kd={kd:g}"), TABLE1.replace(cabin_stiffness=kd), pr, _kd_dt(kd, quick),
                           outputs=CABIN_OUT)
    dts = CONVERGENCE_DTS[:2] if quick else CONVERGENCE_DTS
    for kd in (1e9, 1e10):
        for dt in dts:
            if dt == _kd_dt(kd, quick):
                continue   # the main run of this stiffness is the point at this step
            cases.append(Case(_k("fig13_17", "conv", f"kd={kd:g}", f"dt={dt:g}"), TABLE1.replace(cabin_stiffness=kd),
                              pr, _horizon(pr), dt, outputs=("cabin_acceleration",)))
    return cases


def _fig1317_assemble(res, ctx):
    plt = _plt()
    specs = (("midspan_deflection", 1e3, "midspan deflection [mm, down]", "fig13_stiffness_beam.png",
              "Figure 13: cabin connection stiffness k_d - beam midspan deflection"),
             ("cabin_displacement", 1e3, "cabin displacement [mm, down]", "fig15_cabin_displacement.png",
              "Figure 15: cabin vertical displacement (absolute, from the unloaded beam)"),
             ("cabin_relative_displacement", 1e3, "cabin - beam at x_d [mm]", "fig16_cabin_relative.png",
              "Figure 16: relative displacement between cabin and beam (spring stretch, incl. static m_d g / k_d)"),
             ("cabin_acceleration", 1.0, "cabin acceleration [m/s^2, down]", "fig17_cabin_acceleration.png",
              "Figure 17: cabin vertical acceleration"))
    for name, scale, ylabel, fname, title in specs:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
        for j, kd in enumerate(STIFFNESSES):
            for ax, var in zip(axes, ("ours", "paper")):
                r = res[_k("fig13_17", f"kd={kd:g}", var)]
                y = r[name] * scale
                t = r["t"]
                if name == "cabin_acceleration" and var == "paper":
                    m = t >= 1.0   # the all-zero start lets the cabin fall at t = 0: hide the first second
                    t, y = t[m], y[m]
                # Thick to thin, so that curves that coincide stay visible under each other.
                ax.plot(*_envelope(t, y), lw=2.4 - 0.6 * j, label=f"k_d = {kd:.0e} N/m")
        axes[0].set(xlabel="t [s]", ylabel=ylabel, title="(a) this model (static start)")
        axes[1].set(xlabel="t [s]", title="(b) paper's formulation (zero start, 2 xi, fixed-base cabin)"
                    + (", t >= 1 s" if name == "cabin_acceleration" else ""))
        if name == "cabin_relative_displacement":
            ax3 = fig.add_subplot(1, 3, 3)
            for ax, pos in zip(axes, (0, 1)):
                ax.set_position([0.06 + pos * 0.32, 0.12, 0.26, 0.72])
            ax3.set_position([0.72, 0.12, 0.26, 0.72])
            for kd in STIFFNESSES:
                r = res[_k("fig13_17", f"kd={kd:g}", "ours")]
                dyn = (r[name] - TABLE1.cabin_mass * TABLE1.gravity / kd) * 1e6
                ax3.plot(*_envelope(r["t"], dyn), lw=1.2, label=f"k_d = {kd:.0e} N/m")
            ax3.set(xlabel="t [s]", ylabel="stretch - m_d g / k_d [um]", title="(c) this model: dynamic part")
            ax3.legend(loc="best", ncol=2)
        for ax in axes:
            ax.legend(loc="best")
        fig.suptitle(title + " (Table 1, V_m = 1.2 m/s)")
        if name == "cabin_relative_displacement":
            fig.set_size_inches(14, 3.8)
        ctx.save(fig, fname, layout=name != "cabin_relative_displacement")
    out = {}
    for kd in STIFFNESSES:
        d = {"dt_s": _kd_dt(kd, ctx.quick), "cabin_frequency_hz": math.sqrt(kd / TABLE1.cabin_mass) / (2 * math.pi),
             "static_stretch_mm": TABLE1.cabin_mass * TABLE1.gravity / kd * 1e3}
        for var in ("ours", "zero", "paper"):
            r = res[_k("fig13_17", f"kd={kd:g}", var)]
            t = r["t"]
            d[f"max_midspan_{var}_mm"] = r["midspan_deflection"].max() * 1e3
            d[f"max_cabin_displacement_{var}_mm"] = r["cabin_displacement"].max() * 1e3
            d[f"max_abs_relative_{var}_mm"] = np.abs(r["cabin_relative_displacement"]).max() * 1e3
            rel = r["cabin_relative_displacement"]
            d[f"relative_dynamic_range_{var}_mm"] = (rel.max() - rel.min()) * 1e3
            d[f"max_abs_cabin_acceleration_{var}_m_s2"] = np.abs(r["cabin_acceleration"]).max()
            d[f"max_abs_cabin_acceleration_after_1s_{var}_m_s2"] = _absmax(t, r["cabin_acceleration"], 1.0)
        out[f"kd={kd:g}"] = {k: _r(v) for k, v in d.items()}
    conv = {}
    for kd in (1e9, 1e10):
        for dt in CONVERGENCE_DTS:
            kk = _k("fig13_17", "conv", f"kd={kd:g}", f"dt={dt:g}")
            if dt == _kd_dt(kd, ctx.quick):
                kk = _k("fig13_17", f"kd={kd:g}", "ours")
            if kk in res:
                conv[f"kd={kd:g}/dt={dt:g}"] = _r(np.abs(res[kk]["cabin_acceleration"]).max(), 5)
    out["convergence_peak_cabin_acceleration_m_s2"] = conv
    for var in ("ours", "zero", "paper"):
        peaks = [res[_k("fig13_17", f"kd={kd:g}", var)]["midspan_deflection"].max() for kd in STIFFNESSES]
        out[f"beam_peak_spread_{var}_rel"] = _r((max(peaks) - min(peaks)) / max(peaks), 3)
    return out


# ---- Figure 14: structural damping --------------------------------------------------------------------------------
DAMPINGS = (0.001, 0.007)


def _fig14_cases(quick):
    dt = _dt(quick, 1e-3, 4e-3)
    cases = []
    for xi in DAMPINGS:
        cases += _variants(_k("fig14", f"xi={xi:g}"), TABLE1.replace(damping_ratio=xi), paper_profile(1.2), dt,
                           outputs=("midspan_deflection",), which=("ours", "zero", "paper", "recon", "recon_load"))
    return cases


def _fig14_assemble(res, ctx):
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    titles = ("(a) this model, static start", "(b) this model, all-zero start",
              "(c) paper's formulation (zero start, 2 xi)")
    out = {}
    for xi in DAMPINGS:
        d = {}
        for ax, var, ti in zip(axes, ("ours", "zero", "paper"), titles):
            r = res[_k("fig14", f"xi={xi:g}", var)]
            ax.plot(*_envelope(r["t"], r["midspan_deflection"] * 1e3), lw=0.7, label=f"xi = {xi:g}")
            ax.set(xlabel="t [s]", title=ti)
        for var in ("ours", "zero", "paper", "recon", "recon_load"):
            d[f"max_midspan_{var}_mm"] = res[_k("fig14", f"xi={xi:g}", var)]["midspan_deflection"].max() * 1e3
        out[f"xi={xi:g}"] = {k: _r(v) for k, v in d.items()}
    for var in ("ours", "zero", "paper", "recon", "recon_load"):
        a = out[f"xi={DAMPINGS[0]:g}"][f"max_midspan_{var}_mm"]
        b = out[f"xi={DAMPINGS[1]:g}"][f"max_midspan_{var}_mm"]
        out[f"ratio_{var}"] = _r(b / a)
    axes[0].set_ylabel("midspan deflection [mm, down]")
    for ax in axes:
        ax.legend(loc="lower center")
    fig.suptitle("Figure 14: structural damping ratio xi (Table 1, V_m = 1.2 m/s)")
    ctx.save(fig, "fig14_damping.png")
    return out


# ---- Figures 18-19: linear against nonlinear ------------------------------------------------------------------------
NONLIN = dict(trolley_mass=2000.0, payload_mass=2000.0, cabin_stiffness=1e7)


def _fig1819_cases(quick):
    dt = _dt(quick, 1e-3, 4e-3)
    cases = []
    for nl in (False, True):
        cases += _variants(_k("fig18_19", "nonlinear" if nl else "linear"), TABLE1.replace(nonlinear=nl, **NONLIN),
                           paper_profile(1.2), dt, outputs=("midspan_deflection", "cabin_displacement", "swing_angle"),
                           which=("ours", "zero", "paper", "full", "full_zero", "full_paper"))
    return cases


def _fig1819_assemble(res, ctx):
    plt = _plt()
    out = {}
    for name, fname, fig_title in (("midspan_deflection", "fig18_nonlinear_beam.png", "Figure 18: main beam midspan"),
                                   ("cabin_displacement", "fig19_nonlinear_cabin.png", "Figure 19: cabin")):
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        for ax, var, ti in zip(axes, ("ours", "zero", "paper"), ("(a) this model, static start",
                                                                   "(b) this model, all-zero start",
                                                                   "(c) paper's formulation")):
            for nl in ("linear", "nonlinear"):
                r = res[_k("fig18_19", nl, var)]
                ax.plot(*_envelope(r["t"], r[name] * 1e3), lw=0.8, ls="-" if nl == "nonlinear" else "--", label=nl)
            ax.set(xlabel="t [s]", title=ti)
            ax.legend(loc="best")
        axes[0].set_ylabel(("midspan deflection" if name == "midspan_deflection" else "cabin displacement")
                           + " [mm, down]")
        fig.suptitle(f"{fig_title}: linear against nonlinear model, m_c = m_p = 2 t, k_d = 1e7 N/m, V_m = 1.2 m/s")
        ctx.save(fig, fname)
    for var in ("ours", "zero", "paper", "full", "full_zero", "full_paper"):
        d = {}
        for nl in ("linear", "nonlinear"):
            r = res[_k("fig18_19", nl, var)]
            d[f"max_midspan_{nl}_mm"] = r["midspan_deflection"].max() * 1e3
            d[f"max_cabin_{nl}_mm"] = r["cabin_displacement"].max() * 1e3
            d[f"max_swing_{nl}_rad"] = np.abs(r["swing_angle"]).max()
        rl, rn = res[_k("fig18_19", "linear", var)], res[_k("fig18_19", "nonlinear", var)]
        d["beam_increase_pct"] = (d["max_midspan_nonlinear_mm"] / d["max_midspan_linear_mm"] - 1) * 100
        d["cabin_increase_pct"] = (d["max_cabin_nonlinear_mm"] / d["max_cabin_linear_mm"] - 1) * 100
        d["max_beam_history_difference_mm"] = np.abs(rn["midspan_deflection"] - rl["midspan_deflection"]).max() * 1e3
        out[var] = {k: _r(v) for k, v in d.items()}
    return out


# ---- statics: what Table 1 implies (no simulation) ------------------------------------------------------------------
def statics() -> dict:
    """Static midspan deflections [mm] that Table 1 implies, and the variants that explain the paper's values."""
    p = TABLE1
    g = p.gravity
    l3 = p.beam_length**3

    def pl3(mass, ei):
        return mass * g * l3 / (48.0 * ei) * 1e3

    ei = p.bending_stiffness
    ei_r = p.youngs_modulus * RECON_INERTIA
    half = p.load_share * (p.trolley_mass + p.payload_mass)
    full = p.trolley_mass + p.payload_mass
    cabin_only = p.static_midspan_deflection() - p.replace(cabin_mass=0.0).static_midspan_deflection()
    d = {
        "EI_Nm2": ei,
        "half_loads_PL3_48EI_mm": pl3(half, ei),
        "full_loads_PL3_48EI_mm": pl3(full, ei),
        "half_loads_modal_with_cabin_mm": p.static_midspan_deflection() * 1e3,
        "cabin_weight_contribution_mm": cabin_only * 1e3,
        "paper_fig5_value_mm": 3.8,
        "EI_implied_by_3p6mm_at_20t_Nm2": half * g * l3 / (48.0 * 3.6e-3),
        "I_implied_by_3p6mm_at_20t_m4": half * g * l3 / (48.0 * 3.6e-3) / p.youngs_modulus,
        "ratio_EI_implied_over_table1": half * g * l3 / (48.0 * 3.6e-3) / ei,
        "recon_I_0p128_half_loads_PL3_48EI_mm": pl3(half, ei_r),
        "recon_I_0p128_half_loads_modal_with_cabin_mm": _recon(p).replace(cabin_mass=p.cabin_mass)
        .static_midspan_deflection() * 1e3,
        "recon_I_0p128_trolley_10_20_30t_mm": [pl3(p.load_share * (m + p.payload_mass), ei_r) for m in TROLLEY_MASSES],
        "table1_trolley_10_20_30t_mm": [TABLE1.replace(trolley_mass=m).static_midspan_deflection() * 1e3
                                        for m in TROLLEY_MASSES],
        "sec44_half_loads_modal_with_cabin_mm": TABLE1.replace(**NONLIN).static_midspan_deflection() * 1e3,
        "sec44_full_loads_PL3_48EI_mm": pl3(NONLIN["trolley_mass"] + NONLIN["payload_mass"], ei),
        "beam_mass_kg": p.beam_mass,
        "first_frequency_table1_hz": p.modal_frequencies[0] / (2 * math.pi),
        "first_frequency_recon_hz": _recon(p).modal_frequencies[0] / (2 * math.pi),
        "first_frequency_loaded_at_midspan_hz": math.sqrt(p.modal_stiffness[0] / (p.modal_mass + half))
        / (2 * math.pi),
        "rated_100t_two_girders_PL3_48EI_mm": pl3(0.5 * (100e3 + p.trolley_mass), ei),
        "span_over_800_mm": p.beam_length / 800 * 1e3,
    }
    return {k: _r(v) for k, v in d.items()}


def _no_cases(quick):
    return []


STUDIES: dict[str, Study] = {s.name: s for s in (
    Study("fig02", (2,), "moving mass on a pinned beam", _fig2_cases, _fig2_assemble),
    Study("fig03", (3,), "swing-angle validation", _fig3_cases, _fig3_assemble),
    Study("fig04", (4,), "speed patterns", _no_cases, _fig4_assemble),
    Study("fig05_06", (5, 6), "trolley speed", _fig56_cases, _fig56_assemble),
    Study("fig07", (7,), "trolley mass", _fig7_cases, _fig7_assemble),
    Study("fig08", (8,), "payload mass", _fig8_cases, _fig8_assemble),
    Study("fig09_10", (9, 10), "rope length", _fig910_cases, _fig910_assemble),
    Study("fig11", (11,), "cabin mass", _fig11_cases, _fig11_assemble),
    Study("fig12", (12,), "cabin position", _fig12_cases, _fig12_assemble),
    Study("fig13_17", (13, 15, 16, 17), "cabin connection stiffness", _fig1317_cases, _fig1317_assemble),
    Study("fig14", (14,), "structural damping", _fig14_cases, _fig14_assemble),
    Study("fig18_19", (18, 19), "linear against nonlinear", _fig1819_cases, _fig1819_assemble),
)}


def select(names: Sequence[str] | None) -> list[Study]:
    """Studies by name (``fig05_06``) or by any figure number they draw (``fig6``, ``6``); all when empty."""
    if not names:
        return list(STUDIES.values())
    chosen = []
    for raw in names:
        for name in (n.strip() for n in raw.split(",")):
            if not name:
                continue
            if name in STUDIES:
                s = STUDIES[name]
            else:
                num = name.lower().removeprefix("fig").removeprefix("ure")
                hits = [s for s in STUDIES.values() if num.isdigit() and int(num) in s.figures]
                if not hits:
                    raise SystemExit(f"--only: unknown study {name!r}; choose from {', '.join(STUDIES)} "
                                     "or a figure number 2-19")
                s = hits[0]
            if s not in chosen:
                chosen.append(s)
    return chosen


# ---------------------------------------------------------------------------------------------------------------
def _assemble_one(name: str, results: dict, out: Path, quick: bool, dpi: int) -> tuple[str, dict, list]:
    """Draw one study's figures and compute its key numbers (runs in a worker)."""
    ctx = Ctx(out=out, quick=quick, dpi=dpi)
    _BINS[0] = 400 if quick else 2500
    nums = STUDIES[name].assemble(results, ctx)
    return name, nums, ctx.written


def run_studies(studies: Sequence[Study], out: Path, *, quick: bool = False, jobs: int | None = None,
                progress: bool = True, dpi: int | None = None) -> dict:
    """Run the cases of ``studies`` in a process pool, draw the figures into ``out``; returns the key numbers."""
    out.mkdir(parents=True, exist_ok=True)
    cases = [c for s in studies for c in s.cases(quick)]
    keys = [c.key for c in cases]
    if len(set(keys)) != len(keys):
        raise RuntimeError("duplicate case keys")
    jobs = max(1, int(jobs or os.cpu_count() or 1))
    _warm_up()
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - the bar is a convenience
        progress = False

        def tqdm(*args, **kwargs):
            class _NoBar:
                def update(self, n=1):
                    pass

                def close(self):
                    pass

            return _NoBar()

    dpi = dpi or (60 if quick else 110)
    by_study = {s.name: [c.key for c in s.cases(quick)] for s in studies}
    # Longest first keeps the workers busy to the end; a study's figures are drawn (in the pool too) as soon as
    # its last case is done, so plotting overlaps the remaining simulations.
    order = sorted(cases, key=lambda c: -c.t_end / c.dt * (5.0 if c.model == "paper" else 1.0))
    bar = tqdm(total=len(cases) + len(studies), desc="studies", unit="task", disable=not progress)
    numbers: dict = {}
    written: list = []
    results: dict[str, dict] = {}

    def collect(name, nums, files):
        numbers[name] = nums
        written.extend(files)

    if jobs == 1:
        for c in order:
            k, r = run_case(c)
            results[k] = r
            bar.update()
        for s in studies:
            collect(*_assemble_one(s.name, {k: results[k] for k in by_study[s.name]}, out, quick, dpi))
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            pending = {s.name: set(by_study[s.name]) for s in studies}
            ready = [name for name, keys in pending.items() if not keys]   # studies whose figures can be drawn
            queue = list(reversed(order))
            running: dict = {}
            while queue or ready or running:
                # Keep jobs + 1 tasks in flight; drawing a finished study goes before the next simulation.
                while len(running) <= jobs and (ready or queue):
                    if ready:
                        name = ready.pop(0)
                        sub = {kk: results[kk] for kk in by_study[name]}
                        running[pool.submit(_assemble_one, name, sub, out, quick, dpi)] = ("plot", name)
                    else:
                        c = queue.pop()
                        running[pool.submit(run_case, c)] = ("case", c.key)
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for f in done:
                    kind, _key = running.pop(f)
                    if kind == "plot":
                        collect(*f.result())
                    else:
                        k, r = f.result()
                        results[k] = r
                        for name, keys in pending.items():
                            if k in keys:
                                keys.discard(k)
                                if not keys:
                                    ready.append(name)
                    bar.update()
    bar.close()
    numbers = {s.name: numbers[s.name] for s in studies}   # the order of the registry
    numbers["statics"] = statics()
    numbers["_meta"] = {"quick": quick, "figures": sorted(Path(p).name for p in written),
                        "simulated_steps": int(sum(round(c.t_end / c.dt) for c in cases)),
                        "cases": len(cases)}
    return numbers


# ---------------------------------------------------------------------------------------------------------------
# The comparison tables of docs/paper-comparison.md
def _fmt(x, nd=3):
    """``nd`` significant digits, plain notation unless the number is tiny or huge."""
    if x is None:
        return "-"
    if isinstance(x, (list, tuple)):
        return " / ".join(_fmt(v, nd) for v in x)
    return f"{x:.{nd}g}"


def _join(vals, nd=3):
    return " / ".join(_fmt(v, nd) for v in vals)


def render_tables(n: dict) -> dict[str, str]:
    """Markdown blocks keyed by marker name; a block is left out when its studies were not run."""
    blocks = {}
    st = n.get("statics", {})
    if st:
        blocks["statics"] = "\n".join([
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
    rows = []

    def row(item, paper, ours, other, why):
        rows.append(f"| {item} | {paper} | {ours} | {other} | {why} |")

    s56 = n.get("fig05_06")
    if s56:
        v = [s56[f"v={x}"] for x in SPEEDS]
        row("Fig. 5: max midspan deflection at 0.4 / 0.8 / 1.2 m/s", "3.7 / 3.8 / 3.9 mm",
            _join([d["max_midspan_ours_mm"] for d in v]) + " mm",
            "zero start: " + _join([d["max_midspan_zero_mm"] for d in v]) + " mm; paper's formulation: "
            + _join([d["max_midspan_paper_mm"] for d in v]) + " mm; **reconstruction**: "
            + _join([d["max_midspan_recon_mm"] for d in v]) + " mm",
            f"{_fmt(st.get('ratio_EI_implied_over_table1'))}x: Table 1's E I cannot give 3.8 mm (see statics); whole masses on the girder (Appendix) double it: "
            + _join([d["max_midspan_full_mm"] for d in v]) + " mm. Reconstruction = paper's formulation with "
            "I = 0.128 m^4 and no cabin weight. The rise with speed is the all-zero start's transient "
            "(less decayed when the trolley reaches midspan sooner); from static equilibrium it is flat.")
        row("Fig. 6 / §4.2.1: swing amplitude at 1.2 m/s, acceleration / deceleration", "2.75 deg / 3.15 deg",
            f"{_fmt(v[2]['accel_phase_max_deg'])} deg / {_fmt(v[2]['decel_phase_max_deg'])} deg",
            f"rigid linear pendulum: {_fmt(math.degrees(v[2]['rigid_linear_accel_max_rad']))} / "
            f"{_fmt(math.degrees(v[2]['rigid_linear_decel_max_rad']))} deg",
            "agrees (2 a / g = 0.0489 rad during the ramp; deceleration adds the residual swing).")
        row("§4.2.1: max swing, acceleration phase, 0.4 / 0.8 / 1.2 m/s", "0.17 / 0.32 / 0.49 'rad'",
            _join([d["accel_phase_max_rad"] for d in v]) + " rad",
            "x10: " + _join([10 * d["accel_phase_max_rad"] for d in v]),
            "units slip: the paper's values are 10x the angle in rad (0.049 rad = 2.8 deg, its own 2.75 deg).")
        row("§4.2.1: max swing, deceleration phase, 0.4 / 0.8 / 1.2 m/s", "0.18 / 0.38 / 0.55 'rad'",
            _join([d["decel_phase_max_rad"] for d in v]) + " rad",
            "x10: " + _join([10 * d["decel_phase_max_rad"] for d in v]), "same units slip.")
        row("§4.2.1: swing period in the cruise phase", "4.7894 s", f"{_fmt(v[2]['cruise_period_s'], 5)} s (measured)",
            f"2 pi sqrt(l_p/g) = {_fmt(s56['swing_period_formula_s'], 5)} s", "agrees.")
    s7 = n.get("fig07")
    if s7:
        k7 = [s7[f"mc={m:g}"] for m in TROLLEY_MASSES]
        row("Fig. 7: max midspan deflection, m_c = 10 / 20 / 30 t", "2.7 / 3.6 / 4.4 mm",
            _join([d["max_midspan_ours_mm"] for d in k7]) + " mm",
            "paper's formulation: " + _join([d["max_midspan_paper_mm"] for d in k7]) + " mm; reconstruction at "
            "1.2 / 0.4 m/s: " + _join([d["max_midspan_recon_mm"] for d in k7]) + " / "
            + _join([d["max_midspan_recon0.4_mm"] for d in k7]) + " mm",
            f"same {_fmt(st.get('ratio_EI_implied_over_table1'))}x stiffness gap. Linear in m_c (real statics): slope {_fmt(s7['linear_fit_peak']['slope_mm_per_t'])} "
            f"mm/t here (max deviation from a line {_fmt(s7['linear_fit_peak']['max_rel_deviation'])}); the paper's "
            f"numbers are nearly linear too ({_fmt(_linear_fit(TROLLEY_MASSES, (2.7, 3.6, 4.4))[0] * 1e3)} mm/t).")
    s14 = n.get("fig14")
    if s14:
        a, b = s14["xi=0.001"], s14["xi=0.007"]
        row("Fig. 14: max midspan deflection, xi = 0.001 / 0.007", "3.8 / 3.55 mm (ratio 0.934)",
            f"{_fmt(a['max_midspan_ours_mm'])} / {_fmt(b['max_midspan_ours_mm'])} mm (ratio {_fmt(s14['ratio_ours'], 4)})",
            f"zero start: {_fmt(a['max_midspan_zero_mm'])} / {_fmt(b['max_midspan_zero_mm'])} (ratio "
            f"{_fmt(s14['ratio_zero'])}); paper's formulation: {_fmt(a['max_midspan_paper_mm'])} / "
            f"{_fmt(b['max_midspan_paper_mm'])} (ratio {_fmt(s14['ratio_paper'])}); reconstruction: "
            f"{_fmt(a['max_midspan_recon_mm'])} / {_fmt(b['max_midspan_recon_mm'])} mm",
            "the damping effect is the decay of the start transient: none from static equilibrium. The paper's "
            "damping is 2 xi (eq. 13), which strengthens it.")
    s13 = n.get("fig13_17")
    if s13:
        k = [s13[f"kd={kd:g}"] for kd in STIFFNESSES]
        row("Fig. 13: beam amplitude 'inversely proportional' to k_d (1e9, 1e10)", "decreasing with k_d",
            _join([d["max_midspan_ours_mm"] for d in k], 5) + " mm (k_d = 1e7..1e10)",
            "paper's formulation: " + _join([d["max_midspan_paper_mm"] for d in k], 5) + " mm",
            f"not reproducible: relative spread of the four peaks {_fmt(s13['beam_peak_spread_ours_rel'])} (ours), "
            f"{_fmt(s13['beam_peak_spread_zero_rel'])} (zero start), {_fmt(s13['beam_peak_spread_paper_rel'])} "
            "(paper's eqs: the cabin feeds back only m_d g).")
        d7 = k[0]
        row("Fig. 15: max cabin displacement at k_d = 1e7", "7.7 mm", f"{_fmt(d7['max_cabin_displacement_ours_mm'])} mm",
            f"zero start: {_fmt(d7['max_cabin_displacement_zero_mm'])} mm; paper's formulation: "
            f"{_fmt(d7['max_cabin_displacement_paper_mm'])} mm",
            "the cabin rides on the beam at x_d = 5 m (w(x_d) dominates with Table 1's I). 'Stiffer, smaller' "
            "holds, by the static stretch m_d g / k_d: max over k_d = 1e7..1e10 "
            + _join([d["max_cabin_displacement_ours_mm"] for d in k]) + " mm.")
        row("Fig. 16: relative displacement at k_d = 1e7 / 1e9 / 1e10", "5.2 mm / ~0 / ~0",
            f"{_fmt(d7['max_abs_relative_ours_mm'])} mm (static m_d g / k_d = {_fmt(d7['static_stretch_mm'])} mm; "
            f"dynamic range {_fmt(d7['relative_dynamic_range_ours_mm'])} mm) / "
            f"{_fmt(k[2]['max_abs_relative_ours_mm'])} / {_fmt(k[3]['max_abs_relative_ours_mm'])} mm",
            f"zero start: {_fmt(d7['max_abs_relative_zero_mm'])} mm; paper's formulation: "
            f"{_fmt(d7['max_abs_relative_paper_mm'])} mm",
            "the stretch is m_d g / k_d plus a small dynamic part; a sudden start overshoots it. 5.2 mm is not "
            "reached by any variant.")
        row("Fig. 17: cabin acceleration falls with k_d", "decreasing",
            _join([d["max_abs_cabin_acceleration_ours_m_s2"] for d in k]) + " m/s^2",
            "paper's formulation (t >= 1 s): " + _join([d["max_abs_cabin_acceleration_after_1s_paper_m_s2"]
                                                        for d in k]) + " m/s^2",
            "from static equilibrium the cabin follows the beam: its acceleration barely depends on k_d.")
    s18 = n.get("fig18_19")
    if s18:
        o, z, pp = s18["ours"], s18["zero"], s18["paper"]
        row("Figs. 18-19: max beam / cabin, linear", "10.1 / 5.1 mm",
            f"{_fmt(o['max_midspan_linear_mm'])} / {_fmt(o['max_cabin_linear_mm'])} mm",
            f"zero start: {_fmt(z['max_midspan_linear_mm'])} / {_fmt(z['max_cabin_linear_mm'])} mm; paper's "
            f"formulation: {_fmt(pp['max_midspan_linear_mm'])} / {_fmt(pp['max_cabin_linear_mm'])} mm",
            "§4.4's beam value matches Table 1's I (0.0093) with the sudden start and half loads, unlike §4.2's "
            f"values. Whole masses on the girder (Appendix): static {_fmt(s18['full']['max_midspan_linear_mm'])} / "
            f"{_fmt(s18['full']['max_cabin_linear_mm'])} mm, zero start {_fmt(s18['full_zero']['max_midspan_linear_mm'])}"
            f" / {_fmt(s18['full_zero']['max_cabin_linear_mm'])} mm, paper's formulation "
            f"{_fmt(s18['full_paper']['max_midspan_linear_mm'])} / {_fmt(s18['full_paper']['max_cabin_linear_mm'])} mm.")
        row("Figs. 18-19: max beam / cabin, nonlinear", "10.7 / 5.5 mm",
            f"{_fmt(o['max_midspan_nonlinear_mm'])} / {_fmt(o['max_cabin_nonlinear_mm'])} mm",
            f"zero start: {_fmt(z['max_midspan_nonlinear_mm'])} / {_fmt(z['max_cabin_nonlinear_mm'])} mm; paper's "
            f"formulation: {_fmt(pp['max_midspan_nonlinear_mm'])} / {_fmt(pp['max_cabin_nonlinear_mm'])} mm", "")
        row("§4.4: nonlinear increase, beam / cabin", "+5.9 % / +7.8 %",
            f"{o['beam_increase_pct']:+.2g} % / {o['cabin_increase_pct']:+.2g} %",
            f"zero start: {z['beam_increase_pct']:+.2g} % / {z['cabin_increase_pct']:+.2g} %; paper's formulation: "
            f"{pp['beam_increase_pct']:+.2g} % / {pp['cabin_increase_pct']:+.2g} %",
            "not reproducible: the only nonlinear terms act at O(theta^2) ~ 1e-3 of the payload weight.")
    s910 = n.get("fig09_10")
    if s910:
        r = [s910[f"T={T}"] for T in ROPE_PERIODS]
        row("§4.2.2: swing periods (rope lengths chosen from them)", "4.79 / 5.35 / 6.18 / 7.57 s",
            _join([d["cruise_period_s"] for d in r], 4) + " s (measured)",
            "l_p = " + _join([d["rope_length_m"] for d in r], 4) + " m",
            "agrees (l_p = g T^2 / 4 pi^2, the paper does not list the lengths).")
        row("Fig. 9: rope length has little effect on the beam", "little effect",
            _join([d["max_midspan_mm"] for d in r], 5) + " mm", "", "agrees (real physics: the payload weight "
            "does not depend on l_p).")
        row("Fig. 10: swing amplitude in the cruise phase vs rope length", "increases with l_p",
            _join([d["cruise_max_rad"] for d in r], 3) + " rad", "", "follows 2 (a/g) abs(sin(pi t_a / T)): not "
            "monotonic in general, here it happens to increase (t_a = 5 s is just above T for 5.7 m).")
    s8 = n.get("fig08")
    if s8:
        r = [s8[f"mp={m:g}"] for m in PAYLOAD_MASSES]
        row("Fig. 8: deflection rises with payload mass", "increases",
            _join([d["max_midspan_ours_mm"] for d in r]) + " mm (m_p = 0 / 10 / 20 / 40 t)",
            f"slope {_fmt(s8['linear_fit_peak']['slope_mm_per_t'])} mm/t", "real statics (linear).")
    s11 = n.get("fig11")
    if s11:
        r = [s11[f"md={m:g}"] for m in CABIN_MASSES]
        row("Fig. 11: cabin mass raises the beam amplitude a little", "small increase",
            _join([d["max_midspan_ours_mm"] for d in r]) + " mm (m_d = 0 / 1 / 2 / 4 t)", "",
            "real statics: the cabin's weight at x_d = 5 m.")
    s12 = n.get("fig12")
    if s12:
        r = [s12[f"xd={x:g}"] for x in CABIN_POSITIONS]
        row("Fig. 12: cabin nearer midspan -> larger amplitude", "increases",
            _join([d["max_midspan_mm"] for d in r]) + " mm (x_d = 3 / 5 / 9 / 14.25 m)",
            "cabin displacement: " + _join([d["max_cabin_displacement_mm"] for d in r]) + " mm",
            "real physics (the cabin's weight and its ride on the beam grow toward midspan).")
    s2 = n.get("fig02")
    if s2:
        m = s2[f"mass_{FIG2_MASS:g}kg"]
        light = s2[f"mass_{FIG2_MASS / 1000:g}kg"]
        row("Fig. 2: moving mass 70 kg, 3.34 m/s (validation)", "curves agree with refs [5, 14]",
            f"peak {_fmt(m['peak_moving_mass_mm'])} mm (moving force {_fmt(m['peak_moving_force_mm'])} mm)",
            f"history difference {_fmt(100 * m['max_history_difference_over_peak'])} % of peak; "
            f"m = {FIG2_MASS / 1000:g} kg: {_fmt(100 * light['max_history_difference_over_peak'])} %",
            f"the moving mass is not light (beam {_fmt(s2['beam_mass_kg'])} kg): its inertia shifts the "
            "oscillation; as m -> 0 the closed form is recovered.")
    s3 = n.get("fig03")
    if s3:
        row("Fig. 3: swing validation (l_p not given)", "similar to ref. [16]",
            f"max abs(theta) {_fmt(s3['max_abs_swing_rad'])} rad, period {_fmt(s3['period_measured_s'], 4)} s",
            f"rigid linear pendulum: max difference {_fmt(s3['max_diff_to_rigid_linear_pendulum_rad'])} rad",
            f"l_p = {s3['rope_length_chosen_m']:g} m chosen.")
    if rows:
        assert all(r.count("|") == 6 for r in rows), "a '|' inside a table cell"
        blocks["comparison"] = "\n".join(["| item | paper | ours (static start) | variants | why they differ |",
                                          "|---|---|---|---|---|"] + rows)
    det = []
    if s2:
        det.append(f"- §4.1.1: beam mass {_fmt(s2['beam_mass_kg'])} kg, moving mass / beam mass "
                   f"{_fmt(s2['mass_ratio_moving_over_beam'])}, first frequency {_fmt(s2['first_frequency_hz'])} Hz, "
                   f"speed parameter alpha = v pi / (l omega_1) = {_fmt(s2['speed_parameter_alpha'])}; static "
                   f"P l^3 / 48 E I = {_fmt(s2[f'mass_{FIG2_MASS:g}kg']['static_midspan_PL3_48EI_mm'])} mm; peak "
                   f"ratio moving mass / moving force {_fmt(s2[f'mass_{FIG2_MASS:g}kg']['peak_ratio_mass_over_force'], 4)}"
                   f", rms difference {_fmt(100 * s2[f'mass_{FIG2_MASS:g}kg']['rms_history_difference_over_peak'])} % "
                   "of the peak.")
    if s3:
        det.append(f"- §4.1.2: beam mass {_fmt(s3['beam_mass_kg'])} kg = {_fmt(s3['beam_mass_over_trolley_mass'])} "
                   f"x m_c; a rectangular section with A and I as printed is {_fmt(s3['implied_rect_section_depth_mm'])}"
                   f" mm deep; static midspan deflection under both masses {_fmt(s3['static_midspan_full_load_mm'])} "
                   f"mm (l_b / {_fmt(6000 / s3['static_midspan_full_load_mm'], 2)}); first beam frequency "
                   f"{_fmt(s3['first_beam_frequency_hz'])} Hz; the ramps' quasi-static angle a/g = "
                   f"{_fmt(s3['quasi_static_angle_accel_rad'])} rad against theta0 = 0.01 rad; period "
                   f"{_fmt(s3['period_measured_s'], 4)} s measured, {_fmt(s3['period_formula_s'], 4)} s formula.")
    if s13:
        d7 = s13["kd=1e+07"]
        p = TABLE1.replace(cabin_stiffness=1e7)
        zeta = p.cabin_damping / (2 * math.sqrt(p.cabin_stiffness * p.cabin_mass))
        step = p.cabin_mass * p.gravity / p.cabin_stiffness * (1 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)))
        det.append(f"- Cabin, k_d = 1e7 N/m: zeta_d = c_d / 2 sqrt(k_d m_d) = {_fmt(zeta)}; the paper's fixed-base "
                   f"oscillator from rest peaks at (m_d g / k_d)(1 + exp(-zeta pi / sqrt(1 - zeta^2))) = "
                   f"{_fmt(step * 1e3)} mm, its simulated relative displacement {_fmt(d7['max_abs_relative_paper_mm'])}"
                   f" mm. Cabin acceleration after the first second, all-zero start, k_d = 1e7 .. 1e10: ours "
                   + _join([s13[f"kd={kd:g}"]["max_abs_cabin_acceleration_after_1s_zero_m_s2"] for kd in STIFFNESSES])
                   + " m/s^2, paper's formulation "
                   + _join([s13[f"kd={kd:g}"]["max_abs_cabin_acceleration_after_1s_paper_m_s2"] for kd in STIFFNESSES])
                   + " m/s^2 (static start: " + _join([s13[f"kd={kd:g}"]["max_abs_cabin_acceleration_ours_m_s2"]
                                                         for kd in STIFFNESSES]) + " m/s^2).")
    if s18:
        det.append(f"- §4.4: largest |nonlinear - linear| midspan difference over the whole history: "
                   f"{_fmt(s18['ours']['max_beam_history_difference_mm'])} mm (ours), "
                   f"{_fmt(s18['paper']['max_beam_history_difference_mm'])} mm (paper's formulation); peak swing "
                   f"{_fmt(s18['ours']['max_swing_nonlinear_rad'])} rad, theta^2 = "
                   f"{_fmt(s18['ours']['max_swing_nonlinear_rad'] ** 2)}.")
    if det:
        blocks["details"] = "\n".join(det)
    if s13:
        conv = s13["convergence_peak_cabin_acceleration_m_s2"]
        lines = ["| k_d [N/m] | " + " | ".join(f"dt = {dt:g} s" for dt in CONVERGENCE_DTS) + " |",
                 "|---|" + "---|" * len(CONVERGENCE_DTS)]
        for kd in (1e9, 1e10):
            lines.append(f"| {kd:.0e} | " + " | ".join(_fmt(conv.get(f"kd={kd:g}/dt={dt:g}"), 4)
                                                     for dt in CONVERGENCE_DTS) + " |")
        blocks["cabin_convergence"] = "\n".join(lines)
    if s56:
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
        blocks["start_condition"] = "\n".join(lines)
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


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m crane_env.studies", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", action="append", metavar="NAME",
                    help="study name or figure number (repeatable, or a comma list): " + ", ".join(STUDIES))
    ap.add_argument("--quick", action="store_true", help="coarser steps and fewer runs (seconds; for the tests)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output directory (default {DEFAULT_OUT})")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (default: all cores)")
    ap.add_argument("--doc", type=Path, default=None,
                    help=f"document whose generated blocks are rewritten (default {DEFAULT_DOC} when --out is the "
                         "default and not --quick; otherwise the tables go to OUT/comparison_table.md)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs = {args.jobs} must be >= 1")
    studies = select(args.only)
    t0 = time.perf_counter()
    numbers = run_studies(studies, args.out, quick=args.quick, jobs=args.jobs, progress=not args.no_progress)
    wall = time.perf_counter() - t0
    json_path = args.out / "studies.json"
    merged = {}
    if args.only and json_path.exists():
        try:
            merged = json.loads(json_path.read_text())
        except (OSError, ValueError):
            merged = {}
    merged.update(_jsonable(numbers))
    if args.only:   # a partial run: the figure list is what the directory now holds
        merged["_meta"]["figures"] = sorted(p.name for p in args.out.glob("fig*.png"))
        merged["_meta"]["studies_of_last_run"] = [s.name for s in studies]
    json_path.write_text(json.dumps(merged, indent=1, sort_keys=True) + "\n")
    blocks = render_tables(merged)
    figs = sorted(p.name for p in args.out.glob("fig*.png"))
    if figs:
        blocks["figures"] = render_figures_block(figs)
    doc = args.doc
    if doc is None and args.out == DEFAULT_OUT and not args.quick:
        doc = DEFAULT_DOC
    if doc is not None and doc.exists():
        done = update_doc(doc, blocks)
        print(f"updated {doc}: {', '.join(done) or 'no generated blocks found'}")
    else:
        # No document to update (another --out, --quick, or a missing --doc): the tables go beside the figures.
        (args.out / "comparison_table.md").write_text(
            "\n\n".join(f"## {k}\n\n{v}" for k, v in blocks.items()) + "\n")
    print(f"{len(numbers['_meta']['figures'])} figures, {numbers['_meta']['cases']} runs, "
          f"{numbers['_meta']['simulated_steps']} steps in {wall:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
