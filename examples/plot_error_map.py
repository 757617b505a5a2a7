"""
The summed-time error map
=========================

The paper's summed rupture time ``a/sqrt(f - F_cap) + b/(f - F_cap)`` against the exact
rupture time of the full model, over the Stokes number (set by the viscosity) and the force
ratio ``f/F_th``. Under the constant capillary law (the paper's) the threshold of both is
``F_cap``, so the map shows the summed-time approximation alone: at most about 14 %, around
St = 2-20.
"""

import matplotlib.pyplot as plt
import numpy as np

import mcerosion

viscosities = np.logspace(-3, 1, 9)           # [Pa s]
ratios = 1.0 + np.logspace(-2, 1, 13)         # f / F_th
error = np.empty((ratios.size, viscosities.size))
stokes = np.empty(viscosities.size)
for j, eta in enumerate(viscosities):
    scene = mcerosion.load_scene(overrides={"liquid.viscosity": float(eta),
                                            "model.capillary": "constant"})
    d = scene.derived
    stokes[j] = d.stokes
    forces = ratios * d.threshold_force
    exact = mcerosion.rupture_time(scene, forces, model="full", rtol=1e-6)
    summed = mcerosion.rupture_time(scene, forces, model="summed")
    error[:, j] = summed / exact - 1.0

print(f"largest error of the summed time: {np.nanmax(np.abs(error)):.3f}")

fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
mesh = ax.pcolormesh(stokes, ratios - 1.0, np.log10(np.abs(error)), shading="nearest",
                     cmap="viridis")
ax.contour(stokes, ratios - 1.0, np.abs(error), levels=[0.01, 0.1], colors="w",
           linewidths=1)
ax.set_xscale("log")
ax.set_yscale("log")
ax.set_xlabel("Stokes number St")
ax.set_ylabel("f / F_th - 1")
ax.set_title("Summed against exact rupture time, constant capillary law\n"
             "contours at 1 % and 10 %")
fig.colorbar(mesh, ax=ax, label="log10 |t_summed / t_exact - 1|")
plt.show()
