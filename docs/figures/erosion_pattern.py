"""Which elements each failure criterion eroded, drawn on the reference mesh (docs/failure.md).

    python docs/figures/erosion_pattern.py OUT.png LABEL=RUN_DIR [LABEL=RUN_DIR ...] \
        --set KEY=VALUE ...

Each RUN_DIR holds a result.h5 of ``taichifab run configs/yu_single_ply.yaml`` with the same
mesh; the ``--set`` overrides rebuild that mesh (numpy only) to map each eroded element onto its
yarn, station and place across the width. Eroded elements are red, on the undeformed weave
(warp blue, weft orange; drawn over the yarn that crosses them); the title counts the stations touched and the whole sections broken.
"""

import argparse
import collections
from pathlib import Path

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from taichifab.config import load_config  # noqa: E402
from taichifab.simulator import plan  # noqa: E402

REPOSITORY = Path(__file__).resolve().parents[2]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("runs", nargs="+", metavar="LABEL=RUN_DIR")
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--zoom-mm", type=float, default=4.0)
    args = p.parse_args()
    mesh = plan(load_config(REPOSITORY / "configs" / "yu_single_ply.yaml", args.overrides).scene).mesh
    yarn = mesh.quad_yarn >= 0
    centre = mesh.node_position[mesh.quad_conn].mean(axis=1)[:, :2] * 1e3
    near = yarn & np.all(np.abs(centre) < args.zoom_mm + 0.5, axis=1)
    weft = mesh.quad_axis[:, 1] > 0.5
    across = int(mesh.quad_across[yarn].max()) + 1
    fig, axes = plt.subplots(1, len(args.runs), figsize=(5.2 * len(args.runs), 5.8), squeeze=False,
                             layout="constrained")
    for ax, spec in zip(axes[0], args.runs):
        label, folder = spec.split("=", 1)
        with h5py.File(Path(folder) / "result.h5") as h5:
            eroded = h5["damage/eroded_elements"][:]
            v_i, v_r = h5.attrs["impact_velocity_m_s"], h5.attrs["residual_velocity_m_s"]
        stations = collections.Counter(zip(mesh.quad_yarn[eroded], mesh.quad_station[eroded]))
        whole = sum(1 for count in stations.values() if count == across)
        gone = np.zeros(mesh.quad_count, bool)
        gone[eroded] = True
        shown = np.flatnonzero(near)
        shown = shown[np.argsort(gone[shown], kind="stable")]  # eroded last: on top of the yarn crossing them
        colours = np.where(weft[shown], "#fdd0a2", "#c6dbef").astype(object)
        colours[gone[shown]] = "#d62728"
        polys = mesh.node_position[mesh.quad_conn[shown]][:, :, :2] * 1e3
        ax.add_collection(PolyCollection(polys, facecolors=list(colours), edgecolors="white", linewidths=0.2))
        ax.set_xlim(-args.zoom_mm, args.zoom_mm)
        ax.set_ylim(-args.zoom_mm, args.zoom_mm)
        ax.set_aspect("equal")
        ax.set_xlabel("x, warp (mm)")
        ax.set_ylabel("y, weft (mm)")
        ax.set_title(f"{label}: {v_i:.0f} -> {v_r:.1f} m/s\n{len(eroded)} eroded elements at {len(stations)} "
                     f"stations, {whole} whole sections", fontsize=10)
    fig.suptitle("eroded elements (red) on the undeformed weave, seen from the impact side", fontsize=10)
    fig.savefig(args.out, dpi=130)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
