"""What the coordinator's child processes run first (pool workers, OmegaPool helpers, the
Manager): their initializers and the watch that ends them with the coordinator. A module of
its own, importing nothing heavy, so that a spawned child unpickles its initializer at once
(the Manager is up in a fraction of a second instead of after helix_cli.runner.worker's
imports) and `warm_up` can load the worker's modules while the Manager starts.
"""

from __future__ import annotations

import os
import signal
import threading
import time

PARENT_POLL_S = 0.5   # a pool worker checks this often whether its coordinator is alive


def watch_parent(poll: float = PARENT_POLL_S) -> None:
    """In a child process: exit at once when the parent (the coordinator) is gone, e.g.
    after a SIGKILL of the coordinator (the child is then re-parented)."""
    parent = os.getppid()

    def loop():
        while True:
            time.sleep(poll)
            if os.getppid() != parent:
                os._exit(70)
    threading.Thread(target=loop, daemon=True, name="helix-parent-watch").start()


def child_init() -> None:
    """Initializer of the coordinator's helper processes (the Manager): Ctrl-C and SIGTERM
    are the coordinator's to handle; die with the coordinator."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    watch_parent()


def one_blas_thread():
    """threadpool_limits(limits=1) (applied now; also a context manager that undoes it) after
    loading numpy's AND scipy's BLAS: threadpoolctl limits only the libraries already loaded,
    and scipy ships its own OpenBLAS. Before session 8 the pool workers limited numpy's only,
    so scipy.linalg's solves in a worker ran on 2 threads next to the other worker's."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits
    return threadpool_limits(limits=1)


def worker_init() -> None:
    """Process-pool initializer: BLAS pinned to one thread (`one_blas_thread`); Ctrl-C is
    the coordinator's; the worker exits when the coordinator is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    one_blas_thread()
    watch_parent()


def warm_up(preload: tuple[str, ...] = ()) -> int:
    """A pool worker's first job, submitted when the pool is created: import what every task
    needs (the task loop, the driver that builds rods and steppers) and the modules named in
    `preload` while the coordinator still plans the run, starts its Manager and claims the
    first runs. Returns the pid."""
    import importlib

    import helix_cli.driver  # noqa: F401
    import helix_cli.runner.worker  # noqa: F401
    for name in preload:
        importlib.import_module(name)
    return os.getpid()
