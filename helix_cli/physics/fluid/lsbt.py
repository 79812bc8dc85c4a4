"""Geometry matrix A of Lighthill's slender body theory, free space or beside a wall.

U = A F  (Eq. 11) with U_{3q+i} = u_i^q (velocity of node q [m/s]) and F_{3p+j} = f_j^p (force
node p exerts ON the fluid [N]); nodes are 0-based here, Eq. 11 is 1-based.  A is (3N, 3N)
[m/(N s)] and symmetric (Oseen and Blake tensors are reciprocal).

Off-diagonal blocks (q != p): the Oseen tensor (Eq. 12) plus, with a wall, the image part of
Blake's tensor (Eq. 18, via `wall.blake_image_blocks`).

Diagonal blocks (Lighthill's local term, Eqs. 8-9):
  local_term='paper'       Eq. 12 as printed: 2 (I - t t^T) / (8 pi mu Delta_q), Delta_q = the
                           edge length (mean of the adjacent edges; an end node its single edge).
  local_term='consistent'  (default) the discrete form of Eq. 8 for any edge length:
                           [2 (I - t t^T) + L_q (I + t t^T)] / (8 pi mu V_q), V_q the Voronoi
                           length of node q (half of each adjacent edge) so that f(s) = F^q/V_q,
                           and L_q = sum over the adjacent edges e of ln(|e| / (2 delta)).
                           The node sum over p != q covers |s' - s| > |e|/2 on each side, Eq. 8
                           covers |r| > delta; L_q (I + t t^T) is the straight-segment Stokeslet
                           integral over the gap delta < |s' - s| < |e|/2 (negative when the
                           edges are shorter than 2 delta).  At the paper's resolution
                           |e| = 2 delta = r0 sqrt(e) we have L_q = 0 and the two options differ
                           only at the two end nodes (V = Delta/2 there); away from it, only
                           'consistent' gives forces that converge as N grows.
Self-image: with a wall and self_image=True (default) the image of node q's own Stokeslet,
G^img(x^q, x^q) (regular, ~ 1/h), is added to the diagonal block: it is the leading wall
correction of a body's own mobility (Faxen/Lorentz: -9a/16h, -9a/8h for a sphere).  Eq. 18 as
printed adds A^img only for q != p: `self_image=False`.

t^q: unit node tangent, the normalised mean of the adjacent edge tangents (an end node: its
single edge).  delta = r0 sqrt(e) / 2 (Eq. 8).
"""

from __future__ import annotations

import math
import threading

import numpy as np

from helix_cli.physics.fluid.wall import PlaneWall, _check_heights
from helix_cli.physics.rod import kernels
from helix_cli.physics.rod.kernels import njit

LOCAL_TERMS = ("consistent", "paper")


def cutoff_length(r0: float) -> float:
    """Lighthill's natural cutoff delta = r0 sqrt(e) / 2 [m] (Eq. 8)."""
    return r0 * math.sqrt(math.e) / 2.0


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("...k,...k->...", v, v))


def edge_lengths(x: np.ndarray) -> np.ndarray:
    """|e^i| for positions x (N, 3) [m] -> (N-1,) [m]."""
    return _norm(np.diff(x, axis=0))


def node_tangents(x: np.ndarray) -> np.ndarray:
    """Unit tangent at each node (N, 3): normalised mean of adjacent edge tangents."""
    e = np.diff(x, axis=0)
    te = e / _norm(e)[:, None]
    t = np.empty((len(x), 3))
    t[0] = te[0]
    t[-1] = te[-1]
    mid = te[:-1] + te[1:]
    t[1:-1] = mid / _norm(mid)[:, None]
    return t


def voronoi_lengths(x: np.ndarray) -> np.ndarray:
    """Voronoi length of each node (N,) [m]: half of each adjacent edge."""
    le = edge_lengths(x)
    v = np.zeros(len(x))
    v[:-1] += 0.5 * le
    v[1:] += 0.5 * le
    return v


def local_blocks(x: np.ndarray, mu: float, r0: float, local_term: str = "consistent") -> np.ndarray:
    """Diagonal blocks of A (Lighthill's local term), (N, 3, 3) [m/(N s)]; see module doc."""
    if local_term not in LOCAL_TERMS:
        raise ValueError(f"local_term must be one of {LOCAL_TERMS}, got {local_term!r}")
    x = np.asarray(x, dtype=float)
    t = node_tangents(x)
    tt = t[:, :, None] * t[:, None, :]
    le = edge_lengths(x)
    n = len(x)
    if local_term == "paper":
        delta_q = np.empty(n)
        delta_q[0], delta_q[-1] = le[0], le[-1]
        delta_q[1:-1] = 0.5 * (le[:-1] + le[1:])
        coef = 2.0 / (8.0 * math.pi * mu * delta_q)
        out = tt * (-coef)[:, None, None]                         # Eq. 12: 2 (I - t t^T) / Delta
        for k in range(3):
            out[:, k, k] += coef
        return out
    gap = np.log(le / (2.0 * cutoff_length(r0)))
    big_l = np.zeros(n)
    big_l[:-1] += gap
    big_l[1:] += gap
    v = np.zeros(n)
    v[:-1] += 0.5 * le
    v[1:] += 0.5 * le
    s = 1.0 / (8.0 * math.pi * mu * v)
    out = tt * ((big_l - 2.0) * s)[:, None, None]                 # [2 (I - tt) + L (I + tt)] / V
    for k in range(3):
        out[:, k, k] += (2.0 + big_l) * s
    return out


class _Workspace:
    """Scratch arrays of `geometry_matrix` for N nodes, kept between calls (per thread): the
    ~30 N^2 doubles of temporaries are then never freed and page-faulted in again, which
    otherwise costs as much as the arithmetic (docs/performance.md)."""

    def __init__(self, n: int):
        self.n = n
        self.vec = np.empty((5, 3, n, n))          # r, u, u_s, rh, rh_b
        self.sca = np.empty((12, n, n))


_LOCAL = threading.local()


def _workspace(n: int) -> _Workspace:
    ws = getattr(_LOCAL, "ws", None)
    if ws is None or ws.n != n:
        ws = _LOCAL.ws = _Workspace(n)
    return ws


@njit(cache=True, error_model="numpy")
def _pair(xt, q, p, s, with_wall, zero_self_image):
    """Components (00, 01, 02, 11, 12, 22) of A's block (q, p) without the local term: the
    same formulas and roundings as the NumPy code of `geometry_matrix` (the reference)."""
    r0 = xt[0, q] - xt[0, p]
    r1 = xt[1, q] - xt[1, p]
    r2 = xt[2, q] - xt[2, p]
    d2 = r0 * r0 + r1 * r1 + r2 * r2                      # 0 on the diagonal
    same = p == q
    inv = (0.0 if same else 1.0) / np.sqrt(d2 + (1.0 if same else 0.0))
    u0, u1, u2 = r0 * inv, r1 * inv, r2 * inv
    inv_s = inv * s
    us0, us1, us2 = u0 * inv_s, u1 * inv_s, u2 * inv_s
    if not with_wall:                                     # Oseen, Eq. 12
        return (u0 * us0 + inv_s, u0 * us1, u0 * us2, u1 * us1 + inv_s, u1 * us2,
                u2 * us2 + inv_s)
    h = xt[2, p]                                          # Blake image, Eq. 18 (wall.py)
    rz = r2 + 2.0 * h
    big = rz * rz + d2 - r2 * r2
    rinv = 1.0 / np.sqrt(big)
    rh0, rh1, rh2 = r0 * rinv, r1 * rinv, rz * rinv
    hr = h * rinv
    c = hr * rinv * (2.0 * s)
    beta = (hr * hr - hr * rh2) * rinv * (2.0 * s)
    rinv *= s
    if zero_self_image:
        rinv = 0.0
        c = 0.0
        beta = 0.0
    bp = beta * -3.0 - rinv
    bm = beta * 3.0 - rinv
    rb0, rb1, rb2 = rh0 * bp, rh1 * bp, rh2 * bm
    dg0 = inv_s - rinv
    dg2 = dg0 - beta
    dg0 += beta
    return (u0 * us0 + rh0 * rb0 + dg0, u0 * us1 + rh0 * rb1, u0 * us2 + rh0 * rb2 + c * rh0,
            u1 * us1 + rh1 * rb1 + dg0, u1 * us2 + rh1 * rb2 + c * rh1,
            u2 * us2 + rh2 * rb2 + dg2)


@njit(cache=True, error_model="numpy")
def _pair_row(xt, q, s, with_wall, self_image, buf):
    """The components (00, 01, 02, 11, 12, 22) of A's blocks (q, p) without the local term,
    for every p, into buf (6, N) (contiguous, so the loops over p vectorize)."""
    n = xt.shape[1]
    if with_wall:
        for p in range(n):
            b0, b1, b2, b3, b4, b5 = _pair(xt, q, p, s, True, False)
            buf[0, p], buf[1, p], buf[2, p] = b0, b1, b2
            buf[3, p], buf[4, p], buf[5, p] = b3, b4, b5
        if not self_image:                            # Eq. 18 as printed
            b0, b1, b2, b3, b4, b5 = _pair(xt, q, q, s, True, True)
            buf[0, q], buf[1, q], buf[2, q] = b0, b1, b2
            buf[3, q], buf[4, q], buf[5, q] = b3, b4, b5
    else:
        for p in range(n):
            b0, b1, b2, b3, b4, b5 = _pair(xt, q, p, s, False, False)
            buf[0, p], buf[1, p], buf[2, p] = b0, b1, b2
            buf[3, p], buf[4, p], buf[5, p] = b3, b4, b5


@njit(cache=True, error_model="numpy")
def _pair_blocks(xt, s, with_wall, self_image, a4):
    """Off-local part of A (Oseen, Eq. 12, plus Blake's image, Eq. 18, in the wall frame
    z = 0) into a4 (N, 3, N, 3): one row q of pairs at a time into a contiguous buffer (the
    inner loop vectorizes), then A[q, i, p, j] (i <= j) and, for i < j, the transposed
    component A[p, j, q, i] = A[q, i, p, j] (A is symmetric)."""
    n = xt.shape[1]
    buf = np.empty((6, n))
    for q in range(n):
        _pair_row(xt, q, s, with_wall, self_image, buf)
        for p in range(n):
            a4[q, 0, p, 0] = buf[0, p]
            a4[q, 0, p, 1] = buf[1, p]
            a4[q, 0, p, 2] = buf[2, p]
            a4[q, 1, p, 1] = buf[3, p]
            a4[q, 1, p, 2] = buf[4, p]
            a4[q, 2, p, 2] = buf[5, p]
    for q in range(n):
        for p in range(n):
            a4[p, 1, q, 0] = a4[q, 0, p, 1]
            a4[p, 2, q, 0] = a4[q, 0, p, 2]
            a4[p, 2, q, 1] = a4[q, 1, p, 2]


@njit(cache=True, error_model="numpy")
def _pair_apply(xt, s, with_wall, self_image, v, out):
    """out[m] (N, 3) += A' v[m] for the off-local part A' of A (the blocks of `_pair_blocks`,
    wall frame) and the vectors v (M, N, 3), without assembling A': the components c_ij (i <= j) of one row q of
    pairs into a buffer as `_pair_blocks` does, then A'[q, i, p, j] = c_ij(q, p) and, for
    i < j, A'[p, j, q, i] = c_ij(q, p) applied to v (inner loops over p vectorize)."""
    n = xt.shape[1]
    buf = np.empty((6, n))
    for q in range(n):
        _pair_row(xt, q, s, with_wall, self_image, buf)
        for m in range(v.shape[0]):
            o0 = 0.0
            o1 = 0.0
            o2 = 0.0
            vq0, vq1 = v[m, q, 0], v[m, q, 1]
            for p in range(n):
                o0 += buf[0, p] * v[m, p, 0] + buf[1, p] * v[m, p, 1] + buf[2, p] * v[m, p, 2]
                o1 += buf[3, p] * v[m, p, 1] + buf[4, p] * v[m, p, 2]
                o2 += buf[5, p] * v[m, p, 2]
                out[m, p, 1] += buf[1, p] * vq0
                out[m, p, 2] += buf[2, p] * vq0 + buf[4, p] * vq1
            out[m, q, 0] += o0
            out[m, q, 1] += o1
            out[m, q, 2] += o2


def geometry_apply(x: np.ndarray, vectors: list, mu: float, r0: float,
                   wall: PlaneWall | None = None, self_image: bool = True,
                   local_term: str = "consistent", image_floor: float = 0.0) -> list:
    """[A(x) v for v in vectors] (each (3N,)) with A = geometry_matrix(x, ...) (same
    arguments), without assembling A when the compiled kernels are on (`_pair_apply` plus
    the local blocks); else, or below an image floor, by geometry_matrix."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    xi = x if wall is None else wall.to_wall_frame(x)
    xt = np.ascontiguousarray(xi.T)
    floored = wall is not None and image_floor > 0.0 and np.min(xt[2]) < image_floor
    if not kernels.ENABLED or floored:
        a = geometry_matrix(x, mu, r0, wall, self_image, local_term, image_floor)
        return [a @ v for v in vectors]
    if wall is not None:
        _check_heights(xt[2])
    rot = None if wall is None or wall.is_canonical else wall.rotation
    local = local_blocks(xi, mu, r0, local_term)
    s = 1.0 / (8.0 * math.pi * mu)
    vw = np.array([np.asarray(v, dtype=float).reshape(n, 3) for v in vectors])
    if rot is not None:
        vw = np.ascontiguousarray(vw @ rot)
    acc = np.einsum("qij,mqj->mqi", local, vw)
    _pair_apply(xt, s, wall is not None, bool(self_image), vw, acc)
    if rot is not None:
        acc = acc @ rot.T
    return [a.reshape(-1) for a in acc]


def geometry_matrix(x: np.ndarray, mu: float, r0: float, wall: PlaneWall | None = None,
                    self_image: bool = True, local_term: str = "consistent",
                    image_floor: float = 0.0) -> np.ndarray:
    """Geometry matrix A (3N, 3N) [m/(N s)] of Eq. 12 (no wall) or Eq. 18 (wall).

    x: node positions (N, 3) [m]; mu [Pa s]; r0 rod radius [m]; wall: None for free space.
    image_floor [m]: when some node is closer to the wall than this, the Blake images of all
    pairs are evaluated at the heights max(h, image_floor) of target and source (`_floored`);
    0 (default) = the images at the true heights, Eq. 18.
    All pairs are evaluated at once: each tensor component (i, j) is one contiguous (N, N)
    array over (q, p), written into A[q, i, p, j] = A_{3q+i, 3p+j}; since A is symmetric
    (Oseen and Blake tensors are reciprocal) component (j, i) is the transpose of (i, j).
    Everything is computed in the wall frame, then rotated once if the wall is not z = 0.
    Temporaries live in a per-thread workspace (`_Workspace`); the result is a new array.
    With the compiled kernels (helix_cli.physics.rod.kernels) the pair loop is `_pair_blocks`.
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    idx = np.arange(n)
    s = 1.0 / (8.0 * math.pi * mu)
    xi = x if wall is None else wall.to_wall_frame(x)
    xt = np.ascontiguousarray(xi.T)
    if wall is not None and image_floor > 0.0 and np.min(xt[2]) < image_floor:
        return _floored(x, xi, mu, r0, wall, self_image, local_term, image_floor)
    if kernels.ENABLED:
        if wall is not None:
            _check_heights(xt[2])
        a4 = np.empty((n, 3, n, 3))
        _pair_blocks(xt, s, wall is not None, bool(self_image), a4)
        return _finish(a4, xi, mu, r0, wall, local_term)
    ws = _workspace(n)
    r, u, u_s, rh, rh_b = ws.vec
    d2, inv, inv_s, blk, tmp, rz, rinv, hr, c, beta, b_plus, b_minus = ws.sca
    # Oseen blocks (Eq. 12, q != p): s (delta_ij + rh_i rh_j) / r; zero on the diagonal.
    np.subtract(xt[:, :, None], xt[:, None, :], out=r)           # r[k, q, p] = xi^q_k - xi^p_k
    np.einsum("kqp,kqp->qp", r, r, out=d2)
    d2[idx, idx] = 1.0
    np.sqrt(d2, out=inv)
    np.divide(1.0, inv, out=inv)
    inv[idx, idx] = 0.0
    np.multiply(r, inv, out=u)
    np.multiply(inv, s, out=inv_s)
    np.multiply(u, inv_s, out=u_s)
    a4 = np.empty((n, 3, n, 3))
    if wall is None:
        for i in range(3):
            for j in range(i, 3):
                np.multiply(u[i], u_s[j], out=blk)
                if i == j:
                    blk += inv_s
                a4[:, i, :, j] = blk
                if i != j:
                    a4[:, j, :, i] = blk
    else:
        # Blake image (wall.py): a_j delta_ij + b_j Rh_i Rh_j + c d_j delta_i3 Rh_j + c Rh_i delta_j3
        # with R = xi^q - image of xi^p; entries (i, j) with j = 2 < i come from the transpose.
        h = xt[2]
        _check_heights(h)
        d2[idx, idx] = 0.0
        np.add(r[2], 2.0 * h[None, :], out=rz)                    # R_z; R_x, R_y = r_x, r_y
        big_d2 = rinv
        np.multiply(rz, rz, out=big_d2)
        big_d2 += d2
        big_d2 -= np.multiply(r[2], r[2], out=tmp)
        np.sqrt(big_d2, out=rinv)
        np.divide(1.0, rinv, out=rinv)
        np.multiply(r[0], rinv, out=rh[0])
        np.multiply(r[1], rinv, out=rh[1])
        np.multiply(rz, rinv, out=rh[2])
        np.multiply(h[None, :], rinv, out=hr)                     # h / R
        np.multiply(hr, rinv, out=c)
        c *= 2.0 * s                                              # 2 s h / R^2
        np.multiply(hr, hr, out=beta)                             # h^2 / R^2
        beta -= np.multiply(hr, rh[2], out=tmp)
        beta *= rinv
        beta *= 2.0 * s                                           # 2s h^2/R^3 - c Rh_3
        rinv *= s
        if not self_image:                                        # Eq. 18 as printed
            rinv[idx, idx] = 0.0
            c[idx, idx] = 0.0
            beta[idx, idx] = 0.0
        np.multiply(beta, -3.0, out=b_plus)
        b_plus -= rinv                                            # b_j for d_j = +1
        np.multiply(beta, 3.0, out=b_minus)
        b_minus -= rinv                                           # b_j for d_j = -1
        np.multiply(rh[0], b_plus, out=rh_b[0])
        np.multiply(rh[1], b_plus, out=rh_b[1])
        np.multiply(rh[2], b_minus, out=rh_b[2])
        diag0, diag2 = d2, hr                                     # d2, hr no longer needed
        np.subtract(inv_s, rinv, out=diag0)
        np.subtract(diag0, beta, out=diag2)
        diag0 += beta
        for i in range(3):
            for j in range(i, 3):
                np.multiply(u[i], u_s[j], out=blk)
                blk += np.multiply(rh[i], rh_b[j], out=tmp)
                if i == j:
                    blk += diag0 if i < 2 else diag2
                if j == 2 and i < 2:
                    blk += np.multiply(c, rh[i], out=tmp)
                a4[:, i, :, j] = blk
                if i != j:
                    a4[:, j, :, i] = blk.T
    return _finish(a4, xi, mu, r0, wall, local_term)


def _floored(x, xi, mu, r0, wall, self_image, local_term, image_floor):
    """A with the images of floored points: Oseen + local term at the true positions plus
    Blake's image part G^img(x'^q, x'^p) for x' = x moved away from the wall to the height
    max(h, image_floor) (the same map for targets and sources, so A stays symmetric).  Below
    the floor the wall then acts as if the node were at the floor; the velocity of the image
    system is no longer exactly zero on the plane for those nodes' forces.  NumPy path
    (`wall.image_tensor`); taken only when a node is below the floor."""
    from helix_cli.physics.fluid.wall import image_tensor

    _check_heights(xi[:, 2])
    n = len(x)
    a = geometry_matrix(x, mu, r0, None, local_term=local_term)
    lifted = xi.copy()
    np.maximum(lifted[:, 2], image_floor, out=lifted[:, 2])
    g = image_tensor(wall.point + lifted @ wall.rotation.T, wall.point + lifted @ wall.rotation.T,
                     mu, wall)                                     # (N, N, 3, 3), world frame
    if not self_image:
        g[np.arange(n), np.arange(n)] = 0.0
    a += g.transpose(0, 2, 1, 3).reshape(3 * n, 3 * n)
    return a


def _finish(a4, xi, mu, r0, wall, local_term):
    """Add the local term (diagonal blocks) and rotate to the world frame; (3N, 3N)."""
    n = xi.shape[0]
    idx = np.arange(n)
    a4[idx, :, idx, :] += local_blocks(xi, mu, r0, local_term)
    if wall is not None and not wall.is_canonical:
        q = wall.rotation
        a4 = np.einsum("ai,qipj,bj->qapb", q, a4, q, optimize=True)
    return a4.reshape(3 * n, 3 * n)
