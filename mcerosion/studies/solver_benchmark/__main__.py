"""``python -m mcerosion.studies.solver_benchmark [--quick]``: as ``mcerosion bench solvers``."""

import sys

from .run import main_bench_solvers

sys.exit(main_bench_solvers(quick="--quick" in sys.argv[1:]))
