"""Projectile geometry: analytic rigid shapes (sphere, flat-nosed cylinder), SI units.

The projectile's axis is the shot line (+z); its nose points to +z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from ..config.schema import Projectile
from ..errors import ConfigError

CALIBER_DIAMETER_MM = {".22": 5.58, ".30": 7.62}


class AnalyticShape(IntEnum):
    """Closed set of analytic rigid shapes (the contact kernel branches on it at compile time)."""

    SPHERE = 0
    CYLINDER = 1  # flat nose, edge fillet


@dataclass(frozen=True)
class RigidShape:
    """An analytic rigid projectile.

    kind: :class:`AnalyticShape`; radius: m; half_length: half the cylinder length, m (sphere:
    equal to radius); fillet: edge fillet radius, m; mass: kg; inertia: principal moments about
    the centre of mass (axial, transverse, transverse), kg m^2.
    """

    kind: AnalyticShape
    radius: float
    half_length: float
    fillet: float
    mass: float

    @property
    def front_extent(self) -> float:
        """Distance from the centre to the nose tip along +z, m."""
        return self.half_length

    @property
    def rear_extent(self) -> float:
        """Distance from the centre to the rearmost point along -z, m."""
        return self.half_length

    @property
    def inertia(self) -> tuple[float, float, float]:
        m, r, h = self.mass, self.radius, self.half_length
        if self.kind == AnalyticShape.SPHERE:
            i = 0.4 * m * r * r
            return (i, i, i)
        length = 2 * h
        return (0.5 * m * r * r, m * (3 * r * r + length * length) / 12.0, m * (3 * r * r + length * length) / 12.0)


def rigid_shape(p: Projectile) -> RigidShape:
    """The analytic rigid shape a projectile block asks for; ConfigError where none exists yet."""
    if not p.rigid:
        raise ConfigError([("projectile.rigid", "elastic (meshed) projectiles are not available in this "
                                                "version; allowed: true")])
    diameter_mm = p.diameter_mm
    if diameter_mm is None and p.caliber is not None:
        diameter_mm = CALIBER_DIAMETER_MM[p.caliber]
    if diameter_mm is None:
        raise ConfigError([("projectile.diameter_mm", "required when projectile.caliber is not given")])
    radius = 0.5e-3 * diameter_mm
    mass = p.mass_g * 1e-3
    if p.shape == "sphere":
        return RigidShape(AnalyticShape.SPHERE, radius, radius, 0.0, mass)
    if p.shape == "rcc":
        length = (p.length_mm if p.length_mm is not None else diameter_mm) * 1e-3
        fillet = p.edge_fillet_mm * 1e-3
        if fillet > min(radius, 0.5 * length):
            raise ConfigError([("projectile.edge_fillet_mm",
                                f"must not exceed the radius or half the length ({min(radius, 0.5 * length) * 1e3:.3g} mm)")])
        return RigidShape(AnalyticShape.CYLINDER, radius, 0.5 * length, fillet, mass)
    raise ConfigError([("projectile.shape", f"{p.shape!r} needs a meshed projectile, not available in this "
                                            "version; allowed: 'sphere', 'rcc'")])


def sphere_volume(radius: float) -> float:
    return 4.0 / 3.0 * math.pi * radius**3
