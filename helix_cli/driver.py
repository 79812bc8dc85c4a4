"""Run one simulation: SimulationSpec -> rod -> omega = 0 equilibrium -> rotating clamp.

Stages (all SI):
 1. rod: the rest helix of spec.rod, its axis (along x) at distance D = spec.wall.distance from
    the wall plane along its normal (through the origin if there is no wall), the paper's
    configuration turned about x so that its +z is the wall normal (WallParams.frame);
    N = spec.numerics.n_nodes or the paper's rule (geometry.paper_node_count);
 2. static equilibrium at omega = 0 under weight minus buoyancy with the clamp at phase 0:
    its suspended height is h0 and its shape the initial condition;
 3. implicit Euler with the rotating clamp (Sec. II D) until spec.duration, sink.should_stop()
    or h_bar <= spec.stop_when_h_bar_below; with the contact model off
    (numerics.wall_contact False) also at wall contact (a node closer than r0 to the wall:
    stopped = 'wall_contact'), with it on the wall pushes back (physics/contact/) and the run
    goes on; a Sample at t = 0 and then every spec.sample_every (every step if 0), a Snapshot
    at t = 0 and every spec.snapshot_every (with the contact force on each node when a contact
    model is on).

`build_loads` returns the loads of the dynamic stage (weight minus buoyancy, and the
hydrodynamic drag as a FluidLoad whose `last_force` gives F_p, F_r and the snapshots' fluid
force and whose `last_error` (Eq. S5) becomes Sample.inversion_error), `choose_dt` the time
step, and `simulate(spec, sink)` runs it all (the default Solver of helix_cli.simulation).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from helix_cli import measurements as meas
from helix_cli.integrator import ImplicitEuler, StaticSolver
from helix_cli.physics.contact.barrier import Barrier
from helix_cli.physics.contact.friction import WallFriction
from helix_cli.physics.contact.self import SelfContact
from helix_cli.physics.contact.wall import WallContact
from helix_cli.physics.fluid.coupling import HydrodynamicDrag, auto_dt, make_model
from helix_cli.physics.fluid.spin import SpinDrag
from helix_cli.physics.fluid.wall import PlaneWall
from helix_cli.physics.forces import ExternalForce, FluidLoad
from helix_cli.physics.rod.boundary import RotatingClamp
from helix_cli.physics.rod.geometry import helix_nodes
from helix_cli.physics.rod.gravity import Gravity
from helix_cli.physics.rod.rod import DiscreteRod
from helix_cli.simulation import (Sample, SimulationResult, SimulationSink, SimulationSpec,
                                  Snapshot)



def axis_point(spec: SimulationSpec) -> np.ndarray:
    """(3,) [m]: a point of the helix axis, where the clamp sits: wall.point + D normal, or
    the origin without a wall."""
    return np.zeros(3) if spec.wall is None else spec.wall.axis_point


def build_rod(spec: SimulationSpec) -> DiscreteRod:
    """The rest helix placed as the module doc says (stage 1)."""
    local = helix_nodes(spec.rod, 0.0, spec.numerics.n_nodes)     # axis through the origin
    if spec.wall is not None:
        local = local @ spec.wall.frame() + spec.wall.axis_point
    return DiscreteRod(local, spec.rod)


def build_static_forces(spec: SimulationSpec, rod: DiscreteRod) -> list[ExternalForce]:
    """Loads of the omega = 0 equilibrium: weight minus buoyancy, and the contact barriers
    (exactly zero unless the rest helix starts within the contact distance)."""
    return [Gravity(rod, spec.fluid.density, spec.fluid.gravity)] + [
        c for c in build_contacts(spec, rod) if c is not None]


@dataclass(frozen=True)
class Loads:
    """The loads of the dynamic stage: weight minus buoyancy, the fluid drag, the spin
    drag on the angles when numerics.rotational_drag is on (a DofLoad), and the contact
    barriers (build_contacts; None when off or without a wall)."""

    gravity: Gravity
    fluid: FluidLoad
    spin: SpinDrag | None = None
    wall_contact: WallContact | None = None
    self_contact: SelfContact | None = None
    wall_friction: WallFriction | None = None

    @property
    def all(self) -> list[ExternalForce]:
        return [self.gravity, self.fluid] + [c for c in (self.wall_contact, self.self_contact,
                                                         self.wall_friction) if c is not None]


def contact_reference_load(spec: SimulationSpec) -> float:
    """w_ref [N/m]: the larger of the rod's net weight per unit length |rho_r - rho_m| A g and
    the Stokes drag per unit length 4 pi mu omega_max R of a rod moving at the helix's rim
    speed (docs/model.md, Contact)."""
    rod, fl = spec.rod, spec.fluid
    weight = abs(rod.density - fl.density) * rod.area * fl.gravity
    drag = 4.0 * math.pi * fl.viscosity * max_omega(spec) * rod.helix_radius
    return max(weight, drag)


def build_contacts(spec: SimulationSpec, rod: DiscreteRod):
    """(WallContact | None, SelfContact | None) of spec.numerics: barrier d_hat, d_min from
    the ratios to r0; the wall's stiffness per unit length carries w_ref
    (contact_reference_load) at the gap d_ref, a pair of edges carries w_ref times the rod's
    contour length at d_ref."""
    num, r0 = spec.numerics, spec.rod.cross_section_radius
    barrier = Barrier(num.contact_distance_ratio * r0, num.contact_min_gap_ratio * r0)
    d_ref = num.contact_rest_gap_ratio * r0
    w_ref = contact_reference_load(spec)
    wall = None
    if spec.wall is not None and num.wall_contact:
        wall = WallContact(PlaneWall.from_params(spec.wall), r0, rod.node_length, barrier,
                           barrier.stiffness(w_ref, d_ref))
    own = None
    if num.self_contact:
        le = np.linalg.norm(np.diff(rod.x_rest, axis=0), axis=1)
        own = SelfContact(r0, le, barrier,
                          barrier.stiffness(w_ref * spec.rod.contour_length, d_ref))
    return wall, own


def build_loads(spec: SimulationSpec, rod: DiscreteRod) -> Loads:
    """Weight minus buoyancy and the fluid drag (LSBT or RFT of spec.numerics.hydrodynamics,
    with Blake's images when there is a wall)."""
    model = make_model(spec.rod, spec.fluid, spec.wall, spec.numerics)
    drag = HydrodynamicDrag(model, coupling=spec.numerics.coupling, n_nodes=rod.n_nodes)
    spin = (SpinDrag(rod, spec.fluid.viscosity, spec.numerics.coupling)
            if spec.numerics.rotational_drag else None)
    wall, own = build_contacts(spec, rod)
    return Loads(Gravity(rod, spec.fluid.density, spec.fluid.gravity), drag, spin, wall, own,
                 build_friction(spec, wall))


def build_friction(spec: SimulationSpec, wall: WallContact | None) -> WallFriction | None:
    """The wall's Coulomb friction (numerics.wall_friction = mu_f > 0 and wall contact on),
    mollified below eps_v = friction_velocity_ratio * w_ref / (4 pi mu) [m/s]: the speed at
    which the Stokes drag per unit length equals the contact's reference load."""
    num = spec.numerics
    if wall is None or num.wall_friction <= 0.0:
        return None
    v_ref = contact_reference_load(spec) / (4.0 * math.pi * spec.fluid.viscosity)
    return WallFriction(wall, num.wall_friction, num.friction_velocity_ratio * v_ref)


def max_omega(spec: SimulationSpec) -> float:
    """Largest |omega| over [0, duration] (omega(t) is monotone between its end values)."""
    return max(abs(spec.omega.omega(0.0)), abs(spec.omega.omega(spec.duration)))


def choose_dt(spec: SimulationSpec, rod: DiscreteRod) -> float:
    """spec.numerics.dt, or for `dt: auto` the rule of the coupling scheme
    (helix_cli.physics.fluid.coupling.auto_dt), reduced so that sample_every is a whole
    number of steps."""
    if spec.numerics.dt is not None:
        return float(spec.numerics.dt)
    dt = auto_dt(spec.rod, spec.fluid, max_omega(spec), spec.numerics.coupling, rod.n_nodes)
    if spec.sample_every > 0.0:          # land exactly on the sample times
        dt = spec.sample_every / math.ceil(spec.sample_every / dt - 1e-9)
    return dt


_ALLOCATOR_TUNED = False


def tune_allocator() -> bool:
    """Keep freed heap memory in the process (glibc only; once per process; returns whether
    it is in effect).  A step allocates and frees the same ~0.1-4 MB NumPy temporaries thousands
    of times; glibc's defaults hand them back to the OS (mmap above a dynamic threshold, heap
    trimming above 2x that) so each is page-faulted in again, which doubles the cost of the
    geometry-matrix assembly (benchmarks/bench.py, docs/performance.md).  Equivalent to
    MALLOC_MMAP_THRESHOLD_=32MiB MALLOC_TRIM_THRESHOLD_=128MiB MALLOC_TOP_PAD_=64MiB; the price
    is that up to ~128 MiB of freed memory stays mapped.

    Opt-in (HELIX_MALLOPT=1; `run_simulation` calls it): with it, the last bits of a long run
    in a process that ran other work before can differ (relative 1e-13) from the same run in a
    fresh process (tests/test_runner_e2e.py saw it), so the serial-equals-workers guarantee
    would only hold to round-off.  The hot paths keep their large temporaries in per-thread
    workspaces instead (lsbt.geometry_matrix), which recovers most of the gain."""
    global _ALLOCATOR_TUNED
    if _ALLOCATOR_TUNED or os.environ.get("HELIX_MALLOPT", "0") in ("", "0"):
        return _ALLOCATOR_TUNED
    _ALLOCATOR_TUNED = True
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    m_trim_threshold, m_top_pad, m_mmap_threshold = -1, -2, -3
    ok = mallopt(m_mmap_threshold, 32 * 2**20)
    ok &= mallopt(m_trim_threshold, 128 * 2**20)
    ok &= mallopt(m_top_pad, 64 * 2**20)
    return bool(ok)


def simulate(spec: SimulationSpec, sink: SimulationSink) -> SimulationResult:
    """Run one simulation, streaming observables into `sink` (a helix_cli.simulation.Solver)."""
    tune_allocator()
    with threadpool_limits(1):
        return _run(spec, sink)


@dataclass
class Prepared:
    """A run's objects at t = 0: the rod at its omega = 0 equilibrium under the static
    loads (`static`, the solver that found it), the clamp, the dynamic loads and the implicit
    stepper with time step dt [s]."""

    rod: DiscreteRod
    clamp: RotatingClamp
    static: StaticSolver
    loads: Loads
    dt: float
    stepper: ImplicitEuler


def prepare(spec: SimulationSpec, dt: float | None = None) -> Prepared:
    """Build the rod, clamp and loads of `spec`, solve the omega = 0 equilibrium and make the
    stepper (dt [s]: choose_dt(spec, rod) when None). What simulate runs; also the entry point
    of benchmarks and of the stability analysis."""
    num = spec.numerics
    rod = build_rod(spec)
    clamp = RotatingClamp(rod, spec.omega, axis_point=axis_point(spec),
                          clamp_frame=num.clamp_frame, q0=rod.q_rest)
    static = StaticSolver(rod, [clamp], build_static_forces(spec, rod), num)
    static.solve(t=0.0, load_steps=1)
    if dt is None:
        dt = choose_dt(spec, rod)
    loads = build_loads(spec, rod)
    stepper = ImplicitEuler(rod, [clamp], loads.all, num, dt_nominal=dt,
                            dof_loads=[loads.spin] if loads.spin is not None else [])
    return Prepared(rod, clamp, static, loads, dt, stepper)


def _run(spec: SimulationSpec, sink: SimulationSink) -> SimulationResult:
    run = prepare(spec)
    rod, loads, dt, stepper = run.rod, run.loads, run.dt, run.stepper
    axis = axis_point(spec)
    h0 = meas.suspended_height(rod.positions())
    fluid = loads.fluid
    residual = run.static.last_residual

    def observe(step: int, t: float):
        x = rod.positions()
        s = meas.strains(rod)
        f_fluid, err = fluid.last_force, float(fluid.last_error)
        h = meas.suspended_height(x)
        stretch, bend, twist = s.means
        extra = {}
        if loads.wall_contact is not None:
            extra["wall_gap"] = float(np.min(loads.wall_contact.gaps(x)))
            extra["contact_force"] = float(np.sum(loads.wall_contact.normal_forces(x)))
        if loads.self_contact is not None:
            extra["self_gap"] = loads.self_contact.min_gap(x)
            extra["self_contact_force"] = float(np.sum(loads.self_contact.pair_forces(x)[1]))
        sample = Sample(step=step, t=t, omega=spec.omega.omega(t), h=h, h_bar=h / h0,
                        f_p=meas.propulsive_force(f_fluid),
                        torque=meas.motor_torque(rod, residual, rod.q, axis),
                        stretch_strain=stretch, bend_strain=bend, twist_strain=twist,
                        inversion_error=err,
                        f_r=meas.radial_force(f_fluid, x, axis), **extra)
        sink.sample(sample)
        return sample, s, f_fluid

    contacts = [c for c in (loads.wall_contact, loads.self_contact) if c is not None]

    def snapshot(step: int, t: float, s, f_fluid) -> None:
        x = rod.positions()
        f_contact = sum(c.force(x) for c in contacts) if contacts else None
        sink.snapshot(Snapshot(step=step, t=t, positions=x.copy(),
                               theta=rod.theta().copy(), fluid_force=f_fluid.copy(),
                               stretch_strain=s.stretch, bend_strain=s.bend,
                               twist_strain=s.twist, contact_force=f_contact))

    t, k = 0.0, 0
    sample, s, f_fluid = observe(0, 0.0)
    if spec.snapshot_every is not None:
        snapshot(0, 0.0, s, f_fluid)
    next_sample = spec.sample_every if spec.sample_every > 0 else 0.0
    next_snap = spec.snapshot_every
    eps_t = 1e-9 * dt
    stopped = "duration"
    threshold = spec.stop_when_h_bar_below
    # without the contact model (the paper has none either) the run ends cleanly as soon as
    # the rod's surface reaches the wall, i.e. some node is closer than r0 to the plane
    wall = (None if spec.wall is None or loads.wall_contact is not None
            else PlaneWall.from_params(spec.wall))
    r0 = spec.rod.cross_section_radius
    while t < spec.duration - eps_t:
        if sink.should_stop():
            stopped = "interrupted"
            break
        h = min(dt, spec.duration - t)
        stepper.step(t, h)
        residual = stepper.last_residual
        t, k = t + h, k + 1
        h_bar = meas.suspended_height(rod.positions()) / h0
        contact = wall is not None and float(np.min(wall.height(rod.positions()))) < r0
        hit = contact or (threshold is not None and h_bar <= threshold)
        want_sample = t >= next_sample - eps_t
        want_snap = next_snap is not None and t >= next_snap - eps_t
        if want_sample or want_snap or hit or t >= spec.duration - eps_t:
            if want_sample or hit or t >= spec.duration - eps_t:
                sample, s, f_fluid = observe(k, t)
            else:
                s, f_fluid = meas.strains(rod), fluid.last_force
            if want_snap:
                snapshot(k, t, s, f_fluid)
        while spec.sample_every > 0 and next_sample <= t + eps_t:
            next_sample += spec.sample_every
        while next_snap is not None and next_snap <= t + eps_t:
            next_snap += spec.snapshot_every
        if hit:
            stopped = "wall_contact" if contact else "h_bar_threshold"
            break
    return SimulationResult(n_steps=k, t_end=t, h0=h0, stopped=stopped,
                            n_nodes=rod.n_nodes, dt=dt)
