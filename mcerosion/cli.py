"""The ``mcerosion`` command line: a thin layer over the Python API.

Every subcommand loads a scene (``[FILE.toml]`` and ``--set section.key=value`` overrides), calls
the API and prints a table or, with ``--json``, a JSON object. Bad input prints one line on stderr
and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tomllib
from typing import Any

from .scene import Scene, SceneError, load_scene

EXIT_USAGE = 2

#: Units of the scene's inputs and derived quantities, for tables.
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

_BARE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.+-]*$")


class UsageError(ValueError):
    """Bad command-line input, reported in one line."""


def parse_override(text: str) -> tuple[str, Any]:
    """``section.key=value`` -> (``"section.key"``, value), the value parsed as TOML.

    A bare word that is not valid TOML (``water``) is taken as a string; nothing is evaluated.
    """
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise UsageError(f"--set {text!r}: expected section.key=value")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if not _BARE.match(raw):
            raise UsageError(f"--set {text!r}: {raw!r} is not a TOML value") from None
        value = raw
    return key, value


def _scene_from_args(args) -> Scene:
    overrides = dict(parse_override(item) for item in (args.set or []))
    return load_scene(args.file, overrides)


def _format_value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _table(rows: list[tuple[str, Any, str]]) -> str:
    width = max(len(r[0]) for r in rows)
    vwidth = max(len(_format_value(r[1])) for r in rows)
    return "\n".join(f"  {n:<{width}}  {_format_value(v):>{vwidth}}  {u}" for n, v, u in rows)


def _json_default(obj):
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _finite_or_none(value):
    """JSON has no inf/nan: write them as strings ("inf"), never silently as numbers."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


def dumps(obj) -> str:
    """JSON text of ``obj`` with non-finite floats as strings."""
    return json.dumps(_finite_or_none(obj), indent=2, default=_json_default)


# --------------------------------------------------------------------------------------------
# Subcommands
# --------------------------------------------------------------------------------------------
def cmd_scene(args) -> int:
    scene = _scene_from_args(args)
    inputs, derived = scene.to_dict(), scene.derived.to_dict()
    if args.json:
        print(dumps({"inputs": inputs, "derived": derived}))
        return 0
    rows = []
    for section, values in inputs.items():
        rows += [(f"{section}.{k}", v, "" if isinstance(v, str) else UNITS.get(k, ""))
                 for k, v in values.items()]
    print("Scene inputs")
    print(_table(rows))
    print("Derived quantities (forces: totals over the N_c bridges)")
    print(_table([(k, v, UNITS.get(k, "")) for k, v in derived.items()]))
    return 0


def _add_scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", nargs="?", help="scene TOML file (default: the paper's standard set-up)")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override a scene field (TOML value), repeatable")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mcerosion",
        description="Monte Carlo erosion of a wet granular aggregate by a dry granular flow.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("scene", help="inputs and derived quantities of a scene")
    _add_scene_args(p)
    p.set_defaults(func=cmd_scene)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, UsageError) as exc:
        print(f"mcerosion: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("mcerosion: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
