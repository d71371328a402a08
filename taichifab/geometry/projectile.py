"""Projectile geometry, SI units: analytic rigid shapes (sphere, flat-nosed cylinder) and the
meshed projectiles (hexahedra, rigid or elastic) with their pose.

The projectile's axis is the shot line (+z) before posing; its nose points to +z.
Pose: R = R_y(obliquity) R_y(yaw) R_x(pitch) R_z(roll): roll about the projectile's own axis,
then pitch and yaw tilt the axis away from the velocity, then obliquity tilts velocity and body
together towards +x. The centre of mass travels along the velocity through the aim point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar
from enum import IntEnum

import numpy as np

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


def projectile_diameter_mm(p: Projectile) -> float:
    """The diameter, mm: the calibre's when one is given (it wins over diameter_mm, so that
    ``--set projectile.caliber=.30`` on a scene with a diameter means what it says), else diameter_mm."""
    if p.caliber is not None:
        return CALIBER_DIAMETER_MM[p.caliber]
    if p.diameter_mm is None:
        raise ConfigError([("projectile.diameter_mm", "required when projectile.caliber is not given")])
    return p.diameter_mm


def diameter_note(p: Projectile) -> str | None:
    """A run note when a calibre overrides a different diameter_mm (else None)."""
    if p.caliber is None or p.diameter_mm is None:
        return None
    d = FSP_DIMENSIONS_MM[p.caliber][0] if p.shape == "fsp" else CALIBER_DIAMETER_MM[p.caliber]
    if abs(d - p.diameter_mm) < 1e-9:
        return None
    return f"projectile.diameter_mm = {p.diameter_mm:g} ignored: calibre {p.caliber} sets {d:g} mm"


def uses_mesh(p: Projectile) -> bool:
    """Whether a projectile block asks for the hexahedral mesh (else the analytic shape)."""
    if p.representation == "mesh":
        return True
    if p.representation == "analytic":
        return False
    return not (p.rigid and p.shape in ("sphere", "rcc") and p.yaw_deg == 0.0 and p.pitch_deg == 0.0
                and (p.shape == "sphere" or p.obliquity_deg == 0.0))


def rigid_shape(p: Projectile) -> RigidShape:
    """The analytic rigid shape a projectile block asks for; ConfigError where none exists."""
    if not p.rigid:
        raise ConfigError([("projectile.representation",
                            "an elastic projectile needs the mesh; allowed with rigid: false: 'mesh', 'auto'")])
    if p.shape == "rcc" and (p.yaw_deg or p.pitch_deg or p.obliquity_deg):
        raise ConfigError([("projectile.representation",
                            "the analytic cylinder flies along +z only; use 'mesh' (or 'auto') for yaw, "
                            "pitch or obliquity")])
    diameter_mm = projectile_diameter_mm(p)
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
    raise ConfigError([("projectile.representation",
                        f"{p.shape!r} has no analytic form; allowed for it: 'mesh', 'auto'")])


def sphere_volume(radius: float) -> float:
    return 4.0 / 3.0 * math.pi * radius**3


# the fragment-simulating projectiles (MIL-DTL-46593 style): diameter, length, land width, mm
FSP_DIMENSIONS_MM = {".22": (5.46, 6.35, 1.27), ".30": (7.62, 8.89, 1.77)}
FSP_BEVEL_DEG = 35.0


@dataclass
class SolidProjectile:
    """A meshed projectile placed and posed for a run.

    mesh: HexMesh in world coordinates at t = 0, m; faces (F, 4) its surface quads, outward;
    density kg/m^3; mass kg; centre (3,) centre of mass at t = 0, m; inertia (3, 3) about it in
    the world frame at t = 0 (the body frame), kg m^2; rigid: one 6-DOF body (else elastic
    hexahedra); E Pa, nu -; rotation (3, 3) the pose; radius: largest distance of a node from the
    line through the centre along the velocity, m; front_extent / rear_extent: largest / smallest
    node z minus the centre's z, m (rear as a positive distance); formulation: the elastic
    hexahedra's, 'full' (2 x 2 x 2 Gauss) or 'one_point' (with hourglass control). Elastic, it is
    the parameter record of the material law ``elastic_solid`` (materials/elastic_solid.py).
    """

    law: ClassVar[str] = "elastic_solid"
    mesh: object
    faces: np.ndarray
    density: float
    mass: float
    centre: np.ndarray
    inertia: np.ndarray
    rigid: bool
    E: float
    nu: float
    rotation: np.ndarray
    radius: float
    front_extent: float
    rear_extent: float
    label: str = ""
    formulation: str = "full"


def body_mesh(p: Projectile):
    """The projectile's hexahedral mesh in its own frame (nose to +z), and a label."""
    from . import projectile_mesh as pm

    r = p.mesh_refinement
    n_core, n_ring, n_axial = 4 * r, 3 * r, 10 * r
    if p.shape == "fsp":
        cal = p.caliber or ".22"
        d_mm, l_mm, land_mm = FSP_DIMENSIONS_MM[cal]
        d = (d_mm if p.caliber is not None or p.diameter_mm is None else p.diameter_mm) * 1e-3
        length = p.length_mm * 1e-3 if p.length_mm is not None else l_mm * 1e-3 * d / (d_mm * 1e-3)
        land = land_mm * 1e-3 * d / (d_mm * 1e-3)
        try:
            mesh = pm.fsp_mesh(d, length, FSP_BEVEL_DEG, land, n_core, n_ring, n_axial)
        except ValueError as err:
            raise ConfigError([("projectile.length_mm", str(err))]) from None
        return mesh, f"FSP {cal} ({d * 1e3:.2f} mm)"
    diameter_mm = projectile_diameter_mm(p)
    d = diameter_mm * 1e-3
    if p.shape == "sphere":
        return pm.sphere_mesh(d, n=4 * r), f"sphere {diameter_mm:g} mm"
    try:
        if p.shape == "rcc":
            length = p.length_mm * 1e-3 if p.length_mm is not None else d
            fillet = p.edge_fillet_mm * 1e-3
            if fillet > min(0.5 * d, 0.5 * length):
                raise ConfigError([("projectile.edge_fillet_mm",
                                    f"must not exceed the radius or half the length ({min(0.5 * d, 0.5 * length) * 1e3:.3g} mm)")])
            mesh = pm.rcc_mesh(d, length, fillet, n_core, n_ring, n_axial)
        elif p.shape == "conical":
            length = p.length_mm * 1e-3 if p.length_mm is not None else 1.5 * d
            mesh = pm.conical_mesh(d, length, 45.0, n_core, n_ring, n_axial)
        else:
            length = p.length_mm * 1e-3 if p.length_mm is not None else 1.5 * d
            mesh = pm.spherical_mesh(d, length, n_core, n_ring, n_axial)
    except ValueError as err:
        raise ConfigError([("projectile.length_mm", str(err))]) from None
    cal = f" {p.caliber}" if p.caliber else ""
    return mesh, f"{p.shape}{cal} ({diameter_mm:g} mm)"


def _rot(axis: int, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def pose_rotation(p: Projectile) -> np.ndarray:
    """Body-to-world rotation of a projectile block (see the module docstring)."""
    return _rot(1, p.obliquity_deg) @ _rot(1, p.yaw_deg) @ _rot(0, p.pitch_deg) @ _rot(2, p.roll_deg)


def velocity_direction(p: Projectile) -> np.ndarray:
    """Unit velocity: +z tilted towards +x by the obliquity."""
    return _rot(1, p.obliquity_deg) @ np.array([0.0, 0.0, 1.0])


def place_meshed_projectile(p: Projectile, aim: np.ndarray, clear_z: float) -> SolidProjectile:
    """Mesh, pose and place a projectile so that its centre of mass flies along the velocity
    through ``aim`` (x, y, m) and its foremost node sits at z = ``clear_z`` (m)."""
    from .projectile_mesh import calibrated_density

    mesh, label = body_mesh(p)
    target_mass = p.mass_g * 1e-3
    density = p.material.density_kg_m3
    if density is None:
        density = calibrated_density(mesh, target_mass)
    else:
        got = density * mesh.volume()
        if abs(got - target_mass) > 0.01 * target_mass:
            raise ConfigError([("projectile.material.density_kg_m3",
                                f"gives {got * 1e3:.4g} g for this geometry, not projectile.mass_g = {p.mass_g:g}; "
                                "set it to null to adjust the density to the mass")])
    mass, centre, inertia = mesh.mass_properties(density)
    R = pose_rotation(p)
    offset = (mesh.nodes - centre) @ R.T
    inertia = R @ inertia @ R.T
    direction = velocity_direction(p)
    front = float(offset[:, 2].max())
    # on the plane z = clear_z the centre's line passes through the aim point
    com = np.array([aim[0], aim[1], clear_z]) - (front / direction[2]) * direction
    lateral = offset - np.outer(offset @ direction, direction)
    from .projectile_mesh import HexMesh

    placed = HexMesh(offset + com, mesh.hexes)
    return SolidProjectile(
        mesh=placed, faces=placed.boundary_faces(), density=float(density), mass=float(mass), centre=com,
        inertia=inertia, rigid=p.rigid, E=p.material.E_GPa * 1e9, nu=p.material.nu, rotation=R,
        radius=float(np.max(np.linalg.norm(lateral, axis=1))), front_extent=front,
        rear_extent=float(-offset[:, 2].min()), label=label, formulation=p.formulation)
