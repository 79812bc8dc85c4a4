"""runner.stability.point_omega_b: with `known` it asks for the same omegas as a fresh search
and evaluates none of the known ones, on_point sees each new one, and it finds the root of
helix_cli.stability.search.critical_omega. The growth rate is a stand-in (monkeypatched
search.growth_rate), so this runs in milliseconds."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from conftest import BASE_YAML
from helix_cli.config.resolve import resolve_text
from helix_cli.runner import stability as rs
from helix_cli.stability import search

OLD = "kind: constant\n  omega_bar: 341\n  duration_bar: 0.3\n"


@pytest.fixture
def point():
    text = BASE_YAML.replace(OLD, "kind: stability\n  omega_range: {min: 1.0, max: 3.0}\n"
                                  "  target: 1.0e-4\n")
    return resolve_text(text).points[0]


@pytest.fixture
def calls(monkeypatch):
    asked = []

    def fake_growth_rate(build, omega, **kwargs):
        asked.append(omega)
        return SimpleNamespace(omega=omega, growth_rate=(omega - 1.7) * (1 + omega))

    monkeypatch.setattr(search, "growth_rate", fake_growth_rate)
    return asked


def test_resume_asks_for_the_same_omegas_and_computes_none_twice(point, calls):
    seen = []
    full = rs.point_omega_b(point, on_point=seen.append)
    fresh = list(calls)
    assert [p.omega for p in seen] == fresh, "on_point must see every evaluated omega"
    ref = search.critical_omega(lambda w: None, 1.0, 3.0, rtol=1e-4)
    assert full.omega_b == pytest.approx(ref.omega_b, rel=1e-12), (full.omega_b, ref.omega_b)
    assert abs(full.omega_b - 1.7) <= 1e-4 * 1.7, full.omega_b
    # interrupted after 3 omegas: the resumed search evaluates only the rest
    calls.clear()
    seen.clear()
    known = {p.omega: p for p in full.search.points[:3]}
    again = rs.point_omega_b(point, on_point=seen.append, known=known)
    assert again.omega_b == full.omega_b and (again.search.lo, again.search.hi) == (
        full.search.lo, full.search.hi)
    assert calls == fresh[3:], f"resumed search evaluated {calls}, want {fresh[3:]}"
    assert not set(calls) & set(known), "a known omega was evaluated again"
