"""The static model: everything fixed once built (topology, rest geometry, masses, materials).

Built in one function, :func:`build_model`, from a numpy :class:`FabricMesh`: the node arrays
here, each element family in its own block (elements.kinds lists them; each block's numpy plan
is made by its reference module and its Taichi fields by its own class). Fields are struct of
arrays: one Taichi field per member; vectors keep their 3 components together (AoS within a
node, ``layout=ti.Layout.AOS`` asked for explicitly) because every kernel reads all three.
"""


from dataclasses import dataclass

import numpy as np

from . import backend
from .backend import ti
from .elements.hex_reference import hex_reference, lumped_hex_mass
from .elements.quad_reference import quad_plan
from .features import Features
from .geometry.mesh import BoundaryKind, FabricMesh
from .geometry.projectile import RigidShape
from .homogenise import MembraneProps


@dataclass(frozen=True)
class ContactParams:
    """friction: Coulomb coefficient, -; penalty_scale: k = scale m / dt^2, -; penetration_limit:
    the largest penetration aimed at, a fraction of the contact thickness (None: the step is not
    bounded by the contact; timestep.contact_step_length); step_bound: 'projectile' or 'pairs'
    (the single-surface contact's pairs bound the step too, and the step grows at most
    timestep.PAIR_BOUND_STEP_GROWTH a step)."""

    friction: float
    penalty_scale: float
    penetration_limit: float | None = None
    step_bound: str = "projectile"


def block_types() -> dict:
    """Element kind (elements.kinds) -> its block class; Model builds one of each kind it has."""
    from .elements.hexahedron import Hexahedra
    from .elements.hinge import Hinges
    from .elements.membrane import QuadMembranes
    from .rigid_body import RigidBody

    return {cls.kind: cls for cls in (QuadMembranes, Hinges, Hexahedra, RigidBody)}


@ti.data_oriented
class Model:
    """Fixed data of a simulation: the nodes, the element blocks and the solver constants.

    Nodes (N = node_count; the fabric's first, then a meshed projectile's):
      node_ref (N, 3) reference position, m; node_mass (N,) lumped mass, kg (each block adds its
      elements' share); node_boundary (N,) BoundaryKind; node_ply (N,) ply index (0 = impact
      side; projectile_part for the projectile's nodes); node_half_thickness (N,) contact offset,
      half the nodal thickness, m; node_prescribed_velocity (N, 3) m/s (only with prescribed nodes).
    Blocks (elements.kinds: one per kind in features.element_kinds, in step order), each owning
      its reference data, fields, materials, force kernel, stable step and energy terms:
      quads (elements.membrane.QuadMembranes: membrane and yarn quads), hinges
      (elements.hinge.Hinges: bending), hexes (elements.hexahedron.Hexahedra: an elastic meshed
      projectile), rigid_body (rigid_body.RigidBody: a rigid meshed projectile); None when absent.
      blocks: the present ones, in step order.
    Projectile: projectile_shape (analytic RigidShape, Python) or solid (SolidProjectile), mass
      projectile_mass kg; solid_faces (F, 4) a meshed projectile's surface for the contact;
      moving_node_count: nodes the central-difference update moves (a rigid body places its own).
    Solver constants: time_step_safety -, fixed_time_step s (0 = computed), contact params;
      contact_step_length m (0: none): the step is at most this over the projectile's speed;
      step_growth_limit (0: none): the most a step may exceed the last by, a ratio (contact.step_bound pairs).
    Strength: quad_strength_factor_np (E,) each quad's strength over its material's (stochastic
      yarn strength), or None.
    """

    def __init__(self, mesh: FabricMesh, materials: list[MembraneProps], quad_material: np.ndarray,
                 features: Features, hourglass_coefficient: float, projectile: RigidShape | None,
                 contact: ContactParams | None, time_step_safety: float, fixed_time_step: float | None,
                 bending_scale: float = 1.0, solid=None, hourglass_out_of_plane: str = "membrane",
                 quad_strength_factor: np.ndarray | None = None):
        self.features = features
        self.quad_strength_factor_np = quad_strength_factor
        self.mesh = mesh
        self.materials = list(materials)
        self.material_count = len(materials)
        self.projectile_shape = projectile
        self.solid = solid
        self.contact = contact
        self.time_step_safety = float(time_step_safety)
        self.fixed_time_step = float(fixed_time_step or 0.0)
        self.fabric_node_count = mesh.node_count
        self.quad_count = mesh.quad_count
        self.ply_count = mesh.ply_count
        has_projectile = projectile is not None or solid is not None
        self.part_count = self.ply_count + (1 if has_projectile else 0)
        self.projectile_part = self.ply_count if has_projectile else -1
        solid_nodes = solid.mesh.nodes if solid is not None else np.zeros((0, 3))
        self.node_count = mesh.node_count + len(solid_nodes)
        self.moving_node_count = self.node_count if solid is None or not solid.rigid else mesh.node_count
        if projectile is not None:
            self.projectile_mass = float(projectile.mass)
        if solid is not None:
            self.projectile_mass = float(solid.mass)
        self.solid_faces = solid.faces + mesh.node_count if solid is not None else np.zeros((0, 4), np.int64)

        quad_plan_ = (quad_plan(mesh, materials, quad_material, hourglass_coefficient, features.quad_formulation,
                                hourglass_out_of_plane=hourglass_out_of_plane, bending_scale=bending_scale)
                      if mesh.quad_count else None)
        self.quad_plan = quad_plan_
        self.quad_area_np = quad_plan_.ref.area if quad_plan_ else np.zeros(0)
        self.quad_mass_np = quad_plan_.mass if quad_plan_ else np.zeros(0)
        self.hex_reference = hex_reference(solid.mesh.nodes, solid.mesh.hexes) if solid is not None else None
        self._load_nodes(mesh, quad_plan_, solid_nodes)
        from .timestep import PAIR_BOUND_STEP_GROWTH, contact_step_length
        self.contact_step_length = (contact_step_length(contact, self.node_half_thickness_np[:mesh.node_count])
                                    if has_projectile and features.has_contact else 0.0)
        self.step_growth_limit = (PAIR_BOUND_STEP_GROWTH if self.contact_step_length > 0.0 and contact is not None
                                  and contact.step_bound == "pairs" and features.has_self_contact else 0.0)

        self.quads = self.hinges = self.hexes = self.rigid_body = None
        builders = dict(membrane_quad=lambda: self._quad_block(quad_plan_, features),
                        bending_hinge=lambda: self._hinge_block(quad_plan_, quad_material, bending_scale),
                        hexahedron=lambda: self._hex_block(hourglass_coefficient),
                        rigid_body=self._rigid_block)
        self.blocks = [b for b in (builders[kind]() for kind in features.element_kinds) if b is not None]
        # nodes the probes follow: the node nearest the shot line in each ply
        self.impact_node = np.array([self._nearest_on_axis(k) for k in range(self.ply_count)], dtype=np.int32)

    def _load_nodes(self, mesh: FabricMesh, plan, solid_nodes: np.ndarray) -> None:
        """Node arrays: the fabric's (masses and thicknesses from the quad plan), then the solid's
        (free, no contact thickness, masses lumped from its hexahedra)."""
        real, aos, n = backend.real, ti.Layout.AOS, self.node_count
        fabric_n, solid_n = mesh.node_count, len(solid_nodes)
        fabric_mass = plan.node_mass if plan is not None else np.zeros(fabric_n)
        node_thickness = plan.node_thickness if plan is not None else np.zeros(fabric_n)
        solid_mass = np.zeros(solid_n)
        if self.solid is not None:
            solid_mass = lumped_hex_mass(solid_n, self.solid.mesh.hexes, self.solid.density * self.hex_reference.volume)
        self.node_ref_np = np.concatenate([mesh.node_position, solid_nodes])
        self.node_mass_np = np.concatenate([fabric_mass, solid_mass])
        self.node_boundary_np = np.concatenate([mesh.node_boundary, np.full(solid_n, BoundaryKind.FREE)])
        node_ply = np.concatenate([mesh.node_ply, np.full(solid_n, self.projectile_part)])
        self.node_half_thickness_np = 0.5 * np.concatenate([node_thickness, np.zeros(solid_n)])
        self.node_ref = ti.Vector.field(3, real, shape=n, layout=aos)
        self.node_mass = ti.field(real, shape=n)
        self.node_boundary = ti.field(ti.i8, shape=n)
        self.node_ply = ti.field(ti.i32, shape=n)
        self.node_half_thickness = ti.field(real, shape=n)
        backend.load(self.node_ref, self.node_ref_np)
        backend.load(self.node_mass, self.node_mass_np)
        backend.load(self.node_boundary, self.node_boundary_np.astype(np.int8))
        backend.load(self.node_ply, node_ply.astype(np.int32))
        backend.load(self.node_half_thickness, self.node_half_thickness_np)
        if self.features.has_prescribed:
            self.node_prescribed_velocity = ti.Vector.field(3, real, shape=n, layout=aos)
            backend.load(self.node_prescribed_velocity,
                         np.concatenate([mesh.node_prescribed_velocity, np.zeros_like(solid_nodes)]))

    def _quad_block(self, plan, features: Features):
        if plan is None:
            return None
        from .elements.membrane import QuadMembranes
        from .elements.yarn_gauge import gauge_plan

        gauge = (gauge_plan(self.mesh, self.materials, plan.material, plan.ref.area * plan.thickness)
                 if features.has_erosion else None)
        self.quads = QuadMembranes(plan, self.materials, features.quad_formulation, features.scatter,
                                   self.fabric_node_count, gauge=gauge, keeps_diagonals=features.has_bending,
                                   diagonals_from_positions=features.has_self_contact,
                                   strength_factor=self.quad_strength_factor_np if features.has_erosion else None)
        return self.quads

    def _hinge_block(self, plan, quad_material: np.ndarray, bending_scale: float):
        if plan is None:
            return None
        from .elements.hinge import Hinges
        from .elements.hinge_reference import bending_frequency, hinge_plan

        self.hinge_reference = hinge_plan(self.mesh, self.materials, quad_material, plan.bending_thickness,
                                          bending_scale)
        frequency = bending_frequency(self.hinge_reference, self.mesh.quad_conn, self.mesh.node_position,
                                      self.node_mass_np[:self.fabric_node_count])
        self.hinges = Hinges(self.hinge_reference, self.mesh.quad_conn, self.fabric_node_count, self.quads,
                             frequency=frequency)
        return self.hinges

    def _hex_block(self, hourglass_coefficient: float):
        from .elements.hexahedron import Hexahedra

        from .elements.hex_reference import hex_gauss_points

        s = self.solid
        full = s.formulation == "full"
        self.hexes = Hexahedra(s.mesh.hexes + self.fabric_node_count, self.hex_reference, s, hourglass_coefficient,
                               formulation=s.formulation,
                               gauss=hex_gauss_points(s.mesh.nodes, s.mesh.hexes) if full else None)
        return self.hexes

    def _rigid_block(self):
        from .rigid_body import RigidBody

        s = self.solid
        self.rigid_body = RigidBody(s.mass, s.inertia, s.mesh.nodes - s.centre)
        return self.rigid_body

    def _nearest_on_axis(self, ply: int, offset=(0.0, 0.0)) -> int:
        ids = np.flatnonzero(self.mesh.node_ply == ply)
        d = np.hypot(self.mesh.node_position[ids, 0] - offset[0], self.mesh.node_position[ids, 1] - offset[1])
        return int(ids[np.argmin(d)])

    def total_fabric_mass(self) -> float:
        """Mass of all plies, kg (clamped nodes included)."""
        return float(self.node_mass_np[:self.fabric_node_count].sum())


def build_model(mesh: FabricMesh, materials: list[MembraneProps], features: Features, *,
                quad_material: np.ndarray | None = None, hourglass_coefficient: float = 0.05,
                projectile: RigidShape | None = None, contact: ContactParams | None = None,
                time_step_safety: float = 0.9, fixed_time_step: float | None = None,
                bending_scale: float = 1.0, solid=None, hourglass_out_of_plane: str = "membrane",
                quad_strength_factor: np.ndarray | None = None) -> Model:
    """Build the static model; Taichi must already be initialised (``backend.init``).
    quad_strength_factor: (E,) each quad's strength over its material's, - (stochastic yarn
    strength, strength_statistics.py); None: every quad at its material's strength."""
    if quad_material is None:
        quad_material = np.zeros(mesh.quad_count, dtype=np.int32)
    if features.has_prescribed and not np.any(mesh.node_boundary == BoundaryKind.PRESCRIBED):
        raise ValueError("features.has_prescribed but the mesh has no prescribed nodes")
    return Model(mesh, materials, quad_material, features, hourglass_coefficient, projectile,
                 contact, time_step_safety, fixed_time_step, bending_scale, solid, hourglass_out_of_plane,
                 quad_strength_factor)
