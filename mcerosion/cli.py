"""The ``mcerosion`` command line: a thin layer over the Python API.

Every subcommand loads a scene (``[FILE.toml]`` and ``--set section.key=value`` overrides), calls
the API and prints a table or, with ``--json``, a JSON object. Bad input prints one line on stderr
and exits with status 2, before any computation (the ``--out`` folder included). Ctrl-C and
SIGTERM write what was computed, marked partial, and exit with 130 and 143. A stdout closed
early (``mcerosion run | head -1``) ends the output quietly, with exit status 141 (128 +
SIGPIPE, what a shell reports for Unix tools in that case); the results files are complete.

Nothing here imports jax until a subcommand runs: ``--help`` and ``--version`` are immediate.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import signal
import sys
import tomllib
from typing import Any

from ._version import __version__
from .cli_args import (
    add_executor_args,
    add_output_args,
    add_scene_args,
    grains_arg,
    positive_int,
    seed_arg,
    sites_arg,
)
from .cli_progress import ProgressLines as _ProgressLines  # noqa: F401 (tests use cli's names)
from .cli_progress import progress as _progress
from .cli_text import number_text as _number  # noqa: F401
from .cli_text import run_text as run_text
from .output.tables import RESULT_UNITS, UNITS, table

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
#: Where stdout is a pipe closed early (``mcerosion run | head -1``): the output ends quietly
#: with 128 + SIGPIPE, the status a shell reports for Unix tools killed by the signal.
EXIT_BROKEN_PIPE = 141

#: The heading of ``mcerosion scene``'s regime table.
REGIME_HEADER = "Regime (the paper's picture of erosion by rare strong forces needs F̄ < F_th)"

_BARE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.+-]*$")


class UsageError(ValueError):
    """Bad command-line input, reported in one line."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (what batch schedulers send), raised where Ctrl-C would be: every computation
    that keeps its partial results on Ctrl-C keeps them on SIGTERM too."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line (``mcerosion: error: ...``), no usage block."""

    def error(self, message: str):
        # "argument --grains: '1.5' is not allowed: ..." -> "--grains = '1.5' is not allowed: ..."
        message = _ARGUMENT_VALUE.sub(r"\1 = \2", message)
        # "argument --mode: invalid choice: 'x' (choose from 'a', 'b')" -> "--mode = 'x' is not
        # allowed: one of 'a', 'b'"
        message = _INVALID_CHOICE.sub(r"\1 = \2 is not allowed: one of \3", message)
        # one "mcerosion: error:" prefix; the subcommand's help is named in the hint
        self.exit(EXIT_USAGE, f"mcerosion: error: {message} (see {self.prog} --help)\n")


_ARGUMENT_VALUE = re.compile(r"^argument ([^:]+): ('[^']*' is not allowed)")
_INVALID_CHOICE = re.compile(
    r"^argument (--[^:]+): invalid choice: ('[^']*') \(choose from (.*)\)$")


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


def _scene_from_args(args):
    from .physics.scene import load_scene

    return load_scene(args.file, _overrides(args))


def _overrides(args) -> dict:
    """``--set`` as a dict; a key given twice is refused (neither value would be plain)."""
    overrides: dict[str, Any] = {}
    for item in args.set or []:
        key, value = parse_override(item)
        if key in overrides:
            raise UsageError(f"--set {key} = {value!r} is not allowed: {key} is already set "
                             f"(to {overrides[key]!r}); give each key once")
        overrides[key] = value
    return overrides


def dumps(obj) -> str:
    """JSON text of ``obj``; non-finite numbers are ``null`` (a status key beside them says why),
    as in every file the package writes."""
    from .output.files import clean_json

    return json.dumps(clean_json(obj), indent=2, allow_nan=False,
                      default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))


def _dimension(key: str) -> str:
    """The unit a table prints beside a result key: its SI unit, blank for pure numbers."""
    unit = RESULT_UNITS.get(key, "")
    return "" if unit == "-" else unit


# --------------------------------------------------------------------------------------------
# Subcommands
# --------------------------------------------------------------------------------------------
def cmd_scene(args) -> int:
    from .surface.regime import regime

    scene = _scene_from_args(args)
    inputs, derived = scene.to_dict(), scene.derived.to_dict()
    numbers = regime(scene, slow=False)
    if args.json:
        print(dumps({"inputs": inputs, "derived": derived, "regime": numbers}))
        return 0
    rows = []
    for section, values in inputs.items():
        rows += [(f"{section}.{k}", v, "" if isinstance(v, str) else UNITS.get(k, ""))
                 for k, v in values.items()]
    print("Scene inputs")
    print(table(rows))
    print("Derived quantities (forces: totals over the N_c bridges)")
    print(table([(k, v, UNITS.get(k, "")) for k, v in derived.items()]))
    print(REGIME_HEADER)
    print(table([(k, v, "-") for k, v in numbers.items()]))
    return 0


def _check_finite(flag: str, value: float, allowed: str) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise UsageError(f"{flag} = {value!r} is not allowed: {allowed}")


def cmd_rupture(args) -> int:
    from .limits import check_rtol

    # --force: the former name of --traction (elsewhere --force replaces results)
    flag, traction = (("--force", args.force_deprecated) if args.force_deprecated is not None
                      else ("--traction", args.traction))
    if traction is not None:
        _check_finite(flag, traction, "finite and >= 0 [N]")
    else:
        _check_finite("--force-ratio", args.force_ratio,
                      "finite and >= 0 (the force over the scene's threshold force)")
    try:
        check_rtol(args.rtol, "--rtol")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if flag == "--force" and traction is not None:
        print("mcerosion: note: rupture --force is deprecated: use --traction (elsewhere "
              "--force replaces earlier results)", file=sys.stderr)
    from .grain.rupture import MODELS, rupture_time

    if args.model not in MODELS:
        raise UsageError(f"--model = {args.model!r} is not allowed: one of {', '.join(MODELS)}")
    scene = _scene_from_args(args)
    d = scene.derived
    force = traction if traction is not None else args.force_ratio * d.threshold_force
    _enable_compilation_cache()
    result = rupture_time(scene, force, model=args.model, rtol=args.rtol, solver=args.solver,
                          return_info=True)
    summed = float(rupture_time(scene, force, model="summed"))
    t = float(result.time)
    out = {
        "force": force,
        "force_ratio": force / d.threshold_force,
        "threshold_force": d.threshold_force,
        "rupture_time": t,
        "model": result.model,
        "solver": result.solver,
        "status": str(result.status_text),
        "error_bound": result.error_bound,
        "rtol": args.rtol,
        "summed_approximation": summed,
    }
    notes = []
    failed = bool(result.failed)
    excess = f"force / F_th - 1 = {out['force_ratio'] - 1:.2g}"
    if failed:
        notes.append(f"rupture_time: none ({out['status']}: the solve stopped before the "
                     f"bridges broke, so the time is not known; {excess})")
    elif not math.isfinite(t):
        notes.append(f"rupture_time: none ({out['status']}: the grain is never freed)")
    if not math.isfinite(summed) and force > d.threshold_force:
        notes.append(
            f"summed_approximation: none (the paper's summed time only counts forces above its "
            f"first-order threshold F_cap = {d.capillary_force:.4g} N, which is above this force "
            f"and above the scene's threshold F_th = {d.threshold_force:.4g} N)")
    if args.json:
        if notes:
            out["notes"] = notes
        print(dumps(out))
    else:
        rows = [(k, v, _dimension(k)) for k, v in out.items() if v is not None]
        print(table(rows))
        for note in notes:
            print(f"  note: {note}")
    if failed:
        given = (f"{flag} = {traction!r}" if traction is not None
                 else f"--force-ratio = {args.force_ratio!r}")
        print(f"mcerosion: rupture failed: {out['status']} at {given} ({excess}): no rupture "
              "time", file=sys.stderr)
        return 1
    return 0


#: Flags of ``run`` that belong to one mode, and their defaults.
_MODE_FLAGS = {
    "quasi-static": {"grains": 100_000, "sampling": "tail"},
    "time-domain": {"sites": 64, "revolutions": 1},
}


def _resolve_mode_flags(args) -> None:
    """Refuse flags of the other mode and counts beyond the limits; fill in the defaults. The
    rule of each point of a sweep too (:func:`mcerosion.limits.check_run_fields`)."""
    from .limits import check_run_fields

    given = {flag: getattr(args, flag) for flags in _MODE_FLAGS.values() for flag in flags
             if getattr(args, flag) is not None}
    try:
        check_run_fields(args.mode, {**given, "batch_size": args.batch_size},
                         name=lambda f: "--" + f.replace("_", "-"),
                         mode_name=lambda m: f"--mode {m}")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    for flags in _MODE_FLAGS.values():
        for flag, default in flags.items():
            if getattr(args, flag) is None:
                setattr(args, flag, default)


def cmd_run(args) -> int:
    from .output.files import plan_output_dir

    _resolve_mode_flags(args)
    # before any work; locked until the end (a second run into it is refused meanwhile)
    plan = plan_output_dir(args.out, command="run", force=args.force, lock=True)
    try:
        return _run_into(args, plan)
    finally:
        plan.release()


def _run_into(args, plan) -> int:
    """``mcerosion run`` into the locked folder ``plan.path``: the result is printed (text)
    before the files are written, so that a full disk or an interrupt while writing costs
    files, never the numbers; ``--json`` prints the summary as written."""
    from .studies.run import run

    scene = _scene_from_args(args)
    _enable_compilation_cache()
    total = args.grains if args.mode == "quasi-static" else args.sites * args.revolutions
    unit = "grain" if args.mode == "quasi-static" else "site-rev"
    with _progress(args, total, unit) as progress:
        result = run(scene, mode=args.mode, grains=args.grains, sampling=args.sampling,
                     sites=args.sites, revolutions=args.revolutions, seed=args.seed,
                     batch_size=args.batch_size, progress=progress)
    if not args.json:
        print(run_text(result.to_summary(), plan.path), flush=True)
    try:
        summary = result.write(plan.path, force=args.force)
    except (KeyboardInterrupt, OSError) as exc:
        if args.json:
            print(dumps(_summary_written(plan.path) or result.to_summary()))
        written = (plan.path / "summary.json").exists()
        where = ("summary.json lists the files not written" if written
                 else "nothing was written")
        if isinstance(exc, KeyboardInterrupt):
            print(f"mcerosion: interrupted while writing the results; {where}",
                  file=sys.stderr)
            return EXIT_TERMINATED if _SIGNALS["terminated"] else EXIT_INTERRUPTED
        print(f"mcerosion: error: {exc}; {where}", file=sys.stderr)
        return 1
    plan.finish()
    if args.json:
        print(dumps(summary))
    if summary["partial"]:
        return EXIT_TERMINATED if _SIGNALS["terminated"] else EXIT_INTERRUPTED
    if not summary.get("estimate_available", True):
        # the failed grains could move E beyond its CI: no number can be given
        failures = summary.get("solver_failures") or {}
        why = (f"{failures['count']} grains failed to solve (see the Warning line and "
               "summary.json's solver_failures)" if failures.get("changes_estimate") else
               "the steady surface's rate is not resolved (see the Warning line)")
        print(f"mcerosion: no estimate of E: {why}", file=sys.stderr)
        return 1
    return 0


def _summary_written(folder) -> dict | None:
    """The ``summary.json`` in ``folder``, or ``None``."""
    try:
        return json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def _check_executor_args(args) -> None:
    """Refuse ``--scheduler`` without ``--executor dask``, ``--workers`` with it."""
    if getattr(args, "executor", None) is None:
        return
    if args.scheduler is not None and args.executor != "dask":
        raise UsageError(f"--scheduler = {args.scheduler!r} is not allowed with --executor "
                         f"{args.executor}: it needs --executor dask")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError(f"--workers = {args.workers} is not allowed with --scheduler: the "
                         "cluster's own workers run the points")


def cmd_sweep(args) -> int:
    from .output.files import plan_output_dir

    _check_executor_args(args)
    # before work; locked until the end (a second sweep or run into it is refused meanwhile)
    with plan_output_dir(args.out, command="sweep", force=args.force, resume=True, lock=True):
        from .studies.sweep.command import INTERRUPTED, main_sweep
        from .studies.sweep.design import load_sweep

        design = load_sweep(args.file)  # every point built and checked
        _enable_compilation_cache()
        with _progress(args, design.size, "point") as progress:
            code = main_sweep(design, executor=args.executor, scheduler=args.scheduler,
                              workers=args.workers, out=args.out, force=args.force,
                              json_output=args.json, progress=progress)
    if code == INTERRUPTED:
        print("mcerosion: interrupted; the finished points are kept, run the same command "
              "again to compute the rest", file=sys.stderr)
        return EXIT_TERMINATED if _SIGNALS["terminated"] else EXIT_INTERRUPTED
    return code


def _enable_compilation_cache() -> None:
    """Persistent JAX compilation cache, so a second process does not compile again."""
    from .numerics.cache import enable_compilation_cache

    enable_compilation_cache()


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mcerosion",
        description="Monte Carlo erosion of a wet granular aggregate by a dry granular flow.",
    )
    parser.add_argument("--version", action="version", version=f"mcerosion {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("scene", help="inputs and derived quantities of a scene")
    add_scene_args(p)
    p.set_defaults(func=cmd_scene)

    p = sub.add_parser("rupture", help="rupture time of a grain pulled by a constant force")
    add_scene_args(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--traction", type=float, metavar="N", help="traction force [N]")
    g.add_argument("--force-ratio", type=float,
                   help="traction force over the scene's threshold force [-]")
    g.add_argument("--force", type=float, dest="force_deprecated", metavar="N",
                   help="deprecated: the former name of --traction (elsewhere --force replaces "
                        "earlier results); still accepted, with a note on stderr")
    p.add_argument("--model", default="auto",
                   help="auto, full, overdamped, inertial or summed (default auto)")
    p.add_argument("--solver", default=None,
                   help="full-model integrator: rodas5p (default), rodas4, or a diffrax solver "
                        "(kvaerno5, tsit5, ...)")
    p.add_argument("--rtol", type=float, default=1e-8,
                   help="relative tolerance of the rupture time (default 1e-8; at least 1e-12, "
                        "the tightest float64 holds)")
    p.set_defaults(func=cmd_rupture)

    p = sub.add_parser("run", help="Monte Carlo erosion rate of a scene (the main job)")
    add_scene_args(p)
    p.add_argument("--mode", choices=("quasi-static", "time-domain"), default="quasi-static",
                   help="quasi-static: one held force per grain, the paper's assumption "
                        "(default); time-domain: forces renewed every correlation time on "
                        "surface sites, the bridges' state carried across")
    p.add_argument("--grains", type=grains_arg, default=None,
                   help="grains of a quasi-static run (default 100000; 1e6 style accepted; "
                        "from 2, the fewest that carry a confidence interval, to 1e9, about "
                        "1.5 h on 2 cores)")
    p.add_argument("--sampling", choices=("tail", "plain", "lattice"), default=None,
                   help="quasi-static force sampling (default tail: exact importance weights)")
    p.add_argument("--sites", type=sites_arg, default=None,
                   help="surface sites of a time-domain run (default 64; sites x revolutions "
                        "at most 1e8, the layers kept for each)")
    p.add_argument("--revolutions", type=sites_arg, default=None,
                   help="drum revolutions of a time-domain run (default 1)")
    p.add_argument("--seed", type=seed_arg, default=0,
                   help="seed of the random forces, an integer in [0, 2**63) (default 0): the "
                        "same seed and scene give the same numbers")
    p.add_argument("--batch-size", type=positive_int, default=4096,
                   help="grains or sites per batch (results do not depend on it)")
    add_output_args(p, "mcerosion-out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("sweep", help="run many scenes: a sweep file's grid or points, locally "
                                     "or on a Dask cluster")
    p.add_argument("file", help="sweep file (TOML: seed, [run], [base], [grid] or [[points]]; "
                                "see the README)")
    add_executor_args(p)
    add_output_args(p, "mcerosion-sweep")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("validate", help="validation report of the paper's approximations")
    add_output_args(p, "mcerosion-validation")
    p.add_argument("--quick", action="store_true",
                   help="small sweeps (about 3 minutes on 2 idle cores; the full run takes 10 "
                        "to 12 minutes measured on 2 cores, see docs/validation.md)")
    add_executor_args(p)
    p.set_defaults(func=_command("validate", "studies.validation", "main_validate", "out",
                                 "quick", "executor", "scheduler", "workers"))

    p = sub.add_parser("fit", help="fit the standard set-up's mean force to measured rates")
    p.add_argument("data", help="CSV of measured erosion rates (see mcerosion.studies.fitting)")
    p.add_argument("--model", choices=("summed", "exact"), default="summed",
                   help="rupture times of the model fitted (default: the paper's summed)")
    p.add_argument("--free", action="append", choices=("prefactor",), default=None,
                   help="also fit a rate prefactor A: ln E = ln A + ln E_model(F), the level "
                        "beside the slope")
    add_output_args(p, "mcerosion-fit")
    p.set_defaults(func=_command("fit", "studies.fitting", "main_fit", "data", "out", "model",
                                 "free"))

    p = sub.add_parser("figures", help="the model's counterparts of the paper's figures")
    add_output_args(p, "mcerosion-figures")
    p.add_argument("--quick", action="store_true", help="fewer points and grains")
    add_executor_args(p)
    p.set_defaults(func=_command("figures", "studies.paper_figures", "main_figures", "out",
                                 "quick", "executor", "scheduler", "workers"))

    p = sub.add_parser("bench", help="benchmarks")
    bench = p.add_subparsers(dest="bench", required=True, parser_class=_Parser)
    p = bench.add_parser("solvers", help="work-precision benchmark of the ODE solvers")
    add_output_args(p, "mcerosion-bench")
    p.add_argument("--quick", action="store_true",
                   help="a short sweep (3 to 6 minutes on 2 cores)")
    p.set_defaults(func=_command("bench solvers", "studies.solver_benchmark",
                                 "main_bench_solvers", "quick", "out"))
    return parser


def _command(command: str, module: str, name: str, *keys: str):
    """Handler of a subcommand that writes into ``--out``: check the folder first (see
    :func:`mcerosion.output.files.plan_output_dir`), then call ``mcerosion.<module>.<name>``
    with the arguments ``keys``; afterwards remove the command's stale files (``--force``),
    or the folder if it created it and wrote nothing."""

    def run(args):
        from .output.files import plan_output_dir

        _check_executor_args(args)
        plan = plan_output_dir(args.out, command=command, force=args.force)
        try:
            code = _lazy(module, name)(**{key: getattr(args, key) for key in keys})
        finally:
            plan.discard()
        plan.finish()
        return code

    return run


def _lazy(module: str, name: str):
    """A function of a submodule, imported when the subcommand runs (keeps start-up fast)."""
    import importlib

    _enable_compilation_cache()
    return getattr(importlib.import_module(f"mcerosion.{module}"), name)


#: Set by the SIGTERM handler, so that a partial result exits with 143 rather than 130.
_SIGNALS = {"terminated": False}


def _on_sigterm(signum, frame):
    _SIGNALS["terminated"] = True
    raise Terminated()


def _stdout_is_closed() -> bool:
    """Whether stdout is a pipe whose reader is gone (``poll`` reports an error on it), rather
    than a broken pipe elsewhere (a socket, a worker's pipe), which stays an error."""
    import select

    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (OSError, ValueError, AttributeError):  # no descriptor (a test's capture), no poll
        return False


def _quiet_broken_pipe() -> int:
    """End quietly on a closed stdout (the Python docs' recipe, "Note on SIGPIPE"): devnull
    takes stdout's place, so that the interpreter's last flush does not fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # not a file descriptor (a test's capture)
        pass
    return EXIT_BROKEN_PIPE


def main(argv: list[str] | None = None) -> int:
    from .output.files import set_command_line

    parser = build_parser()
    args = parser.parse_args(argv)
    set_command_line(["mcerosion", *(sys.argv[1:] if argv is None else argv)])
    _SIGNALS["terminated"] = False
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave SIGTERM alone
        previous = None
    try:
        code = args.func(args)
        sys.stdout.flush()  # a closed pipe is seen here, not at the interpreter's exit
        return code
    except BrokenPipeError:
        if not _stdout_is_closed():
            print("mcerosion: error: [Errno 32] Broken pipe", file=sys.stderr)
            return EXIT_USAGE
        return _quiet_broken_pipe()
    except Terminated:
        print("mcerosion: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("mcerosion: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (UsageError, ValueError, OSError) as exc:  # SceneError is a ValueError
        print(f"mcerosion: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        set_command_line(None)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
