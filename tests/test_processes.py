"""The coordinator's child processes (helix_cli.runner.processes): a pool worker has every
BLAS it will use pinned to one thread (numpy's and scipy's own OpenBLAS: threadpoolctl limits
only what is loaded), and a PoolBackend starts its workers while its Manager starts."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp

from threadpoolctl import threadpool_info

from helix_cli.runner.backends import PoolBackend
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
        done = [fut.result(timeout=120) for fut in backend._warm]
        assert set(done) <= set(backend.pids()), (done, backend.pids())
    finally:
        backend.close(abort=False)
