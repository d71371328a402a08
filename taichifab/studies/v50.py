"""V50 from perforate / stop outcomes: the probit (or logit) model by maximum likelihood, its V10,
V50, V90 and the 95 % interval of V50; the Langlie up-and-down rule the test ranges use.

The model (MIL-STD-662F, STANAG 2920; docs/v50.md): P(perforation | v) = F((v - V50) / s) with F
the standard normal CDF (probit) or the logistic one (logit), fitted by maximum likelihood as a
binomial GLM in v (statsmodels: P = F(b0 + b1 v), V50 = -b0 / b1, s = 1 / b1). Vp = V50 + s F^-1(p).

The interval of V50 is computed two ways, and both are reported:

- **profile likelihood** (the one to quote): the V50 values whose profile log-likelihood (the
  slope maximised at each fixed V50) lies within chi2(1, 0.95) / 2 = 1.92 of the maximum; it
  follows the likelihood's asymmetry and stays right with the few tens of shots a test range
  fires;
- **delta method**: V50 +- 1.96 x its standard error from the GLM's covariance of (b0, b1),
  se^2 = g' C g with g = (-1 / b1, b0 / b1^2).

Outcomes with no zone of mixed results (every stop below every perforation) have no maximum
likelihood (the slope grows without bound): :class:`SeparatedOutcomes` says so and gives the gap
(V0, V100), which is what a deterministic model produces; the Weibull strengths of issue 18 make
the zone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CHI2_1_95 = 3.841458820694124
"""The 95 % point of chi-squared with one degree of freedom (the profile likelihood's cut is half)."""


class SeparatedOutcomes(ValueError):
    """Every stop is slower than every perforation: no maximum-likelihood V50. v0_m_s (highest stop)
    and v100_m_s (lowest perforation) bound it."""

    def __init__(self, v0_m_s: float, v100_m_s: float):
        self.v0_m_s, self.v100_m_s = v0_m_s, v100_m_s
        super().__init__(f"no zone of mixed results: every stop (highest {v0_m_s:g} m/s) is slower than every "
                         f"perforation (lowest {v100_m_s:g} m/s), so the likelihood has no maximum; V50 lies "
                         "between them (more shots in the gap, or yarn strength statistics, give the zone)")


@dataclass
class V50Fit:
    """link ('probit' or 'logit'); v50_m_s, sigma_m_s (the scale s), v10_m_s, v90_m_s;
    v50_ci_profile_m_s and v50_ci_delta_m_s ([lo, hi], 95 %); log_likelihood; shots; the data
    (velocities_m_s, perforated)."""

    link: str
    v50_m_s: float
    sigma_m_s: float
    v10_m_s: float
    v90_m_s: float
    v50_ci_profile_m_s: tuple[float, float]
    v50_ci_delta_m_s: tuple[float, float]
    log_likelihood: float
    shots: int
    velocities_m_s: np.ndarray
    perforated: np.ndarray

    def probability(self, v) -> np.ndarray:
        """P(perforation) at impact velocities v, m/s."""
        return _cdf(self.link, (np.asarray(v, float) - self.v50_m_s) / self.sigma_m_s)

    def velocity_at(self, p: float) -> float:
        """Vp, m/s: the velocity with probability p of perforation."""
        return self.v50_m_s + self.sigma_m_s * _ppf(self.link, p)

    def as_dict(self) -> dict:
        return dict(link=self.link, v50_m_s=self.v50_m_s, sigma_m_s=self.sigma_m_s, v10_m_s=self.v10_m_s,
                    v90_m_s=self.v90_m_s, v50_ci_m_s=list(self.v50_ci_profile_m_s), v50_ci_method="profile likelihood",
                    v50_ci_delta_m_s=list(self.v50_ci_delta_m_s), log_likelihood=self.log_likelihood,
                    shots=self.shots)


def _cdf(link: str, z):
    from scipy.special import expit, ndtr

    return ndtr(z) if link == "probit" else expit(z)


def _ppf(link: str, p: float) -> float:
    from scipy.special import logit, ndtri

    return float(ndtri(p) if link == "probit" else logit(p))


def fit_v50(velocities_m_s, perforated, link: str = "probit") -> V50Fit:
    """The V50 fit of shots at velocities_m_s (m/s) with outcomes perforated (bool); link 'probit'
    or 'logit'. Raises SeparatedOutcomes without a zone of mixed results, ValueError with fewer
    than two shots of each outcome."""
    import statsmodels.api as sm

    if link not in ("probit", "logit"):
        raise ValueError(f"link must be 'probit' or 'logit', got {link!r}")
    v = np.asarray(velocities_m_s, dtype=float)
    y = np.asarray(perforated, dtype=bool)
    if v.shape != y.shape or v.ndim != 1:
        raise ValueError("velocities_m_s and perforated must be 1-D and of one length")
    if y.sum() < 2 or (~y).sum() < 2:
        raise ValueError(f"a V50 fit needs at least two perforations and two stops, got {int(y.sum())} and "
                         f"{int((~y).sum())}")
    if v[~y].max() < v[y].min():
        raise SeparatedOutcomes(float(v[~y].max()), float(v[y].min()))
    family = sm.families.Binomial(link=sm.families.links.Probit() if link == "probit" else sm.families.links.Logit())
    centre, scale = float(np.mean(v)), float(np.std(v)) or 1.0  # fitted on (v - centre) / scale: conditioned
    x = sm.add_constant((v - centre) / scale)
    res = sm.GLM(y.astype(float), x, family=family).fit()
    b0, b1 = (float(b) for b in res.params)
    if not b1 > 0.0:
        raise ValueError(f"the fitted probability falls with velocity (slope {b1:.3g}): the outcomes do not "
                         "support a V50")
    v50 = centre - scale * b0 / b1
    sigma = scale / b1
    g = np.array([-1.0 / b1, b0 / b1 ** 2]) * scale
    se = float(math.sqrt(max(g @ np.asarray(res.cov_params()) @ g, 0.0)))
    loglik = float(res.llf)
    profile = _profile_interval(link, v, y, v50, sigma, loglik)
    return V50Fit(link, v50, sigma, v50 + sigma * _ppf(link, 0.1), v50 + sigma * _ppf(link, 0.9), profile,
                  (v50 - 1.959963984540054 * se, v50 + 1.959963984540054 * se), loglik, int(v.size), v, y)


def _log_likelihood(link: str, v, y, v50: float, sigma: float) -> float:
    p = np.clip(_cdf(link, (v - v50) / sigma), 1e-300, 1.0 - 1e-16)
    return float(np.sum(np.where(y, np.log(p), np.log1p(-p))))


def _profile(link: str, v, y, v50: float, sigma_hat: float) -> float:
    """The log-likelihood at V50 fixed, the scale maximised (over 0.001 to 1000 times the fitted
    one, in log scale)."""
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(lambda t: -_log_likelihood(link, v, y, v50, sigma_hat * math.exp(t)),
                          bounds=(math.log(1e-3), math.log(1e3)), method="bounded", options=dict(xatol=1e-6))
    return -float(res.fun)


def _profile_interval(link: str, v, y, v50: float, sigma: float, loglik: float) -> tuple[float, float]:
    """The 95 % profile-likelihood interval of V50, m/s (an end is inf if the profile never drops
    below the cut within 50 scales of the estimate)."""
    from scipy.optimize import brentq

    cut = loglik - 0.5 * CHI2_1_95

    def excess(x):
        return _profile(link, v, y, x, sigma) - cut

    ends = []
    for direction in (-1.0, 1.0):
        step, far = sigma, None
        for _ in range(60):
            trial = v50 + direction * step
            if excess(trial) < 0.0:
                far = trial
                break
            step *= 1.5
        if far is None:
            ends.append(direction * math.inf)
            continue
        near = v50 + direction * step / 1.5 if step > sigma else v50
        ends.append(brentq(excess, min(near, far), max(near, far), xtol=1e-6 * sigma))
    return float(ends[0]), float(ends[1])


def langlie_next(velocities_m_s, perforated, lower_m_s: float, upper_m_s: float) -> float:
    """The next velocity of a Langlie (1962) up-and-down sequence, m/s, between the gun's lower and
    upper limits. The first shot is their middle. After shot n: look back for the latest shot p < n
    such that shots p..n hold as many perforations as stops; the next is the mean of v_n and v_p;
    with no such p, the mean of v_n and the upper limit after a stop, the lower after a
    perforation."""
    v = list(map(float, velocities_m_s))
    y = list(map(bool, perforated))
    if not v:
        return 0.5 * (lower_m_s + upper_m_s)
    n = len(v) - 1
    for p in range(n - 1, -1, -1):
        window = y[p:n + 1]
        if 2 * sum(window) == len(window):
            return 0.5 * (v[n] + v[p])
    return 0.5 * (v[n] + (lower_m_s if y[n] else upper_m_s))


def plot_v50(fit: V50Fit, path) -> str:
    """The shots (perforations at 1, stops at 0, jittered apart) and the fitted curve with V10,
    V50 and its interval, V90 marked; written atomically to path (PNG)."""
    import os

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.8))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    lo, hi = fit.velocities_m_s.min(), fit.velocities_m_s.max()
    pad = 0.15 * (hi - lo) + fit.sigma_m_s
    v = np.linspace(lo - pad, hi + pad, 300)
    ax.plot(v, fit.probability(v), color="black", lw=2, label=f"{fit.link} fit")
    jitter = np.random.default_rng(0).uniform(-0.02, 0.02, fit.shots)
    through = np.asarray(fit.perforated, dtype=bool)
    for chosen, colour, name in ((through, "#d62728", "perforated"), (~through, "#1f77b4", "stopped")):
        ax.scatter(fit.velocities_m_s[chosen], fit.perforated[chosen] + jitter[chosen], c=colour, s=25, zorder=3,
                   label=f"shots {name} ({int(chosen.sum())}; at {int(name == 'perforated')})")
    lo_ci, hi_ci = fit.v50_ci_profile_m_s
    ax.axvspan(max(lo_ci, v[0]), min(hi_ci, v[-1]), color="0.85", label="V50 95 % interval (profile likelihood)")
    # V10 left of its line, V90 right of its own, V50 above both: readable however steep the curve
    for p, vp, y, ha in ((0.1, fit.v10_m_s, 1.04, "right"), (0.5, fit.v50_m_s, 1.11, "center"),
                         (0.9, fit.v90_m_s, 1.04, "left")):
        ax.axvline(vp, color="0.4", ls=":" if p != 0.5 else "--", lw=1)
        ax.text(vp, y, f" V{int(p * 100)} {vp:.1f} ", ha=ha, fontsize=9)
    ax.set_ylim(-0.08, 1.19)
    ax.set_xlabel("impact velocity (m/s)")
    ax.set_ylabel("probability of perforation")
    ax.legend(fontsize=8, loc="center right")
    ax.set_title(f"V50 {fit.v50_m_s:.1f} m/s [{lo_ci:.1f}, {hi_ci:.1f}], {fit.shots} shots", fontsize=11)
    fig.tight_layout()
    tmp = f"{path}.partial.png"
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, path)
    return str(path)
