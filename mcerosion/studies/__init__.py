"""Studies built on the simulation: what the commands compute, each split from its reporting.

Modules
-------
``run``                one scene's Monte Carlo and analytic rates (``mcerosion run``)
``run_result``         what a run returns (``RunResult``): its numbers, summary and files
``run_report``         the figures of a run
``validation``         the validation report of the paper's approximations
``fitting``            fitting the mean force to measured erosion rates
``paper_figures``      the model's counterparts of the paper's figures
``solver_benchmark``   the work-precision benchmark of the ODE solvers

Imports :mod:`mcerosion.physics`, :mod:`mcerosion.numerics`, :mod:`mcerosion.grain`,
:mod:`mcerosion.surface` and :mod:`mcerosion.output`.
"""
