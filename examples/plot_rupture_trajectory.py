"""
One rupture time and its trajectory
===================================

A surface grain of the default scene (the paper's standard set-up: 200-400 um glass beads,
silicone oil V100) is pulled by a constant force above its threshold ``F_th``, the capillary
force at contact. :func:`mcerosion.rupture_time` gives how long its bridges hold, with the
full model and with the paper's summed approximation; :func:`mcerosion.trajectory` gives the
gap ``s(t)`` on the way.
"""

import matplotlib.pyplot as plt
import numpy as np

import mcerosion

scene = mcerosion.default_scene()
d = scene.derived
forces = np.array([1.2, 1.5, 2.0, 3.0]) * d.threshold_force  # [N]

exact = mcerosion.rupture_time(scene, forces, model="full", rtol=1e-8)
summed = mcerosion.rupture_time(scene, forces, model="summed")
for f, te, ts in zip(forces / d.threshold_force, exact, summed):
    print(f"f = {f:.1f} F_th: exact {te * 1e3:.3f} ms, summed (paper) {ts * 1e3:.3f} ms")

# %%
# The trajectory at ``f = 1.5 F_th``: the gap grows from the roughness ``delta`` at contact to
# the rupture distance ``s_c``, slowly at first (the bridge's force nearly balances the pull)
# and then ever faster.

t_rupt = float(exact[1])
traj = mcerosion.trajectory(scene, forces[1], 1.2 * t_rupt, n_out=400)
fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
ax.plot(traj.t * 1e3, traj.separation * 1e6, color="C0", label="gap s(t), full model")
ax.axhline(d.rupture_distance * 1e6, color="k", ls="--", lw=1, label="rupture distance $s_c$")
ax.axvline(t_rupt * 1e3, color="C3", ls=":", label=f"rupture time {t_rupt * 1e3:.2f} ms")
ax.axvline(float(summed[1]) * 1e3, color="C2", ls="-.",
           label=f"summed time (paper) {float(summed[1]) * 1e3:.2f} ms")
ax.set_xlabel("time [ms]")
ax.set_ylabel("gap s [um]")
ax.set_title("One grain of the default scene pulled at f = 1.5 F_th")
ax.legend(loc="upper left")
plt.show()
