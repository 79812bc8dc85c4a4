"""Convergence of the constant protocol's steady observables in N and dt (issue 12, item 5);
quoted in docs/validation.md ("Convergence in N and dt").

    python benchmarks/convergence_numbers.py --cache DIR [--case quickstart --case nearwall]
        [--nodes 100 141 200 283 400] [--dt-factors 1 0.5] [--duration-bar 0.2] [--only-table]

Cases: `quickstart` is experiments/quickstart.yaml as written (D_bar = 0.342, omega_bar = 341,
gravity, LSBT, t_bar = 0.2); `nearwall` the same rod at D_bar = 0.143 and omega_bar = 250
(about 0.8 omega_b there, docs/validation.md); `rft_nowall` the issue's PyElastica comparison
(no wall, no gravity, hydrodynamics rft, omega = 1.7 rad/s). Each (case, N, dt factor) is one plain run of
the driver (`driver.simulate`, the same as `helix run`), dt = factor x the `dt: auto` step of
the quickstart (auto_dt does not depend on N); its samples are cached in DIR as .npz (a run
is skipped when its file exists, so the study resumes). All levels are averaged over the same
window, the last half of the run (the run_summary window of an unbuckled run).

Printed per case and observable (analysis/convergence.py): the value at each N, the observed
order p of each consecutive triple, the Richardson value X_inf from the two finest levels
(with the observed p of the finest triple when in [0.5, 4], else p = 2), the relative error
(X(N) - X_inf)/|X_inf| at each N, and the dt study at the coarsest N: X(dt) - X(dt/2), and the
order in dt when three factors are given. Wall time per run (s) is printed with the load.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from pathlib import Path

import numpy as np

from helix_cli.analysis.convergence import (DEFAULT_ORDER, OBSERVABLES, Level, estimate,
                                            observed_order_general, steady_observables)
from helix_cli.config.resolve import resolve_file, resolve_data
from helix_cli.config.loader import load_file
from helix_cli.driver import simulate, choose_dt, build_rod
from helix_cli.simulation import MemorySink

ROOT = Path(__file__).resolve().parents[1]
QUICKSTART = ROOT / "experiments" / "quickstart.yaml"
# case -> {block: entries merged into the quickstart's block, or None = the block removed}
CASES = {"quickstart": {},
         "nearwall": {"wall": {"distance_ratio": 0.143}, "protocol": {"omega_bar": 250}},
         # the issue's side-by-side check with PyElastica: no wall, no gravity, RFT, 1.7 rad/s
         "rft_nowall": {"wall": None, "fluid": {"gravity": 0.0},
                        "numerics": {"hydrodynamics": "rft"},
                        "protocol": {"omega_bar": None, "omega": 1.7}}}
SAMPLE_COLUMNS = ("t", "h", "h_bar", "f_p", "torque", "f_r", "stretch_strain", "bend_strain",
                  "twist_strain", "inversion_error")


def case_point(case: str, duration_bar: float | None):
    """The ResolvedPoint of a case (quickstart.yaml with the case's overrides)."""
    data, lines = load_file(QUICKSTART)
    data = dict(data)
    for k, v in CASES[case].items():
        if v is None:
            data.pop(k, None)
            continue
        block = {**data[k], **v}
        data[k] = {kk: vv for kk, vv in block.items() if vv is not None}
    if duration_bar is not None:
        data["protocol"] = {**data["protocol"], "duration_bar": duration_bar}
    data["output"] = {"sample_every_bar": data["output"]["sample_every_bar"]}  # no snapshots
    return resolve_data(data, lines, str(QUICKSTART)).points[0]


def run_level(point, n_nodes: int, dt_factor: float, path: Path) -> dict:
    """Samples of one run at N = n_nodes and dt = dt_factor x the auto step (cached in path)."""
    if path.exists():
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    run = point.runs()[0]
    spec = run.spec()
    num = dataclasses.replace(spec.numerics, n_nodes=n_nodes)
    spec = dataclasses.replace(spec, numerics=num)
    dt = choose_dt(spec, build_rod(spec)) * dt_factor
    spec = dataclasses.replace(spec, numerics=dataclasses.replace(num, dt=dt))
    sink = MemorySink()
    t0 = time.perf_counter()
    res = simulate(spec, sink)
    wall = time.perf_counter() - t0
    out = {c: np.array([getattr(s, c) for s in sink.samples], dtype=float)
           for c in SAMPLE_COLUMNS}
    out.update(wall=np.array(wall), dt=np.array(dt), n_steps=np.array(res.n_steps),
               load=np.array(os.getloadavg()[0]))
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **out)
    tmp.replace(path)
    return out


def _fmt(x, digits=6):
    return "–" if x is None else f"{x:.{digits}g}"


def _pct(x, digits=2):
    return "–" if x is None else f"{100 * x:+.{digits}f} %"


def report_case(case: str, point, nodes: list[int], dt_factors: list[float], cache: Path,
                only_table: bool) -> None:
    sc = point.scales
    duration = point.protocol.duration
    runs = {}
    for n in nodes:
        f = cache / f"{case}_N{n}_dt{dt_factors[0]:g}_T{sc.t_bar(duration):g}.npz"
        if only_table and not f.exists():
            continue
        runs[n] = run_level(point, n, dt_factors[0], f)
    # the run_summary window of an unbuckled run: the last half of the record (the coarsest's)
    t_end = float(runs[min(runs)]["t"][-1]) if runs else duration
    window = (0.5 * t_end, t_end)
    lv, timing = [], []
    for n, s in runs.items():
        lv.append(Level(n, steady_observables(s, *window, force_scale=sc.force)))
        timing.append((n, float(s["wall"]), int(s["n_steps"]), float(s["dt"]),
                       float(s["load"])))
    print(f"== {case}: D_bar = {point.wall_distance_ratio}, g = {point.fluid.gravity:g}, "
          f"{point.numerics.hydrodynamics}, omega_bar = "
          f"{sc.omega_bar(point.protocol.omega):.4g}, t_bar = {sc.t_bar(duration):.3g}, "
          f"window [{window[0]:.4g}, {window[1]:.4g}] s ==")
    print("| N | dt [s] | steps | wall [s] | load |")
    print("|---|---|---|---|---|")
    for n, w, k, dt, load in timing:
        print(f"| {n} | {dt:.4g} | {k} | {w:.1f} | {load:.1f} |")
    if len(lv) >= 2:
        n_table(lv, window)
    else:
        print("(fewer than 2 levels: no extrapolation)")
    if len(lv) >= 5:
        default_table(lv, window)
    if len(dt_factors) > 1:
        dt_table(case, point, nodes[0], dt_factors, cache, only_table, window)
    print()


def default_table(lv: list[Level], window: tuple[float, float]) -> None:
    """What `numerics.richardson: true` stores (the three coarsest levels) against the estimate
    from the three finest: X_inf, its stated relative error, and how far it is from the finest
    estimate (relative)."""
    low, best = estimate(lv[:3], window), estimate(lv[-3:], window)
    ns = low["n_nodes"]
    print()
    print(f"numerics.richardson: true (N = {'/'.join(map(str, ns))}) against the estimate from "
          f"N = {'/'.join(map(str, best['n_nodes']))}:")
    print("| observable | X_inf (true) | p (source) | stated rel. error | X_inf (finest) | "
          "X_inf (true) - X_inf (finest), rel. | X(N = 100) - X_inf (finest), rel. |")
    print("|---|---|---|---|---|---|---|")
    for name, o in low["observables"].items():
        b = best["observables"].get(name)
        if b is None:
            continue
        ref = abs(b["x_inf"]) or None
        dev = None if ref is None else (o["x_inf"] - b["x_inf"]) / ref
        e0 = None if ref is None else (o["values"][0] - b["x_inf"]) / ref
        print(f"| {name} | {_fmt(o['x_inf'])} | {o['order']:.3g} ({o['order_source']}) | "
              f"{_pct(o['rel_error'])} | {_fmt(b['x_inf'])} | {_pct(dev)} | {_pct(e0)} |")


def n_table(lv: list[Level], window: tuple[float, float]) -> None:
    est = estimate(lv, window)
    ns = est["n_nodes"]
    edges = [n - 1 for n in ns]
    print()
    print("| observable | " + " | ".join(f"N = {n}" for n in ns) + " | X_inf | p used | "
          "observed p (triples) | " + " | ".join(f"err N = {n}" for n in ns) + " |")
    print("|---" * (2 * len(ns) + 4) + "|")
    for name, e in est["observables"].items():
        vals = e["values"]
        ps = []
        for i in range(len(ns) - 2):
            if None in vals[i:i + 3]:
                ps.append("–")
                continue
            p = observed_order_general(tuple(edges[i:i + 3]), tuple(vals[i:i + 3]))
            ps.append(_fmt(p, 3))
        print(f"| {name} | " + " | ".join(_fmt(v) for v in vals) + f" | {_fmt(e['x_inf'])} | "
              f"{e['order']:.3g} ({e['order_source']}) | {', '.join(ps) or '–'} | "
              + " | ".join(_pct(x) for x in e["level_rel_errors"]) + " |")


def dt_table(case, point, n0: int, dt_factors: list[float], cache: Path, only_table: bool,
             window: tuple[float, float]) -> None:
    sc, duration = point.scales, point.protocol.duration
    print()
    print(f"dt study at N = {n0}: X(dt factor) and the relative change against the "
          f"smallest factor")
    runs = []
    for fac in dt_factors:
        f = cache / f"{case}_N{n0}_dt{fac:g}_T{sc.t_bar(duration):g}.npz"
        if only_table and not f.exists():
            continue
        s = run_level(point, n0, fac, f)
        runs.append((fac, steady_observables(s, *window, force_scale=sc.force),
                     float(s["wall"])))
    if len(runs) < 2:
        print("(fewer than 2 time steps cached)")
        return
    print("| observable | " + " | ".join(f"dt x {fac:g}" for fac, _, _ in runs)
          + " | " + " | ".join(f"rel. diff x {fac:g}" for fac, _, _ in runs[:-1])
          + " | p in dt |")
    print("|---" * (2 * len(runs) + 1) + "|")
    for name in OBSERVABLES:
        vals = [o[name] for _, o, _ in runs]
        if None in vals:
            continue
        ref = vals[-1]
        rel = [(v - ref) / abs(ref) if ref else None for v in vals[:-1]]
        p = None
        if len(runs) >= 3:
            # dt levels as "edge counts" 1/factor: the same formula as for N
            p = observed_order_general(tuple(1.0 / fac for fac, _, _ in runs[-3:]),
                                       tuple(vals[-3:]))
        print(f"| {name} | " + " | ".join(_fmt(v) for v in vals) + " | "
              + " | ".join(_pct(x) for x in rel) + f" | {_fmt(p, 3)} |")
    print("wall [s]: " + ", ".join(f"x {fac:g}: {w:.1f}" for fac, _, w in runs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, required=True,
                    help="folder for the runs' samples (.npz; reused when present)")
    ap.add_argument("--case", action="append", choices=sorted(CASES), default=None)
    ap.add_argument("--nodes", type=int, nargs="+", default=[100, 141, 200, 283, 400])
    ap.add_argument("--dt-factors", type=float, nargs="+", default=[1.0],
                    help="dt = factor x auto; the first is used for the N study, all at "
                         "the smallest N for the dt study")
    ap.add_argument("--duration-bar", type=float, default=None,
                    help="override the run length (t_bar; default the quickstart's 0.2)")
    ap.add_argument("--only-table", action="store_true",
                    help="print from the cache only, run nothing")
    args = ap.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    print(f"p assumed without three levels: {DEFAULT_ORDER:g}; load {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} CPUs")
    for case in args.case or ["quickstart", "nearwall"]:
        point = case_point(case, args.duration_bar)
        report_case(case, point, sorted(args.nodes), args.dt_factors, args.cache,
                    args.only_table)


if __name__ == "__main__":
    main()
