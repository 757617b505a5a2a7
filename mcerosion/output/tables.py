"""Units of the scene's quantities and plain-text tables of them.

:data:`UNITS` is the one place that names the SI unit of every scene input and derived quantity
(by field name); tables, figure axes and reports read it.
"""

from __future__ import annotations

from typing import Any

__all__ = ["UNITS", "RESULT_UNITS", "DIAMETER_RATE_UNIT", "unit", "units_of", "format_value",
           "table"]

#: SI unit of each scene input and derived quantity, by field name.
UNITS = {
    "grain_radius": "m", "grain_density": "kg/m^3", "liquid_content": "-",
    "packing_fraction": "-", "roughness": "m", "diameter": "m", "layer_thickness": "m",
    "size_min": "m", "size_max": "m", "size_median": "m", "size_gsd": "-",
    "viscosity": "Pa s",
    "surface_tension": "N/m", "contact_angle_deg": "deg", "density": "kg/m^3",
    "grain_diameter": "m", "mean_force": "N", "reference_mean_force": "N",
    "correlation_time": "s", "period": "s", "erosion_angle": "rad",
    "mass": "kg", "coordination": "-", "bridges_per_grain": "-", "bridge_volume_ratio": "-",
    "bridge_volume": "m^3", "rupture_distance_ratio": "-", "rupture_distance": "m",
    "contact_angle": "rad", "capillary_force_per_bridge": "N", "capillary_force": "N",
    "threshold_force": "N", "viscous_coefficient": "N s", "inertial_coefficient": "kg^1/2 m^1/2",
    "viscous_rupture_coefficient": "N s", "force_scale": "N", "flow_velocity": "m/s",
    "stokes": "-", "capillary_number": "-", "shields": "-", "bond_number": "-",
    "capillary_length": "m", "drainage_time": "s", "inertial_time": "s", "viscous_time": "s",
}


#: Unit of the paper's erosion rate (Lefebvre & Jop, eq. (1), ``(D - D0)/d = -E_D t/T``): the
#: aggregate's diameter lost per revolution, in diameters ``d`` of the flowing grains.
DIAMETER_RATE_UNIT = "flow grain diameters/revolution"

#: Units of the keys of the result files and ``--json`` outputs that are not scene fields.
#: Erosion rates count layers of grains eroded per surface site per drum revolution; the
#: ``diameter_rate`` keys are the paper's rate, ``2 ell / d`` times it
#: (:data:`DIAMETER_RATE_UNIT`); CSV columns carry their unit in their name instead
#: (``force_N``, ``rupture_time_s``).
RESULT_UNITS = {
    "erosion_rate": "layers/revolution", "erosion_rate_ci": "layers/revolution",
    "erosion_rate_std_error": "layers/revolution",
    "erosion_rate_analytic": "layers/revolution",
    "erosion_rate_analytic_exact": "layers/revolution", "relative_std_error": "-",
    "erosion_rate_analytic_summed_at_threshold": "layers/revolution",
    "erosion_rate_analytic_exact_at_threshold": "layers/revolution",
    "log10_erosion_rate": "log10(layers/revolution)",
    "log10_erosion_rate_ci": "log10(layers/revolution)",
    "log10_erosion_rate_analytic": "log10(layers/revolution)",
    "log10_analytic": "log10(layers/revolution)",
    "layer_thickness": "m", "diameter_rate": DIAMETER_RATE_UNIT,
    "diameter_rate_ci": DIAMETER_RATE_UNIT,
    "log10_diameter_rate": f"log10({DIAMETER_RATE_UNIT})",
    "log10_diameter_rate_ci": f"log10({DIAMETER_RATE_UNIT})", "analytic_ratios": "-", "regime": "-",
    "ratio_to_analytic": "-", "ratio_to_analytic_exact": "-", "tail_weight": "-",
    "elapsed_s": "s", "correlation_time": "s", "period": "s", "exposure": "s",
    "final_diameter": "m", "depletion_time": "s", "depletion_revolutions": "revolutions",
    "force": "N", "force_ratio": "-", "threshold_force": "N", "rupture_time": "s",
    "summed_approximation": "s", "rtol": "-", "error_bound": "-",
    "sizes": "m (smallest, largest, median); layers/revolution (the median grain's rate)",
}


def units_of(document: dict) -> dict:
    """The units of the keys of ``document`` that have one (:data:`RESULT_UNITS`), and of its
    ``scene`` section's fields as ``scene.<section>.<field>`` (:data:`UNITS`)."""
    units = {k: RESULT_UNITS[k] for k in document if k in RESULT_UNITS}
    for section, values in (document.get("scene") or {}).items():
        for key, value in values.items():
            if not isinstance(value, str) and key in UNITS:
                units[f"scene.{section}.{key}"] = UNITS[key]
    return units


def unit(name: str, default: str = "") -> str:
    """The unit of a field, by its name or its dotted ``section.key`` name."""
    return UNITS.get(name.rsplit(".", 1)[-1], default)


def format_value(value: Any) -> str:
    """A value as the tables print it: floats to 6 significant digits."""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def table(rows: list[tuple[str, Any, str]]) -> str:
    """``(name, value, unit)`` rows as aligned plain text, values right-aligned."""
    width = max(len(r[0]) for r in rows)
    vwidth = max(len(format_value(r[1])) for r in rows)
    return "\n".join(f"  {n:<{width}}  {format_value(v):>{vwidth}}  {u}" for n, v, u in rows)
