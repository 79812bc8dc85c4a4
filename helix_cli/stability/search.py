"""omega_b as the root of the growth rate sigma(omega) (Brent's method in a bracket).

`build(omega)` returns a fresh PeriodMap at the clamp rate omega [rad/s] with the rod in its
initial state (e.g. the omega = 0 equilibrium); for every omega the analysis integrates the
transient, refines the periodic orbit and takes the leading multipliers (floquet.analyse).
sigma(omega) = ln |mu_max| / (m T) [1/s] crosses zero at omega_b: `bracketed_root` finds a sign
change from two interior omegas of the bracket (secant steps outwards while there is none) and
then shrinks it (quadratic interpolation, steps that close the bracket, bisection as the
safeguard) to the relative precision `rtol`; the uncertainty
reported is half the final bracket, the closest evaluated omegas on either side of the root,
at most rtol omega_b. `batched_root` does the same with several omegas per step, for a search
whose omegas are evaluated at the same time (critical_omega's executor).
"""

from __future__ import annotations

import math
from concurrent.futures import BrokenExecutor
from dataclasses import dataclass, field
from typing import Callable

from helix_cli.stability.floquet import StabilityPoint, analyse, ritz_start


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
                start: StabilityPoint | None = None, other: StabilityPoint | None = None,
                **kwargs) -> StabilityPoint:
    """The stability of the periodic orbit at omega (module doc). start (and other, on the
    other side of omega): neighbouring points to continue from (floquet.analyse); kwargs go
    to floquet.analyse (products, arnoldi_tol, orbit_tol, ritz_tol, warm_periods, guess)."""
    return analyse(build(omega), transient_periods=transient_periods, k=k, eps=eps, ncv=ncv,
                   start=start, other=other, **kwargs)


def nearest_seeded(points, omega: float) -> StabilityPoint | None:
    """The point closest to omega that carries an orbit state to continue from, or None."""
    seeded = [p for p in points if getattr(p, "seed", None) is not None]
    return min(seeded, key=lambda p: abs(p.omega - omega)) if seeded else None


def seeded_neighbours(points, omega: float) -> tuple:
    """(start, other) for floquet.analyse: the seeded point nearest omega and, when there
    is one on the other side of omega, the nearest seeded point there (the start is then
    interpolated between their orbits), else None."""
    start = nearest_seeded(points, omega)
    if start is None:
        return None, None
    side = [p for p in points if getattr(p, "seed", None) is not None
            and (p.omega - omega) * (start.omega - omega) < 0.0]
    return start, (min(side, key=lambda p: abs(p.omega - omega)) if side else None)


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


def _quadratic_root(pts: list[tuple[float, float]], a: float, b: float) -> float | None:
    """The root in (a, b) of the parabola sigma(omega) through the three points pts
    [(omega, sigma)], or None (none or two there). Unlike inverse quadratic interpolation
    (omega(sigma) through the points, Brent's) it stays right where sigma has a minimum next
    to the bracket, where omega(sigma) is not a function: at fig7's D_bar = 0.273 point
    sigma_bar is -1.88, -2.04, -1.67 at omega_bar = 333, 343, 352. On that point's measured
    sigma_bar curve shifted to each of fig7's nine thresholds (bracket 250-450), the search
    with it needs 48 omegas in all, with inverse interpolation 62; on the test shapes of
    tests/test_stability_batched.py the two need 6.3 and 6.2 per root, and the real Fig. 7
    run took 54 omegas for its nine thresholds with either (session 7)."""
    (w0, s0), (w1, s1), (w2, s2) = pts
    d01 = (s1 - s0) / (w1 - w0)
    d12 = (s2 - s1) / (w2 - w1)
    c2 = (d12 - d01) / (w2 - w0)                          # Newton's divided differences
    c1 = d01 - c2 * (w0 + w1)
    c0 = s0 - w0 * (d01 - c2 * w1)
    if c2 == 0.0:
        roots = [-c0 / c1] if c1 != 0.0 else []
    else:
        disc = c1 * c1 - 4.0 * c2 * c0
        if disc < 0.0:
            return None
        q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
        roots = [q / c2] + ([c0 / q] if q != 0.0 else [])
    inside = [r for r in roots if a < r < b]
    return inside[0] if len(inside) == 1 else None


def _batch_sign_change(evaluate: Callable[[list[float]], None], seen: dict, lo: float,
                       hi: float, width: int) -> tuple[float, float]:
    """(a, b): neighbouring evaluated omegas with sigmas of opposite signs (or one zero).
    The first batch: `width` omegas splitting [lo, hi] evenly (the thirds for width 2, as
    `_sign_change`); while every sigma has the same sign, a batch of `width` omegas past the
    end where |sigma| is smaller, spaced by the secant's step through the two evaluated omegas
    there (at least a twelfth of the bracket), up to the end of the bracket."""
    span, step = hi - lo, (hi - lo) / 12.0
    evaluate([lo + i * span / (width + 1) for i in range(1, width + 1)])
    while True:
        pts = sorted(seen.items())
        for (wa, sa), (wb, sb) in zip(pts, pts[1:]):
            if sa * sb <= 0.0:
                return wa, wb
        up = abs(pts[-1][1]) <= abs(pts[0][1])
        (w1, s1), (w2, s2) = (pts[-2], pts[-1]) if up else (pts[1], pts[0])
        end = hi if up else lo
        if (end - w2) * (1 if up else -1) <= 0.0:
            told = ", ".join(f"sigma({w:g} rad/s) = {s:.4g} 1/s" for w, s in pts)
            raise BracketError(f"the growth rate has the same sign at every omega evaluated in "
                               f"the bracket [{lo:g}, {hi:g}] rad/s, up to the end the secant "
                               f"points to: {told}")
        slope = (s2 - s1) / (w2 - w1)
        reach = abs(s2 / slope) if slope != 0.0 and slope * s2 * (1 if up else -1) < 0.0 \
            else abs(end - w2)
        gap = max(step, reach)
        sign = 1.0 if up else -1.0
        batch = [w2 + sign * i * gap for i in range(1, width + 1)]
        batch = [min(hi, w) if up else max(lo, w) for w in batch]
        evaluate(list(dict.fromkeys(batch)))


def _serial_omega(a: float, s_a: float, b: float, s_b: float, x: float, tol: float,
                  widths: list[float], moved: list[str]) -> float:
    """The next omega of a one-at-a-time step in the sign change [a, b] (root estimate x,
    tol = rtol min(a, b); `_shrink`): after two evaluations that replaced the same end, the
    Illinois secant instead of x (the other end's sigma halved); when x is within 2 CLOSE tol
    of a bracket end, that end plus 2 CLOSE tol towards x (so that, x being right, the
    bracket is closed on the other side in one evaluation); else x itself, kept tol / 2
    inside the bracket; a bisection when two steps did not halve the bracket."""
    if moved[-2:] in (["b", "b"], ["a", "a"]):
        # one end replaced twice in a row: interpolation creeps up on the root from that
        # side (sigma strongly convex); Illinois: the secant with the other end's sigma
        # halved lands nearer that other end
        f_a, f_b = (0.5 * s_a, s_b) if moved[-1] == "b" else (s_a, 0.5 * s_b)
        x = a - f_a * (b - a) / (f_b - f_a)
    if len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]:
        return 0.5 * (a + b)
    if x - a <= 2.0 * CLOSE * tol:
        return min(a + 2.0 * CLOSE * tol, 0.5 * (a + b))
    if b - x <= 2.0 * CLOSE * tol:
        return max(b - 2.0 * CLOSE * tol, 0.5 * (a + b))
    return min(max(x, a + 0.5 * tol), b - 0.5 * tol)


WEIGHTED = 4.0     # _batch_omegas without a parabola: the unstable end's sigma over this


def _batch_omegas(a: float, b: float, secant: float, quad: float | None, tol: float,
                  widths: list[float], width: int, sigmas: tuple = (0.0, 0.0)
                  ) -> tuple[list[float], float]:
    """(omegas, root estimate) of a step of `width` omegas in the sign change [a, b]
    (`_shrink`): `width` omegas evenly over x +- delta around the parabola's root x,
    delta = max(CLOSE tol, e), e half the distance between the parabola's and the secant's
    roots (that distance bounds the cruder one's error; half of it did best on the test
    functions of tests/test_stability_batched.py), at most a quarter of the bracket, the
    batch moved so that it stays a margin (tol / 2, up to a twentieth of the bracket) inside
    the bracket's ends: a right estimate closes the bracket in one step. Without a parabola
    root: `width` omegas from the secant's root x_s to x_w, the secant's root with the
    unstable end's sigma divided by WEIGHTED (x_w is on the root's side of x_s when sigma is
    convex in omega, as the growth rates measured are: the chord's root comes first; before
    session 8 the second omega split the bracket instead, and at fig7's D_bar = 0.273 point,
    bracket 200-600, it was sigma_bar(422.2) = +10.4, no use to the search); a
    bisection-like batch when two steps did not halve the bracket."""
    if quad is None and not (len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]):
        # no third point: from the secant's root x_s to x_w, the secant with the unstable
        # end's sigma divided by WEIGHTED (the root of a convex sigma lies on that side)
        s_a, s_b = sigmas
        f_a, f_b = ((s_a / WEIGHTED, s_b) if s_a > s_b else (s_a, s_b / WEIGHTED))
        far = a - f_a * (b - a) / (f_b - f_a)
        batch = [secant + (far - secant) * i / (width - 1) for i in range(width)]
        return [min(max(c, a + 0.5 * tol), b - 0.5 * tol) for c in batch], secant
    if (len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]) or quad is None:
        # a bisection-like batch (the bracket at least halves)
        batch = [a + i * (b - a) / (width + 1) for i in range(1, width + 1)]
        return [min(max(c, a + 0.5 * tol), b - 0.5 * tol) for c in batch], secant
    delta = min(max(CLOSE * tol, 0.5 * abs(quad - secant)), 0.25 * (b - a))
    margin = max(0.5 * tol, min(delta, 0.05 * (b - a)))
    x = min(max(quad, a + margin + delta), b - margin - delta)
    return [x - delta + 2.0 * delta * i / (width - 1) for i in range(width)], x


def _shrink(evaluate: Callable[[list[float]], None], seen: dict, a: float, b: float,
            rtol: float, width_of: Callable[[], int]) -> tuple[float, float, float]:
    """(root, a, b): shrink the sign change [a, b] of the evaluated sigmas `seen` ({omega:
    sigma}, updated by evaluate(omegas)) until b - a <= 2 rtol min(a, b). Each step: the root
    estimate, the root in (a, b) of the parabola through a, b and the evaluated omega next
    nearest to the secant's root (`_quadratic_root`; the secant when there is none); then
    width_of() omegas: one (`_serial_omega`) or a batch (`_batch_omegas`); the new bracket is
    the sign change among the evaluated omegas nearest the estimate. The root returned is the
    secant's in the final bracket."""
    widths = [b - a]
    moved: list[str] = []          # the end ("a" or "b") each one-omega step replaced
    while True:
        s_a, s_b = seen[a], seen[b]
        if s_a == 0.0 or s_b == 0.0:
            root = a if s_a == 0.0 else b
            return root, root, root
        secant = a - s_a * (b - a) / (s_b - s_a)
        tol = rtol * min(abs(a), abs(b))
        if b - a <= 2.0 * tol:
            return min(max(secant, a), b), a, b
        others = sorted((w for w in seen if w not in (a, b)), key=lambda w: abs(w - secant))
        quad = None
        if others:
            quad = _quadratic_root([(a, s_a), (b, s_b), (others[0], seen[others[0]])], a, b)
        width = max(1, int(width_of()))
        if width >= 2:
            batch, x = _batch_omegas(a, b, secant, quad, tol, widths, width, (s_a, s_b))
        else:
            x = secant if quad is None else quad
            batch = [_serial_omega(a, s_a, b, s_b, x, tol, widths, moved)]
        evaluate(batch)
        inside = sorted(w for w in seen if a <= w <= b)
        changes = [(wl, wr) for wl, wr in zip(inside, inside[1:]) if seen[wl] * seen[wr] <= 0.0]
        a_new, b = min(changes, key=lambda c: abs(0.5 * (c[0] + c[1]) - x))
        moved = [] if width >= 2 else moved + ["a" if a_new != a else "b"]
        a = a_new
        widths.append(b - a)


def bracketed_root(sigma: Callable[[float], float], lo: float, hi: float,
                   rtol: float) -> tuple[float, float, float]:
    """(root, b_lo, b_hi): the root of sigma(omega) in [lo, hi] to the relative precision rtol
    and the final bracket, the closest evaluated omegas on either side of the root, with
    b_hi - b_lo <= 2 rtol omega (the uncertainty, half the bracket, is at most rtol omega).
    A sign change is found first (`_sign_change`: two interior omegas, then secant steps),
    then shrunk one omega at a time (`_shrink`: quadratic interpolation, closing steps,
    bisection as the safeguard); no omega is evaluated twice. Raises BracketError when sigma
    has the same sign all the way to an end of the bracket. The omegas asked for are a
    deterministic function of the sigmas returned (a resumed search asks for the same ones)."""
    return batched_root(lambda ws: [sigma(w) for w in ws], lo, hi, rtol, 1)


def batched_root(evaluate_many: Callable[[list[float]], list[float]], lo: float, hi: float,
                 rtol: float, width) -> tuple[float, float, float]:
    """bracketed_root with `width` omegas per step, for evaluating them at the same time:
    (root, b_lo, b_hi) with b_hi - b_lo <= 2 rtol omega. evaluate_many(omegas) returns their
    sigmas (in order). width: an int, or a callable returning the omegas the next step may
    evaluate (read before the sign change, then before every step: a search that gets worker
    slots while it runs). The sign change: with width 1 `_sign_change`, else
    `_batch_sign_change` (the same first two omegas, the thirds, for width 1 and 2); then
    `_shrink`, each step one omega or a batch as the width is then. Deterministic in the
    sigmas returned and the widths read; no omega is evaluated twice. A fixed width 1 is
    bracketed_root."""
    width_of = width if callable(width) else (lambda: width)
    seen: dict[float, float] = {}

    def evaluate(ws: list[float]) -> None:
        new = [w for w in dict.fromkeys(ws) if w not in seen]
        for w, s in zip(new, evaluate_many(new)):
            seen[w] = s

    first = max(1, int(width_of()))
    if first < 2:
        def one(w: float) -> float:
            evaluate([w])
            return seen[w]
        a, _, b, _ = _sign_change(one, lo, hi)
    else:
        a, b = _batch_sign_change(evaluate, seen, lo, hi, first)
    return _shrink(evaluate, seen, a, b, rtol, width_of)


def _seeded(seed: tuple | None) -> StabilityPoint | None:
    """A stand-in StabilityPoint that carries only an orbit state (analyse's start/other)."""
    return None if seed is None else StabilityPoint(seed[3], None, None, 0, seed=seed)


def remote_growth_rate(build: Callable, omega: float, seed: tuple | None,
                       kwargs: dict, other: tuple | None = None,
                       guess=None) -> StabilityPoint:
    """growth_rate in another process (critical_omega's executor): `build` must pickle (e.g.
    spec.SpecPeriodMaps); seed, other: the start points' orbit states (StabilityPoint.seed)
    or None; guess: the Ritz check's start vectors (floquet.ritz_start of the start point's
    multipliers) or None."""
    return growth_rate(build, omega, start=_seeded(seed), other=_seeded(other), guess=guess,
                       **kwargs)


def critical_omega(build: Callable, lo: float, hi: float, rtol: float = 1e-3,
                   on_point: Callable[[StabilityPoint], None] | None = None,
                   known: dict | None = None, warm: bool = True, executor=None,
                   parallel: int = 1, **kwargs) -> CriticalSearch:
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
        (floquet.warm_start), or from the orbits of the nearest evaluated omegas on either side
        interpolated (floquet.interpolated_start), instead of a full transient from the
        initial state.
    parallel, executor: `parallel` omegas per search step (batched_root), the first computed
        here and the others submitted to `executor` (a concurrent.futures executor with at
        least parallel - 1 workers; `build` must then pickle); a broken executor (a dead
        worker process) is dropped and its omegas computed here. parallel 1: bracketed_root,
        one omega at a time; a callable: read before every step (the worker slots the
        runner grants the point while it runs, runner/stability.py)."""
    points: list[StabilityPoint] = []
    known = dict(known or {})

    def evaluate_many(omegas: list[float]) -> list[float]:
        nonlocal executor
        found = {w: _lookup(known, w) for w in omegas}
        todo = [w for w in omegas if found[w] is None]
        starts = {w: seeded_neighbours(points, w) if warm else (None, None) for w in todo}
        futures = {}
        if executor is not None:
            for w in todo[1:]:
                seeds = [p.seed if p is not None else None for p in starts[w]]
                guess = None if starts[w][0] is None else ritz_start(starts[w][0].multipliers)
                futures[w] = executor.submit(remote_growth_rate, build, w, seeds[0], kwargs,
                                             seeds[1], guess)
        for w in todo:
            p = None
            if w in futures:
                try:
                    p = futures[w].result()
                except BrokenExecutor:
                    executor = None
            if p is None:
                p = growth_rate(build, w, start=starts[w][0], other=starts[w][1], **kwargs)
            found[w] = p
            if on_point is not None:
                on_point(p)
        points.extend(found[w] for w in omegas)
        return [found[w].growth_rate for w in omegas]

    def width() -> int:
        if executor is None:
            return 1
        return max(1, int(parallel() if callable(parallel) else parallel))
    root, b_lo, b_hi = batched_root(evaluate_many, lo, hi, rtol, width)
    return CriticalSearch(root, b_lo, b_hi, points)
