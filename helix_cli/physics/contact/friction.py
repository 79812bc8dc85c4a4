"""Coulomb friction of the wall on the rod, lagged and smoothed as in IPC (Li et al., SIGGRAPH
2020, Sec. 5), inside the implicit step (an ExternalForce, physics/forces.py).

Per node i over a step from x_k to x (dt [s]): the tangential displacement
u_i = T (x_i - x_k,i) [m], T = I - n n^T (the wall is at rest), its length y = |u_i| and the
slip speed y / dt. The friction force is

    F_i = -mu_f lambda_i f1(y) u_i / y,     f1(y) = 2 (y / eps) - (y / eps)^2  (y < eps),
                                            f1(y) = 1                          (y >= eps),

with eps = eps_v dt (eps_v [m/s]: the slip speed below which friction is mollified) and
lambda_i [N] the wall's normal force on node i at the step's start (lagged: WallContact's
normal force at x_k, constant during the step). |F_i| = mu_f lambda_i f1 <= mu_f lambda_i
(Coulomb's cone); a node under a tangential load below mu_f lambda_i "sticks" with a slip
speed below eps_v: v = eps_v (1 - sqrt(1 - F / (mu_f lambda))). F_i = -dD/dx_i of the
dissipation potential D = sum_i mu_f lambda_i f0(y_i), f0' = f1 (f0(y) = y^2/eps - y^3/(3 eps^2)
+ eps/3 below eps, y beyond), and its Jacobian is the node-local 3 x 3 block

    dF_i/dx_i = -mu_f lambda_i (phi T + phi'(y) / y u u^T),    phi = f1(y) / y,
        y < eps:  phi = 2/eps - y/eps^2, phi' = -1/eps^2;  y >= eps: phi = 1/y, phi' = -1/y^2,

(a BlockDiagonalJacobian; -dF/dx is positive semi-definite in both regimes). The force acts
on the centreline nodes: the surface velocity from the spin of the cross-section about its
tangent is not part of the slip (docs/model.md, "Friction"). Nodes without a normal force at
the step's start (none within d_hat) feel none: with no node in contact `force` returns zeros
and `jacobian` None.
"""

from __future__ import annotations

import numpy as np

from helix_cli.physics.contact import kernels as K
from helix_cli.physics.forces import BlockDiagonalJacobian


class WallFriction:
    """Lagged, smoothed Coulomb friction of the wall of `contact` (a WallContact) with
    coefficient mu_f [-] and mollifier slip speed eps_v [m/s]."""

    def __init__(self, contact, mu_f: float, eps_v: float):
        if not mu_f > 0.0 or not eps_v > 0.0:
            raise ValueError(f"friction needs mu_f > 0 and eps_v > 0, got mu_f={mu_f!r}, "
                             f"eps_v={eps_v!r}")
        self.contact = contact
        self.mu_f = float(mu_f)
        self.eps_v = float(eps_v)
        n = contact.wall.normal
        self._n = np.asarray(n, dtype=float).copy()
        self._T = np.eye(3) - np.outer(self._n, self._n)
        self._xk = None
        self._lam = None          # mu_f lambda_i [N] of the nodes in contact, (M,)
        self._nodes = None        # their indices (M,)
        self._eps = 0.0

    def begin_step(self, x, v, t, dt) -> None:
        """Lag the normal forces: lambda_i at the step's start x (N, 3)."""
        x = np.ascontiguousarray(x, dtype=float)
        self._eps = self.eps_v * float(dt)
        if K.enabled() and self.contact._far(x):        # no node within d_hat: no friction
            self._nodes = None
            return
        lam = self.contact.normal_forces(x)
        nodes = np.flatnonzero(lam > 0.0)
        self._nodes = nodes if nodes.size else None
        self._lam = self.mu_f * lam[nodes]
        self._xk = x[nodes].copy()

    def _slip(self, x):
        """(u (M, 3) [m], y (M,) [m], phi (M,) [1/m]) of the nodes in contact."""
        u = (x[self._nodes] - self._xk) @ self._T          # T is symmetric
        y = np.sqrt(np.einsum("ij,ij->i", u, u))
        eps = self._eps
        inside = y < eps
        with np.errstate(divide="ignore"):
            phi = np.where(inside, 2.0 / eps - y / (eps * eps), 1.0 / y)
        return u, y, phi, inside

    def potential(self, x: np.ndarray) -> float:
        """D [J] (module doc): F = -dD/dx during the step."""
        if self._nodes is None:
            return 0.0
        _, y, _, inside = self._slip(np.asarray(x, dtype=float))
        eps = self._eps
        f0 = np.where(inside, y * y / eps - y ** 3 / (3.0 * eps * eps) + eps / 3.0, y)
        return float(np.sum(self._lam * f0))

    def force(self, x_new: np.ndarray) -> np.ndarray:
        out = np.zeros(x_new.shape)
        if self._nodes is None:
            return out
        u, _, phi, _ = self._slip(x_new)
        out[self._nodes] = -(self._lam * phi)[:, None] * u
        return out

    def jacobian(self, x_new: np.ndarray):
        if self._nodes is None:
            return None
        u, y, phi, inside = self._slip(x_new)
        eps = self._eps
        with np.errstate(divide="ignore", invalid="ignore"):
            dphi_y = np.where(inside, np.where(y > 0.0, -1.0 / (eps * eps * y), 0.0),
                              -1.0 / (y ** 3))          # phi'(y) / y
        blocks = np.zeros((x_new.shape[0], 3, 3))
        blocks[self._nodes] = -self._lam[:, None, None] * (
            phi[:, None, None] * self._T[None] + dphi_y[:, None, None] * u[:, :, None]
            * u[:, None, :])
        return BlockDiagonalJacobian(blocks)

    def tangential_forces(self, x: np.ndarray) -> np.ndarray:
        """(N,) magnitude of the friction force on each node at x during the step [N]."""
        return np.linalg.norm(self.force(np.asarray(x, dtype=float)), axis=1)

    def end_step(self, x_new, v_new) -> None:
        pass
