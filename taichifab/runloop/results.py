"""The result record of a run: :class:`RunResult` and its assembly, one function a block.

The blocks: :class:`Summary` (scalar outcome values, the root attributes of result.h5 and the
CLI's JSON), :func:`final_state` (the mesh at the end), :class:`Damage` (eroded elements,
broken yarns), :func:`run_notes` (warnings). io.write_result lays them out in result.h5.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .outcome import Outcome, OutcomeTracker, broken_yarns_per_ply, perforation_times
from .recorder import History


@dataclass
class RunResult:
    """What a run produced, in SI units, ready for io.write_result and render.

    loaded: the config.loader.LoadedScene run; setup: the build.BuiltScene it was built from;
    history: the typed recorder.History, also a mapping name -> array over output samples (the
    result.h5 /history names, see io.py); final: name -> array of the final state, plus damage,
    profiles and the peak deflection (see :func:`final_record`); summary: scalar outcome values
    (:class:`Summary` as a dict); notes: warnings; launch_counts: kernel launches by name.
    """

    loaded: object
    setup: object
    history: History
    final: dict
    summary: dict
    notes: list = field(default_factory=list)
    launch_counts: dict = field(default_factory=dict)


@dataclass
class Summary:
    """The scalar outcome of a run (result.h5 root attributes), in field order.

    impact_velocity_m_s m/s; projectile_mass_kg kg; residual_velocity_m_s m/s along the initial velocity direction at the
    decision (<= 0: stopped); perforated, outcome (outcome.Outcome value); decision_time_s s;
    wall_time_s s (the time loop); steps; arch, precision; energy_balance_error: largest
    |balance error| over the samples, fraction of the initial energy; eroded_per_ply element
    counts; broken_yarns_per_ply counts (None: no yarns); element_count (quads); projectile
    label, projectile_kind, projectile_elements (hexahedra); node_count; max_deflection_m m
    (:func:`peak_deflection`); perforation_time_per_ply_s s (NaN: not perforated);
    energy_per_ply_J the kinetic + internal + hourglass energy each ply holds at the last sample,
    J (impact side first); eroded_energy_J, friction_energy_J the whole model's eroded-element
    and frictional energy at the last sample, J (a study's report needs no result.h5 for them);
    contact_builds the single-surface contact's broad-phase builds, contact_lists_per_node the
    candidate lists it gathered over the run per node (0 and 0.0 without self-contact): what the
    contact's per-node rebuild rule saved, next to steps. max_overlap_ratio: the single-surface
    contact's largest penetration over the contact thickness, depth / (h_node + h_segment), over
    the run (0 without self-contact), max_overlap_ratio_projectile the same over the pairs with the
    projectile (a meshed one's; an analytic projectile's contact is not measured);
    contact_bound_steps: the steps whose length the contact's penetration bound set, below the
    element step (timestep.py; ``contact.penetration_limit``); hourglass_fraction: the hourglass
    energy over the internal
    energy (fabric and projectile) at the sample where the internal energy peaked, - (how much of
    the deformation the hourglass springs, not the elements, carried); projectile_hourglass_fraction
    the same for the projectile alone (its hexahedra; 0 for a rigid one); damage_per_ply: each
    ply's damage.PlyDamage.counts at the end (yarns per mechanism, broken primary / secondary,
    the largest slip and end draw-in, m; None for a ply without yarns; None: no yarns at all).
    free_debris_removed: the free pieces removed (solver.free_debris: remove; runloop/debris.py):
    pieces, elements, mass_g, kinetic_J at removal, first_time_us and last_time_us (None: none); None
    when the scene keeps its debris.
    """

    impact_velocity_m_s: float
    projectile_mass_kg: float
    residual_velocity_m_s: float
    perforated: bool
    outcome: str
    decision_time_s: float
    wall_time_s: float
    steps: int
    arch: str
    precision: str
    energy_balance_error: float
    eroded_per_ply: list
    broken_yarns_per_ply: list | None
    element_count: int
    projectile: str
    projectile_kind: str
    projectile_elements: int
    node_count: int
    max_deflection_m: float
    perforation_time_per_ply_s: list
    energy_per_ply_J: list
    eroded_energy_J: float
    friction_energy_J: float
    contact_builds: int = 0
    contact_lists_per_node: float = 0.0
    max_overlap_ratio: float = 0.0
    max_overlap_ratio_projectile: float = 0.0
    contact_bound_steps: int = 0
    hourglass_fraction: float = 0.0
    projectile_hourglass_fraction: float = 0.0
    damage_per_ply: list | None = None
    free_debris_removed: dict | None = None


@dataclass
class Damage:
    """Erosion at the end: quad_alive (E,) bool; eroded_elements (m,) int64 element ids;
    failure_time_s (m,) s (empty without erosion); broken_yarns: yarn ids of each ply ([]: no yarns);
    eroded_per_ply: eroded element count of each ply; mechanisms: {ply: damage.PlyDamage} at the
    end, and mechanisms_at_perforation {ply: (time s, damage.PlyDamage)} of each perforated ply at
    its perforation (both empty without yarns)."""

    quad_alive: np.ndarray
    eroded_elements: np.ndarray
    failure_time_s: np.ndarray
    broken_yarns: list
    eroded_per_ply: list
    mechanisms: dict = field(default_factory=dict)
    mechanisms_at_perforation: dict = field(default_factory=dict)


def damage(model, state, watch=None) -> Damage:
    """The :class:`Damage` of the final state; watch: the run's recorder.DamageWatch (None: no
    mechanisms)."""
    m, s = model, state
    alive = s.quad_alive.to_numpy().astype(bool)[:m.quad_count]
    eroded = np.flatnonzero(~alive)
    fail_time = s.quad_fail_time.to_numpy()[eroded].astype(np.float64) if m.features.has_erosion else np.zeros(0)
    broken = [ids.tolist() for ids in broken_yarns_per_ply(m.mesh, alive, m.ply_count)]
    mechanisms = watch.classify() if watch is not None and watch.topology.plies else {}
    return Damage(alive, eroded.astype(np.int64), fail_time, broken,
                  [int(np.sum(m.mesh.quad_ply[eroded] == k)) for k in range(m.ply_count)],
                  mechanisms, dict(watch.at_perforation) if watch is not None else {})


def final_state(model, state, quad_alive: np.ndarray) -> dict:
    """The mesh at the end: reference positions and displacements m, node flags, connectivity,
    quad_alive; a meshed projectile's mesh and displacement (m) too."""
    m, s = model, state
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
        "quad_alive": quad_alive.astype(np.int8),
    }
    if m.solid is not None:  # the projectile's mesh, deformed (or moved, if rigid) at the end
        final["projectile/node_reference_m"] = m.solid.mesh.nodes
        final["projectile/node_displacement_m"] = disp[nf:]
        final["projectile/hexahedra"] = m.solid.mesh.hexes
    return final


def final_record(model, state, dmg: Damage, profiles: list, peak: dict | None) -> dict:
    """RunResult.final: :func:`final_state`, the damage arrays, profiles (list of (time s,
    {warp, weft: (n, 2)})) and, when there was one, peak_deflection {time_s, node_displacement_m}."""
    final = final_state(model, state, dmg.quad_alive)
    final["eroded_elements"] = dmg.eroded_elements
    final["failure_time_s"] = dmg.failure_time_s
    final["broken_yarns"] = dmg.broken_yarns
    final["mechanisms"] = dmg.mechanisms
    final["mechanisms_at_perforation"] = dmg.mechanisms_at_perforation
    final["profiles"] = profiles
    if peak is not None:
        final["peak_deflection"] = peak
    return final


def run_notes(tracker: OutcomeTracker, scene, model, state) -> list[str]:
    """Warnings: the outcome's, a projectile diameter's, the keys the scene sets that its model does
    not read (config.usage)."""
    from ..config.usage import unread_notes
    from ..geometry.projectile import diameter_note

    notes = list(tracker.notes) + unread_notes(scene)
    if diameter_note(scene.projectile):
        notes.append(diameter_note(scene.projectile))
    return notes


def peak_deflection(history: History) -> float:
    """Largest deflection of the last ply on the shot line, m, up to its first erosion.

    After the first element erodes the shot-line node may be debris, whose motion is not a
    deflection of the fabric.
    """
    w = history[f"impact_point/ply_{history.ply_count}/displacement_m"]
    eroding = np.flatnonzero(history["energy/eroded_J"] > 0.0)
    end = eroding[0] + 1 if eroding.size else len(w)
    return float(np.max(w[:end]))


def _velocity_along(history: History, initial_velocity) -> np.ndarray:
    """The projectile's velocity along its initial direction at each sample, m/s."""
    v0 = np.asarray(initial_velocity, dtype=float)
    return np.asarray(history.array("velocity_m_s"), dtype=float) @ (v0 / max(float(np.linalg.norm(v0)), 1e-300))


def summarise(setup, scene, model, state, arch: str, history: History, tracker: OutcomeTracker,
              dmg: Damage, wall_time_s: float, surface=None, debris=None) -> Summary:
    """The :class:`Summary` of a finished run (tracker decided); surface: the
    contact.surface.SurfaceContact, if any; debris: the run's debris.FreeDebris, if it removes any."""
    m = model
    return Summary(
        impact_velocity_m_s=float(np.linalg.norm(setup.projectile_velocity)),
        projectile_mass_kg=float(setup.projectile.mass),
        residual_velocity_m_s=float(tracker.residual_velocity),
        perforated=tracker.decided == Outcome.PERFORATED,
        outcome=tracker.decided.value,
        decision_time_s=float(tracker.decision_time),
        wall_time_s=float(wall_time_s),
        steps=int(state.step[None]),
        contact_bound_steps=int(state.contact_bound_steps[None]),
        arch=arch,
        precision=setup.solver.precision,
        energy_balance_error=float(np.max(np.abs(history["energy/balance_error"]))),
        eroded_per_ply=dmg.eroded_per_ply,
        broken_yarns_per_ply=[len(b) for b in dmg.broken_yarns] if dmg.broken_yarns else None,
        element_count=int(m.quad_count),
        projectile=getattr(setup.projectile, "label", "") or scene.projectile.shape,
        projectile_kind=m.features.projectile_kind,
        projectile_elements=int(len(m.solid.mesh.hexes)) if m.solid is not None else 0,
        node_count=int(m.node_count),
        max_deflection_m=peak_deflection(history),
        perforation_time_per_ply_s=perforation_times(history.array("time_s"), history.array("projectile_contacts"),
                                                     history.array("ahead_per_ply"),
                                                     _velocity_along(history, setup.projectile_velocity)),
        energy_per_ply_J=[float(sum(history[f"energy/ply_{k + 1}/{part}"][-1]
                                    for part in ("kinetic_J", "internal_J", "hourglass_J")))
                          for k in range(history.ply_count)],
        eroded_energy_J=float(history["energy/eroded_J"][-1]),
        friction_energy_J=float(history["energy/friction_J"][-1]),
        contact_builds=surface.builds if surface is not None else 0,
        contact_lists_per_node=surface.lists_built / max(m.node_count, 1) if surface is not None else 0.0,
        max_overlap_ratio=float(surface.max_overlap_ratio[None]) if surface is not None else 0.0,
        max_overlap_ratio_projectile=(float(surface.max_overlap_ratio_projectile[None])
                                      if surface is not None else 0.0),
        free_debris_removed=debris.removed.summary() if debris is not None else None,
        hourglass_fraction=hourglass_fraction(history),
        projectile_hourglass_fraction=_peak_ratio(history["energy/projectile/hourglass_J"],
                                                  history["energy/projectile/internal_J"]),
        damage_per_ply=([dmg.mechanisms[k].counts() if k in dmg.mechanisms else None for k in range(m.ply_count)]
                        if dmg.mechanisms else None),
    )


def hourglass_fraction(history: History) -> float:
    """Hourglass over internal energy (plies and projectile) at the sample of the largest internal
    energy, - (0 when the model never held internal energy)."""
    internal = np.asarray(history["energy/projectile/internal_J"], dtype=float).copy()
    for k in range(history.ply_count):
        internal += history[f"energy/ply_{k + 1}/internal_J"]
    return _peak_ratio(history["energy/hourglass_J"], internal)


def _peak_ratio(hourglass, internal) -> float:
    """hourglass / internal at the sample of the largest internal energy (0 if it never rose)."""
    internal = np.asarray(internal, dtype=float)
    if internal.size == 0 or not np.max(internal) > 0.0:
        return 0.0
    peak = int(np.argmax(internal))
    return float(np.asarray(hourglass, dtype=float)[peak] / internal[peak])


def summary_dict(summary: Summary) -> dict:
    """RunResult.summary: the :class:`Summary` fields by name, in order."""
    return {f.name: getattr(summary, f.name) for f in dataclasses.fields(summary)}


def summary_line(result: RunResult) -> str:
    """The one-line summary the CLI prints."""
    s = result.summary
    kind = {"analytic_rigid": "rigid", "mesh_rigid": "rigid mesh", "mesh_elastic": "elastic"}.get(
        s.get("projectile_kind"), "")
    tgt = result.loaded.scene.target
    plies = f"{tgt.plies} {'ply' if tgt.plies == 1 else 'plies'} of {tgt.fabric.name}"
    return (f"{result.loaded.scene.name}: {plies}, {s.get('projectile', '')} ({kind}): impact "
            f"{s['impact_velocity_m_s']:.1f} m/s -> residual "
            f"{s['residual_velocity_m_s']:.1f} m/s, {s['outcome']}, "
            f"{sum(s['eroded_per_ply'])} eroded elements, "
            + (f"{sum(s['broken_yarns_per_ply'])} broken yarns, " if s.get("broken_yarns_per_ply") else "")
            + f"max deflection {s['max_deflection_m'] * 1e3:.2f} mm, "
            f"energy error {s['energy_balance_error'] * 100:.2f}%, {s['steps']} steps in "
            f"{s['wall_time_s']:.1f} s ({s['arch']}, {s['precision']})")
