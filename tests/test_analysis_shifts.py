"""Tests of helix_cli.analysis.shifts: Eqs. 24-26, error propagation (S1.1), group summaries.

Truths are closed forms, Monte Carlo sampling and an independent solver (scipy curve_fit);
the synthetic groups use the paper's shifts (Sec. IV: Delta omega_b = -1.9% at D_bar = 0.273,
-7.5% at 0.143) so the numbers look like the real ones.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize

from helix_cli.analysis.buckling import suggest_omegas
from helix_cli.analysis.shifts import (
    compute_shifts,
    fit_inverse_distance,
    group_key,
    inversion_sigma,
    relative_shift,
    summarize_groups,
)


# ---------------------------------------------------------------- Eqs. 24-25 + propagation

def test_relative_shift_closed_form_and_monte_carlo():
    shift, sig = relative_shift(0.925, 1.0, 0.01, 0.02)
    assert abs(shift + 0.075) < 1e-15, f"shift {shift} vs -0.075"
    want = math.hypot(0.01, 0.925 * 0.02)
    assert abs(sig - want) < 1e-15, f"sigma {sig} vs {want}"
    # Monte Carlo of (v - r)/r with independent Gaussian errors of 1%: first-order
    # propagation is exact to O(sigma^2) = 1e-4 relative; 2e5 samples give the sample std to
    # 0.16%, so a 1% tolerance separates a correct formula from e.g. a missing v/r factor.
    rng = np.random.default_rng(5)
    v, r, sv, sr = 3.6, 3.9, 0.036, 0.039
    mc = (v + sv * rng.standard_normal(200_000)) / (r + sr * rng.standard_normal(200_000)) - 1
    _, sig = relative_shift(v, r, sv, sr)
    assert abs(mc.std() / sig - 1) < 0.01, f"sigma_shift {sig} vs Monte Carlo {mc.std()}"
    arr, arr_sig = relative_shift(np.array([1.1, 0.9]), 1.0, 0.0, 0.0)
    assert np.allclose(arr, [0.1, -0.1]) and np.all(arr_sig == 0), f"array shift {arr}"
    with pytest.raises(ValueError):
        relative_shift(1.0, 0.0)
    assert abs(float(inversion_sigma(-2.0, 0.05)) - 0.1) < 1e-15, "|value| x E"


# ---------------------------------------------------------------- Eq. 26

D_GRID = np.array([0.15, 0.2, 0.273, 0.34, 0.5, 0.75, 1.0, 1.5, 2.0])


def test_inverse_distance_noise_free_and_log_slope():
    fit = fit_inverse_distance(np.append(D_GRID, np.inf), np.append(0.066 / D_GRID, 0.0))
    assert fit.n == D_GRID.size, f"infinite D_bar not dropped: n {fit.n}"
    assert abs(fit.C_F - 0.066) < 1e-14, f"C_F {fit.C_F} vs 0.066"
    assert abs(fit.exponent + 1) < 1e-12, f"log-log exponent {fit.exponent} vs -1"
    assert abs(fit.prefactor - 0.066) < 1e-13, f"prefactor {fit.prefactor}"
    p = fit_inverse_distance(D_GRID, 0.05 * D_GRID**-1.3)
    assert abs(p.exponent + 1.3) < 1e-12, f"exponent {p.exponent} vs -1.3"
    neg = fit_inverse_distance(D_GRID, 0.066 / D_GRID - 0.05)
    assert math.isnan(neg.exponent) and neg.flags, "dF <= 0 must disable the log-log fit"
    with pytest.raises(ValueError):
        fit_inverse_distance([0.2], [0.3])


def test_inverse_distance_matches_curve_fit_weighted():
    rng = np.random.default_rng(9)
    sig = 0.01 + 0.02 / D_GRID  # errors larger close to the wall
    y = 0.066 / D_GRID + sig * rng.standard_normal(D_GRID.size)
    fit = fit_inverse_distance(D_GRID, y, sigma=sig)
    p, cov = optimize.curve_fit(lambda D, c: c / D, D_GRID, y, p0=(0.05,), sigma=sig)
    assert abs(fit.C_F - p[0]) < 1e-10, f"C_F {fit.C_F} vs curve_fit {p[0]}"
    assert abs(fit.C_F_sigma / math.sqrt(cov[0, 0]) - 1) < 1e-6, "C_F standard error"


def test_inverse_distance_ci_coverage():
    # Nominal 95% (t, n-1 dof) for a model that is exactly linear in C_F: coverage must be
    # 0.95 +- 0.011 (binomial, 400 trials). [0.85, 0.99] catches an unscaled variance (unit
    # weights with noise 0.03 -> intervals 33x too wide, coverage 1.0) or a missing sqrt;
    # a normal quantile instead of t(8) (coverage 0.91) is not resolvable with 400 trials.
    rng = np.random.default_rng(13)
    hits = 0
    for _ in range(400):
        y = 0.066 / D_GRID + 0.03 * rng.standard_normal(D_GRID.size)
        fit = fit_inverse_distance(D_GRID, y)
        hits += abs(fit.C_F - 0.066) <= fit.C_F_ci95
    assert 0.85 <= hits / 400 <= 0.99, f"C_F CI coverage {hits / 400}"


# ---------------------------------------------------------------- group summaries

C_TAU, E_INV = 29.9, 0.03
OMEGA_B = {None: 3.9, 0.273: 3.9 * (1 - 0.019), 0.143: 3.9 * (1 - 0.075)}  # Sec. IV shifts
K_FP = {None: 1.0e-4, 0.273: 1.3e-4, 0.143: 1.6e-4}  # F_p = k omega [N s/rad]


def _records(D, pitch=0.236, radius=0.0542, wb=None, k=None, T=None, Fs=None):
    wb = OMEGA_B[D] if wb is None else wb
    k = K_FP[D] if k is None else k
    recs = []
    for i, w in enumerate(suggest_omegas(wb)):  # buckling_time protocol
        recs.append(dict(run_id=f"bt{D}-{i}", protocol="buckling_time", omega=w,
                         wall_distance_ratio=D, pitch_ratio=pitch, radius_ratio=radius,
                         buckled=True, tau=C_TAU / (w - wb), f_p_mean=None,
                         inversion_error_mean=E_INV, time_scale=T, force_scale=Fs))
    for i, frac in enumerate([0.5, 0.7, 0.9, 0.98]):  # constant protocol, unbuckled
        w = frac * wb
        recs.append(dict(run_id=f"c{D}-{i}", protocol="constant", omega=w,
                         wall_distance_ratio=D, pitch_ratio=pitch, radius_ratio=radius,
                         buckled=False, tau=None, f_p_mean=k * w, f_p_std=0.1 * k * w,
                         inversion_error_mean=E_INV, time_scale=T, force_scale=Fs))
    return recs


def test_summaries_and_shifts_recover_synthetic_truth():
    recs = _records(None) + _records(0.273) + _records(0.143)
    groups = summarize_groups(recs)
    assert len(groups) == 3, f"{len(groups)} groups"
    by_d = {g.wall_distance_ratio: g for g in groups}
    for D, g in by_d.items():
        assert g.omega_b_method == "fit" and g.n_fit == 6, f"D {D}: {g.omega_b_method}"
        assert abs(g.omega_b - OMEGA_B[D]) < 1e-9, f"D {D}: omega_b {g.omega_b}"
        assert abs(g.C_tau - C_TAU) < 1e-7, f"D {D}: C_tau {g.C_tau}"
        want_fm = K_FP[D] * 0.98 * OMEGA_B[D]  # largest omega below omega_b
        assert abs(g.F_M - want_fm) < 1e-15, f"D {D}: F_M {g.F_M} vs {want_fm}"
        assert abs(g.F_M_extrapolated - K_FP[D] * OMEGA_B[D]) < 1e-15, "linear F_p at omega_b"
        assert abs(g.omega_b_sigma - E_INV * OMEGA_B[D]) < 1e-15, "inversion sigma E omega_b"
        assert not any("buckled below" in f for f in g.flags), g.flags

    rows = {r["wall_distance_ratio"]: r for r in compute_shifts(groups, "no_wall")}
    for D, want in [(0.273, -0.019), (0.143, -0.075)]:
        assert abs(rows[D]["d_omega_b"] - want) < 1e-12, f"d_omega_b({D}) {rows[D]['d_omega_b']}"
        want_f = K_FP[D] * OMEGA_B[D] / (K_FP[None] * OMEGA_B[None]) - 1
        assert abs(rows[D]["d_F_M"] - want_f) < 1e-12, f"d_F_M({D}) {rows[D]['d_F_M']}"
        # sigma of a ratio of two values with the same relative error E: E (v/r) sqrt(2)
        want_s = E_INV * (1 + want) * math.sqrt(2)
        assert abs(rows[D]["d_omega_b_sigma"] - want_s) < 1e-12, "propagated sigma"
    assert rows[None]["d_omega_b"] == 0 and rows[None]["d_omega_b_sigma"] == 0, "reference"

    fig6 = {r["wall_distance_ratio"]: r for r in compute_shifts(groups, 0.273)}
    want = OMEGA_B[0.143] / OMEGA_B[0.273] - 1  # Sec. IV: -5.8% in the paper's simulations
    assert abs(fig6[0.143]["d_omega_b"] - want) < 1e-12, f"Fig. 6 shift {fig6[0.143]}"
    assert fig6[0.143]["reference"] == 0.273


def test_wall_contact_taus_are_flagged():
    recs = _records(0.143)
    assert not any("wall-contact" in f for f in summarize_groups(recs)[0].flags)
    for r in recs[:2]:
        r["stopped"] = "wall_contact"
    flags = summarize_groups(recs)[0].flags
    assert any("tau of 2 of 6 fitted runs is the wall-contact time" in f for f in flags), flags
    for r in recs[:4]:
        r["stopped"] = "wall_contact"
    g = summarize_groups(recs)[0]
    assert g.omega_b is None and g.omega_b_method == "contact-limited", (g.omega_b, g.flags)
    assert any("contact-limited" in f for f in g.flags), g.flags


def test_missing_reference_and_fallbacks():
    recs = _records(0.2, pitch=0.1, wb=3.0, k=1e-4)  # no no-wall group for this pitch
    rows = compute_shifts(summarize_groups(recs), "no_wall")
    assert rows[0]["d_omega_b"] is None and "no reference group" in rows[0]["flags"][0]

    # Ramp fallback: a single ramp run carries omega_b_ramp; constant runs give F_M.
    ramp = [dict(run_id="r", protocol="ramp", omega=4.5, wall_distance_ratio=None,
                 pitch_ratio=0.3, radius_ratio=0.05, buckled=True, tau=900.0,
                 omega_b_ramp=3.95, inversion_error_mean=0.02)]
    const = [dict(run_id=f"c{i}", protocol="constant", omega=w, wall_distance_ratio=None,
                  pitch_ratio=0.3, radius_ratio=0.05, buckled=False, f_p_mean=2e-4 * w,
                  inversion_error_mean=0.04) for i, w in enumerate([3.0, 3.5, 3.9])]
    (g,) = summarize_groups(ramp + const)
    assert g.omega_b_method == "ramp" and g.omega_b == 3.95, f"{g.omega_b_method} {g.omega_b}"
    assert abs(g.F_M - 2e-4 * 3.9) < 1e-15 and g.F_M_omega == 3.9, f"F_M {g.F_M}"
    assert abs(g.F_M_sigma - 0.04 * g.F_M) < 1e-15, "F_M sigma from E of the F_M run"
    assert abs(g.omega_b_sigma - 0.02 * 3.95) < 1e-15, "omega_b sigma from E of the ramp run"

    # Bracket fallback: constant runs only, buckled above 3.8, no tau recorded.
    br = [dict(run_id=f"b{i}", protocol="constant", omega=w, wall_distance_ratio=0.5,
               pitch_ratio=0.3, radius_ratio=0.05, buckled=w > 3.85, tau=None,
               f_p_mean=1e-4 * w) for i, w in enumerate([3.0, 3.8, 3.9, 4.2])]
    (g,) = summarize_groups(br, uncertainty="fit")
    assert g.omega_b_method == "bracket" and abs(g.omega_b - 3.85) < 1e-12, f"{g.omega_b}"
    assert abs(g.omega_b_ci95 - 0.05) < 1e-12 and g.F_M_omega == 3.8, f"{g.omega_b_ci95}"

    # A run that buckled below the fitted omega_b is reported.
    odd = _records(None) + [dict(run_id="odd", protocol="constant", omega=3.0,
                                 wall_distance_ratio=None, pitch_ratio=0.236,
                                 radius_ratio=0.0542, buckled=True, tau=None)]
    (g,) = summarize_groups(odd)
    assert any("buckled below omega_b: runs odd" in f for f in g.flags), g.flags


def test_shifts_use_normalized_values_when_scales_differ():
    # Same dimensional omega_b in both groups, but the wall group's time scale mu l^4/EI is
    # 1.1x larger (e.g. a more viscous bath): omega_bar_b differs by +10% (Eq. 21).
    recs = (_records(None, wb=3.9, T=200.0, Fs=1e-3)
            + _records(0.3, wb=3.9, k=K_FP[None], T=220.0, Fs=2e-3))
    rows = {r["wall_distance_ratio"]: r for r in compute_shifts(summarize_groups(recs))}
    assert abs(rows[0.3]["d_omega_b"] - 0.1) < 1e-9, f"d_omega_b {rows[0.3]['d_omega_b']}"
    assert abs(rows[0.3]["d_F_M"] + 0.5) < 1e-9, f"d_F_M on F_bar {rows[0.3]['d_F_M']}"


def test_group_key_no_wall_and_rounding():
    a = group_key(dict(pitch_ratio=0.236, radius_ratio=0.0542, wall_distance_ratio=math.inf))
    b = group_key(dict(pitch_ratio=0.236 + 1e-13, radius_ratio=0.0542))
    assert a == b == (0.236, 0.0542, None), f"keys {a} {b}"
    with pytest.raises(ValueError):
        summarize_groups([], uncertainty="bogus")
