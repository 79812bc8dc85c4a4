"""The contact barrier on a gap d [m] (IPC, Li et al., SIGGRAPH 2020), C2-extended near d = 0.

    b(d) = -(d - d_hat)^2 ln(d / d_hat)   for d_min <= d < d_hat,    b = 0 for d >= d_hat,

b in m^2; b, b' and b'' vanish at d = d_hat (b is C2 there) and b -> inf as d -> 0.  Newton
without a line search can step to d <= 0, where the log is undefined; below d_min (0 < d_min
< d_hat) the barrier is replaced by its second-order Taylor expansion about d_min,

    b(d) = b(d_min) + b'(d_min) (d - d_min) + b''(d_min) (d - d_min)^2 / 2,

so force and Jacobian stay finite (and b is C2 at d_min): a convex quadratic penalty that
keeps pushing out with growing force.  A contact energy is kappa * weight * b(d): at the wall
kappa [N/m^2] is per unit length and weight the node's Voronoi length [m]; between two edges
kappa [N/m] is per pair and weight 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _log_barrier(d: np.ndarray, d_hat: float):
    r = d - d_hat
    lg = np.log(d / d_hat)
    b = -r * r * lg
    db = -2.0 * r * lg - r * r / d
    d2b = -2.0 * lg - 4.0 * r / d + r * r / (d * d)
    return b, db, d2b


@dataclass(frozen=True)
class Barrier:
    """b(d), b'(d), b''(d) of the module doc; d_hat > d_min > 0 [m]."""

    d_hat: float
    d_min: float

    def __post_init__(self) -> None:
        if not 0.0 < self.d_min < self.d_hat:
            raise ValueError(f"barrier needs 0 < d_min < d_hat, got d_min={self.d_min!r}, "
                             f"d_hat={self.d_hat!r}")

    def __call__(self, d: np.ndarray):
        """(b [m^2], b' [m], b'' [-]) at the gaps d (...,) [m]; zero where d >= d_hat."""
        d = np.asarray(d, dtype=float)
        b = np.zeros_like(d)
        db = np.zeros_like(d)
        d2b = np.zeros_like(d)
        mid = (d < self.d_hat) & (d >= self.d_min)
        if np.any(mid):
            b[mid], db[mid], d2b[mid] = _log_barrier(d[mid], self.d_hat)
        low = d < self.d_min
        if np.any(low):
            b0, db0, d2b0 = _log_barrier(np.array(self.d_min), self.d_hat)
            s = d[low] - self.d_min
            b[low] = b0 + db0 * s + 0.5 * d2b0 * s * s
            db[low] = db0 + d2b0 * s
            d2b[low] = d2b0
        return b, db, d2b

    def stiffness(self, load_per_length: float, d_ref: float) -> float:
        """kappa such that the barrier force -kappa b'(d_ref) equals the load at the gap d_ref
        (d_min <= d_ref < d_hat): kappa [N/m^2] for a load per unit length [N/m], kappa [N/m]
        for a force [N]."""
        if not self.d_min <= d_ref < self.d_hat:
            raise ValueError(f"reference gap {d_ref!r} outside [d_min, d_hat) = "
                             f"[{self.d_min!r}, {self.d_hat!r})")
        _, db, _ = self(np.array([d_ref]))
        return float(load_per_length / -db[0])
