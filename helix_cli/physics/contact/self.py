"""Self-contact between non-adjacent edges of the rod (an ExternalForce, physics/forces.py).

Edge e joins nodes e and e + 1; as a capsule of radius r0 its surface is r0 from the segment,
so edges i and j have the gap g_ij = dist(segment i, segment j) - 2 r0 [m] (segments.py).
The energy is E = k sum_pairs b(g_ij) with the barrier b of barrier.py and a stiffness k
[N/m] per pair (not per length: a crossing is a point contact, which carries the load of a
whole length of rod), so a pair pushes its four nodes apart with F = -k b'(g) grad d and
dF/dx = -k (b'' grad d grad d^T + b' hess d): a 12 x 12 block per pair, assembled into a
sparse (3N, 3N) Jacobian.

Pairs: only edges far apart along the rod take part: their rest arc-length separation (from
the end of the first to the start of the second) must be at least pi (r0 + d_hat / 2), the
half circle on which two points of the centreline can come within 2 r0 + d_hat of each other;
a closer pair would need a radius of curvature below r0 + d_hat / 2. Candidate pairs come from
a scipy.spatial.cKDTree on the edge midpoints (query_pairs with radius 2 r0 + d_hat + the
longest current edge, which contains every pair with g < d_hat); distances, gradients and
Hessians are vectorized over the candidates. No pair within d_hat: `force` returns zeros and
`jacobian` None. With few active pairs (low_rank_max_pairs) the Jacobian is returned as a
LowRankJacobian (each 12 x 12 block by its eigenvectors, rank <= 12 per pair), so the Newton
system keeps the banded Woodbury solve of the fluid drag; with more, as a sparse matrix.

Candidates through a Verlet list (docs/performance.md, "Contact"): the cKDTree search runs
with the radius enlarged by a skin (SKIN_RATIO (2 r0 + d_hat)) and its far pairs are kept;
while no node has moved more than skin / 4 since that search, midpoint distances and edge
lengths have changed by less than skin / 2, so the kept pairs contain every candidate and are
only filtered by their current midpoint distance, and while the nodes have moved less than a
quarter of the margin between the kept pairs' smallest midpoint distance and the search
radius, none of them can be a candidate and the filter is skipped too; `begin_step` sets the
same margin once per step from the step's start, which the step's Newton iterates (close to
it) mostly stay within, so they usually need neither search nor filter. Pairs are in
lexicographic order, whichever search found them, so a long-lived SelfContact returns exactly
what a fresh one returns. The active pairs of the last positions are kept too: `force` and
`jacobian` at the same iterate filter once.

Compiled path (kernels.py, on with the rod's kernels): the Verlet list is rebuilt by a sweep
and prune instead of the cKDTree (the same pairs), and one kernel call per iterate evaluates
every kept pair (no midpoint filter needed: the kernel tests the gap itself), giving the
active pairs, the force, the 12 x 12 blocks and their rank <= 5 factors, from which the
LowRankJacobian is assembled without an eigen-decomposition. Per iterate with no pair in
reach (`_quiet`): one compiled displacement check against the step's margin.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from helix_cli.physics.contact import kernels as K
from helix_cli.physics.contact.barrier import Barrier
from helix_cli.physics.contact.segments import closest, distance_derivatives, gradient_of
from helix_cli.physics.forces import LowRankJacobian

SKIN_RATIO = 1.0      # skin of the candidate search, in units of 2 r0 + d_hat (see module doc)


def _max_displacement(x: np.ndarray, c: np.ndarray) -> float:
    """Largest node distance between positions x and c (N, 3) [m]."""
    if K.enabled():
        return K.max_displacement(x, c)
    d = x - c
    return math.sqrt(float(np.max(np.einsum("ij,ij->i", d, d))))


def _max_edge_length(x: np.ndarray) -> float:
    """Longest edge of the positions x (N, 3) [m]."""
    if K.enabled():
        return K.max_edge_length(x)
    return float(np.max(np.linalg.norm(x[1:] - x[:-1], axis=1)))


class SelfContact:
    """Barrier self-contact of a rod of radius r0 [m].

    rest_edge_lengths: (N-1,) [m]; kappa: barrier stiffness of a pair [N/m]
    (Barrier.stiffness of a force [N]).
    """

    # up to this many active pairs the Jacobian is a LowRankJacobian (it joins the fluid's in
    # the banded Woodbury solve, integrator/linear.py); more: a sparse matrix (sparse LU)
    low_rank_max_pairs = 8

    def __init__(self, r0: float, rest_edge_lengths: np.ndarray, barrier: Barrier,
                 kappa: float):
        self.r0 = float(r0)
        self.barrier = barrier
        self.kappa = float(kappa)
        le = np.asarray(rest_edge_lengths, dtype=float)
        self.n_edges = le.size
        self._le = le
        self._s0 = np.concatenate([[0.0], np.cumsum(le)])       # arc length at node e [m]
        self.min_arc = math.pi * (self.r0 + 0.5 * barrier.d_hat)
        self.skin = SKIN_RATIO * (2.0 * self.r0 + barrier.d_hat)
        self._ref_x = None        # positions of the last cKDTree search (the Verlet list's)
        self._ref_lmax = 0.0
        self._ref_dmin = 0.0
        self._step_ref = None     # (x at the step's start, d_all, 2 r0 + d_hat + l_max): begin_step
        self._list = np.zeros((0, 2), dtype=np.int64)
        self._last = None         # (x, pairs, gaps, geometry, compiled?) of the last _active
        self._buffers = None      # the compiled kernel's per-pair outputs (_evaluate)

    # --- geometry ------------------------------------------------------------------------
    def _rebuild(self, x: np.ndarray, lmax: float) -> None:
        """The Verlet list at x: far pairs with midpoints within the enlarged radius, and the
        smallest midpoint distance among them."""
        radius = 2.0 * self.r0 + self.barrier.d_hat + lmax + self.skin
        self._ref_x, self._ref_lmax = x.copy(), lmax
        if K.enabled():             # the same pairs by a compiled sweep and prune
            self._list = K.near_pairs(x, radius, self._s0, self.min_arc)
            self._ref_dmin = K.min_pair_midpoint_distance(x, self._list)
            return
        mid = 0.5 * (x[:-1] + x[1:])
        pairs = cKDTree(mid).query_pairs(radius, output_type="ndarray")
        if pairs.size:
            pairs = np.sort(pairs, axis=1)
            i, j = pairs[:, 0], pairs[:, 1]
            pairs = pairs[self._s0[j] - self._s0[i + 1] >= self.min_arc]
            pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        self._list = pairs.reshape(-1, 2).astype(np.int64)
        d = mid[self._list[:, 0]] - mid[self._list[:, 1]]
        self._ref_dmin = float(np.sqrt(np.min(np.einsum("ij,ij->i", d, d), initial=np.inf)))

    def _kept(self, x: np.ndarray, step_margin: bool = True):
        """(pairs, l_max): the kept Verlet list (rebuilt if stale), a superset of the
        candidates at x, and the longest edge at x [m]; or no pairs (and l_max None) when the
        margins of candidate_pairs' doc show that none of them can be a candidate."""
        st = self._step_ref
        if step_margin and st is not None and st[0].shape == x.shape and \
                4.0 * _max_displacement(x, st[0]) < st[1] - st[2]:
            return self._list[:0], None
        c = self._ref_x
        valid = False
        if c is not None and c.shape == x.shape:
            m = _max_displacement(x, c)
            base = 2.0 * self.r0 + self.barrier.d_hat + self._ref_lmax
            if m <= 0.25 * self.skin and 4.0 * m < self._ref_dmin - base:
                return self._list[:0], None
            valid = m <= 0.25 * self.skin
        lmax = _max_edge_length(x)
        if not valid:
            self._rebuild(x, lmax)
        return self._list, lmax

    def candidate_pairs(self, x: np.ndarray) -> np.ndarray:
        """(P, 2) edge pairs i < j that can be within d_hat, far enough apart along the rod
        (rest arc length between them >= min_arc), in lexicographic order.

        With m the largest node displacement since the last search (so midpoint distances
        and edge lengths changed by at most 2 m), the kept list holds every candidate while
        m <= skin / 4, and none of them is one while m < (d_min - 2 r0 - d_hat - l_max) / 4
        (d_min, l_max: smallest midpoint distance and longest edge at the search)."""
        pairs, lmax = self._kept(x)
        if pairs.shape[0] == 0:
            return pairs
        i, j = pairs[:, 0], pairs[:, 1]
        mid = 0.5 * (x[:-1] + x[1:])
        dm = mid[i] - mid[j]
        near = np.einsum("ij,ij->i", dm, dm) <= (2.0 * self.r0 + self.barrier.d_hat + lmax) ** 2
        return pairs[near]

    def _ends(self, x, pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        return x[i], x[i + 1], x[j], x[j + 1]

    def _geometry(self, x: np.ndarray):
        """(pairs (P, 2), gaps (P,) [m], (d, s, t, u) of segments.closest or None)."""
        pairs = self.candidate_pairs(x)
        if pairs.shape[0] == 0:
            return pairs, np.zeros(0), None
        geo = closest(*self._ends(x, pairs))
        return pairs, geo[0] - 2.0 * self.r0, geo

    def gaps(self, x: np.ndarray):
        """(pairs (P, 2), gaps (P,) [m]) of the candidate pairs."""
        pairs, g, _ = self._geometry(x)
        return pairs, g

    def min_gap(self, x: np.ndarray) -> float | None:
        """Smallest gap over the candidate pairs [m]; None if no pair is a candidate (every
        non-excluded pair is farther than 2 r0 + d_hat + an edge length apart)."""
        _, g = self.gaps(x)
        return float(g.min()) if g.size else None

    def _active(self, x, geometry: bool = False):
        """(pairs, gaps) of the pairs within d_hat (and with geometry their (d, s, t, u), or
        with the compiled kernels the force (N, 3) [N] and the blocks (P, 12, 12) [N/m])."""
        last = self._last
        compiled = K.enabled()
        if last is not None and last[4] != compiled:       # the other path's cache
            last = None
        if compiled:
            if last is None or not K.same(last[0], x):
                last = self._last = self._evaluate(np.ascontiguousarray(x, dtype=float))
        elif last is None or last[0].shape != x.shape or not np.array_equal(last[0], x):
            pairs, g, geo = self._geometry(x)
            on = g < self.barrier.d_hat
            geo = None if geo is None else tuple(a[on] for a in geo)
            last = self._last = (x.copy(), pairs[on], g[on], geo, False)
        return (last[1], last[2], last[3]) if geometry else (last[1], last[2])

    def _evaluate(self, x):
        """(x, active pairs, gaps, (force, blocks, low-rank factors), True) at x by the
        compiled kernel over the kept Verlet list (kernels.self_contact); no pair in reach:
        nothing is evaluated."""
        kept, _ = self._kept(x, step_margin=False)     # force/jacobian checked it (_quiet)
        p = kept.shape[0]
        if p == 0:
            return (x.copy(), kept, np.zeros(0), None, True)
        buf = self._buffers
        if buf is None or buf[0].shape[0] < p:          # per-pair outputs, reused
            cap = max(p, 16)
            buf = self._buffers = (np.empty(cap, dtype=np.int64), np.empty(cap),
                                   np.empty((cap, 12, 12)), np.empty((cap, 12, 5)),
                                   np.empty((cap, 12, 5)), np.empty(cap, dtype=np.int64))
        act, gaps, blocks, lr_l, lr_lc, lr_rank = buf
        force = np.zeros(x.shape)
        na = K.self_contact(np.ascontiguousarray(x, dtype=float), kept, 2.0 * self.r0,
                            self.barrier.d_hat, self.barrier.d_min, self.kappa, force, act,
                            gaps, blocks, lr_l, lr_lc, lr_rank)
        if na == 0:
            return (x.copy(), kept[:0], np.zeros(0), None, True)
        return (x.copy(), kept[act[:na]], gaps[:na].copy(),
                (force, blocks[:na].copy(), (lr_l[:na].copy(), lr_lc[:na].copy(),
                                             lr_rank[:na].copy())), True)

    def pair_forces(self, x: np.ndarray):
        """(pairs (P, 2), magnitude (P,) [N] of the contact force of each active pair)."""
        pairs, g = self._active(x)
        if pairs.shape[0] == 0:
            return pairs, np.zeros(0)
        _, db, _ = self.barrier(g)
        return pairs, -self.kappa * self._weight(pairs) * db

    def _weight(self, pairs):
        return np.ones(pairs.shape[0])

    def energy(self, x: np.ndarray) -> float:
        pairs, g = self._active(x)
        if pairs.shape[0] == 0:
            return 0.0
        b, _, _ = self.barrier(g)
        return float(self.kappa * np.sum(self._weight(pairs) * b))

    @staticmethod
    def _coords(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        nodes = np.stack([i, i + 1, j, j + 1], axis=1)                  # (P, 4)
        return (3 * nodes[:, :, None] + np.arange(3)[None, None, :]).reshape(-1, 12)

    # --- ExternalForce -------------------------------------------------------------------
    def begin_step(self, x, v, t, dt) -> None:
        """At the step's start x (N, 3): the smallest midpoint distance d_all of any far pair
        (the kept list's at x, and for the pairs not kept the bound the skin gives), so that
        the step's Newton iterates, which move little from x, skip the search while
        4 |x_iterate - x|_max < d_all - (2 r0 + d_hat + l_max(x))."""
        x = np.asarray(x, dtype=float)
        lmax = _max_edge_length(x)
        c = self._ref_x
        m = _max_displacement(x, c) if c is not None and c.shape == x.shape else math.inf
        if m > 0.25 * self.skin:
            self._rebuild(x, lmax)
            m = 0.0
        pairs = self._list
        d_list = math.inf
        if pairs.shape[0] and K.enabled():
            d_list = K.min_pair_midpoint_distance(x, pairs)
        elif pairs.shape[0]:
            mid = 0.5 * (x[:-1] + x[1:])
            dm = mid[pairs[:, 0]] - mid[pairs[:, 1]]
            d_list = math.sqrt(float(np.min(np.einsum("ij,ij->i", dm, dm))))
        d_rest = 2.0 * self.r0 + self.barrier.d_hat + self._ref_lmax + self.skin - 2.0 * m
        self._step_ref = (x.copy(), min(d_list, d_rest),
                          2.0 * self.r0 + self.barrier.d_hat + lmax)

    def _quiet(self, x: np.ndarray) -> bool:
        """True when the step's margin (begin_step) shows that no pair can be within reach
        at x: one compiled displacement check, no cache look-up (kernels only)."""
        st = self._step_ref
        return K.enabled() and st is not None and st[0].shape == x.shape and \
            4.0 * K.max_displacement(x, st[0]) < st[1] - st[2]

    def force(self, x_new: np.ndarray) -> np.ndarray:
        if self._quiet(x_new):
            return np.zeros(x_new.shape)
        out = np.zeros(x_new.shape)
        pairs, g, geo = self._active(x_new, geometry=True)
        if pairs.shape[0] == 0:
            return out
        if K.enabled():
            return geo[0].copy()
        grad = gradient_of(*geo)
        _, db, _ = self.barrier(g)
        f = (-self.kappa * self._weight(pairs) * db)[:, None] * grad       # (P, 12)
        flat = out.reshape(-1)
        np.add.at(flat, self._coords(pairs).reshape(-1), f.reshape(-1))
        return out

    def jacobian(self, x_new: np.ndarray):
        if self._quiet(x_new):
            return None
        pairs, g, geo = self._active(x_new, geometry=True)
        if pairs.shape[0] == 0:
            return None
        if K.enabled():
            blocks = geo[1]
        else:
            _, grad, hess = distance_derivatives(*self._ends(x_new, pairs))
            _, db, d2b = self.barrier(g)
            c = self.kappa * self._weight(pairs)
            blocks = -(c * d2b)[:, None, None] * grad[:, :, None] * grad[:, None, :] \
                - (c * db)[:, None, None] * hess                           # dF/dx (P, 12, 12)
        n = x_new.size
        if pairs.shape[0] <= self.low_rank_max_pairs and K.enabled():
            # the blocks' analytic factors (kernels.self_contact)
            return LowRankJacobian(*K.low_rank_fill(pairs, *geo[2], n))
        idx = self._coords(pairs)
        if pairs.shape[0] <= self.low_rank_max_pairs:
            return self._low_rank(blocks, idx, n)
        rows = np.broadcast_to(idx[:, :, None], blocks.shape).reshape(-1)
        cols = np.broadcast_to(idx[:, None, :], blocks.shape).reshape(-1)
        return sp.coo_matrix((blocks.reshape(-1), (rows, cols)), shape=(n, n)).tocsr()

    @staticmethod
    def _low_rank(blocks: np.ndarray, idx: np.ndarray, n: int) -> LowRankJacobian:
        """sum_p E_p B_p E_p^T as left @ right: each symmetric 12 x 12 block by its
        eigenvectors with non-negligible eigenvalues (B_p = V diag(lam) V^T), E_p the
        selection of its 12 coordinates."""
        lam, vec = np.linalg.eigh(0.5 * (blocks + blocks.transpose(0, 2, 1)))
        keep = np.abs(lam) > 1e-12 * np.max(np.abs(lam), axis=1, keepdims=True)
        p_of, col = np.nonzero(keep)                   # pair and eigenvalue of each column
        k = p_of.size
        left = np.zeros((n, k))
        right = np.zeros((k, n))
        v = vec[p_of, :, col]                          # (k, 12) eigenvectors
        rows = idx[p_of]                               # (k, 12) their coordinates
        cols = np.broadcast_to(np.arange(k)[:, None], rows.shape)
        left[rows, cols] = v * lam[p_of, col][:, None]   # a column's 12 rows are distinct
        right[cols, rows] = v
        return LowRankJacobian(left, right)

    def end_step(self, x_new, v_new) -> None:
        pass
