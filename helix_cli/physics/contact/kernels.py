"""Compiled (Numba) kernels of the contact terms: the wall's early exit and the self-contact
broad phase, closest points, barrier, gradient and 12 x 12 Jacobian blocks of all candidate
pairs in one pass (docs/performance.md, "Contact").

The NumPy code of barrier.py, segments.py, wall.py and self.py is the reference; these kernels
evaluate the same formulas one pair at a time without temporaries (agreement to round-off:
tests/test_contact_kernels.py). They are switched with the rod's kernels (HELIX_KERNELS,
helix_cli.physics.rod.kernels.ENABLED) and compiled with the same options (machine code cached
in __pycache__).

Shapes: x (N, 3) node positions [m]; a pair (i, j), i < j, is edges i = (x_i, x_{i+1}) and
j = (x_j, x_{j+1}); its 12 coordinates are (x_i, x_{i+1}, x_j, x_{j+1}).
"""

from __future__ import annotations

import math

import numpy as np

from helix_cli.physics.rod import kernels as _rod_kernels
from helix_cli.physics.rod.kernels import njit

_PAR = 1e-12          # segments.py: |e1 x e2|^2 below this fraction of |e1|^2 |e2|^2: parallel


_NUMPY_ONLY = False    # use_numpy_reference: the contact terms alone on their NumPy path


def enabled() -> bool:
    """True when the compiled contact kernels are in use (the rod's switch, HELIX_KERNELS,
    unless use_numpy_reference(True))."""
    return _rod_kernels.ENABLED and not _NUMPY_ONLY


def use_numpy_reference(on: bool) -> None:
    """Evaluate the contact terms by their NumPy reference while the rod keeps its kernels
    (benchmarks and tests compare the two)."""
    global _NUMPY_ONLY
    _NUMPY_ONLY = bool(on)


# --- wall ---------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def min_height(x, point, normal):
    """min_i (x_i - point) . normal [m] over the nodes x (N, 3)."""
    h = np.inf
    for i in range(x.shape[0]):
        v = ((x[i, 0] - point[0]) * normal[0] + (x[i, 1] - point[1]) * normal[1]
             + (x[i, 2] - point[2]) * normal[2])
        if v < h:
            h = v
    return h


# --- displacements, edge lengths ----------------------------------------------------------

@njit(cache=True, error_model="numpy")
def same(a, b):
    """True when the positions a and b (N, 3) are equal element by element (the caches' key)."""
    if a.shape != b.shape:
        return False
    for i in range(a.shape[0]):
        for c in range(a.shape[1]):
            if a[i, c] != b[i, c]:
                return False
    return True


@njit(cache=True, error_model="numpy")
def max_displacement(x, c):
    """Largest node distance between positions x and c (N, 3) [m]."""
    m = 0.0
    for i in range(x.shape[0]):
        d0 = x[i, 0] - c[i, 0]
        d1 = x[i, 1] - c[i, 1]
        d2 = x[i, 2] - c[i, 2]
        v = d0 * d0 + d1 * d1 + d2 * d2
        if v > m:
            m = v
    return math.sqrt(m)


@njit(cache=True, error_model="numpy")
def max_edge_length(x):
    """Longest edge |x_{i+1} - x_i| [m]."""
    m = 0.0
    for i in range(x.shape[0] - 1):
        d0 = x[i + 1, 0] - x[i, 0]
        d1 = x[i + 1, 1] - x[i, 1]
        d2 = x[i + 1, 2] - x[i, 2]
        v = d0 * d0 + d1 * d1 + d2 * d2
        if v > m:
            m = v
    return math.sqrt(m)


@njit(cache=True, error_model="numpy")
def min_pair_midpoint_distance(x, pairs):
    """Smallest midpoint distance [m] of the edge pairs (P, 2); inf without pairs."""
    m = np.inf
    for k in range(pairs.shape[0]):
        i, j = pairs[k, 0], pairs[k, 1]
        d0 = 0.5 * (x[i, 0] + x[i + 1, 0]) - 0.5 * (x[j, 0] + x[j + 1, 0])
        d1 = 0.5 * (x[i, 1] + x[i + 1, 1]) - 0.5 * (x[j, 1] + x[j + 1, 1])
        d2 = 0.5 * (x[i, 2] + x[i + 1, 2]) - 0.5 * (x[j, 2] + x[j + 1, 2])
        v = d0 * d0 + d1 * d1 + d2 * d2
        if v < m:
            m = v
    return math.sqrt(m)


# --- broad phase: sweep and prune on the edge midpoints -----------------------------------

@njit(cache=True, error_model="numpy")
def _argsort_insertion(key):
    """Indices sorting key (n,) ascending, by insertion (the edge midpoints along the rod's
    longest extent are nearly sorted already: ~O(n); compiles in a fraction of np.argsort's
    time)."""
    n = key.shape[0]
    order = np.arange(n)
    for a in range(1, n):
        v = order[a]
        kv = key[v]
        b = a - 1
        while b >= 0 and key[order[b]] > kv:
            order[b + 1] = order[b]
            b -= 1
        order[b + 1] = v
    return order


@njit(cache=True, error_model="numpy")
def near_pairs(x, radius, s0, min_arc):
    """(P, 2) edge pairs i < j with midpoint distance <= radius [m] and rest arc-length
    separation s0[j] - s0[i + 1] >= min_arc [m], in lexicographic order: the midpoints are
    sorted along the coordinate axis of their largest extent and each one is compared only
    with those within `radius` along it (sweep and prune), not with all pairs."""
    ne = x.shape[0] - 1
    mid = np.empty((ne, 3))
    for e in range(ne):
        for c in range(3):
            mid[e, c] = 0.5 * (x[e, c] + x[e + 1, c])
    axis, extent = 0, -1.0
    for c in range(3):
        lo, hi = np.inf, -np.inf
        for e in range(ne):
            if mid[e, c] < lo:
                lo = mid[e, c]
            if mid[e, c] > hi:
                hi = mid[e, c]
        if hi - lo > extent:
            axis, extent = c, hi - lo
    key = mid[:, axis].copy()
    order = _argsort_insertion(key)
    r2 = radius * radius
    cap = 64
    out = np.empty((cap, 2), dtype=np.int64)
    n = 0
    for a in range(ne):
        p = order[a]
        for b in range(a + 1, ne):
            q = order[b]
            if key[q] - key[p] > radius:
                break
            i, j = (p, q) if p < q else (q, p)
            if s0[j] - s0[i + 1] < min_arc:
                continue
            d0 = mid[i, 0] - mid[j, 0]
            d1 = mid[i, 1] - mid[j, 1]
            d2 = mid[i, 2] - mid[j, 2]
            if d0 * d0 + d1 * d1 + d2 * d2 > r2:
                continue
            if n == cap:                 # grow (an element loop: a 2-D slice copy costs
                cap *= 2                     # ~10 s of Numba compile time)
                grown = np.empty((cap, 2), dtype=np.int64)
                for k in range(n):
                    grown[k, 0] = out[k, 0]
                    grown[k, 1] = out[k, 1]
                out = grown
            out[n, 0] = i
            out[n, 1] = j
            n += 1
    # lexicographic order: bucket by i (counting sort), then j by insertion within a bucket
    start = np.zeros(ne + 1, dtype=np.int64)
    for k in range(n):
        start[out[k, 0] + 1] += 1
    for e in range(ne):
        start[e + 1] += start[e]
    fill = start[:ne].copy()
    res = np.empty((n, 2), dtype=np.int64)
    for k in range(n):
        i = out[k, 0]
        res[fill[i], 0] = i
        res[fill[i], 1] = out[k, 1]
        fill[i] += 1
    for e in range(ne):
        for a in range(start[e] + 1, start[e + 1]):
            v = res[a, 1]
            b = a - 1
            while b >= start[e] and res[b, 1] > v:
                res[b + 1, 1] = res[b, 1]
                b -= 1
            res[b + 1, 1] = v
    return res


# --- barrier ------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy", inline="always")
def _log_barrier(d, d_hat):
    r = d - d_hat
    lg = math.log(d / d_hat)
    return -r * r * lg, -2.0 * r * lg - r * r / d, -2.0 * lg - 4.0 * r / d + r * r / (d * d)


@njit(cache=True, error_model="numpy")
def barrier(d, d_hat, d_min):
    """(b, b', b'') of barrier.Barrier at one gap d [m] (zero for d >= d_hat)."""
    if d >= d_hat:
        return 0.0, 0.0, 0.0
    if d >= d_min:
        return _log_barrier(d, d_hat)
    b0, db0, d2b0 = _log_barrier(d_min, d_hat)
    s = d - d_min
    return b0 + db0 * s + 0.5 * d2b0 * s * s, db0 + d2b0 * s, d2b0


# --- self-contact: narrow phase, force and Jacobian blocks ---------------------------------

@njit(cache=True, error_model="numpy")
def self_contact(x, pairs, two_r0, d_hat, d_min, kappa, force, act, gaps, blocks, lr_l,
                 lr_lc, lr_rank):
    """Active pairs of `pairs` (P, 2) at x (N, 3): for each pair with gap
    g = dist(segment i, segment j) - two_r0 < d_hat, its index into `pairs` (act), its gap
    (gaps [m]), its force -kappa b'(g) grad d added to force (N, 3) [N] and its 12 x 12 block
    dF/dx = -kappa (b'' grad d grad d^T + b' hess d) [N/m] (blocks); returns their count.
    Closest points, gradient and Hessian as segments.py (Ericson; envelope theorem; value
    function F_xx - f_xy f_yy^-1 f_yx on the free parameters).

    The block's factors of rank r <= 5 (lr_l (P, 12, 5), lr_lc (P, 12, 5), lr_rank (P,)):
    block = L C L^T with L = [w (x) e_0, w (x) e_1, w (x) e_2, f_xs, f_xt (free ones)] and,
    as grad d = sum_m uhat_m w (x) e_m, C = -kappa [(b'/d) I + (b'' - b'/d) uhat uhat^T] on
    the first three and +kappa b'/(2 d) f_yy^-1 on the free parameters; lr_lc = L C."""
    na = 0
    w = np.empty(4)
    fx = np.empty(12)
    g12 = np.empty(12)
    fxs = np.empty(12)
    fxt = np.empty(12)
    H = np.empty((12, 12))
    dws = (-1.0, 1.0, 0.0, 0.0)
    dwt = (0.0, 0.0, 1.0, -1.0)
    for k in range(pairs.shape[0]):
        i, j = pairs[k, 0], pairs[k, 1]
        e1 = (x[i + 1, 0] - x[i, 0], x[i + 1, 1] - x[i, 1], x[i + 1, 2] - x[i, 2])
        e2 = (x[j + 1, 0] - x[j, 0], x[j + 1, 1] - x[j, 1], x[j + 1, 2] - x[j, 2])
        r = (x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2])
        a = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]
        e = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]
        b = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]
        c = e1[0] * r[0] + e1[1] * r[1] + e1[2] * r[2]
        f = e2[0] * r[0] + e2[1] * r[1] + e2[2] * r[2]
        den = a * e - b * b
        if den <= _PAR * a * e:
            s = 0.0
        else:
            s = min(max((b * f - c * e) / den, 0.0), 1.0)
        t = (b * s + f) / e
        tc = min(max(t, 0.0), 1.0)
        if tc != t:
            s = min(max((b * tc - c) / a, 0.0), 1.0)
        t = tc
        u0 = x[i, 0] + s * e1[0] - x[j, 0] - t * e2[0]
        u1 = x[i, 1] + s * e1[1] - x[j, 1] - t * e2[1]
        u2 = x[i, 2] + s * e1[2] - x[j, 2] - t * e2[2]
        F = u0 * u0 + u1 * u1 + u2 * u2
        d = math.sqrt(F)
        g = d - two_r0
        if not g < d_hat:
            continue
        _, db, d2b = barrier(g, d_hat, d_min)
        u = (u0, u1, u2)
        w[0], w[1], w[2], w[3] = 1.0 - s, s, -(1.0 - t), -t
        for p in range(4):
            for m in range(3):
                fx[3 * p + m] = 2.0 * w[p] * u[m]
                g12[3 * p + m] = fx[3 * p + m] / (2.0 * d)
        nodes = (i, i + 1, j, j + 1)
        cf = -kappa * db
        for p in range(4):
            for m in range(3):
                force[nodes[p], m] += cf * g12[3 * p + m]
        # Hessian of F: f_xx - f_xy f_yy^-1 f_yx on the free parameters
        for p in range(4):
            for m in range(3):
                fxs[3 * p + m] = 2.0 * (dws[p] * u[m] + w[p] * e1[m])
                fxt[3 * p + m] = 2.0 * (dwt[p] * u[m] - w[p] * e2[m])
        for r1 in range(12):
            for r2 in range(12):
                H[r1, r2] = 2.0 * w[r1 // 3] * w[r2 // 3] if r1 % 3 == r2 % 3 else 0.0
        fs = 0.0 < s < 1.0
        ft = 0.0 < t < 1.0
        iss, itt, ist = 0.0, 0.0, 0.0
        if fs and ft:
            yss, ytt, yst = 2.0 * a, 2.0 * e, -2.0 * b
            det = yss * ytt - yst * yst
            iss, itt, ist = ytt / det, yss / det, -yst / det
            for r1 in range(12):
                for r2 in range(12):
                    H[r1, r2] -= (fxs[r1] * (iss * fxs[r2] + ist * fxt[r2])
                                  + fxt[r1] * (ist * fxs[r2] + itt * fxt[r2]))
        elif fs:
            iss = 1.0 / (2.0 * a)
            for r1 in range(12):
                for r2 in range(12):
                    H[r1, r2] -= fxs[r1] * iss * fxs[r2]
        elif ft:
            itt = 1.0 / (2.0 * e)
            for r1 in range(12):
                for r2 in range(12):
                    H[r1, r2] -= fxt[r1] * itt * fxt[r2]
        inv2d, inv4d3 = 1.0 / (2.0 * d), 1.0 / (4.0 * d * d * d)
        for r1 in range(12):
            for r2 in range(12):
                hess = H[r1, r2] * inv2d - fx[r1] * fx[r2] * inv4d3
                blocks[na, r1, r2] = -kappa * (d2b * g12[r1] * g12[r2] + db * hess)
        # low-rank factors L, L C of the block (see the doc)
        for r1 in range(12):
            for c5 in range(5):
                lr_l[na, r1, c5] = 0.0
                lr_lc[na, r1, c5] = 0.0
        uh = (u0 / d, u1 / d, u2 / d)
        for p in range(4):
            for m in range(3):
                lr_l[na, 3 * p + m, m] = w[p]
                for c3 in range(3):
                    cw = -kappa * (d2b - db / d) * uh[m] * uh[c3]
                    if m == c3:
                        cw -= kappa * db / d
                    lr_lc[na, 3 * p + m, c3] = w[p] * cw
        rk = 3
        cm = kappa * db / (2.0 * d)
        if fs and ft:
            for r1 in range(12):
                lr_l[na, r1, 3] = fxs[r1]
                lr_l[na, r1, 4] = fxt[r1]
                lr_lc[na, r1, 3] = cm * (fxs[r1] * iss + fxt[r1] * ist)
                lr_lc[na, r1, 4] = cm * (fxs[r1] * ist + fxt[r1] * itt)
            rk = 5
        elif fs or ft:
            for r1 in range(12):
                v = fxs[r1] if fs else fxt[r1]
                lr_l[na, r1, 3] = v
                lr_lc[na, r1, 3] = cm * v * (iss if fs else itt)
            rk = 4
        lr_rank[na] = rk
        act[na] = k
        gaps[na] = g
        na += 1
    return na


# --- wall: force and node blocks -----------------------------------------------------------

@njit(cache=True, error_model="numpy")
def wall_contact(x, point, normal, r0, d_hat, d_min, kappa, weights, force, stiff):
    """Nodes of x (N, 3) with gap g_i = (x_i - point) . normal - r0 < d_hat: the barrier
    force -kappa w_i b'(g_i) normal added to force (N, 3) [N] and the normal stiffness
    -kappa w_i b''(g_i) [N/m] written to stiff (N,) (zero elsewhere); returns their count."""
    na = 0
    for i in range(x.shape[0]):
        stiff[i] = 0.0
        g = ((x[i, 0] - point[0]) * normal[0] + (x[i, 1] - point[1]) * normal[1]
             + (x[i, 2] - point[2]) * normal[2]) - r0
        if not g < d_hat:
            continue
        _, db, d2b = barrier(g, d_hat, d_min)
        c = -kappa * weights[i] * db
        force[i, 0] += c * normal[0]
        force[i, 1] += c * normal[1]
        force[i, 2] += c * normal[2]
        stiff[i] = -kappa * weights[i] * d2b
        na += 1
    return na


@njit(cache=True, error_model="numpy")
def low_rank_fill(pairs, lr_l, lr_lc, lr_rank, n):
    """(left (n, R), right (R, n)) with left @ right = sum_p E_p L_p C_p L_p^T E_p^T over the
    active pairs (P, 2) (E_p: the selection of the pair's 12 coordinates; R = sum of ranks)."""
    R = 0
    for p in range(pairs.shape[0]):
        R += lr_rank[p]
    left = np.zeros((n, R))
    right = np.zeros((R, n))
    col = 0
    for p in range(pairs.shape[0]):
        i, j = pairs[p, 0], pairs[p, 1]
        nodes = (i, i + 1, j, j + 1)
        for c5 in range(lr_rank[p]):
            for q in range(4):
                for m in range(3):
                    row = 3 * nodes[q] + m
                    left[row, col] = lr_lc[p, 3 * q + m, c5]
                    right[col, row] = lr_l[p, 3 * q + m, c5]
            col += 1
    return left, right
