"""What Table 1 implies without any simulation: static deflections, the stiffness the paper's values need,
frequencies."""

from __future__ import annotations

import math

from .fig05_08 import TROLLEY_MASSES
from .fig18_19 import NONLIN
from .scenario import RECON_INERTIA, TABLE1, recon, rounded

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
        "recon_I_0p128_half_loads_modal_with_cabin_mm": recon(p).replace(cabin_mass=p.cabin_mass)
        .static_midspan_deflection() * 1e3,
        "recon_I_0p128_trolley_10_20_30t_mm": [pl3(p.load_share * (m + p.payload_mass), ei_r) for m in TROLLEY_MASSES],
        "table1_trolley_10_20_30t_mm": [TABLE1.replace(trolley_mass=m).static_midspan_deflection() * 1e3
                                        for m in TROLLEY_MASSES],
        "sec44_half_loads_modal_with_cabin_mm": TABLE1.replace(**NONLIN).static_midspan_deflection() * 1e3,
        "sec44_full_loads_PL3_48EI_mm": pl3(NONLIN["trolley_mass"] + NONLIN["payload_mass"], ei),
        "beam_mass_kg": p.beam_mass,
        "first_frequency_table1_hz": p.modal_frequencies[0] / (2 * math.pi),
        "first_frequency_recon_hz": recon(p).modal_frequencies[0] / (2 * math.pi),
        "first_frequency_loaded_at_midspan_hz": math.sqrt(p.modal_stiffness[0] / (p.modal_mass + half))
        / (2 * math.pi),
        "rated_100t_two_girders_PL3_48EI_mm": pl3(0.5 * (100e3 + p.trolley_mass), ei),
        "span_over_800_mm": p.beam_length / 800 * 1e3,
    }
    return {k: rounded(v) for k, v in d.items()}
