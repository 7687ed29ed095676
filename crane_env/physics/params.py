"""Physical parameters of the ladle crane (the paper's Table 1), as a frozen dataclass.

Every field is a base quantity in SI units with the paper's symbol in its docstring.  Derived values
(beam mass per length, modal masses, stiffnesses and frequencies, the swing period) are properties computed
from the base fields, so they can never go stale.  ``CraneParams.replace(**changes)`` returns a validated copy.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import checks
from ._jit import cached_njit
from .layout import Layout

__all__ = ["PACKED", "PACKED_FIELDS", "STEPS_PER_PERIOD", "CraneParams", "check_time_step", "packed_size",
           "quasi_static_midspan", "static_modal_coordinate"]

#: Fewest time steps per period of each motion in :attr:`CraneParams.resolved_periods`.
STEPS_PER_PERIOD = 10


@dataclass(frozen=True)
class CraneParams:
    """Parameters of the coupled beam / trolley / payload / cabin model (defaults: the paper's Table 1).

    All quantities are SI.  ``z`` points down.  The trolley and the payload act on the one modelled girder with
    the fraction ``load_share`` of their mass (the paper's §4.2 applies half of each to the girder on the
    cabin side); the cabin hangs from that girder with its whole mass.
    """

    trolley_mass: float = 20000.0
    """m_c [kg]: trolley mass, in [0, 1e6] (up to 1000 t)."""
    payload_mass: float = 20000.0
    """m_p [kg]: payload (ladle) mass, in [0, 1e6] (up to 1000 t; 0 removes the payload's load on the beam)."""
    cabin_mass: float = 2000.0
    """m_d [kg]: cabin mass, in [0, 1e6] (0 removes the cabin)."""
    beam_length: float = 28.5
    """l_b [m]: span of the simply supported main beam, in [1, 200]."""
    beam_density: float = 7820.0
    """rho [kg/m^3]: density of the beam material, in [100, 30000] (foams excluded, up to heavy metals)."""
    beam_area: float = 0.128
    """A [m^2]: cross-sectional area of the beam, in [1e-5, 10]."""
    beam_inertia: float = 0.0093
    """I [m^4]: second moment of area of the beam cross-section, in [1e-9, 10]."""
    youngs_modulus: float = 2.06e11
    """E [Pa]: Young's modulus of the beam, in [1e8, 1e15] (the top end, about 5000 times steel, stands for a
    near-rigid girder)."""
    rope_length: float = 5.7
    """l_p [m]: length of the rigid massless rope from trolley to payload, in [0.1, 100]."""
    damping_ratio: float = 0.001
    """xi [-]: modal damping ratio of every beam mode, in [0, 1)."""
    gravity: float = 9.81
    """g [m/s^2]: gravitational acceleration, in [1, 30] (the surface of any planet or moon a crane stands on)."""
    cabin_stiffness: float = 1e8
    """k_d [N/m]: stiffness of the cabin suspension, in [0, 1e12] (> 0 when the cabin has mass)."""
    cabin_damping: float = 1e5
    """c_d [N s/m]: damping of the cabin suspension, in [0, 1e10]."""
    cabin_position: float = 5.0
    """x_d [m]: position of the cabin along the beam, in [0, l_b]."""
    n_modes: int = 5
    """N [-]: number of sine modes of the beam (>= 1)."""
    load_share: float = 0.5
    """[-]: fraction of trolley and payload mass carried by the modelled girder, in (0, 1] (paper §4.2: 0.5)."""
    nonlinear: bool = True
    """If False, the payload swing is linearised and decoupled from the beam's vertical motion (paper §4.4)."""

    def __post_init__(self) -> None:
        for name, (low, high, low_open, high_open, unit) in _RANGES.items():
            object.__setattr__(self, name, checks.number("CraneParams", name, getattr(self, name), low=low,
                                                         high=high, low_open=low_open, high_open=high_open,
                                                         unit=unit))
        object.__setattr__(self, "cabin_position", checks.number(
            "CraneParams", "cabin_position", self.cabin_position, low=0.0, high=self.beam_length, unit="m"))
        object.__setattr__(self, "n_modes", checks.integer("CraneParams", "n_modes", self.n_modes, low=1))
        if self.cabin_mass > 0.0 and self.cabin_stiffness <= 0.0:
            raise ValueError(
                "CraneParams.cabin_stiffness must be > 0 N/m when cabin_mass > 0 (a cabin on no spring falls off "
                "the beam); set cabin_mass = 0 to remove the cabin"
            )
        if not isinstance(self.nonlinear, (bool, np.bool_)):
            raise ValueError(f"CraneParams.nonlinear must be True or False, got {self.nonlinear!r}")

    # ----------------------------------------------------------------------------------------------------------
    def replace(self, **changes) -> CraneParams:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @property
    def beam_mass_per_length(self) -> float:
        """m_b = rho A [kg/m]."""
        return self.beam_density * self.beam_area

    @property
    def beam_mass(self) -> float:
        """m_b l_b [kg]: mass of the whole girder."""
        return self.beam_mass_per_length * self.beam_length

    @property
    def bending_stiffness(self) -> float:
        """E I [N m^2]."""
        return self.youngs_modulus * self.beam_inertia

    @property
    def modal_mass(self) -> float:
        """m_b l_b / 2 [kg]: generalised mass of every sine mode."""
        return 0.5 * self.beam_mass

    @property
    def mode_numbers(self) -> np.ndarray:
        return np.arange(1, self.n_modes + 1, dtype=float)

    @property
    def modal_stiffness(self) -> np.ndarray:
        """K_i = E I (i pi / l_b)^4 l_b / 2 [N/m] for i = 1..N."""
        k = self.mode_numbers * math.pi / self.beam_length
        return self.bending_stiffness * k**4 * self.beam_length / 2.0

    @property
    def modal_frequencies(self) -> np.ndarray:
        """omega_i = (i pi / l_b)^2 sqrt(E I / m_b) [rad/s] (paper eq. 10)."""
        k = self.mode_numbers * math.pi / self.beam_length
        return k**2 * math.sqrt(self.bending_stiffness / self.beam_mass_per_length)

    @property
    def modal_damping(self) -> np.ndarray:
        """C_i = 2 xi omega_i (m_b l_b / 2) [N s/m]: bare mode i decays with damping ratio xi."""
        return 2.0 * self.damping_ratio * self.modal_frequencies * self.modal_mass

    @property
    def girder_trolley_mass(self) -> float:
        """load_share * m_c [kg]: trolley mass acting on the modelled girder."""
        return self.load_share * self.trolley_mass

    @property
    def girder_payload_mass(self) -> float:
        """load_share * m_p [kg]: payload mass acting on the modelled girder."""
        return self.load_share * self.payload_mass

    @property
    def swing_period(self) -> float:
        """2 pi sqrt(l_p / g) [s]: small-amplitude swing period on a rigid support."""
        return 2.0 * math.pi * math.sqrt(self.rope_length / self.gravity)

    @property
    def swing_frequency(self) -> float:
        """sqrt(g / l_p) [rad/s]."""
        return math.sqrt(self.gravity / self.rope_length)

    @property
    def resolved_periods(self) -> dict[str, float]:
        """The periods [s] of the motions the model is about, which a time step must resolve
        (:func:`check_time_step`): the payload swing 2 pi sqrt(l_p / g) and the first mode of the bare beam
        2 pi / omega_1 (the loaded beam's first mode is slower).  The cabin's suspension mode (36 Hz for Table 1) and
        the higher beam modes are not among them: the env's 0.02 s step does not resolve them, by design
        (Newmark stays stable and shifts their phases; docs/convergence.md says what that does to the cabin's
        acceleration)."""
        return {"swing period 2 pi sqrt(l_p/g)": self.swing_period,
                "first beam mode period 2 pi/omega_1": 2.0 * math.pi / float(self.modal_frequencies[0])}

    @property
    def max_time_step(self) -> float:
        """The largest time step [s] that resolves :attr:`resolved_periods` with ``STEPS_PER_PERIOD`` steps
        each (Table 1: 0.0374 s, from the 0.374 s first beam mode)."""
        return min(self.resolved_periods.values()) / STEPS_PER_PERIOD

    @property
    def cabin_frequency(self) -> float:
        """sqrt(k_d / m_d) [rad/s] of the cabin on a rigid beam (0 without a cabin)."""
        return math.sqrt(self.cabin_stiffness / self.cabin_mass) if self.cabin_mass > 0 else 0.0

    def static_midspan_deflection(self, trolley_position=None):
        """Static midspan deflection [m, down] of the modal model under the loads, with the trolley at
        ``trolley_position`` [m] (default midspan; a float, or an array of positions for an array of deflections).
        Converges to P l^3 / (48 E I) for a midspan load as N grows.  (:func:`quasi_static_midspan`.)"""
        x = np.asarray(0.5 * self.beam_length if trolley_position is None else trolley_position, dtype=float)
        phis = np.sin(np.multiply.outer(x.reshape(-1), self.mode_numbers) * math.pi / self.beam_length)
        w = _quasi_static_midspans(self.packed(), self.n_modes, phis)
        return float(w[0]) if x.ndim == 0 else w.reshape(x.shape)

    # ----------------------------------------------------------------------------------------------------------
    def packed(self) -> np.ndarray:
        """The parameters as the flat float64 vector the compiled kernels read (layout: ``PACKED``)."""
        n = self.n_modes
        out = np.empty(packed_size(n))
        out[P_TROLLEY] = self.girder_trolley_mass
        out[P_PAYLOAD] = self.girder_payload_mass
        out[P_CABIN] = self.cabin_mass
        out[P_ROPE] = self.rope_length
        out[P_G] = self.gravity
        out[P_KD] = self.cabin_stiffness
        out[P_CD] = self.cabin_damping
        out[P_XD] = self.cabin_position
        out[P_LB] = self.beam_length
        out[P_MODAL_MASS] = self.modal_mass
        out[P_NONLINEAR] = 1.0 if self.nonlinear else 0.0
        out[P_NMODES] = n
        for name, values in (("modal_stiffness", self.modal_stiffness), ("modal_damping", self.modal_damping),
                             ("cabin_mode_shape", np.sin(self.mode_numbers * math.pi * self.cabin_position
                                                         / self.beam_length))):
            start = PACKED.array_offset(name, n)
            out[start:start + n] = values
        return out


# Allowed ranges of the float fields: (low, high, low open, high open, unit).  cabin_position's range depends on
# beam_length and is checked on its own.
_RANGES = {
    "trolley_mass": (0.0, 1e6, False, False, "kg"),
    "payload_mass": (0.0, 1e6, False, False, "kg"),
    "cabin_mass": (0.0, 1e6, False, False, "kg"),
    "beam_length": (1.0, 200.0, False, False, "m"),
    "beam_density": (100.0, 30000.0, False, False, "kg/m^3"),
    "beam_area": (1e-5, 10.0, False, False, "m^2"),
    "beam_inertia": (1e-9, 10.0, False, False, "m^4"),
    "youngs_modulus": (1e8, 1e15, False, False, "Pa"),
    "rope_length": (0.1, 100.0, False, False, "m"),
    "damping_ratio": (0.0, 1.0, False, True, ""),
    "gravity": (1.0, 30.0, False, False, "m/s^2"),
    "cabin_stiffness": (0.0, 1e12, False, False, "N/m"),
    "cabin_damping": (0.0, 1e10, False, False, "N s/m"),
    "load_share": (0.0, 1.0, True, False, ""),
}


def check_time_step(owner: str, name: str, dt, params: CraneParams) -> float:
    """``dt`` [s] as a float if it is > 0 and resolves every period of ``params.resolved_periods`` (the payload
    swing and the first bare beam mode) with at least ``STEPS_PER_PERIOD`` steps, i.e. ``dt <=
    params.max_time_step``; else ``ValueError`` naming ``owner.name``, each unresolved period and the largest
    allowed step.  Newmark's average-acceleration rule is unconditionally stable, so a step too large for these
    periods would not fail: it would give wrong periods and amplitudes silently (``simulate(dt=5.0)``: a 58 %
    wrong peak swing).  The cabin's suspension mode (36 Hz for Table 1) is deliberately not resolved at the
    env's 0.02 s step and is not checked."""
    return checks.time_step(owner, name, dt, params.resolved_periods, STEPS_PER_PERIOD)


#: Layout of :meth:`CraneParams.packed`: the scalar header, then three arrays of N entries (modal stiffness K_i,
#: modal damping C_i, cabin mode shape d_i = sin(i pi x_d / l_b)).  The kernels index with the P_* constants.
PACKED = Layout("girder_trolley_mass", "girder_payload_mass", "cabin_mass", "rope_length", "gravity",
                "cabin_stiffness", "cabin_damping", "cabin_position", "beam_length", "modal_mass", "nonlinear",
                "n_modes", arrays=("modal_stiffness", "modal_damping", "cabin_mode_shape"))
P_TROLLEY = PACKED.index("girder_trolley_mass")
P_PAYLOAD = PACKED.index("girder_payload_mass")
P_CABIN = PACKED.index("cabin_mass")
P_ROPE = PACKED.index("rope_length")
P_G = PACKED.index("gravity")
P_KD = PACKED.index("cabin_stiffness")
P_CD = PACKED.index("cabin_damping")
P_XD = PACKED.index("cabin_position")
P_LB = PACKED.index("beam_length")
P_MODAL_MASS = PACKED.index("modal_mass")
P_NONLINEAR = PACKED.index("nonlinear")
P_NMODES = PACKED.index("n_modes")
P_HEADER = PACKED.size
PACKED_FIELDS = PACKED.names + tuple(f"{name}[N]" for name in PACKED.arrays)


def packed_size(n_modes: int) -> int:
    return PACKED.row_size(n_modes)


# ---------------------------------------------------------------------------------------------------------------
# The static deflection under the loads, on the packed vector: the one implementation (CraneParams, the equations'
# static state and the env kernel's quasi-static reference use it).  Here, not in equations.py, because
# CraneParams uses it and equations.py imports this module.
@cached_njit(inline="always")
def static_modal_coordinate(pk, n, i, phi_i):
    """q_i [m, down] of mode i (0-based) of the beam at rest under the loads, with phi_i = sin((i + 1) pi x_c /
    l_b) at the trolley: (M_t g phi_i + m_d g d_i) / K_i."""
    load = (pk[P_TROLLEY] + pk[P_PAYLOAD]) * pk[P_G] * phi_i + pk[P_CABIN] * pk[P_G] * pk[P_HEADER + 2 * n + i]
    return load / pk[P_HEADER + i]


@cached_njit(inline="always")
def quasi_static_midspan(pk, n, phi):
    """Static midspan deflection [m, down] with the loads where they are now, phi[i] = sin((i + 1) pi x_c / l_b)
    at the trolley: sum_i sin((i + 1) pi / 2) q_i (even modes have a node at midspan).  The reference from which
    the 'dynamic' part of the midspan deflection is measured."""
    w = 0.0
    for i in range(0, n, 2):
        w += (1.0 if (i % 4) == 0 else -1.0) * static_modal_coordinate(pk, n, i, phi[i])
    return w


@cached_njit
def _quasi_static_midspans(pk, n, phis):
    out = np.empty(phis.shape[0])
    for k in range(phis.shape[0]):
        out[k] = quasi_static_midspan(pk, n, phis[k])
    return out
