"""Forces exerted by the flowing grains on the surface grains of the aggregate.

The traction ``f`` on a surface grain follows one of two laws (``flow.force_law``), both of mean
``F`` (``flow.mean_force``) and both with an exponential tail ``P(f) ~ e^(-f/F0)``, where ``F0``
is the law's *force scale* (``derived.force_scale``, :func:`force_scale_of`):

- ``"gamma"`` (default): the stationary law of the q-model (Coppersmith et al. 1996) with ``k``
  neighbours (``flow.force_shape``, default 3),

      P(f) = f^(k-1) / ((k-1)! F0^k) exp(-f / F0),      F0 = F / k,

  a Gamma law of integer shape ``k`` and scale ``F0``, of mean ``k F0`` and variance ``k F0^2``.
  ``k`` is an integer (1 to :data:`MAX_GAMMA_SHAPE`) so that a draw is the sum of ``k`` unit
  exponentials and the law's tail ``f > t`` is an exact finite mixture of Gamma(j), j = 1..k.
  With ``k = 3`` (the paper's law, eq. (6) of Lefebvre & Jop) every number and random stream is
  the one this module gave before the law could be chosen, bit for bit.
- ``"exponential-tail"``: the empirical law Mueth, Jaeger & Nagel (1998) fitted to the normal
  forces of static packings of glass beads,

      P(x) = a (1 - b e^(-x^2)) e^(-beta x),      x = f / F1,

  nearly flat below the mean and exponential above it, with their constants ``b = 0.75`` and
  ``beta = 1.5`` kept as published (:data:`MJN_B`, :data:`MJN_BETA`). Their ``a`` (about 3) and
  unit of force (the measured mean) are replaced by the normalisation and scale that make the law
  exactly a probability density of mean ``F``: ``a = 1 / (1/beta - b G0)`` =
  :data:`MJN_NORMALISATION` = 3.0328734341474..., with ``G0 = int_0^inf e^(-x^2 - beta x) dx =
  (sqrt(pi)/2) e^(beta^2/4) erfc(beta/2)`` = 0.44926179521553...; the mean of ``x`` is then
  ``m = a (1/beta^2 - b (1/2 - beta G0 / 2))`` = :data:`MJN_MEAN` = 0.97705292777838..., so
  ``F1 = F / m``. The tail decays as ``e^(-beta f / F1) = e^(-f / F0)`` with ``F0 = F1 / beta =
  F / (beta m) = F / 1.4655793916676`` (:data:`EXPONENTIAL_TAIL_MEAN` = ``beta m``, the mean in
  units of ``F0``): at equal mean force, this law's tail is ``e^(-1.466 f/F)`` against the
  Gamma(3) law's ``e^(-3 f/F)``. Its survival function has the closed form
  ``P(f > t) = a e^(-t/F0) B(t/F1)`` with ``B(x) = 1/beta - b (sqrt(pi)/2) e^(-x^2)
  erfcx(x + beta/2)``, free of underflow at any threshold.

The laws are in :mod:`mcerosion.physics.qmodel_laws`, their samplers in
:mod:`mcerosion.physics.qmodel_samplers`; this module gives the names of both. It draws forces
from these laws (:func:`forces_for_indices`), from their tails
``f > threshold`` for variance reduction (:func:`tail_forces_for_indices`, with the exact weight
:func:`tail_probability` or its log :func:`log_tail_probability`), gives their densities on the
analytic quadrature's variable (:func:`density_du`, :func:`log_density_du`), and (Gamma law)
forms loads of an explicit q-model lattice (:mod:`mcerosion.physics.lattice`). The
``gamma_*`` functions are the Gamma law's own (shape 3 unless ``shape`` says otherwise).

Randomness and reproducibility
------------------------------
All functions are pure: randomness comes from an explicit JAX PRNG key, passed as the keyword
``key`` (a typed key from ``jax.random.key`` or a raw ``jax.random.PRNGKey``). Per-grain samplers
draw grain ``i`` from its own key ``jax.random.fold_in(key, i)``, so a grain's force depends on
``key`` and ``i`` only, not on the batch it is drawn in: a long run may be split into chunks of
any size and gives the same forces. Indices are folded in as 32-bit unsigned integers and must
lie in ``[0, 2**32)``.

The samplers of a law and of its tail read the same random numbers for a given key and index
(Gamma(k): ``k`` uniforms for the law, ``1 + k`` for the tail; exponential-tail: one uniform for
both, inverted exactly); use different keys (``jax.random.split``) for streams that must be
independent.

Validation
----------
Parameters are checked when their values are concrete (Python numbers, numpy arrays, concrete
jax arrays); a bad value raises :class:`ValueError` naming the parameter, its value and what is
allowed. Under ``jax.jit`` traced values cannot be checked and are used as given.

References
----------
- Coppersmith, Liu, Majumdar, Narayan & Witten (1996), Phys. Rev. E 53, 4673: the q-model of
  force fluctuations in bead packs.
- Mueth, Jaeger & Nagel (1998), Phys. Rev. E 57, 3164, "Force distribution in a granular
  medium": the distribution of normal forces on the walls of packings
  of glass beads, "nearly uniform for forces below the mean force and decays exponentially for
  forces greater than the mean", and the empirical form ``a (1 - b e^(-f^2)) e^(-beta f)``
  (``f`` in units of the mean force; a = 3.0, b = 0.75, beta = 1.5).
"""

from __future__ import annotations

from .qmodel_laws import EXPONENTIAL_TAIL_MEAN as EXPONENTIAL_TAIL_MEAN
from .qmodel_laws import FORCE_LAWS as FORCE_LAWS
from .qmodel_laws import GAMMA_SHAPE as GAMMA_SHAPE
from .qmodel_laws import MAX_GAMMA_SHAPE as MAX_GAMMA_SHAPE
from .qmodel_laws import MJN_B as MJN_B
from .qmodel_laws import MJN_BETA as MJN_BETA
from .qmodel_laws import MJN_MEAN as MJN_MEAN
from .qmodel_laws import MJN_NORMALISATION as MJN_NORMALISATION
from .qmodel_laws import check_force_law as check_force_law
from .qmodel_laws import density_du as density_du
from .qmodel_laws import force_density as force_density
from .qmodel_laws import force_scale_of as force_scale_of
from .qmodel_laws import gamma_log_tail_probability as gamma_log_tail_probability
from .qmodel_laws import gamma_tail_probability as gamma_tail_probability
from .qmodel_laws import log_density_du as log_density_du
from .qmodel_laws import log_tail_probability as log_tail_probability
from .qmodel_laws import mean_over_scale as mean_over_scale
from .qmodel_laws import tail_mixture_weights as _tail_mixture_weights  # noqa: F401 (tests)
from .qmodel_laws import tail_probability as tail_probability
from .qmodel_samplers import bucket_length as bucket_length
from .qmodel_samplers import forces_for_indices as forces_for_indices
from .qmodel_samplers import gamma_forces_for_indices as gamma_forces_for_indices
from .qmodel_samplers import gamma_tail_forces_for_indices as gamma_tail_forces_for_indices
from .qmodel_samplers import sample_gamma_forces as sample_gamma_forces
from .qmodel_samplers import tail_forces_for_indices as tail_forces_for_indices
from .qmodel_samplers import unit_force_from_key as unit_force_from_key
from .qmodel_samplers import unit_gamma_from_key as unit_gamma_from_key

__all__ = [
    "FORCE_LAWS",
    "GAMMA_SHAPE",
    "MAX_GAMMA_SHAPE",
    "MJN_B",
    "MJN_BETA",
    "MJN_NORMALISATION",
    "MJN_MEAN",
    "EXPONENTIAL_TAIL_MEAN",
    "check_force_law",
    "mean_over_scale",
    "force_scale_of",
    "unit_force_from_key",
    "forces_for_indices",
    "tail_forces_for_indices",
    "tail_probability",
    "log_tail_probability",
    "density_du",
    "log_density_du",
    "force_density",
    "unit_gamma_from_key",
    "gamma_forces_for_indices",
    "gamma_log_tail_probability",
    "gamma_tail_forces_for_indices",
    "gamma_tail_probability",
    "sample_gamma_forces",
]
