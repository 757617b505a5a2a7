"""The fitted model: the analytic erosion rate ``E_s`` in log space, as a function of the force.

``E_s`` is eq. (5) of Lefebvre & Jop, "Erosion dynamics of a wet granular medium",

    E_s = (alpha T / 2 pi) integral over f > F_th of P(f) / t_rupt(f) df,

with the Gamma law ``P(f)`` of eq. (6) and the rupture time either the paper's summed time
(eqs. (8)-(9), threshold ``F_cap``) or the full model's exact one (threshold the capillary
force at contact). The pieces come from their one home: the exposure ``alpha T / 2 pi``
(:attr:`mcerosion.physics.scene.Drum.exposure`), the quadrature rule
(:data:`mcerosion.numerics.quadrature.SQRT_MAP`), the density per ``du``
(:func:`mcerosion.surface.analytic.law_density_du`), the summed rate ``1/t``
(:func:`mcerosion.grain.reduced.summed_rupture_rate`) and the exact rupture time
(:func:`mcerosion.grain.rupture.rupture_time`). What this module adds is the log: the
factor ``exp(-F_th/F0)`` is kept as its exponent, so ``ln E_s`` stays finite where ``E_s``
underflows (``F_th/F0 > 700``), as it must during a search over the force. See
``docs/physics.md`` for the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...grain.reduced import summed_rupture_rate
from ...grain.rupture import rupture_time
from ...numerics.quadrature import SQRT_MAP
from ...physics import qmodel
from ...physics.scene import Scene
from ...physics.sizes import layer_thickness_by_volume, traction_factor
from ...surface.analytic import SIZE_NODES, grain_scene, law_density_du, log_combine_sizes

__all__ = ["FIT_MODELS", "RowModel", "log_erosion_rate", "layer_thickness_of"]

#: Rupture-time models the fit can use.
FIT_MODELS = ("summed", "exact")


@dataclass
class RowModel:
    """``ln E_s`` of one scene as a function of its mean force, without rebuilding the scene.

    ``E_s`` is eq. (5) of Lefebvre & Jop with the force law of eq. (6) and the rupture time
    ``rupture`` (module docstring); only the mean force changes between calls, so the scene's
    derived quantities are computed once.

    Parameters
    ----------
    scene : Scene
        The row's scene; with ``flow.mean_force = "bagnold"`` its mean force is
        ``reference_mean_force * scale``.
    rupture : {"summed", "exact"}
        Rupture-time model (see :func:`log_erosion_rate`).
    rtol : float
        Rupture-time tolerance for ``exact`` [-].

    A polydisperse aggregate (``aggregate.size_distribution``) gives the rate of its surface
    from the rates ``E_j`` of its size nodes, as
    :func:`mcerosion.surface.analytic.analytic_erosion_rate` does: each node the one-size
    scene of its diameter (:func:`~mcerosion.surface.analytic.grain_scene`) under its own
    mean traction, the row's mean force times
    :func:`~mcerosion.physics.sizes.traction_factor` (``flow.force_scaling``), and the nodes
    combined by ``aggregate.surface`` in logarithms (the analytic rates' rule): ``ln sum w_j
    E_j`` for ``"fresh"``, ``-ln sum w_j / E_j`` (the harmonic mean) for ``"steady"``.
    :meth:`log_rate_and_layer_thickness` gives, beside ``ln E``, the layer thickness that
    converts ``E`` to the paper's ``E_D`` (:func:`layer_thickness_of`: by volume with mixed
    sizes and ``aggregate.layer_thickness = "grain"``, which depends on the force).

    Attributes
    ----------
    scale : float or None
        The row's mean force over the standard flow's (the Bagnold ratio ``rho d / (rho_std
        d_std)``) [-], or None when the scene's mean force is fixed.
    log_exposure : float
        ``ln(alpha T / 2 pi)``, the exposure per revolution in seconds [ln s].
    threshold : float
        Force above which a bridge breaks [N]: ``F_cap`` (summed) or the force at contact
        (exact).
    thickness_by_volume : bool
        Whether the layer thickness depends on the force (mixed sizes with
        ``aggregate.layer_thickness = "grain"``: :func:`layer_thickness_of`).
    """

    scene: Scene
    rupture: str = "summed"
    rtol: float = 1e-8

    def __post_init__(self):
        if self.rupture not in FIT_MODELS:
            raise ValueError(f"model = {self.rupture!r} is not allowed: one of "
                             f"{', '.join(FIT_MODELS)}")
        if self.scene.model.extraction != "normal":
            raise ValueError(f"model.extraction = {self.scene.model.extraction!r} is not "
                             "allowed in the fit: its model is the analytic rate, which the "
                             "normal extraction has alone")
        if self.scene.aggregate.neighbours != "same":
            raise ValueError(f"aggregate.neighbours = {self.scene.aggregate.neighbours!r} is "
                             "not allowed in the fit: its model is the analytic rate, which "
                             "neighbours of each grain's own size ('same') have alone")
        d = self.scene.derived
        flow = self.scene.flow
        self.scale = (flow.mean_force_value / flow.reference_mean_force
                      if flow.mean_force == "bagnold" else None)
        self.log_exposure = math.log(self.scene.drum.exposure)
        self.threshold = d.capillary_force if self.rupture == "summed" else d.threshold_force
        # a polydisperse aggregate: its size nodes, as in
        # mcerosion.surface.analytic.analytic_erosion_rate, as (ln weight, traction factor,
        # model) triples; each node's mean force is the row's times its traction factor
        self.sizes = []
        self.diameters, self.weights = np.zeros(0), np.zeros(0)
        agg = self.scene.aggregate
        if agg.size_distribution != "mono":
            diameters, weights = agg.sizes.nodes(SIZE_NODES)
            factors = traction_factor(self.scene, diameters)
            self.diameters = np.asarray(diameters, dtype=np.float64)
            self.weights = np.asarray(weights, dtype=np.float64)
            self.sizes = [(math.log(w), float(k), RowModel(grain_scene(self.scene, dia),
                                                           self.rupture, self.rtol))
                          for dia, w, k in zip(diameters, weights, factors)]
        self.thickness_by_volume = bool(self.sizes) and agg.layer_thickness == "grain"

    def mean_force(self, reference_mean_force: float) -> float:
        """The row's mean force [N] for a standard-flow mean force ``reference_mean_force`` [N]."""
        if self.scale is None:
            return self.scene.derived.mean_force
        return reference_mean_force * self.scale

    def log_rate_at_mean_force(self, mean_force: float) -> float:
        """``ln E_s`` [ln(layers per revolution)] at the row's mean force ``mean_force`` [N].

        Eq. (5) of Lefebvre & Jop in ``u = (f - F_th)/F0``, ``F0`` the scene's force law's
        scale at ``mean_force`` (``mean_force/3`` for the default Gamma(3),
        :func:`mcerosion.physics.qmodel.force_scale_of`), on the
        :data:`~mcerosion.numerics.quadrature.SQRT_MAP` rule; ``-inf`` when no force breaks a
        bridge.
        """
        if self.sizes:
            return self._combine(self._node_log_rates(mean_force))
        law, shape = self.scene.flow.force_law, self.scene.flow.force_shape
        f0 = qmodel.force_scale_of(mean_force, law, shape)
        u = SQRT_MAP.u
        force = self.threshold + f0 * u
        if self.rupture == "summed":
            rate = summed_rupture_rate(self.scene.derived, f0 * u)  # 1 / t_rupt [1/s]
        else:
            with np.errstate(divide="ignore"):
                rate = 1.0 / rupture_time(self.scene, force, model="full", rtol=self.rtol)
        density = law_density_du(force, f0, u, self.threshold / f0, law, shape)
        # the weights formed as in mcerosion.surface.analytic, so the two agree to the bit
        total = float(np.sum(density * rate * 2.0 * SQRT_MAP.v * SQRT_MAP.w))
        if not total > 0.0:
            return -math.inf
        return self.log_exposure - self.threshold / f0 + math.log(total)

    def _node_log_rates(self, mean_force: float) -> np.ndarray:
        """``ln E_j`` of the size nodes at the row's mean force ``mean_force`` [N], each under
        its own traction ``mean_force`` times its traction factor."""
        return np.array([part.log_rate_at_mean_force(mean_force * k)
                         for _, k, part in self.sizes])

    def _combine(self, node_logs: np.ndarray) -> float:
        """``ln E`` of the surface from the nodes' ``ln E_j`` (``aggregate.surface``), by the
        analytic rates' own rule (:func:`mcerosion.surface.analytic.combine_sizes` in
        logarithms)."""
        log_w = np.array([log_w for log_w, _, _ in self.sizes])
        return log_combine_sizes(self.scene, log_w, node_logs)

    def __call__(self, reference_mean_force: float) -> float:
        """``ln E_s`` [ln(layers per revolution)] at the standard-flow mean force
        ``reference_mean_force`` [N]."""
        return self.log_rate_at_mean_force(self.mean_force(reference_mean_force))

    def log_rate_and_layer_thickness(self, reference_mean_force: float) -> tuple[float, float]:
        """``(ln E_s, ell)`` at the standard-flow mean force ``reference_mean_force`` [N]:
        ``ln E_s`` as :meth:`__call__` and the layer thickness ``ell`` [m] that turns it into
        the paper's ``E_D = 2 ell E / d`` (:func:`layer_thickness_of` from the same node
        rates); ``ell`` is ``aggregate.layer_thickness_value`` unless
        ``thickness_by_volume``."""
        mean_force = self.mean_force(reference_mean_force)
        if not self.thickness_by_volume:
            return (self.log_rate_at_mean_force(mean_force),
                    self.scene.aggregate.layer_thickness_value)
        node_logs = self._node_log_rates(mean_force)
        return self._combine(node_logs), _thickness_from_logs(self.scene, self.diameters,
                                                              self.weights, node_logs)


def log_erosion_rate(scene: Scene, *, rupture: str = "summed", rtol: float = 1e-8) -> float:
    """Natural log of the analytic erosion rate ``E_s`` (eq. (5) of Lefebvre & Jop)
    [ln(layers per revolution)].

    The same quadrature as :func:`mcerosion.surface.analytic.analytic_erosion_rate`
    (``method="quadrature"``), with ``exp(-F_th/F0)`` kept as its exponent, so it stays finite
    where ``E_s`` underflows (``F_th/F0 > 700``).

    Parameters
    ----------
    scene : Scene
    rupture : {"summed", "exact"}
        ``summed``: the paper's summed rupture time (eqs. (8)-(9)), threshold ``F_cap``;
        ``exact``: the full model under the scene's laws, threshold the capillary force at
        contact.
    rtol : float
        Rupture-time tolerance for ``exact`` [-].

    Returns
    -------
    float
        ``ln E_s``; ``-inf`` when no force breaks a bridge.
    """
    row = RowModel(scene, rupture, rtol)
    return row.log_rate_at_mean_force(scene.derived.mean_force)


def layer_thickness_of(scene: Scene, diameters, weights, rates) -> float:
    """The layer thickness ``ell`` [m] of ``scene`` from the rates ``rates`` of its size nodes
    (``diameters`` [m], ``weights``): ``aggregate.layer_thickness_value`` for one size or a
    given thickness, else (mixed sizes, ``aggregate.layer_thickness = "grain"``) by volume on
    the scene's surface, :func:`mcerosion.physics.sizes.layer_thickness_by_volume` (the rule
    of :attr:`mcerosion.studies.run.RunResult.layer_thickness`). Only the ratios of the rates
    matter."""
    agg = scene.aggregate
    if agg.layer_thickness != "grain" or agg.size_distribution == "mono":
        return agg.layer_thickness_value
    return layer_thickness_by_volume(agg.surface, diameters, weights, rates)


def _thickness_from_logs(scene: Scene, diameters, weights, node_logs: np.ndarray) -> float:
    """:func:`layer_thickness_of` from the nodes' ``ln E_j``, scaled by their largest (only
    the ratios matter), so that rates below the smallest float keep their proportions."""
    top = float(np.max(node_logs))
    if not math.isfinite(top):  # no size erodes: the surface keeps its composition
        rates = np.ones_like(node_logs)
    else:
        rates = np.exp(node_logs - top)
    return layer_thickness_of(scene, diameters, weights, rates)
