"""Sizes of the quick and the full validation report, and the rupture-time tolerance."""

from __future__ import annotations

import numpy as np

__all__ = ["SIZES", "RTOL"]

#: Sizes of the quick and the full report.
SIZES = {
    True: {
        "map_viscosities": 16, "map_forces": 32,
        "range_viscosities": (1e-3, 1e-2, 0.1, 1.0, 10.0),
        "range_surface_tensions": (0.020, 0.072),
        "range_liquid_contents": (0.003, 0.015),
        "range_flows": ((1000.0, 2e-4), (1000.0, 1.3e-3), (2500.0, 3e-4), (7900.0, 2e-4),
                        (7900.0, 1.3e-3)),
        "range_forces": 16,
        "mc_liquids": ("silicone-v10", "silicone-v100", "silicone-v10000"),
        "mc_grains": 16384,
        "td_correlation_times": (1e-4, 1e-3, 1e-2, 1e-1, 1.0),
        "td_period": 4.0, "td_revolutions": 1, "td_min_sites": 16, "td_max_sites": 256,
        "td_segment_budget": 200_000, "td_qs_grains": 16384,
        "premise_viscosities": (0.1, 1.0, 10.0), "premise_correlation_times": (1e-3, 0.1),
        "premise_fluctuation_force": 0.5, "premise_viscous_from": 0.1, "premise_revolutions": 1,
        "premise_min_sites": 4, "premise_max_sites": 256, "premise_work_budget": 40_000,
        "premise_rupture_weight": 5.0, "premise_batch_size": 16, "premise_qs_grains": 8192,
        "absolute_lifetimes": (180.0, 2400.0),
        "absolute_roughness": (3e-8, 1e-7, 3e-7, 1e-6, 2e-6),
        "absolute_arcs": (np.pi / 4, np.pi / 2, np.pi, 2 * np.pi),
        "features_grains": 16384, "features_fit_model": "summed", "features_fit_grains": 4096,
        "seed": 0,
    },
    False: {
        "map_viscosities": 40, "map_forces": 64,
        "range_viscosities": tuple(np.geomspace(1e-3, 10.0, 9)),
        "range_surface_tensions": (0.020, 0.035, 0.050, 0.072),
        "range_liquid_contents": (0.003, 0.006, 0.010, 0.015),
        "range_flows": tuple((rho, d) for rho in (1000.0, 2500.0, 7900.0)
                             for d in (2e-4, 5e-4, 1.3e-3)),
        "range_forces": 32,
        "mc_liquids": ("water", "silicone-v10", "silicone-v100", "silicone-v1000",
                       "silicone-v10000"),
        "mc_grains": 262144,
        "td_correlation_times": tuple(np.geomspace(1e-4, 1.0, 9)),
        "td_period": 8.0, "td_revolutions": 2, "td_min_sites": 32, "td_max_sites": 1024,
        "td_segment_budget": 2_000_000, "td_qs_grains": 131072,
        "premise_viscosities": (1e-3, 1e-2, 0.1, 1.0, 10.0),
        "premise_correlation_times": (1e-4, 1e-3, 1e-2, 0.1, 1.0),
        "premise_fluctuation_force": 0.5, "premise_viscous_from": 0.1, "premise_revolutions": 1,
        "premise_min_sites": 4, "premise_max_sites": 1024, "premise_work_budget": 60_000,
        "premise_rupture_weight": 5.0, "premise_batch_size": 16, "premise_qs_grains": 65536,
        "absolute_lifetimes": (180.0, 600.0, 2400.0),
        "absolute_roughness": (3e-8, 1e-7, 3e-7, 1e-6, 2e-6),
        "absolute_arcs": (np.pi / 4, np.pi / 2, np.pi, 2 * np.pi),
        "features_grains": 131072, "features_fit_model": "exact", "features_fit_grains": 16384,
        "seed": 0,
    },
}

#: Relative tolerance of the full model's rupture times in every comparison [-].
RTOL = 1e-8
