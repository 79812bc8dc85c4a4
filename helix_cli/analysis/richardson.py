"""The stored Richardson estimate of converged steady observables (numerics.richardson;
docs/analysis.md "Converged observables").

`refresh_richardson(repo, experiment)`: the completed constant-protocol runs of an experiment
that differ only in their node count N form a convergence set (the levels of a
numerics.richardson point, or the points of a sweep over numerics.nodes); for every set of at
least two levels whose runs did not buckle, the steady observables of each level are averaged
over the coarsest level's stored steady window (`convergence.steady_observables`, from the
stored samples), extrapolated (`convergence.estimate`) and stored in
`run_results.extra['richardson']` of every run of the set (with 'level', its place in the
set, coarse = 0). A set with a buckled level, or without a steady window, gets
{'skipped': reason} instead. Called after every `helix run` (with the group results) and by
`helix groups --refresh`; `helix convergence` prints what is stored.
"""

from __future__ import annotations

import json
from typing import Iterable

from helix_cli.analysis.convergence import DEFAULT_ORDER, Level, estimate, steady_observables
from helix_cli.store.records import RunRecord, RunSummary

__all__ = ["EXTRA_KEY", "ROW_COLUMNS", "refinement_level", "convergence_sets",
           "refresh_richardson", "stored_estimates", "estimate_rows"]

EXTRA_KEY = "richardson"
# parts of runs.params that may differ between the levels of one set
_LEVEL_NUMERICS = ("nodes", "n_nodes_estimate", "edge_length", "richardson")


def refinement_level(run: RunRecord) -> int:
    """The numerics.richardson level of a run (0: the point's own N, or no richardson)."""
    r = (run.params.get("numerics") or {}).get("richardson") or {}
    return int(r.get("level") or 0)


def _set_key(run: RunRecord) -> str:
    p = {k: v for k, v in run.params.items() if k not in ("coords",)}
    p["numerics"] = {k: v for k, v in (p.get("numerics") or {}).items()
                     if k not in _LEVEL_NUMERICS}
    return json.dumps(p, sort_keys=True, default=str)


def convergence_sets(runs: Iterable[RunRecord]) -> list[list[RunRecord]]:
    """Completed constant-protocol runs grouped by their parameters without N (runs.params
    minus the sweep coordinates and numerics' node fields), each set ordered by N; only sets
    with at least two distinct N. A set keeps one run per N (the first by id)."""
    sets: dict[str, dict[int, RunRecord]] = {}
    for r in sorted(runs, key=lambda r: r.id):
        if not r.completed or r.protocol != "constant" or r.n_nodes is None:
            continue
        sets.setdefault(_set_key(r), {}).setdefault(int(r.n_nodes), r)
    return [[s[n] for n in sorted(s)] for s in sets.values() if len(s) >= 2]


def _summary_dict(s: RunSummary) -> dict:
    d = {k: getattr(s, k) for k in RunSummary.columns() if k not in ("run_id", "extra",
                                                                    "computed_at")}
    d.update(s.extra or {})
    return d


def _estimate_set(repo, runs: list[RunRecord], summaries: dict[int, RunSummary]) -> dict:
    missing = [r.id for r in runs if r.id not in summaries]
    if missing:
        return {"skipped": f"runs {missing} have no run_results"}
    buckled = [r.id for r in runs if summaries[r.id].buckled]
    if buckled:
        return {"skipped": f"runs {buckled} buckled: no common steady state to extrapolate"}
    coarse = summaries[runs[0].id]
    if coarse.steady_t_start is None or coarse.steady_t_end is None:
        return {"skipped": f"run {runs[0].id} has no steady window"}
    window = (coarse.steady_t_start, coarse.steady_t_end)
    levels = []
    for r in runs:
        obs = steady_observables(repo.sample_arrays(r.id), *window,
                                 force_scale=r.scales.force)
        levels.append(Level(int(r.n_nodes), obs, r.id))
    num = runs[0].params.get("numerics") or {}
    dt = num.get("dt")
    order = float((num.get("richardson") or {}).get("order") or DEFAULT_ORDER)
    return estimate(levels, window, dt=dt if isinstance(dt, (int, float)) else None,
                    order=order)


def refresh_richardson(repo, experiment: str) -> int:
    """Compute and store the estimate of every convergence set of one experiment (see the
    module docstring); returns the number of sets. Runs whose stored estimate is unchanged
    are not rewritten."""
    runs = [r for r in repo.run_records(experiment) if r.completed]
    sets = convergence_sets(runs)
    if not sets:
        return 0
    summaries = repo.summaries([r.id for s in sets for r in s])
    for s in sets:
        est = _estimate_set(repo, s, summaries)
        for level, r in enumerate(s):
            if r.id not in summaries:
                continue
            value = dict(est, level=level)
            have = summaries[r.id]
            if (have.extra or {}).get(EXTRA_KEY) == value:
                continue
            d = _summary_dict(have)
            d[EXTRA_KEY] = value
            repo.save_result(r.id, d)
    return len(sets)


def stored_estimates(repo, experiment: str | None = None) -> list[tuple[RunRecord, dict]]:
    """(run, its stored run_results.extra['richardson']) of the finest level of every set, by
    run id (the finest level carries X_fine, the value closest to X_inf)."""
    runs = [r for r in repo.run_records(experiment) if r.completed]
    summaries = repo.summaries([r.id for r in runs])
    out = []
    for r in runs:
        est = (summaries[r.id].extra or {}).get(EXTRA_KEY) if r.id in summaries else None
        if not est:
            continue
        ids = est.get("run_ids") or []
        if "skipped" in est or (ids and ids[-1] == r.id):
            if "skipped" in est and est.get("level") not in (None, 0):
                continue
            out.append((r, est))
    return out


ROW_COLUMNS = ("experiment", "run_id", "run_ids", "n_nodes", "omega_bar", "D_bar",
               "observable", "value_fine", "x_inf", "error", "rel_error", "order",
               "order_source", "values", "skipped")


def estimate_rows(repo, experiment: str | None = None) -> list[dict]:
    """The stored estimates flattened, one row per (set, observable), keyed by ROW_COLUMNS
    (run_id: the finest level; run_ids, n_nodes, values: '/'-joined per level, coarse first;
    error = |X_fine - X_inf| in the observable's units, rel_error = error / |X_inf|); a
    skipped set is one row with its reason."""
    rows = []
    for r, est in stored_estimates(repo, experiment):
        base = {"experiment": r.experiment, "run_id": r.id, "omega_bar": r.omega_bar,
                "D_bar": r.wall_distance_ratio}
        if "skipped" in est:
            rows.append({**{c: None for c in ROW_COLUMNS}, **base, "skipped": est["skipped"]})
            continue
        ids = "/".join(str(i) for i in est["run_ids"])
        ns = "/".join(str(n) for n in est["n_nodes"])
        for name, o in est["observables"].items():
            rows.append({**base, "run_ids": ids, "n_nodes": ns, "observable": name,
                         "value_fine": o["values"][-1], "x_inf": o["x_inf"],
                         "error": o["error"], "rel_error": o["rel_error"],
                         "order": o["order"], "order_source": o["order_source"],
                         "values": "/".join(repr(v) for v in o["values"]), "skipped": None})
    return rows
