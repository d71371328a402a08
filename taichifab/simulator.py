"""Build a simulation from a validated scene and run it: the run loop, histories and outcome."""

from __future__ import annotations

import dataclasses
import time as wallclock
from dataclasses import dataclass, field

import numpy as np

from .analysis import Outcome, OutcomeTracker
from .config.loader import LoadedScene
from .config.schema import Scene
from .errors import ConfigError, SimulationError
from .features import Features
from .geometry.membrane import ply_stack
from .geometry.mesh import BoundaryKind, FabricMesh
from .geometry.projectile import RigidShape, SolidProjectile, place_meshed_projectile, rigid_shape, uses_mesh
from .geometry.weave import no_overlap_amplitude
from .homogenise import MembraneProps, resolve_membrane, weave_spec, yarn_material


@dataclass
class Setup:
    """Everything derived from a scene before Taichi starts (numpy and Python only)."""

    mesh: FabricMesh
    material: MembraneProps  # the ply's membrane material, or the yarn material of a meso ply
    projectile: RigidShape | SolidProjectile  # analytic rigid shape, or the placed hexahedral mesh
    features: Features
    projectile_start: np.ndarray  # centre, m
    projectile_velocity: np.ndarray  # m/s
    materials: list = field(default_factory=list)  # all element materials (empty: [material])
    quad_material: np.ndarray | None = None  # material index of each quad (None: all 0)
    layout: dict = field(default_factory=dict)  # element counts of a multi-scale ply


def plan(scene: Scene) -> Setup:
    """Derive mesh, materials, projectile and the feature record from a validated scene."""
    tgt = scene.target
    h = tgt.element_size_mm * 1e-3
    size = tgt.size_mm * 1e-3
    diameter = tgt.clamp.diameter_mm * 1e-3 if tgt.clamp.diameter_mm is not None else None
    if diameter is not None and tgt.clamp.kind == "circular" and diameter > size:
        raise ConfigError([("target.clamp.diameter_mm",
                            f"aperture ({tgt.clamp.diameter_mm} mm) larger than the ply (target.size_mm = {tgt.size_mm})")])
    extra_materials, layout = [], {}
    if tgt.model == "macro":
        material = _target_membrane(tgt)
        if size / h > 4000:
            raise ConfigError([("target.element_size_mm", "more than 4000 elements along a side; raise it")])
        mesh = ply_stack(tgt.plies, material.thickness, size=size, element_size=h,
                         clamp_kind=tgt.clamp.kind, clamp_diameter=diameter)
    elif tgt.model == "meso":
        material = _target_yarn(tgt)
        m = tgt.meso
        spec = dataclasses.replace(weave_spec(tgt.fabric, m.elements_across, m.elements_per_span, m.section),
                                   contact_min_fraction=m.contact_min_thickness_fraction)
        if size / spec.span * m.elements_per_span > 20000:
            raise ConfigError([("target.size_mm", "more than 20000 elements along a yarn; lower it or "
                                                  "target.meso.elements_per_span")])
        mesh = woven_stack(spec, tgt.plies, size, tgt.clamp.kind, diameter)
    else:  # multiscale
        material = _target_yarn(tgt)
        # the corners do not fail (as in the source: they sit where no perforation happens); with
        # the matched membrane's strength (the yarns' failure strain) they eroded in hundreds of
        # elements after the cross perforated, where the woven ply would shear (trellis) instead
        membrane = dataclasses.replace(_target_membrane(tgt), strength=None)
        m = tgt.meso
        spec = dataclasses.replace(weave_spec(tgt.fabric, m.elements_across, m.elements_per_span, m.section),
                                   contact_min_fraction=m.contact_min_thickness_fraction)
        from .geometry.projectile import projectile_diameter_mm

        width = tgt.multiscale.cross_width_mm
        width = (width if width is not None else 2.5 * projectile_diameter_mm(scene.projectile)) * 1e-3
        if width > size:
            raise ConfigError([("target.multiscale.cross_width_mm",
                                f"the cross ({width * 1e3:.3g} mm) is wider than the ply (target.size_mm = {tgt.size_mm})")])
        mesh, layout = multiscale_stack(spec, tgt.plies, size, width, h, membrane.thickness, tgt.clamp.kind, diameter)
        extra_materials = [membrane]
    p = scene.projectile
    meshed = uses_mesh(p)
    off = np.array(p.offset_mm, dtype=float) * 1e-3
    if p.aim == "yarn_gap":  # yarns run through the origin; the gap is half a pitch off in x and y
        off = off + 0.5 * weave_spec(tgt.fabric).span
    top = float(mesh.node_position[:, 2].min())
    half = 0.5 * float(np.max(mesh.node_contact_thickness if mesh.node_contact_thickness is not None
                               else [material.thickness]))
    clear_z = top - half - p.standoff_mm * 1e-3
    if meshed:
        shape = place_meshed_projectile(p, off, clear_z)
        kind = "mesh_rigid" if p.rigid else "mesh_elastic"
        start = shape.centre
    else:
        shape = rigid_shape(p)
        kind = "analytic_rigid"
        start = np.array([off[0], off[1], clear_z - shape.front_extent])
    from .geometry.projectile import velocity_direction

    velocity = velocity_direction(p) * p.velocity_m_s
    features = Features(
        has_erosion=any(mat.strength is not None for mat in [material] + extra_materials),
        has_contact=True,
        has_self_contact=tgt.model != "macro" or tgt.plies > 1 or meshed,
        has_friction=scene.contact.friction > 0.0,
        has_prescribed=False,
        has_bending=tgt.model != "macro" and tgt.meso.bending_scale > 0.0,
        projectile_kind=kind,
        analytic_shape=None if meshed else shape.kind,
        element_kinds=(("membrane_quad",) + (("bending_hinge",) if tgt.model != "macro" else ())
                       + (("hexahedron",) if kind == "mesh_elastic" else ())),
        force_assembly=scene.solver.force_assembly,
        fixed_time_step=scene.solver.time_step_us is not None,
        precision=scene.solver.precision,
        quad_formulation=tgt.meso.formulation if tgt.model != "macro" else "one_point",
    )
    quad_material = None
    if extra_materials:  # multiscale: yarn quads use the yarn material, membrane quads the membrane's
        quad_material = np.where(mesh.quad_yarn >= 0, 0, 1).astype(np.int32)
    return Setup(mesh, material, shape, features, start, velocity, [material] + extra_materials, quad_material,
                 layout)


def _target_yarn(tgt) -> MembraneProps:
    """The yarn material with target.meso.strength_scale applied (the yarn-level models'
    calibration knob, tied to the mesh it was calibrated on)."""
    material = yarn_material(tgt.fabric)
    scale = tgt.meso.strength_scale
    if material.strength is not None and scale != 1.0:
        material = dataclasses.replace(material, strength=material.strength * scale,
                                       label=f"{material.label} x{scale:g} strength")
    return material


def _target_membrane(tgt) -> MembraneProps:
    """The target's membrane material with target.membrane_strength_scale applied."""
    material = resolve_membrane(tgt.fabric, tgt.membrane_material)
    if material.strength is not None and tgt.membrane_strength_scale != 1.0:
        material = dataclasses.replace(material, strength=material.strength * tgt.membrane_strength_scale,
                                       label=f"{material.label} x{tgt.membrane_strength_scale:g} strength")
    return material


def multiscale_stack(spec, plies: int, size: float, width: float, membrane_size: float, membrane_thickness: float,
                     clamp_kind: str, diameter: float | None):
    """Multi-scale plies (geometry.multiscale) stacked at the weave's thickness, clamps applied:
    circular: nodes outside the aperture fixed; four_edges / two_edges: nodes on the square's
    edges (all / those at x = +-size/2) fixed. A circular clamp keeps a square one span wider
    than the aperture and drops the elements with every node clamped (they never move).
    Returns (mesh, layout counts)."""
    from .geometry.mesh import concatenate, select_quads
    from .geometry.multiscale import multiscale_ply

    spacing = 2.0 * no_overlap_amplitude(spec) + spec.thickness
    meshes, info = [], {}
    if clamp_kind == "circular":
        size = min(size, diameter + 2.0 * spec.span)
    for k in range(plies):
        mesh, info = multiscale_ply(spec, size, width, membrane_size, ply=k, z0=k * spacing,
                                    membrane_thickness=membrane_thickness)
        x = mesh.node_position
        if clamp_kind == "circular":
            mesh.node_boundary[np.hypot(x[:, 0], x[:, 1]) > 0.5 * diameter * (1.0 + 1e-9)] = BoundaryKind.FIXED
            moving = np.any(mesh.node_boundary[mesh.quad_conn] != BoundaryKind.FIXED, axis=1)
            mesh = select_quads(mesh, moving)
            info = dict(info, meso_elements=int(np.sum(mesh.quad_yarn >= 0)),
                        macro_elements=int(np.sum(mesh.quad_yarn < 0)))
        elif clamp_kind != "free":
            # the full-length yarns end within half an element of the edge (their stations are
            # whole elements from the centre), the membrane corners exactly on it: clamp both
            tol = 0.6 * spec.span / spec.elements_per_span
            edge = np.abs(x[:, 0]) > np.abs(x[:, 0]).max() - tol
            if clamp_kind == "four_edges":
                edge |= np.abs(x[:, 1]) > np.abs(x[:, 1]).max() - tol
            mesh.node_boundary[edge] = BoundaryKind.FIXED
        meshes.append(mesh)
    layout = dict(primary_yarns_per_side=info["primary_per_side"], cross_half_width_m=info["half_width"],
                  meso_elements_per_ply=info["meso_elements"], macro_elements_per_ply=info["macro_elements"])
    return concatenate(meshes), layout


def woven_stack(spec, plies: int, size: float, clamp_kind: str, diameter: float | None):
    """Yarn-level plies stacked at the weave's own thickness, with the clamp applied.

    circular: the patch is a disc one span wider than the aperture, nodes outside fixed;
    four_edges / two_edges: the yarn ends on the square's edges (all / the warp's) are fixed.
    Plies are spaced by the weave's own thickness, so stacked plies start just touching.
    """
    from .geometry.mesh import concatenate
    from .geometry.weave import WARP, plain_weave

    meshes = []
    spacing = 2.0 * no_overlap_amplitude(spec) + spec.thickness
    for k in range(plies):
        if clamp_kind == "circular":
            w = plain_weave(spec, diameter + 2.0 * spec.span, shape="circle", ply=k, z0=k * spacing,
                            clamp_radius=0.5 * diameter)
        else:
            w = plain_weave(spec, size, ply=k, z0=k * spacing)
            mesh = w.mesh
            if clamp_kind != "free":
                ends = _yarn_end_nodes(mesh, w.yarn_direction, only=WARP if clamp_kind == "two_edges" else None)
                mesh.node_boundary[ends] = BoundaryKind.FIXED
        meshes.append(w.mesh)
    return concatenate(meshes)


def _yarn_end_nodes(mesh, yarn_direction, only=None) -> np.ndarray:
    """Nodes of the first and last station of every yarn (of one direction if ``only``)."""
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


@dataclass
class RunResult:
    """What a run produced, in SI units, ready for io.write_result and render.

    history: name -> array over output samples (see io.py for the names);
    final: name -> array of the final state; summary: scalar outcome values; notes: warnings.
    """

    loaded: LoadedScene
    setup: Setup
    history: dict
    final: dict
    summary: dict
    notes: list = field(default_factory=list)
    launch_counts: dict = field(default_factory=dict)


def run(loaded: LoadedScene, arch: str | None = None, progress: bool = True,
        threads: int | None = None, setup: Setup | None = None, on_frame=None) -> RunResult:
    """Run a validated scene; ``arch`` overrides solver.arch; ``setup`` is :func:`plan`'s result
    when the caller already has it; ``on_frame(time_s, node_displacement_m (N, 3), quad_alive
    (E,))`` is called output.frames times over the run (and at the end)."""
    scene = loaded.scene
    setup = setup or plan(scene)
    arch = arch or scene.solver.arch
    from . import backend

    backend.init(arch, scene.solver.precision, threads=threads)
    from .model import ContactParams, build_model
    from .state import State

    model = build_model(
        setup.mesh, setup.materials or [setup.material], setup.features, quad_material=setup.quad_material,
        hourglass_coefficient=scene.solver.hourglass_coefficient,
        projectile=setup.projectile if isinstance(setup.projectile, RigidShape) else None,
        solid=setup.projectile if isinstance(setup.projectile, SolidProjectile) else None,
        contact=ContactParams(scene.contact.friction, scene.contact.penalty_scale),
        time_step_safety=scene.solver.time_step_safety,
        fixed_time_step=None if scene.solver.time_step_us is None else scene.solver.time_step_us * 1e-6,
        bending_scale=scene.target.meso.bending_scale)
    state = State(model)
    state.set_projectile(setup.projectile_start, setup.projectile_velocity)
    if model.solid is not None:
        state.set_solid_velocity(model, setup.projectile_velocity)
    surface = None
    if setup.features.has_self_contact:
        from .contact.surface import SurfaceContact, contact_groups

        c = scene.contact
        surface = SurfaceContact(model, contact_groups(setup.mesh), c.candidates_per_node, c.penalty_scale,
                                 c.friction, None if c.search_margin_mm is None else c.search_margin_mm * 1e-3)
    runner = Runner(model, state, setup, scene, arch, surface, on_frame)
    return runner.run(loaded, progress=progress)


class Runner:
    """The host-side run loop: steps in batches between outputs, records, decides, stops."""

    def __init__(self, model, state, setup: Setup, scene: Scene, arch: str, surface=None, on_frame=None):
        from .integrator import Integrator

        self.model, self.state, self.setup, self.scene, self.arch = model, state, setup, scene, arch
        self.surface = surface
        self.on_frame = on_frame
        frames = scene.output.frames if on_frame is not None else 0
        self.frame_times = [scene.solver.end_time_us * 1e-6 * k / frames for k in range(frames)] if frames else []
        self.profile_times = sorted(t * 1e-6 for t in scene.output.profile_times_us)
        self.profiles: list[tuple[float, dict]] = []
        self.integrator = Integrator(model, state, surface)
        self.tracker = OutcomeTracker()
        self.rows: list[dict] = []
        self.initial_energy = 0.5 * setup.projectile.mass * float(np.dot(setup.projectile_velocity,
                                                                          setup.projectile_velocity))
        from .backend import ti

        self._probe = ti.field(ti.f64, shape=2)
        self.peak_state = (0.0, 0.0, None)  # (last ply's shot-line deflection m, time s, node displacement m)
        self._eroded_seen = False

    def run(self, loaded: LoadedScene, progress: bool = True) -> RunResult:
        from .probes import fabric_probe

        sv = self.scene.solver
        end_time = sv.end_time_us * 1e-6
        interval = sv.output_interval_us * 1e-6
        next_out = 0.0
        t = 0.0
        started = wallclock.perf_counter()
        bar = _Progress(progress, end_time)
        outcome = None
        with bar:
            while t < end_time:
                if t >= next_out - 1e-15:
                    self.integrator.step(want_energy=True)
                    row = self._record(t, fabric_probe)
                    self._keep_peak(row)
                    next_out += interval
                    while self.profile_times and t >= self.profile_times[0]:
                        self.profile_times.pop(0)
                        self.profiles.append((t, self._profile()))
                    if self.frame_times and t >= self.frame_times[0]:
                        self.frame_times.pop(0)
                        self._frame(t)
                    bar.update(t, self.state.step[None])
                    outcome = self._decide(row) if sv.early_stop else None
                    if outcome is not None:
                        break
                else:
                    dt = float(self.state.dt[None])
                    batch = int((next_out - t) / dt) - 1 if dt > 0 else 0
                    for _ in range(max(1, batch)):
                        self.integrator.step(want_energy=False)
                t = float(self.state.time[None])
            self.integrator.sync()
        wall = wallclock.perf_counter() - started
        if self.on_frame is not None:
            self._frame(float(self.state.time[None]))
        if outcome is None:
            last = self.rows[-1]
            self.tracker.finish(last["time"], last["contact_nodes"] > 0, last["vel"][2],
                                last["blocking_nodes"])
        return self._result(loaded, wall)

    # ---------------------------------------------------------------- recording

    def _record(self, t: float, fabric_probe) -> dict:
        s, m = self.state, self.model
        shape = self.setup.projectile
        fabric_probe(m, s, m.features.has_erosion, shape.radius, shape.rear_extent, self._probe)
        probe = self._probe.to_numpy()
        eroded_j = float(s.eroded_energy[None])
        blocking = int(probe[0])  # fabric in the projectile's way (attached or not)
        per_ply = np.zeros(m.ply_count, dtype=np.int64)  # attached fabric of each ply ahead of the nose
        if blocking:
            in_way = self._blocking_attached(shape)
            per_ply = self._ahead_per_ply
            if eroded_j > 0.0:  # only erosion can detach fabric from the clamp
                blocking = int(in_way.sum())
        ke = s.part_kinetic.to_numpy()
        ie = s.part_internal.to_numpy()
        hg = s.part_hourglass.to_numpy()
        momentum = s.part_momentum.to_numpy()
        pos = np.array(s.projectile_pos[None].to_numpy(), dtype=float)
        vel = np.array(s.projectile_vel[None].to_numpy(), dtype=float)
        force = np.array(s.projectile_force_last[None].to_numpy(), dtype=float)
        disp = _impact_disp(s, m)
        row = dict(
            time=t, ke=ke, ie=ie, hg=hg, momentum=momentum, pos=pos, vel=vel, force=force,
            contact_J=-float(s.contact_work[None]), friction_J=float(s.friction_work[None]),
            eroded_J=float(s.eroded_energy[None]), external_J=float(s.external_work[None]),
            contact_nodes=int(s.contact_nodes[None]), blocking_nodes=blocking, blocking_per_ply=per_ply,
            max_deflection=float(probe[1]), impact_disp=disp, dt=float(s.dt[None]))
        s.contact_nodes[None] = 0
        total = float(ke.sum() + ie.sum() + hg.sum()) + row["contact_J"] + row["eroded_J"]
        row["total_J"] = total
        e0 = self.initial_energy
        row["balance_error"] = (total - e0 - row["external_J"]) / e0 if e0 > 0 else 0.0
        self.rows.append(row)
        if self.surface is not None and int(self.surface.overflow[None]):
            raise SimulationError(
                f"contact candidate list overflow at t = {t * 1e6:.3f} us: raise contact.candidates_per_node "
                f"(now {self.surface.capacity})")
        if not np.isfinite(total) or not np.all(np.isfinite(pos)):
            raise SimulationError(
                f"NaN/inf in the solution at t = {t * 1e6:.3f} us; lower solver.time_step_safety "
                "or solver.time_step_us")
        if abs(row["balance_error"]) > self.scene.solver.energy_error_limit:
            stable = float(s.dt[None]) / self.model.time_step_safety
            hint = ("solver.time_step_us is larger than the stable step "
                    f"({stable * 1e6:.4g} us)" if self.model.features.fixed_time_step
                    else "lower solver.time_step_safety")
            raise SimulationError(
                f"energy balance error {row['balance_error'] * 100:.1f}% of the initial energy at "
                f"t = {t * 1e6:.3f} us exceeds solver.energy_error_limit "
                f"({self.scene.solver.energy_error_limit * 100:.0f}%): the integration is unstable; {hint}")
        return row

    def _keep_peak(self, row: dict) -> None:
        """The fabric's displacement when the last ply's shot-line deflection peaks, up to the
        first output with erosion (the rows summary max_deflection_m looks at; what the
        back-face image shows: the pyramid at its largest)."""
        w = float(row["impact_disp"][-1])
        if not self._eroded_seen and w > self.peak_state[0]:
            nf = self.model.fabric_node_count
            self.peak_state = (w, row["time"], self.state.node_disp.to_numpy()[:nf].astype(np.float64))
        self._eroded_seen = self._eroded_seen or row["eroded_J"] > 0.0

    def _blocking_attached(self, shape) -> np.ndarray:
        """Live fabric nodes in the projectile's way that are still connected to the clamp, per ply.

        Connectivity through live elements only (contact does not hold fabric together), from
        scipy's connected components; recomputed only when an element has eroded since.
        """
        m, s = self.model, self.state
        alive = s.quad_alive.to_numpy().astype(bool)
        n_alive = int(alive.sum())
        if getattr(self, "_components_alive", None) != n_alive:
            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import connected_components

            conn = m.mesh.quad_conn[alive]
            rows = np.repeat(conn, 4, axis=1).ravel()
            cols = np.tile(conn, (1, 4)).ravel()
            nf = m.fabric_node_count
            graph = coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(nf, nf))
            _, label = connected_components(graph, directed=False)
            fixed = m.mesh.node_boundary == BoundaryKind.FIXED
            self._attached = np.isin(label, np.unique(label[fixed])) if fixed.any() else np.ones(nf, bool)
            self._load_path = self._attached & _on_intact_yarn(m.mesh, alive, nf)
            self._components_alive = n_alive
        nf = m.fabric_node_count
        x = m.mesh.node_position + s.node_disp.to_numpy()[:nf]
        v = s.node_vel.to_numpy()[:nf, 2]
        centre = np.asarray(s.projectile_pos[None].to_numpy(), dtype=float)
        from .probes import OUTRUN_ABS_M_S, OUTRUN_REL

        v_proj = float(s.projectile_vel[None][2])
        v_out = v_proj + OUTRUN_ABS_M_S + OUTRUN_REL * abs(v_proj)
        reach = shape.radius + 1e-3
        live = s.node_alive.to_numpy()[:nf].astype(bool) & (m.mesh.node_boundary != BoundaryKind.FIXED)
        lateral = np.hypot(x[:, 0] - centre[0], x[:, 1] - centre[1])
        in_way = (live & self._attached & (lateral < reach) & (x[:, 2] > centre[2] - shape.rear_extent) & (v < v_out))
        # a ply is pierced once none of its load paths lies ahead of the nose under the projectile:
        # attached fabric of unbroken yarns (a broken yarn's tail, though still attached at its
        # clamped end, carries no tension across the nose), or of the membrane
        ahead = live & self._load_path & (lateral < shape.radius) & (x[:, 2] > centre[2] + shape.front_extent)
        self._ahead_per_ply = np.bincount(m.mesh.node_ply[ahead], minlength=m.ply_count)
        return np.bincount(m.mesh.node_ply[in_way], minlength=m.ply_count)

    def _profile(self) -> dict:
        """The last ply's warp (along x, nodes near y = 0) and weft (along y, near x = 0)
        cross-sections through the impact point: {direction: (N, 2) in-plane position, u_z}, m."""
        m, s = self.model, self.state
        nf = m.fabric_node_count
        last = m.mesh.node_ply == m.ply_count - 1
        x = m.mesh.node_position
        u = s.node_disp.to_numpy()[:nf]
        alive = s.node_alive.to_numpy()[:nf].astype(bool)
        near = float(np.min(np.diff(np.unique(np.round(x[last, 0], 9))))) if last.sum() > 1 else 1e-3
        out = {}
        for name, along, across in (("warp", 0, 1), ("weft", 1, 0)):
            sel = np.flatnonzero(last & alive & (np.abs(x[:, across] + u[:, across]) < max(near, 0.1e-3)))
            order = sel[np.argsort(x[sel, along] + u[sel, along])]
            out[name] = np.column_stack([x[order, along] + u[order, along], u[order, 2]])
        return out

    def _frame(self, t: float) -> None:
        self.on_frame(t, self.state.node_disp.to_numpy()[:self.model.fabric_node_count].astype(np.float64),
                      self.state.quad_alive.to_numpy().astype(np.int8))

    def _decide(self, row: dict):
        return self.tracker.update(row["time"], row["contact_nodes"] > 0, row["vel"][2],
                                   row["blocking_nodes"])

    # ---------------------------------------------------------------- result

    def _result(self, loaded: LoadedScene, wall: float) -> RunResult:
        m, s = self.model, self.state
        rows = self.rows
        plies = m.ply_count
        hist = {
            "time_s": np.array([r["time"] for r in rows]),
            "projectile/position_m": np.array([r["pos"] for r in rows]),
            "projectile/velocity_m_s": np.array([r["vel"] for r in rows]),
            "projectile/contact_force_N": np.array([r["force"] for r in rows]),
            "contact_nodes": np.array([r["contact_nodes"] for r in rows], dtype=np.int32),
            "time_step_s": np.array([r["dt"] for r in rows]),
            "energy/total_J": np.array([r["total_J"] for r in rows]),
            "energy/initial_J": np.full(len(rows), self.initial_energy),
            "energy/hourglass_J": np.array([r["hg"].sum() for r in rows]),
            "energy/contact_J": np.array([r["contact_J"] for r in rows]),
            "energy/friction_J": np.array([r["friction_J"] for r in rows]),
            "energy/eroded_J": np.array([r["eroded_J"] for r in rows]),
            "energy/external_work_J": np.array([r["external_J"] for r in rows]),
            "energy/balance_error": np.array([r["balance_error"] for r in rows]),
            "back_face/max_node_deflection_m": np.array([r["max_deflection"] for r in rows]),
        }
        blocking = np.array([r["blocking_per_ply"] for r in rows])
        touched = np.array([r["contact_nodes"] > 0 for r in rows])
        first_touch = int(np.argmax(touched)) if touched.any() else len(rows)
        perforation_times = []
        for k in range(plies):
            clear = np.flatnonzero(blocking[first_touch:, k] == 0)
            perforation_times.append(float(rows[first_touch + clear[0]]["time"]) if clear.size else float("nan"))
        for k in range(plies):
            hist[f"energy/ply_{k + 1}/kinetic_J"] = np.array([r["ke"][k] for r in rows])
            hist[f"energy/ply_{k + 1}/internal_J"] = np.array([r["ie"][k] for r in rows])
            hist[f"energy/ply_{k + 1}/hourglass_J"] = np.array([r["hg"][k] for r in rows])
            hist[f"impact_point/ply_{k + 1}/displacement_m"] = np.array([r["impact_disp"][k] for r in rows])
            hist[f"momentum/ply_{k + 1}_kg_m_s"] = np.array([r["momentum"][k] for r in rows])
        p = m.projectile_part
        hist["energy/projectile/kinetic_J"] = np.array([r["ke"][p] for r in rows])
        hist["energy/projectile/internal_J"] = np.array([r["ie"][p] for r in rows])  # rigid: zero
        hist["energy/projectile/hourglass_J"] = np.array([r["hg"][p] for r in rows])
        hist["momentum/projectile_kg_m_s"] = np.array([r["momentum"][p] for r in rows])

        alive = s.quad_alive.to_numpy().astype(bool)[:m.quad_count]
        nf = m.fabric_node_count
        disp = s.node_disp.to_numpy().astype(np.float64)
        final = {
            "node_reference_m": m.mesh.node_position,
            "node_displacement_m": disp[:nf],
            "node_alive": s.node_alive.to_numpy()[:nf].astype(np.int8),
            "node_ply": m.mesh.node_ply,
            "node_boundary": m.mesh.node_boundary,
            "quad_connectivity": m.mesh.quad_conn,
            "quad_ply": m.mesh.quad_ply,
            "quad_alive": alive.astype(np.int8),
        }
        if m.solid is not None:  # the projectile's mesh, deformed (or moved, if rigid) at the end
            final["projectile/node_reference_m"] = m.solid.mesh.nodes
            final["projectile/node_displacement_m"] = disp[nf:]
            final["projectile/hexahedra"] = m.solid.mesh.hexes
        eroded = np.flatnonzero(~alive)
        fail_time = (s.quad_fail_time.to_numpy()[eroded].astype(np.float64)
                     if m.features.has_erosion else np.zeros(0))
        final["eroded_elements"] = eroded.astype(np.int64)
        final["failure_time_s"] = fail_time
        tr = self.tracker
        notes = list(tr.notes)
        from .geometry.projectile import diameter_note

        if diameter_note(self.scene.projectile):
            notes.append(diameter_note(self.scene.projectile))
        if m.features.fixed_time_step:
            ratio = float(s.dt_ratio_max[None])
            if ratio > 1.0:
                notes.append(f"solver.time_step_us exceeded the stable element step by up to {ratio:.2f}x")
        broken = [ids.tolist() for ids in _broken_yarns_per_ply(m.mesh, alive, plies)]
        final["broken_yarns"] = broken
        final["profiles"] = self.profiles
        if self.peak_state[2] is not None:
            final["peak_deflection"] = dict(time_s=self.peak_state[1], node_displacement_m=self.peak_state[2])
        summary = dict(
            impact_velocity_m_s=float(np.linalg.norm(self.setup.projectile_velocity)),
            projectile_mass_kg=float(self.setup.projectile.mass),
            residual_velocity_m_s=float(tr.residual_velocity),
            perforated=tr.decided == Outcome.PERFORATED,
            outcome=tr.decided.value,
            decision_time_s=float(tr.decision_time),
            wall_time_s=float(wall),
            steps=int(s.step[None]),
            arch=self.arch,
            precision=self.scene.solver.precision,
            energy_balance_error=float(np.max(np.abs(hist["energy/balance_error"]))),
            eroded_per_ply=[int(np.sum(m.mesh.quad_ply[eroded] == k)) for k in range(plies)],
            broken_yarns_per_ply=[len(b) for b in broken] if broken else None,
            element_count=int(m.quad_count),
            projectile=getattr(self.setup.projectile, "label", "") or self.scene.projectile.shape,
            projectile_kind=m.features.projectile_kind,
            projectile_elements=int(len(m.solid.mesh.hexes)) if m.solid is not None else 0,
            node_count=int(m.node_count),
            max_deflection_m=_peak_deflection(hist, plies),
            perforation_time_per_ply_s=perforation_times,
        )
        return RunResult(loaded, self.setup, hist, final, summary, notes, dict(self.integrator.launch_counts))


def _broken_yarns_per_ply(mesh, quad_alive: np.ndarray, plies: int) -> list:
    """Ids of the broken yarns of each ply (weave.broken_yarns; yarn ids count within a ply);
    an empty list for a model without yarns."""
    if mesh.quad_yarn is None:
        return []
    from .geometry.weave import broken_yarns

    out = []
    for k in range(plies):
        in_ply = mesh.quad_ply == k
        out.append(broken_yarns(_select_quads(mesh, in_ply), quad_alive[in_ply]))
    return out


def _on_intact_yarn(mesh, quad_alive: np.ndarray, node_count: int) -> np.ndarray:
    """Nodes on a live element of a yarn not broken anywhere, or on a live membrane element;
    every node of a model without yarns."""
    if mesh.quad_yarn is None:
        return np.ones(node_count, dtype=bool)
    intact = quad_alive.copy()
    for k, broken in enumerate(_broken_yarns_per_ply(mesh, quad_alive, int(mesh.quad_ply.max()) + 1)):
        if broken.size:
            intact &= ~((mesh.quad_ply == k) & np.isin(mesh.quad_yarn, broken))
    out = np.zeros(node_count, dtype=bool)
    out[mesh.quad_conn[intact].ravel()] = True
    return out


def _select_quads(mesh, keep: np.ndarray):
    """The yarn bookkeeping of a subset of quads (enough for weave.broken_yarns)."""
    from types import SimpleNamespace

    return SimpleNamespace(quad_yarn=mesh.quad_yarn[keep], quad_station=mesh.quad_station[keep],
                           quad_across=mesh.quad_across[keep])


def _peak_deflection(hist: dict, plies: int) -> float:
    """Largest deflection of the last ply on the shot line, m, up to its first erosion.

    After the first element erodes the shot-line node may be debris, whose motion is not a
    deflection of the fabric.
    """
    w = hist[f"impact_point/ply_{plies}/displacement_m"]
    eroding = np.flatnonzero(hist["energy/eroded_J"] > 0.0)
    end = eroding[0] + 1 if eroding.size else len(w)
    return float(np.max(w[:end]))


def _impact_disp(state, model) -> np.ndarray:
    """Out-of-plane displacement (m) of the node on the shot line, one value per ply."""
    return np.array([float(state.node_disp[int(i)][2]) for i in model.impact_node])


class _Progress:
    """A rich progress bar: simulated time, steps, ETA. One line when stdout is not a terminal."""

    def __init__(self, enabled: bool, end_time: float):
        self.enabled = enabled
        self.end_us = end_time * 1e6
        self._progress = None

    def __enter__(self):
        if self.enabled:
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self._progress = Progress(
                TextColumn("simulating"), BarColumn(),
                TextColumn("{task.completed:7.2f}/{task.total:.1f} us"),
                TextColumn("{task.fields[steps]} steps"), TimeRemainingColumn(), transient=False)
            self._progress.__enter__()
            self._task = self._progress.add_task("run", total=self.end_us, steps=0)
        return self

    def update(self, t: float, steps: int):
        if self._progress is not None:
            self._progress.update(self._task, completed=min(t * 1e6, self.end_us), steps=steps)

    def __exit__(self, *exc):
        if self._progress is not None:
            self._progress.__exit__(*exc)
        return False


def summary_line(result: RunResult) -> str:
    """The one-line summary the CLI prints."""
    s = result.summary
    kind = {"analytic_rigid": "rigid", "mesh_rigid": "rigid mesh", "mesh_elastic": "elastic"}.get(
        s.get("projectile_kind"), "")
    return (f"{result.loaded.scene.name} ({s.get('projectile', '')}, {kind}): impact "
            f"{s['impact_velocity_m_s']:.1f} m/s -> residual "
            f"{s['residual_velocity_m_s']:.1f} m/s, {s['outcome']}, "
            f"{sum(s['eroded_per_ply'])} eroded elements, "
            + (f"{sum(s['broken_yarns_per_ply'])} broken yarns, " if s.get("broken_yarns_per_ply") else "")
            + f"max deflection {s['max_deflection_m'] * 1e3:.2f} mm, "
            f"energy error {s['energy_balance_error'] * 100:.2f}%, {s['steps']} steps in "
            f"{s['wall_time_s']:.1f} s ({s['arch']}, {s['precision']})")

