"""Law ``fabric_membrane``: plane-stress orthotropic fabric, MAT_002 equivalent at small strain.

Stresses follow the engineering strains along the two material (yarn) directions, which are
carried by the deformation (convected axes), and the shear measured by the change of angle
between them. Written as a strain energy, so the element is exactly conservative and frame
invariant:

    eps_a = |F a0| - 1,  eps_b = |F b0| - 1,  gamma = (F a0 . F b0) / (|F a0| |F b0|)
    W = d E11 H(eps_a) + d E22 H(eps_b) + d nu12 E22 eps_a eps_b + 1/2 G12 gamma^2
    sig_a = dW/deps_a = d E11 h(eps_a) + d nu12 E22 eps_b,  tau = G12 gamma,
    d = 1 / (1 - nu12 nu21)

h is the along-yarn response: linear (h = eps) by default, so a yarn pulled along its axis
carries T = E A eps as in Smith's theory. Two options describe a dry weave:
  - crimp toe eps_t > 0: stiffness rising linearly from 0 to E over 0 <= eps < eps_t
    (h = eps^2 / (2 eps_t)), then h = eps - eps_t / 2: the yarns straighten (decrimp) before
    they stretch; the curve is offset by eps_t / 2 at full stiffness.
  - compression ratio r in [0, 1]: h = r eps for eps < 0 (r = 0: yarns buckle, no compression).

Parameter record: :class:`taichifab.homogenise.MembraneProps` (kg/m^3, m, Pa), built on the numpy
side (homogenisation, the scene's materials). Failure (the strength, the criterion, its strain
limit) is read by the element's failure test (failure.py); the wave speed by its stable step.
"""

from ..backend import ti
from ..failure import FAILURE_IDS

LAW_ID = "fabric_membrane"

PARAMETERS = {
    "E11": lambda p: p.E11,                      # Pa, along material axis 1 (warp)
    "E22": lambda p: p.E22,                      # Pa, along axis 2 (weft)
    "G12": lambda p: p.G12,                      # Pa, in-plane shear
    "nu12": lambda p: p.nu12,                    # -
    "toe_strain": lambda p: p.toe_strain,        # -, crimp toe (0: linear from zero strain)
    "compression_ratio": lambda p: p.compression_ratio,  # -, stiffness fraction in compression
    "strength": lambda p: p.strength or 0.0,     # Pa, failure stress (0: no failure)
    "failure_kind": lambda p: FAILURE_IDS[p.failure],  # -, which criterion reads it (failure.py)
    "failure_strain": lambda p: p.failure_strain or 0.0,  # -, the fibre_strain criterion's limit
    "fibre_axes": lambda p: p.fibre_axes,        # -, 1: only axis 1 is a fibre (a yarn), 2: both
    "wave_speed": lambda p: p.wave_speed,        # m/s, fastest plane-stress wave (stable step)
}
"""The record's values the kernels read: table field name -> value of a MembraneProps."""


@ti.func
def yarn_response(eps, toe, compression):
    """(h, H): stress per modulus and energy per modulus of one yarn direction, -."""
    h = eps
    big_h = 0.5 * eps * eps
    if eps < 0.0:
        h = compression * eps
        big_h = 0.5 * compression * eps * eps
    elif toe > 0.0:
        if eps < toe:
            h = eps * eps / (2.0 * toe)
            big_h = eps * eps * eps / (6.0 * toe)
        else:
            h = eps - 0.5 * toe
            big_h = toe * toe / 6.0 + 0.5 * (eps * eps - toe * toe) - 0.5 * toe * (eps - toe)
    return h, big_h


@ti.func
def orthotropic_membrane_stress(eps_a, eps_b, gamma, E11, E22, G12, nu12, toe, compression):
    """Nominal stresses (sig_a, sig_b, tau), Pa, and strain energy density W, J/m^3."""
    nu21 = nu12 * E22 / E11
    d = 1.0 / (1.0 - nu12 * nu21)
    ha, wa = yarn_response(eps_a, toe, compression)
    hb, wb = yarn_response(eps_b, toe, compression)
    sig_a = d * (E11 * ha + nu12 * E22 * eps_b)
    sig_b = d * (E22 * hb + nu12 * E22 * eps_a)
    tau = G12 * gamma
    energy = d * (E11 * wa + E22 * wb + nu12 * E22 * eps_a * eps_b) + 0.5 * G12 * gamma * gamma
    return sig_a, sig_b, tau, energy


@ti.func
def point_stress(table: ti.template(), i_m, eps_a, eps_b, gamma):
    """The law at one point of material ``i_m`` of ``table``: (sig_a, sig_b, tau) Pa, W J/m^3."""
    return orthotropic_membrane_stress(eps_a, eps_b, gamma, table.E11[i_m], table.E22[i_m], table.G12[i_m],
                                       table.nu12[i_m], table.toe_strain[i_m], table.compression_ratio[i_m])
