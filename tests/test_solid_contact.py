"""Fabric nodes against the faces of a solid projectile: inside or outside (contact/surface.py)."""

import numpy as np
import pytest


def _box_and_one_quad(margin: float):
    """A 1 mm steel cube (2 x 2 x 2 hexahedra) and one fabric quad (0.2 mm thick, so h_n = 0.1 mm)
    whose node 0 is moved about; every face within ``margin`` (m) is a candidate of every node."""
    from taichifab.contact.identity import contact_identity
    from taichifab.contact.surface import SurfaceContact
    from taichifab.geometry.mesh import FabricMesh
    from taichifab.integrator import Integrator
    from taichifab.verification.harness import solid_model
    from taichifab.verification.projectile import STEEL_RHO, box_mesh, solid_projectile

    ref = np.array([1.2e-3, 0.5e-3, 0.05e-3])
    nodes = np.array([ref, ref + [3e-3, 0, 0], ref + [3e-3, 0.2e-3, 0], ref + [0, 0.2e-3, 0]])
    wall = FabricMesh(node_position=nodes, node_ply=np.zeros(4, np.int32), node_boundary=np.zeros(4, np.int8),
                      quad_conn=np.array([[0, 1, 2, 3]], np.int32), quad_ply=np.zeros(1, np.int32),
                      quad_axis=np.array([[1.0, 0.0]]))
    model, state, _ = solid_model(solid_projectile(box_mesh((1e-3, 1e-3, 1e-3), (2, 2, 2)), STEEL_RHO, rigid=False),
                                  wall=wall)
    surface = SurfaceContact(model, contact_identity(wall, model.solid_faces, model.node_count), None, 0.5, 0.0,
                             margin=margin)
    return model, state, Integrator(model, state, surface), ref


def _place(model, state, node: int, where) -> None:
    """Move one node to ``where`` (m), in the displacement and the contact's position field."""
    from taichifab import backend

    ref = model.node_ref_np
    disp = np.zeros((model.node_count, 3))
    disp[node] = np.asarray(where) - ref[node]
    backend.load(state.node_disp, disp)
    backend.load(state.node_pos, ref + disp)


def test_a_node_outside_beyond_its_thickness_feels_nothing_and_one_inside_is_pushed_out():
    """400 places beside the cube's x = 1 mm face near its rear edge (z = 0): outside by more than
    h_n, no force; then a node pressed into the rear face is pushed out, along -z. (The inside test
    before the squarely-behind rule passes this too: on this flat-faced cube its culls kept the
    misjudging face away. The slow test below is the case that failed.)"""
    model, state, integ, ref = _box_and_one_quad(margin=2e-3)
    h = 0.1e-3
    rng = np.random.default_rng(1)
    touched = 0
    for _ in range(400):
        p = np.array([1e-3 + rng.uniform(1.05 * h, 0.3e-3), rng.uniform(0.1e-3, 0.9e-3), rng.uniform(-0.05e-3, 0.25e-3)])
        if np.linalg.norm(p - np.clip(p, 0.0, 1e-3)) <= 1.02 * h:
            continue
        _place(model, state, 0, p)
        integ.forces()
        touched += np.abs(state.node_force_contact.to_numpy()[0]).max() > 0.0
    assert touched == 0
    _place(model, state, 0, [0.6e-3, 0.5e-3, 0.02e-3])  # 0.02 mm inside the rear face
    integ.forces()
    f = state.node_force_contact.to_numpy()[0]
    assert f[2] < 0.0 and abs(f[2]) > 100.0 * np.hypot(f[0], f[1])


@pytest.mark.slow
def test_fsp_on_the_fine_mesh_leaves_without_a_contact_kick():
    """The run in which a yarn node beside the FSP's rear edge was judged inside and expelled at
    1e5 m/s (docs/failure.md, part 3): the contact work went from +0.96 J to -16.9 J and the eroded
    energy to 17.8 J, 1.5 times the impact energy, while the balance moved by 1 %."""
    from taichifab import simulator
    from taichifab.config import load_config

    from conftest import shipped_config

    r = simulator.run(load_config(shipped_config("yu_single_ply.yaml"), [
        "fidelity=quick", "projectile={$ref: projectile/fsp_22, velocity_m_s: 147}", "projectile.velocities_m_s=null",
        "target.meso.elements_across=6", "target.meso.elements_per_span=7", "output.images=false"]), progress=False)
    energy = r.history
    assert r.summary["perforated"]
    assert np.min(energy["energy/contact_J"]) > -0.01  # the contact forces never did net work on the bodies
    assert np.max(energy["energy/eroded_J"]) < 0.1 * energy["energy/initial_J"][0]
