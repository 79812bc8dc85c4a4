"""Wall shifts per reduced basis of the force inversion, from the database (docs/validation.md).

The group summaries of `helix report` group runs by geometry and D_bar only; this script
splits the runs of one experiment by `numerics.force_basis` first.

    python benchmarks/basis_shifts.py [--db URL] [--experiment wall-shifts-basis] [--also fig7]
"""

from __future__ import annotations

import argparse
from collections import defaultdict

from helix_cli.analysis.shifts import compute_shifts, summarize_groups
from helix_cli.report.data import open_report_data


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--db", default=None)
    ap.add_argument("--experiment", action="append", default=None)
    args = ap.parse_args()
    names = args.experiment or ["wall-shifts-basis", "fig7"]
    data = open_report_data(args.db)
    by_basis = defaultdict(list)
    for run in data.runs(names, dedupe=False):
        if run.completed:
            by_basis[(run.params.get("numerics") or {}).get("force_basis")].append(run)
    print(f"{'basis':10s} {'D_bar':>6s} {'omega_bar_b':>11s} {'ci95 %':>7s} "
          f"{'d_omega_b %':>11s} {'d_F_M %':>8s}")
    for basis, runs in sorted(by_basis.items()):
        groups = summarize_groups(data.records(runs))
        shifts = {r["wall_distance_ratio"]: r for r in compute_shifts(groups, "no_wall")}
        for g in sorted(groups, key=lambda g: (g.wall_distance_ratio is None,
                                               g.wall_distance_ratio or 0)):
            if g.wall_distance_ratio not in (None, 0.143, 0.273) or g.omega_b is None:
                continue
            sh = shifts.get(g.wall_distance_ratio, {})
            wb = g.omega_b * g.time_scale
            d_w, d_f = sh.get("d_omega_b"), sh.get("d_F_M")
            print(f"{basis:10s} {'inf' if g.wall_distance_ratio is None else g.wall_distance_ratio:>6} "
                  f"{wb:11.2f} {100 * g.omega_b_ci95 / g.omega_b:7.2f} "
                  f"{'' if d_w is None else f'{100 * d_w:11.1f}':>11s} "
                  f"{'' if d_f is None else f'{100 * d_f:8.1f}':>8s}")


if __name__ == "__main__":
    main()
