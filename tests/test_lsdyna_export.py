"""The LS-DYNA keyword deck (taichifab/interop): the card formatter's field widths, and each
exported deck read back with an independent keyword reader (dynakw, from PyPI) against the
taichifab model it came from: counts, coordinates, nodal thicknesses, material axes, mass per
part, the clamp set, the projectile's mass and velocity."""

import numpy as np
import pytest

from taichifab.interop.keyword_format import card, float_field, id_rows, int_field, table_rows


def test_fields_keep_their_width_and_a_blank_column():
    assert int_field(42) == "        42" and int_field(None) == " " * 10
    assert float_field(1.44e-6) == "   1.44e-6"
    assert float_field(84.6e9 * 1e-9) == "      84.6"
    assert float_field(3.0) == "        3."  # a float field never reads as an integer
    assert float_field(0.0) == "       0.0"
    for v in (1.0 / 3.0, -2.0 / 3.0e7, 123456.789, 7.87211e-7, -1e-300):
        text = float_field(v)
        assert len(text) == 10 and text[0] == " "
        assert float(text) == pytest.approx(v, rel=1e-4)
    assert float(float_field(1.0 / 3.0, 16)) == pytest.approx(1.0 / 3.0, rel=1e-13)
    with pytest.raises(ValueError, match="does not fit"):
        int_field(12345678901)
    with pytest.raises(ValueError, match="does not fit"):
        float_field(-1.2345e-300, 8)
    with pytest.raises(ValueError, match="finite"):
        float_field(float("nan"))
    assert card([1, 2.5, None, 3]) == "         1       2.5                   3"
    with pytest.raises(ValueError, match="80"):
        card([1.0] * 9)


def test_bulk_rows_refuse_a_value_wider_than_its_field():
    rows = table_rows((np.array([1, 22]), np.array([0.5, -1.0 / 3.0])), ("%8d", "%16.9g"))
    assert rows == ["       1             0.5", "      22    -0.333333333"]
    with pytest.raises(ValueError, match="8 columns"):
        table_rows((np.array([123456789]),), ("%8d",))
    with pytest.raises(ValueError, match="columns"):
        table_rows((np.array([1.0e-300 / 3.0]),), ("%8.6g",))
    assert id_rows(np.arange(1, 10)) == ["".join(f"{i:>10d}" for i in range(1, 9)), "         9"]


def _fields(line: str, width: int = 10) -> list[str]:
    return [line[k:k + width].strip() for k in range(0, len(line), width)]


def _read(path):
    """The keywords dynakw reads from the deck, by keyword name ('*NODE', ...), with the raw text
    of those it does not model (materials, contact, controls). dynakw is in the test extra."""
    from dynakw import DynaKeywordReader

    with DynaKeywordReader(str(path)) as reader:
        keywords = list(reader.keywords())
    by_name = {}
    for kw in keywords:
        name = kw.full_keyword if kw.type.name == "UNKNOWN" else kw.keyword_string
        by_name.setdefault(name, []).append(kw)
    return keywords, by_name


def _raw_cards(kw) -> list[str]:
    return [line for line in kw.raw_data.splitlines() if line.strip() and not line.startswith("$")]


def _hex_volume(x: np.ndarray) -> np.ndarray:
    """(H,) volumes of hexahedra with corners x (H, 8, 3) in VTK / LS-DYNA order, by six
    tetrahedra about the 0-6 diagonal (exact for planar faces)."""
    tets = ((0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6))
    vol = np.zeros(len(x))
    for a, b, c, d in tets:
        vol += np.einsum("hi,hi->h", np.cross(x[:, b] - x[:, a], x[:, c] - x[:, a]), x[:, d] - x[:, a]) / 6.0
    return vol


@pytest.mark.parametrize("config,overrides", [
    ("configs/rabb_2ply.yaml", ["fidelity=quick"]),          # multi-scale, 2 plies, elastic .22 FSP
    ("configs/single_ply_macro.yaml", []),                   # macro membrane, analytic sphere (meshed rigid)
    ("configs/yu_single_ply.yaml", ["fidelity=quick"]),      # multi-scale, circular clamp, rigid sphere
])
def test_deck_reads_back_as_the_model(tmp_path, config, overrides):
    from taichifab.build import build
    from taichifab.config import load_config
    from taichifab.elements.quad_reference import quad_plan
    from taichifab.interop.deck import meshed_projectile, write_deck

    loaded = load_config(config, overrides)
    built = build(loaded.scene)
    mesh = built.mesh
    body = meshed_projectile(loaded, built)
    path = write_deck(loaded, tmp_path / "model.k")
    assert not (tmp_path / "model.k.part").exists()
    text = path.read_text()
    assert max(len(line) for line in text.splitlines()) <= 80
    keywords, kw = _read(path)
    for name in ("*NODE", "*ELEMENT_SHELL", "*ELEMENT_SOLID", "*PART", "*SECTION_SHELL", "*SECTION_SOLID",
                 "*MAT_ORTHOTROPIC_ELASTIC", "*CONTACT_ERODING_SINGLE_SURFACE", "*SET_NODE", "*BOUNDARY_SPC_SET",
                 "*INITIAL_VELOCITY_GENERATION", "*CONTROL_TERMINATION", "*CONTROL_TIMESTEP", "*DATABASE_GLSTAT",
                 "*DATABASE_MATSUM", "*DATABASE_BINARY_D3PLOT", "*TITLE"):
        assert name in kw, name

    # nodes: the fabric's, then the projectile's, in mm
    nodes = kw["*NODE"][0].cards["Card 1"]
    n_fabric = mesh.node_count
    assert len(nodes["NID"]) == n_fabric + len(body.mesh.nodes)
    xyz = np.column_stack([nodes["X"], nodes["Y"], nodes["Z"]]) * 1e-3  # m
    np.testing.assert_allclose(xyz, np.vstack([mesh.node_position, body.mesh.nodes]), rtol=0, atol=2e-10)  # 9 digits
    position = dict(zip(nodes["NID"].tolist(), range(len(xyz))))

    # shells: connectivity, parts, nodal thicknesses and the material axis
    shell = kw["*ELEMENT_SHELL"][0]
    assert shell.has_option("BETA")
    c1, c2 = shell.cards["Card 1"], shell.cards["Card 2"]
    assert len(c1["EID"]) == len(mesh.quad_conn)
    conn = np.column_stack([[position[n] for n in c1[f"N{k}"]] for k in range(1, 5)])
    np.testing.assert_array_equal(conn, mesh.quad_conn)
    thick = np.column_stack([c2[f"THIC{k}"] for k in range(1, 5)]) * 1e-3  # m
    yarn = mesh.quad_yarn >= 0 if mesh.quad_yarn is not None else np.zeros(len(conn), bool)
    if mesh.node_thickness is not None:
        model_t = mesh.node_thickness[mesh.quad_conn[yarn]]
        positive = model_t > 0
        np.testing.assert_allclose(thick[yarn][positive], model_t[positive], rtol=1e-8)
        assert np.all(thick[yarn][~positive] <= 1e-3 * thick[yarn].max(axis=1, keepdims=True).repeat(4, 1)[~positive])
    x = xyz[conn]
    normal = np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    edge = x[:, 1] - x[:, 0]
    edge -= np.sum(edge * normal, axis=1, keepdims=True) * normal
    edge /= np.linalg.norm(edge, axis=1, keepdims=True)
    beta = np.radians(c2["BETA"])
    axis = np.cos(beta)[:, None] * edge + np.sin(beta)[:, None] * np.cross(normal, edge)
    expected = np.column_stack([mesh.quad_axis, np.zeros(len(conn))])
    expected -= np.sum(expected * normal, axis=1, keepdims=True) * normal
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    assert np.abs(np.sum(axis * expected, axis=1)).min() > 1 - 1e-9  # axis 1 along the yarn (warp)

    # parts, materials and the mass of each part against the model's own lumped masses
    parts = {int(p.cards["Card 2"]["PID"][0]): (p.cards["Card 1"]["HEADING"][0], int(p.cards["Card 2"]["MID"][0]))
             for p in kw["*PART"]}
    density = {}
    for m in kw["*MAT_ORTHOTROPIC_ELASTIC"]:
        f = _fields(_raw_cards(m)[0])
        density[int(f[0])] = float(f[1]) * 1e9  # kg/mm^3 -> kg/m^3
    plan = quad_plan(mesh, built.materials, built.quad_material, 0.05, "full")
    area = 0.5 * np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
    deck_mass = np.array([density[parts[p][1]] for p in c1["PID"]]) * area * thick.mean(axis=1)
    pid = np.asarray(c1["PID"], dtype=int)
    for p, (title, _) in parts.items():
        if title == "projectile":
            continue
        ply = int(title.split()[1]) - 1
        members = pid == p
        assert np.all(mesh.quad_ply[members] == ply) and np.all(yarn[members] == ("yarns" in title))
        assert deck_mass[members].sum() == pytest.approx(plan.mass[members].sum(), rel=2e-3), title
    assert sum(np.sum(pid == p) for p in parts) == len(pid)

    # the projectile: its solids, density from its material card, mass and velocity
    solid = kw["*ELEMENT_SOLID"][0].cards["nodes"]
    hexes = np.column_stack([[position[n] for n in solid[f"N{k}"]] for k in range(1, 9)])
    np.testing.assert_array_equal(hexes - n_fabric, body.mesh.hexes)
    proj_pid = next(p for p, (title, _) in parts.items() if title == "projectile")
    assert set(kw["*ELEMENT_SOLID"][0].cards["Card 1"]["PID"].tolist()) == {proj_pid}
    mat = kw.get("*MAT_ELASTIC") or kw.get("*MAT_RIGID")
    rho = float(mat[0].cards["Card 1"]["RO"][0]) * 1e9  # kg/mm^3 -> kg/m^3
    assert ("*MAT_RIGID" in kw) == built.projectile_record.rigid
    mass = rho * _hex_volume(xyz[hexes]).sum()
    assert mass == pytest.approx(built.projectile_record.mass, rel=1e-4)  # density: 5 digits in 10 columns
    vel = _fields(_raw_cards(kw["*INITIAL_VELOCITY_GENERATION"][0])[0])
    assert int(vel[0]) == proj_pid and int(vel[1]) == 2
    np.testing.assert_allclose([float(v) for v in vel[3:6]], built.projectile_record.velocity, rtol=1e-6, atol=1e-9)

    # the clamp: the node set of the SPC, every translation and rotation held
    node_set = kw["*SET_NODE"][0].cards["Card 2"]
    ids = np.concatenate([node_set[f"NID{k}"] for k in range(1, 9)])
    clamped = np.sort(np.array([position[i] for i in ids if i > 0]))
    np.testing.assert_array_equal(clamped, built.boundary.fixed_nodes)
    spc = _fields(_raw_cards(kw["*BOUNDARY_SPC_SET"][0])[0])
    assert int(spc[0]) == int(kw["*SET_NODE"][0].cards["Card 1"]["SID"][0]) and spc[2:8] == ["1"] * 6

    # the run's controls: end time in ms, the step's safety factor, friction
    assert float(kw["*CONTROL_TERMINATION"][0].cards["Card 1"]["ENDTIM"][0]) == pytest.approx(
        built.solver.end_time * 1e3)
    assert float(_fields(_raw_cards(kw["*CONTROL_TIMESTEP"][0])[0])[1]) == pytest.approx(built.solver.time_step_safety)
    contact = _raw_cards(kw["*CONTACT_ERODING_SINGLE_SURFACE"][0])
    assert float(_fields(contact[1])[0]) == pytest.approx(built.contact.friction)
    assert float(_fields(contact[4])[1]) == pytest.approx(built.contact.penalty_scale)


def test_export_command_writes_the_deck_and_refuses_a_bad_key(tmp_path, capsys):
    from taichifab.cli import main

    out = tmp_path / "deck" / "model.k"
    assert main(["export", "configs/rabb_2ply.yaml", "--set", "fidelity=quick", "--format", "k", "-o", str(out)]) == 0
    assert out.read_text().startswith("*KEYWORD") and out.read_text().rstrip().endswith("*END")
    assert "6944 shells" in capsys.readouterr().out
    assert main(["export", "configs/rabb_2ply.yaml", "--set", "target.plies=0", "-o", str(out)]) == 2
    assert "target.plies" in capsys.readouterr().err
