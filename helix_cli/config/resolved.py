"""The typed, frozen result of resolving an experiment file: one `ResolvedPoint` per sweep
point, one `ResolvedRun` per run.

This is the one object that carries a run's parameters end to end (docs/architecture.md):
  - `helix_cli.config.resolve` builds the points (pydantic validation, the exactly-one-of
    pairs and the cross-field checks happen there, with line-numbered ConfigIssues);
  - `ResolvedPoint.runs()` expands a point into its runs (one per omega of a buckling_time
    point, one otherwise; a stability point is one run whose "samples" are the evaluated
    omegas of its Brent search, helix_cli.runner.stability);
  - `ResolvedRun.spec()` is the SimulationSpec the solver gets, `ResolvedRun.run_key` its
    identity (helix_cli.config.run_key), `ResolvedRun.to_params()` the JSON stored in
    `runs.params` — serialized once, at the store boundary.
Everything is SI; every normalized number comes from the point's one `Scales`.
"""

from __future__ import annotations

import dataclasses
import math

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal, Union

from helix_cli.config.errors import ConfigIssue
from helix_cli.config.run_key import run_key as _run_key
from helix_cli.physics.params import FluidParams, NumericsParams, RodParams, WallParams
from helix_cli.scales import Scales
from helix_cli.simulation import OmegaSchedule, SimulationSpec


# ------------------------------------------------------------------------- protocols
@dataclass(frozen=True)
class ConstantProtocol:
    """omega(t) = omega [rad/s] for `duration` [s]."""

    omega: float
    duration: float
    kind: Literal["constant"] = "constant"

    @property
    def omega_max(self) -> float:
        return self.omega


@dataclass(frozen=True)
class RampProtocol:
    """omega(t) = omega_start + rate t [rad/s], capped at omega_end (Sec. S4)."""

    omega_start: float
    rate: float                      # rad/s^2
    omega_end: float | None
    duration: float
    kind: Literal["ramp"] = "ramp"

    @property
    def omega_max(self) -> float:
        w = self.omega_start + self.rate * self.duration
        return w if self.omega_end is None else min(self.omega_end, w)


@dataclass(frozen=True)
class AdaptiveSettings:
    """Automatic omega choice of a buckling_time point (helix_cli.analysis.adaptive);
    omega_min, omega_max [rad/s] bound the search."""

    target_ci: float
    per_round: int
    max_rounds: int
    below: tuple[float, ...]
    omega_min: float
    omega_max: float


@dataclass(frozen=True)
class BucklingTimeProtocol:
    """One constant-omega run per omega [rad/s], each stopped at h_bar <= threshold (Sec. S4).

    selection_form: the file's key (omegas | omega_bars | omega_range | omega_bar_range);
    selection: {"list": [...]} or {"range": {min, max, count, spacing}} as written;
    omegas: round 0 [rad/s]; adaptive: None = only the given set."""

    selection_form: str
    selection: dict
    omegas: tuple[float, ...]
    threshold: float
    duration: float
    adaptive: AdaptiveSettings | None
    kind: Literal["buckling_time"] = "buckling_time"

    @property
    def omega_max(self) -> float:
        return max(self.omegas) if self.adaptive is None else self.adaptive.omega_max


@dataclass(frozen=True)
class StabilityProtocol:
    """omega_b by the stability of the periodic orbit (helix_cli.stability): a bracket
    [omega_lo, omega_hi] [rad/s] of the search and the relative precision `target`.
    selection_form: the file's key (omega_range | omega_bar_range). A point of this kind is
    ONE run (ResolvedPoint.runs) whose identity is the point's physics plus the bracket and
    target; the runner computes it with helix_cli.stability.spec.point_omega_b, which
    integrates its own periods (helix_cli.runner.stability)."""

    selection_form: str
    omega_lo: float
    omega_hi: float
    target: float
    kind: Literal["stability"] = "stability"

    @property
    def omega_max(self) -> float:
        return self.omega_hi

    @property
    def duration(self) -> float:
        """One clamp period at the bottom of the bracket [s], the longest time one period map
        spans (sets the default output intervals)."""
        return 2.0 * math.pi / self.omega_lo


Protocol = Union[ConstantProtocol, RampProtocol, BucklingTimeProtocol, StabilityProtocol]


@dataclass(frozen=True)
class OutputSettings:
    """What is recorded (never part of the run_key): intervals [s], snapshot_every None =
    no snapshots; buckling_threshold and steady_fraction of the run summary."""

    sample_every: float
    snapshot_every: float | None
    buckling_threshold: float
    steady_fraction: float


@dataclass(frozen=True)
class RichardsonSettings:
    """numerics.richardson of a constant-protocol point: the node counts of its levels,
    coarse first (nodes[0] = the point's N; (nodes[k] - 1) = round(ratio^k (N - 1))), and the
    edge-count ratio asked for. Each level is a run of its own (its own run_key; level 0 is
    the run the point has without richardson); order: the p assumed with two levels (and
    with three that show none); the estimate is
    helix_cli.analysis.richardson.refresh_richardson's."""

    nodes: tuple[int, ...]
    ratio: float
    order: float = 2.0

    def to_json(self) -> dict:
        return {"levels": len(self.nodes), "ratio": self.ratio, "order": self.order,
                "nodes": list(self.nodes)}


# ---------------------------------------------------------------------------- points
@dataclass(frozen=True)
class ResolvedPoint:
    """One sweep point, resolved and checked.

    index/coords: position in the sweep; rod/fluid/wall/numerics: the physics (SI; wall None =
    unbounded fluid, its `distance` is D); protocol/output: typed settings; scales: the one
    source of every normalized number; poisson_ratio: nu; as_written: the ratios the user gave
    (pitch_ratio, radius_ratio, poisson_ratio, distance_ratio), kept so that stored ratios are
    the user's numbers; n_nodes: N the rod will have (the paper's rule for nodes: auto);
    reynolds_max: rho_m omega_max r_h r0 / mu; richardson: the levels of numerics.richardson
    (None = off: one run)."""

    index: int
    coords: dict[str, Any]
    rod: RodParams
    fluid: FluidParams
    wall: WallParams | None
    protocol: Protocol
    numerics: NumericsParams
    output: OutputSettings
    scales: Scales
    poisson_ratio: float
    n_nodes: int
    reynolds_max: float
    as_written: dict[str, float] = field(default_factory=dict)
    warnings: tuple[ConfigIssue, ...] = ()
    richardson: RichardsonSettings | None = None

    @property
    def node_counts(self) -> tuple[int, ...]:
        """N of each run of the point (one entry without numerics.richardson)."""
        return self.richardson.nodes if self.richardson is not None else (self.n_nodes,)

    def label(self) -> str:
        return ", ".join(f"{k}={v!r}" for k, v in self.coords.items()) or "(single point)"

    @property
    def wall_distance_ratio(self) -> float | None:
        """D_bar = D / l (the user's number when given as a ratio); None without a wall."""
        if self.wall is None:
            return None
        return self.as_written.get("distance_ratio", self.wall.distance / self.rod.axial_length)

    def runs(self, omegas: list[tuple[float, int]] | None = None) -> list["ResolvedRun"]:
        """The runs of this point. omegas [(omega [rad/s], round)] replaces the file's set of
        a buckling_time point (default: round 0, the file's list or range)."""
        p = self.protocol
        if isinstance(p, ConstantProtocol):
            levels = range(len(self.richardson.nodes)) if self.richardson is not None else [0]
            return [ResolvedRun(self, OmegaSchedule(omega_start=p.omega), p.duration, None,
                                level=k) for k in levels]
        if isinstance(p, RampProtocol):
            return [ResolvedRun(self, OmegaSchedule(omega_start=p.omega_start, rate=p.rate,
                                                    omega_end=p.omega_end), p.duration, None)]
        if isinstance(p, StabilityProtocol):
            # one run; its spec is the set-up at the top of the bracket (point_spec)
            return [ResolvedRun(self, OmegaSchedule(omega_start=p.omega_hi), p.duration, None)]
        if omegas is None:
            omegas = [(w, 0) for w in p.omegas]
        return [ResolvedRun(self, OmegaSchedule(omega_start=w), p.duration, p.threshold, rnd)
                for w, rnd in omegas]

    # ------------------------------------------------------------- store serialization
    def to_json(self) -> dict:
        """The point's parameters as stored in `experiments.config` (SI and normalized)."""
        sc = self.scales
        return {"rod": self._rod_json(), "fluid": self._fluid_json(),
                "wall": self._wall_json(), "protocol": self._protocol_json(),
                "numerics": self._numerics_json(), "output": self._output_json(),
                "scales": {"time": sc.time, "force": sc.force, "torque": sc.torque,
                           "velocity": sc.velocity}}

    def _rod_json(self) -> dict:
        rod, l = self.rod, self.rod.axial_length
        d = {"young_modulus": rod.young_modulus, "shear_modulus": rod.shear_modulus,
             "poisson_ratio": self.poisson_ratio, "density": rod.density,
             "cross_section_radius": rod.cross_section_radius, "axial_length": l,
             "pitch": rod.pitch, "pitch_ratio": rod.pitch / l,
             "helix_radius": rod.helix_radius, "radius_ratio": rod.helix_radius / l,
             "handedness": rod.handedness, "EI": rod.EI, "GJ": rod.GJ, "EA": rod.EA,
             "contour_length": rod.contour_length, "pitch_angle": rod.pitch_angle,
             "paper_edge_length": rod.paper_edge_length}
        for key in ("pitch_ratio", "radius_ratio", "poisson_ratio"):
            if key in self.as_written:
                d[key] = self.as_written[key]
        return d

    def _fluid_json(self) -> dict:
        f = self.fluid
        return {"viscosity": f.viscosity, "density": f.density, "gravity": f.gravity}

    def _wall_json(self) -> dict | None:
        w = self.wall
        if w is None:
            return None
        return {"distance": w.distance, "distance_ratio": self.wall_distance_ratio,
                "normal": list(w.normal), "point": list(w.point),
                "clearance": w.distance - self.rod.helix_radius}

    def _protocol_json(self) -> dict:
        p, sc = self.protocol, self.scales
        tb, wb = sc.t_bar, sc.omega_bar
        if isinstance(p, ConstantProtocol):
            d = {"kind": "constant", "omega": p.omega, "omega_bar": wb(p.omega),
                 "duration": p.duration, "duration_bar": tb(p.duration),
                 "omega_max": p.omega_max}
        elif isinstance(p, RampProtocol):
            d = {"kind": "ramp", "omega_start": p.omega_start,
                 "omega_bar_start": wb(p.omega_start), "rate": p.rate,
                 "rate_bar": wb(p.rate) * sc.t(1.0), "omega_end": p.omega_end,
                 "omega_bar_end": None if p.omega_end is None else wb(p.omega_end),
                 "duration": p.duration, "duration_bar": tb(p.duration),
                 "omega_max": p.omega_max}
        elif isinstance(p, StabilityProtocol):
            d = {"kind": "stability", "selection_form": p.selection_form,
                 "omega_range": [p.omega_lo, p.omega_hi],
                 "omega_bar_range": [wb(p.omega_lo), wb(p.omega_hi)], "target": p.target,
                 "omega_max": p.omega_max}
        else:
            d = {"kind": "buckling_time", "selection_form": p.selection_form,
                 "selection": p.selection, "omegas": list(p.omegas),
                 "omega_bars": [wb(w) for w in p.omegas], "threshold": p.threshold,
                 "duration": p.duration, "duration_bar": tb(p.duration),
                 "omega_max": p.omega_max, "adaptive": _adaptive_json(p.adaptive)}
        d["reynolds_max"] = self.reynolds_max
        return d

    def _numerics_json(self) -> dict:
        n, sc = self.numerics, self.scales
        d = {"nodes": "auto" if n.n_nodes is None else n.n_nodes,
             "dt": "auto" if n.dt is None else n.dt,
             "dt_bar": None if n.dt is None else sc.t_bar(n.dt),
             "coupling": n.coupling, "hydrodynamics": n.hydrodynamics,
             "force_basis": n.force_basis, "reduced_ratio": n.reduced_ratio,
             "clamp_frame": n.clamp_frame, "newton_tol": n.newton_tol,
             "max_newton_iter": n.max_newton_iter, "dt_min_factor": n.dt_min_factor,
             "self_image": n.self_image}
        d.update(_non_default_numerics(n))
        d["n_nodes_estimate"] = self.n_nodes
        d["edge_length"] = self.rod.contour_length / (self.n_nodes - 1)
        if self.richardson is not None:
            d["richardson"] = self.richardson.to_json()
        return d

    def _output_json(self) -> dict:
        o, tb = self.output, self.scales.t_bar
        return {"sample_every": o.sample_every, "sample_every_bar": tb(o.sample_every),
                "snapshot_every": o.snapshot_every,
                "snapshot_every_bar": None if o.snapshot_every is None
                else tb(o.snapshot_every),
                "buckling_threshold": o.buckling_threshold,
                "steady_fraction": o.steady_fraction}


# Numerics fields that joined the file format after run_key version 1: part of the physics
# key (and of the stored params) only when they differ from the default, so that every
# existing run keeps its run_key.
_LATER_NUMERICS = ("local_term", "rotational_drag", "wall_contact", "self_contact",
                   "contact_distance_ratio", "contact_rest_gap_ratio", "contact_min_gap_ratio",
                   "rss_blob_ratio", "rss_subdivisions", "lsbt_image_floor", "rss_form",
                   "wall_friction", "friction_velocity_ratio")


def _non_default_numerics(n: NumericsParams) -> dict:
    default = NumericsParams()
    return {k: getattr(n, k) for k in _LATER_NUMERICS if getattr(n, k) != getattr(default, k)}


def _adaptive_json(a: AdaptiveSettings | None) -> dict | None:
    if a is None:
        return None
    return {"target_ci": a.target_ci, "per_round": a.per_round, "max_rounds": a.max_rounds,
            "below": list(a.below), "omega_min": a.omega_min, "omega_max": a.omega_max}


# ------------------------------------------------------------------------------ runs
@dataclass(frozen=True)
class ResolvedRun:
    """One run: a point, its clamp schedule, duration [s], the stop rule (h_bar threshold of
    a buckling_time run, else None), for buckling_time the adaptive round that chose
    its omega (0 = the file's set), and the numerics.richardson level (0 = the point's N;
    k > 0: N = point.richardson.nodes[k])."""

    point: ResolvedPoint
    schedule: OmegaSchedule
    duration: float
    stop_when_h_bar_below: float | None
    round: int | None = None
    level: int = 0

    @property
    def numerics(self) -> NumericsParams:
        """The point's numerics, with N of this run's Richardson level."""
        if self.level == 0:
            return self.point.numerics
        return dataclasses.replace(self.point.numerics, n_nodes=self.n_nodes)

    @property
    def n_nodes(self) -> int:
        """N of this run."""
        return self.point.node_counts[self.level]

    @property
    def omega(self) -> float:
        """omega at t = 0 [rad/s] (the constant omega of a constant/buckling_time run; the
        top of the bracket of a stability run)."""
        return self.schedule.omega_start

    @property
    def omega_bar(self) -> float:
        return self.point.scales.omega_bar(self.omega)

    @property
    def scales(self) -> Scales:
        return self.point.scales

    @property
    def output(self) -> OutputSettings:
        return self.point.output

    @property
    def kind(self) -> str:
        return self.point.protocol.kind

    def spec(self) -> SimulationSpec:
        """What the solver gets (helix_cli.simulation)."""
        pt = self.point
        return SimulationSpec(
            rod=pt.rod, fluid=pt.fluid, wall=pt.wall, omega=self.schedule,
            duration=self.duration, numerics=self.numerics,
            sample_every=pt.output.sample_every, snapshot_every=pt.output.snapshot_every,
            stop_when_h_bar_below=self.stop_when_h_bar_below)

    def physics(self) -> dict:
        """The part of the run that defines its result (SI, no derived or normalized
        duplicates): the payload of the run_key."""
        pt, n = self.point, self.numerics
        r, w = pt.rod, pt.wall
        numerics = {"nodes": "auto" if n.n_nodes is None else n.n_nodes,
                    "dt": "auto" if n.dt is None else n.dt,
                    "coupling": n.coupling, "hydrodynamics": n.hydrodynamics,
                    "force_basis": n.force_basis, "reduced_ratio": n.reduced_ratio,
                    "clamp_frame": n.clamp_frame, "newton_tol": n.newton_tol,
                    "max_newton_iter": n.max_newton_iter, "dt_min_factor": n.dt_min_factor,
                    "self_image": n.self_image, **_non_default_numerics(n)}
        out = {
            "rod": {"young_modulus": r.young_modulus, "shear_modulus": r.shear_modulus,
                    "density": r.density, "cross_section_radius": r.cross_section_radius,
                    "axial_length": r.axial_length, "pitch": r.pitch,
                    "helix_radius": r.helix_radius, "handedness": r.handedness},
            "fluid": pt._fluid_json(),
            "wall": None if w is None else {"distance": w.distance, "normal": list(w.normal),
                                            "point": list(w.point)},
            "schedule": self._schedule_json(),
            "duration": self.duration,
            "stop_when_h_bar_below": self.stop_when_h_bar_below,
            "numerics": numerics,
        }
        p = pt.protocol
        if isinstance(p, StabilityProtocol):
            # what the search computes: the bracket [rad/s] and the relative precision (the
            # schedule, duration and stop rule of a simulation run do not apply)
            out.update(schedule=None, duration=None,
                       protocol={"kind": "stability", "omega_range": [p.omega_lo, p.omega_hi],
                                 "target": p.target})
        return out

    @cached_property
    def run_key(self) -> str:
        return _run_key(self.physics())

    def _schedule_json(self) -> dict:
        s = self.schedule
        return {"omega_start": s.omega_start, "rate": s.rate, "omega_end": s.omega_end}

    def to_params(self) -> dict:
        """The JSON stored in `runs.params` (the store boundary)."""
        pt = self.point
        params = pt.to_json()
        p = pt.protocol
        if isinstance(p, BucklingTimeProtocol):
            sc = pt.scales
            params["protocol"] = {
                "kind": "buckling_time", "omega": self.omega, "omega_bar": self.omega_bar,
                "threshold": p.threshold, "duration": p.duration,
                "duration_bar": sc.t_bar(p.duration), "selection": p.selection,
                "selection_form": p.selection_form, "round": self.round,
                "adaptive": _adaptive_json(p.adaptive)}
        if self.level > 0:
            params["numerics"].update(nodes=self.n_nodes, n_nodes_estimate=self.n_nodes,
                                      edge_length=pt.rod.contour_length / (self.n_nodes - 1))
        if pt.richardson is not None:
            params["numerics"]["richardson"] = dict(pt.richardson.to_json(), level=self.level)
        params["schedule"] = (None if isinstance(p, StabilityProtocol)
                              else self._schedule_json())
        params["stop_when_h_bar_below"] = self.stop_when_h_bar_below
        params["coords"] = dict(pt.coords)
        return params

    def columns(self) -> dict:
        """The sweep columns of the `runs` row (omega NULL for a stability run: it spans a
        bracket, stored in params.protocol)."""
        pt = self.point
        stab = isinstance(pt.protocol, StabilityProtocol)
        return {"protocol_kind": self.kind, "omega": None if stab else self.omega,
                "omega_bar": None if stab else self.omega_bar,
                "wall_distance_ratio": pt.wall_distance_ratio,
                "pitch_ratio": pt.as_written.get("pitch_ratio",
                                                 pt.rod.pitch / pt.rod.axial_length),
                "radius_ratio": pt.as_written.get("radius_ratio",
                                                  pt.rod.helix_radius / pt.rod.axial_length)}

    def label(self) -> str:
        parts = [f"{k}={v!r}" for k, v in self.point.coords.items()]
        if self.kind == "buckling_time":
            parts.append(f"omega_bar={self.omega_bar:.6g}")
        elif self.kind == "stability":
            wb = self.point.scales.omega_bar
            parts.append(f"stability omega_bar in [{wb(self.point.protocol.omega_lo):.6g}, "
                         f"{wb(self.point.protocol.omega_hi):.6g}]")
        if self.point.richardson is not None:
            parts.append(f"N={self.n_nodes} (richardson level {self.level})")
        return ", ".join(parts) or "(single point)"


@dataclass(frozen=True)
class ResolvedExperiment:
    """A whole experiment file, resolved: its points in sweep order and every warning."""

    name: str
    description: str | None
    source: dict
    points: tuple[ResolvedPoint, ...]
    warnings: tuple[ConfigIssue, ...]
    filename: str | None = None

    def config_json(self) -> dict:
        """What the `experiments.config` column stores."""
        return {"source": self.source,
                "points": [{"index": p.index, "coords": p.coords, "params": p.to_json()}
                           for p in self.points],
                "warnings": [w.to_dict() for w in self.warnings]}
