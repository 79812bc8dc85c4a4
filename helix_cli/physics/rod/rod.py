"""The discrete elastic rod (Sec. II A): rest state, dynamic state, frames, mass, elastic forces.

DOFs q (ndof = 4N - 1,) as in helix_cli.physics.forces: node i at q[4i:4i+3] [m], edge i
angle at q[4i+3] [rad]. Rest state: the given centreline with its space-parallel reference
frame and theta = 0 (the rest material frame is that frame; for an isotropic section any
other choice gives the same energies), so natural curvatures kappa_r and rest twist m_r are
those of the rest centreline in this frame.

Lumped mass (ndof,): each node carries rho A times its Voronoi length (half of each adjacent
rest edge), on its three position DOFs [kg]; each edge angle carries the rotary inertia of a
solid cylinder about its own axis, I_theta = rho J |e|_r = (1/2) rho A r0^2 |e|_r with
J = pi r0^4 / 2 [kg m^2].

Kinematics and elastic terms run in the compiled kernels of kernels.py (same formulas, equal
to round-off) unless HELIX_KERNELS=numpy or Numba is missing; the energy classes' `local()`
are the NumPy reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from helix_cli.physics.params import RodParams
from helix_cli.physics.rod import frames as fr
from helix_cli.physics.rod import kernels
from helix_cli.physics.rod.assembly import (StencilAssembler, bend_twist_stencils, node_dofs,
                                            stretch_stencils, theta_dofs)
from helix_cli.physics.rod.bending import BendingEnergy
from helix_cli.physics.rod.energy import add_spin_term
from helix_cli.physics.rod.stretching import StretchingEnergy
from helix_cli.physics.rod.twisting import TwistingEnergy


@dataclass
class FrameState:
    """Reference frames (N-1, 3), the tangents they are adapted to (N-1, 3), and the
    reference twist (N-2,)."""

    d1: np.ndarray
    tangent: np.ndarray
    ref_twist: np.ndarray

    @property
    def d2(self) -> np.ndarray:
        """Second reference director d2 = t x d1 (N-1, 3)."""
        return fr.cross(self.tangent, self.d1)

    def copy(self) -> "FrameState":
        return FrameState(self.d1.copy(), self.tangent.copy(), self.ref_twist.copy())


class DiscreteRod:
    """Discrete elastic rod of N nodes and N-1 edges.

    nodes_rest (N, 3) [m]; params: material and section (EA, EI, GJ, density, r0).
    d1_first: optional first reference director of the rest frame.
    Attributes: q, v (ndof,) current DOFs and their rates; frames (FrameState).
    """

    def __init__(self, nodes_rest: np.ndarray, params: RodParams, d1_first=None):
        x = np.asarray(nodes_rest, dtype=float)
        self.params = params
        self.n_nodes = N = x.shape[0]
        self.n_edges = N - 1
        self.ndof = 4 * N - 1
        self.node_dofs = node_dofs(N)
        self.theta_dofs = theta_dofs(N)
        self.EA, self.EI, self.GJ = params.EA, params.EI, params.GJ
        self.r0 = params.cross_section_radius

        e = x[1:] - x[:-1]
        self.edge_length_rest = np.linalg.norm(e, axis=1)                     # |e^j|_r
        self.voronoi_length = 0.5 * (self.edge_length_rest[:-1] + self.edge_length_rest[1:])
        node_len = np.zeros(N)
        node_len[:-1] += 0.5 * self.edge_length_rest
        node_len[1:] += 0.5 * self.edge_length_rest
        self.node_length = node_len                                            # (N,) [m]
        self.x_rest = x.copy()

        t = e / self.edge_length_rest[:, None]
        d1 = fr.space_parallel_frame(t, d1_first)
        self.frames = FrameState(d1, t.copy(), np.zeros(N - 2))
        self.q_rest = np.zeros(self.ndof)
        self.q_rest[self.node_dofs] = x
        rest = self.kinematics(self.q_rest)
        self.frames.ref_twist = rest.ref_twist.copy()
        self.kappa_rest = rest.kappa.copy()                                    # (N-2, 2)
        self.twist_rest = rest.twist.copy()                                    # (N-2,)
        self.frames_rest = self.frames.copy()
        self.m1_rest = rest.m1.copy()

        self.q = self.q_rest.copy()
        self.v = np.zeros(self.ndof)

        rho, A = params.density, params.area
        self.mass = np.empty(self.ndof)
        self.mass[self.node_dofs] = (rho * A * node_len)[:, None]
        self.mass[self.theta_dofs] = 0.5 * rho * A * self.r0 ** 2 * self.edge_length_rest

        self.stretching = StretchingEnergy(self)
        self.bending = BendingEnergy(self)
        self.twisting = TwistingEnergy(self)
        self.assembler = StencilAssembler(self.ndof, [stretch_stencils(N), bend_twist_stencils(N)])
        self._kernel = kernels.ElasticKernel(self) if kernels.AVAILABLE else None

    # --- DOF views ---------------------------------------------------------------------
    def positions(self, q: np.ndarray | None = None) -> np.ndarray:
        """Node positions (N, 3) [m] of q (default: current state)."""
        return (self.q if q is None else q)[self.node_dofs]

    def theta(self, q: np.ndarray | None = None) -> np.ndarray:
        return (self.q if q is None else q)[self.theta_dofs]

    # --- frames ------------------------------------------------------------------------
    def kinematics(self, q: np.ndarray) -> fr.Kinematics:
        """Frames and strains at q, transporting the current reference frames (no mutation)."""
        f = self.frames
        kin = kernels.kinematics if kernels.ENABLED else fr.kinematics
        return kin(q[self.node_dofs], q[self.theta_dofs], f.d1, f.tangent, f.ref_twist)

    def adapt_frames(self, q: np.ndarray) -> fr.Kinematics:
        """Move the reference frames to q by time-parallel transport and return kinematics."""
        kin = self.kinematics(q)
        self.frames = FrameState(kin.d1, kin.t, kin.ref_twist)
        return kin

    def transported_d1(self, q: np.ndarray, edges) -> np.ndarray:
        """Reference director d1 of the given edges transported to q's tangents, (k, 3)."""
        edges = np.atleast_1d(edges)
        nd = self.node_dofs
        e = q[nd[edges + 1]] - q[nd[edges]]
        t = e / np.linalg.norm(e, axis=1)[:, None]
        d1 = fr.parallel_transport(self.frames.d1[edges], self.frames.tangent[edges], t)
        return d1 / np.linalg.norm(d1, axis=1)[:, None], t

    # --- elastic energy ----------------------------------------------------------------
    @property
    def energies(self):
        return (self.stretching, self.bending, self.twisting)

    def _compiled(self) -> bool:
        """True when the compiled kernels (kernels.py) evaluate the elastic terms."""
        return kernels.ENABLED and self._kernel is not None

    def elastic_energy(self, q: np.ndarray) -> float:
        kin = self.kinematics(q)
        if self._compiled():
            return self._kernel(kin, hessian=False)[0]
        return sum(en.local(kin, hessian=False)[0] for en in self.energies)

    def elastic_gradient(self, q: np.ndarray, kin: fr.Kinematics | None = None) -> np.ndarray:
        """dE/dq (ndof,) of E_s + E_b + E_t; the elastic force is its negative (Eq. 6)."""
        kin = self.kinematics(q) if kin is None else kin
        if self._compiled():
            return self._kernel(kin, hessian=False)[1]
        _, gs, _ = self.stretching.local(kin, hessian=False)
        _, gb, _ = self.bending.local(kin, hessian=False)
        _, gt, _ = self.twisting.local(kin, hessian=False)
        g = self.assembler.vector([gs, gb + gt])
        add_spin_term(g, kin, self.node_dofs, self.theta_dofs)
        return g

    def elastic_energy_gradient(self, kin: fr.Kinematics):
        """(energy [J], gradient (ndof,)) at the kinematics `kin`, without the Hessian."""
        if self._compiled():
            return self._kernel(kin, hessian=False)[:2]
        es, gs, _ = self.stretching.local(kin, hessian=False)
        eb, gb, _ = self.bending.local(kin, hessian=False)
        et, gt, _ = self.twisting.local(kin, hessian=False)
        g = self.assembler.vector([gs, gb + gt])
        add_spin_term(g, kin, self.node_dofs, self.theta_dofs)
        return es + eb + et, g

    def elastic_gradient_hessian_values(self, kin: fr.Kinematics):
        """(energy, gradient (ndof,), Hessian values on `assembler`'s pattern (nnz,))."""
        if self._compiled():
            return self._kernel(kin, hessian=True)
        es, gs, hs = self.stretching.local(kin)
        eb, gb, hb = self.bending.local(kin)
        et, gt, ht = self.twisting.local(kin)
        g = self.assembler.vector([gs, gb + gt])
        add_spin_term(g, kin, self.node_dofs, self.theta_dofs)
        return es + eb + et, g, self.assembler.values([hs, hb + ht])

    def elastic_force(self, q: np.ndarray) -> np.ndarray:
        """F = -dE/dq (ndof,): forces [N] on positions, moments [N m] on angles (Eq. 6)."""
        return -self.elastic_gradient(q)

    def elastic_hessian(self, q: np.ndarray) -> sp.csr_matrix:
        """d2E/dq2 (ndof x ndof CSR); exact when the frames are adapted at q."""
        _, _, vals = self.elastic_gradient_hessian_values(self.kinematics(q))
        a = self.assembler
        return sp.csr_matrix((vals, a.indices, a.indptr), shape=(self.ndof, self.ndof))

    # --- state management --------------------------------------------------------------
    def set_state(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Set q (and v), adapting the reference frames to q by time-parallel transport."""
        self.q = np.array(q, dtype=float)
        self.v = np.zeros(self.ndof) if v is None else np.array(v, dtype=float)
        self.adapt_frames(self.q)
