"""Validation problem with a known answer: the twirling-whirling instability of a straight
elastic rod turned at one end in a viscous fluid (Wolgemuth, Powers & Goldstein, PRL 84, 1623
(2000); immersed-boundary check by Lim & Peskin, SIAM J. Sci. Comput. 25, 2066 (2004)).

Setup (WPG): an inextensible straight rod of length L, bending stiffness A = EI and twist
stiffness C = GJ, in an unbounded Stokes fluid; at s = 0 it is turned about its own axis at
the rate omega with the tangent held along the axis (clamped), s = L is free. Local drag with
slender-body coefficients zeta_perp = 4 pi mu / (ln(L/r0) + 1/2) = 2 zeta_par and the viscous
torque on the spin, zeta_r = 4 pi mu r0^2 per unit length. Twirling (the straight rod spinning,
twisted by the transmitted torque zeta_r omega (L - s)) loses stability to whirling at the
critical rate
    Gamma_c = zeta_r omega_c L^2 / A = 8.9       (clamped driven end, free far end; WPG),
a Hopf bifurcation (a complex pair of Floquet exponents crossing the imaginary axis).

Linear theory (the reference `continuum_critical_gamma`): with u = x + i y the transverse
displacement, s in units of L and t in units of zeta_perp L^4 / A, the twirling rod's bending
perturbations obey
    u_t = -u'''' + i Gamma ((1 - s) u')'',
u = u' = 0 at s = 0, u'' = 0 and u''' + i Gamma u' = 0 at s = 1 (no moment, no force); Gamma_c
is where the rightmost eigenvalue crosses Re = 0. It depends on Gamma only: not on zeta_perp,
zeta_par or C (the twist perturbation decouples at linear order), nor on the rotary inertia.
Solved here by Chebyshev collocation (40 points give Gamma_c = 8.86514, converged to 1e-6),
matching WPG's 8.9 to the two digits they quote.

`twirl_period_map` builds the same problem in helix: a straight DiscreteRod of N nodes, the
RotatingClamp (nodes 0, 1 on the axis and the rigid material frame of edge 0: the clamped end),
local drag with the coefficients above (`LocalDrag`), the spin drag (physics/fluid/spin.py)
and no gravity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
from scipy.optimize import brentq

from helix_cli.integrator import ImplicitEuler
from helix_cli.physics.fluid.coupling import HydrodynamicDrag
from helix_cli.physics.fluid.inversion import Resistance
from helix_cli.physics.fluid.rft import rft_blocks
from helix_cli.physics.fluid.spin import SpinDrag, spin_drag_coefficient
from helix_cli.physics.params import NumericsParams, RodParams
from helix_cli.physics.rod.boundary import RotatingClamp
from helix_cli.physics.rod.geometry import straight_nodes
from helix_cli.physics.rod.rod import DiscreteRod
from helix_cli.simulation import OmegaSchedule
from helix_cli.stability.periodmap import PeriodMap

GAMMA_C_WPG = 8.9          # Wolgemuth, Powers & Goldstein (2000), clamped driven end


@dataclass(frozen=True)
class LocalDrag:
    """Local drag (RFT form, rft.py) with given coefficients zeta_par, zeta_perp [N s/m^2]:
    a HydroModel for HydrodynamicDrag."""

    zeta_par: float
    zeta_perp: float

    def build(self, x: np.ndarray) -> Resistance:
        blocks = rft_blocks(x, self.zeta_par, self.zeta_perp)
        return Resistance(A=None, basis="rft", singular_values=np.empty(0), blocks=blocks)


def slender_coefficients(mu: float, r0: float, length: float) -> tuple[float, float]:
    """(zeta_par, zeta_perp) [N s/m^2]: zeta_perp = 4 pi mu / (ln(L/r0) + 1/2), half along."""
    zeta_perp = 4.0 * math.pi * mu / (math.log(length / r0) + 0.5)
    return 0.5 * zeta_perp, zeta_perp


@dataclass(frozen=True)
class TwirlRod:
    """The validation rod (SI). Defaults: L = 1 m, r0 = 0.05 m, EI = 1 N m^2, GJ = EI / 1.3
    (Poisson ratio 0.3), mu = 1 Pa s, density 1 kg/m^3 (overdamped: the spin and bending inertial times rho r0^2 / (8 mu) and rho A / zeta_perp are 3e-4 s and 2e-3 s, against T = 0.022 s at Gamma_c). A thick rod (L/r0 = 20) keeps the
    period 2 pi / omega_c and the bending time zeta_perp L^4 / EI within a factor ~200, so a
    few periods per map resolve the growth rate; Gamma_c does not depend on r0 otherwise."""

    length: float = 1.0
    r0: float = 0.05
    EI: float = 1.0
    poisson: float = 0.3
    mu: float = 1.0
    density: float = 1.0

    @property
    def params(self) -> RodParams:
        E = 4.0 * self.EI / (math.pi * self.r0 ** 4)
        return RodParams(young_modulus=E, shear_modulus=E / (2.0 * (1.0 + self.poisson)),
                         density=self.density, cross_section_radius=self.r0,
                         axial_length=self.length, pitch=1.0, helix_radius=0.0)

    @property
    def zeta_r(self) -> float:
        return spin_drag_coefficient(self.mu, self.r0)

    def omega(self, gamma: float) -> float:
        """omega [rad/s] of Gamma = zeta_r omega L^2 / EI."""
        return gamma * self.EI / (self.zeta_r * self.length ** 2)

    def gamma(self, omega: float) -> float:
        return self.zeta_r * omega * self.length ** 2 / self.EI

    @property
    def bending_time(self) -> float:
        """zeta_perp L^4 / EI [s]."""
        return slender_coefficients(self.mu, self.r0, self.length)[1] * self.length ** 4 / self.EI


def twirl_period_map(gamma: float, n_nodes: int = 20, rod_spec: TwirlRod = TwirlRod(),
                     steps_per_period: int = 20, periods: int = 1,
                     newton_tol: float = 1e-10, seed_amplitude: float = 1e-6,
                     fast: bool = False) -> PeriodMap:
    """PeriodMap of the straight rod turned at Gamma (module doc), starting straight and
    untwisted with a tiny transverse kink (seed_amplitude * L at the free end, so that the
    transient need not start exactly on the symmetric state); fast: a
    tangent.TangentPeriodMap (products by perturbed trajectories)."""
    p = rod_spec.params
    nodes = straight_nodes(rod_spec.length, n_nodes)
    rod = DiscreteRod(nodes, p)
    omega = rod_spec.omega(gamma)
    clamp = RotatingClamp(rod, OmegaSchedule(omega), q0=rod.q_rest)
    zpar, zperp = slender_coefficients(rod_spec.mu, rod_spec.r0, rod_spec.length)
    drag = HydrodynamicDrag(LocalDrag(zpar, zperp), n_nodes=n_nodes)
    numerics = NumericsParams(newton_tol=newton_tol)
    dt = 2.0 * math.pi / omega / steps_per_period
    stepper = ImplicitEuler(rod, [clamp], [drag], numerics, dt_nominal=dt,
                            dof_loads=[SpinDrag(rod, rod_spec.mu)])
    if seed_amplitude:
        q = rod.q.copy()
        s = np.linspace(0.0, 1.0, n_nodes)
        q[rod.node_dofs[:, 1]] += seed_amplitude * rod_spec.length * s ** 2
        rod.set_state(q)
    if fast:
        from helix_cli.stability.tangent import TangentPeriodMap

        return TangentPeriodMap(rod, stepper, omega, steps_per_period, periods)
    return PeriodMap(rod, stepper, omega, steps_per_period, periods)


def _cheb(n: int):
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.hstack([2.0, np.ones(n - 1), 2.0]) * (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :]
    d = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    d -= np.diag(d.sum(axis=1))
    return d, x


def continuum_growth(gamma: float, n: int = 40) -> complex:
    """Rightmost eigenvalue (units A / (zeta_perp L^4)) of the linear twirling problem (module
    doc), Chebyshev collocation with n + 1 points and boundary rows replaced."""
    d, x = _cheb(n)
    s = (1.0 - x) / 2.0
    d = -2.0 * d                                    # d/ds on s in [0, 1]
    eye = np.eye(n + 1)
    d2 = d @ d
    d3 = d2 @ d
    a = (-(d3 @ d) + 1j * gamma * (d2 @ np.diag(1.0 - s) @ d)).astype(complex)
    b = eye.astype(complex)
    i0, i1 = int(np.argmin(s)), int(np.argmax(s))
    r0b, r1b = i0 + 1, i1 - 1                       # neighbouring rows, replaced by BCs
    for row, cond in ((i0, eye[i0]), (r0b, d[i0]), (i1, d2[i1]),
                      (r1b, d3[i1] + 1j * gamma * d[i1])):
        a[row] = cond
        b[row] = 0.0
    w = sl.eig(a, b, right=False)
    w = w[np.isfinite(w)]
    return complex(w[np.argmax(w.real)])


def continuum_critical_gamma(n: int = 40) -> float:
    """Gamma_c of the linear theory (module doc): 8.8651 for n = 40."""
    return brentq(lambda g: continuum_growth(g, n).real, 4.0, 20.0, xtol=1e-10)
