"""Direct stability analysis without a wall: the steady state in the frame co-rotating with the
clamp and the eigenvalues of the linearized dynamics about it (issue 12; no period is
integrated).

Without a wall (and without gravity across the axis) the set-up is invariant under rotations
about the helix axis, so the unbuckled state is a steady shape y* in the frame turning with the
clamp at Omega = omega a_hat (a_hat = RotatingClamp.axis_direction = -e_x: the clamp turns by
+phase about -e_x). Rotating-frame coordinates: positions y [m] and the material angles phi
[rad] measured from reference frames that are time-parallel IN THE ROTATING FRAME. The lab
angle of the stepper (time-parallel lab frames, which have no spin about the tangent) then
turns at d theta / dt = Omega . t + d phi / dt, and the elastic forces are the same functions
of (y, phi) as of (x, theta) (energies depend on the material frames only; a perturbation at
fixed angle transports the reference frame in space the same way in both frames). The
equations of motion of the discrete rod (lumped masses m, rotary inertias I_theta,
rod.py) in the rotating frame:
    m (y'' + 2 Omega x y' + Omega x (Omega x (y - a))) = -dE/dy - R(y) (Omega x (y - a) + y')
    I_theta (phi'' + Omega . t')                        = -dE/dphi - zeta_r |e| (Omega . t + phi')
with R(y) the resistance operator of numerics.hydrodynamics (coupling.py: f = -R U is the fluid
force on the rod) and zeta_r = 4 pi mu r0^2 the spin drag (spin.py; only with
numerics.rotational_drag). |e| Omega . t = Omega . e (e the edge vector), so the spin term of
the steady state is linear in y.

Steady state (`RotatingFrameProblem.solve`, `continue_steady`): G(q) = dE/dq - f(q) = 0 on the
free DOFs (the clamp's nodes 0, 1 and theta^0 held at phase 0), f the loads above at
y' = phi' = 0; Newton (steps with a first-order edge-length correction) and natural-parameter
continuation in omega from the stress-free rod.

Linearization about it (free DOFs xi = (dy, dphi), reference frames adapted at q*, the
stepper's generalized coordinates):  M xi'' + C xi' + K xi = 0 with
    K = H_el - dF_fluid/dy - m Omega x Omega x (centripetal) + spin coupling zeta_r Omega^T
        on (theta_j; y_{j+1}, y_j) with signs (+, -),
    C = R(y*) on positions + 2 m [Omega]_x (Coriolis) + zeta_r |e_j| on phi_j
        + I_theta Omega^T (I - t t^T) / |e_j| on (phi_j; y'_{j+1}, y'_j) (the Omega . t' term),
    M = the lumped masses.
dF_fluid/dy = d/dy [-R(y) Omega x (y - a)] is the fluid force's geometric derivative at the
rigid-rotation velocity field: for LSBT (normal-equation inversion, inversion.py) by the
derivative of the least-squares solve with finite differences of the geometry matrix A only
(`lsbt_force_jacobian`), otherwise by central differences of the whole operator
(`fd_force_jacobian`); the elastic Hessian is analytic (exact with adapted frames).

Growth rate: sigma = max Re(lambda) [1/s] over the eigenvalues of
    inertia=False (default): lambda C xi = -K xi   (overdamped; the rod's inertial times
        rho r0^2/(4 mu) ~ 3e-4 s for the paper's rod, against mu l^4/EI ~ 200 s; the angles
        without spin drag are then quasi-static and give infinite eigenvalues, dropped);
    inertia=True: the quadratic problem lambda^2 M + lambda C + K, by its companion form.
In the lab frame the same mode has Floquet multiplier mu = exp(lambda T): sigma is directly
comparable with floquet.py's ln|mu|/T, up to the time-discretization error of the stepper
(backward Euler damps a perturbation that turns with the clamp at ~omega^2 dt / 2 per unit
time; docs/analysis.md quantifies it).

`critical_omega_direct(problem_at, lo, hi)`: omega_b by Brent on sigma, with the steady state
continued from the nearest evaluated omega.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.linalg as la
from threadpoolctl import threadpool_limits

from helix_cli.physics.fluid.inversion import basis_matrix, c_matrix
from helix_cli.physics.fluid.lsbt import voronoi_lengths
from helix_cli.physics.rod.frames import reference_spin_gradient
from helix_cli.stability.search import bracketed_root


def _skew(w: np.ndarray) -> np.ndarray:
    """[w]_x (3, 3): [w]_x v = w x v."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def adapted_gradient(rod, q: np.ndarray) -> np.ndarray:
    """dE/dq (ndof,) at q in the semantics of the time stepper: the reference frames carried
    to q by time-parallel transport from the rod's current frames, and the position gradient
    that of a virtual displacement transporting the frames from q (DER's local formula,
    kb / 2|e| for the twist): the exact gradient of E(q; fixed source frames) minus its
    reference-spin term (energy.add_spin_term). Its Jacobian is the linearized elastic force
    of the continuous-time dynamics, whose frames are re-adapted all the time; unlike the
    Hessian of E at fixed source frames it is not symmetric when the twist moment varies
    along the rod (the twist-bend coupling of a distributed torque, e.g. the spin drag:
    Wolgemuth, Powers & Goldstein's i Gamma ((1 - s) u')'')."""
    kin = rod.kinematics(q)
    g = rod.elastic_gradient(q, kin)
    c = g[rod.theta_dofs][:, None] * reference_spin_gradient(kin)
    g[rod.node_dofs[1:]] -= c
    g[rod.node_dofs[:-1]] += c
    return g


def elastic_jacobian(rod, q: np.ndarray, cols: np.ndarray, h_x: float,
                     h_theta: float) -> np.ndarray:
    """d adapted_gradient / dq[cols] (ndof, len(cols)) by central differences (steps h_x [m]
    on positions, h_theta [rad] on angles), frames transported from the rod's current ones."""
    theta = np.zeros(rod.ndof, dtype=bool)
    theta[rod.theta_dofs] = True
    out = np.empty((rod.ndof, len(cols)))
    for k, j in enumerate(cols):
        h = h_theta if theta[j] else h_x
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        out[:, k] = (adapted_gradient(rod, qp) - adapted_gradient(rod, qm)) / (2.0 * h)
    return out


def fd_force_jacobian(model, x: np.ndarray, velocity: Callable[[np.ndarray], np.ndarray],
                      nodes: np.ndarray, h: float) -> np.ndarray:
    """d/dx [-R(x) U(x)] (3N, 3 len(nodes)) by central differences of step h [m] in the
    coordinates of `nodes`: model.build at 6 len(nodes) configurations (any HydroModel)."""
    n = x.shape[0]
    cols = []
    for i in nodes:
        for c in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, c] += h
            xm[i, c] -= h
            fp = -model.build(xp).force(velocity(xp)).reshape(-1)
            fm = -model.build(xm).force(velocity(xm)).reshape(-1)
            cols.append((fp - fm) / (2.0 * h))
    return np.array(cols).T.reshape(3 * n, -1)


def lsbt_force_jacobian(model, x: np.ndarray, u: np.ndarray, du: np.ndarray,
                        nodes: np.ndarray, h: float) -> np.ndarray | None:
    """d/dx [-R(x) U(x)] (3N, 3 len(nodes)) for an LSBTModel (coupling.py) by differentiating
    the least-squares solve F* = argmin |A C F* - U|, F = C F*, R = C pinv(A C):
        dF = dC F* + C dF*,  dF* = G^{-1} [(A C)^T (dU - dM F*) + dM^T r],
        dM = dA C + A dC,    G = (A C)^T A C,  r = U - A C F*,
    with dA (the geometry matrix, cheap) and dC (the Voronoi-length row scaling of the basis)
    by central differences of step h [m]. u: U(x) (3N,); du: dU/dx (3N, 3 len(nodes)).
    Returns None if the model is not LSBT with a reduced basis (use fd_force_jacobian)."""
    if not hasattr(model, "geometry") or getattr(model, "basis", "full") == "full" \
            or not hasattr(model, "reduced_ratio"):
        return None
    n = x.shape[0]
    b0 = basis_matrix(n, model.basis, model.reduced_ratio, model.n_reduced)   # unscaled

    def row_scale(xx):                        # basis_matrix's Voronoi row scaling V / mean V
        v = voronoi_lengths(xx)
        return v / np.mean(v)

    a = model.geometry(x)
    c = c_matrix(b0 * row_scale(x)[:, None])
    m = a @ c
    gram = m.T @ m
    cho = la.cho_factor(gram)
    fstar = la.cho_solve(cho, m.T @ u)
    fstar = fstar + la.cho_solve(cho, m.T @ (u - m @ fstar))          # one refinement step
    f = c @ fstar
    r = u - m @ fstar
    atr = a.T @ r
    b0f = b0 @ fstar.reshape(-1, 3)           # (N, 3): B0 F*, rows then scaled by dC
    atr3 = atr.reshape(n, 3)
    k = 3 * len(nodes)
    dmf = np.empty((3 * n, k))
    dmtr = np.empty((c.shape[1], k))
    dcf = np.empty((3 * n, k))
    col = 0
    for i in nodes:
        for comp in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, comp] += h
            xm[i, comp] -= h
            da = model.geometry(xp)
            da -= model.geometry(xm)
            da /= 2.0 * h
            ds = (row_scale(xp) - row_scale(xm)) / (2.0 * h)           # (N,)
            dcf[:, col] = (ds[:, None] * b0f).reshape(-1)              # dC F*
            dmf[:, col] = da @ f + a @ dcf[:, col]
            dmtr[:, col] = c.T @ (da.T @ r) + (b0.T @ (ds[:, None] * atr3)).reshape(-1)
            col += 1
    dfstar = la.cho_solve(cho, m.T @ (du - dmf) + dmtr)
    return -(dcf + c @ dfstar)


@dataclass
class Linearization:
    """K, C, M (n_free, n_free) [N/m, N s/m, kg; N m ... on angles] at a steady state."""

    K: np.ndarray
    C: np.ndarray
    M: np.ndarray


@dataclass
class Spectrum:
    """Eigenvalues lambda [1/s] of the linearized rotating-frame dynamics, by decreasing real
    part (finite ones only), their modes (columns, free DOFs), and the growth rate."""

    values: np.ndarray
    modes: np.ndarray

    @property
    def growth_rate(self) -> float:
        """sigma = max Re(lambda) [1/s]."""
        return float(self.values[0].real)

    @property
    def leading(self) -> complex:
        return complex(self.values[0])


class RotatingFrameProblem:
    """The rod turned by a clamp at constant omega in an unbounded fluid, in the co-rotating
    frame (module doc).

    rod: DiscreteRod (its q the initial guess, frames adapted to it); clamp: RotatingClamp
    (its DOFs are held at their phase-0 values); model: HydroModel (build(x) -> Resistance)
    or None; omega [rad/s]; zeta_r: spin drag coefficient [N s] (0 = off); inertia: keep the
    mass terms (centripetal in the steady state, M and Coriolis in the linearization).
    fd_step: finite-difference step of the fluid Jacobian as a fraction of the mean edge.
    """

    def __init__(self, rod, clamp, model, omega: float, zeta_r: float = 0.0,
                 inertia: bool = False, fd_step: float = 1e-5):
        self.rod = rod
        self.clamp = clamp
        self.model = model
        self.omega = float(omega)
        self.axis_point = np.asarray(clamp.axis_point, dtype=float)
        self.Omega = self.omega * np.asarray(clamp.axis_direction, dtype=float)
        self.zeta_r = float(zeta_r)
        self.inertia = bool(inertia)
        ndof = rod.ndof
        mask = np.ones(ndof, dtype=bool)
        mask[clamp.dofs] = False
        self.free = np.flatnonzero(mask)
        self.n_free = self.free.size
        self.fmap = -np.ones(ndof, dtype=int)
        self.fmap[self.free] = np.arange(self.n_free)
        nd = rod.node_dofs
        self.free_nodes = np.array([i for i in range(rod.n_nodes) if self.fmap[nd[i, 0]] >= 0])
        self.h = fd_step * float(np.mean(rod.edge_length_rest))
        self.force_scale = rod.EI / rod.params.axial_length ** 2
        scale = np.full(ndof, self.force_scale)
        scale[rod.theta_dofs] = self.force_scale * rod.params.axial_length
        self._inv_scale = 1.0 / scale[self.free]
        dof = np.full(ndof, 1.0 / rod.params.axial_length)
        dof[rod.theta_dofs] = 1.0
        self._dof_scale = dof[self.free]
        self.jacobian_evaluations = 0
        self.residual_evaluations = 0
        self.verbose = False

    # --- loads ---------------------------------------------------------------------------
    def velocity(self, x: np.ndarray) -> np.ndarray:
        """Rigid-rotation velocity Omega x (x - a) (N, 3) [m/s]."""
        return np.cross(self.Omega, x - self.axis_point)

    def loads(self, q: np.ndarray) -> np.ndarray:
        """f (ndof,) at rest in the rotating frame: fluid force at the rigid-rotation velocity,
        centripetal term (inertia), spin drag (N, N m)."""
        rod = self.rod
        x = q[rod.node_dofs]
        u = self.velocity(x)
        f = np.zeros(rod.ndof)
        if self.model is not None:
            f[rod.node_dofs] -= self.model.build(x).force(u)
        if self.inertia:
            m = rod.mass[rod.node_dofs]
            f[rod.node_dofs] -= m * np.cross(self.Omega, u)
        if self.zeta_r:
            f[rod.theta_dofs] -= self.zeta_r * (np.diff(x, axis=0) @ self.Omega)
        return f

    def residual(self, q: np.ndarray) -> np.ndarray:
        """G (n_free,) = dE/dq - f at q (frames adapted to q by transport; mutates them)."""
        kin = self.rod.adapt_frames(q)
        _, g = self.rod.elastic_energy_gradient(kin)
        self.residual_evaluations += 1
        return (g - self.loads(q))[self.free]

    def _step(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """q + dq on the free DOFs, with each edge's length set to its first-order value
        |e| + t . de instead of |e + de| (positions re-accumulated from the clamped edge):
        a Newton step turns edges linearly, which stretches them at second order, and with
        the stiff stretching (EA l^2 / EI ~ 1e4 N^2) that error alone would dominate the next
        residual. The correction is O(|dq|^2), so Newton's local convergence is kept."""
        rod = self.rod
        nd = rod.node_dofs
        x = q[nd]
        out = q.copy()
        out[self.free] += dq
        xn = out[nd]
        e_old = np.diff(x, axis=0)
        le = np.linalg.norm(e_old, axis=1)
        t = e_old / le[:, None]
        e_new = np.diff(xn, axis=0)
        target = le + np.einsum("ij,ij->i", t, e_new - e_old)
        e_new *= (target / np.linalg.norm(e_new, axis=1))[:, None]
        first = int(self.free_nodes[0])          # nodes before it are held by the clamp
        xn[first:] = xn[first - 1] + np.cumsum(e_new[first - 1:], axis=0)
        out[nd] = xn
        return out

    def _norm(self, dq: np.ndarray) -> float:
        """max |dq| with positions in units of l (angles in rad)."""
        return float(np.max(np.abs(dq * self._dof_scale)))

    def scaled(self, g: np.ndarray) -> float:
        """max |G| in units of EI/l^2 (positions) and EI/l (angles)."""
        return float(np.max(np.abs(g * self._inv_scale)))

    # --- Jacobians -----------------------------------------------------------------------
    def fluid_jacobian(self, x: np.ndarray) -> np.ndarray:
        """d/dx [-R(x) Omega x (x - a)] (3N, 3 n_free_nodes) [N/m]."""
        nodes = self.free_nodes
        u = self.velocity(x).reshape(-1)
        n = x.shape[0]
        du = np.zeros((3 * n, 3 * len(nodes)))
        w = _skew(self.Omega)
        for k, i in enumerate(nodes):
            du[3 * i:3 * i + 3, 3 * k:3 * k + 3] = w
        jac = lsbt_force_jacobian(self.model, x, u, du, nodes, self.h)
        if jac is None:
            jac = fd_force_jacobian(self.model, x, self.velocity, nodes, self.h)
        return jac

    def linearize(self, q: np.ndarray, approximate: bool = False) -> Linearization:
        """K, C, M on the free DOFs at q (module doc); adapts the frames to q.
        approximate: drop the resistance operator's own geometric derivative (keep -R [Omega]_x,
        the derivative of the velocity field) and use the analytic (symmetric) Hessian of E at
        fixed source frames: one operator build instead of ~3N, for the iterations of
        `solve` only."""
        rod = self.rod
        kin = rod.adapt_frames(q)
        ndof = rod.ndof
        if approximate:
            H = rod.elastic_hessian(q).toarray()
        else:
            H = np.zeros((ndof, ndof))
            H[:, self.free] = elastic_jacobian(rod, q, self.free, self.h, 1e-5)
        x = q[rod.node_dofs]
        dfdq = np.zeros((ndof, ndof))           # d f / d q
        C = np.zeros((ndof, ndof))
        nd = rod.node_dofs
        fn = self.free_nodes
        cols = nd[fn].ravel()
        if self.model is not None:
            res = self.model.build(x)
            if approximate:
                w = _skew(self.Omega)
                rc = (3 * fn[:, None] + np.arange(3)).ravel()
                jf = -(res.R[:, rc].reshape(-1, len(fn), 3) @ w).reshape(-1, 3 * len(fn))
            else:
                jf = self.fluid_jacobian(x)
            dfdq[np.ix_(nd.ravel(), cols)] += jf
            C[np.ix_(nd.ravel(), nd.ravel())] += res.R
        w = _skew(self.Omega)
        if self.inertia:
            m = rod.mass[nd[:, 0]]
            for i in range(rod.n_nodes):
                sl = nd[i]
                dfdq[np.ix_(sl, sl)] -= m[i] * (w @ w)
                C[np.ix_(sl, sl)] += 2.0 * m[i] * w
        th = rod.theta_dofs
        if self.zeta_r:
            for j in range(rod.n_edges):
                dfdq[th[j], nd[j + 1]] -= self.zeta_r * self.Omega
                dfdq[th[j], nd[j]] += self.zeta_r * self.Omega
                C[th[j], th[j]] += self.zeta_r * np.linalg.norm(x[j + 1] - x[j])
        if self.inertia:
            t = kin.t
            for j in range(rod.n_edges):
                le = np.linalg.norm(x[j + 1] - x[j])
                row = rod.mass[th[j]] * (self.Omega @ (np.eye(3) - np.outer(t[j], t[j]))) / le
                C[th[j], nd[j + 1]] += row
                C[th[j], nd[j]] -= row
        K = H - dfdq
        M = np.diag(rod.mass) if self.inertia else np.zeros((ndof, ndof))
        f = self.free
        self.jacobian_evaluations += 1
        return Linearization(K[np.ix_(f, f)], C[np.ix_(f, f)], M[np.ix_(f, f)])

    # --- steady state --------------------------------------------------------------------
    def solve(self, q0: np.ndarray | None = None, tol: float = 1e-9, max_iter: int = 25,
              lin: Linearization | None = None, approximate: bool = False) -> "SteadyState":
        """Newton on G = 0 from q0 with the rod's current frames (default: the stress-free
        rod and its rest frames). The Jacobian is `lin` if given (a neighbouring omega's
        linearization), else linearize(approximate) at the iterate, reused over chord steps
        while each step halves the residual and refreshed otherwise. No line search: a Newton step
        that turns the stiff edges stretches them at second order, so max|G| may jump by
        orders of magnitude before the next step restores the lengths; the solve gives up
        (converged False) when max|G| exceeds 1e4 times its start or after max_iter steps,
        and the caller shortens the continuation step. Converged: max|G| < tol (units
        EI/l^2, EI/l) or a step below 1e-13 (positions / l, radians) at max|G| < 1e3 tol."""
        rod = self.rod
        if q0 is None:
            q = rod.q_rest.copy()
            rod.frames = rod.frames_rest.copy()
        else:
            q = np.array(q0, dtype=float)
        self.clamp.apply(q, 0.0, rod)
        g = self.residual(q)
        res = res0 = self.scaled(g)
        lu = None if lin is None else la.lu_factor(lin.K)
        converged = res < tol
        iterations = 0
        for iterations in range(1, max_iter + 1):
            if converged:
                break
            if lu is None:
                lin = self.linearize(q, approximate=approximate)
                lu = la.lu_factor(lin.K)
            dq = -la.lu_solve(lu, g)
            q = self._step(q, dq)
            g_new = self.residual(q)
            r_new = self.scaled(g_new)
            if not np.isfinite(r_new) or r_new > 1e4 * max(res0, tol):
                res = r_new if np.isfinite(r_new) else np.inf
                break
            if r_new > 0.5 * res:
                lu = None
            g, res = g_new, r_new
            if self.verbose:
                print(f"  omega {self.omega:.5g}: residual {res:.3e}, step {self._norm(dq):.1e}")
            converged = res < tol or (self._norm(dq) < 1e-13 and res < 1e3 * tol)
        return SteadyState(q, rod.frames.copy(), res, bool(converged), iterations)

    def spectrum(self, state: "SteadyState", k: int = 8) -> tuple[Spectrum, Linearization]:
        """The k eigenvalues of largest real part at the steady state (module doc)."""
        self.rod.frames = state.frames.copy()
        lin = self.linearize(state.q)
        return eigen(lin, self.inertia, k), lin


def eigen(lin: Linearization, inertia: bool, k: int = 8) -> Spectrum:
    """Eigenvalues of the linearized dynamics (module doc), the k of largest real part."""
    n = lin.K.shape[0]
    if inertia:
        minv = 1.0 / np.diag(lin.M)
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -minv[:, None] * lin.K
        a[n:, n:] = -minv[:, None] * lin.C
        vals, vecs = la.eig(a)
        vecs = vecs[:n]
    else:
        # lambda C xi = -K xi with C of low rank (the reduced-basis resistance has rank 3 N*,
        # the angles no damping without spin drag): with C = L Rt (truncated SVD, rank r),
        # xi = -lambda K^{-1} C xi, so mu = -1/lambda are the eigenvalues of the r x r matrix
        # Rt K^{-1} L and xi = K^{-1} L y; the n - r infinite eigenvalues drop out
        u, sv, vt = la.svd(lin.C)
        r = int(np.sum(sv > 1e-12 * sv[0]))
        w = la.lu_solve(la.lu_factor(lin.K), u[:, :r] * sv[:r])
        mu, y = la.eig(vt[:r] @ w)
        # the stiff (stretching) modes have |mu| down to ~1e-7 max|mu| at N = 150, where the
        # round-off of K^{-1} L (cond K ~ 2e10 there) decides even their sign: keep |lambda|
        # below 1e4 times the slowest rate; a mode near its crossing has |lambda| -> 0, i.e.
        # the largest |mu|, so it is never cut
        keep = np.abs(mu) > 1e-4 * np.abs(mu).max()
        vals = -1.0 / mu[keep]
        vecs = w @ y[:, keep]
    order = np.argsort(-vals.real)[:k]
    return Spectrum(vals[order], vecs[:, order])


@dataclass
class SteadyState:
    """A steady state in the rotating frame: q (ndof,), the reference frames adapted to it,
    the scaled residual max|G| (EI/l^2, EI/l), converged flag, Newton iterations taken."""

    q: np.ndarray
    frames: object
    residual: float
    converged: bool
    iterations: int


@dataclass
class DirectPoint:
    """One evaluated omega [rad/s]: sigma [1/s], the spectrum, the steady state, seconds."""

    omega: float
    spectrum: Spectrum
    state: SteadyState
    seconds: float
    linearization: Linearization | None = None

    @property
    def growth_rate(self) -> float:
        return self.spectrum.growth_rate


def continue_steady(problem_at: Callable[[float], RotatingFrameProblem], omega: float,
                    start: tuple | None = None, tol: float = 1e-9,
                    first_step: float | None = None,
                    max_stages: int = 200) -> tuple[RotatingFrameProblem, SteadyState]:
    """Steady state at omega [rad/s] by natural-parameter continuation: Newton (`solve`) at
    omega values stepping from `start` = (omega_0, SteadyState, Linearization or None)
    or from the stress-free rod at omega_0 = 0, the guess extrapolated (secant) from the
    last two states; the step doubles after a solve in <= 4 iterations and halves after a
    failed one; the Newton steps use linearize(approximate=True) (the full linearization
    of `start`, if given, for the first stage). first_step: the first omega increment (default: all the way)."""
    if start is None:
        path = [(0.0, None)]
        lin = None
    else:
        path = [(start[0], start[1])]
        lin = start[2] if len(start) > 2 else None
    w_cur = path[-1][0]
    step = (omega - w_cur) if first_step is None else math.copysign(first_step, omega - w_cur)
    for _ in range(max_stages):
        w = w_cur + step
        if (step > 0 and w > omega) or (step < 0 and w < omega) or step == 0.0:
            w = omega
        prob = problem_at(w)
        w1, s1 = path[-1]
        guess = None if s1 is None else s1.q.copy()
        if len(path) >= 2 and path[-2][1] is not None and s1 is not None:
            w0, s0 = path[-2]
            guess = s1.q + (s1.q - s0.q) * (w - w1) / (w1 - w0)
        if s1 is not None:
            prob.rod.frames = s1.frames.copy()
        state = prob.solve(guess, tol=tol, lin=lin, approximate=True)
        if state.converged:
            path.append((w, state))
            w_cur = w
            if w == omega:
                return prob, state
            if state.iterations <= 16:
                step *= 2.0
            lin = None
            continue
        lin = None
        step *= 0.5
        if abs(step) < 1e-6 * abs(omega):
            break
    raise RuntimeError(f"no steady state in the rotating frame at omega = {omega:.6g} rad/s: "
                       f"continuation stalled at {w_cur:.6g} rad/s")


def direct_point(problem_at, omega: float, start=None, k: int = 8,
                 from_rest_stages: int = 8) -> DirectPoint:
    """sigma at omega: the steady state (continued from `start` = (omega_0, SteadyState,
    Linearization), or from rest in steps of omega / from_rest_stages at first) and the
    spectrum."""
    t0 = time.perf_counter()
    first = None if start is not None else omega / from_rest_stages
    with threadpool_limits(1):                # dense LAPACK of ~4N: one thread is faster
        prob, state = continue_steady(problem_at, omega, start, first_step=first)
        spec, lin = prob.spectrum(state, k)
    return DirectPoint(omega, spec, state, time.perf_counter() - t0, lin)


@dataclass
class DirectSearch:
    """omega_b [rad/s] by Brent on sigma, its final bracket and every evaluated point."""

    omega_b: float
    lo: float
    hi: float
    points: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def uncertainty(self) -> float:
        return 0.5 * (self.hi - self.lo)


def critical_omega_direct(problem_at: Callable[[float], RotatingFrameProblem], lo: float,
                          hi: float, rtol: float = 1e-3, k: int = 8) -> DirectSearch:
    """omega_b in [lo, hi] [rad/s] to relative precision rtol (Brent on sigma); every steady
    state is continued from the evaluated omega closest to the new one."""
    t0 = time.perf_counter()
    points: list[DirectPoint] = []

    def sigma(w: float) -> float:
        start = None
        if points:
            near = min(points, key=lambda p: abs(p.omega - w))
            start = (near.omega, near.state, near.linearization)
        p = direct_point(problem_at, w, start, k)
        points.append(p)
        return p.growth_rate

    root, b_lo, b_hi = bracketed_root(sigma, lo, hi, rtol)
    return DirectSearch(root, b_lo, b_hi, points, time.perf_counter() - t0)


def twirl_problems(rod_spec=None, n_nodes: int = 20, inertia: bool = False,
                   fd_step: float = 1e-5) -> Callable[[float], RotatingFrameProblem]:
    """omega -> RotatingFrameProblem of the straight validation rod (twirl.py): local drag
    with the slender-body coefficients, the spin drag, the clamped driven end; one rod shared
    by the problems (the steady states carry their own q and frames)."""
    from helix_cli.physics.fluid.spin import spin_drag_coefficient
    from helix_cli.physics.rod.boundary import RotatingClamp
    from helix_cli.physics.rod.geometry import straight_nodes
    from helix_cli.physics.rod.rod import DiscreteRod
    from helix_cli.simulation import OmegaSchedule
    from helix_cli.stability.twirl import LocalDrag, TwirlRod, slender_coefficients

    rod_spec = TwirlRod() if rod_spec is None else rod_spec
    rod = DiscreteRod(straight_nodes(rod_spec.length, n_nodes), rod_spec.params)
    clamp = RotatingClamp(rod, OmegaSchedule(1.0), q0=rod.q_rest)
    model = LocalDrag(*slender_coefficients(rod_spec.mu, rod_spec.r0, rod_spec.length))
    zeta_r = spin_drag_coefficient(rod_spec.mu, rod_spec.r0)
    return lambda w: RotatingFrameProblem(rod, clamp, model, w, zeta_r, inertia, fd_step)


def spec_problems(spec, inertia: bool = False,
                  fd_step: float = 1e-5) -> Callable[[float], RotatingFrameProblem]:
    """omega -> RotatingFrameProblem of a SimulationSpec's set-up without a wall: the rod,
    clamp (numerics.clamp_frame), drag model and spin drag exactly as helix_cli.driver builds
    them. Weight and buoyancy are left out: across the axis they make the unbuckled state
    T-periodic rather than steady in the rotating frame (docs/analysis.md measures what they
    change). Raises ValueError with a wall (the state is a periodic orbit: floquet.py) or a
    'parallel' clamp frame."""
    from helix_cli import driver
    from helix_cli.physics.fluid.coupling import make_model
    from helix_cli.physics.fluid.spin import spin_drag_coefficient
    from helix_cli.physics.rod.boundary import RotatingClamp
    from helix_cli.simulation import OmegaSchedule

    if spec.wall is not None:
        raise ValueError("the rotating-frame steady state needs an unbounded fluid "
                         "(wall: null); with a wall use the Floquet analysis (floquet.py)")
    num = spec.numerics
    if num.clamp_frame != "rigid":
        raise ValueError(f"numerics.clamp_frame {num.clamp_frame!r}: the rotating-frame steady "
                         f"state needs the 'rigid' clamp (with 'parallel' the first edge's "
                         f"material frame slips against the motor, so nothing is steady)")
    rod = driver.build_rod(spec)
    clamp = RotatingClamp(rod, OmegaSchedule(1.0), axis_point=driver.axis_point(spec),
                          clamp_frame=num.clamp_frame, q0=rod.q_rest)
    model = make_model(spec.rod, spec.fluid, spec.wall, num)
    zeta_r = (spin_drag_coefficient(spec.fluid.viscosity, spec.rod.cross_section_radius)
              if num.rotational_drag else 0.0)
    return lambda w: RotatingFrameProblem(rod, clamp, model, w, zeta_r, inertia, fd_step)
