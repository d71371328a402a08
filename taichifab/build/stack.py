"""Ply stacks with their clamps applied (numpy only): macro membrane plies, woven yarn-level
plies, multi-scale plies. SI units: lengths m.

Each stack is a :class:`~taichifab.geometry.mesh.FabricMesh` with ply 0 on the impact side (the
lowest z) and the clamp written into ``node_boundary`` (clamped nodes FIXED). :func:`target_stack`
picks the stack of a scene's target and checks the sizes first.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from ..geometry.membrane import ply_stack
from ..geometry.mesh import BoundaryKind, FabricMesh, concatenate, select_quads
from ..geometry.weave import WARP, WeaveSpec, no_overlap_amplitude, plain_weave
from ..homogenise import weave_spec

MAX_MACRO_ELEMENTS_PER_SIDE = 4000
MAX_YARN_ELEMENTS = 20000  # elements along one yarn


@dataclass
class Stack:
    """A target's mesh and what its builder knows of it.

    mesh: the plies, clamp applied; layout: element counts of a multi-scale ply (empty otherwise):
    primary_yarns_per_side, cross_half_width_m (m), meso_elements_per_ply, macro_elements_per_ply;
    yarn_end_nodes: node ids (int64, sorted) clamped as yarn ends by a square clamp of a woven
    stack (empty otherwise).
    """

    mesh: FabricMesh
    layout: dict = field(default_factory=dict)
    yarn_end_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def clamp_diameter(tgt) -> float | None:
    """The clamp's aperture, m (None: not a circular clamp's), checked against the ply's size."""
    diameter = tgt.clamp.diameter_mm * 1e-3 if tgt.clamp.diameter_mm is not None else None
    if diameter is not None and tgt.clamp.kind == "circular" and diameter > tgt.size_mm * 1e-3:
        raise ConfigError([("target.clamp.diameter_mm",
                            f"aperture ({tgt.clamp.diameter_mm} mm) larger than the ply (target.size_mm = {tgt.size_mm})")])
    return diameter


def meso_weave_spec(tgt) -> WeaveSpec:
    """The weave of a yarn-level (meso or multi-scale) target at its target.meso resolution."""
    m = tgt.meso
    return dataclasses.replace(weave_spec(tgt.fabric, m.elements_across, m.elements_per_span, m.section),
                               contact_min_fraction=m.contact_min_thickness_fraction)


def target_stack(scene, materials: list, diameter: float | None) -> Stack:
    """The stack of ``scene.target`` (config.schema.Scene) with its clamp of aperture
    ``diameter`` (m); ``materials``: build.materials.target_materials (thicknesses, m)."""
    tgt = scene.target
    if tgt.model == "mesh":
        from ..interop.import_deck import deck_stack

        return Stack(deck_stack(tgt, materials))
    size = tgt.size_mm * 1e-3
    gap = tgt.ply_gap_mm * 1e-3
    if tgt.model == "macro":
        h = tgt.element_size_mm * 1e-3
        if size / h > MAX_MACRO_ELEMENTS_PER_SIDE:
            raise ConfigError([("target.element_size_mm", "more than 4000 elements along a side; raise it")])
        return Stack(ply_stack(tgt.plies, materials[0].thickness + gap, size=size, element_size=h,
                               clamp_kind=tgt.clamp.kind, clamp_diameter=diameter))
    spec = meso_weave_spec(tgt)
    if tgt.model == "meso":
        if size / spec.span * tgt.meso.elements_per_span > MAX_YARN_ELEMENTS:
            raise ConfigError([("target.size_mm", "more than 20000 elements along a yarn; lower it or "
                                                  "target.meso.elements_per_span")])
        mesh, ends = woven_stack(spec, tgt.plies, size, tgt.clamp.kind, diameter, gap)
        return Stack(mesh, yarn_end_nodes=ends)
    width = cross_width(scene)
    mesh, layout = multiscale_stack(spec, tgt.plies, size, width, tgt.element_size_mm * 1e-3,
                                    materials[-1].thickness, tgt.clamp.kind, diameter, gap)
    return Stack(mesh, layout)


def cross_width(scene) -> float:
    """Width of a multi-scale ply's yarn-level cross, m: target.multiscale.cross_width_mm, or 2.5
    projectile diameters; checked against the ply's size."""
    from ..geometry.projectile import projectile_diameter_mm

    tgt = scene.target
    width = tgt.multiscale.cross_width_mm
    width = (width if width is not None else 2.5 * projectile_diameter_mm(scene.projectile)) * 1e-3
    if width > tgt.size_mm * 1e-3:
        raise ConfigError([("target.multiscale.cross_width_mm",
                            f"the cross ({width * 1e3:.3g} mm) is wider than the ply (target.size_mm = {tgt.size_mm})")])
    return width


def ply_spacing(spec: WeaveSpec) -> float:
    """Distance between the mid-planes of stacked yarn-level plies, m: the weave's own thickness,
    so stacked plies start just touching."""
    return 2.0 * no_overlap_amplitude(spec) + spec.thickness


def multiscale_stack(spec: WeaveSpec, plies: int, size: float, width: float, membrane_size: float,
                     membrane_thickness: float, clamp_kind: str, diameter: float | None, gap: float = 0.0):
    """Multi-scale plies (geometry.multiscale) stacked at the weave's thickness, clamps applied:
    circular: nodes outside the aperture fixed; four_edges / two_edges: nodes on the square's
    edges (all / those at x = +-size/2) fixed. A circular clamp keeps a square one span wider
    than the aperture and drops the elements with every node clamped (they never move).
    Lengths m (membrane_size: the corners' element size; gap: between the plies). Returns (mesh,
    layout counts)."""
    from ..geometry.multiscale import multiscale_ply

    spacing = ply_spacing(spec) + gap
    meshes, info = [], {}
    if clamp_kind == "circular":
        size = min(size, diameter + 2.0 * spec.span)
    for k in range(plies):
        mesh, info = multiscale_ply(spec, size, width, membrane_size, ply=k, z0=k * spacing,
                                    membrane_thickness=membrane_thickness)
        if clamp_kind == "circular":
            mesh, info = _clamp_circular_multiscale(mesh, info, diameter)
        elif clamp_kind != "free":
            _clamp_multiscale_edges(mesh, spec, clamp_kind)
        meshes.append(mesh)
    layout = dict(primary_yarns_per_side=info["primary_per_side"], cross_half_width_m=info["half_width"],
                  meso_elements_per_ply=info["meso_elements"], macro_elements_per_ply=info["macro_elements"])
    return concatenate(meshes), layout


def _clamp_circular_multiscale(mesh: FabricMesh, info: dict, diameter: float):
    """Fix the nodes outside the aperture (diameter m), drop the elements with every node fixed;
    (mesh, info with the element counts of what is left)."""
    x = mesh.node_position
    mesh.node_boundary[np.hypot(x[:, 0], x[:, 1]) > 0.5 * diameter * (1.0 + 1e-9)] = BoundaryKind.FIXED
    moving = np.any(mesh.node_boundary[mesh.quad_conn] != BoundaryKind.FIXED, axis=1)
    mesh = select_quads(mesh, moving)
    return mesh, dict(info, meso_elements=int(np.sum(mesh.quad_yarn >= 0)),
                      macro_elements=int(np.sum(mesh.quad_yarn < 0)))


def _clamp_multiscale_edges(mesh: FabricMesh, spec: WeaveSpec, clamp_kind: str) -> None:
    """Fix a multi-scale ply's nodes on the clamped edges (in place). The full-length yarns end
    within half an element of the edge (their stations are whole elements from the centre), the
    membrane corners exactly on it: both are clamped."""
    x = mesh.node_position
    tol = 0.6 * spec.span / spec.elements_per_span
    edge = np.abs(x[:, 0]) > np.abs(x[:, 0]).max() - tol
    if clamp_kind == "four_edges":
        edge |= np.abs(x[:, 1]) > np.abs(x[:, 1]).max() - tol
    mesh.node_boundary[edge] = BoundaryKind.FIXED


def woven_stack(spec: WeaveSpec, plies: int, size: float, clamp_kind: str, diameter: float | None,
                gap: float = 0.0):
    """Yarn-level plies stacked at the weave's own thickness, with the clamp applied.

    circular: the patch is a disc one span wider than the aperture, nodes outside fixed;
    four_edges / two_edges: the yarn ends on the square's edges (all / the warp's) are fixed.
    Plies are spaced by the weave's own thickness plus ``gap`` (0: stacked plies start just
    touching). Lengths m. Returns (mesh, the clamped yarn-end node ids of the stack, int64).
    """
    meshes, ends = [], []
    spacing = ply_spacing(spec) + gap
    offset = 0
    for k in range(plies):
        if clamp_kind == "circular":
            w = plain_weave(spec, diameter + 2.0 * spec.span, shape="circle", ply=k, z0=k * spacing,
                            clamp_radius=0.5 * diameter)
        else:
            w = plain_weave(spec, size, ply=k, z0=k * spacing)
            if clamp_kind != "free":
                ply_ends = yarn_end_nodes(w.mesh, w.yarn_direction, only=WARP if clamp_kind == "two_edges" else None)
                w.mesh.node_boundary[ply_ends] = BoundaryKind.FIXED
                ends.append(ply_ends + offset)
        meshes.append(w.mesh)
        offset += w.mesh.node_count
    return concatenate(meshes), (np.concatenate(ends).astype(np.int64) if ends else np.zeros(0, dtype=np.int64))


def yarn_end_nodes(mesh: FabricMesh, yarn_direction, only=None) -> np.ndarray:
    """Nodes of the first and last station of every yarn (of one direction if ``only``) of one ply."""
    ends = []
    for yarn in range(len(yarn_direction)):
        if only is not None and yarn_direction[yarn] != only:
            continue
        sel = mesh.quad_yarn == yarn
        stations = mesh.quad_station[sel]
        conn = mesh.quad_conn[sel]
        first = conn[stations == stations.min()]
        last = conn[stations == stations.max()]
        ends.append(first[:, [0, 3]].ravel())
        ends.append(last[:, [1, 2]].ravel())
    return np.unique(np.concatenate(ends)) if ends else np.zeros(0, dtype=np.int64)
