"""Several `helix run` of the same experiment on one (fresh) database at the same time:
every point is computed once, no sample is written twice, every process exits 0.
The database comes from the `db_url` fixture (tests/conftest.py)."""

from __future__ import annotations

import os
import subprocess
import time

import pytest
from sqlalchemy import text

from conftest import BASE_YAML
from helix_cli.store.engine import make_engine
from test_cli_subprocess import patched

POINTS = [300, 310, 320, 330, 340, 350]


@pytest.mark.ci_variants("postgresql-3-workers2", "sqlite-3-serial")
@pytest.mark.parametrize("workers", [1, 2], ids=["serial", "workers2"])
@pytest.mark.parametrize("n_proc", [3])     # 3 racers cover the 2-process race too
def test_concurrent_runs_compute_every_point_once(write_exp, db_url, n_proc, workers):
    path = write_exp(BASE_YAML + f"sweep:\n  protocol.omega_bar: {POINTS}\n")
    env = dict(os.environ, HELIX_FAKE_SLEEP="0.01")      # ~0.3 s per run: they overlap
    # All start together on a database that does not exist yet (concurrent first use).
    procs = [subprocess.Popen(patched("run", path, "--db", db_url, "--workers", workers),
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for _ in range(n_proc)]
    outs = []
    t0 = time.monotonic()
    for p in procs:
        try:
            out, err = p.communicate(timeout=300)
        finally:
            if p.poll() is None:
                p.kill()
        outs.append((p.returncode, out.decode(), err.decode()))
    for rc, out, err in outs:
        assert rc == 0, f"a concurrent helix run exited {rc}:\n{out}\n{err[-3000:]}"
        assert "Traceback" not in err, err[-3000:]
    print(f"\n{n_proc} x workers={workers}: {time.monotonic() - t0:.1f} s")
    eng = make_engine(db_url, create=False)
    with eng.connect() as c:
        dup = c.execute(text(
            "SELECT run_id, count(*), count(DISTINCT step) FROM samples GROUP BY run_id "
            "HAVING count(*) <> count(DISTINCT step)")).all()
        per_key = c.execute(text(
            "SELECT run_key, sum(CASE WHEN status = 'completed' THEN 1 ELSE 0 END), "
            "sum(CASE WHEN archived THEN 0 ELSE 1 END) FROM runs GROUP BY run_key")).all()
        statuses = c.execute(text("SELECT status, count(*) FROM runs GROUP BY status")).all()
        n_samples = c.execute(text(
            "SELECT min(n_samples), max(n_samples) FROM runs WHERE status = 'completed'")).one()
    eng.dispose()
    assert dup == [], f"runs with duplicate samples (run_id, count, distinct steps): {dup}"
    assert len(per_key) == len(POINTS), f"{len(per_key)} run_keys, want {len(POINTS)}"
    for key, n_completed, n_current in per_key:
        assert n_completed == 1, f"run_key {key[:12]} completed {n_completed} times, want 1"
        assert n_current == 1, f"run_key {key[:12]}: {n_current} non-archived rows, want 1"
    assert dict(statuses) == {"completed": len(POINTS)}, statuses
    assert tuple(n_samples) == (31, 31), f"samples per run {tuple(n_samples)}, want 31"
    done = [sum(int(line.split(": ")[1].split(" completed")[0]) for line in out.splitlines()
                if line.startswith("tiny: ")) for _, out, _ in outs]
    assert sum(done) == len(POINTS), f"runs completed per process {done}, want a total of " \
                                     f"{len(POINTS)}"
