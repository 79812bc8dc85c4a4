"""The real stability analysis with cheap settings, for tests/test_stability_e2e.py (a
module-level function, so a spawned pool worker can unpickle it): the Brent search of
helix_cli.runner.stability.point_omega_b with a 3-period transient and k = 2 multipliers
(Arnoldi basis 8) instead of 10, 6 and 30."""

from helix_cli.runner.stability import point_omega_b


def analyse(point, on_point=None, known=None):
    return point_omega_b(point, on_point=on_point, known=known, transient_periods=3, k=2,
                         ncv=8)
