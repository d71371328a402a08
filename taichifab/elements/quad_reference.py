"""Reference geometry of one-point quadrilaterals (numpy only, testable without Taichi).

For each quad: an orthonormal reference frame (e1 along material axis 1, e2 in-plane, normal),
the shape-function gradients at the centre in that frame, the Flanagan-Belytschko hourglass base
vector, the area and the lumped nodal masses. Formulas: Flanagan & Belytschko, IJNME 17 (1981),
the bilinear quad with one-point quadrature and the gamma vectors orthogonal to linear fields.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

XI = np.array([-1.0, 1.0, 1.0, -1.0])
ETA = np.array([-1.0, -1.0, 1.0, 1.0])
HOURGLASS = np.array([1.0, -1.0, 1.0, -1.0])


@dataclass
class QuadReference:
    """Per-quad reference data, E quads.

    frame: (E, 3, 2) columns e1, e2 in global coordinates (e1 along material axis 1).
    dndx: (E, 4, 2) gradients of the shape functions at the centre in the frame, 1/m.
    gamma: (E, 4) hourglass base vectors (sum_a gamma_a X_a = 0, sum_a gamma_a = 0), -.
    area: (E,) reference area, m^2. normal: (E, 3) unit normal.
    length: (E,) the reference shape's characteristic length for the stable step
    (:func:`characteristic_length`), m.
    """

    frame: np.ndarray
    dndx: np.ndarray
    gamma: np.ndarray
    area: np.ndarray
    normal: np.ndarray
    length: np.ndarray


def quad_reference(node_position: np.ndarray, conn: np.ndarray, axis_2d: np.ndarray) -> QuadReference:
    """Reference data for quads ``conn`` (E, 4) over nodes (N, 3) with in-plane axes (E, 2)."""
    x = node_position[conn]  # (E, 4, 3)
    normal = np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    axis = np.column_stack([axis_2d, np.zeros(len(axis_2d))])
    e1 = axis - np.sum(axis * normal, axis=1, keepdims=True) * normal
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(normal, e1)
    centre = x.mean(axis=1, keepdims=True)
    local = np.stack([np.sum((x - centre) * e1[:, None], axis=2),
                      np.sum((x - centre) * e2[:, None], axis=2)], axis=2)  # (E, 4, 2)
    dn_dxi = np.stack([XI / 4.0, ETA / 4.0], axis=1)  # (4, 2)
    jac = np.einsum("eai,aj->eij", local, dn_dxi)  # dX_i / dxi_j
    det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
    if np.any(det <= 0):
        raise ValueError("quad with non-positive Jacobian (inverted or wrongly ordered nodes)")
    inv = np.linalg.inv(jac)
    dndx = np.einsum("aj,eji->eai", dn_dxi, inv)  # dN_a / dX_i
    h_dot_x = np.einsum("a,eai->ei", HOURGLASS, local)
    gamma = 0.25 * (HOURGLASS[None, :] - np.einsum("ei,eai->ea", h_dot_x, dndx))
    return QuadReference(
        frame=np.stack([e1, e2], axis=2), dndx=dndx, gamma=gamma, area=4.0 * det, normal=normal,
        length=characteristic_length(x, conn[:, 2] == conn[:, 3]))


def characteristic_length(x: np.ndarray, triangle: np.ndarray) -> np.ndarray:
    """L of the stable step dt = L / c for quads with corners x (E, 4, 3), m: A / longest edge,
    2 A / longest edge (the smallest altitude) where ``triangle`` (E,) (corner 3 = corner 2),
    A = |(x2 - x0) x (x3 - x1)| / 2; the formula elements/membrane.py's kernels apply to the
    current shape."""
    area = 0.5 * np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
    edge = np.linalg.norm(x - np.roll(x, 1, axis=1), axis=2).max(axis=1)
    return np.where(triangle, 2.0, 1.0) * area / edge


GAUSS = 1.0 / np.sqrt(3.0)
GAUSS_POINTS = np.array([[-GAUSS, -GAUSS], [GAUSS, -GAUSS], [GAUSS, GAUSS], [-GAUSS, GAUSS]])


def gauss_reference(node_position: np.ndarray, conn: np.ndarray, ref: QuadReference):
    """2 x 2 Gauss data of the fully integrated quad in each element's reference frame.

    Returns (dndx (E, 4, 4, 2): gradients at Gauss point g of N_a, 1/m; weight (E, 4): the
    area each point integrates, det J, m^2; their sum is the element area).
    """
    x = node_position[conn]
    centre = x.mean(axis=1, keepdims=True)
    local = np.einsum("eai,eij->eaj", x - centre, ref.frame)  # (E, 4, 2)
    dndx = np.zeros((len(conn), 4, 4, 2))
    weight = np.zeros((len(conn), 4))
    for g, (xi, eta) in enumerate(GAUSS_POINTS):
        dn = np.stack([XI * (1 + ETA * eta) / 4.0, ETA * (1 + XI * xi) / 4.0], axis=1)  # (4, 2)
        jac = np.einsum("eai,aj->eij", local, dn)
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        if np.any(det <= 0):
            raise ValueError("quad with non-positive Jacobian at a Gauss point")
        dndx[:, g] = np.einsum("aj,eji->eai", dn, np.linalg.inv(jac))
        weight[:, g] = det
    return dndx, weight


def lumped_mass(node_count: int, conn: np.ndarray, element_mass: np.ndarray) -> np.ndarray:
    """Row-sum lumping: a quarter of each element's mass to each of its nodes, kg; a third to
    each corner of a triangle (a degenerate quad, corner 3 = corner 2)."""
    mass = np.zeros(node_count)
    tri = conn[:, 2] == conn[:, 3]
    share = np.where(tri[:, None], np.array([1 / 3, 1 / 3, 1 / 3, 0.0]), 0.25) * np.asarray(element_mass)[:, None]
    np.add.at(mass, conn.ravel(), share.ravel())
    return mass


def hourglass_stiffness(coefficient: float, modulus: np.ndarray, thickness: np.ndarray,
                        area: np.ndarray, dndx: np.ndarray) -> np.ndarray:
    """Stiffness of the hourglass spring per element, N/m: kappa E t A sum_a |dN_a/dX|^2 / 2.

    For a square element this is kappa E t: the hourglass mode then costs kappa times the strain
    energy of a uniform strain of the same nodal amplitude over the element length.
    """
    return coefficient * modulus * thickness * area * np.sum(dndx**2, axis=(1, 2)) / 2.0


def node_element_incidence(node_count: int, conn: np.ndarray):
    """CSR lists of the (element, corner) slots touching each node, for gather assembly.

    Returns (start (N+1,), code (4E,)) with code = 4 * element + corner, sorted by node.
    """
    nodes = conn.ravel()
    codes = np.arange(nodes.size, dtype=np.int64)
    order = np.argsort(nodes, kind="stable")
    counts = np.bincount(nodes, minlength=node_count)
    start = np.concatenate([[0], np.cumsum(counts)])
    return start.astype(np.int32), codes[order].astype(np.int32)


@dataclass
class QuadPlan:
    """Everything the quad block needs, numpy only (E quads over the fabric's N nodes).

    conn (E, 4) node ids; material (E,) row in the materials list; ply (E,) ply index;
    ref: QuadReference; thickness (E,) mass and stiffness thickness, m; mass (E,) kg;
    hg_stiffness (E,) N/m; hg_twist_stiffness (E,) N/m the out-of-plane hourglass spring with
    solver.hourglass_out_of_plane 'twist' (None: the in-plane spring resists that mode too); node_mass (N,) lumped, kg; node_thickness (N,) the nodal thickness the
    contact offsets from (half of it each side), m; bending_thickness (N,) the nodal thickness
    the bending hinges use, m; gauss: (dndx (E, 4, 4, 2) 1/m, weight (E, 4) m^2) with the full
    formulation, else None.
    """

    conn: np.ndarray
    material: np.ndarray
    ply: np.ndarray
    ref: QuadReference
    thickness: np.ndarray
    mass: np.ndarray
    hg_stiffness: np.ndarray
    node_mass: np.ndarray
    node_thickness: np.ndarray
    bending_thickness: np.ndarray
    gauss: tuple | None
    hg_twist_stiffness: np.ndarray | None = None


def twist_hourglass_stiffness(shear_modulus: np.ndarray, thickness_cubed: np.ndarray, area: np.ndarray,
                              bending_scale: float) -> np.ndarray:
    """The out-of-plane hourglass spring per element, N/m: the plate's own stiffness of that mode.

    The mode is w = +-w0 at alternate corners, the bilinear w = 4 w0 x y / (a b) of a rectangle
    a x b, a uniform twist: kappa_xy = d2w/dxdy = 4 w0 / A. Its strain energy in an orthotropic
    plate with nu12 = 0 is U = 2 D66 kappa_xy^2 A, D66 = G12 t^3 / 12 (the twisting term of
    Kirchhoff plate theory: S. Timoshenko and S. Woinowsky-Krieger, *Theory of Plates and Shells*,
    2nd ed., McGraw-Hill 1959, ch. 11, eq. 212), so U = 8 G12 t^3 w0^2 / (3 A). The hourglass
    amplitude of the mode is q = sum_a gamma_a w_a = w0 (gamma = h / 4 on a rectangle), and
    U = k q^2 / 2 gives k = 16 G12 t^3 / (3 A), times the bending scale the hinges use. The
    hinges cannot resist it: the diagonal normal (x2 - x0) x (x3 - x1) of a twisted element does
    not turn. shear_modulus (E,) Pa; thickness_cubed (E,) m^3; area (E,) m^2."""
    return bending_scale * 16.0 * shear_modulus * thickness_cubed / (3.0 * area)


def quad_plan(mesh, materials: list, quad_material: np.ndarray, hourglass_coefficient: float,
              formulation: str, hourglass_out_of_plane: str = "membrane", bending_scale: float = 1.0) -> QuadPlan:
    """The quad block of a FabricMesh with element materials (MembraneProps, SI units).

    With variable nodal thickness (yarn elements) the one-point element carries the mean of its
    nodal thicknesses and its mass is lumped in equal quarters like its force, so mass and
    stiffness stay consistent across the yarn (waves at sqrt(E / rho) in every row); membrane
    elements of a multi-scale ply carry their material's thickness. Without nodal thickness each
    node takes the thickest element on it."""
    n = mesh.node_count
    ref = quad_reference(mesh.node_position, mesh.quad_conn, mesh.quad_axis)
    density = np.array([materials[m].density for m in quad_material])
    modulus = np.array([max(materials[m].E11, materials[m].E22) for m in quad_material])
    if mesh.node_thickness is not None:
        thickness = mesh.node_thickness[mesh.quad_conn].mean(axis=1)
        node_thickness = mesh.node_thickness
        if mesh.quad_yarn is not None and np.any(mesh.quad_yarn < 0):
            membrane = mesh.quad_yarn < 0
            thickness[membrane] = [materials[m].thickness for m in quad_material[membrane]]
    else:
        thickness = np.array([materials[m].thickness for m in quad_material])
        node_thickness = np.zeros(n)
        np.maximum.at(node_thickness, mesh.quad_conn.ravel(), np.repeat(thickness, 4))
    bending_thickness = mesh.node_thickness if mesh.node_thickness is not None else node_thickness
    if mesh.node_contact_thickness is not None:
        node_thickness = mesh.node_contact_thickness
    mass = density * thickness * ref.area
    twist = None
    if hourglass_out_of_plane == "twist" and formulation != "full":
        cubed = (mesh.node_thickness[mesh.quad_conn] ** 3).mean(axis=1) if mesh.node_thickness is not None else thickness**3
        if mesh.node_thickness is not None and mesh.quad_yarn is not None and np.any(mesh.quad_yarn < 0):
            membrane = mesh.quad_yarn < 0
            cubed[membrane] = thickness[membrane] ** 3
        shear = np.array([materials[m].G12 for m in quad_material])
        twist = twist_hourglass_stiffness(shear, cubed, ref.area, bending_scale)
    elif hourglass_out_of_plane not in ("membrane", "twist"):
        raise ValueError(f"hourglass_out_of_plane must be 'membrane' or 'twist', not {hourglass_out_of_plane!r}")
    gauss = gauss_reference(mesh.node_position, mesh.quad_conn, ref) if formulation == "full" else None
    return QuadPlan(conn=mesh.quad_conn, material=np.asarray(quad_material), ply=mesh.quad_ply, ref=ref,
                    thickness=thickness, mass=mass,
                    hg_stiffness=hourglass_stiffness(hourglass_coefficient, modulus, thickness, ref.area, ref.dndx),
                    node_mass=lumped_mass(n, mesh.quad_conn, mass), node_thickness=node_thickness,
                    bending_thickness=bending_thickness, gauss=gauss, hg_twist_stiffness=twist)
