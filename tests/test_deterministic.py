"""The deterministic mode (solver.deterministic, taichifab/fixed_point.py): the shared sums are
integer, so a yarn-level impact with yarn-yarn and projectile contact and erosion steps to the
same bits on one thread and on two; the default mode is unchanged by it; bad combinations are
refused with the keys named."""

import numpy as np
import pytest

from conftest import MESO, run_probe

_SCRIPT = r"""
import sys, numpy as np
from taichifab.build import build, finalize
from taichifab.config import load_config
from taichifab.integrator import Integrator
out, mode, threads = sys.argv[2], sys.argv[3], int(sys.argv[4])
loaded = load_config(None, %r + ["projectile.velocity_m_s=400", "projectile.standoff_mm=0",
                                 "solver.deterministic=" + mode] + sys.argv[5:])
sim = finalize(build(loaded.scene), "cpu", threads=threads)
integ = Integrator(sim.model, sim.state, sim.surface)
for step in range(500):
    integ.step(want_energy=(step %% 50 == 0))
integ.sync()
s = sim.state
np.savez(out, disp=s.node_disp.to_numpy(), vel=s.node_vel.to_numpy(), alive=s.quad_alive.to_numpy(),
         projectile=np.concatenate([s.projectile_pos.to_numpy(), s.projectile_vel.to_numpy()]),
         energy=np.array([s.contact_work[None], s.friction_work[None], s.eroded_energy[None],
                          *s.part_kinetic.to_numpy(), *s.part_internal.to_numpy(), *s.part_hourglass.to_numpy()]),
         eroded=s.eroded_count[None])
""" % (MESO,)


def _step(tmp_path, name, mode, threads, *extra):
    return run_probe(tmp_path, _SCRIPT, name, mode, str(threads), *extra)


def _assert_same_bits(a, b):
    for key in a.files:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.slow  # 75 s: the full slow tier (README, "Tests")
def test_deterministic_mode_is_bit_identical_on_one_and_two_threads(tmp_path):
    one = _step(tmp_path, "one", "true", 1)
    two = _step(tmp_path, "two", "true", 2)
    assert int(one["eroded"]) > 20  # yarns broke: erosion and contact were both at work
    _assert_same_bits(one, two)
    # the same physics as the default mode, to the rounding of the sums: the projectile's
    # velocity within 0.5 % (the default mode's own run-to-run spread on two threads)
    default = _step(tmp_path, "default", "false", 2)
    v_det, v_def = one["projectile"][3:], default["projectile"][3:]
    assert np.linalg.norm(v_det - v_def) < 5e-3 * np.linalg.norm(v_def)


@pytest.mark.slow
@pytest.mark.parametrize("extra", [["projectile.shape=fsp", "projectile.caliber=.22"], ["projectile.rigid=true"],
                                   ["target.model=macro", "projectile.representation=analytic"]],
                         ids=["elastic_fsp", "rigid_sphere", "analytic_sphere"])
def test_deterministic_mode_for_every_projectile_kind(tmp_path, extra):
    _assert_same_bits(_step(tmp_path, "one", "true", 1, *extra), _step(tmp_path, "two", "true", 2, *extra))


def test_deterministic_needs_gather_assembly():
    from taichifab.config import load_config
    from taichifab.errors import ConfigError

    with pytest.raises(ConfigError, match="deterministic.*force_assembly"):
        load_config(None, ["solver.deterministic=true", "solver.force_assembly=scatter"])


def test_features_refuse_deterministic_scatter():
    from taichifab.features import Features

    with pytest.raises(ValueError, match="gather"):
        Features.of(deterministic=True, force_assembly="scatter")
