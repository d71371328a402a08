"""Failure criteria as Taichi point functions; erosion.py acts on what they flag.

A membrane or yarn element fails when its failure measure reaches the limit at any integration
point (docs/failure.md has the criteria, their sources and what each gave):

- ``max_principal``: the largest principal value of [[sig_a, tau], [tau, sig_b]] against the
  strength (the source's LS-DYNA MAT_002 / SIGP1 erosion). The stresses are the law's convected
  measures (sig along the stretched yarn axes, tau = G12 gamma on the change of angle), not the
  Cauchy stress of an orthonormal frame: under in-plane shear it reads G12 gamma where the Cauchy
  principal stress is G12 gamma sqrt(1 - gamma^2) (tests/test_failure_criteria.py).
- ``fibre_stress``: the along-yarn stress against the strength: sig_a for a yarn element (axis 2
  runs across the yarn's width), max(sig_a, sig_b) for a membrane (warp and weft); a yarn
  breaks when its filaments do, never by shear.
- ``fibre_strain``: the along-yarn engineering strain (eps_a, or the larger of the two for a
  membrane) against the strain at which a yarn pulled alone reaches the strength
  (MembraneProps.failure_strain), so the same strength_scale calibrates it. The strain across a
  yarn is not read: a yarn flattening under the projectile strains there by more than 4 % at
  little stress (E_b = 1.34 GPa), and reading it eroded 20 times the elements (docs/failure.md).
- ``fibre_stress_gauge``: the regularised one. Each element reads its along-yarn stress, as
  ``fibre_stress``; a yarn breaks where that stress averaged over its cross-section and over a
  gauge length along it reaches the strength (elements/yarn_gauge.py decides, after the step's
  forces). A membrane element, with no yarn to average along, reads it as ``fibre_stress``.
"""

from .backend import ti

FAILURE_CRITERIA = ("max_principal", "fibre_stress", "fibre_strain", "fibre_stress_gauge")
"""The criteria a material can name (MembraneProps.failure, target.meso.failure)."""

FAILURE_IDS = {name: i for i, name in enumerate(FAILURE_CRITERIA)}
MAX_PRINCIPAL, FIBRE_STRESS, FIBRE_STRAIN, FIBRE_STRESS_GAUGE = (FAILURE_IDS[n] for n in FAILURE_CRITERIA)


@ti.func
def max_principal_stress_2d(sig_a, sig_b, tau):
    """Largest principal value of the in-plane stress [[sig_a, tau], [tau, sig_b]], Pa."""
    mean = 0.5 * (sig_a + sig_b)
    radius = ti.sqrt((0.5 * (sig_a - sig_b)) ** 2 + tau * tau)
    return mean + radius


@ti.func
def failure_measure(kind, fibre_axes, sig_a, sig_b, tau, eps_a, eps_b):
    """The measure the criterion ``kind`` (a FAILURE_IDS value, read from the material table as a
    real) compares with its limit: a stress, Pa (max_principal, fibre_stress), or a strain, -
    (fibre_strain); fibre_axes 1 (a yarn: axis a only) or 2 (a membrane: both axes).
    fibre_stress_gauge reads what fibre_stress reads (its averaging is elements/yarn_gauge.py)."""
    measure = max_principal_stress_2d(sig_a, sig_b, tau)
    if kind == FIBRE_STRESS or kind == FIBRE_STRESS_GAUGE:
        measure = sig_a if fibre_axes == 1 else ti.max(sig_a, sig_b)
    elif kind == FIBRE_STRAIN:
        measure = eps_a if fibre_axes == 1 else ti.max(eps_a, eps_b)
    return measure


@ti.func
def failure_limit(mats: ti.template(), i_m):
    """The limit of material ``i_m``'s criterion: the strength, Pa, or the strain at it, -; 0 when
    the material has no strength (it never fails)."""
    limit = mats.strength[i_m]
    if mats.failure_kind[i_m] == FIBRE_STRAIN:
        limit = mats.failure_strain[i_m]
    return limit
