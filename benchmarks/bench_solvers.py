"""Work-precision benchmark of the rupture-time solvers (see mcerosion/studies/solver_benchmark/).

Run:  python benchmarks/bench_solvers.py [--quick] [--out benchmarks/results/solvers]
Writes solvers.json, solvers.csv, wp_<problem>.png and summary.md in the output folder and
prints the fastest solver at each accuracy level. Same as ``mcerosion bench solvers``.
"""

from __future__ import annotations

import argparse
import os
import sys

from mcerosion.studies.solver_benchmark import main_bench_solvers


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="the five-minute set of solvers, problems and tolerances")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results",
                                                      "solvers"))
    args = parser.parse_args(argv)
    return main_bench_solvers(quick=args.quick, out=args.out)


if __name__ == "__main__":
    sys.exit(main())
