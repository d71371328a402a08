"""Per-ply response plots (taichifab/render_plies.py) and the transverse wave front they draw
(probes.wave_front_probe), checked against Smith's yarn theory."""

from __future__ import annotations

import numpy as np
import pytest


def test_the_wave_front_of_a_struck_yarn_moves_at_smiths_kink_speed():
    """A straight yarn struck at its centre at 100 m/s (prescribed) takes a tent shape: w falls
    linearly from v t at the centre to 0 at the kink, so the front (w >= 5 % of the largest) is at
    0.95 of the kink's distance and moves at 0.95 of Smith's laboratory-frame kink speed."""
    from taichifab import smith
    from taichifab.backend import ti
    from taichifab.geometry.mesh import BoundaryKind
    from taichifab.geometry.weave import straight_yarn
    from taichifab.homogenise import yarn_material
    from taichifab.probes import WAVE_FRONT_FRACTION, wave_front_probe
    from taichifab.verification.harness import _default_fabric, _prescribed_model, _yarn_spec

    velocity, length = 100.0, 0.2
    yarn = yarn_material(_default_fabric())
    mesh = straight_yarn(_yarn_spec(), length)
    centre = np.isclose(mesh.node_position[:, 0], 0.0, atol=1e-12)
    mesh.node_boundary[centre] = BoundaryKind.PRESCRIBED
    mesh.node_prescribed_velocity[centre] = [0.0, 0.0, velocity]
    model, state, integ = _prescribed_model(mesh, yarn, "cpu", "f64")
    shot = ti.Vector.field(2, ti.f64, shape=1)
    out = ti.field(ti.f64, shape=2)
    attached = ti.field(ti.i8, shape=len(mesh.node_position))
    attached.fill(1)
    fronts = []
    for t_probe in (0.2 * length / yarn.wave_speed, 0.45 * length / yarn.wave_speed):
        while float(state.time[None]) < t_probe:
            integ.step()
        wave_front_probe(model, state, False, attached, 1, shot, out)
        fronts.append((float(state.time[None]), out.to_numpy()[1]))
        assert out.to_numpy()[0] == pytest.approx(velocity * fronts[-1][0], rel=0.02)  # the centre's deflection
    (t1, r1), (t2, r2) = fronts
    expected = (1.0 - WAVE_FRONT_FRACTION) * smith.kink_speed_lab(velocity, yarn.wave_speed)
    assert (r2 - r1) / (t2 - t1) == pytest.approx(expected, rel=0.05)


def test_a_run_writes_the_per_ply_plots_with_a_front_per_ply(tmp_path):
    from taichifab import simulator
    from taichifab.config.loader import load_config
    from taichifab.render_plies import front_speed_m_s, write_ply_plots
    from tests.conftest import shipped_config

    loaded = load_config(shipped_config("yu_single_ply_meso.yaml"),
                         ["fidelity=quick", "target.size_mm=12", "target.clamp.diameter_mm=11", "target.plies=2",
                          "projectile.velocities_m_s=null", "projectile.velocity_m_s=200", "solver.end_time_us=5",
                          "solver.early_stop=false"])
    result = simulator.run(loaded, progress=False)
    h = result.history
    for k in (1, 2):
        front = h[f"wave_front/ply_{k}/radius_m"]
        assert front[0] == 0.0 and front.max() > 1.5e-3  # starts at the shot line, spreads millimetres
    assert np.isfinite(front_speed_m_s(h["time_s"], h["wave_front/ply_1/radius_m"]))
    paths = write_ply_plots(tmp_path, result)
    assert [p.name for p in paths] == ["energy_per_ply.png", "deflection_per_ply.png", "wave_front.png"]
    assert all(p.stat().st_size > 20_000 for p in paths)
