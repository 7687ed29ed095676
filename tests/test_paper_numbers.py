"""The paper's reported numbers (§4.2) against our simulation of its Table 1 (tools/paper_numbers.py computes
and prints them; docs/model.md discusses them).

Tolerances for the swing angles, after the units fix (the paper's "0.17 rad" is 0.017 rad):
* acceleration phase, 1e-3 rad: the peak is fixed by the physics (twice the quasi-static angle atan(a/g), the
  payload starting from rest); the paper gives two digits of a value ten times too large, i.e. +-5e-4 rad
  after the fix, and its 0.4 m/s value (0.017) is 7e-4 rad above 2 atan(a/g) = 0.0163, so the tolerance is
  one unit of the paper's last digit.
* deceleration phase, 2e-3 rad: the peak there also depends on the phase of the residual swing carried through
  the cruise, whose amplitude is 2 atan(a/g) |sin(pi T_a / T)| = 0.0022 rad at 0.4 m/s; any small difference in
  the cruise duration or the period moves the peak within +-that amplitude.  The tolerance is two units of the
  paper's last digit, below that band.
"""

import math

import pytest

from crane_env import CraneParams

from crane_env.studies import paper_numbers as pn

ACCEL_TOL = 1e-3
DECEL_TOL = 2e-3


@pytest.fixture(scope="module")
def swings():
    return {v: pn.swing_amplitudes(v) for v in (0.4, 0.8, 1.2)}


@pytest.mark.parametrize("v", [0.4, 0.8, 1.2])
def test_swing_amplitudes_match_the_paper_after_its_units_fix(swings, v):
    ours = swings[v]
    paper_acc, paper_dec = pn.PAPER["swing_rad"][v]
    assert abs(ours["accel"] - paper_acc / 10) <= ACCEL_TOL
    assert abs(ours["decel"] - paper_dec / 10) <= DECEL_TOL
    # read literally (rad) the paper is ten times too large: the ratio is the units slip, not a model error
    assert 9.5 < paper_acc / ours["accel"] < 11.0
    assert 9.5 < paper_dec / ours["decel"] < 11.0
    # the acceleration-phase peak is twice the quasi-static angle (payload starting from rest, T/2 < 5 s)
    assert ours["accel"] == pytest.approx(2 * ours["quasi_static"], rel=2e-3)


def test_swing_in_degrees_matches_the_paper_text(swings):
    """§4.2.1: 2.75 deg (acceleration) and 3.15 deg (deceleration) at 1.2 m/s; these are the values the 'rad'
    figures mislabel (0.049 rad = 2.8 deg, 0.055 rad = 3.15 deg)."""
    assert math.degrees(swings[1.2]["accel"]) == pytest.approx(pn.PAPER["swing_deg"]["accel"], abs=0.1)
    assert math.degrees(swings[1.2]["decel"]) == pytest.approx(pn.PAPER["swing_deg"]["decel"], abs=0.1)
    assert math.degrees(pn.PAPER["swing_rad"][1.2][0] / 10) == pytest.approx(2.75, abs=0.1)


def test_swing_period_is_the_papers_4_7894_s():
    per = pn.swing_periods()
    assert per["formula"] == pytest.approx(pn.PAPER["swing_period_s"], abs=5e-5)
    # measured from the zero crossings of the cruise phase of the 1.2 m/s move and of a free swing
    assert per["cruise_phase"] == pytest.approx(pn.PAPER["swing_period_s"], abs=2e-3)
    assert per["free_0.05rad"] == pytest.approx(per["free_0.05rad_theory"], abs=5e-4)


def test_papers_beam_deflections_cannot_follow_from_its_table1():
    """§4.2.1 reports 3.7-3.9 mm; half of trolley + payload at midspan of Table 1's beam deflects it by
    P l^3 / 48 EI = 49.4 mm, and our simulated peaks (from equilibrium or from the paper's all-zero start)
    are larger still: more than ten times the paper's value."""
    s = pn.static_numbers()
    assert s["half_load_mm"] == pytest.approx(49.39, abs=0.01)
    assert s["modal_N5_mm"] == pytest.approx(s["half_plus_cabin_mm"], rel=2e-3)
    paper_max = max(pn.PAPER["deflection_by_speed_mm"].values())
    assert s["half_load_mm"] > 10 * paper_max
    for st in ("static", "zero"):
        assert pn.peak_mm(CraneParams(), 1.2, st) > 10 * paper_max
    # the trolley-mass study (2.7/3.6/4.4 mm for 10/20/30 t) scales like Table 1 with one common factor > 10
    slope_paper, icpt_paper = pn.fit_line([10, 20, 30], list(pn.PAPER["deflection_by_trolley_mass_mm"].values()))
    tr = {m: pn.peak_mm(CraneParams(trolley_mass=m), 1.2, "static") for m in (10e3, 20e3, 30e3)}
    slope, icpt = pn.fit_line([10, 20, 30], [tr[m] for m in (10e3, 20e3, 30e3)])
    assert slope / slope_paper > 10 and icpt / icpt_paper > 10
    assert slope / slope_paper == pytest.approx(icpt / icpt_paper, rel=0.02)


def test_the_papers_all_zero_start_differs_from_equilibrium():
    """The sudden load of the paper's all-zero start: a larger peak deflection, and the cabin acceleration is g
    at t = 0 and stays orders of magnitude above the equilibrium start's while the beam rings."""
    r_static = pn.run(CraneParams(), 1.2, "static")
    r_zero = pn.run(CraneParams(), 1.2, "zero")
    assert r_zero.midspan_deflection.max() > 1.15 * r_static.midspan_deflection.max()
    late = r_zero.t >= 5.0
    assert abs(r_zero.cabin_acceleration).max() == pytest.approx(9.81, rel=1e-6)
    assert abs(r_zero.cabin_acceleration[late]).max() > 100 * abs(r_static.cabin_acceleration).max()


def test_reconstruction_with_I_0128_reproduces_section_4_2_but_not_4_4():
    """docs/model.md §13: I = 0.128 m^4 (Table 1's number for A), the cabin decoupled from the beam, the paper's
    doubled damping and its all-zero start reproduce the §4.2 speed and damping studies to within 3% (and the
    trolley-mass study from equilibrium), but the same I puts the §4.4 case an order of magnitude below the
    paper, which Table 1's own I reproduces there."""
    rec = pn.reconstruction()
    for v, paper in pn.PAPER["deflection_by_speed_mm"].items():
        assert rec[("speed", "zero")][v] == pytest.approx(paper, rel=0.03)
    for xi, paper in pn.PAPER["deflection_by_damping_mm"].items():
        assert rec[("damping", "zero")][xi] == pytest.approx(paper, rel=0.03)
    for m, paper in pn.PAPER["deflection_by_trolley_mass_mm"].items():
        assert rec[("trolley", "static")][m] == pytest.approx(paper, rel=0.03)
    lo, hi = pn.PAPER["deflection_linear_nonlinear_mm"]
    assert rec["sec4.4_zero_mm"] < lo / 10
    p44 = CraneParams(trolley_mass=2000.0, payload_mass=2000.0, cabin_stiffness=1e7)
    assert lo * 0.95 < pn.peak_mm(p44, 1.2, "zero") < hi * 1.05
