"""Units of the scene's quantities and plain-text tables of them.

:data:`UNITS` is the one place that names the SI unit of every scene input and derived quantity
(by field name); tables, figure axes and reports read it.
"""

from __future__ import annotations

from typing import Any

__all__ = ["UNITS", "unit", "format_value", "table"]

#: SI unit of each scene input and derived quantity, by field name.
UNITS = {
    "grain_radius": "m", "grain_density": "kg/m^3", "liquid_content": "-",
    "packing_fraction": "-", "roughness": "m", "diameter": "m", "viscosity": "Pa s",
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
