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

__all__ = ["PACKED_FIELDS", "CraneParams", "packed_size"]


def _check_range(name: str, value, low: float, high: float, *, low_open: bool, high_open: bool,
                 unit: str) -> float:
    lb = "(" if low_open else "["
    rb = ")" if high_open else "]"
    hi = "inf" if math.isinf(high) else f"{high:g}"
    allowed = f"{lb}{low:g}, {hi}{rb} {unit}".rstrip()
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"CraneParams.{name} = {value!r} must be a finite number in {allowed}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"CraneParams.{name} = {value!r} must be a finite number in {allowed}")
    too_low = value <= low if low_open else value < low
    too_high = value >= high if high_open else value > high
    if too_low or too_high:
        raise ValueError(f"CraneParams.{name} = {value!r} is outside the allowed range {allowed}")
    return value


@dataclass(frozen=True)
class CraneParams:
    """Parameters of the coupled beam / trolley / payload / cabin model (defaults: the paper's Table 1).

    All quantities are SI.  ``z`` points down.  The trolley and the payload act on the one modelled girder with
    the fraction ``load_share`` of their mass (the paper's §4.2 applies half of each to the girder on the
    cabin side); the cabin hangs from that girder with its whole mass.
    """

    trolley_mass: float = 20000.0
    """m_c [kg]: trolley mass (>= 0)."""
    payload_mass: float = 20000.0
    """m_p [kg]: payload (ladle) mass (>= 0; 0 removes the payload's load on the beam)."""
    cabin_mass: float = 2000.0
    """m_d [kg]: cabin mass (>= 0; 0 removes the cabin)."""
    beam_length: float = 28.5
    """l_b [m]: span of the simply supported main beam (> 0)."""
    beam_density: float = 7820.0
    """rho [kg/m^3]: density of the beam material (> 0)."""
    beam_area: float = 0.128
    """A [m^2]: cross-sectional area of the beam (> 0)."""
    beam_inertia: float = 0.0093
    """I [m^4]: second moment of area of the beam cross-section (> 0)."""
    youngs_modulus: float = 2.06e11
    """E [Pa]: Young's modulus of the beam (> 0)."""
    rope_length: float = 5.7
    """l_p [m]: length of the rigid massless rope from trolley to payload (> 0)."""
    damping_ratio: float = 0.001
    """xi [-]: modal damping ratio of every beam mode, in [0, 1)."""
    gravity: float = 9.81
    """g [m/s^2]: gravitational acceleration (> 0)."""
    cabin_stiffness: float = 1e8
    """k_d [N/m]: stiffness of the cabin suspension (>= 0; > 0 when the cabin has mass)."""
    cabin_damping: float = 1e5
    """c_d [N s/m]: damping of the cabin suspension (>= 0)."""
    cabin_position: float = 5.0
    """x_d [m]: position of the cabin along the beam, in [0, l_b]."""
    n_modes: int = 5
    """N [-]: number of sine modes of the beam (>= 1)."""
    load_share: float = 0.5
    """[-]: fraction of trolley and payload mass carried by the modelled girder, in (0, 1] (paper §4.2: 0.5)."""
    nonlinear: bool = True
    """If False, the payload swing is linearised and decoupled from the beam's vertical motion (paper §4.4)."""

    def __post_init__(self) -> None:
        inf = math.inf
        ranges = {
            "trolley_mass": (0.0, inf, False, True, "kg"),
            "payload_mass": (0.0, inf, False, True, "kg"),
            "cabin_mass": (0.0, inf, False, True, "kg"),
            "beam_length": (0.0, inf, True, True, "m"),
            "beam_density": (0.0, inf, True, True, "kg/m^3"),
            "beam_area": (0.0, inf, True, True, "m^2"),
            "beam_inertia": (0.0, inf, True, True, "m^4"),
            "youngs_modulus": (0.0, inf, True, True, "Pa"),
            "rope_length": (0.0, inf, True, True, "m"),
            "damping_ratio": (0.0, 1.0, False, True, ""),
            "gravity": (0.0, inf, True, True, "m/s^2"),
            "cabin_stiffness": (0.0, inf, False, True, "N/m"),
            "cabin_damping": (0.0, inf, False, True, "N s/m"),
            "load_share": (0.0, 1.0, True, False, ""),
        }
        for name, (low, high, low_open, high_open, unit) in ranges.items():
            object.__setattr__(self, name, _check_range(name, getattr(self, name), low, high, low_open=low_open,
                                                        high_open=high_open, unit=unit))
        object.__setattr__(self, "cabin_position", _check_range(
            "cabin_position", self.cabin_position, 0.0, self.beam_length, low_open=False, high_open=False, unit="m"))
        n = self.n_modes
        if (isinstance(n, bool) or not isinstance(n, (int, float, np.integer, np.floating)) or not math.isfinite(n)
                or int(n) != n or n < 1):
            raise ValueError(f"CraneParams.n_modes = {n!r} must be an integer >= 1")
        object.__setattr__(self, "n_modes", int(n))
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
    def cabin_frequency(self) -> float:
        """sqrt(k_d / m_d) [rad/s] of the cabin on a rigid beam (0 without a cabin)."""
        return math.sqrt(self.cabin_stiffness / self.cabin_mass) if self.cabin_mass > 0 else 0.0

    def static_midspan_deflection(self, trolley_position: float | None = None) -> float:
        """Static midspan deflection [m, down] of the modal model under the loads (trolley at ``trolley_position``,
        default midspan).  Converges to P l^3 / (48 E I) for a midspan load as N grows."""
        x = 0.5 * self.beam_length if trolley_position is None else float(trolley_position)
        i = self.mode_numbers
        g = self.gravity
        load = (self.girder_trolley_mass + self.girder_payload_mass) * g * np.sin(i * math.pi * x / self.beam_length)
        load = load + self.cabin_mass * g * np.sin(i * math.pi * self.cabin_position / self.beam_length)
        q = load / self.modal_stiffness
        return float(np.sum(q * np.sin(i * math.pi / 2.0)))

    # ----------------------------------------------------------------------------------------------------------
    def packed(self) -> np.ndarray:
        """The parameters as the flat float64 vector the compiled kernels read (layout: ``PACKED_FIELDS``)."""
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
        base = P_HEADER
        out[base:base + n] = self.modal_stiffness
        out[base + n:base + 2 * n] = self.modal_damping
        out[base + 2 * n:base + 3 * n] = np.sin(self.mode_numbers * math.pi * self.cabin_position / self.beam_length)
        return out


# Layout of CraneParams.packed(); the kernels in model.py index with these constants.
P_TROLLEY, P_PAYLOAD, P_CABIN, P_ROPE, P_G, P_KD, P_CD, P_XD, P_LB, P_MODAL_MASS, P_NONLINEAR, P_NMODES = range(12)
P_HEADER = 12
PACKED_FIELDS = (
    "girder_trolley_mass", "girder_payload_mass", "cabin_mass", "rope_length", "gravity", "cabin_stiffness",
    "cabin_damping", "cabin_position", "beam_length", "modal_mass", "nonlinear", "n_modes",
    "modal_stiffness[N]", "modal_damping[N]", "cabin_mode_shape[N]",
)


def packed_size(n_modes: int) -> int:
    return P_HEADER + 3 * n_modes
