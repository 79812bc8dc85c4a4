"""Boundary conditions: objects that prescribe some DOFs of q at time t.

Every BC has `dofs` (sorted int array of the constrained DOF indices) and one method
`apply(q, t, rod)` that writes the prescribed values into q in place. The integrators call
`apply` once per step, before the Newton iterations, after which those DOFs stay fixed.
The reaction at the constrained DOFs is the integrator's residual there.

RotatingClamp (Sec. II D): nodes 0 and 1 are their rest (or initial) positions rotated about
the helix axis, the line through `axis_point` = (0, 0, D) along e_x, by the angle
phase(t) = integral of omega (OmegaSchedule.phase). The sense is the paper's:
x^0 = (x_r^0, r_h sin(omega t), r_h cos(omega t) + D) goes from +z towards +y, i.e. a
rotation by +phase about -e_x. theta^0 is prescribed in one of two ways
(NumericsParams.clamp_frame):
  'rigid'    (default) the material frame of edge 0 is its initial material frame rotated
             rigidly with the motor: theta^0 = signed angle, about t^0, from the current
             (time-parallel) reference director d1^0 to R(phase) m1^0_initial; the rod is
             truly clamped (no slip of the material about e^0).
  'parallel' theta^0 = its initial value (0 from rest): the material frame of edge 0 is the
             time-parallel reference frame, the paper's literal "no twist in e^0". The
             time-parallel frame drops the spin component of the motor rotation along t^0,
             so relative to the motor the material frame of edge 0 slips about e^0 by
             phase * cos(alpha) (alpha = angle between t^0 and the axis; 2 pi cos(alpha) per
             turn, which is the cone holonomy 2 pi (1 - cos alpha) modulo 2 pi).
             In 'rigid' mode theta^0 grows by the same amount. Because the helix is
             naturally curved, its stress-free image follows the material frame of e^0, so in
             'parallel' mode the whole helix swings about its first edge by that lag (a
             quarter turn already displaces the free end by ~0.5 l,
             tests/test_integrator_clamp.py): it is kept for comparison only.
"""

from __future__ import annotations

import math

import numpy as np

from helix_cli.physics.rod import kernels
from helix_cli.physics.rod.frames import signed_angle, unwrap_to


def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Right-hand rotation by `angle` [rad] about the unit vector `axis` (3, 3)."""
    a0, a1, a2 = (float(v) for v in axis)
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    a0, a1, a2 = a0 / n, a1 / n, a2 / n
    s, c1 = math.sin(angle), 1.0 - math.cos(angle)
    # I + sin K + (1 - cos) K^2, K = [a]_x, K^2 = a a^T - I (written out: ~20x cheaper
    # than building K and multiplying for the per-step clamp)
    return np.array([[1.0 + c1 * (a0 * a0 - 1.0), c1 * a0 * a1 - s * a2, c1 * a0 * a2 + s * a1],
                     [c1 * a1 * a0 + s * a2, 1.0 + c1 * (a1 * a1 - 1.0), c1 * a1 * a2 - s * a0],
                     [c1 * a2 * a0 - s * a1, c1 * a2 * a1 + s * a0, 1.0 + c1 * (a2 * a2 - 1.0)]])


class FixedNodes:
    """Positions of the given nodes held at their values in q0 (default: the rod's rest)."""

    def __init__(self, rod, nodes, q0: np.ndarray | None = None):
        self.nodes = np.atleast_1d(np.asarray(nodes, dtype=int))
        q0 = rod.q_rest if q0 is None else q0
        self.dofs = np.sort(rod.node_dofs[self.nodes].ravel())
        self.values = q0[self.dofs].copy()

    def apply(self, q: np.ndarray, t: float, rod) -> None:
        q[self.dofs] = self.values


class FixedClamp:
    """Cantilever clamp: nodes 0 and 1 and theta^0 held at their values in q0.

    Edge 0 never moves, so its time-parallel reference frame never changes and a fixed
    theta^0 fixes its material frame.
    """

    def __init__(self, rod, q0: np.ndarray | None = None):
        q0 = rod.q_rest if q0 is None else q0
        self.dofs = np.array([0, 1, 2, 3, 4, 5, 6])
        self.values = q0[self.dofs].copy()

    def apply(self, q: np.ndarray, t: float, rod) -> None:
        q[self.dofs] = self.values


class RotatingClamp:
    """Motor clamp of Sec. II D (see module doc).

    schedule: object with phase(t) [rad] (OmegaSchedule). axis_point (3,) [m]: a point of
    the helix axis, default (0, 0, D). q0: configuration at phase 0 (default: rod rest),
    with the rod's reference frames adapted to it when the clamp is built.
    clamp_frame: 'rigid' | 'parallel'.
    """

    axis_direction = np.array([-1.0, 0.0, 0.0])   # rotation by +phase about -e_x

    def __init__(self, rod, schedule, axis_point=(0.0, 0.0, 0.0),
                 clamp_frame: str = "rigid", q0: np.ndarray | None = None):
        if clamp_frame not in ("rigid", "parallel"):
            raise ValueError(f"clamp_frame must be 'rigid' or 'parallel', got {clamp_frame!r}")
        q0 = rod.q if q0 is None else q0
        self.schedule = schedule
        self.mode = clamp_frame
        self.axis_point = np.asarray(axis_point, dtype=float)
        self.dofs = np.array([0, 1, 2, 3, 4, 5, 6])
        self.x01 = q0[rod.node_dofs[:2]].copy()                 # (2, 3) at phase 0
        self.theta0 = float(q0[3])
        kin = rod.kinematics(q0)
        self.m1_0 = kin.m1[0].copy()                             # material m1 of edge 0

    def rotation(self, t: float) -> np.ndarray:
        return rotation_matrix(self.axis_direction, self.schedule.phase(t))

    def positions(self, t: float, R: np.ndarray | None = None) -> np.ndarray:
        """Prescribed positions (2, 3) of nodes 0 and 1 at time t [m] (R: rotation(t))."""
        R = self.rotation(t) if R is None else R
        return self.axis_point + (self.x01 - self.axis_point) @ R.T

    def apply(self, q: np.ndarray, t: float, rod) -> None:
        R = self.rotation(t)
        q[0:3], q[4:7] = self.positions(t, R)                 # nodes 0 and 1
        if self.mode == "parallel":
            q[3] = self.theta0
            return
        target = R @ self.m1_0
        if kernels.ENABLED:
            q[3] = kernels.clamp_angle(q, rod.frames.d1[0], rod.frames.tangent[0], target, q[3])
            return
        d1, tan = rod.transported_d1(q, 0)
        raw = signed_angle(d1, target[None, :], tan)
        q[3] = float(unwrap_to(raw, np.array([q[3]]))[0])


def constrained_dofs(bcs) -> np.ndarray:
    """Sorted union of the DOFs constrained by a list of BCs."""
    if not bcs:
        return np.zeros(0, dtype=int)
    return np.unique(np.concatenate([np.asarray(b.dofs, dtype=int) for b in bcs]))
