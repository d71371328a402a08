"""Verification of the masses the solver integrates: the meshed projectiles and the macro ply.

Projectile mass (``projectile_mass_<shape>_<caliber>``). The projectile block of a scene is meshed
and placed exactly as the simulator does it (:func:`taichifab.geometry.projectile.place_meshed_projectile`,
density set for ``projectile.mass_g``), then built into a Taichi model twice: elastic (the lumped
nodal masses ``model.node_mass`` of the hexahedra, V_e rho / 8 per corner) and rigid (the 6-DOF
body's ``rigid_body.mass``). Both are compared with rho V_closed, rho the density the mesh was
given and V_closed the volume of the shape from its closed-form geometry, with the shape's
parameters (diameter, length, fillet, cone angle, bevel, land) captured from the arguments the
simulator passes to the mesh generator (so the geometry is shared, the volume is not):

  sphere       V = 4/3 pi r^3
  rcc          V = pi r^2 L - 2 * 2 pi (r - c) A,  A = f^2 (1 - pi/4),  c = f (10 - 3 pi) / (12 - 3 pi)
               (Pappus's second centroid theorem, V = 2 pi r_c A, for each edge fillet of radius f:
               the spandrel of area A between the square corner and the quarter circle, its
               centroid c from the corner's edges from the first moment f^3/2 - (pi f^2/4)(f - 4f/(3 pi))
               with the quarter disc's centroid 4f/(3 pi) from its straight edges: Beer & Johnston,
               Vector Mechanics for Engineers: Statics, 9th ed. 2010, Fig. 5.8A; Pappus-Guldinus:
               ibid. sec. 5.7)
  conical      V = pi r^2 (L - h) + pi r^2 h / 3,   h = r / tan(half angle)  (cylinder + cone)
  spherical    V = pi r^2 (L - r) + 2/3 pi r^3                           (cylinder + hemisphere)
  fsp          V = pi r^2 L - W,  the two chisel bevels z = L - s (|x| - a) for |x| > a (a = land/2,
               s = tan(bevel)) remove
               W = 2 s int_a^r (x - a) 2 sqrt(r^2 - x^2) dx
                 = 2 s [ 2/3 (r^2 - a^2)^(3/2) - a (pi r^2 / 2 - a sqrt(r^2 - a^2) - r^2 asin(a / r)) ]
               (elementary integrals: int x sqrt(r^2 - x^2) dx = -(r^2 - x^2)^(3/2) / 3,
               int sqrt(r^2 - x^2) dx = (x sqrt(r^2 - x^2) + r^2 asin(x / r)) / 2, any table of integrals).

The mesh's nodes lie on the exact surface and every shape is convex, so the faceted (trilinear)
body lies inside the true one: the mesh volume is short of V_closed by O(h^2) (O(h^1.5) where the
profile meets the side at a right angle: the fillets and the hemisphere's rim). The density is set
so the mesh has mass_g, so rho V_closed exceeds the solver's mass by that deficit.

Inertia (``projectile_inertia_sphere``, ``projectile_inertia_rcc_.22``): the rigid body's inertia
tensor as the solver holds it (the inverse of ``rigid_body.inertia_inv``), axial I_zz and
transverse I_xx, I_yy, against rho times the closed-form moments of the exact shape:
  sphere   I = 2/5 m r^2 (Beer & Johnston, Vector Mechanics for Engineers, 9th ed. 2010, the table
           of mass moments of inertia of common shapes, Fig. 9.28)
  rcc      solid of revolution with z in [d(q), L - d(q)] at radius q, d the fillet's drop
           (0 for q < r - f, f - sqrt(f^2 - (q - r + f)^2) beyond):
           I_zz / rho = int 2 pi q^3 H dq,  I_xx / rho = int 2 pi q (q^2 / 2 H + H^3 / 12) dq,
           H = L - 2 d (the thin-disc moments q^2/2 and H^2/12 per unit mass, summed over rings);
           exact in closed form on q < r - f, and by Gauss-Legendre quadrature in the angle theta
           of q = r - f + f sin(theta) on the fillet, where the integrand is a smooth trigonometric
           polynomial (64 points: converged to round-off; the volume by the same quadrature
           agrees with Pappus's to 1e-15, tests/test_mass.py).

Macro ply (``areal_density_macro``): the default scene's clamped circular aperture (50.8 mm) as
the solver builds it, once as the matched macro membrane (mass per area from the yarns' denier,
density and the crimp factor of the nominal crimp z = t/2 cos(pi x / s), homogenise.py) and
once as the yarn-level ply (geometry/weave.py plain_weave: the yarns' fibre area on the generated
crimped yarns, whose amplitude is raised for zero overlap). Measured: the lumped mass of the
free nodes (those on the disc) of the macro model; expected: the same of the meso model.

Yarn-level ply (``areal_density``): the mass per area of the generated plain weave against the
fabric's specification (docs/verification.md, section 2, mass).
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np

from .case import CaseResult, ReferenceKind
from .harness import _default_fabric

# the eight standard projectiles (name -> config overrides of the projectile block)
PROJECTILES = {
    "sphere": ["projectile.shape=sphere", "projectile.diameter_mm=5.56", "projectile.mass_g=0.692"],
    "fsp_.22": ["projectile.shape=fsp", "projectile.caliber=.22", "projectile.mass_g=1.1"],
    "rcc_.22": ["projectile.shape=rcc", "projectile.caliber=.22", "projectile.mass_g=1.1"],
    "rcc_.30": ["projectile.shape=rcc", "projectile.caliber=.30", "projectile.mass_g=1.1"],
    "conical_.22": ["projectile.shape=conical", "projectile.caliber=.22", "projectile.mass_g=1.1"],
    "conical_.30": ["projectile.shape=conical", "projectile.caliber=.30", "projectile.mass_g=1.1"],
    "spherical_.22": ["projectile.shape=spherical", "projectile.caliber=.22", "projectile.mass_g=1.1"],
    "spherical_.30": ["projectile.shape=spherical", "projectile.caliber=.30", "projectile.mass_g=1.1"],
}

# Tolerance of the mass and inertia cases at mesh_refinement 1 (the solver's default, 300-800
# hexahedra). The faceted mesh is inscribed in the convex shape: its section alone, the butterfly
# disc's 16-gon, is 2.8 % short of the circle (section_polygon_deficit), and the axial profile's
# chords add a deficit of the same order. The moments weigh a rim deficit by q^2 (5/3 of the
# volume deficit for a sphere, 2 for a cylinder's axial moment), hence twice the tolerance. The
# convergence study over mesh_refinement 1, 2, 3 (docs/verification.md, section 2a) shows the
# deficits falling as h^2 (h^1.5 at right-angled rims) to the closed form.
MASS_TOLERANCE = 0.05
INERTIA_TOLERANCE = 2.0 * MASS_TOLERANCE

GENERATORS = ("sphere_mesh", "fsp_mesh", "rcc_mesh", "conical_mesh", "spherical_mesh")


# --------------------------------------------------------------------------- closed forms


def sphere_volume(r: float) -> float:
    """Volume of a sphere of radius r (m), m^3."""
    return 4.0 / 3.0 * math.pi * r**3


def rcc_volume(r: float, length: float, fillet: float) -> float:
    """Volume (m^3) of a cylinder (radius r, length L, m) with both end edges filleted (radius f):
    Pappus's theorem for the two spandrels removed (module docstring)."""
    f = fillet
    area = f * f * (1.0 - math.pi / 4.0)
    c = f * (10.0 - 3.0 * math.pi) / (12.0 - 3.0 * math.pi)
    return math.pi * r * r * length - 2.0 * 2.0 * math.pi * (r - c) * area


def conical_volume(r: float, length: float, half_angle_deg: float) -> float:
    """Cylinder plus cone nose of the given half angle, overall length L (m), m^3."""
    h = r / math.tan(math.radians(half_angle_deg))
    return math.pi * r * r * (length - h) + math.pi * r * r * h / 3.0


def spherical_volume(r: float, length: float) -> float:
    """Cylinder plus hemispherical nose, overall length L (m), m^3."""
    return math.pi * r * r * (length - r) + 2.0 / 3.0 * math.pi * r**3


def fsp_bevel_volume(r: float, bevel_deg: float, land: float) -> float:
    """Volume (m^3) the two chisel bevels (at bevel_deg to the end face, leaving a land of width
    ``land`` across the diameter) cut from a cylinder of radius r (module docstring)."""
    s = math.tan(math.radians(bevel_deg))
    a = 0.5 * land
    q = math.sqrt(r * r - a * a)
    moment = 2.0 / 3.0 * q**3                                            # int_a^r x 2 sqrt(r^2-x^2) dx
    chord = math.pi * r * r / 2.0 - a * q - r * r * math.asin(a / r)     # int_a^r 2 sqrt(r^2-x^2) dx
    return 2.0 * s * (moment - a * chord)


def fsp_volume(r: float, length: float, bevel_deg: float, land: float) -> float:
    """Volume of the chisel-nosed FSP, m^3."""
    return math.pi * r * r * length - fsp_bevel_volume(r, bevel_deg, land)


def rcc_moments(r: float, length: float, fillet: float, points: int = 64) -> tuple[float, float, float]:
    """(V m^3, J_axial m^5, J_transverse m^5) of the filleted cylinder: the inertia per unit
    density about its centroid, J = I / rho (module docstring).

    Exact on the flat core q < r - f; Gauss-Legendre in theta on the fillet ring.
    """
    f, L = fillet, length
    q0 = r - f
    vol = math.pi * q0 * q0 * L
    jz = math.pi * q0**4 * L / 2.0
    jx = math.pi * q0**4 * L / 4.0 + math.pi * q0 * q0 * L**3 / 12.0
    if f > 0.0:
        x, w = np.polynomial.legendre.leggauss(points)
        theta = 0.25 * math.pi * (x + 1.0)  # [0, pi/2]
        w = 0.25 * math.pi * w
        q = q0 + f * np.sin(theta)
        dq = f * np.cos(theta)  # dq / dtheta
        H = L - 2.0 * f * (1.0 - np.cos(theta))
        ring = 2.0 * math.pi * q * dq * w
        vol += float(np.sum(ring * H))
        jz += float(np.sum(ring * q * q * H))
        jx += float(np.sum(ring * (0.5 * q * q * H + H**3 / 12.0)))
    return vol, jz, jx


def section_polygon_deficit(n_core: int) -> float:
    """Area deficit of the butterfly disc's boundary polygon (projectile_mesh.disc_mesh) against
    its circle, -: the 4 n_core nodes sit on the circle at the angles of the core square's
    perimeter points, so the polygon's area is r^2/2 sum sin(dtheta)."""
    g = np.linspace(-1.0, 1.0, n_core + 1)
    side = np.arctan2(g, 1.0)  # angles of one side's nodes
    d = np.diff(side)
    return float(1.0 - 4.0 * np.sum(np.sin(d)) / (2.0 * math.pi))


def closed_form_volume(generator: str, args: dict) -> float:
    """V_closed (m^3) of the shape a mesh generator was asked for (its bound arguments)."""
    if generator == "sphere_mesh":
        return sphere_volume(0.5 * args["diameter"])
    r = 0.5 * args["diameter"]
    if generator == "rcc_mesh":
        return rcc_volume(r, args["length"], args["fillet"])
    if generator == "conical_mesh":
        return conical_volume(r, args["length"], args["half_angle_deg"])
    if generator == "spherical_mesh":
        return spherical_volume(r, args["length"])
    if generator == "fsp_mesh":
        return fsp_volume(r, args["length"], args["bevel_deg"], args["land"])
    raise ValueError(f"no closed form for {generator!r}")


# --------------------------------------------------------------------------- the built projectile


def projectile_block(name: str, refinement: int = 1, rigid: bool = False):
    """The scene's projectile block (config.schema.Projectile) of a standard projectile."""
    from ..config import load_config

    overrides = PROJECTILES[name] + ["projectile.representation=mesh", f"projectile.mesh_refinement={refinement}",
                                     f"projectile.rigid={'true' if rigid else 'false'}"]
    return load_config(None, overrides).scene.projectile


def place_and_capture(p):
    """Place a projectile as the simulator does, recording the generator call it makes.

    Returns (SolidProjectile, generator name, its bound arguments with defaults)."""
    from ..geometry import projectile_mesh as pm
    from ..geometry.projectile import place_meshed_projectile

    calls = []
    originals = {name: getattr(pm, name) for name in GENERATORS}

    def recorder(name):
        fn = originals[name]

        def wrapped(*args, **kwargs):
            bound = inspect.signature(fn).bind(*args, **kwargs)
            bound.apply_defaults()
            calls.append((name, dict(bound.arguments)))
            return fn(*args, **kwargs)

        return wrapped

    try:
        for name in GENERATORS:
            setattr(pm, name, recorder(name))
        solid = place_meshed_projectile(p, np.zeros(2), 0.0)
    finally:
        for name, fn in originals.items():
            setattr(pm, name, fn)
    if len(calls) != 1:
        raise RuntimeError(f"expected one mesh generator call, got {[c[0] for c in calls]}")
    return solid, calls[0][0], calls[0][1]


def built_mass_properties(solid, arch: str = "cpu") -> dict:
    """What the solver integrates for a placed projectile: the elastic model's lumped nodal
    masses (kg) and the rigid model's body mass (kg) and inertia tensor (3, 3) kg m^2 (the
    inverse of its inertia_inv field)."""
    from .harness import solid_model

    elastic = dataclasses.replace(solid, rigid=False)
    model, _, _ = solid_model(elastic, arch, "f64")
    node_mass = model.node_mass.to_numpy()[model.fabric_node_count:]
    rigid = dataclasses.replace(solid, rigid=True)
    model, _, _ = solid_model(rigid, arch, "f64")
    body = model.rigid_body
    inertia = np.linalg.inv(body.inertia_inv[None].to_numpy())
    return dict(nodal_mass=float(node_mass.sum()), rigid_mass=float(body.mass), inertia=inertia,
                hexahedra=len(solid.mesh.hexes))


def projectile_mass_check(name: str, arch: str = "cpu", refinement: int = 1, mutate=None) -> dict:
    """Mass of a standard projectile as built by the solver against rho V_closed.

    ``mutate(solid) -> solid`` (tests only) alters the placed projectile before the model is
    built, keeping the expected value (the density the scene gave the mesh, the closed form).
    Returns expected and both measured masses (kg) and their relative deviations."""
    solid, generator, args = place_and_capture(projectile_block(name, refinement))
    v_closed = closed_form_volume(generator, args)
    expected = solid.density * v_closed
    built = built_mass_properties(mutate(solid) if mutate else solid, arch)
    dev = {k: built[k] / expected - 1.0 for k in ("nodal_mass", "rigid_mass")}
    worst = max(dev, key=lambda k: abs(dev[k]))
    return dict(expected=expected, nodal_mass=built["nodal_mass"], rigid_mass=built["rigid_mass"],
                deviation=dev, worst=worst, density=solid.density, v_closed=v_closed, v_mesh=solid.mesh.volume(),
                generator=generator, args=args, hexahedra=built["hexahedra"], target=solid.mass)


def _mass_case(name: str):
    def case(arch: str) -> CaseResult:
        r = projectile_mass_check(name, arch)
        measured = r[r["worst"]]
        return CaseResult(
            f"projectile_mass_{name}", r["expected"] * 1e3, measured * 1e3, MASS_TOLERANCE, "g",
            f"rho V_closed, rho = {r['density']:.1f} kg/m^3 as given to the mesh; {r['hexahedra']} hexahedra "
            f"(mesh_refinement 1): sum of lumped nodal masses {r['deviation']['nodal_mass']:+.2%}, rigid body "
            f"mass {r['deviation']['rigid_mass']:+.2%} (measured = the worse); faceting deficit, O(h^2)",
            kind=ReferenceKind.CLOSED_FORM)

    return case


# --------------------------------------------------------------------------- inertia


def projectile_inertia_check(name: str, arch: str = "cpu", refinement: int = 1, mutate=None) -> dict:
    """The rigid body's inertia (axial I_zz, transverse I_xx, I_yy, kg m^2) against rho times the
    closed-form moments of the exact shape (sphere, rcc only)."""
    solid, generator, args = place_and_capture(projectile_block(name, refinement, rigid=True))
    rho = solid.density
    if generator == "sphere_mesh":
        r = 0.5 * args["diameter"]
        m = rho * sphere_volume(r)
        axial = transverse = 0.4 * m * r * r
    elif generator == "rcc_mesh":
        _, jz, jx = rcc_moments(0.5 * args["diameter"], args["length"], args["fillet"])
        axial, transverse = rho * jz, rho * jx
    else:
        raise ValueError(f"no closed-form inertia for {name!r}")
    built = built_mass_properties(mutate(solid) if mutate else solid, arch)
    # the body frame is the world frame at t = 0 (no pose here): axis along z
    I = built["inertia"]
    expected = np.array([transverse, transverse, axial])
    measured = np.diag(I)
    dev = measured / expected - 1.0
    off = float(np.max(np.abs(I - np.diag(measured))) / np.max(measured))
    k = int(np.argmax(np.abs(dev)))
    return dict(expected=expected, measured=measured, deviation=dev, worst=k, off_diagonal=off,
                hexahedra=built["hexahedra"], density=rho)


def _inertia_case(name: str):
    def case(arch: str) -> CaseResult:
        r = projectile_inertia_check(name, arch)
        k = r["worst"]
        d = r["deviation"]
        # an off-diagonal term counts as a deviation of its size (the axes are principal)
        measured = r["measured"][k]
        if r["off_diagonal"] > abs(d[k]):
            measured = r["expected"][k] * (1.0 + r["off_diagonal"])
        return CaseResult(
            f"projectile_inertia_{name}", r["expected"][k] * 1e9, measured * 1e9, INERTIA_TOLERANCE, "g mm^2",
            f"rigid body's inertia, {'xyz'[k]}{'xyz'[k]} the worst: I_xx {d[0]:+.2%}, I_yy {d[1]:+.2%}, "
            f"I_zz (axial) {d[2]:+.2%}, off-diagonal / max {r['off_diagonal']:.1e}; {r['hexahedra']} hexahedra, "
            f"rho = {r['density']:.1f} kg/m^3",
            kind=ReferenceKind.CLOSED_FORM)

    return case


# --------------------------------------------------------------------------- macro ply mass


# Two homogenisations of the same yarns should carry the same mass to 1 %: the yarn-level mesh's
# own discretisation choice (its crimp amplitude raised for zero overlap, chorded) is 0.6 % at
# 2 x 3; forgetting the crimp factor (1.45 %) or using another membrane's density fails.
AREAL_TOLERANCE = 0.01


def disc_masses(arch: str = "cpu", diameter_mm: float = 50.8, macro_overrides=()) -> dict:
    """Mass (kg) on the clamped circular aperture of the default scene, macro and meso.

    Both plies are built from the default scene (build.build: target.model macro, then
    meso at the scene's 2 x 3 elements) and built (model.build_model); the mass on the disc is
    the sum of the lumped masses of the free nodes (the clamp fixes every node outside the
    aperture). Also: the mass per area inside a smooth window (1 inside R - 2 s, falling
    linearly to 0 at R, s the yarn pitch) that damps the ragged edge, and the meso/macro ratio
    predicted by the two crimp factors (the meso ply's raised, chorded crimp; the macro's
    nominal one). ``macro_overrides``: extra --set items for the macro ply only (tests)."""
    from .. import backend
    from ..build import build
    from ..config import load_config
    from ..geometry.weave import no_overlap_amplitude
    from ..homogenise import crimp_length_factor, weave_spec

    size = diameter_mm + 4.0
    radius = 0.5e-3 * diameter_mm
    out = {}
    for kind in ("macro", "meso"):
        scene = load_config(None, [f"target.model={kind}", "target.plies=1", "target.clamp.kind=circular",
                                   f"target.clamp.diameter_mm={diameter_mm}", f"target.size_mm={size}"]
                            + (list(macro_overrides) if kind == "macro" else [])).scene
        setup = build(scene)
        features = dataclasses.replace(
            setup.features, has_erosion=False, removes_free_debris=False, has_contact=False, has_self_contact=False,
            has_friction=False, has_bending=False, projectile_kind="none", analytic_shape=None,
            element_kinds=("membrane_quad",))
        backend.init(arch, "f64")
        from ..model import build_model

        model = build_model(setup.mesh, setup.materials, features,
                            quad_material=setup.quad_material)
        mass = model.node_mass.to_numpy()[:model.fabric_node_count]
        free = model.node_boundary.to_numpy()[:model.fabric_node_count] == 0
        r = np.hypot(setup.mesh.node_position[:, 0], setup.mesh.node_position[:, 1])
        band = 2.0 * weave_spec(scene.target.fabric).span
        w = np.clip((radius - r) / band, 0.0, 1.0)
        window_area = _window_area(radius, band)
        out[kind] = dict(disc=float(mass[free].sum()), window=float((w * mass).sum() / window_area),
                         free_nodes=int(free.sum()), elements=int(setup.mesh.quad_count))
        if kind == "meso":
            m = scene.target.meso
            spec = weave_spec(scene.target.fabric, m.elements_across, m.elements_per_span, m.section)
            amp = no_overlap_amplitude(spec)
            x = np.linspace(0.0, spec.span, m.elements_per_span + 1)
            chord = float(np.sum(np.hypot(np.diff(x), np.diff(amp * np.cos(math.pi * x / spec.span))))) / spec.span
            out["crimp_meso"] = chord
            out["crimp_macro"] = crimp_length_factor(scene.target.fabric)
            out["amplitude_raise"] = amp / (0.5 * spec.thickness)
    out["area"] = math.pi * radius * radius
    return out


def _window_area(radius: float, band: float) -> float:
    """int w dA, m^2, of the window w = clip((R - r) / b, 0, 1) over the plane."""
    inner = radius - band
    # int_{R-b}^{R} 2 pi r (R - r) / b dr
    ramp = 2.0 * math.pi / band * (radius * (radius**2 - inner**2) / 2.0 - (radius**3 - inner**3) / 3.0)
    return math.pi * inner * inner + ramp


def case_areal_density(arch: str) -> CaseResult:
    """Mass per area of the generated yarn-level ply vs the fabric's 180 g/m^2."""
    from ..geometry.weave import areal_density, plain_weave
    from ..homogenise import weave_spec

    fabric = _default_fabric()
    weave = plain_weave(weave_spec(fabric), 0.01)
    measured = areal_density(weave, fabric.yarn_material.density_kg_m3) * 1e3
    return CaseResult("areal_density", fabric.areal_density_g_m2, measured, 0.02, "g/m^2",
                      "generated plain weave, 6 elements across, fibre-area thickness profile; expected = the "
                      "fabric's specification", kind=ReferenceKind.REFERENCE_DATA)



def case_areal_density_macro(arch: str) -> CaseResult:
    r = disc_masses(arch)
    macro, meso = r["macro"], r["meso"]
    predicted = r["crimp_macro"] / r["crimp_meso"]
    edge = abs(macro["disc"] / meso["disc"] - macro["window"] / meso["window"])
    return CaseResult(
        "areal_density_macro", meso["disc"] * 1e3, macro["disc"] * 1e3, AREAL_TOLERANCE, "g",
        f"mass on the 50.8 mm clamped disc: matched macro membrane ({macro['elements']} quads) against the "
        f"2 x 3 yarn-level ply ({meso['elements']} quads); {macro['disc'] / r['area'] * 1e3:.2f} vs "
        f"{meso['disc'] / r['area'] * 1e3:.2f} g/m^2; crimp factors predict macro/meso = {predicted:.5f} "
        f"(meso amplitude raised x{r['amplitude_raise']:.3f} for zero overlap); edge effect "
        f"(disc vs smooth window) {edge:.1e}",
        kind=ReferenceKind.INDEPENDENT)


CASES: dict = {f"projectile_mass_{name}": _mass_case(name) for name in PROJECTILES}
CASES["projectile_inertia_sphere"] = _inertia_case("sphere")
CASES["projectile_inertia_rcc_.22"] = _inertia_case("rcc_.22")
CASES["areal_density_macro"] = case_areal_density_macro
