"""Wall-induced shifts (Eqs. 24-25), their uncertainty (Sec. S1.1), the C_F fit (Eq. 26) and
per-group summaries of run records.

Pure functions: `analysis.groups.refresh_groups` builds the run records from the stored
runs and run_results (`analysis.groups.analysis_record`), calls `summarize_groups` and
stores the result in `group_results`; the figures read those rows and call `compute_shifts`.
Groups are formed by the one rule of `analysis.grouping`. Units are SI (omega [rad/s], forces [N],
tau [s]); ratios (D_bar, pitch_ratio, radius_ratio, shifts, inversion error) are pure numbers.

Run record keys (missing keys are treated as None):
  run_id, protocol ('constant' | 'ramp' | 'buckling_time'), omega [rad/s],
  wall_distance_ratio (D_bar; None or inf = no wall), pitch_ratio, radius_ratio,
  buckled (bool), tau [s] (None if not buckled), f_p_mean [N], f_p_std [N],
  inversion_error_mean (run_results.inversion_error_mean: the mean E of Eq. S5 over the
      run's steady window; None without inversion),
  omega_b_ramp [rad/s] (ramp runs: `ramp_buckling_velocity` of their h_bar(omega)),
  duration [s] (optional, for the bracket fallback), stopped (runs.stopped, optional: a
  'wall_contact' tau in the fit is flagged),
  time_scale [s] = mu l^4/EI and force_scale [N] = EI/l^2 (optional; when every compared
  group has them the shifts are taken on omega_bar and F_bar, Eqs. 21 and F l^2/EI).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from helix_cli.analysis.grouping import group_key, group_runs, same_ratio
from helix_cli.analysis.buckling import (
    fit_near_threshold,
    max_propulsive_force,
    refine_buckling_estimate,
)

__all__ = [
    "relative_shift",
    "inversion_sigma",
    "InverseDistanceFit",
    "fit_inverse_distance",
    "GroupAnalysis",
    "group_key",
    "group_runs",
    "summarize_groups",
    "compute_shifts",
]


# --------------------------------------------------------------------------------------------
# Eqs. 24-25 and propagation of error (Sec. S1.1)
# --------------------------------------------------------------------------------------------

def relative_shift(value, value_ref, sigma=0.0, sigma_ref=0.0):
    """Relative shift (value - value_ref) / value_ref (Eq. 24 for omega_b, Eq. 25 for F_M).

    value, value_ref: quantities in the same units (scalars or broadcastable arrays);
    sigma, sigma_ref: their standard uncertainties. First-order propagation of error for
    independent errors (Sec. S1.1):
        sigma_shift = sqrt((sigma / value_ref)^2 + (value sigma_ref / value_ref^2)^2).
    Returns (shift, sigma_shift), floats for scalar input, arrays otherwise.
    """
    v, r = np.asarray(value, dtype=float), np.asarray(value_ref, dtype=float)
    s, sr = np.asarray(sigma, dtype=float), np.asarray(sigma_ref, dtype=float)
    if np.any(r == 0):
        raise ValueError("reference value is zero: the relative shift is undefined")
    shift = (v - r) / r
    sig = np.hypot(s / r, v * sr / r**2)
    if shift.ndim == 0:
        return float(shift), float(sig)
    return shift, sig


def inversion_sigma(value, inversion_error_mean):
    """Uncertainty of omega_b or F_M as the paper estimates it: |value| x mean E (Sec. S1.1,
    E of Eq. S5 averaged over the time steps). Same units as value."""
    return np.abs(np.asarray(value, dtype=float)) * np.asarray(inversion_error_mean, dtype=float)


# --------------------------------------------------------------------------------------------
# Eq. 26: dF_M = C_F / D_bar
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class InverseDistanceFit:
    """Fit of dF = C_F / D_bar (Eq. 26) and the log-log check dF = A D_bar^p.

    C_F with its 95% half-width and standard error; residuals dF - C_F/D_bar, shape (n,);
    dof = n - 1. exponent p (Eq. 26 says -1) with its 95% half-width (NaN for n < 3),
    prefactor A; both NaN when some dF <= 0 (then flags says so).
    """

    C_F: float
    C_F_ci95: float
    C_F_sigma: float
    n: int
    dof: int
    residuals: np.ndarray
    exponent: float
    exponent_ci95: float
    prefactor: float
    flags: tuple[str, ...] = field(default_factory=tuple)


def fit_inverse_distance(D_bar, dF, sigma=None, absolute_sigma: bool = False
                         ) -> InverseDistanceFit:
    """Weighted least squares through the origin in x = 1/D_bar: dF = C_F x (Eq. 26).

    D_bar: normalized wall distances, shape (n,); dF: shifts Delta F_M (Eq. 25), shape (n,);
    sigma: optional standard uncertainties of dF, shape (n,), weights w = 1/sigma^2.
    C_F = sum(w x dF) / sum(w x^2). Its variance is s^2 / sum(w x^2) with
    s^2 = sum(w r^2)/(n - 1) (or s^2 = 1 with absolute_sigma), and the 95% interval uses
    Student's t with n - 1 dof (normal quantile with absolute_sigma).
    The log-log check fits log dF = log A + p log D_bar by least squares (weights dF/sigma
    when sigma is given), p's interval from t with n - 2 dof. Points with infinite D_bar (the
    no-wall reference, dF = 0 by definition) are dropped.
    """
    D = np.asarray(D_bar, dtype=float).ravel()
    y = np.asarray(dF, dtype=float).ravel()
    if D.shape != y.shape:
        raise ValueError(f"D_bar and dF differ in length: {D.size} vs {y.size}")
    s = (np.ones(D.size) if sigma is None
         else np.broadcast_to(np.asarray(sigma, dtype=float), D.shape).copy())
    keep = np.isfinite(D) & np.isfinite(y) & np.isfinite(s)
    D, y, s = D[keep], y[keep], s[keep]
    if np.any(D <= 0):
        raise ValueError("D_bar must be > 0")
    if np.any(s <= 0):
        raise ValueError("sigma must be > 0")
    n = D.size
    if n < 2:
        raise ValueError(f"fit of Eq. 26 needs at least 2 finite points, got {n}")
    x = 1.0 / D
    w = 1.0 / s**2
    sxx = float(np.sum(w * x * x))
    C = float(np.sum(w * x * y) / sxx)
    r = y - C * x
    dof = n - 1
    from scipy import stats     # here: importing it costs ~1 s per helix start

    if absolute_sigma:
        var, q = 1.0 / sxx, stats.norm.ppf(0.975)
    else:
        var, q = float(np.sum(w * r * r)) / dof / sxx, stats.t.ppf(0.975, dof)
    se = math.sqrt(var)

    flags: list[str] = []
    p = p_ci = A = float("nan")
    if np.all(y > 0):
        X = np.column_stack((np.ones(n), np.log(D)))
        wl = np.ones(n) if sigma is None else y / s  # sigma of log dF = sigma / dF
        Xw, yw = X * wl[:, None], np.log(y) * wl
        coef, *_ = np.linalg.lstsq(Xw, yw, rcond=None)
        A, p = float(math.exp(coef[0])), float(coef[1])
        if n >= 3:
            res = yw - Xw @ coef
            cov = np.linalg.inv(Xw.T @ Xw) * float(res @ res) / (n - 2)
            p_ci = float(stats.t.ppf(0.975, n - 2) * math.sqrt(cov[1, 1]))
    else:
        flags.append("some dF <= 0: no log-log fit")
    return InverseDistanceFit(C_F=C, C_F_ci95=float(q * se), C_F_sigma=se, n=n, dof=dof,
                              residuals=r, exponent=p, exponent_ci95=p_ci, prefactor=A,
                              flags=tuple(flags))


# --------------------------------------------------------------------------------------------
# Groups of runs (same geometry and D_bar)
# --------------------------------------------------------------------------------------------

def _num(v) -> float | None:
    if v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


@dataclass
class GroupAnalysis:
    """omega_b and F_M of one group of runs (same geometry and D_bar; None D_bar = no wall).

    omega_b [rad/s] by omega_b_method: 'fit' (Eq. S6 on tau, >= 3 buckled runs), 'ramp' (mean
    of omega_b_ramp), 'bracket' (buckled vs unbuckled runs: the middle, half-width as
    omega_b_ci95), 'contact-limited' (omega_b None: most fitted tau are wall-contact times)
    or None. omega_b_sigma / F_M_sigma: the uncertainty used for the shifts
    (see `summarize_groups`). F_M [N] at F_M_omega [rad/s] by the 'last_below' or
    'extrapolate' method (both are stored). flags: why something is missing or doubtful.
    """

    pitch_ratio: float | None
    radius_ratio: float | None
    wall_distance_ratio: float | None
    n_runs: int
    run_ids: list
    omega_b: float | None = None
    omega_b_ci95: float | None = None
    omega_b_sigma: float | None = None
    omega_b_method: str | None = None
    C_tau: float | None = None
    C_tau_ci95: float | None = None
    n_fit: int = 0
    omega_b_ramp: float | None = None
    F_M: float | None = None
    F_M_sigma: float | None = None
    F_M_omega: float | None = None
    F_M_method: str | None = None
    F_M_last_below: float | None = None
    F_M_extrapolated: float | None = None
    F_M_extrapolated_sigma: float | None = None
    inversion_error_mean: float | None = None
    time_scale: float | None = None
    force_scale: float | None = None
    flags: list[str] = field(default_factory=list)

    @property
    def key(self) -> tuple:
        return (self.pitch_ratio, self.radius_ratio, self.wall_distance_ratio)

    def as_dict(self) -> dict:
        return asdict(self)


def _mean_finite(values) -> float | None:
    a = np.array([v for v in (_num(x) for x in values) if v is not None], dtype=float)
    return float(a.mean()) if a.size else None


def _combine(*sigmas) -> float | None:
    finite = [s for s in sigmas if s is not None and math.isfinite(s)]
    return float(math.sqrt(sum(s * s for s in finite))) if finite else None


def _common_scale(recs, key, flags) -> float | None:
    vals = [v for v in (_num(r.get(key)) for r in recs) if v is not None]
    if not vals:
        return None
    if max(vals) - min(vals) > 1e-9 * abs(max(vals)):
        flags.append(f"{key} differs between runs of the group: not used")
        return None
    return vals[0]


def _summarize(key: tuple, recs: list[dict], uncertainty: str, fm_method: str,
               relative: bool, n_extrapolate: int) -> GroupAnalysis:
    g = GroupAnalysis(pitch_ratio=key[0], radius_ratio=key[1], wall_distance_ratio=key[2],
                     n_runs=len(recs), run_ids=[r.get("run_id") for r in recs])
    g.time_scale = _common_scale(recs, "time_scale", g.flags)
    g.force_scale = _common_scale(recs, "force_scale", g.flags)
    not_ramp = [r for r in recs if r.get("protocol") != "ramp"]
    timed = [r for r in not_ramp if r.get("buckled") and (_num(r.get("tau")) or 0) > 0
             and _num(r.get("omega")) is not None]
    ramps = [v for v in (_num(r.get("omega_b_ramp")) for r in recs) if v is not None]
    g.omega_b_ramp = float(np.mean(ramps)) if ramps else None

    fit_sigma = None
    runs_for_wb: list[dict] = []
    if len(timed) >= 3:
        w = np.array([_num(r["omega"]) for r in timed])
        t = np.array([_num(r["tau"]) for r in timed])
        try:
            fit, used = fit_near_threshold(w, t, relative=relative)
        except ValueError as exc:
            g.flags.append(f"Eq. S6 fit rejected: {exc}")
        else:
            g.omega_b, g.omega_b_ci95, g.omega_b_method = fit.omega_b, fit.omega_b_ci95, "fit"
            g.C_tau, g.C_tau_ci95, g.n_fit = fit.C_tau, fit.C_tau_ci95, fit.n
            fit_sigma = fit.omega_b_sigma
            runs_for_wb = [r for r, u in zip(timed, used) if u]
            g.flags.extend(fit.flags)
            contact = [r for r in runs_for_wb if r.get("stopped") == "wall_contact"]
            if contact:
                g.flags.append(f"tau of {len(contact)} of {len(runs_for_wb)} fitted runs is the "
                               "wall-contact time (the rod touched the wall before h_bar "
                               "reached the threshold): omega_b is biased low")
            if 2 * len(contact) > len(runs_for_wb):
                # Mostly contact times: Eq. S6 then fits when the rod reaches the wall, not
                # when it buckles; without a contact model there is no omega_b to report.
                g.flags.append("omega_b not determined: contact-limited (most fitted tau are "
                               "wall-contact times)")
                g.flags.append("F_M not determined: no omega_b")
                g.omega_b = g.omega_b_ci95 = g.C_tau = g.C_tau_ci95 = None
                g.omega_b_method, g.n_fit = "contact-limited", len(runs_for_wb)
                return g
    if g.omega_b is None and g.omega_b_ramp is not None:
        g.omega_b, g.omega_b_method = g.omega_b_ramp, "ramp"
        runs_for_wb = [r for r in recs if _num(r.get("omega_b_ramp")) is not None]
        if len(ramps) > 1:
            fit_sigma = float(np.std(ramps, ddof=1) / math.sqrt(len(ramps)))
    if g.omega_b is None:
        cand = [r for r in not_ramp if _num(r.get("omega")) is not None
                and r.get("buckled") is not None]
        if cand:
            dur = [_num(r.get("duration")) for r in cand]
            br = refine_buckling_estimate(
                [_num(r["omega"]) for r in cand], [bool(r["buckled"]) for r in cand],
                [math.inf if d is None else d for d in dur],
                tau=[_num(r.get("tau")) for r in cand])
            if br.lower is not None and br.upper is not None and br.consistent:
                g.omega_b, g.omega_b_method = br.estimate, "bracket"
                g.omega_b_ci95 = 0.5 * (br.upper - br.lower)
                fit_sigma = g.omega_b_ci95 / 1.96
                runs_for_wb = cand
                g.flags.append(f"omega_b only bracketed: {br.note}")
            else:
                g.flags.append(f"omega_b not determined (bracket {br.lower}, {br.upper}; "
                               f"{br.note})")
        else:
            g.flags.append("omega_b not determined: no buckled runs with tau, no ramp")

    E_wb = _mean_finite(r.get("inversion_error_mean") for r in runs_for_wb)
    g.inversion_error_mean = _mean_finite(r.get("inversion_error_mean") for r in recs)
    if g.omega_b is not None:
        inv = None if E_wb is None else float(inversion_sigma(g.omega_b, E_wb))
        g.omega_b_sigma = {"inversion": inv, "fit": fit_sigma,
                           "combined": _combine(inv, fit_sigma)}[uncertainty]
        if g.omega_b_sigma is None:
            g.flags.append(f"no {uncertainty} uncertainty for omega_b")

    if g.omega_b is None:
        g.flags.append("F_M not determined: no omega_b")
        return g
    steady = [r for r in not_ramp if not r.get("buckled") and _num(r.get("omega")) is not None
              and _num(r.get("f_p_mean")) is not None]
    below = [r for r in recs if r.get("buckled") and r.get("protocol") != "ramp"
             and (_num(r.get("omega")) or math.inf) < g.omega_b]
    if below:
        g.flags.append("buckled below omega_b: runs "
                       + ", ".join(str(r.get("run_id")) for r in below))
    if not steady:
        g.flags.append("F_M not determined: no unbuckled run with a steady F_p")
        return g
    w = np.array([_num(r["omega"]) for r in steady])
    f = np.array([_num(r["f_p_mean"]) for r in steady])
    fs = np.array([np.nan if _num(r.get("f_p_std")) is None else _num(r["f_p_std"])
                   for r in steady])
    E = np.array([np.nan if _num(r.get("inversion_error_mean")) is None
                  else _num(r["inversion_error_mean"]) for r in steady])
    results = {}
    for method in ("last_below", "extrapolate"):
        results[method] = max_propulsive_force(w, f, g.omega_b, method=method,
                                               f_p_sigma=fs if method == "last_below" else None,
                                               n_extrapolate=n_extrapolate)
    lb, ex = results["last_below"], results["extrapolate"]
    g.F_M_last_below = None if lb is None else lb.value
    if ex is not None:
        g.F_M_extrapolated = ex.value
        g.F_M_extrapolated_sigma = None if math.isnan(ex.sigma) else ex.sigma
    chosen = results[fm_method]
    if chosen is None:
        g.flags.append(f"F_M ({fm_method}) not determined: too few unbuckled runs below omega_b")
        return g
    g.F_M, g.F_M_omega, g.F_M_method = chosen.value, chosen.omega, fm_method
    if fm_method == "last_below":
        k = int(np.flatnonzero((w == chosen.omega) & (f == chosen.value))[0])
        E_fm = None if math.isnan(E[k]) else float(E[k])
    else:
        sel = np.argsort(np.where(w < g.omega_b, w, -np.inf))[-chosen.n_used:]
        E_fm = _mean_finite(E[sel])
    inv = None if E_fm is None else float(inversion_sigma(chosen.value, E_fm))
    stat = None if math.isnan(chosen.sigma) else chosen.sigma
    g.F_M_sigma = {"inversion": inv, "fit": stat, "combined": _combine(inv, stat)}[uncertainty]
    if g.F_M_sigma is None:
        g.flags.append(f"no {uncertainty} uncertainty for F_M")
    return g


def summarize_groups(records, uncertainty: str = "inversion", fm_method: str = "last_below",
                     relative: bool = False, n_extrapolate: int = 3) -> list[GroupAnalysis]:
    """One GroupAnalysis per (geometry, D_bar) group of run records (see the module docstring).

    omega_b: Eq. S6 fit of the buckled non-ramp runs with a tau near the threshold
    (`fit_near_threshold`: omega <= 2 omega_b, >= 3 of them; `relative` weights by tau), else the mean ramp threshold, else the bracket between the slowest
    buckled and the fastest unbuckled constant run. F_M: `max_propulsive_force` on the
    unbuckled non-ramp runs with omega < omega_b; fm_method picks which of the two
    definitions is F_M (both are stored).
    uncertainty (the sigma used for the shifts):
      'inversion' (default, the paper's Sec. S1.1): |value| x mean inversion error E of the
          runs that determined it (the omega_b fit runs; the F_M run(s));
      'fit': statistical: omega_b's fit standard error (ramp: standard error over ramp runs;
          bracket: half-width/1.96); F_M: the F_p standard deviation over the steady window
          of that run (the band of Fig. 5b) for 'last_below', the line's standard error for
          'extrapolate';
      'combined': both in quadrature.
    """
    if uncertainty not in ("inversion", "fit", "combined"):
        raise ValueError(f"uncertainty must be 'inversion', 'fit' or 'combined', got "
                         f"{uncertainty!r}")
    if fm_method not in ("last_below", "extrapolate"):
        raise ValueError(f"fm_method must be 'last_below' or 'extrapolate', got {fm_method!r}")
    return [_summarize(k, recs, uncertainty, fm_method, relative, n_extrapolate)
            for k, recs in group_runs(records).items()]


def compute_shifts(summaries, reference="no_wall") -> list[dict]:
    """Delta omega_b (Eq. 24) and Delta F_M (Eq. 25) of each group against its reference.

    summaries: GroupAnalysis list (from `summarize_groups`). reference: 'no_wall' (D_bar = inf,
    Fig. 7, Fig. 8) or a D_bar value (0.273 for Fig. 6); the reference group is the one with
    the same pitch_ratio and radius_ratio. Shifts are taken on omega_bar = omega mu l^4/EI and
    F_bar = F l^2/EI when both groups carry time_scale / force_scale, else on the SI values
    (identical when both groups share mu, E, r0, l, as in every figure of the paper).
    Returns one dict per group: the group key, omega_b, omega_b_ref, d_omega_b,
    d_omega_b_sigma, F_M, F_M_ref, d_F_M, d_F_M_sigma, d_F_M_extrapolated, reference
    (its D_bar, None = no wall) and flags (e.g. a missing reference group).
    """
    summaries = list(summaries)

    def is_ref(s: GroupAnalysis) -> bool:
        if reference == "no_wall":
            return s.wall_distance_ratio is None
        return (s.wall_distance_ratio is not None
                and same_ratio(s.wall_distance_ratio, float(reference)))

    refs = {group_key(s)[:2]: s for s in summaries if is_ref(s)}
    out = []
    for s in summaries:
        row = dict(pitch_ratio=s.pitch_ratio, radius_ratio=s.radius_ratio,
                   wall_distance_ratio=s.wall_distance_ratio,
                   reference=None if reference == "no_wall" else float(reference),
                   omega_b=s.omega_b, omega_b_ref=None, d_omega_b=None, d_omega_b_sigma=None,
                   F_M=s.F_M, F_M_ref=None, d_F_M=None, d_F_M_sigma=None,
                   d_F_M_extrapolated=None, flags=[])
        r = refs.get(group_key(s)[:2])
        if r is None:
            row["flags"].append(f"no reference group (D_bar = {reference}) for pitch_ratio "
                                f"{s.pitch_ratio}, radius_ratio {s.radius_ratio}")
            out.append(row)
            continue
        same = r is s
        ts = (s.time_scale, r.time_scale) if s.time_scale and r.time_scale else (1.0, 1.0)
        fs = (s.force_scale, r.force_scale) if s.force_scale and r.force_scale else (1.0, 1.0)
        row["omega_b_ref"], row["F_M_ref"] = r.omega_b, r.F_M
        if s.omega_b is not None and r.omega_b is not None:
            row["d_omega_b"], sig = relative_shift(
                s.omega_b * ts[0], r.omega_b * ts[1],
                0.0 if same else (s.omega_b_sigma or 0.0) * ts[0],
                0.0 if same else (r.omega_b_sigma or 0.0) * ts[1])
            row["d_omega_b_sigma"] = sig if (same or (s.omega_b_sigma is not None
                                                      and r.omega_b_sigma is not None)) else None
        else:
            row["flags"].append("omega_b missing in this group or its reference")
        if s.F_M is not None and r.F_M:
            row["d_F_M"], sig = relative_shift(
                s.F_M / fs[0], r.F_M / fs[1],
                0.0 if same else (s.F_M_sigma or 0.0) / fs[0],
                0.0 if same else (r.F_M_sigma or 0.0) / fs[1])
            row["d_F_M_sigma"] = sig if (same or (s.F_M_sigma is not None
                                                  and r.F_M_sigma is not None)) else None
        else:
            row["flags"].append("F_M missing in this group or its reference")
        if s.F_M_extrapolated is not None and r.F_M_extrapolated:
            row["d_F_M_extrapolated"] = relative_shift(s.F_M_extrapolated / fs[0],
                                                       r.F_M_extrapolated / fs[1])[0]
        out.append(row)
    return out
