"""A scene as one LS-DYNA keyword deck (numpy only: the built scene, no Taichi).

Units of the deck: mm, ms, kg, kN, GPa (so density kg/mm^3, velocity mm/ms = m/s, energy
kN mm = J), stated in *TITLE and the header comments. What is written, and how each taichifab
concept maps to a keyword (README, "Using taichifab with LS-DYNA / OpenRadioss"):

- fabric nodes 1..N, then the projectile's; *ELEMENT_SHELL_BETA for every fabric quad: its
  four nodal thicknesses (the mass and stiffness thickness of elements/quad_reference.quad_plan:
  a yarn quad's the yarn section's at its nodes, a membrane quad's its material's; a zero one at
  a yarn's edge as THICKNESS_FLOOR of the quad's thickest, since LS-DYNA reads 0 as the
  section's) and BETA, the
  angle from the element's 1-2 edge to its material axis 1 (the yarn's direction, the warp of a
  membrane) about the element normal, for MAT_002's AOPT = 0; a triangle is a degenerate quad
  (N4 = N3);
- one *PART per ply region (the yarns of a ply, the membrane of a ply) and one for the projectile;
  *SECTION_SHELL ELFORM 16 (fully integrated) for yarns, 9 (fully integrated membrane) for a
  membrane region, 2 and 5 (one point, with *HOURGLASS type 4 at the scene's coefficient) when the
  scene's quads are one-point; *MAT_ORTHOTROPIC_ELASTIC (MAT_002) with *MAT_ADD_EROSION at the
  maximum principal stress (SIGP1) for a material with a strength;
- the projectile: *ELEMENT_SOLID, *SECTION_SOLID (ELFORM 2, fully integrated; 1 with one-point
  hexahedra), *MAT_ELASTIC or *MAT_RIGID; an analytic sphere or cylinder is meshed with the same
  generator a meshed projectile uses, rigid, of the same mass;
- *CONTACT_ERODING_SINGLE_SURFACE over everything, with the scene's friction and the soft
  constraint penalty (SOFT = 1, SOFSCL = contact.penalty_scale: k = s m / dt^2 as here);
  *SET_NODE_LIST + *BOUNDARY_SPC_SET for the clamp; *INITIAL_VELOCITY_GENERATION for the
  projectile; *CONTROL_TERMINATION, *CONTROL_TIMESTEP (TSSFAC = solver.time_step_safety, ERODE =
  1), *DATABASE_GLSTAT, *DATABASE_MATSUM, *DATABASE_BINARY_D3PLOT at output.interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..build.scene import BuiltScene, build
from ..config.loader import LoadedScene
from ..errors import ConfigError
from .conventions import GPA, KG_MM3, MM, MS, THICKNESS_FLOOR
from .keyword_format import card, comment, id_rows, table_rows, title_card

CLAMP_SET = 1    # the clamped nodes' *SET_NODE_LIST id


@dataclass
class ExportPart:
    """One *PART of the deck: pid, title, the section and material ids, and the elements it
    holds (quads: fabric element indices; hexes: whether it is the projectile)."""

    pid: int
    title: str
    secid: int
    mid: int
    quads: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    projectile: bool = False
    hgid: int | None = None


def deck_parts(built: BuiltScene) -> list[ExportPart]:
    """Parts in order: for each ply, its yarns then its membrane (those present), then the
    projectile. Section ids: 1 yarn shells, 2 membrane shells, 3 the projectile's solids; material
    ids: 1 + the index in built.materials, the projectile's after them."""
    mesh = built.mesh
    yarn = mesh.quad_yarn >= 0 if mesh.quad_yarn is not None else np.zeros(len(mesh.quad_conn), bool)
    one_point = built.features.quad_formulation == "one_point"
    parts: list[ExportPart] = []
    for ply in range(int(mesh.quad_ply.max()) + 1):
        for is_yarn, name, secid in ((True, "yarns", 1), (False, "membrane", 2)):
            quads = np.flatnonzero((mesh.quad_ply == ply) & (yarn == is_yarn))
            if len(quads) == 0:
                continue
            materials = np.unique(built.quad_material[quads])
            if len(materials) != 1:
                raise ValueError(f"ply {ply + 1} {name}: {len(materials)} materials in one region")
            parts.append(ExportPart(len(parts) + 1, f"ply {ply + 1} {name}", secid, int(materials[0]) + 1, quads,
                                  hgid=1 if one_point else None))
    solid_one_point = getattr(built.projectile, "formulation", "full") == "one_point" and not built.projectile_record.rigid
    parts.append(ExportPart(len(parts) + 1, "projectile", 3, len(built.materials) + 1, projectile=True,
                          hgid=1 if solid_one_point else None))
    return parts


def meshed_projectile(loaded: LoadedScene, built: BuiltScene):
    """The projectile as hexahedra (geometry.projectile.SolidProjectile, SI units, placed): the
    scene's own when it is meshed, else its analytic shape meshed rigid by the same generator."""
    if built.projectile_record.meshed:
        return built.projectile
    from ..build.projectile import place_projectile

    p = loaded.scene.projectile.model_copy(update={"representation": "mesh", "rigid": True})
    scene = loaded.scene.model_copy(update={"projectile": p})
    return place_projectile(scene, built.mesh, built.material.thickness).body


def element_beta(node_position: np.ndarray, conn: np.ndarray, axis_2d: np.ndarray) -> np.ndarray:
    """(E,) the angle, degrees, from each quad's 1-2 edge to its material axis 1 about the quad's
    normal (the diagonals' cross product, as elements/quad_reference.py), both projected on the
    plane normal to it: MAT_002's BETA with AOPT = 0."""
    x = node_position[conn]
    normal = np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)

    def in_plane(v):
        v = v - np.sum(v * normal, axis=1, keepdims=True) * normal
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    edge = in_plane(x[:, 1] - x[:, 0])
    axis = in_plane(np.column_stack([axis_2d, np.zeros(len(axis_2d))]))
    sin = np.sum(np.cross(edge, axis) * normal, axis=1)
    cos = np.sum(edge * axis, axis=1)
    return np.degrees(np.arctan2(sin, cos))


def element_thickness(built: BuiltScene) -> np.ndarray:
    """(E, 4) the nodal thicknesses of each quad, m: a yarn quad's from the yarn section
    (mesh.node_thickness), a membrane quad's its material's (quad_reference.quad_plan's rule)."""
    mesh = built.mesh
    material_t = np.array([built.materials[m].thickness for m in built.quad_material])
    t = np.repeat(material_t[:, None], 4, axis=1)
    if mesh.node_thickness is not None:
        yarn = mesh.quad_yarn >= 0 if mesh.quad_yarn is not None else np.ones(len(t), bool)
        t[yarn] = mesh.node_thickness[mesh.quad_conn[yarn]]
    return t


def deck_text(loaded: LoadedScene, built: BuiltScene | None = None) -> str:
    """The keyword deck of ``loaded`` (config.loader.LoadedScene) as text."""
    built = build(loaded.scene) if built is None else built
    if built.strength is not None:
        raise ConfigError([("target.meso.strength_statistics",
                            "a deck carries one strength per material (*MAT_ADD_EROSION); export the scene with "
                            "strength_statistics 'none' (--set target.meso.strength_statistics=none)")])
    scene, mesh = loaded.scene, built.mesh
    body = meshed_projectile(loaded, built)
    parts = deck_parts(built)
    n_fabric = mesh.node_count
    lines = ["*KEYWORD",
             comment(f"taichifab export of scene '{scene.name}' (config hash {loaded.config_hash})"),
             comment("units: length mm, time ms, mass kg, force kN, stress GPa, density kg/mm^3, "
                     "velocity mm/ms = m/s, energy J"),
             "*TITLE", title_card(f"taichifab {scene.name} (mm, ms, kg, kN, GPa)")]
    lines += _controls(built)
    lines += _materials(built, body, parts)
    lines += _nodes(mesh.node_position, body.mesh.nodes)
    lines += _shells(built, parts)
    lines += _solids(body, parts[-1].pid, n_fabric, len(mesh.quad_conn))
    lines += _clamp(built)
    lines += _contact(built)
    lines += _velocity(built, parts[-1].pid)
    lines.append("*END")
    return "\n".join(lines) + "\n"


def write_deck(loaded: LoadedScene, path: Path, built: BuiltScene | None = None) -> Path:
    """Write the deck to ``path`` (through a temporary file renamed at the end, so a deck that is
    there is complete); returns the path. ``built``: the scene already built, if it is."""
    path = Path(path)
    text = deck_text(loaded, built)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    tmp.replace(path)
    return path


def _controls(built: BuiltScene) -> list[str]:
    s = built.solver
    out = [comment("ENDTIM, ENDCYC, DTMIN, ENDENG, ENDMAS"), "*CONTROL_TERMINATION", card([s.end_time * MS]),
           comment("DTINIT, TSSFAC, ISDO, TSLIMT, DT2MS, LCTM, ERODE, MS1ST"), "*CONTROL_TIMESTEP",
           card([0.0, s.time_step_safety, 0, 0.0, 0.0, 0, 1, 0])]
    for name in ("*DATABASE_GLSTAT", "*DATABASE_MATSUM"):
        out += [name, card([s.output_interval * MS, 1])]
    out += ["*DATABASE_BINARY_D3PLOT", card([s.output_interval * MS])]
    return out


def _materials(built: BuiltScene, body, parts: list[ExportPart]) -> list[str]:
    out = []
    if any(p.hgid for p in parts):
        out += [comment("HGID, IHQ, QM: stiffness hourglass control of the one-point elements"), "*HOURGLASS",
                card([1, 4, built.solver.hourglass_coefficient])]
    one_point = built.features.quad_formulation == "one_point"
    out += [comment("SECID, ELFORM, SHRF, NIP, PROPT, QR/IRID, ICOMP, SETYP / T1..T4 (from the nodes)"),
            "*SECTION_SHELL", card([1, 2 if one_point else 16, 0.8333, 2, 1]), card([0.0, 0.0, 0.0, 0.0]),
            "*SECTION_SHELL", card([2, 5 if one_point else 9, 0.8333, 1, 1]), card([0.0, 0.0, 0.0, 0.0]),
            "*SECTION_SOLID", card([3, 1 if getattr(body, "formulation", "full") == "one_point" else 2])]
    for i, m in enumerate(built.materials):
        nu21 = m.nu12 * m.E22 / m.E11
        out += [comment(f"material {i + 1}: {m.label} (MID, RO, EA, EB, EC, PRBA, PRCA, PRCB / "
                        "GAB, GBC, GCA, AOPT / ... / BETA)"),
                "*MAT_ORTHOTROPIC_ELASTIC",
                card([i + 1, m.density * KG_MM3, m.E11 * GPA, m.E22 * GPA, m.E22 * GPA, nu21, nu21, 0.0]),
                card([m.G12 * GPA, m.G12 * GPA, m.G12 * GPA, 0.0]), card([0.0] * 6), card([0.0] * 7)]
        if m.strength is not None:
            criterion = "" if m.failure == "max_principal" else f" (taichifab's criterion is {m.failure}: nearest)"
            out += [comment(f"MID, EXCL, MXPRES, MNEPS, EFFEPS, VOLEPS, NUMFIP, NCS / MNPRES, SIGP1{criterion}"),
                    "*MAT_ADD_EROSION", card([i + 1, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0]),
                    card([0.0, m.strength * GPA])]
    mid = len(built.materials) + 1
    if built.projectile_record.rigid:
        out += [comment("projectile: MID, RO, E, PR, N, COUPLE, M, ALIAS / CMO, CON1, CON2 / A1..V3"),
                "*MAT_RIGID", card([mid, body.density * KG_MM3, body.E * GPA, body.nu]), card([0.0, 0, 0]),
                card([0.0] * 6)]
    else:
        out += [comment("projectile: MID, RO, E, PR"), "*MAT_ELASTIC",
                card([mid, body.density * KG_MM3, body.E * GPA, body.nu])]
    for p in parts:
        out += ["*PART", title_card(p.title), card([p.pid, p.secid, p.mid, 0, p.hgid or 0])]
    return out


def _nodes(fabric: np.ndarray, solid: np.ndarray) -> list[str]:
    x = np.vstack([fabric, solid]) * MM
    ids = np.arange(1, len(x) + 1)
    return ["*NODE", comment("NID, X, Y, Z (mm)")] + table_rows(
        (ids, x[:, 0], x[:, 1], x[:, 2]), ("%8d", "%16.9g", "%16.9g", "%16.9g"))


def _shells(built: BuiltScene, parts: list[ExportPart]) -> list[str]:
    mesh = built.mesh
    conn = mesh.quad_conn + 1
    thickness = element_thickness(built)
    thickness = np.maximum(thickness, THICKNESS_FLOOR * thickness.max(axis=1, keepdims=True)) * MM
    beta = element_beta(mesh.node_position, mesh.quad_conn, mesh.quad_axis)
    pid = np.zeros(len(conn), np.int64)
    for p in parts:
        pid[p.quads] = p.pid
    eid = np.arange(1, len(conn) + 1)
    first = table_rows((eid, pid, conn[:, 0], conn[:, 1], conn[:, 2], conn[:, 3]), ("%8d",) * 6)
    second = table_rows((*thickness.T, beta), ("%16.9g",) * 5)
    out = ["*ELEMENT_SHELL_BETA", comment("EID, PID, N1..N4 / THIC1..THIC4 (mm), BETA (degrees)")]
    for a, b in zip(first, second):
        out += [a, b]
    return out


def _solids(body, pid: int, node_offset: int, element_offset: int) -> list[str]:
    hexes = body.mesh.hexes + node_offset + 1
    eid = np.arange(element_offset + 1, element_offset + len(hexes) + 1)
    return ["*ELEMENT_SOLID", comment("EID, PID, N1..N8")] + table_rows(
        (eid, np.full(len(hexes), pid), *hexes.T), ("%8d",) * 10)


def _clamp(built: BuiltScene) -> list[str]:
    fixed = built.boundary.fixed_nodes
    if len(fixed) == 0:
        return []
    return ([comment(f"the clamp ({built.boundary.clamp_kind}): SID / node ids"), "*SET_NODE_LIST",
             card([CLAMP_SET])] + id_rows(fixed + 1)
            + [comment("NSID, CID, DOFX, DOFY, DOFZ, DOFRX, DOFRY, DOFRZ"), "*BOUNDARY_SPC_SET",
               card([CLAMP_SET, 0, 1, 1, 1, 1, 1, 1])])


def _contact(built: BuiltScene) -> list[str]:
    c = built.contact
    return [comment("SSID, MSID, SSTYP (5: everything), MSTYP / FS, FD, DC, VC, VDC, PENCHK, BT, DT / "
                    "SFS, SFM, ... / ISYM, EROSOP, IADJ / SOFT, SOFSCL"),
            "*CONTACT_ERODING_SINGLE_SURFACE", card([0, 0, 5, 0]),
            card([c.friction, c.friction, 0.0, 0.0, 100.0 * c.damping]),
            card([1.0, 1.0]), card([0, 1, 1]), card([1, c.penalty_scale])]


def _velocity(built: BuiltScene, pid: int) -> list[str]:
    v = built.projectile_record.velocity  # m/s = mm/ms
    return [comment("ID, STYP (2: part), OMEGA, VX, VY, VZ (mm/ms) / XC, YC, ZC, NX, NY, NZ, PHASE, IRIGID"),
            "*INITIAL_VELOCITY_GENERATION", card([pid, 2, 0.0, float(v[0]), float(v[1]), float(v[2])]),
            card([0.0] * 6)]


def deck_summary(loaded: LoadedScene, built: BuiltScene | None = None) -> dict:
    """What the deck holds, SI units, for the CLI's report and the tests' read-back checks:
    node and element counts, each part's title and mass (kg: a shell's rho A mean(t), the
    projectile's its mass), the clamped node count and the projectile's mass."""
    built = build(loaded.scene) if built is None else built
    body = meshed_projectile(loaded, built)
    mesh = built.mesh
    x = mesh.node_position[mesh.quad_conn]
    area = 0.5 * np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
    density = np.array([built.materials[m].density for m in built.quad_material])
    quad_mass = density * area * element_thickness(built).mean(axis=1)
    parts = deck_parts(built)
    masses = {p.title: float(quad_mass[p.quads].sum()) for p in parts if not p.projectile}
    masses["projectile"] = float(body.mass)
    return {"nodes": int(mesh.node_count + len(body.mesh.nodes)), "shells": int(len(mesh.quad_conn)),
            "solids": int(len(body.mesh.hexes)), "part_mass_kg": masses,
            "clamped_nodes": int(len(built.boundary.fixed_nodes)), "projectile_mass_kg": float(body.mass),
            "velocity_m_s": float(math.sqrt(float(np.sum(built.projectile_record.velocity ** 2))))}
