"""The target's element materials (numpy/Python only).

Material index 0 is the ply's own material: the membrane of a macro ply, the yarn material of a
meso or multi-scale ply; a multi-scale ply adds its corners' membrane as index 1. Every value is
an :class:`~taichifab.homogenise.MembraneProps` in SI units (kg/m^3, m, Pa).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..homogenise import MembraneProps, resolve_membrane, yarn_material, yarn_span

YARN, MEMBRANE = 0, 1
"""Material indices of a multi-scale ply: its yarn elements, its membrane corners."""


def target_materials(tgt) -> list[MembraneProps]:
    """The materials of a target (config.schema.Target), in material-index order.

    macro (and a mesh target of membrane parts only): [membrane]; meso: [yarn]; multiscale (and a
    mesh target with yarn parts): [yarn, membrane]. The multi-scale corners do not
    fail (as in the source: they sit where no perforation happens); with the matched membrane's
    strength (the yarns' failure strain) they eroded in hundreds of elements after the cross
    perforated, where the woven ply would shear (trellis) instead.
    """
    if not target_has_yarns(tgt):
        return [target_membrane(tgt)]
    if tgt.model == "meso":
        return [target_yarn(tgt)]
    return [target_yarn(tgt), dataclasses.replace(target_membrane(tgt), strength=None)]


def target_has_yarns(tgt) -> bool:
    """Whether the target (config.schema.Target) has yarn-level elements: meso and multi-scale
    plies, a mesh target with a yarn part."""
    if tgt.model == "mesh":
        return any(p.material == "yarn" for p in tgt.parts.values())
    return tgt.model != "macro"


def target_yarn(tgt) -> MembraneProps:
    """The yarn material with target.meso.strength_scale (the yarn-level models' calibration knob,
    tied to the mesh it was calibrated on), target.meso.failure (the criterion) and, for
    fibre_stress_gauge, its gauge length (target.meso.failure_gauge_mm; default one pitch) applied."""
    material = yarn_material(tgt.fabric)
    scale = tgt.meso.strength_scale
    if material.strength is not None and scale != 1.0:
        material = dataclasses.replace(material, strength=material.strength * scale,
                                       label=f"{material.label} x{scale:g} strength")
    if tgt.meso.failure != material.failure:
        material = dataclasses.replace(material, failure=tgt.meso.failure,
                                       label=f"{material.label}, {tgt.meso.failure} failure")
    if tgt.meso.failure == "fibre_stress_gauge":
        gauge_mm = tgt.meso.failure_gauge_mm
        gauge = yarn_span(tgt.fabric) if gauge_mm is None else gauge_mm * 1e-3
        material = dataclasses.replace(material, gauge_length=gauge,
                                       label=f"{material.label} over {gauge * 1e3:.3g} mm")
    return material


def target_membrane(tgt) -> MembraneProps:
    """The target's membrane material with target.membrane_strength_scale applied."""
    material = resolve_membrane(tgt.fabric, tgt.membrane_material)
    if material.strength is not None and tgt.membrane_strength_scale != 1.0:
        material = dataclasses.replace(material, strength=material.strength * tgt.membrane_strength_scale,
                                       label=f"{material.label} x{tgt.membrane_strength_scale:g} strength")
    return material


def quad_materials(mesh, materials: list[MembraneProps]) -> np.ndarray:
    """Material index of each quad, (E,) int32: a multi-scale ply's yarn quads :data:`YARN`, its
    membrane quads (quad_yarn < 0) :data:`MEMBRANE`; every quad 0 with a single material."""
    if len(materials) > 1:
        return np.where(mesh.quad_yarn >= 0, YARN, MEMBRANE).astype(np.int32)
    return np.zeros(mesh.quad_count, dtype=np.int32)
