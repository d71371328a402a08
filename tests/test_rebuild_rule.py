"""The contact's per-node list validity (contact.surface, track_travel): a node's candidate list is
rebuilt only when its own travel plus the travel bound of the segments around it passes the
margin. It must miss no contact the rule before (every list rebuilt once any node moved half the
margin) finds: in the deterministic mode, where no sum depends on the order, a yarn-level impact
with erosion steps to the same bits under both rules, while the new one gathers fewer lists."""

import numpy as np
import pytest

from conftest import MESO, run_probe

_SCRIPT = r"""
import sys, numpy as np
from taichifab.build import build, finalize
from taichifab.config import load_config
from taichifab.contact.surface import SurfaceContact
from taichifab.integrator import Integrator
loaded = load_config(None, %r + ["projectile.velocity_m_s=400", "projectile.standoff_mm=0",
                                 "solver.deterministic=true"] + sys.argv[3:])
sim = finalize(build(loaded.scene), "cpu", threads=1)
old = sim.surface
surface = SurfaceContact(sim.model, old.identity, old.capacity, old.penalty_scale, old.friction, old.margin,
                         per_node_validity=sys.argv[1] == "per_node")
integ = Integrator(sim.model, sim.state, surface)
for step in range(500):
    integ.step(want_energy=(step %% 50 == 0))
integ.sync()
s = sim.state
assert not int(surface.overflow[None])
np.savez(sys.argv[2], disp=s.node_disp.to_numpy(), vel=s.node_vel.to_numpy(), alive=s.quad_alive.to_numpy(),
         projectile=np.concatenate([s.projectile_pos.to_numpy(), s.projectile_vel.to_numpy()]),
         energy=np.array([s.contact_work[None], s.friction_work[None], s.eroded_energy[None]]),
         eroded=s.eroded_count[None], builds=surface.builds, lists=surface.lists_built,
         nodes=sim.model.node_count)
""" % (MESO,)


def _compare(tmp_path, *extra):
    out = {rule: run_probe(tmp_path, _SCRIPT, rule, *extra) for rule in ("per_node", "global")}
    new, old = out["per_node"], out["global"]
    assert int(new["eroded"]) > 20  # yarns broke: erosion and contact were both at work
    for key in ("disp", "vel", "alive", "projectile", "energy"):
        np.testing.assert_array_equal(new[key], old[key], err_msg=key)
    # the rule before gathers every node at each build; the new one only the stale ones
    assert int(old["lists"]) == int(old["builds"]) * int(old["nodes"])
    return int(new["lists"]), int(old["lists"])


@pytest.mark.slow  # 47 s: the full slow tier (README, "Tests")
def test_per_node_validity_misses_no_contact_and_gathers_fewer_lists(tmp_path):
    new, old = _compare(tmp_path)
    assert new < 0.8 * old


@pytest.mark.slow
@pytest.mark.parametrize("extra", [["projectile.shape=fsp", "projectile.caliber=.22"], ["projectile.rigid=true"]],
                         ids=["elastic_fsp", "rigid_sphere"])
def test_per_node_validity_for_meshed_projectiles(tmp_path, extra):
    new, old = _compare(tmp_path, *extra)
    assert new < old
