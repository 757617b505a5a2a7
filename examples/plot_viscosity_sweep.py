"""
A small sweep over viscosity
============================

:func:`mcerosion.sweep` runs a grid of scenes, here five viscosities of the standard oil, each
with the quasi-static Monte Carlo (4096 grains) beside the analytic rates, and returns an
``xarray.Dataset`` with one dimension per grid key. The paper's law ``E ~ 1/eta`` is a line of
slope -1 on log axes.
"""

import tempfile

import matplotlib.pyplot as plt
import numpy as np

import mcerosion

design = {
    "seed": 0,
    "run": {"mode": "quasi-static", "grains": 4096},
    "base": {"liquid.name": "silicone-v100"},
    "grid": {"liquid.viscosity": [0.03, 0.1, 0.3, 1.0, 3.0]},
}
with tempfile.TemporaryDirectory() as out:
    ds = mcerosion.sweep(design, out=out)
print(ds["erosion_rate"].to_series())

eta = ds["liquid.viscosity"].values
e = ds["erosion_rate"].values
low, high = ds["erosion_rate_ci_low"].values, ds["erosion_rate_ci_high"].values
slope = np.polyfit(np.log(eta), np.log(e), 1)[0]
print(f"fitted exponent d ln E / d ln eta = {slope:.3f}")

fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
ax.errorbar(eta, e, yerr=[e - low, high - e], fmt="o", color="C0", capsize=3,
            label="Monte Carlo E (95 % CI)")
ax.plot(eta, ds["erosion_rate_analytic_exact"], "--", color="k", label="E_s, exact times")
ax.plot(eta, ds["erosion_rate_analytic"], ":", color="C3", label="E_s, summed time (paper)")
ax.plot(eta, e[0] * eta[0] / eta, "-", color="0.6", lw=1, label="slope -1")
ax.set_xscale("log")
ax.set_yscale("log")
ax.set_xlabel("viscosity [Pa s]")
ax.set_ylabel("E [layers per revolution]")
ax.set_title(f"E against viscosity, default scene (exponent {slope:.2f})")
ax.legend()
plt.show()
