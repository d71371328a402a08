"""The frozen feature record: which physics a scene needs, fixed before any kernel compiles.

Kernels take these flags as ``ti.template()`` arguments and branch with ``ti.static``, so physics
a scene does not ask for is never compiled (a scene without a strength compiles no erosion; a
rigid analytic projectile allocates no solid elements).
"""

from __future__ import annotations

from dataclasses import dataclass

from .geometry.projectile import AnalyticShape


@dataclass(frozen=True)
class Features:
    """What a model contains and how it is integrated.

    has_erosion: some element material declares a strength; has_contact: a projectile is present;
    has_self_contact: fabric-fabric contact (yarns, plies) through the single-surface contact;
    has_friction: contact friction coefficient > 0; has_prescribed: some nodes move at a
    prescribed velocity; has_bending: rotation-free bending hinges between yarn elements;
    projectile_kind: 'analytic_rigid' (closed-form surface), 'mesh_rigid' (hexahedral mesh moved as
    one 6-DOF body), 'mesh_elastic' (hexahedral solid elements) or 'none'; analytic_shape: the
    :class:`AnalyticShape` of an analytic projectile (else None); element_kinds: the element
    blocks of the model, in step order (elements.kinds.element_kinds: the rule; checked against
    has_bending and projectile_kind); force_assembly: 'gather' or 'scatter'; fixed_time_step: a user time step replaces the
    computed one; precision: 'f32' or 'f64'; quad_formulation: 'one_point' (with hourglass
    control) or 'full' (2 x 2 Gauss); deterministic: the sums that threads share are integer
    (fixed_point.py), so two runs are bit-identical (needs gather assembly); removes_free_debris:
    pieces of fabric cut free of the clamp are removed once clear of everything else
    (solver.free_debris, runloop/debris.py; only with erosion).
    """

    has_erosion: bool
    has_contact: bool
    has_self_contact: bool
    has_friction: bool
    has_prescribed: bool
    has_bending: bool
    projectile_kind: str
    analytic_shape: AnalyticShape | None
    element_kinds: tuple[str, ...]
    force_assembly: str
    fixed_time_step: bool
    precision: str
    quad_formulation: str = "one_point"
    deterministic: bool = False
    removes_free_debris: bool = False

    @classmethod
    def of(cls, *, precision: str = "f64", projectile_kind: str = "none", has_bending: bool = False,
           has_quads: bool = True, **flags) -> "Features":
        """A record with every physics off unless named (gather assembly, computed step, one-point
        quads), its element_kinds derived by the one rule (elements.kinds.element_kinds): what a
        verification case or a unit test assembles by hand."""
        from .elements.kinds import element_kinds

        base = dict(has_erosion=False, has_contact=False, has_self_contact=False, has_friction=False,
                    has_prescribed=False, analytic_shape=None, force_assembly="gather", fixed_time_step=False)
        base.update(flags)
        return cls(has_bending=has_bending, projectile_kind=projectile_kind, precision=precision,
                   element_kinds=element_kinds(has_quads, has_bending, projectile_kind), **base)

    def __post_init__(self):
        from .elements.kinds import check_kinds

        check_kinds(self.element_kinds, self.has_bending, self.projectile_kind)
        if self.removes_free_debris and not self.has_erosion:
            raise ValueError("free debris removal needs erosion (only erosion cuts fabric free)")
        if self.deterministic and self.force_assembly != "gather":
            raise ValueError("the deterministic mode needs gather force assembly (scatter adds element forces "
                             "atomically, in thread order)")

    @property
    def scatter(self) -> bool:
        return self.force_assembly == "scatter"
