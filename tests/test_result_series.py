"""The run's frames as an LS-DYNA d3plot family (output.d3plot, lasso-python) and as an XDMF +
HDF5 series (output.xdmf, meshio): written by `taichifab run`, read back with the same
libraries' readers and compared with the run's own result.h5 and the exported deck's model."""

import importlib.util

import h5py
import numpy as np
import pytest

RUN = ["configs/rabb_2ply.yaml", "--set", "fidelity=quick", "--set", "projectile.velocity_m_s=1500",
       "--set", "projectile.velocities_m_s=null", "--set", "solver.end_time_us=3", "--set", "output.frames=3",
       "--no-images", "--quiet", "--json"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A quick 2-ply run at 1500 m/s to 3 us (its elements erode), with both series (the d3plot
    where lasso-python is installed: the lsdyna extra, which CI installs)."""
    from taichifab.cli import main

    out = tmp_path_factory.mktemp("series")
    d3plot = "true" if importlib.util.find_spec("lasso") is not None else "false"
    assert main(["run", *RUN, "--set", f"output.d3plot={d3plot}", "--set", "output.xdmf=true", "--out", str(out)]) == 0
    return out


def test_d3plot_reads_back_as_the_run(run_dir):
    lasso = pytest.importorskip("lasso.dyna", reason="output.d3plot needs lasso-python (the lsdyna extra)")
    from taichifab.build import build
    from taichifab.config import load_config
    from taichifab.interop.deck import meshed_projectile

    plot = lasso.D3plot(str(run_dir / "d3plot" / "d3plot"))
    A = lasso.ArrayType
    loaded = load_config(RUN[0], [RUN[k + 1] for k, a in enumerate(RUN) if a == "--set"])
    built = build(loaded.scene)
    mesh, body = built.mesh, meshed_projectile(loaded, built)
    n = mesh.node_count
    with h5py.File(run_dir / "result.h5") as h5:
        final_disp = h5["/final/node_displacement_m"][:]
        eroded = h5["/damage/eroded_elements"][:]
        projectile_final = (h5["/final/projectile/node_reference_m"][:] + h5["/final/projectile/node_displacement_m"][:]
                            if "/final/projectile" in h5 else None)
    assert len(eroded) > 0  # the frames have something to show
    times = plot.arrays[A.global_timesteps]
    assert len(times) == 4  # three frames over the run and the one at its end
    np.testing.assert_allclose(times[0], 0.0, atol=1e-9)
    assert np.all(np.diff(times) > 0) and 3e-3 <= times[-1] < 3.01e-3  # ms: the run ends on the step past 3 us
    # the model: the deck's node order and element connectivity, in mm
    np.testing.assert_allclose(plot.arrays[A.node_coordinates][:n] * 1e-3, mesh.node_position, atol=1e-9)
    np.testing.assert_array_equal(plot.arrays[A.element_shell_node_indexes], mesh.quad_conn)
    np.testing.assert_array_equal(plot.arrays[A.element_solid_node_indexes] - n, body.mesh.hexes)
    titles = [t.decode().strip() if isinstance(t, bytes) else str(t).strip() for t in plot.arrays[A.part_titles]]
    assert titles == ["ply 1 yarns", "ply 1 membrane", "ply 2 yarns", "ply 2 membrane", "projectile"]
    # the last state: the run's final positions and the eroded elements deleted
    positions = plot.arrays[A.node_displacement]
    np.testing.assert_allclose(positions[-1][:n] * 1e-3, mesh.node_position + final_disp, atol=2e-9)
    if projectile_final is not None:
        np.testing.assert_allclose(positions[-1][n:] * 1e-3, projectile_final, atol=2e-9)
    alive = plot.arrays[A.element_shell_is_alive]
    assert np.all(alive[0] == 1)
    np.testing.assert_array_equal(np.flatnonzero(alive[-1] == 0), np.sort(eroded))
    # the failure measure (history variable 1, GPa): next to nothing at rest, reaching the
    # strength's order under the projectile
    measure = plot.arrays[A.element_shell_history_vars][..., 0, 0]  # (states, shells, layer, variable)
    strength_gpa = built.materials[0].strength * 1e-9
    assert np.abs(measure[0]).max() < 1e-3 * strength_gpa
    assert measure[1:][:, mesh.quad_yarn >= 0].max() > 0.5 * strength_gpa


def test_xdmf_series_reads_back_beside_its_h5(run_dir):
    import meshio

    assert (run_dir / "series.h5").exists() and not list(run_dir.glob(".xdmf.partial"))
    with meshio.xdmf.TimeSeriesReader(str(run_dir / "series.xdmf")) as reader:
        points, cells = reader.read_points_cells()
        steps = [reader.read_data(k) for k in range(reader.num_steps)]
    with h5py.File(run_dir / "result.h5") as h5:
        final_disp = h5["/final/node_displacement_m"][:]
        eroded = h5["/damage/eroded_elements"][:]
    assert len(steps) == 4
    t, point_data, cell_data = steps[-1]
    np.testing.assert_allclose(point_data["displacement_m"], final_disp, atol=1e-12)
    np.testing.assert_array_equal(np.flatnonzero(cell_data["alive"][0] == 0), np.sort(eroded))


def test_series_need_frames():
    from taichifab.config import load_config
    from taichifab.errors import ConfigError

    with pytest.raises(ConfigError, match="output.d3plot and output.xdmf write the run's frames: set output.frames"):
        load_config(None, ["output.d3plot=true", "output.xdmf=true"])
