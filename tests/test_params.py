"""CraneParams: validation of every field (the message names the field and the allowed range), derived values as
properties, modal values against the beam formulas, and the packed() layout the kernels read."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import re

import numpy as np
import pytest

from crane_env import CraneParams
from crane_env.physics import params as params_module
from crane_env.physics.equations import midspan_shape, static_state
from crane_env.physics.params import (
    PACKED,
    P_CABIN,
    P_CD,
    P_G,
    P_HEADER,
    P_KD,
    P_LB,
    P_MODAL_MASS,
    P_NMODES,
    P_NONLINEAR,
    P_PAYLOAD,
    P_ROPE,
    P_TROLLEY,
    P_XD,
    PACKED_FIELDS,
    check_time_step,
    packed_size,
    quasi_static_midspan,
    static_modal_coordinate,
)

NAN, INF = float("nan"), float("inf")


def test_defaults_are_table_1():
    p = CraneParams()
    assert (p.trolley_mass, p.payload_mass, p.cabin_mass) == (20000.0, 20000.0, 2000.0)
    assert (p.beam_length, p.beam_density, p.beam_area, p.beam_inertia) == (28.5, 7820.0, 0.128, 0.0093)
    assert (p.youngs_modulus, p.rope_length, p.damping_ratio, p.gravity) == (2.06e11, 5.7, 0.001, 9.81)
    assert (p.cabin_stiffness, p.cabin_damping, p.cabin_position) == (1e8, 1e5, 5.0)
    assert (p.n_modes, p.load_share, p.nonlinear) == (5, 0.5, True)


# (field, bad value, text that must appear in the message: the allowed range)
RANGE_CASES = [
    ("trolley_mass", -1.0, "[0, 1e+06] kg"),
    ("trolley_mass", 1.1e6, "[0, 1e+06] kg"),
    ("payload_mass", -1e-9, "[0, 1e+06] kg"),
    ("payload_mass", 1e12, "[0, 1e+06] kg"),  # a 1e12 kg payload is not a crane's
    ("cabin_mass", -5.0, "[0, 1e+06] kg"),
    ("cabin_mass", 2e6, "[0, 1e+06] kg"),
    ("beam_length", 0.0, "[1, 200] m"),
    ("beam_length", -3.0, "[1, 200] m"),
    ("beam_length", 250.0, "[1, 200] m"),
    ("beam_density", 0.0, "[100, 30000] kg/m^3"),
    ("beam_density", 5e4, "[100, 30000] kg/m^3"),
    ("beam_area", -0.1, "[1e-05, 10] m^2"),
    ("beam_area", 20.0, "[1e-05, 10] m^2"),
    ("beam_inertia", 0.0, "[1e-09, 10] m^4"),
    ("beam_inertia", 11.0, "[1e-09, 10] m^4"),
    ("youngs_modulus", -2e11, "[1e+08, 1e+15] Pa"),
    ("youngs_modulus", 1e16, "[1e+08, 1e+15] Pa"),
    ("rope_length", 0.0, "[0.1, 100] m"),
    ("rope_length", -5.7, "[0.1, 100] m"),
    ("rope_length", 0.05, "[0.1, 100] m"),
    ("rope_length", 1e6, "[0.1, 100] m"),  # a 1e6 m rope neither
    ("damping_ratio", -0.01, "[0, 1)"),
    ("damping_ratio", 1.0, "[0, 1)"),
    ("gravity", 0.0, "[1, 30] m/s^2"),
    ("gravity", 100.0, "[1, 30] m/s^2"),
    ("cabin_stiffness", -1.0, "[0, 1e+12] N/m"),
    ("cabin_stiffness", 1e13, "[0, 1e+12] N/m"),
    ("cabin_damping", -1.0, "[0, 1e+10] N s/m"),
    ("cabin_damping", 1e11, "[0, 1e+10] N s/m"),
    ("cabin_position", -0.5, "[0, 28.5]"),
    ("cabin_position", 28.6, "[0, 28.5]"),
    ("load_share", 0.0, "(0, 1]"),
    ("load_share", 1.01, "(0, 1]"),
    ("load_share", -0.5, "(0, 1]"),
]


@pytest.mark.parametrize("field, value, allowed", RANGE_CASES)
def test_out_of_range_raises_naming_field_and_range(field, value, allowed):
    with pytest.raises(ValueError) as exc:
        CraneParams(**{field: value})
    msg = str(exc.value)
    assert f"CraneParams.{field}" in msg and allowed in msg, msg


FLOAT_FIELDS = ["trolley_mass", "payload_mass", "cabin_mass", "beam_length", "beam_density", "beam_area",
                "beam_inertia", "youngs_modulus", "rope_length", "damping_ratio", "gravity", "cabin_stiffness",
                "cabin_damping", "cabin_position", "load_share"]
ALLOWED = {name: allowed for name, _, allowed in RANGE_CASES}


@pytest.mark.parametrize("field", FLOAT_FIELDS)
def test_non_finite_values_raise_naming_field_and_range(field):
    for value in (NAN, INF, -INF):
        with pytest.raises(ValueError) as exc:
            CraneParams(**{field: value})
        msg = str(exc.value)
        assert f"CraneParams.{field}" in msg, msg
        assert "finite" in msg, msg
        assert ALLOWED[field] in msg, f"the message should state the allowed range {ALLOWED[field]}: {msg!r}"


@pytest.mark.parametrize("value", [0, -1, 2.5, 1e-3, "3", True, NAN, INF])
def test_n_modes_must_be_an_integer_at_least_one(value):
    with pytest.raises(ValueError) as exc:
        CraneParams(n_modes=value)
    msg = str(exc.value)
    assert "CraneParams.n_modes" in msg and ">= 1" in msg, msg


def test_n_modes_integral_float_is_accepted_as_int():
    p = CraneParams(n_modes=7.0)
    assert p.n_modes == 7 and isinstance(p.n_modes, int)


@pytest.mark.parametrize("field", ["trolley_mass", "rope_length", "cabin_position"])
def test_non_numbers_are_rejected(field):
    with pytest.raises((TypeError, ValueError), match=field):
        CraneParams(**{field: "5"})


def test_nonlinear_must_be_a_bool():
    for bad in (1, 0.0, "yes", None):
        with pytest.raises(ValueError, match="CraneParams.nonlinear"):
            CraneParams(nonlinear=bad)
    assert CraneParams(nonlinear=np.bool_(False)).nonlinear is not True


def test_cabin_with_mass_needs_a_spring():
    with pytest.raises(ValueError, match="CraneParams.cabin_stiffness.*> 0"):
        CraneParams(cabin_stiffness=0.0)
    # without a cabin, no spring is fine
    p = CraneParams(cabin_mass=0.0, cabin_stiffness=0.0, cabin_damping=0.0)
    assert p.cabin_frequency == 0.0


def test_boundary_values_are_valid():
    CraneParams(trolley_mass=0.0, payload_mass=0.0, cabin_mass=0.0)
    CraneParams(trolley_mass=1e6, payload_mass=1e6, cabin_mass=1e6)
    CraneParams(rope_length=0.1)
    CraneParams(rope_length=100.0, beam_length=200.0, gravity=1.0)
    CraneParams(youngs_modulus=1e15, cabin_stiffness=1e12, cabin_damping=1e10)
    CraneParams(cabin_position=0.0)
    CraneParams(cabin_position=28.5)
    CraneParams(damping_ratio=0.0, cabin_damping=0.0)
    CraneParams(load_share=1.0)
    CraneParams(n_modes=1)


def test_replace_validates():
    p = CraneParams()
    with pytest.raises(ValueError, match="rope_length"):
        p.replace(rope_length=-1.0)
    with pytest.raises(ValueError, match="cabin_position"):
        p.replace(beam_length=4.0)  # the cabin at 5 m now lies outside the 4-m beam
    assert p.replace(rope_length=3.0).rope_length == 3.0
    assert p.rope_length == 5.7  # frozen: the original is unchanged
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.rope_length = 3.0  # type: ignore[misc]


def test_field_docstrings_state_the_checked_ranges():
    # the range each field's docstring states is the range __post_init__ checks (parsed from the source)
    tree = ast.parse(inspect.getsource(params_module.CraneParams))
    body = tree.body[0].body
    docs = {node.target.id: body[k + 1].value.value for k, node in enumerate(body[:-1])
            if isinstance(node, ast.AnnAssign) and isinstance(body[k + 1], ast.Expr)}
    for name, (low, high, low_open, high_open, _unit) in params_module._RANGES.items():
        found = re.search(r"in ([\[(])([-+.\de]+), ([-+.\de]+)([\])])", docs[name])
        assert found, f"{name}: {docs[name]!r} states no range"
        assert (found[1] == "(", float(found[2]), float(found[3]), found[4] == ")") == (low_open, low, high,
                                                                                         high_open), name


def test_time_step_must_resolve_the_swing_and_the_first_beam_mode():
    p = CraneParams()
    periods = p.resolved_periods
    assert periods["swing period 2 pi sqrt(l_p/g)"] == pytest.approx(4.789, abs=1e-3)
    assert periods["first beam mode period 2 pi/omega_1"] == pytest.approx(0.3738, abs=1e-4)
    assert p.max_time_step == pytest.approx(0.03738, abs=1e-5)
    for dt in (0.02, 1e-3, p.max_time_step):  # the env's and simulate's defaults, and the bound itself
        assert check_time_step("x", "dt", dt, p) == dt
    with pytest.raises(ValueError, match=r"simulate\.dt = 5\.0 is outside the allowed range \(0, 0\.0373769\] s: "
                                         r"it does not resolve the swing period .* = 4\.789 s"):
        check_time_step("simulate", "dt", 5.0, p)
    with pytest.raises(ValueError, match="unconditionally stable"):
        check_time_step("simulate", "dt", 1.01 * p.max_time_step, p)
    stiff = p.replace(youngs_modulus=100 * p.youngs_modulus)  # omega_1 x 10: T_1 = 37 ms
    with pytest.raises(ValueError, match=r"Env\.physics_dt = 0\.02 .*\(0, 0\.00373769\] s: it does not resolve "
                                         r"the first beam mode period 2 pi/omega_1 = 0\.03738 s \("):
        check_time_step("Env", "physics_dt", 0.02, stiff)
    short = p.replace(rope_length=0.1, youngs_modulus=0.1 * p.youngs_modulus)  # T = 0.63 s < T_1 = 1.18 s
    assert short.max_time_step == pytest.approx(0.1 * short.swing_period)
    with pytest.raises(ValueError, match=r"does not resolve the swing period 2 pi sqrt\(l_p/g\) = 0\.6344 s \("):
        check_time_step("Env", "physics_dt", 0.07, short)
    for bad in (0.0, -0.01, float("nan"), "0.01"):
        with pytest.raises(ValueError, match=r"Env\.physics_dt .* \(0, inf\) s"):
            check_time_step("Env", "physics_dt", bad, p)


# ------------------------------------------------------------------------------------------------------------
# Derived values
# ------------------------------------------------------------------------------------------------------------
DERIVED = ["beam_mass_per_length", "beam_mass", "bending_stiffness", "modal_mass", "modal_stiffness",
           "modal_frequencies", "modal_damping", "swing_period", "swing_frequency", "cabin_frequency",
           "girder_trolley_mass", "girder_payload_mass"]


def test_derived_values_are_properties_not_fields():
    names = {f.name for f in dataclasses.fields(CraneParams)}
    for d in DERIVED:
        assert d not in names
        assert isinstance(getattr(CraneParams, d), property), d


def test_derived_values_follow_base_fields():
    p = CraneParams()
    q = p.replace(beam_density=2 * p.beam_density, rope_length=4 * p.rope_length, load_share=1.0,
                  youngs_modulus=4 * p.youngs_modulus)
    assert q.beam_mass_per_length == pytest.approx(2 * p.beam_mass_per_length)
    assert q.modal_mass == pytest.approx(2 * p.modal_mass)
    assert q.swing_period == pytest.approx(2 * p.swing_period)
    assert q.girder_trolley_mass == pytest.approx(2 * p.girder_trolley_mass)
    # omega ~ sqrt(E / rho): x sqrt(4 / 2)
    np.testing.assert_allclose(q.modal_frequencies, math.sqrt(2) * p.modal_frequencies, rtol=1e-14)
    np.testing.assert_allclose(q.modal_stiffness, 4 * p.modal_stiffness, rtol=1e-14)
    assert len(p.replace(n_modes=9).modal_frequencies) == 9


def test_modal_values_match_beam_formulas():
    p = CraneParams(n_modes=6)
    i = np.arange(1, 7)
    m_b = 7820.0 * 0.128
    ei = 2.06e11 * 0.0093
    omega = (i * math.pi / 28.5) ** 2 * math.sqrt(ei / m_b)
    np.testing.assert_allclose(p.modal_frequencies, omega, rtol=1e-14)
    assert p.modal_frequencies[0] == pytest.approx(16.81, abs=0.01)  # rad/s: f_1 = 2.68 Hz
    assert p.modal_mass == pytest.approx(m_b * 28.5 / 2)
    # stiffness and mass are consistent with the frequency, damping gives ratio xi: C = 2 xi omega M
    np.testing.assert_allclose(np.sqrt(p.modal_stiffness / p.modal_mass), omega, rtol=1e-13)
    np.testing.assert_allclose(p.modal_damping / (2 * omega * p.modal_mass), 0.001, rtol=1e-13)
    assert p.swing_period == pytest.approx(2 * math.pi * math.sqrt(5.7 / 9.81))
    assert p.cabin_frequency == pytest.approx(math.sqrt(1e8 / 2000.0))


def test_static_midspan_deflection_property_matches_beam_theory():
    p = CraneParams(cabin_mass=0.0, n_modes=51)
    load = 0.5 * 40000.0 * 9.81
    exact = load * 28.5**3 / (48 * 2.06e11 * 0.0093)
    assert p.static_midspan_deflection() == pytest.approx(exact, rel=3e-6)  # truncation at N = 51: -1.2e-6
    # load at the quarter point: midspan deflection P a (3 l^2 - 4 a^2) / (48 E I), a = l / 4
    a = 28.5 / 4
    assert p.static_midspan_deflection(a) == pytest.approx(load * a * (3 * 28.5**2 - 4 * a**2) / (48 * 2.06e11 *
                                                                                                  0.0093), rel=3e-6)


# ------------------------------------------------------------------------------------------------------------
# packed()
# ------------------------------------------------------------------------------------------------------------
def test_packed_layout():
    p = CraneParams(n_modes=4, trolley_mass=12000.0, payload_mass=8000.0, load_share=0.25, cabin_position=7.0,
                    nonlinear=False)
    pk = p.packed()
    assert pk.dtype == np.float64 and pk.shape == (packed_size(4),) == (P_HEADER + 12,)
    assert len(PACKED_FIELDS) == P_HEADER + 3
    assert pk[P_TROLLEY] == 0.25 * 12000.0 and pk[P_PAYLOAD] == 0.25 * 8000.0
    assert pk[P_CABIN] == 2000.0  # the cabin acts with its whole mass
    assert (pk[P_ROPE], pk[P_G], pk[P_KD], pk[P_CD], pk[P_XD], pk[P_LB]) == (5.7, 9.81, 1e8, 1e5, 7.0, 28.5)
    assert pk[P_MODAL_MASS] == pytest.approx(7820.0 * 0.128 * 28.5 / 2)
    assert pk[P_NONLINEAR] == 0.0 and p.replace(nonlinear=True).packed()[P_NONLINEAR] == 1.0
    assert pk[P_NMODES] == 4
    i = np.arange(1, 5)
    k = i * math.pi / 28.5
    np.testing.assert_allclose(pk[P_HEADER:P_HEADER + 4], 2.06e11 * 0.0093 * k**4 * 28.5 / 2, rtol=1e-14)
    np.testing.assert_allclose(pk[P_HEADER + 4:P_HEADER + 8],
                               2 * 0.001 * k**2 * math.sqrt(2.06e11 * 0.0093 / (7820 * 0.128)) * 7820 * 0.128 * 14.25,
                               rtol=1e-13)
    np.testing.assert_allclose(pk[P_HEADER + 8:P_HEADER + 12], np.sin(k * 7.0), rtol=1e-14)
    assert np.all(np.isfinite(pk))
    # a fresh array each call (the kernels may not alias a cached vector across cranes)
    assert p.packed() is not pk
    # the P_* constants and PACKED_FIELDS follow from the one Layout
    assert PACKED.size == P_HEADER and PACKED.row_size(4) == packed_size(4)
    assert PACKED_FIELDS == (*PACKED.names, "modal_stiffness[N]", "modal_damping[N]", "cabin_mode_shape[N]")
    for name, index in (("girder_trolley_mass", P_TROLLEY), ("cabin_position", P_XD), ("n_modes", P_NMODES)):
        assert PACKED.index(name) == index and pk[index] == pytest.approx(float(getattr(p, name)))


def test_quasi_static_midspan_is_the_static_state_at_midspan():
    # one implementation: CraneParams.static_midspan_deflection, the compiled quasi_static_midspan (the env's
    # reference for the dynamic deflection) and static_state (the simulations' start) agree
    p = CraneParams(n_modes=7, cabin_position=9.0)
    pk = p.packed()
    xs = np.array([0.0, 2.25, 9.0, 14.25, 26.25, 28.5])
    y, dy = np.zeros(p.n_modes + 2), np.ones(p.n_modes + 2)
    shape = midspan_shape(p.n_modes)
    w = p.static_midspan_deflection(xs)
    assert w.shape == xs.shape
    for x, wk in zip(xs, w):
        phi = np.sin(p.mode_numbers * math.pi * x / p.beam_length)
        static_state(pk, x, 0.0, y, dy)
        assert quasi_static_midspan(pk, p.n_modes, phi) == wk == p.static_midspan_deflection(x)
        assert shape @ y[:p.n_modes] == pytest.approx(wk, rel=1e-14)
        assert static_modal_coordinate(pk, p.n_modes, 0, phi[0]) == y[0] and not dy.any()
    assert isinstance(p.static_midspan_deflection(14.25), float)
    assert p.static_midspan_deflection() == p.static_midspan_deflection(14.25)
    # the cabin's weight alone, with no trolley or payload mass: sum_i sin(i pi / 2) m_d g d_i / K_i
    q = p.replace(trolley_mass=0.0, payload_mass=0.0)
    i = q.mode_numbers
    expect = np.sum(np.sin(i * math.pi / 2) * q.cabin_mass * q.gravity * np.sin(i * math.pi * 9.0 / 28.5)
                    / q.modal_stiffness)
    assert q.static_midspan_deflection(3.0) == pytest.approx(expect, rel=1e-13)
