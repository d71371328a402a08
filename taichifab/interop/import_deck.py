"""A target read from an LS-DYNA keyword deck (target.model: mesh), numpy only.

:func:`read_shell_deck` reads the deck's nodes, shells and clamp with dynakw (a maintained,
pure-Python keyword reader: the optional ``lsdyna`` extra, also in ``test``); :func:`deck_stack`
turns them into the fabric stack the rest of taichifab runs (geometry.mesh.FabricMesh), SI units:

- nodes: those the mapped shells use, renumbered in the deck's order (the projectile comes from
  the scene, so a deck's solids and their nodes are left out);
- shells: each *PART named in target.parts is a ply's yarns or membrane; a degenerate quad
  (N4 = N3) is a triangle; the material axis 1 of each shell from BETA (AOPT = 0: the angle from
  its 1-2 edge about its normal; 0 without the BETA option, i.e. along the 1-2 edge);
- yarn shells: each connected strip of a yarn part is one yarn (the crossing yarns of a woven
  ply share no nodes); its stations (quad_station) are the distinct positions of its elements'
  centres along the yarn's axis, and quad_across their order across it; the nodal thicknesses
  (THIC1-4) are the yarn section's at the nodes, those at or below the export's floor
  (interop/conventions.py, THICKNESS_FLOOR of the element's thickest) read as 0; the contact thickness
  is the nodal profile scaled so its thickest node is the yarn's thickness
  (target.fabric.yarn_thickness_mm), never below target.meso.contact_min_thickness_fraction of
  it: the generated weave's nodal profile is its section scaled to carry the fibre area (1.5
  times the section at its crown at 2 elements across), and its contact thickness the section,
  so the rule gives a generated ply's contact thickness back and keeps crossing yarns from
  starting inside each other; the bending hinges' t^3 is the nodes' cube (the generated weave
  integrates the section over each element's strip: the one difference a round trip keeps);
- membrane shells carry their material's thickness (a deck whose THIC disagree by more than 1 %
  is refused: the membrane's thickness is set by its areal density);
- the clamp: every node of the node sets of *BOUNDARY_SPC_SET, and of *BOUNDARY_SPC_NODE, fixed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError, TaichifabError
from ..geometry.mesh import BoundaryKind, FabricMesh
from .conventions import MM, THICKNESS_FLOOR


@dataclass
class ShellDeck:
    """What a deck holds for a target, SI units (m).

    node_id (N,) the deck's node ids; node_position (N, 3) m; shell_part (E,) PID; shell_nodes
    (E, 4) rows of node_position; shell_thickness (E, 4) m (NaN: none given); shell_beta (E,)
    degrees; spc_nodes: rows of node_position held by an SPC.
    """

    node_id: np.ndarray
    node_position: np.ndarray
    shell_part: np.ndarray
    shell_nodes: np.ndarray
    shell_thickness: np.ndarray
    shell_beta: np.ndarray
    spc_nodes: np.ndarray


def _fields(line: str, width: int = 10) -> list[str]:
    return [line[k:k + width].strip() for k in range(0, len(line.rstrip()), width)]


def _cards(raw: str) -> list[str]:
    return [line for line in raw.splitlines() if line.strip() and not line.lstrip().startswith("$")]


def read_shell_deck(path: Path) -> ShellDeck:
    """The nodes, shells and SPC'd nodes of the keyword deck at ``path`` (mm in the deck, m here)."""
    try:
        from dynakw import DynaKeywordReader
    except ImportError:  # pragma: no cover - the lsdyna extra is not installed
        raise TaichifabError("target.model: mesh reads keyword decks with dynakw: pip install 'taichifab[lsdyna]'")
    path = Path(path)
    if not path.is_file():
        raise ConfigError([("target.mesh_file", f"no such file: {path}")])
    with DynaKeywordReader(str(path)) as reader:
        keywords = list(reader.keywords())
    node_id, xyz = [], []
    eid, pid, nodes, thick, beta = [], [], [], [], []
    sets: dict[int, list[int]] = {}
    spc_sets, spc_nodes = [], []
    for kw in keywords:
        name = kw.full_keyword if kw.type.name == "UNKNOWN" else kw.keyword_string
        if name == "*NODE":
            c = kw.cards["Card 1"]
            node_id.append(np.asarray(c["NID"], np.int64))
            xyz.append(np.column_stack([c["X"], c["Y"], c["Z"]]).astype(float))
        elif name == "*ELEMENT_SHELL":
            c = kw.cards["Card 1"]
            n = len(c["EID"])
            eid.append(np.asarray(c["EID"], np.int64))
            pid.append(np.asarray(c["PID"], np.int64))
            nodes.append(np.column_stack([c[f"N{k}"] for k in range(1, 5)]).astype(np.int64))
            c2 = kw.cards.get("Card 2")
            if c2 is not None and "THIC1" in c2:
                thick.append(np.column_stack([c2[f"THIC{k}"] for k in range(1, 5)]).astype(float))
            else:
                thick.append(np.full((n, 4), np.nan))
            beta.append(np.asarray(c2["BETA"], float) if c2 is not None and "BETA" in c2 else np.zeros(n))
        elif name == "*SET_NODE" and kw.has_option("LIST"):
            sid = int(kw.cards["Card 1"]["SID"][0])
            c2 = kw.cards["Card 2"]
            ids = np.concatenate([np.asarray(c2[f"NID{k}"], np.int64) for k in range(1, 9)])
            sets.setdefault(sid, []).extend(int(i) for i in ids if i > 0)
        elif name == "*BOUNDARY_SPC_SET":
            spc_sets += [int(_fields(line)[0]) for line in _cards(kw.raw_data)]
        elif name == "*BOUNDARY_SPC_NODE":
            spc_nodes += [int(_fields(line)[0]) for line in _cards(kw.raw_data)]
    if not node_id or not eid:
        raise ConfigError([("target.mesh_file", f"{path}: no *NODE or no *ELEMENT_SHELL keyword")])
    ids = np.concatenate(node_id)
    row = {int(i): k for k, i in enumerate(ids)}
    missing = [s for s in spc_sets if s not in sets]
    if missing:
        raise ConfigError([("target.mesh_file", f"{path}: *BOUNDARY_SPC_SET names node set(s) {missing}, "
                                                "which no *SET_NODE_LIST defines")])
    held = sorted({row[i] for s in spc_sets for i in sets[s] if i in row} | {row[i] for i in spc_nodes if i in row})
    conn = np.concatenate(nodes)
    unknown = np.setdiff1d(conn[:, :4].ravel(), ids)
    if unknown.size:
        raise ConfigError([("target.mesh_file", f"{path}: shells use node ids no *NODE defines ({unknown[:5].tolist()} ...)")])
    return ShellDeck(node_id=ids, node_position=np.vstack(xyz) / MM, shell_part=np.concatenate(pid),
                     shell_nodes=np.vectorize(row.__getitem__, otypes=[np.int64])(conn),
                     shell_thickness=np.vstack(thick) / MM, shell_beta=np.concatenate(beta),
                     spc_nodes=np.asarray(held, np.int64))


def element_axis(x: np.ndarray, beta_deg: np.ndarray) -> np.ndarray:
    """(E, 2) the (x, y) components of material axis 1 of quads with corners x (E, 4, 3): the 1-2
    edge, in the plane normal to the diagonals' cross product, turned by beta about that normal;
    normalised in-plane (quad_reference projects it back on the element's plane)."""
    normal = np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    edge = x[:, 1] - x[:, 0]
    edge -= np.sum(edge * normal, axis=1, keepdims=True) * normal
    edge /= np.linalg.norm(edge, axis=1, keepdims=True)
    b = np.radians(beta_deg)[:, None]
    axis = np.cos(b) * edge + np.sin(b) * np.cross(normal, edge)
    flat = axis[:, :2]
    return flat / np.linalg.norm(flat, axis=1, keepdims=True)


def _yarns(conn: np.ndarray, node_count: int) -> np.ndarray:
    """(E,) the connected strip of each quad (quads sharing a node are one strip), 0-based."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    e = len(conn)
    rows = np.repeat(np.arange(e), 4)
    graph = coo_matrix((np.ones(4 * e), (rows, e + conn.ravel())), shape=(e + node_count,) * 2)
    _, label = connected_components(graph, directed=False)
    _, strip = np.unique(label[:e], return_inverse=True)
    return strip.astype(np.int32)


def _stations(centre: np.ndarray, axis: np.ndarray, strip: np.ndarray, length: np.ndarray):
    """(station, across) of each quad of the strips: a strip's stations are its elements' distinct
    positions along its mean axis (elements closer than a quarter of the element length are one
    station), numbered from 0; across: the order across the axis within a station, from 0."""
    station = np.zeros(len(strip), np.int32)
    side = np.zeros(len(strip))
    for s in np.unique(strip):
        members = np.flatnonzero(strip == s)
        a = axis[members].mean(axis=0)
        a /= np.linalg.norm(a)
        along = centre[members, :2] @ a
        side[members] = centre[members, :2] @ np.array([-a[1], a[0]])
        order = np.argsort(along, kind="stable")
        gap = np.diff(along[order]) > 0.25 * np.median(length[members])
        station[members[order]] = np.concatenate([[0], np.cumsum(gap)])
    order = np.lexsort((side, station, strip))
    first = np.ones(len(order), bool)
    first[1:] = (strip[order][1:] != strip[order][:-1]) | (station[order][1:] != station[order][:-1])
    start = np.maximum.accumulate(np.where(first, np.arange(len(order)), 0))
    across = np.empty(len(strip), np.int32)
    across[order] = np.arange(len(order)) - start
    return station, across


def deck_stack(tgt, materials: list, deck: ShellDeck | None = None) -> FabricMesh:
    """The FabricMesh of target ``tgt`` (config.schema.Target, model mesh) with ``materials``
    (build.materials.target_materials: [yarn, membrane], or [membrane] without yarn parts)."""
    deck = read_shell_deck(Path(tgt.mesh_file)) if deck is None else deck
    parts = tgt.parts
    found = sorted(set(deck.shell_part.tolist()))
    unmapped = [p for p in found if p not in parts]
    if unmapped:
        raise ConfigError([("target.parts", f"the deck's shell parts {unmapped} are not named (parts in the deck: "
                                            f"{found}); give each {{material: yarn | membrane, ply: K}}")])
    absent = sorted(p for p in parts if p not in found)
    if absent:
        raise ConfigError([("target.parts", f"parts {absent} have no shells in the deck (parts in it: {found})")])
    used = np.unique(deck.shell_nodes)
    new = np.full(len(deck.node_position), -1, np.int64)
    new[used] = np.arange(len(used))
    conn = new[deck.shell_nodes].astype(np.int32)
    x = deck.node_position[used]
    n = len(used)
    is_yarn = np.array([parts[p].material == "yarn" for p in deck.shell_part])
    ply = np.array([parts[p].ply - 1 for p in deck.shell_part], np.int32)
    corners = x[conn]
    axis = element_axis(corners, deck.shell_beta)
    boundary = np.zeros(n, np.int8)
    held = new[deck.spc_nodes]
    boundary[held[held >= 0]] = BoundaryKind.FIXED
    node_ply = np.zeros(n, np.int32)
    node_ply[conn.ravel()] = np.repeat(ply, 4)
    membrane = materials[-1]
    t = deck.shell_thickness
    given = ~np.isnan(t[~is_yarn]).any(axis=1)
    if given.any():
        off = np.abs(t[~is_yarn][given] / membrane.thickness - 1.0).max()
        if off > 0.01:
            raise ConfigError([("target.parts", f"membrane shells of the deck are up to {100 * off:.3g} % off the "
                                                f"membrane's thickness ({membrane.thickness * 1e3:.4g} mm, from its areal "
                                                "density); mesh them at that thickness")])
    mesh = FabricMesh(node_position=x, node_ply=node_ply, node_boundary=boundary, quad_conn=conn, quad_ply=ply,
                      quad_axis=axis)
    if not is_yarn.any():
        return mesh
    yt = t[is_yarn]
    if np.isnan(yt).any():
        raise ConfigError([("target.mesh_file", "yarn shells need nodal thicknesses (*ELEMENT_SHELL_THICKNESS or "
                                                "_BETA): the yarn section at each node")])
    yt = np.where(yt <= THICKNESS_FLOOR * (1.0 + 1e-6) * yt.max(axis=1, keepdims=True), 0.0, yt)
    node_t = np.zeros(n)
    np.maximum.at(node_t, conn[is_yarn].ravel(), yt.ravel())
    yarn_quads = np.flatnonzero(is_yarn)
    strip = _yarns(conn[yarn_quads], n)
    centre = corners[yarn_quads].mean(axis=1)
    length = np.linalg.norm(corners[yarn_quads, 1] - corners[yarn_quads, 0], axis=1)
    station, across = _stations(centre, axis[yarn_quads], strip, length)
    quad_yarn = np.full(len(conn), -1, np.int32)
    quad_yarn[yarn_quads] = strip
    quad_station = np.full(len(conn), -1, np.int32)
    quad_station[yarn_quads] = station
    quad_across = np.full(len(conn), -1, np.int32)
    quad_across[yarn_quads] = across
    yarn_thickness = tgt.fabric.yarn_thickness_mm * 1e-3
    section = node_t * (yarn_thickness / node_t.max())  # the profile with the yarn's own thickness at its crown
    contact = np.maximum(section, tgt.meso.contact_min_thickness_fraction * yarn_thickness)
    on_membrane_only = np.ones(n, bool)
    on_membrane_only[conn[yarn_quads].ravel()] = False
    node_t[on_membrane_only] = membrane.thickness  # as geometry/multiscale.py gives the corners' own nodes
    contact[on_membrane_only] = membrane.thickness
    mesh.node_thickness = node_t
    mesh.node_contact_thickness = contact
    mesh.quad_yarn = quad_yarn
    mesh.quad_station = quad_station
    mesh.quad_across = quad_across
    return mesh
