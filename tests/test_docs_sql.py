"""The SQL documented in docs/ (every statement of docs/queries/*.sql and every ```sql block
of docs/database.md) runs on SQLite and on PostgreSQL and gives the same rows on both.

Both databases get the same experiments through the fake solver (tests/helix_fake_solver.py),
named as the docs' examples ('fig5-representative', 'bt-demo' with a failing point, 'fig7'),
and stability points through the fake analysis (tests/helix_fake_stability.py,
'stability-fig7'), so that every statement returns rows."""

from __future__ import annotations

import decimal
import math
import re

import pytest
from sqlalchemy import text
from typer.testing import CliRunner

from conftest import BASE_YAML, REPO_ROOT, fresh_postgres_database
from helix_cli.cli import app
from helix_cli.store.engine import make_engine

DOCS = REPO_ROOT / "docs"
CONSTANT = ("kind: constant\n  omega_bar: 341\n  duration_bar: 0.3\n")
EXPERIMENTS = {
    "fig5-representative": BASE_YAML.replace("name: tiny", "name: fig5-representative")
    + "sweep:\n  wall.distance_ratio: [0.143, 0.273, null]\n  protocol.omega_bar: [300, 341]\n"
      "  numerics.coupling: [implicit, explicit]\n",
    "bt-demo": BASE_YAML.replace("name: tiny", "name: bt-demo")
    .replace("distance_ratio: 0.342", "distance_ratio: 0.2")
    .replace(CONSTANT, "kind: buckling_time\n  omega_bars: [340, 360, 400, 6000]\n"
                       "  duration_bar: 0.2\n"),
    "fig7": BASE_YAML.replace("name: tiny", "name: fig7")
    .replace(CONSTANT, "kind: buckling_time\n  omega_bars: [300, 320, 340, 350, 370, 400]\n"
                       "  duration_bar: 0.5\n")
    + "sweep:\n  wall.distance_ratio: [0.273, null]\n",
    "stability-fig7": BASE_YAML.replace("name: tiny", "name: stability-fig7")
    .replace(CONSTANT, "kind: stability\n  omega_bar_range: {min: 250, max: 450}\n")
    + "sweep:\n  wall.distance_ratio: [0.273, null]\n",
}


def documented_statements() -> list[tuple[str, str]]:
    """(where, statement) for every SQL statement in docs/queries/*.sql and database.md."""
    out = []
    for path in sorted((DOCS / "queries").glob("*.sql")):
        body = "\n".join(line for line in path.read_text().splitlines()
                         if not line.lstrip().startswith("--"))
        out += [(f"{path.name}#{i + 1}", s.strip()) for i, s in enumerate(body.split(";"))
                if s.strip()]
    md = (DOCS / "database.md").read_text()
    for i, block in enumerate(re.findall(r"```sql\n(.*?)```", md, flags=re.S)):
        out += [(f"database.md#{i + 1}", s.strip()) for s in block.split(";") if s.strip()]
    return out


STATEMENTS = documented_statements()


def test_the_docs_have_the_statements_this_test_runs():
    where = [w for w, _ in STATEMENTS]
    assert sum(w.startswith("database.md") for w in where) == 12, where
    assert {w.split("#")[0] for w in where} == {"database.md", "coupling-comparison.sql",
                                                "snapshot-size.sql",
                                                "steady-observables.sql"}, where


def _populate(url: str, tmp_path, monkeypatch) -> None:
    import helix_fake_stability
    from conftest import FAKE_OBJ
    obj = dict(FAKE_OBJ, stability=helix_fake_stability.analyse)
    for name, body in EXPERIMENTS.items():
        path = tmp_path / f"{name}.yaml"
        path.write_text(body, encoding="utf-8")
        r = CliRunner().invoke(app, ["run", str(path), "--db", url], obj=obj)
        assert r.exit_code == (1 if name == "bt-demo" else 0), (name, r.output)
    engine = make_engine(url)
    with engine.begin() as c:   # the one measured column: make it the same on both
        c.execute(text("UPDATE runs SET wall_seconds = 0.25 * id"))
    engine.dispose()


@pytest.fixture(scope="module")
def sqlite_docs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("docs-sql")
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("HELIX_DB", raising=False)
        url = f"sqlite:///{tmp / 'docs.sqlite'}"
        _populate(url, tmp, mp)
        engine = make_engine(url)
    yield engine
    engine.dispose()


@pytest.fixture(scope="module")
def postgres_docs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("docs-sql-pg")
    with pytest.MonkeyPatch.context() as mp, fresh_postgres_database("helix_docs") as url:
        mp.delenv("HELIX_DB", raising=False)
        _populate(url, tmp, mp)
        engine = make_engine(url)
        yield engine
        engine.dispose()


NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _norm(v):
    """A value comparable across dialects: numbers (also PostgreSQL's text from `->>`, the
    documented difference) as floats, booleans as 0/1, SQLite's text 'inf' (coalesce of a
    float with 'inf', a float on PostgreSQL) as infinity."""
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float, decimal.Decimal)):
        return float(v)
    if isinstance(v, str) and (v == "inf" or NUMBER.match(v)):
        return float(v)
    return v


def _run(engine, sql: str) -> list[tuple]:
    """The rows, sorted: rows equal in the ORDER BY columns may come in either order."""
    with engine.connect() as c:
        rows = [tuple(_norm(v) for v in r) for r in c.exec_driver_sql(sql)]
    return sorted(rows, key=lambda r: tuple((x is None, repr(type(x)), x if x is not None
                                             else 0) for x in r))


def _same(a: tuple, b: tuple) -> bool:
    return len(a) == len(b) and all(
        x == y or (isinstance(x, float) and isinstance(y, float)
                   and math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-12)) for x, y in zip(a, b))


@pytest.mark.parametrize("where, sql", STATEMENTS, ids=[w for w, _ in STATEMENTS])
def test_documented_sql_runs_on_sqlite(sqlite_docs, where, sql):
    assert _run(sqlite_docs, sql), f"{where}: no rows on SQLite; the test data should give some"


@pytest.mark.postgres
@pytest.mark.parametrize("where, sql", STATEMENTS, ids=[w for w, _ in STATEMENTS])
def test_documented_sql_gives_the_same_rows_on_postgresql(sqlite_docs, postgres_docs, where,
                                                          sql):
    sq, pg = _run(sqlite_docs, sql), _run(postgres_docs, sql)
    assert len(sq) == len(pg) and all(_same(a, b) for a, b in zip(sq, pg)), (
        f"{where}: SQLite {sq[:5]} vs PostgreSQL {pg[:5]}")


def test_fixture_names_match_the_docs():
    """The example experiments exist in the docs' queries (else they would return nothing)."""
    text_all = " ".join(s for _, s in STATEMENTS)
    for name in ("fig5-representative", "bt-demo", "fig7"):
        assert f"'{name}'" in text_all, name
