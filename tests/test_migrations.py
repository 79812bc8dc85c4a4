"""Schema migrations (Alembic, helix_cli/store/migrations): a fresh database equals the
models; revisions 0001/0002 reproduce the schema helix wrote before Alembic; databases
written by the old code (tests/data/) are upgraded and keep their rows; a newer database is
refused; concurrent first use works; a missing driver says how to install it."""

from __future__ import annotations

import logging
import os
import shutil
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import MetaData, Table, create_engine, inspect, select, text
from typer.testing import CliRunner

from conftest import REPO_ROOT, TESTS_DIR
from helix_cli.cli import app
from helix_cli.store.engine import make_engine, sqlite_path
from helix_cli.store.errors import DatabaseTooNew, DriverMissing, NotAHelixDatabase
from helix_cli.store.migrations import (VERSION_TABLE, alembic_config, code_head,
                                        head_revision, schema_state)
from helix_cli.store.models import SCHEMA_VERSION, Base
from helix_cli.store.repository import Repository

DATA = TESTS_DIR / "data"
V1, V2 = DATA / "schema_v1.sqlite", DATA / "schema_v2_duplicates.sqlite"
TABLES = ("experiments", "runs", "samples", "snapshots", "run_results", "group_results",
          "helix_meta")


def helix(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def meta_version(engine) -> str:
    with engine.connect() as c:
        return c.execute(text("SELECT value FROM helix_meta WHERE \"key\" = 'schema_version'")
                         ).scalar()


def schema_diff(conn) -> list:
    """Differences between the database and models.py, as Alembic's autogenerate sees them."""
    return compare_metadata(MigrationContext.configure(
        conn, opts={"compare_type": True, "version_table": VERSION_TABLE}), Base.metadata)


def test_head_is_the_models_schema_version():
    assert head_revision() == f"{SCHEMA_VERSION:04d}", (head_revision(), SCHEMA_VERSION)
    assert code_head() == head_revision(), (code_head(), head_revision())


def test_a_database_at_head_is_opened_without_importing_alembic(tmp_path):
    """The fast path of upgrade: opening a database already at the head revision reads its
    state and returns, without importing Alembic (a fresh process; ~0.2 s per command)."""
    db = tmp_path / "h.sqlite"
    make_engine(str(db)).dispose()
    code = ("import sys; from helix_cli.store.engine import make_engine; "
            f"make_engine({str(db)!r}).dispose(); "
            "print(sorted(m for m in sys.modules if m == 'alembic' or m.startswith('alembic.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)), check=True).stdout
    assert out.strip() == "[]", f"alembic modules imported opening a database at head: {out}"


def test_fresh_database_is_the_models_schema(db_url):
    """Running 0001..head on an empty database gives exactly the ORM models' tables,
    columns, types, indexes and constraints (Alembic's autogenerate finds no difference)."""
    engine = make_engine(db_url)
    with engine.connect() as c:
        diff = schema_diff(c)
        state = schema_state(c)
    assert diff == [], f"migrated schema differs from models.py: {diff}"
    assert state.revision == head_revision() and meta_version(engine) == str(SCHEMA_VERSION)
    uniques = {i["name"]: (i["column_names"], i["unique"])
               for t in ("samples", "snapshots") for i in inspect(engine).get_indexes(t)}
    assert uniques["uq_samples_run_step"] == (["run_id", "step"], True), uniques
    assert uniques["uq_snapshots_run_step"] == (["run_id", "step"], True), uniques
    engine.dispose()


def _sqlite_ddl(path: Path) -> dict[str, str]:
    con = sqlite3.connect(path)
    rows = con.execute("SELECT name, sql FROM sqlite_master WHERE sql IS NOT NULL AND name "
                       f"NOT IN ('sqlite_sequence', '{VERSION_TABLE}')").fetchall()
    con.close()
    return {n: " ".join(s.split()) for n, s in rows}


@pytest.mark.parametrize("revision, old", [("0001", V1), ("0002", V2)])
def test_revisions_reproduce_the_schema_the_old_code_wrote(tmp_path, revision, old):
    """The DDL of 0001 (0001+0002) is, statement for statement, what helix at 1fce779
    (f00332d) created with create_all (SQLite keeps the CREATE text)."""
    path = tmp_path / "m.sqlite"
    eng = create_engine(f"sqlite:///{path}")
    with eng.begin() as c:
        command.upgrade(alembic_config(connection=c), revision)
    eng.dispose()
    got, want = _sqlite_ddl(path), _sqlite_ddl(old)
    assert set(got) == set(want), (sorted(got), sorted(want))
    for name in want:
        assert got[name] == want[name], f"{name}:\n migrated {got[name]}\n old code {want[name]}"
    con = sqlite3.connect(path)
    assert con.execute("SELECT value FROM helix_meta").fetchall() == [(str(int(revision)),)]
    con.close()


def _counts(con) -> dict:
    names = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    return {t: con.execute(f"SELECT count(*) FROM {t}").fetchone()[0] for t in TABLES
            if t in names}


@pytest.mark.parametrize("fixture", [V1, V2], ids=["v1", "v2-duplicates"])
def test_old_database_is_upgraded_and_keeps_its_rows(tmp_path, fixture, caplog):
    path = tmp_path / fixture.name
    shutil.copy(fixture, path)
    con = sqlite3.connect(path)
    before = _counts(con)
    old_version = con.execute("SELECT value FROM helix_meta").fetchone()[0]
    samples_before = con.execute("SELECT * FROM samples WHERE id IN (SELECT min(id) FROM "
                                 "samples GROUP BY run_id, step) ORDER BY id").fetchall()
    runs_before = con.execute("SELECT id, run_key, status, params FROM runs ORDER BY id"
                              ).fetchall()
    n_dup = before["samples"] - len(samples_before)
    con.close()
    assert old_version == {"schema_v1.sqlite": "1"}.get(fixture.name, "2")
    assert (n_dup > 0) == (fixture == V2), f"{fixture.name}: {n_dup} duplicate samples"

    with caplog.at_level(logging.WARNING, logger="helix_cli.store.migrations"):
        engine = make_engine(f"sqlite:///{path}")
    log = caplog.text
    assert f"from version {old_version} to {SCHEMA_VERSION}" in log, log
    if n_dup:
        assert f"deleted {n_dup} duplicate samples row(s)" in log, log
        assert "duplicate snapshots" in log, log
    else:
        assert "duplicate" not in log, log
    assert meta_version(engine) == str(SCHEMA_VERSION)
    engine.dispose()

    con = sqlite3.connect(path)
    after = _counts(con)
    assert con.execute(f"SELECT version_num FROM {VERSION_TABLE}").fetchall() == [
        (head_revision(),)]
    rows = con.execute("SELECT * FROM samples ORDER BY id").fetchall()
    n_old = len(samples_before[0])
    assert [r[:n_old] for r in rows] == samples_before, \
        "the samples kept are the first written, unchanged"
    assert all(v is None for r in rows for v in r[n_old:]), \
        "columns added after the fixture's version (e.g. 0004's contact observables) are NULL"
    assert con.execute("SELECT id, run_key, status, params FROM runs ORDER BY id"
                       ).fetchall() == runs_before
    assert con.execute("SELECT count(*) FROM (SELECT run_id, step FROM snapshots GROUP BY "
                       "run_id, step HAVING count(*) > 1)").fetchone()[0] == 0
    n_samples = con.execute("SELECT r.id, r.n_samples, (SELECT count(*) FROM samples s WHERE "
                            "s.run_id = r.id) FROM runs r").fetchall()
    con.close()
    assert all(n == m for _, n, m in n_samples), f"runs.n_samples recounted: {n_samples}"
    for t in ("experiments", "runs", "run_results"):
        assert after[t] == before[t], (t, after[t], before[t])
    assert after["samples"] == before["samples"] - n_dup
    assert after["group_results"] == before.get("group_results", 0)

    # the upgraded file works as a current one: read, and a new run with provenance
    repo = Repository(make_engine(f"sqlite:///{path}"))
    run, _ = repo.find_run("2")
    assert run.provenance is None and len(repo.sample_rows(run.id)) == 21
    rid = repo.create_run(run.experiment_id, "f" * 64, {}, {}, {}, 9, 0)
    assert repo.find_run(str(rid))[0].provenance["pid"] == os.getpid()
    repo.engine.dispose()


def test_read_command_upgrades_an_old_database_and_says_so(tmp_path):
    """Documented choice (docs/database.md): a read command upgrades, with a line on
    stderr; the second time there is nothing to say."""
    path = tmp_path / "old.sqlite"
    shutil.copy(V2, path)
    r = subprocess.run([sys.executable, "-m", "helix_cli", "runs", "--db", str(path)],
                       capture_output=True, text=True, cwd=tmp_path,
                       env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)))
    assert r.returncode == 0, r.stderr
    assert "upgrading the schema of database" in r.stderr and f"from version 2 to {SCHEMA_VERSION}" in r.stderr
    assert "deleted 21 duplicate samples row(s)" in r.stderr, r.stderr
    assert "upgrading" not in r.stdout and "fixture-v2" in r.stdout, r.stdout
    r = helix("show", "2", "--db", path)
    assert r.exit_code == 0 and "upgrading" not in r.stderr, r.stderr
    assert "provenance: not recorded" in r.stdout, r.stdout


def _set_newer(engine, legacy: str | None, revision: str | None) -> None:
    with engine.begin() as c:
        if legacy is not None:
            c.execute(text("UPDATE helix_meta SET value = :v WHERE \"key\" = 'schema_version'"),
                      {"v": legacy})
        if revision is not None:
            c.execute(text(f"UPDATE {VERSION_TABLE} SET version_num = :v"), {"v": revision})


@pytest.mark.parametrize("legacy, revision, found", [("99", None, "version 99"),
                                                     (None, "0099", "revision 0099")])
def test_newer_database_is_refused_and_left_alone(db_url, legacy, revision, found):
    engine = make_engine(db_url)
    _set_newer(engine, legacy, revision)
    engine.dispose()
    with pytest.raises(DatabaseTooNew) as info:
        make_engine(db_url)
    msg = str(info.value)
    assert found in msg and f"version {SCHEMA_VERSION}, revision {head_revision()}" in msg, msg
    for cmd in (("runs",), ("show", "1"), ("export", "1"), ("groups",)):
        r = helix(*cmd, "--db", db_url)
        assert r.exit_code == 2, (cmd, r.exit_code, r.output)
        err = " ".join(r.stderr.split())
        assert found in err and "newer than this helix" in err, r.stderr
        assert "Traceback" not in r.output, r.output
    engine = create_engine(db_url)
    with engine.connect() as c:
        state = schema_state(c)
    engine.dispose()
    assert (state.legacy_version, state.revision) == (legacy or str(SCHEMA_VERSION),
                                                      revision or head_revision()), \
        "nothing written"


def test_old_marker_above_head_without_alembic_table_is_refused(sqlite_url):
    """A database of a future helix that still writes only helix_meta."""
    engine = make_engine(sqlite_url)
    with engine.begin() as c:
        c.execute(text(f"DROP TABLE {VERSION_TABLE}"))
        c.execute(text(f"UPDATE helix_meta SET value = '{SCHEMA_VERSION + 1}'"))
    engine.dispose()
    with pytest.raises(DatabaseTooNew, match=f"version {SCHEMA_VERSION + 1}"):
        make_engine(sqlite_url)


def test_helix_tables_without_any_version_are_refused(sqlite_url):
    engine = create_engine(sqlite_url)
    with engine.begin() as c:
        c.execute(text("CREATE TABLE runs (id INTEGER PRIMARY KEY)"))
    engine.dispose()
    with pytest.raises(NotAHelixDatabase, match="no schema version"):
        make_engine(sqlite_url)
    r = helix("runs", "--db", sqlite_url)
    assert r.exit_code == 2 and "no schema version" in r.stderr, r.output


def test_read_of_a_fresh_database_creates_nothing(postgres_url):
    """create=False (how helix_cli.report.data opens) does not create the schema."""
    engine = make_engine(postgres_url, create=False)
    assert inspect(engine).get_table_names() == []
    engine.dispose()


def test_in_memory_sqlite_gets_the_schema():
    engine = make_engine("sqlite://")
    with engine.connect() as c:
        assert schema_diff(c) == [] and schema_state(c).revision == head_revision()
    engine.dispose()


def test_downgrade_to_base_and_up_again(db_url):
    engine = make_engine(db_url)
    with engine.begin() as c:
        command.downgrade(alembic_config(connection=c), "base")
    assert set(inspect(engine).get_table_names()) <= {VERSION_TABLE}
    engine.dispose()
    engine = make_engine(db_url)
    assert meta_version(engine) == str(SCHEMA_VERSION)
    engine.dispose()


OPEN_AT = """
import sys, time
from pathlib import Path
from helix_cli.store.engine import make_engine
from helix_cli.store.migrations import head_revision
url, ready, go = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
head_revision()                       # Alembic imported and the scripts read before the start
ready.touch()
while not go.exists():
    time.sleep(0.001)
make_engine(url).dispose()
print("opened")
"""


def test_concurrent_first_use_of_a_fresh_database(db_url, tmp_path, n=3):
    """n processes open the same empty database at the same instant (released together
    once all have imported helix): all succeed, the schema is made once (one revision row,
    one schema_version row, tables equal to the models)."""
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    go = tmp_path / "go"
    ready = [tmp_path / f"ready{i}" for i in range(n)]
    procs = [subprocess.Popen([sys.executable, "-c", OPEN_AT, db_url, str(ready[i]), str(go)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env, cwd=tmp_path) for i in range(n)]
    deadline = time.time() + 120
    while not all(r.exists() for r in ready) and time.time() < deadline:
        time.sleep(0.01)
    go.touch()
    outs = [p.communicate(timeout=120) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err[-3000:]
    assert [o.strip() for o, _ in outs] == ["opened"] * n, outs
    engine = make_engine(db_url)
    with engine.connect() as c:
        assert c.execute(text(f"SELECT count(*) FROM {VERSION_TABLE}")).scalar() == 1
        assert c.execute(text("SELECT count(*) FROM helix_meta")).scalar() == 1
        assert schema_diff(c) == []
    engine.dispose()


def test_missing_postgres_driver_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "psycopg", None)    # import psycopg fails
    url = "postgresql://someone@127.0.0.1:1/helix"
    with pytest.raises(DriverMissing) as info:
        make_engine(url)
    assert "pip install helix-sim[postgres]" in str(info.value), str(info.value)
    r = helix("runs", "--db", url)
    assert r.exit_code == 2, r.output
    assert r.stderr.count("pip install helix-sim[postgres]") == 1, r.stderr
    assert "Traceback" not in r.output


# ------------------------------------------------------------------ PostgreSQL, old data
def _copy_rows(src_path: Path, dst_engine) -> None:
    """Copy every row of a SQLite fixture into a PostgreSQL database at the same schema
    (what the old code would have written there), and set the id sequences after them."""
    src = create_engine(f"sqlite:///{src_path}")
    with src.connect() as s, dst_engine.begin() as d:
        for name in ("experiments", "runs", "samples", "snapshots", "run_results",
                     "group_results"):
            if not inspect(s).has_table(name):
                continue
            st = Table(name, MetaData(), autoload_with=s)
            dt = Table(name, MetaData(), autoload_with=d)
            rows = [dict(r._mapping) for r in s.execute(select(st))]
            if rows:
                d.execute(dt.insert(), rows)
            if "id" in dt.c:
                d.execute(text(f"SELECT setval(pg_get_serial_sequence('{name}', 'id'), "
                               f"(SELECT coalesce(max(id), 0) + 1 FROM {name}), false)"))
    src.dispose()


@pytest.mark.postgres
@pytest.mark.parametrize("fixture, revision", [(V1, "0001"), (V2, "0002")],
                         ids=["v1", "v2-duplicates"])
def test_old_postgres_database_is_upgraded_and_keeps_its_rows(postgres_url, fixture,
                                                              revision, caplog):
    """A PostgreSQL database as helix before Alembic left it (schema 1 or 2, no revision
    table; rows of the fixture) is stamped, upgraded, deduplicated."""
    engine = create_engine(postgres_url)
    with engine.begin() as c:
        command.upgrade(alembic_config(connection=c), revision)
        c.execute(text(f"DROP TABLE {VERSION_TABLE}"))
    _copy_rows(fixture, engine)
    with engine.connect() as c:
        before = {t: c.execute(text(f"SELECT count(*) FROM {t}")).scalar()
                  for t in ("runs", "samples", "snapshots")}
        distinct = c.execute(text("SELECT count(*) FROM (SELECT DISTINCT run_id, step FROM "
                                  "samples) d")).scalar()
    engine.dispose()
    with caplog.at_level(logging.WARNING, logger="helix_cli.store.migrations"):
        engine = make_engine(postgres_url)
    assert f"from version {int(revision)} to {SCHEMA_VERSION}" in caplog.text, caplog.text
    repo = Repository(engine)
    with engine.connect() as c:
        after = {t: c.execute(text(f"SELECT count(*) FROM {t}")).scalar()
                 for t in ("runs", "samples", "snapshots")}
    assert after["runs"] == before["runs"] and after["samples"] == distinct, (before, after)
    assert (after["samples"] < before["samples"]) == (fixture == V2), (before, after)
    assert len(repo.sample_rows(2)) == 21
    rid = repo.create_run(repo.find_run("1")[0].experiment_id, "e" * 64, {}, {}, {}, 5, 0)
    assert rid == before["runs"] + 1, "id sequence continues after the old rows"
    engine.dispose()
