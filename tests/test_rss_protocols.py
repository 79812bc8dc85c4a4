"""Issue 15 item 5: every protocol and every `helix report` figure runs with
`numerics.hydrodynamics: rss`, through the same CLI as with lsbt (real solver, tiny rod).

The rod has 10 nodes and about 20 steps per clamp period, so the numbers mean nothing; what is
checked is that the rss drag is the one used (the stored inversion error E is the direct
solve's residual, ~1e-15, where LSBT's reduced-basis E is of order 1e-2 and more at this N)
and that the chain run -> store -> groups -> report accepts the runs. Rendering the images
(matplotlib, independent of the fluid model and exercised by the other report tests) is
replaced by a stub so that the test stays short; every figure's data and CSV are computed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from helix_cli.cli import app
from helix_cli.config.resolve import resolve_text
from helix_cli.report import FIGURE_IDS, make_figure
from report_synth import num, read_csv

ROD = """rod:
  young_modulus: 1.255e6
  poisson_ratio: 0.5
  density: 1273
  cross_section_radius: 1.58e-3
  axial_length: 0.1464
  pitch_ratio: 0.236
  radius_ratio: 0.0542
  handedness: right
fluid: {viscosity: 2.7, density: 1240, gravity: 9.81}
numerics: {nodes: 10, dt_bar: 0.001, coupling: implicit, hydrodynamics: rss}
"""

# omega_bar 341: period T_bar = 2 pi / 341 = 0.0184, i.e. ~18 steps of dt_bar 0.001
EXPERIMENTS = {
    "rss-constant": """name: rss-constant
wall: {distance_ratio: 0.273}
protocol: {kind: constant, omega_bar: 341, duration_bar: 0.02}
output: {sample_every_bar: 0.002, snapshot_every_bar: 0.01}
sweep:
  wall.distance_ratio: [0.143, 0.273, null]
""",
    "rss-ramp": """name: rss-ramp
wall: null
protocol: {kind: ramp, omega_bar_start: 300, rate_bar: 20000, duration_bar: 0.02}
output: {sample_every_bar: 0.002}
""",
    # three runs that buckle and one that does not (341): omega_b by the Eq. S6 fit (Fig. S5
    # needs one) at two distances, so that the shifts of Figs. 6-7 have a value and a
    # reference. The adaptive loop runs with max_rounds 0: its refinement picks omega values
    # where this 10-node rod's Newton iteration can fail (4937 did), and the loop itself does
    # not depend on the drag model (tests/test_runner_adaptive.py).
    "rss-buckling": """name: rss-buckling
wall: {distance_ratio: 0.273}
protocol:
  kind: buckling_time
  omega_bars: [341, 3266, 4500, 6000]
  adaptive: {max_rounds: 0}
  threshold: 0.9
  duration_bar: 0.01
output: {sample_every_bar: 0.002}
sweep:
  wall.distance_ratio: [0.273, null]
""",
}


@pytest.fixture
def no_rendering(monkeypatch):
    """Figures are built but not drawn to png/svg (see the module docstring)."""
    import helix_cli.report.buckling_times as bt
    import helix_cli.report.common as common
    import helix_cli.report.flow as flow
    import helix_cli.report.propulsion as prop
    import helix_cli.report.radial as radial
    import helix_cli.report.strains as strains
    import helix_cli.report.wall_shifts as ws

    def stub(fig, out_dir, stem, dpi=150):
        return []
    for mod in (common, bt, flow, prop, radial, strains, ws):
        if hasattr(mod, "save_figure"):
            monkeypatch.setattr(mod, "save_figure", stub)


@pytest.mark.ci_variants("sqlite")
def test_every_protocol_and_figure_with_rss(repo, db_url, tmp_path, no_rendering):
    cli = CliRunner()
    for name, body in EXPERIMENTS.items():
        path = tmp_path / f"{name}.yaml"
        path.write_text(body + ROD)
        r = cli.invoke(app, ["run", str(path), "--db", db_url])
        assert r.exit_code == 0, f"helix run {name}: exit {r.exit_code}\n{r.output}"

    runs = [(rec, exp) for rec, exp in repo.list_runs()]
    by_exp = {name: [rec for rec, exp in runs if exp == name] for name in EXPERIMENTS}
    assert all(by_exp.values()), {k: len(v) for k, v in by_exp.items()}
    results = repo.results_for([rec.id for rec, _ in runs])
    for rec, exp in runs:
        assert rec.status == "completed", (exp, rec.id, rec.status, rec.message)
        assert rec.params["numerics"]["hydrodynamics"] == "rss", rec.params["numerics"]
        res = results[rec.id]
        assert res is not None, f"run {rec.id} ({exp}) has no run_results"
        e = res.inversion_error_mean
        assert e is not None and e < 1e-10, \
            f"run {rec.id} ({exp}): stored E = {e}; the rss direct solve gives ~1e-15"
        assert res.f_p_mean is not None and math.isfinite(res.f_p_mean), (exp, res.f_p_mean)

    # groups are taken from the first experiment that has them: the buckling runs first
    names = ["rss-buckling", "rss-constant", "rss-ramp"]
    for fid in FIGURE_IDS:
        out = tmp_path / "figures" / fid
        res = make_figure(fid, db_url, out, experiments=names, partial=True, quiet=True)
        assert res.status in (0, 1), f"figure {fid}: status {res.status}: {res.missing}"
        if fid == "8":  # needs a pitch or radius sweep at D_bar = 0.2, not run here
            assert res.status == 1 and any("D_bar = 0.2" in m for m in res.missing), \
                f"figure 8 without its sweep: status {res.status}, missing {res.missing}"
            continue
        if fid == "stability":  # needs protocol.kind: stability points, not run here
            assert res.status == 1 and any("stability runs" in m for m in res.missing), \
                f"stability without such points: status {res.status}, missing {res.missing}"
            continue
        if fid == "postbuckling":  # needs a run long after buckling, not run here
            assert res.status == 1 and any("after-buckling" in m for m in res.missing), \
                f"postbuckling without such a run: status {res.status}, missing {res.missing}"
            continue
        assert (out / f"fig{fid}.csv").exists(), f"figure {fid} wrote no CSV: {res.missing}"

    # Fig. 5 carries the propulsive force of the constant runs (after one clamp period of a
    # 10-node rod its sign means nothing; it must be there and come from the drag)
    rows = [r for r in read_csv(tmp_path / "figures" / "5" / "fig5.csv")
            if r.get("kind") == "run" and r.get("F_p_bar") not in (None, "", "nan")]
    assert len(rows) == 3, f"fig5.csv: {len(rows)} run rows with F_p, expected the 3 constant runs"
    f_p = np.array([num(r["F_p_bar"]) for r in rows])
    assert np.all(np.isfinite(f_p)) and np.all(f_p != 0.0), f"F_bar_p in fig5.csv: {f_p}"


def test_stability_period_map_with_rss():
    """The stability analysis (issue 12; not a `helix run` protocol yet) on a resolved point
    with hydrodynamics rss: its period map is built with the rss drag and integrates whole
    clamp periods. Shooting and Floquet multipliers act on the map whatever the drag (tested
    in tests/test_stability_twirl.py); a full growth rate here would take minutes."""
    from helix_cli.physics.fluid.coupling import RSSModel
    from helix_cli.stability.spec import point_spec, spec_period_map

    text = ("name: rss-stability\nwall: {distance_ratio: 0.273}\n"
            "protocol:\n  kind: stability\n  omega_bar_range: {min: 200, max: 600}\n"
            + ROD.replace("dt_bar: 0.001", "dt_bar: 0.002"))
    point = resolve_text(text, "rss-stability.yaml").points[0]
    spec = point_spec(point)
    pmap = spec_period_map(spec, spec.omega.omega_start)
    drags = [f for f in pmap.stepper.forces if hasattr(f, "model")]
    assert drags and all(isinstance(f.model, RSSModel) for f in drags), \
        f"period-map drag models: {[type(getattr(f, 'model', None)).__name__ for f in drags]}"
    z0 = pmap.state()
    pmap.advance(1)
    z1 = pmap.state()
    assert z1.shape == z0.shape and np.all(np.isfinite(z1)), "period map state not finite"
    assert np.linalg.norm(z1 - z0) > 0, "one clamp period left the rod's state unchanged"
