"""Verification of the yarn-yarn friction law by its mechanics (contact/surface.py).

The law under test (``_push`` in contact/surface.py): a node of one contact group pressed into a
segment of another takes the penalty force f_n = k delta, k = s m_eff / dt^2 (s = contact.penalty_scale's default, m_eff the
reduced mass of the node and the segment point), and the Coulomb friction

    f_t = min(mu f_n, |v_t*| / ((1/m_node + sum_a w_a^2 / m_a) dt))  against v_t*,

v_t* the relative tangential velocity the step would end with under the other forces alone
(fixed nodes add no inverse mass): at most the force whose impulse stops the relative motion, so
a load below mu f_n sticks and steady sliding feels mu f_n at any speed. The cases load a pair of
straight yarn pieces (geometry.weave.straight_yarn, the fabric's yarn section, 2 elements
across): a free 1 mm upper piece lies along a fixed 3 mm lower one, touching (their centre-line
contact thicknesses meet), and is pressed on it by an **external normal load** N, spread over its
centre-line nodes in proportion to their mass and ramped in smoothly (half cosine) from zero, so
the overlap is whatever the penalty spring needs to carry N (no prescribed overlap). The harness
adds the loads to the nodal forces before each step's forces are assembled (atomic scatter
assembly, which accumulates onto them), so the contact sees them as it sees internal forces (the
solver has no nodal load of its own).

Closed forms:

* ``friction_pull_force``: steady sliding at constant speed V under normal load N needs the pull
  P = mu N (Amontons-Coulomb law of kinetic friction; J. L. Meriam & L. G. Kraige, *Engineering
  Mechanics: Statics*, 7th ed., Wiley 2012, art. 6/3, eq. 6/2: F_k = mu_k N). The upper piece's
  leading end is the puller (prescribed velocity V along x); the pull force is the reaction that
  holds it at V, -(f_int + f_contact) summed over the puller's nodes, averaged over a window of
  steady sliding, at a fast (5 m/s) and a slow (0.05 m/s) pull. (A law capped by the current
  relative velocity alone, f_t = min(mu f_n, m_eff |v_t| / dt), the one before, gave only
  V sum m_eff / dt below V = mu s delta / dt: a viscous drag, not Coulomb's, 35 % of mu N at
  0.05 m/s.)
* ``friction_stick``: a tangential load F = 0.5 mu N below the limit mu N must not slide the
  piece (static friction, the same source, eq. 6/1: F <= mu_s N; static = kinetic here). The
  measure is the slip of the centre of mass over a hold window after the loads are on, over the
  distance the same load moves the unresisted piece from rest over that window, F T^2 / (2 M).
  A law resisting only the relative velocity of the last step (the one before) does not stick:
  it creeps at the fixed point of v_{n+1/2} = v_{n-1/2} + (F_i - m_eff,i v_{n-1/2} / dt) dt / m_i,

      v_creep = F dt / sum_i m_eff,i,

  0.066 m/s here (measured 0.0660025). The case reports the measured slip against a chosen
  threshold of 1e-6 of the unresisted motion (round-off and residual elastic vibration, far below
  any sliding) and, in its note, the same harness run on the elastic-stick law of
  contact/analytic.py (a tangential spring of the penalty stiffness, its trial force returned to
  mu f_n: LS-DYNA's friction, J. O. Hallquist, *LS-DYNA Theory Manual*, LSTC 2006, contact
  chapter, friction section), which deflects F / sum k and then holds.
* ``friction_block_stopping_distance``: the piece, at rest under the normal load, is given a
  tangential speed v and slides to rest against the constant friction mu N: by the work-energy
  principle (Meriam & Kraige, *Engineering Mechanics: Dynamics*, 7th ed., Wiley 2012, art. 3/6,
  eq. 3/15: U = Delta T) its centre of mass stops after d = v^2 / (2 mu g_eff), g_eff = N / M,
  M the piece's mass.
* ``friction_dissipation``: in the same run, the frictional work the solver reports
  (``friction_work``, the energy account a run's ``history/energy/friction_J`` shows) must equal the
  kinetic energy the piece lost, M v^2 / 2 (the same work-energy principle: the normal load does
  no work while the piece slides flat). It checks the account, which the energy balance does not
  use (that takes the contact forces' own work).

Units: SI throughout (m, s, kg, N).
"""

import functools
import math

import numpy as np

from .case import CaseResult, ReferenceKind
from .harness import default_penalty_scale

UPPER_LENGTH = 1e-3  # m, the loaded (upper) yarn piece
LOWER_LENGTH = 3e-3  # m, the fixed (lower) yarn piece
RAMP_STEPS = 400  # steps of the half-cosine load ramp (the penalty spring's period is 2 pi / sqrt(s) steps: 9 at s = 0.5)


PENALTY_SCALE = default_penalty_scale()  # the harness's contact.penalty_scale: the solver's default, -


def _default_mu() -> float:
    from ..config import load_config

    return float(load_config().scene.contact.friction)


@functools.lru_cache(maxsize=None)
def _kernels():
    """The harness kernels (made once, on first use: Taichi only through the backend)."""
    from ..backend import ti

    @ti.kernel
    def add_loads(model: ti.template(), state: ti.template(), normal: ti.template(), tangential: ti.template(),
                  n_scale: ti.f64, t_scale: ti.f64):
        """node_force_int += n_scale * normal + t_scale * tangential (external nodal loads, N)."""
        for i in range(model.node_count):
            f = n_scale * ti.cast(normal[i], ti.f64) + t_scale * ti.cast(tangential[i], ti.f64)
            state.node_force_int[i] += ti.cast(f, state.node_force_int.dtype)

    @ti.kernel
    def tally(model: ti.template(), state: ti.template(), puller: ti.template(), upper: ti.template(),
              out: ti.template()):
        """Accumulate the puller's reaction along x (out[0]), the friction (out[1], x) and the
        normal force (out[2], z) of the contact on the upper piece, N; out[3] counts steps."""
        for i in range(model.node_count):
            if puller[i] != 0:
                out[0] += -ti.cast(state.node_force_int[i][0] + state.node_force_contact[i][0], ti.f64)
            if upper[i] != 0:
                out[1] += ti.cast(state.node_force_contact[i][0], ti.f64)
                out[2] += ti.cast(state.node_force_contact[i][2], ti.f64)
        out[3] += 1.0

    return add_loads, tally


def _ramp(step: int) -> float:
    """Half-cosine ramp from 0 to 1 over RAMP_STEPS steps, then 1."""
    return 1.0 if step >= RAMP_STEPS else 0.5 * (1.0 - math.cos(math.pi * step / RAMP_STEPS))


class FrictionPair:
    """A free upper yarn piece pressed on a fixed lower one by external loads.

    mu: friction coefficient, -; pull_speed: m/s, the upper piece's leading end (x max) moves at
    this velocity along x and every upper node starts at it (None: no puller, all at rest);
    counterface: 'yarn' (the fixed lower yarn, the single-surface contact's law) or 'analytic'
    (instead of it, the flat nose of a rigid analytic cylinder of 1000 kg, r = 5 mm, at z = 0:
    contact/analytic.py's elastic-stick Coulomb law, for comparison).
    Attributes: model, state, integ; upper (N,) bool; loaded: ids of the upper centre-line free
    nodes that carry the loads; puller: ids of the prescribed nodes; mass: upper mass M, kg.
    """

    def __init__(self, mu: float, arch: str = "cpu", precision: str = "f64", pull_speed: float | None = None,
                 counterface: str = "yarn"):
        from .. import backend
        from ..features import Features
        from ..geometry.mesh import BoundaryKind, concatenate
        from ..geometry.weave import straight_yarn
        from ..homogenise import yarn_material
        from .harness import _default_fabric, _yarn_spec

        if counterface not in ("yarn", "analytic"):
            raise ValueError("counterface must be 'yarn' or 'analytic'")
        analytic = counterface == "analytic"
        spec = _yarn_spec()
        lower = straight_yarn(spec, LOWER_LENGTH)
        upper = straight_yarn(spec, UPPER_LENGTH)
        lower.node_boundary[:] = BoundaryKind.FIXED
        # touching: the centre-line contact half thicknesses of the two pieces meet (analytic:
        # the upper's centre-line half thickness on the nose at z = 0)
        lower_half = 0.0 if analytic else 0.5 * lower.node_contact_thickness.max()
        upper.node_position[:, 2] += 0.5 * upper.node_contact_thickness.max() + lower_half
        upper.quad_yarn[:] = 1  # another yarn than the lower one (same ply), so the two may touch
        x_up, y_up = upper.node_position[:, 0], upper.node_position[:, 1]
        front = np.isclose(x_up, x_up.max())
        if pull_speed is not None:
            upper.node_boundary[front] = BoundaryKind.PRESCRIBED
            upper.node_prescribed_velocity[front] = [pull_speed, 0.0, 0.0]
        mesh = upper if analytic else concatenate([lower, upper])
        n_low = 0 if analytic else lower.node_count
        self.upper = np.zeros(mesh.node_count, bool)
        self.upper[n_low:] = True
        centre = np.isclose(y_up, 0.0, atol=1e-12) & (upper.node_boundary == BoundaryKind.FREE)
        self.loaded = n_low + np.flatnonzero(centre)
        self.puller = n_low + np.flatnonzero(upper.node_boundary == BoundaryKind.PRESCRIBED)
        self.mu = float(mu)

        backend.init(arch, precision)
        from ..contact.identity import contact_identity
        from ..contact.surface import SurfaceContact
        from ..geometry.projectile import AnalyticShape, RigidShape
        from ..integrator import Integrator
        from ..model import ContactParams, build_model
        from ..state import State

        prescribed = pull_speed is not None
        shape = AnalyticShape.CYLINDER if analytic else None
        features = Features.of(has_contact=analytic, has_self_contact=not analytic, has_friction=mu > 0.0,
                               has_prescribed=prescribed, projectile_kind="analytic_rigid" if analytic else "none",
                               analytic_shape=shape, force_assembly="scatter", precision=precision)
        material = yarn_material(_default_fabric())
        nose = RigidShape(AnalyticShape.CYLINDER, 5e-3, 1e-3, 0.1e-3, 1000.0) if analytic else None
        self.model = build_model(mesh, [material], features, hourglass_coefficient=0.05, projectile=nose,
                                 contact=ContactParams(mu, PENALTY_SCALE) if analytic else None)
        self.state = State(self.model)
        surface = None
        if analytic:
            self.state.set_projectile((0.0, 0.0, -nose.half_length), (0.0, 0.0, 0.0))
        else:
            surface = SurfaceContact(self.model, contact_identity(mesh), None, PENALTY_SCALE, mu)
        self.integ = Integrator(self.model, self.state, surface)
        m = self.model.node_mass_np
        self.node_mass = m
        self.mass = float(m[self.upper].sum())
        # load pattern: the centre-line free nodes, in proportion to their mass (sums to 1)
        w = np.zeros(mesh.node_count)
        w[self.loaded] = m[self.loaded] / m[self.loaded].sum()
        ti = backend.ti
        real = backend.real
        self._normal = ti.Vector.field(3, real, shape=mesh.node_count)
        self._tangential = ti.Vector.field(3, real, shape=mesh.node_count)
        backend.load(self._normal, np.outer(w, [0.0, 0.0, -1.0]))
        backend.load(self._tangential, np.outer(w, [1.0, 0.0, 0.0]))
        self._puller_mask = ti.field(ti.i32, shape=mesh.node_count)
        self._upper_mask = ti.field(ti.i32, shape=mesh.node_count)
        mask = np.zeros(mesh.node_count, np.int32)
        mask[self.puller] = 1
        backend.load(self._puller_mask, mask)
        backend.load(self._upper_mask, self.upper.astype(np.int32))
        self.sums = ti.field(ti.f64, shape=4)
        # the segment point under an upper centre-line node is interpolated between interior
        # lower centre-line nodes, all of one mass (the analytic nose: infinite, m_eff = m_i)
        x_low = lower.node_position
        low_centre = np.isclose(x_low[:, 1], 0.0, atol=1e-12) & (np.abs(x_low[:, 0]) < 0.5 * LOWER_LENGTH - 1e-9)
        self.lower_centre_mass = math.inf if analytic else float(np.median(m[:n_low][low_centre]))
        if pull_speed is not None:
            v = np.zeros((mesh.node_count, 3))
            v[self.upper] = [pull_speed, 0.0, 0.0]
            self.state.set_node_velocity(v)
        self.steps = 0

    def step(self, normal: float, tangential: float = 0.0, measure: bool = False) -> None:
        """One step with the external normal load ``normal`` (N, pressing down) and tangential
        load ``tangential`` (N, along +x) on the loaded nodes; ``measure``: add this step's
        forces to :attr:`sums`."""
        add_loads, tally = _kernels()
        # scatter assembly accumulates the element forces onto node_force_int (zeroed by the
        # update): loads added first are there when the contact reads the internal forces
        add_loads(self.model, self.state, self._normal, self._tangential, float(normal), float(tangential))
        self.integ.forces()
        if measure:
            tally(self.model, self.state, self._puller_mask, self._upper_mask, self.sums)
        self.integ.advance()
        self.steps += 1

    def mean_sums(self) -> dict:
        """Averages of the tallied forces (N) over the measured steps."""
        s = self.sums.to_numpy()
        n = max(s[3], 1.0)
        return dict(pull=s[0] / n, friction=-s[1] / n, normal=s[2] / n, steps=int(s[3]))

    def centre_of_mass_x(self) -> float:
        """Mass-weighted mean x displacement of the upper piece, m."""
        u = self.state.node_disp.to_numpy()[self.upper, 0]
        m = self.node_mass[self.upper]
        return float(np.dot(m, u) / m.sum())

    def effective_mass_sum(self) -> float:
        """sum over the loaded nodes of the reduced mass m_i m_s / (m_i + m_s), kg (m_s: the
        lower centre-line node mass), the m_eff of the law in contact/surface.py."""
        m = self.node_mass[self.loaded]
        ms = self.lower_centre_mass
        return float(np.sum(m)) if math.isinf(ms) else float(np.sum(m * ms / (m + ms)))

    @property
    def dt(self) -> float:
        return float(self.state.dt[None])


# --------------------------------------------------------------------------- pull force


def pull_force(mu: float, normal: float, arch: str = "cpu", precision: str = "f64", speed: float = 5.0,
               settle_steps: int = 300, window_steps: int = 1500) -> dict:
    """Steady sliding pull (N) of the upper piece dragged at ``speed`` (m/s) under ``normal`` (N).

    The normal load ramps in over RAMP_STEPS steps while the piece already slides at ``speed``;
    after ``settle_steps`` more, the puller's reaction is averaged over ``window_steps`` steps
    (many periods of the piece's longitudinal vibration, 2 L / c = 0.26 us, about 20 steps).
    Returns pull, friction and normal force (N, means over the window), the window's duration
    (s), cap_ratio, the friction cap m_eff V / dt over mu f_n at the mean nodal load (below 1 the
    cap binds and the law gives the velocity-limited sum of the caps, cap_force = V sum m_eff / dt,
    instead of mu N), and dt (s)."""
    pair = FrictionPair(mu, arch, precision, pull_speed=speed)
    for k in range(RAMP_STEPS + settle_steps):
        pair.step(normal * _ramp(k))
    t0 = float(pair.state.time[None])
    for _ in range(window_steps):
        pair.step(normal, measure=True)
    out = pair.mean_sums()
    out["duration"] = float(pair.state.time[None]) - t0
    # cap m_eff V / dt over mu f_n at the mean per-node load: > 1 means the cap does not bind
    m_eff = pair.effective_mass_sum() / len(pair.loaded)
    out["cap_ratio"] = m_eff * speed / pair.dt / (mu * normal / len(pair.loaded))
    out["cap_force"] = pair.effective_mass_sum() * speed / pair.dt  # sum of the caps, N
    out["dt"] = pair.dt
    return out


@functools.lru_cache(maxsize=None)
def default_pull(arch: str) -> dict:
    """The pull run of ``friction_pull_force`` (default mu, N = 1 N, 5 m/s), made once per process:
    ``friction_coefficient`` reads the same run."""
    return pull_force(_default_mu(), 1.0, arch)


def case_friction_pull_force(arch: str) -> CaseResult:
    mu, normal = _default_mu(), 1.0
    r = default_pull(arch)
    return CaseResult("friction_pull_force", mu * normal, r["pull"], 0.02, "N",
                      f"1 mm yarn piece pressed on a fixed yarn by N = {normal:g} N, pulled at 5 m/s, mu = {mu:g}; "
                      f"mean over {r['duration'] * 1e6:.3g} us of steady sliding; mean contact normal force "
                      f"{r['normal']:.5g} N, friction {r['friction']:.5g} N; cap / (mu f_n) = {r['cap_ratio']:.3g}")


def case_friction_coefficient(arch: str) -> CaseResult:
    """The friction coefficient the yarn-yarn contact realises in steady sliding: the pull force
    over the contact's normal force in the run of ``friction_pull_force`` (a stable name kept for
    scripts; it used to divide the law's two terms, which could not fail)."""
    mu = _default_fabric_friction()
    r = default_pull(arch)
    return CaseResult("friction_coefficient", mu, r["pull"] / r["normal"], 0.02, "-",
                      "pull force / contact normal force of a yarn piece pressed on a yarn by 1 N and pulled "
                      "at 5 m/s (the friction_pull_force run)")


def _default_fabric_friction() -> float:
    from ..config import load_config

    return load_config().scene.contact.friction


# --------------------------------------------------------------------------- stick


def stick_slip(mu: float, normal: float, load_ratio: float = 0.5, arch: str = "cpu", precision: str = "f64",
               hold_steps: int = 1500, counterface: str = "yarn") -> dict:
    """Slip of the free upper piece under the normal load ``normal`` (N) and a tangential load
    ``load_ratio`` mu ``normal`` below the friction limit, both ramped in together.

    Returns: slip (m), the centre of mass's displacement over the ``hold_steps`` steps after the
    ramp; free (m), F T^2 / (2 M), the unresisted piece's motion from rest over that hold;
    friction_work (J), the friction account's growth over the hold; creep_speed (m/s) measured
    over the second half of the hold and creep_expected, the law's
    fixed point F dt / sum m_eff; slip_ramp (m) during the ramp; duration T (s). ``counterface``:
    see :class:`FrictionPair` ('analytic': the elastic-stick law of contact/analytic.py, whose
    expected elastic deflection is about F / sum k, k = s m_i / dt^2).
    """
    pair = FrictionPair(mu, arch, precision, counterface=counterface)
    force = load_ratio * mu * normal
    for k in range(RAMP_STEPS):
        s = _ramp(k)
        pair.step(normal * s, force * s)
    x0 = pair.centre_of_mass_x()
    t0 = float(pair.state.time[None])
    friction0 = float(pair.state.friction_work[None])
    for _ in range(hold_steps // 2):
        pair.step(normal, force)
    x_half, t_half = pair.centre_of_mass_x(), float(pair.state.time[None])
    for _ in range(hold_steps - hold_steps // 2):
        pair.step(normal, force)
    x1, t1 = pair.centre_of_mass_x(), float(pair.state.time[None])
    duration = t1 - t0
    return dict(slip=x1 - x0, free=force * duration**2 / (2.0 * pair.mass), slip_ramp=x0,
                friction_work=float(pair.state.friction_work[None]) - friction0,
                creep_speed=(x1 - x_half) / (t1 - t_half),
                creep_expected=force * pair.dt / pair.effective_mass_sum(),
                stick_deflection=force * pair.dt**2 / (PENALTY_SCALE * pair.effective_mass_sum()),
                duration=duration, force=force, dt=pair.dt)


STICK_TOLERANCE = 1e-6  # slip / unresisted motion: round-off and residual elastic vibration


def case_friction_stick(arch: str) -> CaseResult:
    mu, normal = _default_mu(), 1.0
    r = stick_slip(mu, normal, arch=arch)
    ref = stick_slip(mu, normal, arch=arch, counterface="analytic")
    return CaseResult("friction_stick", 0.0, r["slip"] / r["free"], STICK_TOLERANCE, "slip / unresisted motion",
                      f"tangential load 0.5 mu N = {r['force']:.3g} N under N = {normal:g} N held "
                      f"{r['duration'] * 1e6:.3g} us: slip {r['slip'] * 1e9:.4g} nm against {r['free'] * 1e6:.4g} um "
                      f"unresisted (a law capped by the current velocity alone would creep at "
                      f"{r['creep_expected']:.3g} m/s). The elastic-stick law of contact/analytic.py in the same harness: slip / unresisted "
                      f"{ref['slip'] / ref['free']:.2g}, elastic deflection {ref['slip_ramp'] * 1e9:.4g} nm "
                      f"(F / sum k = {ref['stick_deflection'] * 1e9:.4g} nm)",
                      kind=ReferenceKind.THRESHOLD)


# --------------------------------------------------------------------------- stopping distance


def stopping_distance(mu: float, normal: float, speed: float, arch: str = "cpu", precision: str = "f64",
                      settle_steps: int = 100, check_every: int = 10) -> dict:
    """Distance (m) the upper piece's centre of mass slides after it is given ``speed`` (m/s)
    along x while resting under the normal load ``normal`` (N); the expected v^2 / (2 mu N / M).

    The load is ramped in with the piece at rest; then every upper node's x velocity is raised by
    ``speed`` and the run goes on until the centre of mass's velocity has fallen to 1e-3
    ``speed`` (checked every ``check_every`` steps; the piece then stays put, vibrating by a few
    nm) or three times the expected stopping time has passed.
    """
    from .. import backend

    pair = FrictionPair(mu, arch, precision)
    for k in range(RAMP_STEPS + settle_steps):
        pair.step(normal * _ramp(k))
    v = pair.state.node_vel.to_numpy()
    v[pair.upper, 0] += speed
    backend.load(pair.state.node_vel, v)
    m_all = pair.node_mass[pair.upper]
    v_up = pair.state.node_vel.to_numpy()[pair.upper]
    kinetic0 = 0.5 * float(np.sum(m_all * np.sum(v_up**2, axis=1)))
    friction0 = float(pair.state.friction_work[None])
    x0, t0 = pair.centre_of_mass_x(), float(pair.state.time[None])
    g_eff = normal / pair.mass
    expected = speed**2 / (2.0 * mu * g_eff)
    t_stop = speed / (mu * g_eff)
    m = pair.node_mass[pair.upper]
    stopped = False
    while float(pair.state.time[None]) - t0 < 3.0 * t_stop:
        for _ in range(check_every):
            pair.step(normal)
        if np.dot(m, pair.state.node_vel.to_numpy()[pair.upper, 0]) / m.sum() < 1e-3 * speed:
            stopped = True
            break
    v_up = pair.state.node_vel.to_numpy()[pair.upper]
    kinetic = 0.5 * float(np.sum(m_all * np.sum(v_up**2, axis=1)))
    return dict(distance=pair.centre_of_mass_x() - x0, expected=expected, stopped=stopped,
                kinetic_lost=kinetic0 - kinetic, friction_work=float(pair.state.friction_work[None]) - friction0,
                time=float(pair.state.time[None]) - t0, t_stop=t_stop, g_eff=g_eff, mass=pair.mass, dt=pair.dt)


@functools.lru_cache(maxsize=None)
def _default_stop(arch: str) -> dict:
    """The stopping run both stopping cases read (mu the default, N = 0.2 N, 15 m/s)."""
    return stopping_distance(_default_mu(), 0.2, 15.0, arch)


def case_friction_block_stopping_distance(arch: str) -> CaseResult:
    mu, normal, speed = _default_mu(), 0.2, 15.0
    r = _default_stop(arch)
    return CaseResult("friction_block_stopping_distance", r["expected"] * 1e6, r["distance"] * 1e6, 0.02, "um",
                      f"1 mm yarn piece ({r['mass'] * 1e9:.4g} ug) at {speed:g} m/s under N = {normal:g} N "
                      f"(g_eff = {r['g_eff']:.4g} m/s^2, mu = {mu:g}) on a fixed yarn; v^2 / (2 mu g_eff); "
                      f"{'stopped' if r['stopped'] else 'NOT stopped'} after {r['time'] * 1e6:.3g} us "
                      f"(v / (mu g_eff) = {r['t_stop'] * 1e6:.3g} us)")


def case_friction_dissipation(arch: str) -> CaseResult:
    r = _default_stop(arch)
    return CaseResult("friction_dissipation", r["kinetic_lost"] * 1e6, r["friction_work"] * 1e6, 0.02, "uJ",
                      f"the run of friction_block_stopping_distance: frictional work reported while the piece "
                      f"slides to rest against the kinetic energy it lost, M v^2 / 2 "
                      f"({'stopped' if r['stopped'] else 'NOT stopped'})")


CASES = {
    "friction_pull_force": case_friction_pull_force,
    "friction_stick": case_friction_stick,
    "friction_block_stopping_distance": case_friction_block_stopping_distance,
    "friction_dissipation": case_friction_dissipation,
}
