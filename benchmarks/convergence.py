"""Convergence of the crane response in the time step and in the number of beam modes.

Runs the paper's nominal move (Table 1, TrapezoidalProfile(2.25, 26.25, v_max=1.2, accel_time=5), simulated to
T_END = 30 s: the 25-s move and about one swing period after the stop) with ``simulate()`` and compares

* peak |swing angle| and peak midspan deflection (the accuracy targets of the environment's default time step),
* peak |dynamic midspan deflection| (deflection minus its quasi-static value for the current trolley position),
* peak |cabin acceleration| and RMS cabin acceleration (for information),

for dt = 0.035 ... 0.001 s (``simulate()`` accepts steps up to 0.0374 s for Table 1: 10 steps per period of
the first beam mode, ``crane_env.physics.params.check_time_step``; and 5e-4, 2.5e-4 s, to locate the step that
resolves the cabin acceleration) against a converged reference at dt = 1e-4 s, and for n_modes = 1 ... 12 at
dt = 1e-3 s against N = 20.  It also checks the reference itself against dt = 5e-5 s, and reports what
LadleCrane-v0 shows at its defaults (physics_dt = 0.02 s, the state sampled every control step of 0.1 s).

Prints the tables and conclusions (generated from the numbers); writes them only where asked.

    .venv/bin/python benchmarks/convergence.py                                # print only
    .venv/bin/python benchmarks/convergence.py --output docs/convergence.md   # and write the committed report
"""

from __future__ import annotations

import argparse
import datetime
import math
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import crane_env  # noqa: F401  (registers LadleCrane-v0)
from agents.evaluation.metrics import time_rms
from crane_env import CraneParams, TrapezoidalProfile, simulate

PROFILE = TrapezoidalProfile(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)
T_END = 30.0
DTS = (0.035, 0.03, 0.025, 0.02, 0.01, 0.005, 0.001)
DTS_EXTRA = (5e-4, 2.5e-4)  # finer steps, to find where the cabin acceleration is resolved
DT_REF = 1e-4
DT_CHECK = 5e-5
MODES = tuple(range(1, 13))
N_REF = 20
DT_MODES = 1e-3
DEFAULT_DT = 0.02  # LadleCraneEnv physics_dt default
NEAR_DT = 0.025  # the RMS remark compares the default with the steps up to this one
TARGET = 0.5  # % : the accuracy target for peak swing and peak midspan deflection at the default dt
CABIN_TARGET = 1.0  # % : the resolution asked of the cabin acceleration

QUANTITIES = (  # key, column header, unit, scale to the displayed unit
    ("swing", "peak abs swing", "deg", 180.0 / math.pi),
    ("midspan", "peak midspan", "mm", 1e3),
    ("dynamic", "peak abs dyn. midspan", "mm", 1e3),
    ("cabin_peak", "peak abs cabin acc.", "m/s^2", 1.0),
    ("cabin_rms", "RMS cabin acc.", "m/s^2", 1.0),
)


def metrics(t, x, swing, midspan, cabin, params) -> dict[str, float]:
    dyn = midspan - params.static_midspan_deflection(x)
    # RMS over time by the trapezoidal rule, so that it is independent of the sampling step
    rms = time_rms(t, cabin)
    return {"swing": float(np.abs(swing).max()), "midspan": float(midspan.max()), "dynamic": float(np.abs(dyn).max()),
            "cabin_peak": float(np.abs(cabin).max()), "cabin_rms": rms}


def run(params: CraneParams, dt: float) -> dict[str, float]:
    r = simulate(params, PROFILE, t_end=T_END, dt=dt)
    return metrics(r.t, r.trolley_position, r.swing_angle, r.midspan_deflection, r.cabin_acceleration, params)


def run_env() -> dict[str, float]:
    """LadleCrane-v0 at its defaults driven through the paper's trapezoid, state sampled each control step."""
    env = gym.make("LadleCrane-v0", terminate_on_delivery=False)
    _, info = env.reset(seed=0)
    dt = env.unwrapped.dt
    a_max = env.unwrapped.max_acceleration
    infos = [info]
    for k in range(int(round(T_END / dt))):
        a = float(PROFILE.acceleration(k * dt + 0.5 * dt)) / a_max
        infos.append(env.step(np.array([a], dtype=np.float32))[4])
    h = {key: np.array([i[key] for i in infos]) for key in ("time", "trolley_position", "swing_angle",
                                                             "midspan_deflection", "cabin_acceleration")}
    return metrics(h["time"], h["trolley_position"], h["swing_angle"], h["midspan_deflection"],
                   h["cabin_acceleration"], CraneParams())


def rel(value: float, ref: float) -> float:
    return 100.0 * (value - ref) / ref


def table(rows, ref, first_header, ref_label) -> list[str]:
    head = f"| {first_header} | " + " | ".join(f"{name} [{unit}] | err %" for _, name, unit, _ in QUANTITIES) + " |"
    sep = "|" + "---|" * (1 + 2 * len(QUANTITIES))
    lines = [head, sep]
    for label, m in rows:
        cells = []
        for key, _, _, scale in QUANTITIES:
            cells.append(f"{m[key] * scale:.6g}")
            cells.append(f"{rel(m[key], ref[key]):+.3f}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    cells = []
    for key, _, _, scale in QUANTITIES:
        cells += [f"{ref[key] * scale:.6g}", "ref"]
    lines.append(f"| {ref_label} | " + " | ".join(cells) + " |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output", type=Path, default=None, help="write the report here too (e.g. docs/convergence.md)")
    args = ap.parse_args(argv)

    p = CraneParams()
    ref = run(p, DT_REF)
    check = run(p, DT_CHECK)
    all_dts = DTS + DTS_EXTRA
    by_dt = [(f"{dt:g}", run(p, dt)) for dt in all_dts]
    env_row = run_env()
    ref_modes = run(p.replace(n_modes=N_REF), DT_MODES)
    by_n = [(f"{n}", run(p.replace(n_modes=n), DT_MODES)) for n in MODES]

    m_default = dict(by_dt)[f"{DEFAULT_DT:g}"]
    err = {k: rel(m_default[k], ref[k]) for k, *_ in QUANTITIES}
    ok = abs(err["swing"]) <= TARGET and abs(err["midspan"]) <= TARGET
    cabin_ok = [dt for (label, m), dt in zip(by_dt, all_dts)
                if abs(rel(m["cabin_peak"], ref["cabin_peak"])) <= CABIN_TARGET
                and abs(rel(m["cabin_rms"], ref["cabin_rms"])) <= CABIN_TARGET]
    # the largest dt from which on (all smaller dt too) the cabin acceleration stays within CABIN_TARGET
    resolving = None
    for dt in sorted(all_dts):
        if dt in cabin_ok:
            resolving = dt
        else:
            break
    rms_spread = max(abs(rel(m["cabin_rms"], ref["cabin_rms"])) for (label, m), dt in zip(by_dt, all_dts)
                     if dt in DTS and dt != DEFAULT_DT and dt <= NEAR_DT)
    ref_err = max(abs(rel(check[k], ref[k])) for k, *_ in QUANTITIES)
    n5 = dict(by_n)[f"{p.n_modes}"]
    n5_err = {k: rel(n5[k], ref_modes[k]) for k, *_ in QUANTITIES}
    f_cab = p.cabin_frequency / (2 * math.pi)

    lines = [
        "# Convergence of the crane response (time step and beam modes)",
        "",
        f"Generated by `benchmarks/convergence.py` on {datetime.date.today().isoformat()} (Python "
        f"{sys.version.split()[0]}, numpy {np.__version__}); do not edit by hand.",
        "",
        "Scenario: the paper's nominal move, Table 1 parameters (`CraneParams()`, N = 5 modes), "
        "`TrapezoidalProfile(2.25, 26.25, v_max=1.2, accel_time=5.0)`, static initial state, simulated to "
        f"t = {T_END:g} s (the 25-s move and about one swing period after the stop) by `simulate()`. "
        "Peaks are taken over the samples of each run's own time grid; 'dyn. midspan' is the midspan "
        "deflection minus its quasi-static value for the current trolley position; the RMS is over "
        f"0..{T_END:g} s. Errors are relative to the reference, in %.",
        "",
        f"## Time step (N = {p.n_modes}; reference dt = {DT_REF:g} s)",
        "",
    ]
    lines += table(by_dt, ref, "dt [s]", f"{DT_REF:g} (ref)")
    lines += [
        "",
        f"The reference itself: dt = {DT_CHECK:g} s differs from dt = {DT_REF:g} s by at most {ref_err:.2g} % "
        "in any column.",
        "",
        f"LadleCrane-v0 at its defaults (physics_dt = {DEFAULT_DT:g} s, the state read every control step of "
        "0.1 s, commanded with the same trapezoid through the acceleration action):",
        "",
    ]
    lines += table([("env (0.1 s samples)", env_row)], ref, "run", f"{DT_REF:g} (ref)")
    lines += [
        "",
        f"## Beam modes (dt = {DT_MODES:g} s; reference N = {N_REF})",
        "",
    ]
    lines += table(by_n, ref_modes, "N", f"{N_REF} (ref)")
    verdict = "keeps" if ok else "does NOT keep"
    resolve_text = (f"Both the peak and the RMS cabin acceleration are resolved to {CABIN_TARGET:g} % from dt = "
                    f"{resolving:g} s down (every tested step <= {resolving:g} s is within {CABIN_TARGET:g} %)"
                    if resolving is not None else
                    f"None of the tested steps resolves the cabin acceleration to {CABIN_TARGET:g} %")
    lines += [
        "",
        "## Conclusions",
        "",
        f"* The default physics step dt = {DEFAULT_DT:g} s {verdict} peak swing and peak midspan deflection within "
        f"{TARGET:g} % of the converged reference: peak swing {err['swing']:+.3f} %, peak midspan deflection "
        f"{err['midspan']:+.3f} % (the dynamic part of the midspan deflection alone: {err['dynamic']:+.2f} %).",
        f"* The cabin acceleration is {'not ' if abs(err['cabin_peak']) > CABIN_TARGET else ''}well resolved at "
        f"the default step: peak {err['cabin_peak']:+.1f} %, RMS {err['cabin_rms']:+.1f} % at dt = "
        f"{DEFAULT_DT:g} s. The cabin's own mode (sqrt(k_d/m_d) = {p.cabin_frequency:.0f} rad/s, "
        f"{f_cab:.1f} Hz, period {1 / f_cab * 1e3:.0f} ms) and the higher beam modes (mode {p.n_modes}: "
        f"{p.modal_frequencies[-1] / (2 * math.pi):.0f} Hz) are shorter than the step; the average-acceleration "
        "Newmark method stays stable but shifts their phases, so the peaks of their superposition come out "
        "erratically, not even monotonically in dt (see the table). The RMS happens to be close at the default "
        f"step ({err['cabin_rms']:+.1f} %) but is off by up to {rms_spread:.1f} % at the other steps from "
        f"{min(DTS):g} to {NEAR_DT:g} s. {resolve_text}; use such a step (simulate(..., dt=...) or "
        "LadleCraneEnv(physics_dt=..., with control_dt a multiple of it)) when cabin accelerations matter, and read "
        "the env's `cabin_acceleration` and `reward_cabin` at the default step as a qualitative signal. The extra "
        f"rows {', '.join(f'{d:g}' for d in DTS_EXTRA)} s are there to locate this step.",
        f"* With the default N = {p.n_modes} modes, against N = {N_REF}: peak swing {n5_err['swing']:+.3f} %, peak "
        f"midspan {n5_err['midspan']:+.3f} %, peak cabin acceleration {n5_err['cabin_peak']:+.2f} %, RMS cabin "
        f"acceleration {n5_err['cabin_rms']:+.2f} %.",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.output is not None:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text)
        print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
