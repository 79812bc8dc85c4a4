"""Fluid drag as an ExternalForce (helix_cli.physics.forces) for the rod integrator.

Sign convention: the hydrodynamic models give the force F the rod exerts ON the fluid,
F = R U (U node velocities, R the resistance operator of the configuration).  The fluid force
ON the rod, which is what the integrator receives, is f = -F.

Couplings (a step t_k -> t_{k+1} = t_k + dt, R_k = R(x_k) built once in begin_step):
  'implicit' (default)  f(x_new) = -R_k (x_new - x_k) / dt, the backward-Euler velocity, so the
                        step is linear in the drag; jacobian d f / d x_new = -R_k / dt, as
                        low-rank factors (LSBT reduced bases), diagonal blocks (RFT) or an
                        InverseJacobian (rss: the force is then carried through the Schur
                        solves, `HydrodynamicDrag.force`).
  'explicit'            f = -R_k v_k from the velocities at t_k, the paper's scheme (Sec. II B:
                        forces from the previous step applied in the next); jacobian None.
After the step is accepted, `end_step` stores `last_force` (N, 3) [N], the fluid force on the
rod consistent with that step, and `last_error`, E of Eq. S5 for the velocity it was built
from (NaN for RFT, which has no inversion; stored as NULL).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from helix_cli.physics.fluid.inversion import Resistance, resistance_operator
from helix_cli.physics.fluid.lsbt import geometry_apply, geometry_matrix, voronoi_lengths
from helix_cli.physics.fluid.rss import DirectResistance, blob_size, mobility_matrix, rss_resistance
from helix_cli.physics.fluid.rft import lighthill_coefficients, rft_blocks
from helix_cli.physics.fluid.wall import PlaneWall
from helix_cli.physics.forces import BlockDiagonalJacobian, FluidLoad, Jacobian, LowRankJacobian
from helix_cli.physics.params import (DEFAULT_RCOND, DEFAULT_RSS_BLOB_RATIO, FluidParams, NumericsParams, RodParams,
                                      WallParams)
from helix_cli.scales import Scales

PAPER_EXPLICIT_DT = 5e-4          # s, Sec. II D: "<= 5 x 10^-4 s after a convergence study"
IMPLICIT_DT_FRACTION = 1.0 / 100.0


class HydroModel(Protocol):
    def build(self, x: np.ndarray) -> Resistance:
        """Resistance operator at node positions x (N, 3) [m]."""
        ...


@dataclass(frozen=True)
class LSBTModel:
    """Lighthill slender body theory (Eq. 12), with Blake images when `wall` is given (Eq. 18),
    inverted with a reduced force basis (Sec. S1).

    viscosity mu [Pa s]; rod_radius r0 [m]; basis, reduced_ratio, n_reduced: see inversion.py;
    self_image, local_term: see lsbt.py; rcond: SVD cutoff relative to the largest value;
    image_floor [m]: Blake's images at heights max(h, image_floor) (lsbt.geometry_matrix;
    0 = off).
    """

    viscosity: float
    rod_radius: float
    wall: PlaneWall | None = None
    basis: str = "hat"
    reduced_ratio: float = 1.0 / 3.0
    n_reduced: int | None = None
    self_image: bool = True
    local_term: str = "consistent"
    rcond: float = DEFAULT_RCOND
    image_floor: float = 0.0

    def geometry(self, x: np.ndarray) -> np.ndarray:
        """A (3N, 3N) [m/(N s)] at positions x (N, 3)."""
        return geometry_matrix(x, self.viscosity, self.rod_radius, self.wall,
                               self_image=self.self_image, local_term=self.local_term,
                               image_floor=self.image_floor)

    def geometry_apply(self, x: np.ndarray, vectors: list) -> list:
        """[A(x) v for v in vectors] (3N,) without assembling A (lsbt.geometry_apply)."""
        return geometry_apply(x, vectors, self.viscosity, self.rod_radius, self.wall,
                              self_image=self.self_image, local_term=self.local_term,
                              image_floor=self.image_floor)

    def build(self, x: np.ndarray) -> Resistance:
        return resistance_operator(self.geometry(x), self.basis, self.reduced_ratio,
                                   self.n_reduced, voronoi_lengths(x), self.rcond)


@dataclass(frozen=True)
class RFTModel:
    """Local RFT with Lighthill's coefficients (rft.py); no wall effect."""

    viscosity: float
    rod_radius: float
    pitch: float
    helix_radius: float

    @property
    def coefficients(self) -> tuple[float, float]:
        """(zeta_par, zeta_perp) [N s/m^2]."""
        return lighthill_coefficients(self.viscosity, self.rod_radius, self.pitch,
                                      self.helix_radius)

    def build(self, x: np.ndarray) -> Resistance:
        zeta_par, zeta_perp = self.coefficients
        blocks = rft_blocks(x, zeta_par, zeta_perp)
        return Resistance(A=None, basis="rft", singular_values=np.empty(0), blocks=blocks)


@dataclass(frozen=True)
class RSSModel:
    """Regularized Stokeslets at the nodes (rss.py), with the regularized wall images of
    Ainley et al. (2008) when `wall` is given; F = A^{-1} U by a direct solve (Cholesky, LU
    if A is not symmetric), so E is the solve's residual.

    viscosity mu [Pa s]; rod_radius r0 [m]; blob_ratio: eps = blob_ratio * r0.
    jacobian: form of -R/dt handed to the integrator (rss.DirectResistance): 'schur'
        (InverseJacobian: Schur complement dt A + P K^{-1} P^T, one 3N x 3N Cholesky),
        'dense' (R = A^{-1} formed; dense LU of the Newton matrix) or 'woodbury'
        (LowRankJacobian with left = right = I, core = A); 'schur' is the fastest at N ~ 100
        (benchmarks/rss_numbers.py --section step, docs/performance.md).
    subdivisions: sub-intervals per edge of the line quadrature (rss.mobility_matrix).
    form: 'points' (point blobs / quadrature) or 'segments' (regularized Stokeslet segments,
        Cortez 2018: closed-form free-space integrals, Gauss-Legendre images; LU of A).
    """

    viscosity: float
    rod_radius: float
    wall: PlaneWall | None = None
    blob_ratio: float = DEFAULT_RSS_BLOB_RATIO
    jacobian: Literal["schur", "dense", "woodbury"] = "schur"
    subdivisions: int = 1
    form: Literal["points", "segments"] = "points"

    @property
    def eps(self) -> float:
        """Blob size [m]."""
        return blob_size(self.rod_radius, self.blob_ratio)

    def geometry(self, x: np.ndarray) -> np.ndarray:
        """A (3N, 3N) [m/(N s)] at positions x (N, 3)."""
        return mobility_matrix(x, self.viscosity, self.eps, self.wall, self.subdivisions,
                               self.form)

    def build(self, x: np.ndarray) -> Resistance:
        return rss_resistance(x, self.viscosity, self.eps, self.wall, form=self.jacobian,
                              subdivisions=self.subdivisions, rss_form=self.form)


def make_model(rod: RodParams, fluid: FluidParams, wall: WallParams | None,
               numerics: NumericsParams) -> HydroModel:
    """The model selected by `numerics.hydrodynamics`; wall None = unbounded fluid."""
    if numerics.hydrodynamics == "rft":
        return RFTModel(fluid.viscosity, rod.cross_section_radius, rod.pitch, rod.helix_radius)
    if numerics.hydrodynamics == "rss":
        return RSSModel(fluid.viscosity, rod.cross_section_radius,
                        None if wall is None else PlaneWall.from_params(wall),
                        numerics.rss_blob_ratio, subdivisions=numerics.rss_subdivisions,
                        form=numerics.rss_form)
    if numerics.hydrodynamics != "lsbt":
        raise ValueError(f"unknown hydrodynamics {numerics.hydrodynamics!r}")
    return LSBTModel(
        viscosity=fluid.viscosity,
        rod_radius=rod.cross_section_radius,
        wall=None if wall is None else PlaneWall.from_params(wall),
        basis=numerics.force_basis,
        reduced_ratio=numerics.reduced_ratio,
        n_reduced=numerics.n_reduced,
        self_image=numerics.self_image,
        local_term=numerics.local_term,
        rcond=numerics.rcond,
        image_floor=numerics.lsbt_image_floor * rod.cross_section_radius,
    )


class HydrodynamicDrag(FluidLoad):
    """The fluid load on the rod nodes from a HydroModel (a FluidLoad, physics/forces.py).

    model: LSBTModel | RFTModel | RSSModel (anything with build(x) -> Resistance).
    coupling: 'implicit' | 'explicit' (module doc).
    n_nodes: if given, `last_force` starts as zeros (N, 3) and `last_error` as 0 so that a
        sample taken before the first step reads a defined (zero) fluid force; `prime(x, v)`
        replaces them by the force of an initial state.
    """

    def __init__(self, model: HydroModel,
                 coupling: Literal["implicit", "explicit"] = "implicit",
                 n_nodes: int | None = None) -> None:
        if coupling not in ("implicit", "explicit"):
            raise ValueError(f"coupling must be 'implicit' or 'explicit', got {coupling!r}")
        self.model = model
        self.coupling = coupling
        self.resistance: Resistance | None = None
        self.last_force: np.ndarray | None = None if n_nodes is None else np.zeros((n_nodes, 3))
        self.last_error: float = 0.0
        self._x_k: np.ndarray | None = None
        self._v_k: np.ndarray | None = None
        self._dt = 0.0
        self._f_explicit: np.ndarray | None = None
        self._tracked = False           # rss 'schur', implicit: force carried through solves
        self._state: tuple[np.ndarray, np.ndarray] | None = None   # (x, F on the fluid (3N,))
        self._pending: tuple[np.ndarray, np.ndarray] | None = None

    def prime(self, x: np.ndarray, v: np.ndarray) -> None:
        """Set last_force / last_error to the fluid force -R(x) v of a state (e.g. t = 0)."""
        res = self.model.build(np.asarray(x, dtype=float))
        f_fluid = res.force(np.asarray(v, dtype=float))
        self.last_force = -f_fluid
        self.last_error = res.error(v, f_fluid)

    def begin_step(self, x: np.ndarray, v: np.ndarray, t: float, dt: float) -> None:
        self._x_k = np.array(x, dtype=float)
        self._v_k = np.array(v, dtype=float)
        self._dt = float(dt)
        self.resistance = self.model.build(self._x_k)
        if self.coupling == "explicit":
            self._f_explicit = -self.resistance.force(self._v_k)
        self._tracked = (self.coupling == "implicit" and isinstance(self.resistance,
                                                                    DirectResistance)
                         and self.resistance.form == "schur")
        self._state = self._pending = None

    def _velocity(self, x_new: np.ndarray) -> np.ndarray:
        return (np.asarray(x_new, dtype=float) - self._x_k) / self._dt

    def force(self, x_new: np.ndarray) -> np.ndarray:
        """Fluid force on each node (N, 3) [N] at the iterate x_new (N, 3).

        Tracked (rss in 'schur' form, implicit): F = A^{-1} (x_new - x_k)/dt is not solved
        for. At the first iterate of a step F is guessed (the last step's force) and the
        Jacobian carries the defect of that guess (`jacobian`), so the first Newton solve
        lands on the exact pair; at an iterate that a Schur solve produced, F is the
        previous F plus the g that solve reported (exact to the solve's round-off); at any
        other x_new, F is solved for with A's Cholesky factor."""
        if self.coupling == "explicit":
            return self._f_explicit.copy()
        if not self._tracked:
            return -self.resistance.force(self._velocity(x_new))
        x_new = np.asarray(x_new, dtype=float)
        if self._pending is not None and np.array_equal(x_new, self._pending[0]):
            f = self._pending[1]
        elif self._state is None:
            guess = self.last_force
            f = (np.zeros(x_new.size) if guess is None or guess.shape != x_new.shape
                 else -np.asarray(guess, dtype=float).reshape(-1))
        else:
            f = self.resistance.force(self._velocity(x_new).reshape(-1))
        self._state = (x_new.copy(), f)
        self._pending = None
        return -f.reshape(x_new.shape)

    def _report(self, moved: np.ndarray, g: np.ndarray) -> None:
        """A Schur solve moved the nodes by `moved` (3N,) and F by g (3N,)."""
        x, f = self._state
        self._pending = (x + moved.reshape(x.shape), f + g)

    def jacobian(self, x_new: np.ndarray) -> Jacobian:
        """d f / d x_new = -R / dt for 'implicit', in its cheapest form: InverseJacobian
        (A, -1/dt) for a direct resistance in 'schur' form (rss), LowRankJacobian
        (-left/dt, right, core) when the resistance is factored (LSBT reduced bases),
        BlockDiagonalJacobian when it is block diagonal (RFT), else the dense (3N, 3N) array;
        None for 'explicit' (the force is constant over the step)."""
        if self.coupling == "explicit":
            return None
        res = self.resistance
        if isinstance(res, DirectResistance) and res.form == "schur":
            if not self._tracked or self._state is None:
                return res.inverse_jacobian(-1.0 / self._dt)
            x, f = self._state                     # offset: x - x_k - dt A F, the defect [m]
            offset = (x - self._x_k).reshape(-1) - self._dt * (res.A @ f)
            return res.inverse_jacobian(-1.0 / self._dt, offset=offset, report=self._report)
        if res.left is not None:
            return LowRankJacobian(res.left * (-1.0 / self._dt), res.right, res.core)
        if res.blocks is not None:
            return BlockDiagonalJacobian(res.blocks * (-1.0 / self._dt))
        return res.R * (-1.0 / self._dt)

    def end_step(self, x_new: np.ndarray, v_new: np.ndarray) -> None:
        u = self._v_k if self.coupling == "explicit" else self._velocity(x_new)
        if self._tracked and self._state is not None and np.array_equal(
                np.asarray(x_new, dtype=float), self._state[0]):
            f_fluid = self._state[1].reshape(u.shape)
        else:
            f_fluid = self.resistance.force(u)
        self.last_force = -f_fluid
        self.last_error = self.resistance.error(u, f_fluid)


def node_mass_over_drag(rod: RodParams, fluid: FluidParams) -> float:
    """m_node / zeta_node [s]: lumped node mass rho A Delta over the local perpendicular drag
    coefficient of one node, 4 pi mu Delta (inverse of Eq. 12's diagonal); = rho r0^2 / (4 mu),
    independent of Delta."""
    return rod.density * rod.cross_section_radius**2 / (4.0 * fluid.viscosity)


def auto_dt(rod_params: RodParams, fluid: FluidParams, omega_max: float,
            coupling: Literal["implicit", "explicit"], n_nodes: int,
            fraction: float = IMPLICIT_DT_FRACTION) -> float:
    """Time step [s] for `dt: auto`.

    implicit: fraction * min(2 pi / omega_max, mu l^4 / EI) (fraction 1/100 by default: the
        backward-Euler chord velocity of a node turning at omega lags the true velocity by
        omega dt / 2 = pi/100 rad and is short by (omega dt)^2/24 = 1.6e-3; see docs/model.md).
    explicit: min(5e-4 s (paper), m_node / zeta_node) (docs/paper-notes.md: ~3e-4 s).  Forward Euler on
        the drag alone is stable for dt < 2 m / lambda with lambda an eigenvalue of R; for the
        paper's helix (hat basis) lambda_max = 1.26 zeta_node, so m/zeta keeps a factor 1.6
        (benchmarks/fluid_numbers.py); the paper's 5e-4 s relies on elastic stiffness.
    n_nodes is accepted for interface stability; neither rule depends on it (m/zeta does not).
    """
    if n_nodes < 2:
        raise ValueError("n_nodes must be >= 2")
    if coupling == "explicit":
        return min(PAPER_EXPLICIT_DT, node_mass_over_drag(rod_params, fluid))
    if coupling != "implicit":
        raise ValueError(f"coupling must be 'implicit' or 'explicit', got {coupling!r}")
    t_elastic = Scales(rod_params.EI, rod_params.axial_length, fluid.viscosity).time
    t_rot = 2.0 * math.pi / abs(omega_max) if omega_max else math.inf
    return fraction * min(t_rot, t_elastic)
