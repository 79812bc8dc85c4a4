"""Issue 12 item 3: do the linear growth rates describe the nonlinear runs?

For fig7's no-wall point WITHOUT weight (g = 0: then the unbuckled state is a steady shape in
the frame turning with the clamp, and the direct analysis of helix_cli/stability/steady.py
gives its exact eigenvalues, validated against the period-map Floquet analysis in
docs/analysis.md), at a few omega above omega_b:

1. the direct analysis: the steady shape y* (clamp phase 0), the leading eigenvalue
   lambda = sigma + i w of  lambda C xi = -K xi  and its LEFT eigenvector psi
   (psi^H (lambda C + K) = 0);
2. a plain run exactly as `helix run` makes it (driver.prepare: the omega = 0 equilibrium,
   the clamp turning at constant omega from t = 0, dt auto = T/100, backward Euler), sampled
   once per clamp period T (at t = kT the lab frame and the co-rotating frame coincide);
3. the modal amplitude of the run, a_k = psi^H C (x(kT) - y*) (positions only: C is the
   resistance on the positions, zero on the angles without spin drag). In the linear regime
   a_k = c + A e^{lambda k T}, with c the constant offset of the stepper's orbit from the exact
   steady shape (time-step error), so the increments da_k = a_{k+1} - a_k grow exactly as
   e^{lambda k T}: their log-slope is the run's growth rate, their phase advance per period
   its frequency. Both are compared with sigma and w, and with the period-map value at the
   run's own dt (docs/analysis.md: backward Euler at T/100 lowers sigma_bar by ~0.10-0.15);
4. tau of the run (first h_bar <= 0.9, Sec. S4) against ln(amplification) / sigma: the
   amplitude the mode has reached at tau, |A| e^{sigma tau}, should not depend on omega if tau
   is the linear growth time of one mode from the run's start-up perturbation.

    OPENBLAS_NUM_THREADS=1 python benchmarks/growth_numbers.py [--dt-factor F] [--local] [N] [OMEGA_BAR ...]
    OPENBLAS_NUM_THREADS=1 python benchmarks/growth_numbers.py --weight [--wall D_BAR] N OMEGA_BAR...

--weight: the same comparison WITH weight, where only the Floquet analysis applies
(`main_weight`).

--dt-factor F runs with F times as many steps per period as dt auto (T/100); --local prints
the mode's amplitude and local growth rate every 0.2 t_bar.

HELIX_GROWTH_CACHE=DIR keeps each run's per-period positions in DIR (reruns then only redo
the analysis). Defaults: N = 100, omega_bar = 300 330 360 400 (omega_bar_b = 273.22 at N = 100 without
weight, docs/analysis.md).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg as la
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from helix_cli import driver  # noqa: E402
from helix_cli import measurements as meas  # noqa: E402
from helix_cli.simulation import OmegaSchedule  # noqa: E402
from helix_cli.stability import steady  # noqa: E402
from helix_cli.stability.numbers import _fig7_no_wall  # noqa: E402
from helix_cli.stability.spec import time_scale  # noqa: E402


@dataclasses.dataclass
class Mode:
    """The leading mode at one omega: lambda [1/s], left eigenvector psi (n_free,) scaled so
    that a = psi^H C xi is the mode's amplitude in metres (its right eigenvector phi with
    largest position component 1: psi^H C phi = 1), the
    damping C (n_free, n_free), the steady positions y* (N, 3) [m] and the free-DOF indices
    of the positions of the free nodes."""

    lam: complex
    psi: np.ndarray
    C: np.ndarray
    y: np.ndarray
    free: np.ndarray


def weightless(n_nodes: int):
    spec = _fig7_no_wall(n_nodes)
    return dataclasses.replace(spec, fluid=dataclasses.replace(spec.fluid, gravity=0.0))


def leading_mode(spec, omega: float) -> Mode:
    problem_at = steady.spec_problems(spec)
    point = steady.direct_point(problem_at, omega)
    lin = point.linearization
    lead = point.spectrum.leading
    vals, left, right = la.eig(-lin.K, lin.C, left=True, right=True)
    finite = np.isfinite(vals)
    i = int(np.argmin(np.where(finite, np.abs(vals - lead), np.inf)))
    if abs(vals[i] - lead) > 1e-6 * abs(lead):
        raise RuntimeError(f"left eigenproblem: nearest eigenvalue {vals[i]} to {lead}")
    prob = problem_at(omega)
    rod = prob.rod
    phi = right[:, i]
    pos = np.isin(prob.free, rod.node_dofs.ravel())
    phi = phi / np.max(np.abs(phi[pos]))            # largest position component 1 [m]
    psi = left[:, i] / (left[:, i].conj() @ lin.C @ phi)   # psi^H C phi = 1: a_k in metres
    return Mode(complex(vals[i]), psi, lin.C, point.state.q[rod.node_dofs].copy(), prob.free)


def plain_run(spec, omega: float, periods: int, dt_factor: int = 1):
    """(t (K,), positions (K, N, 3), h_bar (K,)) once per period of a run at constant omega,
    from t = 0 to `periods` periods or until h_bar <= 0.85, with dt = (dt auto) / dt_factor
    (rounded to whole steps per period); and tau (first h_bar <= 0.9,
    linear interpolation over the per-step h_bar) or None."""
    spec = dataclasses.replace(spec, omega=OmegaSchedule(omega))
    period = 2.0 * math.pi / omega
    spp = dt_factor * max(1, math.ceil(period / driver.choose_dt(spec, driver.build_rod(spec))
                                       - 1e-9))
    run = driver.prepare(spec, dt=period / spp)
    rod, stepper, dt = run.rod, run.stepper, run.dt
    h0 = meas.suspended_height(rod.positions())
    ts, xs, hs = [0.0], [rod.positions().copy()], [1.0]
    tau, h_prev, t = None, 1.0, 0.0
    for k in range(periods):
        for j in range(spp):
            stepper.step(t, dt)
            t = (k * spp + j + 1) * dt
            h = meas.suspended_height(rod.positions()) / h0
            if tau is None and h <= 0.9:
                tau = t - dt * (0.9 - h) / (h - h_prev)
            h_prev = h
        ts.append(t)
        xs.append(rod.positions().copy())
        hs.append(h_prev)
        if h_prev <= 0.85:
            break
    return np.array(ts), np.array(xs), np.array(hs), tau, spp


def modal_amplitude(mode: Mode, rod_node_dofs: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """a_k = psi^H C xi_k (K,) complex [m], xi_k the free-DOF vector of x_k - y* (angles 0)."""
    ndof_free = mode.C.shape[0]
    fmap = -np.ones(rod_node_dofs.max() + 10, dtype=int)
    fmap[mode.free] = np.arange(ndof_free)
    rows = fmap[rod_node_dofs.ravel()]
    keep = rows >= 0
    out = np.empty(len(xs), dtype=complex)
    w = mode.psi.conj() @ mode.C
    for k, x in enumerate(xs):
        xi = np.zeros(ndof_free)
        xi[rows[keep]] = (x - mode.y).ravel()[keep]
        out[k] = w @ xi
    return out


def growth_fit(t: np.ndarray, a: np.ndarray, t_lo: float, t_hi: float):
    """Least-squares slope of ln|da| and mean phase advance of da per period in [t_lo, t_hi]
    (da_k = a_{k+1} - a_k at t_k): (sigma [1/s], w [1/s], number of periods used)."""
    da = np.diff(a)
    tk = t[:-1]
    sel = (tk >= t_lo) & (tk <= t_hi)
    if sel.sum() < 4:
        return math.nan, math.nan, int(sel.sum())
    slope = np.polyfit(tk[sel], np.log(np.abs(da[sel])), 1)[0]
    period = tk[1] - tk[0]
    phase = np.angle(da[sel][1:] / da[sel][:-1])
    return float(slope), float(abs(np.mean(phase)) / period), int(sel.sum())


def main(argv: list[str]) -> None:
    dt_factor = 1
    local = "--local" in argv
    argv = [a for a in argv if a != "--local"]
    if "--dt-factor" in argv:
        i = argv.index("--dt-factor")
        dt_factor = int(argv[i + 1])
        argv = argv[:i] + argv[i + 2:]
    n_nodes = int(argv[0]) if argv else 100
    omega_bars = [float(a) for a in argv[1:]] or [300.0, 330.0, 360.0, 400.0]
    spec = weightless(n_nodes)
    unit = time_scale(spec)
    node_dofs = driver.build_rod(spec).node_dofs
    print(f"fig7 no-wall point without weight, N = {n_nodes}, mu l^4/EI = {unit:.2f} s; "
          f"load {open('/proc/loadavg').read().split()[0]}")
    print("omega_bar | direct sigma_bar, w_bar | run: sigma_bar, w_bar (periods fitted, window t_bar) "
          "| tau_bar | |A| / l | |A| e^{sigma_run tau} / l | wall s")
    rows = []
    for wb in omega_bars:
        t0 = time.perf_counter()
        omega = wb / unit
        with threadpool_limits(1):
            mode = leading_mode(spec, omega)
            sigma = mode.lam.real
            cache = (Path(os.environ["HELIX_GROWTH_CACHE"]) / f"run-{n_nodes}-{wb:g}-{dt_factor}.npz"
                     if os.environ.get("HELIX_GROWTH_CACHE") else None)
            if cache is not None and cache.exists():
                d = np.load(cache)
                t, xs, tau, spp = d["t"], d["xs"], float(d["tau"]), int(d["spp"])
                tau = None if math.isnan(tau) else tau
            else:
                t_end = 12.0 / sigma if sigma > 0 else 4.0 * unit
                periods = int(math.ceil(t_end * omega / (2.0 * math.pi)))
                t, xs, _, tau, spp = plain_run(spec, omega, periods, dt_factor)
                if cache is not None:
                    np.savez(cache, t=t, xs=xs, spp=spp,
                             tau=math.nan if tau is None else tau)
        a = modal_amplitude(mode, node_dofs, xs)
        row = analyse_run(mode, omega, t, a, tau, spec.rod.axial_length, 0.3 * unit)
        print(f"{wb:9.1f} | {sigma * unit:+8.3f}, {row['w_lab'] * unit:6.2f} | "
              f"{row['sigma_run'] * unit:+8.3f}, {row['w_run'] * unit:6.2f} ({row['used']}, "
              f"{row['t_lo'] / unit:.2f}-{row['t_hi'] / unit:.2f}) | "
              f"{tau / unit if tau else float('nan'):6.3f} | {row['amp0']:.2e} | {row['at_tau']:.3f} | "
              f"{time.perf_counter() - t0:.0f}  ({spp} steps/T)", flush=True)
        if local:
            print_local_rates(mode, t, a, unit, spec.rod.axial_length)
        if tau and math.isfinite(row["at_tau"]):
            rows.append((wb, tau / unit, row["amp0"], row["at_tau"], row["sigma_run"] * unit))
    print_tau_prediction(rows)


def print_tau_prediction(rows: list[tuple]) -> None:
    """rows (omega_bar, tau_bar, |A| / l, |A| e^{sigma tau} / l, sigma_bar_run), two or more:
    one amplitude a_c at which h_bar reaches 0.9 for every omega (geometric mean); then
    tau = ln(a_c / |A|) / sigma_run if tau is the linear growth time of the mode."""
    if len(rows) < 2:
        return
    a_c = math.exp(np.mean([math.log(r[3]) for r in rows]))
    print(f"common amplitude at tau: a_c / l = {a_c:.3f}; tau_bar predicted "
          f"ln(a_c / |A|) / sigma_bar_run against the run's:")
    for wb, tau_bar, amp0, _, s_bar in rows:
        pred = math.log(a_c / amp0) / s_bar
        print(f"  omega_bar {wb:7.1f}: {pred:6.3f} vs {tau_bar:6.3f} "
              f"({100 * (pred / tau_bar - 1):+.1f} %)")


def print_local_rates(mode: Mode, t: np.ndarray, a: np.ndarray, unit: float,
                      length: float, span_bar: float = 0.2) -> None:
    """The mode's amplitude |A e^{lambda t}| / l and its local growth rate sigma_bar over
    successive windows of span_bar (t_bar units)."""
    period = t[1] - t[0]
    amp = np.abs(np.diff(a)) / abs(np.exp(mode.lam * period) - 1.0)
    step = max(1, int(round(span_bar * unit / period)))
    for k in range(0, len(amp) - step, step):
        rate = math.log(amp[k + step] / amp[k]) / (step * period) * unit
        print(f"    t_bar {t[k] / unit:5.2f}  amplitude / l {amp[k] / length:.3e}  "
              f"local sigma_bar {rate:+.3f}")


def analyse_run(mode: Mode, omega: float, t: np.ndarray, a: np.ndarray, tau, length: float,
                t_min: float):
    """The run's growth rate and frequency from the modal increments, in the linear window:
    from 3 e-folds before the mode's own amplitude |A e^{lambda t}| (from the increments,
    offset-free) reaches 5 % of l, but not before t_min [s] (the decaying modes of the
    start-up), to that time. amp0: |A| / l, the start-up amplitude of the mode (its largest
    node displacement) extrapolated to t = 0 with the run's own rate; at_tau: |A| e^{sigma_run
    tau} / l, the amplitude the linear mode would have at tau."""
    sigma = mode.lam.real
    period = t[1] - t[0]
    gain = abs(np.exp(mode.lam * period) - 1.0)
    amp = np.abs(np.diff(a)) / gain                  # |A e^{lambda t_k}| [m]
    tk = t[:-1]
    big = np.flatnonzero((amp > 5e-2 * length) & (tk >= t_min))
    t_hi = tk[big[0]] if big.size else tk[-1]
    t_lo = max(t_hi - 3.0 / max(sigma, 1e-12), t_min)
    s_run, w_run, used = growth_fit(t, a, t_lo, t_hi)
    sel = (tk >= t_lo) & (tk <= t_hi)
    amp0 = float(np.median(amp[sel] * np.exp(-s_run * tk[sel]))) if sel.any() else math.nan
    at_tau = amp0 * math.exp(s_run * tau) / length if tau else math.nan
    return {"sigma_run": s_run, "w_run": w_run, "used": used, "t_lo": t_lo, "t_hi": t_hi,
            "at_tau": at_tau, "amp0": amp0 / length, "w_lab": abs(omega - abs(mode.lam.imag))}


def main_weight(argv: list[str]) -> None:
    """--weight [--wall D_BAR] N OMEGA_BAR...: fig7's point WITH weight (no wall, or the wall
    at D_BAR), where the unbuckled state is a periodic orbit and no steady shape exists: the
    growth rate of the leading Floquet multiplier (helix_cli.stability, the runner's
    analysis) against the growth of the plain run's per-period increments
    max_i |x_i((k+1)T) - x_i(kT)| (largest node displacement; the orbit's own offset cancels; the leading pair dominates them in
    the linear regime, with a modulation at its frequency that the fit over several cycles
    averages), fitted like `analyse_run` in the linear window; and tau of the run against
    ln(a_c / |A|) / sigma with one common amplitude a_c."""
    from helix_cli.stability.floquet import analyse
    from helix_cli.stability.numbers import _fig7_point
    from helix_cli.stability.spec import spec_period_map

    dbar = None
    if "--wall" in argv:
        i = argv.index("--wall")
        dbar, argv = argv[i + 1], argv[:i] + argv[i + 2:]
    n_nodes = int(argv[0])
    omega_bars = [float(a) for a in argv[1:]]
    spec = _fig7_point(n_nodes, dbar)
    unit = time_scale(spec)
    length = spec.rod.axial_length
    print(f"fig7 point with weight, D_bar {dbar or 'none'}, N = {n_nodes}; load "
          f"{open('/proc/loadavg').read().split()[0]}")
    print("omega_bar | Floquet sigma_bar, |mu|, arg mu | run sigma_bar (periods, window t_bar) "
          "| tau_bar | |A| / l | |A| e^{sigma_run tau} / l | wall s")
    rows = []
    for wb in omega_bars:
        t0 = time.perf_counter()
        omega = wb / unit
        with threadpool_limits(1):
            point = analyse(spec_period_map(spec, omega), transient_periods=10, k=4)
            mu = point.multipliers.leading
            sigma = point.growth_rate
            t_end = 12.0 / sigma if sigma > 0 else 4.0 * unit
            periods = int(math.ceil(t_end * omega / (2.0 * math.pi)))
            t, xs, _, tau, spp = plain_run(spec, omega, periods)
        inc = np.max(np.linalg.norm(np.diff(xs, axis=0), axis=2), axis=1)  # largest node's
        amp = inc / abs(mu - 1.0)              # |A e^{sigma t_k}| [m], modulated by the pair
        tk = t[:-1]
        t_min = 0.3 * unit
        big = np.flatnonzero((amp > 5e-2 * length) & (tk >= t_min))
        t_hi = tk[big[0]] if big.size else tk[-1]
        t_lo = max(t_hi - 3.0 / max(sigma, 1e-12), t_min)
        sel = (tk >= t_lo) & (tk <= t_hi)
        s_run = float(np.polyfit(tk[sel], np.log(amp[sel]), 1)[0]) if sel.sum() >= 4 \
            else math.nan
        amp0 = float(np.median(amp[sel] * np.exp(-s_run * tk[sel]))) / length
        at_tau = amp0 * math.exp(s_run * tau) if tau else math.nan
        print(f"{wb:9.1f} | {sigma * unit:+8.3f}, {abs(mu):.5f}, {np.angle(mu):+.4f} | "
              f"{s_run * unit:+8.3f} ({int(sel.sum())}, {t_lo / unit:.2f}-{t_hi / unit:.2f}) | "
              f"{tau / unit if tau else float('nan'):6.3f} | {amp0:.2e} | {at_tau:.3f} | "
              f"{time.perf_counter() - t0:.0f}  ({spp} steps/T)", flush=True)
        if tau and math.isfinite(at_tau):
            rows.append((wb, tau / unit, amp0, at_tau, s_run * unit))
    print_tau_prediction(rows)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--weight"]:
        main_weight(sys.argv[2:])
    else:
        main(sys.argv[1:])
