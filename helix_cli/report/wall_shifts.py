"""Figs. 6, 7, 8: wall-induced shifts of the buckling velocity (Eq. 24) and of the maximum
propulsive force (Eq. 25).

All numbers come from `analysis`: the stored group_results rows (`analysis.groups`: omega_b
by the Eq. S6 fit of the buckling times, `fit_near_threshold`; F_M the steady F_p at the
largest omega below omega_b; sigma = E x value, Sec. S1.1, E the stored steady-window mean
inversion error) -> `shifts.compute_shifts` against the reference group of the same geometry
-> for Fig. 7 `shifts.fit_inverse_distance` (Eq. 26).
Shifts are plotted in percent; the error bars are the propagated uncertainties
(d_omega_b_sigma, d_F_M_sigma).

Fig. 6: Delta omega_b vs D_bar, reference D_bar = 0.273 (the paper's experiments), the
    contact limit D = r_h dashed.
Fig. 7: (a) Delta omega_b and (b) Delta F_M vs D_bar, reference no wall, with the fit
    Delta F_M = C_F / D_bar, its 95% band (C_F +- half-width) and a log-log inset.
    The plotted fit is unweighted (the paper: "fitting the data"); the fit weighted by
    1/sigma^2 is reported alongside.
Fig. 8: Delta omega_b (a) and Delta F_M (b) at D_bar = 0.2 vs lambda/l at r_h/l = 0.0542
    (1) and vs r_h/l at lambda/l = 0.236 (2), reference no wall.

Figs. 7 and 8 take `method`: 'tau' (the groups of simulation runs: Eq. S6 fit, ramp or
bracket), 'stability' (the group rows of `protocol.kind: stability` points,
analysis/stability.py; they have no F_M, so the F_M panels stay empty) or 'both' (Delta
omega_b of the two overlaid, F_M from the tau groups); None = 'tau' when the experiments hold
tau groups, else 'stability'. The shifts of each method are taken against the reference of
the same method. The CSV has a `method` column.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.ticker import NullFormatter, ScalarFormatter

from helix_cli.analysis.grouping import same_ratio
from helix_cli.analysis.groups import method_kind
from helix_cli.analysis.shifts import compute_shifts, fit_inverse_distance
from helix_cli.report.common import (REPRESENTATIVE, ReportResult, finite, new_figure,
                                     save_figure, write_csv)
from helix_cli.report.data import ReportData
from helix_cli.store.records import fmt_dbar

FIG8_D_BAR = 0.2
METHODS = ("tau", "stability", "both")
_STYLE = {"tau": dict(fmt="o", color="tab:blue", label="simulations (helix, tau-fit)"),
          "stability": dict(fmt="D", color="tab:green", mfc="none",
                            label="simulations (helix, stability)")}


def check_method(method) -> str | None:
    """None or one of METHODS; ValueError (naming the allowed values) otherwise."""
    if method is None or method in METHODS:
        return method
    raise ValueError(f"method {method!r}: allowed {', '.join(METHODS)}")


def parse_reference(reference, default):
    """'no_wall' / None-with-default-'no_wall' / 'inf' / a D_bar number -> 'no_wall' | float."""
    if reference is None:
        return default
    if isinstance(reference, str):
        r = reference.strip().lower()
        if r in ("no_wall", "none", "inf", "infinity", "nowall", "no-wall"):
            return "no_wall"
        return float(r)
    if isinstance(reference, float) and math.isinf(reference):
        return "no_wall"
    return float(reference)


def _shift_rows(data: ReportData, experiments: list[str], reference, res: ReportResult,
                method: str | None = "tau"):
    """Groups and their shifts for the runs of the experiments, of one method ('tau' |
    'stability'; None: 'tau' if there are tau groups, else 'stability'), each row with its
    method. Returns (rows, the method used)."""
    res.missing += data.missing_runs(experiments)
    every, stale = data.groups(experiments)
    res.missing += stale
    if method is None:
        method = "tau" if any(method_kind(g) == "tau" for g in every) or not every \
            else "stability"
    summaries = [g for g in every if method_kind(g) == method]
    shifts = compute_shifts(summaries, reference=reference)
    out = []
    for g, s in zip(summaries, shifts):
        row = {
            "D_bar": g.wall_distance_ratio, "pitch_ratio": g.pitch_ratio,
            "radius_ratio": g.radius_ratio, "omega_bar_b": g.omega_bar_b,
            "omega_b": g.omega_b, "omega_b_sigma": g.omega_b_sigma,
            "omega_b_ci95": g.omega_b_ci95, "omega_b_method": g.omega_b_method,
            "n_fit": g.n_fit, "C_tau": g.C_tau,
            "F_M_bar": g.F_M_bar,
            "F_M": g.F_M, "F_M_sigma": g.F_M_sigma, "F_M_omega": g.F_M_omega,
            "E_mean": g.inversion_error_mean,
            "d_omega_b": s["d_omega_b"], "d_omega_b_sigma": s["d_omega_b_sigma"],
            "d_F_M": s["d_F_M"], "d_F_M_sigma": s["d_F_M_sigma"],
            "d_F_M_extrapolated": s["d_F_M_extrapolated"],
            "reference": "no wall" if reference == "no_wall" else reference,
            "n_runs": g.n_runs, "method": method,
        }
        out.append(row)
        where = (f"D_bar = {fmt_dbar(g.wall_distance_ratio)}, lambda/l = {g.pitch_ratio}, "
                 f"r_h/l = {g.radius_ratio}")
        if method == "stability":
            where += " (stability)"
        for f in list(g.flags) + list(s["flags"]):
            if method == "stability" and "F_M" in f:
                continue        # a stability point never has F_M: said once, by the figure
            res.notes.append(f"{where}: {f}")
    return out, method


def _method_rows(data, experiments, ref, res, method):
    """{method: rows} for the figure's `method` (module doc): one entry, or both."""
    method = check_method(method)
    if method == "both":
        return {m: _shift_rows(data, experiments, ref, res, m)[0]
                for m in ("tau", "stability")}
    rows, used = _shift_rows(data, experiments, ref, res, method)
    if used == "stability":
        res.notes.append("omega_b from the stability analysis (protocol.kind: stability); "
                         "stability points have no F_M, so Delta F_M is not drawn")
    return {used: rows}


def _nearest(values, target: float) -> float | None:
    vals = [v for v in values if v is not None]
    return min(vals, key=lambda v: abs(v - target)) if vals else None


def _pct(v):
    return None if v is None else 100.0 * v


def _is_ref(row, reference) -> bool:
    if reference == "no_wall":
        return row["D_bar"] is None
    return row["D_bar"] is not None and same_ratio(row["D_bar"], reference)


def _check_ref(rows, reference, what: str, res: ReportResult, key=None) -> None:
    refs = [r for r in rows if _is_ref(r, reference) and (key is None or key(r))]
    name = "no wall" if reference == "no_wall" else f"D_bar = {reference}"
    if not refs:
        res.missing.append(f"no reference group ({name}) in the runs")
        return
    for r in refs:
        if r["omega_b"] is None:
            res.missing.append(f"reference ({name}, lambda/l = {r['pitch_ratio']}, r_h/l = "
                               f"{r['radius_ratio']}): omega_b not determined")
        if what == "F_M" and r["F_M"] is None:
            res.missing.append(f"reference ({name}, lambda/l = {r['pitch_ratio']}, r_h/l = "
                               f"{r['radius_ratio']}): F_M not determined")


def _errorbar(ax, x, y, s, **kw):
    x, y = np.asarray(x, float), np.asarray(y, float)
    s = np.array([np.nan if v is None else v for v in s], dtype=float)
    ax.errorbar(x, y, yerr=np.where(np.isfinite(s), s, 0.0), capsize=3, **kw)


def _finish(fig, res: ReportResult, out_dir: Path, stem: str, rows) -> None:
    if res.missing:
        fig.suptitle("INCOMPLETE: runs missing (see the report)", color="red")
    res.paths = save_figure(fig, out_dir, stem)
    res.paths.append(write_csv(rows, out_dir / f"{stem}.csv"))


# ---------------------------------------------------------------------------- Fig. 6
def figure_6(data: ReportData, experiments: list[str], out_dir: Path, reference=None,
             partial: bool = False) -> ReportResult:
    res = ReportResult("6")
    ref = parse_reference(reference, 0.273)
    rows, _ = _shift_rows(data, experiments, ref, res, None)
    _check_ref(rows, ref, "omega_b", res)
    pts = [r for r in rows if r["D_bar"] is not None and r["d_omega_b"] is not None]
    if len([p for p in pts if not _is_ref(p, ref)]) < 1:
        res.missing.append("no wall distance other than the reference has omega_b")
    for r in rows:
        if r["D_bar"] is None and ref != "no_wall":
            res.notes.append("the no-wall group is not plotted on the D_bar axis of Fig. 6; "
                             f"its shift is {_pct(r['d_omega_b'])} % (in the CSV)")
    res.table = rows
    res.summary = [{"D_bar": fmt_dbar(r["D_bar"]), "omega_bar_b": r["omega_bar_b"],
                    "method": r["omega_b_method"], "d_omega_b %": _pct(r["d_omega_b"]),
                    "sigma %": _pct(r["d_omega_b_sigma"])} for r in rows]
    if not pts or (res.missing and not partial):
        return res
    pts.sort(key=lambda r: r["D_bar"])
    fig = new_figure(6.0, 4.5)
    ax = fig.subplots()
    _errorbar(ax, [p["D_bar"] for p in pts], [_pct(p["d_omega_b"]) for p in pts],
              [_pct(p["d_omega_b_sigma"]) for p in pts], fmt="o", mfc="none", color="tab:blue",
              label="simulations (helix)")
    rh = pts[0]["radius_ratio"]
    if finite(rh):
        ax.axvline(rh, color="k", ls="--", lw=1)
        ax.text(rh, ax.get_ylim()[0], r" $D = r_h$", va="bottom", fontsize=8)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ref_lab = r"\infty" if ref == "no_wall" else f"{ref:g}"
    ax.set(xlabel=r"$\bar D = D/l$", ylabel=r"$\Delta\bar\omega_b$ [%]",
           title=rf"Shift in buckling velocity, reference $\bar D = {ref_lab}$")
    ax.legend()
    _finish(fig, res, out_dir, "fig6", rows)
    return res


# ---------------------------------------------------------------------------- Fig. 7
def _wall_rows(rows, ref):
    return sorted([r for r in rows if r["D_bar"] is not None and not _is_ref(r, ref)],
                  key=lambda r: r["D_bar"])


def figure_7(data: ReportData, experiments: list[str], out_dir: Path, reference=None,
             partial: bool = False, method: str | None = None) -> ReportResult:
    res = ReportResult("7")
    ref = parse_reference(reference, "no_wall")
    by_method = _method_rows(data, experiments, ref, res, method)
    rows = by_method.get("tau", [])
    if "tau" in by_method:
        _check_ref(rows, ref, "F_M", res)
    stab = by_method.get("stability")
    if stab is not None:
        _check_ref(stab, ref, "omega_b", res)
    wall = _wall_rows(rows, ref)
    wb = [r for r in wall if r["d_omega_b"] is not None]
    wb_stab = [r for r in _wall_rows(stab or [], ref) if r["d_omega_b"] is not None]
    fm = [r for r in wall if r["d_F_M"] is not None]
    if "tau" in by_method and len(fm) < 2:
        res.missing.append(f"only {len(fm)} wall distance(s) with Delta F_M: the fit of "
                           "Eq. 26 needs at least 2")
    fits = {}
    if len(fm) >= 2:
        D = np.array([r["D_bar"] for r in fm])
        y = np.array([r["d_F_M"] for r in fm])
        fits["unweighted"] = fit_inverse_distance(D, y)
        sig = [r["d_F_M_sigma"] for r in fm]
        if all(finite(s) and s > 0 for s in sig):
            fits["weighted"] = fit_inverse_distance(D, y, sigma=np.array(sig, dtype=float))
    fit_rows = []
    for name, f in fits.items():
        fit_rows.append({"kind": f"fit Eq. 26 ({name})", "C_F": f.C_F, "C_F_ci95": f.C_F_ci95,
                         "C_F_sigma": f.C_F_sigma, "n": f.n, "exponent": f.exponent,
                         "exponent_ci95": f.exponent_ci95, "prefactor": f.prefactor})
        for fl in f.flags:
            res.notes.append(f"fit ({name}): {fl}")
    every = rows + (stab or [])
    res.table = [{"kind": "group", **r} for r in every] + fit_rows
    res.summary = [{"D_bar": fmt_dbar(r["D_bar"]), "d_omega_b %": _pct(r["d_omega_b"]),
                    "sigma %": _pct(r["d_omega_b_sigma"]), "d_F_M %": _pct(r["d_F_M"]),
                    "sigma_F %": _pct(r["d_F_M_sigma"]), "omega_b_method": r["omega_b_method"]}
                   for r in sorted(every, key=lambda r: (np.inf if r["D_bar"] is None
                                                         else r["D_bar"], r["method"]))]
    res.summary += [{"D_bar": fr["kind"], "d_F_M %": None,
                     "d_omega_b %": f"C_F = {fr['C_F']:.4g} +- {fr['C_F_ci95']:.2g}",
                     "sigma %": f"exponent {fr['exponent']:.3g} +- {fr['exponent_ci95']:.2g}"
                     if finite(fr["exponent"]) else None} for fr in fit_rows]
    if not (wb or fm or wb_stab) or (res.missing and not partial):
        return res
    fig = new_figure(11.0, 4.6)
    ax_w, ax_f = fig.subplots(1, 2)
    for m, pts in (("tau", wb), ("stability", wb_stab)):
        if pts:
            _errorbar(ax_w, [r["D_bar"] for r in pts], [_pct(r["d_omega_b"]) for r in pts],
                      [_pct(r["d_omega_b_sigma"]) for r in pts],
                      **(_STYLE[m] if len(by_method) > 1 or m == "stability"
                         else dict(fmt="o", color="tab:blue", label="simulations (helix)")))
    ax_w.axhline(0.0, color="0.6", lw=0.8)
    ax_w.set(xlabel=r"$\bar D = D/l$", ylabel=r"$\Delta\bar\omega_b$ [%]",
             title=r"(a) shift in buckling velocity (reference $\bar D=\infty$)")
    ax_w.legend()
    if fm:
        D = np.array([r["D_bar"] for r in fm])
        _errorbar(ax_f, D, [_pct(r["d_F_M"]) for r in fm], [_pct(r["d_F_M_sigma"]) for r in fm],
                  fmt="s", color="tab:red", label="simulations (helix)")
        inset = ax_f.inset_axes([0.5, 0.45, 0.45, 0.45])
        inset.loglog(D, [r["d_F_M"] * 100 if r["d_F_M"] > 0 else np.nan for r in fm], "s",
                     color="tab:red", ms=4)
        if "unweighted" in fits:
            f = fits["unweighted"]
            xs = np.geomspace(D.min() * 0.9, D.max() * 1.1, 200)
            ax_f.plot(xs, 100 * f.C_F / xs, "k-",
                      label=rf"$\Delta\bar F_M = C_F/\bar D$, $C_F = {f.C_F:.3g}\pm"
                            rf"{f.C_F_ci95:.2g}$")
            ax_f.fill_between(xs, 100 * (f.C_F - f.C_F_ci95) / xs,
                              100 * (f.C_F + f.C_F_ci95) / xs, color="k", alpha=0.15, lw=0)
            inset.loglog(xs, 100 * f.C_F / xs, "k-", lw=1)
        inset.set_xlabel(r"$\bar D$", fontsize=7)
        inset.set_ylabel(r"$\Delta\bar F_M$ [%]", fontsize=7)
        inset.tick_params(labelsize=6)
        for axis in (inset.xaxis, inset.yaxis):
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())
    ax_f.set(xlabel=r"$\bar D = D/l$", ylabel=r"$\Delta\bar F_M$ [%]",
             title=r"(b) shift in maximum propulsive force")
    if ax_f.get_legend_handles_labels()[1]:     # no F_M shifts (e.g. stability alone): no legend
        ax_f.legend(loc="lower left", fontsize=8)
    _finish(fig, res, out_dir, "fig7", res.table)
    return res


# ---------------------------------------------------------------------------- Fig. 8
def figure_8(data: ReportData, experiments: list[str], out_dir: Path, reference=None,
             partial: bool = False, d_bar: float = FIG8_D_BAR,
             method: str | None = None) -> ReportResult:
    res = ReportResult("8")
    ref = parse_reference(reference, "no_wall")
    by_method = _method_rows(data, experiments, ref, res, method)
    rows = by_method.get("tau", [])
    stab_at_d = [r for r in by_method.get("stability", [])
                 if r["D_bar"] is not None and same_ratio(r["D_bar"], d_bar)]
    if "tau" not in by_method:      # stability only: its rows take the place of the tau rows
        rows, stab_at_d = by_method["stability"], []
    at_d = [r for r in rows if r["D_bar"] is not None and same_ratio(r["D_bar"], d_bar)]
    if not at_d:
        res.missing.append(f"no runs at D_bar = {d_bar}")
    # the series through the paper's representative rod (lambda/l = 0.236, r_h/l = 0.0542,
    # quoted to 3 digits): the stored ratio nearest it, so a rod given in metres
    # (r_h/l = 0.054235) is the same rod; equality then by the one group rule
    rp = _nearest([r["pitch_ratio"] for r in at_d], REPRESENTATIVE["pitch_ratio"])
    rr = _nearest([r["radius_ratio"] for r in at_d], REPRESENTATIVE["radius_ratio"])
    for name, got, paper in (("lambda/l", rp, REPRESENTATIVE["pitch_ratio"]),
                             ("r_h/l", rr, REPRESENTATIVE["radius_ratio"])):
        if got is not None and f"{got:.3g}" != f"{paper:.3g}":
            res.notes.append(f"no run at the representative {name} = {paper}: the series "
                             f"is drawn at the nearest stored {name} = {got:.4g}")
    pitch = sorted([r for r in at_d if same_ratio(r["radius_ratio"], rr)],
                   key=lambda r: r["pitch_ratio"])
    radius = sorted([r for r in at_d if same_ratio(r["pitch_ratio"], rp)],
                    key=lambda r: r["radius_ratio"])
    only_stab = "tau" not in by_method
    for r in at_d:
        for q, what in (("d_omega_b", "Delta omega_b"), ("d_F_M", "Delta F_M")):
            if r[q] is None and not (only_stab and q == "d_F_M"):
                res.missing.append(f"lambda/l = {r['pitch_ratio']}, r_h/l = "
                                   f"{r['radius_ratio']}: {what} not determined (omega_b / "
                                   "F_M missing in the group or its reference)")
    if len(pitch) < 2:
        res.missing.append(f"fewer than 2 pitch ratios at r_h/l = {rr} and D_bar = {d_bar}")
    if len(radius) < 2:
        res.missing.append(f"fewer than 2 radius ratios at lambda/l = {rp} and D_bar = {d_bar}")
    stab_pitch = sorted([r for r in stab_at_d if same_ratio(r["radius_ratio"], rr)],
                        key=lambda r: r["pitch_ratio"])
    stab_radius = sorted([r for r in stab_at_d if same_ratio(r["pitch_ratio"], rp)],
                         key=lambda r: r["radius_ratio"])
    res.table = rows + [r for m, rs in by_method.items() if m == "stability" and not only_stab
                        for r in rs]
    res.summary = [{"lambda/l": r["pitch_ratio"], "r_h/l": r["radius_ratio"],
                    "D_bar": fmt_dbar(r["D_bar"]), "d_omega_b %": _pct(r["d_omega_b"]),
                    "sigma %": _pct(r["d_omega_b_sigma"]), "d_F_M %": _pct(r["d_F_M"]),
                    "sigma_F %": _pct(r["d_F_M_sigma"]), "method": r["method"]}
                   for r in pitch + [r for r in radius if r not in pitch] + stab_pitch
                   + [r for r in stab_radius if r not in stab_pitch]]
    if not (pitch or radius) or (res.missing and not partial):
        return res
    fig = new_figure(10.0, 8.0)
    axes = fig.subplots(2, 2)
    specs = ((0, "d_omega_b", r"$\Delta\bar\omega_b$ [%]", "a"),
             (1, "d_F_M", r"$\Delta\bar F_M$ [%]", "b"))
    for i, key, ylab, letter in specs:
        for j, (series, xkey, xlab, fixed) in enumerate((
                (pitch, "pitch_ratio", r"$\lambda/l$", rf"$r_h/l = {rr:.4g}$"),
                (radius, "radius_ratio", r"$r_h/l$", rf"$\lambda/l = {rp:.4g}$"))):
            ax = axes[i, j]
            pts = [r for r in series if r[key] is not None]
            if pts:
                _errorbar(ax, [r[xkey] for r in pts], [_pct(r[key]) for r in pts],
                          [_pct(r[key + "_sigma"]) for r in pts], fmt="o-",
                          color="tab:blue" if i == 0 else "tab:red",
                          label="stability" if only_stab else "tau-fit")
            over = [r for r in (stab_pitch if j == 0 else stab_radius) if r[key] is not None]
            if over:
                _errorbar(ax, [r[xkey] for r in over], [_pct(r[key]) for r in over],
                          [_pct(r[key + "_sigma"]) for r in over], fmt="D--",
                          color="tab:green", mfc="none", label="stability")
            if over or (pts and only_stab):
                ax.legend(fontsize=8)
            ax.axhline(0.0, color="0.6", lw=0.8)
            ax.set(xlabel=xlab, ylabel=ylab,
                   title=rf"({letter}{j + 1}) $\bar D = {d_bar:g}$, {fixed}")
    _finish(fig, res, out_dir, "fig8", res.table)
    return res
