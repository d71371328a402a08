"""Smith, McCrackin & Schiefer (1958): transverse impact of a straight linear-elastic yarn.

A yarn struck transversely at constant speed V carries, behind the longitudinal front, the
strain eps given by  V = c sqrt(2 eps sqrt(eps (1 + eps)) - eps^2), and a transverse (kink)
wave that moves in the laboratory frame at  U = c (sqrt(eps (1 + eps)) - eps)
(c sqrt(eps / (1 + eps)) in material coordinates). c = sqrt(E / rho).
"""

from __future__ import annotations

import math


def impact_speed(strain: float, c: float) -> float:
    """Impact speed V (m/s) that produces ``strain`` in a yarn of wave speed c (m/s)."""
    e = strain
    return c * math.sqrt(2.0 * e * math.sqrt(e * (1.0 + e)) - e * e)


def strain(velocity: float, c: float) -> float:
    """Strain behind the longitudinal front for impact speed ``velocity`` (m/s), by bisection."""
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if impact_speed(mid, c) < velocity:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def kink_speed_lab(velocity: float, c: float) -> float:
    """Transverse wave speed in the laboratory frame, m/s."""
    e = strain(velocity, c)
    return c * (math.sqrt(e * (1.0 + e)) - e)


def critical_velocity(failure_strain: float, c: float) -> float:
    """Impact speed at which the yarn breaks at once (strain reaches failure), m/s."""
    return impact_speed(failure_strain, c)
