"""Automatic choice of omega for the buckling_time protocol (Sec. S4, Eq. S6).

One decision per round: from the runs done so far at one configuration (omega, buckled within
the run's duration, tau), which omega values to run next, or that omega_b is known well enough.
Pure functions of the run results: the runner calls `next_omegas` after each round, and the
same results always give the same choice, so an interrupted adaptive sweep resumes exactly.

Strategy (all omega in rad/s, t in s):
1. No run buckled: extend towards the top of the search range.
2. Fewer than 3 buckled runs (no Eq. S6 fit yet): place runs just above the bracket's estimate
   of omega_b, at offsets where Eq. S6 predicts tau between ~0.15 and ~0.7 of the duration.
3. A fit: stop when its 95 % half-width relative to omega_b is <= target_ci, at least
   min_buckled runs buckled, and the steady runs just below omega_b that define F_M exist; else add runs at omega_b + C_tau/tau_k with
   tau_k = duration x (0.75 ... 0.15): the slow runs near threshold are the ones that pin
   omega_b, the fast ones C_tau.
The F_M runs (`below` fractions: omega_b (1 - b)) are added as soon as the relative interval
is below `below_after` (so they run alongside the last refinement rounds), and again when a
later estimate moves omega_b enough that an earlier one no longer qualifies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from helix_cli.analysis.buckling import (FIT_WINDOW, fit_near_threshold,
                                         refine_buckling_estimate)


@dataclass(frozen=True)
class AdaptiveSettings:
    """How far to refine. target_ci: 95 % half-width of omega_b / omega_b; per_round: omega
    values added per round; max_rounds: refinement rounds after the first; below: fractions b
    for the F_M runs at omega_b (1 - b); below_after: relative half-width from which the F_M
    runs are placed; min_separation: closest relative spacing of two omega values; relative:
    weighting of the Eq. S6 fit (as `summarize_groups`, whose default is unweighted);
    min_buckled: buckled runs needed before the interval may stop the refinement (3 points
    leave 1 degree of freedom: a fit through them can be tight by chance)."""

    target_ci: float = 0.005
    per_round: int = 4
    max_rounds: int = 4
    below: tuple[float, ...] = (0.02, 0.05)
    below_after: float = 0.02
    min_separation: float = 0.002
    relative: bool = False
    min_buckled: int = 5

    def __post_init__(self):
        if not 0 < self.target_ci < 1:
            raise ValueError(f"target_ci must be in (0, 1), got {self.target_ci}")
        if self.per_round < 1:
            raise ValueError(f"per_round must be >= 1, got {self.per_round}")
        if self.max_rounds < 0:
            raise ValueError(f"max_rounds must be >= 0, got {self.max_rounds}")
        if self.min_buckled < 3:
            raise ValueError(f"min_buckled must be >= 3 (Eq. S6 fit), got {self.min_buckled}")
        if any(not 0 < b < 1 for b in self.below):
            raise ValueError(f"below fractions must be in (0, 1), got {self.below}")


@dataclass(frozen=True)
class OmegaDecision:
    """new: omega values to run next [rad/s] (empty when done); done: nothing more to do;
    omega_b, omega_b_ci95: the current estimate [rad/s] (None before a fit or a bracket);
    rel_ci: omega_b_ci95 / omega_b; note: why."""

    new: tuple[float, ...]
    done: bool
    omega_b: float | None = None
    omega_b_ci95: float | None = None
    rel_ci: float | None = None
    note: str = ""
    n_buckled: int = 0
    extra: dict = field(default_factory=dict)


def _fresh(candidates, existing, lo: float, hi: float, sep: float) -> list[float]:
    """Candidates clipped to [lo, hi], dropping those within relative `sep` of an existing
    or an already accepted value."""
    taken = list(existing)
    out = []
    for w in candidates:
        w = float(min(max(w, lo), hi))
        if all(abs(w - v) > sep * max(abs(v), 1e-300) for v in taken):
            out.append(w)
            taken.append(w)
    return out


def _below_runs(omega_b: float, omega, buckled, settings: AdaptiveSettings) -> list[float]:
    """F_M runs still missing: for each b, an unbuckled run with omega / omega_b in
    [1 - 1.5 b, 1 - 0.5 b] (below omega_b, but not too far)."""
    w_unb = omega[~buckled]
    want = []
    for b in settings.below:
        r = w_unb / omega_b
        if not np.any((r >= 1 - 1.5 * b) & (r <= 1 - 0.5 * b)):
            want.append(omega_b * (1 - b))
    return want


def next_omegas(omega, buckled, tau, duration: float, omega_range: tuple[float, float],
                settings: AdaptiveSettings = AdaptiveSettings(),
                round_index: int = 1, avoid=()) -> OmegaDecision:
    """The next omega values of one configuration.

    omega: omega of the completed runs, shape (n,) [rad/s]; buckled: shape (n,) bool (a run
    that stopped on wall contact counts as buckled, as in the group summary); tau: buckling
    times [s] (NaN or None where unbuckled); duration: the runs' length [s]; omega_range:
    (min, max) [rad/s] the search may use; round_index: 1 for the first refinement round
    (after the initial grid); past settings.max_rounds the decision is `done`; avoid: omega
    values not to propose again (e.g. of failed runs) [rad/s].
    """
    omega = np.asarray(omega, dtype=float).ravel()
    buckled = np.asarray(buckled, dtype=bool).ravel()
    tau = np.array([np.nan if v is None else v for v in np.ravel(tau)], dtype=float)
    lo, hi = (float(v) for v in omega_range)
    sep, n_new = settings.min_separation, settings.per_round
    taken = list(omega) + [float(w) for w in avoid]
    if omega.size == 0:
        return OmegaDecision((), True, note="no completed runs to refine from")
    if round_index > settings.max_rounds:
        return OmegaDecision((), True, note=f"max_rounds = {settings.max_rounds} reached")
    timed = buckled & np.isfinite(tau) & (tau > 0)
    n_b = int(timed.sum())

    if not buckled.any():
        top = float(omega.max())
        if top >= hi * (1 - sep):
            return OmegaDecision((), True, note=f"no run buckled up to the top of the range "
                                 f"({hi:.6g} rad/s): omega_b lies above it")
        new = _fresh(np.geomspace(top, hi, n_new + 1)[1:], taken, lo, hi, sep)
        return OmegaDecision(tuple(new), False, note="no run buckled: towards the range top")

    # Eq. S6 holds near the threshold only (fit_near_threshold): runs far above the slowest
    # buckled one inform neither the fit nor the bracket's two-run estimate.
    near = timed & (omega <= FIT_WINDOW * omega[timed].min()) if n_b else timed
    fit = None
    if n_b >= 3:
        try:
            fit, used = fit_near_threshold(omega[timed], tau[timed], relative=settings.relative)
        except ValueError:
            fit = None
        if fit is not None and ("omega_b_at_bound" in fit.flags or not fit.omega_b > 0
                                or not math.isfinite(fit.omega_b_ci95)
                                or fit.omega_b_ci95 > 0.5 * fit.omega_b):
            fit = None
        if fit is not None:
            n_b = int(used.sum())

    if fit is None:
        keep = ~timed | near
        br = refine_buckling_estimate(omega[keep], buckled[keep], duration, tau=tau[keep])
        est = br.estimate
        c_tau = None
        if int(near.sum()) >= 2:
            w, t = omega[near], tau[near]
            c_tau = float(np.median(t * (w - est))) if est is not None else None
        if est is None or not br.consistent:
            est = float(omega[buckled].min()) * 0.97
        # By Eq. S6, tau = C_tau/(omega - omega_b): aim at tau ~ (0.7 ... 0.15) duration.
        if c_tau is not None and c_tau > 0:
            offsets = c_tau / (duration * np.geomspace(0.7, 0.15, n_new))
        else:
            offsets = est * np.geomspace(0.03, 0.3, n_new)
        # Below the slowest buckled run and above the fastest unbuckled one first.
        new = _fresh(est + offsets, taken, lo, hi, sep)
        return OmegaDecision(tuple(new), not new, omega_b=est, n_buckled=n_b,
                             note=f"{n_b} buckled run(s), no usable Eq. S6 fit yet: {br.note}")

    wb, ci = fit.omega_b, fit.omega_b_ci95
    rel = ci / wb if wb > 0 else math.inf
    below = _below_runs(wb, omega, buckled, settings) if rel <= settings.below_after else []
    if rel <= settings.target_ci and n_b >= settings.min_buckled:
        new = _fresh(below, taken, lo, hi, sep)
        note = (f"omega_b = {wb:.6g} +- {ci:.3g} rad/s ({100 * rel:.2f} %) <= target "
                f"{100 * settings.target_ci:.2f} %")
        note += "; adding the F_M runs below omega_b" if new else "; done"
        return OmegaDecision(tuple(new), not new, wb, ci, rel, note, n_b)
    offsets = fit.C_tau / (duration * np.geomspace(0.75, 0.15, n_new))
    new = _fresh(list(wb + offsets) + below, taken, lo, hi, sep)
    if not new:
        new = _fresh(wb + 0.5 * offsets, taken, lo, hi, sep)
    why = (f"> target {100 * settings.target_ci:.2f} %" if rel > settings.target_ci else
           f"but only {n_b} < {settings.min_buckled} buckled runs")
    note = f"omega_b = {wb:.6g} +- {ci:.3g} rad/s ({100 * rel:.2f} %) {why}: {len(new)} more"
    if not new:
        note += "; no new omega possible (range or spacing exhausted)"
    return OmegaDecision(tuple(new), not new, wb, ci, rel, note, n_b)


def run_rounds(run, start, duration: float, omega_range: tuple[float, float],
               settings: AdaptiveSettings = AdaptiveSettings()):
    """The adaptive loop without a database, for planning and tests.

    run(omegas) -> [(buckled, tau or None)] for a list of omega [rad/s] (e.g. an Eq. S6
    oracle); start: round 0. Returns (omega (n,), buckled (n,), tau list, decisions).
    """
    omega, buckled, tau, decisions = [], [], [], []
    todo = list(start)
    for rnd in range(1, settings.max_rounds + 2):
        for w, (b, t) in zip(todo, run(todo)):
            omega.append(w)
            buckled.append(bool(b))
            tau.append(t)
        dec = next_omegas(omega, buckled, tau, duration, omega_range, settings, rnd)
        decisions.append(dec)
        if dec.done or not dec.new:
            break
        todo = list(dec.new)
    return np.array(omega), np.array(buckled, dtype=bool), tau, decisions
