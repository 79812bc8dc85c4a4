"""omega_b as the root of the growth rate sigma(omega) (Brent's method in a bracket).

`build(omega)` returns a fresh PeriodMap at the clamp rate omega [rad/s] with the rod in its
initial state (e.g. the omega = 0 equilibrium); for every omega the analysis integrates the
transient, refines the periodic orbit and takes the leading multipliers (floquet.analyse).
sigma(omega) = ln |mu_max| / (m T) [1/s] crosses zero at omega_b; scipy.optimize.brentq finds it
to the relative precision `rtol`, and the uncertainty reported is half the final bracket: the
closest evaluated omegas on either side of the root.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from scipy.optimize import brentq

from helix_cli.stability.floquet import StabilityPoint, analyse


class BracketError(ValueError):
    """sigma has the same sign at both ends of the bracket."""


@dataclass
class CriticalSearch:
    """omega_b [rad/s], the final bracket (lo, hi) around it and every evaluated point."""

    omega_b: float
    lo: float
    hi: float
    points: list[StabilityPoint] = field(default_factory=list)

    @property
    def uncertainty(self) -> float:
        """Half the final bracket [rad/s]."""
        return 0.5 * (self.hi - self.lo)

    @property
    def evaluations(self) -> int:
        """Period-map evaluations (shooting) plus Arnoldi products over the whole search
        (transients and the shooting's tangent products not counted)."""
        return sum(p.evaluations.get("orbit", 0) + p.evaluations.get("arnoldi", 0)
                   for p in self.points)

    @property
    def seconds(self) -> float:
        """Wall time of the evaluated points [s] (NaN for points without a timing)."""
        return float(sum(p.seconds for p in self.points))


def growth_rate(build: Callable, omega: float, transient_periods: int = 10, k: int = 6,
                eps: float | None = None, ncv: int | None = None,
                start: StabilityPoint | None = None, **kwargs) -> StabilityPoint:
    """The stability of the periodic orbit at omega (module doc). start: a neighbouring
    point to continue from (floquet.analyse); kwargs go to floquet.analyse (products,
    arnoldi_tol, orbit_tol, warm_periods)."""
    return analyse(build(omega), transient_periods=transient_periods, k=k, eps=eps, ncv=ncv,
                   start=start, **kwargs)


def nearest_seeded(points, omega: float) -> StabilityPoint | None:
    """The point closest to omega that carries an orbit state to continue from, or None."""
    seeded = [p for p in points if getattr(p, "seed", None) is not None]
    return min(seeded, key=lambda p: abs(p.omega - omega)) if seeded else None


KNOWN_RTOL = 1e-7


def _lookup(known: dict, omega: float):
    """The StabilityPoint of `known` at omega (relative match KNOWN_RTOL = 1e-7: a resumed
    search whose earlier sigmas came from differently warm-started orbits asks for omegas that
    differ in the last digits; a sigma 1e-7 away in omega is as good at a target >= 1e-6),
    or None."""
    if omega in known:
        return known[omega]
    for w, p in known.items():
        if abs(w - omega) <= KNOWN_RTOL * max(abs(w), abs(omega)):
            return p
    return None


def bracketed_root(sigma: Callable[[float], float], points: list, lo: float, hi: float,
                   rtol: float) -> tuple[float, float, float]:
    """(root, b_lo, b_hi): the root of sigma(omega) in [lo, hi] by Brent's method to the
    relative precision rtol (both ends evaluated first, no omega evaluated twice) and the final
    bracket, the closest evaluated omegas on either side of the root. sigma appends each
    evaluated point (.omega, .growth_rate) to `points`. Raises BracketError when sigma(lo) and
    sigma(hi) have the same sign."""
    s_lo, s_hi = sigma(lo), sigma(hi)
    if s_lo * s_hi > 0.0:
        raise BracketError(f"the growth rate has the same sign at both ends of the bracket: "
                           f"sigma({lo:g} rad/s) = {s_lo:.4g} 1/s, "
                           f"sigma({hi:g} rad/s) = {s_hi:.4g} 1/s")
    cache = {lo: s_lo, hi: s_hi}
    root = brentq(lambda w: cache[w] if w in cache else sigma(w), lo, hi,
                  xtol=0.25 * rtol * min(abs(lo), abs(hi)), rtol=1e-15)
    low_side = [p.omega for p in points if (p.growth_rate < 0.0) == (s_lo < 0.0)]
    high_side = [p.omega for p in points if (p.growth_rate < 0.0) != (s_lo < 0.0)]
    return root, max(w for w in low_side if w <= root), min(w for w in high_side if w >= root)


def critical_omega(build: Callable, lo: float, hi: float, rtol: float = 1e-3,
                   on_point: Callable[[StabilityPoint], None] | None = None,
                   known: dict | None = None, warm: bool = True,
                   **kwargs) -> CriticalSearch:
    """omega_b in [lo, hi] [rad/s] to the relative precision rtol; kwargs go to growth_rate.
    lo < hi. Raises BracketError when sigma(lo) and sigma(hi) have the same sign.

    on_point: called with each NEWLY evaluated StabilityPoint right after its evaluation (e.g.
        to store it); not called for points taken from `known`.
    known: {omega [rad/s]: StabilityPoint} already evaluated (e.g. by an interrupted search);
        an omega the search asks for that is in `known` (relative match KNOWN_RTOL = 1e-7)
        is not evaluated again. Brent's iterates are a deterministic function of the sigmas,
        so a resumed search asks for the same omegas and reaches the same result. Known
        points the search uses appear in `points` in the order the search used them; a known
        point without a `seed` (e.g. read back from a database) cannot be continued from, so
        the next new omega then starts with the full transient.
    warm: each omega after the first starts from the orbit of the nearest evaluated omega
        (floquet.warm_start) instead of a full transient from the initial state."""
    points: list[StabilityPoint] = []
    known = dict(known or {})

    def sigma(omega: float) -> float:
        p = _lookup(known, omega)
        if p is None:
            start = nearest_seeded(points, omega) if warm else None
            p = growth_rate(build, omega, start=start, **kwargs)
            if on_point is not None:
                on_point(p)
        points.append(p)
        return p.growth_rate

    root, b_lo, b_hi = bracketed_root(sigma, points, lo, hi, rtol)
    return CriticalSearch(root, b_lo, b_hi, points)
