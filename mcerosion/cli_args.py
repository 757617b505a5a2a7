"""The argument types and shared options of the command line (:mod:`mcerosion.cli`): integers
checked against :mod:`mcerosion.limits` with a one-line message, the ``--out`` folder, and the
scene, executor and output options that several subcommands take."""

from __future__ import annotations

import argparse
import math

__all__ = ["add_scene_args", "add_executor_args", "add_output_args", "out_dir_arg",
           "int_at_least", "positive_int", "nonnegative_int", "bounded_int", "grains_arg",
           "seed_arg", "sites_arg"]


def add_scene_args(p: argparse.ArgumentParser) -> None:
    """``FILE``, ``--set`` and ``--json``: the options of every subcommand that takes a scene."""
    p.add_argument("file", nargs="?", help="scene TOML file (default: the paper's standard set-up)")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override a scene field (TOML value), repeatable; each key once (a "
                        "key given twice is refused)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def add_executor_args(parser) -> None:
    """``--executor``, ``--scheduler``, ``--workers``: where a command's scenes run."""
    parser.add_argument("--executor", choices=("local", "dask"), default="local",
                        help="local: in this process, on every core (default); dask: one task "
                             "per scene on a Dask distributed cluster")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="with --executor dask: the scheduler's address (default: start a "
                             "LocalCluster here)")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="local: solver threads (default: the cores); dask without "
                             "--scheduler: worker processes (default: one per core)")


def add_output_args(parser, default: str) -> None:
    """``--out DIR`` (default ``default``) and ``--force`` (replace this command's results)."""
    parser.add_argument("--out", default=default, type=out_dir_arg,
                        help=f"output folder (default {default}; '.' for the current folder)")
    parser.add_argument("--force", action="store_true",
                        help="replace this command's earlier results in --out (its own files "
                             "only)")


def out_dir_arg(text: str) -> str:
    """argparse type of ``--out``: a folder name, not an empty one (which would silently mean
    the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a folder name (use '.' for "
                                         "the current folder)")
    return text


def int_at_least(minimum: int):
    """argparse type: an integer >= ``minimum`` (``1e6`` allowed), with a one-line message."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            try:
                number = float(text)
            except ValueError:
                number = math.nan
            if not (math.isfinite(number) and number.is_integer()):
                raise argparse.ArgumentTypeError(
                    f"{text!r} is not allowed: an integer >= {minimum} (1e6 style allowed)"
                ) from None
            value = int(number)
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: must be >= {minimum}")
        return value

    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def bounded_int(check):
    """argparse type: an integer (``1e6`` allowed) that ``check`` (of :mod:`mcerosion.limits`)
    accepts; its rule in a one-line message."""

    def parse(text: str) -> int:
        try:
            value = nonnegative_int(text)
        except argparse.ArgumentTypeError:
            value = None
        try:
            return check(value if value is not None else text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not allowed: {str(exc).split(': ', 1)[1]}") from None

    return parse


def limits_module():
    """:mod:`mcerosion.limits`, imported when a value is parsed, not when the parser is built."""
    from . import limits

    return limits


grains_arg = bounded_int(lambda v: limits_module().check_grains(v))
seed_arg = bounded_int(lambda v: limits_module().check_seed(v))
sites_arg = bounded_int(lambda v: limits_module().check_sites(v))
