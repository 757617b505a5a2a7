"""Writing results: atomic files, JSON cleaning, output folders, plotting and table helpers.

Modules
-------
``files``   atomic writers (text, JSON, CSV), JSON cleaning, output-folder checks
``plots``   matplotlib on the Agg backend, atomic figure saving
``tables``  units of the scene's quantities and plain-text tables

Imports nothing from the rest of the package: every study writes through it.
"""
