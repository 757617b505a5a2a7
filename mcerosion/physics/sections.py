"""The five sections of a scene (:class:`~mcerosion.physics.scene.Scene`), each a frozen
dataclass with SI fields that validates itself at construction.

Each field is checked on its own (type, finiteness, sign, its range), then the section's fields
together; a failed check raises one :class:`SceneError` naming the input the user gave (see
:func:`blame_input`; the error, the checks and the naming:
:mod:`mcerosion.physics.section_checks`). The scene as a whole is checked by
:class:`~mcerosion.physics.scene.Scene`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from .capillary import CAPILLARY_LAWS, RUPTURE_DISTANCE_LAWS
from .constants import GRAVITY, MAX_LIQUID_CONTENT
from .presets import LIQUIDS, MATERIALS
from .qmodel import FORCE_LAWS, MAX_GAMMA_SHAPE, force_scale_of
from .section_checks import (
    GIVEN_INPUTS,
    SceneError,
    Section,
    blame_input,
    check_choice,
    check_in_range,
    check_positive,
    preset_note,
)
from .sizes import (
    FORCE_SCALINGS,
    NEIGHBOURS,
    SIZE_DISTRIBUTIONS,
    SIZE_WEIGHTINGS,
    SURFACES,
    SizeDistribution,
    size_distribution,
)
from .viscous import VISCOUS_LAWS

__all__ = ["SceneError", "Aggregate", "Liquid", "Flow", "Drum", "Model", "HEALINGS",
           "EXTRACTIONS"]

#: What a stretched bridge does while the traction cannot pull it on (``model.healing``).
HEALINGS = ("retract", "ratchet")
#: How the traction pulls a grain out of the surface (``model.extraction``).
EXTRACTIONS = ("normal", "pivot")
#: Densest sphere packing, pi / (3 sqrt 2) [-].
_MAX_PACKING = math.pi / (3.0 * math.sqrt(2.0))


# --------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------
# The five sections are alike in shape (fields, docstring, _check): each holds its own fields,
# defaults and ranges, checked by the one Section mixin.
_STD_GRAIN = MATERIALS["glass-200-400"]
_STD_LIQUID = LIQUIDS["silicone-v100"]


@dataclass(frozen=True)
class Aggregate(Section):
    """The wet aggregate.

    Parameters
    ----------
    material : str
        Preset name (:data:`mcerosion.physics.presets.MATERIALS`), informative once the values
        are set.
    grain_radius : float
        Radius ``r`` of the aggregate's grains [m].
    grain_density : float
        Density of the grains' solid [kg/m^3].
    liquid_content : float
        ``W``, liquid volume over aggregate volume [-], in (0, 0.024].
    packing_fraction : float
        Solid volume fraction ``phi`` [-], in (0, 0.74].
    roughness : float
        ``delta``, closest approach of two grains [m]; bridges stretch from ``s = delta``.
    diameter : float
        Initial aggregate diameter ``D0`` [m].
    layer_thickness : float or "grain"
        ``ell``, the thickness of one eroded layer [m]: the model's erosion rate ``E`` counts
        grains eroded per surface site per revolution, and removing one layer from every site
        shrinks the aggregate's diameter by ``2 ell``, so ``D = D0 - 2 ell E t/T`` and the
        paper's rate (Lefebvre & Jop, eq. (1), ``(D - D0)/d = -E_D t/T``, ``d`` the flowing
        grains' diameter) is ``E_D = 2 ell E / d``. ``"grain"`` (default): one aggregate grain
        diameter, ``2 grain_radius``, so it follows the radius. The resolved value is
        :attr:`layer_thickness_value`. It sets ``D(t)`` and ``E_D`` only, not ``E``. With
        mixed sizes (``size_distribution`` other than ``"mono"``) ``"grain"`` is resolved by
        volume in a run (:func:`mcerosion.physics.sizes.layer_thickness_by_volume`): a
        removed grain of diameter ``d_i`` takes its own volume, so the surface recedes per
        eroded grain per site by ``ell = sum q_i d_i^3 / sum s_i d_i^2``, ``q_i`` the shares
        of the eroded grains (``p_i`` at steady state, ``p_i E_i / sum p E`` from a fresh
        surface) and ``s_i`` the surface's composition (``surface``); it is ``2 r`` for one
        size. A number keeps its meaning: the recession per eroded grain per site [m].
    size_distribution : {"mono", "uniform", "lognormal"}
        The grains' sizes (:mod:`mcerosion.physics.sizes`). ``"mono"`` (default): every grain
        of radius ``grain_radius``. ``"uniform"``: diameters uniform in [``size_min``,
        ``size_max``] by number or by mass (``size_weighting``). ``"lognormal"``: median
        ``size_median``, geometric standard deviation ``size_gsd``, truncated at
        ``median * gsd^(+-3)``. Other than ``"mono"``, ``grain_radius`` is the median grain's
        radius, set from the distribution (a given value that differs is refused), and it sets
        the derived quantities, the layer thickness and the diameter rate; each eroding grain
        draws its own size, which enters its forces and mass.
    size_min, size_max : float
        Smallest and largest diameter of ``"uniform"`` [m]; a material preset that names a
        sieve range (``glass-200-400``: 200-400 um, ``glass-800-1000`` and ``phonolite``:
        0.8-1 mm, ``glass-1000-1300``: 1-1.3 mm) sets them.
    size_weighting : {"number", "mass"}
        What ``"uniform"`` is uniform in: grain numbers (default) or sieved mass (the number
        density then falls as ``d^-3``).
    size_median : float
        Median diameter of ``"lognormal"`` [m] (by number); presets set their nominal size.
    size_gsd : float
        Geometric standard deviation of ``"lognormal"`` [-], in [1, 3].
    neighbours : {"same", "random"}
        Sizes of a grain's bridge partners: ``"same"`` (default), each the grain's own size, so
        that each grain is a monodisperse grain of its own radius; ``"random"``, each drawn
        from the size distribution, so that each bridge has its own radius, volume and
        rupture distance and the bridges break one by one
        (:mod:`mcerosion.grain.neighbours`; the quasi-static Monte Carlo only, with a size
        distribution other than ``"mono"``).
    surface : {"steady", "fresh"}
        Which surface of mixed sizes the rate is that of (``docs/physics.md``, "A surface of
        mixed grains"). A surface site keeps its grain until it erodes, and the grain beneath,
        a draw from the aggregate, takes its place. ``"steady"`` (default): the surface that
        erosion leaves, where each size leaves in proportion to its share ``p_i`` of the
        aggregate (``s_i E_i = p_i R``), so its composition is ``s_i`` proportional to
        ``p_i / E_i`` (enriched in the slow sizes) and its rate the harmonic mean ``R = 1 /
        sum p_i / E_i`` (Parker 1990; Wilcock & Crowe 2003). ``"fresh"``: the surface of the
        aggregate's own composition, as at ``t = 0``, whose rate is the arithmetic mean
        ``sum p_i E_i`` (the larger, by Jensen's inequality). ``E_i`` is the rate, in grains
        per site per revolution, of a site holding a grain of size ``i``. No effect on one
        size.
    """

    material: str = "glass-200-400"
    grain_radius: float = _STD_GRAIN["grain_radius"]
    grain_density: float = _STD_GRAIN["grain_density"]
    liquid_content: float = 0.003
    packing_fraction: float = 0.6
    roughness: float = 1e-7
    diameter: float = 0.03
    layer_thickness: float | str = "grain"
    size_distribution: str = "mono"
    size_min: float = _STD_GRAIN["size_min"]
    size_max: float = _STD_GRAIN["size_max"]
    size_weighting: str = "number"
    size_median: float = _STD_GRAIN["size_median"]
    size_gsd: float = 1.2
    neighbours: str = "same"
    surface: str = "steady"
    _name = "aggregate"

    def _check(self, key, value):
        name = f"aggregate.{key}"
        if key == "material":
            return check_choice(name, value, MATERIALS)
        if key == "size_distribution":
            return check_choice(name, value, SIZE_DISTRIBUTIONS)
        if key == "size_weighting":
            return check_choice(name, value, SIZE_WEIGHTINGS)
        if key == "neighbours":
            return check_choice(name, value, NEIGHBOURS)
        if key == "surface":
            return check_choice(name, value, SURFACES)
        if key == "size_gsd":
            return check_in_range(name, value, 1.0, 3.0)
        if key == "layer_thickness" and isinstance(value, str):
            if value != "grain":
                raise SceneError(name, value, "a thickness > 0 [m] or 'grain' (one aggregate "
                                              "grain diameter, 2 aggregate.grain_radius)")
            return value
        if key == "liquid_content":
            return check_in_range(name, value, 0.0, MAX_LIQUID_CONTENT, low_open=True,
                             unit=" (pairwise bridges only)")
        if key == "packing_fraction":
            return check_in_range(name, value, 0.0, round(_MAX_PACKING, 4), low_open=True)
        return check_positive(name, value)

    @property
    def layer_thickness_value(self) -> float:
        """``ell``, the thickness of one eroded layer [m], ``"grain"`` resolved to one grain
        diameter ``2 grain_radius``."""
        if self.layer_thickness != "grain":
            return float(self.layer_thickness)
        return 2.0 * self.grain_radius

    @property
    def sizes(self) -> SizeDistribution:
        """The grains' size distribution (:class:`mcerosion.physics.sizes.SizeDistribution`)."""
        return size_distribution(self)

    def _check_together(self) -> None:
        self._check_sizes()
        if self.diameter > 2.0 * self.grain_radius:
            return
        blamed = blame_input(("aggregate.diameter", "aggregate.grain_radius"))
        if blamed == "aggregate.grain_radius":
            raise SceneError("aggregate.grain_radius", self.grain_radius,
                             "must be below half the aggregate's diameter, aggregate.diameter "
                             f"/ 2 = {0.5 * self.diameter:g} m"
                             + preset_note("aggregate.grain_radius"))
        raise SceneError("aggregate.diameter", self.diameter,
                         f"must exceed one grain, 2 r = {2 * self.grain_radius:g} m"
                         + preset_note("aggregate.diameter"))


    def _check_sizes(self) -> None:
        """``size_min <= size_max``; other than ``"mono"``, ``grain_radius`` set to the median
        grain's radius (refused if the user gave one that differs)."""
        if self.size_distribution == "uniform" and self.size_min > self.size_max:
            parameter = blame_input(("aggregate.size_min", "aggregate.size_max"))
            other = "size_max" if parameter.endswith("min") else "size_min"
            relation = "at most" if other == "size_max" else "at least"
            raise SceneError(parameter, getattr(self, parameter.split(".")[1]),
                             f"must be {relation} aggregate.{other} = {getattr(self, other):g} m"
                             + preset_note(parameter))
        if self.size_distribution == "mono":
            return
        radius = 0.5 * size_distribution(self).median
        given = GIVEN_INPUTS.get() or {}
        if ("aggregate.grain_radius" in given and given["aggregate.grain_radius"] is None
                and not math.isclose(self.grain_radius, radius, rel_tol=1e-12)):
            raise SceneError("aggregate.grain_radius", self.grain_radius,
                             f"is set by aggregate.size_distribution = "
                             f"{self.size_distribution!r}: the median grain's radius, "
                             f"{radius:g} m (leave it out)")
        object.__setattr__(self, "grain_radius", radius)


@dataclass(frozen=True)
class Liquid(Section):
    """The liquid of the bridges.

    Parameters
    ----------
    name : str
        Preset name (:data:`mcerosion.physics.presets.LIQUIDS`).
    viscosity : float
        Dynamic viscosity ``eta`` [Pa s].
    surface_tension : float
        Surface tension ``gamma`` [N/m].
    contact_angle_deg : float
        Contact angle ``theta`` [deg], in [0, 90).
    density : float
        Liquid density [kg/m^3].
    """

    name: str = "silicone-v100"
    viscosity: float = _STD_LIQUID["viscosity"]
    surface_tension: float = _STD_LIQUID["surface_tension"]
    contact_angle_deg: float = _STD_LIQUID["contact_angle_deg"]
    density: float = _STD_LIQUID["density"]
    _name = "liquid"

    def _check(self, key, value):
        name = f"liquid.{key}"
        if key == "name":
            return check_choice(name, value, LIQUIDS)
        if key == "contact_angle_deg":
            return check_in_range(name, value, 0.0, 90.0, high_open=True, unit=" deg")
        return check_positive(name, value)

    @property
    def contact_angle(self) -> float:
        """Contact angle [rad]."""
        return math.radians(self.contact_angle_deg)


@dataclass(frozen=True)
class Flow(Section):
    """The dry flowing grains and the forces they exert.

    Parameters
    ----------
    material : str
        Preset name (:data:`mcerosion.physics.presets.MATERIALS`).
    grain_diameter : float
        Diameter ``d`` of the flowing grains [m].
    grain_density : float
        Density ``rho`` of the flowing grains [kg/m^3].
    mean_force : float or "bagnold"
        Mean traction ``F`` on a surface grain [N]; ``"bagnold"`` scales
        ``reference_mean_force`` from the standard flow (glass, d = 300 um, 2500 kg/m^3) by
        ``rho d``, as the paper does.
    reference_mean_force : float
        Mean force of the standard flow [N]; the paper's master-curve fit is 7.1e-5 N.
    correlation_time : float or "flow"
        ``tau_c``, how long a force lasts [s] (Gardel et al.: about 10 ms). ``"flow"``: the
        inertial time of the flowing grains, ``tau_c = d / sqrt(g d) = sqrt(d / g)`` (the time
        a grain of the flow takes to move by its own diameter at the velocity scale
        ``sqrt(g d)``; 5.5 ms for d = 300 um), a dimensional estimate, not a measurement. The
        resolved value is :attr:`correlation_time_value`.
    force_source : {"gamma", "lattice"}
        Where forces come from: independent draws from the force law ``force_law`` (the name
        ``"gamma"`` stays for either law), or loads of a simulated q-model lattice whose sites
        pass their load to ``force_shape`` neighbours (its limit is the Gamma law of that
        shape; the lattice needs ``force_law = "gamma"`` and ``force_shape >= 2``).
    force_law : {"gamma", "exponential-tail"}
        The law of the traction on a surface grain, of mean ``F`` in both cases
        (:mod:`mcerosion.physics.qmodel`, ``docs/physics.md``, "The force law"). ``"gamma"``
        (default): the q-model's stationary law with ``k = force_shape`` neighbours, ``P(f) =
        f^(k-1) e^(-f/F0) / ((k-1)! F0^k)``, ``F0 = F/k`` (``k = 3``: the paper's ``f^2
        e^(-f/F0)/(2 F0^3)``). ``"exponential-tail"``: the empirical law of Mueth, Jaeger &
        Nagel (1998) for static packings, ``a (1 - b e^(-x^2)) e^(-beta x)`` with ``x = f/F1``,
        ``b = 0.75`` and ``beta = 1.5`` as published, ``a`` and ``F1`` set so that it is
        normalised with mean ``F`` exactly (``a = 3.03287``, ``F1 = F/0.977053``); its tail is
        ``e^(-1.466 f/F)``.
    force_shape : int
        ``k``, the Gamma law's shape: the number of neighbours a q-model site passes its load to
        (default 3, the paper's law). An integer in [1, 32], so that a draw is the sum of ``k``
        unit exponentials and the law's tail ``f > F_th`` (drawn by the tail sampling) is an
        exact finite mixture of Gamma(j), j = 1..k. Not used by ``"exponential-tail"``.
    renewal : {"fixed", "exponential"}
        Force durations in the time-domain simulation: all ``tau_c``, or exponential of mean
        ``tau_c``.
    grains_per_pulse : int or "unlimited"
        Time-domain simulation only: how many grains one force pulse (one constant-force
        segment) may break off a site. ``"unlimited"`` (default): after a rupture the next
        grain of the site starts at contact under the same force for the rest of the pulse,
        as if the flowing grain that pushes kept its grip. A positive integer ``n``: after
        the ``n``-th rupture the site waits for the next force, as when the pushing grain of
        the flow is carried away with the grain it broke off (``1``: one grain per pulse at
        most).
    force_scaling : {"cross-section", "none"}
        How the mean traction on a surface grain depends on its diameter ``d`` with mixed sizes
        (``aggregate.size_distribution``). ``"cross-section"`` (default): ``F (d /
        d_median)^2``, ``d_median`` the aggregate's median diameter, since the flow's stress
        acts on the grain's exposed cross-section (the paper's own estimate of ``F`` is a
        stress times a grain's cross-section); the q-model's law keeps its shape, so every
        grain's force scale scales the same way. ``"none"``: ``F`` for every size.
        :func:`mcerosion.physics.sizes.traction_factor` states the rule. No effect on one
        size.
    """

    material: str = "glass-200-400"
    grain_diameter: float = 2.0 * _STD_GRAIN["grain_radius"]
    grain_density: float = _STD_GRAIN["grain_density"]
    mean_force: float | str = "bagnold"
    reference_mean_force: float = 7.1e-5
    correlation_time: float | str = 0.01
    force_source: str = "gamma"
    force_law: str = "gamma"
    force_shape: int = 3
    renewal: str = "fixed"
    grains_per_pulse: int | str = "unlimited"
    force_scaling: str = "cross-section"
    _name = "flow"

    def _check(self, key, value):
        name = f"flow.{key}"
        if key == "material":
            return check_choice(name, value, MATERIALS)
        if key == "force_source":
            return check_choice(name, value, ("gamma", "lattice"))
        if key == "force_law":
            return check_choice(name, value, FORCE_LAWS)
        if key == "force_shape":
            if (isinstance(value, bool) or not isinstance(value, numbers.Integral)
                    or not 1 <= value <= MAX_GAMMA_SHAPE):
                raise SceneError(name, value, f"an integer in [1, {MAX_GAMMA_SHAPE}] (the Gamma "
                                              "law's shape, the q-model's number of neighbours)")
            return int(value)
        if key == "renewal":
            return check_choice(name, value, ("fixed", "exponential"))
        if key == "force_scaling":
            return check_choice(name, value, FORCE_SCALINGS)
        if key == "mean_force" and isinstance(value, str):
            if value != "bagnold":
                raise SceneError(name, value, "a force > 0 [N] or 'bagnold'")
            return value
        if key == "correlation_time" and isinstance(value, str):
            if value != "flow":
                raise SceneError(name, value, "a time > 0 [s] or 'flow'")
            return value
        if key == "grains_per_pulse":
            if isinstance(value, str) and value == "unlimited":
                return value
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise SceneError(name, value, "an integer >= 1 or 'unlimited'")
            return int(value)
        return check_positive(name, value)

    def _check_together(self) -> None:
        if self.force_source != "lattice":
            return
        if self.force_law != "gamma":
            if blame_input(("flow.force_law", "flow.force_source")) == "flow.force_source":
                raise SceneError("flow.force_source", self.force_source,
                                 "'gamma' with flow.force_law = 'exponential-tail' (a q-model "
                                 "lattice gives the Gamma law)" + preset_note("flow.force_source"))
            raise SceneError("flow.force_law", self.force_law,
                             "'gamma' with flow.force_source = 'lattice' (the lattice's loads "
                             "tend to the Gamma law; use flow.force_source = 'gamma' to draw "
                             "from the exponential-tail law)" + preset_note("flow.force_law"))
        if self.force_shape < 2:
            if blame_input(("flow.force_shape", "flow.force_source")) == "flow.force_source":
                raise SceneError("flow.force_source", self.force_source,
                                 "'gamma' with flow.force_shape = 1 (a lattice site passes its "
                                 "load to force_shape >= 2 neighbours)"
                                 + preset_note("flow.force_source"))
            raise SceneError("flow.force_shape", self.force_shape,
                             f"an integer in [2, {MAX_GAMMA_SHAPE}] with flow.force_source = "
                             "'lattice' (a site passes its load to force_shape >= 2 neighbours)"
                             + preset_note("flow.force_shape"))

    @property
    def force_scale_value(self) -> float:
        """``F0`` [N], the force scale of the force law: the e-folding force of its tail,
        ``P(f) ~ e^(-f/F0)``; ``F/k`` for the Gamma law, ``F/1.46558`` for the exponential-tail
        law (:func:`mcerosion.physics.qmodel.force_scale_of`)."""
        return force_scale_of(self.mean_force_value, self.force_law, self.force_shape)

    @property
    def correlation_time_value(self) -> float:
        """``tau_c`` [s], ``"flow"`` resolved to the flowing grains' inertial time
        ``sqrt(d / g)`` (a dimensional estimate)."""
        if self.correlation_time != "flow":
            return float(self.correlation_time)
        return math.sqrt(self.grain_diameter / GRAVITY)

    @property
    def mean_force_value(self) -> float:
        """Mean traction on a surface grain [N], the Bagnold scaling resolved."""
        if self.mean_force != "bagnold":
            return float(self.mean_force)
        std_d = 2.0 * _STD_GRAIN["grain_radius"]
        std_rho = _STD_GRAIN["grain_density"]
        scale = (self.grain_density * self.grain_diameter) / (std_rho * std_d)
        return self.reference_mean_force * scale


@dataclass(frozen=True)
class Drum(Section):
    """The rotating drum.

    Parameters
    ----------
    period : float
        Rotation period ``T`` [s].
    erosion_angle : float
        ``alpha``, the arc of the aggregate's perimeter under the flow [rad], in (0, 2 pi].
        Not given in the paper; pi/2 by default.
    """

    period: float = 24.0
    erosion_angle: float = 0.5 * math.pi
    _name = "drum"

    @property
    def exposure(self) -> float:
        r"""Time per revolution that a point of the aggregate's surface spends under the flow
        [s]:

        .. math:: t_\mathrm{exp} = \frac{\alpha T}{2 \pi}

        (the prefactor of the erosion rate, eq. (5) of Lefebvre & Jop).
        """
        return self.erosion_angle * self.period / (2.0 * math.pi)

    def _check(self, key, value):
        if key == "erosion_angle":
            return check_in_range("drum.erosion_angle", value, 0.0, 2.0 * math.pi, low_open=True,
                             unit=" rad")
        return check_positive(f"drum.{key}", value)


@dataclass(frozen=True)
class Model(Section):
    """Which force laws the scene uses.

    Parameters
    ----------
    capillary : {"constant", "willett-simple", "willett-full", "rabinovich"}
        Capillary force law (:mod:`mcerosion.physics.capillary`); default ``willett-full``.
    rupture_distance : {"willett", "lian"}
        Rupture distance law.
    viscous : {"reynolds", "pitois"}
        Lubrication law.
    healing : {"retract", "ratchet"}
        Time-domain simulation only: what a stretched bridge does while the traction is below
        the capillary force at its current gap (between force pulses, and out of the flow).
        ``"retract"`` (default): the full bridge equation, the capillary force pulls the grain
        back towards contact (the bridge heals). ``"ratchet"``: the gap never decreases; the
        grain holds where it is, at rest, as friction or a caging neighbour would hold it, and
        the next pulse that beats the capillary force there pulls it on from that gap.
    extraction : {"normal", "pivot"}
        How the traction pulls a grain out. ``"normal"`` (default): along the surface normal,
        all ``N_c`` bridges stretched by the same gap. ``"pivot"``: the grain rolls about its
        downstream contact (pivot-angle models of entrainment, Wiberg & Smith 1987), each of
        its integer number of bridges stretched in proportion to its lever arm and broken in
        turn (:mod:`mcerosion.grain.pivot`); quasi-static mode, one grain size, Monte
        Carlo only (no analytic rate).
    """

    capillary: str = "willett-full"
    rupture_distance: str = "willett"
    viscous: str = "reynolds"
    healing: str = "retract"
    extraction: str = "normal"
    _name = "model"

    def _check(self, key, value):
        allowed = {
            "capillary": CAPILLARY_LAWS,
            "rupture_distance": RUPTURE_DISTANCE_LAWS,
            "viscous": VISCOUS_LAWS,
            "healing": HEALINGS,
            "extraction": EXTRACTIONS,
        }[key]
        return check_choice(f"model.{key}", value, allowed)


#: The sections by their name in a scene file.
SECTIONS = {"aggregate": Aggregate, "liquid": Liquid, "flow": Flow, "drum": Drum, "model": Model}
