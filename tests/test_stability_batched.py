"""Several omegas per search step (issue 12 item 6): search.batched_root on growth rates of
known root, and critical_omega with an executor (the omegas of a step evaluated at the same
time), its resume hooks, and a broken executor."""

from __future__ import annotations

import math
from concurrent.futures import BrokenExecutor, Future, ThreadPoolExecutor
import numpy as np
import pytest

from helix_cli.stability import search
from helix_cli.stability.search import BracketError, batched_root, bracketed_root, critical_omega
from test_stability_search import OMEGA_B, LinearMap

SHAPES = {
    "linear": lambda w, r: (w - r) / 50.0,
    "convex": lambda w, r: math.exp((w - r) / 40.0) - 1.0,
    "concave": lambda w, r: 1.0 - math.exp(-(w - r) / 40.0),
    "steep": lambda w, r: math.exp((w - r) / 15.0) - 1.0,
    "wavy": lambda w, r: (w - r) / 50.0 + 0.3 * math.sin((w - r) / 30.0),
}
ROOTS = [(260.0, 250.0, 450.0), (364.1, 250.0, 450.0), (440.0, 250.0, 450.0),
         (364.1, 200.0, 600.0), (520.0, 200.0, 600.0)]


@pytest.mark.parametrize("shape", sorted(SHAPES))
@pytest.mark.parametrize("root,lo,hi", ROOTS)
def test_batched_root_meets_the_target_in_few_steps(shape, root, lo, hi):
    f = SHAPES[shape]
    steps = []

    def many(ws):
        steps.append(list(ws))
        return [f(w, root) for w in ws]

    est, a, b = batched_root(many, lo, hi, 1e-3, 2)
    assert a <= root <= b, f"{shape}: root {root} outside the final bracket [{a}, {b}]"
    assert b - a <= 2e-3 * a * (1 + 1e-12), f"{shape}: bracket {b - a} above 2 rtol omega"
    assert a <= est <= b
    assert all(len(s) <= 2 for s in steps), steps
    omegas = [w for s in steps for w in s]
    assert len(omegas) == len(set(omegas)), f"{shape}: an omega evaluated twice: {omegas}"
    assert len(steps) <= 7, f"{shape}, root {root}: {len(steps)} steps {steps}"
    again = []
    batched_root(lambda ws: again.append(list(ws)) or [f(w, root) for w in ws], lo, hi,
                 1e-3, 2)
    assert again == steps, "the omegas asked for are not a function of the sigmas"


def test_batched_root_takes_fewer_steps_than_one_omega_at_a_time():
    """Over the shapes and roots above: steps of two omegas against single evaluations."""
    batched = serial = 0
    for shape, f in SHAPES.items():
        for root, lo, hi in ROOTS:
            steps = []
            batched_root(lambda ws: steps.append(ws) or [f(w, root) for w in ws], lo, hi,
                         1e-3, 2)
            calls = []
            bracketed_root(lambda w: calls.append(w) or f(w, root), lo, hi, 1e-3)
            batched += len(steps)
            serial += len(calls)
    assert batched <= 0.8 * serial, f"{batched} steps of two omegas vs {serial} single ones"


def test_batched_root_of_width_one_is_bracketed_root():
    f = SHAPES["convex"]
    one = []
    r1 = batched_root(lambda ws: one.extend(ws) or [f(w, 364.1) for w in ws], 250, 450, 1e-3, 1)
    ref = []
    r2 = bracketed_root(lambda w: ref.append(w) or f(w, 364.1), 250, 450, 1e-3)
    assert r1 == r2 and one == ref


@pytest.mark.parametrize("shape", ["convex", "wavy"])
@pytest.mark.parametrize("switch", [1, 2, 3])
def test_a_search_that_gets_a_second_slot_while_it_runs(shape, switch):
    """width a callable (the runner grants a point a freed worker slot while it runs): one
    omega per step until the width read before a step is 2, then steps of two; the target is
    met, no omega twice, and the omegas are a function of the sigmas and the widths read."""
    f, root = SHAPES[shape], 364.1
    reads = []

    def width():
        reads.append(1 if len(reads) < switch else 2)
        return reads[-1]

    steps = []
    est, a, b = batched_root(lambda ws: steps.append(list(ws)) or [f(w, root) for w in ws],
                             250.0, 450.0, 1e-3, width)
    assert a <= root <= b and b - a <= 2e-3 * a * (1 + 1e-12), (a, b)
    omegas = [w for st in steps for w in st]
    assert len(omegas) == len(set(omegas)), f"an omega evaluated twice: {omegas}"
    sizes = [len(st) for st in steps]
    assert 2 in sizes and all(n == 1 for n in sizes[:sizes.index(2)]), sizes
    assert all(n <= 2 for n in sizes), sizes
    serial = []
    bracketed_root(lambda w: serial.append(w) or f(w, root), 250.0, 450.0, 1e-3)
    assert omegas[:2] == serial[:2], "the first two omegas (the thirds) differ"
    widths = iter(reads)
    again = []
    batched_root(lambda ws: again.append(list(ws)) or [f(w, root) for w in ws], 250.0, 450.0,
                 1e-3, lambda: next(widths))
    assert again == steps


def test_without_a_parabola_the_batch_spans_the_secant_and_the_weighted_secant():
    """After a first batch that brackets the root (two points, no parabola yet), the next
    batch runs from the secant's root to the secant's root with the unstable end's sigma
    divided by search.WEIGHTED, on the root's side of the secant's root for a convex sigma
    (also when the stable end's |sigma| is the larger, as at fig7's no-wall point)."""
    for shape, root in (("steep", 364.1), ("convex", 380.0)):
        f = SHAPES[shape]
        steps = []
        batched_root(lambda ws: steps.append(list(ws)) or [f(w, root) for w in ws], 250.0,
                     450.0, 1e-3, 2)
        (a, b), second = steps[0], steps[1]
        s_a, s_b = f(a, root), f(b, root)
        secant = a - s_a * (b - a) / (s_b - s_a)
        weighted = a - s_a * (b - a) / (s_b / search.WEIGHTED - s_a)
        assert second == pytest.approx([secant, weighted]), (shape, second, secant, weighted)
        assert secant < weighted and secant < root, (shape, secant, root, weighted)
    assert abs(f(250.0 + 200 / 3, 380.0)) > abs(f(450.0 - 200 / 3, 380.0))   # stable end larger


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_batched_root_without_a_sign_change_names_every_omega(sign):
    with pytest.raises(BracketError) as err:
        batched_root(lambda ws: [sign * (1.0 + w) for w in ws], 1.0, 4.0, 1e-3, 2)
    assert "1 rad/s" in str(err.value) or "4 rad/s" in str(err.value), str(err.value)
    assert str(err.value).count("sigma(") >= 3, str(err.value)


def test_critical_omega_with_an_executor_matches_the_serial_search():
    serial = critical_omega(LinearMap, 2.0, 4.5, rtol=1e-4, transient_periods=0)
    seen = []
    with ThreadPoolExecutor(1) as ex:
        par = critical_omega(LinearMap, 2.0, 4.5, rtol=1e-4, transient_periods=0,
                             executor=ex, parallel=2, on_point=seen.append)
    for s in (serial, par):
        assert s.omega_b == pytest.approx(OMEGA_B, rel=1e-4), \
            f"omega_b {s.omega_b} vs the map's threshold {OMEGA_B}"
        assert s.hi - s.lo <= 2e-4 * s.lo * (1 + 1e-12)
    omegas = [p.omega for p in par.points]
    assert sorted(p.omega for p in seen) == sorted(omegas) and len(set(omegas)) == len(omegas)
    # resumed from the first three: the same omegas, none of those three computed again
    again = []
    with ThreadPoolExecutor(1) as ex:
        resumed = critical_omega(LinearMap, 2.0, 4.5, rtol=1e-4, transient_periods=0,
                                 executor=ex, parallel=2, on_point=again.append,
                                 known={p.omega: p for p in par.points[:3]})
    assert [p.omega for p in resumed.points] == omegas
    assert sorted(p.omega for p in again) == sorted(omegas[3:]), \
        "the resumed search computed omegas it already knew"
    assert resumed.omega_b == par.omega_b


class _BrokenExecutor:
    """An executor whose workers are dead: every future raises BrokenExecutor."""

    def __init__(self):
        self.submitted = 0

    def submit(self, fn, *args, **kwargs):
        self.submitted += 1
        fut = Future()
        fut.set_exception(BrokenExecutor("a worker process died"))
        return fut


def test_a_broken_executor_is_dropped_and_its_omegas_computed_here():
    ex = _BrokenExecutor()
    s = critical_omega(LinearMap, 2.0, 4.5, rtol=1e-4, transient_periods=0, executor=ex,
                       parallel=2)
    assert s.omega_b == pytest.approx(OMEGA_B, rel=1e-4)
    assert ex.submitted == 1, f"{ex.submitted} omegas submitted to a broken executor"
    assert len({p.omega for p in s.points}) == len(s.points)


def test_remote_growth_rate_warm_starts_from_its_seeds(monkeypatch):
    """remote_growth_rate hands the seeds to growth_rate as start points (floquet.analyse
    warm-starts from start.seed, interpolating towards other.seed)."""
    got = {}

    def fake_growth_rate(build, omega, start=None, other=None, **kwargs):
        got.update(omega=omega, seed=None if start is None else start.seed,
                   other=None if other is None else other.seed, kwargs=kwargs)
        return "point"

    monkeypatch.setattr(search, "growth_rate", fake_growth_rate)
    a, b = ("q", "v", "frames", 2.9), ("q2", "v2", "frames2", 3.2)
    assert search.remote_growth_rate(LinearMap, 3.0, a, {"orbit_tol": 1e-5}, b) == "point"
    assert got == {"omega": 3.0, "seed": a, "other": b,
                   "kwargs": {"orbit_tol": 1e-5, "guess": None}}
    guess = np.ones((4, 2))                   # the Ritz check's start vectors travel along
    search.remote_growth_rate(LinearMap, 3.0, a, {"orbit_tol": 1e-5}, b, guess)
    assert got["kwargs"]["guess"] is guess, got["kwargs"]
    search.remote_growth_rate(LinearMap, 3.0, None, {})
    assert got["seed"] is None and got["other"] is None


def test_seeded_neighbours_picks_one_on_each_side():
    from types import SimpleNamespace as P
    pts = [P(omega=1.0, seed=("s",)), P(omega=2.0, seed=None), P(omega=3.0, seed=("t",)),
           P(omega=4.0, seed=("u",))]
    start, other = search.seeded_neighbours(pts, 2.2)
    assert (start.omega, other.omega) == (3.0, 1.0)
    start, other = search.seeded_neighbours(pts, 5.0)
    assert (start.omega, other) == (4.0, None)
    assert search.seeded_neighbours([P(omega=1.0, seed=None)], 2.0) == (None, None)
