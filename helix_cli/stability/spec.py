"""The stability analysis of a SimulationSpec's set-up (the paper's helix): rod, loads, clamp and
stepper exactly as helix_cli.driver builds them for a run at constant omega.

`spec_period_map(spec, omega)`: the rod placed as the driver does (wall frame, axis point), its
omega = 0 equilibrium under weight minus buoyancy as the initial state, the RotatingClamp at the
constant rate omega, the dynamic loads of driver.build_loads (drag of numerics.hydrodynamics,
the spin drag when numerics.rotational_drag) and the ImplicitEuler stepper with the spec's
numerics (newton_tol at most PERIOD_MAP_NEWTON_TOL, the spec's default 1e-8: tight enough that
P's noise is the round-off of the steps, not their tolerance; see that constant).
Time step: numerics.dt if set (rounded so that a period is a whole number of steps), else the
`dt: auto` rule of the driver (T/100 when the period is the shorter time scale).

`critical_omega_bar(spec, lo, hi)`: omega_bar_b = omega_b mu l^4 / EI by Brent's method on the
growth rate in the bracket [lo, hi] of omega_bar (search.py).

`point_omega_b(point)`: the same for a resolved point of `protocol.kind: stability` (its
bracket and target; config/resolved.py StabilityProtocol).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from helix_cli import driver
from helix_cli.physics.fluid.coupling import auto_dt
from helix_cli.physics.rod.geometry import paper_node_count
from helix_cli.scales import Scales
from helix_cli.simulation import OmegaSchedule, SimulationSpec
from helix_cli.stability.periodmap import PeriodMap
from helix_cli.stability.search import CriticalSearch, critical_omega
from helix_cli.stability.tangent import TangentPeriodMap


def time_scale(spec: SimulationSpec) -> float:
    """mu l^4 / EI [s], the unit of omega_bar = omega mu l^4 / EI."""
    return Scales(spec.rod.EI, spec.rod.axial_length, spec.fluid.viscosity).time


def steps_per_period(spec: SimulationSpec, omega: float, n_nodes: int) -> int:
    """Steps per clamp period: from numerics.dt (rounded up) or the driver's `dt: auto`."""
    period = 2.0 * math.pi / abs(omega)
    dt = spec.numerics.dt
    if dt is None:
        dt = auto_dt(spec.rod, spec.fluid, abs(omega), spec.numerics.coupling, n_nodes)
    return max(1, math.ceil(period / dt - 1e-9))


PERIOD_MAP_NEWTON_TOL = 1e-8
"""Newton tolerance (scaled residual, EI/l^2 and EI/l) of the period maps' steps. The scaled
residual of a step cannot go below its round-off floor, about 4e-10, 6e-10 and 1.2e-9 at N = 100,
150 and 200 (fig7's helix at D_bar = 0.273, omega_bar = 364): a tolerance at or under the floor
(1e-10 before session 10) spends two more Newton updates and one more factorization per step
fighting round-off (4.1 updates and 2.0 factorizations per step against 2.1 and 1.0 at N = 100;
the map takes 1.5-1.6x as long) and returns a map that differs from that at 1e-8 by only
2.4-3.1e-12 (max norm, scaled state): the last quadratic update, from ~2e-5, lands on the floor
either way. The tangent products pin the base step's residual (tangent.py), so its
size does not enter J d at all; the finite-difference products see P's noise, ~3e-12, which
eps = 1e-6 (floquet.DEFAULT_EPS) dominates by far. Measured by
`python -m helix_cli.stability.numbers newton-floor` (docs/analysis.md)."""


def spec_period_map(spec: SimulationSpec, omega: float,
                    newton_tol: float = PERIOD_MAP_NEWTON_TOL,
                    periods: int = 1, fast: bool = True, steps_factor: int = 1) -> PeriodMap:
    """PeriodMap of the spec's rod at the constant clamp rate omega [rad/s] (module doc);
    fast: a tangent.TangentPeriodMap (cheap products; not for the rss drag), else the plain
    PeriodMap (finite differences of the full map); steps_factor: that many times the steps
    per period of the spec's dt (a time-step convergence check)."""
    num = dataclasses.replace(spec.numerics, newton_tol=min(newton_tol,
                                                            spec.numerics.newton_tol))
    spec = dataclasses.replace(spec, numerics=num, omega=OmegaSchedule(omega))
    n = steps_factor * steps_per_period(spec, omega,
                                        spec.numerics.n_nodes or paper_node_count(spec.rod))
    run = driver.prepare(spec, dt=2.0 * math.pi / abs(omega) / n)
    if fast and spec.numerics.hydrodynamics != "rss":
        return TangentPeriodMap(run.rod, run.stepper, omega, n, periods)
    return PeriodMap(run.rod, run.stepper, omega, n, periods)


@dataclass(frozen=True)
class SpecPeriodMaps:
    """build(omega) for search.critical_omega: spec_period_map(spec, omega, fast=fast,
    steps_factor=steps_factor); a picklable object (unlike a lambda) so that the omegas of one
    search can be evaluated in other processes."""

    spec: SimulationSpec
    fast: bool = True
    steps_factor: int = 1

    def __call__(self, omega: float) -> PeriodMap:
        return spec_period_map(self.spec, omega, fast=self.fast, steps_factor=self.steps_factor)


ORBIT_TOL_PER_TARGET = 1e-2
RITZ_TOL_PER_TARGET = 1e-1
COLD_TRANSIENT_PERIODS = 3
SIGMA_RTOL = 0.1


def search_tolerances(target: float) -> dict:
    """floquet.analyse's tolerances for omega_b to the relative precision `target`
    (orbit_tolerance; ritz_tol = RITZ_TOL_PER_TARGET * target: the Ritz residual bounds sigma's
    error by ritz_tol / T, sigma_bar by 6e-3 at fig7's points for the default target, a tenth
    of what omega_b to 1e-3 needs) and the transient before the first shooting,
    COLD_TRANSIENT_PERIODS (3: at fig7's D_bar = 0.273 point 3, 5 and 10 periods led to the
    same shooting work and sigma_bar to 4e-5, 1 needed one Newton step more; at omega_bar =
    316.7 the first omega of D_bar = 0.143, 1 and no wall took 19.6, 12.0, 10.2 s after 3
    periods and 22.7, 13.2, 15.5 s after 5, session 8), and sigma_rtol =
    SIGMA_RTOL: far from the threshold sigma is needed only to a fraction of itself (its sign
    and its place in the search's interpolation), so an omega whose |sigma| is large stops its
    shooting and its Ritz check earlier (floquet.relative_orbit_tolerance; the bracket's ends
    near omega_b, where |sigma| is small, keep the absolute tolerances)."""
    return {"orbit_tol": orbit_tolerance(target), "ritz_tol": RITZ_TOL_PER_TARGET * target,
            "transient_periods": COLD_TRANSIENT_PERIODS, "sigma_rtol": SIGMA_RTOL}


def orbit_tolerance(target: float) -> float:
    """The shooting tolerance (max |P(z) - z|, scaled state) for omega_b to the relative
    precision `target`: ORBIT_TOL_PER_TARGET * target (1e-5 for the default 1e-3). An orbit
    error r moves |mu| by about r (docs/analysis.md: at fig7's D_bar = 0.273 point, r = 3.6e-6
    moved sigma_bar by 3e-4, |mu| by 5e-6), while omega_b to 1e-3 needs sigma_bar to ~5e-2
    there (|mu| to ~1e-3): 100 times the effect of the orbit error."""
    return ORBIT_TOL_PER_TARGET * target


def critical_omega_bar(spec: SimulationSpec, lo: float, hi: float, rtol: float = 1e-3,
                       **kwargs) -> tuple[float, float, CriticalSearch]:
    """(omega_bar_b, its uncertainty (half the final bracket), the search) for omega_bar in
    [lo, hi]; kwargs go to search.critical_omega / growth_rate (transient_periods, k, eps, ncv,
    products, arnoldi_tol, warm, on_point, known); fast=False: the plain PeriodMap;
    steps_factor: spec_period_map's."""
    unit = time_scale(spec)
    build = SpecPeriodMaps(spec, kwargs.pop("fast", True), kwargs.pop("steps_factor", 1))
    kwargs = {**search_tolerances(rtol), **kwargs}
    search = critical_omega(build, lo / unit, hi / unit, rtol=rtol, **kwargs)
    return search.omega_b * unit, search.uncertainty * unit, search


def point_spec(point, omega: float | None = None) -> SimulationSpec:
    """The SimulationSpec of a resolved point (helix_cli.config.resolved.ResolvedPoint) at the
    constant rate omega [rad/s] (default: the top of a stability bracket); duration one
    period (the analysis sets its own)."""
    if omega is None:
        omega = point.protocol.omega_max
    return SimulationSpec(rod=point.rod, fluid=point.fluid, wall=point.wall,
                          omega=OmegaSchedule(omega), duration=2.0 * math.pi / omega,
                          numerics=point.numerics)


@dataclass(frozen=True)
class StabilityResult:
    """omega_b of one point: omega_b [rad/s] and omega_bar_b with their uncertainties (half
    the final Brent bracket) and the search (every evaluated omega)."""

    omega_b: float
    omega_b_err: float
    omega_bar_b: float
    omega_bar_b_err: float
    search: CriticalSearch


def point_omega_b(point, on_point=None, known=None, **kwargs) -> StabilityResult:
    """omega_b of a resolved point whose protocol is kind 'stability' (its bracket and target);
    kwargs go to search.growth_rate (transient_periods, k, eps, ncv, products, arnoldi_tol,
    warm); fast=False: the plain PeriodMap with finite-difference products.

    on_point: callable(StabilityPoint), called after each newly evaluated omega (to store it);
    known: {omega [rad/s]: StabilityPoint} evaluated before (resume): those omegas are not
    evaluated again and on_point is not called for them (search.critical_omega)."""
    p = point.protocol
    if getattr(p, "kind", None) != "stability":
        raise ValueError(f"point_omega_b needs a protocol of kind 'stability', got {p.kind!r}")
    spec = point_spec(point)
    kwargs = {**search_tolerances(p.target), **kwargs}
    search = critical_omega(SpecPeriodMaps(spec, kwargs.pop("fast", True)), p.omega_lo,
                            p.omega_hi, rtol=p.target, on_point=on_point, known=known, **kwargs)
    unit = time_scale(spec)
    return StabilityResult(search.omega_b, search.uncertainty, search.omega_b * unit,
                           search.uncertainty * unit, search)
