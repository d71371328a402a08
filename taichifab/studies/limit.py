"""The ballistic-limit search: bracket, k-section, residual points; pure logic over ``evaluate``.

``evaluate(velocities_m_s) -> list[RunOutcome]`` runs (or reads) one run per velocity; the search
never starts a process itself, so it is tested with synthetic outcomes (tests/test_limit_search.py).

0. **Runs already made.** ``known`` outcomes (the scene's runs the store already holds) are read
   into the search, as a round of kind 'stored' (free: the store answers), when they spare runs:
   instead of a first round that would run velocities outside the bracket they already make
   (a search restarted with a bracket the earlier runs passed: only the given velocities inside
   their bracket are run), and instead of an expansion round that would run new velocities when
   with them the bracket closes. A round whose velocities are all known is run from the store as
   it is, so a search started again with the arguments of a search that began without stored
   runs replays itself, round for round. (One that began with a 'stored' round reads, started
   again, every run stored since in that round: the same V0 and V100, fewer rounds.) Known runs
   with a zone of mixed results (a perforation below a stop) are not used this way.
1. **Bracket.** Evaluate the given velocities, or, with none, ``k`` velocities spread
   geometrically over [guess / r, guess * r] (one velocity, the guess, when k = 1); r =
   ``expand_factor``. While every outcome is stopped, evaluate k velocities above the highest,
   at factors r, r^2, ... r^k; while every outcome is perforated, k below the lowest. After
   ``max_expansions`` such rounds, or at the velocity bounds, stop with :class:`SearchError`.
2. **k-section.** With V0 the highest stopped velocity and V100 the lowest perforating one,
   evaluate ``k`` velocities evenly inside (V0, V100) (k = the executor's workers) and repeat until
   V100 - V0 <= ``tol_m_s``. Each round divides the bracket by k + 1: more workers, fewer rounds.
3. **Residual points** (optional): velocities above V100 (``residual_factors`` times V100, or a
   list of velocities) whose residual velocities feed the Recht-Ipson fit.

Non-monotone outcomes (a perforation below a stop) are reported, not hidden: V0 and V100 keep
their definitions (highest stopped, lowest perforating), so then V100 < V0, and
``mixed_zone_m_s`` = (V100, V0) is the zone of mixed results; bisection cannot narrow such a zone,
so the k-section stops there.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

from .api import RunOutcome

V_MIN_M_S = 1.0
"""Lowest velocity the bracket expansion tries, m/s."""
V_MAX_M_S = 3000.0
"""Highest velocity the bracket expansion tries, m/s (the scene schema's bound on velocity_m_s)."""
VELOCITY_DIGITS = 2
"""Search velocities are rounded to 0.01 m/s: readable names, and equal velocities are one run."""
RESIDUAL_SPAN = (1.1, 1.5)
"""Residual points lie at multiples of V100 spread geometrically over this span (Recht-Ipson
needs points well above V_bl); see :func:`residual_factors`."""


class SearchError(RuntimeError):
    """The search could not bracket the limit (every run stopped, or every run perforated)."""


@dataclass
class Round:
    """One round of the search: ``kind`` 'stored', 'bracket', 'expand', 'section' or 'residual'; the
    velocities evaluated (m/s) and the bracket after it (V0, V100 in m/s, None until found)."""

    kind: str
    velocities_m_s: list[float]
    v0_m_s: float | None
    v100_m_s: float | None


@dataclass
class LimitSearch:
    """The result of a search. v0_m_s highest stopped, v100_m_s lowest perforating velocity (m/s);
    outcomes every run in evaluation order; rounds; runs (count); wall_time_s; converged when
    V100 - V0 <= tol_m_s with monotone outcomes; monotone False when a perforation lies below a stop, with
    mixed_zone_m_s = (V100, V0) then; tol_m_s the tolerance asked for."""

    v0_m_s: float | None
    v100_m_s: float | None
    outcomes: list[RunOutcome]
    rounds: list[Round]
    wall_time_s: float
    tol_m_s: float
    converged: bool = False
    monotone: bool = True
    mixed_zone_m_s: tuple[float, float] | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def runs(self) -> int:
        return len(self.outcomes)

    @property
    def width_m_s(self) -> float | None:
        """V100 - V0, m/s (negative in a zone of mixed results)."""
        if self.v0_m_s is None or self.v100_m_s is None:
            return None
        return self.v100_m_s - self.v0_m_s


def residual_factors(n: int) -> tuple[float, ...]:
    """``n`` multiples of V100 for the residual points: geometric over RESIDUAL_SPAN (n = 3:
    1.1, 1.28, 1.5; n = 1: their middle, 1.28)."""
    lo, hi = RESIDUAL_SPAN
    if n < 1:
        return ()
    if n == 1:
        return (math.sqrt(lo * hi),)
    return tuple(lo * (hi / lo) ** (i / (n - 1)) for i in range(n))


def bracket_of(outcomes: Sequence[RunOutcome]) -> tuple[float | None, float | None]:
    """(V0 highest stopped, V100 lowest perforating), m/s; None where there is none."""
    stops = [o.velocity_m_s for o in outcomes if not o.perforated]
    perfs = [o.velocity_m_s for o in outcomes if o.perforated]
    return (max(stops) if stops else None), (min(perfs) if perfs else None)


def inversions(outcomes: Sequence[RunOutcome]) -> list[tuple[float, float]]:
    """Every (perforated velocity, stopped velocity) pair with the perforation below the stop, m/s."""
    stops = sorted(o.velocity_m_s for o in outcomes if not o.perforated)
    perfs = sorted(o.velocity_m_s for o in outcomes if o.perforated)
    return [(p, s) for p in perfs for s in stops if p < s]


def section_velocities(v0: float, v100: float, k: int) -> list[float]:
    """``k`` velocities evenly inside (v0, v100), m/s, rounded to VELOCITY_DIGITS."""
    step = (v100 - v0) / (k + 1)
    return [round(v0 + step * i, VELOCITY_DIGITS) for i in range(1, k + 1)]


def initial_velocities(guess_m_s: float, k: int, factor: float) -> list[float]:
    """The first round without a given bracket: k velocities geometric over [guess/r, guess*r]."""
    if k == 1:
        return [round(guess_m_s, VELOCITY_DIGITS)]
    lo, hi = math.log(guess_m_s / factor), math.log(guess_m_s * factor)
    return [round(math.exp(lo + (hi - lo) * i / (k - 1)), VELOCITY_DIGITS) for i in range(k)]


def expansion_velocities(outcomes: Sequence[RunOutcome], k: int, factor: float) -> list[float]:
    """k velocities beyond the evaluated ones: above the highest when all stopped, below the
    lowest when all perforated (factors r, r^2, ... r^k), clipped to [V_MIN_M_S, V_MAX_M_S]."""
    speeds = [o.velocity_m_s for o in outcomes]
    if all(not o.perforated for o in outcomes):
        out = [min(max(speeds) * factor ** i, V_MAX_M_S) for i in range(1, k + 1)]
    else:
        out = [max(min(speeds) / factor ** i, V_MIN_M_S) for i in range(1, k + 1)]
    done = set(round(v, VELOCITY_DIGITS) for v in speeds)
    return sorted({round(v, VELOCITY_DIGITS) for v in out} - done)


def search_limit(evaluate: Callable[[list[float]], list[RunOutcome]], workers: int = 1, tol_m_s: float = 2.0,
                 bracket: Sequence[float] | None = None, guess_m_s: float | None = None,
                 residual: Sequence[float] | None = None, residual_factors: Sequence[float] | None = None,
                 expand_factor: float = 1.5, max_expansions: int = 8, max_rounds: int = 60,
                 on_round: Callable[[Round, int], None] | None = None,
                 known: Sequence[RunOutcome] = ()) -> LimitSearch:
    """Find V0 and V100 to within ``tol_m_s`` (m/s); the steps are in the module docstring.

    ``workers`` k velocities per round; ``bracket`` velocities of the first round (m/s), else
    ``guess_m_s`` places it; ``residual`` velocities (m/s) or ``residual_factors`` (multiples of
    V100) evaluated after the bracket closes (neither: no residual round); ``on_round(round,
    runs_so_far)`` is called after each round (progress displays); ``known`` the outcomes of
    runs already made (step 0)."""
    k = int(workers)
    if k < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if not tol_m_s > 0:
        raise ValueError(f"tol_m_s must be positive, got {tol_m_s}")
    if not bracket and not (guess_m_s and guess_m_s > 0):
        raise ValueError("give a bracket (velocities, m/s) or a positive guess_m_s")
    if not expand_factor > 1:
        raise ValueError(f"expand_factor must be above 1, got {expand_factor}")
    start = time.perf_counter()
    state = LimitSearch(None, None, [], [], 0.0, float(tol_m_s))

    def do_round(kind: str, velocities: list[float]) -> None:
        new = evaluate(list(velocities))
        if len(new) != len(velocities):
            raise RuntimeError(f"evaluate returned {len(new)} outcomes for {len(velocities)} velocities")
        state.outcomes.extend(new)
        state.v0_m_s, state.v100_m_s = bracket_of(state.outcomes)
        state.rounds.append(Round(kind, list(velocities), state.v0_m_s, state.v100_m_s))
        if on_round is not None:
            on_round(state.rounds[-1], state.runs)

    first = sorted({round(float(v), VELOCITY_DIGITS) for v in bracket}) if bracket else \
        initial_velocities(float(guess_m_s), k, expand_factor)
    stored, first = first_round(first, list(known))
    if stored:
        do_round("stored", stored)
    if first:
        do_round("bracket", first)
    _expand(state, do_round, k, expand_factor, max_expansions, list(known))
    _section(state, do_round, k, max_rounds)
    _mark(state)
    if residual or residual_factors:
        speeds = residual if residual else [state.v100_m_s * f for f in residual_factors]
        done = {round(o.velocity_m_s, VELOCITY_DIGITS) for o in state.outcomes}
        todo = sorted({round(float(v), VELOCITY_DIGITS) for v in speeds} - done)
        if todo:
            do_round("residual", todo)
            _mark(state)
    state.wall_time_s = time.perf_counter() - start
    return state


def first_round(velocities: list[float], known: list[RunOutcome]) -> tuple[list[float], list[float]]:
    """(known velocities to read first, velocities to run first), step 0: ``velocities`` as they
    are when every one is known (a replay) or the known runs make no monotone bracket; else every
    known velocity, then only those of ``velocities`` strictly inside the known bracket (V0, V100)."""
    speeds = sorted({round(o.velocity_m_s, VELOCITY_DIGITS) for o in known})
    if set(velocities) <= set(speeds) or not _closes(known):
        return [], velocities
    v0, v100 = bracket_of(known)
    return speeds, [v for v in velocities if v0 < v < v100 and v not in speeds]


def _closes(outcomes: Sequence[RunOutcome]) -> bool:
    """Whether ``outcomes`` make a bracket with the stop below the perforation (a zone of mixed
    results is not a bracket the known runs may stand in for)."""
    v0, v100 = bracket_of(outcomes)
    return v0 is not None and v100 is not None and v0 < v100


def _expand(state: LimitSearch, do_round, k: int, factor: float, max_expansions: int,
            known: list[RunOutcome]) -> None:
    """Expand geometrically until one stop and one perforation are known, or fail clearly; read
    the ``known`` runs not read yet instead, when with them the bracket closes (step 0)."""
    for _ in range(max_expansions):
        if state.v0_m_s is not None and state.v100_m_s is not None:
            return
        todo = expansion_velocities(state.outcomes, k, factor)
        if not todo:
            break
        done = {round(o.velocity_m_s, VELOCITY_DIGITS) for o in state.outcomes}
        speeds = {round(o.velocity_m_s, VELOCITY_DIGITS) for o in known}
        unread = sorted(speeds - done)
        if not set(todo) <= speeds and unread and _closes(state.outcomes + list(known)):
            do_round("stored", unread)  # instead of an expansion that would run new velocities
            continue
        do_round("expand", todo)
    if state.v0_m_s is None or state.v100_m_s is None:
        speeds = sorted(o.velocity_m_s for o in state.outcomes)
        what = "every run stopped" if state.v100_m_s is None else "every run perforated"
        raise SearchError(f"no bracket of the ballistic limit after {len(state.rounds)} rounds: {what}, from "
                          f"{speeds[0]:g} to {speeds[-1]:g} m/s (bounds {V_MIN_M_S:g}-{V_MAX_M_S:g} m/s); "
                          f"give a bracket (--bracket) that holds the limit")


def _section(state: LimitSearch, do_round, k: int, max_rounds: int) -> None:
    """k-section of (V0, V100) until it is within tol, or a non-monotone result stops it."""
    while len(state.rounds) < max_rounds:
        width = state.v100_m_s - state.v0_m_s
        if width <= state.tol_m_s:
            return
        done = {round(o.velocity_m_s, VELOCITY_DIGITS) for o in state.outcomes}
        todo = [v for v in section_velocities(state.v0_m_s, state.v100_m_s, k) if v not in done]
        if not todo:  # the bracket is narrower than the velocity rounding
            return
        do_round("section", todo)
    state.notes.append(f"stopped after max_rounds={max_rounds} rounds before reaching tol_m_s={state.tol_m_s:g}")


def _mark(state: LimitSearch) -> None:
    """converged, monotone and the zone of mixed results, from the outcomes so far."""
    width = state.width_m_s
    bad = inversions(state.outcomes)
    state.converged = not bad and width is not None and width <= state.tol_m_s
    state.monotone = not bad
    state.mixed_zone_m_s = (state.v100_m_s, state.v0_m_s) if bad else None
    note = "non-monotone outcomes"
    state.notes = [n for n in state.notes if not n.startswith(note)]
    if bad:
        state.notes.append(f"{note}: {len(bad)} perforation/stop pair(s) with the perforation below the stop; "
                           f"zone of mixed results {state.v100_m_s:g}-{state.v0_m_s:g} m/s")
