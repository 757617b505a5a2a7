"""The ``mcerosion`` command line: a thin layer over the Python API.

Every subcommand loads a scene (``[FILE.toml]`` and ``--set section.key=value`` overrides), calls
the API and prints a table or, with ``--json``, a JSON object. Bad input prints one line on stderr
and exits with status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
import sys
import tomllib
from typing import Any

from .output.tables import UNITS, table
from .physics.scene import Scene, SceneError, load_scene

EXIT_USAGE = 2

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


def dumps(obj) -> str:
    """JSON text of ``obj`` with non-finite floats as strings ("inf", "nan")."""
    from .output.files import clean_json

    return json.dumps(clean_json(obj, nonfinite="string"), indent=2,
                      default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))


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
    print(table(rows))
    print("Derived quantities (forces: totals over the N_c bridges)")
    print(table([(k, v, UNITS.get(k, "")) for k, v in derived.items()]))
    return 0


def cmd_rupture(args) -> int:
    from .simulation.rupture import MODELS, rupture_time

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
        print(table(rows))
    return 0 if not result.failed else 1


@contextlib.contextmanager
def _progress(args, total: int, unit: str):
    """``progress(done, total)`` callback driving a tqdm bar on stderr; ``None`` with --quiet
    or when stderr is not a terminal."""
    if args.quiet or not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, unit=unit, file=sys.stderr, dynamic_ncols=True)
    try:
        yield lambda done, _total: bar.update(done - bar.n)
    finally:
        bar.close()


def cmd_run(args) -> int:
    from .output.files import prepare_output_dir
    from .studies.run import run

    scene = _scene_from_args(args)
    out_dir = prepare_output_dir(args.out, force=args.force)
    _enable_compilation_cache()
    total = args.grains if args.mode == "quasi-static" else args.sites * args.revolutions
    unit = "grain" if args.mode == "quasi-static" else "site-rev"
    with _progress(args, total, unit) as progress:
        result = run(scene, mode=args.mode, grains=args.grains, sampling=args.sampling,
                     sites=args.sites, revolutions=args.revolutions, seed=args.seed,
                     batch_size=args.batch_size, progress=progress)
    summary = result.write(out_dir)
    e, e_summed, e_exact = (summary["erosion_rate"], summary["erosion_rate_analytic"],
                            summary["erosion_rate_analytic_exact"])
    if args.json:
        print(dumps(summary))
    else:
        lo, hi = summary["erosion_rate_ci"]
        tag = "  (PARTIAL: interrupted)" if summary["partial"] else ""
        ci = "no CI from one site" if lo is None else f"95 % CI [{lo:.4g}, {hi:.4g}]"
        print(f"Monte Carlo E ({summary['mode']}): {e:.4g} layers/rev, {ci}{tag}")
        print(f"Analytic E_s, summed rupture time: {e_summed:.4g}   (E / E_s = "
              f"{summary['ratio_to_analytic']:.4g})")
        print(f"Analytic E_s, exact rupture time:  {e_exact:.4g}   (E / E_s = "
              f"{summary['ratio_to_analytic_exact']:.4g})")
        print(f"Results in {out_dir}/")
    return 130 if summary["partial"] else 0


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

    p = sub.add_parser("run", help="Monte Carlo erosion rate of a scene (the main job)")
    _add_scene_args(p)
    p.add_argument("--mode", choices=("quasi-static", "time-domain"), default="quasi-static")
    p.add_argument("--grains", type=_positive_int, default=100_000,
                   help="grains of a quasi-static run (default 100000)")
    p.add_argument("--sampling", choices=("tail", "plain", "lattice"), default="tail",
                   help="quasi-static force sampling (default tail: exact importance weights)")
    p.add_argument("--sites", type=_positive_int, default=64,
                   help="surface sites of a time-domain run (default 64)")
    p.add_argument("--revolutions", type=_positive_int, default=1,
                   help="drum revolutions of a time-domain run (default 1)")
    p.add_argument("--seed", type=_nonnegative_int, default=0)
    p.add_argument("--batch-size", type=_positive_int, default=4096,
                   help="grains or sites per batch (results do not depend on it)")
    _add_output_args(p, "mcerosion-out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("validate", help="validation report of the paper's approximations")
    _add_output_args(p, "mcerosion-validation")
    p.add_argument("--quick", action="store_true", help="small sweeps (about 3 minutes)")
    p.set_defaults(func=_command("studies.validation", "main_validate", "validation.json", "out",
                                 "quick"))

    p = sub.add_parser("fit", help="fit the standard set-up's mean force to measured rates")
    p.add_argument("data", help="CSV of measured erosion rates (see mcerosion.studies.fitting)")
    p.add_argument("--model", choices=("summed", "exact"), default="summed",
                   help="rupture times of the model fitted (default: the paper's summed)")
    _add_output_args(p, "mcerosion-fit")
    p.set_defaults(func=_command("studies.fitting", "main_fit", "fit.json", "data", "out",
                                 "model"))

    p = sub.add_parser("figures", help="the model's counterparts of the paper's figures")
    _add_output_args(p, "mcerosion-figures")
    p.add_argument("--quick", action="store_true", help="fewer points and grains")
    p.set_defaults(func=_command("studies.paper_figures", "main_figures", "figures.json", "out",
                                 "quick"))

    p = sub.add_parser("bench", help="benchmarks")
    bench = p.add_subparsers(dest="bench", required=True)
    p = bench.add_parser("solvers", help="work-precision benchmark of the ODE solvers")
    _add_output_args(p, "mcerosion-bench")
    p.add_argument("--quick", action="store_true", help="a short sweep (about 5 minutes)")
    p.set_defaults(func=_command("studies.solver_benchmark", "main_bench_solvers",
                                 "solvers.json", "quick", "out"))
    return parser


def _add_output_args(parser, default: str) -> None:
    """``--out DIR`` (default ``default``) and ``--force`` (overwrite the results in it)."""
    parser.add_argument("--out", default=default, help=f"output folder (default {default})")
    parser.add_argument("--force", action="store_true",
                        help="overwrite the results already in --out")


def _command(module: str, name: str, result_file: str, *keys: str):
    """Handler of a subcommand that writes into ``--out``: refuse a folder that already holds
    ``result_file`` unless ``--force``, then call ``mcerosion.<module>.<name>`` with the
    arguments ``keys``."""

    def run(args):
        from .output.files import prepare_output_dir

        # checked before the work, created by the command once its inputs are good
        prepare_output_dir(args.out, force=args.force, result_files=(result_file,),
                           create=False)
        return _lazy(module, name)(**{key: getattr(args, key) for key in keys})

    return run


def _lazy(module: str, name: str):
    """A function of a submodule, imported when the subcommand runs (keeps start-up fast)."""
    import importlib

    _enable_compilation_cache()
    return getattr(importlib.import_module(f"mcerosion.{module}"), name)


def _int_at_least(minimum: int):
    """argparse type: an integer >= ``minimum``, with a one-line message otherwise."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} is not allowed: must be >= {minimum}")
        return value

    return parse


_positive_int = _int_at_least(1)
_nonnegative_int = _int_at_least(0)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, UsageError, ValueError, OSError) as exc:
        print(f"mcerosion: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("mcerosion: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
