"""
The default run and its figures
===============================

What ``mcerosion run`` does, from Python, on the default scene: the quasi-static Monte Carlo
erosion rate ``E`` beside the analytic ``E_s``, and the figures ``mcerosion run`` writes. The
command runs 100 000 grains; 20 000 here keep the example short (the confidence interval is
about twice as wide).
"""

import matplotlib.pyplot as plt

import mcerosion
from mcerosion.studies.run_report import figure_convergence, figure_diameter, figure_rupture_times

scene = mcerosion.default_scene()
result = mcerosion.run(scene, grains=20_000, seed=0)
summary = result.to_summary()
print(f"E = {result.erosion_rate:.1f} layers/rev, 95 % CI {result.erosion_rate_ci}")
print(f"E_s (summed rupture time, the paper) = {result.erosion_rate_analytic:.1f}")
print(f"E_s (exact rupture times)            = {result.erosion_rate_analytic_exact:.1f}")
print("E / E_s:", summary["ratio_to_analytic"])
for warning in result.warnings:
    print("Warning:", warning)

# %%
# ``E`` against the number of grains simulated, with the two analytic rates:

mc = result.monte_carlo
figure_convergence(mc, scene, result.erosion_rate_analytic, result.erosion_rate_analytic_exact)

# %%
# The distribution of the grains' rupture times, the force correlation time ``tau_c`` marked:

figure_rupture_times(mc, scene)

# %%
# The aggregate's diameter ``D(t)`` at this rate:

figure_diameter(scene, result.erosion_rate, result.erosion_rate_ci)
plt.show()
