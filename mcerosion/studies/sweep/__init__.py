"""Parameter sweeps: many scenes run on one engine, locally or on a Dask distributed cluster.

Modules
-------
``design``      the sweep file: seed, ``[run]``, ``[base]``, ``[grid]`` or ``[[points]]``;
                each point's scene and seed, all checked before any work
``point``       one point's computation and record (runs on any worker)
``executors``   where the points run: ``local`` or ``dask``
``store``       finished points on disk (``points/<index>.json``): nothing lost, resumable
``dataset``     the records as an ``xarray.Dataset``, ``sweep.nc`` and ``sweep.csv``
``figure``      ``sweep.png`` of a 1-D or 2-D grid
``engine``      :func:`sweep` and :func:`run_points` (what ``validate`` and ``figures`` use)
``cluster``     the ``LocalCluster`` of the ``dask`` executor
``command``     ``mcerosion sweep``

From Python::

    import mcerosion
    ds = mcerosion.sweep("examples/sweep_viscosity.toml", out="mcerosion-sweep")
    ds["erosion_rate"].sel({"liquid.viscosity": 0.1})
"""

from ..._lazy import lazy_exports

#: Public name -> the submodule that defines it, imported on first use (PEP 562).
_EXPORTS = {
    "RUN_MODES": ".design", "SweepDesign": ".design", "SweepError": ".design",
    "SweepPoint": ".design", "load_sweep": ".design", "point_seed": ".design",
    "SweepInterrupted": ".engine", "run_points": ".engine", "run_all_points": ".engine",
    "sweep": ".engine",
    "EXECUTORS": ".executors",
}

__all__ = list(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
