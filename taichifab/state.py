"""Per-step state: what a time step changes. One long-lived State is updated in place.

Fields exist only for the physics the feature record asks for (no erosion: no failure flags; no
friction: no tangential history; scatter assembly: no per-element force slots).
"""


import numpy as np

from . import backend
from .backend import ti
from .fixed_point import FixedSums
from .model import Model
from .timestep import HUGE_TIME_STEP


@ti.data_oriented
class State:
    """Time-varying data.

    Nodes: node_disp (N, 3) displacement from node_ref, m (kept instead of positions so f32
      strains stay accurate); node_vel (N, 3) velocity at the last half step, m/s;
      node_force_int (N, 3) internal force, N; node_force_contact (N, 3) contact force, N;
      node_alive (N,) 1 while some element holds the node; node_live_elems (N,) live elements
      on the node (erosion only); node_friction (N, 3) tangential friction force history, N
      (analytic projectile); node_force_friction (N, 3) the single-surface contact's friction
      force of this step, N, a part of node_force_contact kept apart for the frictional-work
      account (surface_friction: it exists); node_pos (N, 3) current position X + u, m
      (single-surface contact only).
    Quads: quad_alive (E,); quad_force (4E, 3) per-corner forces for gather assembly, N;
      quad_failing (E,) failure criterion met this step; quad_fail_time (E,) s (-1 = intact);
      quad_strain_energy (E,) J, written on failure: the energy moved to the eroded account;
      quad_removal (E,) 1: a quad of free debris the host removes, failing at the next step
      (solver.free_debris: remove);
      quad_measure (E,) the failure measure of this step, the largest of the element's points
      (failure.py: Pa, or - for a strain criterion), read by the result series; quad_peak_ratio
      (E,) the largest measure over its limit the quad reached in the run, - (damage.py).
    Projectile: projectile_pos, projectile_vel (3,) m, m/s; projectile_force (3,) N being
      accumulated; projectile_force_last (3,) N of the last completed step.
    Clock: time (f64) s; dt, dt_prev, dt_stable s; step; dt_ratio_max (fixed step / stable);
    dt_contact s, the contact's bound on the next step, contact_bound_steps (steps it set) and
    projectile_node_speed m/s; with contact.step_bound pairs, dt_pairs s (the pairs' bound on this
    step) and dt_free_prev s (the step before without it) (timestep.py).
    Energy accounts, f64, J: part_kinetic, part_internal, part_hourglass (P parts: plies then
      projectile; filled on energy steps only); part_momentum (P, 3) momentum at t^n, kg m/s;
      contact_work (work done by contact forces on all bodies, cumulative), friction_work
      (frictional dissipation: minus the friction forces' work, cumulative), eroded_energy,
      external_work (by prescribed nodes).
    Counters: contact_nodes (node-segment contacts summed over the steps since the last output,
      fabric self-contact included; 0 = no contact in that interval); projectile_contacts (the
      contacts among them that involve the projectile: what the outcome rules read);
      sample_overlap_ratio (the deepest single-surface contact pair since the last output, depth
      over the pair's contact thickness); eroded_count (elements eroded so far: the outcome's
      clamp connectivity is recomputed when it changes).
    Deterministic mode (solver.deterministic): fixed, the integer twins of the shared sums
      (fixed_point.FixedSums); None otherwise.
    """

    def __init__(self, model: Model):
        real = backend.real
        f = model.features
        n, p = model.node_count, max(1, model.part_count)
        e = max(1, model.quad_count)  # a projectile-only model keeps one unused slot
        aos = ti.Layout.AOS
        self.node_disp = ti.Vector.field(3, real, shape=n, layout=aos)
        self.node_vel = ti.Vector.field(3, real, shape=n, layout=aos)
        self.node_force_int = ti.Vector.field(3, real, shape=n, layout=aos)
        self.node_force_contact = ti.Vector.field(3, real, shape=n, layout=aos)
        self.node_alive = ti.field(ti.i8, shape=n)
        self.quad_alive = ti.field(ti.i8, shape=e)
        self.quad_force = ti.Vector.field(3, real, shape=4 * e, layout=aos) if not f.scatter else None
        self.quad_failing = ti.field(ti.i8, shape=e) if f.has_erosion else None
        self.quad_fail_time = ti.field(ti.f32, shape=e) if f.has_erosion else None
        # each quad's failure measure at this step, the largest of its points (failure.py: Pa, or -
        # for a strain criterion), for the result series (output.d3plot)
        self.quad_measure = ti.field(ti.f32, shape=e) if f.has_erosion else None
        # the largest measure / limit each quad has reached over the run (damage.py: elastic yarns)
        self.quad_peak_ratio = ti.field(ti.f32, shape=e) if f.has_erosion else None
        self.quad_strain_energy = ti.field(ti.f64, shape=e) if f.has_erosion else None
        self.node_live_elems = ti.field(ti.i32, shape=n) if f.has_erosion else None
        # the quads of free debris the host removes (runloop/debris.py): they fail at the next step
        self.removes_debris = bool(f.removes_free_debris)  # read with ti.static in the element kernels
        self.quad_removal = ti.field(ti.i8, shape=e) if self.removes_debris else None
        # current positions, kept only for the single-surface contact (read many times per step)
        self.node_pos = ti.Vector.field(3, real, shape=n, layout=aos) if f.has_self_contact else None
        if f.has_self_contact:
            backend.load(self.node_pos, model.node_ref_np)
        self.node_friction = (ti.Vector.field(3, real, shape=n, layout=aos)
                              if f.has_contact and f.has_friction else None)
        # the single-surface contact's friction forces, apart, for the frictional-work account
        self.surface_friction = bool(f.has_self_contact and f.has_friction)
        self.node_force_friction = (ti.Vector.field(3, real, shape=n, layout=aos)
                                    if self.surface_friction else None)
        self.projectile_pos = ti.Vector.field(3, ti.f64, shape=())
        self.projectile_vel = ti.Vector.field(3, ti.f64, shape=())
        self.projectile_force = ti.Vector.field(3, ti.f64, shape=())
        self.projectile_force_last = ti.Vector.field(3, ti.f64, shape=())
        self.time = ti.field(ti.f64, shape=())
        self.dt = ti.field(real, shape=())
        self.dt_prev = ti.field(real, shape=())
        self.dt_stable = ti.field(real, shape=())
        self.dt_contact = ti.field(real, shape=())  # the contact's bound on the next step (timestep.py)
        self.contact_bound_steps = ti.field(ti.i32, shape=())  # steps the contact's bound set
        self.projectile_node_speed = ti.field(real, shape=())  # its fastest node's speed this step, m/s
        # contact.step_bound: pairs -- the pairs' bound on this step and the free step before (timestep.py)
        pairs = getattr(model, "step_growth_limit", 0.0) > 0.0
        self.dt_pairs = ti.field(real, shape=()) if pairs else None
        self.dt_free_prev = ti.field(real, shape=()) if pairs else None
        self._contact_step_length = float(getattr(model, "contact_step_length", 0.0))
        self.dt_ratio_max = ti.field(real, shape=())
        self.step = ti.field(ti.i32, shape=())
        self.part_kinetic = ti.field(ti.f64, shape=p)
        self.part_internal = ti.field(ti.f64, shape=p)
        self.part_hourglass = ti.field(ti.f64, shape=p)
        self.part_momentum = ti.Vector.field(3, ti.f64, shape=p)
        self.contact_work = ti.field(ti.f64, shape=())
        self.friction_work = ti.field(ti.f64, shape=())
        self.eroded_energy = ti.field(ti.f64, shape=())
        self.eroded_count = ti.field(ti.i32, shape=())
        self.external_work = ti.field(ti.f64, shape=())
        self.contact_nodes = ti.field(ti.i32, shape=())
        self.sample_overlap_ratio = ti.field(ti.f64, shape=())  # deepest contact pair since the last sample, -
        self.projectile_contacts = ti.field(ti.i32, shape=())
        # the deterministic mode's integer twins of the shared sums (fixed_point.py); kernels
        # branch on this flag with ti.static
        self.deterministic = bool(f.deterministic)
        self.fixed = FixedSums(n, p, self.surface_friction) if f.deterministic else None

        self.node_alive.fill(1)
        self.quad_alive.fill(1)
        if f.has_erosion:
            self.quad_fail_time.fill(-1.0)
            counts = np.bincount(model.mesh.quad_conn.ravel(), minlength=n).astype(np.int32)[:n]
            backend.load(self.node_live_elems, counts)
        self.dt_stable[None] = HUGE_TIME_STEP
        self.dt_contact[None] = HUGE_TIME_STEP
        if pairs:
            self.dt_pairs[None] = HUGE_TIME_STEP

    def set_projectile(self, position, velocity) -> None:
        """Initial projectile centre (m) and velocity (m/s)."""
        self.projectile_pos[None] = list(map(float, position))
        self.projectile_vel[None] = list(map(float, velocity))
        # the contact's bound on the first step, as timestep.set_contact_step sets it after each
        speed = float(np.linalg.norm(velocity))
        length = self._contact_step_length
        self.dt_contact[None] = min(length / speed, HUGE_TIME_STEP) if length > 0.0 and speed > 0.0 else HUGE_TIME_STEP

    def set_solid_velocity(self, model, velocity) -> None:
        """Give every node of a meshed projectile the velocity (3,) m/s (fabric at rest)."""
        v = np.zeros((model.node_count, 3))
        v[model.fabric_node_count:] = np.asarray(velocity, dtype=np.float64)
        backend.load(self.node_vel, v)

    def set_node_velocity(self, velocity: np.ndarray) -> None:
        backend.load(self.node_vel, np.asarray(velocity, dtype=np.float64))
