"""lsbt.geometry_apply: A(x) v without assembling A (the linearized drag of the stability
products, issue 12 item 6) against geometry_matrix(x) @ v, with and without the wall, a
tilted wall, both self-image variants and both local terms."""

from __future__ import annotations

import numpy as np
import pytest

from helix_cli.physics.fluid.lsbt import geometry_apply, geometry_matrix
from helix_cli.physics.fluid.wall import PlaneWall
from helix_cli.physics.rod import kernels

MU, R0 = 2.7, 1.58e-3


def _helix(n: int = 25) -> np.ndarray:
    s = np.linspace(0.0, 4.0 * np.pi, n)
    return np.c_[0.01 * s, 0.006 * np.cos(s), 0.02 + 0.006 * np.sin(s)]


WALLS = {
    "none": None,
    "plane z=0": PlaneWall.from_point_normal([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
    "tilted": PlaneWall.from_point_normal([0.0, -0.05, -0.02], [0.0, 0.6, 0.8]),
}


@pytest.mark.parametrize("compiled", [True, False], ids=["numba", "numpy"])
@pytest.mark.parametrize("local_term", ["consistent", "paper"])
@pytest.mark.parametrize("self_image", [True, False])
@pytest.mark.parametrize("wall", sorted(WALLS))
def test_geometry_apply_is_the_matrix_product(wall, self_image, local_term, compiled,
                                              monkeypatch):
    if compiled and not kernels.AVAILABLE:
        pytest.skip("Numba is not installed")
    monkeypatch.setattr(kernels, "ENABLED", compiled)
    x = _helix()
    rng = np.random.default_rng(3)
    vs = [rng.standard_normal(x.size) for _ in range(2)]
    w = WALLS[wall]
    a = geometry_matrix(x, MU, R0, w, self_image=self_image, local_term=local_term)
    got = geometry_apply(x, vs, MU, R0, w, self_image=self_image, local_term=local_term)
    for v, g in zip(vs, got):
        want = a @ v
        err = np.max(np.abs(g - want)) / np.max(np.abs(want))
        assert err < 1e-12, f"A v: relative error {err:.2e} ({wall}, self_image {self_image}, " \
                            f"{local_term}, compiled {compiled})"
    assert np.allclose(a, a.T, rtol=0, atol=1e-12 * np.max(np.abs(a))), \
        "A is not symmetric (the products use A^T r = A r)"


def test_geometry_apply_below_the_image_floor_uses_the_matrix():
    x = _helix()
    x[3, 2] = 0.5 * R0                   # one node below a floor of 2 r0
    w = WALLS["plane z=0"]
    v = np.random.default_rng(0).standard_normal(x.size)
    a = geometry_matrix(x, MU, R0, w, image_floor=2 * R0)
    (got,) = geometry_apply(x, [v], MU, R0, w, image_floor=2 * R0)
    assert np.max(np.abs(got - a @ v)) <= 1e-12 * np.max(np.abs(a @ v))
