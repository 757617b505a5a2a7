"""float64 by default: ``jax_enable_x64`` is set when the first module that computes is imported.

The physics, numerics, grain and surface subpackages import this module first, so any use of the
API, through ``mcerosion.<name>`` or a submodule, runs in float64 (float32 inputs still run in
float32). The command line's ``--help`` and ``--version`` import none of them, and so not jax.
"""

import jax

jax.config.update("jax_enable_x64", True)
