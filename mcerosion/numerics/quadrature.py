"""Fixed quadrature rules of the analytic rates and the reduced rupture models.

Fixed nodes (computed once, at import) keep every integral a dot product: cheap, vectorised over
many forces or scenes at once, and the same numbers whatever the batch.

- :func:`tanh_sinh`: the double-exponential rule on (0, 1] (Takahasi & Mori 1974), robust to
  integrable singularities at 0 (and at 1, written in ``1 - x``), where a force just above
  threshold spends most of its time.
- :func:`gauss_legendre`: Gauss-Legendre nodes mapped to an interval.
- :data:`SQRT_MAP`: the rule of the erosion-rate integrals, ``integral_0^inf g(u) e^-u du`` in
  ``v = sqrt(u)`` on Gauss-Legendre nodes over ``[0, 9]`` (``e^-81`` of the mass left out):
  smooth at ``u = 0`` for integrands that grow like ``sqrt(u)`` there, as ``1/t_rupt`` does
  when inertia dominates.

References
----------
- Takahasi & Mori (1974), Publ. RIMS Kyoto Univ. 9, 721: double exponential formulas.
- Abramowitz & Stegun (1964), eq. 25.4.29: Gauss-Legendre quadrature.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["tanh_sinh", "gauss_legendre", "SqrtMapRule", "sqrt_map_rule", "SQRT_MAP",
           "TANH_SINH"]


def tanh_sinh(h: float = 1.0 / 16.0, t_max: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """Tanh-sinh nodes and weights on (0, 1): robust to (near-)singular endpoints.

    ``x = (1 - tanh(pi/2 sinh t)) / 2`` on a grid of step ``h`` in ``[-t_max, t_max]``; written
    as ``1 / (1 + exp(pi sinh t))`` so that nodes next to 0 keep their full relative precision.

    Returns
    -------
    (ndarray, ndarray)
        Nodes in (0, 1] and their weights (they sum to 1 to rounding). The nodes next to 0 keep
        their relative precision, but those next to 1 round to 1.0 in float64 (14 of the 129
        of :data:`TANH_SINH`): write an integrand singular at 1 in ``1 - x`` and use the
        mirrored nodes (the rule is symmetric).
    """
    tk = h * np.arange(-round(t_max / h), round(t_max / h) + 1)
    u = 0.5 * np.pi * np.sinh(tk)
    w = h * 0.25 * np.pi * np.cosh(tk) / np.cosh(u) ** 2
    x_low = 1.0 / (1.0 + np.exp(2.0 * u))
    keep = (x_low > 0) & (w > 0)
    return x_low[keep], w[keep]


def gauss_legendre(n: int, low: float = 0.0, high: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` Gauss-Legendre nodes and weights on ``[low, high]`` (exact for degree ``2n - 1``)."""
    x, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * (high - low)
    return low + half * (x + 1.0), half * w


class SqrtMapRule(NamedTuple):
    """``integral_0^inf g(u) du ~ sum(g(u) * weight)`` with ``u = v^2`` on Gauss-Legendre ``v``."""

    v: np.ndarray  #: nodes in ``v = sqrt(u)``
    w: np.ndarray  #: Gauss-Legendre weights in ``v``
    u: np.ndarray  #: the nodes in ``u``
    weight: np.ndarray  #: weights in ``u``, ``2 v w`` (``du = 2 v dv``)


def sqrt_map_rule(n: int = 64, v_max: float = 9.0) -> SqrtMapRule:
    """The rule of :data:`SQRT_MAP` with ``n`` nodes on ``v in [0, v_max]``."""
    gl_x, gl_w = np.polynomial.legendre.leggauss(n)
    v = 0.5 * v_max * (gl_x + 1.0)
    w = 0.5 * v_max * gl_w
    return SqrtMapRule(v=v, w=w, u=v**2, weight=2.0 * v * w)


#: The erosion-rate rule: 64 nodes on ``v = sqrt(u)`` in ``[0, 9]``.
SQRT_MAP = sqrt_map_rule()
#: The tanh-sinh rule of the reduced models (``h = 1/16``, ``|t| <= 4``).
TANH_SINH = tanh_sinh()
