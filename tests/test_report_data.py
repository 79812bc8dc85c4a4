"""helix_cli.report.data: the records handed to the analysis, read back from the database."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sqlalchemy import delete

from helix_cli.analysis.buckling import ramp_buckling_velocity
from helix_cli.report import make_figure
from helix_cli.report.data import DatabaseMissing, expected_groups, open_report_data
from helix_cli.store.models import RunResult
from report_synth import populate, rod_block

RAMP = "name: ramp\n" + rod_block() + """
wall: {distance_ratio: 0.273}
protocol: {kind: ramp, omega_bar_start: 200, omega_bar_end: 400, rate_bar: 200}
numerics: {nodes: 24}
output: {sample_every_bar: 0.002}
"""
CONST = "name: const\n" + rod_block() + """
wall: null
protocol: {kind: constant, omega_bar: 250, duration_bar: 0.5}
numerics: {nodes: 24}
output: {sample_every_bar: 0.01}
sweep:
  protocol.omega_bar: [250, 320]
"""


def test_records_are_the_stored_results(repo, db_url):
    """The analysis record of a run carries the stored run_results values (one definition
    per stored name), and Scales from the stored params bitwise."""
    _, runs = populate(repo, RAMP)
    (plan, rid), = runs
    data = open_report_data(db_url)
    (run,) = data.runs(["ramp"])
    (rec,) = data.records([run])
    stored = repo.result(rid)
    smp = repo.sample_arrays(rid)
    assert np.isnan(smp["inversion_error"][0]), "the synthetic first sample has no E"
    assert rec["inversion_error_mean"] == stored.inversion_error_mean, \
        (rec["inversion_error_mean"], stored.inversion_error_mean)
    assert rec["omega_b_ramp"] == stored.omega_b_ramp, (rec["omega_b_ramp"],
                                                        stored.omega_b_ramp)
    # the stored ramp threshold is the analysis function of the samples
    want = ramp_buckling_velocity(smp["omega"], smp["h_bar"])
    assert want is not None and math.isclose(stored.omega_b_ramp, want, rel_tol=1e-12)
    # the synthetic ramp falls just above omega_bar_b(0.273) = 300 (1 - 0.01/0.273)
    wb = 300 * (1 - 0.01 / 0.273) / plan.params["scales"]["time"]
    assert 0.99 * wb < rec["omega_b_ramp"] < 1.03 * wb, (rec["omega_b_ramp"], wb)
    for k, v in (("protocol", "ramp"), ("wall_distance_ratio", 0.273),
                 ("pitch_ratio", 0.236), ("radius_ratio", 0.0542)):
        assert rec[k] == v, f"record {k}: {rec[k]} vs {v}"
    for k in ("time", "force", "torque", "velocity"):
        assert getattr(run.scales, k) == plan.params["scales"][k], \
            (k, getattr(run.scales, k), plan.params["scales"][k])
    (g,) = repo.group_summaries("ramp")
    assert g.omega_b_method == "ramp" and g.omega_b == stored.omega_b_ramp, g
    data.engine.dispose()


def test_completed_run_without_run_results(repo, db_url, tmp_path):
    """The report does not recompute a missing summary: it says so; `refresh_groups`
    (helix groups --refresh) stores it with the runner's function."""
    from helix_cli.analysis.groups import refresh_groups
    _, runs = populate(repo, CONST.replace("name: const", "name: fig5"))
    stored = {rid: repo.result(rid) for _, rid in runs}
    with repo.Session.begin() as s:
        s.execute(delete(RunResult))
    res = make_figure("5", db_url, tmp_path, quiet=True, partial=True)
    assert res.status == 1
    assert sum("has no run_results row" in m for m in res.missing) == 2, res.missing
    refresh_groups(repo, "fig5")
    for rid, old in stored.items():
        new = repo.result(rid)
        for k in ("f_p_mean", "buckled", "tau", "inversion_error_mean", "h_bar_mean"):
            assert getattr(new, k) == getattr(old, k), (rid, k, getattr(new, k),
                                                         getattr(old, k))
    res = make_figure("5", db_url, tmp_path, quiet=True)
    assert not any("run_results" in m for m in res.missing), res.missing


def test_stale_group_results_are_reported_not_redrawn(repo, db_url, tmp_path):
    populate(repo, CONST.replace("name: const", "name: fig5"), groups=False)
    res = make_figure("5", db_url, tmp_path, quiet=True)
    assert res.status == 1 and any(
        "group_results of 'fig5' are out of date" in m and "helix groups --refresh -e fig5"
        in m for m in res.missing), res.missing


def test_expected_groups_and_missing_messages(repo, db_url):
    populate(repo, CONST, skip=lambda p: p.params["protocol"]["omega_bar"] > 300)
    data = open_report_data(db_url)
    cfg = data.experiment_config("const")
    assert expected_groups(cfg) == [{"pitch_ratio": 0.236, "radius_ratio": 0.0542,
                                     "wall_distance_ratio": None, "n_runs": 2}]
    (msg,) = data.missing_runs(["const"])
    assert "1 of 2 runs completed (1 never started)" in msg, msg
    names, absent = data.pick_experiments(["const", "fig5"])
    assert names == ["const"] and "fig5" in absent[0]
    data.engine.dispose()


def test_database_without_tables(tmp_path):
    import sqlite3
    p = tmp_path / "empty.sqlite"
    sqlite3.connect(p).close()
    data = open_report_data(f"sqlite:///{p}")
    with pytest.raises(DatabaseMissing):
        data.experiments()
    res = make_figure("5", str(p), tmp_path, quiet=True)
    assert res.status == 2 and "no helix tables" in res.missing[0]


def test_unknown_figure(tmp_path):
    res = make_figure("9", None, tmp_path, quiet=True)
    assert res.status == 2 and "unknown figure" in res.missing[0]
    assert make_figure("figs5", f"sqlite:///{tmp_path / 'x.sqlite'}", tmp_path,
                       quiet=True).figure_id == "S5"


def test_dedupe_prefers_completed_rows(repo, db_url):
    """The same run_key in two experiments is used once, its completed row preferred."""
    _, a = populate(repo, CONST.replace("name: const", "name: a"), fail=lambda p: True)
    _, b = populate(repo, CONST.replace("name: const", "name: b"))
    data = open_report_data(db_url)
    runs = data.runs(["a", "b"])
    assert sorted(r.id for r in runs) == sorted(rid for _, rid in b), [r.id for r in runs]
    assert len(data.runs(["a", "b"], dedupe=False)) == 4
    assert data.missing_runs(["b"]) == [] and len(data.missing_runs(["a"])) == 1
    data.engine.dispose()


def test_registry(repo, db_url, tmp_path, capsys):
    """One registry {id: (function, default experiments)}; make_figure calls it with the
    options helix report passes (--experiment, --partial, --reference)."""
    from helix_cli.report import FIGURE_IDS, FIGURES
    assert FIGURE_IDS == tuple(FIGURES) == ("2", "3", "5", "6", "7", "8", "S1", "S2", "S3",
                                            "S4", "S5", "postbuckling", "stability")
    assert FIGURES["8"].experiments == ("fig8", "fig8-radius") and FIGURES["2"][1] == ()
    populate(repo, CONST.replace("name: const", "name: fig5"))
    res = make_figure("5", db_url, tmp_path)
    captured = capsys.readouterr()
    err = captured.err  # MISSING lines are errors: stderr (README)
    assert res.status == 1 and "MISSING" in err and "D_bar = 0.143" in err, err
    assert "MISSING" not in captured.out, captured.out
    assert make_figure("5", db_url, tmp_path, experiments=["fig5"], quiet=True).status == 1
    assert not (tmp_path / "fig5.png").exists()
    assert make_figure("5", db_url, tmp_path, experiments=["fig5"], partial=True,
                       quiet=True).status == 1
    assert (tmp_path / "fig5.png").exists(), "partial draws the no-wall curve"
    assert make_figure("2", None, tmp_path, reference="inf", quiet=True).status == 0
