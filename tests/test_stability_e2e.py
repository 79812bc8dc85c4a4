"""`helix run` of a stability point with the REAL analysis (helix_cli.stability: period map,
Newton-Krylov shooting, Arnoldi, Brent) on a small rod that loses stability in a narrow
bracket: a thick (r0 = l/20), nearly straight rod (lambda/l = 4, r_h/l = 0.07), N = 8, with
the spin drag (numerics.rotational_drag) that drives the twirling-whirling instability of
WPG 2000, no gravity, coarse steps (dt = 0.15 s: 6-12 steps per period), a 3-period
transient and two multipliers (tests/helix_stability_e2e.py). Not a validation of the
threshold (tests/test_stability_twirl.py is); it checks that the runner stores what the
analysis computes: one row per evaluated omega, a sign change of sigma around the stored root
inside the final bracket, run_results and group_results, and that a rerun computes nothing.

Marked slow. Since session 7 the search stops at the 5 % target: 3 omegas (200, 250, 262.5)
in 6.3 s, omega_bar_b = 255.69 +- 6.3 (session 6: 6 omegas, 255.88 +- 0.47), every orbit
to the shooting tolerance of that target (spec.orbit_tolerance, 5e-4; since session 8 relaxed
where |sigma| is large, floquet.relative_orbit_tolerance).
At these coarse steps the replayed-step shooting does not converge the orbit at omega_bar =
300 to 1e-9 (residual 0.22, a spurious sigma_bar = +578 before the fallback), so that omega
is redone with finite differences of the full map (floquet.analyse):
`test_fallback_of_a_stalled_tangent_shooting` checks that fallback at the tolerance where it
was seen."""

from __future__ import annotations

import time

import pytest
from typer.testing import CliRunner

import helix_stability_e2e
from helix_cli.cli import app
from helix_cli.store.engine import make_engine
from helix_cli.store.repository import Repository
from helix_cli.stability.floquet import relative_orbit_tolerance
from helix_cli.stability.spec import SIGMA_RTOL, orbit_tolerance

THICK = """name: thick
rod:
  young_modulus: 1.255e6
  poisson_ratio: 0.5
  density: 1273
  cross_section_radius: 7.32e-3
  axial_length: 0.1464
  pitch_ratio: 4
  radius_ratio: 0.07
fluid: {viscosity: 270, density: 1240, gravity: 0}
protocol:
  kind: stability
  omega_bar_range: {min: 150, max: 300}
  target: 0.05
numerics: {nodes: 8, dt: 0.15, rotational_drag: true}
"""


@pytest.mark.slow
def test_real_stability_point_through_helix_run(write_exp, sqlite_url):
    path = write_exp(THICK)
    t0 = time.perf_counter()
    r = CliRunner().invoke(app, ["run", str(path), "--db", sqlite_url],
                           obj={"stability": helix_stability_e2e.analyse})
    wall = time.perf_counter() - t0
    assert r.exit_code == 0, r.output
    repo = Repository(make_engine(sqlite_url, create=False))
    (run,) = repo.run_records("thick")
    ev = repo.stability_results(run.id, with_mode=True)
    res = repo.summaries([run.id])[run.id]
    root, err = res.omega_bar_b_stability, res.omega_bar_b_stability_err
    print(f"\nomega_bar_b = {root:.5g} +- {err:.2g} from {len(ev)} omegas in {wall:.1f} s: "
          + ", ".join(f"{e.omega_bar:.5g}: {e.sigma_bar:+.3f}" for e in ev))
    assert 150 < root < 300, f"root {root} outside the bracket"
    # the final bracket: the closest stable omega below the root, unstable one above it
    lo = max((e for e in ev if e.sigma_bar < 0), key=lambda e: e.omega_bar)
    hi = min((e for e in ev if e.sigma_bar >= 0), key=lambda e: e.omega_bar)
    # Brent returns its last iterate, an evaluated omega on either side
    assert lo.omega_bar <= root <= hi.omega_bar, (lo.omega_bar, root, hi.omega_bar)
    assert not any(lo.omega_bar < e.omega_bar < hi.omega_bar for e in ev), "bracket not final"
    assert abs(err - 0.5 * (hi.omega_bar - lo.omega_bar)) < 1e-9 * root, (err, lo, hi)
    assert err <= 0.05 * root, f"half-bracket {err} above the target 5 % of {root}"
    for e in ev:          # the target's tolerance, relaxed where |sigma| is large (spec.py)
        tol = relative_orbit_tolerance(orbit_tolerance(0.05), SIGMA_RTOL, e.multipliers[0])
        assert e.orbit_converged and e.orbit_residual < 10 * tol, \
            f"orbit residual {e.orbit_residual} at {e.omega_bar} (converged {e.orbit_converged})"
        assert e.mode.shape == (8, 3) and abs(e.multipliers[0]) > 0
        assert e.sigma == e.sigma_bar / run.scales.time or \
            abs(e.sigma * run.scales.time - e.sigma_bar) < 1e-12 * abs(e.sigma_bar)
    (g,) = repo.group_summaries("thick")
    assert g.omega_b_method == "stability" and g.omega_bar_b == root, g
    n = len(ev)
    r = CliRunner().invoke(app, ["run", str(path), "--db", sqlite_url],
                           obj={"stability": helix_stability_e2e.analyse})
    assert r.exit_code == 0 and "0 to do" in r.output, r.output
    assert len(repo.stability_results(run.id)) == n
    repo.engine.dispose()


@pytest.mark.slow
def test_fallback_of_a_stalled_tangent_shooting():
    """The thick rod at omega_bar = 300 with the orbit tolerance of session 6 (1e-9): the
    replayed-step shooting stalls there (residual 0.22, sigma_bar +578 when it was trusted);
    floquet.analyse redoes the omega with finite differences of the full map (53 maps), whose
    orbit converges (5.8e-13) at sigma_bar = +1.411, as in session 6."""
    from helix_cli.config.resolve import resolve_text
    from helix_cli.stability.floquet import analyse
    from helix_cli.stability.spec import point_spec, spec_period_map, time_scale

    (point,) = resolve_text(THICK, "thick.yaml").points
    spec = point_spec(point)
    unit = time_scale(spec)
    p = analyse(spec_period_map(spec, 300.0 / unit), transient_periods=3, k=2, ncv=8,
                orbit_tol=1e-9)
    sigma_bar = p.growth_rate * unit
    assert p.orbit.converged and p.orbit.residual < 1e-6, \
        f"orbit residual {p.orbit.residual} at omega_bar 300 (converged {p.orbit.converged})"
    assert p.evaluations["orbit_products"] == 0, \
        f"the orbit came from the tangent shooting ({p.evaluations}): no fallback ran"
    assert abs(sigma_bar - 1.411) < 0.01, \
        f"sigma_bar {sigma_bar} at omega_bar 300, the finite-difference orbit gave +1.411 " \
        "(docs/analysis.md, Fallback)"
