"""End to end with the real solver: a reduced experiment file through the runner into a
fresh database, then `helix report` on it (slow: about 1-3 minutes on one core)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helix_cli.config.resolve import resolve_file
from helix_cli.report import make_figure
from helix_cli.runner import RunOptions, run_experiment
from report_synth import num, read_csv

EXP = Path(__file__).resolve().parent.parent / "experiments" / "reduced"


def _run(repo, name):
    rep = run_experiment(resolve_file(EXP / f"{name}.yaml"), repo, RunOptions(workers=1),
                         log=lambda m: None)
    bad = [(o.label, o.status, o.message) for o in rep.outcomes if o.status != "completed"]
    assert rep.all_completed, f"{name}: runs did not complete: {bad}"
    return rep


@pytest.mark.slow
def test_reduced_figS3_through_runner_and_report(repo, db_url, tmp_path):
    _run(repo, "figS3")
    for fid in ("S3", "S4"):
        res = make_figure(fid, db_url, tmp_path, quiet=True)
        assert res.status == 0, (fid, res.missing)
        assert (tmp_path / f"fig{fid}.png").exists() and (tmp_path / f"fig{fid}.csv").exists()
    rows = read_csv(tmp_path / "figS3.csv")
    f_r = np.array([num(r["f_r"]) for r in rows])
    f_p = np.array([num(r["f_p"]) for r in rows])
    assert np.any(f_p != 0.0), "the snapshot carries no fluid force: is the drag wired in?"
    # The snapshot's node forces and the sample's totals are stored separately by the
    # driver; at t = 50 s they must agree (F_r = sum f_r^i, F_p = sum f_p^i, Sec. S3).
    (summary,) = make_figure("S3", db_url, tmp_path, quiet=True).summary
    assert abs(summary["F_r sample [N m]"] - f_r.sum()) <= 1e-9 * np.abs(f_r).sum(), summary
    assert abs(summary["F_p sample [N]"] - f_p.sum()) <= 1e-9 * np.abs(f_p).sum(), summary
    # Propulsion along -x (Sec. IV): positive F_p in the steady state
    assert summary["F_p sample [N]"] > 0, summary


@pytest.mark.slow
def test_reduced_fig3_through_runner_and_report(repo, db_url, tmp_path):
    _run(repo, "fig3")
    for fid in ("3", "S1", "S2"):
        res = make_figure(fid, db_url, tmp_path, quiet=True)
        assert res.status == 0, (fid, res.missing)
        assert (tmp_path / f"fig{fid}.svg").exists()
    rows = read_csv(tmp_path / "fig3.csv")
    b = [r for r in rows if r["panel"] == "b3" and r["u_bar"] not in ("", "nan")]
    top = max(num(r["u_bar"]) for r in b)
    assert top > 0, "no flow on the plane x = l/2"
    wall = [num(r["u_bar"]) for r in b if num(r["z_bar"]) == 0.0]
    # no slip on the wall (Eq. 17): round-off of O(top) terms
    assert wall and max(wall) < 1e-9 * top, f"u_bar on the wall {max(wall)} vs max {top}"


@pytest.mark.slow
def test_reduced_fig8_radius_adaptive_through_runner_and_report(repo, db_url, tmp_path):
    # The automatic omega choice with the real solver: round 0 is 5 geometric values over
    # omega_bar 80-2000, then up to 2 rounds around each threshold (reduced file: 40 nodes).
    _run(repo, "fig8-radius")
    runs = [r for r, _ in repo.list_runs(experiment="fig8-radius-reduced")]
    rounds = {r.params["protocol"]["round"] for r in runs}
    assert rounds >= {0, 1}, f"no adaptive round was run: {sorted(rounds)}"
    res = make_figure("8", db_url, tmp_path, experiments=["fig8-radius-reduced"],
                      partial=True, quiet=True)
    assert (tmp_path / "fig8.csv").exists(), res.missing
    groups = [r for r in read_csv(tmp_path / "fig8.csv") if r.get("omega_bar_b")]
    assert {num(r["radius_ratio"]) for r in groups} == {0.08}, groups
    for g in groups:
        # each threshold determined by the Eq. S6 fit, bracketed by the stored runs
        assert g["omega_b_method"] == "fit", g
        wb = num(g["omega_bar_b"])
        mine = [r for r in runs if r.status == "completed"
                and (r.wall_distance_ratio is None) == (g["D_bar"] in ("", "inf"))]
        below = [r.omega_bar for r in mine if not repo.result(r.id).buckled]
        above = [r.omega_bar for r in mine if repo.result(r.id).buckled]
        assert max(below) < max(above) and min(above) > 0.5 * wb, (wb, below, above)


@pytest.mark.slow
@pytest.mark.parametrize("name, figure, experiment", [
    ("fig5", "5", "fig5-reduced"), ("fig6", "6", "fig6-reduced"), ("fig7", "7", "fig7-reduced"),
    ("fig8", "8", "fig8-reduced"), ("figS5", "S5", "figS5-reduced")])
def test_reduced_file_through_runner_and_report(repo, db_url, tmp_path, name, figure,
                                                experiment):
    # Every reduced variant runs with the real solver and gives its figure from the database.
    _run(repo, name)
    res = make_figure(figure, db_url, tmp_path, experiments=[experiment], partial=True,
                      quiet=True)
    for ext in ("png", "svg", "csv"):
        assert (tmp_path / f"fig{figure}.{ext}").exists(), (figure, ext, res.missing)
    rows = read_csv(tmp_path / f"fig{figure}.csv")
    assert rows, f"fig{figure}.csv is empty"
