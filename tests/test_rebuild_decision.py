"""The contact's rebuild decision on the device (SurfaceContact(device_decision=True), what a GPU
run uses: no host read in the step loop) steps to bit-identical results and the same number of
builds as the host decision, on one thread."""

import numpy as np
import pytest

from conftest import MESO, run_probe

_SCRIPT = r"""
import sys, numpy as np
from taichifab.build import build, finalize
from taichifab.config import load_config
from taichifab.contact.surface import SurfaceContact
from taichifab.integrator import Integrator
loaded = load_config(None, %r + ["projectile.velocity_m_s=300", "projectile.standoff_mm=0"])
sim = finalize(build(loaded.scene), "cpu", threads=1)
old = sim.surface
surface = SurfaceContact(sim.model, old.identity, old.capacity, old.penalty_scale, old.friction, old.margin,
                         device_decision=sys.argv[1] == "device")
integ = Integrator(sim.model, sim.state, surface)
for step in range(400):
    integ.step(want_energy=(step %% 50 == 0))
integ.sync()
np.savez(sys.argv[2], disp=sim.state.node_disp.to_numpy(), vel=sim.state.node_vel.to_numpy(),
         projectile=sim.state.projectile_vel.to_numpy(), builds=surface.builds,
         launches=integ.launch_counts["contact_build"] + integ.launch_counts["contact_build_checked"])
""" % (MESO,)


@pytest.mark.slow  # 45 s: the full slow tier (README, "Tests")
def test_device_decision_is_the_host_decision(tmp_path):
    out = {mode: run_probe(tmp_path, _SCRIPT, mode, timeout=600) for mode in ("host", "device")}
    assert 3 <= int(out["host"]["builds"]) < 400  # rebuilt now and then, not every step
    assert int(out["device"]["builds"]) == int(out["host"]["builds"])
    assert int(out["host"]["launches"]) == int(out["host"]["builds"])  # the host launches only the builds
    assert int(out["device"]["launches"]) == 400  # the device checks every step
    for key in ("disp", "vel", "projectile"):
        np.testing.assert_array_equal(out["host"][key], out["device"][key])
