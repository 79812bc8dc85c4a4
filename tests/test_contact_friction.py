"""Wall friction (physics/contact/friction.py): finite-difference checks of the friction force
(= -dD/dx of its dissipation potential) and of its Jacobian in the stick (y < eps) and slip
regimes, and closed forms for a straight rod resting on the wall under gravity with RFT drag,
pushed sideways by a uniform load F per node:
  * F < mu_f lambda: it sticks, drifting at the speed v that solves
    F = mu_f lambda f1(v / eps_v) + zeta_perp l v (below the mollifier speed eps_v);
  * F > mu_f lambda: it slides at v = (F - mu_f lambda) / (zeta_perp l) (friction + drag).
"""

import numpy as np
import pytest

from helix_cli.integrator import ImplicitEuler
from helix_cli.physics.contact.barrier import Barrier
from helix_cli.physics.contact.friction import WallFriction
from helix_cli.physics.contact.wall import WallContact
from helix_cli.physics.fluid.coupling import HydrodynamicDrag, RFTModel
from helix_cli.physics.fluid.wall import PlaneWall
from helix_cli.physics.params import NumericsParams, RodParams
from helix_cli.physics.rod.geometry import straight_nodes
from helix_cli.physics.rod.gravity import Gravity
from helix_cli.physics.rod.loads import NodalLoad
from helix_cli.physics.rod.rod import DiscreteRod

R0 = 1.58e-3
WALL = PlaneWall.from_point_normal((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))


def _friction_at_rest(n=12, mu_f=0.4, eps_v=1e-4, dt=1e-2):
    """A WallFriction whose nodes all carry normal forces, with x_k the given rest."""
    x = np.column_stack([np.linspace(0, 0.02, n), np.zeros(n), np.full(n, 1.1 * R0)])
    bar = Barrier(0.5 * R0, 0.01 * R0)
    wc = WallContact(WALL, R0, np.full(n, 0.02 / n), bar, bar.stiffness(0.05, 0.1 * R0))
    fr = WallFriction(wc, mu_f, eps_v)
    fr.begin_step(x, None, 0.0, dt)
    return fr, x


@pytest.mark.parametrize("scale", [0.3, 3.0])      # slip below / above eps = eps_v dt
def test_friction_force_and_jacobian_by_finite_differences(scale):
    fr, xk = _friction_at_rest()
    eps = fr._eps
    rng = np.random.default_rng(11)
    x = xk + rng.normal(size=xk.shape) * scale * eps
    x[0, :2] = xk[0, :2]                               # one node exactly at rest (y = 0)
    F = fr.force(x)
    assert np.all(F[:, 2] == 0.0), "friction must be tangential"
    mag = np.linalg.norm(F, axis=1)
    bound = fr._lam
    assert np.all(mag <= bound * (1 + 1e-12)), "friction above mu_f lambda (Coulomb's cone)"
    J = fr.jacobian(x).toarray()
    h = 1e-4 * eps
    for i in range(1, x.shape[0]):
        for k in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, k] += h
            xm[i, k] -= h
            fd = -(fr.potential(xp) - fr.potential(xm)) / (2 * h)
            assert F[i, k] == pytest.approx(fd, rel=1e-6, abs=1e-9 * bound.max()), \
                f"force on node {i}[{k}]: {F[i, k]:.8e} vs -dD/dx {fd:.8e}"
            col = ((fr.force(xp) - fr.force(xm)) / (2 * h)).ravel()
            err = np.abs(J[:, 3 * i + k] - col).max()
            assert err <= 1e-6 * np.abs(J).max(), \
                f"Jacobian column {3 * i + k}: error {err:.3e} of {np.abs(J).max():.3e}"
    # y = 0: the stick stiffness 2 mu_f lambda / eps on the tangent plane, nothing normal
    assert J[0, 0] == pytest.approx(-2.0 * bound[0] / eps, rel=1e-12)
    assert J[2, 2] == 0.0


def _rod_on_wall(mu_f, eps_v, push_ratio, n=16, dt=2e-3, steps=600):
    """A straight rod along x settled on the wall z = 0, then pushed along y by
    push_ratio * mu_f * lambda_i per node; returns (mean y-velocity of the last 100 steps,
    closed-form velocity, eps_v)."""
    L = 0.03
    p = RodParams(young_modulus=1.255e6, shear_modulus=1.255e6 / 3, density=1273.0,
                  cross_section_radius=R0, axial_length=L, pitch=0.02, helix_radius=0.005)
    rho_m, mu, g = 1000.0, 1.0, 9.81
    rod = DiscreteRod(straight_nodes(L, n, origin=(0.0, 0.0, 1.1 * R0)), p)
    w = (p.density - rho_m) * p.area * g                                  # net weight [N/m]
    bar = Barrier(0.5 * R0, 0.01 * R0)
    contact = WallContact(WALL, R0, rod.node_length, bar, bar.stiffness(w, 0.1 * R0))
    model = RFTModel(mu, R0, p.pitch, p.helix_radius)
    loads = [Gravity(rod, rho_m, g, direction=(0.0, 0.0, -1.0)),
             HydrodynamicDrag(model, n_nodes=n), contact]
    st = ImplicitEuler(rod, [], loads, NumericsParams(), dt_nominal=dt)
    t = 0.0
    for _ in range(400):                              # settle on the barrier
        st.step(t, dt)
        t += dt
    lam = w * rod.node_length                         # the normal force of each node at rest
    assert np.allclose(contact.normal_forces(rod.positions()), lam, rtol=1e-6)
    push = NodalLoad(n, np.arange(n), np.zeros(3))
    push._force[:, 1] = push_ratio * mu_f * lam
    st.forces = loads + [WallFriction(contact, mu_f, eps_v), push]
    ys = []
    for _ in range(steps):
        st.step(t, dt)
        t += dt
        ys.append(rod.positions()[:, 1].copy())
    v = (ys[-1] - ys[-101]) / (100 * dt)              # (N,) [m/s]
    zeta_perp = model.coefficients[1]
    F, ml, c = push_ratio * mu_f * lam, mu_f * lam, zeta_perp * rod.node_length
    if push_ratio < 1:                                # stick: mu_f lam f1(r) + c eps_v r = F
        b = 2.0 * ml + c * eps_v
        v_exact = eps_v * (b - np.sqrt(b * b - 4.0 * ml * F)) / (2.0 * ml)
    else:                                             # slide: mu_f lam + c v = F
        v_exact = (F - ml) / c
    return v, v_exact, eps_v, contact.gaps(rod.positions())


def test_rod_pushed_below_the_friction_limit_sticks():
    v, v_exact, eps_v, gaps = _rod_on_wall(mu_f=0.5, eps_v=1e-5, push_ratio=0.6)
    print(f"stick: drift {v.mean():.4e} m/s, closed form {v_exact.mean():.4e} m/s, "
          f"eps_v {eps_v:.1e} m/s")
    assert np.all(np.abs(v) < eps_v), f"drift {np.abs(v).max():.3e} m/s above eps_v {eps_v:.1e}"
    assert np.allclose(v, v_exact, rtol=1e-3), \
        f"drift {v.mean():.6e} m/s vs closed form {v_exact.mean():.6e} m/s"
    assert np.all((gaps > 0) & (gaps < 0.5 * R0)), "the rod must stay on the barrier"


def test_rod_pushed_above_the_friction_limit_slides_at_the_drag_balance():
    v, v_exact, eps_v, gaps = _rod_on_wall(mu_f=0.5, eps_v=1e-5, push_ratio=2.0)
    print(f"slide: {v.mean():.6e} m/s, closed form (F - mu_f N) / (zeta_perp l) "
          f"{v_exact.mean():.6e} m/s")
    assert np.all(v > 10 * eps_v), "the rod must slide"
    assert np.allclose(v, v_exact, rtol=1e-4), \
        f"sliding speed {v.mean():.8e} m/s vs (F - mu_f N) / (zeta_perp l) {v_exact.mean():.8e}"
    assert np.all((gaps > 0) & (gaps < 0.5 * R0)), "the rod must stay on the barrier"


def test_no_friction_without_contact_at_the_step_start():
    fr, x = _friction_at_rest()
    fr.begin_step(x + [0.0, 0.0, R0], None, 0.0, 1e-2)   # every node beyond d_hat
    assert fr.jacobian(x) is None and not fr.force(x).any()
