"""
The time domain against the quasi-static rate
=============================================

The quasi-static Monte Carlo holds one force per grain until its bridges break: the paper's
premise that a rupture takes less than the force correlation time ``tau_c``. The time-domain
mode renews the forces every ``tau_c`` and follows each surface site through the drum's
revolution. Where ruptures are slower than ``tau_c`` the two part: here the default scene at
three correlation times, on a short drum (2 s) so that the example stays small.
"""

import matplotlib.pyplot as plt
import numpy as np

import mcerosion

base = {"drum.period": 2.0}
quasi = mcerosion.erosion_rate_quasi_static(mcerosion.load_scene(overrides=base),
                                            grains=8192, seed=0)
print(f"quasi-static E = {quasi.erosion_rate:.1f}, 95 % CI {quasi.erosion_rate_ci}")

taus = [0.001, 0.01, 0.1]  # [s]
rates, cis = [], []
for tau in taus:
    scene = mcerosion.load_scene(overrides={**base, "flow.correlation_time": tau})
    td = mcerosion.simulate_time_domain(scene, sites=32, revolutions=1, seed=0)
    rates.append(td.erosion_rate)
    cis.append(td.erosion_rate_ci)
    print(f"tau_c = {tau * 1e3:g} ms: time-domain E = {td.erosion_rate:.1f}, "
          f"95 % CI {td.erosion_rate_ci}")

rates, cis = np.array(rates), np.array(cis)
fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
ax.errorbar(taus, rates, yerr=[rates - cis[:, 0], cis[:, 1] - rates], fmt="o-", color="C0",
            capsize=3, label="time-domain E (95 % CI)")
ax.axhline(quasi.erosion_rate, color="k", ls="--", label="quasi-static E")
ax.axhspan(*quasi.erosion_rate_ci, color="0.8", alpha=0.6, lw=0)
ax.set_xscale("log")
ax.set_xlabel("force correlation time tau_c [s]")
ax.set_ylabel("E [layers per revolution]")
ax.set_title("Forces renewed every tau_c against one held force per grain")
ax.legend()
plt.show()
