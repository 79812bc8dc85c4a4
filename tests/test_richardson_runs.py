"""numerics.richardson end to end: the resolver's levels, their run_keys, the stored estimate
(run_results.extra['richardson']), `helix convergence`, and bad input (exit 2)."""

from __future__ import annotations

import csv
import io

import pytest
from typer.testing import CliRunner

from conftest import BASE_YAML
from helix_cli.analysis.convergence import richardson
from helix_cli.cli import app
from helix_cli.config.errors import ConfigError
from helix_cli.config.resolve import resolve_text
from helix_cli.protocols.build import build_experiment
from helix_cli.store.engine import make_engine
from helix_cli.store.repository import Repository

runner = CliRunner()

# the paper's rod without a wall, RFT, 12 nodes: three levels finish in a few seconds
TINY = """\
name: tiny-richardson
rod: {young_modulus: 1.255e6, poisson_ratio: 0.5, density: 1273, cross_section_radius: 1.58e-3,
      axial_length: 0.1464, pitch_ratio: 0.236, radius_ratio: 0.0542}
fluid: {viscosity: 2.7, density: 1240, gravity: 9.81}
protocol: {kind: constant, omega_bar: 200, duration_bar: 0.01}
numerics: {nodes: 12, hydrodynamics: rft, richardson: RICH}
output: {sample_every_bar: 0.001}
"""


def _yaml(rich: str, base: str = TINY) -> str:
    return base.replace("RICH", rich)


def test_levels_keep_the_edge_ratio_and_level_0_keeps_the_run_key():
    plain = build_experiment(resolve_text(BASE_YAML))
    rich = build_experiment(resolve_text(BASE_YAML.replace(
        "numerics: {nodes: 20, dt: auto}", "numerics: {nodes: 20, dt: auto, richardson: true}")))
    assert [p.spec.numerics.n_nodes for p in rich] == [20, 28, 39], \
        "N = 20, 1 + round(sqrt(2) * 19) = 28 and 1 + round(2 * 19) = 39"
    assert rich[0].run_key == plain[0].run_key, "level 0 is the point's own run"
    # level 1 is exactly the run of the same point at nodes: 28
    explicit = build_experiment(resolve_text(BASE_YAML.replace("nodes: 20", "nodes: 28")))
    assert rich[1].run_key == explicit[0].run_key, (rich[1].run_key, explicit[0].run_key)
    assert rich[1].params["numerics"]["nodes"] == 28
    assert rich[1].params["numerics"]["richardson"] == {
        "levels": 3, "ratio": 2 ** 0.5, "order": 2.0, "nodes": [20, 28, 39], "level": 1}
    two = build_experiment(resolve_text(BASE_YAML.replace(
        "numerics: {nodes: 20, dt: auto}",
        "numerics: {nodes: 20, dt: auto, richardson: {levels: 2, ratio: 2}}")))
    assert [p.spec.numerics.n_nodes for p in two] == [20, 39]
    assert len({p.run_key for p in two}) == 2


def test_auto_nodes_expand_from_the_paper_rule():
    exp = resolve_text(BASE_YAML.replace("numerics: {nodes: 20, dt: auto}",
                                         "numerics: {nodes: auto, richardson: true}"))
    pt = exp.points[0]
    assert pt.node_counts == (pt.n_nodes, round(2 ** 0.5 * (pt.n_nodes - 1)) + 1,
                              2 * (pt.n_nodes - 1) + 1)
    assert pt.runs()[0].spec().numerics.n_nodes is None, "level 0 stays `auto`"


@pytest.mark.parametrize("rich,field,words", [
    ("{levels: 4}", "numerics.richardson.levels = 4", "2 or 3"),
    ("{ratio: 1.0}", "numerics.richardson.ratio = 1.0", "greater than 1.1"),
    ("{order: 0}", "numerics.richardson.order = 0", "0.5"),
    ("{lvls: 2}", "numerics.richardson.lvls", "keys levels, ratio, order"),
    ("'yes'", "numerics.richardson = 'yes'", "dictionary"),
])
def test_bad_richardson_settings_name_the_field(rich, field, words):
    with pytest.raises(ConfigError) as exc:
        resolve_text(_yaml(rich))
    msg = exc.value.message()
    assert "1 error" in msg and field in msg and words in msg, msg


def test_richardson_needs_the_constant_protocol():
    text = _yaml("true").replace(
        "protocol: {kind: constant, omega_bar: 200, duration_bar: 0.01}",
        "protocol: {kind: buckling_time, omega_bars: [200, 300], duration_bar: 0.01}")
    with pytest.raises(ConfigError) as exc:
        resolve_text(text)
    msg = exc.value.message()
    assert "numerics.richardson" in msg and "constant" in msg, msg


def test_bad_input_exits_2_and_writes_nothing(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(_yaml("{ratio: 9}"))
    db = tmp_path / "h.sqlite"
    r = runner.invoke(app, ["run", str(path), "--db", str(db)])
    assert r.exit_code == 2, r.output
    assert "numerics.richardson.ratio" in r.output and "Traceback" not in r.output, r.output
    assert not db.exists(), "nothing written for bad input"
    r = runner.invoke(app, ["convergence", "--db", str(tmp_path / "none.sqlite")])
    assert r.exit_code == 2 and "no database" in r.output, r.output
    r = runner.invoke(app, ["convergence", "--db", str(db), "--format", "xml"])
    assert r.exit_code == 2 and "--format 'xml'" in r.output, r.output


def test_a_three_level_run_stores_the_estimate(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(_yaml("true"))
    db = tmp_path / "h.sqlite"
    r = runner.invoke(app, ["run", str(path), "--db", str(db)])
    assert r.exit_code == 0, r.output
    repo = Repository(make_engine(f"sqlite:///{db}"))
    runs = repo.run_records("tiny-richardson")
    assert sorted(x.n_nodes for x in runs) == [12, 17, 23], [x.n_nodes for x in runs]
    sums = repo.summaries([x.id for x in runs])
    ests = [sums[x.id].extra["richardson"] for x in sorted(runs, key=lambda x: x.n_nodes)]
    assert [e["level"] for e in ests] == [0, 1, 2]
    est = ests[-1]
    assert est["n_nodes"] == [12, 17, 23] and est["ratio"] == pytest.approx(22 / 16)
    # the stored X_inf is Richardson's formula on the stored level values with the stored p
    for name, o in est["observables"].items():
        want, err = richardson(o["values"][1], o["values"][2], 22 / 16, o["order"])
        assert o["x_inf"] == pytest.approx(want, rel=1e-12), f"{name}: {o['x_inf']} vs {want}"
        assert o["error"] == pytest.approx(err, rel=1e-12), name
    # the finest level's value is its own steady mean over the coarse window (the same window
    # for every level: all three runs have the same duration)
    fine = sums[sorted(runs, key=lambda x: x.n_nodes)[-1].id]
    assert est["observables"]["h_bar"]["values"][-1] == pytest.approx(fine.h_bar_mean,
                                                                      rel=1e-12)
    # the finer levels stay out of the group: one group of the level-0 run
    groups = repo.group_summaries("tiny-richardson")
    assert len(groups) == 1 and list(groups[0].run_ids) == [est["run_ids"][0]], groups
    # readable by SQL (JSON in run_results.extra) and by `helix convergence --format csv`
    r = runner.invoke(app, ["convergence", "--db", str(db), "--format", "csv"])
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    hb = next(x for x in rows if x["observable"] == "h_bar")
    assert hb["n_nodes"] == "12/17/23" and float(hb["x_inf"]) == pytest.approx(
        est["observables"]["h_bar"]["x_inf"], rel=1e-15), hb
    r = runner.invoke(app, ["convergence", "--db", str(db)])
    assert r.exit_code == 0 and "contraction" in r.stdout, r.output
    from helix_cli import api
    with api.open_database(db) as d:
        rows = d.convergence("tiny-richardson")
    assert {x["observable"] for x in rows} >= {"h_bar", "f_p", "torque", "contraction"}
    assert next(x for x in rows if x["observable"] == "h_bar")["x_inf"] == \
        est["observables"]["h_bar"]["x_inf"]
    # a rerun computes nothing and rewrites nothing
    before = {x.id: sums[x.id].computed_at for x in runs}
    r = runner.invoke(app, ["run", str(path), "--db", str(db)])
    assert r.exit_code == 0, r.output
    after = repo.summaries([x.id for x in runs])
    assert {i: s.computed_at for i, s in after.items()} == before


def _fake_run(tmp_path, text):
    from conftest import FAKE_OBJ
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    db = tmp_path / "fake.sqlite"
    r = runner.invoke(app, ["run", str(path), "--db", str(db)], obj=FAKE_OBJ)
    assert r.exit_code == 0, r.output
    repo = Repository(make_engine(f"sqlite:///{db}"))
    runs = sorted(repo.run_records(), key=lambda x: x.n_nodes)
    sums = repo.summaries([x.id for x in runs])
    return runs, {x.id: sums[x.id].extra.get("richardson") for x in runs}


def test_a_sweep_over_nodes_is_a_convergence_set_too(tmp_path):
    text = BASE_YAML.replace("omega_bar: 341", "omega_bar: 300")  # below the fake omega_b
    runs, est = _fake_run(tmp_path, text + "sweep:\n  numerics.nodes: [20, 28]\n")
    assert [x.n_nodes for x in runs] == [20, 28]
    e = est[runs[1].id]
    assert "skipped" not in e, e
    assert e["level"] == 1 and e["n_nodes"] == [20, 28] and est[runs[0].id]["level"] == 0
    assert e["observables"]["f_p"]["order_source"] == "assumed"
    # the fake solver does not depend on N: X_inf = X_fine, error 0
    assert e["observables"]["f_p"]["error"] == 0.0, e["observables"]["f_p"]


def test_a_buckled_level_skips_the_estimate(tmp_path):
    text = BASE_YAML.replace("omega_bar: 341", "omega_bar: 400").replace(
        "numerics: {nodes: 20, dt: auto}", "numerics: {nodes: 20, dt: auto, richardson: true}")
    runs, est = _fake_run(tmp_path, text)
    assert len(runs) == 3
    for x in runs:
        assert "buckled" in est[x.id]["skipped"], est[x.id]
