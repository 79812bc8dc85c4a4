"""The cheap end of the fast Floquet path: the shooting's inexact-Newton forcing term, the
leading multipliers from the shooting's Krylov space (floquet.ritz_multipliers) against
ARPACK on the same orbit, and the root search's bracketing (search.bracketed_root).

Tolerances. ritz_multipliers accepts a pair when |J x - mu x| / (|mu| |x|) <= RITZ_TOL = 1e-5;
for a well-conditioned multiplier the error is at most that residual (measured on fig7's
helix at N = 100: |mu_ritz - mu_arpack| 2e-7 ... 4.6e-6 at residuals 1.6e-6 ... 6.5e-6), so
the tests allow 2 RITZ_TOL against ARPACK at tol 1e-9."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from helix_cli.stability import search
from helix_cli.stability import floquet
from helix_cli.stability.floquet import (MU_PER_ORBIT_RESIDUAL, RITZ_TOL, Multipliers, analyse,
                                         forcing_term, gmres_arnoldi, leading_multipliers,
                                         refine_orbit, relative_orbit_tolerance,
                                         ritz_multipliers, ritz_start, warm_start)
from helix_cli.stability.twirl import twirl_period_map
from test_stability_tangent import _helix_map


def test_gmres_arnoldi_solves_and_keeps_an_arnoldi_relation():
    rng = np.random.default_rng(3)
    n = 60
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    j = q @ np.diag(np.r_[1.05, 0.9, 0.8, np.linspace(0.5, 0.01, n - 3)]) @ q.T
    b = rng.standard_normal(n)
    x, basis, hess = gmres_arnoldi(lambda v: j @ v, b, rtol=1e-10)
    assert np.linalg.norm((j - np.eye(n)) @ x - b) <= 1e-9 * np.linalg.norm(b), "GMRES residual"
    m = hess.shape[1]
    rel = np.linalg.norm(j @ basis[:, :m] - basis @ hess) / np.linalg.norm(hess)
    assert rel < 1e-12, f"Arnoldi relation J V_m = V_m+1 H off by {rel:.1e}"
    assert np.linalg.norm(basis.T @ basis - np.eye(m + 1)) < 1e-12, "basis not orthonormal"


def test_forcing_term():
    assert forcing_term(1e-1, None, 1e-9, 100) == 1e-3
    # quadratic convergence seen: Eisenstat-Walker 0.9 (1e-4 / 1e-2)^2 = 9e-5 ...
    assert forcing_term(1e-4, 1e-2, 1e-12, 100) == pytest.approx(9e-5)
    # ... but never tighter than what brings the residual to tol / 10
    assert forcing_term(1e-6, 1e-2, 1e-9, 100) == pytest.approx(1e-3)
    assert forcing_term(1e-6, 1e-3, 1e-9, 100) == pytest.approx(1e-3)


@pytest.mark.ci_variants("0.273")
@pytest.mark.parametrize("dbar", [None, 0.273])
def test_ritz_multipliers_match_arpack_on_the_helix(dbar):
    """fig7's helix at N = 30, omega_bar = 380 (no wall; the wall at D_bar = 0.273): the leading
    pair from the shooting's Krylov space equals ARPACK's on the same orbit, with fewer
    products. (At N <= 24 with the wall the orbit has a real multiplier ~1 and the tangent
    shooting stalls; analyse then redoes it with finite differences.)"""
    pm = _helix_map(30, 380.0, "linear", dbar)
    pm.advance(6)
    orbit = refine_orbit(pm, pm.state())
    assert orbit.converged and orbit.krylov is not None, (orbit.residual, orbit.krylov)
    ritz = ritz_multipliers(pm, orbit, k=4)
    assert ritz is not None, "the Ritz pair did not pass its residual check"
    ref = leading_multipliers(pm, orbit, k=4, ncv=20, tol=1e-9)
    err = abs(ritz.values[0] - ref.values[0])
    assert err < 2 * RITZ_TOL, f"leading multiplier ritz {ritz.values[0]} vs ARPACK {ref.values[0]}"
    assert abs(abs(ritz.values[1]) - abs(ref.values[1])) < 2 * RITZ_TOL, (ritz.values, ref.values)
    assert ritz.residual <= RITZ_TOL and ritz.method == "ritz"
    assert ritz.products < ref.products, f"ritz {ritz.products} products, ARPACK {ref.products}"
    mode = ritz.modes[:, 0]
    image = pm.jvp(mode.real) + 1j * pm.jvp(mode.imag)
    rel = np.linalg.norm(image - ritz.values[0] * mode) / abs(ritz.values[0])
    assert rel < 2 * RITZ_TOL, f"stored mode is no eigenvector: residual {rel:.1e}"


def test_ritz_falls_back_to_arpack_without_a_krylov_space():
    """The twirling rod's orbit refined by finite differences has no Krylov space: analyse
    takes ARPACK's multipliers (method 'arnoldi')."""
    pm = twirl_period_map(9.0, n_nodes=12, fast=True)
    pm.advance(8)
    orbit = refine_orbit(pm, pm.state(), products="fd")
    assert orbit.krylov is None and ritz_multipliers(pm, orbit) is None
    p = analyse(twirl_period_map(9.0, n_nodes=12, fast=True), transient_periods=8, k=4,
                ritz=False)
    assert p.multipliers.method == "arnoldi"


def test_ritz_start_takes_the_leading_mode_and_its_competitor():
    """ritz_start: the real and imaginary parts of the leading mode and of the next mode that
    is not its conjugate; a real mode gives one vector."""
    rng = np.random.default_rng(1)
    x = rng.standard_normal((20, 2)) @ np.array([1.0, 1j])
    y = rng.standard_normal(20) + 1j * rng.standard_normal(20)
    mult = Multipliers(np.array([0.9 + 0.2j, 0.9 - 0.2j, 0.5 + 0.1j, 0.3]),
                       np.column_stack([x, np.conj(x), y, np.ones(20)]), 0, 1.0, 1e-7)
    start = ritz_start(mult)
    assert start.shape == (20, 4), start.shape
    np.testing.assert_array_equal(start, np.column_stack([x.real, x.imag, y.real, y.imag]))
    real = Multipliers(np.array([1.1, 0.5 + 0.1j]), np.column_stack([x.real + 0j, y]),
                       0, 1.0, 1e-7)
    assert ritz_start(real).shape == (20, 3)
    assert ritz_start(None) is None


def test_ritz_from_a_neighbours_modes_matches_arpack_without_a_krylov_space():
    """An orbit without a shooting Krylov space (e.g. an interpolated start already within
    tolerance) gets its multipliers from the neighbouring omega's leading mode and competitor
    (`ritz_start`) by the same residual-checked Rayleigh-Ritz: fig7's helix at N = 30, the
    neighbour at omega_bar = 380, the orbit at 383; against ARPACK on that orbit, with fewer
    products. Without start vectors it still falls back (None)."""
    near = analyse(_helix_map(30, 380.0, "linear"), transient_periods=6, k=4)
    assert near.multipliers.method == "ritz", near.multipliers.method
    pm = _helix_map(30, 383.0, "linear")
    warm_start(pm, near.seed)
    pm.advance(2)
    orbit = refine_orbit(pm, pm.state())
    assert orbit.converged, orbit.residual
    bare = dataclasses.replace(orbit, krylov=None)
    assert ritz_multipliers(pm, bare, k=4) is None
    ritz = ritz_multipliers(pm, bare, k=4, start=ritz_start(near.multipliers))
    assert ritz is not None, "the Ritz pair from the neighbour's modes failed its check"
    ref = leading_multipliers(pm, orbit, k=4, ncv=20, tol=1e-9)
    err = min(abs(ritz.values[0] - ref.values[0]), abs(ritz.values[0] - np.conj(ref.values[0])))
    assert err < 2 * RITZ_TOL, f"leading multiplier ritz {ritz.values[0]} vs ARPACK {ref.values[0]}"
    assert ritz.residual <= RITZ_TOL and ritz.method == "ritz"
    assert ritz.products < ref.products, f"ritz {ritz.products} products, ARPACK {ref.products}"
    assert len(ritz.values) == 4 and abs(ritz.values[2]) <= abs(ritz.values[0]), ritz.values


def test_relative_orbit_tolerance():
    """sigma to a fraction of itself: half of it for the orbit error (|delta mu| <=
    MU_PER_ORBIT_RESIDUAL r); never below the absolute tolerance, which alone applies at
    |mu| = 1 (the threshold) or without a multiplier estimate."""
    mu = 1.05 * np.exp(0.3j)
    want = 0.5 * 0.1 * 1.05 * math.log(1.05) / MU_PER_ORBIT_RESIDUAL
    assert relative_orbit_tolerance(1e-6, 0.1, mu) == pytest.approx(want)
    assert relative_orbit_tolerance(1e-2, 0.1, mu) == 1e-2
    assert relative_orbit_tolerance(1e-6, 0.1, 1.0) == 1e-6
    assert relative_orbit_tolerance(1e-6, None, mu) == 1e-6
    assert relative_orbit_tolerance(1e-6, 0.1, None) == 1e-6


def test_relative_sigma_tolerance_keeps_sigma_to_its_fraction_for_fewer_products(monkeypatch):
    """fig7's helix at N = 30 far from its threshold (omega_bar = 450): with sigma_rtol = 0.1
    the shooting and the Ritz check stop earlier, sigma stays within 10 % of the tightly
    converged one, and the orbit meets the relaxed tolerance of its own final multiplier.
    A shooting that stopped on a too optimistic estimate (the Ritz value of its solves
    replaced by 0.1, sigma_rtol = 0.01: it stops after one solve, at a residual of ~3e-5 that
    the true multiplier, |mu| = 0.975, does not allow) is refined further by analyse until it
    meets that tolerance."""
    tight = dict(transient_periods=6, k=4, orbit_tol=1e-8, ritz_tol=1e-6)
    ref = analyse(_helix_map(30, 450.0, "linear"), **tight)
    rel = analyse(_helix_map(30, 450.0, "linear"), sigma_rtol=0.1, **tight)
    s_ref, s_rel = ref.growth_rate, rel.growth_rate
    assert abs(s_rel - s_ref) <= 0.1 * abs(s_ref), (s_rel, s_ref)
    work = [sum(p.evaluations[k] for k in ("orbit", "arnoldi", "orbit_products"))
            for p in (ref, rel)]
    assert work[1] < work[0], f"maps and products: relative {work[1]}, absolute {work[0]}"
    mu = rel.multipliers.values[0]
    assert rel.orbit.residual <= relative_orbit_tolerance(1e-8, 0.1, mu), rel.orbit.residual
    monkeypatch.setattr(floquet, "_leading_ritz", lambda hess: 0.1)
    calls, refine = [], floquet.refine_orbit

    def counted(*args, **kwargs):
        calls.append(kwargs.get("sigma_rtol"))
        return refine(*args, **kwargs)
    monkeypatch.setattr(floquet, "refine_orbit", counted)
    fooled = analyse(_helix_map(30, 450.0, "linear"), sigma_rtol=0.01, **tight)
    assert calls == [0.01, None], f"shootings (their sigma_rtol): {calls}"
    mu = fooled.multipliers.values[0]
    assert fooled.orbit.residual <= relative_orbit_tolerance(1e-8, 0.01, mu), \
        f"orbit residual {fooled.orbit.residual} above the tolerance of its multiplier {mu}"
    assert abs(fooled.growth_rate - s_ref) <= 0.01 * abs(s_ref), (fooled.growth_rate, s_ref)


def _count(f):
    pts = []

    def sigma(w):
        s = f(w)
        pts.append(SimpleNamespace(omega=w, growth_rate=s))
        return s
    return pts, sigma


@pytest.mark.parametrize("root, lo, hi", [(330.0, 250.0, 450.0), (361.0, 200.0, 600.0),
                                          (445.0, 250.0, 450.0), (255.0, 250.0, 450.0)])
def test_bracketed_root_meets_its_target_with_few_omegas(root, lo, hi):
    """A convex growth rate like the helix's (the fake of the runner tests): the final bracket
    holds the root, is at most 2 rtol omega wide, and costs at most 7 omegas (Brent from
    the ends took 9-10 here)."""
    f = lambda w: math.exp((w - 250.0) / 60.0) - math.exp((root - 250.0) / 60.0)  # noqa: E731
    pts, sigma = _count(f)
    est, a, b = search.bracketed_root(sigma, lo, hi, 1e-3)
    assert a <= root <= b and a <= est <= b, (a, root, b, est)
    assert b - a <= 2e-3 * root, f"final bracket [{a}, {b}] wider than 2 rtol omega"
    assert f(a) < 0.0 < f(b), "the bracket ends are not evaluated on either side"
    assert len(pts) <= 7, f"{len(pts)} omegas evaluated: {[round(p.omega, 3) for p in pts]}"
    assert len({p.omega for p in pts}) == len(pts), "an omega was evaluated twice"


def test_bracketed_root_without_sign_change_names_every_omega():
    pts, sigma = _count(lambda w: -1.0 - w)
    with pytest.raises(search.BracketError, match="same sign") as err:
        search.bracketed_root(sigma, 1.0, 4.0, 1e-3)
    # the secant points below the bracket: the search walks down to its lower end
    assert pts[-1].omega == 1.0 and "sigma(1 rad/s)" in str(err.value), str(err.value)


class _WallMap:
    """P(z) = z - atan(z - 2) (fixed point z = 2; Newton from z = -1 overshoots to 11.5),
    refusing states with z_0 > 2.5 as the period map refuses a trial state through the wall
    (the ValueError of the image system)."""

    omega, period, periods, evaluations = 1.0, 2.0 * math.pi, 1, 0

    def __call__(self, z):
        self.evaluations += 1
        if z[0] > 2.5:
            raise ValueError("image system needs every source on the fluid side of the wall")
        z = np.asarray(z, dtype=float)
        return z - np.arctan(z - 2.0)


def test_finite_difference_shooting_rejects_a_trial_state_it_cannot_integrate():
    """Found by D_bar = 0.12: scipy's newton_krylov line search tried a state through the
    wall and the whole search died with the image system's ValueError. Such a trial now
    counts as a huge residual (the line search backtracks)."""
    orbit = refine_orbit(_WallMap(), np.array([-1.0, 2.0]), tol=1e-9, products="fd")
    assert np.all(np.isfinite(orbit.z)) and orbit.z[0] <= 2.5, orbit.z
