"""The `helix` command line (Typer). Thin: every command calls library functions.

Exit codes: 0 = everything asked for completed; 1 = some runs failed / were interrupted,
or a runtime problem (database unreachable, missing feature); 2 = bad input (invalid
experiment file, unknown run, bad option); 130 = stopped with Ctrl-C (running rows are
marked interrupted). Errors and progress go to stderr; tables and data to stdout.
"""

from __future__ import annotations

import csv
import dataclasses
import errno
import io
import json
import math
import os
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text
from typer.core import TyperGroup

from helix_cli import __version__
from helix_cli.config.errors import UserError


def _print_user_error(exc: UserError) -> None:
    """The one place a UserError is shown: its message on stderr, no traceback."""
    con, tty = _err(), sys.stderr.isatty()
    for line in exc.message().splitlines():  # not wrapped when logged: one issue, one line
        if tty and line.startswith("error: "):
            con.print(Text.assemble(("error:", "bold red"), line[6:]))
        else:
            con.print(Text(line), soft_wrap=not tty)


class _HelixGroup(TyperGroup):
    """Every command runs inside this handler: a UserError (ConfigError included) becomes
    its message on stderr and exit 2 (`exit_code`)."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except UserError as exc:
            _print_user_error(exc)
            raise typer.Exit(exc.exit_code) from None


app = typer.Typer(cls=_HelixGroup, add_completion=True, no_args_is_help=True,
                  help="helix: a flexible helical filament rotating in a viscous fluid near a "
                       "no-slip wall (Jawed & Reis 2017). Experiments, runs and results.")

DB_HELP = "Database URL (any SQLAlchemy URL or a SQLite file path). Default: $HELIX_DB, " \
          "else sqlite:///db/helix.sqlite"
SPARK = "▁▂▃▄▅▆▇█"


def _flags_without_type() -> None:
    """Typer >= 0.16 prints a type column for every option, also `<bool>` for flags such as
    --version and --help that take no value; show no type for flags."""
    from typer.core import TyperOption
    orig = getattr(TyperOption, "display_type_rich", None)
    if orig is None or getattr(orig, "_helix_flags", False):
        return

    def display_type_rich(self, ctx):
        return None if getattr(self, "is_flag", False) else orig(self, ctx)
    display_type_rich._helix_flags = True
    TyperOption.display_type_rich = display_type_rich


_flags_without_type()


def _out() -> Console:
    return Console(file=sys.stdout, width=None if sys.stdout.isatty() else 240,
                   highlight=False, soft_wrap=not sys.stdout.isatty())


def _err() -> Console:
    return Console(file=sys.stderr, width=None if sys.stderr.isatty() else 160,
                   highlight=False)


def _fail(msg: str, code: int) -> Exception:
    """The exception to raise for an error: code 2 (bad input) is a UserError, shown by the
    app's handler; any other code prints `msg` here and exits with it."""
    if code == 2:
        return UserError(msg)
    _print_user_error(UserError(msg))
    return typer.Exit(code)


def _short(exc: BaseException, limit: int = 300) -> str:
    """The first line of an exception's text (a database error carries the whole SQL
    statement and its parameters), at most `limit` characters."""
    orig = getattr(exc, "orig", None)  # SQLAlchemy DBAPIError: the driver's own message
    text = str(orig if orig is not None else exc).strip()
    text = text.splitlines()[0] if text else type(exc).__name__
    return text if len(text) <= limit else text[:limit] + "..."


def _check_out_file(path: Path, option: str = "--out") -> None:
    """An output file that can be written (before anything is computed or read)."""
    if path.is_dir():
        raise UserError(f"{option} {path}: is a directory; give a file name, e.g. "
                        f"{path / 'out.csv'}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UserError(f"{option} {path}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise UserError(f"{option} {path}: not writable (permission denied)")


def _write_out(path: Path, text: str, option: str = "--out") -> None:
    """Write text; a path that cannot be written is bad input (2), a full disk is not (1)."""
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        code = 1 if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EIO) else 2
        raise _fail(f"{option} {path}: cannot write: {exc.strerror or exc}", code) from None


def _check_out_dir(path: Path, option: str = "--out") -> None:
    """An output folder that exists (created here) and can be written."""
    if path.exists() and not path.is_dir():
        raise UserError(f"{option} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{option} {path}: cannot create the folder: "
                        f"{exc.strerror or exc}") from None
    if not os.access(path, os.W_OK):
        raise UserError(f"{option} {path}: the folder is not writable (permission denied)")


def _version(value: bool):
    if value:
        typer.echo(f"helix {__version__}")
        raise typer.Exit(0)


@app.callback()
def main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                      help="Print the version and exit.")):
    """helix experiment manager."""


def _resolve(path: Path, **limits):
    """Resolve and check an experiment file (helix_cli.config.limits.check_file; keywords:
    workers, max_points, yes, strict_limits). A ConfigError reaches the app's handler.
    Returns the ResolvedExperiment, with the limit warnings added to its warnings."""
    from helix_cli.config.limits import check_file
    checked = check_file(path, **limits)
    exp = checked.experiment
    return dataclasses.replace(exp, warnings=tuple(checked.limit_warnings) + exp.warnings)


def _print_warnings(exp) -> None:
    con = _err()
    for w in exp.warnings:
        con.print(w.format(exp.filename), markup=False, soft_wrap=not sys.stderr.isatty())


def _db_url(db: str | None) -> str:
    """The resolved database URL; a URL that does not parse is bad input."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    from helix_cli.store.engine import resolve_url
    url = resolve_url(db)
    try:
        make_url(url)
    except (ArgumentError, ValueError) as exc:
        raise UserError(f"--db {url!r}: not a database URL ({_short(exc)}); allowed: a "
                        "SQLAlchemy URL such as sqlite:///db/helix.sqlite or "
                        "postgresql://user@host/dbname, or a SQLite file path") from None
    return url


def _repo(db: str | None, create: bool = True):
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError

    from helix_cli.store.engine import make_engine, sqlite_path
    from helix_cli.store.repository import Repository
    url = _db_url(db)
    path = sqlite_path(url)
    if not create and path is not None and not path.exists():
        raise _fail(f"no database at {path} (run `helix run` first, or pass --db)", 2)
    from helix_cli.store.errors import StoreError
    try:
        return Repository(make_engine(url, create=True))
    except StoreError as exc:  # newer schema, missing driver, not a helix database
        raise _fail(str(exc), 2)
    except (NoSuchModuleError, ArgumentError) as exc:
        raise _fail(f"--db {url!r}: {_short(exc)} (unknown database dialect or driver; "
                    "allowed: sqlite:///FILE, postgresql://..., or a SQLite file path)", 2)
    except Exception as exc:  # noqa: BLE001 - any driver error is reported the same way
        raise _fail(f"cannot open database {url}: {_short(exc)}", 1)


def _add(table: Table, *cells) -> None:
    """Add a row of plain text (no rich markup: '[m]' stays '[m]')."""
    table.add_row(*(Text(str(c)) for c in cells))


def _g(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        if not math.isfinite(x):
            return str(x)
        return f"{x:.{digits}g}"
    return str(x)


# ---------------------------------------------------------------------------- run
@app.command()
def run(ctx: typer.Context,
        experiment: Path = typer.Argument(..., help="Experiment file (YAML)."),
        db: Optional[str] = typer.Option(None, "--db", help=DB_HELP),
        workers: int = typer.Option(1, "--workers", "-w",
                                    help="Parallel worker processes (1 = in this process)."),
        dask_scheduler: Optional[str] = typer.Option(
            None, "--dask-scheduler", help="Run on a dask.distributed cluster, e.g. "
            "tcp://host:8786 (needs the dask extra)."),
        retry_failed: bool = typer.Option(False, "--retry-failed",
                                          help="Run failed points again (new attempt)."),
        force: bool = typer.Option(False, "--force", help="Recompute completed points too. "
                                   "The old rows are archived (kept, archived=1)."),
        discard_old: bool = typer.Option(False, "--discard-old", help="With --force: delete "
                                         "the old rows and their samples instead of archiving."),
        dry_run: bool = typer.Option(False, "--dry-run", help="Show the plan; run nothing."),
        yes: bool = typer.Option(False, "--yes", "-y", help="Run even a sweep of more than "
                                 "10000 points or runs whose estimated memory exceeds the "
                                 "machine's (otherwise refused before anything is written)."),
        max_points: Optional[int] = typer.Option(
            None, "--max-points", help="Allow sweeps of up to this many points (default "
            "10000) without --yes."),
        progress_every: float = typer.Option(
            30.0, "--progress-every", metavar="SECONDS", help="When stderr is not a terminal "
            "(batch jobs): a progress line with runs done/total and an ETA this often.")):
    """Run every sweep point of an experiment file that is not completed yet (resume)."""
    from helix_cli.runner import RunOptions, run_experiment
    # A caller of the app may inject another solver: app(args, obj={"solver": fn});
    # None = helix_cli.driver.simulate (chosen by run_experiment).
    solver = ctx.obj.get("solver") if isinstance(ctx.obj, dict) else None
    # ... and another analysis of stability points: obj={"stability": fn} (None =
    # helix_cli.runner.stability.point_omega_b)
    stability = ctx.obj.get("stability") if isinstance(ctx.obj, dict) else None
    if workers < 1:
        raise _fail(f"--workers = {workers}: must be >= 1", 2)
    if max_points is not None and max_points < 1:
        raise _fail(f"--max-points = {max_points}: must be >= 1", 2)
    if discard_old and not force:
        raise _fail("--discard-old only makes sense with --force", 2)
    if not (math.isfinite(progress_every) and progress_every > 0):
        raise _fail(f"--progress-every = {progress_every}: must be a number of seconds > 0", 2)
    exp = _resolve(experiment, workers=workers, max_points=max_points, yes=yes,
                   strict_limits=True)
    _print_warnings(exp)
    from helix_cli.protocols.build import build_experiment
    build_experiment(exp)   # a point that cannot be run (UserError, exit 2) before any write
    repo = _repo(db)
    err = _err()
    opts = RunOptions(workers=workers, retry_failed=retry_failed, force=force,
                      discard_old=discard_old, dask_scheduler=dask_scheduler, dry_run=dry_run)
    if force:
        err.print("--force: completed points are recomputed; their old rows are "
                  + ("DELETED with their samples (--discard-old)" if discard_old else
                     "archived (kept with archived=1, hidden from `helix runs` without --all)"),
                  markup=False)
    progress_ctx = None
    state = {}
    if sys.stderr.isatty() and not dry_run:
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn)
        progress_ctx = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                                MofNCompleteColumn(), TimeElapsedColumn(), console=err,
                                transient=False)

    def log(msg: str) -> None:
        (progress_ctx.console if progress_ctx else err).print(msg, markup=False)

    batch = None
    if progress_ctx is None and not dry_run:
        from helix_cli.runner.progress import BatchProgress
        batch = BatchProgress(progress_every, log)

    def on_plan(planned, round: int = 0):
        todo = sum(p.todo for p in planned)
        skipped = len(planned) - todo
        what = f"adaptive round {round}: {len(planned)} new runs" if round else \
            f"{len(planned)} runs"
        log(f"experiment '{exp.name}': {what}, {todo} to do, {skipped} skipped")
        for p in planned:
            if p.action.startswith("skip") and p.action != "skip-completed":
                log(f"  skip [{p.plan.label()}]: {p.note}")
        state["total"] = state.get("total", 0) + todo
        if batch:
            batch.planned(todo)
        if progress_ctx and "task" in state:
            progress_ctx.update(state["task"], total=state["total"])
        elif progress_ctx:
            state["task"] = progress_ctx.add_task(exp.name, total=todo)

    def progress(outcome):
        if batch:
            batch.finished(outcome.run_id)
        if progress_ctx and "task" in state:
            progress_ctx.advance(state["task"])
            task = state.pop(("run", outcome.run_id), None)
            if task is not None:
                progress_ctx.remove_task(task)

    def on_data(run_id, label, t, duration):
        if batch:
            batch.data(run_id, t, duration)
        if not progress_ctx:
            return
        key = ("run", run_id)
        if key not in state:
            state[key] = progress_ctx.add_task(f"  run {run_id} (t, s)", total=duration)
        progress_ctx.update(state[key], completed=min(t, duration))

    try:
        if progress_ctx:
            progress_ctx.start()
        if batch:
            batch.start()
        report = run_experiment(exp, repo, opts, log=log, progress=progress, on_plan=on_plan,
                                on_data=on_data, solver=solver, stability=stability)
    except RuntimeError as exc:
        raise _fail(str(exc), 1)
    finally:
        if progress_ctx:
            progress_ctx.stop()
        if batch:
            batch.stop()
    if dry_run:
        t = Table(title=f"plan for {exp.name} (dry run)")
        for c in ("run_key", "point", "action", "note"):
            t.add_column(c)
        for p in report.planned:
            _add(t, p.plan.run_key[:12], p.plan.label(), p.action, p.note)
        _out().print(t)
        n_adaptive = sum(getattr(pt.protocol, "adaptive", None) is not None for pt in exp.points)
        if n_adaptive:
            _out().print(f"{n_adaptive} point(s) choose further omega values automatically "
                         "after these runs (protocol.adaptive): the plan shows round 0 only",
                         markup=False)
        raise typer.Exit(0)
    out = _out()
    n_skip = sum(p.action == "skip-completed" for p in report.planned)
    out.print(f"{exp.name}: {report.count('completed')} completed, {report.count('failed')} "
              f"failed, {report.count('interrupted')} interrupted, {n_skip} already completed "
              f"(skipped), {len(report.planned)} runs in the experiment", markup=False)
    if report.held_elsewhere:
        err.print(f"{len(report.held_elsewhere)} run(s) are held by another live helix "
                  "process and were left to it", markup=False)
    if report.interrupted_by_user:
        err.print("interrupted: running runs were marked 'interrupted'; `helix run` again "
                  "resumes them", markup=False)
    raise typer.Exit(report.exit_code)


# --------------------------------------------------------------------------- runs
@app.command()
def runs(db: Optional[str] = typer.Option(None, "--db", help=DB_HELP),
         experiment: Optional[str] = typer.Option(None, "--experiment", "-e",
                                                  help="Only this experiment (name)."),
         status: Optional[str] = typer.Option(None, "--status", help="pending | running | "
                                              "completed | failed | interrupted"),
         all_: bool = typer.Option(False, "--all", help="Include archived attempts."),
         limit: Optional[int] = typer.Option(None, "--limit", min=1, max=2**63 - 1,
                                             help="At most this many rows."),
         wide: bool = typer.Option(False, "--wide", help="All columns (geometry, wall time, "
                                   "full messages); the default fits 100 columns.")):
    """A table of runs and their status."""
    from rich import box

    from helix_cli.store.models import RUN_STATUSES
    if status and status not in RUN_STATUSES:
        raise _fail(f"--status {status!r}: allowed {', '.join(RUN_STATUSES)}", 2)
    repo = _repo(db, create=False)
    rows = repo.list_runs(experiment, status, all_, limit)
    t = Table(title=f"runs ({len(rows)})", box=None if not wide else box.HEAVY_HEAD,
              header_style="bold", pad_edge=wide)
    # (name, max width in the default view or None = natural, only in --wide)
    cols = [("id", None, False), ("experiment", 16, False), ("run_key", None, False),
            ("status", None, False), ("omega_bar", None, False), ("D_bar", None, False),
            ("pitch_ratio", None, True), ("radius_ratio", None, True),
            ("samples", None, False), ("wall_s", None, True), ("buckled", None, False),
            ("tau_bar", None, False), ("message", None, False)]
    shown = [c for c, _, only_wide in cols if wide or not only_wide]
    found = repo.results_for([r.id for r, _ in rows])
    results = {r.id: found.get(r.id) for r, _ in rows}
    table_rows = []
    for r, name in rows:
        res = results[r.id]
        msg = (r.message or "").splitlines()[0][:60] if r.message else ""
        table_rows.append({
            "id": str(r.id), "experiment": name,
            "run_key": r.run_key[:12] if wide else r.run_key[:8],
            "status": r.status + (" (archived)" if r.archived else ""),
            "omega_bar": _g(r.omega_bar),
            "D_bar": _g(r.wall_distance_ratio) if r.wall_distance_ratio is not None else "none",
            "pitch_ratio": _g(r.pitch_ratio), "radius_ratio": _g(r.radius_ratio),
            "samples": _g(r.n_samples), "wall_s": _g(r.wall_seconds, 3),
            "buckled": _g(res.buckled) if res else "-",
            "tau_bar": _g(res.tau_bar) if res else "-", "message": msg})
    limits = {c: w for c, w, _ in cols}
    if not wide:  # the message column takes what is left of 100 columns (2 between columns)
        natural = {c: max([len(c)] + [min(len(row[c]), limits[c] or 999) for row in table_rows])
                   for c in shown}
        used = sum(natural[c] for c in shown if c != "message") + 2 * (len(shown) - 1)
        limits["message"] = max(12, 100 - used)
    for c in shown:  # long messages wrap onto more lines rather than widen the table
        t.add_column(c, overflow="fold" if wide or c == "message" else "ellipsis",
                     no_wrap=not wide and c != "message", max_width=None if wide else limits[c])
    for row in table_rows:
        _add(t, *(row[c] for c in shown))
    out = _out()
    out.print(t, width=None if wide or out.width < 100 else 100)


# --------------------------------------------------------------------------- groups
@app.command()
def groups(db: Optional[str] = typer.Option(None, "--db", help=DB_HELP),
           experiment: Optional[str] = typer.Option(None, "--experiment", "-e",
                                                    help="Only this experiment (name)."),
           refresh: bool = typer.Option(False, "--refresh",
                                        help="Recompute from the stored runs first.")):
    """Per-group omega_b, C_tau and F_M (the table group_results).

    One row per geometry and D_bar of each experiment, as the figures draw them."""
    from helix_cli.analysis.groups import refresh_groups
    repo = _repo(db, create=True if refresh else False)
    names = [e.name for e in repo.list_experiments()]
    if experiment is not None and experiment not in names:
        raise _fail(f"--experiment {experiment!r}: no such experiment (have: "
                    f"{', '.join(names) or 'none'})", 2)
    chosen = [experiment] if experiment else names
    if refresh:
        for name in chosen:
            refresh_groups(repo, name)
    t = Table(title="group_results")
    for c in ("experiment", "lambda/l", "r_h/l", "D_bar", "runs", "omega_bar_b", "ci95 %",
              "method", "C_tau", "F_M_bar", "at omega_bar", "flags"):
        t.add_column(c, overflow="fold")
    rows = [g for name in sorted(chosen) for g in sorted(
        repo.group_summaries(name), key=lambda g: (g.pitch_ratio is None, g.pitch_ratio or 0,
                                                   g.radius_ratio is None, g.radius_ratio or 0,
                                                   g.wall_distance_ratio is None,
                                                   g.wall_distance_ratio or 0))]
    for g in rows:
        name = g.experiment
        rel = (100 * g.omega_b_ci95 / g.omega_b if g.omega_b and g.omega_b_ci95 is not None
               else None)
        _add(t, name, _g(g.pitch_ratio), _g(g.radius_ratio),
             "inf" if g.wall_distance_ratio is None else _g(g.wall_distance_ratio),
             str(g.n_runs), _g(g.omega_bar_b, 5), _g(rel, 2), g.omega_b_method or "-",
             _g(g.C_tau), _g(g.F_M_bar), _g(g.F_M_omega_bar, 5), str(len(g.flags or [])))
    _out().print(t)


# --------------------------------------------------------------------- convergence
@app.command()
def convergence(db: Optional[str] = typer.Option(None, "--db", help=DB_HELP),
                experiment: Optional[str] = typer.Option(None, "--experiment", "-e",
                                                         help="Only this experiment (name)."),
                fmt: str = typer.Option("table", "--format", "-f", help="table | csv"),
                out_path: Optional[Path] = typer.Option(None, "--out", "-o",
                                                        help="Write here instead of stdout."),
                refresh: bool = typer.Option(False, "--refresh",
                                             help="Recompute from the stored runs first.")):
    """Richardson estimates of converged steady observables (numerics.richardson).

    One row per convergence set (runs that differ only in N) and observable: the value at the
    finest N, the extrapolated X_inf, the error |X_fine - X_inf| and the order p used
    (run_results.extra['richardson'], docs/analysis.md "Converged observables")."""
    from helix_cli.analysis.richardson import ROW_COLUMNS, estimate_rows, refresh_richardson
    if fmt not in ("table", "csv"):
        raise _fail(f"--format {fmt!r}: allowed table, csv", 2)
    if out_path is not None:
        _check_out_file(out_path)
    repo = _repo(db, create=False)
    names = [e.name for e in repo.list_experiments()]
    if experiment is not None and experiment not in names:
        raise _fail(f"--experiment {experiment!r}: no such experiment (have: "
                    f"{', '.join(names) or 'none'})", 2)
    if refresh:
        for name in [experiment] if experiment else names:
            refresh_richardson(repo, name)
    rows = estimate_rows(repo, experiment)
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(ROW_COLUMNS)
        for row in rows:
            w.writerow(["" if row[c] is None else (repr(row[c]) if isinstance(row[c], float)
                                                   else row[c]) for c in ROW_COLUMNS])
        text = buf.getvalue()
        if out_path is None:
            sys.stdout.write(text)
        else:
            _write_out(out_path, text)
        return
    t = Table(title=f"richardson estimates ({len(rows)} rows)")
    for c in ("experiment", "run", "N", "omega_bar", "D_bar", "observable", "X(N_fine)",
              "X_inf", "error", "rel. error", "p"):
        t.add_column(c, overflow="fold")
    for r in rows:
        if r["skipped"]:
            _add(t, r["experiment"], str(r["run_id"]), "-", _g(r["omega_bar"]),
                 _g(r["D_bar"]) if r["D_bar"] is not None else "none", "skipped: "
                 + r["skipped"], "-", "-", "-", "-", "-")
            continue
        rel = None if r["rel_error"] is None else f"{100 * r['rel_error']:.3g} %"
        _add(t, r["experiment"], r["run_ids"], r["n_nodes"], _g(r["omega_bar"]),
             _g(r["D_bar"]) if r["D_bar"] is not None else "none", r["observable"],
             _g(r["value_fine"], 6), _g(r["x_inf"], 6), _g(r["error"], 3), rel or "-",
             f"{r['order']:.3g} ({r['order_source']})")
    if out_path is None:
        _out().print(t)
    else:
        con = Console(file=io.StringIO(), width=200, highlight=False)
        con.print(t)
        _write_out(out_path, con.file.getvalue())


# --------------------------------------------------------------------------- show
def sparkline(y, width: int = 60) -> str:
    """Unicode sparkline of y resampled to `width` bins (bin means)."""
    import numpy as np
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    if y.size == 0:
        return "(no data)"
    bins = np.array_split(y, min(width, y.size))
    m = np.array([b.mean() for b in bins])
    lo, hi = float(m.min()), float(m.max())
    if hi - lo <= 1e-12 * max(1.0, abs(hi)):
        return SPARK[3] * len(m)
    idx = np.clip(((m - lo) / (hi - lo) * (len(SPARK) - 1)).round().astype(int), 0,
                  len(SPARK) - 1)
    return "".join(SPARK[i] for i in idx)


@app.command()
def show(run_ref: str = typer.Argument(..., metavar="RUN", help="Run id or run_key prefix."),
         db: Optional[str] = typer.Option(None, "--db", help=DB_HELP),
         png: Optional[Path] = typer.Option(None, "--png", help="Also write a one-page "
                                            "picture of the run (rod, h_bar, F_p, strains).")):
    """Parameters, results and a sparkline summary of h_bar and F_p of one run.

    With --png, also a one-page picture (rod, h_bar, F_p, strains)."""
    if png is not None:
        _show_png(run_ref, png, db)
    from helix_cli.store.repository import RunNotFound
    repo = _repo(db, create=False)
    try:
        r, name = repo.find_run(run_ref)
    except RunNotFound as exc:
        raise _fail(str(exc), 2)
    out = _out()
    p = r.params
    out.print(f"run {r.id}  experiment {name}  status {r.status}"
              + (" (archived)" if r.archived else "") + f"  attempt {r.attempt}", markup=False)
    out.print(f"run_key {r.run_key}", markup=False)
    if r.coords:
        out.print("sweep point: " + ", ".join(f"{k}={v!r}" for k, v in r.coords.items()),
                  markup=False)
    t = Table(title="parameters")
    for c in ("quantity", "SI", "normalized"):
        t.add_column(c)
    rod, pr, sc = p["rod"], p["protocol"], p["scales"]
    _add(t, "time scale mu l^4/EI [s]", _g(sc["time"], 6), "1")
    _add(t, "E [Pa]", _g(rod["young_modulus"], 6), "")
    _add(t, "r0 [m]", _g(rod["cross_section_radius"], 6), "")
    _add(t, "l [m]", _g(rod["axial_length"], 6), "1")
    _add(t, "pitch lambda [m]", _g(rod["pitch"], 6), _g(rod["pitch_ratio"], 6))
    _add(t, "helix radius r_h [m]", _g(rod["helix_radius"], 6), _g(rod["radius_ratio"], 6))
    w = p.get("wall")
    _add(t, "wall D [m]", _g(w["distance"], 6) if w else "none",
              _g(w["distance_ratio"], 6) if w else "inf")
    _add(t, "omega [rad/s]", _g(r.omega, 6), _g(r.omega_bar, 6))
    _add(t, "duration [s]", _g(pr.get("duration"), 6), _g(pr.get("duration_bar"), 6))
    _add(t, "protocol", pr["kind"], "")
    _add(t, "nodes N", _g(r.n_nodes) if r.n_nodes else str(p["numerics"]["nodes"]), "")
    _add(t, "dt [s]", _g(r.dt, 6) if r.dt else str(p["numerics"]["dt"]), "")
    out.print(t)
    out.print(f"host {r.host}  pid {r.pid}  worker {r.worker}  wall {_g(r.wall_seconds, 4)} s  "
              f"steps {_g(r.n_steps)}  samples {_g(r.n_samples)}  snapshots "
              f"{repo.count_snapshots(r.id)}  stopped {r.stopped or '-'}", markup=False)
    if r.message:
        out.print("message: " + r.message.strip(), markup=False)
    prov = r.provenance or {}
    if r.helix_version or prov:
        dirty = {True: " (dirty)", False: "", None: ""}[r.git_dirty]
        pk = prov.get("packages") or {}
        out.print(f"made by helix {r.helix_version or '-'}  git {r.git_commit or '-'}{dirty}  "
                  f"Python {r.python_version or '-'}  on {prov.get('host', '-')} pid "
                  f"{prov.get('pid', '-')}", markup=False)
        out.print("packages " + "  ".join(f"{k} {v}" for k, v in pk.items()), markup=False)
    else:
        out.print("provenance: not recorded (run planned by helix before schema 3)",
                  markup=False)
    res = repo.result(r.id)
    if r.protocol_kind == "stability":
        _show_stability(out, repo, r.id, res)
        return
    if res is not None:
        t = Table(title="results")
        t.add_column("quantity")
        t.add_column("value")
        for k in ("buckled", "tau", "tau_bar", "steady_t_start", "steady_t_end", "n_steady",
                  "f_p_mean", "f_p_std", "f_p_bar_mean", "f_p_bar_std", "h_bar_mean",
                  "h_bar_std", "f_p_max", "f_p_bar_max", "h_bar_min", "inversion_error_mean"):
            _add(t, k, _g(getattr(res, k), 6))
        out.print(t)
    a = repo.sample_arrays(r.id)
    if a["t"].size:
        import numpy as np
        out.print(f"h_bar  {sparkline(a['h_bar'])}  [{_g(np.nanmin(a['h_bar']))}, "
                  f"{_g(np.nanmax(a['h_bar']))}]", markup=False)
        out.print(f"F_p    {sparkline(a['f_p'])}  [{_g(np.nanmin(a['f_p']))}, "
                  f"{_g(np.nanmax(a['f_p']))}] N", markup=False)
        out.print(f"t      0 .. {_g(a['t'][-1])} s (t_bar {_g(a['t_bar'][-1])})", markup=False)
    else:
        out.print("no samples", markup=False)


def _show_stability(out, repo, run_id: int, res) -> None:
    """`helix show` of a stability run: omega_b and its evaluated omegas (stability_results)."""
    if res is not None and res.omega_bar_b_stability is not None:
        out.print(f"omega_bar_b = {_g(res.omega_bar_b_stability, 6)} +- "
                  f"{_g(res.omega_bar_b_stability_err, 3)} (omega_b = "
                  f"{_g(res.omega_b_stability, 6)} rad/s; half the final Brent bracket)",
                  markup=False)
    ev = repo.stability_results(run_id)
    t = Table(title=f"stability_results ({len(ev)} evaluated omegas)")
    for c in ("omega_bar", "sigma_bar", "|mu_1|", "arg mu_1", "orbit residual", "products",
              "wall s", "taken over"):
        t.add_column(c)
    import cmath
    for e in ev:
        mu = e.multipliers[0] if e.multipliers else None
        _add(t, _g(e.omega_bar, 6), _g(e.sigma_bar, 4), _g(None if mu is None else abs(mu), 6),
             _g(None if mu is None else cmath.phase(mu), 3), _g(e.orbit_residual, 2),
             _g(e.products), _g(e.wall_seconds, 3), "yes" if e.reused else "")
    out.print(t)


# ------------------------------------------------------------------------- export
@app.command()
def export(run_ref: str = typer.Argument(..., metavar="RUN", help="Run id or run_key prefix."),
           fmt: str = typer.Option("csv", "--format", "-f", help="csv | json | vtk"),
           out_path: Optional[Path] = typer.Option(None, "--out", "-o",
                                                   help="Write here instead of stdout."),
           db: Optional[str] = typer.Option(None, "--db", help=DB_HELP)):
    """Export one run: its samples as CSV or JSON, or its snapshots for ParaView (vtk).

    Floats are written exactly (repr). --format vtk writes a .pvd time series into the
    folder --out (docs/visualization.md)."""
    from helix_cli.store.repository import SAMPLE_COLUMNS, RunNotFound
    if fmt not in ("csv", "json", "vtk"):
        raise _fail(f"--format {fmt!r}: allowed csv, json, vtk", 2)
    if fmt == "vtk":
        _export_vtk(run_ref, out_path, db)
        return
    if out_path is not None:
        _check_out_file(out_path)
    repo = _repo(db, create=False)
    try:
        r, name = repo.find_run(run_ref)
    except RunNotFound as exc:
        raise _fail(str(exc), 2)
    rows = repo.sample_rows(r.id)
    buf = io.StringIO()
    if fmt == "csv":
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(("run_id",) + SAMPLE_COLUMNS)
        for row in rows:
            w.writerow([r.id] + ["" if row[c] is None else repr(row[c]) for c in SAMPLE_COLUMNS])
    else:
        json.dump({"run_id": r.id, "experiment": name, "run_key": r.run_key, "status": r.status,
                   "params": r.params, "samples": rows}, buf)
        buf.write("\n")
    if out_path is None:
        sys.stdout.write(buf.getvalue())
    else:
        _write_out(out_path, buf.getvalue())
        _err().print(f"wrote {len(rows)} samples of run {r.id} to {out_path}", markup=False)


# ------------------------------------------------------------------------- report
@app.command()
def report(figure: str = typer.Option(..., "--figure", help="Figure id of the paper, e.g. 5, "
                                      "S5 or fig7 (the list: docs/report.md)."),
           db: Optional[str] = typer.Option(None, "--db", help=DB_HELP),
           out: Path = typer.Option(Path("out"), "--out", help="Output folder."),
           reference: Optional[str] = typer.Option(
               None, "--reference", help="Figs. 6-8: reference of the shifts, 'no_wall' or a "
               "D_bar value (default: the paper's)."),
           experiment: Optional[list[str]] = typer.Option(
               None, "--experiment", help="Experiment name(s) to read instead of the figure's "
               "defaults (repeatable), e.g. --experiment wall-shifts."),
           partial: bool = typer.Option(
               False, "--partial", help="Draw what the database holds even when runs are "
               "missing (the exit code stays 1)."),
           method: Optional[str] = typer.Option(
               None, "--method", help="Figs. 7 and 8: omega_b of the tau-fit, of the "
               "stability analysis, or both overlaid: tau | stability | both (default: tau "
               "when present, else stability).")):
    """Make a figure of the paper from the database (never reruns a simulation)."""
    from helix_cli.report import FIGURE_IDS, FIGURES, METHOD_FIGURES, make_figure, normalize_id
    from helix_cli.report.wall_shifts import METHODS
    from helix_cli.store.engine import sqlite_path
    fid = normalize_id(figure)
    if fid not in FIGURES:
        raise _fail(f"--figure {figure!r}: allowed {', '.join(FIGURE_IDS)}", 2)
    if method is not None and method not in METHODS:
        raise _fail(f"--method {method!r}: allowed {', '.join(METHODS)}", 2)
    if method is not None and fid not in METHOD_FIGURES:
        raise _fail(f"--method {method!r}: only figures {', '.join(METHOD_FIGURES)} take it, "
                    f"not --figure {figure}", 2)
    if reference is not None:
        from helix_cli.report.wall_shifts import parse_reference
        try:
            ref = parse_reference(reference, None)
        except ValueError:
            ref = None
        if ref is None or (ref != "no_wall" and not (math.isfinite(ref) and ref > 0)):
            raise _fail(f"--reference {reference!r}: allowed no_wall or a D_bar value > 0 "
                        "(e.g. 0.342)", 2)
    if FIGURES[fid].experiments:  # Fig. 2 is computed from the image system alone
        path = sqlite_path(_db_url(db))
        if path is not None and not path.exists():
            raise _fail(f"no database at {path} (run `helix run` first, or pass --db)", 2)
        _repo(db, create=False)  # a bad URL, a missing driver or a newer schema: exit 2 here
    _check_out_dir(out)
    try:
        res = make_figure(fid, _db_url(db), out, reference,
                          experiments=list(experiment) if experiment else None,
                          partial=partial, method=method)
    except OSError as exc:  # the folder was checked above: a full disk, a file in the way
        raise _fail(f"--out {out}: cannot write Fig. {fid}: {exc.strerror or exc}"
                    + (f" ({exc.filename})" if exc.filename else ""),
                    1 if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EIO) else 2) from None
    raise typer.Exit(res.status)


# ----------------------------------------------------------------------- validate
@app.command()
def validate(experiment: Path = typer.Argument(..., help="Experiment file (YAML).")):
    """Check an experiment file without running it; print the resolved parameters."""
    from helix_cli.protocols.build import build_experiment
    exp = _resolve(experiment, strict_limits=False)
    _print_warnings(exp)
    plans = build_experiment(exp)
    out = _out()
    out.print(f"{experiment}: valid. experiment '{exp.name}': {len(exp.points)} sweep "
              f"point(s), {len(plans)} run(s), {len(exp.warnings)} warning(s)", markup=False)
    p = exp.points[0].to_json()
    rod, fl, sc, num, outp = p["rod"], p["fluid"], p["scales"], p["numerics"], p["output"]
    t = Table(title="resolved parameters" + (" (first sweep point)" if len(exp.points) > 1
                                             else ""))
    for c in ("quantity", "symbol", "SI value", "unit", "normalized"):
        t.add_column(c)
    row = lambda *a: _add(t, *[_g(x, 6) if not isinstance(x, str) else x for x in a])  # noqa: E731
    row("Young's modulus", "E", rod["young_modulus"], "Pa", "")
    row("shear modulus", "G", rod["shear_modulus"], "Pa", f"nu = {_g(rod['poisson_ratio'], 4)}")
    row("rod density", "rho_r", rod["density"], "kg/m^3", "")
    row("cross-section radius", "r0", rod["cross_section_radius"], "m",
        rod["cross_section_radius"] / rod["axial_length"])
    row("axial length", "l", rod["axial_length"], "m", 1.0)
    row("pitch", "lambda", rod["pitch"], "m", rod["pitch_ratio"])
    row("helix radius", "r_h", rod["helix_radius"], "m", rod["radius_ratio"])
    row("contour length", "L", rod["contour_length"], "m",
        rod["contour_length"] / rod["axial_length"])
    row("bending stiffness", "EI", rod["EI"], "N m^2", "")
    row("twisting stiffness", "GJ", rod["GJ"], "N m^2", "")
    row("viscosity", "mu", fl["viscosity"], "Pa s", "")
    row("fluid density", "rho_m", fl["density"], "kg/m^3", "")
    row("time scale", "mu l^4/EI", sc["time"], "s", 1.0)
    row("force scale", "EI/l^2", sc["force"], "N", 1.0)
    w = p["wall"]
    if w:
        row("wall distance", "D", w["distance"], "m", w["distance_ratio"])
        row("clearance", "D - r_h", w["clearance"], "m",
            f"{w['clearance'] / rod['cross_section_radius']:.3g} r0")
    else:
        row("wall distance", "D", "none (no wall)", "", "inf")
    pr = p["protocol"]
    for k in ("omega", "omega_start", "omega_end", "rate"):
        if pr.get(k) is not None:
            unit = "rad/s^2" if k == "rate" else "rad/s"
            nb = pr.get(k.replace("omega", "omega_bar") if k != "rate" else "rate_bar")
            row(k, k, pr[k], unit, nb)
    if pr["kind"] == "buckling_time":
        row("omegas", "omega", ", ".join(_g(x) for x in pr["omegas"]), "rad/s",
            ", ".join(_g(x) for x in pr["omega_bars"]))
        row("buckling threshold", "h_bar", pr["threshold"], "", "")
    if pr["kind"] == "stability":
        row("bracket of omega_b", "omega", " .. ".join(_g(x) for x in pr["omega_range"]),
            "rad/s", " .. ".join(_g(x) for x in pr["omega_bar_range"]))
        row("relative precision", "target", pr["target"], "", "")
    else:
        row("duration", "t", pr["duration"], "s", pr["duration_bar"])
    row("Reynolds number", "Re", pr.get("reynolds_max"), "", "")
    nodes = num["nodes"]
    row("nodes", "N", f"{num['n_nodes_estimate']}" + (" (auto: paper's rule)"
                                                     if nodes == "auto" else ""), "", "")
    row("edge length", "Delta", num["edge_length"], "m", num["edge_length"] / rod["axial_length"])
    row("paper's edge", "r0 sqrt(e)", rod["paper_edge_length"], "m", "")
    row("time step", "dt", num["dt"] if num["dt"] != "auto" else "auto", "s",
        num["dt_bar"] if num["dt_bar"] is not None else "")
    row("coupling / hydrodynamics", "", f"{num['coupling']} / {num['hydrodynamics']}", "", "")
    row("force basis (N*/N)", "", f"{num['force_basis']} ({_g(num['reduced_ratio'], 3)})", "", "")
    row("sample every", "", outp["sample_every"], "s", outp["sample_every_bar"])
    if outp["snapshot_every"]:
        row("snapshot every", "", outp["snapshot_every"], "s", outp["snapshot_every_bar"])
    out.print(t)
    if len(plans) > 1:
        t = Table(title="runs")
        for c in ("#", "run_key", "point", "omega [rad/s]", "omega_bar", "D_bar"):
            t.add_column(c)
        for i, pl in enumerate(plans):
            d = pl.columns["wall_distance_ratio"]
            _add(t, str(i), pl.run_key[:12], pl.label(), _g(pl.columns["omega"], 6),
                      _g(pl.columns["omega_bar"], 6), "none" if d is None else _g(d, 6))
        out.print(t)


# ------------------------------------------------------------------------- schema
@app.command()
def schema(out_path: Optional[Path] = typer.Option(None, "--out", "-o",
                                                   help="Write here instead of stdout.")):
    """Print the JSON Schema of an experiment file."""
    from helix_cli.config.schema import json_schema
    if out_path is not None:
        _check_out_file(out_path)
    text = json.dumps(json_schema(), indent=2) + "\n"
    if out_path is None:
        sys.stdout.write(text)
    else:
        _write_out(out_path, text)


# ---------------------------------------------------------------------- viz commands
def _viz(fn, *args, **kwargs):
    """Call a helix_cli.viz function (its VizError is a UserError: exit 2 in the handler)."""
    return fn(*args, **kwargs)


def _viz_run(run_ref: str, db: str | None, snapshots: bool = True):
    from helix_cli.viz.source import load_run, open_repo
    return _viz(lambda: load_run(open_repo(db), run_ref, snapshots=snapshots))


def _export_vtk(run_ref: str, out_dir: Optional[Path], db: str | None) -> None:
    from helix_cli.viz.vtk import export_vtk
    if out_dir is None:
        raise _fail("--format vtk needs --out DIR (a folder for the .pvd and its pieces)", 2)
    run = _viz_run(run_ref, db)
    paths = _viz(export_vtk, run, out_dir)
    _err().print(f"wrote {paths[0]} ({len(run.snapshots)} snapshots of run {run.id}"
                 + (", wall.vtu" if run.wall is not None else ", no wall") + ")",
                 markup=False)


def _frame_progress(label: str):
    """(callback(i, n), stop()) drawing a rich progress bar on stderr (a terminal only)."""
    if not sys.stderr.isatty():
        return None, lambda: None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn
    prog = Progress("{task.description}", BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), console=_err(), transient=True)
    prog.start()
    task = prog.add_task(label, total=None)

    def cb(i: int, n: int) -> None:
        prog.update(task, completed=i, total=n)
    return cb, prog.stop


@app.command()
def animate(run_ref: str = typer.Argument(..., metavar="RUN", help="Run id or run_key prefix."),
            out: Path = typer.Option(..., "--out", "-o", help="run.gif (Pillow) or run.mp4 "
                                     "(needs ffmpeg: pip install 'helix-sim[video]')."),
            color: str = typer.Option("bend_strain", "--color", help="Colour of the rod: "
                                      "bend_strain | twist_strain | stretch_strain | force | "
                                      "arc_length."),
            frames: Optional[int] = typer.Option(None, "--frames", help="Number of frames, "
                                                 "evenly spaced (default: one per snapshot)."),
            fps: float = typer.Option(10.0, "--fps", help="Frames per second."),
            dpi: int = typer.Option(80, "--dpi", help="Resolution (the GIF is 9 x 4.2 in)."),
            db: Optional[str] = typer.Option(None, "--db", help=DB_HELP)):
    """Animate a run as a GIF or MP4, one frame per stored snapshot.

    The rod in 3-D over the wall, coloured by --color, beside h_bar(t_bar) and
    F_bar_p(t_bar) with a moving cursor."""
    from helix_cli.viz.animate import animate as _animate
    from helix_cli.viz.animate import check_output, frame_indices
    from helix_cli.viz.fields import check_color
    _viz(check_output, out, fps)
    run = _viz_run(run_ref, db)
    _viz(run.require_snapshots)
    _viz(check_color, run, color)
    n = len(_viz(frame_indices, len(run.snapshots), frames))
    cb, stop = _frame_progress(f"rendering {n} frames")
    try:
        _viz(_animate, run, out, color=color, frames=frames, fps=fps, dpi=dpi, progress=cb)
    finally:
        stop()
    _err().print(f"wrote {out} ({n} frames of run {run.id}, {fps:g} fps)", markup=False)


@app.command()
def flow(run_ref: str = typer.Argument(..., metavar="RUN", help="Run id or run_key prefix."),
         t_bar: float = typer.Option(..., "--t-bar", help="Time t_bar; the nearest stored "
                                     "snapshot (within 0.05) is used."),
         plane: str = typer.Option("x=0.5", "--plane", help="AXIS=VALUE in units of l, "
                                   "e.g. x=0.5 (the plane of Fig. 3b), y=0 or z=0.2."),
         out: Path = typer.Option(..., "--out", "-o", help="Output folder (.vti, .csv, .png)."),
         n: int = typer.Option(91, "--n", help="Grid points along the first in-plane axis."),
         db: Optional[str] = typer.Option(None, "--db", help=DB_HELP)):
    """The flow on a plane around one stored snapshot, as VTK image data, CSV and PNG.

    The Stokeslet + image sum of Eq. 17 with the snapshot's node forces, the computation of
    Fig. 3b (helix report --figure 3)."""
    from helix_cli.viz.flow import flow_plane, parse_plane
    _viz(parse_plane, plane)
    run = _viz_run(run_ref, db)
    paths, fl = _viz(flow_plane, run, t_bar, plane, out, n=n)
    _err().print(f"wrote {', '.join(str(p) for p in paths)} (snapshot t_bar = "
                 f"{fl['snapshot']['t_bar']:.4g}, max u_bar {_nanmax(fl['u_bar']):.4g})",
                 markup=False)


def _nanmax(a) -> float:
    import numpy as np
    v = np.asarray(a)[np.isfinite(a)]
    return float(v.max()) if v.size else float("nan")


def _show_png(run_ref: str, png: Path, db: str | None) -> None:
    from helix_cli.viz.picture import run_picture
    run = _viz_run(run_ref, db)
    _viz(run_picture, run, png)
    _err().print(f"wrote {png}", markup=False)
