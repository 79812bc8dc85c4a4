"""The compiled contact kernels (physics/contact/kernels.py) against the NumPy reference
(barrier.py, segments.py, self.py, wall.py): the barrier, the self-contact force and 12 x 12
Jacobian blocks in every closest-point case (to round-off), the sweep-and-prune broad phase
against the cKDTree search (the same pairs), and whole SelfContact / WallContact objects with
the kernels on and off (the same pairs; forces and Jacobians to round-off)."""

import numpy as np
import pytest

from helix_cli.physics.contact import kernels as K
from helix_cli.physics.contact.barrier import Barrier
from helix_cli.physics.contact.segments import distance_derivatives
from helix_cli.physics.contact.self import SelfContact
from helix_cli.physics.contact.wall import WallContact
from helix_cli.physics.fluid.wall import PlaneWall
from helix_cli.physics.rod import kernels as rod_kernels
from test_contact_self import _cases, _hairpin

pytestmark = pytest.mark.skipif(not rod_kernels.AVAILABLE, reason="numba not importable")


@pytest.fixture
def numpy_kernels():
    """Run a block with HELIX_KERNELS = numpy, and restore the previous choice."""
    before = rod_kernels.active()
    rod_kernels.use("numpy")
    yield
    rod_kernels.use(before)


def test_barrier_kernel_matches_the_reference():
    bar = Barrier(0.5, 0.01)
    d = np.concatenate([np.linspace(-0.2, 0.6, 97), [0.01, 0.5, 0.4999999]])
    ref = bar(d)
    got = np.array([K.barrier(v, 0.5, 0.01) for v in d]).T
    for name, a, b in zip(("b", "b'", "b''"), ref, got):
        err = np.max(np.abs(a - b) / (1.0 + np.abs(a)))
        assert err < 1e-14, f"barrier {name}: kernel vs NumPy relative error {err:.2e}"


def test_self_contact_kernel_matches_segments_and_barrier_in_every_case():
    rand, cases, par = _cases()
    X = np.vstack([rand, cases, par])                  # (P, 12): A, B, C, D per pair
    P = X.shape[0]
    x = X.reshape(4 * P, 3)                            # nodes A_p, B_p, C_p, D_p
    pairs = np.column_stack([4 * np.arange(P), 4 * np.arange(P) + 2]).astype(np.int64)
    d_ref, grad, hess = distance_derivatives(X[:, 0:3], X[:, 3:6], X[:, 6:9], X[:, 9:12])
    d_hat = 2.0 * d_ref.max()                          # every pair active
    two_r0 = 0.0
    bar = Barrier(d_hat, 1e-3 * d_hat)
    kappa = 3.0
    _, db, d2b = bar(d_ref - two_r0)
    blocks_ref = -(kappa * d2b)[:, None, None] * grad[:, :, None] * grad[:, None, :] \
        - (kappa * db)[:, None, None] * hess
    f_ref = (-kappa * db)[:, None] * grad
    force = np.zeros(x.shape)
    act = np.empty(P, dtype=np.int64)
    gaps = np.empty(P)
    blocks = np.empty((P, 12, 12))
    lr_l, lr_lc, lr_rank = np.empty((P, 12, 5)), np.empty((P, 12, 5)), np.empty(P, np.int64)
    na = K.self_contact(x, pairs, two_r0, d_hat, bar.d_min, kappa, force, act, gaps, blocks,
                        lr_l, lr_lc, lr_rank)
    assert na == P and np.array_equal(act, np.arange(P)), f"{na} of {P} pairs active"
    err = np.max(np.abs(gaps - d_ref) / d_ref)
    assert err < 1e-14, f"gap: kernel vs segments.py relative error {err:.2e}"
    err = np.max(np.abs(force.reshape(P, 12) - f_ref)) / np.max(np.abs(f_ref))
    assert err < 1e-12, f"force: kernel vs NumPy relative error {err:.2e}"
    scale = np.max(np.abs(blocks_ref), axis=(1, 2))
    err = np.max(np.max(np.abs(blocks - blocks_ref), axis=(1, 2)) / scale)
    assert err < 1e-10, f"Jacobian blocks: kernel vs NumPy relative error {err:.2e}"
    # the analytic low-rank factors (rank <= 5 per pair) give the same blocks
    assert np.all(lr_rank <= 5) and np.all(lr_rank >= 3), f"ranks {lr_rank.tolist()}"
    left, right = K.low_rank_fill(pairs, lr_l, lr_lc, lr_rank, x.size)
    dense = left @ right
    for p in range(P):
        c = (3 * np.repeat(4 * p + np.arange(4), 3) + np.tile(np.arange(3), 4))
        err = np.max(np.abs(dense[np.ix_(c, c)] - blocks[p])) / scale[p]
        assert err < 1e-10, f"pair {p}: low-rank factors vs block, relative error {err:.2e}"
    # beyond d_hat nothing is written
    na = K.self_contact(x, pairs, -d_hat, d_hat, bar.d_min, kappa, np.zeros(x.shape), act,
                        gaps, blocks, lr_l, lr_lc, lr_rank)
    assert na == 0, f"{na} pairs active with every gap above d_hat"


def _coil(r0, pitch, turns=2.5, n=160):
    s = np.linspace(0.0, 2 * np.pi * turns, n)
    return np.column_stack([20 * r0 * np.cos(s), 20 * r0 * np.sin(s), pitch * s / (2 * np.pi)])


def test_sweep_and_prune_finds_the_pairs_of_the_kdtree_search(numpy_kernels):
    r0 = 1e-3
    rng = np.random.default_rng(7)
    for pitch in (9 * r0, 4 * r0, 2.2 * r0):
        x = _coil(r0, pitch) + rng.normal(size=(160, 3)) * 0.2 * r0
        le = np.linalg.norm(np.diff(x, axis=0), axis=1)
        c = SelfContact(r0, le, Barrier(0.5 * r0, 0.01 * r0), 1.0)
        lmax = float(np.max(le))
        c._rebuild(x, lmax)                             # cKDTree (kernels off)
        ref = c._list.copy()
        radius = 2.0 * r0 + 0.5 * r0 + lmax + c.skin
        got = K.near_pairs(x, radius, c._s0, c.min_arc)
        assert ref.shape[0] > 0 and got.tolist() == ref.tolist(), (
            f"pitch {pitch / r0:.1f} r0: {got.shape[0]} pairs by sweep and prune vs "
            f"{ref.shape[0]} by cKDTree")


def _both(make, fn):
    """fn(obj) with the kernels on, then off, on fresh objects made by make()."""
    before = rod_kernels.active()
    try:
        rod_kernels.use("numba")
        on = fn(make())
        rod_kernels.use("numpy")
        off = fn(make())
    finally:
        rod_kernels.use(before)
    return on, off


def test_self_contact_with_and_without_kernels():
    r0 = 1e-3
    x, _ = _hairpin(r0, gap=0.1e-3)
    x = x + np.random.default_rng(3).normal(size=x.shape) * 2e-5
    le = np.linalg.norm(np.diff(x, axis=0), axis=1)
    bar = Barrier(0.5 * r0, 0.01 * r0)
    kappa = bar.stiffness(0.05, 0.1 * r0)

    def run(c):
        c.begin_step(x, None, 0.0, 1.0)
        pairs, f = c.pair_forces(x)
        J = c.jacobian(x).toarray()
        c.low_rank_max_pairs = 0
        return pairs, f, c.force(x), J, c.jacobian(x).toarray()

    on, off = _both(lambda: SelfContact(r0, le, bar, kappa), run)
    assert on[0].shape[0] >= 1 and on[0].tolist() == off[0].tolist(), \
        f"active pairs {on[0].tolist()} (kernels) vs {off[0].tolist()} (NumPy)"
    for name, a, b in zip(("pair forces", "force", "low-rank Jacobian", "sparse Jacobian"),
                          on[1:], off[1:]):
        err = np.max(np.abs(a - b)) / np.max(np.abs(b))
        assert err < 1e-10, f"{name}: kernels vs NumPy relative difference {err:.2e}"
    far = x.copy()
    far[len(x) // 2:, 2] -= 2 * r0
    on, off = _both(lambda: SelfContact(r0, le, bar, kappa),
                    lambda c: (c.force(far), c.jacobian(far)))
    assert on[1] is None and off[1] is None and not on[0].any() and not off[0].any()


def test_wall_contact_with_and_without_kernels():
    r0 = 1e-3
    x = np.column_stack([np.linspace(0, 0.02, 30), np.zeros(30),
                         r0 + np.linspace(-0.05, 2.0, 30) * r0])
    wall = PlaneWall.from_point_normal((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    bar = Barrier(0.5 * r0, 0.01 * r0)

    def run(c):
        return c.force(x), c.jacobian(x).toarray(), c.force(x + [0, 0, r0]), \
            c.jacobian(x + [0, 0, r0])

    on, off = _both(lambda: WallContact(wall, r0, np.full(30, 1e-3), bar, 1e3), run)
    for name, a, b in (("force", on[0], off[0]), ("Jacobian", on[1], off[1])):
        err = np.max(np.abs(a - b)) / np.max(np.abs(b))
        assert err < 1e-13, f"wall {name}: kernels vs NumPy relative difference {err:.2e}"
    assert not on[2].any() and on[3] is None, "beyond d_hat the wall must do nothing"
    # at exactly d_hat (the boundary of the early exit) both give zero
    edge = np.column_stack([x[:, :2], np.full(30, r0 + bar.d_hat)])
    on, off = _both(lambda: WallContact(wall, r0, np.full(30, 1e-3), bar, 1e3),
                    lambda c: c.force(edge))
    assert not on.any() and not off.any()
