"""Reports of stability points (issue 12): `helix report --figure 7 --method
tau|stability|both` and the figure `stability`, on a database with synthetic tau-fit runs
(tests/report_synth.py) and stability points run by `helix run` with the fake analysis
(tests/helix_fake_stability.py: omega_bar_b = 333 (1 - 0.02 / D_bar))."""

from __future__ import annotations

import math

import pytest
from typer.testing import CliRunner

import helix_fake_stability as fake
from helix_cli.cli import app
from helix_cli.config.resolve import resolve_text
from helix_cli.report import make_figure
from helix_cli.runner import RunOptions, run_experiment
from report_synth import num, populate, read_csv, rod_block
from test_report_shifts import FIG7, FIG8_PITCH, fig8_db  # noqa: F401 (fixture)

DBARS = [0.143, 0.2, 0.273, 0.6, 1.5, None]
STAB7 = "name: stability-fig7\n" + rod_block() + """
wall: null
protocol: {kind: stability, omega_bar_range: {min: 250, max: 450}, target: 1.0e-4}
numerics: {nodes: 12}
sweep:
  wall.distance_ratio: [0.143, 0.2, 0.273, 0.6, 1.5, null]
"""


@pytest.fixture
def both_db(repo):
    populate(repo, FIG7)
    rep = run_experiment(resolve_text(STAB7), repo, RunOptions(), log=lambda m: None,
                         stability=fake.analyse)
    assert rep.exit_code == 0, [o.message for o in rep.outcomes]
    return repo


def _want_shift(d):
    return -0.02 / d


def test_figure_7_method_both_overlays_the_two(both_db, db_url, tmp_path):
    res = make_figure("7", db_url, tmp_path, method="both", quiet=True)
    assert res.status == 0, res.missing
    rows = [r for r in read_csv(tmp_path / "fig7.csv") if r["kind"] == "group"]
    by = {(r["method"], None if r["D_bar"] == "" else float(r["D_bar"])): r for r in rows}
    assert {m for m, _ in by} == {"tau", "stability"}, sorted(by)
    for d in DBARS:
        st = by[("stability", d)]
        assert st["omega_b_method"] == "stability"
        got = num(st["d_omega_b"])
        want = 0.0 if d is None else _want_shift(d)
        # both thresholds are Brent roots to 1e-4: the shift to ~2e-4
        assert abs(got - want) < 3e-4, f"stability d_omega_b at D_bar = {d}: {got} vs {want}"
        assert by[("tau", d)]["omega_b_method"] == "fit", by[("tau", d)]
    assert (tmp_path / "fig7.png").stat().st_size > 0


def test_figure_7_default_is_tau_and_stability_alone_draws(both_db, db_url, tmp_path):
    res = make_figure("7", db_url, tmp_path / "a", quiet=True)
    assert res.status == 0, res.missing
    methods = {r["method"] for r in read_csv(tmp_path / "a" / "fig7.csv") if r["kind"] == "group"}
    assert methods == {"tau"}, methods
    res = make_figure("7", db_url, tmp_path / "b", method="stability", quiet=True)
    assert res.status == 0, res.missing
    rows = [r for r in read_csv(tmp_path / "b" / "fig7.csv") if r["kind"] == "group"]
    assert {r["method"] for r in rows} == {"stability"} and len(rows) == len(DBARS), rows
    assert all(r["d_F_M"] == "" for r in rows), "a stability point has no F_M"


def test_figure_stability_draws_sigma_and_mode(both_db, db_url, tmp_path):
    res = make_figure("stability", db_url, tmp_path, quiet=True)
    assert res.status == 0, res.missing
    for ext in ("png", "svg", "csv"):
        assert (tmp_path / f"figstability.{ext}").stat().st_size > 0
    rows = read_csv(tmp_path / "figstability.csv")
    roots = {r["run_id"]: r for r in rows if r["kind"] == "root"}
    assert len(roots) == len(DBARS), roots
    for r in roots.values():
        d = None if r["D_bar"] == "" else float(r["D_bar"])
        want = fake.OMEGA_BAR_B * (1 if d is None else 1 - 0.02 / d)
        assert abs(num(r["omega_bar"]) - want) < 1e-4 * want, (r, want)
        sig = [x for x in rows if x["kind"] == "sigma" and x["run_id"] == r["run_id"]]
        assert len(sig) >= 3 and any(num(x["sigma_bar"]) < 0 for x in sig) \
            and any(num(x["sigma_bar"]) > 0 for x in sig), sig
        mode = [num(x["mode_abs"]) for x in rows if x["kind"] == "mode"
                and x["run_id"] == r["run_id"]]
        assert len(mode) == 12 and math.isclose(max(mode), 1.0) and mode[:2] == [0, 0], mode


def test_report_method_bad_input_is_exit_2(both_db, db_url, tmp_path):
    for args, what in ((["--figure", "5", "--method", "both"], "only figures 7, 8"),
                       (["--figure", "7", "--method", "fit"], "allowed tau, stability, both")):
        r = CliRunner().invoke(app, ["report", *args, "--db", db_url, "--out", str(tmp_path)])
        assert r.exit_code == 2 and what in r.stderr, (args, r.exit_code, r.stderr)
        assert "Traceback" not in r.output
    res = make_figure("S5", db_url, tmp_path, method="tau", quiet=True)
    assert res.status == 2 and "method" in res.missing[0], res.missing


STAB8 = (FIG8_PITCH.replace("name: fig8", "name: stability-fig8")
         .replace("protocol: {kind: buckling_time, omega_bars: OMEGAS, duration_bar: 1.0}",
                  "protocol: {kind: stability, omega_bar_range: {min: 250, max: 450}, "
                  "target: 1.0e-4}")
         .replace("output: {sample_every_bar: 0.01}\n", "").replace("nodes: 24", "nodes: 12"))


def test_figure_8_method_both(repo, db_url, tmp_path, fig8_db):
    rep = run_experiment(resolve_text(STAB8), repo, RunOptions(), log=lambda m: None,
                         stability=fake.analyse)
    assert rep.exit_code == 0, [o.message for o in rep.outcomes]
    res = make_figure("8", db_url, tmp_path, method="both", quiet=True)
    assert res.status == 0, res.missing
    rows = read_csv(tmp_path / "fig8.csv")
    stab = [r for r in rows if r["method"] == "stability" and r["D_bar"] != ""]
    assert sorted(float(r["pitch_ratio"]) for r in stab) == [0.2, 0.236, 0.3], stab
    for r in stab:      # the fake's threshold does not depend on the pitch
        assert abs(num(r["d_omega_b"]) - _want_shift(0.2)) < 3e-4, r
    assert len([r for r in rows if r["method"] == "tau"]) == 10
    assert (tmp_path / "fig8.png").stat().st_size > 0
