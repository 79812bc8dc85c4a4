"""Contact of the rod's surface with a plane wall (an ExternalForce, physics/forces.py).

Node i (position x_i, Voronoi length l_i of the rest rod) has the gap g_i = height(x_i) - r0
[m] between its surface (a tube of radius r0 about the centreline) and the plane
(physics/fluid/wall.py PlaneWall.height). The energy is E = kappa sum_i l_i b(g_i) with the
barrier b of barrier.py, so the wall pushes node i along the normal n with

    F_i = -dE/dx_i = -kappa l_i b'(g_i) n        (>= 0 along n: the normal force [N]),
    dF_i/dx_i = -kappa l_i b''(g_i) n n^T        (3x3, node-local: a BlockDiagonalJacobian).

A node farther than d_hat from the wall contributes exactly nothing; when no node is within
d_hat, `force` returns zeros and `jacobian` None (the Newton system is then bitwise the one
without contact). With the compiled kernels (kernels.py) that test is one pass over the
nodes (the smallest height, with a 1e-9 d_hat margin for its round-off against `gaps`), and
the force and node stiffnesses of a wall within reach are one more (kept for the iterate).
"""

from __future__ import annotations

import numpy as np

from helix_cli.physics.contact import kernels as K
from helix_cli.physics.contact.barrier import Barrier
from helix_cli.physics.fluid.wall import PlaneWall
from helix_cli.physics.forces import BlockDiagonalJacobian


class WallContact:
    """Barrier contact of a rod of radius r0 [m] with `wall` (PlaneWall).

    weights: (N,) length of each node [m] (the rest Voronoi lengths, rod.node_length);
    kappa: barrier stiffness [N/m^2] (Barrier.stiffness).
    """

    def __init__(self, wall: PlaneWall, r0: float, weights: np.ndarray, barrier: Barrier,
                 kappa: float):
        self.wall = wall
        self.r0 = float(r0)
        self.weights = np.asarray(weights, dtype=float)
        self.barrier = barrier
        self.kappa = float(kappa)
        self._n = wall.normal.copy()
        self._nn = np.outer(self._n, self._n)
        self._last = None         # (x, compiled result) of the last positions

    def gaps(self, x: np.ndarray) -> np.ndarray:
        """(N,) gap of each node's surface to the wall [m] (negative = penetration)."""
        return self.wall.height(x) - self.r0

    def normal_forces(self, x: np.ndarray) -> np.ndarray:
        """(N,) magnitude of the wall's normal force on each node [N] (>= 0)."""
        g = self.gaps(x)
        out = np.zeros(g.shape)
        active = g < self.barrier.d_hat
        if np.any(active):
            _, db, _ = self.barrier(g[active])
            out[active] = -self.kappa * self.weights[active] * db
        return out

    def energy(self, x: np.ndarray) -> float:
        """E [J]."""
        b, _, _ = self.barrier(self.gaps(x))
        return float(self.kappa * np.sum(self.weights * b))

    def _far(self, x: np.ndarray) -> bool:
        """True when every node is certainly farther than d_hat from the wall: the compiled
        smallest height, with a margin of 1e-9 d_hat for its round-off against `gaps`."""
        return K.min_height(x, self.wall.point, self._n) - self.r0 \
            >= self.barrier.d_hat * (1.0 + 1e-9)

    def _compiled(self, x: np.ndarray):
        """(force (N, 3) [N], normal stiffness (N,) [N/m]) or None (no node within d_hat)
        at x by kernels.wall_contact; the last positions' result is kept (force and
        jacobian at one Newton iterate evaluate once)."""
        if self._far(x):
            return None
        last = self._last
        if last is not None and K.same(last[0], x):
            return last[1]
        out = None
        force, stiff = np.zeros(x.shape), np.empty(x.shape[0])
        if K.wall_contact(x, self.wall.point, self._n, self.r0, self.barrier.d_hat,
                          self.barrier.d_min, self.kappa, self.weights, force, stiff):
            out = (force, stiff)
        self._last = (x.copy(), out)
        return out

    # --- ExternalForce ----------------------------------------------------------------------
    def begin_step(self, x, v, t, dt) -> None:
        pass

    def force(self, x_new: np.ndarray) -> np.ndarray:
        if K.enabled():
            r = self._compiled(np.ascontiguousarray(x_new, dtype=float))
            return np.zeros(x_new.shape) if r is None else r[0].copy()
        g = self.gaps(x_new)
        if g.min(initial=np.inf) >= self.barrier.d_hat:       # the usual case: nothing near
            return np.zeros(x_new.shape)
        return self.normal_forces(x_new)[:, None] * self._n[None, :]

    def jacobian(self, x_new: np.ndarray):
        if K.enabled():
            r = self._compiled(np.ascontiguousarray(x_new, dtype=float))
            return None if r is None else \
                BlockDiagonalJacobian(r[1][:, None, None] * self._nn[None, :, :])
        g = self.gaps(x_new)
        active = g < self.barrier.d_hat
        if not np.any(active):
            return None
        d2 = np.zeros(g.shape)
        _, _, d2b = self.barrier(g[active])
        d2[active] = -self.kappa * self.weights[active] * d2b
        return BlockDiagonalJacobian(d2[:, None, None] * self._nn[None, :, :])

    def end_step(self, x_new, v_new) -> None:
        pass
