"""Tests of helix_cli.analysis.buckling against closed forms and synthetic data with known truth.

The synthetic truth is the paper's Fig. S5 rod: omega_b = 3.686 rad/s, C_tau = 29.9 (Sec. S4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize, stats

from helix_cli.analysis.buckling import (
    fit_ci_coverage,
    buckling_time,
    fit_buckling_times,
    max_propulsive_force,
    ramp_buckling_velocity,
    ramp_lag,
    refine_buckling_estimate,
    suggest_omegas,
)

WB, CT = 3.686, 29.9  # Fig. S5 [rad/s], [rad]


# ---------------------------------------------------------------- buckling_time

def test_buckling_time_exact_for_linear_descent():
    # h = 1 - 0.01 t crosses 0.9 at t = 10 s; samples every 3 s do not hit it, and linear
    # interpolation of a linear signal is exact (round-off only).
    t = np.arange(0.0, 30.0, 3.0)
    tau = buckling_time(t, 1.0 - 0.01 * t)
    assert tau is not None and abs(tau - 10.0) < 1e-12, f"tau {tau} vs 10"


def test_buckling_time_interpolation_error_bound():
    # h = 1 - a t^2: root t* = sqrt(0.1/a). Linear interpolation of the root of a smooth f on
    # a step dt errs by at most dt^2 max|f''| / (8 min|f'|) on the bracketing interval.
    a, dt = 1e-3, 1.7
    t = np.arange(0.0, 20.0, dt)
    got = buckling_time(t, 1.0 - a * t**2)
    want = math.sqrt(0.1 / a)
    k = np.searchsorted(t, want)
    bound = dt**2 * (2 * a) / (8 * 2 * a * t[k - 1])
    assert abs(got - want) <= bound, f"tau {got} vs {want}, bound {bound}"
    naive = t[k]  # first sample below: what no interpolation would return
    assert abs(got - want) < abs(naive - want) / 5, f"interpolated {got} not better than {naive}"


def test_buckling_time_none_start_nan_and_first_crossing():
    t = np.linspace(0, 10, 11)
    assert buckling_time(t, np.full(11, 1.04)) is None, "never crosses: expected None"
    assert buckling_time(t, np.full(11, 0.5)) == 0.0, "starts below threshold: expected t[0]"
    h = np.ones(11)
    h[3] = 0.8  # a first dip at t=3 counts (definition: first crossing)
    h[7:] = 0.5
    got = buckling_time(t, h)
    assert abs(got - 2.5) < 1e-12, f"first crossing {got} vs 2.5"
    h2 = 1.0 - 0.05 * t
    h2[2] = np.nan  # NaN is skipped: crossing between t=1 (0.95) and t=3 (0.85) -> 2.0
    assert abs(buckling_time(t, h2) - 2.0) < 1e-12, "NaN sample not skipped"
    assert abs(buckling_time(t, 1.0 - 0.05 * t, threshold=0.7) - 6.0) < 1e-12, "threshold"


# ---------------------------------------------------------------- fit of Eq. S6

def test_fit_noise_free_recovers_truth():
    w = suggest_omegas(3.7)
    fit = fit_buckling_times(w, CT / (w - WB))
    assert abs(fit.omega_b - WB) < 1e-9 * WB, f"omega_b {fit.omega_b} vs {WB}"
    assert abs(fit.C_tau - CT) < 1e-8 * CT, f"C_tau {fit.C_tau} vs {CT}"
    assert fit.n == 6 and fit.dof == 4 and not fit.flags, f"n {fit.n} flags {fit.flags}"
    assert np.max(np.abs(fit.residuals)) < 1e-8, f"residuals {fit.residuals}"


def test_fit_agrees_with_curve_fit():
    # An independent solver (scipy curve_fit, LM) on the same noisy data: same estimate and
    # same 95% half-widths (t quantile, n-2 dof) to solver tolerance.
    rng = np.random.default_rng(7)
    w = suggest_omegas(3.7, n=8)
    tau = CT / (w - WB) + 3.0 * rng.standard_normal(w.size)
    fit = fit_buckling_times(w, tau)
    p, cov = optimize.curve_fit(lambda x, wb, c: c / (x - wb), w, tau, p0=(3.6, 25.0))
    ci = stats.t.ppf(0.975, w.size - 2) * np.sqrt(np.diag(cov))
    assert abs(fit.omega_b - p[0]) < 1e-6, f"omega_b {fit.omega_b} vs curve_fit {p[0]}"
    assert abs(fit.C_tau - p[1]) < 1e-4, f"C_tau {fit.C_tau} vs curve_fit {p[1]}"
    assert abs(fit.omega_b_ci95 / ci[0] - 1) < 1e-3, f"ci {fit.omega_b_ci95} vs {ci[0]}"
    assert abs(fit.C_tau_ci95 / ci[1] - 1) < 1e-3, f"ci {fit.C_tau_ci95} vs {ci[1]}"


def _coverage(noise, trials=400, seed=11, **kw):
    return fit_ci_coverage(suggest_omegas(3.7), WB, CT, noise, trials=trials, seed=seed, **kw)


def test_fit_ci_coverage_additive_noise():
    # Gaussian noise of 3 s on tau (27-400 s). A nominal 95% interval covers the truth in
    # 95% of repetitions; with 400 trials the binomial sd is 1.1%, so [0.91, 0.99] (about
    # -3.6 / +3.6 sd, inside the brief's [0.85, 0.99]) leaves room for the mild nonlinearity
    # of Eq. S6 and still catches a normal quantile used instead of t with 4 dof (gives 0.88)
    # or a covariance not scaled by the residual variance (far below 0.9).
    cw, cc = _coverage(lambda r, t: t + 3.0 * r.standard_normal(t.size))
    assert 0.91 <= cw <= 0.99, f"omega_b CI coverage {cw} not in [0.91, 0.99]"
    assert 0.91 <= cc <= 0.99, f"C_tau CI coverage {cc} not in [0.91, 0.99]"


def test_fit_ci_coverage_relative_noise_weighted():
    # 3% multiplicative noise; relative=True weights by tau, which is the right model.
    # Same bounds and reasoning as the additive case.
    cw, cc = _coverage(lambda r, t: t * (1 + 0.03 * r.standard_normal(t.size)), relative=True)
    assert 0.91 <= cw <= 0.99, f"omega_b CI coverage {cw} not in [0.91, 0.99]"
    assert 0.91 <= cc <= 0.99, f"C_tau CI coverage {cc} not in [0.91, 0.99]"


def test_fit_unweighted_undercovers_relative_noise():
    # The documented pitfall: unweighted intervals under multiplicative noise are too narrow.
    cw, _ = _coverage(lambda r, t: t * (1 + 0.03 * r.standard_normal(t.size)))
    assert cw < 0.88, f"unweighted coverage {cw}: the docstring's warning would be wrong"


def test_fit_rejects_bad_input():
    w = np.array([3.8, 3.9, 4.0])
    with pytest.raises(ValueError, match="at least 3"):
        fit_buckling_times(w[:2], [100.0, 50.0])
    with pytest.raises(ValueError, match="non-finite"):
        fit_buckling_times(w, [100.0, np.nan, 30.0])
    with pytest.raises(ValueError, match="> 0"):
        fit_buckling_times(w, [100.0, -1.0, 30.0])
    with pytest.raises(ValueError, match="distinct"):
        fit_buckling_times([3.8, 3.8, 3.8], [100.0, 101.0, 99.0])


def test_fit_flags_omega_not_above_threshold():
    # Five exact points from the truth plus one run at omega = 3.60 < omega_b that "buckled"
    # after 500 s: the other five put omega_b at 3.686 > 3.60, which must be flagged.
    w = suggest_omegas(3.7, n=5)
    ww = np.append(w, 3.60)
    tt = np.append(CT / (w - WB), 500.0)
    fit = fit_buckling_times(ww, tt)
    assert any(f.startswith("omega_below_threshold") for f in fit.flags), f"flags {fit.flags}"
    assert fit.omega_b < 3.60, f"omega_b {fit.omega_b} must stay below min(omega) 3.60"
    clean = fit_buckling_times(w, CT / (w - WB))
    assert not clean.flags, f"clean data flagged: {clean.flags}"


def test_fit_flags_bound():
    # The slowest run took 1e9 s: omega_b is pushed onto its omega (bound of the fit).
    w = np.array([3.7, 3.8, 3.9, 4.0])
    tt = np.array([1e9, CT / 0.114, CT / 0.214, CT / 0.314])
    fit = fit_buckling_times(w, tt, check_lowest=False)
    assert "omega_b_at_bound" in fit.flags, f"flags {fit.flags}, omega_b {fit.omega_b}"


# ---------------------------------------------------------------- choosing omega

def test_suggest_omegas_log_spaced_and_tau_decade():
    est = 3.7
    w = suggest_omegas(est, n=6, span=(1.02, 1.3))
    d = np.log(w - est)
    assert np.allclose(np.diff(d), d[1] - d[0], rtol=1e-12), f"not log-spaced: {w}"
    assert abs(w[0] / est - 1.02) < 1e-12 and abs(w[-1] / est - 1.3) < 1e-12, f"span {w / est}"
    ratio = (w[-1] - est) / (w[0] - est)  # tau ratio by Eq. S6 if omega_b = est
    assert ratio >= 10, f"tau spans only {ratio}x"
    for bad in [dict(span=(1.0, 1.3)), dict(span=(1.3, 1.1)), dict(n=2)]:
        with pytest.raises(ValueError):
            suggest_omegas(est, **bad)


def test_refine_estimate_brackets_truth():
    t_max = 300.0
    w = np.array([3.5, 3.65, 3.7, 3.8, 4.0])
    tau_true = np.where(w > WB, CT / np.clip(w - WB, 1e-12, None), np.inf)
    buckled = tau_true <= t_max  # 3.7 would need 2136 s: not buckled within t_max
    assert buckled.tolist() == [False, False, False, True, True]
    tau = np.where(buckled, tau_true, np.nan)

    br = refine_buckling_estimate(w, buckled, t_max, tau=tau)
    # Two exact buckled runs determine Eq. S6: omega_b = (w1 t1 - w2 t2)/(t1 - t2).
    assert abs(br.estimate - WB) < 1e-9, f"estimate {br.estimate} vs {WB}"
    assert br.upper == 3.8, f"upper {br.upper}"

    br_c = refine_buckling_estimate(w, buckled, t_max, C_tau=CT)
    lo_want = 3.7 - CT / t_max
    assert abs(br_c.lower - lo_want) < 1e-12, f"lower {br_c.lower} vs {lo_want}"
    assert br_c.lower <= WB <= br_c.upper, f"bracket {br_c.lower}, {br_c.upper} misses {WB}"
    assert br_c.consistent

    only_up = refine_buckling_estimate([4.0], [True], t_max)
    assert abs(only_up.estimate - 4.0 / 1.25) < 1e-12 and only_up.lower is None

    bad = refine_buckling_estimate([3.8, 3.9], [True, False], t_max)
    assert not bad.consistent and "inconsistent" in bad.note, f"note {bad.note}"


# ---------------------------------------------------------------- ramp protocol

def test_ramp_sigmoid_closed_form():
    # h = 0.5 + 0.55 / (1 + exp((w - wc)/s)): plateau 1.05 (Fig. 5a), buckled 0.5. The level
    # 0.9*1.05 = 0.945 is reached where 0.55/(1+e^x) = 0.445: x = ln(0.55/0.445 - 1).
    wc, s = 3.7, 0.004
    w = np.linspace(3.0, 4.2, 3001)  # 0.4 mrad/s spacing
    h = 0.5 + 0.55 / (1 + np.exp((w - wc) / s))
    want = wc + s * math.log(0.55 / 0.445 - 1)
    got = ramp_buckling_velocity(w, h)
    # The plateau estimate (running max) is 1.05 to 1e-30 here; interpolation error of a
    # smooth curve on 0.4 mrad/s is far below 1e-5 rad/s.
    assert abs(got - want) < 1e-5, f"ramp omega_b {got} vs {want}"


def test_ramp_ignores_dip_and_tracks_plateau():
    rng = np.random.default_rng(3)
    w = np.linspace(3.0, 4.0, 2001)
    h = 1.0 + 0.05 * (w - 3.0) / 0.7 + 0.002 * rng.standard_normal(w.size)  # creeps to 1.05
    h[w > 3.7] = 0.5 + 0.01 * rng.standard_normal(np.count_nonzero(w > 3.7))
    h[400] = 0.7  # a single-sample glitch at omega = 3.2
    got = ramp_buckling_velocity(w, h)
    assert 3.7 - 5e-4 <= got <= 3.7 + 5e-4, f"sustained drop at {got}, expected 3.7 +- 1 sample"
    first = ramp_buckling_velocity(w, h, sustained=False)
    assert abs(first - 3.2) < 1e-3, f"non-sustained should stop at the glitch, got {first}"
    assert ramp_buckling_velocity(w, np.full(w.size, 1.02)) is None, "no drop -> None"


def test_ramp_lag_matches_integrated_eq_s6():
    # Ramp omega = w0 + rate t; buckling when integral of (omega - omega_b)_+ dt reaches C_tau
    # (the reading of Eq. S6 for varying omega), then h drops. The ramp threshold measured
    # from h must sit at omega_b + sqrt(2 C_tau rate) (closed form) within one omega sample.
    rate = 2 * math.pi / 60 / 1200  # 1 rpm per 1200 s (Sec. S4) [rad/s^2]
    t = np.arange(0.0, 9000.0, 2.0)
    w = 3.3 + rate * t
    excess = np.concatenate(([0.0], np.cumsum(0.5 * (np.clip(w[1:] - WB, 0, None)
                                                    + np.clip(w[:-1] - WB, 0, None)) * 2.0)))
    h = np.where(excess < CT, 1.05, 0.5)
    got = ramp_buckling_velocity(w, h)
    want = WB + ramp_lag(rate, CT)
    tol = rate * 2.0 * 2  # two samples of omega
    assert abs(got - want) < tol, f"ramp threshold {got} vs omega_b + lag {want}"
    assert ramp_lag(rate, CT) / WB > 0.01, "lag should be a visible ~2% bias at the paper's rate"


# ---------------------------------------------------------------- F_M

def test_max_propulsive_force_definitions():
    a, b = 2.0e-4, -1.5e-5  # F_p = a w + b w^2 [N]
    w = np.linspace(0.5, 3.5, 7)  # spacing 0.5
    f = a * w + b * w**2
    wb = 3.3
    fm = max_propulsive_force(w, f, wb)
    assert fm.method == "last_below" and fm.omega == 3.0, f"omega {fm.omega}"
    assert abs(fm.value - (a * 3 + b * 9)) < 1e-15, f"F_M {fm.value}"
    # Straight line through (2.5, 3.0) evaluated at 3.3: error of linear interpolation of a
    # quadratic is exactly b (wb - w1)(wb - w2).
    fx = max_propulsive_force(w, f, wb, method="extrapolate", n_extrapolate=2)
    want = a * wb + b * wb**2 - b * (wb - 2.5) * (wb - 3.0)
    assert abs(fx.value - want) < 1e-15, f"extrapolated F_M {fx.value} vs {want}"
    lin = max_propulsive_force(w, a * w, wb, method="extrapolate")
    assert abs(lin.value - a * wb) < 1e-15 and lin.n_used == 3, f"linear F_M {lin.value}"
    assert max_propulsive_force(w, f, 0.4) is None, "no omega below omega_b -> None"
    # strictly below: a run exactly at omega_b is excluded
    assert max_propulsive_force(w, f, 3.0).omega == 2.5, "omega == omega_b must be excluded"
    with pytest.raises(ValueError):
        max_propulsive_force(w, f, wb, method="max")


def test_fit_near_threshold_ignores_saturated_far_runs():
    # Near omega_b, exact Eq. S6; far above it (5-20 omega_b) the buckling time saturates at
    # the transient time t_sat (as the Fig. 8 runs of the low-pitch rods do).
    from helix_cli.analysis.buckling import fit_near_threshold
    wb, c, t_sat = 100.0, 20.0, 0.05
    w = np.array([110.0, 120.0, 140.0, 170.0, 190.0, 500.0, 1000.0, 2000.0])
    t = np.maximum(c / (w - wb), t_sat)
    t[-1] = 0.1                                  # even non-monotonic, as in the data
    plain = fit_buckling_times(w, t)
    fit, used = fit_near_threshold(w, t)
    assert used.tolist() == [True] * 5 + [False] * 3, used
    assert abs(fit.omega_b - wb) < 1e-6 * wb and abs(fit.C_tau - c) < 1e-6 * c, \
        f"omega_b {fit.omega_b} vs {wb}, C_tau {fit.C_tau} vs {c}"
    assert abs(plain.omega_b - wb) > 100 * abs(fit.omega_b - wb) + 1e-3, \
        f"the far runs should bias the plain fit: {plain.omega_b} vs {fit.omega_b}"
    # With only two runs near the threshold (the Fig. 8 low-pitch case) the plain fit is
    # spoiled (omega_b far off); the near-threshold fit refuses.
    w2, t2 = w[[3, 4, 5, 6, 7]], t[[3, 4, 5, 6, 7]]
    assert abs(fit_buckling_times(w2, t2).omega_b - wb) > 10, "plain fit of few near runs"
    with pytest.raises(ValueError):
        fit_near_threshold(w2, t2)
    assert any("3 run(s) above 2 omega_b left out" in f for f in fit.flags), fit.flags
    with pytest.raises(ValueError):
        fit_near_threshold(np.array([110.0, 500.0, 1000.0]), np.array([2.0, 0.05, 0.05]))
