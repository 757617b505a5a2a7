"""Validation report: the paper's approximations and numbers against the full model.

:func:`main_validate` writes ``report.md``, ``validation.json`` and PNG figures with eight parts:

1. **Rupture time.** The paper's summed time ``t_s = a/sqrt(f - F) + b/(f - F)`` (the sum of
   eqs. (8)-(9) of Lefebvre & Jop, "Erosion dynamics of a wet granular medium") against the
   full model's exact time (:func:`mcerosion.grain.rupture.rupture_time`,
   ``model="full"``) at the same threshold and law: ``F = F_th`` of the constant and of the
   Willett full law, the exact time under a constant force ``F_th`` (the summed-time
   approximation alone), with the Willett law's decline with separation mapped beside it; over
   the plane of the Stokes number (moved by the viscosity) and the force ratio ``f/F_th`` from
   1.001 to 10. Then the paper's own summed time (threshold ``F_cap``) against each law's
   exact time over the
   paper's parameter ranges (viscosity 1 mPa s - 10 Pa s, surface tension 20-72 mN/m, liquid
   content 0.3-1.5 %; the flowing grains do not enter ``t(f)``), with the largest errors.
2. **Erosion rate over the paper's ranges.** ``E_s`` (eq. (5), summed) against the
   exact-rupture-time rate of the constant and the Willett full laws, adding the flowing
   grains' density (1-7.9 g/cm^3) and diameter (0.2-1.3 mm), which set ``F0``.
3. **Monte Carlo.** Quasi-static Monte Carlo ``E`` (full model) against ``E_s`` on a few
   liquids, and the gap split into factors: rupture-time approximation (constant law),
   separation-dependent capillary law (Willett full against constant, exact times), and the
   Pitois finite-bridge correction (against Reynolds).
4. **Time domain.** The time-domain simulation against the quasi-static rate as the force
   correlation time ``tau_c`` varies, with the fraction of bridge-breaking forces whose
   rupture takes longer than ``tau_c`` (the paper assumes ``t_rupt < tau_c``).
5. **The paper's stated numbers** (and those of ``docs/physics.md``), recomputed, each with its
   tolerance, its source (the paper's section or equation, or the section of
   ``docs/physics.md``) and one status, ``reproduced`` or ``not reproduced``; a number not
   reproduced is ``explained: ...`` or ``unexplained``.
6. **The premise map.** Time-domain over quasi-static ``E`` over viscosity x ``tau_c`` x
   ``model.healing``, at the scene's mean force and at ``F_th/2``, the apparent exponent
   ``d ln E / d ln eta`` beside the paper's -1, and where the ``1/eta`` law survives.
7. **The absolute rate.** What the paper's mean force implies for the aggregate's lifetime
   against the experiments', the mean force those lifetimes need, and ``E`` against the
   roughness and the eroding arc, which the paper does not give.
8. **What each feature moves.** Grain sizes from a sieve range or a lognormal law (each on the
   steady surface under the cross-section traction, the defaults, and on the fresh surface
   under one traction), the force law's tail and the rolling grain, each switched on alone:
   ``E`` on the standard set-up and the mean force that ``mcerosion fit`` returns for one
   synthetic data set, against the default model.

``quick=True`` keeps every part small (about two minutes on 2 cores); the full run refines the
grids and raises the Monte Carlo sizes (several minutes).

The scenes of parts 3, 4 and 6 run through the sweep engine
(:func:`mcerosion.studies.sweep.run_points`), each part as one ``[[points]]`` design, so that
``main_validate(out, quick, executor, scheduler, workers)`` (``mcerosion validate --executor
dask --scheduler ADDRESS``) runs them on a Dask distributed cluster as well as in this process.

Modules
-------
``sizes``          :data:`SIZES` of the quick and full reports, the rupture-time tolerance
``rupture_maps``   part 1 on the (St, f/F_th) plane: :func:`rupture_time_map`
``ranges``         parts 1 and 2 over the paper's ranges: :func:`rupture_time_ranges`,
                   :func:`erosion_rate_ranges`
``monte_carlo``    parts 3 and 4: :func:`monte_carlo_decomposition`, :func:`time_domain_check`
                   and their engine designs
``paper_numbers``  part 5: :func:`paper_checks`
``premise``        part 6: :func:`premise_map`
``absolute``       part 7: :func:`absolute_rate`
``features``       part 8: :func:`feature_effects`
``report``         the figures and the Markdown: :func:`checks_table`
``run``            the command: :func:`run_validation`, :func:`main_validate`
"""

from .absolute import absolute_rate
from .features import feature_effects
from .markdown import checks_table
from .monte_carlo import monte_carlo_decomposition, time_domain_check
from .paper_numbers import paper_checks
from .premise import premise_map
from .ranges import erosion_rate_ranges, rupture_time_ranges
from .run import main_validate, run_validation
from .rupture_maps import rupture_time_map
from .sizes import SIZES

__all__ = [
    "SIZES",
    "rupture_time_map",
    "rupture_time_ranges",
    "erosion_rate_ranges",
    "monte_carlo_decomposition",
    "time_domain_check",
    "paper_checks",
    "premise_map",
    "absolute_rate",
    "feature_effects",
    "checks_table",
    "run_validation",
    "main_validate",
]
