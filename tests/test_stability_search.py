"""critical_omega's resume hooks (on_point, known) on a linear map with a known threshold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helix_cli.stability.search import critical_omega

OMEGA_B = 3.0          # rad/s: the leading multiplier is exp(omega - OMEGA_B)


class LinearMap:
    """P(z) = A z, A = diag(exp(omega - OMEGA_B), 0.5, 0.4, ...) in a random orthogonal basis:
    a stand-in for PeriodMap with the threshold at OMEGA_B."""

    def __init__(self, omega: float, n: int = 40):
        self.omega, self.periods, self.evaluations = omega, 1, 0
        self.period = 2.0 * math.pi / omega
        q, _ = np.linalg.qr(np.random.default_rng(1).standard_normal((n, n)))
        d = np.r_[math.exp(omega - OMEGA_B), np.linspace(0.5, 0.1, n - 1)]
        self.a = q @ np.diag(d) @ q.T
        self.z = np.zeros(n)

    def advance(self, n_periods: int) -> None:
        pass

    def state(self) -> np.ndarray:
        return self.z.copy()

    def __call__(self, z: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        return self.a @ z


def test_on_point_and_known_resume_the_same_search():
    seen = []
    full = critical_omega(LinearMap, 2.0, 4.5, rtol=1e-4, on_point=seen.append,
                          transient_periods=0)
    assert full.omega_b == pytest.approx(OMEGA_B, rel=1e-4), \
        f"omega_b {full.omega_b} vs the map's threshold {OMEGA_B}"
    assert [p.omega for p in seen] == [p.omega for p in full.points]
    # interrupted after 3 points: resume from them, only the rest is evaluated
    known = {p.omega: p for p in seen[:3]}
    again = []
    resumed = critical_omega(LinearMap, 2.0, 4.5, rtol=1e-4, on_point=again.append,
                             known=known, transient_periods=0)
    assert resumed.omega_b == full.omega_b, \
        f"resumed omega_b {resumed.omega_b} vs uninterrupted {full.omega_b}"
    assert [p.omega for p in again] == [p.omega for p in full.points[3:]], \
        "the resumed search evaluated omegas it already knew"
    assert [p.omega for p in resumed.points] == [p.omega for p in full.points]
