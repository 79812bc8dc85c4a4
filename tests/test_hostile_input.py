"""Hostile input (issue 11, item 3): every case of the issue ends as exit 2 with one clear
message naming what was wrong, no traceback, and nothing written."""

from __future__ import annotations

import os
import sys

import pytest
from typer.testing import CliRunner

from conftest import BASE_YAML, EXPERIMENTS_DIR
from helix_cli.cli import app
from helix_cli.config import limits
from helix_cli.config.errors import ConfigError, ConfigIssue, UserError
from helix_cli.config.limits import check_text
from helix_cli.config.loader import MAX_NODES
from helix_cli.config.resolve import resolve_text
from helix_cli.scales import ScaleError, Scales
from conftest import FAKE_OBJ
from helix_cli.store.engine import sqlite_path

runner = CliRunner()


def helix(*args):
    """Run the CLI in process; an exception that escapes it is kept in r.exception."""
    return runner.invoke(app, [str(a) for a in args], obj=FAKE_OBJ)   # `run`: the fake solver


def assert_clean_exit_2(r, *needles):
    text = r.stdout + r.stderr
    assert r.exit_code == 2, f"exit code {r.exit_code} (want 2); exception " \
                             f"{r.exception!r}\n{text[-1500:]}"
    assert "Traceback" not in text and isinstance(r.exception, (SystemExit, type(None))), \
        f"traceback / exception {r.exception!r}:\n{text[-1500:]}"
    for n in needles:
        assert n in r.stderr, f"{n!r} not in stderr: {r.stderr!r}"


# ------------------------------------------------------------------ encodings
@pytest.mark.parametrize("raw,line", [
    (b"\x00\xff\xfe\x01 binary \x89PNG", 1),
    ("name: tiny\ndescription: caf\u00e9 cr\u00e8me\n".encode("latin-1"), 2),
], ids=["binary", "latin-1"])
def test_not_utf8_is_exit_2_with_line(tmp_path, raw, line):
    p = tmp_path / "bad.yaml"
    p.write_bytes(raw)
    r = helix("validate", p)
    assert_clean_exit_2(r, "not UTF-8", f"bad.yaml:{line}:")


# ------------------------------------------------------------ finite numbers
@pytest.mark.parametrize("old,new,path", [
    ("viscosity: 2.7", "viscosity: .inf", "fluid.viscosity"),
    ("young_modulus: 1.255e6", "young_modulus: .inf", "rod.young_modulus"),
    ("omega_bar: 341", "omega_bar: .nan", "protocol.omega_bar"),
    ("omega_bar: 341", "omega_bar: -.inf", "protocol.omega_bar"),
    ("distance_ratio: 0.342}", "distance_ratio: 0.342, point: [0, .nan, 0]}", "wall.point.1"),
    ("gravity: 9.81", "gravity: .inf", "fluid.gravity"),
])
def test_inf_and_nan_are_errors_naming_the_field(write_exp, old, new, path):
    r = helix("validate", write_exp(BASE_YAML.replace(old, new)))
    assert_clean_exit_2(r, path, "finite")


def test_inf_in_a_sweep_is_an_error_of_that_point(write_exp):
    r = helix("validate", write_exp(BASE_YAML + "sweep:\n  protocol.omega_bar: [300, .inf]\n"))
    assert_clean_exit_2(r, "protocol.omega_bar", "finite", "exp.yaml:19:")


def test_overflow_of_the_scales_is_an_error_not_zerodivision(write_exp):
    """r0 = 1e-100 m: EI = E pi r0^4 / 4 underflows to 0 (ZeroDivisionError in scales.py
    before)."""
    r = helix("validate", write_exp(BASE_YAML.replace("cross_section_radius: 1.58e-3",
                                                      "cross_section_radius: 1e-100")))
    assert_clean_exit_2(r, "over- or underflow", "EI")
    with pytest.raises(ScaleError):
        Scales(EI=0.0, axial_length=0.1, viscosity=1.0)
    with pytest.raises(ScaleError):
        Scales(EI=1.0, axial_length=1e100, viscosity=1.0)  # l^4 overflows
    assert Scales(EI=2.0, axial_length=0.5, viscosity=3.0).time == 3.0 * 0.5**4 / 2.0


def test_stiffnesses_that_overflow_are_an_error_of_the_radius(write_exp):
    """E = 1e308 Pa and r0 = 10 m: E pi r0^4 / 4 is inf (an OverflowError inside Python's
    power for r0 > 1e77, found by the fuzz test, was a traceback before)."""
    text = (BASE_YAML.replace("cross_section_radius: 1.58e-3", "cross_section_radius: 10.0")
            .replace("young_modulus: 1.255e6", "young_modulus: 1.0e308")
            .replace("axial_length: 0.1464", "axial_length: 1.0e4"))
    r = helix("validate", write_exp(text))
    assert_clean_exit_2(r, "rod.cross_section_radius", "stiffnesses overflow")
    huge = BASE_YAML.replace("cross_section_radius: 1.58e-3", "cross_section_radius: 1.16e77")
    assert_clean_exit_2(helix("validate", write_exp(huge)), "rod.cross_section_radius")


def test_a_resolved_value_that_overflows_is_an_error(write_exp):
    """duration_bar = 1e307 times a time scale of 202 s is inf."""
    text = BASE_YAML.replace("duration_bar: 0.3", "duration_bar: 1e307")
    with pytest.raises(ConfigError) as info:
        check_text(text, "exp.yaml")
    paths = [i.path for i in info.value.issues]
    assert "protocol.duration" in paths, paths
    r = helix("validate", write_exp(text))
    assert_clean_exit_2(r, "protocol.duration", "a finite value")


# -------------------------------------------------------------- strict types
@pytest.mark.parametrize("old,new,path", [
    ("viscosity: 2.7", "viscosity: true", "fluid.viscosity"),
    ("nodes: 20", 'nodes: "100"', "numerics.nodes"),
    ("nodes: 20", "nodes: 20.0", "numerics.nodes"),
    ("nodes: 20", "nodes: true", "numerics.nodes"),
    ("density: 1273", 'density: "1273"', "rod.density"),
    ("dt: auto}", "dt: auto, self_image: 1}", "numerics.self_image"),
    ("dt: auto}", "dt: auto, max_newton_iter: 25.0}", "numerics.max_newton_iter"),
    ("distance_ratio: 0.342}", "distance_ratio: 0.342, normal: [0, 0, true]}", "wall.normal.2"),
    ("name: tiny", "name: 2024", "name"),
])
def test_no_coercion(write_exp, old, new, path):
    assert old in BASE_YAML
    with pytest.raises(ConfigError) as info:
        resolve_text(BASE_YAML.replace(old, new), "exp.yaml")
    paths = [i.path for i in info.value.issues]
    assert path in paths, f"errors name {paths}, expected {path}"
    r = helix("validate", write_exp(BASE_YAML.replace(old, new)))
    assert_clean_exit_2(r, path)


def test_yaml_ints_are_accepted_for_float_fields_and_lists_for_vectors():
    text = BASE_YAML.replace("young_modulus: 1.255e6", "young_modulus: 1255000").replace(
        "distance_ratio: 0.342}", "distance_ratio: 0.342, normal: [0, 0, 1], point: [0, 0, 0]}")
    exp = resolve_text(text)
    p = exp.points[0]
    assert p.rod.young_modulus == 1255000.0 and isinstance(p.rod.young_modulus, float)
    assert p.wall.normal == (0.0, 0.0, 1.0)


# --------------------------------------------------------- size of the file
BOMB = ('a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
        + "".join(f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n"
                  for p, c in zip("abcdef", "bcdefg")))


def test_anchor_bomb_is_refused_with_a_short_message(write_exp):
    assert len(BOMB.encode()) < 300, "a small file"
    with pytest.raises(ConfigError) as info:
        resolve_text(BOMB)
    assert f"more than {MAX_NODES} values" in str(info.value)
    r = helix("validate", write_exp(BOMB))
    assert_clean_exit_2(r, "aliases")
    assert len(r.stdout + r.stderr) < 1000, f"{len(r.stdout + r.stderr)} characters printed"


@pytest.mark.parametrize("text", ["[" * 5000, "a:\n" + "".join("  " * i + "- \n" for i in
                                                              range(1, 200)), "a: &a [*a]\n"],
                         ids=["flow", "block", "alias-loop"])
def test_deep_nesting_is_refused(write_exp, text):
    r = helix("validate", write_exp(text))
    assert_clean_exit_2(r, "nested deeper than")


def test_a_huge_value_is_shown_truncated(write_exp):
    big = "x" * 200_000
    r = helix("validate", write_exp(BASE_YAML.replace("viscosity: 2.7", f"viscosity: {big}")))
    assert_clean_exit_2(r, "fluid.viscosity", "(200002 characters)")
    assert len(r.stderr) < 2000, f"{len(r.stderr)} characters on stderr"
    issue = ConfigIssue("a.b", list(range(100_000)), "something")
    assert len(issue.format("f.yaml")) < 600


# ------------------------------------------------------------------ limits
def _sweep(n_a: int, n_b: int) -> str:
    a = ", ".join(str(300 + i) for i in range(n_a))
    b = ", ".join(f"{0.2 + 0.001 * i:.3f}" for i in range(n_b))
    return BASE_YAML + f"sweep:\n  protocol.omega_bar: [{a}]\n  wall.distance_ratio: [{b}]\n"


def test_a_sweep_of_1e5_points_is_refused_before_anything_is_written(write_exp, sqlite_url):
    path = write_exp(_sweep(1000, 100))
    r = helix("run", path, "--db", sqlite_url)
    assert_clean_exit_2(r, "100000 points", "--max-points", "--yes", "exp.yaml:18:")
    assert not sqlite_path(sqlite_url).exists(), "nothing written"
    r = helix("run", path, "--db", sqlite_url, "--max-points", "99999")
    assert_clean_exit_2(r, "100000 points")


def test_sweep_limit_options_and_validate_warning(write_exp, sqlite_url, monkeypatch):
    monkeypatch.setattr(limits, "MAX_POINTS", 5)
    path = write_exp(_sweep(3, 2))  # 6 points
    r = helix("validate", path)
    assert r.exit_code == 0 and "warning: sweep = '6 points'" in r.stderr, r.stderr
    r = helix("run", path, "--db", sqlite_url, "--dry-run")
    assert_clean_exit_2(r, "6 points", "--max-points 6")
    assert not sqlite_path(sqlite_url).exists()
    for extra in (("--max-points", "6"), ("--yes",)):
        r = helix("run", path, "--db", sqlite_url, "--dry-run", *extra)
        assert r.exit_code == 0, r.output
        assert "plan for tiny" in r.stdout and r.stdout.count("wall.distance_ratio=") == 6, \
            r.stdout
    r = helix("run", path, "--db", sqlite_url, "--max-points", "0")
    assert_clean_exit_2(r, "--max-points")


def test_too_many_runs_of_one_point(write_exp, sqlite_url):
    """buckling_time: one run per omega; an omega range of 10^8 values used to take
    minutes and gigabytes before anything was said."""
    bt = BASE_YAML.replace("  omega_bar: 341\n  duration_bar: 0.3\n", "  duration_bar: 0.3\n"
                           "  omega_bar_range: {min: 200, max: 600, count: COUNT}\n").replace(
        "kind: constant", "kind: buckling_time")
    r = helix("validate", write_exp(bt.replace("COUNT", "100000000")))
    assert_clean_exit_2(r, "protocol.omega_bar_range.count", "less than or equal to 10000")
    path = write_exp(bt.replace("COUNT", "2000") + "sweep:\n  rod.density: [1273, 1300, "
                     "1400, 1500, 1600, 1700]\n")
    r = helix("run", path, "--db", sqlite_url, "--dry-run")
    assert_clean_exit_2(r, "protocol = '12000 runs'", "--max-points 12000")
    assert not sqlite_path(sqlite_url).exists()


def test_a_sweep_too_large_to_resolve_is_refused_by_validate_too(write_exp):
    """10^9 points: validate cannot hold them (20 kB a point) and says so at once."""
    vals = "[" + ", ".join(str(300 + i) for i in range(1000)) + "]"
    text = BASE_YAML + (f"sweep:\n  protocol.omega_bar: {vals}\n  rod.density: {vals}\n"
                        f"  fluid.density: {vals}\n")
    r = helix("validate", write_exp(text))
    assert_clean_exit_2(r, "1000000000 points", "the machine has")
    data = {"sweep": {"a": list(range(100))}}
    issue = limits.resolve_memory_issue(data, None, memory=100 * limits.RESOLVE_BYTES_PER_POINT - 1)
    assert issue is not None and issue.value == "100 points"
    assert limits.resolve_memory_issue(data, None,
                                       memory=100 * limits.RESOLVE_BYTES_PER_POINT) is None


def test_memory_estimate_of_the_fluid_solve(write_exp, sqlite_url):
    path = write_exp(BASE_YAML.replace("nodes: 20", "nodes: 1000000"))
    r = helix("run", path, "--db", sqlite_url)
    assert_clean_exit_2(r, "numerics.nodes", "--yes", "GB", "exp.yaml:16:")
    assert not sqlite_path(sqlite_url).exists(), "nothing written"
    r = helix("validate", path)
    assert r.exit_code == 0 and "warning: numerics.nodes = 1000000" in r.stderr, r.stderr
    # The estimate: 3 dense (3N, 3N) float64 matrices, per run in flight.
    assert limits.solve_memory_bytes(1000) == 3 * 3000**2 * 8
    exp = resolve_text(BASE_YAML.replace("nodes: 20", "nodes: 1000"))
    need = limits.solve_memory_bytes(1000)
    assert limits.memory_issues(exp, memory=need + 1) == []
    (issue,) = limits.memory_issues(exp, memory=need - 1)
    assert issue.path == "numerics.nodes" and issue.value == 1000
    mem = limits.physical_memory()
    assert mem is None or mem > 10**8, f"physical memory {mem} bytes"


# --------------------------------------------------------------- databases
@pytest.mark.parametrize("url", ["postgresql://:::", "nosuchdialect://x"])
@pytest.mark.parametrize("cmd", ["runs", "show 1", "export 1", "groups", "run"])
def test_malformed_db_url_is_exit_2(write_exp, url, cmd):
    args = cmd.split() + ([write_exp()] if cmd == "run" else []) + ["--db", url]
    r = helix(*args)
    assert_clean_exit_2(r, "--db", url)


def test_malformed_db_url_in_report(tmp_path):
    r = helix("report", "--figure", "5", "--db", "postgresql://:::", "--out", tmp_path / "o")
    assert_clean_exit_2(r, "not a database URL")


@pytest.mark.parametrize("ref", ["99999999999999999999999", "9223372036854775808", "\u00b2",
                                 "x" * 100, "0x10"])
def test_show_of_a_run_reference_that_cannot_exist(repo, db_url, ref):
    r = helix("show", ref, "--db", db_url)
    assert_clean_exit_2(r, "no run with id or run_key prefix")


def test_memory_url_prints_no_sql(write_exp, fake_solver, monkeypatch):
    """`--db :memory:`: group_results used to open a second, empty in-memory database and
    print the whole failing SQL statement."""
    monkeypatch.delenv("HELIX_DB", raising=False)
    r = helix("run", write_exp(), "--db", ":memory:")
    assert r.exit_code == 0, r.output
    assert "SELECT" not in r.stderr and "[SQL" not in r.stderr, r.stderr
    assert "group_results: 1 group(s)" in r.stderr, r.stderr


# ----------------------------------------------------------------- outputs
@pytest.fixture
def one_run(repo, db_url, write_exp, fake_solver):
    r = helix("run", write_exp(), "--db", db_url)
    assert r.exit_code == 0, r.output
    (run, _), = repo.list_runs()
    return run


def test_export_out_is_a_directory(one_run, db_url, tmp_path):
    d = tmp_path / "somedir"
    d.mkdir()
    r = helix("export", one_run.id, "--out", d, "--db", db_url)
    assert_clean_exit_2(r, "is a directory")
    assert list(d.iterdir()) == []
    r = helix("export", one_run.id, "--out", tmp_path / "nofolder" / "x.csv", "--db", db_url)
    assert_clean_exit_2(r, "does not exist")
    r = helix("export", one_run.id, "--out", tmp_path / "ok.csv", "--db", db_url)
    assert r.exit_code == 0 and (tmp_path / "ok.csv").read_text().startswith("run_id,")


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
@pytest.mark.parametrize("cmd", ["export", "schema"])
def test_unwritable_out_file(one_run, db_url, cmd):
    """/proc/<new file> cannot be created, even by root."""
    args = ["export", one_run.id, "--db", db_url] if cmd == "export" else ["schema"]
    r = helix(*args, "--out", "/proc/helix-test.csv")
    assert_clean_exit_2(r, "--out /proc/helix-test.csv", "cannot write")


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0,
                    reason="root may write into read-only folders")
def test_permission_denied_out(one_run, db_url, tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        r = helix("export", one_run.id, "--out", d / "x.csv", "--db", db_url)
        assert_clean_exit_2(r, "not writable")
        r = helix("report", "--figure", "5", "--db", db_url, "--out", d / "sub")
        assert_clean_exit_2(r, "--out")
    finally:
        d.chmod(0o700)


def test_schema_out_checks(tmp_path):
    r = helix("schema", "--out", tmp_path)
    assert_clean_exit_2(r, "is a directory")
    r = helix("schema", "--out", tmp_path / "no" / "s.json")
    assert_clean_exit_2(r, "does not exist")


def test_report_out_is_a_file(repo, db_url, tmp_path):
    f = tmp_path / "afile"
    f.write_text("keep")
    r = helix("report", "--figure", "5", "--db", db_url, "--out", f)
    assert_clean_exit_2(r, "is not a folder")
    assert f.read_text() == "keep"
    r = helix("report", "--figure", "5", "--db", db_url, "--out", "/proc/helix-test-dir")
    assert_clean_exit_2(r, "cannot create the folder")


def test_report_missing_goes_to_stderr(repo, db_url, tmp_path):
    r = helix("report", "--figure", "5", "--db", db_url, "--out", tmp_path / "o")
    assert r.exit_code == 1, r.output
    assert "MISSING:" in r.stderr and "MISSING" not in r.stdout, (r.stdout, r.stderr)


# ------------------------------------------------------------ the one handler
def test_any_user_error_is_exit_2_without_traceback(write_exp, monkeypatch):
    """A UserError raised anywhere below a command is shown by the app's one handler."""
    from helix_cli.protocols import build

    def boom(exp):
        raise UserError("protocol.omegas = [1, 2]: something the user can fix")
    monkeypatch.setattr(build, "build_experiment", boom)
    r = helix("validate", write_exp())
    assert_clean_exit_2(r, "error: protocol.omegas = [1, 2]: something the user can fix")
    assert r.stderr.count("\n") == 1, r.stderr


def test_config_error_message_is_unchanged(write_exp):
    r = helix("validate", write_exp(BASE_YAML.replace("viscosity: 2.7", "viscosity: -1")))
    assert_clean_exit_2(r)
    lines = r.stderr.splitlines()
    assert lines[0].endswith("exp.yaml: 1 error; nothing was run or written"), lines
    assert lines[1].endswith("exp.yaml:10: error: fluid.viscosity = -1 (allowed: greater "
                             "than 0)"), lines
    assert issubclass(ConfigError, UserError) and issubclass(ScaleError, UserError)


def test_runtime_errors_keep_exit_1(tmp_path, monkeypatch):
    """A database that exists but cannot be opened is not bad input: exit 1, one line."""
    bad = tmp_path / "not-a-db.sqlite"
    bad.write_bytes(b"this is not a database file" * 100)
    r = helix("runs", "--db", bad)
    assert r.exit_code == 1 and "cannot open database" in r.stderr, r.output
    assert "Traceback" not in r.output and r.stderr.count("\n") == 1, r.stderr


# ---------------------------------------------------------- the repo's files
@pytest.mark.parametrize("path", sorted(EXPERIMENTS_DIR.rglob("*.yaml")),
                         ids=lambda p: str(p.relative_to(EXPERIMENTS_DIR)))
def test_every_experiment_file_passes_the_strict_checks(path):
    """experiments/**/*.yaml: valid with strict types, within the limits of `helix run`."""
    checked = limits.check_file(path, strict_limits=True)
    assert checked.limit_warnings == [], [w.format() for w in checked.limit_warnings]
    assert len(checked.experiment.points) == checked.n_points >= 1


@pytest.mark.parametrize("args,needle", [
    (("runs", "--limit", "99999999999999999999999"), "--limit"),
    (("runs", "--limit", "0"), "--limit"),
    (("report", "--figure", "6", "--reference", "abc"), "--reference 'abc'"),
    (("report", "--figure", "6", "--reference", "nan"), "--reference 'nan'"),
])
def test_bad_options(repo, db_url, tmp_path, args, needle):
    r = helix(*args, "--db", db_url, *(("--out", tmp_path / "o") if args[0] == "report"
                                        else ()))
    assert_clean_exit_2(r, needle)
