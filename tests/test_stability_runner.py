"""`protocol.kind: stability` through `helix run` (issue 12): one run row per point, one
stability_results row per evaluated omega (written as it is computed), run_results and a
group_results row with omega_b_method 'stability'; resume after SIGKILL without recomputing an
omega; concurrent processes never compute a point twice; SQLite and PostgreSQL (db_url).
The analysis is tests/helix_fake_stability.py (a deterministic Brent search on a known
sigma(omega)); tests/test_stability_e2e.py runs the real one on a tiny rod."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from sqlalchemy import text
from typer.testing import CliRunner

import helix_fake_solver
import helix_fake_stability as fake
from conftest import BASE_YAML, TESTS_DIR
from helix_cli.cli import app
from helix_cli.store.engine import make_engine
from helix_cli.store.repository import Repository

OLD = "kind: constant\n  omega_bar: 341\n  duration_bar: 0.3\n"
STAB = "kind: stability\n  omega_bar_range: {min: 250, max: 450}\n  target: 1.0e-3\n"
STAB_YAML = (BASE_YAML.replace(OLD, STAB).replace("name: tiny", "name: stab")
             + "sweep:\n  wall.distance_ratio: [0.2, 0.342]\n")
OBJ = {"solver": helix_fake_solver.simulate, "stability": fake.analyse}

PATCHED = ("import sys; sys.path.insert(0, {tests!r}); import helix_fake_solver, "
           "helix_fake_stability; from helix_cli.cli import app; "
           "app(sys.argv[1:], prog_name='helix', obj={{'solver': helix_fake_solver.simulate, "
           "'stability': helix_fake_stability.analyse}})").format(tests=str(TESTS_DIR))


def patched(*args):
    return [sys.executable, "-c", PATCHED, *map(str, args)]


def _rows(url, sql, **params):
    eng = make_engine(url, create=False)
    try:
        with eng.connect() as c:
            return [tuple(r) for r in c.execute(text(sql), params)]
    finally:
        eng.dispose()


def _count(url, sql) -> int:
    try:
        return int(_rows(url, sql)[0][0] or 0)
    except Exception:  # noqa: BLE001 - tables not created yet
        return 0


def _check_stored(url, n_points=2):
    """Every point: one completed run, its rows, run_results and group_results consistent."""
    runs = _rows(url, "SELECT id, status, protocol_kind, omega, wall_distance_ratio FROM runs "
                      "WHERE NOT archived ORDER BY id")
    assert len(runs) == n_points, f"{len(runs)} current run rows, want {n_points}: {runs}"
    repo = Repository(make_engine(url, create=False))
    groups = {g.run_ids[0]: g for g in repo.group_summaries("stab")}
    for rid, status, kind, omega, dbar in runs:
        assert (status, kind, omega) == ("completed", "stability", None), (rid, status, kind,
                                                                             omega)
        ev = repo.stability_results(rid, with_mode=True)
        omegas = [e.omega for e in ev]
        assert len(omegas) == len(set(omegas)) >= 3, f"run {rid}: evaluated omegas {omegas}"
        unit = repo.run_records(run_ids=[rid])[0].scales.time
        wb = fake.OMEGA_BAR_B * (1 - 0.02 / dbar)
        for e in ev:
            want = math.exp((e.omega_bar - 250) / 60) - math.exp((wb - 250) / 60)
            assert e.sigma_bar == pytest.approx(want, rel=1e-9, abs=1e-12), \
                f"run {rid}: sigma_bar {e.sigma_bar} at omega_bar {e.omega_bar}, want {want}"
            assert e.sigma == pytest.approx(e.sigma_bar / unit, rel=1e-12)
            assert e.mode.shape == (20, 3) and e.mode.dtype == complex, e.mode.shape
            size = np.linalg.norm(e.mode, axis=1)
            assert size[:2].max() == 0 and size.max() == pytest.approx(1.0), size
            assert abs(e.multipliers[0]) == pytest.approx(math.exp(e.sigma * e.span))
        res = repo.summaries([rid])[rid]
        root = res.omega_bar_b_stability
        assert abs(root - wb) <= 1e-3 * wb, f"run {rid}: omega_bar_b {root}, the fake's {wb}"
        below = max(e.omega_bar for e in ev if e.sigma < 0)
        above = min(e.omega_bar for e in ev if e.sigma >= 0)
        assert res.omega_bar_b_stability_err == pytest.approx(0.5 * (above - below)), \
            (res.omega_bar_b_stability_err, below, above)
        assert res.omega_bar_b_stability_err <= 1e-3 * root, \
            f"bracket half-width {res.omega_bar_b_stability_err} above the target"
        g = groups[rid]
        assert g.omega_b_method == "stability" and g.omega_bar_b == pytest.approx(root), g
        assert g.omega_bar_b_ci95 == pytest.approx(res.omega_bar_b_stability_err)
        assert g.wall_distance_ratio == pytest.approx(dbar)
    repo.engine.dispose()


def test_helix_run_stores_a_stability_point(write_exp, db_url):
    path = write_exp(STAB_YAML)
    r = CliRunner().invoke(app, ["run", str(path), "--db", db_url], obj=OBJ)
    assert r.exit_code == 0, r.output
    _check_stored(db_url)
    n = _count(db_url, "SELECT count(*) FROM stability_results")
    r = CliRunner().invoke(app, ["run", str(path), "--db", db_url], obj=OBJ)
    assert r.exit_code == 0 and "0 to do" in r.output, r.output
    assert _count(db_url, "SELECT count(*) FROM stability_results") == n, "a rerun adds rows"
    r = CliRunner().invoke(app, ["groups", "--db", db_url, "-e", "stab"], obj=OBJ)
    assert r.exit_code == 0 and "stability" in r.output, r.output


def test_helix_run_stability_with_two_workers(write_exp, db_url):
    path = write_exp(STAB_YAML)
    r = subprocess.run(patched("run", path, "--db", db_url, "--workers", 2),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    _check_stored(db_url)


def test_a_point_alone_uses_the_spare_worker_for_a_second_omega(write_exp, sqlite_url,
                                                                 tmp_path):
    """One point, --workers 2: the point's worker gets an OmegaPool of one helper process (the
    coordinator's spare slot); the fake computes the bracket's top end there. (Two points:
    test_a_point_gets_the_slot_another_point_freed.)"""
    one = STAB_YAML.replace("[0.2, 0.342]", "[0.342]")
    log = tmp_path / "omegas.log"
    env = dict(os.environ, HELIX_FAKE_STAB_LOG=str(log))
    r = subprocess.run(patched("run", write_exp(one), "--db", sqlite_url, "--workers", 2),
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    _check_stored(sqlite_url, n_points=1)
    pids = [pid for pid, _ in _log_omegas(log)]
    counts = sorted(pids.count(pid) for pid in set(pids))
    assert counts == [1, len(pids) - 1], f"one point with a spare worker: omegas per process " \
        f"{counts}, want one by the helper (the bracket's top end) and the rest by the worker"
    for pid in set(pids):
        assert not _alive(pid), f"process {pid} still alive after helix run returned"


def test_a_point_gets_the_slot_another_point_freed(write_exp, sqlite_url, tmp_path):
    """Two points on --workers 2, the one at D_bar = 0.2 five times slower: when the other
    ends and nothing is left to claim, the coordinator grants its slot to the running point
    (logged), whose later omegas the fake then computes in a helper process; every process
    has ended when helix run returns, and both points are stored as usual."""
    log = tmp_path / "omegas.log"
    env = dict(os.environ, HELIX_FAKE_STAB_LOG=str(log), HELIX_FAKE_STAB_SLEEP="0.1",
               HELIX_FAKE_STAB_SLOW="0.2")
    r = subprocess.run(patched("run", write_exp(STAB_YAML), "--db", sqlite_url, "--workers", 2),
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    out = r.stdout + r.stderr
    assert "freed worker slot(s) granted (now 2 omegas per search step)" in out, out[-3000:]
    _check_stored(sqlite_url)
    rows = _log_omegas(log, dbar=True)
    slow = [pid for pid, _, d in rows if d == 0.2]
    fast = {pid for pid, _, d in rows if d == 0.342}
    assert len(set(slow)) == 2 and slow[0] != slow[-1], \
        f"the slow point's omegas by process: {slow} (want its worker, then a helper)"
    assert len(fast) == 1 and slow[0] not in fast, \
        f"the fast point's omegas by {fast}, the slow one's by {slow}: want two workers, " \
        f"no helper at the start (no slot is spare then)"
    for pid in set(slow) | fast:
        assert not _alive(pid), f"process {pid} still alive after helix run returned"


@pytest.mark.ci_variants("SIGKILL")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_killing_a_lone_point_with_a_helper_leaves_no_process(write_exp, sqlite_url,
                                                                tmp_path, sig):
    """SIGKILL or SIGTERM the coordinator while a lone point runs with its OmegaPool helper:
    the worker and the helper both end (each watches its parent; on SIGTERM the coordinator
    also ends its pool and marks the row interrupted), and the rerun resumes the point."""
    psutil = pytest.importorskip("psutil")
    path = write_exp(STAB_YAML.replace("[0.2, 0.342]", "[0.342]"))
    log = tmp_path / "omegas.log"
    env = dict(os.environ, HELIX_FAKE_STAB_SLEEP="0.3", HELIX_FAKE_STAB_LOG=str(log))
    proc = subprocess.Popen(patched("run", path, "--db", sqlite_url, "--workers", 2),
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for_rows(sqlite_url, proc, 3)
    tree = psutil.Process(proc.pid).children(recursive=True)
    helpers = {pid for pid, _ in _log_omegas(log)}
    assert len(helpers) == 2, f"omegas computed by {helpers}: want the worker and a helper"
    assert helpers <= {c.pid for c in tree}, (helpers, [c.pid for c in tree])
    os.kill(proc.pid, sig)
    proc.wait(timeout=60)
    gone, alive = psutil.wait_procs(tree, timeout=30)
    assert not alive, f"processes left after the coordinator's {sig.name}: {alive}"
    if sig == signal.SIGTERM:
        assert proc.returncode == 143, proc.returncode
        status = _rows(sqlite_url, "SELECT status FROM runs ORDER BY id")
        assert status == [("interrupted",)], status
    r = subprocess.run(patched("run", path, "--db", sqlite_url, "--workers", 2), env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    assert "taken over from earlier attempts" in r.stderr, r.stderr[-3000:]
    _check_stored(sqlite_url, n_points=1)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_stability_bracket_without_a_sign_change_fails_the_point(write_exp, sqlite_url):
    path = write_exp(STAB_YAML.replace("min: 250, max: 450", "min: 350, max: 450"))
    r = CliRunner().invoke(app, ["run", str(path), "--db", sqlite_url], obj=OBJ)
    assert r.exit_code == 1, r.output
    msgs = _rows(sqlite_url, "SELECT status, message FROM runs")
    assert all(s == "failed" and "same sign at both ends of the bracket" in m
               for s, m in msgs), msgs


def _wait_for_rows(url, proc, n: int, limit: float = 120.0) -> None:
    """Until the database has n stability_results rows (the helix run still alive)."""
    t0 = time.monotonic()
    while _count(url, "SELECT count(*) FROM stability_results") < n:
        assert proc.poll() is None, proc.communicate()[1].decode()[-3000:]
        assert time.monotonic() - t0 < limit, f"no {n} stability rows after {limit:.0f} s"
        time.sleep(0.05)


def _log_omegas(path, dbar: bool = False) -> list[tuple]:
    """(pid, omega) per line of the fake's log, with dbar (pid, omega, D_bar or None)."""
    if not os.path.exists(path):
        return []
    with open(path) as fh:
        rows = [line.split() for line in fh if line.strip()]
    if dbar:
        return [(int(r[0]), float(r[1]), None if r[2] == "None" else float(r[2])) for r in rows]
    return [(int(r[0]), float(r[1])) for r in rows]


@pytest.mark.ci_variants("sqlite-workers2", "postgresql-serial")
@pytest.mark.parametrize("workers", [1, 2], ids=["serial", "workers2"])
def test_resume_after_sigkill_recomputes_no_omega(write_exp, db_url, tmp_path, workers):
    """SIGKILL the coordinator after a few evaluated omegas; the rerun marks the run stale,
    takes its rows over and finishes without computing any omega again."""
    psutil = pytest.importorskip("psutil")
    path = write_exp(STAB_YAML)
    log = tmp_path / "omegas.log"
    env = dict(os.environ, HELIX_FAKE_STAB_SLEEP="0.2", HELIX_FAKE_STAB_LOG=str(log))
    proc = subprocess.Popen(patched("run", path, "--db", db_url, "--workers", workers),
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for_rows(db_url, proc, 3)
    kids = [c.pid for c in psutil.Process(proc.pid).children(recursive=True)]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    for pid in kids:      # the pool's workers notice their coordinator is gone
        try:
            psutil.Process(pid).wait(timeout=30)
        except psutil.NoSuchProcess:
            pass
    # rows of the points not completed at the kill: the rerun must take every one over
    before = _rows(db_url, "SELECT s.run_id, s.omega FROM stability_results s JOIN runs r ON "
                           "s.run_id = r.id WHERE r.status <> 'completed'")
    kept = _count(db_url, "SELECT count(*) FROM stability_results s JOIN runs r ON "
                          "s.run_id = r.id WHERE r.status = 'completed'")
    assert before, "the kill came after every point had completed"
    n_log = len(_log_omegas(log))     # includes omegas in flight at the kill (never stored)
    r = subprocess.run(patched("run", path, "--db", db_url, "--workers", workers), env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    assert "taken over from earlier attempts" in r.stderr, r.stderr[-3000:]
    _check_stored(db_url)
    new = _log_omegas(log)[n_log:]
    current = _count(db_url, "SELECT count(*) FROM stability_results s JOIN runs r ON "
                             "s.run_id = r.id WHERE NOT r.archived")
    reused = _count(db_url, "SELECT count(*) FROM stability_results s JOIN runs r ON "
                            "s.run_id = r.id WHERE NOT r.archived AND "
                            "s.computed_in_run_id <> s.run_id")
    assert reused == len(before), f"{reused} rows taken over, {len(before)} were stored"
    assert len(new) == current - reused - kept, \
        f"the rerun evaluated {len(new)} omegas for {current - reused - kept} new rows: a " \
        "stored omega was computed again"


def test_two_processes_racing_compute_each_point_once(write_exp, db_url, tmp_path):
    path = write_exp(STAB_YAML)
    log = tmp_path / "omegas.log"
    env = dict(os.environ, HELIX_FAKE_STAB_SLEEP="0.05", HELIX_FAKE_STAB_LOG=str(log))
    procs = [subprocess.Popen(patched("run", path, "--db", db_url), env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for _ in range(2)]
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, out.decode() + err.decode()[-3000:]
    _check_stored(db_url)
    n_rows = _count(db_url, "SELECT count(*) FROM stability_results")
    done = _log_omegas(log)
    assert len(done) == n_rows, f"{len(done)} evaluations by the two processes for {n_rows} " \
                                "stored omegas: a point was computed twice"
    assert _count(db_url, "SELECT count(*) FROM runs") == 2, "more than one attempt per point"


def test_force_recomputes_every_omega(write_exp, sqlite_url, tmp_path, monkeypatch):
    """--force archives the completed point and computes it again from scratch: no row of the
    completed attempt is taken over."""
    path = write_exp(STAB_YAML)
    r = CliRunner().invoke(app, ["run", str(path), "--db", sqlite_url], obj=OBJ)
    assert r.exit_code == 0, r.output
    first = _count(sqlite_url, "SELECT count(*) FROM stability_results")
    log = tmp_path / "omegas.log"
    monkeypatch.setenv("HELIX_FAKE_STAB_LOG", str(log))
    r = CliRunner().invoke(app, ["run", str(path), "--db", sqlite_url, "--force"], obj=OBJ)
    assert r.exit_code == 0, r.output
    _check_stored(sqlite_url)
    assert len(_log_omegas(log)) == first, f"{len(_log_omegas(log))} omegas computed by " \
                                           f"--force, want all {first}"
    assert _count(sqlite_url, "SELECT count(*) FROM stability_results s JOIN runs r ON "
                              "s.run_id = r.id WHERE r.archived") == first, "archived rows lost"
    assert _count(sqlite_url, "SELECT count(*) FROM stability_results WHERE "
                              "computed_in_run_id <> run_id") == 0, "rows reused under --force"


def test_stability_points_on_dask(tmp_path):
    """--dask-scheduler: the rows travel with the result (no data channel) and land the same."""
    distributed = pytest.importorskip("distributed")
    from helix_cli.config.resolve import resolve_text
    from helix_cli.runner import RunOptions, run_experiment
    url = f"sqlite:///{tmp_path}/d.sqlite"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        rep = run_experiment(resolve_text(STAB_YAML), Repository(make_engine(url)),
                             RunOptions(dask_scheduler=cluster.scheduler_address),
                             log=lambda m: None, stability=fake.analyse)
    assert rep.exit_code == 0, [o.message for o in rep.outcomes]
    _check_stored(url)


@pytest.mark.ci_variants("postgresql")
def test_sigterm_marks_the_point_interrupted_and_the_rerun_resumes(write_exp, db_url,
                                                                  tmp_path):
    path = write_exp(STAB_YAML)
    env = dict(os.environ, HELIX_FAKE_STAB_SLEEP="0.2")
    proc = subprocess.Popen(patched("run", path, "--db", db_url), env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for_rows(db_url, proc, 2)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, (proc.returncode, err.decode()[-3000:])
    status = _rows(db_url, "SELECT status FROM runs ORDER BY id")
    assert ("interrupted",) in status and ("running",) not in status, status
    r = subprocess.run(patched("run", path, "--db", db_url), env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0 and "taken over from earlier attempts" in r.stderr, \
        r.stdout + r.stderr[-3000:]
    _check_stored(db_url)


def test_group_row_flags_an_unconverged_orbit():
    from types import SimpleNamespace as NS

    from helix_cli.analysis.stability import stability_group_rows
    run = NS(id=7, pitch_ratio=0.236, radius_ratio=0.0542, wall_distance_ratio=None)
    summary = NS(omega_b_stability=1.6, omega_b_stability_err=0.01,
                 omega_bar_b_stability=330.0, omega_bar_b_stability_err=2.0)
    evals = [NS(omega_bar=300.0, orbit_converged=True, orbit_residual=1e-11),
             NS(omega_bar=450.0, orbit_converged=False, orbit_residual=0.22)]
    (row,) = stability_group_rows([run], {7: summary}, {7: evals})
    assert row["omega_b_method"] == "stability" and row["omega_bar_b"] == 330.0, row
    assert row["omega_b_sigma"] == pytest.approx(0.01 / 1.96), row["omega_b_sigma"]
    assert any("not converged at omega_bar = 450" in f for f in row["flags"]), row["flags"]
    assert not any("omega_bar = 300" in f for f in row["flags"]), row["flags"]


def test_each_stored_omega_gets_the_time_of_its_own_analysis():
    """wall_seconds of a stability_results row: the point's own `seconds` (timed where it was
    computed: the second omega of a batch, from a helper, is not ~0), else the time since
    the previous row."""
    import dataclasses

    from helix_cli.runner.stability import StabilityJob, run_stability

    @dataclasses.dataclass
    class Timed(fake.FakePoint):
        seconds: float = float("nan")

    def analyse(point, on_point=None, known=None, **kwargs):
        pts = []
        for w, took in ((1.0, 2.5), (1.2, 3.5), (1.1, float("nan"))):
            p = fake._evaluate(point, w)
            pts.append(Timed(**{f.name: getattr(p, f.name) for f in dataclasses.fields(p)},
                             seconds=took))
            on_point(pts[-1])
        search = fake.FakeSearch(1.1, 1.0, 1.2, pts)
        return fake.FakeResult(1.1, 0.1, 1.0, 0.1, search)

    from helix_cli.config.resolve import resolve_text
    point = resolve_text(STAB_YAML).points[0]
    rows = []
    run_stability(StabilityJob(point, analyse=analyse), point.scales, rows.append)
    got = [r["wall_seconds"] for r in rows]
    assert got[:2] == [2.5, 3.5], f"wall_seconds of points with their own time: {got}"
    assert 0.0 <= got[2] < 1.0, f"a point without its own time: since the last row, {got[2]}"
