"""The physics of the model: what a scene is and the force laws it uses, in SI units.

Modules
-------
``presets``     the paper's materials and liquids (Tables I and II) as data
``constants``   gravity and the pendular-bridge limit of the liquid content
``scene``       the scene, TOML loading and overrides; ``sections`` its five validated
                sections, ``section_checks`` their error and field checks
``derived``     bridge geometry, total forces, coefficients and dimensionless numbers
``validity``    checks of the inputs together, and the range each input is allowed
``capillary``   capillary force laws and the rupture distance
``viscous``     Reynolds lubrication and its finite-bridge correction
``qmodel``      the q-model's Gamma force law: samplers of the law and of its tail
``lattice``     the q-model lattice itself
``checks``, ``arrays``   parameter checks and numpy/jax helpers shared by the above

This layer imports nothing from the rest of the package.
"""

from .. import precision  # noqa: F401  (float64 by default)
