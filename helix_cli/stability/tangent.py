"""Cheap Jacobian products of the period map: perturbed trajectories along a recorded base orbit.

`TangentPeriodMap` is a PeriodMap (periodmap.py) that records, for every time step of an
evaluation P(z) (`record=True`), what the step needs to be repeated from a nearby state: the
state before the step (q_k, v_k and the reference frames), the first Newton iterate (the
predictor), the accepted q_{k+1}, the residual G_{k+1} left there (|G| < newton_tol) and the
factorized Newton matrix each update of the step used. A product J d is then the forward difference

    J d ~ (P~(z + h d) - P(z)) / h,   h |d| = eps sqrt(n)   (the same step rule as floquet.py)

of a perturbed trajectory P~ that, step by step, solves the SAME implicit-Euler equations as
the stepper (inertia, elastic forces with the frames carried by time-parallel transport from
the perturbed state, loads) by REPLAYING the base step's Newton path: the same number of
updates with the same factorized matrices (no factorization, no Hessian), starting from the
base predictor shifted by the perturbation of the stepper's own predictor (q_k + dt v_k plus
the cubic extrapolation of the perturbed velocities). Why replay: the stepper re-adapts the
reference frames at every Newton iterate, from the previous iterate, so its converged angles
depend on the Newton path through the holonomy of those transports (~1e-6 rad per step for
the paper's helix at T/100). A perturbed full-map evaluation follows a path that differs from
the base's by O(perturbation), and finite differences of P include that dependence (it sits
in the angle rates: without the predictor extrapolation their block of J d is off by 1.7 %,
everything else by 1e-5); the replay reproduces it. After the replayed updates the step is
converged on the PINNED residual G~(q~) = G_{k+1} (the base step's own residual, so the
base's Newton noise does not enter J d) by chord iterations with the last factorization,
until the update is below rtol = 1e-6 of the perturbation. For the paper's helix one such
iteration is the check (the base's 2-4 updates from a predictor error of ~1e-3 already
contract the perturbation to newton_tol); for the twirling rod, whose base steps converge
after ONE update (the twirling state hardly moves), they are needed: without them J d is off
by 8 % (`pinned=False`). Besides:
 * drag="linear" (LSBT with the normal-equation inversion, the default hydrodynamics): the
   resistance operator R(x_k) of the perturbed step is not rebuilt; its lagged argument enters
   to first order, f~ = -R(x_k) (x~_{k+1} - x~_k)/dt - dR[x~_k - x_k] u_k with u_k the base
   velocity, and dR[dx] u the derivative of the least-squares solve (as steady.lsbt_force_
   jacobian: only the geometry matrix A, by a forward difference of step 1e-8 l, and the
   Voronoi row scaling are differenced). The neglected term is O(|dx|^2) ~ eps^2.
   drag="rebuild" calls the drag's own begin_step at the perturbed x~_k (exact; one
   resistance assembly per step). Both agree with central differences to the same 2e-6;
 * barrier contacts (wall, self) whose smallest gap at x_k and x_{k+1} is at least 2 d_hat
   (zero force and Jacobian nearby) are left out of the perturbed residual.
Steps the base cut (Newton failure, half steps) are repeated with the full stepper.

Compared with central differences of the full map (floquet.leading_multipliers, central=True)
in tests/test_stability_tangent.py and by `python -m helix_cli.stability.numbers fast-check`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la

from helix_cli.physics.fluid.coupling import HydrodynamicDrag, LSBTModel
from helix_cli.physics.fluid.inversion import basis_matrix
from helix_cli.physics.fluid.lsbt import voronoi_lengths
from helix_cli.physics.rod.rod import FrameState
from helix_cli.stability.periodmap import PeriodMap

DRAG_MODES = ("linear", "rebuild")
REPLAY = None  # base Newton updates replayed per perturbed step (None: all; class doc)


@dataclass
class StepRecord:
    """One base step t -> t + dt (full DOF vectors (ndof,))."""

    t: float
    dt: float
    q0: np.ndarray
    v0: np.ndarray
    frames0: FrameState
    q_pred: np.ndarray | None
    q1: np.ndarray
    g1: np.ndarray
    solves: list                       # the factorized solve of each Newton update, in order
    resistance: object
    cut: bool
    drag: dict | None = None           # linear drag: base velocity, F*, r, ... (see _drag_data)
    idle: tuple = ()                   # contact forces far from activation at x_k and x_{k+1}


@dataclass
class Trajectory:
    z: np.ndarray
    image: np.ndarray
    steps: list


def _extrapolated(dv: list):
    """ImplicitEuler._velocity_increment on a history of (equal-step) velocities dv, or None
    for fewer than two (the stepper then predicts with constant velocity)."""
    if len(dv) < 2:
        return None
    if len(dv) >= 4:
        return 3.0 * dv[-1] - 6.0 * dv[-2] + 4.0 * dv[-3] - dv[-4]
    if len(dv) == 3:
        return 2.0 * dv[-1] - 3.0 * dv[-2] + dv[-3]
    return dv[-1] - dv[-2]


def _row_scale(x: np.ndarray) -> np.ndarray:
    """basis_matrix's Voronoi row scaling V / mean V (N,) at positions x (N, 3)."""
    v = voronoi_lengths(x)
    return v / np.mean(v)


class _FrozenDrag:
    """The drag of a perturbed step in drag='linear' mode: f(x) = -R_k (x - x~_k)/dt - dRu."""

    def __init__(self, resistance, x_k: np.ndarray, dt: float, correction: np.ndarray):
        self.res, self.x_k, self.dt, self.corr = resistance, x_k, dt, correction

    def force(self, x_new: np.ndarray) -> np.ndarray:
        u = (x_new - self.x_k) / self.dt
        return -self.res.force(u) - self.corr


class TangentPeriodMap(PeriodMap):
    """PeriodMap with recorded base trajectories and cheap products `jvp` (module doc).

    drag: 'linear' | 'rebuild'; pinned: after the replayed updates, chord iterations on the
    pinned residual until the update is below rtol times the perturbation (at most max_chord;
    module doc: needed when the base converged in fewer updates than the perturbation needs).
    replay: how many of the base step's Newton updates are replayed (None, the default: all)
    before the chord iterations. Fewer is cheaper but not safe: at fig7's D_bar = 0.273 point,
    omega_bar = 364.2, replay 2 differed from the full replay by 1.4e-6 of |J d| and was
    11-19 % cheaper, but at omega_bar = 466.7 (the top third of a 200-600 bracket, 5 transient
    periods from rest) its chord iterations diverged to NaN in the first shooting solve, and
    replay 3 left 9 perturbed steps unconverged (the full replay: none; session 7).
    Counters besides PeriodMap's: `products` (jvp calls), `chord_iterations`,
    `chord_unconverged` (perturbed steps that hit max_chord), `fallback_steps`.
    """

    def __init__(self, rod, stepper, omega: float, steps_per_period: int, periods: int = 1,
                 drag: str = "linear", rtol: float = 1e-6, max_chord: int = 8,
                 pinned: bool = True, replay: int | None = REPLAY):
        super().__init__(rod, stepper, omega, steps_per_period, periods)
        if drag not in DRAG_MODES:
            raise ValueError(f"drag must be one of {DRAG_MODES}, got {drag!r}")
        self.drag_mode = drag
        self.rtol, self.max_chord = float(rtol), int(max_chord)
        self.products = self.chord_iterations = self.chord_unconverged = 0
        self.fallback_steps = 0
        self.replay, self.pinned = replay, bool(pinned)  # replay: None = every base update
        self.trajectory: Trajectory | None = None
        self._drag = next((f for f in stepper.forces if isinstance(f, HydrodynamicDrag)), None)
        self._linear = (drag == "linear" and self._drag is not None
                        and self._drag.coupling == "implicit"
                        and isinstance(self._drag.model, LSBTModel)
                        and self._drag.model.basis != "full")
        if self._drag is not None and self._drag.coupling == "implicit" \
                and not isinstance(self._drag.model, LSBTModel) \
                and type(self._drag.model).__name__ == "RSSModel":
            raise ValueError("TangentPeriodMap: the tracked rss drag is not supported; "
                             "use the finite-difference products (floquet products='fd')")
        s = np.where(self.free_x, 1.0 / self.length, 1.0)
        self._qscale = s
        self._extrapolate = stepper.predictor == "extrapolate"
        self._wrap_stepper()

    # --- recording hooks (instance attributes shadow the methods; nothing else changes) ---
    def _wrap_stepper(self) -> None:
        st, system = self.stepper, self.stepper.system
        factor, newton = system.factor, st.newton
        self._solves, self._last_pred, self._recording = [], None, False

        def rec_factor(*args, **kw):
            solve = factor(*args, **kw)
            if not self._recording:
                return solve

            def logged(rhs):
                self._solves.append(solve)
                return solve(rhs)
            return logged

        def rec_newton(q, *args, **kw):
            if self._recording and self._last_pred is None:
                self._last_pred = q.copy()
            return newton(q, *args, **kw)

        system.factor = rec_factor
        st.newton = rec_newton

    def __call__(self, z: np.ndarray, record: bool = False) -> np.ndarray:
        """P(z); with record, keeps the trajectory for `jvp` (module doc)."""
        if not record:
            return super().__call__(z)
        self.load(z)
        steps = []
        self.trajectory = None                        # (free the previous one first)
        self._recording = True
        try:
            self._record_steps(steps)
        finally:
            self._recording = False
            self._solves, self._last_pred = [], None
        self.evaluations += 1
        image = self._image()
        self.trajectory = Trajectory(np.array(z, dtype=float), image.copy(), steps)
        return image

    def _record_steps(self, steps: list) -> None:
        rod, st, t = self.rod, self.stepper, 0.0
        for _ in range(self.periods * self.steps_per_period):
            q0, v0, fr0 = rod.q.copy(), rod.v.copy(), rod.frames.copy()
            self._solves, self._last_pred = [], None
            stats = st.step(t, self.dt)
            res = self._drag.resistance if self._drag is not None else None
            rec = StepRecord(t, self.dt, q0, v0, fr0, self._last_pred, rod.q.copy(),
                             st.last_residual.copy(), list(self._solves), res,
                             stats.substeps > 1 or not self._solves)
            if self._linear and not rec.cut:
                rec.drag = self._drag_data(rec)
            rec.idle = self._idle_contacts(rec)
            steps.append(rec)
            t += self.dt
            self.steps += 1

    def _idle_contacts(self, rec: StepRecord) -> tuple:
        """Indices of the barrier contacts (wall, self) whose smallest gap at x_k and at
        x_{k+1} is at least twice their activation distance d_hat: zero force and Jacobian in
        a neighbourhood, so the perturbed step leaves them out."""
        rod, idle = self.rod, []
        for i, f in enumerate(self.stepper.forces):
            barrier = getattr(f, "barrier", None)
            if barrier is None or not hasattr(f, "gaps"):
                continue
            gaps = []
            for q in (rec.q0, rec.q1):
                x = rod.positions(q)
                g = f.min_gap(x) if hasattr(f, "min_gap") else float(np.min(f.gaps(x)))
                gaps.append(np.inf if g is None else g)
            if min(gaps) >= 2.0 * barrier.d_hat:
                idle.append(i)
        return tuple(idle)

    def _image(self) -> np.ndarray:
        rod = self.rod
        q = rod.q.copy()
        q[rod.theta_dofs] = self._chart_angles(rod.q, rod.frames)
        return np.concatenate([q[self.free], rod.v[self.free]]) * self.scale

    # --- linear drag: derivative of R(x) u at fixed u -------------------------------------
    def _drag_data(self, rec: StepRecord) -> dict | None:
        res = rec.resistance
        if res is None or getattr(res, "_cho", None) is None:
            return None                                       # SVD inversion: rebuild
        rod = self.rod
        xk, x1 = rod.positions(rec.q0), rod.positions(rec.q1)
        u = ((x1 - xk) / rec.dt).reshape(-1)
        ac, cho = res._ac, res._cho
        fstar, _ = la.lapack.dpotrs(cho[0], ac.T @ u)
        corr, _ = la.lapack.dpotrs(cho[0], ac.T @ (u - ac @ fstar))
        fstar = fstar + corr
        r = u - ac @ fstar
        model = self._drag.model
        b0 = basis_matrix(xk.shape[0], model.basis, model.reduced_ratio, model.n_reduced)
        atr = res.A.T @ r
        f = res.left @ fstar
        return {"u": u, "fstar": fstar, "r": r, "atr": atr, "x": xk, "b0": b0,
                "f": f, "af": res.A @ f, "b0f": b0 @ fstar.reshape(-1, 3),
                "b0t_atr": atr.reshape(-1, 3), "scale": _row_scale(xk)}

    def _drag_correction(self, rec: StepRecord, dx: np.ndarray) -> np.ndarray:
        """dR[dx] u_k (N, 3) [N] (module doc), dx (N, 3) [m]."""
        data, res, model = rec.drag, rec.resistance, self._drag.model
        x = data["x"]
        n = x.shape[0]
        size = float(np.max(np.abs(dx)))
        if size == 0.0:
            return np.zeros_like(x)
        h = 1e-8 * self.length / size              # forward differences of A: O(h), O(eps/h)
        xp = x + h * dx
        b0, f, r = data["b0"], data["f"], data["r"]           # f = C F* (3N,)
        gaf, gar = model.geometry_apply(xp, [f, r])           # A(x + h dx) f, r (A = A^T)
        ds = (_row_scale(xp) - data["scale"]) / h
        dcf = (ds[:, None] * data["b0f"]).reshape(-1)         # dC F*
        dmf = (gaf - data["af"]) / h + res.A @ dcf            # dM F*, dA = (A(x + h dx) - A) / h
        dmtr = (res.left.T @ ((gar - data["atr"]) / h)
                + (b0.T @ (ds[:, None] * data["b0t_atr"])).reshape(-1))
        rhs = -(res._ac.T @ dmf) + dmtr
        dfstar, _ = la.lapack.dpotrs(res._cho[0], rhs)
        return (dcf + res.left @ dfstar).reshape(n, 3)

    # --- products ------------------------------------------------------------------------
    def ensure_trajectory(self, z: np.ndarray) -> Trajectory:
        """The recorded trajectory from z (evaluates P(z) if the last one started elsewhere)."""
        tr = self.trajectory
        if tr is None or tr.z.shape != z.shape or not np.array_equal(tr.z, z):
            self(z, record=True)
        return self.trajectory

    def jvp(self, d: np.ndarray, eps: float = 1e-7) -> np.ndarray:
        """J d at the recorded trajectory's start (module doc); d (2 n_free,) scaled units."""
        tr = self.trajectory
        if tr is None:
            raise RuntimeError("jvp needs a recorded trajectory: call the map with record")
        d = np.asarray(d, dtype=float).ravel()
        norm = float(np.linalg.norm(d))
        if norm == 0.0:
            return np.zeros_like(d)
        h = eps * np.sqrt(d.size) / norm
        self.load(tr.z + h * d)
        dv = []                                   # perturbation of the accepted velocities
        for rec in tr.steps:
            self._perturbed_step(rec, _extrapolated(dv) if self._extrapolate else None)
            dv = (dv + [self.rod.v - (rec.q1 - rec.q0) / rec.dt])[-4:]
        self.products += 1
        return (self._image() - tr.image) / h

    def _perturbed_step(self, rec: StepRecord, dv_pred=None) -> None:
        """Repeat the base step `rec` from the rod's (perturbed) state; dv_pred: the
        perturbation of the predictor's velocity increment (ImplicitEuler's extrapolation of
        the perturbed velocities minus the base's), or None."""
        rod, st = self.rod, self.stepper
        q_k, v_k, dt = rod.q.copy(), rod.v.copy(), rec.dt
        if rec.cut:
            self.fallback_steps += 1
            st._history = []
            st.step(rec.t, dt)
            return
        st._qk, st._vk, st._dt = q_k, v_k, dt
        x_k, vx_k = rod.positions(q_k), rod.positions(v_k)
        forces = []
        for i, f in enumerate(st.forces):
            if i in rec.idle:
                continue
            if f is self._drag and self._linear and rec.drag is not None:
                corr = self._drag_correction(rec, x_k - rod.positions(rec.q0))
                forces.append(_FrozenDrag(rec.resistance, x_k, dt, corr))
            else:
                f.begin_step(x_k, vx_k, rec.t, dt)
                forces.append(f)
        for load in st.dof_loads:
            load.begin_step(q_k, v_k, rec.t, dt)
        shift = (q_k - rec.q0) + dt * (v_k - rec.v0)
        pred_shift = shift if dv_pred is None else shift + dt * dv_pred
        q = rec.q_pred + pred_shift
        st.apply_bcs(q, rec.t + dt)
        free, s = st.system.free, self._qscale
        kin = rod.adapt_frames(q)
        replay = rec.solves if self.replay is None else rec.solves[:self.replay]
        for solve in replay:                     # the base step's Newton path, shifted
            g = self._residual(q, kin, forces)
            q[free] += solve(-g[free])
            kin = rod.adapt_frames(q)
        pert = np.max(np.abs(shift[free] * s))   # size of the perturbation
        last = rec.solves[-1]
        converged = not self.pinned
        for _ in range(self.max_chord if self.pinned else 0):   # the pinned residual
            r = self._residual(q, kin, forces) - rec.g1
            dq = last(-r[free])
            q[free] += dq
            kin = rod.adapt_frames(q)
            self.chord_iterations += 1
            if np.max(np.abs(dq * s)) <= self.rtol * pert:
                converged = True
                break
        if not converged:
            self.chord_unconverged += 1
        rod.q, rod.v = q, (q - q_k) / dt

    def _residual(self, q: np.ndarray, kin, forces) -> np.ndarray:
        """G(q) (ndof,) of the implicit step (integrator/base.py NewtonStepper.newton)."""
        rod, st = self.rod, self.stepper
        _, g = rod.elastic_energy_gradient(kin)
        vec, _ = st.inertia(q)
        f = st.dof_load.copy()
        x = q[rod.node_dofs]
        for force in forces:
            f[rod.node_dofs] += force.force(x)
        for load in st.dof_loads:
            f += load.force(q)
        return vec + g - f
