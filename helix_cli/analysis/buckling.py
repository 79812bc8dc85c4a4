"""Buckling analysis: buckling time, the fit of Eq. S6, ramp threshold, choice of omega, F_M.

Pure functions on numpy arrays (no database, no physics). Everything is SI: omega [rad/s],
t and tau [s], forces [N]; h_bar is already normalized (h / h0, Sec. IV).

Paper references: Sec. S4 (buckling time tau, Eq. S6 tau = C_tau / (omega - omega_b), the ramp
protocol), Fig. 5b (F_M, the stars), Sec. S1.1 (uncertainty). See docs/analysis.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from helix_cli.analysis.steady import finite_series

__all__ = [
    "BucklingFit",
    "BucklingBracket",
    "MaxForce",
    "buckling_time",
    "fit_buckling_times",
    "suggest_omegas",
    "refine_buckling_estimate",
    "ramp_buckling_velocity",
    "ramp_lag",
    "max_propulsive_force",
]


# --------------------------------------------------------------------------------------------
# Buckling time (Sec. S4)
# --------------------------------------------------------------------------------------------

def buckling_time(t, h_bar, threshold: float = 0.9) -> float | None:
    """Buckling time tau [s]: the first time h_bar <= threshold (Sec. S4, threshold 0.9).

    t: sample times, shape (n,) [s], increasing. h_bar: normalized suspended height, shape (n,).
    The crossing is linearly interpolated between the last sample above the threshold and the
    first at or below it, so tau does not depend on the sampling interval to first order.
    NaN samples are ignored. Returns None when h_bar never reaches the threshold, t[0] when the
    record already starts at or below it.
    """
    t, h = finite_series(t, h_bar, "h_bar")
    if t.size == 0:
        return None
    if np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    below = np.flatnonzero(h <= threshold)
    if below.size == 0:
        return None
    k = int(below[0])
    if k == 0:
        return float(t[0])
    t0, t1, h0, h1 = t[k - 1], t[k], h[k - 1], h[k]
    return float(t0 + (h0 - threshold) / (h0 - h1) * (t1 - t0))


# --------------------------------------------------------------------------------------------
# Fit of Eq. S6
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BucklingFit:
    """Least-squares fit of tau = C_tau / (omega - omega_b) (Eq. S6).

    omega_b [rad/s] and C_tau [rad] (tau [s] times omega [rad/s]); *_ci95 are half-widths of
    the 95% confidence intervals (the paper's "±"), *_sigma the standard errors.
    covariance: 2x2 covariance of (omega_b, C_tau). residuals: tau - model, shape (n,) [s].
    dof = n - 2. flags: warnings about the data (empty when the fit is clean).
    """

    omega_b: float
    omega_b_ci95: float
    C_tau: float
    C_tau_ci95: float
    residuals: np.ndarray
    n: int
    covariance: np.ndarray
    dof: int
    omega: np.ndarray
    tau: np.ndarray
    flags: tuple[str, ...] = field(default_factory=tuple)

    @property
    def omega_b_sigma(self) -> float:
        return float(math.sqrt(self.covariance[0, 0]))

    @property
    def C_tau_sigma(self) -> float:
        return float(math.sqrt(self.covariance[1, 1]))

    @property
    def omega_b_interval(self) -> tuple[float, float]:
        return (self.omega_b - self.omega_b_ci95, self.omega_b + self.omega_b_ci95)

    def tau_model(self, omega) -> np.ndarray:
        """Eq. S6 at the fitted parameters [s]; NaN where omega <= omega_b."""
        w = np.asarray(omega, dtype=float) - self.omega_b
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(w > 0, self.C_tau / w, np.nan)


def _linearised_guess(omega: np.ndarray, tau: np.ndarray) -> tuple[float, float]:
    """Starting point from 1/tau = (omega - omega_b) / C_tau, a straight line in omega."""
    slope, intercept = np.polyfit(omega, 1.0 / tau, 1)
    if slope > 0:
        wb, c = -intercept / slope, 1.0 / slope
        if wb < omega.min() and c > 0:
            return float(wb), float(c)
    # The line is unusable (noise dominated): put omega_b just below the data and take C_tau
    # from the two-point relation tau (omega - omega_b) = C_tau.
    span = float(omega.max() - omega.min()) or abs(float(omega.min())) or 1.0
    wb = float(omega.min() - 0.1 * span)
    return wb, float(np.median(tau * (omega - wb)))


def fit_buckling_times(omega, tau, sigma=None, absolute_sigma: bool = False,
                       relative: bool = False, check_lowest: bool = True) -> BucklingFit:
    """Fit Eq. S6, tau = C_tau / (omega - omega_b), by nonlinear least squares on tau.

    omega: clamp angular velocities, shape (n,) [rad/s]; tau: buckling times, shape (n,) [s];
    sigma: optional standard deviations of tau, shape (n,) [s] (weights 1/sigma^2).
    relative: weight by the observed tau (sigma = tau), i.e. fit relative residuals; use it
    when the scatter grows with tau (an unweighted fit then gives too narrow intervals:
    ~75% coverage instead of 95% for 1-3% multiplicative noise, see the tests).
    The residuals are in tau, as a plain fit of Fig. S5(a). The covariance is
    s^2 (J^T W J)^-1 with s^2 = chi^2 / (n - 2) (unless absolute_sigma, then s^2 = 1), and the
    95% intervals use Student's t with n - 2 degrees of freedom (normal quantile when
    absolute_sigma), as MATLAB's / scipy's curve_fit confidence intervals.

    The starting guess is the linearised fit 1/tau = (omega - omega_b)/C_tau. omega_b is
    constrained below min(omega): a fit that ends on that bound means some omega is not above
    the threshold the other points imply; it is returned with the flag 'omega_b_at_bound'.

    Raises ValueError for fewer than 3 points, fewer than 2 distinct omega, non-finite values
    or tau <= 0 (drop unbuckled runs, tau None, before calling).
    """
    omega = np.asarray(omega, dtype=float).ravel()
    tau = np.asarray(tau, dtype=float).ravel()
    if omega.shape != tau.shape:
        raise ValueError(f"omega and tau differ in length: {omega.size} vs {tau.size}")
    n = omega.size
    if n < 3:
        raise ValueError(f"fit of Eq. S6 needs at least 3 buckled runs, got {n}")
    bad = ~(np.isfinite(omega) & np.isfinite(tau))
    if bad.any():
        raise ValueError(f"non-finite omega or tau at indices {np.flatnonzero(bad).tolist()}")
    if np.any(tau <= 0):
        raise ValueError(f"tau must be > 0, got {tau[tau <= 0].tolist()}")
    if np.unique(omega).size < 2:
        raise ValueError("fit of Eq. S6 needs at least 2 distinct omega")
    if relative and sigma is not None:
        raise ValueError("give either sigma or relative=True, not both")
    if relative:
        s = tau.copy()
    elif sigma is None:
        s = np.ones(n)
    else:
        s = np.broadcast_to(np.asarray(sigma, dtype=float), (n,)).copy()
        if np.any(~np.isfinite(s)) or np.any(s <= 0):
            raise ValueError("sigma must be finite and > 0")

    wmin = float(omega.min())
    scale = max(abs(wmin), float(omega.max() - wmin), 1e-300)
    upper = wmin - 1e-9 * scale
    wb0, c0 = _linearised_guess(omega, tau)
    wb0 = min(wb0, upper - 1e-6 * scale)

    def resid(p):
        return (p[1] / (omega - p[0]) - tau) / s

    def jac(p):
        d = omega - p[0]
        return np.column_stack((p[1] / d**2, 1.0 / d)) / s[:, None]

    from scipy import optimize, stats   # here: importing them costs ~1 s per helix start

    sol = optimize.least_squares(
        resid, x0=(wb0, c0), jac=jac, bounds=([-np.inf, 0.0], [upper, np.inf]),
        method="trf", x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=10_000,
    )
    wb, c = (float(v) for v in sol.x)
    flags: list[str] = []
    if not sol.success:
        flags.append(f"least_squares did not converge: {sol.message}")
    if upper - wb < 1e-6 * scale:
        flags.append("omega_b_at_bound")

    if check_lowest and n >= 4 and np.unique(omega).size >= 3:
        # Is the slowest run really above the threshold the other runs imply?
        keep = omega > wmin
        if keep.sum() >= 3:
            loo = fit_buckling_times(omega[keep], tau[keep], sigma=None if sigma is None
                                     else s[keep], relative=relative, check_lowest=False)
            if wmin <= loo.omega_b:
                flags.append(f"omega_below_threshold: omega {wmin:.6g} <= omega_b "
                             f"{loo.omega_b:.6g} fitted without it")

    J = jac(sol.x)
    dof = n - 2
    chi2 = float(np.sum(sol.fun**2))
    try:
        cov = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.inf)
        flags.append("singular Jacobian")
    if absolute_sigma:
        q = stats.norm.ppf(0.975)
    else:
        cov = cov * (chi2 / dof)
        q = stats.t.ppf(0.975, dof)
    if n == 3:
        flags.append("only 3 points: 1 degree of freedom, wide interval")
    ci = q * np.sqrt(np.diag(cov))
    residuals = tau - c / (omega - wb)
    return BucklingFit(
        omega_b=wb, omega_b_ci95=float(ci[0]), C_tau=c, C_tau_ci95=float(ci[1]),
        residuals=residuals, n=n, covariance=cov, dof=dof, omega=omega, tau=tau,
        flags=tuple(flags),
    )


FIT_WINDOW = 2.0   # Eq. S6 is fitted to runs with omega <= FIT_WINDOW * omega_b


def fit_near_threshold(omega, tau, window: float = FIT_WINDOW, relative: bool = False,
                       max_iter: int = 10) -> tuple[BucklingFit, np.ndarray]:
    """Eq. S6 fitted to the buckled runs near the threshold, omega <= window * omega_b.

    Eq. S6 describes tau close to omega_b. Far above it the buckling time approaches the
    time of the transient instead (the Fig. 8 runs at 5-20 omega_b buckle later than Eq. S6
    predicts, some even later than slower runs), and a least-squares fit in tau is then
    dominated by those short, misfit times: it can put omega_b below zero. Start from
    omega <= window * min(omega) (a superset, since omega_b < min(omega)), fit, keep
    omega <= window * omega_b of that fit, refit, until the set no longer changes.

    omega, tau: shape (n,) [rad/s], [s]. Returns (fit, mask (n,) of the runs used); the fit's
    flags say how many runs were left out. Raises ValueError (as fit_buckling_times) when
    fewer than 3 runs lie within window x min(omega).
    """
    omega = np.asarray(omega, dtype=float).ravel()
    tau = np.asarray(tau, dtype=float).ravel()
    if not window > 1.0:
        raise ValueError(f"window must be > 1, got {window}")
    mask = omega <= window * omega.min() if omega.size else np.zeros(0, bool)
    fit = fit_buckling_times(omega[mask], tau[mask], relative=relative)
    for _ in range(max_iter):
        if not fit.omega_b > 0:
            break
        new = omega <= window * fit.omega_b
        if new.sum() < 3 or np.array_equal(new, mask):
            break
        mask = new
        fit = fit_buckling_times(omega[mask], tau[mask], relative=relative)
    left = int((~mask).sum())
    if left:
        fit = replace(fit, flags=fit.flags + (
            f"{left} run(s) above {window:g} omega_b left out of the Eq. S6 fit",))
    return fit, mask


# --------------------------------------------------------------------------------------------
# Choosing omega for the buckling_time protocol
# --------------------------------------------------------------------------------------------

def suggest_omegas(omega_estimate: float, n: int = 6, span: tuple[float, float] = (1.02, 1.3)):
    """omega values [rad/s] for the buckling_time protocol, shape (n,), increasing.

    omega_k = omega_estimate * (1 + g_k) with g_k log-spaced from span[0] - 1 to span[1] - 1,
    i.e. omega - omega_estimate is geometric, so that by Eq. S6 tau spans
    (span[1] - 1)/(span[0] - 1) (15x with the default) and the fit constrains both omega_b (the
    slow runs near threshold) and C_tau (the fast ones).
    """
    if not (omega_estimate > 0 and math.isfinite(omega_estimate)):
        raise ValueError(f"omega_estimate must be finite and > 0, got {omega_estimate}")
    lo, hi = span
    if not (1.0 < lo < hi):
        raise ValueError(f"span must satisfy 1 < span[0] < span[1], got {span}")
    if n < 3:
        raise ValueError(f"need n >= 3 omega values for the fit of Eq. S6, got {n}")
    return omega_estimate * (1.0 + np.geomspace(lo - 1.0, hi - 1.0, n))


@dataclass(frozen=True)
class BucklingBracket:
    """What a set of runs says about omega_b [rad/s].

    lower/upper: bounds on omega_b (None when the runs give none); estimate: the best single
    value for the next `suggest_omegas` call; consistent: lower <= upper; note: how it was made.
    """

    lower: float | None
    upper: float | None
    estimate: float | None
    consistent: bool
    note: str


def refine_buckling_estimate(omega, buckled, t_max, tau=None, C_tau: float | None = None,
                             grow: float = 1.25) -> BucklingBracket:
    """Bracket omega_b from runs that did or did not buckle within their duration.

    omega: shape (n,) [rad/s]; buckled: shape (n,) bool; t_max: run duration(s) [s], scalar or
    (n,); tau: buckling times of the buckled runs [s] (NaN/None elsewhere), optional;
    C_tau: a known Eq. S6 constant [rad], optional.

    By Eq. S6 a run at omega buckles iff omega > omega_b and C_tau/(omega - omega_b) <= t_max.
    Hence a buckled run gives omega_b < omega (upper bound); an unbuckled one gives
    omega_b >= omega - C_tau / t_max (lower bound; omega itself when C_tau is unknown, which
    assumes t_max >> tau; C_tau is taken from two buckled runs when it is not given).
    The estimate is, in order of preference: Eq. S6 solved through two buckled runs
    (omega_b = (w1 t1 - w2 t2)/(t1 - t2)), the median of omega - C_tau/tau, the middle of the
    bracket, upper/grow or lower*grow; it is clipped into the bracket. lower > upper is
    reported as inconsistent (consistent=False).
    """
    omega = np.asarray(omega, dtype=float).ravel()
    buckled = np.asarray(buckled, dtype=bool).ravel()
    t_max = np.broadcast_to(np.asarray(t_max, dtype=float), omega.shape)
    if buckled.shape != omega.shape:
        raise ValueError("omega and buckled differ in length")
    if omega.size == 0:
        raise ValueError("no runs to bracket omega_b")
    tau_arr = (np.full(omega.shape, np.nan) if tau is None
               else np.array([np.nan if v is None else v for v in np.ravel(tau)], dtype=float))

    have_tau = buckled & np.isfinite(tau_arr) & (tau_arr > 0)
    notes = []
    est = None
    if have_tau.sum() >= 2:
        w, t = omega[have_tau], tau_arr[have_tau]
        i, j = int(np.argmin(w)), int(np.argmax(w))
        if t[i] > t[j]:
            est = float((w[i] * t[i] - w[j] * t[j]) / (t[i] - t[j]))
            notes.append("Eq. S6 through the two extreme buckled runs")
            if C_tau is None:
                C_tau = float(t[i] * (w[i] - est))
                notes.append(f"C_tau = {C_tau:.4g} from the same runs")
    if est is None and C_tau is not None and have_tau.any():
        est = float(np.median(omega[have_tau] - C_tau / tau_arr[have_tau]))
        notes.append("median of omega - C_tau/tau")

    upper = float(omega[buckled].min()) if buckled.any() else None
    if (~buckled).any():
        slack = 0.0 if C_tau is None else C_tau / t_max[~buckled]
        lower = float(np.max(omega[~buckled] - slack))
        if C_tau is None:
            notes.append("lower bound assumes t_max >> tau (C_tau unknown)")
    else:
        lower = None
    consistent = lower is None or upper is None or lower <= upper

    if est is None:
        if lower is not None and upper is not None:
            est = 0.5 * (lower + upper)
            notes.append("middle of the bracket")
        elif upper is not None:
            est = upper / grow
            notes.append(f"no unbuckled run: upper/{grow}")
        elif lower is not None:
            est = lower * grow
            notes.append(f"no buckled run: lower*{grow}")
    if est is not None and consistent:
        if upper is not None:
            est = min(est, upper)
        if lower is not None:
            est = max(est, lower)
    if not consistent:
        notes.append("inconsistent: the unbuckled runs' lower bound exceeds the slowest "
                     "buckled omega")
    return BucklingBracket(lower=lower, upper=upper, estimate=est, consistent=consistent,
                           note="; ".join(notes))


# --------------------------------------------------------------------------------------------
# Ramp protocol (Sec. S4)
# --------------------------------------------------------------------------------------------

def ramp_buckling_velocity(omega, h_bar, fraction: float = 0.9, plateau: float | None = None,
                           sustained: bool = True) -> float | None:
    """omega_b [rad/s] from a slow ramp: where h_bar falls sharply (Sec. S4).

    omega: clamp angular velocity at each sample, shape (n,) [rad/s], non-decreasing;
    h_bar: normalized suspended height, shape (n,).

    "Sharply" is made concrete as: the first omega at which h_bar drops below
    `fraction` x plateau, where the plateau is the running maximum of h_bar up to that sample
    (the unbuckled rod extends slowly to h_bar ~ 1.05 before buckling, Fig. 5a) unless a fixed
    `plateau` is given. With fraction 0.9 the level (~0.95) lies between the plateau and the
    buckled h_bar ~ 0.5. With `sustained` the drop must last: h_bar must stay below that level
    for the rest of the record (a ramp never unbuckles), so a short dip does not count.
    The crossing is linearly interpolated between the samples on either side.
    Returns None if h_bar never drops. Note the result lags the quasi-static omega_b by about
    `ramp_lag(rate, C_tau)`.
    """
    w = np.asarray(omega, dtype=float)
    h = np.asarray(h_bar, dtype=float)
    if w.shape != h.shape or w.ndim != 1:
        raise ValueError(f"omega and h_bar must be 1-D of equal length, got {w.shape}, {h.shape}")
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction must be in (0, 1), got {fraction}")
    ok = np.isfinite(w) & np.isfinite(h)
    w, h = w[ok], h[ok]
    if w.size < 2:
        return None
    if np.any(np.diff(w) < 0):
        raise ValueError("omega must be non-decreasing along a ramp")
    ref = np.maximum.accumulate(h) if plateau is None else np.full_like(h, plateau)
    level = fraction * ref
    below = h < level
    if sustained:
        # below_after[k]: h stays below level[k] at every sample from k to the end.
        suffix_max = np.maximum.accumulate(h[::-1])[::-1]
        below = below & (suffix_max < level)
    idx = np.flatnonzero(below[1:]) + 1
    if idx.size == 0:
        return None
    k = int(idx[0])
    lv = level[k]
    h0, h1 = h[k - 1], h[k]
    if h0 <= lv:  # the previous sample was already below (non-sustained dip): no bracket
        return float(w[k])
    return float(w[k - 1] + (h0 - lv) / (h0 - h1) * (w[k] - w[k - 1]))


def ramp_lag(rate: float, C_tau: float) -> float:
    """Delay of the ramp threshold behind omega_b [rad/s]: sqrt(2 C_tau rate).

    Eq. S6 says a perturbation needs an accumulated excess rotation integral of
    (omega - omega_b) dt = C_tau [rad] to reach h_bar = 0.9 (constant omega gives
    tau = C_tau/(omega - omega_b)). On a ramp omega = omega_b + rate t past the threshold this
    happens when rate t^2 / 2 = C_tau, i.e. at omega - omega_b = sqrt(2 C_tau rate).
    rate [rad/s^2], C_tau [rad]. An estimate: it ignores the decay below omega_b.
    """
    if rate < 0 or C_tau < 0:
        raise ValueError("rate and C_tau must be >= 0")
    return math.sqrt(2.0 * C_tau * rate)


# --------------------------------------------------------------------------------------------
# Maximum propulsive force (Fig. 5b stars)
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MaxForce:
    """F_M [N] with its standard deviation sigma [N] (NaN when unknown), the omega [rad/s] it
    refers to, the method ('last_below' | 'extrapolate') and the number of runs used."""

    value: float
    sigma: float
    omega: float
    method: str
    n_used: int


def max_propulsive_force(omega, f_p_mean, omega_b: float, method: str = "last_below",
                         f_p_sigma=None, n_extrapolate: int = 3) -> MaxForce | None:
    """Maximum propulsive force F_M [N] just before buckling (Fig. 5b stars, Eq. 25).

    omega: omega of steady (unbuckled) runs, shape (n,) [rad/s]; f_p_mean: their steady mean
    F_p, shape (n,) [N]; omega_b: buckling velocity [rad/s]; f_p_sigma: optional standard
    deviation of each F_p, shape (n,) [N].

    method 'last_below' (default, the paper's stars): the steady F_p at the largest omega
    strictly below omega_b. It underestimates the force at omega_b by about
    dF_p/domega x (omega_b - omega), so it depends on the omega grid.
    method 'extrapolate': a straight line through the `n_extrapolate` largest omega below
    omega_b, evaluated at omega_b (grid independent to first order); sigma from the line's
    covariance (and f_p_sigma if given, as weights).
    Returns None when no omega lies below omega_b.
    """
    w = np.asarray(omega, dtype=float).ravel()
    f = np.asarray(f_p_mean, dtype=float).ravel()
    if w.shape != f.shape:
        raise ValueError(f"omega and f_p_mean differ in length: {w.size} vs {f.size}")
    s = (np.full(w.shape, np.nan) if f_p_sigma is None
         else np.broadcast_to(np.asarray(f_p_sigma, dtype=float), w.shape))
    ok = np.isfinite(w) & np.isfinite(f) & (w < omega_b)
    if not ok.any():
        return None
    order = np.flatnonzero(ok)[np.argsort(w[ok])]
    if method == "last_below":
        k = int(order[-1])
        return MaxForce(value=float(f[k]), sigma=float(s[k]), omega=float(w[k]),
                        method=method, n_used=1)
    if method == "extrapolate":
        if n_extrapolate < 2:
            raise ValueError("n_extrapolate must be >= 2")
        sel = order[-n_extrapolate:]
        if np.unique(w[sel]).size < 2:
            return None
        X = np.column_stack((np.ones(sel.size), w[sel] - omega_b))
        weights = np.ones(sel.size)
        have_sigma = np.all(np.isfinite(s[sel]) & (s[sel] > 0))
        if have_sigma:
            weights = 1.0 / s[sel]
        Xw, yw = X * weights[:, None], f[sel] * weights
        coef, *_ = np.linalg.lstsq(Xw, yw, rcond=None)
        cov = np.linalg.inv(Xw.T @ Xw)
        dof = sel.size - 2
        if have_sigma:
            sigma = math.sqrt(cov[0, 0])
        elif dof > 0:
            r = yw - Xw @ coef
            sigma = math.sqrt(cov[0, 0] * float(r @ r) / dof)
        else:
            sigma = float("nan")
        return MaxForce(value=float(coef[0]), sigma=float(sigma), omega=float(omega_b),
                        method=method, n_used=int(sel.size))
    raise ValueError(f"unknown method {method!r}: use 'last_below' or 'extrapolate'")


def fit_ci_coverage(omegas, omega_b: float, C_tau: float, noise, trials: int = 400,
                    seed: int = 11, **fit_kw) -> tuple[float, float]:
    """Monte-Carlo calibration of the 95 % intervals of `fit_buckling_times`.

    Buckling times tau = C_tau/(omega - omega_b) at `omegas` (n,) [rad/s] are perturbed by
    `noise(rng, tau) -> tau'` in `trials` seeded repetitions; returns the fractions of fits
    whose omega_b and C_tau intervals contain the truth (0.95 for calibrated intervals).
    """
    rng = np.random.default_rng(seed)
    w = np.asarray(omegas, dtype=float)
    tau0 = C_tau / (w - omega_b)
    hit_w = hit_c = 0
    for _ in range(trials):
        fit = fit_buckling_times(w, noise(rng, tau0), **fit_kw)
        hit_w += abs(fit.omega_b - omega_b) <= fit.omega_b_ci95
        hit_c += abs(fit.C_tau - C_tau) <= fit.C_tau_ci95
    return hit_w / trials, hit_c / trials
