"""contact.step_bound: pairs (timestep.py): every pair in contact bounds the step it is in by
penetration_limit / (1 + 1/sqrt(s)) x its contact thickness / its closing speed, and the step then
grows back at most PAIR_BOUND_STEP_GROWTH a step. On the elastic 1 mm steel cube of
verification.harness.solid_model and one free fabric quad (h = 0.1 mm) pressed into its top face
and thrown at it, the cube at rest: the projectile's speed, what the default bound reads, is 0."""

import numpy as np
import pytest

MM = 1e-3
LIMIT, SCALE = 0.4, 0.5


def _quad_into_the_cube(step_bound: str, speed: float, depth_mm: float = 0.02):
    """The cube [0, 1 mm]^3 (elastic, 2 x 2 x 2) and a flat free quad over its top face, its nodes
    ``depth_mm`` into contact (half thickness 0.1 mm) and moving down at ``speed`` m/s; every face
    on every node's list (2 mm margin). (model, state, integrator, contact)."""
    from taichifab import backend
    from taichifab.contact.identity import contact_identity
    from taichifab.contact.surface import SurfaceContact
    from taichifab.geometry.mesh import FabricMesh
    from taichifab.integrator import Integrator
    from taichifab.timestep import pair_step_fraction
    from taichifab.verification.harness import solid_model
    from taichifab.verification.projectile import STEEL_RHO, box_mesh, solid_projectile

    z = 1.0 + 0.1 - depth_mm
    nodes = np.array([[0.3, 0.3, z], [0.7, 0.3, z], [0.7, 0.7, z], [0.3, 0.7, z]]) * MM
    wall = FabricMesh(node_position=nodes, node_ply=np.zeros(4, np.int32), node_boundary=np.zeros(4, np.int8),
                      quad_conn=np.array([[0, 1, 2, 3]], np.int32), quad_ply=np.zeros(1, np.int32),
                      quad_axis=np.array([[1.0, 0.0]]))
    model, state, _ = solid_model(solid_projectile(box_mesh((MM, MM, MM), (2, 2, 2)), STEEL_RHO, rigid=False),
                                  wall=wall, penalty_scale=SCALE, penetration_limit=LIMIT, step_bound=step_bound)
    pairs = pair_step_fraction(SCALE, LIMIT) if model.step_growth_limit > 0.0 else 0.0
    contact = SurfaceContact(model, contact_identity(wall, model.solid_faces, model.node_count), None, SCALE, 0.0,
                             margin=2 * MM, pair_step_fraction=pairs)
    v = np.zeros((model.node_count, 3))
    v[:model.fabric_node_count, 2] = -speed
    backend.load(state.node_vel, v)
    return model, state, Integrator(model, state, contact), contact


def test_a_pair_closing_faster_than_the_projectile_bounds_the_step_by_its_own_thickness():
    """Thrown at 500 m/s into the resting cube: the default bound sees a projectile at rest and
    leaves the step to the elements; with pairs the four node-to-face pairs set it to
    fraction x h_node / 500 m/s (a face has no thickness), the step the update then takes."""
    from taichifab.timestep import HUGE_TIME_STEP, pair_step_fraction

    speed = 500.0
    _, state, integrator, _ = _quad_into_the_cube("projectile", speed)
    integrator.forces()
    assert float(state.dt_contact[None]) == HUGE_TIME_STEP
    integrator.advance()
    element_step = float(state.dt[None])

    model, state, integrator, contact = _quad_into_the_cube("pairs", speed)
    assert model.step_growth_limit > 1.0 and contact.pair_step_fraction == pytest.approx(pair_step_fraction(SCALE, LIMIT))
    integrator.forces()
    expected = pair_step_fraction(SCALE, LIMIT) * 0.1 * MM / speed
    assert expected < 0.7 * element_step  # the test means something: the pairs bind
    assert float(state.dt_pairs[None]) == pytest.approx(expected, rel=1e-9)
    assert float(state.dt_contact[None]) == HUGE_TIME_STEP  # the projectile's own bound: at rest
    integrator.advance()
    assert float(state.dt[None]) == pytest.approx(expected, rel=1e-9)


def test_a_pair_resting_pressed_in_keeps_its_spring_when_another_pair_shortens_the_step():
    """Quad A rests pressed 0.02 mm into the cube's top face; quad B, pressed as far into its bottom
    face, is thrown up at 2000 m/s. B's pairs cut the step to 1/8 of the element step, and their
    springs follow it (k = s m / dt^2); A's springs keep the free step's stiffness, so A's force is
    what it was, not 64 times it (the spring of every pair following the step put energy into a
    stack of plies resting on each other: 20 plies went unstable at 1.6 us)."""
    from taichifab import backend
    from taichifab.contact.identity import contact_identity
    from taichifab.contact.surface import SurfaceContact
    from taichifab.geometry.mesh import FabricMesh
    from taichifab.integrator import Integrator
    from taichifab.timestep import pair_step_fraction
    from taichifab.verification.harness import solid_model
    from taichifab.verification.projectile import STEEL_RHO, box_mesh, solid_projectile

    top, bottom = 1.0 + 0.1 - 0.02, -(0.1 - 0.02)
    square = np.array([[0.3, 0.3], [0.7, 0.3], [0.7, 0.7], [0.3, 0.7]])
    nodes = np.vstack([np.column_stack([square, np.full(4, top)]), np.column_stack([square, np.full(4, bottom)])]) * MM
    wall = FabricMesh(node_position=nodes, node_ply=np.array([0] * 4 + [1] * 4, np.int32),
                      node_boundary=np.zeros(8, np.int8), quad_conn=np.array([[0, 1, 2, 3], [4, 5, 6, 7]], np.int32),
                      quad_ply=np.array([0, 1], np.int32), quad_axis=np.array([[1.0, 0.0], [1.0, 0.0]]))
    model, state, _ = solid_model(solid_projectile(box_mesh((MM, MM, MM), (2, 2, 2)), STEEL_RHO, rigid=False),
                                  wall=wall, penalty_scale=SCALE, penetration_limit=LIMIT, step_bound="pairs")
    contact = SurfaceContact(model, contact_identity(wall, model.solid_faces, model.node_count), None, SCALE, 0.0,
                             margin=2 * MM, pair_step_fraction=pair_step_fraction(SCALE, LIMIT))
    v = np.zeros((model.node_count, 3))
    v[4:8, 2] = 2000.0
    backend.load(state.node_vel, v)
    integrator = Integrator(model, state, contact)
    integrator.forces()
    resting_before = np.linalg.norm(state.node_force_contact.to_numpy()[:4], axis=1)
    integrator.advance()
    assert float(state.dt[None]) < 0.2 * float(state.dt_free_prev[None])  # B's pairs cut the step
    integrator.forces()
    resting_after = np.linalg.norm(state.node_force_contact.to_numpy()[:4], axis=1)
    assert resting_before.min() > 0.0
    assert np.all(np.abs(resting_after / resting_before - 1.0) < 0.05)


def test_after_a_short_step_the_step_grows_back_at_most_the_cap_a_step():
    """Pressed in at 2000 m/s (a step of 1/8 of the element step), then the quad sent away at
    500 m/s: once no pair closes, the step climbs back to the element step by at most
    PAIR_BOUND_STEP_GROWTH a step (a spring stiffened by the short step, s m / dt_prev^2, would be
    unstable after a jump)."""
    from taichifab import backend
    from taichifab.timestep import PAIR_BOUND_STEP_GROWTH

    _, state, integrator, _ = _quad_into_the_cube("pairs", 2000.0)
    integrator.step()
    short = float(state.dt[None])
    v = state.node_vel.to_numpy()
    v[:4] = [0.0, 0.0, 500.0]
    backend.load(state.node_vel, v)
    steps = [short]
    for _ in range(30):
        integrator.step()
        steps.append(float(state.dt[None]))
    ratios = np.array(steps[1:]) / np.array(steps[:-1])
    assert ratios.max() <= PAIR_BOUND_STEP_GROWTH * (1 + 1e-6)
    assert ratios.max() >= PAIR_BOUND_STEP_GROWTH * (1 - 1e-6)  # it did climb at the cap
    assert steps[-1] > 4.0 * short  # on its way back up (the cube, struck, still rings against the quad)


def test_step_bound_pairs_without_a_penetration_limit_is_refused_naming_both_keys():
    """Asked for by name, the pairs' bound needs a limit; as the default it is simply no bound when
    the limit is null (no bound on the step at all, as with 'projectile')."""
    from taichifab.config import load_config
    from taichifab.errors import ConfigError
    from taichifab.timestep import contact_step_length

    with pytest.raises(ConfigError) as err:
        load_config(None, ["contact.step_bound=pairs", "contact.penetration_limit=null"])
    assert "step_bound" in str(err.value) and "penetration_limit" in str(err.value)
    unbounded = load_config(None, ["target.model=meso", "contact.penetration_limit=null"]).scene
    assert unbounded.contact.step_bound == "pairs"
    assert contact_step_length(unbounded.contact, np.array([17e-6])) == 0.0  # model.step_growth_limit: 0 too
    with pytest.raises(ConfigError) as err:
        load_config(None, ["contact.step_bound=nearest"])
    assert "step_bound" in str(err.value) and "pairs" in str(err.value)


def test_the_key_at_its_old_default_keeps_every_stored_run_valid():
    """The physics hash leaves the key out at the value runs had before it existed ('projectile',
    config.loader.OFF_BY_DEFAULT), so those runs are found again by asking for it; the default
    since the recalibration of 2026-12-25, 'pairs', hashes with the key."""
    from taichifab.config import load_config

    scene = "configs/yu_single_ply.yaml"
    default, explicit = load_config(scene), load_config(scene, ["contact.step_bound=pairs"])
    assert default.scene.contact.step_bound == "pairs" and default.physics_hash == explicit.physics_hash
    assert load_config(scene, ["contact.step_bound=projectile"]).physics_hash != default.physics_hash


def test_a_run_stored_before_the_recalibration_is_found_again_with_the_old_values_spelled_out():
    """The 85 m/s run of the search at strength 1.05 with the defaults of then (the committed store
    studies/results/issue15_full/yu_single_ply_standard, docs/failure.md part 4). The key holds the
    version too (0.2.0.dev1): a new version starts new stores, and this figure with them."""
    from taichifab.studies.api import RunRequest

    then = ("target.meso.strength_scale=1.05", "contact.step_bound=projectile", "solver.free_debris=keep")
    assert RunRequest("configs/yu_single_ply.yaml", then, 85.0).key() == "299e0b0e35efa963"
    assert RunRequest("configs/yu_single_ply.yaml", (), 85.0).key() != "299e0b0e35efa963"
