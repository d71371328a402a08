"""Results on disk: result.h5 (its layout below and in the README, "Results file") and a ParaView file of the final state.

Every file is written under a temporary name and renamed when complete, so a killed run never
leaves a file that looks finished.

result.h5 layout (SI units, names carry units):
  attrs: impact_velocity_m_s, residual_velocity_m_s, perforated, outcome, decision_time_s,
         config_yaml, config_hash, taichifab_version, arch, precision, wall_time_s, steps,
         energy_balance_error, element_count, node_count, notes, max_overlap_ratio (the contact's
         largest depth / contact thickness), max_overlap_ratio_projectile (the same, of the
         projectile's pairs), hourglass_fraction (hourglass / internal energy at the
         internal energy's peak), projectile_hourglass_fraction (the projectile's own),
         contact_bound_steps (steps the contact's penetration bound shortened: timestep.py)
  /history/time_s (n,)
  /history/projectile/{position_m, velocity_m_s, contact_force_N} (n, 3)
  /history/energy/{ply_k, projectile}/{kinetic_J, internal_J, hourglass_J} (n,)
  /history/energy/{total_J, initial_J, hourglass_J, contact_J, friction_J, eroded_J,
                   external_work_J, balance_error} (n,)
  /history/impact_point/ply_k/displacement_m (n,) out-of-plane displacement on the shot line
  /history/back_face/max_node_deflection_m (n,) largest |u_z| of a live free node, /history/contact_nodes (all node-segment contacts since the previous sample),
  /history/projectile_contacts (those involving the projectile), /history/contact/max_overlap_ratio
  (the deepest contact pair since the previous sample, depth / contact thickness), /history/time_step_s
  /history/momentum/{ply_k, projectile}_kg_m_s (n, 3)
  /damage/eroded_elements (m,) element ids, /damage/failure_time_s (m,); /damage/ply_k attrs
  eroded_count and, for yarn-level plies, broken_yarns with the dataset broken_yarn_ids, and the
  damage mechanisms of each yarn at the end (damage.py, :func:`write_mechanisms`): yarn ids
  broken, pulled_out, slipped, damaged, elastic; per yarn yarn_id, mechanism, slip_m, draw_in_m,
  peak_failure_ratio, eroded_elements, broken_station, primary; their counts as attributes;
  /damage/ply_k/at_perforation the same at the sample the ply was perforated (attrs time_s)
  /final/{node_reference_m, node_displacement_m, node_alive, node_ply, node_boundary,
          quad_connectivity, quad_ply, quad_alive}
  /final/projectile/{node_reference_m, node_displacement_m, hexahedra} for a meshed projectile
  /peak_deflection/node_displacement_m (attrs time_s): the fabric when the last ply's shot-line
    deflection peaked, up to the first erosion (the back-face shape at its largest)
  /damage/ply_k attrs perforation_time_s (NaN: not perforated); root attr perforation_time_per_ply_s
  /profiles/t_NN (attrs time_s): {warp, weft}_position_m__uz_m (n, 2), the last ply's cross-sections
    through the impact point at output.profile_times_us
  attrs projectile (label), projectile_kind (analytic_rigid, mesh_rigid, mesh_elastic), fabric (its name)
  root attrs energy_per_ply_J (plies,), eroded_energy_J, friction_energy_J: at the last sample
  /model attrs: material_* (the ply material, SI) and feature_* (the feature record)
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path

import h5py
import numpy as np

from . import __version__


def prepare_out_dir(path: str | Path, key: str = "--out") -> Path:
    """Make the output folder ``path`` before a run starts, so that a folder that cannot be
    written is the documented error (errors.ConfigError naming ``key``) before the run, not a
    traceback after it."""
    import tempfile

    from .errors import ConfigError

    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError([(key, f"{out} exists and is not a folder")])
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write_check_"):
            pass
    except OSError as err:
        raise ConfigError([(key, f"cannot write to {out}: {err.strerror or err}")]) from None
    return out


def _atomic_target(path: Path) -> Path:
    return path.with_name(f".{path.name}.partial")


def write_result(out_dir: str | Path, result) -> Path:
    """Write ``out_dir/result.h5`` for a :class:`simulator.RunResult`; returns its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "result.h5"
    tmp = _atomic_target(path)
    s = result.summary
    with h5py.File(tmp, "w") as h5:
        a = h5.attrs
        a["impact_velocity_m_s"] = s["impact_velocity_m_s"]
        a["residual_velocity_m_s"] = s["residual_velocity_m_s"]
        a["perforated"] = bool(s["perforated"])
        a["outcome"] = s["outcome"]
        a["decision_time_s"] = s["decision_time_s"]
        a["config_yaml"] = result.loaded.canonical_yaml
        a["config_hash"] = result.loaded.config_hash
        a["taichifab_version"] = __version__
        a["arch"] = s["arch"]
        a["precision"] = s["precision"]
        a["wall_time_s"] = s["wall_time_s"]
        a["steps"] = s["steps"]
        a["energy_balance_error"] = s["energy_balance_error"]
        a["element_count"] = s["element_count"]
        a["node_count"] = s["node_count"]
        a["projectile"] = s.get("projectile", "")
        a["fabric"] = result.loaded.scene.target.fabric.name
        a["projectile_mass_kg"] = s.get("projectile_mass_kg", float("nan"))
        a["energy_per_ply_J"] = np.asarray(s.get("energy_per_ply_J", []), dtype=float)
        a["eroded_energy_J"] = s.get("eroded_energy_J", float("nan"))
        a["friction_energy_J"] = s.get("friction_energy_J", float("nan"))
        a["projectile_kind"] = s.get("projectile_kind", "")
        a["max_deflection_m"] = s["max_deflection_m"]
        a["max_overlap_ratio"] = s.get("max_overlap_ratio", 0.0)
        a["max_overlap_ratio_projectile"] = s.get("max_overlap_ratio_projectile", 0.0)
        a["hourglass_fraction"] = s.get("hourglass_fraction", 0.0)
        a["projectile_hourglass_fraction"] = s.get("projectile_hourglass_fraction", 0.0)
        a["contact_bound_steps"] = s.get("contact_bound_steps", 0)
        a["notes"] = json.dumps(result.notes)
        if s.get("free_debris_removed") is not None:
            a["free_debris_removed"] = json.dumps(s["free_debris_removed"])
        hist = h5.create_group("history")
        for name, values in result.history.items():
            hist.create_dataset(name, data=np.asarray(values))
        dmg = h5.create_group("damage")
        dmg.create_dataset("eroded_elements", data=result.final["eroded_elements"])
        dmg.create_dataset("failure_time_s", data=result.final["failure_time_s"])
        for k, count in enumerate(s["eroded_per_ply"]):
            ply = dmg.create_group(f"ply_{k + 1}")
            ply.attrs["eroded_count"] = count
            if result.final.get("broken_yarns"):
                ids = np.asarray(result.final["broken_yarns"][k], dtype=np.int32)
                ply.create_dataset("broken_yarn_ids", data=ids)
                ply.attrs["broken_yarns"] = len(ids)
        for k, ply_damage in result.final.get("mechanisms", {}).items():
            write_mechanisms(dmg.require_group(f"ply_{k + 1}"), ply_damage)
        for k, (t, ply_damage) in result.final.get("mechanisms_at_perforation", {}).items():
            at = dmg.require_group(f"ply_{k + 1}").create_group("at_perforation")
            at.attrs["time_s"] = t
            write_mechanisms(at, ply_damage)
        a["perforation_time_per_ply_s"] = np.asarray(s.get("perforation_time_per_ply_s", []), dtype=float)
        for k, t in enumerate(s.get("perforation_time_per_ply_s", [])):
            dmg[f"ply_{k + 1}"].attrs["perforation_time_s"] = t
        if result.final.get("profiles"):
            prof = h5.create_group("profiles")
            prof.attrs["ply"] = int(result.final["node_ply"].max()) + 1
            for i, (t, p) in enumerate(result.final["profiles"]):
                g = prof.create_group(f"t_{i:02d}")
                g.attrs["time_s"] = t
                for name, values in p.items():
                    g.create_dataset(f"{name}_position_m__uz_m", data=values)
        if result.final.get("peak_deflection"):
            peak = h5.create_group("peak_deflection")
            peak.attrs["time_s"] = result.final["peak_deflection"]["time_s"]
            peak.create_dataset("node_displacement_m", data=result.final["peak_deflection"]["node_displacement_m"],
                                compression="gzip", compression_opts=4)
        fin = h5.create_group("final")
        for name in ("node_reference_m", "node_displacement_m", "node_alive", "node_ply", "node_boundary",
                     "quad_connectivity", "quad_ply", "quad_alive"):
            fin.create_dataset(name, data=result.final[name], compression="gzip", compression_opts=4)
        for name in ("projectile/node_reference_m", "projectile/node_displacement_m", "projectile/hexahedra"):
            if name in result.final:
                fin.create_dataset(name, data=result.final[name], compression="gzip", compression_opts=4)
        if result.setup.strength is not None:
            write_strength_draws(h5.create_group("strength"), result.setup.strength)
        mdl = h5.create_group("model")
        for key, value in asdict(result.setup.material).items():
            mdl.attrs[f"material_{key}"] = "none" if value is None else value
        for key, value in asdict(result.setup.features).items():
            mdl.attrs[f"feature_{key}"] = str(value)
    os.replace(tmp, path)
    return path


def write_strength_draws(group, draws) -> None:
    """The stochastic yarn strengths (strength_statistics.StrengthDraws) into an h5 group: each
    quad's strength factor (``quad_factor``, -), each station's (``station_factor``), its length
    (``station_length_m``), its ply, yarn and index (``station_key``) and its quads (CSR:
    ``station_quads``, ``station_start``); the distribution, modulus, gauge length (m) and seed as
    attributes."""
    group.attrs["distribution"] = "weibull"
    group.attrs["modulus"] = draws.modulus
    group.attrs["gauge_length_m"] = draws.gauge_length
    group.attrs["seed"] = draws.seed
    group.create_dataset("quad_factor", data=draws.quad_factor, compression="gzip", compression_opts=4)
    group.create_dataset("station_factor", data=draws.station_factor, compression="gzip", compression_opts=4)
    group.create_dataset("station_length_m", data=draws.station_length, compression="gzip", compression_opts=4)
    group.create_dataset("station_key", data=draws.station_key.astype(np.int32), compression="gzip",
                         compression_opts=4)
    group.create_dataset("station_quads", data=draws.station_quads, compression="gzip", compression_opts=4)
    group.create_dataset("station_start", data=draws.station_start, compression="gzip", compression_opts=4)


def write_mechanisms(group, ply_damage) -> None:
    """One ply's damage.PlyDamage into an h5 group: the yarn ids of each mechanism (``broken``,
    ``pulled_out``, ``slipped``, ``damaged`` flags; ``elastic`` the yarns with none of them), each
    yarn's region label (``mechanism``, an index into the attribute ``mechanisms``), its largest
    crossover slip and end draw-in (m), peak failure ratio, eroded elements, first station cut
    through (-1: none), whether it is primary (under the footprint); the counts as attributes."""
    from .damage import MECHANISMS

    d = ply_damage
    for name, flag in (("broken", d.broken), ("pulled_out", d.pulled_out), ("slipped", d.slipped),
                       ("damaged", d.damaged), ("elastic", d.mechanism == MECHANISMS.index("elastic"))):
        group.create_dataset(name, data=d.yarn_id[flag].astype(np.int32))
    for name, values in (("yarn_id", d.yarn_id), ("mechanism", d.mechanism), ("slip_m", d.slip_m),
                         ("draw_in_m", d.draw_in_m), ("peak_failure_ratio", d.peak_failure_ratio),
                         ("eroded_elements", d.eroded), ("broken_station", d.broken_station),
                         ("primary", d.primary.astype(np.int8))):
        group.create_dataset(name, data=values)
    group.attrs["mechanisms"] = json.dumps(list(MECHANISMS))
    group.attrs["pitch_m"] = d.pitch
    for key, value in d.counts().items():
        group.attrs[key] = value


def write_vtu(out_dir: str | Path, result) -> Path:
    """The deformed final state as ``final.vtu`` (meshio) for ParaView; a meshed projectile as
    ``projectile_final.vtu`` beside it."""
    import meshio

    out = Path(out_dir)
    path = out / "final.vtu"
    tmp = out / ".final.partial.vtu"
    f = result.final
    points = f["node_reference_m"] + f["node_displacement_m"]
    mesh = meshio.Mesh(
        points=points,
        cells=[("quad", f["quad_connectivity"])],
        point_data={"displacement_m": f["node_displacement_m"], "ply": f["node_ply"].astype(np.int32)},
        cell_data={"alive": [f["quad_alive"].astype(np.int32)], "ply": [f["quad_ply"].astype(np.int32)]},
    )
    meshio.write(tmp, mesh, file_format="vtu")
    os.replace(tmp, path)
    if "projectile/hexahedra" in f:
        u = f["projectile/node_displacement_m"]
        solid = meshio.Mesh(points=f["projectile/node_reference_m"] + u,
                            cells=[("hexahedron", f["projectile/hexahedra"])], point_data={"displacement_m": u})
        tmp_solid = out / ".projectile_final.partial.vtu"
        meshio.write(tmp_solid, solid, file_format="vtu")
        os.replace(tmp_solid, out / "projectile_final.vtu")
    return path


def read_summary(path: str | Path) -> dict:
    """Root attributes of a result file as a dict (for scripts and tests)."""
    with h5py.File(path, "r") as h5:
        return {k: (v.item() if hasattr(v, "item") else v) for k, v in h5.attrs.items()}


class MeshSeries:
    """A VTU time series with a ParaView .pvd index, rewritten after every frame so a killed run
    still leaves a readable series: ``frames/frame_NNNN.vtu`` and ``series.pvd`` in ``out_dir``."""

    def __init__(self, out_dir: str | Path, mesh):
        self.out = Path(out_dir)
        (self.out / "frames").mkdir(parents=True, exist_ok=True)
        self.mesh = mesh
        self.entries: list[tuple[float, str]] = []

    def add(self, time_s: float, displacement: np.ndarray, quad_alive: np.ndarray) -> None:
        import meshio

        name = f"frames/frame_{len(self.entries):04d}.vtu"
        tmp = self.out / f"frames/.partial_{len(self.entries):04d}.vtu"
        m = self.mesh
        meshio.write(tmp, meshio.Mesh(
            points=m.node_position + displacement, cells=[("quad", m.quad_conn)],
            point_data={"displacement_m": displacement},
            cell_data={"alive": [quad_alive.astype(np.int32)], "ply": [m.quad_ply.astype(np.int32)]}),
            file_format="vtu")
        os.replace(tmp, self.out / name)
        self.entries.append((float(time_s), name))
        rows = "\n".join(f'    <DataSet timestep="{t:.9e}" part="0" file="{f}"/>' for t, f in self.entries)
        text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                f"{rows}\n  </Collection>\n</VTKFile>\n")
        tmp_index = self.out / ".series.pvd.partial"
        tmp_index.write_text(text)
        os.replace(tmp_index, self.out / "series.pvd")


class XdmfSeries:
    """The frames as one XDMF + HDF5 time series, ``series.xdmf`` beside ``series.h5`` in
    ``out_dir``: node displacement (m) as point data, erosion flag and ply as cell data. Written
    with meshio's TimeSeriesWriter at ``close()``, from inside a temporary folder (the writer puts
    its .h5 in the working directory and writes the index only when closed), then both files
    moved into place: a series that is there is complete."""

    def __init__(self, out_dir: str | Path, mesh):
        self.out = Path(out_dir)
        self.mesh = mesh
        self.frames: list = []

    def add(self, time_s: float, displacement: np.ndarray, quad_alive: np.ndarray) -> None:
        self.frames.append((float(time_s), displacement, quad_alive))

    def close(self) -> Path | None:
        """Write the series; returns the .xdmf path (None without frames)."""
        import shutil

        import meshio

        if not self.frames:
            return None
        tmp = self.out / ".xdmf.partial"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        here = os.getcwd()
        m = self.mesh
        try:
            os.chdir(tmp)
            with meshio.xdmf.TimeSeriesWriter("series.xdmf") as writer:
                writer.write_points_cells(m.node_position, [("quad", m.quad_conn)])
                for t, disp, alive in self.frames:
                    writer.write_data(t, point_data={"displacement_m": disp},
                                      cell_data={"alive": [alive.astype(np.int32)], "ply": [m.quad_ply.astype(np.int32)]})
        finally:
            os.chdir(here)
        os.replace(tmp / "series.h5", self.out / "series.h5")
        os.replace(tmp / "series.xdmf", self.out / "series.xdmf")
        shutil.rmtree(tmp, ignore_errors=True)
        return self.out / "series.xdmf"

