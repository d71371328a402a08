"""target.ply_gap_mm: the plies of every model move apart by the gap (0: touching, as stacked),
and a negative gap, plies starting inside each other, is refused naming the key."""

import numpy as np
import pytest

from taichifab.build import build
from taichifab.config import load_config
from taichifab.errors import ConfigError

SMALL = {
    "macro": ["target.size_mm=6", "target.element_size_mm=1.0", "target.clamp.kind=four_edges"],
    "meso": ["target.model=meso", "target.size_mm=3", "target.clamp.kind=four_edges"],
    "multiscale": ["target.model=multiscale", "target.size_mm=8", "target.multiscale.cross_width_mm=3",
                   "target.element_size_mm=1.0", "target.clamp.kind=four_edges"],
}


def _ply_z(model, gap_mm):
    mesh = build(load_config(None, SMALL[model] + ["target.plies=2", f"target.ply_gap_mm={gap_mm}"]).scene).mesh
    z = mesh.node_position[:, 2]
    return np.array([z[mesh.node_ply == k].mean() for k in (0, 1)])


@pytest.mark.parametrize("model", sorted(SMALL))
def test_the_gap_moves_the_second_ply_by_itself(model):
    touching, apart = _ply_z(model, 0.0), _ply_z(model, 0.25)
    assert apart[0] == pytest.approx(touching[0], abs=1e-12)
    assert apart[1] - touching[1] == pytest.approx(0.25e-3, rel=1e-9)


def test_plies_starting_inside_each_other_are_refused():
    with pytest.raises(ConfigError, match=r"target\.ply_gap_mm"):
        load_config(None, ["target.plies=2", "target.ply_gap_mm=-0.02"])
