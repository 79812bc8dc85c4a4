"""The `stability` protocol kind (issue 12): schema -> typed protocol, its errors, and that a
stability point is one run keyed by its bracket and target (run by helix_cli.runner.stability;
tests/test_stability_runner.py)."""

from __future__ import annotations

import math

import pytest

from conftest import BASE_YAML
from helix_cli.config.errors import ConfigError, UserError
from helix_cli.config.resolve import resolve_text
from helix_cli.config.resolved import StabilityProtocol
from helix_cli.stability.spec import point_spec, time_scale

OLD = "kind: constant\n  omega_bar: 341\n  duration_bar: 0.3\n"


def _text(protocol: str) -> str:
    assert OLD in BASE_YAML
    return BASE_YAML.replace(OLD, protocol)


def _issues(text: str):
    with pytest.raises(ConfigError) as info:
        resolve_text(text, "exp.yaml")
    return info.value.issues


def test_stability_protocol_resolves_bracket_in_si():
    exp = resolve_text(_text("kind: stability\n  omega_bar_range: {min: 200, max: 600}\n"))
    pt = exp.points[0]
    p = pt.protocol
    assert isinstance(p, StabilityProtocol) and p.kind == "stability"
    unit = pt.scales.time                         # mu l^4 / EI
    rod, mu = pt.rod, pt.fluid.viscosity
    want_unit = mu * rod.axial_length ** 4 / rod.EI
    assert math.isclose(unit, want_unit, rel_tol=1e-12), f"time scale {unit} vs {want_unit}"
    assert math.isclose(p.omega_lo * unit, 200.0, rel_tol=1e-12), f"omega_lo {p.omega_lo}"
    assert math.isclose(p.omega_hi * unit, 600.0, rel_tol=1e-12), f"omega_hi {p.omega_hi}"
    assert p.target == 1e-3, f"default target {p.target}"
    stored = pt.to_json()["protocol"]
    assert stored["kind"] == "stability" and stored["omega_bar_range"][1] == pytest.approx(600)
    spec = point_spec(pt, p.omega_lo)
    assert spec.omega.omega(0.0) == p.omega_lo and time_scale(spec) == pytest.approx(unit)


def test_stability_protocol_dimensional_range_and_target():
    exp = resolve_text(_text("kind: stability\n  omega_range: {min: 1.5, max: 2.5}\n"
                             "  target: 1.0e-4\n"))
    p = exp.points[0].protocol
    assert (p.omega_lo, p.omega_hi, p.target) == (1.5, 2.5, 1e-4)


@pytest.mark.parametrize("protocol, path", [
    ("kind: stability\n", "protocol.omega_bar_range"),
    ("kind: stability\n  omega_range: {min: 1, max: 2}\n  omega_bar_range: {min: 200, max: 600}\n",
     "protocol.omega_bar_range"),
    ("kind: stability\n  omega_bar_range: {min: 600, max: 200}\n", "protocol.omega_bar_range.max"),
    ("kind: stability\n  omega_bar_range: {min: 200, max: 600}\n  target: 0.5\n",
     "protocol.target"),
])
def test_stability_protocol_errors_name_the_field(protocol, path):
    paths = [i.path for i in _issues(_text(protocol))]
    assert path in paths, f"errors {paths} do not name {path}"


def test_stability_point_is_one_run_keyed_by_its_bracket():
    """A stability point is one run (no omega column); its run_key changes with the bracket
    and the target, not with output settings."""
    def run(proto, extra=""):
        pt = resolve_text(_text(proto).replace("output: {", extra + "output: {")).points[0]
        runs = pt.runs()
        assert len(runs) == 1, f"{len(runs)} runs of a stability point, want 1"
        return runs[0]
    base = run("kind: stability\n  omega_bar_range: {min: 200, max: 600}\n")
    assert base.columns()["omega"] is None and base.kind == "stability", base.columns()
    assert base.to_params()["protocol"]["kind"] == "stability"
    other = run("kind: stability\n  omega_bar_range: {min: 200, max: 500}\n")
    finer = run("kind: stability\n  omega_bar_range: {min: 200, max: 600}\n  target: 1.0e-4\n")
    assert len({base.run_key, other.run_key, finer.run_key}) == 3, "bracket/target not in key"


def test_helix_run_of_a_bad_stability_file_writes_nothing(write_exp, tmp_path):
    """A reversed bracket: exit 2, one message naming the field, and no database file."""
    from typer.testing import CliRunner

    from conftest import FAKE_OBJ
    from helix_cli.cli import app
    path = write_exp(_text("kind: stability\n  omega_bar_range: {min: 600, max: 200}\n"))
    db = tmp_path / "never.sqlite"
    r = CliRunner().invoke(app, ["run", str(path), "--db", str(db)], obj=FAKE_OBJ)
    assert r.exit_code == 2, r.output
    assert "protocol.omega_bar_range.max" in r.stderr and "Traceback" not in r.output, r.stderr
    assert not db.exists(), "a refused run writes nothing"
