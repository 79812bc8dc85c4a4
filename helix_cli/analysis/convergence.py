"""Convergence in the node count N: Richardson extrapolation of steady observables (pure numpy).

A run's steady observable X(N) (the time-weighted mean over its steady window, docs/analysis.md
"Steady window") carries a discretization error that falls as C Delta^p, Delta = l_c / (N - 1)
the edge length (r below is the ratio of edge counts, N - 1): the rod's discrete
elastic rod energies and the hydrodynamic quadrature are second order in the edge length, so
p = 2 (measured: benchmarks/convergence_numbers.py, docs/validation.md "Convergence in N").
With X at N and at a finer N' (r = (N' - 1) / (N - 1)),

    X_inf = X_fine + (X_fine - X_coarse) / (r^p - 1),      error(X_fine) ~ |X_fine - X_inf|,

and with three levels of constant ratio r the order is observed,

    p = ln((X_1 - X_2) / (X_2 - X_3)) / ln r.

The time step of `dt: auto` does not depend on N (coupling.auto_dt), so both levels carry the
same time-discretization error: X_inf is the N -> infinity limit at that dt.

`steady_observables` computes the compared quantities of one run over an explicit window
(every level of a point is averaged over the same window [s], the one of the coarse run, so
that the difference is the discretization's and not the window's); `estimate` combines the
levels of one point into the stored `run_results.extra['richardson']` dict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from helix_cli.analysis.steady import steady_stats

__all__ = ["OBSERVABLES", "richardson", "observed_order", "steady_observables", "estimate",
           "Level", "DEFAULT_ORDER"]

# p assumed with two levels: the measured order of the steady observables (docs/validation.md)
DEFAULT_ORDER = 2.0
# observed orders outside this range are not trusted (noise, a sign change, not asymptotic):
# the estimate then falls back to DEFAULT_ORDER and says so ('order_source')
ORDER_RANGE = (0.5, 4.0)

# name -> (sample column, transform, description). Units: SI unless the name ends in _bar.
OBSERVABLES = {
    "h_bar": ("h_bar", None, "h / h0, steady mean"),
    "contraction": ("h_bar", lambda y: 1.0 - y, "1 - h / h0, steady mean"),
    "f_p": ("f_p", None, "propulsive force F_p [N], steady mean"),
    "f_p_bar": ("f_p_bar", None, "F_p l^2 / EI, steady mean"),
    "torque": ("torque", None, "motor torque [N m], steady mean"),
    "f_r": ("f_r", None, "radial force F_r [N], steady mean"),
    "stretch_strain": ("stretch_strain", None, "mean stretching strain, steady mean"),
    "bend_strain": ("bend_strain", None, "mean bending strain, steady mean"),
    "twist_strain": ("twist_strain", None, "mean twisting strain, steady mean"),
}


def richardson(x_coarse: float, x_fine: float, r: float, p: float = DEFAULT_ORDER
               ) -> tuple[float, float]:
    """(X_inf, |X_fine - X_inf|): Richardson's extrapolation of X = X_inf + C Delta^p from X
    at the coarse (x_coarse) and the fine level (x_fine), r = Delta_coarse / Delta_fine > 1,
    p > 0."""
    if not (r > 1.0 and p > 0.0):
        raise ValueError(f"need r > 1 and p > 0, got r = {r}, p = {p}")
    x_inf = x_fine + (x_fine - x_coarse) / (r ** p - 1.0)
    return float(x_inf), float(abs(x_fine - x_inf))


def observed_order(x1: float, x2: float, x3: float, r: float) -> float | None:
    """Observed order p from X at three levels with Delta ratio r > 1 between consecutive ones
    (coarse first): ln(d12 / d23) / ln r,
    or None when the differences do not decrease monotonically with one sign (d12 d23 <= 0, or
    d23 = 0: not in the asymptotic range, or converged to round-off)."""
    d12, d23 = x1 - x2, x2 - x3
    if d12 * d23 <= 0.0 or d23 == 0.0:
        return None
    return float(math.log(d12 / d23) / math.log(r))


def observed_order_general(n: tuple[float, float, float], x: tuple[float, float, float]
                           ) -> float | None:
    """Observed order from X at three levels of any ratios, n = their edge counts N - 1
    (n1 < n2 < n3): the root p of (X1 - X2) / (X2 - X3) = (n1^-p - n2^-p) / (n2^-p - n3^-p)
    (bisection on p in (0.05, 8)); None as in `observed_order`."""
    (n1, n2, n3), (x1, x2, x3) = n, x
    d12, d23 = x1 - x2, x2 - x3
    if d12 * d23 <= 0.0 or d23 == 0.0:
        return None
    q = d12 / d23

    def f(p):
        return (n1 ** -p - n2 ** -p) / (n2 ** -p - n3 ** -p) - q
    lo, hi = 0.05, 8.0
    if f(lo) * f(hi) > 0:
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return float(0.5 * (lo + hi))


def steady_observables(samples: dict, t_start: float, t_end: float,
                       force_scale: float | None = None) -> dict[str, float | None]:
    """The OBSERVABLES of one run over [t_start, t_end] [s] (time-weighted means,
    `steady.steady_stats`). samples: arrays of shape (n,) keyed like the `samples` columns
    ('t' [s], 'h_bar', 'f_p' [N], 'torque' [N m], 'f_r' [N], the strain means); a missing or
    all-NaN column gives None. force_scale: EI / l^2 [N] for f_p_bar when the samples have no
    'f_p_bar' column."""
    t = np.asarray(samples["t"], dtype=float)
    if t.size:
        # levels of one duration end within round-off of each other (sum of steps)
        tol = 1e-9 * max(abs(t_end), 1.0)
        if t[-1] < t_end <= t[-1] + tol:
            t_end = float(t[-1])
        if t[0] - tol <= t_start < t[0]:
            t_start = float(t[0])
    cols = dict(samples)
    if cols.get("f_p_bar") is None and force_scale and cols.get("f_p") is not None:
        cols["f_p_bar"] = np.asarray(cols["f_p"], dtype=float) / force_scale
    out: dict[str, float | None] = {}
    for name, (col, fn, _) in OBSERVABLES.items():
        y = cols.get(col)
        if y is None:
            out[name] = None
            continue
        y = np.asarray(y, dtype=float)
        if y.shape != t.shape or np.isfinite(y).sum() < 2:
            out[name] = None
            continue
        try:
            m = steady_stats(t, y, t_start, t_end).mean
        except ValueError:
            out[name] = None
            continue
        out[name] = float(fn(m)) if fn is not None else float(m)
    return out


def _finite(v):
    return float(v) if v is not None and math.isfinite(v) else None


@dataclass(frozen=True)
class Level:
    """One level of a convergence set: node count N, run id (or None) and its observables."""

    n_nodes: int
    values: dict
    run_id: int | None = None


def estimate(levels: list[Level], window: tuple[float, float], dt: float | None = None,
             order: float = DEFAULT_ORDER) -> dict:
    """The stored Richardson estimate of one point from its levels (>= 2, any order).

    Per observable (OBSERVABLES): the value at each level, the order p (observed from the
    three finest levels when present and in ORDER_RANGE, else `order` (default
    DEFAULT_ORDER); 'order_source' 'observed', 'assumed' (two levels) or 'not_asymptotic'
    (three levels whose differences give no order in ORDER_RANGE, e.g. growing with N: the
    estimate is then not to be trusted; 'observed_order' keeps the value, or None), X_inf
    from the two finest levels with that p, the
    error estimate |X_fine - X_inf| (absolute, units of X) and relative to |X_inf|, and the
    error of each level against X_inf. window: the common steady window [s]; dt: the common
    time step [s]. JSON-ready (floats, ints, strings, None).
    """
    if len(levels) < 2:
        raise ValueError(f"need at least 2 levels, got {len(levels)}")
    lv = sorted(levels, key=lambda x: x.n_nodes)
    ns = [x.n_nodes for x in lv]
    if len(set(ns)) != len(ns):
        raise ValueError(f"levels must have distinct N, got {ns}")
    coarse, fine = lv[-2], lv[-1]
    edges = [n - 1 for n in ns]          # the error goes as the edge length l_c / (N - 1)
    r = edges[-1] / edges[-2]
    obs = {}
    for name in OBSERVABLES:
        vals = [_finite(x.values.get(name)) for x in lv]
        if vals[-1] is None or vals[-2] is None:
            continue
        p, source, po = order, "assumed", None
        if len(lv) >= 3 and vals[-3] is not None:
            po = observed_order_general(tuple(edges[-3:]), tuple(vals[-3:]))
            if po is not None and ORDER_RANGE[0] <= po <= ORDER_RANGE[1]:
                p, source = po, "observed"
            else:
                source = "not_asymptotic"
        x_inf, err = richardson(vals[-2], vals[-1], r, p)
        obs[name] = {
            "values": vals, "order": p, "order_source": source, "observed_order": po,
            "x_inf": x_inf,
            "error": err, "rel_error": None if x_inf == 0.0 else err / abs(x_inf),
            "level_rel_errors": [None if v is None or x_inf == 0.0 else (v - x_inf) / abs(x_inf)
                                 for v in vals]}
    return {"n_nodes": ns, "run_ids": [x.run_id for x in lv], "ratio": r,
            "window": [float(window[0]), float(window[1])], "dt": dt,
            "assumed_order": order, "observables": obs}
