"""Pydantic v2 models of an experiment file (the public YAML contract, issue 2).

Every model forbids unknown keys. The models check types and single-field ranges only;
the exactly-one-of pairs (dimensional vs normalized) and the cross-field physical checks
(r0 < r_h, D > r_h, ...) live in `helix_cli.config.resolve`, which reports them with the
field path and the file line.

Units: SI throughout (Pa, kg/m^3, m, Pa s, rad/s, s). `*_bar` fields are the paper's
normalized forms (Eqs. 21-23): omega_bar = omega mu l^4/EI, t_bar = t EI/(mu l^4),
D_bar = D/l; ratios (pitch_ratio = lambda/l, radius_ratio = r_h/l) are dimensionless.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator

from helix_cli.physics.params import (COUPLINGS, DEFAULT_RSS_BLOB_RATIO, FORCE_BASES,  # noqa: F401
                                      HYDRODYNAMICS)
CLAMP_FRAMES: tuple[str, ...] = ("rigid", "parallel")
PROTOCOL_KINDS: tuple[str, ...] = ("constant", "ramp", "buckling_time", "stability")

# Exactly-one-of pairs, (section, dimensional field, normalized field, required?).
# The sweep expander uses this table to drop the partner of a swept field.
PAIRS: tuple[tuple[str, str, str, bool], ...] = (
    ("rod", "shear_modulus", "poisson_ratio", True),
    ("rod", "pitch", "pitch_ratio", True),
    ("rod", "helix_radius", "radius_ratio", True),
    ("wall", "distance", "distance_ratio", True),
    ("protocol", "omega", "omega_bar", False),
    ("protocol", "duration", "duration_bar", False),
    ("protocol", "omega_start", "omega_bar_start", False),
    ("protocol", "omega_end", "omega_bar_end", False),
    ("protocol", "rate", "rate_bar", False),
    ("protocol", "omegas", "omega_bars", False),
    ("protocol", "omega_range", "omega_bar_range", False),
    ("numerics", "dt", "dt_bar", False),
    ("output", "sample_every", "sample_every_bar", False),
    ("output", "snapshot_every", "snapshot_every_bar", False),
)

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegFloat = Annotated[float, Field(ge=0)]


class _Strict(BaseModel):
    """Unknown keys are errors; types are strict (a physics config must not coerce:
    `true` is not 1 Pa s, "100" is not 100 nodes; an int is accepted where a float is
    asked); numbers must be finite (.inf and .nan are errors)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=False, strict=True,
                              allow_inf_nan=False)


class RodConfig(_Strict):
    """Stress-free helical rod (Sec. II D)."""

    young_modulus: PositiveFloat = Field(description="E [Pa]")
    poisson_ratio: float | None = Field(
        None, gt=-1.0, le=0.5, description="nu [-]; G = E / (2 (1 + nu)). Or shear_modulus.")
    shear_modulus: PositiveFloat | None = Field(None, description="G [Pa]. Or poisson_ratio.")
    density: PositiveFloat = Field(description="rho_r [kg/m^3]")
    cross_section_radius: PositiveFloat = Field(description="r0 [m]")
    axial_length: PositiveFloat = Field(description="l [m], along the helix axis")
    pitch_ratio: PositiveFloat | None = Field(None, description="lambda / l [-]. Or pitch.")
    pitch: PositiveFloat | None = Field(None, description="lambda [m]. Or pitch_ratio.")
    radius_ratio: PositiveFloat | None = Field(None, description="r_h / l [-]. Or helix_radius.")
    helix_radius: PositiveFloat | None = Field(None, description="r_h [m]. Or radius_ratio.")
    handedness: Literal["right", "left"] = Field("right", description="helix chirality")
    self_contact: bool = Field(
        True, description="barrier contact between non-adjacent edges of the rod (capsules of "
                          "radius r0; docs/model.md, Contact)")


class FluidConfig(_Strict):
    """Newtonian fluid."""

    viscosity: PositiveFloat = Field(description="mu [Pa s]")
    density: PositiveFloat = Field(description="rho_m [kg/m^3] (buoyancy)")
    gravity: NonNegFloat = Field(
        9.81, description="g [m/s^2]; the net weight acts along +x, the helix axis, away "
                          "from the clamp (the rod hangs from the motor, Sec. III)")


class WallConfig(_Strict):
    """No-slip plane wall. D is the distance from the helix axis to the wall."""

    distance: PositiveFloat | None = Field(None, description="D [m]. Or distance_ratio.")
    distance_ratio: PositiveFloat | None = Field(None, description="D_bar = D / l [-]. Or distance.")
    # strict=False on the tuple only: a YAML list is accepted; its items stay strict.
    normal: tuple[float, float, float] = Field(
        (0.0, 0.0, 1.0), strict=False,
        description="unit normal into the fluid (default +z, the paper's wall)")
    point: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), strict=False,
        description="a point on the wall [m] (default origin: wall z = 0)")
    contact: bool = Field(
        True, description="barrier contact of the rod's surface with the wall (docs/model.md, "
                          "Contact); false = no contact model: the run stops when a node comes "
                          "closer than r0 to the wall (stopped = 'wall_contact')")


class ConstantProtocol(_Strict):
    """Fixed clamp angular velocity for a duration."""

    kind: Literal["constant"]
    omega: NonNegFloat | None = Field(None, description="omega [rad/s]. Or omega_bar.")
    omega_bar: NonNegFloat | None = Field(None, description="omega mu l^4 / EI [-] (Eq. 21)")
    duration: PositiveFloat | None = Field(None, description="simulated time [s]. Or duration_bar.")
    duration_bar: PositiveFloat | None = Field(None, description="t_bar = t EI / (mu l^4) (Eq. 23)")


class RampProtocol(_Strict):
    """omega(t) = omega_start + rate t, capped at omega_end (Sec. S4)."""

    kind: Literal["ramp"]
    omega_start: NonNegFloat | None = Field(None, description="[rad/s], default 0")
    omega_bar_start: NonNegFloat | None = None
    omega_end: NonNegFloat | None = Field(None, description="[rad/s], cap (optional)")
    omega_bar_end: NonNegFloat | None = None
    rate: PositiveFloat | None = Field(None, description="d omega / dt [rad/s^2]")
    rate_bar: PositiveFloat | None = Field(None, description="d omega_bar / d t_bar [-]")
    duration: PositiveFloat | None = Field(
        None, description="[s]; default: time to reach omega_end")
    duration_bar: PositiveFloat | None = None


class OmegaRange(_Strict):
    """count values from min to max (inclusive), evenly or geometrically spaced."""

    min: NonNegFloat
    max: NonNegFloat
    count: int = Field(ge=1, le=10_000)  # 10^4: helix_cli.config.limits.MAX_POINTS
    spacing: Literal["linear", "geometric"] = Field(
        "linear", description="geometric: constant ratio (min > 0), for ranges over decades")


class AdaptiveConfig(_Strict):
    """Automatic omega choice around the first estimate of omega_b (helix_cli.analysis.adaptive).

    After the runs of the list/range (round 0), each round fits Eq. S6 and adds runs near the
    threshold until the 95 % half-width of omega_b is <= target_ci x omega_b, plus steady runs
    at omega_b (1 - b) for F_M. Never part of a run's identity (run_key)."""

    enabled: bool = Field(True, description="false: run only the given list/range")
    target_ci: float = Field(0.005, gt=0, lt=1, description="95 % half-width / omega_b")
    per_round: int = Field(4, ge=1, le=64, description="omega values added per round")
    max_rounds: int = Field(4, ge=0, le=50, description="refinement rounds after round 0")
    below: list[Annotated[float, Field(gt=0, lt=1)]] = Field(
        [0.02, 0.05], description="F_M runs at omega_b (1 - b) for each b")


class BucklingTimeProtocol(_Strict):
    """One constant-omega run per omega, each stopped at h_bar <= threshold (Sec. S4).
    With a range (or an `adaptive` block) the omega set is refined automatically."""

    kind: Literal["buckling_time"]
    omegas: list[NonNegFloat] | None = Field(None, description="explicit list [rad/s]")
    omega_bars: list[NonNegFloat] | None = Field(None, description="explicit list, normalized")
    omega_range: OmegaRange | None = Field(None, description="{min, max, count} [rad/s]")
    omega_bar_range: OmegaRange | None = Field(None, description="{min, max, count}, normalized")
    threshold: float = Field(0.9, gt=0, lt=1, description="stop when h_bar <= threshold")
    duration: PositiveFloat | None = Field(None, description="longest run [s]")
    duration_bar: PositiveFloat | None = None
    adaptive: AdaptiveConfig | None = Field(
        None, description="automatic refinement; default: on for a range, off for a list")


class OmegaBracket(_Strict):
    """A bracket [min, max] for the search of omega_b."""

    min: PositiveFloat
    max: PositiveFloat


class StabilityProtocol(_Strict):
    """omega_b as the loss of stability of the unbuckled periodic orbit: Floquet multipliers
    of the period map and Brent's method on the growth rate (helix_cli.stability)."""

    kind: Literal["stability"]
    omega_range: OmegaBracket | None = Field(None, description="bracket [rad/s]. Or omega_bar_range.")
    omega_bar_range: OmegaBracket | None = Field(None, description="bracket, normalized")
    target: float = Field(1e-3, gt=0, lt=0.1, description="relative precision of omega_b")


Protocol = Annotated[
    Union[ConstantProtocol, RampProtocol, BucklingTimeProtocol, StabilityProtocol],
    Field(discriminator="kind")
]


# numerics.richardson: the default edge-count ratio between levels and number of levels. Three
# levels because no one order holds for every observable (measured p from 0.8 to 3.6 at N =
# 100-400; docs/validation.md "Convergence in N and dt"): the order is observed per
# observable. Levels 100, 141, 199 cost about 1 + 1.7 + 2.6 = 5.3 runs of N = 100.
RICHARDSON_RATIO = 2.0 ** 0.5
RICHARDSON_LEVELS = 3


class RichardsonConfig(_Strict):
    """Converged steady observables by Richardson extrapolation in N (docs/analysis.md
    "Converged observables"): the point runs at N, r N (and r^2 N with levels: 3)."""

    levels: Literal[2, 3] = Field(
        RICHARDSON_LEVELS,
        description="runs per point: 3 (the order p observed per observable) or 2 (p = "
                    "`order` assumed; cheaper, not checked)")
    ratio: float = Field(
        RICHARDSON_RATIO, gt=1.1, le=4,
        description="edge-count ratio r between consecutive levels: (N' - 1) = r (N - 1)")
    order: float = Field(
        2.0, ge=0.5, le=4,
        description="order p assumed with 2 levels (and with 3 that show none, flagged "
                    "not_asymptotic)")


class NumericsConfig(_Strict):
    """Discretisation and solver choices (-> helix_cli.physics.params.NumericsParams)."""

    nodes: Annotated[int, Field(ge=5)] | Literal["auto"] = Field(
        "auto", description="N >= 5, or 'auto' = the paper's edge rule Delta = r0 sqrt(e) (Eq. 9)")
    dt: PositiveFloat | Literal["auto"] | None = Field(
        None, description="time step [s] or 'auto' (default). Or dt_bar.")
    dt_bar: PositiveFloat | None = Field(None, description="dt EI / (mu l^4)")
    coupling: Literal["implicit", "explicit"] = "implicit"
    hydrodynamics: Literal["lsbt", "rft", "rss"] = "lsbt"
    force_basis: str = Field("hat", description=f"one of {list(FORCE_BASES)}")
    reduced_ratio: float = Field(1.0 / 3.0, gt=0, le=1, description="N*/N (Sec. S1)")
    clamp_frame: Literal["rigid", "parallel"] = "rigid"
    newton_tol: PositiveFloat = Field(1e-8, description="relative to EI / l^2")
    max_newton_iter: int = Field(25, ge=1)
    dt_min_factor: float = Field(1e-3, gt=0, le=1)
    self_image: bool = Field(True, description="include a node's own wall image (Sec. II C)")
    rotational_drag: bool = Field(
        False, description="viscous torque 4 pi mu r0^2 per unit length on the spin of the rod "
                           "about its own centreline (absent from LSBT and the paper)")
    local_term: Literal["consistent", "paper"] = Field(
        "consistent", description="Lighthill's local term: 'consistent' (the discrete form of "
                                  "Eq. 8, converges in N) or 'paper' (Eq. 12 as printed)")
    contact_distance_ratio: float = Field(
        0.5, gt=0, le=2, description="d_hat / r0: contact acts at gaps below d_hat")
    contact_rest_gap_ratio: float = Field(
        0.1, gt=0, description="d_ref / r0: gap at which the contact barrier carries the "
                               "reference load (net weight or rim-speed drag per length); "
                               "< contact_distance_ratio")
    contact_min_gap_ratio: float = Field(
        0.01, gt=0, description="d_min / r0: below it the barrier is its C2 quadratic "
                                "extension (finite force at d <= 0); <= contact_rest_gap_ratio")
    rss_blob_ratio: float = Field(
        DEFAULT_RSS_BLOB_RATIO, gt=0, le=100,
        description="hydrodynamics 'rss': blob size eps = rss_blob_ratio * r0 (default sqrt(e): "
                    "the slender-body drag of a cylinder of radius r0)")
    rss_subdivisions: int = Field(
        1, ge=1, le=64,
        description="hydrodynamics 'rss': sub-intervals per edge of the line quadrature of the "
                    "regularized Stokeslets (1 = one blob per node; use >= edge length / "
                    "(1.2 eps) for coarse nodes)")
    lsbt_image_floor: float = Field(
        0.0, ge=0, le=100,
        description="hydrodynamics 'lsbt' with a wall: Blake's images evaluated at heights "
                    "max(h, lsbt_image_floor * r0); 0 = off (the paper), 2 keeps LSBT "
                    "well-posed down to contact (docs/model.md)")
    richardson: RichardsonConfig | None = Field(
        None, description="constant protocol: also run the point at finer N (separate runs) "
                           "and store the Richardson estimate of every steady observable and "
                           "its discretization error in run_results.extra['richardson']; "
                           "true = {levels: 3, ratio: 2 ** 0.5, order: 2}; false or null = "
                           "off. Not part of any run_key")

    @field_validator("richardson", mode="before")
    @classmethod
    def _richardson_switch(cls, v):
        """`true` = the default settings, `false` = off (one type for the error messages)."""
        if v is True:
            return {}
        return None if v is False else v
    rss_form: Literal["points", "segments"] = Field(
        "points",
        description="hydrodynamics 'rss': 'points' (regularized Stokeslets at the nodes) or "
                    "'segments' (regularized Stokeslet segments, Cortez 2018: piecewise-linear "
                    "force density, exact line integrals; edges may be longer than eps)")


class OutputConfig(_Strict):
    """What is recorded; never part of the run_key."""

    sample_every: PositiveFloat | None = Field(None, description="[s]. Or sample_every_bar.")
    sample_every_bar: PositiveFloat | None = Field(None, description="default 0.005")
    snapshot_every: PositiveFloat | None = Field(None, description="[s]. Or snapshot_every_bar.")
    snapshot_every_bar: PositiveFloat | None = Field(None, description="default: no snapshots")
    buckling_threshold: float = Field(0.9, gt=0, lt=1, description="buckled if min h_bar <= this")
    steady_fraction: float = Field(
        0.5, gt=0, le=1, description="steady window = last fraction of the pre-buckling run")


class ExperimentConfig(_Strict):
    """One experiment file."""

    name: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.\-]+$",
                      description="unique per database")
    description: str | None = None
    rod: RodConfig
    fluid: FluidConfig
    wall: WallConfig | None = Field(None, description="null or absent = no wall")
    protocol: Protocol
    numerics: NumericsConfig = Field(default_factory=NumericsConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)
    sweep: dict[str, list[Any]] | None = Field(
        None, description="dotted path -> list of values; Cartesian product; null allowed")


def json_schema() -> dict:
    """JSON Schema (draft 2020-12) of an experiment file."""
    schema = ExperimentConfig.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "helix experiment file"
    return schema
