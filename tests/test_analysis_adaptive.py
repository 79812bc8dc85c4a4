"""Adaptive omega choice of the buckling_time protocol (helix_cli.analysis.adaptive), against a
synthetic oracle: runs buckle after tau = C_tau/(omega - omega_b) (Eq. S6) with a seeded
multiplicative scatter, and only if tau <= the run's duration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helix_cli.analysis.adaptive import AdaptiveSettings, next_omegas, run_rounds
from helix_cli.analysis.buckling import fit_buckling_times

OMEGA_B, C_TAU, DURATION = 3.686, 29.9, 40.0     # the Fig. S5 helix: rad/s, rad, s


def oracle(omega, scatter, rng):
    """(buckled, tau) of one run: Eq. S6 with a relative scatter, None when not buckled."""
    if omega <= OMEGA_B:
        return False, None
    tau = C_TAU / (omega - OMEGA_B) * (1.0 + scatter * rng.standard_normal())
    return (True, tau) if tau <= DURATION else (False, None)


def drive(start, lo, hi, settings, scatter=0.003, seed=1):
    """The runner's loop without a database: returns (omega, buckled, tau, decisions)."""
    rng = np.random.default_rng(seed)
    return run_rounds(lambda ws: [oracle(w, scatter, rng) for w in ws], start, DURATION,
                      (lo, hi), settings)


def test_refines_omega_b_to_the_target_from_a_coarse_range():
    s = AdaptiveSettings(target_ci=0.005, per_round=4, max_rounds=8)
    # Round 0: 5 evenly spaced values over a wide range, only 2 of them above threshold.
    omega, buckled, tau, decs = drive(np.linspace(2.0, 6.0, 5), 2.0, 6.0, s)
    last = decs[-1]
    assert last.done and last.rel_ci is not None, f"not finished: {last.note}"
    assert last.rel_ci <= s.target_ci, f"rel. CI {last.rel_ci} vs target {s.target_ci}"
    # The 95 % interval must contain the truth (seeded; 0.3 % scatter).
    assert abs(last.omega_b - OMEGA_B) <= last.omega_b_ci95, \
        f"omega_b {last.omega_b} +- {last.omega_b_ci95} vs truth {OMEGA_B}"
    # F_M runs: an unbuckled run in [0.97, 0.99] omega_b and one in [0.925, 0.975] omega_b.
    r = omega[~buckled] / OMEGA_B
    assert np.any((r >= 0.97) & (r <= 0.99)), f"no F_M run at 2 % below: {sorted(r)}"
    assert np.any((r >= 0.925) & (r <= 0.975)), f"no F_M run at 5 % below: {sorted(r)}"
    # Cost: a handful of rounds, each run no longer than the duration by construction.
    assert len(decs) <= 6 and omega.size <= 5 + 4 * 5, f"{len(decs)} rounds, {omega.size} runs"
    # The refined runs sit where Eq. S6 puts tau in (0.1, 1) x duration (informative ones).
    t = np.array([v for v in tau if v is not None])
    assert np.sum(t > 0.3 * DURATION) >= 3, f"too few slow runs near threshold: {sorted(t)}"


def test_same_results_give_the_same_choice():
    s = AdaptiveSettings()
    a = drive(np.linspace(2.0, 6.0, 5), 2.0, 6.0, s, seed=5)
    b = drive(np.linspace(2.0, 6.0, 5), 2.0, 6.0, s, seed=5)
    assert np.array_equal(a[0], b[0]), "the omega sequence must be a function of the results"


def test_no_buckling_in_range_extends_then_stops():
    s = AdaptiveSettings(per_round=3)
    dec = next_omegas([1.0, 2.0], [False, False], [None, None], DURATION, (1.0, 3.0), s, 1)
    assert not dec.done and len(dec.new) == 3 and max(dec.new) == pytest.approx(3.0)
    assert min(dec.new) > 2.0, f"new omegas {dec.new} must lie above the unbuckled ones"
    dec = next_omegas([1.0, 2.0, 3.0], [False] * 3, [None] * 3, DURATION, (1.0, 3.0), s, 2)
    assert dec.done and not dec.new and "above" in dec.note, dec.note


def test_max_rounds_stops_even_when_the_target_is_not_met():
    s = AdaptiveSettings(target_ci=1e-6, max_rounds=2)
    omega, buckled, tau, decs = drive(np.linspace(2.0, 6.0, 5), 2.0, 6.0, s)
    assert len(decs) == 3 and decs[-1].done and "max_rounds" in decs[-1].note, \
        [d.note for d in decs]


def test_new_values_stay_in_range_and_apart():
    s = AdaptiveSettings(per_round=6, min_separation=0.01)
    w = [3.8, 4.0, 4.5, 5.0]
    b = [True] * 4
    t = [C_TAU / (x - OMEGA_B) for x in w]
    dec = next_omegas(w, b, t, DURATION, (3.0, 4.6), s, 1)
    allw = np.sort(np.r_[w, dec.new])
    assert all(3.0 <= x <= 4.6 for x in dec.new), dec.new
    gaps = np.diff(allw) / allw[:-1]
    assert gaps.min() > 0.01 - 1e-12, f"relative spacing {gaps.min()} < 0.01"


def test_fit_of_exact_times_needs_no_refinement_beyond_the_F_M_runs():
    # Exact Eq. S6 times: the fit's interval is ~0 at once; only the F_M runs are added.
    w = OMEGA_B * np.array([1.05, 1.1, 1.2, 1.3, 1.4])
    t = C_TAU / (w - OMEGA_B)
    fit = fit_buckling_times(w, t)
    assert fit.omega_b_ci95 / fit.omega_b < 1e-6
    dec = next_omegas(w, [True] * 5, t, 1e6, (1.0, 10.0), AdaptiveSettings(), 1)
    assert not dec.done and len(dec.new) == 2
    assert np.allclose(sorted(dec.new), [OMEGA_B * 0.95, OMEGA_B * 0.98], rtol=1e-6), dec.new
    w2 = np.r_[w, dec.new]
    dec2 = next_omegas(w2, [True] * 5 + [False] * 2, list(t) + [None, None], 1e6,
                       (1.0, 10.0), AdaptiveSettings(), 2)
    assert dec2.done and not dec2.new, dec2.note


def test_a_tight_fit_through_few_runs_does_not_stop_the_refinement():
    w = OMEGA_B * np.array([1.1, 1.2, 1.4])
    t = C_TAU / (w - OMEGA_B)
    dec = next_omegas(w, [True] * 3, t, DURATION, (1.0, 10.0), AdaptiveSettings(), 1)
    assert not dec.done and dec.new and "only 3 < 5 buckled" in dec.note, dec.note


@pytest.mark.parametrize("bad", [dict(target_ci=0), dict(per_round=0), dict(below=(1.2,)),
                                 dict(min_buckled=2)])
def test_settings_are_checked(bad):
    with pytest.raises(ValueError):
        AdaptiveSettings(**bad)
