"""The rolling grain's geometry: its pocket's bridges and lever arms, and its thresholds.

The model, its kinematics and its thresholds are in :mod:`mcerosion.grain.pivot` (module
docstring), which integrates the roll and the pull-off on what this module holds:
:class:`PivotGeometry` (a batch of grains' bridges and lever arms, padded), drawn by
:func:`pivot_geometry` from :mod:`mcerosion.physics.pocket` and checked by
:func:`check_geometry`; the rolling and pull-off thresholds (:func:`pivot_thresholds`,
:func:`pivot_threshold`); and the pull-off phase as a geometry of its own
(:func:`pull_off_geometry`). :mod:`mcerosion.grain.neighbours` builds its bridges of other sizes
as a :class:`PivotGeometry` too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics import pocket
from ..physics.capillary import capillary_force

__all__ = ["PivotGeometry", "pivot_geometry", "pivot_threshold", "pivot_thresholds",
           "pull_off_geometry", "check_geometry", "check_indices", "bridges_si", "pivot_slots",
           "subset_geometry", "MAX_BRIDGES"]

#: Width of the padded per-bridge arrays.
MAX_BRIDGES = pocket.MAX_BRIDGES


@dataclass(frozen=True)
class PivotGeometry:
    """Bridges and lever arms of a batch of grains (padded arrays, ``K`` slots per grain).

    Attributes
    ----------
    count : ndarray of int, shape (B,)
        Bridges of each grain, the pivot's included.
    lever : ndarray, shape (B, K)
        Lever arm ``l_k`` of each bridge about the pivot axis [m], ``>= 0``; 0 for the pivot's
        bridge and for the slots from ``count`` on.
    drive_lever : ndarray, shape (B,)
        Lever arm ``l_f`` of the traction [m], ``> 0``.
    inertia : ndarray, shape (B,)
        Moment of inertia about the pivot axis [kg m^2], ``> 0``.
    weight, radius, volume, rupture_distance : ndarray, shape (B, K), or None
        Per bridge: multiplicity ``q_k`` [-] (default 1), reduced radius ``R_k`` [m] (default
        the grain radius), volume [m^3] and rupture distance [m] (default the scene's).
    directions : ndarray, shape (B, K, 3), or None
        Contact directions (unit vectors, flow frame of :mod:`mcerosion.physics.pocket`), where
        drawn.
    crowded : ndarray of bool, shape (B,), or None
        Pockets where some contacts are closer than 60 degrees (see
        :mod:`mcerosion.physics.pocket`).
    """

    count: np.ndarray
    lever: np.ndarray
    drive_lever: np.ndarray
    inertia: np.ndarray
    weight: np.ndarray | None = None
    radius: np.ndarray | None = None
    volume: np.ndarray | None = None
    rupture_distance: np.ndarray | None = None
    directions: np.ndarray | None = None
    crowded: np.ndarray | None = None

    @property
    def size(self) -> int:
        """Grains in the batch."""
        return int(np.shape(self.count)[0])


def check_indices(indices) -> np.ndarray:
    """``indices`` as a 1-d integer array of grain indices in ``[0, 2**32)``, else ValueError."""
    arr = np.asarray(indices)
    if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"indices = {indices!r} is not allowed: a 1-d array of integer grain "
                         "indices")
    if arr.size and (arr.min() < 0 or arr.max() >= 2**32):
        bad = arr[(arr < 0) | (arr >= 2**32)][0]
        raise ValueError(f"indices = {int(bad)!r} is not allowed: grain indices lie in "
                         "[0, 2**32)")
    return arr


def pivot_geometry(scene, key, indices) -> PivotGeometry:
    """Pockets of the grains ``indices``: bridge counts, lever arms, drive levers, inertia.

    Drawn by :func:`mcerosion.physics.pocket.pockets_for_indices`: the count is
    ``floor(N_c)`` or ``floor(N_c) + 1`` with mean ``N_c``, the contacts are spread over the
    lower hemisphere 60 degrees apart, the pivot is the most downstream contact. Grain ``i``
    uses ``fold_in(fold_in(key, i), pocket.GEOMETRY_TAG)`` alone: the same index gives the same
    pocket in any batch, independent of the force drawn from ``fold_in(key, i)``.

    Parameters
    ----------
    scene : Scene
        The experiment (``N_c``, grain radius and mass).
    key : jax PRNG key
        Base key of the run.
    indices : array_like of int, shape (B,)
        Grain indices in ``[0, 2**32)``.

    Returns
    -------
    PivotGeometry
        ``K = MAX_BRIDGES`` slots per grain, levers in decreasing order (pivot last).
    """
    idx = check_indices(indices)
    d = scene.derived
    n_c = d.bridges_per_grain
    if not (1.0 <= n_c and math.ceil(n_c) <= MAX_BRIDGES):
        raise ValueError(f"bridges_per_grain = {n_c!r} is not allowed: the pivot geometry "
                         f"holds 1 to {MAX_BRIDGES} bridges per grain")
    r = scene.aggregate.grain_radius
    out = pocket.pockets_for_indices(key, idx, n_c, r)
    return PivotGeometry(
        count=out["count"].astype(np.int64),
        lever=out["lever"].astype(np.float64),
        drive_lever=out["drive_lever"].astype(np.float64),
        inertia=out["inertia_factor"].astype(np.float64) * d.mass * r * r,
        directions=out["directions"],
        crowded=out["crowded"],
    )


def _per_bridge(geometry: PivotGeometry, name: str, default: float) -> np.ndarray:
    value = getattr(geometry, name)
    shape = np.shape(geometry.lever)
    if value is None:
        return np.full(shape, default)
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"geometry.{name} has shape {arr.shape!r}, which is not allowed: "
                         f"the shape of geometry.lever, {shape!r}")
    return arr


def check_geometry(geometry) -> None:
    """Raise ValueError naming the first field of ``geometry`` that is not allowed."""
    if not isinstance(geometry, PivotGeometry):
        raise ValueError(f"geometry = {type(geometry).__name__} is not allowed: a "
                         "PivotGeometry (from pivot_geometry)")
    lever = np.asarray(geometry.lever, dtype=np.float64)
    count = np.asarray(geometry.count)
    if lever.ndim != 2 or lever.shape[1] < 1:
        raise ValueError(f"geometry.lever has shape {lever.shape!r}, which is not allowed: "
                         "(grains, slots)")
    b, k = lever.shape
    for name, shape in (("count", (b,)), ("drive_lever", (b,)), ("inertia", (b,))):
        if np.shape(getattr(geometry, name)) != shape:
            raise ValueError(f"geometry.{name} has shape {np.shape(getattr(geometry, name))!r}"
                             f", which is not allowed: {shape!r}, one value per grain")
    if not np.issubdtype(count.dtype, np.integer) or np.any(count < 1) or np.any(count > k):
        bad = count.ravel()[0] if not np.issubdtype(count.dtype, np.integer) else \
            count[(count < 1) | (count > k)][0]
        raise ValueError(f"geometry.count = {bad!r} is not allowed: integers from 1 to the "
                         f"slots per grain, {k}")
    if not np.all(np.isfinite(lever)) or np.any(lever < 0):
        bad = lever[~(np.isfinite(lever) & (lever >= 0))][0]
        raise ValueError(f"geometry.lever = {float(bad)!r} is not allowed: lever arms are "
                         "finite and >= 0 [m]")
    unused = np.arange(k)[None, :] >= count[:, None]
    if np.any(lever[unused] != 0):
        raise ValueError("geometry.lever is not allowed to be nonzero in the slots from "
                         "geometry.count on (padding)")
    for name in ("drive_lever", "inertia"):
        arr = np.asarray(getattr(geometry, name), dtype=np.float64)
        if not np.all(np.isfinite(arr) & (arr > 0)):
            bad = arr[~(np.isfinite(arr) & (arr > 0))][0]
            unit = "m" if name == "drive_lever" else "kg m^2"
            raise ValueError(f"geometry.{name} = {float(bad)!r} is not allowed: finite and > 0 "
                             f"[{unit}]")
    for name, unit in (("weight", "-"), ("radius", "m"), ("volume", "m^3"),
                       ("rupture_distance", "m")):
        if getattr(geometry, name) is None:
            continue
        arr = _per_bridge(geometry, name, 1.0)
        if not np.all(np.isfinite(arr) & (arr > 0)):
            bad = arr[~(np.isfinite(arr) & (arr > 0))][0]
            raise ValueError(f"geometry.{name} = {float(bad)!r} is not allowed: finite and > 0 "
                             f"[{unit}]")


def bridges_si(scene, geometry: PivotGeometry):
    """Per-bridge weight, radius [m], volume [m^3], rupture distance [m] (defaults filled)."""
    d = scene.derived
    r = scene.aggregate.grain_radius
    weight = _per_bridge(geometry, "weight", 1.0)
    radius = _per_bridge(geometry, "radius", r)
    volume = _per_bridge(geometry, "volume", d.bridge_volume)
    rupture = _per_bridge(geometry, "rupture_distance", d.rupture_distance)
    if np.any(rupture <= d.roughness):
        bad = rupture[rupture <= d.roughness][0]
        raise ValueError(f"geometry.rupture_distance = {float(bad)!r} is not allowed: it must "
                         f"exceed the roughness, {d.roughness!r} m")
    return weight, radius, volume, rupture


def pivot_thresholds(scene, geometry: PivotGeometry) -> tuple[np.ndarray, np.ndarray]:
    r"""The rolling and the pull-off threshold [N] of each grain (:mod:`mcerosion.grain.pivot`,
    module docstring).

    Rolling: the traction whose torque balances the levered bridges' at rest,

    .. math:: f_{roll}\, l_f = \sum_{l_k > 0} q_k\, l_k\, F_k(\delta),

    ``F_k`` the scene's capillary law for bridge ``k`` (its radius and volume) at contact;
    under the constant law ``f_roll = 2 pi gamma r cos(theta) sum_k l_k / l_f`` for equal
    bridges. Pull-off: the force of the pivot's bridge at contact (the bridges without a lever
    arm, those of the slots below ``count``), ``f_pull = sum_{l_k = 0} q_k F_k(delta)``; 0 for
    a geometry without such a bridge (:mod:`mcerosion.grain.neighbours`).

    Parameters
    ----------
    scene : Scene
    geometry : PivotGeometry

    Returns
    -------
    (ndarray, ndarray)
        ``f_roll`` and ``f_pull``, shape (B,) each.
    """
    check_geometry(geometry)
    weight, radius, volume, _ = bridges_si(scene, geometry)
    liquid = scene.liquid
    per_bridge = capillary_force(
        np.full(radius.shape, scene.derived.roughness), law=scene.model.capillary,
        radius=radius, volume=volume, surface_tension=liquid.surface_tension,
        contact_angle=scene.derived.contact_angle)
    lever = np.asarray(geometry.lever, dtype=np.float64)
    pivot = pivot_slots(geometry)
    torque = np.zeros(lever.shape[0])
    pull = np.zeros(lever.shape[0])
    for k in range(lever.shape[1]):  # term by term, so a grain's value is that of any batch
        torque = torque + np.where(lever[:, k] > 0, weight[:, k] * lever[:, k]
                                   * per_bridge[:, k], 0.0)
        pull = pull + np.where(pivot[:, k], weight[:, k] * per_bridge[:, k], 0.0)
    return torque / np.asarray(geometry.drive_lever, dtype=np.float64), pull


def pivot_threshold(scene, geometry: PivotGeometry) -> np.ndarray:
    """Threshold force [N] of each grain: the larger of its rolling and pull-off thresholds
    (:func:`pivot_thresholds`). Forces at or below it never free the grain: at or below the
    rolling threshold they do not move it (status ``below threshold``), between the two they
    roll it over its pivot neighbour and leave it held by that bridge (status ``stuck``).

    Parameters
    ----------
    scene : Scene
    geometry : PivotGeometry

    Returns
    -------
    ndarray, shape (B,)
    """
    rolling, pull = pivot_thresholds(scene, geometry)
    return np.maximum(rolling, pull)


def pivot_slots(geometry: PivotGeometry) -> np.ndarray:
    """Mask ``(B, K)`` of the bridges without a lever arm among the slots in use: the pivot's."""
    lever = np.asarray(geometry.lever, dtype=np.float64)
    count = np.asarray(geometry.count)
    used = np.arange(lever.shape[1])[None, :] < count[:, None]
    return used & (lever == 0)


def pull_off_geometry(scene, geometry: PivotGeometry) -> PivotGeometry:
    """The pull-off phase of each grain as a normal extraction by its pivot's bridge alone
    (:mod:`mcerosion.grain.pivot`, module docstring): that bridge (each bridge without a lever
    arm, with its weight, radius, volume and rupture distance) in the first slots, every lever
    arm and the drive lever the grain radius ``r``, the inertia ``m r^2`` (``m`` the scene's
    grain mass), so that the rolling kernel integrates ``m s'' = f - sum q F(s) - sum q c g
    s'/s``. Grains without such a bridge get ``count = 0`` (nothing to pull off; not a valid
    geometry for the kernel)."""
    weight, radius, volume, rupture = bridges_si(scene, geometry)
    pivot = pivot_slots(geometry)
    order = np.argsort(~pivot, axis=1, kind="stable")

    def take(a):
        return np.take_along_axis(a, order, axis=1)

    n = pivot.sum(axis=1)
    slots = np.arange(pivot.shape[1])[None, :] < n[:, None]
    r = scene.aggregate.grain_radius
    b = pivot.shape[0]
    return PivotGeometry(
        count=n.astype(np.int64), lever=np.where(slots, r, 0.0), drive_lever=np.full(b, r),
        inertia=np.full(b, scene.derived.mass * r * r), weight=take(weight),
        radius=take(radius), volume=take(volume), rupture_distance=take(rupture))


def subset_geometry(geometry: PivotGeometry, idx) -> PivotGeometry:
    """The grains ``idx`` of ``geometry``."""
    def pick(v):
        return None if v is None else np.asarray(v)[idx]

    return PivotGeometry(**{name: pick(getattr(geometry, name)) for name in
                            PivotGeometry.__dataclass_fields__})
