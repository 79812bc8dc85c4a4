"""Derived results of `protocol.kind: stability` runs (issue 12): their run_results row and
their group_results row (one per run: a stability point is its own group row, with
omega_b_method = 'stability').

The numbers are the Brent search's (helix_cli.stability.search, run by
helix_cli.runner.stability): omega_b [rad/s] is the root of the growth rate sigma(omega), and
its uncertainty is half the final bracket (the closest evaluated omegas on either side of the
root, so the root lies inside omega_b +- err as long as the sign of each sigma is right).
In group_results, omega_b_ci95 is that half-bracket and omega_b_sigma = err / 1.96 (the rule
of the 'bracket' method, analysis/shifts.py), the sigma the shifts propagate.
"""

from __future__ import annotations

from typing import Iterable

from helix_cli.store.records import RunRecord, RunSummary

__all__ = ["STABILITY_METHOD", "stability_run_summary", "stability_group_rows"]

STABILITY_METHOD = "stability"


def stability_run_summary(result: dict, buckling_threshold: float,
                          steady_fraction: float) -> dict:
    """The run_results row of a stability run from runner.stability.run_stability's result
    (omega_b, omega_b_err [rad/s], omega_bar_b, omega_bar_b_err). No samples: n_samples 0,
    buckled False, no steady window; the output settings are kept as for every run."""
    return {"n_samples": 0, "t_end": None, "buckling_threshold": float(buckling_threshold),
            "buckled": False, "steady_fraction": float(steady_fraction), "n_steady": 0,
            "omega_b_stability": float(result["omega_b"]),
            "omega_b_stability_err": float(result["omega_b_err"]),
            "omega_bar_b_stability": float(result["omega_bar_b"]),
            "omega_bar_b_stability_err": float(result["omega_bar_b_err"])}


def stability_group_rows(runs: Iterable[RunRecord], summaries: dict[int, RunSummary],
                         evaluations: dict[int, list] | None = None) -> list[dict]:
    """One group_results row (columns as analysis.groups.group_row) per completed stability
    run, in the order given. evaluations: {run id: [StabilityEvaluation]}; an evaluated
    omega whose periodic orbit was not converged (its sigma is doubtful) is flagged."""
    rows = []
    for r in runs:
        s = summaries.get(r.id)
        wb = None if s is None else s.omega_b_stability
        err = None if s is None else s.omega_b_stability_err
        flags = ["F_M not determined: a stability point has no propulsive force (F_M needs "
                 "constant or buckling_time runs)"]
        if wb is None:
            flags.insert(0, "omega_b not determined: the run has no stored stability result")
        bad = [e for e in (evaluations or {}).get(r.id, []) if e.orbit_converged is False]
        if bad:
            flags.insert(0, f"periodic orbit not converged at omega_bar = "
                            + ", ".join(f"{e.omega_bar:.5g} (residual {e.orbit_residual:.2g})"
                                        for e in bad)
                            + ": sigma there is doubtful (stability_results.orbit_converged)")
        rows.append(dict(
            pitch_ratio=r.pitch_ratio, radius_ratio=r.radius_ratio,
            wall_distance_ratio=r.wall_distance_ratio, n_runs=1, run_ids=[int(r.id)],
            omega_b=wb, omega_b_ci95=err,
            omega_b_sigma=None if err is None else err / 1.96,
            omega_b_method=STABILITY_METHOD,
            omega_bar_b=None if s is None else s.omega_bar_b_stability,
            omega_bar_b_ci95=None if s is None else s.omega_bar_b_stability_err,
            C_tau=None, C_tau_ci95=None, n_fit=0, F_M=None, F_M_sigma=None, F_M_bar=None,
            F_M_omega=None, F_M_omega_bar=None, F_M_method=None, F_M_extrapolated=None,
            inversion_error_mean=None, flags=flags))
    return rows
