"""A run's frames as an LS-DYNA d3plot family (output.d3plot), written with lasso-python's D3plot.

The d3plot holds the model the keyword deck of the same scene holds (interop/deck.py: the same
node order, fabric then projectile; shells and their parts, "ply k yarns" / "ply k membrane";
the projectile's hexahedra) in the deck's units (mm, ms, GPa), and one state per frame
(recorder.Frame): the node positions, each shell's erosion flag (deleted elements vanish in
LS-PrePost), the failure measure each shell's criterion reads as shell history variable 1 (GPa
for a stress criterion, - for a strain one), the projectile. An analytic projectile is drawn as
its meshed body (interop/deck.meshed_projectile) moved with its centre, without its rotation.
Frames are kept in memory and the family is written at the end of the run into ``d3plot/``
through a temporary folder renamed when complete, so a ``d3plot/`` that is there is whole.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ..errors import TaichifabError
from .conventions import GPA, MM, MS


class D3plotSeries:
    """Collects frames (``add(frame)``) and writes ``out_dir/d3plot/d3plot*`` on ``close()``.

    loaded, built: the scene (config.loader.LoadedScene) and its build.BuiltScene."""

    def __init__(self, out_dir: str | Path, loaded, built):
        try:
            import lasso.dyna  # noqa: F401
        except ImportError as exc:
            raise TaichifabError("output.d3plot writes with lasso-python: pip install 'taichifab[lsdyna]' "
                                 f"({exc})") from None
        from .deck import deck_parts, meshed_projectile

        self.out = Path(out_dir)
        self.built = built
        self.body = meshed_projectile(loaded, built)
        self.meshed = built.projectile_record.meshed
        self.parts = deck_parts(built)
        self.frames: list = []

    def add(self, frame) -> None:
        self.frames.append(frame)

    def arrays(self) -> dict:
        """The D3plot arrays by lasso ArrayType name (deck units)."""
        mesh, body = self.built.mesh, self.body
        n_fabric = mesh.node_count
        x0 = np.vstack([mesh.node_position, body.mesh.nodes])
        part_index = np.zeros(mesh.quad_count, np.int32)
        for k, p in enumerate(self.parts):
            part_index[p.quads] = k
        positions, alive, measure, times = [], [], [], []
        start = np.asarray(self.built.projectile_start, float)
        stress_like = np.array([mat.strength is not None and mat.failure != "fibre_strain"
                                for mat in self.built.materials])[self.built.quad_material]
        for f in self.frames:
            if self.meshed and f.solid_displacement is not None:
                solid = body.mesh.nodes + f.solid_displacement
            else:
                solid = body.mesh.nodes + (np.asarray(f.projectile_centre, float) - start)
            positions.append(np.vstack([mesh.node_position + f.displacement, solid]) * MM)
            alive.append(f.quad_alive.astype(np.float32))
            m = f.failure_measure if f.failure_measure is not None else np.zeros(mesh.quad_count, np.float32)
            measure.append(np.where(stress_like, m * GPA, m).astype(np.float32))
            times.append(f.time_s * MS)
        n_solid = len(body.mesh.hexes)
        return dict(
            node_coordinates=(x0 * MM).astype(np.float32),
            node_ids=np.arange(1, len(x0) + 1, dtype=np.int32),
            element_shell_node_indexes=mesh.quad_conn.astype(np.int32),
            element_shell_part_indexes=part_index,
            element_shell_ids=np.arange(1, mesh.quad_count + 1, dtype=np.int32),
            element_solid_node_indexes=(body.mesh.hexes + n_fabric).astype(np.int32),
            element_solid_part_indexes=np.full(n_solid, len(self.parts) - 1, np.int32),
            element_solid_ids=np.arange(mesh.quad_count + 1, mesh.quad_count + n_solid + 1, dtype=np.int32),
            part_ids=np.array([p.pid for p in self.parts], np.int32),
            part_titles=np.array([p.title.encode() for p in self.parts]),
            part_titles_ids=np.array([p.pid for p in self.parts], np.int32),
            global_timesteps=np.array(times, np.float32),
            node_displacement=np.array(positions, np.float32),
            element_shell_is_alive=np.array(alive, np.float32),
            element_shell_history_vars=np.array(measure, np.float32)[:, :, None, None],
        )

    def close(self) -> Path | None:
        """Write the family; returns ``out_dir/d3plot`` (None without frames)."""
        if not self.frames:
            return None
        from lasso.dyna import ArrayType, D3plot

        plot = D3plot()
        for name, value in self.arrays().items():
            plot.arrays[getattr(ArrayType, name)] = value
        final = self.out / "d3plot"
        tmp = self.out / ".d3plot.partial"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        plot.write_d3plot(str(tmp / "d3plot"))
        shutil.rmtree(final, ignore_errors=True)
        tmp.rename(final)
        return final
