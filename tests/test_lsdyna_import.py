"""A target read from an LS-DYNA keyword deck (target.model: mesh; taichifab/interop/import_deck.py):
an exported scene read back is the model it came from (nodes, shells, plies, axes, clamp,
thicknesses, yarns and their stations, materials, features), a run of it agrees with the
generated scene's, and a deck or a parts table that does not fit is refused naming the key."""

import numpy as np
import pytest

from taichifab.errors import ConfigError

MACRO_PARTS = "{1: {material: membrane}}"
YARN_PARTS = "{1: {material: yarn}, 2: {material: membrane}}"
TWO_PLY_PARTS = ("{1: {material: yarn}, 2: {material: membrane}, 3: {material: yarn, ply: 2}, "
                 "4: {material: membrane, ply: 2}}")


def _round_trip(tmp_path, config, overrides, parts):
    from taichifab.build import build
    from taichifab.config import load_config
    from taichifab.interop.deck import write_deck

    loaded = load_config(config, overrides)
    deck = write_deck(loaded, tmp_path / "model.k")
    imported = load_config(config, overrides + ["target.model=mesh", f"target.mesh_file={deck}",
                                                f"target.parts={parts}"])
    return loaded, imported, build(loaded.scene), build(imported.scene)


@pytest.mark.parametrize("config,overrides,parts", [
    ("configs/single_ply_macro.yaml", [], MACRO_PARTS),
    ("configs/yu_single_ply.yaml", ["fidelity=quick"], YARN_PARTS),
    ("configs/rabb_2ply.yaml", ["fidelity=quick"], TWO_PLY_PARTS),
])
def test_an_exported_scene_imports_as_the_model_it_came_from(tmp_path, config, overrides, parts):
    _, _, generated, imported = _round_trip(tmp_path, config, overrides, parts)
    a, b = generated.mesh, imported.mesh
    np.testing.assert_allclose(b.node_position, a.node_position, rtol=0, atol=2e-10)  # 9 digits in the deck
    np.testing.assert_array_equal(b.quad_conn, a.quad_conn)
    np.testing.assert_array_equal(b.quad_ply, a.quad_ply)
    np.testing.assert_array_equal(b.node_ply, a.node_ply)
    np.testing.assert_array_equal(b.node_boundary, a.node_boundary)
    np.testing.assert_array_equal(imported.boundary.fixed_nodes, generated.boundary.fixed_nodes)
    assert np.abs(np.abs(np.sum(a.quad_axis * b.quad_axis, axis=1)) - 1.0).max() < 1e-12
    assert [m.label for m in imported.materials] == [m.label for m in generated.materials]
    assert imported.materials == generated.materials
    np.testing.assert_array_equal(imported.quad_material, generated.quad_material)
    assert imported.features == generated.features
    if a.quad_yarn is None:
        assert b.quad_yarn is None and b.node_thickness is None
        return
    np.testing.assert_allclose(b.node_thickness, a.node_thickness, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.node_contact_thickness, a.node_contact_thickness, rtol=0, atol=1e-12)
    yarn = a.quad_yarn >= 0
    np.testing.assert_array_equal(b.quad_yarn >= 0, yarn)
    # each generated yarn is one imported strip and back (the ids may differ)
    key_a = a.quad_ply[yarn].astype(np.int64) * 100000 + a.quad_yarn[yarn]
    pairs = set(zip(key_a.tolist(), b.quad_yarn[yarn].tolist()))
    assert len(pairs) == len(set(key_a.tolist())) == len(set(b.quad_yarn[yarn].tolist()))
    # stations: the same along each yarn up to where the numbering starts; as many across
    shift = a.quad_station[yarn] - b.quad_station[yarn]
    for k in set(key_a.tolist()):
        assert len(set(shift[key_a == k].tolist())) == 1
    assert b.quad_across[yarn].max() == a.quad_across[yarn].max()


def test_a_run_of_the_imported_deck_agrees_with_the_generated_scene(tmp_path):
    """The default macro ply with its strength raised (nothing erodes) to 20 us: the residual
    velocity within f32 round-off (2e-7 relative measured; the deck's 9-digit coordinates are
    below f32's resolution). With erosion the first element to fail may fail a step earlier or
    later (docs/lsdyna.md measures it), so this run has none."""
    from taichifab import simulator

    overrides = ["solver.end_time_us=20", "target.membrane_strength_scale=10", "output.images=false"]
    loaded, imported, _, _ = _round_trip(tmp_path, "configs/single_ply_macro.yaml", overrides, MACRO_PARTS)
    a = simulator.run(loaded, progress=False).summary
    b = simulator.run(imported, progress=False).summary
    assert a["steps"] == b["steps"] and a["outcome"] == b["outcome"]
    assert a["residual_velocity_m_s"] < 240.0  # the ply has slowed the sphere (250 m/s)
    assert b["residual_velocity_m_s"] == pytest.approx(a["residual_velocity_m_s"], rel=1e-5)


def test_decks_and_parts_that_do_not_fit_are_refused_naming_the_key(tmp_path):
    from taichifab.build import build
    from taichifab.config import load_config
    from taichifab.interop.deck import write_deck

    deck = write_deck(load_config("configs/rabb_2ply.yaml", ["fidelity=quick"]), tmp_path / "model.k")
    base = ["fidelity=quick", "target.model=mesh", f"target.mesh_file={deck}"]

    def refused(extra, key, words):
        with pytest.raises(ConfigError) as err:
            build(load_config("configs/rabb_2ply.yaml", base + extra).scene)
        assert key in str(err.value) and all(w in str(err.value) for w in words), str(err.value)

    refused([f"target.parts={{1: {{material: yarn}}, 2: {{material: membrane}}}}", "target.plies=1"],
            "target.parts", ["[3, 4]", "not named"])
    refused([f"target.parts={TWO_PLY_PARTS[:-1]}, 9: {{material: yarn}}}}"], "target.parts", ["[9]", "no shells"])
    refused([f"target.parts={TWO_PLY_PARTS}", "target.mesh_file=nowhere.k"], "target.mesh_file", ["no such file"])
    # a membrane part meshed at another thickness than the membrane's areal density gives
    refused([f"target.parts={{1: {{material: yarn}}, 2: {{material: yarn}}, 3: {{material: membrane, ply: 2}}, "
             f"4: {{material: membrane, ply: 2}}}}"], "target.parts", ["off the membrane's thickness"])
    with pytest.raises(ConfigError, match="target.model: mesh needs target.parts"):
        load_config("configs/rabb_2ply.yaml", base)
    with pytest.raises(ConfigError, match=r"target.parts name plies \[1, 2\], target.plies is 1"):
        load_config("configs/rabb_2ply.yaml", base + [f"target.parts={TWO_PLY_PARTS}", "target.plies=1"])
    with pytest.raises(ConfigError, match="belong to target.model: mesh"):
        load_config("configs/rabb_2ply.yaml", [f"target.mesh_file={deck}"])


def test_the_deck_is_part_of_the_run_key_and_absent_keys_keep_the_old_keys(tmp_path):
    """A run stored for an imported target must not be reused after its deck changed; and a scene
    without the mesh keys keeps the physics hash it had before they existed (stores stay valid)."""
    from taichifab.config import load_config

    deck = tmp_path / "model.k"
    deck.write_text("*KEYWORD\n*END\n")
    overrides = ["target.model=mesh", f"target.mesh_file={deck}", f"target.parts={MACRO_PARTS}"]
    first = load_config("configs/single_ply_macro.yaml", overrides).physics_hash
    deck.write_text("*KEYWORD\n$ another mesh\n*END\n")
    assert load_config("configs/single_ply_macro.yaml", overrides).physics_hash != first
    # the embedded default scene's key from before the mesh keys existed (0.2.0.dev1, 2a5c16a), with
    # the defaults of then spelled out (free debris kept, the projectile's step bound: the defaults
    # until the recalibration of 2026-12-25, docs/failure.md)
    then = ["solver.free_debris=keep", "contact.step_bound=projectile"]
    assert load_config(None, then).physics_hash == "b03c5f10b39000bc"
    assert load_config(None, []).physics_hash != "b03c5f10b39000bc"
