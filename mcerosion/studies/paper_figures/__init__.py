"""The model's counterparts of the paper's figures.

Each figure sweeps one parameter of the default scene (the paper's standard set-up) as the
paper's experiments did, and plots the analytic erosion rate ``E_s`` with the paper's summed
rupture time (threshold ``F_cap = N_c 2 pi gamma r cos(theta)``) and with exact rupture times of
the full model (the scene's capillary law, Willett's full fit by default, whose threshold is the
force at contact, below ``F_cap``), and quasi-static Monte Carlo points (full model, tail
sampling) with 95 % confidence intervals beside the exact curve:

``fig_surface_tension.png``
    ``E`` against ``gamma cos(theta)`` (log-lin), at 10 and 20 mPa s (the paper's Fig. 5).
``fig_viscosity.png``
    ``E`` against ``eta`` (log-log) for two flowing-grain sizes, with slope -1 guides (Fig. 6).
``fig_liquid_content.png``
    ``E`` against ``s_c/r``, ``W`` from 0.3 to 1.5 %, two liquids (Fig. 7).
``fig_flow_grains.png``
    ``E`` against the flowing grains' density (500 um beads, V100) and diameter (glass;
    V10, V100, V1000) (Fig. 8).
``fig_rescaled.png``
    ``E eta N_c r^2 ln(s_c/delta) / F_cap^2`` [s/N] against ``F_cap`` [N] (log-lin), for the
    surface-tension and viscosity sweeps and the paper's liquids (Fig. 9). With the summed
    time, eq. (11) makes it ``(alpha T / 6 pi^2) e^(-F_cap/F0) I / F0``: a straight line in
    log-lin when ``I`` is close to 1.
``fig_master.png``
    The master curve (Fig. 11): every sweep, rescaled as
    ``E~ = E 2 F0 b / ((alpha T / 2 pi) F_cap^2)`` against ``x = F_cap/F0``. By eq. (11),
    ``E~ = e^(-x) I``: the summed points fall on ``e^(-x)`` times the slowly varying ``I``.
    The right panel rescales the exact model with its own threshold ``F_th`` instead of
    ``F_cap`` (``E 2 F0 b / (exposure F_th^2)`` against ``F_th/F0``): the points then fall on a
    line parallel to ``e^(-x)``, about 2.5 times above it. On the left the exact points drift
    away from the summed ones as ``x`` grows (the threshold shift, a factor
    ``e^((F_cap - F_th)/F0)``); the constant factor left on the right is the faster rupture
    under a capillary force that weakens as the bridge stretches.

Every point of every figure runs through the sweep engine
(:func:`mcerosion.studies.sweep.run_points`) as one ``[[points]]`` design, so that
``main_figures(out, quick, executor, scheduler, workers)`` (``mcerosion figures --executor dask
--scheduler ADDRESS``) runs them on a Dask distributed cluster as well as in this process.

``figures.json`` holds every plotted number. Units: ``E`` in layers of grains per drum
revolution, forces in N, viscosity in Pa s, surface tension in mN/m on the axes (N/m in the
JSON), densities in kg/m^3, diameters in mm on the axes (m in the JSON).

Modules
-------
``compute``   the sweeps, their engine design and the numbers of every figure
              (:func:`compute_figures`)
``plot``      the figures drawn from them (:func:`plot_figures`)
``run``       the command: :func:`run_figures`, :func:`main_figures`
"""

from .compute import SIZES, compute_figures
from .plot import plot_figures
from .run import main_figures, run_figures

__all__ = ["SIZES", "compute_figures", "plot_figures", "run_figures", "main_figures"]
