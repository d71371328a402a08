"""Plain-weave yarn meshes (numpy only): crimped yarns of quads with variable nodal thickness.

Warp yarns run along x, weft yarns along y, at the yarn pitch (span) s. Yarn centrelines follow
``z = a cos(pi x / s + phase)`` with the phase alternating from yarn to yarn, so a warp crest
sits on a weft trough at every crossover. Each yarn is a strip of
``elements_across`` quads over its width; the nodal thickness follows the cross-section
(elliptical by default, or lenticular), zero at the yarn edges.

Two thicknesses per node, for two jobs:
  * contact thickness (``contact_thickness``): the geometric section, what the yarns touch with
    (kept above a minimum at the yarn edges);
  * mass/stiffness thickness (``node_thickness``): the same profile scaled so the section the
    elements carry equals the yarns' fibre area (denier / fibre density). A rectangle, or the
    unscaled ellipse, would carry +32 % or +5 % mass (docs/verification.md, section 1).

Zero initial overlap by construction: with the nominal amplitude a = t/2 the crossing sections
overlap slightly off the crossover centre (both centrelines fall away from it faster than the
elliptical sections thin); the amplitude is raised by the smallest factor that keeps every
crossing pair apart (about 5 % for S706 at 7 elements per span; ``crimp_amplitude``
reports it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .mesh import BoundaryKind, FabricMesh

WARP, WEFT = 0, 1


@dataclass(frozen=True)
class WeaveSpec:
    """Plain weave geometry, SI units.

    span: yarn pitch, m; width, thickness: yarn section, m; fibre_area: section carried by the
    elements, m^2; elements_across: quads across a yarn; elements_per_span: quads along one span;
    section: 'elliptical' or 'lenticular'; contact_min_fraction: smallest contact thickness as
    a fraction of the yarn thickness, -.
    """

    span: float
    width: float
    thickness: float
    fibre_area: float
    elements_across: int = 6
    elements_per_span: int = 7
    section: str = "elliptical"
    contact_min_fraction: float = 0.3

    def contact_profile(self, eta: np.ndarray) -> np.ndarray:
        """Contact thickness (m) across the width: the section, but never below
        contact_min_fraction of the yarn thickness, so yarn edges (zero section) still keep
        neighbouring yarns apart."""
        t = section_profile(eta, self.width, self.thickness, self.section)
        return np.maximum(t, self.contact_min_fraction * self.thickness)

    def strip_bending_t3(self, samples: int = 20000) -> np.ndarray:
        """(elements_across,) mean of t(y)^3 over each element's strip of the width, m^3, for the
        continuous section scaled to the fibre area: the hinges that bend the yarn along its
        length take k = E <t^3>_strip / 12 * l / d, which sums to the section's
        E I = E/12 int t^3 dy at every resolution (the nodal profile is scaled so its trapezoidal
        area is the fibre area, thicker in the middle than the section: its cube would miss E I
        by -18 % at 2 elements across and +11 % at 6). Midpoint quadrature, relative error ~1e-8."""
        u = (np.arange(samples * self.elements_across) + 0.5) / (samples * self.elements_across)
        eta = (u - 0.5) * self.width
        t = section_profile(eta, self.width, self.thickness, self.section)
        t *= self.fibre_area / (t.mean() * self.width)  # the continuous section carries the fibre area
        return (t**3).reshape(self.elements_across, samples).mean(axis=1)


@dataclass
class Weave:
    """A generated weave: the mesh plus the yarn bookkeeping.

    mesh: FabricMesh with node_thickness (mass/stiffness), quad_yarn, quad_station, quad_across;
    contact_thickness: (N,) contact thickness, m (also mesh.node_contact_thickness); yarn_direction: (Y,) WARP or WEFT;
    yarn_offset: (Y,) in-plane position of each yarn centreline (y for warp, x for weft), m;
    crimp_amplitude: centreline amplitude used, m; thickness_scale: node_thickness over the
    geometric section (fibre area over the discrete section area).
    """

    mesh: FabricMesh
    contact_thickness: np.ndarray
    yarn_direction: np.ndarray
    yarn_offset: np.ndarray
    crimp_amplitude: float
    thickness_scale: float

    @property
    def yarn_count(self) -> int:
        return len(self.yarn_direction)


def section_profile(eta: np.ndarray, width: float, thickness: float, section: str) -> np.ndarray:
    """Thickness (m) at offset eta (m) from the yarn centreline."""
    u = np.clip(2.0 * np.abs(eta) / width, 0.0, 1.0)
    if section == "elliptical":
        return thickness * np.sqrt(1.0 - u * u)
    if section == "lenticular":  # two circular arcs meeting at the edges
        r = (width**2 / 4.0 + thickness**2 / 4.0) / thickness  # arc radius through the edge
        half = np.sqrt(np.maximum(r * r - (u * width / 2.0) ** 2, 0.0)) - (r - thickness / 2.0)
        return 2.0 * np.maximum(half, 0.0)
    raise ValueError(f"unknown section {section!r}; allowed: 'elliptical', 'lenticular'")


def no_overlap_amplitude(spec: WeaveSpec, samples: int = 401) -> float:
    """Smallest crimp amplitude (m) with no overlap between crossing yarns.

    Over a crossover, at offsets (dx, dy) from its centre, the upper yarn's mid-surface (flat
    across its width) is at +a cos(pi dx / s), the lower one's at -a cos(pi dy / s); each
    carries half its section thickness at its own lateral offset. Require, over the crossing
    square |dx|, |dy| <= w / 2:  a (cos(pi dx / s) + cos(pi dy / s)) >= (t(dy) + t(dx)) / 2.
    The elements are chords of the cosine: each may come closer by up to its sag,
    a (pi l / s)^2 / 8 for element length l, which is taken off the left side.
    """
    d = np.linspace(0.0, spec.width / 2.0, samples)
    t = spec.contact_profile(d)
    c = np.cos(math.pi * d / spec.span)
    sag = (math.pi / spec.elements_per_span) ** 2 / 8.0  # per unit amplitude, l = s / elements_per_span
    need = 0.5 * (t[:, None] + t[None, :]) / (c[:, None] + c[None, :] - 2.0 * sag)
    return float(max(0.5 * spec.thickness, need.max()))


def plain_weave(spec: WeaveSpec, size: float, shape: str = "square", ply: int = 0, z0: float = 0.0,
                clamp_radius: float | None = None, partial: tuple[int, float] | None = None) -> Weave:
    """Mesh a plain-weave patch of side (or diameter) ``size`` (m) centred on the origin.

    A crossover sits at the origin. shape 'square' or 'circle' (yarns clipped to the circle).
    With clamp_radius, nodes farther than it from the origin are fixed. partial = (n, b): only
    the yarns |index| <= n run the full length, the others run from -b to b along themselves
    (the multi-scale centre-cross, geometry.multiscale).
    """
    if shape not in ("square", "circle"):
        raise ValueError("shape must be 'square' or 'circle'")
    s, w = spec.span, spec.width
    n_half = int(math.floor((size / 2.0 - w / 2.0) / s))
    offsets = s * np.arange(-n_half, n_half + 1)
    amp = no_overlap_amplitude(spec)
    eta = (np.arange(spec.elements_across + 1) / spec.elements_across - 0.5) * w
    t_section = section_profile(eta, w, spec.thickness, spec.section)
    t_contact = spec.contact_profile(eta)
    section_area = np.sum(0.5 * (t_section[1:] + t_section[:-1]) * np.diff(eta))
    scale = spec.fibre_area / section_area
    dl = s / spec.elements_per_span

    positions, thick_c, thick_m, conn, yarn_of_quad, station, across, axes = [], [], [], [], [], [], [], []
    yarn_dir, yarn_off = [], []
    n_nodes = 0
    for direction in (WARP, WEFT):
        for j, off in enumerate(offsets):
            half_len = size / 2.0
            if shape == "circle":
                half_len = math.sqrt(max((size / 2.0) ** 2 - off * off, 0.0))
            index = int(round(off / s))
            if partial is not None and abs(index) > partial[0]:
                n_along = max(1, int(round(2.0 * partial[1] / dl)))  # ends exactly at +-b
                along = np.linspace(-partial[1], partial[1], n_along + 1)
            else:
                n_along = max(2, 2 * int(round(half_len / dl)))  # even: a node on every crest
                along = np.linspace(-n_along * dl / 2.0, n_along * dl / 2.0, n_along + 1)
            phase = math.pi * index + (math.pi if direction == WEFT else 0.0)
            zc = z0 + amp * np.cos(math.pi * along / s + phase)
            A, E = np.meshgrid(along, eta, indexing="ij")  # (n_along+1, n_across+1)
            if direction == WARP:
                x, y = A, off + E
                axis = (1.0, 0.0)
            else:
                x, y = off + E, A
                axis = (0.0, 1.0)
            z = np.repeat(zc[:, None], len(eta), axis=1)
            pts = np.stack([x, y, z], axis=-1).reshape(-1, 3)
            na = len(eta)
            ia, ic = np.meshgrid(np.arange(n_along), np.arange(spec.elements_across), indexing="ij")
            n0 = (ia * na + ic).ravel()
            quads = np.column_stack([n0, n0 + na, n0 + na + 1, n0 + 1])
            if direction == WEFT:  # keep counter-clockwise in (x, y)
                quads = quads[:, ::-1]
            yarn_id = len(yarn_dir)
            positions.append(pts)
            thick_c.append(np.tile(t_contact, n_along + 1))
            thick_m.append(np.tile(t_section, n_along + 1))
            conn.append(quads + n_nodes)
            yarn_of_quad.append(np.full(len(quads), yarn_id))
            station.append(ia.ravel())
            across.append(ic.ravel())
            axes.append(np.tile(axis, (len(quads), 1)))
            yarn_dir.append(direction)
            yarn_off.append(off)
            n_nodes += len(pts)
    pos = np.concatenate(positions)
    contact = np.concatenate(thick_c)
    boundary = np.zeros(len(pos), dtype=np.int8)
    if clamp_radius is not None:
        r = np.hypot(pos[:, 0], pos[:, 1])
        boundary[r > clamp_radius * (1.0 + 1e-9)] = BoundaryKind.FIXED
    quads = np.concatenate(conn).astype(np.int32)
    mesh = FabricMesh(
        node_position=pos,
        node_ply=np.full(len(pos), ply, dtype=np.int32),
        node_boundary=boundary,
        quad_conn=quads,
        quad_ply=np.full(len(quads), ply, dtype=np.int32),
        quad_axis=np.concatenate(axes),
        node_thickness=np.concatenate(thick_m) * scale,
        node_contact_thickness=contact,
        quad_yarn=np.concatenate(yarn_of_quad).astype(np.int32),
        quad_station=np.concatenate(station).astype(np.int32),
        quad_across=np.concatenate(across).astype(np.int32),
        quad_bending_t3=spec.strip_bending_t3()[np.concatenate(across)],
    )
    return Weave(mesh, contact, np.array(yarn_dir, dtype=np.int8), np.array(yarn_off), amp, float(scale))


def straight_yarn(spec: WeaveSpec, length: float, elements_along: int | None = None) -> FabricMesh:
    """One straight (uncrimped) yarn along x from -length/2 to length/2, all nodes free."""
    dl = spec.span / spec.elements_per_span
    n_along = elements_along or max(2, 2 * int(round(length / dl / 2)))  # even: a node at x = 0
    flat = spec
    eta = (np.arange(flat.elements_across + 1) / flat.elements_across - 0.5) * flat.width
    t = section_profile(eta, flat.width, flat.thickness, flat.section)
    area = np.sum(0.5 * (t[1:] + t[:-1]) * np.diff(eta))
    along = np.linspace(-length / 2.0, length / 2.0, n_along + 1)
    A, E = np.meshgrid(along, eta, indexing="ij")
    pos = np.stack([A, E, np.zeros_like(A)], axis=-1).reshape(-1, 3)
    na = len(eta)
    ia, ic = np.meshgrid(np.arange(n_along), np.arange(flat.elements_across), indexing="ij")
    n0 = (ia * na + ic).ravel()
    quads = np.column_stack([n0, n0 + na, n0 + na + 1, n0 + 1]).astype(np.int32)
    return FabricMesh(
        node_position=pos, node_ply=np.zeros(len(pos), dtype=np.int32),
        node_boundary=np.zeros(len(pos), dtype=np.int8), quad_conn=quads,
        quad_ply=np.zeros(len(quads), dtype=np.int32), quad_axis=np.tile([1.0, 0.0], (len(quads), 1)),
        node_thickness=np.tile(t, n_along + 1) * flat.fibre_area / area,
        node_contact_thickness=np.tile(flat.contact_profile(eta), n_along + 1),
        quad_yarn=np.zeros(len(quads), dtype=np.int32), quad_station=ia.ravel().astype(np.int32),
        quad_across=ic.ravel().astype(np.int32), quad_bending_t3=flat.strip_bending_t3()[ic.ravel()])


def broken_yarns(mesh: FabricMesh, quad_alive: np.ndarray) -> np.ndarray:
    """Ids of yarns broken somewhere: every element across the width at some station eroded."""
    if mesh.quad_yarn is None:
        return np.zeros(0, dtype=np.int32)
    dead = ~quad_alive.astype(bool) & (mesh.quad_yarn >= 0)  # membrane elements (-1) are no yarn
    yarn = mesh.quad_yarn[dead]
    station = mesh.quad_station[dead]
    if yarn.size == 0:
        return np.zeros(0, dtype=np.int32)
    n_across = int(mesh.quad_across.max()) + 1
    keys, counts = np.unique(np.stack([yarn, station], axis=1), axis=0, return_counts=True)
    return np.unique(keys[counts >= n_across, 0]).astype(np.int32)


def broken_yarns_of_ply(mesh: FabricMesh, quad_alive: np.ndarray, ply: int) -> np.ndarray:
    """:func:`broken_yarns` over the quads of one ply of a stack (yarn ids count within a ply)."""
    from types import SimpleNamespace

    keep = mesh.quad_ply == ply
    sub = SimpleNamespace(quad_yarn=mesh.quad_yarn[keep], quad_station=mesh.quad_station[keep],
                          quad_across=mesh.quad_across[keep])
    return broken_yarns(sub, np.asarray(quad_alive)[keep])


def areal_density(weave: Weave, density: float) -> float:
    """Mass per area of a generated weave, kg/m^2: each direction's yarn mass over the area
    its yarns cover (length x count x span), summed over warp and weft.

    density: fibre density, kg/m^3 (the elements carry the fibre area; see module docstring).
    """
    mesh = weave.mesh
    x = mesh.node_position[mesh.quad_conn]
    area = 0.5 * np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
    quad_mass = density * area * mesh.node_thickness[mesh.quad_conn].mean(axis=1)
    span = np.min(np.diff(np.unique(weave.yarn_offset)))
    total = 0.0
    for direction in (WARP, WEFT):
        yarns = np.flatnonzero(weave.yarn_direction == direction)
        sel = np.isin(mesh.quad_yarn, yarns)
        along = mesh.node_position[np.unique(mesh.quad_conn[sel]), 0 if direction == WARP else 1]
        total += quad_mass[sel].sum() / ((along.max() - along.min()) * len(yarns) * span)
    return float(total)


def single_crossover(spec: WeaveSpec, length: float) -> Weave:
    """The central warp and weft yarn of a plain weave (one crossover at the origin), each of
    ``length`` (m): the smallest piece of fabric with yarn-yarn contact."""
    full = plain_weave(spec, length)
    m = full.mesh
    central = np.flatnonzero(np.isclose(full.yarn_offset, 0.0))
    keep = np.isin(m.quad_yarn, central)
    used = np.unique(m.quad_conn[keep])
    remap = -np.ones(m.node_count, dtype=np.int64)
    remap[used] = np.arange(len(used))
    yarn_map = -np.ones(full.yarn_count, dtype=np.int64)
    yarn_map[central] = np.arange(len(central))
    mesh = FabricMesh(
        node_position=m.node_position[used], node_ply=m.node_ply[used], node_boundary=m.node_boundary[used],
        quad_conn=remap[m.quad_conn[keep]].astype(np.int32), quad_ply=m.quad_ply[keep], quad_axis=m.quad_axis[keep],
        node_thickness=m.node_thickness[used], node_contact_thickness=m.node_contact_thickness[used],
        quad_yarn=yarn_map[m.quad_yarn[keep]].astype(np.int32), quad_station=m.quad_station[keep],
        quad_across=m.quad_across[keep], quad_bending_t3=m.quad_bending_t3[keep])
    return Weave(mesh, full.contact_thickness[used], full.yarn_direction[central], full.yarn_offset[central],
                 full.crimp_amplitude, full.thickness_scale)
