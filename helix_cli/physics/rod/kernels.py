"""Compiled (Numba) kernels of the rod's hot path: kinematics and the elastic energy, gradient
and Hessian over all stencils in one pass.

The NumPy implementation (frames.py, stretching.py, bending.py, twisting.py, energy.py) is the
reference; these kernels evaluate the same formulas (cited there: Eqs. 1-5, Bergou et al.) one
stencil at a time, without temporaries, and scatter straight into the global gradient (ndof,)
and the Hessian values on the rod's CSR pattern (nnz,). They agree with the reference to
round-off (tests/test_kernels.py: ~1e-15 relative).

Switch: environment variable HELIX_KERNELS = 'numba' | 'numpy', read at import; default
'numba' when Numba is importable, else 'numpy'. `ENABLED` says which is in use;
`use(name)` changes it at run time (tests, benchmarks). `@njit(cache=True, error_model="numpy")`: the machine code
is cached in __pycache__ after the first compilation (docs/performance.md: compile cost).

Shapes: N nodes, N-1 edges, N-2 internal nodes, as in frames.py.
"""

from __future__ import annotations

import math
import os

import numpy as np

try:                                                    # pragma: no cover - import guard
    import numba
    from numba import njit
    AVAILABLE = True
except ImportError:                                     # pragma: no cover
    numba = None
    AVAILABLE = False

    def njit(*args, **kwargs):
        if len(args) == 1 and callable(args[0]) and not kwargs:
            return args[0]
        return lambda f: f

CHOICES = ("numba", "numpy")
_requested = os.environ.get("HELIX_KERNELS", "numba" if AVAILABLE else "numpy").strip().lower()
if _requested not in CHOICES:
    raise ValueError(f"HELIX_KERNELS must be one of {CHOICES}, got {_requested!r}")
ENABLED = _requested == "numba" and AVAILABLE


def use(name: str) -> None:
    """Select 'numba' or 'numpy' kernels for the rest of the process."""
    global ENABLED
    if name not in CHOICES:
        raise ValueError(f"kernels must be one of {CHOICES}, got {name!r}")
    if name == "numba" and not AVAILABLE:
        raise RuntimeError("numba is not importable")
    ENABLED = name == "numba"


def active() -> str:
    return "numba" if ENABLED else "numpy"


TWO_PI = 2.0 * math.pi

# reduced coordinates r = (e (0:3), f (3:6), theta_e (6), theta_f (7)) of an 11-DOF stencil
# (x^{i-1} 0:3, theta^{i-1} 3, x^i 4:7, theta^i 7, x^{i+1} 8:11), r = T q_local
# (energy.REDUCED_TO_STENCIL): each local DOF enters at most two reduced coordinates.
_MAP_IDX = np.array([[0, 0], [1, 0], [2, 0], [6, 0],
                     [0, 3], [1, 4], [2, 5], [7, 0],
                     [3, 0], [4, 0], [5, 0]], dtype=np.int64)
_MAP_SGN = np.array([[-1.0, 0.0], [-1.0, 0.0], [-1.0, 0.0], [1.0, 0.0],
                     [1.0, -1.0], [1.0, -1.0], [1.0, -1.0], [1.0, 0.0],
                     [1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])


# --- kinematics -------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy", inline="always")
def _transport(a0, a1, a2, b0, b1, b2, u0, u1, u2):
    """Parallel transport of u from unit tangent a to unit tangent b (frames.parallel_transport):
    rotation about a x b by the angle between them, in the closed form without trigonometry."""
    c0 = a1 * b2 - a2 * b1
    c1 = a2 * b0 - a0 * b2
    c2 = a0 * b1 - a1 * b0
    cs = a0 * b0 + a1 * b1 + a2 * b2
    cu = (c0 * u0 + c1 * u1 + c2 * u2) / (1.0 + cs)
    return (cs * u0 + (c1 * u2 - c2 * u1) + c0 * cu,
            cs * u1 + (c2 * u0 - c0 * u2) + c1 * cu,
            cs * u2 + (c0 * u1 - c1 * u0) + c2 * cu)


@njit(cache=True, error_model="numpy")
def _kinematics(x, theta, d1_src, t_src, rt_src, e, length, t, d1, d2, m1, m2, kb, kappa,
                rt, twist):
    """frames.kinematics into preallocated outputs (module doc of frames.py)."""
    ne = x.shape[0] - 1
    for j in range(ne):
        e0 = x[j + 1, 0] - x[j, 0]
        e1 = x[j + 1, 1] - x[j, 1]
        e2 = x[j + 1, 2] - x[j, 2]
        ln = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        e[j, 0], e[j, 1], e[j, 2] = e0, e1, e2
        length[j] = ln
        b0, b1, b2 = e0 / ln, e1 / ln, e2 / ln
        t[j, 0], t[j, 1], t[j, 2] = b0, b1, b2
        # time-parallel transport of d1 from the source tangent a to b (frames.parallel_transport)
        a0, a1, a2 = t_src[j, 0], t_src[j, 1], t_src[j, 2]
        u0, u1, u2 = d1_src[j, 0], d1_src[j, 1], d1_src[j, 2]
        v0, v1, v2 = _transport(a0, a1, a2, b0, b1, b2, u0, u1, u2)
        p = v0 * b0 + v1 * b1 + v2 * b2                  # remove drift from orthogonality
        v0 -= p * b0
        v1 -= p * b1
        v2 -= p * b2
        nv = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        v0 /= nv
        v1 /= nv
        v2 /= nv
        d1[j, 0], d1[j, 1], d1[j, 2] = v0, v1, v2
        w0 = b1 * v2 - b2 * v1                            # d2 = t x d1
        w1 = b2 * v0 - b0 * v2
        w2 = b0 * v1 - b1 * v0
        d2[j, 0], d2[j, 1], d2[j, 2] = w0, w1, w2
        c = math.cos(theta[j])
        s = math.sin(theta[j])
        m1[j, 0] = c * v0 + s * w0
        m1[j, 1] = c * v1 + s * w1
        m1[j, 2] = c * v2 + s * w2
        m2[j, 0] = -s * v0 + c * w0
        m2[j, 1] = -s * v1 + c * w1
        m2[j, 2] = -s * v2 + c * w2
    for i in range(ne - 1):
        # curvature binormal, Eq. 3 with current lengths
        ea0, ea1, ea2 = e[i, 0], e[i, 1], e[i, 2]
        eb0, eb1, eb2 = e[i + 1, 0], e[i + 1, 1], e[i + 1, 2]
        den = length[i] * length[i + 1] + (ea0 * eb0 + ea1 * eb1 + ea2 * eb2)
        k0 = 2.0 * (ea1 * eb2 - ea2 * eb1) / den
        k1 = 2.0 * (ea2 * eb0 - ea0 * eb2) / den
        k2 = 2.0 * (ea0 * eb1 - ea1 * eb0) / den
        kb[i, 0], kb[i, 1], kb[i, 2] = k0, k1, k2
        # material curvatures, Eq. 2
        kappa[i, 0] = 0.5 * ((m2[i, 0] + m2[i + 1, 0]) * k0 + (m2[i, 1] + m2[i + 1, 1]) * k1
                             + (m2[i, 2] + m2[i + 1, 2]) * k2)
        kappa[i, 1] = -0.5 * ((m1[i, 0] + m1[i + 1, 0]) * k0 + (m1[i, 1] + m1[i + 1, 1]) * k1
                              + (m1[i, 2] + m1[i + 1, 2]) * k2)
        # reference twist: angle from the space-parallel transport of d1^{i-1} to d1^i
        a0, a1, a2 = t[i, 0], t[i, 1], t[i, 2]
        b0, b1, b2 = t[i + 1, 0], t[i + 1, 1], t[i + 1, 2]
        u0, u1, u2 = d1[i, 0], d1[i, 1], d1[i, 2]
        v0, v1, v2 = _transport(a0, a1, a2, b0, b1, b2, u0, u1, u2)
        w0, w1, w2 = d1[i + 1, 0], d1[i + 1, 1], d1[i + 1, 2]
        x0 = v1 * w2 - v2 * w1
        x1 = v2 * w0 - v0 * w2
        x2 = v0 * w1 - v1 * w0
        raw = math.atan2(x0 * b0 + x1 * b1 + x2 * b2, v0 * w0 + v1 * w1 + v2 * w2)
        r = raw + TWO_PI * np.rint((rt_src[i] - raw) / TWO_PI)
        rt[i] = r
        twist[i] = theta[i + 1] - theta[i] + r            # Eq. 4


@njit(cache=True, error_model="numpy")
def _clamp_angle(q, d1_src, t_src, target, previous):
    """theta^0 of the rigid clamp (boundary.RotatingClamp): the signed angle about t^0 from
    the time-parallel transport of d1^0 (rod.transported_d1) to `target`, unwrapped against
    `previous` (frames.signed_angle, frames.unwrap_to)."""
    e0, e1, e2 = q[4] - q[0], q[5] - q[1], q[6] - q[2]
    ln = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    b0, b1, b2 = e0 / ln, e1 / ln, e2 / ln
    a0, a1, a2 = t_src[0], t_src[1], t_src[2]
    u0, u1, u2 = d1_src[0], d1_src[1], d1_src[2]
    v0, v1, v2 = _transport(a0, a1, a2, b0, b1, b2, u0, u1, u2)
    nv = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    v0, v1, v2 = v0 / nv, v1 / nv, v2 / nv
    w0, w1, w2 = target[0], target[1], target[2]
    x0 = v1 * w2 - v2 * w1
    x1 = v2 * w0 - v0 * w2
    x2 = v0 * w1 - v1 * w0
    raw = math.atan2(x0 * b0 + x1 * b1 + x2 * b2, v0 * w0 + v1 * w1 + v2 * w2)
    return raw + TWO_PI * np.rint((previous - raw) / TWO_PI)


def clamp_angle(q: np.ndarray, d1_source: np.ndarray, t_source: np.ndarray,
                target: np.ndarray, previous: float) -> float:
    """Compiled theta^0 of the rigid rotating clamp (see `_clamp_angle`)."""
    return float(_clamp_angle(q, d1_source, t_source, target, float(previous)))


def kinematics(x: np.ndarray, theta: np.ndarray, d1_source: np.ndarray,
               t_source: np.ndarray, ref_twist_source: np.ndarray):
    """Same contract as frames.kinematics (returns a frames.Kinematics)."""
    from helix_cli.physics.rod.frames import Kinematics

    x = np.ascontiguousarray(x, dtype=float)
    theta = np.ascontiguousarray(theta, dtype=float)
    n = x.shape[0]
    e, t, d1, d2, m1, m2 = (np.empty((n - 1, 3)) for _ in range(6))
    length = np.empty(n - 1)
    kb = np.empty((n - 2, 3))
    kappa = np.empty((n - 2, 2))
    rt = np.empty(n - 2)
    twist = np.empty(n - 2)
    _kinematics(x, theta, np.ascontiguousarray(d1_source), np.ascontiguousarray(t_source),
                np.ascontiguousarray(ref_twist_source), e, length, t, d1, d2, m1, m2, kb,
                kappa, rt, twist)
    return Kinematics(x=x, theta=theta, e=e, length=length, t=t, t_source=t_source, d1=d1,
                      d2=d2, m1=m1, m2=m2, kb=kb, kappa=kappa, ref_twist=rt, twist=twist)


# --- elastic energy, gradient, Hessian --------------------------------------------------------

@njit(cache=True, error_model="numpy")
def _elastic(length, t, t_src, m1, m2, kb, kappa, twist, length_rest, kappa_rest, twist_rest,
             EA, stiff_b, stiff_t, band_pos, with_hessian, g, hv):
    """E_s + E_b + E_t (Eqs. 5a-c); gradient into g (ndof,, zeroed here) including the
    reference-frame spin term (energy.add_spin_term); if with_hessian, Hessian values
    accumulated into hv (nnz,, zeroed here) at band_pos[row, col - row + 11]."""
    ne = length.shape[0]
    g[:] = 0.0
    if with_hessian:
        hv[:] = 0.0
    energy_s = 0.0
    energy_b = 0.0
    energy_t = 0.0
    K = np.empty((3, 3))
    # stretching (stretching.py), stencil (x^j, x^{j+1})
    for j in range(ne):
        lr = length_rest[j]
        ln = length[j]
        eps = ln / lr - 1.0                                         # Eq. 1
        energy_s += eps * eps * lr
        ge = EA * eps
        for a in range(3):
            v = ge * t[j, a]
            g[4 * j + a] -= v
            g[4 * j + 4 + a] += v
        if with_hessian:
            c1 = EA / lr
            c2 = EA * eps / ln
            for a in range(3):
                for b in range(3):
                    tt = t[j, a] * t[j, b]
                    K[a, b] = c1 * tt + c2 * ((1.0 if a == b else 0.0) - tt)
            for a in range(3):
                ra = 4 * j + a
                rb = 4 * j + 4 + a
                for b in range(3):
                    ca = 4 * j + b
                    cb = 4 * j + 4 + b
                    kv = K[a, b]
                    hv[band_pos[ra, ca - ra + 11]] += kv
                    hv[band_pos[rb, cb - rb + 11]] += kv
                    hv[band_pos[ra, cb - ra + 11]] -= kv
                    hv[band_pos[rb, ca - rb + 11]] -= kv
    # bending + twisting in reduced coordinates (bending.py, twisting.py)
    gk = np.empty((2, 8))
    hk = np.empty((2, 8, 8))
    gm = np.empty(8)
    hm = np.empty((8, 8))
    gr = np.empty(8)
    hr = np.empty((8, 8))
    te = np.empty(3)
    tf = np.empty(3)
    kbv = np.empty(3)
    tt = np.empty(3)
    tdP = np.empty(3)
    Pe = np.empty(3)
    Pf = np.empty(3)
    Qe = np.empty(3)
    Qf = np.empty(3)
    tf_tdP = np.empty(3)
    te_tdP = np.empty(3)
    for i in range(ne - 1):
        for a in range(3):
            te[a] = t[i, a]
            tf[a] = t[i + 1, a]
            kbv[a] = kb[i, a]
        lne = length[i]
        lnf = length[i + 1]
        chi = 1.0 + te[0] * tf[0] + te[1] * tf[1] + te[2] * tf[2]
        ic = 1.0 / chi
        for a in range(3):
            tt[a] = (te[a] + tf[a]) * ic
        ie = 1.0 / lne
        jf = 1.0 / lnf
        e2 = ie * ie
        f2 = jf * jf
        efn = ie * jf
        for c in range(2):
            # (P, Q) = (m2, m1) for kappa1, (-m1, m2) for kappa2
            for a in range(3):
                if c == 0:
                    Pe[a] = m2[i, a]
                    Pf[a] = m2[i + 1, a]
                    Qe[a] = m1[i, a]
                    Qf[a] = m1[i + 1, a]
                else:
                    Pe[a] = -m1[i, a]
                    Pf[a] = -m1[i + 1, a]
                    Qe[a] = m2[i, a]
                    Qf[a] = m2[i + 1, a]
                tdP[a] = (Pe[a] + Pf[a]) * ic
            k = kappa[i, c]
            tf_tdP[0] = tf[1] * tdP[2] - tf[2] * tdP[1]
            tf_tdP[1] = tf[2] * tdP[0] - tf[0] * tdP[2]
            tf_tdP[2] = tf[0] * tdP[1] - tf[1] * tdP[0]
            te_tdP[0] = te[1] * tdP[2] - te[2] * tdP[1]
            te_tdP[1] = te[2] * tdP[0] - te[0] * tdP[2]
            te_tdP[2] = te[0] * tdP[1] - te[1] * tdP[0]
            kbQe = kbv[0] * Qe[0] + kbv[1] * Qe[1] + kbv[2] * Qe[2]
            kbQf = kbv[0] * Qf[0] + kbv[1] * Qf[1] + kbv[2] * Qf[2]
            for a in range(3):
                gk[c, a] = (-k * tt[a] + tf_tdP[a]) * ie
                gk[c, 3 + a] = (-k * tt[a] - te_tdP[a]) * jf
            gk[c, 6] = -0.5 * kbQe
            gk[c, 7] = -0.5 * kbQf
            if with_hessian:
                for a in range(3):
                    for b in range(3):
                        d = 1.0 if a == b else 0.0
                        ttt = tt[a] * tt[b]
                        hk[c, a, b] = (e2 * (2.0 * k * ttt - tf_tdP[a] * tt[b] - tt[a] * tf_tdP[b])
                                       - k * (ic * e2 * (d - te[a] * te[b]))
                                       + (0.25 * e2) * (kbv[a] * Pe[b] + Pe[a] * kbv[b]))
                        hk[c, 3 + a, 3 + b] = (f2 * (2.0 * k * ttt + te_tdP[a] * tt[b]
                                                     + tt[a] * te_tdP[b])
                                               - k * (ic * f2 * (d - tf[a] * tf[b]))
                                               + (0.25 * f2) * (kbv[a] * Pf[b] + Pf[a] * kbv[b]))
                        hk[c, a, 3 + b] = (-k * (ic * efn * (d + te[a] * tf[b]))
                                           + efn * (2.0 * k * ttt - tf_tdP[a] * tt[b]
                                                    + tt[a] * te_tdP[b]))
                # - cross_matrix(tdP) in the e-f block
                hk[c, 0, 4] -= efn * (-tdP[2])
                hk[c, 0, 5] -= efn * tdP[1]
                hk[c, 1, 3] -= efn * tdP[2]
                hk[c, 1, 5] -= efn * (-tdP[0])
                hk[c, 2, 3] -= efn * (-tdP[1])
                hk[c, 2, 4] -= efn * tdP[0]
                for a in range(3):
                    for b in range(3):
                        hk[c, 3 + b, a] = hk[c, a, 3 + b]
                hk[c, 6, 6] = -0.5 * (kbv[0] * Pe[0] + kbv[1] * Pe[1] + kbv[2] * Pe[2])
                hk[c, 7, 7] = -0.5 * (kbv[0] * Pf[0] + kbv[1] * Pf[1] + kbv[2] * Pf[2])
                hk[c, 6, 7] = 0.0
                hk[c, 7, 6] = 0.0
                tfQe0 = tf[1] * Qe[2] - tf[2] * Qe[1]
                tfQe1 = tf[2] * Qe[0] - tf[0] * Qe[2]
                tfQe2 = tf[0] * Qe[1] - tf[1] * Qe[0]
                tfQf0 = tf[1] * Qf[2] - tf[2] * Qf[1]
                tfQf1 = tf[2] * Qf[0] - tf[0] * Qf[2]
                tfQf2 = tf[0] * Qf[1] - tf[1] * Qf[0]
                teQe0 = te[1] * Qe[2] - te[2] * Qe[1]
                teQe1 = te[2] * Qe[0] - te[0] * Qe[2]
                teQe2 = te[0] * Qe[1] - te[1] * Qe[0]
                teQf0 = te[1] * Qf[2] - te[2] * Qf[1]
                teQf1 = te[2] * Qf[0] - te[0] * Qf[2]
                teQf2 = te[0] * Qf[1] - te[1] * Qf[0]
                for a in range(3):
                    ht = 0.5 * tt[a]
                    if a == 0:
                        x_tfQe, x_tfQf, x_teQe, x_teQf = tfQe0, tfQf0, teQe0, teQf0
                    elif a == 1:
                        x_tfQe, x_tfQf, x_teQe, x_teQf = tfQe1, tfQf1, teQe1, teQf1
                    else:
                        x_tfQe, x_tfQf, x_teQe, x_teQf = tfQe2, tfQf2, teQe2, teQf2
                    v = (kbQe * ht - x_tfQe * ic) * ie                 # d2k / de dtheta_e
                    hk[c, a, 6] = v
                    hk[c, 6, a] = v
                    v = (kbQf * ht - x_tfQf * ic) * ie                 # d2k / de dtheta_f
                    hk[c, a, 7] = v
                    hk[c, 7, a] = v
                    v = (kbQe * ht + x_teQe * ic) * jf
                    hk[c, 3 + a, 6] = v
                    hk[c, 6, 3 + a] = v
                    v = (kbQf * ht + x_teQf * ic) * jf
                    hk[c, 3 + a, 7] = v
                    hk[c, 7, 3 + a] = v
        # twist (twisting.py)
        for a in range(3):
            gm[a] = kbv[a] * (0.5 * ie)
            gm[3 + a] = kbv[a] * (0.5 * jf)
        gm[6] = -1.0
        gm[7] = 1.0
        sb = stiff_b[i]
        st = stiff_t[i]
        dk0 = kappa[i, 0] - kappa_rest[i, 0]
        dk1 = kappa[i, 1] - kappa_rest[i, 1]
        dm = twist[i] - twist_rest[i]
        energy_b += sb * (dk0 * dk0 + dk1 * dk1)
        energy_t += st * dm * dm
        for r in range(8):
            gr[r] = sb * (dk0 * gk[0, r] + dk1 * gk[1, r]) + (st * dm) * gm[r]
        if with_hessian:
            for r in range(8):
                for s in range(8):
                    hm[r, s] = 0.0
            for a in range(3):
                aa = te[a] + tt[a]
                bb = tf[a] + tt[a]
                for b in range(3):
                    hm[a, b] = -(kbv[a] * (te[b] + tt[b]) + aa * kbv[b]) * (0.25 * e2)
                    hm[3 + a, 3 + b] = -(kbv[a] * (tf[b] + tt[b]) + bb * kbv[b]) * (0.25 * f2)
                    hm[a, 3 + b] = -kbv[a] * tt[b] * (0.5 * efn)
            q2 = (2.0 * ic) * (0.5 * efn)                             # (2/chi) [t_e]_x / (2|e||f|)
            hm[0, 4] += q2 * (-te[2])
            hm[0, 5] += q2 * te[1]
            hm[1, 3] += q2 * te[2]
            hm[1, 5] += q2 * (-te[0])
            hm[2, 3] += q2 * (-te[1])
            hm[2, 4] += q2 * te[0]
            for a in range(3):
                for b in range(3):
                    hm[3 + b, a] = hm[a, 3 + b]
            for r in range(8):
                for s in range(8):
                    hr[r, s] = (sb * (gk[0, r] * gk[0, s] + gk[1, r] * gk[1, s]
                                      + dk0 * hk[0, r, s] + dk1 * hk[1, r, s])
                                + st * (gm[r] * gm[s] + dm * hm[r, s]))
        # map reduced -> stencil (energy.REDUCED_TO_STENCIL) and scatter
        base = 4 * i
        for a in range(11):
            ia0 = _MAP_IDX[a, 0]
            ia1 = _MAP_IDX[a, 1]
            sa0 = _MAP_SGN[a, 0]
            sa1 = _MAP_SGN[a, 1]
            g[base + a] += sa0 * gr[ia0] + sa1 * gr[ia1]
            if with_hessian:
                row = base + a
                for b in range(11):
                    ib0 = _MAP_IDX[b, 0]
                    ib1 = _MAP_IDX[b, 1]
                    sb0 = _MAP_SGN[b, 0]
                    sb1 = _MAP_SGN[b, 1]
                    v = (sa0 * (sb0 * hr[ia0, ib0] + sb1 * hr[ia0, ib1])
                         + sa1 * (sb0 * hr[ia1, ib0] + sb1 * hr[ia1, ib1]))
                    hv[band_pos[row, b - a + 11]] += v
    # reference-frame spin term (energy.add_spin_term; zero when frames are adapted at q)
    for j in range(ne):
        a0, a1, a2 = t_src[j, 0], t_src[j, 1], t_src[j, 2]
        b0, b1, b2 = t[j, 0], t[j, 1], t[j, 2]
        c0 = a1 * b2 - a2 * b1
        c1 = a2 * b0 - a0 * b2
        c2 = a0 * b1 - a1 * b0
        if c0 == 0.0 and c1 == 0.0 and c2 == 0.0:
            continue
        f = -g[4 * j + 3] / ((1.0 + (a0 * b0 + a1 * b1 + a2 * b2)) * length[j])
        g[4 * j + 4] += f * c0
        g[4 * j + 5] += f * c1
        g[4 * j + 6] += f * c2
        g[4 * j] -= f * c0
        g[4 * j + 1] -= f * c1
        g[4 * j + 2] -= f * c2
    return 0.5 * EA * energy_s + 0.5 * energy_b + 0.5 * energy_t


def band_positions(assembler) -> np.ndarray:
    """(ndof, 23) int64: position in the CSR data of entry (row, row + k - 11), -1 if absent
    (every stencil spans at most 11 consecutive DOFs)."""
    pos = -np.ones((assembler.ndof, 23), dtype=np.int64)
    off = assembler.cols - assembler.rows + 11
    if np.any((off < 0) | (off > 22)):
        raise ValueError("pattern wider than the 11-DOF stencils")
    pos[assembler.rows, off] = np.arange(assembler.nnz)
    return pos


class ElasticKernel:
    """The compiled elastic terms of one DiscreteRod (constants bound once)."""

    def __init__(self, rod):
        self.ndof = rod.ndof
        self.nnz = rod.assembler.nnz
        self.band_pos = band_positions(rod.assembler)
        self.length_rest = np.ascontiguousarray(rod.edge_length_rest, dtype=float)
        self.kappa_rest = np.ascontiguousarray(rod.kappa_rest, dtype=float)
        self.twist_rest = np.ascontiguousarray(rod.twist_rest, dtype=float)
        self.EA = float(rod.EA)
        self.stiff_b = np.ascontiguousarray(rod.EI / rod.voronoi_length, dtype=float)
        self.stiff_t = np.ascontiguousarray(rod.GJ / rod.voronoi_length, dtype=float)
        self._dummy = np.empty(1)

    def __call__(self, kin, hessian: bool):
        """(energy [J], gradient (ndof,), Hessian values (nnz,) or None) at `kin`."""
        g = np.empty(self.ndof)
        hv = np.empty(self.nnz) if hessian else self._dummy
        energy = _elastic(kin.length, kin.t, np.ascontiguousarray(kin.t_source), kin.m1,
                          kin.m2, kin.kb, kin.kappa, kin.twist, self.length_rest,
                          self.kappa_rest, self.twist_rest, self.EA, self.stiff_b,
                          self.stiff_t, self.band_pos, hessian, g, hv)
        return energy, g, (hv if hessian else None)
