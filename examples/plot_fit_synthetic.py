"""
A fit to the shipped synthetic data
===================================

``examples/synthetic_erosion.csv`` holds erosion rates made by the model at a mean force
``F = 6e-5 N`` with 5 % noise (``examples/make_synthetic.py``), over the liquid's viscosity
and surface tension and the flowing grains' density and size, as the paper's experiments vary
them. :func:`mcerosion.studies.fitting.fit_mean_force` fits ``F`` back, as ``mcerosion fit``
does.
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from mcerosion.studies.fitting import fit_mean_force, read_erosion_csv

# beside this file: the gallery runs it in examples/, ``python examples/...`` from the root
name = "synthetic_erosion.csv"
path = Path(name) if Path(name).exists() else Path(__file__).resolve().parent / name
data = read_erosion_csv(path)
fit = fit_mean_force(data, model="summed", bootstrap=20, seed=0)
print(f"fitted mean force F = ({fit.mean_force * 1e5:.3f} +- {fit.mean_force_error * 1e5:.3f})"
      f" 1e-5 N (made with 6e-5 N); chi2 = {fit.chi2:.2f} for {fit.dof} degrees of freedom")

measured = np.asarray(data.rates)
error = np.asarray(data.errors)
predicted = np.asarray(fit.predictions)
fig, ax = plt.subplots(figsize=(6, 5), layout="constrained")
ax.errorbar(predicted, measured, yerr=error, fmt="o", color="C0", capsize=3,
            label="synthetic data (5 % noise)")
span = np.array([min(predicted.min(), measured.min()), max(predicted.max(), measured.max())])
ax.plot(span, span, "k--", lw=1, label="measured = model")
ax.set_xscale("log")
ax.set_yscale("log")
ax.set_xlabel("model E at the fitted F [layers per revolution]")
ax.set_ylabel("measured E [layers per revolution]")
ax.set_title(f"Fit of the mean force: F = {fit.mean_force:.3e} N")
ax.legend()
plt.show()
