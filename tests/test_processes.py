"""The coordinator's child processes (helix_cli.runner.processes): a pool worker has every
BLAS it will use pinned to one thread (numpy's and scipy's own OpenBLAS: threadpoolctl limits
only what is loaded), a PoolBackend starts its workers while its Manager starts, and a
PoolConnection starts them already when it is made (before the run is planned)."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os

from threadpoolctl import threadpool_info

import psutil

from helix_cli.runner.backends import PoolBackend, PoolConnection, connect, start_pool
from helix_cli.runner.processes import one_blas_thread, worker_init


def test_a_pool_worker_runs_every_blas_on_one_thread():
    with cf.ProcessPoolExecutor(1, mp.get_context("spawn"), initializer=worker_init) as ex:
        info = ex.submit(threadpool_info).result(timeout=120)
    blas = [(i["filepath"], i["num_threads"]) for i in info if i["user_api"] == "blas"]
    assert len(blas) >= 1, f"no BLAS loaded in the worker: {info}"
    assert all(n == 1 for _, n in blas), f"BLAS threads in a pool worker: {blas}"
    import scipy.linalg  # noqa: F401 - scipy's OpenBLAS, loaded in the worker by worker_init
    here = {i["filepath"] for i in threadpool_info() if i["user_api"] == "blas"}
    assert here <= {path for path, _ in blas}, f"libraries here {here}, in the worker {blas}"


def test_one_blas_thread_limits_and_restores():
    before = {i["filepath"]: i["num_threads"] for i in threadpool_info()}
    with one_blas_thread():
        inside = {i["filepath"]: i["num_threads"] for i in threadpool_info()
                  if i["user_api"] == "blas"}
        assert inside and all(n == 1 for n in inside.values()), inside
    after = {i["filepath"]: i["num_threads"] for i in threadpool_info()}
    assert all(after[k] == v for k, v in before.items()), (before, after)


def test_a_pool_backend_starts_its_workers_at_once():
    """Both workers are spawned when the backend is created (each warm-up submit finds no idle
    worker), not when the first runs are submitted."""
    backend = PoolBackend(lambda event: None, 2)
    try:
        assert len(backend.pids()) == 2, f"workers spawned at creation: {backend.pids()}"
        pids = {backend.ex.submit(os.getpid).result(timeout=120) for _ in range(4)}
        assert pids <= set(backend.pids()), (pids, backend.pids())
    finally:
        backend.close(abort=False)


def test_start_pool_preloads_the_named_modules():
    from helix_fake_solver import loaded
    ex = start_pool(1, ("helix_cli.stability.spec",))
    try:
        got = {name: ex.submit(loaded, name).result(timeout=120)
               for name in ("helix_cli.driver", "helix_cli.stability.spec", "matplotlib")}
    finally:
        ex.shutdown(wait=True)
    assert got == {"helix_cli.driver": True, "helix_cli.stability.spec": True,
                   "matplotlib": False}, f"modules loaded in the warmed-up worker: {got}"


def _children() -> set[int]:
    return {p.pid for p in psutil.Process().children(recursive=True)}


def _wait_children(before: set[int], n: int, timeout: float = 30.0) -> set[int]:
    """The children started since `before`, once there are n (the Manager starts in a
    thread of the connection) or after `timeout` s."""
    import time
    end = time.monotonic() + timeout
    while len(_children() - before) < n and time.monotonic() < end:
        time.sleep(0.05)
    return _children() - before


def test_a_pool_connection_starts_the_processes_its_first_backend_uses():
    before = _children()
    conn = connect(2, None)
    assert isinstance(conn, PoolConnection)
    started = _wait_children(before, 3)
    assert len(started) == 3, f"processes started by connect(2, None) (2 workers and the " \
        f"Manager): {started}"
    backend = conn.open(lambda event: None)
    try:
        mine = set(backend.pids()) | {backend.manager._process.pid}
        assert mine == started, (backend.pids(), backend.manager._process.pid, started)
    finally:
        backend.close(abort=False)
        conn.close()
    assert not (_children() - before), f"left behind: {_children() - before}"


def test_a_pool_connection_never_opened_ends_its_workers():
    """e.g. nothing was left to run, or the planning failed: close() ends the started pool."""
    before = _children()
    conn = connect(2, None)
    assert len(_wait_children(before, 3)) == 3
    conn.close()
    gone = psutil.wait_procs([psutil.Process(p) for p in _children() - before], timeout=10)[1]
    assert not gone, f"workers alive after close(): {[p.pid for p in gone]}"


def test_a_suspect_run_gets_a_pool_of_its_own():
    """open(handle, 1) (a run retried alone) does not reuse the pre-started pool of two."""
    before = _children()
    conn = connect(2, None)
    first = _children() - before
    backend = conn.open(lambda event: None, 1)
    try:
        assert backend.capacity == 1 and len(backend.pids()) == 1
        assert not set(backend.pids()) & first, (backend.pids(), first)
    finally:
        backend.close(abort=False)
        conn.close()


def test_the_coordinator_of_a_pool_run_never_imports_the_physics(write_exp, tmp_path):
    """runner.model.default_solver: the physics (driver, numba) is imported by the workers
    only, not by the coordinator (its start-up and exit are then ~1 s shorter)."""
    import subprocess
    import sys

    from conftest import BASE_YAML
    path = write_exp(BASE_YAML.replace("duration_bar: 0.3", "duration_bar: 0.005"))
    code = ("import sys\nfrom helix_cli.cli import app\n"
            "try:\n    app(sys.argv[1:], prog_name='helix', standalone_mode=False)\n"
            "finally:\n    print('LOADED', sorted(m for m in ('helix_cli.driver', 'numba', "
            "'helix_cli.physics.fluid.lsbt') if m in sys.modules))\n")
    r = subprocess.run([sys.executable, "-c", code, "run", str(path), "--db",
                        str(tmp_path / "c.sqlite"), "--workers", "2"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0 and "1 completed" in r.stdout, (r.stdout, r.stderr)
    assert "LOADED []" in r.stdout, f"the coordinator imported the physics: {r.stdout}"
