"""The narrow phase's plane cull (contact.surface.segment_centres) is exact: with it switched off
(a plane reach too large to cull anything) a yarn-level impact steps to bit-identical contact
forces and displacements, single-threaded."""

import numpy as np
import pytest

from conftest import MESO, run_probe

_SCRIPT = r"""
import sys, numpy as np
from taichifab.contact import surface
if sys.argv[1] == "off":
    surface.PLANE_CULL_SLACK = 1.0e12  # read when the kernels compile: no segment culled on its plane
from taichifab.build import build, finalize
from taichifab.config import load_config
from taichifab.integrator import Integrator
loaded = load_config(None, %r + ["projectile.velocity_m_s=150", "projectile.standoff_mm=0"])
built = build(loaded.scene)
sim = finalize(built, "cpu", threads=1)
integ = Integrator(sim.model, sim.state, sim.surface)
contacts = 0
for step in range(400):
    integ.step(want_energy=False)
    contacts += int(sim.state.contact_nodes[None]); sim.state.contact_nodes[None] = 0
np.savez(sys.argv[2], disp=sim.state.node_disp.to_numpy(), vel=sim.state.node_vel.to_numpy(),
         projectile=sim.state.projectile_vel.to_numpy(), contacts=contacts)
""" % (MESO,)


@pytest.mark.slow
@pytest.mark.ci  # 51 s: the CI tier (README, "Tests")
def test_plane_cull_drops_no_touching_pair(tmp_path):
    out = {mode: run_probe(tmp_path, _SCRIPT, mode, timeout=600) for mode in ("on", "off")}
    assert int(out["on"]["contacts"]) > 1000  # yarns and sphere really in contact over the steps
    for key in ("disp", "vel", "projectile"):
        np.testing.assert_array_equal(out["on"][key], out["off"][key])
    assert int(out["on"]["contacts"]) == int(out["off"]["contacts"])
