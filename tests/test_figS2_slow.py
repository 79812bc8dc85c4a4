"""Fig. S2 after buckling: the plateau / transient measures of helix_cli/report/strains.py on
a signal with known answers (fast), and experiments/reduced/figS2.yaml through the runner
into a fresh database and the S2 report (slow: about 1-2 minutes on one core)."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

from helix_cli.config.resolve import resolve_file
from helix_cli.report.data import open_report_data
from helix_cli.report.strains import (curvature_norm, scalar_bending_strain,
                                      strain_episodes)
from helix_cli.runner import RunOptions, run_experiment
from report_synth import num, read_csv

EXP = Path(__file__).resolve().parent.parent / "experiments" / "reduced"


def test_strain_episodes_known_signal():
    # rise to 3 % by t_bar = 0.2, flat to tau = 0.4, one 3.5 % spike at 0.5, linear decline
    # from 3 % at 0.4 to 2 % at 1.0, then flat 2 % to 1.5: peak 3 % (pre-buckling), max 3.5 %
    # at 0.5, plateau 2 % with zero spread over [1.25, 1.5]; with a 12 % band the decline
    # enters |v - 2 %| <= 0.24 % at t = 0.4 + 0.6 * 0.76 = 0.856, so the first sample
    # inside for good is 0.86 (grid 0.005).
    t = np.round(np.arange(0, 301) * 0.005, 12)
    v = np.where(t < 0.2, 0.03 * t / 0.2, 0.03)
    dec = (t > 0.4) & (t < 1.0)
    v = np.where(dec, 0.03 - 0.01 * (t - 0.4) / 0.6, v)
    v = np.where(t >= 1.0, 0.02, v)
    v[np.flatnonzero(np.isclose(t, 0.5))] = 0.035
    ep = strain_episodes(t, v, tau_bar=0.4, window=(1.25, 1.5), band=0.12)
    assert ep["peak"] == pytest.approx(0.03, abs=1e-15), f"peak {ep['peak']} vs 0.03"
    assert ep["max"] == pytest.approx(0.035, abs=1e-15) and ep["max_t_bar"] == 0.5, ep
    assert ep["plateau_mean"] == pytest.approx(0.02, abs=1e-15), ep["plateau_mean"]
    assert ep["plateau_std"] < 1e-15, ep["plateau_std"]
    assert ep["settle_t_bar"] == pytest.approx(0.86, abs=1e-12), \
        f"end of transient {ep['settle_t_bar']} vs 0.86"
    # a run that ends before the window has no plateau
    short = strain_episodes(t[t <= 1.0], v[t <= 1.0], 0.4, window=(1.25, 1.5))
    assert short["plateau_mean"] is None and short["settle_t_bar"] is None, short
    # unbuckled: the peak is the maximum of the whole series
    assert strain_episodes(t, v, None)["peak"] == pytest.approx(0.035, abs=1e-15)


def test_scalar_bending_strain_on_circles():
    # nodes on a circle of radius R with turning angle phi between edges: |kb| = 2 tan(phi/2)
    # exactly (discrete curvature binormal), edges 2 R sin(phi/2); bending a circle of R0 into
    # one of R1 with the same edge length changes |kb| by 2 tan(phi1/2) - 2 tan(phi0/2).
    n, h = 21, 0.01
    def circle(R):
        phi = 2 * np.arcsin(h / (2 * R))
        a = phi * np.arange(n)
        return R * np.column_stack([np.cos(a), np.sin(a), np.zeros(n)]), phi
    x0, p0 = circle(0.05)
    x1, p1 = circle(0.04)
    k, li = curvature_norm(x0)
    assert np.allclose(k, 2 * np.tan(p0 / 2), rtol=1e-12), f"|kb| {k[0]} vs {2 * np.tan(p0 / 2)}"
    assert np.allclose(li, h, rtol=1e-12), f"Voronoi length {li[0]} vs {h}"
    r0 = 1e-3
    eps = scalar_bending_strain(x1, x0, r0)
    want = abs(2 * np.tan(p1 / 2) - 2 * np.tan(p0 / 2)) * r0 / h
    assert eps.shape == (n - 2,) and np.allclose(eps, want, rtol=1e-10), f"{eps[0]} vs {want}"
    # a rigid motion changes nothing
    rot = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
    assert np.max(scalar_bending_strain(x0 @ rot.T + 0.3, x0, r0)) < 1e-12


@pytest.mark.slow
def test_reduced_figS2_after_buckling(repo, db_url, tmp_path):
    rep = run_experiment(resolve_file(EXP / "figS2.yaml"), repo, RunOptions(workers=1),
                         log=lambda m: None)
    bad = [(o.label, o.status, o.message) for o in rep.outcomes if o.status != "completed"]
    assert rep.all_completed, f"figS2-reduced: runs did not complete: {bad}"
    from helix_cli.report.strains import figure_S2
    window = (0.75, 1.0)                    # the reduced runs end at t_bar = 1
    res = figure_S2(open_report_data(db_url), ["figS2-reduced"], tmp_path, window=window)
    assert not res.missing, res.missing
    assert (tmp_path / "figS2.png").exists() and (tmp_path / "figS2.csv").exists()
    rows = read_csv(tmp_path / "figS2.csv")
    con = sqlite3.connect(db_url.removeprefix("sqlite:///"))
    runs = con.execute("SELECT id, stopped FROM runs").fetchall()
    assert len(runs) == 2, runs
    for rid, stopped in runs:
        # buckling time straight from the stored samples: the first h_bar <= 0.9, linearly
        # interpolated from the sample before it (the run_results rule, Sec. S4)
        (t1,) = con.execute("SELECT MIN(t_bar) FROM samples WHERE run_id = ? AND h_bar <= 0.9",
                            (rid,)).fetchone()
        assert t1 is not None, f"run {rid} ({stopped}) did not buckle"
        h1 = con.execute("SELECT h_bar FROM samples WHERE run_id = ? AND t_bar = ?",
                         (rid, t1)).fetchone()[0]
        t0, h0 = con.execute("SELECT t_bar, h_bar FROM samples WHERE run_id = ? AND t_bar < ? "
                             "ORDER BY t_bar DESC LIMIT 1", (rid, t1)).fetchone()
        tau = t0 + (h0 - 0.9) / (h0 - h1) * (t1 - t0)
        post = [r for r in rows if int(r["run_id"]) == rid and r["strain"] == "bend_strain"
                and r["after_buckling"] == "True"]
        assert post, f"run {rid}: no post-buckling rows in figS2.csv"
        assert min(num(r["t_bar"]) for r in post) > tau - 1e-12, f"run {rid}: rows before tau"
        n_after = con.execute("SELECT COUNT(*) FROM samples WHERE run_id = ? AND t_bar > ?",
                              (rid, tau)).fetchone()[0]
        assert len(post) == n_after, f"run {rid}: {len(post)} post-buckling rows vs {n_after}"
        if stopped == "wall_contact":
            continue
        # plateau = SQL mean of the samples in the window
        (want,) = con.execute("SELECT AVG(bend_strain) FROM samples WHERE run_id = ? AND "
                              "t_bar >= ? AND t_bar <= ?",
                              (rid, window[0] - 1e-9, window[1] + 1e-9)).fetchone()
        (summ,) = [s for s in res.summary if s["run_id"] == rid]
        got = summ["bend_strain plateau %"] / 100
        # same samples, different summation order: round-off only
        assert abs(got - want) <= 1e-12 * want, f"run {rid}: plateau {got} vs SQL {want}"
        assert summ["tau_bar"] == pytest.approx(tau, rel=1e-9), (summ["tau_bar"], tau)
