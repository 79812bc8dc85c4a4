"""Resolved experiment -> runs: `RunPlan`s, each holding one typed `ResolvedRun`.

Protocol kinds (`protocol.kind`; typed in helix_cli.config.resolved):
- constant: one run at fixed omega for `duration`.
- ramp: one run, omega(t) = omega_start + rate t capped at omega_end (Sec. S4).
- buckling_time: one constant-omega run per omega, each stopped as soon as
  h_bar <= threshold (default 0.9, Sec. S4); the omega set is the file's list/range (round 0)
  plus, when adaptive, the rounds the runner adds (helix_cli.analysis.adaptive).
- stability: one run per point, omega_b by the stability of the periodic orbit in the
  bracket (helix_cli.runner.stability); no samples, one stability_results row per omega.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from helix_cli.config.resolved import (BucklingTimeProtocol, ResolvedExperiment, ResolvedPoint,
                                       ResolvedRun)
from helix_cli.scales import Scales
from helix_cli.simulation import SimulationSpec


@dataclass(frozen=True)
class RunPlan:
    """One run to do: the typed run, its place in the sweep (point_index, sub_index), and
    what the store gets from it (params, coords, columns), derived from `run`."""

    run: ResolvedRun
    point_index: int
    sub_index: int

    @property
    def run_key(self) -> str:
        return self.run.run_key

    @cached_property
    def spec(self) -> SimulationSpec:
        return self.run.spec()

    @cached_property
    def params(self) -> dict:
        """The JSON of the `runs.params` column (serialized here, at the store boundary)."""
        return self.run.to_params()

    @property
    def coords(self) -> dict:
        return dict(self.run.point.coords)

    @cached_property
    def columns(self) -> dict:
        return self.run.columns()

    # The runner reads a run's parameters only through these properties (issue 10).
    @property
    def duration(self) -> float:
        """Simulated time [s]."""
        return self.run.duration

    @property
    def buckling_threshold(self) -> float:
        return self.run.output.buckling_threshold

    @property
    def steady_fraction(self) -> float:
        return self.run.output.steady_fraction

    @property
    def scales(self) -> Scales:
        return self.run.scales

    @property
    def round(self) -> int:
        """Adaptive round that chose this omega (0 for the file's set and other kinds)."""
        return self.run.round or 0

    @property
    def protocol_kind(self) -> str:
        """constant | ramp | buckling_time | stability."""
        return self.run.kind

    @property
    def point(self) -> ResolvedPoint:
        """The resolved sweep point (a stability run's analysis takes the whole point)."""
        return self.run.point

    def label(self) -> str:
        return self.run.label()


def initial_omegas(point: ResolvedPoint) -> list[float]:
    """Round 0 of a buckling_time point [rad/s]: the file's list or range."""
    assert isinstance(point.protocol, BucklingTimeProtocol)
    return list(point.protocol.omegas)


# point index -> the omega values [rad/s] of that point with the round that chose each one
# (0 = the file's list/range); given by the runner's adaptive loop (helix_cli.runner).
OmegaPlan = dict[int, list[tuple[float, int]]]


def build_point(point: ResolvedPoint, omegas: list[tuple[float, int]] | None = None
                ) -> list[RunPlan]:
    """The runs of one resolved sweep point; `omegas` [(omega [rad/s], round)] replaces the
    file's set of a buckling_time point (default: round 0 only)."""
    return [RunPlan(run, point.index, sub) for sub, run in enumerate(point.runs(omegas))]


def build_experiment(exp: ResolvedExperiment, omega_plan: OmegaPlan | None = None
                     ) -> list[RunPlan]:
    """All runs of an experiment, in sweep order; duplicates (same run_key) dropped.
    omega_plan: per point index, the omega set of an adaptive buckling_time point."""
    seen, plans = set(), []
    omega_plan = omega_plan or {}
    for point in exp.points:
        for plan in build_point(point, omega_plan.get(point.index)):
            if plan.run_key not in seen:
                seen.add(plan.run_key)
                plans.append(plan)
    return plans
