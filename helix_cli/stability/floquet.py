"""Periodic orbit (Newton-Krylov shooting) and leading Floquet multipliers (Arnoldi) of a
PeriodMap, with the implicit stepper as the time-stepper (Tuckerman & Barkley, "Bifurcation
analysis for timesteppers", in Numerical Methods for Bifurcation Problems, Springer 2000).

Linearized period map: products J d by forward finite differences of P on the orbit z*,
    J d ~ (P(z* + eps s d_hat) - P(z*)) / (eps s) * |d|,   d_hat = d / |d|_2,  s = sqrt(n),
i.e. the perturbation has RMS size eps per component in the scaled units of the state
(fractions of the rod length l, radians, and their rates times T; periodmap.py). Step-size rule:
eps = sqrt(eta) with eta the relative accuracy of one evaluation of P (the round-off of the
steps' Newton residual, ~3e-12 at N = 100: spec.PERIOD_MAP_NEWTON_TOL), which balances the
O(eps) truncation against the O(eta / eps) noise: eps = 1e-6 by default. `central=True` uses
central differences (O(eps^2) truncation, two evaluations per product).
tests/test_stability_twirl.py checks that eps = 1e-5 and 1e-7 give the same leading multiplier.

With a tangent.TangentPeriodMap (spec_period_map's default) the products are instead the map's
`jvp` (perturbed trajectories replaying the recorded base steps: tangent.py; eps = 1e-7 by
the same rule, its noise being ~1e-13), the shooting is Newton with GMRES on those products
(`_refine_tangent`), and `analyse` can continue from a neighbouring omega's orbit
(`warm_start`). `products='fd'` keeps the finite differences of the full map.

The multipliers are the eigenvalues of J of largest modulus (scipy.sparse.linalg.eigs, ARPACK's
implicitly restarted Arnoldi, on a LinearOperator); the growth rate of the orbit is
sigma = ln |mu_max| / (m T) [1/s] (m T: the time the map spans).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import NoConvergence, newton_krylov
from scipy.sparse.linalg import LinearOperator, eigs

from helix_cli.simulation import SimulationError

DEFAULT_EPS = 1e-6
TANGENT_EPS = 1e-7          # tangent.py: the pinned products' noise is ~1e-13 (step rule sqrt)
PRODUCTS = ("auto", "fd", "tangent")


def _use_tangent(pmap, products: str) -> bool:
    """Whether the products go through pmap.jvp (tangent.TangentPeriodMap)."""
    if products not in PRODUCTS:
        raise ValueError(f"products must be one of {PRODUCTS}, got {products!r}")
    has = hasattr(pmap, "jvp")
    if products == "tangent" and not has:
        raise ValueError("products='tangent' needs a TangentPeriodMap (stability/tangent.py)")
    return has and products != "fd"


@dataclass(frozen=True)
class Orbit:
    """A refined fixed point z of P: residual max |P(z) - z| (scaled units), the number of
    evaluations of P spent on it, and whether the shooting converged to `tol`."""

    z: np.ndarray
    image: np.ndarray
    residual: float
    evaluations: int
    converged: bool
    products: int = 0            # Jacobian products (tangent shooting; 0 for newton_krylov)
    krylov: "Krylov | None" = None   # the last shooting solve's Arnoldi relation (tangent)


@dataclass(frozen=True)
class Krylov:
    """The Arnoldi relation J V_m = V_m+1 H of the period map's Jacobian J built by one GMRES
    solve (`gmres_arnoldi`): basis (n, m + 1) with orthonormal columns, hessenberg (m + 1, m),
    at the state z where the products were taken."""

    basis: np.ndarray
    hessenberg: np.ndarray
    z: np.ndarray

    @property
    def size(self) -> int:
        return self.hessenberg.shape[1]


@dataclass(frozen=True)
class Multipliers:
    """Leading Floquet multipliers (complex, by decreasing modulus), their modes (columns,
    scaled state units), the products J d spent, and the span m T [s] of the map."""

    values: np.ndarray
    modes: np.ndarray
    products: int
    span: float
    eps: float
    method: str = "arnoldi"      # 'arnoldi' (ARPACK) or 'ritz' (the shooting's Krylov space)
    residual: float = float("nan")   # ritz: |J x - mu x| / (|mu| |x|) of the leading pair

    @property
    def leading(self) -> complex:
        return complex(self.values[0])

    @property
    def growth_rate(self) -> float:
        """sigma = ln |mu_max| / (m T) [1/s]."""
        return float(np.log(abs(self.values[0])) / self.span)

    @property
    def exponents(self) -> np.ndarray:
        """Floquet exponents ln(mu) / (m T) [1/s] (imaginary part modulo 2 pi / (m T))."""
        return np.log(self.values.astype(complex)) / self.span


def refine_orbit(pmap, z0: np.ndarray, tol: float = 1e-9, max_newton: int = 12,
                 eps: float | None = None, products: str = "auto",
                 sigma_rtol: float | None = None) -> Orbit:
    """Newton-Krylov shooting on F(z) = P(z) - z = 0 from z0.

    products 'fd' (or a plain PeriodMap): scipy.optimize.newton_krylov, LGMRES inner solves,
    Jacobian products by finite differences of relative step eps (default DEFAULT_EPS);
    'tangent'/'auto' with a TangentPeriodMap: Newton with GMRES on (J - I) dz = -F using the
    map's pinned products (`_refine_tangent`, step eps default TANGENT_EPS).
    tol: max |F| in scaled state units. Returns the best point found; `converged` False if the
    shooting stopped above tol (e.g. an orbit so weakly stable that GMRES stalls).
    sigma_rtol (tangent shooting only): stop already at `relative_orbit_tolerance(tol,
    sigma_rtol, theta)`, theta the leading Ritz value of the last shooting solve (an orbit
    whose growth rate is needed only to a fraction sigma_rtol of itself)."""
    if _use_tangent(pmap, products):
        return _refine_tangent(pmap, z0, tol, max_newton, TANGENT_EPS if eps is None else eps,
                               sigma_rtol)
    eps = DEFAULT_EPS if eps is None else eps
    start = pmap.evaluations
    image0 = pmap(z0)
    res0 = float(np.max(np.abs(image0 - z0)))
    if res0 < tol:
        return Orbit(z0, image0, res0, pmap.evaluations - start, True)
    converged = True

    def residual(z: np.ndarray) -> np.ndarray:
        try:
            return pmap(z) - z
        except (ValueError, SimulationError):   # a trial state through the wall: reject it
            return np.full(z.size, 1e3)
    try:
        z = newton_krylov(residual, z0 + 0.0 * image0, f_tol=tol,
                          maxiter=max_newton, method="lgmres", rdiff=eps,
                          inner_maxiter=40, verbose=False)
    except NoConvergence as exc:
        z = np.asarray(exc.args[0])
        converged = False
    except ValueError:           # "Jacobian inversion yielded zero vector": the inner solve
        z, converged = z0, False  # broke down (seen at D_bar = 0.12 below omega_bar = 150)
    image = pmap(z)
    res = float(np.max(np.abs(image - z)))
    if res > res0:                                      # keep the better of the two
        z, image, res = z0, image0, res0
    return Orbit(np.asarray(z), image, res, pmap.evaluations - start,
                 converged and res < 10 * tol)


def forcing_term(norm: float, previous: float | None, tol: float, n: int) -> float:
    """GMRES relative tolerance of an inexact Newton step at residual 2-norm `norm` (previous:
    the last step's): Eisenstat & Walker's choice 2, 0.9 (|F_k| / |F_k-1|)^2, capped at 1e-3
    (the first step: 1e-3), but no tighter than what brings |F| to tol / 10 (max-norm tol,
    i.e. 2-norm ~ tol sqrt(n)), floored at 1e-10. Solving the linear model more accurately
    than the Newton step's own O(|dz|^2) error buys nothing: at fig7's point (D_bar = 0.273,
    omega_bar = 380) the old fixed 1e-6 spent 72 products and this 30, to the same orbit
    (residual 2.5e-11) and the same multipliers."""
    eta = 1e-3 if previous is None else min(1e-3, 0.9 * (norm / previous) ** 2)
    return max(eta, min(1e-3, 0.1 * tol * np.sqrt(n) / norm), 1e-10)


def gmres_arnoldi(jmul, b: np.ndarray, rtol: float, max_size: int = 120
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """GMRES for (J - I) x = b from x = 0, without restarts, keeping its Krylov space:
    (x, basis, hessenberg) with J basis[:, :m] = basis @ hessenberg (Arnoldi, modified
    Gram-Schmidt with one re-orthogonalization). jmul(v) = J v. Stops when the residual is
    below rtol |b|, at max_size products, or at a breakdown (an invariant subspace: then the
    solve is exact in it). Raises FloatingPointError when a product is not finite."""
    n = b.size
    beta = float(np.linalg.norm(b))
    basis = np.zeros((n, max_size + 1))
    hess = np.zeros((max_size + 1, max_size))
    basis[:, 0] = b / beta
    m, y = 0, np.zeros(0)
    for j in range(max_size):
        w = np.asarray(jmul(basis[:, j]), dtype=float)
        if not np.all(np.isfinite(w)):
            raise FloatingPointError("a Jacobian product of the period map is not finite")
        for _ in range(2):
            h = basis[:, :j + 1].T @ w
            w -= basis[:, :j + 1] @ h
            hess[:j + 1, j] += h
        hess[j + 1, j] = np.linalg.norm(w)
        m = j + 1
        shifted = hess[:m + 1, :m] - np.eye(m + 1, m)           # the Hessenberg of J - I
        rhs = np.zeros(m + 1)
        rhs[0] = beta
        y = np.linalg.lstsq(shifted, rhs, rcond=None)[0]
        resid = float(np.linalg.norm(shifted @ y - rhs))
        if hess[j + 1, j] <= 1e-14 * beta:
            break
        basis[:, j + 1] = w / hess[j + 1, j]
        if resid <= rtol * beta:
            break
    return basis[:, :m] @ y, basis[:, :m + 1], hess[:m + 1, :m]


MU_PER_ORBIT_RESIDUAL = 10.0   # |delta mu| <= this * orbit residual (measured 0.4-3.4; below)


def relative_orbit_tolerance(tol: float, sigma_rtol: float | None, mu: complex | None) -> float:
    """The shooting tolerance for a growth rate sigma = ln |mu| / T needed only to the
    fraction sigma_rtol of itself (half of it for the orbit error, half for the Ritz residual):
    max(tol, (sigma_rtol / 2) |mu| |ln |mu|| / MU_PER_ORBIT_RESIDUAL), since an orbit residual
    r moves |mu| by |delta mu| <= MU_PER_ORBIT_RESIDUAL r and sigma by |delta mu| / (|mu| T).
    At fig7's D_bar = 0.273 point an orbit left at r = 4.2e-4, 1.6e-4 and 4.4e-5 (omega_bar
    316.7, 383.3, 339.2) had |delta mu| = 0.46 r, 3.4 r and 0.40 r against the orbit to 5e-7
    (session 8). tol where sigma_rtol or mu is None, or |mu| is 1 (the threshold itself)."""
    if not sigma_rtol or mu is None or mu == 0:
        return tol
    m = abs(mu)
    return max(tol, 0.5 * sigma_rtol * m * abs(np.log(m)) / MU_PER_ORBIT_RESIDUAL)


def _leading_ritz(hess: np.ndarray) -> complex:
    """The Ritz value of largest modulus of an Arnoldi relation's square Hessenberg part."""
    m = hess.shape[1]
    theta = np.linalg.eigvals(hess[:m, :m])
    return complex(theta[int(np.argmax(np.abs(theta)))])


def _refine_tangent(pmap, z0: np.ndarray, tol: float, max_newton: int, eps: float,
                    sigma_rtol: float | None = None) -> Orbit:
    """Newton shooting with the tangent products: (J - I) dz = -(P(z) - z) by GMRES (relative
    tolerance `forcing_term`), full steps, halved while the residual grows or the trial state
    cannot be integrated (at most 4 halvings). With sigma_rtol, the tolerance after each
    solve is relative_orbit_tolerance(tol, sigma_rtol, its leading Ritz value)."""
    start, p0 = pmap.evaluations, pmap.products
    n = z0.size
    z = np.array(z0, dtype=float)
    image = pmap(z, record=True)
    res = float(np.max(np.abs(image - z)))
    best = (z, image, res)
    previous, krylov, goal = None, None, tol
    for _ in range(max_newton):
        if res < goal:
            break
        f = image - z
        norm = float(np.linalg.norm(f))
        rtol = forcing_term(norm, previous, tol, n)
        previous = norm
        try:
            dz, basis, hess = gmres_arnoldi(lambda d: pmap.jvp(d, eps), -f, rtol)
        except FloatingPointError:     # analyse then refines this omega by finite differences
            break
        krylov = Krylov(basis, hess, z.copy())
        if sigma_rtol and krylov.size > 0:
            goal = relative_orbit_tolerance(tol, sigma_rtol, _leading_ritz(hess))
        lam, improved = 1.0, False
        for _ in range(5):
            z_new = z + lam * dz
            try:
                image_new = pmap(z_new, record=True)
                res_new = float(np.max(np.abs(image_new - z_new)))
            except (ValueError, SimulationError):      # e.g. a trial state through the wall
                image_new, res_new = None, np.inf
            if res_new < res:
                improved = True
                break
            lam *= 0.5
        if not improved:
            break
        z, image, res = z_new, image_new, res_new
        best = (z, image, res)
    z, image, res = best
    if pmap.trajectory is None or not np.array_equal(pmap.trajectory.z, z):
        image = pmap(z, record=True)
    return Orbit(z, image, res, pmap.evaluations - start, res < 10 * goal,
                 pmap.products - p0, krylov)


RITZ_TOL = 1e-5
RITZ_MIN_SIZE = 6
RITZ_MAX_SIZE = 14


def ritz_start(mult: "Multipliers | None") -> np.ndarray | None:
    """Start vectors (n, <= 4) for `ritz_multipliers` from a neighbouring omega's multipliers:
    the real and imaginary parts of its leading mode and of its next mode that is not the
    leading one's conjugate (the competitor a crossing would bring to the front), or None
    without modes. At fig7's D_bar = 0.273 point, omega_bar = 364.1 (an orbit the interpolated
    start left converged, so without a shooting Krylov space), from the orbit at 364.4 these
    four reached the Ritz tolerance 1e-4 in 6 products, the leading pair alone in 8, ARPACK
    took 31 (session 8; |mu - mu_ARPACK| = 5.6e-5)."""
    modes = getattr(mult, "modes", None)
    if modes is None or np.size(modes) == 0:
        return None
    vals = np.asarray(mult.values, dtype=complex)
    modes = np.asarray(modes)
    cols = [0]
    lead = vals[0]
    for j in range(1, min(len(vals), modes.shape[1])):
        if abs(vals[j] - lead) > 1e-8 * abs(lead) and \
                abs(vals[j] - np.conj(lead)) > 1e-8 * abs(lead):
            cols.append(j)
            break
    out = []
    for j in cols:
        x = modes[:, j]
        out += [x.real, x.imag] if np.any(x.imag != 0.0) else [x.real]
    return np.column_stack(out)


def ritz_multipliers(pmap, orbit: Orbit, k: int = 4, tol: float = RITZ_TOL,
                     eps: float | None = None, start: np.ndarray | None = None,
                     sigma_rtol: float | None = None) -> Multipliers | None:
    """The leading multipliers from the Krylov space of the orbit's last shooting solve
    (Orbit.krylov, built at a state within the last Newton update of the orbit), refined at
    the orbit. The Ritz pair (theta, x) of largest modulus of that space (x = V_m y with
    H_m y = theta y) starts a search space S = span(Re x, Im x) at the orbit; Rayleigh-Ritz
    in S (the eigenpairs of S^T J S), and while the leading pair's residual
    |J x - theta x| / (|theta| |x|) is above tol, S grows by that residual's real and
    imaginary parts (two products each time; a Davidson step without preconditioner, i.e.
    the block Krylov space of the start). The residual bounds the multiplier's error for a
    well-conditioned eigenvalue (sigma off by <= tol / T). None (fall back to ARPACK) when
    the orbit has no Krylov space of at least RITZ_MIN_SIZE products, S reaches
    RITZ_MAX_SIZE, or a Ritz value of the shooting's space that S does not hold has a larger
    modulus. values: the checked pair (or real multiplier) first, then the shooting space's
    other Ritz values by modulus (estimates, not checked); modes: the Ritz vectors.

    start (n, j): when the orbit has no usable Krylov space (the shooting took no step, or
    too few products; e.g. a start interpolated between two neighbouring orbits that is
    already within tolerance), S starts from these vectors instead (`ritz_start`: a
    neighbour's leading mode and its competitor), and the other values are S's own Ritz
    values; None: fall back to ARPACK there. sigma_rtol: the residual asked is at most
    max(tol, (sigma_rtol / 2) |ln |mu||) (sigma = ln |mu| / T to half that fraction of
    itself; relative_orbit_tolerance has the other half)."""
    kr = orbit.krylov
    usable = kr is not None and kr.size >= RITZ_MIN_SIZE
    if not usable and start is None:
        return None
    eps = TANGENT_EPS if eps is None else eps
    if usable:
        m = kr.size
        theta, y = np.linalg.eig(kr.hessenberg[:m, :m])
        order = np.argsort(-np.abs(theta))
        theta, y = theta[order], y[:, order]
        x0 = kr.basis[:, :m] @ y[:, 0]
        new = [x0.real, x0.imag] if abs(theta[0].imag) > 0.0 else [x0.real]
    else:
        m, theta = 0, np.zeros(0, dtype=complex)
        new = [v / n for v in np.asarray(start, dtype=float).T
               if (n := float(np.linalg.norm(v))) > 0.0]
    pmap.ensure_trajectory(orbit.z)
    p0 = pmap.products
    space = np.zeros((orbit.z.size, 0))
    images = np.zeros((orbit.z.size, 0))
    mu, resid = 0j, np.inf
    while True:
        for v in new:
            for _ in range(2):
                v = v - space @ (space.T @ v)
            norm = float(np.linalg.norm(v))
            if norm <= 1e-10:
                continue
            space = np.column_stack([space, v / norm])
            images = np.column_stack([images, pmap.jvp(space[:, -1], eps)])
        if space.shape[1] == 0:
            return None
        vals, vecs = np.linalg.eig(space.T @ images)
        lead = int(np.argmax(np.abs(vals)))
        mu = complex(vals[lead])
        x = space @ vecs[:, lead]
        r = images @ vecs[:, lead] - mu * x
        resid = float(np.linalg.norm(r) / (abs(mu) * np.linalg.norm(x)))
        goal = tol if not sigma_rtol else max(tol, 0.5 * sigma_rtol * abs(np.log(abs(mu))))
        if resid <= goal or space.shape[1] + 2 > RITZ_MAX_SIZE:
            break
        new = [r.real, r.imag] if abs(mu.imag) > 0.0 else [r.real]
    if not resid <= goal:
        return None
    x = x / np.linalg.norm(x)
    if abs(mu.imag) > 0.0:
        vals_out, modes = [mu, np.conj(mu)], [x, np.conj(x)]
    else:
        vals_out, modes = [complex(mu.real)], [x.real + 0j]
    if not usable:                               # S's other Ritz values (estimates)
        for i in np.argsort(-np.abs(vals)):
            if len(vals_out) >= k:
                break
            if min(abs(vals[i] - v) for v in vals_out) < 1e-8 * abs(mu):
                continue
            v = space @ vecs[:, i]
            vals_out.append(complex(vals[i]))
            modes.append(v / np.linalg.norm(v))
    for i in range(1, m):
        if len(vals_out) >= k:
            break
        if abs(theta[i] - theta[0]) < 1e-8 * abs(theta[0]) or \
                abs(theta[i] - np.conj(theta[0])) < 1e-8 * abs(theta[0]):
            continue
        if abs(theta[i]) > abs(mu) * (1.0 + tol):
            return None                          # the shooting saw a larger one S does not hold
        v = kr.basis[:, :m] @ y[:, i]
        vals_out.append(complex(theta[i]))
        modes.append(v / np.linalg.norm(v))
    return Multipliers(np.array(vals_out), np.column_stack(modes), pmap.products - p0,
                       pmap.period * pmap.periods, eps, "ritz", resid)


def leading_multipliers(pmap, orbit: Orbit, k: int = 6, ncv: int | None = None,
                        eps: float | None = None, central: bool = False, tol: float = 1e-7,
                        seed: int = 0, products: str = "auto") -> Multipliers:
    """The k Floquet multipliers of largest modulus at the orbit (module doc for the products).

    ncv: Arnoldi basis size (default max(2k + 1, 30)); tol: ARPACK's relative tolerance.
    products: 'fd' (differences of the full map, step eps default DEFAULT_EPS, `central`),
    'tangent' or 'auto' with a TangentPeriodMap (its pinned products, eps default
    TANGENT_EPS; `central` ignored). Multipliers.products counts the products either way."""
    z, base = orbit.z, orbit.image
    n = z.size
    ncv = max(2 * k + 1, 30) if ncv is None else ncv
    v0 = np.random.default_rng(seed).standard_normal(n)
    if _use_tangent(pmap, products):
        eps = TANGENT_EPS if eps is None else eps
        pmap.ensure_trajectory(z)
        p0 = pmap.products
        op = LinearOperator((n, n), matvec=lambda d: pmap.jvp(d, eps), dtype=float)
        vals, vecs = eigs(op, k=k, which="LM", ncv=min(ncv, n - 1), tol=tol, v0=v0,
                          maxiter=50 * n)
        order = np.argsort(-np.abs(vals))
        return Multipliers(vals[order], vecs[:, order], pmap.products - p0,
                           pmap.period * pmap.periods, eps)
    eps = DEFAULT_EPS if eps is None else eps
    scale = eps * np.sqrt(n)
    start = pmap.evaluations

    def product(d: np.ndarray) -> np.ndarray:
        d = np.asarray(d, dtype=float).ravel()
        norm = float(np.linalg.norm(d))
        if norm == 0.0:
            return np.zeros(n)
        step = scale / norm
        if central:
            return (pmap(z + step * d) - pmap(z - step * d)) / (2.0 * step)
        return (pmap(z + step * d) - base) / step

    op = LinearOperator((n, n), matvec=product, dtype=float)
    vals, vecs = eigs(op, k=k, which="LM", ncv=min(ncv, n - 1), tol=tol, v0=v0,
                      maxiter=50 * n)
    order = np.argsort(-np.abs(vals))
    return Multipliers(vals[order], vecs[:, order], pmap.evaluations - start,
                       pmap.period * pmap.periods, eps)


@dataclass
class StabilityPoint:
    """One evaluated omega: the growth rate sigma [1/s], the multipliers, the orbit residual,
    and the work (period-map evaluations in the transient, the shooting and Arnoldi; with the
    tangent products also the products spent on the shooting). `seed`: the orbit's lab state
    at clamp phase 0 (q, v, FrameState copies, omega), from which a neighbouring omega starts
    (`warm_start`); None when not kept (e.g. a point read back from a database)."""

    omega: float
    multipliers: Multipliers
    orbit: Orbit
    transient_periods: int
    evaluations: dict = field(default_factory=dict)
    seed: tuple | None = None
    seconds: float = float("nan")

    @property
    def growth_rate(self) -> float:
        return self.multipliers.growth_rate


def warm_start(pmap, seed: tuple) -> None:
    """Put a neighbouring omega's orbit state on the map's rod: positions, angles and frames
    as they are, velocities scaled by omega / omega_seed (a state turning with the clamp has
    rates proportional to omega); the map's chart becomes that state."""
    q, v, frames, omega = seed
    rod = pmap.rod
    rod.frames = frames.copy()
    rod.set_state(q.copy(), v * (pmap.omega / omega))
    pmap.stepper._history = []
    pmap.t = 0.0
    pmap._set_chart()


def interpolated_start(pmap, seed_a: tuple, seed_b: tuple) -> None:
    """Put on the map's rod the orbit state interpolated linearly in omega between two
    neighbouring omegas' orbits (their seeds, StabilityPoint.seed) at the map's omega: z_a
    and z_b in the chart of seed_a (z's velocity block, v T / l, is the same for a state
    turning with the clamp at any omega), z = z_a + s (z_b - z_a), s = (omega - omega_a) /
    (omega_b - omega_a). At fig7's D_bar = 0.273 point, between the orbits at omega_bar =
    316.7 and 383.3, it saves one Newton step of the shooting at omega_bar = 345 and 360
    against starting from the nearer orbit (11.7 -> 8.2 s and 9.8 -> 7.3 s; sigma_bar equal
    to 4e-3, within the orbit tolerance; session 7)."""
    warm_start(pmap, seed_a)
    z_a = pmap.state()
    q, v, frames, omega_b = seed_b
    rod = pmap.rod
    rod.frames = frames.copy()
    rod.set_state(q.copy(), v * (pmap.omega / omega_b))
    z_b = pmap.state()
    s = (pmap.omega - seed_a[3]) / (omega_b - seed_a[3])
    pmap.load(z_a + s * (z_b - z_a))


def _multipliers(pmap, orbit: Orbit, ritz: bool, products: str, k: int, eps, ncv,
                 arnoldi_tol: float, ritz_tol: float, guess, sigma_rtol) -> tuple:
    """(Multipliers, products spent on a Ritz check that failed): the Ritz check where the
    products are the tangent ones, else (or when it fails) ARPACK."""
    mult, spent = None, 0
    if ritz and _use_tangent(pmap, products):
        p0 = pmap.products
        mult = ritz_multipliers(pmap, orbit, k=k, tol=ritz_tol, eps=eps, start=guess,
                                sigma_rtol=sigma_rtol)
        spent = pmap.products - p0 if mult is None else 0
    if mult is None:
        mult = leading_multipliers(pmap, orbit, k=k, eps=eps, ncv=ncv, products=products,
                                   tol=arnoldi_tol)
    return mult, spent


def analyse(pmap, transient_periods: int = 10, k: int = 6, eps: float | None = None,
            orbit_tol: float = 1e-9, ncv: int | None = None, products: str = "auto",
            arnoldi_tol: float = 1e-7, start: StabilityPoint | None = None,
            warm_periods: int = 2, ritz: bool = True, ritz_tol: float = RITZ_TOL,
            other: StabilityPoint | None = None, guess: np.ndarray | None = None,
            sigma_rtol: float | None = None) -> StabilityPoint:
    """Transient (integrate `transient_periods` periods from the rod's current state), then
    the shooting refinement and the leading multipliers at the orbit.

    start: a StabilityPoint of a nearby omega with a `seed`: the transient then starts from
    its orbit (warm_start) and lasts `warm_periods`; other: a second one on the other side of
    omega, the start then interpolated between the two orbits (interpolated_start). products, eps: refine_orbit /
    leading_multipliers; arnoldi_tol: ARPACK's tolerance. With products 'auto' on a
    TangentPeriodMap, an orbit the tangent shooting does not converge is refined again, and
    its multipliers taken, with finite differences of the full map (those maps are counted in
    evaluations['orbit'] and ['arnoldi']). guess: the Ritz check's start vectors for an orbit
    the shooting leaves without a Krylov space (ritz_multipliers' start; default
    `ritz_start` of start's multipliers). sigma_rtol: sigma is needed only to that fraction of
    itself (or to the absolute tolerances, whichever is looser): the shooting stops at
    relative_orbit_tolerance and the Ritz check at its relative residual (tangent products
    only); an orbit the final multiplier shows to be short of its tolerance is refined
    further and its multipliers taken again."""
    import time

    t0 = time.perf_counter()
    periods = transient_periods
    if start is not None and start.seed is not None:
        if other is not None and other.seed is not None and hasattr(pmap, "load"):
            interpolated_start(pmap, start.seed, other.seed)
        else:
            warm_start(pmap, start.seed)
        periods = warm_periods
    pmap.advance(periods)
    orbit = refine_orbit(pmap, pmap.state(), tol=orbit_tol, eps=eps, products=products,
                         sigma_rtol=sigma_rtol)
    if not orbit.converged and products == "auto" and _use_tangent(pmap, products):
        # the replayed-step products assume the perturbed steps follow the base steps' Newton
        # path; where the tangent shooting stalls (seen on very coarse steps, 6 per period),
        # the finite differences of the full map are the reference: redo this omega with them
        orbit = refine_orbit(pmap, orbit.z, tol=orbit_tol, products="fd")
        products, eps = "fd", None
    if guess is None and start is not None:
        guess = ritz_start(start.multipliers)
    relative = sigma_rtol if _use_tangent(pmap, products) else None
    mult, spent = _multipliers(pmap, orbit, ritz, products, k, eps, ncv, arnoldi_tol,
                               ritz_tol, guess, relative)
    if relative and orbit.residual >= orbit_tol and orbit.residual > \
            relative_orbit_tolerance(orbit_tol, relative, mult.values[0]):
        # the shooting's Ritz estimate promised a larger |ln |mu|| than the checked one
        before = orbit
        orbit = refine_orbit(pmap, orbit.z, tol=orbit_tol, eps=eps, products=products)
        orbit = dataclasses.replace(orbit, evaluations=orbit.evaluations + before.evaluations,
                                    products=orbit.products + before.products)
        spent += mult.products
        mult, more = _multipliers(pmap, orbit, ritz, products, k, eps, ncv, arnoldi_tol,
                                  ritz_tol, guess, relative)
        spent += more
    seed = None
    if hasattr(pmap, "load"):
        pmap.load(orbit.z)                           # the orbit's lab state at phase 0
        rod = pmap.rod
        seed = (rod.q.copy(), rod.v.copy(), rod.frames.copy(), pmap.omega)
    return StabilityPoint(pmap.omega, mult, orbit, periods,
                          {"orbit": orbit.evaluations, "arnoldi": mult.products + spent,
                           "orbit_products": orbit.products, "transient": periods},
                          seed, time.perf_counter() - t0)
