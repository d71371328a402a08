"""Failure criteria as Taichi point functions; erosion.py acts on what they flag."""

from .backend import ti


@ti.func
def max_principal_stress_2d(sig_a, sig_b, tau):
    """Largest principal value of the in-plane stress [[sig_a, tau], [tau, sig_b]], Pa."""
    mean = 0.5 * (sig_a + sig_b)
    radius = ti.sqrt((0.5 * (sig_a - sig_b)) ** 2 + tau * tau)
    return mean + radius
