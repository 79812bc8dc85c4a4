"""The cheap Jacobian products of the period map (helix_cli/stability/tangent.py) against
central differences of the full map, and the twirling-whirling validation on the fast path.

Tolerances. The tangent product is a forward difference of a perturbed trajectory that
replays the base step (tangent.py): truncation error ~ eps (measured on fig7's no-wall helix
at N = 20, omega_bar = 390: relative error 1.6e-3, 1.6e-4, 1.6e-5 at eps = 1e-4, 1e-5, 1e-6)
and a noise floor ~1.5e-13 / eps (1.4e-4 at eps = 1e-9), so at the default eps = 1e-7 about
2e-6; central differences of the full map at eps = 1e-5 are exact to ~1e-7 there (they agree
with eps = 1e-6 to 9e-8). The test allows 2e-5 (10x the measured error). Without the predictor
extrapolation the replayed Newton path differs and the angle-rate block is off by 1.7 %, so
the test can fail.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from helix_cli import driver
from helix_cli.simulation import OmegaSchedule
from helix_cli.stability.floquet import leading_multipliers, refine_orbit
from helix_cli.stability.search import critical_omega
from helix_cli.stability.spec import steps_per_period, time_scale
from helix_cli.stability.tangent import TangentPeriodMap
from helix_cli.stability.twirl import (GAMMA_C_WPG, TwirlRod, continuum_critical_gamma,
                                       twirl_period_map)

ROD = TwirlRod()


def _helix_map(n_nodes: int, omega_bar: float, drag: str,
               dbar: float | None = None) -> TangentPeriodMap:
    from pathlib import Path

    from helix_cli.config.resolve import resolve_file

    path = Path(__file__).resolve().parents[1] / "experiments" / "fig7.yaml"
    point = next(p for p in resolve_file(path).points
                 if (p.wall_distance_ratio is None if dbar is None
                     else p.wall_distance_ratio is not None
                     and abs(p.wall_distance_ratio - dbar) < 1e-9))
    spec = point.runs()[0].spec()
    num = dataclasses.replace(spec.numerics, n_nodes=n_nodes, newton_tol=1e-10)
    omega = omega_bar / time_scale(spec)
    spec = dataclasses.replace(spec, numerics=num, omega=OmegaSchedule(omega))
    n = steps_per_period(spec, omega, n_nodes)
    run = driver.prepare(spec, dt=2.0 * math.pi / omega / n)
    return TangentPeriodMap(run.rod, run.stepper, omega, n, drag=drag)


@pytest.mark.parametrize("drag, dbar", [("linear", None), ("rebuild", None),
                                        ("linear", 0.273)])
def test_tangent_products_match_central_differences(drag, dbar):
    """fig7's helix (LSBT, gravity, self-contact; no wall, or the wall at D_bar = 0.273 with
    Blake's images and the wall contact), N = 16, omega_bar = 390, after two periods of
    transient: J d by the tangent products vs central differences of P."""
    pm = _helix_map(16, 390.0, drag, dbar)
    pm.advance(2)
    z = pm.state()
    pm(z, record=True)
    d = np.random.default_rng(3).standard_normal(z.size)
    fast = pm.jvp(d)
    h = 1e-5 * np.sqrt(z.size) / np.linalg.norm(d)
    ref = (pm(z + h * d) - pm(z - h * d)) / (2.0 * h)
    err = np.linalg.norm(fast - ref) / np.linalg.norm(ref)
    assert err < 2e-5, (f"|J d (tangent, drag={drag}, D_bar={dbar}) - J d (central)| / |J d| "
                        f"= {err:.2e}")
    assert pm.chord_unconverged == 0 and pm.fallback_steps == 0, (
        f"{pm.chord_unconverged} perturbed steps did not converge, {pm.fallback_steps} fell back")


def test_tangent_multipliers_match_finite_differences_twirl():
    """The straight rod at Gamma = 9 (N = 12): the leading multipliers from the tangent
    products and from the forward differences of floquet.py agree to 1e-6 (the test of
    test_stability_twirl.py for the step size of the finite differences)."""
    pm = twirl_period_map(9.0, n_nodes=12, fast=True)
    pm.advance(8)
    orbit = refine_orbit(pm, pm.state(), products="fd")
    assert orbit.residual < 1e-9, f"orbit residual {orbit.residual:.2e}"
    mu_fd = leading_multipliers(pm, orbit, k=4, products="fd").values[:2]
    mu_tg = leading_multipliers(pm, orbit, k=4, products="tangent").values[:2]
    assert np.max(np.abs(mu_fd - mu_tg)) < 1e-6, (
        f"leading multipliers fd {mu_fd} vs tangent {mu_tg}")
    orbit_tg = refine_orbit(pm, orbit.z + 1e-4, products="tangent")
    assert orbit_tg.residual < 1e-9, f"tangent shooting residual {orbit_tg.residual:.2e}"


def test_twirling_whirling_threshold_fast_path():
    """The WPG validation (test_stability_twirl.py) with the tangent products, the tangent
    shooting and the warm starts: Gamma_c at N = 20 within 1 % of the continuum (measured
    8.88557 against the finite-difference path's 8.88556 in [8.5, 9.5]; bracket [8.7, 9.1]
    here to keep the test short)."""
    search = critical_omega(lambda w: twirl_period_map(ROD.gamma(w), n_nodes=20, fast=True),
                            ROD.omega(8.7), ROD.omega(9.1), rtol=1e-3, transient_periods=8)
    g_c, g_ref = ROD.gamma(search.omega_b), continuum_critical_gamma()
    assert abs(g_c / g_ref - 1.0) < 0.01, f"Gamma_c (N = 20, fast) {g_c:.4f} vs continuum {g_ref:.4f}"
    assert abs(g_c - GAMMA_C_WPG) < 0.1, f"Gamma_c (fast) {g_c:.4f} vs WPG {GAMMA_C_WPG}"
    assert all(p.multipliers.products > 0 for p in search.points)


def test_period_map_newton_tolerance_is_above_the_round_off_floor():
    """spec.PERIOD_MAP_NEWTON_TOL, the period maps' Newton tolerance, is chosen above the
    round-off floor of the steps' scaled residual: against 1e-10 (at or below that floor;
    sessions 1-9) the map takes fewer Newton updates per step and is the same to 1e-9 in the
    scaled state (the tightest orbit tolerance, for a target of 1e-4, is 1e-6), and a tangent
    product the same to the products' own 2e-5 (test above). fig7's helix at D_bar = 0.273,
    N = 40, omega_bar = 390, one recorded map from the omega = 0 equilibrium (measured: 2.32
    against 2.49 updates per step, maps 2e-13 apart; at N = 100, 2.1 against 4.1 and 2.4e-12:
    `python -m helix_cli.stability.numbers newton-floor 364 0.273 100`)."""
    from helix_cli.config.resolve import resolve_file
    from helix_cli.stability.spec import PERIOD_MAP_NEWTON_TOL, point_spec, spec_period_map

    path = Path(__file__).resolve().parents[1] / "experiments" / "fig7.yaml"
    point = next(p for p in resolve_file(path).points if p.wall_distance_ratio is not None
                 and abs(p.wall_distance_ratio - 0.273) < 1e-9)
    spec = point_spec(point)
    spec = dataclasses.replace(spec, numerics=dataclasses.replace(spec.numerics, n_nodes=40))
    omega = 390.0 / time_scale(spec)
    images, products, updates = {}, {}, {}
    for tol in (PERIOD_MAP_NEWTON_TOL, 1e-10):
        pm = spec_period_map(spec, omega, newton_tol=tol)
        assert pm.stepper.numerics.newton_tol == tol
        z = pm.state()
        images[tol] = pm(z, record=True)
        updates[tol] = pm.stepper.newton_iterations / pm.steps_per_period
        products[tol] = pm.jvp(np.random.default_rng(5).standard_normal(z.size))
    assert updates[PERIOD_MAP_NEWTON_TOL] < updates[1e-10], (
        f"Newton updates per step: {updates[PERIOD_MAP_NEWTON_TOL]:.2f} at "
        f"{PERIOD_MAP_NEWTON_TOL:g}, {updates[1e-10]:.2f} at 1e-10")
    gap = float(np.max(np.abs(images[PERIOD_MAP_NEWTON_TOL] - images[1e-10])))
    assert gap < 1e-9, f"max |P(newton_tol {PERIOD_MAP_NEWTON_TOL:g}) - P(1e-10)| = {gap:.2e}"
    ref = products[1e-10]
    err = float(np.linalg.norm(products[PERIOD_MAP_NEWTON_TOL] - ref) / np.linalg.norm(ref))
    assert err < 2e-5, (f"|J d (newton_tol {PERIOD_MAP_NEWTON_TOL:g}) - J d (1e-10)| / |J d| = "
                        f"{err:.2e}")
