"""Structured quadrilateral membrane meshes: square plies, strips, and ply stacks."""

from __future__ import annotations

import math

import numpy as np

from .mesh import BoundaryKind, FabricMesh, concatenate


def grid(width: float, height: float, element_size: float, centre=(0.0, 0.0), z: float = 0.0):
    """Nodes and quads of a structured grid, element edges along x (warp) and y (weft).

    The element count per side is rounded to even, so a node sits at the centre.
    Returns (node_position (N, 3) m, quad_conn (E, 4)).
    """
    nx = max(2, 2 * math.ceil(width / element_size / 2))
    ny = max(1, 2 * math.ceil(height / element_size / 2)) if height > element_size else 1
    xs = centre[0] + np.linspace(-width / 2, width / 2, nx + 1)
    ys = centre[1] + np.linspace(-height / 2, height / 2, ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="xy")  # node id = j * (nx + 1) + i
    nodes = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    n0 = (j * (nx + 1) + i).ravel()
    conn = np.column_stack([n0, n0 + 1, n0 + nx + 2, n0 + nx + 1]).astype(np.int32)
    return nodes, conn


def _compact(nodes: np.ndarray, conn: np.ndarray):
    used = np.unique(conn)
    remap = -np.ones(len(nodes), dtype=np.int64)
    remap[used] = np.arange(len(used))
    return nodes[used], remap[conn].astype(np.int32)


def square_ply(size: float, element_size: float, clamp_kind: str, clamp_diameter: float | None,
               ply: int = 0, z: float = 0.0) -> FabricMesh:
    """One square ply of side ``size`` (m) centred on the shot line, with its clamp applied.

    clamp_kind: 'circular' fixes every node outside the aperture radius; only the aperture and
    one ring of elements beyond it are meshed, since the clamped fabric does not move. 'four_edges'
    fixes the boundary; 'two_edges' fixes the edges x = +-size/2; 'free' fixes nothing.
    """
    meshed = size
    if clamp_kind == "circular":
        radius = 0.5 * clamp_diameter
        meshed = min(size, 2.0 * radius + 4.0 * element_size)
    nodes, conn = grid(meshed, meshed, element_size, z=z)
    boundary = np.zeros(len(nodes), dtype=np.int8)
    if clamp_kind == "circular":
        r = np.hypot(nodes[:, 0], nodes[:, 1])
        outside = r > radius * (1.0 + 1e-9)
        keep = ~np.all(outside[conn], axis=1)  # elements with a node inside the aperture
        conn = conn[keep]
        nodes, conn = _compact(nodes, conn)
        r = np.hypot(nodes[:, 0], nodes[:, 1])
        boundary[:] = 0
        boundary = np.where(r > radius * (1.0 + 1e-9), BoundaryKind.FIXED, BoundaryKind.FREE).astype(np.int8)
    elif clamp_kind in ("four_edges", "two_edges"):
        half = 0.5 * meshed
        on_x = np.isclose(np.abs(nodes[:, 0]), half)
        on_y = np.isclose(np.abs(nodes[:, 1]), half)
        fixed = on_x | on_y if clamp_kind == "four_edges" else on_x
        boundary = np.where(fixed, BoundaryKind.FIXED, BoundaryKind.FREE).astype(np.int8)
    elif clamp_kind != "free":
        raise ValueError(f"unknown clamp kind {clamp_kind!r}")
    return FabricMesh(
        node_position=nodes,
        node_ply=np.full(len(nodes), ply, dtype=np.int32),
        node_boundary=boundary,
        quad_conn=conn,
        quad_ply=np.full(len(conn), ply, dtype=np.int32),
        quad_axis=np.tile([1.0, 0.0], (len(conn), 1)),
    )


def ply_stack(plies: int, spacing: float, **ply_kwargs) -> FabricMesh:
    """``plies`` identical plies at z = 0, spacing, 2 spacing, ... (ply 0 on the impact side)."""
    return concatenate([square_ply(ply=k, z=k * spacing, **ply_kwargs) for k in range(plies)])


def strip(length: float, element_size: float) -> FabricMesh:
    """A one-element-wide strip along x from 0 to ``length`` (m), all nodes free."""
    nodes, conn = grid(length, element_size, element_size)
    nodes[:, 0] += 0.5 * length
    return FabricMesh(
        node_position=nodes,
        node_ply=np.zeros(len(nodes), dtype=np.int32),
        node_boundary=np.zeros(len(nodes), dtype=np.int8),
        quad_conn=conn,
        quad_ply=np.zeros(len(conn), dtype=np.int32),
        quad_axis=np.tile([1.0, 0.0], (len(conn), 1)),
    )
