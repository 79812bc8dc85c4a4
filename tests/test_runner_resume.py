"""Runner: resume, retry, force, stale rows, batching, Ctrl-C, process pool (fake solver)."""

from __future__ import annotations

import socket
import subprocess
import sys

import numpy as np
import pytest
from sqlalchemy import func, select

import helix_fake_solver
from conftest import BASE_YAML
from helix_cli.config.resolve import resolve_text
from helix_cli.runner import RunOptions, run_experiment
from helix_cli.store.engine import make_engine
from helix_cli.store.models import Run, SampleRow
from helix_cli.store.repository import Repository

SWEEP2 = BASE_YAML + "sweep:\n  protocol.omega_bar: [300, 341]\n"
QUIET = dict(log=lambda m: None)


def run(text, repo, solver=helix_fake_solver.simulate, **opts):
    return run_experiment(resolve_text(text, "exp.yaml"), repo, RunOptions(**opts),
                          solver=solver, **QUIET)


def current(repo):
    return sorted((r for r, _ in repo.list_runs()), key=lambda r: r.id)


def counting(fake):
    """(calls, solver): the fake solver, recording the omega [rad/s] of every call."""
    calls = []

    def sim(spec, sink):
        calls.append(spec.omega.omega_start)
        return fake.simulate(spec, sink)
    return calls, sim


def test_first_run_completes_and_stores_results(repo, fake_solver):
    rep = run(SWEEP2, repo)
    assert rep.exit_code == 0 and rep.count("completed") == 2
    runs = current(repo)
    assert [r.status for r in runs] == ["completed", "completed"]
    for r in runs:
        assert r.n_samples == 31, f"run {r.id}: {r.n_samples} samples (0.3 / 0.01 + 1)"
        assert r.host == socket.gethostname() and r.pid is not None and r.wall_seconds >= 0
        assert r.n_steps == 300 and r.n_nodes == 20
        res = repo.result(r.id)
        assert res is not None and res.n_samples == 31
    # omega_bar = 341 > 330 buckles in the fake: tau_bar = 2 / (341 - 330). Its h_bar is
    # linear near the crossing up to a 0.05 exp(-t_bar/0.02) ~ 6e-6 term: rel 1e-4.
    res = repo.result(runs[1].id)
    assert res.buckled and res.tau_bar == pytest.approx(2.0 / 11.0, rel=1e-4), res.tau_bar
    assert not repo.result(runs[0].id).buckled


def test_second_run_does_no_work(repo, fake_solver):
    run(SWEEP2, repo)
    calls, sim = counting(fake_solver)
    rep = run(SWEEP2, repo, sim)
    assert calls == [], f"solver called {len(calls)} times on resume"
    assert [p.action for p in rep.planned] == ["skip-completed"] * 2 and rep.exit_code == 0
    # adding a sweep value runs only the new point
    run(BASE_YAML + "sweep:\n  protocol.omega_bar: [300, 341, 320]\n", repo, sim)
    assert len(calls) == 1


def test_failed_point_is_recorded_and_others_continue(repo, fake_solver):
    text = BASE_YAML + "sweep:\n  protocol.omega_bar: [6000, 300]\n"
    rep = run(text, repo)
    assert rep.exit_code == 1
    failed, ok = current(repo)
    assert failed.status == "failed" and "Newton" in failed.message, failed.message
    assert ok.status == "completed"
    calls, sim = counting(fake_solver)
    rep = run(text, repo, sim)
    assert calls == [] and rep.exit_code == 1, "failed points are not retried by default"
    rep = run(text, repo, sim, retry_failed=True)
    assert len(calls) == 1 and rep.exit_code == 1
    all_rows = [r for r, _ in repo.list_runs(include_archived=True)]
    tries = sorted((r.attempt, r.archived, r.status) for r in all_rows if r.run_key == failed.run_key)
    assert tries == [(1, True, "failed"), (2, False, "failed")], tries


def test_force_archives_or_deletes_old_rows(repo, fake_solver):
    run(BASE_YAML, repo)
    (old,) = current(repo)
    n_old = len(repo.sample_rows(old.id))
    rep = run(BASE_YAML, repo, force=True)
    assert rep.exit_code == 0 and rep.planned[0].action == "force"
    (new,) = current(repo)
    assert new.id != old.id and new.attempt == 2
    archived = [r for r, _ in repo.list_runs(include_archived=True) if r.archived]
    assert [r.id for r in archived] == [old.id], "old row kept, archived"
    assert len(repo.sample_rows(old.id)) == n_old, "archived samples untouched"
    run(BASE_YAML, repo, force=True, discard_old=True)
    (newest,) = current(repo)
    assert repo.sample_rows(new.id) == [], "discarded run's samples deleted"
    assert repo.result(new.id) is None
    ids = {r.id for r, _ in repo.list_runs(include_archived=True)}
    assert new.id not in ids and old.id in ids and newest.id in ids


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_running_row_is_interrupted_and_resumed(repo, fake_solver):
    exp = resolve_text(BASE_YAML)
    from helix_cli.protocols.build import build_experiment
    (plan,) = build_experiment(exp)
    eid, _ = repo.upsert_experiment(exp.name, None, exp.config_json(), [], None, "0", None)
    rid = repo.create_run(eid, plan.run_key, plan.params, plan.coords, plan.columns, 0, 0)
    repo.mark_running(rid, socket.gethostname(), _dead_pid(), None)
    repo.add_samples(rid, [{"step": 0, "t": 0.0, "t_bar": 0.0, "omega": 1.0, "omega_bar": 1.0,
                             "h_bar": 1.0}])
    rep = run(BASE_YAML, repo)
    assert rep.stale_marked == [rid] and rep.planned[0].action == "resume"
    old = next(r for r, _ in repo.list_runs(include_archived=True) if r.id == rid)
    assert old.status == "interrupted" and old.archived and "stale" in old.message
    assert len(repo.sample_rows(rid)) == 1, "the interrupted run keeps its samples"
    (new,) = current(repo)
    assert new.status == "completed" and new.attempt == 2 and rep.exit_code == 0


def test_running_row_of_a_live_process_is_left_alone(repo, fake_solver):
    exp = resolve_text(BASE_YAML)
    from helix_cli.protocols.build import build_experiment
    (plan,) = build_experiment(exp)
    eid, _ = repo.upsert_experiment(exp.name, None, exp.config_json(), [], None, "0", None)
    rid = repo.create_run(eid, plan.run_key, plan.params, plan.coords, plan.columns, 0, 0)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        repo.mark_running(rid, socket.gethostname(), live.pid, None)
        calls, sim = counting(fake_solver)
        rep = run(BASE_YAML, repo, sim)
        # held by another live process: skipped, and not this invocation's failure
        assert rep.planned[0].action == "skip-running" and calls == [], rep.planned[0].action
        assert rep.exit_code == 0, rep.exit_code
        assert current(repo)[0].status == "running"
    finally:
        live.kill()
        live.wait()
    rep = run(BASE_YAML, repo)  # now its owner is gone
    assert rep.stale_marked == [rid] and rep.exit_code == 0


def test_samples_are_committed_in_batches_during_the_run(repo, fake_solver, db_url):
    seen = []
    reader = make_engine(db_url)

    class Spy:
        def __init__(self, sink):
            self.sink, self.n = sink, 0

        def sample(self, s):
            self.sink.sample(s)
            self.n += 1
            if self.n == 12:
                with reader.connect() as c:
                    seen.append(c.execute(select(func.count()).select_from(SampleRow)).scalar())

        def snapshot(self, s):
            self.sink.snapshot(s)

        def should_stop(self):
            return self.sink.should_stop()

    run(BASE_YAML, repo, lambda spec, sink: fake_solver.simulate(spec, Spy(sink)),
        sample_batch=5, commit_seconds=1e9)
    reader.dispose()
    assert seen == [10], f"another connection saw {seen} samples after 12 (batches of 5)"
    assert len(repo.sample_rows(current(repo)[0].id)) == 31


def test_ctrl_c_marks_the_running_row_interrupted(repo, fake_solver):
    class Boom:
        def __init__(self, sink):
            self.sink, self.n = sink, 0

        def sample(self, s):
            self.sink.sample(s)
            self.n += 1
            if self.n == 7:
                raise KeyboardInterrupt

        def snapshot(self, s):
            self.sink.snapshot(s)

        def should_stop(self):
            return False

    rep = run(SWEEP2, repo, lambda spec, sink: fake_solver.simulate(spec, Boom(sink)))
    assert rep.interrupted_by_user and rep.exit_code == 130
    runs = current(repo)
    assert [r.status for r in runs] == ["interrupted", "pending"]
    assert len(repo.sample_rows(runs[0].id)) == 7, "samples before Ctrl-C are kept"
    rep = run(SWEEP2, repo)
    assert [p.action for p in rep.planned] == ["resume", "run"] and rep.exit_code == 0


def test_buckling_time_runs_stop_at_the_threshold(repo, fake_solver):
    text = BASE_YAML.replace("kind: constant\n  omega_bar: 341\n",
                             "kind: buckling_time\n  omega_bars: [340, 360, 400]\n")
    rep = run(text, repo)
    assert rep.exit_code == 0
    for r in current(repo):
        res = repo.result(r.id)
        want = 2.0 / (r.omega_bar - 330.0)   # the fake's tau_bar
        assert r.stopped == "h_bar_threshold" and res.buckled
        assert res.tau_bar == pytest.approx(want, rel=0.06), f"tau_bar {res.tau_bar} vs {want}"
        a = repo.sample_arrays(r.id)
        assert a["h_bar"][-1] <= 0.9 < a["h_bar"][-2], "stopped at the first h_bar <= 0.9"


def _rows_by_key(repo):
    out = {}
    for r in current(repo):
        res = repo.result(r.id)
        out[r.run_key] = {
            "status": r.status, "message": (r.message or "").splitlines()[:1],
            "n_steps": r.n_steps, "n_samples": r.n_samples, "omega_bar": r.omega_bar,
            "samples": repo.sample_rows(r.id),
            "snapshots": [(s["t"], s["positions"].tolist()) for s in repo.snapshots(r.id)],
            "result": None if res is None else {c: getattr(res, c) for c in (
                "buckled", "tau", "f_p_mean", "f_p_std", "h_bar_mean", "f_p_max")}}
    return out


def test_workers_2_gives_the_same_rows_as_serial(tmp_path, fake_solver):
    text = BASE_YAML + "sweep:\n  protocol.omega_bar: [300, 341, 360, 6000]\n"
    repos = [Repository(make_engine(f"sqlite:///{tmp_path}/{n}.sqlite")) for n in ("a", "b")]
    ra = run(text, repos[0])
    rb = run(text, repos[1], workers=2)
    assert ra.exit_code == rb.exit_code == 1, "the 6000 point fails in both"
    a, b = _rows_by_key(repos[0]), _rows_by_key(repos[1])
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == b[k], f"run {k[:12]} differs between serial and --workers 2"
    assert {r.worker for r in current(repos[1])} != {current(repos[0])[0].worker}
    assert sum(v["status"] == "completed" for v in b.values()) == 3


def test_worker_death_fails_only_its_point(tmp_path, fake_solver, monkeypatch):
    # A dying worker breaks the whole ProcessPoolExecutor; the runs in flight with it must be
    # retried (alone), not recorded failed. The sleep keeps 300 and 341 in flight (~0.3 s).
    monkeypatch.setenv("HELIX_FAKE_SLEEP", "0.01")
    text = BASE_YAML + "sweep:\n  protocol.omega_bar: [8000, 300, 341]\n"
    repo = Repository(make_engine(f"sqlite:///{tmp_path}/p.sqlite"))
    rep = run(text, repo, workers=2)
    st = {round(r.omega_bar): r for r in current(repo)}
    assert st[8000].status == "failed" and "died" in st[8000].message, st[8000].message
    assert st[300].status == st[341].status == "completed", {k: v.status for k, v in st.items()}
    assert rep.exit_code == 1
    with repo.engine.connect() as c:
        n = c.execute(select(func.count()).select_from(Run).where(Run.status == "running")).scalar()
    assert n == 0
    assert len(repo.sample_rows(st[300].id)) == 31
    for r, _ in repo.list_runs(include_archived=True):
        if r.archived:  # a victim of the broken pool, retried as a new attempt
            assert r.status == "interrupted" and "pool broke" in r.message, (r.status, r.message)


def test_a_pool_that_breaks_at_submit_keeps_finished_runs_and_retries_the_rest(
        tmp_path, fake_solver, monkeypatch):
    """The race CI hit: a worker died between two submits, so `submit` itself raises
    BrokenProcessPool. The run already finished keeps its result (not computed again); the
    claimed, never-sent one gets a new attempt; nothing stays `running`."""
    from concurrent.futures.process import BrokenProcessPool

    import helix_cli.runner.api as api
    from helix_cli.runner import backends

    class BreakingBackend(backends.SerialBackend):
        capacity = 2

        def __init__(self, handle, break_at):
            super().__init__(handle)
            self.n, self.break_at = 0, break_at

        def submit(self, task):
            self.n += 1
            if self.n == self.break_at:
                raise BrokenProcessPool("a child process terminated abruptly")
            return super().submit(task)

        def broke(self, exc):
            return isinstance(exc, BrokenProcessPool)

    class Conn:
        opened = 0

        def open(self, handle, workers=None):
            Conn.opened += 1
            return BreakingBackend(handle, 2 if Conn.opened == 1 else 0)

        def close(self):
            pass

    monkeypatch.setattr(api, "connect", lambda *a, **k: Conn())
    calls, sim = counting(fake_solver)
    text = BASE_YAML + "sweep:\n  protocol.omega_bar: [300, 341, 360]\n"
    repo = Repository(make_engine(f"sqlite:///{tmp_path}/p.sqlite"))
    rep = run(text, repo, solver=sim, workers=2)
    st = {round(r.omega_bar): r.status for r in current(repo)}
    assert st == {300: "completed", 341: "completed", 360: "completed"}, st
    assert len(calls) == 3, f"{len(calls)} solver calls for 3 points: a finished run was redone"
    assert rep.exit_code == 0 and Conn.opened == 2, (rep.exit_code, Conn.opened)
    archived = [r for r, _ in repo.list_runs(include_archived=True) if r.archived]
    assert [(r.status, round(r.omega_bar)) for r in archived] == [("interrupted", 341)], \
        [(r.status, r.omega_bar, r.message) for r in archived]
    assert "pool broke" in archived[0].message, archived[0].message


def test_a_run_cut_short_at_wall_contact_is_rerun_with_the_contact_model(repo, fake_solver):
    """A completed row with stopped = 'wall_contact' (helix before its contact model) shares
    the run_key of the contact run: the next `helix run` supersedes it (new attempt, old row
    archived) instead of skipping it; the same file with wall.contact: false keeps such rows."""
    run(SWEEP2, repo)
    first = current(repo)
    with repo.Session.begin() as s:
        s.get(Run, first[0].id).stopped = "wall_contact"
    calls, sim = counting(fake_solver)
    rep = run(SWEEP2, repo, solver=sim)
    actions = sorted(p.action for p in rep.planned)
    assert actions == ["skip-completed", "supersede"], f"planned actions {actions}"
    assert len(calls) == 1, f"{len(calls)} runs computed, want 1 (the contact-cut one)"
    now = current(repo)
    assert [r.id for r in now][-1] > first[-1].id and len(now) == 2, [r.id for r in now]
    with repo.Session() as s:
        assert s.get(Run, first[0].id).archived, "the superseded row is not archived"
    rep = run(SWEEP2, repo, solver=sim)
    assert len(calls) == 1 and rep.count("completed") == 0, "a third run recomputed a point"

    off = SWEEP2.replace("wall: {distance_ratio: 0.342}",
                         "wall: {distance_ratio: 0.342, contact: false}")
    run(off, repo)
    with repo.Session.begin() as s:
        cut = [r for r in s.scalars(select(Run).where(Run.archived.is_(False)))
               if r.params["numerics"].get("wall_contact") is False]
        assert len(cut) == 2, f"{len(cut)} contact-off rows, want 2"
        for r in cut:
            r.stopped = "wall_contact"
    n = len(calls)
    rep = run(off, repo, solver=sim)
    assert len(calls) == n, "a contact-off row that stopped at contact was recomputed"
