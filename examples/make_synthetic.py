"""Generate ``synthetic_erosion.csv``: erosion rates of a known mean force, with noise.

Twelve rows in three blocks, each varying one parameter of the default scene as the paper's
experiments did: the viscosity (silicone oils, 21 mN/m), the surface tension (at 10 mPa s,
contact angle 0) and the flowing grains' density (500 um beads, V100). The rates are the paper's
analytic ``E_s`` (summed rupture time, ``mcerosion.studies.fitting.RowModel``) for a
standard-flow mean force ``F = 6e-5 N`` (scaled to each row's flowing grains by ``rho d``),
times a log-normal noise of 5 % (``exp(0.05 z)``, ``z`` standard normal, seed 20130501);
``erosion_rate_error`` is 5 % of the noisy rate. Fitting it with ``mcerosion fit`` (summed
model) gives back about 6e-5 N.

Run from the repository root: ``python examples/make_synthetic.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import mcerosion
from mcerosion.studies.fitting import RowModel, write_erosion_csv

TRUE_MEAN_FORCE = 6e-5  # N
NOISE = 0.05
SEED = 20130501

ROWS = (
    [{"liquid.viscosity": eta, "liquid.surface_tension": 0.021, "flow.grain_density": 2500.0,
      "flow.grain_diameter": 3e-4} for eta in (0.01, 0.05, 0.2, 1.0)]
    + [{"liquid.viscosity": 0.01, "liquid.surface_tension": gamma, "flow.grain_density": 2500.0,
        "flow.grain_diameter": 3e-4} for gamma in (0.025, 0.035, 0.050, 0.065)]
    + [{"liquid.viscosity": 0.1, "liquid.surface_tension": 0.021, "flow.grain_density": rho,
        "flow.grain_diameter": 5e-4} for rho in (1000.0, 2500.0, 3800.0, 7900.0)]
)


def main(path: Path = Path(__file__).with_name("synthetic_erosion.csv")) -> None:
    rng = np.random.default_rng(SEED)
    base = mcerosion.default_scene()
    rates = []
    for ov in ROWS:
        scene = base.replace({**ov, "flow.mean_force": "bagnold"})
        clean = math.exp(RowModel(scene, "summed")(TRUE_MEAN_FORCE))
        rates.append(clean * math.exp(NOISE * rng.standard_normal()))
    columns = {key: [ov[key] for ov in ROWS] for key in ROWS[0]}
    columns["erosion_rate"] = rates
    columns["erosion_rate_error"] = [NOISE * e for e in rates]
    write_erosion_csv(path, columns)
    print(f"wrote {path} ({len(ROWS)} rows, F = {TRUE_MEAN_FORCE:g} N, {NOISE:.0%} noise)")


if __name__ == "__main__":
    main()
