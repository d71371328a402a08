"""The hard-case suite (``taichifab verify --hard``): where explicit impact codes break.

Each case is a shipped scene pushed somewhere hard (hypervelocity, a cone on a node, grazing
obliquity, twenty plies, no friction, everything or nothing eroding, a long rebound, the finest
and the coarsest yarn mesh, a deforming steel cylinder), run to its end by the command line as a
user would (``python -m taichifab run ... --json``, one process per case), and held to:

- it finished: exit status 0, or, where a physical limit is reached, exit status 3 with a
  message naming the knob (never a traceback, never a silent NaN; a stop by the energy balance
  watchdog is an instability and fails); a scene that cannot be run
  (plies starting inside each other) is refused before it runs, exit status 2 naming the key;
- the energy balance closes within 2 % of the initial energy (eroded, frictional, contact and
  hourglass energy accounted);
- the hourglass energy is at most 10 % of the internal energy (at the internal energy's peak),
  the whole model's and the projectile's own (a deforming steel cylinder);
- the largest contact penetration is at most half the contact thickness (max_overlap_ratio);
- the contact candidate lists never overflowed (an overflow stops a run with exit status 3).

``size='small'`` (the default) runs each case on its scene's quick mesh and a short end time:
seconds to a few minutes on 2 cores; ``size='full'`` on the scene's standard fidelity and the
case's full end time. Thresholds are the issue's; a case that fails them is a bug to fix, not a
threshold to loosen (README, "Hard cases").
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

CONFIGS = Path(__file__).resolve().parents[2] / "configs"

ENERGY_BALANCE_LIMIT = 0.02
HOURGLASS_LIMIT = 0.10
OVERLAP_LIMIT = 0.5


@dataclass(frozen=True)
class HardCase:
    """One hard case: ``scene`` (a file under configs/, or None for the embedded default scene),
    the overrides of both sizes (``common``), of the small size (``small``; a scene with a quick
    fidelity gets ``fidelity=quick`` too) and of the full size (``full``). cost: 'cheap' for
    the cases the default test suite runs. refused_key: a scene that must be refused before it
    runs, with the documented config error (exit status 2) naming that key."""

    name: str
    description: str
    scene: str | None
    common: tuple[str, ...] = ()
    small: tuple[str, ...] = ()
    full: tuple[str, ...] = ()
    cost: str = "slow"
    refused_key: str | None = None  # the case passes when the scene is refused (exit 2) naming this key

    def overrides(self, size: str) -> list[str]:
        base = []
        if size == "small" and self.scene is not None and _has_quick(self.scene):
            base = ["fidelity=quick"]
        return base + list(self.common) + list(self.small if size == "small" else self.full) + [
            "projectile.velocities_m_s=null", "output.images=false"]


def _has_quick(scene: str) -> bool:
    import yaml

    return "quick" in (yaml.safe_load((CONFIGS / scene).read_text()).get("fidelities") or {})


# the 2-ply Rabb scene (quick: 16 mm square, 14 mm aperture, 2 x 3 yarn mesh, elastic .22 FSP)
RABB = "rabb_2ply.yaml"
# a yarn-level patch: 4 mm square, four edges clamped, the rigid sphere
PATCH = ("target.model=meso", "target.size_mm=4", "target.clamp.kind=four_edges")

CASES: tuple[HardCase, ...] = (
    HardCase("hypervelocity_1500", "2 plies, .22 FSP at 1500 m/s: heavy erosion and debris", RABB,
             ("projectile.velocity_m_s=1500",), ("solver.end_time_us=8",), ("solver.end_time_us=30",)),
    HardCase("hypervelocity_3000", "2 plies, .22 FSP at 3000 m/s", RABB,
             ("projectile.velocity_m_s=3000",), ("solver.end_time_us=5",), ("solver.end_time_us=20",)),
    HardCase("cone_on_crossing", "conical .22 aimed exactly at a yarn crossing (a node of both yarns)",
             "tenply_conical_22.yaml", ("target.plies=2", "projectile.aim=offset", "projectile.offset_mm=[0, 0]",
                                        "projectile.velocity_m_s=400"), ("solver.end_time_us=15",)),
    HardCase("cone_on_node", "conical .22 aimed at a node of one yarn, one element from the crossing",
             "tenply_conical_22.yaml", ("target.plies=2", "projectile.aim=offset",
                                        "projectile.offset_mm=[0.249, 0]", "projectile.velocity_m_s=400"),
             ("solver.end_time_us=15",)),
    HardCase("obliquity_45", "2 plies, .22 FSP at 45 degrees", RABB,
             ("projectile.velocity_m_s=400", "projectile.obliquity_deg=45"), ("solver.end_time_us=15",)),
    HardCase("obliquity_70", "2 plies, .22 FSP at 70 degrees (grazing)", RABB,
             ("projectile.velocity_m_s=400", "projectile.obliquity_deg=70"), ("solver.end_time_us=15",)),
    HardCase("yaw_20_fsp", "2 plies, .22 FSP yawed 20 degrees (edge first)", RABB,
             ("projectile.velocity_m_s=400", "projectile.yaw_deg=20"), ("solver.end_time_us=15",)),
    HardCase("edge_impact", "2 plies, .22 FSP one diameter (5.58 mm) from the clamp", RABB,
             ("projectile.velocity_m_s=400",), ("projectile.offset_mm=[1.42, 0]", "solver.end_time_us=15"),
             ("projectile.offset_mm=[45.2, 0]",)),
    HardCase("plies_20", "20 plies, .22 FSP at 600 m/s", "plies_3.yaml",
             ("target.plies=20", "projectile.velocity_m_s=600"), ("solver.end_time_us=15",)),
    HardCase("friction_0", "2 plies without friction", RABB,
             ("contact.friction=0", "projectile.velocity_m_s=400"), ("solver.end_time_us=15",)),
    HardCase("friction_1", "2 plies at friction 1.0", RABB,
             ("contact.friction=1.0", "projectile.velocity_m_s=400"), ("solver.end_time_us=15",)),
    HardCase("strength_0_3", "2 plies, yarn strength x0.3 (everything erodes)", RABB,
             ("target.meso.strength_scale=0.3", "projectile.velocity_m_s=400"), ("solver.end_time_us=15",)),
    HardCase("strength_10", "2 plies, yarn strength x10 (nothing erodes)", RABB,
             ("target.meso.strength_scale=10", "projectile.velocity_m_s=400"), ("solver.end_time_us=20",)),
    HardCase("long_rebound", "one ply struck at 50 m/s, run on to 1 ms in f32 (drift)", None,
             ("projectile.velocity_m_s=50", "solver.end_time_us=1000", "solver.early_stop=false",
              "solver.precision=f32"), ("target.size_mm=54", "target.element_size_mm=1.0"),
             ("target.size_mm=54",), cost="cheap"),
    HardCase("fine_yarn_mesh", "a yarn patch at 0.05 mm yarn elements (11 across, 15 per pitch)", None,
             PATCH + ("target.meso.elements_across=11", "target.meso.elements_per_span=15",
                      "projectile.velocity_m_s=200"), ("target.size_mm=2", "solver.end_time_us=3"),
             ("solver.end_time_us=10",)),
    HardCase("coarsest_yarn_mesh", "a yarn patch at the coarsest mesh allowed (2 across, 2 per pitch)", None,
             PATCH + ("target.meso.elements_across=2", "target.meso.elements_per_span=2",
                      "projectile.velocity_m_s=200", "solver.end_time_us=10"), (), ()),
    HardCase("plies_interpenetrated", "2 plies, the second starting 10 % of its thickness inside the first", RABB,
             ("target.ply_gap_mm=-0.023", "projectile.velocity_m_s=400"), ("solver.end_time_us=5",),
             refused_key="target.ply_gap_mm", cost="cheap"),
    HardCase("elastic_rcc_30_900", "2 plies, elastic .30 RCC at 900 m/s (the steel deforms)", RABB,
             ("projectile.shape=rcc", "projectile.caliber=.30", "projectile.mass_g=2.85", "projectile.rigid=false",
              "projectile.representation=mesh", "projectile.velocity_m_s=900"), ("solver.end_time_us=10",)),
)


@dataclass
class HardResult:
    """What one case measured, and which thresholds it missed (``failures``, empty: passed)."""

    name: str
    description: str
    exit_status: int
    figures: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    message: str = ""
    wall_s: float = 0.0

    @property
    def passed(self) -> bool:
        return not self.failures

    def as_json(self) -> dict:
        return dict(name=self.name, description=self.description, passed=self.passed, exit_status=self.exit_status,
                    figures=self.figures, failures=self.failures, message=self.message, wall_s=self.wall_s)


def judge(case: HardCase, status: int, summary: dict | None, message: str) -> HardResult:
    """Hold a finished case to the suite's thresholds."""
    result = HardResult(case.name, case.description, status, message=message)
    if case.refused_key is not None:
        result.figures["refused"] = message
        if status != 2 or case.refused_key not in message:
            result.failures.append(f"expected the config error naming {case.refused_key} (exit 2), got exit "
                                   f"{status}: {message or 'no message'}")
        return result
    if status == 3:
        names_knob = any(f"{section}." in message for section in ("solver", "contact", "target", "projectile"))
        result.figures["stopped"] = message
        if not names_knob:
            result.failures.append("stopped (exit 3) without naming the knob")
        if "energy balance error" in message:  # the watchdog caught an instability: no physical limit
            result.failures.append(f"unstable: stopped by the energy balance watchdog ({message})")
        return result
    if status != 0 or summary is None:
        result.failures.append(f"exit status {status}: {message or 'no message'}")
        return result
    f = result.figures
    f["outcome"] = summary["outcome"]
    f["residual_velocity_m_s"] = float(summary["residual_velocity_m_s"])
    f["energy_balance_error"] = float(summary["energy_balance_error"])
    f["hourglass_fraction"] = float(summary.get("hourglass_fraction", 0.0))
    f["projectile_hourglass_fraction"] = float(summary.get("projectile_hourglass_fraction", 0.0))
    f["max_overlap_ratio"] = float(summary.get("max_overlap_ratio", 0.0))
    f["max_overlap_ratio_projectile"] = float(summary.get("max_overlap_ratio_projectile", 0.0))
    f["contact_bound_steps"] = int(summary.get("contact_bound_steps", 0))
    f["eroded_elements"] = int(sum(summary.get("eroded_per_ply") or []))
    f["steps"] = int(summary["steps"])
    f["element_count"] = int(summary["element_count"])
    if not math.isfinite(f["residual_velocity_m_s"]):
        result.failures.append("the residual velocity is not finite")
    if not f["energy_balance_error"] <= ENERGY_BALANCE_LIMIT:
        result.failures.append(f"energy balance error {f['energy_balance_error']:.3%} > {ENERGY_BALANCE_LIMIT:.0%}")
    if not f["hourglass_fraction"] <= HOURGLASS_LIMIT:
        result.failures.append(f"hourglass energy {f['hourglass_fraction']:.1%} of internal > {HOURGLASS_LIMIT:.0%}")
    if not f["projectile_hourglass_fraction"] <= HOURGLASS_LIMIT:
        result.failures.append(f"the projectile's hourglass energy {f['projectile_hourglass_fraction']:.1%} of its "
                               f"internal > {HOURGLASS_LIMIT:.0%}")
    if not f["max_overlap_ratio"] <= OVERLAP_LIMIT:
        result.failures.append(f"contact penetration {f['max_overlap_ratio']:.2f} of the contact thickness "
                               f"> {OVERLAP_LIMIT}")
    return result


def run_case(case: HardCase, size: str = "small", arch: str = "cpu", threads: int | None = None,
             extra: tuple[str, ...] = ()) -> HardResult:
    """Run one case as a user would (its own process) and judge it; ``extra``: --set overrides
    applied after the case's own."""
    with tempfile.TemporaryDirectory(prefix=f"hard_{case.name}_") as out:
        cmd = [sys.executable, "-m", "taichifab", "run"] + ([str(CONFIGS / case.scene)] if case.scene else [])
        for item in list(case.overrides(size)) + list(extra):
            cmd += ["--set", item]
        cmd += ["--out", out, "--json", "--quiet", "--no-images", "--arch", arch]
        if threads:
            cmd += ["--threads", str(threads)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    from ..studies.executor import summary_of

    summary = summary_of(proc.stdout) if proc.returncode == 0 else None
    said = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    message = next((ln for ln in reversed(said) if ln.startswith("taichifab:")), said[-1] if said else "")
    if proc.returncode == 2 and message in said:  # a config error: the keys follow its first line
        message = " ".join(ln.strip() for ln in said[said.index(message):])
    if "Traceback" in proc.stderr:
        message = "a traceback: " + (said[-1] if said else "")
    result = judge(case, proc.returncode, summary, message)
    if "Traceback" in proc.stderr and not any("traceback" in x for x in result.failures):
        result.failures.append("a traceback on stderr")
    result.wall_s = wall
    return result


def select(names: list[str] | None = None, cost: str | None = None) -> list[HardCase]:
    """The cases named (default: all; ConfigError for an unknown name), optionally of one cost."""
    from ..errors import ConfigError

    by_name = {c.name: c for c in CASES}
    unknown = [n for n in names or [] if n not in by_name]
    if unknown:
        raise ConfigError([("--case", f"unknown hard case(s) {unknown}; allowed: {', '.join(by_name)}")])
    chosen = [by_name[n] for n in names] if names else list(CASES)
    return [c for c in chosen if cost is None or c.cost == cost]


def run_hard(names: list[str] | None = None, size: str = "small", arch: str = "cpu", jobs: int = 1,
             progress=None, extra: tuple[str, ...] = ()) -> list[HardResult]:
    """Run the chosen cases, ``jobs`` at a time (each with its share of the cores), each with the
    --set overrides ``extra`` after its own."""
    import os
    from concurrent.futures import ThreadPoolExecutor

    cases = select(names)
    threads = max(1, (os.cpu_count() or 1) // max(1, jobs))
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(run_case, c, size, arch, threads, extra) for c in cases]
        results = []
        for fut in futures:
            results.append(fut.result())
            if progress is not None:
                progress(results[-1])
    return results


def table(results: list[HardResult]) -> str:
    """The suite's table: one row a case."""
    head = (f"{'case':22s} {'outcome':17s} {'energy err':>10s} {'hourglass':>9s} {'overlap':>7s} "
            f"{'eroded':>6s} {'wall s':>7s}  pass")
    rows = [head, "-" * len(head)]
    for r in results:
        f = r.figures
        if "outcome" in f:
            rows.append(f"{r.name:22s} {f['outcome']:17s} {f['energy_balance_error']:10.3%} "
                        f"{f['hourglass_fraction']:9.1%} {f['max_overlap_ratio']:7.2f} {f['eroded_elements']:6d} "
                        f"{r.wall_s:7.0f}  {'yes' if r.passed else 'NO: ' + '; '.join(r.failures)}")
        else:
            rows.append(f"{r.name:22s} {'(exit ' + str(r.exit_status) + ')':17s} {'':10s} {'':9s} {'':7s} {'':6s} "
                        f"{r.wall_s:7.0f}  {'yes' if r.passed else 'NO: ' + '; '.join(r.failures)}"
                        + (f"\n{'':24s}{r.message}" if r.message else ""))
    rows.append(f"{sum(r.passed for r in results)} passed, {sum(not r.passed for r in results)} failed")
    return "\n".join(rows)
