"""Database URL resolution, SQLite pragmas, tables and columns, snapshot arrays, unique
(run_id, step), provenance. `db_url` tests run on SQLite and PostgreSQL (tests/conftest.py)."""

from __future__ import annotations

import io
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import inspect, text
from sqlalchemy.exc import IntegrityError

from conftest import FAKE_OBJ
from helix_cli.scales import Scales
from helix_cli.simulation import Sample, Snapshot
from helix_cli.store.engine import DEFAULT_URL, make_engine, resolve_url, sqlite_path
from helix_cli.store.repository import Repository, sample_row, snapshot_row


def test_url_precedence(monkeypatch):
    monkeypatch.delenv("HELIX_DB", raising=False)
    assert resolve_url(None) == DEFAULT_URL == "sqlite:///db/helix.sqlite"
    monkeypatch.setenv("HELIX_DB", "sqlite:///env.sqlite")
    assert resolve_url(None) == "sqlite:///env.sqlite"
    assert resolve_url("postgresql://u@h/db") == "postgresql://u@h/db"
    assert resolve_url("some/file.sqlite") == "sqlite:///some/file.sqlite"


def test_default_db_is_created_under_cwd(tmp_path, monkeypatch):
    monkeypatch.delenv("HELIX_DB", raising=False)
    monkeypatch.chdir(tmp_path)
    engine = make_engine(None)
    engine.dispose()
    assert (tmp_path / "db" / "helix.sqlite").is_file()
    assert sqlite_path(DEFAULT_URL).as_posix() == "db/helix.sqlite"


def test_sqlite_pragmas(sqlite_url):
    engine = make_engine(sqlite_url)
    with engine.connect() as c:
        assert c.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert c.execute(text("PRAGMA foreign_keys")).scalar() == 1
        assert c.execute(text("PRAGMA busy_timeout")).scalar() == 30000
    engine.dispose()


ISSUE_COLUMNS = {
    "experiments": {"id", "name", "config", "created_at", "helix_version", "git_commit"},
    "runs": {"id", "experiment_id", "run_key", "params", "omega", "omega_bar",
             "wall_distance_ratio", "pitch_ratio", "radius_ratio", "status", "started_at",
             "finished_at", "wall_seconds", "n_steps", "message", "host", "pid"},
    "samples": {"run_id", "step", "t", "t_bar", "omega", "h_bar", "f_p", "f_p_bar", "torque",
                "stretch_strain", "bend_strain", "twist_strain", "inversion_error"},
    "snapshots": {"run_id", "t", "positions", "theta", "fluid_force"},
    "run_results": {"run_id", "buckled", "tau", "f_p_mean", "f_p_std", "h_bar_mean",
                    "h_bar_std", "f_p_max"},
}


def test_tables_have_the_issue_columns(db_url):
    engine = make_engine(db_url)
    insp = inspect(engine)
    for table, cols in ISSUE_COLUMNS.items():
        have = {c["name"] for c in insp.get_columns(table)}
        assert cols <= have, f"{table} lacks {cols - have}"
    idx = {tuple(i["column_names"]) for i in insp.get_indexes("samples")}
    assert ("run_id", "t") in idx, f"samples indexes {idx}"
    engine.dispose()


def _experiment_and_run(repo):
    eid, action = repo.upsert_experiment("e", None, {"a": 1}, [], None, "0", None)
    assert action == "created"
    rid = repo.create_run(eid, "k" * 64, {"p": 1}, {}, {"omega": 1.0}, 0, 0)
    return eid, rid


def test_foreign_keys_are_enforced(repo):
    with pytest.raises(IntegrityError):
        repo.add_samples(999, [{"step": 0, "t": 0.0, "t_bar": 0.0}])


def test_experiment_upsert_reports_changes(repo):
    eid, _ = _experiment_and_run(repo)
    assert repo.upsert_experiment("e", None, {"a": 1}, [], None, "0", None) == (eid, "unchanged")
    assert repo.upsert_experiment("e", None, {"a": 2}, [], None, "0", None) == (eid, "updated")


def test_samples_and_snapshots_round_trip(repo, db_url):
    _, rid = _experiment_and_run(repo)
    sc = Scales(EI=2.0, axial_length=0.5, viscosity=3.0)   # T = 3 * 0.0625 / 2 = 0.09375 s
    s = Sample(step=7, t=0.1875, omega=2.0, h=0.4, h_bar=1.01, f_p=1e-4, torque=2e-6,
               stretch_strain=1e-5, bend_strain=0.03, twist_strain=0.02,
               inversion_error=1e-3, f_r=3e-5)
    repo.add_samples(rid, [sample_row(s, sc)])
    (row,) = repo.sample_rows(rid)
    assert row["t_bar"] == pytest.approx(2.0, rel=1e-14), "t / (mu l^4 / EI)"
    assert row["f_p_bar"] == pytest.approx(1e-4 * 0.25 / 2.0, rel=1e-14), "F l^2 / EI"
    assert row["omega_bar"] == pytest.approx(2.0 * 0.09375, rel=1e-14)
    rng = np.random.default_rng(0)
    pos, th, ff = rng.normal(size=(6, 3)), rng.normal(size=5), rng.normal(size=(6, 3))
    repo.add_snapshots(rid, [snapshot_row(Snapshot(step=7, t=0.1875, positions=pos, theta=th,
                                                   fluid_force=ff), sc)])
    # Independent decode, as docs/database.md tells users: plain SQL + numpy.load
    # (sqlite3 on SQLite, the same bytes through SQLAlchemy on PostgreSQL).
    query = "SELECT positions, theta, fluid_force, n_nodes FROM snapshots WHERE run_id = "
    if sqlite_path(db_url) is not None:
        con = sqlite3.connect(sqlite_path(db_url))
        blob_p, blob_t, blob_f, n = con.execute(query + "?", (rid,)).fetchone()
        con.close()
    else:
        with repo.engine.connect() as c:
            blob_p, blob_t, blob_f, n = c.execute(text(query + ":r"), {"r": rid}).one()
        blob_p, blob_t, blob_f = bytes(blob_p), bytes(blob_t), bytes(blob_f)
    assert n == 6
    np.testing.assert_array_equal(np.load(io.BytesIO(blob_p)), pos)
    np.testing.assert_array_equal(np.load(io.BytesIO(blob_t)), th)
    np.testing.assert_array_equal(np.load(io.BytesIO(blob_f)), ff)


def test_find_run_by_id_and_key_prefix(repo):
    from helix_cli.store.repository import RunNotFound
    eid, rid = _experiment_and_run(repo)
    rid2 = repo.create_run(eid, "ab" * 32, {}, {}, {}, 1, 0)
    assert repo.find_run(str(rid))[0].id == rid
    assert repo.find_run("abab")[0].id == rid2
    with pytest.raises(RunNotFound):
        repo.find_run("ffff")


def test_samples_and_snapshots_are_unique_per_run_and_step(repo):
    """Issue 11: the schema itself refuses a second row for the same (run_id, step)."""
    _, rid = _experiment_and_run(repo)
    repo.add_samples(rid, [{"step": 3, "t": 0.1, "t_bar": 0.2, "omega": 1.0, "omega_bar": 1.0}])
    with pytest.raises(IntegrityError):
        repo.add_samples(rid, [{"step": 3, "t": 0.1, "t_bar": 0.2, "omega": 1.0,
                                "omega_bar": 1.0}])
    blob = b"\x93NUMPY"
    snap = {"step": 5, "t": 0.1, "t_bar": 0.2, "n_nodes": 2, "positions": blob, "theta": blob,
            "fluid_force": blob}
    repo.add_snapshots(rid, [snap])
    with pytest.raises(IntegrityError):
        repo.add_snapshots(rid, [snap])
    assert len(repo.sample_rows(rid)) == 1 and repo.count_snapshots(rid) == 1


def test_create_run_records_provenance(repo):
    import platform

    import numpy
    import sqlalchemy

    from helix_cli import __version__
    from helix_cli.store.provenance import git_state, provenance
    _, rid = _experiment_and_run(repo)
    run, _ = repo.find_run(str(rid))
    commit, dirty = git_state()
    assert run.helix_version == __version__, (run.helix_version, __version__)
    assert run.python_version == platform.python_version(), run.python_version
    assert run.git_commit == commit and run.git_dirty == dirty, (run.git_commit, commit)
    p = run.provenance
    assert p["packages"]["numpy"] == numpy.__version__, p["packages"]
    assert p["packages"]["sqlalchemy"] == sqlalchemy.__version__, p["packages"]
    assert set(p["packages"]) >= {"numpy", "scipy", "numba", "sqlalchemy"}, p["packages"]
    assert p["pid"] == provenance()["pid"] and p["host"] == provenance()["host"], p


def test_provenance_git_commit_of_this_checkout():
    """helix runs from a git checkout here (tests/ is in it): the commit is HEAD's."""
    import subprocess

    from helix_cli.store.provenance import git_state
    import helix_cli
    from conftest import REPO_ROOT
    if Path(helix_cli.__file__).resolve().parents[1] != REPO_ROOT:
        pytest.skip(f"helix_cli is imported from {helix_cli.__file__}, not from {REPO_ROOT}")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True,
                          text=True)
    commit, dirty = git_state()
    if head.returncode != 0:
        assert commit is None and dirty is None, (commit, dirty)
    else:
        assert commit == head.stdout.strip(), (commit, head.stdout)
        assert isinstance(dirty, bool), dirty


def test_show_prints_the_provenance_of_a_run(write_exp, db_url, fake_solver):
    from typer.testing import CliRunner

    from helix_cli import __version__
    from helix_cli.cli import app
    from helix_cli.store.provenance import provenance
    r = CliRunner().invoke(app, ["run", str(write_exp()), "--db", db_url], obj=FAKE_OBJ)
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(app, ["show", "1", "--db", db_url])
    assert r.exit_code == 0, r.output
    p = provenance()
    line = next(x for x in r.stdout.splitlines() if x.startswith("made by helix"))
    assert f"made by helix {__version__}  git {p['git_commit'] or '-'}" in line, line
    assert f"Python {p['python']}" in line and f"on {p['host']} pid {p['pid']}" in line, line
    pk = next(x for x in r.stdout.splitlines() if x.startswith("packages "))
    assert f"numpy {p['packages']['numpy']}" in pk and "numba " in pk, pk


def test_a_locked_sqlite_at_open_is_retried(tmp_path, monkeypatch):
    """SQLite's immediate "database is locked" (no busy wait where it could deadlock) while
    the schema is created: make_engine repeats the upgrade instead of failing the command;
    other errors, and a lock that persists, still raise."""
    import sqlalchemy.exc as sa_exc

    from helix_cli.store import engine as eng_mod
    from helix_cli.store import migrations

    real = migrations.upgrade
    calls = []

    def flaky(engine, url=None, create=True):
        calls.append(1)
        if len(calls) == 1:
            raise sa_exc.OperationalError("PRAGMA journal_mode=WAL", {},
                                          Exception("database is locked"))
        return real(engine, url=url, create=create)

    monkeypatch.setattr(migrations, "upgrade", flaky)
    monkeypatch.setattr(eng_mod.time, "sleep", lambda s: None)
    e = eng_mod.make_engine(f"sqlite:///{tmp_path / 'a.sqlite'}")
    assert len(calls) == 2, f"{len(calls)} upgrade attempts, want 2 (one retry)"
    e.dispose()

    def locked(engine, url=None, create=True):
        raise sa_exc.OperationalError("BEGIN IMMEDIATE", {}, Exception("database is locked"))

    monkeypatch.setattr(migrations, "upgrade", locked)
    with pytest.raises(sa_exc.OperationalError, match="locked"):
        eng_mod.make_engine(f"sqlite:///{tmp_path / 'b.sqlite'}")

    def other(engine, url=None, create=True):
        calls.append(1)
        raise sa_exc.OperationalError("SELECT", {}, Exception("disk I/O error"))

    calls.clear()
    monkeypatch.setattr(migrations, "upgrade", other)
    with pytest.raises(sa_exc.OperationalError, match="disk I/O"):
        eng_mod.make_engine(f"sqlite:///{tmp_path / 'c.sqlite'}")
    assert len(calls) == 1, "an error other than a lock was retried"
