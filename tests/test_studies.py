"""The paper's §4 studies (crane_env.studies --quick): the reproduced numbers that are physics, within stated
tolerances, each checked against a closed form written out here (not taken from the studies module)."""

from __future__ import annotations

import ast
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from crane_env import ConstantSpeedProfile, CraneParams, TrapezoidalProfile, simulate
from crane_env import studies
from crane_env.physics.paper_equations import paper_simulate
from crane_env.studies import runner
from crane_env.studies.registry import STUDIES
from crane_env.studies.tables import render_tables

G = 9.81


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("studies")
    assert studies.main(["--quick", "--out", str(out), "--no-progress"]) == 0
    return out, json.loads((out / "studies.json").read_text())


def _rigid_linear_pendulum(v_max, accel_time, start, end, rope, t):
    """theta(t) of l th'' + g th = -a(t) for the trapezoid: four acceleration steps of size +-a (superposition)."""
    a = v_max / accel_time
    t_cruise = (abs(end - start) - v_max * accel_time) / v_max
    steps = ((0.0, a), (accel_time, -a), (accel_time + t_cruise, -a), (2 * accel_time + t_cruise, a))
    w = math.sqrt(G / rope)
    th = np.zeros_like(t)
    for t0, da in steps:
        tau = np.clip(t - t0, 0.0, None)
        th -= da / G * (1.0 - np.cos(w * tau)) * (t >= t0)
    return th, (accel_time, accel_time + t_cruise, 2 * accel_time + t_cruise)


def test_every_figure_is_written_as_a_nonempty_png(quick_run):
    out, numbers = quick_run
    names = numbers["_meta"]["figures"]
    numbers_drawn = sorted(int(n[3:5]) for n in names)
    assert numbers_drawn == list(range(2, 20)), names      # Figures 2..19 of the paper, one PNG each
    for name in names:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, name
    assert (out / "comparison_table.md").read_text().count("|") > 100


@pytest.mark.parametrize("v_max", [0.4, 0.8, 1.2])
def test_swing_amplitudes_of_the_three_speed_patterns(quick_run, v_max):
    """Acceleration / deceleration-phase swing maxima within 2 % of the rigid-support linear pendulum (the beam's
    vertical motion and the nonlinearity change them by < 0.5 %), and the paper's numbers once its units slip
    (values 10x the angle in rad) is undone, to the two digits it quotes."""
    d = quick_run[1]["fig05_06"][f"v={v_max}"]
    t = np.linspace(0.0, 80.0, 400001)
    th, (t1, t2, t3) = _rigid_linear_pendulum(v_max, 5.0, 2.25, 26.25, 5.7, t)
    acc_ref = np.abs(th[t <= t1]).max()
    dec_ref = np.abs(th[(t >= t2) & (t <= t3)]).max()
    assert acc_ref == pytest.approx(2 * v_max / 5.0 / G, rel=1e-4)   # ramp (5 s) longer than half a period
    assert d["accel_phase_max_rad"] == pytest.approx(acc_ref, rel=0.02)
    assert d["decel_phase_max_rad"] == pytest.approx(dec_ref, rel=0.02)
    paper_acc, paper_dec = {0.4: (0.17, 0.18), 0.8: (0.32, 0.38), 1.2: (0.49, 0.55)}[v_max]
    assert 10 * d["accel_phase_max_rad"] == pytest.approx(paper_acc, abs=0.011)
    assert 10 * d["decel_phase_max_rad"] == pytest.approx(paper_dec, abs=0.016)
    if v_max == 1.2:  # the paper's degrees: 2.75 and 3.15
        assert d["accel_phase_max_deg"] == pytest.approx(2.75, abs=0.08)
        assert d["decel_phase_max_deg"] == pytest.approx(3.15, abs=0.08)


def test_swing_period_is_4_79_s_and_the_four_rope_periods(quick_run):
    numbers = quick_run[1]
    period = numbers["fig05_06"]["v=1.2"]["cruise_period_s"]
    assert period == pytest.approx(2 * math.pi * math.sqrt(5.7 / G), rel=2e-3)
    assert period == pytest.approx(4.7894, rel=2e-3)
    for T in (4.79, 5.35, 6.18, 7.57):     # §4.2.2; rope lengths chosen as g T^2 / 4 pi^2
        d = numbers["fig09_10"][f"T={T}"]
        assert d["rope_length_m"] == pytest.approx(G * T**2 / (4 * math.pi**2), rel=1e-3)
        assert d["cruise_period_s"] == pytest.approx(T, rel=3e-3)


def test_moving_force_closed_form_reaches_the_static_influence_line():
    """studies.moving_force_midspan at a crawl equals P x (3 l^2 - 4 x^2) / 48 E I (load left of midspan)."""
    p = CraneParams(beam_length=10.0, beam_area=9.0024e-4, beam_inertia=1.04e-6, youngs_modulus=2.068e11,
                    n_modes=31, cabin_mass=0.0)
    v = 0.01
    t = np.linspace(0.0, 0.5 * p.beam_length / v, 50)
    x = v * t
    w = studies.moving_force_midspan(p, 1000.0, v, t)
    exact = 1000.0 * x * (3 * p.beam_length**2 - 4 * x**2) / (48 * p.bending_stiffness)
    assert np.abs(w - exact).max() < 2e-3 * exact.max()


def test_moving_mass_against_the_closed_form_moving_force(quick_run):
    """§4.1.1: 70 kg at 3.34 m/s on a 70.4 kg beam.  The mass is not light (ratio 0.99), so its inertia lowers the
    peak a little (< 2 %) and shifts the oscillation (history difference < 15 % of the peak); a 1000x lighter mass
    follows the moving-force solution to < 0.5 %."""
    d = quick_run[1]["fig02"]
    assert d["mass_ratio_moving_over_beam"] == pytest.approx(70.0 / (7820 * 9.0024e-4 * 10.0), rel=1e-3)
    heavy, light = d["mass_70kg"], d["mass_0.07kg"]
    assert 0.98 < heavy["peak_ratio_mass_over_force"] < 1.0
    assert heavy["max_history_difference_over_peak"] < 0.15
    assert light["peak_ratio_mass_over_force"] == pytest.approx(1.0, abs=2e-3)
    assert light["max_history_difference_over_peak"] < 5e-3
    # The peak is 1.05 x the static P l^3 / 48 E I (speed parameter alpha = 0.06).
    assert heavy["static_midspan_PL3_48EI_mm"] == pytest.approx(70 * G * 1000 / (48 * 2.068e11 * 1.04e-6) * 1e3,
                                                                rel=1e-3)
    assert 1.0 < heavy["peak_moving_force_mm"] / heavy["static_midspan_PL3_48EI_mm"] < 1.1


def test_static_deflection_scales_linearly_with_trolley_mass(quick_run):
    """Fig. 7: from static equilibrium the peak midspan deflection is the static one (the dynamic part at these
    speeds is < 0.5 %), linear in m_c with slope load_share g l^3 / 48 E I per kg."""
    d = quick_run[1]["fig07"]
    p = CraneParams()
    slope = p.load_share * G * p.beam_length**3 / (48 * p.bending_stiffness)   # m per kg
    assert d["linear_fit_peak"]["slope_mm_per_t"] == pytest.approx(slope * 1e6, rel=5e-3)
    assert d["linear_fit_peak"]["max_rel_deviation"] < 1e-3
    for mc in (10e3, 20e3, 30e3):
        row = d[f"mc={mc:g}"]
        assert row["max_midspan_ours_mm"] == pytest.approx(row["static_midspan_at_midspan_mm"], rel=5e-3)


def test_paper_claims_that_its_equations_cannot_produce(quick_run):
    """Fig. 13 (beam amplitude falling with k_d) and §4.4 (nonlinear 5.9 % larger): neither this model nor the
    paper's own formulation moves by more than 0.1 %."""
    n = quick_run[1]
    assert n["fig13_17"]["beam_peak_spread_ours_rel"] < 1e-3
    assert n["fig13_17"]["beam_peak_spread_paper_rel"] < 1e-3
    for var in ("ours", "zero", "paper"):
        assert abs(n["fig18_19"][var]["beam_increase_pct"]) < 0.1
        assert abs(n["fig18_19"][var]["cabin_increase_pct"]) < 0.1


def test_paper_formulation_equals_the_core_where_they_coincide():
    """No cabin, the correct damping (damping_factor 1) and the same start: eqs. (13)-(14) are the core's."""
    p = CraneParams(cabin_mass=0.0, n_modes=3)
    prof = TrapezoidalProfile(2.25, 26.25, 1.2, 5.0)
    for start in ("static", "zero"):
        a = simulate(p, prof, 8.0, 2e-3, initial_state=start)
        b = paper_simulate(p, prof, 8.0, 2e-3, initial_state=start, damping_factor=1.0)
        assert np.abs(a.midspan_deflection - b.midspan_deflection).max() < 1e-9 * np.abs(a.midspan_deflection).max()
        assert np.abs(a.swing_angle - b.swing_angle).max() < 1e-9


def test_paper_cabin_is_a_fixed_base_oscillator():
    """Eq. (15): s = z_d - w(x_d) obeys m_d s'' + c_d s' + k_d s = m_d g whatever the beam does: from the zero start
    its peak is the damped step response, (m_d g / k_d)(1 + exp(-zeta pi / sqrt(1 - zeta^2)))."""
    p = CraneParams(cabin_stiffness=1e7, n_modes=3)
    r = paper_simulate(p, ConstantSpeedProfile(2.25, 0.5), 2.0, 2e-4)
    zeta = p.cabin_damping / (2 * math.sqrt(p.cabin_stiffness * p.cabin_mass))
    peak = p.cabin_mass * G / p.cabin_stiffness * (1 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)))
    assert r.cabin_relative_displacement.max() == pytest.approx(peak, rel=2e-3)


def test_select_by_name_or_figure_number():
    assert [s.name for s in studies.select(["6", "fig13", "fig05_06"])] == ["fig05_06", "fig13_17"]
    with pytest.raises(SystemExit):
        studies.select(["fig99"])


def _git_status(root):
    return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=root, capture_output=True,
                          text=True, check=True).stdout


def test_quick_run_from_the_repository_root_leaves_the_work_tree_alone():
    """No --out: a fresh scratch folder (path printed); docs/figures and docs/paper-comparison.md untouched."""
    root = Path(__file__).resolve().parents[1]
    before = _git_status(root)
    res = subprocess.run([sys.executable, "-m", "crane_env.studies", "--quick", "--only", "fig04", "--jobs", "1",
                          "--no-progress"], cwd=root, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "MPLBACKEND": "Agg"})
    assert res.returncode == 0, res.stderr
    assert _git_status(root) == before
    folder = Path(res.stdout.split("output folder ", 1)[1].splitlines()[0])
    assert root not in folder.resolve().parents
    assert (folder / "fig04_speed_patterns.png").is_file() and (folder / "comparison_table.md").is_file()


def test_update_docs_rewrites_only_the_generated_blocks(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text("intro\n<!-- BEGIN GENERATED: figures -->\nold\n<!-- END GENERATED: figures -->\noutro\n")
    out = tmp_path / "figs"
    assert studies.main(["--quick", "--only", "fig04", "--jobs", "1", "--no-progress", "--out", str(out),
                         "--update-docs", str(doc)]) == 0
    text = doc.read_text()
    assert text.startswith("intro\n") and text.endswith("outro\n") and "old" not in text
    assert "![fig04_speed_patterns.png](figures/fig04_speed_patterns.png)" in text
    assert not (out / "comparison_table.md").exists()


def test_render_tables_leaves_out_the_blocks_of_studies_not_run(quick_run):
    """One function per table: each block appears only with the studies it needs, and the full set is what the
    run wrote to comparison_table.md."""
    out, numbers = quick_run
    assert render_tables({}) == {}
    assert list(render_tables({"statics": numbers["statics"]})) == ["statics"]
    assert list(render_tables({"fig13_17": numbers["fig13_17"]})) == ["comparison", "details", "cabin_convergence"]
    speed = render_tables({"fig05_06": numbers["fig05_06"]})
    assert list(speed) == ["comparison", "start_condition"]
    assert len(speed["comparison"].splitlines()) == 2 + 5            # header, rule, five rows of Figs. 5-6
    assert len(speed["start_condition"].splitlines()) == 2 + 3       # three speeds, no damping rows without fig14
    with_damping = render_tables({"fig05_06": numbers["fig05_06"], "fig14": numbers["fig14"]})
    assert len(with_damping["start_condition"].splitlines()) == 2 + 3 + 2
    text = (out / "comparison_table.md").read_text()
    for name, body in render_tables(numbers).items():
        assert f"## {name}\n\n{body}\n" in text, name


def test_serial_run_gives_the_numbers_of_the_pool(quick_run, tmp_path):
    """--jobs 1 (in this process) and the process pool run the same cases and assemble the same numbers."""
    numbers = studies.run_studies(studies.select(["fig02"]), tmp_path, quick=True, jobs=1, progress=False)
    assert numbers["fig02"] == quick_run[1]["fig02"]
    assert numbers["_meta"]["figures"] == ["fig02_moving_mass.png"]


def test_without_tqdm_the_bar_is_a_silent_stand_in(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "tqdm", None)   # import tqdm now raises ImportError
    assert isinstance(runner._progress_bar(3, True), runner.NoBar)
    numbers = studies.run_studies(studies.select(["fig04"]), tmp_path, quick=True, jobs=1, progress=True)
    assert numbers["_meta"]["figures"] == ["fig04_speed_patterns.png"]
    assert capsys.readouterr().err == ""


def test_the_package_facade_names_what_scripts_use():
    """tests and benchmarks/bench_studies.py import these from crane_env.studies."""
    for name in ("Study", "main", "moving_force_midspan", "run_studies", "select", "warm_up"):
        assert callable(getattr(studies, name)), name
    assert [s.name for s in studies.select(None)] == list(STUDIES)


def test_studies_modules_and_functions_stay_small():
    """Issue 9: the studies are split by concern; no module over ~500 lines, no function over 60."""
    folder = Path(studies.__file__).resolve().parent
    for path in folder.glob("*.py"):
        text = path.read_text()
        assert len(text.splitlines()) <= 550, path.name
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                assert node.end_lineno - node.lineno < 60, (path.name, node.name)
