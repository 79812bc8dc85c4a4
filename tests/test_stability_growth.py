"""Issue 12 item 3: the growth of the unstable mode in a plain run is the linear growth rate.

fig7's no-wall point without weight at N = 30, omega_bar = 800 (above omega_bar_b(N = 30) ~ 600):
the modal amplitude psi^H C (x(kT) - y*) of a run started as `helix run` starts it grows at
the run's rate, which must equal the direct analysis' sigma up to backward Euler's time-step
bias at dt = T/100 (docs/analysis.md: sigma_bar lower by 0.10-0.15 at T/100, first order in
dt), and turn at the mode's lab frequency. benchmarks/growth_numbers.py prints the same numbers
for N = 100.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

pytestmark = pytest.mark.slow


def test_run_grows_at_the_linear_rate():
    import growth_numbers as g

    spec = g.weightless(30)
    unit = g.time_scale(spec)
    omega = 800.0 / unit
    mode = g.leading_mode(spec, omega)
    t_end = 2.3 * unit
    t, xs, _, _, _ = g.plain_run(spec, omega, int(math.ceil(t_end * omega / (2 * math.pi))))
    a = g.modal_amplitude(mode, g.driver.build_rod(spec).node_dofs, xs)
    row = g.analyse_run(mode, omega, t, a, None, spec.rod.axial_length, 0.3 * unit)
    sigma_bar, run_bar = mode.lam.real * unit, row["sigma_run"] * unit
    assert row["used"] >= 100, f"linear window too short: {row['used']} periods"
    assert sigma_bar - 0.2 < run_bar < sigma_bar, (
        f"growth rate of the run sigma_bar = {run_bar:.4f}, direct analysis {sigma_bar:.4f} "
        f"(expected below it by the T/100 time-step bias 0.10-0.15)")
    w_bar, w_run = row["w_lab"] * unit, row["w_run"] * unit
    assert abs(w_run / w_bar - 1) < 0.05, (
        f"lab frequency of the run {w_run:.3f}, direct analysis {w_bar:.3f} (mu l^4/EI units)")
