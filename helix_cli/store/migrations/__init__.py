"""Schema migrations of the results database (Alembic), applied by
helix_cli.store.engine.make_engine when a database is opened.

The revisions are in versions/ (0001 the first schema, 0002 group_results, 0003 unique
(run_id, step) on samples/snapshots and per-run provenance). Alembic records the revision
in the table `helix_alembic_version`; helix_meta.schema_version keeps the same number for
plain-SQL readers. Databases written before Alembic (helix_meta.schema_version 1 or 2, no
revision table) are stamped at 0001 / 0002 and upgraded.

Python API (no alembic.ini; the Config is built in code):
    upgrade(engine, url=None, create=True) -> (from_version, to_version) | None
    schema_state(connection) -> SchemaState;  head_revision() -> '0006' (Alembic's scripts);
    code_head() -> the same from models.SCHEMA_VERSION (a database at it is opened without
    importing Alembic)
    alembic_config(url=None, connection=None) -> alembic.config.Config
        for alembic.command.* (upgrade, downgrade, stamp, history, revision --autogenerate)
and from the shell: `python -m helix_cli.store.migrations [--db URL] current|history|upgrade
head|revision --autogenerate -m MSG`.

Concurrency: the upgrade runs in one transaction holding a lock (SQLite: BEGIN IMMEDIATE,
PostgreSQL: pg_advisory_xact_lock), and the state is read again under the lock, so two
processes opening a fresh database at once create it once.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from pathlib import Path

from sqlalchemy import Connection, Engine, create_engine, event, inspect, text
from sqlalchemy.pool import NullPool

from helix_cli.store.errors import DatabaseTooNew, NotAHelixDatabase

VERSION_TABLE = "helix_alembic_version"
MIGRATIONS_DIR = Path(__file__).resolve().parent
HELIX_TABLES = ("experiments", "runs", "samples", "snapshots", "run_results", "helix_meta")
PG_LOCK_KEY = 0x68656C69786D6967 & 0x7FFFFFFFFFFFFFFF   # "helixmig", a signed bigint

log = logging.getLogger("helix_cli.store.migrations")


def alembic_config(url: str | None = None, connection: Connection | None = None):
    """An alembic Config for this package's migrations (script_location set in code)."""
    from alembic.config import Config
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    if url is not None:
        cfg.set_main_option("sqlalchemy.url", str(url).replace("%", "%%"))
    if connection is not None:
        cfg.attributes["connection"] = connection
    return cfg


@functools.lru_cache(maxsize=1)
def _script():
    from alembic.script import ScriptDirectory
    return ScriptDirectory.from_config(alembic_config())


def head_revision() -> str:
    """The newest revision of this code, e.g. '0003'."""
    return _script().get_current_head()


def known_revisions() -> set[str]:
    return {s.revision for s in _script().walk_revisions()}


def version_number(revision: str) -> int:
    """'0003' -> 3 (the schema_version of that revision)."""
    return int(revision)


@dataclasses.dataclass(frozen=True)
class SchemaState:
    """What a database holds: `revision` (Alembic, or None), `legacy_version`
    (helix_meta.schema_version as written, or None), `fresh` (no helix table at all)."""
    revision: str | None
    legacy_version: str | None
    fresh: bool
    tables: frozenset[str]


def schema_state(conn: Connection) -> SchemaState:
    tables = frozenset(inspect(conn).get_table_names())
    revision = legacy = None
    if VERSION_TABLE in tables:
        revs = [r[0] for r in conn.execute(text(f"SELECT version_num FROM {VERSION_TABLE}"))]
        revision = revs[0] if len(revs) == 1 else (",".join(sorted(revs)) or None)
    if "helix_meta" in tables:
        legacy = conn.execute(text(
            "SELECT value FROM helix_meta WHERE \"key\" = 'schema_version'")).scalar()
    return SchemaState(revision, legacy, not (tables & set(HELIX_TABLES)), tables)


def code_head() -> str:
    """The head revision this code writes, from models.SCHEMA_VERSION ('0006' for 6) without
    reading the scripts (tests/test_migrations.py checks it equals `head_revision()`)."""
    from helix_cli.store.models import SCHEMA_VERSION
    return f"{SCHEMA_VERSION:04d}"


def at_code_head(state: SchemaState) -> bool:
    """Whether the database is at this code's head revision with a schema_version that is no
    newer: nothing to do, decided without importing Alembic (~0.2 s of every command that opens
    a database; a fresh database, an older or a newer one take upgrade's full path)."""
    if state.revision != code_head():
        return False
    if state.legacy_version is None:
        return True
    try:
        return int(state.legacy_version) <= int(code_head())
    except ValueError:
        return False


def start_revision(state: SchemaState, url: str) -> str | None:
    """The revision the database is at (None = fresh), after checking it is not newer
    than the code. Raises DatabaseTooNew or NotAHelixDatabase."""
    head = head_revision()
    head_n = version_number(head)
    if state.legacy_version is not None:
        try:
            legacy_n = int(state.legacy_version)
        except ValueError:
            raise NotAHelixDatabase(
                f"database {url}: helix_meta.schema_version is {state.legacy_version!r}, "
                "not a number; helix cannot tell its schema. Nothing was written.") from None
        if legacy_n > head_n:
            raise DatabaseTooNew(url, f"version {legacy_n} (helix_meta.schema_version)",
                                 f"version {head_n}, revision {head}")
    if state.revision is not None:
        if state.revision not in known_revisions():
            found = f"revision {state.revision}"
            if state.legacy_version is not None:
                found += f", version {state.legacy_version}"
            raise DatabaseTooNew(url, found, f"version {head_n}, revision {head}")
        return state.revision
    if state.fresh:
        return None
    if state.legacy_version is None:
        raise NotAHelixDatabase(
            f"database {url} has helix tables ({', '.join(sorted(state.tables & set(HELIX_TABLES)))}) "
            "but no schema version (no helix_meta.schema_version, no "
            f"{VERSION_TABLE}); helix cannot tell its schema. Nothing was written.")
    legacy_rev = f"{int(state.legacy_version):04d}"
    if legacy_rev not in known_revisions():
        raise NotAHelixDatabase(f"database {url}: schema_version {state.legacy_version} "
                                "is not a schema helix ever wrote. Nothing was written.")
    return legacy_rev


def _locked_engine(engine: Engine) -> Engine:
    """An engine on the same database whose transactions take the migration lock."""
    db = engine.url.database or ""
    if engine.dialect.name != "sqlite" or db in ("", ":memory:") or "mode=memory" in db:
        return engine             # in-memory SQLite: one connection, no other process
    from helix_cli.store.engine import sqlite_pragmas
    eng = create_engine(engine.url, poolclass=NullPool,
                        connect_args={"timeout": 30.0, "isolation_level": None})

    @event.listens_for(eng, "connect")
    def _connect(dbapi_conn, record):
        sqlite_pragmas(dbapi_conn, record)

    @event.listens_for(eng, "begin")
    def _begin(conn):
        conn.exec_driver_sql("BEGIN IMMEDIATE")   # the write lock, before reading the state

    return eng


def upgrade(engine: Engine, url: str | None = None, create: bool = True
            ) -> tuple[int | None, int] | None:
    """Bring the database of `engine` to the head revision.

    A fresh database (no helix table) is created only if `create`. A database written
    before Alembic is stamped at its revision first. Returns (from_version, to_version) when
    something was done (from_version None = created), else None. Every upgrade of an
    existing database is logged (logger helix_cli.store.migrations, level WARNING, which
    reaches stderr when logging is not configured). Raises DatabaseTooNew /
    NotAHelixDatabase (nothing written)."""
    url = url or engine.url.render_as_string(hide_password=True)
    with engine.connect() as conn:                      # fast path, no lock
        state = schema_state(conn)
    if at_code_head(state):
        return None
    from alembic import command
    head = head_revision()
    start = start_revision(state, url)
    if start == head and state.revision == head:
        return None
    if start is None and not create:
        return None
    locked = _locked_engine(engine)
    try:
        with locked.begin() as conn:
            if conn.dialect.name == "postgresql":
                conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": PG_LOCK_KEY})
            state = schema_state(conn)                  # again, under the lock
            start = start_revision(state, url)
            if start == head and state.revision == head:
                return None
            if start is None and not create:
                return None
            if start is not None and start != head:
                log.warning("helix: upgrading the schema of database %s from version %d to "
                            "%d (Alembic revision %s -> %s)", url, version_number(start),
                            version_number(head), start, head)
            cfg = alembic_config(connection=conn)
            if start is not None and state.revision is None:
                command.stamp(cfg, start)               # written before Alembic
            command.upgrade(cfg, "head")
    finally:
        if locked is not engine:
            locked.dispose()
    return (None if start is None else version_number(start)), version_number(head)
