"""A small fake solver with the contract of helix_cli.driver.simulate (a helix_cli.simulation.Solver), for tests of the
experiment manager that must not depend on the real physics.

It is deterministic and emits realistic-looking observables (SI): h_bar relaxes from 1 to
~1.05; above a fake buckling threshold OMEGA_BAR_B it falls below 0.9 at
t_bar = C_TAU_BAR / (omega_bar - OMEGA_BAR_B) (the form of Eq. S6) and settles at 0.5.
F_p grows with omega_bar and with the wall (1 + 0.066 / D_bar). Runs with
omega_bar >= FAIL_ABOVE raise SimulationError; >= DIE_ABOVE, inside a worker process, the
process dies (os._exit). HELIX_FAKE_SLEEP (seconds per sample) or `Slow(sleep)`
slows it down for kill tests. It honours sample_every, snapshot_every, stop_when_h_bar_below and
sink.should_stop().
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from helix_cli.scales import Scales
from helix_cli.simulation import (SimulationError, SimulationResult, Sample, Snapshot)

OMEGA_BAR_B = 330.0
C_TAU_BAR = 2.0
FAIL_ABOVE = 5000.0
DIE_ABOVE = 7000.0  # in a pool worker process only: the process exits abruptly
STEPS_PER_SAMPLE = 10


def h_bar_of(t_bar: float, omega_bar: float) -> float:
    h = 1.0 + 0.05 * (1.0 - math.exp(-t_bar / 0.02))
    if omega_bar > OMEGA_BAR_B:
        tau = C_TAU_BAR / (omega_bar - OMEGA_BAR_B)
        # linear drop from 1.05 at 0.8 tau through 0.9 at tau, floor 0.5
        if t_bar > 0.8 * tau:
            h = max(0.5, h - 0.15 * (t_bar - 0.8 * tau) / (0.2 * tau))
    return h


class Slow:
    """The fake solver sleeping `sleep` seconds per sample (picklable, for workers that do
    not see this process's environment, e.g. a running Dask cluster)."""

    def __init__(self, sleep: float):
        self.sleep = sleep

    def __call__(self, spec, sink):
        return simulate(spec, sink, self.sleep)


def simulate(spec, sink, sleep: float | None = None):
    if sleep is None:
        sleep = float(os.environ.get("HELIX_FAKE_SLEEP", "0") or 0)
    rod = spec.rod
    sc = Scales(EI=rod.EI, axial_length=rod.axial_length, viscosity=spec.fluid.viscosity)
    if sc.omega_bar(spec.omega.omega_start) >= DIE_ABOVE:
        import multiprocessing
        if multiprocessing.parent_process() is not None:
            os._exit(3)
    if sc.omega_bar(spec.omega.omega_start) >= FAIL_ABOVE:
        raise SimulationError("fake solver: Newton did not converge at the smallest dt")
    n_nodes = spec.numerics.n_nodes or 20
    every = spec.sample_every or spec.duration / 100.0
    n = int(math.floor(spec.duration / every + 1e-9))
    snap_every = spec.snapshot_every
    next_snap = 0.0
    d_bar = None if spec.wall_distance is None else spec.wall_distance / rod.axial_length
    h0 = rod.axial_length * 0.98
    stopped, t = "duration", 0.0
    k = 0
    for k in range(n + 1):
        t = k * every
        w = spec.omega.omega(t)
        wb = sc.omega_bar(w)
        hb = h_bar_of(sc.t_bar(t), wb)
        f_p = sc.force * 1e-3 * wb * (1.0 - math.exp(-sc.t_bar(t) / 0.01)) * (
            1.0 if d_bar is None else 1.0 + 0.066 / d_bar)
        sink.sample(Sample(step=k * STEPS_PER_SAMPLE, t=t, omega=w, h=hb * h0, h_bar=hb,
                           f_p=f_p, torque=2.0 * f_p * rod.helix_radius,
                           stretch_strain=1e-4, bend_strain=0.03 * (1 - hb + 0.5),
                           twist_strain=0.02, inversion_error=1e-3, f_r=0.5 * f_p))
        if snap_every and t >= next_snap - 1e-12:
            s = np.linspace(0.0, 1.0, n_nodes)
            phase = spec.omega.phase(t)
            pos = np.stack([s * rod.axial_length * hb,
                            rod.helix_radius * np.cos(2 * np.pi * s / 0.236 + phase),
                            rod.helix_radius * np.sin(2 * np.pi * s / 0.236 + phase)
                            + (spec.wall_distance or 0.0)], axis=1)
            sink.snapshot(Snapshot(step=k * STEPS_PER_SAMPLE, t=t, positions=pos,
                                   theta=np.full(n_nodes - 1, phase),
                                   fluid_force=np.full((n_nodes, 3), -f_p / n_nodes),
                                   bend_strain=np.full(n_nodes, 0.03)))
            next_snap += snap_every
        if sleep:
            time.sleep(sleep)
        if spec.stop_when_h_bar_below is not None and hb <= spec.stop_when_h_bar_below:
            stopped = "h_bar_threshold"
            break
        if sink.should_stop():
            stopped = "interrupted"
            break
    return SimulationResult(n_steps=k * STEPS_PER_SAMPLE, t_end=t, h0=h0, stopped=stopped,
                            n_nodes=n_nodes, dt=every / STEPS_PER_SAMPLE)


def loaded(name: str) -> bool:
    """Whether module `name` is imported in this process (a pool worker's warm-up, tests)."""
    import sys
    return name in sys.modules
