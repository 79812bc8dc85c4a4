"""Plain, validated-elsewhere physical parameters handed from the config layer to the physics.

Everything is SI. These dataclasses know nothing of YAML, pydantic or the database: the
config layer (`helix_cli.config`) resolves an experiment file into them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

# SVD cutoff of the force inversion relative to the largest singular value (inversion.py).
DEFAULT_RCOND = 1e-10
# Reduced bases of the force inversion (Sec. S1, docs/paper-notes.md item 3; inversion.py).
FORCE_BASES = ("hat", "bspline", "legendre", "full")
# Hydrodynamic models and couplings a run can select.
HYDRODYNAMICS = ("lsbt", "rft", "rss")
# Regularized Stokeslets (physics/fluid/rss.py): blob size eps = ratio * r0; sqrt(e) makes a
# line of blobs reproduce the slender-body drag of a cylinder of radius r0 (rss.py doc).
DEFAULT_RSS_BLOB_RATIO = math.sqrt(math.e)
COUPLINGS = ("implicit", "explicit")


@dataclass(frozen=True)
class RodParams:
    """Helical rod, stress-free geometry and material (SI units).

    young_modulus E [Pa], shear_modulus G [Pa], density [kg/m^3],
    cross_section_radius r0 [m], axial_length l [m], pitch lambda [m],
    helix_radius r_h [m], handedness 'right' | 'left'.
    """

    young_modulus: float
    shear_modulus: float
    density: float
    cross_section_radius: float
    axial_length: float
    pitch: float
    helix_radius: float
    handedness: Literal["right", "left"] = "right"

    @property
    def area(self) -> float:
        """Cross-section area A = pi r0^2 [m^2]."""
        return math.pi * self.cross_section_radius**2

    @property
    def EA(self) -> float:
        """Stretching stiffness [N]."""
        return self.young_modulus * self.area

    @property
    def EI(self) -> float:
        """Bending stiffness E pi r0^4 / 4 [N m^2]."""
        return self.young_modulus * math.pi * self.cross_section_radius**4 / 4.0

    @property
    def GJ(self) -> float:
        """Torsional stiffness G pi r0^4 / 2 [N m^2]."""
        return self.shear_modulus * math.pi * self.cross_section_radius**4 / 2.0

    @property
    def pitch_angle(self) -> float:
        """psi = atan(2 pi r_h / lambda) [rad] (docs/paper-notes.md item 4)."""
        return math.atan2(2.0 * math.pi * self.helix_radius, self.pitch)

    @property
    def contour_length(self) -> float:
        """L = l / cos(psi) = sqrt(l^2 + (2 pi r_h l / lambda)^2) [m] (docs/paper-notes.md item 4)."""
        l = self.axial_length
        return math.hypot(l, 2.0 * math.pi * self.helix_radius * l / self.pitch)

    @property
    def paper_edge_length(self) -> float:
        """Delta = 2 delta = r0 sqrt(e) [m], the paper's edge length rule (Eq. 9)."""
        return self.cross_section_radius * math.sqrt(math.e)


@dataclass(frozen=True)
class FluidParams:
    """Newtonian fluid: viscosity mu [Pa s], density [kg/m^3], gravity g [m/s^2]."""

    viscosity: float
    density: float
    gravity: float = 9.81


@dataclass(frozen=True)
class WallParams:
    """A no-slip plane wall: a point on it [m], its unit normal pointing into the fluid, and
    the distance D [m] from the plane to the helix axis, which places the rod.

    The paper's wall is z = 0 with the fluid (and the rod) at z > 0: point (0,0,0),
    normal (0,0,1); the helix axis (along x) then runs through (0, 0, D). For a general plane
    the axis runs through `axis_point` = point + D normal, parallel to x (the normal must be
    perpendicular to x), and the rod is the paper's configuration turned about x so that
    the paper's +z becomes the normal. distance None: only the plane is described (fluid
    models that do not place a rod).
    """

    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    distance: float | None = None

    def normal_array(self) -> np.ndarray:
        n = np.asarray(self.normal, dtype=float)
        return n / np.linalg.norm(n)

    @property
    def axis_point(self) -> np.ndarray:
        """point + D normal (3,) [m]: where the helix axis meets the plane x = point_x."""
        if self.distance is None:
            raise ValueError("WallParams.distance is not set")
        return np.asarray(self.point, dtype=float) + self.distance * self.normal_array()

    def frame(self) -> np.ndarray:
        """Rotation (3, 3) about x taking the paper's wall normal e_z to this normal (the
        identity for the paper's wall). Rows: the images of e_x, e_y, e_z."""
        n = self.normal_array()
        if abs(n[0]) > 1e-12:
            raise ValueError(f"the wall normal {self.normal} is not perpendicular to the helix "
                             "axis x")
        e_y = np.cross(n, np.array([1.0, 0.0, 0.0]))
        return np.array([[1.0, 0.0, 0.0], e_y, n])


@dataclass(frozen=True)
class NumericsParams:
    """Discretisation and solver choices.

    n_nodes: number of nodes N = n + 2, or None for the paper's rule Delta = r0 sqrt(e).
    dt: time step [s], or None for `dt: auto` (chosen by the coupling scheme).
    coupling: 'implicit' (drag in the Newton Jacobian) or 'explicit' (paper's scheme).
    hydrodynamics: 'lsbt' (Lighthill SBT, nonlocal), 'rft' (local resistive force theory) or
        'rss' (regularized Stokeslets with Ainley et al.'s wall images, physics/fluid/rss.py).
    force_basis: reduced basis of the force inversion (Sec. S1), e.g. 'hat'.
    reduced_ratio: N*/N of the reduced basis (paper: ~1/3).
    clamp_frame: how theta^0 is prescribed at the clamp ('rigid': the material frame of the
        first edge co-rotates rigidly with the motor; 'parallel': theta^0 = 0 in the
        time-parallel reference frame).
    newton_tol: Newton convergence tolerance on the force residual, relative to EI/l^2.
    max_newton_iter: iterations before dt is cut.
    dt_min_factor: smallest allowed dt as a fraction of the nominal dt before the run fails.
    self_image: add a node's own wall image to its mobility (lsbt.py; Eq. 18 as printed: False).
    local_term: Lighthill's local term, 'consistent' (default) or 'paper' (lsbt.py).
    n_reduced: N* of the reduced force basis, overriding reduced_ratio (None = from the ratio).
    rcond: SVD cutoff of the force inversion relative to the largest singular value.
    predictor: first Newton guess of a step, 'extrapolate' or 'velocity' (implicit_euler.py).
    reuse_jacobian: chord iterations, True | False | 'auto' (= on when a load has an
        expensive Jacobian, i.e. the hydrodynamic drag; integrator/base.py).
    rotational_drag: the viscous torque 4 pi mu r0^2 per unit length on the spin of the rod
        about its centreline (physics/fluid/spin.py); off as in the paper.
    wall_contact: barrier contact of the rod's surface with the wall (physics/contact/wall.py;
        YAML wall.contact); False = no contact model, the run stops at wall contact.
    self_contact: barrier contact between non-adjacent edges (physics/contact/self.py; YAML
        rod.self_contact).
    contact_distance_ratio: d_hat / r0, the gap below which contact acts (barrier.py).
    contact_rest_gap_ratio: d_ref / r0, the gap at which the barrier carries the reference
        load (driver.build_contacts).
    contact_min_gap_ratio: d_min / r0, below which the barrier is its C2 quadratic extension.
    wall_friction: Coulomb friction coefficient mu_f of the wall on the rod (YAML
        wall.friction; 0 = none; physics/contact/friction.py, needs wall_contact).
    friction_velocity_ratio: eps_v / v_ref, the slip speed below which friction is mollified,
        v_ref = w_ref / (4 pi mu) (driver.build_contacts).
    rss_blob_ratio: blob size of 'rss' over the rod radius, eps = rss_blob_ratio * r0.
    rss_subdivisions: sub-intervals per edge of the line quadrature of 'rss' (1 = one blob
        per node; more when the edges are longer than eps, physics/fluid/rss.py).
    lsbt_image_floor: 'lsbt' with a wall evaluates Blake's images at the wall heights
        max(h, lsbt_image_floor * r0) (physics/fluid/lsbt.py, docs/model.md "Near the wall");
        0 = off (the paper), 2 keeps LSBT well-posed down to contact.
    rss_form: 'points' (regularized Stokeslets at the nodes / quadrature points) or
        'segments' (regularized Stokeslet segments, Cortez 2018; physics/fluid/rss.py).
    """

    n_nodes: int | None = None
    dt: float | None = None
    coupling: Literal["implicit", "explicit"] = "implicit"
    hydrodynamics: Literal["lsbt", "rft", "rss"] = "lsbt"
    force_basis: str = "hat"
    reduced_ratio: float = 1.0 / 3.0
    clamp_frame: Literal["rigid", "parallel"] = "rigid"
    newton_tol: float = 1e-8
    max_newton_iter: int = 25
    dt_min_factor: float = 1e-3
    self_image: bool = True
    local_term: Literal["consistent", "paper"] = "consistent"
    n_reduced: int | None = None
    rcond: float = DEFAULT_RCOND
    predictor: Literal["extrapolate", "velocity"] = "extrapolate"
    reuse_jacobian: bool | Literal["auto"] = "auto"
    rotational_drag: bool = False
    wall_contact: bool = True
    self_contact: bool = True
    contact_distance_ratio: float = 0.5
    contact_rest_gap_ratio: float = 0.1
    contact_min_gap_ratio: float = 0.01
    wall_friction: float = 0.0
    friction_velocity_ratio: float = 0.01
    rss_blob_ratio: float = DEFAULT_RSS_BLOB_RATIO
    rss_subdivisions: int = 1
    lsbt_image_floor: float = 0.0
    rss_form: Literal["points", "segments"] = "points"
