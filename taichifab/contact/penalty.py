"""What every penalty pair of the contact shares (node-to-segment in contact.surface, edge pairs in
contact.edges): the pair's reduced mass with clamped and prescribed nodes immovable, its viscous
damping (contact.damping), the velocity a node would end its step with, and Coulomb friction
against the relative tangential velocity of the pair's two points.

A pair is two points, each a weighted set of nodes (a node alone; a segment's closest point; a
point along an edge). Its friction (contact.surface's docstring: against the relative tangential
velocity the step would end with without friction, capped at the force whose impulse stops it)
needs each side's predicted velocity and the pair's inverse mass, sum of w^2 / m over the nodes
of both sides."""

from ..backend import ti
from ..geometry.mesh import BoundaryKind


ALL_FREE = 1.0 - 1e-4
"""A pair point whose free nodes' weights sum to at least this is free (contact.penalty.reduced_mass)."""


@ti.func
def predicted_velocity(model, state, i_n, dt):
    """(inverse mass, velocity at the end of the step under the internal force alone) of a node,
    1/kg and m/s; a fixed or prescribed node keeps its velocity and takes no impulse (inverse mass
    0). dt: the step, s."""
    inv = 0.0
    v = state.node_vel[i_n]
    if mobility(model, i_n) > 0.0:
        inv = 1.0 / model.node_mass[i_n]
        v += state.node_force_int[i_n] * (inv * dt)
    return inv, v


@ti.func
def coulomb_friction(mu, fn, nrm, v_rel, inv_mass, dt):
    """(sliding, friction force on the first point, N) of a pair pressed together by fn, N, along
    the unit normal nrm: mu fn against the relative tangential velocity v_rel, m/s (first point
    less second, predicted to the end of the step), capped at the force whose impulse over dt, s,
    stops it for the pair's inverse mass inv_mass, 1/kg. sliding is False (and the force zero) when
    there is no tangential motion or nothing can take an impulse."""
    v_t = v_rel - v_rel.dot(nrm) * nrm
    speed = v_t.norm()
    sliding = speed > 0.0 and inv_mass > 0.0
    f = ti.Vector([0.0, 0.0, 0.0])
    if sliding:
        ft = ti.min(mu * fn, speed / (inv_mass * dt))
        f = -ft * v_t / speed
    return sliding, f


@ti.func
def mobility(model, i_n):
    """1.0 for a free node; 0.0 for a fixed or prescribed one, which no contact force moves."""
    share = 0.0
    if model.node_boundary[i_n] == BoundaryKind.FREE:
        share = 1.0
    return share


@ti.func
def reduced_mass(m_a, mobile_a, m_b, mobile_b):
    """The reduced mass of a pair of points, kg, for the penalty stiffness k = s m_eff / dt^2: each
    point's mass m (its nodes' masses by their weights, kg) and its mobile share (the weights of
    its free nodes; 1 when all are free). 1 / (mobile_a / m_a + mobile_b / m_b): m_a m_b / (m_a +
    m_b) when both move freely; the moving point's own mass against an immovable one (a clamped
    node: the weighted mass of a fixed node, taken as able to move, made a projectile's corner
    driven into the clamp meet a spring 100 times too soft; docs/hard_cases.md); 0 when neither
    can move. A share within ALL_FREE of 1 is 1 (weights from a closest point sum to 1 only to
    round-off), so pairs of free nodes keep m_a m_b / (m_a + m_b) as it was."""
    m_eff = m_a * m_b / (m_a + m_b)
    if mobile_a < ALL_FREE or mobile_b < ALL_FREE:
        den = mobile_a * m_b + mobile_b * m_a
        m_eff = 0.0
        if den > 0.0:
            m_eff = m_a * m_b / den
    return m_eff


@ti.func
def damped_normal_force(fn, k, m_eff, v_rel_n, damping):
    """N: the pair's normal force, the penalty's fn = k depth (k N/m, m_eff kg) less the viscous
    damping 2 damping sqrt(k m_eff) v_rel_n (damping: the fraction of the spring's critical damping,
    LS-DYNA's VDC / 100; v_rel_n m/s, the first point's velocity less the second's along the
    normal out of the second: positive while they separate), never pulling (at least 0)."""
    return ti.max(fn - 2.0 * damping * ti.sqrt(k * m_eff) * v_rel_n, 0.0)
