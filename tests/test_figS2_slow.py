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
from helix_cli.report.strains import buckling_time_bar, strain_episodes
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
    h = np.where(t < 0.4, 1.05, 0.5)
    assert buckling_time_bar(t, h, 0.9) == 0.4
    assert buckling_time_bar(t, np.ones_like(t), 0.9) is None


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
        # buckling time straight from the stored samples (first h_bar <= 0.9)
        (tau,) = con.execute("SELECT MIN(t_bar) FROM samples WHERE run_id = ? AND h_bar <= 0.9",
                             (rid,)).fetchone()
        assert tau is not None, f"run {rid} ({stopped}) did not buckle at omega_bar = 480"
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
        assert summ["tau_bar"] == pytest.approx(tau, abs=1e-12), (summ["tau_bar"], tau)
