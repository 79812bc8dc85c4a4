"""Database URL resolution and engine creation.

URL precedence: explicit `--db` > environment `HELIX_DB` > `sqlite:///db/helix.sqlite`
(relative to the current directory). A bare file path (no '://') means a SQLite file.
SQLite connections get `journal_mode=WAL`, `foreign_keys=ON` and a busy timeout from a
connect event listener; the parent folder of a SQLite file is created if missing.
"""

from __future__ import annotations

import os
from pathlib import Path

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url

from helix_cli.store.models import SCHEMA_VERSION, Base, Meta

DEFAULT_URL = "sqlite:///db/helix.sqlite"
ENV_VAR = "HELIX_DB"
BUSY_TIMEOUT_MS = 30_000


def resolve_url(db: str | None = None) -> str:
    """--db > $HELIX_DB > the default. Bare paths become sqlite:/// URLs."""
    url = db or os.environ.get(ENV_VAR) or DEFAULT_URL
    if "://" not in url:
        url = "sqlite:///" + url
    return url


def sqlite_path(url: str) -> Path | None:
    """The file of a SQLite URL, or None (other backends, in-memory)."""
    u = make_url(url)
    if not u.drivername.startswith("sqlite"):
        return None
    if not u.database or u.database == ":memory:" or u.database.startswith("file:"):
        return None
    return Path(u.database)


def _sqlite_pragmas(dbapi_conn, _record) -> None:
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute(f"PRAGMA busy_timeout={BUSY_TIMEOUT_MS}")
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.close()


def make_engine(db: str | None = None, create: bool = True) -> Engine:
    """Engine for the resolved URL; creates the tables (and the SQLite folder) if `create`."""
    url = resolve_url(db)
    path = sqlite_path(url)
    kwargs = {}
    if path is not None:
        if create:
            path.parent.mkdir(parents=True, exist_ok=True)
        kwargs["connect_args"] = {"timeout": BUSY_TIMEOUT_MS / 1000.0}
    engine = create_engine(url, **kwargs)
    if engine.dialect.name == "sqlite":
        event.listen(engine, "connect", _sqlite_pragmas)
    if create:
        Base.metadata.create_all(engine)
        with engine.begin() as conn:
            from sqlalchemy import select
            have = conn.execute(select(Meta.value).where(Meta.key == "schema_version")).first()
            if have is None:
                conn.execute(Meta.__table__.insert().values(key="schema_version",
                                                            value=str(SCHEMA_VERSION)))
            elif int(have[0]) < SCHEMA_VERSION:
                # Versions so far only add tables, which create_all has just made.
                conn.execute(Meta.__table__.update().where(Meta.key == "schema_version")
                             .values(value=str(SCHEMA_VERSION)))
    return engine
