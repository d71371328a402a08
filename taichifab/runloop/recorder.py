"""What a run keeps at each output sample: the typed :class:`History`, and the outputs hooked to
the samples (:class:`PeakDeflection`, :class:`Profiles`, :class:`Frames`).

:class:`Recorder` reads the state once per output sample (after an energy step) into the
history; the footprint measures it records come from :class:`.outcome.Clearance`, whose rules
it does not know.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np

from .outcome import Clearance


@dataclass(eq=False)
class History(Mapping):
    """The output samples of one run, SI units; every series field is a list with one entry a sample.

    Read it typed (``history.time_s``, ``history.array("kinetic_J")``) or, as before, as a
    mapping from the result.h5 /history dataset names (``history["energy/ply_1/kinetic_J"]``; the
    names and dtypes of :meth:`datasets`, which io.write_result writes unchanged).

    Parts are the plies (0 .. plies-1) then the projectile (``projectile_part``).

    time_s: sample time, s
    position_m, velocity_m_s, contact_force_N: the projectile's centre, velocity and the contact
        force on it in the last completed step, (3,) each, m, m/s, N
    contact_nodes: node-segment contacts summed over the steps since the previous sample
        (fabric self-contact included)
    projectile_contacts: those of them that involve the projectile (the outcome reads these)
    max_overlap_ratio: the deepest single-surface contact pair over the steps since the previous
        sample, depth over the pair's contact thickness, - (the summary's max_overlap_ratio is the
        run's; this says when: a steady squeeze or one step's spike)
    time_step_s: the time step, s
    kinetic_J, internal_J, hourglass_J: energy of each part, (parts,), J
    momentum_kg_m_s: momentum of each part, (parts, 3), kg m/s
    contact_J: energy held by the contact (minus the work of the contact forces), J
    friction_J, eroded_J, external_work_J: frictional dissipation, energy of eroded elements,
        work of prescribed nodes, cumulative, J
    total_J: kinetic + internal + hourglass + contact + eroded, J
    balance_error: (total - initial - external work) / initial energy, fraction
    max_node_deflection_m: largest |u_z| of a live free fabric node, m
    impact_displacement_m: out-of-plane displacement of the shot-line node of each ply, (plies,), m
    blocking_nodes: live fabric nodes in the projectile's way (attached ones once erosion began)
    ahead_per_ply: load-path nodes of each ply ahead of the nose, (plies,) (outcome.Clearance)
    wave_front_m: the transverse wave front of each ply, its distance from the shot line, (plies,),
        m (probes.wave_front_probe; 0 before the ply deflects)
    """

    ply_count: int
    projectile_part: int
    initial_energy_J: float  # the projectile's kinetic energy at the start, J
    time_s: list = field(default_factory=list)
    position_m: list = field(default_factory=list)
    velocity_m_s: list = field(default_factory=list)
    contact_force_N: list = field(default_factory=list)
    contact_nodes: list = field(default_factory=list)
    projectile_contacts: list = field(default_factory=list)
    max_overlap_ratio: list = field(default_factory=list)
    time_step_s: list = field(default_factory=list)
    kinetic_J: list = field(default_factory=list)
    internal_J: list = field(default_factory=list)
    hourglass_J: list = field(default_factory=list)
    momentum_kg_m_s: list = field(default_factory=list)
    contact_J: list = field(default_factory=list)
    friction_J: list = field(default_factory=list)
    eroded_J: list = field(default_factory=list)
    external_work_J: list = field(default_factory=list)
    total_J: list = field(default_factory=list)
    balance_error: list = field(default_factory=list)
    max_node_deflection_m: list = field(default_factory=list)
    impact_displacement_m: list = field(default_factory=list)
    blocking_nodes: list = field(default_factory=list)
    ahead_per_ply: list = field(default_factory=list)
    wave_front_m: list = field(default_factory=list)
    _cache: tuple = field(default=(-1, None), init=False, repr=False, compare=False)  # (samples, datasets)

    @classmethod
    def series_names(cls) -> tuple[str, ...]:
        """The per-sample fields, in order."""
        return tuple(f.name for f in fields(cls) if f.type in ("list", list))

    def append(self, **values) -> None:
        """Add one sample: a value for every series field, by name."""
        names = self.series_names()
        if set(values) != set(names):
            raise ValueError(f"a sample needs exactly the fields {names}, got {sorted(values)}")
        for name in names:
            getattr(self, name).append(values[name])

    @property
    def sample_count(self) -> int:
        return len(self.time_s)

    def array(self, name: str) -> np.ndarray:
        """One series field as an array over the samples (first axis)."""
        return np.array(getattr(self, name))

    def datasets(self) -> dict[str, np.ndarray]:
        """The result.h5 /history datasets (see io.py): name -> array over the samples."""
        if self._cache[0] == self.sample_count:
            return self._cache[1]
        out = {
            "time_s": self.array("time_s"),
            "projectile/position_m": self.array("position_m"),
            "projectile/velocity_m_s": self.array("velocity_m_s"),
            "projectile/contact_force_N": self.array("contact_force_N"),
            "contact_nodes": np.array(self.contact_nodes, dtype=np.int32),
            "projectile_contacts": np.array(self.projectile_contacts, dtype=np.int32),
            "contact/max_overlap_ratio": self.array("max_overlap_ratio"),
            "time_step_s": self.array("time_step_s"),
            "energy/total_J": self.array("total_J"),
            "energy/initial_J": np.full(self.sample_count, self.initial_energy_J),
            "energy/hourglass_J": np.array([hg.sum() for hg in self.hourglass_J]),
            "energy/contact_J": self.array("contact_J"),
            "energy/friction_J": self.array("friction_J"),
            "energy/eroded_J": self.array("eroded_J"),
            "energy/external_work_J": self.array("external_work_J"),
            "energy/balance_error": self.array("balance_error"),
            "back_face/max_node_deflection_m": self.array("max_node_deflection_m"),
        }
        ke, ie, hg = self.array("kinetic_J"), self.array("internal_J"), self.array("hourglass_J")
        momentum, disp = self.array("momentum_kg_m_s"), self.array("impact_displacement_m")
        front = self.array("wave_front_m").reshape(self.sample_count, -1)
        for k in range(self.ply_count):
            out[f"energy/ply_{k + 1}/kinetic_J"] = ke[:, k]
            out[f"energy/ply_{k + 1}/internal_J"] = ie[:, k]
            out[f"energy/ply_{k + 1}/hourglass_J"] = hg[:, k]
            out[f"impact_point/ply_{k + 1}/displacement_m"] = disp[:, k]
            out[f"wave_front/ply_{k + 1}/radius_m"] = front[:, k]
            out[f"momentum/ply_{k + 1}_kg_m_s"] = momentum[:, k]
        p = self.projectile_part
        out["energy/projectile/kinetic_J"] = ke[:, p]
        out["energy/projectile/internal_J"] = ie[:, p]  # rigid: zero
        out["energy/projectile/hourglass_J"] = hg[:, p]
        out["momentum/projectile_kg_m_s"] = momentum[:, p]
        self._cache = (self.sample_count, out)
        return out

    def __getitem__(self, name: str) -> np.ndarray:
        return self.datasets()[name]

    def __iter__(self):
        return iter(self.datasets())

    def __len__(self) -> int:
        return len(self.datasets())


class SampleLayout:
    """Where each scalar of an output sample sits in the array probes.sample_scalars fills
    (plies: the ply count; parts: plies and projectile). Index or slice attributes, by name."""

    def __init__(self, plies: int, parts: int):
        self.plies, self.parts = plies, parts
        self.eroded_count, self.overlap = 0, 1
        self.contact_work, self.friction, self.eroded, self.external = 2, 3, 4, 5
        self.contact_nodes, self.projectile_contacts, self.time_step = 6, 7, 8
        self.position, self.velocity, self.force = slice(9, 12), slice(12, 15), slice(15, 18)
        self.impact = slice(18, 18 + plies)
        base = 18 + plies
        self.kinetic = slice(base, base + parts)
        self.internal = slice(base + parts, base + 2 * parts)
        self.hourglass = slice(base + 2 * parts, base + 3 * parts)
        self.momentum = slice(base + 3 * parts, base + 6 * parts)
        self.size = base + 6 * parts


class Recorder:
    """Reads the state at an output sample into a :class:`History` (call right after an energy step).

    shape: the projectile's radius, front_extent and rear_extent, m (the footprint of the probe).
    """

    def __init__(self, model, state, shape, initial_energy: float):
        from .. import backend
        from ..backend import ti

        self.model, self.state, self.shape = model, state, shape
        self.history = History(model.ply_count, model.projectile_part, initial_energy)
        self.clearance = Clearance(model.mesh, model.fabric_node_count, model.ply_count)
        self.layout = SampleLayout(model.ply_count, max(1, model.part_count))  # State's part fields: >= 1
        self._scalars = ti.field(ti.f64, shape=self.layout.size)
        self._probe = ti.field(ti.f64, shape=2 + 2 * model.ply_count)
        self._front = ti.field(ti.f64, shape=max(2, 2 * model.ply_count))
        self._shot_xy = ti.Vector.field(2, ti.f64, shape=max(1, model.ply_count))
        if model.ply_count:
            backend.load(self._shot_xy, model.mesh.node_position[np.asarray(model.impact_node), :2])
        self._impact_node = ti.field(ti.i32, shape=max(1, model.ply_count))
        if model.ply_count:
            backend.load(self._impact_node, np.asarray(model.impact_node, dtype=np.int32))
        nf = max(1, model.fabric_node_count)
        self._attached = ti.field(ti.i8, shape=nf)  # the clamp connectivity, on the device
        self._load_path = ti.field(ti.i8, shape=nf)
        self._attached.fill(1)
        self._load_path.fill(1)
        self._eroded_seen = -1  # elements eroded when the connectivity was last taken (-1: not yet)
        self.debris = None  # debris.FreeDebris: the scene removes its free pieces once clear
        if model.features.removes_free_debris:
            from .debris import FreeDebris

            self.debris = FreeDebris(model, state, self.clearance, shape)

    def sample(self, t: float) -> None:
        """Append the sample at time t, s; resets the contact counters the sample consumed. The
        scalars and the footprint counts are gathered on the device and copied once each
        (probes.sample_scalars, probes.fabric_probe); the node arrays are read only after an
        erosion, to refresh the clamp connectivity."""
        from ..probes import sample_scalars

        s, lay = self.state, self.layout
        sample_scalars(self.model, s, self._impact_node, lay.plies, lay.parts, self._scalars)
        v = self._scalars.to_numpy()
        position, velocity = v[lay.position].copy(), v[lay.velocity].copy()
        eroded_j, external_j = float(v[lay.eroded]), float(v[lay.external])
        deflection, blocking, ahead = self._footprint(int(v[lay.eroded_count]), eroded_j)
        if self.debris is not None:
            self.debris.observe(t, int(v[lay.eroded_count]))
        ke, ie, hg = v[lay.kinetic].copy(), v[lay.internal].copy(), v[lay.hourglass].copy()
        contact_j = -float(v[lay.contact_work])
        total = float(ke.sum() + ie.sum() + hg.sum()) + contact_j + eroded_j
        e0 = self.history.initial_energy_J
        self.history.append(
            time_s=t, kinetic_J=ke, internal_J=ie, hourglass_J=hg,
            momentum_kg_m_s=v[lay.momentum].reshape(-1, 3).copy(),
            position_m=position, velocity_m_s=velocity, contact_force_N=v[lay.force].copy(),
            contact_J=contact_j, friction_J=float(v[lay.friction]), eroded_J=eroded_j,
            external_work_J=external_j, contact_nodes=int(v[lay.contact_nodes]),
            projectile_contacts=int(v[lay.projectile_contacts]), max_overlap_ratio=float(v[lay.overlap]),
            blocking_nodes=blocking,
            ahead_per_ply=ahead, max_node_deflection_m=deflection, wave_front_m=self._wave_front(),
            impact_displacement_m=v[lay.impact].copy(), time_step_s=float(v[lay.time_step]), total_J=total,
            balance_error=(total - e0 - external_j) / e0 if e0 > 0 else 0.0)

    def _footprint(self, eroded_count: int, eroded_j: float) -> tuple[float, int, np.ndarray]:
        """(largest deflection m, blocking nodes, ahead per ply) from the device footprint test
        (probes.fabric_probe, outcome's rules). Blocking: the nodes in the way, attached ones only
        once erosion began (only erosion can detach fabric from the clamp); ahead is 0 for every
        ply while nothing at all is in the way."""
        from ..probes import fabric_probe

        m, s, plies = self.model, self.state, self.model.ply_count
        if eroded_count != self._eroded_seen:
            self._refresh_connectivity()
            self._eroded_seen = eroded_count
        fabric_probe(m, s, m.features.has_erosion, self._attached, self._load_path, plies, self.shape.radius,
                     self.shape.front_extent, self.shape.rear_extent, self._probe)
        p = self._probe.to_numpy()
        candidates = int(p[0])
        if not candidates:
            return float(p[1]), 0, np.zeros(plies, dtype=np.int64)
        in_way = p[2:2 + plies].astype(np.int64)
        ahead = p[2 + plies:2 + 2 * plies].astype(np.int64)
        return float(p[1]), (int(in_way.sum()) if eroded_j > 0.0 else candidates), ahead

    def _wave_front(self) -> np.ndarray:
        """(plies,) the transverse wave front of each ply, m (probes.wave_front_probe)."""
        from ..probes import wave_front_probe

        plies = self.model.ply_count
        if not plies:
            return np.zeros(0)
        wave_front_probe(self.model, self.state, self.model.features.has_erosion, self._attached, plies, self._shot_xy,
                         self._front)
        return self._front.to_numpy()[plies:2 * plies].copy()

    def _refresh_connectivity(self) -> None:
        """The clamp connectivity of the live elements (outcome.Clearance, host), to the device."""
        from .. import backend

        nf = self.model.fabric_node_count
        alive = self.state.quad_alive.to_numpy().astype(bool)[:self.model.quad_count]
        attached, load_path = self.clearance.connectivity(alive)
        if nf:
            backend.load(self._attached, attached.astype(np.int8))
            backend.load(self._load_path, load_path.astype(np.int8))


class PeakDeflection:
    """The fabric's displacement when the last ply's shot-line deflection peaks, up to the first
    output with erosion (the samples summary max_deflection_m looks at; what the back-face image
    shows: the pyramid at its largest)."""

    def __init__(self, model, state):
        self.model, self.state = model, state
        self.deflection_m = 0.0  # the last ply's shot-line deflection at the peak, m
        self.time_s = 0.0
        self.node_displacement_m: np.ndarray | None = None  # (N_fabric, 3) f64, m
        self._eroded_seen = False

    def observe(self, history: History) -> None:
        """Look at the latest sample."""
        w = float(history.impact_displacement_m[-1][-1])
        if not self._eroded_seen and w > self.deflection_m:
            nf = self.model.fabric_node_count
            self.deflection_m, self.time_s = w, history.time_s[-1]
            self.node_displacement_m = self.state.node_disp.to_numpy()[:nf].astype(np.float64)
        self._eroded_seen = self._eroded_seen or history.eroded_J[-1] > 0.0

    def record(self) -> dict | None:
        """{time_s, node_displacement_m} for result.final["peak_deflection"]; None before any deflection."""
        if self.node_displacement_m is None:
            return None
        return dict(time_s=self.time_s, node_displacement_m=self.node_displacement_m)


class DamageWatch:
    """The damage mechanisms of each yarn (damage.py): of each ply at the output sample where it
    was perforated (the rule of outcome.perforation_times: from the projectile's first contact on,
    nothing of the ply ahead of the nose while it still moves into the target), and of the whole
    stack at the end. Nothing for a model without yarns.

    footprint: damage.footprints of the shot line; thresholds: damage.Thresholds; shot_direction
    (3,) the unit initial velocity.
    """

    def __init__(self, model, state, footprint: dict, thresholds, shot_direction: np.ndarray):
        from .. import damage

        self.model, self.state, self.footprint, self.thresholds = model, state, footprint, thresholds
        self.shot_direction = shot_direction
        self.topology = damage.topology(model.mesh, model.ply_count)
        self.at_perforation: dict = {}  # ply -> (time s, damage.PlyDamage)
        self._touched = False

    def observe(self, history: History) -> None:
        """Look at the latest sample: classify each ply with yarns in the sample it is perforated."""
        if not self.topology.plies:
            return
        self._touched = self._touched or history.projectile_contacts[-1] > 0
        moving_in = float(np.dot(history.velocity_m_s[-1], self.shot_direction)) > 0.0
        if not (self._touched and moving_in):
            return
        ahead = history.ahead_per_ply[-1]
        new = [k for k in self.topology.plies if k not in self.at_perforation and ahead[k] == 0]
        if new:
            from .. import damage

            topo = damage.DamageTopology({k: self.topology.plies[k] for k in new})
            for k, ply in self.classify(topo).items():
                self.at_perforation[k] = (float(history.time_s[-1]), ply)

    def classify(self, topo=None) -> dict:
        """damage.classify of the present state ({ply: PlyDamage}); topo: some plies (None: all)."""
        from .. import damage

        m, s = self.model, self.state
        nf = m.fabric_node_count
        disp = s.node_disp.to_numpy()[:nf].astype(np.float64)
        alive = s.quad_alive.to_numpy().astype(bool)[:m.quad_count]
        peak = s.quad_peak_ratio.to_numpy()[:m.quad_count] if s.quad_peak_ratio is not None else None
        return damage.classify(topo or self.topology, m.mesh, disp, alive, peak, self.footprint, self.thresholds)


class Profiles:
    """The last ply's warp (along x, nodes near y = 0) and weft (along y, near x = 0)
    cross-sections through the impact point at the given times (s): a list of
    (time s, {direction: (N, 2) in-plane position m, u_z m})."""

    def __init__(self, model, state, times_s):
        self.model, self.state = model, state
        self.pending = sorted(times_s)
        self.taken: list[tuple[float, dict]] = []

    def observe(self, t: float) -> None:
        """Take every profile due by time t, s (at the sample's t)."""
        while self.pending and t >= self.pending[0]:
            self.pending.pop(0)
            self.taken.append((t, self._profile()))

    def _profile(self) -> dict:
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


@dataclass
class Frame:
    """One mesh frame of a run, SI units: time_s; displacement (N, 3) m of the fabric's nodes;
    quad_alive (E,) int8; solid_displacement (M, 3) m of a meshed projectile's nodes (None for an
    analytic one); projectile_centre (3,) m; failure_measure (E,) f32 of each quad this step
    (failure.py: Pa, or - for a strain criterion; None without erosion)."""

    time_s: float
    displacement: np.ndarray
    quad_alive: np.ndarray
    solid_displacement: np.ndarray | None
    projectile_centre: np.ndarray
    failure_measure: np.ndarray | None


class Frames:
    """Mesh frames for ``on_frame(frame: Frame)``: ``count`` frames evenly over [0, end_time_s)
    at most one a sample, and one at the end."""

    def __init__(self, model, state, on_frame, count: int, end_time_s: float, always: bool = False):
        self.model, self.state, self.on_frame = model, state, on_frame
        count = count if on_frame is not None or always else 0
        self.pending = [end_time_s * k / count for k in range(count)] if count else []

    def observe(self, t: float) -> bool:
        """Send the next frame if it is due by time t, s; True when one was."""
        if self.pending and t >= self.pending[0]:
            self.pending.pop(0)
            self._send(t)
            return True
        return False

    def finish(self, t: float) -> None:
        """The frame at the end time t, s (whenever there is an on_frame)."""
        if self.on_frame is not None:
            self._send(t)

    def _send(self, t: float) -> None:
        if self.on_frame is None:  # frames kept for the 3-D view only (Runner)
            return
        n = self.model.fabric_node_count
        disp = self.state.node_disp.to_numpy().astype(np.float64)
        measure = self.state.quad_measure.to_numpy() if self.state.quad_measure is not None else None
        self.on_frame(Frame(t, disp[:n], self.state.quad_alive.to_numpy().astype(np.int8),
                            disp[n:] if len(disp) > n else None, self.state.projectile_pos.to_numpy(), measure))
