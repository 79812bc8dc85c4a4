"""Resolve an experiment file into SI + normalized parameters, one set per sweep point.

Pipeline: YAML (loader) -> sweep points (sweep) -> pydantic validation (schema) ->
exactly-one-of pairs and cross-field physics checks (here) -> the typed, frozen
`ResolvedExperiment` / `ResolvedPoint` of helix_cli.config.resolved.
Every error is collected (not just the first) and raised as one `ConfigError`, each issue
naming the field path, the bad value, what is allowed, why, and the file line.

All nondimensional conversions go through `helix_cli.scales.Scales`.
"""

from __future__ import annotations

import dataclasses

import math
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from helix_cli.config import schema as S
from helix_cli.config.errors import ConfigError, ConfigIssue
from helix_cli.config.loader import LineMap, load_file, load_text
from helix_cli.config.resolved import (AdaptiveSettings, BucklingTimeProtocol, ConstantProtocol,
                                       OutputSettings, RampProtocol, ResolvedExperiment,
                                       ResolvedPoint, RichardsonSettings, StabilityProtocol)
from helix_cli.config.sweep import SweepPoint, expand
from helix_cli.physics.params import FluidParams, NumericsParams, RodParams, WallParams
from helix_cli.physics.rod.geometry import paper_node_count as _rod_paper_node_count
from helix_cli.scales import Scales

# A node closer than this many cross-section radii to the wall breaks the slender-body
# assumption w >> r0 (Sec. IV): warning.
WALL_CLEARANCE_R0 = 3.0
# Above this Reynolds number Re = rho_m omega r_h r0 / mu (Sec. II D) the Stokes limit is
# doubtful: warning. The paper stays below 2e-2.
REYNOLDS_WARN = 0.1
DEFAULT_SAMPLE_EVERY_BAR = 0.005

_SECTION_MODELS = {
    "rod": S.RodConfig, "fluid": S.FluidConfig, "wall": S.WallConfig,
    "numerics": S.NumericsConfig, "output": S.OutputConfig,
}
_PROTOCOL_MODELS = {"constant": S.ConstantProtocol, "ramp": S.RampProtocol,
                    "buckling_time": S.BucklingTimeProtocol}


# ----------------------------------------------------------------------------- helpers
class _Ctx:
    def __init__(self, lines: LineMap, point: SweepPoint, multi: bool):
        self.lines, self.point, self.multi = lines, point, multi
        self.errors: list[ConfigIssue] = []
        self.warnings: list[ConfigIssue] = []

    def line(self, path: tuple) -> int | None:
        for n in range(len(path), 0, -1):
            key = self.point.origin.get(tuple(path[:n]))
            if key is not None:
                return self.lines.line_of(("sweep", key))
        return self.lines.line_of(path)

    def _issue(self, path: tuple, value, allowed, reason, severity) -> ConfigIssue:
        return ConfigIssue(".".join(str(p) for p in path), value, allowed, reason,
                           self.line(path), self.point.label() if self.multi else None,
                           severity)

    def error(self, path, value, allowed, reason=""):
        self.errors.append(self._issue(tuple(path), value, allowed, reason, "error"))

    def warn(self, path, value, allowed, reason=""):
        self.warnings.append(self._issue(tuple(path), value, allowed, reason, "warning"))


def _clean_loc(loc: tuple) -> tuple:
    out = []
    for i, part in enumerate(loc):
        if i == 1 and loc[0] == "protocol" and part in S.PROTOCOL_KINDS:
            continue  # discriminator tag inserted by pydantic
        if isinstance(part, str) and ("[" in part or "-" in part or part in
                                      ("int", "float", "str", "bool", "list", "dict")):
            continue  # union member tag
        out.append(part)
    return tuple(out)


def _allowed_keys(loc: tuple, data: dict) -> str:
    if len(loc) == 1:
        return "keys " + ", ".join(S.ExperimentConfig.model_fields)
    section = loc[0]
    model = _SECTION_MODELS.get(section)
    if section == "protocol":
        kind = (data.get("protocol") or {}).get("kind")
        model = _PROTOCOL_MODELS.get(kind)
    if section == "protocol" and len(loc) == 3 and loc[1] in ("omega_range", "omega_bar_range"):
        model = S.OmegaRange
    if section == "protocol" and len(loc) == 3 and loc[1] == "adaptive":
        model = S.AdaptiveConfig
    if section == "numerics" and len(loc) == 3 and loc[1] == "richardson":
        model = S.RichardsonConfig
    if model is None:
        return "known keys only"
    return "keys " + ", ".join(model.model_fields)


def _pydantic_issues(exc: ValidationError, ctx: _Ctx) -> None:
    data = ctx.point.data
    merged: dict[tuple, tuple] = {}
    for err in exc.errors():
        loc = _clean_loc(tuple(err["loc"]))
        typ = err["type"]
        value = err.get("input")
        if typ == "extra_forbidden":
            ctx.error(loc, value, _allowed_keys(loc, data), "unknown key")
        elif typ == "missing":
            ctx.error(loc, None, "a value", "required field is missing")
        elif typ == "union_tag_invalid" or (loc == ("protocol",) and "tag" in typ):
            ctx.error(loc + ("kind",), (value or {}).get("kind") if isinstance(value, dict)
                      else value, " | ".join(S.PROTOCOL_KINDS), "unknown protocol kind")
        else:
            allowed = err["msg"].replace("Input should be ", "")
            prev = merged.get(loc)
            if prev is not None:  # several members of a union rejected the same value
                prev[1].append(allowed)
            else:
                merged[loc] = (value, [allowed])
    for loc, (value, allowed) in merged.items():
        ctx.error(loc, value, " or ".join(allowed), "")


def _pair(ctx: _Ctx, model, section: str, dim: str, norm: str, required: bool):
    """Exactly one of (dim, norm). Returns (which, value) or (None, None)."""
    a, b = getattr(model, dim, None), getattr(model, norm, None)
    if a is not None and b is not None:
        ctx.error((section, norm), b, f"exactly one of {section}.{dim} or {section}.{norm}",
                  f"both given ({section}.{dim} = {a!r})")
        return None, None
    if a is None and b is None:
        if required:
            ctx.error((section, norm), None, f"one of {section}.{dim} or {section}.{norm}",
                      "required: give the dimensional or the normalized form")
        return None, None
    return (dim, a) if a is not None else (norm, b)


# ------------------------------------------------------------------------- sections
def _resolve_rod(ctx: _Ctx, rc: S.RodConfig):
    E = rc.young_modulus
    l = rc.axial_length
    r0 = rc.cross_section_radius
    which, v = _pair(ctx, rc, "rod", "shear_modulus", "poisson_ratio", True)
    G = nu = None
    if which == "shear_modulus":
        G = v
        nu = E / (2.0 * G) - 1.0
    elif which == "poisson_ratio":
        nu = v
        G = E / (2.0 * (1.0 + nu))
    which, v = _pair(ctx, rc, "rod", "pitch", "pitch_ratio", True)
    pitch = None if which is None else (v if which == "pitch" else v * l)
    which, v = _pair(ctx, rc, "rod", "helix_radius", "radius_ratio", True)
    r_h = None if which is None else (v if which == "helix_radius" else v * l)
    rh_path = ("rod", which or "radius_ratio")
    if r_h is not None and r0 >= r_h:
        ctx.error(("rod", "cross_section_radius"), r0, f"< helix radius r_h = {r_h:.6g} m",
                  "r0 >= r_h: the centreline cannot wind around the axis (self-intersection)")
    if pitch is not None and pitch <= 2.0 * r0:
        ctx.error(("rod", "pitch" if rc.pitch is not None else "pitch_ratio"),
                  rc.pitch if rc.pitch is not None else rc.pitch_ratio,
                  f"pitch > 2 r0 = {2 * r0:.6g} m", "neighbouring turns would interpenetrate")
    if G is None or pitch is None or r_h is None:
        return None, None, rh_path
    rod = RodParams(young_modulus=E, shear_modulus=G, density=rc.density,
                    cross_section_radius=r0, axial_length=l, pitch=pitch, helix_radius=r_h,
                    handedness=rc.handedness)
    return rod, nu, rh_path


def _resolve_wall(ctx: _Ctx, wc: S.WallConfig | None, rod: RodParams | None,
                  rh_path) -> WallParams | None:
    """The wall plane and D. The rod's axis is placed at distance D from the plane along its
    normal (WallParams), so the normal must be perpendicular to the helix axis x."""
    if wc is None:
        return None
    which, v = _pair(ctx, wc, "wall", "distance", "distance_ratio", True)
    n = np.asarray(wc.normal, dtype=float)
    norm = float(np.linalg.norm(n))
    if norm == 0.0:
        ctx.error(("wall", "normal"), list(wc.normal), "a non-zero vector", "")
        return None
    n = n / norm
    if abs(n[0]) > 1e-9:
        ctx.error(("wall", "normal"), list(wc.normal), "a normal perpendicular to x, e.g. "
                  "[0, 0, 1]", "the helix axis (x) must be parallel to the wall: D is the "
                  "distance from the axis to the plane")
        return None
    if which is None or rod is None:
        return None
    l = rod.axial_length
    D = v if which == "distance" else v * l
    path = ("wall", which)
    r_h, r0 = rod.helix_radius, rod.cross_section_radius
    if D <= r_h:
        ctx.error(path, v, f"D > r_h = {r_h:.6g} m (D_bar > {r_h / l:.6g})",
                  f"D = {D:.6g} m <= r_h: the rod would cross the wall")
    elif D - r_h < WALL_CLEARANCE_R0 * r0:
        ctx.warn(path, v, f"D - r_h >= {WALL_CLEARANCE_R0:g} r0 = {WALL_CLEARANCE_R0 * r0:.6g} m",
                 f"the closest node is {(D - r_h) / r0:.3g} r0 from the wall; slender-body "
                 "theory assumes w >> r0 (Sec. IV)")
    return WallParams(point=tuple(float(x) for x in wc.point),
                      normal=tuple(float(x) for x in n), distance=D)


def _time_pair(ctx, pc, scales: Scales, dim: str, norm: str, required: bool):
    which, v = _pair(ctx, pc, "protocol", dim, norm, required)
    if which is None:
        return None
    return v if which == dim else scales.t(v)


def _omega_pair(ctx, pc, scales: Scales, dim: str, norm: str, required: bool):
    which, v = _pair(ctx, pc, "protocol", dim, norm, required)
    if which is None:
        return None
    return v if which == dim else scales.omega(v)


def _resolve_protocol(ctx: _Ctx, pc, scales: Scales):
    """The typed protocol (helix_cli.config.resolved) or None after an error."""
    if isinstance(pc, S.ConstantProtocol):
        w = _omega_pair(ctx, pc, scales, "omega", "omega_bar", True)
        T = _time_pair(ctx, pc, scales, "duration", "duration_bar", True)
        if w is None or T is None:
            return None
        return ConstantProtocol(omega=w, duration=T)
    if isinstance(pc, S.RampProtocol):
        w0 = _omega_pair(ctx, pc, scales, "omega_start", "omega_bar_start", False) or 0.0
        w1 = _omega_pair(ctx, pc, scales, "omega_end", "omega_bar_end", False)
        which, v = _pair(ctx, pc, "protocol", "rate", "rate_bar", True)
        # d omega_bar / d t_bar = rate T^2, so rate = omega(rate_bar) / t(1).
        rate = None if which is None else (v if which == "rate" else
                                           scales.omega(v) / scales.t(1.0))
        T = _time_pair(ctx, pc, scales, "duration", "duration_bar", False)
        if w1 is not None and w1 <= w0:
            ctx.error(("protocol", "omega_end" if pc.omega_end is not None else "omega_bar_end"),
                      pc.omega_end if pc.omega_end is not None else pc.omega_bar_end,
                      f"> omega_start = {w0:.6g} rad/s", "a ramp goes up")
            return None
        if rate is None:
            return None
        if T is None:
            if w1 is None:
                ctx.error(("protocol", "duration_bar"), None,
                          "protocol.duration(_bar), or protocol.omega_end(_bar) to derive it",
                          "a ramp needs a length")
                return None
            T = (w1 - w0) / rate
        return RampProtocol(omega_start=w0, rate=rate, omega_end=w1, duration=T)
    if isinstance(pc, S.BucklingTimeProtocol):
        given = [(k, getattr(pc, k)) for k in ("omegas", "omega_bars", "omega_range",
                                               "omega_bar_range") if getattr(pc, k) is not None]
        T = _time_pair(ctx, pc, scales, "duration", "duration_bar", True)
        if len(given) != 1:
            ctx.error(("protocol", given[1][0] if len(given) > 1 else "omega_bars"),
                      [k for k, _ in given], "exactly one of protocol.omegas, omega_bars, "
                      "omega_range, omega_bar_range", "the set of omega values to run")
            return None
        key, val = given[0]
        if key.endswith("range"):
            if val.max < val.min:
                ctx.error(("protocol", key, "max"), val.max, f">= min = {val.min}", "")
                return None
            if val.count > 1 and val.max == val.min:
                ctx.error(("protocol", key, "count"), val.count, "1 when min == max", "")
                return None
            # Round 0 of the adaptive choice (helix_cli.analysis.adaptive), or the whole set
            # with `adaptive: {enabled: false}`.
            if val.spacing == "geometric" and val.min <= 0:
                ctx.error(("protocol", key, "min"), val.min, "> 0 with spacing: geometric", "")
                return None
            space = np.geomspace if val.spacing == "geometric" else np.linspace
            values = [float(x) for x in space(val.min, val.max, val.count)]
            selection = {"range": {"min": val.min, "max": val.max, "count": val.count,
                                   "spacing": val.spacing}}
        else:
            if not val:
                ctx.error(("protocol", key), val, "a non-empty list", "")
                return None
            values = [float(x) for x in val]
            selection = {"list": values}
        normalized = "bar" in key
        omegas = [scales.omega(x) for x in values] if normalized else values
        if T is None:
            return None
        ad = pc.adaptive
        enabled = key.endswith("range") if ad is None else ad.enabled
        adaptive = None
        if enabled:
            ad = ad or S.AdaptiveConfig()
            if key.endswith("range"):
                span = (val.min, val.max)
                span = tuple(scales.omega(x) for x in span) if normalized else span
            else:  # a list: search up to twice its span around it
                span = (0.5 * min(omegas), 2.0 * max(omegas))
            adaptive = AdaptiveSettings(target_ci=ad.target_ci, per_round=ad.per_round,
                                        max_rounds=ad.max_rounds, below=tuple(ad.below),
                                        omega_min=span[0], omega_max=span[1])
        return BucklingTimeProtocol(selection_form=key, selection=selection,
                                    omegas=tuple(omegas), threshold=pc.threshold, duration=T,
                                    adaptive=adaptive)
    if isinstance(pc, S.StabilityProtocol):
        given = [k for k in ("omega_range", "omega_bar_range") if getattr(pc, k) is not None]
        if len(given) != 1:
            ctx.error(("protocol", given[1] if given else "omega_bar_range"), given,
                      "exactly one of protocol.omega_range, omega_bar_range",
                      "the bracket of the omega_b search")
            return None
        key = given[0]
        val = getattr(pc, key)
        if val.max <= val.min:
            ctx.error(("protocol", key, "max"), val.max, f"> min = {val.min}", "a bracket")
            return None
        lo, hi = ((scales.omega(val.min), scales.omega(val.max)) if key == "omega_bar_range"
                  else (val.min, val.max))
        return StabilityProtocol(selection_form=key, omega_lo=lo, omega_hi=hi,
                                 target=pc.target)
    return None


def _resolve_numerics(ctx: _Ctx, nc: S.NumericsConfig, rod: RodParams | None,
                      scales: Scales | None) -> tuple[NumericsParams, int | None]:
    """(NumericsParams, N the rod will have or None without a rod)."""
    if nc.force_basis not in S.FORCE_BASES:
        ctx.error(("numerics", "force_basis"), nc.force_basis, " | ".join(S.FORCE_BASES),
                  "unknown reduced basis of the force inversion (Sec. S1)")
    dt_given = nc.dt if nc.dt not in (None, "auto") else None
    if dt_given is not None and nc.dt_bar is not None:
        ctx.error(("numerics", "dt_bar"), nc.dt_bar, "exactly one of numerics.dt or "
                  "numerics.dt_bar", f"both given (numerics.dt = {nc.dt!r})")
    dt = dt_given if dt_given is not None else (
        scales.t(nc.dt_bar) if (nc.dt_bar is not None and scales is not None) else None)
    num = NumericsParams(
        n_nodes=None if nc.nodes == "auto" else nc.nodes, dt=dt, coupling=nc.coupling,
        hydrodynamics=nc.hydrodynamics, force_basis=nc.force_basis,
        reduced_ratio=nc.reduced_ratio, clamp_frame=nc.clamp_frame, newton_tol=nc.newton_tol,
        max_newton_iter=nc.max_newton_iter, dt_min_factor=nc.dt_min_factor,
        self_image=nc.self_image, local_term=nc.local_term,
        rotational_drag=nc.rotational_drag,
        contact_distance_ratio=nc.contact_distance_ratio,
        contact_rest_gap_ratio=nc.contact_rest_gap_ratio,
        contact_min_gap_ratio=nc.contact_min_gap_ratio, rss_blob_ratio=nc.rss_blob_ratio,
        rss_subdivisions=nc.rss_subdivisions, lsbt_image_floor=nc.lsbt_image_floor,
        rss_form=nc.rss_form)
    if not nc.contact_min_gap_ratio <= nc.contact_rest_gap_ratio < nc.contact_distance_ratio:
        ctx.error(("numerics", "contact_rest_gap_ratio"), nc.contact_rest_gap_ratio,
                  f"contact_min_gap_ratio ({nc.contact_min_gap_ratio!r}) <= value < "
                  f"contact_distance_ratio ({nc.contact_distance_ratio!r})",
                  "the barrier must carry its reference load inside the contact distance")
    if nc.hydrodynamics != "rss":
        for field, default in (("rss_blob_ratio", S.DEFAULT_RSS_BLOB_RATIO),
                               ("rss_subdivisions", 1), ("rss_form", "points")):
            if getattr(nc, field) != default:
                ctx.warn(("numerics", field), getattr(nc, field),
                         "only with numerics.hydrodynamics: rss",
                         f"has no effect with hydrodynamics {nc.hydrodynamics!r}")
    if nc.hydrodynamics != "lsbt" and nc.lsbt_image_floor != 0.0:
        ctx.warn(("numerics", "lsbt_image_floor"), nc.lsbt_image_floor,
                 "only with numerics.hydrodynamics: lsbt",
                 f"has no effect with hydrodynamics {nc.hydrodynamics!r}")
    if rod is None:
        return num, None
    L = rod.contour_length
    n = paper_node_count(rod) if nc.nodes == "auto" else nc.nodes
    if nc.nodes != "auto" and L / (nc.nodes - 1) < rod.cross_section_radius:
        ctx.warn(("numerics", "nodes"), nc.nodes,
                 f"<= {int(L / rod.cross_section_radius) + 1} for Delta >= r0",
                 "edges shorter than r0: slender-body discretisation (Eq. 9) breaks down")
    if nc.hydrodynamics == "rss" and nc.rss_form == "segments" and nc.rss_subdivisions != 1:
        ctx.warn(("numerics", "rss_subdivisions"), nc.rss_subdivisions,
                 "only with numerics.rss_form: points",
                 "regularized Stokeslet segments integrate each edge exactly")
    if nc.hydrodynamics == "rss" and nc.rss_form == "points":
        delta = L / (n - 1)
        eps = nc.rss_blob_ratio * rod.cross_section_radius
        if delta / nc.rss_subdivisions > RSS_MAX_SPACING * eps:
            need = math.ceil(delta / (RSS_MAX_SPACING * eps))
            ctx.warn(("numerics", "rss_subdivisions"), nc.rss_subdivisions,
                     f">= {need} for {n} nodes (or nodes >= "
                     f"{math.ceil(L / (RSS_MAX_SPACING * eps)) + 1})",
                     f"edge length / subdivisions = {delta / nc.rss_subdivisions:.3g} m > "
                     f"{RSS_MAX_SPACING} x the blob size {eps:.3g} m: the blobs underresolve the "
                     "rod (one blob per node: the rigid helix's thrust is 32 % low at "
                     "2.5 eps; docs/model.md)")
    return num, n


def _resolve_richardson(ctx: _Ctx, cfg: S.RichardsonConfig | None, kind: str | None,
                        n: int | None) -> RichardsonSettings | None:
    """numerics.richardson -> the node counts of the levels (None = off). The levels keep the
    edge count ratio: (N_k - 1) = round(ratio^k (N - 1))."""
    if cfg is None:
        return None
    value = cfg.model_dump()
    if kind is not None and kind != "constant":
        ctx.error(("numerics", "richardson"), value, "false with protocol.kind "
                  f"{kind!r} (only protocol.kind constant)",
                  "the Richardson estimate extrapolates the steady observables of a "
                  "constant-omega run")
        return None
    if n is None:
        return None
    nodes = tuple(int(round(cfg.ratio ** k * (n - 1))) + 1 for k in range(cfg.levels))
    if any(b <= a for a, b in zip(nodes, nodes[1:])):
        ctx.error(("numerics", "richardson", "ratio"), cfg.ratio,
                  f"a ratio that makes distinct node counts from N = {n}",
                  f"the levels would have N = {list(nodes)}")
        return None
    return RichardsonSettings(nodes=nodes, ratio=cfg.ratio, order=cfg.order)


# hydrodynamics rss: largest (edge length / subdivisions) / blob size without a warning (docs/model.md: the
# rigid-helix thrust is within 1 % of its converged value at Delta = eps, 3 % at 1.25 eps).
RSS_MAX_SPACING = 1.2


def paper_node_count(rod: RodParams) -> int:
    """N for the paper's edge rule Delta = r0 sqrt(e) (Eq. 9), as the rod module applies it
    for `nodes: auto`."""
    return max(5, _rod_paper_node_count(rod))


def _resolve_output(ctx: _Ctx, oc: S.OutputConfig, scales: Scales | None,
                    duration: float | None) -> OutputSettings | None:
    def pair(dim, norm, default_bar):
        which, v = _pair(ctx, oc, "output", dim, norm, False)
        if which is None:
            v, which = default_bar, norm
        if v is None or scales is None:
            return None
        return v if which == dim else scales.t(v)
    se = pair("sample_every", "sample_every_bar", DEFAULT_SAMPLE_EVERY_BAR)
    sn = pair("snapshot_every", "snapshot_every_bar", None)
    if duration is not None and se is not None and se > duration:
        ctx.warn(("output", "sample_every_bar" if oc.sample_every is None else "sample_every"),
                 oc.sample_every_bar if oc.sample_every is None else oc.sample_every,
                 f"<= duration = {duration:.6g} s", "the run would record only its endpoints")
    if se is None:
        return None
    return OutputSettings(sample_every=se, snapshot_every=sn,
                          buckling_threshold=oc.buckling_threshold,
                          steady_fraction=oc.steady_fraction)


# ------------------------------------------------------------------------------ api
def resolve_point(point: SweepPoint, lines: LineMap, multi: bool = False):
    """Validate and resolve one sweep point. Returns (ResolvedPoint | None, errors, warnings)."""
    rp, _, errors, warnings = _resolve_point(point, lines, multi)
    return rp, errors, warnings


def _resolve_point(point: SweepPoint, lines: LineMap, multi: bool):
    """(ResolvedPoint | None, ExperimentConfig | None, errors, warnings)."""
    ctx = _Ctx(lines, point, multi)
    try:
        cfg = S.ExperimentConfig.model_validate(point.data)
    except ValidationError as exc:
        _pydantic_issues(exc, ctx)
        return None, None, ctx.errors, ctx.warnings
    rod, nu, rh_path = _resolve_rod(ctx, cfg.rod)
    fluid = FluidParams(viscosity=cfg.fluid.viscosity, density=cfg.fluid.density,
                        gravity=cfg.fluid.gravity)
    scales = None if rod is None else Scales(EI=rod.EI, axial_length=rod.axial_length,
                                             viscosity=fluid.viscosity)
    wall = _resolve_wall(ctx, cfg.wall, rod, rh_path)
    proto = _resolve_protocol(ctx, cfg.protocol, scales) if scales is not None else None
    numerics, n_nodes = _resolve_numerics(ctx, cfg.numerics, rod, scales)
    # contact switches are written under wall/rod but travel with the numerics
    numerics = dataclasses.replace(
        numerics, wall_contact=True if cfg.wall is None else cfg.wall.contact,
        self_contact=True if cfg.rod is None else cfg.rod.self_contact,
        # without a wall the image floor changes nothing: keep it out of the run_key
        lsbt_image_floor=numerics.lsbt_image_floor if wall is not None else 0.0)
    output = _resolve_output(ctx, cfg.output, scales, proto and proto.duration)
    richardson = _resolve_richardson(ctx, cfg.numerics.richardson, cfg.protocol.kind, n_nodes)
    re = None
    if rod is not None and proto is not None:
        re = fluid.density * proto.omega_max * rod.helix_radius * rod.cross_section_radius \
            / fluid.viscosity
        if re > REYNOLDS_WARN:
            ctx.warn(("protocol", "omega"), proto.omega_max, f"Re <= {REYNOLDS_WARN}",
                     f"Re = rho_m omega r_h r0 / mu = {re:.3g}: outside the Stokes limit")
    if ctx.errors or rod is None or proto is None or output is None:
        return None, cfg, ctx.errors, ctx.warnings
    # Keep the numbers the user wrote (l * ratio / l is not always the ratio in floats).
    as_written = {k: getattr(cfg.rod, k) for k in ("pitch_ratio", "radius_ratio", "poisson_ratio")
                  if getattr(cfg.rod, k) is not None}
    if cfg.wall is not None and cfg.wall.distance_ratio is not None:
        as_written["distance_ratio"] = cfg.wall.distance_ratio
    rp = ResolvedPoint(index=point.index, coords=dict(point.coords), rod=rod, fluid=fluid,
                       wall=wall, protocol=proto, numerics=numerics, output=output,
                       scales=scales, poisson_ratio=nu, n_nodes=n_nodes, reynolds_max=re,
                       as_written=as_written, warnings=tuple(ctx.warnings),
                       richardson=richardson)
    return rp, cfg, ctx.errors, ctx.warnings


def _dedupe(issues: list[ConfigIssue]) -> list[ConfigIssue]:
    seen, out = set(), []
    for i in issues:
        k = (i.path, repr(i.value), i.reason, i.severity)
        if k not in seen:
            seen.add(k)
            out.append(i)
    return out


def resolve_data(data: dict, lines: LineMap | None = None,
                 filename: str | None = None) -> ResolvedExperiment:
    """Resolve parsed YAML data. Raises ConfigError listing every error."""
    lines = lines or LineMap()
    try:
        points = expand(data, lines)
    except ConfigError as exc:
        exc.filename = filename
        raise
    multi = len(points) > 1
    resolved, errors, warnings = [], [], []
    first = None
    for sp in points:
        rp, cfg, errs, warns = _resolve_point(sp, lines, multi)
        first = first or cfg
        errors += errs
        warnings += warns
        if rp is not None:
            resolved.append(rp)
    if errors:
        raise ConfigError(_dedupe(errors), filename)
    return ResolvedExperiment(first.name, first.description, data, tuple(resolved),
                              tuple(_dedupe(warnings)), filename)


def resolve_text(text: str, filename: str | None = None) -> ResolvedExperiment:
    data, lines = load_text(text, filename)
    return resolve_data(data, lines, filename)


def resolve_file(path: str | Path) -> ResolvedExperiment:
    data, lines = load_file(path)
    return resolve_data(data, lines, str(path))


def fmt(x: Any) -> str:
    """Compact number formatting for tables."""
    if isinstance(x, float):
        if x == 0.0 or not math.isfinite(x):
            return str(x)
        return f"{x:.6g}"
    return str(x)
