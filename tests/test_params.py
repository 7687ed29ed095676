"""CraneParams: validation of every field (the message names the field and the allowed range), derived values as
properties, modal values against the beam formulas, and the packed() layout the kernels read."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from crane_env import CraneParams
from crane_env.physics.params import (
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
    packed_size,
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
    ("trolley_mass", -1.0, "[0, inf)"),
    ("payload_mass", -1e-9, "[0, inf)"),
    ("cabin_mass", -5.0, "[0, inf)"),
    ("beam_length", 0.0, "(0, inf)"),
    ("beam_length", -3.0, "(0, inf)"),
    ("beam_density", 0.0, "(0, inf)"),
    ("beam_area", -0.1, "(0, inf)"),
    ("beam_inertia", 0.0, "(0, inf)"),
    ("youngs_modulus", -2e11, "(0, inf)"),
    ("rope_length", 0.0, "(0, inf)"),
    ("rope_length", -5.7, "(0, inf)"),
    ("damping_ratio", -0.01, "[0, 1)"),
    ("damping_ratio", 1.0, "[0, 1)"),
    ("gravity", 0.0, "(0, inf)"),
    ("cabin_stiffness", -1.0, "[0, inf)"),
    ("cabin_damping", -1.0, "[0, inf)"),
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
