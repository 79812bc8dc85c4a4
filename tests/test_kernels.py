"""Compiled kernels (Numba) against the NumPy reference implementation and dense references.

The NumPy code (frames.py, the three energies, lsbt.py, inversion.times_c, dpbtrs) is the
reference: it is itself checked against finite differences and closed forms elsewhere
(test_rod_derivatives.py, test_fluid_*.py). The compiled kernels evaluate the same formulas in
a different order, so they agree to round-off: TOL_REL = 1e-12 relative to the largest entry
leaves ~4 orders of magnitude above the ~1e-16 observed, and is far below any physical
tolerance (Newton 1e-8). Linear solves are compared with numpy's dense solve of the same
matrix, whose error is cond(K) eps ~ 1e-12 for these systems (tolerance 1e-9, as the Woodbury
check WOODBURY_RTOL).
"""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as la

sys.path.insert(0, str(Path(__file__).resolve().parent))

from helix_cli.integrator import ImplicitEuler, banded  # noqa: E402
from helix_cli.physics.fluid.coupling import HydrodynamicDrag, LSBTModel  # noqa: E402
from helix_cli.physics.fluid.inversion import basis_matrix, times_c  # noqa: E402
from helix_cli.physics.fluid.lsbt import geometry_matrix  # noqa: E402
from helix_cli.physics.fluid.wall import PlaneWall  # noqa: E402
from helix_cli.physics.params import NumericsParams, RodParams  # noqa: E402
from helix_cli.physics.rod import kernels  # noqa: E402
from helix_cli.physics.rod.boundary import RotatingClamp  # noqa: E402
from helix_cli.physics.rod.geometry import helix_nodes  # noqa: E402
from helix_cli.physics.rod.rod import DiscreteRod  # noqa: E402
from helix_cli.simulation import OmegaSchedule  # noqa: E402

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not importable")

TOL_REL = 1e-12
L = 0.1464


def params(handedness="right"):
    return RodParams(young_modulus=1.255e6, shear_modulus=1.255e6 / 3.0, density=1273.0,
                     cross_section_radius=1.58e-3, axial_length=L, pitch=0.236 * L,
                     helix_radius=0.0542 * L, handedness=handedness)


@pytest.fixture
def restore_kernels():
    before = kernels.active()
    yield
    kernels.use(before)


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-300))


def deformed(seed, handedness="right", n_nodes=40, stale=True):
    """Rod with frames adapted at a random deformation q0, evaluated at q (stale frames if
    `stale`: source tangents != current tangents, so the spin term is exercised)."""
    rng = np.random.default_rng(seed)
    rod = DiscreteRod(helix_nodes(params(handedness), 0.05, n_nodes=n_nodes), params(handedness))
    d = rod.edge_length_rest.mean()
    q = rod.q_rest.copy()
    q[rod.node_dofs] += 0.15 * d * rng.standard_normal((rod.n_nodes, 3))
    q[rod.theta_dofs] += 0.4 * rng.standard_normal(rod.n_edges)
    rod.adapt_frames(q)
    if stale:
        q = q.copy()
        q[rod.node_dofs] += 0.05 * d * rng.standard_normal((rod.n_nodes, 3))
    return rod, q


@pytest.mark.parametrize("seed,hand", [(0, "right"), (1, "left"), (2, "right")])
def test_kinematics_and_elastic_terms_match_numpy(seed, hand, restore_kernels):
    rod, q = deformed(seed, hand)
    out = {}
    for name in ("numpy", "numba"):
        kernels.use(name)
        kin = rod.kinematics(q)
        out[name] = (kin, rod.elastic_gradient_hessian_values(kin),
                     rod.elastic_energy_gradient(kin))
    (kn, (en, gn, hn), (en2, gn2)), (kc, (ec, gc, hc), (ec2, gc2)) = out["numpy"], out["numba"]
    for field in ("e", "length", "t", "d1", "d2", "m1", "m2", "kb", "kappa", "ref_twist",
                  "twist"):
        err = rel(getattr(kn, field), getattr(kc, field))
        assert err < TOL_REL, f"kinematics.{field}: numba vs numpy relative {err:.2e}"
    for what, a, b in (("energy", en, ec), ("gradient", gn, gc), ("Hessian values", hn, hc),
                       ("energy (no Hessian)", en2, ec2), ("gradient (no Hessian)", gn2, gc2)):
        err = rel(a, b)
        assert err < TOL_REL, f"{what}: numba {b if np.ndim(b) == 0 else '...'} vs numpy " \
                              f"{a if np.ndim(a) == 0 else '...'}, relative {err:.2e}"


def test_compiled_hessian_matches_finite_differences_of_compiled_gradient(restore_kernels):
    """Independent of the NumPy code: central differences of the compiled gradient (frames
    adapted at q, where the Hessian is exact). h = 1e-6 of the edge length: truncation
    ~(h/Delta)^2 ~ 1e-12, round-off ~ eps/h ~ 1e-10 relative."""
    kernels.use("numba")
    rod, q = deformed(5, stale=False, n_nodes=12)
    H = rod.elastic_hessian(q).toarray()
    d = rod.edge_length_rest.mean()
    h = np.full(rod.ndof, 1e-6 * d)
    h[rod.theta_dofs] = 1e-6
    fd = np.empty_like(H)
    for k in range(rod.ndof):
        dq = np.zeros(rod.ndof)
        dq[k] = h[k]
        fd[:, k] = (rod.elastic_gradient(q + dq) - rod.elastic_gradient(q - dq)) / (2 * h[k])
    err = rel(H, fd)
    assert err < 1e-6, f"compiled Hessian vs FD of compiled gradient: relative {err:.2e}"


@pytest.mark.parametrize("wall,self_image", [(None, True), ("z", True), ("z", False),
                                             ("tilted", True)])
def test_geometry_matrix_matches_numpy(wall, self_image, restore_kernels):
    rng = np.random.default_rng(7)
    x = rng.random((37, 3)) * 0.02 + np.array([0.0, 0.0, 0.03])
    w = {None: None, "z": PlaneWall.from_point_normal((0, 0, 0), (0, 0, 1)),
         "tilted": PlaneWall.from_point_normal((0, 0, -0.01), (0.2, 0.1, 1.0))}[wall]
    kernels.use("numpy")
    ref = geometry_matrix(x, 1.0, 1.58e-3, w, self_image=self_image)
    kernels.use("numba")
    got = geometry_matrix(x, 1.0, 1.58e-3, w, self_image=self_image)
    err = rel(ref, got)
    assert err < TOL_REL, f"geometry matrix ({wall}, self_image={self_image}): relative {err:.2e}"


@pytest.mark.parametrize("basis", ["hat", "bspline", "legendre"])
def test_times_c_matches_kron_product(basis, restore_kernels):
    """A C against the explicit kron(B, I3) product (legendre is dense: the NumPy path)."""
    kernels.use("numba")
    rng = np.random.default_rng(3)
    n = 40
    a = rng.standard_normal((3 * n, 3 * n))
    b = basis_matrix(n, basis, 1.0 / 3.0, None, rng.uniform(0.5, 1.5, n))
    ref = a @ np.kron(b, np.eye(3))
    err = rel(ref, times_c(a, b))
    assert err < TOL_REL, f"A C ({basis}): relative {err:.2e}"


def spd_band(n, ku, seed):
    """Random symmetric positive definite banded matrix (dense) and its upper band storage."""
    rng = np.random.default_rng(seed)
    m = np.zeros((n, n))
    for k in range(ku + 1):
        v = rng.standard_normal(n - k)
        m += np.diag(v, k) + (np.diag(v, -k) if k else 0)
    m += (2.0 * ku + 3.0) * np.eye(n)                        # diagonally dominant: SPD
    ab = np.zeros((2 * ku + 1, n))
    for i in range(n):
        for j in range(max(0, i - ku), min(n, i + ku + 1)):
            ab[ku + i - j, j] = m[i, j]
    return m, ab


@pytest.mark.parametrize("sparse", [False, True])
def test_banded_many_rhs_solve_matches_dense_solve(sparse):
    n, ku, k = 57, 6, 9
    m, ab = spd_band(n, ku, 11)
    c, info = la.lapack.dpbtrf(ab[:ku + 1], lower=0)
    assert info == 0
    rng = np.random.default_rng(2)
    b = rng.standard_normal((n, k))
    if sparse:                                               # columns starting at rising rows
        for r in range(k):
            b[: 5 * r, r] = 0.0
    x = banded.pb_solve(c, b, sparse=sparse)
    ref = np.linalg.solve(m, b)
    err = rel(ref, x)
    assert err < 1e-9, f"banded solve (sparse={sparse}) vs dense solve: relative {err:.2e}"
    if sparse:
        assert list(banded.first_nonzero_rows(b)[:3]) == [0, 5, 10], "first nonzero rows"


def test_band_matvec_matches_dense_product():
    n, ku = 41, 5
    m, ab = spd_band(n, ku, 4)
    x = np.random.default_rng(1).standard_normal(n)
    y, mag = banded.band_matvec(ab, ku, ku, x)
    assert rel(m @ x, y) < TOL_REL, "band matvec K x"
    assert rel(np.abs(m) @ np.abs(x), mag) < TOL_REL, "band matvec |K| |x|"


def test_clamp_angle_matches_numpy(restore_kernels):
    rod, q = deformed(4, n_nodes=20)
    clamp = RotatingClamp(rod, OmegaSchedule(omega_start=3.0), axis_point=(0.0, 0.0, 0.05),
                          q0=rod.q_rest)
    for t in (0.1, 1.7, 9.0):
        kernels.use("numpy")
        q1 = q.copy()
        clamp.apply(q1, t, rod)
        kernels.use("numba")
        q2 = q.copy()
        clamp.apply(q2, t, rod)
        assert abs(q1[3] - q2[3]) < 1e-13, f"theta^0 at t = {t}: numba {q2[3]} vs numpy {q1[3]}"
        assert np.array_equal(q1[:3], q2[:3]) and np.array_equal(q1[4:7], q2[4:7])


def short_run(n_steps=12):
    """States of a 25-node helix above the wall with implicit LSBT drag, rotating clamp."""
    p = params()
    d = 0.342 * L
    rod = DiscreteRod(helix_nodes(p, d, 25), p)
    omega = OmegaSchedule(omega_start=2.0 * math.pi * 0.5)
    clamp = RotatingClamp(rod, omega, axis_point=(0.0, 0.0, d), q0=rod.q_rest)
    drag = HydrodynamicDrag(LSBTModel(viscosity=1.0, rod_radius=p.cross_section_radius,
                                      wall=PlaneWall.from_point_normal((0, 0, 0), (0, 0, 1))))
    stepper = ImplicitEuler(rod, [clamp], [drag], NumericsParams(), dt_nominal=0.02)
    t, qs = 0.0, []
    for _ in range(n_steps):
        stepper.step(t, 0.02)
        t += 0.02
        qs.append(rod.q.copy())
    return rod, stepper, np.array(qs)


def test_short_simulation_same_states_with_both_kernels(restore_kernels):
    """Whole implicit steps (clamp, drag, Woodbury, Newton): the states agree at the Newton
    tolerance (the converged state depends on the iterate path through the tolerance,
    1e-8 EI/l^2; positions relative to the edge length, angles in rad)."""
    kernels.use("numpy")
    rod, s_np, q_np = short_run()
    kernels.use("numba")
    _, s_nb, q_nb = short_run()
    delta = rod.edge_length_rest.mean()
    dx = np.max(np.abs(q_np[:, rod.node_dofs] - q_nb[:, rod.node_dofs])) / delta
    dth = np.max(np.abs(q_np[:, rod.theta_dofs] - q_nb[:, rod.theta_dofs]))
    assert dx < 1e-7 and dth < 1e-7, f"numba vs numpy states: |dx|/Delta {dx:.2e}, |dtheta| {dth:.2e}"
    # round-off can move one residual across the tolerance, not more
    di = abs(s_np.newton_iterations - s_nb.newton_iterations)
    assert di <= 1, f"Newton iterations: numpy {s_np.newton_iterations}, numba {s_nb.newton_iterations}"


def test_environment_switch():
    code = "from helix_cli.physics.rod import kernels; print(kernels.active())"
    env = dict(os.environ, HELIX_KERNELS="numpy")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "numpy", out.stderr
    env["HELIX_KERNELS"] = "fortran"
    bad = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert bad.returncode != 0 and "HELIX_KERNELS" in bad.stderr
