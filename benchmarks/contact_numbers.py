"""Numbers quoted in docs/model.md (section Contact).  Run:

    OPENBLAS_NUM_THREADS=1 python benchmarks/contact_numbers.py [--representative] [--cost]
        [--step-cost] [--newton] [--friction] [--compile]

Default: a straight rod dropped onto the wall (the setting of tests/test_contact_wall.py):
rest gaps and total normal force vs its net weight.
--cost: the cost of the contact terms per Newton iterate when no pair is active (the
quickstart's rest helix), and the quickstart at a quarter of its duration with contact on
and off (wall time, and whether the samples are identical).
--step-cost: ms per time step (issue 13 item 6), in one run: contact off and on but inactive
(the quickstart, D_bar = 0.342: no pair within d_hat), and on and active (experiments/
postbuckling.yaml's omega_bar = 400 run at D_bar = 0.143, advanced with contact to the first
step with the wall barrier active, and further to the first with a self-contact pair active;
from each of these states the same steps are timed on a deep copy with the contact loads and
on one without them). Each variant is timed REPEATS times, interleaved, and the fastest kept
(the machine is shared); printed: ms/step, Newton iterations per step, the ratios.
--newton: Newton iterations and factorizations per step with self-contact active, contact on
and off, chord contraction 0.25 (default) and 0.1, and with the pair blocks projected to
negative semi-definite (counts; the function's doc).
--friction: the representative rod at D_bar = 0.12, omega_bar = 420 to t_bar = 0.25 without
and with wall.friction 0.5.
--compile: the contact kernels' JIT cost in a fresh process, cold and warm Numba cache.
--representative: the representative rod at D_bar = 0.12, omega_bar = 420 to t_bar = 0.6
with contact (issue 13 item 3): penetration, wall force while in contact, self-contact, h_bar.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import sys
import time
import timeit
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from helix_cli import driver  # noqa: E402
from helix_cli.config.resolve import resolve_text  # noqa: E402
from helix_cli.integrator import ImplicitEuler  # noqa: E402
from helix_cli.physics.contact import kernels as K  # noqa: E402
from helix_cli.physics.contact.barrier import Barrier  # noqa: E402
from helix_cli.physics.contact.self import SelfContact  # noqa: E402
from helix_cli.physics.contact.wall import WallContact  # noqa: E402
from helix_cli.physics.fluid.coupling import HydrodynamicDrag, RFTModel  # noqa: E402
from helix_cli.physics.fluid.wall import PlaneWall  # noqa: E402
from helix_cli.physics.params import NumericsParams, RodParams  # noqa: E402
from helix_cli.physics.rod.geometry import straight_nodes  # noqa: E402
from helix_cli.physics.rod.gravity import Gravity  # noqa: E402
from helix_cli.physics.rod.rod import DiscreteRod  # noqa: E402
from helix_cli.protocols.build import build_experiment  # noqa: E402
from helix_cli.simulation import MemorySink  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402


def drop() -> None:
    r0, L, n, rho_m, g = 1.58e-3, 0.03, 16, 1000.0, 9.81
    p = RodParams(young_modulus=1.255e6, shear_modulus=1.255e6 / 3, density=1273.0,
                  cross_section_radius=r0, axial_length=L, pitch=0.02, helix_radius=0.005)
    rod = DiscreteRod(straight_nodes(L, n, origin=(0.0, 0.0, 2.5 * r0)), p)
    weight = (p.density - rho_m) * p.area * g * rod.node_length.sum()
    bar = Barrier(0.5 * r0, 0.01 * r0)
    c = WallContact(PlaneWall.from_point_normal((0, 0, 0), (0, 0, 1)), r0, rod.node_length,
                    bar, bar.stiffness(weight / rod.node_length.sum(), 0.1 * r0))
    loads = [Gravity(rod, rho_m, g, direction=(0, 0, -1)),
             HydrodynamicDrag(RFTModel(1.0, r0, p.pitch, p.helix_radius), n_nodes=n), c]
    st = ImplicitEuler(rod, [], loads, NumericsParams(), dt_nominal=2e-3)
    for k in range(1000):
        st.step(k * 2e-3, 2e-3)
    x = rod.positions()
    gaps, total = c.gaps(x), c.normal_forces(x).sum()
    print(f"drop: rest gaps {gaps.min() / r0:.5f} .. {gaps.max() / r0:.5f} r0 (d_ref 0.1 r0); "
          f"total normal force {total:.9e} N, net weight {weight:.9e} N, "
          f"relative difference {total / weight - 1:.1e}")


def _plan(changes=None):
    data = yaml.safe_load((ROOT / "experiments" / "quickstart.yaml").read_text())
    for (section, key), value in (changes or {}).items():
        data.setdefault(section, {})[key] = value
    return build_experiment(resolve_text(yaml.safe_dump(data)))[0]


def cost() -> None:
    spec = _plan().spec
    rod = driver.build_rod(spec)
    wall, own = driver.build_contacts(spec, rod)
    x = rod.positions()
    n = 500
    for name, f in (("wall.force", lambda: wall.force(x)),
                    ("wall.jacobian", lambda: wall.jacobian(x)),
                    ("self.force", lambda: own.force(x)),
                    ("self.jacobian", lambda: own.jacobian(x))):
        t = min(timeit.repeat(f, number=n, repeat=3)) / n
        print(f"cost: {name} {t * 1e6:.0f} us per call, inactive (N = {rod.n_nodes})")
    out = {}
    for name, on in (("on", True), ("off", False)):
        plan = _plan({("wall", "contact"): on, ("rod", "self_contact"): on})
        spec = dataclasses.replace(plan.spec, duration=plan.spec.duration / 4)
        sink = MemorySink()
        t0 = time.perf_counter()
        res = driver.simulate(spec, sink)
        out[name] = (time.perf_counter() - t0, res.n_steps,
                     np.array([[s.t, s.h_bar, s.f_p, s.torque] for s in sink.samples]))
    same = out["on"][2].tobytes() == out["off"][2].tobytes()
    print(f"cost: quickstart to t_bar = 0.05, {out['on'][1]} steps: contact on "
          f"{out['on'][0]:.1f} s, off {out['off'][0]:.1f} s (+{out['on'][0] / out['off'][0] - 1:.0%}); "
          f"samples identical: {same}")


REPEATS = 5


def _stepper(spec):
    """(stepper, loads, dt) after the omega = 0 equilibrium (driver.prepare, as simulate)."""
    run = driver.prepare(spec)
    return run.stepper, run.loads, run.dt


def _without_contact(st):
    st = copy.deepcopy(st)
    st.forces = [f for f in st.forces if not isinstance(f, (WallContact, SelfContact))]
    return st


def _time_steps(st, t0, dt, n):
    """(ms per step, Newton iterations per step, positions after each step) of n steps of a
    copy of st."""
    st = copy.deepcopy(st)
    inside = [0.0]
    for f in st.forces:                 # time spent in the contact terms themselves
        if isinstance(f, (WallContact, SelfContact)):
            for name in ("begin_step", "force", "jacobian", "end_step"):
                def timed(*a, _m=getattr(f, name), **k):
                    t1 = time.perf_counter()
                    try:
                        return _m(*a, **k)
                    finally:
                        inside[0] += time.perf_counter() - t1
                setattr(f, name, timed)
    it0 = st.newton_iterations
    xs = []
    cuts = 0
    t = time.perf_counter()
    for k in range(n):
        cuts += st.step(t0 + k * dt, dt).cuts
        xs.append(st.rod.positions().copy())
    ms = (time.perf_counter() - t) / n * 1e3
    return ms, (st.newton_iterations - it0) / n, xs, inside[0] / n * 1e3, cuts


def _compare(label, variants, t0, dt, n):
    """Time each (name, stepper) REPEATS times, interleaved; print ms/step and the ratio to
    the first variant."""
    best = {name: (np.inf, 0.0, None, 0.0, 0) for name, _ in variants}
    for _ in range(REPEATS):
        for name, st in variants:
            r = _time_steps(st, t0, dt, n)
            if r[0] < best[name][0]:
                best[name] = r
    base, base_its = best[variants[0][0]][0], best[variants[0][0]][1]
    for name, _ in variants:
        ms, its, _, inside, cuts = best[name]
        print(f"step-cost: {label}: {name:<26s} {ms:7.2f} ms/step  {its:.2f} Newton it/step  "
              f"ratio {ms / base:.3f} (Newton iterations x{its / base_its:.3f}, counting "
              f"those of failed attempts; {cuts} dt cuts); in the contact terms {inside:.3f} "
              f"ms/step = {inside / ms:.2%} of the step")
    return best


def _isolated(st, loads, t0, dt, ms_step, its):
    """The contact terms' calls of one inactive step (begin_step, force at each Newton
    iterate, one jacobian, end_step), timed alone (timeit, fastest of 7) on copies at the
    step's start: their cost without the timing wrappers, against the step without contact."""
    st = copy.deepcopy(st)
    x = st.rod.positions()
    terms = [f for f in st.forces if isinstance(f, (WallContact, SelfContact))]
    n_force = int(round(its)) + 1

    def one_step():
        for f in terms:
            f.begin_step(x, x, t0, dt)
        for k in range(n_force):
            xi = x + (1e-9 * (k + 1))
            for f in terms:
                f.force(xi)
        for f in terms:
            f.jacobian(xi)
            f.end_step(xi, xi)

    n = 2000
    us = min(timeit.repeat(one_step, number=n, repeat=7)) / n * 1e6
    print(f"step-cost: inactive: the contact calls of one step alone ({n_force} force, 1 "
          f"jacobian per term): {us:.1f} us = {us / (ms_step * 1e3):.2%} of the step without "
          f"contact ({ms_step:.2f} ms)")


def _active(loads, x):
    """(wall nodes, self pairs) with an active barrier at positions x."""
    return (int(np.sum(loads.wall_contact.normal_forces(x) > 0)),
            int(loads.self_contact.pair_forces(x)[0].shape[0]))


def step_cost(n_steps: int = 60) -> None:
    with threadpool_limits(1):
        plan = _plan()
        on, loads_on, dt = _stepper(plan.spec)
        off, _, _ = _stepper(_plan({("wall", "contact"): False,
                                    ("rod", "self_contact"): False}).spec)
        t0 = 0.0
        for _ in range(20):                        # past the start-up transient
            on.step(t0, dt)
            off.step(t0, dt)
            t0 += dt
        x = on.rod.positions()
        r0 = plan.spec.rod.cross_section_radius
        print(f"step-cost: quickstart D_bar 0.342, N = {on.rod.n_nodes}, dt = {dt:.4g} s, "
              f"{n_steps} steps from t = {t0:.3f} s; wall gap "
              f"{float(np.min(loads_on.wall_contact.gaps(x))) / r0:.2f} r0 (d_hat "
              f"{loads_on.wall_contact.barrier.d_hat / r0:.2f} r0), self_gap "
              f"{(loads_on.self_contact.min_gap(x) or float('nan')) / r0:.2f} r0")
        best = _compare("inactive", [("contact off", off), ("contact on, inactive", on),
                                     ("contact off (again)", copy.deepcopy(off))],
                        t0, dt, n_steps)
        xa, xb = best["contact off"][2], best["contact on, inactive"][2]
        same = all(a.tobytes() == b.tobytes() for a, b in zip(xa, xb))
        print(f"step-cost: inactive: positions bitwise identical at every step: {same}; "
              f"steps with an active barrier: {sum(any(_active(loads_on, y)) for y in xb)}; "
              f"noise floor: the same stepper twice differs by "
              f"{best['contact off (again)'][0] / best['contact off'][0] - 1:+.1%}")
        _isolated(on, loads_on, t0, dt, best["contact off"][0], best["contact off"][1])

        data = yaml.safe_load((ROOT / "experiments" / "postbuckling.yaml").read_text())
        data.pop("sweep", None)
        data["protocol"]["omega_bar"] = 400
        spec = build_experiment(resolve_text(yaml.safe_dump(data)))[0].spec
        st, loads, dt = _stepper(spec)
        t, t_wait = 0.0, time.perf_counter()
        for what in ("wall", "self"):
            while _active(loads, st.rod.positions())[0 if what == "wall" else 1] == 0:
                st.step(t, dt)
                t += dt
                if t > spec.duration:
                    raise SystemExit(f"no {what} contact within the duration")
            n_wall, n_self = _active(loads, st.rod.positions())
            print(f"step-cost: postbuckling omega_bar 400, D_bar 0.143, N = {st.rod.n_nodes}, "
                  f"dt = {dt:.4g} s: first {what} contact at t = {t:.2f} s (reached in "
                  f"{time.perf_counter() - t_wait:.0f} s): {n_wall} wall nodes, {n_self} self "
                  f"pairs active")
            best = _compare(f"active ({what})", [("contact off (same state)",
                                                  _without_contact(st)),
                                                 ("contact on, active", st)], t, dt, n_steps)
            if what == "self":          # the compiled contact terms against their NumPy path
                K.use_numpy_reference(True)
                try:
                    _, _, x_ref, _, _ = _time_steps(st, t, dt, n_steps)
                finally:
                    K.use_numpy_reference(False)
                dx = max(float(np.max(np.abs(a - b))) for a, b in
                         zip(best["contact on, active"][2], x_ref))
                print(f"step-cost: active (self): positions with the compiled contact kernels "
                      f"vs their NumPy reference (the code before them), largest difference "
                      f"over the {n_steps} steps: {dx:.2e} m = {dx / spec.rod.cross_section_radius:.1e} r0")
            acts = [_active(loads, y) for y in best["contact on, active"][2]]
            print(f"step-cost: active ({what}): of the {n_steps} steps with contact on, "
                  f"{sum(a[0] > 0 for a in acts)} have wall nodes and "
                  f"{sum(a[1] > 0 for a in acts)} self pairs active (mean "
                  f"{np.mean([a[0] for a in acts]):.1f} nodes, {np.mean([a[1] for a in acts]):.1f} "
                  f"pairs)")


def newton(n_steps: int = 60) -> None:
    """Why self-contact costs Newton iterations (counts, independent of the machine's load):
    from the first step with an active self-contact pair of the postbuckling omega_bar = 400
    run (as --step-cost), the same n_steps with contact on and off, with the integrator's
    chord contraction 0.25 (the default) and 0.1, and with the pair blocks projected to
    negative semi-definite (IPC's projection); and the residuals of the first steps."""
    from helix_cli.integrator import base
    with threadpool_limits(1):
        data = yaml.safe_load((ROOT / "experiments" / "postbuckling.yaml").read_text())
        data.pop("sweep", None)
        data["protocol"]["omega_bar"] = 400
        spec = build_experiment(resolve_text(yaml.safe_dump(data)))[0].spec
        st, loads, dt = _stepper(spec)
        t = 0.0
        while _active(loads, st.rod.positions())[1] == 0:
            st.step(t, dt)
            t += dt
        print(f"newton: first self contact at t = {t:.2f} s; {n_steps} steps from there")

        def count(stepper, label, trace=0):
            stepper = copy.deepcopy(stepper)
            it0, f0, cuts, acc = stepper.newton_iterations, stepper.factorizations, 0, 0
            res = []
            orig = base.NewtonStepper.scaled_residual

            def logged(self, G):
                r = orig(self, G)
                res.append(r)
                return r
            for k in range(n_steps):
                res.clear()
                if k < trace:
                    base.NewtonStepper.scaled_residual = logged
                try:
                    stats = stepper.step(t + k * dt, dt)
                finally:
                    base.NewtonStepper.scaled_residual = orig
                cuts += stats.cuts
                acc += stats.newton_iterations
                if k < trace:
                    print(f"newton: {label}: step {k}: residuals "
                          + " ".join(f"{r:.1e}" for r in res))
            print(f"newton: {label}: {(stepper.newton_iterations - it0) / n_steps:.2f} "
                  f"iterations per step ({acc / n_steps:.2f} in accepted attempts), "
                  f"{(stepper.factorizations - f0) / n_steps:.2f} factorizations, {cuts} dt cuts")

        default = base.CHORD_CONTRACTION
        try:
            for cc in (default, 0.1):
                base.CHORD_CONTRACTION = cc
                count(_without_contact(st), f"chord {cc:g}, contact off",
                      trace=4 if cc == default else 0)
                count(st, f"chord {cc:g}, contact on", trace=4 if cc == default else 0)
        finally:
            base.CHORD_CONTRACTION = default
        own = SelfContact.jacobian

        def projected(self, x_new):
            J = own(self, x_new)
            if J is None:
                return None
            dense = J.toarray()
            lam, vec = np.linalg.eigh(0.5 * (dense + dense.T))
            return (vec * np.minimum(lam, 0.0)) @ vec.T      # force Jacobian NSD
        SelfContact.jacobian = projected
        try:
            count(st, "chord 0.25, contact on, pair blocks projected to NSD")
        finally:
            SelfContact.jacobian = own


def friction() -> None:
    """The representative rod at D_bar = 0.12, omega_bar = 420 to t_bar = 0.25 (through its
    first wall contact at t_bar ~ 0.156) without and with wall friction mu_f = 0.5 (through
    the YAML: wall.friction): completion, gaps, h_bar, wall time."""
    with threadpool_limits(1):
        for mu in (0.0, 0.5):
            plan = _plan({("wall", "distance_ratio"): 0.12, ("protocol", "omega_bar"): 420,
                          ("protocol", "duration_bar"): 0.25, ("wall", "friction"): mu})
            r0 = plan.spec.rod.cross_section_radius
            sink = MemorySink()
            t0 = time.perf_counter()
            res = driver.simulate(plan.spec, sink)
            wall_time = time.perf_counter() - t0
            g = np.array([s.wall_gap for s in sink.samples])
            hb = np.array([s.h_bar for s in sink.samples])
            d_hat = plan.spec.numerics.contact_distance_ratio * r0
            print(f"friction: mu_f {mu}: stopped = {res.stopped}, t_end {res.t_end:.2f} s, "
                  f"{res.n_steps} steps, wall time {wall_time:.0f} s; min wall_gap "
                  f"{g.min() / r0:.4f} r0, {int(np.sum(g < d_hat))} of {g.size} samples within "
                  f"d_hat; h_bar at the end {hb[-1]:.4f}")


_COMPILE_PROBE = """
import time, numpy as np
t0 = time.perf_counter()
from helix_cli.physics.contact import kernels as K
x = np.random.default_rng(0).normal(size=(20, 3))
p = np.array([[0, 10]], dtype=np.int64)
K.min_height(x, np.zeros(3), np.array([0.0, 0.0, 1.0]))
K.max_displacement(x, x); K.max_edge_length(x); K.min_pair_midpoint_distance(x, p)
K.same(x, x); K.near_pairs(x, 1.0, np.arange(20.0), 3.0)
K.wall_contact(x, np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.1, 0.05, 0.001, 1.0,
               np.ones(20), np.zeros((20, 3)), np.zeros(20))
b = (np.empty(1, np.int64), np.empty(1), np.empty((1, 12, 12)), np.empty((1, 12, 5)),
     np.empty((1, 12, 5)), np.empty(1, np.int64))
na = K.self_contact(x, p, 0.0, 100.0, 0.01, 1.0, np.zeros((20, 3)), *b)
K.low_rank_fill(p[:na], b[3][:na], b[4][:na], b[5][:na], 60)
print(f"{time.perf_counter() - t0:.2f}")
"""


def compile_cost() -> None:
    """Import and first call of every contact kernel in a fresh process: with an empty Numba
    cache (NUMBA_CACHE_DIR a new directory: what a fresh clone or a change of kernels.py
    pays once) and then with that cache filled (every later process)."""
    import os
    import subprocess
    import tempfile
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
        for what in ("cold cache", "warm cache"):
            out = subprocess.run([sys.executable, "-c", _COMPILE_PROBE], env=env, check=True,
                                 capture_output=True, text=True).stdout.strip()
            print(f"compile: contact kernels, {what}: {out} s (import + first calls)")


def representative() -> None:
    plan = _plan({("wall", "distance_ratio"): 0.12, ("protocol", "omega_bar"): 420,
                  ("protocol", "duration_bar"): 0.6})
    spec = plan.spec
    r0 = spec.rod.cross_section_radius
    d_hat = spec.numerics.contact_distance_ratio * r0
    sink = MemorySink()
    t0 = time.perf_counter()
    res = driver.simulate(spec, sink)
    wall_time = time.perf_counter() - t0
    S = sink.samples
    t = np.array([s.t for s in S])
    g = np.array([s.wall_gap for s in S])
    f = np.array([s.contact_force for s in S])
    sg = np.array([np.nan if s.self_gap is None else s.self_gap for s in S])
    sf = np.array([s.self_contact_force for s in S])
    hb = np.array([s.h_bar for s in S])
    on = g < d_hat
    print(f"representative D_bar 0.12, omega_bar 420: stopped = {res.stopped}, t_end "
          f"{res.t_end:.2f} s, {res.n_steps} steps, N = {res.n_nodes}, wall time {wall_time:.0f} s")
    print(f"  min wall_gap {np.min(g) / r0:.4f} r0; {on.sum()} of {g.size} samples within "
          f"d_hat, first at t = {t[on][0] if on.any() else float('nan'):.2f} s "
          f"(t_bar {t[on][0] / spec.duration * 0.6 if on.any() else float('nan'):.3f})")
    if on.any():
        print(f"  wall contact_force in those samples: min {f[on].min():.3e} N, max "
              f"{f[on].max():.3e} N, all > 0: {bool(np.all(f[on] > 0))}")
    print(f"  min self_gap {np.nanmin(sg) / r0:.3f} r0, max self_contact_force {sf.max():.3e} N; "
          f"h_bar min {hb.min():.3f}, final {hb[-1]:.3f}")
    off = _plan({("wall", "distance_ratio"): 0.12, ("protocol", "omega_bar"): 420,
                 ("protocol", "duration_bar"): 0.6, ("wall", "contact"): False,
                 ("rod", "self_contact"): False}).spec
    res = driver.simulate(off, MemorySink())
    print(f"  the same with wall.contact / rod.self_contact false: stopped = {res.stopped} at "
          f"t = {res.t_end:.2f} s (t_bar {res.t_end / off.duration * 0.6:.3f})")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--cost", action="store_true")
    ap.add_argument("--representative", action="store_true")
    ap.add_argument("--step-cost", action="store_true")
    ap.add_argument("--newton", action="store_true")
    ap.add_argument("--friction", action="store_true")
    ap.add_argument("--compile", action="store_true")
    a = ap.parse_args()
    drop()
    if a.cost:
        cost()
    if a.representative:
        representative()
    if a.step_cost:
        step_cost()
    if a.newton:
        newton()
    if a.friction:
        friction()
    if a.compile:
        compile_cost()
