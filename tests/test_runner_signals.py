"""Signals and lost processes, by PID: `helix run` as a subprocess (fake solver injected),
its children found with psutil. SIGTERM / SIGINT to the coordinator, SIGKILL of the
coordinator (its workers must notice), SIGKILL of the pool's Manager."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time

import pytest
from sqlalchemy import text

from conftest import BASE_YAML
from helix_cli.store.engine import make_engine
from test_cli_subprocess import patched

psutil = pytest.importorskip("psutil")

# 1001 samples per run; with HELIX_FAKE_SLEEP = 0.004 s per sample, ~4 s per run.
LONG = BASE_YAML.replace("duration_bar: 0.3", "duration_bar: 1.0").replace(
    "sample_every_bar: 0.01", "sample_every_bar: 0.001")
ENV = dict(os.environ, HELIX_FAKE_SLEEP="0.004")


def count(url: str, sql: str) -> int:
    """A count from the database, 0 while the tables do not exist yet."""
    eng = make_engine(url, create=False)
    try:
        with eng.connect() as c:
            return int(c.execute(text(sql)).scalar() or 0)
    except Exception:  # noqa: BLE001 - not created yet / locked
        return 0
    finally:
        eng.dispose()


def alive(pids) -> list[int]:
    """The pids that still run (a zombie does not)."""
    out = []
    for pid in pids:
        try:
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                out.append(pid)
        except psutil.NoSuchProcess:
            pass
    return out


def wait_gone(pids, timeout: float) -> tuple[list[int], float]:
    t0 = time.monotonic()
    while alive(pids) and time.monotonic() - t0 < timeout:
        time.sleep(0.05)
    return alive(pids), time.monotonic() - t0


def start(path, url, workers, min_samples=200, **kw):
    proc = subprocess.Popen(patched("run", path, "--db", url, "--workers", workers), env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)
    deadline = time.monotonic() + 120
    while count(url, "SELECT count(*) FROM samples") < min_samples:
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            out, err = proc.communicate()
            pytest.fail(f"no samples committed (rc {proc.returncode}): {err.decode()[-2000:]}")
        time.sleep(0.05)
    return proc


def children(proc, n_min: int) -> list[int]:
    """The coordinator's descendants once the pool is up (workers, Manager, tracker)."""
    deadline = time.monotonic() + 30
    while True:
        kids = [p.pid for p in psutil.Process(proc.pid).children(recursive=True)]
        if len(kids) >= n_min or time.monotonic() > deadline:
            return kids
        time.sleep(0.05)


@pytest.mark.ci_variants("sqlite-SIGINT-workers2", "postgresql-SIGTERM-workers2",
                        "sqlite-SIGTERM-serial")
@pytest.mark.parametrize("sig, code, workers", [
    (signal.SIGTERM, 143, 2), (signal.SIGINT, 130, 2), (signal.SIGTERM, 143, 1)],
    ids=["SIGTERM-workers2", "SIGINT-workers2", "SIGTERM-serial"])
def test_signal_marks_rows_interrupted_and_ends_every_child(write_exp, db_url, sig, code,
                                                            workers):
    path = write_exp(LONG + "sweep:\n  protocol.omega_bar: [300, 320, 340]\n")
    proc = start(path, db_url, workers)
    kids = children(proc, 3 if workers > 1 else 0)   # 2 workers + Manager (+ tracker)
    if workers > 1:
        assert len(kids) >= 3, f"{len(kids)} child processes, want >= 3 (2 workers, Manager)"
    t0 = time.monotonic()
    proc.send_signal(sig)                # to the coordinator only, as `kill PID` does
    try:
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    t_exit = time.monotonic() - t0
    left, t_kids = wait_gone(kids, 10)
    print(f"\n{sig.name} workers={workers}: coordinator exit {t_exit:.2f} s, "
          f"children gone {t_exit + t_kids:.2f} s after the signal ({len(kids)} children)")
    err = err.decode()
    assert proc.returncode == code, f"exit code {proc.returncode}, want {code}: {err[-2000:]}"
    assert t_exit < 10, f"coordinator took {t_exit:.1f} s to exit after {sig.name}"
    assert not left, f"child processes {left} still running after {sig.name}"
    assert "Traceback" not in err, err[-3000:]
    assert count(db_url, "SELECT count(*) FROM runs WHERE status = 'running'") == 0
    n_int = count(db_url, "SELECT count(*) FROM runs WHERE status = 'interrupted'")
    assert n_int >= 1, "the runs in flight are marked interrupted"
    assert f"{n_int} interrupted" in out.decode(), (n_int, out.decode())


def test_sigkill_of_the_coordinator_its_workers_exit(write_exp, db_url):
    path = write_exp(LONG + "sweep:\n  protocol.omega_bar: [300, 320, 340]\n")
    proc = start(path, db_url, 2)
    kids = children(proc, 3)
    assert len(kids) >= 3, kids
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    left, t = wait_gone(kids, 15)
    print(f"\nSIGKILL: {len(kids)} children gone {t:.2f} s after the coordinator died")
    assert not left, f"orphans {left} still running {t:.1f} s after SIGKILL of the coordinator"
    assert t < 5, f"the orphans took {t:.1f} s to notice"


@pytest.mark.ci_variants("sqlite")
def test_lost_manager_marks_runs_interrupted_never_failed(write_exp, db_url):
    path = write_exp(LONG.replace("duration_bar: 1.0", "duration_bar: 0.5")
                     + "sweep:\n  protocol.omega_bar: [300, 320, 340]\n")
    proc = start(path, db_url, 2)
    # the tracker, the pool's two workers and the Manager: the workers spawn first, the
    # Manager while they import (PoolBackend, warm_up), so its spawn pipe is the newest fd
    # (create_time ties at its 10 ms resolution)
    procs = [psutil.Process(pid) for pid in children(proc, 4)]
    spawned = [p for p in procs if "pipe_handle=" in " ".join(p.cmdline())]
    manager = max(spawned, key=lambda p: int(re.search(r"pipe_handle=(\d+)",
                                                       " ".join(p.cmdline())).group(1)))
    manager.send_signal(signal.SIGKILL)
    try:
        out, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = err.decode()
    assert "Traceback" not in err, err[-3000:]
    assert proc.returncode == 0, f"exit {proc.returncode}: the lost runs are retried: {err}"
    assert count(db_url, "SELECT count(*) FROM runs WHERE status = 'failed'") == 0, err
    n_lost = count(db_url, "SELECT count(*) FROM runs WHERE status = 'interrupted' AND "
                           "archived AND message LIKE '%Manager%'")
    assert n_lost >= 1, f"no run marked interrupted for the lost Manager: {err}"
    assert count(db_url, "SELECT count(*) FROM runs WHERE status = 'completed' AND NOT "
                         "archived") == 3


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_inside_a_database_statement_is_deferred_until_it_ends(db_url, sig):
    """A signal that arrives while the main thread runs database-driver code (here: sent by a
    before_cursor_execute listener) must not cut the statement: it completes and commits, and
    the stop is raised by the next stop_if_requested()."""
    from sqlalchemy import event

    from helix_cli.runner.api import _stop_on_signals
    from helix_cli.runner.model import STOP_REQUESTED, Terminated, stop_if_requested

    eng = make_engine(db_url, create=False)
    try:
        with eng.begin() as c:
            c.execute(text("CREATE TABLE signal_probe (x INTEGER)"))

        def kill_self(conn, cursor, statement, *rest):
            if statement.startswith("INSERT INTO signal_probe"):
                os.kill(os.getpid(), sig)

        event.listen(eng, "before_cursor_execute", kill_self)
        want = KeyboardInterrupt if sig == signal.SIGINT else Terminated
        with _stop_on_signals():
            try:
                with eng.begin() as c:
                    c.execute(text("INSERT INTO signal_probe (x) VALUES (1)"))
                    time.sleep(0.05)       # the handler has run by now, inside the statement
            except (KeyboardInterrupt, Terminated) as cut:
                pytest.fail(f"{type(cut).__name__} was raised inside the database statement")
            assert STOP_REQUESTED == [sig], f"recorded stop requests {STOP_REQUESTED}"
            with pytest.raises(want):
                stop_if_requested()
        assert STOP_REQUESTED == [], "the request outlived the run"
        event.remove(eng, "before_cursor_execute", kill_self)
        with eng.connect() as c:
            rows = c.execute(text("SELECT count(*) FROM signal_probe")).scalar()
        assert rows == 1, f"the interrupted INSERT committed {rows} rows, want 1"
    finally:
        with eng.begin() as c:
            c.execute(text("DROP TABLE IF EXISTS signal_probe"))
        eng.dispose()
