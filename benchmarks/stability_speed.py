"""Issue 12 item 6: the cost of omega_b by stability, measured in one run of this script.

    python benchmarks/stability_speed.py --baseline [REV]   # fig7's no-wall point, omega_bar in
        [250, 450]: `python -m helix_cli.stability.numbers fast-helix 100 250 450` on the code
        of REV (default b3e0400, main before the forcing-term / Ritz / search changes) and on
        this tree, one after the other; prints both wall times, omega_bar_b and the ratio
    python benchmarks/stability_speed.py --tau              # the representative rod at
        D_bar = 0.273: `helix run experiments/validation/omega-b-one.yaml --workers 2` (the
        adaptive tau-fit) and `helix run experiments/validation/stability-one.yaml --workers 2`
        (the same point by stability: a point alone evaluates two omegas per search step),
        fresh databases, elapsed time of each command and the ratio; `--tau --repeat K`
        runs the pair K times in turn and prints each ratio and their median
    python benchmarks/stability_speed.py --contention       # one omega's analysis alone,
        then in two processes at once (how the two cores share the work)
    python benchmarks/stability_speed.py --fig7             # `helix run
        experiments/stability-fig7.yaml --workers 2` (10 points), elapsed time, omega_bar_b
        and the omegas of each point

Every helix computation runs in a subprocess with one BLAS thread (OPENBLAS_NUM_THREADS=1);
the machine's load average before and after each command and its CPU model are printed with
it, as the timings are only comparable on an otherwise idle machine of the same kind. docs/performance.md quotes the output.
"""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "b3e0400"
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")


def load() -> str:
    return open("/proc/loadavg").read().split()[0]


def timed(cmd: list[str], cwd: Path, env: dict | None = None,
          allowed: tuple[int, ...] = (0,)) -> tuple[float, str]:
    """(elapsed seconds, stdout) of cmd; exits when its exit code is not in `allowed`."""
    before = load()
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=cwd, env=env or ENV, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if out.returncode not in allowed:
        sys.exit(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")
    print(f"  [{' '.join(cmd[-6:])}] {dt:.1f} s, load {before} -> {load()}", flush=True)
    return dt, out.stdout


def fast_helix(tree: Path) -> tuple[float, str]:
    env = dict(ENV, PYTHONPATH=str(tree))
    dt, out = timed([sys.executable, "-m", "helix_cli.stability.numbers", "fast-helix", "100",
                     "250", "450"], tree, env)
    line = next(ln for ln in out.splitlines() if "omega_bar_b" in ln)
    return dt, line.strip()


def baseline(rev: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        wt = Path(tmp) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(wt), rev], cwd=ROOT,
                       check=True, capture_output=True)
        try:
            print(f"fig7 no wall, N = 100, bracket [250, 450], target 1e-3: baseline {rev}")
            t_old, old = fast_helix(wt)
            print(f"    {old}")
            print("this tree")
            t_new, new = fast_helix(ROOT)
            print(f"    {new}")
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(wt)], cwd=ROOT,
                           capture_output=True)
    print(f"omega_b of one point: {t_old:.0f} s -> {t_new:.0f} s ({t_old / t_new:.2f}x faster)")


def _groups(db: Path) -> list[tuple]:
    with sqlite3.connect(db) as c:
        return c.execute("SELECT wall_distance_ratio, omega_bar_b, omega_bar_b_ci95, omega_b_method "
                         "FROM group_results ORDER BY wall_distance_ratio").fetchall()


def _omegas(db: Path) -> dict:
    with sqlite3.connect(db) as c:
        return dict(c.execute("SELECT run_id, count(*) FROM stability_results "
                              "GROUP BY run_id").fetchall())


def _runs(db: Path) -> str:
    """How the runs of a database spent their time: count, worker seconds (sum, max) and how
    they ended (runs.stopped)."""
    with sqlite3.connect(db) as c:
        n, total, longest = c.execute("SELECT count(*), sum(wall_seconds), max(wall_seconds) "
                                      "FROM runs WHERE NOT archived").fetchone()
        ends = c.execute("SELECT coalesce(stopped, status), count(*) FROM runs WHERE NOT "
                         "archived GROUP BY 1").fetchall()
    return (f"{n} runs, {total:.0f} s of worker time (longest {longest:.0f} s), ended: "
            + ", ".join(f"{k} {v}" for k, v in ends))


def helix_run(exp: str, db: Path, workers: int, allowed: tuple[int, ...] = (0,)) -> float:
    cmd = ["helix", "run", str(ROOT / exp), "--db", str(db)]
    if workers > 1:
        cmd += ["--workers", str(workers)]
    return timed(cmd, ROOT, allowed=allowed)[0]


def _failed(db: Path) -> list[tuple]:
    with sqlite3.connect(db) as c:
        return c.execute("SELECT wall_distance_ratio, message FROM runs WHERE NOT archived "
                         "AND status = 'failed'").fetchall()


def tau(repeat: int = 1) -> None:
    """The tau-fit and the stability run of the same point, `repeat` times in turn (tau,
    stability, tau, ...): each pair's ratio, and the median of the ratios (this machine's
    speed drifts within minutes, so a pair run back to back is what compares)."""
    ratios = []
    for i in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t_tau = helix_run("experiments/validation/omega-b-one.yaml", Path(tmp) / "t.sqlite",
                              2)
            g_tau = _groups(Path(tmp) / "t.sqlite")
            print(f"    tau-fit: {_runs(Path(tmp) / 't.sqlite')}")
            launched = time.time()
            t_st = helix_run("experiments/validation/stability-one.yaml", Path(tmp) / "s.sqlite",
                             2)
            ended = time.time()
            g_st = _groups(Path(tmp) / "s.sqlite")
            n_st = _omegas(Path(tmp) / "s.sqlite")
            print(f"    stability: {_runs(Path(tmp) / 's.sqlite')}")
            print(f"    stability timeline: {_timeline(Path(tmp) / 's.sqlite', launched, ended)}")
        print(f"[{i + 1}/{repeat}] tau-fit (adaptive, --workers 2): {t_tau:.1f} s, groups {g_tau}")
        print(f"[{i + 1}/{repeat}] stability (one point, --workers 2: two omegas per search "
              f"step): {t_st:.1f} s, groups {g_st}, omegas {n_st}")
        ratios.append(t_st / t_tau)
        print(f"[{i + 1}/{repeat}] stability / tau-fit wall time: {ratios[-1]:.2f} "
              "(issue 12 asks <= 1/3)", flush=True)
    if repeat > 1:
        print(f"ratios {', '.join(f'{r:.2f}' for r in ratios)}; median "
              f"{sorted(ratios)[len(ratios) // 2]:.2f}, largest {max(ratios):.2f}")


def _analysis_seconds(out: str) -> float:
    """The analysis time [s] from `numbers fast-point` output."""
    import re
    return float(re.search(r"analysis ([\d.]+) s", out).group(1))


def contention() -> None:
    """`python -m helix_cli.stability.numbers fast-point 100 333.33 0.273` (one omega of
    the representative rod from rest: transient, shooting, multipliers; ~4 s of compute
    after ~1 s of imports) alone, then two copies at once, three times in turn: how much
    slower each of two processes computes on this machine's two cores than one alone (a
    stability point alone evaluates two omegas at once; the tau-fit runs two runs at once)."""
    cmd = [sys.executable, "-m", "helix_cli.stability.numbers", "fast-point", "100", "333.33",
           "0.273"]
    for i in range(3):
        alone = _analysis_seconds(subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True,
                                                 text=True, check=True).stdout)
        procs = [subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, text=True)
                 for _ in range(2)]
        both = [_analysis_seconds(p.communicate()[0]) for p in procs]
        print(f"[{i + 1}/3] one omega alone: {alone:.1f} s; two at once: "
              + ", ".join(f"{t:.1f} s ({t / alone:.2f}x)" for t in both), flush=True)


def _timeline(db: Path, launched: float, ended: float) -> str:
    """When a stability run's phases happened, in s after the command was launched: the
    run row's start (its worker's start event), each stability_results row, the row's
    finish, the command's exit."""
    from datetime import datetime, timezone

    def at(stamp: str) -> float:
        return datetime.fromisoformat(stamp).replace(tzinfo=timezone.utc).timestamp() - launched
    with sqlite3.connect(db) as c:
        started, finished = c.execute("SELECT started_at, finished_at FROM runs WHERE NOT "
                                      "archived").fetchone()
        rows = c.execute("SELECT omega_bar, created_at FROM stability_results "
                         "ORDER BY id").fetchall()
    omegas = " ".join(f"{w:.1f}@{at(t):.1f}" for w, t in rows)
    return (f"run started at {at(started):.1f} s; omega_bar@s: {omegas}; run finished at "
            f"{at(finished):.1f} s; command exited at {ended - launched:.1f} s")


def fig7() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "f.sqlite"
        t = helix_run("experiments/stability-fig7.yaml", db, 2, allowed=(0, 1))
        rows, n, failed = _groups(db), _omegas(db), _failed(db)
        runs = _runs(db)
        with sqlite3.connect(db) as c:
            per = c.execute("SELECT wall_distance_ratio, round(wall_seconds, 1) FROM runs "
                            "WHERE NOT archived ORDER BY id").fetchall()
    print(f"stability-fig7 (10 points, --workers 2): {t:.0f} s ({t / 60:.1f} min); {runs}")
    print(f"  seconds per point (D_bar, s): {per}")
    for d, w, e, _ in rows:
        print(f"  D_bar {d}: omega_bar_b {w:.2f} +- {e:.2f}")
    print(f"  omegas per point: {sorted(n.values())}")
    for d, msg in failed:
        print(f"  failed: D_bar {d}: {msg[:300]}")


def cpu() -> str:
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown"


if __name__ == "__main__":
    args = sys.argv[1:]
    print(f"machine: {os.cpu_count()} cores, {cpu()}, load {load()}")
    if args[:1] == ["--baseline"]:
        baseline(args[1] if len(args) > 1 else BASELINE)
    elif args[:1] == ["--tau"]:
        tau(int(args[args.index("--repeat") + 1]) if "--repeat" in args else 1)
    elif args == ["--fig7"]:
        fig7()
    elif args == ["--contention"]:
        contention()
    else:
        print(__doc__)
        sys.exit(2)
