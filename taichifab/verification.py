"""Verification cases: closed-form answers on small models (shared/reference/checks.md).

``taichifab verify`` runs them and prints a table like an FE code's verification manual. Each case
returns the expected and measured value; the tolerance is the case's, not loosened to pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass
class CaseResult:
    name: str
    expected: float
    measured: float
    tolerance: float
    unit: str = ""
    note: str = ""

    @property
    def rel_error(self) -> float:
        return abs(self.measured - self.expected) / abs(self.expected) if self.expected else abs(self.measured)

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.measured)) and self.rel_error <= self.tolerance


@dataclass
class Report:
    cases: list[CaseResult]

    @property
    def all_passed(self) -> bool:
        return all(c.passed for c in self.cases)

    def table(self) -> str:
        head = f"{'case':34s} {'expected':>12s} {'measured':>12s} {'rel.err':>9s} {'tol':>7s}  pass  unit"
        rows = [head, "-" * len(head)]
        for c in self.cases:
            rows.append(f"{c.name:34s} {c.expected:12.5g} {c.measured:12.5g} {c.rel_error:9.2e} "
                        f"{c.tolerance:7.3g}  {'yes ' if c.passed else 'NO  '}  {c.unit}"
                        + (f"  ({c.note})" if c.note else ""))
        rows.append(f"{sum(c.passed for c in self.cases)} passed, {sum(not c.passed for c in self.cases)} failed")
        return "\n".join(rows)

    def as_json(self) -> dict:
        return {"cases": [dict(name=c.name, expected=c.expected, measured=c.measured, rel_error=c.rel_error,
                               tolerance=c.tolerance, passed=c.passed, unit=c.unit, note=c.note)
                          for c in self.cases]}


def _default_fabric():
    from .config import load_config

    return load_config().scene.target.fabric


# --------------------------------------------------------------------------- wave speed


def measure_strip_wave_speed(membrane, arch: str = "cpu", precision: str = "f64", length: float = 0.06,
                             element_size: float = 0.25e-3, v0: float = 1.0) -> float:
    """Speed (m/s) of a longitudinal step wave in a one-element-wide strip of ``membrane``.

    The x = 0 end moves at v0 along x; the arrival time of v0/2 at two stations (1/4 and 3/4 of
    the length) gives the speed, free of the start-up transient.
    """
    from . import backend
    from .features import Features
    from .geometry.membrane import strip
    from .geometry.mesh import BoundaryKind

    backend.init(arch, precision)
    from .integrator import Integrator
    from .model import build_model
    from .state import State

    mesh = strip(length, element_size)
    x = mesh.node_position[:, 0]
    end = np.isclose(x, 0.0)
    mesh.node_boundary[end] = BoundaryKind.PRESCRIBED
    mesh.node_prescribed_velocity[end] = [v0, 0.0, 0.0]
    features = Features(has_erosion=False, has_contact=False, has_friction=False, has_prescribed=True,
                        projectile_kind="none", analytic_shape=None, element_kinds=("membrane_quad",),
                        force_assembly="gather", fixed_time_step=False, precision=precision)
    model = build_model(mesh, [membrane], features, hourglass_coefficient=0.05)
    state = State(model)
    stations = [0.25 * length, 0.75 * length]
    ids = [int(np.flatnonzero(np.isclose(x, s, atol=0.5 * element_size))[0]) for s in stations]
    integ = Integrator(model, state)
    arrival = [math.nan, math.nan]
    prev = [(0.0, 0.0), (0.0, 0.0)]
    t_end = 0.95 * length / membrane.wave_speed
    while float(state.time[None]) < t_end and any(math.isnan(a) for a in arrival):
        t = float(state.time[None])
        for k, i_n in enumerate(ids):
            v = float(state.node_vel[i_n][0])
            if math.isnan(arrival[k]) and v >= 0.5 * v0:
                t0, v_prev = prev[k]
                arrival[k] = t0 + (t - t0) * (0.5 * v0 - v_prev) / (v - v_prev)
            prev[k] = (t, v)
        integ.step()
    return (stations[1] - stations[0]) / (arrival[1] - arrival[0])


def case_membrane_wave_speed(arch: str) -> CaseResult:
    from .homogenise import resolve_membrane

    mem = resolve_membrane(_default_fabric(), "seed")
    c = measure_strip_wave_speed(mem, arch)
    return CaseResult("membrane_wave_speed", math.sqrt(mem.E11 / mem.density), c, 0.02, "m/s",
                      "seed membrane, sqrt(E11/rho)")


def case_membrane_wave_speed_matched(arch: str) -> CaseResult:
    from .homogenise import resolve_membrane

    mem = resolve_membrane(_default_fabric(), "matched")
    c = measure_strip_wave_speed(mem, arch)
    return CaseResult("membrane_wave_speed_matched", math.sqrt(mem.E11 / mem.density), c, 0.02, "m/s",
                      "matched membrane; Roylance c/sqrt(2) = 5420 m/s for comparison")


# --------------------------------------------------------------------------- mass


def case_areal_density(arch: str) -> CaseResult:
    """Mass per area of the built macro ply (lumped masses / meshed area) vs the fabric's."""
    from .geometry.membrane import square_ply
    from .homogenise import resolve_membrane

    fabric = _default_fabric()
    mem = resolve_membrane(fabric, "matched")
    mesh = square_ply(0.02, 0.5e-3, "four_edges", None)
    from .elements.quad_reference import lumped_mass, quad_reference

    ref = quad_reference(mesh.node_position, mesh.quad_conn, mesh.quad_axis)
    mass = lumped_mass(mesh.node_count, mesh.quad_conn, mem.density * mem.thickness * ref.area).sum()
    measured = mass / ref.area.sum() * 1e3
    return CaseResult("areal_density", fabric.areal_density_g_m2, measured, 0.02, "g/m^2",
                      "matched macro ply, mass from the yarns' denier and crimp")


# --------------------------------------------------------------------------- energy


def energy_conservation_overrides() -> list[str]:
    """The elastic impact of the energy_conservation case: no friction, no failure."""
    return ["target.size_mm=20", "target.element_size_mm=0.5", "target.clamp.kind=four_edges",
            "target.fabric.yarn_material.strength_GPa=null", "contact.friction=0",
            "projectile.velocity_m_s=100", "solver.end_time_us=200", "solver.precision=f64",
            "output.images=false"]


def case_energy_conservation(arch: str) -> CaseResult:
    from . import simulator
    from .config import load_config

    loaded = load_config(None, energy_conservation_overrides() + [f"solver.arch={arch}"])
    result = simulator.run(loaded, progress=False)
    drift = result.summary["energy_balance_error"]
    return CaseResult("energy_conservation", 0.0, drift, 0.01, "fraction of initial energy",
                      f"sphere 100 m/s on a clamped square, {result.summary['outcome']}; "
                      "measured = max |E(t) - E0| / E0")


CASES: dict[str, Callable[[str], CaseResult]] = {
    "membrane_wave_speed": case_membrane_wave_speed,
    "membrane_wave_speed_matched": case_membrane_wave_speed_matched,
    "areal_density": case_areal_density,
    "energy_conservation": case_energy_conservation,
}


def run_cases(arch: str = "cpu", only: list[str] | None = None) -> Report:
    from .errors import ConfigError

    names = list(CASES) if not only else only
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ConfigError([("--case", f"unknown case(s) {unknown}; allowed: {', '.join(CASES)}")])
    return Report([CASES[n](arch) for n in names])


