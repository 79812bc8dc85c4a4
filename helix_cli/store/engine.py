"""Database URL resolution and engine creation.

URL precedence: explicit `--db` > environment `HELIX_DB` > `sqlite:///db/helix.sqlite`
(relative to the current directory). A bare file path (no '://') means a SQLite file;
`postgresql://` means `postgresql+psycopg://` (the `postgres` extra installs psycopg 3).
SQLite connections get `journal_mode=WAL`, `foreign_keys=ON` and a busy timeout from a
connect event listener; the parent folder of a SQLite file is created if missing.

Opening a database brings its schema to the newest Alembic revision
(helix_cli.store.migrations): a fresh database is created (if `create`), one written by an
older helix is upgraded with a line on stderr, one written by a newer helix is refused
(DatabaseTooNew, exit 2 in the CLI).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from sqlalchemy import URL, Engine, create_engine, event
from sqlalchemy.engine import make_url

from helix_cli.store.errors import DatabaseTooNew, DriverMissing, StoreError  # noqa: F401

DEFAULT_URL = "sqlite:///db/helix.sqlite"
ENV_VAR = "HELIX_DB"
BUSY_TIMEOUT_MS = 30_000
DRIVER_HINTS = {"psycopg": "helix-sim[postgres]", "psycopg2": "helix-sim[postgres]"}


def resolve_url(db: str | None = None) -> str:
    """--db > $HELIX_DB > the default. Bare paths become sqlite:/// URLs."""
    url = db or os.environ.get(ENV_VAR) or DEFAULT_URL
    if "://" not in url:
        url = "sqlite:///" + url
    return url


def engine_url(url: str) -> URL:
    """The SQLAlchemy URL helix connects with: plain `postgresql` gets the psycopg driver."""
    u = make_url(url)
    if u.drivername == "postgresql":
        u = u.set(drivername="postgresql+psycopg")
    return u


def sqlite_path(url: str) -> Path | None:
    """The file of a SQLite URL, or None (other backends, in-memory)."""
    u = make_url(url)
    if not u.drivername.startswith("sqlite"):
        return None
    if not u.database or u.database == ":memory:" or u.database.startswith("file:"):
        return None
    return Path(u.database)


def sqlite_pragmas(dbapi_conn, _record) -> None:
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute(f"PRAGMA busy_timeout={BUSY_TIMEOUT_MS}")
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.close()


_sqlite_pragmas = sqlite_pragmas   # the former name


def _create(u: URL, shown: str, **kwargs) -> Engine:
    try:
        return create_engine(u, **kwargs)
    except ModuleNotFoundError as exc:
        mod = (exc.name or "").split(".")[0]
        hint = DRIVER_HINTS.get(mod)
        how = f"pip install {hint}" if hint else f"pip install {mod}"
        raise DriverMissing(f"database {shown}: its driver '{mod}' is not installed; "
                            f"install it with: {how}") from None


def make_engine(db: str | None = None, create: bool = True) -> Engine:
    """Engine for the resolved URL, its schema at the newest revision.

    create=True: a fresh database is created (and the SQLite folder). create=False (read
    commands): nothing is created, but a database of an older helix is upgraded all the
    same, with a line on stderr (docs/database.md, "Schema versions"). Raises
    DatabaseTooNew, NotAHelixDatabase or DriverMissing (all StoreError)."""
    url = resolve_url(db)
    u = engine_url(url)
    shown = u.render_as_string(hide_password=True)
    path = sqlite_path(url)
    kwargs = {}
    if path is not None:
        if create:
            path.parent.mkdir(parents=True, exist_ok=True)
        kwargs["connect_args"] = {"timeout": BUSY_TIMEOUT_MS / 1000.0}
    engine = _create(u, shown, **kwargs)
    if engine.dialect.name == "sqlite":
        event.listen(engine, "connect", sqlite_pragmas)
    try:
        _upgrade_retrying(engine, shown, create)
    except BaseException:
        engine.dispose()
        raise
    return engine


LOCK_RETRIES = 8


def _upgrade_retrying(engine: Engine, shown: str, create: bool) -> None:
    """migrations.upgrade, repeated (at most LOCK_RETRIES times, 0.1 s then doubling) when
    SQLite answers "database is locked" at once: it does so without waiting for its busy
    timeout where waiting could deadlock (a connection holding a read lock that needs a
    write lock while another holds one), which concurrent `helix run`s opening a fresh file
    can meet (seen once in CI: test_concurrent_runs_compute_every_point_once, 3 processes).
    The upgrade is one transaction under BEGIN IMMEDIATE, so a repeat is safe."""
    from sqlalchemy.exc import OperationalError

    from helix_cli.store.migrations import upgrade
    delay = 0.1
    for attempt in range(LOCK_RETRIES + 1):
        try:
            upgrade(engine, url=shown, create=create)
            return
        except OperationalError as exc:
            if engine.dialect.name != "sqlite" or "database is locked" not in str(exc) \
                    or attempt == LOCK_RETRIES:
                raise
        engine.dispose()                  # drop connections that saw the failed attempt
        time.sleep(delay)
        delay *= 2.0
