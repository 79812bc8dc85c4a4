"""`helix report`: the paper's figures from the results database (never reruns a simulation).

Entry point: `make_figure(figure_id, db_url, out_dir, reference=None)` -> ReportResult
(files written, the table of plotted numbers, missing-runs messages, status). Each figure
writes out_dir/fig<ID>.png, .svg and .csv, and prints a rich table unless quiet.

The registry FIGURES maps each figure id to (function, default experiments); FIGURE_IDS is
its keys. Figure ids and the experiments they read by default (the reduced variant '<name>-reduced'
is used when the full one is not in the database; `experiments=` overrides):

  2   one Stokeslet and its images near the wall (no database)      -
  3   rod snapshots, flow magnitude on x = l/2                     fig3
  5   h_bar, F_bar_p vs omega_bar at D_bar = 0.143, 0.273, inf     fig5
  6   Delta omega_b vs D_bar, reference D_bar = 0.273              fig6
  7   Delta omega_b, Delta F_M vs D_bar, reference inf, C_F fit    fig7
  8   Delta omega_b, Delta F_M vs lambda/l and r_h/l, D_bar = 0.2  fig8, fig8-radius
  S1  strains along s (Fig. 3 run)                                 fig3
  S2  mean strains vs t_bar, wall and no wall                      fig3
  S3  radial and propulsive force along s at t = 50 s              figS3
  S4  total radial force F_r vs t                                  figS3
  S5  tau vs omega and the Eq. S6 fit                              figS5
  postbuckling  h_bar after buckling near the wall vs 0.3-0.6      postbuckling
  stability     sigma_bar(omega_bar) and the unstable mode of       stability-fig7
                protocol.kind: stability points

Figs. 7 and 8 take `method` ('tau' | 'stability' | 'both'; None = tau when present, else
stability: report/wall_shifts.py); with 'stability' or 'both' they also read the figure's
stability experiments (Figure.stability, e.g. 'stability-fig7'), and by default those too
when present.

Status: 0 complete; 1 the database does not hold enough (ReportResult.missing says what;
no figure is drawn unless partial=True, then an incomplete one marked as such); 2 bad
request (unknown id, unreadable reference, no database).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, NamedTuple

from helix_cli.report import (buckling_times, flow, postbuckling, propulsion, radial, stability,
                              strains, wall_shifts)
from helix_cli.report.common import ReportResult, print_table
from helix_cli.report.data import DatabaseMissing, open_report_data

__all__ = ["make_figure", "ReportResult", "FIGURES", "FIGURE_IDS", "Figure", "normalize_id",
           "METHOD_FIGURES"]


class Figure(NamedTuple):
    """One entry of the registry: function(data, experiments, out_dir, *, reference=None,
    partial=False[, method=None]) -> ReportResult, the experiments it reads by default
    (empty: the figure needs no database, data is None) and, for a figure that takes
    `method`, the experiments of its stability points."""

    function: Callable[..., ReportResult]
    experiments: tuple[str, ...]
    stability: tuple[str, ...] = ()


FIGURES: dict[str, Figure] = {
    "2": Figure(flow.figure_2, ()),
    "3": Figure(flow.figure_3, ("fig3",)),
    "5": Figure(propulsion.figure_5, ("fig5",)),
    "6": Figure(wall_shifts.figure_6, ("fig6",)),
    "7": Figure(wall_shifts.figure_7, ("fig7",), ("stability-fig7",)),
    "8": Figure(wall_shifts.figure_8, ("fig8", "fig8-radius"), ("stability-fig8",)),
    "S1": Figure(strains.figure_S1, ("fig3",)),
    "S2": Figure(strains.figure_S2, ("fig3",)),
    "S3": Figure(radial.figure_S3, ("figS3",)),
    "S4": Figure(radial.figure_S4, ("figS3",)),
    "S5": Figure(buckling_times.figure_S5, ("figS5",)),
    "postbuckling": Figure(postbuckling.figure_postbuckling, ("postbuckling",)),
    "stability": Figure(stability.figure_stability, ("stability-fig7",)),
}
METHOD_FIGURES = tuple(k for k, f in FIGURES.items() if f.stability)
FIGURE_IDS = tuple(FIGURES)


def normalize_id(figure_id: str) -> str:
    """'fig5' -> '5', 's5' -> 'S5' (the registry's spelling; unknown ids pass through)."""
    f = str(figure_id).strip().upper()
    f = f[3:] if f.startswith("FIG") else f
    return next((k for k in FIGURES if k.upper() == f), f)   # named ids: any case


def make_figure(figure_id: str, db_url: str | None, out_dir: Path, reference=None, *,
                experiments: list[str] | None = None, partial: bool = False,
                quiet: bool = False, console=None, method: str | None = None
                ) -> ReportResult:
    """Make one figure of the paper from the database at db_url.

    figure_id: one of FIGURE_IDS (case-insensitive, 'fig5' accepted).
    db_url: SQLAlchemy URL or SQLite path; None = $HELIX_DB or the default
        sqlite:///db/helix.sqlite (the database is never created by a report).
    out_dir: folder for fig<ID>.png/.svg/.csv (created).
    reference: for Figs. 6-8, the reference of the shifts: 'no_wall' (or 'inf') or a D_bar
        value; None = the paper's (0.273 for Fig. 6, no wall for Figs. 7 and 8). Ignored by
        the other figures.
    experiments: experiment names to read instead of the figure's defaults (FIGURES).
    partial: draw what is there even when runs are missing (status stays 1).
    quiet: do not print the table; console: a rich Console to print to.
    method: Figs. 7 and 8 (METHOD_FIGURES): 'tau' | 'stability' | 'both' (None: tau when
        present, else stability; report/wall_shifts.py); any other figure: must be None.
    """
    from helix_cli.report.wall_shifts import METHODS
    fid = normalize_id(figure_id)
    out_dir = Path(out_dir)
    if fid not in FIGURES:
        res = ReportResult(str(figure_id), status=2,
                           missing=[f"unknown figure id {figure_id!r}: one of "
                                    f"{', '.join(FIGURE_IDS)}"])
        return _finish(res, quiet, console)
    if method is not None and (fid not in METHOD_FIGURES or method not in METHODS):
        why = (f"method {method!r}: allowed {', '.join(METHODS)}" if method not in METHODS
               else f"method applies to figures {', '.join(METHOD_FIGURES)}, not {fid}")
        return _finish(ReportResult(fid, status=2, missing=[why]), quiet, console)
    fn, defaults, stab = FIGURES[fid]
    if not defaults:
        return _finish(fn(None, [], out_dir, reference=reference, partial=partial),
                       quiet, console)
    kw = {"method": method} if fid in METHOD_FIGURES else {}
    if method == "stability":
        defaults = stab
    elif method == "both":
        defaults = defaults + stab
    try:
        data = open_report_data(db_url)
        names, absent = data.pick_experiments(defaults, experiments)
        if method is None and not experiments and stab:
            have = data.experiments()
            names += [n for n in stab if n in have and n not in names]
    except DatabaseMissing as exc:
        return _finish(ReportResult(fid, status=2, missing=[str(exc)]), quiet, console)
    try:
        res = fn(data, names, out_dir, reference=reference, partial=partial, **kw) if names \
            else ReportResult(fid)
    except ValueError as exc:  # e.g. an unreadable reference
        return _finish(ReportResult(fid, status=2, missing=[str(exc)]), quiet, console)
    finally:
        data.engine.dispose()
    res.missing = absent + res.missing
    res.notes = data.notes + res.notes
    return _finish(res, quiet, console)


def _finish(res: ReportResult, quiet: bool, console) -> ReportResult:
    if res.missing and res.status == 0:
        res.status = 1
    if not quiet:
        print_table(res, console)
    return res
