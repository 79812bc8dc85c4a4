"""Checks of a whole experiment beyond the schema: sweep size, estimated memory, finite
resolved values. Used by `helix validate` (limits as warnings) and `helix run` (limits as
errors unless the user says yes), so that an oversized experiment is refused before
anything is resolved, planned or written.

- Sweep size: the number of points is the product of the sweep list lengths, counted from
  the raw data without expanding. Above MAX_POINTS points, or MAX_POINTS runs (a
  buckling_time point has one run per omega), `helix run` asks for `--yes` or
  `--max-points N`. Resolving holds every point in memory (about RESOLVE_BYTES_PER_POINT
  each); a sweep whose points would not fit in the machine's memory is refused by
  `validate` too.
- Memory of one run: the LSBT fluid solve holds dense (3N, 3N) float64 matrices
  (`helix_cli.physics.fluid.lsbt`), DENSE_MATRICES of them at once, per worker process.
  Above the machine's physical memory (os.sysconf) `helix run` asks for `--yes`.
- Finite values: inputs are finite (schema), but a conversion can still overflow
  (duration_bar = 1e300 times a time scale of 100 s); any non-finite resolved value is an
  error naming its field.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from helix_cli.config.errors import ConfigError, ConfigIssue
from helix_cli.config.loader import LineMap, load_file, load_text
from helix_cli.scales import ScaleError

MAX_POINTS = 10_000
RESOLVE_BYTES_PER_POINT = 20_000
DENSE_MATRICES = 3


def count_points(data: dict) -> int:
    """Number of sweep points of raw experiment data (1 without a sweep). A malformed
    sweep counts as 1 point: `sweep.expand` reports it."""
    sweep = data.get("sweep") if isinstance(data, dict) else None
    if not isinstance(sweep, dict):
        return 1
    n = 1
    for values in sweep.values():
        if isinstance(values, list) and values:
            n *= len(values)
    return n


def physical_memory() -> int | None:
    """Bytes of physical memory of this machine, or None if the OS does not say."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None
    return pages * size if pages > 0 and size > 0 else None


def solve_memory_bytes(n_nodes: int) -> int:
    """Estimated bytes of one run's fluid solve: DENSE_MATRICES (3N, 3N) float64 arrays."""
    return DENSE_MATRICES * (3 * int(n_nodes)) ** 2 * 8


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def sweep_issue(data: dict, lines: LineMap | None, max_points: int | None = None,
                severity: str = "warning") -> ConfigIssue | None:
    """An issue if the sweep has more than `max_points` (default MAX_POINTS) points."""
    n = count_points(data)
    return _count_issue("sweep", n, "points", max_points, lines,
                        f"a sweep of {n} points writes {n} runs to the database", severity)


def _count_issue(path: str, n: int, what: str, max_points: int | None,
                 lines: LineMap | None, reason: str, severity: str) -> ConfigIssue | None:
    """The issue of more than max_points (default MAX_POINTS) points or runs at `path`."""
    limit = MAX_POINTS if max_points is None else max_points
    if n <= limit:
        return None
    line = lines.line_of((path,)) if lines is not None else None
    return ConfigIssue(path, f"{n} {what}", f"at most {limit} {what}, or `helix run "
                       f"--max-points {n}` / `--yes` to run them all", reason, line,
                       severity=severity)


def count_runs(exp) -> int:
    """Runs of round 0: one per point (one per level with numerics.richardson), one per omega
    of a buckling_time point (the adaptive refinement adds at most per_round x max_rounds +
    len(below) per point later)."""
    n = 0
    for p in exp.points:
        n += len(p.protocol.omegas) if p.protocol.kind == "buckling_time" else \
            len(p.node_counts)  # numerics.richardson: one run per level
    return n


def runs_issue(exp, lines: LineMap | None, max_points: int | None = None,
               severity: str = "warning") -> ConfigIssue | None:
    """An issue if the experiment has more than `max_points` (default MAX_POINTS) runs."""
    n = count_runs(exp)
    return _count_issue("protocol", n, "runs", max_points, lines,
                        f"{len(exp.points)} point(s) with their omega values make {n} runs",
                        severity)


def resolve_memory_issue(data: dict, lines: LineMap | None,
                         memory: int | None = None) -> ConfigIssue | None:
    """An error if resolving every point would not fit in physical memory."""
    memory = physical_memory() if memory is None else memory
    n = count_points(data)
    need = n * RESOLVE_BYTES_PER_POINT
    if memory is None or need <= memory:
        return None
    return ConfigIssue("sweep", f"{n} points", f"at most {memory // RESOLVE_BYTES_PER_POINT} "
                       f"points on this machine", f"holding the resolved points needs about "
                       f"{_gb(need)}, the machine has {_gb(memory)}",
                       lines.line_of(("sweep",)) if lines is not None else None)


def memory_issues(exp, workers: int = 1, memory: int | None = None,
                  severity: str = "warning", lines: LineMap | None = None) -> list[ConfigIssue]:
    """Issues for the points whose estimated fluid-solve memory, times the runs in flight
    (min(workers, runs)), exceeds physical memory. One issue per distinct node count."""
    memory = physical_memory() if memory is None else memory
    if memory is None:
        return []
    in_flight = max(1, min(int(workers), len(exp.points)))
    seen, out = set(), []
    for p in exp.points:
        n = max((k for k in p.node_counts if k is not None), default=None)  # finest level
        if n is None or n in seen:
            continue
        seen.add(n)
        need = solve_memory_bytes(n) * in_flight
        if need > memory:
            what = (f"{_gb(solve_memory_bytes(n))} per run x {in_flight} runs at once = "
                    if in_flight > 1 else "")
            line = None
            if lines is not None:
                line = lines.line_of(("numerics", "nodes")) if ("numerics", "nodes") in \
                    lines.lines else lines.line_of(("rod",))
            out.append(ConfigIssue(
                "numerics.nodes", "auto" if p.numerics.n_nodes is None else p.numerics.n_nodes,
                f"an estimated memory below {_gb(memory)} (this machine), or `helix run --yes`",
                f"N = {n} nodes: the fluid solve holds {DENSE_MATRICES} dense (3N, 3N) float64 "
                f"matrices, about {what}{_gb(need)}",
                line, p.label() if len(exp.points) > 1 else None, severity))
    return out


def _non_finite(obj: Any, path: tuple) -> Iterator[tuple[tuple, Any]]:
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return
    if isinstance(obj, (int, float)):
        if isinstance(obj, float) and not math.isfinite(obj):
            yield path, obj
        return
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _non_finite(v, path + (k,))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from _non_finite(v, path + (i,))


def non_finite_issues(exp, lines: LineMap | None = None) -> list[ConfigIssue]:
    """Errors for resolved values that over- or underflowed to inf / nan."""
    out, seen = [], set()
    for p in exp.points:
        for path, value in _non_finite(p.to_json(), ()):
            dotted = ".".join(str(x) for x in path)
            if dotted in seen:
                continue
            seen.add(dotted)
            line = lines.line_of(path[:1]) if lines is not None else None
            out.append(ConfigIssue(dotted, value, "a finite value", "computed from the values "
                                   "given, it overflows double precision: give values of "
                                   "sensible magnitude", line,
                                   p.label() if len(exp.points) > 1 else None))
    return out


@dataclass
class Checked:
    """A resolved experiment and the warnings of the limits (not yet in exp.warnings)."""

    experiment: Any
    limit_warnings: list[ConfigIssue]
    n_points: int


def check_data(data: dict, lines: LineMap | None = None, filename: str | None = None, *,
               workers: int = 1, max_points: int | None = None, yes: bool = False,
               strict_limits: bool = False, memory: int | None = None) -> Checked:
    """Resolve raw data with every check of this module.

    strict_limits False (validate): the limits are warnings. True (run): they are errors
    unless `yes`; `max_points` raises the sweep limit. Raises ConfigError before resolving
    when the sweep is too large, and after resolving for memory or non-finite values.
    """
    from helix_cli.config.resolve import resolve_data
    severity = "error" if strict_limits and not yes else "warning"
    limit_warnings: list[ConfigIssue] = []
    pre = [resolve_memory_issue(data, lines, memory)]
    if not yes:  # --yes: no warning either (the user has seen it)
        pre.append(sweep_issue(data, lines, max_points, severity))
    pre = [i for i in pre if i is not None]
    if any(i.severity == "error" for i in pre):
        raise ConfigError([i for i in pre if i.severity == "error"], filename)
    limit_warnings += pre
    try:
        exp = resolve_data(data, lines, filename)
    except ConfigError as exc:
        exc.filename = exc.filename or filename
        raise
    except ScaleError as exc:
        raise ConfigError([ConfigIssue("rod", None, "values of sensible magnitude", str(exc),
                                       (lines or LineMap()).line_of(("rod",)))],
                          filename) from None
    bad = non_finite_issues(exp, lines)
    if bad:
        raise ConfigError(bad, filename)
    mem = [] if yes else memory_issues(exp, workers, memory, severity, lines)
    if not yes and not any(i.path == "sweep" for i in pre):
        mem = [i for i in [runs_issue(exp, lines, max_points, severity)] if i] + mem
    if any(i.severity == "error" for i in mem):
        raise ConfigError(mem, filename)
    limit_warnings += mem
    return Checked(exp, limit_warnings, count_points(data))


def check_text(text: str, filename: str | None = None, **kw) -> Checked:
    """check_data of YAML text (see check_data for the keywords)."""
    data, lines = load_text(text, filename)
    return check_data(data, lines, filename, **kw)


def check_file(path: str | Path, **kw) -> Checked:
    """check_data of an experiment file (see check_data for the keywords)."""
    data, lines = load_file(path)
    return check_data(data, lines, str(path), **kw)
