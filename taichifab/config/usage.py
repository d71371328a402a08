"""Keys a scene sets that the model it asks for never reads.

A valid scene may still hold a key its model ignores: ``target.meso`` on a macro ply,
``projectile.material`` on an analytic rigid projectile. Refusing those would refuse the shipped
fragments (a projectile fragment carries its steel for the meshed cases), so they are reported
instead: in every run's notes and by ``taichifab validate``. Only keys the scene (or a fragment it
uses) sets are reported, never a default. ``--set target.clamp.kind=four_edges`` on a scene with a
circular clamp is a common switch, so its now unread ``diameter_mm`` is reported, not refused.

Importing this module never imports Taichi.
"""

from __future__ import annotations

from pydantic import BaseModel

from .schema import Scene


def _set(model: BaseModel, prefix: str, names=None) -> list[str]:
    """The dotted keys of ``model`` that the scene set (optionally only those in ``names``)."""
    return [f"{prefix}.{k}" for k in sorted(model.model_fields_set) if names is None or k in names]


def unread_keys(scene: Scene) -> list[tuple[str, str]]:
    """(dotted key, why it is not read) for every key ``scene`` sets that its model ignores."""
    from ..geometry.projectile import uses_mesh

    tgt, p, out = scene.target, scene.projectile, []

    def add(keys, why):
        out.extend((k, why) for k in keys)

    if tgt.model == "macro":
        add(_set(tgt.meso, "target.meso"), "a macro ply has no yarn-level mesh")
        add(_set(tgt.multiscale, "target.multiscale"), "a macro ply has no centre-cross")
    elif tgt.model == "mesh":
        add(_set(tgt, "target", {"size_mm", "element_size_mm", "ply_gap_mm", "clamp"}),
            "a mesh target's geometry and clamp are its deck's (target.mesh_file)")
        add(_set(tgt.meso, "target.meso", {"elements_across", "elements_per_span", "section"}),
            "a mesh target's yarn mesh is its deck's")
        add(_set(tgt.multiscale, "target.multiscale"), "a mesh target's layout is its deck's")
    elif tgt.model == "meso":
        add(_set(tgt, "target", {"element_size_mm", "membrane_material", "membrane_strength_scale"}),
            "a meso ply has no membrane elements")
        add(_set(tgt.multiscale, "target.multiscale"), "a meso ply has no centre-cross")
    else:
        add(_set(tgt, "target", {"membrane_strength_scale"}),
            "the multi-scale ply's membrane corners do not fail (the yarns of the cross do)")
    if tgt.plies == 1 and tgt.model != "mesh":
        add(_set(tgt, "target", {"ply_gap_mm"}), "a single ply has no gap to another")
    if tgt.clamp is not None and tgt.clamp.kind != "circular":
        add(_set(tgt.clamp, "target.clamp", {"diameter_mm"}), f"a '{tgt.clamp.kind}' clamp has no diameter")
    meshed = uses_mesh(p)
    if tgt.model == "macro" and tgt.plies == 1 and not meshed:
        add(_set(scene.contact, "contact", {"damping"}),
            "one macro ply struck by an analytic projectile has no single-surface contact to damp")
    if not meshed:
        add(_set(p, "projectile", {"material", "mesh_refinement", "formulation"}),
            "an analytic rigid projectile has no mesh and no material")
        add(_set(scene.contact, "contact", {"edge_contact"}), "an analytic projectile has no edges")
        if p.shape == "sphere":
            add(_set(p, "projectile", {"roll_deg"}), "a sphere has no roll")
    elif p.rigid:
        add(_set(p.material, "projectile.material", {"E_GPa", "nu"}),
            "a rigid projectile does not deform (only its density is read)")
        add(_set(p, "projectile", {"formulation"}), "a rigid projectile has no elements to integrate")
    if p.shape == "sphere":
        add(_set(p, "projectile", {"length_mm", "edge_fillet_mm"}), "a sphere has no length and no edge")
    elif p.shape != "rcc":
        add(_set(p, "projectile", {"edge_fillet_mm"}), "only the rcc's flat nose has an edge fillet")
    if tgt.clamp is None or tgt.clamp.kind == "free":
        add(_set(scene.solver, "solver", {"free_debris"}), "nothing is clamped, so nothing is cut free of the clamp")
    if tgt.model != "mesh" and tgt.fabric.yarn_material.strength_GPa is None:
        add(_set(scene.solver, "solver", {"free_debris"}), "the yarns have no strength: nothing erodes, nothing is cut free")
    if scene.solver.time_step_us is not None:
        add(_set(scene.solver, "solver", {"time_step_safety"}), "solver.time_step_us fixes the step")
        add(_set(scene.contact, "contact", {"penetration_limit", "step_bound"}), "solver.time_step_us fixes the step")
    return out


def unread_notes(scene: Scene) -> list[str]:
    """One line for each reason some keys are not read, for a run's notes."""
    grouped: dict[str, list[str]] = {}
    for key, why in unread_keys(scene):
        grouped.setdefault(why, []).append(key)
    return [f"{', '.join(keys)} {'is' if len(keys) == 1 else 'are'} set but not read: {why}"
            for why, keys in grouped.items()]
