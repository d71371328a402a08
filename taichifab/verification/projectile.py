"""Verification of the projectile solids: hexahedron patch test, bar wave speed, Hertz impact.

Small projectile-only models (no fabric, or a fixed wall) built with
:func:`taichifab.verification.harness.solid_model`; the cases are registered in
:data:`taichifab.verification.registry.CASES`.
"""

from __future__ import annotations

import math

import numpy as np

from .harness import solid_model

STEEL_E = 210e9  # Pa
STEEL_NU = 0.3
STEEL_RHO = 7850.0  # kg/m^3


def box_mesh(size, counts, origin=(0.0, 0.0, 0.0), jitter: float = 0.0, seed: int = 0):
    """Structured hexahedra of a box (sizes (3,) m, counts (3,)); interior nodes moved at random
    by up to ``jitter`` times the spacing (distorted elements for the patch test)."""
    from ..geometry.projectile_mesh import HexMesh

    axes = [np.linspace(0.0, s, n + 1) + o for s, n, o in zip(size, counts, origin)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    nx, ny, nz = counts
    idx = lambda i, j, k: (i * (ny + 1) + j) * (nz + 1) + k  # noqa: E731
    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"))
    hexes = np.column_stack([idx(i, j, k), idx(i + 1, j, k), idx(i + 1, j + 1, k), idx(i, j + 1, k),
                             idx(i, j, k + 1), idx(i + 1, j, k + 1), idx(i + 1, j + 1, k + 1), idx(i, j + 1, k + 1)])
    if jitter:
        spacing = np.array(size) / np.array(counts)
        lo, hi = np.array(origin), np.array(origin) + np.array(size)
        interior = np.all((nodes > lo + 1e-12) & (nodes < hi - 1e-12), axis=1)
        rng = np.random.default_rng(seed)
        nodes[interior] += jitter * spacing * rng.uniform(-1.0, 1.0, (int(interior.sum()), 3))
    return HexMesh(nodes, hexes.astype(np.int64))


def solid_projectile(mesh, density: float, rigid: bool, E: float = STEEL_E, nu: float = STEEL_NU,
                     formulation: str = "full"):
    """A SolidProjectile of a HexMesh as it stands (no posing); ``formulation`` of its elastic
    hexahedra: 'full' or 'one_point'."""
    from ..geometry.projectile import SolidProjectile

    mass, centre, inertia = mesh.mass_properties(density)
    r = mesh.nodes - centre
    return SolidProjectile(mesh=mesh, faces=mesh.boundary_faces(), density=density, mass=mass, centre=centre,
                           inertia=inertia, rigid=rigid, E=E, nu=nu, rotation=np.eye(3),
                           radius=float(np.max(np.hypot(r[:, 0], r[:, 1]))),
                           front_extent=float(r[:, 2].max()), rear_extent=float(-r[:, 2].min()),
                           formulation=formulation)


# --------------------------------------------------------------------------- patch test


def hex_patch_residual(arch: str = "cpu", precision: str = "f64", strain: float = 1e-3,
                       formulation: str = "full") -> dict:
    """Constant-strain patch test on distorted hexahedra (``formulation`` 'full' or 'one_point').

    A 3 x 3 x 3 block with its interior nodes moved by up to 25 % of the spacing gets the linear
    displacement u = A X (A a stretch plus a shear plus a rotation); the exact St Venant-Kirchhoff
    solution is homogeneous, so every interior node is in equilibrium and no hourglass mode is
    excited. Returns the largest interior force over the largest boundary force, and the
    hourglass energy over the strain energy.
    """
    from .. import backend
    from ..elements.hexahedron import hex_forces, hex_forces_full

    mesh = box_mesh((1e-3, 1e-3, 1e-3), (3, 3, 3), jitter=0.25)
    solid = solid_projectile(mesh, STEEL_RHO, rigid=False, formulation=formulation)
    model, state, _ = solid_model(solid, arch, precision)
    A = strain * np.array([[1.0, 0.4, -0.2], [0.1, -0.5, 0.3], [0.6, -0.2, 0.8]])
    backend.load(state.node_disp, mesh.nodes @ A.T)
    state.part_internal.fill(0.0)
    state.part_hourglass.fill(0.0)
    (hex_forces_full if formulation == "full" else hex_forces)(model, state, model.hexes, 1)
    f = state.node_force_int.to_numpy()
    x = mesh.nodes
    interior = np.all((x > 1e-9) & (x < 1e-3 - 1e-9), axis=1)
    internal = float(state.part_internal[model.projectile_part])
    return dict(force_ratio=float(np.abs(f[interior]).max() / np.abs(f[~interior]).max()),
                hourglass_ratio=float(state.part_hourglass[model.projectile_part]) / internal,
                internal_J=internal)


def case_hex_patch_test(arch: str):
    from .case import CaseResult

    full, one = hex_patch_residual(arch), hex_patch_residual(arch, formulation="one_point")
    worst = max(full["force_ratio"], one["force_ratio"], one["hourglass_ratio"], full["hourglass_ratio"])
    return CaseResult("hex_patch_test", 0.0, worst, 1e-9, "-",
                      "3x3x3 distorted hexahedra, linear displacement: interior force / boundary force "
                      f"{full['force_ratio']:.1e} fully integrated, {one['force_ratio']:.1e} one-point; "
                      f"one-point hourglass / strain energy {one['hourglass_ratio']:.1e}")


# --------------------------------------------------------------------------- bar wave speed


def bar_wave_speed(arch: str = "cpu", precision: str = "f64", length: float = 40e-3, side: float = 1e-3,
                   along: int = 80) -> dict:
    """Longitudinal wave speed (m/s) of a free-free steel bar from its first natural period.

    The bar (length / side = 40, 2 x 2 elements across) starts with the velocity of its first
    longitudinal mode, v = v0 cos(pi x / L); the end's velocity reverses every half period
    T = 2 L / c, so the zero crossings of the end velocity give c = 2 L / T. For wavelengths long
    against the section (2 L / side = 80) the 3-D bar speed is the 1-D sqrt(E / rho) (Love's
    lateral-inertia correction here is (nu pi r_g / L)^2 / 2, about 1e-5).
    """
    mesh = box_mesh((length, side, side), (along, 2, 2))
    solid = solid_projectile(mesh, STEEL_RHO, rigid=False)
    model, state, integrator = solid_model(solid, arch, precision)
    x = mesh.nodes[:, 0]
    v0 = 0.1  # m/s, linear range
    v = np.zeros((model.node_count, 3))
    v[:, 0] = v0 * np.cos(math.pi * x / length)
    state.set_node_velocity(v)
    end = np.flatnonzero(np.isclose(x, length))
    c0 = math.sqrt(STEEL_E / STEEL_RHO)
    period = 2.0 * length / c0
    times, speeds = [], []
    while float(state.time[None]) < 1.4 * period:
        integrator.step(want_energy=False)
        times.append(float(state.time[None]))
        speeds.append(float(state.node_vel.to_numpy()[end, 0].mean()))
    t, s = np.array(times), np.array(speeds)
    flips = np.flatnonzero(np.sign(s[1:]) != np.sign(s[:-1]))
    # linear interpolation of the crossings (the end velocity is ~ -cos, crossing at T/4, 3T/4, ...)
    crossings = [t[i] - s[i] * (t[i + 1] - t[i]) / (s[i + 1] - s[i]) for i in flips]
    if len(crossings) < 3:
        raise RuntimeError("bar_wave_speed: fewer than three zero crossings of the end velocity")
    measured_period = crossings[2] - crossings[0]  # T/4 ... 5T/4
    return dict(speed=2.0 * length / measured_period, expected=c0, steps=len(t))


def case_steel_bar_wave_speed(arch: str):
    from .case import CaseResult

    r = bar_wave_speed(arch)
    return CaseResult("steel_bar_wave_speed", r["expected"], r["speed"], 0.02, "m/s",
                      "1-D bar speed sqrt(E/rho), free-free steel bar 40 x 1 x 1 mm, 80 x 2 x 2 fully "
                      "integrated hexahedra, from the first longitudinal period")


# --------------------------------------------------------------------------- Hertz impact


def hertz_contact_time_closed_form(mass: float, radius: float, E: float, nu: float, speed: float) -> float:
    """Hertz contact duration (s) of an elastic sphere on a rigid wall (docs/verification.md, Contact):
    t_c = 2.87 (m^2 / (R E*^2 v))^(1/5), E* = E / (1 - nu^2)."""
    e_star = E / (1.0 - nu * nu)
    return 2.87 * (mass * mass / (radius * e_star * e_star * speed)) ** 0.2


def hertz_impact(arch: str = "cpu", precision: str = "f64", speed: float = 10.0, refine: int = 2,
                 time_step_safety: float = 0.3, penalty_scale: float = 0.5) -> dict:
    """Contact duration (s) of the elastic 5.56 mm, 0.692 g steel sphere on a fixed wall.

    The wall is a membrane with every node fixed (its segments are the rigid surface); the
    sphere (cubed-sphere hexahedra) flies at ``speed`` along +z. The contact lasts from the first
    to the last step with a contact force. The penalty spring (k = s m / dt^2 per node) adds its
    own compliance to Hertz's; a stiff spring (s = 0.5) and a small step (safety 0.3) keep it
    small against the sphere's, which is what this case checks.
    """
    from ..geometry.membrane import grid
    from ..geometry.mesh import BoundaryKind, FabricMesh
    from ..geometry.projectile_mesh import sphere_mesh
    from ..probes import solid_resultants

    diameter, mass = 5.56e-3, 0.692e-3
    sphere = sphere_mesh(diameter, n=4 * refine)
    density = mass / sphere.volume()
    wall_half = 0.1e-3
    gap = 0.02e-3
    sphere.nodes[:, 2] -= 0.5 * diameter + wall_half + gap  # sphere below the wall at z = 0
    nodes, conn = grid(3e-3, 3e-3, 0.25e-3)
    wall = FabricMesh(node_position=nodes, node_ply=np.zeros(len(nodes), np.int32),
                      node_boundary=np.full(len(nodes), BoundaryKind.FIXED, np.int8), quad_conn=conn,
                      quad_ply=np.zeros(len(conn), np.int32), quad_axis=np.tile([1.0, 0.0], (len(conn), 1)))
    solid = solid_projectile(sphere, density, rigid=False)
    model, state, integrator = solid_model(solid, arch, precision, wall=wall, penalty_scale=penalty_scale,
                                           time_step_safety=time_step_safety)
    state.set_solid_velocity(model, (0.0, 0.0, speed))
    state.set_projectile(solid.centre, (0.0, 0.0, speed))
    expected = hertz_contact_time_closed_form(mass, 0.5 * diameter, STEEL_E, STEEL_NU, speed)
    start = end = None
    while float(state.time[None]) < gap / speed + 3.0 * expected:
        integrator.forces(want_energy=True)
        solid_resultants(model, state)
        force = float(state.projectile_force_last[None][2])
        moving_away = float(state.projectile_vel[None][2]) < 0.0
        integrator.advance(want_energy=True)
        t = float(state.time[None])
        if force < 0.0:
            start = t if start is None else start
            end = t
        elif start is not None and moving_away and t - end > 0.1 * expected:
            break  # the sphere has left the wall (single steps without force during contact do not end it)
    rebound = float(state.projectile_vel[None][2])
    return dict(duration=(end - start) if start is not None else float("nan"), expected=expected,
                rebound=rebound, hexahedra=len(sphere.hexes), steps=int(state.step[None]))


def case_hertz_contact_time(arch: str):
    from .case import CaseResult

    r = hertz_impact(arch)
    return CaseResult("hertz_contact_time", r["expected"] * 1e6, r["duration"] * 1e6, 0.10, "us",
                      f"elastic 5.56 mm steel sphere at 10 m/s on a fixed wall, {r['hexahedra']} hexahedra, "
                      f"rebound {r['rebound']:.2f} m/s")
