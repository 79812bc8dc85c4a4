"""Richardson extrapolation in N (helix_cli.analysis.convergence) against closed forms: a
sequence X(N) = X_inf + C Delta^p (+ D Delta^q), Delta = 1 / (N - 1), of known order."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helix_cli.analysis.convergence import (DEFAULT_ORDER, Level, estimate, observed_order,
                                            observed_order_general, richardson,
                                            steady_observables)

X_INF, C = 0.0132, -0.35


def seq(n, p, x_inf=X_INF, c=C):
    return x_inf + c * (1.0 / (n - 1)) ** p


def test_two_levels_of_order_2_extrapolate_exactly():
    n1, n2 = 100, 141
    r = (n2 - 1) / (n1 - 1)
    x_inf, err = richardson(seq(n1, 2), seq(n2, 2), r, 2.0)
    assert x_inf == pytest.approx(X_INF, rel=1e-12), f"X_inf {x_inf} vs {X_INF}"
    # the error estimate is the true error of the fine level
    assert err == pytest.approx(abs(seq(n2, 2) - X_INF), rel=1e-9), \
        f"error {err} vs true {abs(seq(n2, 2) - X_INF)}"


def test_the_issue_sequence_gives_its_converged_value():
    # issue 12 item 5: 1 - h/l = 0.0097, 0.0125, 0.0132 at N = 100, 200, 400 (second order)
    p = observed_order(0.0097, 0.0125, 0.0132, 2.0)
    assert p == pytest.approx(2.0, abs=1e-9), f"observed order {p} vs 2"
    x_inf, err = richardson(0.0125, 0.0132, 2.0, p)
    assert x_inf == pytest.approx(0.0132 + 0.0007 / 3, rel=1e-12), f"X_inf {x_inf}"
    assert (x_inf - 0.0097) / x_inf == pytest.approx(0.278, abs=0.001), \
        f"N = 100 short by {(x_inf - 0.0097) / x_inf} of the converged value (issue: 28 %)"


@pytest.mark.parametrize("p", [1.0, 1.5, 2.0, 3.0])
def test_three_levels_observe_the_order_with_unequal_ratios(p):
    ns = (100, 141, 200)                     # edge ratios 140/99 and 199/140 differ
    vals = tuple(seq(n, p) for n in ns)
    po = observed_order_general(tuple(n - 1 for n in ns), vals)
    assert po == pytest.approx(p, abs=1e-8), f"observed order {po} vs {p}"
    est = estimate([Level(n, {"contraction": v}) for n, v in zip(ns, vals)], (0.0, 1.0))
    o = est["observables"]["contraction"]
    assert o["order_source"] == "observed" and o["order"] == pytest.approx(p, abs=1e-8)
    assert o["x_inf"] == pytest.approx(X_INF, rel=1e-8), f"X_inf {o['x_inf']} vs {X_INF}"
    # each level's error against X_inf is the closed form C Delta^p / X_inf
    for n, e in zip(ns, o["level_rel_errors"]):
        want = C * (1.0 / (n - 1)) ** p / X_INF
        assert e == pytest.approx(want, rel=1e-6), f"N = {n}: rel. error {e} vs {want}"


def test_two_levels_use_the_given_order():
    est = estimate([Level(100, {"f_p": seq(100, 1)}), Level(141, {"f_p": seq(141, 1)})],
                   (1.0, 2.0), order=1.0)
    o = est["observables"]["f_p"]
    assert o["order"] == 1.0 and o["order_source"] == "assumed"
    assert o["x_inf"] == pytest.approx(X_INF, rel=1e-12), f"X_inf {o['x_inf']} vs {X_INF}"


def test_two_levels_assume_order_2_and_say_so():
    est = estimate([Level(141, {"f_p": seq(141, 2)}), Level(100, {"f_p": seq(100, 2)})],
                   (1.0, 2.0))
    o = est["observables"]["f_p"]
    assert est["n_nodes"] == [100, 141], "levels are sorted coarse first"
    assert o["order"] == DEFAULT_ORDER == 2.0 and o["order_source"] == "assumed"
    assert o["x_inf"] == pytest.approx(X_INF, rel=1e-12)


def test_an_order_not_in_range_is_flagged_and_falls_back_to_the_assumed_one():
    # differences that grow with N (not in the asymptotic range): no order is observed
    vals = {100: 1.0, 141: 1.1, 200: 1.3}
    est = estimate([Level(n, {"h_bar": v}) for n, v in vals.items()], (0.0, 1.0))
    o = est["observables"]["h_bar"]
    assert o["order_source"] == "not_asymptotic", f"order {o['order']} ({o['order_source']})"
    assert o["observed_order"] is None, o["observed_order"]
    r = 199 / 140
    assert o["x_inf"] == pytest.approx(1.3 + 0.2 / (r ** 2 - 1), rel=1e-12)


def test_observed_order_refuses_non_monotone_differences():
    assert observed_order(1.0, 2.0, 1.5, 2.0) is None
    assert observed_order(1.0, 1.0, 1.0, 2.0) is None
    assert observed_order_general((99, 140, 199), (1.0, 2.0, 1.5)) is None


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="r > 1"):
        richardson(1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="at least 2 levels"):
        estimate([Level(100, {})], (0.0, 1.0))
    with pytest.raises(ValueError, match="distinct N"):
        estimate([Level(100, {}), Level(100, {})], (0.0, 1.0))


def test_steady_observables_are_time_weighted_means_over_the_window():
    t = np.linspace(0.0, 10.0, 101)
    h = 1.0 - 0.01 * t                       # mean over [5, 10] = 1 - 0.075
    om = 2.0 * math.pi / 2.5                 # whole periods over the 5 s window
    samples = {"t": t, "h_bar": h, "f_p": 2e-3 + 1e-4 * np.sin(om * t), "torque": None}
    obs = steady_observables(samples, 5.0, 10.0, force_scale=1e-3)
    assert obs["h_bar"] == pytest.approx(0.925, rel=1e-12), f"h_bar {obs['h_bar']}"
    assert obs["contraction"] == pytest.approx(0.075, rel=1e-10)
    assert obs["f_p"] == pytest.approx(2e-3, rel=2e-3), f"f_p {obs['f_p']}"
    assert obs["f_p_bar"] == pytest.approx(obs["f_p"] / 1e-3, rel=1e-12)
    assert obs["torque"] is None and obs["twist_strain"] is None


def test_a_missing_or_non_finite_level_value_drops_the_observable_or_its_order():
    lv = [Level(100, {"f_p": float("nan"), "torque": seq(100, 2)}),
          Level(141, {"f_p": seq(141, 2), "torque": seq(141, 2)}),
          Level(200, {"f_p": seq(200, 2), "torque": None})]
    obs = estimate(lv, (0.0, 1.0))["observables"]
    assert "torque" not in obs, "no value at the finest level: no estimate"
    o = obs["f_p"]
    assert o["values"][0] is None and o["order_source"] == "assumed", o
    assert o["x_inf"] == pytest.approx(X_INF, rel=1e-12)
