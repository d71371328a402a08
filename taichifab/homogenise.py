"""Fabric quantities derived from the yarn description, and the macro membrane presets.

Numpy/Python only. All results in SI units.

The ``matched`` membrane is homogenised from the yarn model so that a wave crosses the
meso/macro interface without reflection: equal mass per area and equal tension stiffness per
width (docs/verification.md, section 3). Its strength is the yarn strength carried over the same way
(tension per width at which the yarns break, divided by the membrane thickness), which is the
same as failing at the yarn's failure strain ``sigma_f / E_a``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Optional

from .config.schema import Fabric, MembraneMaterial

INCH_M = 0.0254
DENIER_KG_PER_M = 1.0 / 9.0e6  # 1 denier = 1 g per 9000 m


@dataclass(frozen=True)
class MembraneProps:
    """An orthotropic elastic membrane in SI units; axis 1 along warp, 2 along weft.

    density: kg/m^3; thickness: m; E11, E22, G12: Pa; nu12: -; strength: Pa or None (no failure);
    label: where the values came from; toe_strain: crimp toe strain, - (0 = linear from zero
    strain); compression_ratio: stiffness fraction in compression along the yarns, -;
    failure: the failure criterion that reads the strength (failure.FAILURE_CRITERIA);
    fibre_axes: how many of the two axes are fibres the fibre criteria read: 2 for a membrane
    (warp and weft yarns), 1 for a yarn (axis 1 along it; axis 2 across its width, where a
    flattening yarn strains without its filaments breaking); gauge_length: the length along a
    yarn over which ``fibre_stress_gauge`` averages, m (0: the cross-section alone).
    The parameter record of the material law ``fabric_membrane`` (materials/fabric_membrane.py).
    """

    law: ClassVar[str] = "fabric_membrane"

    density: float
    thickness: float
    E11: float
    E22: float
    G12: float
    nu12: float
    strength: Optional[float]
    label: str
    toe_strain: float = 0.0
    compression_ratio: float = 1.0
    failure: str = "max_principal"
    fibre_axes: int = 2
    gauge_length: float = 0.0

    @property
    def failure_strain(self) -> Optional[float]:
        """Along-yarn strain at which a yarn pulled on its own reaches the strength, -: the limit
        of the ``fibre_strain`` criterion, so one strength (and one strength_scale) serves every
        criterion. Inverts the along-yarn response h (crimp toe included) at sig / E11 = strength /
        E11, exact for nu12 = 0 (the yarns'); None without a strength."""
        if self.strength is None:
            return None
        h = self.strength / self.E11
        toe = self.toe_strain
        if toe <= 0.0:
            return h
        return math.sqrt(2.0 * toe * h) if h < 0.5 * toe else h + 0.5 * toe

    @property
    def areal_density(self) -> float:
        """Mass per area, kg/m^2."""
        return self.density * self.thickness

    @property
    def wave_speed(self) -> float:
        """Fastest longitudinal (plane-stress) wave speed, m/s."""
        nu21 = self.nu12 * self.E22 / self.E11
        return math.sqrt(max(self.E11, self.E22) / (self.density * (1.0 - self.nu12 * nu21)))


def yarn_fibre_area(fabric: Fabric) -> float:
    """Fibre cross-section of one yarn from its linear density, m^2 (600 den KM2: 4.63e-8)."""
    return fabric.yarn_denier * DENIER_KG_PER_M / fabric.yarn_material.density_kg_m3


def yarns_per_metre(fabric: Fabric) -> float:
    """Yarn count per metre of width, 1/m (34/inch: 1339)."""
    return fabric.yarns_per_inch / INCH_M


def yarn_span(fabric: Fabric) -> float:
    """Yarn pitch (span), m (34/inch: 0.747 mm)."""
    return INCH_M / fabric.yarns_per_inch


def crimp_length_factor(fabric: Fabric, samples: int = 2001) -> float:
    """Yarn path length per projected length for z = (t/2) cos(pi x / s); dimensionless (>= 1)."""
    s = yarn_span(fabric)
    a = 0.5 * fabric.yarn_thickness_mm * 1e-3
    k = math.pi / s
    total = 0.0
    for i in range(samples):  # trapezoid over one span
        x = s * i / (samples - 1)
        w = 0.5 if i in (0, samples - 1) else 1.0
        total += w * math.sqrt(1.0 + (a * k * math.sin(k * x)) ** 2)
    return total * (s / (samples - 1)) / s


def yarn_areal_density(fabric: Fabric) -> float:
    """Mass per area of the yarns of both directions, crimp included, kg/m^2."""
    rho = fabric.yarn_material.density_kg_m3
    return 2.0 * yarns_per_metre(fabric) * yarn_fibre_area(fabric) * rho * crimp_length_factor(fabric)


def tension_stiffness_per_width(fabric: Fabric) -> float:
    """n * E_a * A of one yarn direction, N/m (S706: about 5.2 MN/m)."""
    return yarns_per_metre(fabric) * fabric.yarn_material.E_a_GPa * 1e9 * yarn_fibre_area(fabric)


def matched_membrane(fabric: Fabric) -> MembraneProps:
    """Membrane with the yarn region's mass per area and tension stiffness per width.

    E11 = E22 = n E_a A / t (balanced weave), rho = m_A / t with m_A from the yarns.
    G12 keeps the source membrane's ratio G12/E11 (a dry weave has no shear stiffness of its own
    beyond crossover friction; the ratio keeps the element well conditioned). The strength is the
    yarn strength carried over the same way, so the membrane fails at the yarn failure strain.
    """
    t = fabric.thickness_mm * 1e-3
    k = tension_stiffness_per_width(fabric)
    e11 = k / t
    seed = fabric.membrane_seed
    g12 = e11 * seed.G12_GPa / seed.E11_GPa
    sigma_f = fabric.yarn_material.strength_GPa
    strength = None if sigma_f is None else yarns_per_metre(fabric) * yarn_fibre_area(fabric) * sigma_f * 1e9 / t
    return MembraneProps(
        density=yarn_areal_density(fabric) / t, thickness=t, E11=e11, E22=e11, G12=g12,
        nu12=0.0, strength=strength, label="matched")


def yarn_material(fabric: Fabric) -> MembraneProps:
    """The meso yarn material as an orthotropic sheet, axis 1 along the yarn (MAT_002 values).

    thickness is the nominal yarn thickness; yarn elements carry their own nodal thickness.
    """
    y = fabric.yarn_material
    return MembraneProps(
        density=y.density_kg_m3, thickness=fabric.yarn_thickness_mm * 1e-3, E11=y.E_a_GPa * 1e9,
        E22=y.E_b_GPa * 1e9, G12=y.G_GPa * 1e9, nu12=0.0,
        strength=None if y.strength_GPa is None else y.strength_GPa * 1e9, label="yarn", fibre_axes=1)


def weave_spec(fabric: Fabric, elements_across: int = 6, elements_per_span: int = 7,
               section: str = "elliptical"):
    """The plain-weave geometry of a fabric, SI units (see geometry.weave.WeaveSpec)."""
    from .geometry.weave import WeaveSpec

    return WeaveSpec(span=yarn_span(fabric), width=fabric.yarn_width_mm * 1e-3,
                     thickness=fabric.yarn_thickness_mm * 1e-3, fibre_area=yarn_fibre_area(fabric),
                     elements_across=elements_across, elements_per_span=elements_per_span, section=section)


def membrane_from_values(values: MembraneMaterial, label: str) -> MembraneProps:
    return MembraneProps(
        density=values.density_kg_m3, thickness=values.thickness_mm * 1e-3,
        E11=values.E11_GPa * 1e9, E22=values.E22_GPa * 1e9, G12=values.G12_GPa * 1e9,
        nu12=values.nu12, strength=None if values.strength_GPa is None else values.strength_GPa * 1e9,
        label=label)


def resolve_membrane(fabric: Fabric, choice) -> MembraneProps:
    """The membrane material a target asks for: 'matched', 'seed' or explicit values."""
    if choice == "matched":
        return matched_membrane(fabric)
    if choice == "seed":
        return membrane_from_values(fabric.membrane_seed, "seed")
    return membrane_from_values(choice, "custom")
