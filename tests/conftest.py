"""Shared fixtures: BLAS pinned to one thread, a temporary database, the fake solver."""

from __future__ import annotations

import contextlib
import os
import sys
import uuid
from pathlib import Path

import pytest

# Child processes (subprocess tests, spawned pool workers) inherit these.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

TESTS_DIR = Path(__file__).resolve().parent
REPO_ROOT = TESTS_DIR.parent
EXPERIMENTS_DIR = REPO_ROOT / "experiments"
if str(TESTS_DIR) not in sys.path:  # for `import helix_fake_solver` (also in spawned workers)
    sys.path.insert(0, str(TESTS_DIR))


@pytest.fixture(scope="session", autouse=True)
def _blas_one_thread():
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1):
        yield


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """`@pytest.mark.ci_variants("sqlite-workers2", ...)`: of a parametrized test, only the
    listed variants run by default; the others are marked `slow` (same code path on another
    backend or worker count; `pytest -m slow` runs them)."""
    for item in items:
        keep = item.get_closest_marker("ci_variants")
        callspec = getattr(item, "callspec", None)
        if keep is not None and callspec is not None and callspec.id not in keep.args:
            item.add_marker(pytest.mark.slow)


# ---------------------------------------------------------------- databases (dbinfra) ---
# `db_url` runs a test on SQLite and on PostgreSQL (marker `postgres`). The PostgreSQL server
# is the one of $HELIX_TEST_POSTGRES_URL (.ci/run starts one); without it the postgres
# params are skipped, except under CI (CI=true), where they fail. Each PostgreSQL test gets
# a database of its own, created for it and dropped after it.
PG_ENV = "HELIX_TEST_POSTGRES_URL"


def _postgres_server_url() -> str:
    url = os.environ.get(PG_ENV)
    if not url:
        msg = (f"${PG_ENV} is not set: no PostgreSQL server for the postgres tests "
               "(.ci/run starts one; see .ci/postgres.sh)")
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(msg + " -- under CI this is a failure", pytrace=False)
        pytest.skip(msg)
    try:
        import psycopg  # noqa: F401
    except ImportError:
        pytest.fail("psycopg is not installed (pip install -e '.[test]')", pytrace=False)
    return url


@contextlib.contextmanager
def fresh_postgres_database(prefix: str = "helix_test"):
    """Create an empty PostgreSQL database on the test server; yield its URL; drop it."""
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url
    server = make_url(_postgres_server_url())
    name = f"{prefix}_{uuid.uuid4().hex[:12]}"
    admin = create_engine(server, isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as c:
            c.execute(text(f'CREATE DATABASE "{name}"'))
        yield server.set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as c:
            c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@pytest.fixture
def sqlite_url(tmp_path, monkeypatch) -> str:
    """URL of a fresh SQLite file in tmp_path; $HELIX_DB is cleared."""
    monkeypatch.delenv("HELIX_DB", raising=False)
    return f"sqlite:///{tmp_path / 'helix.sqlite'}"


@pytest.fixture
def postgres_url(monkeypatch):
    """URL of a fresh, empty PostgreSQL database (dropped after the test)."""
    monkeypatch.delenv("HELIX_DB", raising=False)
    with fresh_postgres_database() as url:
        yield url


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)])
def db_url(request) -> str:
    """A fresh database URL: SQLite file, then PostgreSQL database ($HELIX_DB cleared)."""
    return request.getfixturevalue("sqlite_url" if request.param == "sqlite"
                                   else "postgres_url")
# ------------------------------------------------------------ end of databases (dbinfra) ---


@pytest.fixture
def repo(db_url):
    from helix_cli.store.engine import make_engine
    from helix_cli.store.repository import Repository
    engine = make_engine(db_url)
    yield Repository(engine)
    engine.dispose()


@pytest.fixture
def fake_solver():
    """The fake solver module (tests/helix_fake_solver.py): pass `fake_solver.simulate` as
    run_experiment(..., solver=...), or FAKE_OBJ as the CLI's obj."""
    import helix_fake_solver
    return helix_fake_solver


def _fake_obj() -> dict:
    import helix_fake_solver
    return {"solver": helix_fake_solver.simulate}


# The CLI app with the fake solver injected: CliRunner().invoke(app, args, obj=FAKE_OBJ).
FAKE_OBJ = _fake_obj()


# A small experiment for the fake solver: the paper's rod (Sec. II D), 20 nodes, 31 samples.
BASE_YAML = """\
name: tiny
rod:
  young_modulus: 1.255e6
  poisson_ratio: 0.5
  density: 1273
  cross_section_radius: 1.58e-3
  axial_length: 0.1464
  pitch_ratio: 0.236
  radius_ratio: 0.0542
fluid: {viscosity: 2.7, density: 1240, gravity: 9.81}
wall: {distance_ratio: 0.342}
protocol:
  kind: constant
  omega_bar: 341
  duration_bar: 0.3
numerics: {nodes: 20, dt: auto}
output: {sample_every_bar: 0.01, snapshot_every_bar: 0.1}
"""


@pytest.fixture
def write_exp(tmp_path):
    """write_exp(text=BASE_YAML, name='exp.yaml') -> Path of the written file."""
    def _write(text: str = BASE_YAML, name: str = "exp.yaml") -> Path:
        p = tmp_path / name
        p.write_text(text, encoding="utf-8")
        return p
    return _write
