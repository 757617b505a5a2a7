"""Named materials and liquids: the paper's Tables I and II as data.

Values are SI. Where the paper gives a range (grain sizes, mixtures of liquids) a preset takes
the midpoint of a size range, and for the mixtures one preset per end of the table's range;
the pairing of viscosity, surface tension and contact angle at each end of a mixture's range is
ours (more of the viscous component raises the viscosity and lowers the surface tension). The
paper gives no liquid densities; those here are handbook values at 20 °C. The silicone oils'
contact angle is "< 5°" in the paper and taken as 0.

Each grain material gives ``grain_radius`` (half the size) and ``grain_density``; it can be used
for the aggregate or for the flowing grains (``grain_diameter`` is then twice the radius).
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["MATERIALS", "LIQUIDS"]


def _grain(density_g_cm3: float, size_mm: float, description: str,
           sieve_mm: tuple[float, float] | None = None) -> dict:
    low, high = sieve_mm if sieve_mm is not None else (size_mm, size_mm)
    return {
        "grain_density": density_g_cm3 * 1e3,
        "grain_radius": 0.5 * size_mm * 1e-3,
        "size_min": low * 1e-3,
        "size_max": high * 1e-3,
        "size_median": size_mm * 1e-3,
        "description": description,
    }


#: Granular materials of the paper's Table I: ``grain_radius`` [m] (half the middle of the
#: sieve range), ``grain_density`` [kg/m^3], and the sieve range as ``size_min``/``size_max``
#: (diameters [m]; both the nominal size for beads sold by one size) with ``size_median`` the
#: nominal diameter, which a polydisperse aggregate (``aggregate.size_distribution``) uses.
MATERIALS = MappingProxyType(
    {
        "phonolite": _grain(2.6, 0.9, "Phonolite grains, 0.8-1 mm", (0.8, 1.0)),
        "glass-200-400": _grain(2.5, 0.3, "Glass beads, 200-400 um (the standard set-up)",
                                (0.2, 0.4)),
        "glass-500": _grain(2.5, 0.5, "Glass beads, 500 um"),
        "glass-800-1000": _grain(2.5, 0.9, "Glass beads, 0.8-1 mm", (0.8, 1.0)),
        "glass-1000-1300": _grain(2.5, 1.15, "Glass beads, 1-1.3 mm", (1.0, 1.3)),
        "polystyrene-500": _grain(1.0, 0.5, "Polystyrene beads, 500 um"),
        "zirconium-silicate-500": _grain(3.8, 0.5, "Zirconium silicate beads, 500 um"),
        "zirconium-oxide-500": _grain(5.5, 0.5, "Zirconium oxide beads, 500 um"),
        "stainless-steel-500": _grain(7.9, 0.5, "Stainless steel beads, 500 um"),
    }
)


def _liquid(eta_mpas: float, gamma_mn_m: float, theta_deg: float, rho: float, description: str):
    return {
        "viscosity": eta_mpas * 1e-3,
        "surface_tension": gamma_mn_m * 1e-3,
        "contact_angle_deg": theta_deg,
        "density": rho,
        "description": description,
    }


#: Liquids of the paper's Table II: ``viscosity`` [Pa s], ``surface_tension`` [N/m],
#: ``contact_angle_deg`` [deg], ``density`` [kg/m^3].
LIQUIDS = MappingProxyType(
    {
        "water": _liquid(1.0, 72.0, 32.0, 998.0, "Water"),
        "silicone-v10": _liquid(10.0, 21.0, 0.0, 935.0, "Silicone oil V10"),
        "silicone-v100": _liquid(100.0, 21.0, 0.0, 965.0, "Silicone oil V100 (standard)"),
        "silicone-v1000": _liquid(1000.0, 21.0, 0.0, 970.0, "Silicone oil V1000"),
        "silicone-v10000": _liquid(10000.0, 21.0, 0.0, 975.0, "Silicone oil V10000"),
        "water-glycerol-low": _liquid(1.3, 72.0, 30.0, 1020.0, "Water-glycerol, low end"),
        "water-glycerol-high": _liquid(560.0, 60.0, 46.0, 1250.0, "Water-glycerol, high end"),
        "water-ethylene-glycol-low": _liquid(
            10.0, 49.0, 31.0, 1090.0, "Water-ethylene glycol, low end"
        ),
        "water-ethylene-glycol-high": _liquid(
            17.0, 48.0, 31.0, 1100.0, "Water-ethylene glycol, high end"
        ),
    }
)
