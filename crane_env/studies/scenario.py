"""The paper's scenario (Table 1, the speed patterns, the reconstruction of §4.2), a simulation :class:`Case` and a
:class:`Study`, and the small helpers every figure module shares."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..physics.params import CraneParams
from ..physics.profiles import TrapezoidalProfile
from .references import absmax, pendulum_reference, swing_period

# The paper's scenarios
TABLE1 = CraneParams()                 # Table 1, load_share 0.5 (§4.2), N = 5 modes
SPEEDS = (0.4, 0.8, 1.2)               # §4.2.1, Figure 4: V_m^1..V_m^3 [m/s]
START, END, ACCEL_TIME = 2.25, 26.25, 5.0  # Table 1 x_s, l_b - x_e; §4.2.1: 5 s acceleration and deceleration
SETTLE = 5.0                           # simulated time after the trolley stops [s]
RECON_INERTIA = 0.128                  # the I that the paper's §4.2 deflections imply (Table 1's value of A)
DT = 1e-3                              # the step of paper_numbers' runs [s]


def paper_profile(v_max: float) -> TrapezoidalProfile:
    """The paper's speed pattern: 2.25 m -> 26.25 m, 5 s ramps, cruise at ``v_max``."""
    return TrapezoidalProfile(START, END, v_max, ACCEL_TIME)


def phase_times(profile: TrapezoidalProfile) -> tuple[float, float, float]:
    """(end of acceleration, start of deceleration, stop) [s] of a trapezoidal profile."""
    t1 = profile.t_start + profile.peak_speed / profile.acceleration_rate
    t3 = profile.duration
    t2 = t3 - profile.peak_speed / profile.deceleration_rate
    return t1, t2, t3


# Cases and studies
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


def rounded(x, nd=4):
    """Round for the JSON (significant digits)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return None
    if isinstance(x, (list, tuple)):
        return [rounded(v, nd) for v in x]
    x = float(x)
    return 0.0 if x == 0 else float(f"{x:.{nd}g}")


@dataclass
class Study:
    """A study: ``cases(quick)`` lists its simulations; ``assemble(res, ctx)`` draws its figures into a
    :class:`crane_env.studies.drawing.Ctx` and returns its key numbers (``res`` maps case key -> output dict)."""

    name: str
    figures: tuple
    title: str
    cases: Callable[[bool], list]
    assemble: Callable[[dict, object], dict]   # (res, drawing.Ctx) -> key numbers


# Helpers
def step_size(quick: bool, full: float, coarse: float) -> float:
    return coarse if quick else full


def case_key(*parts) -> str:
    return "/".join(str(p) for p in parts)


def horizon(profile) -> float:
    return profile.duration + SETTLE


def recon(p: CraneParams) -> CraneParams:
    """The reconstruction of the paper's §4.2 numbers: I = 0.128 m^4 and no cabin weight on the beam."""
    return p.replace(beam_inertia=RECON_INERTIA, cabin_mass=0.0)


def recon_load(p: CraneParams) -> CraneParams:
    """The alternative that fits the statics equally: Table 1's I, the loads divided by I_recon / I, no cabin."""
    f = RECON_INERTIA / p.beam_inertia
    return p.replace(trolley_mass=p.trolley_mass / f, payload_mass=p.payload_mass / f, cabin_mass=0.0)


def variants(prefix, p, prof, dt, outputs=("midspan_deflection", "swing_angle"), which=("ours", "zero", "paper")):
    """Cases of one scenario: ours (static start), ours (zero start), the paper's formulation, reconstruction."""
    t_end = horizon(prof)
    cases = []
    if "ours" in which:
        cases.append(Case(case_key(prefix, "ours"), p, prof, t_end, dt, outputs=outputs))
    if "zero" in which:
        cases.append(Case(case_key(prefix, "zero"), p, prof, t_end, dt, initial_state="zero", outputs=outputs))
    if "paper" in which:
        cases.append(Case(case_key(prefix, "paper"), p, prof, t_end, dt, model="paper", initial_state="zero",
                          outputs=outputs))
    if "recon" in which:
        cases.append(Case(case_key(prefix, "recon"), recon(p), prof, t_end, dt, model="paper", initial_state="zero",
                          outputs=outputs))
    if "recon_load" in which:
        cases.append(Case(case_key(prefix, "recon_load"), recon_load(p), prof, t_end, dt, model="paper",
                          initial_state="zero", outputs=outputs))
    full = p.replace(load_share=1.0)   # the Appendix's P_M = 2 (m_c + m_p) / m_b l_b: whole masses on the girder
    if "full" in which:
        cases.append(Case(case_key(prefix, "full"), full, prof, t_end, dt, outputs=outputs))
    if "full_zero" in which:
        cases.append(Case(case_key(prefix, "full_zero"), full, prof, t_end, dt, initial_state="zero", outputs=outputs))
    if "full_paper" in which:
        cases.append(Case(case_key(prefix, "full_paper"), full, prof, t_end, dt, model="paper", initial_state="zero",
                          outputs=outputs))
    return cases


def swing_numbers(r, prof, rope, g=9.81):
    t, th = r["t"], r["swing_angle"]
    t1, t2, t3 = phase_times(prof)
    _, ref = pendulum_reference(prof, t[-1], t[1] - t[0], rope, g)
    return {
        "accel_phase_max_rad": absmax(t, th, 0.0, t1), "decel_phase_max_rad": absmax(t, th, t2, t3),
        "cruise_max_rad": absmax(t, th, t1, t2), "residual_after_stop_rad": absmax(t, th, t3),
        "rigid_linear_accel_max_rad": absmax(t, ref, 0.0, t1), "rigid_linear_decel_max_rad": absmax(t, ref, t2, t3),
        "cruise_period_s": swing_period(t, th, t1, t2),
    }


def linear_fit(xs, ys):
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    slope, icpt = np.polyfit(xs, ys, 1)
    dev = np.abs(ys - (slope * xs + icpt)).max() / np.abs(ys).max()
    return float(slope), float(icpt), float(dev)
