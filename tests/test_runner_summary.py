"""Per-run results (run_results) against closed forms on synthetic records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helix_cli.analysis.run_summary import summarize


def rec(t, h, fp, **kw):
    d = {"t": np.asarray(t, float), "h_bar": np.asarray(h, float), "f_p": np.asarray(fp, float)}
    d.update({k: np.asarray(v, float) for k, v in kw.items()})
    return d


def test_buckling_time_interpolated_on_linear_h():
    t = np.arange(0.0, 11.0)            # samples every 1 s
    h = 1.05 - 0.04 * t                 # crosses 0.9 at t = 0.15 / 0.04 = 3.75 s
    out = summarize(rec(t, h, np.ones_like(t), t_bar=t / 200.0))
    assert out["buckled"] is True
    assert out["tau"] == pytest.approx(3.75, abs=1e-12), f"tau {out['tau']} vs 3.75"
    assert out["tau_bar"] == pytest.approx(3.75 / 200.0, rel=1e-12)
    assert out["h_bar_min"] == pytest.approx(1.05 - 0.4)


def test_unbuckled_steady_window_is_last_half():
    t = np.linspace(0.0, 10.0, 1001)
    c, b = 2e-4, 1e-5
    fp = c + b * t
    h = np.full_like(t, 1.04)
    out = summarize(rec(t, h, fp, f_p_bar=fp / 1e-3))
    assert out["buckled"] is False and out["tau"] is None
    assert (out["steady_t_start"], out["steady_t_end"]) == (5.0, 10.0)
    # Linear signal on [5, 10]: mean c + 7.5 b (exact with the trapezoid rule), std
    # b W / sqrt(12) with W = 5 (trapezoid error on the quadratic ~ (h/W)^2 = 4e-6).
    assert out["f_p_mean"] == pytest.approx(c + 7.5 * b, rel=1e-12)
    assert out["f_p_std"] == pytest.approx(b * 5.0 / math.sqrt(12.0), rel=1e-4)
    assert out["f_p_bar_mean"] == pytest.approx((c + 7.5 * b) / 1e-3, rel=1e-12)
    assert out["h_bar_mean"] == pytest.approx(1.04, rel=1e-12) and out["h_bar_std"] < 1e-12
    assert out["f_p_max"] == pytest.approx(c + 10 * b)


def test_buckled_steady_window_ends_at_tau():
    t = np.linspace(0.0, 20.0, 2001)
    h = np.where(t < 8.0, 1.05, 0.5)      # drops between the samples at 7.99 and 8.00
    fp = 1e-4 * (1.0 + t)                 # linear: mean over [tau/2, tau] = 1e-4 (1 + 0.75 tau)
    out = summarize(rec(t, h, fp), steady_fraction=0.5)
    tau = 7.99 + (1.05 - 0.9) / (1.05 - 0.5) * 0.01
    assert out["tau"] == pytest.approx(tau, abs=1e-9)
    assert out["steady_t_end"] == pytest.approx(tau) and out["steady_t_start"] == pytest.approx(tau / 2)
    assert out["f_p_mean"] == pytest.approx(1e-4 * (1 + 0.75 * tau), rel=1e-9)
    # F_p max over the whole run, after buckling included
    assert out["f_p_max"] == pytest.approx(1e-4 * 21.0)


def test_custom_threshold_and_fraction():
    t = np.linspace(0.0, 10.0, 101)
    h = 1.0 - 0.01 * t                 # min 0.9 at t = 10: buckled at 0.9, not at 0.85
    assert summarize(rec(t, h, t), threshold=0.85)["buckled"] is False
    out = summarize(rec(t, h, t), threshold=0.9, steady_fraction=0.25)
    assert out["buckled"] is True and out["tau"] == pytest.approx(10.0)
    assert out["steady_t_start"] == pytest.approx(7.5)


def test_no_samples():
    out = summarize(rec([], [], []))
    assert out["n_samples"] == 0 and out["buckled"] is False and out["f_p_mean"] is None


def test_ramp_threshold():
    w = np.linspace(1.0, 3.0, 201)
    h = np.where(w < 2.0, 1.05, 0.5)
    out = summarize(rec(w * 100.0, h, np.ones_like(w), omega=w), ramp=True)
    assert 1.99 <= out["omega_b_ramp"] <= 2.0, f"omega_b_ramp {out['omega_b_ramp']}"


def test_bad_fraction_rejected():
    with pytest.raises(ValueError):
        summarize(rec([0, 1], [1, 1], [0, 0]), steady_fraction=0.0)


def test_wall_contact_counts_as_buckling_with_its_time():
    from helix_cli.analysis.run_summary import summarize
    t = np.linspace(0.0, 10.0, 101)
    h = 1.0 + 0.04 * (1 - np.exp(-t))          # never reaches h_bar <= 0.9
    s = {"t": t, "h_bar": h, "f_p": np.full_like(t, 1e-3)}
    plain = summarize(s)
    assert not plain["buckled"] and plain["tau"] is None
    contact = summarize(s, stopped="wall_contact")
    assert contact["buckled"] and contact["tau"] == 10.0, contact["tau"]
    assert contact["tau_source"] == "wall_contact" and contact["wall_contact_t"] == 10.0
    h2 = np.where(t > 6.0, 0.85, h)             # threshold crossed before the contact
    both = summarize({**s, "h_bar": h2}, stopped="wall_contact")
    assert both["tau_source"] == "h_bar" and 6.0 < both["tau"] <= 6.1, both["tau"]


def test_an_undeclared_summary_key_is_refused_not_kept_silently(repo):
    """run_results.extra holds the declared keys only (store.models.RUN_RESULT_EXTRA_KEYS)."""
    import pytest as _pytest
    from helix_cli.store.models import RUN_RESULT_EXTRA_KEYS
    exp_id, _ = repo.upsert_experiment("x", None, {}, [], None, "0", None)
    rid = repo.create_run(exp_id, "k" * 64, {}, {}, {}, 0, 0)
    from helix_cli.analysis.run_summary import empty_summary
    ok = dict(empty_summary(0.9, 0.5), n_samples=0, tau_source=None, wall_contact_t=1.0)
    repo.save_result(rid, ok)
    assert repo.result(rid).extra == {"tau_source": None, "wall_contact_t": 1.0}
    assert set(RUN_RESULT_EXTRA_KEYS) == {"tau_source", "wall_contact_t", "postbuckling",
                                          "richardson"}
    with _pytest.raises(ValueError, match="typo_key"):
        repo.save_result(rid, dict(ok, typo_key=3))
