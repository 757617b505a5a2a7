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


def cmd_rupture(args) -> int:
    from .rupture import MODELS, rupture_time

    scene = _scene_from_args(args)
    d = scene.derived
    if args.force is not None:
        force = args.force
    else:
        force = args.force_ratio * d.threshold_force
    if not (math.isfinite(force) and force >= 0):
        raise UsageError(f"force = {force!r} is not allowed: finite and >= 0 [N]")
    if args.model not in MODELS:
        raise UsageError(f"--model {args.model!r} is not allowed: one of {', '.join(MODELS)}")
    _enable_compilation_cache()
    result = rupture_time(scene, force, model=args.model, rtol=args.rtol, solver=args.solver,
                          return_info=True)
    out = {
        "force": force,
        "force_ratio": force / d.threshold_force,
        "threshold_force": d.threshold_force,
        "rupture_time": float(result.time),
        "model": result.model,
        "solver": result.solver,
        "status": str(result.status_text),
        "error_bound": result.error_bound,
        "rtol": args.rtol,
        "summed_approximation": float(rupture_time(scene, force, model="summed")),
    }
    if args.json:
        print(dumps(out))
    else:
        rows = [(k, v, {"force": "N", "threshold_force": "N", "rupture_time": "s",
                        "summed_approximation": "s"}.get(k, ""))
                for k, v in out.items() if v is not None]
        print(_table(rows))
    return 0 if not result.failed else 1


def _enable_compilation_cache() -> None:
    """Persistent JAX compilation cache, so a second process does not compile again."""
    import os

    import jax

    path = os.environ.get("MCEROSION_CACHE_DIR",
                          os.path.join(os.path.expanduser("~"), ".cache", "mcerosion", "jax"))
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)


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

    p = sub.add_parser("rupture", help="rupture time of a grain pulled by a constant force")
    _add_scene_args(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--force", type=float, help="traction force [N]")
    g.add_argument("--force-ratio", type=float,
                   help="traction force over the scene's threshold force [-]")
    p.add_argument("--model", default="auto",
                   help="auto, full, overdamped, inertial or summed (default auto)")
    p.add_argument("--solver", default=None, help="full-model integrator (default rodas4)")
    p.add_argument("--rtol", type=float, default=1e-8, help="relative tolerance (default 1e-8)")
    p.set_defaults(func=cmd_rupture)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, UsageError, ValueError) as exc:
        print(f"mcerosion: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("mcerosion: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
