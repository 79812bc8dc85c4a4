"""Print the numbers quoted in docs/analysis.md ("omega_b by stability") and in
tests/test_stability_twirl.py:

    python -m helix_cli.stability.numbers twirl          # Gamma_c vs N, density, dt (~6 min)
    (twirl, helix, point, floquet: the finite-difference products of the full map, every omega
    from rest, as when the numbers quoted with them were measured)
    python -m helix_cli.stability.numbers helix N LO HI  # omega_bar_b of fig7's no-wall point
                                                         # at N nodes, bracket [LO, HI]
    python -m helix_cli.stability.numbers point N WBAR   # sigma_bar and multipliers there at
                                                         # one omega_bar
    python -m helix_cli.stability.numbers direct twirl N [inertia]   # Gamma_c by the direct
                                                         # rotating-frame analysis (steady.py)
    python -m helix_cli.stability.numbers direct point N WBAR...     # sigma_bar of fig7's no-wall
                                                         # point without gravity, per omega
    python -m helix_cli.stability.numbers direct helix N LO HI       # omega_bar_b by Brent on
                                                         # the direct sigma, wall time per sigma
    python -m helix_cli.stability.numbers direct tau-bias N          # what a tau-fit of Eq. S6
                                                         # would extrapolate from that sigma curve
    python -m helix_cli.stability.numbers floquet N WBAR SPP G       # Floquet sigma_bar with SPP
                                                         # steps per period and gravity G [m/s^2]
Fast Floquet (tangent.py products, tangent shooting, warm starts; fig7's points with gravity;
DBAR = fig7's wall.distance_ratio or 'none'; one BLAS thread):
    python -m helix_cli.stability.numbers fast-check N WBAR          # tangent vs central
                                                         # differences: products and multipliers
    python -m helix_cli.stability.numbers fast-bench N WBAR          # wall time of a map, a
                                                         # recorded map, a tangent product
    python -m helix_cli.stability.numbers fast-point N WBAR [DBAR] [fd]  # sigma_bar at one omega,
                                                         # wall time per phase (fd: old products)
    python -m helix_cli.stability.numbers fast-helix N LO HI [DBAR] [spin] [dtF]  # omega_bar_b to 1e-3
                                                         # (search.py), wall time per sigma and in
                                                         # all, min wall gap of each orbit; dtF:
                                                         # F times the steps per period (dt2)
    python -m helix_cli.stability.numbers newton-floor WBAR DBAR N...  # Newton updates per step
                                                         # and the map's change at newton_tol
                                                         # 1e-10, 1e-9, 1e-8; one step's residuals
    python -m helix_cli.stability.numbers plain-gap N WBAR DBAR PERIODS  # the plain run's wall gap
                                                         # after each period (D_bar = 0.12)
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import time

import numpy as np

from helix_cli.stability.search import critical_omega
from helix_cli.stability.twirl import TwirlRod, continuum_critical_gamma, twirl_period_map


def twirl() -> None:
    print(f"continuum Gamma_c: {continuum_critical_gamma(40):.5f} (40 points), "
          f"{continuum_critical_gamma(60):.5f} (60 points)")
    cases = [(10, 1.0, 20), (20, 1.0, 20), (40, 1.0, 20), (80, 1.0, 20), (20, 0.1, 20),
             (20, 1.0, 40)]
    for n, density, spp in cases:
        rod = TwirlRod(density=density)
        t0 = time.perf_counter()
        s = critical_omega(lambda w: twirl_period_map(rod.gamma(w), n_nodes=n, rod_spec=rod,
                                                      steps_per_period=spp),
                           rod.omega(8.0), rod.omega(10.0), rtol=1e-4, transient_periods=8,
                           warm=False)
        p = min(s.points, key=lambda p: abs(p.omega - s.omega_b))
        freq = abs(p.multipliers.exponents[0].imag) * rod.bending_time
        print(f"N = {n:3d}  density {density:g} kg/m^3  {spp} steps/period: "
              f"Gamma_c = {rod.gamma(s.omega_b):.4f} in [{rod.gamma(s.lo):.5f}, "
              f"{rod.gamma(s.hi):.5f}], whirl frequency {freq:.2f} EI/(zeta_perp L^4), "
              f"{len(s.points)} omegas, {s.evaluations} period maps, "
              f"{time.perf_counter() - t0:.0f} s", flush=True)


def _fig7_no_wall(n_nodes: int):
    from pathlib import Path

    from helix_cli.config.resolve import resolve_file

    path = Path(__file__).resolve().parents[2] / "experiments" / "fig7.yaml"
    point = next(p for p in resolve_file(path).points if p.wall is None)
    spec = point.runs()[0].spec()
    return dataclasses.replace(spec, numerics=dataclasses.replace(spec.numerics,
                                                                  n_nodes=n_nodes))


def point(n_nodes: int, omega_bar: float) -> None:
    import numpy as np

    from helix_cli.stability.floquet import analyse
    from helix_cli.stability.spec import spec_period_map, time_scale

    spec = _fig7_no_wall(n_nodes)
    unit = time_scale(spec)
    t0 = time.perf_counter()
    pm = spec_period_map(spec, omega_bar / unit, fast=False)   # the finite-difference path
    p = analyse(pm, transient_periods=20, k=6)
    m = p.multipliers
    print(f"fig7 no wall, N = {n_nodes}, omega_bar = {omega_bar:g}: sigma_bar = "
          f"{p.growth_rate * unit:+.4f}, {pm.steps_per_period} steps per period, orbit "
          f"residual {p.orbit.residual:.1e}, maps {p.evaluations}, "
          f"{time.perf_counter() - t0:.0f} s")
    print("  multipliers", np.array2string(m.values, precision=5))
    print("  exponents x mu l^4/EI", np.array2string(m.exponents * unit, precision=2))


def helix(n_nodes: int, lo: float, hi: float) -> None:
    from helix_cli.stability.spec import critical_omega_bar, time_scale

    spec = _fig7_no_wall(n_nodes)
    unit = time_scale(spec)
    t0 = time.perf_counter()
    wb, err, s = critical_omega_bar(spec, lo, hi, rtol=1e-3, transient_periods=20, fast=False,
                                    warm=False)
    print(f"fig7 no wall, N = {n_nodes}: omega_bar_b = {wb:.2f} +- {err:.2f} "
          f"({len(s.points)} omegas, {s.evaluations} period maps, "
          f"{time.perf_counter() - t0:.0f} s)")
    for p in s.points:
        m = p.multipliers
        print(f"  omega_bar {p.omega * unit:8.3f}  sigma_bar {p.growth_rate * unit:+.4f}  "
              f"mu_max {m.leading:.6f} (|mu| {abs(m.leading):.6f})  orbit residual "
              f"{p.orbit.residual:.1e}  maps {p.evaluations}")


def direct(args: list[str]) -> None:
    """The direct (rotating-frame, no wall, no gravity) analysis of steady.py."""
    from helix_cli.stability import steady

    if args[:1] == ["twirl"] and len(args) in (2, 3):
        n, inertia = int(args[1]), args[2:] == ["inertia"]
        rod = TwirlRod()
        s = steady.critical_omega_direct(steady.twirl_problems(rod, n, inertia),
                                         rod.omega(8.0), rod.omega(10.0), rtol=1e-5)
        p = min(s.points, key=lambda p: abs(p.omega - s.omega_b))
        whirl = (s.omega_b - abs(p.spectrum.leading.imag)) * rod.bending_time
        print(f"direct twirl N = {n}, {'with' if inertia else 'without'} inertia: Gamma_c = "
              f"{rod.gamma(s.omega_b):.5f} (continuum {continuum_critical_gamma(40):.5f}), "
              f"lab whirl frequency {whirl:.2f} EI/(zeta_perp L^4), {len(s.points)} omegas, "
              f"{s.seconds:.1f} s")
        return
    from helix_cli.stability.spec import time_scale

    spec = _fig7_no_wall(int(args[1]))
    unit = time_scale(spec)
    problems = steady.spec_problems(spec)
    if args[:1] == ["point"] and len(args) >= 3:
        start = None
        for wbar in (float(a) for a in args[2:]):
            p = steady.direct_point(problems, wbar / unit, start)
            start = (p.omega, p.state, p.linearization)
            lam = p.spectrum.values[:4] * unit
            print(f"direct fig7 no wall, no gravity, N = {args[1]}, omega_bar = {wbar:g}: "
                  f"sigma_bar = {p.growth_rate * unit:+.4f}, lab frequency "
                  f"{wbar - abs(lam[0].imag):.2f}, residual {p.state.residual:.1e}, "
                  f"{p.seconds:.1f} s", flush=True)
            print("  lambda x mu l^4/EI (rotating frame)", np.array2string(lam, precision=3))
        return
    if args[:1] == ["helix"] and len(args) == 4:
        lo, hi = float(args[2]), float(args[3])
        s = steady.critical_omega_direct(problems, lo / unit, hi / unit, rtol=1e-3)
        print(f"direct fig7 no wall, no gravity, N = {args[1]}: omega_bar_b = "
              f"{s.omega_b * unit:.2f} +- {s.uncertainty * unit:.2f} ({len(s.points)} omegas, "
              f"{s.seconds:.1f} s in all)")
        for p in s.points:
            print(f"  omega_bar {p.omega * unit:8.3f}  sigma_bar {p.growth_rate * unit:+.4f}  "
                  f"residual {p.state.residual:.1e}  {p.seconds:.1f} s")
        return
    if args[:1] == ["tau-bias"] and len(args) == 2:
        from scipy.optimize import curve_fit

        wbars = np.array([280, 290, 310, 330, 360, 400, 450, 500, 600.0])
        sig, start = [], None
        for wbar in wbars:
            p = steady.direct_point(problems, wbar / unit, start)
            start = (p.omega, p.state, p.linearization)
            sig.append(p.growth_rate * unit)
        sig = np.array(sig)
        print("omega_bar", wbars.tolist())
        print("sigma_bar", np.round(sig, 4).tolist())
        for amp in (2.0, 2.6, 4.0):
            tau = amp / sig                   # tau_bar of a run amplifying e^amp at rate sigma
            m = (sig > 0) & (tau < 1.2)       # the runs that buckle within duration_bar 1.2
            (c, wb), _ = curve_fit(lambda x, c, wb: c / (x - wb), wbars[m], tau[m],
                                   p0=(20.0, wbars[m][0] - 50.0))
            print(f"ln(amplification) {amp}: fitted omega_bar {wbars[m].tolist()}: "
                  f"C = {c:.2f}, omega_bar_b of the fit {wb:.1f}")
        return
    print(__doc__)
    sys.exit(2)


def floquet(n_nodes: int, omega_bar: float, spp: int, gravity: float) -> None:
    """Floquet sigma_bar of fig7's no-wall point with spp steps per period and gravity g."""
    import math

    from helix_cli.stability.floquet import analyse
    from helix_cli.stability.spec import spec_period_map, time_scale

    spec = _fig7_no_wall(n_nodes)
    spec = dataclasses.replace(spec, fluid=dataclasses.replace(spec.fluid, gravity=gravity))
    unit = time_scale(spec)
    omega = omega_bar / unit
    spec = dataclasses.replace(spec, numerics=dataclasses.replace(
        spec.numerics, dt=2.0 * math.pi / omega / spp))
    t0 = time.perf_counter()
    pm = spec_period_map(spec, omega, fast=False)
    p = analyse(pm, transient_periods=20, k=6)
    exps = p.multipliers.exponents[:4] * unit
    print(f"floquet fig7 no wall, N = {n_nodes}, omega_bar = {omega_bar:g}, "
          f"{pm.steps_per_period} steps per period, g = {gravity:g}: sigma_bar = "
          f"{p.growth_rate * unit:+.4f}, exponents {np.array2string(exps, precision=3)}, "
          f"orbit residual {p.orbit.residual:.1e}, {time.perf_counter() - t0:.0f} s")


def _fig7_point(n_nodes: int, dbar: str | None = None, spin: bool = False):
    """fig7's point at wall.distance_ratio dbar ('none' or None: no wall; a distance fig7 does
    not sweep, e.g. 5 or 10: fig7.yaml resolved at that distance) at N nodes; spin:
    numerics.rotational_drag on."""
    from pathlib import Path

    from helix_cli.config.resolve import resolve_file

    path = Path(__file__).resolve().parents[2] / "experiments" / "fig7.yaml"
    want = None if dbar in (None, "none", "inf") else float(dbar)
    points = [p for p in resolve_file(path).points
              if (p.wall_distance_ratio is None) == (want is None)
              and (want is None or abs(p.wall_distance_ratio - want) < 1e-9)]
    if not points:                       # a distance fig7 does not sweep: its file at that D_bar
        from helix_cli.config.resolve import resolve_text
        text = re.sub(r"wall\.distance_ratio: \[[^\]]*\]", f"wall.distance_ratio: [{want}]",
                      path.read_text())
        points = list(resolve_text(text, str(path)).points)
    point = points[0]
    spec = point.runs()[0].spec()
    num = dataclasses.replace(spec.numerics, n_nodes=n_nodes,
                              rotational_drag=spin or spec.numerics.rotational_drag)
    return dataclasses.replace(spec, numerics=num)


def _min_gap(spec, point) -> float:
    """Smallest surface gap to the wall over the orbit's period, in r0 (inf without a wall):
    the orbit (seed) integrated once more, the gap taken after every step."""
    from helix_cli.physics.fluid.wall import PlaneWall
    from helix_cli.stability.spec import spec_period_map

    if spec.wall is None or point.seed is None:
        return math.inf
    wall = PlaneWall.from_params(spec.wall)
    r0 = spec.rod.cross_section_radius
    pm = spec_period_map(spec, point.omega)
    from helix_cli.stability.floquet import warm_start

    warm_start(pm, point.seed)
    gap = math.inf
    for i in range(pm.steps_per_period):
        pm.stepper.step(i * pm.dt, pm.dt)
        gap = min(gap, float(np.min(wall.height(pm.rod.positions()))) - r0)
    return gap / r0


def _single_blas():
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1)


def fast_check(n_nodes: int, omega_bar: float) -> None:
    """Tangent products vs central differences of the full map, and the leading multipliers
    both ways, at fig7's no-wall point (N small)."""
    from helix_cli.stability.floquet import leading_multipliers, refine_orbit
    from helix_cli.stability.spec import spec_period_map, time_scale

    _single_blas()
    spec = _fig7_point(n_nodes)
    unit = time_scale(spec)
    pm = spec_period_map(spec, omega_bar / unit)
    pm.advance(10)
    orbit = refine_orbit(pm, pm.state(), products="fd")
    z = orbit.z
    pm(z, record=True)
    rng = np.random.default_rng(0)
    linear = pm._linear
    for trial in range(2):
        d = rng.standard_normal(z.size)
        h = 1e-5 * np.sqrt(z.size) / np.linalg.norm(d)
        ref = (pm(z + h * d) - pm(z - h * d)) / (2.0 * h)
        pm.ensure_trajectory(z)
        for mode in ("linear", "rebuild"):
            pm._linear = linear and mode == "linear"
            for eps in (1e-5, 1e-6, 1e-7, 1e-8):
                j = pm.jvp(d, eps)
                print(f"direction {trial}, drag {mode}, eps {eps:g}: |J d - J d (central, eps "
                      f"1e-5)| / |J d| = {np.linalg.norm(j - ref) / np.linalg.norm(ref):.2e}")
    pm._linear = linear
    t0 = time.perf_counter()
    fd = leading_multipliers(pm, orbit, k=6, products="fd", central=True)
    t1 = time.perf_counter()
    tg = leading_multipliers(pm, orbit, k=6, products="tangent")
    t2 = time.perf_counter()
    print(f"N = {n_nodes}, omega_bar = {omega_bar:g}: leading multipliers, central fd "
          f"({fd.products} products, {t1 - t0:.1f} s):", np.array2string(fd.values[:4], precision=8))
    print(f"  tangent ({tg.products} products, {t2 - t1:.1f} s):",
          np.array2string(tg.values[:4], precision=8))
    print(f"  sigma_bar {fd.growth_rate * unit:+.6f} (fd) {tg.growth_rate * unit:+.6f} (tangent), "
          f"max |mu_fd - mu_tangent| over 4 = {np.max(np.abs(fd.values[:4] - tg.values[:4])):.1e}")


def fast_bench(n_nodes: int, omega_bar: float, repeat: int = 3) -> None:
    """Wall time of one period map (= one finite-difference product), one recorded map and one
    tangent product (drag 'linear' and 'rebuild') in one run, fig7's no-wall point, after a
    5-period transient; ratios against the plain map."""
    from helix_cli.stability.spec import spec_period_map, time_scale

    _single_blas()
    spec = _fig7_point(n_nodes)
    unit = time_scale(spec)
    pm = spec_period_map(spec, omega_bar / unit)
    pm.advance(5)
    z = pm.state()
    d = np.random.default_rng(0).standard_normal(z.size)

    def timed(f) -> float:
        t = time.perf_counter()
        for _ in range(repeat):
            f()
        return (time.perf_counter() - t) / repeat

    load0 = open("/proc/loadavg").read().split()[0]
    t_map = timed(lambda: pm(z))
    t_rec = timed(lambda: pm(z, record=True))
    linear = pm._linear
    t_lin = timed(lambda: pm.jvp(d))
    pm._linear = False
    t_reb = timed(lambda: pm.jvp(d))
    pm._linear = linear
    print(f"fig7 no wall, N = {n_nodes}, omega_bar = {omega_bar:g}, {pm.steps_per_period} steps "
          f"per period, 1 BLAS thread, load {load0} -> {open('/proc/loadavg').read().split()[0]}:")
    print(f"  period map (one forward-difference product) {t_map:.2f} s; recorded map "
          f"{t_rec:.2f} s ({t_rec / t_map:.2f}x)")
    print(f"  tangent product, linear drag {t_lin:.2f} s ({t_map / t_lin:.1f}x faster); "
          f"rebuilt drag {t_reb:.2f} s ({t_map / t_reb:.1f}x faster); central differences "
          f"cost 2 maps ({2 * t_map / t_lin:.1f}x the linear tangent product)")


def newton_floor(omega_bar: float, dbar: str | None, nodes: list[int]) -> None:
    """spec.PERIOD_MAP_NEWTON_TOL: at fig7's point (wall distance dbar) and each N, after a
    2-period transient, one period map at newton_tol 1e-10, 1e-9 and 1e-8: Newton updates and
    factorizations per step, wall time, max |P - P(1e-10)|; then the scaled residual after each
    Newton update of one step at 1e-10 (its round-off floor is where it stops falling)."""
    from helix_cli.stability.spec import spec_period_map, time_scale

    _single_blas()
    for n in nodes:
        spec = _fig7_point(n, dbar)
        pm = spec_period_map(spec, omega_bar / time_scale(spec), newton_tol=1e-10)
        pm.advance(2)
        z, st, images = pm.state(), pm.stepper, {}
        for tol in (1e-10, 1e-9, 1e-8):
            st.numerics = dataclasses.replace(st.numerics, newton_tol=tol)
            n0, f0, t0 = st.newton_iterations, st.factorizations, time.perf_counter()
            images[tol] = pm(z)
            steps = pm.steps_per_period
            print(f"N = {n}, omega_bar = {omega_bar:g}, D_bar = {dbar}, newton_tol {tol:g}: "
                  f"{(st.newton_iterations - n0) / steps:.2f} Newton updates and "
                  f"{(st.factorizations - f0) / steps:.2f} factorizations per step, "
                  f"{time.perf_counter() - t0:.2f} s per map, max |P - P(1e-10)| = "
                  f"{np.max(np.abs(images[tol] - images[1e-10])):.1e}", flush=True)
        residuals = []
        scaled = st.scaled_residual
        st.scaled_residual = lambda g: residuals.append(scaled(g)) or residuals[-1]
        st.numerics = dataclasses.replace(st.numerics, newton_tol=1e-10)
        pm.load(z)
        st.step(0.0, pm.dt)
        print("  scaled residual after each update of one step at 1e-10: "
              + ", ".join(f"{r:.1e}" for r in residuals))


ARNOLDI = {"k": 4, "ncv": 16, "arnoldi_tol": 1e-6}   # the fast defaults of the numbers below


def fast_point(n_nodes: int, omega_bar: float, dbar: str | None = None,
               fd: bool = False) -> None:
    from helix_cli.stability.floquet import analyse
    from helix_cli.stability.spec import spec_period_map, time_scale

    _single_blas()
    spec = _fig7_point(n_nodes, dbar)
    unit = time_scale(spec)
    t0 = time.perf_counter()
    pm = spec_period_map(spec, omega_bar / unit, fast=not fd)
    t1 = time.perf_counter()
    t = time.perf_counter()
    pm(pm.state())
    t_map = time.perf_counter() - t
    kw = {"products": "fd", "k": 6} if fd else dict(ARNOLDI)
    p = analyse(pm, transient_periods=10, **kw)
    m = p.multipliers
    print(f"fig7 D_bar {dbar or 'none'}, N = {n_nodes}, omega_bar = {omega_bar:g}"
          f"{' (finite differences)' if fd else ''}: sigma_bar = {p.growth_rate * unit:+.5f}, "
          f"orbit residual {p.orbit.residual:.1e}, work {p.evaluations}, build {t1 - t0:.1f} s, "
          f"one map {t_map:.2f} s, analysis {p.seconds:.1f} s")
    print("  multipliers", np.array2string(m.values, precision=6))
    print("  exponents x mu l^4/EI", np.array2string(m.exponents * unit, precision=3))


def fast_helix(n_nodes: int, lo: float, hi: float, dbar: str | None = None,
               spin: bool = False, steps_factor: int = 1) -> None:
    from helix_cli.stability.spec import critical_omega_bar, time_scale

    _single_blas()
    spec = _fig7_point(n_nodes, dbar, spin)
    unit = time_scale(spec)
    t0 = time.perf_counter()

    def report(p):
        print(f"  omega_bar {p.omega * unit:8.3f}  sigma_bar {p.growth_rate * unit:+.4f}  "
              f"|mu_max| {abs(p.multipliers.leading):.6f} arg {np.angle(p.multipliers.leading):+.4f}"
              f"  orbit residual {p.orbit.residual:.1e}  work {p.evaluations}  "
              f"{p.seconds:.1f} s", flush=True)

    wb, err, s = critical_omega_bar(spec, lo, hi, rtol=1e-3,  
                                    on_point=report, steps_factor=steps_factor, **ARNOLDI)
    wall = time.perf_counter() - t0
    gaps = [_min_gap(spec, p) for p in s.points] if spec.wall is not None else []
    print(f"fig7 D_bar {dbar or 'none'}{' spin drag' if spin else ''}, N = {n_nodes}"
          f"{f', {steps_factor} x the steps per period' if steps_factor > 1 else ''}: "
          f"omega_bar_b = {wb:.2f} +- {err:.2f} ({100 * err / wb:.2f} %), {len(s.points)} omegas, "
          f"{wall:.0f} s wall ({wall / len(s.points):.0f} s per sigma), load "
          f"{open('/proc/loadavg').read().split()[0]}")
    if gaps:
        print("  min wall gap of each orbit [r0]:", [round(g, 3) for g in gaps])


def plain_gap(n_nodes: int, omega_bar: float, dbar: str, periods: int) -> None:
    """The plain run (the period map's own stepper from the omega = 0 equilibrium, constant
    omega) for `periods` clamp periods: the surface gap to the wall at clamp phase 0 after
    each period, in r0 (does the rod settle into a T-periodic orbit clear of the wall?)."""
    from helix_cli.physics.fluid.wall import PlaneWall
    from helix_cli.stability.spec import spec_period_map, time_scale

    _single_blas()
    spec = _fig7_point(n_nodes, dbar)
    pm = spec_period_map(spec, omega_bar / time_scale(spec))
    wall = PlaneWall.from_params(spec.wall)
    r0 = spec.rod.cross_section_radius
    gaps = []
    for _ in range(periods):
        pm.advance(1)
        gaps.append((float(np.min(wall.height(pm.rod.positions()))) - r0) / r0)
    print(f"fig7 D_bar {dbar}, N = {n_nodes}, omega_bar = {omega_bar:g}: wall gap [r0] at clamp "
          f"phase 0 after each of {periods} periods:")
    for k in range(0, periods, 10):
        print(f"  periods {k + 1:4d}-{min(k + 10, periods):4d}: " +
              " ".join(f"{g:.2f}" for g in gaps[k:k + 10]))
    mins = [i + 1 for i in range(1, periods - 1)
            if gaps[i] < gaps[i - 1] and gaps[i] <= gaps[i + 1] and gaps[i] < 1.0]
    print(f"  local minima below 1 r0 at periods {mins}: "
          + ", ".join(f"{gaps[i - 1]:.2f}" for i in mins))


def _arg(text: str, kind: type):
    """A command-line value as int or float; anything else: one message and exit 2."""
    try:
        return kind(text)
    except ValueError:
        print(f"error: {text!r} is not {'an integer' if kind is int else 'a number'} "
              f"(usage below)\n{__doc__}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    if sys.argv[1:2] == ["fast-check"] and len(sys.argv) == 4:
        fast_check(_arg(sys.argv[2], int), _arg(sys.argv[3], float))
    elif sys.argv[1:2] == ["fast-bench"] and len(sys.argv) == 4:
        fast_bench(_arg(sys.argv[2], int), _arg(sys.argv[3], float))
    elif sys.argv[1:2] == ["fast-point"] and len(sys.argv) in (4, 5, 6):
        fast_point(_arg(sys.argv[2], int), _arg(sys.argv[3], float),
                   sys.argv[4] if len(sys.argv) > 4 else None, sys.argv[5:6] == ["fd"])
    elif sys.argv[1:2] == ["fast-helix"] and 5 <= len(sys.argv) <= 8:
        extra = sys.argv[6:]
        factor = next((int(a[2:]) for a in extra if re.fullmatch(r"dt\d+", a)), 1)
        fast_helix(_arg(sys.argv[2], int), _arg(sys.argv[3], float), _arg(sys.argv[4], float),
                   sys.argv[5] if len(sys.argv) > 5 else None, "spin" in extra, factor)
    elif sys.argv[1:2] == ["newton-floor"] and len(sys.argv) >= 5:
        newton_floor(_arg(sys.argv[2], float), sys.argv[3], [_arg(a, int) for a in sys.argv[4:]])
    elif sys.argv[1:2] == ["plain-gap"] and len(sys.argv) == 6:
        plain_gap(_arg(sys.argv[2], int), _arg(sys.argv[3], float), sys.argv[4], _arg(sys.argv[5], int))
    elif sys.argv[1:2] == ["direct"]:
        direct(sys.argv[2:])
    elif sys.argv[1:2] == ["floquet"] and len(sys.argv) == 6:
        floquet(_arg(sys.argv[2], int), _arg(sys.argv[3], float), _arg(sys.argv[4], int), _arg(sys.argv[5], float))
    elif sys.argv[1:2] == ["twirl"]:
        twirl()
    elif sys.argv[1:2] == ["helix"] and len(sys.argv) == 5:
        helix(_arg(sys.argv[2], int), _arg(sys.argv[3], float), _arg(sys.argv[4], float))
    elif sys.argv[1:2] == ["point"] and len(sys.argv) == 4:
        point(_arg(sys.argv[2], int), _arg(sys.argv[3], float))
    else:
        print(__doc__)
        sys.exit(2)
