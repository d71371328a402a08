"""The offscreen 3-D view (taichifab/render3d.py): its geometry (orientation, the orthographic scale
the scale bar relies on), a run's images from its own fields, and the fallback without Vulkan.

Needs a Vulkan device (Debian: mesa-vulkan-drivers and libvulkan1; .ci/run installs them): the
tests that draw are skipped without one, unless TAICHIFAB_REQUIRE_VULKAN=1 (CI sets it), which
makes a missing device a failure."""

from __future__ import annotations

import os

import numpy as np
import pytest

from taichifab.config.loader import load_config
from tests.conftest import shipped_config

SMALL_PLY = ["fidelity=quick", "target.size_mm=12", "target.clamp.diameter_mm=11", "projectile.velocities_m_s=null"]


def _need_vulkan():
    from taichifab import render3d

    problem = render3d.vulkan_problem()
    if problem:
        if os.environ.get("TAICHIFAB_REQUIRE_VULKAN"):
            pytest.fail(problem)
        pytest.skip(problem)


@pytest.fixture(scope="module")
def cone_model():
    """The small meso ply's model, undeformed, and a cone of 3 mm pushed out of its plane (+z)."""
    from taichifab.build import build, finalize

    built = build(load_config(shipped_config("yu_single_ply_meso.yaml"), SMALL_PLY).scene)
    sim = finalize(built, "cpu")
    x = sim.model.node_ref_np
    cone = np.zeros_like(x)
    cone[:, 2] = np.clip(3e-3 - 0.6 * np.hypot(x[:, 0], x[:, 1]), 0.0, None)
    return sim.model, sim.state, cone


def _ink(image: np.ndarray) -> np.ndarray:
    """Pixels that are not the white background."""
    return np.argwhere(image.min(axis=2) < 235)


def test_the_view_keeps_up_up_and_one_scale_in_both_directions(cone_model):
    from taichifab import render3d

    _need_vulkan()
    model, state, cone = cone_model
    renderer = render3d.Renderer(model, state, (800, 500))
    try:
        renderer.view.quad_colour.from_numpy(np.full((model.quad_count, 3), 0.4, np.float32))
        state.node_disp.from_numpy(np.zeros_like(cone).astype(state.node_disp.to_numpy().dtype))
        renderer.view.fill(np.zeros(3))
        half = 8.0  # mm above and below the centre
        plan = renderer.draw(render3d.Camera((0, 0, 1), np.zeros(3), half, up=(0, 1, 0)), [0], projectile=False)
        ink = _ink(plan)
        width_px = ink[:, 1].max() - ink[:, 1].min() + 1
        height_px = ink[:, 0].max() - ink[:, 0].min() + 1
        x = model.mesh.node_position
        px_per_mm = plan.shape[0] / (2 * half)  # what the scale bar uses
        assert width_px == pytest.approx(np.ptp(x[:, 0]) * 1e3 * px_per_mm, abs=3)
        assert height_px == pytest.approx(np.ptp(x[:, 1]) * 1e3 * px_per_mm, abs=3)

        state.node_disp.from_numpy(cone.astype(state.node_disp.to_numpy().dtype))
        renderer.view.fill(np.zeros(3))
        side = renderer.draw(render3d.Camera((0, -1, 0), np.zeros(3), half), [0], projectile=False)
        ink = _ink(side)
        apex_row, rim_row = ink[:, 0].min(), ink[:, 0].max()
        assert (rim_row - apex_row) == pytest.approx(3.0 * px_per_mm, abs=4)  # the cone's 3 mm, upwards
        apex_cols = ink[ink[:, 0] == apex_row, 1]
        assert abs(apex_cols.mean() - side.shape[1] / 2) < 5  # the apex on the shot line, at the top
    finally:
        renderer.close()


def test_a_run_draws_its_damage_views_from_its_fields(tmp_path):
    import imageio.v2 as imageio

    from taichifab import simulator
    from taichifab.damage_colours import MECHANISM_COLOURS, _rgb
    from taichifab.render3d import RunView

    _need_vulkan()
    loaded = load_config(shipped_config("yu_single_ply_meso.yaml"),
                         SMALL_PLY + ["projectile.velocity_m_s=300", "solver.end_time_us=9", "output.frames=3",
                                      "solver.early_stop=false"])
    view = RunView(tmp_path, (800, 500), animate=True)
    result = simulator.run(loaded, progress=False, view=view)
    images = {p.name: p for p in view.finish(result)}
    assert set(images) == {"damage_3d.png", "damage_3d_stress.png", "damage_3d_deflection.png",
                           "damage_first_last.png", "animation_3d.gif"} | ({"animation_3d.mp4"} & set(images))
    assert view.notes == []
    still = imageio.imread(images["damage_3d.png"])[:, :, :3]
    assert still.shape[:2] == (500, 800)
    broken = np.array(_rgb(MECHANISM_COLOURS["broken_slipped"])) * 255
    counts = result.summary["damage_per_ply"][0]
    if counts["broken_slipped"]:
        near = np.abs(still.astype(float) - broken).max(axis=2) < 40  # shaded, so not exact
        assert near.sum() > 200
    assert len(imageio.mimread(images["animation_3d.gif"])) == 4  # three frames and the end
    assert all(0.0 < t for t in view.seconds.values())


def test_without_vulkan_the_run_notes_it_and_the_plan_view_stands_in(tmp_path, monkeypatch):
    from taichifab import render3d, simulator

    monkeypatch.setenv("TAICHIFAB_NO_VULKAN", "1")
    loaded = load_config(shipped_config("yu_single_ply_meso.yaml"),
                         SMALL_PLY + ["projectile.velocity_m_s=100", "solver.end_time_us=2"])
    view = render3d.RunView(tmp_path, (800, 500))
    result = simulator.run(loaded, progress=False, view=view)
    images = view.finish(result)
    assert [p.name for p in images] == ["damage_first_last.png"] and images[0].is_file()
    assert len(view.notes) == 1 and "TAICHIFAB_NO_VULKAN" in view.notes[0]


def test_the_animation_is_a_gif_and_an_mp4_with_every_frame(tmp_path):
    """render3d_figures.write_animation on synthetic frames: the GIF, and the MP4 with
    imageio-ffmpeg (the video extra; the test extra brings it), sides cut to 16 px blocks."""
    import types

    import imageio.v2 as imageio

    from taichifab.render3d_figures import write_animation

    pytest.importorskip("imageio_ffmpeg")
    frames = [(k * 1e-6, np.full((500, 800, 3), 40 * k, np.uint8)) for k in range(5)]
    scene = types.SimpleNamespace(name="synthetic", target=types.SimpleNamespace(
        plies=2, fabric=types.SimpleNamespace(name="S706")))
    result = types.SimpleNamespace(summary=dict(impact_velocity_m_s=300.0, residual_velocity_m_s=120.0,
                                                outcome="perforated", projectile="FSP .22"),
                                   loaded=types.SimpleNamespace(scene=scene))
    gif, mp4 = write_animation(tmp_path, frames, result)
    assert len(imageio.mimread(gif)) == 5
    reader = imageio.get_reader(mp4)
    assert reader.count_frames() == 5
    width, height = reader.get_meta_data()["size"]
    assert width % 16 == 0 and height % 16 == 0 and width >= 384


def test_the_stress_fringe_reads_the_principal_stress_the_solver_erodes_on():
    """The default macro ply under a uniform in-plane strain (1 % along x, 0.4 % along y, a
    shear): the fringe kernel's maximum principal stress at each element centre equals the
    failure measure the element kernel itself computed (max_principal, every Gauss point alike
    under a uniform strain), in GPa. No window needed: the fringe is a kernel."""
    from collections import Counter

    from taichifab import render3d
    from taichifab.build import build, finalize

    built = build(load_config(None).scene)
    sim = finalize(built, "cpu")
    m, s = sim.model, sim.state
    x = m.node_ref_np
    u = np.zeros_like(x)
    u[:, 0] = 0.010 * x[:, 0] + 0.003 * x[:, 1]
    u[:, 1] = 0.004 * x[:, 1]
    s.node_disp.from_numpy(u.astype(s.node_disp.to_numpy().dtype))
    m.quads.forces(m, s, m.features, 0, Counter())
    solver = s.quad_measure.to_numpy()[:m.quad_count] * 1e-9
    view = render3d.FieldView.__new__(render3d.FieldView)  # the fringe's fields only
    from taichifab.backend import ti

    view.quad_value = ti.field(ti.f32, shape=m.quad_count)
    render3d.principal_stress_gpa(m, s, m.quads, view)
    fringe = view.quad_value.to_numpy()
    assert built.material.failure == "max_principal" and solver.max() > 0.05  # tens of MPa at least
    np.testing.assert_allclose(fringe, solver, rtol=2e-4)


def test_a_render_of_nothing_but_background_is_told_from_one_with_fabric_in_it():
    """The check behind the run note on a blank damage_first_last.png panel: all white (within the
    PNG's rounding) is blank; one fabric-coloured pixel is not."""
    from taichifab.render3d import is_blank

    image = np.full((40, 60, 3), 255, np.uint8)
    assert is_blank(image)
    image[3, 4] = (250, 251, 252)
    assert is_blank(image)
    image[20, 30] = (120, 40, 160)  # a broken yarn's purple
    assert not is_blank(image)
