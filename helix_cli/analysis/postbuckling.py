"""The suspended height after buckling and the contact events of a run (issue 13 item 5).

The paper's experiments at D_bar = 0.143 above omega_b (Sec. IV): the rod tangles through
contact with the wall and its suspended height oscillates within 0.3 <= h_bar <= 0.6
(EXPERIMENT_BAND). `post_buckling` measures the same on a run's samples (pure numpy, no
database); `run_summary.summarize` calls it once per buckled run and the store keeps the dict
in run_results.extra['postbuckling'] (store.records.PostBuckling reads it back).

Definitions (t [s], h_bar and t_bar normalized as stored):
- window: [tau + settle_fraction (t_end - tau), t_end], tau the buckling time (first
  h_bar <= threshold, run_summary); the first settle_fraction (default 1/4) of the
  after-buckling stretch is the transient from the straight-ish helix down to the wall. None
  when the window holds fewer than MIN_SAMPLES samples.
- h_bar over the window: time-weighted (trapezoid) mean and std, min, max, and the 5th / 95th
  percentiles of the samples (the range without single-sample spikes); in_band_fraction: the
  share of the window's samples inside EXPERIMENT_BAND.
- period [s]: the peak of the periodogram of h_bar - mean on the window (scipy.signal,
  linear detrend, samples resampled onto a uniform grid at their median spacing), refined by
  a parabola through the peak and its neighbours; period_power_fraction: the share of the
  detrended variance in the peak bin and its two neighbours (near 1: one clean oscillation,
  small: irregular); rotation_period = 2 pi / |omega| at the window's start, for comparison.
- contact events: maximal runs of consecutive samples with a contact force > 0
  (self_contact_force, contact_force); *_events counts the events that start in the window
  (self_contact_events_total: over the whole run), *_fraction the share of the window's
  samples in contact. NaN forces (contact model off) count as no contact.
"""

from __future__ import annotations

import math

import numpy as np

EXPERIMENT_BAND = (0.3, 0.6)     # h_bar after buckling in the experiments at D_bar = 0.143
DEFAULT_SETTLE_FRACTION = 0.25
MIN_SAMPLES = 20

KEYS = ("t_start", "t_end", "t_bar_start", "t_bar_end", "n_samples", "h_bar_mean",
        "h_bar_std", "h_bar_min", "h_bar_max", "h_bar_p05", "h_bar_p95", "in_band_fraction",
        "period", "period_bar", "period_power_fraction", "rotation_period",
        "self_contact_events", "self_contact_events_total", "self_contact_fraction",
        "wall_contact_events", "wall_contact_fraction")


def contact_events(on: np.ndarray) -> np.ndarray:
    """Indices of the samples where an event of consecutive True values starts."""
    on = np.asarray(on, dtype=bool)
    return np.flatnonzero(on & ~np.concatenate(([False], on[:-1])))


def dominant_period(t: np.ndarray, y: np.ndarray) -> tuple[float | None, float | None]:
    """(period [units of t], share of the detrended variance in the peak) of y(t), or
    (None, None) when y is constant or too short. t increasing."""
    if t.size < MIN_SAMPLES:
        return None, None
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    yg = np.interp(grid, t, y)
    from scipy.signal import periodogram   # here: scipy.signal costs ~0.9 s to import

    f, p = periodogram(yg, fs=1.0 / dt, detrend="linear", window="hann")
    f, p = f[1:], p[1:]                      # drop the mean
    total = float(p.sum())
    if not total > 0.0:
        return None, None
    k = int(np.argmax(p))
    lo, hi = max(k - 1, 0), min(k + 2, p.size)
    share = float(p[lo:hi].sum() / total)
    fk = f[k]
    if 0 < k < p.size - 1:                   # parabola through log-power at k-1, k, k+1
        a, b, c = np.log(p[k - 1:k + 2] + 1e-300)
        den = a - 2 * b + c
        if den < 0:
            fk = f[k] + 0.5 * (a - c) / den * (f[1] - f[0])
    return (1.0 / fk if fk > 0 else None), share


def post_buckling(samples: dict, tau: float | None,
                  settle_fraction: float = DEFAULT_SETTLE_FRACTION) -> dict | None:
    """The after-buckling statistics of the module doc, keyed by KEYS, or None (not buckled,
    or too few samples after buckling).

    samples: arrays (n,) sorted by 't' [s] with distinct times, keyed like the samples
    columns: 't', 'h_bar', and when present 't_bar', 'omega' [rad/s], 'contact_force' [N],
    'self_contact_force' [N]. tau: buckling time [s].
    """
    if tau is None or not 0.0 <= settle_fraction < 1.0:
        return None
    t = np.asarray(samples["t"], dtype=float)
    h = np.asarray(samples["h_bar"], dtype=float)
    if t.size == 0 or t[-1] <= tau:
        return None
    a = tau + settle_fraction * (t[-1] - tau)
    win = (t >= a) & np.isfinite(h)
    if win.sum() < MIN_SAMPLES:
        return None
    tw, hw = t[win], h[win]
    span = tw[-1] - tw[0]
    from scipy.integrate import trapezoid   # here: ~0.7 s to import

    mean = float(trapezoid(hw, tw) / span)
    std = float(math.sqrt(max(trapezoid((hw - mean) ** 2, tw) / span, 0.0)))
    period, share = dominant_period(tw, hw)
    tb = samples.get("t_bar")
    scale = None
    if tb is not None and t[-1] > 0:
        k = int(np.argmax(t > 0))
        scale = float(np.asarray(tb, dtype=float)[k] / t[k])     # t_bar per second
    omega = samples.get("omega")
    w0 = float(np.asarray(omega, dtype=float)[win][0]) if omega is not None else float("nan")
    out = {"t_start": float(tw[0]), "t_end": float(tw[-1]),
           "t_bar_start": None if scale is None else float(tw[0] * scale),
           "t_bar_end": None if scale is None else float(tw[-1] * scale),
           "n_samples": int(win.sum()), "h_bar_mean": mean, "h_bar_std": std,
           "h_bar_min": float(hw.min()), "h_bar_max": float(hw.max()),
           "h_bar_p05": float(np.percentile(hw, 5)), "h_bar_p95": float(np.percentile(hw, 95)),
           "in_band_fraction": float(np.mean((hw >= EXPERIMENT_BAND[0])
                                             & (hw <= EXPERIMENT_BAND[1]))),
           "period": period,
           "period_bar": None if period is None or scale is None else period * scale,
           "period_power_fraction": share,
           "rotation_period": 2 * math.pi / abs(w0) if math.isfinite(w0) and w0 != 0 else None}
    for name, key in (("self_contact_force", "self_contact"), ("contact_force", "wall_contact")):
        f = samples.get(name)
        on = np.zeros(t.size, dtype=bool) if f is None else np.asarray(f, dtype=float) > 0.0
        starts = contact_events(on)
        out[f"{key}_events"] = int(np.sum(t[starts] >= a))
        out[f"{key}_fraction"] = float(on[win].mean())
        if key == "self_contact":
            out["self_contact_events_total"] = int(starts.size)
    return {k: out[k] for k in KEYS}
