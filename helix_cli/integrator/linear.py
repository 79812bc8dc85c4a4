"""Linear solves of the Newton systems on the free DOFs.

The Jacobian is J = diag(c) + H_el - sum_k P^T (dF_k/dx) P, where H_el lives on the rod's
fixed sparsity pattern (banded: every stencil spans at most 11 consecutive DOFs), c is a
diagonal (lumped mass / dt^2) and P maps the 3N node coordinates to their DOFs.
Block-diagonal external Jacobians (BlockDiagonalJacobian: local loads such as RFT drag) lie
inside the elastic band and are added to it in every path. Four paths:
  - banded LAPACK LU (scipy.linalg.solve_banded) when no external force has a Jacobian other
    than block-diagonal ones;
  - Woodbury when every external Jacobian is a LowRankJacobian (the implicit LSBT drag,
    -R/dt = -left core^{-1} right / dt of rank k = 3N*): with K = diag(c) + H_el (banded) and
    J = K + U S^{-1} V, U = -P^T left (nf, k), S = core (k, k), V = right P (k, nf),
        J^{-1} b = y - W (S + V W)^{-1} V y,   y = K^{-1} b,  W = K^{-1} U,
    i.e. one banded factorization of K (Cholesky, or LU if K is not positive definite), k
    banded solves and one k x k LU instead of a dense LU of the nf x nf matrix. The first
    solve of each factorization checks its residual b - J x (J applied in factored form,
    O(nf k)); if the backward error exceeds WOODBURY_RTOL after one refinement step (K nearly
    singular while J is not) that factorization falls back to the dense LU;
  - sparse LU (scipy.sparse.linalg.splu) of K = diag(c) + H_el - blocks - sparse when some
    external Jacobians are sparse (e.g. self-contact, 12 x 12 blocks per pair) and none is
    dense; with low-rank ones too, Woodbury on top of that sparse K (the same formulas and
    residual check as above, K applied as a sparse matrix);
  - dense LU (scipy.linalg.lu_factor) as soon as one is a dense ndarray.
Only the free rows/columns are assembled; the banded entries are scattered with one bincount.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from helix_cli.integrator import banded
from helix_cli.physics.forces import BlockDiagonalJacobian, InverseJacobian, LowRankJacobian
from helix_cli.physics.rod import kernels

WOODBURY_RTOL = 1e-9      # backward error of a Woodbury solve, |b - J x| / (|b| + |K||x|), inf-norms


def dense_lu_solve(lu_piv: tuple, b: np.ndarray) -> np.ndarray:
    """scipy.linalg.lu_solve(lu_piv, b, check_finite=False), calling LAPACK's dgetrs
    directly for real b: the same routine and the same bits, without ~8 us of scipy's
    argument handling per call (tens of thousands of calls per stability omega)."""
    lu, piv = lu_piv
    if b.dtype != np.float64 or lu.dtype != np.float64:
        return la.lu_solve(lu_piv, b, check_finite=False)
    x, info = la.lapack.dgetrs(lu, piv, b)
    if info != 0:
        raise ValueError(f"dgetrs: illegal value in argument {-info}")
    return x


class FreeDofSystem:
    """Newton systems restricted to the free DOFs of a rod with given constrained DOFs."""

    def __init__(self, rod, constrained: np.ndarray):
        self.ndof = rod.ndof
        free = np.ones(rod.ndof, dtype=bool)
        free[np.asarray(constrained, dtype=int)] = False
        self.free_mask = free
        self.free = np.flatnonzero(free)
        self.nf = self.free.size
        fmap = -np.ones(rod.ndof, dtype=np.int64)
        fmap[self.free] = np.arange(self.nf)
        self.fmap = fmap
        a = rod.assembler
        rf, cf = fmap[a.rows], fmap[a.cols]
        keep = (rf >= 0) & (cf >= 0)
        self._keep = keep
        rf, cf = rf[keep], cf[keep]
        self.lower = int(max(0, np.max(rf - cf))) if rf.size else 0
        self.upper = int(max(0, np.max(cf - rf))) if rf.size else 0
        nb = self.lower + self.upper + 1
        self._band_flat = (self.upper + rf - cf) * self.nf + cf
        self._band_size = nb * self.nf
        self._rf, self._cf = rf, cf
        self.pos_dofs = rod.node_dofs.ravel()          # DOF of node coordinate 3i + c
        self.pos_free = fmap[self.pos_dofs]             # its free index or -1
        # dense ordering: free node coordinates first (node-major, as the 3N x 3N external
        # Jacobians), then the free angles; precomputed flat indices for the elastic entries
        pmask = self.pos_free >= 0
        self._pmask = pmask
        idx = np.flatnonzero(pmask)
        contiguous = idx.size > 0 and idx[-1] - idx[0] + 1 == idx.size
        self._pslice = slice(int(idx[0]), int(idx[-1]) + 1) if contiguous else None
        order = np.concatenate([self.pos_dofs[pmask],
                                np.setdiff1d(self.free, self.pos_dofs[pmask])])
        dense_index = -np.ones(rod.ndof, dtype=np.int64)
        dense_index[order] = np.arange(order.size)
        self._n_pos_free = int(pmask.sum())
        pidx = self.pos_free[pmask]                    # free index of each free coordinate
        contiguous_free = pidx.size > 0 and np.array_equal(
            pidx, np.arange(pidx[0], pidx[0] + pidx.size))
        self._pidx = slice(int(pidx[0]), int(pidx[-1]) + 1) if contiguous_free else pidx
        self._dense_of_free = dense_index[self.free]
        self._dense_flat = dense_index[a.rows[keep]] * self.nf + dense_index[a.cols[keep]]
        self._dense_diag = self._dense_of_free * (self.nf + 1)
        # the (N, 3, 3) entries of a block-diagonal Jacobian: node i, rows c, columns d
        n_nodes = self.pos_dofs.size // 3
        pf = self.pos_free.reshape(n_nodes, 3)
        br = np.broadcast_to(pf[:, :, None], (n_nodes, 3, 3)).reshape(-1)
        bc = np.broadcast_to(pf[:, None, :], (n_nodes, 3, 3)).reshape(-1)
        bkeep = (br >= 0) & (bc >= 0)
        if bkeep.any() and (np.max(br[bkeep] - bc[bkeep]) > self.lower
                            or np.max(bc[bkeep] - br[bkeep]) > self.upper):
            raise AssertionError("node blocks outside the elastic band")
        self._block_keep = bkeep
        self._block_band_flat = (self.upper + br[bkeep] - bc[bkeep]) * self.nf + bc[bkeep]

    def solve(self, hess_values: np.ndarray, diag: np.ndarray, ext_jacobians, rhs: np.ndarray):
        """Solve J_ff dq = rhs (nf,) with J = diag + H_el - sum ext_jacobians (3N x 3N each).

        hess_values: elastic Hessian on the rod's assembler pattern (nnz,); diag (ndof,).
        """
        return self.factor(hess_values, diag, ext_jacobians)(rhs)

    def factor(self, hess_values: np.ndarray, diag: np.ndarray, ext_jacobians):
        """Factorize J_ff (same arguments as `solve`); returns a function rhs (nf,) -> dq (nf,)
        that can be called repeatedly (chord iterations reuse it)."""
        hv = hess_values[self._keep]
        blocks = [j for j in ext_jacobians if isinstance(j, BlockDiagonalJacobian)]
        if blocks:
            ext_jacobians = [j for j in ext_jacobians if not isinstance(j, BlockDiagonalJacobian)]
            dense_blocks = [j.toarray() for j in blocks]
        low = [j for j in ext_jacobians if isinstance(j, LowRankJacobian)]
        dense = [j for j in ext_jacobians if isinstance(j, np.ndarray)]
        sparse = [j for j in ext_jacobians if sp.issparse(j)]
        inv = [j for j in ext_jacobians if isinstance(j, InverseJacobian)]
        if inv:
            if len(inv) == 1 and not low and not dense:
                return self._schur(hv, diag, inv[0], blocks, sparse)
            dense = dense + [j.toarray() for j in inv]
        if not dense and not sparse:
            if not low:
                ab = self._band(hv, diag, blocks)
                lu = (self.lower, self.upper)
                return lambda rhs: la.solve_banded(lu, ab, rhs, check_finite=False)
            return self._woodbury(hv, diag, low, blocks)
        if sparse and not dense:
            if not low:
                return self._sparse_solve(self._sparse_k(hv, diag, blocks, sparse))
            return self._woodbury(hv, diag, low, blocks, sparse)
        dense = dense + [j.toarray() for j in low] + (dense_blocks if blocks else [])
        return self._general(hv, diag, dense, sparse)

    def _ext_free(self, c) -> sp.coo_matrix:
        """A (3N, 3N) node-major external Jacobian (sparse) restricted to the free DOFs,
        (nf, nf) COO."""
        c = sp.coo_matrix(c)
        pf, pmask = self.pos_free, self._pmask
        m = pmask[c.row] & pmask[c.col]
        return sp.coo_matrix((c.data[m], (pf[c.row[m]], pf[c.col[m]])),
                             shape=(self.nf, self.nf))

    def _sparse_k(self, hv, diag, blocks, sparse) -> sp.csc_matrix:
        """K = diag + H_el - sum(blocks) - sum(sparse) on the free DOFs, CSC (nf, nf)."""
        K = sp.coo_matrix((hv, (self._rf, self._cf)), shape=(self.nf, self.nf)).tocsr()
        K = K + sp.diags(diag[self.free])
        for j in blocks:
            n = j.blocks.shape[0]
            idx = 3 * np.arange(n)[:, None] + np.arange(3)[None, :]          # (N, 3)
            r = np.broadcast_to(idx[:, :, None], (n, 3, 3)).reshape(-1)
            c = np.broadcast_to(idx[:, None, :], (n, 3, 3)).reshape(-1)
            K = K - self._ext_free(sp.coo_matrix((j.blocks.reshape(-1), (r, c)),
                                                 shape=(3 * n, 3 * n))).tocsr()
        for j in sparse:
            K = K - self._ext_free(j).tocsr()
        return K.tocsc()

    @staticmethod
    def _sparse_solve(K: sp.csc_matrix):
        """splu of K; returns solve(B) for B (nf,) or (nf, k)."""
        lu = spla.splu(K)

        def solve(b, many=False, **_):
            return lu.solve(np.asarray(b, dtype=float))
        return solve

    def _band(self, hv: np.ndarray, diag: np.ndarray, blocks=()) -> np.ndarray:
        """K = diag + H_el - sum(blocks) on the free DOFs in LAPACK band storage
        (lower + upper + 1, nf); blocks: BlockDiagonalJacobian of external forces."""
        ab = np.bincount(self._band_flat, weights=hv, minlength=self._band_size)
        flat = ab
        ab = ab.reshape(self.lower + self.upper + 1, self.nf)
        ab[self.upper] += diag[self.free]
        for j in blocks:
            np.subtract.at(flat, self._block_band_flat,
                           j.blocks.reshape(-1)[self._block_keep])
        return ab

    def _band_factor(self, ab: np.ndarray):
        """Factor the banded K: Cholesky if positive definite, else LU; returns solve(B).

        The solve takes `many=True` for a B of many columns: with the compiled kernels and
        Cholesky it then runs banded.pb_solve (all columns per row sweep, leading zeros of the
        columns skipped: ~5x faster than dpbtrs column by column for the k = 3N* columns)."""
        kl, ku, nf = self.lower, self.upper, self.nf
        if kl == ku:                                    # symmetric pattern (always, for H_el)
            c, info = la.lapack.dpbtrf(ab[:ku + 1], lower=0)
            if info == 0:
                def chol_solve(b, many=False, start=None, overwrite=False):
                    if many and kernels.ENABLED:
                        return banded.pb_solve(c, b, sparse=True, start=start,
                                               overwrite=overwrite)
                    x, _ = la.lapack.dpbtrs(c, b, lower=0)
                    return x
                chol_solve.cholesky = True
                return chol_solve
        abg = np.zeros((2 * kl + ku + 1, nf))
        abg[kl:] = ab
        lu, piv, info = la.lapack.dgbtrf(abg, kl, ku, overwrite_ab=1)
        if info != 0:
            return None

        def lu_solve(b, many=False, **_):
            x, _ = la.lapack.dgbtrs(lu, kl, ku, b, piv)
            return x
        return lu_solve

    def _woodbury(self, hv: np.ndarray, diag: np.ndarray, low: list, blocks=(), sparse=()):
        """Factorization of J = K + U V (module doc) for low-rank external Jacobians
        (block-diagonal ones are part of K; sparse ones too, and K is then factored by
        scipy.sparse.linalg.splu instead of the banded Cholesky/LU)."""
        pm = self._pslice if self._pslice is not None else self._pmask
        pidx = self._pidx
        left = np.hstack([j.left[pm] for j in low]) if len(low) > 1 else low[0].left[pm]
        right = (np.vstack([j.right[:, pm] for j in low]) if len(low) > 1
                 else low[0].right[:, pm])                 # on the free coordinates (k, npf)
        cores = [np.eye(j.left.shape[1]) if j.core is None else j.core for j in low]
        core = cores[0] if len(cores) == 1 else la.block_diag(*cores)
        k_solve, k_apply, _ = self._k_factor(hv, diag, blocks, sparse)
        fallback = {}

        def dense():
            if "solve" not in fallback:
                fallback["solve"] = self._general(
                    hv, diag, [j.toarray() for j in low] + [j.toarray() for j in blocks],
                    list(sparse))
            return fallback["solve"]

        if k_solve is None:
            return dense()
        u = np.zeros((self.nf, left.shape[1]))
        u[pidx] = -left
        w = k_solve(u, many=True)                           # K^-1 U (nf, k)
        cap = right @ w[pidx]
        cap += core                                         # core + right K^-1 U
        cap_lu = la.lu_factor(cap, overwrite_a=True, check_finite=False)
        core_solve = {}

        def core_inv(v):
            """core^{-1} v, factored on first use (Cholesky when core is symmetric to round-off
            and positive definite, e.g. the Gram matrix of the normal equations; else LU)."""
            if "f" not in core_solve:
                sym = np.max(np.abs(core - core.T)) <= 1e-13 * np.max(np.abs(core))
                cf, info = la.lapack.dpotrf(core, lower=0) if sym else (None, 1)
                if info == 0:
                    core_solve["f"] = lambda r: la.lapack.dpotrs(cf, r, lower=0)[0]
                else:
                    lu = la.lu_factor(core, check_finite=False)
                    core_solve["f"] = lambda r: dense_lu_solve(lu, r)
            return core_solve["f"](v)

        def apply_j(x):
            """(J x, inf-norm of |K| |x|, the scale of round-off in J x)."""
            y, mag = k_apply(x)
            y[pidx] += u[pidx] @ core_inv(right @ x[pidx])
            return y, mag

        def apply_inv(b):
            y = k_solve(b)
            z = dense_lu_solve(cap_lu, right @ y[pidx])
            y -= w @ z
            return y

        return self._checked(apply_inv, apply_j, dense, fallback)

    def _k_factor(self, hv, diag, blocks, sparse):
        """(solve, apply, symmetric) of K = diag + H_el - blocks - sparse on the free DOFs:
        solve(B, many=False) = K^{-1} B (None if K could not be factored), apply(x) = (K x,
        inf-norm of |K| |x|), and whether K is symmetric (the banded K when its Cholesky
        succeeded; a sparse K when K - K^T is round-off)."""
        if sparse:
            ksp = self._sparse_k(hv, diag, blocks, sparse)
            try:
                k_solve = self._sparse_solve(ksp)
            except RuntimeError:                            # K exactly singular
                k_solve = None
            ksp_abs = abs(ksp)
            skew = abs(ksp - ksp.T)
            k_sym = skew.nnz == 0 or skew.max() <= 1e-14 * ksp_abs.max()
        else:
            ab = self._band(hv, diag, blocks)
            k_solve = self._band_factor(ab)
            k_sym = getattr(k_solve, "cholesky", False)
        rows, cols, kd = self._rf, self._cf, diag[self.free]

        def k_apply(x):
            if sparse:
                y, mag = ksp @ x, ksp_abs @ np.abs(x)
            elif kernels.ENABLED or blocks:
                y, mag = banded.band_matvec(ab, self.lower, self.upper, x)
            else:
                kx = hv * x[cols]
                mag = np.bincount(rows, weights=np.abs(kx), minlength=self.nf)
                y = np.bincount(rows, weights=kx, minlength=self.nf)
                y += kd * x
                mag += np.abs(kd * x)
            return y, np.max(mag, initial=0.0)
        return k_solve, k_apply, k_sym

    @staticmethod
    def _checked(apply_inv, apply_j, dense, fallback: dict):
        """solve(rhs) = apply_inv(rhs); the first call checks the backward error
        |rhs - J x| / (|rhs| + |K| |x|) against WOODBURY_RTOL, refines once, and else
        switches this factorization to dense() (the dense LU)."""
        def solve(rhs):
            if "solve" in fallback:
                return fallback["solve"](rhs)
            if fallback.get("checked"):
                return apply_inv(rhs)
            bmax = np.max(np.abs(rhs), initial=0.0)
            x = apply_inv(rhs)
            jx, mag = apply_j(x)
            r = rhs - jx
            if np.max(np.abs(r), initial=0.0) > WOODBURY_RTOL * (bmax + mag):
                x += apply_inv(r)                           # one step of refinement
                jx, mag = apply_j(x)
                r = rhs - jx
                if not np.max(np.abs(r), initial=0.0) <= WOODBURY_RTOL * (bmax + mag):
                    return dense()(rhs)
            fallback["checked"] = True
            return x
        return solve

    def _schur(self, hv: np.ndarray, diag: np.ndarray, inv: InverseJacobian, blocks=(),
               sparse=()):
        """Factorization of J = K - P^T (scale M^{-1}) P for an InverseJacobian (M = matrix,
        3N x 3N; block-diagonal and sparse Jacobians are part of K) through the Schur
        complement on the node coordinates: with g = -scale M^{-1} P dq,
            K dq + P^T g = b,   (-M/scale) g = P dq
            =>  S g = P K^{-1} b,   S = -M/scale + P K^{-1} P^T,   dq = K^{-1} (b - P^T g),
        so only K (banded Cholesky/LU, or sparse LU) and S are factored: S by Cholesky when
        the matrix and K are symmetric (S is then positive definite when M and K are, the
        implicit drag's case), else (or if that fails) by LU; no inverse is formed.  With
        the force tracking of InverseJacobian the solve also returns g to `report` and
        applies the offset (second equation  (-M/scale) g = P dq + offset).  The first solve
        checks the backward error of both equations, refines once, and else falls back to
        the dense LU (which then carries the offset and the report too)."""
        pm = self._pslice if self._pslice is not None else self._pmask
        pidx = self._pidx
        k_solve, k_apply, k_sym = self._k_factor(hv, diag, blocks, sparse)
        fallback = {}

        def dense():
            if "solve" not in fallback:
                fallback["solve"] = self._general(
                    hv, diag, [inv.toarray()] + [j.toarray() for j in blocks], list(sparse))
            return fallback["solve"]

        n3, npf = inv.matrix.shape[0], self._n_pos_free
        scale, m_solve = inv.scale, inv.solve
        state = {"offset": inv.offset, "checked": False}

        def to_nodes(dq):
            """P dq (3N,): the update of the node coordinates (0 where constrained)."""
            out = np.zeros(n3)
            out[pm] = dq[pidx]
            return out

        def dense_pair(b, off):
            """(dq, g) from the dense LU, with the offset moved to the right-hand side."""
            rhs = b
            if off is not None:
                rhs = b.copy()
                rhs[pidx] += (scale * m_solve(off))[pm]
            dq = dense()(rhs)
            pdq = to_nodes(dq)
            return dq, -scale * m_solve(pdq if off is None else pdq + off)

        def finish(dq, g):
            if inv.report is not None:
                inv.report(to_nodes(dq), g)
            return dq

        if k_solve is None or scale == 0.0:
            def dense_solve(rhs):
                off, state["offset"] = state["offset"], None
                return finish(*dense_pair(rhs, off))
            return dense_solve
        rows = np.arange(self.nf)[pidx]                     # free index of each coordinate
        e = np.zeros((self.nf, npf))
        e[rows, np.arange(npf)] = 1.0                       # P^T; column r starts at rows[r]
        w = k_solve(e, many=True, start=rows, overwrite=True)   # K^-1 P^T (nf, npf)

        def schur_matrix(order):
            s_mat = np.empty((n3, n3), order=order)
            np.multiply(inv.matrix, -1.0 / scale, out=s_mat)
            if self._pslice is not None:
                s_mat[pm, pm] += w[pidx]
            else:
                s_mat[np.ix_(pm, pm)] += w[pidx]
            return s_mat

        info = 1
        if inv.symmetric and k_sym:
            # Fortran order, so that dpotrf factors it in place (no copy)
            c, info = la.lapack.dpotrf(schur_matrix("F"), lower=0, overwrite_a=1)
        if info == 0:
            def s_solve(r):
                return la.lapack.dpotrs(c, r, lower=0)[0]
        else:
            lu = la.lu_factor(schur_matrix("C"), overwrite_a=True, check_finite=False)

            def s_solve(r):
                return dense_lu_solve(lu, r)

        def apply_inv(b, off):
            """(dq, g): K dq + P^T g = b, (-M/scale) g = P dq + off."""
            y = k_solve(b)
            r = to_nodes(y)
            if off is not None:
                r += off
            g = s_solve(r)
            y -= w @ g[pm]
            return y, g

        def residual(b, off, dq, g):
            """(r1, r2, ok): r1 = b - K dq - P^T g, r2 = P dq + off - (-M/scale) g, and
            whether both backward errors (inf-norms) are below WOODBURY_RTOL."""
            kx, mag1 = k_apply(dq)
            kx[pidx] += g[pm]
            r1 = b - kx
            pdq = to_nodes(dq)
            mg = (inv.matrix @ g) * (-1.0 / scale)
            r2 = pdq - mg if off is None else pdq + off - mg
            big = lambda v: np.max(np.abs(v), initial=0.0)          # noqa: E731
            ok1 = big(r1) <= WOODBURY_RTOL * (big(b) + mag1 + big(g))
            ok2 = big(r2) <= WOODBURY_RTOL * (big(mg) + big(pdq) + (0.0 if off is None
                                                                      else big(off)))
            return r1, r2, ok1 and ok2

        def solve(rhs):
            off, state["offset"] = state["offset"], None
            if "solve" in fallback:
                return finish(*dense_pair(rhs, off))
            dq, g = apply_inv(rhs, off)
            if not state["checked"]:
                r1, r2, ok = residual(rhs, off, dq, g)
                if not ok:                                  # one step of refinement
                    ddq, dg = apply_inv(r1, -r2)
                    dq += ddq
                    g += dg
                    ok = residual(rhs, off, dq, g)[2]
                if not ok:
                    dense()
                    return finish(*dense_pair(rhs, off))
                state["checked"] = True
            return finish(dq, g)
        return solve

    def _general(self, hv: np.ndarray, diag: np.ndarray, dense: list, sparse: list):
        """Dense LU (any dense Jacobian) or sparse LU (only sparse ones) of J_ff."""
        pf = self.pos_free
        pmask = self._pmask
        if dense:
            ext = sum(dense[1:], dense[0].copy()) if len(dense) > 1 else dense[0]
            for j in sparse:
                ext = ext + j.toarray()
            npf = self._n_pos_free
            J = np.zeros((self.nf, self.nf))
            sub = ext[self._pslice, self._pslice] if self._pslice is not None \
                else ext[np.ix_(pmask, pmask)]
            np.negative(sub, out=J[:npf, :npf])
            Jf = J.reshape(-1)
            Jf[self._dense_flat] += hv                 # pattern entries are unique
            Jf[self._dense_diag] += diag[self.free]
            lu = la.lu_factor(J, overwrite_a=True, check_finite=False)
            order = self._dense_of_free

            def dense_solve(rhs):
                b = np.empty(self.nf)
                b[order] = rhs
                return dense_lu_solve(lu, b)[order]
            return dense_solve
        J = sp.coo_matrix((hv, (self._rf, self._cf)), shape=(self.nf, self.nf)).tocsr()
        J = J + sp.diags(diag[self.free])
        for j in sparse:
            c = sp.coo_matrix(j)
            m = pmask[c.row] & pmask[c.col]
            J = J - sp.coo_matrix((c.data[m], (pf[c.row[m]], pf[c.col[m]])),
                                  shape=(self.nf, self.nf)).tocsr()
        return spla.splu(J.tocsc()).solve
