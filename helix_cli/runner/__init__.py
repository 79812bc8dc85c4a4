"""Plan and execute the runs of an experiment, with resume, into the results database.

Layout (one job per module):
  model        RunOptions, PlannedRun, RunOutcome, RunReport, the Solver type, timings
  planning     stale rows, plan_runs (what to do per run_key), materialize (pending rows)
  worker       the Task a worker runs (execute_task), its event channel, sinks
  backends     serial / process pool / Dask behind one Backend interface
  coordinator  the one dispatch loop: claim, submit, events -> database, retries
  adaptive     AdaptiveRounds: the omega rounds of adaptive buckling_time points
  api          run_experiment (signals, database errors)
  progress     BatchProgress: periodic progress lines for batch jobs

Only the coordinating process writes the database; the solver is a parameter
(`run_experiment(..., solver=simulate)`), pickled into each Task for pool/Dask workers.
"""

import importlib

# Names re-exported from the modules, imported on first use (PEP 562): a pool or Dask worker
# imports helix_cli.runner.worker (and .processes) only, not the planning/analysis stack.
_EXPORTS = {
    "AdaptiveRounds": "adaptive", "RunnerError": "api", "run_experiment": "api",
    "COMMIT_SECONDS": "model", "HEARTBEAT_SECONDS": "model", "SAMPLE_BATCH": "model",
    "STALE_HEARTBEAT_S": "model", "PlannedRun": "model", "RunOptions": "model",
    "RunOutcome": "model", "RunReport": "model", "Solver": "model",
    "git_commit": "planning", "hostname": "planning", "is_stale": "planning",
    "mark_stale": "planning", "materialize": "planning", "pid_alive": "planning",
    "plan_runs": "planning", "BatchProgress": "progress",
    "Task": "worker", "WorkerResult": "worker", "execute_task": "worker",
    "worker_init": "processes",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'helix_cli.runner' has no attribute {name!r}")
    return getattr(importlib.import_module(f"helix_cli.runner.{mod}"), name)


def __dir__():
    return sorted(list(globals()) + __all__)
