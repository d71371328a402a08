"""The scene schema: every key a scene may hold, with its unit, bounds and meaning.

Units live in key names (``_mm``, ``_m_s``, ``_us``, ``_GPa``, ``_g``, ``_kg_m3``). Unknown keys
are rejected everywhere (``extra="forbid"``). The models here are plain data: deriving physical
quantities from them (matched membrane moduli, projectile geometry) happens in
``taichifab.materials_data`` and ``taichifab.geometry``.
"""

from __future__ import annotations

from typing import Any, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator


class Strict(BaseModel):
    """Base: unknown keys are errors; values are validated on assignment too."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


# --------------------------------------------------------------------------- materials


class YarnMaterial(Strict):
    """Orthotropic elastic yarn (LS-DYNA MAT_002 equivalent), axis a along the yarn."""

    density_kg_m3: float = Field(gt=0, le=20000, description="fibre density, kg/m^3")
    E_a_GPa: float = Field(gt=0, le=1000, description="axial (along-yarn) modulus, GPa")
    E_b_GPa: float = Field(gt=0, le=1000, description="transverse modulus, GPa")
    G_GPa: float = Field(gt=0, le=1000, description="shear modulus, GPa")
    strength_GPa: Optional[float] = Field(
        default=None, gt=0, le=100,
        description="maximum principal stress at which an element erodes, GPa; null = no failure")


class MembraneMaterial(Strict):
    """Orthotropic elastic membrane, axis 1 along the warp yarns, axis 2 along the weft."""

    density_kg_m3: float = Field(gt=0, le=20000, description="density, kg/m^3")
    thickness_mm: float = Field(gt=0, le=10, description="membrane thickness, mm")
    E11_GPa: float = Field(gt=0, le=1000, description="modulus along warp, GPa")
    E22_GPa: float = Field(gt=0, le=1000, description="modulus along weft, GPa")
    G12_GPa: float = Field(gt=0, le=1000, description="in-plane shear modulus, GPa")
    nu12: float = Field(default=0.0, ge=0, lt=0.5, description="in-plane Poisson ratio")
    strength_GPa: Optional[float] = Field(
        default=None, gt=0, le=100,
        description="maximum principal stress at which an element erodes, GPa; null = no failure")


class IsotropicMaterial(Strict):
    """Isotropic linear elastic solid (projectiles)."""

    E_GPa: float = Field(gt=0, le=2000, description="Young's modulus, GPa")
    nu: float = Field(ge=0, lt=0.5, description="Poisson ratio")
    density_kg_m3: Optional[float] = Field(
        default=None, gt=0, le=50000,
        description="density, kg/m^3; null = adjusted so the projectile has exactly mass_g")


# --------------------------------------------------------------------------- fabric


class Fabric(Strict):
    """A plain-woven fabric: yarn geometry, yarn material and the seed membrane values."""

    name: str = Field(description="fabric name, for reports")
    yarns_per_inch: float = Field(gt=1, le=200, description="yarn count, both directions, 1/inch")
    yarn_denier: float = Field(gt=1, le=10000, description="yarn linear density, denier (g/9 km)")
    yarn_width_mm: float = Field(gt=0, le=10, description="yarn width, mm")
    yarn_thickness_mm: float = Field(gt=0, le=5, description="yarn thickness (max of section), mm")
    thickness_mm: float = Field(gt=0, le=10, description="fabric thickness at a crossover, mm")
    areal_density_g_m2: float = Field(gt=0, le=5000, description="areal density, g/m^2")
    yarn_material: YarnMaterial
    membrane_seed: MembraneMaterial = Field(
        description="the source's macro membrane values (kept selectable as 'seed')")


# --------------------------------------------------------------------------- target


class Clamp(Strict):
    """Boundary condition of each ply."""

    kind: Literal["circular", "four_edges", "two_edges", "free"] = Field(
        description="circular aperture (nodes outside the radius fixed), four/two edges clamped, free")
    diameter_mm: Optional[float] = Field(
        default=None, gt=0, le=2000, description="aperture diameter for kind=circular, mm")

    @model_validator(mode="after")
    def _diameter_for_circular(self):
        if self.kind == "circular" and self.diameter_mm is None:
            raise ValueError("diameter_mm is required when kind is 'circular'")
        return self


class StrengthStatistics(Strict):
    """Weibull-distributed yarn strength (strength_statistics.py): one strength per yarn station,
    scaled with the station's length by the weakest-link size effect."""

    distribution: Literal["weibull"] = Field(description="the strength distribution (weibull: two-parameter)")
    modulus: float = Field(
        default=12.0, gt=1, le=100,
        description="Weibull modulus m, -: the scatter (coefficient of variation about 1.28 / m); 12 is within "
                    "the 8-22 reported for aramid yarns at gauge lengths of 50-425 mm and the 10-20 of KM2 "
                    "yarns at mm gauge lengths (docs/strength_statistics.md)")
    gauge_length_mm: Optional[float] = Field(
        default=None, gt=0, le=1000,
        description="the length L0 whose mean strength is the calibrated yarn strength, mm; null = the failure "
                    "criterion's gauge length (target.meso.failure_gauge_mm, one yarn pitch by default), so the "
                    "mean strength of what the criterion reads is the deterministic one")
    seed: int = Field(default=1, ge=0, le=2**63 - 1, description="seed of the draws: the same seed, the same strengths")


class MesoFidelity(Strict):
    """How finely a yarn-level (meso) ply is meshed: the cost-versus-accuracy knob."""

    elements_across: int = Field(
        default=6, ge=2, le=16,
        description="shell elements across a yarn's width (at least 2: the section's thickness is carried at "
                    "the nodes and vanishes at the yarn's two edges, so one element across would have none)")
    elements_per_span: int = Field(
        default=7, ge=2, le=32, description="elements along a yarn per yarn pitch (7: about 0.107 mm for S706)")
    section: Literal["elliptical", "lenticular"] = Field(default="elliptical", description="yarn cross-section shape")
    formulation: Literal["one_point", "full"] = Field(
        default="full",
        description="in-plane formulation of a yarn-level ply's elements: full (2 x 2 Gauss, no hourglass mode; "
                    "the reference model's choice and the calibration's) or one_point (with hourglass control: "
                    "cheaper, but where most of the fabric erodes its hourglass modes carry 10-18 % of the "
                    "internal energy)")
    bending_scale: float = Field(
        default=1.0, ge=0, le=10,
        description="multiplies the yarn bending stiffness E t^3 / 12 of the rotation-free shell; 0 = no bending, -")
    strength_scale: float = Field(
        default=1.0, gt=0, le=10,
        description="multiplies the yarn strength in the erosion criterion: the yarn-level models' "
                    "calibration knob (the shipped scenes: 1.10, calibrated on yu_single_ply under "
                    "'fibre_stress_gauge', which holds from 2 x 3 to 6 x 7; under the per-element "
                    "criteria a value holds only for the mesh it was calibrated at), -")
    failure: Literal["max_principal", "fibre_stress", "fibre_strain", "fibre_stress_gauge"] = Field(
        default="fibre_stress_gauge",
        description="what erodes a yarn element at the (scaled) yarn strength: the maximum principal "
                    "stress (the source's LS-DYNA criterion; in-plane shear alone can reach it), the "
                    "along-yarn stress only, the along-yarn strain at which a yarn pulled alone "
                    "reaches the strength, or the along-yarn stress averaged over the yarn's section "
                    "and over failure_gauge_mm along it, which breaks the whole section "
                    "(docs/failure.md)")
    failure_gauge_mm: Optional[float] = Field(
        default=None, ge=0, le=100,
        description="the length along a yarn over which 'fibre_stress_gauge' averages, mm; null = "
                    "one yarn pitch (the crimp span); 0 = the cross-section alone")
    strength_statistics: Union[Literal["none"], StrengthStatistics] = Field(
        default="none",
        description="'none' (every yarn element at the calibrated strength) or {distribution: weibull, modulus, "
                    "gauge_length_mm, seed}: a Weibull strength per yarn station, its mean at the gauge length "
                    "the calibrated strength, scaled with the station's length (sigma ~ (L / L0)^(-1/m))")
    contact_min_thickness_fraction: float = Field(
        default=0.3, ge=0.05, le=1.0,
        description="smallest contact thickness at the yarn edges, as a fraction of the yarn thickness, -")

    @model_validator(mode="after")
    def _gauge_only_for_the_gauge_criterion(self):
        if self.failure_gauge_mm is not None and self.failure != "fibre_stress_gauge":
            raise ValueError(f"failure_gauge_mm is read only by failure 'fibre_stress_gauge' (failure is "
                             f"'{self.failure}'); set both, or neither")
        return self


class MultiscaleLayout(Strict):
    """The multi-scale ply: a centre-cross of resolved yarns, membrane corners (target.element_size_mm)."""

    cross_width_mm: Optional[float] = Field(
        default=None, gt=0, le=2000,
        description="least width of the centre-cross of resolved yarns, mm; null = 2.5 projectile diameters")


class DeckPart(Strict):
    """What one *PART of an imported keyword deck is (target.model: mesh)."""

    material: Literal["yarn", "membrane"] = Field(
        description="yarn: yarn-level shells of the fabric's yarn material (each connected strip one yarn; "
                    "nodal thicknesses from the deck); membrane: the target's membrane material")
    ply: int = Field(default=1, ge=1, le=100, description="the ply the part belongs to, 1 = the impact side")


class Target(Strict):
    """The fabric target: a stack of plies."""

    model: Literal["macro", "meso", "multiscale", "mesh"] = Field(
        default="macro", description="ply model: macro membrane, full meso yarns, multi-scale, or mesh (the "
                                     "shells of an LS-DYNA keyword deck, target.mesh_file, mapped by target.parts)")
    mesh_file: Optional[str] = Field(
        default=None, description="target.model: mesh: the LS-DYNA keyword deck (.k) the target's nodes, shells "
                                  "(*ELEMENT_SHELL, with the THICKNESS or BETA option for nodal thicknesses and "
                                  "material axes) and clamp (*BOUNDARY_SPC_SET) are read from; a path relative to "
                                  "the working directory")
    parts: Optional[dict[int, DeckPart]] = Field(
        default=None, description="target.model: mesh: each shell part of the deck (its PID) as yarn or membrane, "
                                  "and its ply; every shell part of the deck must be named")
    plies: int = Field(default=1, ge=1, le=100, description="number of plies")
    ply_gap_mm: float = Field(
        default=0.0, ge=0, le=10,
        description="gap between neighbouring plies, mm: 0 (the default) stacks them touching, as armour "
                    "packs are; plies never start interpenetrated (a negative gap is refused: the contact "
                    "would push them apart with energy the balance never held)")
    size_mm: Optional[float] = Field(
        default=None, gt=0, le=2000, description="side of the square ply, mm (every model but mesh needs it)")
    element_size_mm: float = Field(
        default=0.5, gt=0.01, le=20,
        description="membrane element edge length (macro plies; multiscale corners away from the cross), mm")
    fabric: Fabric
    membrane_material: Union[Literal["matched", "seed"], MembraneMaterial] = Field(
        default="matched",
        description="'matched' (mass per area and tension stiffness per width of the yarns), "
                    "'seed' (the source's values), or explicit values")
    membrane_strength_scale: float = Field(
        default=1.0, gt=0, le=10,
        description="multiplies the membrane strength: the macro model's calibration knob (its failure "
                    "at single elements under the projectile is mesh-sensitive), -")
    clamp: Optional[Clamp] = Field(
        default=None, description="the clamp (every model but mesh needs it; a mesh target's clamp is its deck's SPCs)")
    meso: MesoFidelity = Field(default_factory=MesoFidelity,
                               description="yarn-level mesh (target.model: meso, and the cross of multiscale)")
    multiscale: MultiscaleLayout = Field(default_factory=MultiscaleLayout,
                                         description="centre-cross layout (target.model: multiscale)")

    @model_validator(mode="after")
    def _mesh_keys_match_the_model(self):
        if self.model == "mesh":
            missing = [k for k in ("mesh_file", "parts") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"target.model: mesh needs target.{' and target.'.join(missing)}")
            plies = sorted({p.ply for p in self.parts.values()})
            if plies != list(range(1, self.plies + 1)):
                raise ValueError(f"target.parts name plies {plies}, target.plies is {self.plies}: every ply "
                                 f"1..{self.plies} needs a part, and no part may name another")
        else:
            for key in ("size_mm", "clamp"):
                if getattr(self, key) is None:
                    raise ValueError(f"target.{key} is required for target.model: {self.model}")
            extra = [k for k in ("mesh_file", "parts") if getattr(self, k) is not None]
            if extra:
                raise ValueError(f"target.{' and target.'.join(extra)} belong to target.model: mesh, not "
                                 f"{self.model}")
        return self


# --------------------------------------------------------------------------- projectile


class Projectile(Strict):
    """The projectile: shape, size, mass, pose and velocity. Shot line along +z."""

    shape: Literal["sphere", "fsp", "rcc", "conical", "spherical"] = Field(
        description="sphere; fsp (fragment-simulating projectile); rcc (right circular cylinder); "
                    "conical or spherical nose")
    caliber: Optional[Literal[".22", ".30"]] = Field(
        default=None, description="calibre for fsp/rcc/conical/spherical: '.22' (5.58 mm) or '.30' (7.62 mm)")
    diameter_mm: Optional[float] = Field(
        default=None, gt=0, le=100,
        description="diameter, mm (used when no calibre is given; a calibre sets the diameter)")
    length_mm: Optional[float] = Field(
        default=None, gt=0, le=200, description="overall length (cylinders), mm; null = default for the shape")
    edge_fillet_mm: float = Field(
        default=0.2, ge=0, le=10, description="edge fillet radius of a flat nose (rcc), mm")
    mass_g: float = Field(gt=0, le=1000, description="projectile mass, g")
    velocity_m_s: float = Field(gt=0, le=3000, description="impact velocity, m/s")
    velocities_m_s: Optional[list[float]] = Field(
        default=None, description="a velocity list: taichifab run runs each (one process each) and tabulates them")
    rigid: bool = Field(default=True, description="rigid body (true) or elastic solid (false)")
    representation: Literal["auto", "analytic", "mesh"] = Field(
        default="auto",
        description="analytic: closed-form rigid surface (sphere, rcc only; the cheapest); mesh: hexahedral "
                    "mesh (rigid 6-DOF body or elastic solid); auto: analytic when rigid and the shape has "
                    "one, else mesh")
    mesh_refinement: int = Field(
        default=1, ge=1, le=4, description="multiplies the projectile mesh's element counts (1 = a few hundred)")
    formulation: Literal["full", "one_point"] = Field(
        default="full",
        description="hexahedra of an elastic projectile: full (2 x 2 x 2 Gauss, no hourglass mode) or one_point "
                    "(one Gauss point with stiffness hourglass control, solver.hourglass_coefficient; cheaper, "
                    "but its hourglass modes take a large share of a pointed or oblique projectile's energy)")
    yaw_deg: float = Field(default=0.0, ge=-90, le=90,
                           description="rotation of the projectile axis about y (in the x-z plane), degrees")
    pitch_deg: float = Field(default=0.0, ge=-90, le=90,
                             description="rotation of the projectile axis about x (in the y-z plane), degrees")
    roll_deg: float = Field(default=0.0, ge=-360, le=360,
                            description="rotation about the projectile's own axis (the FSP chisel edge starts "
                                        "along y), degrees")
    obliquity_deg: float = Field(
        default=0.0, ge=0, lt=80,
        description="angle between the velocity and the ply normal (+z), tilted towards +x; the projectile "
                    "axis follows the velocity (yaw and pitch are relative to it), degrees")
    aim: Literal["offset", "yarn_gap"] = Field(
        default="offset",
        description="offset: the nose tip aims at offset_mm; yarn_gap: at offset_mm plus half a yarn pitch in x "
                    "and y, the gap between four yarns (the reference aims conical noses there)")
    standoff_mm: float = Field(
        default=0.05, ge=0, le=100, description="initial gap between nose and fabric surface, mm")
    offset_mm: tuple[float, float] = Field(
        default=(0.0, 0.0), description="in-plane offset of the impact point (x, y), mm")
    material: IsotropicMaterial

    @field_validator("caliber", mode="before")
    @classmethod
    def _caliber_from_yaml_number(cls, value):
        # YAML reads `.22` as the float 0.22: accept that spelling too.
        if isinstance(value, float):
            return {0.22: ".22", 0.3: ".30"}.get(round(value, 2), str(value))
        return value


# --------------------------------------------------------------------------- contact and solver


class Contact(Strict):
    """Penalty contact with Coulomb friction."""

    friction: float = Field(default=0.2, ge=0, le=2, description="Coulomb friction coefficient (static = dynamic)")
    penalty_scale: float = Field(
        default=0.5, gt=0, le=0.5,
        description="penalty stiffness k = scale * m / dt^2 (LS-DYNA soft-constraint style), dimensionless; "
                    "0.5, the stiffest the element step keeps stable with margin, is the default because "
                    "the onset of yarn failure converges in it (docs/verification.md, section 2d); the "
                    "strength calibrations hold for it")
    penetration_limit: Optional[float] = Field(
        default=0.4, gt=0, le=1,
        description="largest contact penetration aimed at, as a fraction of the contact thickness: the time "
                    "step is held to limit / (1 + 1/sqrt(penalty_scale)) x the fabric's thinnest contact half "
                    "thickness / the projectile's speed (a node struck at that speed enters up to v dt deep, "
                    "then the penalty spring compresses v dt / sqrt(penalty_scale) more); binds only while the "
                    "projectile is fast for the mesh; null = the element step alone "
                    "(docs/hard_cases.md, penetration)")
    step_bound: Literal["projectile", "pairs"] = Field(
        default="pairs",
        description="what the penetration bound on the step (penetration_limit) reads: 'projectile', the "
                    "projectile's speed (the fastest approach at first touch; the default until the "
                    "recalibration of 2026-12-25); 'pairs' (the default), besides it, every pair "
                    "of the single-surface contact closing faster than the step allows for penetration_limit "
                    "of its own contact thickness cuts the step, its spring stiffening with it (the other "
                    "pairs' springs keep the free step's stiffness), so that a fabric node thrown against the "
                    "projectile or the next ply faster than the projectile moves is held too; the step then "
                    "grows back at most 10 % a step (docs/hard_cases.md, the pairs' step bound)")
    damping: float = Field(
        default=0.0, ge=0, le=1,
        description="viscous damping of each penalty pair of the single-surface contact (fabric on fabric, "
                    "a meshed projectile on the fabric), as a fraction of the pair spring's critical damping "
                    "(LS-DYNA's VDC / 100): a node pinched between two contacts rattles between them "
                    "without it (docs/hard_cases.md, contact damping); the analytic projectile's contact "
                    "is not damped; 0 = none")
    edge_contact: bool = Field(
        default=False,
        description="edge-to-edge contact besides node-to-segment: a meshed projectile's feature edges (faces "
                    "more than 15 deg apart: the FSP's rim and facets) against the fabric elements' edges, "
                    "so that an edge crossing a yarn between their nodes is held (contact/edges.py; "
                    "docs/hard_cases.md, edge-to-edge contact); no effect on an analytic projectile")
    candidates_per_node: Optional[int] = Field(
        default=None, ge=4, le=512,
        description="capacity of each node's candidate-segment list in the single-surface contact; "
                    "null = from the mesh (twice the segments of three layers within the search reach)")
    search_margin_mm: Optional[float] = Field(
        default=None, gt=0, le=10,
        description="broad-phase margin, mm; lists are rebuilt when a node moved half of it; "
                    "null = twice the largest contact half thickness")

    @model_validator(mode="after")
    def _pairs_bound_needs_a_limit(self):
        # the default 'pairs' with penetration_limit null is no bound at all, as 'projectile' is then;
        # asked for by name, it would be a request the solver could not keep
        asked = "step_bound" in self.model_fields_set
        if self.step_bound == "pairs" and self.penetration_limit is None and asked:
            raise ValueError("step_bound: pairs holds each pair to contact.penetration_limit of its thickness, "
                             "but penetration_limit is null: set it (e.g. 0.4) or use step_bound: projectile")
        return self


class Solver(Strict):
    """Explicit central-difference time integration."""

    end_time_us: float = Field(default=100.0, gt=0, le=1e5, description="simulated end time, us")
    arch: Literal["cpu", "cuda"] = Field(default="cpu", description="Taichi backend")
    precision: Literal["f32", "f64"] = Field(default="f32", description="field precision; energies always in f64")
    time_step_safety: float = Field(
        default=0.9, gt=0, le=1.0, description="safety factor on the element stable time step")
    time_step_us: Optional[float] = Field(
        default=None, gt=0, le=10,
        description="fixed time step, us, instead of the computed stable one; a run whose step is above "
                    "the stable element step stops (exit status 3)")
    hourglass_coefficient: float = Field(
        default=0.05, ge=0, le=0.5, description="stiffness hourglass control coefficient, dimensionless")
    hourglass_out_of_plane: Literal["membrane", "twist"] = Field(
        default="membrane",
        description="what resists the one-point quad's out-of-plane hourglass mode (nodal w = +-w0, the "
                    "element's twist): 'membrane', the in-plane hourglass spring (coefficient x E t); "
                    "'twist', the plate's twisting stiffness 16 G12 t^3 / (3 A) x target.meso.bending_scale "
                    "(docs/failure.md, section on bending and hourglass)")
    force_assembly: Literal["gather", "scatter"] = Field(
        default="gather",
        description="gather: node-centric, deterministic; scatter: element-centric atomic adds")
    deterministic: bool = Field(
        default=False,
        description="sum contact forces and energy accounts in 64-bit integers (order-independent), so two "
                    "runs of a scene are bit-identical whatever the thread count or order; needs "
                    "force_assembly: gather")
    output_interval_us: float = Field(default=0.5, gt=0, le=1000, description="history output interval, us")
    energy_error_limit: float = Field(
        default=0.10, gt=0, le=10,
        description="stop the run when the energy balance error exceeds this fraction of the initial energy")
    early_stop: bool = Field(default=True, description="stop once the projectile has rebounded or perforated")
    free_debris: Literal["keep", "remove"] = Field(
        default="remove",
        description="pieces of fabric cut free of the clamp (no live element joins them to a clamped node): "
                    "'keep' them flying (the default until the recalibration of 2026-12-25, docs/failure.md); "
                    "'remove' (the default) a piece at the first output sample at which nothing else "
                    "(fabric, projectile) is within its contact reach, its elements eroding (their strain "
                    "and kinetic energy to the eroded account; docs/failure.md, free debris)")

    @model_validator(mode="after")
    def _deterministic_needs_gather(self):
        if self.deterministic and self.force_assembly != "gather":
            raise ValueError("deterministic: true needs force_assembly: gather (scatter adds the element forces "
                             "atomically, in thread order)")
        return self


class DamageThresholds(Strict):
    """When a yarn counts as pulled out or slipped (damage.py; docs/damage.md has the reasons for
    the defaults): fractions of the ply's yarn pitch."""

    pull_out_pitch_fraction: float = Field(
        default=0.5, gt=0, le=100,
        description="a yarn whose free end slid inwards along its axis by more than this many yarn pitches is "
                    "pulled out (0.5: past the midpoint to the first crossing yarn)")
    slip_pitch_fraction: float = Field(
        default=0.25, gt=0, le=100,
        description="a yarn that slid along its axis relative to a crossing yarn by more than this many yarn "
                    "pitches at a crossover has slipped (0.25: about the gap between neighbouring yarns)")


class Output(Strict):
    """What a run writes besides result.h5."""

    images: bool = Field(default=True, description="write PNG images of the final state")
    frames: int = Field(
        default=0, ge=0, le=1000,
        description="mesh frames over the run, written as a VTU series with a ParaView .pvd index and, "
                    "with images, an animated GIF; 0 = the final state only")
    d3plot: bool = Field(
        default=False, description="also write the frames as an LS-DYNA d3plot family (d3plot/, mm, ms, GPa: node "
                                   "positions, element erosion, the failure measure as shell history variable 1, "
                                   "the projectile); needs output.frames > 0 and lasso-python (the lsdyna extra)")
    xdmf: bool = Field(
        default=False, description="also write the frames as an XDMF + HDF5 time series (series.xdmf beside "
                                   "series.h5); needs output.frames > 0")
    @model_validator(mode="after")
    def _series_need_frames(self):
        asked = [k for k in ("d3plot", "xdmf") if getattr(self, k)]
        if asked and self.frames == 0:
            raise ValueError(f"output.{' and output.'.join(asked)} write the run's frames: set output.frames "
                             "(e.g. 50)")
        return self

    image_size: tuple[int, int] = Field(
        default=(1600, 1000), description="width and height of the 3-D damage views (damage_3d*.png, "
                                          "damage_first_last.png), px, each 200-8000")

    @field_validator("image_size")
    @classmethod
    def _image_size_in_range(cls, v):
        if not all(200 <= int(x) <= 8000 for x in v):
            raise ValueError(f"each of width and height must be 200-8000 px, got {list(v)}")
        return v

    damage: DamageThresholds = Field(
        default_factory=DamageThresholds,
        description="thresholds of the damage mechanisms of each yarn (result.h5 /damage/ply_k, the summary's "
                    "damage_per_ply)")
    profile_times_us: list[float] = Field(
        default_factory=list,
        description="times at which the last ply's warp and weft cross-section profiles through the impact "
                    "point are kept (result.h5 /profiles), us")


CHECK_QUANTITIES = ("residual_velocity_m_s", "perforated", "outcome", "max_deflection_m", "energy_balance_error",
                    "broken_yarns", "eroded_elements", "dissipated_energy_J")


class Check(Strict):
    """One expectation on a run's summary, evaluated by ``taichifab run --check``."""

    name: str = Field(description="what the check stands for, for the report")
    quantity: Literal[CHECK_QUANTITIES] = Field(description="summary quantity: " + ", ".join(CHECK_QUANTITIES))
    op: Literal["<", "<=", ">", ">=", "==", "!="] = Field(description="comparison of the quantity with value")
    value: Union[float, bool, str] = Field(description="the value compared against")
    velocity_m_s: Optional[float] = Field(
        default=None, gt=0, description="the run (of a velocity list) it applies to; null = every run")


class BenchRung(Strict):
    """One rung of a scene's accuracy/cost ladder (``taichifab bench``)."""

    name: str = Field(min_length=1, description="the rung's label")
    set: dict[str, Any] = Field(default_factory=dict,
                                description="dotted keys and values applied on top of the scene (like --set)")


class Bench(Strict):
    """The scene's own accuracy/cost ladder for ``taichifab bench`` (docs/bench.md); --rung wins."""

    rungs: list[BenchRung] = Field(min_length=1, description="the rungs, cheapest first")
    reference: Optional[str] = Field(default=None, description="the finest rung's name; null = the last rung")
    velocity_m_s: Optional[float] = Field(default=None, gt=0, le=3000,
                                          description="impact velocity of the ladder, m/s; null = projectile.velocity_m_s")


class Scene(Strict):
    """A complete scene."""

    name: str = Field(default="scene", description="scene name, for reports")
    description: str = Field(default="", description="free text")
    fidelity: Optional[str] = Field(
        default=None, description="the entry of fidelities applied to this scene (quick, standard, reference)")
    fidelities: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="named sets of dotted-key overrides (e.g. quick: {target.size_mm: 20}), applied when "
                    "fidelity names one; --set keys still win")
    checks: list[Check] = Field(default_factory=list, description="expectations for taichifab run --check")
    target: Target
    projectile: Projectile
    contact: Contact = Field(default_factory=Contact)
    solver: Solver = Field(default_factory=Solver)
    output: Output = Field(default_factory=Output)
    bench: Optional[Bench] = Field(default=None, description="the scene's accuracy/cost ladder (taichifab bench)")

    @model_validator(mode="after")
    def _twist_needs_one_point_quads(self):
        if (self.solver.hourglass_out_of_plane == "twist" and self.target.model != "macro"
                and self.target.meso.formulation == "full"):
            raise ValueError("solver.hourglass_out_of_plane: twist resists the one-point quad's out-of-plane "
                             "hourglass mode, and target.meso.formulation: full has none (every quad of the "
                             "ply is fully integrated); use 'membrane', or target.meso.formulation: one_point")
        return self
