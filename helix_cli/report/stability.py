"""Figure `stability` (issue 12): the growth rate and the unstable mode of `protocol.kind:
stability` points, from the stored stability_results and run_results (never recomputed).

(a) sigma_bar = sigma mu l^4 / EI vs omega_bar for every evaluated omega of each stability
    run (one line per point, labelled by D_bar), the root omega_bar_b of run_results marked
    with its uncertainty (half the final Brent bracket) as a horizontal error bar on
    sigma_bar = 0; the omegas a resumed attempt took over are drawn hollow.
(b) the shape of the unstable mode: |xi(s)| of the stored leading mode (the position part,
    scaled to max 1) along the rod, s = node / (N - 1), at the evaluated omega nearest the
    root on the unstable side (sigma >= 0; if none, the largest sigma).
CSV: one row per evaluated omega (kind 'sigma'), one per run (kind 'root') and one per node
of each drawn mode (kind 'mode').
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from helix_cli.report.common import EXTRA_COLORS, ReportResult, new_figure, save_figure, \
    write_csv
from helix_cli.report.data import ReportData
from helix_cli.store.records import fmt_dbar


def _drawn_mode(evals):
    """The evaluation whose mode is drawn (module doc), or None."""
    with_mode = [e for e in evals if e.mode is not None]
    if not with_mode:
        return None
    unstable = [e for e in with_mode if e.sigma >= 0.0]
    if unstable:
        return min(unstable, key=lambda e: e.omega)
    return max(with_mode, key=lambda e: e.sigma)


def figure_stability(data: ReportData, experiments: list[str], out_dir: Path, reference=None,
                     partial: bool = False) -> ReportResult:
    res = ReportResult("stability")
    runs = [r for r in data.runs(experiments) if r.protocol == "stability"]
    if not runs:
        res.missing.append(f"no protocol.kind: stability runs in {', '.join(experiments)} "
                           "(run e.g. `helix run experiments/stability-fig7.yaml`)")
        return res
    runs.sort(key=lambda r: (np.inf if r.wall_distance_ratio is None
                             else r.wall_distance_ratio, r.id))
    rows, drawn = [], []
    for r in runs:
        if not r.completed:
            res.missing.append(f"{r.label()} (stability): {r.status}"
                               + (f": {r.message.splitlines()[0]}" if r.message else ""))
        evals = data.stability_results(r.id, with_mode=True)
        summary = data.summary(r) if r.completed else None
        dbar = fmt_dbar(r.wall_distance_ratio)
        for e in evals:
            mu = e.multipliers[0] if e.multipliers else None
            rows.append({"kind": "sigma", "run_id": r.id, "D_bar": r.wall_distance_ratio,
                         "omega": e.omega, "omega_bar": e.omega_bar, "sigma": e.sigma,
                         "sigma_bar": e.sigma_bar,
                         "mu1_abs": None if mu is None else abs(mu),
                         "mu1_arg": None if mu is None else float(np.angle(mu)),
                         "products": e.products, "orbit_residual": e.orbit_residual,
                         "reused": e.reused})
        root = None if summary is None else summary.omega_bar_b_stability
        err = None if summary is None else summary.omega_bar_b_stability_err
        rows.append({"kind": "root", "run_id": r.id, "D_bar": r.wall_distance_ratio,
                     "omega_bar": root, "omega_bar_err": err,
                     "omega_b": None if summary is None else summary.omega_b_stability})
        m = _drawn_mode(evals)
        if m is not None:
            size = np.linalg.norm(np.asarray(m.mode), axis=1)
            s = np.linspace(0.0, 1.0, size.size)
            rows += [{"kind": "mode", "run_id": r.id, "D_bar": r.wall_distance_ratio,
                      "omega_bar": m.omega_bar, "node": i, "s": float(s[i]),
                      "mode_abs": float(size[i])} for i in range(size.size)]
        drawn.append((r, dbar, evals, root, err, m))
        res.summary.append({"run": r.id, "D_bar": dbar, "omegas": len(evals),
                            "reused": sum(e.reused for e in evals), "omega_bar_b": root,
                            "+-": err, "status": r.status})
    res.table = rows
    if not any(evals for _, _, evals, *_ in drawn) or (res.missing and not partial):
        return res
    fig = new_figure(11.0, 4.6)
    ax_s, ax_m = fig.subplots(1, 2)
    for k, (r, dbar, evals, root, err, m) in enumerate(drawn):
        color = EXTRA_COLORS[k % len(EXTRA_COLORS)] if len(drawn) > 1 else "tab:blue"
        lab = rf"$\bar D = {dbar}$" if r.wall_distance_ratio is not None else r"$\bar D=\infty$"
        if evals:
            w = np.array([e.omega_bar for e in evals])
            sb = np.array([e.sigma_bar for e in evals])
            ax_s.plot(w, sb, "-", color=color, lw=1, label=lab)
            new = np.array([not e.reused for e in evals])
            ax_s.plot(w[new], sb[new], "o", color=color, ms=4)
            if (~new).any():
                ax_s.plot(w[~new], sb[~new], "o", color=color, mfc="none", ms=6)
        if root is not None:
            ax_s.errorbar([root], [0.0], xerr=[err or 0.0], fmt="*", color=color, ms=11,
                          capsize=4, mec="k")
        if m is not None:
            size = np.linalg.norm(np.asarray(m.mode), axis=1)
            ax_m.plot(np.linspace(0.0, 1.0, size.size), size, "o-", color=color, ms=3,
                      label=lab + rf", $\bar\omega = {m.omega_bar:.4g}$")
    ax_s.axhline(0.0, color="0.6", lw=0.8)
    ax_s.set(xlabel=r"$\bar\omega = \omega\mu l^4/EI$",
             ylabel=r"$\bar\sigma = \sigma\mu l^4/EI$",
             title=r"(a) growth rate $\bar\sigma = \ln|\mu_1|\,\mu l^4/(T\,EI)$, root $\star$")
    ax_s.legend(fontsize=8)
    ax_m.set(xlabel=r"$s$ (node / (N - 1))", ylabel=r"$|\xi(s)|$ (max 1)",
             title="(b) leading (unstable) mode, position part")
    if ax_m.lines:
        ax_m.legend(fontsize=8)
    if res.missing:
        fig.suptitle("INCOMPLETE: runs missing (see the report)", color="red")
    res.paths = save_figure(fig, out_dir, "figstability")
    res.paths.append(write_csv(rows, out_dir / "figstability.csv"))
    return res
