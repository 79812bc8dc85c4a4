"""Print the numbers quoted in docs/analysis.md: 95 % CI coverage of the Eq. S6 fit under
three noise models (400 seeded repetitions, the Fig. S5 parameters), the ramp lag, and the
adaptive omega choice on an Eq. S6 oracle.

    python benchmarks/analysis_numbers.py
"""

from __future__ import annotations

import numpy as np

from helix_cli.analysis.adaptive import AdaptiveSettings, run_rounds
from helix_cli.analysis.buckling import fit_ci_coverage, ramp_lag, suggest_omegas

WB, CT = 3.686, 29.9  # Fig. S5: omega_b [rad/s], C_tau [rad]


def coverage(noise, **kw):
    return fit_ci_coverage(suggest_omegas(3.7), WB, CT, noise, **kw)


def main() -> None:
    additive = lambda r, t: t + 3.0 * r.standard_normal(t.size)           # noqa: E731
    relative = lambda r, t: t * (1 + 0.03 * r.standard_normal(t.size))    # noqa: E731
    print("coverage (omega_b, C_tau), 3 s additive noise, unweighted:", coverage(additive))
    print("coverage, 3 % relative noise, relative=True:", coverage(relative, relative=True))
    print("coverage, 3 % relative noise, unweighted:", coverage(relative))
    rate = 2 * np.pi / 60 / 1200            # 1 rpm per 1200 s [rad/s^2]
    lag = ramp_lag(rate, CT)
    print(f"ramp lag at 1 rpm/1200 s: {lag:.4f} rad/s = {100 * lag / WB:.2f} % of omega_b")
    adaptive_oracle()


def adaptive_oracle(duration: float = 40.0, scatter: float = 0.003, seed: int = 1) -> None:
    """The adaptive rounds from 5 evenly spaced omega over 2-6 rad/s, Eq. S6 with the Fig. S5
    constants, a seeded relative scatter on tau, runs buckling only if tau <= duration."""
    rng = np.random.default_rng(seed)

    def run(ws):
        out = []
        for w in ws:
            t = CT / (w - WB) * (1 + scatter * rng.standard_normal()) if w > WB else None
            out.append((True, t) if t is not None and t <= duration else (False, None))
        return out
    omega, buckled, tau, decs = run_rounds(run, np.linspace(2.0, 6.0, 5), duration, (2.0, 6.0),
                                           AdaptiveSettings())
    last = decs[-1]
    print(f"adaptive (oracle, duration {duration} s, scatter {scatter}): {omega.size} runs, "
          f"{len(decs)} decisions; omega_b = {last.omega_b:.5g} +- {last.omega_b_ci95:.2g} "
          f"rad/s ({100 * last.rel_ci:.2f} %), truth {WB}; {last.note}")


if __name__ == "__main__":
    main()
