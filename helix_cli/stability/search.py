"""omega_b as the root of the growth rate sigma(omega) (Brent's method in a bracket).

`build(omega)` returns a fresh PeriodMap at the clamp rate omega [rad/s] with the rod in its
initial state (e.g. the omega = 0 equilibrium); for every omega the analysis integrates the
transient, refines the periodic orbit and takes the leading multipliers (floquet.analyse).
sigma(omega) = ln |mu_max| / (m T) [1/s] crosses zero at omega_b: `bracketed_root` finds a sign
change from two interior omegas of the bracket (secant steps outwards while there is none) and
then shrinks it (inverse interpolation, steps that close the bracket, bisection as the
safeguard) to the relative precision `rtol`; the uncertainty
reported is half the final bracket, the closest evaluated omegas on either side of the root,
at most rtol omega_b.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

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


def _sign_change(sigma: Callable[[float], float], lo: float, hi: float
                 ) -> tuple[float, float, float, float]:
    """(a, s_a, b, s_b) with a < b in [lo, hi] and sigma(a), sigma(b) of opposite signs (or one
    zero): sigma at the two points that split [lo, hi] in thirds, then, while the last two
    have the same sign, at the secant's root through them, moved at least a twelfth of the
    bracket past the nearer one and at most to the end of the bracket. A smooth sigma with
    one root in [lo, hi] is bracketed after two or three evaluations, none of them at the
    bracket's ends (where the orbit is furthest from the threshold and the costliest to
    refine). Raises BracketError when an end is reached without a sign change."""
    third, step = (hi - lo) / 3.0, (hi - lo) / 12.0
    a, b = lo + third, hi - third
    s_a, s_b = sigma(a), sigma(b)
    seen = {a: s_a, b: s_b}
    while s_a * s_b > 0.0:
        slope = (s_b - s_a) / (b - a)
        towards_hi = slope * s_b < 0.0 if slope != 0.0 else True
        if towards_hi:
            if b >= hi:
                break
            guess = b - s_b / slope if slope != 0.0 else hi
            c = min(hi, max(guess, b + step))
            a, s_a, b = b, s_b, c
            s_b = sigma(c)
        else:
            if a <= lo:
                break
            guess = a - s_a / slope
            c = max(lo, min(guess, a - step))
            b, s_b, a = a, s_a, c
            s_a = sigma(c)
        seen[c] = s_a if c == a else s_b
    if s_a * s_b > 0.0:
        told = ", ".join(f"sigma({w:g} rad/s) = {seen[w]:.4g} 1/s" for w in sorted(seen))
        raise BracketError(f"the growth rate has the same sign at every omega evaluated in the "
                           f"bracket [{lo:g}, {hi:g}] rad/s, up to the end the secant points "
                           f"to: {told}")
    return a, s_a, b, s_b


CLOSE = 0.9        # a closing step lands CLOSE * 2 rtol omega past the nearer bracket end


def _inverse_interpolation(pts: list[tuple[float, float]]) -> float:
    """The omega where the polynomial omega(sigma) through pts [(omega, sigma)] (Lagrange
    form, 2 or 3 points of distinct sigma) is at sigma = 0."""
    x = 0.0
    for i, (wi, si) in enumerate(pts):
        term = wi
        for j, (_, sj) in enumerate(pts):
            if j != i:
                term *= sj / (sj - si)
        x += term
    return x


def _refine_root(sigma: Callable[[float], float], a: float, s_a: float, b: float, s_b: float,
                 rtol: float, seen: dict) -> tuple[float, float, float]:
    """(root, a, b): shrink the sign change [a, b] until b - a <= 2 rtol min(a, b).
    Each step: the root estimate x by inverse quadratic interpolation through a, b and the
    evaluated omega next nearest to the root (secant when that fails or leaves (a, b)); after
    two evaluations that replaced the same end, the Illinois secant instead (the other end's
    sigma halved); when x is within 2 CLOSE rtol omega of a bracket end, the next omega is that end plus
    2 CLOSE rtol omega towards x (so that, x being right, the bracket is closed on the other
    side in one evaluation); else x itself, kept rtol omega / 2 inside the bracket; a
    bisection when two steps did not halve the bracket. seen: every evaluated
    {omega: sigma} (updated)."""
    widths = [b - a]
    moved: list[str] = []            # the bracket end ("a" or "b") each evaluation replaced
    x = a - s_a * (b - a) / (s_b - s_a)
    while True:
        tol = rtol * min(abs(a), abs(b))
        if b - a <= 2.0 * tol:
            return min(max(x, a), b), a, b
        others = sorted((w for w in seen if w not in (a, b)), key=lambda w: abs(w - x))
        x = a - s_a * (b - a) / (s_b - s_a)
        if others and len({s_a, s_b, seen[others[0]]}) == 3:
            iqi = _inverse_interpolation([(a, s_a), (b, s_b), (others[0], seen[others[0]])])
            if a < iqi < b:
                x = iqi
        if moved[-2:] in (["b", "b"], ["a", "a"]):
            # one end replaced twice in a row: interpolation creeps up on the root from that
            # side (sigma strongly convex); Illinois: the secant with the other end's sigma
            # halved lands nearer that other end
            f_a, f_b = (0.5 * s_a, s_b) if moved[-1] == "b" else (s_a, 0.5 * s_b)
            x = a - f_a * (b - a) / (f_b - f_a)
        if len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]:
            c = 0.5 * (a + b)
        elif x - a <= 2.0 * CLOSE * tol:
            c = min(a + 2.0 * CLOSE * tol, 0.5 * (a + b))
        elif b - x <= 2.0 * CLOSE * tol:
            c = max(b - 2.0 * CLOSE * tol, 0.5 * (a + b))
        else:
            c = min(max(x, a + 0.5 * tol), b - 0.5 * tol)
        s_c = sigma(c)
        seen[c] = s_c
        if s_c == 0.0:
            return c, c, c
        if (s_c < 0.0) == (s_a < 0.0):
            a, s_a = c, s_c
            moved.append("a")
        else:
            b, s_b = c, s_c
            moved.append("b")
        widths.append(b - a)
        x = a - s_a * (b - a) / (s_b - s_a)


def bracketed_root(sigma: Callable[[float], float], lo: float, hi: float,
                   rtol: float) -> tuple[float, float, float]:
    """(root, b_lo, b_hi): the root of sigma(omega) in [lo, hi] to the relative precision rtol
    and the final bracket, the closest evaluated omegas on either side of the root, with
    b_hi - b_lo <= 2 rtol omega (the uncertainty, half the bracket, is at most rtol omega).
    A sign change is found first (`_sign_change`: two interior omegas, then secant steps),
    then shrunk by `_refine_root` (inverse interpolation, closing steps, bisection as the
    safeguard); no omega is evaluated twice. Raises BracketError when sigma has the same sign all the way
    to an end of the bracket. The omegas asked for are a deterministic function of the
    sigmas returned (a resumed search asks for the same ones)."""
    seen: dict[float, float] = {}

    def cached(w: float) -> float:
        if w not in seen:
            seen[w] = sigma(w)
        return seen[w]

    a, s_a, b, s_b = _sign_change(cached, lo, hi)
    if s_a == 0.0 or s_b == 0.0:
        root = a if s_a == 0.0 else b
        return root, root, root
    root, a, b = _refine_root(cached, a, s_a, b, s_b, rtol, seen)
    return root, a, b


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

    root, b_lo, b_hi = bracketed_root(sigma, lo, hi, rtol)
    return CriticalSearch(root, b_lo, b_hi, points)
