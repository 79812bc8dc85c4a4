"""A fake stability analysis with the contract of helix_cli.runner.stability.point_omega_b
(analyse(point, on_point=None, known=None) -> StabilityResult), for runner tests that must not
depend on the real Floquet analysis.

sigma_bar(omega_bar) = exp((omega_bar - 250) / 60) - exp((threshold - 250) / 60) (convex, like
the real one; sigma = sigma_bar / (mu l^4 / EI); threshold(point): OMEGA_BAR_B (1 - 0.02 / D_bar)); the
search is scipy's brentq on the bracket of the point's protocol to its target, like
helix_cli.stability.search.critical_omega: deterministic, so a resumed search asks for the
same omegas. Omegas in `known` are not evaluated; on_point gets every new one. The bracket
raises a BracketError-like ValueError when sigma has one sign at both ends.
With an `executor` (the runner's OmegaPool) and a `parallel` above 1 at the start (a point
that runs alone with spare worker slots), sigma at the bracket's top end is computed there, in
another process, while this one computes the bottom end; every later omega read while
`parallel` (an int or a callable, as search.critical_omega takes it) is above its value at
the start (slots granted while the point runs) is computed there too.
HELIX_FAKE_STAB_SLEEP: seconds per evaluated omega (kill tests), times 5 for the points whose
wall.distance_ratio is listed in HELIX_FAKE_STAB_SLOW (comma-separated); HELIX_FAKE_STAB_LOG:
a file that gets one line "pid omega D_bar" per evaluated omega (race and resume tests).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

OMEGA_BAR_B = 333.0


@dataclass
class _Mult:
    values: np.ndarray
    modes: np.ndarray
    products: int
    span: float


@dataclass
class _Orbit:
    residual: float
    converged: bool = True


@dataclass
class FakePoint:
    omega: float
    growth_rate: float
    multipliers: _Mult
    orbit: _Orbit
    transient_periods: int = 10
    evaluations: dict = field(default_factory=dict)


@dataclass
class FakeSearch:
    omega_b: float
    lo: float
    hi: float
    points: list


@dataclass
class FakeResult:
    omega_b: float
    omega_b_err: float
    omega_bar_b: float
    omega_bar_b_err: float
    search: FakeSearch


def threshold(point) -> float:
    """The fake's omega_bar_b: OMEGA_BAR_B without a wall, lower by 2 % / D_bar near one."""
    d = point.wall_distance_ratio
    return OMEGA_BAR_B if d is None else OMEGA_BAR_B * (1.0 - 0.02 / d)


def _evaluate(point, omega: float) -> FakePoint:
    unit = point.scales.time
    sigma = (np.exp((omega * unit - 250.0) / 60.0)
             - np.exp((threshold(point) - 250.0) / 60.0)) / unit
    span = 2.0 * np.pi / omega
    mu = np.exp(sigma * span) * np.exp(1j * np.array([0.2, -0.2, 0.0]))
    mu[2] = 0.5
    n = point.n_nodes
    dim = 2 * (4 * n - 8)
    mode = np.zeros((dim, 3), dtype=complex)
    mode[: 3 * (n - 2), 0] = np.sin(np.linspace(0, np.pi, 3 * (n - 2))) * (1 + 0.5j)
    sleep = float(os.environ.get("HELIX_FAKE_STAB_SLEEP", "0") or 0)
    slow = [float(x) for x in os.environ.get("HELIX_FAKE_STAB_SLOW", "").split(",") if x]
    if sleep:
        d = point.wall_distance_ratio
        time.sleep(sleep * (5.0 if d is not None and any(abs(d - x) < 1e-9 for x in slow)
                            else 1.0))
    log = os.environ.get("HELIX_FAKE_STAB_LOG")
    if log:
        with open(log, "a") as fh:
            fh.write(f"{os.getpid()} {omega!r} {point.wall_distance_ratio}\n")
    return FakePoint(omega, sigma, _Mult(mu, mode, 30, span), _Orbit(1e-11),
                     evaluations={"orbit": 12, "arnoldi": 30})


def analyse(point, on_point=None, known=None, **kwargs) -> FakeResult:
    p = point.protocol
    known = dict(known or {})
    points = []

    executor = kwargs.get("executor")
    parallel = kwargs.get("parallel", 1)

    def width() -> int:
        return int(parallel() if callable(parallel) else parallel)
    start = width() if executor is not None else 1

    def sigma(w):
        q = known.get(w)
        if q is None:
            if executor is not None and width() > start:
                q = executor.submit(_evaluate, point, w).result()
            else:
                q = _evaluate(point, w)
            if on_point is not None:
                on_point(q)
        points.append(q)
        return q.growth_rate

    lo, hi = p.omega_lo, p.omega_hi
    if start > 1 and hi not in known:
        remote = executor.submit(_evaluate, point, hi)
        s_lo = sigma(lo)
        known[hi] = remote.result()
        if on_point is not None:
            on_point(known[hi])
    else:
        s_lo = sigma(lo)
    s_hi = sigma(hi)
    if s_lo * s_hi > 0:
        raise ValueError(f"the growth rate has the same sign at both ends of the bracket: "
                         f"sigma({lo:g} rad/s) = {s_lo:.4g} 1/s, sigma({hi:g} rad/s) = "
                         f"{s_hi:.4g} 1/s")
    cache = {lo: s_lo, hi: s_hi}
    root = brentq(lambda w: cache[w] if w in cache else sigma(w), lo, hi,
                  xtol=0.25 * p.target * lo, rtol=1e-15)
    b_lo = max(q.omega for q in points if q.growth_rate < 0 and q.omega <= root)
    b_hi = min(q.omega for q in points if q.growth_rate >= 0 and q.omega >= root)
    unit = point.scales.time
    err = 0.5 * (b_hi - b_lo)
    return FakeResult(root, err, root * unit, err * unit, FakeSearch(root, b_lo, b_hi, points))
