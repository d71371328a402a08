"""The length of the next step, s: the element stable step x safety, bounded by the contact.

The element blocks atomic-min their own stable step into ``state.dt_stable`` every step; the
integrator takes ``time_step_safety`` of it (or the scene's fixed step). A penalty contact adds a
second bound, on the penetration rather than on stability. A node struck by a face at relative
speed v enters up to v dt deep before the penalty first acts, and the spring k = s m_eff / dt^2
(s = contact.penalty_scale, omega dt = sqrt(s)) then compresses it v / omega = v dt / sqrt(s)
more before it moves with the face: the largest depth is about (1 + 1/sqrt(s)) v dt, 2.41 v dt
at s = 0.5 (measured 2.1-2.7 v dt on the yarns' edges: docs/hard_cases.md, penetration). Held to
``contact.penetration_limit`` of the thinnest contact half thickness h_min,

    dt <= L / |v_projectile|,   L = penetration_limit / (1 + 1/sqrt(s)) x h_min  (m),

with the projectile's speed standing for the fastest approach (the fabric starts at rest; ply
against ply closes no faster, and their pair thickness is twice h_min): the larger of its
centre's speed and its fastest node's, since a meshed projectile yawed, spinning or ringing in its
one-point hexahedra' hourglass modes moves some nodes faster than its centre. L / v is set from the
projectile's velocity at the end of each step (``advance_clock``), so every kernel of the next
step reads the same step. It binds only while the projectile is fast for the mesh: on the 2 x 3
yarn mesh (h_min 17.2 um, element step 28.6 ns) from about 100 m/s.

The projectile's speed is not the fastest approach once the fabric moves: a node thrown between
the projectile and the next yarns, or a broken yarn's end snapping back, can strike at several
times it. With ``contact.step_bound: pairs`` every pair of the single-surface contact in contact
also bounds the step it is in (contact.surface._pair_step_bound, an atomic min into
``state.dt_pairs`` before the update reads it): dt <= fraction x (h_node + h_segment) / v_approach,
v_approach the pair's normal closing speed, fraction = penetration_limit / (1 + 1/sqrt(s))
(:func:`pair_step_fraction`). It reacts in the step in which the pair is first found touching,
so it bounds the spring's compression (the 1/sqrt(s) part), not the first step's entry. Only a
pair whose bound is below the free step (elements, projectile) binds, and only its spring
follows the short step (k = s m / dt^2 with the step it is in, stiff enough to hold it);
every other pair's spring is sized for the free step of the step before (state.dt_free_prev), so
a fall of the step does not stiffen the pairs resting pressed in. The step then grows back by at
most :data:`PAIR_BOUND_STEP_GROWTH` a step.
"""


import math

import numpy as np

from .backend import ti

HUGE_TIME_STEP = 1.0  # s; "no element has reported a stable step yet"

PAIR_BOUND_STEP_GROWTH = 1.1
"""The most a step may exceed the one before, a ratio, while the contact's pairs bound the step
(contact.step_bound: pairs). A pair's penalty spring is s m / dt_prev^2: after a short step it is
stiff, and a step that jumped straight back up would take it past its stability limit
(omega dt = sqrt(s) dt / dt_prev < 2; the first try, without a cap, went unstable within 14 us)."""


def pair_step_fraction(penalty_scale: float, penetration_limit: float) -> float:
    """penetration_limit / (1 + 1/sqrt(s)), -: the step times the approach speed, as a fraction of
    the contact thickness it may close, that keeps the penetration within the limit."""
    return float(penetration_limit / (1.0 + 1.0 / math.sqrt(penalty_scale)))


def contact_step_length(contact, fabric_half_thickness: np.ndarray) -> float:
    """L, m (0.0: no contact bound on the step) for model.ContactParams ``contact`` (None: no
    contact) and the fabric nodes' contact half thicknesses, m."""
    if contact is None or contact.penetration_limit is None:
        return 0.0
    h = np.asarray(fabric_half_thickness, dtype=np.float64)
    h = h[h > 0.0]
    if h.size == 0:
        return 0.0
    return pair_step_fraction(contact.penalty_scale, contact.penetration_limit) * float(h.min())


@ti.func
def free_time_step(model: ti.template(), state: ti.template()):
    """s: safety x the element stable step, at most the projectile's contact bound (state.dt_contact)."""
    dt = state.dt_stable[None] * model.time_step_safety
    if ti.static(model.contact_step_length > 0.0):
        dt = ti.min(dt, state.dt_contact[None])
    return dt


@ti.func
def planned_time_step(model: ti.template(), state: ti.template(), fixed: ti.template()):
    """dt^{n+1/2}, s: the free step (:func:`free_time_step`), with contact.step_bound pairs at most
    the pairs' bound (state.dt_pairs) and PAIR_BOUND_STEP_GROWTH times the last step; or the
    scene's fixed step."""
    dt = free_time_step(model, state)
    if ti.static(model.step_growth_limit > 0.0):
        dt = ti.min(dt, state.dt_pairs[None])
        if state.dt_prev[None] > 0.0:
            dt = ti.min(dt, model.step_growth_limit * state.dt_prev[None])
    if ti.static(fixed):
        dt = model.fixed_time_step
    return dt


@ti.func
def set_contact_step(model: ti.template(), state: ti.template()):
    """state.dt_contact for the next step from the projectile's speed now, the fastest of its
    centre's and its nodes' (state.projectile_node_speed: a meshed projectile's nodes move faster
    than its centre when it spins or its elastic hexahedra ring); call once a step, after every
    kernel that reads the step."""
    if ti.static(model.contact_step_length > 0.0):
        speed = ti.max(state.projectile_vel[None].norm(), ti.f64(state.projectile_node_speed[None]))
        bound = ti.f64(HUGE_TIME_STEP)
        if speed > 0.0:
            bound = ti.min(model.contact_step_length / speed, bound)
        state.dt_contact[None] = ti.cast(bound, state.dt_contact.dtype)  # f64 arithmetic, stored at the step's precision
        state.projectile_node_speed[None] = 0.0


@ti.func
def gather_projectile_node_speed(model: ti.template(), state: ti.template()):
    """The largest speed of a meshed projectile's nodes into state.projectile_node_speed, m/s
    (a top-level loop of the kernel that calls set_contact_step, before it)."""
    if ti.static(model.contact_step_length > 0.0 and model.node_count > model.fabric_node_count):
        for i_n in range(model.fabric_node_count, model.node_count):
            ti.atomic_max(state.projectile_node_speed[None], state.node_vel[i_n].norm())
