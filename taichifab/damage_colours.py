"""The colours of the damage views: the region colour of each damage mechanism and of elastic
warp, weft and membrane (render3d's pictures, render3d_figures' legends and plan views)."""

from __future__ import annotations

import numpy as np

from .damage import MECHANISMS

MECHANISM_COLOURS = {
    "broken_slipped": "#7b2d8e",  # local breakage with slippage
    "broken": "#d62728",
    "pulled_out": "#ff7f0e",
    "slipped": "#2ca02c",
    "damaged": "#8c564b",
}
"""Region colours of the damage mechanisms (damage.MECHANISMS); elastic yarns keep their
direction's colour (:data:`WARP_COLOUR`, :data:`WEFT_COLOUR`) so warp and weft stay apart."""

WARP_COLOUR, WEFT_COLOUR, MEMBRANE_COLOUR = "#9ecae1", "#fdd49e", "#c7c7c7"
PROJECTILE_COLOUR = (0.35, 0.35, 0.38)


def _rgb(hex_colour: str) -> tuple[float, float, float]:
    h = hex_colour.lstrip("#")
    return tuple(int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4))


def mechanism_quad_colours(mesh, mechanisms: dict) -> np.ndarray:
    """(E, 3) RGB in [0, 1] of each quad: its yarn's mechanism colour, or the warp / weft / membrane
    colour for elastic yarns and membrane elements. mechanisms: {ply: damage.PlyDamage}."""
    weft = mesh.quad_axis[:, 1] > 0.5
    colours = np.where(weft[:, None], _rgb(WEFT_COLOUR), _rgb(WARP_COLOUR)).astype(np.float32)
    if mesh.quad_yarn is None:
        colours[:] = _rgb(MEMBRANE_COLOUR)
        return colours
    colours[mesh.quad_yarn < 0] = _rgb(MEMBRANE_COLOUR)
    for k, ply in mechanisms.items():
        in_ply = np.flatnonzero((mesh.quad_ply == k) & (mesh.quad_yarn >= 0))
        if in_ply.size == 0:
            continue
        label = np.full(int(max(mesh.quad_yarn[in_ply].max(), ply.yarn_id.max(initial=0))) + 1,
                        MECHANISMS.index("elastic"))
        label[ply.yarn_id] = ply.mechanism
        yarn_label = label[mesh.quad_yarn[in_ply]]
        for name, colour in MECHANISM_COLOURS.items():
            colours[in_ply[yarn_label == MECHANISMS.index(name)]] = _rgb(colour)
    return colours
